// vio/backend: the marginalization prior is exact on linear problems and consistent on manifolds,
// its Jacobian matches numeric differentiation through the manifold, and the tangent-plane bearing
// factor is zero at the truth, measures the angle, and moves with the time offset as derived.
#include <gtest/gtest.h>

#include <ceres/ceres.h>

#include <Eigen/Dense>
#include <array>
#include <cmath>
#include <memory>
#include <random>

#include "vio/backend/marginalization.h"
#include "vio/backend/visual_factor.h"

namespace palsim::vio {
namespace {

// r = A x_1 + B x_2 - c, a linear cost over two Euclidean blocks of 3.
class LinearCost : public ceres::SizedCostFunction<3, 3, 3> {
 public:
  LinearCost(Eigen::Matrix3d A, Eigen::Matrix3d B, Eigen::Vector3d c) : A_(A), B_(B), c_(c) {}
  bool Evaluate(double const* const* x, double* r, double** J) const override {
    const Eigen::Map<const Eigen::Vector3d> x1(x[0]), x2(x[1]);
    Eigen::Map<Eigen::Vector3d>{r} = A_ * x1 + B_ * x2 - c_;
    if (J) {
      if (J[0]) Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>{J[0]} = A_;
      if (J[1]) Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>{J[1]} = B_;
    }
    return true;
  }

 private:
  Eigen::Matrix3d A_, B_;
  Eigen::Vector3d c_;
};

// Marginalizing x1 out of {f(x1, x2), g(x2, x3)} and solving {prior(x2), g(x2, x3)} gives the full
// problem's x2, x3: exact for linear residuals, wherever the linearization point is (the Schur
// complement of a quadratic is exact), to the solver's round-off.
TEST(Marginalization, ExactOnLinearProblems) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  auto rnd = [&] {
    Eigen::Matrix3d M;
    for (int i = 0; i < 9; ++i) M.data()[i] = u(rng);
    return Eigen::Matrix3d(M + 2 * Eigen::Matrix3d::Identity());
  };
  LinearCost f(rnd(), rnd(), Eigen::Vector3d(u(rng), u(rng), u(rng)));
  LinearCost g(rnd(), rnd(), Eigen::Vector3d(u(rng), u(rng), u(rng)));
  LinearCost h(rnd(), rnd(), Eigen::Vector3d(u(rng), u(rng), u(rng)));  // x1-x3 too
  // Full solve.
  double x1[3] = {0.3, -0.2, 0.1}, x2[3] = {1, 2, 3}, x3[3] = {-1, 0, 1};
  double y1[3], y2[3], y3[3];
  std::copy(x1, x1 + 3, y1), std::copy(x2, x2 + 3, y2), std::copy(x3, x3 + 3, y3);
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  {
    ceres::Problem p(po);
    p.AddResidualBlock(&f, nullptr, y1, y2);
    p.AddResidualBlock(&g, nullptr, y2, y3);
    p.AddResidualBlock(&h, nullptr, y1, y3);
    ceres::Solver::Options so;
    so.function_tolerance = so.gradient_tolerance = so.parameter_tolerance = 1e-16;
    ceres::Solver::Summary s;
    ceres::Solve(so, &p, &s);
  }
  // Marginalize x1 (at x1's arbitrary start value) from f and h.
  std::map<const double*, const ceres::Manifold*> man;
  std::map<const double*, int> size{{x1, 3}, {x2, 3}, {x3, 3}};
  const MarginalPrior prior = marginalize({{&f, nullptr, {x1, x2}, {0}}, {&h, nullptr, {x1, x3}, {0}}}, man, size);
  ASSERT_EQ(prior.blocks.size(), 2u);
  EXPECT_EQ(prior.J0.cols(), 6);
  {
    ceres::Problem p(po);
    PriorFactor* pf = new PriorFactor(prior);
    p.AddResidualBlock(&g, nullptr, x2, x3);
    p.AddResidualBlock(pf, nullptr, prior.blocks);
    ceres::Solver::Options so;
    so.function_tolerance = so.gradient_tolerance = so.parameter_tolerance = 1e-16;
    ceres::Solver::Summary s;
    ceres::Solve(so, &p, &s);
    delete pf;
  }
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(x2[k], y2[k], 1e-9);
    EXPECT_NEAR(x3[k], y3[k], 1e-9);
  }
}

