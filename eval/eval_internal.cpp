#include "eval/eval_internal.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <system_error>

#include "eval/sequence_truth.h"

namespace palsim::eval::internal {

std::string shortest(double v) {
  if (std::isnan(v)) return "nan";
  char buf[64];
  const auto [p, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc() ? std::string(buf, p) : std::string("nan");
}

void writeFileAtomic(const std::string& path, const std::string& content) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw EvalError(path + ": cannot open for writing");
    f.write(content.data(), std::streamsize(content.size()));
    f.flush();
    if (!f) {
      f.close();
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw EvalError(path + ": write failed");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw EvalError(path + ": cannot rename the temporary file into place");
  }
}

double percentile(std::vector<double>* values, double p) {
  if (values->empty()) return std::numeric_limits<double>::quiet_NaN();
  const std::size_t n = values->size();
  std::size_t rank = std::size_t(std::ceil(p * double(n)));  // 1-based
  rank = std::clamp<std::size_t>(rank, 1, n);
  std::nth_element(values->begin(), values->begin() + std::ptrdiff_t(rank - 1), values->end());
  return (*values)[rank - 1];
}

}  // namespace palsim::eval::internal
