// Uniform B-spline trajectories (trajectories/spline.h): the basis, analytic derivatives against
// central differences, continuity across knots, the valid time range, and exact special cases
// (constant velocity, constant rate, rotation about a fixed axis). Typed over the orders 4, 5, 6.
#include "trajectories/spline.h"

#include <gtest/gtest.h>

#include "tests/trajectories/test_rng.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

namespace palsim::trajectories {
namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

using test_util::TestRng;

constexpr std::int64_t kT0Ns = 1'234'567'890;  // an arbitrary, non-zero start
constexpr std::int64_t kDtNs = 100'000'000;    // 0.1 s
constexpr double kDtS = 0.1;

// A handheld-like random spline: knot steps up to 0.15 m (about 1.5 m/s) and 0.4 rad (4 rad/s).
template <int N>
UniformSplineSE3<N> randomSpline(std::uint64_t seed, int num_knots = 16) {
  TestRng rng(seed);
  std::vector<Eigen::Quaterniond> q{Eigen::Quaterniond(so3::expMap(rng.vector(2.0)))};
  std::vector<Eigen::Vector3d> p{rng.vector(1.0)};
  for (int j = 1; j < num_knots; ++j) {
    q.push_back(q.back() * so3::expMap(rng.vector(0.23)));
    p.push_back(p.back() + rng.vector(0.085));
  }
  return UniformSplineSE3<N>(kT0Ns, kDtNs, q, p);
}

double maxKnotNorm(const std::vector<Eigen::Vector3d>& v) {
  double m = 0.0;
  for (const auto& x : v) m = std::max(m, x.norm());
  return m;
}

template <typename T>
class SplineTest : public ::testing::Test {};
template <int N>
struct Order {
  static constexpr int value = N;
};
using Orders = ::testing::Types<Order<4>, Order<5>, Order<6>>;
TYPED_TEST_SUITE(SplineTest, Orders);

TYPED_TEST(SplineTest, BasisIsAPartitionOfUnityWithNonNegativeWeights) {
  constexpr int N = TypeParam::value;
  using Basis = UniformBSplineBasis<N>;
  for (int i = 0; i <= 20; ++i) {
    const double u = i / 20.0;
    const auto w = Basis::weights(u, 0, 1.0);
    EXPECT_NEAR(w.sum(), 1.0, 8 * kEps) << "u = " << u;
    EXPECT_GE(w.minCoeff(), -8 * kEps) << "u = " << u;
    for (int k = 1; k < N; ++k) EXPECT_NEAR(Basis::weights(u, k, 1.0).sum(), 0.0, 64 * kEps);
    EXPECT_NEAR(Basis::cumulativeWeights(u, 0, 1.0)[0], 1.0, 8 * kEps);
  }
  // Continuity built into the basis: B_j(u = 1) of a segment = B_{j+1}(u = 0) of the next one, for
  // the value and the derivatives up to N - 2.
  for (int k = 0; k <= N - 2; ++k) {
    const auto at1 = Basis::weights(1.0, k, 1.0);
    const auto at0 = Basis::weights(0.0, k, 1.0);
    for (int j = 0; j + 1 < N; ++j) EXPECT_NEAR(at1[j + 1], at0[j], 64 * kEps) << "k = " << k;
    EXPECT_NEAR(at1[0], 0.0, 64 * kEps);
    EXPECT_NEAR(at0[N - 1], 0.0, 64 * kEps);
  }
}

TEST(SplineBasis, CubicMatrixIsTheTextbookOne) {
  // (1/6) [1 -3 3 -1; 4 0 -6 3; 1 3 3 -3; 0 0 0 1] (rows = knots, columns = powers of u).
  Eigen::Matrix4d expected;
  expected << 1, -3, 3, -1, 4, 0, -6, 3, 1, 3, 3, -3, 0, 0, 0, 1;
  expected /= 6.0;
  EXPECT_LT((UniformBSplineBasis<4>::blending() - expected).cwiseAbs().maxCoeff(), 4 * kEps);
}

// Central difference (f(t + h) - f(t - h)) / 2h of a smooth f has the error c h^2 + O(h^4). With the
// steps h and h/2, D(h/2) is off by (D(h) - D(h/2)) / 3 to leading order, so |D(h) - D(h/2)| (three
// times that) bounds the truncation error of D(h/2) with margin. Round-off adds 2 * (64 eps |f|) /
// (2 * h/2) for values f computed to 64 eps relative (sums of N knot terms). The test asserts
// |analytic - D(h/2)| <= both together, and that this bound is itself small (1e-6 relative), so a
// wrong term in the analytic derivative cannot hide under it.
struct DerivativeCheck {
  double worst_ratio = 0.0;  // max |error| / tolerance
  double worst_error = 0.0;
  void check(const Eigen::Vector3d& analytic, const Eigen::Vector3d& d_h, const Eigen::Vector3d& d_h2,
             double f_scale, double h_s, double scale, const std::string& what) {
    const double tolerance = (d_h - d_h2).norm() + 128 * kEps * f_scale / h_s;
    const double error = (analytic - d_h2).norm();
    EXPECT_LE(error, tolerance) << what;
    EXPECT_LE(tolerance, 1e-6 * scale) << what << ": the finite-difference bound is too loose to test";
    worst_ratio = std::max(worst_ratio, error / tolerance);
    worst_error = std::max(worst_error, error);
  }
};

TYPED_TEST(SplineTest, AnalyticDerivativesMatchCentralDifferences) {
  constexpr int N = TypeParam::value;
  const UniformSplineSE3<N> spline = randomSpline<N>(11);
  const double p_scale = maxKnotNorm(spline.positionKnots());
  // Scales for the "bound is small" assertion: |v| <= max|Δp|/dt, |omega| <= max|d|/dt etc.
  const double v_scale = 0.15 / kDtS, a_scale = 0.3 / (kDtS * kDtS);
  const double w_scale = 0.4 / kDtS, al_scale = 0.8 / (kDtS * kDtS);
  // Steps: 0.1 ms and 0.05 ms, far below dt (the pose is polynomial within a segment; all samples stay
  // 0.1 dt away from knots so that both steps stay inside one segment).
  const std::int64_t h_ns = 100'000;
  const double h_s = h_ns * 1e-9;
  DerivativeCheck v_check, a_check, w_check, al_check;
  // A priori bound for the position: D(h) errs by at most (h^2 / 6) max|third derivative of f|, and
  // the k-th derivative of the position is bounded per axis by the k-th knot differences / dt^k
  // (convex hull of the derivative spline); for k >= N it is zero inside a segment (degree N - 1).
  auto derivativeBound = [&](int k) {
    if (k >= N) return 0.0;
    const auto& p = spline.positionKnots();
    Eigen::Vector3d bound = Eigen::Vector3d::Zero();
    for (std::size_t j = static_cast<std::size_t>(k); j < p.size(); ++j) {
      Eigen::Vector3d difference = Eigen::Vector3d::Zero();
      double binomial = 1.0;  // C(k, i)
      for (int i = 0; i <= k; ++i) {
        difference += ((i % 2 == 0) ? binomial : -binomial) * p[j - i];
        binomial = binomial * (k - i) / (i + 1);
      }
      bound = bound.cwiseMax(difference.cwiseAbs());
    }
    return bound.norm() / std::pow(kDtS, k);
  };
  const double h2_s = 0.5 * h_s;
  const double v_apriori = h2_s * h2_s / 6 * derivativeBound(3) + 128 * kEps * p_scale / h2_s;
  const double a_apriori = h2_s * h2_s / 6 * derivativeBound(4) + 128 * kEps * v_scale / h2_s;
  auto position = [&](std::int64_t t) { return spline.timedPose(t).p_world_body; };
  auto rotation = [&](std::int64_t t) { return spline.timedPose(t).q_world_body; };
  auto diff = [](auto f, std::int64_t t, std::int64_t h) -> Eigen::Vector3d {
    return (f(t + h) - f(t - h)) / (2.0 * h * 1e-9);
  };
  auto rot_diff = [&](std::int64_t t, std::int64_t h) -> Eigen::Vector3d {
    return so3::logMap(Eigen::Quaterniond(rotation(t - h).conjugate() * rotation(t + h))) / (2.0 * h * 1e-9);
  };
  for (std::size_t s = 0; s < spline.numSegments(); ++s) {
    for (double u : {0.13, 0.5, 0.87}) {
      const std::int64_t t = spline.startNs() + static_cast<std::int64_t>(s) * kDtNs +
                             static_cast<std::int64_t>(std::llround(u * kDtNs));
      const KinematicState x = spline.state(t);
      const std::string where = "segment " + std::to_string(s) + ", u = " + std::to_string(u);
      v_check.check(x.v_world, diff(position, t, h_ns), diff(position, t, h_ns / 2), p_scale, h_s, v_scale,
                    "v " + where);
      auto velocity = [&](std::int64_t tt) { return spline.state(tt).v_world; };
      EXPECT_LE((x.v_world - diff(position, t, h_ns / 2)).norm(), v_apriori) << where;
      EXPECT_LE((x.a_world - diff(velocity, t, h_ns / 2)).norm(), a_apriori) << where;
      a_check.check(x.a_world, diff(velocity, t, h_ns), diff(velocity, t, h_ns / 2), v_scale, h_s, a_scale,
                    "a " + where);
      w_check.check(x.omega_body, rot_diff(t, h_ns), rot_diff(t, h_ns / 2), 1.0, h_s, w_scale,
                    "omega " + where);
      auto omega = [&](std::int64_t tt) { return spline.state(tt).omega_body; };
      al_check.check(x.alpha_body, diff(omega, t, h_ns), diff(omega, t, h_ns / 2), w_scale, h_s, al_scale,
                     "alpha " + where);
      // The state's pose is the pose.
      EXPECT_LT(so3::angleBetween(x.q_world_body, rotation(t)), 4 * kEps);
      EXPECT_LT((x.p_world_body - position(t)).norm(), 4 * kEps * p_scale);
    }
  }
  std::printf(
      "[ order %d ] max error (and error/tolerance): v %.2e m/s (%.2f), a %.2e m/s^2 (%.2f), "
      "omega %.2e rad/s (%.2f), alpha %.2e rad/s^2 (%.2f)\n",
      N, v_check.worst_error, v_check.worst_ratio, a_check.worst_error, a_check.worst_ratio,
      w_check.worst_error, w_check.worst_ratio, al_check.worst_error, al_check.worst_ratio);
}

TYPED_TEST(SplineTest, ValueAndTwoDerivativesAreContinuousAcrossKnots) {
  constexpr int N = TypeParam::value;
  const UniformSplineSE3<N> spline = randomSpline<N>(12);
  // Both sides blend different knot sets; they agree to the round-off of sums of N terms whose size
  // is (knot scale) / dt^k: 1e3 eps times that.
  const double p_scale = maxKnotNorm(spline.positionKnots());
  const double tol_p = 1e3 * kEps * p_scale, tol_v = tol_p / kDtS, tol_a = tol_p / (kDtS * kDtS);
  const double tol_q = 1e3 * kEps * 4.0, tol_w = tol_q / kDtS, tol_al = tol_q / (kDtS * kDtS);
  for (std::size_t s = 1; s < spline.numSegments(); ++s) {
    const KinematicState left = spline.evaluateSegment(s - 1, 1.0);
    const KinematicState right = spline.evaluateSegment(s, 0.0);
    EXPECT_EQ(left.t_ns, right.t_ns);
    EXPECT_LE((left.p_world_body - right.p_world_body).norm(), tol_p) << "knot " << s;
    EXPECT_LE((left.v_world - right.v_world).norm(), tol_v) << "knot " << s;
    EXPECT_LE((left.a_world - right.a_world).norm(), tol_a) << "knot " << s;
    EXPECT_LE(so3::angleBetween(left.q_world_body, right.q_world_body), tol_q) << "knot " << s;
    EXPECT_LE((left.omega_body - right.omega_body).norm(), tol_w) << "knot " << s;
    EXPECT_LE((left.alpha_body - right.alpha_body).norm(), tol_al) << "knot " << s;
  }
}

TYPED_TEST(SplineTest, ValidRangeIsInclusiveAndErrorsNameTheTimeAndTheRange) {
  constexpr int N = TypeParam::value;
  const int num_knots = 10;
  const UniformSplineSE3<N> spline = randomSpline<N>(13, num_knots);
  EXPECT_EQ(spline.startNs(), kT0Ns);
  EXPECT_EQ(spline.endNs(), kT0Ns + (num_knots - N + 1) * kDtNs);
  EXPECT_EQ(spline.numSegments(), static_cast<std::size_t>(num_knots - N + 1));
  EXPECT_TRUE(spline.contains(spline.startNs()));
  EXPECT_TRUE(spline.contains(spline.endNs()));
  EXPECT_NO_THROW(spline.pose(spline.startNs()));
  EXPECT_NO_THROW(spline.state(spline.endNs()));
  // t = endNs() is u = 1 of the last segment.
  const KinematicState last = spline.evaluateSegment(spline.numSegments() - 1, 1.0);
  EXPECT_EQ((spline.state(spline.endNs()).p_world_body - last.p_world_body).norm(), 0.0);
  for (std::int64_t t : {spline.startNs() - 1, spline.endNs() + 1}) {
    EXPECT_FALSE(spline.contains(t));
    EXPECT_THROW(spline.timedPose(t), TrajectoryError);
    try {
      spline.pose(t);
      ADD_FAILURE() << "no error at t = " << t;
    } catch (const TrajectoryError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(std::to_string(t)), std::string::npos) << msg;
      EXPECT_NE(msg.find(std::to_string(spline.startNs())), std::string::npos) << msg;
      EXPECT_NE(msg.find(std::to_string(spline.endNs())), std::string::npos) << msg;
    }
  }
}

