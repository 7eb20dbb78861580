// vio/init: SfM on unit bearings + visual-inertial alignment, against the exact ground truth of a
// synthetic window.
//
// The window (makeWindow): a quintic-spline body trajectory (trajectories/, handheld-like: a
// 0.25 x 0.39 x 0.17 m box over the 1 s window, |v| <= 0.84 m/s, |a| <= 2.6 m/s², |ω| <= 51 deg/s,
// tilted ~25 deg and yawed), a camera with a non-identity T_body_cam (rotated 100 deg, 10 cm lever
// arm), points 2..8 m away in every direction around the camera path, observed when their bearing
// is in the PAL band 38.1..116.8 deg from the optical axis (config/calib/pal_camodocal.yaml), so
// bearings with z < 0 (38 % of the observations) and |z| < 0.05 (8 %) are ordinary. The IMU is
// sim/imu's model at 200 Hz on the spline's analytic ω and specific force with a gyro bias,
// pre-integrated between the frames by vio/imu at zero bias (as the estimator does before it knows
// any bias).
//
// Noise-free tolerances: the only errors left are the pre-integration's midpoint rule at h = 5 ms
// and the frame times falling between IMU samples (linear interpolation of the end samples), both
// O(h²). Measured (vio/init/README.md): gravity 3.1e-4 deg, scale 5.6e-5, velocity 4.4e-5 m/s,
// position 2.5e-5 m, b_g 5.3e-6 rad/s; halving h divides each by 4.0 (100 / 200 / 400 / 800 Hz:
// gravity 1.2e-3, 3.1e-4, 7.7e-5, 1.9e-5 deg), so they are the integration error and nothing else.
// The tests assert 10x the measured figures, far inside the brief's 0.1 deg / 0.5 %.
//
// Noisy tolerances (InitNoise): see the comment at that test.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/splitmix64.h"
#include "sim/imu/imu_model.h"
#include "tests/vio/geometry_scenes.h"
#include "trajectories/spline.h"
#include "vio/geometry/bearing.h"
#include "vio/imu/preintegration.h"
#include "vio/init/initializer.h"
#include "vio/init/sfm.h"

