// The VIO pipeline: front end -> initialization -> sliding-window optimization with
// marginalization, fed IMU samples and images in time order (DESIGN.md §7).
//
// Per image (addImage):
//  1. The front end tracks features (vio/frontend); the IMU between the previous frame and this one
//     is pre-integrated (vio/imu) on the IMU clock, t_imu = t_image + td.
//  2. Before initialization the window fills with frames; once it holds window_size + 1 frames,
//     vio/init tries vision-only SfM on bearings + visual-inertial alignment on it. Failure is an
//     answer: the window slides on and the next frame tries again.
//  3. Initialized: new landmarks are triangulated from the window's poses (anchored at their first
//     window frame, inverse distance along the anchor bearing), then the window is optimized with
//     Ceres: the marginalization prior, the IMU factors between consecutive frames, and the
//     tangent-plane bearing factors (vio/backend), a fixed iteration budget (never seconds), one
//     solver thread, so reruns are byte-identical. The free gauge (position and yaw) is held by
//     moving the solution back onto the oldest frame's previous position and yaw after each solve.
//  4. Landmarks with a non-positive or implausible depth, or an observation whose angular error
//     exceeds the threshold, are removed (and their tracks ignored from then on).
//  5. Failure detection: biases or velocity beyond bounds, too few landmarks, a jump in position or
//     orientation -> the window is reset, the frame reports kFailed with the reason, and
//     initialization starts again; the trajectory carries on from the last good pose (the new world
//     is placed on the last good position and yaw).
//  6. The window slides: when the second-newest frame has enough rotation-compensated parallax to
//     the frame before it (or too few features in common), it is a keyframe and the oldest frame is
//     marginalized into the prior (Schur complement); otherwise the second-newest frame is dropped
//     (its visual observations discarded, its IMU interval merged into the newest's).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "sim/camera/camera.h"
#include "sim/io/euroc.h"
#include "vio/frontend/tracker.h"
#include "vio/imu/preintegration.h"
#include "vio/init/initializer.h"

namespace ceres {
class Manifold;
}

namespace palsim::vio {

struct EstimatorOptions {
  TrackerOptions tracker;
  InitOptions init;              ///< its g_norm is ignored: g_norm below serves the whole estimator
  ImuNoise imu_noise;            ///< continuous-time densities (Kalibr units)
  /// The IMU's measurement ranges (0 = not known): a sample with an axis at 0.999 of its range or
  /// beyond is taken as clipped. An IMU interval with a clipped sample weighs saturated_imu_weight
  /// times its information in the window (vision then decides that stretch), and a failure in a
  /// window with clipped samples says so.
  double gyro_saturation_radps = 0;
  double accel_saturation_mps2 = 0;
  double saturated_imu_weight = 1e-4;
  double g_norm = 9.81;          ///< |g| [m/s²]
  int window_size = 10;          ///< keyframes in the window (plus the newest frame)
  /// At most this many frames per second go to the back end (VINS-Mono's and LF-VIO's `freq`, with
  /// their rule: frame k goes when round(n / (t_k - t_ref)) <= rate, n the frames sent since t_ref,
  /// which restarts whenever the achieved rate is within 1 % of the target; the first image starts
  /// the count and is not sent). Every image is still tracked; the others report kSkipped. 0 = all.
  double backend_rate_hz = 0;
  /// Second-newest frame is a keyframe when the mean rotation-compensated parallax of its features
  /// to the frame before it reaches this [deg], or fewer than keyframe_min_common features are common.
  double keyframe_parallax_deg = 1.0;
  int keyframe_min_common = 50;
  /// Before initialization a keyframe also needs this much time since the previous one [s], so the
  /// window the alignment sees spans window_size times it (1 s by default; 11 frames of fast motion
  /// at 30 Hz, 0.37 s, left the scale 20 % off on a test sequence).
  double init_keyframe_spacing_s = 0.1;
  double bearing_sigma_deg = 0.02;   ///< the tracker's bearing noise (measured), whitens the bearing factor
  double loss_scale_sigma = 2.0;     ///< Cauchy loss scale, in units of bearing_sigma
  /// Solver budget per frame (iterations, never seconds). The window starts each frame from the last
  /// solution, so few iterations suffice: 2 was as accurate as 4 on the default sequences (ATE 3.6 vs
  /// 4.6 mm on the 60 s one, 13.3 vs 12.9 mm on id01; vio/README.md) at 0.6 of the solve time.
  int max_iterations = 2;
  /// Budget of the first solve after an initialization, which starts from the alignment's estimate.
  int init_max_iterations = 8;
  /// An IMU interval is re-integrated when its start frame's gyro bias moved so far that the first-
  /// order correction rotates the interval by more than this [rad] (vio/imu needsRepropagation).
  double repropagate_threshold_rad = 1e-3;
  double triangulation_min_parallax_deg = 1.0;
  double outlier_threshold_deg = 0.3;  ///< angular error of an observation after the solve
  double min_depth_m = 0.1, max_depth_m = 200;
  // Failure detection.
  double max_acc_bias = 2.0;    ///< |b_a| [m/s²]
  double max_gyro_bias = 0.5;   ///< |b_g| [rad/s]
  double max_speed = 20;        ///< |v| [m/s]
  double max_jump_m = 1.0;      ///< position change of the newest frame in one frame [m]
  double max_jump_deg = 30;     ///< orientation change beyond the IMU's prediction in one frame [deg]
  int min_landmarks = 10;       ///< landmarks with depth in the window
  /// Online time offset: td is a state of the window, each observation moved along its bearing
  /// rate to the state's time (visual_factor.h); it may move at most max_td_change_s from the td
  /// given (a bound of the solve; callers feed IMU samples this far ahead of t_image + td).
  bool estimate_td = false;
  double max_td_change_s = 0.05;
  /// Online extrinsic: T_body_cam (rotation and translation) is a state of the window, refined from
  /// the given one.
  bool estimate_extrinsic = false;
  /// VINS's estimate_extrinsic 2, "no prior": the given R_body_cam is no calibration. Before the
  /// initialization, R_body_cam is solved from paired rotations (vision between consecutive
  /// keyframes, the gyro's pre-integrated rotation between the same two) as q_b (x) q_bc = q_bc (x) q_c,
  /// robustly weighted; the initialization waits until that system is well conditioned (its second-
  /// smallest singular value >= extrinsic_rotation_min_excitation, and window_size pairs at least),
  /// and from then on T_body_cam is refined as with estimate_extrinsic. The front end then seeds KLT
  /// without the gyro (it would need the rotation it does not have).
  bool calibrate_extrinsic_rotation = false;
  double extrinsic_rotation_min_excitation = 0.25;

