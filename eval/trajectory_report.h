// The trajectory part of a report, shared by `palsim eval` and the VIO report (vio_report.h): the
// figures of a trajectories::EvalResult as a printable table, as JSON (which the plotting script,
// plot.h, draws from) and as the one-line summary.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "trajectories/metrics.h"

namespace palsim::eval {

/// "ATE_m=<rmse> RPEt_pct=<pooled mean> RPEr_deg_per_m=<pooled mean>" (%.6g; "nan" when undefined).
/// The summary line of `palsim eval` and the start of the VIO report's.
std::string trajectorySummaryLine(const trajectories::EvalResult& r);

/// Lines "matched poses", "alignment", path lengths, ATE and the RPE table with the pooled and the
/// mean-of-lengths overall rows; every line ends with '\n'.
std::string trajectoryTable(const trajectories::EvalResult& r, const trajectories::EvalOptions& options);

/// Every figure: pose counts, max_dt_s, est_time_offset_s, alignment (S_gt_est with its yaw and
/// angle), path lengths, ATE stats, the per-length RPE rows, the pooled stats, rpe_t_pct /
/// rpe_r_deg_per_m (pooled, the headline), rpe_t_pct_length_mean / rpe_r_deg_per_m_length_mean and
/// a "summary" object {ATE_m, RPEt_pct, RPEr_deg_per_m}. For the pictures also: in every "rpe" row
/// each pair's error ("pairs_trans_pct" [%], "pairs_rot_deg_per_m" [deg/m], in the order of the
/// pairs' start poses: the samples of rpg_trajectory_evaluation's per-length boxplots), and
/// "per_pose" {t0_ns, t_s, gt_p_m, est_aligned_p_m, ate_err_m}: per matched pose its time in s from
/// t0_ns (the caller's time base: the first ground-truth stamp), the matched ground-truth and the
/// aligned estimate's positions [x, y, z] in the ground-truth world [m], and its ATE error [m].
/// NaN is written as null.
nlohmann::ordered_json trajectoryJson(const trajectories::EvalResult& r,
                                      const trajectories::EvalOptions& options, std::size_t gt_poses,
                                      std::size_t est_poses, std::int64_t t0_ns);

/// Yaw (about world z) and total angle of a rotation [deg], as the reports print them.
double yawDeg(const Eigen::Matrix3d& R);
double angleDeg(const Eigen::Matrix3d& R);

}  // namespace palsim::eval