namespace palsim::vio {
namespace {

using testing::Band;
using testing::kDeg;

constexpr double kG = 9.81;
// The PAL band of config/calib/pal_camodocal.yaml (38.1 .. 116.8 deg from the optical axis).
const Band kPalBand{38.1 * kDeg, 116.8 * kDeg};
// Its part behind the image plane: every bearing has z < -0.03.
const Band kNegativeBand{92 * kDeg, 116.8 * kDeg};

struct WindowSpec {
  double translation = 1.0;  ///< scales the position excursion (0: the body stays put)
  double rotation = 1.0;     ///< scales the rotation excursion around the tilted start (0: none)
  bool lever_arm = true;     ///< p_body_cam = (0.05, -0.03, 0.08), or 0 (a pure rotation stays pure)
  int num_frames = 31;
  std::int64_t frame_spacing_ns = 33'333'333;  ///< 30 Hz
  Band band = kPalBand;
  int num_points = 300;
  double depth_scale = 1.0;      ///< points at depth_scale * (2 .. 8) m
  double bearing_sigma_rad = 0;  ///< angular noise per tangent axis
  bool imu_noise = false;        ///< sim/imu's default (EuRoC ADIS16448) densities and walks
  double imu_white_scale = 1, imu_walk_scale = 1;  ///< scale the white noise / the bias walks
  std::int64_t imu_period_ns = 5'000'000;          ///< 200 Hz
  Eigen::Vector3d b_g{0.012, -0.018, 0.009};       ///< true gyro turn-on bias [rad/s]
  std::uint64_t seed = 1;
};

struct Window {
  std::vector<InitFrame> frames;
  Eigen::Matrix3d R_body_cam;
  Eigen::Vector3d p_body_cam;
  // Truth per frame (world of the spline) and per point.
  std::vector<Eigen::Quaterniond> q_world_body;
  std::vector<Eigen::Vector3d> p_world_body, v_world;
  std::vector<Eigen::Vector3d> points_world;
  Eigen::Vector3d b_g_mean = Eigen::Vector3d::Zero();  ///< true gyro bias averaged over the window
  int num_observations = 0, num_negative = 0, num_near_zero = 0;
  int num_tracks = 0;        ///< points seen by at least two frames
  int num_triangulable = 0;  ///< ... with two rays at least 0.5 deg apart (InitOptions' default)
};

trajectories::Trajectory makeTrajectory(const WindowSpec& spec, std::int64_t t0_ns, std::int64_t t1_ns) {
  // Knots every 0.1 s, sampled from smooth functions at their centres (Greville abscissae).
  const std::int64_t dt_ns = 100'000'000;
  using Traj = trajectories::Trajectory;
  const int segments = int((t1_ns - t0_ns + dt_ns - 1) / dt_ns);
  const int knots = segments + Traj::kOrder - 1;
  const Eigen::Matrix3d R_tilt = (Eigen::AngleAxisd(40 * kDeg, Eigen::Vector3d::UnitZ()) *
                                  Eigen::AngleAxisd(20 * kDeg, Eigen::Vector3d::UnitX()) *
                                  Eigen::AngleAxisd(-15 * kDeg, Eigen::Vector3d::UnitY()))
                                     .toRotationMatrix();
  std::vector<Eigen::Quaterniond> q;
  std::vector<Eigen::Vector3d> p;
  for (int j = 0; j < knots; ++j) {
    const double t = 1e-9 * double(t0_ns) + (j + Traj::kKnotCentreOffset) * 1e-9 * double(dt_ns);
    const Eigen::Vector3d phi =
        spec.rotation * Eigen::Vector3d(0.30 * std::sin(2.0 * t), 0.25 * std::sin(2.7 * t + 0.5),
                                        0.40 * std::sin(1.5 * t + 1.0));
    const double a = phi.norm();
    const Eigen::Matrix3d R_phi =
        a > 0 ? Eigen::AngleAxisd(a, phi / a).toRotationMatrix() : Eigen::Matrix3d::Identity();
    q.emplace_back(R_tilt * R_phi);
    p.push_back(spec.translation * Eigen::Vector3d(0.30 * std::sin(2.5 * t), 0.20 * std::sin(3.1 * t + 1.0),
                                                   0.12 * std::sin(4.0 * t + 2.0)));
  }
  return Traj(t0_ns, dt_ns, q, p);
}

Window makeWindow(const WindowSpec& spec) {
  Window w;
  w.R_body_cam = Eigen::AngleAxisd(100 * kDeg, Eigen::Vector3d(1, 0.3, -0.2).normalized()).toRotationMatrix();
  w.p_body_cam = spec.lever_arm ? Eigen::Vector3d(0.05, -0.03, 0.08) : Eigen::Vector3d::Zero();
  const std::int64_t t_first = 200'000'000;  // the IMU starts at 0, the frames 0.2 s later
  const std::int64_t t_last = t_first + (spec.num_frames - 1) * spec.frame_spacing_ns;
  const std::int64_t t_imu_end = t_last + 100'000'000;
  const trajectories::Trajectory traj = makeTrajectory(spec, 0, t_imu_end);

  // IMU stream: sim/imu's model on the analytic ω and specific force.
  imu::ImuNoiseOptions noise;
  const double white = spec.imu_noise ? spec.imu_white_scale : 0,
               walk = spec.imu_noise ? spec.imu_walk_scale : 0;
  noise.gyroscope_noise_density *= white;
  noise.accelerometer_noise_density *= white;
  noise.gyroscope_random_walk *= walk;
  noise.accelerometer_random_walk *= walk;
  noise.gyroscope_bias_initial = spec.b_g;
  imu::ImuSimulator sim(noise, 1e9 / double(spec.imu_period_ns), spec.seed);
  std::vector<ImuSample> buffer;
  Eigen::Vector3d b_g_sum = Eigen::Vector3d::Zero();
  int b_g_count = 0;
  for (std::int64_t t = 0; t <= t_imu_end; t += spec.imu_period_ns) {
    const trajectories::KinematicState s = traj.state(t);
    imu::ImuBiases bias;
    const imu::ImuMeasurement m =
        sim.measure(t, s.omega_body, imu::specificForce(s.q_world_body, s.a_world, kG), &bias);
    buffer.push_back({t, m.accel_mps2, m.gyro_radps});
    if (t >= t_first && t <= t_last) {
      b_g_sum += bias.gyro_radps;
      ++b_g_count;
    }
  }
  w.b_g_mean = b_g_sum / b_g_count;

  // Points around the camera path, in every direction.
  SplitMix64 rng(spec.seed * 7919 + 13);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (int k = 0; k < spec.num_frames; ++k)
    centre += traj.pose(t_first + k * spec.frame_spacing_ns) * w.p_body_cam / spec.num_frames;
  for (int i = 0; i < spec.num_points; ++i)
    w.points_world.push_back(centre + spec.depth_scale * rng.uniform(2.0, 8.0) * testing::randomUnit(rng));

  const ImuNoise pre_noise;  // the pre-integration's covariance model (ADIS16448 defaults)
  for (int k = 0; k < spec.num_frames; ++k) {
    const std::int64_t t = t_first + k * spec.frame_spacing_ns;
    const trajectories::KinematicState s = traj.state(t);
    w.q_world_body.push_back(s.q_world_body);
    w.p_world_body.push_back(s.p_world_body);
    w.v_world.push_back(s.v_world);
    const Eigen::Matrix3d R_world_cam = s.q_world_body.toRotationMatrix() * w.R_body_cam;
    const Eigen::Vector3d p_world_cam = s.q_world_body * w.p_body_cam + s.p_world_body;
    InitFrame frame;
    frame.t_imu_ns = t;
    for (int i = 0; i < spec.num_points; ++i) {
      const Eigen::Vector3d f = (R_world_cam.transpose() * (w.points_world[i] - p_world_cam)).normalized();
      if (!spec.band.contains(f)) continue;
      w.num_negative += f.z() < 0;
      w.num_near_zero += std::abs(f.z()) < 0.05;
      ++w.num_observations;
      frame.features.emplace_back(
          i, spec.bearing_sigma_rad > 0 ? testing::perturb(rng, f, spec.bearing_sigma_rad) : f);
    }
    if (k > 0) {
      auto pre =
          std::make_shared<Preintegration>(Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), pre_noise);
      if (!pre->integrate(buffer, t - spec.frame_spacing_ns, t))
        throw std::logic_error("makeWindow: the IMU buffer does not cover a frame interval");
      frame.imu = pre;
    }
    w.frames.push_back(std::move(frame));
  }
  std::vector<std::vector<Eigen::Vector3d>> rays(spec.num_points);  // world-frame rays, per point
  for (int k = 0; k < spec.num_frames; ++k) {
    const Eigen::Vector3d c = w.q_world_body[k] * w.p_body_cam + w.p_world_body[k];
    for (const auto& [id, b] : w.frames[k].features) rays[id].push_back(w.points_world[id] - c);
  }
  for (const auto& r : rays) {
    if (r.size() < 2) continue;
    ++w.num_tracks;
    double max_angle = 0;
    for (std::size_t a = 0; a < r.size(); ++a)
      for (std::size_t b = a + 1; b < r.size(); ++b) max_angle = std::max(max_angle, angleRad(r[a], r[b]));
    w.num_triangulable += max_angle >= 0.5 * kDeg;
  }
  return w;
}

double yawOf(const Eigen::Matrix3d& R) { return std::atan2(R(1, 0), R(0, 0)); }

// Errors of an initialization against the truth, in the result's convention (the truth rotated by
// -yaw of frames[0]'s body and moved to its origin).
struct Errors {
  double gravity_deg = 0;   ///< angle between the true and the estimated gravity in body 0
  double rotation_deg = 0;  ///< max over frames of the attitude error
  double position_m = 0;    ///< max over frames
  double velocity_mps = 0;  ///< max over frames
  double scale_rel = 0;     ///< |s / s_true - 1|
  double b_g_radps = 0;     ///< |b_g - b_g_true|
  double landmark_rel = 0;  ///< median |X - X_true| / distance to frames[0]'s body
  double yaw0_rad = 0;      ///< |yaw of the estimated frames[0] body| (0 by convention)
};

Errors evaluate(const InitResult& r, const Window& w) {
  Errors e;
  const int n = int(w.frames.size());
  const Eigen::Matrix3d R_align =
      Eigen::AngleAxisd(-yawOf(w.q_world_body[0].toRotationMatrix()), Eigen::Vector3d::UnitZ())
          .toRotationMatrix();
  const Eigen::Vector3d p0 = w.p_world_body[0];
  const Eigen::Vector3d up_true = w.q_world_body[0].conjugate() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d up_est = r.q_world_body[0].conjugate() * Eigen::Vector3d::UnitZ();
  e.gravity_deg = angleRad(up_true, up_est) / kDeg;
  e.yaw0_rad = std::abs(yawOf(r.q_world_body[0].toRotationMatrix()));
  for (int k = 0; k < n; ++k) {
    const Eigen::Quaterniond q_true(R_align * w.q_world_body[k].toRotationMatrix());
    e.rotation_deg = std::max(e.rotation_deg, q_true.angularDistance(r.q_world_body[k]) / kDeg);
    e.position_m = std::max(e.position_m, (r.p_world_body[k] - R_align * (w.p_world_body[k] - p0)).norm());
    e.velocity_mps = std::max(e.velocity_mps, (r.v_world[k] - R_align * w.v_world[k]).norm());
  }
  auto camCentre = [&](int k) -> Eigen::Vector3d {
    return w.q_world_body[k] * w.p_body_cam + w.p_world_body[k];
  };
  const double s_true = (camCentre(n - 1) - camCentre(r.pair_frame)).norm();
  e.scale_rel = std::abs(r.scale / s_true - 1);
  e.b_g_radps = (r.b_g - w.b_g_mean).norm();
  std::vector<double> rel;
  for (const auto& [id, X] : r.landmarks_world) {
    const Eigen::Vector3d X_true = R_align * (w.points_world[id] - p0);
    rel.push_back((X - X_true).norm() / X_true.norm());
  }
  if (!rel.empty()) {
    std::nth_element(rel.begin(), rel.begin() + rel.size() / 2, rel.end());
    e.landmark_rel = rel[rel.size() / 2];
  }
  return e;
}

void print(const char* what, const InitResult& r, const Errors& e) {
  std::printf(
      "%s: pair %d (%.2f deg), %zu landmarks, BA %d it, rms %.2e rad, |g|lin %.4f, gravity %.2e deg, "
      "rotation %.2e deg, position %.2e m, velocity %.2e m/s, scale %.2e, b_g %.2e rad/s, landmarks %.2e\n",
      what, r.pair_frame, r.pair_parallax_deg, r.landmarks_world.size(), r.ba_iterations, r.ba_rms_rad,
      r.g_norm_linear, e.gravity_deg, e.rotation_deg, e.position_m, e.velocity_mps, e.scale_rel, e.b_g_radps,
      e.landmark_rel);
}

InitResult run(const Window& w, const InitOptions& o = InitOptions()) {
  return initialize(w.frames, w.R_body_cam, w.p_body_cam, o);
}

// ---- Noise-free: every state to the integration error -----------------------------------------

// 10x the figures measured on the 31-frame window (header comment).
void expectNoiseFreeBounds(const Errors& e) {
  EXPECT_LT(e.gravity_deg, 3e-3);
  EXPECT_LT(e.scale_rel, 6e-4);
  EXPECT_LT(e.rotation_deg, 3e-3);
  EXPECT_LT(e.position_m, 3e-4);
  EXPECT_LT(e.velocity_mps, 5e-4);
  EXPECT_LT(e.b_g_radps, 6e-5);
}

TEST(InitNoiseFree, RecoversGravityScaleVelocitiesBiasAndPoses) {
  const Window w = makeWindow(WindowSpec{});
  // The scene has what it should: z < 0 and |z| < 0.05 bearings, ~190 features per frame.
  EXPECT_GT(w.num_negative, w.num_observations / 3);
  EXPECT_GT(w.num_near_zero, w.num_observations / 50);
  const InitResult r = run(w);
  ASSERT_TRUE(r.ok) << r.reason;
  const Errors e = evaluate(r, w);
  print("noise-free 31 frames", r, e);
  EXPECT_EQ(r.pair_frame, 0);
  EXPECT_LT(e.yaw0_rad, 1e-12);
  EXPECT_EQ(r.p_world_body[0], Eigen::Vector3d::Zero());
  EXPECT_EQ(r.b_a, Eigen::Vector3d::Zero());
  expectNoiseFreeBounds(e);
  EXPECT_LT(e.landmark_rel, 6e-4);
  EXPECT_LT(r.ba_rms_rad, 1e-8);
  // Every point seen with 0.5 deg of parallax is triangulated and kept.
  EXPECT_EQ(int(r.landmarks_world.size()), w.num_triangulable);
  EXPECT_GT(w.num_triangulable, w.num_tracks * 9 / 10);
}

TEST(InitNoiseFree, KeyframeWindowOfElevenFrames) {
  // The estimator's window: window_size + 1 = 11 frames, here 0.1 s apart (1 s).
  WindowSpec spec;
  spec.num_frames = 11;
  spec.frame_spacing_ns = 100'000'000;
  const Window w = makeWindow(spec);
  const InitResult r = run(w);
  ASSERT_TRUE(r.ok) << r.reason;
  const Errors e = evaluate(r, w);
  print("noise-free 11 frames", r, e);
  expectNoiseFreeBounds(e);
}

TEST(InitNoiseFree, AllPointsBehindTheImagePlane) {
  WindowSpec spec;
  spec.band = kNegativeBand;
  spec.num_points = 900;
  const Window w = makeWindow(spec);
  EXPECT_EQ(w.num_negative, w.num_observations);
  const InitResult r = run(w);
  ASSERT_TRUE(r.ok) << r.reason;
  const Errors e = evaluate(r, w);
  print("noise-free, all z < 0", r, e);
  expectNoiseFreeBounds(e);
}

TEST(InitSfm, NoiseFreePosesAndPointsAreTheTruthUpToScale) {
  const Window w = makeWindow(WindowSpec{});
  const SfmResult s = solveSfm(w.frames, InitOptions());
  ASSERT_TRUE(s.ok) << s.reason;
  const int l = s.pair_frame, last = int(w.frames.size()) - 1;
  auto R_world_cam = [&](int k) -> Eigen::Quaterniond {
    return (w.q_world_body[k] * Eigen::Quaterniond(w.R_body_cam)).normalized();
  };
  auto c_world = [&](int k) -> Eigen::Vector3d {
    return w.q_world_body[k] * w.p_body_cam + w.p_world_body[k];
  };
  const double unit = (c_world(last) - c_world(l)).norm();
  EXPECT_NEAR(s.p_l_cam[last].norm(), 1.0, 1e-12);  // the gauge
  for (int k = 0; k <= last; ++k) {
    const Eigen::Quaterniond q_l_cam_true = R_world_cam(l).conjugate() * R_world_cam(k);
    const Eigen::Vector3d p_l_cam_true = R_world_cam(l).conjugate() * (c_world(k) - c_world(l)) / unit;
    EXPECT_LT(q_l_cam_true.angularDistance(s.q_l_cam[k]), 1e-9) << "frame " << k;
    EXPECT_LT((p_l_cam_true - s.p_l_cam[k]).norm(), 1e-9) << "frame " << k;
  }
  for (const auto& [id, X] : s.points_l) {
    const Eigen::Vector3d X_true = R_world_cam(l).conjugate() * (w.points_world[id] - c_world(l)) / unit;
    EXPECT_LT((X - X_true).norm(), 1e-8 * X_true.norm()) << "point " << id;
  }
}

// ---- Noise --------------------------------------------------------------------------------------

// Bearing noise 0.02 deg per tangent axis (the tracker's measured noise) and the EuRoC ADIS16448 IMU
// (sim/imu defaults: white 1.7e-4 rad/s/√Hz and 2e-3 m/s²/√Hz, bias walks 1.9e-5 and 3e-3), on the
// 31-frame 30 Hz window and on the 11-frame keyframe window, 8 seeds each.
//
// Where the errors come from (RMS over 20 other seeds, 31 frames; README "Noise" has the table):
//  - accelerometer white noise averaged over the T = 1 s window: tilt √2 σ_a / (g √T) = 0.017 deg;
//    the gyro's white noise rotates the integrated specific force by ~σ_g √T = 1.7e-4 rad (0.01
//    deg) and sets b_g to √3 σ_g / √T = 2.9e-4 rad/s. Measured with the white noise alone: gravity
//    0.027 deg, b_g 2.5e-4 rad/s, scale 1.25e-3.
//  - the accelerometer bias walk, which the alignment cannot see (b_a = 0): b_a ~ σ_w √t over the
//    0.2 .. 1.2 s since the stream began, tilt √2 σ_w √0.7 s / g = 0.021 deg. Measured alone:
//    0.022 deg, scale 1.2e-3.
//  - the bearings: gravity 0.013 deg, scale 1.2e-3, velocity 1.5e-3 m/s (measured alone).
//  Together: gravity 0.035 deg, scale 2.4e-3, b_g 2.7e-4 rad/s, velocity (max over frames) 3.3e-3
//  m/s, position (max) 1.25e-3 m, attitude (max) 0.040 deg, landmarks (median relative) 2.6e-3; the
//  11-frame window measures the same within 15 % (b_g 2.8e-4, landmarks 3.0e-3).
// Bound = 4x the larger RMS of the two windows, rounded up: a 1-D Gaussian error exceeds 4σ with
// probability 6e-5, the 2-D gravity error (Rayleigh with that RMS) with exp(-16); over 16 trials
// and 7 quantities, a correct implementation would fail on fewer than 1 % of seed sets. (The seeds
// are fixed, so the test itself is deterministic; the maxima over the 8 seeds here are 1.4-2.3x
// the RMS.)
TEST(InitNoise, NoisyBearingsAndImuStayWithinFourTimesTheMeasuredRms) {
  for (const int num_frames : {31, 11}) {
    Errors worst;
    for (std::uint64_t seed = 1; seed <= 8; ++seed) {
      WindowSpec spec;
      spec.num_frames = num_frames;
      spec.frame_spacing_ns = num_frames == 31 ? 33'333'333 : 100'000'000;
      spec.bearing_sigma_rad = 0.02 * kDeg;
      spec.imu_noise = true;
      spec.seed = seed;
      const Window w = makeWindow(spec);
      const InitResult r = run(w);
      ASSERT_TRUE(r.ok) << num_frames << " frames, seed " << seed << ": " << r.reason;
      const Errors e = evaluate(r, w);
      print((std::to_string(num_frames) + " frames, noisy seed " + std::to_string(seed)).c_str(), r, e);
      worst.gravity_deg = std::max(worst.gravity_deg, e.gravity_deg);
      worst.scale_rel = std::max(worst.scale_rel, e.scale_rel);
      worst.b_g_radps = std::max(worst.b_g_radps, e.b_g_radps);
      worst.velocity_mps = std::max(worst.velocity_mps, e.velocity_mps);
      worst.position_m = std::max(worst.position_m, e.position_m);
      worst.rotation_deg = std::max(worst.rotation_deg, e.rotation_deg);
      worst.landmark_rel = std::max(worst.landmark_rel, e.landmark_rel);
      // The BA's RMS angular error estimates the bearing noise: sqrt(2) σ for a 2-D residual, less
      // the fitted degrees of freedom (6 per frame, 3 per point: ~1.30 σ here).
      EXPECT_GT(r.ba_rms_rad, 1.2 * spec.bearing_sigma_rad);
      EXPECT_LT(r.ba_rms_rad, 1.45 * spec.bearing_sigma_rad);
    }
    std::printf(
        "%d frames, worst of 8: gravity %.3f deg, scale %.2e, b_g %.2e rad/s, velocity %.2e m/s, "
        "position %.2e m, rotation %.3f deg, landmarks %.2e\n",
        num_frames, worst.gravity_deg, worst.scale_rel, worst.b_g_radps, worst.velocity_mps, worst.position_m,
        worst.rotation_deg, worst.landmark_rel);
    EXPECT_LT(worst.gravity_deg, 0.15);
    EXPECT_LT(worst.scale_rel, 1e-2);
    EXPECT_LT(worst.b_g_radps, 1.2e-3);
    EXPECT_LT(worst.velocity_mps, 1.4e-2);
    EXPECT_LT(worst.position_m, 5e-3);
    EXPECT_LT(worst.rotation_deg, 0.16);
    EXPECT_LT(worst.landmark_rel, 1.2e-2);
  }
}

// Gross outliers that the front end let through: 5 % of all observations moved by 2 deg per axis
// (~2.5 deg). The RANSACs (two-view 0.5 deg, PnP 1 deg), the Huber loss and the removal of
// observations above 0.5 deg after the BA keep the errors within the bounds of the clean runs above.
TEST(InitNoise, OutlierObservationsDoNotMoveTheResult) {
  WindowSpec spec;
  spec.num_frames = 11;
  spec.frame_spacing_ns = 100'000'000;
  spec.bearing_sigma_rad = 0.02 * kDeg;
  spec.imu_noise = true;
  Window w = makeWindow(spec);
  SplitMix64 rng(2024);
  int corrupted = 0;
  for (InitFrame& f : w.frames) {
    for (auto& [id, b] : f.features) {
      if (rng.uniform01() >= 0.05) continue;
      b = testing::perturb(rng, b, 2 * kDeg);
      ++corrupted;
    }
  }
  ASSERT_GT(corrupted, 50);
  const InitResult r = run(w);
  ASSERT_TRUE(r.ok) << r.reason;
  const Errors e = evaluate(r, w);
  print("5 % outliers", r, e);
  EXPECT_LT(e.gravity_deg, 0.15);
  EXPECT_LT(e.scale_rel, 1e-2);
  EXPECT_LT(e.b_g_radps, 1.2e-3);
  EXPECT_LT(e.velocity_mps, 1.4e-2);
  EXPECT_LT(r.ba_rms_rad, 1.45 * spec.bearing_sigma_rad);  // the outliers are out of the final BA
}

// ---- Too little motion: an answer, not a crash --------------------------------------------------

TEST(InitFailure, PureRotationIsRejectedForParallax) {
  WindowSpec spec;
  spec.translation = 0;
  spec.lever_arm = false;  // the camera centre stays put
  spec.bearing_sigma_rad = 0.02 * kDeg;
  const Window w = makeWindow(spec);
  const InitResult r = run(w);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.reason.find("parallax"), std::string::npos) << r.reason;
  EXPECT_LT(r.max_parallax_deg, 0.1);  // the noise: ~sqrt(pi) σ = 0.035 deg
  std::printf("pure rotation: %s\n", r.reason.c_str());
}

