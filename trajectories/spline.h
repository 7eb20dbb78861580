// The continuous-time trajectory of palsim: a uniform B-spline T_world_body(t) of order N, split into
// a cumulative B-spline on SO(3) for the rotation (Kim, Kim & Shin 1995; derivatives as in Sommer et
// al., "Efficient derivative computation for cumulative B-splines on Lie groups", CVPR 2020) and an
// ordinary uniform B-spline in R^3 for the position. Order N means degree N - 1 and C^(N-2)
// continuity: the default Trajectory (N = 6, quintic) has a C^4 pose, so the accelerometer signal
// (second derivative) is continuous and itself twice differentiable.
//
// Knots and time (t in int64 nanoseconds, DESIGN.md §2). With K knots (K >= N), spacing dt_ns and
// start t0_ns, the spline has S = K - N + 1 segments. Segment s (0 <= s < S) covers
//   [t0 + s dt, t0 + (s + 1) dt)
// and blends knots s .. s + N - 1 with u = (t - t0 - s dt) / dt in [0, 1). The valid range is
//   [startNs(), endNs()] = [t0, t0 + S dt], both ends inclusive;
// t = endNs() is evaluated in the last segment at u = 1. The segment index and the remainder are
// computed in integer nanoseconds; only u (remainder / dt) becomes a double.
//
// Position: p(t) = sum_j B_j(u) p_knot[s + j], with the uniform B-spline blending matrix M:
// [B_0 .. B_{N-1}] = M [1 u .. u^{N-1}]^T. The weights are >= 0 and sum to 1, so the curve stays in
// the convex hull of its N active knots, and the k-th derivative is the order-(N-k) B-spline of the
// k-th knot differences / dt^k (so |v| <= max |Δp_knot| / dt everywhere).
// Rotation: R(t) = R_knot[s] prod_{j=1}^{N-1} Exp(lambda_j(u) d_{s+j}), d_i = Log(R_knot[i-1]^T
// R_knot[i]), lambda = cumulative blending weights. d_i is the shortest rotation between consecutive
// knots, so consecutive rotation knots must differ by less than pi (q and -q are the same knot).
// Knot j is centred (its Greville abscissa) at t0 + (j + kKnotCentreOffset) dt: knots taken from a
// linear function f at those times, p_knot[j] = f(t_j), reproduce f exactly.
//
// Derivatives are analytic (no finite differences): v, a in the world frame; omega_body, alpha_body
// in body axes, omega being the body's angular velocity w.r.t. world (the gyroscope's true reading),
// omega_world = R_world_body omega_body and alpha_body = d(omega_body)/dt.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "trajectories/so3.h"
#include "trajectories/timed_pose.h"

namespace palsim::trajectories {

/// Uniform B-spline basis of order N (degree N - 1) on one segment, u in [0, 1].
template <int N>
struct UniformBSplineBasis {
  static_assert(N >= 2 && N <= 8, "B-spline order must be in [2, 8]");
  using VecN = Eigen::Matrix<double, N, 1>;
  using MatN = Eigen::Matrix<double, N, N>;

  /// M (N x N): row j = knot j of the segment, column n = power u^n; weights = M * powers(u, 0).
  static const MatN& blending();
  /// Cumulative blending matrix: row j = sum of rows j .. N-1 of M; lambda = cumulative() * powers(u, 0),
  /// lambda_0 == 1 for every u.
  static const MatN& cumulative();
  /// d^k/du^k of [1, u, u^2, .., u^{N-1}].
  static VecN powers(double u, int k);
  /// Weights of the N knots for the k-th derivative w.r.t. time: M * powers(u, k) / dt_s^k.
  static VecN weights(double u, int k, double dt_s) { return blending() * powers(u, k) / ipow(dt_s, k); }
  /// Cumulative weights lambda for the k-th time derivative: cumulative() * powers(u, k) / dt_s^k.
  static VecN cumulativeWeights(double u, int k, double dt_s) {
    return cumulative() * powers(u, k) / ipow(dt_s, k);
  }

