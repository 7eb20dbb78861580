// Reading a sequence folder in the EuRoC / ASL layout back: the camera's image list, the IMU
// stream and the calibration. One reader for the VIO (which runs on real folders too) and for
// eval (which adds palsim's ground truth on top); it knows nothing of how a sequence was made.
//
// Layout read (DESIGN.md §5), as palsim writes it, as EuRoC ships it and as TUM-VI's "euroc/dso"
// export (dataset-room1_512_16/) ships it:
//   DIR/mav0/cam0/data.csv     "#timestamp [ns],filename", one image per line, stamps strictly
//                              increasing; filenames relative to DIR/mav0/cam0/data/ (8-bit PNGs from
//                              palsim and EuRoC, 16-bit from TUM-VI's *_16: the VIO's image reader
//                              takes the high byte). Only cam0: TUM-VI's cam1 is not read.
//   DIR/mav0/cam0/sensor.yaml  T_BS (body_T_cam, row-major 4x4 under T_BS.data), optional; and
//                              EuRoC's camera block (see the camera below), optional
//   DIR/mav0/imu0/data.csv     "#timestamp [ns],w_x,w_y,w_z [rad/s],a_x,a_y,a_z [m/s^2]" (EuRoC's
//                              and TUM-VI's columns)
//   DIR/calib/                 palsim's calibration files, tried in this order:
//                              cam0_camodocal.yaml (its LF-VIO mask keys set the band),
//                              lfvio_config.yaml, kalibr_camchain_imucam.yaml
//   DIR/dso/camchain.yaml      TUM-VI's Kalibr camchain (cam0 read), when calib/ has none of those
// Not read here: ground truth (state_groundtruth_estimate0, TUM-VI's mocap0) and imu0/sensor.yaml
// (the VIO tool reads its noise keys).
//
// The camera, the first that exists: calib_path (readCalibration(); DIR/calib/ and DIR/dso/ are then
// not read); DIR/calib/ in the order above; DIR/dso/camchain.yaml; the camera block of
// DIR/mav0/cam0/sensor.yaml (readEurocSensorYaml(): camera_model pinhole with distortion_model
// radtan / radial-tangential [k1, k2, p1, p2] -> the pinhole-radtan model, with equidistant
// [k1..k4] -> Kannala-Brandt; intrinsics [fu, fv, cu, cv], resolution [w, h]; the table, band and
// checks of a Kalibr camchain's camera). calibration_path names the file it came from; none of them:
// no calibration. A sensor.yaml with neither camera_model nor intrinsics (only T_BS) names no
// camera; an incomplete or unsupported camera block is a CalibrationError naming the file and key,
// raised only when it would be the camera (palsim's own sensor.yaml names palsim's model and is
// never read as one: palsim folders have calib/).
//
// CSV files: a UTF-8 BOM, CRLF line ends, blank lines and lines starting with '#' (the header) are
// accepted, and spaces or tabs around the fields (EuRoC's own files have them after commas).
//
// Time stamps are int64 nanoseconds read from the decimal text, never through a double. IMU
// sample order: t_ns strictly increasing. The camera-IMU offset td (t_imu = t_image + td) comes from
// calib/kalibr_camchain_imucam.yaml or dso/camchain.yaml (timeshift_cam_imu) or
// calib/lfvio_config.yaml (td) when present, else 0 (TUM-VI's camchain has none: its camera and IMU
// are synchronized in hardware).
//
// Extrinsic and td: every source present is read; the first in this order gives the value, and
// every other one must agree with it (else EurocError naming both files):
//   T_body_cam: mav0/cam0/sensor.yaml T_BS; Kalibr cam0.T_cam_imu inverted (R^T, -R^T t; of
//               calib/'s or dso/'s camchain);
//               LF-VIO / VINS extrinsicRotation + extrinsicTranslation (imu^R_cam, imu^p_cam;
//               ignored when estimate_extrinsic is 2, VINS's "no prior"); else identity.
//               Agreement: every entry within 1e-6. Each source must be a rigid transform (last
//               row [0 0 0 1] and R^T R = I within 1e-6, det R > 0).
//   td:         Kalibr cam0.timeshift_cam_imu (Kalibr: t_imu = t_cam + shift, the same sign as td);
//               LF-VIO / VINS td (t_imu = t_image + td); else 0. Agreement: within 0.5 ns.
// The calibration files searched are those of DIR/calib/ (else DIR/dso/camchain.yaml), or only
// `calib_path` when one is given
// (a Kalibr camchain then gives T_cam_imu and timeshift_cam_imu, an LF-VIO / VINS config its
// extrinsics and td). palsim's cam0/sensor.yaml time_offset_s is not read (it repeats td).
// palsim's camchain of a Scaramuzza lens has no Kalibr camera model (camera_model: scaramuzza):
// given as calib_path it is a CalibrationError; cam0_camodocal.yaml is that lens's reference.
// A real EuRoC folder (no calib/, no dso/) reads with its sensor.yaml's camera and T_BS and td = 0;
// a TUM-VI folder with dso/camchain.yaml's camera, T_body_cam from T_BS and T_cam_imu (which must
// agree) and td = 0.
//
// Every error is a EurocError "FILE: line N: what was expected" (or "FILE: key 'k': ..."), for a
// missing file, a wrong column count, a field that is not an integer or a finite number, a stamp
// that does not increase, or an image file named in data.csv that does not exist. Errors inside a
// calibration file read as a camera (readCalibration() and friends) propagate as the
// CalibrationError of calibration_io.h, which names the file too; both are std::runtime_error.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "sim/io/calibration_io.h"

