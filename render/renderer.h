// The Embree ray caster. It builds a static BVH of a scene once, then renders frames: it casts the
// rays of a RayView (camera frame) placed in the world by a pose *function* of time, shades the hits
// (albedo x (ambient + Lambert lights, optional hard shadows) + emission, mip-mapped textures whose
// level follows each sample's footprint) and applies a sensor model (exposure, gain, vignetting,
// shot and read noise, optional gamma, 8-bit quantization).
//
// Time: the frame timestamp t_ns is the middle of the exposure of row 0. A sample of time slot s is
// exposed at t_ns + slot_time_ns[s] (+ the motion-blur offsets spread evenly over the exposure
// time). Geometry outputs (range, normal, ids) are taken along the pixel-centre ray at
// t_ns + slot_time_ns[s], which is the time the ground truth is written for.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "render/ray_view.h"
#include "scenes/scene.h"

namespace palsim::render {

struct PointLight {
  Eigen::Vector3f position_world = Eigen::Vector3f(0, 0, 2.5);
  Eigen::Vector3f intensity = Eigen::Vector3f::Constant(1.5f);  ///< irradiance = intensity cos / d^2
};

struct DirectionalLight {
  Eigen::Vector3f direction_world = Eigen::Vector3f(0, 0, -1);  ///< direction the light travels
  Eigen::Vector3f irradiance = Eigen::Vector3f::Constant(0.5f);
};

struct ShadingOptions {
  Eigen::Vector3f ambient = Eigen::Vector3f::Constant(0.35f);  ///< irradiance from everywhere
  std::vector<PointLight> point_lights = {PointLight{}};
  std::vector<DirectionalLight> directional_lights;
  bool shadows = false;  ///< hard shadows of the lights (one occlusion ray per light and sample)
  void validate() const;
};

/// Sensor after shading. Per pixel and channel, with L the mean linear radiance of its samples:
///   s = 255 exposure V L                     (signal, DN at unit gain)
///   s += N(0, s / electrons_per_dn)          (shot noise, if electrons_per_dn > 0)
///   d = gain s + N(0, read_noise_dn)         (read noise after the gain)
///   d = 255 (d / 255)^(1 / gamma)            (if gamma != 1), then rounded and clamped to 0..255.
/// The noise is seeded by (seed, frame timestamp, pixel), so frames are reproducible.
struct SensorOptions {
  double exposure = 1.0;
  double gain = 1.0;
  double electrons_per_dn = 0;  ///< 0 = no shot noise
  double read_noise_dn = 0;     ///< 0 = no read noise
  double gamma = 1.0;
  bool rgb = false;  ///< 3 channels (RGB); otherwise gray (Rec. 709 luma of the linear RGB)
  std::uint64_t seed = 0;
  void validate() const;
};

struct MotionOptions {
  std::int64_t exposure_ns = 0;  ///< motion blur over this time (0 = none)
  int blur_samples = 1;          ///< sub-frame poses averaged when exposure_ns > 0
  void validate() const;
};

struct RenderOptions {
  ShadingOptions shading;
  SensorOptions sensor;
  MotionOptions motion;
  bool want_range = true;     ///< fill RenderOutput::range_m (at spp > 1 or with motion blur this
                              ///< costs one more ray per pixel, along the pixel centre)
  bool want_normals = false;  ///< also fill RenderOutput::normal_world
  bool want_ids = false;      ///< also fill RenderOutput::mesh_id / triangle_id
  void validate() const;
};

/// Camera pose in the world at an absolute time, T_world_cam.
using PoseFunction = std::function<Eigen::Isometry3d(std::int64_t t_ns)>;

struct RenderOutput {
  int width = 0, height = 0, channels = 1;
  std::vector<std::uint8_t> image;       ///< row-major, channels interleaved
  std::vector<std::uint8_t> valid;       ///< 1 where the pixel has rays (the lens's valid region)
  std::vector<float> range_m;            ///< along the pixel-centre ray; 0 = no hit or invalid
                                         ///< (empty unless RenderOptions::want_range)
  std::vector<Eigen::Vector3f> normal_world;  ///< geometric normal facing the camera; 0 if none
  std::vector<std::uint32_t> mesh_id, triangle_id;  ///< kNoHit where none
  static constexpr std::uint32_t kNoHit = 0xffffffffu;
  // The ray layout these buffers were last cleared for (see Renderer::render).
  const void* layout_key = nullptr;
  std::size_t layout_count = 0;
};

struct RenderStats {
  double bvh_build_ms = 0;       ///< Embree geometry and BVH (and the per-mesh shading data)
  double shading_tables_ms = 0;  ///< the gray packet path's triangle records and luminance pyramids
  std::size_t triangles = 0;
};

class Renderer {
 public:
  /// Builds the BVH (Embree, static scene, high quality). The scene must outlive the renderer.
  explicit Renderer(const scenes::Scene& scene);
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  const RenderStats& stats() const;

  /// Renders one frame into `out` (its buffers are reused across calls: no per-frame allocation
  /// once sized).
  void render(const RayView& rays, const PoseFunction& T_world_cam, std::int64_t t_ns, const RenderOptions& options,
              RenderOutput* out);

  /// Bare tracing of the same rays (closest hit only, no shading, no sensor) at one pose: the
  /// benchmark's reference. Returns the number of hits.
  std::size_t traceOnly(const RayView& rays, const Eigen::Isometry3d& T_world_cam);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace palsim::render
