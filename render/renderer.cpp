#include "render/renderer.h"

#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <bit>
#include <chrono>
#include <map>
#include <set>
#include <tuple>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "render/gray_packet.h"
#include "render/noise.h"

namespace palsim::render {

namespace {

constexpr int kPacket = 16;
constexpr float kInf = std::numeric_limits<float>::infinity();

void embreeError(void* /*user*/, RTCError code, const char* message) {
  std::fprintf(stderr, "palsim: embree error %d: %s\n", int(code), message ? message : "");
}

// One owner per Embree handle.
struct DeviceHandle {
  RTCDevice device = nullptr;
  DeviceHandle() {
    device = rtcNewDevice(nullptr);
    if (!device)
      throw std::runtime_error("embree: cannot create a device (error " +
                               std::to_string(int(rtcGetDeviceError(nullptr))) + ")");
    rtcSetDeviceErrorFunction(device, embreeError, nullptr);
  }
  ~DeviceHandle() { rtcReleaseDevice(device); }
  DeviceHandle(const DeviceHandle&) = delete;
  DeviceHandle& operator=(const DeviceHandle&) = delete;
};

struct SceneHandle {
  RTCScene scene = nullptr;
  explicit SceneHandle(RTCDevice device) : scene(rtcNewScene(device)) {}
  ~SceneHandle() {
    if (scene) rtcReleaseScene(scene);
  }
  SceneHandle(const SceneHandle&) = delete;
  SceneHandle& operator=(const SceneHandle&) = delete;
};

// What shading needs of one mesh, precomputed once.
struct MeshData {
  const scenes::Mesh* mesh = nullptr;
  const scenes::Material* material = nullptr;
  int mesh_index = 0;
  std::vector<Eigen::Vector3f> normal;  // per triangle, unit, world frame
  // What a texture lookup on a triangle needs, in one place (one cache line instead of the
  // index -> three UVs chain): its three UVs with KHR_texture_transform applied, and its texel
  // density sqrt(uv area / world area) * sqrt(texture width * height), texels per metre.
  struct TriTexture {
    Eigen::Vector2f uv[3];
    float texels_per_m;
  };
  std::vector<TriTexture> base_tri;      // empty if the material has no base-colour texture
  std::vector<TriTexture> emissive_tri;  // empty if the material has no emissive texture
};

float uvDensity(const std::vector<Eigen::Vector2f>& uv, const Eigen::Matrix3f& T, std::uint32_t a,
                std::uint32_t b, std::uint32_t c, float world_area) {
  const Eigen::Matrix2f L = T.topLeftCorner<2, 2>();
  const Eigen::Vector2f e1 = L * (uv[b] - uv[a]), e2 = L * (uv[c] - uv[a]);
  const float uv_area = 0.5f * std::abs(e1.x() * e2.y() - e1.y() * e2.x());
  return world_area > 0 ? std::sqrt(uv_area / world_area) : 0.f;
}

bool isGrey(const Eigen::Vector3f& c) { return c(0) == c(1) && c(1) == c(2); }

/// Rec. 709 luminance of linear RGB: what gray output records.
float luma(const Eigen::Vector3f& c) { return 0.2126f * c.x() + 0.7152f * c.y() + 0.0722f * c.z(); }

const scenes::Material& defaultMaterial() {
  static const scenes::Material m;
  return m;
}

}  // namespace

void ShadingOptions::validate() const {
  if (!ambient.allFinite() || (ambient.array() < 0).any())
    throw std::invalid_argument("shading.ambient: expected >= 0");
  for (const auto& l : point_lights)
    if (!l.position_world.allFinite() || !l.intensity.allFinite() || (l.intensity.array() < 0).any())
      throw std::invalid_argument("shading.point_lights: expected finite position and intensity >= 0");
  for (const auto& l : directional_lights)
    if (!(l.direction_world.norm() > 0) || !l.irradiance.allFinite() || (l.irradiance.array() < 0).any())
      throw std::invalid_argument(
          "shading.directional_lights: expected a non-zero direction and irradiance >= 0");
}

void SensorOptions::validate() const {
  if (!(exposure >= 0) || !std::isfinite(exposure))
    throw std::invalid_argument("sensor.exposure: expected >= 0");
  if (!(gain > 0) || !std::isfinite(gain)) throw std::invalid_argument("sensor.gain: expected > 0");
  if (!(electrons_per_dn >= 0))
    throw std::invalid_argument("sensor.electrons_per_dn: expected >= 0 (0 = no shot noise)");
  if (!(read_noise_dn >= 0)) throw std::invalid_argument("sensor.read_noise_dn: expected >= 0");
  if (!(gamma > 0) || !std::isfinite(gamma)) throw std::invalid_argument("sensor.gamma: expected > 0");
}

void MotionOptions::validate() const {
  if (exposure_ns < 0) throw std::invalid_argument("motion.exposure_ns: expected >= 0");
  if (blur_samples < 1 || blur_samples > 256)
    throw std::invalid_argument("motion.blur_samples: expected 1..256");
}

void RenderOptions::validate() const {
  shading.validate();
  sensor.validate();
  motion.validate();
}

struct Renderer::Impl {
  const scenes::Scene& scene;
  DeviceHandle device;
  SceneHandle bvh{device.device};
  std::vector<MeshData> meshes;  // by Embree geometry id
  RenderStats stats;
  // Per-frame scratch, sized once.
  std::vector<Eigen::Matrix3f> R_world_cam;
  std::vector<Eigen::Vector3f> p_world_cam;
  std::vector<Eigen::Matrix3f> R_geom;
  std::vector<Eigen::Vector3f> p_geom;
  // The gray packet path (gray_packet.h): its tables, and the frame's lights in its form.
  detail::GrayTables gray_tables;
  bool gray_packets_ok = false;  // false if the tables would overflow the kernel's 32-bit indices
  detail::GrayLights gray_lights;
  detail::GammaTables gamma_tables;  // of the last gamma rendered with

