#include "sim/rosbag/bag_reader.h"

#include <rosbag/bag.h>
#include <rosbag/exceptions.h>
#include <rosbag/view.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>
#include <std_msgs/Header.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <new>
#include <opencv2/imgproc.hpp>
#include <set>
#include <utility>

namespace palsim::rosbag_io {
namespace {

/// The front of a sensor_msgs/Image on the wire: its std_msgs/Header, nothing after it. Instantiated
/// for every image when the bag is opened, to learn the header stamps without copying the pixels
/// (the rest of the serialized message is left unread). The connection's type and MD5 are checked
/// against sensor_msgs/Image before this is used; "*" makes rosbag accept it for that connection.
struct ImageHeaderOnly {
  std_msgs::Header header;
};

}  // namespace
}  // namespace palsim::rosbag_io

namespace ros {
namespace message_traits {
template <>
struct MD5Sum<palsim::rosbag_io::ImageHeaderOnly> {
  static const char* value() { return "*"; }
  static const char* value(const palsim::rosbag_io::ImageHeaderOnly&) { return value(); }
};
template <>
struct DataType<palsim::rosbag_io::ImageHeaderOnly> {
  static const char* value() { return "sensor_msgs/Image"; }
  static const char* value(const palsim::rosbag_io::ImageHeaderOnly&) { return value(); }
};
}  // namespace message_traits
namespace serialization {
template <>
struct Serializer<palsim::rosbag_io::ImageHeaderOnly> {
  template <typename Stream>
  static void read(Stream& stream, palsim::rosbag_io::ImageHeaderOnly& m) {
    stream.next(m.header);  // sensor_msgs/Image starts with its Header
  }
};
}  // namespace serialization
}  // namespace ros

