// The built-in palvio_room scene: extents, shell orientation, free flight volume, determinism (in memory
// and on disk), the file round trip through loadGltf, and the corner density of its textures.
#include "scenes/palvio_room.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace palsim::scenes {
namespace {

namespace fs = std::filesystem;

RoomOptions smallOptions() {
  RoomOptions o;
  o.texture_size = 256;
  o.detail = 0.25;
  return o;
}

// The scene of smallOptions(), built once for the tests that only read it.
const Scene& smallRoom() {
  static const Scene scene = makePalvioRoom(smallOptions());
  return scene;
}

int materialIndex(const Scene& scene, const std::string& name) {
  for (size_t i = 0; i < scene.materials.size(); ++i) {
    if (scene.materials[i].name == name) return static_cast<int>(i);
  }
  return -1;
}

std::vector<const Mesh*> meshesWithMaterial(const Scene& scene, const std::string& name) {
  std::vector<const Mesh*> out;
  const int m = materialIndex(scene, name);
  for (const Mesh& mesh : scene.meshes) {
    if (mesh.material == m) out.push_back(&mesh);
  }
  return out;
}

const char* const kShell[] = {"floor", "ceiling", "wall_west", "wall_east", "wall_south", "wall_north"};

// A fresh directory under the system temp dir, removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    static int counter = 0;
    path_ = fs::temp_directory_path() /
            ("palvio_room_test." + std::to_string(::getpid()) + "." + std::to_string(counter++));
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

std::map<std::string, std::string> readTree(const fs::path& root) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    if (!entry.is_regular_file()) continue;
    std::ifstream in(entry.path(), std::ios::binary);
    files[fs::relative(entry.path(), root).string()] =
        std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  return files;
}

template <class T>
bool sameBits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}

// Bitwise equality of two scenes except their names.
void expectIdentical(const Scene& a, const Scene& b) {
  ASSERT_EQ(a.meshes.size(), b.meshes.size());
  for (size_t i = 0; i < a.meshes.size(); ++i) {
    const Mesh& ma = a.meshes[i];
    const Mesh& mb = b.meshes[i];
    SCOPED_TRACE(ma.name);
    EXPECT_EQ(ma.name, mb.name);
    EXPECT_EQ(ma.material, mb.material);
    EXPECT_TRUE(sameBits(ma.positions, mb.positions));
    EXPECT_TRUE(sameBits(ma.normals, mb.normals));
    EXPECT_TRUE(sameBits(ma.uv0, mb.uv0));
    EXPECT_TRUE(sameBits(ma.indices, mb.indices));
  }
  ASSERT_EQ(a.materials.size(), b.materials.size());
  for (size_t i = 0; i < a.materials.size(); ++i) {
    EXPECT_EQ(a.materials[i].name, b.materials[i].name);
    EXPECT_EQ(a.materials[i].base_color.texture, b.materials[i].base_color.texture);
    EXPECT_EQ(a.materials[i].base_color_factor, b.materials[i].base_color_factor);
    EXPECT_EQ(a.materials[i].emissive_factor, b.materials[i].emissive_factor);
    EXPECT_EQ(a.materials[i].emissive.texture, b.materials[i].emissive.texture);
  }
  ASSERT_EQ(a.textures.size(), b.textures.size());
  for (size_t i = 0; i < a.textures.size(); ++i) {
    SCOPED_TRACE(a.textures[i].name());
    EXPECT_EQ(a.textures[i].width(), b.textures[i].width());
    EXPECT_EQ(a.textures[i].height(), b.textures[i].height());
    EXPECT_TRUE(a.textures[i].rgba() == b.textures[i].rgba());
  }
}

