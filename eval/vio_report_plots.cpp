// The report folder of a VIO run (writeVioReport, vio_report.h): which pictures the plotting script
// draws, index.html, and the atomic replacement of the folder.
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "eval/eval_internal.h"
#include "eval/plot.h"
#include "eval/vio_report.h"

namespace palsim::eval {

namespace fs = std::filesystem;

namespace {

double secondsFrom(std::int64_t t0_ns, std::int64_t t_ns) { return static_cast<double>(t_ns - t0_ns) * 1e-9; }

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

void writeVioReport(const VioRunScore& s, const std::string& out_dir, const PlotScript& plots) {
  plots.validate();  // before anything is written
  // The pictures the data allows (drawn by the script from report.json), and why the others are not.
  std::vector<std::string> kinds;
  std::vector<std::pair<std::string, std::string>> pictures, missing;  // file -> caption, what -> why
  auto picture = [&](const char* kind, const char* caption) {
    kinds.emplace_back(kind);
    pictures.emplace_back(std::string(kind) + ".png", caption);
  };
  const bool frames = s.frames_available && !s.frames.empty();
  if (s.trajectory_available) {
    picture("trajectory", "trajectory: top view and ATE over time");
    if (s.trajectory.rpe_pooled_trans_pct.count > 0)
      picture("rpe", "relative error per pair over the distance travelled");
    else
      missing.emplace_back("relative error (rpe.png)", "no pose pair at any RPE length");
  } else {
    missing.emplace_back("trajectory", s.trajectory_note);
  }
  if (frames)
    picture("biases", "IMU biases: estimated vs true");
  else
    missing.emplace_back("biases, features, timing", s.frames_available ? "frames.csv has no rows" : s.frames_note);
  if (!s.frames.empty() || !s.pose_t_ns.empty())
    picture("errors", "velocity, gravity and scale errors over time");
  if (frames) {
    picture("features", "features, landmarks and the negative-plane share");
    picture("timing", "time per frame");
    if (onlineShowsSomething(s))
      picture("online", "online calibration: td and the extrinsic against the truth");
    else
      missing.emplace_back("online calibration (online.png)", onlineLeftOutReason(s));
  }
  if (!s.init_available || s.inits.empty()) missing.emplace_back("initialization scores", s.init_note);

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
    writeFileOrThrow(tmp / "report.json", s.toJson().dump(2) + "\n");
    if (!kinds.empty()) {
      std::vector<std::string> args = {"report", (tmp / "report.json").string(), tmp.string()};
      args.insert(args.end(), kinds.begin(), kinds.end());
      runPlotScript(plots, args);
    }
    writeFileOrThrow(tmp / "index.html", indexHtml(s, pictures, missing));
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
