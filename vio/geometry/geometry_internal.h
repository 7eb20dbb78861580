// Internals of vio/geometry shared by its .cpp files and its tests (residuals with their Jacobians,
// the seeded index sampler, a small Levenberg-Marquardt loop, EPnP on bearings). Not a contract for
// other modules: include the public headers (bearing.h, relative_pose.h, absolute_pose.h,
// triangulation.h) instead. No OpenGV type appears here.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cstdint>
#include <optional>
#include <vector>

#include "common/splitmix64.h"

namespace palsim::vio::internal {

/// [v]x: the matrix with [v]x w = v × w.
inline Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return S;
}

/// Exp: so(3) -> SO(3) (Rodrigues), exact for every angle and stable at 0.
Eigen::Matrix3d expSO3(const Eigen::Vector3d& w);
/// Log: SO(3) -> so(3), the rotation vector with angle in [0, pi].
Eigen::Vector3d logSO3(const Eigen::Matrix3d& R);
/// The rotation closest to M in Frobenius norm (SVD, det +1).
Eigen::Matrix3d nearestRotation(const Eigen::Matrix3d& M);

// ---- Epipolar geometry of two bearings --------------------------------------------------------
//
// Frames: X_2 = R_2_1 X_1 + t_2_1, |t_2_1| = 1, E_2_1 = [t_2_1]x R_2_1, so f2ᵀ E_2_1 f1 = 0 for an
// exact correspondence (f2 · (t × R f1) = 0: f2, the baseline and R f1 are coplanar).
//
// The Sampson angular error of a correspondence: with c = f2ᵀ E f1 and the gradients of c along the
// tangent planes of f1 and f2, g1 = B(f1) Eᵀ f2 and g2 = B(f2) E f1,
//   d = |c| / sqrt(|g1|² + |g2|²) = |c| / sqrt(|Eᵀf2|² + |E f1|² - 2 c²)   (since |f1| = |f2| = 1).
// d is the first-order size (root-sum-square over both bearings, radians) of the smallest angular
// correction of f1 and f2 that makes them exactly epipolar. Equivalently 1/d² = cot²e1 + cot²e2,
// where e1 is the angle between f1 and the epipolar plane of f2 (and e2 symmetrically), so
// d <= min(tan e1, tan e2). Under isotropic angular noise of σ per tangent axis on each bearing,
// d ~ |N(0, σ²)| to first order. It is invariant to the scale and sign of E.
// The denominator vanishes in two configurations: a pair on the epipoles of both views
// (E f1 = Eᵀ f2 = 0, consistent with any motion along the baseline): d = 0; and a pair where R f1,
// f2 and t are mutually orthogonal (each bearing is the normal of its epipolar plane, |c| = 1, the
// worst possible match): d = +inf.
/// E_2_1 must be scaled like [t]x R with |t| = 1 (Frobenius norm sqrt(2)); the zero-denominator
/// tests are absolute.
double sampsonErrorRad(const Eigen::Matrix3d& E_2_1, const Eigen::Vector3d& f1, const Eigen::Vector3d& f2);

/// The signed Sampson residual r = c / s (|r| = sampsonErrorRad for unit f1, f2, t_2_1) and its
/// exact Jacobian with respect to the 5 degrees of freedom of (R_2_1, t_2_1): a left rotation
/// increment w (R <- Exp(w) R, columns 0..2) and a tangent increment a of the unit translation
/// (t <- normalize(t + B(t)ᵀ a), columns 3..4, B = tangentBasis). Both c and the normalization s
/// are differentiated, so Gauss-Newton converges to the minimum of Σ r² itself (holding s fixed
/// would converge to a slightly different, reweighted fixed point).
/// B_t: tangentBasis(t_2_1) if the caller has it (one per pose, not per point); computed if null.
double sampsonResidual(const Eigen::Matrix3d& R_2_1, const Eigen::Vector3d& t_2_1, const Eigen::Vector3d& f1,
                       const Eigen::Vector3d& f2, Eigen::Matrix<double, 1, 5>* J = nullptr,
                       const Eigen::Matrix<double, 2, 3>* B_t = nullptr);

/// Applies the 5-dof increment of sampsonResidual's Jacobian to (R_2_1, t_2_1).
void retractRelative(const Eigen::Matrix<double, 5, 1>& delta, Eigen::Matrix3d* R_2_1,
                     Eigen::Vector3d* t_2_1);

// ---- The residual on the tangent plane of an observed bearing ---------------------------------
//
// r = B(f) (P/|P| - f), P = R_cam_world X_world + t_cam_world, B = tangentBasis(f) (2-vector,
// radians to first order; B f = 0 so r = B P/|P|). Under isotropic angular noise σ on f, r ~ N(0, σ² I).

/// r and optionally its Jacobians: J_pose (2x6) w.r.t. a left rotation increment w
/// (R_cam_world <- Exp(w) R_cam_world, columns 0..2) and a translation increment (t_cam_world <-
/// t_cam_world + dt, columns 3..5); J_X (2x3) w.r.t. X_world. P = 0 gives r = 0 and zero Jacobians.
Eigen::Vector2d sphereResidual(const Eigen::Matrix3d& R_cam_world, const Eigen::Vector3d& t_cam_world,
                               const Eigen::Vector3d& X_world, const Eigen::Vector3d& f_cam,
                               Eigen::Matrix<double, 2, 6>* J_pose = nullptr,
                               Eigen::Matrix<double, 2, 3>* J_X = nullptr);

// ---- Seeded sampling ----------------------------------------------------------------------------

