// `palsim eval-vio SEQ RUN_DIR [--out DIR]`: scores a VIO run folder (est.tum, frames.csv, init.csv)
// against the exact ground truth of the palsim sequence it ran on, prints the table and, as its last
// line, the summary line, and writes the report folder (report.json, PNGs, index.html) atomically.
// The scoring and the report are eval/vio_report.h; this file parses options and prints.
#include "tools/eval_vio_command.h"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "eval/vio_report.h"
#include "tools/cli_common.h"

namespace palsim::cli {

namespace {

struct EvalVioCliOptions {
  std::string seq;
  std::string run;
  std::string out;  ///< default RUN/report
  double max_dt_s = 0.02;
};

void runEvalVio(const EvalVioCliOptions& o) {
  eval::VioReportOptions ro;
  if (!std::isfinite(o.max_dt_s) || o.max_dt_s < 0 || o.max_dt_s > 1e6)
    throw InputError("--max-dt: expected a time in seconds in [0, 1e6], got " + std::to_string(o.max_dt_s));
  ro.trajectory.max_dt_ns = std::llround(o.max_dt_s * 1e9);
  const std::string out = o.out.empty() ? (std::filesystem::path(o.run) / "report").string() : o.out;
  const eval::VioRunScore score = eval::scoreVioRun(o.seq, o.run, ro);
  eval::writeVioReport(score, out, {plotScriptPath(), ""});
  std::fputs(score.table().c_str(), stdout);
  std::printf("\nwrote %s/index.html (report.json and the pictures beside it)\n", out.c_str());
  std::printf("%s\n", score.summaryLine().c_str());
  std::fflush(stdout);
}

}  // namespace

void addEvalVioCommand(CLI::App& app) {
  auto opt = std::make_shared<EvalVioCliOptions>();
  auto* c = app.add_subcommand("eval-vio",
                               "Ground-truth report of a VIO run folder (est.tum, frames.csv, init.csv): ATE "
                               "/ RPE, initialization (time, "
                               "gravity, scale, velocity, biases), errors over time, features, timing; "
                               "table, JSON, PNGs (tools/plots/palsim_plots.py, matplotlib) and index.html");
  c->add_option("SEQ", opt->seq,
                "The palsim sequence folder the run was made on (groundtruth.tum, mav0/state_...)")
      ->required();
  c->add_option("RUN_DIR", opt->run, "The run folder: est.tum (required), frames.csv and init.csv (optional)")
      ->required();
  c->add_option("--out", opt->out, "Report folder (replaced atomically); default RUN_DIR/report");
  c->add_option("--max-dt", opt->max_dt_s, "Largest time difference of an associated pose pair [s]")
      ->capture_default_str();
  c->callback([opt] { runEvalVio(*opt); });
}

}  // namespace palsim::cli
