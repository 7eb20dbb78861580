#include "sim/camera/scaramuzza.h"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>

namespace palsim::camera {

template <typename Scalar>
ScaramuzzaCamera<Scalar>::ScaramuzzaCamera(int width, int height, const VecX& poly, const VecX& inv_poly,
                                           Scalar c, Scalar d, Scalar e, Scalar cx, Scalar cy)
    : poly_(poly), inv_poly_(inv_poly), c_(c), d_(d), e_(e), cx_(cx), cy_(cy) {
  this->setImageSize(width, height);
  updateDerived();
  this->resetBand();
  if (inv_poly_.size() == 0) {
    // No inverse polynomial given: fit the smallest degree that seeds Newton to 0.01 px.
    for (int degree = 4; degree < 20; ++degree) {
      Scalar err = 0;
      inv_poly_ = inverseFit(degree, &err);
      if (err < Scalar(0.01)) break;
    }
  }
}

template <typename Scalar>
typename ScaramuzzaCamera<Scalar>::ParamVector ScaramuzzaCamera<Scalar>::params() const {
  ParamVector p(numParams());
  p.template head<5>() << c_, d_, e_, cx_, cy_;
  p.tail(poly_.size()) = poly_;
  return p;
}

template <typename Scalar>
void ScaramuzzaCamera<Scalar>::setParams(const ParamVector& p) {
  c_ = p(0);
  d_ = p(1);
  e_ = p(2);
  cx_ = p(3);
  cy_ = p(4);
  poly_ = p.tail(p.size() - 5);
  const Scalar tmin = this->thetaMinRad(), tmax = this->thetaMaxRad();
  updateDerived();
  this->setBand(tmin, tmax);
}

template <typename Scalar>
Scalar ScaramuzzaCamera<Scalar>::poly(Scalar rho) const {
  Scalar v = 0;
  for (int i = static_cast<int>(poly_.size()) - 1; i >= 0; --i) v = v * rho + poly_(i);
  return v;
}

template <typename Scalar>
Scalar ScaramuzzaCamera<Scalar>::polyDerivative(Scalar rho) const {
  Scalar v = 0;
  for (int i = static_cast<int>(poly_.size()) - 1; i >= 1; --i) v = v * rho + Scalar(i) * poly_(i);
  return v;
}

template <typename Scalar>
void ScaramuzzaCamera<Scalar>::updateDerived() {
  using std::atan2;
  // The angle from the axis, atan2(rho, -f(rho)), increases while q(rho) = rho f'(rho) - f(rho) > 0.
  const Scalar cap = Scalar(2) * std::hypot(Scalar(this->width()), Scalar(this->height()));
  auto q = [&](Scalar rho) { return rho * polyDerivative(rho) - poly(rho); };
  rho_max_ = cap;
  const int kSteps = 4096;
  Scalar prev = 0;
  for (int i = 1; i <= kSteps; ++i) {
    const Scalar r = cap * Scalar(i) / Scalar(kSteps);
    if (!(q(r) > Scalar(0))) {
      Scalar lo = prev, hi = r;
      for (int it = 0; it < 200 && hi - lo > solverTolerance<Scalar>() * cap; ++it) {
        const Scalar mid = Scalar(0.5) * (lo + hi);
        (q(mid) > Scalar(0) ? lo : hi) = mid;
      }
      rho_max_ = lo;
      break;
    }
    prev = r;
  }
  theta_limit_ = atan2(rho_max_, -poly(rho_max_));
}

template <typename Scalar>
bool ScaramuzzaCamera<Scalar>::projectModel(const Vec3<Scalar>& ray, Vec2<Scalar>* px,
                                            Mat23<Scalar>* J_px_ray, JacobianParams* J_px_params) const {
  using std::abs;
  using std::atan2;
  using std::hypot;
  const Scalar x = ray.x(), y = ray.y(), z = ray.z();
  const Scalar n = hypot(x, y);
  const Scalar len = hypot(n, z);
  if (!(len > Scalar(0)) || !std::isfinite(len)) return false;
  if (atan2(n, z) > theta_limit_) return false;
  Eigen::Matrix<Scalar, 2, 2> A;
  A << c_, d_, e_, Scalar(1);

  if (n <= std::numeric_limits<Scalar>::epsilon() * len) {
    // On the optical axis: rho = 0, and to first order rho / n = -a0 / z.
    *px << cx_, cy_;
    const Scalar k = -poly_(0) / z;
    if (J_px_ray) {
      J_px_ray->setZero();
      J_px_ray->template leftCols<2>() = A * k;
    }
    if (J_px_params) {
      J_px_params->setZero(2, numParams());
      J_px_params->col(3) << 1, 0;
      J_px_params->col(4) << 0, 1;
    }
    return true;
  }

  // Solve h(rho) = n f(rho) + z rho = 0 on [0, rho_max]; h(0) = n a0 < 0 and h is increasing.
  Scalar lo = 0, hi = rho_max_;
  Scalar r;
  if (inv_poly_.size() > 0) {
    const Scalar elev = atan2(-z, n);
    r = 0;
    for (int i = static_cast<int>(inv_poly_.size()) - 1; i >= 0; --i) r = r * elev + inv_poly_(i);
  } else {
    r = rho_max_ * atan2(n, z) / theta_limit_;
  }
  if (!(r > lo && r < hi)) r = Scalar(0.5) * (lo + hi);
  // Stop at a few ulps of rho itself (a tolerance relative to rho_max would cost ~1e-2 px in float).
  const Scalar eps4 = Scalar(4) * std::numeric_limits<Scalar>::epsilon();
  for (int it = 0; it < 200; ++it) {
    const Scalar tol = eps4 * (Scalar(1) + r);
    const Scalar h = n * poly(r) + z * r;
    (h < Scalar(0) ? lo : hi) = r;
    const Scalar dh = n * polyDerivative(r) + z;
    Scalar next = r - h / dh;
    if (!(next > lo && next < hi)) next = Scalar(0.5) * (lo + hi);
    const bool done = abs(next - r) <= tol || hi - lo <= tol;
    r = next;
    if (done) break;
  }
  const Vec2<Scalar> dir(x / n, y / n);
  const Vec2<Scalar> s = dir * r;
  *px = A * s + Vec2<Scalar>(cx_, cy_);

  if (J_px_ray || J_px_params) {
    const Scalar dh_drho = n * polyDerivative(r) + z;  // > 0 inside the domain
    if (J_px_ray) {
      const Scalar drho_dn = -poly(r) / dh_drho;
      const Scalar drho_dz = -r / dh_drho;
      const Scalar n3 = n * n * n;
      Eigen::Matrix<Scalar, 2, 3> J_s;
      // s = rho(n, z) * (x, y) / n
      J_s(0, 0) = dir.x() * drho_dn * dir.x() + r * y * y / n3;
      J_s(0, 1) = dir.x() * drho_dn * dir.y() - r * x * y / n3;
      J_s(1, 0) = dir.y() * drho_dn * dir.x() - r * x * y / n3;
      J_s(1, 1) = dir.y() * drho_dn * dir.y() + r * x * x / n3;
      J_s(0, 2) = dir.x() * drho_dz;
      J_s(1, 2) = dir.y() * drho_dz;
      *J_px_ray = A * J_s;
    }
    if (J_px_params) {
      J_px_params->resize(2, numParams());
      J_px_params->col(0) << s.x(), 0;
      J_px_params->col(1) << s.y(), 0;
      J_px_params->col(2) << 0, s.x();
      J_px_params->col(3) << 1, 0;
      J_px_params->col(4) << 0, 1;
      const Vec2<Scalar> A_dir = A * dir;
      Scalar r_i = 1;
      for (int i = 0; i < poly_.size(); ++i) {
        J_px_params->col(5 + i) = A_dir * (-n * r_i / dh_drho);
        r_i *= r;
      }
    }
  }
  return true;
}

template <typename Scalar>
bool ScaramuzzaCamera<Scalar>::unprojectModel(const Vec2<Scalar>& px, Vec3<Scalar>* bearing) const {
  const Scalar inv_det = Scalar(1) / (c_ - d_ * e_);
  const Scalar xc = px.x() - cx_, yc = px.y() - cy_;
  const Scalar x = inv_det * (xc - d_ * yc);
  const Scalar y = inv_det * (-e_ * xc + c_ * yc);
  const Scalar rho = std::hypot(x, y);
  if (!(rho <= rho_max_)) return false;
  *bearing = Vec3<Scalar>(x, y, -poly(rho)).normalized();
  return true;
}

template <typename Scalar>
typename ScaramuzzaCamera<Scalar>::VecX ScaramuzzaCamera<Scalar>::inverseFit(int degree,
                                                                             Scalar* max_error_px) const {
  using std::atan2;
  using std::hypot;
  // The sensor radius the image can show: distance from the centre to the farthest corner, mapped
  // through A^-1 (bounded by |A^-1|), capped by the model domain.
  const double w = this->width(), h = this->height();
  double corner = 0;
  for (double u : {-0.5, w - 0.5})
    for (double v : {-0.5, h - 0.5}) corner = std::max(corner, hypot(u - double(cx_), v - double(cy_)));
  const double inv_scale = 1.0 / std::min(1.0, std::abs(double(c_ - d_ * e_)));
  const double rho_fit = std::min(double(rho_max_), corner * inv_scale * 1.05);
  const int kSamples = 2000;
  Eigen::MatrixXd V(kSamples, degree + 1);
  Eigen::VectorXd rho(kSamples);
  for (int i = 0; i < kSamples; ++i) {
    const double r = rho_fit * (i + 0.5) / kSamples;
    const double elev = atan2(double(poly(Scalar(r))), r);
    double t = 1;
    for (int j = 0; j <= degree; ++j) {
      V(i, j) = t;
      t *= elev;
    }
    rho(i) = r;
  }
  const Eigen::VectorXd coeffs = V.colPivHouseholderQr().solve(rho);
  if (max_error_px) *max_error_px = Scalar((V * coeffs - rho).cwiseAbs().maxCoeff());
  return coeffs.cast<Scalar>();
}

template class ScaramuzzaCamera<double>;
template class ScaramuzzaCamera<float>;

}  // namespace palsim::camera
