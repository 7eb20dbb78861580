// Small pieces shared by the subcommands of the palsim CLI.
#pragma once

#include <stdexcept>
#include <string>

namespace palsim::cli {

/// Bad input that main() turns into "palsim: error: ..." and exit code 1.
class InputError : public std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Where the repo's data lives (config/, trajectories/specs/): PALSIM_DATA_DIR or the source tree.
std::string dataDir();

/// The plotting script of every report picture (eval/plot.h), shipped in the data dir; the CLI hands
/// it to eval, which does not know where it lives.
inline std::string plotScriptPath() { return dataDir() + "/tools/plots/palsim_plots.py"; }

/// The built-in PAL calibration (the LF-VIO paper's camera) shipped with the repo.
/// PALSIM_DATA_DIR overrides where the repo's data lives.
std::string builtinCalibrationPath();

}  // namespace palsim::cli
