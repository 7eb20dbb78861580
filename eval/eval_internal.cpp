#include "eval/eval_internal.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <system_error>

#include "eval/sequence_truth.h"

namespace palsim::eval::internal {

std::string shortest(double v) {
  if (std::isnan(v)) return "nan";
  char buf[64];
  const auto [p, ec] = std::to_chars(buf, buf + sizeof buf, v);
  return ec == std::errc() ? std::string(buf, p) : std::string("nan");
}

std::string fixed(double v, int decimals) {
  if (std::isnan(v)) return "nan";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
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

namespace {

std::string trimField(const std::string& s) {
  std::size_t b = 0, e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t' || s[b] == '\r')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t' || s[e - 1] == '\r')) --e;
  return s.substr(b, e - b);
}

std::vector<std::string> splitFields(const std::string& line) {
  std::vector<std::string> out;
  std::size_t begin = 0;
  while (true) {
    const std::size_t end = line.find(',', begin);
    out.push_back(trimField(line.substr(begin, end == std::string::npos ? std::string::npos : end - begin)));
    if (end == std::string::npos) break;
    begin = end + 1;
  }
  if (out.size() > 1 && out.back().empty()) out.pop_back();
  return out;
}

}  // namespace

std::optional<std::size_t> CsvFile::column(const std::string& name) const {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return i;
  return std::nullopt;
}

void csvFail(const std::string& path, long line, const std::string& what) {
  throw EvalError(path + ": " + (line > 0 ? "line " + std::to_string(line) + ": " : std::string()) + what);
}

CsvFile readCsvFile(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) csvFail(path, 0, "is a folder, expected a csv file");
  std::ifstream in(path, std::ios::binary);
  if (!in) csvFail(path, 0, "cannot open the file (" + std::string(std::strerror(errno)) + ")");
  CsvFile f;
  f.path = path;
  std::string raw;
  long line_no = 0;
  while (std::getline(in, raw)) {
    ++line_no;
    if (line_no == 1 && raw.rfind("\xEF\xBB\xBF", 0) == 0) raw.erase(0, 3);
    const std::string line = trimField(raw);
    if (line.empty()) continue;
    if (line.front() == '#') {
      // Before the data, the last '#' line with a comma is the header (earlier ones are comments;
      // a line without commas is the header only while nothing better came).
      const bool has_comma = line.find(',') != std::string::npos;
      if (f.rows.empty() && (has_comma || f.header.size() <= 1)) {
        f.header = splitFields(line.substr(1));
        f.header_line = line_no;
      }
      continue;
    }
    f.rows.push_back({line_no, splitFields(line)});
  }
  if (in.bad()) csvFail(path, 0, "error while reading the file");
  return f;
}

std::int64_t csvInt(const CsvFile& file, const CsvFile::Row& row, std::size_t col, const std::string& name) {
  const std::string& s = row.fields.at(col);
  std::int64_t v = 0;
  const char* b = s.data();
  if (!s.empty() && *b == '+') ++b;
  const auto [p, ec] = std::from_chars(b, s.data() + s.size(), v);
  if (s.empty() || ec != std::errc() || p != s.data() + s.size())
    csvFail(file.path, row.line, "column '" + name + "': expected an integer, got '" + s + "'");
  return v;
}

double csvNumber(const CsvFile& file, const CsvFile::Row& row, std::size_t col, const std::string& name,
                 bool allow_nan) {
  const std::string& s = row.fields.at(col);
  double v = 0;
  const char* b = s.data();
  if (!s.empty() && *b == '+') ++b;
  const auto [p, ec] = std::from_chars(b, s.data() + s.size(), v);
  const bool parsed = !s.empty() && ec == std::errc() && p == s.data() + s.size();
  if (parsed && (std::isfinite(v) || (allow_nan && std::isnan(v)))) return v;
  csvFail(
      file.path, row.line,
      "column '" + name + "': expected a finite number" + (allow_nan ? " or nan" : "") + ", got '" + s + "'");
}

}  // namespace palsim::eval::internal
