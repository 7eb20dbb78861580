// Parsing of small option values shared by the subcommands.
#pragma once

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <utility>

#include "tools/cli_common.h"

namespace palsim::cli {

/// "MIN:MAX" (two numbers separated by a colon) of option `option`; InputError otherwise. With
/// open_ends, either side may be empty and reads as NaN ("10:" = from 10 on, ":50" = up to 50).
inline std::pair<double, double> parseRange(const std::string& text, const std::string& option,
                                            bool open_ends = false) {
  const auto colon = text.find(':');
  try {
    if (colon == std::string::npos) throw std::invalid_argument("no colon");
    const std::string a = text.substr(0, colon), b = text.substr(colon + 1);
    auto number = [&](const std::string& s) -> double {
      if (s.empty() && open_ends) return std::nan("");
      std::size_t n = 0;
      const double x = std::stod(s, &n);
      if (n != s.size()) throw std::invalid_argument("trailing characters");
      return x;
    };
    return {number(a), number(b)};
  } catch (const std::exception&) {
    throw InputError(option + " '" + text + "': expected MIN:MAX (two numbers separated by a colon)");
  }
}

/// A band's label in file and folder names: "MIN-MAX" in degrees (40-120, 42.5-90). `palsim vio`
/// names a --band's output folder with it ({band}) and `palsim experiment` its runs, which must agree.
inline std::string bandLabel(double min_deg, double max_deg) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g-%g", min_deg, max_deg);
  return buf;
}

}  // namespace palsim::cli
