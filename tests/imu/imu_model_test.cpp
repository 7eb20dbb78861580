// The IMU measurement model: exactness without noise, each term on its own, the statistics of the
// discrete noise, determinism and regeneration, specific force, option validation and the VINS-Mono
// parameter conversion.
#include "sim/imu/imu_model.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

namespace palsim::imu {
namespace {

constexpr double kRateHz = 200;
constexpr double kDt = 1 / kRateHz;
constexpr std::int64_t kPeriodNs = 5000000;

ImuNoiseOptions noiseFree() {
  ImuNoiseOptions o;
  o.gyroscope_noise_density = 0;
  o.gyroscope_random_walk = 0;
  o.accelerometer_noise_density = 0;
  o.accelerometer_random_walk = 0;
  return o;
}

// A varied, non-trivial ideal input for sample k.
Eigen::Vector3d omegaAt(std::int64_t k) {
  const double t = double(k) * kDt;
  return {0.7 * std::sin(1.3 * t), -0.4 * std::cos(0.9 * t) + 0.1, 1.1 * std::sin(0.5 * t + 0.3)};
}
Eigen::Vector3d forceAt(std::int64_t k) {
  const double t = double(k) * kDt;
  return {1.5 * std::cos(2.1 * t), 0.8 * std::sin(1.7 * t) - 0.2, 9.81 + 0.6 * std::sin(3.1 * t)};
}

// Relative standard error of a sample standard deviation from n Gaussian samples:
// (n - 1) s^2 / sigma^2 ~ chi^2(n - 1), so s / sigma has sd ~ 1 / sqrt(2 (n - 1)).
double stdRelativeError(double n) { return 1 / std::sqrt(2 * (n - 1)); }

// ---------------------------------------------------------------------------------------------------
// (2) Noise free: the output is the ideal input, bit for bit.

TEST(ImuModel, DisabledOutputIsTheIdealInput) {
  ImuNoiseOptions o;  // EuRoC noise, plus terms that would all change the output
  o.gyroscope_bias_initial = {0.01, 0.02, 0.03};
  o.accelerometer_bias_initial_sigma = 0.1;
  o.gyroscope_scale_misalignment(0, 1) = 0.01;
  o.accelerometer_saturation_mps2 = 1;
  o.gyroscope_resolution_radps = 0.1;
  o.enabled = false;
  ImuSimulator sim(o, kRateHz, 3);
  for (std::int64_t k = 0; k < 1000; ++k) {
    ImuBiases b;
    const ImuMeasurement m = sim.measure(k * kPeriodNs, omegaAt(k), forceAt(k), &b);
    EXPECT_EQ(m.t_ns, k * kPeriodNs);
    ASSERT_EQ(m.gyro_radps, omegaAt(k)) << "k=" << k;
    ASSERT_EQ(m.accel_mps2, forceAt(k)) << "k=" << k;
    ASSERT_EQ(b.gyro_radps, Eigen::Vector3d::Zero());
    ASSERT_EQ(b.accel_mps2, Eigen::Vector3d::Zero());
  }
}

TEST(ImuModel, AllTermsZeroOutputIsTheIdealInput) {
  ImuSimulator sim(noiseFree(), kRateHz, 3);
  for (std::int64_t k = 0; k < 1000; ++k) {
    const ImuMeasurement m = sim.measure(k * kPeriodNs, omegaAt(k), forceAt(k));
    ASSERT_EQ(m.gyro_radps, omegaAt(k)) << "k=" << k;
    ASSERT_EQ(m.accel_mps2, forceAt(k)) << "k=" << k;
  }
}

// ---------------------------------------------------------------------------------------------------
// (3) Each term on its own.

TEST(ImuModel, ScaleAndMisalignmentAreExact) {
  ImuNoiseOptions o = noiseFree();
  o.gyroscope_scale_misalignment << 1.01, 0.002, -0.003, 0.001, 0.995, 0.004, -0.002, 0.003, 1.02;
  o.accelerometer_scale_misalignment << 0.98, -0.01, 0.02, 0.005, 1.03, -0.004, 0.01, 0.002, 1.005;
  ImuSimulator sim(o, kRateHz, 3);
  for (std::int64_t k = 0; k < 200; ++k) {
    const ImuMeasurement m = sim.measure(k * kPeriodNs, omegaAt(k), forceAt(k));
    const Eigen::Vector3d gyro = o.gyroscope_scale_misalignment * omegaAt(k);
    const Eigen::Vector3d accel = o.accelerometer_scale_misalignment * forceAt(k);
    ASSERT_EQ(m.gyro_radps, gyro) << "k=" << k;
    ASSERT_EQ(m.accel_mps2, accel) << "k=" << k;
  }
}

TEST(ImuModel, SaturationClampsEachAxis) {
  ImuNoiseOptions o = noiseFree();
  o.gyroscope_saturation_radps = 0.5;
  o.accelerometer_saturation_mps2 = 2 * 9.81;
  ImuSimulator sim(o, kRateHz, 3);
  const ImuMeasurement m =
      sim.measure(0, Eigen::Vector3d(0.7, -3.0, 0.2), Eigen::Vector3d(-25.0, 19.0, 100.0));
  EXPECT_EQ(m.gyro_radps, Eigen::Vector3d(0.5, -0.5, 0.2));
  EXPECT_EQ(m.accel_mps2, Eigen::Vector3d(-19.62, 19.0, 19.62));
}

// Saturation acts on the noisy value (range of the sensor), before quantization.
TEST(ImuModel, SaturationAppliesToTheNoisyValue) {
  ImuNoiseOptions o;
  o.gyroscope_saturation_radps = 1.0;
  o.accelerometer_saturation_mps2 = 10.0;
  ImuSimulator sim(o, kRateHz, 11);
  for (std::int64_t k = 0; k < 2000; ++k) {
    const ImuMeasurement m =
        sim.measure(k * kPeriodNs, Eigen::Vector3d(1.0, -1.0, 5.0), Eigen::Vector3d(10, -10, 0));
    ASSERT_LE(m.gyro_radps.cwiseAbs().maxCoeff(), 1.0);
    ASSERT_EQ(m.gyro_radps.z(), 1.0);
    ASSERT_LE(m.accel_mps2.head<2>().cwiseAbs().maxCoeff(), 10.0);
  }
}

TEST(ImuModel, QuantizationLandsOnMultiplesOfTheLsb) {
  // ADIS16448-like LSBs: 0.04 deg/s and 0.833 mg (neither exactly representable).
  ImuNoiseOptions o;
  o.gyroscope_resolution_radps = 0.04 * std::numbers::pi / 180;
  o.accelerometer_resolution_mps2 = 0.833e-3 * 9.80665;
  ImuNoiseOptions ideal_o = o;
  ideal_o.gyroscope_resolution_radps = 0;
  ideal_o.accelerometer_resolution_mps2 = 0;
  ImuSimulator sim(o, kRateHz, 5), unquantized(ideal_o, kRateHz, 5);
  const auto check = [](double q, double raw, double lsb) {
    const double n = q / lsb;
    EXPECT_NEAR(n, std::round(n), 1e-9 * std::max(1.0, std::abs(n))) << "q=" << q;
    EXPECT_LE(std::abs(q - raw), 0.5 * lsb * (1 + 1e-12)) << "q=" << q << " raw=" << raw;
  };
  for (std::int64_t k = 0; k < 2000; ++k) {
    const ImuMeasurement m = sim.measure(k * kPeriodNs, omegaAt(k), forceAt(k));
    const ImuMeasurement r = unquantized.measure(k * kPeriodNs, omegaAt(k), forceAt(k));
    for (int i = 0; i < 3; ++i) {
      check(m.gyro_radps[i], r.gyro_radps[i], o.gyroscope_resolution_radps);
      check(m.accel_mps2[i], r.accel_mps2[i], o.accelerometer_resolution_mps2);
    }
  }
}

TEST(ImuModel, QuantizationWithPowerOfTwoLsbIsExact) {
  ImuNoiseOptions o = noiseFree();
  o.gyroscope_resolution_radps = 1.0 / 1024;
  o.accelerometer_resolution_mps2 = 1.0 / 256;
  ImuSimulator sim(o, kRateHz, 5);
  const ImuMeasurement m = sim.measure(0, Eigen::Vector3d(3.0 / 1024 + 0.4 / 1024, -0.6 / 1024, 0.5 / 1024),
                                       Eigen::Vector3d(9.81, -0.49 / 256, 1.51 / 256));
  EXPECT_EQ(m.gyro_radps, Eigen::Vector3d(3.0 / 1024, -1.0 / 1024, 1.0 / 1024));  // halves away from 0
  EXPECT_EQ(m.accel_mps2, Eigen::Vector3d(std::round(9.81 * 256) / 256, -0.0, 2.0 / 256));
}

// Saturation at a range that is a multiple of the LSB, then quantization: stays inside the range.
TEST(ImuModel, SaturationThenQuantization) {
  ImuNoiseOptions o = noiseFree();
  o.gyroscope_saturation_radps = 0.5;
  o.gyroscope_resolution_radps = 1.0 / 64;
  ImuSimulator sim(o, kRateHz, 5);
  EXPECT_EQ(sim.measure(0, Eigen::Vector3d(0.9, -0.9, 0.3), Eigen::Vector3d::Zero()).gyro_radps,
            Eigen::Vector3d(0.5, -0.5, std::round(0.3 * 64) / 64));
}

TEST(ImuModel, FixedTurnOnBiasIsAddedAndReported) {
  ImuNoiseOptions o = noiseFree();
  o.gyroscope_bias_initial = {0.002, -0.003, 0.001};
  o.accelerometer_bias_initial = {0.05, 0.02, -0.1};
  ImuSimulator sim(o, kRateHz, 5);
  for (std::int64_t k = 0; k < 100; ++k) {
    ImuBiases b;
    const ImuMeasurement m = sim.measure(k * kPeriodNs, omegaAt(k), forceAt(k), &b);
    ASSERT_EQ(b.gyro_radps, o.gyroscope_bias_initial);
    ASSERT_EQ(b.accel_mps2, o.accelerometer_bias_initial);
    ASSERT_EQ(m.gyro_radps, Eigen::Vector3d(omegaAt(k) + o.gyroscope_bias_initial));
    ASSERT_EQ(m.accel_mps2, Eigen::Vector3d(forceAt(k) + o.accelerometer_bias_initial));
  }
}

// The random turn-on bias: constant within a run, drawn per seed with the configured sigma.
TEST(ImuModel, RandomTurnOnBiasHasTheConfiguredSpread) {
  ImuNoiseOptions o = noiseFree();
  o.gyroscope_bias_initial = {0.001, 0, 0};
  o.gyroscope_bias_initial_sigma = 0.01;
  o.accelerometer_bias_initial_sigma = 0.2;
  const int seeds = 4000;
  double sg = 0, sa = 0, mg = 0;
  for (int s = 0; s < seeds; ++s) {
    ImuSimulator sim(o, kRateHz, std::uint64_t(s));
    const ImuBiases b0 = sim.biases();
    ImuBiases b;
    for (int k = 0; k < 3; ++k)
      sim.measure(k * kPeriodNs, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), &b);
    ASSERT_EQ(b.gyro_radps, b0.gyro_radps);
    ASSERT_EQ(b.accel_mps2, b0.accel_mps2);
    mg += b0.gyro_radps.x();
    sg += (b0.gyro_radps - o.gyroscope_bias_initial).squaredNorm();
    sa += b0.accel_mps2.squaredNorm();
  }
  const double n = 3.0 * seeds;
  EXPECT_NEAR(mg / seeds, 0.001, 6 * 0.01 / std::sqrt(double(seeds)));
  EXPECT_NEAR(std::sqrt(sg / n) / 0.01, 1, 6 * stdRelativeError(n));
  EXPECT_NEAR(std::sqrt(sa / n) / 0.2, 1, 6 * stdRelativeError(n));
}

// The bias reported with sample k is the one inside sample k: with zero input and no white noise
// the output is exactly the reported bias.
TEST(ImuModel, ReportedBiasIsTheBiasOfThatSample) {
  ImuNoiseOptions o;
  o.gyroscope_noise_density = 0;
  o.accelerometer_noise_density = 0;
  o.gyroscope_bias_initial_sigma = 1e-3;
  ImuSimulator sim(o, kRateHz, 9);
  Eigen::Vector3d previous = Eigen::Vector3d::Constant(NAN);
  for (std::int64_t k = 0; k < 500; ++k) {
    const ImuBiases next = sim.biases();
    ImuBiases b;
    const ImuMeasurement m = sim.measure(k * kPeriodNs, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), &b);
    ASSERT_EQ(b.gyro_radps, next.gyro_radps);
    ASSERT_EQ(m.gyro_radps, b.gyro_radps) << "k=" << k;
    ASSERT_EQ(m.accel_mps2, b.accel_mps2) << "k=" << k;
    if (k > 0) {
      ASSERT_NE(b.gyro_radps, previous) << "the bias walks every sample";
    }
    previous = b.gyro_radps;
  }
}

