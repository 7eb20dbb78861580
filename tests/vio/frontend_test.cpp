// The front end on a real rendered sequence (the built-in room at 640x480, the paper's PAL scaled):
// band and angular separation of every detection, determinism over thread counts, the gyro
// prediction at fast yaw, and bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/core/utility.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "sim/io/euroc.h"
#include "tests/sequence_fixture.h"
#include "tests/test_files.h"
#include "vio/frontend/sequence_frontend.h"

namespace fs = std::filesystem;
using namespace palsim;

namespace {

constexpr double kDeg = M_PI / 180;

// 1.5 s of fast handheld motion (yaw peaks at 2.2 rad/s), 20 Hz, 1 spp, at half the PAL's resolution.
const char* kConfig = R"(name: frontend_test
seed: 3
scene: {room_texture_size: 512}
calibration: PALSIM_SOURCE/config/calib/pal_640x480_camodocal.yaml
trajectory: {type: palvio_motion, duration_s: 1.5, seed: 4, yaw_rate_peak_radps: 2.2}
camera: {rate_hz: 20, spp: 1, write_depth: false}
)";

class FrontendOnSequence : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = palsim::testing::freshTempDir("palsim_frontend", "suite");
    const fs::path seq = palsim::testing::cachedGeneratedSequence("frontend_test_v1", kConfig);
    seq_ = io::readEurocSequence(seq.string());
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }
  static fs::path root_;
  static io::EurocSequence seq_;
};
fs::path FrontendOnSequence::root_;
io::EurocSequence FrontendOnSequence::seq_;

// Every output of every frame, doubles as hex floats: equal strings = bit-identical tracks.
std::string dump(const std::vector<vio::TrackedFrame>& frames) {
  std::string s;
  char buf[256];
  for (const vio::TrackedFrame& f : frames) {
    for (const vio::Feature& x : f.features) {
      std::snprintf(buf, sizeof buf, "%lld %lld %a %a %a %a %a %d %a %a %a\n", (long long)f.t_ns, (long long)x.id,
                    x.px.x(), x.px.y(), x.bearing.x(), x.bearing.y(), x.bearing.z(), x.age, x.bearing_velocity.x(),
                    x.bearing_velocity.y(), x.bearing_velocity.z());
      s += buf;
    }
    for (const vio::RejectedObservation& x : f.rejected) {
      std::snprintf(buf, sizeof buf, "%lld %lld %a %a removed %d\n", (long long)f.t_ns, (long long)x.id, x.px.x(), x.px.y(),
                    int(x.stage));
      s += buf;
    }
  }
  return s;
}

double thetaDeg(const Eigen::Vector3d& f) { return std::atan2(std::hypot(f.x(), f.y()), f.z()) / kDeg; }

TEST_F(FrontendOnSequence, DetectsInTheBandWithAngularSeparation) {
  ASSERT_TRUE(seq_.calibration.has_value());
  vio::SequenceFrontendOptions o;
  const vio::SequenceFrontendResult r = vio::runFrontend(seq_, o);
  ASSERT_EQ(r.frames.size(), seq_.images.size());
  const double lo = seq_.calibration->camera.thetaMinRad() / kDeg, hi = seq_.calibration->camera.thetaMaxRad() / kDeg;
  const double cos_sep = std::cos(o.tracker.min_separation_deg * kDeg);
  int neg = 0, total = 0;
  for (const vio::TrackedFrame& f : r.frames) {
    EXPECT_LE(int(f.features.size()), o.tracker.max_features);
    for (std::size_t i = 0; i < f.features.size(); ++i) {
      const vio::Feature& a = f.features[i];
      EXPECT_NEAR(a.bearing.norm(), 1, 1e-12);
      EXPECT_GE(thetaDeg(a.bearing), lo - 1e-9);
      EXPECT_LE(thetaDeg(a.bearing), hi + 1e-9);
      neg += a.bearing.z() < 0;
      ++total;
      // A new feature keeps the separation angle to every other feature of its frame.
      if (a.age == 1) {
        for (std::size_t j = 0; j < f.features.size(); ++j) {
          if (j == i) continue;
          EXPECT_LE(a.bearing.dot(f.features[j].bearing), cos_sep + 1e-12) << "feature " << a.id;
        }
      }
    }
  }
  // The room is textured all round: the front end fills the band and the negative plane holds its
  // share (an even density over the sphere in this band puts ~37 % there).
  EXPECT_GT(double(total) / double(r.frames.size()), 0.6 * o.tracker.max_features);
  EXPECT_GT(double(neg) / double(total), 0.25);
  std::printf("features per frame %.1f, negative plane %.1f %%\n", double(total) / double(r.frames.size()),
              100.0 * neg / total);
}

TEST_F(FrontendOnSequence, BandOptionHoldsForEveryFeature) {
  vio::SequenceFrontendOptions o;
  o.tracker.band_deg = {40.0, 90.0};
  const vio::SequenceFrontendResult r = vio::runFrontend(seq_, o);
  std::size_t n = 0;
  for (const vio::TrackedFrame& f : r.frames)
    for (const vio::Feature& a : f.features) {
      EXPECT_GE(thetaDeg(a.bearing), 40 - 1e-9);
      EXPECT_LE(thetaDeg(a.bearing), 90 + 1e-9);
      EXPECT_GE(a.bearing.z(), -1e-12);
      ++n;
    }
  EXPECT_GT(n, 0u);
}

TEST_F(FrontendOnSequence, SameTracksOnAnyThreadCount) {
  vio::SequenceFrontendOptions o;
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  const std::string one = dump(vio::runFrontend(seq_, o).frames);
  cv::setNumThreads(std::max(2, threads));
  const std::string two = dump(vio::runFrontend(seq_, o).frames);
  const std::string again = dump(vio::runFrontend(seq_, o).frames);
  cv::setNumThreads(threads);
  EXPECT_EQ(one, two);
  EXPECT_EQ(two, again);
  EXPECT_GT(one.size(), 1000u);
}

