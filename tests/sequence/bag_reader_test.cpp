// SequenceBagReader (sim/rosbag/bag_reader.h) against bags of known content: palsim's own writer
// (none / lz4 / bz2) read back bit for bit, and bags written here with rosbag::Bag for each image
// encoding, padded rows, unsupported encodings, short data, out-of-order messages, wrong topics and
// types, bad stamps, truncated and non-bag files. Built as C++17: it writes ROS1 messages itself.
#include "sim/rosbag/bag_reader.h"

#include <geometry_msgs/PoseStamped.h>
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <thread>
#include <vector>

#include "sim/rosbag/rosbag_io.h"

namespace fs = std::filesystem;
namespace rb = palsim::rosbag_io;

namespace {

constexpr const char* kCam = "/cam0/image_raw";
constexpr const char* kImu = "/imu0";
// A realistic epoch: stamps beyond 2^53 ns, so a detour through double seconds would lose the ns.
constexpr std::int64_t kT0 = 1700000000123456789;

ros::Time rosTime(std::int64_t t_ns) {
  ros::Time t;
  t.fromNSec(std::uint64_t(t_ns));
  return t;
}

/// A message holding `px` (8-bit, 1/3/4 channels) as `encoding`, each row followed by `pad` bytes of
/// 0xAB (a padded step).
sensor_msgs::Image imageMsg(std::int64_t t_ns, const cv::Mat& px, const std::string& encoding, int pad = 0) {
  sensor_msgs::Image m;
  m.header.stamp = rosTime(t_ns);
  m.header.frame_id = "cam0";
  m.height = std::uint32_t(px.rows);
  m.width = std::uint32_t(px.cols);
  m.encoding = encoding;
  m.step = std::uint32_t(px.cols * int(px.elemSize()) + pad);
  m.data.assign(std::size_t(m.step) * m.height, 0xAB);
  for (int r = 0; r < px.rows; ++r)
    std::memcpy(&m.data[std::size_t(r) * m.step], px.ptr(r), px.cols * px.elemSize());
  return m;
}

sensor_msgs::Imu imuMsg(std::int64_t t_ns, const Eigen::Vector3d& gyro, const Eigen::Vector3d& accel) {
  sensor_msgs::Imu m;
  m.header.stamp = rosTime(t_ns);
  m.header.frame_id = "imu0";
  m.angular_velocity.x = gyro.x();
  m.angular_velocity.y = gyro.y();
  m.angular_velocity.z = gyro.z();
  m.linear_acceleration.x = accel.x();
  m.linear_acceleration.y = accel.y();
  m.linear_acceleration.z = accel.z();
  return m;
}

cv::Mat randomPixels(int rows, int cols, int type, std::uint64_t seed) {
  cv::Mat px(rows, cols, type);
  cv::RNG rng(seed);
  rng.fill(px, cv::RNG::UNIFORM, 0, 256);
  return px;
}

bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool samePixels(const cv::Mat& a, const cv::Mat& b) {
  return a.type() == b.type() && a.size() == b.size() && cv::countNonZero(a != b) == 0;
}

/// The BagError `f` throws (its message), or a test failure when it throws nothing or another type.
std::string bagError(const std::function<void()>& f) {
  try {
    f();
  } catch (const rb::BagError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a BagError: " << e.what();
    return {};
  }
  ADD_FAILURE() << "no BagError thrown";
  return {};
}

void expectContains(const std::string& text, const std::vector<std::string>& parts) {
  for (const std::string& p : parts)
    EXPECT_NE(text.find(p), std::string::npos) << "'" << p << "' not in:\n" << text;
}

/// The line of `text` that starts with "  TOPIC " (a row of an error's topic table), or "".
std::string topicRow(const std::string& text, const std::string& topic) {
  const std::size_t at = text.find("\n  " + topic + " ");
  if (at == std::string::npos) return {};
  return text.substr(at + 1, text.find('\n', at + 1) - at - 1);
}

std::string fileBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

class BagReader : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    std::string name = std::string(info->test_suite_name()) + "_" + info->name();
    for (char& c : name)
      if (c == '/') c = '_';
    dir_ = fs::temp_directory_path() / ("palsim_bag_reader_" + std::to_string(::getpid())) / name;
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_.parent_path()); }

  /// A bag written by `fill`, closed (indexed).
  std::string writeBag(const std::string& name, const std::function<void(rosbag::Bag&)>& fill) {
    const std::string path = (dir_ / name).string();
    rosbag::Bag bag(path, rosbag::bagmode::Write);
    fill(bag);
    bag.close();
    return path;
  }

  /// Three IMU samples at kT0 + 0, 5, 10 ms.
  static void writeImu(rosbag::Bag& bag) {
    for (int i = 0; i < 3; ++i) {
      const std::int64_t t = kT0 + i * 5'000'000;
      bag.write(kImu, rosTime(t), imuMsg(t, Eigen::Vector3d(0.1 * i, 0, 0), Eigen::Vector3d(0, 0, 9.81)));
    }
  }

  fs::path dir_;
};

