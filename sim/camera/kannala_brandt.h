// Kannala-Brandt generic model in its equidistant form (Kannala & Brandt 2006). Same as OpenCV
// cv::fisheye, Kalibr "pinhole + equidistant", camodocal/VINS "KANNALA_BRANDT" and Basalt "kb4".
//
// Projection of a ray (x, y, z): theta = atan2(r, z), r = |(x, y)|,
//   theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)
//   u = fx theta_d x / r + cx,  v = fy theta_d y / r + cy
// theta is the true angle from the axis, so rays past 90 deg (z < 0) project as well. Model
// domain: theta up to the first maximum of theta_d(theta) (where it stops being one-to-one), at
// most pi. Lift: theta from theta_d by safeguarded Newton, ray = (sin theta x_n, sin theta y_n,
// cos theta) with (x_n, y_n) the unit direction of ((u - cx) / fx, (v - cy) / fy).
//
// Parameter order: [fx, fy, cx, cy, k1, k2, k3, k4] (Basalt's order). camodocal names them
// mu mv u0 v0 k2 k3 k4 k5.
#pragma once

#include "sim/camera/camera_base.h"

namespace palsim::camera {

template <typename Scalar>
class KannalaBrandtCamera : public FixedParamCamera<KannalaBrandtCamera<Scalar>, Scalar, 8> {
  using Base = FixedParamCamera<KannalaBrandtCamera<Scalar>, Scalar, 8>;
  friend Base;

 public:
  static constexpr int kNumParams = 8;
  static constexpr const char* kName = "kannala_brandt";
  using typename Base::JacobianParams;
  using typename Base::ParamVector;

  KannalaBrandtCamera() = default;
  KannalaBrandtCamera(int width, int height, const ParamVector& p);

  using Base::params;
  using Base::setParams;

  bool projectModel(const Vec3<Scalar>& ray, Vec2<Scalar>* px, Mat23<Scalar>* J_px_ray,
                    JacobianParams* J_px_params) const;
  bool unprojectModel(const Vec2<Scalar>& px, Vec3<Scalar>* bearing) const;
  Scalar thetaLimitRad() const { return theta_limit_; }

 private:
  Scalar thetaD(Scalar theta) const;
  Scalar thetaDDerivative(Scalar theta) const;
  void updateDerived();

  using Base::p_;
  Scalar theta_limit_ = 0;
};

extern template class KannalaBrandtCamera<double>;
extern template class KannalaBrandtCamera<float>;

}  // namespace palsim::camera
