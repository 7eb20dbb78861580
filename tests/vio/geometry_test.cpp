// vio/geometry: relative pose, absolute pose, triangulation, tangent basis and parallax on unit
// bearings, on synthetic PAL scenes that include points behind the image plane (z < 0) and points
// near it (|z| < 0.05).
//
// Noise model: isotropic angular noise σ per tangent axis of every bearing, with σ = 0.5 px over the
// band-average radial scale of the built-in PAL calibration (config/calib/pal_camodocal.yaml:
// 340 px over 38.1..116.8 deg, about 247 px/rad, so σ ≈ 2.0e-3 rad ≈ 0.116 deg).
//
// How the noisy tolerances are derived (tests *Noise*): to first order an estimate θ̂ of a quantity
// observed through residuals r_k with Jacobians J_k and noise σ has covariance σ² (Σ J_kᵀ J_k)⁻¹
// (for the estimators here — least squares of the Sampson error / the sphere residual, which are
// first-order maximum likelihood — this is also the Cramér-Rao bound). The Mahalanobis distance
// d² = eᵀ (Σ J_kᵀ J_k / σ²) e of the error e is then χ²(dof). Each trial asserts d² below the χ²
// quantile with tail probability 1e-6 (a correct implementation fails one trial once in 10^6), and
// the sum over M independent trials, χ²(M dof), is asserted between its 1e-6 lower and upper
// quantiles: the upper bound says the estimator attains the bound (not, say, 2x worse); the lower
// bound says the information used in the test is not overstated (which would make the test loose).
// Quantiles: regularized incomplete gamma, computed offline (values in each test).

#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include "common/splitmix64.h"
#include "sim/io/calibration_io.h"
#include "tests/vio/geometry_scenes.h"
#include "vio/geometry/absolute_pose.h"
#include "vio/geometry/bearing.h"
#include "vio/geometry/geometry_internal.h"
#include "vio/geometry/relative_pose.h"
#include "vio/geometry/triangulation.h"

