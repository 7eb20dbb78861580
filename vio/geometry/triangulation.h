// Multi-view triangulation of one point from unit bearings on the sphere.
//
// Frames: each view is a camera pose X_cam = R_cam_world X_world + t_cam_world and the point's
// bearing f in that camera (unit, may have z <= 0: a point behind the image plane is ordinary).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <optional>
#include <vector>

namespace palsim::vio {

struct TriangulationView {
  Eigen::Matrix3d R_cam_world = Eigen::Matrix3d::Identity();  ///< X_cam = R_cam_world X_world + t_cam_world
  Eigen::Vector3d t_cam_world = Eigen::Vector3d::Zero();      ///< [m]
  Eigen::Vector3d f = Eigen::Vector3d::UnitZ();               ///< unit bearing of the point in this camera
};

/// Default parallax gate: with the paper's PAL (0.5 px ~ 0.116 deg per bearing) a 1 deg ray angle
/// gives a depth error of about 16 % (σ_depth / depth ~ sqrt(2) σ / parallax).
inline constexpr double kDefaultMinParallaxRad = 1.0 * M_PI / 180;

/// Triangulates the point seen by `views` (at least 2, else std::invalid_argument) and returns it in
/// the world frame [m], or nullopt when
///  - the largest pairwise ray angle, max over k, l of angleRad(R_kᵀ f_k, R_lᵀ f_l) (the rotation-
///    compensated parallax), is below min_parallax_rad (>= 0, else std::invalid_argument); or
///  - the solution is not in front of every view: f_k · (R_k X + t_k) <= 0 for some k; or
///  - the linear solution is at infinity or not finite.
///
/// Method: each view gives the two linear rows B_k (R_k X + t_k) = 0, B_k = tangentBasis(f_k) (the
/// point has no component across its bearing; no division by z, full rank for every bearing). The
/// stacked 2n x 4 system in homogeneous (X, 1) — centred at the first camera for conditioning — is
/// solved by SVD, then refined by Gauss-Newton on the sphere residual Σ_k |B_k (P_k/|P_k| - f_k)|²,
/// P_k = R_k X + t_k (up to 5 steps, each kept only if it lowers the cost).
std::optional<Eigen::Vector3d> triangulate(const std::vector<TriangulationView>& views,
                                           double min_parallax_rad = kDefaultMinParallaxRad);

}  // namespace palsim::vio
