// The estimator end to end on a short rendered sequence (the built-in room, the paper's PAL at half
// resolution, 12 s of handheld motion), scored against the exact ground truth: accuracy bounds,
// byte-identical reruns on 1 and 2 threads, and the conventions that a VIO most often gets wrong
// (the sign of td, T_body_cam inverted, the sign of gravity), each shown to break the bounds.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <random>
#include <opencv2/core/utility.hpp>
#include <string>

#include "sim/io/euroc.h"
#include "tests/sequence_fixture.h"
#include "trajectories/metrics.h"
#include "trajectories/trajectory_io.h"
#include "vio/estimator/sequence_vio.h"
#include "vio/frontend/sequence_frontend.h"

namespace fs = std::filesystem;
using namespace palsim;

namespace {

const char* kConfig = R"(name: estimator_test
seed: 5
scene: {room_texture_size: 1024}
calibration: PALSIM_SOURCE/config/calib/pal_640x480_camodocal.yaml
trajectory: {type: palvio_motion, duration_s: 12, seed: 6, yaw_rate_peak_radps: 1.2}
camera: {rate_hz: 30, spp: 1, write_depth: false}
)";

// A generated (cached) sequence and its ground truth.
void loadSequence(const char* name, const char* config, io::EurocSequence* seq, trajectories::PoseList* gt) {
  const fs::path dir = palsim::testing::cachedGeneratedSequence(name, config);
  *seq = io::readEurocSequence(dir.string());
  *gt = trajectories::readTumFile((dir / "groundtruth.tum").string());
}

// The bounds of a good run on the 12 s test sequences at 640x480.
struct EstimatorBounds {
  static constexpr double kMaxInitS = 2.0, kMaxAteM = 0.01, kMaxRpeTPct = 0.5, kMaxRpeRDegPerM = 0.15;
};

struct VioRun {
  vio::SequenceVioResult result;
  trajectories::EvalResult eval;
  bool scored = false;
  double init_s = NAN;  ///< time of the first initialization after the first image [s]
  int failures = 0;
  bool finite = true;
};

// The estimator over seq, its states checked for NaN, its trajectory scored against gt (when it
// has 30 poses at least).
VioRun runAndScore(const io::EurocSequence& seq, const trajectories::PoseList& gt, const vio::SequenceVioOptions& o) {
  VioRun r;
  r.result = vio::runVio(seq, o);
  trajectories::PoseList est;
  for (const vio::FrameResult& f : r.result.frames) {
    r.failures += f.status == vio::FrameStatus::kFailed;
    if (f.status == vio::FrameStatus::kInitialized && std::isnan(r.init_s))
      r.init_s = 1e-9 * double(f.t_ns - r.result.frames.front().t_ns);
    if (!f.has_state) continue;
    r.finite = r.finite && f.p_world_body.allFinite() && f.q_world_body.coeffs().allFinite() && f.v_world.allFinite();
    est.push_back({f.t_imu_ns, f.q_world_body.normalized(), f.p_world_body});
  }
  if (est.size() >= 30) {
    r.eval = trajectories::evaluate(gt, est);
    r.scored = true;
  }
  return r;
}

class EstimatorOnSequence : public ::testing::Test, public EstimatorBounds {
 protected:
  static void SetUpTestSuite() { loadSequence("estimator_test_v1", kConfig, &seq_, &gt_); }

  static VioRun run(const io::EurocSequence& seq, const vio::SequenceVioOptions& o = {}) {
    const VioRun r = runAndScore(seq, gt_, o);
    const std::size_t poses = r.scored ? r.eval.matches.size() : 0;
    std::printf("  ATE %.4f m, RPEt %.3f %%, RPEr %.4f deg/m, init after %.2f s, %d failures, %zu matched poses\n",
                r.scored ? r.eval.ate_m.rmse : NAN, r.scored ? r.eval.rpe_t_pct : NAN,
                r.scored ? r.eval.rpe_r_deg_per_m : NAN, r.init_s, r.failures, poses);
    return r;
  }