TEST(InitFailure, StaticIsRejectedForParallax) {
  WindowSpec spec;
  spec.translation = 0;
  spec.rotation = 0;
  spec.bearing_sigma_rad = 0.02 * kDeg;
  spec.imu_noise = true;
  const Window w = makeWindow(spec);
  const InitResult r = run(w);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.reason.find("parallax"), std::string::npos) << r.reason;
  std::printf("static: %s\n", r.reason.c_str());
}

TEST(InitFailure, WindowTooShortOrNoCommonFeatures) {
  Window w = makeWindow(WindowSpec{});
  std::vector<InitFrame> three(w.frames.begin(), w.frames.begin() + 3);
  InitResult r = initialize(three, w.R_body_cam, w.p_body_cam, InitOptions());
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.reason.find("at least 4"), std::string::npos) << r.reason;
  // The last frame re-numbered: no track in common with any other frame.
  for (auto& [id, f] : w.frames.back().features) id += 100000;
  r = run(w);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.reason.find("in common"), std::string::npos) << r.reason;
}

// ---- Determinism --------------------------------------------------------------------------------

template <typename T>
bool sameBits(const T& a, const T& b) {
  return std::memcmp(&a, &b, sizeof(T)) == 0;
}

TEST(InitDeterminism, RerunsAreBitIdentical) {
  WindowSpec spec;
  spec.bearing_sigma_rad = 0.02 * kDeg;
  spec.imu_noise = true;
  spec.seed = 5;
  const Window w = makeWindow(spec);
  const InitResult a = run(w), b = run(w);
  ASSERT_TRUE(a.ok) << a.reason;
  ASSERT_TRUE(b.ok);
  EXPECT_TRUE(sameBits(a.scale, b.scale));
  EXPECT_TRUE(sameBits(a.b_g, b.b_g));
  ASSERT_EQ(a.q_world_body.size(), b.q_world_body.size());
  for (std::size_t k = 0; k < a.q_world_body.size(); ++k) {
    EXPECT_TRUE(sameBits(a.q_world_body[k].coeffs(), b.q_world_body[k].coeffs())) << k;
    EXPECT_TRUE(sameBits(a.p_world_body[k], b.p_world_body[k])) << k;
    EXPECT_TRUE(sameBits(a.v_world[k], b.v_world[k])) << k;
  }
  ASSERT_EQ(a.landmarks_world.size(), b.landmarks_world.size());
  for (auto ia = a.landmarks_world.begin(), ib = b.landmarks_world.begin(); ia != a.landmarks_world.end();
       ++ia, ++ib) {
    EXPECT_EQ(ia->first, ib->first);
    EXPECT_TRUE(sameBits(ia->second, ib->second)) << ia->first;
  }
}

