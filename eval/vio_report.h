// The ground-truth report of a VIO run: the files a visual-inertial estimator writes into a run
// folder (palsim's own `palsim vio`, or any other that writes the same formats), scored against
// the exact ground truth of the palsim sequence it ran on. eval knows no estimator: everything
// comes from these plain files.
//
// Run folder RUN (times: int64 ns; t_imu = t_image + td, DESIGN.md §2):
//   est.tum     required. "t_s tx ty tz qx qy qz qw" (TUM order), T_world_body with world z up and
//               gravity aligned, stamped on the IMU clock, one pose per processed camera frame once
//               initialized; '#' lines are comments. No poses at all (never initialized) is not an
//               error: the trajectory sections say "not available".
//   frames.csv  optional. Header "#t_ns,t_imu_ns,status,keyframe,features,features_neg,landmarks,
//               ms_frontend,ms_backend,ms_total,vx,vy,vz,ba_x,ba_y,ba_z,bg_x,bg_y,bg_z,td_s", one row
//               per camera frame. Columns are found by their header name (any order); every name
//               above is required, further columns are ignored (the format may grow). t_ns = image
//               stamp, t_imu_ns = t_ns + td (both strictly increasing); status one of initializing,
//               initialized (the frame at which an initialization succeeded), tracking, failed
//               (failure detected, the estimator resets); keyframe 0/1; features = tracked features,
//               features_neg = those of them with bearing z < 0 (0 <= features_neg <= features);
//               landmarks = landmarks of the window with a depth; ms_* = time of the stages (>= 0 or
//               nan); v (world, m/s), b_a (m/s^2), b_g (rad/s), td_s (s): the estimate at that frame,
//               nan while not initialized.
//               Optional columns, read when the header has them: ex_px,ex_py,ex_pz,ex_qx,ex_qy,ex_qz,
//               ex_qw = the estimated T_body_cam at that frame (p_body_cam, then q_body_cam in Eigen's
//               x, y, z, w order; all seven numbers with a unit quaternion, or all seven nan when the
//               frame has no state), read only when all seven are there (else the extrinsic is "not
//               available" and the report says which are missing); message = why a frame failed or
//               was skipped, or why an initialization did not succeed (free text without commas, "-"
//               for none; an empty field is an error).
//   init.csv    optional. Header "#init,t_ns,t_imu_ns,px,py,pz,qx,qy,qz,qw,vx,vy,vz,ba_x,ba_y,ba_z,
//               bg_x,bg_y,bg_z" (by name as above, all finite), one row per frame of an
//               initialization window as estimated at the moment the initialization succeeded; init =
//               0 for the first, 1, 2, ... for re-initializations after failures (each init's rows
//               together, t_imu_ns increasing within it, inits in increasing order).
// A bad file is an EvalError "FILE: line N: column 'c': what was expected" (or "FILE: line N: ..."
// for a wrong column count, "FILE: ..." for a missing header or required column).
//
// Sequence folder SEQ: groundtruth.tum (T_world_body, 200 Hz, IMU clock; the trajectory's ground
// truth, read as `palsim eval` reads it), mav0/state_groundtruth_estimate0/data.csv (EuRoC state:
// p, q, v, true gyro and accelerometer biases; read with readGroundTruthStates and interpolated to
// the instants of the estimate), and, for the online calibration, the true td and T_body_cam of
// sequence.yaml or calib/ / cam0/sensor.yaml (sequenceTd, sequenceTBodyCam).
//
// What is scored (t0 = the first ground-truth stamp: every time in the report is in seconds from it):
//  - Trajectory: trajectories::evaluate of est.tum against groundtruth.tum with options.trajectory
//    (posyaw alignment; RPE pooled over all pairs, lengths from the whole ground truth).
//  - First motion: the first ground-truth state with speed > motion_speed_mps (0.05 m/s) or angular
//    rate > motion_rate_radps (0.05 rad/s), the rate taken from the orientations of consecutive
//    states (angle(q_k^-1 q_k+1) / dt).
//  - Each initialization of init.csv, at its init frame (the window's last row, t_init = its t_imu):
//      time to initialize = t_init - first motion [s] (and, for a re-initialization, t_init - the
//        last failed frame of frames.csv before it);
//      gravity error = angle between R_est^T e_z and R_gt^T e_z at the init frame [deg] (the body's
//        "up" in both; this is the roll/pitch error and is blind to yaw);
//      scale error = s - 1 [%], s the Umeyama sim3 scale fitting p_est ≈ s R p_gt + t over the
//        window's positions (so an estimate 3 % too large gives +3 %). NaN when the window is
//        degenerate: fewer than 3 rows, or ground-truth positions within min_window_spread_m (RMS
//        about their centroid) of each other;
//      velocity error = RMS over the window of |v_gt - R v_est| after a posyaw alignment R of the
//        window's positions. A window whose ground truth spans less than min_window_spread_m in xy
//        cannot fix a yaw; R is then the yaw of R_gt R_est^T at the init frame (stated in the report);
//      gyro / accelerometer bias error = |b_est - b_gt| at the init frame.
//  - Over time, per est.tum pose: gravity error as above; scale drift = the sim3 scale (as above) of
//    the poses of the sliding window (t - scale_window_s, t] (10 s; windows whose ground truth spreads
//    less than min_scale_window_spread_m are skipped). Per frames.csv row: velocity error
//    |v_gt - R_gt_est v_est| with the global alignment's rotation, bias errors, features, landmarks,
//    the negative-plane share, stage times (mean, median, p99 nearest rank, a histogram of ms_total);
//    failures and (re-)initializations are counted and marked in every time plot.
//  - Failures (frames.csv): per failed frame its time, row and message; per initialized frame the
//    failure it recovers from (the last one since the previous initialization) and how long after.
//  - Segments: est.tum split at the failed frames (segment k: the poses after failure k - 1 up to
//    failure k; a pose at a failure's instant belongs to the segment it ends), i.e. the trajectory of
//    each (re-)initialization until the next failure. Each segment is scored by
//    trajectories::evaluate with options.trajectory on its poses ALONE: its ATE comes from its own
//    alignment, so a restart in a new world does not count against it; its length is the ground
//    truth's path over its matched poses. Needs frames.csv (without it the failures are unknown).
//  - Online calibration, per frame with a state: td error = td_s - true td [ms]; with the ex_*
//    columns and a known true T_body_cam: rotation error = angle of q_true^-1 q_est [deg] and
//    translation error = |p_est - p_true| [mm]. For each: the final (last) and largest error, whether
//    the estimate changes at all during the run (a calibration held fixed still reports its constant
//    error), and the convergence time: the first frame (s from t0) from which |error| stays below
//    td_converged_ms / ex_rot_converged_deg / ex_trans_converged_mm (1 ms, 0.1 deg, 5 mm) for the
//    rest of the run; NaN when the last frame is not below.
// Note: an estimator that restarts in a new world after a failure is still aligned once, globally,
// as the paper's numbers are; its post-failure errors then include the jump. The segments' ATE is
// the score without it.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "eval/plot.h"
#include "eval/sequence_files.h"
#include "eval/sequence_truth.h"
#include "trajectories/metrics.h"

