// Texture: mip chain construction (box filter in linear colour) and the sampler of the renderer's
// hot path.
//
// Mip chain. Level k + 1 has floor(w_k / 2) x floor(h_k / 2) texels (at least 1), down to 1x1. Each
// destination texel is the exact area-weighted box filter of the source texels its footprint covers
// (the footprint is w_k / w_{k+1} source texels wide): for an even size that is the usual 2-tap mean,
// for an odd size 2n + 1 -> n it is the 3-tap polyphase box with weights (n - i, n, i + 1) / (2n + 1),
// and 3 -> 1 averages all three columns with weight 1/3. The filter is separable, runs in linear
// colour (alpha: linear, straight, not premultiplied) and starts from the unquantized float values of
// the level above, so quantization errors do not accumulate down the chain: every stored level is the
// box filter of level 0 over its footprint, rounded once to sRGB8. Because every source texel's
// weights sum to one, a level's linear mean equals level 0's mean up to that one rounding (at most
// half an sRGB code, i.e. <= 0.5/255 * max d(linear)/d(srgb) = 0.5/255 * 2.28 ~ 1.14/255 in linear).
//
// Sampling. Wrap modes are applied to integer texel indices (as OpenGL does), after reducing u, v to
// one period in float so that the integer conversions cannot overflow; NaN / Inf coordinates sample
// the texel at 0. sRGB -> linear is a 256-entry table; no allocation, no exceptions.
#include "scenes/texture.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <utility>