  // The bounds of a good run (the nominal one is far inside them; see the figures in vio/README.md).
  static bool withinBounds(const VioRun& r) {
    using B = EstimatorBounds;
    return r.scored && r.finite && r.failures == 0 && r.init_s <= B::kMaxInitS && r.eval.ate_m.rmse <= B::kMaxAteM &&
           r.eval.rpe_t_pct <= B::kMaxRpeTPct && r.eval.rpe_r_deg_per_m <= B::kMaxRpeRDegPerM;
  }

  static io::EurocSequence seq_;
  static trajectories::PoseList gt_;
};
io::EurocSequence EstimatorOnSequence::seq_;
trajectories::PoseList EstimatorOnSequence::gt_;

std::string dump(const vio::SequenceVioResult& r) {
  std::string s;
  char buf[512];
  for (const vio::FrameResult& f : r.frames) {
    std::snprintf(buf, sizeof buf, "%lld %s %d %d %a %a %a %a %a %a %a %a %a %a %a %a %a %a %a %a %d %d %d\n",
                  (long long)f.t_ns, vio::toString(f.status), int(f.keyframe), int(f.has_state), f.p_world_body.x(),
                  f.p_world_body.y(), f.p_world_body.z(), f.q_world_body.x(), f.q_world_body.y(), f.q_world_body.z(),
                  f.q_world_body.w(), f.v_world.x(), f.v_world.y(), f.v_world.z(), f.b_a.x(), f.b_a.y(), f.b_a.z(),
                  f.b_g.x(), f.b_g.y(), f.b_g.z(), f.features, f.features_neg, f.landmarks);
    s += buf;
  }
  return s;
}

TEST_F(EstimatorOnSequence, MeetsTheBoundsAgainstGroundTruth) {
  const VioRun r = run(seq_);
  EXPECT_TRUE(withinBounds(r));
  EXPECT_TRUE(r.finite);
  EXPECT_EQ(r.failures, 0);
  EXPECT_LE(r.init_s, kMaxInitS);
  ASSERT_TRUE(r.scored);
  EXPECT_LE(r.eval.ate_m.rmse, kMaxAteM);
  EXPECT_LE(r.eval.rpe_t_pct, kMaxRpeTPct);
  EXPECT_LE(r.eval.rpe_r_deg_per_m, kMaxRpeRDegPerM);
}

// Serial on one thread, pipelined (front end on its own thread) on two: the same bytes.
TEST_F(EstimatorOnSequence, ByteIdenticalOnOneAndTwoThreads) {
  const int threads = cv::getNumThreads();
  cv::setNumThreads(1);
  vio::SequenceVioOptions o;
  o.end_frame = 150;
  o.pipelined = false;
  const std::string a = dump(vio::runVio(seq_, o));
  cv::setNumThreads(2);
  o.pipelined = true;
  const std::string b = dump(vio::runVio(seq_, o));
  const std::string c = dump(vio::runVio(seq_, o));
  cv::setNumThreads(threads);
  EXPECT_NE(a.find("tracking"), std::string::npos);  // it initialized within the 150 frames
  EXPECT_EQ(a, b);
  EXPECT_EQ(b, c);
}

// Each broken convention must take the run outside the bounds the correct one meets.
TEST_F(EstimatorOnSequence, BrokenConventionsBreakTheBounds) {
  {
    SCOPED_TRACE("td with the wrong sign");
    io::EurocSequence s = seq_;
    s.td_s = -s.td_s;
    EXPECT_FALSE(withinBounds(run(s)));
  }
  {
    SCOPED_TRACE("T_body_cam inverted");
    io::EurocSequence s = seq_;
    s.T_body_cam = Eigen::Matrix4d(s.T_body_cam.inverse());
    EXPECT_FALSE(withinBounds(run(s)));
  }
  {
    SCOPED_TRACE("gravity sign (accelerometer negated)");
    io::EurocSequence s = seq_;
    for (io::ImuSample& x : s.imu) x.accel_mps2 = -x.accel_mps2;
    EXPECT_FALSE(withinBounds(run(s)));
  }
}