namespace palsim::eval {

enum class VioFrameStatus { kInitializing, kInitialized, kTracking, kFailed, kSkipped };
/// "initializing", "initialized", "tracking", "failed", "skipped" (no state: the estimator left
/// the frame out, e.g. over an IMU gap).
const char* toString(VioFrameStatus status);

/// One row of frames.csv (see the top).
struct VioFrame {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::int64_t t_ns = 0;      ///< image stamp, camera clock
  std::int64_t t_imu_ns = 0;  ///< t_ns + td, IMU clock
  VioFrameStatus status = VioFrameStatus::kInitializing;
  bool keyframe = false;
  int features = 0;      ///< tracked features
  int features_neg = 0;  ///< of them with bearing z < 0
  int landmarks = 0;     ///< landmarks of the window with a depth
  double ms_frontend = kNaN, ms_backend = kNaN, ms_total = kNaN;
  Eigen::Vector3d v_world = Eigen::Vector3d::Constant(kNaN);  ///< m/s, world
  Eigen::Vector3d b_a = Eigen::Vector3d::Constant(kNaN);      ///< m/s^2
  Eigen::Vector3d b_g = Eigen::Vector3d::Constant(kNaN);      ///< rad/s
  double td_s = kNaN;
  /// The estimated T_body_cam (columns ex_px..ex_qw); NaN when the frame has no state or the file
  /// has not all seven columns.
  Eigen::Vector3d p_body_cam = Eigen::Vector3d::Constant(kNaN);
  Eigen::Quaterniond q_body_cam = Eigen::Quaterniond(kNaN, kNaN, kNaN, kNaN);
  std::string message;  ///< column 'message' ("-" reads as empty); empty without the column
};

/// Which optional columns a frames.csv has.
struct VioFramesColumns {
  bool message = false;
  bool extrinsic = false;      ///< all seven of ex_px,ex_py,ex_pz,ex_qx,ex_qy,ex_qz,ex_qw
  std::string extrinsic_note;  ///< why not, when not (none or only some of them are there)
};

/// One row of init.csv (see the top).
struct VioInitFrame {
  int init = 0;
  std::int64_t t_ns = 0, t_imu_ns = 0;
  Eigen::Vector3d p_world_body = Eigen::Vector3d::Zero();
  Eigen::Quaterniond q_world_body = Eigen::Quaterniond::Identity();
  Eigen::Vector3d v_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d b_a = Eigen::Vector3d::Zero();
  Eigen::Vector3d b_g = Eigen::Vector3d::Zero();
};

/// Readers of the run files (format and errors at the top). `columns`, when given, receives which
/// optional columns frames.csv has.
std::vector<VioFrame> readVioFramesCsv(const std::string& path, VioFramesColumns* columns = nullptr);
std::vector<VioInitFrame> readVioInitCsv(const std::string& path);

struct VioReportOptions {
  /// ATE / RPE of est.tum (posyaw, max_dt 20 ms, RPE at 10..50 %). est_time_offset_ns also applies
  /// to the per-pose scores (for an est.tum on the camera clock).
  trajectories::EvalOptions trajectory;
  double motion_speed_mps = 0.05;   ///< first motion: speed above this ...
  double motion_rate_radps = 0.05;  ///< ... or angular rate above this
  /// Init windows: RMS spread of the ground-truth positions [m] below which the scale is not scored
  /// (and, of the xy positions, below which the velocity's yaw comes from the orientations).
  double min_window_spread_m = 0.01;
  double scale_window_s = 10;              ///< sliding window of the scale drift [s]
  double min_scale_window_spread_m = 0.1;  ///< scale-drift windows spreading less are skipped [m]
  double timing_bin_ms = 0;                ///< ms_total histogram bin; 0 = automatic (40 bins up to p99.5)
  /// Online calibration: an error has converged from the first frame after which its magnitude
  /// stays below this for the rest of the run (td [ms], extrinsic rotation [deg], translation [mm]).
  double td_converged_ms = 1;
  double ex_rot_converged_deg = 0.1;
  double ex_trans_converged_mm = 5;
  /// The trajectory's file name inside the run folder (`palsim vio --out NAME.tum` may rename it).
  std::string est_file = "est.tum";