// ---- Bad options and bad input ------------------------------------------------------------------

void expectThrowNaming(const InitOptions& o, const std::string& field) {
  try {
    o.validate();
    ADD_FAILURE() << field << ": no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
  }
}

TEST(InitOptionsValidate, BadValuesNameTheField) {
  EXPECT_NO_THROW(InitOptions().validate());
  auto with = [](auto set) {
    InitOptions o;
    set(o);
    return o;
  };
  expectThrowNaming(with([](InitOptions& o) { o.min_parallax_deg = 0; }), "min_parallax_deg");
  expectThrowNaming(with([](InitOptions& o) { o.min_parallax_deg = NAN; }), "min_parallax_deg");
  expectThrowNaming(with([](InitOptions& o) { o.min_common_features = 7; }), "min_common_features");
  expectThrowNaming(with([](InitOptions& o) { o.ransac_threshold_deg = -1; }), "ransac_threshold_deg");
  expectThrowNaming(with([](InitOptions& o) { o.pnp_threshold_deg = 90; }), "pnp_threshold_deg");
  expectThrowNaming(with([](InitOptions& o) { o.min_triangulation_parallax_deg = -0.1; }),
                    "min_triangulation_parallax_deg");
  expectThrowNaming(with([](InitOptions& o) { o.min_sfm_points = 5; }), "min_sfm_points");
  expectThrowNaming(with([](InitOptions& o) { o.min_pnp_inliers = 0; }), "min_pnp_inliers");
  expectThrowNaming(with([](InitOptions& o) { o.bearing_sigma_rad = 0; }), "bearing_sigma_rad");
  expectThrowNaming(with([](InitOptions& o) { o.huber_sigmas = INFINITY; }), "huber_sigmas");
  expectThrowNaming(with([](InitOptions& o) { o.ba_max_iterations = 0; }), "ba_max_iterations");
  expectThrowNaming(with([](InitOptions& o) { o.g_norm = -9.81; }), "g_norm");
  expectThrowNaming(with([](InitOptions& o) { o.max_g_norm_error = -1; }), "max_g_norm_error");
  // initialize() validates too.
  const Window w = makeWindow(WindowSpec{});
  EXPECT_THROW(initialize(w.frames, w.R_body_cam, w.p_body_cam,
                          with([](InitOptions& o) { o.ba_max_iterations = -3; })),
               std::invalid_argument);
}

