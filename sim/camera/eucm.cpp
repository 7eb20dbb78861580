#include "sim/camera/eucm.h"

#include <cmath>

namespace palsim::camera {

template <typename Scalar>
EucmCamera<Scalar>::EucmCamera(int width, int height, const ParamVector& p) : Base(width, height, p) {
  this->finishConstruction();
}

template <typename Scalar>
void EucmCamera<Scalar>::updateDerived() {
  using std::atan2;
  using std::sqrt;
  const Scalar alpha = p_(4), beta = p_(5);
  if (alpha > Scalar(0.5)) {
    // cot(theta) > -(1 - alpha) sqrt(beta / (2 alpha - 1))
    const Scalar c = (Scalar(1) - alpha) * sqrt(beta / (Scalar(2) * alpha - Scalar(1)));
    theta_limit_ = atan2(Scalar(1), -c);
  } else {
    // D > 0: alpha sqrt(beta sin^2 + cos^2) + (1 - alpha) cos > 0. For cos < 0 this is
    // alpha^2 beta sin^2 > ((1 - alpha)^2 - alpha^2) cos^2, i.e. cot^2 < alpha^2 beta / (1 - 2 alpha).
    const Scalar denom = Scalar(1) - Scalar(2) * alpha;
    theta_limit_ = denom > Scalar(0) ? atan2(Scalar(1), -sqrt(alpha * alpha * beta / denom)) : Scalar(M_PI);
  }
}

template <typename Scalar>
bool EucmCamera<Scalar>::inDomain(const Vec3<Scalar>& ray) const {
  const Scalar len = ray.norm();
  return len > Scalar(0) && std::isfinite(len) && thetaOfRay(ray) < theta_limit_;
}

template <typename Scalar>
bool EucmCamera<Scalar>::projectModel(const Vec3<Scalar>& ray, Vec2<Scalar>* px, Mat23<Scalar>* J_px_ray,
                                      JacobianParams* J_px_params) const {
  using std::sqrt;
  if (!inDomain(ray)) return false;
  const Scalar fx = p_(0), fy = p_(1), alpha = p_(4), beta = p_(5);
  const Scalar x = ray.x(), y = ray.y(), z = ray.z();
  const Scalar r2 = x * x + y * y;
  const Scalar d = sqrt(beta * r2 + z * z);
  const Scalar D = alpha * d + (Scalar(1) - alpha) * z;
  if (!(D > Scalar(0))) return false;
  *px << fx * x / D + p_(2), fy * y / D + p_(3);
  if (J_px_ray) {
    Eigen::Matrix<Scalar, 1, 3> dD;
    dD << alpha * beta * x / d, alpha * beta * y / d, alpha * z / d + (Scalar(1) - alpha);
    Eigen::Matrix<Scalar, 2, 3> J;
    J << Scalar(1) / D, 0, 0, 0, Scalar(1) / D, 0;
    J.row(0) -= x / (D * D) * dD;
    J.row(1) -= y / (D * D) * dD;
    *J_px_ray = Eigen::DiagonalMatrix<Scalar, 2>(fx, fy) * J;
  }
  if (J_px_params) {
    J_px_params->setZero();
    J_px_params->col(0) << x / D, 0;
    J_px_params->col(1) << 0, y / D;
    J_px_params->col(2) << 1, 0;
    J_px_params->col(3) << 0, 1;
    const Scalar dD_dalpha = d - z;
    const Scalar dD_dbeta = alpha * r2 / (Scalar(2) * d);
    J_px_params->col(4) << -fx * x / (D * D) * dD_dalpha, -fy * y / (D * D) * dD_dalpha;
    J_px_params->col(5) << -fx * x / (D * D) * dD_dbeta, -fy * y / (D * D) * dD_dbeta;
  }
  return true;
}

template <typename Scalar>
bool EucmCamera<Scalar>::unprojectModel(const Vec2<Scalar>& px, Vec3<Scalar>* bearing) const {
  using std::sqrt;
  const Scalar alpha = p_(4), beta = p_(5);
  const Scalar mx = (px.x() - p_(2)) / p_(0), my = (px.y() - p_(3)) / p_(1);
  const Scalar r2 = mx * mx + my * my;
  const Scalar s = Scalar(1) - (Scalar(2) * alpha - Scalar(1)) * beta * r2;
  if (!(s >= Scalar(0))) return false;
  const Scalar mz = (Scalar(1) - beta * alpha * alpha * r2) / (alpha * sqrt(s) + Scalar(1) - alpha);
  const Vec3<Scalar> ray(mx, my, mz);
  if (!inDomain(ray)) return false;
  *bearing = ray.normalized();
  return true;
}

template class EucmCamera<double>;
template class EucmCamera<float>;

}  // namespace palsim::camera
