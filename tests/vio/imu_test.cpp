// vio/imu: pre-integration and the IMU factor, tied to palsim's own trajectory and IMU simulator.
//
// Every tolerance below is derived in the comment beside it. The ground truth is a PALVIO-like
// trajectory of trajectories/ (a quintic B-spline with analytic ω, ω' and acceleration) made more
// aggressive than the default (yaw rate up to 3 rad/s, tilt up to 25°, 4 m/s²), sampled noise-free
// through sim/imu's specificForce, or with noise through sim/imu's ImuSimulator (its counter-based
// Gaussian draws: the streams are identical on every standard library).

#include <ceres/ceres.h>
#include <ceres/manifold.h>
#include <ceres/product_manifold.h>
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/splitmix64.h"
#include "sim/imu/imu_model.h"
#include "trajectories/motion_generator.h"
#include "trajectories/spline.h"
#include "vio/imu/imu_factor.h"
#include "vio/imu/preintegration.h"

namespace palsim::vio {
namespace {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using Matrix15 = Preintegration::Matrix15;
using Vector15 = Preintegration::Vector15;
using P = Preintegration;

constexpr double kG = 9.81;
const Vector3d kGw(0, 0, -kG);
constexpr std::int64_t kSec = 1'000'000'000;

// ---- Ground truth -------------------------------------------------------------------------------

const trajectories::Trajectory& trajectory() {
  static const trajectories::Trajectory traj = [] {
    trajectories::PalvioMotionOptions o;
    o.duration_s = 8;
    o.seed = 11;
    o.max_speed_mps = 2.0;
    o.max_accel_mps2 = 4.0;
    o.yaw_rate_peak_radps = 3.0;
    o.max_tilt_deg = 25;
    return trajectories::generatePalvioMotion(o);
  }();
  return traj;
}

struct Truth {
  Quaterniond q;
  Vector3d p, v, omega, f;
};

Truth truth(std::int64_t t_ns) {
  const trajectories::KinematicState s = trajectory().state(t_ns);
  return Truth{s.q_world_body, s.p_world_body, s.v_world, s.omega_body,
               imu::specificForce(s.q_world_body, s.a_world, kG)};
}

// Noise-free samples every period_ns from t_begin to t_end (both included), plus bias b.
std::vector<ImuSample> noiseFreeStream(std::int64_t t_begin, std::int64_t t_end, std::int64_t period_ns,
                                       const Vector3d& b_a = Vector3d::Zero(),
                                       const Vector3d& b_g = Vector3d::Zero()) {
  std::vector<ImuSample> out;
  for (std::int64_t t = t_begin; t <= t_end; t += period_ns) {
    const Truth x = truth(t);
    out.push_back(ImuSample{t, x.f + b_a, x.omega + b_g});
  }
  return out;
}

// The true deltas between t0 and t1 (the header's definitions).
struct Deltas {
  Quaterniond q;
  Vector3d v, p;
};
Deltas trueDeltas(std::int64_t t0, std::int64_t t1) {
  const Truth a = truth(t0), b = truth(t1);
  const double T = (t1 - t0) * 1e-9;
  const Matrix3d Rt = a.q.toRotationMatrix().transpose();
  return Deltas{a.q.conjugate() * b.q, Rt * (b.v - a.v - kGw * T),
                Rt * (b.p - a.p - a.v * T - 0.5 * T * T * kGw)};
}

struct Errors {
  double rot_rad, vel_mps, pos_m;
};
Errors deltaErrors(const Preintegration& pre, const Deltas& d) {
  return Errors{so3::log(pre.deltaQ().conjugate() * d.q).norm(), (pre.deltaV() - d.v).norm(),
                (pre.deltaP() - d.p).norm()};
}

Preintegration integrated(const std::vector<ImuSample>& buffer, std::int64_t t0, std::int64_t t1,
                          const Vector3d& b_a = Vector3d::Zero(), const Vector3d& b_g = Vector3d::Zero(),
                          const ImuNoise& noise = ImuNoise{}) {
  Preintegration pre(b_a, b_g, noise);
  EXPECT_TRUE(pre.integrate(buffer, t0, t1));
  return pre;
}

// ---- 1. Noise-free: the midpoint rule's second order --------------------------------------------

// Upper bounds of the midpoint rule's global error over [t0, t0 + T] at step h (README §Accuracy):
//   rotation  per step the rule misses h³/12 ω'' (trapezoid on ω) and h³/12 ω × ω' (second Magnus
//             term); rotations compose isometrically, so  e_θ <= T h²/12 max(|ω''| + |ω||ω'|)
//   velocity  trapezoid on g = ΔR f:  T h²/12 max|g''|, |g''| <= |ω|²|f| + 2|ω||f'| + |ω'||f| + |f''|,
//             plus the rotation error carried by f: max|f| T e_θ(T) / 2 (e_θ grows linearly)
//   position  trapezoid on Δv: T h²/12 max|g'|, |g'| <= |ω||f| + |f'|, plus ∫ e_v = T e_v(T) / 2.
// ω'' and f', f'' come from central differences of the spline's analytic ω' and of f (1 ms steps;
// their error is irrelevant for a bound that is itself a max over the window).
Errors midpointBound(std::int64_t t0, std::int64_t t1, double h) {
  double m_rot = 0, m_g2 = 0, m_g1 = 0, m_f = 0;
  const std::int64_t d = 1'000'000;  // 1 ms
  for (std::int64_t t = t0; t <= t1; t += d) {
    const auto s0 = trajectory().state(t - d), s1 = trajectory().state(t), s2 = trajectory().state(t + d);
    const double dd = d * 1e-9;
    auto f = [](const trajectories::KinematicState& s) {
      return imu::specificForce(s.q_world_body, s.a_world, kG);
    };
    const Vector3d w = s1.omega_body, w1 = s1.alpha_body;
    const Vector3d w2 = (s2.alpha_body - s0.alpha_body) / (2 * dd);
    const Vector3d f0 = f(s1), f1 = (f(s2) - f(s0)) / (2 * dd), f2 = (f(s2) - 2 * f0 + f(s0)) / (dd * dd);
    m_rot = std::max(m_rot, w2.norm() + w.norm() * w1.norm());
    m_g2 = std::max(
        m_g2, w.squaredNorm() * f0.norm() + 2 * w.norm() * f1.norm() + w1.norm() * f0.norm() + f2.norm());
    m_g1 = std::max(m_g1, w.norm() * f0.norm() + f1.norm());
    m_f = std::max(m_f, f0.norm());
  }
  const double T = (t1 - t0) * 1e-9, c = T * h * h / 12;
  Errors b;
  b.rot_rad = c * m_rot;
  b.vel_mps = c * m_g2 + m_f * T * b.rot_rad / 2;
  b.pos_m = c * m_g1 + T * b.vel_mps / 2;
  return b;
}

TEST(ImuPreintegration, NoiseFreeMatchesTrajectoryToSecondOrder) {
  const std::int64_t t0 = 2 * kSec + 3'000'000;  // mid-motion (the ramp-in is over)
  for (const double window_s : {0.1, 0.5, 1.0}) {
    const std::int64_t t1 = t0 + static_cast<std::int64_t>(window_s * 1e9);
    const Deltas d = trueDeltas(t0, t1);
    Errors e[3];
    const std::int64_t periods[3] = {10'000'000, 5'000'000, 2'500'000};  // 100, 200, 400 Hz
    for (int k = 0; k < 3; ++k) {
      const Preintegration pre = integrated(noiseFreeStream(t0, t1, periods[k]), t0, t1);
      EXPECT_NEAR(pre.dtS(), window_s, 1e-12);
      e[k] = deltaErrors(pre, d);
    }
    const Errors b = midpointBound(t0, t1, 5e-3);
    std::printf(
        "window %.1f s, 100/200/400 Hz: rot %.3g %.3g %.3g rad (bound@200 %.3g), vel %.3g %.3g %.3g "
        "m/s (%.3g), pos %.3g %.3g %.3g m (%.3g)\n",
        window_s, e[0].rot_rad, e[1].rot_rad, e[2].rot_rad, b.rot_rad, e[0].vel_mps, e[1].vel_mps,
        e[2].vel_mps, b.vel_mps, e[0].pos_m, e[1].pos_m, e[2].pos_m, b.pos_m);
    // At 200 Hz the error is within the a-priori bound of the rule's leading term.
    EXPECT_LT(e[1].rot_rad, b.rot_rad);
    EXPECT_LT(e[1].vel_mps, b.vel_mps);
    EXPECT_LT(e[1].pos_m, b.pos_m);
    // Second order: halving h divides the error by 4 + O(h²) (the next term of the error expansion
    // is O(h⁴), i.e. (h ω)² ~ 2e-4 relative at 200 Hz and 3 rad/s). Accepted: [3.6, 4.4] (10 %, far
    // more than that term, far less than the factor 2 of a first-order rule).
    for (int k = 0; k < 2; ++k) {
      EXPECT_NEAR(e[k].rot_rad / e[k + 1].rot_rad, 4.0, 0.4) << window_s << " s, rate step " << k;
      EXPECT_NEAR(e[k].vel_mps / e[k + 1].vel_mps, 4.0, 0.4) << window_s << " s, rate step " << k;
      EXPECT_NEAR(e[k].pos_m / e[k + 1].pos_m, 4.0, 0.4) << window_s << " s, rate step " << k;
    }
  }
}

// ---- 2. Bias Jacobians --------------------------------------------------------------------------

TEST(ImuPreintegration, BiasJacobiansMatchCentralDifferences) {
  const std::int64_t t0 = 3 * kSec, t1 = t0 + kSec;
  const std::vector<ImuSample> buffer = noiseFreeStream(t0 - 5'000'000, t1 + 5'000'000, 5'000'000);
  const std::int64_t s0 = t0 + 1'700'000, s1 = t1 - 1'200'000;  // interpolated ends
  const Vector3d ba(0.1, -0.05, 0.2), bg(0.01, -0.02, 0.015);
  const Preintegration pre = integrated(buffer, s0, s1, ba, bg);
  // J is the exact derivative of the discrete recursion, so only the numeric twin has an error:
  // central differences, truncation ε²/6 |∂³Δ/∂b³| (b_a: none, the deltas are affine in b_a;
  // b_g: ε = 1e-5 rad/s, third derivatives ~T⁴|f| ~ 10 -> 2e-10) and round-off ~ 1e-15 |Δ| / ε
  // (|Δ| <= 5 -> 5e-10 for b_g, 5e-11 for b_a at ε = 1e-4). Tolerance 1e-8 on entries of size
  // up to ~5 (J_p_bg ~ T² |f| / 2).
  double max_err = 0;
  for (int k = 0; k < 6; ++k) {
    const double eps = k < 3 ? 1e-4 : 1e-5;
    Vector3d dba = Vector3d::Zero(), dbg = Vector3d::Zero();
    (k < 3 ? dba : dbg)[k % 3] = eps;
    const Preintegration plus = integrated(buffer, s0, s1, ba + dba, bg + dbg);
    const Preintegration minus = integrated(buffer, s0, s1, ba - dba, bg - dbg);
    const int col = k < 3 ? P::kBa + k : P::kBg + k - 3;
    const Vector3d n_p = (plus.deltaP() - minus.deltaP()) / (2 * eps);
    const Vector3d n_v = (plus.deltaV() - minus.deltaV()) / (2 * eps);
    const Vector3d n_r = (so3::log(pre.deltaQ().conjugate() * plus.deltaQ()) -
                          so3::log(pre.deltaQ().conjugate() * minus.deltaQ())) /
                         (2 * eps);
    const auto& J = pre.jacobian();
    max_err = std::max({max_err, (n_p - J.block<3, 1>(P::kP, col)).cwiseAbs().maxCoeff(),
                        (n_v - J.block<3, 1>(P::kV, col)).cwiseAbs().maxCoeff(),
                        (n_r - J.block<3, 1>(P::kR, col)).cwiseAbs().maxCoeff()});
  }
  std::printf("bias Jacobians: max |numeric - analytic| = %.3g (|J| max %.3g)\n", max_err,
              pre.jacobian().cwiseAbs().maxCoeff());
  EXPECT_LT(max_err, 1e-8);
  // Rotation does not depend on b_a, and the bias rows stay identity.
  EXPECT_TRUE((pre.jacobian().block<3, 3>(P::kR, P::kBa).isZero(0)));
  EXPECT_TRUE((pre.jacobian().bottomRightCorner<6, 6>().isIdentity(0)));
}

TEST(ImuPreintegration, BiasCorrectionIsExactInAccBiasAndSecondOrderInGyroBias) {
  const std::int64_t t0 = 3 * kSec, t1 = t0 + kSec;
  const std::vector<ImuSample> buffer = noiseFreeStream(t0, t1, 5'000'000);
  const Preintegration pre = integrated(buffer, t0, t1);
  // b_a: the deltas are affine in b_a at fixed b_g, so the correction of a large change (0.5 m/s²)
  // equals re-integration up to round-off (~1e-15 × 200 steps × |Δ|).
  {
    const Vector3d dba(0.3, -0.4, 0.2);
    const Preintegration re = integrated(buffer, t0, t1, dba, Vector3d::Zero());
    EXPECT_LT((pre.deltaV(dba, Vector3d::Zero()) - re.deltaV()).norm(), 1e-11);
    EXPECT_LT((pre.deltaP(dba, Vector3d::Zero()) - re.deltaP()).norm(), 1e-11);
  }
  // b_g: the correction error is second order in θ = |J_R_bg δb_g|: it drops 100x when θ drops 10x.
  double err_prev = 0;
  for (const double theta : {1e-2, 1e-3}) {
    const Vector3d dir = Vector3d(1, -2, 0.5).normalized();
    const Vector3d dbg = dir * theta / (pre.J_R_bg() * dir).norm();
    const Preintegration re = integrated(buffer, t0, t1, Vector3d::Zero(), dbg);
    const double e_rot = so3::log(pre.deltaQ(dbg).conjugate() * re.deltaQ()).norm();
    const double e_vel = (pre.deltaV(Vector3d::Zero(), dbg) - re.deltaV()).norm();
    std::printf("gyro-bias correction, θ = %.0e rad: rotation error %.3g rad (%.3g θ²), velocity %.3g m/s\n",
                theta, e_rot, e_rot / (theta * theta), e_vel);
    EXPECT_TRUE(pre.needsRepropagation(Vector3d::Zero(), dbg, 0.99 * theta));
    EXPECT_FALSE(pre.needsRepropagation(Vector3d::Zero(), dbg, 1.01 * theta));
    // Documented in needsRepropagation: about 0.1 θ² on this fast 1 s window; bound 0.5 θ².
    EXPECT_LT(e_rot, 0.5 * theta * theta);
    if (err_prev > 0) {
      EXPECT_NEAR(err_prev / e_rot, 100, 10);
    }
    err_prev = e_rot;
  }
}

// ---- 3. Residual and factor Jacobians -----------------------------------------------------------

using PoseManifold = ceres::ProductManifold<ceres::EuclideanManifold<3>, ceres::EigenQuaternionManifold>;

Quaterniond randomRotation(SplitMix64& rng) {
  return Quaterniond(rng.gaussian(), rng.gaussian(), rng.gaussian(), rng.gaussian()).normalized();
}
Vector3d randomVector(SplitMix64& rng, double a) {
  return Vector3d(rng.uniform(-a, a), rng.uniform(-a, a), rng.uniform(-a, a));
}

// The four parameter blocks by value (copyable: the pointers are made on demand).
struct States {
  double pose_i[7], sb_i[9], pose_j[7], sb_j[9];
  double* block(int b) { return b == 0 ? pose_i : b == 1 ? sb_i : b == 2 ? pose_j : sb_j; }
  std::array<double*, 4> blocks() { return {pose_i, sb_i, pose_j, sb_j}; }
};

void setPose(double* x, const Vector3d& p, const Quaterniond& q) {
  std::copy(p.data(), p.data() + 3, x);
  std::copy(q.coeffs().data(), q.coeffs().data() + 4, x + 3);  // x y z w
}
void setSpeedBias(double* x, const Vector3d& v, const Vector3d& ba, const Vector3d& bg) {
  std::copy(v.data(), v.data() + 3, x);
  std::copy(ba.data(), ba.data() + 3, x + 3);
  std::copy(bg.data(), bg.data() + 3, x + 6);
}

TEST(ImuFactor, JacobiansMatchNumericDifferentiationThroughTheManifold) {
  const std::int64_t t0 = 2 * kSec + 1'000'000, t1 = t0 + 500'000'000;
  const std::vector<ImuSample> buffer = noiseFreeStream(t0 - 5'000'000, t1 + 5'000'000, 5'000'000);
  const Vector3d lin_ba(0.05, -0.1, 0.08), lin_bg(0.004, 0.01, -0.006);
  const Preintegration pre = integrated(buffer, t0, t1, lin_ba, lin_bg);
  const ImuFactor factor(&pre, kGw);
  const PoseManifold pose_manifold;
  SplitMix64 rng(7);

  double worst_tangent = 0, worst_ambient = 0;
  for (int trial = 0; trial < 20; ++trial) {
    // Arbitrary orientations (uniform on SO(3)), the relative rotation off the measured one by up to
    // ~1.5 rad (so r_θ is large, far from the small-residual regime), arbitrary positions and
    // velocities, biases off the linearisation point.
    States x;
    const Quaterniond q_i = randomRotation(rng);
    const Quaterniond q_j = q_i * pre.deltaQ() * so3::exp(randomVector(rng, 0.85));
    setPose(x.pose_i, randomVector(rng, 5), q_i);
    setPose(x.pose_j, randomVector(rng, 5), q_j);
    setSpeedBias(x.sb_i, randomVector(rng, 2), lin_ba + randomVector(rng, 0.1),
                 lin_bg + randomVector(rng, 0.02));
    setSpeedBias(x.sb_j, randomVector(rng, 2), randomVector(rng, 0.2), randomVector(rng, 0.03));

    Vector15 r;
    Eigen::Matrix<double, 15, 7, Eigen::RowMajor> J0, J2;
    Eigen::Matrix<double, 15, 9, Eigen::RowMajor> J1, J3;
    double* jac[4] = {J0.data(), J1.data(), J2.data(), J3.data()};
    ASSERT_TRUE(factor.Evaluate(x.blocks().data(), r.data(), jac));

    // The factor's residual is W times Preintegration::residual.
    Matrix15 W;
    ASSERT_TRUE(pre.sqrtInformation(&W));
    auto q = [](const double* b) { return Quaterniond(Eigen::Map<const Quaterniond>(b + 3)); };
    auto v3 = [](const double* b, int o) { return Vector3d(Eigen::Map<const Vector3d>(b + o)); };
    const Vector15 r_raw =
        pre.residual(v3(x.pose_i, 0), q(x.pose_i), v3(x.sb_i, 0), v3(x.sb_i, 3), v3(x.sb_i, 6),
                     v3(x.pose_j, 0), q(x.pose_j), v3(x.sb_j, 0), v3(x.sb_j, 3), v3(x.sb_j, 6), kGw);
    EXPECT_LT((W * r_raw - r).norm(), 1e-12 * r.norm());

    auto evaluate = [&](States& s) {
      Vector15 out;
      EXPECT_TRUE(factor.Evaluate(s.blocks().data(), out.data(), nullptr));
      return out;
    };
    // Step sizes and tolerance: the residual is smooth with derivatives of every order of the size
    // of its Jacobian per unit (m, rad; ×2 per order for the manifold's half-angle δ), so central
    // differences have a truncation error ~ h²/6 · 8 |J| ≈ 1.3e-12 |J| at h = 1e-6, and a round-off
    // error ~ 1e-16 |r| / h; with |r| <= ~10 |J| (states within metres and radians) that is 1e-9 |J|.
    // Tolerance 1e-7 |J|_max per block: 100x the larger term.
    const double h = 1e-6;
    for (int b = 0; b < 4; ++b) {
      const bool pose = b % 2 == 0;
      const int ambient = pose ? 7 : 9, tangent = pose ? 6 : 9;
      Eigen::MatrixXd J_amb =
          Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(jac[b], 15,
                                                                                             ambient);
      // Analytic tangent Jacobian = ambient × PlusJacobian (what Ceres uses).
      Eigen::MatrixXd plus_J = Eigen::MatrixXd::Identity(ambient, tangent);
      if (pose) {
        Eigen::Matrix<double, 7, 6, Eigen::RowMajor> PJ;
        pose_manifold.PlusJacobian(x.block(b), PJ.data());
        plus_J = PJ;
        // The test's PlusJacobian twin of eigenQuaternionPlusJacobian.
        EXPECT_LT((PJ.block<4, 3>(3, 3) - eigenQuaternionPlusJacobian(q(x.block(b)))).norm(), 1e-15);
      }
      const Eigen::MatrixXd J_tan = J_amb * plus_J;
      Eigen::MatrixXd N_tan(15, tangent), N_amb(15, ambient);
      for (int k = 0; k < tangent; ++k) {
        Eigen::VectorXd delta = Eigen::VectorXd::Zero(tangent);
        States sp = x, sm = x;
        delta[k] = h;
        if (pose) {
          pose_manifold.Plus(x.block(b), delta.data(), sp.block(b));
          delta[k] = -h;
          pose_manifold.Plus(x.block(b), delta.data(), sm.block(b));
        } else {
          sp.block(b)[k] += h;
          sm.block(b)[k] -= h;
        }
        N_tan.col(k) = (evaluate(sp) - evaluate(sm)) / (2 * h);
      }
      // Ambient: perturb the raw coefficients (no re-normalisation; the factor normalises q).
      for (int k = 0; k < ambient; ++k) {
        States sp = x, sm = x;
        sp.block(b)[k] += h;
        sm.block(b)[k] -= h;
        N_amb.col(k) = (evaluate(sp) - evaluate(sm)) / (2 * h);
      }
      const double scale = J_amb.cwiseAbs().maxCoeff();
      const double e_tan = (N_tan - J_tan).cwiseAbs().maxCoeff() / scale;
      const double e_amb = (N_amb - J_amb).cwiseAbs().maxCoeff() / scale;
      worst_tangent = std::max(worst_tangent, e_tan);
      worst_ambient = std::max(worst_ambient, e_amb);
      EXPECT_LT(e_tan, 1e-7) << "block " << b << " trial " << trial;
      EXPECT_LT(e_amb, 1e-7) << "block " << b << " trial " << trial;
    }
  }
  std::printf("factor Jacobians: worst relative error, tangent %.3g, ambient %.3g\n", worst_tangent,
              worst_ambient);
}

// The factor in a real Ceres problem with the pose manifold: from a perturbed start, state j
// converges to the one the pre-integration predicts from state i (all residuals zero).
TEST(ImuFactor, SolvesForTheNextStateWithThePoseManifold) {
  const std::int64_t t0 = 4 * kSec, t1 = t0 + 300'000'000;
  const Preintegration pre = integrated(noiseFreeStream(t0, t1, 5'000'000), t0, t1);
  const Truth a = truth(t0), b = truth(t1);
  States x;
  setPose(x.pose_i, a.p, a.q);
  setSpeedBias(x.sb_i, a.v, Vector3d::Zero(), Vector3d::Zero());
  setPose(x.pose_j, b.p + Vector3d(0.3, -0.2, 0.1), b.q * so3::exp(Vector3d(0.2, -0.3, 0.25)));
  setSpeedBias(x.sb_j, b.v + Vector3d(0.5, 0.2, -0.3), Vector3d(0.1, 0, 0), Vector3d(0, 0.01, 0));
  ceres::Problem problem;
  problem.AddResidualBlock(new ImuFactor(&pre, kGw), nullptr, x.pose_i, x.sb_i, x.pose_j, x.sb_j);
  problem.SetManifold(x.pose_i, new PoseManifold);
  problem.SetManifold(x.pose_j, new PoseManifold);
  problem.SetParameterBlockConstant(x.pose_i);
  problem.SetParameterBlockConstant(x.sb_i);
  ceres::Solver::Options options;
  options.max_num_iterations = 20;
  options.function_tolerance = 1e-16;
  options.gradient_tolerance = 1e-16;
  options.parameter_tolerance = 1e-16;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  // The system is square (15 residuals, 15 tangent unknowns) and consistent: zero cost. Newton's
  // quadratic convergence makes the final cost round-off (whitened residual ~1e-9).
  EXPECT_LT(summary.final_cost, 1e-15) << summary.BriefReport();
  const Vector3d p_j = Eigen::Map<const Vector3d>(x.pose_j);
  const Vector3d p_pred = a.p + a.v * 0.3 + 0.5 * 0.09 * kGw + a.q * pre.deltaP();
  EXPECT_LT((p_j - p_pred).norm(), 1e-9);
}

// ---- 4. Covariance against Monte Carlo ---------------------------------------------------------

// Monte Carlo residuals at the true states: N streams of the IMU simulator (seed 1000 + n, default
// ADIS16448 densities, zero turn-on bias) over one window; each residual minus the noise-free one
// (that removes the deterministic discretisation error of test 1, ~0.1 σ, which would otherwise
// bias the sample covariance). If the covariance P is right, d² = rᵀP⁻¹r ~ χ²(dim): the mean of N
// values is dim ± sqrt(2 dim / N); tolerance 4 standard deviations (for dim 15, N = 2000: ±0.49,
// which rejects a covariance mis-scaled by more than ±3.3 %; VINS' endpoint model without its
// sqrt(2) conversion is off by 2x). The whitened sample covariance S = W C Wᵀ is Wishart/N around I:
// diagonal sd sqrt(2/N), off-diagonal 1/sqrt(N); tolerance 4.5 sd per entry (all 120 entries pass
// with probability ~0.999 when the model is right).
struct MonteCarloResult {
  double mean_d2;
  double max_diag_dev, max_offdiag;
  int dim;
};

MonteCarloResult monteCarlo(std::int64_t t0, std::int64_t t1, bool bias_walk, bool split, int n_streams) {
  const std::int64_t period = 5'000'000;                              // 200 Hz
  const std::int64_t first = t0 - ((t0 % period) + period) % period;  // sample at or before t0
  const std::int64_t last = t1 + ((period - t1 % period) % period);   // sample at or after t1
  std::vector<ImuSample> truth_stream = noiseFreeStream(first, last, period);
  imu::ImuNoiseOptions sim_noise;  // defaults: ADIS16448
  ImuNoise noise;                  // the same densities
  noise.acc_n = sim_noise.accelerometer_noise_density;
  noise.gyr_n = sim_noise.gyroscope_noise_density;
  if (bias_walk) {
    noise.acc_w = sim_noise.accelerometer_random_walk;
    noise.gyr_w = sim_noise.gyroscope_random_walk;
  } else {
    sim_noise.accelerometer_random_walk = 0;
    sim_noise.gyroscope_random_walk = 0;
    noise.acc_w = noise.gyr_w = 1e-15;  // must be > 0; negligible
  }
  const int dim = bias_walk ? 15 : 9;
  const std::int64_t t_mid = t0 + (t1 - t0) / 2 + 1'300'000;
  auto integrate = [&](const std::vector<ImuSample>& buffer) {
    Preintegration pre(Vector3d::Zero(), Vector3d::Zero(), noise);
    if (split) {
      EXPECT_TRUE(pre.integrate(buffer, t0, t_mid));
      EXPECT_TRUE(pre.integrate(buffer, t_mid, t1));
    } else {
      EXPECT_TRUE(pre.integrate(buffer, t0, t1));
    }
    return pre;
  };
  const Truth a = truth(t0), b = truth(t1);
  const Preintegration clean = integrate(truth_stream);
  const Vector3d z = Vector3d::Zero();
  const Vector15 r0 = clean.residual(a.p, a.q, a.v, z, z, b.p, b.q, b.v, z, z, kGw);
  const Eigen::MatrixXd Pm = clean.covariance().topLeftCorner(dim, dim);
  const Eigen::LLT<Eigen::MatrixXd> llt(Pm);
  const Eigen::MatrixXd W = llt.matrixL().solve(Eigen::MatrixXd::Identity(dim, dim));

  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(dim, dim);
  double sum_d2 = 0;
  std::vector<ImuSample> noisy = truth_stream;
  for (int n = 0; n < n_streams; ++n) {
    imu::ImuSimulator sim(sim_noise, 200.0, 1000 + n);
    imu::ImuBiases bias_j;
    for (std::size_t k = 0; k < truth_stream.size(); ++k) {
      imu::ImuBiases bias;
      const imu::ImuMeasurement m =
          sim.measure(truth_stream[k].t_ns, truth_stream[k].gyr, truth_stream[k].acc, &bias);
      noisy[k].acc = m.accel_mps2;
      noisy[k].gyr = m.gyro_radps;
      if (truth_stream[k].t_ns == t1) bias_j = bias;
    }
    const Preintegration pre = integrate(noisy);
    // Biases at i are zero (turn-on bias 0, first sample = t0); at j the walk's value.
    const Vector15 r =
        pre.residual(a.p, a.q, a.v, z, z, b.p, b.q, b.v, bias_j.accel_mps2, bias_j.gyro_radps, kGw) - r0;
    const Eigen::VectorXd w = W * r.head(dim);
    sum_d2 += w.squaredNorm();
    C += w * w.transpose();
  }
  C /= n_streams;
  MonteCarloResult res{sum_d2 / n_streams, 0, 0, dim};
  for (int i = 0; i < dim; ++i) {
    res.max_diag_dev = std::max(res.max_diag_dev, std::abs(C(i, i) - 1));
    for (int j = 0; j < i; ++j) res.max_offdiag = std::max(res.max_offdiag, std::abs(C(i, j)));
  }
  return res;
}

void expectConsistent(const MonteCarloResult& r, int n, const char* what) {
  const double sd_mean = std::sqrt(2.0 * r.dim / n);
  std::printf(
      "%s: mean d² %.3f (expected %d, sd of the mean %.3f), max |S_ii - 1| %.3f (sd %.3f), max |S_ij| %.3f "
      "(sd %.3f)\n",
      what, r.mean_d2, r.dim, sd_mean, r.max_diag_dev, std::sqrt(2.0 / n), r.max_offdiag,
      1 / std::sqrt(double(n)));
  EXPECT_NEAR(r.mean_d2, r.dim, 4 * sd_mean) << what;
  EXPECT_LT(r.max_diag_dev, 4.5 * std::sqrt(2.0 / n)) << what;
  EXPECT_LT(r.max_offdiag, 4.5 / std::sqrt(double(n))) << what;
}

TEST(ImuPreintegration, CovarianceMatchesMonteCarloOverOneSecond) {
  // Sample-aligned window of 1 s (200 steps), white noise and bias random walk: all 15 components.
  const int n = 2000;
  const std::int64_t t0 = 2 * kSec, t1 = t0 + kSec;
  expectConsistent(monteCarlo(t0, t1, /*bias_walk=*/true, /*split=*/false, n), n, "1 s, 15 components");
}

TEST(ImuPreintegration, CovarianceMatchesMonteCarloWithInterpolatedEnds) {
  // 52 ms (about 11 steps) with both ends between samples, integrated in two calls that split a
  // raw interval (the shared raw samples' correlation across calls): here the end effects are
  // ~5 % of the variance, which a per-step independent model would get wrong. White noise only
  // (the simulator's bias is piecewise constant per sample, not a Wiener process between samples):
  // the 9 delta components.
  const int n = 2000;
  const std::int64_t t0 = 2 * kSec + 1'700'000, t1 = t0 + 52'000'000;
  expectConsistent(monteCarlo(t0, t1, /*bias_walk=*/false, /*split=*/true, n), n,
                   "52 ms, split, 9 components");
}

// ---- 5. Repropagation, interpolation, bad input -------------------------------------------------

TEST(ImuPreintegration, RepropagateIsBitIdenticalToAFreshIntegration) {
  const std::int64_t t0 = 2 * kSec + 2'100'000, t1 = t0 + 400'000'000;
  const std::vector<ImuSample> buffer = noiseFreeStream(t0 - 5'000'000, t1 + 5'000'000, 5'000'000);
  const Vector3d ba1(0.1, 0.2, -0.1), bg1(0.01, 0, -0.02), ba2(-0.05, 0.1, 0.3), bg2(0.003, -0.01, 0.02);
  Preintegration pre(ba1, bg1, ImuNoise{});
  ASSERT_TRUE(pre.integrate(buffer, t0, t0 + 200'000'000 + 1'000'000));
  ASSERT_TRUE(pre.integrate(buffer, t0 + 200'000'000 + 1'000'000, t1));
  pre.repropagate(ba2, bg2);
  Preintegration fresh(ba2, bg2, ImuNoise{});
  ASSERT_TRUE(fresh.integrate(buffer, t0, t0 + 200'000'000 + 1'000'000));
  ASSERT_TRUE(fresh.integrate(buffer, t0 + 200'000'000 + 1'000'000, t1));
  EXPECT_EQ(pre.deltaQ().coeffs(), fresh.deltaQ().coeffs());
  EXPECT_EQ(pre.deltaV(), fresh.deltaV());
  EXPECT_EQ(pre.deltaP(), fresh.deltaP());
  EXPECT_EQ(pre.covariance(), fresh.covariance());
  EXPECT_EQ(pre.jacobian(), fresh.jacobian());
  EXPECT_EQ(pre.dtS(), fresh.dtS());
  EXPECT_EQ(pre.linearizedBa(), ba2);
  EXPECT_EQ(pre.linearizedBg(), bg2);
}

// A buffer with a chosen rate/force signal on a 5 ms grid starting at 1 s.
std::vector<ImuSample> syntheticBuffer(const std::function<Vector3d(double)>& acc,
                                       const std::function<Vector3d(double)>& gyr) {
  std::vector<ImuSample> out;
  for (std::int64_t t = kSec; t <= kSec + 200'000'000; t += 5'000'000) {
    out.push_back(ImuSample{t, acc(t * 1e-9), gyr(t * 1e-9)});
  }
  return out;
}

TEST(ImuPreintegration, InterpolatedEndsAreExactForLinearSignals) {
  const std::int64_t t0 = kSec + 12'345'678, t1 = kSec + 151'234'567;  // between samples
  const double T = (t1 - t0) * 1e-9, s0 = t0 * 1e-9, s1 = t1 * 1e-9;
  // Rate linear in time about a fixed axis: the midpoint Exp(½(ω0 + ω1) h) is exact (the rotations
  // commute, the trapezoid of a linear rate is exact), and so is linear interpolation at the ends.
  // Expected: Rz(c0 T + c1 (s1² - s0²) / 2), to round-off (~1e-15 per step).
  {
    const double c0 = 0.7, c1 = -1.3;
    const auto buf = syntheticBuffer([](double) { return Vector3d::Zero(); },
                                     [&](double t) { return Vector3d(0, 0, c0 + c1 * t); });
    const Preintegration pre = integrated(buf, t0, t1);
    const double angle = c0 * T + 0.5 * c1 * (s1 * s1 - s0 * s0);
    const Quaterniond expected(Eigen::AngleAxisd(angle, Vector3d::UnitZ()));
    EXPECT_LT(so3::log(pre.deltaQ().conjugate() * expected).norm(), 1e-13);
    EXPECT_NEAR(pre.dtS(), T, 1e-15);
  }
  // No rotation, specific force f(t) = f0 + f1 t: the velocity trapezoid is exact; the position rule
  // Δp' = Δp + ½ h (Δv + Δv') over-counts each step by f1 h³/12 (exact ∫ (h - s) f = f h²/2 + f1 h³/6,
  // rule ½ h² (f_k + f_k+1)/2 = f h²/2 + f1 h³/4). So Δp = f(s0) T²/2 + f1 T³/6 + f1 Σ h³/12, with the
  // step lengths h of the stored steps (partial ones at both ends).
  {
    const Vector3d f0(0.5, -1.0, 9.81), f1(2.0, 3.0, -4.0);
    const auto buf = syntheticBuffer([&](double t) { return Vector3d(f0 + f1 * t); },
                                     [](double) { return Vector3d::Zero(); });
    const Preintegration pre = integrated(buf, t0, t1);
    double sum_h3 = 0;
    for (const auto& s : pre.steps()) sum_h3 += s.dt_s * s.dt_s * s.dt_s;
    EXPECT_EQ(pre.steps().front().link, P::Step::Link::kFresh);
    EXPECT_GT(pre.steps().front().c0b, 0);  // the first sample is interpolated
    EXPECT_LT(pre.steps().back().c1b, 1);   // and so is the last
    const Vector3d fa = f0 + f1 * s0;
    EXPECT_LT((pre.deltaV() - (fa * T + 0.5 * f1 * T * T)).norm(), 1e-13);
    EXPECT_LT((pre.deltaP() - (0.5 * fa * T * T + f1 * T * T * T / 6 + f1 * sum_h3 / 12)).norm(), 1e-13);
  }
}

TEST(ImuPreintegration, BufferIntegrationEqualsRawStepsOnInterpolatedSamples) {
  const std::int64_t t0 = 3 * kSec + 2'000'000, t1 = 3 * kSec + 23'000'000;
  const std::vector<ImuSample> buf = noiseFreeStream(3 * kSec, 3 * kSec + 30'000'000, 5'000'000);
  const Preintegration a = integrated(buf, t0, t1);
  // By hand: samples at 3.000, 3.005, ..., 3.025 s; t0 = 3.002 (α = 0.4), t1 = 3.023 (β = 0.6 of the
  // interval [3.020, 3.025]).
  auto lerp = [](const ImuSample& x, const ImuSample& y, double u, bool gyro) {
    return gyro ? Vector3d((1 - u) * x.gyr + u * y.gyr) : Vector3d((1 - u) * x.acc + u * y.acc);
  };
  Preintegration b(Vector3d::Zero(), Vector3d::Zero(), ImuNoise{});
  b.integrate(3e-3, lerp(buf[0], buf[1], 0.4, false), lerp(buf[0], buf[1], 0.4, true), buf[1].acc,
              buf[1].gyr);
  for (int k = 1; k < 4; ++k) b.integrate(5e-3, buf[k].acc, buf[k].gyr, buf[k + 1].acc, buf[k + 1].gyr);
  b.integrate(3e-3, buf[4].acc, buf[4].gyr, lerp(buf[4], buf[5], 0.6, false),
              lerp(buf[4], buf[5], 0.6, true));
  ASSERT_EQ(a.numSteps(), 5);
  EXPECT_LT(so3::log(a.deltaQ().conjugate() * b.deltaQ()).norm(), 1e-15);
  EXPECT_LT((a.deltaV() - b.deltaV()).norm(), 1e-15);
  EXPECT_LT((a.deltaP() - b.deltaP()).norm(), 1e-16);
  EXPECT_NEAR(a.dtS(), 0.021, 1e-15);
}

TEST(ImuPreintegration, BadInputIsReported) {
  const Vector3d z = Vector3d::Zero(), nan(std::nan(""), 0, 0);
  Preintegration pre(z, z, ImuNoise{});
  EXPECT_THROW(pre.integrate(0.0, z, z, z, z), std::invalid_argument);
  EXPECT_THROW(pre.integrate(-1e-3, z, z, z, z), std::invalid_argument);
  EXPECT_THROW(pre.integrate(std::nan(""), z, z, z, z), std::invalid_argument);
  EXPECT_THROW(pre.integrate(5e-3, nan, z, z, z), std::invalid_argument);
  EXPECT_THROW(pre.integrate(5e-3, z, z, z, nan), std::invalid_argument);
  EXPECT_EQ(pre.numSteps(), 0);

  const std::vector<ImuSample> buf = noiseFreeStream(2 * kSec, 2 * kSec + 100'000'000, 5'000'000);
  // Not covered: false, nothing integrated.
  EXPECT_FALSE(pre.integrate(buf, 2 * kSec - 1, 2 * kSec + 50'000'000));
  EXPECT_FALSE(pre.integrate(buf, 2 * kSec + 50'000'000, 2 * kSec + 100'000'001));
  EXPECT_FALSE(pre.integrate(std::vector<ImuSample>{}, 0, 1));
  EXPECT_EQ(pre.numSteps(), 0);
  EXPECT_EQ(pre.dtS(), 0);
  // Empty or reversed interval, unordered buffer, a non-finite sample in the window: exceptions
  // (and still nothing integrated).
  EXPECT_THROW(pre.integrate(buf, 2 * kSec + 10, 2 * kSec + 10), std::invalid_argument);
  EXPECT_THROW(pre.integrate(buf, 2 * kSec + 20, 2 * kSec + 10), std::invalid_argument);
  std::vector<ImuSample> unordered = buf;
  std::swap(unordered[3], unordered[4]);
  EXPECT_THROW(pre.integrate(unordered, 2 * kSec, 2 * kSec + 50'000'000), std::invalid_argument);
  std::vector<ImuSample> bad = buf;
  bad[6].gyr.y() = std::numeric_limits<double>::infinity();
  EXPECT_THROW(pre.integrate(bad, 2 * kSec, 2 * kSec + 50'000'000), std::invalid_argument);
  EXPECT_EQ(pre.numSteps(), 0);
  // ... but the same bad sample outside the window is not read.
  EXPECT_TRUE(pre.integrate(bad, 2 * kSec, 2 * kSec + 25'000'000));

  EXPECT_THROW((void)Preintegration(nan, z, ImuNoise{}), std::invalid_argument);
  EXPECT_THROW(pre.repropagate(z, nan), std::invalid_argument);
  ImuNoise noise;
  noise.gyr_w = 0;
  try {
    Preintegration p(z, z, noise);
    ADD_FAILURE() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("ImuNoise.gyr_w"), std::string::npos) << e.what();
  }
  noise = ImuNoise{};
  noise.acc_n = std::numeric_limits<double>::infinity();
  EXPECT_THROW(noise.validate(), std::invalid_argument);
  EXPECT_NE(describe(ImuNoise{}).find("ImuNoise.acc_w: 0.003"), std::string::npos);

