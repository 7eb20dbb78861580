// Cross-checks of palsim's lens models against the implementations of OpenCV 4.6:
//   MEI             <-> cv::omnidir::projectPoints / cv::omnidir::undistortPoints (ccalib)
//   Kannala-Brandt  <-> cv::fisheye::projectPoints / cv::fisheye::undistortPoints
//   pinhole+radtan  <-> cv::projectPoints / cv::undistortPoints
//
// Projections are the same closed-form expressions on both sides, evaluated in double; they only
// differ in the order of operations (OpenCV normalizes the ray first, or divides by z before atan).
// Each side rounds ~10 times by <= 0.5 ulp, amplified at worst by the cancellation in z + xi |X| of
// MEI near its domain edge (condition (|z| + xi |X|) / (z + xi |X|) <= 5.5), on pixel offsets of at
// most ~400 px: 10 * 5.5 * 1.1e-16 * 400 ~ 2.5e-12 px. kProjectTolPx = 1e-11 px. Any difference of
// formula shows far above it: a parameter off by 1e-9 relative already moves a pixel by ~1e-7 px.
// Inverses are iterative; their tolerances are set from the stopping rule of each solver (see the
// constants next to each test). Every measured maximum goes to stdout and to RecordProperty, so it
// shows in the ctest log and in the XML report.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/ccalib/omnidir.hpp>
#include <opencv2/core.hpp>
#include <random>
#include <string>
#include <vector>

#include "sim/camera/camera_base.h"
#include "sim/camera/kannala_brandt.h"
#include "sim/camera/mei.h"
#include "sim/camera/pinhole_radtan.h"

namespace palsim::camera {
namespace {

using Eigen::Vector2d;
using Eigen::Vector3d;

constexpr double kPi = 3.14159265358979323846;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

double deg(double d) { return d * kPi / 180.0; }

// Closed-form projections, same formula on both sides, double precision (see top of file). Also
// used where a documented difference is itself an exact identity (mirrored / antipodal rays).
constexpr double kProjectTolPx = 1e-11;

// ---------------------------------------------------------------------------------------------
// Cameras. Realistic parameter sets, with fx != fy and an off-centre principal point so that a
// swapped or misplaced parameter cannot cancel out.

// Catadioptric-like MEI: xi > 1, so the model domain reaches acos(-1/xi) = 146.4 deg.
MeiCamera<double> makeMei() {
  MeiCamera<double>::ParamVector p;
  //   xi   k1    k2    p1     p2     gamma1 gamma2 u0     v0
  p << 1.2, -0.2, 0.02, 3e-4, -2e-4, 300.0, 299.2, 401.3, 398.6;
  return MeiCamera<double>(800, 800, p);  // band = whole model domain
}

// Fisheye, TUM-VI-like coefficients on an 800x800 image, band up to 110 deg.
KannalaBrandtCamera<double> makeKannalaBrandt() {
  KannalaBrandtCamera<double>::ParamVector p;
  //   fx      fy      cx     cy     k1      k2       k3       k4
  p << 190.97, 190.45, 399.6, 400.8, 0.0035, 0.00072, -0.0021, 0.0002;
  KannalaBrandtCamera<double> cam(800, 800, p);
  cam.setBand(0.0, deg(110.0));
  return cam;
}

// EuRoC cam0.
PinholeRadtanCamera<double> makePinhole() {
  PinholeRadtanCamera<double>::ParamVector p;
  p << 458.654, 457.296, 367.215, 248.375, -0.28340811, 0.07395907, 0.00019359, 1.76187114e-05;
  return PinholeRadtanCamera<double>(752, 480, p);
}

// ---------------------------------------------------------------------------------------------
// Sampling and bookkeeping.

// Rays on a (theta, phi) grid, theta in [theta_lo, theta_hi], with lengths spread over four decades
// (only the direction matters, to both libraries). Rings are staggered in phi.
std::vector<Vector3d> rayGrid(double theta_lo, double theta_hi, int n_theta, int n_phi) {
  std::mt19937_64 rng(20240611);
  std::uniform_real_distribution<double> log_len(-2.0, 2.0);
  std::vector<Vector3d> rays;
  rays.reserve(static_cast<size_t>(n_theta) * n_phi);
  for (int i = 0; i < n_theta; ++i) {
    const double theta = theta_lo + (theta_hi - theta_lo) * i / (n_theta - 1);
    const int n = theta == 0.0 ? 1 : n_phi;
    for (int j = 0; j < n; ++j) {
      const double phi = 2.0 * kPi * (j + 0.5 * (i % 2)) / n_phi;
      const double len = std::pow(10.0, log_len(rng));
      const double s = len * std::sin(theta);
      rays.emplace_back(s * std::cos(phi), s * std::sin(phi), len * std::cos(theta));
    }
  }
  return rays;
}

// Pixels on a regular grid with a fractional offset (so no sample sits on a symmetry axis).
std::vector<Vector2d> pixelGrid(int width, int height, double step) {
  std::vector<Vector2d> px;
  for (double v = 0.137; v < height - 0.5; v += step) {
    for (double u = 0.291; u < width - 0.5; u += step) px.emplace_back(u, v);
  }
  return px;
}

std::vector<cv::Vec3d> toCv(const std::vector<Vector3d>& rays) {
  std::vector<cv::Vec3d> out;
  out.reserve(rays.size());
  for (const Vector3d& r : rays) out.emplace_back(r.x(), r.y(), r.z());
  return out;
}

std::vector<cv::Vec2d> toCv(const std::vector<Vector2d>& pts) {
  std::vector<cv::Vec2d> out;
  out.reserve(pts.size());
  for (const Vector2d& p : pts) out.emplace_back(p.x(), p.y());
  return out;
}

Vector2d toEigen(const cv::Vec2d& p) { return {p[0], p[1]}; }

// Maximum of an error over samples, NaN counting as infinite, with the sample that reached it.
struct MaxError {
  double value = 0.0;
  int count = 0;
  std::string where;