// The requirements of a run under a hard condition: no NaN in any state; either no failure and the
// trajectory within the nominal bounds times bound_scale, or every failure detected and reported
// with its reason, a re-initialization after the last one, and the trajectory from that re-
// initialization on (aligned on its own) within bound_scale times the nominal ATE.
void checkHardRun(const VioRun& r, const trajectories::PoseList& gt, double bound_scale) {
  EXPECT_TRUE(r.finite);
  ASSERT_TRUE(r.scored);
  if (r.failures == 0) {
    EXPECT_EQ(r.init_s <= EstimatorBounds::kMaxInitS, true);
    EXPECT_LE(r.eval.ate_m.rmse, bound_scale * EstimatorBounds::kMaxAteM);
    EXPECT_LE(r.eval.rpe_t_pct, bound_scale * EstimatorBounds::kMaxRpeTPct);
    EXPECT_LE(r.eval.rpe_r_deg_per_m, bound_scale * EstimatorBounds::kMaxRpeRDegPerM);
    return;
  }
  int last_failed = -1, reinit = -1;
  for (std::size_t k = 0; k < r.result.frames.size(); ++k) {
    const vio::FrameResult& f = r.result.frames[k];
    if (f.status == vio::FrameStatus::kFailed) {
      last_failed = int(k);
      reinit = -1;
      EXPECT_FALSE(f.message.empty());
      std::printf("    failure at frame %zu: %s\n", k, f.message.c_str());
    }
    if (f.status == vio::FrameStatus::kInitialized && last_failed >= 0 && reinit < 0) reinit = int(k);
  }
  ASSERT_GT(reinit, last_failed) << "no re-initialization after the last failure";
  trajectories::PoseList after;
  for (std::size_t k = std::size_t(reinit); k < r.result.frames.size(); ++k) {
    const vio::FrameResult& f = r.result.frames[k];
    if (f.has_state) after.push_back({f.t_imu_ns, f.q_world_body.normalized(), f.p_world_body});
  }
  ASSERT_GE(after.size(), 30u) << "too little trajectory after the re-initialization to score";
  const double ate_after = trajectories::evaluate(gt, after).ate_m.rmse;
  std::printf("    re-initialized at frame %d; ATE from there on (own alignment) %.4f m over %zu poses\n", reinit,
              ate_after, after.size());
  EXPECT_LE(ate_after, bound_scale * EstimatorBounds::kMaxAteM);
}

// Hard conditions made from the same sequence (real data is not this clean). For each: no NaN in any
// state, and either no failure with the trajectory within the nominal bounds (scaled where the
// condition itself costs accuracy), or a failure that is detected, reported and followed by a
// re-initialization. Frames inside an IMU gap are reported as skipped (one integration step has a
// singular covariance; it threw before). The figures are printed.
struct HardCase {
  const char* name;
  std::function<void(io::EurocSequence*)> make;
  double bound_scale = 1;  ///< the nominal bounds times this (see the jitter case)
  bool expect_skipped = false;  ///< frames inside an IMU gap are left out (status skipped), not failed
};

TEST_F(EstimatorOnSequence, HoldsUpUnderHardConditions) {
  const std::vector<HardCase> cases = {
      {"10 % of the frames dropped (every tenth image missing)",
       [](io::EurocSequence* s) {
         std::vector<io::EurocImage> kept;
         for (std::size_t k = 0; k < s->images.size(); ++k)
           if (k % 10 != 9) kept.push_back(s->images[k]);
         s->images = kept;
       }},
      {"an IMU gap of 0.2 s (samples missing from 5.0 s to 5.2 s after the first image)",
       [](io::EurocSequence* s) {
         const std::int64_t t0 = s->images.front().t_ns + 5'000'000'000, t1 = t0 + 200'000'000;
         std::vector<io::ImuSample> kept;
         for (const io::ImuSample& x : s->imu)
           if (x.t_ns < t0 || x.t_ns > t1) kept.push_back(x);
         s->imu = kept;
       },
       1.0, true},
      {"image stamps jittered (sigma 1 ms, the images rendered at the true times)",
       [](io::EurocSequence* s) {
         std::mt19937_64 rng(17);
         std::normal_distribution<double> n(0.0, 1e6);
         for (io::EurocImage& im : s->images) im.t_ns += std::llround(n(rng));
       },
       // The estimator takes the stamps as true: 1 ms at this profile's rotation rates (about 1 rad/s)
       // misplaces each frame by about 1 mrad, three times the bearing noise the factors are weighted
       // with (0.02 deg = 0.35 mrad), so errors about three times the nominal ones are what to expect.
       3.0},
  };
  for (const HardCase& c : cases) {
    SCOPED_TRACE(c.name);
    std::printf("  %s:\n", c.name);
    io::EurocSequence s = seq_;
    c.make(&s);
    const VioRun r = run(s);
    int skipped = 0;
    for (const vio::FrameResult& f : r.result.frames) skipped += f.status == vio::FrameStatus::kSkipped;
    if (skipped > 0) std::printf("    %d frame(s) skipped\n", skipped);
    EXPECT_EQ(skipped > 0, c.expect_skipped);
    checkHardRun(r, gt_, c.bound_scale);
  }
}

