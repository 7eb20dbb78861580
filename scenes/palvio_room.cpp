// palvio_room: options, the glTF model (geometry converted to glTF's y-up frame, one buffer, decoded
// images) and the two ways out: a Scene through sceneFromModel(), or files through tinygltf's writer.
#include "scenes/palvio_room.h"

#include <unistd.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <sstream>
#include <stdexcept>

#include "scenes/gltf_internal.h"
#include "scenes/palvio_room_internal.h"

namespace palsim::scenes {

void RoomOptions::validate() const {
  if (texture_size < 16 || texture_size > 8192) {
    throw std::invalid_argument("RoomOptions.texture_size must be in [16, 8192] texels, got " +
                                std::to_string(texture_size));
  }
  if (!(detail > 0.0 && detail <= 16.0)) {  // also rejects NaN
    std::ostringstream s;
    s << "RoomOptions.detail must be in (0, 16], got " << detail;
    throw std::invalid_argument(s.str());
  }
}

namespace {
constexpr const char* kBaseName = "palvio_room";  // of the .gltf and .bin files
}  // namespace

namespace room {
namespace {

// Appends raw bytes to the buffer at a 4-byte aligned offset and returns the buffer view.
template <class T>
int addView(tinygltf::Model& model, const std::vector<T>& data, int target) {
  std::vector<unsigned char>& bytes = model.buffers[0].data;
  while (bytes.size() % 4 != 0) bytes.push_back(0);
  tinygltf::BufferView view;
  view.buffer = 0;
  view.byteOffset = bytes.size();
  view.byteLength = data.size() * sizeof(T);
  view.target = target;
  const auto* begin = reinterpret_cast<const unsigned char*>(data.data());
  bytes.insert(bytes.end(), begin, begin + view.byteLength);
  model.bufferViews.push_back(std::move(view));
  return static_cast<int>(model.bufferViews.size()) - 1;
}

int addAccessor(tinygltf::Model& model, int view, int component_type, int type, size_t count) {
  tinygltf::Accessor a;
  a.bufferView = view;
  a.byteOffset = 0;
  a.componentType = component_type;
  a.type = type;
  a.count = count;
  model.accessors.push_back(std::move(a));
  return static_cast<int>(model.accessors.size()) - 1;
}

// World (x, y, z) -> glTF (x, z, -y), the inverse of gltfToWorld().
std::vector<float> toGltf(const std::vector<float>& world) {
  std::vector<float> out(world.size());
  for (size_t i = 0; i < world.size(); i += 3) {
    out[i] = world[i];
    out[i + 1] = world[i + 2];
    out[i + 2] = -world[i + 1];
  }
  return out;
}

void addPrimitive(tinygltf::Model& model, tinygltf::Mesh& mesh, const Primitive& p) {
  const std::vector<float> positions = toGltf(p.positions), normals = toGltf(p.normals);
  const size_t n = positions.size() / 3;
  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  prim.material = p.material;
  const int pos = addAccessor(model, addView(model, positions, TINYGLTF_TARGET_ARRAY_BUFFER),
                              TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, n);
  std::vector<double> lo(3, HUGE_VAL), hi(3, -HUGE_VAL);
  for (size_t i = 0; i < positions.size(); ++i) {
    lo[i % 3] = std::min(lo[i % 3], static_cast<double>(positions[i]));
    hi[i % 3] = std::max(hi[i % 3], static_cast<double>(positions[i]));
  }
  model.accessors[static_cast<size_t>(pos)].minValues = lo;
  model.accessors[static_cast<size_t>(pos)].maxValues = hi;
  prim.attributes["POSITION"] = pos;
  prim.attributes["NORMAL"] = addAccessor(model, addView(model, normals, TINYGLTF_TARGET_ARRAY_BUFFER),
                                          TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC3, n);
  prim.attributes["TEXCOORD_0"] = addAccessor(model, addView(model, p.uvs, TINYGLTF_TARGET_ARRAY_BUFFER),
                                              TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_TYPE_VEC2, n);
  prim.indices = addAccessor(model, addView(model, p.indices, TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER),
                             TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, p.indices.size());
  mesh.primitives.push_back(std::move(prim));
}

}  // namespace

tinygltf::Model buildModel(const RoomOptions& options) {
  options.validate();
  std::vector<TextureImage> textures = buildTextures(options);
  const std::vector<Object> objects = buildGeometry(options);

  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "palsim palvio_room";
  {
    tinygltf::Value::Object params;
    char seed[32];
    std::snprintf(seed, sizeof seed, "0x%016llx", static_cast<unsigned long long>(options.seed));
    params["seed"] = tinygltf::Value(std::string(seed));
    params["texture_size"] = tinygltf::Value(options.texture_size);
    params["detail"] = tinygltf::Value(options.detail);
    tinygltf::Value::Object extras;
    extras["palsim_room_options"] = tinygltf::Value(params);
    model.asset.extras = tinygltf::Value(extras);
  }
  model.buffers.emplace_back();
  model.buffers[0].name = kBaseName;
  model.buffers[0].uri = std::string(kBaseName) + ".bin";

  tinygltf::Sampler sampler;
  sampler.magFilter = TINYGLTF_TEXTURE_FILTER_LINEAR;
  sampler.minFilter = TINYGLTF_TEXTURE_FILTER_LINEAR_MIPMAP_LINEAR;
  sampler.wrapS = TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE;
  sampler.wrapT = TINYGLTF_TEXTURE_WRAP_CLAMP_TO_EDGE;
  model.samplers.push_back(sampler);

  for (int m = 0; m < kMaterialCount; ++m) {
    TextureImage& t = textures[static_cast<size_t>(m)];
    tinygltf::Image image;
    image.name = t.name;
    image.width = t.width;
    image.height = t.height;
    image.component = 4;
    image.bits = 8;
    image.pixel_type = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
    image.image = std::move(t.rgba);
    image.uri = "textures/" + t.name + ".png";
    model.images.push_back(std::move(image));

    tinygltf::Texture texture;
    texture.name = t.name;
    texture.source = m;
    texture.sampler = 0;
    model.textures.push_back(texture);

    tinygltf::Material material;
    material.name = materialName(m);
    material.pbrMetallicRoughness.baseColorFactor = {1.0, 1.0, 1.0, 1.0};
    material.pbrMetallicRoughness.baseColorTexture.index = m;
    material.pbrMetallicRoughness.metallicFactor = 0.0;
    material.pbrMetallicRoughness.roughnessFactor = 1.0;
    material.emissiveFactor = {0.0, 0.0, 0.0};
    if (m == kLamp) {
      material.emissiveFactor = {1.0, 0.97, 0.9};
      material.emissiveTexture.index = m;
    }
    material.doubleSided = false;
    model.materials.push_back(std::move(material));
  }

  model.scenes.emplace_back();
  model.scenes[0].name = kBaseName;
  model.defaultScene = 0;
  for (const Object& obj : objects) {
    tinygltf::Mesh mesh;
    mesh.name = obj.name;
    for (const Primitive& p : obj.primitives) addPrimitive(model, mesh, p);
    model.meshes.push_back(std::move(mesh));
    tinygltf::Node node;
    node.name = obj.name;
    node.mesh = static_cast<int>(model.meshes.size()) - 1;
    model.scenes[0].nodes.push_back(static_cast<int>(model.nodes.size()));
    model.nodes.push_back(std::move(node));
  }
  return model;
}

}  // namespace room

Scene makePalvioRoom(const RoomOptions& options) {
  const tinygltf::Model model = room::buildModel(options);
  return sceneFromModel(model, "builtin:palvio_room", nullptr);
}

namespace {

namespace fs = std::filesystem;

// Writes one image as an RGB PNG through tinygltf's image writer (stb_image_write), into dir.
void writePng(const tinygltf::Image& rgba, const fs::path& dir) {
  tinygltf::Image rgb;
  rgb.width = rgba.width;
  rgb.height = rgba.height;
  rgb.component = 3;
  rgb.bits = 8;
  rgb.pixel_type = TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE;
  rgb.image.resize(static_cast<size_t>(rgba.width) * rgba.height * 3);
  for (size_t i = 0, n = rgb.image.size() / 3; i < n; ++i) {
    rgb.image[3 * i] = rgba.image[4 * i];
    rgb.image[3 * i + 1] = rgba.image[4 * i + 1];
    rgb.image[3 * i + 2] = rgba.image[4 * i + 2];
  }
  const std::string base = dir.string(), filename = rgba.name + ".png";
  tinygltf::FsCallbacks callbacks{&tinygltf::FileExists, &tinygltf::ExpandFilePath, &tinygltf::ReadWholeFile,
                                  &tinygltf::WriteWholeFile, nullptr};
  std::string uri;
  // tinygltf 2.7's WriteImageData reports success even when nothing was written: check the file too.
  const bool ok = tinygltf::WriteImageData(&base, &filename, &rgb, false, &uri, &callbacks);
  std::error_code ec;
  if (!ok || fs::file_size(dir / filename, ec) == 0 || ec) {
    throw std::runtime_error("could not write " + (dir / filename).string());
  }
}

bool replaceable(const fs::path& dir) {
  return fs::is_directory(dir) && (fs::is_empty(dir) || fs::exists(dir / (std::string(kBaseName) + ".gltf")));
}

}  // namespace

void writePalvioRoom(const std::string& dir, const RoomOptions& options) {
  options.validate();
  fs::path target(dir);
  if (target.empty()) throw std::runtime_error("writePalvioRoom: empty directory name");
  if (!target.has_filename()) target = target.parent_path();  // "out/" -> "out"
  const fs::path parent = target.has_parent_path() ? target.parent_path() : fs::path(".");
  const std::string where = "writePalvioRoom: " + target.string() + ": ";
  if (fs::exists(target) && !replaceable(target)) {
    throw std::runtime_error(where + "exists and is not a palvio_room directory; not replacing it");
  }

  static std::atomic<int> counter{0};
  const std::string suffix = std::to_string(::getpid()) + "." + std::to_string(counter++);
  const fs::path tmp = parent / ("." + target.filename().string() + ".tmp." + suffix);
  const fs::path old = parent / ("." + target.filename().string() + ".old." + suffix);
  try {
    fs::create_directories(parent);
    fs::remove_all(tmp);
    fs::create_directories(tmp / "textures");
    tinygltf::Model model = room::buildModel(options);
    room::parallelFor(static_cast<int>(model.images.size()),
                      [&](int i) { writePng(model.images[static_cast<size_t>(i)], tmp / "textures"); });
    // The PNGs exist already: without an image writer tinygltf keeps each image's uri as it is.
    tinygltf::TinyGLTF gltf;
    gltf.SetImageWriter(nullptr, nullptr);
    const fs::path gltf_path = tmp / (std::string(kBaseName) + ".gltf");
    if (!gltf.WriteGltfSceneToFile(&model, gltf_path.string(), /*embedImages=*/false, /*embedBuffers=*/false,
                                   /*prettyPrint=*/true, /*writeBinary=*/false)) {
      throw std::runtime_error("tinygltf could not write " + gltf_path.string());
    }
    if (fs::exists(target)) {
      fs::rename(target, old);
      try {
        fs::rename(tmp, target);
      } catch (...) {
        std::error_code ec;
        fs::rename(old, target, ec);  // put the previous scene back
        throw;
      }
      fs::remove_all(old);
    } else {
      fs::rename(tmp, target);
    }
  } catch (const std::exception& e) {
    std::error_code ec;
    fs::remove_all(tmp, ec);
    throw std::runtime_error(where + e.what());
  }
}

}  // namespace palsim::scenes
