#include "sim/sequence/config.h"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/splitmix64.h"

#include "sim/sequence/dataset_writer.h"
#include "sim/sequence/strict_yaml.h"
#include "trajectories/trajectory_io.h"

namespace palsim::sequence {

namespace fs = std::filesystem;

namespace {

// Sub-seeds derived from the master seed (splitmix64 of seed + stream index), so that changing the
// master seed changes every random stream and nothing else needs to be set.
std::uint64_t deriveSeed(std::uint64_t master, std::uint64_t stream) {
  return splitmix64(master + kSplitMix64Gamma * stream);
}
constexpr std::uint64_t kStreamTrajectory = 1, kStreamImu = 2, kStreamCamera = 3;

std::string resolvePath(const std::string& p, const std::string& base_dir) {
  if (p.rfind("builtin:", 0) == 0 || p.empty()) return p;
  const fs::path path(p);
  return (path.is_absolute() ? path : fs::path(base_dir) / path).lexically_normal().string();
}

void readScene(StrictMap m, SceneConfig* s, const std::string& base_dir) {
  if (m.get("path", &s->path)) s->path = resolvePath(s->path, base_dir);
  m.get("room_seed", &s->room_seed);
  m.get("room_texture_size", &s->room_texture_size);
  m.finish({"path", "room_seed", "room_texture_size"});
}

void readRig(StrictMap m, RigConfig* r) {
  Eigen::Matrix4d T;
  if (m.get("T_body_cam", &T)) {
    const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
    if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0 ||
        (T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 0)
      m.fail("T_body_cam", "expected a rigid transform (rotation with det +1, last row 0 0 0 1)");
    // Re-orthonormalize the rotation the user typed with limited digits.
    Eigen::Quaterniond q(R);
    r->T_body_cam.linear() = q.normalized().toRotationMatrix();
    r->T_body_cam.translation() = T.topRightCorner<3, 1>();
  }
  m.get("td_s", &r->td_s);
  m.finish({"T_body_cam", "td_s"});
}

void readImu(StrictMap m, ImuConfig* c) {
  m.get("rate_hz", &c->rate_hz);
  m.get("g_mps2", &c->g_mps2);
  m.get("seed", &c->seed);
  StrictMap n = m.map("noise");
  imu::ImuNoiseOptions& o = c->noise;
  n.get("enabled", &o.enabled);
  const bool kalibr = n.has("gyroscope_noise_density") || n.has("gyroscope_random_walk") ||
                      n.has("accelerometer_noise_density") || n.has("accelerometer_random_walk");
  if (n.has("vins")) {
    if (kalibr)
      n.fail("vins", "give the noise either in Kalibr units (*_noise_density, *_random_walk) or as vins "
                     "(acc_n, gyr_n, acc_w, gyr_w), not both");
    StrictMap v = n.map("vins");
    double acc_n = 0, gyr_n = 0, acc_w = 0, gyr_w = 0;
    const char* keys[] = {"acc_n", "gyr_n", "acc_w", "gyr_w"};
    double* vals[] = {&acc_n, &gyr_n, &acc_w, &gyr_w};
    for (int i = 0; i < 4; ++i)
      if (!v.get(keys[i], vals[i])) v.fail(keys[i], "missing (vins needs acc_n, gyr_n, acc_w, gyr_w)");
    v.finish({"acc_n", "gyr_n", "acc_w", "gyr_w"});
    const imu::ImuNoiseOptions conv = imu::ImuNoiseOptions::fromVins(acc_n, gyr_n, acc_w, gyr_w, c->rate_hz);
    o.gyroscope_noise_density = conv.gyroscope_noise_density;
    o.gyroscope_random_walk = conv.gyroscope_random_walk;
    o.accelerometer_noise_density = conv.accelerometer_noise_density;
    o.accelerometer_random_walk = conv.accelerometer_random_walk;
  }
  n.get("gyroscope_noise_density", &o.gyroscope_noise_density);
  n.get("gyroscope_random_walk", &o.gyroscope_random_walk);
  n.get("accelerometer_noise_density", &o.accelerometer_noise_density);
  n.get("accelerometer_random_walk", &o.accelerometer_random_walk);
  n.get("gyroscope_bias_initial", &o.gyroscope_bias_initial);
  n.get("accelerometer_bias_initial", &o.accelerometer_bias_initial);
  n.get("gyroscope_bias_initial_sigma", &o.gyroscope_bias_initial_sigma);
  n.get("accelerometer_bias_initial_sigma", &o.accelerometer_bias_initial_sigma);
  n.get("gyroscope_scale_misalignment", &o.gyroscope_scale_misalignment);
  n.get("accelerometer_scale_misalignment", &o.accelerometer_scale_misalignment);
  n.get("gyroscope_saturation_radps", &o.gyroscope_saturation_radps);
  n.get("accelerometer_saturation_mps2", &o.accelerometer_saturation_mps2);
  n.get("gyroscope_resolution_radps", &o.gyroscope_resolution_radps);
  n.get("accelerometer_resolution_mps2", &o.accelerometer_resolution_mps2);
  n.finish({"enabled", "vins", "gyroscope_noise_density", "gyroscope_random_walk", "accelerometer_noise_density",
            "accelerometer_random_walk", "gyroscope_bias_initial", "accelerometer_bias_initial",
            "gyroscope_bias_initial_sigma", "accelerometer_bias_initial_sigma", "gyroscope_scale_misalignment",
            "accelerometer_scale_misalignment", "gyroscope_saturation_radps", "accelerometer_saturation_mps2",
            "gyroscope_resolution_radps", "accelerometer_resolution_mps2"});
  m.finish({"rate_hz", "g_mps2", "seed", "noise"});
}

void readShading(StrictMap m, render::ShadingOptions* s) {
  m.get("ambient", &s->ambient);
  m.get("shadows", &s->shadows);
  if (m.has("point_lights")) {
    const YAML::Node list = m.raw("point_lights");
    if (!list.IsSequence()) m.fail("point_lights", "expected a list of {position_world, intensity}");
    s->point_lights.clear();
    for (std::size_t i = 0; i < list.size(); ++i) {
      StrictMap l(list[i], m.file(), m.path("point_lights[" + std::to_string(i) + "]"));
      render::PointLight p;
      l.get("position_world", &p.position_world);
      l.get("intensity", &p.intensity);
      l.finish({"position_world", "intensity"});
      s->point_lights.push_back(p);
    }
  }
  if (m.has("directional_lights")) {
    const YAML::Node list = m.raw("directional_lights");
    if (!list.IsSequence()) m.fail("directional_lights", "expected a list of {direction_world, irradiance}");
    s->directional_lights.clear();
    for (std::size_t i = 0; i < list.size(); ++i) {
      StrictMap l(list[i], m.file(), m.path("directional_lights[" + std::to_string(i) + "]"));
      render::DirectionalLight d;
      l.get("direction_world", &d.direction_world);
      l.get("irradiance", &d.irradiance);
      l.finish({"direction_world", "irradiance"});
      s->directional_lights.push_back(d);
    }
  }
  m.finish({"ambient", "shadows", "point_lights", "directional_lights"});
}

void readSensor(StrictMap m, render::SensorOptions* s) {
  m.get("exposure", &s->exposure);
  m.get("gain", &s->gain);
  m.get("electrons_per_dn", &s->electrons_per_dn);
  m.get("read_noise_dn", &s->read_noise_dn);
  m.get("gamma", &s->gamma);
  m.get("rgb", &s->rgb);
  m.finish({"exposure", "gain", "electrons_per_dn", "read_noise_dn", "gamma", "rgb"});
}

void readCamera(StrictMap m, CameraConfig* c) {
  m.get("rate_hz", &c->rate_hz);
  m.get("spp", &c->spp);
  m.get("exposure_s", &c->exposure_s);
  m.get("blur_samples", &c->blur_samples);
  m.get("line_delay_ns", &c->line_delay_ns);
  m.get("vignetting_k1", &c->vignetting_k1);
  m.get("vignetting_k2", &c->vignetting_k2);
  m.get("write_depth", &c->write_depth);
  m.get("seed", &c->seed);
  readShading(m.map("shading"), &c->shading);
  readSensor(m.map("sensor"), &c->sensor);
  m.finish({"rate_hz", "spp", "exposure_s", "blur_samples", "line_delay_ns", "vignetting_k1", "vignetting_k2",
            "write_depth", "seed", "shading", "sensor"});
}

void readBag(StrictMap m, BagConfig* b) {
  m.get("enabled", &b->enabled);
  m.get("name", &b->name);
  m.get("compression", &b->compression);
  m.get("image_topic", &b->topics.image);
  m.get("imu_topic", &b->topics.imu);
  m.get("groundtruth_topic", &b->topics.groundtruth);
  if (b->compression != "none" && b->compression != "lz4" && b->compression != "bz2")
    m.fail("compression", "expected none, lz4 or bz2, got '" + b->compression + "'");
  for (const std::string* t : {&b->topics.image, &b->topics.imu, &b->topics.groundtruth})
    if (t->empty() || (*t)[0] != '/') m.fail("image_topic", "topics must start with '/', got '" + *t + "'");
  m.finish({"enabled", "name", "compression", "image_topic", "imu_topic", "groundtruth_topic"});
}

template <class F>
void rethrowAsConfig(const std::string& where, F&& f) {
  try {
    f();
  } catch (const ConfigError&) {
    throw;
  } catch (const std::exception& e) {
    throw ConfigError(where.empty() ? std::string(e.what()) : where + ": " + e.what());
  }
}

}  // namespace

Eigen::Isometry3d RigConfig::defaultBodyCam() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Vector3d(-1, -1, 1).asDiagonal();  // 180 degrees about z; optical axis = body z (up)
  T.translation() = Eigen::Vector3d(0, 0, 0.03);
  return T;
}

