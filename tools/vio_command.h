// `palsim vio track SEQ`: the VIO front end over a sequence, every track scored against the exact
// ground truth when the sequence has it; `palsim bench vio-frontend`: the front end's speed.
#pragma once

#include <CLI/CLI.hpp>

namespace palsim::cli {

/// Registers `vio` (with `vio track`) and `bench vio-frontend` (under the existing `bench`).
void addVioCommands(CLI::App& app);

}  // namespace palsim::cli