// ---------------------------------------------------------------------------------------------------
// (4) Discrete noise statistics: white noise sigma / sqrt(dt) per sample, bias steps
// sigma_b * sqrt(dt), independent axes. Bounds: 6 standard errors for n samples (chi-square spread
// of a sample standard deviation; 1/sqrt(n) for means and correlations).

TEST(ImuModel, WhiteNoisePerSampleIsDensityOverSqrtDt) {
  ImuNoiseOptions o;
  o.gyroscope_random_walk = 0;
  o.accelerometer_random_walk = 0;
  ImuSimulator sim(o, kRateHz, 21);
  const int n = 200000;
  Eigen::Vector3d sum_g = Eigen::Vector3d::Zero(), sum_a = Eigen::Vector3d::Zero();
  Eigen::Vector3d sq_g = Eigen::Vector3d::Zero(), sq_a = Eigen::Vector3d::Zero();
  Eigen::Vector3d xy_g = Eigen::Vector3d::Zero();  // products xy, yz, zx of the gyro noise
  double ga = 0;                                   // gyro x * accel x
  for (int k = 0; k < n; ++k) {
    const ImuMeasurement m = sim.measure(k * kPeriodNs, omegaAt(k), forceAt(k));
    const Eigen::Vector3d eg = m.gyro_radps - omegaAt(k), ea = m.accel_mps2 - forceAt(k);
    sum_g += eg;
    sum_a += ea;
    sq_g += eg.cwiseProduct(eg);
    sq_a += ea.cwiseProduct(ea);
    xy_g += Eigen::Vector3d(eg.x() * eg.y(), eg.y() * eg.z(), eg.z() * eg.x());
    ga += eg.x() * ea.x();
  }
  const double sigma_g = o.gyroscope_noise_density / std::sqrt(kDt);
  const double sigma_a = o.accelerometer_noise_density / std::sqrt(kDt);
  const double tol_std = 6 * stdRelativeError(n), tol_mean = 6 / std::sqrt(double(n));
  for (int i = 0; i < 3; ++i) {
    const double std_g = std::sqrt(sq_g[i] / n), std_a = std::sqrt(sq_a[i] / n);
    std::printf(
        "white noise axis %d: gyro std %.6e (expected %.6e, %+.3f%%), accel std %.6e (expected "
        "%.6e, %+.3f%%), tolerance %.2f%%\n",
        i, std_g, sigma_g, 100 * (std_g / sigma_g - 1), std_a, sigma_a, 100 * (std_a / sigma_a - 1),
        100 * tol_std);
    EXPECT_NEAR(std_g / sigma_g, 1, tol_std) << "gyro axis " << i;
    EXPECT_NEAR(std_a / sigma_a, 1, tol_std) << "accel axis " << i;
    EXPECT_NEAR(sum_g[i] / n / sigma_g, 0, tol_mean) << "gyro axis " << i;
    EXPECT_NEAR(sum_a[i] / n / sigma_a, 0, tol_mean) << "accel axis " << i;
    EXPECT_NEAR(xy_g[i] / n / (sigma_g * sigma_g), 0, tol_mean) << "gyro axis pair " << i;
  }
  EXPECT_NEAR(ga / n / (sigma_g * sigma_a), 0, tol_mean);
}

