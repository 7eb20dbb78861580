// The text files of a sequence in the EuRoC / ASL layout (DESIGN.md §5), plus groundtruth.tum and
// the calibration in the formats VIO users read. Every file is written to a temporary name and
// renamed into place. Numbers are written as the shortest decimal that reads back to the same
// double, so the files are exact and byte-deterministic.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sim/io/calibration_io.h"
#include "sim/sequence/config.h"
#include "sim/sequence/imu_stream.h"

namespace palsim::sequence {

/// Writes `content` to path + ".tmp", then renames it to path. Throws std::runtime_error naming the path.
void writeFileAtomic(const std::string& path, const std::string& content);

/// Shortest round-trip decimal of v.
std::string formatDouble(double v);

/// mav0/imu0/data.csv and data_noise_free.csv (EuRoC columns: t_ns, gyro xyz [rad/s], accel xyz [m/s^2]).
std::string imuCsv(const SampleVector<imu::ImuMeasurement>& samples);
/// mav0/state_groundtruth_estimate0/data.csv: t_ns, p (m), q (w x y z), v (m/s), b_w (rad/s), b_a (m/s^2).
std::string groundTruthCsv(const ImuStream& stream);
/// groundtruth.tum: t [s] (exact to the ns) tx ty tz qx qy qz qw.
std::string groundTruthTum(const ImuStream& stream);
/// mav0/cam0/data.csv: #timestamp [ns],filename.
std::string cameraCsv(const std::vector<std::int64_t>& stamps_ns);
/// mav0/imu0/sensor.yaml: EuRoC's form (rate_hz, the four noise parameters, T_BS = identity).
std::string imuSensorYaml(const ImuConfig& imu);
/// mav0/cam0/sensor.yaml: EuRoC's form (T_BS = T_body_cam, rate_hz, resolution, camera_model,
/// intrinsics = the model's parameter vector in its documented order).
std::string cameraSensorYaml(const io::Calibration& calib, const SequenceConfig& config);

/// calib/: the calibration as camodocal yaml (cam0_camodocal.yaml), a complete LF-VIO / VINS-Mono
/// estimator config (lfvio_config.yaml, see lfvio_config.h; not for double sphere / EUCM), as Kalibr
/// camchain-imucam + imu yaml (kalibr_camchain_imucam.yaml, kalibr_imu.yaml) and, for Scaramuzza,
/// as OCamCalib calib_results.txt. Kalibr has no Scaramuzza model: its camchain then holds the
/// extrinsic, time shift, topic and resolution with camera_model "scaramuzza" and the camodocal
/// parameter vector (documented in the file), the camodocal file being the reference.
void writeCalibrationFolder(const std::string& dir, const io::Calibration& calib, const SequenceConfig& config);

}  // namespace palsim::sequence
