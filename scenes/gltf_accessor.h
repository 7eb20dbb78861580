// Private to scenes/: decoding of glTF accessors (byteStride, byte offsets, normalized integers,
// sparse substitution) with every range checked. Never include this from outside scenes/.
#pragma once

#include <tiny_gltf.h>

#include <string>
#include <vector>

namespace palsim::scenes::gltf {

/// An accepted storage of an accessor: component type and whether it must be `normalized`.
struct ComponentFormat {
  int component_type;  ///< TINYGLTF_COMPONENT_TYPE_*
  bool normalized;
};

/// What a caller expects of an accessor.
struct AccessorRequest {
  int type;                              ///< TINYGLTF_TYPE_* (SCALAR, VEC2, VEC3, ...)
  std::vector<ComponentFormat> formats;  ///< accepted storages
  bool finite = true;                    ///< reject NaN / Inf values (float storage)
};

/// The decoded accessor: count elements of `components` values each, row-major, as doubles
/// (normalized integers mapped to [0, 1] or [-1, 1], other integers exact).
struct AccessorData {
  size_t count = 0;
  int components = 0;
  std::vector<double> values;
  double at(size_t element, int component) const {
    return values[element * size_t(components) + size_t(component)];
  }
};

/// Decodes accessor `index`. `where` names the user of the accessor for error messages, e.g.
/// "file.gltf: mesh 0 'Box' primitive 1, attribute POSITION"; errors are SceneError with
/// "<where> (accessor N): <what is wrong and what was expected>".
AccessorData readAccessor(const tinygltf::Model& model, int index, const AccessorRequest& request,
                          const std::string& where);

/// "UNSIGNED_SHORT (5123)", "VEC3", ... for messages.
std::string componentTypeName(int component_type);
std::string typeName(int type);

}  // namespace palsim::scenes::gltf
