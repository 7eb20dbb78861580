// BearingFactor: the tangent-plane bearing residual with analytic Jacobians (visual_factor.h).
//
// Derivation. With u = X_cj / |X_cj| and r = B u / sigma (B = B(f_j(td)), constant in the poses):
//   dr/dX_cj = A = B (I - u u^T) / (|X_cj| sigma)                       (2x3)
//   X_cj = R_bc^T (X_bj - p_bc),   X_bj = R_j^T (X_w - p_j),   X_w = R_i X_bi + p_i,
//   X_bi = R_bc X_ci + p_bc,       X_ci = f_i / lambda.
// Right perturbations of the body rotations, R <- R Exp(phi):
//   dX_bj/dp_j = -R_j^T,   dX_bj/dphi_j = [X_bj]x,
//   dX_w/dp_i = I,         dX_w/dphi_i = -R_i [X_bi]x,
//   dX_ci/dlambda = -f_i / lambda^2.
// Ceres's EigenQuaternionManifold perturbs on the left with a half-angle vector delta:
// q <- [sin|d| d/|d|, cos|d|] (x) q, i.e. R <- Exp(2 delta) R = R Exp(2 R^T delta), so
// dr/ddelta = dr/dphi 2 R^T; its PlusJacobian P (4x3) has orthonormal columns, so the ambient
// Jacobian J_q = dr/dphi 2 R^T P^T satisfies J_q P = dr/ddelta, which is all Ceres uses.
#include "vio/backend/visual_factor.h"

#include <ceres/jet.h>

namespace palsim::vio {

namespace {

Eigen::Matrix3d hat(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// PlusJacobian of EigenQuaternionManifold at unit q (rows x, y, z, w).
Eigen::Matrix<double, 4, 3> quaternionPlusJacobian(const Eigen::Quaterniond& q) {
  Eigen::Matrix<double, 4, 3> P;
  P.topRows<3>() = q.w() * Eigen::Matrix3d::Identity() - hat(q.vec());
  P.bottomRows<1>() = -q.vec().transpose();
  return P;
}

}  // namespace

ceres::CostFunction* BearingResidual::create(const Eigen::Vector3d& f_i, const Eigen::Vector3d& f_j,
                                             const Eigen::Vector3d& fdot_i, const Eigen::Vector3d& fdot_j,
                                             double td0_i, double td0_j, double sigma_rad) {
  return new BearingFactor(BearingResidual(f_i, f_j, fdot_i, fdot_j, td0_i, td0_j, sigma_rad));
}

bool BearingFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const BearingResidual& R = residual_;
  const double* pose_i = parameters[0];
  const double* pose_j = parameters[1];
  const double* ex = parameters[2];
  const double lambda = parameters[3][0];
  const double td = parameters[4][0];
  if (!(lambda != 0) || !std::isfinite(lambda)) return false;
  const Eigen::Map<const Eigen::Vector3d> p_i(pose_i), p_j(pose_j), p_bc(ex);
  const Eigen::Quaterniond q_i(Eigen::Map<const Eigen::Quaterniond>(pose_i + 3));
  const Eigen::Quaterniond q_j(Eigen::Map<const Eigen::Quaterniond>(pose_j + 3));
  const Eigen::Quaterniond q_bc(Eigen::Map<const Eigen::Quaterniond>(ex + 3));
  const Eigen::Matrix3d R_i = q_i.toRotationMatrix(), R_j = q_j.toRotationMatrix(), R_bc = q_bc.toRotationMatrix();
  const Eigen::Vector3d fi = (R.f_i_ - (td - R.td0_i_) * R.fdot_i_).normalized();
  const Eigen::Vector3d fj = R.f_j_ - (td - R.td0_j_) * R.fdot_j_;
  const Eigen::Vector3d X_ci = fi / lambda;
  const Eigen::Vector3d X_bi = R_bc * X_ci + p_bc;
  const Eigen::Vector3d X_w = R_i * X_bi + p_i;
  const Eigen::Vector3d X_bj = R_j.transpose() * (X_w - p_j);
  const Eigen::Vector3d X_cj = R_bc.transpose() * (X_bj - p_bc);
  const double n = X_cj.norm();
  if (!(n > 0) || !std::isfinite(n)) return false;
  const Eigen::Vector3d u = X_cj / n;
  const Eigen::Matrix<double, 2, 3> B = tangentBasisT<double>(fj);
  Eigen::Map<Eigen::Vector2d> r(residuals);
  r = R.inv_sigma_ * (B * u);
  if (!jacobians) return true;

  const Eigen::Matrix<double, 2, 3> A = (R.inv_sigma_ / n) * B * (Eigen::Matrix3d::Identity() - u * u.transpose());
  const Eigen::Matrix<double, 2, 3> A_bj = A * R_bc.transpose();  // dr/dX_bj
  const Eigen::Matrix<double, 2, 3> A_w = A_bj * R_j.transpose();  // dr/dX_w
  using J27 = Eigen::Matrix<double, 2, 7, Eigen::RowMajor>;
  if (jacobians[0]) {
    Eigen::Map<J27> J(jacobians[0]);
    J.leftCols<3>() = A_w;
    const Eigen::Matrix<double, 2, 3> J_phi = -A_w * R_i * hat(X_bi);
    J.rightCols<4>() = J_phi * 2 * R_i.transpose() * quaternionPlusJacobian(q_i).transpose();
  }
  if (jacobians[1]) {
    Eigen::Map<J27> J(jacobians[1]);
    J.leftCols<3>() = -A_w;
    const Eigen::Matrix<double, 2, 3> J_phi = A_bj * hat(X_bj);
    J.rightCols<4>() = J_phi * 2 * R_j.transpose() * quaternionPlusJacobian(q_j).transpose();
  }
  if (jacobians[3]) {
    Eigen::Map<Eigen::Vector2d> J(jacobians[3]);
    J = A_w * R_i * R_bc * (-fi / (lambda * lambda));
  }
  if (jacobians[2] || jacobians[4]) {
    // The extrinsic and the time offset: forward-mode automatic differentiation of the templated
    // residual (8 dual numbers: ex's 7 ambient parameters and td).
    using Jet = ceres::Jet<double, 8>;
    Jet pi[7], pj[7], e[7], l[1], t[1], rr[2];
    for (int k = 0; k < 7; ++k) pi[k] = Jet(pose_i[k]), pj[k] = Jet(pose_j[k]), e[k] = Jet(ex[k], k);
    l[0] = Jet(lambda);
    t[0] = Jet(td, 7);
    R(pi, pj, e, l, t, rr);
    if (jacobians[2]) {
      Eigen::Map<J27> J(jacobians[2]);
      for (int row = 0; row < 2; ++row) J.row(row) = rr[row].v.head<7>().transpose();
    }
    if (jacobians[4]) {
      jacobians[4][0] = rr[0].v[7];
      jacobians[4][1] = rr[1].v[7];
    }
  }
  return true;
}

}  // namespace palsim::vio
