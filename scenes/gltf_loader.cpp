// glTF 2.0 -> Scene: file loading through tinygltf (the compiled Debian library; this file does not
// define TINYGLTF_IMPLEMENTATION and needs no stb header), then the conversion of a parsed model.
//
// Conversion rules (see scene.h): the default scene's node tree is walked parent -> child with the
// node transforms (matrix, or T * R * S) composed; each mesh instance adds one Mesh per triangle
// primitive, with p_world = gltfToWorld() * (M_node * p) and normals by the inverse
// transpose of the linear part. Mirroring transforms (det < 0) flip the triangle winding so that the
// geometric normals keep pointing outward. TRIANGLE_STRIP / TRIANGLE_FAN are converted to triangle
// lists (strip triangles that repeat an index are dropped); POINTS and LINES* are skipped with one
// warning per mode. Skins, morph targets, animations, cameras and lights are not used: the scene is
// the static default pose.
#include <tiny_gltf.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <utility>

#include "scenes/gltf_accessor.h"
#include "scenes/gltf_internal.h"
#include "scenes/scene.h"

namespace palsim::scenes {
namespace {

using gltf::AccessorData;
using gltf::AccessorRequest;

constexpr int kByte = TINYGLTF_COMPONENT_TYPE_BYTE;
constexpr int kUByte = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
constexpr int kShort = TINYGLTF_COMPONENT_TYPE_SHORT;
constexpr int kUShort = TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT;
constexpr int kUInt = TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT;
constexpr int kFloat = TINYGLTF_COMPONENT_TYPE_FLOAT;

constexpr const char* kTextureTransform = "KHR_texture_transform";
constexpr const char* kEmissiveStrength = "KHR_materials_emissive_strength";
constexpr const char* kMeshQuantization = "KHR_mesh_quantization";

const char* modeName(int mode) {
  switch (mode) {
    case TINYGLTF_MODE_POINTS:
      return "POINTS";
    case TINYGLTF_MODE_LINE:
      return "LINES";
    case TINYGLTF_MODE_LINE_LOOP:
      return "LINE_LOOP";
    case TINYGLTF_MODE_LINE_STRIP:
      return "LINE_STRIP";
    case TINYGLTF_MODE_TRIANGLES:
      return "TRIANGLES";
    case TINYGLTF_MODE_TRIANGLE_STRIP:
      return "TRIANGLE_STRIP";
    case TINYGLTF_MODE_TRIANGLE_FAN:
      return "TRIANGLE_FAN";
    default:
      return "unknown";
  }
}

std::string inQuotes(const std::string& s) { return "'" + s + "'"; }

// Multi-line tinygltf messages -> one line.
std::string oneLine(const std::string& text) {
  std::string out;
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find('\n', start);
    if (end == std::string::npos) end = text.size();
    std::string line = text.substr(start, end - start);
    while (!line.empty() && std::isspace(static_cast<unsigned char>(line.back()))) line.pop_back();
    if (!line.empty()) out += (out.empty() ? "" : "; ") + line;
    start = end + 1;
  }
  return out;
}

// Decoded pixels of an image -> RGBA8 (gray, gray + alpha, RGB, RGBA; 16-bit -> high byte).
bool imageToRgba(const tinygltf::Image& image, std::vector<std::uint8_t>* rgba, std::string* why) {
  if (image.image.empty()) {
    *why = "no pixel data";
    return false;
  }
  const int bits = image.bits <= 0 ? 8 : image.bits;
  if (bits != 8 && bits != 16) {
    *why = std::to_string(bits) + " bits per channel, expected 8 or 16";
    return false;
  }
  if (image.width <= 0 || image.height <= 0 || image.component < 1 || image.component > 4) {
    *why = "size " + std::to_string(image.width) + "x" + std::to_string(image.height) + " with " +
           std::to_string(image.component) + " components";
    return false;
  }
  const size_t texels = size_t(image.width) * size_t(image.height);
  const size_t ncomp = size_t(image.component), bytes = size_t(bits / 8);
  if (image.image.size() != texels * ncomp * bytes) {
    *why = std::to_string(image.image.size()) + " bytes of pixel data, expected " +
           std::to_string(texels * ncomp * bytes);
    return false;
  }
  rgba->resize(texels * 4);
  const unsigned char* src = image.image.data();
  auto channel = [&](size_t texel, size_t c) -> std::uint8_t {
    const unsigned char* p = src + (texel * ncomp + c) * bytes;
    if (bytes == 1) return *p;
    std::uint16_t v;
    std::memcpy(&v, p, 2);
    return std::uint8_t(v >> 8);
  };
  for (size_t i = 0; i < texels; ++i) {
    std::uint8_t* out = rgba->data() + 4 * i;
    switch (ncomp) {
      case 1:
        out[0] = out[1] = out[2] = channel(i, 0);
        out[3] = 255;
        break;
      case 2:
        out[0] = out[1] = out[2] = channel(i, 0);
        out[3] = channel(i, 1);
        break;
      case 3:
        for (size_t c = 0; c < 3; ++c) out[c] = channel(i, c);
        out[3] = 255;
        break;
      default:
        for (size_t c = 0; c < 4; ++c) out[c] = channel(i, c);
        break;
    }
  }
  return true;
}

struct LocalPrimitive {
  bool usable = false;
  std::vector<double> positions;  // 3 per vertex, node frame
  std::vector<double> normals;    // 3 per vertex, or empty
  std::vector<Eigen::Vector2f> uv0, uv1;
  std::vector<std::uint32_t> indices;  // triangle list
  bool has_bad_normals = false;        // zero-length normals, replaced by face normals per instance
  bool has_morph_targets = false;
};

class Converter {
 public:
  Converter(const tinygltf::Model& model, const std::string& source, std::vector<std::string>* warnings)
      : model_(model),
        source_(source),
        warnings_(warnings),
        texture_cache_(model.textures.size(), kNotConverted) {}

