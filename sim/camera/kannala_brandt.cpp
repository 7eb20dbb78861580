#include "sim/camera/kannala_brandt.h"

#include <cmath>

namespace palsim::camera {

template <typename Scalar>
KannalaBrandtCamera<Scalar>::KannalaBrandtCamera(int width, int height, const ParamVector& p)
    : Base(width, height, p) {
  this->finishConstruction();
}

template <typename Scalar>
Scalar KannalaBrandtCamera<Scalar>::thetaD(Scalar t) const {
  const Scalar t2 = t * t;
  return t * (Scalar(1) + t2 * (p_(4) + t2 * (p_(5) + t2 * (p_(6) + t2 * p_(7)))));
}

template <typename Scalar>
Scalar KannalaBrandtCamera<Scalar>::thetaDDerivative(Scalar t) const {
  const Scalar t2 = t * t;
  return Scalar(1) +
         t2 * (Scalar(3) * p_(4) + t2 * (Scalar(5) * p_(5) + t2 * (Scalar(7) * p_(6) + t2 * Scalar(9) * p_(7))));
}

template <typename Scalar>
void KannalaBrandtCamera<Scalar>::updateDerived() {
  const Scalar pi = Scalar(M_PI);
  theta_limit_ = pi;
  const int kSteps = 2048;
  Scalar prev = 0;
  for (int i = 1; i <= kSteps; ++i) {
    const Scalar t = pi * Scalar(i) / Scalar(kSteps);
    if (!(thetaDDerivative(t) > Scalar(0))) {
      Scalar lo = prev, hi = t;
      for (int it = 0; it < 200 && hi - lo > solverTolerance<Scalar>(); ++it) {
        const Scalar mid = Scalar(0.5) * (lo + hi);
        (thetaDDerivative(mid) > Scalar(0) ? lo : hi) = mid;
      }
      theta_limit_ = lo;
      break;
    }
    prev = t;
  }
}

template <typename Scalar>
bool KannalaBrandtCamera<Scalar>::projectModel(const Vec3<Scalar>& ray, Vec2<Scalar>* px,
                                               Mat23<Scalar>* J_px_ray, JacobianParams* J_px_params) const {
  using std::atan2;
  using std::hypot;
  const Scalar x = ray.x(), y = ray.y(), z = ray.z();
  const Scalar r = hypot(x, y);
  const Scalar len = hypot(r, z);
  if (!(len > Scalar(0)) || !std::isfinite(len)) return false;
  const Scalar theta = atan2(r, z);
  if (theta > theta_limit_) return false;
  const Scalar fx = p_(0), fy = p_(1);
  if (r <= std::numeric_limits<Scalar>::epsilon() * len) {
    // On the axis: theta_d / r -> 1 / z.
    *px << p_(2), p_(3);
    if (J_px_ray) *J_px_ray << fx / z, 0, 0, 0, fy / z, 0;
    if (J_px_params) {
      J_px_params->setZero();
      J_px_params->col(2) << 1, 0;
      J_px_params->col(3) << 0, 1;
    }
    return true;
  }
  const Scalar td = thetaD(theta);
  const Vec2<Scalar> dir(x / r, y / r);
  const Vec2<Scalar> m = dir * td;  // normalized, distorted
  *px << fx * m.x() + p_(2), fy * m.y() + p_(3);
  if (J_px_ray) {
    const Scalar l2 = r * r + z * z;
    const Scalar dtd = thetaDDerivative(theta);
    // theta = atan2(r, z): dtheta/dr = z / l2, dtheta/dz = -r / l2
    const Scalar dtd_dr = dtd * z / l2;
    const Scalar dtd_dz = -dtd * r / l2;
    const Scalar r3 = r * r * r;
    Eigen::Matrix<Scalar, 2, 3> J_m;
    J_m(0, 0) = dir.x() * dtd_dr * dir.x() + td * y * y / r3;
    J_m(0, 1) = dir.x() * dtd_dr * dir.y() - td * x * y / r3;
    J_m(1, 0) = dir.y() * dtd_dr * dir.x() - td * x * y / r3;
    J_m(1, 1) = dir.y() * dtd_dr * dir.y() + td * x * x / r3;
    J_m(0, 2) = dir.x() * dtd_dz;
    J_m(1, 2) = dir.y() * dtd_dz;
    *J_px_ray = Eigen::DiagonalMatrix<Scalar, 2>(fx, fy) * J_m;
  }
  if (J_px_params) {
    J_px_params->setZero();
    J_px_params->col(0) << m.x(), 0;
    J_px_params->col(1) << 0, m.y();
    J_px_params->col(2) << 1, 0;
    J_px_params->col(3) << 0, 1;
    Scalar tp = theta * theta * theta;  // d theta_d / d k_i = theta^(2i+1)
    for (int i = 0; i < 4; ++i) {
      J_px_params->col(4 + i) << fx * dir.x() * tp, fy * dir.y() * tp;
      tp *= theta * theta;
    }
  }
  return true;
}

template <typename Scalar>
bool KannalaBrandtCamera<Scalar>::unprojectModel(const Vec2<Scalar>& px, Vec3<Scalar>* bearing) const {
  using std::abs;
  using std::cos;
  using std::hypot;
  using std::sin;
  const Scalar mx = (px.x() - p_(2)) / p_(0), my = (px.y() - p_(3)) / p_(1);
  const Scalar td = hypot(mx, my);
  if (!(td <= thetaD(theta_limit_))) return false;
  if (td == Scalar(0)) {
    *bearing << 0, 0, 1;
    return true;
  }
  // theta_d(theta) is increasing on [0, theta_limit]: safeguarded Newton.
  Scalar lo = 0, hi = theta_limit_, t = td < theta_limit_ ? td : Scalar(0.5) * theta_limit_;
  for (int it = 0; it < 200; ++it) {
    const Scalar f = thetaD(t) - td;
    (f < Scalar(0) ? lo : hi) = t;
    Scalar next = t - f / thetaDDerivative(t);
    if (!(next > lo && next < hi)) next = Scalar(0.5) * (lo + hi);
    const bool done = abs(next - t) <= solverTolerance<Scalar>() || hi - lo <= solverTolerance<Scalar>();
    t = next;
    if (done) break;
  }
  const Scalar s = sin(t) / td;
  *bearing = Vec3<Scalar>(s * mx, s * my, cos(t)).normalized();
  return true;
}

template class KannalaBrandtCamera<double>;
template class KannalaBrandtCamera<float>;

}  // namespace palsim::camera
