// ROS1 bags of a sequence, written and inspected with the real rosbag library (Debian's
// librosbag-storage-dev; no roscore, no ROS install tree). Only rosbag_io.cpp includes ROS headers,
// and it is built as C++17: ROS1's generated message headers use std::allocator<void>::rebind, which
// C++20 removed. So this header holds only Eigen and standard types.
//
// A sequence bag holds, in time order (header stamps = bag times, exact to the nanosecond):
//  - images: sensor_msgs/Image, mono8 (bgr8 for RGB sequences), camera clock, frame_id "cam0";
//  - IMU: sensor_msgs/Imu at the IMU rate, IMU clock, frame_id "imu0", orientation_covariance[0] = -1
//    (no orientation estimate), the noise densities on the covariance diagonals;
//  - ground truth: geometry_msgs/PoseStamped T_world_body at the IMU rate, frame_id "world".
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <vector>

namespace palsim::rosbag_io {

struct Topics {
  std::string image, imu, groundtruth;
};

struct Frame {
  std::int64_t t_ns = 0;  ///< camera clock
  std::string png_path;   ///< decoded and stored raw in the image message
};

struct ImuSample {
  std::int64_t t_ns = 0;  ///< IMU clock
  Eigen::Vector3d gyro_radps = Eigen::Vector3d::Zero(), accel_mps2 = Eigen::Vector3d::Zero();
};

struct Pose {
  std::int64_t t_ns = 0;
  Eigen::Quaterniond q_world_body = Eigen::Quaterniond::Identity();
  Eigen::Vector3d p_world_body = Eigen::Vector3d::Zero();
};

/// Writes `path` (through path + ".tmp", renamed when the bag and its index are complete): frames,
/// imu and poses merged in stamp order (poses[i] at imu[i].t_ns, same sizes). gyro_var / accel_var:
/// per-sample noise variances for the IMU messages' covariance diagonals. compression: "none", "lz4"
/// or "bz2". Throws std::runtime_error naming the file.
void writeSequenceBag(const std::string& path, const Topics& topics, const std::string& compression,
                      const std::vector<ImuSample>& imu, const std::vector<Pose>& poses, double gyro_var,
                      double accel_var, const std::vector<Frame>& frames);

struct BagTopicInfo {
  std::string topic, type;
  std::uint64_t count = 0;
  double start_s = 0, end_s = 0;
  double rate_hz = 0;  ///< (count - 1) / (end - start)
};

struct BagInfo {
  std::string path;
  std::uint64_t bytes = 0;
  std::uint32_t version = 0;  ///< 200 for format 2.0
  double start_s = 0, end_s = 0;
  std::uint64_t messages = 0;
  std::vector<BagTopicInfo> topics;
};

/// Opens the bag read-only and summarizes it. A missing, truncated (unindexed) or corrupt bag is a
/// std::runtime_error naming the file and what is wrong.
BagInfo readBagInfo(const std::string& path);

/// `rosbag info`-like text.
std::string formatBagInfo(const BagInfo& info);

}  // namespace palsim::rosbag_io
