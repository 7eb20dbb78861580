// Known-answer tests of the clock shift, association, alignment, ATE and RPE (metrics.h).
#include "trajectories/metrics.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>

namespace palsim::trajectories {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;

Eigen::Quaterniond rotZ(double a) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()));
}
Eigen::Quaterniond rotX(double a) {
  return Eigen::Quaterniond(Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()));
}

// A 3-D path with changing roll, pitch and yaw: 600 poses at 10 Hz.
PoseList wavyPath() {
  PoseList poses;
  for (int k = 0; k < 600; ++k) {
    const double t = 0.1 * k;
    TimedPose p;
    p.t_ns = 1'000'000'000 + 100'000'000LL * k;
    p.p_world_body = {3 * std::cos(0.2 * t) + 0.05 * t, 2 * std::sin(0.3 * t),
                      1.2 + 0.4 * std::sin(0.15 * t)};
    p.q_world_body =
        rotZ(0.2 * t) *
        Eigen::Quaterniond(Eigen::AngleAxisd(0.3 * std::sin(0.5 * t), Eigen::Vector3d::UnitY())) *
        rotX(0.2 * std::cos(0.4 * t));
    poses.push_back(p);
  }
  return poses;
}

// N poses evenly spaced on a level circle of radius r around the origin, heading along it.
PoseList circle(int n, double r) {
  PoseList poses;
  for (int k = 0; k < n; ++k) {
    const double phi = 2 * kPi * k / n;
    TimedPose p;
    p.t_ns = 50'000'000LL * k;
    p.p_world_body = {r * std::cos(phi), r * std::sin(phi), 0};
    p.q_world_body = rotZ(phi + kPi / 2);
    poses.push_back(p);
  }
  return poses;
}

// A straight path along a fixed direction with non-uniform speed and tumbling orientation.
PoseList straightPath() {
  PoseList poses;
  const Eigen::Vector3d dir = Eigen::Vector3d(1, 2, 0.5).normalized();
  for (int k = 0; k < 400; ++k) {
    const double t = 0.05 * k;
    TimedPose p;
    p.t_ns = 50'000'000LL * k;
    p.p_world_body = Eigen::Vector3d(0.5, -1, 1) + (t + 0.3 * std::sin(t)) * dir;  // speed 0.7..1.3 m/s
    p.q_world_body =
        Eigen::Quaterniond(Eigen::AngleAxisd(0.7 * t, Eigen::Vector3d(0.3, -0.5, 1).normalized()));
    poses.push_back(p);
  }
  return poses;
}

// p -> s * R * p + t applied to every pose (orientation R * q).
PoseList transformed(const PoseList& poses, const Eigen::Quaterniond& R, const Eigen::Vector3d& t,
                     double s = 1.0) {
  PoseList out = poses;
  for (TimedPose& p : out) {
    p.p_world_body = s * (R * p.p_world_body) + t;
    p.q_world_body = R * p.q_world_body;
  }
  return out;
}

EvalOptions withAlign(Alignment a) {
  EvalOptions o;
  o.align = a;
  return o;
}

void expectAllRpeNear(const EvalResult& r, double t_pct, double r_deg_per_m, double tol) {
  ASSERT_EQ(r.rpe.size(), 5u);
  for (const RpeLength& l : r.rpe) {
    EXPECT_GT(l.trans_pct.count, 0u) << l.fraction;
    EXPECT_NEAR(l.trans_pct.mean, t_pct, tol) << l.fraction;
    EXPECT_NEAR(l.trans_pct.min, t_pct, tol) << l.fraction;
    EXPECT_NEAR(l.trans_pct.max, t_pct, tol) << l.fraction;
    EXPECT_NEAR(l.trans_pct.rmse, t_pct, tol) << l.fraction;
    EXPECT_NEAR(l.rot_deg_per_m.mean, r_deg_per_m, tol) << l.fraction;
    EXPECT_NEAR(l.rot_deg_per_m.max, r_deg_per_m, tol) << l.fraction;
  }
  EXPECT_NEAR(r.rpe_t_pct, t_pct, tol);
  EXPECT_NEAR(r.rpe_r_deg_per_m, r_deg_per_m, tol);
}

