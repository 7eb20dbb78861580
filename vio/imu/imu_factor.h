// The IMU pre-integration factor of the sliding window: a Ceres cost on the poses and speed-biases
// of two consecutive keyframes i and j.
//
// Parameter blocks (in this order):
//   pose_i, pose_j          7 doubles [p_x p_y p_z, q_x q_y q_z q_w]: p_world_body [m] and
//                           q_world_body (Hamilton, Eigen memory order). Manifold:
//                           ceres::ProductManifold<ceres::EuclideanManifold<3>,
//                           ceres::EigenQuaternionManifold> (tangent [δp (3), δ (3)], q ⊞ δ = [sin|δ| δ/|δ|,
//                           cos|δ|] ⊗ q: a rotation by 2|δ| about δ in the WORLD frame).
//   speed_bias_i, _j        9 doubles [v_world (3) m/s, b_a (3) m/s^2, b_g (3) rad/s].
// Residual: W r (15), r = Preintegration::residual (order [δp δθ δv δb_a δb_g]), W = L⁻¹ with
// covariance = L Lᵀ (Preintegration::sqrtInformation), so ½|W r|² = ½ rᵀ P⁻¹ r.
//
// Jacobians are the exact derivatives w.r.t. the AMBIENT parameters (15x7, 15x9), which is what Ceres
// multiplies by the manifold's PlusJacobian. They are computed analytically in the tangent space
// (right perturbation R -> R Exp(φ), the natural one of the residual) and mapped to the quaternion's
// four coefficients by ∂r/∂q = ∂r/∂φ · 2 Rᵀ · Pᵀ, with P (4x3) the PlusJacobian of
// EigenQuaternionManifold at q (φ = 2 Rᵀ δ for the world-frame δ above). This is exact, not merely
// "right after multiplying by P": the residual normalises q, so it is constant along q itself, and
// [P q] is an orthonormal basis of R⁴ (P's columns are orthonormal and ⟂ q), hence
// ∂r/∂q = (∂r/∂q P) Pᵀ + (∂r/∂q q) qᵀ = (∂r/∂δ) Pᵀ.
// (VINS-Mono's "tangent Jacobian in the first 6 columns, zero in the 7th" is only correct for its own
// manifold whose PlusJacobian is [I 0]ᵀ; with EigenQuaternionManifold it would be wrong.)
#pragma once

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>

#include "vio/imu/preintegration.h"

namespace palsim::vio {

class ImuFactor : public ceres::SizedCostFunction<15, 7, 9, 7, 9> {
 public:
  /// pre: the pre-integration from keyframe i to j; not owned, must outlive the factor. It is read
  /// at every Evaluate (deltas, Jacobians and covariance, whitening recomputed each time), so a
  /// repropagate() between two solves is picked up; it must not change during a solve.
  /// g_w: gravity in the world frame [m/s^2], e.g. (0, 0, -9.81).
  /// Throws std::invalid_argument if pre is null, g_w is not finite or the covariance cannot be
  /// whitened (Preintegration::sqrtInformation: fewer than two steps).
  ImuFactor(const Preintegration* pre, const Eigen::Vector3d& g_w);

  /// Returns false (Ceres then rejects the step) only if the covariance is no longer positive
  /// definite or a parameter is not finite.
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

  const Preintegration& preintegration() const { return *pre_; }
  const Eigen::Vector3d& gravity() const { return g_w_; }

 private:
  const Preintegration* pre_;
  Eigen::Vector3d g_w_;
};

/// PlusJacobian of ceres::EigenQuaternionManifold at the unit quaternion q (4x3, rows x y z w): the
/// derivative of [sin|δ| δ/|δ|, cos|δ|] ⊗ q at δ = 0. Exposed for the tests.
Eigen::Matrix<double, 4, 3> eigenQuaternionPlusJacobian(const Eigen::Quaterniond& q);

}  // namespace palsim::vio