TEST(ImuModel, BiasStepsAreRandomWalkTimesSqrtDt) {
  ImuNoiseOptions o;
  ImuSimulator sim(o, kRateHz, 22);
  const int n = 100000;
  Eigen::Vector3d sq_g = Eigen::Vector3d::Zero(), sq_a = Eigen::Vector3d::Zero();
  ImuBiases prev = sim.biases();
  for (int k = 0; k < n; ++k) {
    sim.measure(k * kPeriodNs, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
    const ImuBiases& b = sim.biases();
    const Eigen::Vector3d dg = b.gyro_radps - prev.gyro_radps, da = b.accel_mps2 - prev.accel_mps2;
    sq_g += dg.cwiseProduct(dg);
    sq_a += da.cwiseProduct(da);
    prev = b;
  }
  const double step_g = o.gyroscope_random_walk * std::sqrt(kDt);
  const double step_a = o.accelerometer_random_walk * std::sqrt(kDt);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(std::sqrt(sq_g[i] / n) / step_g, 1, 6 * stdRelativeError(n)) << "gyro axis " << i;
    EXPECT_NEAR(std::sqrt(sq_a[i] / n) / step_a, 1, 6 * stdRelativeError(n)) << "accel axis " << i;
  }
}

// ---------------------------------------------------------------------------------------------------
// (5) Determinism and regeneration.