// r = A (x_a - x_b) + a * l - c: two 3-blocks seen through their difference only, and a scalar.
class DiffCost : public ceres::SizedCostFunction<2, 3, 3, 1> {
 public:
  DiffCost(Eigen::Matrix<double, 2, 3> A, Eigen::Vector2d a, Eigen::Vector2d c) : A_(A), a_(a), c_(c) {}
  bool Evaluate(double const* const* x, double* r, double** J) const override {
    const Eigen::Map<const Eigen::Vector3d> xa(x[0]), xb(x[1]);
    Eigen::Map<Eigen::Vector2d>{r} = A_ * (xa - xb) + a_ * x[2][0] - c_;
    if (J) {
      if (J[0]) Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>>{J[0]} = A_;
      if (J[1]) Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>>{J[1]} = -A_;
      if (J[2]) Eigen::Map<Eigen::Vector2d>{J[2]} = a_;
    }
    return true;
  }

 private:
  Eigen::Matrix<double, 2, 3> A_;
  Eigen::Vector2d a_, c_;
};

// The window's structure: a removed 3-block (the frame) and 30 removed scalars (the inverse depths
// it anchors), each scalar in factors with the frame and one kept block, and the kept blocks tied
// among themselves. Everything sees positions through differences, so a common translation is
// unobservable (a 3-dimensional gauge), and one kept scalar has no information at all. The prior equals the Schur complement computed in one step
// with a pseudo-inverse of the whole removed block - H* = J0^T J0, g* = J0^T r0, to round-off - and
// has rank n - 4.
TEST(Marginalization, StagedSchurEqualsTheOneStepPseudoInverse) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  constexpr int kKept = 6, kScalars = 30;
  std::vector<std::array<double, 3>> kept(kKept);
  for (auto& k : kept) k = {u(rng), u(rng), u(rng)};
  double frame[3] = {u(rng), u(rng), u(rng)};
  std::vector<double> lambda(kScalars);
  for (double& l : lambda) l = u(rng);
  double unused = 0;  // the scalar slot of the kept-kept factors, held in no factor as removed
  std::vector<std::unique_ptr<DiffCost>> costs;
  std::vector<MarginalFactor> factors;
  std::map<const double*, int> size{{frame, 3}, {&unused, 1}};
  for (auto& k : kept) size[k.data()] = 3;
  auto rndA = [&] {
    Eigen::Matrix<double, 2, 3> A;
    for (int i = 0; i < 6; ++i) A.data()[i] = u(rng);
    return A;
  };
  for (int l = 0; l < kScalars; ++l) {
    size[&lambda[std::size_t(l)]] = 1;
    for (int rep = 0; rep < 2; ++rep) {
      double* kb = kept[std::size_t((l + 3 * rep) % kKept)].data();
      costs.push_back(std::make_unique<DiffCost>(rndA(), Eigen::Vector2d(u(rng), u(rng)), Eigen::Vector2d(u(rng), u(rng))));
      factors.push_back({costs.back().get(), nullptr, {frame, kb, &lambda[std::size_t(l)]}, {0, 2}});
    }
  }
  for (int k = 0; k + 1 < kKept; ++k) {
    costs.push_back(std::make_unique<DiffCost>(rndA(), Eigen::Vector2d::Zero(), Eigen::Vector2d(u(rng), u(rng))));
    factors.push_back({costs.back().get(), nullptr, {kept[std::size_t(k)].data(), kept[std::size_t(k + 1)].data(), &unused}, {}});
  }
  std::map<const double*, const ceres::Manifold*> man;
  const MarginalPrior prior = marginalize(factors, man, size);

  // One step: assemble H and g over [frame | scalars | kept ... | unused], pseudo-invert H_mm.
  std::map<const double*, int> col;
  int c = 0;
  col[frame] = c, c += 3;
  for (double& l : lambda) col[&l] = c++;
  const int m = c;
  for (const double* b : prior.blocks) col[b] = c, c += size.at(b);
  const int n = c - m;
  ASSERT_EQ(n, int(prior.J0.cols()));
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(c, c);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(c);
  for (const MarginalFactor& f : factors) {
    double r[2], J0[6], J1[6], J2[2];
    double* jac[3] = {J0, J1, J2};
    const double* params[3] = {f.blocks[0], f.blocks[1], f.blocks[2]};
    ASSERT_TRUE(f.cost->Evaluate(params, r, jac));
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(2, c);
    J.middleCols(col.at(f.blocks[0]), 3) += Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>>(J0);
    J.middleCols(col.at(f.blocks[1]), 3) += Eigen::Map<Eigen::Matrix<double, 2, 3, Eigen::RowMajor>>(J1);
    J.middleCols(col.at(f.blocks[2]), 1) += Eigen::Map<Eigen::Vector2d>(J2);
    H += J.transpose() * J;
    g += J.transpose() * Eigen::Map<Eigen::Vector2d>(r);
  }
  const Eigen::MatrixXd Hmm_inv = H.topLeftCorner(m, m).completeOrthogonalDecomposition().pseudoInverse();
  const Eigen::MatrixXd Hs = H.bottomRightCorner(n, n) - H.block(m, 0, n, m) * Hmm_inv * H.block(0, m, m, n);
  const Eigen::VectorXd gs = g.tail(n) - H.block(m, 0, n, m) * Hmm_inv * g.head(m);
  // Round-off: a few hundred operations on entries of order 1-10, relative 1e-15 each.
  const double scale = Hs.norm();
  EXPECT_LT((prior.J0.transpose() * prior.J0 - Hs).norm(), 1e-10 * scale);
  EXPECT_LT((prior.J0.transpose() * prior.r0 - gs).norm(), 1e-10 * std::max(1.0, gs.norm()));
  EXPECT_EQ(prior.J0.rows(), n - 4);  // the common translation and the unused scalar dropped, nothing else
}

