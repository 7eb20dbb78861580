#include "trajectories/fit.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace palsim::trajectories {

void FitOptions::validate() const {
  auto fail = [](const std::string& field, const std::string& expected, double value) {
    std::ostringstream s;
    s << "FitOptions." << field << " must be " << expected << ", got " << value;
    throw TrajectoryError(s.str());
  };
  if (!(knot_spacing_s >= 0.001 && knot_spacing_s <= 10.0)) {
    fail("knot_spacing_s", "in [0.001, 10] s", knot_spacing_s);
  }
  if (!(position_weight > 0.0 && std::isfinite(position_weight))) {
    fail("position_weight", "finite and > 0", position_weight);
  }
  if (!(rotation_weight > 0.0 && std::isfinite(rotation_weight))) {
    fail("rotation_weight", "finite and > 0", rotation_weight);
  }
  if (!(jerk_weight >= 0.0 && std::isfinite(jerk_weight))) {
    fail("jerk_weight", "finite and >= 0", jerk_weight);
  }
  if (!(angular_jerk_weight >= 0.0 && std::isfinite(angular_jerk_weight))) {
    fail("angular_jerk_weight", "finite and >= 0", angular_jerk_weight);
  }
  if (max_iterations < 1 || max_iterations > 10000) fail("max_iterations", "in [1, 10000]", max_iterations);
}

namespace {

// Input poses, checked, normalised, and with sign-consistent quaternions (q_i . q_{i-1} >= 0).
PoseList checkedPoses(const PoseList& poses) {
  if (poses.size() < 2) {
    throw TrajectoryError("fitTrajectory: needs at least 2 poses, got " + std::to_string(poses.size()));
  }
  PoseList out = poses;
  for (std::size_t i = 0; i < out.size(); ++i) {
    TimedPose& pose = out[i];
    const std::string name = "fitTrajectory: waypoint " + std::to_string(i);
    if (i > 0 && pose.t_ns <= out[i - 1].t_ns) {
      throw TrajectoryError(name + ": t = " + std::to_string(pose.t_ns) + " ns not after waypoint " +
                            std::to_string(i - 1) + " t = " + std::to_string(out[i - 1].t_ns) + " ns");
    }
    if (!pose.p_world_body.allFinite()) {
      std::ostringstream s;
      s << name << ": position (" << pose.p_world_body.transpose() << ") is not finite";
      throw TrajectoryError(s.str());
    }
    const double norm = pose.q_world_body.norm();
    if (!pose.q_world_body.coeffs().allFinite() || !(std::abs(norm - 1.0) <= kFitQuaternionNormTolerance)) {
      std::ostringstream s;
      s << name << ": quaternion (x y z w = " << pose.q_world_body.coeffs().transpose() << ") has norm "
        << norm << ", expected 1 +- " << kFitQuaternionNormTolerance;
      throw TrajectoryError(s.str());
    }
    pose.q_world_body.normalize();
    if (i > 0 && pose.q_world_body.dot(out[i - 1].q_world_body) < 0.0) pose.q_world_body.coeffs() *= -1.0;
  }
  return out;
}

// r = scale * (sum_k coefficient_k x_k - offset) over 3-vectors x_k: the position data residual
// (coefficients = B-spline weights) and the position smoothness residual (-1, 3, -3, 1). Linear, so the
// Jacobian blocks are scale * coefficient_k * I.
class LinearPositionCost final : public ceres::CostFunction {
 public:
  LinearPositionCost(std::vector<double> coefficients, const Eigen::Vector3d& offset, double scale)
      : coefficients_(std::move(coefficients)), offset_(offset), scale_(scale) {
    set_num_residuals(3);
    for (std::size_t k = 0; k < coefficients_.size(); ++k) mutable_parameter_block_sizes()->push_back(3);
  }

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override {
    Eigen::Vector3d r = -offset_;
    for (std::size_t k = 0; k < coefficients_.size(); ++k) {
      r += coefficients_[k] * Eigen::Map<const Eigen::Vector3d>(parameters[k]);
    }
    Eigen::Map<Eigen::Vector3d> residual(residuals);
    residual = scale_ * r;
    if (jacobians != nullptr) {
      for (std::size_t k = 0; k < coefficients_.size(); ++k) {
        if (jacobians[k] == nullptr) continue;
        Eigen::Map<Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> jacobian(jacobians[k]);
        jacobian = (scale_ * coefficients_[k]) * Eigen::Matrix3d::Identity();
      }
    }
    return true;
  }

 private:
  std::vector<double> coefficients_;
  Eigen::Vector3d offset_;
  double scale_;
};

// r = scale * Log(q_meas^-1 q_spline(u)) over the N rotation knots of one segment (Eigen x y z w).
template <int N>
struct RotationDataResidual {
  double u;
  Eigen::Quaterniond q_meas_inverse;
  double scale;

