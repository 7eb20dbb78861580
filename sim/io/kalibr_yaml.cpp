// Kalibr camchain yaml (camchain.yaml / camchain-imucam.yaml), read with yaml-cpp: Kalibr writes
// flow sequences ("intrinsics: [a, b]") and plain YAML without the "%YAML:1.0" directive.
//
//   cam0:
//     camera_model: omni | ds | eucm | pinhole
//     intrinsics: [...]            omni [xi, fu, fv, pu, pv]; ds [xi, alpha, fu, fv, pu, pv];
//                                  eucm [alpha, beta, fu, fv, pu, pv]; pinhole [fu, fv, pu, pv]
//     distortion_model: radtan | equidistant | none
//     distortion_coeffs: [...]     radtan [k1, k2, r1, r2]; equidistant [k1, k2, k3, k4]; none []
//     resolution: [width, height]
//     rostopic: /cam0/image_raw    (optional)
//     T_cam_imu: 4 rows of 4       (optional)
//
// EuRoC's cam0/sensor.yaml holds the same camera block at the top level, with the coefficients under
// distortion_coefficients and radtan spelled radial-tangential (readEurocSensorYaml).
//
// One table (kCombos) maps each supported (camera_model, distortion_model) pair to a lens model and
// says where each model parameter sits in intrinsics / distortion_coeffs; reading and writing both
// use it, so they cannot disagree.
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <optional>
#include <regex>
#include <sstream>
#include <utility>

#include "sim/io/calibration_io.h"
#include "sim/io/io_internal.h"

