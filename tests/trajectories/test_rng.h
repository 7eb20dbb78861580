// Deterministic test data for the trajectory tests (no std:: distributions: identical on every
// standard library): splitmix64 with uniform, Gaussian and vector draws.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>

#include "common/splitmix64.h"

namespace palsim::trajectories::test_util {

class TestRng {
 public:
  explicit TestRng(std::uint64_t seed) : gen_(seed) {}
  double uniform(double lo, double hi) { return gen_.uniform(lo, hi); }
  double gaussian() { return gen_.gaussian(); }
  Eigen::Vector3d vector(double amplitude) {
    return Eigen::Vector3d(uniform(-amplitude, amplitude), uniform(-amplitude, amplitude),
                           uniform(-amplitude, amplitude));
  }
  Eigen::Vector3d gaussianVector(double sigma) {
    return sigma * Eigen::Vector3d(gaussian(), gaussian(), gaussian());
  }

 private:
  SplitMix64 gen_;  // common/splitmix64.h
};

}  // namespace palsim::trajectories::test_util