TYPED_TEST(SplineTest, KnotsOnALineMoveAtConstantVelocity) {
  constexpr int N = TypeParam::value;
  const Eigen::Vector3d p0(0.3, -1.2, 1.5), v(0.7, -0.4, 0.15);
  const Eigen::Vector3d w(0.2, -0.5, 1.1);  // constant body rate [rad/s] about a fixed axis
  std::vector<Eigen::Vector3d> p;
  std::vector<Eigen::Quaterniond> q;
  const double offset = UniformSplineSE3<N>::kKnotCentreOffset;
  for (int j = 0; j < 14; ++j) {
    const double tj = (j + offset) * kDtS;  // knot centre relative to t0
    p.push_back(p0 + v * tj);
    q.push_back(so3::expMap(Eigen::Vector3d(w * tj)));
  }
  const UniformSplineSE3<N> spline(kT0Ns, kDtNs, q, p);
  // Exact reproduction of linear functions; the remaining error is round-off of N-term sums of
  // knots of size ~2 m (and their differences / dt^k for v, a).
  const double tol = 1e3 * kEps * 2.0;
  for (std::int64_t t = spline.startNs(); t <= spline.endNs(); t += 7'777'777) {
    const KinematicState x = spline.state(t);
    const double ts = (t - kT0Ns) * 1e-9;
    EXPECT_LE((x.p_world_body - (p0 + v * ts)).norm(), tol) << t;
    EXPECT_LE((x.v_world - v).norm(), tol / kDtS) << t;
    EXPECT_LE(x.a_world.norm(), tol / (kDtS * kDtS)) << t;
    EXPECT_LE(so3::angleBetween(x.q_world_body, so3::expMap(Eigen::Vector3d(w * ts))), tol) << t;
    EXPECT_LE((x.omega_body - w).norm(), tol / kDtS) << t;
    EXPECT_LE(x.alpha_body.norm(), tol / (kDtS * kDtS)) << t;
  }
}

