// The gray packet shader (see gray_packet.h). Each stage is a loop over the 16 lanes of a packet with
// no branches (selects only), so that GCC vectorizes it; the function is compiled three times
// (baseline x86-64, AVX2, AVX-512F) and the loader picks the best the CPU has (GCC target_clones).
//
// Determinism: this file is built with -ffp-contract=off (no fused multiply-adds, which only some
// clones would have) and uses no approximate instructions and no libm call but sqrt (exact in
// IEEE 754): every clone gives the same bits, lane by lane, as the scalar baseline.
#include "render/gray_packet.h"
#include "render/fast_math.h"
#include "render/noise.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#endif

namespace palsim::render::detail {
namespace {

constexpr int K = kPacketLanes;

// A texture coordinate reduced to one period of its wrap mode (as scenes::Texture does): [0, 1]
// repeat, [-1, 2] clamp, [0, 2] mirrored repeat; NaN, Inf and |u| >= 2^23 -> 0 (clamp: NaN -> 0).
inline float reduceCoord(float u, std::int32_t mode) {
  const bool finite_small = std::fabs(u) < 8388608.f;  // false for NaN and Inf
  const float w = finite_small ? u : 0.f;
  const float repeat = w - float(floorToInt(w));
  const float mirror = w - 2.f * float(floorToInt(0.5f * w));
  float clamp = u < -1.f ? -1.f : (u > 2.f ? 2.f : u);
  clamp = clamp == clamp ? clamp : 0.f;
  return mode == 0 ? repeat : (mode == 1 ? clamp : mirror);
}

// Texel index i (from a reduced coordinate) wrapped into [0, n).
inline std::int32_t wrapIndex(std::int32_t i, std::int32_t n, std::int32_t mode) {
  std::int32_t r = i < 0 ? i + n : i;
  r = r >= n ? r - n : r;
  const std::int32_t period = 2 * n;
  std::int32_t m = i < 0 ? i + period : i;
  m = m >= period ? m - period : m;
  m = m < n ? m : period - 1 - m;
  const std::int32_t c = i < 0 ? 0 : (i >= n ? n - 1 : i);
  return mode == 0 ? r : (mode == 1 ? c : m);
}

// The four texels and weights of a bilinear (GL_LINEAR) lookup of one level at a reduced coordinate:
// texel centres at half-integers. Pure arithmetic; the loads happen in a later loop.
struct Bilinear {
  std::int32_t i00, i10, i01, i11;
  float ax, ay;
};
inline Bilinear bilinearTaps(std::int32_t offset, std::int32_t width, std::int32_t height, float u, float v,
                             std::int32_t ws, std::int32_t wt) {
  const float s = u * float(width) - 0.5f, t = v * float(height) - 0.5f;
  const std::int32_t xi = floorToInt(s), yi = floorToInt(t);
  const std::int32_t x0 = wrapIndex(xi, width, ws), x1 = wrapIndex(xi + 1, width, ws);
  const std::int32_t r0 = offset + wrapIndex(yi, height, wt) * width;
  const std::int32_t r1 = offset + wrapIndex(yi + 1, height, wt) * width;
  return {r0 + x0, r0 + x1, r1 + x0, r1 + x1, s - float(xi), t - float(yi)};
}

inline float bilinearValue(const std::uint16_t* Y, std::int32_t i00, std::int32_t i10, std::int32_t i01,
                           std::int32_t i11, float ax, float ay) {
  const float c00 = float(Y[i00]), c10 = float(Y[i10]), c01 = float(Y[i01]), c11 = float(Y[i11]);
  const float top = c00 + ax * (c10 - c00);
  const float bottom = c01 + ax * (c11 - c01);
  return top + ay * (bottom - top);
}

// One trilinear lookup of 16 lanes up to the texel indices: level of detail from the footprint on
// the surface, level choice, reduced coordinates, the taps of both levels. In stages (level choice,
// then texel indices), so that no load sits behind a select: GCC would turn such a select into a
// branch and give up vectorizing the loop.
void lookupScalar(const std::int32_t* level_offset, const RTCRayHit16& rh, const float* footprint_rad,
                  const float* inv_cos, const float (*uv)[K], const float* tpm, const std::int32_t* slot,
                  const std::int32_t* info, const std::int32_t* size, GrayLookup* q) {
  alignas(64) float u[K], v[K];
  alignas(64) std::int32_t lev0[K], lev1[K], ws[K], wt[K], w0[K], h0[K];
  for (int l = 0; l < K; ++l) {
    const std::int32_t last_level = info[l] & 0xff;
    ws[l] = (info[l] >> 8) & 0xff;
    wt[l] = (info[l] >> 16) & 0xff;
    w0[l] = size[l] & 0xffff;
    h0[l] = (size[l] >> 16) & 0xffff;
    const float bu = rh.hit.u[l], bv = rh.hit.v[l], bw = 1.f - bu - bv;
    u[l] = reduceCoord(bw * uv[0][l] + bu * uv[2][l] + bv * uv[4][l], ws[l]);
    v[l] = reduceCoord(bw * uv[1][l] + bu * uv[3][l] + bv * uv[5][l], wt[l]);
    const float texels = rh.ray.tfar[l] * footprint_rad[l] * tpm[l] * std::sqrt(inv_cos[l]);
    const float lod = texels > 0.f ? log2Positive(texels) : -16.f;
    const float last = float(last_level);
    const float lc = lod > 0.f ? (lod < last ? lod : last) : 0.f;  // magnification: level 0
    const std::int32_t l0 = std::int32_t(lc);
    const bool blend = l0 < last_level;
    q->frac[l] = blend ? lc - float(l0) : 0.f;
    lev0[l] = l0;
    lev1[l] = l0 + (blend ? 1 : 0);
  }
  for (int l = 0; l < K; ++l) {
    const std::int32_t k0 = lev0[l], k1 = lev1[l];
    const Bilinear a = bilinearTaps(level_offset[slot[l] * kMaxGrayLevels + k0], std::max(1, w0[l] >> k0),
                                    std::max(1, h0[l] >> k0), u[l], v[l], ws[l], wt[l]);
    const Bilinear b = bilinearTaps(level_offset[slot[l] * kMaxGrayLevels + k1], std::max(1, w0[l] >> k1),
                                    std::max(1, h0[l] >> k1), u[l], v[l], ws[l], wt[l]);
    q->taps[0][l] = a.i00;
    q->taps[1][l] = a.i10;
    q->taps[2][l] = a.i01;
    q->taps[3][l] = a.i11;
    q->taps[4][l] = b.i00;
    q->taps[5][l] = b.i10;
    q->taps[6][l] = b.i01;
    q->taps[7][l] = b.i11;
    q->ax[0][l] = a.ax;
    q->ay[0][l] = a.ay;
    q->ax[1][l] = b.ax;
    q->ay[1][l] = b.ay;
  }
}

// The trilinear value of a lookup (Y16 units) for lane l.
inline float lookupValue(const std::uint16_t* Y, const GrayLookup& q, int l) {
  const float a = bilinearValue(Y, q.taps[0][l], q.taps[1][l], q.taps[2][l], q.taps[3][l], q.ax[0][l], q.ay[0][l]);
  const float b = bilinearValue(Y, q.taps[4][l], q.taps[5][l], q.taps[6][l], q.taps[7][l], q.ax[1][l], q.ay[1][l]);
  return (1.f - q.frac[l]) * a + q.frac[l] * b;
}

}  // namespace

void prefetchGrayRecords(const GrayTables& tb, const RTCRayHit16& rh) {
  for (int l = 0; l < K; ++l) {
    const unsigned g = rh.hit.geomID[l];
    if (g != RTC_INVALID_GEOMETRY_ID) __builtin_prefetch(tb.tris.data() + tb.tri_offset[g] + rh.hit.primID[l]);
  }
}

GrayTables::GrayTables() {
  // Slot 0: a 1x1 white texture (Y16 = 1.0), for untextured triangles.
  slot_info.assign(1, 0);
  slot_size.assign(1, 1 | (1 << 16));
  level_offset.assign(kMaxGrayLevels, 0);
  luminance = {32768, 0};  // 1.0, and the padding word
  tris.assign(1, GrayTri{});
  emissive.assign(1, GrayEmissive{});
}

void bindGrayTexture(const GrayTables& tables, int slot, GrayTri* tri) {
  tri->texture = slot;
  tri->info = tables.slot_info[size_t(slot)] | (tri->info & kGrayGeneral);
  tri->size = tables.slot_size[size_t(slot)];
}

void bindGrayTexture(const GrayTables& tables, int slot, GrayEmissive* emissive) {
  emissive->texture = slot;
  emissive->info = tables.slot_info[size_t(slot)];
  emissive->size = tables.slot_size[size_t(slot)];
}

int addGrayTexture(const scenes::Texture& tex, const Eigen::Vector3f& factor, GrayTables* tables) {
  const scenes::Sampler& smp = tex.sampler();
  if (!((factor.array() >= 0.f).all() && (factor.array() <= 1.f).all())) return -1;  // also NaN
  if (smp.mag_filter != scenes::FilterMode::kLinear || smp.min_filter != scenes::FilterMode::kLinear ||
      (smp.mipmaps && smp.mip_filter != scenes::FilterMode::kLinear))
    return -1;
  const int last = smp.mipmaps ? tex.levelCount() - 1 : 0;
  const int w = tex.width(), h = tex.height();
  if (last >= kMaxGrayLevels || w >= 65536 || h >= 65536) return -1;
  for (int k = 0; k <= last; ++k)  // the kernel derives level sizes by shifts
    if (tex.levelWidth(k) != std::max(1, w >> k) || tex.levelHeight(k) != std::max(1, h >> k)) return -1;
  auto wrap = [](scenes::WrapMode m) {
    return m == scenes::WrapMode::kRepeat ? 0 : (m == scenes::WrapMode::kClampToEdge ? 1 : 2);
  };
  tables->slot_info.push_back(last | (wrap(smp.wrap_s) << 8) | (wrap(smp.wrap_t) << 16));
  tables->slot_size.push_back(w | (h << 16));
  HugePageVector<std::uint16_t>& Y = tables->luminance;
  Y.pop_back();  // the padding word stays last
  for (int k = 0; k < kMaxGrayLevels; ++k) {
    tables->level_offset.push_back(std::int32_t(std::min<size_t>(Y.size(), 0x7fffffff)));  // checked below
    if (k <= last) appendLuminance16(tex.levelRgba(k), factor, &Y);
  }
  Y.push_back(0);
  return int(tables->slot_info.size()) - 1;
}

bool grayTablesFitTheKernel(const GrayTables& tables) {
  // Records are indexed as int32 words (16 per record), texels as int32 at 2-byte steps.
  return tables.tris.size() < (size_t(1) << 27) && tables.luminance.size() < (size_t(1) << 31);
}

void appendLuminance16(const std::vector<std::uint8_t>& rgba, const Eigen::Vector3f& factor,
                       HugePageVector<std::uint16_t>* out) {
  // Per channel, the weighted linear value in units of 2^-15: Y16 = round(wr[r] + wg[g] + wb[b]).
  double wr[256], wg[256], wb[256];
  for (int i = 0; i < 256; ++i) {
    const double linear = scenes::srgbToLinear(float(i) / 255.f);
    wr[i] = 0.2126 * 32768.0 * double(factor.x()) * linear;
    wg[i] = 0.7152 * 32768.0 * double(factor.y()) * linear;
    wb[i] = 0.0722 * 32768.0 * double(factor.z()) * linear;
  }
  const size_t n = rgba.size() / 4;
  const std::uint8_t* p = rgba.data();
  for (size_t i = 0; i < n; ++i, p += 4) {
    const double y = (wr[p[0]] + wg[p[1]]) + wb[p[2]];  // 0 .. 32768 (the weights sum to 1)
    out->push_back(std::uint16_t(std::min(32768.0, y + 0.5)));
  }
}

void prepareGrayPacketScalar(const GrayTables& tb, const GrayLights& lt, const RTCRayHit16& rh,
                             const float* footprint_rad, GrayPacketState* st) {
  alignas(64) std::int32_t tri[K];
  alignas(64) float nx[K], ny[K], nz[K], px[K], py[K], pz[K], inv_cos[K], irr[K];
  // Raw pointers, loaded once: loads of the vectors' members inside a loop would keep it scalar.
  const GrayTri* tris = tb.tris.data();
  const std::uint32_t* tri_offset = tb.tri_offset.data();
  const std::int32_t* level_offset = tb.level_offset.data();

  // Hit triangle (the dummy record 0 for a miss), normal facing the viewer, hit point.
  for (int l = 0; l < K; ++l) {
    const unsigned g = rh.hit.geomID[l];
    const std::uint32_t mask = g != RTC_INVALID_GEOMETRY_ID ? ~0u : 0u;
    const std::uint32_t first = tri_offset[g & mask];  // arithmetic select, so the load is not in a branch
    tri[l] = std::int32_t((first + rh.hit.primID[l]) & mask);
  }
  for (int l = 0; l < K; ++l) {
    const GrayTri& T = tris[tri[l]];
    const float dx = rh.ray.dir_x[l], dy = rh.ray.dir_y[l], dz = rh.ray.dir_z[l], t = rh.ray.tfar[l];
    float cx = T.n[0], cy = T.n[1], cz = T.n[2];
    const float c = cx * dx + cy * dy + cz * dz;
    const float flip = c > 0.f ? -1.f : 1.f;  // double-sided: face the viewer
    cx *= flip;
    cy *= flip;
    cz *= flip;
    const float cos_i = std::max(std::fabs(c), 0.05f);
    inv_cos[l] = 1.f / cos_i;
    nx[l] = cx;
    ny[l] = cy;
    nz[l] = cz;
    px[l] = rh.ray.org_x[l] + t * dx;
    py[l] = rh.ray.org_y[l] + t * dy;
    pz[l] = rh.ray.org_z[l] + t * dz;
    irr[l] = lt.ambient;
  }
  // Lambert: point lights (irradiance = I cos / d^2) and directional lights.
  for (size_t j = 0; j < lt.point_intensity.size(); ++j) {
    const float lx = lt.point_x[j], ly = lt.point_y[j], lz = lt.point_z[j], I = lt.point_intensity[j];
    for (int l = 0; l < K; ++l) {
      const float tx = lx - px[l], ty = ly - py[l], tz = lz - pz[l];
      const float d2 = tx * tx + ty * ty + tz * tz;
      const float d = std::sqrt(d2);
      const float ndl = (nx[l] * tx + ny[l] * ty + nz[l] * tz) / d;
      irr[l] += ndl > 0.f ? I * (ndl / d2) : 0.f;
    }
  }
  for (size_t j = 0; j < lt.dir_irradiance.size(); ++j) {
    const float tx = lt.dir_x[j], ty = lt.dir_y[j], tz = lt.dir_z[j], E = lt.dir_irradiance[j];
    for (int l = 0; l < K; ++l) {
      const float ndl = nx[l] * tx + ny[l] * ty + nz[l] * tz;
      irr[l] += ndl > 0.f ? E * ndl : 0.f;
    }
  }
  // Albedo and emission: trilinear lookups in the luminance pyramids at the footprint's level of
  // detail, each from its binding (UVs, texel density, slot facts) gathered into lane arrays.
  alignas(64) float uv[6][K], tpm[K];
  alignas(64) std::int32_t slot[K], info[K], size[K];
  // A record's texture binding (GrayTri or GrayEmissive) into lane l of the arrays.
  auto bind = [&](const auto& rec, int l) {
    for (int k = 0; k < 6; ++k) uv[k][l] = rec.uv[k];
    tpm[l] = rec.texels_per_m;
    slot[l] = rec.texture;
    info[l] = rec.info;
    size[l] = rec.size;
  };
  for (int l = 0; l < K; ++l) bind(tris[tri[l]], l);
  lookupScalar(level_offset, rh, footprint_rad, inv_cos, uv, tpm, slot, info, size, &st->base);
  std::uint32_t general = 0, shade = 0, emissive = 0;
  for (int l = 0; l < K; ++l) {
    const GrayTri& T = tris[tri[l]];
    const bool is_general = (T.info & kGrayGeneral) != 0;
    st->albedo[l] = T.albedo;
    st->emission_factor[l] = T.emission;
    st->irradiance[l] = irr[l];
    general |= std::uint32_t(is_general) << l;
    shade |= std::uint32_t(tri[l] != 0 && !is_general) << l;
    emissive |= std::uint32_t(tri[l] != 0 && !is_general && T.emissive != 0) << l;
  }
  st->general_lanes = general;
  st->shade_lanes = shade;
  st->emissive_lanes = emissive;
  for (int l = 0; l < K; ++l) bind(tb.emissive[size_t(tris[tri[l]].emissive)], l);
  lookupScalar(level_offset, rh, footprint_rad, inv_cos, uv, tpm, slot, info, size, &st->emission);
}

void finishGrayPacketScalar(const GrayTables& tb, const GrayPacketState& st, float* out) {
  const std::uint16_t* Y = tb.luminance.data();
  for (int l = 0; l < K; ++l) {
    const float y = lookupValue(Y, st.base, l) * (1.f / 32768.f);
    const float e = lookupValue(Y, st.emission, l) * (1.f / 32768.f);
    const float L = st.albedo[l] * y * st.irradiance[l] + st.emission_factor[l];
    const float Le = L + ((st.emissive_lanes >> l) & 1u ? e : 0.f);
    out[l] = (st.shade_lanes >> l) & 1u ? Le : 0.f;
  }
}


#if defined(__GNUC__) && defined(__x86_64__)
#define PALSIM_HAVE_AVX512_PACKET 1
// The same computation as shadeGrayPacketScalar, one AVX-512 instruction per step for all 16 lanes.
// Every arithmetic step is the scalar one in the same order (IEEE add, mul, div, sqrt, truncating
// conversions), so both give the same bits; tests/render checks that lane by lane.
// GCC 12's AVX-512 headers trip -Wuninitialized on their own _mm512_undefined_* placeholders.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
namespace {
#define PALSIM_AVX512 __attribute__((target("avx512f"), always_inline)) inline

PALSIM_AVX512 __m512 splat(float x) { return _mm512_set1_ps(x); }
PALSIM_AVX512 __m512i splatI(std::int32_t x) { return _mm512_set1_epi32(x); }

// Field k of 16 records of `stride` 32-bit words: base[index * stride + k].
template <int kStride>
PALSIM_AVX512 __m512 gatherF(const void* base, __m512i index, int k) {
  const __m512i at = _mm512_add_epi32(_mm512_mullo_epi32(index, splatI(kStride)), splatI(k));
  return _mm512_i32gather_ps(at, base, 4);
}
template <int kStride>
PALSIM_AVX512 __m512i gatherI(const void* base, __m512i index, int k) {
  const __m512i at = _mm512_add_epi32(_mm512_mullo_epi32(index, splatI(kStride)), splatI(k));
  return _mm512_i32gather_epi32(at, base, 4);
}
// base[index * stride + k + extra], extra per lane.
template <int kStride>
PALSIM_AVX512 __m512i gatherI(const void* base, __m512i index, int k, __m512i extra) {
  const __m512i at = _mm512_add_epi32(_mm512_add_epi32(_mm512_mullo_epi32(index, splatI(kStride)), splatI(k)), extra);
  return _mm512_i32gather_epi32(at, base, 4);
}

PALSIM_AVX512 __m512i floorToInt16(__m512 x) {
  const __m512i i = _mm512_cvttps_epi32(x);
  const __mmask16 below = _mm512_cmp_ps_mask(x, _mm512_cvtepi32_ps(i), _CMP_LT_OQ);
  return _mm512_mask_sub_epi32(i, below, i, splatI(1));
}

PALSIM_AVX512 __m512 log2Positive16(__m512 x) {
  const __m512i bits = _mm512_castps_si512(x);
  __m512i e = _mm512_sub_epi32(_mm512_and_si512(_mm512_srai_epi32(bits, 23), splatI(0xff)), splatI(127));
  __m512 m = _mm512_castsi512_ps(
      _mm512_or_si512(_mm512_and_si512(bits, splatI(0x007fffff)), splatI(0x3f800000)));
  const __mmask16 high = _mm512_cmp_ps_mask(m, splat(1.41421356f), _CMP_GT_OQ);
  m = _mm512_mask_mul_ps(m, high, splat(0.5f), m);
  e = _mm512_mask_add_epi32(e, high, e, splatI(1));
  const __m512 z = _mm512_div_ps(_mm512_sub_ps(m, splat(1.f)), _mm512_add_ps(m, splat(1.f)));
  const __m512 z2 = _mm512_mul_ps(z, z);
  __m512 p = _mm512_add_ps(splat(0.412198583f), _mm512_mul_ps(z2, splat(0.320598898f)));
  p = _mm512_add_ps(splat(0.577078016f), _mm512_mul_ps(z2, p));
  p = _mm512_add_ps(splat(0.961796694f), _mm512_mul_ps(z2, p));
  p = _mm512_add_ps(splat(2.88539008f), _mm512_mul_ps(z2, p));
  return _mm512_add_ps(_mm512_cvtepi32_ps(e), _mm512_mul_ps(z, p));
}

PALSIM_AVX512 __m512 select3(__m512i mode, __m512 repeat, __m512 clamp, __m512 mirror) {
  const __mmask16 is_repeat = _mm512_cmpeq_epi32_mask(mode, splatI(0));
  const __mmask16 is_clamp = _mm512_cmpeq_epi32_mask(mode, splatI(1));
  return _mm512_mask_blend_ps(is_repeat, _mm512_mask_blend_ps(is_clamp, mirror, clamp), repeat);
}
PALSIM_AVX512 __m512i select3I(__m512i mode, __m512i repeat, __m512i clamp, __m512i mirror) {
  const __mmask16 is_repeat = _mm512_cmpeq_epi32_mask(mode, splatI(0));
  const __mmask16 is_clamp = _mm512_cmpeq_epi32_mask(mode, splatI(1));
  return _mm512_mask_blend_epi32(is_repeat, _mm512_mask_blend_epi32(is_clamp, mirror, clamp), repeat);
}

// kMode: the wrap mode of every lane (0 repeat, 1 clamp, 2 mirrored repeat), or -1: per lane, from
// `mode`. A fixed mode leaves out the other two computations.
template <int kMode>
PALSIM_AVX512 __m512 reduceCoord16(__m512 u, __m512i mode) {
  const __m512 abs_u = _mm512_castsi512_ps(_mm512_and_si512(_mm512_castps_si512(u), splatI(0x7fffffff)));
  const __mmask16 finite_small = _mm512_cmp_ps_mask(abs_u, splat(8388608.f), _CMP_LT_OQ);
  const __m512 w = _mm512_maskz_mov_ps(finite_small, u);
  const __m512 repeat = _mm512_sub_ps(w, _mm512_cvtepi32_ps(floorToInt16(w)));
  const __m512 mirror =
      _mm512_sub_ps(w, _mm512_mul_ps(splat(2.f), _mm512_cvtepi32_ps(floorToInt16(_mm512_mul_ps(splat(0.5f), w)))));
  __m512 clamp = _mm512_mask_blend_ps(_mm512_cmp_ps_mask(u, splat(2.f), _CMP_GT_OQ), u, splat(2.f));
  clamp = _mm512_mask_blend_ps(_mm512_cmp_ps_mask(u, splat(-1.f), _CMP_LT_OQ), clamp, splat(-1.f));
  clamp = _mm512_maskz_mov_ps(_mm512_cmp_ps_mask(clamp, clamp, _CMP_EQ_OQ), clamp);  // NaN -> 0
  if constexpr (kMode == 0) return repeat;
  if constexpr (kMode == 1) return clamp;
  if constexpr (kMode == 2) return mirror;
  return select3(mode, repeat, clamp, mirror);
}

template <int kMode>
PALSIM_AVX512 __m512i wrapIndex16(__m512i i, __m512i n, __m512i mode) {
  const __mmask16 negative = _mm512_cmplt_epi32_mask(i, splatI(0));
  __m512i r = _mm512_mask_add_epi32(i, negative, i, n);
  r = _mm512_mask_sub_epi32(r, _mm512_cmpge_epi32_mask(r, n), r, n);
  const __m512i period = _mm512_add_epi32(n, n);
  __m512i m = _mm512_mask_add_epi32(i, negative, i, period);
  m = _mm512_mask_sub_epi32(m, _mm512_cmpge_epi32_mask(m, period), m, period);
  m = _mm512_mask_blend_epi32(_mm512_cmplt_epi32_mask(m, n), _mm512_sub_epi32(_mm512_sub_epi32(period, splatI(1)), m),
                              m);
  __m512i c = _mm512_mask_blend_epi32(_mm512_cmpge_epi32_mask(i, n), i, _mm512_sub_epi32(n, splatI(1)));
  c = _mm512_maskz_mov_epi32(static_cast<__mmask16>(~negative), c);
  if constexpr (kMode == 0) return r;
  if constexpr (kMode == 1) return c;
  if constexpr (kMode == 2) return m;
  return select3I(mode, r, c, m);
}

// Texel indices and weights of a bilinear lookup of one level (record index `level`) at reduced
// coordinates, stored into taps[0..3], ax, ay.
template <int kWS, int kWT>
PALSIM_AVX512 void taps16(const std::int32_t* level_offset, __m512i slot, __m512i level, __m512i w0, __m512i h0,
                          __m512 u, __m512 v, __m512i ws, __m512i wt, std::int32_t (*taps)[kPacketLanes], float* ax,
                          float* ay, std::uint32_t* adjacent) {
  const __m512i offset = gatherI<kMaxGrayLevels>(level_offset, slot, 0, level);
  const __m512i width = _mm512_max_epi32(_mm512_srlv_epi32(w0, level), splatI(1));
  const __m512i height = _mm512_max_epi32(_mm512_srlv_epi32(h0, level), splatI(1));
  const __m512 s = _mm512_sub_ps(_mm512_mul_ps(u, _mm512_cvtepi32_ps(width)), splat(0.5f));
  const __m512 t = _mm512_sub_ps(_mm512_mul_ps(v, _mm512_cvtepi32_ps(height)), splat(0.5f));
  const __m512i xi = floorToInt16(s), yi = floorToInt16(t);
  _mm512_store_ps(ax, _mm512_sub_ps(s, _mm512_cvtepi32_ps(xi)));
  _mm512_store_ps(ay, _mm512_sub_ps(t, _mm512_cvtepi32_ps(yi)));
  const __m512i one = splatI(1);
  const __m512i x0 = wrapIndex16<kWS>(xi, width, ws), x1 = wrapIndex16<kWS>(_mm512_add_epi32(xi, one), width, ws);
  const __m512i r0 = _mm512_add_epi32(offset, _mm512_mullo_epi32(wrapIndex16<kWT>(yi, height, wt), width));
  const __m512i r1 =
      _mm512_add_epi32(offset, _mm512_mullo_epi32(wrapIndex16<kWT>(_mm512_add_epi32(yi, one), height, wt), width));
  _mm512_store_si512(taps[0], _mm512_add_epi32(r0, x0));
  _mm512_store_si512(taps[1], _mm512_add_epi32(r0, x1));
  _mm512_store_si512(taps[2], _mm512_add_epi32(r1, x0));
  _mm512_store_si512(taps[3], _mm512_add_epi32(r1, x1));
  *adjacent = _mm512_cmpeq_epi32_mask(x1, _mm512_add_epi32(x0, one));  // no wrap between the columns
}

// Bilinear Y16 value from stored taps. 16-bit texels are read with 32-bit gathers at a 2-byte scale
// (the array ends with a padding word, so the last texel's upper half is readable): the word at the
// left-hand texel holds the right-hand one in its upper half unless the columns wrap, and only the
// lanes that wrap read the right-hand texels on their own.
PALSIM_AVX512 __m512 value16(const std::uint16_t* Y, const std::int32_t (*taps)[kPacketLanes], const float* ax_in,
                             const float* ay_in, std::uint32_t adjacent) {
  const __m512i lo = splatI(0xffff);
  const __m512i top_word = _mm512_i32gather_epi32(_mm512_load_si512(taps[0]), Y, 2);
  const __m512i bottom_word = _mm512_i32gather_epi32(_mm512_load_si512(taps[2]), Y, 2);
  __m512i right_top = _mm512_srli_epi32(top_word, 16), right_bottom = _mm512_srli_epi32(bottom_word, 16);
  const __mmask16 wrap = static_cast<__mmask16>(~adjacent);
  if (wrap != 0) {
    right_top = _mm512_and_si512(_mm512_mask_i32gather_epi32(right_top, wrap, _mm512_load_si512(taps[1]), Y, 2), lo);
    right_bottom =
        _mm512_and_si512(_mm512_mask_i32gather_epi32(right_bottom, wrap, _mm512_load_si512(taps[3]), Y, 2), lo);
  }
  const __m512 c00 = _mm512_cvtepi32_ps(_mm512_and_si512(top_word, lo)), c10 = _mm512_cvtepi32_ps(right_top);
  const __m512 c01 = _mm512_cvtepi32_ps(_mm512_and_si512(bottom_word, lo)), c11 = _mm512_cvtepi32_ps(right_bottom);
  const __m512 ax = _mm512_load_ps(ax_in), ay = _mm512_load_ps(ay_in);
  const __m512 top = _mm512_add_ps(c00, _mm512_mul_ps(ax, _mm512_sub_ps(c10, c00)));
  const __m512 bottom = _mm512_add_ps(c01, _mm512_mul_ps(ax, _mm512_sub_ps(c11, c01)));
  return _mm512_add_ps(top, _mm512_mul_ps(ay, _mm512_sub_ps(bottom, top)));
}

// (w0 a + w1 b) + w2 c, the scalar evaluation order of a barycentric interpolation.
PALSIM_AVX512 __m512 interp(__m512 w0, __m512 w1, __m512 w2, __m512 a, __m512 b, __m512 c) {
  return _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(w0, a), _mm512_mul_ps(w1, b)), _mm512_mul_ps(w2, c));
}