void SequenceConfig::validate() const {
  auto bad = [](const std::string& key, const std::string& what) { throw ConfigError(key + ": " + what); };
  if (name.empty() || name.find('/') != std::string::npos) bad("name", "expected a non-empty name without '/'");
  if (bag.name.empty() || bag.name.find('/') != std::string::npos)
    bad("bag.name", "expected a non-empty file name without '/'");
  if (scene.room_texture_size < 16 || scene.room_texture_size > 16384)
    bad("scene.room_texture_size", "expected 16..16384, got " + std::to_string(scene.room_texture_size));
  if (!(std::abs(rig.td_s) <= 1.0)) bad("rig.td_s", "expected |td| <= 1 s, got " + formatDouble(rig.td_s));
  if (!(imu.rate_hz > 0 && imu.rate_hz <= 100000)) bad("imu.rate_hz", "expected (0, 100000], got " + formatDouble(imu.rate_hz));
  if (!(imu.g_mps2 > 0 && imu.g_mps2 < 100)) bad("imu.g_mps2", "expected (0, 100), got " + formatDouble(imu.g_mps2));
  if (!(camera.rate_hz > 0 && camera.rate_hz <= imu.rate_hz))
    bad("camera.rate_hz", "expected (0, imu.rate_hz], got " + formatDouble(camera.rate_hz));
  if (camera.spp < 1 || camera.spp > 256) bad("camera.spp", "expected 1..256, got " + std::to_string(camera.spp));
  if (!(camera.exposure_s >= 0 && camera.exposure_s < 1.0 / camera.rate_hz))
    bad("camera.exposure_s", "expected [0, 1 / camera.rate_hz), got " + formatDouble(camera.exposure_s));
  if (camera.blur_samples < 1 || camera.blur_samples > 64)
    bad("camera.blur_samples", "expected 1..64, got " + std::to_string(camera.blur_samples));
  if (camera.line_delay_ns < 0) bad("camera.line_delay_ns", "expected >= 0");
  rethrowAsConfig("imu.noise", [&] { imu.noise.validate(); });
  rethrowAsConfig("camera", [&] {
    render::RenderOptions r;
    r.shading = camera.shading;
    r.sensor = camera.sensor;
    r.validate();
  });
}

