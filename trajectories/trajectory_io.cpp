// TUM and EuRoC trajectory readers, format detection and the TUM writer (trajectory_io.h).
#include "trajectories/trajectory_io.h"

#include <array>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <string_view>
#include <system_error>
#include <vector>

namespace palsim::trajectories {

namespace {

[[noreturn]] void fail(const std::string& path, long line_no, const std::string& what) {
  std::string msg = path + ": ";
  if (line_no > 0) msg += "line " + std::to_string(line_no) + ": ";
  throw TrajectoryError(msg + what);
}

std::string readTextFile(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) fail(path, 0, "is a directory, expected a trajectory file");
  std::ifstream in(path, std::ios::binary);
  if (!in.is_open()) fail(path, 0, std::string("cannot open the file (") + std::strerror(errno) + ")");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) fail(path, 0, "error while reading the file");
  return text.str();
}

std::string_view trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t\r");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t\r");
  return s.substr(first, last - first + 1);
}

/// Calls row(line_no, trimmed line) for every non-blank line that is not a '#' comment.
template <class Fn>
void forEachDataLine(const std::string& text, Fn&& row) {
  long line_no = 0;
  std::size_t begin = 0;
  while (begin < text.size()) {
    std::size_t end = text.find('\n', begin);
    if (end == std::string::npos) end = text.size();
    ++line_no;
    const std::string_view line = trim(std::string_view(text).substr(begin, end - begin));
    if (!line.empty() && line.front() != '#') row(line_no, line);
    begin = end + 1;
  }
}

std::vector<std::string_view> splitWhitespace(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    if (i == line.size()) break;
    std::size_t j = i;
    while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
    out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

std::vector<std::string_view> splitCommas(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t begin = 0;
  while (true) {
    const std::size_t end = line.find(',', begin);
    out.push_back(
        trim(line.substr(begin, end == std::string_view::npos ? std::string_view::npos : end - begin)));
    if (end == std::string_view::npos) break;
    begin = end + 1;
  }
  // A trailing comma ("...,0.07,") leaves one empty field that is not a column.
  if (out.size() > 1 && out.back().empty()) out.pop_back();
  return out;
}

/// Decimal number "[+-]digits[.digits][(e|E)[+-]digits]" times 10^scale_pow10, rounded half away
/// from zero to an integer, in pure integer arithmetic.
bool parseDecimalScaled(std::string_view s, int scale_pow10, std::int64_t* out) {
  std::size_t i = 0;
  bool negative = false;
  if (i < s.size() && (s[i] == '+' || s[i] == '-')) negative = s[i++] == '-';
  std::string digits;
  int frac_len = 0;
  bool seen_dot = false;
  for (; i < s.size(); ++i) {
    const char c = s[i];
    if (c >= '0' && c <= '9') {
      digits.push_back(c);
      if (seen_dot) ++frac_len;
    } else if (c == '.' && !seen_dot) {
      seen_dot = true;
    } else {
      break;
    }
  }
  if (digits.empty()) return false;
  long exponent = 0;
  if (i < s.size() && (s[i] == 'e' || s[i] == 'E')) {
    ++i;
    bool exp_negative = false;
    if (i < s.size() && (s[i] == '+' || s[i] == '-')) exp_negative = s[i++] == '-';
    if (i == s.size()) return false;
    for (; i < s.size(); ++i) {
      if (s[i] < '0' || s[i] > '9') return false;
      exponent = exponent * 10 + (s[i] - '0');
      if (exponent > 100000) return false;
    }
    if (exp_negative) exponent = -exponent;
  }
  if (i != s.size()) return false;

  // value = digits * 10^shift
  const long shift = exponent - frac_len + scale_pow10;
  const std::size_t first_nonzero = digits.find_first_not_of('0');
  if (first_nonzero == std::string::npos) {
    *out = 0;
    return true;
  }
  digits.erase(0, first_nonzero);
  std::size_t keep = digits.size();  // digits that form the integer part
  int round_digit = 0;
  if (shift < 0) {
    const long drop = -shift;
    if (drop > static_cast<long>(digits.size())) {
      keep = 0;  // below 0.1 of a unit: rounds to 0
    } else {
      keep = digits.size() - static_cast<std::size_t>(drop);
      round_digit = digits[keep] - '0';
    }
  } else if (shift > 19) {
    return false;
  }
  constexpr std::uint64_t kMax = static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());
  std::uint64_t v = 0;
  auto push = [&](int d) {
    if (v > (kMax - static_cast<std::uint64_t>(d)) / 10) return false;
    v = v * 10 + static_cast<std::uint64_t>(d);
    return true;
  };
  for (std::size_t k = 0; k < keep; ++k)
    if (!push(digits[k] - '0')) return false;
  for (long k = 0; k < shift; ++k)
    if (!push(0)) return false;
  if (round_digit >= 5) {
    if (v == kMax) return false;
    ++v;
  }
  *out = negative ? -static_cast<std::int64_t>(v) : static_cast<std::int64_t>(v);
  return true;
}

