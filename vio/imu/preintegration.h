// IMU pre-integration between two states i and j (Lupton & Sukkarieh 2012; Forster et al. 2017;
// VINS-Mono's IntegrationBase): the relative rotation, velocity and position that the gyroscope and
// accelerometer samples between t_i and t_j imply in body frame i, independent of the states
// themselves, with their first-order covariance and their Jacobians w.r.t. the biases.
//
// Conventions (vio/imu/README.md):
//   World frame z up, g_w = (0, 0, -g). Body = IMU axes. R_i = R_world_body(t_i), Hamilton.
//   Accelerometer: a_m(t) = R_wb(t)ᵀ (a_w(t) - g_w) + b_a + n_a   (specific force, body axes)
//   Gyroscope:     w_m(t) = omega_b(t) + b_g + n_g                (body rate w.r.t. world, body axes)
//   The biases are constant over the window for the deltas (their random walk enters the
//   covariance only). With the bias b = (b_a, b_g) the deltas satisfy, noise-free and up to the
//   integration rule's error,
//     ΔR = R_iᵀ R_j
//     Δv = R_iᵀ (v_j - v_i - g_w Δt)
//     Δp = R_iᵀ (p_j - p_i - v_i Δt - ½ g_w Δt²)
//
// Integration rule: midpoint (VINS-Mono), one step per pair of consecutive samples (s0, s1) of
// length h, with u = a_m - b_a, w̄ = ½ (w_m0 + w_m1) - b_g:
//   ΔR_{k+1} = ΔR_k Exp(w̄ h)                        (exact Exp, not VINS' 1 + ½ w̄ h quaternion)
//   ā        = ½ (ΔR_k u_0 + ΔR_{k+1} u_1)
//   Δp_{k+1} = Δp_k + Δv_k h + ½ ā h²
//   Δv_{k+1} = Δv_k + ā h
// Second order: the global error over a window is O(h²) (README: derivation and measured figures).
//
// Error state and residual order (15): [δp(0..2) δθ(3..5) δv(6..8) δb_a(9..11) δb_g(12..14)],
// rotation errors on the right: ΔR_true = ΔR Exp(δθ).
//
// Noise (ImuNoise, Kalibr continuous-time densities) is discretised per *sample*: each sample's
// white noise has variance σ²/Δt_s (Δt_s = the spacing of the raw samples it lies between), and a
// sample is shared by the two steps on either side of it, so consecutive steps are correlated. The
// covariance is propagated exactly for that model (to first order), carrying the cross-covariance of
// the error state with the noise of the last two raw samples; interpolated end samples (integrate of
// a buffer over [t0, t1]) are linear combinations of the raw ones and are handled the same way. The
// bias random walk is a Wiener process: variance σ_w² h per step. See the README for F, G and why
// VINS-Mono's per-step independent end samples need its ACC_N = σ sqrt(2/Δt) conversion.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace palsim::vio {

/// IMU noise in Kalibr / EuRoC sensor.yaml units (continuous time). All four must be finite and > 0
/// (a zero density would make the covariance singular, so the factor could not be whitened).
struct ImuNoise {
  double acc_n = 2.0e-3;     ///< accelerometer white noise density [m/s^2/sqrt(Hz)]
  double gyr_n = 1.6968e-4;  ///< gyroscope white noise density [rad/s/sqrt(Hz)]
  double acc_w = 3.0e-3;     ///< accelerometer bias random walk [m/s^3/sqrt(Hz)]
  double gyr_w = 1.9393e-5;  ///< gyroscope bias random walk [rad/s^2/sqrt(Hz)]
  // Defaults: the EuRoC ADIS16448 values (the same as sim/imu's ImuNoiseOptions defaults).

  /// Throws std::invalid_argument naming the first field that is not finite and > 0.
  void validate() const;
};

/// "ImuNoise.acc_n: 0.002 m/s^2/sqrt(Hz)" ... one line per field, for the resolved-options echo.
std::string describe(const ImuNoise& noise);

