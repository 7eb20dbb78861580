// `palsim eval GT EST`: reads both trajectories, runs trajectories::evaluate, prints the table and
// the one-line summary, and writes the JSON report and the plot (both atomically, and only after
// everything has been computed, so a failure leaves neither behind).
#include "tools/eval_command.h"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <nlohmann/json.hpp>
#include <numbers>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <utility>
#include <vector>

#include "tools/cli_common.h"
#include "trajectories/metrics.h"
#include "trajectories/trajectory_io.h"

namespace palsim::cli {

namespace {

namespace tj = trajectories;

struct EvalCliOptions {
  std::string gt_path;
  std::string est_path;
  std::string align = "posyaw";
  std::string json_out;
  std::string plot_out;
  double max_dt_s = 0.02;
};

tj::EvalOptions evalOptions(const EvalCliOptions& o) {
  tj::EvalOptions e;
  e.align = *tj::parseAlignment(o.align);  // CLI::IsMember already checked the name
  if (!std::isfinite(o.max_dt_s) || o.max_dt_s < 0 || o.max_dt_s > 1e6) {
    throw InputError("--max-dt: expected a time in seconds in [0, 1e6], got " + std::to_string(o.max_dt_s));
  }
  e.max_dt_ns = std::llround(o.max_dt_s * 1e9);
  try {
    e.validate();
  } catch (const std::invalid_argument& err) {
    throw InputError(std::string("eval option ") + err.what());
  }
  return e;
}

// ---------------------------------------------------------------------------------------------
// Output files.

/// Writes path + ".tmp"; rename with commitFile. InputError naming the path when that fails.
std::string writeTemporary(const std::string& path, const std::string& bytes) {
  const std::string tmp = path + ".tmp";
  std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
  if (!out.is_open()) throw InputError(path + ": cannot create '" + tmp + "' (" + std::strerror(errno) + ")");
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw InputError(path + ": error while writing '" + tmp + "'");
  }
  return tmp;
}

/// All or nothing: every (path, bytes) is written to a temporary first; only when all of them
/// were written are they renamed into place.
void writeFilesAtomically(const std::vector<std::pair<std::string, std::string>>& files) {
  std::vector<std::string> tmps;
  auto cleanup = [&] {
    std::error_code ignored;
    for (const std::string& t : tmps) std::filesystem::remove(t, ignored);
  };
  try {
    for (const auto& [path, bytes] : files) tmps.push_back(writeTemporary(path, bytes));
  } catch (...) {
    cleanup();
    throw;
  }
  for (std::size_t i = 0; i < files.size(); ++i) {
    std::error_code ec;
    std::filesystem::rename(tmps[i], files[i].first, ec);
    if (ec) {
      cleanup();
      throw InputError(files[i].first + ": cannot rename '" + tmps[i] + "' over it (" + ec.message() + ")");
    }
  }
}

nlohmann::ordered_json statsJson(const tj::ErrorStats& s) {
  return {{"count", s.count},   {"rmse", s.rmse}, {"mean", s.mean},
          {"median", s.median}, {"min", s.min},   {"max", s.max}};
}

double yawDeg(const Eigen::Matrix3d& R) { return std::atan2(R(1, 0), R(0, 0)) * 180.0 / std::numbers::pi; }

double angleDeg(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle() * 180.0 / std::numbers::pi; }

std::string reportJson(const EvalCliOptions& o, const tj::EvalOptions& eo, std::size_t gt_size,
                       std::size_t est_size, const tj::EvalResult& r) {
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
  // NaN (RPE undefined) is written as null.
  const nlohmann::ordered_json j = {
      {"gt_file", o.gt_path},
      {"est_file", o.est_path},
      {"gt_poses", gt_size},
      {"est_poses", est_size},
      {"matched_poses", r.matches.size()},
      {"max_dt_s", static_cast<double>(eo.max_dt_ns) * 1e-9},
      {"alignment", tj::alignmentName(r.align)},
      {"S_gt_est",
       {{"R", R},
        {"t_m", {S.t_gt_est.x(), S.t_gt_est.y(), S.t_gt_est.z()}},
        {"scale", S.scale},
        {"yaw_deg", yawDeg(S.R_gt_est)},
        {"angle_deg", angleDeg(S.R_gt_est)}}},
      {"gt_path_length_m", r.gt_path_length_m},
      {"ate_m", statsJson(r.ate_m)},
      {"rpe_tolerance", eo.rpe_tolerance},
      {"rpe", rows},
      {"rpe_t_pct", r.rpe_t_pct},
      {"rpe_r_deg_per_m", r.rpe_r_deg_per_m},
      {"summary",
       {{"ATE_m", r.ate_m.rmse}, {"RPEt_pct", r.rpe_t_pct}, {"RPEr_deg_per_m", r.rpe_r_deg_per_m}}},
  };
  return j.dump(2) + "\n";
}

// ---------------------------------------------------------------------------------------------
// The plot: top-down xy view above, ATE over time below.

const cv::Scalar kWhite(255, 255, 255), kBlack(0, 0, 0), kGrid(225, 225, 225), kAxis(90, 90, 90);
const cv::Scalar kGtColor(40, 40, 40), kEstColor(30, 90, 230);  // BGR: dark grey, orange-red
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;

/// A "nice" tick step (1, 2 or 5 times a power of ten) giving about `target` ticks over span.
double niceStep(double span, int target) {
  const double raw = span / std::max(target, 1);
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (const double m : {1.0, 2.0, 5.0})
    if (m * p >= raw) return m * p;
  return 10 * p;
}

std::string tickLabel(double v, double step) {
  const int decimals = std::max(0, -static_cast<int>(std::floor(std::log10(step) + 1e-9)));
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, std::abs(v) < step * 1e-6 ? 0.0 : v);
  return buf;
}