namespace palsim::rosbag_io {

namespace fs = std::filesystem;

namespace {

constexpr const char* kImageType = "sensor_msgs/Image";
constexpr const char* kImuType = "sensor_msgs/Imu";

/// Turns the exception being handled into a BagError "PATH: DOING: what is wrong". Call only from a
/// catch block.
[[noreturn]] void rethrowAsBagError(const std::string& path, const std::string& doing) {
  const std::string at = path + ": " + doing + ": ";
  try {
    throw;
  } catch (const BagError&) {
    throw;
  } catch (const rosbag::BagUnindexedException&) {
    throw BagError(at +
                   "the bag has no index (truncated, or its recording was interrupted; "
                   "`rosbag reindex` rebuilds the index of what is left)");
  } catch (const rosbag::BagFormatException& e) {
    throw BagError(at + "not a ROS1 bag, or truncated or corrupt: " + e.what());
  } catch (const rosbag::BagIOException& e) {
    throw BagError(at + "cannot read it (truncated or corrupt?): " + e.what());
  } catch (const ros::Exception& e) {  // rosbag::BagException, ros::serialization::StreamOverrunException
    throw BagError(at + "truncated or corrupt: " + e.what());
  } catch (const std::bad_alloc&) {
    throw BagError(at + "corrupt: a record asks for more memory than there is");
  } catch (const std::exception& e) {
    throw BagError(at + e.what());
  }
}

void openBag(const std::string& path, rosbag::Bag& bag) {
  if (!fs::exists(path)) throw BagError(path + ": no such bag file");
  if (!fs::is_regular_file(path)) throw BagError(path + ": not a regular file (a ROS1 bag is one file)");
  try {
    bag.open(path, rosbag::bagmode::Read);
  } catch (...) {
    // rosbag's messages ("Error reading version line", "wanted 4 bytes, read 0 bytes") do not say
    // which case it is; the version line tells a non-bag from a damaged bag.
    const std::string magic = "#ROSBAG V";
    std::string head(magic.size(), '\0');
    std::ifstream in(path, std::ios::binary);
    in.read(head.data(), std::streamsize(head.size()));
    head.resize(std::size_t(in.gcount()));
    const std::string size = std::to_string(fs::file_size(path)) + " bytes";
    if (head.size() < magic.size() && magic.compare(0, head.size(), head) == 0)
      throw BagError(path + ": truncated to " + size +
                     " (a ROS1 bag starts with the '#ROSBAG V2.0' version line)");
    if (head != magic)
      throw BagError(path + ": not a ROS1 bag (it does not start with the '#ROSBAG V2.0' version line)");
    rethrowAsBagError(path, "opening the bag (" + size + ")");
  }
}

/// "  /topic  type  N msgs" for every topic of the bag, for an error about a topic name.
std::string topicTable(rosbag::Bag& bag) {
  std::map<std::string, std::string> types;  // topic -> its types, ", "-separated (one, normally)
  rosbag::View all(bag);
  for (const rosbag::ConnectionInfo* c : all.getConnections()) {
    std::string& t = types[c->topic];
    if ((", " + t + ", ").find(", " + c->datatype + ", ") == std::string::npos)
      t += (t.empty() ? "" : ", ") + c->datatype;
  }
  if (types.empty()) return "the bag has no topics";
  std::size_t w_topic = 0, w_type = 0;
  for (const auto& [topic, type] : types) {
    w_topic = std::max(w_topic, topic.size());
    w_type = std::max(w_type, type.size());
  }
  std::string s = "the bag's topics are:";
  for (const auto& [topic, type] : types) {
    const unsigned n = rosbag::View(bag, rosbag::TopicQuery(topic)).size();
    s += "\n  " + topic + std::string(w_topic - topic.size() + 2, ' ') + type +
         std::string(w_type - type.size() + 2, ' ') + std::to_string(n) + (n == 1 ? " msg" : " msgs");
  }
  return s;
}

/// Checks that `topic` has messages and that each of its connections carries `type` with the MD5 of
/// the message definition compiled in here.
void checkTopic(const std::string& path, rosbag::Bag& bag, const std::string& what, const std::string& topic,
                const std::string& type, const std::string& md5) {
  rosbag::View view(bag, rosbag::TopicQuery(topic));
  if (view.size() == 0)
    throw BagError(path + ": no messages on the " + what + " topic '" + topic + "'; " + topicTable(bag));
  for (const rosbag::ConnectionInfo* c : view.getConnections()) {
    if (c->datatype != type)
      throw BagError(path + ": the " + what + " topic '" + topic + "' has type " + c->datatype +
                     ", expected " + type + "; " + topicTable(bag));
    if (c->md5sum != md5)
      throw BagError(path + ": the " + what + " topic '" + topic + "' is a " + type +
                     " of another definition (MD5 " + c->md5sum + ", expected " + md5 + ")");
  }
}

std::int64_t stampNs(const ros::Time& t) { return std::int64_t(t.toNSec()); }

/// Order of the messages by header stamp (stable: bag order on ties), after checking that no stamp is
/// 0 and no two are equal. stamps[i] belongs to bag message i.
std::vector<std::size_t> stampOrder(const std::string& path, const std::string& what,
                                    const std::string& topic, const std::vector<std::int64_t>& stamps) {
  std::vector<std::size_t> order(stamps.size());
  for (std::size_t i = 0; i < order.size(); ++i) {
    if (stamps[i] == 0)
      throw BagError(path + ": " + what + " topic '" + topic + "', message " + std::to_string(i) +
                     " (bag order): header stamp 0 (unset?); every message needs its own stamp");
    order[i] = i;
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return stamps[a] < stamps[b]; });
  for (std::size_t j = 1; j < order.size(); ++j)
    if (stamps[order[j]] == stamps[order[j - 1]])
      throw BagError(path + ": " + what + " topic '" + topic + "': messages " + std::to_string(order[j - 1]) +
                     " and " + std::to_string(order[j]) + " (bag order) have the same header stamp " +
                     std::to_string(stamps[order[j]]) + " ns");
  return order;
}

struct Encoding {
  const char* name;
  int channels;
  int to_gray;  ///< cv::ColorConversionCodes, or -1: already gray
};
constexpr Encoding kEncodings[] = {
    {"mono8", 1, -1},
    {"8UC1", 1, -1},
    {"bgr8", 3, cv::COLOR_BGR2GRAY},
    {"rgb8", 3, cv::COLOR_RGB2GRAY},
    {"bgra8", 4, cv::COLOR_BGRA2GRAY},
    {"rgba8", 4, cv::COLOR_RGBA2GRAY},
};

/// The message's pixels as CV_8UC1, or a description of why not (empty Mat).
cv::Mat decodeGray(const sensor_msgs::Image& msg, std::string* why) {
  const Encoding* enc = nullptr;
  for (const Encoding& e : kEncodings)
    if (msg.encoding == e.name) enc = &e;
  if (!enc) {
    *why =
        "encoding '" + msg.encoding + "' is not supported (expected mono8, 8UC1, bgr8, rgb8, bgra8 or rgba8)";
    return {};
  }
  if (msg.width == 0 || msg.height == 0) {
    *why = "empty image (" + std::to_string(msg.width) + "x" + std::to_string(msg.height) + ")";
    return {};
  }
  const std::uint64_t row_bytes = std::uint64_t(msg.width) * std::uint64_t(enc->channels);
  if (msg.step < row_bytes) {
    *why = "step " + std::to_string(msg.step) +
           " is less than width * channels = " + std::to_string(msg.width) + " * " +
           std::to_string(enc->channels) + " = " + std::to_string(row_bytes) + " (" + msg.encoding + ")";
    return {};
  }
  const std::uint64_t need = std::uint64_t(msg.step) * std::uint64_t(msg.height);
  if (msg.data.size() < need) {
    *why = std::to_string(msg.data.size()) +
           " bytes of data, expected step * height = " + std::to_string(msg.step) + " * " +
           std::to_string(msg.height) + " = " + std::to_string(need) + " (" + msg.encoding + ", " +
           std::to_string(msg.width) + "x" + std::to_string(msg.height) + ")";
    return {};
  }
  if (msg.width > std::uint32_t(std::numeric_limits<int>::max()) ||
      msg.height > std::uint32_t(std::numeric_limits<int>::max())) {
    *why =
        "image too large for OpenCV (" + std::to_string(msg.width) + "x" + std::to_string(msg.height) + ")";
    return {};
  }
  // A view of the message's bytes (OpenCV does not write through it), then a copy that owns its data.
  const cv::Mat src(int(msg.height), int(msg.width), CV_8UC(enc->channels),
                    const_cast<std::uint8_t*>(msg.data.data()), std::size_t(msg.step));
  if (enc->to_gray < 0) return src.clone();
  cv::Mat gray;
  cv::cvtColor(src, gray, enc->to_gray);
  return gray;
}

}  // namespace