namespace palsim::io {
namespace {

using internal::fail;

// Where one model parameter lives in the Kalibr file.
struct Source {
  enum Kind { kIntrinsics, kDistortion, kZero } kind;
  int index;
};
constexpr Source I(int i) { return {Source::kIntrinsics, i}; }
constexpr Source D(int i) { return {Source::kDistortion, i}; }
constexpr Source kZero{Source::kZero, 0};

struct Combo {
  const char* camera_model;
  const char* distortion_model;
  const char* model;  // lens model kName
  std::vector<const char*> intrinsics;
  std::vector<const char*> distortion;
  std::vector<Source> params;  // model parameter order (see the lens headers)
  bool preferred_for_writing;  // the combination a model of this kind is written as
};

const std::vector<Combo>& combos() {
  static const std::vector<Combo> kCombos = {
      // MEI [xi, k1, k2, p1, p2, gamma1, gamma2, u0, v0]
      {"omni",
       "radtan",
       "mei",
       {"xi", "fu", "fv", "pu", "pv"},
       {"k1", "k2", "r1", "r2"},
       {I(0), D(0), D(1), D(2), D(3), I(1), I(2), I(3), I(4)},
       true},
      {"omni",
       "none",
       "mei",
       {"xi", "fu", "fv", "pu", "pv"},
       {},
       {I(0), kZero, kZero, kZero, kZero, I(1), I(2), I(3), I(4)},
       false},
      // Pinhole [fx, fy, cx, cy, k1, k2, p1, p2]
      {"pinhole",
       "radtan",
       "pinhole",
       {"fu", "fv", "pu", "pv"},
       {"k1", "k2", "r1", "r2"},
       {I(0), I(1), I(2), I(3), D(0), D(1), D(2), D(3)},
       true},
      {"pinhole",
       "none",
       "pinhole",
       {"fu", "fv", "pu", "pv"},
       {},
       {I(0), I(1), I(2), I(3), kZero, kZero, kZero, kZero},
       false},
      // Kannala-Brandt [fx, fy, cx, cy, k1, k2, k3, k4]
      {"pinhole",
       "equidistant",
       "kannala_brandt",
       {"fu", "fv", "pu", "pv"},
       {"k1", "k2", "k3", "k4"},
       {I(0), I(1), I(2), I(3), D(0), D(1), D(2), D(3)},
       true},
      // Double sphere [fx, fy, cx, cy, xi, alpha]
      {"ds",
       "none",
       "double_sphere",
       {"xi", "alpha", "fu", "fv", "pu", "pv"},
       {},
       {I(2), I(3), I(4), I(5), I(0), I(1)},
       true},
      // EUCM [fx, fy, cx, cy, alpha, beta]
      {"eucm",
       "none",
       "eucm",
       {"alpha", "beta", "fu", "fv", "pu", "pv"},
       {},
       {I(2), I(3), I(4), I(5), I(0), I(1)},
       true},
  };
  return kCombos;
}

std::string listNames(const std::vector<const char*>& names) {
  std::string s = "[";
  for (size_t i = 0; i < names.size(); ++i) s += (i ? ", " : "") + std::string(names[i]);
  return s + "]";
}

std::string supportedCombos() {
  std::string s;
  for (const auto& c : combos()) {
    s += (s.empty() ? "" : ", ") + std::string(c.camera_model) + "+" + c.distortion_model;
  }
  return s;
}

// ----------------------------------------------------------------------------- reading

// "key 'cam0.intrinsics' (line 3)" or, with a label, "key 'cam0.intrinsics[1]' (fu, line 3)":
// yaml-cpp knows where each node is.
std::string where(const std::string& key, const YAML::Node& node, const std::string& label = "") {
  std::string note = label;
  if (node.IsDefined() && !node.Mark().is_null()) {
    note += (note.empty() ? "" : ", ") + std::string("line ") + std::to_string(node.Mark().line + 1);
  }
  return internal::keyWhere(key) + (note.empty() ? "" : " (" + note + ")");
}

std::string describe(const YAML::Node& node) {
  if (!node.IsDefined() || node.IsNull()) return "nothing";
  if (node.IsScalar()) return "'" + node.Scalar() + "'";
  if (node.IsSequence()) return "a sequence of " + std::to_string(node.size());
  if (node.IsMap()) return "a mapping";
  return "an unknown node";
}

double readNumber(const std::string& path, const YAML::Node& node, const std::string& key) {
  if (!node.IsScalar()) fail(path, where(key, node), "expected a number, found " + describe(node));
  double value = 0;
  try {
    value = node.as<double>();
  } catch (const YAML::Exception&) {
    fail(path, where(key, node), "expected a number, found " + describe(node));
  }
  if (!std::isfinite(value))
    fail(path, where(key, node), "expected a finite number, found " + describe(node));
  return value;
}

int readInt(const std::string& path, const YAML::Node& node, const std::string& key) {
  if (!node.IsScalar()) fail(path, where(key, node), "expected an integer, found " + describe(node));
  try {
    return node.as<int>();
  } catch (const YAML::Exception&) {
    fail(path, where(key, node), "expected an integer, found " + describe(node));
  }
}

std::string readString(const std::string& path, const YAML::Node& node, const std::string& key) {
  if (!node.IsDefined()) fail(path, internal::keyWhere(key), "missing, expected a string");
  if (!node.IsScalar()) fail(path, where(key, node), "expected a string, found " + describe(node));
  return node.Scalar();
}

// A flow or block sequence of numbers of a known length; `what` names the elements for messages.
std::vector<double> readNumbers(const std::string& path, const YAML::Node& node, const std::string& key,
                                size_t expected, const std::string& what) {
  if (!node.IsDefined()) {
    fail(path, internal::keyWhere(key), "missing, expected " + std::to_string(expected) + " numbers " + what);
  }
  if (!node.IsSequence()) {
    fail(path, where(key, node),
         "expected a sequence of " + std::to_string(expected) + " numbers " + what + ", found " +
             describe(node));
  }
  if (node.size() != expected) {
    fail(path, where(key, node),
         "expected " + std::to_string(expected) + " numbers " + what + ", found " +
             std::to_string(node.size()));
  }
  std::vector<double> values;
  for (size_t i = 0; i < node.size(); ++i) {
    values.push_back(readNumber(path, node[i], key + "[" + std::to_string(i) + "]"));
  }
  return values;
}

YAML::Node loadYaml(const std::string& path, const std::string& text) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    std::string at;
    if (!e.mark.is_null()) {
      at = "line " + std::to_string(e.mark.line + 1) + ", column " + std::to_string(e.mark.column + 1);
    }
    fail(path, at, "YAML syntax error: " + e.msg);
  }
}

std::vector<std::string> camKeys(const YAML::Node& root) {
  static const std::regex kCamKey("cam[0-9]+");
  std::vector<std::string> keys;
  for (const auto& kv : root) {
    if (kv.first.IsScalar() && std::regex_match(kv.first.Scalar(), kCamKey))
      keys.push_back(kv.first.Scalar());
  }
  return keys;
}