  template <typename Sample>
  void add(double err, const Sample& at) {
    ++count;
    if (std::isnan(err)) err = kInf;
    if (err > value || count == 1) {
      value = err;
      where = describe(at);
    }
  }

  static std::string describe(const Vector3d& ray) {
    char buf[160];
    std::snprintf(buf, sizeof(buf), "ray (%.6g, %.6g, %.6g), theta %.4f deg", ray.x(), ray.y(),
                  ray.z(), thetaOfRay(ray) * 180.0 / kPi);
    return buf;
  }
  static std::string describe(const Vector2d& px) {
    char buf[96];
    std::snprintf(buf, sizeof(buf), "pixel (%.3f, %.3f)", px.x(), px.y());
    return buf;
  }
};

std::string sci(double x) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3e", x);
  return buf;
}

// One line on stdout (visible in the ctest log) and one RecordProperty entry per measurement.
void report(const std::string& key, const std::string& label, const MaxError& e,
            const std::string& unit, const std::string& over, double tol) {
  ::testing::Test::RecordProperty(key, sci(e.value));
  const std::string claim = std::isnan(tol) ? "measured only" : "tol " + sci(tol);
  std::printf("%s max err = %s %s over %s (%s; worst at %s)\n", label.c_str(), sci(e.value).c_str(),
              unit.c_str(), over.c_str(), claim.c_str(), e.where.c_str());
  std::fflush(stdout);
}

// Distance of a pixel to the border of the image area [-0.5, w - 0.5) x [-0.5, h - 0.5).
double distanceToBorder(const Vector2d& px, int width, int height) {
  const double du = std::min(std::abs(px.x() + 0.5), std::abs(px.x() - (width - 0.5)));
  const double dv = std::min(std::abs(px.y() + 0.5), std::abs(px.y() - (height - 0.5)));
  return std::min(du, dv);
}

// Checks that palsim accepts exactly the rays of the band whose OpenCV pixel is inside the image
// (rays whose pixel is within 1e-6 px of the border are not judged). Returns the number of rays
// palsim accepted.
template <typename Camera>
int expectSameAcceptance(const Camera& cam, const std::vector<Vector3d>& rays,
                         const std::vector<cv::Vec2d>& cv_px) {
  int accepted = 0, disagreements = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    Vector2d px;
    const bool ours = cam.project(rays[i], &px);
    accepted += ours;
    const Vector2d ref = toEigen(cv_px[i]);
    if (distanceToBorder(ref, cam.width(), cam.height()) < 1e-6) continue;
    const bool expected = cam.geometry().inBand(thetaOfRay(rays[i])) && cam.geometry().inImage(ref);
    if (ours != expected && ++disagreements <= 5) {
      ADD_FAILURE() << "project() returned " << ours << " for " << MaxError::describe(rays[i])
                    << " whose OpenCV pixel is (" << ref.x() << ", " << ref.y() << ")";
    }
  }
  EXPECT_EQ(disagreements, 0);
  return accepted;
}

// ---------------------------------------------------------------------------------------------
// 1. MEI vs cv::omnidir.

cv::Matx33d omnidirK(const MeiCamera<double>& cam) {
  const auto p = cam.params();
  return {p(5), 0.0, p(7), 0.0, p(6), p(8), 0.0, 0.0, 1.0};
}
cv::Vec4d omnidirD(const MeiCamera<double>& cam) {
  const auto p = cam.params();
  return {p(1), p(2), p(3), p(4)};
}