  Scene run() {
    scene_.name = source_;
    checkExtensions();
    scene_.materials.reserve(model_.materials.size());
    for (size_t i = 0; i < model_.materials.size(); ++i) scene_.materials.push_back(convertMaterial(int(i)));
    traverse();
    for (const auto& [mode, count] : skipped_modes_) {
      warn("skipped " + std::to_string(count) + " primitive(s) with mode " + modeName(mode) + " (" +
           std::to_string(mode) + ")");
    }
    return std::move(scene_);
  }

 private:
  static constexpr int kNotConverted = -2;

  [[noreturn]] void fail(const std::string& what) const { throw SceneError(source_ + ": " + what); }
  void warn(const std::string& what) {
    if (warnings_) warnings_->push_back(source_ + ": " + what);
  }

  // --- extensions -------------------------------------------------------------------------------
  void checkExtensions() {
    static const std::set<std::string> kSupported = {kTextureTransform, kEmissiveStrength, kMeshQuantization};
    for (const std::string& e : model_.extensionsRequired) {
      if (!kSupported.count(e)) {
        fail("extensionsRequired lists " + inQuotes(e) +
             ", which palsim does not support (supported: KHR_texture_transform, "
             "KHR_materials_emissive_strength, KHR_mesh_quantization)");
      }
    }
    std::string ignored;
    for (const std::string& e : model_.extensionsUsed) {
      if (!kSupported.count(e)) ignored += (ignored.empty() ? "" : ", ") + e;
    }
    if (!ignored.empty()) warn("ignoring unsupported extension(s) in extensionsUsed: " + ignored);
    auto uses = [&](const char* e) {
      return std::count(model_.extensionsUsed.begin(), model_.extensionsUsed.end(), e) > 0 ||
             std::count(model_.extensionsRequired.begin(), model_.extensionsRequired.end(), e) > 0;
    };
    quantization_ = uses(kMeshQuantization);
  }

  // --- materials and textures -------------------------------------------------------------------
  Material convertMaterial(int index) {
    const tinygltf::Material& gm = model_.materials[size_t(index)];
    const std::string where =
        "material " + std::to_string(index) + (gm.name.empty() ? "" : " " + inQuotes(gm.name));
    Material m;
    m.name = gm.name.empty() ? "material " + std::to_string(index) : gm.name;
    const auto& pbr = gm.pbrMetallicRoughness;
    if (pbr.baseColorFactor.size() != 4) {
      fail(where + ": baseColorFactor has " + std::to_string(pbr.baseColorFactor.size()) +
           " values, expected 4");
    }
    for (int c = 0; c < 4; ++c) m.base_color_factor(c) = float(pbr.baseColorFactor[size_t(c)]);
    if (!gm.emissiveFactor.empty()) {
      if (gm.emissiveFactor.size() != 3) {
        fail(where + ": emissiveFactor has " + std::to_string(gm.emissiveFactor.size()) +
             " values, expected 3");
      }
      for (int c = 0; c < 3; ++c) m.emissive_factor(c) = float(gm.emissiveFactor[size_t(c)]);
    }
    auto strength = gm.extensions.find(kEmissiveStrength);
    if (strength != gm.extensions.end() && strength->second.IsObject() &&
        strength->second.Has("emissiveStrength")) {
      const tinygltf::Value& s = strength->second.Get("emissiveStrength");
      if (!s.IsNumber() || !(s.GetNumberAsDouble() >= 0)) {
        fail(where + ": " + kEmissiveStrength + ".emissiveStrength must be a number >= 0");
      }
      m.emissive_factor *= float(s.GetNumberAsDouble());
    }
    if (!m.base_color_factor.allFinite() || !m.emissive_factor.allFinite()) {
      fail(where + ": baseColorFactor / emissiveFactor must be finite");
    }
    m.double_sided = gm.doubleSided;
    m.base_color = convertTextureInfo(pbr.baseColorTexture, where + " baseColorTexture");
    m.emissive = convertTextureInfo(gm.emissiveTexture, where + " emissiveTexture");
    return m;
  }

