// Enhanced unified camera model, EUCM (Khomutenko, Garcia, Martinet 2016). Same as Basalt "eucm"
// and Kalibr "eucm".
//
// Projection of a ray (x, y, z):
//   d = sqrt(beta (x^2 + y^2) + z^2),  D = alpha d + (1 - alpha) z
//   u = fx x / D + cx,  v = fy y / D + cy
// Lift: m = ((u - cx) / fx, (v - cy) / fy), r2 = |m|^2,
//   mz = (1 - beta alpha^2 r2) / (alpha sqrt(1 - (2 alpha - 1) beta r2) + 1 - alpha),
//   ray = (mx, my, mz),  with r2 <= 1 / (beta (2 alpha - 1)) when alpha > 0.5.
// Model domain: D > 0 and, for alpha > 0.5, z > -(1 - alpha) sqrt(beta / (2 alpha - 1)) |(x, y)|
// (the rays whose lift stays on the sheet above; at equality r2 reaches its bound).
//
// Parameter order: [fx, fy, cx, cy, alpha, beta] (Kalibr's intrinsics: [alpha, beta, fu, fv, pu, pv]).
#pragma once

#include "sim/camera/camera_base.h"

namespace palsim::camera {

template <typename Scalar>
class EucmCamera : public FixedParamCamera<EucmCamera<Scalar>, Scalar, 6> {
  using Base = FixedParamCamera<EucmCamera<Scalar>, Scalar, 6>;
  friend Base;

 public:
  static constexpr int kNumParams = 6;
  static constexpr const char* kName = "eucm";
  using typename Base::JacobianParams;
  using typename Base::ParamVector;

  EucmCamera() = default;
  EucmCamera(int width, int height, const ParamVector& p);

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
  Scalar theta_limit_ = 0;
};

extern template class EucmCamera<double>;
extern template class EucmCamera<float>;

}  // namespace palsim::camera
