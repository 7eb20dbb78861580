// Exactness of the renderer's geometry, tied to the lens model: ranges inside a sphere and over a
// plane, known points at the pixels the lens projects them to, render -> lift consistency, rolling
// shutter and motion blur against the pose function, and determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <mutex>
#include <set>
#include <tbb/task_arena.h>

#include "render/image_io.h"
#include "render/renderer.h"
#include "scenes/palvio_room.h"
#include "sim/camera/lens_info.h"
#include "sim/camera/ray_table.h"
#include "sim/io/calibration_io.h"
#include "sim/sequence/ray_view.h"

namespace palsim {
namespace {

const char* kPalFile = PALSIM_SOURCE_DIR "/config/calib/pal_camodocal.yaml";

camera::Camera palCamera() { return io::readCalibration(kPalFile).camera; }

// A small PAL-like camera (same lens, a quarter of the resolution) to keep the tests fast.
camera::Camera smallPal() {
  const auto full = std::get<camera::ScaramuzzaCamera<double>>(palCamera().model());
  camera::ScaramuzzaCamera<double>::VecX poly = full.poly();
  // Scaling the image by s: sensor coordinates scale by s, so a_i -> a_i s^(1-i).
  const double s = 0.25;
  for (int i = 0; i < poly.size(); ++i) poly(i) *= std::pow(s, 1 - i);
  camera::ScaramuzzaCamera<double> small(320, 240, poly, {}, 1, 0, 0, full.cx() * s, full.cy() * s);
  small.setBand(full.thetaMinRad(), full.thetaMaxRad());
  return camera::Camera(small);
}

scenes::Mesh sphereMesh(double radius, const Eigen::Vector3d& center, int n_lon, int n_lat) {
  scenes::Mesh m;
  m.name = "sphere";
  for (int j = 0; j <= n_lat; ++j)
    for (int i = 0; i <= n_lon; ++i) {
      const double th = M_PI * j / n_lat, ph = 2 * M_PI * i / n_lon;
      m.positions.push_back(
          (center + radius * Eigen::Vector3d(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)))
              .cast<float>());
    }
  for (int j = 0; j < n_lat; ++j)
    for (int i = 0; i < n_lon; ++i) {
      const std::uint32_t a = j * (n_lon + 1) + i, b = a + 1, c = a + n_lon + 1, d = c + 1;
      m.indices.insert(m.indices.end(), {a, c, b, b, c, d});
    }
  return m;
}

// Square of half-size h in the plane through `center` with normal n, as two triangles.
scenes::Mesh quadMesh(const Eigen::Vector3d& center, const Eigen::Vector3d& n, double h, int material = -1) {
  Eigen::Vector3d a = n.unitOrthogonal(), b = n.cross(a).normalized();
  scenes::Mesh m;
  m.name = "quad";
  for (const auto& [x, y] : {std::pair{-1, -1}, {1, -1}, {1, 1}, {-1, 1}})
    m.positions.push_back((center + h * (x * a + y * b)).cast<float>());
  m.indices = {0, 1, 2, 0, 2, 3};
  m.material = material;
  return m;
}

render::RenderOptions flatOptions() {
  render::RenderOptions o;
  o.shading.point_lights.clear();
  o.shading.ambient = Eigen::Vector3f::Constant(0.5f);
  return o;
}

Eigen::Isometry3d pose(const Eigen::Vector3d& t, const Eigen::Vector3d& axis_angle) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (axis_angle.norm() > 0) T.linear() = Eigen::AngleAxisd(axis_angle.norm(), axis_angle.normalized()).toRotationMatrix();
  T.translation() = t;
  return T;
}

// Inside a sphere of radius R every valid pixel sees range R. The mesh is a 720 x 360 lat-long
// sphere: its flat triangles lie inside the sphere by at most R rho^2 / 2, rho = the angular
// circumradius of a triangle (0.707 x 0.5 deg) -> 3.8e-5 R; float hit distances add ~1e-7 R.
// So 1e-4 relative holds with margin.
TEST(RenderGeometry, RangeInsideASphereIsTheRadius) {
  scenes::Scene scene;
  const double R = 3.0;
  const Eigen::Vector3d c(0.3, -0.2, 1.4);
  scene.meshes.push_back(sphereMesh(R, c, 720, 360));
  render::Renderer renderer(scene);
  const camera::Camera cam = palCamera();
  const camera::RayTable table = camera::buildRayTable(cam, {});
  const Eigen::Isometry3d T = pose(c, Eigen::Vector3d(0.3, -0.5, 0.9));
  render::RenderOutput out;
  renderer.render(sequence::viewOf(table), [&](std::int64_t) { return T; }, 0, flatOptions(), &out);
  double max_rel = 0;
  size_t n = 0;
  for (size_t i = 0; i < out.range_m.size(); ++i) {
    if (!out.valid[i]) {
      EXPECT_EQ(out.range_m[i], 0.f);
      continue;
    }
    ++n;
    max_rel = std::max(max_rel, std::abs(out.range_m[i] - R) / R);
  }
  std::printf("sphere: max |range - R| / R = %.3g over %zu pixels\n", max_rel, n);
  EXPECT_EQ(n, table.pixelCount());
  EXPECT_LT(max_rel, 1e-4);
}

