// Allan deviation of a rate signal (gyroscope or accelerometer axis) and a fit of the two noise
// terms palsim simulates: white noise (angle / velocity random walk, density N) and bias random walk
// (rate random walk, K).
//
// Overlapping Allan variance at tau = m dt, from the integrated signal theta_j = dt sum_{i<j} x_i
// (j = 0..n, so n + 1 values for n samples):
//   sigma^2(tau) = sum_{j=0}^{n-2m} (theta_{j+2m} - 2 theta_{j+m} + theta_j)^2 / (2 tau^2 (n - 2m + 1))
// One cumulative sum, then O(n) per tau. The mean is removed first (the Allan variance does not see
// it, and it keeps theta small so the differences lose no precision).
//
// For the model rate = white noise of density N + Wiener-process bias of density K:
//   sigma^2(tau) = N^2 / tau + K^2 tau / 3
// (the discrete bias walk adds a factor 1 + 1/(2 m^2) to the second term, negligible past m ~ 10).
// N is the value of the white-noise line at tau = 1 s; K the value of the +1/2 slope line at tau = 3 s.
#pragma once

#include <cstdint>
#include <vector>

namespace palsim::imu {

struct AllanPoint {
  double tau_s = 0;      ///< averaging time m * dt [s]
  double adev = 0;       ///< Allan deviation [unit of x]
  std::int64_t m = 0;    ///< cluster size (samples per average)
  double rel_error = 0;  ///< approximate 1-sigma relative error of adev, 1 / sqrt(2 (n/m - 1))
};

/// Overlapping Allan deviation of the samples x (uniformly spaced by dt_s seconds) at cluster sizes
/// m = round(10^(i / points_per_decade)), i = 0, 1, ..., from m = 1 to m = floor((n - 1) / 2)
/// (duplicates dropped, increasing; with 10 per decade the grid holds 1, 2, 5, 10, 20, 50, 100, ...). Throws
/// std::invalid_argument if dt_s is not finite and > 0, points_per_decade < 1 or x has fewer than 3 samples.
std::vector<AllanPoint> allanDeviation(const std::vector<double>& x, double dt_s, int points_per_decade = 10);

/// The two noise terms read from an Allan curve.
struct AllanNoiseFit {
  double white_noise_density = 0;  ///< N [unit/sqrt(Hz)] = adev of the white-noise term at tau = 1 s
  double random_walk = 0;          ///< K [unit/s/sqrt(Hz)] = adev of the walk term at tau = 3 s
  int num_points = 0;              ///< points of the curve used
};

/// Least-squares fit of sigma^2(tau) = N^2 / tau + K^2 tau / 3 (linear in N^2 and K^2) to the points
/// with tau_min_s <= tau <= tau_max_s. Each point's residual is relative to its measured variance
/// and divided by its expected relative error, so every decade of tau counts by its statistical
/// weight and neither end dominates by magnitude. Fitting both terms together keeps N clean where
/// the walk already lifts the curve at tau = 1 s (e.g. the ADIS16448 accelerometer, whose terms cross
/// near 1 s), and vice versa. Constrained to N^2, K^2 >= 0 (a term the data does not support comes
/// out 0). Throws std::invalid_argument if fewer than 2 points lie in the range.
AllanNoiseFit fitWhiteNoiseAndRandomWalk(const std::vector<AllanPoint>& curve, double tau_min_s,
                                         double tau_max_s);

}  // namespace palsim::imu
