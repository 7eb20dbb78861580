#include "vio/geometry/triangulation.h"

#include <Eigen/Cholesky>
#include <Eigen/SVD>
#include <sstream>
#include <stdexcept>

#include "vio/geometry/bearing.h"
#include "vio/geometry/geometry_internal.h"

namespace palsim::vio {

namespace {

double sphereCost(const std::vector<TriangulationView>& views, const Eigen::Vector3d& X_world) {
  double c = 0;
  for (const TriangulationView& v : views)
    c += internal::sphereResidual(v.R_cam_world, v.t_cam_world, X_world, v.f).squaredNorm();
  return c;
}

}  // namespace

std::optional<Eigen::Vector3d> triangulate(const std::vector<TriangulationView>& views,
                                           double min_parallax_rad) {
  if (views.size() < 2) {
    std::ostringstream msg;
    msg << "triangulate: expected at least 2 views, got " << views.size();
    throw std::invalid_argument(msg.str());
  }
  if (!(min_parallax_rad >= 0)) {
    std::ostringstream msg;
    msg << "triangulate: min_parallax_rad = " << min_parallax_rad << ": expected an angle >= 0 radians";
    throw std::invalid_argument(msg.str());
  }

  // Parallax gate on the world-frame ray directions R_kᵀ f_k.
  std::vector<Eigen::Vector3d> d_world(views.size());
  for (std::size_t k = 0; k < views.size(); ++k) d_world[k] = views[k].R_cam_world.transpose() * views[k].f;
  double max_parallax = 0;
  for (std::size_t k = 0; k < views.size(); ++k)
    for (std::size_t l = k + 1; l < views.size(); ++l)
      max_parallax = std::max(max_parallax, angleRad(d_world[k], d_world[l]));
  if (!(max_parallax >= min_parallax_rad) || max_parallax == 0) return std::nullopt;

  // Linear rows B_k (R_k X + t_k) = 0 with X = c0 + Y, c0 = the first camera centre, so the
  // homogeneous system is in coordinates of the size of the baseline: B_k R_k Y + B_k (R_k c0 + t_k) = 0.
  const Eigen::Vector3d c0 = -views[0].R_cam_world.transpose() * views[0].t_cam_world;
  Eigen::MatrixXd A(2 * views.size(), 4);
  for (std::size_t k = 0; k < views.size(); ++k) {
    const TriangulationView& v = views[k];
    const Eigen::Matrix<double, 2, 3> B = tangentBasis(v.f);
    A.block<2, 3>(2 * Eigen::Index(k), 0) = B * v.R_cam_world;
    A.block<2, 1>(2 * Eigen::Index(k), 3) = B * (v.R_cam_world * c0 + v.t_cam_world);
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::Vector4d Y_h = svd.matrixV().col(3);
  // A point at infinity (w ~ 0 against |Y|) has no finite position.
  if (!(std::abs(Y_h[3]) > 1e-12 * Y_h.head<3>().norm())) return std::nullopt;
  Eigen::Vector3d X_world = c0 + Y_h.head<3>() / Y_h[3];
  if (!X_world.allFinite()) return std::nullopt;

  // Gauss-Newton on the sphere residual; a step is kept only if it lowers the cost.
  double cost = sphereCost(views, X_world);
  for (int it = 0; it < 5; ++it) {
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    Eigen::Matrix<double, 2, 3> J;
    for (const TriangulationView& v : views) {
      const Eigen::Vector2d r =
          internal::sphereResidual(v.R_cam_world, v.t_cam_world, X_world, v.f, nullptr, &J);
      H.noalias() += J.transpose() * J;
      g.noalias() += J.transpose() * r;
    }
    const Eigen::Vector3d step = H.ldlt().solve(-g);
    if (!step.allFinite()) break;
    const Eigen::Vector3d X_new = X_world + step;
    const double cost_new = sphereCost(views, X_new);
    if (!(cost_new < cost)) break;
    const bool converged = step.norm() <= 1e-12 * std::max(1.0, X_world.norm());
    X_world = X_new;
    cost = cost_new;
    if (converged) break;
  }

  for (const TriangulationView& v : views)
    if (!(v.f.dot(v.R_cam_world * X_world + v.t_cam_world) > 0)) return std::nullopt;
  return X_world;
}

}  // namespace palsim::vio
