// LF-VIO / VINS-Mono estimator configs read unchanged (vins_config.h).
#include "tools/vins_config.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>

#include <opencv2/core.hpp>

#include "sim/io/calibration_io.h"
#include "tools/cli_common.h"

namespace palsim::cli {

namespace {

constexpr double kPi = 3.14159265358979323846;

std::string fmt(double x) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.6g", x);
  return buf;
}

// Keys the calibration reader (sim/io) uses: the camera model, its parameters, the annular mask,
// the extrinsics and td.
const std::set<std::string>& calibrationKeys() {
  static const std::set<std::string> k = {"model_type", "camera_name", "image_width", "image_height",
                                          "poly_parameters", "inv_poly_parameters", "affine_parameters",
                                          "mirror_parameters", "distortion_parameters", "projection_parameters",
                                          "center_x", "center_y", "min_r", "max_r", "extrinsicRotation",
                                          "extrinsicTranslation", "td"};
  return k;
}

// Keys of an estimator config that a bare camera calibration does not have.
const std::set<std::string>& estimatorKeys() {
  static const std::set<std::string> k = {"imu_topic", "image_topic", "output_path", "estimate_extrinsic",
                                          "max_cnt", "min_dist", "freq", "acc_n", "gyr_n", "acc_w", "gyr_w",
                                          "g_norm", "estimate_td", "keyframe_parallax", "max_solver_time"};
  return k;
}

// Why a key is not used, where there is more to say than "not used by palsim's VIO".
const std::map<std::string, std::string>& ignoredReasons() {
  static const std::map<std::string, std::string> r = {
      {"F_threshold", "the front end's RANSAC works on bearings (frontend.ransac_threshold_deg)"},
      {"max_solver_time", "the solver has an iteration budget, never a time one (window.max_iterations)"},
      {"max_num_iterations", "see window.max_iterations and init_max_iterations"},
      {"fisheye", "the valid band comes from the calibration and the mask keys"},
      {"rolling_shutter", "the VIO models a global shutter"},
      {"rolling_shutter_tr", "the VIO models a global shutter"},
      {"output_path", "palsim vio writes to --out"},
      {"loop_closure", "no loop closure"},
      {"load_previous_pose_graph", "no loop closure"},
      {"fast_relocalization", "no loop closure"},
      {"pose_graph_save_path", "no loop closure"},
  };
  return r;
}

[[noreturn]] void bad(const std::string& path, const std::string& key, const std::string& what, const cv::FileNode& n) {
  std::string got;
  if (n.isString()) got = "'" + std::string(n) + "'";
  else if (n.isReal() || n.isInt()) got = fmt(double(n));
  else got = "a " + std::string(n.isMap() ? "mapping" : n.isSeq() ? "list" : "non-number");
  throw InputError(path + ": key '" + key + "': expected " + what + ", got " + got);
}

double number(const std::string& path, const std::string& key, const cv::FileNode& n) {
  if (!(n.isReal() || n.isInt())) bad(path, key, "a number", n);
  const double v = double(n);
  if (!std::isfinite(v)) bad(path, key, "a finite number", n);
  return v;
}

}  // namespace

bool isVinsConfig(const std::string& path) {
  if (io::detectFormat(path) != io::CalibrationFormat::kCamodocalYaml) return false;
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ)) return false;
  } catch (const cv::Exception&) {
    return false;
  }
  for (const std::string& k : fs.root().keys())
    if (estimatorKeys().count(k)) return true;
  return false;
}

std::set<std::string> vioConfigKeys(const std::string& path) {
  std::set<std::string> keys;
  if (path.empty()) return keys;
  const YAML::Node root = YAML::LoadFile(path);  // loadVioConfig has already read it strictly
  if (!root.IsMap()) return keys;
  for (const auto& section : root) {
    if (!section.second.IsMap()) continue;
    for (const auto& kv : section.second) keys.insert(section.first.as<std::string>() + "." + kv.first.as<std::string>());
  }
  return keys;
}

