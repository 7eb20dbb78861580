#include "vio/init/sfm.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <memory>
#include <sstream>
#include <utility>

#include "vio/geometry/absolute_pose.h"
#include "vio/geometry/bearing.h"
#include "vio/geometry/relative_pose.h"
#include "vio/geometry/triangulation.h"

namespace palsim::vio {

namespace {

constexpr double kDegToRad = M_PI / 180;

// All observations of one track in the window, in frame order.
struct Track {
  std::vector<int> frames;
  std::vector<Eigen::Vector3d> f;
  std::vector<std::uint8_t> excluded;  // 1: an outlier of a RANSAC or of the BA, not used
  bool dropped = false;                // an outlier of the pair's RANSAC: the whole track is unused
  bool triangulated = false;
  Eigen::Vector3d X_l = Eigen::Vector3d::Zero();
};

struct CameraPose {
  bool posed = false;
  Eigen::Quaterniond q_l_cam = Eigen::Quaterniond::Identity();
  Eigen::Vector3d p_l_cam = Eigen::Vector3d::Zero();
};

std::string formatDeg(double deg) {
  std::ostringstream s;
  s.precision(3);
  s << deg;
  return s.str();
}

// Tracks seen by both frames, as (index into frames[a].features, index into frames[b].features).
std::vector<std::pair<int, int>> commonFeatures(const FrameFeatures& a, const FrameFeatures& b) {
  std::vector<std::pair<int, int>> out;
  std::size_t i = 0, j = 0;
  while (i < a.size() && j < b.size()) {
    if (a[i].first < b[j].first) {
      ++i;
    } else if (b[j].first < a[i].first) {
      ++j;
    } else {
      out.emplace_back(int(i), int(j));
      ++i;
      ++j;
    }
  }
  return out;
}

// Triangulates every track that is not yet triangulated and has two usable observations in posed
// frames, from all of its usable posed views.
void triangulateNew(const std::vector<CameraPose>& poses, double min_parallax_rad,
                    std::map<std::int64_t, Track>* tracks) {
  std::vector<TriangulationView> views;
  for (auto& [id, track] : *tracks) {
    if (track.dropped || track.triangulated) continue;
    views.clear();
    for (std::size_t o = 0; o < track.frames.size(); ++o) {
      const CameraPose& pose = poses[track.frames[o]];
      if (!pose.posed || track.excluded[o]) continue;
      TriangulationView v;
      v.R_cam_world = pose.q_l_cam.toRotationMatrix().transpose();
      v.t_cam_world = -(v.R_cam_world * pose.p_l_cam);
      v.f = track.f[o];
      views.push_back(v);
    }
    if (views.size() < 2) continue;
    if (const std::optional<Eigen::Vector3d> X = triangulate(views, min_parallax_rad)) {
      track.triangulated = true;
      track.X_l = *X;
    }
  }
}

// The tangent-plane residual of one observed bearing, whitened: r = B (X_cam/|X_cam| - f) / sigma
// = B X_cam/|X_cam| / sigma (B f = 0), B = tangentBasis(f). X_cam = R_l_camᵀ (X_l - p_l_cam).
// Pose block: [p_l_cam (3), q_l_cam (4, Eigen's x y z w)].
struct BearingResidual {
  BearingResidual(const Eigen::Vector3d& f, double inv_sigma) : B(tangentBasis(f) * inv_sigma) {}
  template <typename T>
  bool operator()(const T* pose_l_cam, const T* X_l, T* residual) const {
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> p(pose_l_cam), X(X_l);
    const Eigen::Map<const Eigen::Quaternion<T>> q(pose_l_cam + 3);
    const Eigen::Matrix<T, 3, 1> X_cam = q.conjugate() * (X - p);
    const T norm = X_cam.norm();
    if (!(norm > T(0))) return false;  // the point at the camera centre: no direction
    Eigen::Map<Eigen::Matrix<T, 2, 1>> r(residual);
    r = B.template cast<T>() * (X_cam / norm);
    return true;
  }
  Eigen::Matrix<double, 2, 3> B;
};

struct BaStats {
  bool usable = false;
  int iterations = 0;
};

BaStats bundleAdjust(int l, int last, const InitOptions& options, std::vector<CameraPose>* poses,
                     std::map<std::int64_t, Track>* tracks) {
  // One 7-vector block per camera (one block rather than a quaternion and a position block halves
  // the camera blocks a point couples, and the Schur complement's cost goes with their square).
  const int n = int(poses->size());
  std::vector<std::array<double, 7>> pose(n);
  for (int k = 0; k < n; ++k) {
    const Eigen::Quaterniond& q = (*poses)[k].q_l_cam;
    const Eigen::Vector3d& p = (*poses)[k].p_l_cam;
    pose[k] = {p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w()};
  }
  std::vector<std::pair<Track*, std::array<double, 3>>> points;
  for (auto& [id, track] : *tracks) {
    if (!track.triangulated) continue;
    points.push_back({&track, {track.X_l.x(), track.X_l.y(), track.X_l.z()}});
  }

  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  ceres::HuberLoss loss(options.huber_sigmas);
  // Gauge: frame l constant; the last frame's position keeps its norm (the scale) and nothing else.
  ceres::ProductManifold<ceres::EuclideanManifold<3>, ceres::EigenQuaternionManifold> pose_manifold{
      ceres::EuclideanManifold<3>(), ceres::EigenQuaternionManifold()};
  ceres::ProductManifold<ceres::SphereManifold<3>, ceres::EigenQuaternionManifold> last_pose_manifold{
      ceres::SphereManifold<3>(), ceres::EigenQuaternionManifold()};

  const double inv_sigma = 1.0 / options.bearing_sigma_rad;
  for (auto& [track, X] : points) {
    for (std::size_t o = 0; o < track->frames.size(); ++o) {
      const int k = track->frames[o];
      if (track->excluded[o] || !(*poses)[k].posed) continue;
      auto* cost = new ceres::AutoDiffCostFunction<BearingResidual, 2, 7, 3>(
          new BearingResidual(track->f[o], inv_sigma));
      problem.AddResidualBlock(cost, &loss, pose[k].data(), X.data());
    }
  }
  for (int k = 0; k < n; ++k) {
    if (!problem.HasParameterBlock(pose[k].data())) continue;
    if (k == l) {
      problem.SetParameterBlockConstant(pose[k].data());
    } else {
      problem.SetManifold(pose[k].data(), k == last ? static_cast<ceres::Manifold*>(&last_pose_manifold)
                                                    : static_cast<ceres::Manifold*>(&pose_manifold));
    }
  }

  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::DENSE_SCHUR;
  solver_options.num_threads = 1;
  solver_options.max_num_iterations = options.ba_max_iterations;
  solver_options.max_solver_time_in_seconds = 1e32;  // never a time budget: iterations only
  // Stop when an iteration changes the cost (chi² / 2, whitened) by less than 1e-6 of itself: a few
  // 1e-3 of chi² for a window, nothing statistically. Tighter only crawls: with outliers in the
  // Huber loss's linear part the last digits converge linearly (50 iterations for 1e-10, measured).
  solver_options.function_tolerance = 1e-6;
  solver_options.gradient_tolerance = 1e-14;
  solver_options.parameter_tolerance = 1e-12;
  solver_options.logging_type = ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);

