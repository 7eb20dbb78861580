#include "vio/geometry/relative_pose.h"

#include <Eigen/SVD>
#include <array>
#include <limits>
#include <memory>
#include <opengv/relative_pose/CentralRelativeAdapter.hpp>
#include <opengv/relative_pose/methods.hpp>
#include <opengv/sac/Ransac.hpp>
#include <opengv/sac_problems/relative_pose/CentralRelativePoseSacProblem.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#include "vio/geometry/bearing.h"
#include "vio/geometry/geometry_internal.h"

namespace palsim::vio {

namespace {

using opengv::sac_problems::relative_pose::CentralRelativePoseSacProblem;

// OpenGV's relative-pose model is [R12 | t12], the pose of view 2 in view 1 (X_1 = R12 X_2 + t12),
// and its essential matrix is E12 = [t12]x R12 with f1ᵀ E12 f2 = 0. Ours: X_2 = R_2_1 X_1 + t_2_1,
// E_2_1 = [t_2_1]x R_2_1 with f2ᵀ E_2_1 f1 = 0. Substituting t12 = -R_2_1ᵀ t_2_1 gives E12 = E_2_1ᵀ.
opengv::transformation_t toOpenGv(const Eigen::Matrix3d& R_2_1, const Eigen::Vector3d& t_2_1) {
  opengv::transformation_t T;
  T.leftCols<3>() = R_2_1.transpose();
  T.col(3) = -R_2_1.transpose() * t_2_1;
  return T;
}
void fromOpenGv(const opengv::transformation_t& T, Eigen::Matrix3d* R_2_1, Eigen::Vector3d* t_2_1) {
  *R_2_1 = T.leftCols<3>().transpose();
  *t_2_1 = -*R_2_1 * T.col(3);
}

// One (R, t) of an essential matrix (unit t). Which of the four is irrelevant to the Sampson
// distance; cheirality picks among them after the refit.
bool decomposeEssential(const Eigen::Matrix3d& E_2_1, Eigen::Matrix3d* R_2_1, Eigen::Vector3d* t_2_1) {
  if (!E_2_1.allFinite() || !(E_2_1.norm() > 0)) return false;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(E_2_1, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d W;
  W << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  // [u3]x U W Vᵀ = ∓U diag(1, 1, 0) Vᵀ: the nearest essential matrix, up to sign.
  *R_2_1 = svd.matrixU() * W * svd.matrixV().transpose();
  if (R_2_1->determinant() < 0) *R_2_1 = -*R_2_1;
  *t_2_1 = svd.matrixU().col(2);
  return R_2_1->allFinite() && t_2_1->allFinite();
}

// OpenGV's central relative-pose sample-consensus problem with three things replaced:
//  - sampling: seeded SplitMix64 instead of OpenGV's time-seeded std::mt19937 (whose std::bind copy
//    of the engine also ignores any later reseed of rng_alg_), so runs are reproducible;
//  - the distance: the Sampson angular error (RelativePoseOptions::threshold_rad) instead of OpenGV's
//    1 - cos of the reprojection angles after midpoint triangulation. OpenGV's triangulate2 inverts
//    a 2x2 matrix that is singular at zero parallax (NaN: every point rejected) and, with a baseline
//    near the noise level, puts half the true inliers behind a camera (distance ~ 2: rejected). The
//    front end runs on such baselines every frame; the epipolar distance needs no depth;
//  - the choice among the minimal solver's solutions: by their Sampson distances on the whole sample,
//    i.e. on the point(s) beyond the solver's (OpenGV: by the triangulation score above, on 3 extra
//    points); complex solutions of Stewenius' solver are dropped (OpenGV keeps their real parts).
// The model stays in OpenGV's convention ([R12 | t12], see toOpenGv).
class SeededRelativePoseProblem final : public CentralRelativePoseSacProblem {
 public:
  SeededRelativePoseProblem(adapter_t& adapter, algorithm_t algorithm, const std::vector<Eigen::Vector3d>& f1,
                            const std::vector<Eigen::Vector3d>& f2, std::uint64_t seed)
      : CentralRelativePoseSacProblem(adapter, algorithm, /*randomSeed=*/false),
        f1_(f1),
        f2_(f2),
        rng_(seed) {}

  // Five-point: 5 for the solver + 1 to choose among its solutions (a wrong solution misses the
  // sixth point's epipolar plane; if the sixth is an outlier the sample is lost anyway). Eight-point:
  // its unique linear solution.
  int getSampleSize() const override { return _algorithm == EIGHTPT ? 8 : 6; }

  void getSamples(int& /*iterations*/, std::vector<int>& samples) override {
    internal::drawSample(rng_, getSampleSize(), &shuffled_indices_, &samples);
  }

  bool computeModelCoefficients(const std::vector<int>& indices, model_t& out_model) const override {
    const std::size_t solver_points = _algorithm == EIGHTPT ? 8 : 5;
    const std::vector<int> solver_indices(indices.begin(), indices.begin() + std::ptrdiff_t(solver_points));
    std::vector<Eigen::Matrix3d> E12s;
    switch (_algorithm) {
      case STEWENIUS:
        for (const opengv::complexEssential_t& E :
             opengv::relative_pose::fivept_stewenius(_adapter, solver_indices)) {
          if (E.imag().cwiseAbs().maxCoeff() > 1e-3 * E.real().cwiseAbs().maxCoeff()) continue;
          E12s.push_back(E.real());
        }
        break;
      case NISTER:
        for (const opengv::essential_t& E : opengv::relative_pose::fivept_nister(_adapter, solver_indices))
          E12s.push_back(E);
        break;
      case EIGHTPT:
        E12s.push_back(opengv::relative_pose::eightpt(_adapter, solver_indices));
        break;
      default:
        return false;
    }
    // Score every solution on the whole sample with the Sampson distance of its E (scaled to
    // |E|_F = sqrt(2), as [t]x R with |t| = 1), and decompose only the winner.
    double best_score = std::numeric_limits<double>::infinity();
    const Eigen::Matrix3d* best = nullptr;
    for (const Eigen::Matrix3d& E12 : E12s) {
      const double norm = E12.norm();
      if (!E12.allFinite() || !(norm > 0)) continue;
      const Eigen::Matrix3d E_2_1 = (std::sqrt(2.0) / norm) * E12.transpose();
      double score = 0;
      for (int i : indices) {
        const double d = internal::sampsonErrorRad(E_2_1, f1_[std::size_t(i)], f2_[std::size_t(i)]);
        score += std::min(d, 1.0) * std::min(d, 1.0);  // capped: an inf must not hide a finite rival
      }
      if (score < best_score) {
        best_score = score;
        best = &E12;
      }
    }
    Eigen::Matrix3d R_2_1;
    Eigen::Vector3d t_2_1;
    if (!best || !decomposeEssential(best->transpose(), &R_2_1, &t_2_1)) return false;
    out_model = toOpenGv(R_2_1, t_2_1);
    return true;
  }

  void getSelectedDistancesToModel(const model_t& model, const std::vector<int>& indices,
                                   std::vector<double>& scores) const override {
    Eigen::Matrix3d R_2_1;
    Eigen::Vector3d t_2_1;
    fromOpenGv(model, &R_2_1, &t_2_1);
    const Eigen::Matrix3d E_2_1 = internal::skew(t_2_1.normalized()) * R_2_1;
    for (int i : indices)
      scores.push_back(internal::sampsonErrorRad(E_2_1, f1_[std::size_t(i)], f2_[std::size_t(i)]));
  }

 private:
  const std::vector<Eigen::Vector3d>& f1_;
  const std::vector<Eigen::Vector3d>& f2_;
  SplitMix64 rng_;
};

struct RelativeState {
  Eigen::Matrix3d R_2_1;
  Eigen::Vector3d t_2_1;
};

// Levenberg-Marquardt on SO(3) x S² minimizing 0.5 Σ r² (signed Sampson residuals) over `inliers`.
// Step tolerance 1e-10 rad: the next Gauss-Newton error would be ~1e-20, far below anything noise
// leaves; at most 10 iterations (noisy data with a real baseline converges in 3-4).
RelativeState refine(const std::vector<Eigen::Vector3d>& f1, const std::vector<Eigen::Vector3d>& f2,
                     const std::vector<int>& inliers, RelativeState x) {
  auto linearize = [&](const RelativeState& s, Eigen::Matrix<double, 5, 5>* H,
                       Eigen::Matrix<double, 5, 1>* g) {
    H->setZero();
    g->setZero();
    double c = 0;
    const Eigen::Matrix<double, 2, 3> B_t = tangentBasis(s.t_2_1);
    Eigen::Matrix<double, 1, 5> J;
    for (int i : inliers) {
      const double r =
          internal::sampsonResidual(s.R_2_1, s.t_2_1, f1[std::size_t(i)], f2[std::size_t(i)], &J, &B_t);
      H->noalias() += J.transpose() * J;
      *g += J.transpose() * r;
      c += 0.5 * r * r;
    }
    return c;
  };
  auto retract = [](RelativeState s, const Eigen::Matrix<double, 5, 1>& delta) {
    internal::retractRelative(delta, &s.R_2_1, &s.t_2_1);
    return s;
  };
  return internal::levenbergMarquardt<5>(x, int(inliers.size()), 10, 1e-10, 0.1, linearize, retract);
}

// The inliers of a pose and its MSAC score Σ min(d², threshold²) over all correspondences (lower
// is better): the yardstick for whether a refit improved the pose. (The raw inlier count is not: a
// minimal-sample model often admits a few more borderline points than the least-squares fit of its
// own inliers, while being far worse on all the others.)
struct Classification {
  std::vector<int> inliers;
  double score = 0;
};
Classification classify(const std::vector<Eigen::Vector3d>& f1, const std::vector<Eigen::Vector3d>& f2,
                        const RelativeState& s, double threshold_rad) {
  const Eigen::Matrix3d E_2_1 = internal::skew(s.t_2_1) * s.R_2_1;
  Classification c;
  c.inliers.reserve(f1.size());
  for (std::size_t i = 0; i < f1.size(); ++i) {
    const double d = internal::sampsonErrorRad(E_2_1, f1[i], f2[i]);
    if (d < threshold_rad) {
      c.inliers.push_back(int(i));
      c.score += d * d;
    } else {
      c.score += threshold_rad * threshold_rad;
    }
  }
  return c;
}

// Cheirality of one inlier for (R, t) and (R, -t) at once. The midpoint of the two rays — ray 1:
// l1 f1 from the origin of frame 1; ray 2: c2 + l2 g with c2 = -Rᵀ t (camera 2's centre in frame 1)
// and g = Rᵀ f2 — from the normal equations of min |l1 f1 - c2 - l2 g|²: det·l1 = f1·c2 - m g·c2,
// det·l2 = m f1·c2 - g·c2, m = f1·g, det = 1 - m² >= 0. Working with det·X (same signs, no division)
// keeps parallel rays finite: they give X = 0 and count as in front of neither. det·X is linear in
// t, so flipping t flips X and both dot products: (R, -t) has the point in front iff both are < 0.
struct FrontCounts {
  int plus_t = 0, minus_t = 0;
};
void countInFront(const Eigen::Matrix3d& R_2_1, const Eigen::Vector3d& t_2_1, const Eigen::Vector3d& f1,
                  const Eigen::Vector3d& f2, FrontCounts* counts) {
  const Eigen::Vector3d g = R_2_1.transpose() * f2;
  const Eigen::Vector3d c2 = -(R_2_1.transpose() * t_2_1);
  const double m = f1.dot(g);
  const double det = std::max(0.0, 1.0 - m * m);
  const double f1c2 = f1.dot(c2), gc2 = g.dot(c2);
  const Eigen::Vector3d detX_1 = 0.5 * ((f1c2 - m * gc2) * f1 + det * c2 + (m * f1c2 - gc2) * g);
  const double depth1 = f1.dot(detX_1);                        // f1 · X_1
  const double depth2 = f2.dot(R_2_1 * detX_1 + det * t_2_1);  // f2 · (R X_1 + t)
  counts->plus_t += depth1 > 0 && depth2 > 0;
  counts->minus_t += depth1 < 0 && depth2 < 0;
}

[[noreturn]] void badOption(const char* field, double value, const char* expected) {
  std::ostringstream msg;
  msg << "RelativePoseOptions::" << field << " = " << value << ": expected " << expected;
  throw std::invalid_argument(msg.str());
}

}  // namespace

void RelativePoseOptions::validate() const {
  if (solver != Solver::kStewenius && solver != Solver::kNister && solver != Solver::kEightPoint)
    badOption("solver", double(static_cast<int>(solver)), "kStewenius, kNister or kEightPoint");
  if (!(threshold_rad > 0 && threshold_rad <= M_PI / 2))
    badOption("threshold_rad", threshold_rad, "an angle in (0, pi/2] radians");
  if (!(probability > 0 && probability < 1)) badOption("probability", probability, "a probability in (0, 1)");
  if (max_iterations < 1) badOption("max_iterations", max_iterations, "at least 1");
}

double epipolarErrorRad(const Eigen::Matrix3d& R_2_1, const Eigen::Vector3d& t_2_1, const Eigen::Vector3d& f1,
                        const Eigen::Vector3d& f2) {
  return internal::sampsonErrorRad(internal::skew(t_2_1) * R_2_1, f1, f2);
}

RelativePose estimateRelativePose(const std::vector<Eigen::Vector3d>& f1,
                                  const std::vector<Eigen::Vector3d>& f2,
                                  const RelativePoseOptions& options) {
  options.validate();
  if (f1.size() != f2.size()) {
    std::ostringstream msg;
    msg << "estimateRelativePose: f1 and f2 must have the same size (f1: " << f1.size()
        << ", f2: " << f2.size() << " bearings)";
    throw std::invalid_argument(msg.str());
  }
  internal::requireUnitBearings("estimateRelativePose", "f1", f1);
  internal::requireUnitBearings("estimateRelativePose", "f2", f2);

  RelativePose out;
  out.inliers.assign(f1.size(), 0);
  const int sample_size = options.solver == RelativePoseOptions::Solver::kEightPoint ? 8 : 6;
  if (int(f1.size()) < sample_size) return out;

  // OpenGV's adapter holds references to its own (aligned-allocator) vector type: copy once.
  const opengv::bearingVectors_t b1(f1.begin(), f1.end()), b2(f2.begin(), f2.end());
  opengv::relative_pose::CentralRelativeAdapter adapter(b1, b2);
  const auto algorithm =
      options.solver == RelativePoseOptions::Solver::kStewenius ? CentralRelativePoseSacProblem::STEWENIUS
      : options.solver == RelativePoseOptions::Solver::kNister  ? CentralRelativePoseSacProblem::NISTER
                                                                : CentralRelativePoseSacProblem::EIGHTPT;
  opengv::sac::Ransac<SeededRelativePoseProblem> ransac(options.max_iterations, options.threshold_rad,
                                                        options.probability);
  ransac.sac_model_ = std::make_shared<SeededRelativePoseProblem>(adapter, algorithm, f1, f2, options.seed);
  const bool found = ransac.computeModel(0);
  out.iterations = ransac.iterations_;
  if (!found || int(ransac.inliers_.size()) < sample_size) return out;

  // Refit on all inliers, re-classify, repeat until the set is stable (at most 3 rounds). A refit
  // that raises the MSAC score is not taken.
  RelativeState state;
  fromOpenGv(ransac.model_coefficients_, &state.R_2_1, &state.t_2_1);
  state.t_2_1.normalize();
  Classification current = classify(f1, f2, state, options.threshold_rad);
  for (int round = 0; round < 3; ++round) {
    const RelativeState refined = refine(f1, f2, current.inliers, state);
    Classification next = classify(f1, f2, refined, options.threshold_rad);
    if (next.score > current.score) break;
    state = refined;
    const bool same = next.inliers == current.inliers;
    current = std::move(next);
    if (same) break;
  }
  const std::vector<int>& inliers = current.inliers;
  if (int(inliers.size()) < sample_size) return out;

  // Cheirality among the four decompositions of E = [t]x R: (R, ±t) and the twisted pair
  // (R_t(pi) R, ±t) with R_t(pi) = 2 t tᵀ - I, counted on the inliers only.
  const Eigen::Matrix3d R_twisted =
      (2.0 * state.t_2_1 * state.t_2_1.transpose() - Eigen::Matrix3d::Identity()) * state.R_2_1;
  const std::array<RelativeState, 4> candidates{{{state.R_2_1, state.t_2_1},
                                                 {state.R_2_1, -state.t_2_1},
                                                 {R_twisted, state.t_2_1},
                                                 {R_twisted, -state.t_2_1}}};
  int best = -1, best_count = -1;
  double best_agreement = -std::numeric_limits<double>::infinity();
  for (int r = 0; r < 2; ++r) {
    const Eigen::Matrix3d& R = candidates[std::size_t(2 * r)].R_2_1;
    FrontCounts counts;
    double agreement = 0;  // Σ f2·(R f1): the cheirality of points at infinity, for ties
    for (int i : inliers) {
      countInFront(R, state.t_2_1, f1[std::size_t(i)], f2[std::size_t(i)], &counts);
      agreement += f2[std::size_t(i)].dot(R * f1[std::size_t(i)]);
    }
    for (int sign = 0; sign < 2; ++sign) {
      const int count = sign == 0 ? counts.plus_t : counts.minus_t;
      if (count > best_count || (count == best_count && agreement > best_agreement)) {
        best = 2 * r + sign;
        best_count = count;
        best_agreement = agreement;
      }
    }
  }

  out.ok = true;
  out.R_2_1 = candidates[std::size_t(best)].R_2_1;
  out.t_2_1 = candidates[std::size_t(best)].t_2_1;
  out.num_in_front = best_count;
  out.num_inliers = int(inliers.size());
  for (int i : inliers) out.inliers[std::size_t(i)] = 1;
  return out;
}

}  // namespace palsim::vio
