#include "vio/geometry/geometry_internal.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "vio/geometry/bearing.h"

namespace palsim::vio::internal {

Eigen::Matrix3d expSO3(const Eigen::Vector3d& w) {
  const double theta = w.norm();
  if (theta < 1e-10) {
    const Eigen::Matrix3d W = skew(w);
    return Eigen::Matrix3d::Identity() + W + 0.5 * W * W;
  }
  return Eigen::AngleAxisd(theta, w / theta).toRotationMatrix();
}

Eigen::Vector3d logSO3(const Eigen::Matrix3d& R) {
  // w = sin(theta) axis from the antisymmetric part, cos(theta) from the trace; atan2 keeps the angle
  // accurate near 0 and pi.
  const Eigen::Vector3d w(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  const double s = 0.5 * w.norm();
  const double c = std::clamp(0.5 * (R.trace() - 1.0), -1.0, 1.0);
  const double theta = std::atan2(s, c);
  if (s < 1e-10 && c > 0) return 0.5 * w;  // theta ~ 0: theta / sin(theta) = 1
  if (c > -0.9) return (theta / (2.0 * s)) * w;
  // Near pi the antisymmetric part vanishes; the axis comes from the symmetric part
  // (R + Rᵀ)/2 = cos(theta) I + (1 - cos(theta)) a aᵀ, its sign from w.
  const Eigen::Matrix3d A = (0.5 * (R + R.transpose()) - c * Eigen::Matrix3d::Identity()) / (1.0 - c);
  int k = 0;
  A.diagonal().maxCoeff(&k);
  Eigen::Vector3d axis = A.col(k) / std::sqrt(std::max(A(k, k), 1e-300));
  if (axis.dot(w) < 0) axis = -axis;
  return theta * axis.normalized();
}

Eigen::Matrix3d nearestRotation(const Eigen::Matrix3d& M) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

namespace {
// The two zero-denominator cases of the Sampson error (see the header).
constexpr double kTinySquared = 1e-30;
double degenerateSampson(double c) {
  return std::abs(c) <= 1e-15 ? 0.0 : std::numeric_limits<double>::infinity();
}
}  // namespace

double sampsonErrorRad(const Eigen::Matrix3d& E_2_1, const Eigen::Vector3d& f1, const Eigen::Vector3d& f2) {
  const Eigen::Vector3d n2 = E_2_1 * f1;              // normal of the epipolar plane of f1, frame 2
  const Eigen::Vector3d n1 = E_2_1.transpose() * f2;  // normal of the epipolar plane of f2, frame 1
  const double c = f2.dot(n2);
  const double c2 = c * c;
  // |B(f1) n1|² = |n1|² - c² and |B(f2) n2|² = |n2|² - c², clamped against rounding.
  const double s2 = std::max(0.0, n1.squaredNorm() - c2) + std::max(0.0, n2.squaredNorm() - c2);
  if (s2 <= kTinySquared) return degenerateSampson(c);
  return std::abs(c) / std::sqrt(s2);
}

double sampsonResidual(const Eigen::Matrix3d& R_2_1, const Eigen::Vector3d& t_2_1, const Eigen::Vector3d& f1,
                       const Eigen::Vector3d& f2, Eigen::Matrix<double, 1, 5>* J,
                       const Eigen::Matrix<double, 2, 3>* B_t) {
  // With |f1| = |f2| = |t| = 1 and a = R f1: |E f1|² = |t × a|² = 1 - (t·a)², |Eᵀ f2|² = |f2 × t|² =
  // 1 - (f2·t)², so s² = 2 - (t·a)² - (f2·t)² - 2c², c = f2 · (t × a).
  const Eigen::Vector3d a = R_2_1 * f1;
  const Eigen::Vector3d axf2 = a.cross(f2);
  const double c = t_2_1.dot(axf2);  // = f2 · (t × a)
  const double ta = t_2_1.dot(a), tf2 = t_2_1.dot(f2);
  const double s2 = std::max(0.0, 1.0 - ta * ta - c * c) + std::max(0.0, 1.0 - tf2 * tf2 - c * c);
  if (s2 <= kTinySquared) {
    if (J) J->setZero();
    const double d = degenerateSampson(c);
    return d == 0.0 ? 0.0 : std::copysign(d, c);
  }
  const double s = std::sqrt(s2);
  const double r = c / s;
  if (J) {
    // Rotation w (a <- a + w × a): dc/dw = (t·a) f2 - (f2·a) t, d(t·a)/dw = a × t.
    const Eigen::Vector3d dc_dw = ta * f2 - f2.dot(a) * t_2_1;
    const Eigen::Vector3d ds2_dw = -2.0 * ta * a.cross(t_2_1) - 4.0 * c * dc_dw;
    // Translation t <- t + B(t)ᵀ da: dc/da = B (a × f2), d(t·a)/da = B a, d(t·f2)/da = B f2.
    const Eigen::Matrix<double, 2, 3> B = B_t ? *B_t : tangentBasis(t_2_1);
    const Eigen::Vector2d dc_da = B * axf2;
    const Eigen::Vector2d ds2_da = -2.0 * ta * (B * a) - 2.0 * tf2 * (B * f2) - 4.0 * c * dc_da;
    // r = c / s: dr = dc / s - c d(s²) / (2 s³).
    const double k = c / (2.0 * s2 * s);
    J->head<3>() = (dc_dw / s - k * ds2_dw).transpose();
    J->tail<2>() = (dc_da / s - k * ds2_da).transpose();
  }
  return r;
}

void retractRelative(const Eigen::Matrix<double, 5, 1>& delta, Eigen::Matrix3d* R_2_1,
                     Eigen::Vector3d* t_2_1) {
  *R_2_1 = expSO3(delta.head<3>()) * *R_2_1;
  *t_2_1 = (*t_2_1 + tangentBasis(*t_2_1).transpose() * delta.tail<2>()).normalized();
}

Eigen::Vector2d sphereResidual(const Eigen::Matrix3d& R_cam_world, const Eigen::Vector3d& t_cam_world,
                               const Eigen::Vector3d& X_world, const Eigen::Vector3d& f_cam,
                               Eigen::Matrix<double, 2, 6>* J_pose, Eigen::Matrix<double, 2, 3>* J_X) {
  const Eigen::Vector3d RX = R_cam_world * X_world;
  const Eigen::Vector3d P = RX + t_cam_world;
  const double n = P.norm();
  if (!(n > 0)) {
    if (J_pose) J_pose->setZero();
    if (J_X) J_X->setZero();
    return Eigen::Vector2d::Zero();
  }
  const Eigen::Vector3d u = P / n;
  const Eigen::Matrix<double, 2, 3> B = tangentBasis(f_cam);
  if (J_pose || J_X) {
    // d(P/|P|)/dP = (I - u uᵀ) / |P|.
    const Eigen::Matrix<double, 2, 3> BJ = B * (Eigen::Matrix3d::Identity() - u * u.transpose()) / n;
    if (J_pose) {
      J_pose->leftCols<3>() = -BJ * skew(RX);  // P(w) = Exp(w) R X + t: dP/dw = -[R X]x
      J_pose->rightCols<3>() = BJ;
    }
    if (J_X) *J_X = BJ * R_cam_world;
  }
  return B * (u - f_cam);
}

void drawSample(SplitMix64& rng, int k, std::vector<int>* pool, std::vector<int>* sample) {
  const std::uint64_t m = pool->size();
  sample->resize(static_cast<std::size_t>(k));
  for (int i = 0; i < k; ++i) {
    const std::uint64_t j = std::uint64_t(i) + rng.next() % (m - std::uint64_t(i));
    std::swap((*pool)[std::size_t(i)], (*pool)[std::size_t(j)]);
    (*sample)[std::size_t(i)] = (*pool)[std::size_t(i)];
  }
}

void requireUnitBearings(const char* function, const char* name, const std::vector<Eigen::Vector3d>& v) {
  for (std::size_t i = 0; i < v.size(); ++i) {
    const double n = v[i].norm();
    if (!v[i].allFinite() || !(std::abs(n - 1.0) <= 1e-6)) {
      std::ostringstream msg;
      msg << function << ": " << name << "[" << i << "] = (" << v[i].transpose()
          << ") is not a unit bearing (|f| = " << n << ", expected 1 within 1e-6)";
      throw std::invalid_argument(msg.str());
    }
  }
}

}  // namespace palsim::vio::internal