PALSIM_AVX512 __m512 dot3(__m512 ax, __m512 ay, __m512 az, __m512 bx, __m512 by, __m512 bz) {
  return _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(ax, bx), _mm512_mul_ps(ay, by)), _mm512_mul_ps(az, bz));
}

// lookupScalar for 16 lanes: the binding is gathered from 16-word records at `records` (words
// uv_word .. uv_word + 5, tpm_word, slot_word, info_word, size_word) for record indices `index`.
// The 16 records of a packet's hits, loaded whole (one cache line each) and transposed: col[k] holds
// word k of every lane's record. 64 shuffles instead of 16 gathers.
PALSIM_AVX512 void loadRecords16(const GrayTri* tris, __m512i tri, __m512i* col) {
  alignas(64) std::int32_t index[kPacketLanes];
  _mm512_store_si512(index, tri);
  __m512i r[16], t[16];
  for (int l = 0; l < 16; ++l) r[l] = _mm512_load_si512(tris + index[l]);
  for (int i = 0; i < 8; ++i) {  // t[2i], t[2i + 1]: rows 2i, 2i + 1 interleaved by 32-bit words
    t[2 * i] = _mm512_unpacklo_epi32(r[2 * i], r[2 * i + 1]);
    t[2 * i + 1] = _mm512_unpackhi_epi32(r[2 * i], r[2 * i + 1]);
  }
  for (int g = 0; g < 4; ++g) {  // r[4g + m]: rows 4g..4g+3 of word m of each 128-bit lane
    r[4 * g + 0] = _mm512_unpacklo_epi64(t[4 * g], t[4 * g + 2]);
    r[4 * g + 1] = _mm512_unpackhi_epi64(t[4 * g], t[4 * g + 2]);
    r[4 * g + 2] = _mm512_unpacklo_epi64(t[4 * g + 1], t[4 * g + 3]);
    r[4 * g + 3] = _mm512_unpackhi_epi64(t[4 * g + 1], t[4 * g + 3]);
  }
  for (int m = 0; m < 4; ++m) {  // the 128-bit lanes to their places
    const __m512i v = _mm512_shuffle_i32x4(r[m], r[4 + m], 0x88), v1 = _mm512_shuffle_i32x4(r[m], r[4 + m], 0xdd);
    const __m512i w = _mm512_shuffle_i32x4(r[8 + m], r[12 + m], 0x88),
                  w1 = _mm512_shuffle_i32x4(r[8 + m], r[12 + m], 0xdd);
    col[m] = _mm512_shuffle_i32x4(v, w, 0x88);
    col[8 + m] = _mm512_shuffle_i32x4(v, w, 0xdd);
    col[4 + m] = _mm512_shuffle_i32x4(v1, w1, 0x88);
    col[12 + m] = _mm512_shuffle_i32x4(v1, w1, 0xdd);
  }
}

