// Seeded, counter-based noise for the sensor model: the draws of a pixel depend only on
// (seed, frame time, pixel), never on thread scheduling, and are the same on every toolchain
// (std::normal_distribution is not).
#pragma once

#include <cmath>
#include <cstdint>

namespace palsim::render {

/// splitmix64 finalizer.
inline std::uint64_t mix64(std::uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

class NoiseStream {
 public:
  NoiseStream(std::uint64_t seed, std::int64_t t_ns, std::uint64_t pixel)
      : state_(mix64(seed ^ mix64(std::uint64_t(t_ns) ^ mix64(pixel + 0x632be59bd9b4e019ULL)))) {}

  /// Uniform in (0, 1).
  double uniform() {
    state_ += 0x9e3779b97f4a7c15ULL;
    std::uint64_t z = state_;
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
    z ^= z >> 31;
    return (double(z >> 11) + 0.5) * (1.0 / 9007199254740992.0);
  }

  /// Standard normal by Box-Muller (both values used).
  double gaussian() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double r = std::sqrt(-2.0 * std::log(uniform()));
    const double phi = 2.0 * M_PI * uniform();
    spare_ = r * std::sin(phi);
    has_spare_ = true;
    return r * std::cos(phi);
  }

 private:
  std::uint64_t state_;
  double spare_ = 0;
  bool has_spare_ = false;
};

}  // namespace palsim::render