TEST(Metrics, IdenticalTrajectoriesGiveZeroForEveryAlignment) {
  const PoseList gt = wavyPath();
  for (const Alignment a : {Alignment::kNone, Alignment::kPosYaw, Alignment::kSE3, Alignment::kSim3}) {
    const EvalResult r = evaluate(gt, gt, withAlign(a));
    EXPECT_EQ(r.matches.size(), gt.size());
    EXPECT_NEAR(r.ate_m.rmse, 0.0, 1e-12) << alignmentName(a);
    EXPECT_NEAR(r.ate_m.max, 0.0, 1e-12) << alignmentName(a);
    EXPECT_NEAR(r.S_gt_est.scale, 1.0, 1e-12);
    expectAllRpeNear(r, 0.0, 0.0, 1e-9);
  }
  const EvalResult none = evaluate(gt, gt, withAlign(Alignment::kNone));
  EXPECT_EQ(none.ate_m.max, 0.0);  // no arithmetic at all
  EXPECT_EQ(none.rpe_t_pct, 0.0);
}

TEST(Metrics, PosYawRemovesAYawAndAnOffset) {
  const PoseList gt = wavyPath();
  const double yaw = 37 * kDeg;
  const Eigen::Vector3d offset(4, -2, 0.7);
  const PoseList est = transformed(gt, rotZ(yaw), offset);
  const EvalResult r = evaluate(gt, est, withAlign(Alignment::kPosYaw));
  EXPECT_LT(r.ate_m.rmse, 1e-12);
  EXPECT_LT(r.ate_m.max, 1e-12);
  // S_gt_est undoes it: R = Rz(-yaw), t = -R offset.
  EXPECT_NEAR((r.S_gt_est.R_gt_est - rotZ(-yaw).toRotationMatrix()).norm(), 0.0, 1e-12);
  EXPECT_NEAR((r.S_gt_est.t_gt_est + rotZ(-yaw).toRotationMatrix() * offset).norm(), 0.0, 1e-12);
  expectAllRpeNear(r, 0.0, 0.0, 1e-9);
  // Without alignment the same estimate is metres off, but RPE does not see a rigid transform.
  const EvalResult none = evaluate(gt, est, withAlign(Alignment::kNone));
  EXPECT_GT(none.ate_m.rmse, 3.0);
  expectAllRpeNear(none, 0.0, 0.0, 1e-9);
}