  explicit Impl(const scenes::Scene& s) : scene(s) {
    const auto t0 = std::chrono::steady_clock::now();
    rtcSetSceneFlags(bvh.scene, RTC_SCENE_FLAG_ROBUST);
    rtcSetSceneBuildQuality(bvh.scene, RTC_BUILD_QUALITY_HIGH);
    for (size_t mi = 0; mi < scene.meshes.size(); ++mi) {
      const scenes::Mesh& mesh = scene.meshes[mi];
      const size_t ntri = mesh.triangleCount();
      if (ntri == 0) continue;
      RTCGeometry geom = rtcNewGeometry(device.device, RTC_GEOMETRY_TYPE_TRIANGLE);
      auto* vb = static_cast<float*>(rtcSetNewGeometryBuffer(
          geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), mesh.positions.size()));
      for (size_t i = 0; i < mesh.positions.size(); ++i)
        for (int k = 0; k < 3; ++k) vb[3 * i + k] = mesh.positions[i](k);
      auto* ib = static_cast<std::uint32_t*>(rtcSetNewGeometryBuffer(
          geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(std::uint32_t), ntri));
      std::copy(mesh.indices.begin(), mesh.indices.begin() + 3 * ntri, ib);
      rtcCommitGeometry(geom);
      const unsigned id = rtcAttachGeometry(bvh.scene, geom);
      rtcReleaseGeometry(geom);
      if (meshes.size() <= id) meshes.resize(id + 1);
      MeshData& md = meshes[id];
      md.mesh = &mesh;
      md.mesh_index = int(mi);
      md.material = mesh.material >= 0 && size_t(mesh.material) < scene.materials.size()
                        ? &scene.materials[mesh.material]
                        : &defaultMaterial();
      md.normal.resize(ntri);
      md.base_tri = triTextures(mesh, md.material->base_color);
      md.emissive_tri = triTextures(mesh, md.material->emissive);
      for (size_t t = 0; t < ntri; ++t) {
        const std::uint32_t a = mesh.indices[3 * t], b = mesh.indices[3 * t + 1], c = mesh.indices[3 * t + 2];
        const Eigen::Vector3f n =
            (mesh.positions[b] - mesh.positions[a]).cross(mesh.positions[c] - mesh.positions[a]);
        const float area = 0.5f * n.norm();
        md.normal[t] = area > 0 ? Eigen::Vector3f(n / (2 * area)) : Eigen::Vector3f::UnitZ();
      }
      stats.triangles += ntri;
    }
    // The build runs in a one-thread TBB arena: Embree's maintainers state that its high-quality
    // (spatial-split) builder is not deterministic on several threads (embree issue #20), and
    // byte-identical output is worth ~30 ms once per scene. (A device with "threads=1" would cap
    // TBB for the whole process, tracing included.)
    tbb::task_arena single_thread(1);
    single_thread.execute([&] { rtcCommitScene(bvh.scene); });
    if (rtcGetDeviceError(device.device) != RTC_ERROR_NONE)
      throw std::runtime_error("embree: scene build failed");
    const auto t1 = std::chrono::steady_clock::now();
    stats.bvh_build_ms = std::chrono::duration<double, std::milli>(t1 - t0).count();
    buildGrayTables();
    stats.shading_tables_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t1).count();
  }

  // The gray packet path's tables: one record per triangle (after a dummy that misses read), the
  // luminance pyramids of the textures used as base colour, one after the other.
  void buildGrayTables() {
    detail::GrayTables& g = gray_tables;
    g = detail::GrayTables();
    // One pyramid per (texture, folded colour factor); -1: the packet path cannot sample it.
    std::map<std::tuple<int, float, float, float>, int> slot_of;
    auto slotOf = [&](const std::tuple<int, float, float, float>& key) {
      const auto it = slot_of.find(key);
      if (it != slot_of.end()) return it->second;
      const Eigen::Vector3f f(std::get<1>(key), std::get<2>(key), std::get<3>(key));
      return slot_of[key] = detail::addGrayTexture(scene.textures[std::get<0>(key)], f, &g);
    };
    // Room for every pyramid at once (no reallocation of a few hundred MB while filling it): the
    // same (texture, factor) keys as below.
    auto foldedKey = [&](int ti, const Eigen::Vector3f& f, bool base) {
      const Eigen::Vector3f k = base && isGrey(f) ? Eigen::Vector3f::Ones() : f;
      return std::make_tuple(ti, k.x(), k.y(), k.z());
    };
    std::set<std::tuple<int, float, float, float>> keys;
    for (const MeshData& md : meshes) {
      if (!md.mesh) continue;
      if (!md.base_tri.empty())
        keys.insert(foldedKey(md.material->base_color.texture, md.material->base_color_factor.head<3>(), true));
      if (!md.emissive_tri.empty())
        keys.insert(foldedKey(md.material->emissive.texture, md.material->emissive_factor, false));
    }
    size_t texels = g.luminance.size();
    for (const auto& key : keys) {
      const scenes::Texture& tex = scene.textures[std::get<0>(key)];
      for (int k = 0; k < tex.levelCount(); ++k) texels += size_t(tex.levelWidth(k)) * size_t(tex.levelHeight(k));
    }
    g.luminance.reserve(texels);
    g.tri_offset.assign(meshes.size(), 0);
    size_t total = 1;
    for (const MeshData& md : meshes) total += md.normal.size();
    g.tris.assign(total, detail::GrayTri{});
    size_t next = 1;
    for (size_t id = 0; id < meshes.size(); ++id) {
      const MeshData& md = meshes[id];
      if (!md.mesh) continue;
      g.tri_offset[id] = std::uint32_t(std::min<size_t>(next, 0xffffffffu));
      const scenes::Material& mat = *md.material;
      // Under gray light the luminance is linear in colour: a gray factor scales the texture's
      // pyramid, a coloured one is folded into a pyramid of its own; untextured: Y(factor).
      const Eigen::Vector3f fb = mat.base_color_factor.head<3>(), fe = mat.emissive_factor;
      int slot = 0;
      float albedo = isGrey(fb) ? fb.x() : luma(fb);
      if (!md.base_tri.empty()) {
        slot = slotOf(foldedKey(mat.base_color.texture, fb, true));
        if (!isGrey(fb)) albedo = 1;
      }
      int emissive_slot = 0;
      float emission = isGrey(fe) ? fe.x() : luma(fe);
      if (!md.emissive_tri.empty()) {
        emissive_slot = slotOf(foldedKey(mat.emissive.texture, fe, false));
        emission = 0;
      }
      const bool general = slot < 0 || emissive_slot < 0;
      for (size_t t = 0; t < md.normal.size(); ++t, ++next) {
        detail::GrayTri& r = g.tris[next];
        for (int k = 0; k < 3; ++k) r.n[k] = md.normal[t](k);
        r.albedo = albedo;
        r.emission = emission;
        detail::bindGrayTexture(g, std::max(slot, 0), &r);
        if (general) r.info |= detail::kGrayGeneral;
        if (slot > 0) {
          const MeshData::TriTexture& tt = md.base_tri[t];
          for (int k = 0; k < 3; ++k) {
            r.uv[2 * k] = tt.uv[k].x();
            r.uv[2 * k + 1] = tt.uv[k].y();
          }
          r.texels_per_m = tt.texels_per_m;
        }
        if (emissive_slot > 0) {
          detail::GrayEmissive e;
          const MeshData::TriTexture& tt = md.emissive_tri[t];
          for (int k = 0; k < 3; ++k) {
            e.uv[2 * k] = tt.uv[k].x();
            e.uv[2 * k + 1] = tt.uv[k].y();
          }
          e.texels_per_m = tt.texels_per_m;
          detail::bindGrayTexture(g, emissive_slot, &e);
          r.emissive = std::int32_t(g.emissive.size());
          g.emissive.push_back(e);
        }
      }
    }
    gray_packets_ok = detail::grayTablesFitTheKernel(g);
  }

  // Per-triangle lookup data of a texture reference; empty if the mesh has no such texture.
  std::vector<MeshData::TriTexture> triTextures(const scenes::Mesh& mesh,
                                                const scenes::TextureRef& ref) const {
    const auto& uv = ref.texcoord == 1 ? mesh.uv1 : mesh.uv0;
    if (ref.texture < 0 || uv.size() != mesh.positions.size()) return {};
    const scenes::Texture& tex = scene.textures[ref.texture];
    const float texels = std::sqrt(float(tex.width()) * float(tex.height()));
    std::vector<MeshData::TriTexture> out(mesh.triangleCount());
    for (size_t t = 0; t < out.size(); ++t) {
      const std::uint32_t* abc = mesh.indices.data() + 3 * t;
      const Eigen::Vector3f& p0 = mesh.positions[abc[0]];
      const float area = 0.5f * (mesh.positions[abc[1]] - p0).cross(mesh.positions[abc[2]] - p0).norm();
      for (int k = 0; k < 3; ++k)
        out[t].uv[k] =
            ref.uv_transform.topLeftCorner<2, 2>() * uv[abc[k]] + ref.uv_transform.topRightCorner<2, 1>();
      out[t].texels_per_m = uvDensity(uv, ref.uv_transform, abc[0], abc[1], abc[2], area) * texels;
    }
    return out;
  }

  // Texture coordinate and level of detail of a hit, from the sample's footprint: the cone's width
  // on the surface in texels (stretched by 1 / cos along one axis; the area-preserving isotropic
  // width is sqrt(1 / cos) times the cone's).
  struct TexLookup {
    Eigen::Vector2f uv;
    float lod;
  };
  static TexLookup lookup(const MeshData::TriTexture& tt, float bu, float bv, float footprint_m,
                          float inv_cos) {
    const float texels = footprint_m * tt.texels_per_m * std::sqrt(inv_cos);
    return {(1 - bu - bv) * tt.uv[0] + bu * tt.uv[1] + bv * tt.uv[2], texels > 0 ? std::log2(texels) : -16.f};
  }

  // Radiance (linear RGB) of a hit; `dir` is the world ray direction (unit). The general path: the
  // gray packet path (gray_packet.h) does the same for gray output, 16 hits at a time.
  Eigen::Vector3f shade(RTCScene rtc, unsigned geom_id, unsigned prim_id, float bu, float bv, float t,
                        const Eigen::Vector3f& org, const Eigen::Vector3f& dir, float footprint_rad,
                        const ShadingOptions& sh) const {
    const MeshData& md = meshes[geom_id];
    const scenes::Material& mat = *md.material;
    Eigen::Vector3f n = md.normal[prim_id];
    float cos_i = n.dot(dir);
    if (cos_i > 0) n = -n;  // double-sided: face the viewer
    cos_i = std::max(std::abs(cos_i), 0.05f);
    const float inv_cos = 1.f / cos_i;
    const float footprint_m = t * footprint_rad;
    const Eigen::Vector3f p = org + t * dir;
    Eigen::Vector3f irradiance = sh.ambient;
    const Eigen::Vector3f p_off = p + n * (1e-4f + 1e-5f * t);
    for (const PointLight& l : sh.point_lights) {
      Eigen::Vector3f to = l.position_world - p;
      const float d2 = to.squaredNorm();
      const float d = std::sqrt(d2);
      to /= d;
      const float ndl = n.dot(to);
      if (ndl <= 0) continue;
      if (sh.shadows && occluded(rtc, p_off, to, d * (1 - 1e-4f))) continue;
      irradiance += l.intensity * (ndl / d2);
    }
    for (const DirectionalLight& l : sh.directional_lights) {
      const Eigen::Vector3f to = -l.direction_world.normalized();
      const float ndl = n.dot(to);
      if (ndl <= 0) continue;
      if (sh.shadows && occluded(rtc, p_off, to, kInf)) continue;
      irradiance += l.irradiance * ndl;
    }
    Eigen::Vector4f albedo = mat.base_color_factor;
    if (!md.base_tri.empty()) {
      const TexLookup q = lookup(md.base_tri[prim_id], bu, bv, footprint_m, inv_cos);
      albedo = albedo.cwiseProduct(scene.textures[mat.base_color.texture].sample(q.uv, q.lod));
    }
    Eigen::Vector3f emission = mat.emissive_factor;
    if (!md.emissive_tri.empty()) {
      const TexLookup q = lookup(md.emissive_tri[prim_id], bu, bv, footprint_m, inv_cos);
      emission = emission.cwiseProduct(scene.textures[mat.emissive.texture].sample(q.uv, q.lod).head<3>());
    }
    const Eigen::Vector3f L = albedo.head<3>().cwiseProduct(irradiance) + emission;
    return L;
  }

  static bool occluded(RTCScene rtc, const Eigen::Vector3f& o, const Eigen::Vector3f& d, float tfar) {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRay ray;
    ray.org_x = o.x();
    ray.org_y = o.y();
    ray.org_z = o.z();
    ray.dir_x = d.x();
    ray.dir_y = d.y();
    ray.dir_z = d.z();
    ray.tnear = 0;
    ray.tfar = tfar;
    ray.mask = 0xffffffffu;
    ray.flags = 0;
    ray.time = 0;
    ray.id = 0;
    rtcOccluded1(rtc, &ctx, &ray);
    return ray.tfar < 0;
  }

  void evalPoses(const RayView& rays, const PoseFunction& pose, std::int64_t t_ns,
                 const MotionOptions& motion) {
    const int blur = motion.exposure_ns > 0 ? motion.blur_samples : 1;
    R_world_cam.resize(rays.slot_count * blur);
    p_world_cam.resize(rays.slot_count * blur);
    R_geom.resize(rays.slot_count);
    p_geom.resize(rays.slot_count);
    for (size_t s = 0; s < rays.slot_count; ++s) {
      const std::int64_t ts = t_ns + rays.slot_time_ns[s];
      const Eigen::Isometry3d T = pose(ts);
      R_geom[s] = T.rotation().cast<float>();
      p_geom[s] = T.translation().cast<float>();
      for (int j = 0; j < blur; ++j) {
        // Sub-frame times spread evenly over [ts - E/2, ts + E/2].
        const std::int64_t off =
            blur > 1 ? std::llround(double(motion.exposure_ns) * ((j + 0.5) / blur - 0.5)) : std::int64_t(0);
        const Eigen::Isometry3d Tj = off == 0 ? T : pose(ts + off);
        R_world_cam[s * blur + j] = Tj.rotation().cast<float>();
        p_world_cam[s * blur + j] = Tj.translation().cast<float>();
      }
    }
  }
};

