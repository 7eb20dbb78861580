// Scaramuzza / OCamCalib omnidirectional polynomial model in the camodocal (VINS-Mono, LF-VIO)
// convention. This is the model of the LF-VIO paper's panoramic annular lens.
//
// Lift (pixel -> ray), closed form:
//   [x; y] = A^-1 [u - cx; v - cy],   A = [[c, d], [e, 1]]      (sensor coordinates)
//   rho = |(x, y)|,  ray = (x, y, -f(rho)),  f(rho) = a0 + a1 rho + ... + aN rho^N,  a0 < 0
// so +z is the ray through the centre (cx, cy) and rays with -f(rho) < 0 are on the negative plane.
//
// Projection (ray -> pixel) is exact to the polynomial: rho solves
//   h(rho) = n f(rho) + z rho = 0,   n = |(x, y)|,
// by safeguarded Newton on [0, rho_max], seeded by the inverse polynomial (theta -> rho, with
// theta = atan2(-z, n) the elevation as in camodocal) when one is given. rho_max is where the
// angle from the axis, atan2(rho, -f(rho)), stops increasing (first root of rho f'(rho) - f(rho)),
// capped at twice the image diagonal. The inverse polynomial is only a seed: it never limits the
// accuracy, and inverseFit() fits one when a calibration has none (needed by other tools).
//
// Parameter order (kNumParams = Dynamic): [c, d, e, cx, cy, a0, a1, ..., aN].
// See sim/io/calibration_io.h for the OCamCalib calib_results.txt convention (row/col swap, and the
// exact re-scaling of the affine terms).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "sim/camera/camera_base.h"

namespace palsim::camera {

template <typename Scalar>
class ScaramuzzaCamera : public CameraBase<ScaramuzzaCamera<Scalar>, Scalar, Eigen::Dynamic> {
  using Base = CameraBase<ScaramuzzaCamera<Scalar>, Scalar, Eigen::Dynamic>;

 public:
  static constexpr int kNumParams = Eigen::Dynamic;
  static constexpr const char* kName = "scaramuzza";
  using typename Base::JacobianParams;
  using typename Base::ParamVector;
  using VecX = Eigen::Matrix<Scalar, Eigen::Dynamic, 1>;

  ScaramuzzaCamera() = default;
  /// poly: a0..aN (a0 < 0). inv_poly: theta -> rho seed, may be empty (then one is fitted).
  /// The band is set to the whole model domain.
  ScaramuzzaCamera(int width, int height, const VecX& poly, const VecX& inv_poly, Scalar c, Scalar d,
                   Scalar e, Scalar cx, Scalar cy);

  ParamVector params() const;
  /// Sets [c, d, e, cx, cy, a0..aN]; keeps the inverse polynomial as a seed.
  void setParams(const ParamVector& p);
  int numParams() const { return 5 + static_cast<int>(poly_.size()); }

  const VecX& poly() const { return poly_; }
  const VecX& invPoly() const { return inv_poly_; }
  void setInvPoly(const VecX& inv_poly) { inv_poly_ = inv_poly; }
  Scalar c() const { return c_; }
  Scalar d() const { return d_; }
  Scalar e() const { return e_; }
  Scalar cx() const { return cx_; }
  Scalar cy() const { return cy_; }

  /// Fits an inverse polynomial (elevation theta = atan2(-z, n) -> rho) of the given degree over the
  /// part of the model domain that the image shows; returns it with its max error in sensor px.
  VecX inverseFit(int degree, Scalar* max_error_px = nullptr) const;

  bool projectModel(const Vec3<Scalar>& ray, Vec2<Scalar>* px, Mat23<Scalar>* J_px_ray,
                    JacobianParams* J_px_params) const;
  bool unprojectModel(const Vec2<Scalar>& px, Vec3<Scalar>* bearing) const;
  Scalar thetaLimitRad() const { return theta_limit_; }
  /// Sensor radius where the model domain ends.
  Scalar rhoMax() const { return rho_max_; }

 private:
  void updateDerived();
  Scalar poly(Scalar rho) const;
  Scalar polyDerivative(Scalar rho) const;

  VecX poly_, inv_poly_;
  Scalar c_ = 1, d_ = 0, e_ = 0, cx_ = 0, cy_ = 0;
  Scalar rho_max_ = 0, theta_limit_ = 0;
};

extern template class ScaramuzzaCamera<double>;
extern template class ScaramuzzaCamera<float>;

}  // namespace palsim::camera