// A floor plane at distance d below the camera: range = d / |cos| of the angle between the ray and
// the plane normal, seen on the negative plane of an upward-looking PAL. Planar geometry is exact,
// so only float rounding remains (~1e-7 relative); bound 1e-5 relative.
TEST(RenderGeometry, RangeToAPlaneIsDOverCos) {
  scenes::Scene scene;
  const double d = 1.3;
  scene.meshes.push_back(quadMesh(Eigen::Vector3d(0, 0, -d), Eigen::Vector3d::UnitZ(), 500.0));
  render::Renderer renderer(scene);
  const camera::Camera cam = palCamera();
  const camera::RayTable table = camera::buildRayTable(cam, {});
  render::RenderOutput out;
  renderer.render(sequence::viewOf(table), [](std::int64_t) { return Eigen::Isometry3d::Identity(); }, 0,
                  flatOptions(), &out);
  double max_rel = 0;
  size_t hits = 0;
  for (size_t k = 0; k < table.pixelCount(); ++k) {
    const size_t i = table.pixel_index[k];
    const Eigen::Vector3d f = table.center_direction[k].cast<double>().normalized();
    if (f.z() > -0.01) {  // the plane is only below (and grazing rays may pass its 500 m edge)
      if (f.z() >= 0) {
        EXPECT_EQ(out.range_m[i], 0.f);
      }
      continue;
    }
    ++hits;
    const double expected = d / -f.z();
    max_rel = std::max(max_rel, std::abs(out.range_m[i] - expected) / expected);
  }
  std::printf("plane: max relative range error %.3g over %zu pixels on the negative plane\n", max_rel, hits);
  EXPECT_GT(hits, 200000u);
  EXPECT_LT(max_rel, 1e-5);
}

// Render -> lift: the camera centre plus unproject(pixel) * range lands on the surface that was
// hit, for a posed camera. The plane z = -1 is hit by all downward rays; float rays and hit
// distances of ~1..20 m give ~1e-6 m, bound 1e-5 m.
TEST(RenderGeometry, LiftedRangeLandsOnTheSurface) {
  scenes::Scene scene;
  scene.meshes.push_back(quadMesh(Eigen::Vector3d(0, 0, -1), Eigen::Vector3d::UnitZ(), 500.0));
  scene.meshes.push_back(quadMesh(Eigen::Vector3d(2.5, 0, 0), Eigen::Vector3d::UnitX(), 500.0));
  render::Renderer renderer(scene);
  const camera::Camera cam = palCamera();
  const camera::RayTable table = camera::buildRayTable(cam, {});
  const Eigen::Isometry3d T = pose(Eigen::Vector3d(0.2, 0.1, 0.4), Eigen::Vector3d(0.2, 0.1, 0.7));
  render::RenderOptions opt = flatOptions();
  opt.want_ids = true;
  opt.want_normals = true;
  render::RenderOutput out;
  renderer.render(sequence::viewOf(table), [&](std::int64_t) { return T; }, 0, opt, &out);
  double max_err = 0;
  size_t n = 0;
  for (int v = 0; v < cam.height(); ++v)
    for (int u = 0; u < cam.width(); ++u) {
      const size_t i = size_t(v) * cam.width() + u;
      if (out.range_m[i] <= 0 || out.range_m[i] > 20) continue;
      Eigen::Vector3d f;
      ASSERT_TRUE(cam.unproject(Eigen::Vector2d(u, v), &f));
      const Eigen::Vector3d p = T * (f * double(out.range_m[i]));
      const double err = out.mesh_id[i] == 0 ? std::abs(p.z() + 1) : std::abs(p.x() - 2.5);
      ASSERT_LT(out.mesh_id[i], 2u);
      const Eigen::Vector3d n_expected =
          out.mesh_id[i] == 0 ? Eigen::Vector3d(Eigen::Vector3d::UnitZ()) : Eigen::Vector3d(-Eigen::Vector3d::UnitX());
      EXPECT_GT(out.normal_world[i].cast<double>().dot(n_expected), 0.999999);
      max_err = std::max(max_err, err);
      ++n;
    }
  std::printf("render->lift: max distance to the hit surface %.3g m over %zu pixels\n", max_err, n);
  EXPECT_GT(n, 300000u);
  EXPECT_LT(max_err, 1e-5);
}