ImuNoiseOptions everything() {
  ImuNoiseOptions o;
  o.gyroscope_bias_initial_sigma = 1e-3;
  o.accelerometer_bias_initial_sigma = 0.05;
  o.gyroscope_scale_misalignment(1, 0) = 2e-3;
  o.accelerometer_scale_misalignment(2, 2) = 1.01;
  o.gyroscope_resolution_radps = 1e-4;
  o.accelerometer_saturation_mps2 = 40;
  return o;
}

std::vector<ImuMeasurement> run(ImuSimulator& sim, std::int64_t k0, std::int64_t count,
                                std::vector<ImuBiases>* biases = nullptr) {
  std::vector<ImuMeasurement> out;
  for (std::int64_t k = k0; k < k0 + count; ++k) {
    ImuBiases b;
    out.push_back(sim.measure(k * kPeriodNs, omegaAt(k), forceAt(k), &b));
    if (biases) biases->push_back(b);
  }
  return out;
}

void expectSame(const std::vector<ImuMeasurement>& a, const std::vector<ImuMeasurement>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    ASSERT_EQ(a[i].t_ns, b[i].t_ns);
    ASSERT_EQ(a[i].gyro_radps, b[i].gyro_radps) << "sample " << i;
    ASSERT_EQ(a[i].accel_mps2, b[i].accel_mps2) << "sample " << i;
  }
}