namespace palsim::scenes {
namespace {

// Compile-time sRGB decoding, so the tables need no static initialization (and no guard on the hot
// path). exp / log by range reduction and series, accurate to ~1e-15 on the range used.
constexpr double kLn2 = 0.69314718055994530942;

constexpr double constLog(double x) {  // x > 0
  int e = 0;
  while (x < 0.5) {
    x *= 2;
    --e;
  }
  while (x >= 1.0) {
    x *= 0.5;
    ++e;
  }
  const double z = (x - 1) / (x + 1), z2 = z * z;  // |z| <= 1/3
  double term = z, sum = 0;
  for (int k = 0; k < 40; ++k) {
    sum += term / (2 * k + 1);
    term *= z2;
  }
  return 2 * sum + e * kLn2;
}

constexpr double constExp(double y) {
  const bool negative = y < 0;
  if (negative) y = -y;
  double term = 1, sum = 1;
  for (int k = 1; k < 80; ++k) {
    term *= y / k;
    sum += term;
  }
  return negative ? 1 / sum : sum;
}

constexpr double srgbToLinearConst(double s) {
  if (s <= 0.04045) return s / 12.92;
  return constExp(2.4 * constLog((s + 0.055) / 1.055));
}

// sRGB8 code -> linear value.
constexpr std::array<float, 256> makeDecodeTable() {
  std::array<float, 256> t{};
  for (int i = 0; i < 256; ++i) t[size_t(i)] = float(srgbToLinearConst(i / 255.0));
  return t;
}
constexpr std::array<float, 256> kSrgbToLinear = makeDecodeTable();

// Linear value -> nearest sRGB8 code (rounding in the sRGB domain): the number of the 255 decision
// thresholds linear((k + 0.5) / 255) that are <= the value. Exact, and much cheaper than a pow.
constexpr std::array<float, 255> makeEncodeThresholds() {
  std::array<float, 255> t{};
  for (int k = 0; k < 255; ++k) t[size_t(k)] = float(srgbToLinearConst((k + 0.5) / 255.0));
  return t;
}
constexpr std::array<float, 255> kEncodeThresholds = makeEncodeThresholds();

// A first guess of the code for each of 4096 equal bins of [0, 1]: the number of thresholds <= the
// bin's lower edge. The bins (2.44e-4 wide) are narrower than the closest two thresholds (3.04e-4, in
// the linear segment of the curve), so the true code is the guess or the guess + 1.
constexpr int kEncodeBins = 4096;
constexpr std::array<std::uint8_t, kEncodeBins> makeEncodeGuess() {
  std::array<std::uint8_t, kEncodeBins> t{};
  int code = 0;
  for (int i = 0; i < kEncodeBins; ++i) {
    const float edge = float(i) / float(kEncodeBins);
    while (code < 255 && kEncodeThresholds[size_t(code)] <= edge) ++code;
    t[size_t(i)] = std::uint8_t(code);
  }
  return t;
}
constexpr std::array<std::uint8_t, kEncodeBins> kEncodeGuess = makeEncodeGuess();

std::uint8_t encodeSrgb8(float linear) {
  if (!(linear > 0.f)) return 0;  // also NaN
  if (linear >= 1.f) return 255;
  const int code = kEncodeGuess[size_t(linear * float(kEncodeBins))];  // exact: a power-of-two scale
  return std::uint8_t(code + int(code < 255 && linear >= kEncodeThresholds[size_t(code)]));
}

constexpr float kInv255 = 1.f / 255.f;

// 8-bit alpha code -> [0, 1].
constexpr std::array<float, 256> makeAlphaTable() {
  std::array<float, 256> t{};
  for (int i = 0; i < 256; ++i) t[size_t(i)] = float(i) * kInv255;
  return t;
}
constexpr std::array<float, 256> kAlpha = makeAlphaTable();

std::uint8_t encodeAlpha(float a) {
  const float v = std::clamp(a, 0.f, 1.f) * 255.f + 0.5f;
  return std::uint8_t(v >= 0.f ? v : 0.f);  // NaN -> 0
}

// One destination texel of a 1D area box filter: source texels [first, first + count).
struct Tap {
  int first = 0;
  int count = 0;
  int offset = 0;  // into Taps::weights
};
struct Taps {
  std::vector<Tap> taps;
  std::vector<float> weights;
};

Taps boxTaps(int src, int dst) {
  Taps t;
  t.taps.resize(size_t(dst));
  const double scale = double(src) / double(dst);  // footprint in source texels
  for (int i = 0; i < dst; ++i) {
    const double a = i * scale, b = (i + 1) * scale;
    const int j0 = int(std::floor(a));
    const int j1 = std::min(src, int(std::ceil(b)));
    Tap& tap = t.taps[size_t(i)];
    tap.first = j0;
    tap.offset = int(t.weights.size());
    for (int j = j0; j < j1; ++j) {
      const double overlap = std::min(b, double(j + 1)) - std::max(a, double(j));
      if (overlap <= 0) continue;
      if (tap.count == 0) tap.first = j;
      t.weights.push_back(float(overlap / scale));
      ++tap.count;
    }
  }
  return t;
}

// Separable box filter of a linear RGBA float image (4 floats per texel).
std::vector<float> downsample(const std::vector<float>& src, int w, int h, int nw, int nh) {
  const bool halve_x = w == 2 * nw || w == 1, halve_y = h == 2 * nh || h == 1;
  if (halve_x && halve_y) {
    // Even sizes (or 1): the mean of each 2x2 block (2x1 / 1x2 blocks counted twice, same mean).
    std::vector<float> dst(size_t(nw) * size_t(nh) * 4);
    const size_t row = size_t(w) * 4, dx = w == 1 ? 0 : 4;
    for (int y = 0; y < nh; ++y) {
      const float* r0 = &src[size_t(h == 1 ? 0 : 2 * y) * row];
      const float* r1 = h == 1 ? r0 : r0 + row;
      float* out = &dst[size_t(y) * size_t(nw) * 4];
      for (int x = 0; x < nw; ++x) {
        const size_t i = size_t(w == 1 ? 0 : 2 * x) * 4;
        for (size_t c = 0; c < 4; ++c) {
          out[4 * size_t(x) + c] = 0.25f * ((r0[i + c] + r0[i + dx + c]) + (r1[i + c] + r1[i + dx + c]));
        }
      }
    }
    return dst;
  }
  const Taps tx = boxTaps(w, nw), ty = boxTaps(h, nh);
  std::vector<float> mid(size_t(nw) * size_t(h) * 4, 0.f);
  for (int y = 0; y < h; ++y) {
    const float* row = &src[size_t(y) * size_t(w) * 4];
    float* out = &mid[size_t(y) * size_t(nw) * 4];
    for (int x = 0; x < nw; ++x) {
      const Tap& tap = tx.taps[size_t(x)];
      float acc[4] = {0, 0, 0, 0};
      for (int k = 0; k < tap.count; ++k) {
        const float wgt = tx.weights[size_t(tap.offset + k)];
        const float* p = row + size_t(tap.first + k) * 4;
        for (int c = 0; c < 4; ++c) acc[c] += wgt * p[c];
      }
      for (int c = 0; c < 4; ++c) out[size_t(x) * 4 + size_t(c)] = acc[c];
    }
  }
  std::vector<float> dst(size_t(nw) * size_t(nh) * 4, 0.f);
  for (int y = 0; y < nh; ++y) {
    const Tap& tap = ty.taps[size_t(y)];
    float* out = &dst[size_t(y) * size_t(nw) * 4];
    for (int k = 0; k < tap.count; ++k) {
      const float wgt = ty.weights[size_t(tap.offset + k)];
      const float* row = &mid[size_t(tap.first + k) * size_t(nw) * 4];
      for (size_t i = 0; i < size_t(nw) * 4; ++i) out[i] += wgt * row[i];
    }
  }
  return dst;
}

// Level 1 from the stored level 0 (decoded through the table: the same values as a float copy of
// level 0, without allocating one for the common even sizes).
std::vector<float> downsampleLevel0(const std::vector<std::uint8_t>& rgba, int w, int h, int nw, int nh) {
  const bool halve_x = w == 2 * nw || w == 1, halve_y = h == 2 * nh || h == 1;
  if (!halve_x || !halve_y) {
    std::vector<float> lin(rgba.size());
    for (size_t i = 0; i < rgba.size(); i += 4) {
      for (size_t c = 0; c < 3; ++c) lin[i + c] = kSrgbToLinear[rgba[i + c]];
      lin[i + 3] = float(rgba[i + 3]) * kInv255;
    }
    return downsample(lin, w, h, nw, nh);
  }
  std::vector<float> dst(size_t(nw) * size_t(nh) * 4);
  const size_t row = size_t(w) * 4, dx = w == 1 ? 0 : 4;
  for (int y = 0; y < nh; ++y) {
    const std::uint8_t* r0 = &rgba[size_t(h == 1 ? 0 : 2 * y) * row];
    const std::uint8_t* r1 = h == 1 ? r0 : r0 + row;
    float* out = &dst[size_t(y) * size_t(nw) * 4];
    for (int x = 0; x < nw; ++x) {
      const size_t i = size_t(w == 1 ? 0 : 2 * x) * 4;
      for (size_t c = 0; c < 3; ++c) {
        out[4 * size_t(x) + c] = 0.25f * ((kSrgbToLinear[r0[i + c]] + kSrgbToLinear[r0[i + dx + c]]) +
                                          (kSrgbToLinear[r1[i + c]] + kSrgbToLinear[r1[i + dx + c]]));
      }
      out[4 * size_t(x) + 3] = (0.25f * kInv255) * float((int(r0[i + 3]) + int(r0[i + dx + 3])) +
                                                         (int(r1[i + 3]) + int(r1[i + dx + 3])));
    }
  }
  return dst;
}

std::vector<std::uint8_t> encodeLevel(const std::vector<float>& lin) {
  std::vector<std::uint8_t> out(lin.size());
  for (size_t i = 0; i < lin.size(); i += 4) {
    for (size_t c = 0; c < 3; ++c) out[i + c] = encodeSrgb8(lin[i + c]);
    out[i + 3] = encodeAlpha(lin[i + 3]);
  }
  return out;
}

#if defined(__GNUC__)
#define PALSIM_ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define PALSIM_ALWAYS_INLINE inline
#endif

// floor() for |x| < 2^31 without a libm call.
PALSIM_ALWAYS_INLINE int fastFloor(float x) {
  const int i = int(x);
  return i - int(x < float(i));
}

// Reduces a texture coordinate to one period of its wrap mode: [0, 1] for repeat, [0, 2] for
// mirrored repeat, [-1, 2] for clamp (everything outside samples the edge), so that coordinate x size
// fits an int and the texel indices need at most one correction. NaN / Inf -> 0; |u| >= 2^23 (no
// fractional part left in a float) -> 0 for the periodic modes.
PALSIM_ALWAYS_INLINE float reduce(float u, WrapMode mode) {
  if (mode == WrapMode::kClampToEdge) {
    const float r = u < -1.f ? -1.f : (u > 2.f ? 2.f : u);
    return r == r ? r : 0.f;
  }
  if (!(std::fabs(u) < 8388608.f)) return 0.f;
  if (mode == WrapMode::kRepeat) return u - float(fastFloor(u));
  return u - 2.f * float(fastFloor(0.5f * u));  // mirrored repeat
}

// Texel index wrapping, for i from a reduced coordinate: i in [-1, n] (repeat), [-1, 2n] (mirrored
// repeat, period 2n), anything (clamp). As OpenGL, wrapping applies to integer texel indices.
PALSIM_ALWAYS_INLINE int wrapIndex(int i, int n, WrapMode mode) {
  if (mode == WrapMode::kRepeat) {
    i += i < 0 ? n : 0;
    return i >= n ? i - n : i;
  }
  if (mode == WrapMode::kMirroredRepeat) {
    const int period = 2 * n;
    i += i < 0 ? period : 0;
    i -= i >= period ? period : 0;
    return i < n ? i : period - 1 - i;
  }
  return i < 0 ? 0 : (i >= n ? n - 1 : i);
}

// One sRGB RGBA8 texel -> linear RGBA.
PALSIM_ALWAYS_INLINE Eigen::Vector4f decodeTexel(const std::uint8_t* p) {
  return Eigen::Vector4f(kSrgbToLinear[p[0]], kSrgbToLinear[p[1]], kSrgbToLinear[p[2]], kAlpha[p[3]]);
}

}  // namespace

float srgbToLinear(float srgb) {
  if (srgb <= 0.04045f) return srgb / 12.92f;
  return std::pow((srgb + 0.055f) / 1.055f, 2.4f);
}

float linearToSrgb(float linear) {
  if (linear <= 0.0031308f) return linear * 12.92f;
  return 1.055f * std::pow(linear, 1.f / 2.4f) - 0.055f;
}

Texture::Texture(std::string name, int width, int height, std::vector<std::uint8_t> rgba, Sampler sampler)
    : name_(std::move(name)), sampler_(sampler) {
  if (width <= 0 || height <= 0) {
    throw std::invalid_argument("texture '" + name_ + "': size " + std::to_string(width) + "x" +
                                std::to_string(height) + ", expected at least 1x1");
  }
  const size_t expected = size_t(width) * size_t(height) * 4;
  if (rgba.size() != expected) {
    throw std::invalid_argument("texture '" + name_ + "': " + std::to_string(rgba.size()) +
                                " bytes, expected " + std::to_string(expected) + " (" +
                                std::to_string(width) + "x" + std::to_string(height) + " RGBA8)");
  }
  int w = width, h = height;
  levels_.push_back(Level{w, h, std::move(rgba)});
  std::vector<float> lin;  // linear RGBA of the level above, unquantized
  while (w > 1 || h > 1) {
    const int nw = std::max(1, w / 2), nh = std::max(1, h / 2);
    lin =
        levels_.size() == 1 ? downsampleLevel0(levels_[0].rgba, w, h, nw, nh) : downsample(lin, w, h, nw, nh);
    levels_.push_back(Level{nw, nh, encodeLevel(lin)});
    w = nw;
    h = nh;
  }
}

int Texture::levelWidth(int level) const { return levels_.at(size_t(level)).width; }
int Texture::levelHeight(int level) const { return levels_.at(size_t(level)).height; }
const std::vector<std::uint8_t>& Texture::levelRgba(int level) const {
  return levels_.at(size_t(level)).rgba;
}

PALSIM_ALWAYS_INLINE Eigen::Vector4f Texture::fetch(const Level& level, int x, int y) const {
  return decodeTexel(level.rgba.data() + (size_t(y) * size_t(level.width) + size_t(x)) * 4);
}

PALSIM_ALWAYS_INLINE Eigen::Vector4f Texture::sampleLevel(int level, const Eigen::Vector2f& uv,
                                                          FilterMode filter) const {
  // uv was reduced by sample() (reduce() above), once for both levels of a trilinear sample.
  const Level& L = levels_[size_t(level)];
  const WrapMode ws = sampler_.wrap_s, wt = sampler_.wrap_t;
  const float u = uv.x() * float(L.width);
  const float v = uv.y() * float(L.height);
  if (filter == FilterMode::kNearest) {
    return fetch(L, wrapIndex(fastFloor(u), L.width, ws), wrapIndex(fastFloor(v), L.height, wt));
  }
  const float s = u - 0.5f, t = v - 0.5f;
  const int xi = fastFloor(s), yi = fastFloor(t);
  const float ax = s - float(xi), ay = t - float(yi);
  const int x0 = wrapIndex(xi, L.width, ws), x1 = wrapIndex(xi + 1, L.width, ws);
  const int y0 = wrapIndex(yi, L.height, wt), y1 = wrapIndex(yi + 1, L.height, wt);
  const size_t row = size_t(L.width) * 4;
  const std::uint8_t* r0 = L.rgba.data() + size_t(y0) * row;
  const std::uint8_t* r1 = L.rgba.data() + size_t(y1) * row;
  const Eigen::Vector4f c00 = decodeTexel(r0 + 4 * x0), c10 = decodeTexel(r0 + 4 * x1);
  const Eigen::Vector4f c01 = decodeTexel(r1 + 4 * x0), c11 = decodeTexel(r1 + 4 * x1);
  const Eigen::Vector4f top = c00 + ax * (c10 - c00);
  const Eigen::Vector4f bottom = c01 + ax * (c11 - c01);
  return top + ay * (bottom - top);
}

Eigen::Vector4f Texture::sample(const Eigen::Vector2f& uv_in, float lod) const {
  if (levels_.empty()) return Eigen::Vector4f::Ones();
  const Eigen::Vector2f uv(reduce(uv_in.x(), sampler_.wrap_s), reduce(uv_in.y(), sampler_.wrap_t));
  if (!(lod > 0.f)) return sampleLevel(0, uv, sampler_.mag_filter);  // magnification (and NaN)
  const int last = int(levels_.size()) - 1;
  if (!sampler_.mipmaps || last == 0) return sampleLevel(0, uv, sampler_.min_filter);
  const float l = std::min(lod, float(last));
  if (sampler_.mip_filter == FilterMode::kNearest) {
    return sampleLevel(std::min(last, int(l + 0.5f)), uv, sampler_.min_filter);
  }
  const int l0 = int(l);  // l > 0: truncation is floor
  const float frac = l - float(l0);
  if (l0 >= last || frac <= 0.f) return sampleLevel(l0, uv, sampler_.min_filter);
  return (1.f - frac) * sampleLevel(l0, uv, sampler_.min_filter) +
         frac * sampleLevel(l0 + 1, uv, sampler_.min_filter);
}

}  // namespace palsim::scenes
