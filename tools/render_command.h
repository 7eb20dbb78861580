// `palsim render`, `palsim bench render`, `palsim scene info|export`.
#pragma once

#include <CLI/CLI.hpp>

namespace palsim::cli {

void addRenderCommands(CLI::App& app);

}  // namespace palsim::cli