namespace palsim::vio {
namespace {

using testing::Band;
using testing::kDeg;

// ---- The PAL of the paper: band and noise ------------------------------------------------------

struct Pal {
  Band band;         ///< the calibration's valid band (38.1..116.8 deg)
  double sigma_rad;  ///< 0.5 px in angle at the band-average radial scale
};

const Pal& pal() {
  static const Pal p = [] {
    const io::Calibration calib = io::readCalibration(PALSIM_SOURCE_DIR "/config/calib/pal_camodocal.yaml");
    const camera::Camera& cam = calib.camera;
    // Radial pixel distance between the band's edges, averaged over azimuths (the principal point
    // is not needed: the two pixels lie on one radial line).
    double radial_px = 0;
    const int kAzimuths = 8;
    for (int a = 0; a < kAzimuths; ++a) {
      const double phi = 2 * M_PI * a / kAzimuths;
      auto ray = [&](double theta) {
        return Eigen::Vector3d(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi),
                               std::cos(theta));
      };
      Eigen::Vector2d px_lo, px_hi;
      cam.project(ray(cam.thetaMinRad()), &px_lo);
      cam.project(ray(cam.thetaMaxRad()), &px_hi);
      radial_px += (px_hi - px_lo).norm() / kAzimuths;
    }
    const double px_per_rad = radial_px / (cam.thetaMaxRad() - cam.thetaMinRad());
    return Pal{Band{cam.thetaMinRad(), cam.thetaMaxRad()}, 0.5 / px_per_rad};
  }();
  return p;
}

// The behind-the-image-plane part of the PAL band (every bearing has z < -0.03).
Band negativeBand() { return Band{92 * kDeg, pal().band.hi_rad}; }

double rotationErrorRad(const Eigen::Matrix3d& R_est, const Eigen::Matrix3d& R_true) {
  return internal::logSO3(R_est * R_true.transpose()).norm();
}

// The scene must exercise what LF-VIO's x/z code cannot: bearings behind and near the image plane.
void expectNegativeAndEquatorial(const std::vector<Eigen::Vector3d>& f) {
  int negative = 0, equatorial = 0;
  for (const Eigen::Vector3d& v : f) {
    negative += v.z() < 0;
    equatorial += std::abs(v.z()) < 0.05;
  }
  ASSERT_GT(negative, 0) << "the scene has no bearing with z < 0";
  ASSERT_GT(equatorial, 0) << "the scene has no bearing with |z| < 0.05";
}

// Fisher information (σ = 1) of the 5-dof relative pose (left rotation increment, tangent increment
// of t) from the Sampson residuals of `inliers`, at (R_2_1, t_2_1 unit).
Eigen::Matrix<double, 5, 5> relativeInformation(const Eigen::Matrix3d& R_2_1, const Eigen::Vector3d& t_2_1,
                                                const std::vector<Eigen::Vector3d>& f1,
                                                const std::vector<Eigen::Vector3d>& f2,
                                                const std::vector<std::uint8_t>& inliers) {
  Eigen::Matrix<double, 5, 5> I = Eigen::Matrix<double, 5, 5>::Zero();
  Eigen::Matrix<double, 1, 5> J;
  for (std::size_t k = 0; k < f1.size(); ++k) {
    if (!inliers[k]) continue;
    internal::sampsonResidual(R_2_1, t_2_1, f1[k], f2[k], &J);
    I += J.transpose() * J;
  }
  return I;
}

// ---- 1. Noise-free recovery ----------------------------------------------------------------------
//
// Tolerance 1e-9 (rad for rotations and directions, m relative to the point distance): with exact
// data the refits converge to rounding (~1e-15 times a condition number of at most ~1e3 for these
// scenes); 1e-9 is that with six orders of margin, and still far below any noise the estimator
// will ever see (σ ≈ 2e-3).

class RelativeSolvers : public ::testing::TestWithParam<RelativePoseOptions::Solver> {};

TEST_P(RelativeSolvers, NoiseFreeRecoversRotationAndTranslationDirection) {
  SplitMix64 rng(11);
  for (int trial = 0; trial < 10; ++trial) {
    const auto s = testing::makeTwoViewScene(rng, 200, 0.5, 60 * kDeg, pal().band, pal().band, 1 * kDeg);
    expectNegativeAndEquatorial(s.f1);
    expectNegativeAndEquatorial(s.f2);
    RelativePoseOptions o;
    o.solver = GetParam();
    o.seed = std::uint64_t(trial);
    const RelativePose rp = estimateRelativePose(s.f1, s.f2, o);
    ASSERT_TRUE(rp.ok);
    EXPECT_LT(rotationErrorRad(rp.R_2_1, s.R_2_1), 1e-9);
    EXPECT_LT(angleRad(rp.t_2_1, s.t_2_1), 1e-9);  // direction and sign
    EXPECT_NEAR(rp.t_2_1.norm(), 1.0, 1e-12);
    EXPECT_EQ(rp.num_inliers, 200);
    // Every point has >= 1 deg parallax and lies in front of both cameras: the cheirality count is
    // exact, and it is what picked (R, t) among the four decompositions.
    EXPECT_EQ(rp.num_in_front, 200);
    EXPECT_EQ(std::count(rp.inliers.begin(), rp.inliers.end(), 1), 200);
  }
}

INSTANTIATE_TEST_SUITE_P(Geometry, RelativeSolvers,
                         ::testing::Values(RelativePoseOptions::Solver::kStewenius,
                                           RelativePoseOptions::Solver::kNister,
                                           RelativePoseOptions::Solver::kEightPoint));

class AbsoluteSolvers : public ::testing::TestWithParam<AbsolutePoseOptions::Solver> {};

TEST_P(AbsoluteSolvers, NoiseFreeRecoversPose) {
  SplitMix64 rng(12);
  for (int trial = 0; trial < 10; ++trial) {
    const auto s = testing::makePnpScene(rng, 100, pal().band);
    expectNegativeAndEquatorial(s.f_cam);
    AbsolutePoseOptions o;
    o.solver = GetParam();
    o.seed = std::uint64_t(trial);
    const AbsolutePose ap = estimateAbsolutePose(s.f_cam, s.p_world, o);
    ASSERT_TRUE(ap.ok);
    EXPECT_LT(rotationErrorRad(ap.R_world_cam, s.R_world_cam), 1e-9);
    EXPECT_LT((ap.t_world_cam - s.t_world_cam).norm(), 1e-9);
    EXPECT_EQ(ap.num_inliers, 100);
  }
}

INSTANTIATE_TEST_SUITE_P(Geometry, AbsoluteSolvers,
                         ::testing::Values(AbsolutePoseOptions::Solver::kKneip,
                                           AbsolutePoseOptions::Solver::kGao,
                                           AbsolutePoseOptions::Solver::kEPnP));

TEST(Triangulation, NoiseFreeRecoversPointsFromTwoAndFourViews) {
  SplitMix64 rng(13);
  const auto s = testing::makeTwoViewScene(rng, 300, 0.5, 60 * kDeg, pal().band, pal().band, 1 * kDeg);
  expectNegativeAndEquatorial(s.f1);
  // An arbitrary world frame: camera 1 at T_world_cam1, camera 2 from the scene's relative pose.
  const Eigen::Matrix3d R_cam1_world = testing::randomRotation(rng);
  const Eigen::Vector3d t_cam1_world(1.5, -2.0, 0.7);
  const Eigen::Matrix3d R_cam2_world = s.R_2_1 * R_cam1_world;
  const Eigen::Vector3d t_cam2_world = s.R_2_1 * t_cam1_world + s.t_2_1;
  int triangulated = 0;
  for (std::size_t k = 0; k < s.f1.size(); ++k) {
    const Eigen::Vector3d X_world = R_cam1_world.transpose() * (s.X_1[k] - t_cam1_world);
    std::vector<TriangulationView> views{{R_cam1_world, t_cam1_world, s.f1[k]},
                                         {R_cam2_world, t_cam2_world, s.f2[k]}};
    const auto X = triangulate(views);  // every point has >= 1 deg parallax: the default gate passes
    ASSERT_TRUE(X.has_value()) << "point " << k;
    EXPECT_LT((*X - X_world).norm(), 1e-9 * X_world.norm()) << "point " << k;
    // Two more views (arbitrary poses looking at the point from 1 m away in random directions).
    for (int extra = 0; extra < 2; ++extra) {
      const Eigen::Matrix3d R = testing::randomRotation(rng);
      const Eigen::Vector3d centre = X_world + testing::randomUnit(rng);
      const Eigen::Vector3d t = -R * centre;
      views.push_back({R, t, (R * X_world + t).normalized()});
    }
    const auto X4 = triangulate(views);
    ASSERT_TRUE(X4.has_value());
    EXPECT_LT((*X4 - X_world).norm(), 1e-9 * X_world.norm());
    ++triangulated;
  }
  EXPECT_EQ(triangulated, 300);
}

// ---- 2. Gross outliers -----------------------------------------------------------------------------
//
// Inliers carry bounded noise: each bearing is moved by at most 2σ (0.23 deg). To first order the
// Sampson error is |g1·δ1 + g2·δ2| / |(g1, g2)| <= |(δ1, δ2)| <= 2√2 σ = 0.33 deg under the true pose
// (Cauchy-Schwarz), asserted below; the estimate differs from the truth by ~σ/√140 per degree of
// freedom, which moves an error by a few hundredths of a degree. So every inlier stays below the
// 0.5 deg threshold with ~0.15 deg to spare. Outliers get a random band bearing in view 2, kept only
// if its Sampson error under the true pose is >= 5 deg: ten times the threshold, which no
// hundredth-of-a-degree pose error can bring under it. 30 % of 200 are outliers. They are placed on
// points at least 30 deg from the epipole in view 1: near an epipole the epipolar constraint cannot
// see a mismatch at all (d <= tan of the bearing's angle to its epipolar plane, which is small for
// every partner there), so no correct method could tell such an "outlier" from an inlier.

TEST_P(RelativeSolvers, ThirtyPercentOutliersGiveExactlyTheTrueInlierSet) {
  SplitMix64 rng(21);
  const double sigma = pal().sigma_rad;
  for (int trial = 0; trial < 5; ++trial) {
    const auto s = testing::makeTwoViewScene(rng, 200, 0.5, 60 * kDeg, pal().band, pal().band);
    const Eigen::Vector3d t_unit = s.t_2_1.normalized();
    const Eigen::Vector3d epipole_1 = -(s.R_2_1.transpose() * t_unit);  // camera 2's centre, frame 1
    std::vector<Eigen::Vector3d> f1 = s.f1, f2 = s.f2;
    std::vector<std::uint8_t> truth(200, 1);
    int outliers = 0;
    for (int k = 0; k < 200; ++k) {
      const std::size_t i = std::size_t(k);
      f1[i] = testing::perturb(rng, f1[i], sigma, 2.0);
      const double from_epipole = std::min(angleRad(f1[i], epipole_1), angleRad(f1[i], -epipole_1));
      if (outliers < 60 && k % 2 == 0 && from_epipole > 30 * kDeg) {
        truth[i] = 0;
        ++outliers;
        int tries = 0;
        do {
          f2[i] = testing::bandBearing(rng, pal().band.lo_rad, pal().band.hi_rad);
          ASSERT_LT(++tries, 100000);
        } while (epipolarErrorRad(s.R_2_1, t_unit, f1[i], f2[i]) < 5 * kDeg);
      } else {
        f2[i] = testing::perturb(rng, f2[i], sigma, 2.0);
        ASSERT_LT(epipolarErrorRad(s.R_2_1, t_unit, f1[i], f2[i]), 0.335 * kDeg);
      }
    }
    ASSERT_EQ(outliers, 60);
    RelativePoseOptions o;
    o.solver = GetParam();
    o.seed = std::uint64_t(100 + trial);
    const RelativePose rp = estimateRelativePose(f1, f2, o);
    ASSERT_TRUE(rp.ok);
    EXPECT_EQ(rp.inliers, truth) << "trial " << trial;
    EXPECT_EQ(rp.num_inliers, 140);
    // The pose is a side claim here; its noise bound is the subject of the noise test.
    EXPECT_LT(rotationErrorRad(rp.R_2_1, s.R_2_1), 0.1 * kDeg);
    EXPECT_LT(angleRad(rp.t_2_1, s.t_2_1), 2 * kDeg);
  }
}

// Absolute pose: inliers moved by at most 2σ = 0.23 deg, threshold 1 deg (the default); outliers get
// a random band bearing >= 10 deg from the true projection (ten times the threshold).
TEST_P(AbsoluteSolvers, ThirtyPercentOutliersGiveExactlyTheTrueInlierSet) {
  SplitMix64 rng(22);
  const double sigma = pal().sigma_rad;
  for (int trial = 0; trial < 5; ++trial) {
    auto s = testing::makePnpScene(rng, 100, pal().band);
    std::vector<std::uint8_t> truth(100, 1);
    for (int k = 0; k < 100; ++k) {
      const Eigen::Vector3d f_true = s.f_cam[std::size_t(k)];
      if (k % 10 < 3) {
        truth[std::size_t(k)] = 0;
        do s.f_cam[std::size_t(k)] = testing::bandBearing(rng, pal().band.lo_rad, pal().band.hi_rad);
        while (angleRad(s.f_cam[std::size_t(k)], f_true) < 10 * kDeg);
      } else {
        s.f_cam[std::size_t(k)] = testing::perturb(rng, f_true, sigma, 2.0);
      }
    }
    AbsolutePoseOptions o;
    o.solver = GetParam();
    o.seed = std::uint64_t(200 + trial);
    const AbsolutePose ap = estimateAbsolutePose(s.f_cam, s.p_world, o);
    ASSERT_TRUE(ap.ok);
    EXPECT_EQ(ap.inliers, truth) << "trial " << trial;
    EXPECT_EQ(ap.num_inliers, 70);
  }
}

// ---- 3. 0.5 px noise: errors against the first-order covariance ------------------------------------

TEST(RelativePoseNoise, ErrorsMatchTheFirstOrderCovariance) {
  // 40 trials of 200 points, baseline 0.5 m, Gaussian noise σ on both bearings (unbounded).
  // d² ~ χ²(5) per trial: 1e-6 upper quantile 35.89. Sum over 40 trials ~ χ²(200): 1e-6 quantiles
  // 118.87 and 309.84.
  SplitMix64 rng(31);
  const double sigma = pal().sigma_rad;
  double sum_d2 = 0;
  const int kTrials = 40;
  for (int trial = 0; trial < kTrials; ++trial) {
    const auto s = testing::makeTwoViewScene(rng, 200, 0.5, 60 * kDeg, pal().band, pal().band);
    std::vector<Eigen::Vector3d> f1 = s.f1, f2 = s.f2;
    for (auto& f : f1) f = testing::perturb(rng, f, sigma);
    for (auto& f : f2) f = testing::perturb(rng, f, sigma);
    RelativePoseOptions o;
    o.seed = std::uint64_t(trial);
    const RelativePose rp = estimateRelativePose(f1, f2, o);
    ASSERT_TRUE(rp.ok);
    const Eigen::Vector3d t_unit = s.t_2_1.normalized();
    Eigen::Matrix<double, 5, 1> e;
    e.head<3>() = internal::logSO3(rp.R_2_1 * s.R_2_1.transpose());
    e.tail<2>() = tangentBasis(t_unit) * (rp.t_2_1 - t_unit);
    // The information at the true pose, from the noisy bearings the estimator used.
    const Eigen::Matrix<double, 5, 5> I =
        relativeInformation(s.R_2_1, t_unit, f1, f2, rp.inliers) / (sigma * sigma);
    const double d2 = e.dot(I * e);
    EXPECT_LT(d2, 35.89) << "trial " << trial << ": rotation error " << e.head<3>().norm() / kDeg << " deg";
    sum_d2 += d2;
  }
  std::printf("[ info     ] relative pose: sum of d^2 over %d trials = %.1f (chi^2(200): mean 200)\n",
              kTrials, sum_d2);
  EXPECT_GT(sum_d2, 118.87);
  EXPECT_LT(sum_d2, 309.84);
}

TEST(AbsolutePoseNoise, ErrorsMatchTheFirstOrderCovariance) {
  // 40 trials of 100 points, noise σ on the bearings (unbounded); error in the refinement's
  // parameterization (left rotation increment of R_cam_world, increment of t_cam_world).
  // d² ~ χ²(6): 1e-6 upper quantile 38.26. Sum ~ χ²(240): 1e-6 quantiles 149.84 and 358.88.
  SplitMix64 rng(32);
  const double sigma = pal().sigma_rad;
  double sum_d2 = 0;
  for (int trial = 0; trial < 40; ++trial) {
    auto s = testing::makePnpScene(rng, 100, pal().band);
    for (auto& f : s.f_cam) f = testing::perturb(rng, f, sigma);
    AbsolutePoseOptions o;
    o.seed = std::uint64_t(trial);
    const AbsolutePose ap = estimateAbsolutePose(s.f_cam, s.p_world, o);
    ASSERT_TRUE(ap.ok);
    const Eigen::Matrix3d R_cw = s.R_world_cam.transpose();
    const Eigen::Vector3d t_cw = -R_cw * s.t_world_cam;
    const Eigen::Matrix3d R_cw_est = ap.R_world_cam.transpose();
    const Eigen::Vector3d t_cw_est = -R_cw_est * ap.t_world_cam;
    Eigen::Matrix<double, 6, 1> e;
    e << internal::logSO3(R_cw_est * R_cw.transpose()), t_cw_est - t_cw;
    Eigen::Matrix<double, 6, 6> I = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 2, 6> J;
    for (std::size_t k = 0; k < s.f_cam.size(); ++k) {
      if (!ap.inliers[k]) continue;
      internal::sphereResidual(R_cw, t_cw, s.p_world[k], s.f_cam[k], &J);
      I += J.transpose() * J / (sigma * sigma);
    }
    const double d2 = e.dot(I * e);
    EXPECT_LT(d2, 38.26) << "trial " << trial;
    sum_d2 += d2;
  }
  std::printf("[ info     ] absolute pose: sum of d^2 over 40 trials = %.1f (chi^2(240): mean 240)\n",
              sum_d2);
  EXPECT_GT(sum_d2, 149.84);
  EXPECT_LT(sum_d2, 358.88);
}

TEST(TriangulationNoise, ErrorsMatchTheFirstOrderCovariance) {
  // 200 points seen from two views 1 m apart with >= 5 deg parallax (first-order error analysis of
  // depth holds to ~3 %; at 1 deg the depth error would be ~16 % and visibly non-Gaussian), noise σ
  // on both bearings. d² ~ χ²(3): 1e-6 upper quantile 30.66. Sum ~ χ²(600): 449.48 and 779.28.
  SplitMix64 rng(33);
  const double sigma = pal().sigma_rad;
  const auto s = testing::makeTwoViewScene(rng, 200, 1.0, 60 * kDeg, pal().band, pal().band, 5 * kDeg);
  const Eigen::Matrix3d R1 = Eigen::Matrix3d::Identity(), R2 = s.R_2_1;
  const Eigen::Vector3d t1 = Eigen::Vector3d::Zero(), t2 = s.t_2_1;
  double sum_d2 = 0;
  for (std::size_t k = 0; k < s.f1.size(); ++k) {
    const std::vector<TriangulationView> views{{R1, t1, testing::perturb(rng, s.f1[k], sigma)},
                                               {R2, t2, testing::perturb(rng, s.f2[k], sigma)}};
    const auto X = triangulate(views);
    ASSERT_TRUE(X.has_value()) << "point " << k;
    Eigen::Matrix3d I = Eigen::Matrix3d::Zero();
    Eigen::Matrix<double, 2, 3> J;
    for (const auto& v : views) {
      internal::sphereResidual(v.R_cam_world, v.t_cam_world, s.X_1[k], v.f, nullptr, &J);
      I += J.transpose() * J / (sigma * sigma);
    }
    const Eigen::Vector3d e = *X - s.X_1[k];
    const double d2 = e.dot(I * e);
    EXPECT_LT(d2, 30.66) << "point " << k;
    sum_d2 += d2;
  }
  std::printf("[ info     ] triangulation: sum of d^2 over 200 points = %.1f (chi^2(600): mean 600)\n",
              sum_d2);
  EXPECT_GT(sum_d2, 449.48);
  EXPECT_LT(sum_d2, 779.28);
}

// ---- 4. Everything behind the image plane ----------------------------------------------------------
//
// LF-VIO's two-view, PnP and triangulation code works on x/z and y/z; with every bearing at z < 0
// (92..116.8 deg from the axis) and many near z = 0 those quantities are meaningless or blow up.
// Noise-free: the 1e-9 claims of section 1 apply unchanged.

void expectAllNegative(const std::vector<Eigen::Vector3d>& f) {
  for (const Eigen::Vector3d& v : f) ASSERT_LT(v.z(), 0.0);
}

TEST(NegativePlane, RelativePose) {
  SplitMix64 rng(41);
  for (auto solver : {RelativePoseOptions::Solver::kStewenius, RelativePoseOptions::Solver::kNister,
                      RelativePoseOptions::Solver::kEightPoint}) {
    const auto s =
        testing::makeTwoViewScene(rng, 150, 0.5, 15 * kDeg, negativeBand(), negativeBand(), 1 * kDeg);
    expectAllNegative(s.f1);
    expectAllNegative(s.f2);
    RelativePoseOptions o;
    o.solver = solver;
    const RelativePose rp = estimateRelativePose(s.f1, s.f2, o);
    ASSERT_TRUE(rp.ok);
    EXPECT_LT(rotationErrorRad(rp.R_2_1, s.R_2_1), 1e-9);
    EXPECT_LT(angleRad(rp.t_2_1, s.t_2_1), 1e-9);
    EXPECT_EQ(rp.num_inliers, 150);
    EXPECT_EQ(rp.num_in_front, 150);
  }
}

TEST(NegativePlane, AbsolutePose) {
  SplitMix64 rng(42);
  for (auto solver : {AbsolutePoseOptions::Solver::kKneip, AbsolutePoseOptions::Solver::kGao,
                      AbsolutePoseOptions::Solver::kEPnP}) {
    const auto s = testing::makePnpScene(rng, 100, negativeBand());
    expectAllNegative(s.f_cam);
    AbsolutePoseOptions o;
    o.solver = solver;
    const AbsolutePose ap = estimateAbsolutePose(s.f_cam, s.p_world, o);
    ASSERT_TRUE(ap.ok);
    EXPECT_LT(rotationErrorRad(ap.R_world_cam, s.R_world_cam), 1e-9);
    EXPECT_LT((ap.t_world_cam - s.t_world_cam).norm(), 1e-9);
    EXPECT_EQ(ap.num_inliers, 100);
  }
}

TEST(NegativePlane, Triangulation) {
  SplitMix64 rng(43);
  const auto s =
      testing::makeTwoViewScene(rng, 150, 0.5, 15 * kDeg, negativeBand(), negativeBand(), 1 * kDeg);
  expectAllNegative(s.f1);
  expectAllNegative(s.f2);
  for (std::size_t k = 0; k < s.f1.size(); ++k) {
    const auto X = triangulate(
        {{Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), s.f1[k]}, {s.R_2_1, s.t_2_1, s.f2[k]}});
    ASSERT_TRUE(X.has_value());
    EXPECT_LT((*X - s.X_1[k]).norm(), 1e-9 * s.X_1[k].norm());
  }
}

