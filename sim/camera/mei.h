// MEI unified omnidirectional model with radial-tangential distortion (Mei & Rives 2007).
// Same as OpenCV cv::omnidir (without skew), Kalibr "omni + radtan" and camodocal/VINS "MEI".
//
// Projection of a ray X (any length), d = |X|:
//   m = (x, y) / (z + xi d)                       point on the normalized plane
//   md = radtan(m)                                see radtan.h
//   u = gamma1 md.x + u0,  v = gamma2 md.y + v0
// Model domain: z > -w d with w = xi for xi <= 1 and w = 1/xi for xi > 1 (where the map is
// one-to-one; Usenko et al. 2018, eq. for UCM), and |m| below the radtan fold radius.
// Lift: m = radtan^-1(md), r2 = |m|^2,
//   k = (xi + sqrt(1 + (1 - xi^2) r2)) / (r2 + 1),  ray = (k mx, k my, k - xi).
// With xi > 0 the domain passes 90 deg: the negative plane is part of the image.
//
// Parameter order: [xi, k1, k2, p1, p2, gamma1, gamma2, u0, v0] (camodocal's order).
#pragma once

#include "sim/camera/camera_base.h"
#include "sim/camera/radtan.h"

namespace palsim::camera {

template <typename Scalar>
class MeiCamera : public FixedParamCamera<MeiCamera<Scalar>, Scalar, 9> {
  using Base = FixedParamCamera<MeiCamera<Scalar>, Scalar, 9>;
  friend Base;

 public:
  static constexpr int kNumParams = 9;
  static constexpr const char* kName = "mei";
  using typename Base::JacobianParams;
  using typename Base::ParamVector;

  MeiCamera() = default;
  /// params in the order above. The band is set to the whole model domain.
  MeiCamera(int width, int height, const ParamVector& p);

  using Base::params;
  using Base::setParams;

  bool projectModel(const Vec3<Scalar>& ray, Vec2<Scalar>* px, Mat23<Scalar>* J_px_ray,
                    JacobianParams* J_px_params) const;
  bool unprojectModel(const Vec2<Scalar>& px, Vec3<Scalar>* bearing) const;
  Scalar thetaLimitRad() const { return theta_limit_; }

 private:
  RadTan<Scalar> radtan() const { return {p_(1), p_(2), p_(3), p_(4)}; }
  bool inDomain(const Vec3<Scalar>& ray) const;
  void updateDerived();

  using Base::p_;
  Scalar w_ = 0, r_max_ = 0, theta_limit_ = 0;
};

extern template class MeiCamera<double>;
extern template class MeiCamera<float>;

}  // namespace palsim::camera
