// The configuration of one generated sequence (`palsim generate CONFIG.yaml`): scene, calibration,
// rig, trajectory, IMU model, camera/render/sensor settings, rates and seeds.
//
// Loading is strict: every key is known (a misspelt key is an error naming the file and the key and
// listing the allowed ones), every value has the expected type and range. Relative paths are taken
// from the config file's folder. The resolved configuration (every default filled in, every seed
// explicit, the program version) is what `sequence.yaml` holds; loading that file again gives the
// same configuration, which is how `--resume` and `--frames` slices check that they continue the
// same sequence.
//
// Clocks (DESIGN.md §2): ground truth and IMU samples are on the IMU clock. Image k is stamped
// t_k = t_first + round(k * 1e9 / camera.rate_hz) on the camera clock, and shows the scene at the
// IMU-clock time t_k + td (rig.td_s), the middle of row 0's exposure.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>

#include "render/renderer.h"
#include "sim/imu/imu_model.h"
#include "trajectories/trajectory_spec.h"

namespace palsim::sequence {

/// Bad sequence configuration or output folder: names the file, the key and what was expected.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

constexpr const char* kBuiltinRoom = "builtin:palvio_room";
constexpr const char* kBuiltinPal = "builtin:pal";

struct SceneConfig {
  std::string path = kBuiltinRoom;  ///< builtin:palvio_room or a .gltf / .glb file
  std::uint64_t room_seed = 1;      ///< built-in room only
  int room_texture_size = 2048;     ///< built-in room only
};

struct RigConfig {
  /// Camera pose in the body (IMU) frame. Default: the PAL camera looking up (optical axis = body z),
  /// turned 180 degrees about z, 3 cm above the IMU.
  Eigen::Isometry3d T_body_cam = defaultBodyCam();
  double td_s = -0.008;  ///< t_imu_clock = t_image_stamp + td

  static Eigen::Isometry3d defaultBodyCam();
};

struct ImuConfig {
  double rate_hz = 200;
  double g_mps2 = 9.81007;  ///< PALVIO's local gravity
  std::uint64_t seed = 0;   ///< resolved from the master seed unless given
  imu::ImuNoiseOptions noise;
};

struct CameraConfig {
  double rate_hz = 30;
  int spp = 4;
  double exposure_s = 0;  ///< motion blur over this exposure time (0 = off)
  int blur_samples = 1;   ///< sub-frame poses averaged when exposure_s > 0
  std::int64_t line_delay_ns = 0;  ///< rolling shutter (0 = global shutter)
  double vignetting_k1 = 0, vignetting_k2 = 0;
  bool write_depth = true;  ///< mav0/cam0/depth/<t>.exr range maps
  std::uint64_t seed = 0;   ///< sensor noise and sub-pixel jitter; resolved from the master seed
  render::ShadingOptions shading;
  render::SensorOptions sensor;  ///< its seed field is ignored (camera.seed is used)
};

/// ROS topic names of the bag and of the LF-VIO config; PALVIO's by default.
struct RosTopics {
  std::string image = "/mindvision/mindvision/left/image_mono";
  std::string imu = "/mavros/imu/data";
  std::string groundtruth = "/palsim/groundtruth/pose";
};

/// `bag:` — a ROS1 bag DIR/<name>.bag next to the EuRoC folder (written when the sequence is complete).
struct BagConfig {
  bool enabled = false;
  std::string name;                  ///< file name without .bag; empty = the sequence name
  std::string compression = "none";  ///< none (rosbag's default), lz4 or bz2
  RosTopics topics;
};

struct SequenceConfig {
  std::string name = "palvio_sequence";
  std::uint64_t seed = 1;  ///< master seed: every seed not given explicitly is derived from it
  SceneConfig scene;
  std::string calibration = kBuiltinPal;  ///< builtin:pal or a calibration file (camodocal, Kalibr, OCamCalib)
  RigConfig rig;
  trajectories::TrajectorySpec trajectory;
  ImuConfig imu;
  CameraConfig camera;
  BagConfig bag;
  std::string program_version;  ///< written into sequence.yaml; not compared on resume

  /// Throws ConfigError naming the key ("camera.rate_hz: expected > 0, got -1").
  void validate() const;
};

/// Command-line overrides that need no YAML edit.
struct ConfigOverrides {
  std::optional<std::string> trajectory_file;  ///< replay an EuRoC ground-truth csv or TUM file
  std::optional<double> duration_s;
  std::optional<std::uint64_t> seed;           ///< the master seed (and the trajectory's)
  bool bag = false;                            ///< --bag: also write the ROS1 bag
};

/// Reads and resolves a config file (strict; see above). `data_dir` is where built-in resources
/// live (config/calib, trajectories/specs). Throws ConfigError.
SequenceConfig loadSequenceConfig(const std::string& path, const std::string& data_dir,
                                  const ConfigOverrides& overrides = {});

/// The resolved config as YAML text (sequence.yaml). Deterministic.
std::string configToYaml(const SequenceConfig& config);

/// The calibration file the config names (builtin:pal resolved against data_dir).
std::string calibrationPath(const SequenceConfig& config, const std::string& data_dir);

}  // namespace palsim::sequence