TEST(ImuModel, SameOptionsAndSeedGiveTheSameStream) {
  ImuSimulator a(everything(), kRateHz, 77), b(everything(), kRateHz, 77), c(everything(), kRateHz, 78);
  const auto ra = run(a, 0, 3000), rb = run(b, 0, 3000), rc = run(c, 0, 3000);
  expectSame(ra, rb);
  int differ = 0;
  for (std::size_t i = 0; i < ra.size(); ++i) differ += ra[i].gyro_radps != rc[i].gyro_radps;
  EXPECT_EQ(differ, 3000) << "another seed gives another stream";
}

// Pins the channel layout and discretization of the simulator (a change is a change of every
// dataset): first gyro and accel sample of the default model for seed 1 at 200 Hz.
TEST(ImuModel, PinnedFirstSample) {
  ImuSimulator sim(ImuNoiseOptions{}, kRateHz, 1);
  const ImuMeasurement m = sim.measure(0, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero());
  EXPECT_DOUBLE_EQ(m.gyro_radps.x(), 0.00088928783124738277);
  EXPECT_DOUBLE_EQ(m.accel_mps2.z(), 0.0036141623278720383);
}

TEST(ImuModel, SeekRegeneratesAnyStretchExactly) {
  ImuSimulator full(everything(), kRateHz, 99);
  std::vector<ImuBiases> full_biases;
  const auto all = run(full, 0, 5000, &full_biases);
  for (std::int64_t k0 : {0, 1, 1234, 4999}) {
    ImuSimulator part(everything(), kRateHz, 99);
    part.seek(k0);
    EXPECT_EQ(part.sampleIndex(), k0);
    std::vector<ImuBiases> part_biases;
    const auto stretch = run(part, k0, 5000 - k0, &part_biases);
    expectSame(stretch, std::vector<ImuMeasurement>(all.begin() + k0, all.end()));
    for (std::size_t i = 0; i < part_biases.size(); ++i) {
      ASSERT_EQ(part_biases[i].gyro_radps, full_biases[std::size_t(k0) + i].gyro_radps);
      ASSERT_EQ(part_biases[i].accel_mps2, full_biases[std::size_t(k0) + i].accel_mps2);
    }
  }
  // Seeking backwards on a used simulator works as well.
  full.seek(10);
  expectSame(run(full, 10, 20), std::vector<ImuMeasurement>(all.begin() + 10, all.begin() + 30));
  EXPECT_THROW(full.seek(-1), std::invalid_argument);
}

// Draws are per (seed, sample, channel): switching one term off leaves the others' draws unchanged.
TEST(ImuModel, TermsDrawFromIndependentChannels) {
  ImuNoiseOptions no_accel = everything();
  no_accel.accelerometer_noise_density = 0;
  no_accel.accelerometer_random_walk = 0;
  no_accel.accelerometer_bias_initial_sigma = 0;
  ImuSimulator a(everything(), kRateHz, 5), b(no_accel, kRateHz, 5);
  for (std::int64_t k = 0; k < 1000; ++k) {
    const ImuMeasurement ma = a.measure(k * kPeriodNs, omegaAt(k), forceAt(k));
    const ImuMeasurement mb = b.measure(k * kPeriodNs, omegaAt(k), forceAt(k));
    ASSERT_EQ(ma.gyro_radps, mb.gyro_radps) << "k=" << k;
  }
}

