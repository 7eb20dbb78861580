// `palsim camera ...`: the lens tools (info, mask, project, unproject).
#pragma once

#include <CLI/CLI.hpp>

namespace palsim::cli {

/// Registers the `camera` subcommand and its children on the app.
void addCameraCommand(CLI::App& app);

}  // namespace palsim::cli
