// The report pictures (`palsim eval --plot`, the eval-vio report) are drawn by one Python script
// with matplotlib, tools/plots/palsim_plots.py, from the JSON (and CSV) files the C++ writes: one
// plotting style for every picture, and the numbers in the pictures are the numbers in the files.
//
// eval does not know where the script lives: the CLI does (it sits in the data dir, cli::dataDir())
// and hands it in as a PlotScript. The script is run without a shell (fork/exec of the interpreter
// with the arguments as they are), so no path can inject a command.
#pragma once

#include <string>
#include <vector>

namespace palsim::eval {

/// The plotting script and the Python that runs it.
struct PlotScript {
  /// Path of palsim_plots.py (required).
  std::string script;
  /// The interpreter; empty: plotPython().
  std::string python;

  /// EvalError when `script` is empty or not a readable file.
  void validate() const;
};

/// The Python for the plots: the environment's PALSIM_PYTHON when set; else /usr/bin/python3 when
/// it can import matplotlib (Debian's python3-matplotlib; a pyenv or venv python3 first on PATH
/// usually has none); else python3 on PATH (whose missing matplotlib the script then reports, naming
/// the package to install). The import check runs once per process.
std::string plotPython();

/// Runs `python script args...` and waits for it. EvalError "PATH_OF_SCRIPT args[0]: <what the script
/// printed>" when it cannot be started or exits with a non-zero status (plots.validate() first).
void runPlotScript(const PlotScript& plots, const std::vector<std::string>& args);

}  // namespace palsim::eval