  static bool numberArray(const tinygltf::Value& v, size_t n, double* out) {
    if (!v.IsArray() || v.ArrayLen() != n) return false;
    for (size_t i = 0; i < n; ++i) {
      const tinygltf::Value& e = v.Get(int(i));
      if (!e.IsNumber() || !std::isfinite(e.GetNumberAsDouble())) return false;
      out[i] = e.GetNumberAsDouble();
    }
    return true;
  }

  // KHR_texture_transform: uv' = T * R * S * (u, v, 1) with R = [cos sin; -sin cos]. The extension's
  // README writes R in GLSL as mat3(cos, sin, 0, -sin, cos, 0, 0, 0, 1), which, GLSL being
  // column-major, is [cos -sin; sin cos]: the opposite sense. The extension's own conformance model
  // (TextureTransformTest: its red "Error" marker sits where that reading puts the arrow, the green
  // "Correct" marker where this one does) and the major viewers use [cos sin; -sin cos].
  TextureRef convertTextureInfo(const tinygltf::TextureInfo& info, const std::string& where) {
    TextureRef ref;
    if (info.index < 0) return ref;
    int texcoord = info.texCoord;
    auto ext = info.extensions.find(kTextureTransform);
    if (ext != info.extensions.end()) {
      const tinygltf::Value& t = ext->second;
      const std::string ewhere = where + " " + kTextureTransform;
      if (!t.IsObject()) fail(ewhere + ": expected an object");
      double offset[2] = {0, 0}, scale[2] = {1, 1}, rotation = 0;
      if (t.Has("offset") && !numberArray(t.Get("offset"), 2, offset)) {
        fail(ewhere + ": offset must be an array of 2 finite numbers");
      }
      if (t.Has("scale") && !numberArray(t.Get("scale"), 2, scale)) {
        fail(ewhere + ": scale must be an array of 2 finite numbers");
      }
      if (t.Has("rotation")) {
        const tinygltf::Value& r = t.Get("rotation");
        if (!r.IsNumber() || !std::isfinite(r.GetNumberAsDouble()))
          fail(ewhere + ": rotation must be a number");
        rotation = r.GetNumberAsDouble();
      }
      if (t.Has("texCoord")) {
        const tinygltf::Value& c = t.Get("texCoord");
        if (!c.IsInt()) fail(ewhere + ": texCoord must be an integer");
        texcoord = c.GetNumberAsInt();
      }
      Eigen::Matrix3d T = Eigen::Matrix3d::Identity(), R = Eigen::Matrix3d::Identity();
      T(0, 2) = offset[0];
      T(1, 2) = offset[1];
      const double c = std::cos(rotation), s = std::sin(rotation);
      R(0, 0) = c;
      R(0, 1) = s;
      R(1, 0) = -s;
      R(1, 1) = c;
      const Eigen::Matrix3d S = Eigen::Vector3d(scale[0], scale[1], 1).asDiagonal();
      ref.uv_transform = (T * R * S).cast<float>();
    }
    if (texcoord < 0 || texcoord > 1) {
      warn(where + ": uses TEXCOORD_" + std::to_string(texcoord) +
           "; only TEXCOORD_0 and TEXCOORD_1 are supported, the texture is ignored");
      return TextureRef{};
    }
    ref.texcoord = texcoord;
    ref.texture = sceneTexture(info.index, where);
    return ref;
  }

  Sampler convertSampler(int index, const std::string& where) {
    Sampler s;
    if (index < 0) return s;
    if (size_t(index) >= model_.samplers.size()) {
      fail(where + ": sampler " + std::to_string(index) + " does not exist (the file has " +
           std::to_string(model_.samplers.size()) + " samplers)");
    }
    const tinygltf::Sampler& gs = model_.samplers[size_t(index)];
    const std::string swhere = where + " sampler " + std::to_string(index);
    auto wrap = [&](int code, const char* axis) {
      switch (code) {
        case TINYGLTF_TEXTURE_WRAP_REPEAT:
          return WrapMode::kRepeat;
        case TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE:
          return WrapMode::kClampToEdge;
        case TINYGLTF_TEXTURE_WRAP_MIRRORED_REPEAT:
          return WrapMode::kMirroredRepeat;
        default:
          warn(swhere + ": " + axis + " " + std::to_string(code) + " is not a glTF wrap mode, using REPEAT");
          return WrapMode::kRepeat;
      }
    };
    s.wrap_s = wrap(gs.wrapS, "wrapS");
    s.wrap_t = wrap(gs.wrapT, "wrapT");
    switch (gs.magFilter) {
      case -1:
      case TINYGLTF_TEXTURE_FILTER_LINEAR:
        s.mag_filter = FilterMode::kLinear;
        break;
      case TINYGLTF_TEXTURE_FILTER_NEAREST:
        s.mag_filter = FilterMode::kNearest;
        break;
      default:
        warn(swhere + ": magFilter " + std::to_string(gs.magFilter) + " is not a glTF filter, using LINEAR");
        break;
    }
    auto set_min = [&](FilterMode filter, bool mipmaps, FilterMode mip) {
      s.min_filter = filter;
      s.mipmaps = mipmaps;
      s.mip_filter = mip;
    };
    constexpr FilterMode kN = FilterMode::kNearest, kL = FilterMode::kLinear;
    switch (gs.minFilter) {
      case -1:  // undefined: palsim's default, trilinear
        break;
      case TINYGLTF_TEXTURE_FILTER_NEAREST:
        set_min(kN, false, kN);
        break;
      case TINYGLTF_TEXTURE_FILTER_LINEAR:
        set_min(kL, false, kN);
        break;
      case TINYGLTF_TEXTURE_FILTER_NEAREST_MIPMAP_NEAREST:
        set_min(kN, true, kN);
        break;
      case TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_NEAREST:
        set_min(kL, true, kN);
        break;
      case TINYGLTF_TEXTURE_FILTER_NEAREST_MIPMAP_LINEAR:
        set_min(kN, true, kL);
        break;
      case TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR:
        set_min(kL, true, kL);
        break;
      default:
        warn(swhere + ": minFilter " + std::to_string(gs.minFilter) +
             " is not a glTF filter, using LINEAR_MIPMAP_LINEAR");
        break;
    }
    return s;
  }

