// Trajectory error metrics as the LF-VIO paper reports them (DESIGN.md §5): ATE after an alignment
// of the estimate to the ground truth, and RPE over sub-trajectories of a fraction of the path. The
// conventions are those of rpg_trajectory_evaluation (Zhang & Scaramuzza, IROS 2018), the tool the
// paper's units come from; where this file differs from it, it says so.
//
// Both inputs are T_world_body poses with strictly increasing stamps. "gt world" and "est world"
// are different frames: the alignment S_gt_est (a similarity, p_gt = s R p_est + t) maps the
// estimate's world into the ground truth's.
//
//  0. Clocks: every estimate stamp is moved to the ground truth's clock first,
//     t = t_est + est_time_offset_ns. Estimators that stamp a pose with its image's time (LF-VIO,
//     VINS-Mono) need the camera-IMU offset td there (t_imu = t_cam + td); palsim's own VIO already
//     writes IMU-clock stamps (offset 0). Everything below, est_aligned included, is on the ground
//     truth's clock.
//  1. Association: every estimate pose is paired with the ground-truth pose nearest in time, if
//     that is at most max_dt_ns away (ties go to the earlier one); other estimate poses are
//     dropped. No interpolation: a 200 Hz ground truth is at most 2.5 ms off.
//  2. Alignment on the matched positions only:
//     - kNone:   identity.
//     - kPosYaw: translation + rotation about the world z axis: the yaw that best aligns the xy
//                coordinates after both point sets are centred, in closed form. The right choice
//                for VIO, whose roll and pitch are observable through gravity.
//     - kSE3:    rotation + translation (Umeyama 1991, without scale).
//     - kSim3:   rotation + translation + scale (Umeyama 1991); for monocular estimates.
//  3. ATE: e_k = |p_gt_k - (s R p_est_k + t)| over the matched poses; RMSE, mean, median, min, max.
//  4. RPE. The lengths are d = fraction * L with L the path length of the WHOLE ground-truth list
//     as given (sum of the distances between consecutive positions), not of the matched part: an
//     estimate that starts late or stops early is scored at the same lengths as a complete one
//     (rpg takes L from the raw ground-truth file too). The pairs are found along the MATCHED
//     ground truth: for every start pose i the end pose j > i is the one whose matched
//     ground-truth path distance d_ij from i is closest to d; the pair counts if
//     |d_ij - d| <= tolerance * d. So a length longer than the matched path has no pair. With the
//     relative motions A = T_gt_i^-1 T_gt_j and B = T_est_i^-1 T_est_j, the error is E = A^-1 B and
//        RPEt = |t(E)| / d_ij * 100   [%]        RPEr = angle(E) / d_ij   [deg/m]
//     normalised by the pair's actual ground-truth path distance d_ij (within ±tolerance of d),
//     so that a 2 % scale error gives exactly 2 % on a straight path; rpg divides by the nominal d
//     instead (and truncates d to centimetres), which agrees to the pose spacing for dense poses.
//     RPE is invariant to a rigid alignment; for kSim3 the estimate is scaled first (all
//     alignments are applied to the estimate, which for rigid ones changes nothing).
//     Per length: mean, RMSE, min, max and the number of pairs.
//     Headline RPEt / RPEr: the mean over ALL pairs of ALL lengths pooled together (rpg's overall
//     relative error), so a length with many pairs weighs more than one with few. The mean of the
//     per-length means (palsim's headline before) is kept beside it as rpe_t_pct_length_mean /
//     rpe_r_deg_per_m_length_mean; the two differ whenever the lengths have unequal pair counts
//     (short lengths have more) and unequal mean errors (short lengths usually have larger ones).
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <iterator>
#include <optional>
#include <string>
#include <vector>

#include "trajectories/timed_pose.h"

namespace palsim::trajectories {

enum class Alignment { kNone, kPosYaw, kSE3, kSim3 };

/// "none", "posyaw", "se3", "sim3".
std::string alignmentName(Alignment align);
/// The inverse of alignmentName; std::nullopt for anything else.
std::optional<Alignment> parseAlignment(const std::string& name);

/// The LF-VIO paper's RPE lengths: 10, 20, 30, 40 and 50 % of the ground-truth path.
inline constexpr double kDefaultRpeFractions[] = {0.1, 0.2, 0.3, 0.4, 0.5};

struct EvalOptions {
  Alignment align = Alignment::kPosYaw;
  /// Largest |t_est - t_gt| of an associated pair [ns]; >= 0.
  std::int64_t max_dt_ns = 20'000'000;
  /// RPE sub-trajectory lengths as fractions of the ground-truth path length; each in (0, 1].
  /// (Built from an array, not an initializer list, which trips GCC 12's -Wdangling-pointer.)
  std::vector<double> rpe_fractions =
      std::vector<double>(std::begin(kDefaultRpeFractions), std::end(kDefaultRpeFractions));
  /// A pose pair counts for length d when its ground-truth path distance is within d * (1 ± this);
  /// in (0, 1). (rpg: max_dist_diff = 0.2 d.)
  double rpe_tolerance = 0.2;
  /// Added to every estimate stamp before association [ns] (step 0): t_gt_clock = t_est + this.
  /// td for an estimate stamped on the camera clock; |value| <= 1e15 (about 11 days).
  std::int64_t est_time_offset_ns = 0;

