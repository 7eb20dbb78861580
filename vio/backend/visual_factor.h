// The visual factor of the sliding window: one observation of a landmark, as a residual on the
// plane tangent to the unit sphere at the observed bearing.
//
// Landmark parametrization (as VINS-Mono, but on bearings): a landmark is anchored in the first
// window frame i that observes it, at the anchor bearing f_i (unit, any direction, z < 0 included),
// with one parameter, the inverse distance lambda = 1 / |X_ci| along f_i:
//   X_ci = f_i / lambda                          (camera i)
//   X_w  = R_wb_i (R_bc X_ci + p_bc) + p_wb_i    (world; T_body_cam = (R_bc, p_bc))
//   X_cj = R_bc^T (R_wb_j^T (X_w - p_wb_j) - p_bc)
// and the observation f_j in camera j gives the 2-vector
//   r = B(f_j) * X_cj / |X_cj| / sigma,
// B(f_j) the 2x3 tangent basis of f_j (vio/geometry/bearing.h, Householder; B f_j = 0, so this is
// B (X_cj/|X_cj| - f_j)): the sine of the angular error resolved on two orthonormal tangent
// directions, whitened by the bearing noise sigma [rad]. Nothing divides by a z coordinate.
//
// Time offset (a parameter block, held constant unless the estimator's estimate_td is set): a
// frame's state lives at t_imu = t_cam + td. With td0 the offset the frame was stamped with, an observation is moved along its bearing velocity (the front end's chord rate,
// [1/s]) to f(td) = normalize(f - (td - td0) * fdot) before use; the basis is that of f_j(td), so the
// Jacobian with respect to td is the tangent-plane one (LF-VIO's is the image-plane one).
//
// Parameter blocks (Ceres ambient layout; the poses use PoseManifold):
//   pose_i[7], pose_j[7]: p_world_body (3), q_world_body (x, y, z, w: Eigen order)
//   ex[7]:                p_body_cam (3), q_body_cam (x, y, z, w)
//   inv_depth[1]:         lambda [1/m]
//   td[1]:                td [s]
// Jacobians: BearingFactor gives them analytically for the poses and the inverse distance (derivation
// beside the code in visual_factor.cpp), and by forward-mode automatic differentiation of the same
// templated residual (BearingResidual) for the extrinsic and the time offset, which are usually held
// constant (Ceres then asks for no Jacobian of them). Both are checked against central differences.
#pragma once

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace palsim::vio {

/// The manifold of a 7-parameter pose block [p, q(x, y, z, w)].
using PoseManifold = ceres::ProductManifold<ceres::EuclideanManifold<3>, ceres::EigenQuaternionManifold>;

class BearingFactor;

/// The Householder tangent basis of vio/geometry/bearing.h (rows b1, b2), written for any scalar
/// type so that automatic differentiation sees its dependence on f (for the time-offset factor).
template <typename T>
Eigen::Matrix<T, 2, 3> tangentBasisT(const Eigen::Matrix<T, 3, 1>& f_in) {
  const Eigen::Matrix<T, 3, 1> f = f_in.normalized();
  const T x = f.x(), y = f.y(), z = f.z();
  Eigen::Matrix<T, 2, 3> B;
  if (z >= T(-0.9)) {
    const T k = T(1) / (T(1) + z);
    B << T(1) - k * x * x, -k * x * y, -x, -k * x * y, T(1) - k * y * y, -y;
  } else {
    const T k = T(1) / (T(1) - z);
    B << -k * x * y, T(1) - k * y * y, y, T(1) - k * x * x, -k * x * y, x;
  }
  return B;
}

/// The residual above as a functor for ceres::AutoDiffCostFunction<BearingResidual, 2, 7, 7, 7, 1, 1>.
struct BearingResidual {
  BearingResidual(const Eigen::Vector3d& f_i, const Eigen::Vector3d& f_j, const Eigen::Vector3d& fdot_i,
                  const Eigen::Vector3d& fdot_j, double td0_i, double td0_j, double sigma_rad)
      : f_i_(f_i), f_j_(f_j), fdot_i_(fdot_i), fdot_j_(fdot_j), td0_i_(td0_i), td0_j_(td0_j),
        inv_sigma_(1.0 / sigma_rad) {}

  template <typename T>
  bool operator()(const T* pose_i, const T* pose_j, const T* ex, const T* inv_depth, const T* td, T* residual) const {
    using V3 = Eigen::Matrix<T, 3, 1>;
    using Q = Eigen::Quaternion<T>;
    const Eigen::Map<const V3> p_i(pose_i), p_j(pose_j), p_bc(ex);
    const Eigen::Map<const Q> q_i(pose_i + 3), q_j(pose_j + 3), q_bc(ex + 3);
    const V3 fi = (f_i_.cast<T>() - (td[0] - T(td0_i_)) * fdot_i_.cast<T>()).normalized();
    const V3 fj = f_j_.cast<T>() - (td[0] - T(td0_j_)) * fdot_j_.cast<T>();
    const V3 X_ci = fi / inv_depth[0];
    const V3 X_w = q_i * (q_bc * X_ci + p_bc) + p_i;
    const V3 X_cj = q_bc.conjugate() * (q_j.conjugate() * (X_w - p_j) - p_bc);
    const Eigen::Matrix<T, 2, 1> r = tangentBasisT<T>(fj) * X_cj.normalized();
    residual[0] = r[0] * T(inv_sigma_);
    residual[1] = r[1] * T(inv_sigma_);
    return true;
  }

  /// A new automatic-differentiation cost function of this functor (the caller owns it). The
  /// estimator uses BearingFactor (the same residual, faster); this is its reference in the tests.
  static ceres::CostFunction* createAutoDiff(const Eigen::Vector3d& f_i, const Eigen::Vector3d& f_j,
                                     const Eigen::Vector3d& fdot_i, const Eigen::Vector3d& fdot_j, double td0_i,
                                     double td0_j, double sigma_rad) {
    return new ceres::AutoDiffCostFunction<BearingResidual, 2, 7, 7, 7, 1, 1>(
        new BearingResidual(f_i, f_j, fdot_i, fdot_j, td0_i, td0_j, sigma_rad));
  }
  /// A new BearingFactor (analytic Jacobians; the caller owns it, or hands it to a ceres::Problem).
  static ceres::CostFunction* create(const Eigen::Vector3d& f_i, const Eigen::Vector3d& f_j,
                                     const Eigen::Vector3d& fdot_i, const Eigen::Vector3d& fdot_j, double td0_i,
                                     double td0_j, double sigma_rad);

 private:
  friend class BearingFactor;
  Eigen::Vector3d f_i_, f_j_, fdot_i_, fdot_j_;
  double td0_i_, td0_j_, inv_sigma_;
};

/// The bearing residual with analytic Jacobians for pose_i, pose_j and the inverse distance (and
/// automatic differentiation for ex and td, when asked). Same parameter blocks as BearingResidual.
class BearingFactor : public ceres::SizedCostFunction<2, 7, 7, 7, 1, 1> {
 public:
  explicit BearingFactor(const BearingResidual& residual) : residual_(residual) {}
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  BearingResidual residual_;
};

}  // namespace palsim::vio
