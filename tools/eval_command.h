// `palsim eval GT EST`: ATE and RPE of an estimated trajectory against ground truth, as the LF-VIO
// paper reports them (trajectories/metrics.h), with an optional JSON report and PNG plot.
#pragma once

#include <CLI/CLI.hpp>

namespace palsim::cli {

/// Registers the `eval` subcommand on the app.
void addEvalCommand(CLI::App& app);

}  // namespace palsim::cli