TEST_F(FrontendOnSequence, GyroPredictionKeepsTracksAtFastYaw) {
  // At 20 Hz and up to 2.2 rad/s the image turns by up to 6.3 deg a frame, ~30 px at the outer rim
  // of this half-resolution PAL. With a small window and no pyramid KLT cannot bridge that from the
  // old position; seeded with the gyro rotation it starts within the translation-induced motion.
  vio::SequenceFrontendOptions o;
  o.tracker.klt_window_px = 11;
  o.tracker.klt_levels = 0;
  auto survival = [&](bool gyro) {
    o.tracker.predict_with_gyro = gyro;
    const vio::SequenceFrontendResult r = vio::runFrontend(seq_, o);
    double lost = 0, before = 0;
    for (std::size_t k = 1; k < r.frames.size(); ++k) {
      lost += r.frames[k].lost_klt;
      before += double(r.frames[k - 1].features.size());
      if (gyro) {
        EXPECT_TRUE(r.frames[k].predicted) << "frame " << k;
      }
    }
    return lost / before;
  };
  const double with = survival(true), without = survival(false);
  std::printf("share of tracks KLT loses from one frame to the next: %.3f with the gyro seed, %.3f without\n", with,
              without);
  // Without the seed most tracks that turn farther than the window reaches are lost; with it KLT
  // only loses what leaves the band or fails the forward-backward check.
  EXPECT_LT(with, 0.05);
  EXPECT_GT(without, 4 * with);
}

TEST_F(FrontendOnSequence, BadImagesNameTheFileAndWhatWasExpected) {
  const fs::path dir = root_ / "bad";
  fs::create_directories(dir);
  const std::string small = (dir / "small.png").string(), color = (dir / "color.png").string();
  cv::imwrite(small, cv::Mat(100, 120, CV_8UC1, cv::Scalar(9)));
  cv::imwrite(color, cv::Mat(480, 640, CV_8UC3, cv::Scalar(1, 2, 3)));
  std::ofstream((dir / "junk.png").string()) << "not a png";
  auto message = [](const std::string& path) {
    try {
      vio::readFrontendImage(path, 640, 480);
    } catch (const vio::FrontendError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(small).find(small + ": expected 640x480"), std::string::npos) << message(small);
  EXPECT_NE(message(small).find("got 120x100"), std::string::npos) << message(small);
  EXPECT_NE(message(color).find("expected an 8-bit single-channel"), std::string::npos) << message(color);
  EXPECT_NE(message((dir / "junk.png").string()).find("junk.png: cannot read"), std::string::npos);
  EXPECT_NE(message((dir / "none.png").string()).find("none.png: cannot read"), std::string::npos);

  vio::Tracker tracker(seq_.calibration->camera, vio::TrackerOptions{});
  EXPECT_THROW(tracker.track(1, cv::Mat(480, 640, CV_16UC1)), vio::FrontendError);
  tracker.track(5, cv::Mat(480, 640, CV_8UC1, cv::Scalar(0)));
  EXPECT_THROW(tracker.track(5, cv::Mat(480, 640, CV_8UC1, cv::Scalar(0))), vio::FrontendError);  // stamp repeats
  vio::TrackerOptions bad;
  bad.klt_window_px = 20;
  try {
    bad.validate();
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("klt_window_px"), std::string::npos);
  }
}

// TUM-VI's *_16 exports: a 16-bit gray PNG reads as its high byte, whatever the low byte holds; a
// 16-bit colour image or one of another size is still an error naming the file.
TEST(FrontendImage, SixteenBitGrayReadsAsItsHighByte) {
  const fs::path dir = palsim::testing::freshTempDir("palsim_frontend_image", "sixteen");
  cv::Mat wide(48, 64, CV_16UC1), want(48, 64, CV_8UC1);
  for (int r = 0; r < wide.rows; ++r)
    for (int c = 0; c < wide.cols; ++c) {
      const int high = (r * 64 + c) % 256, low = (r * 31 + c * 17) % 256;  // every high byte, low bytes up to 255
      wide.at<std::uint16_t>(r, c) = std::uint16_t(high * 256 + low);
      want.at<std::uint8_t>(r, c) = std::uint8_t(high);
    }
  const std::string gray16 = (dir / "gray16.png").string(), color16 = (dir / "color16.png").string();
  ASSERT_TRUE(cv::imwrite(gray16, wide));
  ASSERT_TRUE(cv::imwrite(color16, cv::Mat(48, 64, CV_16UC3, cv::Scalar(1, 2, 3))));
  const cv::Mat got = vio::readFrontendImage(gray16, 64, 48);
  ASSERT_EQ(got.type(), CV_8UC1);
  EXPECT_EQ(cv::countNonZero(got != want), 0);
  // The same bytes as OpenCV's own 16 -> 8 bit reading of the file.
  EXPECT_EQ(cv::countNonZero(got != cv::imread(gray16, cv::IMREAD_GRAYSCALE)), 0);
  auto message = [](const std::string& path, int w, int h) {
    try {
      vio::readFrontendImage(path, w, h);
    } catch (const vio::FrontendError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message(color16, 64, 48).find(color16 + ": expected an 8-bit single-channel (gray) image, got 3 channel(s) of 16-bit"),
            std::string::npos)
      << message(color16, 64, 48);
  EXPECT_NE(message(gray16, 640, 480).find(gray16 + ": expected 640x480 pixels (the calibration's size), got 64x48"),
            std::string::npos)
      << message(gray16, 640, 480);
  fs::remove_all(dir);
}

}  // namespace