  BaStats stats;
  stats.iterations = int(summary.iterations.size()) - 1;
  stats.usable = summary.IsSolutionUsable() && std::isfinite(summary.final_cost);
  if (!stats.usable) return stats;
  for (int k = 0; k < n; ++k) {
    const std::array<double, 7>& x = pose[k];
    (*poses)[k].p_l_cam = Eigen::Vector3d(x[0], x[1], x[2]);
    (*poses)[k].q_l_cam = Eigen::Quaterniond(x[6], x[3], x[4], x[5]).normalized();
  }
  for (auto& [track, X] : points) track->X_l = Eigen::Vector3d(X[0], X[1], X[2]);
  return stats;
}

// Angular error of observation o of a triangulated track under the current poses [rad]; pi when the
// point is behind the camera or at its centre.
double observationErrorRad(const Track& track, std::size_t o, const CameraPose& pose) {
  const Eigen::Vector3d X_cam = pose.q_l_cam.conjugate() * (track.X_l - pose.p_l_cam);
  if (!(X_cam.norm() > 0)) return M_PI;
  return angleRad(X_cam, track.f[o]);
}

// Drops observations with an angular error above max_error_rad (behind the camera included),
// un-triangulates tracks left with fewer than two. Returns how many observations were dropped.
int removeOutliers(const std::vector<CameraPose>& poses, double max_error_rad,
                   std::map<std::int64_t, Track>* tracks) {
  int removed = 0;
  for (auto& [id, track] : *tracks) {
    if (!track.triangulated) continue;
    int used = 0;
    for (std::size_t o = 0; o < track.frames.size(); ++o) {
      if (track.excluded[o] || !poses[track.frames[o]].posed) continue;
      if (observationErrorRad(track, o, poses[track.frames[o]]) > max_error_rad) {
        track.excluded[o] = 1;
        ++removed;
      } else {
        ++used;
      }
    }
    if (used < 2) {
      track.triangulated = false;
      removed += used;
    }
  }
  return removed;
}

}  // namespace

