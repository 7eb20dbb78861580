// Seeded, counter-based noise for the sensor model: the draws of a pixel depend only on
// (seed, frame time, pixel), never on thread scheduling, and are the same on every toolchain
// (std::normal_distribution is not): integer hashing plus the renderer's own float functions
// (fast_math.h), no libm call but sqrt.
#pragma once

#include <cmath>
#include <cstdint>

#include "common/splitmix64.h"
#include "render/fast_math.h"

namespace palsim::render {

/// A 32-bit integer hash with full avalanche (C. Wellons' "lowbias32" constants).
inline std::uint32_t hash32(std::uint32_t x) {
  x ^= x >> 16;
  x *= 0x7feb352du;
  x ^= x >> 15;
  x *= 0x846ca68bu;
  x ^= x >> 16;
  return x;
}

/// The noise of one frame: a key from (seed, frame time), then per pixel independent standard
/// normal pairs by Box-Muller from two 24-bit uniforms (so |draw| <= sqrt(2 ln 2^24) = 5.77).
class FrameNoise {
 public:
  FrameNoise(std::uint64_t seed, std::int64_t t_ns) {
    const std::uint64_t k = splitmix64(seed ^ splitmix64(std::uint64_t(t_ns)));
    key_a_ = std::uint32_t(k);
    key_b_ = std::uint32_t(k >> 32);
  }

  /// The frame whose keys are these (keyA(), keyB()), without mixing anything again.
  static FrameNoise fromKeys(std::uint32_t key_a, std::uint32_t key_b) {
    FrameNoise f;
    f.key_a_ = key_a;
    f.key_b_ = key_b;
    return f;
  }
  std::uint32_t keyA() const { return key_a_; }
  std::uint32_t keyB() const { return key_b_; }

  /// Pair `k` (0..3) of pixel `pixel` (< 2^30): two independent standard normal draws.
  void normals(std::uint32_t pixel, std::uint32_t k, float* g0, float* g1) const {
    const std::uint32_t h1 = hash32(((pixel << 2) | (k & 3u)) ^ key_a_);
    const std::uint32_t h2 = hash32(h1 ^ key_b_);
    const float u1 = float((h1 >> 8) + 1u) * 0x1p-24f;  // (0, 1]
    const float u2 = float(h2 >> 8) * 0x1p-24f;         // [0, 1)
    const float r = std::sqrt(-1.38629436f * detail::log2Positive(u1));  // sqrt(-2 ln u1)
    float c, s;
    detail::cosSinTurn(u2, &c, &s);
    *g0 = r * c;
    *g1 = r * s;
  }

 private:
  FrameNoise() = default;
  std::uint32_t key_a_ = 0, key_b_ = 0;
};

}  // namespace palsim::render