double degreesPerPixelAtMidBand(const camera::Camera& camera) {
  const double theta = 0.5 * (camera.thetaMinRad() + camera.thetaMaxRad());
  double px_per_rad = 0;
  int n = 0;
  for (int k = 0; k < 4; ++k) {
    const double phi = k * kPi / 2;
    const Eigen::Vector3d f(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
    const Eigen::Vector3d radial(std::cos(theta) * std::cos(phi), std::cos(theta) * std::sin(phi), -std::sin(theta));
    const Eigen::Vector3d tangential(-std::sin(phi), std::cos(phi), 0);
    Eigen::Vector2d px;
    Eigen::Matrix<double, 2, 3> J;
    if (!camera.project(f, &px, &J)) continue;
    px_per_rad += 0.5 * ((J * radial).norm() + (J * tangential).norm());
    ++n;
  }
  if (n == 0 || !(px_per_rad > 0))
    throw InputError("min_dist: the calibration does not project the middle of its band; cannot convert pixels to degrees");
  return 180 / kPi / (px_per_rad / n);
}

VinsConfigReport applyVinsConfig(const std::string& path, const camera::Camera& camera,
                                 const std::set<std::string>& explicit_keys, bool for_bag, VioConfig* config) {
  cv::FileStorage fs;
  try {
    if (!fs.open(path, cv::FileStorage::READ)) throw InputError(path + ": cannot be read as an LF-VIO / VINS config");
  } catch (const cv::Exception& e) {
    throw InputError(path + ": malformed YAML (OpenCV FileStorage): " + e.msg);
  }
  const cv::FileNode root = fs.root();
  VinsConfigReport report;
  vio::EstimatorOptions& e = config->estimator;
  // Sets `option` (a vio.yaml "section.key") from `key` unless --config set it.
  auto apply = [&](const std::string& key, const std::string& option, const std::string& shown, auto&& set) {
    if (explicit_keys.count(option)) {
      report.overridden.push_back(key + " (" + option + ": --config's value kept)");
      return;
    }
    set();
    report.applied.push_back(key + " " + shown);
  };
  const bool lfvio = [&] {
    const cv::FileNode m = root["model_type"];
    return m.isString() && std::string(m) == "scaramuzza";
  }();

  for (const std::string& key : root.keys()) {
    const cv::FileNode n = root[key];
    if (calibrationKeys().count(key)) continue;
    if (key == "imu_topic" || key == "image_topic" || key == "acc_n" || key == "gyr_n" || key == "acc_w" ||
        key == "gyr_w") {
      if (!for_bag) {
        report.ignored.push_back(key + " (a folder: " +
                                 (key.find("topic") != std::string::npos ? std::string("no topics")
                                                                         : std::string("the noise is mav0/imu0/sensor.yaml's")) +
                                 ")");
      } else if (key.find("topic") == std::string::npos && !config->noise_from_sequence) {
        report.overridden.push_back(key + " (imu.noise_from_sequence is false: --config's noise kept)");
      }
      continue;
    }
    if (key == "max_cnt") {
      const double v = number(path, key, n);
      if (!(v >= 1 && v <= 100000 && v == std::floor(v))) bad(path, key, "an integer >= 1", n);
      apply(key, "frontend.max_features", fmt(v) + " -> frontend.max_features", [&] { e.tracker.max_features = int(v); });
    } else if (key == "min_dist") {
      const double v = number(path, key, n);
      if (!(v > 0)) bad(path, key, "a distance > 0 [px]", n);
      const double deg = v * degreesPerPixelAtMidBand(camera);
      apply(key, "frontend.min_separation_deg", fmt(v) + " px -> frontend.min_separation_deg " + fmt(deg),
            [&] { e.tracker.min_separation_deg = deg; });
    } else if (key == "equalize") {
      const double v = number(path, key, n);
      if (v != 0 && v != 1) bad(path, key, "0 or 1", n);
      apply(key, "frontend.equalize", fmt(v) + " -> frontend.equalize " + (v != 0 ? "true" : "false"),
            [&] { e.tracker.equalize = v != 0; });
    } else if (key == "freq") {
      const double v = number(path, key, n);
      if (!(v >= 0)) bad(path, key, "a rate >= 0 [Hz]", n);
      const double hz = v == 0 ? 100 : v;  // VINS: freq 0 means 100 Hz
      apply(key, "window.backend_rate_hz", fmt(v) + " -> window.backend_rate_hz " + fmt(hz),
            [&] { e.backend_rate_hz = hz; });
    } else if (key == "keyframe_parallax") {
      const double v = number(path, key, n);
      if (!(v >= 0)) bad(path, key, "a parallax >= 0 [px]", n);
      const double deg = (lfvio ? v / 1600 : v / 460) * 180 / kPi;
      apply(key, "window.keyframe_parallax_deg",
            fmt(v) + (lfvio ? " (LF-VIO: /1600 rad)" : " (VINS: /460 rad)") + " -> window.keyframe_parallax_deg " + fmt(deg),
            [&] { e.keyframe_parallax_deg = deg; });
    } else if (key == "g_norm") {
      const double v = number(path, key, n);
      if (!(v > 0)) bad(path, key, "|g| > 0 [m/s^2]", n);
      apply(key, "imu.g_norm", fmt(v) + " -> imu.g_norm", [&] { e.g_norm = v; });
    } else if (key == "estimate_td") {
      const double v = number(path, key, n);
      if (v != 0 && v != 1) bad(path, key, "0 or 1", n);
      apply(key, "online.estimate_td", fmt(v) + " -> online.estimate_td " + (v != 0 ? "true" : "false"),
            [&] { e.estimate_td = v != 0; });
    } else if (key == "estimate_extrinsic") {
      const double v = number(path, key, n);
      if (v != 0 && v != 1 && v != 2) bad(path, key, "0 (fixed), 1 (refine) or 2 (no prior)", n);
      if (v == 2) {
        apply(key, "online.calibrate_extrinsic_rotation", "2 -> online.calibrate_extrinsic_rotation true",
              [&] { e.calibrate_extrinsic_rotation = true; });
      } else {
        apply(key, "online.estimate_extrinsic", fmt(v) + " -> online.estimate_extrinsic " + (v != 0 ? "true" : "false"),
              [&] { e.estimate_extrinsic = v != 0; });
      }
    } else {
      const auto r = ignoredReasons().find(key);
      report.ignored.push_back(r == ignoredReasons().end() ? key : key + " (" + r->second + ")");
    }
  }
  return report;
}

}  // namespace palsim::cli