// The keys of one camera's mapping that differ between a Kalibr camchain and EuRoC's
// cam0/sensor.yaml (which is otherwise Kalibr's camera block at the top level).
struct CameraKeys {
  std::string prefix;            // "cam0." in a camchain, "" in a sensor.yaml
  const char* distortion_key;    // distortion_coeffs (Kalibr), distortion_coefficients (EuRoC)
  bool accept_radtan_aliases;    // EuRoC writes radial-tangential for Kalibr's radtan
};

// radtan under the names EuRoC-style sensor.yaml files give it.
std::string canonicalDistortion(const std::string& name, bool accept_aliases) {
  if (accept_aliases && (name == "radial-tangential" || name == "radial_tangential")) return "radtan";
  return name;
}

// One camera block (camera_model, intrinsics, distortion_model, the distortion key, resolution and,
// optionally, rostopic and T_cam_imu) through the kCombos table.
Calibration parseCamera(const std::string& path, const YAML::Node& cam, const CameraKeys& keys_in,
                        const std::string& camera_name) {
  const std::string& k = keys_in.prefix;
  const std::string dist_key = keys_in.distortion_key;
  const std::string camera_model = readString(path, cam["camera_model"], k + "camera_model");
  const std::string distortion_name = readString(path, cam["distortion_model"], k + "distortion_model");
  const std::string distortion_model = canonicalDistortion(distortion_name, keys_in.accept_radtan_aliases);
  const Combo* combo = nullptr;
  for (const auto& c : combos()) {
    if (camera_model == c.camera_model && distortion_model == c.distortion_model) combo = &c;
  }
  if (combo == nullptr) {
    fail(path,
         where(k + "camera_model", cam["camera_model"]) + " and " +
             where(k + "distortion_model", cam["distortion_model"]),
         "unsupported combination " + camera_model + "+" + distortion_name + ", expected one of " +
             supportedCombos() + (keys_in.accept_radtan_aliases ? " (radtan also as radial-tangential)" : ""));
  }

  const std::string model_what = listNames(combo->intrinsics) + " for camera_model " + camera_model;
  const std::vector<double> intrinsics =
      readNumbers(path, cam["intrinsics"], k + "intrinsics", combo->intrinsics.size(), model_what);
  std::vector<double> distortion;
  const YAML::Node dist_node = cam[dist_key];
  // Kalibr writes "distortion_coeffs: []" for none; tolerate its absence there.
  if (!combo->distortion.empty() || dist_node.IsDefined()) {
    distortion = readNumbers(path, dist_node, k + dist_key, combo->distortion.size(),
                             listNames(combo->distortion) + " for distortion_model " + distortion_name);
  }
  const YAML::Node res = cam["resolution"];
  if (!res.IsDefined()) fail(path, internal::keyWhere(k + "resolution"), "missing, expected [width, height]");
  if (!res.IsSequence() || res.size() != 2) {
    fail(path, where(k + "resolution", res), "expected [width, height], found " + describe(res));
  }
  const int width = readInt(path, res[0], k + "resolution[0]");
  const int height = readInt(path, res[1], k + "resolution[1]");
  internal::validateImageSize(path, width, height, where(k + "resolution[0]", res[0]),
                              where(k + "resolution[1]", res[1]));

  std::vector<double> params;
  internal::ParamKeys keys;
  for (const Source& s : combo->params) {
    if (s.kind == Source::kIntrinsics) {
      params.push_back(intrinsics[s.index]);
      keys.push_back(where(k + "intrinsics[" + std::to_string(s.index) + "]", cam["intrinsics"][s.index],
                           combo->intrinsics[s.index]));
    } else if (s.kind == Source::kDistortion) {
      params.push_back(distortion[s.index]);
      keys.push_back(where(k + dist_key + "[" + std::to_string(s.index) + "]", dist_node[s.index],
                           combo->distortion[s.index]));
    } else {
      params.push_back(0.0);
      keys.push_back(where(k + "distortion_model", cam["distortion_model"]));
    }
  }
  internal::validateParams(path, combo->model, params, keys);

  Calibration calib;
  calib.camera = internal::makeCamera(combo->model, width, height, params);
  calib.camera_name = camera_name;
  if (const YAML::Node topic = cam["rostopic"]; topic.IsDefined() && !topic.IsNull()) {
    calib.rostopic = readString(path, topic, k + "rostopic");
  }
  if (const YAML::Node t = cam["T_cam_imu"]; t.IsDefined() && !t.IsNull()) {
    if (!t.IsSequence() || t.size() != 4) {
      fail(path, where(k + "T_cam_imu", t), "expected 4 rows of 4 numbers, found " + describe(t));
    }
    Eigen::Matrix4d T;
    for (int r = 0; r < 4; ++r) {
      const std::vector<double> row =
          readNumbers(path, t[r], k + "T_cam_imu[" + std::to_string(r) + "]", 4, "(a row of T_cam_imu)");
      for (int c = 0; c < 4; ++c) T(r, c) = row[c];
    }
    calib.T_cam_imu = T;
  }
  return calib;
}