enum class NumberStatus { kOk, kNotANumber, kNonFinite };

NumberStatus parseDouble(std::string_view s, double* out) {
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  if (s.empty()) return NumberStatus::kNotANumber;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
  if (ec == std::errc::result_out_of_range) return NumberStatus::kNonFinite;
  if (ec != std::errc() || end != s.data() + s.size()) return NumberStatus::kNotANumber;
  return std::isfinite(*out) ? NumberStatus::kOk : NumberStatus::kNonFinite;
}

std::string quoted(std::string_view s) {
  std::string out;
  out.reserve(s.size() + 2);
  out.push_back('\'');
  out.append(s);
  out.push_back('\'');
  return out;
}

struct RowContext {
  const std::string& path;
  long line_no;
};

double number(const RowContext& at, std::string_view field, const char* name) {
  double v = 0;
  switch (parseDouble(field, &v)) {
    case NumberStatus::kOk:
      return v;
    case NumberStatus::kNonFinite:
      fail(at.path, at.line_no,
           std::string("expected a finite number for ") + name + ", got " + quoted(field));
    case NumberStatus::kNotANumber:
      break;
  }
  fail(at.path, at.line_no, std::string("expected a number for ") + name + ", got " + quoted(field));
}

Eigen::Quaterniond unitQuaternion(const RowContext& at, double w, double x, double y, double z,
                                  const char* order) {
  Eigen::Quaterniond q(w, x, y, z);
  const double norm = q.norm();
  if (!(std::abs(norm - 1.0) <= kQuaternionNormTolerance)) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.6g", norm);
    fail(at.path, at.line_no,
         std::string("expected a unit quaternion (") + order + "), got norm " + buf + " (tolerance " +
             std::to_string(kQuaternionNormTolerance) + ")");
  }
  if (q.squaredNorm() != 1.0) q.normalize();
  return q;
}

void appendPose(const RowContext& at, TimedPose pose, PoseList* poses) {
  if (!poses->empty() && pose.t_ns <= poses->back().t_ns) {
    fail(at.path, at.line_no,
         "expected a time stamp after the previous pose's " + formatSeconds(poses->back().t_ns) + " s, got " +
             formatSeconds(pose.t_ns) + " s (stamps must increase strictly)");
  }
  poses->push_back(pose);
}

constexpr const char* kTumColumns = "t[s] tx ty tz qx qy qz qw";

