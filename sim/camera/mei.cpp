#include "sim/camera/mei.h"

#include <algorithm>
#include <cmath>

namespace palsim::camera {

template <typename Scalar>
MeiCamera<Scalar>::MeiCamera(int width, int height, const ParamVector& p) : Base(width, height, p) {
  this->finishConstruction();
}

template <typename Scalar>
void MeiCamera<Scalar>::updateDerived() {
  using std::acos;
  using std::cos;
  using std::sin;
  const Scalar xi = p_(0);
  w_ = xi <= Scalar(1) ? xi : Scalar(1) / xi;
  r_max_ = radtan().maxRadius();
  // theta limit: the one-to-one condition cos(theta) > -w, and the normalized radius
  // sin(theta) / (cos(theta) + xi) (increasing in theta inside the domain) below r_max.
  Scalar limit = acos(-w_);
  if (std::isfinite(r_max_)) {
    auto radius = [&](Scalar t) { return sin(t) / (cos(t) + xi); };
    if (radius(limit * (Scalar(1) - solverTolerance<Scalar>())) > r_max_) {
      Scalar lo = 0, hi = limit;
      for (int it = 0; it < 200 && hi - lo > solverTolerance<Scalar>(); ++it) {
        const Scalar mid = Scalar(0.5) * (lo + hi);
        (radius(mid) < r_max_ ? lo : hi) = mid;
      }
      limit = lo;
    }
  }
  theta_limit_ = limit;
}

template <typename Scalar>
bool MeiCamera<Scalar>::inDomain(const Vec3<Scalar>& ray) const {
  const Scalar d = ray.norm();
  return d > Scalar(0) && std::isfinite(d) && ray.z() > -w_ * d && thetaOfRay(ray) <= theta_limit_;
}

template <typename Scalar>
bool MeiCamera<Scalar>::projectModel(const Vec3<Scalar>& ray, Vec2<Scalar>* px, Mat23<Scalar>* J_px_ray,
                                     JacobianParams* J_px_params) const {
  if (!inDomain(ray)) return false;
  const Scalar xi = p_(0);
  const Scalar x = ray.x(), y = ray.y(), z = ray.z();
  const Scalar d = ray.norm();
  const Scalar zs = z + xi * d;
  const Vec2<Scalar> m(x / zs, y / zs);
  Vec2<Scalar> md;
  Eigen::Matrix<Scalar, 2, 2> J_md_m;
  Eigen::Matrix<Scalar, 2, 4> J_md_k;
  radtan().distort(m, &md, &J_md_m, &J_md_k);
  *px << p_(5) * md.x() + p_(7), p_(6) * md.y() + p_(8);
  const Eigen::DiagonalMatrix<Scalar, 2> G(p_(5), p_(6));
  if (J_px_ray) {
    // m = (x, y) / zs, zs = z + xi d, d(zs)/d(ray) = xi ray / d + (0, 0, 1)
    Eigen::Matrix<Scalar, 1, 3> dzs = ray.transpose() * (xi / d);
    dzs(2) += Scalar(1);
    Eigen::Matrix<Scalar, 2, 3> J_m;
    J_m << Scalar(1) / zs, 0, 0, 0, Scalar(1) / zs, 0;
    J_m -= m * dzs / zs;
    *J_px_ray = G * J_md_m * J_m;
  }
  if (J_px_params) {
    J_px_params->setZero();
    J_px_params->col(0) = G * J_md_m * (-m * d / zs);
    J_px_params->template middleCols<4>(1) = G * J_md_k;
    J_px_params->col(5) << md.x(), 0;
    J_px_params->col(6) << 0, md.y();
    J_px_params->col(7) << 1, 0;
    J_px_params->col(8) << 0, 1;
  }
  return true;
}

template <typename Scalar>
bool MeiCamera<Scalar>::unprojectModel(const Vec2<Scalar>& px, Vec3<Scalar>* bearing) const {
  using std::sqrt;
  const Scalar xi = p_(0);
  const Vec2<Scalar> md((px.x() - p_(7)) / p_(5), (px.y() - p_(8)) / p_(6));
  Vec2<Scalar> m;
  if (!radtan().undistort(md, &m)) return false;
  const Scalar r2 = m.squaredNorm();
  const Scalar disc = Scalar(1) + (Scalar(1) - xi * xi) * r2;
  if (!(disc >= Scalar(0))) return false;
  const Scalar k = (xi + sqrt(disc)) / (r2 + Scalar(1));
  const Vec3<Scalar> ray(k * m.x(), k * m.y(), k - xi);
  if (!inDomain(ray)) return false;  // the other sheet of the mirror (xi > 1): not this pixel's ray
  *bearing = ray.normalized();
  return true;
}

template class MeiCamera<double>;
template class MeiCamera<float>;

}  // namespace palsim::camera