Calibration parse(const std::string& path, const YAML::Node& root, const std::string& cam_key) {
  if (!root.IsMap()) {
    fail(path, "", "expected a Kalibr camchain (a mapping of cam0, cam1, ...), found " + describe(root));
  }
  const YAML::Node cam = root[cam_key];
  if (!cam.IsDefined()) {
    std::string have;
    for (const auto& k : camKeys(root)) have += (have.empty() ? "" : ", ") + k;
    fail(path, internal::keyWhere(cam_key),
         "missing (the file has " + (have.empty() ? std::string("no camN keys") : "cameras " + have) + ")");
  }
  if (!cam.IsMap()) fail(path, where(cam_key, cam), "expected a mapping, found " + describe(cam));
  return parseCamera(path, cam, {cam_key + ".", "distortion_coeffs", false}, cam_key);
}

// ----------------------------------------------------------------------------- writing

std::string flowSequence(const std::vector<double>& values) {
  std::string s = "[";
  for (size_t i = 0; i < values.size(); ++i) s += (i ? ", " : "") + internal::formatDouble(values[i]);
  return s + "]";
}

}  // namespace

namespace internal {

std::optional<CalibrationFormat> yamlCppProbe(const std::string& text, std::string* yaml_error) {
  yaml_error->clear();
  try {
    const YAML::Node root = YAML::Load(text);
    if (!root.IsMap()) return std::nullopt;
    if (root["model_type"].IsDefined()) return CalibrationFormat::kCamodocalYaml;
    for (const std::string& key : camKeys(root)) {
      const YAML::Node cam = root[key];
      if (cam.IsMap() && cam["camera_model"].IsDefined()) return CalibrationFormat::kKalibrYaml;
    }
  } catch (const YAML::Exception& e) {
    if (!e.mark.is_null()) {
      *yaml_error =
          "line " + std::to_string(e.mark.line + 1) + ", column " + std::to_string(e.mark.column + 1) + ": ";
    }
    *yaml_error += e.msg;
  }
  return std::nullopt;
}

}  // namespace internal

Calibration readKalibrYaml(const std::string& path, const std::string& cam_key) {
  const std::string text = internal::readTextFile(path);
  return parse(path, loadYaml(path, text), cam_key);
}

std::optional<Calibration> readEurocSensorYaml(const std::string& path) {
  std::string text = internal::readTextFile(path);
  if (internal::startsWithYamlDirective(text)) internal::commentOutYamlDirective(&text);
  const YAML::Node root = loadYaml(path, text);
  if (!root.IsMap()) return std::nullopt;
  if (!root["camera_model"].IsDefined() && !root["intrinsics"].IsDefined()) return std::nullopt;
  return parseCamera(path, root, {"", "distortion_coefficients", true}, "cam0");
}

