// Sequence generation: the ground truth that ties renderer, lens, trajectory, extrinsic and IMU
// together (kinematic and photometric consistency), the dataset files, determinism, resume,
// slices and config errors.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "render/image_io.h"
#include "sim/io/calibration_io.h"
#include "sim/sequence/config.h"
#include "sim/sequence/dataset_writer.h"
#include "sim/sequence/generator.h"
#include "sim/sequence/imu_stream.h"
#include "trajectories/motion_generator.h"
#include "tests/test_files.h"
#include "trajectories/trajectory_io.h"

namespace fs = std::filesystem;
using namespace palsim;

namespace {

using palsim::testing::snapshot;

fs::path tempDir(const std::string& name) { return palsim::testing::freshTempDir("palsim_seq", name); }

// A short, cheap sequence: 1.2 s of fast motion, 10 Hz camera, 1 spp, small room textures.
const char* kShortConfig = R"(name: test_sequence
seed: 7
scene:
  room_texture_size: 512
trajectory:
  type: palvio_motion
  duration_s: 1.2
  seed: 3
  yaw_rate_peak_radps: 2.2
camera:
  rate_hz: 10
  spp: 1
  sensor: {gamma: 1.0, read_noise_dn: 0, electrons_per_dn: 0}
)";

fs::path writeConfig(const fs::path& dir, const std::string& text, const std::string& name = "seq.yaml") {
  const fs::path p = dir / name;
  std::ofstream(p) << text;
  return p;
}

sequence::SequenceConfig load(const fs::path& p, const sequence::ConfigOverrides& ov = {}) {
  return sequence::loadSequenceConfig(p.string(), PALSIM_SOURCE_DIR, ov);
}

sequence::GenerateOptions options(const fs::path& out) {
  sequence::GenerateOptions o;
  o.out_dir = out.string();
  o.data_dir = PALSIM_SOURCE_DIR;
  return o;
}

}  // namespace