// What a lookup reads of its record (GrayTri or GrayEmissive), one vector per field.
struct Binding16 {
  __m512 uv[6], tpm;
  __m512i slot, info, size;
};

template <int kWS, int kWT>
PALSIM_AVX512 void lookupCore16(const std::int32_t* level_offset, const Binding16& B, __m512 t, __m512 footprint,
                                __m512 inv_cos, __m512 bu, __m512 bv, __m512 bw, GrayLookup* q) {
  const __m512i slot = B.slot, info = B.info, size = B.size;
  const __m512i byte = splatI(0xff), half = splatI(0xffff);
  const __m512i last_level = _mm512_and_si512(info, byte);
  const __m512i ws = _mm512_and_si512(_mm512_srli_epi32(info, 8), byte);
  const __m512i wt = _mm512_and_si512(_mm512_srli_epi32(info, 16), byte);
  const __m512i w0 = _mm512_and_si512(size, half);
  const __m512i h0 = _mm512_and_si512(_mm512_srli_epi32(size, 16), half);
  const __m512 u = reduceCoord16<kWS>(interp(bw, bu, bv, B.uv[0], B.uv[2], B.uv[4]), ws);
  const __m512 v = reduceCoord16<kWT>(interp(bw, bu, bv, B.uv[1], B.uv[3], B.uv[5]), wt);
  const __m512 texels = _mm512_mul_ps(_mm512_mul_ps(_mm512_mul_ps(t, footprint), B.tpm), _mm512_sqrt_ps(inv_cos));
  const __mmask16 positive = _mm512_cmp_ps_mask(texels, _mm512_setzero_ps(), _CMP_GT_OQ);
  const __m512 lod = _mm512_mask_blend_ps(positive, splat(-16.f), log2Positive16(texels));
  const __m512 last = _mm512_cvtepi32_ps(last_level);
  const __m512 capped = _mm512_mask_blend_ps(_mm512_cmp_ps_mask(lod, last, _CMP_LT_OQ), last, lod);
  const __m512 lc = _mm512_maskz_mov_ps(_mm512_cmp_ps_mask(lod, _mm512_setzero_ps(), _CMP_GT_OQ), capped);
  const __m512i l0 = _mm512_cvttps_epi32(lc);
  const __mmask16 blend = _mm512_cmplt_epi32_mask(l0, last_level);
  _mm512_store_ps(q->frac, _mm512_maskz_sub_ps(blend, lc, _mm512_cvtepi32_ps(l0)));
  const __m512i l1 = _mm512_mask_add_epi32(l0, blend, l0, splatI(1));
  taps16<kWS, kWT>(level_offset, slot, l0, w0, h0, u, v, ws, wt, q->taps, q->ax[0], q->ay[0], &q->adjacent[0]);
  taps16<kWS, kWT>(level_offset, slot, l1, w0, h0, u, v, ws, wt, q->taps + 4, q->ax[1], q->ay[1], &q->adjacent[1]);
}