// --- palsim's own writer, read back -------------------------------------------------------------

class WriterRoundTrip : public BagReader, public ::testing::WithParamInterface<const char*> {};

TEST_P(WriterRoundTrip, ImuBitForBitImagesPixelIdenticalStampsExact) {
  // 64x48 PNGs: even frames gray (written as mono8), odd frames colour (written as bgr8, read back as
  // cv::cvtColor BGR2GRAY of the PNG).
  std::vector<rb::Frame> frames;
  std::vector<cv::Mat> expected;
  for (int k = 0; k < 12; ++k) {
    const cv::Mat px = randomPixels(48, 64, k % 2 ? CV_8UC3 : CV_8UC1, 100 + k);
    const std::string png = (dir_ / ("f" + std::to_string(k) + ".png")).string();
    ASSERT_TRUE(cv::imwrite(png, px));
    frames.push_back({kT0 + 1'234'567 + k * 50'000'000LL, png});
    cv::Mat gray = px;
    if (k % 2) cv::cvtColor(px, gray, cv::COLOR_BGR2GRAY);
    expected.push_back(gray);
  }
  // IMU at 200 Hz: random values and the awkward ones (-0, a subnormal, extremes, NaN) compared bit for
  // bit.
  std::vector<rb::ImuSample> imu;
  std::vector<rb::Pose> poses;
  cv::RNG rng(7);
  const double awkward[] = {
      -0.0, 4.9e-324, std::numeric_limits<double>::max(), -1e-300, std::numeric_limits<double>::quiet_NaN(),
      0.1};
  for (int i = 0; i < 130; ++i) {
    rb::ImuSample s;
    s.t_ns = kT0 + i * 5'000'000LL + 17;
    for (int a = 0; a < 3; ++a) {
      s.gyro_radps[a] = rng.uniform(-3.0, 3.0);
      s.accel_mps2[a] = rng.uniform(-20.0, 20.0);
    }
    if (i < 6) s.gyro_radps.y() = awkward[i];
    imu.push_back(s);
    rb::Pose p;
    p.t_ns = s.t_ns;
    poses.push_back(p);
  }
  const std::string bag = (dir_ / "seq.bag").string();
  rb::writeSequenceBag(bag, {kCam, kImu, "/groundtruth"}, GetParam(), imu, poses, 1e-4, 1e-3, frames);

  const rb::SequenceBagReader reader(bag, kCam, kImu);
  EXPECT_EQ(reader.path(), bag);
  ASSERT_EQ(reader.imu().size(), imu.size());
  for (std::size_t i = 0; i < imu.size(); ++i) {
    const rb::ImuSample& r = reader.imu()[i];
    EXPECT_EQ(r.t_ns, imu[i].t_ns) << i;
    for (int a = 0; a < 3; ++a) {
      EXPECT_TRUE(sameBits(r.gyro_radps[a], imu[i].gyro_radps[a])) << i << " gyro " << a;
      EXPECT_TRUE(sameBits(r.accel_mps2[a], imu[i].accel_mps2[a])) << i << " accel " << a;
    }
  }
  ASSERT_EQ(reader.imageStamps().size(), frames.size());
  for (std::size_t k = 0; k < frames.size(); ++k) {
    EXPECT_EQ(reader.imageStamps()[k], frames[k].t_ns) << k;
    const cv::Mat img = reader.image(k);
    EXPECT_EQ(img.type(), CV_8UC1);
    EXPECT_TRUE(img.isContinuous());
    EXPECT_TRUE(samePixels(img, expected[k])) << "frame " << k;
  }
}