Renderer::Renderer(const scenes::Scene& scene) : impl_(std::make_unique<Impl>(scene)) {}
Renderer::~Renderer() = default;
const RenderStats& Renderer::stats() const { return impl_->stats; }

namespace {

struct alignas(64) Packet {
  RTCRayHit16 rh;
  int valid[kPacket];
  std::uint32_t pixel[kPacket];  // pixel slot inside the chunk
};

// The fields Embree reads but never writes, set once per packet buffer.
void initPacket(Packet& pk) {
  for (int l = 0; l < kPacket; ++l) {
    pk.rh.ray.tnear[l] = 0;
    pk.rh.ray.mask[l] = 0xffffffffu;
    pk.rh.ray.flags[l] = 0;
    pk.rh.ray.time[l] = 0;
    pk.rh.ray.id[l] = l;
    pk.rh.hit.instID[0][l] = RTC_INVALID_GEOMETRY_ID;
  }
}

// One ray of a packet initialized by initPacket.
inline void setRay(Packet& pk, int lane, const Eigen::Vector3f& o, const Eigen::Vector3f& d) {
  pk.rh.ray.org_x[lane] = o.x();
  pk.rh.ray.org_y[lane] = o.y();
  pk.rh.ray.org_z[lane] = o.z();
  pk.rh.ray.dir_x[lane] = d.x();
  pk.rh.ray.dir_y[lane] = d.y();
  pk.rh.ray.dir_z[lane] = d.z();
  pk.rh.ray.tfar[lane] = kInf;
  pk.rh.hit.geomID[lane] = RTC_INVALID_GEOMETRY_ID;
  pk.valid[lane] = -1;
}

inline Eigen::Vector3f rayOrigin(const Packet& pk, int l) {
  return {pk.rh.ray.org_x[l], pk.rh.ray.org_y[l], pk.rh.ray.org_z[l]};
}
inline Eigen::Vector3f rayDirection(const Packet& pk, int l) {
  return {pk.rh.ray.dir_x[l], pk.rh.ray.dir_y[l], pk.rh.ray.dir_z[l]};
}

void clearLanes(Packet& pk, int from) {
  for (int l = from; l < kPacket; ++l) {
    pk.valid[l] = 0;
    pk.rh.hit.geomID[l] = RTC_INVALID_GEOMETRY_ID;
  }
}

}  // namespace