// Online time offset (truth: the sequence's -8 ms; PALVIO's camera lags its IMU about that much).
// Started at 0 and at +20 ms, the estimate must be within 1 ms of the truth from 5 s after the
// first image on (about 3.7 s after the initialization; measured: within 0.5 ms from 1 s after
// it), and the trajectory within the nominal bounds. Held fixed at the wrong start, the same runs
// are 8 and 28 ms off: the check fails when the estimation does nothing.
TEST_F(EstimatorOnSequence, EstimatesTheTimeOffsetOnline) {
  const double truth = seq_.td_s;
  ASSERT_NEAR(truth, -0.008, 1e-12);
  for (const double start : {0.0, 0.020}) {
    SCOPED_TRACE("td starts at " + std::to_string(start));
    std::printf("  td starts at %+.1f ms:\n", start * 1e3);
    io::EurocSequence s = seq_;
    s.td_s = start;
    vio::SequenceVioOptions o;
    o.estimator.estimate_td = true;
    const VioRun r = run(s, o);
    EXPECT_TRUE(withinBounds(r));
    const std::int64_t t_check = seq_.images.front().t_ns + 5'000'000'000;
    double worst = 0, last = NAN;
    int checked = 0;
    for (const vio::FrameResult& f : r.result.frames) {
      if (!f.has_state || f.t_ns < t_check) continue;
      worst = std::max(worst, std::abs(f.td_s - truth));
      last = f.td_s;
      ++checked;
    }
    std::printf("    td at the end %.3f ms; worst error from 5 s on %.3f ms over %d frames\n", last * 1e3, worst * 1e3,
                checked);
    EXPECT_GT(checked, 150);
    EXPECT_LE(worst, 0.001);
  }
}

}  // namespace

namespace {

// Half a second of black images in the middle (a camera dropout): the landmarks run out, the
// failure is detected and reported, the estimator re-initializes when the images come back, and the
// trajectory carries on from the last good pose (dead-reckoned through the IMU): no NaN, and the
// whole trajectory, one alignment for all of it, still within a few centimetres.
TEST_F(EstimatorOnSequence, RecoversFromACameraDropout) {
  std::vector<cv::Mat> images;
  const auto& cam = seq_.calibration->camera;
  for (std::size_t k = 0; k < seq_.images.size(); ++k) {
    cv::Mat img = vio::readFrontendImage(seq_.images[k].path, cam.width(), cam.height());
    if (k >= 150 && k < 165) img.setTo(0);
    images.push_back(img);
  }
  vio::SequenceVioOptions o;
  o.images = &images;
  const vio::SequenceVioResult r = vio::runVio(seq_, o);
  int failed_at = -1, reinit_at = -1;
  trajectories::PoseList est, after;
  for (std::size_t k = 0; k < r.frames.size(); ++k) {
    const vio::FrameResult& f = r.frames[k];
    if (f.status == vio::FrameStatus::kFailed && failed_at < 0) {
      failed_at = int(k);
      EXPECT_FALSE(f.message.empty());
      std::printf("  failure at frame %zu: %s\n", k, f.message.c_str());
    }
    if (f.status == vio::FrameStatus::kInitialized && failed_at >= 0 && reinit_at < 0) reinit_at = int(k);
    if (!f.has_state) continue;
    ASSERT_TRUE(f.p_world_body.allFinite() && f.q_world_body.coeffs().allFinite() && f.v_world.allFinite());
    est.push_back({f.t_imu_ns, f.q_world_body.normalized(), f.p_world_body});
    if (reinit_at >= 0) after.push_back(est.back());
  }
  ASSERT_GE(failed_at, 150);
  ASSERT_LT(failed_at, 170);
  ASSERT_GT(reinit_at, 165);
  EXPECT_EQ(r.inits.size(), 2u);
  // The window restarts with the first image after the dropout (frame 165) and needs a 1 s span of
  // keyframes (30 frames) before the first attempt: back within 2.5 s (measured: 1.9 s).
  EXPECT_GE(reinit_at, 165 + 30);
  EXPECT_LT(reinit_at, 165 + 75);
  const trajectories::EvalResult e_after = trajectories::evaluate(gt_, after);
  const trajectories::EvalResult e_all = trajectories::evaluate(gt_, est);
  std::printf("  re-initialized at frame %d; ATE after it %.4f m, whole trajectory %.4f m\n", reinit_at,
              e_after.ate_m.rmse, e_all.ate_m.rmse);
  EXPECT_LE(e_after.ate_m.rmse, kMaxAteM);
  // The dead-reckoned gap (about 1.5 s of IMU only) costs centimetres, not metres.
  EXPECT_LE(e_all.ate_m.rmse, 0.1);
}

}  // namespace

