// The one contract every lens model of palsim follows (see sim/camera/README.md).
//
// Conventions, for every model:
//  - Camera frame: +z is the optical axis, x along image columns, y along image rows.
//  - A ray is any non-zero 3-vector in the camera frame; only its direction matters. Its angle from
//    the optical axis is theta = atan2(|(x, y)|, z) in [0, pi]; rays with z < 0 (theta > 90 deg) lie
//    on the "negative plane" and are handled wherever the model's math allows it.
//  - Pixels follow OpenCV: (0, 0) is the centre of the top-left pixel, u along columns, v along rows.
//    The image covers u in [-0.5, width - 0.5), v in [-0.5, height - 0.5).
//  - Valid region = rays the model can project one-to-one ("model domain") AND whose theta lies in
//    the valid band [theta_min, theta_max] AND whose pixel falls inside the image.
//
// project() returns true iff the ray lands in the valid region. It writes the pixel whenever the
// ray is in the model domain (so tools can report pixels outside the band or the image) and NaN
// otherwise: a ray the math cannot project never yields a made-up pixel.
// unproject() returns true iff the pixel is in the valid region; it writes the unit bearing
// whenever the pixel lifts inside the model domain, NaN otherwise.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <limits>

namespace palsim::camera {

template <typename Scalar>
using Vec2 = Eigen::Matrix<Scalar, 2, 1>;
template <typename Scalar>
using Vec3 = Eigen::Matrix<Scalar, 3, 1>;
template <typename Scalar>
using Mat23 = Eigen::Matrix<Scalar, 2, 3>;

/// Angle of a ray from the optical axis, in [0, pi]. Works for any non-zero ray length.
template <typename Scalar>
Scalar thetaOfRay(const Vec3<Scalar>& ray) {
  using std::atan2;
  using std::hypot;
  return atan2(hypot(ray.x(), ray.y()), ray.z());
}

/// Width/height of the image and the valid angular band. Shared state of every model.
template <typename Scalar>
struct CameraGeometry {
  int width = 0;
  int height = 0;
  Scalar theta_min_rad = 0;  ///< inner edge of the valid band (angle from the optical axis)
  Scalar theta_max_rad = 0;  ///< outer edge of the valid band

  bool inImage(const Vec2<Scalar>& px) const {
    return px.x() >= Scalar(-0.5) && px.y() >= Scalar(-0.5) && px.x() < Scalar(width) - Scalar(0.5) &&
           px.y() < Scalar(height) - Scalar(0.5);
  }
  bool inBand(Scalar theta_rad) const { return theta_rad >= theta_min_rad && theta_rad <= theta_max_rad; }
};

/// CRTP base: implements the validity logic of the contract on top of the model's math.
///
/// A model `M` provides
///   static constexpr int kNumParams;                        // Eigen::Dynamic if variable
///   bool projectModel(ray, px*, J_px_ray*, J_px_params*) const;   // math only, model domain
///   bool unprojectModel(px, bearing*) const;                      // math only, model domain
///   Scalar thetaLimitRad() const;   // largest theta of the model domain (<= pi)
///   ParamVector params() const; void setParams(const ParamVector&);
template <typename Derived, typename Scalar, int NumParams>
class CameraBase {
 public:
  using ParamVector = Eigen::Matrix<Scalar, NumParams, 1>;
  using JacobianParams = Eigen::Matrix<Scalar, 2, NumParams>;

  int width() const { return geometry_.width; }
  int height() const { return geometry_.height; }
  const CameraGeometry<Scalar>& geometry() const { return geometry_; }
  Scalar thetaMinRad() const { return geometry_.theta_min_rad; }
  Scalar thetaMaxRad() const { return geometry_.theta_max_rad; }

  /// Sets the image size. The band is left as it is.
  void setImageSize(int width, int height) {
    geometry_.width = width;
    geometry_.height = height;
  }
  /// Sets the valid band; theta_max is clipped to the model domain.
  void setBand(Scalar theta_min_rad, Scalar theta_max_rad) {
    using std::min;
    geometry_.theta_min_rad = theta_min_rad;
    geometry_.theta_max_rad = min(theta_max_rad, derived().thetaLimitRad());
  }
  /// Band = the whole model domain.
  void resetBand() { setBand(Scalar(0), derived().thetaLimitRad()); }

  /// ray: any non-zero vector in the camera frame. px: pixel (OpenCV convention).
  /// J_px_ray: 2x3 d(px)/d(ray) at the given ray (not normalized). J_px_params: 2xN d(px)/d(params).
  /// Returns true iff the ray lands in the valid region (see top of file).
  bool project(const Vec3<Scalar>& ray, Vec2<Scalar>* px, Mat23<Scalar>* J_px_ray = nullptr,
               JacobianParams* J_px_params = nullptr) const {
    if (!derived().projectModel(ray, px, J_px_ray, J_px_params)) {
      px->setConstant(std::numeric_limits<Scalar>::quiet_NaN());
      return false;
    }
    return geometry_.inBand(thetaOfRay(ray)) && geometry_.inImage(*px);
  }

  /// px: pixel. bearing: unit vector in the camera frame, may have z < 0.
  /// Returns true iff the pixel lies in the valid region (see top of file).
  bool unproject(const Vec2<Scalar>& px, Vec3<Scalar>* bearing) const {
    if (!derived().unprojectModel(px, bearing)) {
      bearing->setConstant(std::numeric_limits<Scalar>::quiet_NaN());
      return false;
    }
    return geometry_.inImage(px) && geometry_.inBand(thetaOfRay(*bearing));
  }

 protected:
  CameraGeometry<Scalar> geometry_;

 private:
  const Derived& derived() const { return static_cast<const Derived&>(*this); }
};

/// CRTP base of the models with a fixed parameter vector: owns the parameters and keeps the band when
/// they change. The model provides `void updateDerived()` (recomputes what depends on the
/// parameters, e.g. the model domain) and befriends this base.
template <typename Derived, typename Scalar, int NumParams>
class FixedParamCamera : public CameraBase<Derived, Scalar, NumParams> {
 public:
  using ParamVector = Eigen::Matrix<Scalar, NumParams, 1>;

  ParamVector params() const { return p_; }
  /// Sets the parameters; the band stays as it was (clipped to the new model domain).
  void setParams(const ParamVector& p) {
    const Scalar tmin = this->thetaMinRad(), tmax = this->thetaMaxRad();
    p_ = p;
    static_cast<Derived&>(*this).updateDerived();
    this->setBand(tmin, tmax);
  }

 protected:
  FixedParamCamera() = default;
  /// The band is set to the whole model domain.
  FixedParamCamera(int width, int height, const ParamVector& p) : p_(p) {
    this->setImageSize(width, height);
  }
  /// Called by the model's constructor once its own members exist.
  void finishConstruction() {
    static_cast<Derived&>(*this).updateDerived();
    this->resetBand();
  }

  ParamVector p_ = ParamVector::Zero();
};

/// Tolerance for iterative solvers: a few ulps above the scalar's epsilon.
template <typename Scalar>
constexpr Scalar solverTolerance() {
  return Scalar(16) * std::numeric_limits<Scalar>::epsilon();
}

}  // namespace palsim::camera
