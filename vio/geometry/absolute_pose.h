// Camera pose from unit bearings of known world points (PnP on the sphere): RANSAC with a minimal
// solver (OpenGV's P3P, or EPnP written on bearings), then Levenberg-Marquardt on the inliers with the
// tangent-plane residual of each observed bearing. Used by the initialization (SfM) to place frames
// against triangulated points.
//
// Frames: X_world = R_world_cam X_cam + t_world_cam (the camera's pose in the world; t_world_cam is
// the camera centre). Bearings are unit vectors in the camera frame and may have z <= 0.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <vector>

namespace palsim::vio {

struct AbsolutePoseOptions {
  /// Minimal solver inside RANSAC. kKneip, kGao: OpenGV's P3P (4 points per hypothesis: 3 for the
  /// solver, 1 to choose among its up to 4 solutions). kEPnP: EPnP on 6 points, implemented here on
  /// tangent-plane rows (OpenGV's EPnP divides by the bearing's z); it needs non-coplanar points.
  enum class Solver { kKneip, kGao, kEPnP };
  Solver solver = Solver::kKneip;
  /// Angular inlier threshold [rad], in (0, pi/2]: the angle between the observed bearing f and the
  /// predicted one P/|P|, P = R_cam_world X + t_cam_world, must be below it. (Inside OpenGV's
  /// AbsolutePoseSacProblem this is its distance 1 - f·P/|P| compared with 1 - cos(threshold_rad).)
  /// A point behind the camera (f·P < 0) is more than 90 deg off and never an inlier. The default
  /// 1 deg is twice the relative-pose default because the world points are themselves estimates
  /// (triangulated), whose error adds to the bearing noise.
  double threshold_rad = 1.0 * M_PI / 180;
  /// RANSAC stops once an outlier-free sample has been drawn with this probability, in (0, 1).
  double probability = 0.999;
  /// Upper bound on RANSAC hypotheses (>= 1). An iteration count, never a time budget.
  int max_iterations = 500;
  /// Seed of the sampling (SplitMix64): the same input and seed give bit-identical output.
  std::uint64_t seed = 1;
  /// Refine on the inliers: Levenberg-Marquardt on SO(3) x R³ minimizing Σ |B(f) (P/|P| - f)|²
  /// (B = tangentBasis), then re-classify all points (up to 3 rounds; a refit is kept only if it
  /// lowers the MSAC score Σ min(1 - f·P/|P|, 1 - cos(threshold_rad)) over all points).
  bool refine = true;

  /// Throws std::invalid_argument naming the field and what was expected.
  void validate() const;
};

struct AbsolutePose {
  /// false: fewer correspondences than one hypothesis needs, or no consensus of at least that many
  /// (a normal result, not an error). The pose is then the identity.
  bool ok = false;
  Eigen::Matrix3d R_world_cam = Eigen::Matrix3d::Identity();  ///< X_world = R_world_cam X_cam + t_world_cam
  Eigen::Vector3d t_world_cam = Eigen::Vector3d::Zero();      ///< the camera centre in the world [m]
  std::vector<std::uint8_t> inliers;  ///< one per correspondence, 1 = inlier under the returned pose
  int num_inliers = 0;
  int iterations = 0;  ///< RANSAC hypotheses evaluated
};

/// Estimates the camera pose from correspondences f_cam[k] (unit bearing, camera frame) <->
/// p_world[k] (point, world frame, metres). Sizes must match, bearings must be finite with |f| = 1
/// within 1e-6 and points finite (else std::invalid_argument); options.validate() is called.
AbsolutePose estimateAbsolutePose(const std::vector<Eigen::Vector3d>& f_cam,
                                  const std::vector<Eigen::Vector3d>& p_world,
                                  const AbsolutePoseOptions& options);

}  // namespace palsim::vio
