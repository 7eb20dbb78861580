#include "sim/sequence/strict_yaml.h"

#include <charconv>
#include <cmath>
#include <limits>

namespace palsim::sequence {

namespace {

std::string scalarText(const YAML::Node& n) {
  if (n.IsScalar()) return "'" + n.Scalar() + "'";
  if (n.IsSequence()) return "a list";
  if (n.IsMap()) return "a mapping";
  return "nothing";
}

}  // namespace

StrictMap::StrictMap(const YAML::Node& node, std::string file, std::string where)
    : node_(node), file_(std::move(file)), where_(std::move(where)) {
  if (node_ && !node_.IsNull() && !node_.IsMap())
    throw ConfigError(file_ + ":" + std::to_string(node_.Mark().line + 1) + ": " + (where_.empty() ? "the file" : where_) +
                      ": expected a mapping of keys, got " + scalarText(node_));
}

std::string StrictMap::at(const std::string& key) const {
  YAML::Node n = node_ && node_.IsMap() ? node_[key] : YAML::Node();
  const int line = n && n.Mark().line >= 0 ? n.Mark().line + 1 : (node_ && node_.Mark().line >= 0 ? node_.Mark().line + 1 : 0);
  std::string s = file_;
  if (line > 0) {
    s += ':';
    s += std::to_string(line);
  }
  s += ": ";
  s += path(key);
  return s;
}

void StrictMap::fail(const std::string& key, const std::string& what) const { throw ConfigError(at(key) + ": " + what); }

bool StrictMap::has(const std::string& key) const { return node_ && node_.IsMap() && node_[key]; }

YAML::Node StrictMap::raw(const std::string& key) {
  if (!has(key)) return YAML::Node();
  used_.insert(key);
  return node_[key];
}

StrictMap StrictMap::map(const std::string& key) { return StrictMap(raw(key), file_, path(key)); }

bool StrictMap::get(const std::string& key, double* out) {
  if (!has(key)) return false;
  const YAML::Node n = raw(key);
  if (!n.IsScalar()) fail(key, "expected a number, got " + scalarText(n));
  const std::string& s = n.Scalar();
  double v = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size() || !std::isfinite(v))
    fail(key, "expected a finite number, got '" + s + "'");
  *out = v;
  return true;
}

bool StrictMap::get(const std::string& key, std::int64_t* out) {
  if (!has(key)) return false;
  const YAML::Node n = raw(key);
  if (!n.IsScalar()) fail(key, "expected an integer, got " + scalarText(n));
  const std::string& s = n.Scalar();
  std::int64_t v = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size()) fail(key, "expected an integer, got '" + s + "'");
  *out = v;
  return true;
}

bool StrictMap::get(const std::string& key, int* out) {
  std::int64_t v = 0;
  if (!get(key, &v)) return false;
  if (v < std::numeric_limits<int>::min() || v > std::numeric_limits<int>::max())
    fail(key, "integer out of range: " + std::to_string(v));
  *out = int(v);
  return true;
}

bool StrictMap::get(const std::string& key, std::uint64_t* out) {
  if (!has(key)) return false;
  const YAML::Node n = raw(key);
  if (!n.IsScalar()) fail(key, "expected a non-negative integer, got " + scalarText(n));
  const std::string& s = n.Scalar();
  std::uint64_t v = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || ptr != s.data() + s.size()) fail(key, "expected a non-negative integer, got '" + s + "'");
  *out = v;
  return true;
}

bool StrictMap::get(const std::string& key, bool* out) {
  if (!has(key)) return false;
  const YAML::Node n = raw(key);
  const std::string s = n.IsScalar() ? n.Scalar() : "";
  if (s == "true" || s == "True" || s == "yes") {
    *out = true;
  } else if (s == "false" || s == "False" || s == "no") {
    *out = false;
  } else {
    fail(key, "expected true or false, got " + scalarText(n));
  }
  return true;
}

bool StrictMap::get(const std::string& key, std::string* out) {
  if (!has(key)) return false;
  const YAML::Node n = raw(key);
  if (!n.IsScalar()) fail(key, "expected a string, got " + scalarText(n));
  *out = n.Scalar();
  return true;
}

std::vector<double> StrictMap::numbers(const std::string& key, const YAML::Node& n, std::size_t count) {
  std::vector<double> v;
  auto number = [&](const YAML::Node& e) {
    if (!e.IsScalar()) fail(key, "expected numbers, got " + scalarText(e));
    double x = 0;
    const std::string& s = e.Scalar();
    const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), x);
    if (ec != std::errc() || ptr != s.data() + s.size() || !std::isfinite(x))
      fail(key, "expected a finite number, got '" + s + "'");
    v.push_back(x);
  };
  if (!n.IsSequence()) fail(key, "expected a list of " + std::to_string(count) + " numbers, got " + scalarText(n));
  for (const YAML::Node& e : n) {
    if (e.IsSequence()) {
      for (const YAML::Node& x : e) number(x);
    } else {
      number(e);
    }
  }
  if (v.size() != count)
    fail(key, "expected " + std::to_string(count) + " numbers, got " + std::to_string(v.size()));
  return v;
}

bool StrictMap::get(const std::string& key, Eigen::Vector3d* out) {
  if (!has(key)) return false;
  const std::vector<double> v = numbers(key, raw(key), 3);
  *out = Eigen::Vector3d(v[0], v[1], v[2]);
  return true;
}

bool StrictMap::get(const std::string& key, Eigen::Vector3f* out) {
  Eigen::Vector3d d;
  if (!get(key, &d)) return false;
  *out = d.cast<float>();
  return true;
}

bool StrictMap::get(const std::string& key, Eigen::Matrix3d* out) {
  if (!has(key)) return false;
  const std::vector<double> v = numbers(key, raw(key), 9);
  for (int i = 0; i < 9; ++i) (*out)(i / 3, i % 3) = v[i];
  return true;
}

bool StrictMap::get(const std::string& key, Eigen::Matrix4d* out) {
  if (!has(key)) return false;
  const std::vector<double> v = numbers(key, raw(key), 16);
  for (int i = 0; i < 16; ++i) (*out)(i / 4, i % 4) = v[i];
  return true;
}

void StrictMap::finish(const std::vector<std::string>& allowed) const {
  if (!node_ || !node_.IsMap()) return;
  for (const auto& kv : node_) {
    const std::string key = kv.first.as<std::string>();
    if (used_.count(key)) continue;
    std::string list;
    for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
    throw ConfigError(file_ + ":" + std::to_string(kv.first.Mark().line + 1) + ": " + path(key) +
                      ": unknown key (allowed here: " + list + ")");
  }
}

}  // namespace palsim::sequence