// lookupCore16 with the wrap modes fixed when all `lanes` share them (the usual case: one material
// per packet), per lane otherwise. The other lanes then wrap with those modes too: their indices stay
// inside their texture, and their results are not used.
PALSIM_AVX512 void lookup16(const std::int32_t* level_offset, const Binding16& B, __m512 t, __m512 footprint,
                            __m512 inv_cos, __m512 bu, __m512 bv, __m512 bw, std::uint32_t lanes, GrayLookup* q) {
  const __m512i info = B.info;
  int modes = -1;  // ws | wt << 8 if uniform
  if (lanes != 0) {
    alignas(64) std::int32_t word[kPacketLanes];
    _mm512_store_si512(word, info);
    const std::int32_t wraps = (word[__builtin_ctz(lanes)] >> 8) & 0xffff;
    const __mmask16 same = _mm512_cmpeq_epi32_mask(_mm512_and_si512(_mm512_srli_epi32(info, 8), splatI(0xffff)),
                                                   splatI(wraps));
    if ((~std::uint32_t(same) & lanes) == 0) modes = wraps;
  }
  switch (modes) {
#define PALSIM_LOOKUP_CASE(S, T)                                                                                  \
  case (S) | ((T) << 8):                                                                                          \
    return lookupCore16<S, T>(level_offset, B, t, footprint, inv_cos, bu, bv, bw, q);
    PALSIM_LOOKUP_CASE(0, 0)
    PALSIM_LOOKUP_CASE(1, 1)
    PALSIM_LOOKUP_CASE(2, 2)
#undef PALSIM_LOOKUP_CASE
    default:
      return lookupCore16<-1, -1>(level_offset, B, t, footprint, inv_cos, bu, bv, bw, q);
  }
}

