// EPnP on unit bearings (see geometry_internal.h for the contract). Notation follows Lepetit,
// Moreno-Noguer and Fua, "EPnP: An Accurate O(n) Solution to the PnP Problem", IJCV 2009: four
// control points c_j, barycentric coordinates alpha_ij with p_i = Σ_j alpha_ij c_j in both frames,
// kernel vectors v_k of MᵀM, camera-frame control points Σ_k beta_k v_k.
//
// The one change that matters for a PAL: EPnP's rows come from u_i = x_i / z_i, which loses rank and
// blows up as a bearing approaches the image plane (LF-VIO's pnp_solver.cpp defect). Here each point
// gives the two rows b_r · (Σ_j alpha_ij c_j) = 0, r = 1, 2, with (b1, b2) = tangentBasis(f_i): the
// camera-frame point must have no component across its bearing, whatever the bearing's z.
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <array>
#include <cmath>
#include <limits>

#include "vio/geometry/bearing.h"
#include "vio/geometry/geometry_internal.h"

namespace palsim::vio::internal {

namespace {

using Vec10 = Eigen::Matrix<double, 10, 1>;
using Mat6x10 = Eigen::Matrix<double, 6, 10>;
using Vec4 = Eigen::Vector4d;

// Control-point pairs whose distances constrain the betas, and the column of beta_k beta_l in L.
constexpr std::array<std::array<int, 2>, 6> kPairs{{{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}}};
constexpr int betaIndex(int k, int l) {  // k <= l; order 00 01 11 02 12 22 03 13 23 33
  return l * (l + 1) / 2 + k;
}

// r_p(beta) = Σ_{k<=l} L(p, kl) beta_k beta_l - rho_p: the squared camera-frame distance of pair p
// minus the world-frame one.
Eigen::Matrix<double, 6, 1> distanceResiduals(const Mat6x10& L, const Eigen::Matrix<double, 6, 1>& rho,
                                              const Vec4& b, Eigen::Matrix<double, 6, 4>* J) {
  Eigen::Matrix<double, 6, 1> r = -rho;
  if (J) J->setZero();
  for (int l = 0; l < 4; ++l) {
    for (int k = 0; k <= l; ++k) {
      const int c = betaIndex(k, l);
      r += L.col(c) * (b[k] * b[l]);
      if (J) {
        J->col(k) += L.col(c) * b[l];
        J->col(l) += L.col(c) * b[k];
      }
    }
  }
  return r;
}

void refineBetas(const Mat6x10& L, const Eigen::Matrix<double, 6, 1>& rho, Vec4* b) {
  for (int it = 0; it < 8; ++it) {
    Eigen::Matrix<double, 6, 4> J;
    const Eigen::Matrix<double, 6, 1> r = distanceResiduals(L, rho, *b, &J);
    const Vec4 delta = J.colPivHouseholderQr().solve(-r);
    if (!delta.allFinite()) return;
    *b += delta;
    if (delta.norm() <= 1e-12 * std::max(1.0, b->norm())) return;
  }
}

}  // namespace

std::optional<CamPose> epnpBearings(const std::vector<Eigen::Vector3d>& f_cam,
                                    const std::vector<Eigen::Vector3d>& p_world,
                                    const std::vector<int>& indices) {
  const int n = static_cast<int>(indices.size());
  if (n < 4) return std::nullopt;
  std::vector<Eigen::Vector3d> f, pw;  // the selected correspondences
  f.reserve(indices.size());
  pw.reserve(indices.size());
  for (int i : indices) {
    f.push_back(f_cam[static_cast<std::size_t>(i)]);
    pw.push_back(p_world[static_cast<std::size_t>(i)]);
  }

  // Control points: the centroid and the principal axes scaled by the RMS spread along each.
  Eigen::Vector3d c0 = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : pw) c0 += p;
  c0 /= n;
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (const Eigen::Vector3d& p : pw) scatter += (p - c0) * (p - c0).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> pca(scatter);
  const Eigen::Vector3d lambda = pca.eigenvalues();           // ascending
  if (!(lambda[0] > 1e-10 * lambda[2])) return std::nullopt;  // coplanar / collinear points
  std::array<Eigen::Vector3d, 4> cw;
  cw[0] = c0;
  Eigen::Matrix3d C_inv;  // inverse of [c1 - c0, c2 - c0, c3 - c0] (orthogonal columns)
  for (int j = 0; j < 3; ++j) {
    const double s = std::sqrt(lambda[j] / n);
    cw[static_cast<std::size_t>(j + 1)] = c0 + s * pca.eigenvectors().col(j);
    C_inv.row(j) = pca.eigenvectors().col(j).transpose() / s;
  }