/// Draws k distinct entries of `pool` by a partial Fisher-Yates shuffle of `pool` itself (kept
/// between draws, as OpenGV does). Uses SplitMix64, so the draws are identical on every platform and
/// standard library (std::uniform_int_distribution is not: its algorithm is implementation-defined).
/// The modulo reduction of a 64-bit word biases an index by at most pool.size() / 2^64.
void drawSample(SplitMix64& rng, int k, std::vector<int>* pool, std::vector<int>* sample);

// ---- Levenberg-Marquardt on a small manifold state ----------------------------------------------

/// Minimizes 0.5 Σ r² over a state with N degrees of freedom and `num_residuals` scalar residuals.
/// Steps are limited to max_step in max-norm (a box trust region).
/// `linearize(x, &H, &g)` returns the cost at x and fills H = JᵀJ, g = Jᵀr (one pass over the
/// residuals per iteration: a step is linearized where it lands and kept only if the cost did not
/// go up). `retract(x, delta)` returns the state moved by delta. Stops after max_iterations, or after
/// an accepted step that is
///  - below step_tolerance in max-norm (Gauss-Newton's next error is about its square), or
///  - statistically negligible: δᵀHδ < 1e-2 σ̂², σ̂² = 2 cost / (num_residuals - N) the residual
///    variance, i.e. a step of less than 10 % of the estimate's own standard deviation (what is
///    left adds ~0.01 to a χ² of mean N). A weakly observable direction — the translation of a
///    millimetre baseline — is otherwise crawled along for every iteration, to no statistical
///    effect. Noise-free data has σ̂ ~ 0, so there the step tolerance decides and the solution is
///    exact to rounding.
/// or when a step changes the cost only by rounding (|Δcost| <= 1e-12 cost), or the damping
/// exceeds 1e12.
template <int N, typename State, typename Linearize, typename Retract>
State levenbergMarquardt(State x, int num_residuals, int max_iterations, double step_tolerance,
                         double max_step, Linearize&& linearize, Retract&& retract) {
  using Mat = Eigen::Matrix<double, N, N>;
  using Vec = Eigen::Matrix<double, N, 1>;
  double lambda = 1e-6;
  Mat H, H_new;
  Vec g, g_new;
  double c = linearize(x, &H, &g);
  for (int it = 0; it < max_iterations && lambda < 1e12; ++it) {
    // Marquardt's scaling by diag(H), floored so an unobservable direction is damped instead of
    // making the system singular.
    Mat A = H;
    const double floor = 1e-12 * std::max(1.0, H.diagonal().maxCoeff());
    for (int i = 0; i < N; ++i) A(i, i) += lambda * std::max(H(i, i), floor);
    Vec delta = A.ldlt().solve(-g);
    // A box trust region: a step is scaled down to max_step (max-norm). Rotation and sphere charts
    // are only good locally, and a weakly observed direction (the translation of a short baseline)
    // otherwise gets steps of half a radian that fail and only raise the damping.
    const double step_norm = delta.cwiseAbs().maxCoeff();
    if (step_norm > max_step) delta *= max_step / step_norm;
    if (!delta.allFinite()) {
      lambda *= 10;
      continue;
    }
    const State x_new = retract(x, delta);
    const double c_new = linearize(x_new, &H_new, &g_new);
    const bool rounding = std::abs(c - c_new) <= 1e-12 * c;
    if (c_new <= c) {
      const double step_sq = delta.dot(H * delta);
      x = x_new;
      c = c_new;
      H = H_new;
      g = g_new;
      lambda = std::max(1e-9, lambda * 0.1);
      const double sigma_sq = num_residuals > N ? 2.0 * c / (num_residuals - N) : 0.0;
      if (rounding || delta.cwiseAbs().maxCoeff() < step_tolerance || step_sq < 1e-2 * sigma_sq) break;
    } else {
      if (rounding) break;
      // With Marquardt's scaling a damping below ~1e-2 barely shortens the step: jump there at once
      // instead of wasting a pass per decade.
      lambda = std::max(10 * lambda, 1e-2);
    }
  }
  return x;
}

// ---- EPnP on bearings ---------------------------------------------------------------------------

struct CamPose {
  Eigen::Matrix3d R_cam_world;
  Eigen::Vector3d t_cam_world;  ///< X_cam = R_cam_world X_world + t_cam_world
};

/// EPnP (Lepetit, Moreno-Noguer, Fua 2009) written on bearings: the control-point constraints are the
/// two tangent-plane rows B(f_i) Σ_j α_ij c_j = 0 of every point instead of EPnP's u = x/z rows, so a
/// bearing on or behind the image plane is an ordinary input. The kernel of MᵀM is searched with
/// EPnP's three linearizations (N = 1, 2, 3 kernel vectors), each refined by Gauss-Newton on the
/// control-point distances; the sign of the camera-frame points is chosen by the dot products f_i·p_i
/// of all points (not one); R, t by Procrustes with a reflection guard; the candidate with the
/// smallest Σ (1 - f_i·P_i/|P_i|) wins. Uses the correspondences listed in `indices` (at least 4).
/// Returns nullopt for coplanar (or collinear) world points — the planar variant of EPnP is not
/// implemented — or when no candidate is finite.
std::optional<CamPose> epnpBearings(const std::vector<Eigen::Vector3d>& f_cam,
                                    const std::vector<Eigen::Vector3d>& p_world,
                                    const std::vector<int>& indices);

/// Checks that every vector of `v` is finite with |v| within 1e-6 of 1; throws std::invalid_argument
/// naming `function`, `name` and the first bad index otherwise.
void requireUnitBearings(const char* function, const char* name, const std::vector<Eigen::Vector3d>& v);

}  // namespace palsim::vio::internal