  std::string imageLabel(int index) const {
    const tinygltf::Image& image = model_.images[size_t(index)];
    std::string label = "image " + std::to_string(index);
    if (!image.name.empty()) label += " " + inQuotes(image.name);
    if (!image.uri.empty()) {
      label += " (uri " + inQuotes(image.uri) + ")";
    } else if (image.bufferView >= 0) {
      label += " (bufferView " + std::to_string(image.bufferView) + ")";
    } else {
      label += " (embedded)";
    }
    return label;
  }

  // glTF texture -> index into scene_.textures (-1: unusable, with a warning). Textures sharing an
  // image and a sampler share one Texture.
  int sceneTexture(int index, const std::string& where) {
    if (size_t(index) >= model_.textures.size()) {
      fail(where + ": texture " + std::to_string(index) + " does not exist (the file has " +
           std::to_string(model_.textures.size()) + " textures)");
    }
    int& cached = texture_cache_[size_t(index)];
    if (cached != kNotConverted) return cached;
    cached = -1;
    const tinygltf::Texture& gt = model_.textures[size_t(index)];
    const std::string twhere = "texture " + std::to_string(index);
    if (gt.source < 0) {
      warn(twhere + " has no PNG/JPEG source image (other image formats are not supported); " +
           "materials using it fall back to their base colour");
      return cached;
    }
    if (size_t(gt.source) >= model_.images.size()) {
      fail(twhere + ": source image " + std::to_string(gt.source) + " does not exist (the file has " +
           std::to_string(model_.images.size()) + " images)");
    }
    const auto key = std::make_pair(gt.source, gt.sampler);
    auto it = texture_by_image_sampler_.find(key);
    if (it != texture_by_image_sampler_.end()) return cached = it->second;
    const Sampler sampler = convertSampler(gt.sampler, twhere);
    const tinygltf::Image& image = model_.images[size_t(gt.source)];
    std::vector<std::uint8_t> rgba;
    std::string why;
    if (!imageToRgba(image, &rgba, &why)) {
      warn(twhere + ": " + imageLabel(gt.source) + " is missing or could not be decoded (" + why +
           "); materials using it fall back to their base colour");
      return cached;
    }
    std::string name = image.name;
    if (name.empty()) name = image.uri;
    if (name.empty()) name = "image " + std::to_string(gt.source);
    scene_.textures.emplace_back(name, image.width, image.height, std::move(rgba), sampler);
    cached = int(scene_.textures.size()) - 1;
    texture_by_image_sampler_[key] = cached;
    return cached;
  }

  // --- primitives -------------------------------------------------------------------------------
  std::string primitiveName(int mesh, int prim) const {
    const std::string& name = model_.meshes[size_t(mesh)].name;
    return "mesh " + std::to_string(mesh) + (name.empty() ? "" : " " + inQuotes(name)) + " primitive " +
           std::to_string(prim);
  }

  AccessorRequest positionRequest() const {
    AccessorRequest r{TINYGLTF_TYPE_VEC3, {{kFloat, false}}};
    if (quantization_) {
      for (int t : {kByte, kUByte, kShort, kUShort}) {
        r.formats.push_back({t, false});
        r.formats.push_back({t, true});
      }
    }
    return r;
  }
  AccessorRequest normalRequest() const {
    AccessorRequest r{TINYGLTF_TYPE_VEC3, {{kFloat, false}}};
    if (quantization_) r.formats.insert(r.formats.end(), {{kByte, true}, {kShort, true}});
    return r;
  }
  AccessorRequest texcoordRequest() const {
    AccessorRequest r{TINYGLTF_TYPE_VEC2, {{kFloat, false}, {kUByte, true}, {kUShort, true}}};
    if (quantization_) {
      r.formats.insert(r.formats.end(), {{kByte, false},
                                         {kByte, true},
                                         {kShort, false},
                                         {kShort, true},
                                         {kUByte, false},
                                         {kUShort, false}});
    }
    return r;
  }