// The prior over a pose block (ProductManifold of R³ and the quaternion): its ambient Jacobian,
// taken through the manifold's PlusJacobian, is J0 at the linearization point (first-order
// consistency, marginalization.h), and the cost is ½ dx^T H* dx + g*^T dx + const in the tangent
// coordinates dx = Minus(x, x0).
TEST(Marginalization, PriorOnPoseManifoldMatchesTheQuadratic) {
  PoseManifold manifold;
  double pose[7] = {0.1, -0.3, 0.7, 0, 0, 0, 1};
  Eigen::Map<Eigen::Quaterniond>{pose + 3} = Eigen::Quaterniond(Eigen::AngleAxisd(2.5, Eigen::Vector3d(1, 2, -1).normalized()));
  // A factor on the pose: r = W (Minus(x, target)), so H = W^T W, with the pose marginalized... keep
  // it: marginalize an extra Euclidean block tied to the pose instead.
  struct Tie : ceres::CostFunction {
    const ceres::Manifold* m;
    double target[7];
    Tie(const ceres::Manifold* man, const double* t) : m(man) {
      std::copy(t, t + 7, target);
      set_num_residuals(6);
      mutable_parameter_block_sizes()->push_back(7);
      mutable_parameter_block_sizes()->push_back(6);
    }
    bool Evaluate(double const* const* x, double* r, double** J) const override {
      double d[6];
      m->Minus(x[0], target, d);
      for (int i = 0; i < 6; ++i) r[i] = 3.0 * d[i] - x[1][i];
      if (J) {
        if (J[0]) {
          Eigen::Matrix<double, 6, 7, Eigen::RowMajor> M;
          m->MinusJacobian(x[0], M.data());  // first order at x = target
          Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>>{J[0]} = 3.0 * M;
        }
        if (J[1]) Eigen::Map<Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>{J[1]} = -Eigen::Matrix<double, 6, 6>::Identity();
      }
      return true;
    }
  };
  double extra[6] = {0.01, 0.02, -0.03, 0.0, 0.1, -0.05};
  Tie tie(&manifold, pose);
  struct Anchor : ceres::SizedCostFunction<6, 6> {
    bool Evaluate(double const* const* x, double* r, double** J) const override {
      for (int i = 0; i < 6; ++i) r[i] = 2.0 * x[0][i];
      if (J && J[0]) Eigen::Map<Eigen::Matrix<double, 6, 6, Eigen::RowMajor>>{J[0]} = 2.0 * Eigen::Matrix<double, 6, 6>::Identity();
      return true;
    }
  } anchor;
  std::map<const double*, const ceres::Manifold*> man{{pose, &manifold}};
  std::map<const double*, int> size{{pose, 7}, {extra, 6}};
  const MarginalPrior prior = marginalize({{&tie, nullptr, {pose, extra}, {1}}, {&anchor, nullptr, {extra}, {0}}}, man, size);
  ASSERT_EQ(prior.blocks.size(), 1u);
  ASSERT_EQ(prior.J0.cols(), 6);
  // Analytic: min over e of |3 d - e|² + |2 e|²  =  |d|² * 9*4/(1+4) = 7.2 |d|²  =>  H* = 14.4 I
  // (½|r|² convention: ½ r^T r = 3.6 |d|² + ... => J0^T J0 = 7.2 I); g* from the current residual.
  const Eigen::MatrixXd H = prior.J0.transpose() * prior.J0;
  EXPECT_NEAR((H - 7.2 * Eigen::MatrixXd::Identity(6, 6)).norm(), 0, 1e-9);
  // Jacobian through the manifold at x0: J_ambient * PlusJacobian = J0.
  PriorFactor pf(prior);
  double r[6], J[6 * 7];
  double* jac[1] = {J};
  const double* params[1] = {pose};
  ASSERT_TRUE(pf.Evaluate(params, r, jac));
  Eigen::Matrix<double, 7, 6, Eigen::RowMajor> P;
  manifold.PlusJacobian(pose, P.data());
  const Eigen::MatrixXd Jt = Eigen::Map<Eigen::Matrix<double, 6, 7, Eigen::RowMajor>>(J) * P;
  EXPECT_NEAR((Jt - prior.J0).norm(), 0, 1e-12);
  // Moving along the tangent by delta changes the residual by J0 delta to first order (error O(|delta|²)).
  const double delta[6] = {1e-4, -2e-4, 3e-4, 2e-4, -1e-4, 1e-4};
  double moved[7];
  manifold.Plus(pose, delta, moved);
  double r2[6];
  const double* p2[1] = {moved};
  ASSERT_TRUE(pf.Evaluate(p2, r2, nullptr));
  const Eigen::VectorXd pred = Eigen::Map<Eigen::VectorXd>(r, 6) + prior.J0 * Eigen::Map<const Eigen::VectorXd>(delta, 6);
  EXPECT_NEAR((Eigen::Map<Eigen::VectorXd>(r2, 6) - pred).norm(), 0, 1e-7);  // |delta|² ~ 2e-7 scale
}