// Fraction of 8 x 8 texel blocks that hold a Shi-Tomasi corner: the smallest eigenvalue of the block's
// mean gradient structure tensor (luma 0..255, central differences) is at least min_eigenvalue.
double cornerBlockFraction(const Texture& t, double min_eigenvalue) {
  const int w = t.width(), h = t.height();
  const std::vector<std::uint8_t>& rgba = t.rgba();
  std::vector<float> luma(static_cast<size_t>(w) * h);
  for (size_t i = 0; i < luma.size(); ++i) {
    luma[i] = 0.299f * rgba[4 * i] + 0.587f * rgba[4 * i + 1] + 0.114f * rgba[4 * i + 2];
  }
  auto at = [&](int x, int y) {
    return luma[static_cast<size_t>(std::clamp(y, 0, h - 1)) * w +
                static_cast<size_t>(std::clamp(x, 0, w - 1))];
  };
  int blocks = 0, corners = 0;
  for (int by = 0; by + 8 <= h; by += 8) {
    for (int bx = 0; bx + 8 <= w; bx += 8) {
      double sxx = 0, sxy = 0, syy = 0;
      for (int y = by; y < by + 8; ++y) {
        for (int x = bx; x < bx + 8; ++x) {
          const double gx = 0.5 * (at(x + 1, y) - at(x - 1, y)), gy = 0.5 * (at(x, y + 1) - at(x, y - 1));
          sxx += gx * gx, sxy += gx * gy, syy += gy * gy;
        }
      }
      sxx /= 64, sxy /= 64, syy /= 64;
      const double lmin = 0.5 * (sxx + syy) - std::sqrt(0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy);
      ++blocks;
      if (lmin >= min_eigenvalue) ++corners;
    }
  }
  return blocks ? static_cast<double>(corners) / blocks : 0.0;
}

// Möller-Trumbore; returns the distance along dir or +inf.
double intersect(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& a,
                 const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d e1 = b - a, e2 = c - a, p = d.cross(e2);
  const double det = e1.dot(p);
  if (std::abs(det) < 1e-14) return std::numeric_limits<double>::infinity();
  const Eigen::Vector3d s = o - a;
  const double u = s.dot(p) / det;
  if (u < 0 || u > 1) return std::numeric_limits<double>::infinity();
  const Eigen::Vector3d q = s.cross(e1);
  const double v = d.dot(q) / det;
  if (v < 0 || u + v > 1) return std::numeric_limits<double>::infinity();
  const double t = e2.dot(q) / det;
  return t > 1e-9 ? t : std::numeric_limits<double>::infinity();
}

// No triangle reaches into |x| <= 3.5, |y| <= 4.5 between 0.95 m and 2.4 m: trajectories at 1.0-1.8 m
// height that keep 0.5 m from the walls cannot hit anything.
void expectFlightVolumeFree(const Scene& scene) {
  const Eigen::AlignedBox3f flight(Eigen::Vector3f(-3.5f, -4.5f, 0.95f), Eigen::Vector3f(3.5f, 4.5f, 2.4f));
  for (const Mesh& mesh : scene.meshes) {
    for (size_t t = 0; t < mesh.indices.size(); t += 3) {
      Eigen::AlignedBox3f box;
      for (size_t k = 0; k < 3; ++k) box.extend(mesh.positions[mesh.indices[t + k]]);
      ASSERT_FALSE(box.intersects(flight))
          << mesh.name << " triangle " << t / 3 << " [" << box.min().transpose() << "] .. ["
          << box.max().transpose() << "]";
    }
  }
}

// Counter-clockwise front faces everywhere: the geometric normal agrees with the vertex normals.
void expectWindingMatchesNormals(const Scene& scene) {
  for (const Mesh& mesh : scene.meshes) {
    for (size_t t = 0; t < mesh.indices.size(); t += 3) {
      const std::uint32_t i = mesh.indices[t], j = mesh.indices[t + 1], k = mesh.indices[t + 2];
      const Eigen::Vector3f g =
          (mesh.positions[j] - mesh.positions[i]).cross(mesh.positions[k] - mesh.positions[i]);
      ASSERT_GT(g.norm(), 0.f) << mesh.name << ": degenerate triangle " << t / 3;
      ASSERT_GT(g.normalized().dot(mesh.normals[i] + mesh.normals[j] + mesh.normals[k]), 0.f)
          << mesh.name << ": triangle " << t / 3;
    }
  }
}

