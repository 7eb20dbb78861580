#include "vio/geometry/bearing.h"

#include <Eigen/Geometry>
#include <cmath>

namespace palsim::vio {

namespace {
// Below this f.z the reflection about -z loses conditioning (1 + f.z -> 0); the one about +z is used.
// -0.9 is 154 deg from the axis: far outside any lens band, so the basis is smooth wherever
// features are observed.
constexpr double kSwitchZ = -0.9;
}  // namespace

Eigen::Matrix<double, 2, 3> tangentBasis(const Eigen::Vector3d& f_in) {
  const Eigen::Vector3d f = f_in.normalized();
  const double x = f.x(), y = f.y(), z = f.z();
  Eigen::Matrix<double, 2, 3> B;
  if (z >= kSwitchZ) {
    // H = I - 2 v vᵀ / vᵀv with v = f + e_z, vᵀv = 2 (1 + z): rows are H e_x and H e_y.
    const double k = 1.0 / (1.0 + z);
    B << 1.0 - k * x * x, -k * x * y, -x,  //
        -k * x * y, 1.0 - k * y * y, -y;
  } else {
    // v = f - e_z, vᵀv = 2 (1 - z); H e_z = f, so (H e_x, H e_y, f) is left-handed: swap the rows.
    const double k = 1.0 / (1.0 - z);
    B << -k * x * y, 1.0 - k * y * y, y,  //
        1.0 - k * x * x, -k * x * y, x;
  }
  return B;
}

double angleRad(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

double parallaxRad(const Eigen::Vector3d& f_i, const Eigen::Vector3d& f_j, const Eigen::Matrix3d& R_j_i) {
  return angleRad(f_j, R_j_i * f_i);
}

}  // namespace palsim::vio
