// Least-squares fit of a uniform B-spline trajectory (trajectories/spline.h) to timed poses: turns
// waypoints or a ground-truth file into the continuous T_world_body(t) the simulator samples.
//
// Knot grid: t0 = the first pose's stamp, S = ceil(span / knot_spacing) segments of spacing
// dt = ceil(span / S) <= knot_spacing (knotGridCovering), K = S + N - 1 knots. The valid range
// [t0, t0 + S dt] therefore starts at the first stamp and ends at the last one or less than S ns
// after it (exactly at it when the span is a multiple of the spacing): every input stamp is inside.
//
// Cost (all weights >= 0; the pose weights > 0):
//   sum_i  position_weight * |p_spline(t_i) - p_i|^2  +  rotation_weight * |Log(q_i^-1 q_spline(t_i))|^2
// + jerk_weight         * sum_j dt |(p_{j+3} - 3 p_{j+2} + 3 p_{j+1} - p_j) / dt^3|^2
// + angular_jerk_weight * sum_j dt |(d_{j+3} - 2 d_{j+2} + d_{j+1}) / dt^3|^2,   d_k = Log(R_{k-1}^T R_k)
// over the position knots p_j and the rotation knots R_j. The last two terms are the discrete forms
// of  w_j ∫|da/dt|^2 dt  and  w_aj ∫|dalpha/dt|^2 dt : the k-th derivative of a uniform B-spline is
// the B-spline of the k-th knot differences / dt^k, and d_k / dt is the rotation rate between knots.
// They vanish for constant acceleration and constant angular acceleration (about a fixed axis), so
// they leave smooth motion alone, give sparse waypoints the minimum-jerk path through them, and damp
// noise. (A jerk rather than an acceleration penalty: its natural boundary condition frees the
// acceleration at both ends, where an acceleration penalty would pull it towards zero.) As a smoothing
// spline, the fit passes frequencies below about
//   omega_c = (pose rate [Hz] * position_weight / jerk_weight)^(1/6)  [rad/s]
// (likewise for rotation): 77 rad/s (12 Hz) with the defaults for 200 Hz poses, i.e. no visible
// smoothing of dense data. To smooth noisy poses (sigma per axis), raise jerk_weight: the remaining
// noise is about sigma sqrt(omega_c / (3.6 f)) in position and sigma sqrt(omega_c^5 / (18 f)) in
// acceleration. Within about N/2 knot spacings of either end the data constrain the derivatives
// less (only one side is observed); expect the largest acceleration errors there.
//
// Rotation knots are initialised by slerp between the (sign-consistent) input quaternions at the knot
// centres, position knots by linear interpolation; Ceres (Levenberg-Marquardt, sparse normal
// Cholesky, one thread: deterministic) refines them.
#pragma once

#include <cstddef>
#include <cstdint>

#include "trajectories/spline.h"
#include "trajectories/timed_pose.h"

namespace palsim::trajectories {

/// |q| of an input pose must lie within 1 ± this; such quaternions are normalised, others rejected.
inline constexpr double kFitQuaternionNormTolerance = 1e-2;

struct FitOptions {
  double knot_spacing_s = 0.05;       ///< largest knot spacing [s], in [0.001, 10]
  double position_weight = 1e6;       ///< [1/m^2]; 1e6 = "1 mm costs 1"
  double rotation_weight = 1e6;       ///< [1/rad^2]; 1e6 = "1 mrad costs 1"
  double jerk_weight = 1e-3;          ///< [s^5/m^2], >= 0
  double angular_jerk_weight = 1e-3;  ///< [s^5/rad^2], >= 0
  int max_iterations = 50;            ///< Levenberg-Marquardt iterations, in [1, 10000]
  /// Throws TrajectoryError naming the field ("FitOptions.knot_spacing_s ...") when out of range.
  void validate() const;
};

/// What the fit did, for logs and tests. Errors are those of the fitted spline at the input stamps.
struct FitSummary {
  std::size_t num_poses = 0;
  std::size_t num_knots = 0;
  std::int64_t knot_spacing_ns = 0;
  double position_rms_m = 0, position_max_m = 0;
  double rotation_rms_rad = 0, rotation_max_rad = 0;
  int iterations = 0;      ///< Levenberg-Marquardt steps taken (successful or not)
  bool converged = false;  ///< Ceres reported convergence (false: stopped at max_iterations)
};

/// Fits a spline of order N to poses (T_world_body with strictly increasing t_ns; >= 2 of them).
/// Throws TrajectoryError naming the element ("waypoint 7: t = ... not after waypoint 6 t = ...") on
/// fewer than 2 poses, non-increasing stamps, non-finite values or a non-unit quaternion (beyond
/// kFitQuaternionNormTolerance), and on invalid options. summary: optional, filled on success.
template <int N>
UniformSplineSE3<N> fitSpline(const PoseList& poses, const FitOptions& options,
                              FitSummary* summary = nullptr);

/// fitSpline for the default Trajectory (order 6).
Trajectory fitTrajectory(const PoseList& poses, const FitOptions& options = {},
                         FitSummary* summary = nullptr);

extern template UniformSplineSE3<4> fitSpline<4>(const PoseList&, const FitOptions&, FitSummary*);
extern template UniformSplineSE3<5> fitSpline<5>(const PoseList&, const FitOptions&, FitSummary*);
extern template UniformSplineSE3<6> fitSpline<6>(const PoseList&, const FitOptions&, FitSummary*);

}  // namespace palsim::trajectories