namespace palsim::io {

class EurocError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One camera frame: its stamp on the camera clock and the image file's full path.
struct EurocImage {
  std::int64_t t_ns = 0;
  std::string path;
};

/// One IMU sample (EuRoC columns): body angular velocity and specific force, body axes.
struct ImuSample {
  std::int64_t t_ns = 0;
  Eigen::Vector3d gyro_radps = Eigen::Vector3d::Zero();
  Eigen::Vector3d accel_mps2 = Eigen::Vector3d::Zero();
};

struct EurocSequence {
  std::string root;                        ///< DIR as given
  std::vector<EurocImage> images;          ///< mav0/cam0/data.csv, in file order (= stamp order)
  std::vector<ImuSample> imu;              ///< mav0/imu0/data.csv; empty when that file is absent
  /// calib_path, DIR/calib/, DIR/dso/camchain.yaml or cam0/sensor.yaml (see above); empty when none
  std::optional<Calibration> calibration;
  std::string calibration_path;            ///< the file it came from
  /// body_T_cam: cam0/sensor.yaml's T_BS, else Kalibr's T_cam_imu inverted, else LF-VIO's
  /// extrinsics, else identity (all present must agree, see the top of this file).
  Eigen::Matrix4d T_body_cam = Eigen::Matrix4d::Identity();
  double td_s = 0;  ///< t_imu = t_image + td
  /// Where T_body_cam and td came from, "FILE (key)"; empty when defaulted (identity, 0). For tools
  /// that echo the configuration they ran with.
  std::string T_body_cam_source;
  std::string td_source;
};

struct EurocReadOptions {
  bool read_imu = true;           ///< false: skip mav0/imu0/data.csv
  bool check_image_files = true;  ///< every file named in cam0/data.csv must exist
  /// false: a folder without mav0/cam0/data.csv reads with no images (`palsim generate --imu-only`
  /// writes none); true: that file missing is an EurocError.
  bool require_images = true;
};

/// Reads DIR (see the top of this file). The calibration may be given instead of searched for:
/// `calib_path` non-empty reads that file with readCalibration() and ignores DIR/calib/, DIR/dso/ and
/// sensor.yaml's camera block (not its T_BS).
EurocSequence readEurocSequence(const std::string& dir, const EurocReadOptions& options = {},
                                const std::string& calib_path = "");

/// A sequence of a calibration file alone, for streams that come from elsewhere (a ROS bag): the
/// calibration, T_body_cam and td read from calib_path exactly as readEurocSequence(dir, options,
/// calib_path) reads them (a folder's mav0/cam0/sensor.yaml aside); no images, no IMU; root =
/// calib_path.
EurocSequence readCalibrationAsSequence(const std::string& calib_path);

/// mav0/cam0/data.csv alone (image_dir = the folder the filenames are relative to).
std::vector<EurocImage> readEurocImageList(const std::string& csv_path, const std::string& image_dir,
                                           bool check_files = true);
/// mav0/imu0/data.csv alone.
std::vector<ImuSample> readEurocImu(const std::string& csv_path);

}  // namespace palsim::io