TEST(OpenCvReference, MeiProjectMatchesOmnidirIncludingNegativePlane) {
  const MeiCamera<double> cam = makeMei();
  ASSERT_GT(cam.thetaMaxRad(), deg(146.0));  // acos(-1 / 1.2) = 146.44 deg
  // Up to a hair below the domain limit; ~45% of the rays are on the negative plane.
  const std::vector<Vector3d> rays = rayGrid(0.0, cam.thetaMaxRad() * (1.0 - 1e-9), 200, 180);
  std::vector<cv::Vec2d> cv_px;
  cv::omnidir::projectPoints(toCv(rays), cv_px, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0),
                             omnidirK(cam), cam.params()(0), omnidirD(cam));
  ASSERT_EQ(cv_px.size(), rays.size());

  MaxError err;
  int negative = 0;
  for (size_t i = 0; i < rays.size(); ++i) {
    Vector2d px;
    if (!cam.project(rays[i], &px)) continue;
    negative += rays[i].z() < 0.0;
    err.add((px - toEigen(cv_px[i])).norm(), rays[i]);
  }
  // The whole domain images inside the 800x800 frame: every sampled ray must be accepted.
  EXPECT_EQ(err.count, static_cast<int>(rays.size()));
  EXPECT_EQ(expectSameAcceptance(cam, rays, cv_px), err.count);
  EXPECT_GT(negative, 5000);
  report("omnidir_project_max_err_px", "omnidir project", err, "px",
         std::to_string(err.count) + " rays (" + std::to_string(negative) + " with z<0)",
         kProjectTolPx);
  EXPECT_LE(err.value, kProjectTolPx) << "worst at " << err.where;
}

// cv::omnidir::undistortPoints (4.6) removes radtan by a fixed number (20) of fixed-point
// iterations m <- (md - tangential(m)) / radial(|m|), starting from md, with no stopping rule and
// no TermCriteria parameter; then it lifts m to the unit sphere (same closed form as palsim) and
// returns the PERSPECTIVE point (Xs.x / Xs.z, Xs.y / Xs.z) of the bearing -- not the MEI-plane
// point Xs / (Xs.z + xi) that "normalized" might suggest. On the negative plane that is still
// (x / z, y / z): the point of the antipodal ray, the sign of z is lost.
//
// Its error is therefore that of 20 linearly converging iterations. Neglecting the (tiny)
// tangential terms, the iteration is r <- rd / R(r) with R(r) = 1 + k1 r^2 + k2 r^4. Its rate at
// the fixed point is c(r) = 2 r^2 |k1 + 2 k2 r^2| / R(r) and its initial error is
// |rd - r| = r |R(r) - 1|, so after 20 iterations the MEI-plane radius is off by
// e20 = c^20 r |R - 1|. With r(theta) = sin / (cos + xi), dr/dtheta = (1 + xi cos) / (cos + xi)^2,
// the bearing is off by e20 / (dr/dtheta). c grows with r: ~0.20 at 80 deg, 0.27 at 90 deg, 0.36
// at 100 deg, ~0.8 near the domain edge (146 deg), so OpenCV's result is at rounding level only up
// to ~80 deg.
//
// Rounding adds to that: palsim's radtan Newton stops at a residual of 16 eps (1 + |md|), i.e. an
// error of 16 eps (1 + |md|) / (1 + 3 k1 r^2 + 5 k2 r^4) on the MEI plane (inverse radial
// Jacobian: 1.4 at 80 deg, 1.6 at 90 deg, 6.4 at the domain edge), and each lift a few ulps
// (4 eps).
struct OmnidirConvergence {
  double rate;         // c(r)
  double dr_dtheta;    // of the MEI-plane radius
  double plane_err;    // e20 on the MEI plane
  double plane_round;  // rounding on the MEI plane
  // Bound on the angle between OpenCV's and palsim's bearings: twice the first-order model, plus
  // rounding, plus 1e-13 rad for the rounding of the angle itself.
  double angleBound() const { return (2.0 * plane_err + plane_round) / dr_dtheta + 1e-13; }
};

OmnidirConvergence omnidirConvergence(const MeiCamera<double>& cam, double theta) {
  const auto p = cam.params();
  const double xi = p(0), k1 = p(1), k2 = p(2);
  const double r = std::sin(theta) / (std::cos(theta) + xi), r2 = r * r;
  const double radial = 1.0 + k1 * r2 + k2 * r2 * r2;
  const double rate = 2.0 * r2 * std::abs(k1 + 2.0 * k2 * r2) / radial;
  const double plane_err = std::pow(rate, 20) * r * std::abs(radial - 1.0);
  const double dr_dtheta = (1.0 + xi * std::cos(theta)) / std::pow(std::cos(theta) + xi, 2);
  const double eps = std::numeric_limits<double>::epsilon();
  const double plane_round =
      16.0 * eps * (1.0 + r * radial) / (1.0 + 3.0 * k1 * r2 + 5.0 * k2 * r2 * r2) + 4.0 * eps;
  return {rate, dr_dtheta, plane_err, plane_round};
}

