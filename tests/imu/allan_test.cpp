// Allan deviation: the estimator on signals with a closed-form curve, the fit on exact curves, and
// the recovery of the configured noise from a long simulated static IMU.
#include "sim/imu/allan.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <vector>

#include "sim/imu/imu_model.h"

namespace palsim::imu {
namespace {

TEST(Allan, ClusterSizesAreDistinctAndLogSpaced) {
  const std::vector<double> x(1000, 1.0);
  const auto curve = allanDeviation(x, 0.01, 10);
  ASSERT_FALSE(curve.empty());
  EXPECT_EQ(curve.front().m, 1);
  EXPECT_DOUBLE_EQ(curve.front().tau_s, 0.01);
  EXPECT_LE(curve.back().m, 499);
  for (std::size_t i = 1; i < curve.size(); ++i) {
    EXPECT_GT(curve[i].m, curve[i - 1].m);
    EXPECT_DOUBLE_EQ(curve[i].tau_s, double(curve[i].m) * 0.01);
  }
  // 10 per decade from m = 1: m = 10 and m = 100 are on the grid.
  int decades = 0;
  for (const AllanPoint& p : curve) decades += p.m == 10 || p.m == 100;
  EXPECT_EQ(decades, 2);
  for (const AllanPoint& p : curve) EXPECT_EQ(p.adev, 0.0) << "a constant has no Allan deviation";
}

// A rate ramp x = r t has the exact Allan variance r^2 tau^2 / 2 at every tau (overlapping or not).
TEST(Allan, RateRampHasTheClosedFormCurve) {
  const double dt = 0.005, r = 0.3;
  std::vector<double> x(20000);
  for (std::size_t i = 0; i < x.size(); ++i) x[i] = 5.0 + r * double(i) * dt;
  for (const AllanPoint& p : allanDeviation(x, dt, 5)) {
    EXPECT_NEAR(p.adev / (r * p.tau_s / std::sqrt(2.0)), 1, 1e-7) << "tau=" << p.tau_s;
  }
}

// White noise of density N sampled at dt has Allan deviation N / sqrt(tau) at every m.
TEST(Allan, WhiteNoiseFollowsTheMinusHalfSlope) {
  const double dt = 0.01, density = 0.02;
  ImuNoiseOptions o;
  o.gyroscope_noise_density = density;
  o.gyroscope_random_walk = 0;
  ImuSimulator sim(o, 1 / dt, 4);
  std::vector<double> x(200000);
  for (double& v : x) v = sim.measure(0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()).gyro_radps.y();
  for (const AllanPoint& p : allanDeviation(x, dt, 4)) {
    if (p.m > 2000) break;  // the statistical error grows past this; 5 rel_error bounds it
    EXPECT_NEAR(p.adev * std::sqrt(p.tau_s) / density, 1, 5 * p.rel_error) << "tau=" << p.tau_s;
  }
}

TEST(Allan, FitRecoversTheTermsOfAnExactCurve) {
  const double N = 2e-3, K = 3e-3;
  std::vector<AllanPoint> curve;
  for (double tau = 0.005; tau < 2000; tau *= 1.3) {
    AllanPoint p;
    p.tau_s = tau;
    p.m = 1;
    p.adev = std::sqrt(N * N / tau + K * K * tau / 3);
    p.rel_error = 0.01 * (1 + tau);
    curve.push_back(p);
  }
  const AllanNoiseFit fit = fitWhiteNoiseAndRandomWalk(curve, 0, 1e9);
  EXPECT_NEAR(fit.white_noise_density / N, 1, 1e-12);
  EXPECT_NEAR(fit.random_walk / K, 1, 1e-12);
  EXPECT_EQ(fit.num_points, int(curve.size()));

  // Pure white noise: the walk term comes out zero, not negative or NaN.
  for (AllanPoint& p : curve) p.adev = N / std::sqrt(p.tau_s) * (1 + 0.01 * std::sin(p.tau_s));
  const AllanNoiseFit white = fitWhiteNoiseAndRandomWalk(curve, 0, 1e9);
  EXPECT_NEAR(white.white_noise_density / N, 1, 0.01);
  EXPECT_GE(white.random_walk, 0);
  EXPECT_LT(white.random_walk, 1e-3 * N);

  EXPECT_THROW(fitWhiteNoiseAndRandomWalk(curve, 1e6, 1e7), std::invalid_argument);
}

TEST(Allan, BadArgumentsAreRejected) {
  EXPECT_THROW(allanDeviation({1, 2}, 0.01), std::invalid_argument);
  EXPECT_THROW(allanDeviation({1, 2, 3}, 0.0), std::invalid_argument);
  EXPECT_THROW(allanDeviation({1, 2, 3}, 0.01, 0), std::invalid_argument);
}

// (1) A 2.5 h static IMU at 200 Hz with the EuRoC ADIS16448 model: the Allan fit recovers the noise
// density N (+-10 %) and the bias random walk K (+-25 %) on every axis of both sensors.
//
// N is read from the joint least-squares fit of sigma^2 = N^2 / tau + K^2 tau / 3, not from the raw
// curve at tau = 1 s: for this accelerometer the two terms cross near tau = sqrt(3) N / K = 1.15 s,
// so the raw deviation at 1 s is ~sqrt(1 + K^2 / (3 N^2)) = 1.32 times N (checked below). The fit
// separates the terms; the white-noise term then dominates the many short-tau points, which pin N
// to ~0.2 %. K comes from the long-tau points, whose few independent clusters make it the noisier
// estimate (over 30 seeds: rms error 6 % gyro, 2 % accel, worst 20 %); the fit stops at T/20, past
// which a point holds fewer than ~20 independent clusters and adds more scatter than information.
TEST(Allan, StaticImuRecoversTheConfiguredNoise) {
  const double rate_hz = 200, dt = 1 / rate_hz, g = 9.81;
  const std::int64_t n = std::int64_t(2.5 * 3600 * rate_hz);
  const ImuNoiseOptions o;  // EuRoC ADIS16448
  ImuSimulator sim(o, rate_hz, 2024);
  const Eigen::Vector3d omega = Eigen::Vector3d::Zero();
  const Eigen::Vector3d force = specificForce(Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero(), g);
  std::vector<std::vector<double>> axes(6, std::vector<double>(std::size_t(n)));
  for (std::int64_t k = 0; k < n; ++k) {
    const ImuMeasurement m = sim.measure(k * 5000000, omega, force);
    for (int i = 0; i < 3; ++i) {
      axes[std::size_t(i)][std::size_t(k)] = m.gyro_radps[i];
      axes[std::size_t(3 + i)][std::size_t(k)] = m.accel_mps2[i];
    }
  }
  const double duration_s = double(n) * dt;
  for (int c = 0; c < 6; ++c) {
    const bool gyro = c < 3;
    const double N = gyro ? o.gyroscope_noise_density : o.accelerometer_noise_density;
    const double K = gyro ? o.gyroscope_random_walk : o.accelerometer_random_walk;
    const auto curve = allanDeviation(axes[std::size_t(c)], dt);
    const AllanNoiseFit fit = fitWhiteNoiseAndRandomWalk(curve, 0, duration_s / 20);
    double adev_1s = 0;
    for (const AllanPoint& p : curve) {
      if (p.m == std::int64_t(rate_hz)) adev_1s = p.adev;
    }
    std::printf(
        "%s %c: N %.5e (configured %.5e, %+.2f%%)  K %.5e (configured %.5e, %+.2f%%)  "
        "raw adev(1 s) / N = %.3f  [%d points]\n",
        gyro ? "gyro " : "accel", "xyz"[c % 3], fit.white_noise_density, N,
        100 * (fit.white_noise_density / N - 1), fit.random_walk, K, 100 * (fit.random_walk / K - 1),
        adev_1s / N, fit.num_points);
    EXPECT_NEAR(fit.white_noise_density / N, 1, 0.10) << (gyro ? "gyro" : "accel") << " axis " << c % 3;
    EXPECT_NEAR(fit.random_walk / K, 1, 0.25) << (gyro ? "gyro" : "accel") << " axis " << c % 3;
    // Why not the raw curve: the accelerometer's walk lifts it ~30 % above N at tau = 1 s.
    if (!gyro) {
      EXPECT_GT(adev_1s / N, 1.2);
    }
  }
}

}  // namespace
}  // namespace palsim::imu
