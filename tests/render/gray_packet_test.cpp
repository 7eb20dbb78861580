// The gray packet kernel (render/gray_packet.h): the AVX-512 and portable versions agree bit for bit,
// and both equal the general shading formula computed independently in double precision with
// scenes::Texture::sample, to the precision of the 16-bit luminance pyramid.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <array>
#include <bit>
#include <cmath>
#include <limits>
#include <cstring>
#include <random>
#include <vector>

#include "render/gray_packet.h"
#include "scenes/texture.h"

namespace palsim {
namespace {

using render::detail::GrayLights;
using render::detail::GrayTables;
using render::detail::GrayTri;
using render::detail::kPacketLanes;

// Random sRGB texture of odd and even sizes (odd sizes exercise the 3-tap mip filter).
scenes::Texture randomTexture(std::mt19937& rng, int w, int h, scenes::Sampler sampler) {
  std::vector<std::uint8_t> rgba(size_t(w) * size_t(h) * 4);
  std::uniform_int_distribution<int> byte(0, 255);
  for (auto& b : rgba) b = std::uint8_t(byte(rng));
  return scenes::Texture("random", w, h, std::move(rgba), sampler);
}

struct Fixture {
  std::vector<scenes::Texture> textures;
  std::vector<std::pair<int, Eigen::Vector3f>> slots;  // slot k + 1: texture index and folded factor
  GrayTables tables;
  GrayLights lights;
};

Fixture makeFixture(std::mt19937& rng) {
  Fixture f;
  using scenes::WrapMode;
  scenes::Sampler repeat, clamp, mirror, flat;
  clamp.wrap_s = WrapMode::kClampToEdge;
  clamp.wrap_t = WrapMode::kMirroredRepeat;
  mirror.wrap_s = WrapMode::kMirroredRepeat;
  mirror.wrap_t = WrapMode::kClampToEdge;
  flat.mipmaps = false;
  f.textures.push_back(randomTexture(rng, 64, 32, repeat));
  f.textures.push_back(randomTexture(rng, 37, 23, clamp));
  f.textures.push_back(randomTexture(rng, 5, 128, mirror));
  f.textures.push_back(randomTexture(rng, 16, 16, flat));
  scenes::Sampler clamp2, mirror2;  // one wrap mode on both axes (the AVX-512 kernel's fixed-mode cases)
  clamp2.wrap_s = clamp2.wrap_t = WrapMode::kClampToEdge;
  mirror2.wrap_s = mirror2.wrap_t = WrapMode::kMirroredRepeat;
  f.textures.push_back(randomTexture(rng, 8, 8, clamp2));
  f.textures.push_back(randomTexture(rng, 12, 6, mirror2));
  const Eigen::Vector3f white = Eigen::Vector3f::Ones();
  f.slots = {{0, white}, {1, white}, {2, white}, {3, white}, {4, white}, {5, white},
             {0, Eigen::Vector3f(0.9f, 0.3f, 0.1f)}, {2, Eigen::Vector3f(1.f, 0.97f, 0.9f)}};
  for (size_t k = 0; k < f.slots.size(); ++k)
    EXPECT_EQ(render::detail::addGrayTexture(f.textures[f.slots[k].first], f.slots[k].second, &f.tables), int(k) + 1);
  scenes::Sampler nearest;
  nearest.min_filter = scenes::FilterMode::kNearest;
  EXPECT_EQ(render::detail::addGrayTexture(randomTexture(rng, 4, 4, nearest), white, &f.tables), -1);
  EXPECT_EQ(render::detail::addGrayTexture(f.textures[0], Eigen::Vector3f(1.5f, 1, 1), &f.tables), -1);
  EXPECT_TRUE(render::detail::grayTablesFitTheKernel(f.tables));

  // Two meshes (Embree geometry ids 0 and 1) of 50 triangles each.
  std::uniform_real_distribution<float> uni(-1, 1);
  std::uniform_int_distribution<int> slot(0, int(f.slots.size()));
  f.tables.tri_offset = {1, 51};
  for (int t = 0; t < 100; ++t) {
    GrayTri r;
    Eigen::Vector3f n(uni(rng), uni(rng), uni(rng));
    n.normalize();
    for (int k = 0; k < 3; ++k) r.n[k] = n(k);
    r.albedo = 0.5f + 0.5f * uni(rng);
    r.emission = t % 7 == 0 ? 0.3f : 0.f;
    render::detail::bindGrayTexture(f.tables, slot(rng), &r);
    if (t % 13 == 5) r.info |= render::detail::kGrayGeneral;
    r.texels_per_m = r.texture ? 200.f * (1.5f + uni(rng)) : 0.f;
    for (float& c : r.uv) c = 3 * uni(rng);  // several periods, negative coordinates too
    if (t == 17) r.uv[0] = 3e9f;             // beyond float's integer precision: wraps to 0
    if (t % 3 == 0) {                        // an emissive texture, with its own UVs and density
      render::detail::GrayEmissive e;
      render::detail::bindGrayTexture(f.tables, 1 + t % int(f.slots.size()), &e);
      e.texels_per_m = 100.f * (1.5f + uni(rng));
      for (float& c : e.uv) c = 2 * uni(rng);
      r.emissive = int(f.tables.emissive.size());
      f.tables.emissive.push_back(e);
    }
    f.tables.tris.push_back(r);
  }
  f.lights.ambient = 0.3f;
  f.lights.point_x = {0.5f, -2.f};
  f.lights.point_y = {0.2f, 1.f};
  f.lights.point_z = {2.5f, 0.5f};
  f.lights.point_intensity = {1.5f, 0.7f};
  f.lights.dir_x = {0.f};
  f.lights.dir_y = {0.6f};
  f.lights.dir_z = {0.8f};
  f.lights.dir_irradiance = {0.4f};
  return f;
}

// A traced packet as Embree leaves it: some misses, hits with barycentrics inside the triangle.
void randomPacket(std::mt19937& rng, RTCRayHit16* rh, float* footprint) {
  std::uniform_real_distribution<float> uni(-1, 1), unit(0, 1);
  std::memset(rh, 0, sizeof(*rh));
  for (int l = 0; l < kPacketLanes; ++l) {
    const bool miss = unit(rng) < 0.15f;
    const unsigned geom = unit(rng) < 0.5f ? 0 : 1;
    rh->hit.geomID[l] = miss ? RTC_INVALID_GEOMETRY_ID : geom;
    rh->hit.primID[l] = unsigned(unit(rng) * 49.99f);
    float u = unit(rng), v = unit(rng);
    if (u + v > 1) u = 1 - u, v = 1 - v;
    rh->hit.u[l] = u;
    rh->hit.v[l] = v;
    Eigen::Vector3f d(uni(rng), uni(rng), uni(rng));
    d.normalize();
    rh->ray.org_x[l] = uni(rng);
    rh->ray.org_y[l] = uni(rng);
    rh->ray.org_z[l] = 1 + uni(rng);
    rh->ray.dir_x[l] = d.x();
    rh->ray.dir_y[l] = d.y();
    rh->ray.dir_z[l] = d.z();
    rh->ray.tfar[l] = miss ? std::numeric_limits<float>::infinity() : 0.2f + 10 * unit(rng);
    // From magnification (lod < 0) to beyond the last level.
    footprint[l] = std::pow(10.f, -5.f + 4.f * unit(rng));
  }
}

// The formula, in double: albedo Y(texture at uv, lod) (ambient + sum Lambert) + emission.
// *scale = albedo x irradiance, what multiplies the texture's luminance.
double reference(const Fixture& f, const RTCRayHit16& rh, const float* footprint, int l, double* scale) {
  *scale = 0;
  if (rh.hit.geomID[l] == RTC_INVALID_GEOMETRY_ID) return 0;
  const GrayTri& T = f.tables.tris[f.tables.tri_offset[rh.hit.geomID[l]] + rh.hit.primID[l]];
  if (T.info & render::detail::kGrayGeneral) return 0;
  const Eigen::Vector3d d(rh.ray.dir_x[l], rh.ray.dir_y[l], rh.ray.dir_z[l]);
  const double t = rh.ray.tfar[l];
  const Eigen::Vector3d p = Eigen::Vector3d(rh.ray.org_x[l], rh.ray.org_y[l], rh.ray.org_z[l]) + t * d;
  Eigen::Vector3d n(T.n[0], T.n[1], T.n[2]);
  double c = n.dot(d);
  if (c > 0) n = -n;
  c = std::max(std::abs(c), 0.05);
  double irr = f.lights.ambient;
  for (size_t j = 0; j < f.lights.point_x.size(); ++j) {
    const Eigen::Vector3d to = Eigen::Vector3d(f.lights.point_x[j], f.lights.point_y[j], f.lights.point_z[j]) - p;
    const double ndl = n.dot(to.normalized());
    if (ndl > 0) irr += f.lights.point_intensity[j] * ndl / to.squaredNorm();
  }
  const double ndl = n.dot(Eigen::Vector3d(f.lights.dir_x[0], f.lights.dir_y[0], f.lights.dir_z[0]));
  if (ndl > 0) irr += f.lights.dir_irradiance[0] * ndl;
  // Y(factor (x) texture at uv, lod). The kernel's float UV (same operations), so both sample exactly
  // the same coordinate.
  auto lookup = [&](int slot, const float* tuv, float tpm) {
    if (slot == 0) return 1.0;
    const float bu = rh.hit.u[l], bv = rh.hit.v[l], bw = 1.f - bu - bv;
    const Eigen::Vector2f uv(bw * tuv[0] + bu * tuv[2] + bv * tuv[4], bw * tuv[1] + bu * tuv[3] + bv * tuv[5]);
    const double texels = t * footprint[l] * tpm * std::sqrt(1 / c);
    const auto& [ti, fac] = f.slots[size_t(slot - 1)];
    const Eigen::Vector4f rgba = f.textures[size_t(ti)].sample(uv, float(std::log2(texels)));
    return 0.2126 * fac.x() * rgba.x() + 0.7152 * fac.y() * rgba.y() + 0.0722 * fac.z() * rgba.z();
  };
  const double y = lookup(T.texture, T.uv, T.texels_per_m);
  double e = 0;
  if (T.emissive != 0) {
    const render::detail::GrayEmissive& E = f.tables.emissive[size_t(T.emissive)];
    e = lookup(E.texture, E.uv, E.texels_per_m);
  }
  *scale = T.albedo * irr + (T.emissive != 0 ? 1.0 : 0.0);
  return T.albedo * y * irr + T.emission + e;
}

// Both halves of one kernel.
void shadeScalar(const Fixture& f, const RTCRayHit16& rh, const float* footprint, float* out, std::uint32_t* general) {
  render::detail::GrayPacketState st;
  render::detail::prepareGrayPacketScalar(f.tables, f.lights, rh, footprint, &st);
  render::detail::finishGrayPacketScalar(f.tables, st, out);
  *general = st.general_lanes;
}
void shadeAvx512(const Fixture& f, const RTCRayHit16& rh, const float* footprint, float* out, std::uint32_t* general) {
  render::detail::GrayPacketState st;
  render::detail::prepareGrayPacketAvx512(f.tables, f.lights, rh, footprint, &st);
  render::detail::finishGrayPacketAvx512(f.tables, st, out);
  *general = st.general_lanes;
}

TEST(GrayPacket, PortableKernelEqualsTheFormula) {
  std::mt19937 rng(7);
  const Fixture f = makeFixture(rng);
  RTCRayHit16 rh;
  alignas(64) float footprint[kPacketLanes], out[kPacketLanes];
  double max_err = 0;
  long textured = 0, emissive = 0;
  for (int k = 0; k < 20000; ++k) {
    randomPacket(rng, &rh, footprint);
    std::uint32_t general = 0;
    shadeScalar(f, rh, footprint, out, &general);
    for (int l = 0; l < kPacketLanes; ++l) {
      const bool hit = rh.hit.geomID[l] != RTC_INVALID_GEOMETRY_ID;
      const GrayTri& T = f.tables.tris[hit ? f.tables.tri_offset[rh.hit.geomID[l]] + rh.hit.primID[l] : 0];
      const bool is_general = (T.info & render::detail::kGrayGeneral) != 0;
      ASSERT_EQ((general >> l) & 1u, hit && is_general ? 1u : 0u) << "lane " << l;
      emissive += hit && !is_general && T.emissive != 0;
      double scale = 0;
      const double ref = reference(f, rh, footprint, l, &scale);
      // Y16 rounds each texel's luminance by at most 2^-16 (so does any blend of texels), times
      // albedo x irradiance; float arithmetic adds a few 1e-7 relative.
      const double tol = scale * std::ldexp(1.0, -16) + 2e-6 * std::abs(ref) + 1e-7;
      if (scale > 0) max_err = std::max(max_err, std::abs(out[l] - ref) / scale);
      ASSERT_NEAR(out[l], ref, tol) << "packet " << k << " lane " << l << " texture " << T.texture;
      textured += hit && T.texture != 0;
    }
  }
  EXPECT_GT(textured, 100000);
  EXPECT_GT(emissive, 50000);
  std::printf("portable kernel vs formula: max |error| / (albedo x irradiance) = %.3g (Y16 bound %.3g), %ld "
              "textured lanes\n",
              max_err, std::ldexp(1.0, -16), textured);
}

// A packet whose hits are all on triangles of one texture slot (one material per packet, the usual
// case, for which the AVX-512 kernel fixes the wrap modes at compile time); some lanes miss.
void uniformPacket(std::mt19937& rng, const Fixture& f, int slot, RTCRayHit16* rh, float* footprint) {
  randomPacket(rng, rh, footprint);
  std::vector<int> tris;  // global record indices with that slot
  for (size_t i = 1; i < f.tables.tris.size(); ++i)
    if (f.tables.tris[i].texture == slot) tris.push_back(int(i));
  ASSERT_FALSE(tris.empty());
  for (int l = 0; l < kPacketLanes; ++l) {
    if (rh->hit.geomID[l] == RTC_INVALID_GEOMETRY_ID) continue;
    const int g = tris[rng() % tris.size()];
    rh->hit.geomID[l] = g < 51 ? 0 : 1;
    rh->hit.primID[l] = unsigned(g - (g < 51 ? 1 : 51));
  }
}

TEST(GrayPacket, Avx512KernelEqualsThePortableOneBitForBit) {
  if (!render::detail::grayPacketAvx512Available()) GTEST_SKIP() << "this CPU has no AVX-512F";
  std::mt19937 rng(11);
  const Fixture f = makeFixture(rng);
  RTCRayHit16 rh;
  alignas(64) float footprint[kPacketLanes], a[kPacketLanes], b[kPacketLanes];
  for (int k = 0; k < 50000; ++k) {
    // Mixed packets, and packets of one slot each (repeat, clamp / mirror, mirror / clamp, ...).
    if (k % 2 == 0)
      randomPacket(rng, &rh, footprint);
    else
      uniformPacket(rng, f, 1 + (k / 2) % int(f.slots.size()), &rh, footprint);
    std::uint32_t ga = 0, gb = 0;
    shadeScalar(f, rh, footprint, a, &ga);
    shadeAvx512(f, rh, footprint, b, &gb);
    ASSERT_EQ(ga, gb) << "packet " << k;
    for (int l = 0; l < kPacketLanes; ++l)
      ASSERT_EQ(std::memcmp(&a[l], &b[l], sizeof(float)), 0)
          << "packet " << k << " lane " << l << ": " << a[l] << " vs " << b[l];
  }
}

// The ray setup: the AVX-512 version gives the portable one's bits, and both equal R a (+ p) to
// float rounding (three products and two or three sums: a few ulp).
TEST(GrayPacket, RotatedRaysAgreeAndRotate) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> uni(-1, 1);
  const Eigen::Matrix3f R = Eigen::AngleAxisf(0.7f, Eigen::Vector3f(0.3f, -0.5f, 0.8f).normalized()).toRotationMatrix();
  const Eigen::Vector3f p(1.5f, -2.f, 0.25f);
  float Rrow[9];
  for (int i = 0; i < 9; ++i) Rrow[i] = R(i / 3, i % 3);
  for (int k = 0; k < 2000; ++k) {
    std::vector<Eigen::Vector3f> o(kPacketLanes), d(kPacketLanes);
    for (int l = 0; l < kPacketLanes; ++l) {
      o[l] = 0.01f * Eigen::Vector3f(uni(rng), uni(rng), uni(rng));
      d[l] = Eigen::Vector3f(uni(rng), uni(rng), uni(rng)).normalized();
    }
    const int n = k % 5 == 0 ? 1 + k % kPacketLanes : kPacketLanes;
    RTCRayHit16 a, b;
    alignas(64) int va[kPacketLanes], vb[kPacketLanes];
    std::memset(&a, 0, sizeof a);
    std::memset(&b, 0, sizeof b);
    render::detail::setRotatedRays(Rrow, p.data(), o[0].data(), d[0].data(), n, &a, va);
    for (int l = 0; l < kPacketLanes; ++l) {
      ASSERT_EQ(va[l], l < n ? -1 : 0);
      if (l >= n) continue;
      ASSERT_EQ(a.hit.geomID[l], RTC_INVALID_GEOMETRY_ID);
      const Eigen::Vector3f wo = R * o[l] + p, wd = R * d[l];
      EXPECT_NEAR(a.ray.org_x[l], wo.x(), 1e-6f);
      EXPECT_NEAR(a.ray.org_y[l], wo.y(), 1e-6f);
      EXPECT_NEAR(a.ray.org_z[l], wo.z(), 1e-6f);
      EXPECT_NEAR(a.ray.dir_x[l], wd.x(), 1e-6f);
      EXPECT_NEAR(a.ray.dir_y[l], wd.y(), 1e-6f);
      EXPECT_NEAR(a.ray.dir_z[l], wd.z(), 1e-6f);
    }
    if (n == kPacketLanes && render::detail::grayPacketAvx512Available()) {
      // A partial packet (n = 15) takes the portable path: its lanes must equal the AVX-512 ones.
      render::detail::setRotatedRays(Rrow, p.data(), o[0].data(), d[0].data(), kPacketLanes - 1, &b, vb);
      for (int l = 0; l + 1 < kPacketLanes; ++l) {
        ASSERT_EQ(std::memcmp(&a.ray.org_x[l], &b.ray.org_x[l], 4), 0);
        ASSERT_EQ(std::memcmp(&a.ray.org_y[l], &b.ray.org_y[l], 4), 0);
        ASSERT_EQ(std::memcmp(&a.ray.org_z[l], &b.ray.org_z[l], 4), 0);
        ASSERT_EQ(std::memcmp(&a.ray.dir_x[l], &b.ray.dir_x[l], 4), 0);
        ASSERT_EQ(std::memcmp(&a.ray.dir_y[l], &b.ray.dir_y[l], 4), 0);
        ASSERT_EQ(std::memcmp(&a.ray.dir_z[l], &b.ray.dir_z[l], 4), 0);
      }
    }
  }
}

// The 16-pixel sensor: AVX-512 and portable versions give the same codes, with and without noise,
// gamma 1 and 2.2.
TEST(GrayPacket, SensorKernelsAgreeBitForBit) {
  if (!render::detail::grayPacketAvx512Available()) GTEST_SKIP() << "this CPU has no AVX-512F";
  render::detail::GammaTables gamma22;
  render::detail::buildGammaTables(2.2, &gamma22);
  EXPECT_EQ(gamma22.steps, 1);
  std::mt19937 rng(17);
  std::uniform_real_distribution<float> unit(0, 1);
  for (int variant = 0; variant < 8; ++variant) {
    render::detail::SensorModel S;
    S.scale = 255.f / 4;
    S.gain = 1.5f;
    S.shot = variant & 1;
    S.read = variant & 2;
    S.gamma = variant & 4 ? nullptr : &gamma22;
    S.read_noise = 1.2f;
    S.inv_electrons_per_dn = 1.f / 20;
    S.key_a = 0x12345678u + variant;
    S.key_b = 0x9abcdef0u;
    for (int k = 0; k < 5000; ++k) {
      alignas(64) float acc[kPacketLanes], vig[kPacketLanes];
      alignas(64) std::uint32_t idx[kPacketLanes];
      for (int l = 0; l < kPacketLanes; ++l) {
        acc[l] = k % 7 == 0 ? 0.f : 4 * std::pow(unit(rng), 3.f);  // dark values too, and exact zeros
        vig[l] = 0.5f + 0.5f * unit(rng);
        idx[l] = std::uint32_t(rng() % (1280 * 960));
      }
      std::uint8_t a[kPacketLanes], b[kPacketLanes];
      render::detail::sensorGray16Scalar(S, acc, vig, idx, kPacketLanes, a);
      render::detail::sensorGray16(S, acc, vig, idx, kPacketLanes, b);
      for (int l = 0; l < kPacketLanes; ++l)
        ASSERT_EQ(int(a[l]), int(b[l])) << "variant " << variant << " packet " << k << " lane " << l;
    }
  }
}

}  // namespace
}  // namespace palsim
