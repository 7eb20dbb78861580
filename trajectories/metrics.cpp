// Clock shift, association, alignment, ATE and RPE (metrics.h).
#include "trajectories/metrics.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace palsim::trajectories {

namespace {

void requireIncreasing(const PoseList& poses, const char* which) {
  for (std::size_t i = 1; i < poses.size(); ++i) {
    if (poses[i].t_ns <= poses[i - 1].t_ns) {
      throw TrajectoryError(std::string(which) + " trajectory: pose " + std::to_string(i) + " (t = " +
                            std::to_string(poses[i].t_ns) + " ns) does not come after the previous one");
    }
  }
}

/// Angle of a rotation [rad] in [0, pi], robust near 0 and pi.
double rotationAngle(const Eigen::Matrix3d& R) {
  const Eigen::Quaterniond q(R);
  return 2.0 * std::atan2(q.vec().norm(), std::abs(q.w()));
}

/// Closed-form yaw + translation: with centred points g_k, e_k, the yaw theta maximising
/// sum g_k . Rz(theta) e_k = cos(theta) A + sin(theta) B, A = sum(gx ex + gy ey),
/// B = sum(gy ex - gx ey), is atan2(B, A); z does not enter the rotation.
SimilarityTransform alignPosYaw(const Eigen::Matrix3Xd& p_gt, const Eigen::Matrix3Xd& p_est) {
  const Eigen::Vector3d mu_gt = p_gt.rowwise().mean();
  const Eigen::Vector3d mu_est = p_est.rowwise().mean();
  double a = 0, b = 0;
  for (Eigen::Index k = 0; k < p_gt.cols(); ++k) {
    const Eigen::Vector3d g = p_gt.col(k) - mu_gt;
    const Eigen::Vector3d e = p_est.col(k) - mu_est;
    a += g.x() * e.x() + g.y() * e.y();
    b += g.y() * e.x() - g.x() * e.y();
  }
  // a = b = 0 (no xy extent): any yaw is optimal, keep 0.
  const double yaw = (a == 0.0 && b == 0.0) ? 0.0 : std::atan2(b, a);
  SimilarityTransform S;
  S.R_gt_est = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  S.t_gt_est = mu_gt - S.R_gt_est * mu_est;
  return S;
}

/// Umeyama (1991): Sigma = 1/n sum g_k e_k^T = U D V^T, W = diag(1, 1, det(U) det(V)),
/// R = U W V^T, s = tr(D W) / sigma_e^2, t = mu_g - s R mu_e.
SimilarityTransform alignUmeyama(const Eigen::Matrix3Xd& p_gt, const Eigen::Matrix3Xd& p_est,
                                 bool with_scale) {
  const double n = static_cast<double>(p_gt.cols());
  const Eigen::Vector3d mu_gt = p_gt.rowwise().mean();
  const Eigen::Vector3d mu_est = p_est.rowwise().mean();
  const Eigen::Matrix3Xd g = p_gt.colwise() - mu_gt;
  const Eigen::Matrix3Xd e = p_est.colwise() - mu_est;
  const Eigen::Matrix3d sigma = g * e.transpose() / n;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(sigma, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d w = Eigen::Vector3d::Ones();
  if (svd.matrixU().determinant() * svd.matrixV().determinant() < 0) w.z() = -1;
  SimilarityTransform S;
  S.R_gt_est = svd.matrixU() * w.asDiagonal() * svd.matrixV().transpose();
  if (with_scale) {
    const double var_est = e.squaredNorm() / n;
    if (!(var_est > 0))
      throw TrajectoryError("sim3 alignment: the estimate's positions all coincide, no scale");
    S.scale = svd.singularValues().dot(w) / var_est;
  }
  S.t_gt_est = mu_gt - S.scale * (S.R_gt_est * mu_est);
  return S;
}

/// RPE at nominal length d = fraction * total_length_m over matched pose lists of equal size,
/// cum[k] = matched gt path distance to k. The pair errors are appended to *pooled_trans / *pooled_rot too.
RpeLength rpeAtLength(const PoseList& gt, const PoseList& est, const std::vector<double>& cum,
                      double fraction, double total_length_m, double tolerance,
                      std::vector<double>* pooled_trans, std::vector<double>* pooled_rot) {
  RpeLength out;
  out.fraction = fraction;
  out.length_m = fraction * total_length_m;
  const double d = out.length_m;
  std::vector<double> trans, rot;
  if (d > 0) {
    for (std::size_t i = 0; i + 1 < cum.size(); ++i) {
      const double target = cum[i] + d;
      // First k with cum[k] >= target; the closest is k or k - 1 (both > i).
      const auto it = std::lower_bound(cum.begin() + static_cast<std::ptrdiff_t>(i) + 1, cum.end(), target);
      std::size_t j = static_cast<std::size_t>(it - cum.begin());
      if (j == cum.size() || (j > i + 1 && target - cum[j - 1] <= cum[j] - target)) --j;
      const double d_ij = cum[j] - cum[i];
      if (!(std::abs(d_ij - d) <= tolerance * d)) continue;
      const Eigen::Isometry3d A = gt[i].T_world_body().inverse() * gt[j].T_world_body();
      const Eigen::Isometry3d B = est[i].T_world_body().inverse() * est[j].T_world_body();
      // E = A^-1 B: R_E = R_A^T R_B, t_E = R_A^T (t_B - t_A) (exactly 0 when A == B).
      const Eigen::Matrix3d R_E = A.linear().transpose() * B.linear();
      const Eigen::Vector3d t_E = A.linear().transpose() * (B.translation() - A.translation());
      trans.push_back(t_E.norm() / d_ij * 100.0);
      rot.push_back(rotationAngle(R_E) * 180.0 / std::numbers::pi / d_ij);
    }
  }
  pooled_trans->insert(pooled_trans->end(), trans.begin(), trans.end());
  pooled_rot->insert(pooled_rot->end(), rot.begin(), rot.end());
  out.trans_pct = errorStats(trans);
  out.rot_deg_per_m = errorStats(rot);
  out.trans_pct_pairs = std::move(trans);
  out.rot_deg_per_m_pairs = std::move(rot);
  return out;
}

}  // namespace

std::string alignmentName(Alignment align) {
  switch (align) {
    case Alignment::kNone:
      return "none";
    case Alignment::kPosYaw:
      return "posyaw";
    case Alignment::kSE3:
      return "se3";
    case Alignment::kSim3:
      return "sim3";
  }
  return "?";
}

std::optional<Alignment> parseAlignment(const std::string& name) {
  for (const Alignment a : {Alignment::kNone, Alignment::kPosYaw, Alignment::kSE3, Alignment::kSim3})
    if (name == alignmentName(a)) return a;
  return std::nullopt;
}

void EvalOptions::validate() const {
  if (max_dt_ns < 0)
    throw std::invalid_argument("max_dt_ns: expected >= 0, got " + std::to_string(max_dt_ns));
  if (rpe_fractions.empty()) throw std::invalid_argument("rpe_fractions: expected at least one fraction");
  for (const double f : rpe_fractions) {
    if (!(f > 0 && f <= 1)) {
      throw std::invalid_argument("rpe_fractions: expected each in (0, 1], got " + std::to_string(f));
    }
  }
  if (!(rpe_tolerance > 0 && rpe_tolerance < 1)) {
    throw std::invalid_argument("rpe_tolerance: expected in (0, 1), got " + std::to_string(rpe_tolerance));
  }
  constexpr std::int64_t kMaxOffsetNs = 1'000'000'000'000'000;
  if (est_time_offset_ns > kMaxOffsetNs || est_time_offset_ns < -kMaxOffsetNs) {
    throw std::invalid_argument("est_time_offset_ns: expected |offset| <= 1e15 ns, got " +
                                std::to_string(est_time_offset_ns));
  }
}

TimedPose SimilarityTransform::apply(const TimedPose& pose_est) const {
  TimedPose out;
  out.t_ns = pose_est.t_ns;
  out.p_world_body = apply(pose_est.p_world_body);
  // A quaternion product (not via matrices): the identity leaves q bit-exact.
  out.q_world_body = Eigen::Quaterniond(R_gt_est) * pose_est.q_world_body;
  return out;
}

std::vector<PosePair> associate(const PoseList& gt, const PoseList& est, std::int64_t max_dt_ns) {
  requireIncreasing(gt, "ground-truth");
  requireIncreasing(est, "estimated");
  std::vector<PosePair> pairs;
  std::size_t g = 0;  // first gt pose with t >= the current estimate's t
  for (std::size_t k = 0; k < est.size(); ++k) {
    const std::int64_t t = est[k].t_ns;
    while (g < gt.size() && gt[g].t_ns < t) ++g;
    std::size_t best = gt.size();
    std::int64_t best_dt = std::numeric_limits<std::int64_t>::max();
    if (g > 0) {
      best = g - 1;
      best_dt = t - gt[g - 1].t_ns;
    }
    if (g < gt.size() && gt[g].t_ns - t < best_dt) {
      best = g;
      best_dt = gt[g].t_ns - t;
    }
    if (best < gt.size() && best_dt <= max_dt_ns) pairs.push_back({best, k});
  }
  return pairs;
}

SimilarityTransform alignPositions(const Eigen::Matrix3Xd& p_gt, const Eigen::Matrix3Xd& p_est,
                                   Alignment align) {
  if (p_gt.cols() != p_est.cols()) {
    throw TrajectoryError("alignment: " + std::to_string(p_gt.cols()) + " ground-truth positions but " +
                          std::to_string(p_est.cols()) + " estimated ones");
  }
  const Eigen::Index n = p_gt.cols();
  const Eigen::Index needed = align == Alignment::kNone ? 0 : align == Alignment::kPosYaw ? 2 : 3;
  if (n < needed) {
    throw TrajectoryError(alignmentName(align) + " alignment: expected at least " + std::to_string(needed) +
                          " matched positions, got " + std::to_string(n));
  }
  switch (align) {
    case Alignment::kNone:
      return {};
    case Alignment::kPosYaw:
      return alignPosYaw(p_gt, p_est);
    case Alignment::kSE3:
      return alignUmeyama(p_gt, p_est, false);
    case Alignment::kSim3:
      return alignUmeyama(p_gt, p_est, true);
  }
  return {};
}

ErrorStats errorStats(std::vector<double> errors) {
  ErrorStats s;
  s.count = errors.size();
  if (errors.empty()) return s;
  std::sort(errors.begin(), errors.end());
  double sum = 0, sum_sq = 0;
  for (const double e : errors) {
    sum += e;
    sum_sq += e * e;
  }
  const double n = static_cast<double>(errors.size());
  s.mean = sum / n;
  s.rmse = std::sqrt(sum_sq / n);
  s.min = errors.front();
  s.max = errors.back();
  const std::size_t mid = errors.size() / 2;
  s.median = errors.size() % 2 == 1 ? errors[mid] : 0.5 * (errors[mid - 1] + errors[mid]);
  return s;
}

double pathLength(const PoseList& poses) {
  double length = 0;
  for (std::size_t k = 1; k < poses.size(); ++k)
    length += (poses[k].p_world_body - poses[k - 1].p_world_body).norm();
  return length;
}

EvalResult evaluate(const PoseList& gt, const PoseList& est_in, const EvalOptions& options) {
  options.validate();
  EvalResult r;
  r.align = options.align;
  r.est_time_offset_ns = options.est_time_offset_ns;
  // Step 0: the estimate on the ground truth's clock (a copy only when it moves).
  PoseList shifted;
  if (options.est_time_offset_ns != 0) {
    shifted = est_in;
    for (TimedPose& p : shifted) {
      const std::int64_t offset = options.est_time_offset_ns;
      if ((offset > 0 && p.t_ns > std::numeric_limits<std::int64_t>::max() - offset) ||
          (offset < 0 && p.t_ns < std::numeric_limits<std::int64_t>::min() - offset))
        throw TrajectoryError("estimated trajectory: stamp " + std::to_string(p.t_ns) + " ns shifted by " +
                              std::to_string(options.est_time_offset_ns) +
                              " ns leaves the int64 nanosecond range");
      p.t_ns += options.est_time_offset_ns;
    }
  }
  const PoseList& est = options.est_time_offset_ns != 0 ? shifted : est_in;
  r.matches = associate(gt, est, options.max_dt_ns);
  const std::size_t n = r.matches.size();
  if (n < 3) {
    char max_dt[32];
    std::snprintf(max_dt, sizeof max_dt, "%.9g", static_cast<double>(options.max_dt_ns) * 1e-9);
    throw TrajectoryError("only " + std::to_string(n) + " of " + std::to_string(est.size()) +
                          " estimated poses have a ground-truth pose within " + max_dt +
                          " s, expected at least 3 (do the two trajectories share a time base?)");
  }

  Eigen::Matrix3Xd p_gt(3, static_cast<Eigen::Index>(n)), p_est(3, static_cast<Eigen::Index>(n));
  r.gt_matched.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    r.gt_matched.push_back(gt[r.matches[k].gt_index]);
    p_gt.col(static_cast<Eigen::Index>(k)) = gt[r.matches[k].gt_index].p_world_body;
    p_est.col(static_cast<Eigen::Index>(k)) = est[r.matches[k].est_index].p_world_body;
  }
  r.S_gt_est = alignPositions(p_gt, p_est, options.align);

