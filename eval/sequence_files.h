// The plain ground-truth files of a sequence folder, read without rebuilding its continuous
// trajectory (that is SequenceTruth's job): which folder a ground-truth path belongs to, the
// folder's camera-IMU offset td, and the full EuRoC state file (pose, velocity, biases) with
// interpolation between its samples, and the camera-IMU extrinsic it was made with. For scores that
// need the state at the estimator's instants (eval-vio), the clock offset (`palsim eval --est-clock
// camera`) or the true calibration an online-calibrating estimator converges to.
//
// Frames and clocks (DESIGN.md §2): states are T_world_body, v_world, and the IMU's true biases,
// stamped on the IMU clock. td means t_imu = t_image + td.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace palsim::eval {

/// The sequence folder a ground-truth path belongs to: the path itself when it is a folder; the
/// folder holding a file when that folder has a sequence.yaml or a calib/ (e.g. SEQ/groundtruth.tum);
/// SEQ for SEQ/mav0/state_groundtruth_estimate0/data.csv. std::nullopt otherwise.
std::optional<std::string> sequenceFolderOf(const std::string& gt_path);

/// A camera-IMU time offset and where it came from.
struct SequenceTd {
  double td_s = 0;     ///< t_imu = t_image + td
  std::string source;  ///< "FILE (key)"
};

/// td of a sequence folder: rig.td_s of DIR/sequence.yaml (palsim's resolved config; a missing key
/// takes the config's default, as palsim generate would), else the calibration's (Kalibr
/// timeshift_cam_imu or LF-VIO td, through io::readEurocSequence); std::nullopt when the folder
/// states none (a EuRoC folder without calib/). EvalError naming the file for one that is unreadable.
std::optional<SequenceTd> sequenceTd(const std::string& seq_dir);

/// A camera-IMU extrinsic and where it came from.
struct SequenceTBodyCam {
  Eigen::Isometry3d T_body_cam = Eigen::Isometry3d::Identity();  ///< p_body = T_body_cam * p_cam
  std::string source;                                            ///< "FILE (key)"
};

/// T_body_cam of a sequence folder: rig.T_body_cam of DIR/sequence.yaml (16 numbers row-major or 4
/// rows of 4, a rigid transform; its rotation re-orthonormalized as palsim generate does) when the
/// key is there, else the calibration's as io::readEurocSequence finds it (mav0/cam0/sensor.yaml
/// T_BS, Kalibr T_cam_imu inverted, LF-VIO / VINS extrinsics); std::nullopt when no file states one
/// (readEurocSequence's identity default is not a statement). EvalError naming the file and key for
/// one that is unreadable or not rigid.
std::optional<SequenceTBodyCam> sequenceTBodyCam(const std::string& seq_dir);

/// One row of mav0/state_groundtruth_estimate0/data.csv.
struct GroundTruthState {
  std::int64_t t_ns = 0;                                   ///< IMU clock
  Eigen::Vector3d p_world_body = Eigen::Vector3d::Zero();  ///< m
  Eigen::Quaterniond q_world_body = Eigen::Quaterniond::Identity();
  Eigen::Vector3d v_world = Eigen::Vector3d::Zero();  ///< m/s
  Eigen::Vector3d b_g = Eigen::Vector3d::Zero();      ///< gyro bias, rad/s
  Eigen::Vector3d b_a = Eigen::Vector3d::Zero();      ///< accelerometer bias, m/s^2
};

/// Reads the EuRoC state csv: "t[ns], p xyz, q w x y z, v xyz, b_w xyz, b_a xyz" (17 columns, EuRoC
/// quaternion order w x y z; '#' header optional). EvalError "FILE: line N: ..." for a wrong
/// column count, a field that is not a number, a quaternion whose norm is not 1 within 1e-2 (then
/// normalised), a stamp that does not increase, or a file without rows.
std::vector<GroundTruthState> readGroundTruthStates(const std::string& path);

/// The state at t_ns, interpolated between the two samples around it (positions, velocities and
/// biases linearly, the orientation by slerp); exact at a sample's stamp. std::nullopt outside
/// [first, last] stamp. `states` sorted by t_ns (as read).
std::optional<GroundTruthState> interpolateState(const std::vector<GroundTruthState>& states,
                                                 std::int64_t t_ns);

}  // namespace palsim::eval
