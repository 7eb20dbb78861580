// vio.yaml: one table of (section, key, field, comment) serves reading and writing.
#include "tools/vio_config.h"

#include <yaml-cpp/yaml.h>

#include <charconv>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "sim/sequence/config.h"
#include "sim/sequence/strict_yaml.h"

namespace palsim::cli {

namespace {

using sequence::ConfigError;
using sequence::StrictMap;

std::string num(double x) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, x);
  std::string s(buf, r.ptr);
  // Keep it a YAML float (1 -> 1.0) so the reader's type is obvious to a person.
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
  return s;
}

// Writing: "  key: value  # comment" lines under "section:" headers.
struct Writer {
  std::string out;
  void section(const char* name, const char* comment) {
    if (!out.empty()) out += '\n';
    out += std::string("# ") + comment + '\n' + name + ":\n";
  }
  void line(const char* key, const std::string& value, const char* comment) {
    out += std::string("  # ") + comment + "\n  " + key + ": " + value + '\n';
  }
  void operator()(const char* key, int& v, const char* c) { line(key, std::to_string(v), c); }
  void operator()(const char* key, double& v, const char* c) { line(key, num(v), c); }
  void operator()(const char* key, bool& v, const char* c) { line(key, v ? "true" : "false", c); }
  void operator()(const char* key, std::uint64_t& v, const char* c) { line(key, std::to_string(v), c); }
  void operator()(const char* key, std::vector<int>& v, const char* c) {
    std::string s = "[";
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v[i]);
    line(key, s + "]", c);
  }
  void operator()(const char* key, std::optional<std::pair<double, double>>& v, const char* c) {
    line(key, v ? "[" + num(v->first) + ", " + num(v->second) + "]" : std::string("null"), c);
  }
  void operator()(const char* key, vio::TrackerOptions::Detector& v, const char* c) {
    line(key, v == vio::TrackerOptions::Detector::kFast ? "fast" : "shi_tomasi", c);
  }
  void end() {}
};

// Reading: one StrictMap per section; finish() rejects unknown keys.
struct Reader {
  YAML::Node root;
  std::string file;
  std::unique_ptr<StrictMap> top, cur;
  std::vector<std::string> sections, keys;
  Reader(YAML::Node r, std::string f) : root(std::move(r)), file(std::move(f)) {
    top = std::make_unique<StrictMap>(root, file, "");
  }
  void flush() {
    if (cur) cur->finish(keys);
    keys.clear();
  }
  void section(const char* name, const char*) {
    flush();
    sections.push_back(name);
    cur = std::make_unique<StrictMap>(top->raw(name), file, name);
  }
  template <typename T>
  void scalar(const char* key, T& v) {
    keys.push_back(key);
    cur->get(key, &v);
  }
  void operator()(const char* key, int& v, const char*) { scalar(key, v); }
  void operator()(const char* key, double& v, const char*) { scalar(key, v); }
  void operator()(const char* key, bool& v, const char*) { scalar(key, v); }
  void operator()(const char* key, std::uint64_t& v, const char*) { scalar(key, v); }
  void operator()(const char* key, std::vector<int>& v, const char*) {
    keys.push_back(key);
    if (!cur->has(key)) return;
    const YAML::Node n = cur->raw(key);
    if (!n.IsSequence()) cur->fail(key, "expected a list of integers, e.g. [3, 8, 16]");
    v.clear();
    for (const YAML::Node& e : n) {
      try {
        v.push_back(e.as<int>());
      } catch (const YAML::Exception&) {
        cur->fail(key, "expected a list of integers, got '" + (e.IsScalar() ? e.Scalar() : std::string("?")) + "'");
      }
    }
  }
  void operator()(const char* key, std::optional<std::pair<double, double>>& v, const char*) {
    keys.push_back(key);
    if (!cur->has(key)) return;
    const YAML::Node n = cur->raw(key);
    if (n.IsNull()) {
      v.reset();
      return;
    }
    if (!n.IsSequence() || n.size() != 2) cur->fail(key, "expected null (the calibration's band) or [min, max] in degrees");
    try {
      v = std::make_pair(n[0].as<double>(), n[1].as<double>());
    } catch (const YAML::Exception&) {
      cur->fail(key, "expected two numbers [min, max] in degrees");
    }
  }
  void operator()(const char* key, vio::TrackerOptions::Detector& v, const char*) {
    keys.push_back(key);
    std::string s;
    if (!cur->get(key, &s)) return;
    if (s == "shi_tomasi")
      v = vio::TrackerOptions::Detector::kShiTomasi;
    else if (s == "fast")
      v = vio::TrackerOptions::Detector::kFast;
    else
      cur->fail(key, "expected shi_tomasi or fast, got '" + s + "'");
  }
  void end() {
    flush();
    top->finish(sections);
  }
};

