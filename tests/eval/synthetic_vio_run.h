// A cheap synthetic "palsim sequence" (only the ground-truth files eval-vio reads: groundtruth.tum,
// the EuRoC state csv and a sequence.yaml with td and T_body_cam) written by hand from an analytic
// trajectory, and VIO run folders (est.tum, frames.csv, init.csv) made from that truth with known
// perturbations. For the VIO report's known-answer tests (tests/eval/vio_report_test.cpp) and its CLI test.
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

  /// The rig's camera-IMU extrinsic (rig.T_body_cam of sequence.yaml): the optical axis along body
  /// +y, turned 0.1 rad about it, a few centimetres off the IMU.
  static Eigen::Isometry3d bodyCam() {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = (Eigen::AngleAxisd(-std::numbers::pi / 2, Eigen::Vector3d::UnitX()) *
                  Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitZ()))
                     .toRotationMatrix();
    T.translation() = Eigen::Vector3d(0.05, -0.02, 0.1);
    return T;
  }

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

  /// SEQ/groundtruth.tum, SEQ/mav0/state_groundtruth_estimate0/data.csv, SEQ/sequence.yaml (rig:
  /// td_s, and T_body_cam when with_extrinsic).
  static void write(const std::filesystem::path& dir, bool with_extrinsic = true) {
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
    std::ofstream yaml(dir / "sequence.yaml");
    yaml << "# synthetic test sequence (ground truth only)\nname: synthetic\nrig:\n  td_s: " << num(kTdS)
         << "\n";
    if (with_extrinsic) {
      yaml << "  T_body_cam: [";
      for (int i = 0; i < 16; ++i) yaml << (i ? ", " : "") << num(bodyCam().matrix()(i / 4, i % 4));
      yaml << "]\n";
    }
  }
};

/// A VIO run made from the truth. The estimate's world: p_est = scale (R_world p + t_world),
/// q_est = R_world q, v_est = scale R_world v; biases offset by dbg / dba. Frames at 20 Hz on the IMU
/// clock, anchored so that one lies exactly 0.3 s after the first motion; stamped t_ns = t_imu - td.
/// After each restart (a failure and the re-initialization after it) the estimate lives in the
/// restart's own world, its positions shifted by +-z_noise_m along z (alternating with the frame's
/// index). td_s = truth + td_err0_s * decay, T_body_cam = the truth rotated by ex_rot_err0_deg * decay
/// about kExRotAxis and shifted by ex_trans_err0_m * decay along kExTransDir, with
/// decay = exp(-(t_imu - init_ns) / calib_tau_s) from the first init on (1 when calib_tau_s = 0).
struct RunSpec {
  struct Restart {
    std::int64_t fail_ns = 0;                               ///< a failed frame (the estimator resets) ...
    std::int64_t reinit_ns = 0;                             ///< ... and the re-initialization after it
    Eigen::Matrix3d R_world = Eigen::Matrix3d::Identity();  ///< the estimate's world from then on
    Eigen::Vector3d t_world = Eigen::Vector3d::Zero();
    double z_noise_m = 0;
    std::string message = "too few features";  ///< the failed frame's message (write_message)
  };
  Eigen::Matrix3d R_world = Eigen::Matrix3d::Identity();
  Eigen::Vector3d t_world = Eigen::Vector3d::Zero();
  double scale = 1;
  Eigen::Vector3d dbg = Eigen::Vector3d::Zero(), dba = Eigen::Vector3d::Zero();
  std::int64_t init_ns = 0;       ///< t_imu of the (first) init frame: a frame instant
  int window = 10;                ///< frames in an init window (ending at the init frame)
  std::vector<Restart> restarts;  ///< in time order, each after the previous re-initialization
  bool write_frames = true, write_init = true;
  /// Optional frames.csv columns: 'message' (the restart's message on failed frames, "no parallax"
  /// while initializing, "-" otherwise) and ex_px..ex_qw.
  bool write_message = false, write_extrinsic = false;
  double td_err0_s = 0.0005, ex_rot_err0_deg = 0, ex_trans_err0_m = 0, calib_tau_s = 0;
};

struct SyntheticRun {
  static constexpr std::int64_t kFrameDtNs = 50'000'000;
  static Eigen::Vector3d exRotAxis() { return Eigen::Vector3d(1, 2, -1).normalized(); }
  static Eigen::Vector3d exTransDir() { return Eigen::Vector3d(0.6, 0, 0.8); }

  /// Frame instants (IMU clock) inside the truth.
  static std::vector<std::int64_t> frameTimes() {
    const std::int64_t anchor = SyntheticTruth::firstMotionNs() + 300'000'000;
    std::int64_t t = anchor;
    while (t - kFrameDtNs >= SyntheticTruth::kT0Ns) t -= kFrameDtNs;
    std::vector<std::int64_t> out;
    for (; t <= SyntheticTruth::endNs(); t += kFrameDtNs) out.push_back(t);
    return out;
  }

  /// Restarts whose failure lies before t_ns: 0 in the first segment, k after the k-th failure.
  static std::size_t segmentOf(const RunSpec& r, std::int64_t t_ns) {
    std::size_t k = 0;
    while (k < r.restarts.size() && r.restarts[k].fail_ns < t_ns) ++k;
    return k;
  }