// ---- 5. Determinism, rotation only, tangent basis, parallax ----------------------------------------

TEST(Determinism, SameSeedGivesIdenticalOutput) {
  SplitMix64 rng(51);
  const auto s = testing::makeTwoViewScene(rng, 200, 0.3, 60 * kDeg, pal().band, pal().band);
  std::vector<Eigen::Vector3d> f1 = s.f1, f2 = s.f2;
  for (std::size_t k = 0; k < f1.size(); ++k) {
    f1[k] = testing::perturb(rng, f1[k], pal().sigma_rad);
    f2[k] = k % 3 == 0 ? testing::randomUnit(rng) : testing::perturb(rng, f2[k], pal().sigma_rad);
  }
  RelativePoseOptions o;
  o.seed = 77;
  const RelativePose a = estimateRelativePose(f1, f2, o), b = estimateRelativePose(f1, f2, o);
  ASSERT_TRUE(a.ok);
  EXPECT_GT(a.iterations, 1);       // the sampling was exercised
  EXPECT_TRUE(a.R_2_1 == b.R_2_1);  // bit-identical, not approximately equal
  EXPECT_TRUE(a.t_2_1 == b.t_2_1);
  EXPECT_EQ(a.inliers, b.inliers);
  EXPECT_EQ(a.iterations, b.iterations);
  EXPECT_EQ(a.num_in_front, b.num_in_front);
  // Another seed samples differently (a different number of hypotheses here) and still agrees to
  // within the noise (the inlier sets may differ by borderline points only).
  o.seed = 78;
  const RelativePose c = estimateRelativePose(f1, f2, o);
  ASSERT_TRUE(c.ok);
  EXPECT_LT(rotationErrorRad(c.R_2_1, a.R_2_1), 0.05 * kDeg);

  auto p = testing::makePnpScene(rng, 100, pal().band);
  for (std::size_t k = 0; k < p.f_cam.size(); ++k)
    p.f_cam[k] = k % 3 == 0 ? testing::randomUnit(rng) : testing::perturb(rng, p.f_cam[k], pal().sigma_rad);
  AbsolutePoseOptions ao;
  ao.seed = 5;
  const AbsolutePose x = estimateAbsolutePose(p.f_cam, p.p_world, ao),
                     y = estimateAbsolutePose(p.f_cam, p.p_world, ao);
  ASSERT_TRUE(x.ok);
  EXPECT_TRUE(x.R_world_cam == y.R_world_cam);
  EXPECT_TRUE(x.t_world_cam == y.t_world_cam);
  EXPECT_EQ(x.inliers, y.inliers);
  EXPECT_EQ(x.iterations, y.iterations);
}