TEST(Metrics, PosYawKeepsARollTiltAndSe3RemovesIt) {
  // Level circle of radius r tilted by a about world x through its centre: the centroids coincide
  // and sum(x y) = 0, so the best yaw is 0 and the error of (r cos phi, r sin phi, 0) is
  // y (0, cos a - 1, sin a), |e| = 2 sin(a/2) |y|; mean(y^2) = r^2/2 for evenly spaced points,
  // so ATE rmse = sqrt(2) r sin(a/2) and max = 2 r sin(a/2) (points at phi = 90 deg exist).
  const double r_m = 5.0, a = 4 * kDeg;
  const PoseList gt = circle(360, r_m);
  const PoseList est = transformed(gt, rotX(a), Eigen::Vector3d::Zero());
  const EvalResult posyaw = evaluate(gt, est, withAlign(Alignment::kPosYaw));
  const double predicted_rmse = std::sqrt(2.0) * r_m * std::sin(a / 2);
  EXPECT_NEAR(posyaw.ate_m.rmse, predicted_rmse, 1e-12);
  EXPECT_NEAR(posyaw.ate_m.max, 2 * r_m * std::sin(a / 2), 1e-12);
  EXPECT_NEAR(posyaw.ate_m.min, 0.0, 1e-12);
  EXPECT_NEAR(predicted_rmse, 0.2468, 1e-4);  // the figure itself: 25 cm
  EXPECT_NEAR((posyaw.S_gt_est.R_gt_est - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
  // A tilt is a rigid motion: RPE is zero whatever the alignment.
  expectAllRpeNear(posyaw, 0.0, 0.0, 1e-9);

  const EvalResult se3 = evaluate(gt, est, withAlign(Alignment::kSE3));
  EXPECT_LT(se3.ate_m.rmse, 1e-12);
  EXPECT_NEAR((se3.S_gt_est.R_gt_est - rotX(-a).toRotationMatrix()).norm(), 0.0, 1e-12);
}

TEST(Metrics, ScaleErrorGivesItsRpeAndSim3RemovesIt) {
  // On a straight path |t(E)| = 0.02 |p_j - p_i| = 0.02 d_ij: RPEt is 2 % at every length.
  const PoseList gt = straightPath();
  const PoseList est = transformed(gt, Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero(), 1.02);
  for (const Alignment a : {Alignment::kNone, Alignment::kPosYaw, Alignment::kSE3}) {
    const EvalResult r = evaluate(gt, est, withAlign(a));
    expectAllRpeNear(r, 2.0, 0.0, 1e-9);
  }
  // ATE without alignment: |e_k| = 0.02 |p_k|.
  const EvalResult none = evaluate(gt, est, withAlign(Alignment::kNone));
  double sum_sq = 0;
  for (const TimedPose& p : gt) sum_sq += p.p_world_body.squaredNorm();
  EXPECT_NEAR(none.ate_m.rmse, 0.02 * std::sqrt(sum_sq / gt.size()), 1e-12);

  const EvalResult sim3 = evaluate(gt, est, withAlign(Alignment::kSim3));
  EXPECT_NEAR(sim3.S_gt_est.scale, 1 / 1.02, 1e-12);
  EXPECT_LT(sim3.ate_m.rmse, 1e-12);
  expectAllRpeNear(sim3, 0.0, 0.0, 1e-9);
}

TEST(Metrics, Sim3RemovesScaleRotationAndOffsetOnACurvedPath) {
  const PoseList gt = wavyPath();
  const Eigen::Quaterniond R(Eigen::AngleAxisd(0.8, Eigen::Vector3d(1, -2, 3).normalized()));
  const PoseList est = transformed(gt, R, Eigen::Vector3d(10, 20, -3), 0.37);
  const EvalResult r = evaluate(gt, est, withAlign(Alignment::kSim3));
  EXPECT_NEAR(r.S_gt_est.scale, 1 / 0.37, 1e-10);
  EXPECT_LT(r.ate_m.rmse, 1e-10);
  expectAllRpeNear(r, 0.0, 0.0, 1e-8);
  // Rigid alignments leave the scale error in RPE: |t(E)| / d_ij = 0.63 |p_j - p_i| / d_ij <= 63 %.
  const EvalResult se3 = evaluate(gt, est, withAlign(Alignment::kSE3));
  EXPECT_GT(se3.rpe_t_pct, 20.0);
  EXPECT_LE(se3.rpe[0].trans_pct.max, 63.0 + 1e-9);
}

TEST(Metrics, RotationDriftGivesItsRper) {
  // Yaw-only ground truth on a straight line; the estimate's heading drifts by k per metre
  // travelled, so angle(E) = k d_ij and RPEr = k at every length.
  const double k_deg_per_m = 0.5;
  PoseList gt = straightPath();
  double s = 0;
  PoseList est = gt;
  for (std::size_t i = 0; i < gt.size(); ++i) {
    if (i > 0) s += (gt[i].p_world_body - gt[i - 1].p_world_body).norm();
    gt[i].q_world_body = rotZ(0.1 * std::sin(0.3 * i));
    est[i].q_world_body = gt[i].q_world_body * rotZ(k_deg_per_m * kDeg * s);
  }
  const EvalResult r = evaluate(gt, est, withAlign(Alignment::kNone));
  for (const RpeLength& l : r.rpe) {
    EXPECT_NEAR(l.rot_deg_per_m.mean, k_deg_per_m, 1e-9);
    EXPECT_NEAR(l.rot_deg_per_m.max, k_deg_per_m, 1e-9);
  }
  EXPECT_NEAR(r.rpe_r_deg_per_m, k_deg_per_m, 1e-9);
}

TEST(Metrics, RpeLengthsPairsAndOverallMean) {
  const PoseList gt = straightPath();
  EvalOptions o = withAlign(Alignment::kNone);
  // A noisy estimate so the per-length means differ.
  PoseList est = gt;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.05, 0.05);
  for (TimedPose& p : est) p.p_world_body += Eigen::Vector3d(u(rng), u(rng), u(rng));
  const EvalResult r = evaluate(gt, est, o);
  double L = 0;
  for (std::size_t i = 1; i < gt.size(); ++i) L += (gt[i].p_world_body - gt[i - 1].p_world_body).norm();
  EXPECT_NEAR(r.gt_path_length_m, L, 1e-9);
  double sum_t = 0, sum_r = 0;
  ASSERT_EQ(r.rpe.size(), o.rpe_fractions.size());
  for (std::size_t k = 0; k < r.rpe.size(); ++k) {
    const RpeLength& l = r.rpe[k];
    EXPECT_EQ(l.fraction, o.rpe_fractions[k]);
    EXPECT_NEAR(l.length_m, l.fraction * L, 1e-9);
    // Dense poses: every start pose with at least d of path left has a pair, none with less
    // than 0.8 d left has one.
    std::size_t at_least = 0, at_most = 0;
    double cum = 0;
    for (std::size_t i = 0; i < gt.size(); ++i) {
      if (i > 0) cum += (gt[i].p_world_body - gt[i - 1].p_world_body).norm();
      if (L - cum >= l.length_m) ++at_least;
      if (L - cum >= 0.8 * l.length_m) ++at_most;
    }
    EXPECT_GE(l.trans_pct.count, at_least) << l.fraction;
    EXPECT_LE(l.trans_pct.count, at_most) << l.fraction;
    EXPECT_EQ(l.rot_deg_per_m.count, l.trans_pct.count);
    EXPECT_LE(l.trans_pct.min, l.trans_pct.mean);
    EXPECT_LE(l.trans_pct.mean, l.trans_pct.rmse);
    EXPECT_LE(l.trans_pct.rmse, l.trans_pct.max);
    // Every pair's error is kept (the boxplots' samples): their statistics are the length's.
    ASSERT_EQ(l.trans_pct_pairs.size(), l.trans_pct.count);
    ASSERT_EQ(l.rot_deg_per_m_pairs.size(), l.trans_pct.count);
    const ErrorStats pt = errorStats(l.trans_pct_pairs), pr = errorStats(l.rot_deg_per_m_pairs);
    EXPECT_EQ(pt.mean, l.trans_pct.mean);
    EXPECT_EQ(pt.max, l.trans_pct.max);
    EXPECT_EQ(pr.median, l.rot_deg_per_m.median);
    sum_t += l.trans_pct.mean;
    sum_r += l.rot_deg_per_m.mean;
  }
  EXPECT_GT(r.rpe[0].trans_pct.mean, r.rpe[4].trans_pct.mean);  // fixed noise shrinks with d
  EXPECT_NEAR(r.rpe_t_pct_length_mean, sum_t / 5, 1e-12);
  EXPECT_NEAR(r.rpe_r_deg_per_m_length_mean, sum_r / 5, 1e-12);
  // The headline pools every pair: the count-weighted mean of the per-length means.
  std::size_t pairs = 0;
  double weighted_t = 0, weighted_r = 0;
  for (const RpeLength& l : r.rpe) {
    pairs += l.trans_pct.count;
    weighted_t += l.trans_pct.mean * static_cast<double>(l.trans_pct.count);
    weighted_r += l.rot_deg_per_m.mean * static_cast<double>(l.rot_deg_per_m.count);
  }
  EXPECT_EQ(r.rpe_pooled_trans_pct.count, pairs);
  EXPECT_EQ(r.rpe_pooled_rot_deg_per_m.count, pairs);
  EXPECT_NEAR(r.rpe_t_pct, weighted_t / pairs, 1e-12);
  EXPECT_NEAR(r.rpe_r_deg_per_m, weighted_r / pairs, 1e-12);
  EXPECT_EQ(r.rpe_t_pct, r.rpe_pooled_trans_pct.mean);
  // Short lengths have more pairs and larger errors here, so pooling weighs them up.
  EXPECT_GT(r.rpe_t_pct, r.rpe_t_pct_length_mean);
}

// A straight level path, 81 poses 0.125 m apart (L = 10 m, exact in binary), and an estimate that
// jumps sideways by delta between poses m - 1 and m. With identical orientations t(E) is the
// difference of the two displacements, so a pair (i, j) has |t(E)| = delta exactly when
// i < m <= j, else 0. At length d = n s (n = 8, 16, .., 40 poses):
//  - the exact pairs j = i + n (i <= N - n) straddle the jump for i in [m - n, m - 1]: n pairs with
//    RPEt = 100 delta / (n s), together 100 delta / s, the same for every length;
//  - start poses with less than d of path left pair with the last pose while its distance is
//    within the tolerance, (N - i) s >= (1 - tol) d; those (i > m) carry no error.
// So length d has count_d = floor(N - (1 - tol) n) + 1 pairs and mean (100 delta / s) / count_d;
// the pooled mean is 5 (100 delta / s) / sum(count_d), the mean of the means
// (100 delta / s) / 5 * sum(1 / count_d). tol = 0.13 keeps (1 - tol) n off the integers.
TEST(Metrics, PooledRpeAgainstMeanOfLengthsKnownAnswer) {
  constexpr int N = 80, m = 40;
  constexpr double s = 0.125, delta = 0.01, tol = 0.13;
  PoseList gt, est;
  for (int k = 0; k <= N; ++k) {
    TimedPose p;
    p.t_ns = 100'000'000LL * k;
    p.p_world_body = {s * k, 0, 1};
    gt.push_back(p);
    if (k >= m) p.p_world_body.y() += delta;
    est.push_back(p);
  }
  EvalOptions o = withAlign(Alignment::kNone);
  o.rpe_tolerance = tol;
  const EvalResult r = evaluate(gt, est, o);
  ASSERT_EQ(r.gt_path_length_m, 10.0);
  const double per_length_sum = 100 * delta / s;  // 8 %
  std::size_t total = 0;
  double inv_sum = 0;
  for (std::size_t k = 0; k < 5; ++k) {
    const int n = 8 * static_cast<int>(k + 1);
    const std::size_t count = static_cast<std::size_t>(std::floor(N - (1 - tol) * n)) + 1;
    EXPECT_EQ(r.rpe[k].trans_pct.count, count) << n;
    EXPECT_NEAR(r.rpe[k].trans_pct.mean, per_length_sum / static_cast<double>(count), 1e-12) << n;
    EXPECT_NEAR(r.rpe[k].trans_pct.max, 100 * delta / (n * s), 1e-12) << n;
    EXPECT_EQ(r.rpe[k].rot_deg_per_m.max, 0.0);
    total += count;
    inv_sum += 1.0 / static_cast<double>(count);
  }
  EXPECT_EQ(total, 74u + 67u + 60u + 53u + 46u);
  EXPECT_EQ(r.rpe_pooled_trans_pct.count, total);
  EXPECT_NEAR(r.rpe_t_pct, 5 * per_length_sum / static_cast<double>(total), 1e-12);  // 0.13333 %
  EXPECT_NEAR(r.rpe_t_pct_length_mean, per_length_sum / 5 * inv_sum, 1e-12);         // 0.13714 %
  EXPECT_NEAR(r.rpe_t_pct, 0.1333333, 1e-6);
  EXPECT_NEAR(r.rpe_t_pct_length_mean, 0.1371411, 1e-6);
  EXPECT_EQ(r.rpe_r_deg_per_m, 0.0);
}

// rpg's rule: the lengths are fractions of the WHOLE ground truth's path, the pairs are found along
// the matched part. An estimate that starts 40 % of the way along a straight 10 m path at constant
// speed is scored at the same lengths as a complete one (1..5 m): a start pose pairs when at least
// (1 - tol) d of the 6 m matched path is left. (tol = 0.13 keeps those limits off the 0.1 m grid of
// the poses.)
TEST(Metrics, RpeLengthsComeFromTheWholeGroundTruthWhenTheEstimateStartsLate) {
  PoseList gt;
  for (int k = 0; k <= 500; ++k) {
    TimedPose p;
    p.t_ns = 20'000'000LL * k;
    p.p_world_body = {0.02 * k, 0, 1};  // 10 m at 1 m/s
    gt.push_back(p);
  }
  // The estimate: every 5th pose from k = 200 on (t = 4 s, 40 % of the path), 3 % too large.
  PoseList est;
  for (int k = 200; k <= 500; k += 5) est.push_back(gt[k]);
  est = transformed(est, Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero(), 1.03);
  EvalOptions o = withAlign(Alignment::kPosYaw);
  o.rpe_tolerance = 0.13;
  const EvalResult r = evaluate(gt, est, o);
  EXPECT_EQ(r.matches.size(), est.size());
  EXPECT_NEAR(r.gt_path_length_m, 10.0, 1e-9);
  EXPECT_NEAR(r.matched_gt_path_length_m, 6.0, 1e-9);
  ASSERT_EQ(r.rpe.size(), 5u);
  for (const RpeLength& l : r.rpe) {
    EXPECT_NEAR(l.length_m, l.fraction * 10.0, 1e-9);
    // Start poses (0.1 m apart) with at least 0.87 d of the 6 m left: 6 - 0.1 i >= 0.87 d.
    const std::size_t expected = static_cast<std::size_t>(std::floor((6.0 - 0.87 * l.length_m) / 0.1)) + 1;
    EXPECT_EQ(l.trans_pct.count, expected) << l.fraction;
    EXPECT_NEAR(l.trans_pct.mean, 3.0, 1e-9) << l.fraction;  // a scale error on a straight line
  }
  EXPECT_EQ(r.rpe[4].trans_pct.count, 17u);  // d = 5 m: start poses in the first 1.65 m of the 6
  // Cropping the ground truth to the estimate's span changes the lengths (and with them the pairs).
  const PoseList cropped(gt.begin() + 200, gt.end());
  const EvalResult c = evaluate(cropped, est, o);
  EXPECT_NEAR(c.gt_path_length_m, 6.0, 1e-9);
  EXPECT_NEAR(c.rpe[4].length_m, 3.0, 1e-9);
  EXPECT_GT(c.rpe[4].trans_pct.count, r.rpe[4].trans_pct.count);
  // An estimate covering less than 0.87 of a length has no pair there; the headline pools the
  // other lengths.
  const PoseList tail(est.end() - 20, est.end());  // the last 1.9 m: pairs at 1 and 2 m only
  const EvalResult t = evaluate(gt, tail, o);
  EXPECT_GT(t.rpe[0].trans_pct.count, 0u);
  EXPECT_EQ(t.rpe[2].trans_pct.count, 0u);
  EXPECT_EQ(t.rpe[4].trans_pct.count, 0u);
  EXPECT_EQ(t.rpe_pooled_trans_pct.count, t.rpe[0].trans_pct.count + t.rpe[1].trans_pct.count);
  EXPECT_NEAR(t.rpe_t_pct, 3.0, 1e-9);
}

// An estimator that stamps poses with the image time (camera clock) is td behind the IMU clock:
// t_imu = t_cam + td. Shifted by td it scores exactly as the IMU-stamped estimate; unshifted, every
// pose is compared with the ground truth |td| away and the errors grow by about speed * |td|.
TEST(Metrics, CameraClockEstimateShiftedByTdScoresAsTheImuClockedOne) {
  const PoseList gt200 = [] {
    PoseList g;  // wavyPath's motion at 200 Hz
    for (int k = 0; k < 6000; ++k) {
      const double t = 0.005 * k;
      TimedPose p;
      p.t_ns = 1'000'000'000 + 5'000'000LL * k;
      p.p_world_body = {3 * std::cos(0.2 * t) + 0.05 * t, 2 * std::sin(0.3 * t),
                        1.2 + 0.4 * std::sin(0.15 * t)};
      p.q_world_body = rotZ(0.2 * t) * rotX(0.2 * std::cos(0.4 * t));
      g.push_back(p);
    }
    return g;
  }();
  const std::int64_t td_ns = -10'000'000;  // -10 ms, two ground-truth steps
  // The IMU-clocked estimate: every 10th ground-truth pose with a small, fixed perturbation.
  PoseList est_imu;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.001, 0.001);
  for (std::size_t k = 100; k < gt200.size() - 100; k += 10) {
    TimedPose p = gt200[k];
    p.p_world_body += Eigen::Vector3d(u(rng), u(rng), u(rng));
    est_imu.push_back(p);
  }
  PoseList est_cam = est_imu;
  for (TimedPose& p : est_cam) p.t_ns -= td_ns;  // t_cam = t_imu - td
  const EvalResult imu = evaluate(gt200, est_imu);
  EvalOptions shifted;
  shifted.est_time_offset_ns = td_ns;
  const EvalResult cam = evaluate(gt200, est_cam, shifted);
  EXPECT_EQ(cam.est_time_offset_ns, td_ns);
  ASSERT_EQ(cam.matches.size(), imu.matches.size());
  for (std::size_t k = 0; k < cam.matches.size(); ++k) {
    EXPECT_EQ(cam.matches[k].gt_index, imu.matches[k].gt_index);
    EXPECT_EQ(cam.est_aligned[k].t_ns, imu.est_aligned[k].t_ns);  // on the IMU clock
  }
  EXPECT_EQ(cam.ate_m.rmse, imu.ate_m.rmse);
  EXPECT_EQ(cam.rpe_t_pct, imu.rpe_t_pct);
  EXPECT_EQ(cam.rpe_r_deg_per_m, imu.rpe_r_deg_per_m);
  // Unshifted: matched 10 ms off, at ~0.7 m/s every pose is ~7 mm off along the path (the
  // alignment absorbs only the part common to all), against a 1 mm perturbation.
  const EvalResult wrong = evaluate(gt200, est_cam);
  EXPECT_EQ(wrong.matches.size(), imu.matches.size());
  EXPECT_LT(imu.ate_m.rmse, 1.2e-3);
  EXPECT_GT(wrong.ate_m.rmse, imu.ate_m.rmse + 2e-3);
  EXPECT_GT(wrong.rpe_t_pct, imu.rpe_t_pct);
  EXPECT_GT(wrong.rpe_r_deg_per_m, imu.rpe_r_deg_per_m);
  // The offset is validated.
  EvalOptions huge;
  huge.est_time_offset_ns = 2'000'000'000'000'000;
  EXPECT_THROW(evaluate(gt200, est_cam, huge), std::invalid_argument);
}

