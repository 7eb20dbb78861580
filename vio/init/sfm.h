// Vision-only structure from motion on unit bearings over the initialization window: the two-view
// pose of a pair with enough parallax, triangulation and PnP outward from it, then a bundle
// adjustment on the tangent plane of every observed bearing. Scale is arbitrary (the pair's
// baseline is 1); the frame of the result is camera l's.
//
// Frames: X_l = R_l_cam[k] X_cam_k + p_l_cam[k] (camera k's pose in camera l's frame; p_l_cam[k] is
// camera k's centre). Bearings may have z <= 0; nothing divides by z, cheirality is f·X > 0.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "vio/init/init_types.h"

namespace palsim::vio {

struct SfmResult {
  /// false: no pair with enough parallax and common features, too few points, a frame without a
  /// PnP pose, or the BA failed; `reason` says which (a normal result, not an error).
  bool ok = false;
  std::string reason;
  int pair_frame = -1;           ///< l: the frame paired with the last one
  double pair_parallax_deg = 0;  ///< its mean rotation-compensated parallax to the last frame
  /// Largest mean parallax of any candidate l with enough common features (for the reason of a
  /// failure: "too little motion" reports how little).
  double max_parallax_deg = 0;
  /// One per frame: camera k in camera l's frame. R_l_cam[l] = I, p_l_cam[l] = 0,
  /// |p_l_cam[last]| = 1 (the gauge: scale = the pair's baseline).
  std::vector<Eigen::Quaterniond> q_l_cam;
  std::vector<Eigen::Vector3d> p_l_cam;
  /// Triangulated points in camera l's frame (same arbitrary scale), by track id: those with at
  /// least two observations left after the BA's outlier removal, in front of every camera.
  std::map<std::int64_t, Eigen::Vector3d> points_l;
  int num_observations = 0;  ///< observations of points_l used by the final BA
  int ba_iterations = 0;     ///< LM iterations of both BA runs
  double ba_rms_rad = 0;     ///< RMS angular error of those observations after the BA
};

/// Runs the SfM on the features of `frames` (the imu field is not read). frames must hold at least
/// two frames; features must be sorted by strictly increasing id with unit bearings (checked by the
/// caller, initialize()). options.validate() is called.
///
/// Steps:
///  1. Pair: for l = 0, 1, ..., last - 1 with >= min_common_features common tracks: relative pose
///     (vio/geometry estimateRelativePose, RANSAC, ransac_threshold_deg) of l -> last; mean over its
///     inliers of parallaxRad(f_l, f_last, R_last_l). The first (oldest) l whose mean reaches
///     min_parallax_deg and whose inliers triangulate in front of both cameras for at least
///     min_sfm_points points is the pair. Pose of the last camera: R_l_last = R_2_1ᵀ,
///     p_l_last = -R_2_1ᵀ t_2_1 (|t_2_1| = 1).
///  2. Triangulate every track seen by two posed frames (vio/geometry triangulate, all posed views,
///     min_triangulation_parallax_deg; inliers of the pair only for the pair's own points).
///  3. PnP (estimateAbsolutePose, RANSAC, pnp_threshold_deg) for l+1 .. last-1, then l-1 .. 0, each
///     followed by step 2 with the new frame.
///  4. Bundle adjustment (Ceres, Levenberg-Marquardt, DENSE_SCHUR, one thread): residual
///     B(f)(X_cam/|X_cam| - f) / bearing_sigma_rad with B = tangentBasis(f), Huber loss at
///     huber_sigmas; camera poses as quaternion (EigenQuaternionManifold) + position blocks, points
///     in frame l. Gauge: frame l's pose constant; the last frame's position on the sphere
///     |p| = 1 (SphereManifold<3>), which fixes the scale and nothing else. Then observations with
///     an angular error above ransac_threshold_deg (or behind their camera) are dropped, points
///     left with fewer than two observations removed, and the BA runs once more if anything was
///     dropped.
SfmResult solveSfm(const std::vector<InitFrame>& frames, const InitOptions& options);

}  // namespace palsim::vio
