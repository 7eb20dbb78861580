// Initialization of the VIO from one window of frames (DESIGN.md §7, `init`): vision-only SfM on
// unit bearings (sfm.h), then visual-inertial alignment (vi_alignment.h): gyroscope bias, gravity,
// metric scale and velocities; the result is rotated into the gravity-aligned world.
//
// Frames: world z up, g_world = (0, 0, -g_norm); the world's origin is frames[0]'s body and the yaw
// of frames[0]'s body is 0 (yaw = atan2(R(1,0), R(0,0)) of R_world_body, the ZYX convention). Body =
// IMU axes. Extrinsics X_body = R_body_cam X_cam + p_body_cam.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "vio/imu/preintegration.h"
#include "vio/init/init_types.h"

namespace palsim::vio {

struct InitResult {
  /// false: the window does not initialize (too little parallax, too few points, a frame without a
  /// pose, |g| off, scale <= 0, ...); `reason` says why. A normal result: slide and try again.
  bool ok = false;
  std::string reason;
  // One per frame, in the gravity-aligned world described at the top of this file:
  std::vector<Eigen::Quaterniond> q_world_body;
  std::vector<Eigen::Vector3d> p_world_body;      ///< [m]; p_world_body[0] = 0
  std::vector<Eigen::Vector3d> v_world;           ///< body velocity in world axes [m/s]
  Eigen::Vector3d b_g = Eigen::Vector3d::Zero();  ///< gyroscope bias [rad/s], body axes (estimated)
  Eigen::Vector3d b_a = Eigen::Vector3d::Zero();  ///< accelerometer bias: 0 (not observable here)
  /// Triangulated points, by track id, in the world [m]: each seen by >= 2 frames, in front of every
  /// camera that keeps its observation, with an angular error <= ransac_threshold_deg there.
  std::map<std::int64_t, Eigen::Vector3d> landmarks_world;
  double scale = 0;              ///< metres per SfM unit (the SfM's l-last baseline is 1 unit)
  int pair_frame = -1;           ///< l, the frame of the SfM pair (l, last)
  double pair_parallax_deg = 0;  ///< its mean rotation-compensated parallax to the last frame

  // Diagnostics (filled as far as the attempt got).
  double max_parallax_deg = 0;     ///< largest mean parallax of any candidate pair
  double ba_rms_rad = 0;           ///< RMS angular error of the SfM observations after the BA
  int ba_iterations = 0;           ///< LM iterations of the BA (both runs)
  double g_norm_linear = 0;        ///< |g| of the unconstrained linear alignment [m/s²]
  double gyro_rms_rad_before = 0;  ///< vision vs gyro rotation residual RMS, before / after b_g
  double gyro_rms_rad_after = 0;
};

/// Initializes from `frames` (the window, oldest first; at least 4 frames, fewer -> ok = false).
///
/// frames[k].features: sorted by strictly increasing track id, finite unit bearings (|f| within
/// 1e-6 of 1); frames[k].imu set for every k >= 1, spanning t_imu_ns[k-1] .. t_imu_ns[k] (its dtS()
/// within 1 µs of the frame spacing); t_imu_ns strictly increasing. R_body_cam a rotation (within
/// 1e-6), p_body_cam finite [m]. Violations throw std::invalid_argument naming the frame and field;
/// so does an invalid option (options.validate()).
///
/// Deterministic: the same input gives bit-identical output (seeded RANSAC, one-thread Ceres,
/// iteration budgets only).
InitResult initialize(const std::vector<InitFrame>& frames, const Eigen::Matrix3d& R_body_cam,
                      const Eigen::Vector3d& p_body_cam, const InitOptions& options);

}  // namespace palsim::vio