INSTANTIATE_TEST_SUITE_P(Compression, WriterRoundTrip, ::testing::Values("none", "lz4", "bz2"));

TEST_F(BagReader, ImagesOwnTheirDataAndOutliveTheReader) {
  const cv::Mat px = randomPixels(5, 7, CV_8UC1, 1);
  const std::string bag = writeBag("own.bag", [&](rosbag::Bag& b) {
    b.write(kCam, rosTime(kT0), imageMsg(kT0, px, "mono8", 3));
    writeImu(b);
  });
  cv::Mat a, b;
  {
    const rb::SequenceBagReader reader(bag, kCam, kImu);
    a = reader.image(0);
    b = reader.image(0);
  }
  EXPECT_NE(a.data, b.data) << "each call returns its own copy";
  EXPECT_TRUE(a.isContinuous());
  a.setTo(0);  // writable, and not shared with b
  EXPECT_TRUE(samePixels(b, px));
}

// --- hand-made bags: encodings ------------------------------------------------------------------

TEST_F(BagReader, EncodingsAndPaddedStepsDecodeToGray) {
  struct Case {
    const char* encoding;
    int type;
    int code;  // -1: copied as it is
  };
  const Case cases[] = {{"mono8", CV_8UC1, -1},
                        {"8UC1", CV_8UC1, -1},
                        {"bgr8", CV_8UC3, cv::COLOR_BGR2GRAY},
                        {"rgb8", CV_8UC3, cv::COLOR_RGB2GRAY},
                        {"bgra8", CV_8UC4, cv::COLOR_BGRA2GRAY},
                        {"rgba8", CV_8UC4, cv::COLOR_RGBA2GRAY}};
  // Odd sizes (no SIMD-friendly widths); per case a tight step and a padded one.
  std::vector<cv::Mat> expected;
  std::vector<std::string> what;
  const std::string bag = writeBag("enc.bag", [&](rosbag::Bag& b) {
    std::int64_t t = kT0;
    for (const Case& c : cases)
      for (int pad : {0, 13}) {
        const cv::Mat px = randomPixels(23, 37, c.type, std::uint64_t(t));
        b.write(kCam, rosTime(t), imageMsg(t, px, c.encoding, pad));
        cv::Mat gray = px.clone();
        if (c.code >= 0) cv::cvtColor(px, gray, c.code);
        expected.push_back(gray);
        what.push_back(std::string(c.encoding) + " pad " + std::to_string(pad));
        t += 1'000'000;
      }
    writeImu(b);
  });
  const rb::SequenceBagReader reader(bag, kCam, kImu);
  ASSERT_EQ(reader.imageStamps().size(), expected.size());
  for (std::size_t k = 0; k < expected.size(); ++k) {
    const cv::Mat img = reader.image(k);
    EXPECT_EQ(img.type(), CV_8UC1) << what[k];
    EXPECT_EQ(img.rows, 23);
    EXPECT_EQ(img.cols, 37);
    EXPECT_TRUE(img.isContinuous()) << what[k];
    EXPECT_TRUE(samePixels(img, expected[k])) << what[k];
  }
  // The test has power: the same colour pixels read as bgr8 and as rgb8 differ.
  const cv::Mat px = randomPixels(23, 37, CV_8UC3, 5);
  cv::Mat as_bgr, as_rgb;
  cv::cvtColor(px, as_bgr, cv::COLOR_BGR2GRAY);
  cv::cvtColor(px, as_rgb, cv::COLOR_RGB2GRAY);
  EXPECT_FALSE(samePixels(as_bgr, as_rgb));
}