  template <typename T>
  bool operator()(T const* const* parameters, T* residuals) const {
    std::array<Eigen::Quaternion<T>, N> knots;
    for (int j = 0; j < N; ++j) knots[j] = Eigen::Map<const Eigen::Quaternion<T>>(parameters[j]);
    const Eigen::Quaternion<T> q_spline = cumulativeRotation<N, T>(knots, u);
    const Eigen::Quaternion<T> error = q_meas_inverse.cast<T>() * q_spline;
    Eigen::Map<Eigen::Matrix<T, 3, 1>> residual(residuals);
    residual = T(scale) * so3::logMap(error);
    return true;
  }
};

// r = scale * (d_3 - 2 d_2 + d_1), d_k = Log(q_{k-1}^-1 q_k): the discrete angular jerk between
// four consecutive rotation knots.
struct RotationSmoothnessResidual {
  double scale;

  template <typename T>
  bool operator()(const T* q0_raw, const T* q1_raw, const T* q2_raw, const T* q3_raw, T* residuals) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q0(q0_raw), q1(q1_raw), q2(q2_raw), q3(q3_raw);
    const Eigen::Matrix<T, 3, 1> d1 = so3::logMap(Eigen::Quaternion<T>(q0.conjugate() * q1));
    const Eigen::Matrix<T, 3, 1> d2 = so3::logMap(Eigen::Quaternion<T>(q1.conjugate() * q2));
    const Eigen::Matrix<T, 3, 1> d3 = so3::logMap(Eigen::Quaternion<T>(q2.conjugate() * q3));
    Eigen::Map<Eigen::Matrix<T, 3, 1>> residual(residuals);
    residual = T(scale) * (d3 - T(2) * d2 + d1);
    return true;
  }
};

// Index i of the last pose with t_i <= t (0 if t is before the first), as a bracket [i, i + 1].
std::size_t bracket(const PoseList& poses, double t_ns) {
  const auto it = std::upper_bound(poses.begin(), poses.end(), t_ns, [](double t, const TimedPose& p) {
    return t < static_cast<double>(p.t_ns);
  });
  if (it == poses.begin()) return 0;
  return std::min<std::size_t>(static_cast<std::size_t>(it - poses.begin()) - 1, poses.size() - 2);
}

}  // namespace

