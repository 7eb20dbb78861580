// `palsim render`, `palsim bench render` and `palsim scene ...`: where lens models and the renderer
// meet (the renderer knows no lens; sim/camera builds the rays).
#include "tools/render_command.h"

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "render/image_io.h"
#include "render/renderer.h"
#include "scenes/palvio_room.h"
#include "scenes/scene.h"
#include "sim/camera/ray_table.h"
#include "sim/io/calibration_io.h"
#include "sim/sequence/ray_view.h"
#include "tools/cli_common.h"

namespace palsim::cli {

namespace {

constexpr const char* kBuiltinRoom = "builtin:palvio_room";

struct RenderCliOptions {
  std::string scene = kBuiltinRoom;
  std::string calib;
  std::string pose = "0 0 1.3 0 0 0 1";
  std::string out;
  std::string depth, normals, ids;
  int spp = 1;
  std::uint64_t seed = 0;
  std::int64_t t_ns = 0;
  bool rgb = false, shadows = false;
  double exposure = 1.0, gain = 1.0, read_noise = 0.0, electrons_per_dn = 0.0, gamma = 2.2;
  double vignetting_k1 = 0.0;
  int frames = 20;          // bench
  int texture_size = 2048;  // built-in room
};

scenes::Scene loadScene(const std::string& name, int texture_size) {
  if (name == kBuiltinRoom) {
    scenes::RoomOptions ro;
    ro.texture_size = texture_size;
    return scenes::makePalvioRoom(ro);
  }
  if (name.rfind("builtin:", 0) == 0) throw InputError("--scene: unknown built-in scene '" + name + "' (have: " + kBuiltinRoom + ")");
  std::vector<std::string> warnings;
  scenes::Scene s = scenes::loadGltf(name, &warnings);
  for (const auto& w : warnings) std::fprintf(stderr, "palsim: warning: %s\n", w.c_str());
  return s;
}

Eigen::Isometry3d parsePose(const std::string& text) {
  std::istringstream ss(text);
  double v[7];
  for (double& x : v)
    if (!(ss >> x)) throw InputError("--pose: expected 7 numbers 'tx ty tz qx qy qz qw' (T_world_cam, TUM order), got '" + text + "'");
  std::string rest;
  if (ss >> rest) throw InputError("--pose: expected 7 numbers, got extra '" + rest + "'");
  Eigen::Quaterniond q(v[6], v[3], v[4], v[5]);
  if (std::abs(q.norm() - 1) > 1e-3)
    throw InputError("--pose: the quaternion (qx qy qz qw) must have unit norm, got norm " + std::to_string(q.norm()));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
  return T;
}

render::RenderOptions renderOptions(const RenderCliOptions& o) {
  render::RenderOptions r;
  r.sensor.exposure = o.exposure;
  r.sensor.gain = o.gain;
  r.sensor.read_noise_dn = o.read_noise;
  r.sensor.electrons_per_dn = o.electrons_per_dn;
  r.sensor.gamma = o.gamma;
  r.sensor.rgb = o.rgb;
  r.sensor.seed = o.seed;
  r.shading.shadows = o.shadows;
  r.want_normals = !o.normals.empty();
  r.want_ids = !o.ids.empty();
  r.want_range = !o.depth.empty();
  try {
    r.validate();
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("render option ") + e.what());
  }
  return r;
}

camera::RayTable rayTable(const camera::Camera& cam, const RenderCliOptions& o, int spp) {
  camera::RayTableOptions to;
  to.spp = spp;
  to.seed = o.seed;
  to.vignetting_k1 = o.vignetting_k1;
  try {
    return camera::buildRayTable(cam, to);
  } catch (const std::invalid_argument& e) {
    throw InputError(std::string("--") + e.what());
  }
}

void runRender(const RenderCliOptions& o) {
  const io::Calibration calib = io::readCalibration(o.calib.empty() ? builtinCalibrationPath() : o.calib);
  const Eigen::Isometry3d T_world_cam = parsePose(o.pose);
  const render::RenderOptions ropt = renderOptions(o);
  const scenes::Scene scene = loadScene(o.scene, o.texture_size);
  render::Renderer renderer(scene);
  const camera::RayTable table = rayTable(calib.camera, o, o.spp);
  render::RenderOutput out;
  const auto t0 = std::chrono::steady_clock::now();
  renderer.render(sequence::viewOf(table), [&](std::int64_t) { return T_world_cam; }, o.t_ns, ropt, &out);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  render::writePng(o.out, out.width, out.height, out.channels, out.image);
  if (!o.depth.empty()) render::writeExr(o.depth, out.width, out.height, out.range_m, "Y", "range_along_ray_m");
  if (!o.normals.empty()) render::writeExrVector(o.normals, out.width, out.height, out.normal_world, "normal_world");
  if (!o.ids.empty()) render::writeExrIds(o.ids, out.width, out.height, out.mesh_id, out.triangle_id);
  std::printf("rendered %s: %d x %d, %zu valid pixels, %d spp, %zu triangles, BVH %.0f ms, frame %.1f ms\n",
              o.out.c_str(), out.width, out.height, table.pixelCount(), o.spp, renderer.stats().triangles,
              renderer.stats().bvh_build_ms, ms);
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : (v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]));
}

