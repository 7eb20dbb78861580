// glTF loader: the Khronos sample models of the shared test data (skipped when absent) and small
// models written by the tests themselves (well-formed and malformed), in .gltf (external and
// data-URI buffers) and .glb containers.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Dense>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "scenes/scene.h"

namespace palsim::scenes {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

constexpr int kUByte = 5121, kUShort = 5123, kUInt = 5125, kFloat = 5126;

#define EXPECT_CONTAINS(haystack, needle)                          \
  EXPECT_NE(std::string(haystack).find(needle), std::string::npos) \
      << "missing '" << (needle) << "' in: " << (haystack)

// ------------------------------------------------------------------------------------------------
// Test data and temp files

fs::path testdataGltf() {
  const char* env = std::getenv("PALSIM_TESTDATA");
  const fs::path root = (env && *env) ? fs::path(env) : fs::path(PALSIM_TESTDATA_DIR);
  return root / "gltf";
}

#define REQUIRE_TESTDATA()                                                                            \
  do {                                                                                                \
    if (!fs::is_directory(testdataGltf())) GTEST_SKIP() << "no glTF test data at " << testdataGltf(); \
  } while (0)

std::vector<std::uint8_t> readBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<std::uint8_t>(std::istreambuf_iterator<char>(in), {});
}

void writeBytes(const fs::path& p, const void* data, size_t size) {
  std::ofstream out(p, std::ios::binary);
  out.write(static_cast<const char*>(data), std::streamsize(size));
  ASSERT_TRUE(out.good()) << p;
}
void writeText(const fs::path& p, const std::string& s) { writeBytes(p, s.data(), s.size()); }

class TempDir {
 public:
  TempDir() {
    static int counter = 0;
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path_ = fs::temp_directory_path() / ("palsim_gltf_" + std::to_string(::getpid()) + "_" +
                                         std::to_string(counter++) + "_" + (info ? info->name() : "x"));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  fs::path operator/(const std::string& name) const { return path_ / name; }

 private:
  fs::path path_;
};

std::string loadError(const std::string& path, std::vector<std::string>* warnings = nullptr) {
  try {
    loadGltf(path, warnings);
  } catch (const SceneError& e) {
    return e.what();
  }
  return "(no error)";
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += x + "\n";
  return s;
}

// ------------------------------------------------------------------------------------------------
// Encoders written for the tests: base64, PNG (stored deflate blocks), GLB.

std::string base64(const std::vector<std::uint8_t>& in) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  for (size_t i = 0; i < in.size(); i += 3) {
    const std::uint32_t b0 = in[i], b1 = i + 1 < in.size() ? in[i + 1] : 0,
                        b2 = i + 2 < in.size() ? in[i + 2] : 0;
    const std::uint32_t v = (b0 << 16) | (b1 << 8) | b2;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < in.size() ? kAlphabet[(v >> 6) & 63] : '=';
    out += i + 2 < in.size() ? kAlphabet[v & 63] : '=';
  }
  return out;
}

