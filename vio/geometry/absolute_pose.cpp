#include "vio/geometry/absolute_pose.h"

#include <memory>
#include <opengv/absolute_pose/CentralAbsoluteAdapter.hpp>
#include <opengv/sac/Ransac.hpp>
#include <opengv/sac_problems/absolute_pose/AbsolutePoseSacProblem.hpp>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "vio/geometry/geometry_internal.h"

namespace palsim::vio {

namespace {

using opengv::sac_problems::absolute_pose::AbsolutePoseSacProblem;

// OpenGV's absolute-pose problem with seeded sampling (SplitMix64, see relative_pose.cpp for why
// OpenGV's own generator cannot be used), and with its EPnP replaced: OpenGV's Epnp module feeds
// u = x/z, v = y/z to the classic EPnP rows, which blow up and lose rank as a bearing approaches
// the image plane (and the module flips signs by z). Its P3P solvers (Kneip, Gao) and its distance
// (1 - f·P/|P|, so a point behind the camera scores ~2) are kept. The model is OpenGV's
// [R_world_cam | t_world_cam].
class SeededAbsolutePoseProblem final : public AbsolutePoseSacProblem {
 public:
  SeededAbsolutePoseProblem(adapter_t& adapter, algorithm_t algorithm,
                            const std::vector<Eigen::Vector3d>& f_cam,
                            const std::vector<Eigen::Vector3d>& p_world, std::uint64_t seed)
      : AbsolutePoseSacProblem(adapter, algorithm, /*randomSeed=*/false),
        f_cam_(f_cam),
        p_world_(p_world),
        rng_(seed) {}

  void getSamples(int& /*iterations*/, std::vector<int>& samples) override {
    internal::drawSample(rng_, getSampleSize(), &shuffled_indices_, &samples);
  }

  bool computeModelCoefficients(const std::vector<int>& indices, model_t& out_model) const override {
    if (_algorithm != EPNP) return AbsolutePoseSacProblem::computeModelCoefficients(indices, out_model);
    const std::optional<internal::CamPose> pose = internal::epnpBearings(f_cam_, p_world_, indices);
    if (!pose) return false;
    out_model.leftCols<3>() = pose->R_cam_world.transpose();
    out_model.col(3) = -pose->R_cam_world.transpose() * pose->t_cam_world;
    return true;
  }