  // Barycentric coordinates and the normal matrix of the 2n x 12 system M x = 0 (tangent rows).
  std::vector<Vec4> alphas;
  alphas.reserve(f.size());
  Eigen::Matrix<double, 12, 12> MtM = Eigen::Matrix<double, 12, 12>::Zero();
  for (std::size_t i = 0; i < f.size(); ++i) {
    Vec4 a;
    a.tail<3>() = C_inv * (pw[i] - c0);
    a[0] = 1.0 - a.tail<3>().sum();
    alphas.push_back(a);
    const Eigen::Matrix<double, 2, 3> B = tangentBasis(f[i]);
    Eigen::Matrix<double, 2, 12> rows;
    for (int j = 0; j < 4; ++j) rows.middleCols<3>(3 * j) = a[j] * B;
    MtM.noalias() += rows.transpose() * rows;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 12, 12>> kernel(MtM);
  const Eigen::Matrix<double, 12, 4> V = kernel.eigenvectors().leftCols<4>();  // smallest first

  // L beta_bar = rho: squared control-point distances in terms of the products beta_k beta_l.
  Mat6x10 L;
  Eigen::Matrix<double, 6, 1> rho;
  for (int p = 0; p < 6; ++p) {
    const int a = kPairs[static_cast<std::size_t>(p)][0], b = kPairs[static_cast<std::size_t>(p)][1];
    Eigen::Matrix<double, 3, 4> dv;  // column k: kernel vector k's difference of control points a, b
    for (int k = 0; k < 4; ++k) dv.col(k) = V.col(k).segment<3>(3 * a) - V.col(k).segment<3>(3 * b);
    for (int l = 0; l < 4; ++l)
      for (int k = 0; k <= l; ++k) L(p, betaIndex(k, l)) = (k == l ? 1.0 : 2.0) * dv.col(k).dot(dv.col(l));
    rho[p] = (cw[static_cast<std::size_t>(a)] - cw[static_cast<std::size_t>(b)]).squaredNorm();
  }

  // EPnP's three linearizations, each giving a starting beta.
  std::array<Vec4, 3> starts;
  {
    // N = 1 (EPnP's 4-vector approximation): unknowns beta_00, beta_01, beta_02, beta_03.
    Eigen::Matrix<double, 6, 4> A;
    A << L.col(betaIndex(0, 0)), L.col(betaIndex(0, 1)), L.col(betaIndex(0, 2)), L.col(betaIndex(0, 3));
    const Vec4 x = A.colPivHouseholderQr().solve(rho);
    const double s = x[0] < 0 ? -1.0 : 1.0;
    const double b0 = std::sqrt(std::abs(x[0]));
    starts[0] = b0 > 0 ? Vec4(b0, s * x[1] / b0, s * x[2] / b0, s * x[3] / b0) : Vec4::Zero();
  }
  auto firstTwo = [](double x00, double x01, double x11) {
    double b0 = 0, b1 = 0;
    if (x00 < 0) {
      b0 = std::sqrt(-x00);
      b1 = x11 < 0 ? std::sqrt(-x11) : 0.0;
    } else {
      b0 = std::sqrt(x00);
      b1 = x11 > 0 ? std::sqrt(x11) : 0.0;
    }
    if (x01 < 0) b0 = -b0;
    return std::array<double, 2>{b0, b1};
  };
  {
    // N = 2: unknowns beta_00, beta_01, beta_11.
    Eigen::Matrix<double, 6, 3> A;
    A << L.col(betaIndex(0, 0)), L.col(betaIndex(0, 1)), L.col(betaIndex(1, 1));
    const Eigen::Vector3d x = A.colPivHouseholderQr().solve(rho);
    const auto b = firstTwo(x[0], x[1], x[2]);
    starts[1] = Vec4(b[0], b[1], 0, 0);
  }
  {
    // N = 3: unknowns beta_00, beta_01, beta_11, beta_02, beta_12.
    Eigen::Matrix<double, 6, 5> A;
    A << L.col(betaIndex(0, 0)), L.col(betaIndex(0, 1)), L.col(betaIndex(1, 1)), L.col(betaIndex(0, 2)),
        L.col(betaIndex(1, 2));
    const Eigen::Matrix<double, 5, 1> x = A.colPivHouseholderQr().solve(rho);
    const auto b = firstTwo(x[0], x[1], x[2]);
    starts[2] = Vec4(b[0], b[1], b[0] != 0 ? x[3] / b[0] : 0.0, 0);
  }

  std::optional<CamPose> best;
  double best_score = std::numeric_limits<double>::infinity();
  std::vector<Eigen::Vector3d> pc(f.size());
  for (Vec4 beta : starts) {
    if (!beta.allFinite()) continue;
    refineBetas(L, rho, &beta);
    if (!beta.allFinite()) continue;
    const Eigen::Matrix<double, 12, 1> x = V * beta;  // camera-frame control points
    double side = 0;
    for (std::size_t i = 0; i < f.size(); ++i) {
      const Vec4& a = alphas[i];
      pc[i] =
          a[0] * x.segment<3>(0) + a[1] * x.segment<3>(3) + a[2] * x.segment<3>(6) + a[3] * x.segment<3>(9);
      side += f[i].dot(pc[i].normalized());
    }
    // The kernel fixes the points only up to a global sign: take the one that puts the points on
    // the side of their bearings, judged by all points (a dot product, valid for z < 0 too).
    if (side < 0)
      for (Eigen::Vector3d& p : pc) p = -p;
    // Procrustes: R, t minimizing Σ |pc - (R pw + t)|².
    Eigen::Vector3d mc = Eigen::Vector3d::Zero(), mw = Eigen::Vector3d::Zero();
    for (std::size_t i = 0; i < f.size(); ++i) {
      mc += pc[i];
      mw += pw[i];
    }
    mc /= n;
    mw /= n;
    Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
    for (std::size_t i = 0; i < f.size(); ++i) H += (pc[i] - mc) * (pw[i] - mw).transpose();
    CamPose pose;
    pose.R_cam_world = nearestRotation(H);
    pose.t_cam_world = mc - pose.R_cam_world * mw;
    if (!pose.R_cam_world.allFinite() || !pose.t_cam_world.allFinite()) continue;
    double score = 0;
    for (std::size_t i = 0; i < f.size(); ++i)
      score += 1.0 - f[i].dot((pose.R_cam_world * pw[i] + pose.t_cam_world).normalized());
    if (score < best_score) {
      best_score = score;
      best = pose;
    }
  }
  return best;
}

}  // namespace palsim::vio::internal
