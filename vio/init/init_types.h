// The input of the initialization (vio/init): one window of frames with their bearings and the IMU
// pre-integrated between them, and the options of every step. Shared by the SfM (sfm.h), the
// visual-inertial alignment (vi_alignment.h) and the entry point (initializer.h).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

namespace palsim::vio {

class Preintegration;  // vio/imu/preintegration.h

/// One (track id, unit bearing in the camera frame) per feature, sorted by strictly increasing id.
/// A bearing may point behind the image plane (z < 0) or lie on it (z = 0).
using FrameFeatures = std::vector<std::pair<std::int64_t, Eigen::Vector3d>>;

/// One frame of the window.
struct InitFrame {
  std::int64_t t_imu_ns = 0;  ///< frame time on the IMU clock [ns] (t_image + td), increasing
  FrameFeatures features;     ///< (track id, unit bearing in camera), sorted by id
  /// The IMU pre-integrated from the previous frame's time to this one's (nullptr for frames[0],
  /// required for every later frame). Any linearization bias; it is copied and re-propagated with
  /// the estimated gyro bias, never modified.
  std::shared_ptr<const Preintegration> imu;
};

/// Options of the initialization. Defaults and the measurements behind them: vio/init/README.md.
struct InitOptions {
  // ---- Choice of the SfM pair (frame l, last frame) --------------------------------------------
  /// Mean rotation-compensated parallax [deg] that the pair (l, last) needs: over the relative-pose
  /// inliers, the mean of angle(f_last, R_last_l f_l) with R_last_l from the RANSAC. The oldest frame
  /// l that reaches it is taken. In (0, 90). 2 deg = 100 sigma of the tracker's 0.02 deg noise:
  /// above it the SfM adds less to the scale error than a 1 s window of ADIS16448 IMU noise
  /// (measured; below it the vision share grows ~1/parallax^1.5). Scale it with the bearing noise.
  double min_parallax_deg = 2.0;
  /// Features common to l and the last frame the pair needs (>= 8, the relative pose's sample).
  int min_common_features = 30;

  // ---- Two-view pose, PnP, triangulation -----------------------------------------------------
  /// Inlier threshold of the two-view RANSAC [deg] (the Sampson angular error, vio/geometry), and
  /// the largest angular error an observation may keep after the bundle adjustment. In (0, 90).
  double ransac_threshold_deg = 0.5;
  /// Inlier threshold of the PnP RANSAC [deg]: larger than the two-view one because the world
  /// points are themselves estimates (vio/geometry's default ratio). In (0, 90).
  double pnp_threshold_deg = 1.0;
  /// A point is triangulated only when two of its rays (rotation-compensated) are at least this far
  /// apart [deg]. In [0, 90). 0.5 deg = 25 sigma at 0.02 deg (depth error ~6 % before the BA);
  /// at low pair parallax it keeps ~70 % more points than 1 deg, for a smaller scale error.
  double min_triangulation_parallax_deg = 0.5;
  /// Points the pair must triangulate (in front of both cameras) for the SfM to go on (>= 6).
  int min_sfm_points = 20;
  /// PnP inliers a frame needs to get a pose (>= 6).
  int min_pnp_inliers = 15;
  /// Seed of the RANSAC samplers (SplitMix64): the same input and seed give bit-identical output.
  std::uint64_t seed = 1;

  // ---- Bundle adjustment ------------------------------------------------------------------------
  /// Angular noise of one bearing per tangent axis [rad] (the tracker's measured 0.02 deg). Whitens
  /// the tangent-plane residual, so the BA cost is in chi² units and the robust loss is in sigmas.
  /// Set it to the real noise: it places the Huber corner.
  double bearing_sigma_rad = 0.02 * M_PI / 180;
  /// Huber corner of the bearing residual, in units of bearing_sigma_rad (> 0).
  double huber_sigmas = 3.0;
  /// Levenberg-Marquardt iterations per bundle adjustment (>= 1; an iteration count, never a time).
  /// The BA runs twice at most: once, and once more after outlier observations are removed.
  int ba_max_iterations = 50;

  // ---- Visual-inertial alignment ---------------------------------------------------------------
  double g_norm = 9.81;  ///< |g| of the world [m/s²], > 0
  /// The unconstrained linear solve must find | |g| - g_norm | <= this [m/s²] (>= 0), else the
  /// alignment is rejected (the motion does not separate gravity from acceleration, or vision and
  /// IMU disagree). Good windows measure <= 0.08; it catches gross failures, not a 10 % scale error
  /// (the parallax gate protects the scale).
  double max_g_norm_error = 0.2;
  /// The scale's relative standard deviation from the alignment's own residual must be at most
  /// this (> 0; vi_alignment.h step 4). Good windows measure ~0.002; 0.02 rejects windows whose
  /// scale the noise decides.
  double max_scale_rel_sigma = 0.02;

  /// Throws std::invalid_argument naming the field, its value and what was expected.
  void validate() const;
};

}  // namespace palsim::vio
