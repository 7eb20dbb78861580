// A cheap synthetic "palsim sequence" (only the ground-truth files eval-vio reads: groundtruth.tum,
// the EuRoC state csv and a sequence.yaml with td) written by hand from an analytic trajectory, and
// VIO run folders (est.tum, frames.csv, init.csv) made from that truth with known perturbations.
// For the VIO report's known-answer tests (tests/eval/vio_report_test.cpp) and its CLI test.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "trajectories/trajectory_io.h"

namespace palsim::testing {

/// The truth: at rest for kRestS, then along a circle of radius kRadiusM (with a height wave), the
/// speed ramping up by a smoothstep over kRampS to kSpeedMps; yaw along the heading, small roll and
/// pitch waves as functions of the arc length (so constant at rest); slowly drifting biases.
/// Sampled at 200 Hz from kT0Ns for kDurationS, on the IMU clock. td = kTdS.
struct SyntheticTruth {
  static constexpr std::int64_t kT0Ns = 1'000'000'000;
  static constexpr std::int64_t kDtNs = 5'000'000;
  static constexpr double kDurationS = 30;
  static constexpr double kRestS = 2, kRampS = 1, kSpeedMps = 0.8, kRadiusM = 2;
  static constexpr double kTdS = -0.010;

  struct State {
    Eigen::Vector3d p, v, b_g, b_a;
    Eigen::Quaterniond q;
  };

  static std::int64_t endNs() { return kT0Ns + static_cast<std::int64_t>(kDurationS * 1e9); }

  /// Arc length [m] and speed [m/s] at tau seconds after the motion starts.
  static void arc(double tau, double* s, double* speed) {
    if (tau <= 0) {
      *s = *speed = 0;
    } else if (tau < kRampS) {
      const double u = tau / kRampS;
      *speed = kSpeedMps * (3 * u * u - 2 * u * u * u);
      *s = kSpeedMps * kRampS * (u * u * u - 0.5 * u * u * u * u);
    } else {
      *speed = kSpeedMps;
      *s = kSpeedMps * kRampS * 0.5 + kSpeedMps * (tau - kRampS);
    }
  }

  static State at(std::int64_t t_ns) {
    const double t = static_cast<double>(t_ns - kT0Ns) * 1e-9;
    double s = 0, speed = 0;
    arc(t - kRestS, &s, &speed);
    const double phi = s / kRadiusM;
    State x;
    x.p = {kRadiusM * std::cos(phi), kRadiusM * std::sin(phi), 1.2 + 0.2 * std::sin(s / 1.5)};
    x.v = speed * Eigen::Vector3d(-std::sin(phi), std::cos(phi), 0.2 / 1.5 * std::cos(s / 1.5));
    x.q = Eigen::Quaterniond(Eigen::AngleAxisd(phi + std::numbers::pi / 2, Eigen::Vector3d::UnitZ())) *
          Eigen::Quaterniond(Eigen::AngleAxisd(0.08 * std::sin(0.9 * s), Eigen::Vector3d::UnitY())) *
          Eigen::Quaterniond(Eigen::AngleAxisd(0.06 * std::sin(0.5 * s), Eigen::Vector3d::UnitX()));
    x.b_g = {1e-3 * std::sin(0.1 * t), -2e-3 + 5e-4 * t / 30, 1.5e-3};
    x.b_a = {0.02, -0.03 * std::cos(0.05 * t), 0.01 + 0.001 * t};
    return x;
  }

  /// The first 200 Hz sample whose analytic speed exceeds 0.05 m/s (the angular rate, speed / 2 m
  /// plus the small roll/pitch waves, is below 0.05 rad/s there, so the speed decides).
  static std::int64_t firstMotionNs() {
    for (std::int64_t t = kT0Ns; t <= endNs(); t += kDtNs)
      if (at(t).v.norm() > 0.05) return t;
    return -1;
  }

  static std::string num(double v) {
    char buf[40];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
  }

  /// SEQ/groundtruth.tum, SEQ/mav0/state_groundtruth_estimate0/data.csv, SEQ/sequence.yaml.
  static void write(const std::filesystem::path& dir) {
    std::filesystem::create_directories(dir / "mav0/state_groundtruth_estimate0");
    trajectories::PoseList poses;
    std::ofstream csv(dir / "mav0/state_groundtruth_estimate0/data.csv");
    csv << "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z "
           "[], "
           "v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad "
           "s^-1], "
           "b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]\n";
    for (std::int64_t t = kT0Ns; t <= endNs(); t += kDtNs) {
      const State x = at(t);
      poses.push_back({t, x.q, x.p});
      csv << t;
      for (const double v : {x.p.x(), x.p.y(), x.p.z(), x.q.w(), x.q.x(), x.q.y(), x.q.z(), x.v.x(), x.v.y(),
                             x.v.z(), x.b_g.x(), x.b_g.y(), x.b_g.z(), x.b_a.x(), x.b_a.y(), x.b_a.z()})
        csv << "," << num(v);
      csv << "\n";
    }
    trajectories::writeTum((dir / "groundtruth.tum").string(), poses);
    std::ofstream(dir / "sequence.yaml")
        << "# synthetic test sequence (ground truth only)\nname: synthetic\nrig:\n  td_s: " << num(kTdS)
        << "\n";
  }
};

/// A VIO run made from the truth. The estimate's world: p_est = scale (R_world p + t_world),
/// q_est = R_world q, v_est = scale R_world v; biases offset by dbg / dba. Frames at 20 Hz on the IMU
/// clock, anchored so that one lies exactly 0.3 s after the first motion; stamped t_ns = t_imu - td.
struct RunSpec {
  Eigen::Matrix3d R_world = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_world = Eigen::Vector3d::Zero();
  double scale = 1;
  Eigen::Vector3d dbg = Eigen::Vector3d::Zero(), dba = Eigen::Vector3d::Zero();
  std::int64_t init_ns = 0;             ///< t_imu of the (first) init frame: a frame instant
  int window = 10;                      ///< frames in an init window (ending at the init frame)
  std::optional<std::int64_t> fail_ns;  ///< a failed frame (the estimator resets) ...
  std::int64_t reinit_ns = 0;           ///< ... and the re-initialization after it
  bool write_frames = true, write_init = true;
};

struct SyntheticRun {
  static constexpr std::int64_t kFrameDtNs = 50'000'000;

