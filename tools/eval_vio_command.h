// `palsim eval-vio SEQ RUN_DIR`: the ground-truth report of a VIO run folder (eval/vio_report.h).
#pragma once

#include <CLI/CLI.hpp>

namespace palsim::cli {

/// Registers the `eval-vio` subcommand on the app.
void addEvalVioCommand(CLI::App& app);

}  // namespace palsim::cli
