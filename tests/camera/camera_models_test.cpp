// One typed suite over every lens model: every inverse has a round-trip test and every derivative a
// numeric twin, including rays on the negative plane (z < 0) and at the edges of the band.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "tests/camera/test_cameras.h"

namespace palsim::camera {
namespace {

constexpr double kDeg = M_PI / 180.0;

template <class M>
class CameraModelTest : public ::testing::Test {};

using Models = ::testing::Types<ScaramuzzaCamera<double>, MeiCamera<double>, KannalaBrandtCamera<double>,
                                DoubleSphereCamera<double>, EucmCamera<double>, PinholeRadtanCamera<double>>;
TYPED_TEST_SUITE(CameraModelTest, Models);

// Uniform random unit vectors with theta in [theta_lo, theta_hi] (uniform on that zone of the sphere).
std::vector<Eigen::Vector3d> raysInZone(double theta_lo, double theta_hi, int n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::vector<Eigen::Vector3d> rays;
  const double z_hi = std::cos(theta_lo), z_lo = std::cos(theta_hi);
  for (int i = 0; i < n; ++i) {
    const double z = z_lo + (z_hi - z_lo) * uni(rng);
    const double phi = 2 * M_PI * uni(rng);
    const double s = std::sqrt(std::max(0.0, 1 - z * z));
    rays.emplace_back(s * std::cos(phi), s * std::sin(phi), z);
  }
  return rays;
}

// unproject -> project over a dense grid (every 2nd pixel) of the valid image. Both directions are
// closed form or converged to machine precision, so the pixel comes back to ~1e-10 px; the bound
// 1e-6 px is the foundation's promise (render -> lift consistency far below 0.01 px).
TYPED_TEST(CameraModelTest, UnprojectProjectRoundTripOverValidPixels) {
  const TypeParam cam = TestCamera<TypeParam>::make();
  double max_err = 0;
  long valid = 0, negative = 0;
  for (int v = 0; v < cam.height(); v += 2) {
    for (int u = 0; u < cam.width(); u += 2) {
      const Eigen::Vector2d px(u + 0.25, v - 0.25);
      Eigen::Vector3d f;
      if (!cam.unproject(px, &f)) continue;
      ++valid;
      if (f.z() < 0) ++negative;
      ASSERT_NEAR(f.norm(), 1.0, 1e-12);
      Eigen::Vector2d back;
      ASSERT_TRUE(cam.project(f, &back)) << "pixel " << px.transpose() << " bearing " << f.transpose();
      max_err = std::max(max_err, (back - px).norm());
    }
  }
  this->RecordProperty("max_roundtrip_px", std::to_string(max_err));
  std::printf("[ %s ] unproject->project max error %.3g px over %ld valid pixels (%ld on the negative plane)\n",
              TypeParam::kName, max_err, valid, negative);
  EXPECT_GT(valid, 1000);
  EXPECT_LT(max_err, 1e-6);
  if (cam.thetaMaxRad() > 95 * kDeg) {
    EXPECT_GT(negative, 100) << "test camera must see the negative plane";
  }
}

// project -> unproject for random rays of the valid band: the bearing comes back (angle < 1e-9 rad,
// measured as the chord |f - f'|, since acos near 1 is only good to ~2e-8 rad).
TYPED_TEST(CameraModelTest, ProjectUnprojectRoundTripForRays) {
  const TypeParam cam = TestCamera<TypeParam>::make();
  double max_angle = 0;
  int checked = 0, negative = 0;
  for (const auto& f : raysInZone(cam.thetaMinRad(), cam.thetaMaxRad(), 20000, 7)) {
    Eigen::Vector2d px;
    if (!cam.project(f, &px)) continue;  // outside the image
    Eigen::Vector3d back;
    ASSERT_TRUE(cam.unproject(px, &back)) << f.transpose();
    max_angle = std::max(max_angle, (f - back).norm());
    ++checked;
    if (f.z() < 0) ++negative;
  }
  std::printf("[ %s ] project->unproject max angle %.3g rad over %d rays (%d with z < 0)\n", TypeParam::kName,
              max_angle, checked, negative);
  EXPECT_GT(checked, 5000);
  EXPECT_LT(max_angle, 1e-9);
}

// Ray scale does not matter: the models take any non-zero ray.
TYPED_TEST(CameraModelTest, ProjectionIsScaleInvariant) {
  const TypeParam cam = TestCamera<TypeParam>::make();
  for (const auto& f : raysInZone(cam.thetaMinRad(), cam.thetaMaxRad(), 200, 3)) {
    Eigen::Vector2d a, b;
    const bool va = cam.project(f, &a), vb = cam.project(f * 7.5, &b);
    ASSERT_EQ(va, vb);
    if (va) {
      EXPECT_LT((a - b).norm(), 1e-9);
    }
  }
}

// Analytic Jacobians against central differences. The step is chosen so that the pixel moves by at
// most ~1e-3 px (ray: step = 1e-3 / |J_px_ray|; parameter k: step = 1e-3 / |column k|): the central
// difference then has a truncation error of O(step^2) (curvature over 1e-3 px is negligible) and a
// round-off error of ~|px| eps / step ~ 1e-7 px per unit (iterative models stop at
// ~16 eps (1 + rho_max) ~ 1e-11 px). A relative bound of 1e-5 is far above that noise and far
// below any wrong term (which errs by O(1)).
TYPED_TEST(CameraModelTest, JacobiansMatchCentralDifferences) {
  const TypeParam cam = TestCamera<TypeParam>::make();
  int checked = 0;
  double max_rel_ray = 0, max_rel_param = 0;
  for (const auto& f : raysInZone(cam.thetaMinRad() + 1e-3, cam.thetaMaxRad() - 1e-3, 400, 11)) {
    Eigen::Vector2d px;
    Mat23<double> J_ray;
    typename TypeParam::JacobianParams J_par;
    if (!cam.project(f, &px, &J_ray, &J_par)) continue;
    ++checked;
    const double h = 1e-3 / std::max(J_ray.norm(), 1.0);
    for (int c = 0; c < 3; ++c) {
      Eigen::Vector3d fp = f, fm = f;
      fp(c) += h;
      fm(c) -= h;
      Eigen::Vector2d pp, pm;
      cam.project(fp, &pp);
      cam.project(fm, &pm);
      ASSERT_TRUE(pp.allFinite() && pm.allFinite());
      const Eigen::Vector2d num = (pp - pm) / (2 * h);
      const double rel = (num - J_ray.col(c)).norm() / std::max(J_ray.col(c).norm(), 1e-3 * J_ray.norm());
      max_rel_ray = std::max(max_rel_ray, rel);
      EXPECT_LT(rel, 1e-5) << "d px / d ray_" << c << " at " << f.transpose() << "\nanalytic "
                           << J_ray.col(c).transpose() << "\nnumeric  " << num.transpose();
    }
    const auto p0 = cam.params();
    for (int k = 0; k < p0.size(); ++k) {
      const double hp = 1e-3 / std::max(J_par.col(k).norm(), 1e-9);
      TypeParam cp = cam, cm = cam;
      auto pp_par = p0, pm_par = p0;
      pp_par(k) += hp;
      pm_par(k) -= hp;
      cp.setParams(pp_par);
      cm.setParams(pm_par);
      Eigen::Vector2d pp, pm;
      cp.project(f, &pp);
      cm.project(f, &pm);
      ASSERT_TRUE(pp.allFinite() && pm.allFinite()) << "param " << k;
      const Eigen::Vector2d num = (pp - pm) / (2 * hp);
      const double rel = (num - J_par.col(k)).norm() / std::max(J_par.col(k).norm(), 1e-3);
      max_rel_param = std::max(max_rel_param, rel);
      EXPECT_LT(rel, 1e-5) << "d px / d param_" << k << " at " << f.transpose() << "\nanalytic "
                           << J_par.col(k).transpose() << "\nnumeric  " << num.transpose();
    }
  }
  std::printf("[ %s ] Jacobian max relative error: ray %.2g, params %.2g (%d rays)\n", TypeParam::kName,
              max_rel_ray, max_rel_param, checked);
  EXPECT_GT(checked, 100);
}

// The band: a ray 1e-7 rad inside each edge is valid, 1e-7 rad outside is not, and no valid pixel of
// the mask lifts outside the band.
TYPED_TEST(CameraModelTest, BandEdgesDecideValidity) {
  TypeParam cam = TestCamera<TypeParam>::make();
  const double lo = cam.thetaMaxRad() * 0.3, hi = cam.thetaMaxRad() * 0.9;
  cam.setBand(lo, hi);
  int inside_checked = 0;
  for (int i = 0; i < 72; ++i) {
    const double phi = 2 * M_PI * i / 72;
    for (double theta : {lo, hi}) {
      for (double delta : {-1e-7, 1e-7}) {
        const double t = theta + delta;
        const Eigen::Vector3d f(std::sin(t) * std::cos(phi), std::sin(t) * std::sin(phi), std::cos(t));
        Eigen::Vector2d px;
        const bool valid = cam.project(f, &px);
        const bool inside = t >= lo && t <= hi;
        ASSERT_TRUE(px.allFinite());
        if (!inside) {
          EXPECT_FALSE(valid) << "theta " << t / kDeg << " deg is outside the band";
        } else if (cam.geometry().inImage(px)) {
          EXPECT_TRUE(valid) << "theta " << t / kDeg << " deg is inside the band";
          ++inside_checked;
        }
      }
    }
  }
  EXPECT_GT(inside_checked, 36);
  for (int v = 0; v < cam.height(); v += 3)
    for (int u = 0; u < cam.width(); u += 3) {
      Eigen::Vector3d f;
      if (cam.unproject(Eigen::Vector2d(u, v), &f)) {
        const double t = thetaOfRay(f);
        ASSERT_TRUE(t >= lo && t <= hi) << u << "," << v;
      }
    }
}

// Outside the model domain, project and unproject refuse with NaN, never a made-up value.
TYPED_TEST(CameraModelTest, OutsideModelDomainIsRefused) {
  const TypeParam cam = TestCamera<TypeParam>::make();
  const double limit = cam.thetaLimitRad();
  if (limit < M_PI - 1e-6) {
    const double t = std::min(M_PI, limit + 1e-3);
    Eigen::Vector2d px;
    EXPECT_FALSE(cam.project(Eigen::Vector3d(std::sin(t), 0, std::cos(t)), &px));
    EXPECT_TRUE(px.array().isNaN().all());
  }
  Eigen::Vector2d px;
  EXPECT_FALSE(cam.project(Eigen::Vector3d::Zero(), &px));
  EXPECT_TRUE(px.array().isNaN().all());
  // A pixel far outside the image is never valid.
  Eigen::Vector3d f;
  EXPECT_FALSE(cam.unproject(Eigen::Vector2d(-10 * cam.width(), 0.5 * cam.height()), &f));
}

// The float instantiation follows the same math. Its round-trip error is bounded by the conditioning
// of the lens: a relative error e of the lifted ray moves the pixel by |J_px_ray| e, where e is a few
// eps_f times the magnitude of the terms summed in the lift (for the polynomial model,
// sum |a_i rho^i| / |ray| can exceed 1), plus eps_f |px| from the affine part. The test allows 16x
// that first-order bound at every pixel, with J taken from the double model.
TYPED_TEST(CameraModelTest, FloatInstantiationRoundTrips) {
  const auto cam_f = TestCamera<TypeParam>::makeFloat();
  const TypeParam cam_d = TestCamera<TypeParam>::make();
  const double eps_f = std::numeric_limits<float>::epsilon();
  double max_err = 0, max_ratio = 0;
  int checked = 0;
  for (int v = 0; v < cam_f.height(); v += 7)
    for (int u = 0; u < cam_f.width(); u += 7) {
      const Eigen::Vector2f px(u, v);
      Eigen::Vector3f f;
      if (!cam_f.unproject(px, &f)) continue;
      Eigen::Vector2f back;
      cam_f.project(f, &back);
      ASSERT_TRUE(back.allFinite());
      Eigen::Vector3d f_d;
      Eigen::Vector2d px_d;
      Mat23<double> J;
      ASSERT_TRUE(cam_d.unproject(px.cast<double>(), &f_d));
      cam_d.project(f_d, &px_d, &J);
      double terms = 1;  // magnitude of the lift's sum relative to the ray
      if constexpr (std::is_same_v<TypeParam, ScaramuzzaCamera<double>>) {
        const double rho = std::hypot(px_d.x() - cam_d.cx(), px_d.y() - cam_d.cy());
        double sum = 0, r_i = 1;
        for (int i = 0; i < cam_d.poly().size(); ++i, r_i *= rho) sum += std::abs(cam_d.poly()(i) * r_i);
        terms = std::max(1.0, sum / std::hypot(rho, cam_d.poly()(0)));
      }
      const double bound = eps_f * (J.norm() * terms + px_d.norm());
      const double err = (back - px).cast<double>().norm();
      max_err = std::max(max_err, err);
      max_ratio = std::max(max_ratio, err / bound);
      ++checked;
    }
  std::printf("[ %s ] float round trip max %.3g px, max error / first-order bound %.2f\n", TypeParam::kName,
              max_err, max_ratio);
  EXPECT_GT(checked, 100);
  EXPECT_LT(max_ratio, 16);
}

TEST(PinholeRadtan, RaysBehindTheCameraDoNotProject) {
  const auto cam = TestCamera<PinholeRadtanCamera<double>>::make();
  for (const auto& f : raysInZone(M_PI / 2, M_PI, 100, 5)) {
    Eigen::Vector2d px;
    EXPECT_FALSE(cam.project(f, &px));
    EXPECT_TRUE(px.array().isNaN().all());
  }
}

TEST(Camera, VariantDispatchesToTheModel) {
  const auto m = TestCamera<KannalaBrandtCamera<double>>::make();
  const Camera cam(m);
  EXPECT_EQ(cam.modelName(), "kannala_brandt");
  EXPECT_EQ(cam.paramNames().size(), cam.params().size());
  const Eigen::Vector3d f = Eigen::Vector3d(0.3, -0.2, -0.1).normalized();
  Eigen::Vector2d a, b;
  EXPECT_EQ(cam.project(f, &a), m.project(f, &b));
  EXPECT_EQ(a, b);
  const MaskImage mask = cam.mask();
  ASSERT_EQ(mask.data.size(), size_t(m.width()) * m.height());
  Eigen::Vector3d g;
  EXPECT_EQ(mask.at(400, 400), 255);
  EXPECT_EQ(mask.at(0, 0) == 255, m.unproject(Eigen::Vector2d(0, 0), &g));
}

}  // namespace
}  // namespace palsim::camera

