// `palsim bag info FILE`: topics, types, counts, rates and time span of a ROS1 bag.
#pragma once

#include <CLI/CLI.hpp>

namespace palsim::cli {

void addBagCommand(CLI::App& app);

}  // namespace palsim::cli