TYPED_TEST(SplineTest, RotationKnotsAboutOneAxisGiveOmegaOnThatAxis) {
  constexpr int N = TypeParam::value;
  using Basis = UniformBSplineBasis<N>;
  const Eigen::Vector3d axis = Eigen::Vector3d(0.3, -0.8, 0.5).normalized();
  TestRng rng(14);
  std::vector<double> angle{rng.uniform(-3.0, 3.0)};
  for (int j = 1; j < 14; ++j) angle.push_back(angle.back() + rng.uniform(-1.0, 1.0));
  std::vector<Eigen::Quaterniond> q;
  for (double a : angle) q.emplace_back(Eigen::AngleAxisd(a, axis));
  const UniformSplineSE3<N> spline(kT0Ns, kDtNs, q,
                                   std::vector<Eigen::Vector3d>(q.size(), Eigen::Vector3d::Zero()));
  // Rotations about one axis commute, so the cumulative spline is the rotation by the scalar
  // B-spline of the knot angles: omega = axis * theta'(t), alpha = axis * theta''(t). Round-off:
  // N-term sums of angles up to ~10 rad, / dt^k.
  const double tol = 1e3 * kEps * 10.0;
  for (std::size_t s = 0; s < spline.numSegments(); ++s) {
    for (double u : {0.0, 0.31, 0.77}) {
      const KinematicState x = spline.evaluateSegment(s, u);
      double theta = 0, theta_dot = 0, theta_ddot = 0;
      for (int j = 0; j < N; ++j) {
        theta += Basis::weights(u, 0, kDtS)[j] * angle[s + j];
        theta_dot += Basis::weights(u, 1, kDtS)[j] * angle[s + j];
        theta_ddot += Basis::weights(u, 2, kDtS)[j] * angle[s + j];
      }
      EXPECT_LE(so3::angleBetween(x.q_world_body, Eigen::Quaterniond(Eigen::AngleAxisd(theta, axis))), tol);
      EXPECT_LE((x.omega_body - theta_dot * axis).norm(), tol / kDtS) << s << " " << u;
      EXPECT_LE((x.alpha_body - theta_ddot * axis).norm(), tol / (kDtS * kDtS)) << s << " " << u;
    }
  }
}