TEST(RotationOnly, NoiseFreeKeepsEveryPointAndTheRotation) {
  // t = 0 exactly: every correspondence is an exact inlier of every essential matrix [t]x R.
  SplitMix64 rng(52);
  for (auto solver : {RelativePoseOptions::Solver::kStewenius, RelativePoseOptions::Solver::kNister,
                      RelativePoseOptions::Solver::kEightPoint}) {
    auto s = testing::makeTwoViewScene(rng, 200, 0.0, 60 * kDeg, pal().band, pal().band);
    RelativePoseOptions o;
    o.solver = solver;
    const RelativePose rp = estimateRelativePose(s.f1, s.f2, o);
    ASSERT_TRUE(rp.ok);
    EXPECT_EQ(rp.num_inliers, 200);
    EXPECT_LT(rotationErrorRad(rp.R_2_1, s.R_2_1), 1e-9);  // the section-1 claim
    EXPECT_TRUE(rp.t_2_1.allFinite());
    EXPECT_NEAR(rp.t_2_1.norm(), 1.0, 1e-12);  // arbitrary direction, but a unit vector
  }
}

TEST(RotationOnly, NoisyAndTinyBaselinesKeepEveryPoint) {
  // Baselines 0 and 1 mm (parallax <= 0.06 deg at 1 m, below σ): the front end's every-frame case.
  // Noise bounded by 2σ per bearing, so every correspondence is an inlier by the section-2 argument.
  // Rotation error: with t unobservable the Sampson information's rotation block decouples from t
  // (∂r/∂t ~ parallax ~ 0); d² = wᵀ I_RR(t̂) w / σ² ~ χ²(3), 1e-6 upper quantile 30.66. (The noise is
  // clipped, which only shrinks its variance: the bound stays conservative.)
  SplitMix64 rng(53);
  for (double baseline : {0.0, 1e-3}) {
    for (int trial = 0; trial < 10; ++trial) {
      const auto s = testing::makeTwoViewScene(rng, 200, baseline, 60 * kDeg, pal().band, pal().band);
      std::vector<Eigen::Vector3d> f1 = s.f1, f2 = s.f2;
      for (auto& f : f1) f = testing::perturb(rng, f, pal().sigma_rad, 2.0);
      for (auto& f : f2) f = testing::perturb(rng, f, pal().sigma_rad, 2.0);
      RelativePoseOptions o;
      o.seed = std::uint64_t(trial);
      const RelativePose rp = estimateRelativePose(f1, f2, o);
      ASSERT_TRUE(rp.ok) << "baseline " << baseline << " trial " << trial;
      EXPECT_EQ(rp.num_inliers, 200) << "baseline " << baseline << " trial " << trial;
      ASSERT_TRUE(rp.R_2_1.allFinite() && rp.t_2_1.allFinite());
      const Eigen::Vector3d w = internal::logSO3(rp.R_2_1 * s.R_2_1.transpose());
      const Eigen::Matrix3d I_RR =
          relativeInformation(s.R_2_1, rp.t_2_1, f1, f2, rp.inliers).topLeftCorner<3, 3>() /
          (pal().sigma_rad * pal().sigma_rad);
      EXPECT_LT(w.dot(I_RR * w), 30.66) << "baseline " << baseline << " trial " << trial;
    }
  }
}

