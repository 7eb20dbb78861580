#include "sim/camera/camera.h"

namespace palsim::camera {

namespace {
template <class>
struct ParamNames;
template <>
struct ParamNames<ScaramuzzaCamera<double>> {
  static std::vector<std::string> get(const ScaramuzzaCamera<double>& m) {
    std::vector<std::string> n = {"c", "d", "e", "cx", "cy"};
    for (int i = 0; i < m.poly().size(); ++i) {
      std::string name = "a";  // (not "a" + to_string: GCC 12 -Wrestrict false positive)
      name += std::to_string(i);
      n.push_back(name);
    }
    return n;
  }
};
template <>
struct ParamNames<MeiCamera<double>> {
  static std::vector<std::string> get(const MeiCamera<double>&) {
    return {"xi", "k1", "k2", "p1", "p2", "gamma1", "gamma2", "u0", "v0"};
  }
};
template <>
struct ParamNames<KannalaBrandtCamera<double>> {
  static std::vector<std::string> get(const KannalaBrandtCamera<double>&) {
    return {"fx", "fy", "cx", "cy", "k1", "k2", "k3", "k4"};
  }
};
template <>
struct ParamNames<DoubleSphereCamera<double>> {
  static std::vector<std::string> get(const DoubleSphereCamera<double>&) { return {"fx", "fy", "cx", "cy", "xi", "alpha"}; }
};
template <>
struct ParamNames<EucmCamera<double>> {
  static std::vector<std::string> get(const EucmCamera<double>&) { return {"fx", "fy", "cx", "cy", "alpha", "beta"}; }
};
template <>
struct ParamNames<PinholeRadtanCamera<double>> {
  static std::vector<std::string> get(const PinholeRadtanCamera<double>&) {
    return {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"};
  }
};
}  // namespace

std::string Camera::modelName() const {
  return std::visit([](const auto& m) { return std::string(std::decay_t<decltype(m)>::kName); }, model_);
}

std::vector<std::string> Camera::paramNames() const {
  return std::visit([](const auto& m) { return ParamNames<std::decay_t<decltype(m)>>::get(m); }, model_);
}

std::vector<double> Camera::params() const {
  return std::visit(
      [](const auto& m) {
        const auto p = m.params();
        return std::vector<double>(p.data(), p.data() + p.size());
      },
      model_);
}

int Camera::width() const {
  return std::visit([](const auto& m) { return m.width(); }, model_);
}
int Camera::height() const {
  return std::visit([](const auto& m) { return m.height(); }, model_);
}
double Camera::thetaMinRad() const {
  return std::visit([](const auto& m) { return m.thetaMinRad(); }, model_);
}
double Camera::thetaMaxRad() const {
  return std::visit([](const auto& m) { return m.thetaMaxRad(); }, model_);
}
double Camera::thetaLimitRad() const {
  return std::visit([](const auto& m) { return m.thetaLimitRad(); }, model_);
}
void Camera::setBand(double theta_min_rad, double theta_max_rad) {
  std::visit([&](auto& m) { m.setBand(theta_min_rad, theta_max_rad); }, model_);
}

bool Camera::project(const Eigen::Vector3d& ray, Eigen::Vector2d* px, Eigen::Matrix<double, 2, 3>* J_px_ray) const {
  return std::visit([&](const auto& m) { return m.project(ray, px, J_px_ray); }, model_);
}

bool Camera::unproject(const Eigen::Vector2d& px, Eigen::Vector3d* bearing) const {
  return std::visit([&](const auto& m) { return m.unproject(px, bearing); }, model_);
}

MaskImage Camera::mask() const {
  return std::visit(
      [](const auto& m) {
        MaskImage mask;
        mask.width = m.width();
        mask.height = m.height();
        mask.data.assign(static_cast<size_t>(mask.width) * mask.height, 0);
        Eigen::Vector3d bearing;
        for (int v = 0; v < mask.height; ++v)
          for (int u = 0; u < mask.width; ++u)
            if (m.unproject(Eigen::Vector2d(u, v), &bearing)) mask.data[static_cast<size_t>(v) * mask.width + u] = 255;
        return mask;
      },
      model_);
}

}  // namespace palsim::camera