void Renderer::render(const RayView& rays, const PoseFunction& T_world_cam, std::int64_t t_ns,
                      const RenderOptions& options, RenderOutput* out) {
  options.validate();
  Impl& im = *impl_;
  const size_t npx_total = size_t(rays.width) * rays.height;
  const int channels = options.sensor.rgb ? 3 : 1;
  // Buffers are cleared only when the image layout changes: every listed pixel is rewritten each
  // frame, the others stay zero (no per-frame clearing of 1.2 M pixels).
  const bool same_layout = out->width == rays.width && out->height == rays.height &&
                           out->channels == channels && out->layout_key == rays.pixel_index &&
                           out->layout_count == rays.pixel_count &&
                           out->range_m.size() == (options.want_range ? npx_total : 0) &&
                           out->normal_world.size() == (options.want_normals ? npx_total : 0) &&
                           out->mesh_id.size() == (options.want_ids ? npx_total : 0);
  if (!same_layout) {
    out->width = rays.width;
    out->height = rays.height;
    out->channels = channels;
    out->layout_key = rays.pixel_index;
    out->layout_count = rays.pixel_count;
    out->image.assign(npx_total * channels, 0);
    out->valid.assign(npx_total, 0);
    out->range_m.assign(options.want_range ? npx_total : 0, 0.f);
    out->normal_world.assign(options.want_normals ? npx_total : 0, Eigen::Vector3f::Zero());
    out->mesh_id.assign(options.want_ids ? npx_total : 0, RenderOutput::kNoHit);
    out->triangle_id.assign(options.want_ids ? npx_total : 0, RenderOutput::kNoHit);
  }
  im.evalPoses(rays, T_world_cam, t_ns, options.motion);
  const int blur = options.motion.exposure_ns > 0 ? options.motion.blur_samples : 1;
  const int per_pixel = rays.spp * blur;
  const RTCScene rtc = im.bvh.scene;
  const ShadingOptions& sh = options.shading;
  const SensorOptions& sensor = options.sensor;
  const bool reuse_samples_for_geometry = per_pixel == 1;
  const bool want_geometry = options.want_range || options.want_normals || options.want_ids;
  bool gray = !sensor.rgb && isGrey(sh.ambient);
  for (const auto& l : sh.point_lights) gray = gray && isGrey(l.intensity);
  for (const auto& l : sh.directional_lights) gray = gray && isGrey(l.irradiance);
  // Gray output under gray lights without shadows: whole packets are shaded at once.
  const bool packets = gray && !sh.shadows && im.gray_packets_ok;
  if (packets) {
    detail::GrayLights& gl = im.gray_lights;
    gl.ambient = sh.ambient.x();
    gl.point_x.clear(), gl.point_y.clear(), gl.point_z.clear(), gl.point_intensity.clear();
    for (const PointLight& l : sh.point_lights) {
      gl.point_x.push_back(l.position_world.x());
      gl.point_y.push_back(l.position_world.y());
      gl.point_z.push_back(l.position_world.z());
      gl.point_intensity.push_back(l.intensity.x());
    }
    gl.dir_x.clear(), gl.dir_y.clear(), gl.dir_z.clear(), gl.dir_irradiance.clear();
    for (const DirectionalLight& l : sh.directional_lights) {
      const Eigen::Vector3f to = -l.direction_world.normalized();
      gl.dir_x.push_back(to.x());
      gl.dir_y.push_back(to.y());
      gl.dir_z.push_back(to.z());
      gl.dir_irradiance.push_back(l.irradiance.x());
    }
  }
  // The sensor model of this frame (gray_packet.h); the gamma tables are kept while gamma stays.
  if (sensor.gamma != 1.0 && im.gamma_tables.gamma != sensor.gamma) detail::buildGammaTables(sensor.gamma, &im.gamma_tables);
  detail::SensorModel sensor_model;
  sensor_model.scale = float(255.0 * sensor.exposure / per_pixel);
  sensor_model.gain = float(sensor.gain);
  sensor_model.shot = sensor.electrons_per_dn > 0;
  sensor_model.read = sensor.read_noise_dn > 0;
  sensor_model.inv_electrons_per_dn = sensor_model.shot ? float(1.0 / sensor.electrons_per_dn) : 0.f;
  sensor_model.read_noise = float(sensor.read_noise_dn);
  const FrameNoise frame_noise(sensor.seed, t_ns);
  sensor_model.key_a = frame_noise.keyA();
  sensor_model.key_b = frame_noise.keyB();
  sensor_model.gamma = sensor.gamma != 1.0 ? &im.gamma_tables : nullptr;

  // Work in fixed chunks of kChunkPixels pixels (one 8x8 tile): the packets are then the same in
  // every run, whatever ranges the partitioner hands out. That matters: a ray through an edge shared
  // by two triangles may report either one depending on its packet's traversal order, so packets
  // made from scheduling-dependent ranges would change a few pixels from run to run.
  constexpr size_t kChunkPixels = 256;
  const size_t chunks = (rays.pixel_count + kChunkPixels - 1) / kChunkPixels;
  // Packets are shaded one behind: packet k is traced (on the packet path its triangle records are
  // prefetched) while packet k - 1 is shaded, so the record reads find the cache warm. (A deeper
  // pipeline with texel prefetches as well measured no faster.)
  constexpr size_t kSlots = 2;
  struct Slot {
    Packet pk;  // Embree leaves the rays' origins and directions as they were set
    alignas(64) float footprint[kPacket];
    int lanes = 0;
  };
  // One pose for every sample (global shutter, no motion blur): the ray setup is vectorized.
  const bool one_pose = blur == 1 && rays.slot_count == 1;
  std::array<float, 9> R_row;
  std::array<float, 3> p_one;
  for (int i = 0; i < 9; ++i) R_row[i] = im.R_world_cam[0](i / 3, i % 3);
  for (int i = 0; i < 3; ++i) p_one[i] = im.p_world_cam[0](i);
  tbb::parallel_for(
      tbb::blocked_range<size_t>(0, chunks),
      [&](const tbb::blocked_range<size_t>& r) {
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;  // camera rays in 8x8 tiles
        std::array<Eigen::Vector3f, kChunkPixels> acc;  // linear RGB per pixel (general path)
        std::array<float, kChunkPixels> acc_gray;        // linear gray per pixel (packet path)
        std::array<Slot, kSlots> slots;
        for (Slot& sl : slots) initPacket(sl.pk);
        for (size_t chunk = r.begin(); chunk < r.end(); ++chunk) {
          const size_t p0 = chunk * kChunkPixels;
          const size_t np = std::min(kChunkPixels, rays.pixel_count - p0);
          if (packets)
            acc_gray.fill(0.f);
          else
            for (size_t i = 0; i < np; ++i) acc[i].setZero();
          auto writeGeometry = [&](size_t pix, const Packet& g, int lane, const Eigen::Vector3f& dir) {
            const std::uint32_t idx = rays.pixel_index[pix];
            if (g.rh.hit.geomID[lane] == RTC_INVALID_GEOMETRY_ID) {
              if (options.want_range) out->range_m[idx] = 0.f;
              if (options.want_normals) out->normal_world[idx].setZero();
              if (options.want_ids) out->mesh_id[idx] = out->triangle_id[idx] = RenderOutput::kNoHit;
              return;
            }
            if (options.want_range) out->range_m[idx] = g.rh.ray.tfar[lane];
            const MeshData& md = im.meshes[g.rh.hit.geomID[lane]];
            if (options.want_normals) {
              Eigen::Vector3f n = md.normal[g.rh.hit.primID[lane]];
              out->normal_world[idx] = n.dot(dir) > 0 ? Eigen::Vector3f(-n) : n;
            }
            if (options.want_ids) {
              out->mesh_id[idx] = std::uint32_t(md.mesh_index);
              out->triangle_id[idx] = g.rh.hit.primID[lane];
            }
          };
          auto shadeLane = [&](const Slot& sl, int l) {
            const Packet& pk = sl.pk;
            return im.shade(rtc, pk.rh.hit.geomID[l], pk.rh.hit.primID[l], pk.rh.hit.u[l], pk.rh.hit.v[l],
                            pk.rh.ray.tfar[l], rayOrigin(pk, l), rayDirection(pk, l), sl.footprint[l], sh);
          };
          auto trace = [&](Slot& sl) {
            clearLanes(sl.pk, sl.lanes);
            rtcIntersect16(sl.pk.valid, rtc, &ctx, &sl.pk.rh);
            if (packets) detail::prefetchGrayRecords(im.gray_tables, sl.pk.rh);
          };
          auto shadePacket = [&](const Slot& sl) {
            const Packet& pk = sl.pk;
            if (packets) {
              alignas(64) float radiance[kPacket];
              std::uint32_t general_lanes = 0;
              detail::shadeGrayPacket(im.gray_tables, im.gray_lights, pk.rh, sl.footprint, radiance, &general_lanes);
              for (int l = 0; l < sl.lanes; ++l) acc_gray[pk.pixel[l]] += radiance[l];
              for (std::uint32_t g = general_lanes; g != 0; g &= g - 1) {  // materials left to
                const int l = __builtin_ctz(g);                                       // the general path
                if (l < sl.lanes) acc_gray[pk.pixel[l]] += luma(shadeLane(sl, l));
              }
            }
            for (int l = 0; l < sl.lanes; ++l) {
              if (!packets && pk.rh.hit.geomID[l] != RTC_INVALID_GEOMETRY_ID) acc[pk.pixel[l]] += shadeLane(sl, l);
              if (reuse_samples_for_geometry && want_geometry)
                writeGeometry(p0 + pk.pixel[l], pk, l, rayDirection(pk, l));
            }
          };
          // Radiance samples, (pixel, sample, blur) in order, filled into packets of 16 lanes.
          size_t filled = 0;  // packets traced so far in this chunk
          auto submit = [&] {
            trace(slots[filled % kSlots]);
            if (filled >= 1) shadePacket(slots[(filled - 1) % kSlots]);
            ++filled;
          };
          Slot* cur = &slots[0];
          cur->lanes = 0;
          if (one_pose) {  // global shutter, no blur: 16 consecutive samples per packet, one rotation
            const size_t s0 = p0 * size_t(rays.spp), s1 = (p0 + np) * size_t(rays.spp);
            std::uint32_t pixel_in_chunk = 0;
            int sample_in_pixel = 0;
            for (size_t sample = s0; sample < s1; sample += kPacket) {
              const int n = int(std::min<size_t>(kPacket, s1 - sample));
              detail::setRotatedRays(R_row.data(), p_one.data(), rays.origin[sample].data(),
                                     rays.direction[sample].data(), n, &cur->pk.rh, cur->pk.valid);
              std::memcpy(cur->footprint, rays.footprint_rad + sample, size_t(n) * sizeof(float));
              for (int l = 0; l < n; ++l) {  // pixel in the chunk, without a division per lane
                cur->pk.pixel[l] = pixel_in_chunk;
                if (++sample_in_pixel == rays.spp) sample_in_pixel = 0, ++pixel_in_chunk;
              }
              cur->lanes = n;
              submit();
              cur = &slots[filled % kSlots];
              cur->lanes = 0;
            }
          } else {
            for (size_t i = 0; i < np; ++i) {
              const size_t pix = p0 + i;
              const size_t pose0 = size_t(rays.time_slot[pix]) * blur;
              for (int si = 0; si < rays.spp; ++si) {
                const size_t sample = pix * rays.spp + si;
                for (int bj = 0; bj < blur; ++bj) {
                  const Eigen::Matrix3f& R = im.R_world_cam[pose0 + bj];
                  const int l = cur->lanes;
                  setRay(cur->pk, l, R * rays.origin[sample] + im.p_world_cam[pose0 + bj], R * rays.direction[sample]);
                  cur->pk.pixel[l] = std::uint32_t(i);
                  cur->footprint[l] = rays.footprint_rad[sample];
                  if (++cur->lanes == kPacket) {
                    submit();
                    cur = &slots[filled % kSlots];
                    cur->lanes = 0;
                  }
                }
              }
            }
          }
          if (cur->lanes > 0) submit();
          if (filled >= 1) shadePacket(slots[(filled - 1) % kSlots]);  // the last one
          Packet& pk = slots[0].pk;
          // Geometry along the pixel-centre rays at each row's time.
          if (!reuse_samples_for_geometry && want_geometry) {
            for (size_t q0 = 0; q0 < np; q0 += kPacket) {
              const int glanes = int(std::min<size_t>(kPacket, np - q0));
              Eigen::Vector3f gdirs[kPacket];
              for (int l = 0; l < glanes; ++l) {
                const size_t pix = p0 + q0 + l;
                const size_t slot = rays.time_slot[pix];
                gdirs[l] = im.R_geom[slot] * rays.center_direction[pix];
                const Eigen::Vector3f o = im.R_geom[slot] * rays.origin[pix * rays.spp] + im.p_geom[slot];
                setRay(pk, l, o, gdirs[l]);
              }
              clearLanes(pk, glanes);
              rtcIntersect16(pk.valid, rtc, &ctx, &pk.rh);
              for (int l = 0; l < glanes; ++l) writeGeometry(p0 + q0 + l, pk, l, gdirs[l]);
            }
          }
          // Sensor.
          if (!same_layout)
            for (size_t i = 0; i < np; ++i) out->valid[rays.pixel_index[p0 + i]] = 1;
          if (packets) {  // gray: 16 pixels at a time
            for (size_t i = 0; i < np; i += kPacket) {
              const int n = int(std::min<size_t>(kPacket, np - i));
              alignas(16) std::uint8_t codes[kPacket];
              detail::sensorGray16(sensor_model, acc_gray.data() + i, rays.vignetting + p0 + i,
                                   rays.pixel_index + p0 + i, n, codes);
              for (int l = 0; l < n; ++l) out->image[rays.pixel_index[p0 + i + l]] = codes[l];
            }
            continue;
          }
          const float scale = sensor_model.scale;
          for (size_t i = 0; i < np; ++i) {
            const size_t pix = p0 + i;
            const std::uint32_t idx = rays.pixel_index[pix];
            std::uint8_t* code = &out->image[size_t(idx) * channels];
            if (channels == 1) {
              code[0] = detail::sensorCode(sensor_model, luma(acc[i] * (scale * rays.vignetting[pix])), idx, 0);
            } else {  // channel c draws its noise from the pixel's normal pair c
              const Eigen::Vector3f L = acc[i] * (scale * rays.vignetting[pix]);
              for (int c = 0; c < 3; ++c) code[c] = detail::sensorCode(sensor_model, L(c), idx, std::uint32_t(c));
            }
          }
        }
      });
}

std::size_t Renderer::traceOnly(const RayView& rays, const Eigen::Isometry3d& T_world_cam) {
  const Eigen::Matrix3f R = T_world_cam.rotation().cast<float>();
  const Eigen::Vector3f p = T_world_cam.translation().cast<float>();
  const RTCScene rtc = impl_->bvh.scene;
  const size_t n = rays.sampleCount();
  std::atomic<std::size_t> hits{0};
  tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 1024), [&](const tbb::blocked_range<size_t>& r) {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    Packet pk;
    initPacket(pk);
    std::size_t local = 0;
    for (size_t k0 = r.begin(); k0 < r.end(); k0 += kPacket) {
      const int lanes = int(std::min<size_t>(kPacket, r.end() - k0));
      for (int l = 0; l < lanes; ++l) setRay(pk, l, R * rays.origin[k0 + l] + p, R * rays.direction[k0 + l]);
      clearLanes(pk, lanes);
      rtcIntersect16(pk.valid, rtc, &ctx, &pk.rh);
      for (int l = 0; l < lanes; ++l) local += pk.rh.hit.geomID[l] != RTC_INVALID_GEOMETRY_ID;
    }
    hits += local;
  });
  return hits;
}

}  // namespace palsim::render
