#include "sim/camera/pinhole_radtan.h"

#include <cmath>

namespace palsim::camera {

template <typename Scalar>
PinholeRadtanCamera<Scalar>::PinholeRadtanCamera(int width, int height, const ParamVector& p)
    : Base(width, height, p) {
  this->finishConstruction();
}

template <typename Scalar>
void PinholeRadtanCamera<Scalar>::updateDerived() {
  using std::atan;
  r_max_ = radtan().maxRadius();
  // Strictly below 90 deg: the pinhole has no image of the plane z = 0.
  theta_limit_ = std::isfinite(r_max_) ? atan(r_max_) : Scalar(M_PI / 2) * (Scalar(1) - solverTolerance<Scalar>());
}

template <typename Scalar>
bool PinholeRadtanCamera<Scalar>::projectModel(const Vec3<Scalar>& ray, Vec2<Scalar>* px,
                                               Mat23<Scalar>* J_px_ray, JacobianParams* J_px_params) const {
  const Scalar z = ray.z();
  if (!(z > Scalar(0)) || !ray.allFinite()) return false;
  const Vec2<Scalar> m(ray.x() / z, ray.y() / z);
  if (!(m.norm() <= r_max_)) return false;
  Vec2<Scalar> md;
  Eigen::Matrix<Scalar, 2, 2> J_md_m;
  Eigen::Matrix<Scalar, 2, 4> J_md_k;
  radtan().distort(m, &md, &J_md_m, &J_md_k);
  const Scalar fx = p_(0), fy = p_(1);
  *px << fx * md.x() + p_(2), fy * md.y() + p_(3);
  const Eigen::DiagonalMatrix<Scalar, 2> F(fx, fy);
  if (J_px_ray) {
    Eigen::Matrix<Scalar, 2, 3> J_m;
    J_m << Scalar(1) / z, 0, -m.x() / z, 0, Scalar(1) / z, -m.y() / z;
    *J_px_ray = F * J_md_m * J_m;
  }
  if (J_px_params) {
    J_px_params->setZero();
    J_px_params->col(0) << md.x(), 0;
    J_px_params->col(1) << 0, md.y();
    J_px_params->col(2) << 1, 0;
    J_px_params->col(3) << 0, 1;
    J_px_params->template rightCols<4>() = F * J_md_k;
  }
  return true;
}

template <typename Scalar>
bool PinholeRadtanCamera<Scalar>::unprojectModel(const Vec2<Scalar>& px, Vec3<Scalar>* bearing) const {
  const Vec2<Scalar> md((px.x() - p_(2)) / p_(0), (px.y() - p_(3)) / p_(1));
  Vec2<Scalar> m;
  if (!radtan().undistort(md, &m)) return false;
  *bearing = Vec3<Scalar>(m.x(), m.y(), Scalar(1)).normalized();
  return true;
}

template class PinholeRadtanCamera<double>;
template class PinholeRadtanCamera<float>;

}  // namespace palsim::camera
