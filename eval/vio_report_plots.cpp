// The pictures, index.html and the atomic report folder of a VIO run (writeVioReport, vio_report.h).
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgproc.hpp>
#include <string>
#include <system_error>
#include <tuple>
#include <utility>
#include <vector>

#include "eval/eval_internal.h"
#include "eval/plot.h"
#include "eval/trajectory_report.h"
#include "eval/vio_report.h"
#include "trajectories/trajectory_io.h"

namespace palsim::eval {

namespace fs = std::filesystem;
using namespace plot;

namespace {

constexpr int kWidth = 1000;
const char* const kTimeLabel = "t [s] from the sequence start";

struct Curve {
  std::vector<double> x, y;
  cv::Scalar color;
  int thickness = 1;
  std::string label;
};

/// Failure and (re-)initialization instants [s from t0], marked in every time plot.
struct Events {
  std::vector<double> failures, inits;
};

double secondsFrom(std::int64_t t0_ns, std::int64_t t_ns) { return static_cast<double>(t_ns - t0_ns) * 1e-9; }

Events eventsOf(const VioRunScore& s) {
  Events e;
  for (const VioFrame& f : s.frames) {
    if (f.status == VioFrameStatus::kFailed) e.failures.push_back(secondsFrom(s.t0_ns, f.t_imu_ns));
    if (f.status == VioFrameStatus::kInitialized) e.inits.push_back(secondsFrom(s.t0_ns, f.t_imu_ns));
  }
  if (!s.frames_available)
    for (const VioInitScore& i : s.inits) e.inits.push_back(secondsFrom(s.t0_ns, i.t_init_ns));
  return e;
}

/// One time panel: curves over [0, t_end] s, events as vertical lines, a legend.
void timePanel(cv::Mat& img, const cv::Rect& area, double t_end, const std::vector<Curve>& curves,
               const std::string& y_label, const Events& events, double min_span, bool from_zero) {
  std::vector<double> all;
  for (const Curve& c : curves) all.insert(all.end(), c.y.begin(), c.y.end());
  auto [lo, hi] = finiteRange(all);
  if (!(lo <= hi)) lo = hi = 0;
  double y0 = 0, y1 = 0;
  if (from_zero && lo >= 0) {
    y1 = std::max(hi * 1.1, min_span);  // errors and counts: the axis starts at 0
  } else {
    std::tie(y0, y1) = paddedRange(lo, hi, min_span);
  }
  const Axes ax{area, 0.0, std::max(t_end, 1e-3), y0, y1};
  ax.drawFrame(img, kTimeLabel, y_label);
  for (const double t : events.failures) ax.vertical(img, t, kFailureColor, 1);
  for (const double t : events.inits) ax.vertical(img, t, kInitColor, 1);
  std::vector<std::pair<std::string, cv::Scalar>> entries;
  for (const Curve& c : curves) {
    ax.series(img, c.x, c.y, c.color, c.thickness);
    if (!c.label.empty()) entries.emplace_back(c.label, c.color);
  }
  if (!events.failures.empty()) entries.emplace_back("failure", kFailureColor);
  if (!events.inits.empty()) entries.emplace_back("initialized", kInitColor);
  // Above the panel (two rows at most fit), where it hides no data.
  legendRow(img, area.x, area.y - 34, entries);
}

/// A picture of n stacked time panels of equal height, with a title; each panel has room for a
/// two-row legend above it.
cv::Mat panelsImage(int n, int panel_h, const std::string& title, std::vector<cv::Rect>* areas) {
  const int top = 95, gap = 145;
  cv::Mat img(top + n * panel_h + (n - 1) * gap + 65, kWidth, CV_8UC3, kWhite);
  putText(img, title, {20, 28}, 0.6);
  for (int k = 0; k < n; ++k) areas->emplace_back(100, top + k * (panel_h + gap), kWidth - 100 - 30, panel_h);
  return img;
}

std::string biasesPng(const VioRunScore& s, double t_end, const Events& ev) {
  std::vector<cv::Rect> areas;
  cv::Mat img = panelsImage(2, 300, "estimated (thin) vs true (wide, light) IMU biases per axis", &areas);
  const cv::Scalar dark[3] = {kRed, kGreen, kBlue}, light[3] = {kLightRed, kLightGreen, kLightBlue};
  const char* axis[3] = {"x", "y", "z"};
  for (int which = 0; which < 2; ++which) {
    std::vector<Curve> curves(6);
    for (int a = 0; a < 3; ++a) {
      curves[a] = {{}, {}, light[a], 4, std::string("true ") + axis[a]};
      curves[3 + a] = {{}, {}, dark[a], 1, std::string("estimate ") + axis[a]};
    }
    for (std::size_t k = 0; k < s.frames.size(); ++k) {
      const double t = secondsFrom(s.t0_ns, s.frames[k].t_imu_ns);
      const Eigen::Vector3d& truth = which == 0 ? s.frame_scores[k].b_g_true : s.frame_scores[k].b_a_true;
      const Eigen::Vector3d& est = which == 0 ? s.frames[k].b_g : s.frames[k].b_a;
      for (int a = 0; a < 3; ++a) {
        curves[a].x.push_back(t);
        curves[a].y.push_back(truth[a]);
        curves[3 + a].x.push_back(t);
        curves[3 + a].y.push_back(est[a]);
      }
    }
    timePanel(img, areas[which], t_end, curves,
              which == 0 ? "gyro bias [rad/s]" : "accelerometer bias [m/s^2]", ev, which == 0 ? 1e-3 : 1e-2,
              false);
  }
  return encodePng(img, "biases.png");
}

std::string errorsPng(const VioRunScore& s, double t_end, const Events& ev) {
  std::vector<cv::Rect> areas;
  cv::Mat img = panelsImage(3, 240, "velocity, gravity (roll/pitch) and scale errors over time", &areas);
  Curve vel{{},
            {},
            kEstColor,
            1,
            "|v_gt - R v_est| (global " + trajectories::alignmentName(s.options.trajectory.align) + ")"};
  for (std::size_t k = 0; k < s.frames.size(); ++k) {
    vel.x.push_back(secondsFrom(s.t0_ns, s.frames[k].t_imu_ns));
    vel.y.push_back(s.frame_scores[k].velocity_err_mps);
  }
  timePanel(img, areas[0], t_end, {vel}, "velocity error [m/s]", ev, 1e-2, true);
  Curve grav{{}, {}, kEstColor, 1, "angle between R_est^T z and R_gt^T z"};
  for (std::size_t k = 0; k < s.pose_t_ns.size(); ++k) {
    grav.x.push_back(secondsFrom(s.t0_ns, s.pose_t_ns[k]));
    grav.y.push_back(s.gravity_err_deg[k]);
  }
  timePanel(img, areas[1], t_end, {grav}, "gravity error [deg]", ev, 0.1, true);
  char label[96];
  std::snprintf(label, sizeof label, "sim3 scale - 1 over the last %.0f s", s.options.scale_window_s);
  Curve scale{{}, {}, kEstColor, 1, label};
  for (std::size_t k = 0; k < s.scale_drift_t_ns.size(); ++k) {
    scale.x.push_back(secondsFrom(s.t0_ns, s.scale_drift_t_ns[k]));
    scale.y.push_back(s.scale_drift_pct[k]);
  }
  Curve zero{{0.0, t_end}, {0.0, 0.0}, kGrid, 1, ""};
  timePanel(img, areas[2], t_end, {zero, scale}, "scale drift [%]", ev, 1.0, false);
  return encodePng(img, "errors.png");
}

std::string featuresPng(const VioRunScore& s, double t_end, const Events& ev) {
  std::vector<cv::Rect> areas;
  cv::Mat img = panelsImage(2, 280, "features and landmarks per frame", &areas);
  Curve feat{{}, {}, kEstColor, 1, "tracked features"}, lm{{}, {}, kBlue, 1, "landmarks with depth"};
  Curve neg{{}, {}, kEstColor, 1, "features on the negative plane (z < 0)"};
  for (const VioFrame& f : s.frames) {
    const double t = secondsFrom(s.t0_ns, f.t_imu_ns);
    feat.x.push_back(t);
    feat.y.push_back(f.features);
    lm.x.push_back(t);
    lm.y.push_back(f.landmarks);
    neg.x.push_back(t);
    neg.y.push_back(f.features > 0 ? 100.0 * f.features_neg / f.features : std::nan(""));
  }
  timePanel(img, areas[0], t_end, {feat, lm}, "count", ev, 10, true);
  timePanel(img, areas[1], t_end, {neg}, "negative-plane share [%]", ev, 10, true);
  return encodePng(img, "features.png");
}

/// Whether online.png would show anything: td or T_body_cam moves, or differs from the truth by
/// more than 1/1000 of its convergence threshold (below that every curve is flat on its axis).
bool onlineShowsSomething(const VioRunScore& s) {
  for (const VioCalibConvergence* c : {&s.td_convergence, &s.ex_rot_convergence, &s.ex_trans_convergence})
    if (c->estimated || (c->available && c->max_abs_err > 1e-3 * c->threshold)) return true;
  return false;
}

/// Why online.png is not drawn (onlineShowsSomething is false).
std::string onlineLeftOutReason(const VioRunScore& s) {
  auto part = [](const char* name, const VioCalibConvergence& c, const char* unit) {
    if (!c.available) return std::string(name) + ": " + c.note;
    char buf[160];
    std::snprintf(buf, sizeof buf, "%s held fixed, %.3g %s from the truth", name, c.max_abs_err, unit);
    return std::string(buf);
  };
  std::string why = "nothing to show: " + part("td", s.td_convergence, "ms") + "; ";
  if (s.ex_rot_convergence.available)
    why += part("T_body_cam rotation", s.ex_rot_convergence, "deg") + ", " +
           part("translation", s.ex_trans_convergence, "mm");
  else
    why += part("T_body_cam", s.ex_rot_convergence, "");
  return why + " (drawn when an estimate moves or is off by more than 1/1000 of its convergence threshold)";
}

std::string onlinePng(const VioRunScore& s, double t_end, const Events& ev) {
  const bool ex = s.ex_rot_convergence.available;
  std::vector<cv::Rect> areas;
  cv::Mat img =
      panelsImage(ex ? 3 : 1, 240,
                  ex ? "online calibration: td, and the errors of the extrinsic T_body_cam"
                     : "online calibration: td (the extrinsic's errors are not available, see the table)",
                  &areas);
  Curve td_true{{}, {}, kLightBlue, 4, s.td_true ? "true td" : ""};
  Curve td_est{{}, {}, kEstColor, 1, "td estimate"};
  Curve rot{{}, {}, kEstColor, 1, "angle of q_true^-1 q_est"};
  Curve trans{{}, {}, kEstColor, 1, "|p_est - p_true|"};
  for (std::size_t k = 0; k < s.frames.size(); ++k) {
    const double t = secondsFrom(s.t0_ns, s.frames[k].t_imu_ns);
    td_est.x.push_back(t);
    td_est.y.push_back(s.frames[k].td_s * 1e3);
    rot.x.push_back(t);
    rot.y.push_back(s.frame_scores[k].ex_rot_err_deg);
    trans.x.push_back(t);
    trans.y.push_back(s.frame_scores[k].ex_trans_err_mm);
  }
  if (s.td_true) {
    td_true.x = {0.0, t_end};
    td_true.y = {s.td_true->td_s * 1e3, s.td_true->td_s * 1e3};
  }
  timePanel(img, areas[0], t_end, {td_true, td_est}, "td [ms]", ev, 2 * s.options.td_converged_ms, false);
  if (ex) {
    auto threshold = [&](double v, const char* unit) {
      char label[64];
      std::snprintf(label, sizeof label, "%g %s (converged below)", v, unit);
      return Curve{{0.0, t_end}, {v, v}, kGrid, 2, label};
    };
    timePanel(img, areas[1], t_end, {threshold(s.options.ex_rot_converged_deg, "deg"), rot},
              "rotation error [deg]", ev, 2 * s.options.ex_rot_converged_deg, true);
    timePanel(img, areas[2], t_end, {threshold(s.options.ex_trans_converged_mm, "mm"), trans},
              "translation error [mm]", ev, 2 * s.options.ex_trans_converged_mm, true);
  }
  return encodePng(img, "online.png");
}

std::string timingPng(const VioRunScore& s) {
  std::vector<double> ms;
  for (const VioFrame& f : s.frames)
    if (std::isfinite(f.ms_total)) ms.push_back(f.ms_total);
  const int H = 560;
  cv::Mat img(H, kWidth, CV_8UC3, kWhite);
  putText(img, "time per frame (ms_total), histogram", {20, 28}, 0.6);
  char buf[256];
  int y = 52;
  for (const auto& [name, ts] : {std::pair<const char*, const TimingStats*>{"front end", &s.ms_frontend},
                                 {"back end", &s.ms_backend},
                                 {"total", &s.ms_total}}) {
    std::snprintf(buf, sizeof buf, "%-9s  mean %.2f  median %.2f  p99 %.2f  max %.2f ms  (%zu frames)", name,
                  ts->mean, ts->median, ts->p99, ts->max, ts->count);
    putText(img, buf, {20, y}, 0.5, kAxis);
    y += 22;
  }
  const cv::Rect area(100, y + 30, kWidth - 130, H - y - 30 - 70);
  if (ms.empty()) {
    putText(img, "no frame has a total time", {area.x + 20, area.y + 40});
    return encodePng(img, "timing.png");
  }
  std::vector<double> sorted = ms;
  double hi = internal::percentile(&sorted, 0.995);
  double bin = s.options.timing_bin_ms;
  if (!(bin > 0)) bin = std::max(hi, 1e-3) / 40.0;
  hi = std::max(hi, bin);
  const int bins = static_cast<int>(std::ceil(hi / bin));
  std::vector<int> count(static_cast<std::size_t>(bins) + 1, 0);  // the last one: everything above
  for (const double v : ms)
    count[std::min<std::size_t>(static_cast<std::size_t>(v / bin), count.size() - 1)]++;
  const int peak = *std::max_element(count.begin(), count.end());
  const Axes ax{area, 0.0, bin * (bins + 1), 0.0, std::max(1.0, peak * 1.1)};
  ax.drawFrame(img, "ms_total [ms] (last bin: everything above)", "frames");
  for (std::size_t b = 0; b < count.size(); ++b) {
    if (count[b] == 0) continue;
    const cv::Point2d p0 = ax.px(bin * static_cast<double>(b), 0),
                      p1 = ax.px(bin * static_cast<double>(b + 1), count[b]);
    cv::rectangle(img, cv::Point(static_cast<int>(p0.x) + 1, static_cast<int>(p1.y)),
                  cv::Point(static_cast<int>(p1.x) - 1, static_cast<int>(p0.y)), kEstColor, cv::FILLED);
  }
  ax.vertical(img, s.ms_total.mean, kGtColor, 2);
  ax.vertical(img, s.ms_total.p99, kRed, 1);
  legendRow(img, area.x, area.y - 8, {{"mean", kGtColor}, {"p99", kRed}});
  return encodePng(img, "timing.png");
}

std::string htmlEscape(const std::string& s) {
  std::string out;
  for (const char c : s) {
    switch (c) {
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '&':
        out += "&amp;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

/// index.html's "Failures and segments": a table of the failures (with the re-initialization
/// after each) and one of the segments; "none" when there were none.
std::string failuresHtml(const VioRunScore& s) {
  auto row = [](const std::vector<std::string>& cells, const char* tag) {
    std::string r = "<tr>";
    for (const std::string& c : cells) r += std::string("<") + tag + ">" + htmlEscape(c) + "</" + tag + ">";
    return r + "</tr>\n";
  };
  auto at = [&](std::int64_t t_ns) { return internal::fixed(secondsFrom(s.t0_ns, t_ns), 3); };
  std::string h = "<h2 id=\"failures\">Failures and segments</h2>\n<h3>Failures</h3>\n";
  if (!s.frames_available) {
    h += "<p>" + htmlEscape(s.frames_note) + "</p>\n";
  } else if (s.failure_events.empty()) {
    h += "<p>none</p>\n";
  } else {
    h += "<table>\n" + row({"#", "t [s]", "frame", "reason", "re-initialized at [s]", "after [s]"}, "th");
    for (std::size_t k = 0; k < s.failure_events.size(); ++k) {
      const VioFailure& f = s.failure_events[k];
      std::string reinit = "never", after = "";
      for (const VioInitEvent& e : s.init_events)
        if (e.after_failure == k) reinit = at(e.t_imu_ns), after = internal::fixed(e.since_failure_s, 3);
      h += row({std::to_string(k), at(f.t_imu_ns), std::to_string(f.frame),
                f.message.empty() ? "(not stated)" : f.message, reinit, after},
               "td");
    }
    h += "</table>\n";
  }
  h += "<h3>Segments</h3>\n";
  if (!s.segments_available) {
    h += "<p>" + htmlEscape(s.segments_note) + "</p>\n";
  } else if (s.segments.empty()) {
    h += "<p>none</p>\n";
  } else {
    h += "<p>" + htmlEscape(s.est_path) +
         " split at the failures. Each segment's ATE comes from an alignment (" +
         trajectories::alignmentName(s.options.trajectory.align) +
         ") of that segment alone; the global ATE above aligns the whole run once.</p>\n<table>\n" +
         row({"#", "from [s]", "to [s]", "poses", "length [m]", "ATE rmse [m]", "ATE max [m]", "ends at"},
             "th");
    for (std::size_t k = 0; k < s.segments.size(); ++k) {
      const VioSegment& g = s.segments[k];
      h += row({std::to_string(k), at(g.t_start_ns), at(g.t_end_ns), std::to_string(g.poses),
                internal::fixed(g.length_m, 3),
                g.ate_available ? internal::fixed(g.ate_m.rmse, 5) : "nan (" + g.note + ")",
                g.ate_available ? internal::fixed(g.ate_m.max, 5) : "nan",
                g.ended_by ? "failure " + std::to_string(*g.ended_by) : "the end of the run"},
               "td");
    }
    h += "</table>\n";
  }
  return h;
}

std::string indexHtml(const VioRunScore& s, const std::vector<std::pair<std::string, std::string>>& pictures,
                      const std::vector<std::pair<std::string, std::string>>& missing) {
  std::string h =
      "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>VIO report: " + htmlEscape(s.run_dir) +
      "</title>\n<style>body{font-family:sans-serif;margin:2em;max-width:1100px}pre{background:#f6f6f6;"
      "padding:1em;overflow-x:auto}img{max-width:100%;border:1px solid #ddd}table{border-collapse:collapse}"
      "td,th{border:1px solid #ddd;padding:2px 8px}</style></head><body>\n";
  h += "<h1>VIO run against exact ground truth</h1>\n<p>run <code>" + htmlEscape(s.run_dir) +
       "</code>, sequence <code>" + htmlEscape(s.seq_dir) +
       "</code>. Every number: <a href=\"report.json\">report.json</a>.</p>\n";
  h += "<pre>" + htmlEscape(s.summaryLine()) + "</pre>\n<h2>Pictures</h2>\n<ul>\n";
  for (const auto& [file, caption] : pictures)
    h += "<li><a href=\"#" + file + "\">" + htmlEscape(caption) + "</a> (" + file + ")</li>\n";
  for (const auto& [what, why] : missing) h += "<li>" + htmlEscape(what) + ": " + htmlEscape(why) + "</li>\n";
  h += "</ul>\n<h2>Table</h2>\n<pre>" + htmlEscape(s.table()) + "</pre>\n";
  h += failuresHtml(s);
  for (const auto& [file, caption] : pictures)
    h += "<h2 id=\"" + file + "\">" + htmlEscape(caption) + "</h2>\n<p><a href=\"" + file + "\"><img src=\"" +
         file + "\" alt=\"" + htmlEscape(caption) + "\"></a></p>\n";
  h += "</body></html>\n";
  return h;
}

/// A report folder may be replaced when it is empty or holds a report.
bool looksLikeReport(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return false;
  if (fs::exists(dir / "report.json", ec) || fs::exists(dir / "index.html", ec)) return true;
  return fs::is_empty(dir, ec);
}

void writeFileOrThrow(const fs::path& path, const std::string& bytes) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f) throw EvalError(path.string() + ": cannot create the file");
  const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  const bool closed = std::fclose(f) == 0;
  if (!ok || !closed) throw EvalError(path.string() + ": error while writing");
}

}  // namespace

void writeVioReport(const VioRunScore& s, const std::string& out_dir) {
  // Everything in memory first: a failure while drawing leaves nothing behind.
  std::vector<std::pair<std::string, std::string>> files;  // name -> bytes
  std::vector<std::pair<std::string, std::string>> pictures, missing;
  const double t_end = secondsFrom(s.t0_ns, s.t_end_ns);
  const Events ev = eventsOf(s);
  if (s.trajectory_available) {
    files.emplace_back("trajectory.png",
                       trajectoryPlotPng(s.trajectory,
                                         fs::path(s.est_path).filename().string() + " vs " +
                                             fs::path(s.gt_path).filename().string() + " (" + s.run_dir + ")",
                                         s.t0_ns, kTimeLabel));
    pictures.emplace_back("trajectory.png", "trajectory: top view and ATE over time");
  } else {
    missing.emplace_back("trajectory", s.trajectory_note);
  }
  if (s.frames_available && !s.frames.empty()) {
    files.emplace_back("biases.png", biasesPng(s, t_end, ev));
    pictures.emplace_back("biases.png", "IMU biases: estimated vs true");
  } else {
    missing.emplace_back("biases, features, timing",
                         s.frames_available ? "frames.csv has no rows" : s.frames_note);
  }
  if (!s.frames.empty() || !s.pose_t_ns.empty()) {
    files.emplace_back("errors.png", errorsPng(s, t_end, ev));
    pictures.emplace_back("errors.png", "velocity, gravity and scale errors over time");
  }
  if (s.frames_available && !s.frames.empty()) {
    files.emplace_back("features.png", featuresPng(s, t_end, ev));
    pictures.emplace_back("features.png", "features, landmarks and the negative-plane share");
    files.emplace_back("timing.png", timingPng(s));
    pictures.emplace_back("timing.png", "time per frame");
  }
  if (s.frames_available && !s.frames.empty() && onlineShowsSomething(s)) {
    files.emplace_back("online.png", onlinePng(s, t_end, ev));
    pictures.emplace_back("online.png", "online calibration: td and the extrinsic against the truth");
  } else if (s.frames_available && !s.frames.empty()) {
    missing.emplace_back("online calibration (online.png)", onlineLeftOutReason(s));
  }
  if (!s.init_available || s.inits.empty()) missing.emplace_back("initialization scores", s.init_note);
  files.emplace_back("report.json", s.toJson().dump(2) + "\n");
  files.emplace_back("index.html", indexHtml(s, pictures, missing));

  const fs::path out = fs::absolute(fs::path(out_dir)).lexically_normal();
  const std::string suffix = "-" + std::to_string(::getpid());  // never a folder of the user's
  const fs::path tmp = out.string() + ".tmp" + suffix;
  const fs::path old = out.string() + ".old" + suffix;
  std::error_code ec;
  if (fs::exists(out, ec) && !looksLikeReport(out))
    throw EvalError(out_dir +
                    ": exists and is not a report folder (no report.json or index.html, not empty); not "
                    "replacing it");
  fs::create_directories(out.parent_path(), ec);
  if (ec) throw EvalError(out_dir + ": cannot create its parent folder (" + ec.message() + ")");
  fs::remove_all(tmp, ec);
  fs::create_directory(tmp, ec);
  if (ec) throw EvalError(out_dir + ": cannot create '" + tmp.string() + "' (" + ec.message() + ")");
  try {
    for (const auto& [name, bytes] : files) writeFileOrThrow(tmp / name, bytes);
    fs::remove_all(old, ec);
    if (fs::exists(out, ec)) {
      fs::rename(out, old, ec);
      if (ec) throw EvalError(out_dir + ": cannot move the previous report aside (" + ec.message() + ")");
    }
    fs::rename(tmp, out, ec);
    if (ec) {
      std::error_code ignored;
      if (fs::exists(old, ignored)) fs::rename(old, out, ignored);  // put the previous report back
      throw EvalError(out_dir + ": cannot rename '" + tmp.string() + "' into place (" + ec.message() + ")");
    }
  } catch (...) {
    std::error_code ignored;
    fs::remove_all(tmp, ignored);
    throw;
  }
  fs::remove_all(old, ec);
}

}  // namespace palsim::eval