 private:
  const std::vector<Eigen::Vector3d>& f_cam_;
  const std::vector<Eigen::Vector3d>& p_world_;
  SplitMix64 rng_;
};

// Levenberg-Marquardt on SO(3) x R³ minimizing 0.5 Σ |B(f) (P/|P| - f)|² over `inliers` (step
// tolerance 1e-10 rad / m, as in relative_pose.cpp).
internal::CamPose refine(const std::vector<Eigen::Vector3d>& f_cam,
                         const std::vector<Eigen::Vector3d>& p_world, const std::vector<int>& inliers,
                         const internal::CamPose& start) {
  auto linearize = [&](const internal::CamPose& s, Eigen::Matrix<double, 6, 6>* H,
                       Eigen::Matrix<double, 6, 1>* g) {
    H->setZero();
    g->setZero();
    double c = 0;
    Eigen::Matrix<double, 2, 6> J;
    for (int i : inliers) {
      const Eigen::Vector2d r = internal::sphereResidual(s.R_cam_world, s.t_cam_world,
                                                         p_world[std::size_t(i)], f_cam[std::size_t(i)], &J);
      H->noalias() += J.transpose() * J;
      g->noalias() += J.transpose() * r;
      c += 0.5 * r.squaredNorm();
    }
    return c;
  };
  auto retract = [](internal::CamPose s, const Eigen::Matrix<double, 6, 1>& delta) {
    s.R_cam_world = internal::expSO3(delta.head<3>()) * s.R_cam_world;
    s.t_cam_world += delta.tail<3>();
    return s;
  };
  return internal::levenbergMarquardt<6>(start, 2 * int(inliers.size()), 20, 1e-10, 0.5, linearize, retract);
}

// The same test as OpenGV's: 1 - f·P/|P| < 1 - cos(threshold), i.e. angle(f, P) < threshold; and the
// MSAC score Σ min(1 - f·P/|P|, 1 - cos(threshold)) that judges a refit (see relative_pose.cpp).
struct Classification {
  std::vector<int> inliers;
  double score = 0;
};
Classification classify(const std::vector<Eigen::Vector3d>& f_cam,
                        const std::vector<Eigen::Vector3d>& p_world, const internal::CamPose& s,
                        double one_minus_cos) {
  Classification c;
  c.inliers.reserve(f_cam.size());
  for (std::size_t i = 0; i < f_cam.size(); ++i) {
    const Eigen::Vector3d P = s.R_cam_world * p_world[i] + s.t_cam_world;
    const double d = 1.0 - f_cam[i].dot(P.normalized());
    if (d < one_minus_cos) {
      c.inliers.push_back(int(i));
      c.score += d;
    } else {
      c.score += one_minus_cos;
    }
  }
  return c;
}

[[noreturn]] void badOption(const char* field, double value, const char* expected) {
  std::ostringstream msg;
  msg << "AbsolutePoseOptions::" << field << " = " << value << ": expected " << expected;
  throw std::invalid_argument(msg.str());
}

}  // namespace

void AbsolutePoseOptions::validate() const {
  if (solver != Solver::kKneip && solver != Solver::kGao && solver != Solver::kEPnP)
    badOption("solver", double(static_cast<int>(solver)), "kKneip, kGao or kEPnP");
  if (!(threshold_rad > 0 && threshold_rad <= M_PI / 2))
    badOption("threshold_rad", threshold_rad, "an angle in (0, pi/2] radians");
  if (!(probability > 0 && probability < 1)) badOption("probability", probability, "a probability in (0, 1)");
  if (max_iterations < 1) badOption("max_iterations", max_iterations, "at least 1");
}

AbsolutePose estimateAbsolutePose(const std::vector<Eigen::Vector3d>& f_cam,
                                  const std::vector<Eigen::Vector3d>& p_world,
                                  const AbsolutePoseOptions& options) {
  options.validate();
  if (f_cam.size() != p_world.size()) {
    std::ostringstream msg;
    msg << "estimateAbsolutePose: f_cam and p_world must have the same size (f_cam: " << f_cam.size()
        << " bearings, p_world: " << p_world.size() << " points)";
    throw std::invalid_argument(msg.str());
  }
  internal::requireUnitBearings("estimateAbsolutePose", "f_cam", f_cam);
  for (std::size_t i = 0; i < p_world.size(); ++i) {
    if (!p_world[i].allFinite()) {
      std::ostringstream msg;
      msg << "estimateAbsolutePose: p_world[" << i << "] = (" << p_world[i].transpose() << ") is not finite";
      throw std::invalid_argument(msg.str());
    }
  }

  AbsolutePose out;
  out.inliers.assign(f_cam.size(), 0);
  const int sample_size = options.solver == AbsolutePoseOptions::Solver::kEPnP ? 6 : 4;
  if (int(f_cam.size()) < sample_size) return out;

  const opengv::bearingVectors_t bearings(f_cam.begin(), f_cam.end());
  const opengv::points_t points(p_world.begin(), p_world.end());
  opengv::absolute_pose::CentralAbsoluteAdapter adapter(bearings, points);
  const auto algorithm = options.solver == AbsolutePoseOptions::Solver::kKneip ? AbsolutePoseSacProblem::KNEIP
                         : options.solver == AbsolutePoseOptions::Solver::kGao ? AbsolutePoseSacProblem::GAO
                                                                               : AbsolutePoseSacProblem::EPNP;
  const double one_minus_cos = 1.0 - std::cos(options.threshold_rad);
  opengv::sac::Ransac<SeededAbsolutePoseProblem> ransac(options.max_iterations, one_minus_cos,
                                                        options.probability);
  ransac.sac_model_ =
      std::make_shared<SeededAbsolutePoseProblem>(adapter, algorithm, f_cam, p_world, options.seed);
  const bool found = ransac.computeModel(0);
  out.iterations = ransac.iterations_;
  if (!found || int(ransac.inliers_.size()) < sample_size) return out;

  internal::CamPose pose;
  pose.R_cam_world = ransac.model_coefficients_.leftCols<3>().transpose();
  pose.t_cam_world = -pose.R_cam_world * ransac.model_coefficients_.col(3);
  Classification current = classify(f_cam, p_world, pose, one_minus_cos);
  for (int round = 0; options.refine && round < 3; ++round) {
    const internal::CamPose refined = refine(f_cam, p_world, current.inliers, pose);
    Classification next = classify(f_cam, p_world, refined, one_minus_cos);
    if (next.score > current.score) break;  // a refit that raises the MSAC score is not taken
    pose = refined;
    const bool same = next.inliers == current.inliers;
    current = std::move(next);
    if (same) break;
  }
  const std::vector<int>& inliers = current.inliers;
  if (int(inliers.size()) < sample_size) return out;

  out.ok = true;
  out.R_world_cam = pose.R_cam_world.transpose();
  out.t_world_cam = -out.R_world_cam * pose.t_cam_world;
  out.num_inliers = int(inliers.size());
  for (int i : inliers) out.inliers[std::size_t(i)] = 1;
  return out;
}

}  // namespace palsim::vio
