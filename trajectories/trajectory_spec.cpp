#include "trajectories/trajectory_spec.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <limits>
#include <sstream>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

#include "trajectories/trajectory_io.h"

namespace palsim::trajectories {

namespace {

namespace fs = std::filesystem;

constexpr const char* kPalvio = "palvio_motion";
constexpr const char* kWaypoints = "waypoints";
constexpr const char* kFile = "file";
constexpr double kMaxFileSpanS = 1e6;  // start_s, duration_s of a file: keeps the ns arithmetic in range

// The double-valued PalvioMotionOptions fields, under their YAML keys (= the field names).
struct DoubleField {
  const char* key;
  double PalvioMotionOptions::*member;
};
constexpr DoubleField kPalvioFields[] = {
    {"duration_s", &PalvioMotionOptions::duration_s},
    {"start_time_s", &PalvioMotionOptions::start_time_s},
    {"x_min_m", &PalvioMotionOptions::x_min_m},
    {"x_max_m", &PalvioMotionOptions::x_max_m},
    {"y_min_m", &PalvioMotionOptions::y_min_m},
    {"y_max_m", &PalvioMotionOptions::y_max_m},
    {"wall_margin_m", &PalvioMotionOptions::wall_margin_m},
    {"z_min_m", &PalvioMotionOptions::z_min_m},
    {"z_max_m", &PalvioMotionOptions::z_max_m},
    {"max_speed_mps", &PalvioMotionOptions::max_speed_mps},
    {"max_accel_mps2", &PalvioMotionOptions::max_accel_mps2},
    {"yaw_rate_peak_radps", &PalvioMotionOptions::yaw_rate_peak_radps},
    {"max_tilt_deg", &PalvioMotionOptions::max_tilt_deg},
    {"knot_spacing_s", &PalvioMotionOptions::knot_spacing_s},
    {"start_still_s", &PalvioMotionOptions::start_still_s},
};

struct FitField {
  const char* key;
  double FitOptions::*member;
};
constexpr FitField kFitFields[] = {
    {"knot_spacing_s", &FitOptions::knot_spacing_s},
    {"position_weight", &FitOptions::position_weight},
    {"rotation_weight", &FitOptions::rotation_weight},
    {"jerk_weight", &FitOptions::jerk_weight},
    {"angular_jerk_weight", &FitOptions::angular_jerk_weight},
};
constexpr const char* kFitMaxIterations = "max_iterations";

std::string join(const std::vector<std::string>& items) {
  std::string out;
  for (const std::string& item : items) out += (out.empty() ? "" : ", ") + item;
  return out;
}

// Shortest text that reads back as the same double.
std::string formatDouble(double v) {
  char buffer[64];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, v);
  return std::string(buffer, result.ptr);
}

int lineOf(const YAML::Node& node) { return node.IsDefined() ? node.Mark().line + 1 : 0; }

// Reads the values of one spec, turning every problem into "where: line N: key: what".
class SpecReader {
 public:
  explicit SpecReader(std::string where) : where_(std::move(where)) {}

  [[noreturn]] void fail(int line, const std::string& key, const std::string& what) const {
    std::string msg = where_ + ": ";
    if (line > 0) msg += "line " + std::to_string(line) + ": ";
    if (!key.empty()) msg += key + ": ";
    throw TrajectoryError(msg + what);
  }
  [[noreturn]] void fail(const YAML::Node& node, const std::string& key, const std::string& what) const {
    fail(lineOf(node), key, what);
  }

  static std::string describe(const YAML::Node& node) {
    if (node.IsScalar()) return "'" + node.Scalar() + "'";
    if (node.IsSequence()) return "a list";
    if (node.IsMap()) return "a map";
    if (node.IsNull()) return "null";
    return "nothing";
  }

  void requireMap(const YAML::Node& node, const std::string& key) const {
    if (!node.IsMap()) fail(node, key, "expected a map of keys, got " + describe(node));
  }

  // Every key of `map` must be in `allowed`; `context` says for what ("for type file", "in fit").
  void checkKeys(const YAML::Node& map, const std::string& prefix, const std::vector<std::string>& allowed,
                 const std::string& context) const {
    for (auto it = map.begin(); it != map.end(); ++it) {
      const std::string key = it->first.IsScalar() ? it->first.Scalar() : "?";
      if (std::find(allowed.begin(), allowed.end(), key) == allowed.end()) {
        fail(it->first, "",
             "unknown key '" + prefix + key + "' " + context + " (allowed: " + join(allowed) + ")");
      }
    }
  }