namespace {

// The lights dimmed for 2 s (a textureless stretch): from 4 s to 6 s after the first image every
// image is the rendered one at 5 % of its brightness with the sensor's read noise (1 DN) added again
// and quantized to 8 bits, so the texture's contrast sinks to a few DN, near the noise. Whether the
// estimator carries on through it or fails and re-initializes, checkHardRun's requirements hold.
TEST_F(EstimatorOnSequence, HoldsUpWhenTheLightsAreDimmed) {
  std::vector<cv::Mat> images;
  const auto& cam = seq_.calibration->camera;
  cv::RNG rng(23);
  int dimmed = 0;
  for (std::size_t k = 0; k < seq_.images.size(); ++k) {
    cv::Mat img = vio::readFrontendImage(seq_.images[k].path, cam.width(), cam.height());
    const double t = 1e-9 * double(seq_.images[k].t_ns - seq_.images.front().t_ns);
    if (t >= 4.0 && t < 6.0) {
      cv::Mat f, noise(img.size(), CV_32F);
      img.convertTo(f, CV_32F, 0.05);
      rng.fill(noise, cv::RNG::NORMAL, 0.0, 1.0);
      f += noise;
      f.convertTo(img, CV_8U);  // rounds and saturates
      ++dimmed;
    }
    images.push_back(img);
  }
  ASSERT_EQ(dimmed, 60);
  vio::SequenceVioOptions o;
  o.images = &images;
  const VioRun r = run(seq_, o);
  checkHardRun(r, gt_, 1.0);
}

// Hard conditions that need their own rendering: fast yaw, motion blur, a saturating gyroscope.
// Each is the 12 s test profile (640x480, 30 Hz) with one thing changed.
struct GeneratedCase {
  const char* name;
  const char* cache;
  const char* config;
  std::function<void(vio::SequenceVioOptions*)> options;
  /// The nominal bounds times this. 1 for fast yaw (the gyro-seeded KLT follows 4 rad/s, 7.6 deg a
  /// frame) and for the clipped gyroscope (an interval with a clipped sample weighs little once the
  /// range is known; without it the clipped stretch is integrated as if true, and a failure is
  /// allowed, to be reported and recovered from). 2 for the blur: a feature's centre stays put (the
  /// exposure is centred on the stamp), but a 2.6 deg smear (6 px here) flattens the gradients KLT
  /// aligns on, and its error grows with it (measured: ATE 10.9 mm against 5.7 mm for the same
  /// motion unblurred, the range-known saturation run).
  double bound_scale = 1;
};

void PrintTo(const GeneratedCase& c, std::ostream* os) { *os << c.name; }

class HardSequences : public ::testing::TestWithParam<GeneratedCase> {};

TEST_P(HardSequences, HoldUp) {
  const GeneratedCase& c = GetParam();
  std::printf("  %s:\n", c.name);
  io::EurocSequence seq;
  trajectories::PoseList gt;
  loadSequence(c.cache, c.config, &seq, &gt);
  vio::SequenceVioOptions o;
  if (c.options) c.options(&o);
  const VioRun r = runAndScore(seq, gt, o);
  std::printf("    ATE %.4f m, RPEt %.3f %%, RPEr %.4f deg/m, init after %.2f s, %d failures\n", r.eval.ate_m.rmse,
              r.eval.rpe_t_pct, r.eval.rpe_r_deg_per_m, r.init_s, r.failures);
  checkHardRun(r, gt, c.bound_scale);
}

const char* kYaw4Config = R"(name: hard_yaw4
seed: 5
scene: {room_texture_size: 1024}
calibration: PALSIM_SOURCE/config/calib/pal_640x480_camodocal.yaml
trajectory: {type: palvio_motion, duration_s: 12, seed: 6, yaw_rate_peak_radps: 4.0}
camera: {rate_hz: 30, spp: 1, write_depth: false}
)";
const char* kBlurConfig = R"(name: hard_blur
seed: 5
scene: {room_texture_size: 1024}
calibration: PALSIM_SOURCE/config/calib/pal_640x480_camodocal.yaml
trajectory: {type: palvio_motion, duration_s: 12, seed: 6, yaw_rate_peak_radps: 2.3}
camera: {rate_hz: 30, spp: 1, exposure_s: 0.02, blur_samples: 8, write_depth: false}
)";
const char* kSaturationConfig = R"(name: hard_saturation
seed: 5
scene: {room_texture_size: 1024}
calibration: PALSIM_SOURCE/config/calib/pal_640x480_camodocal.yaml
trajectory: {type: palvio_motion, duration_s: 12, seed: 6, yaw_rate_peak_radps: 2.3}
imu: {noise: {gyroscope_saturation_radps: 2.0}}
camera: {rate_hz: 30, spp: 1, write_depth: false}
)";