TEST_F(BagReader, UnsupportedEncodingsAndBadLayoutsNameTopicIndexStampAndWhat) {
  const cv::Mat px = randomPixels(4, 6, CV_8UC1, 3);
  sensor_msgs::Image mono16 = imageMsg(kT0 + 1, px, "mono16");
  mono16.step = 12;
  mono16.data.assign(48, 1);
  sensor_msgs::Image float32 = imageMsg(kT0 + 2, px, "32FC1");
  float32.step = 24;
  float32.data.assign(96, 0);
  sensor_msgs::Image bayer = imageMsg(kT0 + 3, px, "bayer_rggb8");
  sensor_msgs::Image yuv = imageMsg(kT0 + 4, px, "yuv422");
  sensor_msgs::Image short_data = imageMsg(kT0 + 5, px, "mono8", 2);
  short_data.data.pop_back();  // 31 of 32 bytes
  sensor_msgs::Image narrow_step = imageMsg(kT0 + 6, randomPixels(4, 6, CV_8UC3, 4), "bgr8");
  narrow_step.step = 17;  // < 6 * 3
  sensor_msgs::Image empty = imageMsg(kT0 + 7, px, "mono8");
  empty.width = 0;
  sensor_msgs::Image good = imageMsg(kT0 + 8, px, "mono8");
  const std::string bag = writeBag("bad.bag", [&](rosbag::Bag& b) {
    for (const sensor_msgs::Image* m :
         {&mono16, &float32, &bayer, &yuv, &short_data, &narrow_step, &empty, &good})
      b.write(kCam, m->header.stamp, *m);
    writeImu(b);
  });
  // Opening reads only the headers: the bag opens, and the good image reads after the bad ones.
  const rb::SequenceBagReader reader(bag, kCam, kImu);
  ASSERT_EQ(reader.imageStamps().size(), 8u);
  const std::vector<std::vector<std::string>> expected = {
      {"encoding 'mono16' is not supported", "mono8, 8UC1, bgr8, rgb8, bgra8 or rgba8"},
      {"encoding '32FC1' is not supported"},
      {"encoding 'bayer_rggb8' is not supported"},
      {"encoding 'yuv422' is not supported"},
      {"31 bytes of data, expected step * height = 8 * 4 = 32"},
      {"step 17 is less than width * channels = 6 * 3 = 18"},
      {"empty image (0x4)"}};
  for (std::size_t k = 0; k < expected.size(); ++k) {
    SCOPED_TRACE(k);
    const std::string e = bagError([&] { reader.image(k); });
    EXPECT_EQ(e.rfind(bag + ": ", 0), 0u) << e;
    std::vector<std::string> parts = expected[k];
    parts.push_back(std::string("topic '") + kCam + "'");
    parts.push_back("image " + std::to_string(k) + " (stamp " + std::to_string(kT0 + 1 + std::int64_t(k)) +
                    " ns)");
    expectContains(e, parts);
  }
  EXPECT_TRUE(samePixels(reader.image(7), px));
}

// --- hand-made bags: order, topics, stamps ------------------------------------------------------

TEST_F(BagReader, OutOfOrderMessagesComeBackInHeaderStampOrder) {
  // Header stamps in one order, record times in another (neither sorted): what is returned follows
  // the header stamps. Image k's pixels and IMU sample i's gyro say which message it was.
  const std::int64_t img_offsets[] = {30, 10, 50, 20, 40};  // ms after kT0
  const std::int64_t imu_offsets[] = {15, 5, 25, 0, 10, 20};
  const std::int64_t rec_offsets[] = {3, 1, 5, 2, 6, 4};  // record time, ms after kT0
  const std::string bag = writeBag("order.bag", [&](rosbag::Bag& b) {
    for (int i = 0; i < 5; ++i) {
      const std::int64_t t = kT0 + img_offsets[i] * 1'000'000;
      b.write(kCam, rosTime(kT0 + rec_offsets[i] * 1'000'000),
              imageMsg(t, cv::Mat(3, 4, CV_8UC1, cv::Scalar(double(img_offsets[i]))), "mono8"));
    }
    for (int i = 0; i < 6; ++i) {
      const std::int64_t t = kT0 + imu_offsets[i] * 1'000'000;
      b.write(kImu, rosTime(kT0 + rec_offsets[5 - i] * 1'000'000 + 7),
              imuMsg(t, Eigen::Vector3d(double(imu_offsets[i]), 0, 0), Eigen::Vector3d::Zero()));
    }
  });
  const rb::SequenceBagReader reader(bag, kCam, kImu);
  ASSERT_EQ(reader.imageStamps().size(), 5u);
  const std::int64_t sorted_img[] = {10, 20, 30, 40, 50};
  for (std::size_t k = 0; k < 5; ++k) {
    EXPECT_EQ(reader.imageStamps()[k], kT0 + sorted_img[k] * 1'000'000) << k;
    EXPECT_EQ(reader.image(k).at<std::uint8_t>(2, 3), sorted_img[k]) << k;
  }
  ASSERT_EQ(reader.imu().size(), 6u);
  for (std::size_t i = 0; i < 6; ++i) {
    EXPECT_EQ(reader.imu()[i].t_ns, kT0 + std::int64_t(i) * 5'000'000) << i;
    EXPECT_EQ(reader.imu()[i].gyro_radps.x(), double(i * 5)) << i;
  }
}