  double number(const YAML::Node& node, const std::string& key) const {
    double v = 0.0;
    if (!node.IsScalar()) fail(node, key, "expected a number, got " + describe(node));
    try {
      v = node.as<double>();
    } catch (const YAML::Exception&) {
      fail(node, key, "expected a number, got " + describe(node));
    }
    if (!std::isfinite(v)) fail(node, key, "expected a finite number, got " + describe(node));
    return v;
  }

  // Decimal or 0x-hexadecimal unsigned 64-bit integer.
  std::uint64_t unsignedInteger(const YAML::Node& node, const std::string& key) const {
    const std::string expected = "expected a non-negative integer (decimal or 0x hex), got ";
    if (!node.IsScalar()) fail(node, key, expected + describe(node));
    std::string_view text = node.Scalar();
    int base = 10;
    if (text.size() > 2 && text[0] == '0' && (text[1] == 'x' || text[1] == 'X')) {
      text.remove_prefix(2);
      base = 16;
    }
    std::uint64_t v = 0;
    const auto result = std::from_chars(text.data(), text.data() + text.size(), v, base);
    if (text.empty() || result.ec != std::errc() || result.ptr != text.data() + text.size()) {
      fail(node, key, expected + describe(node));
    }
    return v;
  }

  int integer(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) fail(node, key, "expected an integer, got " + describe(node));
    const std::string& text = node.Scalar();
    int v = 0;
    const auto result = std::from_chars(text.data(), text.data() + text.size(), v);
    if (text.empty() || result.ec != std::errc() || result.ptr != text.data() + text.size()) {
      fail(node, key, "expected an integer, got " + describe(node));
    }
    return v;
  }

  std::string string(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) fail(node, key, "expected a string, got " + describe(node));
    return node.Scalar();
  }

  template <int Size>
  Eigen::Matrix<double, Size, 1> vector(const YAML::Node& node, const std::string& key) const {
    if (!node.IsSequence() || node.size() != static_cast<std::size_t>(Size)) {
      fail(node, key, "expected a list of " + std::to_string(Size) + " numbers, got " + describe(node));
    }
    Eigen::Matrix<double, Size, 1> v;
    for (int i = 0; i < Size; ++i) v[i] = number(node[i], key + "[" + std::to_string(i) + "]");
    return v;
  }

  // Runs validate() and turns "<Struct>.<field> must be ..." into "line N: <prefix><field> must be ...".
  template <class Options>
  void validate(const Options& options, const std::string& struct_name, const YAML::Node& map,
                const std::string& prefix) const {
    try {
      options.validate();
    } catch (const TrajectoryError& e) {
      std::string what = e.what();
      const std::string head = struct_name + ".";
      int line = lineOf(map);
      if (what.rfind(head, 0) == 0) {
        what.erase(0, head.size());
        const std::string field = what.substr(0, what.find(' '));
        if (map.IsMap() && map[field]) line = lineOf(map[field]);
        what = prefix + what;
      }
      fail(line, "", what);
    }
  }

  const std::string& where() const { return where_; }

 private:
  std::string where_;
};

std::vector<std::string> palvioKeys() {
  std::vector<std::string> keys{"type"};
  for (const DoubleField& f : kPalvioFields) {
    keys.emplace_back(f.key);
    if (std::string_view(f.key) == "duration_s") keys.emplace_back("seed");
  }
  return keys;
}

std::vector<std::string> fitKeys() {
  std::vector<std::string> keys;
  for (const FitField& f : kFitFields) keys.emplace_back(f.key);
  keys.emplace_back(kFitMaxIterations);
  return keys;
}

FitOptions parseFit(const SpecReader& r, const YAML::Node& parent) {
  FitOptions fit;
  const YAML::Node node = parent["fit"];
  if (!node) return fit;
  r.requireMap(node, "fit");
  r.checkKeys(node, "fit.", fitKeys(), "in fit");
  for (const FitField& f : kFitFields) {
    if (node[f.key]) fit.*f.member = r.number(node[f.key], std::string("fit.") + f.key);
  }
  if (node[kFitMaxIterations]) fit.max_iterations = r.integer(node[kFitMaxIterations], "fit.max_iterations");
  r.validate(fit, "FitOptions", node, "fit.");
  return fit;
}