void runBench(const RenderCliOptions& o) {
  const io::Calibration calib = io::readCalibration(o.calib.empty() ? builtinCalibrationPath() : o.calib);
  const Eigen::Isometry3d T = parsePose(o.pose);
  render::RenderOptions ropt = renderOptions(o);
  const auto tg0 = std::chrono::steady_clock::now();
  const scenes::Scene scene = loadScene(o.scene, o.texture_size);
  const double scene_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - tg0).count();
  render::Renderer renderer(scene);
  const camera::RayTable t1 = rayTable(calib.camera, o, 1), t4 = rayTable(calib.camera, o, 4);
  std::printf("scene %s: %zu triangles, %zu textures, loaded/generated in %.0f ms\n", o.scene.c_str(),
              renderer.stats().triangles, scene.textures.size(), scene_ms);
  std::printf("camera %s %d x %d: %zu rays at 1 spp, %zu at 4 spp\n", calib.camera.modelName().c_str(),
              calib.camera.width(), calib.camera.height(), t1.direction.size(), t4.direction.size());
  std::printf("sensor: exposure %g, gain %g, read noise %g DN, %g electrons/DN (0: no shot noise), gamma %g, %s\n",
              o.exposure, o.gain, o.read_noise, o.electrons_per_dn, o.gamma, o.rgb ? "RGB" : "gray");
  std::printf("bvh_build_ms=%.1f shading_tables_ms=%.1f\n", renderer.stats().bvh_build_ms,
              renderer.stats().shading_tables_ms);
  render::RenderOutput out;
  auto pose = [&](std::int64_t t) {  // a slow turn, so frames differ
    Eigen::Isometry3d Tt = T;
    Tt.linear() = T.linear() * Eigen::AngleAxisd(1e-9 * double(t), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    return Tt;
  };
  auto timeFrames = [&](const camera::RayTable& table) {
    std::vector<double> ms;
    for (int f = -2; f < o.frames; ++f) {  // 2 warm-up frames
      const auto a = std::chrono::steady_clock::now();
      renderer.render(sequence::viewOf(table), pose, std::int64_t(f) * 33'333'333, ropt, &out);
      if (f >= 0) ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
    }
    return median(ms);
  };
  auto timeTrace = [&](const camera::RayTable& table) {
    std::vector<double> ms;
    for (int f = -2; f < o.frames; ++f) {
      const auto a = std::chrono::steady_clock::now();
      renderer.traceOnly(sequence::viewOf(table), pose(std::int64_t(f) * 33'333'333));
      if (f >= 0) ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
    }
    return median(ms);
  };
  // Interleaved so that both see the same machine state.
  const double trace1 = timeTrace(t1);
  const double r1 = timeFrames(t1);
  const double r4 = timeFrames(t4);
  ropt.want_range = true;  // the ground-truth range map as well (one more ray per pixel at 4 spp)
  const double r1_range = timeFrames(t1);
  const double r4_range = timeFrames(t4);
  ropt.want_range = false;
  const double trace4 = timeTrace(t4);
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  std::printf("frames=%d (medians)  render 1 spp %.1f ms, 4 spp %.1f ms; with the range map %.1f / %.1f ms; "
              "bare tracing 1 spp %.1f ms, 4 spp %.1f ms\n",
              o.frames, r1, r4, r1_range, r4_range, trace1, trace4);
  std::printf("peak_rss_mb=%.0f\n", ru.ru_maxrss / 1024.0);
  std::printf("render_1spp_ms=%.1f render_4spp_ms=%.1f trace_1spp_ms=%.1f ratio_1spp=%.2f\n", r1, r4, trace1,
              trace1 > 0 ? r1 / trace1 : 0.0);
}

