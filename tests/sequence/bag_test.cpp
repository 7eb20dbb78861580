// The ROS1 bag of a sequence made by `palsim generate --bag`, read back with the rosbag C++ API:
// counts, stamps (to the ns), image bytes and IMU values equal the EuRoC files; `palsim bag info`
// on good, truncated and corrupt bags. Built as C++17 (ROS1 message headers do not compile as C++20),
// so it drives the real binary instead of including the C++20 sequence headers.
#include <geometry_msgs/PoseStamped.h>
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/Imu.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "sim/rosbag/rosbag_io.h"
#include "tests/cli/cli_run.h"

namespace fs = std::filesystem;

namespace {

const char* kConfig = R"(name: bag_sequence
seed: 3
scene: {room_texture_size: 256}
trajectory: {type: palvio_motion, duration_s: 1.5, seed: 4}
camera: {rate_hz: 10, spp: 1, write_depth: false}
bag: {enabled: true, compression: lz4}
)";

std::vector<std::vector<std::string>> csvRows(const fs::path& p) {
  std::ifstream f(p);
  std::string line;
  std::vector<std::vector<std::string>> rows;
  while (std::getline(f, line)) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cells;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cells.push_back(c);
    rows.push_back(cells);
  }
  return rows;
}

class SequenceBag : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fs::temp_directory_path() / ("palsim_bag_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
    std::ofstream(root_ / "seq.yaml") << kConfig;
    generate_ = palsim::testing::runPalsim("generate " + (root_ / "seq.yaml").string() + " --out " +
                                           (root_ / "seq").string() + " --quiet");
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }
  static fs::path root_;
  static palsim::testing::CliRun generate_;
};
fs::path SequenceBag::root_;
palsim::testing::CliRun SequenceBag::generate_;

}  // namespace

