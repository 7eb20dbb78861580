// Runs the real palsim binary (PALSIM_BIN, set by ctest) for the end-to-end CLI tests.
#pragma once

#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace palsim::testing {

struct CliRun {
  int exit_code = -1;
  std::string out;  // stdout, and stderr when merged
};

inline std::string palsimBinary() {
  const char* b = std::getenv("PALSIM_BIN");
  return b ? b : "palsim";
}

/// `palsim ARGS` with `input` on stdin; captures stdout (+ stderr when merge_stderr). `env`: shell
/// assignments put before the command ("NAME=value ...", quoted by the caller where needed).
inline CliRun runPalsim(const std::string& args, const std::string& input = "", bool merge_stderr = true,
                        const std::string& env = "") {
  const auto dir = std::filesystem::temp_directory_path() / ("palsim_cli_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto in = dir / "stdin.txt";
  std::ofstream(in) << input;
  const std::string cmd = (env.empty() ? "" : env + " ") + palsimBinary() + " " + args + " < " + in.string() + (merge_stderr ? " 2>&1" : " 2>/dev/null");
  CliRun r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  std::size_t n = 0;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

/// The last non-empty line of a command's output.
inline std::string lastLine(const std::string& text) {
  std::istringstream in(text);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  return last;
}

}  // namespace palsim::testing
