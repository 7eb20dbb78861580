// The rays the renderer casts, as it is handed them. The renderer knows no lens model: whoever
// owns a lens (sim/camera's ray table builder) fills these arrays, and `palsim render` /
// sim/sequence hand a view of them to the renderer. Nothing here is owned; the arrays must outlive
// the render call.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>

namespace palsim::render {

/// Camera-frame rays of one image. `pixel_count` valid pixels, each with `spp` consecutive samples.
/// Pixels not listed are outside the lens's valid region: they get no rays (black, invalid).
struct RayView {
  int width = 0;
  int height = 0;
  int spp = 1;
  std::size_t pixel_count = 0;

  // Per listed pixel:
  const std::uint32_t* pixel_index = nullptr;     ///< v * width + u
  const float* vignetting = nullptr;              ///< relative illumination in [0, 1]
  const Eigen::Vector3f* center_direction = nullptr;  ///< unit ray through the pixel centre (geometry outputs)
  const std::uint32_t* time_slot = nullptr;       ///< index into slot_time_ns (rolling shutter: the row)

  // Per sample (pixel_count * spp):
  const Eigen::Vector3f* origin = nullptr;     ///< camera frame, metres (the lens's entrance point)
  const Eigen::Vector3f* direction = nullptr;  ///< camera frame, unit
  const float* footprint_rad = nullptr;        ///< angular width of the sample (for texture filtering)

  // Time of each slot relative to the frame timestamp, ns (a global shutter has one slot at 0).
  const std::int64_t* slot_time_ns = nullptr;
  std::size_t slot_count = 1;

  std::size_t sampleCount() const { return pixel_count * static_cast<std::size_t>(spp); }
};

}  // namespace palsim::render