TEST_F(SequenceBag, MessagesEqualTheEurocFiles) {
  const fs::path d = root_ / "seq";
  ASSERT_EQ(generate_.exit_code, 0) << generate_.out;
  ASSERT_TRUE(fs::exists(d / "manifest.yaml"));
  ASSERT_TRUE(fs::exists(d / "bag_sequence.bag"));
  EXPECT_FALSE(fs::exists(d / "bag_sequence.bag.tmp"));
  const auto cam = csvRows(d / "mav0/cam0/data.csv");
  const auto imu = csvRows(d / "mav0/imu0/data.csv");
  const auto gt = csvRows(d / "mav0/state_groundtruth_estimate0/data.csv");
  ASSERT_EQ(cam.size(), 15u);
  ASSERT_EQ(imu.size(), gt.size());

  rosbag::Bag bag(( d / "bag_sequence.bag").string(), rosbag::bagmode::Read);
  struct {
    std::string image = "/mindvision/mindvision/left/image_mono", imu = "/mavros/imu/data",
                groundtruth = "/palsim/groundtruth/pose";
  } topics;
  std::size_t n_img = 0, n_imu = 0, n_gt = 0;
  ros::Time last(0, 0);
  for (const rosbag::MessageInstance& m : rosbag::View(bag)) {
    ASSERT_GE(m.getTime(), last) << "messages must be in time order";
    last = m.getTime();
    if (m.getTopic() == topics.image) {
      const auto img = m.instantiate<sensor_msgs::Image>();
      ASSERT_TRUE(img);
      ASSERT_LT(n_img, cam.size());
      EXPECT_EQ(std::to_string(img->header.stamp.toNSec()), cam[n_img][0]);
      EXPECT_EQ(m.getTime(), img->header.stamp);
      EXPECT_EQ(img->encoding, "mono8");
      const cv::Mat png = cv::imread((d / "mav0/cam0/data" / cam[n_img][1]).string(), cv::IMREAD_UNCHANGED);
      ASSERT_EQ(int(img->width), png.cols);
      ASSERT_EQ(int(img->height), png.rows);
      EXPECT_TRUE(std::equal(img->data.begin(), img->data.end(), png.data)) << "frame " << n_img;
      ++n_img;
    } else if (m.getTopic() == topics.imu) {
      const auto s = m.instantiate<sensor_msgs::Imu>();
      ASSERT_TRUE(s);
      ASSERT_LT(n_imu, imu.size());
      const auto& row = imu[n_imu];
      EXPECT_EQ(std::to_string(s->header.stamp.toNSec()), row[0]);
      // Shortest round-trip decimals in the csv: the doubles are equal, not close.
      EXPECT_EQ(s->angular_velocity.x, std::stod(row[1]));
      EXPECT_EQ(s->angular_velocity.y, std::stod(row[2]));
      EXPECT_EQ(s->angular_velocity.z, std::stod(row[3]));
      EXPECT_EQ(s->linear_acceleration.x, std::stod(row[4]));
      EXPECT_EQ(s->linear_acceleration.y, std::stod(row[5]));
      EXPECT_EQ(s->linear_acceleration.z, std::stod(row[6]));
      EXPECT_EQ(s->orientation_covariance[0], -1.0);
      ++n_imu;
    } else if (m.getTopic() == topics.groundtruth) {
      const auto p = m.instantiate<geometry_msgs::PoseStamped>();
      ASSERT_TRUE(p);
      ASSERT_LT(n_gt, gt.size());
      const auto& row = gt[n_gt];
      EXPECT_EQ(std::to_string(p->header.stamp.toNSec()), row[0]);
      EXPECT_EQ(p->pose.position.x, std::stod(row[1]));
      EXPECT_EQ(p->pose.position.z, std::stod(row[3]));
      EXPECT_EQ(p->pose.orientation.w, std::stod(row[4]));
      EXPECT_EQ(p->pose.orientation.z, std::stod(row[7]));
      ++n_gt;
    } else {
      ADD_FAILURE() << "unexpected topic " << m.getTopic();
    }
  }
  EXPECT_EQ(n_img, cam.size());
  EXPECT_EQ(n_imu, imu.size());
  EXPECT_EQ(n_gt, gt.size());

  const palsim::rosbag_io::BagInfo info = palsim::rosbag_io::readBagInfo((d / "bag_sequence.bag").string());
  EXPECT_EQ(info.messages, cam.size() + imu.size() + gt.size());
  ASSERT_EQ(info.topics.size(), 3u);
  for (const auto& t : info.topics) {
    if (t.topic == topics.imu) {
      EXPECT_EQ(t.type, "sensor_msgs/Imu");
      EXPECT_NEAR(t.rate_hz, 200.0, 1e-6);
    }
    if (t.topic == topics.image) {
      EXPECT_EQ(t.type, "sensor_msgs/Image");
      EXPECT_NEAR(t.rate_hz, 10.0, 1e-6);
    }
  }
}

TEST_F(SequenceBag, BagInfoCliAndBrokenBags) {
  const fs::path bag = root_ / "seq/bag_sequence.bag";
  const auto ok = palsim::testing::runPalsim("bag info " + bag.string());
  ASSERT_EQ(ok.exit_code, 0) << ok.out;
  for (const char* s : {"/mavros/imu/data", "sensor_msgs/Imu", "sensor_msgs/Image", "geometry_msgs/PoseStamped",
                        "200.000 Hz", "duration:"})
    EXPECT_NE(ok.out.find(s), std::string::npos) << s << "\n" << ok.out;
  // Truncated: the first half of the file (no index); corrupt: garbage after a valid header line.
  std::ifstream in(bag, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::ofstream(root_ / "truncated.bag", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  std::ofstream(root_ / "corrupt.bag", std::ios::binary) << "#ROSBAG V2.0\n" << std::string(5000, '\x7f');
  for (const char* name : {"truncated.bag", "corrupt.bag", "missing.bag"}) {
    const auto r = palsim::testing::runPalsim("bag info " + (root_ / name).string());
    EXPECT_EQ(r.exit_code, 1) << name << ": " << r.out;
    EXPECT_NE(r.out.find(name), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("palsim: error:"), std::string::npos) << r.out;
  }
}
