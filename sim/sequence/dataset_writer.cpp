#include "sim/sequence/dataset_writer.h"

#include <yaml-cpp/yaml.h>

#include "sim/sequence/lfvio_config.h"

#include <charconv>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace palsim::sequence {

namespace fs = std::filesystem;

void writeFileAtomic(const std::string& path, const std::string& content) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw std::runtime_error(path + ": cannot open for writing");
    f.write(content.data(), std::streamsize(content.size()));
    f.flush();
    if (!f) throw std::runtime_error(path + ": write failed (disk full?)");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw std::runtime_error(path + ": cannot rename the temporary file into place: " + ec.message());
}

std::string formatDouble(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

namespace {

void append(std::string* s, double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  s->append(buf, r.ptr);
}
void append(std::string* s, std::int64_t v) {
  char buf[32];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  s->append(buf, r.ptr);
}
void appendVec(std::string* s, const Eigen::Vector3d& v) {
  for (int i = 0; i < 3; ++i) {
    s->push_back(',');
    append(s, v[i]);
  }
}

// Seconds with exactly 9 decimals from integer nanoseconds (no rounding through a double).
void appendSeconds(std::string* s, std::int64_t t_ns) {
  char buf[48];
  const std::int64_t sec = t_ns / 1'000'000'000, frac = t_ns % 1'000'000'000;
  if (t_ns < 0 && frac != 0)
    std::snprintf(buf, sizeof buf, "-%lld.%09lld", (long long)(-(t_ns / 1'000'000'000)), (long long)(-frac));
  else
    std::snprintf(buf, sizeof buf, "%lld.%09lld", (long long)sec, (long long)frac);
  s->append(buf);
}

std::string matrixYaml(const Eigen::Matrix4d& T, const std::string& indent) {
  std::string s = indent + "cols: 4\n" + indent + "rows: 4\n" + indent + "data: [";
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) {
      append(&s, T(r, c));
      if (r * 4 + c < 15) s += r * 4 + c == 3 || r * 4 + c == 7 || r * 4 + c == 11 ? ",\n" + indent + "       " : ", ";
    }
  return s + "]\n";
}

}  // namespace

std::string imuCsv(const SampleVector<imu::ImuMeasurement>& samples) {
  std::string s =
      "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],"
      "a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]\n";
  s.reserve(s.size() + samples.size() * 130);
  for (const imu::ImuMeasurement& m : samples) {
    append(&s, m.t_ns);
    appendVec(&s, m.gyro_radps);
    appendVec(&s, m.accel_mps2);
    s.push_back('\n');
  }
  return s;
}

std::string groundTruthCsv(const ImuStream& st) {
  std::string s =
      "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], "
      "v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], "
      "b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]\n";
  s.reserve(s.size() + st.truth.size() * 300);
  for (std::size_t i = 0; i < st.truth.size(); ++i) {
    const trajectories::KinematicState& x = st.truth[i];
    append(&s, x.t_ns);
    appendVec(&s, x.p_world_body);
    const Eigen::Quaterniond& q = x.q_world_body;
    for (double v : {q.w(), q.x(), q.y(), q.z()}) {
      s.push_back(',');
      append(&s, v);
    }
    appendVec(&s, x.v_world);
    appendVec(&s, st.biases[i].gyro_radps);
    appendVec(&s, st.biases[i].accel_mps2);
    s.push_back('\n');
  }
  return s;
}

std::string groundTruthTum(const ImuStream& st) {
  std::string s = "# t[s] tx ty tz qx qy qz qw  (T_world_body, palsim ground truth at the IMU rate)\n";
  s.reserve(s.size() + st.truth.size() * 160);
  for (const trajectories::KinematicState& x : st.truth) {
    appendSeconds(&s, x.t_ns);
    const Eigen::Quaterniond& q = x.q_world_body;
    for (double v : {x.p_world_body.x(), x.p_world_body.y(), x.p_world_body.z(), q.x(), q.y(), q.z(), q.w()}) {
      s.push_back(' ');
      append(&s, v);
    }
    s.push_back('\n');
  }
  return s;
}

std::string cameraCsv(const std::vector<std::int64_t>& stamps) {
  std::string s = "#timestamp [ns],filename\n";
  for (std::int64_t t : stamps) {
    append(&s, t);
    s += ",";
    append(&s, t);
    s += ".png\n";
  }
  return s;
}

std::string imuSensorYaml(const ImuConfig& imu) {
  const imu::ImuNoiseOptions& n = imu.noise;
  const bool on = n.enabled;
  std::string s = "#Default imu sensor yaml file\nsensor_type: imu\n";
  s += "comment: palsim simulated IMU (noise in Kalibr's continuous-time units; the noise-free stream is "
       "data_noise_free.csv)\n\n# Sensor extrinsics wrt. the body-frame.\nT_BS:\n" +
       matrixYaml(Eigen::Matrix4d::Identity(), "  ");
  s += "rate_hz: " + formatDouble(imu.rate_hz) + "\n\n# inertial sensor noise model parameters (static)\n";
  s += "gyroscope_noise_density: " + formatDouble(on ? n.gyroscope_noise_density : 0.0) +
       "     # [ rad / s / sqrt(Hz) ]   ( gyro \"white noise\" )\n";
  s += "gyroscope_random_walk: " + formatDouble(on ? n.gyroscope_random_walk : 0.0) +
       "       # [ rad / s^2 / sqrt(Hz) ] ( gyro bias diffusion )\n";
  s += "accelerometer_noise_density: " + formatDouble(on ? n.accelerometer_noise_density : 0.0) +
       "  # [ m / s^2 / sqrt(Hz) ]   ( accel \"white noise\" )\n";
  s += "accelerometer_random_walk: " + formatDouble(on ? n.accelerometer_random_walk : 0.0) +
       "    # [ m / s^3 / sqrt(Hz) ].  ( accel bias diffusion )\n";
  s += "g_mps2: " + formatDouble(imu.g_mps2) + "\n";
  return s;
}

std::string cameraSensorYaml(const io::Calibration& calib, const SequenceConfig& config) {
  const camera::Camera& cam = calib.camera;
  std::string s = "#Camera sensor yaml file (palsim)\nsensor_type: camera\n";
  s += "comment: palsim " + cam.modelName() + " camera; the full calibration (band, mask) is in ../../calib/\n\n";
  s += "# Sensor extrinsics wrt. the body-frame (T_body_cam).\nT_BS:\n" + matrixYaml(config.rig.T_body_cam.matrix(), "  ");
  s += "\n# Camera specific definitions.\nrate_hz: " + formatDouble(config.camera.rate_hz) + "\n";
  s += "resolution: [" + std::to_string(cam.width()) + ", " + std::to_string(cam.height()) + "]\n";
  s += "camera_model: " + cam.modelName() + "\n";
  std::string names, values;
  const std::vector<std::string> pn = cam.paramNames();
  const std::vector<double> pv = cam.params();
  for (std::size_t i = 0; i < pv.size(); ++i) {
    names += (i ? ", " : "") + pn[i];
    values += (i ? ", " : "") + formatDouble(pv[i]);
  }
  s += "intrinsics: [" + values + "]  # " + names + "\n";
  s += "theta_band_deg: [" + formatDouble(cam.thetaMinRad() * 180 / M_PI) + ", " +
       formatDouble(cam.thetaMaxRad() * 180 / M_PI) + "]\n";
  s += "time_offset_s: " + formatDouble(config.rig.td_s) + "  # t_imu = t_image + td\n";
  return s;
}

void writeCalibrationFolder(const std::string& dir, const io::Calibration& calib_in, const SequenceConfig& config) {
  fs::create_directories(dir);
  io::Calibration calib = calib_in;
  calib.camera_name = calib.camera_name.empty() ? "cam0" : calib.camera_name;
  const Eigen::Matrix4d T_cam_imu = config.rig.T_body_cam.inverse().matrix();
  calib.T_cam_imu = T_cam_imu;
  const std::string model = calib.camera.modelName();

  // camodocal (LF-VIO / VINS): every model but double sphere and EUCM.
  if (model != "double_sphere" && model != "eucm") io::writeCamodocalYaml(calib, dir + "/cam0_camodocal.yaml");
  if (model == "scaramuzza") io::writeOcamCalibTxt(calib, dir + "/calib_results.txt");

  // Kalibr camchain-imucam: the reader-compatible camera block plus Kalibr's timeshift_cam_imu.
  YAML::Node cam0;
  if (model == "scaramuzza") {
    cam0["camera_model"] = "scaramuzza";
    YAML::Node intr(YAML::NodeType::Sequence);
    for (double v : calib.camera.params()) intr.push_back(formatDouble(v));
    intr.SetStyle(YAML::EmitterStyle::Flow);
    cam0["intrinsics"] = intr;
    cam0["distortion_model"] = "none";
    cam0["distortion_coeffs"] = YAML::Node(YAML::NodeType::Sequence);
    YAML::Node res(YAML::NodeType::Sequence);
    res.push_back(calib.camera.width());
    res.push_back(calib.camera.height());
    res.SetStyle(YAML::EmitterStyle::Flow);
    cam0["resolution"] = res;
  } else {
    const std::string tmp = dir + "/.kalibr_cam.yaml";
    io::writeKalibrYaml(calib, tmp, "cam0");
    const YAML::Node chain = YAML::LoadFile(tmp);
    fs::remove(tmp);
    cam0 = chain["cam0"];
  }
  YAML::Node T(YAML::NodeType::Sequence);
  for (int r = 0; r < 4; ++r) {
    YAML::Node row(YAML::NodeType::Sequence);
    for (int c = 0; c < 4; ++c) row.push_back(formatDouble(T_cam_imu(r, c)));
    row.SetStyle(YAML::EmitterStyle::Flow);
    T.push_back(row);
  }
  cam0["T_cam_imu"] = T;
  cam0["timeshift_cam_imu"] = formatDouble(config.rig.td_s);
  cam0["rostopic"] = "/cam0/image_raw";
  cam0["cam_overlaps"] = YAML::Node(YAML::NodeType::Sequence);
  YAML::Node chain;
  chain["cam0"] = cam0;
  YAML::Emitter e;
  e << chain;
  std::string text = "# Kalibr camchain-imucam (palsim). T_cam_imu maps IMU-frame points into the camera frame;\n"
                     "# timeshift_cam_imu: t_imu = t_cam + shift [s].\n";
  if (model == "scaramuzza")
    text += "# Kalibr has no Scaramuzza model: camera_model 'scaramuzza' carries the camodocal parameter vector\n"
            "# [c, d, e, cx, cy, a0..a4] (see cam0_camodocal.yaml, the reference for this lens, and\n"
            "# calib_results.txt in OCamCalib's own convention).\n";
  writeFileAtomic(dir + "/kalibr_camchain_imucam.yaml", text + e.c_str() + "\n");

  // LF-VIO / VINS-Mono: the whole estimator config.
  if (model != "double_sphere" && model != "eucm")
    writeFileAtomic(dir + "/lfvio_config.yaml", lfvioConfigYaml(calib_in, config, config.bag.topics));

  const imu::ImuNoiseOptions& n = config.imu.noise;
  const bool on = n.enabled;
  std::string imu = "# Kalibr imu.yaml (palsim): continuous-time noise densities and random walks.\n";
  imu += "imu0:\n  T_i_b:\n  - [1.0, 0.0, 0.0, 0.0]\n  - [0.0, 1.0, 0.0, 0.0]\n  - [0.0, 0.0, 1.0, 0.0]\n  - [0.0, 0.0, 0.0, 1.0]\n";
  imu += "  accelerometer_noise_density: " + formatDouble(on ? n.accelerometer_noise_density : 0.0) + "\n";
  imu += "  accelerometer_random_walk: " + formatDouble(on ? n.accelerometer_random_walk : 0.0) + "\n";
  imu += "  gyroscope_noise_density: " + formatDouble(on ? n.gyroscope_noise_density : 0.0) + "\n";
  imu += "  gyroscope_random_walk: " + formatDouble(on ? n.gyroscope_random_walk : 0.0) + "\n";
  imu += "  model: calibrated\n  rostopic: /imu0\n  time_offset: 0.0\n";
  imu += "  update_rate: " + formatDouble(config.imu.rate_hz) + "\n";
  writeFileAtomic(dir + "/kalibr_imu.yaml", imu);
}

}  // namespace palsim::sequence
