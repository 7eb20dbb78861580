// `palsim generate`: a dataset (EuRoC layout + ground truth + calibration) from a sequence config.
#pragma once

#include <CLI/CLI.hpp>

namespace palsim::cli {

void addGenerateCommand(CLI::App& app);

}  // namespace palsim::cli
