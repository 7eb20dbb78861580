// `palsim vio SEQ`: the in-tree VIO over a sequence folder (EuRoC layout), its trajectory (TUM),
// per-frame csv and initialization windows written to a run folder, and, when SEQ carries palsim's
// ground truth, the score. `palsim bench vio`: its speed with the images in memory.
#pragma once

#include <CLI/CLI.hpp>

namespace palsim::cli {

/// Makes `vio` run the estimator on its positional SEQ when no subcommand is given, and registers
/// `bench vio` under the existing `bench`.
void addVioRun(CLI::App& app, CLI::App* vio);

}  // namespace palsim::cli