/// One raw IMU sample (IMU clock, IMU axes).
struct ImuSample {
  std::int64_t t_ns = 0;
  Eigen::Vector3d acc = Eigen::Vector3d::Zero();  ///< specific force + bias + noise [m/s^2]
  Eigen::Vector3d gyr = Eigen::Vector3d::Zero();  ///< body rate + bias + noise [rad/s]
};

class Preintegration {
 public:
  using Vector15 = Eigen::Matrix<double, 15, 1>;
  using Matrix15 = Eigen::Matrix<double, 15, 15>;
  /// Offsets of the blocks in the 15-vectors and 15x15 matrices.
  static constexpr int kP = 0, kR = 3, kV = 6, kBa = 9, kBg = 12;

  /// An empty pre-integration (Δt = 0, ΔR = I, Δv = Δp = 0, P = 0, J = I) linearised at the biases
  /// b_a [m/s^2] and b_g [rad/s] (body axes). Throws std::invalid_argument for a non-finite bias or
  /// invalid noise (ImuNoise::validate).
  Preintegration(const Eigen::Vector3d& b_a, const Eigen::Vector3d& b_g, const ImuNoise& noise);

  /// Integrates one step of length dt_s [s] from the sample (acc0, gyr0) to the sample (acc1, gyr1).
  /// Successive calls must be successive raw samples: (acc0, gyr0) of a call is the (acc1, gyr1) of
  /// the call before it (the covariance treats it as the same sample, with one noise draw), and
  /// dt_s is the raw sample spacing (it sets the per-sample noise variance σ²/dt_s).
  /// Throws std::invalid_argument if dt_s is not finite and > 0 or a sample is not finite.
  void integrate(double dt_s, const Eigen::Vector3d& acc0, const Eigen::Vector3d& gyr0,
                 const Eigen::Vector3d& acc1, const Eigen::Vector3d& gyr1);

  /// Integrates exactly [t0_ns, t1_ns] from a buffer of raw samples (strictly increasing t_ns): the
  /// samples at t0 and t1 are linearly interpolated between their neighbours when they fall between
  /// samples; one step per (part of a) raw interval. Can be called again for a following interval:
  /// if it starts where the last one ended, the shared raw samples keep their correlation.
  /// Returns false, leaving the object unchanged, if the buffer does not cover [t0, t1]
  /// (front().t_ns > t0 or back().t_ns < t1). Throws std::invalid_argument if t1_ns <= t0_ns, the
  /// time stamps are not strictly increasing, or a sample used is not finite.
  bool integrate(const std::vector<ImuSample>& buffer, std::int64_t t0_ns, std::int64_t t1_ns);

  /// Re-integrates every stored step from scratch with the new linearisation biases (deltas,
  /// covariance and Jacobians): bit-identical to integrating the same input with these biases.
  /// Throws std::invalid_argument for a non-finite bias.
  void repropagate(const Eigen::Vector3d& b_a, const Eigen::Vector3d& b_g);

  // --- Deltas --------------------------------------------------------------------------------------
  /// At the linearisation biases.
  const Eigen::Quaterniond& deltaQ() const { return delta_q_; }  ///< ΔR (unit, w >= 0 not enforced)
  const Eigen::Vector3d& deltaV() const { return delta_v_; }     ///< Δv [m/s], body frame i
  const Eigen::Vector3d& deltaP() const { return delta_p_; }     ///< Δp [m], body frame i
  /// Corrected to first order for the biases (b_a, b_g) (δb = b - linearised):
  ///   ΔR(b) = ΔR Exp(J_R_bg δb_g),  Δv(b) = Δv + J_v_ba δb_a + J_v_bg δb_g,  Δp likewise.
  /// Exact in δb_a alone (the deltas are affine in b_a at fixed b_g); the error is second order in
  /// the rotation J_R_bg δb_g (see needsRepropagation).
  Eigen::Quaterniond deltaQ(const Eigen::Vector3d& b_g) const;
  Eigen::Vector3d deltaV(const Eigen::Vector3d& b_a, const Eigen::Vector3d& b_g) const;
  Eigen::Vector3d deltaP(const Eigen::Vector3d& b_a, const Eigen::Vector3d& b_g) const;

