// Marginalization into a Schur-complement prior (derivation in marginalization.h).
#include "vio/backend/marginalization.h"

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
  std::map<const double*, int> column;
  int m = 0, n = 0;
  for (double* b : order_removed) column[b] = m, m += tangentSize(manifoldOf(b), ambientOf(b));
  for (double* b : order_kept) column[b] = m + n, n += tangentSize(manifoldOf(b), ambientOf(b));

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
    for (std::size_t a = 0; a < f.blocks.size(); ++a) {
      const int ca = column[f.blocks[a]], na = int(Jt[a].cols());
      g.segment(ca, na) += Jt[a].transpose() * r;
      for (std::size_t b = 0; b < f.blocks.size(); ++b) {
        const int cb = column[f.blocks[b]], nb = int(Jt[b].cols());
        H.block(ca, cb, na, nb) += Jt[a].transpose() * Jt[b];
      }
    }
  }

  // Schur complement with a pseudo-inverse of the removed block.
  Eigen::MatrixXd Hs;
  Eigen::VectorXd gs;
  if (m > 0) {
    const Eigen::MatrixXd Hmm = 0.5 * (H.topLeftCorner(m, m) + H.topLeftCorner(m, m).transpose());
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Hmm);
    const double lmax = std::max(es.eigenvalues().cwiseAbs().maxCoeff(), 1e-300);
    const Eigen::VectorXd inv =
        (es.eigenvalues().array() > eigen_threshold * lmax).select(es.eigenvalues().array().inverse(), 0);
    const Eigen::MatrixXd Hmm_inv = es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
    const Eigen::MatrixXd Hnm = H.block(m, 0, n, m);
    Hs = H.bottomRightCorner(n, n) - Hnm * Hmm_inv * Hnm.transpose();
    gs = g.tail(n) - Hnm * Hmm_inv * g.head(m);
  } else {
    Hs = H;
    gs = g;
  }
  Hs = 0.5 * (Hs + Hs.transpose());
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Hs);
  const double lmax = n > 0 ? std::max(es.eigenvalues().maxCoeff(), 1e-300) : 1.0;
  std::vector<int> keep;
  for (int i = 0; i < n; ++i)
    if (es.eigenvalues()[i] > eigen_threshold * lmax) keep.push_back(i);

  MarginalPrior prior;
  prior.J0.resize(int(keep.size()), n);
  prior.r0.resize(int(keep.size()));
  for (std::size_t k = 0; k < keep.size(); ++k) {
    const double s = es.eigenvalues()[keep[k]];
    const Eigen::VectorXd v = es.eigenvectors().col(keep[k]);
    prior.J0.row(int(k)) = std::sqrt(s) * v.transpose();
    prior.r0[int(k)] = v.dot(gs) / std::sqrt(s);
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
