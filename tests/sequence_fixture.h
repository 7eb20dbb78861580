// A rendered test sequence from a config text, generated once and cached (test_files.h
// cachedSequence). PALSIM_SOURCE in the text stands for the source tree (for calibration paths).
#pragma once

#include <filesystem>
#include <fstream>
#include <string>

#include "sim/sequence/config.h"
#include "sim/sequence/generator.h"
#include "tests/test_files.h"

namespace palsim::testing {

/// The cached sequence `name` (which must change whenever `config_yaml` does).
inline std::filesystem::path cachedGeneratedSequence(const std::string& name, std::string config_yaml) {
  for (auto at = config_yaml.find("PALSIM_SOURCE"); at != std::string::npos; at = config_yaml.find("PALSIM_SOURCE"))
    config_yaml.replace(at, 13, PALSIM_SOURCE_DIR);
  return cachedSequence(name, [&](const std::filesystem::path& out) {
    const std::filesystem::path cfg = out.string() + ".yaml";
    std::ofstream(cfg) << config_yaml;
    const sequence::SequenceConfig config = sequence::loadSequenceConfig(cfg.string(), PALSIM_SOURCE_DIR, {});
    std::filesystem::remove(cfg);
    sequence::GenerateOptions g;
    g.out_dir = out.string();
    g.data_dir = PALSIM_SOURCE_DIR;
    sequence::generateSequence(config, g);
  });
}

}  // namespace palsim::testing
