// Running the plotting script (plot.h).
#include "eval/plot.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "eval/sequence_truth.h"

extern char** environ;

namespace palsim::eval {

namespace {

struct ProcessResult {
  bool started = false;
  std::string start_error;  ///< why not, when not
  int exit_code = -1;       ///< -1 when killed by a signal
  std::string output;       ///< stdout and stderr
};

/// argv[0] found on PATH when it has no '/', run with its stdout and stderr captured.
ProcessResult runProcess(const std::vector<std::string>& argv) {
  ProcessResult r;
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    r.start_error = std::string("pipe: ") + std::strerror(errno);
    return r;
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDOUT_FILENO);
  posix_spawn_file_actions_adddup2(&actions, fds[1], STDERR_FILENO);
  posix_spawn_file_actions_addopen(&actions, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  pid_t pid = 0;
  const int err = ::posix_spawnp(&pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  ::close(fds[1]);
  if (err != 0) {
    ::close(fds[0]);
    r.start_error = argv[0] + ": cannot run it (" + std::strerror(err) + ")";
    return r;
  }
  r.started = true;
  char buf[4096];
  for (;;) {
    const ssize_t n = ::read(fds[0], buf, sizeof buf);
    if (n > 0) r.output.append(buf, static_cast<std::size_t>(n));
    if (n == 0 || (n < 0 && errno != EINTR)) break;
  }
  ::close(fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

std::string trimmed(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
  return s;
}

}  // namespace

void PlotScript::validate() const {
  if (script.empty()) throw EvalError("plot script: no path given");
  std::error_code ec;
  if (!std::filesystem::is_regular_file(script, ec) || ::access(script.c_str(), R_OK) != 0)
    throw EvalError(script + ": the plotting script is not there (is PALSIM_DATA_DIR the source tree?)");
}

std::string plotPython() {
  if (const char* p = std::getenv("PALSIM_PYTHON"); p && *p) return p;
  static const std::string chosen = [] {
    const std::string debian = "/usr/bin/python3";
    if (::access(debian.c_str(), X_OK) == 0) {
      const ProcessResult r = runProcess({debian, "-c", "import matplotlib"});
      if (r.started && r.exit_code == 0) return debian;
    }
    return std::string("python3");
  }();
  return chosen;
}

void runPlotScript(const PlotScript& plots, const std::vector<std::string>& args) {
  plots.validate();
  std::vector<std::string> argv = {plots.python.empty() ? plotPython() : plots.python, plots.script};
  argv.insert(argv.end(), args.begin(), args.end());
  const std::string what = plots.script + (args.empty() ? "" : " " + args.front());
  const ProcessResult r = runProcess(argv);
  if (!r.started) throw EvalError(what + ": " + r.start_error);
  if (r.exit_code != 0)
    throw EvalError(what + ": failed (" +
                    (r.exit_code < 0 ? std::string("killed") : "exit code " + std::to_string(r.exit_code)) +
                    ", " + argv.front() + "): " + trimmed(r.output));
}

}  // namespace palsim::eval