struct SequenceBagReader::Impl {
  std::string path, image_topic, imu_topic;
  rosbag::Bag bag;
  std::vector<ImuSample> imu;
  std::vector<std::int64_t> image_stamps;
  std::vector<rosbag::MessageInstance> image_messages;  ///< bag order; they point into `bag`
  std::vector<std::size_t> image_index;                 ///< stamp order k -> image_messages index
  std::mutex bag_mutex;                                 ///< rosbag::Bag reads through shared buffers
};

SequenceBagReader::SequenceBagReader(const std::string& path, const std::string& image_topic,
                                     const std::string& imu_topic)
    : impl_(std::make_unique<Impl>()) {
  Impl& d = *impl_;
  d.path = path;
  d.image_topic = image_topic;
  d.imu_topic = imu_topic;
  openBag(path, d.bag);
  std::string reading = "reading its index";  // what the loop below is at, for an error
  try {
    checkTopic(path, d.bag, "image", image_topic, kImageType,
               ros::message_traits::MD5Sum<sensor_msgs::Image>::value());
    checkTopic(path, d.bag, "IMU", imu_topic, kImuType,
               ros::message_traits::MD5Sum<sensor_msgs::Imu>::value());
    // One pass over both topics in record-time order, so that each chunk (the two streams share
    // them) is read and decompressed once: rosbag::Bag keeps only the last chunk decompressed. The
    // merge is done here rather than by one View of both topics, whose order on equal record times is
    // arbitrary (and palsim's bags have such ties at every image: a View of both read its lz4 bags'
    // chunks 2-3 times); images go first on ties, which is file order for palsim's writer.
    std::vector<std::int64_t> image_stamps, imu_stamps;
    std::vector<ImuSample> imu;
    rosbag::View image_view(d.bag, rosbag::TopicQuery(image_topic)),
        imu_view(d.bag, rosbag::TopicQuery(imu_topic));
    rosbag::View::iterator img = image_view.begin(), acc = imu_view.begin();
    const rosbag::View::iterator img_end = image_view.end(), acc_end = imu_view.end();
    while (img != img_end || acc != acc_end) {
      if (acc == acc_end || (img != img_end && img->getTime() <= acc->getTime())) {
        reading = "image topic '" + image_topic + "', message " + std::to_string(image_stamps.size()) +
                  " (bag order)";
        const boost::shared_ptr<ImageHeaderOnly> h = img->instantiate<ImageHeaderOnly>();
        if (!h) throw BagError(path + ": " + reading + ": rosbag cannot instantiate it");
        image_stamps.push_back(stampNs(h->header.stamp));
        d.image_messages.push_back(*img);
        ++img;
      } else {
        reading = "IMU topic '" + imu_topic + "', message " + std::to_string(imu.size()) + " (bag order)";
        const boost::shared_ptr<sensor_msgs::Imu> msg = acc->instantiate<sensor_msgs::Imu>();
        if (!msg) throw BagError(path + ": " + reading + ": rosbag cannot instantiate it");
        ImuSample& s = imu.emplace_back();
        s.t_ns = stampNs(msg->header.stamp);
        s.gyro_radps = {msg->angular_velocity.x, msg->angular_velocity.y, msg->angular_velocity.z};
        s.accel_mps2 = {msg->linear_acceleration.x, msg->linear_acceleration.y, msg->linear_acceleration.z};
        imu_stamps.push_back(s.t_ns);
        ++acc;
      }
    }
    d.image_index = stampOrder(path, "image", image_topic, image_stamps);
    d.image_stamps.reserve(image_stamps.size());
    for (std::size_t i : d.image_index) d.image_stamps.push_back(image_stamps[i]);
    const std::vector<std::size_t> imu_order = stampOrder(path, "IMU", imu_topic, imu_stamps);
    d.imu.reserve(imu.size());
    for (std::size_t i : imu_order) d.imu.push_back(imu[i]);
  } catch (...) {
    rethrowAsBagError(path, reading);
  }
}