// Dead-reckoning the noise-free IMU stream from the true initial state reproduces the ground truth:
// catches every frame, sign and gravity mistake between trajectory, specific force and the files.
TEST(KinematicConsistency, DeadReckoningNoiseFreeImuFollowsGroundTruth) {
  trajectories::PalvioMotionOptions mo;
  mo.duration_s = 12;
  mo.seed = 11;
  mo.yaw_rate_peak_radps = 2.2;
  const trajectories::Trajectory traj = trajectories::generatePalvioMotion(mo);
  sequence::ImuConfig ic;
  ic.noise.enabled = false;
  const sequence::ImuStream s = sequence::simulateImu(traj, ic);
  ASSERT_GT(s.ideal.size(), 2001u);
  // Noise off: measured equals ideal exactly.
  for (std::size_t i = 0; i < s.ideal.size(); ++i) {
    ASSERT_EQ(s.measured[i].gyro_radps, s.ideal[i].gyro_radps);
    ASSERT_EQ(s.measured[i].accel_mps2, s.ideal[i].accel_mps2);
  }
  // Classic RK4 over pairs of samples (step h = 2 dt, the middle sample is the half step).
  const Eigen::Vector3d g_world(0, 0, -ic.g_mps2);
  Eigen::Quaterniond q = s.truth[0].q_world_body;
  Eigen::Vector3d v = s.truth[0].v_world, p = s.truth[0].p_world_body;
  auto qdot = [](const Eigen::Quaterniond& qq, const Eigen::Vector3d& w) {
    const Eigen::Quaterniond d = qq * Eigen::Quaterniond(0, w.x(), w.y(), w.z());
    return Eigen::Vector4d(0.5 * d.coeffs());
  };
  auto add = [](const Eigen::Quaterniond& qq, const Eigen::Vector4d& d, double h) {
    return Eigen::Quaterniond(Eigen::Vector4d(qq.coeffs() + h * d));
  };
  const std::size_t steps = 10 * 200;  // 10 s at 200 Hz
  for (std::size_t k = 0; k + 2 <= steps; k += 2) {
    const double h = 1e-9 * double(s.ideal[k + 2].t_ns - s.ideal[k].t_ns);
    const Eigen::Vector3d w[3] = {s.ideal[k].gyro_radps, s.ideal[k + 1].gyro_radps, s.ideal[k + 2].gyro_radps};
    const Eigen::Vector3d f[3] = {s.ideal[k].accel_mps2, s.ideal[k + 1].accel_mps2, s.ideal[k + 2].accel_mps2};
    auto acc = [&](const Eigen::Quaterniond& qq, int i) { return Eigen::Vector3d(qq.normalized() * f[i] + g_world); };
    const Eigen::Vector4d kq1 = qdot(q, w[0]);
    const Eigen::Vector3d kv1 = acc(q, 0), kp1 = v;
    const Eigen::Quaterniond q2 = add(q, kq1, h / 2);
    const Eigen::Vector4d kq2 = qdot(q2, w[1]);
    const Eigen::Vector3d kv2 = acc(q2, 1), kp2 = v + h / 2 * kv1;
    const Eigen::Quaterniond q3 = add(q, kq2, h / 2);
    const Eigen::Vector4d kq3 = qdot(q3, w[1]);
    const Eigen::Vector3d kv3 = acc(q3, 1), kp3 = v + h / 2 * kv2;
    const Eigen::Quaterniond q4 = add(q, kq3, h);
    const Eigen::Vector4d kq4 = qdot(q4, w[2]);
    const Eigen::Vector3d kv4 = acc(q4, 2), kp4 = v + h * kv3;
    q = add(q, kq1 + 2 * kq2 + 2 * kq3 + kq4, h / 6).normalized();
    v += h / 6 * (kv1 + 2 * kv2 + 2 * kv3 + kv4);
    p += h / 6 * (kp1 + 2 * kp2 + 2 * kp3 + kp4);
  }
  const trajectories::KinematicState& gt = s.truth[steps];
  const double dp = (p - gt.p_world_body).norm();
  const double dq_deg = gt.q_world_body.angularDistance(q) * 180 / M_PI;
  std::printf("dead reckoning over 10 s: position error %.3g m, rotation error %.3g deg\n", dp, dq_deg);
  EXPECT_LT(dp, 5e-3);
  EXPECT_LT(dq_deg, 0.05);
}

TEST(ImuStream, SampleTimesAreExactNanoseconds) {
  const std::vector<std::int64_t> t = sequence::imuSampleTimes(1000, 1000 + 1'000'000'000, 200);
  ASSERT_EQ(t.size(), 201u);
  EXPECT_EQ(t[1] - t[0], 5'000'000);
  EXPECT_EQ(t.back(), 1000 + 1'000'000'000);
  const std::vector<std::int64_t> t3 = sequence::imuSampleTimes(0, 1'000'000'000, 300);
  EXPECT_EQ(t3[1], 3'333'333);  // round(1e9 / 300)
  EXPECT_EQ(t3[2], 6'666'667);
}

class GeneratedSequence : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = tempDir("suite");
    const fs::path cfg = writeConfig(root_, kShortConfig);
    config_ = load(cfg);
    summary_ = sequence::generateSequence(config_, options(root_ / "seq"));
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }
  static fs::path root_;
  static sequence::SequenceConfig config_;
  static sequence::GenerateSummary summary_;
};
fs::path GeneratedSequence::root_;
sequence::SequenceConfig GeneratedSequence::config_;
sequence::GenerateSummary GeneratedSequence::summary_;

TEST_F(GeneratedSequence, LayoutIsEurocAndComplete) {
  const fs::path d = root_ / "seq";
  EXPECT_TRUE(summary_.complete);
  for (const char* f : {"mav0/cam0/data.csv", "mav0/cam0/sensor.yaml", "mav0/imu0/data.csv", "mav0/imu0/data_noise_free.csv",
                        "mav0/imu0/sensor.yaml", "mav0/state_groundtruth_estimate0/data.csv", "groundtruth.tum",
                        "sequence.yaml", "manifest.yaml", "calib/cam0_camodocal.yaml", "calib/kalibr_camchain_imucam.yaml",
                        "calib/kalibr_imu.yaml", "calib/calib_results.txt"})
    EXPECT_TRUE(fs::exists(d / f)) << f;
  // 1.2 s at 10 Hz: the frames whose exposure fits inside the trajectory.
  EXPECT_EQ(summary_.frames_total, 12);
  std::ifstream csv(d / "mav0/cam0/data.csv");
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "#timestamp [ns],filename");
  int rows = 0;
  while (std::getline(csv, line)) {
    const std::string t = line.substr(0, line.find(','));
    EXPECT_EQ(line, t + "," + t + ".png");
    EXPECT_TRUE(fs::exists(d / "mav0/cam0/data" / (t + ".png")));
    EXPECT_TRUE(fs::exists(d / "mav0/cam0/depth" / (t + ".exr")));
    ++rows;
  }
  EXPECT_EQ(rows, summary_.frames_total);
  // No temporary files left.
  for (const auto& e : fs::recursive_directory_iterator(d)) EXPECT_NE(e.path().extension(), ".tmp") << e.path();
}

