#include "trajectories/motion_generator.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "common/splitmix64.h"

namespace palsim::trajectories {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDegToRad = kPi / 180.0;
constexpr double kRampS = 1.0;           // motion ramps in over this long after a still start
constexpr double kRepairMargin = 0.995;  // aim below the limits by 0.5 % (see the header)
constexpr double kYawPeakLow = 0.97;     // the yaw-rate peak must reach this fraction of the request


// Independent streams per random process, so that e.g. the yaw does not change with the number of
// draws the position pursuit made.
std::uint64_t streamSeed(std::uint64_t seed, std::uint64_t stream) {
  SplitMix64 mix(seed ^ (0xD1B54A32D192ED03ull * (stream + 1)));
  return mix.next();
}

double smoothstep(double x) {
  x = std::clamp(x, 0.0, 1.0);
  return x * x * (3.0 - 2.0 * x);
}

struct Box {
  Eigen::Vector3d lo, hi;
  Eigen::Vector3d clamp(const Eigen::Vector3d& p) const { return p.cwiseMax(lo).cwiseMin(hi); }
  Eigen::Vector3d sample(SplitMix64& rng) const {
    return Eigen::Vector3d(rng.uniform(lo.x(), hi.x()), rng.uniform(lo.y(), hi.y()),
                           rng.uniform(lo.z(), hi.z()));
  }
};

// A yaw-rate shape: smoothstep transitions between Gaussian levels placed every 0.8 .. 2.5 s.
class YawRateShape {
 public:
  YawRateShape(SplitMix64& rng, double t_begin_s, double t_end_s) {
    for (double t = t_begin_s - 1.0; t_.empty() || t_.back() <= t_end_s + 1.0; t += rng.uniform(0.8, 2.5)) {
      t_.push_back(t);
      level_.push_back(rng.gaussian());
    }
  }
  double at(double t_s) const {
    const auto it = std::upper_bound(t_.begin(), t_.end(), t_s);
    const std::size_t k =
        std::clamp<std::size_t>(static_cast<std::size_t>(it - t_.begin()), 1, t_.size() - 1) - 1;
    const double s = smoothstep((t_s - t_[k]) / (t_[k + 1] - t_[k]));
    return level_[k] + (level_[k + 1] - level_[k]) * s;
  }

 private:
  std::vector<double> t_, level_;
};

// Hand wobble: three sinusoids of 0.1 .. 0.8 Hz per horizontal axis.
class Wobble {
 public:
  explicit Wobble(SplitMix64& rng) {
    for (auto& axis : terms_) {
      for (Term& term : axis) {
        term = {rng.uniform(0.5, 1.0), 2.0 * kPi * rng.uniform(0.1, 0.8), rng.uniform(0.0, 2.0 * kPi)};
      }
    }
  }
  Eigen::Vector2d at(double t_s) const {
    Eigen::Vector2d w = Eigen::Vector2d::Zero();
    for (int a = 0; a < 2; ++a) {
      for (const Term& term : terms_[a]) w[a] += term.amplitude * std::sin(term.omega * t_s + term.phase);
    }
    return w;
  }

 private:
  struct Term {
    double amplitude, omega, phase;
  };
  std::array<std::array<Term, 3>, 2> terms_{};
};

[[noreturn]] void fail(const std::string& field, const std::string& expected, double value) {
  std::ostringstream s;
  s << "PalvioMotionOptions." << field << " must be " << expected << ", got " << value;
  throw TrajectoryError(s.str());
}

bool within(double v, double lo, double hi) { return v >= lo && v <= hi; }  // false for NaN

std::string num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

}  // namespace

