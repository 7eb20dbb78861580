// The spline fit (trajectories/fit.h): exact data is recovered, noise is smoothed as the cost says,
// sparse waypoints are interpolated, every stamp is inside the valid range, bad input is named.
#include "trajectories/fit.h"

#include <gtest/gtest.h>

#include "tests/trajectories/test_rng.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

namespace palsim::trajectories {
namespace {

constexpr double kPi = 3.14159265358979323846;

using test_util::TestRng;

constexpr std::int64_t kDtNs = 50'000'000;  // the fit's default knot spacing
constexpr std::int64_t kT0Ns = 1'000'000'000;

// Random knots: steps up to ~0.1 m and ~0.2 rad per 50 ms knot (about 2 m/s, 4 rad/s).
Trajectory randomTrajectory(std::uint64_t seed, int num_segments) {
  TestRng rng(seed);
  std::vector<Eigen::Quaterniond> q{so3::expMap(rng.vector(2.0))};
  std::vector<Eigen::Vector3d> p{rng.vector(1.0)};
  for (int j = 1; j < num_segments + 5; ++j) {
    q.push_back(q.back() * so3::expMap(rng.vector(0.12)));
    p.push_back(p.back() + rng.vector(0.06));
  }
  return Trajectory(kT0Ns, kDtNs, q, p);
}

PoseList sample(const Trajectory& trajectory, std::int64_t step_ns) {
  PoseList poses;
  for (std::int64_t t = trajectory.startNs(); t <= trajectory.endNs(); t += step_ns) {
    poses.push_back(trajectory.timedPose(t));
  }
  return poses;
}

TEST(Fit, RecoversTheKnotsOfASampledSplineWithTheSameSpacing) {
  const Trajectory truth = randomTrajectory(21, 60);  // 3 s
  const PoseList poses = sample(truth, 5'000'000);    // 200 Hz, first and last stamp = the range
  FitOptions options;
  options.jerk_weight = 0.0;
  options.angular_jerk_weight = 0.0;
  FitSummary summary;
  const Trajectory fit = fitTrajectory(poses, options, &summary);
  ASSERT_EQ(fit.startNs(), truth.startNs());
  ASSERT_EQ(fit.endNs(), truth.endNs());
  ASSERT_EQ(fit.knotSpacingNs(), kDtNs);
  ASSERT_EQ(fit.numKnots(), truth.numKnots());
  EXPECT_TRUE(summary.converged);
  // The data are exactly representable and 10 stamps per segment make the B-spline design full rank,
  // so the truth is the unique zero-cost optimum; what remains is the solver's stopping point
  // (relative tolerances 1e-12) times the conditioning of the quintic B-spline basis (< 100), and
  // round-off: 1e-9 m / rad is well above that and far below any modelling error.
  double max_dp = 0.0, max_dq = 0.0;
  for (std::size_t j = 0; j < truth.numKnots(); ++j) {
    max_dp = std::max(max_dp, (fit.positionKnots()[j] - truth.positionKnots()[j]).norm());
    max_dq = std::max(max_dq, so3::angleBetween(fit.rotationKnots()[j], truth.rotationKnots()[j]));
  }
  EXPECT_LT(max_dp, 1e-9);
  EXPECT_LT(max_dq, 1e-9);
  double max_pose_dp = 0.0, max_pose_dq = 0.0;
  for (std::int64_t t = truth.startNs(); t <= truth.endNs(); t += 1'234'567) {
    max_pose_dp =
        std::max(max_pose_dp, (fit.timedPose(t).p_world_body - truth.timedPose(t).p_world_body).norm());
    max_pose_dq = std::max(max_pose_dq,
                           so3::angleBetween(fit.timedPose(t).q_world_body, truth.timedPose(t).q_world_body));
  }
  EXPECT_LT(max_pose_dp, 1e-9);
  EXPECT_LT(max_pose_dq, 1e-9);
  std::printf(
      "[ exact fit ] %zu poses, %zu knots, %d iterations: knots max |dp| %.2e m, |dq| %.2e rad; poses "
      "max |dp| %.2e m, |dq| %.2e rad\n",
      summary.num_poses, summary.num_knots, summary.iterations, max_dp, max_dq, max_pose_dp, max_pose_dq);
}

// A smooth truth (frequencies <= 1.3 rad/s), sampled at 200 Hz for 4 s with 3 mm / 3 mrad noise.
struct NoisyCase {
  Trajectory truth;
  PoseList noisy;
};
NoisyCase makeNoisyCase() {
  std::vector<Eigen::Quaterniond> q;
  std::vector<Eigen::Vector3d> p;
  const int segments = 80;
  for (int j = 0; j < segments + 5; ++j) {
    const double t = (j + Trajectory::kKnotCentreOffset) * kDtNs * 1e-9;
    p.emplace_back(std::sin(0.8 * t), std::cos(0.6 * t), 1.5 + 0.2 * std::sin(1.1 * t));
    q.push_back(so3::expMap(Eigen::Vector3d(0.2 * std::sin(0.9 * t), 0.15 * std::cos(1.3 * t), 1.0 * t)));
  }
  NoisyCase c{Trajectory(0, kDtNs, q, p), {}};
  TestRng rng(23);
  for (const TimedPose& pose : sample(c.truth, 5'000'000)) {
    TimedPose noisy = pose;
    noisy.p_world_body += rng.gaussianVector(3e-3);
    noisy.q_world_body = pose.q_world_body * so3::expMap(rng.gaussianVector(3e-3));
    c.noisy.push_back(noisy);
  }
  return c;
}
const NoisyCase& noisyCase() {
  static const NoisyCase c = makeNoisyCase();
  return c;
}

struct ErrorRms {
  double p = 0, a = 0, q = 0, alpha = 0;
};
ErrorRms errorRms(const Trajectory& fit, const Trajectory& truth) {
  ErrorRms e;
  int n = 0;
  // Away from the ends, where a smoothing spline is less constrained.
  for (std::int64_t t = truth.startNs() + 300'000'000; t <= truth.endNs() - 300'000'000;
       t += 1'000'000, ++n) {
    const KinematicState x = fit.state(t), y = truth.state(t);
    e.p += (x.p_world_body - y.p_world_body).squaredNorm();
    e.a += (x.a_world - y.a_world).squaredNorm();
    e.q += std::pow(so3::angleBetween(x.q_world_body, y.q_world_body), 2);
    e.alpha += (x.alpha_body - y.alpha_body).squaredNorm();
  }
  e.p = std::sqrt(e.p / n);
  e.a = std::sqrt(e.a / n);
  e.q = std::sqrt(e.q / n);
  e.alpha = std::sqrt(e.alpha / n);
  return e;
}

TEST(Fit, DefaultSmoothnessLeavesSmoothMotionAlone) {
  // The noise-free smooth truth with the default weights: a smoothing spline with
  // omega_c = (200 Hz * 1e6 / 1e-3)^(1/6) = 77 rad/s (fit.h) attenuates the truth's components
  // (<= 1.3 rad/s, amplitudes <= 1 m / 1 rad) by (1.3 / 77)^6 = 2e-11 relative: in the interior the
  // fit is the truth to 1e-9 m, 1e-9 rad, and 1e-8 m/s^2 / rad/s^2 (bias x omega^2 plus solver
  // precision). Near the ends (fit.h: one side observed) the acceleration is less constrained; the
  // bound there (measured 0.010 m/s^2, 0.0045 rad/s^2) guards that documented effect from growing.
  const Trajectory& truth = noisyCase().truth;
  PoseList poses = sample(truth, 5'000'000);
  const Trajectory fit = fitTrajectory(poses);
  double interior_p = 0, interior_q = 0, interior_a = 0, interior_alpha = 0, edge_a = 0, edge_alpha = 0;
  for (std::int64_t t = truth.startNs(); t <= truth.endNs(); t += 1'000'000) {
    const KinematicState x = fit.state(t), y = truth.state(t);
    const double da = (x.a_world - y.a_world).norm(), dalpha = (x.alpha_body - y.alpha_body).norm();
    if (t >= truth.startNs() + 1'000'000'000 && t <= truth.endNs() - 1'000'000'000) {
      interior_p = std::max(interior_p, (x.p_world_body - y.p_world_body).norm());
      interior_q = std::max(interior_q, so3::angleBetween(x.q_world_body, y.q_world_body));
      interior_a = std::max(interior_a, da);
      interior_alpha = std::max(interior_alpha, dalpha);
    }
    edge_a = std::max(edge_a, da);
    edge_alpha = std::max(edge_alpha, dalpha);
  }
  EXPECT_LT(interior_p, 1e-9);
  EXPECT_LT(interior_q, 1e-9);
  EXPECT_LT(interior_a, 1e-8);
  EXPECT_LT(interior_alpha, 1e-8);
  EXPECT_LT(edge_a, 0.05);
  EXPECT_LT(edge_alpha, 0.05);
  std::printf(
      "[ default smoothing, smooth truth ] interior max error p %.1e m, q %.1e rad, a %.1e m/s^2, alpha %.1e "
      "rad/s^2; whole range a %.1e m/s^2, alpha %.1e rad/s^2\n",
      interior_p, interior_q, interior_a, interior_alpha, edge_a, edge_alpha);
}

TEST(Fit, NoisySamplesGiveASmoothResult) {
  const NoisyCase& c = noisyCase();
  FitOptions rough;
  rough.jerk_weight = 0.0;
  rough.angular_jerk_weight = 0.0;
  // omega_c = (200 Hz * w_pose / w_jerk)^(1/6) = 2 pi * 1.5 Hz: far above the truth's 1.3 rad/s.
  const double omega_c = 2 * kPi * 1.5;
  FitOptions smooth;
  smooth.jerk_weight = 200.0 * smooth.position_weight / std::pow(omega_c, 6);
  smooth.angular_jerk_weight = 200.0 * smooth.rotation_weight / std::pow(omega_c, 6);
  const ErrorRms e_rough = errorRms(fitTrajectory(c.noisy, rough), c.truth);
  const ErrorRms e_smooth = errorRms(fitTrajectory(c.noisy, smooth), c.truth);
  // A smoothing spline with the transfer 1 / (1 + (omega / omega_c)^6) passes white noise of density
  // sigma^2 / f (f = 200 Hz) per axis as
  //   rms(p) = sigma sqrt(omega_c I0 / (pi f)),  rms(a) = sigma sqrt(omega_c^5 I4 / (pi f)),
  // I0 = ∫ dx / (1 + x^6)^2 = 0.873, I4 = ∫ x^4 dx / (1 + x^6)^2 = 0.175 (x = omega / omega_c):
  // 0.34 mm and 0.014 m/s^2 per axis, 0.59 mm and 0.024 m/s^2 for the 3-vector (same in rad,
  // rad/s^2). The bias on the truth is (1.3 / 9.4)^6 = 7e-6 relative. Claims with a factor 2 for the
  // finite sample: below 1.2 mm and 0.05 m/s^2; and the unsmoothed fit (cutoff at the knot spacing)
  // is at least 10x rougher in acceleration.
  EXPECT_LT(e_smooth.p, 1.2e-3);
  EXPECT_LT(e_smooth.q, 1.2e-3);
  EXPECT_LT(e_smooth.a, 0.05);
  EXPECT_LT(e_smooth.alpha, 0.05);
  EXPECT_GT(e_rough.a, 10.0 * e_smooth.a);
  EXPECT_GT(e_rough.alpha, 10.0 * e_smooth.alpha);
  std::printf(
      "[ noisy fit ] rms error vs truth, smoothed / unsmoothed: p %.2e / %.2e m, q %.2e / %.2e rad, "
      "a %.3f / %.3f m/s^2, alpha %.3f / %.3f rad/s^2\n",
      e_smooth.p, e_rough.p, e_smooth.q, e_rough.q, e_smooth.a, e_rough.a, e_smooth.alpha, e_rough.alpha);
}

TEST(Fit, SparseWaypointsAreInterpolatedAndQuaternionSignsDoNotMatter) {
  PoseList waypoints;
  const double yaw[] = {0.0, 1.2, 2.9, 4.0};  // more than pi in total: sign flips happen
  const Eigen::Vector3d p[] = {{0, 0, 1.2}, {1.5, 0.5, 1.4}, {1.0, 2.0, 1.3}, {-0.5, 1.5, 1.2}};
  const std::int64_t t[] = {0, 1'500'000'000, 3'000'000'000, 4'123'456'789};
  for (int i = 0; i < 4; ++i) {
    TimedPose w;
    w.t_ns = t[i];
    w.p_world_body = p[i];
    w.q_world_body = Eigen::AngleAxisd(yaw[i], Eigen::Vector3d::UnitZ()) *
                     Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX());
    waypoints.push_back(w);
  }
  PoseList flipped = waypoints;
  flipped[1].q_world_body.coeffs() *= -1.0;
  flipped[3].q_world_body.coeffs() *= -1.0;
  FitSummary summary;
  const Trajectory fit = fitTrajectory(waypoints, FitOptions{}, &summary);
  const Trajectory fit_flipped = fitTrajectory(flipped, FitOptions{});
  // The span is not a multiple of 0.05 s: the range still starts at the first stamp and ends at most
  // S ns after the last.
  EXPECT_EQ(fit.startNs(), t[0]);
  EXPECT_GE(fit.endNs(), t[3]);
  EXPECT_LT(fit.endNs(), t[3] + static_cast<std::int64_t>(fit.numSegments()));
  EXPECT_LE(fit.knotSpacingNs(), kDtNs);
  // Waypoint weight 1e6 against jerk weight 1e-3: the minimum-jerk path between waypoints L = 1.5 m
  // apart in 1.5 s has a jerk of ~10 m/s^3, a cost J ~ 1e-3 * 100 * 4 s = 0.4. Moving a waypoint by
  // e changes J by ~ 2 J e / L and costs 1e6 e^2 in the data term, so the optimum misses it by
  // e ~ J / (L 1e6) ~ 3e-7 m. Claim: 1e-6 m (and 1e-6 rad likewise).
  EXPECT_LT(summary.position_max_m, 1e-6);
  EXPECT_LT(summary.rotation_max_rad, 1e-6);
  std::printf("[ sparse waypoints ] %zu knots, %d iterations, max waypoint error %.1e m, %.1e rad\n",
              summary.num_knots, summary.iterations, summary.position_max_m, summary.rotation_max_rad);
  for (std::int64_t s = fit.startNs(); s <= fit.endNs(); s += 10'000'000) {
    const KinematicState a = fit.state(s), b = fit_flipped.state(s);
    // Same problem up to the sign of some inputs: identical to solver round-off.
    EXPECT_LT((a.p_world_body - b.p_world_body).norm(), 1e-9);
    EXPECT_LT(so3::angleBetween(a.q_world_body, b.q_world_body), 1e-9);
    // The minimum-acceleration path between waypoints 1.5 m apart over 1.5 s stays gentle.
    EXPECT_LT(a.a_world.norm(), 5.0);
    EXPECT_LT(a.omega_body.norm(), 3.0);
  }
  // The yaw went from 0 to 4 rad the short way at each step (not back through 0).
  EXPECT_NEAR(so3::angleBetween(fit.timedPose(t[3]).q_world_body, waypoints[3].q_world_body), 0.0, 1e-6);
}

TEST(Fit, BadInputIsNamed) {
  auto expectError = [](const PoseList& poses, const FitOptions& options, const std::string& needle) {
    try {
      fitTrajectory(poses, options);
      ADD_FAILURE() << "no error, expected one naming '" << needle << "'";
    } catch (const TrajectoryError& e) {
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  PoseList poses;
  for (int i = 0; i < 10; ++i) {
    TimedPose pose;
    pose.t_ns = i * 20'000'000;
    pose.p_world_body = Eigen::Vector3d(0.1 * i, 0, 1);
    poses.push_back(pose);
  }
  EXPECT_NO_THROW(fitTrajectory(poses));
  expectError(PoseList(poses.begin(), poses.begin() + 1), FitOptions{}, "at least 2 poses, got 1");
  expectError(PoseList{}, FitOptions{}, "at least 2 poses, got 0");
  PoseList bad = poses;
  bad[7].t_ns = bad[6].t_ns;
  expectError(bad, FitOptions{}, "waypoint 7: t = 120000000 ns not after waypoint 6 t = 120000000 ns");
  bad = poses;
  bad[3].t_ns = bad[2].t_ns - 1;
  expectError(bad, FitOptions{}, "waypoint 3: t = ");
  bad = poses;
  bad[4].p_world_body.y() = std::numeric_limits<double>::quiet_NaN();
  expectError(bad, FitOptions{}, "waypoint 4: position");
  bad = poses;
  bad[5].q_world_body.coeffs() *= 1.5;
  expectError(bad, FitOptions{}, "waypoint 5: quaternion");
  bad = poses;
  bad[5].q_world_body.coeffs() *= 1.001;  // within tolerance: normalised and accepted
  EXPECT_NO_THROW(fitTrajectory(bad));
  FitOptions options;
  options.knot_spacing_s = 0.0;
  expectError(poses, options, "FitOptions.knot_spacing_s");
  options = FitOptions{};
  options.jerk_weight = -1.0;
  expectError(poses, options, "FitOptions.jerk_weight");
  options = FitOptions{};
  options.position_weight = std::numeric_limits<double>::quiet_NaN();
  expectError(poses, options, "FitOptions.position_weight");
  options = FitOptions{};
  options.max_iterations = 0;
  expectError(poses, options, "FitOptions.max_iterations");
}

TEST(Fit, OtherOrdersFitToo) {
  // The fit is generic in the order; order 4 (cubic) recovers an order-4 truth exactly as well.
  TestRng rng(24);
  std::vector<Eigen::Quaterniond> q{Eigen::Quaterniond::Identity()};
  std::vector<Eigen::Vector3d> p{Eigen::Vector3d::Zero()};
  for (int j = 1; j < 33; ++j) {
    q.push_back(q.back() * so3::expMap(rng.vector(0.12)));
    p.push_back(p.back() + rng.vector(0.06));
  }
  const UniformSplineSE3<4> truth(0, kDtNs, q, p);
  PoseList poses;
  for (std::int64_t t = truth.startNs(); t <= truth.endNs(); t += 5'000'000) {
    poses.push_back(truth.timedPose(t));
  }
  FitOptions options;
  options.jerk_weight = options.angular_jerk_weight = 0.0;
  const UniformSplineSE3<4> fit = fitSpline<4>(poses, options);
  ASSERT_EQ(fit.numKnots(), truth.numKnots());
  for (std::size_t j = 0; j < q.size(); ++j) {  // same reasoning as for order 6
    EXPECT_LT((fit.positionKnots()[j] - truth.positionKnots()[j]).norm(), 1e-9);
    EXPECT_LT(so3::angleBetween(fit.rotationKnots()[j], truth.rotationKnots()[j]), 1e-9);
  }
}

}  // namespace
}  // namespace palsim::trajectories