  /// Throws std::invalid_argument naming the field and what was expected.
  void validate() const;
};

/// Indices of an associated (ground truth, estimate) pair.
struct PosePair {
  std::size_t gt_index = 0;
  std::size_t est_index = 0;
};

/// A similarity p_gt = scale * R_gt_est * p_est + t_gt_est (scale = 1 for kNone/kPosYaw/kSE3).
struct SimilarityTransform {
  Eigen::Matrix3d R_gt_est = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_gt_est = Eigen::Vector3d::Zero();
  double scale = 1.0;

  Eigen::Vector3d apply(const Eigen::Vector3d& p_est) const { return scale * (R_gt_est * p_est) + t_gt_est; }
  /// The estimate pose mapped into the ground-truth world: position as apply(), orientation
  /// R_gt_est * R_est_body.
  TimedPose apply(const TimedPose& pose_est) const;
};

/// Statistics of a set of non-negative errors; all 0 when count == 0.
struct ErrorStats {
  std::size_t count = 0;
  double rmse = 0, mean = 0, median = 0, min = 0, max = 0;
};

/// RPE at one sub-trajectory length.
struct RpeLength {
  double fraction = 0;       ///< of the ground-truth path length
  double length_m = 0;       ///< nominal d [m]
  ErrorStats trans_pct;      ///< RPEt [%]; trans_pct.count = number of pose pairs
  ErrorStats rot_deg_per_m;  ///< RPEr [deg/m]
  /// Every pair's error, in the order of the pairs' start poses (trans_pct.count of each): the
  /// samples of rpg_trajectory_evaluation's per-length boxplots.
  std::vector<double> trans_pct_pairs, rot_deg_per_m_pairs;
};

struct EvalResult {
  Alignment align = Alignment::kPosYaw;
  std::int64_t est_time_offset_ns = 0;  ///< the clock shift applied to the estimate (step 0)
  std::vector<PosePair> matches;        ///< in estimate order
  SimilarityTransform S_gt_est;         ///< the alignment found
  double gt_path_length_m = 0;          ///< L: path length of the whole ground-truth list (RPE lengths)
  double matched_gt_path_length_m = 0;  ///< path length of the matched ground-truth positions

  PoseList gt_matched;               ///< gt[matches[k].gt_index]
  PoseList est_aligned;              ///< S_gt_est applied to est[matches[k].est_index], stamps shifted
  std::vector<double> ate_errors_m;  ///< e_k per match
  ErrorStats ate_m;                  ///< ATE [m]

  std::vector<RpeLength> rpe;  ///< one per EvalOptions::rpe_fractions, in that order
  /// Every pair of every length pooled (count = the sum of the per-length counts).
  ErrorStats rpe_pooled_trans_pct;
  ErrorStats rpe_pooled_rot_deg_per_m;
  /// The headline RPEt [%] / RPEr [deg/m]: the means of the pooled pairs (step 4); NaN when no
  /// length has a pair (a ground truth that does not move, too few poses).
  double rpe_t_pct = 0;
  double rpe_r_deg_per_m = 0;
  /// Means over the lengths with count > 0 of the per-length means; NaN when no length has a pair.
  double rpe_t_pct_length_mean = 0;
  double rpe_r_deg_per_m_length_mean = 0;
};

/// Step 1 above: est poses paired with their nearest gt pose within max_dt_ns. Both lists must
/// have strictly increasing stamps (TrajectoryError otherwise).
std::vector<PosePair> associate(const PoseList& gt, const PoseList& est, std::int64_t max_dt_ns);

/// Step 2 above on matched positions (column k of p_gt belongs to column k of p_est).
/// TrajectoryError when the points cannot determine the alignment: fewer than 3 points for
/// kSE3/kSim3, fewer than 2 for kPosYaw, or an estimate whose points all coincide for kSim3.
/// Collinear points are accepted (the rotation about the line does not change any error).
SimilarityTransform alignPositions(const Eigen::Matrix3Xd& p_gt, const Eigen::Matrix3Xd& p_est,
                                   Alignment align);

/// Statistics of errors (any order).
ErrorStats errorStats(std::vector<double> errors);

/// Path length of the positions in list order [m] (0 for fewer than 2 poses).
double pathLength(const PoseList& poses);

/// Steps 0-4. TrajectoryError when fewer than 3 poses are matched or an input is not strictly
/// increasing in time; std::invalid_argument from options.validate().
EvalResult evaluate(const PoseList& gt, const PoseList& est, const EvalOptions& options = {});

}  // namespace palsim::trajectories