void PalvioMotionOptions::validate() const {
  if (!within(duration_s, 1.0, 3600.0)) fail("duration_s", "in [1, 3600] s", duration_s);
  if (!within(start_time_s, 0.0, 1e6)) fail("start_time_s", "in [0, 1e6] s", start_time_s);
  for (auto [name, v] : {std::pair<const char*, double>{"x_min_m", x_min_m},
                         {"x_max_m", x_max_m},
                         {"y_min_m", y_min_m},
                         {"y_max_m", y_max_m},
                         {"z_min_m", z_min_m},
                         {"z_max_m", z_max_m}}) {
    if (!std::isfinite(v)) fail(name, "finite", v);
  }
  if (!within(wall_margin_m, 0.5, 1e3)) fail("wall_margin_m", "in [0.5, 1000] m", wall_margin_m);
  if (!(x_max_m - x_min_m - 2.0 * wall_margin_m >= 0.5)) {
    fail("x_max_m",
         "at least x_min_m + 2 wall_margin_m + 0.5 m = " + num(x_min_m + 2.0 * wall_margin_m + 0.5) +
             " (room for motion)",
         x_max_m);
  }
  if (!(y_max_m - y_min_m - 2.0 * wall_margin_m >= 0.5)) {
    fail("y_max_m",
         "at least y_min_m + 2 wall_margin_m + 0.5 m = " + num(y_min_m + 2.0 * wall_margin_m + 0.5) +
             " (room for motion)",
         y_max_m);
  }
  if (!(z_max_m >= z_min_m)) fail("z_max_m", ">= z_min_m = " + num(z_min_m), z_max_m);
  if (!(max_speed_mps > 0.0 && max_speed_mps <= 5.0)) fail("max_speed_mps", "in (0, 5] m/s", max_speed_mps);
  if (!(max_accel_mps2 > 0.0 && max_accel_mps2 <= 10.0)) {
    fail("max_accel_mps2", "in (0, 10] m/s^2", max_accel_mps2);
  }
  if (!(yaw_rate_peak_radps > 0.0 && yaw_rate_peak_radps <= 5.0)) {
    fail("yaw_rate_peak_radps", "in (0, 5] rad/s", yaw_rate_peak_radps);
  }
  if (!within(max_tilt_deg, 0.0, 30.0)) fail("max_tilt_deg", "in [0, 30] deg", max_tilt_deg);
  if (!within(knot_spacing_s, 0.01, 0.2)) fail("knot_spacing_s", "in [0.01, 0.2] s", knot_spacing_s);
  if (!within(start_still_s, 0.0, duration_s - 1.0)) {
    fail("start_still_s", "in [0, duration_s - 1] = [0, " + num(duration_s - 1.0) + "] s", start_still_s);
  }
}

MotionExtremes measureMotion(const Trajectory& trajectory, std::int64_t step_ns) {
  if (step_ns <= 0) {
    throw TrajectoryError("measureMotion: step must be > 0 ns, got " + std::to_string(step_ns));
  }
  MotionExtremes m;
  m.p_min_m = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  m.p_max_m = -m.p_min_m;
  auto visit = [&](std::int64_t t) {
    const KinematicState x = trajectory.state(t);
    m.p_min_m = m.p_min_m.cwiseMin(x.p_world_body);
    m.p_max_m = m.p_max_m.cwiseMax(x.p_world_body);
    m.speed_max_mps = std::max(m.speed_max_mps, x.v_world.norm());
    m.accel_max_mps2 = std::max(m.accel_max_mps2, x.a_world.norm());
    // Body z in world has the z component 1 - 2 (qx^2 + qy^2): tilt = 2 asin(|(qx, qy)|).
    const double s = std::min(1.0, std::hypot(x.q_world_body.x(), x.q_world_body.y()));
    m.tilt_max_deg = std::max(m.tilt_max_deg, 2.0 * std::asin(s) / kDegToRad);
    m.yaw_rate_max_radps = std::max(m.yaw_rate_max_radps, std::abs(x.omega_body.z()));
    m.omega_max_radps = std::max(m.omega_max_radps, x.omega_body.norm());
  };
  std::int64_t t = trajectory.startNs();
  for (; t < trajectory.endNs(); t += step_ns) visit(t);
  visit(trajectory.endNs());
  return m;
}