  const LocalPrimitive& localPrimitive(int mesh, int prim) {
    const auto key = std::make_pair(mesh, prim);
    auto it = primitives_.find(key);
    if (it == primitives_.end()) it = primitives_.emplace(key, decodePrimitive(mesh, prim)).first;
    return it->second;
  }

  LocalPrimitive decodePrimitive(int mesh, int prim) {
    const tinygltf::Primitive& gp = model_.meshes[size_t(mesh)].primitives[size_t(prim)];
    const std::string name = primitiveName(mesh, prim);
    const std::string where = source_ + ": " + name;
    LocalPrimitive lp;
    const int mode = gp.mode < 0 ? TINYGLTF_MODE_TRIANGLES : gp.mode;  // unset (built in code) = default
    if (mode > TINYGLTF_MODE_TRIANGLE_FAN) {
      fail(name + ": mode " + std::to_string(mode) + ", expected a glTF primitive mode 0..6");
    }
    if (mode < TINYGLTF_MODE_TRIANGLES) {
      ++skipped_modes_[mode];
      return lp;
    }
    if (gp.material >= 0 && size_t(gp.material) >= model_.materials.size()) {
      fail(name + ": material " + std::to_string(gp.material) + " does not exist (the file has " +
           std::to_string(model_.materials.size()) + " materials)");
    }
    auto pos = gp.attributes.find("POSITION");
    if (pos == gp.attributes.end()) {
      warn(name + ": no POSITION attribute, primitive skipped");
      return lp;
    }
    const AccessorData positions =
        gltf::readAccessor(model_, pos->second, positionRequest(), where + ", attribute POSITION");
    const size_t n = positions.count;
    if (n > size_t(UINT32_MAX)) fail(name + ": too many vertices");
    lp.positions = positions.values;

    auto optional = [&](const char* attribute, const AccessorRequest& request) -> AccessorData {
      auto a = gp.attributes.find(attribute);
      if (a == gp.attributes.end()) return {};
      AccessorData d = gltf::readAccessor(model_, a->second, request, where + ", attribute " + attribute);
      if (d.count != n) {
        fail(name + ", attribute " + attribute + " (accessor " + std::to_string(a->second) + "): " +
             std::to_string(d.count) + " elements, expected " + std::to_string(n) + " (the POSITION count)");
      }
      return d;
    };
    const AccessorData normals = optional("NORMAL", normalRequest());
    lp.normals = normals.values;
    size_t bad_normals = 0;
    for (size_t i = 0; i < normals.count; ++i) {
      const Eigen::Vector3d v(normals.at(i, 0), normals.at(i, 1), normals.at(i, 2));
      if (!(v.norm() > 1e-12)) ++bad_normals;
    }
    if (bad_normals) {
      lp.has_bad_normals = true;
      warn(name + ": " + std::to_string(bad_normals) + " zero-length normal(s), replaced by face normals");
    }
    const AccessorRequest uv_request = texcoordRequest();
    for (int set = 0; set < 2; ++set) {
      const std::string attribute = "TEXCOORD_" + std::to_string(set);
      const AccessorData uv = optional(attribute.c_str(), uv_request);
      auto& out = set == 0 ? lp.uv0 : lp.uv1;
      out.resize(uv.count);
      for (size_t i = 0; i < uv.count; ++i) out[i] = Eigen::Vector2f(float(uv.at(i, 0)), float(uv.at(i, 1)));
    }

    std::vector<std::uint32_t> indices;
    if (gp.indices >= 0) {
      const AccessorRequest request{TINYGLTF_TYPE_SCALAR,
                                    {{kUByte, false}, {kUShort, false}, {kUInt, false}}};
      const AccessorData idx = gltf::readAccessor(model_, gp.indices, request, where + ", indices");
      indices.resize(idx.count);
      for (size_t i = 0; i < idx.count; ++i) {
        const double v = idx.values[i];
        if (!(v < double(n))) {
          fail(name + ", indices (accessor " + std::to_string(gp.indices) + "): element " +
               std::to_string(i) + " is " + std::to_string(std::uint64_t(v)) + ", expected < " +
               std::to_string(n) + " (the POSITION count)");
        }
        indices[i] = std::uint32_t(v);
      }
    } else {
      indices.resize(n);
      for (size_t i = 0; i < n; ++i) indices[i] = std::uint32_t(i);
    }

    const size_t m = indices.size();
    if (mode == TINYGLTF_MODE_TRIANGLES) {
      if (m % 3 != 0) {
        fail(name + ": TRIANGLES with " + std::to_string(m) + (gp.indices >= 0 ? " indices" : " vertices") +
             ", expected a multiple of 3");
      }
      lp.indices = std::move(indices);
    } else {
      // glTF 2.0 spec 3.7.2.1: strip p_i = {v_i, v_{i+1+i%2}, v_{i+2-i%2}}, fan p_i = {v_{i+1}, v_{i+2},
      // v_0}.
      for (size_t i = 0; i + 2 < m; ++i) {
        std::uint32_t a, b, c;
        if (mode == TINYGLTF_MODE_TRIANGLE_STRIP) {
          a = indices[i];
          b = indices[i + 1 + i % 2];
          c = indices[i + 2 - i % 2];
        } else {
          a = indices[i + 1];
          b = indices[i + 2];
          c = indices[0];
        }
        if (a == b || b == c || a == c) continue;
        lp.indices.insert(lp.indices.end(), {a, b, c});
      }
    }
    lp.has_morph_targets = !gp.targets.empty();
    lp.usable = !lp.indices.empty();
    return lp;
  }