PalvioMotionOptions parsePalvio(const SpecReader& r, const YAML::Node& node) {
  r.checkKeys(node, "", palvioKeys(), std::string("for type ") + kPalvio);
  PalvioMotionOptions o;
  for (const DoubleField& f : kPalvioFields) {
    if (node[f.key]) o.*f.member = r.number(node[f.key], f.key);
  }
  if (node["seed"]) o.seed = r.unsignedInteger(node["seed"], "seed");
  r.validate(o, "PalvioMotionOptions", node, "");
  return o;
}

WaypointsSpec parseWaypoints(const SpecReader& r, const YAML::Node& node) {
  r.checkKeys(node, "", {"type", "waypoints", "fit"}, std::string("for type ") + kWaypoints);
  const YAML::Node list = node["waypoints"];
  if (!list) r.fail(node, "waypoints", "missing (a list of {t_s, p, q_xyzw})");
  if (!list.IsSequence()) {
    r.fail(list, "waypoints", "expected a list of {t_s, p, q_xyzw}, got " + SpecReader::describe(list));
  }
  if (list.size() < 2) {
    r.fail(list, "waypoints", "needs at least 2 waypoints, got " + std::to_string(list.size()));
  }
  WaypointsSpec spec;
  for (std::size_t i = 0; i < list.size(); ++i) {
    const YAML::Node w = list[i];
    const std::string name = "waypoints[" + std::to_string(i) + "]";
    r.requireMap(w, name);
    r.checkKeys(w, name + ".", {"t_s", "p", "q_xyzw"}, "in a waypoint");
    if (!w["t_s"]) r.fail(w, name + ".t_s", "missing");
    if (!w["p"]) r.fail(w, name + ".p", "missing");
    TimedPose pose;
    const double t_s = r.number(w["t_s"], name + ".t_s");
    if (!(std::abs(t_s) < 9.2e9)) r.fail(w["t_s"], name + ".t_s", "must be within +-9.2e9 s (int64 ns)");
    pose.t_ns = static_cast<std::int64_t>(std::llround(t_s * 1e9));
    pose.p_world_body = r.vector<3>(w["p"], name + ".p");
    if (w["q_xyzw"]) {
      const Eigen::Vector4d q = r.vector<4>(w["q_xyzw"], name + ".q_xyzw");
      if (!(std::abs(q.norm() - 1.0) <= kFitQuaternionNormTolerance)) {
        r.fail(w["q_xyzw"], name + ".q_xyzw",
               "expected a unit quaternion (|q| within 1 +- " + formatDouble(kFitQuaternionNormTolerance) +
                   "), got |q| = " + formatDouble(q.norm()));
      }
      pose.q_world_body = Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized();
    }
    if (!spec.waypoints.empty() && pose.t_ns <= spec.waypoints.back().t_ns) {
      r.fail(w["t_s"], name + ".t_s",
             formatDouble(t_s) + " s is not after waypoints[" + std::to_string(i - 1) +
                 "].t_s = " + formatDouble(static_cast<double>(spec.waypoints.back().t_ns) * 1e-9) + " s");
    }
    spec.waypoints.push_back(pose);
  }
  spec.fit = parseFit(r, node);
  return spec;
}

