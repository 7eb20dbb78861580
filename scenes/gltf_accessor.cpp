#include "scenes/gltf_accessor.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <sstream>

#include "scenes/scene.h"

namespace palsim::scenes::gltf {
namespace {

int componentSize(int component_type) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return 2;
    case TINYGLTF_COMPONENT_TYPE_INT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return 4;
    default:
      return 0;
  }
}

int componentCount(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return 1;
    case TINYGLTF_TYPE_VEC2:
      return 2;
    case TINYGLTF_TYPE_VEC3:
      return 3;
    case TINYGLTF_TYPE_VEC4:
      return 4;
    default:
      return 0;  // matrices are never requested
  }
}

template <typename T>
T load(const unsigned char* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

// One component, normalized integers per the glTF 2.0 spec (3.11, "max(c / (2^(b-1) - 1), -1)").
double decode(const unsigned char* p, int component_type, bool normalized) {
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE: {
      const double v = load<std::int8_t>(p);
      return normalized ? std::max(v / 127.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: {
      const double v = load<std::uint8_t>(p);
      return normalized ? v / 255.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      const double v = load<std::int16_t>(p);
      return normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      const double v = load<std::uint16_t>(p);
      return normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
      return double(load<std::uint32_t>(p));
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return double(load<float>(p));
    default:
      return 0;
  }
}

std::string formatName(const ComponentFormat& f) {
  return (f.normalized ? "normalized " : "") + componentTypeName(f.component_type);
}

// A byte range [offset, offset + size) of a bufferView, checked against the view and its buffer.
// Returns a pointer to the first byte.
const unsigned char* viewBytes(const tinygltf::Model& model, int view_index, std::uint64_t offset,
                               std::uint64_t size, const std::string& what, const std::string& where) {
  if (view_index < 0 || size_t(view_index) >= model.bufferViews.size()) {
    throw SceneError(where + ": " + what + " refers to bufferView " + std::to_string(view_index) +
                     ", which does not exist (the file has " + std::to_string(model.bufferViews.size()) +
                     " bufferViews)");
  }
  const tinygltf::BufferView& view = model.bufferViews[size_t(view_index)];
  if (view.buffer < 0 || size_t(view.buffer) >= model.buffers.size()) {
    throw SceneError(where + ": bufferView " + std::to_string(view_index) + " refers to buffer " +
                     std::to_string(view.buffer) + ", which does not exist (the file has " +
                     std::to_string(model.buffers.size()) + " buffers)");
  }
  const tinygltf::Buffer& buffer = model.buffers[size_t(view.buffer)];
  const std::uint64_t view_end = std::uint64_t(view.byteOffset) + std::uint64_t(view.byteLength);
  if (view_end > buffer.data.size() || view_end < view.byteOffset) {
    throw SceneError(where + ": bufferView " + std::to_string(view_index) + " spans bytes [" +
                     std::to_string(view.byteOffset) + ", " + std::to_string(view_end) + ") of buffer " +
                     std::to_string(view.buffer) + ", which has only " + std::to_string(buffer.data.size()) +
                     " bytes");
  }
  if (offset + size > view.byteLength || offset + size < offset) {
    throw SceneError(where + ": " + what + " reads bytes [" + std::to_string(offset) + ", " +
                     std::to_string(offset + size) + ") of bufferView " + std::to_string(view_index) +
                     ", which has only " + std::to_string(view.byteLength) + " bytes");
  }
  return buffer.data.data() + view.byteOffset + offset;
}

}  // namespace

std::string componentTypeName(int component_type) {
  const char* name = "unknown";
  switch (component_type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
      name = "BYTE";
      break;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      name = "UNSIGNED_BYTE";
      break;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
      name = "SHORT";
      break;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      name = "UNSIGNED_SHORT";
      break;
    case TINYGLTF_COMPONENT_TYPE_INT:
      name = "INT";
      break;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
      name = "UNSIGNED_INT";
      break;
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      name = "FLOAT";
      break;
    case TINYGLTF_COMPONENT_TYPE_DOUBLE:
      name = "DOUBLE";
      break;
    default:
      break;
  }
  return std::string(name) + " (" + std::to_string(component_type) + ")";
}

std::string typeName(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return "SCALAR";
    case TINYGLTF_TYPE_VEC2:
      return "VEC2";
    case TINYGLTF_TYPE_VEC3:
      return "VEC3";
    case TINYGLTF_TYPE_VEC4:
      return "VEC4";
    case TINYGLTF_TYPE_MAT2:
      return "MAT2";
    case TINYGLTF_TYPE_MAT3:
      return "MAT3";
    case TINYGLTF_TYPE_MAT4:
      return "MAT4";
    default:
      return "unknown type " + std::to_string(type);
  }
}

AccessorData readAccessor(const tinygltf::Model& model, int index, const AccessorRequest& request,
                          const std::string& where_user) {
  const std::string where = where_user + " (accessor " + std::to_string(index) + ")";
  if (index < 0 || size_t(index) >= model.accessors.size()) {
    throw SceneError(where + ": no such accessor (the file has " + std::to_string(model.accessors.size()) +
                     " accessors)");
  }
  const tinygltf::Accessor& acc = model.accessors[size_t(index)];
  if (acc.type != request.type) {
    throw SceneError(where + ": type " + typeName(acc.type) + ", expected " + typeName(request.type));
  }
  bool accepted = false;
  for (const ComponentFormat& f : request.formats) {
    accepted |= f.component_type == acc.componentType && f.normalized == acc.normalized;
  }
  if (!accepted) {
    std::string expected;
    for (size_t i = 0; i < request.formats.size(); ++i)
      expected += (i ? ", " : "") + formatName(request.formats[i]);
    throw SceneError(where + ": componentType " + formatName({acc.componentType, acc.normalized}) +
                     ", expected one of: " + expected);
  }
  const int ncomp = componentCount(acc.type);
  const int csize = componentSize(acc.componentType);
  const std::uint64_t elem_size = std::uint64_t(ncomp) * std::uint64_t(csize);
  constexpr std::uint64_t kMaxValues = std::uint64_t(1) << 30;
  if (std::uint64_t(acc.count) > kMaxValues / std::uint64_t(ncomp)) {
    throw SceneError(where + ": count " + std::to_string(acc.count) + " is too large");
  }

  AccessorData out;
  out.count = acc.count;
  out.components = ncomp;
  out.values.assign(acc.count * size_t(ncomp), 0.0);

  if (acc.bufferView >= 0 && acc.count > 0) {
    std::uint64_t stride = elem_size;
    if (size_t(acc.bufferView) < model.bufferViews.size()) {
      const std::uint64_t view_stride = model.bufferViews[size_t(acc.bufferView)].byteStride;
      if (view_stride != 0) {
        if (view_stride < elem_size) {
          throw SceneError(where + ": bufferView " + std::to_string(acc.bufferView) + " has byteStride " +
                           std::to_string(view_stride) + ", smaller than the element size " +
                           std::to_string(elem_size));
        }
        stride = view_stride;
      }
    }
    const std::uint64_t span = stride * (std::uint64_t(acc.count) - 1) + elem_size;
    const unsigned char* base = viewBytes(
        model, acc.bufferView, acc.byteOffset, span,
        std::to_string(acc.count) + " elements of " + std::to_string(elem_size) + " bytes (stride " +
            std::to_string(stride) + ") at byteOffset " + std::to_string(acc.byteOffset),
        where);
    for (size_t i = 0; i < acc.count; ++i) {
      const unsigned char* p = base + i * stride;
      for (int c = 0; c < ncomp; ++c) {
        out.values[i * size_t(ncomp) + size_t(c)] = decode(p + c * csize, acc.componentType, acc.normalized);
      }
    }
  }

  if (acc.sparse.isSparse) {
    const auto& sp = acc.sparse;
    if (sp.count < 1 || size_t(sp.count) > acc.count) {
      throw SceneError(where + ": sparse.count " + std::to_string(sp.count) + ", expected 1.." +
                       std::to_string(acc.count));
    }
    const int ict = sp.indices.componentType;
    if (ict != TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE && ict != TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT &&
        ict != TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT) {
      throw SceneError(where + ": sparse.indices.componentType " + componentTypeName(ict) +
                       ", expected UNSIGNED_BYTE, UNSIGNED_SHORT or UNSIGNED_INT");
    }
    if (sp.indices.byteOffset < 0 || sp.values.byteOffset < 0) {
      throw SceneError(where + ": negative sparse byteOffset");
    }
    const std::uint64_t n = std::uint64_t(sp.count);
    const int isize = componentSize(ict);
    const unsigned char* ip = viewBytes(model, sp.indices.bufferView, std::uint64_t(sp.indices.byteOffset),
                                        n * std::uint64_t(isize), "sparse.indices", where);
    const unsigned char* vp = viewBytes(model, sp.values.bufferView, std::uint64_t(sp.values.byteOffset),
                                        n * elem_size, "sparse.values", where);
    for (std::uint64_t k = 0; k < n; ++k) {
      const auto target = std::uint64_t(decode(ip + k * std::uint64_t(isize), ict, false));
      if (target >= acc.count) {
        throw SceneError(where + ": sparse index " + std::to_string(k) + " is " + std::to_string(target) +
                         ", expected < count " + std::to_string(acc.count));
      }
      for (int c = 0; c < ncomp; ++c) {
        out.values[size_t(target) * size_t(ncomp) + size_t(c)] =
            decode(vp + k * elem_size + std::uint64_t(c * csize), acc.componentType, acc.normalized);
      }
    }
  }

  if (request.finite && acc.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT) {
    for (size_t i = 0; i < out.values.size(); ++i) {
      if (!std::isfinite(out.values[i])) {
        std::ostringstream os;
        os << where << ": element " << i / size_t(ncomp) << " component " << i % size_t(ncomp) << " is "
           << out.values[i] << ", expected a finite number";
        throw SceneError(os.str());
      }
    }
  }
  return out;
}

}  // namespace palsim::scenes::gltf