// Small emissive squares at known 3D points appear where the lens model projects them. Each square
// faces the camera and spans ~3 px; its intensity centroid (25 stratified samples per pixel) is
// compared with project(point). Sources of error: the 5x5 jittered sub-pixel sampling of the
// square's edges (coverage quantized to 1/25 per edge pixel, ~0.02 px on the centroid), and the
// lens's curvature across the square: the image of its centre is not the centroid of its image
// (second order in the size: 0.04 px measured at 3 px, 0.08 px at 4 px). Bound 0.1 px.
TEST(RenderGeometry, KnownPointsAppearAtTheirProjections) {
  const camera::Camera cam = palCamera();
  const auto& model = std::get<camera::ScaramuzzaCamera<double>>(cam.model());
  scenes::Scene scene;
  scenes::Material glow;
  glow.base_color_factor = Eigen::Vector4f(0, 0, 0, 1);
  glow.emissive_factor = Eigen::Vector3f::Constant(0.8f);
  scene.materials.push_back(glow);
  std::vector<Eigen::Vector3d> points;
  for (double theta_deg : {45.0, 70.0, 89.0, 100.0, 112.0})
    for (double phi_deg : {10.0, 100.0, 200.0, 300.0}) {
      const double th = theta_deg * M_PI / 180, ph = (phi_deg + theta_deg) * M_PI / 180;
      const Eigen::Vector3d f(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th));
      const double dist = 2.0;
      points.push_back(f * dist);
      // ~3 px wide: half-size = 1.5 px / (px per rad at this angle) * distance.
      const camera::RingResolution ring = camera::ringResolution(cam, th);
      const double px_per_rad = 0.5 * (ring.radial_px_per_deg + ring.tangential_px_per_deg) * 180 / M_PI;
      scene.meshes.push_back(quadMesh(f * dist, -f, 1.5 / px_per_rad * dist, 0));
    }
  render::Renderer renderer(scene);
  camera::RayTableOptions to;
  to.spp = 25;
  const camera::RayTable table = camera::buildRayTable(cam, to);
  render::RenderOptions opt = flatOptions();
  opt.shading.ambient.setZero();
  render::RenderOutput out;
  renderer.render(sequence::viewOf(table), [](std::int64_t) { return Eigen::Isometry3d::Identity(); }, 0, opt, &out);
  double max_err = 0;
  int negative = 0;
  for (const Eigen::Vector3d& p : points) {
    Eigen::Vector2d px;
    ASSERT_TRUE(model.project(p, &px));
    double sw = 0, su = 0, sv = 0;
    for (int v = int(px.y()) - 6; v <= int(px.y()) + 6; ++v)
      for (int u = int(px.x()) - 6; u <= int(px.x()) + 6; ++u) {
        const double w = out.image[size_t(v) * cam.width() + u];
        sw += w;
        su += w * u;
        sv += w * v;
      }
    ASSERT_GT(sw, 0) << "no blob near " << px.transpose();
    const double err = (Eigen::Vector2d(su / sw, sv / sw) - px).norm();
    max_err = std::max(max_err, err);
    if (p.z() < 0) ++negative;
  }
  std::printf("known points: max centroid - projection %.3g px over %zu points (%d on the negative plane)\n",
              max_err, points.size(), negative);
  EXPECT_EQ(negative, 8);
  EXPECT_LT(max_err, 0.1);
}

// Rolling shutter: row r is exposed at t + r * line_delay, and its range is the one of the pose at
// that time (camera rising at 1 m/s above a floor at z = 0). Bound as for the plane test.
TEST(RenderGeometry, RollingShutterRowsSeeTheirOwnPose) {
  scenes::Scene scene;
  scene.meshes.push_back(quadMesh(Eigen::Vector3d(0, 0, 0), Eigen::Vector3d::UnitZ(), 500.0));
  render::Renderer renderer(scene);
  const camera::Camera cam = smallPal();
  camera::RayTableOptions to;
  to.line_delay_ns = 100'000;  // 0.1 ms per row: 24 ms per frame
  const camera::RayTable table = camera::buildRayTable(cam, to);
  const std::int64_t t0 = 5'000'000'000;
  auto height = [&](std::int64_t t) { return 1.0 + 1.0 * double(t - t0) * 1e-9; };
  std::set<std::int64_t> asked;
  std::mutex m;
  render::RenderOutput out;
  renderer.render(
      sequence::viewOf(table),
      [&](std::int64_t t) {
        std::lock_guard<std::mutex> lock(m);
        asked.insert(t);
        return pose(Eigen::Vector3d(0, 0, height(t)), Eigen::Vector3d::Zero());
      },
      t0, flatOptions(), &out);
  EXPECT_EQ(asked.size(), size_t(cam.height()));
  double max_rel = 0;
  size_t n = 0;
  for (size_t k = 0; k < table.pixelCount(); ++k) {
    const Eigen::Vector3d f = table.center_direction[k].cast<double>().normalized();
    if (f.z() > -0.01) continue;
    const int row = int(table.pixel_index[k] / std::uint32_t(cam.width()));
    const double expected = height(t0 + row * to.line_delay_ns) / -f.z();
    max_rel = std::max(max_rel, std::abs(out.range_m[table.pixel_index[k]] - expected) / expected);
    ++n;
  }
  EXPECT_GT(n, 10000u);
  EXPECT_LT(max_rel, 1e-5);
}