  /// EvalError naming the field (and trajectory.validate()'s message).
  void validate() const;
};

/// The scores of one initialization (one init of init.csv).
struct VioInitScore {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  int init = 0;
  std::size_t window_frames = 0;
  std::int64_t t_init_ns = 0;          ///< t_imu of the window's last row (the init frame)
  double time_to_init_s = kNaN;        ///< t_init - first motion; NaN when the truth never moves
  double time_since_failure_s = kNaN;  ///< t_init - the last failed frame before it (frames.csv)
  double gravity_err_deg = kNaN;       ///< roll/pitch error at the init frame
  double scale_err_pct = kNaN;         ///< sim3 scale - 1 of the window; NaN when degenerate
  double window_spread_m = kNaN;       ///< RMS distance of the window's gt positions from their centroid
  double velocity_err_rms_mps = kNaN;  ///< RMS over the window after the window's yaw alignment
  std::string velocity_alignment;      ///< "posyaw" or "orientation" (see the top)
  double bg_err_radps = kNaN;          ///< |b_g est - true| at the init frame
  double ba_err_mps2 = kNaN;           ///< |b_a est - true| at the init frame
  std::string note;                    ///< why a score is NaN, when one is
};

/// The per-frame truth and errors of one frames.csv row (same index as VioRunScore::frames).
struct VioFrameScore {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  bool has_truth = false;  ///< t_imu inside the ground truth
  Eigen::Vector3d b_g_true = Eigen::Vector3d::Constant(kNaN), b_a_true = Eigen::Vector3d::Constant(kNaN);
  double velocity_err_mps = kNaN;  ///< |v_gt - R_gt_est v_est| (global alignment); NaN when not initialized
  double bg_err_radps = kNaN, ba_err_mps2 = kNaN;
  /// Online calibration (NaN without a state or a known truth): td_s - true td [ms]; the angle of
  /// q_true^-1 q_est [deg] and |p_est - p_true| [mm] of T_body_cam.
  double td_err_ms = kNaN, ex_rot_err_deg = kNaN, ex_trans_err_mm = kNaN;
};

/// A failed frame of frames.csv.
struct VioFailure {
  std::size_t frame = 0;  ///< its row in frames.csv (0 = the first data row)
  std::int64_t t_imu_ns = 0;
  std::string message;  ///< why, when the file says (column 'message')
};

/// An initialization of frames.csv (a frame with status "initialized").
struct VioInitEvent {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::size_t frame = 0;
  std::int64_t t_imu_ns = 0;
  /// The failure it recovers from: the last one after the previous initialization (index into
  /// VioRunScore::failure_events); empty for the first initialization.
  std::optional<std::size_t> after_failure;
  double since_failure_s = kNaN;  ///< t_imu - that failure's t_imu
};

/// One stretch of est.tum between failures, scored on its own (see the top).
struct VioSegment {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::size_t first_pose = 0, poses = 0;      ///< est.tum poses [first_pose, first_pose + poses)
  std::int64_t t_start_ns = 0, t_end_ns = 0;  ///< its first and last pose, IMU clock
  std::optional<std::size_t> ended_by;        ///< the failure that ends it; empty: the run's end
  bool ate_available = false;
  std::string note;                ///< why not, when not
  std::size_t matched = 0;         ///< poses with a ground-truth pose within max_dt
  double length_m = kNaN;          ///< ground-truth path length over the matched poses
  trajectories::ErrorStats ate_m;  ///< after the segment's own alignment
};

/// How an online-calibrated quantity (td, or the rotation or translation of T_body_cam) converges
/// to the sequence's truth over the frames that have an estimate.
struct VioCalibConvergence {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  bool available = false;     ///< some frame has an estimate and the truth is known
  std::string note;           ///< why not, when not
  bool estimated = false;     ///< the estimate changes during the run (false: held fixed)
  std::size_t frames = 0;     ///< frames with an error
  double final_err = kNaN;    ///< at the last of them (td: signed, est - true)
  double max_abs_err = kNaN;  ///< largest magnitude
  double threshold = kNaN;    ///< the options' convergence threshold
  /// Seconds from t0 of the first frame from which |error| < threshold at every later frame; NaN
  /// when the last frame's error is not below it.
  double converged_s = kNaN;
};

/// Mean, median and 99th percentile (nearest rank) of a stage's time over the frames that have one.
struct TimingStats {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::size_t count = 0;
  double mean = kNaN, median = kNaN, p99 = kNaN, max = kNaN;
};

/// Everything scoreVioRun found; writeVioReport writes it.
struct VioRunScore {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  std::string seq_dir, run_dir;
  VioReportOptions options;
  std::string gt_path, states_path;  ///< the ground-truth files read
  std::size_t gt_poses = 0, gt_states = 0;
  std::int64_t t0_ns = 0;                       ///< the first ground-truth stamp: report times are from here
  std::int64_t t_end_ns = 0;                    ///< the last ground-truth stamp
  std::optional<std::int64_t> first_motion_ns;  ///< see the top; empty when the truth never moves
  std::optional<SequenceTd> td_true;            ///< the sequence's td, when it states one
  std::optional<SequenceTBodyCam> T_body_cam_true;  ///< the sequence's extrinsic, when it states one

