// Radial-tangential (Brown-Conrady, OpenCV k1 k2 p1 p2) distortion on the normalized plane.
// Shared by the pinhole and MEI models.
//
//   r2 = x^2 + y^2,  radial = 1 + k1 r2 + k2 r2^2
//   xd = x radial + 2 p1 x y + p2 (r2 + 2 x^2)
//   yd = y radial + p1 (r2 + 2 y^2) + 2 p2 x y
//
// The distortion is only one-to-one while the radial profile r * radial(r) keeps increasing, i.e.
// for r below the first positive root of 1 + 3 k1 r^2 + 5 k2 r^4. maxRadius() returns that radius
// (infinity when there is none); the models refuse points beyond it, so that no pixel has two rays.
#pragma once

#include <Eigen/Core>
#include <Eigen/LU>
#include <cmath>
#include <limits>

#include "sim/camera/camera_base.h"

namespace palsim::camera {

template <typename Scalar>
struct RadTan {
  Scalar k1 = 0, k2 = 0, p1 = 0, p2 = 0;

  /// m: undistorted normalized point. md: distorted. J_md_m: 2x2. J_md_k: 2x4 (k1 k2 p1 p2).
  void distort(const Vec2<Scalar>& m, Vec2<Scalar>* md, Eigen::Matrix<Scalar, 2, 2>* J_md_m = nullptr,
               Eigen::Matrix<Scalar, 2, 4>* J_md_k = nullptr) const {
    const Scalar x = m.x(), y = m.y();
    const Scalar x2 = x * x, y2 = y * y, xy = x * y;
    const Scalar r2 = x2 + y2;
    const Scalar radial = Scalar(1) + k1 * r2 + k2 * r2 * r2;
    (*md)(0) = x * radial + Scalar(2) * p1 * xy + p2 * (r2 + Scalar(2) * x2);
    (*md)(1) = y * radial + p1 * (r2 + Scalar(2) * y2) + Scalar(2) * p2 * xy;
    if (J_md_m) {
      const Scalar dradial_dr2 = k1 + Scalar(2) * k2 * r2;
      (*J_md_m)(0, 0) = radial + Scalar(2) * x2 * dradial_dr2 + Scalar(2) * p1 * y + Scalar(6) * p2 * x;
      (*J_md_m)(0, 1) = Scalar(2) * xy * dradial_dr2 + Scalar(2) * p1 * x + Scalar(2) * p2 * y;
      (*J_md_m)(1, 0) = Scalar(2) * xy * dradial_dr2 + Scalar(2) * p1 * x + Scalar(2) * p2 * y;
      (*J_md_m)(1, 1) = radial + Scalar(2) * y2 * dradial_dr2 + Scalar(6) * p1 * y + Scalar(2) * p2 * x;
    }
    if (J_md_k) {
      (*J_md_k) << x * r2, x * r2 * r2, Scalar(2) * xy, r2 + Scalar(2) * x2,  //
          y * r2, y * r2 * r2, r2 + Scalar(2) * y2, Scalar(2) * xy;
    }
  }

  /// Radius on the normalized plane up to which the radial profile is monotonic.
  Scalar maxRadius() const {
    using std::sqrt;
    // 1 + 3 k1 s + 5 k2 s^2 = 0 with s = r^2: smallest positive root.
    const Scalar inf = std::numeric_limits<Scalar>::infinity();
    Scalar s = inf;
    if (k2 == Scalar(0)) {
      if (k1 < Scalar(0)) s = Scalar(-1) / (Scalar(3) * k1);
    } else {
      const Scalar a = Scalar(5) * k2, b = Scalar(3) * k1;
      const Scalar disc = b * b - Scalar(4) * a;
      if (disc >= Scalar(0)) {
        const Scalar sq = sqrt(disc);
        for (Scalar root : {(-b - sq) / (Scalar(2) * a), (-b + sq) / (Scalar(2) * a)}) {
          if (root > Scalar(0) && root < s) s = root;
        }
      }
    }
    return s == inf ? inf : sqrt(s);
  }

  /// Inverts distort() by Newton's method. Returns false if it does not converge or the result is
  /// outside the monotonic radius.
  bool undistort(const Vec2<Scalar>& md, Vec2<Scalar>* m) const {
    Vec2<Scalar> x = md;
    const Scalar tol = solverTolerance<Scalar>() * (Scalar(1) + md.norm());
    bool converged = false;
    for (int it = 0; it < 50; ++it) {
      Vec2<Scalar> f;
      Eigen::Matrix<Scalar, 2, 2> J;
      distort(x, &f, &J);
      const Vec2<Scalar> r = f - md;
      if (r.norm() <= tol) {
        converged = true;
        break;
      }
      const Scalar det = J.determinant();
      if (!(std::abs(det) > std::numeric_limits<Scalar>::min())) return false;
      Vec2<Scalar> step = J.inverse() * r;
      // Damp huge steps that would jump across the fold of the profile.
      const Scalar limit = Scalar(0.5) * (Scalar(1) + x.norm());
      if (step.norm() > limit) step *= limit / step.norm();
      x -= step;
    }
    if (!converged) return false;
    if (x.norm() > maxRadius()) return false;
    *m = x;
    return true;
  }
};

}  // namespace palsim::camera