// The bearing factor: zero at the truth for anchors and observations on the negative plane and at
// |z| ~ 0; a rotation of the landmark by a small angle a about an axis normal to the bearing gives
// |r| = sin(a) / sigma; the time offset moves the bearing along its velocity.
TEST(BearingFactor, ZeroAtTruthAndMeasuresTheAngle) {
  const double sigma = 1e-3;
  double pose_i[7] = {0.2, -0.1, 1.0, 0, 0, 0, 1}, pose_j[7] = {0.5, 0.3, 1.1, 0, 0, 0, 1};
  Eigen::Map<Eigen::Quaterniond>{pose_i + 3} = Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, 1, 0.3).normalized()));
  Eigen::Map<Eigen::Quaterniond>{pose_j + 3} = Eigen::Quaterniond(Eigen::AngleAxisd(-1.9, Eigen::Vector3d(1, -0.4, 0.3).normalized()));
  double ex[7] = {0.05, -0.02, 0.1, 0, 0, 0, 1};
  Eigen::Map<Eigen::Quaterniond>{ex + 3} = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX()));
  const Eigen::Vector3d p_i(pose_i), p_j(pose_j), p_bc(ex);
  const Eigen::Quaterniond q_i(pose_i + 3), q_j(pose_j + 3), q_bc(ex + 3);
  for (const Eigen::Vector3d& dir : {Eigen::Vector3d(0.3, 0.2, -0.9), Eigen::Vector3d(1, 0.5, 0.01),
                                    Eigen::Vector3d(-0.2, 0.1, 1), Eigen::Vector3d(0.0, 0.1, -1)}) {
    const Eigen::Vector3d f_i = dir.normalized();
    const double depth = 3.7;
    const Eigen::Vector3d X_w = q_i * (q_bc * (f_i * depth) + p_bc) + p_i;
    const Eigen::Vector3d X_cj = q_bc.conjugate() * (q_j.conjugate() * (X_w - p_j) - p_bc);
    const Eigen::Vector3d f_j = X_cj.normalized();
    double inv_depth = 1 / depth, td = 0.0;
    std::unique_ptr<ceres::CostFunction> c(
        BearingResidual::create(f_i, f_j, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 0, 0, sigma));
    const double* params[5] = {pose_i, pose_j, ex, &inv_depth, &td};
    double r[2];
    ASSERT_TRUE(c->Evaluate(params, r, nullptr));
    EXPECT_NEAR(std::hypot(r[0], r[1]), 0, 1e-9);
    // Observation rotated by a = 0.01 rad about an axis normal to f_j.
    const Eigen::Vector3d axis = f_j.cross(Eigen::Vector3d(0.3, -0.5, 0.8)).normalized();
    const double a = 0.01;
    const Eigen::Vector3d f_obs = Eigen::AngleAxisd(a, axis) * f_j;
    std::unique_ptr<ceres::CostFunction> c2(
        BearingResidual::create(f_i, f_obs, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), 0, 0, sigma));
    ASSERT_TRUE(c2->Evaluate(params, r, nullptr));
    EXPECT_NEAR(std::hypot(r[0], r[1]), std::sin(a) / sigma, 1e-9 / sigma);
    // Time offset: the observation is stamped 5 ms off and moves with fdot; at td = td0 + 5 ms the
    // velocity brings it back onto the truth (exactly, for a linear motion of the unnormalized vector).
    const Eigen::Vector3d fdot = 0.8 * axis.cross(f_j);
    const double shift = 0.005;
    const Eigen::Vector3d f_stamped = f_j + shift * fdot;  // what was measured at td0
    std::unique_ptr<ceres::CostFunction> c3(
        BearingResidual::create(f_i, f_stamped, Eigen::Vector3d::Zero(), fdot, 0, 0, sigma));
    td = shift;
    ASSERT_TRUE(c3->Evaluate(params, r, nullptr));
    EXPECT_NEAR(std::hypot(r[0], r[1]), 0, 1e-9);
  }
}

