// Marginalization of the sliding window into a Gaussian prior (Schur complement), and the prior as
// a Ceres cost.
//
// The factors that touch the blocks to be removed (the oldest keyframe's pose and speed-bias, the
// inverse depths of the landmarks it anchors, and the previous prior) are linearized at the current
// estimate. With each factor's whitened residual r_k and its Jacobian J_k in the TANGENT spaces of
// its blocks (ambient Jacobians times each manifold's PlusJacobian), and a robust loss applied as
// Ceres's own corrector does (Triggs et al., "Bundle adjustment: a modern synthesis", §4.3):
//   H = sum J_k^T J_k,   g = sum J_k^T r_k,
// ordered [removed m | kept n], the kept part of the linearized cost after minimizing over the
// removed tangent coordinates is
//   H* = H_nn - H_nm H_mm^+ H_mn,   g* = g_n - H_nm H_mm^+ g_m
// (H_mm^+ the pseudo-inverse: eigenvalues below a relative threshold are treated as 0, so an
// unobservable removed direction - a landmark seen from one baseline only - adds nothing). The
// removed landmarks' inverse depths share no factor with each other, so H_mm's landmark part is
// diagonal: they are eliminated one by one first, each only where its factors reach, and then the
// frame's 15 dimensions by an eigen-decomposition (the Schur complement of a Schur complement; for
// an invertible H_mm exactly the one-step result, tested against it).
// H* = P^T L D L^T P (Cholesky with symmetric pivoting, rank-revealing on a semi-definite matrix;
// the directions with D below the threshold - the gauge - dropped) is written as a least-squares
// prior
//   r(x) = r0 + J0 * dx,   J0 = D^(1/2) L^T P,   r0 = D^(-1/2) L^-1 P g*,
// (the same cost as an eigen-decomposition's S^(1/2) V^T; n³/3 flops on the ~160 kept columns
// against about 9n³ for a symmetric eigen-decomposition with its vectors, Golub & Van Loan §8.3),
// dx = the stacked Minus(x_k, x0_k) of the kept blocks at their linearization points x0_k, so that
// ½|r|² = ½ dx^T H* dx + g*^T dx + const. The prior's Jacobian with respect to a block's ambient
// parameters is J0_k * MinusJacobian(x_k) (first order in x - x0, as VINS-Mono's constant Jacobian),
// which Ceres turns back into J0_k through the block's PlusJacobian.
#pragma once

#include <ceres/ceres.h>

#include <Eigen/Core>
#include <map>
#include <memory>
#include <vector>

namespace palsim::vio {

/// One factor to linearize: a cost function (not owned), an optional loss (not owned), its
/// parameter blocks in the cost function's order, and which of them are removed.
struct MarginalFactor {
  const ceres::CostFunction* cost = nullptr;
  const ceres::LossFunction* loss = nullptr;
  std::vector<double*> blocks;
  std::vector<int> remove;  ///< indices into blocks
};

/// The prior left by a marginalization: the kept blocks with their linearization points.
struct MarginalPrior {
  std::vector<double*> blocks;                     ///< kept blocks, in the prior's column order
  std::vector<int> ambient_sizes, tangent_sizes;   ///< per block
  std::vector<const ceres::Manifold*> manifolds;   ///< per block; nullptr = Euclidean (not owned)
  std::vector<std::vector<double>> x0;             ///< linearization points
  Eigen::MatrixXd J0;                              ///< rank x sum(tangent_sizes)
  Eigen::VectorXd r0;                              ///< rank
  bool empty() const { return r0.size() == 0; }
  /// Whether the prior involves a block.
  bool involves(const double* block) const;
};

/// Linearizes the factors at the blocks' current values and marginalizes the removed blocks.
/// `manifold_of` gives each block's manifold (nullptr for Euclidean ones; not owned, must outlive
/// the prior); `ambient_size_of` each block's size. A block is removed if any factor lists it as
/// removed. Throws std::invalid_argument on inconsistent input (a block of two sizes, a removed
/// block that appears in no factor).
MarginalPrior marginalize(const std::vector<MarginalFactor>& factors,
                          const std::map<const double*, const ceres::Manifold*>& manifold_of,
                          const std::map<const double*, int>& ambient_size_of, double eigen_threshold = 1e-8);

/// The prior as a Ceres cost over its kept blocks (a copy of the prior is held).
class PriorFactor : public ceres::CostFunction {
 public:
  explicit PriorFactor(MarginalPrior prior);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;
  const MarginalPrior& prior() const { return prior_; }

 private:
  MarginalPrior prior_;
};

}  // namespace palsim::vio
