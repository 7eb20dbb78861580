// Table, JSON, summary line and picture of a trajectory evaluation (trajectory_report.h).
#include "eval/trajectory_report.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <opencv2/imgproc.hpp>
#include <vector>

#include "eval/plot.h"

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
                                      std::size_t gt_poses, std::size_t est_poses) {
  nlohmann::ordered_json rows = nlohmann::ordered_json::array();
  for (const tj::RpeLength& l : r.rpe) {
    rows.push_back({{"fraction", l.fraction},
                    {"length_m", l.length_m},
                    {"count", l.trans_pct.count},
                    {"trans_pct", statsJson(l.trans_pct)},
                    {"rot_deg_per_m", statsJson(l.rot_deg_per_m)}});
  }
  const tj::SimilarityTransform& S = r.S_gt_est;
  nlohmann::ordered_json R = nlohmann::ordered_json::array();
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
  };
}

std::string trajectoryPlotPng(const tj::EvalResult& r, const std::string& title, std::int64_t t0_ns,
                              const std::string& x_label) {
  using namespace plot;
  const int W = 1000, top_h = 760, bottom_h = 330;
  cv::Mat img(top_h + bottom_h, W, CV_8UC3, kWhite);

  putText(img, title, {20, 28}, 0.6, kBlack, 1);
  putText(img,
          format("alignment %s, %zu matched poses, ATE rmse %.4g m, RPEt %.3g %%, RPEr %.3g deg/m",
                 tj::alignmentName(r.align).c_str(), r.matches.size(), r.ate_m.rmse, r.rpe_t_pct,
                 r.rpe_r_deg_per_m),
          {20, 52}, 0.5, kAxis);

  // Gaps in the estimate (a failure, a reset) break the curves instead of drawing a chord: a step
  // longer than 5 times the median step between matched poses.
  std::vector<std::int64_t> steps;
  for (std::size_t k = 1; k < r.est_aligned.size(); ++k)
    steps.push_back(r.est_aligned[k].t_ns - r.est_aligned[k - 1].t_ns);
  std::int64_t median_step = 0;
  if (!steps.empty()) {
    std::nth_element(steps.begin(), steps.begin() + static_cast<std::ptrdiff_t>(steps.size() / 2),
                     steps.end());
    median_step = steps[steps.size() / 2];
  }
  auto gap_before = [&](std::size_t k) {
    return k > 0 && median_step > 0 && r.est_aligned[k].t_ns - r.est_aligned[k - 1].t_ns > 5 * median_step;
  };
  const Eigen::Vector2d kBreak = Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());

  // Top-down view, equal scale on x and y.
  std::vector<Eigen::Vector2d> gt_xy, est_xy;
  double xmin = std::numeric_limits<double>::infinity(), xmax = -xmin, ymin = xmin, ymax = -xmin;
  for (std::size_t k = 0; k < r.gt_matched.size(); ++k) {
    if (gap_before(k)) {
      gt_xy.push_back(kBreak);
      est_xy.push_back(kBreak);
    }
    gt_xy.push_back(r.gt_matched[k].p_world_body.head<2>());
    est_xy.push_back(r.est_aligned[k].p_world_body.head<2>());
    for (const Eigen::Vector2d& p : {gt_xy.back(), est_xy.back()}) {
      xmin = std::min(xmin, p.x());
      xmax = std::max(xmax, p.x());
      ymin = std::min(ymin, p.y());
      ymax = std::max(ymax, p.y());
    }
  }
  const cv::Rect top_area(100, 75, W - 100 - 30, top_h - 75 - 70);
  auto [x0, x1] = paddedRange(xmin, xmax, 1.0);
  auto [y0, y1] = paddedRange(ymin, ymax, 1.0);
  // Widen the tighter axis so one metre is the same number of pixels on both.
  const double m_per_px = std::max((x1 - x0) / top_area.width, (y1 - y0) / top_area.height);
  const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
  const Axes xy{top_area, cx - m_per_px * top_area.width / 2, cx + m_per_px * top_area.width / 2,
                cy - m_per_px * top_area.height / 2, cy + m_per_px * top_area.height / 2};
  xy.drawFrame(img, "x [m] (ground-truth world)", "y [m]");
  xy.polyline(img, gt_xy, kGtColor, 2);
  xy.polyline(img, est_xy, kEstColor, 1);
  cv::circle(img, xy.px(gt_xy.front().x(), gt_xy.front().y()), 5, kGtColor, 2, cv::LINE_AA);  // the start
  cv::circle(img, xy.px(est_xy.front().x(), est_xy.front().y()), 5, kEstColor, 2, cv::LINE_AA);
  legend(img, top_area,
         {{"ground truth", kGtColor}, {"estimate (" + tj::alignmentName(r.align) + " aligned)", kEstColor}});

  // ATE over time.
  std::vector<Eigen::Vector2d> err;
  for (std::size_t k = 0; k < r.ate_errors_m.size(); ++k) {
    if (gap_before(k)) err.push_back(kBreak);
    err.emplace_back(static_cast<double>(r.est_aligned[k].t_ns - t0_ns) * 1e-9, r.ate_errors_m[k]);
  }
  const cv::Rect bottom_area(100, top_h + 10, W - 100 - 30, bottom_h - 10 - 70);
  const double t_begin = std::min(0.0, err.front().x());
  const double t_end = std::max(err.back().x(), t_begin + 1e-3);  // err ends with a point, never a break
  const double e_max = r.ate_m.max > 0 ? r.ate_m.max * 1.1 : 1e-3;
  const Axes te{bottom_area, t_begin, t_end, 0.0, e_max};
  te.drawFrame(img, x_label, "ATE error [m]");
  te.polyline(img, err, kEstColor, 1);
  te.dashedHorizontal(img, r.ate_m.rmse, kGtColor);
  const std::string rmse_label = format("rmse %.4g m", r.ate_m.rmse);
  const int v_rmse = static_cast<int>(std::lround(te.px(0, r.ate_m.rmse).y));
  const cv::Point label_at(bottom_area.x + bottom_area.width - textWidth(rmse_label) - 10,
                           std::max(bottom_area.y + 18, v_rmse - 8));
  cv::rectangle(img, {label_at.x - 4, label_at.y - 15, textWidth(rmse_label) + 8, 20}, kWhite, cv::FILLED);
  putText(img, rmse_label, label_at);
  return encodePng(img, title);
}

}  // namespace palsim::eval
