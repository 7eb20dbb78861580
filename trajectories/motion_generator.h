// Motion generators: PALVIO-like handheld/drone motion inside a room, and timed waypoints.
//
// generatePalvioMotion builds the knots of a Trajectory (order 6, valid range [0, >= duration]) from
// three seeded random processes, all in the world frame of DESIGN.md §2 (z up):
//  - Position: a pursuit of random targets on the floor area (shrunk by wall_margin_m) at heights in
//    [z_min_m, z_max_m]: each leg cruises at a random speed in [0.55, 1] * max_speed_mps, turns and
//    brakes with at most max_accel_mps2, and switches to the next target before reaching the current
//    one. The knots are the pursuit's positions, one per knot spacing. Every knot lies in the region
//    and consecutive knots are at most max_speed * dt apart, so by the convex-hull property of
//    B-splines (spline.h) the whole trajectory stays in the region and |v| <= max_speed_mps at every
//    instant, exactly. Likewise |a| <= max_accel_mps2 (the knots' second differences are the
//    pursuit's velocity changes), unless a knot had to be clamped back into the region, which the
//    target area (shrunk by up to 0.75 m, about the braking distance) and the braking avoid.
//  - Yaw: the integral of a yaw rate that moves smoothly between Gaussian random levels (one every
//    0.8 .. 2.5 s), so there are calm stretches and fast turns.
//  - Roll/pitch: a random hand wobble (three sinusoids of 0.1 .. 0.8 Hz per axis) as a horizontal
//    rotation vector in the yaw frame: R_knot = Rz(yaw) Exp([wx, wy, 0]).
// The rotation scales are then repaired on the spline itself, checked every 5 ms: the peak of
// |omega_body.z| (the gyroscope's z) is brought into [0.97, 0.995] * yaw_rate_peak_radps, and the tilt
// (angle between body z and world z) below 0.995 * max_tilt_deg (the wobble is also calmed when it
// alone would put more than a small yaw-rate peak on omega_z); the 0.5 % margin covers what can
// happen between two 5 ms samples (< 1e-4 relative for these slow signals). If that does not
// converge it throws TrajectoryError; the region and speed limits are checked too (a failure there
// would be a bug and aborts).
// With start_still_s > 0 the body rests for that long (exactly: zero velocity and rate), then the
// motion ramps in over 1 s (speed, yaw rate and wobble scaled by a smoothstep).
// Deterministic: the same options give the same knots on every platform with the same libm; the
// random draws come from a project-owned splitmix64 generator with Box-Muller Gaussians.
#pragma once

#include <cstdint>

#include "trajectories/fit.h"
#include "trajectories/spline.h"
#include "trajectories/timed_pose.h"

namespace palsim::trajectories {

/// Options of generatePalvioMotion. The defaults suit the built-in palvio_room (scenes/palvio_room.h:
/// floor x in [-4, 4], y in [-5, 5]; furniture up to ~1 m from the walls).
struct PalvioMotionOptions {
  double duration_s = 60.0;  ///< [s], in [1, 3600]; the valid range is [start, >= start + duration]
  /// Time of the first pose [s], in [0, 1e6]. Not 0 by default: ROS (bags) cannot store time 0, and
  /// many VIO front ends treat a zero stamp as "none yet".
  double start_time_s = 1.0;
  std::uint64_t seed = 1;    ///< every random draw comes from this
  double x_min_m = -4.0;     ///< floor area, world frame [m]: x in [x_min, x_max], y in [y_min, y_max]
  double x_max_m = 4.0;
  double y_min_m = -5.0;
  double y_max_m = 5.0;
  double wall_margin_m = 1.2;  ///< the body stays this far inside the floor area [m], >= 0.5; at least
                               ///< 0.5 m of free width must remain in x and y
  double z_min_m = 1.0;        ///< height band of the body [m], z_min <= z_max
  double z_max_m = 1.8;
  double max_speed_mps = 1.5;        ///< |v| limit at every instant [m/s], in (0, 5]
  double max_accel_mps2 = 1.5;       ///< the pursuit's acceleration limit [m/s^2], in (0, 10]; also
                                     ///< |a| at every instant unless the pursuit hit the region's edge
  double yaw_rate_peak_radps = 1.5;  ///< max |omega_body.z| [rad/s], in (0, 5]; reached to within 3 %
  double max_tilt_deg = 8.0;         ///< roll/pitch limit: angle of body z from world z [deg], in [0, 30]
  double knot_spacing_s = 0.05;      ///< [s], in [0.01, 0.2] (so one knot step turns by <= 1 rad)
  double start_still_s = 0.0;        ///< rest at the start [s], in [0, duration - 1]
  /// Throws TrajectoryError naming the field ("PalvioMotionOptions.wall_margin_m ...") when invalid.
  void validate() const;
};

/// Extremes of a trajectory sampled every step_ns over its valid range (both ends included).
struct MotionExtremes {
  Eigen::Vector3d p_min_m = Eigen::Vector3d::Zero();  ///< component-wise min of p_world_body
  Eigen::Vector3d p_max_m = Eigen::Vector3d::Zero();  ///< component-wise max of p_world_body
  double speed_max_mps = 0;                           ///< max |v_world|
  double accel_max_mps2 = 0;                          ///< max |a_world|
  double tilt_max_deg = 0;                            ///< max angle between body z and world z
  double yaw_rate_max_radps = 0;                      ///< max |omega_body.z|
  double omega_max_radps = 0;                         ///< max |omega_body|
};
MotionExtremes measureMotion(const Trajectory& trajectory, std::int64_t step_ns = 5'000'000);

/// The PALVIO-like trajectory of the options (see the top of this file). Throws TrajectoryError on
/// invalid options or when the constraints cannot be met.
Trajectory generatePalvioMotion(const PalvioMotionOptions& options);

/// A trajectory through timed waypoints: the spline fit of fit.h (minimum-jerk between them).
struct WaypointsSpec {
  PoseList waypoints;  ///< T_world_body at strictly increasing t_ns; at least 2
  FitOptions fit;
};
/// fitTrajectory(spec.waypoints, spec.fit); its errors name the waypoint ("waypoint 3: ...").
Trajectory trajectoryFromWaypoints(const WaypointsSpec& spec);

}  // namespace palsim::trajectories
