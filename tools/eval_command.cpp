// `palsim eval GT EST`: reads both trajectories, moves a camera-clocked estimate onto the IMU clock,
// runs trajectories::evaluate, prints the table and the one-line summary (eval/trajectory_report.h),
// and writes the JSON report and the plot (both atomically, and only after everything has been
// computed, so a failure leaves neither behind). The plot is drawn by the plotting script
// (eval/plot.h, `trajectory` picture) from the same JSON, written first into a private temporary
// folder.
#include "tools/eval_command.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "eval/plot.h"
#include "eval/sequence_files.h"
#include "eval/sequence_truth.h"
#include "eval/trajectory_report.h"
#include "tools/cli_common.h"
#include "tools/cli_files.h"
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
  std::string est_clock = "imu";
  std::optional<double> td_s;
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

/// The clock shift of the estimate: 0 for --est-clock imu, td for camera (from --td or the sequence).
struct ClockShift {
  std::int64_t offset_ns = 0;
  std::optional<eval::SequenceTd> td;  ///< set for the camera clock
};

ClockShift clockShift(const EvalCliOptions& o) {
  ClockShift c;
  if (o.est_clock == "imu") {
    if (o.td_s)
      throw InputError("--td: only used with --est-clock camera (the estimate is on the IMU clock)");
    return c;
  }
  if (o.td_s) {
    if (!std::isfinite(*o.td_s) || std::abs(*o.td_s) > 1e6)
      throw InputError("--td: expected a time offset in seconds in [-1e6, 1e6], got " +
                       std::to_string(*o.td_s));
    c.td = eval::SequenceTd{*o.td_s, "--td"};
  } else if (const std::optional<std::string> seq = eval::sequenceFolderOf(o.gt_path)) {
    try {
      c.td = eval::sequenceTd(*seq);
    } catch (const eval::EvalError& e) {
      throw InputError(std::string("--est-clock camera: ") + e.what());
    }
  }
  if (!c.td) {
    throw InputError(
        "--est-clock camera: no camera-IMU offset td known for " + o.gt_path +
        ": give --td SECONDS (t_imu = t_cam + td), or a ground truth that is a palsim sequence folder "
        "(or its groundtruth.tum)");
  }
  c.offset_ns = std::llround(c.td->td_s * 1e9);
  return c;
}

std::string clockLine(const ClockShift& c) {
  char buf[512];
  if (!c.td) return "estimate clock    imu (stamps used as they are)";
  std::snprintf(buf, sizeof buf, "estimate clock    camera: stamps + td = %+.9g s (%s)", c.td->td_s,
                c.td->source.c_str());
  return buf;
}

/// Times in the JSON (and the plot) are seconds from t0_ns, the first ground-truth stamp.
std::string reportJson(const EvalCliOptions& o, const tj::EvalOptions& eo, const ClockShift& clock,
                       std::size_t gt_size, std::size_t est_size, std::int64_t t0_ns, const tj::EvalResult& r) {
  nlohmann::ordered_json j = {{"gt_file", o.gt_path}, {"est_file", o.est_path}, {"est_clock", o.est_clock}};
  if (clock.td) {
    j["td_s"] = clock.td->td_s;
    j["td_source"] = clock.td->source;
  }
  j.update(eval::trajectoryJson(r, eo, gt_size, est_size, t0_ns));
  return j.dump(2) + "\n";
}

void printTable(const EvalCliOptions& o, const tj::EvalOptions& eo, const ClockShift& clock,
                std::size_t gt_size, std::size_t est_size, const tj::EvalResult& r) {
  std::printf("ground truth      %s (%zu poses)\n", o.gt_path.c_str(), gt_size);
  std::printf("estimate          %s (%zu poses)\n", o.est_path.c_str(), est_size);
  std::printf("%s\n", clockLine(clock).c_str());
  std::fputs(eval::trajectoryTable(r, eo).c_str(), stdout);
  if (!o.json_out.empty()) std::printf("wrote %s\n", o.json_out.c_str());
  if (!o.plot_out.empty()) std::printf("wrote %s\n", o.plot_out.c_str());
  std::printf("%s\n", eval::trajectorySummaryLine(r).c_str());
}