void expectInputThrow(const std::vector<InitFrame>& frames, const Eigen::Matrix3d& R,
                      const Eigen::Vector3d& p, const std::string& needle) {
  try {
    initialize(frames, R, p, InitOptions());
    ADD_FAILURE() << needle << ": no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(InitInput, BadInputNamesTheFrameAndField) {
  WindowSpec spec;
  spec.num_frames = 6;
  const Window w = makeWindow(spec);
  std::vector<InitFrame> f = w.frames;
  std::swap(f[2].features[3], f[2].features[4]);
  expectInputThrow(f, w.R_body_cam, w.p_body_cam, "frames[2].features");
  f = w.frames;
  f[3].features[0].second *= 1.01;
  expectInputThrow(f, w.R_body_cam, w.p_body_cam, "frames[3].features[0]");
  f = w.frames;
  f[4].imu = nullptr;
  expectInputThrow(f, w.R_body_cam, w.p_body_cam, "frames[4].imu");
  f = w.frames;
  f[5].imu = f[1].imu;
  f[5].t_imu_ns += 2'000'000;  // the pre-integration no longer spans the frame interval
  expectInputThrow(f, w.R_body_cam, w.p_body_cam, "frames[5].imu");
  f = w.frames;
  f[1].t_imu_ns = f[0].t_imu_ns;
  expectInputThrow(f, w.R_body_cam, w.p_body_cam, "frames[1].t_imu_ns");
  expectInputThrow(w.frames, 2 * w.R_body_cam, w.p_body_cam, "R_body_cam");
  expectInputThrow(w.frames, w.R_body_cam, Eigen::Vector3d(NAN, 0, 0), "p_body_cam");
}

// ---- Cost of a window of the estimator's size (printed, not asserted: no wall clock in a test
// decision) ------------------------------------------------------------------------------------------

TEST(InitCost, ElevenFramesTwoHundredFeatures) {
  WindowSpec spec;
  spec.num_frames = 11;
  spec.frame_spacing_ns = 100'000'000;
  spec.num_points = 320;  // ~200 features per frame in the PAL band
  spec.bearing_sigma_rad = 0.02 * kDeg;
  spec.imu_noise = true;
  const Window w = makeWindow(spec);
  std::printf("features per frame: %.0f\n", double(w.num_observations) / spec.num_frames);
  const int kRuns = 5;
  double best_ms = 1e9;
  InitResult r;
  for (int i = 0; i < kRuns; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    r = run(w);
    const auto t1 = std::chrono::steady_clock::now();
    best_ms = std::min(best_ms, std::chrono::duration<double, std::milli>(t1 - t0).count());
  }
  ASSERT_TRUE(r.ok) << r.reason;
  std::printf("initialize, 11 frames: %.2f ms (best of %d), BA %d iterations\n", best_ms, kRuns,
              r.ba_iterations);
}

}  // namespace
}  // namespace palsim::vio