TEST(PalvioRoomOptions, ValidateNamesTheField) {
  EXPECT_NO_THROW(RoomOptions{}.validate());
  EXPECT_NO_THROW(smallOptions().validate());
  auto message = [](const RoomOptions& o) {
    try {
      o.validate();
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(no exception)");
  };
  for (const int size : {15, 0, -256, 100000}) {
    RoomOptions o;
    o.texture_size = size;
    EXPECT_NE(message(o).find("texture_size"), std::string::npos) << size << ": " << message(o);
  }
  RoomOptions o16;
  o16.texture_size = 16;
  EXPECT_NO_THROW(o16.validate());
  for (const double detail : {0.0, -1.0, std::nan(""), std::numeric_limits<double>::infinity()}) {
    RoomOptions o;
    o.detail = detail;
    EXPECT_NE(message(o).find("detail"), std::string::npos) << detail << ": " << message(o);
  }
  RoomOptions bad;
  bad.texture_size = 8;
  EXPECT_THROW(makePalvioRoom(bad), std::invalid_argument);
  EXPECT_THROW(writePalvioRoom((fs::temp_directory_path() / "palvio_room_never_written").string(), bad),
               std::invalid_argument);
  EXPECT_FALSE(fs::exists(fs::temp_directory_path() / "palvio_room_never_written"));
}

TEST(PalvioRoom, BoundsTrianglesAndMaterials) {
  const Scene& scene = smallRoom();
  EXPECT_EQ(scene.name, "builtin:palvio_room");
  const Eigen::Vector3f lo = scene.boundsMin(), hi = scene.boundsMax();
  EXPECT_NEAR(lo.x(), -4.f, 1e-5f);
  EXPECT_NEAR(lo.y(), -5.f, 1e-5f);
  EXPECT_NEAR(lo.z(), 0.f, 1e-5f);
  EXPECT_NEAR(hi.x(), 4.f, 1e-5f);
  EXPECT_NEAR(hi.y(), 5.f, 1e-5f);
  EXPECT_NEAR(hi.z(), 3.f, 1e-5f);
  // detail 0.25: about a quarter of the ~100k triangles of detail 1.
  EXPECT_GT(scene.triangleCount(), 20000u);
  EXPECT_LT(scene.triangleCount(), 40000u);
  EXPECT_GT(scene.meshes.size(), 50u);  // shell + furniture + posters + lamps

  ASSERT_EQ(scene.materials.size(), scene.textures.size());
  for (const Material& m : scene.materials) {
    SCOPED_TRACE(m.name);
    ASSERT_GE(m.base_color.texture, 0);
    ASSERT_LT(m.base_color.texture, static_cast<int>(scene.textures.size()));
    EXPECT_EQ(m.base_color_factor, Eigen::Vector4f::Ones());
  }
  const int lamp = materialIndex(scene, "lamp");
  ASSERT_GE(lamp, 0);
  EXPECT_GT(scene.materials[static_cast<size_t>(lamp)].emissive_factor.minCoeff(), 0.5f);
  for (const char* name : kShell) EXPECT_EQ(meshesWithMaterial(scene, name).size(), 1u) << name;

  for (const Mesh& mesh : scene.meshes) {
    SCOPED_TRACE(mesh.name);
    ASSERT_GE(mesh.material, 0);  // every surface is textured
    ASSERT_EQ(mesh.uv0.size(), mesh.positions.size());
    ASSERT_EQ(mesh.normals.size(), mesh.positions.size());
    for (const Eigen::Vector2f& uv : mesh.uv0) {  // no repetition: every surface maps into [0, 1]
      ASSERT_TRUE(uv.x() >= -1e-6f && uv.x() <= 1 + 1e-6f && uv.y() >= -1e-6f && uv.y() <= 1 + 1e-6f)
          << uv.transpose();
    }
  }
}

TEST(PalvioRoom, ShellFacesIntoTheRoomAndWindingMatchesNormals) {
  const Scene& scene = smallRoom();
  struct Expect {
    const char* name;
    Eigen::Vector3f normal;
    int axis;
    float plane;
  };
  const Expect shell[] = {{"floor", {0, 0, 1}, 2, 0.f},       {"ceiling", {0, 0, -1}, 2, 3.f},
                          {"wall_west", {1, 0, 0}, 0, -4.f},  {"wall_east", {-1, 0, 0}, 0, 4.f},
                          {"wall_south", {0, 1, 0}, 1, -5.f}, {"wall_north", {0, -1, 0}, 1, 5.f}};
  for (const Expect& e : shell) {
    SCOPED_TRACE(e.name);
    const std::vector<const Mesh*> meshes = meshesWithMaterial(scene, e.name);
    ASSERT_EQ(meshes.size(), 1u);
    for (const Eigen::Vector3f& n : meshes[0]->normals) ASSERT_GT(n.dot(e.normal), 0.9f);
    for (const Eigen::Vector3f& p : meshes[0]->positions) ASSERT_NEAR(p[e.axis], e.plane, 1e-5f);
    EXPECT_GT(meshes[0]->triangleCount(), 100u);  // tessellated, not one quad
  }
  expectWindingMatchesNormals(scene);
}

TEST(PalvioRoom, RaysFromTheFlightVolumeHitFrontFaces) {
  const Scene& scene = smallRoom();
  // Per-mesh bounds to skip most triangles per ray.
  std::vector<Eigen::AlignedBox3d> boxes;
  for (const Mesh& mesh : scene.meshes) {
    Eigen::AlignedBox3d box;
    for (const Eigen::Vector3f& p : mesh.positions) box.extend(p.cast<double>());
    boxes.push_back(box);
  }
  const Eigen::Vector3d origins[] = {
      {0, 0, 1.5}, {3.4, 4.4, 1.0}, {-3.4, -4.4, 1.8}, {3.4, -4.4, 1.4}, {-3.4, 4.4, 1.2}};
  const int kRays = 120;
  int hits_floor = 0;
  for (const Eigen::Vector3d& o : origins) {
    for (int r = 0; r < kRays; ++r) {  // Fibonacci sphere
      const double z = 1 - 2 * (r + 0.5) / kRays, phi = r * 2.399963229728653;
      const Eigen::Vector3d d(std::sqrt(1 - z * z) * std::cos(phi), std::sqrt(1 - z * z) * std::sin(phi), z);
      double best = std::numeric_limits<double>::infinity();
      Eigen::Vector3d best_normal = Eigen::Vector3d::Zero();
      int best_material = -2;
      for (size_t m = 0; m < scene.meshes.size(); ++m) {
        const Mesh& mesh = scene.meshes[m];
        // Slab test against the mesh bounds.
        double t0 = 0, t1 = best;
        for (int a = 0; a < 3 && t0 <= t1; ++a) {
          const double inv = 1.0 / d[a];
          double ta = (boxes[m].min()[a] - 1e-6 - o[a]) * inv, tb = (boxes[m].max()[a] + 1e-6 - o[a]) * inv;
          if (ta > tb) std::swap(ta, tb);
          t0 = std::max(t0, ta), t1 = std::min(t1, tb);
        }
        if (t0 > t1) continue;
        for (size_t t = 0; t < mesh.indices.size(); t += 3) {
          const Eigen::Vector3d a = mesh.positions[mesh.indices[t]].cast<double>();
          const Eigen::Vector3d b = mesh.positions[mesh.indices[t + 1]].cast<double>();
          const Eigen::Vector3d c = mesh.positions[mesh.indices[t + 2]].cast<double>();
          const double dist = intersect(o, d, a, b, c);
          if (dist < best) {
            best = dist;
            best_normal = (b - a).cross(c - a);
            best_material = mesh.material;
          }
        }
      }
      ASSERT_TRUE(std::isfinite(best)) << "ray " << d.transpose() << " from " << o.transpose() << " escapes";
      EXPECT_LT(d.dot(best_normal), 0.0)
          << "back face hit from " << o.transpose() << " along " << d.transpose();
      if (best_material == materialIndex(scene, "floor")) ++hits_floor;
    }
  }
  EXPECT_GT(hits_floor, 5 * kRays / 10);  // the floor is largely visible (> 10% of all rays)
}

TEST(PalvioRoom, FlightVolumeIsFree) { expectFlightVolumeFree(smallRoom()); }

TEST(PalvioRoom, DeterministicInMemory) {
  const Scene again = makePalvioRoom(smallOptions());
  expectIdentical(smallRoom(), again);
  RoomOptions other = smallOptions();
  other.seed = 2;
  const Scene different = makePalvioRoom(other);
  ASSERT_EQ(different.textures.size(), again.textures.size());
  for (size_t i = 0; i + 1 < again.textures.size(); ++i) {  // the lamp texture has no randomness
    EXPECT_FALSE(different.textures[i].rgba() == again.textures[i].rgba()) << again.textures[i].name();
  }
}

TEST(PalvioRoom, WritesByteIdenticalFilesAtomically) {
  TempDir tmp;
  const fs::path a = tmp.path() / "a", b = tmp.path() / "b";
  writePalvioRoom(a.string(), smallOptions());
  writePalvioRoom(b.string() + "/", smallOptions());  // a trailing slash names the same directory
  const auto files_a = readTree(a), files_b = readTree(b);
  ASSERT_TRUE(files_a.count("palvio_room.gltf"));
  ASSERT_TRUE(files_a.count("palvio_room.bin"));
  for (const char* name : kShell)
    EXPECT_TRUE(files_a.count(std::string("textures/") + name + ".png")) << name;
  EXPECT_EQ(files_a.size(), 2u + smallRoom().textures.size());
  ASSERT_EQ(files_a.size(), files_b.size());
  for (const auto& [name, bytes] : files_a) {
    ASSERT_TRUE(files_b.count(name)) << name;
    EXPECT_TRUE(bytes == files_b.at(name)) << name << " differs";
  }
  EXPECT_NE(files_a.at("palvio_room.gltf").find("\"textures/floor.png\""), std::string::npos);
  EXPECT_NE(files_a.at("palvio_room.gltf").find("\"palvio_room.bin\""), std::string::npos);
  // Only a and b in the parent: no temporary directory is left behind.
  std::set<std::string> entries;
  for (const auto& e : fs::directory_iterator(tmp.path())) entries.insert(e.path().filename().string());
  EXPECT_EQ(entries, (std::set<std::string>{"a", "b"}));

  // Writing again replaces a previous scene; a directory with other content is left alone.
  RoomOptions other = smallOptions();
  other.seed = 7;
  writePalvioRoom(a.string(), other);
  EXPECT_FALSE(readTree(a).at("textures/floor.png") == files_b.at("textures/floor.png"));
  const fs::path foreign = tmp.path() / "foreign";
  fs::create_directories(foreign);
  std::ofstream(foreign / "keep.txt") << "mine";
  EXPECT_THROW(writePalvioRoom(foreign.string(), smallOptions()), std::runtime_error);
  EXPECT_TRUE(fs::exists(foreign / "keep.txt"));
  EXPECT_FALSE(fs::exists(foreign / "palvio_room.gltf"));
}

TEST(PalvioRoom, FileRoundTripGivesTheSameScene) {
  TempDir tmp;
  writePalvioRoom((tmp.path() / "room").string(), smallOptions());
  std::vector<std::string> warnings;
  const Scene loaded = loadGltf((tmp.path() / "room" / "palvio_room.gltf").string(), &warnings);
  EXPECT_TRUE(warnings.empty()) << warnings.front();
  const Scene& built = smallRoom();
  EXPECT_EQ(loaded.triangleCount(), built.triangleCount());
  ASSERT_EQ(loaded.meshes.size(), built.meshes.size());
  for (size_t i = 0; i < built.meshes.size(); ++i) {
    const Mesh& l = loaded.meshes[i];
    const Mesh& m = built.meshes[i];
    SCOPED_TRACE(m.name);
    ASSERT_EQ(l.positions.size(), m.positions.size());
    float worst = 0;
    for (size_t k = 0; k < m.positions.size(); ++k)
      worst = std::max(worst, (l.positions[k] - m.positions[k]).norm());
    EXPECT_LE(worst, 1e-6f);
    EXPECT_EQ(l.indices, m.indices);
    EXPECT_EQ(l.material, m.material);
  }
  expectIdentical(built, loaded);  // in fact bit for bit, texels included
}

TEST(PalvioRoom, TexturesAreDetailedAndDistinct) {
  const Scene& scene = smallRoom();
  const RoomOptions o = smallOptions();
  std::vector<const Texture*> large;
  for (const char* name : kShell) {
    const int m = materialIndex(scene, name);
    ASSERT_GE(m, 0) << name;
    const Texture& t =
        scene.textures[static_cast<size_t>(scene.materials[static_cast<size_t>(m)].base_color.texture)];
    large.push_back(&t);
    // One texture per surface at texture_size / 10 texels per metre (floor and ceiling: 8 m x 10 m,
    // long walls 10 m x 3 m, short walls 8 m x 3 m), edges rounded to multiples of 8.
    const std::string n = name;
    const double w_m = (n == "floor" || n == "ceiling" || n == "wall_south" || n == "wall_north") ? 8 : 10;
    const double h_m = (n == "floor" || n == "ceiling") ? 10 : 3;
    EXPECT_NEAR(t.width(), o.texture_size * w_m / 10, 4.0) << name;
    EXPECT_NEAR(t.height(), o.texture_size * h_m / 10, 4.0) << name;
    // Shi-Tomasi threshold 100 = an RMS gradient of 10 grey levels per texel in the weakest direction,
    // far above quantisation: such a block is a trackable corner wherever a texel maps to about a
    // pixel. A 21 x 21 px KLT window covers ~7 such blocks, so a fraction >= 0.4 leaves a couple of
    // candidates in every window on the surface. Measured: 0.78-0.98 at texture_size 256, 0.56-0.80
    // at 2048 (DefaultOptions).
    const double fraction = cornerBlockFraction(t, 100.0);
    std::printf("  %-10s %4d x %4d  corner blocks %.2f\n", name, t.width(), t.height(), fraction);
    EXPECT_GE(fraction, 0.4) << name;
  }
  for (size_t i = 0; i < large.size(); ++i) {
    for (size_t j = i + 1; j < large.size(); ++j) {
      // Compare the common top-left region texel by texel: most texels must differ.
      const int w = std::min(large[i]->width(), large[j]->width()),
                h = std::min(large[i]->height(), large[j]->height());
      long same = 0;
      for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
          const size_t a = (static_cast<size_t>(y) * large[i]->width() + x) * 4,
                       b = (static_cast<size_t>(y) * large[j]->width() + x) * 4;
          same += std::equal(&large[i]->rgba()[a], &large[i]->rgba()[a] + 3, &large[j]->rgba()[b]);
        }
      }
      EXPECT_LT(static_cast<double>(same) / (static_cast<double>(w) * h), 0.2)
          << large[i]->name() << " vs " << large[j]->name();
    }
  }
}