// The Jacobians (automatic differentiation) against central differences through the manifolds.
TEST(BearingFactor, JacobiansMatchCentralDifferences) {
  PoseManifold manifold;
  double pose_i[7] = {0.2, -0.1, 1.0, 0, 0, 0, 1}, pose_j[7] = {0.5, 0.3, 1.1, 0, 0, 0, 1};
  Eigen::Map<Eigen::Quaterniond>{pose_i + 3} = Eigen::Quaterniond(Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, 1, 0.3).normalized()));
  Eigen::Map<Eigen::Quaterniond>{pose_j + 3} = Eigen::Quaterniond(Eigen::AngleAxisd(-1.9, Eigen::Vector3d(1, -0.4, 0.3).normalized()));
  double ex[7] = {0.05, -0.02, 0.1, 0, 0, 0, 1};
  double inv_depth = 0.3, td = 0.001;
  std::unique_ptr<ceres::CostFunction> c(BearingResidual::create(
      Eigen::Vector3d(0.3, 0.2, -0.9).normalized(), Eigen::Vector3d(0.1, -0.99, 0.02).normalized(),
      Eigen::Vector3d(0.1, 0.2, 0.1), Eigen::Vector3d(-0.3, 0.0, 0.2), 0.0, 0.0, 1e-3));
  double* blocks[5] = {pose_i, pose_j, ex, &inv_depth, &td};
  const int sizes[5] = {7, 7, 7, 1, 1};
  double r0[2];
  std::vector<std::vector<double>> J(5);
  std::vector<double*> jp(5);
  for (int b = 0; b < 5; ++b) J[b].resize(2 * sizes[b]), jp[b] = J[b].data();
  ASSERT_TRUE(c->Evaluate(blocks, r0, jp.data()));
  const double h = 1e-6;
  for (int b = 0; b < 5; ++b) {
    const bool on_manifold = sizes[b] == 7;
    const int tangent = on_manifold ? 6 : 1;
    Eigen::MatrixXd Ja = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(J[b].data(), 2, sizes[b]);
    Eigen::MatrixXd Jt = Ja;
    if (on_manifold) {
      Eigen::Matrix<double, 7, 6, Eigen::RowMajor> P;
      manifold.PlusJacobian(blocks[b], P.data());
      Jt = Ja * P;
    }
    for (int k = 0; k < tangent; ++k) {
      std::vector<double> orig(blocks[b], blocks[b] + sizes[b]);
      double d[6] = {0, 0, 0, 0, 0, 0};
      double rp[2], rm[2];
      d[k] = h;
      if (on_manifold) manifold.Plus(orig.data(), d, blocks[b]); else blocks[b][0] = orig[0] + h;
      c->Evaluate(blocks, rp, nullptr);
      d[k] = -h;
      if (on_manifold) manifold.Plus(orig.data(), d, blocks[b]); else blocks[b][0] = orig[0] - h;
      c->Evaluate(blocks, rm, nullptr);
      std::copy(orig.begin(), orig.end(), blocks[b]);
      for (int i = 0; i < 2; ++i) {
        const double num = (rp[i] - rm[i]) / (2 * h);
        // Central differences: truncation O(h²·|r'''|) and round-off O(eps |r| / h); |r| ~ 1e3 here.
        EXPECT_NEAR(Jt(i, k), num, 1e-4 * std::max(1.0, std::abs(num))) << "block " << b << " coordinate " << k;
      }
    }
  }
}

}  // namespace
}  // namespace palsim::vio

