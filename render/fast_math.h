// Small float functions of the renderer's hot paths, written out so that their results are the same
// bits on every machine and in the scalar and AVX-512 kernels (no libm call, no FMA in the files
// that use them: they are built with -ffp-contract=off). Internal to render/.
#pragma once

#include <bit>
#include <cstdint>

namespace palsim::render::detail {

// floor() as an int for |x| < 2^31 (callers keep x far inside).
inline int floorToInt(float x) {
  const int i = int(x);
  return i - int(x < float(i));
}

// log2(x) for x > 0: exponent plus an odd series in z = (m - 1) / (m + 1), m in [sqrt(1/2), sqrt(2)):
// log2 m = (2 / ln 2) (z + z^3/3 + ... + z^9/9), |z| <= 0.1716, truncation error < 1e-8.
inline float log2Positive(float x) {
  const std::int32_t bits = std::bit_cast<std::int32_t>(x);
  std::int32_t e = ((bits >> 23) & 0xff) - 127;
  float m = std::bit_cast<float>((bits & 0x007fffff) | 0x3f800000);  // [1, 2)
  const bool high = m > 1.41421356f;
  m = high ? 0.5f * m : m;
  e += high ? 1 : 0;
  const float z = (m - 1.f) / (m + 1.f), z2 = z * z;
  const float series =
      z * (2.88539008f + z2 * (0.961796694f + z2 * (0.577078016f + z2 * (0.412198583f + z2 * 0.320598898f))));
  return float(e) + series;
}

// cos and sin of 2 pi u for u in [0, 1): the quadrant from 4u, then Taylor series of the angle a in
// [0, pi/2) (to a^12 / a^11: truncation < 6e-8).
inline void cosSinTurn(float u, float* c, float* s) {
  const float x = 4.f * u;
  const int q = int(x);
  const float a = (x - float(q)) * 1.57079633f, a2 = a * a;
  const float ca =
      1.f + a2 * (-0.5f + a2 * (4.16666667e-2f + a2 * (-1.38888889e-3f + a2 * (2.48015873e-5f +
                                                                                  a2 * (-2.75573192e-7f + a2 * 2.08767570e-9f)))));
  const float sa = a * (1.f + a2 * (-0.166666667f + a2 * (8.33333333e-3f + a2 * (-1.98412698e-4f +
                                                                                    a2 * (2.75573192e-6f + a2 * -2.50521084e-8f)))));
  const int quadrant = q & 3;
  *c = quadrant == 0 ? ca : (quadrant == 1 ? -sa : (quadrant == 2 ? -ca : sa));
  *s = quadrant == 0 ? sa : (quadrant == 1 ? ca : (quadrant == 2 ? -sa : -ca));
}

}  // namespace palsim::render::detail
