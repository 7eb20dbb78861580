// Calibration files in, calibration files out: the three formats a PAL / fisheye user brings.
//
//  - camodocal yaml (OpenCV FileStorage "%YAML:1.0"), as written by camodocal and read by VINS-Mono
//    and LF-VIO: SCARAMUZZA, MEI, KANNALA_BRANDT, PINHOLE. A whole VINS / LF-VIO estimator config
//    reads too (extra top-level keys are ignored). LF-VIO's annular mask keys (center_x, center_y,
//    min_r, max_r) set the valid band.
//  - Kalibr camchain yaml: omni+radtan / omni+none (MEI), pinhole+radtan / pinhole+none (PINHOLE),
//    pinhole+equidistant (KANNALA_BRANDT), ds+none (double sphere), eucm+none (EUCM); the same
//    camera block in a EuRoC / TUM-VI cam0/sensor.yaml (readEurocSensorYaml).
//  - OCamCalib calib_results.txt (Scaramuzza's toolbox). Its convention differs from camodocal's:
//    the centre is (row, column), the sensor axes are swapped and the affine matrix acts on the
//    other axis. The reader and writer convert exactly (derivation in ocamcalib_txt.cpp):
//      camodocal ac = 1/c, ad = e/c, ae = d/c, cx = yc (column), cy = xc (row),
//      poly g_i = a_i c^(1-i), inverse poly inv'_i = c inv_i;
//    copying c, d, e across instead is off by ~0.04 px at the rim of a real PAL.
//
// Every reader validates what it read (image size > 0, focal lengths > 0, Scaramuzza a0 < 0 and an
// invertible affine matrix, MEI xi >= 0, DS / EUCM alpha in [0, 1], EUCM beta > 0, finite numbers)
// and throws CalibrationError naming the file, the key (or line) and what was expected. Every
// writer writes `path + ".tmp"` and renames it over `path`, so an interrupted write never leaves a
// file that looks complete; doubles are written as the shortest digits that read back to the same
// double (std::to_chars), so write -> read is
// bit-exact wherever the format needs no conversion.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <stdexcept>
#include <string>

#include "sim/camera/camera.h"

