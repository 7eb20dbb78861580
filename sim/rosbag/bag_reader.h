// Reading a ROS1 bag's camera and IMU streams back (Debian's librosbag-storage-dev, as the writer of
// rosbag_io.h), to feed a real recording (or palsim's own bag) to the VIO. Only bag_reader.cpp
// includes ROS headers (C++17, see rosbag_io.h); this header holds standard, Eigen and OpenCV core
// types only, so C++20 code includes it.
//
// Time base: every stamp is a message's header stamp (std_msgs/Header, ns since the epoch of the
// recording's clock), never the bag's record time, which is when the recorder received the message.
// The two differ by transport delays and need not be in the same order; the streams here are sorted
// by header stamp (stable), so a bag whose messages were recorded out of stamp order reads the same
// as one recorded in order.
//
// Errors are a BagError whose message starts with the bag's path: a missing file, a file that is not
// a ROS1 bag, a truncated (unindexed) or corrupt one, a topic with no messages (the message lists the
// bag's topics with type and count), a topic of the wrong type, a header stamp of 0, two messages of
// one topic with the same header stamp, and an image that cannot be decoded to 8-bit gray.
// A bag cut at any byte is a BagError. Not guarded: a bag whose index is intact but whose chunk bytes
// are damaged can crash inside rosbag_storage, which does not bounds-check the records of a chunk
// (and the format has no checksums, so damaged pixels of an uncompressed bag read as pixels).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "sim/rosbag/rosbag_io.h"

namespace palsim::rosbag_io {

class BagError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A bag's camera stream (sensor_msgs/Image) and IMU stream (sensor_msgs/Imu), each in header-stamp
/// order. The IMU samples are read in full when the bag is opened; of the images only the stamps
/// (each image's header, not its pixels), so opening costs a read (and, for lz4/bz2 bags, a
/// decompression) of the bag but not a copy of every image; image(k) reads image k when asked.
///
/// image() may be called from any thread; calls are serialized on the bag (rosbag::Bag reads through
/// shared buffers), decoding happens outside that lock.
class SequenceBagReader {
 public:
  /// Opens `path` read-only and indexes `image_topic` (sensor_msgs/Image) and `imu_topic`
  /// (sensor_msgs/Imu). BagError (see the file comment) when either cannot be read as such.
  SequenceBagReader(const std::string& path, const std::string& image_topic, const std::string& imu_topic);
  ~SequenceBagReader();
  SequenceBagReader(SequenceBagReader&&) noexcept;
  SequenceBagReader& operator=(SequenceBagReader&&) noexcept;

  const std::string& path() const;
  const std::string& imageTopic() const;
  const std::string& imuTopic() const;

  /// IMU samples in stamp order, t_ns strictly increasing (IMU clock): gyro_radps =
  /// angular_velocity (rad/s), accel_mps2 = linear_acceleration (m/s^2), both in the IMU message's
  /// frame, copied bit for bit. The messages' covariances and orientation are not read.
  const std::vector<ImuSample>& imu() const;

  /// Header stamps of the images in ns (camera clock), strictly increasing; image k has stamp
  /// imageStamps()[k].
  const std::vector<std::int64_t>& imageStamps() const;

  /// Image k (0 <= k < imageStamps().size(), else a bug: abort naming the index), decoded to an 8-bit
  /// single-channel cv::Mat (CV_8UC1, height x width, continuous) that owns its data. Encodings:
  /// mono8 and 8UC1 are copied as they are; bgr8, rgb8, bgra8 and rgba8 become gray through
  /// cv::cvtColor (0.299 R + 0.587 G + 0.114 B, rounded). `step` (bytes per row, >= width * channels)
  /// is honoured, so padded rows read right; data beyond step * height is ignored. Any other encoding
  /// (mono16, 16UC1, 32FC1, bayer_*, yuv422, ...), an empty image, step < width * channels or data
  /// shorter than step * height: BagError naming the file, the topic, k and its stamp, and what was
  /// found against what was expected.
  cv::Mat image(std::size_t k) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The topics of `ros_type` (e.g. "sensor_msgs/Image") in the bag at `path`, sorted by name, each
/// once; empty when there are none (for choosing a default when the user names no topic). BagError
/// naming the file when it cannot be read as a bag.
std::vector<std::string> topicsOfType(const std::string& path, const std::string& ros_type);

}  // namespace palsim::rosbag_io