TEST(PalvioRoom, DefaultOptions) {
  const auto t0 = std::chrono::steady_clock::now();
  const Scene scene = makePalvioRoom();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("  makePalvioRoom(): %zu triangles, %zu meshes, %.2f s\n", scene.triangleCount(),
              scene.meshes.size(), seconds);
  EXPECT_GT(scene.triangleCount(), 90000u);
  EXPECT_LT(scene.triangleCount(), 115000u);
  expectFlightVolumeFree(scene);  // more clutter than at detail 0.25
  expectWindingMatchesNormals(scene);
  const int floor = materialIndex(scene, "floor");
  ASSERT_GE(floor, 0);
  const Texture& t =
      scene.textures[static_cast<size_t>(scene.materials[static_cast<size_t>(floor)].base_color.texture)];
  EXPECT_EQ(t.height(), 2048);  // 10 m at 204.8 texels/m: 4.9 mm per texel
  EXPECT_EQ(t.width(), 1640);
  for (const char* name : kShell) {
    const int m = materialIndex(scene, name);
    const Texture& tex =
        scene.textures[static_cast<size_t>(scene.materials[static_cast<size_t>(m)].base_color.texture)];
    const double fraction = cornerBlockFraction(tex, 100.0);
    std::printf("  %-10s %4d x %4d  corner blocks %.2f\n", name, tex.width(), tex.height(), fraction);
    EXPECT_GE(fraction, 0.4) << name;  // see TexturesAreDetailedAndDistinct
  }
}

}  // namespace
}  // namespace palsim::scenes