TEST_F(GeneratedSequence, GroundTruthFilesMatchTheTrajectoryExactly) {
  const fs::path d = root_ / "seq";
  const trajectories::Trajectory traj = trajectories::buildTrajectory(config_.trajectory);
  const trajectories::PoseList tum = trajectories::readTumFile((d / "groundtruth.tum").string());
  const trajectories::PoseList euroc = trajectories::readEurocGroundTruth((d / "mav0/state_groundtruth_estimate0/data.csv").string());
  ASSERT_EQ(tum.size(), std::size_t(summary_.imu_samples));
  ASSERT_EQ(euroc.size(), tum.size());
  for (std::size_t i = 0; i < tum.size(); i += 7) {
    ASSERT_EQ(tum[i].t_ns, euroc[i].t_ns);
    const trajectories::TimedPose x = traj.timedPose(tum[i].t_ns);
    // Shortest round-trip decimals: the files hold the trajectory's doubles exactly.
    EXPECT_EQ(tum[i].p_world_body, x.p_world_body);
    EXPECT_EQ(euroc[i].p_world_body, x.p_world_body);
    EXPECT_LT(tum[i].q_world_body.angularDistance(x.q_world_body), 1e-15);
  }
}

// Warping frame k into frame k+1 with its range map, the ground-truth poses, T_body_cam and the lens
// model lands on the same surface colour: renderer, lens, trajectory and extrinsic agree.
TEST_F(GeneratedSequence, PhotometricConsistencyBetweenFrames) {
  const fs::path d = root_ / "seq";
  const trajectories::Trajectory traj = trajectories::buildTrajectory(config_.trajectory);
  const io::Calibration calib = io::readCalibration(sequence::calibrationPath(config_, PALSIM_SOURCE_DIR));
  const std::vector<std::int64_t> stamps = sequence::cameraStamps(traj, config_, calib.camera.height());
  const std::int64_t td_ns = std::llround(config_.rig.td_s * 1e9);
  double worst_median = 0;
  for (std::size_t k : {std::size_t(2), std::size_t(7)}) {
    const std::string a = std::to_string(stamps[k]), b = std::to_string(stamps[k + 1]);
    const cv::Mat img_a = cv::imread((d / "mav0/cam0/data" / (a + ".png")).string(), cv::IMREAD_UNCHANGED);
    const cv::Mat img_b = cv::imread((d / "mav0/cam0/data" / (b + ".png")).string(), cv::IMREAD_UNCHANGED);
    int w = 0, h = 0;
    const std::vector<float> range_a = render::readExr((d / "mav0/cam0/depth" / (a + ".exr")).string(), &w, &h);
    const std::vector<float> range_b = render::readExr((d / "mav0/cam0/depth" / (b + ".exr")).string(), &w, &h);
    ASSERT_EQ(img_a.type(), CV_8UC1);
    const Eigen::Isometry3d T_w_ca = traj.pose(stamps[k] + td_ns) * config_.rig.T_body_cam;
    const Eigen::Isometry3d T_w_cb = traj.pose(stamps[k + 1] + td_ns) * config_.rig.T_body_cam;
    const Eigen::Isometry3d T_cb_ca = T_w_cb.inverse() * T_w_ca;
    std::vector<double> diffs;
    for (int v = 0; v < h; v += 2)
      for (int u = 0; u < w; u += 2) {
        const float r = range_a[std::size_t(v) * w + u];
        if (r <= 0) continue;
        Eigen::Vector3d f;
        if (!calib.camera.unproject(Eigen::Vector2d(u, v), &f)) continue;
        const Eigen::Vector3d X_b = T_cb_ca * (double(r) * f);
        Eigen::Vector2d px;
        if (!calib.camera.project(X_b, &px)) continue;
        const int u0 = int(std::floor(px.x())), v0 = int(std::floor(px.y()));
        if (u0 < 1 || v0 < 1 || u0 + 2 >= w || v0 + 2 >= h) continue;
        // Unoccluded: frame b's range at the landing pixel agrees with the warped distance (the four
        // neighbours all within 1 % + 1 cm, which also skips depth edges).
        bool visible = true;
        for (int dv = 0; dv < 2; ++dv)
          for (int du = 0; du < 2; ++du) {
            const float rb = range_b[std::size_t(v0 + dv) * w + u0 + du];
            if (rb <= 0 || std::abs(rb - X_b.norm()) > 0.01 + 0.01 * X_b.norm()) visible = false;
          }
        if (!visible) continue;
        const double fx = px.x() - u0, fy = px.y() - v0;
        auto at = [&](int uu, int vv) { return double(img_b.at<std::uint8_t>(vv, uu)); };
        const double gb = (1 - fy) * ((1 - fx) * at(u0, v0) + fx * at(u0 + 1, v0)) +
                          fy * ((1 - fx) * at(u0, v0 + 1) + fx * at(u0 + 1, v0 + 1));
        diffs.push_back(std::abs(gb - double(img_a.at<std::uint8_t>(v, u))));
      }
    ASSERT_GT(diffs.size(), 50000u);
    std::nth_element(diffs.begin(), diffs.begin() + diffs.size() / 2, diffs.end());
    const double med = diffs[diffs.size() / 2];
    std::printf("frames %zu -> %zu: %zu unoccluded pixels warped, median |difference| %.3f grey levels\n", k, k + 1,
                diffs.size(), med);
    worst_median = std::max(worst_median, med);
  }
  EXPECT_LE(worst_median, 2.0);
}