// Angle between two directions, accurate for tiny angles.
double angleBetween(const Vector3d& a, const Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

// The comparison the brief asks for: palsim's bearing b turned into OpenCV's representation
// (b.x / b.z, b.y / b.z), on z > 0, up to 80 deg where that representation is well conditioned
// (|x/z| <= 5.7). At 80 deg e20 = 1e-15 (c = 0.20) and the rounding is ~9e-15 on the MEI plane;
// d(x/z)/dm = (1 + tan^2) / (dr/dtheta) = 33 / 0.64 = 52, so the error is at most
// ~52 * (2 * 1e-15 + 9e-15) ~ 6e-13: kOmnidirUndistortTol = 1e-12.
constexpr double kOmnidirUndistortTol = 1e-12;

TEST(OpenCvReference, MeiUnprojectMatchesOmnidirUndistortOnPositivePlane) {
  const MeiCamera<double> cam = makeMei();
  const std::vector<Vector2d> pixels = pixelGrid(cam.width(), cam.height(), 2.0);
  std::vector<cv::Vec2d> cv_und;
  cv::omnidir::undistortPoints(toCv(pixels), cv_und, omnidirK(cam), omnidirD(cam), cam.params()(0),
                               cv::Matx33d::eye());
  ASSERT_EQ(cv_und.size(), pixels.size());
  MaxError plane;
  for (size_t i = 0; i < pixels.size(); ++i) {
    Vector3d b;
    if (!cam.unproject(pixels[i], &b) || !(b.z() > 0.0) || thetaOfRay(b) > deg(80.0)) continue;
    plane.add((b.head<2>() / b.z() - toEigen(cv_und[i])).norm(), pixels[i]);
  }
  ASSERT_GT(plane.count, 20000);
  report("omnidir_undistort_max_err_normalized", "omnidir undistort (x/z, y/z)", plane,
         "(normalized)", std::to_string(plane.count) + " pixels with theta<=80deg",
         kOmnidirUndistortTol);
  EXPECT_LE(plane.value, kOmnidirUndistortTol) << "worst at " << plane.where;
}

// Over the whole valid region, both planes: OpenCV's bearing (x, y, 1) / |.| -- mirrored back when
// palsim's bearing has z < 0 -- agrees with palsim's to within its 20-iteration budget,
// OmnidirConvergence::angleBound() at each pixel. The test also measures how far OpenCV's answer
// reprojects from the input pixel (no claim: that is OpenCV's accuracy, not palsim's), and checks
// that palsim's own bearing reprojects onto it: the disagreement near the domain edge, where both
// lifts are ill-conditioned (dr/dtheta -> 0), is OpenCV's. palsim's round-trip residual is its
// radtan stopping residual 16 eps (1 + |md|) times gamma (~2e-12 px) plus one projection: within
// kProjectTolPx.
TEST(OpenCvReference, OmnidirUndistortIsBoundByItsIterationBudgetAndMirrorsNegativePlane) {
  const MeiCamera<double> cam = makeMei();
  const std::vector<Vector2d> pixels = pixelGrid(cam.width(), cam.height(), 2.0);
  std::vector<cv::Vec2d> cv_und;
  cv::omnidir::undistortPoints(toCv(pixels), cv_und, omnidirK(cam), omnidirD(cam), cam.params()(0),
                               cv::Matx33d::eye());
  ASSERT_EQ(cv_und.size(), pixels.size());
  MaxError pos, neg, neg_px, below_100, ours_px;
  int over_budget = 0;
  double max_ratio = 0.0;
  for (size_t i = 0; i < pixels.size(); ++i) {
    Vector3d b;
    if (!cam.unproject(pixels[i], &b)) continue;
    const double theta = thetaOfRay(b);
    Vector3d ref = Vector3d(cv_und[i][0], cv_und[i][1], 1.0).normalized();
    if (b.z() < 0.0) ref = -ref;  // OpenCV returns the antipode's perspective point
    const double err = angleBetween(b, ref);
    Vector2d px_ours;
    cam.project(b, &px_ours);
    ours_px.add((px_ours - pixels[i]).norm(), pixels[i]);
    const OmnidirConvergence conv = omnidirConvergence(cam, theta);
    const double bound = conv.angleBound();
    max_ratio = std::max(max_ratio, err / bound);
    if (!(err <= bound) && ++over_budget <= 5) {
      ADD_FAILURE() << "OpenCV off by " << err << " rad > bound " << bound << " at "
                    << MaxError::describe(pixels[i]) << ", theta " << theta * 180.0 / kPi
                    << " deg, rate " << conv.rate;
    }
    (b.z() > 0.0 ? pos : neg).add(err, pixels[i]);
    if (b.z() < 0.0) {
      if (theta <= deg(100.0)) below_100.add(err, pixels[i]);
      Vector2d px;
      cam.project(ref, &px);  // ref is on palsim's side of the sphere: compare its pixel
      neg_px.add((px - pixels[i]).norm(), pixels[i]);
    }
  }
  EXPECT_EQ(over_budget, 0);
  ASSERT_GT(neg.count, 10000);
  // The bound grows with theta, so the per-pixel check implies these two summaries.
  const OmnidirConvergence at90 = omnidirConvergence(cam, deg(90.0));
  const OmnidirConvergence at100 = omnidirConvergence(cam, deg(100.0));
  EXPECT_LE(pos.value, at90.angleBound());
  EXPECT_LE(below_100.value, at100.angleBound());
  report("omnidir_undistort_zpos_max_err_rad", "omnidir undistort bearing, z>0", pos, "rad",
         std::to_string(pos.count) + " pixels", at90.angleBound());
  report("omnidir_undistort_zneg_le100deg_max_err_rad",
         "omnidir undistort bearing (mirrored), z<0 and theta<=100deg", below_100, "rad",
         std::to_string(below_100.count) + " pixels", at100.angleBound());
  report("omnidir_undistort_zneg_max_err_rad", "omnidir undistort bearing (mirrored), z<0", neg,
         "rad", std::to_string(neg.count) + " pixels", kNaN);
  report("omnidir_undistort_zneg_reprojection_max_err_px",
         "omnidir undistort (mirrored), z<0, reprojection", neg_px, "px",
         std::to_string(neg_px.count) + " pixels", kNaN);
  report("mei_roundtrip_max_err_px", "palsim MEI project(unproject(px)) - px", ours_px, "px",
         std::to_string(ours_px.count) + " pixels", kProjectTolPx);
  EXPECT_LE(ours_px.value, kProjectTolPx) << "worst at " << ours_px.where;
  std::printf(
      "omnidir undistort error / iteration-budget bound: max %.3f (bound = 2x first-order "
      "model; tol is per pixel)\n",
      max_ratio);
}

// ---------------------------------------------------------------------------------------------
// 2. Kannala-Brandt vs cv::fisheye.

cv::Matx33d fisheyeK(const KannalaBrandtCamera<double>& cam) {
  const auto p = cam.params();
  return {p(0), 0.0, p(2), 0.0, p(1), p(3), 0.0, 0.0, 1.0};
}
cv::Vec4d fisheyeD(const KannalaBrandtCamera<double>& cam) {
  const auto p = cam.params();
  return {p(4), p(5), p(6), p(7)};
}

TEST(OpenCvReference, KannalaBrandtProjectMatchesFisheyeBelow90Deg) {
  const KannalaBrandtCamera<double> cam = makeKannalaBrandt();
  // OpenCV computes theta = atan(|(x, y)| / z): only z > 0 is meaningful to it.
  const std::vector<Vector3d> rays = rayGrid(0.0, deg(89.95), 200, 180);
  std::vector<cv::Vec2d> cv_px;
  cv::fisheye::projectPoints(toCv(rays), cv_px, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0),
                             fisheyeK(cam), fisheyeD(cam), 0.0);
  ASSERT_EQ(cv_px.size(), rays.size());
  MaxError err;
  for (size_t i = 0; i < rays.size(); ++i) {
    Vector2d px;
    if (!cam.project(rays[i], &px)) continue;
    err.add((px - toEigen(cv_px[i])).norm(), rays[i]);
  }
  EXPECT_EQ(err.count, static_cast<int>(rays.size()));
  EXPECT_EQ(expectSameAcceptance(cam, rays, cv_px), err.count);
  report("fisheye_project_max_err_px", "fisheye project", err, "px",
         std::to_string(err.count) + " rays (theta<90deg)", kProjectTolPx);
  EXPECT_LE(err.value, kProjectTolPx) << "worst at " << err.where;
}