  // The factor: null, non-finite gravity, a one-step window (δp = ½ h δv: singular covariance).
  EXPECT_THROW((void)ImuFactor(nullptr, kGw), std::invalid_argument);
  EXPECT_THROW((void)ImuFactor(&pre, nan), std::invalid_argument);
  Preintegration one(z, z, ImuNoise{});
  one.integrate(5e-3, Vector3d(0, 0, kG), z, Vector3d(0, 0, kG), z);
  Matrix15 W;
  EXPECT_FALSE(one.sqrtInformation(&W));
  EXPECT_THROW((void)ImuFactor(&one, kGw), std::invalid_argument);
  one.integrate(5e-3, Vector3d(0, 0, kG), z, Vector3d(0, 0, kG), z);
  EXPECT_TRUE(one.sqrtInformation(&W));
  EXPECT_NO_THROW((void)ImuFactor(&one, kGw));
}

// Consecutive steps share their samples: the raw-sample input and the buffer input produce the
// same covariance for whole intervals (the buffer links kShift through its time stamps, the raw
// input by contract), and the per-sample model gives Var(Δv) = σ² (n - ½) h per axis at rest
// (trapezoid weights ½, 1, ..., 1, ½ on n + 1 samples of variance σ²/h) — not VINS' independent
// end samples (n σ² h / 2) nor the continuous-time n σ² h.
TEST(ImuPreintegration, CovarianceOfSharedSamplesAtRest) {
  ImuNoise noise;
  noise.acc_w = noise.gyr_w = 1e-12;  // negligible bias walk: the white-noise part alone
  const double h = 5e-3;
  const int n = 10;
  std::vector<ImuSample> buf;
  for (int k = 0; k <= n; ++k) buf.push_back(ImuSample{k * 5'000'000, Vector3d(0, 0, kG), Vector3d::Zero()});
  Preintegration a(Vector3d::Zero(), Vector3d::Zero(), noise), b = a;
  ASSERT_TRUE(a.integrate(buf, 0, n * 5'000'000));
  for (int k = 0; k < n; ++k) b.integrate(h, buf[k].acc, buf[k].gyr, buf[k + 1].acc, buf[k + 1].gyr);
  EXPECT_LT((a.covariance() - b.covariance()).cwiseAbs().maxCoeff(), 1e-20);
  // At rest with gravity along z, the x/y velocity also picks up tilt errors (g δθ); z is pure
  // accelerometer noise (the walk's share acc_w² T³/3 is ~1e-20 of it here). Tolerance 1e-3: the
  // formula is exact, this is round-off plus the walk.
  const double var_vz = a.covariance()(P::kV + 2, P::kV + 2);
  const double expected = noise.acc_n * noise.acc_n * (n - 0.5) * h;
  EXPECT_NEAR(var_vz / expected, 1.0, 1e-3);
  const double var_rz = a.covariance()(P::kR + 2, P::kR + 2);
  EXPECT_NEAR(var_rz / (noise.gyr_n * noise.gyr_n * (n - 0.5) * h), 1.0, 1e-3);
}

}  // namespace
}  // namespace palsim::vio
