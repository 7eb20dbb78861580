// Synthetic bearing scenes for the vio/geometry tests and benchmark: points seen by a PAL-like camera
// (a band of angles from the optical axis, 360 deg around it), noise on the sphere, gross outliers.
// Every random draw comes from an explicitly seeded SplitMix64.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <stdexcept>
#include <vector>

#include "common/splitmix64.h"
#include "vio/geometry/bearing.h"

namespace palsim::vio::testing {

constexpr double kDeg = M_PI / 180;

inline Eigen::Vector3d randomUnit(SplitMix64& rng) {
  Eigen::Vector3d v;
  do v = Eigen::Vector3d(rng.gaussian(), rng.gaussian(), rng.gaussian());
  while (v.norm() < 1e-6);
  return v.normalized();
}

/// Rotation about a uniformly random axis by an angle uniform in [0, max_angle_rad].
inline Eigen::Matrix3d randomRotation(SplitMix64& rng, double max_angle_rad = M_PI) {
  const Eigen::Vector3d axis = randomUnit(rng);
  return Eigen::AngleAxisd(rng.uniform(0, max_angle_rad), axis).toRotationMatrix();
}

inline double thetaRad(const Eigen::Vector3d& f) { return std::atan2(std::hypot(f.x(), f.y()), f.z()); }

/// A bearing with its angle from the optical axis uniform in [theta_lo, theta_hi] and azimuth uniform.
/// (Uniform in theta rather than in solid angle: more points near the band edges and the equator.)
inline Eigen::Vector3d bandBearing(SplitMix64& rng, double theta_lo, double theta_hi) {
  const double theta = rng.uniform(theta_lo, theta_hi), phi = rng.uniform(0, 2 * M_PI);
  return Eigen::Vector3d(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
}

/// f moved on the sphere by the tangent vector sigma (n1 b1 + n2 b2), n ~ N(0, I): an exact angular
/// displacement of sigma |n| (a rotation of f, not f + noise renormalized). If max_norm > 0, |n| is
/// clipped to max_norm (bounded noise, for tests that need a hard bound on every residual).
inline Eigen::Vector3d perturb(SplitMix64& rng, const Eigen::Vector3d& f, double sigma, double max_norm = 0) {
  Eigen::Vector2d n(rng.gaussian(), rng.gaussian());
  if (max_norm > 0 && n.norm() > max_norm) n *= max_norm / n.norm();
  const Eigen::Vector3d v = sigma * (tangentBasis(f).transpose() * n);
  const double a = v.norm();
  if (a == 0) return f;
  return (std::cos(a) * f + std::sin(a) * v / a).normalized();
}

struct Band {
  double lo_rad, hi_rad;
  bool contains(const Eigen::Vector3d& f) const {
    const double t = thetaRad(f);
    return t >= lo_rad && t <= hi_rad;
  }
};

/// Two views of n points: camera 1 is the reference, X_2 = R_2_1 X_1 + t_2_1. Each point is in the
/// band of both cameras, 1..8 m from camera 1 and at least 0.5 m from camera 2, and (if
/// min_parallax_rad > 0) seen with at least that rotation-compensated parallax.
struct TwoViewScene {
  Eigen::Matrix3d R_2_1;
  Eigen::Vector3d t_2_1;  ///< metric; its direction is what relative pose recovers
  std::vector<Eigen::Vector3d> X_1, f1, f2;
};

inline TwoViewScene makeTwoViewScene(SplitMix64& rng, int n, double baseline_m, double max_rotation_rad,
                                     Band band1, Band band2, double min_parallax_rad = 0) {
  TwoViewScene s;
  s.R_2_1 = randomRotation(rng, max_rotation_rad);
  const Eigen::Vector3d c2_1 = baseline_m * randomUnit(rng);  // camera 2's centre in frame 1
  s.t_2_1 = -s.R_2_1 * c2_1;
  for (int attempts = 0; int(s.f1.size()) < n; ++attempts) {
    if (attempts > 1000 * n) throw std::runtime_error("makeTwoViewScene: the two bands barely overlap");
    const Eigen::Vector3d f1 = bandBearing(rng, band1.lo_rad, band1.hi_rad);
    const Eigen::Vector3d X1 = rng.uniform(1.0, 8.0) * f1;
    const Eigen::Vector3d X2 = s.R_2_1 * X1 + s.t_2_1;
    if (X2.norm() < 0.5) continue;
    const Eigen::Vector3d f2 = X2.normalized();
    if (!band2.contains(f2)) continue;
    if (min_parallax_rad > 0 && parallaxRad(f1, f2, s.R_2_1) < min_parallax_rad) continue;
    s.X_1.push_back(X1);
    s.f1.push_back(f1);
    s.f2.push_back(f2);
  }
  return s;
}

/// A camera with an arbitrary pose seeing n world points in its band, 1..8 m away.
struct PnpScene {
  Eigen::Matrix3d R_world_cam;
  Eigen::Vector3d t_world_cam;
  std::vector<Eigen::Vector3d> f_cam, p_world;
};

inline PnpScene makePnpScene(SplitMix64& rng, int n, Band band) {
  PnpScene s;
  s.R_world_cam = randomRotation(rng);
  s.t_world_cam = Eigen::Vector3d(rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-5, 5));
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d f = bandBearing(rng, band.lo_rad, band.hi_rad);
    s.f_cam.push_back(f);
    s.p_world.push_back(s.R_world_cam * (rng.uniform(1.0, 8.0) * f) + s.t_world_cam);
  }
  return s;
}

}  // namespace palsim::vio::testing
