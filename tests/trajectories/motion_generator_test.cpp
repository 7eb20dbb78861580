// The PALVIO-like generator (trajectories/motion_generator.h): every constraint holds at every instant
// for several seeds and option sets, the yaw-rate peak is reached, the still start is exactly still,
// the output is deterministic, and bad options are named. Plus the waypoints path.
#include "trajectories/motion_generator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace palsim::trajectories {
namespace {

constexpr double kPi = 3.14159265358979323846;

// An independent dense check (not measureMotion): every 1 ms, on a grid offset from the generator's
// 5 ms one, plus both ends.
struct Observed {
  double x_min = 1e9, x_max = -1e9, y_min = 1e9, y_max = -1e9, z_min = 1e9, z_max = -1e9;
  double speed = 0, tilt_deg = 0, yaw_rate = 0;
};
Observed observe(const Trajectory& trajectory) {
  Observed o;
  auto visit = [&](std::int64_t t) {
    const KinematicState x = trajectory.state(t);
    o.x_min = std::min(o.x_min, x.p_world_body.x());
    o.x_max = std::max(o.x_max, x.p_world_body.x());
    o.y_min = std::min(o.y_min, x.p_world_body.y());
    o.y_max = std::max(o.y_max, x.p_world_body.y());
    o.z_min = std::min(o.z_min, x.p_world_body.z());
    o.z_max = std::max(o.z_max, x.p_world_body.z());
    o.speed = std::max(o.speed, x.v_world.norm());
    const Eigen::Vector3d z_body = x.q_world_body * Eigen::Vector3d::UnitZ();
    o.tilt_deg = std::max(o.tilt_deg, std::acos(std::clamp(z_body.z(), -1.0, 1.0)) * 180.0 / kPi);
    o.yaw_rate = std::max(o.yaw_rate, std::abs(x.omega_body.z()));
  };
  for (std::int64_t t = trajectory.startNs() + 333'333; t < trajectory.endNs(); t += 1'000'000) visit(t);
  visit(trajectory.startNs());
  visit(trajectory.endNs());
  return o;
}

void expectConstraints(const Trajectory& trajectory, const PalvioMotionOptions& o, const std::string& what) {
  const Observed m = observe(trajectory);
  const auto start_ns = static_cast<std::int64_t>(std::llround(o.start_time_s * 1e9));
  EXPECT_EQ(trajectory.startNs(), start_ns) << what;
  EXPECT_GE(trajectory.endNs(), start_ns + static_cast<std::int64_t>(std::llround(o.duration_s * 1e9))) << what;
  // Position and speed hold exactly (convex hull of the knots); 1e-12 is round-off of the blend.
  EXPECT_GE(m.x_min, o.x_min_m + o.wall_margin_m - 1e-12) << what;
  EXPECT_LE(m.x_max, o.x_max_m - o.wall_margin_m + 1e-12) << what;
  EXPECT_GE(m.y_min, o.y_min_m + o.wall_margin_m - 1e-12) << what;
  EXPECT_LE(m.y_max, o.y_max_m - o.wall_margin_m + 1e-12) << what;
  EXPECT_GE(m.z_min, o.z_min_m - 1e-12) << what;
  EXPECT_LE(m.z_max, o.z_max_m + 1e-12) << what;
  EXPECT_LE(m.speed, o.max_speed_mps * (1 + 1e-12)) << what;
  // Rotation limits hold on the generator's 5 ms grid with 0.5 % to spare (header); this 1 ms grid
  // sees the same signal, so the limit itself must hold.
  EXPECT_LE(m.tilt_deg, o.max_tilt_deg) << what;
  EXPECT_LE(m.yaw_rate, o.yaw_rate_peak_radps) << what;
  EXPECT_GE(m.yaw_rate, 0.97 * o.yaw_rate_peak_radps) << what;
  std::printf(
      "[ %s ] x [%.2f, %.2f] y [%.2f, %.2f] z [%.2f, %.2f] m; speed %.3f / %.2f m/s; tilt %.2f / %.1f deg; "
      "|omega_z| %.3f / %.2f rad/s\n",
      what.c_str(), m.x_min, m.x_max, m.y_min, m.y_max, m.z_min, m.z_max, m.speed, o.max_speed_mps,
      m.tilt_deg, o.max_tilt_deg, m.yaw_rate, o.yaw_rate_peak_radps);
}

TEST(PalvioMotion, ConstraintsHoldAtEveryInstantForSeveralSeeds) {
  struct Case {
    std::uint64_t seed;
    double speed, yaw_peak, tilt, spacing;
  };
  const Case cases[] = {{1, 1.5, 1.5, 8.0, 0.05},
                        {2, 0.5, 0.6, 5.0, 0.05},
                        {3, 1.0, 2.3, 10.0, 0.04},
                        {4, 1.2, 2.1, 3.0, 0.1},
                        {5, 0.8, 1.0, 8.0, 0.03}};
  for (const Case& c : cases) {
    PalvioMotionOptions o;
    o.duration_s = 30.0;
    o.seed = c.seed;
    o.max_speed_mps = c.speed;
    o.yaw_rate_peak_radps = c.yaw_peak;
    o.max_tilt_deg = c.tilt;
    o.knot_spacing_s = c.spacing;
    expectConstraints(generatePalvioMotion(o), o, "seed " + std::to_string(c.seed));
  }
  // A default 60 s run and a small, off-centre region.
  PalvioMotionOptions o;
  expectConstraints(generatePalvioMotion(o), o, "defaults");
  o.x_min_m = 2.0;
  o.x_max_m = 5.5;
  o.y_min_m = -1.0;
  o.y_max_m = 1.7;
  o.wall_margin_m = 0.5;
  o.z_min_m = o.z_max_m = 1.3;
  o.duration_s = 20.0;
  expectConstraints(generatePalvioMotion(o), o, "small region");
}

TEST(PalvioMotion, MovesLikeTheOptionsAsk) {
  // Not just inside the limits, but using them: the speed reaches most of its limit, the body
  // covers the room, and the duration is honoured when it is not a multiple of the knot spacing.
  PalvioMotionOptions o;
  o.duration_s = 40.0123;
  o.start_time_s = 0;  // so that the end is the duration
  o.seed = 7;
  const Trajectory trajectory = generatePalvioMotion(o);
  const Observed m = observe(trajectory);
  EXPECT_GE(trajectory.endNs(), 40'012'300'000);
  EXPECT_LT(trajectory.endNs(), 40'012'300'000 + static_cast<std::int64_t>(trajectory.numSegments()));
  EXPECT_GT(m.speed, 0.8 * o.max_speed_mps);    // legs cruise at 0.55 .. 1 of it
  EXPECT_GT(m.x_max - m.x_min, 2.0);            // of 5.6 m free
  EXPECT_GT(m.y_max - m.y_min, 2.0);            // of 7.6 m free
  EXPECT_GT(m.tilt_deg, 0.5 * o.max_tilt_deg);  // the wobble is scaled to 0.9 of the limit at the knots
}

TEST(PalvioMotion, IsDeterministicAndSeeded) {
  PalvioMotionOptions o;
  o.duration_s = 10.0;
  o.seed = 42;
  const Trajectory a = generatePalvioMotion(o), b = generatePalvioMotion(o);
  ASSERT_EQ(a.numKnots(), b.numKnots());
  for (std::size_t j = 0; j < a.numKnots(); ++j) {
    EXPECT_EQ(a.positionKnots()[j], b.positionKnots()[j]);
    EXPECT_EQ(a.rotationKnots()[j].coeffs(), b.rotationKnots()[j].coeffs());
  }
  o.seed = 43;
  const Trajectory c = generatePalvioMotion(o);
  EXPECT_GT((a.positionKnots()[10] - c.positionKnots()[10]).norm(), 1e-3);
}

TEST(PalvioMotion, StillStartIsExactlyStillThenMoves) {
  PalvioMotionOptions o;
  o.duration_s = 10.0;
  o.start_time_s = 0;
  o.start_still_s = 2.0;
  o.seed = 3;
  const Trajectory trajectory = generatePalvioMotion(o);
  const KinematicState first = trajectory.state(0);
  // Identical knots: the blend of the derivatives sums weights that cancel, so what is left is
  // round-off of ~1 m knots / dt^k (dt = 0.05 s): 1e-12 is far above it and far below any motion.
  for (std::int64_t t = 0; t <= 2'000'000'000; t += 10'000'000) {
    const KinematicState x = trajectory.state(t);
    EXPECT_LT((x.p_world_body - first.p_world_body).norm(), 1e-12) << t;
    EXPECT_LT(x.v_world.norm(), 1e-12) << t;
    EXPECT_LT(x.a_world.norm(), 1e-12) << t;
    EXPECT_LT(x.omega_body.norm(), 1e-12) << t;
    EXPECT_LT(x.alpha_body.norm(), 1e-12) << t;
  }
  // Resting level: the wobble is ramped in after the still part, the accelerometer reads +g on z.
  EXPECT_NEAR((first.q_world_body * Eigen::Vector3d::UnitZ()).z(), 1.0, 1e-15);
  double speed_later = 0.0;
  for (std::int64_t t = 3'000'000'000; t <= 5'000'000'000; t += 10'000'000) {
    speed_later = std::max(speed_later, trajectory.state(t).v_world.norm());
  }
  EXPECT_GT(speed_later, 0.2);
  expectConstraints(trajectory, o, "still start");
}

TEST(PalvioMotion, BadOptionsAreNamed) {
  auto expectError = [](PalvioMotionOptions o, const std::string& field) {
    try {
      generatePalvioMotion(o);
      ADD_FAILURE() << "no error for " << field;
    } catch (const TrajectoryError& e) {
      EXPECT_NE(std::string(e.what()).find("PalvioMotionOptions." + field), std::string::npos) << e.what();
    }
  };
  PalvioMotionOptions o;
  o.wall_margin_m = 0.4;
  expectError(o, "wall_margin_m");
  o = {};
  o.x_max_m = -1.0;  // -4 + 2 * 1.2 + 0.5 = -1.1 is the least: OK
  EXPECT_NO_THROW(o.validate());
  o.x_max_m = -1.2;
  expectError(o, "x_max_m");
  o = {};
  o.y_min_m = 3.0;
  expectError(o, "y_max_m");
  o = {};
  o.duration_s = 0.0;
  expectError(o, "duration_s");
  o = {};
  o.duration_s = std::nan("");
  expectError(o, "duration_s");
  o = {};
  o.z_max_m = 0.5;
  expectError(o, "z_max_m");
  o = {};
  o.max_speed_mps = 0.0;
  expectError(o, "max_speed_mps");
  o = {};
  o.yaw_rate_peak_radps = 0.0;
  expectError(o, "yaw_rate_peak_radps");
  o = {};
  o.knot_spacing_s = 0.25;
  expectError(o, "knot_spacing_s");
  o = {};
  o.max_tilt_deg = 45.0;
  expectError(o, "max_tilt_deg");
  o = {};
  o.start_still_s = 59.5;
  expectError(o, "start_still_s");
}

TEST(Waypoints, TrajectoryPassesThroughTheWaypoints) {
  WaypointsSpec spec;
  for (int i = 0; i < 5; ++i) {
    TimedPose w;
    w.t_ns = i * 1'000'000'000LL;
    w.p_world_body = Eigen::Vector3d(std::cos(i), std::sin(i), 1.2 + 0.1 * i);
    w.q_world_body = Eigen::AngleAxisd(0.5 * i, Eigen::Vector3d::UnitZ());
    spec.waypoints.push_back(w);
  }
  const Trajectory trajectory = trajectoryFromWaypoints(spec);
  // As in fit_test (sparse waypoints): weight 1e6 against the default jerk weight: met to 1e-6.
  for (const TimedPose& w : spec.waypoints) {
    const TimedPose x = trajectory.timedPose(w.t_ns);
    EXPECT_LT((x.p_world_body - w.p_world_body).norm(), 1e-6);
    EXPECT_LT(so3::angleBetween(x.q_world_body, w.q_world_body), 1e-6);
  }
  spec.waypoints[3].t_ns = spec.waypoints[2].t_ns;
  try {
    trajectoryFromWaypoints(spec);
    ADD_FAILURE() << "no error";
  } catch (const TrajectoryError& e) {
    EXPECT_NE(std::string(e.what()).find("waypoint 3"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace palsim::trajectories