std::string hardCaseName(const ::testing::TestParamInfo<GeneratedCase>& p) {
  static const char* const names[] = {"Yaw4RadPerS", "MotionBlur", "GyroSaturatedRangeKnown", "GyroSaturatedRangeUnknown"};
  return names[p.index];
}

INSTANTIATE_TEST_SUITE_P(
    Estimator, HardSequences,
    ::testing::Values(
        GeneratedCase{"yaw at 4 rad/s", "hard_yaw4_v1", kYaw4Config, nullptr},
        GeneratedCase{"motion blur: 20 ms exposure at up to 2.3 rad/s", "hard_blur_v1", kBlurConfig, nullptr, 2.0},
        GeneratedCase{"gyroscope clipped at 2 rad/s (peaks 2.3), range given", "hard_saturation_v1", kSaturationConfig,
                      [](vio::SequenceVioOptions* o) { o->estimator.gyro_saturation_radps = 2.0; }},
        GeneratedCase{"gyroscope clipped at 2 rad/s (peaks 2.3), range not given", "hard_saturation_v1",
                      kSaturationConfig, nullptr}),
    hardCaseName);

}  // namespace

namespace {

// Online extrinsics on a well-excited profile (30 s, tilts up to 25 deg, yaw up to 1.5 rad/s):
// started 2 deg and 3 cm off, T_body_cam must be within 0.1 deg and 5 mm of the truth by the end.
const char* kExciteConfig = R"(name: extrinsic_test
seed: 7
scene: {room_texture_size: 1024}
calibration: PALSIM_SOURCE/config/calib/pal_640x480_camodocal.yaml
trajectory: {type: palvio_motion, duration_s: 30, seed: 8, yaw_rate_peak_radps: 1.5, max_tilt_deg: 25}
camera: {rate_hz: 30, spp: 1, write_depth: false}
)";

class ExtrinsicOnSequence : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { loadSequence("extrinsic_test_v1", kExciteConfig, &seq_, &gt_); }
  static io::EurocSequence seq_;
  static trajectories::PoseList gt_;
};
io::EurocSequence ExtrinsicOnSequence::seq_;
trajectories::PoseList ExtrinsicOnSequence::gt_;