FileTrajectorySpec parseFile(const SpecReader& r, const YAML::Node& node, const std::string& base_dir) {
  r.checkKeys(node, "", {"type", "path", "start_s", "duration_s", "fit"}, std::string("for type ") + kFile);
  FileTrajectorySpec spec;
  if (!node["path"]) {
    r.fail(node, "path", "missing (a TUM or EuRoC trajectory file, relative to the spec's folder)");
  }
  const fs::path given = r.string(node["path"], "path");
  const fs::path resolved = given.is_absolute() ? given : fs::path(base_dir) / given;
  std::error_code ec;
  spec.path = fs::absolute(resolved, ec).lexically_normal().string();
  if (ec || !fs::exists(spec.path, ec)) {
    r.fail(node["path"], "path", "no such file or directory '" + spec.path + "'");
  }
  if (node["start_s"]) spec.start_s = r.number(node["start_s"], "start_s");
  if (!(spec.start_s >= 0.0 && spec.start_s <= kMaxFileSpanS)) {
    r.fail(node["start_s"], "start_s", "must be in [0, 1e6] s, got " + formatDouble(spec.start_s));
  }
  if (node["duration_s"] && !node["duration_s"].IsNull()) {
    spec.duration_s = r.number(node["duration_s"], "duration_s");
    if (!(*spec.duration_s > 0.0 && *spec.duration_s <= kMaxFileSpanS)) {
      r.fail(node["duration_s"], "duration_s",
             "must be in (0, 1e6] s (or null: to the end), got " + formatDouble(*spec.duration_s));
    }
  }
  spec.fit = parseFit(r, node);
  return spec;
}

YAML::Node fitToYaml(const FitOptions& fit) {
  YAML::Node node;
  for (const FitField& f : kFitFields) node[f.key] = formatDouble(fit.*f.member);
  node[kFitMaxIterations] = std::to_string(fit.max_iterations);
  return node;
}

YAML::Node flowList(std::initializer_list<double> values) {
  YAML::Node node;
  for (double v : values) node.push_back(formatDouble(v));
  node.SetStyle(YAML::EmitterStyle::Flow);
  return node;
}

// Rethrows a TrajectoryError with the spec's origin in front.
template <class Fn>
auto withWhere(const std::string& where, Fn&& fn) -> decltype(fn()) {
  try {
    return fn();
  } catch (const TrajectoryError& e) {
    throw TrajectoryError(where + ": " + e.what());
  }
}

}  // namespace

std::string specTypeName(const TrajectorySpec& spec) {
  switch (spec.kind.index()) {
    case 0:
      return kPalvio;
    case 1:
      return kWaypoints;
    default:
      return kFile;
  }
}

TrajectorySpec parseTrajectorySpec(const YAML::Node& node, const std::string& where,
                                   const std::string& base_dir) {
  const SpecReader r(where);
  r.requireMap(node, "");
  const YAML::Node type_node = node["type"];
  const std::string types = std::string(kPalvio) + ", " + kWaypoints + ", " + kFile;
  if (!type_node) r.fail(node, "type", "missing (expected one of " + types + ")");
  const std::string type = r.string(type_node, "type");
  TrajectorySpec spec;
  spec.where = where;
  if (type == kPalvio) {
    spec.kind = parsePalvio(r, node);
  } else if (type == kWaypoints) {
    spec.kind = parseWaypoints(r, node);
  } else if (type == kFile) {
    spec.kind = parseFile(r, node, base_dir);
  } else {
    r.fail(type_node, "type", "unknown type '" + type + "' (expected one of " + types + ")");
  }
  return spec;
}

TrajectorySpec loadTrajectorySpec(const std::string& path) {
  YAML::Node node;
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) {
    throw TrajectoryError(path + ": cannot read the trajectory spec (no such file)");
  }
  try {
    node = YAML::LoadFile(path);
  } catch (const YAML::ParserException& e) {
    throw TrajectoryError(path + ": line " + std::to_string(e.mark.line + 1) + ": invalid YAML: " + e.msg);
  } catch (const YAML::Exception& e) {
    throw TrajectoryError(path + ": cannot read the trajectory spec: " + e.what());
  }
  const fs::path folder = fs::absolute(fs::path(path), ec).parent_path();
  return parseTrajectorySpec(node, path, folder.string());
}

