#include "sim/camera/double_sphere.h"

#include <cmath>

namespace palsim::camera {

template <typename Scalar>
DoubleSphereCamera<Scalar>::DoubleSphereCamera(int width, int height, const ParamVector& p)
    : Base(width, height, p) {
  this->finishConstruction();
}

template <typename Scalar>
void DoubleSphereCamera<Scalar>::updateDerived() {
  using std::acos;
  using std::sqrt;
  const Scalar xi = p_(4), alpha = p_(5);
  const Scalar w1 = alpha <= Scalar(0.5) ? alpha / (Scalar(1) - alpha) : (Scalar(1) - alpha) / alpha;
  w2_ = (w1 + xi) / sqrt(Scalar(2) * w1 * xi + xi * xi + Scalar(1));
  theta_limit_ = acos(-w2_);  // z / d1 = cos(theta) > -w2
}

template <typename Scalar>
bool DoubleSphereCamera<Scalar>::inDomain(const Vec3<Scalar>& ray) const {
  const Scalar d1 = ray.norm();
  return d1 > Scalar(0) && std::isfinite(d1) && ray.z() > -w2_ * d1;
}

template <typename Scalar>
bool DoubleSphereCamera<Scalar>::projectModel(const Vec3<Scalar>& ray, Vec2<Scalar>* px,
                                              Mat23<Scalar>* J_px_ray, JacobianParams* J_px_params) const {
  using std::sqrt;
  if (!inDomain(ray)) return false;
  const Scalar fx = p_(0), fy = p_(1), xi = p_(4), alpha = p_(5);
  const Scalar x = ray.x(), y = ray.y(), z = ray.z();
  const Scalar d1 = ray.norm();
  const Scalar zeta = xi * d1 + z;
  const Scalar d2 = sqrt(x * x + y * y + zeta * zeta);
  const Scalar D = alpha * d2 + (Scalar(1) - alpha) * zeta;
  if (!(D > Scalar(0))) return false;
  *px << fx * x / D + p_(2), fy * y / D + p_(3);
  if (J_px_ray) {
    const Eigen::Matrix<Scalar, 1, 3> dd1 = ray.transpose() / d1;
    Eigen::Matrix<Scalar, 1, 3> dzeta = xi * dd1;
    dzeta(2) += Scalar(1);
    Eigen::Matrix<Scalar, 1, 3> dd2 = zeta * dzeta;
    dd2(0) += x;
    dd2(1) += y;
    dd2 /= d2;
    const Eigen::Matrix<Scalar, 1, 3> dD = alpha * dd2 + (Scalar(1) - alpha) * dzeta;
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
    const Scalar dD_dxi = alpha * zeta * d1 / d2 + (Scalar(1) - alpha) * d1;
    const Scalar dD_dalpha = d2 - zeta;
    J_px_params->col(4) << -fx * x / (D * D) * dD_dxi, -fy * y / (D * D) * dD_dxi;
    J_px_params->col(5) << -fx * x / (D * D) * dD_dalpha, -fy * y / (D * D) * dD_dalpha;
  }
  return true;
}

template <typename Scalar>
bool DoubleSphereCamera<Scalar>::unprojectModel(const Vec2<Scalar>& px, Vec3<Scalar>* bearing) const {
  using std::sqrt;
  const Scalar xi = p_(4), alpha = p_(5);
  const Scalar mx = (px.x() - p_(2)) / p_(0), my = (px.y() - p_(3)) / p_(1);
  const Scalar r2 = mx * mx + my * my;
  const Scalar s = Scalar(1) - (Scalar(2) * alpha - Scalar(1)) * r2;
  if (!(s >= Scalar(0))) return false;
  const Scalar mz = (Scalar(1) - alpha * alpha * r2) / (alpha * sqrt(s) + Scalar(1) - alpha);
  const Scalar disc = mz * mz + (Scalar(1) - xi * xi) * r2;
  if (!(disc >= Scalar(0))) return false;
  const Scalar k = (mz * xi + sqrt(disc)) / (mz * mz + r2);
  const Vec3<Scalar> ray(k * mx, k * my, k * mz - xi);
  if (!inDomain(ray)) return false;
  *bearing = ray.normalized();
  return true;
}

template class DoubleSphereCamera<double>;
template class DoubleSphereCamera<float>;

}  // namespace palsim::camera