TEST(Metrics, RpeIsUndefinedForAStandingGroundTruth) {
  PoseList gt = straightPath();
  for (TimedPose& p : gt) p.p_world_body = Eigen::Vector3d(1, 2, 3);
  const EvalResult r = evaluate(gt, gt, withAlign(Alignment::kNone));
  EXPECT_EQ(r.gt_path_length_m, 0.0);
  for (const RpeLength& l : r.rpe) EXPECT_EQ(l.trans_pct.count, 0u);
  EXPECT_TRUE(std::isnan(r.rpe_t_pct));
  EXPECT_TRUE(std::isnan(r.rpe_r_deg_per_m));
  EXPECT_THROW(evaluate(gt, gt, withAlign(Alignment::kSim3)), TrajectoryError);  // no scale
}

TEST(Association, NearestWithinMaxDt) {
  PoseList gt;  // 100 Hz from 1 s to 2 s
  for (int k = 0; k <= 100; ++k) {
    TimedPose p;
    p.t_ns = 1'000'000'000 + 10'000'000LL * k;
    p.p_world_body = {0.01 * k, 0, 0};
    gt.push_back(p);
  }
  PoseList est;
  auto add = [&](std::int64_t t_ns) {
    TimedPose p;
    p.t_ns = t_ns;
    est.push_back(p);
  };
  add(900'000'000);  // 100 ms before the first gt pose: dropped
  add(985'000'000);  // 15 ms before: gt 0
  for (int k = 1; k < 20; ++k) add(1'000'000'000 + 50'000'000LL * k + 3'000'000);  // +3 ms: gt 5k
  add(1'985'000'000);  // halfway between gt 98 and 99: the earlier
  add(2'019'000'000);  // 19 ms after the last: gt 100
  add(2'021'000'000);  // 21 ms after: dropped
  const std::vector<PosePair> pairs = associate(gt, est, 20'000'000);
  ASSERT_EQ(pairs.size(), est.size() - 2);
  EXPECT_EQ(pairs.front().est_index, 1u);
  EXPECT_EQ(pairs.front().gt_index, 0u);
  for (int k = 1; k < 20; ++k) {
    EXPECT_EQ(pairs[k].est_index, static_cast<std::size_t>(k + 1));
    EXPECT_EQ(pairs[k].gt_index, static_cast<std::size_t>(5 * k));
  }
  EXPECT_EQ(pairs[20].gt_index, 98u);
  EXPECT_EQ(pairs[21].gt_index, 100u);
  EXPECT_EQ(pairs[21].est_index, est.size() - 2);

  EXPECT_EQ(associate(gt, est, 2'000'000).size(), 0u);
  EXPECT_EQ(associate(gt, est, 3'000'000).size(), 19u);  // |dt| <= max_dt counts

  // An estimate offset by 3 ms, at the ground-truth positions, evaluates to zero; with a 2 ms
  // window nothing matches.
  PoseList shifted = gt;
  for (TimedPose& p : shifted) p.t_ns += 3'000'000;
  const EvalResult r = evaluate(gt, shifted, withAlign(Alignment::kNone));
  EXPECT_EQ(r.matches.size(), gt.size());
  EXPECT_EQ(r.ate_m.max, 0.0);
  EvalOptions tight = withAlign(Alignment::kNone);
  tight.max_dt_ns = 2'000'000;
  try {
    evaluate(gt, shifted, tight);
    ADD_FAILURE() << "expected a TrajectoryError";
  } catch (const TrajectoryError& e) {
    EXPECT_NE(std::string(e.what()).find("only 0 of 101 estimated poses"), std::string::npos) << e.what();
  }
}

TEST(Association, RejectsUnsortedInput) {
  PoseList gt = straightPath();
  PoseList est = gt;
  std::swap(est[5], est[6]);
  EXPECT_THROW(associate(gt, est, 20'000'000), TrajectoryError);
  EXPECT_THROW(evaluate(est, gt), TrajectoryError);
}

TEST(Alignment, UmeyamaRecoversAKnownTransform) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-5, 5);
  Eigen::Matrix3Xd p_est(3, 50);
  for (Eigen::Index k = 0; k < p_est.cols(); ++k) p_est.col(k) = Eigen::Vector3d(u(rng), u(rng), u(rng));
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(2.5, Eigen::Vector3d(-1, 0.3, 0.8).normalized()).toRotationMatrix();
  const Eigen::Vector3d t(1.5, -7, 30);
  const Eigen::Matrix3Xd p_gt = (R * p_est).colwise() + t;

  const SimilarityTransform se3 = alignPositions(p_gt, p_est, Alignment::kSE3);
  EXPECT_NEAR((se3.R_gt_est - R).norm(), 0.0, 1e-12);
  EXPECT_NEAR((se3.t_gt_est - t).norm(), 0.0, 1e-12);
  EXPECT_EQ(se3.scale, 1.0);

  const Eigen::Matrix3Xd p_gt_scaled = (2.5 * R * p_est).colwise() + t;
  const SimilarityTransform sim3 = alignPositions(p_gt_scaled, p_est, Alignment::kSim3);
  EXPECT_NEAR(sim3.scale, 2.5, 1e-12);
  EXPECT_NEAR((sim3.R_gt_est - R).norm(), 0.0, 1e-12);
  EXPECT_NEAR((sim3.t_gt_est - t).norm(), 0.0, 1e-11);
  EXPECT_NEAR((sim3.apply(p_est.col(3)) - p_gt_scaled.col(3)).norm(), 0.0, 1e-11);

  // Planar points: the reflection that also fits them is not taken.
  Eigen::Matrix3Xd flat = p_est;
  flat.row(2).setZero();
  const SimilarityTransform planar = alignPositions((R * flat).colwise() + t, flat, Alignment::kSE3);
  EXPECT_NEAR(planar.R_gt_est.determinant(), 1.0, 1e-12);
  EXPECT_NEAR((planar.R_gt_est - R).norm(), 0.0, 1e-12);

  // posyaw only rotates about z.
  const SimilarityTransform yaw = alignPositions(p_gt, p_est, Alignment::kPosYaw);
  EXPECT_NEAR((yaw.R_gt_est.col(2) - Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-15);
  EXPECT_NEAR(yaw.R_gt_est.determinant(), 1.0, 1e-12);

  EXPECT_THROW(alignPositions(p_gt.leftCols(2), p_est.leftCols(2), Alignment::kSE3), TrajectoryError);
  EXPECT_THROW(alignPositions(p_gt, p_est.leftCols(10), Alignment::kNone), TrajectoryError);
  EXPECT_NO_THROW(alignPositions(p_gt.leftCols(2), p_est.leftCols(2), Alignment::kPosYaw));
}

TEST(EvalOptionsTest, ValidateNamesTheField) {
  EXPECT_NO_THROW(EvalOptions().validate());
  auto message = [](EvalOptions o) -> std::string {
    try {
      o.validate();
    } catch (const std::invalid_argument& e) {
      return e.what();
    }
    return "";
  };
  EvalOptions o;
  o.max_dt_ns = -1;
  EXPECT_EQ(message(o).rfind("max_dt_ns:", 0), 0u);
  o = {};
  o.rpe_fractions = {0.1, 1.5};
  EXPECT_EQ(message(o).rfind("rpe_fractions:", 0), 0u);
  o.rpe_fractions = {};
  EXPECT_EQ(message(o).rfind("rpe_fractions:", 0), 0u);
  o = {};
  o.rpe_tolerance = 0;
  EXPECT_EQ(message(o).rfind("rpe_tolerance:", 0), 0u);
  o.rpe_tolerance = std::nan("");
  EXPECT_EQ(message(o).rfind("rpe_tolerance:", 0), 0u);
  o = {};
  o.est_time_offset_ns = -2'000'000'000'000'000;
  EXPECT_EQ(message(o).rfind("est_time_offset_ns:", 0), 0u);
}

TEST(EvalOptionsTest, AlignmentNames) {
  for (const Alignment a : {Alignment::kNone, Alignment::kPosYaw, Alignment::kSE3, Alignment::kSim3})
    EXPECT_EQ(parseAlignment(alignmentName(a)), a);
  EXPECT_FALSE(parseAlignment("SE3").has_value());
  EXPECT_FALSE(parseAlignment("").has_value());
}

TEST(Metrics, TooFewMatchesIsAnError) {
  const PoseList gt = straightPath();
  const PoseList est(gt.begin(), gt.begin() + 2);
  EXPECT_THROW(evaluate(gt, est), TrajectoryError);
  EXPECT_NO_THROW(evaluate(gt, PoseList(gt.begin(), gt.begin() + 3)));
}

}  // namespace
}  // namespace palsim::trajectories