TEST_F(BagReader, MissingTopicNamesItAndListsTheBagsTopics) {
  const std::string bag = writeBag("topics.bag", [&](rosbag::Bag& b) {
    b.write(kCam, rosTime(kT0), imageMsg(kT0, cv::Mat(2, 2, CV_8UC1, cv::Scalar(1)), "mono8"));
    writeImu(b);
    geometry_msgs::PoseStamped p;
    p.header.stamp = rosTime(kT0);
    b.write("/groundtruth", rosTime(kT0), p);
  });
  const std::string e = bagError([&] { rb::SequenceBagReader(bag, "/camera/image_raw", kImu); });
  EXPECT_EQ(e.rfind(bag + ": ", 0), 0u) << e;
  expectContains(e, {"no messages on the image topic '/camera/image_raw'", "the bag's topics are:"});
  expectContains(topicRow(e, kCam), {"sensor_msgs/Image ", " 1 msg"});
  expectContains(topicRow(e, kImu), {"sensor_msgs/Imu ", " 3 msgs"});
  expectContains(topicRow(e, "/groundtruth"), {"geometry_msgs/PoseStamped ", " 1 msg"});
  const std::string e_imu = bagError([&] { rb::SequenceBagReader(bag, kCam, "/imu"); });
  expectContains(e_imu, {bag + ": ", "no messages on the IMU topic '/imu'"});
  expectContains(topicRow(e_imu, kImu), {"sensor_msgs/Imu ", " 3 msgs"});
}

TEST_F(BagReader, TopicOfTheWrongType) {
  const std::string bag = writeBag("types.bag", [&](rosbag::Bag& b) {
    b.write(kCam, rosTime(kT0), imageMsg(kT0, cv::Mat(2, 2, CV_8UC1, cv::Scalar(1)), "mono8"));
    writeImu(b);
  });
  const std::string e = bagError([&] { rb::SequenceBagReader(bag, kImu, kImu); });
  expectContains(e, {bag + ": ", "image topic '/imu0' has type sensor_msgs/Imu, expected sensor_msgs/Image"});
  const std::string e_imu = bagError([&] { rb::SequenceBagReader(bag, kCam, kCam); });
  expectContains(e_imu, {bag + ": ",
                         "IMU topic '/cam0/image_raw' has type sensor_msgs/Image, expected sensor_msgs/Imu"});
}

TEST_F(BagReader, DuplicateOrZeroStampsAreErrors) {
  const cv::Mat px(2, 2, CV_8UC1, cv::Scalar(1));
  const std::string dup_imu = writeBag("dup_imu.bag", [&](rosbag::Bag& b) {
    b.write(kCam, rosTime(kT0), imageMsg(kT0, px, "mono8"));
    for (int i = 0; i < 4; ++i) {
      const std::int64_t t = kT0 + (i == 3 ? 1 : i) * 5'000'000;  // message 3 repeats message 1's stamp
      b.write(kImu, rosTime(kT0 + i * 5'000'000),
              imuMsg(t, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()));
    }
  });
  expectContains(
      bagError([&] { rb::SequenceBagReader(dup_imu, kCam, kImu); }),
      {dup_imu + ": ", "IMU topic '/imu0': messages 1 and 3 (bag order) have the same header stamp " +
                           std::to_string(kT0 + 5'000'000) + " ns"});
  const std::string dup_img = writeBag("dup_img.bag", [&](rosbag::Bag& b) {
    b.write(kCam, rosTime(kT0), imageMsg(kT0, px, "mono8"));
    b.write(kCam, rosTime(kT0 + 1), imageMsg(kT0, px, "mono8"));
    writeImu(b);
  });
  expectContains(
      bagError([&] { rb::SequenceBagReader(dup_img, kCam, kImu); }),
      {dup_img + ": ", "image topic '/cam0/image_raw': messages 0 and 1 (bag order) have the same"});
  const std::string zero = writeBag("zero.bag", [&](rosbag::Bag& b) {
    b.write(kCam, rosTime(kT0), imageMsg(kT0, px, "mono8"));
    b.write(kImu, rosTime(kT0), imuMsg(kT0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()));
    b.write(kImu, rosTime(kT0 + 1), imuMsg(0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()));  // unset
  });
  expectContains(bagError([&] { rb::SequenceBagReader(zero, kCam, kImu); }),
                 {zero + ": ", "IMU topic '/imu0', message 1 (bag order): header stamp 0"});
  const std::string zero_img = writeBag("zero_img.bag", [&](rosbag::Bag& b) {
    b.write(kCam, rosTime(kT0), imageMsg(0, px, "mono8"));
    writeImu(b);
  });
  expectContains(bagError([&] { rb::SequenceBagReader(zero_img, kCam, kImu); }),
                 {zero_img + ": ", "image topic '/cam0/image_raw', message 0 (bag order): header stamp 0"});
}

