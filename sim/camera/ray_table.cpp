#include "sim/camera/ray_table.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <tuple>

#include "common/splitmix64.h"

namespace palsim::camera {

namespace {

double unit(std::uint64_t h) { return double(h >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1)

}  // namespace

void RayTableOptions::validate() const {
  if (spp < 1 || spp > 1024) throw std::invalid_argument("spp: expected 1..1024, got " + std::to_string(spp));
  if (line_delay_ns < 0) throw std::invalid_argument("line_delay_ns: expected >= 0");
  if (!std::isfinite(vignetting_k1) || !std::isfinite(vignetting_k2))
    throw std::invalid_argument("vignetting_k1/k2: expected finite numbers");
}

std::vector<Eigen::Vector2d> subpixelOffsets(int spp, std::uint64_t seed, int u, int v) {
  std::vector<Eigen::Vector2d> out;
  out.reserve(spp);
  if (spp == 1) {
    out.emplace_back(0, 0);
    return out;
  }
  const std::uint64_t key = splitmix64(seed ^ splitmix64((std::uint64_t(std::uint32_t(v)) << 32) | std::uint32_t(u)));
  const int n = int(std::lround(std::sqrt(double(spp))));
  if (n * n == spp) {  // jittered n x n grid: one sample per stratum
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const std::uint64_t h = splitmix64(key + std::uint64_t(j * n + i) * 2 + 1);
        out.emplace_back((i + unit(h)) / n - 0.5, (j + unit(splitmix64(h))) / n - 0.5);
      }
  } else {  // R2 low-discrepancy sequence with a per-pixel rotation (Roberts 2018)
    const double g = 1.32471795724474602596, a1 = 1.0 / g, a2 = 1.0 / (g * g);
    const double r1 = unit(key), r2 = unit(splitmix64(key));
    for (int k = 0; k < spp; ++k) {
      out.emplace_back(std::fmod(r1 + a1 * k, 1.0) - 0.5, std::fmod(r2 + a2 * k, 1.0) - 0.5);
    }
  }
  return out;
}

RayTable buildRayTable(const Camera& camera, const RayTableOptions& options) {
  options.validate();
  RayTable t;
  t.width = camera.width();
  t.height = camera.height();
  t.spp = options.spp;
  const bool rolling = options.line_delay_ns > 0;
  if (rolling) {
    t.slot_time_ns.resize(t.height);
    for (int v = 0; v < t.height; ++v) t.slot_time_ns[v] = std::int64_t(v) * options.line_delay_ns;
  } else {
    t.slot_time_ns = {0};
  }
  const float inv_sqrt_spp = float(1.0 / std::sqrt(double(options.spp)));
  // Bands of 8-pixel tile rows are filled in parallel, then concatenated in order: the table is the
  // same whatever the thread count.
  auto fillBand = [&](RayTable& part, int tv_begin, int tv_end) {
    std::visit(
        [&](const auto& cam) {  // one dispatch per band
          RayTable& t_out = part;
          Eigen::Vector3d f, fu0, fu1, fv0, fv1;
          for (int tv = tv_begin; tv < tv_end; tv += 8)
            for (int tu = 0; tu < t.width; tu += 8)
              for (int v = tv; v < std::min(tv + 8, t.height); ++v)
                for (int u = tu; u < std::min(tu + 8, t.width); ++u) {
                  if (!cam.unproject(Eigen::Vector2d(u, v), &f)) continue;
                  // Angular size of the pixel: sqrt of its solid angle |df/du x df/dv|, by central
                  // differences over one pixel (one-sided at the rim of the model domain, where a
                  // neighbour does not lift; unproject writes bearings outside the band too).
                  cam.unproject(Eigen::Vector2d(u - 0.5, v), &fu0);
                  cam.unproject(Eigen::Vector2d(u + 0.5, v), &fu1);
                  cam.unproject(Eigen::Vector2d(u, v - 0.5), &fv0);
                  cam.unproject(Eigen::Vector2d(u, v + 0.5), &fv1);
                  auto diff = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) -> Eigen::Vector3d {
                    if (a.allFinite() && b.allFinite()) return b - a;
                    if (b.allFinite()) return 2 * (b - f);
                    if (a.allFinite()) return 2 * (f - a);
                    return Eigen::Vector3d::Zero();
                  };
                  Eigen::Vector3d du = diff(fu0, fu1), dv = diff(fv0, fv1);
                  if (du.isZero()) du = dv.norm() * f.unitOrthogonal();
                  if (dv.isZero()) dv = du.norm() * f.cross(du).normalized();
                  double pixel_rad = std::sqrt(du.cross(dv).norm());
                  if (!std::isfinite(pixel_rad)) pixel_rad = 0;
                  const double theta = thetaOfRay(f);
                  const double th2 = theta * theta;
                  const double vig = std::clamp(
                      1.0 + options.vignetting_k1 * th2 + options.vignetting_k2 * th2 * th2, 0.0, 1.0);
                  t_out.pixel_index.push_back(std::uint32_t(v) * std::uint32_t(t.width) + std::uint32_t(u));
                  t_out.vignetting.push_back(float(vig));
                  t_out.center_direction.push_back(f.cast<float>());
                  t_out.time_slot.push_back(rolling ? std::uint32_t(v) : 0u);
                  for (const Eigen::Vector2d& o : subpixelOffsets(options.spp, options.seed, u, v)) {
                    Eigen::Vector3d s;
                    // A sub-sample outside the model domain (only at the domain's rim) takes the centre ray.
                    cam.unproject(Eigen::Vector2d(u + o.x(), v + o.y()), &s);
                    if (!s.allFinite()) s = f;
                    t_out.origin.emplace_back(0.f, 0.f, 0.f);
                    t_out.direction.push_back(s.cast<float>().normalized());
                    t_out.footprint_rad.push_back(float(pixel_rad) * inv_sqrt_spp);
                  }
                }
        },
        camera.model());
  };
  const int tile_rows = (t.height + 7) / 8;
  const int threads = std::max(1, std::min<int>(int(std::thread::hardware_concurrency()), tile_rows));
  std::vector<RayTable> parts(threads);
  std::vector<std::thread> workers;
  for (int i = 0; i < threads; ++i) {
    const int b = 8 * (tile_rows * i / threads), e = 8 * (tile_rows * (i + 1) / threads);
    workers.emplace_back([&, i, b, e] { fillBand(parts[i], b, e); });
  }
  for (auto& w : workers) w.join();
  auto append = [](auto& dst, const auto& src) { dst.insert(dst.end(), src.begin(), src.end()); };
  size_t npx = 0, nsamples = 0;
  for (const RayTable& part : parts) npx += part.pixelCount(), nsamples += part.direction.size();
  t.pixel_index.reserve(npx);
  t.vignetting.reserve(npx);
  t.center_direction.reserve(npx);
  t.time_slot.reserve(npx);
  t.origin.reserve(nsamples);
  t.direction.reserve(nsamples);
  t.footprint_rad.reserve(nsamples);
  for (RayTable& part : parts) {
    append(t.pixel_index, part.pixel_index);
    append(t.vignetting, part.vignetting);
    append(t.center_direction, part.center_direction);
    append(t.time_slot, part.time_slot);
    append(t.origin, part.origin);
    append(t.direction, part.direction);
    append(t.footprint_rad, part.footprint_rad);
    part = RayTable();  // release as we go
  }
  return t;
}