TYPED_TEST(SplineTest, ConstructorRejectsBadKnots) {
  constexpr int N = TypeParam::value;
  const std::vector<Eigen::Quaterniond> q(N, Eigen::Quaterniond::Identity());
  const std::vector<Eigen::Vector3d> p(N, Eigen::Vector3d::Zero());
  EXPECT_NO_THROW(UniformSplineSE3<N>(0, kDtNs, q, p));
  EXPECT_THROW(UniformSplineSE3<N>(0, 0, q, p), TrajectoryError);
  EXPECT_THROW(UniformSplineSE3<N>(0, kDtNs, std::vector<Eigen::Quaterniond>(N - 1),
                                   std::vector<Eigen::Vector3d>(N - 1)),
               TrajectoryError);
  EXPECT_THROW(UniformSplineSE3<N>(0, kDtNs, q, std::vector<Eigen::Vector3d>(N + 1)), TrajectoryError);
  auto q_bad = q;
  q_bad[1].coeffs() *= 1.1;
  EXPECT_THROW(UniformSplineSE3<N>(0, kDtNs, q_bad, p), TrajectoryError);
  q_bad[1].coeffs() = q[1].coeffs() * (1.0 + 1e-6);  // within 1e-3: normalised
  const UniformSplineSE3<N> ok(0, kDtNs, q_bad, p);
  EXPECT_NEAR(ok.rotationKnots()[1].norm(), 1.0, 4 * kEps);
  auto p_bad = p;
  p_bad[2].x() = std::nan("");
  EXPECT_THROW(UniformSplineSE3<N>(0, kDtNs, q, p_bad), TrajectoryError);
  EXPECT_THROW(UniformSplineSE3<N>(std::numeric_limits<std::int64_t>::max() - kDtNs / 2, kDtNs, q, p),
               TrajectoryError);
}