std::string calibrationPath(const SequenceConfig& config, const std::string& data_dir) {
  if (config.calibration == kBuiltinPal) return (fs::path(data_dir) / "config/calib/pal_camodocal.yaml").string();
  return config.calibration;
}

SequenceConfig loadSequenceConfig(const std::string& path, const std::string& data_dir, const ConfigOverrides& ov) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::BadFile&) {
    throw ConfigError(path + ": cannot read the sequence config");
  } catch (const YAML::Exception& e) {
    throw ConfigError(path + ":" + std::to_string(e.mark.line + 1) + ": not valid YAML: " + e.msg);
  }
  const std::string base_dir = fs::absolute(fs::path(path)).parent_path().string();
  SequenceConfig c;
  StrictMap m(root, path, "");
  m.get("name", &c.name);
  m.get("seed", &c.seed);
  if (ov.seed) c.seed = *ov.seed;
  readScene(m.map("scene"), &c.scene, base_dir);
  if (m.get("calibration", &c.calibration)) c.calibration = resolvePath(c.calibration, base_dir);
  if (c.calibration.rfind("builtin:", 0) == 0 && c.calibration != kBuiltinPal)
    m.fail("calibration", "unknown built-in calibration '" + c.calibration + "' (have: builtin:pal)");
  readRig(m.map("rig"), &c.rig);
  readImu(m.map("imu"), &c.imu);
  readCamera(m.map("camera"), &c.camera);
  readBag(m.map("bag"), &c.bag);
  if (ov.bag) c.bag.enabled = true;
  if (c.bag.name.empty()) c.bag.name = c.name;
  m.get("program_version", &c.program_version);  // present in a sequence.yaml; informative only

  // The trajectory: a spec mapping inline, or a spec file ("builtin:NAME" = trajectories/specs/NAME.yaml).
  const YAML::Node tnode = m.raw("trajectory");
  // The spec parser's messages already name the file and key.
  rethrowAsConfig("", [&] {
    if (ov.trajectory_file) {
      YAML::Node spec;
      spec["type"] = "file";
      spec["path"] = fs::absolute(*ov.trajectory_file).string();
      c.trajectory = trajectories::parseTrajectorySpec(spec, "--trajectory " + *ov.trajectory_file, ".");
    } else if (!tnode) {
      throw ConfigError(path + ": trajectory: missing (a spec mapping or a spec file, e.g. builtin:palvio_id05)");
    } else if (tnode.IsScalar()) {
      std::string file = tnode.Scalar();
      if (file.rfind("builtin:", 0) == 0)
        file = (fs::path(data_dir) / "trajectories/specs" / (file.substr(8) + ".yaml")).string();
      else
        file = resolvePath(file, base_dir);
      if (!fs::exists(file)) throw ConfigError(path + ": trajectory: spec file '" + file + "' not found");
      c.trajectory = trajectories::loadTrajectorySpec(file);
    } else {
      c.trajectory = trajectories::parseTrajectorySpec(tnode, path + ": trajectory", base_dir);
    }
  });
  if (c.scene.path.rfind("builtin:", 0) != 0 && !fs::exists(c.scene.path))
    m.map("scene").fail("path", "scene file '" + c.scene.path + "' not found");
  if (c.calibration.rfind("builtin:", 0) != 0 && !fs::exists(c.calibration))
    m.fail("calibration", "file '" + c.calibration + "' not found");
  m.finish({"name", "seed", "scene", "calibration", "rig", "trajectory", "imu", "camera", "bag", "program_version"});

  // Seeds: explicit ones stay, the others come from the master seed. The trajectory's own seed is
  // replaced only by --seed (a spec file names its seed; the master seed of the config does not
  // silently change a named trajectory).
  std::optional<std::uint64_t> traj_seed;
  if (ov.seed) traj_seed = deriveSeed(c.seed, kStreamTrajectory);
  rethrowAsConfig(path + ": trajectory", [&] { trajectories::applyOverrides(&c.trajectory, ov.duration_s, traj_seed); });
  if (c.imu.seed == 0 || ov.seed) c.imu.seed = deriveSeed(c.seed, kStreamImu);
  if (c.camera.seed == 0 || ov.seed) c.camera.seed = deriveSeed(c.seed, kStreamCamera);
  c.camera.sensor.seed = c.camera.seed;
  try {
    c.validate();
  } catch (const ConfigError& e) {
    throw ConfigError(path + ": " + e.what());
  }
  return c;
}

