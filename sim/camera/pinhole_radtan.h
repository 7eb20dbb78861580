// Pinhole camera with radial-tangential distortion (OpenCV cv::projectPoints with k1 k2 p1 p2,
// Kalibr "pinhole + radtan", camodocal/VINS "PINHOLE").
//
// Projection: m = (x / z, y / z), md = radtan(m), u = fx md.x + cx, v = fy md.y + cy.
// Model domain: z > 0 and |m| below the radtan fold radius (see radtan.h). A ray with z <= 0 has no
// pixel in this model: project() says so (returns false, pixel NaN) instead of mirroring it.
//
// Parameter order: [fx, fy, cx, cy, k1, k2, p1, p2].
#pragma once

#include "sim/camera/camera_base.h"
#include "sim/camera/radtan.h"

namespace palsim::camera {

template <typename Scalar>
class PinholeRadtanCamera : public FixedParamCamera<PinholeRadtanCamera<Scalar>, Scalar, 8> {
  using Base = FixedParamCamera<PinholeRadtanCamera<Scalar>, Scalar, 8>;
  friend Base;

 public:
  static constexpr int kNumParams = 8;
  static constexpr const char* kName = "pinhole";
  using typename Base::JacobianParams;
  using typename Base::ParamVector;

  PinholeRadtanCamera() = default;
  PinholeRadtanCamera(int width, int height, const ParamVector& p);

  using Base::params;
  using Base::setParams;

  bool projectModel(const Vec3<Scalar>& ray, Vec2<Scalar>* px, Mat23<Scalar>* J_px_ray,
                    JacobianParams* J_px_params) const;
  bool unprojectModel(const Vec2<Scalar>& px, Vec3<Scalar>* bearing) const;
  Scalar thetaLimitRad() const { return theta_limit_; }

 private:
  RadTan<Scalar> radtan() const { return {p_(4), p_(5), p_(6), p_(7)}; }
  void updateDerived();

  using Base::p_;
  Scalar r_max_ = 0, theta_limit_ = 0;
};

extern template class PinholeRadtanCamera<double>;
extern template class PinholeRadtanCamera<float>;

}  // namespace palsim::camera
