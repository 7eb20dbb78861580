// A body pose at one instant: the unit every trajectory source (waypoints, ground-truth files, the
// continuous spline) and every metric exchanges.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <stdexcept>
#include <vector>

namespace palsim::trajectories {

/// T_world_body at t_ns (int64 nanoseconds; DESIGN.md §2). q_world_body is a unit Hamilton quaternion.
struct TimedPose {
  std::int64_t t_ns = 0;
  Eigen::Quaterniond q_world_body = Eigen::Quaterniond::Identity();
  Eigen::Vector3d p_world_body = Eigen::Vector3d::Zero();

  Eigen::Isometry3d T_world_body() const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = q_world_body.toRotationMatrix();
    T.translation() = p_world_body;
    return T;
  }
};

using PoseList = std::vector<TimedPose>;

/// Bad trajectory input (a file, a spec, waypoints) or a query outside a trajectory's time range.
/// The message names the file/key/element and what was expected.
class TrajectoryError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace palsim::trajectories
