// Counter-based Gaussian draws for the IMU model: a draw is a pure function of
// (seed, counter, channel), so sample k of any channel can be regenerated without replaying the
// samples before it, and the stream does not depend on the order in which draws are made.
//
// Built from the splitmix64 finalizer (a bijective 64-bit mixer) and Box-Muller; no
// std::*_distribution (their algorithms differ between standard libraries). The only library math
// is std::sqrt (exactly rounded by IEEE 754), std::log and std::cos: the stream is bit-identical
// wherever those two return the same values (the same libm); another libm may differ in the last bit
// of some draws. That is the remaining dependency on the toolchain.
#pragma once

#include <cmath>
#include <cstdint>
#include <numbers>

#include "common/splitmix64.h"

namespace palsim::imu {

using palsim::splitmix64;  // common/splitmix64.h

/// 64-bit key of the draw (seed, counter, channel). Each input passes through its own mixing round,
/// so neighbouring counters or channels give unrelated keys.
constexpr std::uint64_t drawKey(std::uint64_t seed, std::uint64_t counter, std::uint32_t channel) {
  std::uint64_t h = splitmix64(seed ^ 0x5851f42d4c957f2dULL);
  h = splitmix64(h ^ counter);
  return splitmix64(h ^ (std::uint64_t(channel) << 32 | 0x2545f491U));
}

/// Uniform in the open interval (0, 1) from the top 52 bits of a word: (j + 1/2) 2^-52, exact in
/// double, from 2^-53 to 1 - 2^-53 (with 53 bits, j + 1/2 would round up to 1 at the top).
constexpr double uniformOpen(std::uint64_t word) {
  return (double(word >> 12) + 0.5) * (1.0 / 4503599627370496.0);  // 2^-52
}

/// Standard normal draw number `counter` of `channel` under `seed` (Box-Muller, cosine branch).
inline double standardNormal(std::uint64_t seed, std::uint64_t counter, std::uint32_t channel) {
  const std::uint64_t key = drawKey(seed, counter, channel);
  const double u1 = uniformOpen(splitmix64(key));
  const double u2 = uniformOpen(splitmix64(key ^ 0xd1b54a32d192ed03ULL));
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

}  // namespace palsim::imu