#include "sim/camera/ray_table.h"

namespace palsim::camera {
namespace {

// The ray table: every valid pixel (and only those) gets spp unit rays near its centre ray, with
// the pixel's angular size as footprint; the cache returns the same table for the same inputs.
TEST(RayTable, CoversTheValidPixelsWithUnitRays) {
  const Camera cam(TestCamera<MeiCamera<double>>::make());  // 68k valid pixels, half past 90 deg
  RayTableOptions opt;
  opt.spp = 4;
  opt.seed = 9;
  const auto t = cachedRayTable(cam, opt);
  EXPECT_EQ(t, cachedRayTable(cam, opt));
  opt.seed = 10;
  EXPECT_NE(t, cachedRayTable(cam, opt));
  const MaskImage mask = cam.mask();
  long valid = 0;
  for (auto p : mask.data) valid += p != 0;
  ASSERT_EQ(long(t->pixelCount()), valid);
  ASSERT_EQ(t->direction.size(), t->pixelCount() * 4);
  for (size_t k = 0; k < t->pixelCount(); ++k) ASSERT_EQ(mask.data[t->pixel_index[k]], 255);
  for (size_t k = 0; k < t->pixelCount(); k += 7) {
    const std::uint32_t idx = t->pixel_index[k];
    Eigen::Vector2d px;
    ASSERT_TRUE(cam.project(t->center_direction[k].cast<double>(), &px));
    EXPECT_LT((px - Eigen::Vector2d(idx % cam.width(), idx / cam.width())).norm(), 1e-4);  // float rays
    for (int s = 0; s < 4; ++s) {
      const Eigen::Vector3f& d = t->direction[k * 4 + s];
      EXPECT_NEAR(d.norm(), 1.f, 1e-6f);
      // Each sample lands inside its pixel's square (float rays: 1e-3 px of slack).
      Eigen::Vector2d sp;
      cam.project(d.cast<double>(), &sp);
      EXPECT_LE((sp - Eigen::Vector2d(idx % cam.width(), idx / cam.width())).lpNorm<Eigen::Infinity>(), 0.5 + 1e-3);
      // The footprint is the pixel's angular size over sqrt(spp).
      EXPECT_GT(t->footprint_rad[k * 4 + s], 0.f);
    }
  }
  clearRayTableCache();
}

}  // namespace
}  // namespace palsim::camera
