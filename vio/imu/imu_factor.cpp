#include "vio/imu/imu_factor.h"

#include <stdexcept>

namespace palsim::vio {

namespace {

using Eigen::Matrix3d;
using Eigen::Quaterniond;
using Eigen::Vector3d;
using P = Preintegration;

}  // namespace

Eigen::Matrix<double, 4, 3> eigenQuaternionPlusJacobian(const Quaterniond& q) {
  // (0, δ) ⊗ (w, v) = (-δ·v, w δ + δ × v): vec part (w I - [v]x) δ, scalar part -vᵀ δ.
  Eigen::Matrix<double, 4, 3> Pj;
  Pj.topRows<3>() = q.w() * Matrix3d::Identity() - so3::hat(q.vec());
  Pj.bottomRows<1>() = -q.vec().transpose();
  return Pj;
}

ImuFactor::ImuFactor(const Preintegration* pre, const Vector3d& g_w) : pre_(pre), g_w_(g_w) {
  if (pre_ == nullptr) throw std::invalid_argument("ImuFactor: the pre-integration is null");
  if (!g_w_.allFinite()) throw std::invalid_argument("ImuFactor: g_w is not finite");
  Preintegration::Matrix15 W;
  if (!pre_->sqrtInformation(&W)) {
    throw std::invalid_argument("ImuFactor: the pre-integration covariance is not positive definite (" +
                                std::to_string(pre_->numSteps()) +
                                " integration steps; at least 2 are needed)");
  }
}

bool ImuFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const Eigen::Map<const Vector3d> p_i(parameters[0]);
  const Quaterniond q_i = Eigen::Map<const Quaterniond>(parameters[0] + 3).normalized();
  const Eigen::Map<const Vector3d> v_i(parameters[1]);
  const Eigen::Map<const Vector3d> ba_i(parameters[1] + 3);
  const Eigen::Map<const Vector3d> bg_i(parameters[1] + 6);
  const Eigen::Map<const Vector3d> p_j(parameters[2]);
  const Quaterniond q_j = Eigen::Map<const Quaterniond>(parameters[2] + 3).normalized();
  const Eigen::Map<const Vector3d> v_j(parameters[3]);
  const Eigen::Map<const Vector3d> ba_j(parameters[3] + 3);
  const Eigen::Map<const Vector3d> bg_j(parameters[3] + 6);

  Preintegration::Matrix15 W;
  if (!pre_->sqrtInformation(&W)) return false;

  const double T = pre_->dtS();
  const Matrix3d R_i = q_i.toRotationMatrix();
  const Matrix3d R_j = q_j.toRotationMatrix();
  const Matrix3d Rt_i = R_i.transpose();
  const Vector3d e_p = Rt_i * (p_j - p_i - v_i * T - 0.5 * T * T * g_w_);
  const Vector3d e_v = Rt_i * (v_j - v_i - g_w_ * T);
  const Vector3d dbg = bg_i - pre_->linearizedBg();
  const Vector3d corr_bg = pre_->J_R_bg() * dbg;
  const Quaterniond dq = pre_->deltaQ(bg_i);  // ΔR Exp(J_R_bg δb_g)
  const Quaterniond q_err = dq.conjugate() * q_i.conjugate() * q_j;
  const Vector3d r_th = so3::log(q_err);

  Preintegration::Vector15 r;
  r.segment<3>(P::kP) = e_p - pre_->deltaP(ba_i, bg_i);
  r.segment<3>(P::kR) = r_th;
  r.segment<3>(P::kV) = e_v - pre_->deltaV(ba_i, bg_i);
  r.segment<3>(P::kBa) = ba_j - ba_i;
  r.segment<3>(P::kBg) = bg_j - bg_i;
  if (!r.allFinite()) return false;
  Eigen::Map<Preintegration::Vector15> r_out(residuals);
  r_out = W * r;
  if (jacobians == nullptr) return true;