// ---------------------------------------------------------------------------------------------------
// (6) Specific force.

TEST(ImuModel, SpecificForceAtRestLevelIsPlusG) {
  const Eigen::Vector3d f = specificForce(Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero(), 9.81);
  EXPECT_EQ(f, Eigen::Vector3d(0, 0, 9.81));
  // Yaw does not change it.
  const Eigen::Quaterniond yaw(Eigen::AngleAxisd(1.2, Eigen::Vector3d::UnitZ()));
  EXPECT_LT((specificForce(yaw, Eigen::Vector3d::Zero(), 9.81) - Eigen::Vector3d(0, 0, 9.81)).norm(), 1e-14);
}

TEST(ImuModel, SpecificForceRotatedAndAccelerating) {
  const double g = 9.80665;
  // Rolled +90 deg about x: body y points up (R_world_body * e_y = e_z), so +g appears on body y.
  const Eigen::Quaterniond roll(Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitX()));
  EXPECT_LT((specificForce(roll, Eigen::Vector3d::Zero(), g) - Eigen::Vector3d(0, g, 0)).norm(), 1e-14);
  // Level, accelerating forward along world x at 2 m/s^2.
  EXPECT_LT(
      (specificForce(Eigen::Quaterniond::Identity(), Eigen::Vector3d(2, 0, 0), g) - Eigen::Vector3d(2, 0, g))
          .norm(),
      1e-14);
  // Free fall reads zero.
  EXPECT_LT(specificForce(roll, Eigen::Vector3d(0, 0, -g), g).norm(), 1e-14);
  // General case against the definition R^T (a - g_world), with R from the quaternion's matrix.
  const Eigen::Quaterniond q =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, -2, 0.5).normalized())).normalized();
  const Eigen::Vector3d a(0.4, -1.1, 2.3);
  const Eigen::Vector3d expected = q.toRotationMatrix().transpose() * (a - Eigen::Vector3d(0, 0, -g));
  EXPECT_LT((specificForce(q, a, g) - expected).norm(), 1e-13);
  // Upside down at rest: -g on body z.
  const Eigen::Quaterniond flip(Eigen::AngleAxisd(std::numbers::pi, Eigen::Vector3d::UnitX()));
  EXPECT_LT((specificForce(flip, Eigen::Vector3d::Zero(), g) - Eigen::Vector3d(0, 0, -g)).norm(), 1e-14);
}

// ---------------------------------------------------------------------------------------------------
// (7) Validation names the field.

void expectInvalid(const ImuNoiseOptions& o, const std::string& field) {
  try {
    o.validate();
    ADD_FAILURE() << "validate() accepted a bad " << field;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("expected"), std::string::npos) << e.what();
  }
  EXPECT_THROW(ImuSimulator(o, kRateHz, 1), std::invalid_argument) << field;
}

TEST(ImuModel, ValidateNamesTheField) {
  EXPECT_NO_THROW(ImuNoiseOptions{}.validate());
  const double bad_values[] = {-1e-3, NAN, INFINITY};
  for (double bad : bad_values) {
    struct Scalar {
      const char* name;
      double ImuNoiseOptions::*field;
    };
    const Scalar scalars[] = {
        {"gyroscope_noise_density", &ImuNoiseOptions::gyroscope_noise_density},
        {"gyroscope_random_walk", &ImuNoiseOptions::gyroscope_random_walk},
        {"accelerometer_noise_density", &ImuNoiseOptions::accelerometer_noise_density},
        {"accelerometer_random_walk", &ImuNoiseOptions::accelerometer_random_walk},
        {"gyroscope_bias_initial_sigma", &ImuNoiseOptions::gyroscope_bias_initial_sigma},
        {"accelerometer_bias_initial_sigma", &ImuNoiseOptions::accelerometer_bias_initial_sigma},
        {"gyroscope_saturation_radps", &ImuNoiseOptions::gyroscope_saturation_radps},
        {"accelerometer_saturation_mps2", &ImuNoiseOptions::accelerometer_saturation_mps2},
        {"gyroscope_resolution_radps", &ImuNoiseOptions::gyroscope_resolution_radps},
        {"accelerometer_resolution_mps2", &ImuNoiseOptions::accelerometer_resolution_mps2},
    };
    for (const Scalar& s : scalars) {
      ImuNoiseOptions o;
      o.*s.field = bad;
      expectInvalid(o, s.name);
    }
  }
  ImuNoiseOptions o;
  o.gyroscope_bias_initial.y() = NAN;
  expectInvalid(o, "gyroscope_bias_initial");
  o = {};
  o.accelerometer_bias_initial.z() = INFINITY;
  expectInvalid(o, "accelerometer_bias_initial");
  o = {};
  o.gyroscope_scale_misalignment(0, 2) = NAN;
  expectInvalid(o, "gyroscope_scale_misalignment");
  o = {};
  o.accelerometer_scale_misalignment.row(2) = o.accelerometer_scale_misalignment.row(1);
  expectInvalid(o, "accelerometer_scale_misalignment");
}