TEST_F(GeneratedSequence, RerunIsByteIdenticalAndResumeAfterLossEqualsCleanRun) {
  const fs::path d = root_ / "seq";
  const auto clean = snapshot(d);
  // A clean second run into another folder: byte-identical.
  const fs::path d2 = root_ / "seq2";
  sequence::generateSequence(config_, options(d2));
  EXPECT_TRUE(snapshot(d2) == clean);
  // Lose some frames (as a kill would: a PNG never renamed into place, a stray temporary file, no
  // manifest), then resume: the result equals the clean run.
  std::vector<fs::path> pngs;
  for (const auto& e : fs::directory_iterator(d2 / "mav0/cam0/data")) pngs.push_back(e.path());
  std::sort(pngs.begin(), pngs.end());
  fs::remove(pngs[3]);
  fs::remove(pngs[8]);
  std::ofstream(pngs[8].string() + ".tmp") << "half";
  fs::remove(d2 / "manifest.yaml");
  fs::remove(d2 / "mav0/cam0/data.csv");
  EXPECT_THROW(sequence::generateSequence(config_, options(d2)), sequence::ConfigError);  // needs --resume
  sequence::GenerateOptions r = options(d2);
  r.resume = true;
  const sequence::GenerateSummary s = sequence::generateSequence(config_, r);
  EXPECT_EQ(s.frames_rendered, 2);
  EXPECT_EQ(s.frames_skipped, summary_.frames_total - 2);
  EXPECT_TRUE(snapshot(d2) == clean);
}

