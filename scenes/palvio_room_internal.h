// Private to scenes/palvio_room*.cpp: the parts of the palvio_room generator (textures, geometry, the
// glTF model) and what they share: the material table and the atlas layout.
#pragma once

#include <tiny_gltf.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "scenes/palvio_room.h"

namespace palsim::scenes::room {

/// One material per entry, one texture per material, in this order (the glTF indices).
enum MaterialId : int {
  kFloor,
  kCeiling,
  kWallWest,   // x = -4
  kWallEast,   // x = +4
  kWallSouth,  // y = -5
  kWallNorth,  // y = +5
  kWood,       // atlases shared by the furniture
  kFabric,
  kMetal,
  kConcrete,
  kPosters,
  kLamp,
  kMaterialCount
};

const char* materialName(int id);

/// Room extents in the world frame (metres).
inline constexpr double kHalfX = 4.0, kHalfY = 5.0, kHeight = 3.0;
/// A furniture atlas texture covers kAtlasMetres x kAtlasMetres of surface.
inline constexpr double kAtlasMetres = 3.0;
/// The poster atlas is a kPosterGrid x kPosterGrid grid of independent designs.
inline constexpr int kPosterGrid = 4;
/// Relative inset of a poster's UV rectangle inside its atlas cell (keeps filtering off the neighbours).
inline constexpr double kPosterCellInset = 0.01;

/// Extent in metres of the surface a material's texture covers (u along width, v along height).
struct TextureExtent {
  double width_m, height_m;
};
TextureExtent textureExtent(int material);
/// Texel size of a material's texture for the given options.
void textureSize(int material, const RoomOptions& options, int* width, int* height);

struct TextureImage {
  std::string name;
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgba;  ///< sRGB, alpha 255
};
/// One texture per MaterialId, in that order.
std::vector<TextureImage> buildTextures(const RoomOptions& options);

/// Runs job(0) .. job(count - 1) on up to hardware_concurrency threads (the calling one included),
/// in index order per thread; rethrows the first exception after all have finished. Jobs must be
/// independent (each writes only its own output), so the result does not depend on the schedule.
void parallelFor(int count, const std::function<void(int)>& job);

/// One glTF primitive under construction, world frame (converted to glTF's y-up when written).
struct Primitive {
  int material = 0;
  std::vector<float> positions, normals, uvs;
  std::vector<std::uint32_t> indices;
  std::uint32_t vertexCount() const { return static_cast<std::uint32_t>(positions.size() / 3); }
};
/// One glTF mesh (and node): a named object with one primitive per material it uses.
struct Object {
  std::string name;
  std::vector<Primitive> primitives;
  Primitive& primitive(int material);
};
std::vector<Object> buildGeometry(const RoomOptions& options);

/// The whole model: geometry in one buffer (uri "palvio_room.bin"), images decoded (RGBA8) with uri
/// "textures/<name>.png".
tinygltf::Model buildModel(const RoomOptions& options);

}  // namespace palsim::scenes::room