// Documented difference: past 90 deg palsim uses the true angle theta = atan2(r, z), while OpenCV's
// atan(r / z) folds the ray onto its antipode: cv::fisheye sends (x, y, z), z < 0, to palsim's
// pixel of (-x, -y, -z), on the opposite side of the image.
TEST(OpenCvReference, FisheyeFoldsNegativePlaneOntoAntipode) {
  const KannalaBrandtCamera<double> cam = makeKannalaBrandt();
  const std::vector<Vector3d> rays = rayGrid(deg(90.5), deg(110.0), 40, 90);
  std::vector<cv::Vec2d> cv_px;
  cv::fisheye::projectPoints(toCv(rays), cv_px, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0),
                             fisheyeK(cam), fisheyeD(cam), 0.0);
  MaxError antipode;
  double min_gap = kInf;
  for (size_t i = 0; i < rays.size(); ++i) {
    Vector2d px, px_antipode;
    ASSERT_TRUE(cam.project(rays[i], &px)) << MaxError::describe(rays[i]);
    ASSERT_TRUE(cam.project(-rays[i], &px_antipode));
    antipode.add((px_antipode - toEigen(cv_px[i])).norm(), rays[i]);
    min_gap = std::min(min_gap, (px - toEigen(cv_px[i])).norm());
  }
  report("fisheye_negative_plane_vs_antipode_max_err_px", "fisheye(z<0) vs palsim(-ray)", antipode,
         "px", std::to_string(antipode.count) + " rays (90.5..110deg)", kProjectTolPx);
  EXPECT_LE(antipode.value, kProjectTolPx) << "worst at " << antipode.where;
  EXPECT_GT(min_gap, 500.0);  // and far from palsim's own pixel of the ray
}