TEST(ImuModel, BadRateNamesRateHz) {
  for (double rate : {0.0, -200.0, double(NAN), double(INFINITY)}) {
    try {
      ImuSimulator sim(ImuNoiseOptions{}, rate, 1);
      ADD_FAILURE() << "accepted rate " << rate;
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("rate_hz"), std::string::npos) << e.what();
    }
    EXPECT_THROW(toVins(ImuNoiseOptions{}, rate), std::invalid_argument);
    EXPECT_THROW(ImuNoiseOptions::fromVins(0.1, 0.01, 1e-3, 1e-4, rate), std::invalid_argument);
  }
  try {
    ImuNoiseOptions::fromVins(0.1, -0.01, 1e-3, 1e-4, 200);
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("gyr_n"), std::string::npos) << e.what();
  }
}

TEST(ImuModel, DescribeListsEveryOption) {
  const std::string d = describe(everything());
  for (const char* key :
       {"enabled", "gyroscope_noise_density", "gyroscope_random_walk", "accelerometer_noise_density",
        "accelerometer_random_walk", "gyroscope_bias_initial", "accelerometer_bias_initial",
        "gyroscope_bias_initial_sigma", "accelerometer_bias_initial_sigma", "gyroscope_scale_misalignment",
        "accelerometer_scale_misalignment", "gyroscope_saturation_radps", "accelerometer_saturation_mps2",
        "gyroscope_resolution_radps", "accelerometer_resolution_mps2"}) {
    EXPECT_NE(d.find(std::string(key) + ":"), std::string::npos) << key;
  }
}

// ---------------------------------------------------------------------------------------------------
// (8) VINS-Mono conversion.

TEST(ImuModel, VinsValuesOfTheEurocImuAt200Hz) {
  // ACC_N = sigma sqrt(2 / dt) = sigma sqrt(400), ACC_W = sigma_b sqrt(200).
  const VinsNoise v = toVins(ImuNoiseOptions{}, 200);
  EXPECT_DOUBLE_EQ(v.acc_n, 2.0e-3 * 20);
  EXPECT_DOUBLE_EQ(v.gyr_n, 1.6968e-4 * 20);
  EXPECT_NEAR(v.acc_w, 3.0e-3 * std::sqrt(200.0), 1e-15);
  EXPECT_NEAR(v.gyr_w, 1.9393e-5 * std::sqrt(200.0), 1e-17);
}

TEST(ImuModel, VinsConversionRoundTrips) {
  for (double rate : {100.0, 200.0, 400.0, 1000.0}) {
    ImuNoiseOptions o;
    o.gyroscope_noise_density = 3.1e-4;
    o.gyroscope_random_walk = 2.2e-5;
    o.accelerometer_noise_density = 1.7e-3;
    o.accelerometer_random_walk = 4.4e-4;
    const VinsNoise v = toVins(o, rate);
    const ImuNoiseOptions back = ImuNoiseOptions::fromVins(v, rate);
    EXPECT_NEAR(back.gyroscope_noise_density / o.gyroscope_noise_density, 1, 1e-14);
    EXPECT_NEAR(back.gyroscope_random_walk / o.gyroscope_random_walk, 1, 1e-14);
    EXPECT_NEAR(back.accelerometer_noise_density / o.accelerometer_noise_density, 1, 1e-14);
    EXPECT_NEAR(back.accelerometer_random_walk / o.accelerometer_random_walk, 1, 1e-14);
    const VinsNoise v2 = toVins(ImuNoiseOptions::fromVins(0.08, 0.004, 4e-5, 2e-6, rate), rate);
    EXPECT_NEAR(v2.acc_n / 0.08, 1, 1e-14);
    EXPECT_NEAR(v2.gyr_n / 0.004, 1, 1e-14);
    EXPECT_NEAR(v2.acc_w / 4e-5, 1, 1e-14);
    EXPECT_NEAR(v2.gyr_w / 2e-6, 1, 1e-14);
  }
}