namespace {

YAML::Node vec(const Eigen::Vector3d& v) {
  YAML::Node n(YAML::NodeType::Sequence);
  for (int i = 0; i < 3; ++i) n.push_back(formatDouble(v[i]));
  n.SetStyle(YAML::EmitterStyle::Flow);
  return n;
}
YAML::Node vec(const Eigen::Vector3f& v) { return vec(Eigen::Vector3d(v.cast<double>())); }
template <int R, int C>
YAML::Node mat(const Eigen::Matrix<double, R, C>& M) {
  YAML::Node n(YAML::NodeType::Sequence);
  for (int r = 0; r < R; ++r)
    for (int c = 0; c < C; ++c) n.push_back(formatDouble(M(r, c)));
  n.SetStyle(YAML::EmitterStyle::Flow);
  return n;
}

}  // namespace

std::string configToYaml(const SequenceConfig& c) {
  YAML::Emitter out;
  out.SetIndent(2);
  YAML::Node root(YAML::NodeType::Map);
  root["name"] = c.name;
  root["program_version"] = c.program_version;
  root["seed"] = c.seed;
  YAML::Node scene;
  scene["path"] = c.scene.path;
  scene["room_seed"] = c.scene.room_seed;
  scene["room_texture_size"] = c.scene.room_texture_size;
  root["scene"] = scene;
  root["calibration"] = c.calibration;
  YAML::Node rig;
  rig["T_body_cam"] = mat<4, 4>(c.rig.T_body_cam.matrix());
  rig["td_s"] = formatDouble(c.rig.td_s);
  root["rig"] = rig;
  root["trajectory"] = trajectories::specToYaml(c.trajectory);
  YAML::Node imu;
  imu["rate_hz"] = formatDouble(c.imu.rate_hz);
  imu["g_mps2"] = formatDouble(c.imu.g_mps2);
  imu["seed"] = c.imu.seed;
  const imu::ImuNoiseOptions& o = c.imu.noise;
  YAML::Node noise;
  noise["enabled"] = o.enabled;
  noise["gyroscope_noise_density"] = formatDouble(o.gyroscope_noise_density);
  noise["gyroscope_random_walk"] = formatDouble(o.gyroscope_random_walk);
  noise["accelerometer_noise_density"] = formatDouble(o.accelerometer_noise_density);
  noise["accelerometer_random_walk"] = formatDouble(o.accelerometer_random_walk);
  noise["gyroscope_bias_initial"] = vec(o.gyroscope_bias_initial);
  noise["accelerometer_bias_initial"] = vec(o.accelerometer_bias_initial);
  noise["gyroscope_bias_initial_sigma"] = formatDouble(o.gyroscope_bias_initial_sigma);
  noise["accelerometer_bias_initial_sigma"] = formatDouble(o.accelerometer_bias_initial_sigma);
  noise["gyroscope_scale_misalignment"] = mat<3, 3>(o.gyroscope_scale_misalignment);
  noise["accelerometer_scale_misalignment"] = mat<3, 3>(o.accelerometer_scale_misalignment);
  noise["gyroscope_saturation_radps"] = formatDouble(o.gyroscope_saturation_radps);
  noise["accelerometer_saturation_mps2"] = formatDouble(o.accelerometer_saturation_mps2);
  noise["gyroscope_resolution_radps"] = formatDouble(o.gyroscope_resolution_radps);
  noise["accelerometer_resolution_mps2"] = formatDouble(o.accelerometer_resolution_mps2);
  imu["noise"] = noise;
  root["imu"] = imu;
  YAML::Node cam;
  cam["rate_hz"] = formatDouble(c.camera.rate_hz);
  cam["spp"] = c.camera.spp;
  cam["exposure_s"] = formatDouble(c.camera.exposure_s);
  cam["blur_samples"] = c.camera.blur_samples;
  cam["line_delay_ns"] = c.camera.line_delay_ns;
  cam["vignetting_k1"] = formatDouble(c.camera.vignetting_k1);
  cam["vignetting_k2"] = formatDouble(c.camera.vignetting_k2);
  cam["write_depth"] = c.camera.write_depth;
  cam["seed"] = c.camera.seed;
  YAML::Node sh;
  sh["ambient"] = vec(c.camera.shading.ambient);
  sh["shadows"] = c.camera.shading.shadows;
  YAML::Node pl(YAML::NodeType::Sequence);
  for (const auto& p : c.camera.shading.point_lights) {
    YAML::Node l;
    l["position_world"] = vec(p.position_world);
    l["intensity"] = vec(p.intensity);
    pl.push_back(l);
  }
  sh["point_lights"] = pl;
  YAML::Node dl(YAML::NodeType::Sequence);
  for (const auto& d : c.camera.shading.directional_lights) {
    YAML::Node l;
    l["direction_world"] = vec(d.direction_world);
    l["irradiance"] = vec(d.irradiance);
    dl.push_back(l);
  }
  sh["directional_lights"] = dl;
  cam["shading"] = sh;
  YAML::Node se;
  se["exposure"] = formatDouble(c.camera.sensor.exposure);
  se["gain"] = formatDouble(c.camera.sensor.gain);
  se["electrons_per_dn"] = formatDouble(c.camera.sensor.electrons_per_dn);
  se["read_noise_dn"] = formatDouble(c.camera.sensor.read_noise_dn);
  se["gamma"] = formatDouble(c.camera.sensor.gamma);
  se["rgb"] = c.camera.sensor.rgb;
  cam["sensor"] = se;
  root["camera"] = cam;
  YAML::Node bag;
  bag["enabled"] = c.bag.enabled;
  bag["name"] = c.bag.name;
  bag["compression"] = c.bag.compression;
  bag["image_topic"] = c.bag.topics.image;
  bag["imu_topic"] = c.bag.topics.imu;
  bag["groundtruth_topic"] = c.bag.topics.groundtruth;
  root["bag"] = bag;
  out << root;
  return "# palsim sequence: the resolved configuration (every default and seed explicit).\n"
         "# `palsim generate sequence.yaml --out DIR` regenerates this sequence byte for byte.\n" +
         std::string(out.c_str()) + "\n";
}

}  // namespace palsim::sequence