// Motion blur averages sub-frame poses at exactly t + E ((j + 0.5) / B - 0.5): the pose function
// is asked for those times, and the blurred image is the mean of the B sharp images (each sharp
// image rounds to 1/2 DN, so the mean of the rounded images is within 0.5 DN of the blurred one).
TEST(RenderGeometry, MotionBlurAveragesTheSubframePoses) {
  scenes::Scene scene;
  scenes::Material striped;
  scene.materials.push_back(striped);
  for (int i = -15; i <= 15; ++i)  // a grid of bright tiles on the floor
    for (int j = -15; j <= 15; ++j)
      scene.meshes.push_back(quadMesh(Eigen::Vector3d(0.2 * i, 0.2 * j, -1), Eigen::Vector3d::UnitZ(), 0.06, 0));
  render::Renderer renderer(scene);
  const camera::Camera cam = smallPal();
  const camera::RayTable table = camera::buildRayTable(cam, {});
  const std::int64_t t0 = 1'000'000'000, E = 8'000'000;
  auto T = [&](std::int64_t t) { return pose(Eigen::Vector3d(20.0 * double(t - t0) * 1e-9, 0, 0), Eigen::Vector3d::Zero()); };
  render::RenderOptions blur = flatOptions();
  blur.shading.ambient = Eigen::Vector3f::Constant(0.9f);
  blur.motion.exposure_ns = E;
  blur.motion.blur_samples = 4;
  std::set<std::int64_t> asked;
  std::mutex m;
  render::RenderOutput out_blur;
  renderer.render(
      sequence::viewOf(table),
      [&](std::int64_t t) {
        std::lock_guard<std::mutex> lock(m);
        asked.insert(t);
        return T(t);
      },
      t0, blur, &out_blur);
  const std::set<std::int64_t> expected = {t0, t0 - 3'000'000, t0 - 1'000'000, t0 + 1'000'000, t0 + 3'000'000};
  EXPECT_EQ(asked, expected);
  render::RenderOptions sharp = blur;
  sharp.motion.exposure_ns = 0;
  std::vector<double> mean(out_blur.image.size(), 0);
  for (std::int64_t off : {-3'000'000, -1'000'000, 1'000'000, 3'000'000}) {
    render::RenderOutput o;
    renderer.render(sequence::viewOf(table), [&](std::int64_t t) { return T(t); }, t0 + off, sharp, &o);
    for (size_t i = 0; i < mean.size(); ++i) mean[i] += o.image[i] / 4.0;
  }
  double max_diff = 0;
  int blurred = 0;
  for (size_t i = 0; i < mean.size(); ++i) {
    max_diff = std::max(max_diff, std::abs(mean[i] - out_blur.image[i]));
    blurred += mean[i] != std::round(mean[i]);
  }
  EXPECT_GT(blurred, 100);  // the bars really smear
  EXPECT_LE(max_diff, 1.0);
}

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