namespace palsim::vio {
namespace {

// The analytic BearingFactor and the automatic differentiation of the same residual agree: equal
// residuals, and equal Jacobians in the tangent spaces (ambient Jacobians times PlusJacobian; the
// ambient ones differ off the tangent, which Ceres never uses), for bearings on both sides of z = 0.
TEST(BearingFactor, AnalyticEqualsAutomaticDifferentiation) {
  PoseManifold manifold;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 20; ++trial) {
    double pose_i[7], pose_j[7], ex[7];
    for (double* p : {pose_i, pose_j, ex}) {
      for (int k = 0; k < 3; ++k) p[k] = u(rng);
      Eigen::Map<Eigen::Quaterniond>{p + 3} =
          Eigen::Quaterniond(Eigen::AngleAxisd(3 * u(rng), Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized()));
    }
    double inv_depth = 0.2 + 0.5 * (u(rng) + 1), td = 0.01 * u(rng);
    const Eigen::Vector3d f_i = Eigen::Vector3d(u(rng), u(rng), trial % 2 ? -0.9 : 0.02).normalized();
    const Eigen::Vector3d f_j = Eigen::Vector3d(u(rng), u(rng), trial % 3 ? -0.3 : 0.001).normalized();
    const Eigen::Vector3d fd_i(u(rng), u(rng), u(rng)), fd_j(u(rng), u(rng), u(rng));
    std::unique_ptr<ceres::CostFunction> a(BearingResidual::create(f_i, f_j, fd_i, fd_j, 0.002, -0.001, 1e-3));
    std::unique_ptr<ceres::CostFunction> b(BearingResidual::createAutoDiff(f_i, f_j, fd_i, fd_j, 0.002, -0.001, 1e-3));
    const double* params[5] = {pose_i, pose_j, ex, &inv_depth, &td};
    const int sizes[5] = {7, 7, 7, 1, 1};
    double ra[2], rb[2];
    std::vector<double> Ja[5], Jb[5];
    double* pa[5];
    double* pb[5];
    for (int k = 0; k < 5; ++k) Ja[k].resize(2 * sizes[k]), Jb[k].resize(2 * sizes[k]), pa[k] = Ja[k].data(), pb[k] = Jb[k].data();
    ASSERT_TRUE(a->Evaluate(params, ra, pa));
    ASSERT_TRUE(b->Evaluate(params, rb, pb));
    const double scale = std::max(1.0, std::hypot(rb[0], rb[1]));
    EXPECT_NEAR(ra[0], rb[0], 1e-12 * scale);
    EXPECT_NEAR(ra[1], rb[1], 1e-12 * scale);
    for (int k = 0; k < 5; ++k) {
      Eigen::MatrixXd A = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(pa[k], 2, sizes[k]);
      Eigen::MatrixXd Bm = Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(pb[k], 2, sizes[k]);
      if (sizes[k] == 7) {
        Eigen::Matrix<double, 7, 6, Eigen::RowMajor> P;
        manifold.PlusJacobian(params[k], P.data());
        A = A * P;
        Bm = Bm * P;
      }
      EXPECT_LE((A - Bm).norm(), 1e-9 * std::max(1.0, Bm.norm())) << "block " << k << " trial " << trial;
    }
  }
}

}  // namespace
}  // namespace palsim::vio