// The trilinear value of a lookup (Y16 units).
PALSIM_AVX512 __m512 lookupValue16(const std::uint16_t* Y, const GrayLookup& q) {
  const __m512 a = value16(Y, q.taps, q.ax[0], q.ay[0], q.adjacent[0]);
  const __m512 b = value16(Y, q.taps + 4, q.ax[1], q.ay[1], q.adjacent[1]);
  const __m512 frac = _mm512_load_ps(q.frac);
  return _mm512_add_ps(_mm512_mul_ps(_mm512_sub_ps(splat(1.f), frac), a), _mm512_mul_ps(frac, b));
}
}  // namespace

__attribute__((target("avx512f"))) void prepareGrayPacketAvx512(const GrayTables& tb, const GrayLights& lt,
                                                                 const RTCRayHit16& rh, const float* footprint_rad,
                                                                 GrayPacketState* st) {
  const GrayTri* tris = tb.tris.data();
  const __m512i geom = _mm512_loadu_si512(rh.hit.geomID);
  const __mmask16 hit = _mm512_cmpneq_epi32_mask(geom, splatI(-1));
  const __m512i first = _mm512_mask_i32gather_epi32(_mm512_setzero_si512(), hit, geom, tb.tri_offset.data(), 4);
  const __m512i tri = _mm512_maskz_add_epi32(hit, first, _mm512_loadu_si512(rh.hit.primID));
  const __mmask16 valid = _mm512_cmpneq_epi32_mask(tri, _mm512_setzero_si512());

  const __m512 dx = _mm512_loadu_ps(rh.ray.dir_x), dy = _mm512_loadu_ps(rh.ray.dir_y),
               dz = _mm512_loadu_ps(rh.ray.dir_z), t = _mm512_loadu_ps(rh.ray.tfar);
  __m512i col[16];
  loadRecords16(tris, tri, col);
#define F(k) _mm512_castsi512_ps(col[k])
  __m512 nx = F(0), ny = F(1), nz = F(2);
  const __m512 c = dot3(nx, ny, nz, dx, dy, dz);
  const __m512 flip = _mm512_mask_blend_ps(_mm512_cmp_ps_mask(c, _mm512_setzero_ps(), _CMP_GT_OQ), splat(1.f),
                                           splat(-1.f));
  nx = _mm512_mul_ps(nx, flip);
  ny = _mm512_mul_ps(ny, flip);
  nz = _mm512_mul_ps(nz, flip);
  const __m512 abs_c = _mm512_castsi512_ps(_mm512_and_si512(_mm512_castps_si512(c), splatI(0x7fffffff)));
  const __m512 cos_i = _mm512_mask_blend_ps(_mm512_cmp_ps_mask(abs_c, splat(0.05f), _CMP_LT_OQ), abs_c, splat(0.05f));
  const __m512 inv_cos = _mm512_div_ps(splat(1.f), cos_i);
  const __m512 px = _mm512_add_ps(_mm512_loadu_ps(rh.ray.org_x), _mm512_mul_ps(t, dx));
  const __m512 py = _mm512_add_ps(_mm512_loadu_ps(rh.ray.org_y), _mm512_mul_ps(t, dy));
  const __m512 pz = _mm512_add_ps(_mm512_loadu_ps(rh.ray.org_z), _mm512_mul_ps(t, dz));
  __m512 irr = splat(lt.ambient);
  for (size_t j = 0; j < lt.point_intensity.size(); ++j) {
    const __m512 tx = _mm512_sub_ps(splat(lt.point_x[j]), px);
    const __m512 ty = _mm512_sub_ps(splat(lt.point_y[j]), py);
    const __m512 tz = _mm512_sub_ps(splat(lt.point_z[j]), pz);
    const __m512 d2 = dot3(tx, ty, tz, tx, ty, tz);
    const __m512 ndl = _mm512_div_ps(dot3(nx, ny, nz, tx, ty, tz), _mm512_sqrt_ps(d2));
    const __mmask16 lit = _mm512_cmp_ps_mask(ndl, _mm512_setzero_ps(), _CMP_GT_OQ);
    irr = _mm512_add_ps(irr, _mm512_maskz_mul_ps(lit, splat(lt.point_intensity[j]), _mm512_div_ps(ndl, d2)));
  }
  for (size_t j = 0; j < lt.dir_irradiance.size(); ++j) {
    const __m512 ndl = dot3(nx, ny, nz, splat(lt.dir_x[j]), splat(lt.dir_y[j]), splat(lt.dir_z[j]));
    const __mmask16 lit = _mm512_cmp_ps_mask(ndl, _mm512_setzero_ps(), _CMP_GT_OQ);
    irr = _mm512_add_ps(irr, _mm512_maskz_mul_ps(lit, splat(lt.dir_irradiance[j]), ndl));
  }

  const __m512 bu = _mm512_loadu_ps(rh.hit.u), bv = _mm512_loadu_ps(rh.hit.v);
  const __m512 bw = _mm512_sub_ps(_mm512_sub_ps(splat(1.f), bu), bv);
  const __m512 footprint = _mm512_loadu_ps(footprint_rad);
  const __m512i info = col[14];
  const __mmask16 general = _mm512_test_epi32_mask(info, splatI(kGrayGeneral));
  const __m512i emissive = col[13];
  const __mmask16 shade = static_cast<__mmask16>(valid & ~general);
  Binding16 base;
  for (int k = 0; k < 6; ++k) base.uv[k] = F(6 + k);
  base.tpm = F(5);
  base.slot = col[12];
  base.info = info;
  base.size = col[15];
  lookup16(tb.level_offset.data(), base, t, footprint, inv_cos, bu, bv, bw, shade, &st->base);
  const __mmask16 emissive_lanes = _mm512_mask_cmpneq_epi32_mask(shade, emissive, _mm512_setzero_si512());
  _mm512_store_ps(st->albedo, F(3));
  _mm512_store_ps(st->emission_factor, F(4));
  _mm512_store_ps(st->irradiance, irr);
  st->general_lanes = std::uint32_t(general);
  st->shade_lanes = std::uint32_t(shade);
  st->emissive_lanes = std::uint32_t(emissive_lanes);
  if (emissive_lanes != 0) {
    const GrayEmissive* em = tb.emissive.data();
    Binding16 e;
    for (int k = 0; k < 6; ++k) e.uv[k] = gatherF<16>(em, emissive, k);
    e.tpm = gatherF<16>(em, emissive, 6);
    e.slot = gatherI<16>(em, emissive, 7);
    e.info = gatherI<16>(em, emissive, 8);
    e.size = gatherI<16>(em, emissive, 9);
    lookup16(tb.level_offset.data(), e, t, footprint, inv_cos, bu, bv, bw, emissive_lanes, &st->emission);
  }
#undef F
}