std::uint32_t crc32(const std::uint8_t* p, size_t n, std::uint32_t crc = 0) {
  crc = ~crc;
  for (size_t i = 0; i < n; ++i) {
    crc ^= p[i];
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

void putBE32(std::vector<std::uint8_t>* out, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out->push_back(std::uint8_t(v >> s));
}

// PNG of `channels` (1 gray, 2 gray+alpha, 3 RGB, 4 RGBA) with 8 or 16 bits; samples row-major,
// 16-bit samples given as values 0..65535.
std::vector<std::uint8_t> makePng(int w, int h, int channels, int bits,
                                  const std::vector<std::uint32_t>& samples) {
  const int color_type = channels == 1 ? 0 : channels == 2 ? 4 : channels == 3 ? 2 : 6;
  std::vector<std::uint8_t> raw;
  size_t k = 0;
  for (int y = 0; y < h; ++y) {
    raw.push_back(0);  // filter: none
    for (int i = 0; i < w * channels; ++i) {
      const std::uint32_t v = samples[k++];
      if (bits == 16) raw.push_back(std::uint8_t(v >> 8));
      raw.push_back(std::uint8_t(v));
    }
  }
  std::vector<std::uint8_t> z = {0x78, 0x01};
  for (size_t off = 0; off < raw.size() || off == 0; off += 65535) {
    const size_t n = std::min<size_t>(65535, raw.size() - off);
    z.push_back(off + n >= raw.size() ? 1 : 0);
    z.insert(z.end(), {std::uint8_t(n), std::uint8_t(n >> 8), std::uint8_t(~n), std::uint8_t(~n >> 8)});
    z.insert(z.end(), raw.begin() + std::ptrdiff_t(off), raw.begin() + std::ptrdiff_t(off + n));
    if (raw.empty()) break;
  }
  std::uint32_t a = 1, b = 0;
  for (std::uint8_t c : raw) {
    a = (a + c) % 65521;
    b = (b + a) % 65521;
  }
  putBE32(&z, (b << 16) | a);
  std::vector<std::uint8_t> png = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  auto chunk = [&](const char* type, const std::vector<std::uint8_t>& data) {
    putBE32(&png, std::uint32_t(data.size()));
    std::vector<std::uint8_t> body(type, type + 4);
    body.insert(body.end(), data.begin(), data.end());
    png.insert(png.end(), body.begin(), body.end());
    putBE32(&png, crc32(body.data(), body.size()));
  };
  std::vector<std::uint8_t> ihdr;
  putBE32(&ihdr, std::uint32_t(w));
  putBE32(&ihdr, std::uint32_t(h));
  ihdr.insert(ihdr.end(), {std::uint8_t(bits), std::uint8_t(color_type), 0, 0, 0});
  chunk("IHDR", ihdr);
  chunk("IDAT", z);
  chunk("IEND", {});
  return png;
}

void putLE32(std::vector<std::uint8_t>* out, std::uint32_t v) {
  for (int s = 0; s < 32; s += 8) out->push_back(std::uint8_t(v >> s));
}

std::vector<std::uint8_t> makeGlb(const std::string& json_text, const std::vector<std::uint8_t>& bin) {
  std::string js = json_text;
  while (js.size() % 4) js += ' ';
  std::vector<std::uint8_t> b = bin;
  while (b.size() % 4) b.push_back(0);
  std::vector<std::uint8_t> out;
  putLE32(&out, 0x46546C67);  // "glTF"
  putLE32(&out, 2);
  putLE32(&out, std::uint32_t(12 + 8 + js.size() + (b.empty() ? 0 : 8 + b.size())));
  putLE32(&out, std::uint32_t(js.size()));
  putLE32(&out, 0x4E4F534A);  // "JSON"
  out.insert(out.end(), js.begin(), js.end());
  if (!b.empty()) {
    putLE32(&out, std::uint32_t(b.size()));
    putLE32(&out, 0x004E4942);  // "BIN\0"
    out.insert(out.end(), b.begin(), b.end());
  }
  return out;
}

// ------------------------------------------------------------------------------------------------
// A glTF model under construction: JSON plus one binary buffer.

class ModelBuilder {
 public:
  ModelBuilder() {
    j_ = json::object();
    j_["asset"] = {{"version", "2.0"}};
    for (const char* key : {"buffers", "bufferViews", "accessors", "meshes", "nodes", "materials"}) {
      j_[key] = json::array();
    }
    j_["scenes"] = json::array({json{{"nodes", json::array()}}});
    j_["scene"] = 0;
  }

  json& j() { return j_; }
  std::vector<std::uint8_t>& bin() { return bin_; }

  int view(const void* data, size_t bytes, int stride = 0) {
    while (bin_.size() % 4) bin_.push_back(0);
    const size_t offset = bin_.size();
    const auto* p = static_cast<const std::uint8_t*>(data);
    bin_.insert(bin_.end(), p, p + bytes);
    json v = {{"buffer", 0}, {"byteOffset", offset}, {"byteLength", bytes}};
    if (stride) v["byteStride"] = stride;
    j_["bufferViews"].push_back(v);
    return int(j_["bufferViews"].size()) - 1;
  }
  int accessor(int view_index, int component_type, size_t count, const std::string& type, size_t offset = 0,
               bool normalized = false) {
    json a = {{"componentType", component_type}, {"count", count}, {"type", type}};
    if (view_index >= 0) a["bufferView"] = view_index;
    if (offset) a["byteOffset"] = offset;
    if (normalized) a["normalized"] = true;
    j_["accessors"].push_back(a);
    return int(j_["accessors"].size()) - 1;
  }
  template <typename T>
  int data(const std::vector<T>& v, int component_type, const std::string& type, bool normalized = false) {
    const size_t per = type == "SCALAR" ? 1 : size_t(type.back() - '0');
    return accessor(view(v.data(), v.size() * sizeof(T)), component_type, v.size() / per, type, 0,
                    normalized);
  }
  int mesh(const std::string& name, const json& primitives) {
    j_["meshes"].push_back({{"name", name}, {"primitives", primitives}});
    return int(j_["meshes"].size()) - 1;
  }
  int node(json n, bool root = true) {
    j_["nodes"].push_back(std::move(n));
    const int index = int(j_["nodes"].size()) - 1;
    if (root) j_["scenes"][0]["nodes"].push_back(index);
    return index;
  }

  // Writes name.gltf (+ name.bin) / name.gltf with a data URI / name.glb; returns the model's path.
  std::string writeGltf(const TempDir& dir, const std::string& name) {
    json j = j_;
    if (!bin_.empty())
      j["buffers"] = json::array({json{{"uri", name + ".bin"}, {"byteLength", bin_.size()}}});
    writeBytes(dir / (name + ".bin"), bin_.data(), bin_.size());
    writeText(dir / (name + ".gltf"), j.dump(1));
    return (dir / (name + ".gltf")).string();
  }
  std::string writeEmbedded(const TempDir& dir, const std::string& name) {
    json j = j_;
    j["buffers"] = json::array(
        {json{{"uri", "data:application/octet-stream;base64," + base64(bin_)}, {"byteLength", bin_.size()}}});
    writeText(dir / (name + ".gltf"), j.dump(1));
    return (dir / (name + ".gltf")).string();
  }
  std::string writeGlb(const TempDir& dir, const std::string& name) {
    json j = j_;
    j["buffers"] = json::array({json{{"byteLength", bin_.size()}}});
    const std::vector<std::uint8_t> glb = makeGlb(j.dump(), bin_);
    writeBytes(dir / (name + ".glb"), glb.data(), glb.size());
    return (dir / (name + ".glb")).string();
  }

 private:
  json j_;
  std::vector<std::uint8_t> bin_;
};

// A unit quad in the glTF xy plane (z = 0), normals +z, TEXCOORD_0, 16-bit indices, one material,
// one root node. Accessors: 0 POSITION, 1 NORMAL, 2 TEXCOORD_0, 3 indices.
ModelBuilder quadModel() {
  ModelBuilder b;
  const int pos = b.data<float>({0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0}, kFloat, "VEC3");
  const int nrm = b.data<float>({0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1}, kFloat, "VEC3");
  const int uv = b.data<float>({0, 1, 1, 1, 1, 0, 0, 0}, kFloat, "VEC2");
  const int idx = b.data<std::uint16_t>({0, 1, 2, 0, 2, 3}, kUShort, "SCALAR");
  b.j()["materials"].push_back(
      {{"name", "paint"}, {"pbrMetallicRoughness", {{"baseColorFactor", {0.5, 0.25, 1, 1}}}}});
  b.mesh("quad", json::array({json{{"attributes", {{"POSITION", pos}, {"NORMAL", nrm}, {"TEXCOORD_0", uv}}},
                                   {"indices", idx},
                                   {"material", 0}}}));
  b.node({{"mesh", 0}});
  return b;
}

// Adds an image (external file `uri` in the model directory, written by the caller), a texture
// and makes material 0 use it as base colour.
void addTexture(ModelBuilder* b, const std::string& uri, json sampler = nullptr) {
  b->j()["images"] = json::array({json{{"uri", uri}}});
  json tex = {{"source", 0}};
  if (!sampler.is_null()) {
    b->j()["samplers"] = json::array({sampler});
    tex["sampler"] = 0;
  }
  b->j()["textures"] = json::array({tex});
  b->j()["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {{"index", 0}};
}

Eigen::Vector3f toWorld(float x, float y, float z) { return gltfToWorld() * Eigen::Vector3f(x, y, z); }

Eigen::Vector3f geometricNormal(const Mesh& m, size_t t) {
  const Eigen::Vector3f a = m.positions[m.indices[3 * t]], b = m.positions[m.indices[3 * t + 1]],
                        c = m.positions[m.indices[3 * t + 2]];
  return (b - a).cross(c - a).normalized();
}

// ================================================================================================
// Synthetic, well-formed models

TEST(GltfLoader, QuadInAllThreeContainers) {
  TempDir dir;
  ModelBuilder b = quadModel();
  for (const std::string& path :
       {b.writeGltf(dir, "quad"), b.writeEmbedded(dir, "quad_embedded"), b.writeGlb(dir, "quad_binary")}) {
    SCOPED_TRACE(path);
    std::vector<std::string> warnings;
    const Scene s = loadGltf(path, &warnings);
    EXPECT_TRUE(warnings.empty()) << joined(warnings);
    EXPECT_EQ(s.name, path);
    ASSERT_EQ(s.meshes.size(), 1u);
    const Mesh& m = s.meshes[0];
    EXPECT_EQ(m.name, "mesh 0 'quad' primitive 0");
    EXPECT_EQ(s.triangleCount(), 2u);
    EXPECT_EQ(m.indices, (std::vector<std::uint32_t>{0, 1, 2, 0, 2, 3}));
    ASSERT_EQ(m.positions.size(), 4u);
    // glTF (x, y, z) -> world (x, -z, y): the quad stands in the world xz plane.
    EXPECT_TRUE(m.positions[2].isApprox(Eigen::Vector3f(1, 0, 1)));
    EXPECT_TRUE(m.positions[3].isApprox(Eigen::Vector3f(0, 0, 1)));
    ASSERT_EQ(m.normals.size(), 4u);
    EXPECT_TRUE(m.normals[0].isApprox(Eigen::Vector3f(0, -1, 0)));
    EXPECT_TRUE(geometricNormal(m, 0).isApprox(m.normals[0]));
    ASSERT_EQ(m.uv0.size(), 4u);
    EXPECT_TRUE(m.uv0[1].isApprox(Eigen::Vector2f(1, 1)));
    EXPECT_TRUE(m.uv1.empty());
    ASSERT_EQ(s.materials.size(), 1u);
    EXPECT_EQ(m.material, 0);
    EXPECT_EQ(s.materials[0].name, "paint");
    EXPECT_TRUE(s.materials[0].base_color_factor.isApprox(Eigen::Vector4f(0.5f, 0.25f, 1, 1)));
    EXPECT_EQ(s.materials[0].base_color.texture, -1);
    EXPECT_FALSE(s.materials[0].double_sided);  // glTF default
    EXPECT_TRUE(s.boundsMin().isApprox(Eigen::Vector3f(0, 0, 0)));
    EXPECT_TRUE(s.boundsMax().isApprox(Eigen::Vector3f(1, 0, 1)));
  }
}

// Hierarchy: parent (matrix: translation) -> child (TRS) -> mesh; the same mesh instanced by a
// second root node. World = gltfToWorld * M_parent * M_child * p.
TEST(GltfLoader, NodeHierarchyComposesParentToChild) {
  TempDir dir;
  ModelBuilder b = quadModel();
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  const int child = b.node({{"mesh", 0},
                            {"translation", {0.5, -1, 2}},
                            {"rotation", {q.x(), q.y(), q.z(), q.w()}},
                            {"scale", {2, 3, 0.5}}},
                           false);
  // Column-major matrix: translation (10, 20, 30) in the last column.
  b.node({{"children", {child}}, {"matrix", {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 10, 20, 30, 1}}});
  const Scene s = loadGltf(b.writeGltf(dir, "tree"));
  ASSERT_EQ(s.meshes.size(), 2u);  // node 0 (identity) and node 2 -> node 1
  Eigen::Affine3d child_m = Eigen::Translation3d(0.5, -1, 2) * q * Eigen::Scaling(2.0, 3.0, 0.5);
  const Eigen::Affine3d world_m = Eigen::Translation3d(10, 20, 30) * child_m;
  const Eigen::Vector3d corners[4] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector3f expected = gltfToWorld() * (world_m * corners[i]).cast<float>();
    EXPECT_LT((s.meshes[1].positions[size_t(i)] - expected).norm(), 1e-5) << i;
    EXPECT_TRUE(s.meshes[0].positions[size_t(i)].isApprox(gltfToWorld() * corners[i].cast<float>()));
  }
  // Normals: inverse transpose of the linear part, then normalized; here they match the faces.
  const Eigen::Vector3f n =
      (gltfToWorld() * (world_m.linear().inverse().transpose() * Eigen::Vector3d::UnitZ()).cast<float>())
          .normalized();
  EXPECT_LT((s.meshes[1].normals[0] - n).norm(), 1e-5);
  EXPECT_LT((geometricNormal(s.meshes[1], 0) - n).norm(), 1e-5);
  EXPECT_EQ(s.meshes[0].name, s.meshes[1].name);
}

// Mirror transforms (det < 0) flip the winding; the normal of a slanted triangle under a
// non-uniform scale follows the inverse transpose and stays equal to the geometric normal.
TEST(GltfLoader, MirrorAndNonUniformScaleKeepNormalsOutward) {
  TempDir dir;
  ModelBuilder b;
  const Eigen::Vector3f a(1, 0, 0), c(0, 1, 0), d(0, 0, 1);
  const Eigen::Vector3f n = (c - a).cross(d - a).normalized();
  const int pos =
      b.data<float>({a.x(), a.y(), a.z(), c.x(), c.y(), c.z(), d.x(), d.y(), d.z()}, kFloat, "VEC3");
  const int nrm =
      b.data<float>({n.x(), n.y(), n.z(), n.x(), n.y(), n.z(), n.x(), n.y(), n.z()}, kFloat, "VEC3");
  b.mesh("slanted", json::array({json{{"attributes", {{"POSITION", pos}, {"NORMAL", nrm}}}}}));
  b.node({{"mesh", 0}, {"scale", {-2, 1, 0.25}}});  // mirror
  b.node({{"mesh", 0}, {"scale", {3, 1, 1}}});      // non-uniform, no mirror
  b.node({{"mesh", 0}, {"matrix", {1, 0, 0, 0, 0, -1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}}});  // mirror y
  const Scene s = loadGltf(b.writeGltf(dir, "mirror"));
  ASSERT_EQ(s.meshes.size(), 3u);
  EXPECT_EQ(s.meshes[0].indices, (std::vector<std::uint32_t>{0, 2, 1}));
  EXPECT_EQ(s.meshes[1].indices, (std::vector<std::uint32_t>{0, 1, 2}));
  EXPECT_EQ(s.meshes[2].indices, (std::vector<std::uint32_t>{0, 2, 1}));
  for (const Mesh& m : s.meshes) {
    SCOPED_TRACE(m.name);
    EXPECT_NEAR(m.normals[0].norm(), 1.f, 1e-6);
    EXPECT_GT(geometricNormal(m, 0).dot(m.normals[0]), 0.99999f);
  }
}

TEST(GltfLoader, InterleavedOffsetsAndNormalizedTexcoords) {
  TempDir dir;
  ModelBuilder b;
  // Interleaved vertex: position (3 floats) + uv as 2 unsigned shorts, stride 16 -> padded to 20.
  struct Vertex {
    float p[3];
    std::uint16_t uv[2];
    std::uint8_t pad[4];
  };
  static_assert(sizeof(Vertex) == 20);
  const std::vector<std::uint8_t> junk(8, 0xAB);
  b.view(junk.data(), junk.size());  // bufferView 0: makes the next view's byteOffset non-zero
  std::vector<Vertex> verts = {{{0, 0, 0}, {0, 65535}, {}},
                               {{2, 0, 0}, {65535, 65535}, {}},
                               {{0, 2, 0}, {0, 0}, {}},
                               {{2, 2, 0}, {32768, 16384}, {}}};
  std::vector<std::uint8_t> bytes(12, 0xCD);  // 12 leading bytes skipped through the accessor offsets
  bytes.resize(12 + verts.size() * sizeof(Vertex));
  std::memcpy(bytes.data() + 12, verts.data(), verts.size() * sizeof(Vertex));
  const int v = b.view(bytes.data(), bytes.size(), 20);
  const int pos = b.accessor(v, kFloat, 4, "VEC3", 12);
  const int uv = b.accessor(v, kUShort, 4, "VEC2", 24, true);
  const std::vector<std::uint8_t> uv8 = {0, 255, 255, 255, 0, 0, 128, 51};
  const int uv1 = b.accessor(b.view(uv8.data(), uv8.size()), kUByte, 4, "VEC2", 0, true);
  const int idx = b.data<std::uint8_t>({0, 1, 2, 2, 1, 3}, kUByte, "SCALAR");
  b.mesh("interleaved",
         json::array({json{{"attributes", {{"POSITION", pos}, {"TEXCOORD_0", uv}, {"TEXCOORD_1", uv1}}},
                           {"indices", idx}}}));
  b.node({{"mesh", 0}});
  for (const std::string& path : {b.writeGltf(dir, "inter"), b.writeGlb(dir, "inter")}) {
    SCOPED_TRACE(path);
    const Scene s = loadGltf(path);
    ASSERT_EQ(s.meshes.size(), 1u);
    const Mesh& m = s.meshes[0];
    ASSERT_EQ(m.positions.size(), 4u);
    EXPECT_TRUE(m.positions[3].isApprox(toWorld(2, 2, 0)));
    EXPECT_TRUE(m.positions[1].isApprox(toWorld(2, 0, 0)));
    ASSERT_EQ(m.uv0.size(), 4u);
    EXPECT_NEAR(m.uv0[0].y(), 1.f, 1e-7);
    EXPECT_NEAR(m.uv0[3].x(), 32768.f / 65535.f, 1e-7);
    EXPECT_NEAR(m.uv0[3].y(), 16384.f / 65535.f, 1e-7);
    ASSERT_EQ(m.uv1.size(), 4u);
    EXPECT_NEAR(m.uv1[3].x(), 128.f / 255.f, 1e-7);
    EXPECT_NEAR(m.uv1[3].y(), 51.f / 255.f, 1e-7);
    EXPECT_EQ(m.indices, (std::vector<std::uint32_t>{0, 1, 2, 2, 1, 3}));
  }
}

// Sparse accessors: on top of a bufferView, and without one (zeros + substituted values).
TEST(GltfLoader, SparseAccessors) {
  TempDir dir;
  ModelBuilder b;
  const int base = b.data<float>({0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0}, kFloat, "VEC3");
  const std::vector<std::uint8_t> sidx = {1, 3};
  const std::vector<float> svals = {5, 0, 0, 5, 5, 0};
  const int iv = b.view(sidx.data(), sidx.size());
  const int vv = b.view(svals.data(), svals.size() * sizeof(float));
  b.j()["accessors"][size_t(base)]["sparse"] = {{"count", 2},
                                                {"indices", {{"bufferView", iv}, {"componentType", kUByte}}},
                                                {"values", {{"bufferView", vv}}}};
  const int zeros = b.accessor(-1, kFloat, 4, "VEC3");
  const std::vector<std::uint16_t> zidx = {2};
  const std::vector<float> zvals = {0.f, 0.f, 1.f};
  b.j()["accessors"][size_t(zeros)]["sparse"] = {
      {"count", 1},
      {"indices", {{"bufferView", b.view(zidx.data(), 2)}, {"componentType", kUShort}}},
      {"values", {{"bufferView", b.view(zvals.data(), 12)}}}};
  const int idx = b.data<std::uint32_t>({0, 1, 2, 2, 1, 3}, kUInt, "SCALAR");
  b.mesh("sparse", json::array({json{{"attributes", {{"POSITION", base}}}, {"indices", idx}},
                                json{{"attributes", {{"POSITION", zeros}}}, {"indices", idx}}}));
  b.node({{"mesh", 0}});
  const Scene s = loadGltf(b.writeEmbedded(dir, "sparse"));
  ASSERT_EQ(s.meshes.size(), 2u);
  const auto& p = s.meshes[0].positions;
  EXPECT_TRUE(p[0].isApprox(toWorld(0, 0, 0)));
  EXPECT_TRUE(p[1].isApprox(toWorld(5, 0, 0)));  // substituted
  EXPECT_TRUE(p[2].isApprox(toWorld(0, 1, 0)));
  EXPECT_TRUE(p[3].isApprox(toWorld(5, 5, 0)));  // substituted
  const auto& z = s.meshes[1].positions;
  EXPECT_TRUE(z[0].isZero());
  EXPECT_TRUE(z[1].isZero());
  EXPECT_TRUE(z[2].isApprox(toWorld(0, 0, 1)));
  EXPECT_TRUE(z[3].isZero());
}

TEST(GltfLoader, StripsFansAndNonIndexed) {
  TempDir dir;
  ModelBuilder b;
  const int pos = b.data<float>({0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0, 0, 2, 0}, kFloat, "VEC3");
  const int strip = b.data<std::uint16_t>({0, 1, 2, 3, 3, 4}, kUShort, "SCALAR");  // 3,3: degenerate joints
  b.mesh("modes",
         json::array({json{{"attributes", {{"POSITION", pos}}}, {"indices", strip}, {"mode", 5}},
                      json{{"attributes", {{"POSITION", pos}}}, {"mode", 6}},
                      json{{"attributes",
                            {{"POSITION", b.data<float>({0, 0, 0, 1, 0, 0, 0, 1, 0}, kFloat, "VEC3")}}}}}));
  b.node({{"mesh", 0}});
  const Scene s = loadGltf(b.writeGltf(dir, "modes"));
  ASSERT_EQ(s.meshes.size(), 3u);
  // Strip: i = 0 {v0 v1 v2}; odd i = 1 {v1, v3, v2}; i = 2 {v2 v3 v4} = (2 3 3) and i = 3
  // {v3 v5 v4} = (3 4 3) are degenerate and dropped.
  EXPECT_EQ(s.meshes[0].indices, (std::vector<std::uint32_t>{0, 1, 2, 1, 3, 2}));
  // Fan over 0..4: {v1, v2, v0}, {v2, v3, v0}, {v3, v4, v0}.
  EXPECT_EQ(s.meshes[1].indices, (std::vector<std::uint32_t>{1, 2, 0, 2, 3, 0, 3, 4, 0}));
  EXPECT_EQ(s.meshes[2].indices, (std::vector<std::uint32_t>{0, 1, 2}));
  EXPECT_EQ(s.triangleCount(), 6u);
}

TEST(GltfLoader, NonTrianglePrimitivesAreSkippedWithOneWarningPerMode) {
  TempDir dir;
  ModelBuilder b = quadModel();
  json prims = b.j()["meshes"][0]["primitives"];
  json lines = prims[0];
  lines["mode"] = 1;
  json points = prims[0];
  points["mode"] = 0;
  prims.push_back(lines);
  prims.push_back(points);
  prims.push_back(lines);
  b.mesh("mixed", prims);
  b.node({{"mesh", 1}});
  b.node({{"mesh", 1}});  // a second instance does not count the primitives again
  std::vector<std::string> warnings;
  const Scene s = loadGltf(b.writeGltf(dir, "lines"), &warnings);
  EXPECT_EQ(s.meshes.size(), 3u);  // the quad, and the triangles of mesh 1 twice
  EXPECT_EQ(s.triangleCount(), 6u);
  ASSERT_EQ(warnings.size(), 2u) << joined(warnings);
  EXPECT_CONTAINS(joined(warnings), "skipped 1 primitive(s) with mode POINTS (0)");
  EXPECT_CONTAINS(joined(warnings), "skipped 2 primitive(s) with mode LINES (1)");
  EXPECT_CONTAINS(warnings[0], "lines.gltf");
}

TEST(GltfLoader, MaterialsTexturesAndSamplers) {
  TempDir dir;
  ModelBuilder b = quadModel();
  // 2x1 RGB image: red, blue.
  const std::vector<std::uint8_t> png = makePng(2, 1, 3, 8, {255, 0, 0, 0, 0, 255});
  writeBytes(dir / "rgb.png", png.data(), png.size());
  addTexture(&b, "rgb.png", {{"magFilter", 9728}, {"minFilter", 9985}, {"wrapS", 33071}, {"wrapT", 33648}});
  // A second texture on the same image and sampler shares the Scene texture.
  b.j()["textures"].push_back({{"source", 0}, {"sampler", 0}});
  json& mat = b.j()["materials"][0];
  mat["emissiveFactor"] = {0.5, 1.0, 0.25};
  mat["emissiveTexture"] = {{"index", 1}, {"texCoord", 1}};
  mat["doubleSided"] = true;
  mat["extensions"] = {{"KHR_materials_emissive_strength", {{"emissiveStrength", 4.0}}}};
  b.j()["extensionsUsed"] = {"KHR_materials_emissive_strength"};
  std::vector<std::string> warnings;
  const Scene s = loadGltf(b.writeGltf(dir, "tex"), &warnings);
  EXPECT_TRUE(warnings.empty()) << joined(warnings);
  ASSERT_EQ(s.textures.size(), 1u);
  const Texture& t = s.textures[0];
  EXPECT_EQ(t.name(), "rgb.png");
  EXPECT_EQ(t.width(), 2);
  EXPECT_EQ(t.height(), 1);
  EXPECT_EQ(t.rgba(), (std::vector<std::uint8_t>{255, 0, 0, 255, 0, 0, 255, 255}));
  EXPECT_EQ(t.sampler().mag_filter, FilterMode::kNearest);
  EXPECT_EQ(t.sampler().min_filter, FilterMode::kLinear);
  EXPECT_TRUE(t.sampler().mipmaps);
  EXPECT_EQ(t.sampler().mip_filter, FilterMode::kNearest);
  EXPECT_EQ(t.sampler().wrap_s, WrapMode::kClampToEdge);
  EXPECT_EQ(t.sampler().wrap_t, WrapMode::kMirroredRepeat);
  const Material& m = s.materials[0];
  EXPECT_EQ(m.base_color.texture, 0);
  EXPECT_EQ(m.base_color.texcoord, 0);
  EXPECT_TRUE(m.base_color.uv_transform.isIdentity());
  EXPECT_EQ(m.emissive.texture, 0);
  EXPECT_EQ(m.emissive.texcoord, 1);
  EXPECT_TRUE(m.emissive_factor.isApprox(Eigen::Vector3f(2, 4, 1)));
  EXPECT_TRUE(m.double_sided);
  // Sampling the red texel in linear colour.
  EXPECT_TRUE(t.sample({0.25f, 0.5f}, -1.f).isApprox(Eigen::Vector4f(1, 0, 0, 1)));
}

TEST(GltfLoader, SamplerCodes) {
  struct Case {
    int min_filter;
    FilterMode min;
    bool mipmaps;
    FilterMode mip;
  };
  constexpr FilterMode N = FilterMode::kNearest, L = FilterMode::kLinear;
  const std::vector<Case> cases = {{9728, N, false, N}, {9729, L, false, N}, {9984, N, true, N},
                                   {9985, L, true, N},  {9986, N, true, L},  {9987, L, true, L}};
  TempDir dir;
  const std::vector<std::uint8_t> png = makePng(1, 1, 4, 8, {1, 2, 3, 4});
  writeBytes(dir / "px.png", png.data(), png.size());
  for (const Case& c : cases) {
    ModelBuilder b = quadModel();
    addTexture(&b, "px.png", {{"minFilter", c.min_filter}, {"magFilter", 9729}});
    const Scene s = loadGltf(b.writeGltf(dir, "sampler" + std::to_string(c.min_filter)));
    ASSERT_EQ(s.textures.size(), 1u);
    const Sampler& sm = s.textures[0].sampler();
    EXPECT_EQ(sm.min_filter, c.min) << c.min_filter;
    EXPECT_EQ(sm.mipmaps, c.mipmaps) << c.min_filter;
    if (c.mipmaps) {
      EXPECT_EQ(sm.mip_filter, c.mip) << c.min_filter;
    }
    EXPECT_EQ(sm.mag_filter, L);
    EXPECT_EQ(sm.wrap_s, WrapMode::kRepeat);  // glTF default
  }
  // No sampler at all: repeat, linear, trilinear.
  ModelBuilder b = quadModel();
  addTexture(&b, "px.png");
  const Scene s = loadGltf(b.writeGltf(dir, "nosampler"));
  const Sampler& sm = s.textures[0].sampler();
  EXPECT_EQ(sm.wrap_s, WrapMode::kRepeat);
  EXPECT_EQ(sm.wrap_t, WrapMode::kRepeat);
  EXPECT_EQ(sm.mag_filter, L);
  EXPECT_EQ(sm.min_filter, L);
  EXPECT_TRUE(sm.mipmaps);
  EXPECT_EQ(sm.mip_filter, L);
}

// Gray, gray + alpha, RGB, RGBA; 8 and 16 bits (16 -> high byte); external and in a GLB bufferView.
TEST(GltfLoader, ImageFormatsBecomeRgba8) {
  struct Case {
    int channels, bits;
    std::vector<std::uint32_t> samples;
    std::vector<std::uint8_t> rgba;
  };
  const std::vector<Case> cases = {
      {1, 8, {7, 200}, {7, 7, 7, 255, 200, 200, 200, 255}},
      {2, 8, {7, 30, 200, 40}, {7, 7, 7, 30, 200, 200, 200, 40}},
      {3, 8, {1, 2, 3, 4, 5, 6}, {1, 2, 3, 255, 4, 5, 6, 255}},
      {4, 8, {1, 2, 3, 4, 5, 6, 7, 8}, {1, 2, 3, 4, 5, 6, 7, 8}},
      {3,
       16,
       {0x1234, 0xFF00, 0x00FF, 0xABCD, 0x8000, 0x7FFF},
       {0x12, 0xFF, 0x00, 255, 0xAB, 0x80, 0x7F, 255}},
      {4, 16, {0xFFFF, 0, 0x0100, 0x8080, 1, 2, 3, 0xFEFF}, {0xFF, 0, 1, 0x80, 0, 0, 0, 0xFE}},
  };
  TempDir dir;
  for (size_t k = 0; k < cases.size(); ++k) {
    const Case& c = cases[k];
    SCOPED_TRACE("channels " + std::to_string(c.channels) + " bits " + std::to_string(c.bits));
    const std::vector<std::uint8_t> png = makePng(2, 1, c.channels, c.bits, c.samples);
    const std::string name = "img" + std::to_string(k);
    writeBytes(dir / (name + ".png"), png.data(), png.size());
    ModelBuilder b = quadModel();
    addTexture(&b, name + ".png");
    const Scene external = loadGltf(b.writeGltf(dir, name));
    ASSERT_EQ(external.textures.size(), 1u);
    EXPECT_EQ(external.textures[0].rgba(), c.rgba);
    // The same image inside the GLB's binary chunk.
    ModelBuilder g = quadModel();
    const int view = g.view(png.data(), png.size());
    g.j()["images"] = json::array({json{{"bufferView", view}, {"mimeType", "image/png"}}});
    g.j()["textures"] = json::array({json{{"source", 0}}});
    g.j()["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {{"index", 0}};
    std::vector<std::string> warnings;
    const Scene binary = loadGltf(g.writeGlb(dir, name), &warnings);
    EXPECT_TRUE(warnings.empty()) << joined(warnings);
    ASSERT_EQ(binary.textures.size(), 1u);
    EXPECT_EQ(binary.textures[0].rgba(), c.rgba);
  }
}

// KHR_texture_transform: uv' = T(offset) R(rotation) S(scale) (u, v, 1), R = [c s; -s c] (see the
// TextureTransformTest sample below for the sense of rotation), texCoord override.
TEST(GltfLoader, TextureTransformMatrix) {
  TempDir dir;
  const std::vector<std::uint8_t> png = makePng(1, 1, 3, 8, {9, 9, 9});
  writeBytes(dir / "px.png", png.data(), png.size());
  ModelBuilder b = quadModel();
  addTexture(&b, "px.png");
  b.j()["extensionsUsed"] = {"KHR_texture_transform"};
  const double ox = 0.25, oy = -0.5, rot = 0.6, sx = 2, sy = 0.5;
  b.j()["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["extensions"] = {
      {"KHR_texture_transform",
       {{"offset", {ox, oy}}, {"rotation", rot}, {"scale", {sx, sy}}, {"texCoord", 1}}}};
  const Scene s = loadGltf(b.writeGltf(dir, "tt"));
  const TextureRef& ref = s.materials[0].base_color;
  EXPECT_EQ(ref.texture, 0);
  EXPECT_EQ(ref.texcoord, 1);  // overridden by the extension
  Eigen::Matrix3f expected;
  const float c = float(std::cos(rot)), sn = float(std::sin(rot));
  expected << float(sx) * c, float(sy) * sn, float(ox),  //
      -float(sx) * sn, float(sy) * c, float(oy),         //
      0, 0, 1;
  EXPECT_TRUE(ref.uv_transform.isApprox(expected, 1e-6f)) << ref.uv_transform;
  // Applied to uv = (1, 0): scale -> (2, 0), rotate -> (2c, -2s), offset.
  const Eigen::Vector3f uv = ref.uv_transform * Eigen::Vector3f(1, 0, 1);
  EXPECT_NEAR(uv.x(), 2 * c + ox, 1e-6);
  EXPECT_NEAR(uv.y(), -2 * sn + oy, 1e-6);
}

TEST(GltfLoader, DefaultSceneAndSceneLessFiles) {
  TempDir dir;
  ModelBuilder b = quadModel();
  b.node({{"mesh", 0}, {"translation", {5, 0, 0}}}, false);  // node 1, not in scene 0
  b.j()["scenes"].push_back({{"nodes", {1}}});
  b.j()["scene"] = 1;
  Scene s = loadGltf(b.writeGltf(dir, "scene1"));
  ASSERT_EQ(s.meshes.size(), 1u);
  EXPECT_NEAR(s.boundsMin().x(), 5.f, 1e-6);
  // Without "scenes": every root node.
  b.j().erase("scenes");
  b.j().erase("scene");
  s = loadGltf(b.writeGltf(dir, "noscene"));
  EXPECT_EQ(s.meshes.size(), 2u);
}

// ================================================================================================
// Malformed files: every error names the file and the element.

TEST(GltfLoaderErrors, FileLevel) {
  TempDir dir;
  const std::string obj = (dir / "model.obj").string();
  writeText(obj, "v 0 0 0\n");
  std::string e = loadError(obj);
  EXPECT_CONTAINS(e, "model.obj");
  EXPECT_CONTAINS(e, ".gltf or .glb");
  e = loadError((dir / "absent.gltf").string());
  EXPECT_CONTAINS(e, "absent.gltf");
  // Bad JSON.
  writeText(dir / "bad.gltf", "{\"asset\": {\"version\": \"2.0\"}, \"nodes\": [ {\"mesh\": 0 ]");
  e = loadError((dir / "bad.gltf").string());
  EXPECT_CONTAINS(e, "bad.gltf");
  // tinygltf's message: nlohmann::json's "parse error ..." (or tinygltf's own "... JSON ...").
  EXPECT_TRUE(e.find("parse error") != std::string::npos || e.find("JSON") != std::string::npos) << e;
  // Not JSON at all.
  writeText(dir / "text.gltf", "hello");
  EXPECT_CONTAINS(loadError((dir / "text.gltf").string()), "text.gltf");
}

TEST(GltfLoaderErrors, TruncatedGlb) {
  TempDir dir;
  ModelBuilder b = quadModel();
  const std::vector<std::uint8_t> glb = readBytes(b.writeGlb(dir, "whole"));
  ASSERT_NO_THROW(loadGltf((dir / "whole.glb").string()));
  for (size_t len : {size_t(0), size_t(5), size_t(12), size_t(30), glb.size() / 2, glb.size() - 4}) {
    const std::string path = (dir / ("cut" + std::to_string(len) + ".glb")).string();
    writeBytes(path, glb.data(), len);
    const std::string e = loadError(path);
    EXPECT_CONTAINS(e, "cut" + std::to_string(len) + ".glb");
    EXPECT_NE(e, "(no error)");
    if (len >= 12) {
      EXPECT_CONTAINS(e, "truncated GLB");
    }
  }
  // A .gltf that is really a GLB, and a GLB with a wrong magic.
  std::vector<std::uint8_t> bad = glb;
  bad[0] = 'X';
  writeBytes(dir / "magic.glb", bad.data(), bad.size());
  EXPECT_CONTAINS(loadError((dir / "magic.glb").string()), "magic.glb");
}

TEST(GltfLoaderErrors, MissingBufferFile) {
  TempDir dir;
  ModelBuilder b = quadModel();
  const std::string path = b.writeGltf(dir, "nobin");
  fs::remove(dir / "nobin.bin");
  const std::string e = loadError(path);
  EXPECT_CONTAINS(e, "nobin.gltf");
  EXPECT_CONTAINS(e, "nobin.bin");
}

TEST(GltfLoaderErrors, AccessorOutOfRange) {
  TempDir dir;
  {
    ModelBuilder b = quadModel();
    b.j()["accessors"][0]["count"] = 5;  // 5 VEC3 floats = 60 bytes > bufferView 0's 48
    const std::string e = loadError(b.writeGltf(dir, "count"));
    EXPECT_CONTAINS(e, "count.gltf");
    EXPECT_CONTAINS(e, "mesh 0 'quad' primitive 0");
    EXPECT_CONTAINS(e, "POSITION");
    EXPECT_CONTAINS(e, "accessor 0");
    EXPECT_CONTAINS(e, "bufferView 0");
  }
  {
    ModelBuilder b = quadModel();
    b.j()["accessors"][2]["byteOffset"] = 4;  // TEXCOORD_0 shifted past the end of its view
    const std::string e = loadError(b.writeGltf(dir, "offset"));
    EXPECT_CONTAINS(e, "offset.gltf");
    EXPECT_CONTAINS(e, "TEXCOORD_0");
    EXPECT_CONTAINS(e, "accessor 2");
  }
  {
    ModelBuilder b = quadModel();
    b.j()["bufferViews"][1]["byteLength"] = 4096;  // the view runs past the end of the buffer
    const std::string e = loadError(b.writeGltf(dir, "view"));
    EXPECT_CONTAINS(e, "view.gltf");
    EXPECT_CONTAINS(e, "NORMAL");
    EXPECT_CONTAINS(e, "bufferView 1");
    EXPECT_CONTAINS(e, "buffer 0");
  }
  {
    ModelBuilder b = quadModel();
    b.j()["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = 17;  // no such accessor
    const std::string e = loadError(b.writeGltf(dir, "noacc"));
    EXPECT_CONTAINS(e, "noacc.gltf");
    EXPECT_CONTAINS(e, "NORMAL");
    EXPECT_CONTAINS(e, "accessor 17");
  }
  {
    ModelBuilder b = quadModel();
    b.j()["accessors"][0]["componentType"] = kUShort;  // POSITION must be FLOAT
    const std::string e = loadError(b.writeGltf(dir, "ctype"));
    EXPECT_CONTAINS(e, "ctype.gltf");
    EXPECT_CONTAINS(e, "POSITION (accessor 0)");
    EXPECT_CONTAINS(e, "UNSIGNED_SHORT");
  }
  {
    ModelBuilder b = quadModel();
    b.j()["accessors"][1]["type"] = "VEC4";  // NORMAL must be VEC3
    b.j()["accessors"][1]["count"] = 3;
    const std::string e = loadError(b.writeGltf(dir, "type"));
    EXPECT_CONTAINS(e, "type.gltf");
    EXPECT_CONTAINS(e, "NORMAL (accessor 1)");
    EXPECT_CONTAINS(e, "VEC4");
  }
  {
    ModelBuilder b = quadModel();
    b.j()["accessors"][2]["count"] = 3;  // TEXCOORD_0 count differs from POSITION's 4
    const std::string e = loadError(b.writeGltf(dir, "mismatch"));
    EXPECT_CONTAINS(e, "mismatch.gltf");
    EXPECT_CONTAINS(e, "TEXCOORD_0 (accessor 2)");
  }
  {
    ModelBuilder b = quadModel();
    b.j()["accessors"][3]["componentType"] = kFloat;  // indices must be unsigned integers
    b.j()["accessors"][3]["count"] = 3;
    const std::string e = loadError(b.writeGltf(dir, "fidx"));
    EXPECT_CONTAINS(e, "fidx.gltf");
    EXPECT_CONTAINS(e, "indices (accessor 3)");
  }
}

TEST(GltfLoaderErrors, SparseOutOfRange) {
  TempDir dir;
  ModelBuilder b = quadModel();
  const std::vector<std::uint8_t> sidx = {9};  // >= count 4
  const std::vector<float> svals = {1, 2, 3};
  const int iv = b.view(sidx.data(), 1), vv = b.view(svals.data(), 12);
  b.j()["accessors"][0]["sparse"] = {{"count", 1},
                                     {"indices", {{"bufferView", iv}, {"componentType", kUByte}}},
                                     {"values", {{"bufferView", vv}}}};
  std::string e = loadError(b.writeGltf(dir, "sparse"));
  EXPECT_CONTAINS(e, "sparse.gltf");
  EXPECT_CONTAINS(e, "POSITION (accessor 0)");
  EXPECT_CONTAINS(e, "sparse index 0 is 9");
  b.j()["accessors"][0]["sparse"]["count"] = 3;  // 3 indices read from a 1-byte view
  e = loadError(b.writeGltf(dir, "sparse2"));
  EXPECT_CONTAINS(e, "sparse2.gltf");
  EXPECT_CONTAINS(e, "sparse.indices");
}

TEST(GltfLoaderErrors, IndexOutOfRange) {
  TempDir dir;
  ModelBuilder b = quadModel();
  const int idx = b.data<std::uint16_t>({0, 1, 7}, kUShort, "SCALAR");
  b.j()["meshes"][0]["primitives"][0]["indices"] = idx;
  const std::string e = loadError(b.writeGltf(dir, "index"));
  EXPECT_CONTAINS(e, "index.gltf");
  EXPECT_CONTAINS(e, "mesh 0 'quad' primitive 0");
  EXPECT_CONTAINS(e, "indices (accessor " + std::to_string(idx) + ")");
  EXPECT_CONTAINS(e, "element 2 is 7");
  // Index count not a multiple of 3.
  ModelBuilder c = quadModel();
  c.j()["meshes"][0]["primitives"][0]["indices"] = c.data<std::uint16_t>({0, 1, 2, 3}, kUShort, "SCALAR");
  EXPECT_CONTAINS(loadError(c.writeGltf(dir, "four")), "multiple of 3");
}

TEST(GltfLoaderErrors, NonFiniteVertex) {
  TempDir dir;
  for (float bad : {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity()}) {
    ModelBuilder b;
    const int pos = b.data<float>({0, 0, 0, 1, 0, 0, 0, bad, 0}, kFloat, "VEC3");
    b.mesh("nan", json::array({json{{"attributes", {{"POSITION", pos}}}}}));
    b.node({{"mesh", 0}});
    const std::string e = loadError(b.writeGltf(dir, "nan"));
    EXPECT_CONTAINS(e, "nan.gltf");
    EXPECT_CONTAINS(e, "mesh 0 'nan' primitive 0");
    EXPECT_CONTAINS(e, "POSITION (accessor 0)");
    EXPECT_CONTAINS(e, "element 2 component 1");
  }
}

TEST(GltfLoaderErrors, BrokenReferencesAndHierarchy) {
  TempDir dir;
  {
    ModelBuilder b = quadModel();
    b.j()["nodes"][0]["children"] = {0};  // a cycle
    const std::string e = loadError(b.writeGltf(dir, "cycle"));
    EXPECT_CONTAINS(e, "cycle.gltf");
    EXPECT_CONTAINS(e, "node 0");
  }
  {
    ModelBuilder b = quadModel();
    b.j()["nodes"][0]["mesh"] = 3;
    const std::string e = loadError(b.writeGltf(dir, "nomesh"));
    EXPECT_CONTAINS(e, "nomesh.gltf");
    EXPECT_CONTAINS(e, "node 0: mesh 3");
  }
  {
    ModelBuilder b = quadModel();
    b.j()["meshes"][0]["primitives"][0]["material"] = 4;
    const std::string e = loadError(b.writeGltf(dir, "nomat"));
    EXPECT_CONTAINS(e, "nomat.gltf");
    EXPECT_CONTAINS(e, "mesh 0 'quad' primitive 0: material 4");
  }
  {
    ModelBuilder b = quadModel();
    b.j()["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {{"index", 2}};
    const std::string e = loadError(b.writeGltf(dir, "notex"));
    EXPECT_CONTAINS(e, "notex.gltf");
    EXPECT_CONTAINS(e, "material 0 'paint' baseColorTexture: texture 2");
  }
  {
    ModelBuilder b = quadModel();
    b.j()["nodes"][0]["children"] = {9};
    const std::string e = loadError(b.writeGltf(dir, "nochild"));
    EXPECT_CONTAINS(e, "nochild.gltf");
    EXPECT_CONTAINS(e, "node 0: node 9 does not exist");
  }
}

TEST(GltfLoaderErrors, MissingOrUndecodableImageIsAWarning) {
  TempDir dir;
  {
    ModelBuilder b = quadModel();
    addTexture(&b, "missing.png");
    std::vector<std::string> warnings;
    const Scene s = loadGltf(b.writeGltf(dir, "noimg"), &warnings);
    EXPECT_EQ(s.textures.size(), 0u);
    EXPECT_EQ(s.materials[0].base_color.texture, -1);  // falls back to the base colour
    EXPECT_TRUE(s.materials[0].base_color_factor.isApprox(Eigen::Vector4f(0.5f, 0.25f, 1, 1)));
    EXPECT_EQ(s.triangleCount(), 2u);
    const std::string w = joined(warnings);
    EXPECT_CONTAINS(w, "noimg.gltf");
    EXPECT_CONTAINS(w, "texture 0");
    EXPECT_CONTAINS(w, "image 0");
    EXPECT_CONTAINS(w, "missing.png");
    EXPECT_CONTAINS(w, "base colour");
  }
  {
    ModelBuilder b = quadModel();
    writeText(dir / "garbage.png", "this is not a PNG file at all");
    addTexture(&b, "garbage.png");
    std::vector<std::string> warnings;
    const Scene s = loadGltf(b.writeGltf(dir, "badimg"), &warnings);
    EXPECT_EQ(s.materials[0].base_color.texture, -1);
    const std::string w = joined(warnings);
    EXPECT_CONTAINS(w, "badimg.gltf");
    EXPECT_CONTAINS(w, "texture 0");
    EXPECT_CONTAINS(w, "garbage.png");
  }
  {
    // An undecodable image in a GLB bufferView.
    ModelBuilder g = quadModel();
    const std::string junk = "not an image";
    const int view = g.view(junk.data(), junk.size());
    g.j()["images"] = json::array({json{{"bufferView", view}, {"mimeType", "image/png"}}});
    g.j()["textures"] = json::array({json{{"source", 0}}});
    g.j()["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {{"index", 0}};
    std::vector<std::string> warnings;
    const Scene s = loadGltf(g.writeGlb(dir, "badview"), &warnings);
    EXPECT_EQ(s.materials[0].base_color.texture, -1);
    EXPECT_CONTAINS(joined(warnings), "bufferView " + std::to_string(view));
  }
}

TEST(GltfLoaderErrors, UnknownExtensions) {
  TempDir dir;
  ModelBuilder b = quadModel();
  b.j()["extensionsUsed"] = {"EXT_palsim_unknown", "KHR_texture_transform"};
  b.j()["materials"][0]["extensions"] = {{"EXT_palsim_unknown", {{"x", 1}}}};
  std::vector<std::string> warnings;
  const Scene s = loadGltf(b.writeGltf(dir, "used"), &warnings);
  EXPECT_EQ(s.triangleCount(), 2u);
  ASSERT_EQ(warnings.size(), 1u) << joined(warnings);
  EXPECT_CONTAINS(warnings[0], "used.gltf");
  EXPECT_CONTAINS(warnings[0], "EXT_palsim_unknown");
  b.j()["extensionsRequired"] = {"EXT_palsim_unknown"};
  const std::string e = loadError(b.writeGltf(dir, "required"));
  EXPECT_CONTAINS(e, "required.gltf");
  EXPECT_CONTAINS(e, "extensionsRequired");
  EXPECT_CONTAINS(e, "EXT_palsim_unknown");
}

// ================================================================================================
// Khronos sample models (shared test data). Triangle counts follow from each file's JSON: the
// index (or, without indices, vertex) count of every TRIANGLES primitive / 3, times the number of
// nodes of the default scene that instance its mesh.

struct Sample {
  const char* file;  // under gltf/
  size_t triangles;
  size_t meshes;  // Scene::meshes (primitive instances)
  size_t textures;
};

// Box*: 1 node -> mesh 0 with 36 indices: 12. Cameras: 6 indices: 2. CesiumMilkTruck: node 0 ->
// mesh 0 (5232 + 168 + 864 indices = 2088 triangles, 3 primitives), nodes 2 and 4 -> mesh 1 (2304
// indices = 768 triangles each): 3624 in 5 meshes; its 2 textures share image 0 and sampler 0: one
// Texture. SimpleMeshes: 2 nodes -> mesh 0 (3 indices): 2. SimpleSparseAccessor: 36 indices: 12.
// TextureTransformTest: 12 nodes with a mesh of 6 indices: 24; 5 textures (5 images). Triangle-
// WithoutIndices: 3 vertices: 1.
const Sample kSamples[] = {
    {"Box/glTF/Box.gltf", 12, 1, 0},
    {"Box/glTF-Binary/Box.glb", 12, 1, 0},
    {"Box/glTF-Embedded/Box.gltf", 12, 1, 0},
    {"BoxInterleaved/glTF/BoxInterleaved.gltf", 12, 1, 0},
    {"BoxInterleaved/glTF-Binary/BoxInterleaved.glb", 12, 1, 0},
    {"BoxTextured/glTF/BoxTextured.gltf", 12, 1, 1},
    {"BoxTextured/glTF-Binary/BoxTextured.glb", 12, 1, 1},
    {"Cameras/glTF/Cameras.gltf", 2, 1, 0},
    {"CesiumMilkTruck/glTF/CesiumMilkTruck.gltf", 3624, 5, 1},
    {"SimpleMeshes/glTF/SimpleMeshes.gltf", 2, 2, 0},
    {"SimpleSparseAccessor/glTF/SimpleSparseAccessor.gltf", 12, 1, 0},
    {"SimpleSparseAccessor/glTF-Embedded/SimpleSparseAccessor.gltf", 12, 1, 0},
    {"TextureTransformTest/glTF/TextureTransformTest.gltf", 24, 12, 5},
    {"TriangleWithoutIndices/glTF/TriangleWithoutIndices.gltf", 1, 1, 0},
};

TEST(GltfSamples, AllLoadWithExpectedCounts) {
  REQUIRE_TESTDATA();
  for (const Sample& sample : kSamples) {
    SCOPED_TRACE(sample.file);
    std::vector<std::string> warnings;
    Scene s;
    ASSERT_NO_THROW(s = loadGltf((testdataGltf() / sample.file).string(), &warnings));
    EXPECT_TRUE(warnings.empty()) << joined(warnings);
    EXPECT_EQ(s.triangleCount(), sample.triangles);
    EXPECT_EQ(s.meshes.size(), sample.meshes);
    EXPECT_EQ(s.textures.size(), sample.textures);
    for (const Mesh& m : s.meshes) {
      EXPECT_EQ(m.indices.size() % 3, 0u);
      for (std::uint32_t i : m.indices) ASSERT_LT(i, m.positions.size());
      for (const auto& p : m.positions) ASSERT_TRUE(p.allFinite());
      for (const auto& n : m.normals) ASSERT_NEAR(n.norm(), 1.f, 1e-4);
      if (!m.normals.empty()) {
        EXPECT_EQ(m.normals.size(), m.positions.size());
      }
    }
  }
}

// Box: the root node's matrix maps Z-up to Y-up ((x, y, z) -> (x, z, -y)) and gltfToWorld maps it
// back, so every world vertex equals the vertex stored in Box0.bin (POSITION: bufferView 1 at
// byte 288, NORMAL at byte 0; the view starts at 0).
TEST(GltfSamples, BoxGeometryAfterTransforms) {
  REQUIRE_TESTDATA();
  const std::vector<std::uint8_t> bin = readBytes(testdataGltf() / "Box/glTF/Box0.bin");
  ASSERT_EQ(bin.size(), 648u);
  auto stored = [&](size_t offset, size_t i) {
    float v[3];
    std::memcpy(v, bin.data() + offset + 12 * i, 12);
    return Eigen::Vector3f(v[0], v[1], v[2]);
  };
  for (const char* file : {"Box/glTF/Box.gltf", "Box/glTF-Binary/Box.glb", "Box/glTF-Embedded/Box.gltf",
                           "BoxInterleaved/glTF/BoxInterleaved.gltf"}) {
    SCOPED_TRACE(file);
    const Scene s = loadGltf((testdataGltf() / file).string());
    ASSERT_EQ(s.meshes.size(), 1u);
    const Mesh& m = s.meshes[0];
    EXPECT_EQ(m.name, "mesh 0 'Mesh' primitive 0");
    ASSERT_EQ(m.positions.size(), 24u);
    if (std::string(file).find("Interleaved") == std::string::npos) {
      for (size_t i = 0; i < 24; ++i) {
        EXPECT_LT((m.positions[i] - stored(288, i)).norm(), 1e-6) << i;
        EXPECT_LT((m.normals[i] - stored(0, i)).norm(), 1e-6) << i;
      }
    }
    EXPECT_TRUE(s.boundsMin().isApprox(Eigen::Vector3f::Constant(-0.5f)));
    EXPECT_TRUE(s.boundsMax().isApprox(Eigen::Vector3f::Constant(0.5f)));
    // Outward normals: each face's vertex normal points away from the centre and agrees with the
    // winding's geometric normal.
    for (size_t t = 0; t < m.triangleCount(); ++t) {
      const Eigen::Vector3f n = m.normals[m.indices[3 * t]];
      EXPECT_GT(n.dot(m.positions[m.indices[3 * t]]), 0.f);
      EXPECT_GT(geometricNormal(m, t).dot(n), 0.999f) << t;
    }
    ASSERT_EQ(s.materials.size(), 1u);
    EXPECT_NEAR(s.materials[0].base_color_factor.x(), 0.8f, 1e-6);
  }
  // The interleaved variant gives the same geometry as the plain one.
  const Scene plain = loadGltf((testdataGltf() / "Box/glTF/Box.gltf").string());
  const Scene inter = loadGltf((testdataGltf() / "BoxInterleaved/glTF/BoxInterleaved.gltf").string());
  for (size_t i = 0; i < 24; ++i) {
    EXPECT_TRUE(inter.meshes[0].positions[i].isApprox(plain.meshes[0].positions[i])) << i;
    EXPECT_TRUE(inter.meshes[0].normals[i].isApprox(plain.meshes[0].normals[i])) << i;
  }
  EXPECT_EQ(inter.meshes[0].indices, plain.meshes[0].indices);
}

TEST(GltfSamples, BoxTexturedExternalAndEmbeddedImage) {
  REQUIRE_TESTDATA();
  const Scene ext = loadGltf((testdataGltf() / "BoxTextured/glTF/BoxTextured.gltf").string());
  const Scene glb = loadGltf((testdataGltf() / "BoxTextured/glTF-Binary/BoxTextured.glb").string());
  for (const Scene* s : {&ext, &glb}) {
    ASSERT_EQ(s->textures.size(), 1u);
    EXPECT_EQ(s->textures[0].width(), 256);
    EXPECT_EQ(s->textures[0].height(), 256);
    EXPECT_EQ(s->textures[0].levelCount(), 9);
    EXPECT_EQ(s->materials[0].base_color.texture, 0);
    EXPECT_EQ(s->meshes[0].uv0.size(), 24u);
    const Sampler& sm = s->textures[0].sampler();  // minFilter 9986 NEAREST_MIPMAP_LINEAR
    EXPECT_EQ(sm.min_filter, FilterMode::kNearest);
    EXPECT_TRUE(sm.mipmaps);
    EXPECT_EQ(sm.mip_filter, FilterMode::kLinear);
    EXPECT_EQ(sm.mag_filter, FilterMode::kLinear);
  }
  EXPECT_EQ(ext.textures[0].rgba(), glb.textures[0].rgba());  // the same PNG
}

// SimpleSparseAccessor: 14 base vertices (a 7x2 grid, Sparse....bin bytes 72..240) of which the
// sparse part (indices at 240, values at 248) replaces 3.
TEST(GltfSamples, SimpleSparseAccessorSubstitutes) {
  REQUIRE_TESTDATA();
  const std::vector<std::uint8_t> bin =
      readBytes(testdataGltf() / "SimpleSparseAccessor/glTF/SimpleSparseAccessor.bin");
  ASSERT_EQ(bin.size(), 284u);
  std::vector<Eigen::Vector3f> expected(14);
  for (size_t i = 0; i < 14; ++i) std::memcpy(expected[i].data(), bin.data() + 72 + 12 * i, 12);
  std::uint16_t sidx[3];
  std::memcpy(sidx, bin.data() + 240, 6);
  size_t changed = 0;
  for (size_t k = 0; k < 3; ++k) {
    Eigen::Vector3f v;
    std::memcpy(v.data(), bin.data() + 248 + 12 * k, 12);
    changed += (expected[sidx[k]] - v).norm() > 0.5f;
    expected[sidx[k]] = v;
  }
  EXPECT_EQ(changed, 3u);
  for (const char* file : {"SimpleSparseAccessor/glTF/SimpleSparseAccessor.gltf",
                           "SimpleSparseAccessor/glTF-Embedded/SimpleSparseAccessor.gltf"}) {
    SCOPED_TRACE(file);
    const Scene s = loadGltf((testdataGltf() / file).string());
    ASSERT_EQ(s.meshes[0].positions.size(), 14u);
    for (size_t i = 0; i < 14; ++i) {
      EXPECT_TRUE(s.meshes[0].positions[i].isApprox(gltfToWorld() * expected[i])) << i;
    }
    // The accessor's max [6, 4, 0] (after substitution) in the world frame.
    EXPECT_TRUE(s.boundsMax().isApprox(Eigen::Vector3f(6, 0, 4)));  // glTF (6, 4, 0) -> world
  }
}

// SimpleMeshes: nodes 0 and 1 instance mesh 0, node 1 translated by +1 along glTF x.
TEST(GltfSamples, SimpleMeshesTwoInstances) {
  REQUIRE_TESTDATA();
  const Scene s = loadGltf((testdataGltf() / "SimpleMeshes/glTF/SimpleMeshes.gltf").string());
  ASSERT_EQ(s.meshes.size(), 2u);
  EXPECT_EQ(s.meshes[0].name, "mesh 0 primitive 0");
  EXPECT_EQ(s.meshes[1].name, s.meshes[0].name);
  for (size_t i = 0; i < 3; ++i) {
    EXPECT_TRUE(s.meshes[1].positions[i].isApprox(s.meshes[0].positions[i] + toWorld(1, 0, 0))) << i;
  }
  EXPECT_TRUE(s.meshes[0].positions[2].isApprox(toWorld(0, 1, 0)));  // (0, 1, 0) -> world +z
  EXPECT_TRUE(s.meshes[0].normals[0].isApprox(toWorld(0, 0, 1)));
}

// Cameras: the square (0..1 in glTF xy) rotated by the node quaternion (-0.383, 0, 0, 0.92375),
// about -45 deg about x: (x, y, 0) -> (x, y cos, -y sin) -> world (x, y sin, y cos).
TEST(GltfSamples, CamerasQuaternion) {
  REQUIRE_TESTDATA();
  const Scene s = loadGltf((testdataGltf() / "Cameras/glTF/Cameras.gltf").string());
  const double angle = 2 * std::atan2(0.383, 0.92375);
  const float c = float(std::cos(angle)), sn = float(std::sin(angle));
  EXPECT_LT(s.boundsMin().norm(), 1e-6f);
  EXPECT_LT((s.boundsMax() - Eigen::Vector3f(1, sn, c)).norm(), 1e-5) << s.boundsMax().transpose();
}

// CesiumMilkTruck: the two wheel instances (nodes 2 and 4 under nodes 1 and 3 with matrix
// translations x = -1.35233 and 1.43267) differ exactly by the translation difference. Node 0 lists
// its children as [3, 1], so node 4's wheel comes first.
TEST(GltfSamples, CesiumMilkTruckHierarchy) {
  REQUIRE_TESTDATA();
  const Scene s = loadGltf((testdataGltf() / "CesiumMilkTruck/glTF/CesiumMilkTruck.gltf").string());
  std::vector<const Mesh*> wheels;
  for (const Mesh& m : s.meshes) {
    if (m.name == "mesh 1 'Wheels' primitive 0") wheels.push_back(&m);
  }
  ASSERT_EQ(wheels.size(), 2u);
  ASSERT_EQ(wheels[0]->positions.size(), wheels[1]->positions.size());
  const Eigen::Vector3f d = toWorld(float(1.432669997215271 - -1.352329969406128), 0, 0);
  for (size_t i = 0; i < wheels[0]->positions.size(); ++i) {
    ASSERT_LT((wheels[0]->positions[i] - wheels[1]->positions[i] - d).norm(), 1e-4) << i;
  }
  ASSERT_EQ(s.textures.size(), 1u);
  EXPECT_EQ(s.textures[0].width(), 2048);
  EXPECT_EQ(s.textures[0].rgba()[3], 255);  // RGB image -> opaque
  EXPECT_EQ(s.materials.size(), 4u);
  EXPECT_EQ(s.materials[0].base_color.texture, 0);
  EXPECT_EQ(s.materials[3].base_color.texture, 0);
  EXPECT_EQ(s.materials[1].base_color.texture, -1);
  EXPECT_EQ(s.meshes[0].name, "mesh 0 'Cesium_Milk_Truck' primitive 0");
}

// TextureTransformTest: the matrices, and the sense of rotation checked against the model's own
// markers. A quad of the "Rotation" / "Scale" / "All" row has uv = (0, 0)..(1, 1); its child
// markers sit where the arrow tip (uv (0.7778, 0.7778) in Arrow.png, where the "Not Supported"
// marker sits) appears when the transform is applied correctly ("Correct") or in the opposite
// sense ("Error"). So uv_transform * uv(Correct marker) must give the arrow tip.
TEST(GltfSamples, TextureTransformTest) {
  REQUIRE_TESTDATA();
  std::vector<std::string> warnings;
  const Scene s =
      loadGltf((testdataGltf() / "TextureTransformTest/glTF/TextureTransformTest.gltf").string(), &warnings);
  ASSERT_EQ(s.materials.size(), 9u);
  auto T = [](double ox, double oy) {
    Eigen::Matrix3f m = Eigen::Matrix3f::Identity();
    m(0, 2) = float(ox);
    m(1, 2) = float(oy);
    return m;
  };
  auto R = [](double r) {
    Eigen::Matrix3f m = Eigen::Matrix3f::Identity();
    m.topLeftCorner<2, 2>() << float(std::cos(r)), float(std::sin(r)), -float(std::sin(r)),
        float(std::cos(r));
    return m;
  };
  auto S = [](double sx, double sy) {
    return Eigen::Vector3f(float(sx), float(sy), 1).asDiagonal().toDenseMatrix();
  };
  const double kRot = 0.39269908169872415;
  EXPECT_TRUE(s.materials[0].base_color.uv_transform.isApprox(T(0.5, 0)));
  EXPECT_TRUE(s.materials[1].base_color.uv_transform.isApprox(T(0, 0.5)));
  EXPECT_TRUE(s.materials[2].base_color.uv_transform.isApprox(T(0.5, 0.5)));
  EXPECT_TRUE(s.materials[3].base_color.uv_transform.isApprox(R(kRot)));
  EXPECT_TRUE(s.materials[4].base_color.uv_transform.isApprox(S(1.5, 1.5)));
  EXPECT_TRUE(s.materials[5].base_color.uv_transform.isApprox(T(-0.2, -0.1) * R(0.3) * S(1.5, 1.5)));
  EXPECT_TRUE(s.materials[6].base_color.uv_transform.isIdentity());
  // Textures: UV.png and Arrow.png with the clamp / no-mipmap sampler, three markers with defaults.
  const Texture& arrow = s.textures[size_t(s.materials[3].base_color.texture)];
  EXPECT_EQ(arrow.name(), "Arrow.png");
  EXPECT_EQ(arrow.sampler().wrap_s, WrapMode::kClampToEdge);
  EXPECT_FALSE(arrow.sampler().mipmaps);

  // Meshes come in depth-first node order: ..., "Rotation" quad, its Correct / NotSupported / Error
  // markers, "Scale" quad, its Correct / NotSupported markers, "All" quad, its Correct marker.
  auto find = [&](const std::string& name) -> size_t {
    for (size_t i = 0; i < s.meshes.size(); ++i) {
      if (s.meshes[i].name == name) return i;
    }
    return s.meshes.size();
  };
  auto centre = [](const Mesh& m) {
    Eigen::Vector3f c = Eigen::Vector3f::Zero();
    for (const auto& p : m.positions) c += p;
    return Eigen::Vector3f(c / float(m.positions.size()));
  };
  // uv of a world point on a quad, by the affine map of its first triangle (least squares in the
  // quad's plane; the markers float 0.01 above it).
  auto uvOn = [](const Mesh& quad, const Eigen::Vector3f& p) {
    const std::uint32_t a = quad.indices[0], b = quad.indices[1], c = quad.indices[2];
    Eigen::Matrix<float, 3, 2> E;
    E << quad.positions[b] - quad.positions[a], quad.positions[c] - quad.positions[a];
    const Eigen::Vector2f w = E.colPivHouseholderQr().solve(p - quad.positions[a]);
    return Eigen::Vector2f(quad.uv0[a] + w.x() * (quad.uv0[b] - quad.uv0[a]) +
                           w.y() * (quad.uv0[c] - quad.uv0[a]));
  };
  auto apply = [](const Eigen::Matrix3f& m, const Eigen::Vector2f& uv) {
    return Eigen::Vector2f(m.topLeftCorner<2, 2>() * uv + m.topRightCorner<2, 1>());
  };
  const Eigen::Vector2f tip(0.7778f, 0.7778f);
  struct Row {
    const char* quad;
    size_t markers;
    float tolerance;  // the "All" marker is placed to 2 decimals in the file
  };
  for (const Row& row :
       {Row{"mesh 3 'Rotation' primitive 0", 3, 2e-3f}, Row{"mesh 4 'Scale' primitive 0", 2, 2e-3f},
        Row{"mesh 5 'All' primitive 0", 1, 0.04f}}) {
    SCOPED_TRACE(row.quad);
    const size_t qi = find(row.quad);
    ASSERT_LT(qi + row.markers, s.meshes.size());
    const Mesh& quad = s.meshes[qi];
    const Eigen::Matrix3f& m = s.materials[size_t(quad.material)].base_color.uv_transform;
    const Mesh& correct = s.meshes[qi + 1];
    EXPECT_EQ(correct.name, "mesh 6 'Correct Marker' primitive 0");
    EXPECT_LT((apply(m, uvOn(quad, centre(correct))) - tip).norm(), row.tolerance);
    if (row.markers >= 2) {  // the arrow tip without a transform is where "Not Supported" sits
      EXPECT_LT((uvOn(quad, centre(s.meshes[qi + 2])) - tip).norm(), 2e-3f);
    }
    if (row.markers == 3) {  // and the opposite rotation would point at "Error"
      const Mesh& error = s.meshes[qi + 3];
      EXPECT_EQ(error.name, "mesh 8 'Error Marker' primitive 0");
      EXPECT_GT((apply(m, uvOn(quad, centre(error))) - tip).norm(), 0.1f);
      const Eigen::Matrix3f opposite = R(-kRot);
      EXPECT_LT((apply(opposite, uvOn(quad, centre(error))) - tip).norm(), 2e-3f);
    }
  }
}

}  // namespace
}  // namespace palsim::scenes