  // est.tum
  std::string est_path;
  std::size_t est_poses = 0;
  bool trajectory_available = false;
  std::string trajectory_note;  ///< why not, when not
  trajectories::EvalResult trajectory;
  std::vector<std::int64_t> pose_t_ns;  ///< est.tum stamps on the IMU clock that have ground truth
  std::vector<double> gravity_err_deg;  ///< per pose_t_ns
  trajectories::ErrorStats gravity_err_deg_stats;
  std::vector<std::int64_t> scale_drift_t_ns;  ///< end of each scored window
  std::vector<double> scale_drift_pct;         ///< its sim3 scale - 1 [%]
  double scale_drift_max_abs_pct = kNaN;

  // frames.csv
  std::string frames_path;
  bool frames_available = false;
  std::string frames_note;
  std::vector<VioFrame> frames;
  std::vector<VioFrameScore> frame_scores;
  std::size_t keyframes = 0, initialized_frames = 0, failures = 0, initializations = 0;
  trajectories::ErrorStats velocity_err_mps;  ///< over the initialized frames with truth
  trajectories::ErrorStats bg_err_radps, ba_err_mps2;
  double bg_err_final_radps = kNaN, ba_err_final_mps2 = kNaN;    ///< at the last initialized frame
  double td_final_s = kNaN;                                      ///< the last finite td_s estimate
  VioFramesColumns columns;                                      ///< the optional columns frames.csv has
  std::vector<VioFailure> failure_events;                        ///< every failed frame, in order
  std::vector<VioInitEvent> init_events;                         ///< every initialized frame, in order
  VioCalibConvergence td_convergence;                            ///< td [ms] (needs the sequence's td)
  VioCalibConvergence ex_rot_convergence, ex_trans_convergence;  ///< T_body_cam [deg], [mm]
  double features_mean = kNaN, landmarks_mean = kNaN;
  double negative_plane_pct = kNaN;  ///< sum features_neg / sum features
  TimingStats ms_frontend, ms_backend, ms_total;