  /// Frame instants (IMU clock) inside the truth.
  static std::vector<std::int64_t> frameTimes() {
    const std::int64_t anchor = SyntheticTruth::firstMotionNs() + 300'000'000;
    std::int64_t t = anchor;
    while (t - kFrameDtNs >= SyntheticTruth::kT0Ns) t -= kFrameDtNs;
    std::vector<std::int64_t> out;
    for (; t <= SyntheticTruth::endNs(); t += kFrameDtNs) out.push_back(t);
    return out;
  }

  /// The estimated state at a frame.
  static SyntheticTruth::State estimate(const RunSpec& r, std::int64_t t_ns) {
    SyntheticTruth::State x = SyntheticTruth::at(t_ns);
    x.p = r.scale * (r.R_world * x.p + r.t_world);
    x.v = r.scale * (r.R_world * x.v);
    x.q = Eigen::Quaterniond(r.R_world) * x.q;
    x.b_g += r.dbg;
    x.b_a += r.dba;
    return x;
  }

  static void write(const RunSpec& r, const std::filesystem::path& dir) {
    using S = SyntheticTruth;
    std::filesystem::create_directories(dir);
    const std::int64_t td_ns = std::llround(S::kTdS * 1e9);
    const std::vector<std::int64_t> times = frameTimes();
    trajectories::PoseList est;
    std::ofstream frames;
    if (r.write_frames) {
      frames.open(dir / "frames.csv");
      frames << "#t_ns,t_imu_ns,status,keyframe,features,features_neg,landmarks,ms_frontend,ms_backend,ms_"
                "total,vx,vy,"
                "vz,ba_x,ba_y,ba_z,bg_x,bg_y,bg_z,td_s\n";
    }
    std::vector<std::int64_t> init_frames = {r.init_ns};
    if (r.fail_ns) init_frames.push_back(r.reinit_ns);
    for (std::size_t j = 0; j < times.size(); ++j) {
      const std::int64_t t = times[j];
      std::string status = "initializing";
      if (t == r.init_ns || (r.fail_ns && t == r.reinit_ns))
        status = "initialized";
      else if (t > r.init_ns && (!r.fail_ns || t < *r.fail_ns || t > r.reinit_ns))
        status = "tracking";
      else if (r.fail_ns && t == *r.fail_ns)
        status = "failed";
      const bool initialized = status == "initialized" || status == "tracking";
      const S::State x = estimate(r, t);
      if (initialized) est.push_back({t, x.q, x.p});
      if (!r.write_frames) continue;
      const int features = 150 + static_cast<int>(j % 7);
      frames << (t - td_ns) << "," << t << "," << status << "," << (j % 4 == 0 ? 1 : 0) << "," << features
             << "," << features / 2 - static_cast<int>(j % 3) << "," << 80 + j % 5 << ","
             << S::num(8 + 0.1 * (j % 10)) << "," << S::num(20.0 + static_cast<double>(j % 13)) << ","
             << S::num(28.5 + 0.1 * (j % 10) + static_cast<double>(j % 13));
      if (initialized) {
        for (const double v : {x.v.x(), x.v.y(), x.v.z(), x.b_a.x(), x.b_a.y(), x.b_a.z(), x.b_g.x(),
                               x.b_g.y(), x.b_g.z(), S::kTdS + 0.0005})
          frames << "," << S::num(v);
      } else {
        frames << ",nan,nan,nan,nan,nan,nan,nan,nan,nan,nan";
      }
      frames << "\n";
    }
    trajectories::writeTum((dir / "est.tum").string(), est);
    if (!r.write_init) return;
    std::ofstream init(dir / "init.csv");
    init << "#init,t_ns,t_imu_ns,px,py,pz,qx,qy,qz,qw,vx,vy,vz,ba_x,ba_y,ba_z,bg_x,bg_y,bg_z\n";
    for (std::size_t k = 0; k < init_frames.size(); ++k) {
      std::size_t last = 0;
      while (times[last] != init_frames[k]) ++last;
      for (std::size_t j = last + 1 - static_cast<std::size_t>(r.window); j <= last; ++j) {
        const S::State x = estimate(r, times[j]);
        init << k << "," << (times[j] - td_ns) << "," << times[j];
        for (const double v :
             {x.p.x(), x.p.y(), x.p.z(), x.q.x(), x.q.y(), x.q.z(), x.q.w(), x.v.x(), x.v.y(), x.v.z(),
              x.b_a.x(), x.b_a.y(), x.b_a.z(), x.b_g.x(), x.b_g.y(), x.b_g.z()})
          init << "," << S::num(v);
        init << "\n";
      }
    }
  }
};

}  // namespace palsim::testing