template <int N>
UniformSplineSE3<N> fitSpline(const PoseList& input, const FitOptions& options, FitSummary* summary) {
  options.validate();
  const PoseList poses = checkedPoses(input);
  const KnotGrid grid =
      knotGridCovering(poses.front().t_ns, poses.back().t_ns,
                       static_cast<std::int64_t>(std::llround(options.knot_spacing_s * 1e9)));
  const std::size_t num_knots = static_cast<std::size_t>(grid.num_segments) + N - 1;
  const double dt_s = static_cast<double>(grid.spacing_ns) * 1e-9;

  // Initial knots at their centres: linear interpolation (extrapolation beyond the ends) of the
  // positions, slerp of the rotations (held constant beyond the ends).
  std::vector<Eigen::Vector3d> p_knots(num_knots);
  std::vector<Eigen::Quaterniond> q_knots(num_knots);
  for (std::size_t j = 0; j < num_knots; ++j) {
    const double t =
        static_cast<double>(grid.t0_ns) + (static_cast<double>(j) + UniformSplineSE3<N>::kKnotCentreOffset) *
                                              static_cast<double>(grid.spacing_ns);
    const std::size_t i = bracket(poses, t);
    const double span = static_cast<double>(poses[i + 1].t_ns - poses[i].t_ns);
    const double s = (t - static_cast<double>(poses[i].t_ns)) / span;
    p_knots[j] = poses[i].p_world_body + s * (poses[i + 1].p_world_body - poses[i].p_world_body);
    q_knots[j] = poses[i].q_world_body.slerp(std::clamp(s, 0.0, 1.0), poses[i + 1].q_world_body).normalized();
    if (j > 0 && q_knots[j].dot(q_knots[j - 1]) < 0.0) q_knots[j].coeffs() *= -1.0;
  }

  ceres::Problem problem;
  for (std::size_t j = 0; j < num_knots; ++j) {
    problem.AddParameterBlock(q_knots[j].coeffs().data(), 4, new ceres::EigenQuaternionManifold);
    problem.AddParameterBlock(p_knots[j].data(), 3);
  }
  const double position_scale = std::sqrt(options.position_weight);
  const double rotation_scale = std::sqrt(options.rotation_weight);
  for (const TimedPose& pose : poses) {
    // Segment and u as UniformSplineSE3 locates them (integer ns; the last stamp may be u = 1).
    const std::int64_t offset = pose.t_ns - grid.t0_ns;
    std::size_t segment = static_cast<std::size_t>(offset / grid.spacing_ns);
    double u = static_cast<double>(offset % grid.spacing_ns) / static_cast<double>(grid.spacing_ns);
    if (segment == static_cast<std::size_t>(grid.num_segments)) {
      segment -= 1;
      u = 1.0;
    }
    const Eigen::Matrix<double, N, 1> w = UniformBSplineBasis<N>::weights(u, 0, 1.0);
    std::vector<double*> p_blocks, q_blocks;
    for (int j = 0; j < N; ++j) {
      p_blocks.push_back(p_knots[segment + j].data());
      q_blocks.push_back(q_knots[segment + j].coeffs().data());
    }
    problem.AddResidualBlock(new LinearPositionCost(std::vector<double>(w.data(), w.data() + N),
                                                    pose.p_world_body, position_scale),
                             nullptr, p_blocks);
    auto* rotation_cost = new ceres::DynamicAutoDiffCostFunction<RotationDataResidual<N>, 4 * N>(
        new RotationDataResidual<N>{u, pose.q_world_body.conjugate(), rotation_scale});
    for (int j = 0; j < N; ++j) rotation_cost->AddParameterBlock(4);
    rotation_cost->SetNumResiduals(3);
    problem.AddResidualBlock(rotation_cost, nullptr, q_blocks);
  }
  // Smoothness: sqrt(w dt) * (third difference) / dt^3, squared and summed = w sum_j dt |.|^2.
  const double jerk_scale = std::sqrt(options.jerk_weight * dt_s) / (dt_s * dt_s * dt_s);
  const double angular_scale = std::sqrt(options.angular_jerk_weight * dt_s) / (dt_s * dt_s * dt_s);
  for (std::size_t j = 0; j + 3 < num_knots; ++j) {
    if (jerk_scale > 0.0) {
      problem.AddResidualBlock(
          new LinearPositionCost({-1.0, 3.0, -3.0, 1.0}, Eigen::Vector3d::Zero(), jerk_scale), nullptr,
          {p_knots[j].data(), p_knots[j + 1].data(), p_knots[j + 2].data(), p_knots[j + 3].data()});
    }
    if (angular_scale > 0.0) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<RotationSmoothnessResidual, 3, 4, 4, 4, 4>(
                                   new RotationSmoothnessResidual{angular_scale}),
                               nullptr, q_knots[j].coeffs().data(), q_knots[j + 1].coeffs().data(),
                               q_knots[j + 2].coeffs().data(), q_knots[j + 3].coeffs().data());
    }
  }

  ceres::Solver::Options solver_options;
  solver_options.minimizer_type = ceres::TRUST_REGION;
  solver_options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  // Sparse normal Cholesky (each residual touches <= 2N knots); dense QR only for a Ceres built
  // without any sparse library.
  if (ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE)) {
    solver_options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    solver_options.sparse_linear_algebra_library_type = ceres::SUITE_SPARSE;
  } else if (ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::EIGEN_SPARSE)) {
    solver_options.linear_solver_type = ceres::SPARSE_NORMAL_CHOLESKY;
    solver_options.sparse_linear_algebra_library_type = ceres::EIGEN_SPARSE;
  } else {
    solver_options.linear_solver_type = ceres::DENSE_QR;
  }
  solver_options.num_threads = 1;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.function_tolerance = 1e-12;
  solver_options.gradient_tolerance = 1e-14;
  solver_options.parameter_tolerance = 1e-12;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary solver_summary;
  ceres::Solve(solver_options, &problem, &solver_summary);
  if (solver_summary.termination_type == ceres::FAILURE ||
      solver_summary.termination_type == ceres::USER_FAILURE) {
    throw TrajectoryError("fitTrajectory: the solver failed: " + solver_summary.message);
  }

  UniformSplineSE3<N> spline(grid.t0_ns, grid.spacing_ns, q_knots, p_knots);
  if (summary != nullptr) {
    FitSummary s;
    s.num_poses = poses.size();
    s.num_knots = num_knots;
    s.knot_spacing_ns = grid.spacing_ns;
    double position_sq = 0.0, rotation_sq = 0.0;
    for (const TimedPose& pose : poses) {
      const TimedPose fitted = spline.timedPose(pose.t_ns);
      const double dp = (fitted.p_world_body - pose.p_world_body).norm();
      const double dq = so3::angleBetween(fitted.q_world_body, pose.q_world_body);
      position_sq += dp * dp;
      rotation_sq += dq * dq;
      s.position_max_m = std::max(s.position_max_m, dp);
      s.rotation_max_rad = std::max(s.rotation_max_rad, dq);
    }
    s.position_rms_m = std::sqrt(position_sq / static_cast<double>(poses.size()));
    s.rotation_rms_rad = std::sqrt(rotation_sq / static_cast<double>(poses.size()));
    s.iterations = solver_summary.num_successful_steps + solver_summary.num_unsuccessful_steps;
    s.converged = solver_summary.termination_type == ceres::CONVERGENCE;
    *summary = s;
  }
  return spline;
}

Trajectory fitTrajectory(const PoseList& poses, const FitOptions& options, FitSummary* summary) {
  return fitSpline<6>(poses, options, summary);
}

template UniformSplineSE3<4> fitSpline<4>(const PoseList&, const FitOptions&, FitSummary*);
template UniformSplineSE3<5> fitSpline<5>(const PoseList&, const FitOptions&, FitSummary*);
template UniformSplineSE3<6> fitSpline<6>(const PoseList&, const FitOptions&, FitSummary*);

}  // namespace palsim::trajectories