 private:
  static double ipow(double x, int k) {
    double r = 1.0;
    for (int i = 0; i < k; ++i) r *= x;
    return r;
  }
};

/// R(u) of the cumulative rotation spline from the N knots of one segment, in any scalar T (double or
/// ceres::Jet). q_knots: N unit quaternions R_world_body of knots s .. s+N-1 (signs free). u in [0, 1].
template <int N, typename T>
Eigen::Quaternion<T> cumulativeRotation(const std::array<Eigen::Quaternion<T>, N>& q_knots, double u) {
  const Eigen::Matrix<double, N, 1> lambda =
      UniformBSplineBasis<N>::cumulative() * UniformBSplineBasis<N>::powers(u, 0);
  Eigen::Quaternion<T> q = q_knots[0];
  for (int j = 1; j < N; ++j) {
    const so3::Vec3<T> d = so3::logMap(Eigen::Quaternion<T>(q_knots[j - 1].conjugate() * q_knots[j]));
    q = q * so3::expMap(so3::Vec3<T>(T(lambda[j]) * d));
  }
  return q;
}

/// Everything about the body at one instant (world z up, DESIGN.md §2).
struct KinematicState {
  std::int64_t t_ns = 0;
  Eigen::Quaterniond q_world_body = Eigen::Quaterniond::Identity();  ///< R_world_body, unit
  Eigen::Vector3d p_world_body = Eigen::Vector3d::Zero();            ///< m
  Eigen::Vector3d v_world = Eigen::Vector3d::Zero();                 ///< dp/dt [m/s], world axes
  Eigen::Vector3d a_world = Eigen::Vector3d::Zero();                 ///< d2p/dt2 [m/s^2], world axes
  Eigen::Vector3d omega_body = Eigen::Vector3d::Zero();  ///< [rad/s] w.r.t. world, body axes (= gyro)
  Eigen::Vector3d alpha_body = Eigen::Vector3d::Zero();  ///< d(omega_body)/dt [rad/s^2], body axes
};

/// Uniform B-spline T_world_body(t) of order N (see the top of this file for knots and time).
/// A value type; every instance is a valid spline (the constructor checks its knots).
/// N in {4, 5, 6} (the orders instantiated in spline.cpp).
template <int N>
class UniformSplineSE3 {
  static_assert(N >= 4 && N <= 6, "UniformSplineSE3 is instantiated for orders 4 (cubic) .. 6 (quintic)");

 public:
  static constexpr int kOrder = N;
  /// Knot j is centred at t0 + (j + kKnotCentreOffset) * dt (its Greville abscissa).
  static constexpr double kKnotCentreOffset = 1.0 - 0.5 * N;

  /// t0_ns: start of the valid range. dt_ns: knot spacing (> 0). q_knots: K unit quaternions
  /// R_world_body (normalised here; |q| must be within 1e-3 of 1), consecutive ones less than pi
  /// apart. p_knots: K positions p_world_body [m]. K >= N and equal for both.
  /// Throws TrajectoryError on: dt_ns <= 0, K < N, different sizes, a non-finite or non-unit knot, or
  /// an end time t0 + (K - N + 1) dt that does not fit in int64.
  UniformSplineSE3(std::int64_t t0_ns, std::int64_t dt_ns, std::vector<Eigen::Quaterniond> q_knots,
                   std::vector<Eigen::Vector3d> p_knots);

  std::int64_t startNs() const { return t0_ns_; }
  /// Inclusive end of the valid range: t0 + (K - N + 1) * dt.
  std::int64_t endNs() const { return end_ns_; }
  bool contains(std::int64_t t_ns) const { return t_ns >= t0_ns_ && t_ns <= end_ns_; }
  std::int64_t knotSpacingNs() const { return dt_ns_; }
  std::size_t numKnots() const { return q_knots_.size(); }
  std::size_t numSegments() const { return q_knots_.size() - N + 1; }
  /// Unit quaternions R_world_body of the knots (as normalised by the constructor).
  const std::vector<Eigen::Quaterniond>& rotationKnots() const { return q_knots_; }
  /// Positions p_world_body of the knots [m].
  const std::vector<Eigen::Vector3d>& positionKnots() const { return p_knots_; }

  /// T_world_body(t). Throws TrajectoryError outside [startNs(), endNs()], naming t and the range.
  Eigen::Isometry3d pose(std::int64_t t_ns) const;
  /// The same pose as a TimedPose.
  TimedPose timedPose(std::int64_t t_ns) const;
  /// Pose and analytic derivatives at t. Throws TrajectoryError outside the valid range.
  KinematicState state(std::int64_t t_ns) const;
  /// The state inside segment `segment` (< numSegments()) at u in [0, 1], with t_ns set to the
  /// nearest nanosecond. For checks that need both sides of a knot boundary (u = 1 of segment s and
  /// u = 0 of segment s + 1 are the same instant).
  KinematicState evaluateSegment(std::size_t segment, double u) const;