TEST(TangentBasis, OrthonormalRightHandedForEveryDirection) {
  std::vector<Eigen::Vector3d> dirs = {Eigen::Vector3d::UnitX(), -Eigen::Vector3d::UnitX(),
                                       Eigen::Vector3d::UnitY(), -Eigen::Vector3d::UnitY(),
                                       Eigen::Vector3d::UnitZ(), -Eigen::Vector3d::UnitZ()};
  SplitMix64 rng(54);
  for (int i = 0; i < 20000; ++i) dirs.push_back(testing::randomUnit(rng));
  for (int i = 0; i < 360; ++i) {  // the equator and its neighbourhood, and around the switch circle
    const double phi = i * kDeg;
    for (double z :
         {0.0, 1e-12, -1e-12, 0.049, -0.049, -0.9, -0.9 + 1e-12, -0.9 - 1e-12, -1 + 1e-9, 1 - 1e-9}) {
      const double r = std::sqrt(1 - z * z);
      dirs.emplace_back(r * std::cos(phi), r * std::sin(phi), z);
    }
  }
  for (const Eigen::Vector3d& f_raw : dirs) {
    const Eigen::Vector3d f = f_raw.normalized();
    const Eigen::Matrix<double, 2, 3> B = tangentBasis(f);
    // Tolerance 1e-12: a handful of roundings of O(1) quantities (the closed form has no
    // cancellation: 1 + f.z >= 0.1 on each branch).
    EXPECT_LT((B * B.transpose() - Eigen::Matrix2d::Identity()).norm(), 1e-12) << f.transpose();
    EXPECT_LT((B * f).norm(), 1e-12) << f.transpose();
    EXPECT_LT((B.row(0).transpose().cross(B.row(1).transpose()) - f).norm(), 1e-12) << f.transpose();
    // Only the direction matters (away from the switch circle, where a last-bit difference of the
    // normalized input may pick the other branch: the documented jump).
    if (std::abs(f.z() + 0.9) > 1e-9) {
      EXPECT_LT((tangentBasis(3.7 * f) - B).norm(), 1e-12);
    }
  }
  // The image axes at the optical axis.
  EXPECT_LT((tangentBasis(Eigen::Vector3d::UnitZ()) -
             (Eigen::Matrix<double, 2, 3>() << 1, 0, 0, 0, 1, 0).finished())
                .norm(),
            1e-15);
}

