// The renderer's hot path for gray output under gray lights (the default): shading of a whole
// 16-ray packet at once, lane by lane in plain loops that the compiler turns into SIMD code (AVX2 or
// AVX-512 clones picked at run time, see gray_packet.cpp). Internal to render/.
//
// Everything a hit needs is laid out for gathers: one 64-byte record per triangle (normal, gray
// material factors, transformed UVs, texel density, texture slot), one record per texture and per
// mip level, and a single array holding the luminance pyramids of all textures as 16-bit fixed point.
//
// Luminance fixed point: Y16 = round(Y * 2^15) of the linear Rec. 709 luminance Y in [0, 1] of each
// (sRGB8) texel, so that 1.0 is exact and the decoding is an exact power-of-two scale. The step is
// 2^-15 = 3.1e-5, 1/128 of one output DN at unit exposure: invisible after 8-bit quantization.
#pragma once

#include <embree3/rtcore.h>

#include <Eigen/Core>
#include <array>
#include <bit>

#include <cstdint>
#include <vector>

#include "common/huge_page_allocator.h"
#include "scenes/scene.h"

namespace palsim::render::detail {

constexpr int kPacketLanes = 16;

constexpr int kMaxGrayLevels = 16;  ///< mip levels a texture may have on the packet path (32768^2)

/// One triangle, as the gray packet path reads it: one cache line, texture facts included, so that
/// the kernel reads nothing else before the texels but two level offsets.
struct alignas(64) GrayTri {
  float n[3] = {0, 0, 1};      ///< unit geometric normal, world frame
  float albedo = 1;            ///< gray base colour factor
  float emission = 0;          ///< gray emissive factor (added after lighting)
  float texels_per_m = 0;      ///< level-0 texel density on the surface (0: untextured)
  float uv[6] = {0, 0, 0, 0, 0, 0};  ///< UVs of the three corners, texture transform applied
  std::int32_t texture = 0;    ///< slot (0: none, a 1x1 white texture); see bindGrayTexture
  std::int32_t emissive = 0;   ///< index into GrayTables::emissive (0: no emissive texture)
  std::int32_t info = 0;       ///< the slot's last level | wrap_s << 8 | wrap_t << 16 (0 repeat,
                               ///< 1 clamp to edge, 2 mirrored repeat) | kGrayGeneral
  std::int32_t size = 1 | (1 << 16);  ///< the slot's level-0 width | height << 16
};
static_assert(sizeof(GrayTri) == 64, "one cache line per triangle");

/// GrayTri::info bit: this triangle's material needs the general shading path.
constexpr std::int32_t kGrayGeneral = 1 << 24;

/// The emissive texture of a triangle (its second lookup), laid out as the texture part of GrayTri.
struct alignas(64) GrayEmissive {
  float uv[6] = {0, 0, 0, 0, 0, 0};
  float texels_per_m = 0;
  std::int32_t texture = 0, info = 0, size = 1 | (1 << 16);
  std::int32_t pad[6] = {0, 0, 0, 0, 0, 0};
};
static_assert(sizeof(GrayEmissive) == 64, "one cache line per record");

/// Built once per scene by the renderer; read-only while rendering. Level k of a slot has
/// max(1, w >> k) x max(1, h >> k) texels (scenes::Texture's mip chain) starting at
/// luminance[level_offset[slot * kMaxGrayLevels + k]].
struct GrayTables {
  GrayTables();  ///< the dummy triangle, the white texture and the padding word only
  std::vector<std::uint32_t> tri_offset;  ///< per Embree geometry id: index of its first GrayTri
  HugePageVector<GrayTri> tris;           ///< [0] is a dummy that misses read (huge pages: read at random)
  std::vector<GrayEmissive> emissive;     ///< [0] is a dummy
  std::vector<std::int32_t> slot_info, slot_size;  ///< per slot: GrayTri::info and ::size
  std::vector<std::int32_t> level_offset;         ///< kMaxGrayLevels per slot
  HugePageVector<std::uint16_t> luminance;  ///< Y16 of every level of every texture, row-major, then
                                            ///< one padding word (texels are read as 32-bit words)
};

/// Sets a record's texture slot and the slot's facts (GrayTri::info and ::size; kGrayGeneral kept).
void bindGrayTexture(const GrayTables& tables, int slot, GrayTri* tri);
void bindGrayTexture(const GrayTables& tables, int slot, GrayEmissive* emissive);

/// Adds the luminance pyramid of factor (x) texture, Y(f_r r, f_g g, f_b b) per texel (a colour
/// factor folds into the pyramid: under gray light the luminance is linear in the colour); returns
/// its slot, or -1 if the packet path cannot sample it (nearest filtering or nearest mip selection,
/// more than kMaxGrayLevels levels, a factor outside [0, 1]: those materials take the general path).
int addGrayTexture(const scenes::Texture& texture, const Eigen::Vector3f& factor, GrayTables* tables);

/// False if the tables are too large for the kernel's 32-bit indices (then the renderer uses the
/// general path for everything).
bool grayTablesFitTheKernel(const GrayTables& tables);

/// Lights in the packet path's form (gray intensities; directions towards the light, unit).
struct GrayLights {
  float ambient = 0;
  std::vector<float> point_x, point_y, point_z, point_intensity;
  std::vector<float> dir_x, dir_y, dir_z, dir_irradiance;
};

/// Linear luminance of factor (x) a mip level's sRGB8 texels as Y16 (see the top of the file).
void appendLuminance16(const std::vector<std::uint8_t>& rgba, const Eigen::Vector3f& factor,
                       HugePageVector<std::uint16_t>* out);

/// A packet between the two halves of its shading (prepare: everything up to the texel indices;
/// finish: the texel reads and the radiance).
struct alignas(64) GrayLookup {  ///< one trilinear texture lookup of 16 lanes, all but the texels
  std::int32_t taps[8][kPacketLanes];  ///< texel indices: 4 of the finer level, 4 of the coarser
  float ax[2][kPacketLanes], ay[2][kPacketLanes];  ///< bilinear weights of the two levels
  float frac[kPacketLanes];                        ///< weight of the coarser level
  std::uint32_t adjacent[2] = {0, 0};  ///< per level: lanes whose right-hand texels follow the left
                                       ///< ones in memory (one 32-bit read gets both; AVX-512 only)
};
struct alignas(64) GrayPacketState {
  GrayLookup base;      ///< the base-colour texture
  GrayLookup emission;  ///< the emissive texture (only for emissive_lanes)
  float albedo[kPacketLanes], irradiance[kPacketLanes], emission_factor[kPacketLanes];
  std::uint32_t shade_lanes = 0;     ///< lanes whose radiance the second half computes
  std::uint32_t emissive_lanes = 0;  ///< shade lanes that add an emissive texture
  std::uint32_t general_lanes = 0;   ///< hit lanes left to the general path
};

/// First half: triangle records, lighting, level of detail, texel indices.
void prepareGrayPacket(const GrayTables& tables, const GrayLights& lights, const RTCRayHit16& rh,
                       const float* footprint_rad, GrayPacketState* state);
/// Second half: out[l] = radiance of lane l (0 for misses and general lanes).
void finishGrayPacket(const GrayTables& tables, const GrayPacketState& state, float* out);
/// Asks for the cache lines of the triangle records a traced packet hit (before prepareGrayPacket).
void prefetchGrayRecords(const GrayTables& tables, const RTCRayHit16& rh);

/// Radiance (gray, linear) of the 16 lanes of a traced packet: out[l] = 0 for a miss. `footprint_rad`
/// holds each lane's sample footprint. Lanes that hit a kGrayGeneral triangle get out[l] = 0 and
/// their bit in *general_lanes; the caller shades those with the general path.
/// Both halves at once. Runs the AVX-512 kernel if this CPU has AVX-512F, the portable one otherwise.
void shadeGrayPacket(const GrayTables& tables, const GrayLights& lights, const RTCRayHit16& rh,
                     const float* footprint_rad, float* out, std::uint32_t* general_lanes);

// The two kernels, for the tests that check they agree bit for bit. The AVX-512 one may be called
// only if grayPacketAvx512Available() (in a build without it, it runs the portable one).
void prepareGrayPacketScalar(const GrayTables& tables, const GrayLights& lights, const RTCRayHit16& rh,
                             const float* footprint_rad, GrayPacketState* state);
void finishGrayPacketScalar(const GrayTables& tables, const GrayPacketState& state, float* out);
void prepareGrayPacketAvx512(const GrayTables& tables, const GrayLights& lights, const RTCRayHit16& rh,
                             const float* footprint_rad, GrayPacketState* state);
void finishGrayPacketAvx512(const GrayTables& tables, const GrayPacketState& state, float* out);
bool grayPacketAvx512Available();

/// 8-bit encoding with gamma: code = round(255 (d / 255)^(1 / gamma)) for d in [0, 255], found
/// exactly as the number of code thresholds 255 ((k - 0.5) / 255)^gamma at or below d. A table gives
/// the code at the start of d's bin, then the thresholds inside the bin are stepped over, a fixed
/// number of steps without branches. The bins are logarithmic (d's float bits >> kGammaBinShift,
/// 1/256 of an octave each; below 2^-14 all in bin 0), so that a bin holds at most about
/// 255/256/gamma codes: for gamma >= 1, one step.
constexpr int kGammaBinShift = 15;
constexpr std::uint32_t kGammaFirstBin = std::bit_cast<std::uint32_t>(0x1p-14f) >> kGammaBinShift;
constexpr std::uint32_t kGammaBins = (std::bit_cast<std::uint32_t>(256.f) >> kGammaBinShift) - kGammaFirstBin + 1;
struct GammaTables {
  double gamma = 0;                                  ///< what the tables were built for (0: none yet)
  std::array<float, 256> thresholds{};               ///< the last one +inf
  std::array<std::int32_t, kGammaBins> start_code{};  ///< code at the start of each bin
  int steps = 0;                                     ///< thresholds a bin can hold
};
void buildGammaTables(double gamma, GammaTables* tables);

/// The sensor model after shading (renderer.h, SensorOptions) of one frame.
struct SensorModel {
  float scale = 1;  ///< 255 exposure / samples per pixel
  float gain = 1, read_noise = 0, inv_electrons_per_dn = 0;
  bool shot = false, read = false;       ///< noise terms on
  std::uint32_t key_a = 0, key_b = 0;    ///< the frame's noise key (render::FrameNoise)
  const GammaTables* gamma = nullptr;    ///< nullptr: gamma 1, code = round(d)
};

/// 8-bit code of one channel value s (DN at unit gain) of pixel `pixel`: shot and read noise from
/// its normal pair `pair` (render::FrameNoise), gain, clamp to [0, 255], encoding.
std::uint8_t sensorCode(const SensorModel& sensor, float s, std::uint32_t pixel, std::uint32_t pair);

/// sensorCode of n <= 16 gray pixels, s = acc[l] x (scale x vignetting[l]), pair 0. The AVX-512 and
/// portable versions give the same bits.
void sensorGray16(const SensorModel& sensor, const float* acc, const float* vignetting,
                  const std::uint32_t* pixel_index, int n, std::uint8_t* codes);
void sensorGray16Scalar(const SensorModel& sensor, const float* acc, const float* vignetting,
                        const std::uint32_t* pixel_index, int n, std::uint8_t* codes);

/// Ray setup of a packet for n <= 16 consecutive samples seen from one pose: origins R o_i + p and
/// directions R d_i into rh (tfar = inf, no hit), valid[l] = -1 for l < n and 0 above. Each output
/// is (R(k,0) a_x + R(k,1) a_y) + R(k,2) a_z (+ p_k), the same bits in the AVX-512 and portable
/// versions. The fields Embree never writes (tnear, mask, flags, time, id, instID) are left as set.
void setRotatedRays(const float* R_rowmajor, const float* p, const float* origin_xyz, const float* direction_xyz,
                    int n, RTCRayHit16* rh, int* valid);

}  // namespace palsim::render::detail
