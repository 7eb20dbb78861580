#include "trajectories/spline.h"

#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <utility>

namespace palsim::trajectories {

namespace {

template <int N>
std::string splineName() {
  return "UniformSplineSE3<" + std::to_string(N) + ">";
}

}  // namespace

template <int N>
UniformSplineSE3<N>::UniformSplineSE3(std::int64_t t0_ns, std::int64_t dt_ns,
                                      std::vector<Eigen::Quaterniond> q_knots,
                                      std::vector<Eigen::Vector3d> p_knots)
    : t0_ns_(t0_ns), dt_ns_(dt_ns), q_knots_(std::move(q_knots)), p_knots_(std::move(p_knots)) {
  const std::string name = splineName<N>();
  if (dt_ns_ <= 0) {
    throw TrajectoryError(name + ": knot spacing must be > 0 ns, got " + std::to_string(dt_ns_));
  }
  if (q_knots_.size() != p_knots_.size()) {
    throw TrajectoryError(name + ": " + std::to_string(q_knots_.size()) + " rotation knots but " +
                          std::to_string(p_knots_.size()) + " position knots");
  }
  if (q_knots_.size() < static_cast<std::size_t>(N)) {
    throw TrajectoryError(name + ": needs at least " + std::to_string(N) + " knots, got " +
                          std::to_string(q_knots_.size()));
  }
  for (std::size_t i = 0; i < q_knots_.size(); ++i) {
    const double norm = q_knots_[i].norm();
    if (!q_knots_[i].coeffs().allFinite() || !(std::abs(norm - 1.0) <= 1e-3)) {
      std::ostringstream s;
      s << name << ": rotation knot " << i << " is not a unit quaternion (|q| = " << norm << ")";
      throw TrajectoryError(s.str());
    }
    q_knots_[i].normalize();
    if (!p_knots_[i].allFinite()) {
      throw TrajectoryError(name + ": position knot " + std::to_string(i) + " is not finite");
    }
  }
  const auto segments = static_cast<std::int64_t>(q_knots_.size()) - N + 1;
  std::int64_t span = 0;
  if (__builtin_mul_overflow(segments, dt_ns_, &span) || __builtin_add_overflow(t0_ns_, span, &end_ns_)) {
    throw TrajectoryError(name + ": end time t0 + " + std::to_string(segments) + " * " +
                          std::to_string(dt_ns_) + " ns does not fit in int64");
  }
  d_.assign(q_knots_.size(), Eigen::Vector3d::Zero());
  for (std::size_t i = 1; i < q_knots_.size(); ++i) {
    d_[i] = so3::logMap(Eigen::Quaterniond(q_knots_[i - 1].conjugate() * q_knots_[i]));
  }
}

template <int N>
void UniformSplineSE3<N>::checkContains(std::int64_t t_ns) const {
  if (!contains(t_ns)) {
    throw TrajectoryError(splineName<N>() + ": t = " + std::to_string(t_ns) +
                          " ns is outside the valid range [" + std::to_string(t0_ns_) + ", " +
                          std::to_string(end_ns_) + "] ns");
  }
}

template <int N>
void UniformSplineSE3<N>::locate(std::int64_t t_ns, std::size_t* segment, double* u) const {
  const std::int64_t offset = t_ns - t0_ns_;  // in [0, S dt]: no overflow once contains(t)
  std::int64_t s = offset / dt_ns_;
  std::int64_t remainder = offset % dt_ns_;
  if (s == static_cast<std::int64_t>(numSegments())) {  // t == endNs(): last segment at u = 1
    s -= 1;
    remainder = dt_ns_;
  }
  *segment = static_cast<std::size_t>(s);
  *u = static_cast<double>(remainder) / static_cast<double>(dt_ns_);
}

template <int N>
Eigen::Quaterniond UniformSplineSE3<N>::rotationAt(std::size_t segment, double u) const {
  const Eigen::Matrix<double, N, 1> lambda = UniformBSplineBasis<N>::cumulativeWeights(u, 0, 1.0);
  Eigen::Quaterniond q = q_knots_[segment];
  for (int j = 1; j < N; ++j) q = q * so3::expMap(Eigen::Vector3d(lambda[j] * d_[segment + j]));
  return q.normalized();
}

template <int N>
Eigen::Vector3d UniformSplineSE3<N>::positionAt(std::size_t segment, double u) const {
  const Eigen::Matrix<double, N, 1> w = UniformBSplineBasis<N>::weights(u, 0, 1.0);
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (int j = 0; j < N; ++j) p += w[j] * p_knots_[segment + j];
  return p;
}

template <int N>
Eigen::Isometry3d UniformSplineSE3<N>::pose(std::int64_t t_ns) const {
  return timedPose(t_ns).T_world_body();
}

template <int N>
TimedPose UniformSplineSE3<N>::timedPose(std::int64_t t_ns) const {
  checkContains(t_ns);
  std::size_t segment = 0;
  double u = 0.0;
  locate(t_ns, &segment, &u);
  TimedPose out;
  out.t_ns = t_ns;
  out.q_world_body = rotationAt(segment, u);
  out.p_world_body = positionAt(segment, u);
  return out;
}

template <int N>
KinematicState UniformSplineSE3<N>::state(std::int64_t t_ns) const {
  checkContains(t_ns);
  std::size_t segment = 0;
  double u = 0.0;
  locate(t_ns, &segment, &u);
  KinematicState out = evaluateSegment(segment, u);
  out.t_ns = t_ns;
  return out;
}

template <int N>
KinematicState UniformSplineSE3<N>::evaluateSegment(std::size_t segment, double u) const {
  if (segment >= numSegments() || !(u >= 0.0 && u <= 1.0)) {
    std::ostringstream s;
    s << splineName<N>() << "::evaluateSegment: segment " << segment << " (of " << numSegments()
      << "), u = " << u << " is outside [0, 1] or the spline";
    throw TrajectoryError(s.str());
  }
  using Basis = UniformBSplineBasis<N>;
  const double dt_s = static_cast<double>(dt_ns_) * 1e-9;
  KinematicState out;
  out.t_ns = t0_ns_ + static_cast<std::int64_t>(segment) * dt_ns_ +
             static_cast<std::int64_t>(std::llround(u * static_cast<double>(dt_ns_)));

  // Position and its derivatives: the same knots with the differentiated weights.
  const Eigen::Matrix<double, N, 1> w0 = Basis::weights(u, 0, dt_s);
  const Eigen::Matrix<double, N, 1> w1 = Basis::weights(u, 1, dt_s);
  const Eigen::Matrix<double, N, 1> w2 = Basis::weights(u, 2, dt_s);
  out.p_world_body.setZero();
  out.v_world.setZero();
  out.a_world.setZero();
  for (int j = 0; j < N; ++j) {
    const Eigen::Vector3d& p = p_knots_[segment + j];
    out.p_world_body += w0[j] * p;
    out.v_world += w1[j] * p;
    out.a_world += w2[j] * p;
  }

  // Rotation: R_j = R_{j-1} A_j with A_j = Exp(lambda_j d_j). With the body rate of the partial
  // product omega_j (R_j^T dR_j/dt = [omega_j]x) and dA_j/dt = A_j [dlambda_j d_j]x:
  //   omega_j = A_j^T omega_{j-1} + dlambda_j d_j
  //   alpha_j = A_j^T alpha_{j-1} + ddlambda_j d_j + (A_j^T omega_{j-1}) x (dlambda_j d_j)
  // (differentiate the first line; d(A_j^T)/dt = -[dlambda_j d_j]x A_j^T).
  const Eigen::Matrix<double, N, 1> lambda = Basis::cumulativeWeights(u, 0, dt_s);
  const Eigen::Matrix<double, N, 1> dlambda = Basis::cumulativeWeights(u, 1, dt_s);
  const Eigen::Matrix<double, N, 1> ddlambda = Basis::cumulativeWeights(u, 2, dt_s);
  Eigen::Quaterniond q = q_knots_[segment];
  Eigen::Vector3d omega = Eigen::Vector3d::Zero();
  Eigen::Vector3d alpha = Eigen::Vector3d::Zero();
  for (int j = 1; j < N; ++j) {
    const Eigen::Vector3d& d = d_[segment + j];
    const Eigen::Quaterniond A = so3::expMap(Eigen::Vector3d(lambda[j] * d));
    q = q * A;
    const Eigen::Quaterniond A_inv = A.conjugate();
    const Eigen::Vector3d omega_rotated = A_inv * omega;
    const Eigen::Vector3d rate = dlambda[j] * d;
    alpha = A_inv * alpha + ddlambda[j] * d + omega_rotated.cross(rate);
    omega = omega_rotated + rate;
  }
  out.q_world_body = q.normalized();
  out.omega_body = omega;
  out.alpha_body = alpha;
  return out;
}

KnotGrid knotGridCovering(std::int64_t t_begin_ns, std::int64_t t_end_ns, std::int64_t max_spacing_ns) {
  std::int64_t span = 0;
  if (max_spacing_ns <= 0 || t_end_ns <= t_begin_ns || __builtin_sub_overflow(t_end_ns, t_begin_ns, &span)) {
    throw TrajectoryError("knotGridCovering: needs t_end > t_begin and a spacing > 0, got [" +
                          std::to_string(t_begin_ns) + ", " + std::to_string(t_end_ns) + "] ns, spacing " +
                          std::to_string(max_spacing_ns) + " ns");
  }
  KnotGrid grid;
  grid.t0_ns = t_begin_ns;
  grid.num_segments = span / max_spacing_ns + (span % max_spacing_ns != 0 ? 1 : 0);
  grid.spacing_ns = span / grid.num_segments + (span % grid.num_segments != 0 ? 1 : 0);
  return grid;
}

template class UniformSplineSE3<4>;
template class UniformSplineSE3<5>;
template class UniformSplineSE3<6>;

}  // namespace palsim::trajectories