TEST(TangentBasis, ContinuousAcrossTheEquator) {
  // A PAL holds many features near z = 0: the basis must not jump there. Two directions 2e-9 rad
  // apart across the equator have bases within a small multiple of that (Lipschitz constant of the
  // closed form is <= ~3 for f.z > -0.5).
  for (int i = 0; i < 360; ++i) {
    const double phi = i * kDeg;
    const Eigen::Vector3d a(std::cos(phi), std::sin(phi), 1e-9), b(std::cos(phi), std::sin(phi), -1e-9);
    EXPECT_LT((tangentBasis(a) - tangentBasis(b)).norm(), 1e-8);
  }
}

TEST(Parallax, ZeroForPureRotationAndExactOtherwise) {
  SplitMix64 rng(55);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Matrix3d R_j_i = testing::randomRotation(rng);
    const Eigen::Vector3d f_i = testing::randomUnit(rng);
    const Eigen::Vector3d f_j = R_j_i * f_i;
    // Rounding of R f_i (~1e-16) is all that is left; acos(dot) would give ~1e-8 here.
    EXPECT_LT(parallaxRad(f_i, f_j, R_j_i), 1e-12);
    EXPECT_NEAR(parallaxRad(f_i, -f_j, R_j_i), M_PI, 1e-12);
    // A known angle: f_j rotated by 0.3 rad about an axis perpendicular to it.
    const Eigen::Vector3d axis = f_j.cross(testing::randomUnit(rng)).normalized();
    const Eigen::Vector3d g = Eigen::AngleAxisd(0.3, axis) * f_j;
    EXPECT_NEAR(parallaxRad(f_i, g, R_j_i), 0.3, 1e-12);
  }
  // Never NaN, even for vectors whose dot product rounds past 1.
  const Eigen::Vector3d v = Eigen::Vector3d(1, 1e-17, 0);
  EXPECT_FALSE(std::isnan(parallaxRad(v, v, Eigen::Matrix3d::Identity())));
}