SequenceBagReader::~SequenceBagReader() = default;
SequenceBagReader::SequenceBagReader(SequenceBagReader&&) noexcept = default;
SequenceBagReader& SequenceBagReader::operator=(SequenceBagReader&&) noexcept = default;

const std::string& SequenceBagReader::path() const { return impl_->path; }
const std::string& SequenceBagReader::imageTopic() const { return impl_->image_topic; }
const std::string& SequenceBagReader::imuTopic() const { return impl_->imu_topic; }
const std::vector<ImuSample>& SequenceBagReader::imu() const { return impl_->imu; }
const std::vector<std::int64_t>& SequenceBagReader::imageStamps() const { return impl_->image_stamps; }

cv::Mat SequenceBagReader::image(std::size_t k) const {
  Impl& d = *impl_;
  if (k >= d.image_index.size()) {  // a caller's bug, not bad input
    std::fprintf(stderr, "%s:%d: SequenceBagReader::image(%zu) of %s: the bag has %zu images\n", __FILE__,
                 __LINE__, k, d.path.c_str(), d.image_index.size());
    std::abort();
  }
  const std::string where = "topic '" + d.image_topic + "', image " + std::to_string(k) + " (stamp " +
                            std::to_string(d.image_stamps[k]) + " ns)";
  boost::shared_ptr<sensor_msgs::Image> msg;
  try {
    const std::lock_guard<std::mutex> lock(d.bag_mutex);
    msg = d.image_messages[d.image_index[k]].instantiate<sensor_msgs::Image>();
  } catch (...) {
    rethrowAsBagError(d.path, where);
  }
  if (!msg) throw BagError(d.path + ": " + where + ": rosbag cannot instantiate it as a sensor_msgs/Image");
  std::string why;
  cv::Mat gray = decodeGray(*msg, &why);
  if (gray.empty()) throw BagError(d.path + ": " + where + ": " + why);
  return gray;
}

std::vector<std::string> topicsOfType(const std::string& path, const std::string& ros_type) {
  rosbag::Bag bag;
  openBag(path, bag);
  std::set<std::string> topics;
  try {
    rosbag::View all(bag);
    for (const rosbag::ConnectionInfo* c : all.getConnections())
      if (c->datatype == ros_type) topics.insert(c->topic);
  } catch (...) {
    rethrowAsBagError(path, "listing its topics");
  }
  return {topics.begin(), topics.end()};
}

}  // namespace palsim::rosbag_io