SfmResult solveSfm(const std::vector<InitFrame>& frames, const InitOptions& options) {
  options.validate();
  SfmResult out;
  const int n = int(frames.size());
  if (n < 2) {
    out.reason = "SfM needs at least two frames";
    return out;
  }
  const int last = n - 1;

  // ---- 1. The pair (l, last) -----------------------------------------------------------------
  RelativePoseOptions rp_options;
  rp_options.threshold_rad = options.ransac_threshold_deg * kDegToRad;
  rp_options.seed = options.seed;
  int l = -1;
  RelativePose pair_pose;
  std::vector<std::pair<int, int>> pair_common;
  int best_common = 0, best_in_front = 0, num_consensus = 0;
  for (int cand = 0; cand < last && l < 0; ++cand) {
    const std::vector<std::pair<int, int>> common =
        commonFeatures(frames[cand].features, frames[last].features);
    best_common = std::max(best_common, int(common.size()));
    if (int(common.size()) < options.min_common_features) continue;
    std::vector<Eigen::Vector3d> f1, f2;
    f1.reserve(common.size());
    f2.reserve(common.size());
    for (const auto& [a, b] : common) {
      f1.push_back(frames[cand].features[a].second);
      f2.push_back(frames[last].features[b].second);
    }
    RelativePose rp = estimateRelativePose(f1, f2, rp_options);
    if (!rp.ok || rp.num_inliers == 0) continue;
    ++num_consensus;
    double sum = 0;
    for (std::size_t k = 0; k < common.size(); ++k)
      if (rp.inliers[k]) sum += parallaxRad(f1[k], f2[k], rp.R_2_1);
    const double parallax_deg = sum / rp.num_inliers / kDegToRad;
    out.max_parallax_deg = std::max(out.max_parallax_deg, parallax_deg);
    if (parallax_deg < options.min_parallax_deg) continue;
    best_in_front = std::max(best_in_front, rp.num_in_front);
    if (rp.num_in_front < options.min_sfm_points) continue;
    l = cand;
    out.pair_parallax_deg = parallax_deg;
    pair_pose = std::move(rp);
    pair_common = common;
  }
  if (l < 0) {
    std::ostringstream reason;
    if (best_common < options.min_common_features) {
      reason << "too few features in common with the last frame (at most " << best_common << " < "
             << options.min_common_features << ")";
    } else if (num_consensus == 0) {
      reason << "two-view pose: no RANSAC consensus with the last frame";
    } else if (out.max_parallax_deg < options.min_parallax_deg) {
      reason << "too little parallax: the largest mean rotation-compensated parallax to the last frame is "
             << formatDeg(out.max_parallax_deg) << " deg < " << formatDeg(options.min_parallax_deg) << " deg";
    } else {
      reason << "two-view pose: at most " << best_in_front << " inliers in front of both cameras (< "
             << options.min_sfm_points << ")";
    }
    out.reason = reason.str();
    return out;
  }
  out.pair_frame = l;

  // ---- Tracks ---------------------------------------------------------------------------------
  std::map<std::int64_t, Track> tracks;
  for (int k = 0; k < n; ++k) {
    for (const auto& [id, f] : frames[k].features) {
      Track& t = tracks[id];
      t.frames.push_back(k);
      t.f.push_back(f);
      t.excluded.push_back(0);
    }
  }
  for (std::size_t c = 0; c < pair_common.size(); ++c)
    if (!pair_pose.inliers[c]) tracks[frames[l].features[pair_common[c].first].first].dropped = true;

  std::vector<CameraPose> poses(n);
  poses[l].posed = true;
  poses[last].posed = true;
  const Eigen::Matrix3d R_l_last = pair_pose.R_2_1.transpose();
  poses[last].q_l_cam = Eigen::Quaterniond(R_l_last).normalized();
  poses[last].p_l_cam = -(R_l_last * pair_pose.t_2_1);

  // ---- 2. Triangulate the pair ------------------------------------------------------------------
  const double min_tri_rad = options.min_triangulation_parallax_deg * kDegToRad;
  triangulateNew(poses, min_tri_rad, &tracks);
  int num_pair_points = 0;
  for (const auto& [id, t] : tracks) num_pair_points += t.triangulated;
  if (num_pair_points < options.min_sfm_points) {
    std::ostringstream reason;
    reason << "the pair (" << l << ", " << last << ") triangulates only " << num_pair_points << " points (< "
           << options.min_sfm_points << ")";
    out.reason = reason.str();
    return out;
  }

  // ---- 3. PnP outward from l -------------------------------------------------------------------
  AbsolutePoseOptions ap_options;
  ap_options.threshold_rad = options.pnp_threshold_deg * kDegToRad;
  ap_options.seed = options.seed;
  std::vector<int> order;
  for (int k = l + 1; k < last; ++k) order.push_back(k);
  for (int k = l - 1; k >= 0; --k) order.push_back(k);
  for (const int k : order) {
    std::vector<Eigen::Vector3d> f_cam, p_l;
    std::vector<std::pair<Track*, std::size_t>> used;
    for (const auto& [id, f] : frames[k].features) {
      Track& t = tracks[id];
      if (!t.triangulated) continue;
      const std::size_t o = std::size_t(std::find(t.frames.begin(), t.frames.end(), k) - t.frames.begin());
      f_cam.push_back(f);
      p_l.push_back(t.X_l);
      used.emplace_back(&t, o);
    }
    AbsolutePose ap;
    if (int(f_cam.size()) >= options.min_pnp_inliers) ap = estimateAbsolutePose(f_cam, p_l, ap_options);
    if (!ap.ok || ap.num_inliers < options.min_pnp_inliers) {
      std::ostringstream reason;
      reason << "PnP of frame " << k << ": " << (ap.ok ? ap.num_inliers : 0) << " inliers of " << f_cam.size()
             << " triangulated points (< " << options.min_pnp_inliers << ")";
      out.reason = reason.str();
      return out;
    }
    for (std::size_t c = 0; c < used.size(); ++c)
      if (!ap.inliers[c]) used[c].first->excluded[used[c].second] = 1;
    poses[k].posed = true;
    poses[k].q_l_cam = Eigen::Quaterniond(ap.R_world_cam).normalized();
    poses[k].p_l_cam = ap.t_world_cam;
    triangulateNew(poses, min_tri_rad, &tracks);
  }

  // ---- 4. Bundle adjustment, outlier removal, once more ------------------------------------------
  const double max_error_rad = options.ransac_threshold_deg * kDegToRad;
  for (int round = 0; round < 2; ++round) {
    const BaStats stats = bundleAdjust(l, last, options, &poses, &tracks);
    out.ba_iterations += stats.iterations;
    if (!stats.usable) {
      out.reason = "bundle adjustment failed (no usable solution)";
      return out;
    }
    if (removeOutliers(poses, max_error_rad, &tracks) == 0) break;
  }

  // ---- Output ---------------------------------------------------------------------------------
  double sum_sq = 0;
  for (const auto& [id, t] : tracks) {
    if (!t.triangulated) continue;
    out.points_l[id] = t.X_l;
    for (std::size_t o = 0; o < t.frames.size(); ++o) {
      if (t.excluded[o]) continue;
      const double e = observationErrorRad(t, o, poses[t.frames[o]]);
      sum_sq += e * e;
      ++out.num_observations;
    }
  }
  if (int(out.points_l.size()) < options.min_sfm_points) {
    std::ostringstream reason;
    reason << "only " << out.points_l.size() << " points left after the bundle adjustment (< "
           << options.min_sfm_points << ")";
    out.reason = reason.str();
    return out;
  }
  out.ba_rms_rad = out.num_observations > 0 ? std::sqrt(sum_sq / out.num_observations) : 0;
  out.q_l_cam.resize(n);
  out.p_l_cam.resize(n);
  for (int k = 0; k < n; ++k) {
    out.q_l_cam[k] = poses[k].q_l_cam;
    out.p_l_cam[k] = poses[k].p_l_cam;
  }
  out.ok = true;
  return out;
}

}  // namespace palsim::vio