// ---- Jacobians against numeric twins ---------------------------------------------------------------
//
// Central differences with step h = 1e-6 have truncation error ~h² |f'''| ~ 1e-12 and rounding
// ~1e-16 / h = 1e-10: a Jacobian entry of O(1) agrees to 1e-7 when correct, and differs at O(1) when
// a term is wrong.

TEST(Jacobians, SampsonResidualMatchesNumericTwin) {
  SplitMix64 rng(61);
  const auto s = testing::makeTwoViewScene(rng, 100, 0.5, 60 * kDeg, pal().band, pal().band);
  const Eigen::Vector3d t = s.t_2_1.normalized();
  for (std::size_t k = 0; k < s.f1.size(); ++k) {
    // Off the exact solution (r != 0) so that every term of the Jacobian matters.
    const Eigen::Vector3d f2 = testing::perturb(rng, s.f2[k], 0.01);
    Eigen::Matrix<double, 1, 5> J;
    const double r = internal::sampsonResidual(s.R_2_1, t, s.f1[k], f2, &J);
    // The refit's residual is the inlier distance (same quantity, two formulas).
    EXPECT_NEAR(std::abs(r), epipolarErrorRad(s.R_2_1, t, s.f1[k], f2), 1e-12);
    const double h = 1e-6;
    for (int i = 0; i < 5; ++i) {
      auto r_at = [&](double step) {
        Eigen::Matrix<double, 5, 1> d = Eigen::Matrix<double, 5, 1>::Zero();
        d[i] = step;
        Eigen::Matrix3d R = s.R_2_1;
        Eigen::Vector3d tt = t;
        internal::retractRelative(d, &R, &tt);
        return internal::sampsonResidual(R, tt, s.f1[k], f2);
      };
      EXPECT_NEAR(J[i], (r_at(h) - r_at(-h)) / (2 * h), 1e-7) << "point " << k << " column " << i;
    }
  }
}

TEST(Jacobians, SphereResidualMatchesNumericTwin) {
  SplitMix64 rng(62);
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Matrix3d R = testing::randomRotation(rng);
    const Eigen::Vector3d t(rng.uniform(-2, 2), rng.uniform(-2, 2), rng.uniform(-2, 2));
    // Bearings all over the band, including z < 0 and |z| < 0.05; the point slightly off the ray.
    const Eigen::Vector3d f = testing::bandBearing(rng, pal().band.lo_rad, pal().band.hi_rad);
    const Eigen::Vector3d P = rng.uniform(1, 8) * testing::perturb(rng, f, 0.02);
    const Eigen::Vector3d X = R.transpose() * (P - t);
    Eigen::Matrix<double, 2, 6> J_pose;
    Eigen::Matrix<double, 2, 3> J_X;
    internal::sphereResidual(R, t, X, f, &J_pose, &J_X);
    const double h = 1e-6;
    for (int i = 0; i < 6; ++i) {
      auto r_at = [&](double step) {
        Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
        d[i] = step;
        return internal::sphereResidual(internal::expSO3(d.head<3>()) * R, t + d.tail<3>(), X, f);
      };
      EXPECT_LT((J_pose.col(i) - (r_at(h) - r_at(-h)) / (2 * h)).norm(), 1e-7) << "column " << i;
    }
    for (int i = 0; i < 3; ++i) {
      const Eigen::Vector3d d = h * Eigen::Vector3d::Unit(i);
      const Eigen::Vector2d numeric =
          (internal::sphereResidual(R, t, X + d, f) - internal::sphereResidual(R, t, X - d, f)) / (2 * h);
      EXPECT_LT((J_X.col(i) - numeric).norm(), 1e-7) << "column " << i;
    }
  }
}

// ---- 6. Bad input and normal failures --------------------------------------------------------------

template <typename F>
std::string thrownMessage(F&& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "<no std::invalid_argument thrown>";
}

