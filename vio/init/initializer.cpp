#include "vio/init/initializer.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include "vio/init/sfm.h"
#include "vio/init/vi_alignment.h"

namespace palsim::vio {

namespace {

[[noreturn]] void badOption(const char* field, double value, const char* expected) {
  std::ostringstream msg;
  msg << "InitOptions::" << field << " = " << value << ": expected " << expected;
  throw std::invalid_argument(msg.str());
}

[[noreturn]] void badInput(int frame, const std::string& what) {
  std::ostringstream msg;
  msg << "initialize: frames[" << frame << "]." << what;
  throw std::invalid_argument(msg.str());
}

void checkInput(const std::vector<InitFrame>& frames, const Eigen::Matrix3d& R_body_cam,
                const Eigen::Vector3d& p_body_cam) {
  if (!R_body_cam.allFinite() || !(R_body_cam.transpose() * R_body_cam).isIdentity(1e-6) ||
      !(std::abs(R_body_cam.determinant() - 1) < 1e-6))
    throw std::invalid_argument("initialize: R_body_cam is not a rotation matrix (within 1e-6)");
  if (!p_body_cam.allFinite()) throw std::invalid_argument("initialize: p_body_cam is not finite");
  for (int k = 0; k < int(frames.size()); ++k) {
    const InitFrame& f = frames[k];
    for (std::size_t i = 0; i < f.features.size(); ++i) {
      const Eigen::Vector3d& b = f.features[i].second;
      if (!b.allFinite() || !(std::abs(b.norm() - 1) <= 1e-6)) {
        std::ostringstream what;
        what << "features[" << i << "] (id " << f.features[i].first << "): bearing (" << b.transpose()
             << ") is not a finite unit vector";
        badInput(k, what.str());
      }
      if (i > 0 && !(f.features[i - 1].first < f.features[i].first)) {
        std::ostringstream what;
        what << "features: ids not strictly increasing at index " << i << " (" << f.features[i - 1].first
             << ", " << f.features[i].first << ")";
        badInput(k, what.str());
      }
    }
    if (k == 0) continue;
    if (!(f.t_imu_ns > frames[k - 1].t_imu_ns)) badInput(k, "t_imu_ns: not after the previous frame's");
    if (!f.imu) badInput(k, "imu: null (required for every frame after the first)");
    const double spacing_s = 1e-9 * double(f.t_imu_ns - frames[k - 1].t_imu_ns);
    if (!(std::abs(f.imu->dtS() - spacing_s) <= 1e-6)) {
      std::ostringstream what;
      what << "imu: spans " << f.imu->dtS() << " s, but the frames are " << spacing_s << " s apart";
      badInput(k, what.str());
    }
  }
}

// The smallest rotation taking the direction of a to the direction of b (about a × b; about any
// axis perpendicular to a when they are opposite).
Eigen::Matrix3d rotationTaking(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d u = a.normalized(), v = b.normalized();
  Eigen::Vector3d axis = u.cross(v);
  const double angle = std::atan2(axis.norm(), u.dot(v));
  if (axis.norm() < 1e-12) {
    if (u.dot(v) > 0) return Eigen::Matrix3d::Identity();
    axis = u.unitOrthogonal();
  }
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

}  // namespace

void InitOptions::validate() const {
  if (!(min_parallax_deg > 0 && min_parallax_deg < 90))
    badOption("min_parallax_deg", min_parallax_deg, "an angle in (0, 90) degrees");
  if (min_common_features < 8) badOption("min_common_features", min_common_features, "at least 8");
  if (!(ransac_threshold_deg > 0 && ransac_threshold_deg < 90))
    badOption("ransac_threshold_deg", ransac_threshold_deg, "an angle in (0, 90) degrees");
  if (!(pnp_threshold_deg > 0 && pnp_threshold_deg < 90))
    badOption("pnp_threshold_deg", pnp_threshold_deg, "an angle in (0, 90) degrees");
  if (!(min_triangulation_parallax_deg >= 0 && min_triangulation_parallax_deg < 90))
    badOption("min_triangulation_parallax_deg", min_triangulation_parallax_deg,
              "an angle in [0, 90) degrees");
  if (min_sfm_points < 6) badOption("min_sfm_points", min_sfm_points, "at least 6");
  if (min_pnp_inliers < 6) badOption("min_pnp_inliers", min_pnp_inliers, "at least 6");
  if (!(bearing_sigma_rad > 0 && std::isfinite(bearing_sigma_rad)))
    badOption("bearing_sigma_rad", bearing_sigma_rad, "a finite angle > 0 radians");
  if (!(huber_sigmas > 0 && std::isfinite(huber_sigmas)))
    badOption("huber_sigmas", huber_sigmas, "a finite value > 0");
  if (ba_max_iterations < 1) badOption("ba_max_iterations", ba_max_iterations, "at least 1");
  if (!(g_norm > 0 && std::isfinite(g_norm))) badOption("g_norm", g_norm, "a finite value > 0 m/s^2");
  if (!(max_g_norm_error >= 0 && std::isfinite(max_g_norm_error)))
    badOption("max_g_norm_error", max_g_norm_error, "a finite value >= 0 m/s^2");
  if (!(max_scale_rel_sigma > 0 && std::isfinite(max_scale_rel_sigma)))
    badOption("max_scale_rel_sigma", max_scale_rel_sigma, "a finite value > 0");
}

InitResult initialize(const std::vector<InitFrame>& frames, const Eigen::Matrix3d& R_body_cam,
                      const Eigen::Vector3d& p_body_cam, const InitOptions& options) {
  options.validate();
  checkInput(frames, R_body_cam, p_body_cam);
  InitResult out;
  const int n = int(frames.size());
  if (n < 4) {
    // 3n + 4 unknowns (velocities, gravity, scale) against 6 (n - 1) equations: n >= 4.
    out.reason = "the window holds " + std::to_string(n) + " frames; the alignment needs at least 4";
    return out;
  }

  // ---- Vision-only SfM -----------------------------------------------------------------------------
  const SfmResult sfm = solveSfm(frames, options);
  out.pair_frame = sfm.pair_frame;
  out.pair_parallax_deg = sfm.pair_parallax_deg;
  out.max_parallax_deg = sfm.max_parallax_deg;
  out.ba_rms_rad = sfm.ba_rms_rad;
  out.ba_iterations = sfm.ba_iterations;
  if (!sfm.ok) {
    out.reason = "SfM: " + sfm.reason;
    return out;
  }

  // ---- Visual-inertial alignment ---------------------------------------------------------------
  const ViAlignment vi =
      alignVisualInertial(frames, sfm.q_l_cam, sfm.p_l_cam, R_body_cam, p_body_cam, options);
  out.g_norm_linear = vi.g_norm_linear;
  out.gyro_rms_rad_before = vi.gyro_rms_rad_before;
  out.gyro_rms_rad_after = vi.gyro_rms_rad_after;
  if (!vi.ok) {
    out.reason = "alignment: " + vi.reason;
    return out;
  }

  // ---- Into the gravity-aligned world -------------------------------------------------------------
  // R_world_l takes g_l to (0, 0, -g_norm), then the yaw of frames[0]'s body is removed (a rotation
  // about world z keeps gravity where it is).
  Eigen::Matrix3d R_world_l = rotationTaking(vi.g_l, -Eigen::Vector3d::UnitZ());
  std::vector<Eigen::Matrix3d> R_l_body(n);
  for (int k = 0; k < n; ++k) R_l_body[k] = sfm.q_l_cam[k].toRotationMatrix() * R_body_cam.transpose();
  const Eigen::Matrix3d R0 = R_world_l * R_l_body[0];
  const double yaw = std::atan2(R0(1, 0), R0(0, 0));
  R_world_l = Eigen::AngleAxisd(-yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix() * R_world_l;

  const double s = vi.scale;
  auto bodyPosition_l = [&](int k) -> Eigen::Vector3d {
    return s * sfm.p_l_cam[k] - R_l_body[k] * p_body_cam;
  };
  const Eigen::Vector3d p_l_body0 = bodyPosition_l(0);
  out.q_world_body.resize(n);
  out.p_world_body.resize(n);
  out.v_world.resize(n);
  for (int k = 0; k < n; ++k) {
    const Eigen::Matrix3d R_world_body = R_world_l * R_l_body[k];
    out.q_world_body[k] = Eigen::Quaterniond(R_world_body).normalized();
    out.p_world_body[k] = R_world_l * (bodyPosition_l(k) - p_l_body0);
    out.v_world[k] = R_world_body * vi.v_body[k];
  }
  out.p_world_body[0].setZero();  // exactly, not up to the round-off of the subtraction
  for (const auto& [id, X_l] : sfm.points_l) out.landmarks_world[id] = R_world_l * (s * X_l - p_l_body0);
  out.b_g = vi.b_g;
  out.b_a.setZero();
  out.scale = s;
  out.ok = true;
  return out;
}

}  // namespace palsim::vio