Trajectory generatePalvioMotion(const PalvioMotionOptions& o) {
  o.validate();
  constexpr int N = Trajectory::kOrder;
  const auto duration_ns = static_cast<std::int64_t>(std::llround(o.duration_s * 1e9));
  const auto start_ns = static_cast<std::int64_t>(std::llround(o.start_time_s * 1e9));
  const KnotGrid grid = knotGridCovering(start_ns, start_ns + duration_ns,
                                         static_cast<std::int64_t>(std::llround(o.knot_spacing_s * 1e9)));
  const std::size_t num_knots = static_cast<std::size_t>(grid.num_segments) + N - 1;
  const double dt = static_cast<double>(grid.spacing_ns) * 1e-9;
  std::vector<double> tau(num_knots);  // knot centres [s]
  for (std::size_t j = 0; j < num_knots; ++j) {
    tau[j] = (static_cast<double>(j) + Trajectory::kKnotCentreOffset) * dt;
  }

  // Envelope per knot: 0 for the knots that shape [0, start_still_s] (segments 0 .. ceil(still / dt) - 1
  // use knots up to ceil(still / dt) + N - 2), then a smoothstep ramp.
  std::vector<double> envelope(num_knots, 1.0);
  if (o.start_still_s > 0.0) {
    const auto still_ns = static_cast<std::int64_t>(std::llround(o.start_still_s * 1e9));
    const std::size_t last_still =
        static_cast<std::size_t>((still_ns + grid.spacing_ns - 1) / grid.spacing_ns) + N - 2;
    for (std::size_t j = 0; j < num_knots; ++j) {
      envelope[j] =
          j <= last_still ? 0.0 : smoothstep((tau[j] - tau[std::min(last_still, num_knots - 1)]) / kRampS);
    }
  }

  // Position knots: the pursuit, one step per knot.
  const Box free_box{Eigen::Vector3d(o.x_min_m + o.wall_margin_m, o.y_min_m + o.wall_margin_m, o.z_min_m),
                     Eigen::Vector3d(o.x_max_m - o.wall_margin_m, o.y_max_m - o.wall_margin_m, o.z_max_m)};
  const Eigen::Vector3d extent = free_box.hi - free_box.lo;
  const double shrink_xy = std::min(0.75, 0.25 * std::min(extent.x(), extent.y()));
  const Eigen::Vector3d shrink(shrink_xy, shrink_xy, 0.1 * extent.z());
  const Box target_box{free_box.lo + shrink, free_box.hi - shrink};
  const Eigen::Vector3d target_extent = target_box.hi - target_box.lo;
  const double min_leg_m = std::min(2.0, 0.5 * std::hypot(target_extent.x(), target_extent.y()));
  const double switch_radius_m = std::min(0.6, 0.5 * min_leg_m);
  SplitMix64 position_rng(streamSeed(o.seed, 0));
  Eigen::Vector3d p = target_box.sample(position_rng);
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  Eigen::Vector3d target = p;
  double cruise_mps = 0.0;
  auto nextTarget = [&] {
    Eigen::Vector3d candidate = target_box.sample(position_rng);
    for (int attempt = 0; attempt < 32 && (candidate - p).head<2>().norm() < min_leg_m; ++attempt) {
      candidate = target_box.sample(position_rng);
    }
    target = candidate;
    cruise_mps = o.max_speed_mps * position_rng.uniform(0.55, 1.0);
  };
  nextTarget();
  std::vector<Eigen::Vector3d> p_knots(num_knots);
  for (std::size_t j = 0; j < num_knots; ++j) {
    p_knots[j] = p;
    if ((target - p).norm() < switch_radius_m) nextTarget();
    const Eigen::Vector3d to_target = target - p;
    const double distance = to_target.norm();
    // Cruise, but brake so as to arrive at the switch radius at about sqrt(a * switch radius).
    const double speed =
        std::min(cruise_mps * envelope[j],
                 std::sqrt(2.0 * o.max_accel_mps2 * std::max(0.0, distance - 0.5 * switch_radius_m)));
    const Eigen::Vector3d v_desired =
        distance > 1e-12 ? Eigen::Vector3d(speed / distance * to_target) : Eigen::Vector3d::Zero();
    Eigen::Vector3d dv = v_desired - v;
    if (dv.norm() > o.max_accel_mps2 * dt) dv *= o.max_accel_mps2 * dt / dv.norm();
    v += dv;
    if (v.norm() > o.max_speed_mps) v *= o.max_speed_mps / v.norm();
    // Clamping is 1-Lipschitz: the step stays <= max_speed * dt.
    const Eigen::Vector3d p_next = free_box.clamp(p + v * dt);
    v = (p_next - p) / dt;
    p = p_next;
  }

  // Rotation shapes: yaw rate normalised to a unit peak over the knots, wobble to a unit peak tilt.
  SplitMix64 yaw_rng(streamSeed(o.seed, 1));
  const double yaw0 = yaw_rng.uniform(-kPi, kPi);
  const YawRateShape yaw_shape(yaw_rng, tau.front(), tau.back());
  SplitMix64 wobble_rng(streamSeed(o.seed, 2));
  const Wobble wobble(wobble_rng);
  std::vector<double> yaw_rate_unit(num_knots, 0.0);  // rate of the step into knot j (j >= 1)
  std::vector<Eigen::Vector2d> wobble_unit(num_knots, Eigen::Vector2d::Zero());
  double yaw_peak = 0.0, wobble_peak = 0.0;
  for (std::size_t j = 0; j < num_knots; ++j) {
    if (j > 0) {
      yaw_rate_unit[j] = 0.5 * (envelope[j - 1] + envelope[j]) * yaw_shape.at(tau[j] - 0.5 * dt);
      yaw_peak = std::max(yaw_peak, std::abs(yaw_rate_unit[j]));
    }
    wobble_unit[j] = envelope[j] * wobble.at(tau[j]);
    wobble_peak = std::max(wobble_peak, wobble_unit[j].norm());
  }
  const double max_tilt_rad = o.max_tilt_deg * kDegToRad;
  double yaw_scale = yaw_peak > 0.0 ? o.yaw_rate_peak_radps / yaw_peak : 0.0;
  double tilt_scale = wobble_peak > 0.0 ? 0.9 * max_tilt_rad / wobble_peak : 0.0;

  auto build = [&] {
    std::vector<Eigen::Quaterniond> q_knots(num_knots);
    double yaw = yaw0;
    for (std::size_t j = 0; j < num_knots; ++j) {
      yaw += yaw_scale * yaw_rate_unit[j] * dt;
      const Eigen::Vector2d w = tilt_scale * wobble_unit[j];
      q_knots[j] = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())) *
                   so3::expMap(Eigen::Vector3d(w.x(), w.y(), 0.0));
    }
    return Trajectory(grid.t0_ns, grid.spacing_ns, q_knots, p_knots);
  };
  // Repair the rotation scales on the spline itself (the cumulative spline smooths the knot rates).
  // The yaw alone is exactly linear in its scale (rotations about z commute), so normalise it first
  // without the wobble; the wobble then adds a little to omega_z (a changing horizontal rotation has
  // a z rate), which the loop takes out by calming the wobble or by rescaling the yaw.
  const double yaw_high = kRepairMargin * o.yaw_rate_peak_radps;
  const double yaw_low = kYawPeakLow * o.yaw_rate_peak_radps;
  const double yaw_aim = 0.5 * (yaw_low + yaw_high);
  const double tilt_high_deg = kRepairMargin * o.max_tilt_deg;
  {
    const double wobble_scale = tilt_scale;
    tilt_scale = 0.0;
    const double yaw_only = measureMotion(build()).yaw_rate_max_radps;
    tilt_scale = wobble_scale;
    if (yaw_only > 0.0) yaw_scale *= yaw_aim / yaw_only;
  }
  const double yaw_only_scale = yaw_scale;
  for (int iteration = 0; iteration < 16; ++iteration) {
    const Trajectory trajectory = build();
    const MotionExtremes m = measureMotion(trajectory);
    const bool yaw_ok = m.yaw_rate_max_radps >= yaw_low && m.yaw_rate_max_radps <= yaw_high;
    const bool tilt_ok = m.tilt_max_deg <= tilt_high_deg;
    if (yaw_ok && tilt_ok) {
      // The position and speed limits hold by construction (convex hull): check that they do.
      const double tol = 1e-9;
      const bool inside =
          (m.p_min_m - free_box.lo).minCoeff() >= -tol && (free_box.hi - m.p_max_m).minCoeff() >= -tol;
      if (!inside || m.speed_max_mps > o.max_speed_mps * (1.0 + 1e-12)) {  // a bug, not bad input
        std::fprintf(stderr, "%s:%d: generatePalvioMotion(seed %llu) broke the region or speed limit\n",
                     __FILE__, __LINE__, static_cast<unsigned long long>(o.seed));
        std::abort();
      }
      return trajectory;
    }
    if (!tilt_ok) tilt_scale *= 0.98 * o.max_tilt_deg / m.tilt_max_deg;
    if (m.yaw_rate_max_radps > yaw_high) {
      // Too much: undo any earlier boost of the yaw first, else the excess is the wobble's.
      if (yaw_scale > yaw_only_scale) {
        yaw_scale = std::max(yaw_only_scale, yaw_scale * yaw_aim / m.yaw_rate_max_radps);
      } else {
        tilt_scale *= 0.7;
      }
    } else if (m.yaw_rate_max_radps < yaw_low && m.yaw_rate_max_radps > 0.0) {
      yaw_scale *= yaw_aim / m.yaw_rate_max_radps;  // the wobble cancelled part of the peak
    }
  }
  throw TrajectoryError("generatePalvioMotion: seed " + std::to_string(o.seed) +
                        ": could not bring the yaw-rate peak and the tilt within their limits");
}

Trajectory trajectoryFromWaypoints(const WaypointsSpec& spec) {
  return fitTrajectory(spec.waypoints, spec.fit);
}

}  // namespace palsim::trajectories
