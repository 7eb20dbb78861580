// The built-in PAL calibration (the LF-VIO paper's camera) against the figures the paper and its
// public configuration give: 160 px and 500 px from the centre are 38.1 deg and 116.8 deg from the
// optical axis, and 90 deg lies at about 377 px.
#include <gtest/gtest.h>

#include <cmath>

#include "sim/camera/lens_info.h"
#include "sim/io/calibration_io.h"

namespace palsim {
namespace {

constexpr double kDeg = M_PI / 180.0;
const char* kPalFile = PALSIM_SOURCE_DIR "/config/calib/pal_camodocal.yaml";

// Mean angle from the axis of the pixels at radius r around the lens centre.
double meanThetaAtRadiusDeg(const camera::ScaramuzzaCamera<double>& cam, double r) {
  double sum = 0;
  const int n = 720;
  for (int i = 0; i < n; ++i) {
    const double phi = 2 * M_PI * i / n;
    Eigen::Vector3d f;
    cam.unproject(Eigen::Vector2d(cam.cx() + r * std::cos(phi), cam.cy() + r * std::sin(phi)), &f);
    EXPECT_TRUE(f.allFinite());
    sum += camera::thetaOfRay(f);
  }
  return sum / n / kDeg;
}

TEST(PalCalibration, AnglesAtTheMaskRadiiAndNinetyDegrees) {
  const io::Calibration calib = io::readCalibration(kPalFile);
  ASSERT_EQ(calib.camera.modelName(), "scaramuzza");
  const auto& cam = std::get<camera::ScaramuzzaCamera<double>>(calib.camera.model());
  EXPECT_EQ(cam.width(), 1280);
  EXPECT_EQ(cam.height(), 960);
  EXPECT_NEAR(meanThetaAtRadiusDeg(cam, 160), 38.1, 0.1);
  EXPECT_NEAR(meanThetaAtRadiusDeg(cam, 500), 116.8, 0.1);
  const camera::RingResolution r90 = camera::ringResolution(calib.camera, M_PI / 2);
  EXPECT_NEAR(r90.radius_px, 377, 1);
  // The band comes from LF-VIO's mask keys (160..500 px).
  EXPECT_NEAR(calib.camera.thetaMinRad() / kDeg, 38.1, 0.1);
  EXPECT_NEAR(calib.camera.thetaMaxRad() / kDeg, 116.8, 0.1);
}

TEST(PalCalibration, LensTable) {
  const io::Calibration calib = io::readCalibration(kPalFile);
  const camera::LensInfo info = camera::computeLensInfo(calib.camera);
  EXPECT_NEAR(info.inner.radius_px, 160, 0.5);
  EXPECT_NEAR(info.outer.radius_px, 500, 0.5);
  ASSERT_TRUE(info.radius_at_90deg_px.has_value());
  EXPECT_NEAR(*info.radius_at_90deg_px, 377, 1);
  // The valid pixels are the 160..500 px annulus clipped by the 960 px image height, and the
  // negative plane is its part beyond the 90 deg radius: count both directly from the pixel radii
  // (only pixels within ~1e-9 px of a circle could disagree).
  const auto& cam = std::get<camera::ScaramuzzaCamera<double>>(calib.camera.model());
  long annulus = 0, beyond90 = 0;
  for (int v = 0; v < cam.height(); ++v)
    for (int u = 0; u < cam.width(); ++u) {
      const double r = std::hypot(u - cam.cx(), v - cam.cy());
      if (r >= 160 && r <= 500) {
        ++annulus;
        if (r > *info.radius_at_90deg_px) ++beyond90;
      }
    }
  EXPECT_NEAR(double(info.valid_pixels), double(annulus), 4);
  EXPECT_NEAR(info.negative_plane_share, double(beyond90) / double(annulus), 1e-3);
  // About half of the annulus: pi (500^2 - 377^2) / pi (500^2 - 160^2) = 0.48 without clipping.
  EXPECT_NEAR(info.negative_plane_share, 0.48, 0.03);
  // The resolution LF-VIO quotes for this lens, 2.8 .. 8.7 px per degree, is per degree of azimuth:
  // 2 pi r / 360 at r = 160 and 500 px (exact for this lens, whose affine part is the identity).
  EXPECT_NEAR(info.inner.azimuthal_px_per_deg, 160 * M_PI / 180, 1e-6);
  EXPECT_NEAR(info.outer.azimuthal_px_per_deg, 500 * M_PI / 180, 1e-6);
  // Per degree of arc across the meridian it is r / sin(theta) * pi / 180.
  EXPECT_NEAR(info.outer.tangential_px_per_deg, 500 / std::sin(info.outer.theta_deg * kDeg) * M_PI / 180, 1e-6);
}

// Exactness of the Scaramuzza projection: it inverts the polynomial itself, not only the fitted
// inverse polynomial (whose own error on this lens is ~0.1 px).
TEST(PalCalibration, ProjectionIsExactToThePolynomial) {
  const io::Calibration calib = io::readCalibration(kPalFile);
  const auto& cam = std::get<camera::ScaramuzzaCamera<double>>(calib.camera.model());
  double max_err = 0, max_inv_poly_err = 0;
  for (double r = 160.25; r < 500; r += 0.5) {
    const Eigen::Vector2d px(cam.cx() + r * std::cos(r), cam.cy() + r * std::sin(r));
    if (!cam.geometry().inImage(px)) continue;
    Eigen::Vector3d f;
    ASSERT_TRUE(cam.unproject(px, &f)) << px.transpose();
    Eigen::Vector2d back;
    ASSERT_TRUE(cam.project(f, &back));
    max_err = std::max(max_err, (back - px).norm());
    // What the inverse polynomial alone gives (the shortcut every camodocal user takes):
    const double elev = std::atan2(-f.z(), std::hypot(f.x(), f.y()));
    double rho = 0;
    for (int i = int(cam.invPoly().size()) - 1; i >= 0; --i) rho = rho * elev + cam.invPoly()(i);
    max_inv_poly_err = std::max(max_inv_poly_err, std::abs(rho - r));
  }
  std::printf("PAL: exact projection round trip %.3g px; inverse polynomial alone %.3g px\n", max_err,
              max_inv_poly_err);
  EXPECT_LT(max_err, 1e-6);
}

}  // namespace
}  // namespace palsim

