#include "tools/bag_command.h"

#include <cstdio>
#include <memory>
#include <string>

#include "sim/rosbag/rosbag_io.h"

namespace palsim::cli {

void addBagCommand(CLI::App& app) {
  auto* bag = app.add_subcommand("bag", "ROS1 bags");
  bag->require_subcommand(1);
  auto file = std::make_shared<std::string>();
  auto* info = bag->add_subcommand("info", "Topics, message types, counts, rates and time span (like rosbag info)");
  info->add_option("FILE", *file, "A .bag file")->required();
  info->callback([file] { std::fputs(rosbag_io::formatBagInfo(rosbag_io::readBagInfo(*file)).c_str(), stdout); });
}

}  // namespace palsim::cli