  /// The z offset of the frame with index j of frameTimes() in segment k (0 in the first).
  static double zNoise(const RunSpec& r, std::size_t k, std::size_t j) {
    return k == 0 ? 0.0 : (j % 2 == 0 ? 1.0 : -1.0) * r.restarts[k - 1].z_noise_m;
  }

  /// The estimated state at frame j of frameTimes().
  static SyntheticTruth::State estimate(const RunSpec& r, std::size_t j) {
    const std::int64_t t_ns = frameTimes()[j];
    const std::size_t k = segmentOf(r, t_ns);
    const Eigen::Matrix3d& R = k == 0 ? r.R_world : r.restarts[k - 1].R_world;
    const Eigen::Vector3d& t = k == 0 ? r.t_world : r.restarts[k - 1].t_world;
    SyntheticTruth::State x = SyntheticTruth::at(t_ns);
    x.p = r.scale * (R * (x.p + zNoise(r, k, j) * Eigen::Vector3d::UnitZ()) + t);
    x.v = r.scale * (R * x.v);
    x.q = Eigen::Quaterniond(R) * x.q;
    x.b_g += r.dbg;
    x.b_a += r.dba;
    return x;
  }

  /// The calibration errors' decay factor at t_ns (see RunSpec).
  static double decay(const RunSpec& r, std::int64_t t_ns) {
    return r.calib_tau_s > 0 ? std::exp(-static_cast<double>(t_ns - r.init_ns) * 1e-9 / r.calib_tau_s) : 1.0;
  }

  /// The estimated T_body_cam at t_ns.
  static Eigen::Isometry3d bodyCamEstimate(const RunSpec& r, std::int64_t t_ns) {
    const Eigen::Isometry3d T_true = SyntheticTruth::bodyCam();
    Eigen::Isometry3d T = T_true;
    const double d = decay(r, t_ns);
    T.linear() =
        T_true.linear() *
        Eigen::AngleAxisd(r.ex_rot_err0_deg * d * std::numbers::pi / 180, exRotAxis()).toRotationMatrix();
    T.translation() = T_true.translation() + r.ex_trans_err0_m * d * exTransDir();
    return T;
  }

  static std::string status(const RunSpec& r, std::int64_t t) {
    if (t == r.init_ns) return "initialized";
    for (const RunSpec::Restart& x : r.restarts) {
      if (t == x.reinit_ns) return "initialized";
      if (t == x.fail_ns) return "failed";
      if (t > x.fail_ns && t < x.reinit_ns) return "initializing";
    }
    return t > r.init_ns ? "tracking" : "initializing";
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
                "vz,ba_x,ba_y,ba_z,bg_x,bg_y,bg_z,td_s"
             << (r.write_extrinsic ? ",ex_px,ex_py,ex_pz,ex_qx,ex_qy,ex_qz,ex_qw" : "")
             << (r.write_message ? ",message" : "") << "\n";
    }
    std::vector<std::int64_t> init_frames = {r.init_ns};
    for (const RunSpec::Restart& x : r.restarts) init_frames.push_back(x.reinit_ns);
    for (std::size_t j = 0; j < times.size(); ++j) {
      const std::int64_t t = times[j];
      const std::string st = status(r, t);
      const bool initialized = st == "initialized" || st == "tracking";
      const S::State x = estimate(r, j);
      if (initialized) est.push_back({t, x.q, x.p});
      if (!r.write_frames) continue;
      const int features = 150 + static_cast<int>(j % 7);
      frames << (t - td_ns) << "," << t << "," << st << "," << (j % 4 == 0 ? 1 : 0) << "," << features << ","
             << features / 2 - static_cast<int>(j % 3) << "," << 80 + j % 5 << ","
             << S::num(8 + 0.1 * (j % 10)) << "," << S::num(20.0 + static_cast<double>(j % 13)) << ","
             << S::num(28.5 + 0.1 * (j % 10) + static_cast<double>(j % 13));
      if (initialized) {
        for (const double v : {x.v.x(), x.v.y(), x.v.z(), x.b_a.x(), x.b_a.y(), x.b_a.z(), x.b_g.x(),
                               x.b_g.y(), x.b_g.z(), S::kTdS + r.td_err0_s * decay(r, t)})
          frames << "," << S::num(v);
      } else {
        frames << ",nan,nan,nan,nan,nan,nan,nan,nan,nan,nan";
      }
      if (r.write_extrinsic) {
        const Eigen::Isometry3d T = bodyCamEstimate(r, t);
        const Eigen::Quaterniond q(T.linear());
        for (const double v :
             {T.translation().x(), T.translation().y(), T.translation().z(), q.x(), q.y(), q.z(), q.w()})
          frames << "," << (initialized ? S::num(v) : std::string("nan"));
      }
      if (r.write_message) {
        std::string m = "-";
        if (st == "initializing") m = "no parallax";
        for (const RunSpec::Restart& restart : r.restarts)
          if (t == restart.fail_ns) m = restart.message;
        frames << "," << m;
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
        const S::State x = estimate(r, j);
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
