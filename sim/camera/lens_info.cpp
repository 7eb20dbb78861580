#include "sim/camera/lens_info.h"

#include <cmath>

namespace palsim::camera {

namespace {
constexpr double kDegPerRad = 180.0 / M_PI;

// Pixel of a ray by the model's math alone (ignores band and image bounds).
bool projectAnywhere(const Camera& camera, const Eigen::Vector3d& ray, Eigen::Vector2d* px,
                     Eigen::Matrix<double, 2, 3>* J) {
  camera.project(ray, px, J);
  return px->allFinite();
}
}  // namespace

RingResolution ringResolution(const Camera& camera, double theta_rad) {
  RingResolution ring;
  ring.theta_deg = theta_rad * kDegPerRad;
  Eigen::Vector2d pp;
  if (!projectAnywhere(camera, Eigen::Vector3d(0, 0, 1), &pp, nullptr)) return ring;
  const int kAzimuths = 360;
  int n = 0;
  for (int i = 0; i < kAzimuths; ++i) {
    const double phi = 2 * M_PI * i / kAzimuths;
    const double st = std::sin(theta_rad), ct = std::cos(theta_rad);
    const Eigen::Vector3d f(st * std::cos(phi), st * std::sin(phi), ct);
    const Eigen::Vector3d e_theta(ct * std::cos(phi), ct * std::sin(phi), -st);
    const Eigen::Vector3d e_phi(-std::sin(phi), std::cos(phi), 0);
    Eigen::Vector2d px;
    Eigen::Matrix<double, 2, 3> J;
    if (!projectAnywhere(camera, f, &px, &J)) continue;
    // J at the unit bearing maps a unit tangent vector to pixels per radian of arc.
    ring.radius_px += (px - pp).norm();
    ring.radial_px_per_deg += (J * e_theta).norm() / kDegPerRad;
    ring.tangential_px_per_deg += (J * e_phi).norm() / kDegPerRad;
    ring.azimuthal_px_per_deg += (J * e_phi).norm() * st / kDegPerRad;  // d f / d phi = sin(theta) e_phi
    ++n;
  }
  if (n == kAzimuths) {
    ring.radius_px /= n;
    ring.radial_px_per_deg /= n;
    ring.tangential_px_per_deg /= n;
    ring.azimuthal_px_per_deg /= n;
  } else {
    ring = RingResolution{ring.theta_deg, 0, 0, 0, 0};
  }
  return ring;
}

LensInfo computeLensInfo(const Camera& camera) {
  LensInfo info;
  info.model = camera.modelName();
  info.param_names = camera.paramNames();
  info.params = camera.params();
  info.width = camera.width();
  info.height = camera.height();
  info.theta_min_deg = camera.thetaMinRad() * kDegPerRad;
  info.theta_max_deg = camera.thetaMaxRad() * kDegPerRad;
  info.theta_limit_deg = camera.thetaLimitRad() * kDegPerRad;
  Eigen::Vector2d pp;
  if (projectAnywhere(camera, Eigen::Vector3d(0, 0, 1), &pp, nullptr)) {
    info.principal_u = pp.x();
    info.principal_v = pp.y();
  }
  info.inner = ringResolution(camera, camera.thetaMinRad());
  info.outer = ringResolution(camera, camera.thetaMaxRad());
  if (camera.thetaLimitRad() > M_PI / 2) {
    const RingResolution r90 = ringResolution(camera, M_PI / 2);
    if (r90.radius_px > 0) info.radius_at_90deg_px = r90.radius_px;
  }
  long negative = 0;
  std::visit(
      [&](const auto& m) {  // one dispatch for the whole image
        Eigen::Vector3d bearing;
        for (int v = 0; v < m.height(); ++v)
          for (int u = 0; u < m.width(); ++u)
            if (m.unproject(Eigen::Vector2d(u, v), &bearing)) {
              ++info.valid_pixels;
              if (bearing.z() < 0) ++negative;
            }
      },
      camera.model());
  info.negative_plane_share = info.valid_pixels > 0 ? double(negative) / double(info.valid_pixels) : 0.0;
  return info;
}

}  // namespace palsim::camera