TEST_F(GeneratedSequence, SlicesAndMergeEqualCleanRun) {
  const auto clean = snapshot(root_ / "seq");
  const fs::path d = root_ / "sliced";
  sequence::GenerateOptions a = options(d);
  a.frames = std::make_pair(std::int64_t(0), std::int64_t(5));
  const sequence::GenerateSummary sa = sequence::generateSequence(config_, a);
  EXPECT_FALSE(sa.complete);
  EXPECT_FALSE(fs::exists(d / "manifest.yaml"));
  sequence::GenerateOptions m = options(d);
  m.merge = true;
  try {
    sequence::generateSequence(config_, m);
    ADD_FAILURE() << "merge of an incomplete set must fail";
  } catch (const sequence::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("7 of 12 frames are missing (frame ranges 5:12)"), std::string::npos) << e.what();
  }
  sequence::GenerateOptions b = options(d);
  b.frames = std::make_pair(std::int64_t(5), std::int64_t(12));
  sequence::generateSequence(config_, b);  // the last slice completes the set itself
  const sequence::GenerateSummary sm = sequence::generateSequence(config_, m);
  EXPECT_TRUE(sm.complete);
  EXPECT_EQ(sm.frames_rendered, 0);
  EXPECT_TRUE(snapshot(d) == clean);
  sequence::GenerateOptions bad = options(d);
  bad.frames = std::make_pair(std::int64_t(3), std::int64_t(13));
  EXPECT_THROW(sequence::generateSequence(config_, bad), sequence::ConfigError);
}

TEST_F(GeneratedSequence, ADifferentConfigIsRefusedInAnExistingFolder) {
  sequence::SequenceConfig other = config_;
  other.camera.spp = 4;
  sequence::GenerateOptions r = options(root_ / "seq");
  r.resume = true;
  try {
    sequence::generateSequence(other, r);
    ADD_FAILURE() << "expected ConfigError";
  } catch (const sequence::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("holds a different sequence"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("spp"), std::string::npos) << e.what();
  }
}

TEST_F(GeneratedSequence, SequenceYamlReloadsToTheSameConfig) {
  const sequence::SequenceConfig again = load(root_ / "seq" / "sequence.yaml");
  EXPECT_EQ(sequence::configToYaml(again), sequence::configToYaml(config_));
}