TEST(KnotGrid, CoversTheSpanFromItsStartWithAtMostTheRequestedSpacing) {
  // A multiple of the spacing: exact.
  KnotGrid g = knotGridCovering(-5, 1'000'000'000 - 5, 50'000'000);
  EXPECT_EQ(g.t0_ns, -5);
  EXPECT_EQ(g.spacing_ns, 50'000'000);
  EXPECT_EQ(g.num_segments, 20);
  // Not a multiple: one more segment, a smaller spacing, the end less than S ns beyond t_end.
  for (std::int64_t span : {1'000'000'001LL, 1'049'999'999LL, 7LL, 123'456'789'123LL}) {
    g = knotGridCovering(100, 100 + span, 50'000'000);
    EXPECT_LE(g.spacing_ns, 50'000'000);
    const std::int64_t end = g.t0_ns + g.num_segments * g.spacing_ns;
    EXPECT_GE(end, 100 + span);
    EXPECT_LT(end, 100 + span + g.num_segments);
    EXPECT_EQ(g.num_segments, (span + 50'000'000 - 1) / 50'000'000);
  }
  EXPECT_THROW(knotGridCovering(10, 10, 5), TrajectoryError);
  EXPECT_THROW(knotGridCovering(0, 10, 0), TrajectoryError);
}

TEST(So3, ExpAndLogAreInverseAndShortest) {
  TestRng rng(15);
  for (int i = 0; i < 200; ++i) {
    Eigen::Vector3d phi = rng.vector(1.8);  // |phi| < pi
    if (i % 50 == 0) phi *= 1e-9;           // near the identity (Taylor branch)
    const Eigen::Quaterniond q = so3::expMap(phi);
    EXPECT_NEAR(q.norm(), 1.0, 4 * kEps);
    EXPECT_LE((so3::logMap(q) - phi).norm(), 16 * kEps * std::max(1.0, phi.norm()));
    // -q is the same rotation.
    EXPECT_LE((so3::logMap(Eigen::Quaterniond(-q.w(), -q.x(), -q.y(), -q.z())) - phi).norm(),
              16 * kEps * std::max(1.0, phi.norm()));
    // Agrees with Eigen's angle-axis.
    const Eigen::Quaterniond ref(
        Eigen::AngleAxisd(phi.norm(), phi.norm() > 0 ? phi.normalized() : Eigen::Vector3d::UnitX()));
    EXPECT_LE(so3::angleBetween(q, ref), 16 * kEps);
  }
  EXPECT_EQ(so3::logMap(Eigen::Quaterniond::Identity()).norm(), 0.0);
}

}  // namespace
}  // namespace palsim::trajectories