__attribute__((target("avx512f"))) void finishGrayPacketAvx512(const GrayTables& tb, const GrayPacketState& st,
                                                                float* out) {
  const std::uint16_t* Y = tb.luminance.data();
  const __m512 y = _mm512_mul_ps(lookupValue16(Y, st.base), splat(1.f / 32768.f));
  __m512 L = _mm512_add_ps(_mm512_mul_ps(_mm512_mul_ps(_mm512_load_ps(st.albedo), y), _mm512_load_ps(st.irradiance)),
                           _mm512_load_ps(st.emission_factor));
  const __mmask16 emissive = static_cast<__mmask16>(st.emissive_lanes);
  const __m512 e = emissive ? _mm512_mul_ps(lookupValue16(Y, st.emission), splat(1.f / 32768.f)) : _mm512_setzero_ps();
  L = _mm512_add_ps(L, _mm512_maskz_mov_ps(emissive, e));
  _mm512_storeu_ps(out, _mm512_maskz_mov_ps(static_cast<__mmask16>(st.shade_lanes), L));
}
#pragma GCC diagnostic pop
#endif

bool grayPacketAvx512Available() {
#if defined(PALSIM_HAVE_AVX512_PACKET)
  static const bool available = __builtin_cpu_supports("avx512f");
  return available;
#else
  return false;
#endif
}

#if !defined(PALSIM_HAVE_AVX512_PACKET)
void prepareGrayPacketAvx512(const GrayTables& tb, const GrayLights& lt, const RTCRayHit16& rh,
                             const float* footprint_rad, GrayPacketState* state) {
  prepareGrayPacketScalar(tb, lt, rh, footprint_rad, state);
}
void finishGrayPacketAvx512(const GrayTables& tb, const GrayPacketState& state, float* out) {
  finishGrayPacketScalar(tb, state, out);
}
#endif

void buildGammaTables(double gamma, GammaTables* t) {
  t->gamma = gamma;
  for (int k = 1; k <= 255; ++k) t->thresholds[size_t(k - 1)] = float(255.0 * std::pow((k - 0.5) / 255.0, gamma));
  t->thresholds[255] = std::numeric_limits<float>::infinity();
  t->steps = 0;
  for (std::uint32_t b = 0, code = 0; b < kGammaBins; ++b) {
    const float edge = b == 0 ? 0.f : std::bit_cast<float>((b + kGammaFirstBin) << kGammaBinShift);
    const float next = std::bit_cast<float>((b + 1 + kGammaFirstBin) << kGammaBinShift);
    while (code < 255 && edge >= t->thresholds[code]) ++code;
    t->start_code[b] = std::int32_t(code);
    int inside = 0;
    while (code + inside < 255 && t->thresholds[code + inside] < next) ++inside;
    t->steps = std::max(t->steps, inside);
  }
}