  // --- node hierarchy ---------------------------------------------------------------------------
  Eigen::Matrix4d localTransform(int index) const {
    const tinygltf::Node& node = model_.nodes[size_t(index)];
    const std::string where =
        "node " + std::to_string(index) + (node.name.empty() ? "" : " " + inQuotes(node.name));
    Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
    if (!node.matrix.empty()) {
      if (node.matrix.size() != 16) {
        fail(where + ": matrix has " + std::to_string(node.matrix.size()) + " values, expected 16");
      }
      M = Eigen::Map<const Eigen::Matrix4d>(node.matrix.data());  // glTF matrices are column-major
    } else {
      Eigen::Vector3d t = Eigen::Vector3d::Zero(), s = Eigen::Vector3d::Ones();
      Eigen::Quaterniond q = Eigen::Quaterniond::Identity();
      if (!node.translation.empty()) {
        if (node.translation.size() != 3) fail(where + ": translation must have 3 values");
        t = Eigen::Vector3d(node.translation[0], node.translation[1], node.translation[2]);
      }
      if (!node.rotation.empty()) {
        if (node.rotation.size() != 4) fail(where + ": rotation must have 4 values (x, y, z, w)");
        q = Eigen::Quaterniond(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);
        if (!(q.norm() > 1e-12)) fail(where + ": rotation is not a unit quaternion");
        q.normalize();
      }
      if (!node.scale.empty()) {
        if (node.scale.size() != 3) fail(where + ": scale must have 3 values");
        s = Eigen::Vector3d(node.scale[0], node.scale[1], node.scale[2]);
      }
      M.topLeftCorner<3, 3>() = q.toRotationMatrix() * s.asDiagonal();
      M.topRightCorner<3, 1>() = t;
    }
    if (!M.allFinite()) fail(where + ": transform is not finite");
    return M;
  }

  void traverse() {
    std::vector<int> roots;
    std::string root_where;
    if (!model_.scenes.empty()) {
      const int s = model_.defaultScene >= 0 ? model_.defaultScene : 0;
      if (size_t(s) >= model_.scenes.size()) {
        fail("default scene " + std::to_string(s) + " does not exist (the file has " +
             std::to_string(model_.scenes.size()) + " scenes)");
      }
      roots = model_.scenes[size_t(s)].nodes;
      root_where = "scene " + std::to_string(s);
    } else {
      std::vector<char> is_child(model_.nodes.size(), 0);
      for (const tinygltf::Node& node : model_.nodes) {
        for (int c : node.children) {
          if (c >= 0 && size_t(c) < is_child.size()) is_child[size_t(c)] = 1;
        }
      }
      for (size_t i = 0; i < model_.nodes.size(); ++i) {
        if (!is_child[i]) roots.push_back(int(i));
      }
      root_where = "root nodes";
    }
    if (roots.empty()) warn("the scene has no nodes; it is empty");

    struct Item {
      int node;
      int parent;
      Eigen::Matrix4d parent_transform;
    };
    std::vector<Item> stack;
    for (auto r = roots.rbegin(); r != roots.rend(); ++r)
      stack.push_back({*r, -1, Eigen::Matrix4d::Identity()});
    std::vector<char> visited(model_.nodes.size(), 0);
    while (!stack.empty()) {
      const Item item = stack.back();
      stack.pop_back();
      if (item.node < 0 || size_t(item.node) >= model_.nodes.size()) {
        fail((item.parent < 0 ? root_where : "node " + std::to_string(item.parent)) + ": node " +
             std::to_string(item.node) + " does not exist (the file has " +
             std::to_string(model_.nodes.size()) + " nodes)");
      }
      if (visited[size_t(item.node)]) {
        fail("node " + std::to_string(item.node) +
             " is reached twice in the node hierarchy (glTF nodes form a tree: one parent at most, no "
             "cycles)");
      }
      visited[size_t(item.node)] = 1;
      const Eigen::Matrix4d M = item.parent_transform * localTransform(item.node);
      const tinygltf::Node& node = model_.nodes[size_t(item.node)];
      if (node.mesh >= 0) instantiate(item.node, M);
      for (auto c = node.children.rbegin(); c != node.children.rend(); ++c)
        stack.push_back({*c, item.node, M});
    }
  }