std::optional<ImuNoiseYaml> readImuNoiseYaml(const std::string& path, bool require_noise) {
  std::string text = internal::readTextFile(path);
  if (internal::startsWithYamlDirective(text)) internal::commentOutYamlDirective(&text);
  const YAML::Node root = loadYaml(path, text);
  const char* expected = "a Kalibr imu yaml (accelerometer_noise_density, ... at the top level or under imu0:)";
  if (!root.IsMap()) {
    if (!require_noise) return std::nullopt;
    fail(path, "", std::string("expected ") + expected + ", found " + describe(root));
  }
  ImuNoiseYaml imu;
  YAML::Node node = root;
  if (const YAML::Node nested = root["imu0"]; nested.IsDefined()) {
    if (!nested.IsMap()) fail(path, where("imu0", nested), "expected a mapping, found " + describe(nested));
    node = nested;
    imu.key_prefix = "imu0.";
  }
  const std::string& k = imu.key_prefix;
  const std::pair<const char*, double*> noise[] = {
      {"accelerometer_noise_density", &imu.accelerometer_noise_density},
      {"accelerometer_random_walk", &imu.accelerometer_random_walk},
      {"gyroscope_noise_density", &imu.gyroscope_noise_density},
      {"gyroscope_random_walk", &imu.gyroscope_random_walk}};
  for (const auto& [key, value] : noise) {
    const YAML::Node n = node[key];
    if (!n.IsDefined() || n.IsNull()) {
      if (!require_noise) return std::nullopt;
      fail(path, internal::keyWhere(k + key), std::string("missing, expected ") + expected);
    }
  }
  for (const auto& [key, value] : noise) {
    const YAML::Node n = node[key];
    *value = readNumber(path, n, k + key);
    if (!(*value >= 0)) {
      fail(path, where(k + key, n),
           "expected a noise density or random walk >= 0 (Kalibr's continuous-time units), found " + describe(n));
    }
  }
  if (const YAML::Node n = node["update_rate"]; n.IsDefined() && !n.IsNull()) {
    imu.update_rate_hz = readNumber(path, n, k + "update_rate");
    if (!(*imu.update_rate_hz > 0))
      fail(path, where(k + "update_rate", n), "expected a rate > 0 [Hz], found " + describe(n));
  }
  if (const YAML::Node n = node["rostopic"]; n.IsDefined() && !n.IsNull())
    imu.rostopic = readString(path, n, k + "rostopic");
  return imu;
}

void writeKalibrYaml(const Calibration& calib, const std::string& path, const std::string& cam_key) {
  static const std::regex kPlainKey("[A-Za-z0-9_]+");
  if (!std::regex_match(cam_key, kPlainKey)) {
    fail(path, "", "expected a Kalibr camera key like cam0, got '" + cam_key + "'");
  }
  const camera::Camera& cam = calib.camera;
  const std::string model = cam.modelName();
  const Combo* combo = nullptr;
  for (const auto& c : combos()) {
    if (model == c.model && c.preferred_for_writing) combo = &c;
  }
  if (combo == nullptr) {
    fail(path, "",
         "Kalibr has no camera model for the " + model + " model (it has " + supportedCombos() +
             "); write it as camodocal yaml or OCamCalib txt instead");
  }
  const std::vector<double> params = cam.params();
  std::vector<double> intrinsics(combo->intrinsics.size()), distortion(combo->distortion.size());
  internal::ParamKeys keys;
  for (size_t i = 0; i < combo->params.size(); ++i) {
    const Source& s = combo->params[i];
    if (s.kind == Source::kIntrinsics) {
      intrinsics[s.index] = params[i];
      keys.push_back(internal::keyWhere(cam_key + ".intrinsics[" + std::to_string(s.index) + "]"));
    } else if (s.kind == Source::kDistortion) {
      distortion[s.index] = params[i];
      keys.push_back(internal::keyWhere(cam_key + ".distortion_coeffs[" + std::to_string(s.index) + "]"));
    } else {
      keys.push_back(internal::keyWhere(cam_key + ".distortion_model"));  // not written (none)
    }
  }
  internal::validateImageSize(path, cam.width(), cam.height(), internal::keyWhere(cam_key + ".resolution[0]"),
                              internal::keyWhere(cam_key + ".resolution[1]"));
  internal::validateParams(path, model, params, keys);
  if (calib.T_cam_imu && !calib.T_cam_imu->allFinite()) {
    fail(path, internal::keyWhere(cam_key + ".T_cam_imu"), "expected finite numbers");
  }

  std::ostringstream out;
  out << cam_key << ":\n";
  out << "  camera_model: " << combo->camera_model << "\n";
  out << "  intrinsics: " << flowSequence(intrinsics) << "\n";
  out << "  distortion_model: " << combo->distortion_model << "\n";
  out << "  distortion_coeffs: " << flowSequence(distortion) << "\n";
  out << "  resolution: [" << cam.width() << ", " << cam.height() << "]\n";
  if (!calib.rostopic.empty()) out << "  rostopic: " << internal::quoteYamlString(calib.rostopic) << "\n";
  if (calib.T_cam_imu) {
    out << "  T_cam_imu:\n";
    for (int r = 0; r < 4; ++r) {
      const Eigen::Vector4d row = calib.T_cam_imu->row(r).transpose();
      out << "  - " << flowSequence({row(0), row(1), row(2), row(3)}) << "\n";
    }
  }
  internal::writeFileAtomically(path, out.str());
}

}  // namespace palsim::io