// cv::fisheye::undistortPoints (4.6) takes a TermCriteria: Newton on theta_d(theta) = |md|, stopped
// when the Newton step is below epsilon. With epsilon = 1e-14 the last step is below 1e-14 and,
// Newton being quadratic, the error after it is at rounding level (~1e-15 rad). palsim's
// safeguarded Newton stops when its step or bracket is below 16 eps, which leaves theta within
// ~16 eps = 3.6e-15 rad. On the normalized plane the error is amplified by
// d tan(theta) / d theta = 1 + tan^2 <= 33 at 80 deg: <= 33 * (3.6e-15 + 1e-15) ~ 1.5e-13.
// kFisheyeUndistortTol = 1e-12 (2e-10 px at fx = 190). OpenCV clips theta_d to pi/2; at 80 deg
// theta_d is 1.40, below it.
constexpr double kFisheyeUndistortTol = 1e-12;

TEST(OpenCvReference, KannalaBrandtUnprojectMatchesFisheyeUndistort) {
  const KannalaBrandtCamera<double> cam = makeKannalaBrandt();
  const std::vector<Vector2d> pixels = pixelGrid(cam.width(), cam.height(), 2.0);
  std::vector<cv::Vec2d> cv_und;
  cv::fisheye::undistortPoints(
      toCv(pixels), cv_und, fisheyeK(cam), fisheyeD(cam), cv::noArray(), cv::noArray(),
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-14));
  ASSERT_EQ(cv_und.size(), pixels.size());
  MaxError err;
  for (size_t i = 0; i < pixels.size(); ++i) {
    Vector3d b;
    if (!cam.unproject(pixels[i], &b) || thetaOfRay(b) > deg(80.0)) continue;
    err.add((b.head<2>() / b.z() - toEigen(cv_und[i])).norm(), pixels[i]);
  }
  ASSERT_GT(err.count, 50000);
  report("fisheye_undistort_max_err_normalized", "fisheye undistort (x/z, y/z)", err,
         "(normalized)", std::to_string(err.count) + " pixels with theta<=80deg",
         kFisheyeUndistortTol);
  EXPECT_LE(err.value, kFisheyeUndistortTol) << "worst at " << err.where;
}

// ---------------------------------------------------------------------------------------------
// 3. Pinhole + radtan vs cv::projectPoints / cv::undistortPoints.

cv::Matx33d pinholeK(const PinholeRadtanCamera<double>& cam) {
  const auto p = cam.params();
  return {p(0), 0.0, p(2), 0.0, p(1), p(3), 0.0, 0.0, 1.0};
}
cv::Vec4d pinholeD(const PinholeRadtanCamera<double>& cam) {
  const auto p = cam.params();
  return {p(4), p(5), p(6), p(7)};
}

// Rays through a grid of the normalized plane that covers the image and a margin around it.
std::vector<Vector3d> pinholeRays() {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> log_len(-2.0, 2.0);
  std::vector<Vector3d> rays;
  for (double y = -0.75; y <= 0.75; y += 0.0075) {
    for (double x = -1.1; x <= 1.1; x += 0.0075) {
      rays.push_back(Vector3d(x, y, 1.0) * std::pow(10.0, log_len(rng)));
    }
  }
  return rays;
}

TEST(OpenCvReference, PinholeProjectMatchesProjectPoints) {
  const PinholeRadtanCamera<double> cam = makePinhole();
  const std::vector<Vector3d> rays = pinholeRays();
  std::vector<cv::Vec2d> cv_px;
  cv::projectPoints(toCv(rays), cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), pinholeK(cam),
                    pinholeD(cam), cv_px);
  ASSERT_EQ(cv_px.size(), rays.size());
  MaxError err;
  for (size_t i = 0; i < rays.size(); ++i) {
    Vector2d px;
    if (!cam.project(rays[i], &px)) continue;
    err.add((px - toEigen(cv_px[i])).norm(), rays[i]);
  }
  EXPECT_EQ(expectSameAcceptance(cam, rays, cv_px), err.count);
  ASSERT_GT(err.count, 20000);
  ASSERT_LT(err.count, static_cast<int>(rays.size()));  // the grid overhangs the image
  report("pinhole_project_max_err_px", "pinhole project", err, "px",
         std::to_string(err.count) + " rays in the image", kProjectTolPx);
  EXPECT_LE(err.value, kProjectTolPx) << "worst at " << err.where;
}