/// TUM layout; the stamp is seconds (scale_pow10 = 9) or nanoseconds (scale_pow10 = 0).
PoseList parseTumText(const std::string& path, const std::string& text, int scale_pow10) {
  PoseList poses;
  forEachDataLine(text, [&](long line_no, std::string_view line) {
    const RowContext at{path, line_no};
    const std::vector<std::string_view> f = splitWhitespace(line);
    if (f.size() != 8) {
      fail(path, line_no,
           std::string("expected 8 whitespace-separated columns '") + kTumColumns +
               "' (TUM, qx qy qz qw), got " + std::to_string(f.size()) +
               (line.find(',') != std::string_view::npos ? " (comma separated?)" : ""));
    }
    TimedPose pose;
    if (!parseDecimalScaled(f[0], scale_pow10, &pose.t_ns)) {
      double v = 0;
      const bool is_number = parseDouble(f[0], &v) == NumberStatus::kOk;
      fail(path, line_no,
           std::string("expected a time stamp in ") + (scale_pow10 == 9 ? "seconds" : "nanoseconds") +
               ", got " + quoted(f[0]) +
               (is_number ? " (out of the int64 nanosecond range; is it a nanosecond stamp?)" : ""));
    }
    pose.p_world_body = {number(at, f[1], "tx"), number(at, f[2], "ty"), number(at, f[3], "tz")};
    const double qx = number(at, f[4], "qx"), qy = number(at, f[5], "qy"), qz = number(at, f[6], "qz");
    const double qw = number(at, f[7], "qw");
    pose.q_world_body = unitQuaternion(at, qw, qx, qy, qz, "TUM order qx qy qz qw");
    appendPose(at, pose, &poses);
  });
  if (poses.empty()) fail(path, 0, std::string("contains no poses, expected lines '") + kTumColumns + "'");
  return poses;
}

PoseList parseEurocText(const std::string& path, const std::string& text) {
  PoseList poses;
  bool first_row = true;
  forEachDataLine(text, [&](long line_no, std::string_view line) {
    const RowContext at{path, line_no};
    const std::vector<std::string_view> f = splitCommas(line);
    // A header without '#' ("timestamp,p_RS_R_x,...") on the first row.
    const bool header = first_row && !f.empty() && !f[0].empty() &&
                        (std::isalpha(static_cast<unsigned char>(f[0].front())) != 0);
    first_row = false;
    if (header) return;
    if (f.size() < 8) {
      fail(path, line_no,
           "expected at least 8 comma-separated columns 't[ns], px, py, pz, qw, qx, qy, qz' (EuRoC, qw qx qy "
           "qz), "
           "got " +
               std::to_string(f.size()));
    }
    TimedPose pose;
    const auto [end, ec] = std::from_chars(f[0].data(), f[0].data() + f[0].size(), pose.t_ns);
    if (ec != std::errc() || end != f[0].data() + f[0].size()) {
      fail(path, line_no, "expected an integer time stamp in nanoseconds, got " + quoted(f[0]));
    }
    pose.p_world_body = {number(at, f[1], "p_x"), number(at, f[2], "p_y"), number(at, f[3], "p_z")};
    const double qw = number(at, f[4], "q_w"), qx = number(at, f[5], "q_x"), qy = number(at, f[6], "q_y");
    const double qz = number(at, f[7], "q_z");
    pose.q_world_body = unitQuaternion(at, qw, qx, qy, qz, "EuRoC order qw qx qy qz");
    appendPose(at, pose, &poses);
  });
  if (poses.empty())
    fail(path, 0, "contains no poses, expected EuRoC rows 't[ns], px, py, pz, qw, qx, qy, qz, ...'");
  return poses;
}

std::string shortestDouble(double v) {
  std::array<char, 32> buf;
  const auto [end, ec] = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  return ec == std::errc() ? std::string(buf.data(), end) : std::string("nan");
}

}  // namespace

std::string formatSeconds(std::int64_t t_ns) {
  // Magnitude as unsigned so that INT64_MIN has one too.
  const bool negative = t_ns < 0;
  const std::uint64_t mag =
      negative ? std::uint64_t{0} - static_cast<std::uint64_t>(t_ns) : static_cast<std::uint64_t>(t_ns);
  char buf[40];
  std::snprintf(buf, sizeof buf, "%s%llu.%09llu", negative ? "-" : "",
                static_cast<unsigned long long>(mag / 1000000000u),
                static_cast<unsigned long long>(mag % 1000000000u));
  return buf;
}

bool parseSecondsToNs(const std::string& text, std::int64_t* t_ns) {
  return parseDecimalScaled(text, 9, t_ns);
}

