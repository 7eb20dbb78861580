// The built-in scene "palvio_room": an indoor room like the PALVIO capture area (8 m x 10 m x 3 m)
// with furniture along the walls, posters and ceiling lamps, and high-frequency procedural textures
// on every surface, so that a PAL camera flying through it finds corners (KLT/Shi-Tomasi) everywhere
// it looks: floor, lower walls and furniture on its negative plane, upper walls and ceiling above.
//
// World frame (z up, metres): floor z = 0, ceiling z = 3, walls at x = +-4 and y = +-5. The central
// area |x| < 3, |y| < 4 is free above 0.95 m; every object taller than that stands within 0.5 m of a
// wall, so trajectories at 1.0-1.8 m height that keep >= 0.5 m from the walls do not hit anything.
//
// The generator builds a real glTF model and turns it into a Scene through the same code path as a
// file (sceneFromModel), so makePalvioRoom() and loadGltf() of writePalvioRoom()'s output agree.
// Everything is a function of RoomOptions: the same options give the identical Scene and
// byte-identical files.
#pragma once

#include <cstdint>
#include <string>

#include "scenes/scene.h"

namespace palsim::scenes {

struct RoomOptions {
  std::uint64_t seed = 1;   ///< all randomness (layout jitter, clutter, every texture) comes from this
  int texture_size = 2048;  ///< largest texture edge in texels, in [16, 16384]; the 10 m walls and the
                            ///< floor get texture_size / 10 texels per metre (2048 -> 4.9 mm/texel)
  double detail = 1.0;      ///< scales tessellation and clutter, in (0, 16]; 1.0 gives about 100k triangles
  /// Throws std::invalid_argument naming the field ("RoomOptions.texture_size ...") when out of range.
  void validate() const;
};

/// The room in memory (name "builtin:palvio_room"). Throws std::invalid_argument on bad options.
Scene makePalvioRoom(const RoomOptions& options = {});

/// Writes dir/palvio_room.gltf, dir/palvio_room.bin and dir/textures/<name>.png (RGB PNG, sRGB). The
/// files are first written into a temporary sibling directory that is renamed to dir when complete, so a
/// half-written scene never appears under dir. An existing dir is replaced only if it is empty or holds
/// a previous palvio_room.gltf; otherwise (or when writing fails) std::runtime_error names the path.
void writePalvioRoom(const std::string& dir, const RoomOptions& options = {});

}  // namespace palsim::scenes