  r.est_aligned.reserve(n);
  r.ate_errors_m.reserve(n);
  for (std::size_t k = 0; k < n; ++k) {
    r.est_aligned.push_back(r.S_gt_est.apply(est[r.matches[k].est_index]));
    r.ate_errors_m.push_back((r.gt_matched[k].p_world_body - r.est_aligned[k].p_world_body).norm());
  }
  r.ate_m = errorStats(r.ate_errors_m);

  // Step 4: lengths from the whole ground truth, pairs along the matched part.
  std::vector<double> cum(n, 0.0);
  for (std::size_t k = 1; k < n; ++k)
    cum[k] = cum[k - 1] + (r.gt_matched[k].p_world_body - r.gt_matched[k - 1].p_world_body).norm();
  r.matched_gt_path_length_m = cum.back();
  r.gt_path_length_m = pathLength(gt);

  constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> pooled_t, pooled_r;
  double sum_t = 0, sum_r = 0;
  int lengths_with_pairs = 0;
  for (const double fraction : options.rpe_fractions) {
    r.rpe.push_back(rpeAtLength(r.gt_matched, r.est_aligned, cum, fraction, r.gt_path_length_m,
                                options.rpe_tolerance, &pooled_t, &pooled_r));
    if (r.rpe.back().trans_pct.count > 0) {
      sum_t += r.rpe.back().trans_pct.mean;
      sum_r += r.rpe.back().rot_deg_per_m.mean;
      ++lengths_with_pairs;
    }
  }
  r.rpe_pooled_trans_pct = errorStats(std::move(pooled_t));
  r.rpe_pooled_rot_deg_per_m = errorStats(std::move(pooled_r));
  const bool any_pair = r.rpe_pooled_trans_pct.count > 0;
  r.rpe_t_pct = any_pair ? r.rpe_pooled_trans_pct.mean : kNaN;
  r.rpe_r_deg_per_m = any_pair ? r.rpe_pooled_rot_deg_per_m.mean : kNaN;
  r.rpe_t_pct_length_mean = lengths_with_pairs > 0 ? sum_t / lengths_with_pairs : kNaN;
  r.rpe_r_deg_per_m_length_mean = lengths_with_pairs > 0 ? sum_r / lengths_with_pairs : kNaN;
  return r;
}

}  // namespace palsim::trajectories
