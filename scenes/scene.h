// A renderable scene: triangle meshes already placed in the world frame, materials and textures.
// This is what the glTF loader produces and what the renderer consumes; it holds no tinygltf type
// (only scenes/*.cpp include tinygltf).
//
// World frame: metres, z up (README "Conventions"). glTF is y up; the loader converts once, in
// gltfToWorld() below: (x, y, z)_gltf -> (x, -z, y)_world, a +90 deg rotation about x.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "scenes/texture.h"

namespace palsim::scenes {

/// Bad scene input. The message names the file and the element (mesh/primitive/accessor/texture
/// index) and what was expected.
class SceneError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The one place where glTF's y-up frame becomes palsim's z-up world frame.
inline Eigen::Matrix3f gltfToWorld() {
  Eigen::Matrix3f R;
  R << 1, 0, 0,  //
      0, 0, -1,  //
      0, 1, 0;
  return R;
}

/// A texture reference of a material: which texture, which UV set, and KHR_texture_transform as a
/// 3x3 matrix applied to (u, v, 1) (identity when absent).
struct TextureRef {
  int texture = -1;  ///< index into Scene::textures, -1 = none
  int texcoord = 0;  ///< 0 -> Mesh::uv0, 1 -> Mesh::uv1
  Eigen::Matrix3f uv_transform = Eigen::Matrix3f::Identity();
};

/// glTF metallic-roughness material, reduced to what a Lambertian renderer needs. Colours are linear.
struct Material {
  std::string name;
  Eigen::Vector4f base_color_factor = Eigen::Vector4f::Ones();  ///< linear RGBA
  TextureRef base_color;                                        ///< sRGB texture, multiplies the factor
  Eigen::Vector3f emissive_factor = Eigen::Vector3f::Zero();    ///< linear RGB, added to the shading
  TextureRef emissive;                                          ///< sRGB texture, multiplies the factor
  bool double_sided = true;
};

/// One glTF primitive (triangles), with its node transform applied and converted to the world frame.
struct Mesh {
  std::string name;                     ///< e.g. "mesh 3 'Chair' primitive 1"
  std::vector<Eigen::Vector3f> positions;  ///< world frame, metres
  std::vector<Eigen::Vector3f> normals;    ///< world frame, unit; empty if the primitive has none
  std::vector<Eigen::Vector2f> uv0, uv1;   ///< TEXCOORD_0 / TEXCOORD_1; empty if absent
  std::vector<std::uint32_t> indices;      ///< 3 per triangle (non-indexed primitives get 0..n-1)
  int material = -1;                       ///< index into Scene::materials, -1 = default material

  size_t triangleCount() const { return indices.size() / 3; }
};

struct Scene {
  std::string name;  ///< file name or "builtin:<name>"
  std::vector<Mesh> meshes;
  std::vector<Material> materials;
  std::vector<Texture> textures;

  size_t triangleCount() const;
  /// Axis-aligned bounds of all vertices (world frame).
  Eigen::Vector3f boundsMin() const;
  Eigen::Vector3f boundsMax() const;
};

/// Loads a .gltf (external or data-URI buffers and images) or .glb file. Primitive modes other than
/// triangles are skipped with one warning per mode naming it; a missing texture image falls back to
/// the base colour with a warning. Everything else that is wrong is a SceneError.
Scene loadGltf(const std::string& path, std::vector<std::string>* warnings = nullptr);

}  // namespace palsim::scenes
