// palsim: synthetic PAL / fisheye data with exact ground truth, and a VIO to run on it.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <cstdlib>
#include <exception>

#include "tools/bag_command.h"
#include "tools/camera_command.h"
#include "tools/eval_command.h"
#include "tools/eval_vio_command.h"
#include "tools/experiment_command.h"
#include "tools/generate_command.h"
#include "tools/render_command.h"
#include "tools/vio_command.h"
#include "tools/cli_common.h"

namespace palsim::cli {
std::string dataDir() {
  const char* data = std::getenv("PALSIM_DATA_DIR");
  return data && *data ? data : PALSIM_SOURCE_DIR;
}
std::string builtinCalibrationPath() { return dataDir() + "/config/calib/pal_camodocal.yaml"; }
}  // namespace palsim::cli

int main(int argc, char** argv) {
  CLI::App app{"palsim " PALSIM_VERSION
               ": a simulator of panoramic annular (PAL), fisheye and catadioptric cameras with IMU and "
               "exact ground truth, and a VIO for them"};
  app.set_version_flag("--version", std::string("palsim ") + PALSIM_VERSION);
  app.require_subcommand(1);
  palsim::cli::addCameraCommand(app);
  palsim::cli::addEvalCommand(app);
  palsim::cli::addEvalVioCommand(app);
  palsim::cli::addRenderCommands(app);
  palsim::cli::addGenerateCommand(app);
  palsim::cli::addBagCommand(app);
  palsim::cli::addVioCommands(app);
  palsim::cli::addExperimentCommand(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "palsim: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