// --- files that are not (whole) bags ------------------------------------------------------------

TEST_F(BagReader, TruncatedAndNonBagFilesAreBagErrorsNamingTheFile) {
  std::vector<rb::Frame> frames;
  std::vector<rb::ImuSample> imu(40);
  for (int k = 0; k < 4; ++k) {
    const std::string png = (dir_ / ("f" + std::to_string(k) + ".png")).string();
    ASSERT_TRUE(cv::imwrite(png, randomPixels(48, 64, CV_8UC1, k)));
    frames.push_back({kT0 + k * 50'000'000LL, png});
  }
  for (std::size_t i = 0; i < imu.size(); ++i) imu[i].t_ns = kT0 + std::int64_t(i) * 5'000'000;
  const std::vector<rb::Pose> poses(imu.size());
  for (const char* compression : {"none", "lz4"}) {
    SCOPED_TRACE(compression);
    const fs::path whole = dir_ / (std::string("whole_") + compression + ".bag");
    rb::writeSequenceBag(whole.string(), {kCam, kImu, "/gt"}, compression, imu, poses, 0, 0, frames);
    ASSERT_NO_THROW(rb::SequenceBagReader(whole.string(), kCam, kImu));
    const std::string bytes = fileBytes(whole);
    // The first half (the brief's case), and cuts inside the version line, the file header record, the
    // first chunk and just before the end (the index is at the end of a bag).
    for (std::size_t cut :
         {bytes.size() / 2, std::size_t(0), std::size_t(5), std::size_t(13), std::size_t(100),
          std::size_t(4200), bytes.size() / 4, 3 * bytes.size() / 4, bytes.size() - 1}) {
      SCOPED_TRACE(cut);
      const std::string path = (dir_ / ("cut_" + std::to_string(cut) + ".bag")).string();
      std::ofstream(path, std::ios::binary) << bytes.substr(0, cut);
      const std::string e = bagError([&] { rb::SequenceBagReader(path, kCam, kImu); });
      EXPECT_EQ(e.rfind(path + ": ", 0), 0u) << e;
      const std::string e_topics = bagError([&] { rb::topicsOfType(path, "sensor_msgs/Image"); });
      EXPECT_EQ(e_topics.rfind(path + ": ", 0), 0u) << e_topics;
    }
  }
  // An unindexed bag (what a recorder killed before closing leaves): index_pos 0 in the file header.
  {
    std::string bytes = fileBytes(dir_ / "whole_lz4.bag");
    const std::size_t at = bytes.find("index_pos=");
    ASSERT_NE(at, std::string::npos);
    bytes.replace(at + 10, 8, std::string(8, '\0'));
    const std::string unindexed = (dir_ / "unindexed.bag").string();
    std::ofstream(unindexed, std::ios::binary) << bytes;
    expectContains(bagError([&] { rb::SequenceBagReader(unindexed, kCam, kImu); }),
                   {unindexed + ": ", "the bag has no index", "rosbag reindex"});
  }
  expectContains(bagError([&] { rb::SequenceBagReader((dir_ / "cut_5.bag").string(), kCam, kImu); }),
                 {"truncated to 5 bytes"});
  const std::string text = (dir_ / "notes.bag").string();
  std::ofstream(text) << "not a bag\n";
  const std::string garbage = (dir_ / "garbage.bag").string();
  std::ofstream(garbage, std::ios::binary) << "#ROSBAG V2.0\n" << std::string(5000, '\x7f');
  const std::string missing = (dir_ / "missing.bag").string();
  for (const std::string& path : {text, garbage, missing, dir_.string()}) {
    SCOPED_TRACE(path);
    const std::string e = bagError([&] { rb::SequenceBagReader(path, kCam, kImu); });
    EXPECT_EQ(e.rfind(path + ": ", 0), 0u) << e;
  }
  expectContains(bagError([&] { rb::SequenceBagReader(missing, kCam, kImu); }), {"no such bag file"});
  expectContains(bagError([&] { rb::SequenceBagReader(text, kCam, kImu); }), {"not a ROS1 bag"});
  expectContains(bagError([&] { rb::SequenceBagReader(dir_.string(), kCam, kImu); }), {"not a regular file"});
}

