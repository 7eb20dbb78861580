// A camera of any supported model, chosen at run time (from a calibration file). This is the
// "variant at the edges": visit it once per image or batch and call the concrete model's templated
// math inside, never dispatch per pixel on a hot path.
#pragma once

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include "sim/camera/double_sphere.h"
#include "sim/camera/eucm.h"
#include "sim/camera/kannala_brandt.h"
#include "sim/camera/mei.h"
#include "sim/camera/pinhole_radtan.h"
#include "sim/camera/scaramuzza.h"

namespace palsim::camera {

using CameraModel = std::variant<ScaramuzzaCamera<double>, MeiCamera<double>, KannalaBrandtCamera<double>,
                                 DoubleSphereCamera<double>, EucmCamera<double>, PinholeRadtanCamera<double>>;

/// 8-bit single-channel image, row-major (row = v, column = u).
struct MaskImage {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> data;  ///< 255 = valid pixel, 0 = outside the valid region
  std::uint8_t at(int u, int v) const { return data[static_cast<size_t>(v) * width + u]; }
};

class Camera {
 public:
  Camera() = default;
  template <typename M>
  explicit Camera(M model) : model_(std::move(model)) {}

  const CameraModel& model() const { return model_; }
  CameraModel& model() { return model_; }

  /// Model name: scaramuzza, mei, kannala_brandt, double_sphere, eucm, pinhole.
  std::string modelName() const;
  /// Parameter names in the model's parameter order.
  std::vector<std::string> paramNames() const;
  std::vector<double> params() const;

  int width() const;
  int height() const;
  double thetaMinRad() const;
  double thetaMaxRad() const;
  /// Largest angle from the axis the model's math can represent.
  double thetaLimitRad() const;
  void setBand(double theta_min_rad, double theta_max_rad);

  /// See camera_base.h for the contract.
  bool project(const Eigen::Vector3d& ray, Eigen::Vector2d* px, Eigen::Matrix<double, 2, 3>* J_px_ray = nullptr) const;
  bool unproject(const Eigen::Vector2d& px, Eigen::Vector3d* bearing) const;

  /// Valid-region mask: a pixel is valid iff its centre unprojects into the valid region.
  MaskImage mask() const;

 private:
  CameraModel model_;
};

}  // namespace palsim::camera