  // init.csv
  std::string init_path;
  bool init_available = false;
  std::string init_note;
  std::vector<VioInitScore> inits;

  // est.tum split at the failures of frames.csv
  bool segments_available = false;
  std::string segments_note;
  std::vector<VioSegment> segments;

  /// Every number as a printable table (ends with '\n').
  std::string table() const;
  /// `palsim eval`'s summary line extended (keys in this order, %.6g, "nan" when undefined):
  ///   ATE_m RPEt_pct RPEr_deg_per_m                        as `palsim eval`
  ///   init_s grav_err_deg scale_err_pct init_vel_err_mps    the FIRST initialization
  ///   init_bg_err_radps init_ba_err_mps2                    (init 0 of init.csv)
  ///   inits failures                                        counts (frames.csv, else init.csv)
  ///   vel_err_mps grav_err_rmse_deg scale_drift_pct         over the run: rmse, rmse, max |.|
  ///   ms_total_mean                                         frames.csv
  std::string summaryLine() const;
  /// Every number (and the per-frame series) as JSON; NaN is null. Its "summary" holds the summary
  /// line's keys, then td_err_final_ms td_converged_s ex_rot_err_final_deg ex_rot_converged_s
  /// ex_trans_err_final_mm ex_trans_converged_s (the online calibration, see the top). The pictures
  /// are drawn from it alone: "trajectory" carries trajectoryJson's per-pose positions and per-pair
  /// RPE errors (times from t0), "ground_truth" t_end_s, and "series"/"frames" per frames.csv row
  /// t_s, status, the errors, features, features_neg, landmarks, ms_frontend, ms_backend, ms_total,
  /// td_s and the biases b_g_radps, b_g_true_radps, b_a_mps2, b_a_true_mps2 ([x, y, z] each).
  nlohmann::ordered_json toJson() const;
};

/// Reads SEQ's ground truth and RUN's files and scores them (see the top). EvalError for a missing or
/// bad ground truth, a missing est.tum, or a bad run file; options.validate() first.
VioRunScore scoreVioRun(const std::string& seq_dir, const std::string& run_dir,
                        const VioReportOptions& options);
/// The same with the default options (an overload rather than a default argument: GCC 12 at -O3
/// warns about the temporary's vector member otherwise).
VioRunScore scoreVioRun(const std::string& seq_dir, const std::string& run_dir);

/// Writes the report folder out_dir: report.json (toJson), index.html (the table, a "Failures and
/// segments" section and every picture), and the pictures, drawn by the plotting script (plot.h) from
/// that report.json: trajectory.png (top view + ATE over time, as `palsim eval --plot`), rpe.png (RPE
/// per pair as boxplots per length), biases.png (estimated vs true, per axis), errors.png (velocity,
/// gravity and scale drift over time), features.png (features, landmarks, negative-plane share),
/// timing.png (histograms of the stage times per frame and their statistics), online.png (td
/// estimate vs truth, extrinsic rotation and translation errors over time; drawn when td or
/// T_body_cam moves during the run or differs from the truth by more than 1/1000 of its convergence
/// threshold); a picture whose data is not available (or, for online.png, that would show nothing)
/// is left out and index.html says why. Every file, pictures included, is written into
/// out_dir + ".tmp-<pid>", which then replaces out_dir (the previous one moved to out_dir +
/// ".old-<pid>" and removed): a failure (of the script too: EvalError with its message) leaves no
/// out_dir that looks complete. An existing out_dir is replaced only when it is empty or holds a
/// report (report.json or index.html); anything else is an EvalError, so a wrong --out never deletes
/// a folder.
void writeVioReport(const VioRunScore& score, const std::string& out_dir, const PlotScript& plots);

}  // namespace palsim::eval
