// The counter-based Gaussian source of the IMU model: pinned values, purity, and its moments.
#include "sim/imu/random.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>

namespace palsim::imu {
namespace {

// Pins the stream: a change here changes every generated dataset, so it must be deliberate.
// (Tolerance of a few ulps: std::log and std::cos are the only library math involved.)
TEST(ImuRandom, PinnedValues) {
  EXPECT_EQ(splitmix64(0), 0xe220a8397b1dcdafULL);
  const double pinned[4] = {standardNormal(1, 0, 0), standardNormal(1, 1, 0), standardNormal(1, 0, 1),
                            standardNormal(42, 123456789, 7)};
  EXPECT_DOUBLE_EQ(pinned[0], 0.37059256005522306);
  EXPECT_DOUBLE_EQ(pinned[1], -1.7998367317550901);
  EXPECT_DOUBLE_EQ(pinned[2], -1.6020720585471802);
  EXPECT_DOUBLE_EQ(pinned[3], 1.2925565934945509);
}

TEST(ImuRandom, UniformIsInsideTheOpenInterval) {
  EXPECT_GT(uniformOpen(0), 0.0);
  EXPECT_LT(uniformOpen(~std::uint64_t(0)), 1.0);
}

// A draw depends on all three of (seed, counter, channel) and on nothing else.
TEST(ImuRandom, DrawIsAPureFunctionOfSeedCounterChannel) {
  const double a = standardNormal(7, 1000, 3);
  standardNormal(7, 999, 3);  // no hidden state
  EXPECT_EQ(standardNormal(7, 1000, 3), a);
  EXPECT_NE(standardNormal(8, 1000, 3), a);
  EXPECT_NE(standardNormal(7, 1001, 3), a);
  EXPECT_NE(standardNormal(7, 1000, 4), a);
}

// Moments over 10^6 draws of one channel, and the correlation of neighbouring counters and of
// neighbouring channels. Bounds: 6 standard errors of each estimator for n draws.
TEST(ImuRandom, StandardNormalMoments) {
  const int n = 1000000;
  double s1 = 0, s2 = 0, s4 = 0, lag = 0, cross = 0;
  int tail3 = 0;
  double prev = standardNormal(5, 0, 0);
  for (int k = 1; k <= n; ++k) {
    const double z = standardNormal(5, std::uint64_t(k), 0);
    const double other = standardNormal(5, std::uint64_t(k), 1);
    s1 += z;
    s2 += z * z;
    s4 += z * z * z * z;
    lag += z * prev;
    cross += z * other;
    tail3 += std::abs(z) > 3;
    prev = z;
  }
  const double mean = s1 / n, var = s2 / n - mean * mean, kurt = s4 / n;
  const double se = 1 / std::sqrt(double(n));
  EXPECT_NEAR(mean, 0, 6 * se);
  EXPECT_NEAR(var, 1, 6 * std::sqrt(2.0) * se);
  EXPECT_NEAR(kurt, 3, 6 * std::sqrt(96.0) * se);  // var(z^4) = 105 - 9
  EXPECT_NEAR(lag / n, 0, 6 * se);
  EXPECT_NEAR(cross / n, 0, 6 * se);
  const double p3 = 2.699796e-3;  // P(|z| > 3)
  EXPECT_NEAR(double(tail3) / n, p3, 6 * std::sqrt(p3 / n));
}

}  // namespace
}  // namespace palsim::imu