  /// Residual between states i and j, order [δp δθ δv δb_a δb_g] (not whitened):
  ///   r_p  = R_iᵀ (p_j - p_i - v_i Δt - ½ g_w Δt²) - Δp(b_i)
  ///   r_θ  = Log(ΔR(b_gi)ᵀ R_iᵀ R_j)                      (rotation vector, |r_θ| <= π)
  ///   r_v  = R_iᵀ (v_j - v_i - g_w Δt) - Δv(b_i)
  ///   r_ba = b_aj - b_ai,   r_bg = b_gj - b_gi
  /// p [m] and v [m/s] in the world frame, q = q_world_body (normalised here), biases in body axes,
  /// g_w the gravity vector [m/s^2] (e.g. (0, 0, -9.81)). At the true states its covariance is
  /// covariance() (to first order).
  Vector15 residual(const Eigen::Vector3d& p_i, const Eigen::Quaterniond& q_i, const Eigen::Vector3d& v_i,
                    const Eigen::Vector3d& ba_i, const Eigen::Vector3d& bg_i, const Eigen::Vector3d& p_j,
                    const Eigen::Quaterniond& q_j, const Eigen::Vector3d& v_j, const Eigen::Vector3d& ba_j,
                    const Eigen::Vector3d& bg_j, const Eigen::Vector3d& g_w) const;

  // --- Uncertainty and Jacobians -------------------------------------------------------------------
  double dtS() const { return dt_s_; }  ///< Δt = t_j - t_i [s] (sum of the steps)
  int numSteps() const { return static_cast<int>(steps_.size()); }
  /// Covariance of the 15-vector error state (= of the residual at the true states), units of the
  /// residual: m, rad, m/s, m/s^2, rad/s. Positive definite from two steps on; after a single step
  /// δp = ½ h δv exactly (rank deficient), so a one-step window cannot be whitened.
  const Matrix15& covariance() const { return covariance_; }
  /// Product of the step transition matrices F (J = F_{n-1} ... F_0): the derivative of the error
  /// state at j w.r.t. the one at i. Its bias columns are the bias Jacobians of the deltas:
  /// J.block<3,3>(kP, kBa) = ∂Δp/∂b_a etc. (rotation: ΔR(b_g + δ) = ΔR Exp(J_R_bg δ) to first order).
  const Matrix15& jacobian() const { return jacobian_; }
  Eigen::Matrix3d J_p_ba() const { return jacobian_.block<3, 3>(kP, kBa); }
  Eigen::Matrix3d J_p_bg() const { return jacobian_.block<3, 3>(kP, kBg); }
  Eigen::Matrix3d J_R_bg() const { return jacobian_.block<3, 3>(kR, kBg); }
  Eigen::Matrix3d J_v_ba() const { return jacobian_.block<3, 3>(kV, kBa); }
  Eigen::Matrix3d J_v_bg() const { return jacobian_.block<3, 3>(kV, kBg); }
  /// W with Wᵀ W = covariance()⁻¹ (W = L⁻¹, covariance = L Lᵀ by Cholesky): the whitening of the
  /// residual, |W r|² = rᵀ P⁻¹ r. Returns false (W untouched) if the covariance is not positive
  /// definite: fewer than two steps, or a Cholesky pivot below 1e-12 of its diagonal entry.
  bool sqrtInformation(Matrix15* W) const;

  const Eigen::Vector3d& linearizedBa() const { return lin_ba_; }
  const Eigen::Vector3d& linearizedBg() const { return lin_bg_; }
  const ImuNoise& noise() const { return noise_; }

  /// Whether the gyro bias b_g has moved so far from the linearisation point that the first-order
  /// correction should be replaced by repropagate(): true iff |J_R_bg (b_g - linearizedBg())| >
  /// threshold_rad, the rotation θ that the correction applies over the window. The correction's
  /// error is second order in θ (measured on a fast 1 s window: 0.036 θ² rad in rotation, 1.6 θ² m/s
  /// in velocity), and b_a needs no test of its own: the deltas are affine in b_a at fixed b_g, so
  /// its correction is exact up to the b_a-b_g cross term, which is again O(θ) relative to the b_a
  /// correction. b_a is accepted for symmetry and ignored. Suggested threshold: 1e-3 rad (on a 0.1 s
  /// window, |δb_g| ≈ 0.01 rad/s, VINS-Mono's value; correction errors then ~1e-3 of the noise).
  bool needsRepropagation(const Eigen::Vector3d& b_a, const Eigen::Vector3d& b_g, double threshold_rad) const;

