// Small file helpers shared by the test suites that compare generated folders byte for byte.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <functional>
#include <system_error>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

namespace palsim::testing {

/// The bytes of a file ("" if it cannot be read).
inline std::string readFile(const std::filesystem::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::ostringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

/// An empty folder <tmp>/<prefix>_<name>_<pid> (removed first if it exists).
inline std::filesystem::path freshTempDir(const std::string& prefix, const std::string& name) {
  const std::filesystem::path d =
      std::filesystem::temp_directory_path() / (prefix + "_" + name + "_" + std::to_string(::getpid()));
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

/// Every file below root: relative path -> bytes.
inline std::map<std::string, std::string> snapshot(const std::filesystem::path& root) {
  std::map<std::string, std::string> m;
  for (const auto& e : std::filesystem::recursive_directory_iterator(root))
    if (e.is_regular_file()) m[std::filesystem::relative(e.path(), root).string()] = readFile(e.path());
  return m;
}

/// A generated sequence shared by every test process of a build: `make(dir)` writes it into a fresh
/// folder, which is then renamed to <PALSIM_TEST_CACHE_DIR>/<name> (ctest runs each test case in its
/// own process, so a per-suite fixture would render it once per case). Two processes racing both
/// generate, one rename wins; generation is deterministic, so either copy is the same. The name
/// must change whenever the config does.
inline std::filesystem::path cachedSequence(const std::string& name,
                                            const std::function<void(const std::filesystem::path&)>& make) {
  const std::filesystem::path cache = PALSIM_TEST_CACHE_DIR;
  const std::filesystem::path final_dir = cache / name;
  if (std::filesystem::exists(final_dir / "manifest.yaml")) return final_dir;
  std::filesystem::create_directories(cache);
  const std::filesystem::path tmp = cache / (name + ".tmp" + std::to_string(::getpid()));
  std::filesystem::remove_all(tmp);
  make(tmp);
  std::error_code ec;
  std::filesystem::rename(tmp, final_dir, ec);
  if (ec) std::filesystem::remove_all(tmp);  // another process was first
  return final_dir;
}

}  // namespace palsim::testing