// cv::undistortPoints with a TermCriteria (the overload exported as undistortPointsIter) runs the
// fixed-point iteration m <- (md - tangential(m)) / radial(m) and stops when the reprojection error
// in pixels is below epsilon, else after maxCount iterations. epsilon = 1e-14 px is at or below
// the ~1e-13 px rounding of that reprojection, so the iteration may well run all 100 iterations;
// its contraction rate is <= ~0.4 at the EuRoC corners, so it reaches rounding level (~1e-16 on
// the normalized plane) long before. palsim's Newton stops at a residual of
// 16 eps (1 + |md|) <= 6.3e-15, i.e. <= 1.2e-14 on the normalized plane after the inverse Jacobian
// (1 / (1 + 3 k1 r^2 + 5 k2 r^4) <= 1.85 at the corners, r = 0.97).
// kPinholeUndistortTol = 1e-13 (~5e-11 px at fx = 458).
constexpr double kPinholeUndistortTol = 1e-13;

TEST(OpenCvReference, PinholeUnprojectMatchesUndistortPoints) {
  const PinholeRadtanCamera<double> cam = makePinhole();
  const std::vector<Vector2d> pixels = pixelGrid(cam.width(), cam.height(), 2.0);
  std::vector<cv::Vec2d> cv_und;
  cv::undistortPoints(
      toCv(pixels), cv_und, pinholeK(cam), pinholeD(cam), cv::noArray(), cv::noArray(),
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-14));
  ASSERT_EQ(cv_und.size(), pixels.size());
  MaxError err;
  for (size_t i = 0; i < pixels.size(); ++i) {
    Vector3d b;
    if (!cam.unproject(pixels[i], &b)) continue;
    err.add((b.head<2>() / b.z() - toEigen(cv_und[i])).norm(), pixels[i]);
  }
  EXPECT_EQ(err.count, static_cast<int>(pixels.size()));  // every pixel of the frame lifts
  report("pinhole_undistort_max_err_normalized", "pinhole undistort (x/z, y/z)", err,
         "(normalized)", std::to_string(err.count) + " pixels", kPinholeUndistortTol);
  EXPECT_LE(err.value, kPinholeUndistortTol) << "worst at " << err.where;
}

// 4. Documented difference: cv::projectPoints divides by z whatever its sign, so a ray behind the
// camera lands on the pixel of its antipode (and z = 0 is replaced by 1); palsim's pinhole refuses
// both (project() false, pixel NaN).
TEST(OpenCvReference, PinholeRefusesRaysBehindTheCameraWhereOpenCvMirrors) {
  const PinholeRadtanCamera<double> cam = makePinhole();
  std::vector<Vector3d> front;
  for (const Vector3d& r : pinholeRays()) {
    Vector2d px;
    if (cam.project(r, &px)) front.push_back(r);
  }
  ASSERT_GT(front.size(), 1000u);
  std::vector<Vector3d> behind, on_plane;
  for (const Vector3d& r : front) {
    behind.push_back(-r);
    on_plane.emplace_back(r.x(), r.y(), 0.0);
  }
  std::vector<cv::Vec2d> cv_behind, cv_on_plane;
  cv::projectPoints(toCv(behind), cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), pinholeK(cam),
                    pinholeD(cam), cv_behind);
  cv::projectPoints(toCv(on_plane), cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), pinholeK(cam),
                    pinholeD(cam), cv_on_plane);
  MaxError mirror;
  int refused = 0, on_plane_refused = 0, on_plane_cv_finite = 0;
  for (size_t i = 0; i < front.size(); ++i) {
    Vector2d px, px_front;
    const bool ok = cam.project(behind[i], &px);
    refused += !ok && px.array().isNaN().all();
    cam.project(front[i], &px_front);
    mirror.add((px_front - toEigen(cv_behind[i])).norm(), behind[i]);
    const bool ok0 = cam.project(on_plane[i], &px);
    on_plane_refused += !ok0 && px.array().isNaN().all();
    on_plane_cv_finite += std::isfinite(cv_on_plane[i][0]) && std::isfinite(cv_on_plane[i][1]);
  }
  const int n = static_cast<int>(front.size());
  EXPECT_EQ(refused, n);
  EXPECT_EQ(on_plane_refused, n);
  EXPECT_EQ(on_plane_cv_finite, n);  // OpenCV makes up a pixel for z = 0
  report("pinhole_behind_vs_mirror_max_err_px", "cv::projectPoints(z<0) vs palsim(-ray)", mirror,
         "px", std::to_string(n) + " rays", kProjectTolPx);
  EXPECT_LE(mirror.value, kProjectTolPx) << "worst at " << mirror.where;
  std::printf(
      "pinhole refuses %d/%d rays with z<0 and %d/%d with z=0 (NaN pixel); OpenCV gives a "
      "finite pixel for all of them\n",
      refused, n, on_plane_refused, n);
}