  // Tangent Jacobians (right perturbation φ of each rotation), see the README for the derivation:
  //   ∂r_p/∂φ_i = [e_p]x,  ∂r_v/∂φ_i = [e_v]x,  ∂r_θ/∂φ_i = -Jr⁻¹(r_θ) R_jᵀ R_i,  ∂r_θ/∂φ_j = Jr⁻¹(r_θ)
  //   ∂r_θ/∂b_gi = -Jr⁻¹(r_θ) Exp(r_θ)ᵀ Jr(J_R_bg δb_g) J_R_bg
  const Matrix3d Jr_inv = so3::rightJacobianInverse(r_th);
  // φ = 2 Rᵀ δ (world-frame δ of the manifold), then Pᵀ to the four coefficients (header).
  auto toAmbient = [](const Matrix3d& R, const Quaterniond& q) -> Eigen::Matrix<double, 3, 4> {
    return 2 * R.transpose() * eigenQuaternionPlusJacobian(q).transpose();
  };
  using Jac15x7 = Eigen::Matrix<double, 15, 7, Eigen::RowMajor>;
  using Jac15x9 = Eigen::Matrix<double, 15, 9, Eigen::RowMajor>;

  if (jacobians[0] != nullptr) {
    Eigen::Matrix<double, 15, 3> J_phi = Eigen::Matrix<double, 15, 3>::Zero();
    J_phi.middleRows<3>(P::kP) = so3::hat(e_p);
    J_phi.middleRows<3>(P::kR) = -Jr_inv * R_j.transpose() * R_i;
    J_phi.middleRows<3>(P::kV) = so3::hat(e_v);
    Jac15x7 J = Jac15x7::Zero();
    J.block<3, 3>(P::kP, 0) = -Rt_i;
    J.rightCols<4>() = J_phi * toAmbient(R_i, q_i);
    Eigen::Map<Jac15x7> J_out(jacobians[0]);
    J_out = W * J;
  }
  if (jacobians[1] != nullptr) {
    Jac15x9 J = Jac15x9::Zero();
    J.block<3, 3>(P::kP, 0) = -Rt_i * T;
    J.block<3, 3>(P::kP, 3) = -pre_->J_p_ba();
    J.block<3, 3>(P::kP, 6) = -pre_->J_p_bg();
    J.block<3, 3>(P::kR, 6) =
        -Jr_inv * q_err.toRotationMatrix().transpose() * so3::rightJacobian(corr_bg) * pre_->J_R_bg();
    J.block<3, 3>(P::kV, 0) = -Rt_i;
    J.block<3, 3>(P::kV, 3) = -pre_->J_v_ba();
    J.block<3, 3>(P::kV, 6) = -pre_->J_v_bg();
    J.block<3, 3>(P::kBa, 3) = -Matrix3d::Identity();
    J.block<3, 3>(P::kBg, 6) = -Matrix3d::Identity();
    Eigen::Map<Jac15x9> J_out(jacobians[1]);
    J_out = W * J;
  }
  if (jacobians[2] != nullptr) {
    Jac15x7 J = Jac15x7::Zero();
    J.block<3, 3>(P::kP, 0) = Rt_i;
    J.block<3, 4>(P::kR, 3) = Jr_inv * toAmbient(R_j, q_j);
    Eigen::Map<Jac15x7> J_out(jacobians[2]);
    J_out = W * J;
  }
  if (jacobians[3] != nullptr) {
    Jac15x9 J = Jac15x9::Zero();
    J.block<3, 3>(P::kV, 0) = Rt_i;
    J.block<3, 3>(P::kBa, 3) = Matrix3d::Identity();
    J.block<3, 3>(P::kBg, 6) = Matrix3d::Identity();
    Eigen::Map<Jac15x9> J_out(jacobians[3]);
    J_out = W * J;
  }
  return true;
}

}  // namespace palsim::vio