  /// Throws std::invalid_argument naming the field and what was expected.
  void validate() const;
};

/// kSkipped: the image was tracked but not added to the window (fewer than 2 IMU samples since the
/// previous window frame, an IMU gap); no state, the window waits for the IMU to come back.
enum class FrameStatus { kInitializing, kInitialized, kTracking, kFailed, kSkipped };
const char* toString(FrameStatus s);

struct FrameTiming {
  double frontend_ms = 0, backend_ms = 0, total_ms = 0;
  double init_ms = 0, solve_ms = 0, marginalize_ms = 0;
};

/// The estimate at one frame.
struct FrameResult {
  std::int64_t t_ns = 0;      ///< image stamp (camera clock)
  std::int64_t t_imu_ns = 0;  ///< t_ns + td
  FrameStatus status = FrameStatus::kInitializing;
  std::string message;        ///< why it failed / why initialization did not succeed (may be empty)
  bool keyframe = false;      ///< this frame became a keyframe (decided when it was second newest: set on the frame that follows)
  bool has_state = false;     ///< the fields below are valid
  Eigen::Quaterniond q_world_body = Eigen::Quaterniond::Identity();
  Eigen::Vector3d p_world_body = Eigen::Vector3d::Zero(), v_world = Eigen::Vector3d::Zero();
  Eigen::Vector3d b_a = Eigen::Vector3d::Zero(), b_g = Eigen::Vector3d::Zero();
  double td_s = 0;
  /// T_body_cam as estimated (the given one unless estimate_extrinsic / calibrate_extrinsic_rotation).
  Eigen::Quaterniond q_body_cam = Eigen::Quaterniond::Identity();
  Eigen::Vector3d p_body_cam = Eigen::Vector3d::Zero();
  bool extrinsic_rotation_calibrated = true;  ///< false while calibrate_extrinsic_rotation still waits
  int features = 0, features_neg = 0;  ///< tracked features, of them with bearing z < 0
  int landmarks = 0;                   ///< landmarks with a depth in the window
  FrameTiming timing;  ///< total_ms = frontend_ms + backend_ms (the work; a pipelined run overlaps them)
};

/// The window's states right after an initialization succeeded (for the ground-truth report).
struct InitRecord {
  int index = 0;  ///< 0 for the first initialization, 1, 2, ... after failures
  struct Row {
    std::int64_t t_ns = 0, t_imu_ns = 0;
    Eigen::Quaterniond q_world_body = Eigen::Quaterniond::Identity();
    Eigen::Vector3d p_world_body = Eigen::Vector3d::Zero(), v_world = Eigen::Vector3d::Zero();
    Eigen::Vector3d b_a = Eigen::Vector3d::Zero(), b_g = Eigen::Vector3d::Zero();
  };
  std::vector<Row> rows;
};

class Estimator {
 public:
  /// T_body_cam: X_body = T_body_cam X_cam; td_s: t_imu = t_image + td. Options are validated.
  Estimator(const camera::Camera& camera, const Eigen::Isometry3d& T_body_cam, double td_s,
            const EstimatorOptions& options);
  ~Estimator();

