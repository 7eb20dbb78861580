// The few SO(3) maps the splines need, on Hamilton unit quaternions (Eigen), templated on the scalar so
// that the same code runs in double and in ceres::Jet (automatic differentiation in the spline fit).
//
// A rotation vector phi (3-vector, rad) is axis * angle; expMap(phi) is the quaternion of the rotation
// by |phi| about phi / |phi|, and logMap inverts it on the ball |phi| <= pi. Both are smooth at the
// identity, including their derivatives: near phi = 0 they switch to a Taylor expansion whose
// truncation error is below double round-off, so a Jet evaluated exactly at the identity gets the
// right derivative instead of 0/0.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>

namespace palsim::trajectories::so3 {

template <typename T>
using Vec3 = Eigen::Matrix<T, 3, 1>;
template <typename T>
using Quat = Eigen::Quaternion<T>;

/// Below this squared angle (rad^2) the maps use their Taylor expansions. The first neglected terms
/// are theta^2 / 48 and theta^2 / 3 relative to 1/2 and 1: below 2.2e-16 relative, i.e. invisible.
inline constexpr double kTaylorThetaSquared = std::numeric_limits<double>::epsilon();

/// Exp: rotation vector phi [rad] -> unit quaternion.
template <typename T>
Quat<T> expMap(const Vec3<T>& phi) {
  using std::cos;
  using std::sin;
  using std::sqrt;
  const T theta_sq = phi.squaredNorm();
  if (theta_sq > T(kTaylorThetaSquared)) {
    const T theta = sqrt(theta_sq);
    const T s = sin(theta / T(2)) / theta;
    return Quat<T>(cos(theta / T(2)), s * phi.x(), s * phi.y(), s * phi.z());
  }
  // cos(theta/2) = 1 - theta^2/8 + ..., sin(theta/2)/theta = 1/2 - theta^2/48 + ...
  const T s = T(0.5) - theta_sq / T(48);
  return Quat<T>(T(1) - theta_sq / T(8), s * phi.x(), s * phi.y(), s * phi.z());
}

/// Log: unit quaternion -> rotation vector phi [rad] with |phi| <= pi. q and -q give the same phi
/// (the shortest rotation). Exactly antipodal rotations (angle pi) return either of the two vectors.
template <typename T>
Vec3<T> logMap(const Quat<T>& q_in) {
  using std::atan2;
  using std::sqrt;
  // Choose the representative with w >= 0, so that the angle 2 atan2(|v|, w) lies in [0, pi].
  const Quat<T> q = q_in.w() < T(0) ? Quat<T>(-q_in.w(), -q_in.x(), -q_in.y(), -q_in.z()) : q_in;
  const Vec3<T> v = q.vec();
  const T n_sq = v.squaredNorm();
  if (n_sq > T(kTaylorThetaSquared)) {
    const T n = sqrt(n_sq);
    return (T(2) * atan2(n, q.w()) / n) * v;
  }
  // 2 atan2(n, w) / n = (2 / w) (1 - n^2 / (3 w^2) + ...) with w = 1 to round-off here.
  return (T(2) / q.w()) * v;
}

/// [v]x: the 3x3 matrix with hat(v) * x = v.cross(x).
template <typename T>
Eigen::Matrix<T, 3, 3> hat(const Vec3<T>& v) {
  Eigen::Matrix<T, 3, 3> m;
  m << T(0), -v.z(), v.y(), v.z(), T(0), -v.x(), -v.y(), v.x(), T(0);
  return m;
}

/// Angle [rad, in [0, pi]] of the rotation between a and b (unit quaternions; signs do not matter).
template <typename T>
T angleBetween(const Quat<T>& a, const Quat<T>& b) {
  return logMap(Quat<T>(a.conjugate() * b)).norm();
}

}  // namespace palsim::trajectories::so3