std::uint8_t sensorCode(const SensorModel& S, float s, std::uint32_t pixel, std::uint32_t pair) {
  if (S.shot || S.read) {
    float shot_draw, read_draw;
    FrameNoise::fromKeys(S.key_a, S.key_b).normals(pixel, pair, &shot_draw, &read_draw);
    if (S.shot) s += std::sqrt(std::max(0.f, s) * S.inv_electrons_per_dn) * shot_draw;
    float d = S.gain * s;
    if (S.read) d += S.read_noise * read_draw;
    s = d;
  } else {
    s = S.gain * s;
  }
  const float d = std::clamp(s, 0.f, 255.f);
  if (!S.gamma) return std::uint8_t(d + 0.5f);
  const GammaTables& G = *S.gamma;
  const std::uint32_t bin = std::bit_cast<std::uint32_t>(d) >> kGammaBinShift;
  std::int32_t code = G.start_code[bin > kGammaFirstBin ? bin - kGammaFirstBin : 0];
  for (int k = 0; k < G.steps; ++k) code += d >= G.thresholds[size_t(code)] ? 1 : 0;
  return std::uint8_t(code);
}

void sensorGray16Scalar(const SensorModel& S, const float* acc, const float* vignetting,
                        const std::uint32_t* pixel_index, int n, std::uint8_t* codes) {
  for (int l = 0; l < n; ++l) codes[l] = sensorCode(S, acc[l] * (S.scale * vignetting[l]), pixel_index[l], 0);
}

namespace {
void setRotatedRaysScalar(const float* R, const float* p, const float* o, const float* d, int n, RTCRayHit16* rh,
                          int* valid) {
  for (int l = 0; l < K; ++l) {
    const bool on = l < n;
    const float* a = o + 3 * (on ? l : 0);
    const float* b = d + 3 * (on ? l : 0);
    rh->ray.org_x[l] = (R[0] * a[0] + R[1] * a[1]) + R[2] * a[2] + p[0];
    rh->ray.org_y[l] = (R[3] * a[0] + R[4] * a[1]) + R[5] * a[2] + p[1];
    rh->ray.org_z[l] = (R[6] * a[0] + R[7] * a[1]) + R[8] * a[2] + p[2];
    rh->ray.dir_x[l] = (R[0] * b[0] + R[1] * b[1]) + R[2] * b[2];
    rh->ray.dir_y[l] = (R[3] * b[0] + R[4] * b[1]) + R[5] * b[2];
    rh->ray.dir_z[l] = (R[6] * b[0] + R[7] * b[1]) + R[8] * b[2];
    rh->ray.tfar[l] = std::numeric_limits<float>::infinity();
    rh->hit.geomID[l] = RTC_INVALID_GEOMETRY_ID;
    valid[l] = on ? -1 : 0;
  }
}

#if defined(PALSIM_HAVE_AVX512_PACKET)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
struct DeinterleaveTables {
  alignas(64) std::int32_t index[3][2][16];
};
constexpr DeinterleaveTables makeDeinterleave() {
  DeinterleaveTables t{};
  for (int c = 0; c < 3; ++c)
    for (int j = 0; j < 16; ++j) {
      const int src = 3 * j + c;
      t.index[c][0][j] = src < 32 ? src : 0;
      t.index[c][1][j] = src < 32 ? j : 16 + (src - 32);
    }
  return t;
}
alignas(64) constexpr DeinterleaveTables kDeinterleaveTables = makeDeinterleave();
constexpr const auto& kDeinterleave = kDeinterleaveTables.index;

// 16 packed xyz triples (48 floats) -> x, y, z vectors.
__attribute__((target("avx512f"), always_inline)) inline void deinterleave16(const float* xyz, __m512* x, __m512* y,
                                                                             __m512* z) {
  const __m512 a = _mm512_loadu_ps(xyz), b = _mm512_loadu_ps(xyz + 16), c = _mm512_loadu_ps(xyz + 32);
  // Element i of the 48 floats: i < 16 in a, < 32 in b, else c; x_j = 3j, y_j = 3j + 1, z_j = 3j + 2.
  // Pass 1 picks from (a, b) with indices 0..31, pass 2 from (pass 1, c): j keeps, 16 + k takes c[k].
  const auto& ix_ab = kDeinterleave[0][0];
  const auto& ix_c = kDeinterleave[0][1];
  const auto& iy_ab = kDeinterleave[1][0];
  const auto& iy_c = kDeinterleave[1][1];
  const auto& iz_ab = kDeinterleave[2][0];
  const auto& iz_c = kDeinterleave[2][1];
  *x = _mm512_permutex2var_ps(_mm512_permutex2var_ps(a, _mm512_load_si512(ix_ab), b), _mm512_load_si512(ix_c), c);
  *y = _mm512_permutex2var_ps(_mm512_permutex2var_ps(a, _mm512_load_si512(iy_ab), b), _mm512_load_si512(iy_c), c);
  *z = _mm512_permutex2var_ps(_mm512_permutex2var_ps(a, _mm512_load_si512(iz_ab), b), _mm512_load_si512(iz_c), c);
}

__attribute__((target("avx512f"), always_inline)) inline __m512 row3(const float* r, __m512 x, __m512 y, __m512 z) {
  return _mm512_add_ps(_mm512_add_ps(_mm512_mul_ps(_mm512_set1_ps(r[0]), x), _mm512_mul_ps(_mm512_set1_ps(r[1]), y)),
                       _mm512_mul_ps(_mm512_set1_ps(r[2]), z));
}

__attribute__((target("avx512f"))) void setRotatedRaysAvx512(const float* R, const float* p, const float* o,
                                                              const float* d, RTCRayHit16* rh, int* valid) {
  __m512 x, y, z;
  deinterleave16(o, &x, &y, &z);
  _mm512_storeu_ps(rh->ray.org_x, _mm512_add_ps(row3(R, x, y, z), _mm512_set1_ps(p[0])));
  _mm512_storeu_ps(rh->ray.org_y, _mm512_add_ps(row3(R + 3, x, y, z), _mm512_set1_ps(p[1])));
  _mm512_storeu_ps(rh->ray.org_z, _mm512_add_ps(row3(R + 6, x, y, z), _mm512_set1_ps(p[2])));
  deinterleave16(d, &x, &y, &z);
  _mm512_storeu_ps(rh->ray.dir_x, row3(R, x, y, z));
  _mm512_storeu_ps(rh->ray.dir_y, row3(R + 3, x, y, z));
  _mm512_storeu_ps(rh->ray.dir_z, row3(R + 6, x, y, z));
  _mm512_storeu_ps(rh->ray.tfar, _mm512_set1_ps(std::numeric_limits<float>::infinity()));
  _mm512_storeu_si512(rh->hit.geomID, _mm512_set1_epi32(-1));
  _mm512_storeu_si512(valid, _mm512_set1_epi32(-1));
}

__attribute__((target("avx512f"), always_inline)) inline __m512i hash32x16(__m512i x) {
  x = _mm512_xor_si512(x, _mm512_srli_epi32(x, 16));
  x = _mm512_mullo_epi32(x, _mm512_set1_epi32(std::int32_t(0x7feb352du)));
  x = _mm512_xor_si512(x, _mm512_srli_epi32(x, 15));
  x = _mm512_mullo_epi32(x, _mm512_set1_epi32(std::int32_t(0x846ca68bu)));
  return _mm512_xor_si512(x, _mm512_srli_epi32(x, 16));
}

// k + z acc: one Horner step, as the scalar polynomial evaluates it.
__attribute__((target("avx512f"), always_inline)) inline __m512 horner16(__m512 z, __m512 acc, float k) {
  return _mm512_add_ps(_mm512_set1_ps(k), _mm512_mul_ps(z, acc));
}

// fast_math.h's cosSinTurn, 16 lanes.
__attribute__((target("avx512f"), always_inline)) inline void cosSinTurn16(__m512 u, __m512* c, __m512* s) {
  const __m512 x = _mm512_mul_ps(_mm512_set1_ps(4.f), u);
  const __m512i q = _mm512_cvttps_epi32(x);
  const __m512 a = _mm512_mul_ps(_mm512_sub_ps(x, _mm512_cvtepi32_ps(q)), _mm512_set1_ps(1.57079633f));
  const __m512 a2 = _mm512_mul_ps(a, a);
  __m512 ca = _mm512_set1_ps(2.08767570e-9f);
  ca = horner16(a2, ca, -2.75573192e-7f);
  ca = horner16(a2, ca, 2.48015873e-5f);
  ca = horner16(a2, ca, -1.38888889e-3f);
  ca = horner16(a2, ca, 4.16666667e-2f);
  ca = horner16(a2, ca, -0.5f);
  ca = horner16(a2, ca, 1.f);
  __m512 sa = _mm512_set1_ps(-2.50521084e-8f);
  sa = horner16(a2, sa, 2.75573192e-6f);
  sa = horner16(a2, sa, -1.98412698e-4f);
  sa = horner16(a2, sa, 8.33333333e-3f);
  sa = horner16(a2, sa, -0.166666667f);
  sa = horner16(a2, sa, 1.f);
  sa = _mm512_mul_ps(a, sa);
  const __m512i quadrant = _mm512_and_si512(q, _mm512_set1_epi32(3));
  const __mmask16 q1 = _mm512_cmpeq_epi32_mask(quadrant, _mm512_set1_epi32(1));
  const __mmask16 q2 = _mm512_cmpeq_epi32_mask(quadrant, _mm512_set1_epi32(2));
  const __mmask16 q3 = _mm512_cmpeq_epi32_mask(quadrant, _mm512_set1_epi32(3));
  const __m512i sign = _mm512_set1_epi32(std::int32_t(0x80000000u));  // -x, as the scalar negation
  const __m512 nca = _mm512_castsi512_ps(_mm512_xor_si512(_mm512_castps_si512(ca), sign));
  const __m512 nsa = _mm512_castsi512_ps(_mm512_xor_si512(_mm512_castps_si512(sa), sign));
  *c = _mm512_mask_blend_ps(q3, _mm512_mask_blend_ps(q2, _mm512_mask_blend_ps(q1, ca, nsa), nca), sa);
  *s = _mm512_mask_blend_ps(q3, _mm512_mask_blend_ps(q2, _mm512_mask_blend_ps(q1, sa, ca), nsa), nca);
}

__attribute__((target("avx512f"))) void sensorGray16Avx512(const SensorModel& S, const float* acc,
                                                            const float* vignetting, const std::uint32_t* pixel_index,
                                                            std::uint8_t* codes) {
  __m512 s = _mm512_mul_ps(_mm512_loadu_ps(acc), _mm512_mul_ps(_mm512_set1_ps(S.scale), _mm512_loadu_ps(vignetting)));
  const __m512 zero = _mm512_setzero_ps();
  __m512 shot_draw = zero, read_draw = zero;
  if (S.shot || S.read) {
    const __m512i idx = _mm512_loadu_si512(pixel_index);
    const __m512i h1 = hash32x16(_mm512_xor_si512(_mm512_slli_epi32(idx, 2), _mm512_set1_epi32(std::int32_t(S.key_a))));
    const __m512i h2 = hash32x16(_mm512_xor_si512(h1, _mm512_set1_epi32(std::int32_t(S.key_b))));
    const __m512 u1 = _mm512_mul_ps(_mm512_cvtepi32_ps(_mm512_add_epi32(_mm512_srli_epi32(h1, 8), _mm512_set1_epi32(1))),
                                    _mm512_set1_ps(0x1p-24f));
    const __m512 u2 = _mm512_mul_ps(_mm512_cvtepi32_ps(_mm512_srli_epi32(h2, 8)), _mm512_set1_ps(0x1p-24f));
    const __m512 r = _mm512_sqrt_ps(_mm512_mul_ps(_mm512_set1_ps(-1.38629436f), log2Positive16(u1)));
    __m512 c, sn;
    cosSinTurn16(u2, &c, &sn);
    shot_draw = _mm512_mul_ps(r, c);
    read_draw = _mm512_mul_ps(r, sn);
  }
  if (S.shot) {
    const __m512 positive = _mm512_maskz_mov_ps(_mm512_cmp_ps_mask(zero, s, _CMP_LT_OQ), s);  // max(0, s)
    s = _mm512_add_ps(s, _mm512_mul_ps(_mm512_sqrt_ps(_mm512_mul_ps(positive, _mm512_set1_ps(S.inv_electrons_per_dn))),
                                       shot_draw));
  }
  __m512 d = _mm512_mul_ps(_mm512_set1_ps(S.gain), s);
  if (S.read) d = _mm512_add_ps(d, _mm512_mul_ps(_mm512_set1_ps(S.read_noise), read_draw));
  d = _mm512_mask_blend_ps(_mm512_cmp_ps_mask(d, zero, _CMP_LT_OQ), d, zero);  // clamp to [0, 255]
  d = _mm512_mask_blend_ps(_mm512_cmp_ps_mask(_mm512_set1_ps(255.f), d, _CMP_LT_OQ), d, _mm512_set1_ps(255.f));
  __m512i code;
  if (!S.gamma) {
    code = _mm512_cvttps_epi32(_mm512_add_ps(d, _mm512_set1_ps(0.5f)));
  } else {
    const GammaTables& G = *S.gamma;
    const __m512i bin = _mm512_srli_epi32(_mm512_castps_si512(d), kGammaBinShift);
    const __m512i at = _mm512_max_epi32(_mm512_sub_epi32(bin, _mm512_set1_epi32(std::int32_t(kGammaFirstBin))),
                                        _mm512_setzero_si512());
    code = _mm512_i32gather_epi32(at, G.start_code.data(), 4);
    for (int k = 0; k < G.steps; ++k) {
      const __m512 th = _mm512_i32gather_ps(code, G.thresholds.data(), 4);
      code = _mm512_mask_add_epi32(code, _mm512_cmp_ps_mask(d, th, _CMP_GE_OQ), code, _mm512_set1_epi32(1));
    }
  }
  _mm_storeu_si128(reinterpret_cast<__m128i*>(codes), _mm512_cvtepi32_epi8(code));
}
#pragma GCC diagnostic pop
#endif
}  // namespace

