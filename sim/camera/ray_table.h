// The ray table of a lens: for every valid pixel, `spp` stratified sub-pixel samples lifted to
// camera-frame rays by the lens model's unproject, each with the angular footprint the renderer
// filters textures with, plus the pixel-centre ray, the relative illumination (vignetting) and a
// time slot (the row, under a rolling shutter). The renderer (render/) casts these rays without
// knowing the lens; a new lens model needs no change there.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <vector>

#include "sim/camera/camera.h"

namespace palsim::camera {

struct RayTableOptions {
  int spp = 1;                  ///< samples per pixel; 1 = the pixel centre, n^2 = jittered n x n grid
  std::uint64_t seed = 0;       ///< jitter of the sub-pixel samples (fixed per table)
  std::int64_t line_delay_ns = 0;  ///< rolling shutter: row r is exposed r * line_delay_ns after row 0
  /// Relative illumination V(theta) = clamp(1 + k1 theta^2 + k2 theta^4, 0, 1), theta in radians from
  /// the optical axis. 0, 0 = no vignetting.
  double vignetting_k1 = 0, vignetting_k2 = 0;

  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

struct RayTable {
  int width = 0, height = 0, spp = 1;
  // Per valid pixel, in 8x8-tile order (coherent packets):
  std::vector<std::uint32_t> pixel_index;  ///< v * width + u
  std::vector<float> vignetting;
  std::vector<Eigen::Vector3f> center_direction;
  std::vector<std::uint32_t> time_slot;
  // Per sample:
  std::vector<Eigen::Vector3f> origin, direction;
  std::vector<float> footprint_rad;
  std::vector<std::int64_t> slot_time_ns;  ///< one per row under a rolling shutter, else {0}

  size_t pixelCount() const { return pixel_index.size(); }
};

/// Sub-pixel sample positions of pixel (u, v), offsets in [-0.5, 0.5)^2 from its centre.
std::vector<Eigen::Vector2d> subpixelOffsets(int spp, std::uint64_t seed, int u, int v);

RayTable buildRayTable(const Camera& camera, const RayTableOptions& options);

/// The table of (camera, options), built once per process and shared: a sequence renders thousands
/// of frames through the same lens and spp. Keyed by the model, its parameters, image size, band
/// and every option; thread-safe. Tables stay cached until clearRayTableCache().
std::shared_ptr<const RayTable> cachedRayTable(const Camera& camera, const RayTableOptions& options);
void clearRayTableCache();

}  // namespace palsim::camera