  /// One stored step (public for tests and diagnostics): the samples it integrated (interpolated at
  /// the ends of a buffer window) and how its two samples are made of raw samples.
  struct Step {
    double dt_s = 0;      ///< step length h
    double raw_dt_s = 0;  ///< spacing of the raw samples (a, b) the step lies between
    Eigen::Vector3d acc0, gyr0, acc1, gyr1;
    /// Start sample = c0a·a + c0b·b, end sample = c1a·a + c1b·b (1, 0, 0, 1 for a whole interval).
    double c0a = 1, c0b = 0, c1a = 0, c1b = 1;
    /// How (a, b) relates to the previous step's raw pair (a', b'): a = b' (kShift, consecutive
    /// intervals), (a, b) = (a', b') (kSame: two steps in one raw interval) or unrelated (kFresh).
    enum class Link { kFresh, kShift, kSame } link = Link::kFresh;
    /// Raw time stamps of a and b when known (buffer input), else kNoTime (raw-sample input).
    std::int64_t ta_ns = kNoTime, tb_ns = kNoTime;
  };
  static constexpr std::int64_t kNoTime = std::numeric_limits<std::int64_t>::min();
  const std::vector<Step>& steps() const { return steps_; }

 private:
  void reset();
  void propagate(const Step& step);  // one midpoint step: deltas, covariance, Jacobian

  ImuNoise noise_;
  Eigen::Vector3d lin_ba_, lin_bg_;
  double dt_s_ = 0;
  Eigen::Quaterniond delta_q_ = Eigen::Quaterniond::Identity();
  Eigen::Vector3d delta_v_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d delta_p_ = Eigen::Vector3d::Zero();
  Matrix15 covariance_ = Matrix15::Zero();
  Matrix15 jacobian_ = Matrix15::Identity();
  // E[x n_aᵀ], E[x n_bᵀ]: cross-covariance of the error state with the white noise [n_acc; n_gyr] of
  // the last step's raw samples a and b, and those samples' noise covariances (diagonal).
  Eigen::Matrix<double, 15, 6> cross_a_ = Eigen::Matrix<double, 15, 6>::Zero();
  Eigen::Matrix<double, 15, 6> cross_b_ = Eigen::Matrix<double, 15, 6>::Zero();
  Eigen::Matrix<double, 6, 1> var_a_ = Eigen::Matrix<double, 6, 1>::Zero();
  Eigen::Matrix<double, 6, 1> var_b_ = Eigen::Matrix<double, 6, 1>::Zero();
  std::vector<Step> steps_;
};

// --- SO(3) helpers (rotation vectors, right Jacobians), shared with imu_factor.cpp and the tests ---
namespace so3 {
/// [v]x, so that hat(v) x = v × x.
Eigen::Matrix3d hat(const Eigen::Vector3d& v);
/// Exp: rotation vector [rad] -> unit quaternion (a Taylor expansion near 0: exact to round-off).
Eigen::Quaterniond exp(const Eigen::Vector3d& phi);
/// Log: unit quaternion -> rotation vector with |phi| <= π (q and -q give the same result).
Eigen::Vector3d log(const Eigen::Quaterniond& q);
/// Right Jacobian Jr(phi): Exp(phi + δ) = Exp(phi) Exp(Jr(phi) δ) + O(δ²).
Eigen::Matrix3d rightJacobian(const Eigen::Vector3d& phi);
/// Jr(phi)⁻¹: Log(Exp(phi) Exp(ε)) = phi + Jr⁻¹(phi) ε + O(ε²). Singular at |phi| = 2π (fine below π).
Eigen::Matrix3d rightJacobianInverse(const Eigen::Vector3d& phi);
}  // namespace so3

}  // namespace palsim::vio
