#include "sim/sequence/lfvio_config.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "sim/imu/imu_model.h"
#include "sim/sequence/dataset_writer.h"

namespace palsim::sequence {

io::AnnularMask annularMaskOf(const io::Calibration& calib) {
  if (calib.mask) return *calib.mask;
  const camera::Camera& cam = calib.camera;
  Eigen::Vector2d c;
  cam.project(Eigen::Vector3d(0, 0, 1), &c);  // writes the pixel even where the band excludes it
  auto radius = [&](double theta, bool largest) {
    double r = largest ? 0.0 : std::numeric_limits<double>::infinity();
    for (int k = 0; k < 3600; ++k) {
      const double phi = 2 * M_PI * k / 3600;
      const Eigen::Vector3d ray(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
      Eigen::Vector2d px;
      cam.project(ray, &px);
      r = largest ? std::max(r, (px - c).norm()) : std::min(r, (px - c).norm());
    }
    return r;
  };
  io::AnnularMask m;
  m.center_x = c.x();
  m.center_y = c.y();
  m.min_r = cam.thetaMinRad() > 0 ? radius(cam.thetaMinRad(), true) : 0.0;
  // Just inside the band edge, so the outer circle's rays still project.
  m.max_r = radius(cam.thetaMaxRad() - 1e-9, false);
  return m;
}

namespace {

std::string matrix(const std::string& name, const Eigen::MatrixXd& M) {
  std::string s = name + ": !!opencv-matrix\n   rows: " + std::to_string(M.rows()) + "\n   cols: " +
                  std::to_string(M.cols()) + "\n   dt: d\n   data: [";
  for (int r = 0; r < M.rows(); ++r)
    for (int c = 0; c < M.cols(); ++c) s += (r || c ? ", " : "") + formatDouble(M(r, c));
  return s + "]\n";
}

}  // namespace

std::string lfvioConfigYaml(const io::Calibration& calib_in, const SequenceConfig& config, const RosTopics& topics) {
  const std::string model = calib_in.camera.modelName();
  if (model == "double_sphere" || model == "eucm")
    throw ConfigError("calib/lfvio_config.yaml: LF-VIO / VINS-Mono have no " + model +
                      " camera model (they read scaramuzza, MEI, KANNALA_BRANDT, PINHOLE)");
  io::Calibration calib = calib_in;
  calib.camera_name = "camera";
  calib.mask = annularMaskOf(calib_in);
  std::string lens = io::camodocalYamlText(calib, "calib/lfvio_config.yaml");
  // Drop the header (written once below); LF-VIO's own configs spell the model in lower case.
  lens = lens.substr(lens.find("model_type:"));
  if (model == "scaramuzza") lens.replace(0, lens.find('\n'), "model_type: scaramuzza");

  const imu::VinsNoise vins = imu::toVins(config.imu.noise, config.imu.rate_hz);
  const bool noisy = config.imu.noise.enabled;
  const Eigen::Isometry3d& T = config.rig.T_body_cam;
  std::string s = "%YAML:1.0\n";
  s += "# LF-VIO / VINS-Mono estimator config for the palsim sequence '" + config.name +
       "' (" + config.program_version + ").\n# Change output_path (and pose_graph_save_path) and run.\n\n";
  s += "#common parameters\n";
  s += "imu_topic: \"" + topics.imu + "\"\n";
  s += "image_topic: \"" + topics.image + "\"\n";
  s += "output_path: \"/tmp/lfvio_output/\"\n\n";
  s += "#camera calibration (the sequence's lens; annular mask in pixels)\n" + lens + "\n";
  s += "# Extrinsic parameter between IMU and Camera: imu^R_cam, imu^T_cam (T_body_cam of the rig).\n";
  s += "estimate_extrinsic: 0   # 0: fixed (exact in simulation)\n";
  s += matrix("extrinsicRotation", T.linear());
  s += matrix("extrinsicTranslation", T.translation());
  s += "\n#feature tracker parameters\n";
  s += "max_cnt: 150\nmin_dist: 30\nfreq: 10\nF_threshold: 1.0\nshow_track: 1\nequalize: 1\nfisheye: 0\n\n";
  s += "#optimization parameters\nmax_solver_time: 0.04\nmax_num_iterations: 8\nkeyframe_parallax: 10.0\n\n";
  s += "#imu parameters: VINS's discrete noise converted from the simulated densities at " +
       formatDouble(config.imu.rate_hz) + " Hz\n";
  s += "acc_n: " + formatDouble(noisy ? vins.acc_n : 0.0) + "\n";
  s += "gyr_n: " + formatDouble(noisy ? vins.gyr_n : 0.0) + "\n";
  s += "acc_w: " + formatDouble(noisy ? vins.acc_w : 0.0) + "\n";
  s += "gyr_w: " + formatDouble(noisy ? vins.gyr_w : 0.0) + "\n";
  s += "g_norm: " + formatDouble(config.imu.g_mps2) + "\n\n";
  s += "#loop closure parameters\nloop_closure: 0\nload_previous_pose_graph: 0\nfast_relocalization: 0\n";
  s += "pose_graph_save_path: \"/tmp/lfvio_output/pose_graph/\"\n\n";
  s += "#unsynchronization parameters: t_imu = t_image + td\nestimate_td: 0\ntd: " + formatDouble(config.rig.td_s) + "\n\n";
  s += "#rolling shutter parameters\n";
  const double readout_s = 1e-9 * double(config.camera.line_delay_ns) * double(calib.camera.height());
  s += "rolling_shutter: " + std::string(config.camera.line_delay_ns > 0 ? "1" : "0") + "\n";
  s += "rolling_shutter_tr: " + formatDouble(readout_s) + "\n\n";
  s += "#visualization parameters\nsave_image: 0\nvisualize_imu_forward: 0\nvisualize_camera_size: 0.4\n";
  return s;
}

}  // namespace palsim::sequence