  /// IMU samples in time order (IMU clock); every sample up to (and one past) an image's t_imu must
  /// be given before that image.
  void addImu(const ImuSample& sample);
  /// One image (camera clock, strictly increasing; 8-bit gray of the calibration's size).
  FrameResult addImage(std::int64_t t_ns, const cv::Mat& image);

  // The same in two stages, for a caller that runs the front end of frame k+1 on one thread while
  // the back end works on frame k on another (the front end never depends on the back end, so the
  // results are those of addImu/addImage, bit for bit). The front-end stage: addImuFrontend and
  // tracker().track(); the back-end stage: addImuBackend and addTracked, in the same orders.
  void addImuFrontend(const ImuSample& sample);
  void addImuBackend(const ImuSample& sample);
  Tracker& tracker() { return tracker_; }
  /// The back end on one tracked frame; frontend_ms is reported as the front end's time.
  FrameResult addTracked(TrackedFrame tracked, double frontend_ms);

  /// Initializations so far (the window right after each).
  const std::vector<InitRecord>& initRecords() const { return init_records_; }
  const EstimatorOptions& options() const { return options_; }

 private:
  struct Observation {
    std::int64_t frame_id;
    Eigen::Vector3d f, fdot;  ///< bearing, its rate [1/s] (see addTracked)
    double dt = 0;            ///< span of the difference fdot is [s]; 0 = none yet (a new feature)
  };
  struct Landmark {
    std::vector<Observation> obs;  ///< in window-frame order; obs.front() is the anchor
    double inv_depth = 0;
    bool has_depth = false;
  };
  struct Frame {
    std::int64_t id = 0, t_ns = 0, t_imu_ns = 0;
    double td0 = 0;  ///< t_imu_ns = t_ns + td0: the time-offset estimate when the frame came
    double pose[7] = {0, 0, 0, 0, 0, 0, 1};
    double sb[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    std::shared_ptr<Preintegration> imu;  ///< from the previous window frame; null for the first
    int clipped = 0;  ///< IMU samples of that interval at the measurement range (see gyro_saturation_radps)
    Eigen::Vector3d t_imu_rot_prev = Eigen::Vector3d::Zero();
  };

  Frame* frameById(std::int64_t id);
  Eigen::Isometry3d T_world_cam(const Frame& f) const;
  bool tryInitialize(FrameResult* out);
  void triangulateNew();
  void optimize(int max_iterations);
  void removeOutliers();
  std::string detectFailure(const FrameResult& prev) const;
  std::string detectFailureReason(const FrameResult& prev) const;
  void slideWindow();
  void marginalizeOldest();
  void dropSecondNewest();
  void reset();
  void blockLayout(std::map<const double*, const ceres::Manifold*>* manifold_of,
                   std::map<const double*, int>* size_of) const;
  void reanchor(Landmark* lm, const Eigen::Isometry3d& T_wc_anchor);
  void fillState(FrameResult* out) const;
  double secondNewestParallaxDeg(int* common) const;
  void addRotationPair(const Frame& a, const Frame& b);
  int clippedSamples(std::int64_t t0_ns, std::int64_t t1_ns) const;

  camera::Camera camera_;
  EstimatorOptions options_;
  Tracker tracker_;
  double ex_[7];  ///< T_body_cam block: p_body_cam, q_body_cam (x, y, z, w)
  double td_[1];
  double td0_;  ///< the time offset given (the tracker's gyro prediction keeps using it)
  std::int64_t prev_image_t_ns_ = -1;  ///< the previous addTracked frame's stamp
  std::int64_t rate_ref_t_ns_ = -1;    ///< backend_rate_hz: the count's reference time and count
  int rate_count_ = 0;
  std::int64_t full_since_ns_ = -1;  ///< before initialization: since when the window is full but short of its span
  std::vector<ImuSample> imu_;
  std::deque<std::unique_ptr<Frame>> window_;
  std::map<std::int64_t, Landmark> landmarks_;
  std::map<std::int64_t, bool> ignored_;  ///< track ids removed as outliers
  struct Prior;
  std::unique_ptr<Prior> prior_;
  std::unique_ptr<ceres::Manifold> pose_manifold_;
  bool initialized_ = false;
  std::int64_t next_frame_id_ = 0;
  std::vector<InitRecord> init_records_;
  FrameResult last_good_;
  bool have_last_good_ = false;
  bool place_on_last_good_ = false;
  // calibrate_extrinsic_rotation: the paired rotations so far (q_body: a->b from the gyro, q_cam:
  // from the bearings), and whether R_body_cam has been solved from them.
  std::vector<std::pair<Eigen::Quaterniond, Eigen::Quaterniond>> rotation_pairs_;
  bool rotation_calibrated_ = true;
  double rotation_excitation_ = 0;  ///< second-smallest singular value of the last solve
};

}  // namespace palsim::vio