TEST(BadInput, RelativePose) {
  const std::vector<Eigen::Vector3d> f(10, Eigen::Vector3d::UnitZ()), g(9, Eigen::Vector3d::UnitZ());
  const RelativePoseOptions ok_options;
  std::string m = thrownMessage([&] { estimateRelativePose(f, g, ok_options); });
  EXPECT_NE(m.find("f1"), std::string::npos) << m;
  EXPECT_NE(m.find("f2"), std::string::npos) << m;
  EXPECT_NE(m.find("10"), std::string::npos) << m;
  EXPECT_NE(m.find("9"), std::string::npos) << m;

  std::vector<Eigen::Vector3d> not_unit = f;
  not_unit[3] = Eigen::Vector3d(0, 0, 2);
  m = thrownMessage([&] { estimateRelativePose(f, not_unit, ok_options); });
  EXPECT_NE(m.find("f2[3]"), std::string::npos) << m;
  not_unit[3] = Eigen::Vector3d(0, 0, std::numeric_limits<double>::quiet_NaN());
  m = thrownMessage([&] { estimateRelativePose(not_unit, f, ok_options); });
  EXPECT_NE(m.find("f1[3]"), std::string::npos) << m;

  auto expectField = [&](RelativePoseOptions o, const std::string& field) {
    const std::string msg = thrownMessage([&] { o.validate(); });
    EXPECT_NE(msg.find("RelativePoseOptions::" + field), std::string::npos) << msg;
    EXPECT_NE(msg.find("expected"), std::string::npos) << msg;
    EXPECT_EQ(thrownMessage([&] { estimateRelativePose(f, f, o); }), msg);  // the estimator validates too
  };
  RelativePoseOptions o;
  for (double bad : {0.0, -0.1, 2.0, std::numeric_limits<double>::quiet_NaN()}) {
    o = {};
    o.threshold_rad = bad;
    expectField(o, "threshold_rad");
  }
  for (double bad : {0.0, 1.0, 1.5, std::numeric_limits<double>::quiet_NaN()}) {
    o = {};
    o.probability = bad;
    expectField(o, "probability");
  }
  o = {};
  o.max_iterations = 0;
  expectField(o, "max_iterations");
  o = {};
  o.solver = static_cast<RelativePoseOptions::Solver>(7);
  expectField(o, "solver");
}

TEST(BadInput, AbsolutePose) {
  const std::vector<Eigen::Vector3d> f(10, Eigen::Vector3d::UnitZ()), p(11, Eigen::Vector3d::Ones());
  const AbsolutePoseOptions ok_options;
  std::string m = thrownMessage([&] { estimateAbsolutePose(f, p, ok_options); });
  EXPECT_NE(m.find("f_cam"), std::string::npos) << m;
  EXPECT_NE(m.find("p_world"), std::string::npos) << m;
  std::vector<Eigen::Vector3d> bad_p(10, Eigen::Vector3d::Ones());
  bad_p[4].x() = std::numeric_limits<double>::infinity();
  m = thrownMessage([&] { estimateAbsolutePose(f, bad_p, ok_options); });
  EXPECT_NE(m.find("p_world[4]"), std::string::npos) << m;

  auto expectField = [&](AbsolutePoseOptions o, const std::string& field) {
    const std::string msg = thrownMessage([&] { o.validate(); });
    EXPECT_NE(msg.find("AbsolutePoseOptions::" + field), std::string::npos) << msg;
  };
  AbsolutePoseOptions o;
  o.threshold_rad = -1;
  expectField(o, "threshold_rad");
  o = {};
  o.probability = 1;
  expectField(o, "probability");
  o = {};
  o.max_iterations = -3;
  expectField(o, "max_iterations");
  o = {};
  o.solver = static_cast<AbsolutePoseOptions::Solver>(9);
  expectField(o, "solver");
}

TEST(BadInput, Triangulation) {
  const TriangulationView v{};
  std::string m = thrownMessage([&] { triangulate({v}); });
  EXPECT_NE(m.find("at least 2 views"), std::string::npos) << m;
  m = thrownMessage([&] { triangulate({v, v}, -1.0); });
  EXPECT_NE(m.find("min_parallax_rad"), std::string::npos) << m;
}

TEST(NormalFailures, TooFewPointsOrNoParallaxAreResultsNotErrors) {
  SplitMix64 rng(71);
  const auto s = testing::makeTwoViewScene(rng, 5, 0.5, 30 * kDeg, pal().band, pal().band);
  const RelativePose rp = estimateRelativePose(s.f1, s.f2, {});  // 5 < 6 per five-point hypothesis
  EXPECT_FALSE(rp.ok);
  EXPECT_EQ(rp.inliers, std::vector<std::uint8_t>(5, 0));
  RelativePoseOptions eight;
  eight.solver = RelativePoseOptions::Solver::kEightPoint;
  const auto s7 = testing::makeTwoViewScene(rng, 7, 0.5, 30 * kDeg, pal().band, pal().band);
  EXPECT_FALSE(estimateRelativePose(s7.f1, s7.f2, eight).ok);

  const auto p = testing::makePnpScene(rng, 3, pal().band);
  EXPECT_FALSE(estimateAbsolutePose(p.f_cam, p.p_world, {}).ok);

  // Two views from the same centre: zero parallax, no point.
  const Eigen::Vector3d f = testing::randomUnit(rng);
  const Eigen::Matrix3d R = testing::randomRotation(rng);
  EXPECT_FALSE(triangulate({{Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), f},
                            {R, Eigen::Vector3d::Zero(), R * f}})
                   .has_value());
  // Rays that meet behind both cameras: not in front.
  const Eigen::Vector3d X(0, 0, 3);
  const Eigen::Vector3d t2(-1, 0, 0);
  EXPECT_FALSE(triangulate({{Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), -X.normalized()},
                            {Eigen::Matrix3d::Identity(), t2, -(X + t2).normalized()}})
                   .has_value());
}

}  // namespace
}  // namespace palsim::vio
