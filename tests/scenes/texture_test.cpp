// Texture: sRGB transfer, mip chain (linear-colour box filter, odd sizes), wrap modes, filters,
// trilinear blending; the scene helpers and the glTF -> world rotation.
#include "scenes/texture.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdint>
#include <random>
#include <stdexcept>
#include <vector>

#include "scenes/scene.h"

namespace palsim::scenes {
namespace {

// Largest linear-space error of rounding a value to the nearest sRGB8 code: half a code step times
// the largest slope of the sRGB decoding curve, d/ds ((s + 0.055) / 1.055)^2.4 at s = 1 = 2.4 / 1.055.
constexpr double kMaxSlope = 2.4 / 1.055;
const double kQuantLinear = 0.5 / 255.0 * kMaxSlope;  // ~ 1.14 / 255

float lin(int code) { return srgbToLinear(float(code) / 255.f); }

std::vector<std::uint8_t> constantRgba(int w, int h, std::uint8_t r, std::uint8_t g, std::uint8_t b,
                                       std::uint8_t a) {
  std::vector<std::uint8_t> px;
  for (int i = 0; i < w * h; ++i) px.insert(px.end(), {r, g, b, a});
  return px;
}

// A gray row / column of codes (alpha 255).
std::vector<std::uint8_t> grayRgba(const std::vector<int>& codes) {
  std::vector<std::uint8_t> px;
  for (int c : codes) px.insert(px.end(), {std::uint8_t(c), std::uint8_t(c), std::uint8_t(c), 255});
  return px;
}

Sampler makeSampler(WrapMode s, WrapMode t, FilterMode mag, FilterMode min, bool mipmaps = false,
                    FilterMode mip = FilterMode::kLinear) {
  Sampler out;
  out.wrap_s = s;
  out.wrap_t = t;
  out.mag_filter = mag;
  out.min_filter = min;
  out.mipmaps = mipmaps;
  out.mip_filter = mip;
  return out;
}

// Linear RGBA mean of a stored level.
Eigen::Vector4d levelMean(const Texture& tex, int level) {
  const std::vector<std::uint8_t>& px = tex.levelRgba(level);
  Eigen::Vector4d sum = Eigen::Vector4d::Zero();
  for (size_t i = 0; i < px.size(); i += 4) {
    sum += Eigen::Vector4d(lin(px[i]), lin(px[i + 1]), lin(px[i + 2]), px[i + 3] / 255.0);
  }
  return sum / double(px.size() / 4);
}

TEST(SrgbTransfer, MatchesIec61966) {
  EXPECT_FLOAT_EQ(srgbToLinear(0.f), 0.f);
  EXPECT_NEAR(srgbToLinear(1.f), 1.f, 1e-6);
  EXPECT_NEAR(srgbToLinear(0.5f), std::pow((0.5 + 0.055) / 1.055, 2.4), 1e-6);    // 0.21404
  EXPECT_NEAR(srgbToLinear(0.02f), 0.02 / 12.92, 1e-9);                           // linear segment
  EXPECT_NEAR(linearToSrgb(0.5f), 1.055 * std::pow(0.5, 1 / 2.4) - 0.055, 1e-6);  // 0.73536
  EXPECT_NEAR(linearToSrgb(0.001f), 0.01292, 1e-7);
  // The two branches meet at the breakpoints (continuity to float precision).
  EXPECT_NEAR(0.04045f / 12.92f, std::pow((0.04045f + 0.055f) / 1.055f, 2.4f), 1e-6);
  for (int i = 0; i <= 1000; ++i) {
    const float s = float(i) / 1000.f;
    EXPECT_NEAR(linearToSrgb(srgbToLinear(s)), s, 2e-6) << s;
  }
}

// The decoding table behind sample(): a 1x1 texture of every code samples to srgbToLinear(code/255).
TEST(Texture, DecodingTableMatchesTransferFunction) {
  for (int code = 0; code < 256; ++code) {
    const auto c = std::uint8_t(code);
    const Texture tex("c", 1, 1, {c, c, c, c});
    const Eigen::Vector4f v = tex.sample({0.3f, 0.6f}, 0.f);
    EXPECT_NEAR(v.x(), lin(code), 1e-6) << code;
    EXPECT_NEAR(v.w(), code / 255.0, 1e-6) << code;
  }
}

TEST(Texture, ConstantTextureSamplesToItsLinearValueAtAnyLod) {
  const Texture tex("const", 7, 5, constantRgba(7, 5, 200, 100, 50, 128));
  ASSERT_EQ(tex.levelCount(), 3);  // 7x5 -> 3x2 -> 1x1
  const Eigen::Vector4f expected(lin(200), lin(100), lin(50), 128 / 255.f);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> uv(-3.f, 3.f);
  for (float lod : {-4.f, -0.5f, 0.f, 0.3f, 1.f, 1.7f, 2.f, 9.f}) {
    for (int k = 0; k < 50; ++k) {
      const Eigen::Vector4f v = tex.sample({uv(rng), uv(rng)}, lod);
      EXPECT_LT((v - expected).cwiseAbs().maxCoeff(), 1e-6) << "lod " << lod;
    }
  }
  for (int l = 0; l < tex.levelCount(); ++l) {
    EXPECT_EQ(tex.levelRgba(l), constantRgba(tex.levelWidth(l), tex.levelHeight(l), 200, 100, 50, 128));
  }
}

// 2x2 black/white checker: level 1 is the mean in linear colour, 0.5 -> sRGB code 188, not the
// sRGB-space mean 128 (which would decode to 0.216).
TEST(Texture, MipLevelIsLinearMeanNotSrgbMean) {
  const Texture tex("checker", 2, 2, grayRgba({0, 255, 255, 0}));
  ASSERT_EQ(tex.levelCount(), 2);
  ASSERT_EQ(tex.levelWidth(1), 1);
  ASSERT_EQ(tex.levelHeight(1), 1);
  EXPECT_EQ(int(tex.levelRgba(1)[0]), 188);  // round(255 * linearToSrgb(0.5)) = round(187.5)
  EXPECT_EQ(int(tex.levelRgba(1)[3]), 255);
  EXPECT_EQ(int(std::lround(255 * linearToSrgb(0.5f))), 188);
  const Eigen::Vector4f top = tex.sample({0.5f, 0.5f}, 1.f);
  EXPECT_NEAR(top.x(), 0.5, kQuantLinear);
  EXPECT_GT(top.x(), 0.4);  // far from the sRGB mean's 0.216
}

TEST(Texture, AlphaIsAveragedLinearly) {
  std::vector<std::uint8_t> px = {10, 10, 10, 0, 10, 10, 10, 255};
  const Texture tex("alpha", 2, 1, px);
  EXPECT_EQ(int(tex.levelRgba(1)[3]), 128);  // (0 + 255) / 2 = 127.5 -> 128
  EXPECT_EQ(int(tex.levelRgba(1)[0]), 10);
}

TEST(Texture, BilinearAtTexelCentresAndEdges) {
  const Sampler clamp =
      makeSampler(WrapMode::kClampToEdge, WrapMode::kClampToEdge, FilterMode::kLinear, FilterMode::kLinear);
  const Texture tex("ramp", 2, 1, grayRgba({0, 255}), clamp);
  auto at = [&](float u) { return tex.sample({u, 0.5f}, -1.f).x(); };
  EXPECT_NEAR(at(0.25f), 0.f, 1e-6);  // centre of texel 0
  EXPECT_NEAR(at(0.75f), 1.f, 1e-6);  // centre of texel 1
  EXPECT_NEAR(at(0.5f), 0.5f, 1e-6);  // between them: linear interpolation in linear colour
  EXPECT_NEAR(at(0.375f), 0.25f, 1e-6);
  EXPECT_NEAR(at(0.f), 0.f, 1e-6);  // edge, clamped
  EXPECT_NEAR(at(1.f), 1.f, 1e-6);
  // Repeat: the left edge lies halfway between texel 1 (wrapped) and texel 0.
  const Texture rep("ramp", 2, 1, grayRgba({0, 255}));
  EXPECT_NEAR(rep.sample({0.f, 0.5f}, -1.f).x(), 0.5f, 1e-6);
  EXPECT_NEAR(rep.sample({0.125f, 0.5f}, -1.f).x(), 0.25f, 1e-6);
  // 2D: the centre of a 2x2 texture is the mean of its four texels.
  const Texture quad("quad", 2, 2, grayRgba({0, 255, 255, 255}), clamp);
  EXPECT_NEAR(quad.sample({0.5f, 0.5f}, -1.f).x(), 0.75f, 1e-6);
  EXPECT_NEAR(quad.sample({0.25f, 0.25f}, -1.f).x(), 0.f, 1e-6);
}

TEST(Texture, NearestVersusLinear) {
  const Sampler nearest_mag =
      makeSampler(WrapMode::kClampToEdge, WrapMode::kClampToEdge, FilterMode::kNearest, FilterMode::kLinear);
  const Texture tex("ramp", 2, 1, grayRgba({0, 255}), nearest_mag);
  EXPECT_NEAR(tex.sample({0.49f, 0.5f}, 0.f).x(), 0.f, 1e-6);  // lod <= 0: mag filter (nearest)
  EXPECT_NEAR(tex.sample({0.51f, 0.5f}, -2.f).x(), 1.f, 1e-6);
  EXPECT_NEAR(tex.sample({0.5f, 0.5f}, 0.5f).x(), 0.5f, 1e-6);  // lod > 0, no mipmaps: min filter (linear)
  const Sampler nearest_min =
      makeSampler(WrapMode::kClampToEdge, WrapMode::kClampToEdge, FilterMode::kLinear, FilterMode::kNearest);
  const Texture tex2("ramp", 2, 1, grayRgba({0, 255}), nearest_min);
  EXPECT_NEAR(tex2.sample({0.5f, 0.5f}, -0.1f).x(), 0.5f, 1e-6);  // mag: linear
  EXPECT_NEAR(tex2.sample({0.49f, 0.5f}, 0.1f).x(), 0.f, 1e-6);   // min: nearest
  EXPECT_NEAR(tex2.sample({0.51f, 0.5f}, 3.f).x(), 1.f, 1e-6);    // no mipmaps: still level 0
}

// Wrap modes at u = -0.25 and 1.25 on a 3-texel row (3 texels so that neither lands on a texel
// boundary). Expected values come from wrapping the coordinate first (repeat: u - floor(u); mirror:
// reflect into [0, 1]; clamp), then sampling the texel / interpolating between centres.
TEST(Texture, WrapModes) {
  const std::vector<int> codes = {40, 160, 255};
  const float t0 = lin(40), t1 = lin(160), t2 = lin(255);
  struct Case {
    WrapMode mode;
    float u;
    float nearest;
    float linear;
  };
  // u*3 - 0.5 after wrapping: repeat -0.25 -> 0.75 -> 1.75 (t1..t2 at 0.75); 1.25 -> 0.25 -> 0.25
  // (t0..t1 at 0.25). Mirror: -0.25 -> 0.25 -> 0.25; 1.25 -> 0.75 -> 1.75. Clamp: edge texels.
  const std::vector<Case> cases = {
      {WrapMode::kRepeat, -0.25f, t2, 0.25f * t1 + 0.75f * t2},
      {WrapMode::kRepeat, 1.25f, t0, 0.75f * t0 + 0.25f * t1},
      {WrapMode::kMirroredRepeat, -0.25f, t0, 0.75f * t0 + 0.25f * t1},
      {WrapMode::kMirroredRepeat, 1.25f, t2, 0.25f * t1 + 0.75f * t2},
      {WrapMode::kClampToEdge, -0.25f, t0, t0},
      {WrapMode::kClampToEdge, 1.25f, t2, t2},
  };
  for (const Case& c : cases) {
    // Along u (wrap_s), and the same row as a column along v (wrap_t), the other axis clamped.
    const Texture row_n(
        "row", 3, 1, grayRgba(codes),
        makeSampler(c.mode, WrapMode::kClampToEdge, FilterMode::kNearest, FilterMode::kNearest));
    const Texture row_l(
        "row", 3, 1, grayRgba(codes),
        makeSampler(c.mode, WrapMode::kClampToEdge, FilterMode::kLinear, FilterMode::kLinear));
    const Texture col_n(
        "col", 1, 3, grayRgba(codes),
        makeSampler(WrapMode::kClampToEdge, c.mode, FilterMode::kNearest, FilterMode::kNearest));
    const Texture col_l(
        "col", 1, 3, grayRgba(codes),
        makeSampler(WrapMode::kClampToEdge, c.mode, FilterMode::kLinear, FilterMode::kLinear));
    const int mode = int(c.mode);
    EXPECT_NEAR(row_n.sample({c.u, 0.5f}, 0.f).x(), c.nearest, 1e-6) << "mode " << mode << " u " << c.u;
    EXPECT_NEAR(row_l.sample({c.u, 0.5f}, 0.f).x(), c.linear, 1e-6) << "mode " << mode << " u " << c.u;
    EXPECT_NEAR(col_n.sample({0.5f, c.u}, 0.f).x(), c.nearest, 1e-6) << "mode " << mode << " v " << c.u;
    EXPECT_NEAR(col_l.sample({0.5f, c.u}, 0.f).x(), c.linear, 1e-6) << "mode " << mode << " v " << c.u;
    // Whole periods away the result is the same.
    const float period = c.mode == WrapMode::kMirroredRepeat ? 2.f : 1.f;
    if (c.mode != WrapMode::kClampToEdge) {
      EXPECT_NEAR(row_l.sample({c.u + 7 * period, 0.5f}, 0.f).x(), c.linear, 2e-5);
      EXPECT_NEAR(row_l.sample({c.u - 5 * period, 0.5f}, 0.f).x(), c.linear, 2e-5);
    }
  }
}

TEST(Texture, HugeAndNonFiniteCoordinatesAreSafe) {
  const Texture tex("t", 3, 2, grayRgba({0, 50, 100, 150, 200, 250}));
  for (float u : {1e30f, -1e30f, INFINITY, -INFINITY, NAN, 3e9f}) {
    const Eigen::Vector4f v = tex.sample({u, u}, 0.5f);
    EXPECT_TRUE(v.allFinite()) << u;
    EXPECT_TRUE(tex.sample({0.5f, u}, NAN).allFinite()) << u;
  }
}

// Trilinear: a 2x2 checker sampled at the centre of a black texel with nearest-in-level filtering,
// so level 0 gives 0 and level 1 gives the 1x1 mean m ~ 0.5.
TEST(Texture, TrilinearBlendsLevels) {
  const std::vector<std::uint8_t> px = grayRgba({0, 255, 255, 0});
  const Texture tri("checker", 2, 2, px,
                    makeSampler(WrapMode::kRepeat, WrapMode::kRepeat, FilterMode::kNearest,
                                FilterMode::kNearest, true, FilterMode::kLinear));
  const float m = lin(tri.levelRgba(1)[0]);
  const Eigen::Vector2f black(0.25f, 0.25f);
  EXPECT_NEAR(tri.sample(black, 0.f).x(), 0.f, 1e-6);
  EXPECT_NEAR(tri.sample(black, 0.25f).x(), 0.25f * m, 1e-6);
  EXPECT_NEAR(tri.sample(black, 0.5f).x(), 0.5f * m, 1e-6);
  EXPECT_NEAR(tri.sample(black, 0.9f).x(), 0.9f * m, 1e-6);
  EXPECT_NEAR(tri.sample(black, 1.f).x(), m, 1e-6);
  EXPECT_NEAR(tri.sample(black, 6.f).x(), m, 1e-6);  // clamped to the last level
  // Mip filter nearest: rounds the lod.
  const Texture mip_nearest("checker", 2, 2, px,
                            makeSampler(WrapMode::kRepeat, WrapMode::kRepeat, FilterMode::kNearest,
                                        FilterMode::kNearest, true, FilterMode::kNearest));
  EXPECT_NEAR(mip_nearest.sample(black, 0.45f).x(), 0.f, 1e-6);
  EXPECT_NEAR(mip_nearest.sample(black, 0.55f).x(), m, 1e-6);
  // Without mipmaps the level is always 0.
  const Texture no_mip(
      "checker", 2, 2, px,
      makeSampler(WrapMode::kRepeat, WrapMode::kRepeat, FilterMode::kNearest, FilterMode::kNearest, false));
  EXPECT_NEAR(no_mip.sample(black, 3.f).x(), 0.f, 1e-6);
  // Default sampler (trilinear, bilinear in level): between levels at lod 0.5 at a texel centre.
  const Texture def("checker", 2, 2, px);
  EXPECT_NEAR(def.sample(black, 0.5f).x(), 0.5f * m, 1e-6);
}

TEST(Texture, MipChainLengthsForOddSizes) {
  struct Size {
    int w, h, levels;
  };
  for (const Size& s : std::vector<Size>{{1, 1, 1},
                                         {2, 1, 2},
                                         {3, 3, 2},
                                         {5, 3, 3},
                                         {7, 1, 3},
                                         {1, 9, 4},
                                         {16, 16, 5},
                                         {17, 5, 5},
                                         {100, 3, 7}}) {
    const Texture tex("t", s.w, s.h, constantRgba(s.w, s.h, 1, 2, 3, 4));
    ASSERT_EQ(tex.levelCount(), s.levels) << s.w << "x" << s.h;
    EXPECT_EQ(tex.levelCount(), int(std::floor(std::log2(std::max(s.w, s.h)))) + 1);
    EXPECT_EQ(tex.width(), s.w);
    EXPECT_EQ(tex.height(), s.h);
    int w = s.w, h = s.h;
    for (int l = 1; l < tex.levelCount(); ++l) {
      w = std::max(1, w / 2);
      h = std::max(1, h / 2);
      EXPECT_EQ(tex.levelWidth(l), w);
      EXPECT_EQ(tex.levelHeight(l), h);
      EXPECT_EQ(tex.levelRgba(l).size(), size_t(w * h * 4));
    }
    EXPECT_EQ(tex.levelWidth(tex.levelCount() - 1), 1);
    EXPECT_EQ(tex.levelHeight(tex.levelCount() - 1), 1);
  }
}

// Odd widths: 3 -> 1 averages all three columns (weights 1/3), 5 -> 2 uses the weights
// (2, 2, 1) / 5 and (1, 2, 2) / 5 (the exact area-weighted box filter).
TEST(Texture, OddSizeWeights) {
  const Texture three("t", 3, 1, grayRgba({0, 0, 255}));
  EXPECT_NEAR(lin(three.levelRgba(1)[0]), 1.0 / 3.0, kQuantLinear);
  const Texture three_mid("t", 3, 1, grayRgba({0, 255, 0}));
  EXPECT_NEAR(lin(three_mid.levelRgba(1)[0]), 1.0 / 3.0, kQuantLinear);
  const Texture five("t", 5, 1, grayRgba({0, 0, 255, 0, 0}));
  ASSERT_EQ(five.levelWidth(1), 2);
  EXPECT_NEAR(lin(five.levelRgba(1)[0]), 0.2, kQuantLinear);
  EXPECT_NEAR(lin(five.levelRgba(1)[4]), 0.2, kQuantLinear);
  const Texture five_left("t", 5, 1, grayRgba({255, 0, 0, 0, 0}));
  EXPECT_NEAR(lin(five_left.levelRgba(1)[0]), 0.4, kQuantLinear);
  EXPECT_NEAR(lin(five_left.levelRgba(1)[4]), 0.0, 1e-9);
  // Vertically as well (5x3 -> 2x1: rows weighted 1/3 each).
  std::vector<int> col(15, 0);
  col[2 * 5 + 0] = 255;  // texel (0, 2): weight 0.4 * 1/3 in destination (0, 0)
  const Texture tall("t", 5, 3, grayRgba(col));
  EXPECT_NEAR(lin(tall.levelRgba(1)[0]), 0.4 / 3.0, kQuantLinear);
}

// Each level's linear mean equals level 0's up to one 8-bit re-quantization: the filter weights of
// every source texel sum to 1 (so the float mean is exact), levels are filtered from the
// unquantized level above (no accumulation), and rounding a texel to the nearest sRGB8 code moves
// its linear value by at most 0.5/255 * 2.4/1.055 ~ 1.14/255; alpha (linear 8-bit) by 0.5/255.
TEST(Texture, MipLevelsPreserveTheLinearMean) {
  std::mt19937 rng(42);
  std::uniform_int_distribution<int> byte(0, 255);
  for (const auto& [w, h] :
       std::vector<std::pair<int, int>>{{5, 3}, {7, 5}, {13, 11}, {33, 17}, {64, 1}, {2, 9}}) {
    std::vector<std::uint8_t> px(size_t(w * h * 4));
    for (auto& b : px) b = std::uint8_t(byte(rng));
    const Texture tex("random", w, h, px);
    const Eigen::Vector4d mean0 = levelMean(tex, 0);
    for (int l = 1; l < tex.levelCount(); ++l) {
      const Eigen::Vector4d mean = levelMean(tex, l);
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(mean(c), mean0(c), kQuantLinear + 1e-6) << w << "x" << h << " level " << l << " c " << c;
      }
      EXPECT_NEAR(mean(3), mean0(3), 0.5 / 255 + 1e-6) << w << "x" << h << " level " << l;
    }
  }
}

TEST(Texture, RejectsBadInputAndDefaultIsNeutral) {
  EXPECT_THROW(Texture("bad", 2, 2, std::vector<std::uint8_t>(15)), std::invalid_argument);
  EXPECT_THROW(Texture("bad", 0, 2, {}), std::invalid_argument);
  const Texture none;
  EXPECT_EQ(none.levelCount(), 0);
  EXPECT_EQ(none.width(), 0);
  EXPECT_TRUE(none.sample({0.5f, 0.5f}, 0.f).isApprox(Eigen::Vector4f::Ones()));
  EXPECT_THROW(none.levelWidth(0), std::out_of_range);
}

TEST(GltfToWorld, MapsYUpToZUpAndIsARotation) {
  const Eigen::Matrix3f R = gltfToWorld();
  EXPECT_TRUE((R * Eigen::Vector3f::UnitY()).isApprox(Eigen::Vector3f::UnitZ()));
  EXPECT_TRUE((R * Eigen::Vector3f::UnitX()).isApprox(Eigen::Vector3f::UnitX()));
  EXPECT_TRUE((R * Eigen::Vector3f::UnitZ()).isApprox(-Eigen::Vector3f::UnitY()));
  EXPECT_NEAR(R.determinant(), 1.f, 1e-6);
  EXPECT_TRUE((R.transpose() * R).isApprox(Eigen::Matrix3f::Identity()));
}

TEST(SceneHelpers, TriangleCountAndBounds) {
  Scene empty;
  EXPECT_EQ(empty.triangleCount(), 0u);
  EXPECT_TRUE(empty.boundsMin().isZero());
  EXPECT_TRUE(empty.boundsMax().isZero());
  Scene s;
  Mesh a;
  a.positions = {{0, 0, 0}, {1, 0, 0}, {0, 2, 0}, {-1, 0, 5}};
  a.indices = {0, 1, 2, 0, 2, 3};
  Mesh b;
  b.positions = {{3, -4, 1}, {3, 1, 1}, {2, 0, -2}};
  b.indices = {0, 1, 2};
  s.meshes = {a, b, Mesh{}};
  EXPECT_EQ(s.triangleCount(), 3u);
  EXPECT_TRUE(s.boundsMin().isApprox(Eigen::Vector3f(-1, -4, -2)));
  EXPECT_TRUE(s.boundsMax().isApprox(Eigen::Vector3f(3, 2, 5)));
}

}  // namespace
}  // namespace palsim::scenes
