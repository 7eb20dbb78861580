// Where lens and renderer meet: a render::RayView over a camera::RayTable (no copy).
#pragma once

#include "render/ray_view.h"
#include "sim/camera/ray_table.h"

namespace palsim::sequence {

/// The view borrows the table's arrays: keep the table alive while rendering.
inline render::RayView viewOf(const camera::RayTable& t) {
  render::RayView v;
  v.width = t.width;
  v.height = t.height;
  v.spp = t.spp;
  v.pixel_count = t.pixelCount();
  v.pixel_index = t.pixel_index.data();
  v.vignetting = t.vignetting.data();
  v.center_direction = t.center_direction.data();
  v.time_slot = t.time_slot.data();
  v.origin = t.origin.data();
  v.direction = t.direction.data();
  v.footprint_rad = t.footprint_rad.data();
  v.slot_time_ns = t.slot_time_ns.data();
  v.slot_count = t.slot_time_ns.size();
  return v;
}

}  // namespace palsim::sequence
