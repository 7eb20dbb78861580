// Marginalization into a Schur-complement prior (derivation in marginalization.h).
#include "vio/backend/marginalization.h"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

namespace palsim::vio {

bool MarginalPrior::involves(const double* block) const {
  return std::find(blocks.begin(), blocks.end(), block) != blocks.end();
}

namespace {

int tangentSize(const ceres::Manifold* m, int ambient) { return m ? m->TangentSize() : ambient; }

// Ambient -> tangent Jacobian: J_amb (rows x ambient) * PlusJacobian (ambient x tangent).
Eigen::MatrixXd toTangent(const Eigen::MatrixXd& J_amb, const ceres::Manifold* m, const double* x) {
  if (!m) return J_amb;
  Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> P(m->AmbientSize(), m->TangentSize());
  m->PlusJacobian(x, P.data());
  return J_amb * P;
}

// The pseudo-inverse of a symmetric block: eigenvalues at or below thr_abs count as 0 (a 1x1 block
// directly).
Eigen::MatrixXd pseudoInverse(const Eigen::MatrixXd& S, double thr_abs) {
  if (S.rows() == 1) return Eigen::MatrixXd::Constant(1, 1, S(0, 0) > thr_abs ? 1.0 / S(0, 0) : 0.0);
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(S);
  const Eigen::VectorXd inv = (es.eigenvalues().array() > thr_abs).select(es.eigenvalues().array().inverse(), 0);
  return es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
}

}  // namespace

MarginalPrior marginalize(const std::vector<MarginalFactor>& factors,
                          const std::map<const double*, const ceres::Manifold*>& manifold_of,
                          const std::map<const double*, int>& ambient_size_of, double eigen_threshold) {
  // Column layout: removed blocks first, then kept, each in order of first appearance.
  std::set<const double*> removed;
  for (const MarginalFactor& f : factors)
    for (int k : f.remove) {
      if (k < 0 || k >= int(f.blocks.size())) throw std::invalid_argument("marginalize: remove index out of range");
      removed.insert(f.blocks[std::size_t(k)]);
    }
  std::vector<double*> order_removed, order_kept;
  std::set<const double*> seen;
  for (const MarginalFactor& f : factors)
    for (double* b : f.blocks)
      if (seen.insert(b).second) (removed.count(b) ? order_removed : order_kept).push_back(b);
  auto manifoldOf = [&](const double* b) -> const ceres::Manifold* {
    const auto it = manifold_of.find(b);
    return it == manifold_of.end() ? nullptr : it->second;
  };
  auto ambientOf = [&](const double* b) {
    const auto it = ambient_size_of.find(b);
    if (it == ambient_size_of.end()) throw std::invalid_argument("marginalize: a block without a size");
    return it->second;
  };
  auto sizeOf = [&](const double* b) { return tangentSize(manifoldOf(b), ambientOf(b)); };
  // The blocks each removed block shares a factor with.
  std::map<const double*, std::vector<const double*>> mates;
  for (const MarginalFactor& f : factors)
    for (const double* b : f.blocks) {
      if (!removed.count(b)) continue;
      std::vector<const double*>& mb = mates[b];
      for (const double* o : f.blocks)
        if (o != b && std::find(mb.begin(), mb.end(), o) == mb.end()) mb.push_back(o);
    }
  // Stage B: removed blocks of at most kMaxStageB tangent dimensions, smallest first, each taken
  // when it shares no factor with one taken before; the other removed blocks are stage A.
  constexpr int kMaxStageB = 3;
  std::vector<double*> candidates;
  for (double* b : order_removed)
    if (sizeOf(b) <= kMaxStageB) candidates.push_back(b);
  std::stable_sort(candidates.begin(), candidates.end(), [&](const double* x, const double* y) { return sizeOf(x) < sizeOf(y); });
  std::set<const double*> in_b;
  for (double* b : candidates) {
    const std::vector<const double*>& mb = mates[b];
    if (std::none_of(mb.begin(), mb.end(), [&](const double* o) { return in_b.count(o) > 0; })) in_b.insert(b);
  }
  std::vector<double*> order_a, order_b;
  for (double* b : order_removed) (in_b.count(b) ? order_b : order_a).push_back(b);
  std::map<const double*, int> column;
  int m_a = 0, m = 0, n = 0;
  for (double* b : order_a) column[b] = m, m += sizeOf(b);
  m_a = m;
  for (double* b : order_b) column[b] = m, m += sizeOf(b);
  for (double* b : order_kept) column[b] = m + n, n += sizeOf(b);

  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(m + n, m + n);
  Eigen::VectorXd g = Eigen::VectorXd::Zero(m + n);
  for (const MarginalFactor& f : factors) {
    const int rows = f.cost->num_residuals();
    const std::vector<int32_t>& sizes = f.cost->parameter_block_sizes();
    if (sizes.size() != f.blocks.size()) throw std::invalid_argument("marginalize: block count mismatch");
    Eigen::VectorXd r(rows);
    std::vector<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> J(f.blocks.size());
    std::vector<double*> jac(f.blocks.size());
    for (std::size_t k = 0; k < f.blocks.size(); ++k) {
      if (sizes[k] != ambientOf(f.blocks[k])) throw std::invalid_argument("marginalize: block size mismatch");
      J[k].resize(rows, sizes[k]);
      jac[k] = J[k].data();
    }
    std::vector<const double*> params(f.blocks.begin(), f.blocks.end());
    if (!f.cost->Evaluate(params.data(), r.data(), jac.data())) continue;  // cannot linearize: drop it
    std::vector<Eigen::MatrixXd> Jt(f.blocks.size());
    for (std::size_t k = 0; k < f.blocks.size(); ++k) Jt[k] = toTangent(J[k], manifoldOf(f.blocks[k]), f.blocks[k]);
    if (f.loss) {
      // Ceres's Corrector: scale the residual and Jacobian so that the Gauss-Newton step of the
      // corrected problem is that of the robustified one.
      const double sq = r.squaredNorm();
      double rho[3];
      f.loss->Evaluate(sq, rho);
      const double sqrt_rho1 = std::sqrt(std::max(rho[1], 0.0));
      double alpha = 0;
      if (sq > 0 && rho[2] > 0) alpha = 1 - std::sqrt(std::max(0.0, 1 + 2 * sq * rho[2] / rho[1]));
      const double r_scale = sqrt_rho1 / (1 - alpha);
      for (std::size_t k = 0; k < Jt.size(); ++k) {
        if (sq > 0 && alpha != 0)
          Jt[k] = sqrt_rho1 * (Jt[k] - (alpha / sq) * r * (r.transpose() * Jt[k]));
        else
          Jt[k] *= sqrt_rho1;
      }
      r *= r_scale;
    }
    // The upper triangle of H only (mirrored below once all factors are in).
    std::vector<int> col(f.blocks.size());
    for (std::size_t a = 0; a < f.blocks.size(); ++a) col[a] = column.at(f.blocks[a]);
    for (std::size_t a = 0; a < f.blocks.size(); ++a) {
      const int ca = col[a], na = int(Jt[a].cols());
      g.segment(ca, na).noalias() += Jt[a].transpose() * r;
      for (std::size_t b = 0; b < f.blocks.size(); ++b) {
        const int cb = col[b], nb = int(Jt[b].cols());
        if (cb < ca) continue;
        if (cb == ca) {
          H.block(ca, ca, na, na).selfadjointView<Eigen::Upper>().rankUpdate(Jt[a].transpose());
        } else {
          H.block(ca, cb, na, nb).noalias() += Jt[a].transpose() * Jt[b];
        }
      }
    }
  }

  H.triangularView<Eigen::StrictlyLower>() = H.transpose().eval();

  // Schur complement with a pseudo-inverse of the removed block, in two stages. The removed blocks
  // of stage B (small blocks no two of which share a factor: the inverse depths of the landmarks
  // the removed frame anchors) make a block-diagonal H_BB, eliminated block by block where their
  // factors reach; the rest (stage A: the removed frame's pose and speed-bias) through a dense
  // eigen-decomposition. For an invertible H_mm this equals the one-step Schur complement exactly
  // (the Schur complement of a Schur complement); a B block whose information lies below the
  // threshold adds nothing, as in the one-step pseudo-inverse.
  double hmax = 0;
  for (int i = 0; i < m; ++i) hmax = std::max(hmax, H(i, i));
  const double thr_abs = eigen_threshold * std::max(hmax, 1e-300);
  std::vector<Eigen::Index> keep_cols;  // R = A ∪ kept, in column order
  for (int i = 0; i < m_a; ++i) keep_cols.push_back(i);
  for (int i = 0; i < n; ++i) keep_cols.push_back(m + i);
  for (const double* b : order_b) {
    const int cb = column.at(b), sb = sizeOf(b);
    std::vector<Eigen::Index> idx;  // the columns of the blocks b shares a factor with (none in stage B)
    for (const double* nb : mates.at(b)) {
      const int c = column.at(nb);
      for (int i = 0; i < sizeOf(nb); ++i) idx.push_back(c + i);
    }
    const Eigen::MatrixXd Hbb_inv =
        pseudoInverse(0.5 * (H.block(cb, cb, sb, sb) + H.block(cb, cb, sb, sb).transpose()), thr_abs);
    const Eigen::MatrixXd Hrb = H(idx, Eigen::seqN(cb, sb));
    const Eigen::MatrixXd K = Hrb * Hbb_inv;
    H(idx, idx) -= K * Hrb.transpose();
    g(idx) -= K * g.segment(cb, sb);
  }
  Eigen::MatrixXd Hr = H(keep_cols, keep_cols);
  Eigen::VectorXd gr = g(keep_cols);
  Eigen::MatrixXd Hs;
  Eigen::VectorXd gs;
  if (m_a > 0) {
    const Eigen::MatrixXd Hmm_inv =
        pseudoInverse(0.5 * (Hr.topLeftCorner(m_a, m_a) + Hr.topLeftCorner(m_a, m_a).transpose()), thr_abs);
    const Eigen::MatrixXd Hnm = Hr.block(m_a, 0, n, m_a);
    Hs = Hr.bottomRightCorner(n, n) - Hnm * Hmm_inv * Hnm.transpose();
    gs = gr.tail(n) - Hnm * Hmm_inv * gr.head(m_a);
  } else {
    Hs = std::move(Hr);
    gs = std::move(gr);
  }
  Hs = 0.5 * (Hs + Hs.transpose());

  // H* = P^T L D L^T P (Cholesky with symmetric pivoting, rank-revealing on a positive
  // semi-definite matrix: the unobservable directions - the gauge - end up last with D ~ 0). With
  // y = L^T P dx and c = L^-1 P g*:  ½ dx^T H* dx + g*^T dx = sum_i ½ (sqrt(D_i) y_i + c_i / sqrt(D_i))²
  // + const, so the prior's rows are J0_i = sqrt(D_i) (L^T P)_i, r0_i = c_i / sqrt(D_i), for the D_i
  // above the threshold (the gradient has no component along the dropped directions: the cost is
  // invariant along them).
  MarginalPrior prior;
  if (n > 0) {
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(Hs);
    const Eigen::VectorXd D = ldlt.vectorD();
    const double dmax = std::max(D.maxCoeff(), 1e-300);
    std::vector<int> keep;
    for (int i = 0; i < n; ++i)
      if (D[i] > eigen_threshold * dmax) keep.push_back(i);
    Eigen::MatrixXd LtP = ldlt.transpositionsP().transpose() * Eigen::MatrixXd::Identity(n, n);  // P^T
    LtP = ldlt.matrixU() * LtP.transpose();                                                      // L^T P
    Eigen::VectorXd c = ldlt.transpositionsP() * gs;
    ldlt.matrixL().solveInPlace(c);
    prior.J0.resize(int(keep.size()), n);
    prior.r0.resize(int(keep.size()));
    for (std::size_t k = 0; k < keep.size(); ++k) {
      const double sd = std::sqrt(D[keep[k]]);
      prior.J0.row(int(k)) = sd * LtP.row(keep[k]);
      prior.r0[int(k)] = c[keep[k]] / sd;
    }
  } else {
    prior.J0.resize(0, 0);
    prior.r0.resize(0);
  }
  for (double* b : order_kept) {
    const ceres::Manifold* man = manifoldOf(b);
    const int amb = ambientOf(b);
    prior.blocks.push_back(b);
    prior.ambient_sizes.push_back(amb);
    prior.tangent_sizes.push_back(tangentSize(man, amb));
    prior.manifolds.push_back(man);
    prior.x0.emplace_back(b, b + amb);
  }
  return prior;
}

PriorFactor::PriorFactor(MarginalPrior prior) : prior_(std::move(prior)) {
  set_num_residuals(int(prior_.r0.size()));
  for (int s : prior_.ambient_sizes) mutable_parameter_block_sizes()->push_back(s);
}

bool PriorFactor::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const int n = int(prior_.J0.cols()), rows = int(prior_.r0.size());
  Eigen::VectorXd dx(n);
  int c = 0;
  for (std::size_t k = 0; k < prior_.blocks.size(); ++k) {
    const int t = prior_.tangent_sizes[k];
    if (prior_.manifolds[k]) {
      if (!prior_.manifolds[k]->Minus(parameters[k], prior_.x0[k].data(), dx.data() + c)) return false;
    } else {
      for (int i = 0; i < t; ++i) dx[c + i] = parameters[k][i] - prior_.x0[k][std::size_t(i)];
    }
    c += t;
  }
  Eigen::Map<Eigen::VectorXd>(residuals, rows) = prior_.r0 + prior_.J0 * dx;
  if (!jacobians) return true;
  c = 0;
  for (std::size_t k = 0; k < prior_.blocks.size(); ++k) {
    const int t = prior_.tangent_sizes[k], a = prior_.ambient_sizes[k];
    if (jacobians[k]) {
      Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> J(jacobians[k], rows, a);
      if (prior_.manifolds[k]) {
        Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> M(t, a);
        prior_.manifolds[k]->MinusJacobian(parameters[k], M.data());
        J = prior_.J0.middleCols(c, t) * M;
      } else {
        J = prior_.J0.middleCols(c, t);
      }
    }
    c += t;
  }
  return true;
}

}  // namespace palsim::vio
