// Deterministic test data for the trajectory tests (no std:: distributions: identical on every
// standard library): splitmix64 with uniform, Gaussian and vector draws.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>

namespace palsim::trajectories::test_util {

class TestRng {
 public:
  explicit TestRng(std::uint64_t seed) : state_(seed) {}
  double uniform(double lo, double hi) {
    state_ += 0x9E3779B97F4A7C15ull;
    std::uint64_t z = state_;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    z ^= z >> 31;
    return lo + (hi - lo) * static_cast<double>(z >> 11) * 0x1.0p-53;
  }
  double gaussian() {                           // Box-Muller
    const double u1 = 1.0 - uniform(0.0, 1.0);  // (0, 1]
    const double u2 = uniform(0.0, 1.0);
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * 3.14159265358979323846 * u2);
  }
  Eigen::Vector3d vector(double amplitude) {
    return Eigen::Vector3d(uniform(-amplitude, amplitude), uniform(-amplitude, amplitude),
                           uniform(-amplitude, amplitude));
  }
  Eigen::Vector3d gaussianVector(double sigma) {
    return sigma * Eigen::Vector3d(gaussian(), gaussian(), gaussian());
  }

 private:
  std::uint64_t state_;
};

}  // namespace palsim::trajectories::test_util