YAML::Node specToYaml(const TrajectorySpec& spec) {
  YAML::Node node;
  node["type"] = specTypeName(spec);
  if (const auto* o = std::get_if<PalvioMotionOptions>(&spec.kind)) {
    for (const DoubleField& f : kPalvioFields) {
      node[f.key] = formatDouble(o->*f.member);
      if (std::string_view(f.key) == "duration_s") node["seed"] = std::to_string(o->seed);
    }
  } else if (const auto* w = std::get_if<WaypointsSpec>(&spec.kind)) {
    YAML::Node list;
    for (const TimedPose& pose : w->waypoints) {
      YAML::Node item;
      item["t_s"] = formatDouble(static_cast<double>(pose.t_ns) * 1e-9);
      item["p"] = flowList({pose.p_world_body.x(), pose.p_world_body.y(), pose.p_world_body.z()});
      const Eigen::Quaterniond& q = pose.q_world_body;
      item["q_xyzw"] = flowList({q.x(), q.y(), q.z(), q.w()});
      item.SetStyle(YAML::EmitterStyle::Flow);
      list.push_back(item);
    }
    node["waypoints"] = list;
    node["fit"] = fitToYaml(w->fit);
  } else {
    const auto& f = std::get<FileTrajectorySpec>(spec.kind);
    node["path"] = f.path;
    node["start_s"] = formatDouble(f.start_s);
    node["duration_s"] =
        f.duration_s ? YAML::Node(formatDouble(*f.duration_s)) : YAML::Node(YAML::NodeType::Null);
    node["fit"] = fitToYaml(f.fit);
  }
  return node;
}

void applyOverrides(TrajectorySpec* spec, std::optional<double> duration_s,
                    std::optional<std::uint64_t> seed) {
  const SpecReader r(spec->where);
  if (auto* o = std::get_if<PalvioMotionOptions>(&spec->kind)) {
    PalvioMotionOptions updated = *o;
    if (duration_s) updated.duration_s = *duration_s;
    if (seed) updated.seed = *seed;
    try {
      updated.validate();
    } catch (const TrajectoryError& e) {
      r.fail(0, "", std::string("after overrides: ") + e.what());
    }
    *o = updated;
  } else if (std::holds_alternative<WaypointsSpec>(spec->kind)) {
    if (duration_s) {
      r.fail(0, "", "a duration override does not apply to a waypoints trajectory (its waypoints define it)");
    }
  } else if (duration_s) {
    auto& f = std::get<FileTrajectorySpec>(spec->kind);
    if (!(*duration_s > 0.0 && *duration_s <= kMaxFileSpanS)) {
      r.fail(0, "duration_s", "override must be in (0, 1e6] s, got " + formatDouble(*duration_s));
    }
    f.duration_s = *duration_s;
  }
}

Trajectory buildTrajectory(const TrajectorySpec& spec) {
  if (const auto* o = std::get_if<PalvioMotionOptions>(&spec.kind)) {
    return withWhere(spec.where, [&] { return generatePalvioMotion(*o); });
  }
  if (const auto* w = std::get_if<WaypointsSpec>(&spec.kind)) {
    return withWhere(spec.where, [&] { return trajectoryFromWaypoints(*w); });
  }
  const auto& f = std::get<FileTrajectorySpec>(spec.kind);
  return withWhere(spec.where, [&] {
    const PoseList all = readTrajectoryFile(f.path);  // its errors name the file and line
    // start_s, duration_s <= 1e6 s (1e15 ns): saturate instead of overflowing near the int64 end.
    auto plus = [](std::int64_t t, double s) {
      std::int64_t out = 0;
      const auto ns = static_cast<std::int64_t>(std::llround(s * 1e9));
      return __builtin_add_overflow(t, ns, &out) ? std::numeric_limits<std::int64_t>::max() : out;
    };
    const std::int64_t begin = plus(all.front().t_ns, f.start_s);
    const std::int64_t end =
        f.duration_s ? plus(begin, *f.duration_s) : std::numeric_limits<std::int64_t>::max();
    PoseList kept;
    for (const TimedPose& pose : all) {
      if (pose.t_ns >= begin && pose.t_ns <= end) kept.push_back(pose);
    }
    if (kept.size() < 2) {
      throw TrajectoryError(f.path + ": only " + std::to_string(kept.size()) + " of its " +
                            std::to_string(all.size()) + " poses lie in [start_s, start_s + duration_s] = [" +
                            formatDouble(f.start_s) + ", " +
                            (f.duration_s ? formatDouble(f.start_s + *f.duration_s) : std::string("end")) +
                            "] s after its first pose; need at least 2");
    }
    try {
      return fitTrajectory(kept, f.fit);
    } catch (const TrajectoryError& e) {
      throw TrajectoryError(f.path + ": " + e.what());
    }
  });
}

}  // namespace palsim::trajectories
