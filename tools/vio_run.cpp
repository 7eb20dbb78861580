// `palsim vio SEQ` and `palsim bench vio` (see vio_run.h).
#include "tools/vio_run.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "eval/vio_report.h"
#include "sim/imu/imu_model.h"
#include "sim/io/euroc.h"
#include "sim/rosbag/bag_reader.h"
#include "sim/sequence/config.h"
#include "tools/cli_common.h"
#include "tools/cli_files.h"
#include "tools/cli_parse.h"
#include "tools/progress.h"
#include "tools/vio_config.h"
#include "tools/vins_config.h"
#include "trajectories/metrics.h"
#include "trajectories/trajectory_io.h"
#include "vio/estimator/sequence_vio.h"
#include "vio/frontend/sequence_frontend.h"

namespace palsim::cli {

namespace {

namespace fs = std::filesystem;

struct VioCliOptions {
  std::string seq;
  std::string config;
  std::string calib;
  std::string imu_calib;
  std::string image_topic, imu_topic;
  std::vector<std::string> bands;  ///< --band, repeatable: MIN:MAX or "full"
  std::string frames;
  std::optional<double> td;
  std::string out = "palsim_vio/est.tum";
  std::string report;
  int threads = -1;
  bool quiet = false;
  bool print_config = false;
};

struct BenchVioOptions {
  std::string seq;
  std::string config;
  int frames = -1;
  int threads = -1;
};

bool isBagFile(const std::string& path) {
  std::error_code ec;
  return fs::path(path).extension() == ".bag" && !fs::is_directory(path, ec);
}

// What a bag run takes from the calibration file beside the calibration itself: an LF-VIO / VINS
// config's image_topic, imu_topic and IMU noise keys (acc_n gyr_n acc_w gyr_w, VINS's per-sample
// convention), a Kalibr camchain's cam0.rostopic; and the Kalibr imu yaml (--imu-calib, else the one
// beside a Kalibr camchain) with its rostopic. Empty / absent for what the files do not hold.
struct CalibExtras {
  std::string image_topic, imu_topic;
  std::optional<std::array<double, 4>> vins_noise;  ///< acc_n, gyr_n, acc_w, gyr_w
  std::string imu_yaml, imu_yaml_topic;
};

std::string kalibrImuBeside(const std::string& calib);

CalibExtras readCalibExtras(const std::string& calib, const std::string& imu_calib) {
  CalibExtras x;
  x.imu_yaml = imu_calib.empty() ? kalibrImuBeside(calib) : imu_calib;
  if (!x.imu_yaml.empty()) x.imu_yaml_topic = io::readImuNoiseYaml(x.imu_yaml)->rostopic;
  const io::CalibrationFormat format = io::detectFormat(calib);
  if (format == io::CalibrationFormat::kKalibrYaml) {
    const YAML::Node n = YAML::LoadFile(calib)["cam0"]["rostopic"];
    if (n && n.IsScalar()) x.image_topic = n.as<std::string>();
  } else if (format == io::CalibrationFormat::kCamodocalYaml) {
    cv::FileStorage fsr(calib, cv::FileStorage::READ);
    auto text = [&](const char* key) {
      const cv::FileNode n = fsr[key];
      return n.isString() ? std::string(n) : std::string();
    };
    x.image_topic = text("image_topic");
    x.imu_topic = text("imu_topic");
    std::array<double, 4> v;
    const char* keys[] = {"acc_n", "gyr_n", "acc_w", "gyr_w"};
    bool all = true;
    for (int i = 0; i < 4; ++i) {
      const cv::FileNode n = fsr[keys[i]];
      all = all && (n.isReal() || n.isInt());
      if (all) v[std::size_t(i)] = double(n);
    }
    if (all) x.vins_noise = v;
  }
  return x;
}

// The topic to read: the option, else the calibration file's, else the bag's only topic of that type.
std::string chooseTopic(const std::string& bag, const std::string& option, const std::string& from_calib,
                        const char* type, const char* flag, const char* calib_key) {
  if (!option.empty()) return option;
  if (!from_calib.empty()) return from_calib;
  const std::vector<std::string> t = rosbag_io::topicsOfType(bag, type);
  if (t.size() == 1) return t.front();
  std::string list;
  for (const std::string& x : t) list += (list.empty() ? "" : ", ") + x;
  throw InputError(bag + ": " + (t.empty() ? std::string("no ") + type + " topic" : std::string("several ") + type + " topics (" + list + ")") +
                   "; name one with " + flag + " or the calibration file's " + calib_key);
}

// A ROS bag as a sequence: the calibration (with T_body_cam and td) from --calib, the IMU and the
// image stamps from the bag; the images are read from it frame by frame (image_source).
std::unique_ptr<rosbag_io::SequenceBagReader> openSequenceBag(const VioCliOptions& o, const CalibExtras& extras,
                                                              io::EurocSequence* seq) {
  *seq = io::readCalibrationAsSequence(o.calib);
  seq->root = o.seq;
  const std::string image_topic =
      chooseTopic(o.seq, o.image_topic, extras.image_topic, "sensor_msgs/Image", "--image-topic", "image_topic");
  const std::string imu_topic =
      chooseTopic(o.seq, o.imu_topic, extras.imu_topic.empty() ? extras.imu_yaml_topic : extras.imu_topic,
                  "sensor_msgs/Imu", "--imu-topic", "imu_topic (or the Kalibr imu yaml's rostopic)");
  auto bag = std::make_unique<rosbag_io::SequenceBagReader>(o.seq, image_topic, imu_topic);
  seq->imu.reserve(bag->imu().size());
  for (const rosbag_io::ImuSample& s : bag->imu()) seq->imu.push_back({s.t_ns, s.gyro_radps, s.accel_mps2});
  const std::vector<std::int64_t>& stamps = bag->imageStamps();
  seq->images.reserve(stamps.size());
  for (std::size_t k = 0; k < stamps.size(); ++k)
    seq->images.push_back({stamps[k], o.seq + ": " + image_topic + " message " + std::to_string(k) + " (stamp " +
                                          std::to_string(stamps[k]) + " ns)"});
  return bag;
}

// The IMU noise of an LF-VIO / VINS config, converted to densities at the IMU's rate (the bag's
// mean sample rate), when the config has all four keys.
bool readVinsNoise(const std::string& calib, const CalibExtras& extras, const std::vector<io::ImuSample>& imu,
                   vio::ImuNoise* noise, std::string* source) {
  if (!extras.vins_noise || imu.size() < 2) return false;
  const std::array<double, 4>& v = *extras.vins_noise;
  const double rate_hz = double(imu.size() - 1) / (1e-9 * double(imu.back().t_ns - imu.front().t_ns));
  imu::ImuNoiseOptions c;
  try {
    c = imu::ImuNoiseOptions::fromVins(v[0], v[1], v[2], v[3], rate_hz);
  } catch (const std::invalid_argument& e) {
    throw InputError(calib + ": " + e.what());
  }
  noise->acc_n = c.accelerometer_noise_density;
  noise->gyr_n = c.gyroscope_noise_density;
  noise->acc_w = c.accelerometer_random_walk;
  noise->gyr_w = c.gyroscope_random_walk;
  char buf[96];
  std::snprintf(buf, sizeof buf, " (acc_n gyr_n acc_w gyr_w, VINS convention at %.1f Hz)", rate_hz);
  *source = calib + buf;
  return true;
}

// The IMU noise of a Kalibr imu yaml (flat or under imu0:) or of EuRoC's imu0/sensor.yaml, both in
// Kalibr units. `required`: the file must exist and hold the four keys (--imu-calib, a Kalibr imu yaml
// found beside the camchain); otherwise a missing file or one without them is no source. Returns
// whether the file was the source, zero noise included (a noise-free simulated IMU writes zeros; the
// estimator still needs weights, so the config's are kept and the source says why).
bool readImuYamlNoise(const std::string& path, bool required, vio::ImuNoise* noise, std::string* source) {
  if (!required && !fs::exists(path)) return false;
  const std::optional<io::ImuNoiseYaml> y = io::readImuNoiseYaml(path, required);
  if (!y) return false;
  if (!(y->accelerometer_noise_density > 0 && y->gyroscope_noise_density > 0 && y->accelerometer_random_walk > 0 &&
        y->gyroscope_random_walk > 0)) {
    *source = "the configuration (" + path + " has zero noise: a noise-free IMU)";
    return true;
  }
  noise->acc_n = y->accelerometer_noise_density;
  noise->gyr_n = y->gyroscope_noise_density;
  noise->acc_w = y->accelerometer_random_walk;
  noise->gyr_w = y->gyroscope_random_walk;
  *source = path;
  return true;
}

// The Kalibr imu yaml that goes with a Kalibr camchain: in the camchain's folder, the first of
// imu.yaml, imu0.yaml, imu_config.yaml (TUM-VI's dso/), kalibr_imu.yaml (palsim's calib/). "" when
// `calib` is not a Kalibr camchain or none is there.
std::string kalibrImuBeside(const std::string& calib) {
  if (calib.empty() || !fs::is_regular_file(calib) || io::detectFormat(calib) != io::CalibrationFormat::kKalibrYaml)
    return "";
  const fs::path dir = fs::path(calib).parent_path();
  for (const char* name : {"imu.yaml", "imu0.yaml", "imu_config.yaml", "kalibr_imu.yaml"})
    if (fs::is_regular_file(dir / name)) return (dir / name).string();
  return "";
}

std::string fmt(double x) {
  if (!std::isfinite(x)) return "nan";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", x);
  return buf;
}

std::string framesCsv(const std::vector<vio::FrameResult>& frames) {
  std::string s =
      "#t_ns,t_imu_ns,status,keyframe,features,features_neg,landmarks,ms_frontend,ms_backend,ms_total,vx,vy,vz,"
      "ba_x,ba_y,ba_z,bg_x,bg_y,bg_z,td_s,"
      "ex_px,ex_py,ex_pz,ex_qx,ex_qy,ex_qz,ex_qw,ms_init,ms_solve,ms_marginalize,message\n";
  for (const vio::FrameResult& f : frames) {
    s += std::to_string(f.t_ns) + ',' + std::to_string(f.t_imu_ns) + ',' + vio::toString(f.status) + ',' +
         (f.keyframe ? "1" : "0") + ',' + std::to_string(f.features) + ',' + std::to_string(f.features_neg) + ',' +
         std::to_string(f.landmarks) + ',' + fmt(f.timing.frontend_ms) + ',' + fmt(f.timing.backend_ms) + ',' +
         fmt(f.timing.total_ms);
    auto vec = [&](const Eigen::Vector3d& v) {
      for (int k = 0; k < 3; ++k) s += ',' + (f.has_state ? fmt(v[k]) : std::string("nan"));
    };
    vec(f.v_world);
    vec(f.b_a);
    vec(f.b_g);
    s += ',' + (f.has_state ? fmt(f.td_s) : std::string("nan"));
    vec(f.p_body_cam);
    for (const double q : {f.q_body_cam.x(), f.q_body_cam.y(), f.q_body_cam.z(), f.q_body_cam.w()})
      s += ',' + (f.has_state ? fmt(q) : std::string("nan"));
    s += ',' + fmt(f.timing.init_ms) + ',' + fmt(f.timing.solve_ms) + ',' + fmt(f.timing.marginalize_ms) + ',';
    std::string m = f.message.empty() ? "-" : f.message;  // "-": nothing to say (an empty last field reads as absent)
    std::replace(m.begin(), m.end(), ',', ';');
    s += m + '\n';
  }
  return s;
}

std::string initCsv(const std::vector<vio::InitRecord>& inits) {
  std::string s = "#init,t_ns,t_imu_ns,px,py,pz,qx,qy,qz,qw,vx,vy,vz,ba_x,ba_y,ba_z,bg_x,bg_y,bg_z\n";
  for (const vio::InitRecord& r : inits)
    for (const vio::InitRecord::Row& w : r.rows) {
      s += std::to_string(r.index) + ',' + std::to_string(w.t_ns) + ',' + std::to_string(w.t_imu_ns);
      const Eigen::Quaterniond& q = w.q_world_body;
      const double vals[] = {w.p_world_body.x(), w.p_world_body.y(), w.p_world_body.z(), q.x(), q.y(), q.z(), q.w(),
                             w.v_world.x(), w.v_world.y(), w.v_world.z(), w.b_a.x(), w.b_a.y(), w.b_a.z(),
                             w.b_g.x(), w.b_g.y(), w.b_g.z()};
      for (double v : vals) s += ',' + fmt(v);
      s += '\n';
    }
  return s;
}

trajectories::PoseList trajectoryOf(const std::vector<vio::FrameResult>& frames) {
  trajectories::PoseList poses;
  for (const vio::FrameResult& f : frames) {
    if (!f.has_state) continue;
    trajectories::TimedPose p;
    p.t_ns = f.t_imu_ns;
    p.q_world_body = f.q_world_body.normalized();
    p.p_world_body = f.p_world_body;
    poses.push_back(p);
  }
  return poses;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t k = std::size_t(std::ceil(p / 100 * double(v.size())));
  return v[std::min(v.size() - 1, k == 0 ? 0 : k - 1)];
}
double meanOf(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? NAN : s / double(v.size());
}

void printTiming(const std::vector<vio::FrameResult>& frames) {
  std::vector<double> fe, be, tot, solve, marg;
  for (const vio::FrameResult& f : frames) {
    fe.push_back(f.timing.frontend_ms);
    be.push_back(f.timing.backend_ms);
    tot.push_back(f.timing.total_ms);
    if (f.timing.solve_ms > 0) solve.push_back(f.timing.solve_ms);
    if (f.timing.marginalize_ms > 0) marg.push_back(f.timing.marginalize_ms);
  }
  std::printf("%-22s %8s %8s %8s\n", "time [ms/frame]", "mean", "median", "p99");
  auto row = [](const char* name, const std::vector<double>& v) {
    std::printf("%-22s %8.2f %8.2f %8.2f\n", name, meanOf(v), percentile(v, 50), percentile(v, 99));
  };
  row("front end", fe);
  row("back end", be);
  row("  solve", solve);
  row("  marginalization", marg);
  row("total", tot);
}

struct Summary {
  std::size_t frames = 0, with_state = 0, failures = 0, inits = 0;
  double first_init_s = NAN;
};

// One --band: "full" (the configuration's band, the calibration's by default) or MIN:MAX degrees,
// and its label in output paths ({band}): "full" or "MIN-MAX" (40-120).
struct BandArg {
  std::string label;
  std::optional<std::pair<double, double>> deg;
};

BandArg parseBand(const std::string& text) {
  if (text == "full") return {"full", std::nullopt};
  const auto deg = parseRange(text, "--band");
  if (!(deg.first >= 0 && deg.first < deg.second && deg.second <= 180))
    throw InputError("--band '" + text + "': expected 0 <= MIN < MAX <= 180 degrees, or full");
  return {bandLabel(deg.first, deg.second), deg};
}

std::string withBand(std::string path, const std::string& label) {
  for (std::size_t k; (k = path.find("{band}")) != std::string::npos;) path.replace(k, 6, label);
  return path;
}

void runVioCommand(const VioCliOptions& o) {
  if (o.threads > 0) cv::setNumThreads(o.threads);
  VioConfig cfg;
  if (!o.config.empty()) loadVioConfig(o.config, &cfg);
  std::vector<BandArg> bands;
  for (const std::string& b : o.bands) bands.push_back(parseBand(b));
  if (bands.size() > 1) {
    if (o.print_config) throw InputError("--print-config: give at most one --band");
    if (o.out.find("{band}") == std::string::npos)
      throw InputError("--out '" + o.out + "': with several --band it must hold {band} (each band's label: full, 40-120)");
    if (!o.report.empty() && o.report.find("{band}") == std::string::npos)
      throw InputError("--report '" + o.report + "': with several --band it must hold {band}");
    for (std::size_t i = 0; i < bands.size(); ++i)
      for (std::size_t j = 0; j < i; ++j)
        if (bands[i].label == bands[j].label) throw InputError("--band " + bands[i].label + ": given twice");
  }
  if (bands.empty()) bands.push_back({"full", std::nullopt});
  if (bands.size() == 1 && bands[0].deg) cfg.estimator.tracker.band_deg = bands[0].deg;
  if (o.print_config) {
    std::fputs(writeVioConfig(cfg).c_str(), stdout);
    return;
  }
  if (o.seq.empty()) throw CLI::RequiredError("SEQ");
  std::string noise_source = o.config.empty() ? "defaults" : o.config;
  std::unique_ptr<rosbag_io::SequenceBagReader> bag;
  io::EurocSequence seq;
  if (isBagFile(o.seq)) {
    if (o.calib.empty())
      throw InputError(o.seq + ": a bag needs --calib FILE (LF-VIO / VINS config, camodocal yaml, Kalibr camchain or OCamCalib)");
    const CalibExtras extras = readCalibExtras(o.calib, o.imu_calib);
    bag = openSequenceBag(o, extras, &seq);
    // The IMU noise: --imu-calib, else the LF-VIO / VINS config's keys, else a Kalibr imu yaml beside
    // the camchain.
    if (!o.imu_calib.empty()) {
      readImuYamlNoise(o.imu_calib, true, &cfg.estimator.imu_noise, &noise_source);
    } else if (cfg.noise_from_sequence &&
               !readVinsNoise(o.calib, extras, seq.imu, &cfg.estimator.imu_noise, &noise_source) &&
               !extras.imu_yaml.empty()) {
      readImuYamlNoise(extras.imu_yaml, true, &cfg.estimator.imu_noise, &noise_source);
    }
  } else {
    if (!o.image_topic.empty() || !o.imu_topic.empty())
      throw InputError(o.seq + ": --image-topic and --imu-topic are for ROS bags (SEQ.bag), not folders");
    seq = io::readEurocSequence(o.seq, {}, o.calib);
    // The IMU noise: --imu-calib, else mav0/imu0/sensor.yaml, else a Kalibr imu yaml beside the
    // Kalibr camchain the camera came from (--calib, calib/, TUM-VI's dso/).
    const std::string sensor_yaml = (fs::path(o.seq) / "mav0/imu0/sensor.yaml").string();
    if (!o.imu_calib.empty()) {
      readImuYamlNoise(o.imu_calib, true, &cfg.estimator.imu_noise, &noise_source);
    } else if (cfg.noise_from_sequence && !readImuYamlNoise(sensor_yaml, false, &cfg.estimator.imu_noise, &noise_source)) {
      const bool camera_from_sensor_yaml = seq.calibration_path == (fs::path(o.seq) / "mav0/cam0/sensor.yaml").string();
      const std::string beside = camera_from_sensor_yaml ? "" : kalibrImuBeside(seq.calibration_path);
      if (!beside.empty()) readImuYamlNoise(beside, true, &cfg.estimator.imu_noise, &noise_source);
    }
  }
  if (!seq.calibration)
    throw InputError(o.seq + ": no calibration (SEQ/calib/, SEQ/dso/camchain.yaml, a camera in "
                     "SEQ/mav0/cam0/sensor.yaml, or --calib FILE)");
  if (o.td) {
    if (!std::isfinite(*o.td) || std::abs(*o.td) > 1)
      throw InputError("--td: expected a time offset in [-1, 1] s, got " + std::to_string(*o.td));
    seq.td_s = *o.td;
    seq.td_source = "--td";
  }
  if (seq.imu.empty()) throw InputError(o.seq + (bag ? ": no IMU messages" : ": no IMU (mav0/imu0/data.csv)"));
  if (!o.calib.empty() && isVinsConfig(o.calib)) {
    // An LF-VIO / VINS config's tuning keys set the matching options (--config's own keys win).
    const VinsConfigReport r =
        applyVinsConfig(o.calib, seq.calibration->camera, vioConfigKeys(o.config), bool(bag), &cfg);
    auto list = [](const std::vector<std::string>& v) {
      std::string s;
      for (const std::string& x : v) s += (s.empty() ? "" : ", ") + x;
      return s;
    };
    if (!r.applied.empty()) std::printf("%s: applied %s\n", o.calib.c_str(), list(r.applied).c_str());
    if (!r.overridden.empty()) std::printf("%s: overridden %s\n", o.calib.c_str(), list(r.overridden).c_str());
    if (!r.ignored.empty()) std::printf("%s: ignored (not used by palsim's VIO) %s\n", o.calib.c_str(), list(r.ignored).c_str());
  }
  // Each band's configuration.
  std::vector<VioConfig> cfgs;
  for (const BandArg& b : bands) {
    cfgs.push_back(cfg);
    if (b.deg) cfgs.back().estimator.tracker.band_deg = b.deg;
    try {
      cfgs.back().estimator.validate();
    } catch (const std::invalid_argument& e) {
      throw InputError(std::string("vio options") + (bands.size() > 1 ? " (band " + b.label + ")" : "") + ": " + e.what());
    }
  }
  vio::SequenceVioOptions so;
  so.estimator = cfgs.front().estimator;
  if (!o.frames.empty()) {
    const auto [a, b] = parseRange(o.frames, "--frames", /*open_ends=*/true);
    so.first_frame = std::isfinite(a) ? std::int64_t(a) : 0;
    so.end_frame = std::isfinite(b) ? std::int64_t(b) : -1;
  }
  if (bag) so.image_source = [&bag](std::int64_t k) { return bag->image(std::size_t(k)); };
  const auto& cam = seq.calibration->camera;
  std::printf("palsim vio: %s, %zu images %dx%d, %zu IMU samples; calibration %s; T_body_cam from %s; td %.6f s from %s; "
              "IMU noise from %s (acc_n %.9g, gyr_n %.9g, acc_w %.9g, gyr_w %.9g)\n",
              o.seq.c_str(), seq.images.size(), cam.width(), cam.height(), seq.imu.size(), seq.calibration_path.c_str(),
              seq.T_body_cam_source.empty() ? "(identity)" : seq.T_body_cam_source.c_str(), seq.td_s,
              seq.td_source.empty() ? "(0)" : seq.td_source.c_str(), noise_source.c_str(), cfg.estimator.imu_noise.acc_n,
              cfg.estimator.imu_noise.gyr_n, cfg.estimator.imu_noise.acc_w, cfg.estimator.imu_noise.gyr_w);
  if (bag) std::printf("  from the bag's topics %s (images) and %s (IMU)\n", bag->imageTopic().c_str(), bag->imuTopic().c_str());
  std::fflush(stdout);
  ProgressBar bar("vio", "frames");
  const auto t0 = std::chrono::steady_clock::now();
  if (!o.quiet)
    so.progress = [&](std::int64_t done, std::int64_t total) {
      bar.update(done, total, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    };
  // One band: the pipelined run (front end on its own thread). Several: every image decoded once
  // for all of them (the same results, bit for bit, as one run per band).
  std::vector<vio::SequenceVioResult> results;
  if (bands.size() == 1) {
    results.push_back(vio::runVio(seq, so));
  } else {
    std::vector<vio::EstimatorOptions> eos;
    for (const VioConfig& c : cfgs) eos.push_back(c.estimator);
    results = vio::runVioMany(seq, so, eos);
  }
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  // Each band's trajectory file and run folder.
  std::vector<fs::path> outs, dirs;
  for (const BandArg& b : bands) {
    outs.push_back(withBand(o.out, b.label));
    dirs.push_back(outs.back().has_parent_path() ? outs.back().parent_path() : fs::path("."));
  }

  // Outputs, all or nothing (every band's).
  std::vector<std::pair<std::string, std::string>> files;
  for (std::size_t i = 0; i < bands.size(); ++i) {
    const std::string out_i = outs[i].string();
    const fs::path& dir = dirs[i];
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw InputError(dir.string() + ": cannot create the output folder (" + ec.message() + ")");
    const vio::SequenceVioResult& r = results[i];
    files.push_back({out_i, trajectories::formatTum(trajectoryOf(r.frames), out_i)});
    files.push_back({(dir / "frames.csv").string(), framesCsv(r.frames)});
    files.push_back({(dir / "init.csv").string(), initCsv(r.inits)});
    files.push_back({(dir / "vio.yaml").string(), writeVioConfig(cfgs[i])});
  }
  for (std::size_t i = 0; i < files.size(); ++i)
    for (std::size_t j = 0; j < i; ++j)
      if (files[i].first == files[j].first) throw InputError("--out '" + o.out + "': two bands write " + files[i].first);
  writeFilesAtomically(files);

  // Against the ground truth, when SEQ has it: the table of `palsim eval-vio`, its summary line last.
  const bool has_truth = fs::exists(fs::path(o.seq) / "groundtruth.tum") &&
                         fs::exists(fs::path(o.seq) / "mav0/state_groundtruth_estimate0/data.csv");
  if (!has_truth && !o.report.empty())
    throw InputError("--report: " + o.seq + " has no ground truth (groundtruth.tum, mav0/state_groundtruth_estimate0/)");
  for (std::size_t i = 0; i < bands.size(); ++i) {
    const vio::SequenceVioResult& r = results[i];
    const fs::path& dir = dirs[i];
    if (bands.size() > 1) std::printf("\n== band %s ==\n", bands[i].label.c_str());
    Summary s;
    std::map<std::string, int> failures;
    for (const vio::FrameResult& f : r.frames) {
      ++s.frames;
      s.with_state += f.has_state;
      if (f.status == vio::FrameStatus::kFailed) ++s.failures, ++failures[f.message];
      if (f.status == vio::FrameStatus::kInitialized) {
        if (s.inits == 0) s.first_init_s = 1e-9 * double(f.t_ns - r.frames.front().t_ns);
        ++s.inits;
      }
    }
    std::printf("%zu frames in %.1f s (%.1f frames/s%s); %zu with a state; initialized %zu time(s), first after %.2f s "
                "of the run; %zu failure(s)\n",
                s.frames, wall_s, double(s.frames) / wall_s, bands.size() > 1 ? ", all bands" : "", s.with_state, s.inits,
                s.first_init_s, s.failures);
    for (const auto& [why, n] : failures) std::printf("  failure x%d: %s\n", n, why.c_str());
    printTiming(r.frames);
    std::printf("wrote %s, %s, %s, %s\n", outs[i].c_str(), (dir / "frames.csv").c_str(), (dir / "init.csv").c_str(),
                (dir / "vio.yaml").c_str());
    if (has_truth) {
      eval::VioReportOptions ro;
      ro.est_file = outs[i].filename().string();
      const eval::VioRunScore score = eval::scoreVioRun(o.seq, dir.string(), ro);
      const std::string report = withBand(o.report, bands[i].label);
      if (!report.empty()) eval::writeVioReport(score, report, {plotScriptPath(), ""});
      std::fputs(score.table().c_str(), stdout);
      if (!report.empty()) std::printf("\nwrote %s/index.html (report.json and the pictures beside it)\n", report.c_str());
      std::printf("%s\n", score.summaryLine().c_str());
    }
  }
  std::fflush(stdout);
}

// Images decoded beforehand (I/O is not the estimator's), then the whole sequence through the
// estimator: wall time against the sequence's duration, and the per-frame split.
void runBenchVio(const BenchVioOptions& b) {
  if (b.threads > 0) cv::setNumThreads(b.threads);
  VioConfig cfg;
  if (!b.config.empty()) loadVioConfig(b.config, &cfg);
  const io::EurocSequence seq = io::readEurocSequence(b.seq);
  if (!seq.calibration) throw InputError(b.seq + ": no calibration in calib/");
  std::string noise_source;
  if (cfg.noise_from_sequence)
    readImuYamlNoise((fs::path(b.seq) / "mav0/imu0/sensor.yaml").string(), false, &cfg.estimator.imu_noise,
                     &noise_source);
  const auto& cam = seq.calibration->camera;
  const std::size_t n = b.frames > 0 ? std::min<std::size_t>(seq.images.size(), std::size_t(b.frames)) : seq.images.size();
  std::vector<cv::Mat> images;
  images.reserve(n);
  for (std::size_t k = 0; k < n; ++k) images.push_back(vio::readFrontendImage(seq.images[k].path, cam.width(), cam.height()));
  vio::SequenceVioOptions so;
  so.estimator = cfg.estimator;
  so.end_frame = std::int64_t(n);
  so.images = &images;
  const auto t0 = std::chrono::steady_clock::now();
  const vio::SequenceVioResult r = vio::runVio(seq, so);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double seq_s = n > 1 ? 1e-9 * double(seq.images[n - 1].t_ns - seq.images[0].t_ns) : 0;
  std::printf("vio on %zu frames of %s (%.1f s of data), %dx%d, %d OpenCV threads: %.2f s wall, %.2fx real time\n", n,
              b.seq.c_str(), seq_s, cam.width(), cam.height(), cv::getNumThreads(), wall_s, seq_s / wall_s);
  printTiming(r.frames);
  std::vector<double> fe, be, tot;
  for (const vio::FrameResult& f : r.frames) {
    fe.push_back(f.timing.frontend_ms);
    be.push_back(f.timing.backend_ms);
    tot.push_back(f.timing.total_ms);
  }
  std::printf("vio_wall_s=%.3f realtime_factor=%.3f total_ms_mean=%.3f total_ms_p99=%.3f frontend_ms_mean=%.3f "
              "backend_ms_mean=%.3f backend_ms_p99=%.3f\n",
              wall_s, seq_s / wall_s, meanOf(tot), percentile(tot, 99), meanOf(fe), meanOf(be), percentile(be, 99));
}

}  // namespace

void addVioRun(CLI::App& app, CLI::App* vio) {
  auto o = std::make_shared<VioCliOptions>();
  vio->require_subcommand(0, 1);
  vio->add_option("SEQ", o->seq,
                  "Sequence folder in the EuRoC / ASL layout (palsim's, EuRoC's, TUM-VI's euroc/dso export; palsim "
                  "sequences carry ground truth) or ROS1 bag (SEQ.bag, with --calib)");
  vio->add_option("--config,-c", o->config, "vio.yaml with the estimator's options (defaults: config/vio/vio.yaml)");
  vio->add_option("--calib", o->calib,
                  "Calibration file instead of SEQ/calib/, SEQ/dso/camchain.yaml or SEQ/mav0/cam0/sensor.yaml's camera "
                  "(camodocal, LF-VIO config, Kalibr camchain, OCamCalib)");
  vio->add_option("--imu-calib", o->imu_calib,
                  "Kalibr imu yaml (accelerometer_noise_density, ... flat or under imu0:) for the IMU noise, instead of "
                  "SEQ/mav0/imu0/sensor.yaml or the imu.yaml / imu0.yaml / imu_config.yaml / kalibr_imu.yaml beside a "
                  "Kalibr camchain; its rostopic names a bag's IMU topic when nothing else does");
  vio->add_option("--image-topic", o->image_topic,
                  "Bag: sensor_msgs/Image topic (default: the calibration file's image_topic, else the bag's only one)");
  vio->add_option("--imu-topic", o->imu_topic,
                  "Bag: sensor_msgs/Imu topic (default: the calibration file's imu_topic, else the Kalibr imu yaml's "
                  "rostopic, else the bag's only one)");
  vio->add_option("--band", o->bands,
                  "Valid band MIN:MAX in degrees from the optical axis, or full (default: the calibration's). Repeat it "
                  "to run several bands in one pass, each image decoded once; --out (and --report) then hold {band}, "
                  "replaced by each band's label (full, 40-120)")
      ->take_all();
  vio->add_option("--frames", o->frames, "Frames A:B of the image list (B exclusive)");
  vio->add_option("--td", o->td,
                  "Camera-IMU time offset to start from [s] (t_imu = t_image + td) instead of the calibration's");
  vio->add_option("--out,-o", o->out, "Trajectory (TUM, T_world_body on the IMU clock); frames.csv, init.csv and vio.yaml go beside it")
      ->capture_default_str();
  vio->add_option("--report", o->report, "Write the ground-truth report into this folder");
  vio->add_option("--threads", o->threads, "OpenCV threads of the front end (default: all cores)");
  vio->add_flag("--quiet,-q", o->quiet, "No progress bar");
  vio->add_flag("--print-config", o->print_config,
                "Print the configuration (defaults, --config and --band applied) as a commented vio.yaml and exit");
  vio->callback([o, vio] {
    if (!vio->get_subcommands().empty()) return;
    runVioCommand(*o);
  });

  CLI::App* bench = app.get_subcommand("bench");
  auto b = std::make_shared<BenchVioOptions>();
  auto* bv = bench->add_subcommand("vio", "The whole VIO's time per frame (front end + back end), images in memory");
  bv->add_option("SEQ", b->seq, "Sequence folder (EuRoC layout)")->required();
  bv->add_option("--config,-c", b->config, "vio.yaml");
  bv->add_option("--frames", b->frames, "Frames to run (default: all)");
  bv->add_option("--threads", b->threads, "OpenCV threads of the front end (default: all cores)");
  bv->callback([b] { runBenchVio(*b); });
}

}  // namespace palsim::cli
