// splitmix64 (Steele, Lea & Flood 2014): the project's one integer mixer and small generator. Its
// output is the same on every platform and standard library (std::*_distribution is never used:
// their algorithms differ between libraries). Header-only, in the leaf module common/.
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>

namespace palsim {

inline constexpr std::uint64_t kSplitMix64Gamma = 0x9e3779b97f4a7c15ULL;

/// The splitmix64 output for state x: a bijection of 64-bit words with good avalanche (the state is
/// advanced by the golden-ratio gamma, then finalized).
constexpr std::uint64_t splitmix64(std::uint64_t x) {
  x += kSplitMix64Gamma;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

/// The sequential generator: word k is splitmix64(seed + k gamma).
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {
    const std::uint64_t s = state_;
    state_ += kSplitMix64Gamma;
    return splitmix64(s);
  }
  /// Uniform in [0, 1) from the top 53 bits.
  double uniform01() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform01(); }
  /// Standard normal by Box-Muller (cosine branch; u1 in (0, 1] keeps the log finite).
  double gaussian() {
    const double u1 = 1.0 - uniform01();
    const double u2 = uniform01();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  }

 private:
  std::uint64_t state_;
};

}  // namespace palsim
