// Helpers shared by eval's .cpp files (not part of its API).
#pragma once

#include <string>
#include <vector>

namespace palsim::eval::internal {

/// Shortest decimal that reads back to the same double ("nan" for NaN).
std::string shortest(double v);

/// Writes `content` to path + ".tmp", then renames it to path. Throws EvalError naming the path.
void writeFileAtomic(const std::string& path, const std::string& content);

/// Nearest-rank percentile (p in [0, 1]) of values (sorted in place); NaN when empty.
double percentile(std::vector<double>* values, double p);

}  // namespace palsim::eval::internal
