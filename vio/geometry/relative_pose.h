// Two-view relative pose from unit-bearing correspondences: RANSAC on the epipolar constraint with
// a minimal solver from OpenGV, a refit on all inliers on the sphere, and the choice among the four
// decompositions by dot-product cheirality. Used every frame by the front end for outlier rejection
// (often with tiny baselines) and by the initialization for the two-view pose.
//
// Frames: X_2 = R_2_1 X_1 + t_2_1 maps a point from camera frame 1 into camera frame 2. Bearings f1,
// f2 are unit vectors in their camera frames and may have z <= 0; nothing here divides by z.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <vector>

namespace palsim::vio {

struct RelativePoseOptions {
  /// Minimal solver inside RANSAC (OpenGV): Stewenius' or Nistér's five-point method (6 points per
  /// hypothesis: 5 for the solver, 1 to choose among its up to 10 solutions), or the linear
  /// eight-point method (8 points per hypothesis).
  enum class Solver { kStewenius, kNister, kEightPoint };
  Solver solver = Solver::kStewenius;

  /// Angular inlier threshold [rad], in (0, pi/2]. The compared angle is the Sampson angular error
  /// d of the correspondence under the hypothesis (E = [t_2_1]x R_2_1, c = f2ᵀ E f1):
  ///   d = |c| / sqrt(|B(f1) Eᵀ f2|² + |B(f2) E f1|²)      (B = tangentBasis)
  /// = the first-order root-sum-square size of the smallest rotation of f1 and f2 on the sphere that
  /// makes them coplanar with the baseline; exactly, 1/d² = cot²e1 + cot²e2 with e_k the angle
  /// between f_k and the epipolar plane of the other bearing. An inlier has d < threshold_rad.
  /// With isotropic angular noise σ per tangent axis on each bearing, d ~ |N(0, σ²)|, so the
  /// threshold is k σ with a false-rejection rate of erfc(k / sqrt(2)). The default 0.5 deg is
  /// LF-VIO's threshold; for the paper's PAL (0.5 px ~ 0.116 deg) it is k = 4.3.
  double threshold_rad = 0.5 * M_PI / 180;
  /// RANSAC stops once an outlier-free sample has been drawn with this probability, in (0, 1).
  double probability = 0.999;
  /// Upper bound on RANSAC hypotheses (>= 1). An iteration count, never a time budget.
  int max_iterations = 500;
  /// Seed of the sampling (SplitMix64): the same input and seed give bit-identical output.
  std::uint64_t seed = 1;

  /// Throws std::invalid_argument naming the field and what was expected.
  void validate() const;
};

struct RelativePose {
  /// false: fewer correspondences than one hypothesis needs, or no consensus of at least that many
  /// (a normal result, not an error). R_2_1, t_2_1 are then the identity and zero.
  bool ok = false;
  Eigen::Matrix3d R_2_1 = Eigen::Matrix3d::Identity();  ///< X_2 = R_2_1 X_1 + t_2_1
  /// Unit norm (scale is unobservable). Its direction is meaningful only with parallax: for a pure
  /// rotation every t fits, and the one returned is arbitrary.
  Eigen::Vector3d t_2_1 = Eigen::Vector3d::Zero();
  /// One per correspondence, 1 = inlier: d < threshold_rad under the returned (refined) pose. Not
  /// pruned by cheirality, so a rotation-only pair keeps all its consistent points.
  std::vector<std::uint8_t> inliers;
  int num_inliers = 0;
  /// How many inliers triangulate in front of both cameras (f1·X > 0 and f2·(R_2_1 X + t_2_1) > 0)
  /// under the returned pose: the cheirality count that chose it among the four decompositions.
  /// About half the inliers for a pure rotation (the depth sign is noise), nearly all with parallax.
  int num_in_front = 0;
  int iterations = 0;  ///< RANSAC hypotheses evaluated
};

/// Estimates the relative pose of two views.
///
/// f1[k] (camera frame 1) and f2[k] (camera frame 2) are unit bearings of the same point; sizes must
/// match and every vector must be finite with |f| = 1 within 1e-6 (else std::invalid_argument).
/// options.validate() is called.
///
/// Steps: RANSAC (OpenGV's Ransac over its CentralRelativePoseSacProblem, seeded from options.seed,
/// adaptive stop) with the Sampson angular distance above; a Levenberg-Marquardt refit of (R_2_1,
/// t_2_1 on the unit sphere) minimizing Σ d² over the inliers, re-classifying all points after it
/// (up to 3 rounds; a refit is kept only if it lowers the MSAC score Σ min(d², threshold_rad²) over
/// all points); then, of the four decompositions (R, ±t) and (R_t(pi) R, ±t) of the refined
/// E, the one with most inliers in front of both cameras, each inlier triangulated in frame 1 by the
/// midpoint of the two rays and tested with dot products (ties, e.g. a noise-free pure rotation with
/// no parallax at all, go to the candidate with the largest Σ f2·(R f1)).
RelativePose estimateRelativePose(const std::vector<Eigen::Vector3d>& f1,
                                  const std::vector<Eigen::Vector3d>& f2, const RelativePoseOptions& options);

/// The inlier distance used by estimateRelativePose (the Sampson angular error d documented at
/// RelativePoseOptions::threshold_rad), in radians. t_2_1 must have unit norm. A pair at the
/// epipoles of both views gives 0; d can exceed pi/2 (it is unbounded for a gross mismatch).
double epipolarErrorRad(const Eigen::Matrix3d& R_2_1, const Eigen::Vector3d& t_2_1, const Eigen::Vector3d& f1,
                        const Eigen::Vector3d& f2);

}  // namespace palsim::vio
