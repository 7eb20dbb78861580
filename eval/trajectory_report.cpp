// Table, JSON and summary line of a trajectory evaluation (trajectory_report.h).
#include "eval/trajectory_report.h"

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <vector>

namespace palsim::eval {

namespace tj = trajectories;

namespace {

nlohmann::ordered_json statsJson(const tj::ErrorStats& s) {
  return {{"count", s.count},   {"rmse", s.rmse}, {"mean", s.mean},
          {"median", s.median}, {"min", s.min},   {"max", s.max}};
}

std::string format(const char* fmt, auto... args) {
  char buf[512];
  std::snprintf(buf, sizeof buf, fmt, args...);
  return buf;
}

}  // namespace

double yawDeg(const Eigen::Matrix3d& R) { return std::atan2(R(1, 0), R(0, 0)) * 180.0 / std::numbers::pi; }

double angleDeg(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle() * 180.0 / std::numbers::pi; }

std::string trajectorySummaryLine(const tj::EvalResult& r) {
  return format("ATE_m=%.6g RPEt_pct=%.6g RPEr_deg_per_m=%.6g", r.ate_m.rmse, r.rpe_t_pct, r.rpe_r_deg_per_m);
}

std::string trajectoryTable(const tj::EvalResult& r, const tj::EvalOptions& eo) {
  const tj::SimilarityTransform& S = r.S_gt_est;
  std::string t;
  t += format("matched poses     %zu (nearest stamp within %.6g s)\n", r.matches.size(),
              static_cast<double>(eo.max_dt_ns) * 1e-9);
  t += format("alignment         %s: yaw %.4f deg, rotation %.4f deg, t = (%.4f, %.4f, %.4f) m, scale %.6f\n",
              tj::alignmentName(r.align).c_str(), yawDeg(S.R_gt_est), angleDeg(S.R_gt_est), S.t_gt_est.x(),
              S.t_gt_est.y(), S.t_gt_est.z(), S.scale);
  t += format(
      "gt path length    %.3f m (the whole ground truth: RPE lengths are fractions of it); matched "
      "part %.3f m\n",
      r.gt_path_length_m, r.matched_gt_path_length_m);
  t += format("ATE [m]           rmse %.6g  mean %.6g  median %.6g  max %.6g\n", r.ate_m.rmse, r.ate_m.mean,
              r.ate_m.median, r.ate_m.max);
  t += format("RPE (pairs within +-%.0f %% of d)   |        RPEt [%%]          |      RPEr [deg/m]\n",
              eo.rpe_tolerance * 100);
  t += "  length      d [m]    pairs |   mean    rmse     max   |   mean    rmse     max\n";
  for (const tj::RpeLength& l : r.rpe) {
    if (l.trans_pct.count == 0) {
      t += format("  %5.1f %%  %8.3f  %7zu |  (no pose pair this far apart)\n", l.fraction * 100, l.length_m,
                  l.trans_pct.count);
      continue;
    }
    t += format("  %5.1f %%  %8.3f  %7zu | %7.4f %7.4f %7.4f  | %7.4f %7.4f %7.4f\n", l.fraction * 100,
                l.length_m, l.trans_pct.count, l.trans_pct.mean, l.trans_pct.rmse, l.trans_pct.max,
                l.rot_deg_per_m.mean, l.rot_deg_per_m.rmse, l.rot_deg_per_m.max);
  }
  const tj::ErrorStats& pt = r.rpe_pooled_trans_pct;
  const tj::ErrorStats& pr = r.rpe_pooled_rot_deg_per_m;
  t += format("  all pairs pooled   %7zu | %7.4f %7.4f %7.4f  | %7.4f %7.4f %7.4f   <- RPEt, RPEr\n",
              pt.count, r.rpe_t_pct, pt.rmse, pt.max, r.rpe_r_deg_per_m, pr.rmse, pr.max);
  t += format("  mean of the per-length means  RPEt %.4f %%  RPEr %.4f deg/m  (not the headline)\n",
              r.rpe_t_pct_length_mean, r.rpe_r_deg_per_m_length_mean);
  return t;
}

nlohmann::ordered_json trajectoryJson(const tj::EvalResult& r, const tj::EvalOptions& eo,
                                      std::size_t gt_poses, std::size_t est_poses, std::int64_t t0_ns) {
  using J = nlohmann::ordered_json;
  J rows = J::array();
  for (const tj::RpeLength& l : r.rpe) {
    rows.push_back({{"fraction", l.fraction},
                    {"length_m", l.length_m},
                    {"count", l.trans_pct.count},
                    {"trans_pct", statsJson(l.trans_pct)},
                    {"rot_deg_per_m", statsJson(l.rot_deg_per_m)},
                    {"pairs_trans_pct", l.trans_pct_pairs},
                    {"pairs_rot_deg_per_m", l.rot_deg_per_m_pairs}});
  }
  auto xyz = [](const Eigen::Vector3d& p) { return J::array({p.x(), p.y(), p.z()}); };
  J t_s = J::array(), gt_p = J::array(), est_p = J::array();
  for (std::size_t k = 0; k < r.gt_matched.size(); ++k) {
    t_s.push_back(static_cast<double>(r.est_aligned[k].t_ns - t0_ns) * 1e-9);
    gt_p.push_back(xyz(r.gt_matched[k].p_world_body));
    est_p.push_back(xyz(r.est_aligned[k].p_world_body));
  }
  const tj::SimilarityTransform& S = r.S_gt_est;
  J R = J::array();
  for (int i = 0; i < 3; ++i) R.push_back({S.R_gt_est(i, 0), S.R_gt_est(i, 1), S.R_gt_est(i, 2)});
  // nlohmann writes NaN as null.
  return {
      {"gt_poses", gt_poses},
      {"est_poses", est_poses},
      {"matched_poses", r.matches.size()},
      {"max_dt_s", static_cast<double>(eo.max_dt_ns) * 1e-9},
      {"est_time_offset_s", static_cast<double>(r.est_time_offset_ns) * 1e-9},
      {"alignment", tj::alignmentName(r.align)},
      {"S_gt_est",
       {{"R", R},
        {"t_m", {S.t_gt_est.x(), S.t_gt_est.y(), S.t_gt_est.z()}},
        {"scale", S.scale},
        {"yaw_deg", yawDeg(S.R_gt_est)},
        {"angle_deg", angleDeg(S.R_gt_est)}}},
      {"gt_path_length_m", r.gt_path_length_m},
      {"matched_gt_path_length_m", r.matched_gt_path_length_m},
      {"ate_m", statsJson(r.ate_m)},
      {"rpe_tolerance", eo.rpe_tolerance},
      {"rpe", rows},
      {"rpe_pooled",
       {{"trans_pct", statsJson(r.rpe_pooled_trans_pct)},
        {"rot_deg_per_m", statsJson(r.rpe_pooled_rot_deg_per_m)}}},
      {"rpe_t_pct", r.rpe_t_pct},
      {"rpe_r_deg_per_m", r.rpe_r_deg_per_m},
      {"rpe_t_pct_length_mean", r.rpe_t_pct_length_mean},
      {"rpe_r_deg_per_m_length_mean", r.rpe_r_deg_per_m_length_mean},
      {"summary",
       {{"ATE_m", r.ate_m.rmse}, {"RPEt_pct", r.rpe_t_pct}, {"RPEr_deg_per_m", r.rpe_r_deg_per_m}}},
      {"per_pose",
       {{"t0_ns", t0_ns},
        {"t_s", t_s},
        {"gt_p_m", gt_p},
        {"est_aligned_p_m", est_p},
        {"ate_err_m", r.ate_errors_m}}},
  };
}

}  // namespace palsim::eval