// The point of the conversion: VINS-Mono's pre-integration covariance, built from the converted
// values, matches the spread of the simulated noise integrated the way VINS integrates it. Zero
// specific force and rate (so R = I and the rotation coupling terms of F vanish), windows of L
// midpoint steps; per window and axis VINS predicts
//   var(dv) = L * 2 (0.5 dt)^2 ACC_N^2,  var(dtheta) = L * 2 (0.5 dt)^2 GYR_N^2,
//   var(db_a) = L * ACC_W^2 dt^2,        var(db_g) = L * GYR_W^2 dt^2.
// Simulated: dv = dt (0.5 n_0 + n_1 + ... + n_{L-1} + 0.5 n_L), variance (L - 1/2) dt^2 sigma^2/dt,
// so the expected ratio simulated / predicted is (L - 1/2) / L for the white-noise terms (the two
// half-weighted end samples of the window) and 1 for the biases. The other candidate,
// ACC_N = sigma / sqrt(dt) (matching one step in isolation), would give a ratio near 2; the bound
// (6 standard errors) is ~8 %.
TEST(ImuModel, VinsCovarianceMatchesTheSimulatedNoise) {
  const ImuNoiseOptions euroc;
  const VinsNoise v = toVins(euroc, kRateHz);
  const int L = 40, windows = 4000;
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();

  // White noise: a fresh run of L + 1 samples per window, integrated by the midpoint rule.
  ImuNoiseOptions white = euroc;
  white.gyroscope_random_walk = 0;
  white.accelerometer_random_walk = 0;
  ImuSimulator sim(white, kRateHz, 31);
  double sq_v = 0, sq_theta = 0;
  std::int64_t k = 0;
  for (int w = 0; w < windows; ++w) {
    Eigen::Vector3d dv = zero, dtheta = zero;
    ImuMeasurement prev = sim.measure(k++ * kPeriodNs, zero, zero);
    for (int step = 0; step < L; ++step) {
      const ImuMeasurement cur = sim.measure(k++ * kPeriodNs, zero, zero);
      dv += 0.5 * (prev.accel_mps2 + cur.accel_mps2) * kDt;
      dtheta += 0.5 * (prev.gyro_radps + cur.gyro_radps) * kDt;
      prev = cur;
    }
    sq_v += dv.squaredNorm();
    sq_theta += dtheta.squaredNorm();
  }
  // Bias walk: the change of the true bias over consecutive, non-overlapping windows of L steps.
  ImuNoiseOptions walk = euroc;
  walk.gyroscope_noise_density = 0;
  walk.accelerometer_noise_density = 0;
  ImuSimulator bias_sim(walk, kRateHz, 32);
  double sq_ba = 0, sq_bg = 0;
  ImuBiases start = bias_sim.biases();
  for (int w = 0; w < windows; ++w) {
    for (int step = 0; step < L; ++step) bias_sim.measure(0, zero, zero);
    const ImuBiases& end = bias_sim.biases();
    sq_ba += (end.accel_mps2 - start.accel_mps2).squaredNorm();
    sq_bg += (end.gyro_radps - start.gyro_radps).squaredNorm();
    start = end;
  }

  const double n = 3.0 * windows;  // samples of each variance (3 axes per window)
  const double var_v = L * 2 * std::pow(0.5 * kDt, 2) * v.acc_n * v.acc_n;
  const double var_theta = L * 2 * std::pow(0.5 * kDt, 2) * v.gyr_n * v.gyr_n;
  const double var_ba = L * std::pow(v.acc_w * kDt, 2), var_bg = L * std::pow(v.gyr_w * kDt, 2);
  const double tol = 6 * std::sqrt(2 / n);  // relative standard error of a variance estimate
  const double r[4] = {sq_v / n / var_v, sq_theta / n / var_theta, sq_ba / n / var_ba, sq_bg / n / var_bg};
  std::printf(
      "VINS covariance over %d steps, simulated / predicted: dv %.4f, dtheta %.4f, db_a %.4f, "
      "db_g %.4f (expected %.4f, %.4f, 1, 1 +-%.3f)\n",
      L, r[0], r[1], r[2], r[3], (L - 0.5) / L, (L - 0.5) / L, tol);
  const double white_ratio = (L - 0.5) / L;
  EXPECT_NEAR(r[0], white_ratio, tol);
  EXPECT_NEAR(r[1], white_ratio, tol);
  EXPECT_NEAR(r[2], 1, tol);
  EXPECT_NEAR(r[3], 1, tol);
}

}  // namespace
}  // namespace palsim::imu