// Same inputs and seed: byte-identical PNG and EXR, with noise on; another seed changes the image.
TEST(RenderGeometry, OutputIsDeterministic) {
  scenes::Scene scene;
  scene.meshes.push_back(sphereMesh(3.0, Eigen::Vector3d::Zero(), 90, 45));
  render::Renderer renderer(scene);
  const camera::Camera cam = smallPal();
  camera::RayTableOptions to;
  to.spp = 4;
  to.seed = 3;
  const camera::RayTable table = camera::buildRayTable(cam, to);
  render::RenderOptions opt;
  opt.sensor.read_noise_dn = 2.0;
  opt.sensor.electrons_per_dn = 4.0;
  opt.sensor.seed = 11;
  const auto dir = std::filesystem::temp_directory_path() / ("palsim_render_det_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::vector<std::string> pngs, exrs;
  for (std::uint64_t seed : {11, 11, 12}) {
    opt.sensor.seed = seed;
    render::RenderOutput out;
    renderer.render(sequence::viewOf(table), [](std::int64_t) { return Eigen::Isometry3d::Identity(); }, 42, opt, &out);
    const std::string png = (dir / ("img" + std::to_string(pngs.size()) + ".png")).string();
    const std::string exr = (dir / ("d" + std::to_string(exrs.size()) + ".exr")).string();
    render::writePng(png, out.width, out.height, out.channels, out.image);
    render::writeExr(exr, out.width, out.height, out.range_m, "Y", "range_along_ray_m");
    pngs.push_back(slurp(png));
    exrs.push_back(slurp(exr));
    int w, h;
    EXPECT_EQ(render::readExr(exr, &w, &h), out.range_m);
  }
  EXPECT_EQ(pngs[0], pngs[1]);
  EXPECT_EQ(exrs[0], exrs[1]);
  EXPECT_NE(pngs[0], pngs[2]);
  EXPECT_EQ(exrs[0], exrs[2]);  // the noise seed does not touch the geometry
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace palsim

namespace palsim {
namespace {

// An n x n RGBA8 texture of random bytes (a 64-bit LCG, so the same on every platform).
std::vector<std::uint8_t> noiseRgba(int n, std::uint64_t seed) {
  std::vector<std::uint8_t> rgba(size_t(n) * size_t(n) * 4);
  for (auto& b : rgba) {
    seed = seed * 6364136223846793005ULL + 1442695040888963407ULL;
    b = std::uint8_t(seed >> 56);
  }
  return rgba;
}

// The gray packet path (luminance pyramids, gray lights and factors) gives the luminance of the RGB
// path: each RGB channel rounds to 0.5 DN and the gray image to 0.5 DN, so |gray - Y(rgb)| <= 1 DN.
// The scene is a randomly coloured, mip-mapped texture on a floor and a wall, seen at all distances.
TEST(RenderShading, GrayFastPathEqualsTheLuminanceOfRgb) {
  scenes::Scene scene;
  std::vector<std::uint8_t> rgba = noiseRgba(256, 12345);
  for (size_t i = 3; i < rgba.size(); i += 4) rgba[i] = 255;
  scene.textures.emplace_back("noise", 256, 256, rgba);
  scenes::Material m;
  m.base_color.texture = 0;
  scene.materials.push_back(m);
  using Plane = std::pair<Eigen::Vector3d, Eigen::Vector3d>;
  for (const auto& [c, n] : {Plane{Eigen::Vector3d(0, 0, -1), Eigen::Vector3d(0, 0, 1)},
                             Plane{Eigen::Vector3d(2, 0, 0), Eigen::Vector3d(-1, 0, 0)}}) {
    scenes::Mesh q = quadMesh(c, n, 6.0, 0);
    q.uv0 = {{0, 0}, {8, 0}, {8, 8}, {0, 8}};  // repeat wrap: 8 periods over 12 m
    scene.meshes.push_back(q);
  }
  render::Renderer renderer(scene);
  const camera::Camera cam = smallPal();
  camera::RayTableOptions to;
  to.spp = 4;
  const camera::RayTable table = camera::buildRayTable(cam, to);
  render::RenderOptions opt;  // default lights: gray
  render::RenderOutput gray, rgb;
  auto T = [](std::int64_t) { return Eigen::Isometry3d::Identity(); };
  renderer.render(sequence::viewOf(table), T, 0, opt, &gray);
  opt.sensor.rgb = true;
  renderer.render(sequence::viewOf(table), T, 0, opt, &rgb);
  ASSERT_EQ(rgb.channels, 3);
  double max_diff = 0;
  long textured = 0;
  for (size_t i = 0; i < gray.image.size(); ++i) {
    const double y = 0.2126 * rgb.image[3 * i] + 0.7152 * rgb.image[3 * i + 1] + 0.0722 * rgb.image[3 * i + 2];
    max_diff = std::max(max_diff, std::abs(y - gray.image[i]));
    textured += gray.range_m[i] > 0;
  }
  EXPECT_GT(textured, 20000);
  EXPECT_LE(max_diff, 1.0);
}

// Gray output of other materials: a colour factor (folded into a pyramid of its own), an emissive
// texture with a colour factor (a second lookup), nearest filtering (left to the general path, lane
// by lane) and a plain texture all give the luminance of the RGB render.
TEST(RenderShading, GrayPacketsMatchRgbForColouredEmissiveAndNearestMaterials) {
  scenes::Scene scene;
  const std::vector<std::uint8_t> rgba = noiseRgba(64, 99);
  scene.textures.emplace_back("noise", 64, 64, rgba);
  scenes::Sampler nearest;
  nearest.min_filter = nearest.mag_filter = scenes::FilterMode::kNearest;
  scene.textures.emplace_back("noise nearest", 64, 64, rgba, nearest);
  scenes::Material coloured, glowing, blocky, plain;
  coloured.base_color_factor = Eigen::Vector4f(0.9f, 0.3f, 0.1f, 1);
  coloured.base_color.texture = 0;
  glowing.base_color.texture = 0;
  glowing.emissive.texture = 0;
  glowing.emissive_factor = Eigen::Vector3f::Constant(0.2f);
  blocky.base_color.texture = 1;
  plain.base_color.texture = 0;
  scene.materials = {coloured, glowing, blocky, plain};
  using Plane = std::pair<Eigen::Vector3d, Eigen::Vector3d>;
  const Plane planes[] = {{Eigen::Vector3d(0, 0, -1), Eigen::Vector3d(0, 0, 1)},
                          {Eigen::Vector3d(2, 0, 0), Eigen::Vector3d(-1, 0, 0)},
                          {Eigen::Vector3d(-2, 0, 0), Eigen::Vector3d(1, 0, 0)},
                          {Eigen::Vector3d(0, 2, 0), Eigen::Vector3d(0, -1, 0)}};
  for (int m = 0; m < 4; ++m) {
    scenes::Mesh q = quadMesh(planes[m].first, planes[m].second, 6.0, m);
    q.uv0 = {{0, 0}, {8, 0}, {8, 8}, {0, 8}};
    scene.meshes.push_back(q);
  }
  render::Renderer renderer(scene);
  camera::RayTableOptions to;
  to.spp = 2;
  const camera::RayTable table = camera::buildRayTable(smallPal(), to);
  render::RenderOptions opt;
  opt.want_ids = true;
  render::RenderOutput gray, rgb;
  auto T = [](std::int64_t) { return Eigen::Isometry3d::Identity(); };
  renderer.render(sequence::viewOf(table), T, 0, opt, &gray);
  opt.sensor.rgb = true;
  renderer.render(sequence::viewOf(table), T, 0, opt, &rgb);
  double max_diff = 0;
  long seen[4] = {0, 0, 0, 0};
  for (size_t i = 0; i < gray.image.size(); ++i) {
    const double y = 0.2126 * rgb.image[3 * i] + 0.7152 * rgb.image[3 * i + 1] + 0.0722 * rgb.image[3 * i + 2];
    max_diff = std::max(max_diff, std::abs(y - gray.image[i]));
    if (gray.mesh_id[i] < 4) ++seen[gray.mesh_id[i]];
  }
  for (int m = 0; m < 4; ++m) EXPECT_GT(seen[m], 2000) << "mesh " << m;
  EXPECT_LE(max_diff, 1.0);
}

}  // namespace
}  // namespace palsim

namespace palsim {
namespace {

// A sphere of radius 3 m around the camera that emits 1 everywhere and reflects nothing, and options
// without lights: every pixel's radiance is exactly 1 (a flat field).
scenes::Scene glowingSphere() {
  scenes::Scene scene;
  scenes::Material glow;
  glow.base_color_factor = Eigen::Vector4f(0, 0, 0, 1);
  glow.emissive_factor = Eigen::Vector3f::Ones();
  scene.materials.push_back(glow);
  scenes::Mesh sphere = sphereMesh(3.0, Eigen::Vector3d::Zero(), 40, 20);
  sphere.material = 0;
  scene.meshes.push_back(sphere);
  return scene;
}
render::RenderOptions unlit() {
  render::RenderOptions opt;
  opt.shading.ambient.setZero();
  opt.shading.point_lights.clear();
  return opt;
}

// The sensor noise has the model's statistics: a flat field of s DN gives, per pixel,
// d = gain (s + sqrt(s / e) n1) + read n2 with independent standard normals, i.e. mean gain s and
// variance gain^2 s / e + read^2 (+ 1/12 of rounding), with Gaussian tails, independent between
// neighbouring pixels and between frames. Tolerances: 4 standard errors of each estimate over N pixels.
TEST(RenderSensor, NoiseHasTheModelStatistics) {
  const scenes::Scene scene = glowingSphere();
  render::Renderer renderer(scene);
  const camera::RayTable table = camera::buildRayTable(smallPal(), {});
  render::RenderOptions opt = unlit();
  opt.sensor.gamma = 1.0;
  const double s = 40, gain = 2, e = 10, read = 1.5;
  opt.sensor.exposure = s / 255.0;
  opt.sensor.gain = gain;
  opt.sensor.electrons_per_dn = e;
  opt.sensor.read_noise_dn = read;
  opt.sensor.seed = 5;
  render::RenderOutput a, b;
  auto T = [](std::int64_t) { return Eigen::Isometry3d::Identity(); };
  renderer.render(sequence::viewOf(table), T, 1000, opt, &a);
  renderer.render(sequence::viewOf(table), T, 2000, opt, &b);
  const size_t n = table.pixelCount();
  const double mean_expected = gain * s, var_expected = gain * gain * s / e + read * read + 1.0 / 12;
  // Tail: the rounded draw is at least kTail = 13 DN (~3 sigma) from the mean iff the continuous one
  // is at least 12.5 DN away (the mean is an integer): P = erfc(12.5 / (sigma_c sqrt 2)).
  constexpr double kTail = 13;
  const double sigma_c = std::sqrt(gain * gain * s / e + read * read);
  const double p_tail = std::erfc((kTail - 0.5) / (sigma_c * std::sqrt(2.0)));
  double m = 0, v = 0, tail = 0, c_next = 0, c_frame = 0;
  std::vector<double> x(n), y(n);
  for (size_t k = 0; k < n; ++k) {
    x[k] = a.image[table.pixel_index[k]] - mean_expected;
    y[k] = b.image[table.pixel_index[k]] - mean_expected;
    m += x[k];
  }
  m /= double(n);
  for (size_t k = 0; k < n; ++k) {
    v += (x[k] - m) * (x[k] - m);
    tail += std::abs(x[k]) >= kTail;
    if (k + 1 < n) c_next += (x[k] - m) * (x[k + 1] - m);
    c_frame += (x[k] - m) * (y[k] - m);
  }
  v /= double(n - 1);
  const double rho_next = c_next / (double(n - 1) * v), rho_frame = c_frame / (double(n) * v);
  const double N = double(n), sd = std::sqrt(var_expected);
  std::printf("noise: %zu px, mean %+.4f DN (expected 0), variance %.3f (expected %.3f), >= 13 DN off %.5f "
              "(expected %.5f), correlation with the next pixel %+.4f, with the next frame %+.4f\n",
              n, m, v, var_expected, tail / N, p_tail, rho_next, rho_frame);
  EXPECT_NEAR(m, 0, 4 * sd / std::sqrt(N));
  EXPECT_NEAR(v, var_expected, 4 * var_expected * std::sqrt(2 / N));
  EXPECT_NEAR(tail / N, p_tail, 4 * std::sqrt(p_tail / N));
  EXPECT_LT(std::abs(rho_next), 4 / std::sqrt(N));
  EXPECT_LT(std::abs(rho_frame), 4 / std::sqrt(N));
}

// Gamma encoding is exact: a uniformly emissive sphere at exposure e gives d = 255 e at every pixel,
// encoded as round(255 (d / 255)^(1 / gamma)) (the renderer finds the code by thresholds, not pow).
TEST(RenderShading, GammaEncodingMatchesTheFormula) {
  const scenes::Scene scene = glowingSphere();
  render::Renderer renderer(scene);
  const camera::RayTable table = camera::buildRayTable(smallPal(), {});
  render::RenderOptions opt = unlit();
  render::RenderOutput out;
  // Linear steps over the whole range and log steps into the dark codes (where a gamma curve packs
  // many codes per DN), for a usual gamma and one below 1.
  std::vector<double> exposures;
  for (int i = 0; i <= 400; ++i) exposures.push_back(i / 400.0);
  for (int i = 0; i <= 300; ++i) exposures.push_back(std::pow(10.0, -6.0 + 6.0 * i / 300.0));
  for (const double gamma : {2.2, 0.6}) {
    opt.sensor.gamma = gamma;
    for (const double exposure : exposures) {
      opt.sensor.exposure = exposure;
      renderer.render(sequence::viewOf(table), [](std::int64_t) { return Eigen::Isometry3d::Identity(); }, 0, opt,
                      &out);
      const double d = 255.0 * opt.sensor.exposure;
      const double y = 255.0 * std::pow(d / 255.0, 1 / gamma);
      const int expected = int(std::lround(y));
      const size_t px = table.pixel_index[table.pixelCount() / 2];
      // Float radiance may differ from the double formula by ~1e-5 DN (relative 1e-7): allow the
      // code on either side only when y sits that close to a rounding threshold.
      if (std::abs(y - std::floor(y) - 0.5) > 1e-4 + 1e-6 * y / gamma) {
        ASSERT_EQ(int(out.image[px]), expected) << "gamma " << gamma << " exposure " << exposure;
      }
    }
  }
}

}  // namespace
}  // namespace palsim

namespace palsim {
namespace {

// Texture filtering that a tracker can live with: a floor covered by a 1-texel checker (2 mm
// texels, far below the pixel footprint beyond ~0.5 m) renders to an even gray wherever a pixel
// spans many texels (the mip level of the footprint averages the checker: linear mean 0.5), while
// the same floor without mip-mapping aliases into noise. Lighting is ambient only, so the expected
// value is 255 * 0.5 * ambient, gamma 1.
TEST(RenderShading, MipMappingRemovesCheckerAliasing) {
  auto render_floor = [](bool mipmaps, std::vector<double>* values) {
    scenes::Scene scene;
    const int n = 1024;
    std::vector<std::uint8_t> rgba(size_t(n) * n * 4, 255);
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x)
        if ((x + y) % 2) std::fill_n(&rgba[(size_t(y) * n + x) * 4], 3, std::uint8_t(0));
    scenes::Sampler sampler;
    sampler.mipmaps = mipmaps;
    scene.textures.emplace_back("checker", n, n, rgba, sampler);
    scenes::Material m;
    m.base_color.texture = 0;
    scene.materials.push_back(m);
    scenes::Mesh floor = quadMesh(Eigen::Vector3d(0, 0, -1.2), Eigen::Vector3d::UnitZ(), 4.0, 0);
    floor.uv0 = {{0, 0}, {4, 0}, {4, 4}, {0, 4}};  // 8 m = 4 periods of 1024 texels: 2 mm texels
    scene.meshes.push_back(floor);
    render::Renderer renderer(scene);
    const camera::RayTable table = camera::buildRayTable(palCamera(), {});
    render::RenderOptions opt;
    opt.shading.point_lights.clear();
    opt.shading.ambient = Eigen::Vector3f::Constant(0.8f);
    render::RenderOutput out;
    renderer.render(sequence::viewOf(table), [](std::int64_t) { return Eigen::Isometry3d::Identity(); }, 0, opt,
                    &out);
    for (size_t k = 0; k < table.pixelCount(); ++k) {
      const size_t i = table.pixel_index[k];
      // Pixels whose footprint on the floor spans >= 4 texels (8 mm): range * footprint >= 8 mm.
      if (out.range_m[i] > 0 && out.range_m[i] * table.footprint_rad[k] >= 0.008) values->push_back(out.image[i]);
    }
  };
  auto stats = [](const std::vector<double>& v, double* mean, double* sd) {
    double s = 0, s2 = 0;
    for (double x : v) s += x, s2 += x * x;
    *mean = s / v.size();
    *sd = std::sqrt(std::max(0.0, s2 / v.size() - *mean * *mean));
  };
  std::vector<double> filtered, aliased;
  render_floor(true, &filtered);
  render_floor(false, &aliased);
  ASSERT_GT(filtered.size(), 50000u);
  double mean_f, sd_f, mean_a, sd_a;
  stats(filtered, &mean_f, &sd_f);
  stats(aliased, &mean_a, &sd_a);
  std::printf("checker floor: mip-mapped mean %.1f sd %.2f DN; unfiltered mean %.1f sd %.1f DN (%zu px)\n", mean_f,
              sd_f, mean_a, sd_a, filtered.size());
  const double expected = 255 * 0.5 * 0.8;
  EXPECT_NEAR(mean_f, expected, 2.0);  // the mean of the checker in linear colour (8-bit mips: < 1 DN)
  EXPECT_LT(sd_f, 3.0);                // even gray: level blending and 8-bit rounding only
  EXPECT_GT(sd_a, 30.0);               // without mips the same pixels alias into black/white noise
}

}  // namespace
}  // namespace palsim

namespace palsim {
namespace {

// The same frame on 1, 2 and 3 worker threads is byte-identical: the packets (and so which triangle
// a ray through a shared edge reports) must not depend on how TBB splits the work.
TEST(RenderGeometry, OutputDoesNotDependOnTheThreadCount) {
  scenes::RoomOptions ro;
  ro.texture_size = 256;
  const scenes::Scene room = scenes::makePalvioRoom(ro);
  render::Renderer renderer(room);
  const io::Calibration calib = io::readCalibration(PALSIM_SOURCE_DIR "/config/calib/pal_camodocal.yaml");
  const camera::RayTable table = camera::buildRayTable(calib.camera, {});
  render::RenderOptions opt;
  opt.want_ids = true;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0.3, -0.7, 1.4);
  T.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  std::vector<render::RenderOutput> outs(3);
  for (int threads = 1; threads <= 3; ++threads) {
    tbb::task_arena arena(threads);
    arena.execute([&] {
      renderer.render(sequence::viewOf(table), [&](std::int64_t) { return T; }, 0, opt, &outs[threads - 1]);
    });
  }
  for (int i = 1; i < 3; ++i) {
    EXPECT_TRUE(outs[i].image == outs[0].image) << i + 1 << " threads";
    EXPECT_TRUE(outs[i].range_m == outs[0].range_m) << i + 1 << " threads";
    EXPECT_TRUE(outs[i].triangle_id == outs[0].triangle_id) << i + 1 << " threads";
  }
}

}  // namespace
}  // namespace palsim
