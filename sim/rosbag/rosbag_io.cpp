#include "sim/rosbag/rosbag_io.h"

#include <geometry_msgs/PoseStamped.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>

#include <cstdio>
#include <filesystem>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <stdexcept>

namespace palsim::rosbag_io {

namespace fs = std::filesystem;

namespace {

ros::Time rosTime(std::int64_t t_ns) {
  if (t_ns <= 0)
    throw std::runtime_error("ROS bags cannot hold stamps <= 0 (ros::TIME_MIN is 1 ns), got " + std::to_string(t_ns) +
                             " ns; start the trajectory later (e.g. start_time_s of a palvio_motion spec)");
  ros::Time t;
  t.fromNSec(std::uint64_t(t_ns));
  return t;
}

rosbag::compression::CompressionType compressionType(const std::string& path, const std::string& name) {
  if (name == "none") return rosbag::compression::Uncompressed;
  if (name == "lz4") return rosbag::compression::LZ4;
  if (name == "bz2") return rosbag::compression::BZ2;
  throw std::runtime_error(path + ": unknown bag compression '" + name + "' (expected none, lz4 or bz2)");
}

}  // namespace

void writeSequenceBag(const std::string& path, const Topics& topics, const std::string& compression,
                      const std::vector<ImuSample>& imu, const std::vector<Pose>& poses, double gyro_var,
                      double accel_var, const std::vector<Frame>& frames) {
  const std::string tmp = path + ".tmp";
  if (imu.size() != poses.size()) throw std::logic_error("writeSequenceBag: imu and poses differ in size");
  try {
    rosbag::Bag bag;
    bag.open(tmp, rosbag::bagmode::Write);
    bag.setCompression(compressionType(path, compression));
    std::size_t i = 0, f = 0;
    sensor_msgs::Image img;
    img.header.frame_id = "cam0";
    img.is_bigendian = 0;
    sensor_msgs::Imu m;
    m.header.frame_id = "imu0";
    m.orientation_covariance[0] = -1;  // no orientation estimate (REP 145)
    for (int k = 0; k < 3; ++k) {
      m.angular_velocity_covariance[4 * k] = gyro_var;
      m.linear_acceleration_covariance[4 * k] = accel_var;
    }
    geometry_msgs::PoseStamped pose;
    pose.header.frame_id = "world";
    std::uint32_t seq_img = 0, seq_imu = 0;
    // Merge the two clocks' streams in stamp order (images first on equal stamps).
    while (i < imu.size() || f < frames.size()) {
      const bool image_next = f < frames.size() && (i >= imu.size() || frames[f].t_ns <= imu[i].t_ns);
      if (image_next) {
        const cv::Mat px = cv::imread(frames[f].png_path, cv::IMREAD_UNCHANGED);
        if (px.empty() || (px.type() != CV_8UC1 && px.type() != CV_8UC3))
          throw std::runtime_error(frames[f].png_path + ": cannot read it as an 8-bit gray or colour PNG");
        img.header.seq = seq_img++;
        img.header.stamp = rosTime(frames[f].t_ns);
        img.height = std::uint32_t(px.rows);
        img.width = std::uint32_t(px.cols);
        img.encoding = px.channels() == 1 ? "mono8" : "bgr8";  // imread gives BGR, as bgr8 means
        img.step = std::uint32_t(px.cols * px.channels());
        img.data.assign(px.data, px.data + std::size_t(px.rows) * img.step);
        bag.write(topics.image, img.header.stamp, img);
        ++f;
        continue;
      }
      const ImuSample& s = imu[i];
      m.header.seq = seq_imu;
      m.header.stamp = rosTime(s.t_ns);
      m.angular_velocity.x = s.gyro_radps.x();
      m.angular_velocity.y = s.gyro_radps.y();
      m.angular_velocity.z = s.gyro_radps.z();
      m.linear_acceleration.x = s.accel_mps2.x();
      m.linear_acceleration.y = s.accel_mps2.y();
      m.linear_acceleration.z = s.accel_mps2.z();
      bag.write(topics.imu, m.header.stamp, m);
      const Pose& x = poses[i];
      pose.header.seq = seq_imu++;
      pose.header.stamp = m.header.stamp;
      pose.pose.position.x = x.p_world_body.x();
      pose.pose.position.y = x.p_world_body.y();
      pose.pose.position.z = x.p_world_body.z();
      pose.pose.orientation.w = x.q_world_body.w();
      pose.pose.orientation.x = x.q_world_body.x();
      pose.pose.orientation.y = x.q_world_body.y();
      pose.pose.orientation.z = x.q_world_body.z();
      bag.write(topics.groundtruth, pose.header.stamp, pose);
      ++i;
    }
    bag.close();  // writes the index
  } catch (const rosbag::BagException& e) {
    fs::remove(tmp);
    throw std::runtime_error(path + ": writing the bag failed: " + e.what());
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw std::runtime_error(path + ": cannot rename the finished bag into place: " + ec.message());
}

BagInfo readBagInfo(const std::string& path) {
  if (!fs::is_regular_file(path)) throw std::runtime_error(path + ": no such bag file");
  BagInfo info;
  info.path = path;
  info.bytes = fs::file_size(path);
  try {
    rosbag::Bag bag;
    bag.open(path, rosbag::bagmode::Read);
    info.version = std::uint32_t(bag.getMajorVersion() * 100 + bag.getMinorVersion());
    rosbag::View all(bag);
    info.messages = all.size();
    if (info.messages > 0) {
      info.start_s = all.getBeginTime().toSec();
      info.end_s = all.getEndTime().toSec();
    }
    std::map<std::string, std::string> types;
    for (const rosbag::ConnectionInfo* c : all.getConnections()) types[c->topic] = c->datatype;
    for (const auto& [topic, type] : types) {
      rosbag::View v(bag, rosbag::TopicQuery(topic));
      BagTopicInfo t;
      t.topic = topic;
      t.type = type;
      t.count = v.size();
      if (t.count > 0) {
        t.start_s = v.getBeginTime().toSec();
        t.end_s = v.getEndTime().toSec();
        if (t.count > 1 && t.end_s > t.start_s) t.rate_hz = double(t.count - 1) / (t.end_s - t.start_s);
      }
      info.topics.push_back(t);
    }
    bag.close();
  } catch (const rosbag::BagException& e) {
    throw std::runtime_error(path + ": not a readable ROS1 bag (truncated, unindexed or corrupt?): " + e.what());
  }
  return info;
}

std::string formatBagInfo(const BagInfo& b) {
  char line[512];
  std::string s;
  auto add = [&](const char* fmt, auto... args) {
    std::snprintf(line, sizeof line, fmt, args...);
    s += line;
  };
  add("path:        %s\n", b.path.c_str());
  add("version:     %u.%u\n", b.version / 100, b.version % 100);
  add("duration:    %.3f s\n", b.end_s - b.start_s);
  add("start:       %.9f\n", b.start_s);
  add("end:         %.9f\n", b.end_s);
  add("size:        %.1f MB\n", double(b.bytes) / 1e6);
  add("messages:    %llu\n", (unsigned long long)b.messages);
  std::size_t w = 0;
  for (const auto& t : b.topics) w = std::max(w, t.topic.size());
  for (std::size_t i = 0; i < b.topics.size(); ++i) {
    const BagTopicInfo& t = b.topics[i];
    add("%s %-*s %8llu msgs : %-26s %8.3f Hz\n", i == 0 ? "topics:     " : "            ", int(w), t.topic.c_str(),
        (unsigned long long)t.count, t.type.c_str(), t.rate_hz);
  }
  return s;
}

}  // namespace palsim::rosbag_io