struct ExtrinsicTrace {
  double rot_err_deg = NAN, trans_err_m = NAN;
  int failures = 0;
  double ate_m = NAN;
};

ExtrinsicTrace runExtrinsic(const io::EurocSequence& seq, const Eigen::Matrix4d& T_true,
                            const trajectories::PoseList& gt, const vio::SequenceVioOptions& o) {
  const vio::SequenceVioResult r = vio::runVio(seq, o);
  const Eigen::Quaterniond q_true(Eigen::Matrix3d(T_true.topLeftCorner<3, 3>()));
  const Eigen::Vector3d p_true = T_true.topRightCorner<3, 1>();
  ExtrinsicTrace t;
  trajectories::PoseList est;
  int k = 0;
  bool calibrated = false;
  for (const vio::FrameResult& f : r.frames) {
    t.failures += f.status == vio::FrameStatus::kFailed;
    if (f.extrinsic_rotation_calibrated && !calibrated)
      std::printf("    rotation calibrated at %.2f s, %.3f deg off\n", 1e-9 * double(f.t_ns - r.frames.front().t_ns),
                  f.q_body_cam.angularDistance(q_true) * 180 / M_PI);
    calibrated = f.extrinsic_rotation_calibrated;
    if (f.status == vio::FrameStatus::kInitialized)
      std::printf("    initialized at %.2f s\n", 1e-9 * double(f.t_ns - r.frames.front().t_ns));
    if (!f.has_state) continue;
    est.push_back({f.t_imu_ns, f.q_world_body.normalized(), f.p_world_body});
    t.rot_err_deg = f.q_body_cam.angularDistance(q_true) * 180 / M_PI;
    t.trans_err_m = (f.p_body_cam - p_true).norm();
    if (++k % 90 == 0)
      std::printf("    %5.1f s: rotation %.3f deg, translation %.1f mm off\n",
                  1e-9 * double(f.t_ns - r.frames.front().t_ns), t.rot_err_deg, t.trans_err_m * 1e3);
  }
  if (est.size() >= 30) t.ate_m = trajectories::evaluate(gt, est).ate_m.rmse;
  std::printf("  end: rotation %.4f deg, translation %.2f mm off; ATE %.4f m, %d failures\n", t.rot_err_deg,
              t.trans_err_m * 1e3, t.ate_m, t.failures);
  return t;
}

TEST_F(ExtrinsicOnSequence, RefinesAnExtrinsicThatIsOff) {
  io::EurocSequence s = seq_;
  const Eigen::Matrix3d dR = Eigen::AngleAxisd(2 * M_PI / 180, Eigen::Vector3d(1, 1, 1).normalized()).toRotationMatrix();
  s.T_body_cam.topLeftCorner<3, 3>() = Eigen::Matrix3d(seq_.T_body_cam.topLeftCorner<3, 3>()) * dR;
  s.T_body_cam.topRightCorner<3, 1>() += 0.03 * Eigen::Vector3d(1, -1, 1).normalized();
  vio::SequenceVioOptions o;
  o.estimator.estimate_extrinsic = true;
  const ExtrinsicTrace t = runExtrinsic(s, seq_.T_body_cam, gt_, o);
  EXPECT_EQ(t.failures, 0);
  EXPECT_LE(t.rot_err_deg, 0.1);
  EXPECT_LE(t.trans_err_m, 0.005);
}

TEST_F(ExtrinsicOnSequence, CalibratesTheRotationWhenNoneIsGiven) {
  io::EurocSequence s = seq_;
  s.T_body_cam = Eigen::Matrix4d::Identity();
  vio::SequenceVioOptions o;
  o.estimator.calibrate_extrinsic_rotation = true;
  const ExtrinsicTrace t = runExtrinsic(s, seq_.T_body_cam, gt_, o);
  EXPECT_EQ(t.failures, 0);
  EXPECT_LE(t.rot_err_deg, 0.1);
  EXPECT_LE(t.trans_err_m, 0.005);
}

}  // namespace