PoseList readTumFile(const std::string& path) { return parseTumText(path, readTextFile(path), 9); }

PoseList readEurocGroundTruth(const std::string& path) { return parseEurocText(path, readTextFile(path)); }

PoseList readTrajectoryFile(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    const std::filesystem::path dir(path);
    const std::filesystem::path tum = dir / "groundtruth.tum";
    if (std::filesystem::exists(tum, ec)) return readTumFile(tum.string());
    const std::filesystem::path euroc = dir / "mav0" / "state_groundtruth_estimate0" / "data.csv";
    if (std::filesystem::exists(euroc, ec)) return readEurocGroundTruth(euroc.string());
    fail(path, 0,
         "is a directory without groundtruth.tum or mav0/state_groundtruth_estimate0/data.csv, expected a "
         "generated sequence or a trajectory file");
  }
  const std::string text = readTextFile(path);
  // The first non-blank line decides: a comma-separated '#' header ("#timestamp, p_RS_R_x [m], ...")
  // or a comma-separated row is EuRoC; a whitespace-separated row is TUM, with a stamp of
  // nanosecond magnitude (>= 1e11 "s", i.e. after the year 5000) meaning TUM layout in nanoseconds.
  std::size_t begin = 0;
  while (begin < text.size()) {
    std::size_t end = text.find('\n', begin);
    if (end == std::string::npos) end = text.size();
    const std::string_view line = trim(std::string_view(text).substr(begin, end - begin));
    begin = end + 1;
    if (line.empty()) continue;
    if (line.front() == '#') {
      if (line.find(',') != std::string_view::npos && line.find("timestamp") != std::string_view::npos)
        return parseEurocText(path, text);
      continue;
    }
    if (line.find(',') != std::string_view::npos) return parseEurocText(path, text);
    const std::vector<std::string_view> f = splitWhitespace(line);
    double t = 0;
    if (!f.empty() && parseDouble(f[0], &t) == NumberStatus::kOk && std::abs(t) >= 1e11)
      return parseTumText(path, text, 0);
    break;
  }
  return parseTumText(path, text, 9);
}

std::string formatTum(const PoseList& poses, const std::string& path) {
  std::string out = "# t[s] tx ty tz qx qy qz qw\n";
  out.reserve(out.size() + poses.size() * 160);
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const TimedPose& p = poses[i];
    const Eigen::Quaterniond& q = p.q_world_body;
    if (!p.p_world_body.allFinite() || !q.coeffs().allFinite()) {
      throw TrajectoryError(path + ": pose " + std::to_string(i) + " is not finite, not written");
    }
    if (i > 0 && p.t_ns <= poses[i - 1].t_ns) {
      throw TrajectoryError(path + ": pose " + std::to_string(i) + " at " + formatSeconds(p.t_ns) +
                            " s does not come after the previous one, not written");
    }
    out += formatSeconds(p.t_ns);
    for (const double v :
         {p.p_world_body.x(), p.p_world_body.y(), p.p_world_body.z(), q.x(), q.y(), q.z(), q.w()}) {
      out += ' ';
      out += shortestDouble(v);
    }
    out += '\n';
  }
  return out;
}

void writeTum(const std::string& path, const PoseList& poses) {
  const std::string out = formatTum(poses, path);
  const std::string tmp_path = path + ".tmp";
  {
    std::ofstream file(tmp_path, std::ios::binary | std::ios::trunc);
    if (!file.is_open()) {
      throw TrajectoryError(path + ": cannot create '" + tmp_path + "' (" + std::strerror(errno) + ")");
    }
    file.write(out.data(), static_cast<std::streamsize>(out.size()));
    file.flush();
    if (!file.good()) {
      file.close();
      std::error_code ignored;
      std::filesystem::remove(tmp_path, ignored);
      throw TrajectoryError(path + ": error while writing '" + tmp_path + "'");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp_path, path, ec);
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(tmp_path, ignored);
    throw TrajectoryError(path + ": cannot rename '" + tmp_path + "' over it (" + ec.message() + ")");
  }
}

}  // namespace palsim::trajectories
