// Double sphere model (Usenko, Demmel, Cremers 2018). Same as Basalt "ds" and Kalibr "ds".
//
// Projection of a ray (x, y, z):
//   d1 = |(x, y, z)|,  zeta = xi d1 + z,  d2 = |(x, y, zeta)|
//   D = alpha d2 + (1 - alpha) zeta,  u = fx x / D + cx,  v = fy y / D + cy
// Model domain (paper eq. 43): z > -w2 d1 with
//   w1 = alpha / (1 - alpha) if alpha <= 0.5, else (1 - alpha) / alpha
//   w2 = (w1 + xi) / sqrt(2 w1 xi + xi^2 + 1)
// Lift (paper eq. 47-50): m = ((u - cx) / fx, (v - cy) / fy), r2 = |m|^2 (r2 <= 1 / (2 alpha - 1)
// if alpha > 0.5), mz = (1 - alpha^2 r2) / (alpha sqrt(1 - (2 alpha - 1) r2) + 1 - alpha),
//   ray = (mz xi + sqrt(mz^2 + (1 - xi^2) r2)) / (mz^2 + r2) (mx, my, mz) - (0, 0, xi).
//
// Parameter order: [fx, fy, cx, cy, xi, alpha] (Basalt's and Kalibr's intrinsics order is
// [xi, alpha, fu, fv, pu, pv]; sim/io converts).
#pragma once

#include "sim/camera/camera_base.h"

namespace palsim::camera {

template <typename Scalar>
class DoubleSphereCamera : public FixedParamCamera<DoubleSphereCamera<Scalar>, Scalar, 6> {
  using Base = FixedParamCamera<DoubleSphereCamera<Scalar>, Scalar, 6>;
  friend Base;

 public:
  static constexpr int kNumParams = 6;
  static constexpr const char* kName = "double_sphere";
  using typename Base::JacobianParams;
  using typename Base::ParamVector;

  DoubleSphereCamera() = default;
  DoubleSphereCamera(int width, int height, const ParamVector& p);

  using Base::params;
  using Base::setParams;

  bool projectModel(const Vec3<Scalar>& ray, Vec2<Scalar>* px, Mat23<Scalar>* J_px_ray,
                    JacobianParams* J_px_params) const;
  bool unprojectModel(const Vec2<Scalar>& px, Vec3<Scalar>* bearing) const;
  Scalar thetaLimitRad() const { return theta_limit_; }

 private:
  bool inDomain(const Vec3<Scalar>& ray) const;
  void updateDerived();

  using Base::p_;
  Scalar w2_ = 0, theta_limit_ = 0;
};

extern template class DoubleSphereCamera<double>;
extern template class DoubleSphereCamera<float>;

}  // namespace palsim::camera