// ---------------------------------------------------------------------------------------------
// 5. The float instantiations against OpenCV (in double, fed the float-rounded parameters and
// rays, so that only palsim's float arithmetic is measured). Same error model as kProjectTolPx
// with the unit roundoff of float: 10 * 5.5 * 6e-8 * 400 px ~ 1.3e-3 px.
constexpr double kFloatProjectTolPx = 2e-3;

template <typename FloatCamera>
MaxError floatProjectionError(
    const FloatCamera& cam, const std::vector<Vector3d>& rays_in,
    const std::function<std::vector<cv::Vec2d>(const std::vector<cv::Vec3d>&)>& cv_project) {
  std::vector<Vector3d> rays;  // rounded to float, so both sides see the same ray
  for (const Vector3d& r : rays_in) rays.push_back(r.cast<float>().cast<double>());
  const std::vector<cv::Vec2d> cv_px = cv_project(toCv(rays));
  MaxError err;
  for (size_t i = 0; i < rays.size(); ++i) {
    Vec2<float> px;
    if (!cam.project(rays[i].cast<float>(), &px)) continue;
    err.add((px.cast<double>() - toEigen(cv_px[i])).norm(), rays[i]);
  }
  return err;
}

TEST(OpenCvReference, FloatModelsProjectLikeOpenCv) {
  const cv::Vec3d zero(0, 0, 0);
  {
    const MeiCamera<double> cam_d = makeMei();
    const MeiCamera<float> cam(cam_d.width(), cam_d.height(), cam_d.params().cast<float>());
    const MeiCamera<double> ref(cam_d.width(), cam_d.height(), cam.params().cast<double>());
    const std::vector<Vector3d> rays = rayGrid(0.0, cam_d.thetaMaxRad() * (1 - 1e-4), 100, 90);
    const MaxError err = floatProjectionError(cam, rays, [&](const std::vector<cv::Vec3d>& x) {
      std::vector<cv::Vec2d> px;
      cv::omnidir::projectPoints(x, px, zero, zero, omnidirK(ref), ref.params()(0), omnidirD(ref));
      return px;
    });
    EXPECT_EQ(err.count, static_cast<int>(rays.size()));
    report("omnidir_project_float_max_err_px", "omnidir project, MeiCamera<float>", err, "px",
           std::to_string(err.count) + " rays", kFloatProjectTolPx);
    EXPECT_LE(err.value, kFloatProjectTolPx) << "worst at " << err.where;
  }
  {
    const KannalaBrandtCamera<double> cam_d = makeKannalaBrandt();
    KannalaBrandtCamera<float> cam(cam_d.width(), cam_d.height(), cam_d.params().cast<float>());
    cam.setBand(0.0f, static_cast<float>(cam_d.thetaMaxRad()));
    const KannalaBrandtCamera<double> ref(cam_d.width(), cam_d.height(),
                                          cam.params().cast<double>());
    const std::vector<Vector3d> rays = rayGrid(0.0, deg(89.95), 100, 90);
    const MaxError err = floatProjectionError(cam, rays, [&](const std::vector<cv::Vec3d>& x) {
      std::vector<cv::Vec2d> px;
      cv::fisheye::projectPoints(x, px, zero, zero, fisheyeK(ref), fisheyeD(ref), 0.0);
      return px;
    });
    EXPECT_EQ(err.count, static_cast<int>(rays.size()));
    report("fisheye_project_float_max_err_px", "fisheye project, KannalaBrandtCamera<float>", err,
           "px", std::to_string(err.count) + " rays", kFloatProjectTolPx);
    EXPECT_LE(err.value, kFloatProjectTolPx) << "worst at " << err.where;
  }
  {
    const PinholeRadtanCamera<double> cam_d = makePinhole();
    const PinholeRadtanCamera<float> cam(cam_d.width(), cam_d.height(),
                                         cam_d.params().cast<float>());
    const PinholeRadtanCamera<double> ref(cam_d.width(), cam_d.height(),
                                          cam.params().cast<double>());
    const MaxError err =
        floatProjectionError(cam, pinholeRays(), [&](const std::vector<cv::Vec3d>& x) {
          std::vector<cv::Vec2d> px;
          cv::projectPoints(x, zero, zero, pinholeK(ref), pinholeD(ref), px);
          return px;
        });
    EXPECT_GT(err.count, 20000);
    report("pinhole_project_float_max_err_px", "pinhole project, PinholeRadtanCamera<float>", err,
           "px", std::to_string(err.count) + " rays", kFloatProjectTolPx);
    EXPECT_LE(err.value, kFloatProjectTolPx) << "worst at " << err.where;
  }
}

}  // namespace
}  // namespace palsim::camera