// The LF-VIO config parses with OpenCV FileStorage, carries the estimator keys, and yields the same
// lens as the sequence's calibration (rays through both project within 0.01 px in the band).
TEST_F(GeneratedSequence, LfvioConfigDescribesTheSameLensAndRig) {
  const fs::path cfg = root_ / "seq/calib/lfvio_config.yaml";
  cv::FileStorage fsr(cfg.string(), cv::FileStorage::READ);
  ASSERT_TRUE(fsr.isOpened());
  EXPECT_EQ(std::string(fsr["model_type"]), "scaramuzza");
  EXPECT_EQ(std::string(fsr["imu_topic"]), "/mavros/imu/data");
  EXPECT_EQ(std::string(fsr["image_topic"]), "/mindvision/mindvision/left/image_mono");
  EXPECT_EQ(double(fsr["td"]), config_.rig.td_s);
  EXPECT_EQ(double(fsr["g_norm"]), config_.imu.g_mps2);
  cv::Mat R, t;
  fsr["extrinsicRotation"] >> R;
  fsr["extrinsicTranslation"] >> t;
  ASSERT_EQ(R.rows, 3);
  ASSERT_EQ(t.rows, 3);
  for (int r = 0; r < 3; ++r) {
    EXPECT_EQ(t.at<double>(r), config_.rig.T_body_cam.translation()(r));
    for (int c = 0; c < 3; ++c) EXPECT_EQ(R.at<double>(r, c), config_.rig.T_body_cam.linear()(r, c));
  }
  // VINS noise: ACC_N = sigma sqrt(2 / dt) (see sim/imu/imu_model.h).
  const double dt = 1.0 / config_.imu.rate_hz;
  EXPECT_NEAR(double(fsr["acc_n"]), config_.imu.noise.accelerometer_noise_density * std::sqrt(2 / dt), 1e-15);
  EXPECT_NEAR(double(fsr["gyr_w"]), config_.imu.noise.gyroscope_random_walk / std::sqrt(dt), 1e-15);
  for (const char* key : {"center_x", "center_y", "min_r", "max_r", "estimate_extrinsic", "estimate_td", "max_cnt"})
    EXPECT_FALSE(fsr[key].empty()) << key;

  const io::Calibration lf = io::readCamodocalYaml(cfg.string());
  const io::Calibration ref = io::readCalibration(sequence::calibrationPath(config_, PALSIM_SOURCE_DIR));
  EXPECT_NEAR(lf.camera.thetaMinRad(), ref.camera.thetaMinRad(), 1e-9);
  EXPECT_NEAR(lf.camera.thetaMaxRad(), ref.camera.thetaMaxRad(), 1e-9);
  double worst = 0;
  int n = 0;
  for (int i = 0; i <= 200; ++i)
    for (int k = 0; k < 72; ++k) {
      const double theta = ref.camera.thetaMinRad() + (ref.camera.thetaMaxRad() - ref.camera.thetaMinRad()) * i / 200.0;
      const double phi = 2 * M_PI * k / 72;
      const Eigen::Vector3d ray(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
      Eigen::Vector2d a, b;
      if (!ref.camera.project(ray, &a)) continue;
      ASSERT_TRUE(lf.camera.project(ray, &b));
      worst = std::max(worst, (a - b).norm());
      ++n;
    }
  std::printf("LF-VIO config vs sequence calibration: %d rays in the band, max %.3g px\n", n, worst);
  EXPECT_GT(n, 10000);
  EXPECT_LE(worst, 0.01);
}

TEST(SequenceConfig, ImuOnlyWritesImuAndGroundTruthWithoutImages) {
  const fs::path root = tempDir("imuonly");
  sequence::ConfigOverrides ov;
  ov.duration_s = 30;
  const sequence::SequenceConfig c = load(writeConfig(root, kShortConfig), ov);
  sequence::GenerateOptions o = options(root / "seq");
  o.imu_only = true;
  const sequence::GenerateSummary s = sequence::generateSequence(c, o);
  EXPECT_TRUE(s.complete);
  EXPECT_EQ(s.frames_total, 0);
  EXPECT_NEAR(s.duration_s, 30, 1e-9);
  EXPECT_GE(s.imu_samples, 30 * 200);
  EXPECT_FALSE(fs::exists(root / "seq/mav0/cam0"));
  EXPECT_TRUE(fs::exists(root / "seq/manifest.yaml"));
  fs::remove_all(root);
}

TEST(SequenceConfig, DefaultConfigLoads) {
  const sequence::SequenceConfig c = load(fs::path(PALSIM_SOURCE_DIR) / "config/sequences/palvio_default.yaml");
  EXPECT_EQ(c.camera.rate_hz, 30);
  EXPECT_EQ(c.imu.rate_hz, 200);
  EXPECT_DOUBLE_EQ(c.imu.g_mps2, 9.81007);
  EXPECT_DOUBLE_EQ(c.rig.td_s, -0.008);
  EXPECT_TRUE(c.rig.T_body_cam.isApprox(sequence::RigConfig::defaultBodyCam()));
  const trajectories::Trajectory t = trajectories::buildTrajectory(c.trajectory);
  EXPECT_NEAR(1e-9 * double(t.endNs() - t.startNs()), 60.0, 1e-6);
  EXPECT_NE(c.imu.seed, 0u);
  EXPECT_NE(c.camera.seed, c.imu.seed);
}

TEST(SequenceConfig, SeedOverrideChangesEveryStream) {
  const fs::path root = tempDir("seed");
  const fs::path p = writeConfig(root, kShortConfig);
  sequence::ConfigOverrides ov;
  ov.seed = 99;
  const sequence::SequenceConfig a = load(p), b = load(p, ov);
  EXPECT_EQ(b.seed, 99u);
  EXPECT_NE(a.imu.seed, b.imu.seed);
  EXPECT_NE(a.camera.seed, b.camera.seed);
  EXPECT_NE(trajectories::specToYaml(a.trajectory)["seed"].as<std::string>(),
            trajectories::specToYaml(b.trajectory)["seed"].as<std::string>());
  fs::remove_all(root);
}

struct BadConfigCase {
  const char* name;
  std::string text;
  std::vector<std::string> expected;  // substrings of the message
};

class BadConfig : public ::testing::TestWithParam<BadConfigCase> {};

TEST_P(BadConfig, ErrorNamesFileKeyAndExpectation) {
  const fs::path root = tempDir(std::string("bad_") + GetParam().name);
  const fs::path p = writeConfig(root, GetParam().text);
  try {
    const sequence::SequenceConfig c = load(p);
    // Some errors (a missing scene file) surface only when generating.
    sequence::generateSequence(c, options(root / "out"));
    ADD_FAILURE() << "expected an error";
  } catch (const sequence::ConfigError& e) {
    const std::string msg = e.what();
    for (const std::string& s : GetParam().expected) EXPECT_NE(msg.find(s), std::string::npos) << msg << "\n  lacks: " << s;
  }
  EXPECT_FALSE(fs::exists(root / "out" / "manifest.yaml"));
  fs::remove_all(root);
}

INSTANTIATE_TEST_SUITE_P(
    Sequence, BadConfig,
    ::testing::Values(
        BadConfigCase{"unknown_key", std::string(kShortConfig) + "camra:\n  rate_hz: 20\n",
                      {"seq.yaml:", "camra", "unknown key", "camera"}},
        BadConfigCase{"nested_unknown_key", "trajectory: builtin:palvio_id01\ncamera:\n  rate_hz: 20\n  sp: 2\n",
                      {"seq.yaml:4", "camera.sp", "unknown key", "spp"}},
        BadConfigCase{"wrong_type", "trajectory: builtin:palvio_id01\ncamera:\n  spp: four\n",
                      {"seq.yaml:3", "camera.spp", "expected an integer", "'four'"}},
        BadConfigCase{"bad_range", "trajectory: builtin:palvio_id01\nimu:\n  rate_hz: -5\n", {"imu.rate_hz", "expected"}},
        BadConfigCase{"missing_scene", "trajectory: builtin:palvio_id01\nscene:\n  path: nowhere/room.gltf\n",
                      {"nowhere/room.gltf"}},
        BadConfigCase{"missing_trajectory", "name: x\n", {"trajectory", "missing"}},
        BadConfigCase{"missing_calibration", "trajectory: builtin:palvio_id01\ncalibration: no_such_calib.yaml\n",
                      {"no_such_calib.yaml"}},
        BadConfigCase{"non_monotonic_waypoints",
                      "trajectory:\n  type: waypoints\n  waypoints:\n"
                      "    - {t_s: 0.0, p: [0, 0, 1.2], q_xyzw: [0, 0, 0, 1]}\n"
                      "    - {t_s: 1.0, p: [0.5, 0, 1.2], q_xyzw: [0, 0, 0, 1]}\n"
                      "    - {t_s: 0.5, p: [1.0, 0, 1.2], q_xyzw: [0, 0, 0, 1]}\n",
                      {"waypoint", "2"}},
        BadConfigCase{"both_noise_forms",
                      "trajectory: builtin:palvio_id01\nimu:\n  noise:\n    gyroscope_noise_density: 1e-4\n"
                      "    vins: {acc_n: 0.1, gyr_n: 0.01, acc_w: 0.001, gyr_w: 0.0001}\n",
                      {"imu.noise.vins", "not both"}},
        BadConfigCase{"not_a_rigid_transform",
                      "trajectory: builtin:palvio_id01\nrig:\n  T_body_cam: [2,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]\n",
                      {"rig.T_body_cam", "rigid"}}),
    [](const ::testing::TestParamInfo<BadConfigCase>& i) { return std::string(i.param.name); });