void runSceneInfo(const RenderCliOptions& o) {
  const scenes::Scene s = loadScene(o.scene, o.texture_size);
  const Eigen::Vector3f lo = s.boundsMin(), hi = s.boundsMax();
  std::printf("scene       %s\nmeshes      %zu\ntriangles   %zu\nmaterials   %zu\ntextures    %zu\n", s.name.c_str(),
              s.meshes.size(), s.triangleCount(), s.materials.size(), s.textures.size());
  std::printf("bounds      [%.3f, %.3f] x [%.3f, %.3f] x [%.3f, %.3f] m (world frame, z up)\n", lo.x(), hi.x(), lo.y(),
              hi.y(), lo.z(), hi.z());
}

void addRenderOptions(CLI::App* c, RenderCliOptions* o) {
  c->add_option("--scene", o->scene, "glTF scene (.gltf/.glb) or builtin:palvio_room")->capture_default_str();
  c->add_option("--calib", o->calib, "Calibration file (default: the built-in PAL)");
  c->add_option("--pose", o->pose, "T_world_cam as 'tx ty tz qx qy qz qw' (TUM order)")->capture_default_str();
  c->add_option("--seed", o->seed, "Seed of the sub-pixel jitter and the sensor noise")->capture_default_str();
  c->add_flag("--rgb", o->rgb, "Write RGB instead of gray");
  c->add_flag("--shadows", o->shadows, "Hard shadows of the lights");
  c->add_option("--exposure", o->exposure, "Exposure (DN = 255 exposure radiance)")->capture_default_str();
  c->add_option("--gain", o->gain, "Analog gain")->capture_default_str();
  c->add_option("--read-noise", o->read_noise, "Read noise sigma [DN]")->capture_default_str();
  c->add_option("--electrons-per-dn", o->electrons_per_dn, "Shot noise: electrons per DN (0 = off)")->capture_default_str();
  c->add_option("--gamma", o->gamma, "Output gamma (1 = linear; 2.2 = the usual camera tone curve)")->capture_default_str();
  c->add_option("--vignetting", o->vignetting_k1, "Vignetting k1: V = 1 + k1 theta^2")->capture_default_str();
  c->add_option("--texture-size", o->texture_size, "Texture size of the built-in room")->capture_default_str();
}

}  // namespace

void addRenderCommands(CLI::App& app) {
  auto o = std::make_shared<RenderCliOptions>();
  auto* render = app.add_subcommand("render", "Render one image (and range map) of a scene through a lens");
  addRenderOptions(render, o.get());
  render->add_option("--out,-o", o->out, "Output PNG")->required();
  render->add_option("--depth", o->depth, "Output range map (OpenEXR float32, metres along the ray)");
  render->add_option("--normals", o->normals, "Output world-frame normals (OpenEXR RGB float32)");
  render->add_option("--ids", o->ids, "Output mesh and triangle ids (OpenEXR uint32 channels 'mesh', 'triangle')");
  render->add_option("--spp", o->spp, "Samples per pixel")->capture_default_str();
  render->add_option("--time-ns", o->t_ns, "Frame timestamp (seeds the noise)")->capture_default_str();
  render->callback([o] { runRender(*o); });

  auto* bench = app.add_subcommand("bench", "Benchmarks");
  bench->require_subcommand(1);
  auto* br = bench->add_subcommand("render", "Render speed at 1 and 4 spp vs bare tracing of the same rays");
  // The full sensor model of the default sequence (config/sequences/palvio_default.yaml): read and
  // shot noise on, gamma 2.2.
  auto ob = std::make_shared<RenderCliOptions>();
  ob->read_noise = 1.0;
  ob->electrons_per_dn = 20;
  addRenderOptions(br, ob.get());
  br->add_option("--frames", ob->frames, "Frames per measurement (medians are reported)")->capture_default_str();
  br->callback([ob] { runBench(*ob); });

  auto* scene = app.add_subcommand("scene", "Scenes: inspect, export the built-in room");
  scene->require_subcommand(1);
  auto* info = scene->add_subcommand("info", "Meshes, triangles, textures and bounds of a scene");
  info->add_option("SCENE", o->scene, "glTF file or builtin:palvio_room")->capture_default_str();
  info->add_option("--texture-size", o->texture_size, "Texture size of the built-in room")->capture_default_str();
  info->callback([o] { runSceneInfo(*o); });
  auto* exp = scene->add_subcommand("export", "Write the built-in room as a glTF file (+ .bin + PNG textures)");
  exp->add_option("--out,-o", o->out, "Output folder")->required();
  exp->add_option("--texture-size", o->texture_size, "Texture size")->capture_default_str();
  exp->callback([o] {
    scenes::RoomOptions ro;
    ro.texture_size = o->texture_size;
    scenes::writePalvioRoom(o->out, ro);
    std::printf("wrote %s/palvio_room.gltf\n", o->out.c_str());
  });
}

}  // namespace palsim::cli