 private:
  /// Segment index and u of t (assumes contains(t)).
  void locate(std::int64_t t_ns, std::size_t* segment, double* u) const;
  void checkContains(std::int64_t t_ns) const;
  Eigen::Quaterniond rotationAt(std::size_t segment, double u) const;
  Eigen::Vector3d positionAt(std::size_t segment, double u) const;

  std::int64_t t0_ns_;
  std::int64_t dt_ns_;
  std::int64_t end_ns_ = 0;
  std::vector<Eigen::Quaterniond> q_knots_;
  std::vector<Eigen::Vector3d> p_knots_;
  std::vector<Eigen::Vector3d> d_;  ///< d_[i] = Log(R_knot[i-1]^T R_knot[i]) for i >= 1; d_[0] = 0
};

/// The trajectory type the rest of palsim uses: quintic (C^4) so that the IMU signals are smooth.
using Trajectory = UniformSplineSE3<6>;

/// The uniform knot grid that covers [t_begin_ns, t_end_ns] (t_end > t_begin) exactly from its
/// start with a spacing of at most max_spacing_ns (> 0): S = ceil(span / max_spacing) segments and
/// spacing_ns = ceil(span / S). The covered range [t_begin, t_begin + S spacing] starts at t_begin and
/// ends at t_end or less than S nanoseconds after it (exactly at t_end when span is a multiple of S).
/// Throws TrajectoryError unless t_end > t_begin and max_spacing_ns > 0.
struct KnotGrid {
  std::int64_t t0_ns = 0;
  std::int64_t spacing_ns = 0;
  std::int64_t num_segments = 0;
};
KnotGrid knotGridCovering(std::int64_t t_begin_ns, std::int64_t t_end_ns, std::int64_t max_spacing_ns);

extern template class UniformSplineSE3<4>;
extern template class UniformSplineSE3<5>;
extern template class UniformSplineSE3<6>;

// ------------------------------------------------------------------------------------------------
// Implementation.

template <int N>
const typename UniformBSplineBasis<N>::MatN& UniformBSplineBasis<N>::blending() {
  // m_{s,n} = C(N-1, n) / (N-1)! * sum_{l=s}^{N-1} (-1)^(l-s) C(N, l-s) (N-1-l)^(N-1-n)
  // (Qin 2000, matrix form of the uniform B-spline; all entries are small rationals).
  static const MatN m = [] {
    auto binom = [](int n, int k) {
      double r = 1.0;
      for (int i = 1; i <= k; ++i) r = r * (n - k + i) / i;
      return r;
    };
    auto ipow_int = [](int x, int k) {
      double r = 1.0;
      for (int i = 0; i < k; ++i) r *= x;
      return r;
    };
    double factorial = 1.0;
    for (int i = 2; i <= N - 1; ++i) factorial *= i;
    MatN out;
    for (int s = 0; s < N; ++s) {
      for (int n = 0; n < N; ++n) {
        double sum = 0.0;
        for (int l = s; l < N; ++l) {
          const double sign = ((l - s) % 2 == 0) ? 1.0 : -1.0;
          sum += sign * binom(N, l - s) * ipow_int(N - 1 - l, N - 1 - n);
        }
        out(s, n) = binom(N - 1, n) / factorial * sum;
      }
    }
    return out;
  }();
  return m;
}

template <int N>
const typename UniformBSplineBasis<N>::MatN& UniformBSplineBasis<N>::cumulative() {
  static const MatN c = [] {
    MatN out = blending();
    for (int j = N - 2; j >= 0; --j) out.row(j) += out.row(j + 1);
    return out;
  }();
  return c;
}

template <int N>
typename UniformBSplineBasis<N>::VecN UniformBSplineBasis<N>::powers(double u, int k) {
  VecN out = VecN::Zero();
  for (int n = k; n < N; ++n) {
    double coefficient = 1.0;  // n! / (n - k)!
    for (int i = 0; i < k; ++i) coefficient *= (n - i);
    double power = 1.0;
    for (int i = 0; i < n - k; ++i) power *= u;
    out[n] = coefficient * power;
  }
  return out;
}

}  // namespace palsim::trajectories
