#include "sim/imu/allan.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace palsim::imu {

std::vector<AllanPoint> allanDeviation(const std::vector<double>& x, double dt_s, int points_per_decade) {
  if (!std::isfinite(dt_s) || dt_s <= 0) {
    throw std::invalid_argument("allanDeviation: dt_s: expected a finite value > 0 [s], got " +
                                std::to_string(dt_s));
  }
  if (points_per_decade < 1) {
    throw std::invalid_argument("allanDeviation: points_per_decade: expected >= 1, got " +
                                std::to_string(points_per_decade));
  }
  const auto n = std::int64_t(x.size());
  if (n < 3) {
    throw std::invalid_argument("allanDeviation: x: expected at least 3 samples, got " + std::to_string(n));
  }

  double mean = 0;
  for (double v : x) mean += v;
  mean /= double(n);
  std::vector<double> theta(std::size_t(n) + 1);
  theta[0] = 0;
  for (std::int64_t i = 0; i < n; ++i)
    theta[std::size_t(i) + 1] = theta[std::size_t(i)] + (x[std::size_t(i)] - mean) * dt_s;

  std::vector<AllanPoint> curve;
  const std::int64_t m_max = (n - 1) / 2;
  std::int64_t m_prev = 0;
  for (int step = 0;; ++step) {
    const auto m = std::int64_t(std::round(std::pow(10.0, double(step) / points_per_decade)));
    if (m > m_max) break;
    if (m == m_prev) continue;
    m_prev = m;
    const std::int64_t terms = n - 2 * m + 1;
    double sum = 0;
    for (std::int64_t j = 0; j < terms; ++j) {
      const double d = theta[std::size_t(j + 2 * m)] - 2 * theta[std::size_t(j + m)] + theta[std::size_t(j)];
      sum += d * d;
    }
    const double tau = double(m) * dt_s;
    AllanPoint p;
    p.tau_s = tau;
    p.m = m;
    p.adev = std::sqrt(sum / (2 * tau * tau * double(terms)));
    p.rel_error = 1 / std::sqrt(2 * (double(n) / double(m) - 1));
    curve.push_back(p);
  }
  return curve;
}

AllanNoiseFit fitWhiteNoiseAndRandomWalk(const std::vector<AllanPoint>& curve, double tau_min_s,
                                         double tau_max_s) {
  // Rows of the weighted linear system A [N^2, K^2]^T = b: residual (model - s) / (s * e) per point,
  // s the measured variance, e its relative error (2 * rel_error of the deviation, the factor 2
  // drops out of the weighting).
  struct Row {
    double a0, a1, b;
  };
  std::vector<Row> rows;
  for (const AllanPoint& p : curve) {
    if (p.tau_s < tau_min_s || p.tau_s > tau_max_s) continue;
    const double s = p.adev * p.adev;
    if (!(s > 0) || !(p.rel_error > 0)) continue;
    const double w = 1 / (s * p.rel_error);
    rows.push_back({w / p.tau_s, w * p.tau_s / 3, w * s});
  }
  if (rows.size() < 2) {
    throw std::invalid_argument("fitWhiteNoiseAndRandomWalk: expected at least 2 Allan points with tau in [" +
                                std::to_string(tau_min_s) + ", " + std::to_string(tau_max_s) + "] s, got " +
                                std::to_string(rows.size()));
  }
  double h00 = 0, h01 = 0, h11 = 0, g0 = 0, g1 = 0;
  for (const Row& r : rows) {
    h00 += r.a0 * r.a0;
    h01 += r.a0 * r.a1;
    h11 += r.a1 * r.a1;
    g0 += r.a0 * r.b;
    g1 += r.a1 * r.b;
  }
  const auto cost = [&](double c0, double c1) {
    double e = 0;
    for (const Row& r : rows) {
      const double d = r.a0 * c0 + r.a1 * c1 - r.b;
      e += d * d;
    }
    return e;
  };
  // Non-negative least squares in two unknowns: the unconstrained optimum if it is feasible, else
  // the better of the two one-term fits.
  double c0 = std::numeric_limits<double>::quiet_NaN(), c1 = c0;
  const double det = h00 * h11 - h01 * h01;
  if (det > 0) {
    c0 = (h11 * g0 - h01 * g1) / det;
    c1 = (h00 * g1 - h01 * g0) / det;
  }
  if (!(c0 >= 0 && c1 >= 0)) {
    const double only0 = std::max(0.0, g0 / h00), only1 = std::max(0.0, g1 / h11);
    if (cost(only0, 0) <= cost(0, only1)) {
      c0 = only0;
      c1 = 0;
    } else {
      c0 = 0;
      c1 = only1;
    }
  }
  AllanNoiseFit fit;
  fit.white_noise_density = std::sqrt(c0);
  fit.random_walk = std::sqrt(c1);
  fit.num_points = int(rows.size());
  return fit;
}

}  // namespace palsim::imu