namespace palsim::io {

/// LF-VIO's annular mask: the valid pixels lie between two circles around (center_x, center_y).
/// All in pixels (OpenCV convention: u = center_x along columns, v = center_y along rows).
struct AnnularMask {
  double center_x = 0, center_y = 0, min_r = 0, max_r = 0;
};

struct Calibration {
  camera::Camera camera;
  std::string camera_name;                   ///< camodocal camera_name / Kalibr cam key, may be empty
  std::optional<AnnularMask> mask;           ///< set when the file has LF-VIO's mask keys
  std::optional<Eigen::Matrix4d> T_cam_imu;  ///< Kalibr's T_cam_imu (IMU frame -> camera frame)
  std::string rostopic;                      ///< Kalibr's rostopic when present
};

/// Bad input (or a calibration a format cannot hold). The message names the file, the key (or
/// line) and what was expected.
class CalibrationError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class CalibrationFormat { kCamodocalYaml, kKalibrYaml, kOcamCalibTxt };

/// "camodocal_yaml", "kalibr_yaml", "ocamcalib_txt".
std::string formatName(CalibrationFormat format);

/// By content, not by file name: a YAML file with a top-level model_type is camodocal (normally
/// it starts with "%YAML"); a YAML mapping with a camN key holding camera_model is Kalibr; a file
/// that parses as OCamCalib calib_results.txt is OCamCalib. Anything else is a CalibrationError.
CalibrationFormat detectFormat(const std::string& path);

/// detectFormat + the matching reader.
Calibration readCalibration(const std::string& path);

/// camodocal / VINS-Mono / LF-VIO yaml. A missing %YAML header is tolerated.
Calibration readCamodocalYaml(const std::string& path);
/// One camera of a Kalibr camchain; camera_name is set to cam_key.
Calibration readKalibrYaml(const std::string& path, const std::string& cam_key = "cam0");
/// The camera of a EuRoC / ASL cam0/sensor.yaml: Kalibr's camera block at the top level
/// (camera_model, intrinsics, distortion_model, resolution) with the coefficients under
/// distortion_coefficients, as EuRoC and TUM-VI write it; the same models, parameter order and
/// band as readKalibrYaml (radtan may be spelled radial-tangential, EuRoC's name). Empty when the
/// file names no camera (neither camera_model nor intrinsics, e.g. only T_BS); a camera that is
/// incomplete or unsupported is a CalibrationError naming the file and the key. camera_name is
/// "cam0"; T_BS is not read here (the EuRoC reader takes it as T_body_cam).
std::optional<Calibration> readEurocSensorYaml(const std::string& path);
/// IMU noise in Kalibr's continuous-time units, from a Kalibr imu yaml or EuRoC's imu0/sensor.yaml.
struct ImuNoiseYaml {
  double accelerometer_noise_density = 0;  ///< m / s^2 / sqrt(Hz)
  double accelerometer_random_walk = 0;    ///< m / s^3 / sqrt(Hz)
  double gyroscope_noise_density = 0;      ///< rad / s / sqrt(Hz)
  double gyroscope_random_walk = 0;        ///< rad / s^2 / sqrt(Hz)
  std::string rostopic;                    ///< Kalibr's IMU topic; empty when absent
  std::optional<double> update_rate_hz;    ///< Kalibr's update_rate (> 0) when present
  std::string key_prefix;                  ///< "imu0." for the nested form, "" for the flat one
};

/// A Kalibr imu yaml in either form: the keys accelerometer_noise_density, accelerometer_random_walk,
/// gyroscope_noise_density, gyroscope_random_walk, rostopic, update_rate at the top level (the
/// imu.yaml given to Kalibr, TUM-VI's dso/imu_config.yaml), or under imu0: (what
/// kalibr_calibrate_imu_camera writes, OpenVINS's kalibr_imu_chain.yaml; other keys there such as
/// T_i_b, model, time_offset are ignored). The same keys of EuRoC's mav0/imu0/sensor.yaml read
/// through it too. A "%YAML:1.0" first line is accepted. CalibrationError naming the file and the
/// key for a missing noise key (when require_noise; otherwise the result is empty), a value that is
/// not a finite number >= 0, an update_rate that is not > 0, a rostopic that is not a string.
std::optional<ImuNoiseYaml> readImuNoiseYaml(const std::string& path, bool require_noise = true);

/// OCamCalib calib_results.txt, converted to the camodocal convention of ScaramuzzaCamera.
Calibration readOcamCalibTxt(const std::string& path);

/// Writes model_type, camera_name, image size, the model's parameters and, if calib.mask is set,
/// the mask keys. Double sphere and EUCM have no camodocal model type: CalibrationError. The band is
/// carried only through the mask. A Scaramuzza polynomial is written as p0..p4 (shorter ones padded
/// with zeros, longer ones are a CalibrationError), the inverse polynomial as p0..p19.
void writeCamodocalYaml(const Calibration& calib, const std::string& path);
/// The text writeCamodocalYaml writes ("%YAML:1.0" first); `path` only names the file in errors.
std::string camodocalYamlText(const Calibration& calib, const std::string& path);
/// Writes one camera (cam_key) with rostopic and T_cam_imu when set. Scaramuzza has no Kalibr
/// model: CalibrationError. Kalibr files carry no band.
void writeKalibrYaml(const Calibration& calib, const std::string& path, const std::string& cam_key = "cam0");
/// Scaramuzza only (CalibrationError otherwise); requires affine c > 0 (c = 1 / ac).
void writeOcamCalibTxt(const Calibration& calib, const std::string& path);
/// Dispatches on format. For Kalibr the cam key is calib.camera_name when it looks like one
/// ("cam" + digits), else "cam0".
void writeCalibration(const Calibration& calib, const std::string& path, CalibrationFormat format);

/// Sets the camera's band from an annular mask so that every band-valid pixel lies inside the
/// annulus: theta_min = the LARGEST angle from the axis on the inner circle (centre + min_r, 3600
/// azimuths, lifted with the model's math regardless of the current band), theta_max = the SMALLEST
/// on the outer circle (points of the outer circle outside the model domain are skipped; if none is
/// inside, theta_max = the model's limit). Throws CalibrationError for a mask with min_r < 0,
/// max_r <= min_r, non-finite values, an inner circle leaving the model domain or an empty band.
void applyAnnularMask(camera::Camera* camera, const AnnularMask& mask);

/// 8-bit gray PNG (255 = valid), written through path + ".tmp" like the calibration writers.
void writeMaskPng(const camera::MaskImage& mask, const std::string& path);

}  // namespace palsim::io
