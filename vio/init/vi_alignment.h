// Visual-inertial alignment (VINS-Mono's initial_alignment on our conventions): from the up-to-scale
// camera poses of the SfM and the IMU pre-integrated between the frames, the gyroscope bias, the
// metric scale, every frame's velocity and gravity in camera l's frame.
//
// Frames and conventions: camera l's frame is the SfM frame ("l"); R_l_body[k] = R_l_cam[k] R_body_camᵀ;
// body k's metric position p_l_body[k] = s p_l_cam[k] - R_l_body[k] p_body_cam. The pre-integration
// (vio/imu/preintegration.h) satisfies, for frames i and j = i + 1 with Δt = its dtS(),
//   ΔR_ij = R_iᵀ R_j
//   Δv_ij = R_iᵀ (R_j v_j - R_i v_i - g Δt)
//   Δp_ij = R_iᵀ (p_j - p_i - R_i v_i Δt - ½ g Δt²)
// with R_k = R_l_body[k], v_k the velocity of body k in its own axes and g the gravity vector in l
// (pointing down, |g| = g_norm).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "vio/init/init_types.h"

namespace palsim::vio {

struct ViAlignment {
  /// false: the linear solve found | |g| - g_norm | > max_g_norm_error or a scale <= 0 (before or
  /// after the gravity refinement), or the system was singular; `reason` says which.
  bool ok = false;
  std::string reason;
  Eigen::Vector3d b_g = Eigen::Vector3d::Zero();  ///< gyroscope bias [rad/s], body axes
  double scale = 0;                               ///< metres per SfM unit
  Eigen::Vector3d g_l = Eigen::Vector3d::Zero();  ///< gravity in camera l's frame [m/s²], |g_l| = g_norm
  std::vector<Eigen::Vector3d> v_body;            ///< per frame: body velocity in its own axes [m/s]
  double g_norm_linear = 0;                       ///< |g| of the unconstrained linear solve [m/s²]
  double scale_rel_sigma = 0;                     ///< σ_s / s of step 4
  /// RMS over the frame pairs of |Log(ΔR_ij(b_g)ᵀ R_iᵀ R_j)| [rad], with the pre-integration's own
  /// linearization bias and with the estimated b_g: how well vision and gyro agree.
  double gyro_rms_rad_before = 0, gyro_rms_rad_after = 0;
};

/// Aligns the SfM of `frames` with their IMU. q_l_cam, p_l_cam: one per frame (SfMResult). Every
/// frames[k].imu for k >= 1 must be set (checked by initialize()). options.validate() is called.
///
/// Steps (derivations in vio/init/README.md):
///  1. Gyro bias: Gauss-Newton on Σ_ij |Log(ΔR_ij(b_g)ᵀ R_iᵀ R_j)|² with ΔR_ij(b_g) = ΔR_ij
///     Exp(J_R_bg (b_g - b_lin)), residual Jacobian -J_R_bg; each step is followed by a
///     re-propagation of copies of the pre-integrations at (b_a = 0, b_g); two steps.
///  2. Linear alignment: unknowns x = [v_0 .. v_{n-1}, g, s] (3n + 4), per pair the six equations
///        s R_iᵀ (p_j - p_i)_cam - Δt v_i - ½ Δt² R_iᵀ g = Δp_ij + R_iᵀ R_j p_bc - p_bc
///        -v_i + R_iᵀ R_j v_j - Δt R_iᵀ g            = Δv_ij
///     (b_a = 0), identity weights, columns equilibrated, solved by column-pivoting QR.
///     Reject | |g| - g_norm | > max_g_norm_error or s <= 0.
///  3. Gravity on its sphere: g = g_norm ĝ + B(ĝ)ᵀ w with the 2-D tangent basis B (vio/geometry
///     tangentBasis), the same system in (v, w, s), ĝ <- normalize(g_norm ĝ + Bᵀ w), four times;
///     then v and s solved with that g fixed. Reject s <= 0.
///  4. The scale's own uncertainty: with the final system's residual r (m rows, k unknowns), the
///     least-squares covariance σ̂² (AᵀA)⁻¹, σ̂² = |r|² / (m - k), gives σ_s; reject
///     σ_s / s > max_scale_rel_sigma (a window whose motion leaves the scale to the noise: after a
///     camera dropout one measured 21 % against the 0.2 % of good windows, and was 79 % off).
ViAlignment alignVisualInertial(const std::vector<InitFrame>& frames,
                                const std::vector<Eigen::Quaterniond>& q_l_cam,
                                const std::vector<Eigen::Vector3d>& p_l_cam,
                                const Eigen::Matrix3d& R_body_cam, const Eigen::Vector3d& p_body_cam,
                                const InitOptions& options);

}  // namespace palsim::vio