// config/calib/pal_640x480_camodocal.yaml is the same lens at half resolution: every ray projects to
// the full-resolution pixel scaled about the image corner, u' = (u + 0.5) / 2 - 0.5. The scaled
// coefficients are printed with 10 significant digits and the projections invert the polynomial to
// machine precision, so the only error is the rounding of the coefficients: relative 5e-10 on a
// radius of <= 250 px, i.e. < 1e-6 px.
TEST(PalCalibration, HalfResolutionFileIsTheSameLens) {
  const palsim::camera::Camera full = palsim::io::readCalibration(std::string(PALSIM_SOURCE_DIR) + "/config/calib/pal_camodocal.yaml").camera;
  const palsim::camera::Camera half =
      palsim::io::readCalibration(std::string(PALSIM_SOURCE_DIR) + "/config/calib/pal_640x480_camodocal.yaml").camera;
  EXPECT_EQ(half.width(), 640);
  EXPECT_EQ(half.height(), 480);
  EXPECT_NEAR(half.thetaMinRad(), full.thetaMinRad(), 1e-6);
  EXPECT_NEAR(half.thetaMaxRad(), full.thetaMaxRad(), 1e-6);
  double worst = 0;
  for (int i = 0; i < 400; ++i) {
    const double theta = (40 + 75.0 * i / 399) * M_PI / 180, phi = 0.37 * i;
    const Eigen::Vector3d ray(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
    Eigen::Vector2d p_full, p_half;
    // The outer rim leaves the image at the top and bottom: the pixel is written anyway (model domain).
    EXPECT_EQ(full.project(ray, &p_full), half.project(ray, &p_half)) << "theta " << theta << " phi " << phi;
    ASSERT_TRUE(p_full.allFinite() && p_half.allFinite());
    worst = std::max(worst, (p_half - ((p_full.array() + 0.5) * 0.5 - 0.5).matrix()).norm());
  }
  EXPECT_LT(worst, 1e-6);
}