namespace {
struct CacheKey {
  std::string model;
  std::vector<double> params;
  int width, height;
  double theta_min, theta_max;
  int spp;
  std::uint64_t seed;
  std::int64_t line_delay_ns;
  double k1, k2;
  auto tie() const {
    return std::tie(model, params, width, height, theta_min, theta_max, spp, seed, line_delay_ns, k1, k2);
  }
  bool operator<(const CacheKey& o) const { return tie() < o.tie(); }
};
std::mutex g_cache_mutex;
std::map<CacheKey, std::shared_ptr<const RayTable>> g_cache;
}  // namespace

std::shared_ptr<const RayTable> cachedRayTable(const Camera& camera, const RayTableOptions& options) {
  const CacheKey key{camera.modelName(),    camera.params(),       camera.width(),       camera.height(),
                     camera.thetaMinRad(),  camera.thetaMaxRad(),  options.spp,          options.seed,
                     options.line_delay_ns, options.vignetting_k1, options.vignetting_k2};
  {
    std::lock_guard<std::mutex> lock(g_cache_mutex);
    auto it = g_cache.find(key);
    if (it != g_cache.end()) return it->second;
  }
  auto table = std::make_shared<const RayTable>(buildRayTable(camera, options));
  std::lock_guard<std::mutex> lock(g_cache_mutex);
  return g_cache.emplace(key, std::move(table)).first->second;
}

void clearRayTableCache() {
  std::lock_guard<std::mutex> lock(g_cache_mutex);
  g_cache.clear();
}

}  // namespace palsim::camera