// --- topicsOfType, threads ----------------------------------------------------------------------

TEST_F(BagReader, TopicsOfTypeListsExactlyThatType) {
  const cv::Mat px(2, 2, CV_8UC1, cv::Scalar(1));
  const std::string bag = writeBag("many.bag", [&](rosbag::Bag& b) {
    b.write("/right/image", rosTime(kT0), imageMsg(kT0, px, "mono8"));
    b.write("/left/image", rosTime(kT0), imageMsg(kT0, px, "mono8"));
    b.write("/left/image", rosTime(kT0 + 1), imageMsg(kT0 + 1, px, "mono8"));
    writeImu(b);
    geometry_msgs::PoseStamped p;
    p.header.stamp = rosTime(kT0);
    b.write("/pose", rosTime(kT0), p);
  });
  EXPECT_EQ(rb::topicsOfType(bag, "sensor_msgs/Image"),
            (std::vector<std::string>{"/left/image", "/right/image"}));
  EXPECT_EQ(rb::topicsOfType(bag, "sensor_msgs/Imu"), (std::vector<std::string>{kImu}));
  EXPECT_EQ(rb::topicsOfType(bag, "geometry_msgs/PoseStamped"), (std::vector<std::string>{"/pose"}));
  EXPECT_TRUE(rb::topicsOfType(bag, "sensor_msgs/CameraInfo").empty());
  EXPECT_TRUE(rb::topicsOfType(bag, "sensor_msgs/image").empty()) << "types match exactly";
  const std::string missing = (dir_ / "missing.bag").string();
  expectContains(bagError([&] { rb::topicsOfType(missing, "sensor_msgs/Imu"); }),
                 {missing + ": no such bag file"});
}

TEST_F(BagReader, ImagesReadFromOtherThreads) {
  std::vector<cv::Mat> px;
  const std::string bag = writeBag("threads.bag", [&](rosbag::Bag& b) {
    b.setCompression(rosbag::compression::LZ4);
    b.setChunkThreshold(2000);  // several chunks, so the threads make the bag switch chunks
    for (int k = 0; k < 40; ++k) {
      px.push_back(randomPixels(16, 20, CV_8UC3, 50 + k));
      b.write(kCam, rosTime(kT0 + k), imageMsg(kT0 + k, px.back(), "rgb8"));
    }
    writeImu(b);
  });
  const rb::SequenceBagReader reader(bag, kCam, kImu);
  std::vector<cv::Mat> expected(px.size());
  for (std::size_t k = 0; k < px.size(); ++k) cv::cvtColor(px[k], expected[k], cv::COLOR_RGB2GRAY);
  // One thread at a time (the documented use), then four at once (serialized on the bag inside).
  std::thread([&] {
    for (std::size_t k = 0; k < px.size(); ++k) EXPECT_TRUE(samePixels(reader.image(k), expected[k])) << k;
  }).join();
  std::vector<std::thread> threads;
  std::vector<int> wrong(4, 0);
  for (int t = 0; t < 4; ++t)
    threads.emplace_back([&, t] {
      for (int rep = 0; rep < 5; ++rep)
        for (std::size_t k = std::size_t(t); k < px.size(); k += 3)
          wrong[t] += !samePixels(reader.image(k), expected[k]);
    });
  for (std::thread& th : threads) th.join();
  EXPECT_EQ(wrong, std::vector<int>(4, 0));
}

}  // namespace