void sensorGray16(const SensorModel& sensor, const float* acc, const float* vignetting,
                  const std::uint32_t* pixel_index, int n, std::uint8_t* codes) {
#if defined(PALSIM_HAVE_AVX512_PACKET)
  if (n == K && grayPacketAvx512Available()) return sensorGray16Avx512(sensor, acc, vignetting, pixel_index, codes);
#endif
  sensorGray16Scalar(sensor, acc, vignetting, pixel_index, n, codes);
}

void setRotatedRays(const float* R, const float* p, const float* o, const float* d, int n, RTCRayHit16* rh,
                    int* valid) {
#if defined(PALSIM_HAVE_AVX512_PACKET)
  if (n == K && grayPacketAvx512Available()) return setRotatedRaysAvx512(R, p, o, d, rh, valid);
#endif
  setRotatedRaysScalar(R, p, o, d, n, rh, valid);
}

void prepareGrayPacket(const GrayTables& tb, const GrayLights& lt, const RTCRayHit16& rh, const float* footprint_rad,
                       GrayPacketState* state) {
  if (grayPacketAvx512Available()) return prepareGrayPacketAvx512(tb, lt, rh, footprint_rad, state);
  prepareGrayPacketScalar(tb, lt, rh, footprint_rad, state);
}

void finishGrayPacket(const GrayTables& tb, const GrayPacketState& state, float* out) {
  if (grayPacketAvx512Available()) return finishGrayPacketAvx512(tb, state, out);
  finishGrayPacketScalar(tb, state, out);
}

void shadeGrayPacket(const GrayTables& tb, const GrayLights& lt, const RTCRayHit16& rh, const float* footprint_rad,
                     float* out, std::uint32_t* general_lanes) {
  GrayPacketState state;
  prepareGrayPacket(tb, lt, rh, footprint_rad, &state);
  finishGrayPacket(tb, state, out);
  *general_lanes = state.general_lanes;
}

}  // namespace palsim::render::detail