  void instantiate(int node_index, const Eigen::Matrix4d& M) {
    const tinygltf::Node& node = model_.nodes[size_t(node_index)];
    const std::string where = "node " + std::to_string(node_index);
    const int mesh = node.mesh;
    if (size_t(mesh) >= model_.meshes.size()) {
      fail(where + ": mesh " + std::to_string(mesh) + " does not exist (the file has " +
           std::to_string(model_.meshes.size()) + " meshes)");
    }
    if (node.skin >= 0)
      warn(where + ": skin ignored, mesh " + std::to_string(mesh) + " is drawn in its bind pose");
    const Eigen::Matrix3d A = M.topLeftCorner<3, 3>();
    const double det = A.determinant();
    if (!(det != 0) || !std::isfinite(det)) {
      warn(where + ": singular transform (determinant 0), its instance of mesh " + std::to_string(mesh) +
           " is skipped");
      return;
    }
    const Eigen::Matrix3d G = gltfToWorld().cast<double>();
    const Eigen::Matrix3d P = G * A;
    const Eigen::Vector3d q = G * M.topRightCorner<3, 1>();
    const Eigen::Matrix3d N = G * A.inverse().transpose();
    const bool mirror = det < 0;
    const std::vector<double>& weights =
        node.weights.empty() ? model_.meshes[size_t(mesh)].weights : node.weights;
    const bool morphed = std::any_of(weights.begin(), weights.end(), [](double w) { return w != 0; });
    bool warned_morph = false;

    const size_t nprim = model_.meshes[size_t(mesh)].primitives.size();
    for (size_t p = 0; p < nprim; ++p) {
      const LocalPrimitive& lp = localPrimitive(mesh, int(p));
      if (!lp.usable) continue;
      if (lp.has_morph_targets && morphed && !warned_morph) {
        warn(where + ": morph target weights ignored, mesh " + std::to_string(mesh) + " is drawn unmorphed");
        warned_morph = true;
      }
      Mesh out;
      out.name = primitiveName(mesh, int(p));
      out.material = model_.meshes[size_t(mesh)].primitives[p].material;
      const size_t n = lp.positions.size() / 3;
      out.positions.resize(n);
      for (size_t i = 0; i < n; ++i) {
        const Eigen::Vector3d v =
            P * Eigen::Vector3d(lp.positions[3 * i], lp.positions[3 * i + 1], lp.positions[3 * i + 2]) + q;
        out.positions[i] = v.cast<float>();
        if (!out.positions[i].allFinite()) {
          fail(where + ": the transformed POSITION element " + std::to_string(i) + " of " + out.name +
               " is not finite");
        }
      }
      out.indices = lp.indices;
      if (mirror) {
        for (size_t t = 0; t + 2 < out.indices.size(); t += 3)
          std::swap(out.indices[t + 1], out.indices[t + 2]);
      }
      if (!lp.normals.empty()) {
        out.normals.resize(n);
        std::vector<char> bad;
        if (lp.has_bad_normals) bad.assign(n, 0);
        for (size_t i = 0; i < n; ++i) {
          const Eigen::Vector3d v =
              N * Eigen::Vector3d(lp.normals[3 * i], lp.normals[3 * i + 1], lp.normals[3 * i + 2]);
          const double len = v.norm();
          if (len > 0 && std::isfinite(len)) {
            out.normals[i] = (v / len).cast<float>();
          } else {
            out.normals[i] = Eigen::Vector3f::Zero();
            if (bad.empty()) bad.assign(n, 0);
            bad[i] = 1;
          }
        }
        if (!bad.empty()) replaceBadNormals(bad, &out);
      }
      out.uv0 = lp.uv0;
      out.uv1 = lp.uv1;
      scene_.meshes.push_back(std::move(out));
    }
  }

  // Zero-length normals -> the normalized sum of the area-weighted normals of the triangles around
  // the vertex (world frame, final winding); +z if the vertex is in no proper triangle.
  static void replaceBadNormals(const std::vector<char>& bad, Mesh* mesh) {
    std::vector<Eigen::Vector3f> acc(mesh->positions.size(), Eigen::Vector3f::Zero());
    for (size_t t = 0; t + 2 < mesh->indices.size(); t += 3) {
      const std::uint32_t a = mesh->indices[t], b = mesh->indices[t + 1], c = mesh->indices[t + 2];
      const Eigen::Vector3f fn =
          (mesh->positions[b] - mesh->positions[a]).cross(mesh->positions[c] - mesh->positions[a]);
      for (std::uint32_t v : {a, b, c}) acc[v] += fn;
    }
    for (size_t i = 0; i < bad.size(); ++i) {
      if (!bad[i]) continue;
      const float len = acc[i].norm();
      mesh->normals[i] = len > 0 ? Eigen::Vector3f(acc[i] / len) : Eigen::Vector3f::UnitZ();
    }
  }

