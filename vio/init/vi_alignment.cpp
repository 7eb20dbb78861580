#include "vio/init/vi_alignment.h"

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>

#include "vio/geometry/bearing.h"
#include "vio/imu/preintegration.h"

namespace palsim::vio {

namespace {

// The rotation residual of pair (i, i+1) at the bias b_g: Log(ΔR(b_g)ᵀ R_iᵀ R_j).
Eigen::Vector3d rotationResidual(const Preintegration& pre, const Eigen::Vector3d& b_g,
                                 const Eigen::Matrix3d& R_i, const Eigen::Matrix3d& R_j) {
  const Eigen::Quaterniond q_ij(R_i.transpose() * R_j);
  return so3::log(pre.deltaQ(b_g).conjugate() * q_ij);
}

double rotationRms(const std::vector<Preintegration>& pre, const Eigen::Vector3d& b_g,
                   const std::vector<Eigen::Matrix3d>& R_l_body) {
  double sum = 0;
  for (std::size_t k = 1; k < R_l_body.size(); ++k)
    sum += rotationResidual(pre[k], b_g, R_l_body[k - 1], R_l_body[k]).squaredNorm();
  return std::sqrt(sum / double(R_l_body.size() - 1));
}

// The alignment system with gravity g = g_fixed + M y (y: the G gravity unknowns, G = M.cols()):
// unknowns [v_0 .. v_{n-1} (3n), y (G), s (1)], six rows per pair (position, then velocity).
struct LinearSystem {
  Eigen::MatrixXd A;
  Eigen::VectorXd b;
};

LinearSystem buildSystem(const std::vector<Preintegration>& pre, const Eigen::Vector3d& b_g,
                         const std::vector<Eigen::Matrix3d>& R_l_body,
                         const std::vector<Eigen::Vector3d>& p_l_cam, const Eigen::Vector3d& p_bc,
                         const Eigen::Vector3d& g_fixed, const Eigen::MatrixXd& M) {
  const int n = int(R_l_body.size());
  const int G = int(M.cols());
  const int cols = 3 * n + G + 1;
  LinearSystem sys;
  sys.A = Eigen::MatrixXd::Zero(6 * (n - 1), cols);
  sys.b = Eigen::VectorXd::Zero(6 * (n - 1));
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  for (int i = 0; i + 1 < n; ++i) {
    const int j = i + 1;
    const Preintegration& p = pre[j];
    const double dt = p.dtS();
    const Eigen::Matrix3d Rit = R_l_body[i].transpose();
    const Eigen::Matrix3d Rij = Rit * R_l_body[j];
    const int r = 6 * i;
    // Position: s R_iᵀ (p_j - p_i)_cam - Δt v_i - ½ Δt² R_iᵀ g = Δp + R_iᵀ R_j p_bc - p_bc.
    sys.A.block<3, 3>(r, 3 * i) = -dt * Eigen::Matrix3d::Identity();
    if (G > 0) sys.A.block(r, 3 * n, 3, G) = -0.5 * dt * dt * Rit * M;
    sys.A.block<3, 1>(r, cols - 1) = Rit * (p_l_cam[j] - p_l_cam[i]);
    sys.b.segment<3>(r) = p.deltaP(zero, b_g) + Rij * p_bc - p_bc + 0.5 * dt * dt * Rit * g_fixed;
    // Velocity: -v_i + R_iᵀ R_j v_j - Δt R_iᵀ g = Δv.
    sys.A.block<3, 3>(r + 3, 3 * i) = -Eigen::Matrix3d::Identity();
    sys.A.block<3, 3>(r + 3, 3 * j) = Rij;
    if (G > 0) sys.A.block(r + 3, 3 * n, 3, G) = -dt * Rit * M;
    sys.b.segment<3>(r + 3) = p.deltaV(zero, b_g) + dt * Rit * g_fixed;
  }
  return sys;
}

// Least squares with equilibrated columns (the unknowns span m/s, m/s² and a unit-free scale; the
// columns' norms differ by ~1e4) by column-pivoting QR. false if rank deficient.
// The standard deviation of unknown `index` of the least-squares solution x: σ̂² (AᵀA)⁻¹ with σ̂²
// the residual's variance, computed on the equilibrated columns as the solve is.
double solutionSigma(const LinearSystem& sys, const Eigen::VectorXd& x, int index) {
  const Eigen::Index m = sys.A.rows(), k = sys.A.cols();
  if (m <= k) return HUGE_VAL;
  const double var = (sys.A * x - sys.b).squaredNorm() / double(m - k);
  Eigen::VectorXd d(k);
  for (Eigen::Index c = 0; c < k; ++c) d[c] = 1.0 / sys.A.col(c).norm();
  const Eigen::MatrixXd As = sys.A * d.asDiagonal();
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(As.transpose() * As);
  Eigen::VectorXd e = Eigen::VectorXd::Zero(k);
  e[index] = 1;
  const double c = ldlt.solve(e)[index];
  return std::isfinite(c) && c >= 0 ? d[index] * std::sqrt(var * c) : HUGE_VAL;
}

bool solveLeastSquares(const LinearSystem& sys, Eigen::VectorXd* x) {
  Eigen::VectorXd d(sys.A.cols());
  for (int c = 0; c < sys.A.cols(); ++c) {
    const double norm = sys.A.col(c).norm();
    if (!(norm > 0)) return false;
    d[c] = 1.0 / norm;
  }
  const Eigen::MatrixXd As = sys.A * d.asDiagonal();
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(As);
  qr.setThreshold(1e-10);
  if (qr.rank() < As.cols()) return false;
  *x = d.asDiagonal() * qr.solve(sys.b);
  return x->allFinite();
}

std::string fmt(double v) {
  std::ostringstream s;
  s.precision(4);
  s << v;
  return s.str();
}

}  // namespace

ViAlignment alignVisualInertial(const std::vector<InitFrame>& frames,
                                const std::vector<Eigen::Quaterniond>& q_l_cam,
                                const std::vector<Eigen::Vector3d>& p_l_cam,
                                const Eigen::Matrix3d& R_body_cam, const Eigen::Vector3d& p_body_cam,
                                const InitOptions& options) {
  options.validate();
  ViAlignment out;
  const int n = int(frames.size());
  if (q_l_cam.size() != frames.size() || p_l_cam.size() != frames.size())
    throw std::invalid_argument("alignVisualInertial: q_l_cam and p_l_cam need one entry per frame");
  for (int k = 1; k < n; ++k)
    if (!frames[k].imu)
      throw std::invalid_argument("alignVisualInertial: frames[" + std::to_string(k) + "].imu is null");
  if (n < 4) {
    out.reason = "visual-inertial alignment needs at least 4 frames";
    return out;
  }
  std::vector<Eigen::Matrix3d> R_l_body(n);
  for (int k = 0; k < n; ++k) R_l_body[k] = q_l_cam[k].toRotationMatrix() * R_body_cam.transpose();

  // ---- 1. Gyroscope bias ------------------------------------------------------------------------
  // pre[k] (k >= 1): the interval k-1 -> k, a copy (the caller's object is shared and const).
  std::vector<Preintegration> pre;
  pre.reserve(n);
  pre.push_back(*frames[1].imu);  // placeholder for index 0, never read
  for (int k = 1; k < n; ++k) pre.push_back(*frames[k].imu);

  Eigen::Vector3d b_g = frames[1].imu->linearizedBg();
  out.gyro_rms_rad_before = rotationRms(pre, b_g, R_l_body);
  const Eigen::Vector3d zero = Eigen::Vector3d::Zero();
  for (int iteration = 0; iteration < 2; ++iteration) {
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    Eigen::Vector3d g = Eigen::Vector3d::Zero();
    for (int k = 1; k < n; ++k) {
      // r(b_g + δ) ≈ r(b_g) - J_R_bg δ (the correction Exp(J δ) sits on the right of ΔR).
      const Eigen::Matrix3d J = pre[k].J_R_bg();
      const Eigen::Vector3d r = rotationResidual(pre[k], b_g, R_l_body[k - 1], R_l_body[k]);
      H += J.transpose() * J;
      g += J.transpose() * r;
    }
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(H);
    const Eigen::Vector3d delta = ldlt.solve(g);
    if (ldlt.info() != Eigen::Success || !delta.allFinite()) {
      out.reason = "gyroscope bias: singular system (no rotation information)";
      return out;
    }
    b_g += delta;
    for (int k = 1; k < n; ++k) pre[k].repropagate(zero, b_g);
  }
  out.b_g = b_g;
  out.gyro_rms_rad_after = rotationRms(pre, b_g, R_l_body);

  // ---- 2. Linear alignment: velocities, gravity, scale --------------------------------------------
  Eigen::VectorXd x;
  if (!solveLeastSquares(
          buildSystem(pre, b_g, R_l_body, p_l_cam, p_body_cam, zero, Eigen::MatrixXd::Identity(3, 3)), &x)) {
    out.reason = "linear alignment: rank-deficient system";
    return out;
  }
  Eigen::Vector3d g_l = x.segment<3>(3 * n);
  double s = x[3 * n + 3];
  out.g_norm_linear = g_l.norm();
  if (std::abs(out.g_norm_linear - options.g_norm) > options.max_g_norm_error) {
    out.reason = "linear alignment: |g| = " + fmt(out.g_norm_linear) + " m/s^2, expected " +
                 fmt(options.g_norm) + " +- " + fmt(options.max_g_norm_error);
    return out;
  }
  if (!(s > 0)) {
    out.reason = "linear alignment: scale " + fmt(s) + " <= 0";
    return out;
  }

  // ---- 3. Gravity on its sphere -------------------------------------------------------------------
  g_l = options.g_norm * g_l.normalized();
  for (int iteration = 0; iteration < 4; ++iteration) {
    const Eigen::Matrix<double, 2, 3> B = tangentBasis(g_l);
    if (!solveLeastSquares(buildSystem(pre, b_g, R_l_body, p_l_cam, p_body_cam, g_l, B.transpose()), &x)) {
      out.reason = "gravity refinement: rank-deficient system";
      return out;
    }
    g_l = options.g_norm * (g_l + B.transpose() * x.segment<2>(3 * n)).normalized();
  }
  const LinearSystem final_sys = buildSystem(pre, b_g, R_l_body, p_l_cam, p_body_cam, g_l, Eigen::MatrixXd(3, 0));
  if (!solveLeastSquares(final_sys, &x)) {
    out.reason = "gravity refinement: rank-deficient system";
    return out;
  }
  s = x[3 * n];
  if (!(s > 0)) {
    out.reason = "gravity refinement: scale " + fmt(s) + " <= 0";
    return out;
  }
  out.scale_rel_sigma = solutionSigma(final_sys, x, 3 * n) / s;
  if (!(out.scale_rel_sigma <= options.max_scale_rel_sigma)) {
    out.reason = "scale uncertain: sigma_s / s = " + fmt(out.scale_rel_sigma) + " > max_scale_rel_sigma " +
                 fmt(options.max_scale_rel_sigma);
    return out;
  }
  out.scale = s;
  out.g_l = g_l;
  out.v_body.resize(n);
  for (int k = 0; k < n; ++k) out.v_body[k] = x.segment<3>(3 * k);
  out.ok = true;
  return out;
}

}  // namespace palsim::vio