template <typename V>
void visit(VioConfig& c, V& v) {
  vio::TrackerOptions& t = c.estimator.tracker;
  v.section("frontend", "Front end (vio/frontend): detection in the band, KLT on the raw image, RANSAC on bearings.");
  v("max_features", t.max_features, "features tracked at most (LF-VIO's max_cnt)");
  v("detect_min_missing", t.detect_min_missing, "detect when at least this many features are missing");
  v("min_separation_deg", t.min_separation_deg, "angular non-maximum suppression between features [deg]");
  v("band_deg", t.band_deg, "valid band [min, max] in degrees from the optical axis; null = the calibration's");
  v("detector", t.detector, "shi_tomasi or fast");
  v("quality_level", t.quality_level, "Shi-Tomasi: keep scores >= this times the frame's best");
  v("min_eigenvalue", t.min_eigenvalue, "Shi-Tomasi: absolute floor of the score");
  v("fast_threshold", t.fast_threshold, "FAST: intensity difference [DN]");
  v("edge_margin_px", t.edge_margin_px, "distance of features from the band's edge [px]; -1 = ref_patch_half_px + 2");
  v("tile_px", t.tile_px, "corners are scored on tiles of this size that have free pixels [px]");
  v("detect_level", t.detect_level, "pyramid level corners are scored on (0 = full resolution)");
  v("equalize", t.equalize, "CLAHE before tracking and detection");
  v("klt_window_px", t.klt_window_px, "KLT window, odd [px]");
  v("klt_levels", t.klt_levels, "KLT pyramid levels above the base");
  v("klt_max_iterations", t.klt_max_iterations, "KLT iterations per level");
  v("klt_epsilon", t.klt_epsilon, "KLT convergence [px]");
  v("fb_max_px", t.fb_max_px, "forward-backward check [px]");
  v("ref_patch_half_px", t.ref_patch_half_px, "reference-patch refinement half size [px]; 0 = off");
  v("ref_max_iterations", t.ref_max_iterations, "reference-patch refinement iterations");
  v("ref_step_px", t.ref_step_px, "refinement stops below this step [px]");
  v("ref_min_zncc", t.ref_min_zncc, "below this correlation with the reference patch a track ends");
  v("ref_max_correction_px", t.ref_max_correction_px, "refinement moving further from KLT ends the track [px]");
  v("ransac_threshold_deg", t.ransac_threshold_deg, "RANSAC on bearings: Sampson angle threshold [deg]");
  v("ransac_window_frames", t.ransac_window_frames, "further RANSACs over these many frames back");
  v("depth_check_sigma", t.depth_check_sigma, "three-view depth consistency [sigmas]; 0 = off");
  v("depth_check_min_parallax_deg", t.depth_check_min_parallax_deg, "pairs with less parallax give no depth [deg]");
  v("bearing_noise_deg", t.bearing_noise_deg, "the tracker's bearing noise, for its depth check [deg]");
  v("ransac_min_points", t.ransac_min_points, "fewer matched tracks: no RANSAC");
  v("predict_with_gyro", t.predict_with_gyro, "seed KLT with the gyro rotation");
  v("seed", t.seed, "RANSAC seed");

  vio::InitOptions& i = c.estimator.init;
  v.section("init", "Initialization (vio/init): SfM on bearings, then visual-inertial alignment.");
  v("min_parallax_deg", i.min_parallax_deg, "mean rotation-compensated parallax of the SfM pair [deg]");
  v("min_common_features", i.min_common_features, "features common to the SfM pair");
  v("ransac_threshold_deg", i.ransac_threshold_deg, "two-view RANSAC threshold and BA outlier limit [deg]");
  v("pnp_threshold_deg", i.pnp_threshold_deg, "PnP RANSAC threshold [deg]");
  v("min_triangulation_parallax_deg", i.min_triangulation_parallax_deg, "points need this ray angle [deg]");
  v("min_sfm_points", i.min_sfm_points, "points the pair must triangulate");
  v("min_pnp_inliers", i.min_pnp_inliers, "PnP inliers a frame needs");
  v("seed", i.seed, "RANSAC seed");
  v("bearing_sigma_rad", i.bearing_sigma_rad, "bearing noise for the SfM bundle adjustment [rad]");
  v("huber_sigmas", i.huber_sigmas, "Huber corner of the BA residual [sigmas]");
  v("ba_max_iterations", i.ba_max_iterations, "BA iterations (a count, never a time)");
  v("max_g_norm_error", i.max_g_norm_error, "reject the alignment when | |g| - g_norm | exceeds this [m/s^2]");
  v("max_scale_rel_sigma", i.max_scale_rel_sigma, "reject the alignment when its scale's relative standard deviation exceeds this");

  vio::ImuNoise& n = c.estimator.imu_noise;
  v.section("imu", "IMU noise (continuous time, Kalibr / EuRoC sensor.yaml units) and gravity.");
  v("noise_from_sequence", c.noise_from_sequence, "use the sequence's IMU noise when it has one (a folder's mav0/imu0/sensor.yaml, else a Kalibr imu yaml beside its Kalibr camchain; a bag's LF-VIO / VINS config keys, else that imu yaml; --imu-calib always wins)");
  v("acc_n", n.acc_n, "accelerometer noise density [m/s^2/sqrt(Hz)]");
  v("gyr_n", n.gyr_n, "gyroscope noise density [rad/s/sqrt(Hz)]");
  v("acc_w", n.acc_w, "accelerometer bias random walk [m/s^3/sqrt(Hz)]");
  v("gyr_w", n.gyr_w, "gyroscope bias random walk [rad/s^2/sqrt(Hz)]");
  v("g_norm", c.estimator.g_norm, "|g| [m/s^2] (also used by the initialization)");
  v("gyro_saturation_radps", c.estimator.gyro_saturation_radps, "gyroscope range [rad/s]: samples at it are clipped (0 = not known)");
  v("accel_saturation_mps2", c.estimator.accel_saturation_mps2, "accelerometer range [m/s^2] (0 = not known)");
  v("saturated_imu_weight", c.estimator.saturated_imu_weight, "an IMU interval with clipped samples weighs this times its information");

  vio::EstimatorOptions& e = c.estimator;
  v.section("window", "Sliding window (vio/backend, vio/estimator).");
  v("window_size", e.window_size, "keyframes in the window (plus the newest frame)");
  v("backend_rate_hz", e.backend_rate_hz, "at most this many frames a second to the back end, VINS's freq rule (0 = all)");
  v("keyframe_parallax_deg", e.keyframe_parallax_deg, "rotation-compensated mean parallax that makes a keyframe [deg]");
  v("keyframe_min_common", e.keyframe_min_common, "fewer common features also make a keyframe");
  v("init_keyframe_spacing_s", e.init_keyframe_spacing_s, "before initialization keyframes are also this far apart in time [s]");
  v("bearing_sigma_deg", e.bearing_sigma_deg, "bearing noise that whitens the visual factor [deg]");
  v("loss_scale_sigma", e.loss_scale_sigma, "Cauchy loss scale [sigmas]");
  v("max_iterations", e.max_iterations, "solver iterations per frame (a count, never a time)");
  v("init_max_iterations", e.init_max_iterations, "solver iterations of the first solve after an initialization");
  v("repropagate_threshold_rad", e.repropagate_threshold_rad, "re-integrate an IMU interval when the gyro bias moved it this far [rad]");
  v("triangulation_min_parallax_deg", e.triangulation_min_parallax_deg, "new landmarks need this ray angle [deg]");
  v("outlier_threshold_deg", e.outlier_threshold_deg, "observations off by more after a solve remove their landmark [deg]");
  v("min_depth_m", e.min_depth_m, "landmarks nearer are removed [m]");
  v("max_depth_m", e.max_depth_m, "landmarks farther are removed [m]");

  v.section("failure", "Failure detection: beyond these the window is reset and initialization starts again.");
  v("max_acc_bias", e.max_acc_bias, "|b_a| [m/s^2]");
  v("max_gyro_bias", e.max_gyro_bias, "|b_g| [rad/s]");
  v("max_speed", e.max_speed, "|v| [m/s]");
  v("max_jump_m", e.max_jump_m, "position change in one frame [m]");
  v("max_jump_deg", e.max_jump_deg, "orientation change beyond the IMU's prediction in one frame [deg]");
  v("min_landmarks", e.min_landmarks, "landmarks with a depth in the window");

  v.section("online",
            "Online calibration (an LF-VIO / VINS config given as --calib sets these from its estimate_td and\n"
            "# estimate_extrinsic: 1 = estimate_extrinsic, 2 = calibrate_extrinsic_rotation).");
  v("estimate_td", e.estimate_td, "estimate the camera-IMU time offset (td a state of the window)");
  v("max_td_change_s", e.max_td_change_s, "the estimate stays within this of the calibration's td [s]");
  v("estimate_extrinsic", e.estimate_extrinsic, "refine T_body_cam (rotation and translation) in the window");
  v("calibrate_extrinsic_rotation", e.calibrate_extrinsic_rotation,
    "no extrinsic given: R_body_cam from paired rotations before initializing, then refined");
  v("extrinsic_rotation_min_excitation", e.extrinsic_rotation_min_excitation,
    "initialize once the paired-rotation system's second-smallest singular value reaches this");
  v.end();
}

}  // namespace

void loadVioConfig(const std::string& path, VioConfig* config) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw ConfigError(path + ": cannot read the file");
  } catch (const YAML::Exception& e) {
    throw ConfigError(path + ":" + std::to_string(e.mark.line + 1) + ": not valid YAML: " + e.msg);
  }
  Reader r(root, path);
  visit(*config, r);
  try {
    config->estimator.validate();
  } catch (const std::invalid_argument& e) {
    throw ConfigError(path + ": " + e.what());
  }
}

std::string writeVioConfig(const VioConfig& config) {
  VioConfig c = config;
  Writer w;
  w.out = "";
  visit(c, w);
  return "# palsim vio configuration (palsim vio --config FILE). Every key is optional; unknown keys are errors.\n"
         "# Angles in degrees unless the key says _rad; times in seconds; lengths in metres.\n\n" +
         w.out;
}

}  // namespace palsim::cli