  const tinygltf::Model& model_;
  std::string source_;
  std::vector<std::string>* warnings_;
  bool quantization_ = false;
  Scene scene_;
  std::vector<int> texture_cache_;                               // glTF texture -> scene texture
  std::map<std::pair<int, int>, int> texture_by_image_sampler_;  // (image, sampler) -> scene texture
  std::map<std::pair<int, int>, LocalPrimitive> primitives_;     // (mesh, primitive) -> decoded
  std::map<int, int> skipped_modes_;                             // mode -> distinct primitives skipped
};

// tinygltf image callback. External and data-URI images are decoded here with tinygltf's own stb
// decoder; a failure becomes a warning (the image stays empty, which sceneFromModel reports as a
// missing texture) instead of failing the whole load. Images in bufferViews are decoded after the
// load, once their byte range has been checked against the buffer (tinygltf 2.7 hands over that
// range unchecked).
bool lenientImageLoader(tinygltf::Image* image, const int image_idx, std::string* err, std::string* warn,
                        int /*req_width*/, int /*req_height*/, const unsigned char* bytes, int size, void*) {
  (void)err;
  if (image->bufferView >= 0) return true;
  std::string decode_err, decode_warn;
  if (tinygltf::LoadImageData(image, image_idx, &decode_err, &decode_warn, 0, 0, bytes, size, nullptr)) {
    if (warn && !decode_warn.empty()) *warn += decode_warn;
    return true;
  }
  image->image.clear();
  if (warn)
    *warn += "image[" + std::to_string(image_idx) + "] could not be decoded: " + oneLine(decode_err) + "\n";
  return true;
}

void decodeBufferViewImages(tinygltf::Model* model, std::string* warn) {
  for (size_t i = 0; i < model->images.size(); ++i) {
    tinygltf::Image& image = model->images[i];
    if (image.bufferView < 0 || !image.image.empty()) continue;
    const std::string label =
        "image[" + std::to_string(i) + "] (bufferView " + std::to_string(image.bufferView) + ")";
    if (size_t(image.bufferView) >= model->bufferViews.size()) {
      *warn += label + ": no such bufferView\n";
      continue;
    }
    const tinygltf::BufferView& view = model->bufferViews[size_t(image.bufferView)];
    if (view.buffer < 0 || size_t(view.buffer) >= model->buffers.size() ||
        view.byteOffset + view.byteLength > model->buffers[size_t(view.buffer)].data.size() ||
        view.byteLength == 0 || view.byteLength > size_t(INT32_MAX)) {
      *warn += label + ": the bufferView's byte range lies outside its buffer\n";
      continue;
    }
    const unsigned char* bytes = model->buffers[size_t(view.buffer)].data.data() + view.byteOffset;
    std::string decode_err;
    if (!tinygltf::LoadImageData(&image, int(i), &decode_err, warn, 0, 0, bytes, int(view.byteLength),
                                 nullptr)) {
      image.image.clear();
      *warn += label + " could not be decoded: " + oneLine(decode_err) + "\n";
    }
  }
}

// A clearer message than tinygltf's "Invalid glTF binary." for the common case of a cut-off file.
void checkGlbLength(const std::string& path) {
  std::error_code ec;
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec || size < 12) return;  // tinygltf reports these
  std::ifstream in(path, std::ios::binary);
  unsigned char header[12];
  if (!in.read(reinterpret_cast<char*>(header), 12)) return;
  auto le32 = [&](int at) {
    return std::uint32_t(header[at]) | std::uint32_t(header[at + 1]) << 8 |
           std::uint32_t(header[at + 2]) << 16 | std::uint32_t(header[at + 3]) << 24;
  };
  if (le32(0) == 0x46546C67u && le32(8) > size) {  // magic "glTF"
    throw SceneError(path + ": truncated GLB: its header declares " + std::to_string(le32(8)) +
                     " bytes, the file has " + std::to_string(size));
  }
}

}  // namespace

Scene sceneFromModel(const tinygltf::Model& model, const std::string& source,
                     std::vector<std::string>* warnings) {
  return Converter(model, source, warnings).run();
}

Scene loadGltf(const std::string& path, std::vector<std::string>* warnings) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (ext != ".gltf" && ext != ".glb") {
    throw SceneError(path + ": unsupported file extension " + inQuotes(ext) + ", expected .gltf or .glb");
  }
  const bool binary = ext == ".glb";
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) throw SceneError(path + ": no such file");
  if (binary) checkGlbLength(path);

  tinygltf::TinyGLTF loader;
  loader.SetImageLoader(&lenientImageLoader, nullptr);
  tinygltf::Model model;
  std::string err, warn;
  bool ok = false;
  try {
    ok = binary ? loader.LoadBinaryFromFile(&model, &err, &warn, path)
                : loader.LoadASCIIFromFile(&model, &err, &warn, path);
  } catch (const std::exception& e) {
    throw SceneError(path + ": cannot load " + (binary ? "GLB" : "glTF") + ": " + e.what());
  }
  if (!ok) {
    throw SceneError(path + ": cannot load " + (binary ? "GLB" : "glTF") + ": " +
                     (err.empty() ? std::string("unknown tinygltf error") : oneLine(err)) +
                     (warn.empty() ? "" : " (tinygltf warnings: " + oneLine(warn) + ")"));
  }
  decodeBufferViewImages(&model, &warn);
  if (warnings) {
    if (!err.empty()) warnings->push_back(path + ": tinygltf: " + oneLine(err));
    if (!warn.empty()) warnings->push_back(path + ": tinygltf: " + oneLine(warn));
  }
  return sceneFromModel(model, path, warnings);
}

}  // namespace palsim::scenes
