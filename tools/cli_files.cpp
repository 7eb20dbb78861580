#include "tools/cli_files.h"

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "tools/cli_common.h"

namespace palsim::cli {

namespace {

std::string writeTemporary(const std::string& path, const std::string& bytes) {
  const std::string tmp = path + ".tmp";
  std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
  if (!out.is_open()) throw InputError(path + ": cannot create '" + tmp + "' (" + std::strerror(errno) + ")");
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw InputError(path + ": error while writing '" + tmp + "'");
  }
  return tmp;
}

}  // namespace

void writeFilesAtomically(const std::vector<std::pair<std::string, std::string>>& files) {
  std::vector<std::string> tmps;
  auto cleanup = [&] {
    std::error_code ignored;
    for (const std::string& t : tmps) std::filesystem::remove(t, ignored);
  };
  try {
    for (const auto& [path, bytes] : files) tmps.push_back(writeTemporary(path, bytes));
  } catch (...) {
    cleanup();
    throw;
  }
  for (std::size_t i = 0; i < files.size(); ++i) {
    std::error_code ec;
    std::filesystem::rename(tmps[i], files[i].first, ec);
    if (ec) {
      cleanup();
      throw InputError(files[i].first + ": cannot rename '" + tmps[i] + "' over it (" + ec.message() + ")");
    }
  }
}

}  // namespace palsim::cli