void putText(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.5,
             const cv::Scalar& color = kBlack, int thickness = 1) {
  cv::putText(img, s, at, kFont, scale, color, thickness, cv::LINE_AA);
}

int textWidth(const std::string& s, double scale = 0.5) {
  int baseline = 0;
  return cv::getTextSize(s, kFont, scale, 1, &baseline).width;
}

/// Maps data (x, y) into a pixel rectangle; y grows upwards in the data.
struct Axes {
  cv::Rect area;
  double x0, x1, y0, y1;

  cv::Point2d px(double x, double y) const {
    return {area.x + (x - x0) / (x1 - x0) * area.width,
            area.y + area.height - (y - y0) / (y1 - y0) * area.height};
  }
  // Fixed point with 4 fractional bits for sub-pixel, antialiased lines.
  cv::Point fixed(double x, double y) const {
    const cv::Point2d p = px(x, y);
    return {static_cast<int>(std::lround(p.x * 16)), static_cast<int>(std::lround(p.y * 16))};
  }

  void drawFrame(cv::Mat& img, const std::string& x_label, const std::string& y_label) const {
    const double sx = niceStep(x1 - x0, std::max(3, area.width / 110));
    const double sy = niceStep(y1 - y0, std::max(3, area.height / 70));
    for (double x = std::ceil(x0 / sx) * sx; x <= x1 + 1e-9 * sx; x += sx) {
      const int u = static_cast<int>(std::lround(px(x, y0).x));
      cv::line(img, {u, area.y}, {u, area.y + area.height}, kGrid, 1);
      cv::line(img, {u, area.y + area.height}, {u, area.y + area.height + 5}, kAxis, 1);
      const std::string s = tickLabel(x, sx);
      putText(img, s, {u - textWidth(s, 0.45) / 2, area.y + area.height + 22}, 0.45);
    }
    int widest = 0;
    for (double y = std::ceil(y0 / sy) * sy; y <= y1 + 1e-9 * sy; y += sy) {
      const int v = static_cast<int>(std::lround(px(x0, y).y));
      cv::line(img, {area.x, v}, {area.x + area.width, v}, kGrid, 1);
      cv::line(img, {area.x - 5, v}, {area.x, v}, kAxis, 1);
      const std::string s = tickLabel(y, sy);
      widest = std::max(widest, textWidth(s, 0.45));
      putText(img, s, {area.x - 9 - textWidth(s, 0.45), v + 5}, 0.45);
    }
    cv::rectangle(img, area, kAxis, 1);
    putText(img, x_label, {area.x + area.width / 2 - textWidth(x_label) / 2, area.y + area.height + 44});
    // The y label reads upwards, left of the tick labels.
    const int w = textWidth(y_label), h = 22;
    cv::Mat label(h, w + 4, img.type(), kWhite);
    putText(label, y_label, {2, 16});
    cv::Mat rotated;
    cv::rotate(label, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
    const int left = std::max(0, area.x - 9 - widest - 6 - rotated.cols);
    const int top = std::clamp(area.y + area.height / 2 - rotated.rows / 2, 0, img.rows - rotated.rows);
    if (left + rotated.cols <= img.cols) rotated.copyTo(img(cv::Rect(left, top, rotated.cols, rotated.rows)));
  }

  void polyline(cv::Mat& img, const std::vector<Eigen::Vector2d>& pts, const cv::Scalar& color,
                int thickness) const {
    std::vector<cv::Point> p;
    p.reserve(pts.size());
    for (const Eigen::Vector2d& q : pts) p.push_back(fixed(q.x(), q.y()));
    cv::polylines(img, p, false, color, thickness, cv::LINE_AA, 4);
  }
};

/// [lo, hi] of values padded by 5 %, at least min_span wide.
std::pair<double, double> paddedRange(double lo, double hi, double min_span) {
  double span = hi - lo;
  const double mid = 0.5 * (lo + hi);
  span = std::max(span * 1.1, min_span);
  return {mid - span / 2, mid + span / 2};
}

std::string renderPlot(const EvalCliOptions& o, const tj::EvalResult& r) {
  const int W = 1000, top_h = 760, bottom_h = 330;
  cv::Mat img(top_h + bottom_h, W, CV_8UC3, kWhite);

  // Title.
  char title[256];
  std::snprintf(title, sizeof title, "%s vs %s", std::filesystem::path(o.est_path).filename().c_str(),
                std::filesystem::path(o.gt_path).filename().c_str());
  putText(img, title, {20, 28}, 0.6, kBlack, 1);
  char sub[256];
  std::snprintf(
      sub, sizeof sub, "alignment %s, %zu matched poses, ATE rmse %.4g m, RPEt %.3g %%, RPEr %.3g deg/m",
      tj::alignmentName(r.align).c_str(), r.matches.size(), r.ate_m.rmse, r.rpe_t_pct, r.rpe_r_deg_per_m);
  putText(img, sub, {20, 52}, 0.5, kAxis);

  // Top-down view, equal scale on x and y.
  std::vector<Eigen::Vector2d> gt_xy, est_xy;
  double xmin = std::numeric_limits<double>::infinity(), xmax = -xmin, ymin = xmin, ymax = -xmin;
  for (std::size_t k = 0; k < r.gt_matched.size(); ++k) {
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
  cv::circle(img, xy.px(gt_xy.front().x(), gt_xy.front().y()), 5, kGtColor, 2, cv::LINE_AA);
  cv::circle(img, xy.px(est_xy.front().x(), est_xy.front().y()), 5, kEstColor, 2, cv::LINE_AA);
  // Legend.
  const int lx = top_area.x + 12, ly = top_area.y + 12;
  cv::rectangle(img, {lx, ly, 260, 58}, kWhite, cv::FILLED);
  cv::rectangle(img, {lx, ly, 260, 58}, kAxis, 1);
  cv::line(img, {lx + 10, ly + 18}, {lx + 40, ly + 18}, kGtColor, 2, cv::LINE_AA);
  putText(img, "ground truth", {lx + 50, ly + 23});
  cv::line(img, {lx + 10, ly + 40}, {lx + 40, ly + 40}, kEstColor, 1, cv::LINE_AA);
  putText(img, "estimate (" + tj::alignmentName(r.align) + " aligned)", {lx + 50, ly + 45});

  // ATE over time.
  const std::int64_t t0_ns = r.gt_matched.front().t_ns;
  std::vector<Eigen::Vector2d> err;
  for (std::size_t k = 0; k < r.ate_errors_m.size(); ++k)
    err.emplace_back(static_cast<double>(r.est_aligned[k].t_ns - t0_ns) * 1e-9, r.ate_errors_m[k]);
  const cv::Rect bottom_area(100, top_h + 10, W - 100 - 30, bottom_h - 10 - 70);
  const double t_end = std::max(err.back().x(), 1e-3);
  const double e_max = r.ate_m.max > 0 ? r.ate_m.max * 1.1 : 1e-3;
  const Axes te{bottom_area, 0.0, t_end, 0.0, e_max};
  char x_label[96];
  std::snprintf(x_label, sizeof x_label, "t - %s [s]", tj::formatSeconds(t0_ns).c_str());
  te.drawFrame(img, x_label, "ATE error [m]");
  te.polyline(img, err, kEstColor, 1);
  // The rmse as a dashed reference line.
  const double v_rmse = te.px(0, r.ate_m.rmse).y;
  for (int u = bottom_area.x; u < bottom_area.x + bottom_area.width; u += 12)
    cv::line(
        img, cv::Point(u, static_cast<int>(std::lround(v_rmse))),
        cv::Point(std::min(u + 6, bottom_area.x + bottom_area.width), static_cast<int>(std::lround(v_rmse))),
        kGtColor, 1, cv::LINE_AA);
  char rmse_label[64];
  std::snprintf(rmse_label, sizeof rmse_label, "rmse %.4g m", r.ate_m.rmse);
  const cv::Point label_at(bottom_area.x + bottom_area.width - textWidth(rmse_label) - 10,
                           std::max(bottom_area.y + 18, static_cast<int>(std::lround(v_rmse)) - 8));
  cv::rectangle(img, {label_at.x - 4, label_at.y - 15, textWidth(rmse_label) + 8, 20}, kWhite, cv::FILLED);
  putText(img, rmse_label, label_at);

  std::vector<unsigned char> png;
  if (!cv::imencode(".png", img, png)) throw InputError(o.plot_out + ": cannot encode the plot as PNG");
  return std::string(png.begin(), png.end());
}

// ---------------------------------------------------------------------------------------------

void printTable(const EvalCliOptions& o, const tj::EvalOptions& eo, std::size_t gt_size, std::size_t est_size,
                const tj::EvalResult& r) {
  const tj::SimilarityTransform& S = r.S_gt_est;
  std::printf("ground truth      %s (%zu poses)\n", o.gt_path.c_str(), gt_size);
  std::printf("estimate          %s (%zu poses)\n", o.est_path.c_str(), est_size);
  std::printf("matched poses     %zu (nearest stamp within %.6g s)\n", r.matches.size(),
              static_cast<double>(eo.max_dt_ns) * 1e-9);
  std::printf("alignment         %s: yaw %.4f deg, rotation %.4f deg, t = (%.4f, %.4f, %.4f) m, scale %.6f\n",
              tj::alignmentName(r.align).c_str(), yawDeg(S.R_gt_est), angleDeg(S.R_gt_est), S.t_gt_est.x(),
              S.t_gt_est.y(), S.t_gt_est.z(), S.scale);
  std::printf("gt path length    %.3f m\n", r.gt_path_length_m);
  std::printf("ATE [m]           rmse %.6g  mean %.6g  median %.6g  max %.6g\n", r.ate_m.rmse, r.ate_m.mean,
              r.ate_m.median, r.ate_m.max);
  std::printf("RPE (pairs within +-%.0f %% of d)   |        RPEt [%%]          |      RPEr [deg/m]\n",
              eo.rpe_tolerance * 100);
  std::printf("  length      d [m]    pairs |   mean    rmse     max   |   mean    rmse     max\n");
  for (const tj::RpeLength& l : r.rpe) {
    if (l.trans_pct.count == 0) {
      std::printf("  %5.1f %%  %8.3f  %7zu |  (no pose pair this far apart)\n", l.fraction * 100, l.length_m,
                  l.trans_pct.count);
      continue;
    }
    std::printf("  %5.1f %%  %8.3f  %7zu | %7.4f %7.4f %7.4f  | %7.4f %7.4f %7.4f\n", l.fraction * 100,
                l.length_m, l.trans_pct.count, l.trans_pct.mean, l.trans_pct.rmse, l.trans_pct.max,
                l.rot_deg_per_m.mean, l.rot_deg_per_m.rmse, l.rot_deg_per_m.max);
  }
  std::printf("  overall (mean of the per-length means)  RPEt %.4f %%  RPEr %.4f deg/m\n", r.rpe_t_pct,
              r.rpe_r_deg_per_m);
  if (!o.json_out.empty()) std::printf("wrote %s\n", o.json_out.c_str());
  if (!o.plot_out.empty()) std::printf("wrote %s\n", o.plot_out.c_str());
  std::printf("ATE_m=%.6g RPEt_pct=%.6g RPEr_deg_per_m=%.6g\n", r.ate_m.rmse, r.rpe_t_pct, r.rpe_r_deg_per_m);
}

void runEval(const EvalCliOptions& o) {
  const tj::EvalOptions eo = evalOptions(o);
  const tj::PoseList gt = tj::readTrajectoryFile(o.gt_path);
  const tj::PoseList est = tj::readTrajectoryFile(o.est_path);
  tj::EvalResult r;
  try {
    r = tj::evaluate(gt, est, eo);
  } catch (const tj::TrajectoryError& e) {
    throw InputError("evaluating " + o.est_path + " against " + o.gt_path + ": " + e.what());
  }
  std::vector<std::pair<std::string, std::string>> files;
  if (!o.json_out.empty()) files.emplace_back(o.json_out, reportJson(o, eo, gt.size(), est.size(), r));
  if (!o.plot_out.empty()) files.emplace_back(o.plot_out, renderPlot(o, r));
  writeFilesAtomically(files);
  printTable(o, eo, gt.size(), est.size(), r);
  std::fflush(stdout);
}

}  // namespace

void addEvalCommand(CLI::App& app) {
  auto opt = std::make_shared<EvalCliOptions>();
  auto* c =
      app.add_subcommand("eval",
                         "Trajectory error of an estimate against ground truth: ATE after alignment and RPE "
                         "over 10..50 % of the path (LF-VIO paper metrics)");
  c->add_option(
       "GT", opt->gt_path,
       "Ground truth: TUM file (t[s] tx ty tz qx qy qz qw), EuRoC state_groundtruth_estimate0/data.csv, "
       "or a generated sequence folder (uses DIR/groundtruth.tum)")
      ->required();
  c->add_option("EST", opt->est_path, "Estimate: TUM file (or EuRoC-layout csv)")->required();
  c->add_option("--align", opt->align,
                "Alignment of the estimate: posyaw (translation + yaw, for VIO), se3, sim3 (with scale, for "
                "monocular), none")
      ->check(CLI::IsMember({"posyaw", "se3", "sim3", "none"}))
      ->capture_default_str();
  c->add_option("--max-dt", opt->max_dt_s, "Largest time difference of an associated pose pair [s]")
      ->capture_default_str();
  c->add_option("--json", opt->json_out, "Write every figure as JSON to this file");
  c->add_option("--plot", opt->plot_out, "Write a PNG: top-down xy view and the ATE error over time");
  c->callback([opt] { runEval(*opt); });
}

}  // namespace palsim::cli