/// A folder of its own under the system's temporary folder, removed with everything in it.
class TempDir {
 public:
  TempDir() {
    std::string pattern = (std::filesystem::temp_directory_path() / "palsim_eval_plot_XXXXXX").string();
    if (!::mkdtemp(pattern.data()))
      throw InputError(pattern + ": cannot create a temporary folder (" + std::strerror(errno) + ")");
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ignored;
    std::filesystem::remove_all(path_, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

/// The PNG bytes of the plotting script's `trajectory` picture of the report JSON.
std::string trajectoryPlotPng(const std::string& json) {
  const TempDir tmp;
  const std::filesystem::path json_path = tmp.path() / "eval.json", png_path = tmp.path() / "trajectory.png";
  writeFilesAtomically({{json_path.string(), json}});
  eval::runPlotScript({plotScriptPath(), ""}, {"trajectory", json_path.string(), png_path.string()});
  std::ifstream in(png_path, std::ios::binary);
  std::string png((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (!in.good() && !in.eof()) throw eval::EvalError(png_path.string() + ": cannot read the picture back");
  return png;
}

void runEval(const EvalCliOptions& o) {
  tj::EvalOptions eo = evalOptions(o);
  const ClockShift clock = clockShift(o);
  eo.est_time_offset_ns = clock.offset_ns;
  const tj::PoseList gt = tj::readTrajectoryFile(o.gt_path);
  const tj::PoseList est = tj::readTrajectoryFile(o.est_path);
  tj::EvalResult r;
  try {
    r = tj::evaluate(gt, est, eo);
  } catch (const tj::TrajectoryError& e) {
    throw InputError("evaluating " + o.est_path + " against " + o.gt_path + ": " + e.what());
  }
  const std::string json = reportJson(o, eo, clock, gt.size(), est.size(), gt.front().t_ns, r);
  std::vector<std::pair<std::string, std::string>> files;
  if (!o.json_out.empty()) files.emplace_back(o.json_out, json);
  if (!o.plot_out.empty()) {
    try {
      files.emplace_back(o.plot_out, trajectoryPlotPng(json));
    } catch (const eval::EvalError& e) {
      throw InputError(o.plot_out + ": " + e.what());
    }
  }
  writeFilesAtomically(files);
  printTable(o, eo, clock, gt.size(), est.size(), r);
  std::fflush(stdout);
}

}  // namespace

void addEvalCommand(CLI::App& app) {
  auto opt = std::make_shared<EvalCliOptions>();
  auto* c =
      app.add_subcommand("eval",
                         "Trajectory error of an estimate against ground truth: ATE after alignment and RPE "
                         "over 10..50 % of the ground-truth path, all pairs pooled (LF-VIO paper metrics, "
                         "rpg_trajectory_evaluation conventions)");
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
  c->add_option(
       "--est-clock", opt->est_clock,
       "Clock of the estimate's stamps: imu (as palsim vio writes them), or camera (the image stamp, as "
       "LF-VIO and VINS-Mono write): then shifted by td (t_imu = t_cam + td) before matching")
      ->check(CLI::IsMember({"imu", "camera"}))
      ->capture_default_str();
  c->add_option(
      "--td", opt->td_s,
      "Camera-IMU offset td [s] for --est-clock camera; default: the sequence's (GT a palsim sequence "
      "folder or its groundtruth.tum: sequence.yaml rig.td_s, else calib/)");
  c->add_option("--json", opt->json_out, "Write every figure as JSON to this file");
  c->add_option("--plot", opt->plot_out,
                "Write a PNG: top-down xy view and the ATE error over time (drawn with matplotlib by "
                "tools/plots/palsim_plots.py; Python: PALSIM_PYTHON, else /usr/bin/python3)");
  c->callback([opt] { runEval(*opt); });
}

}  // namespace palsim::cli
