// The VIO front end: features detected in the lens's valid band and tracked by pyramidal KLT on the
// raw (annular) image, outliers removed by RANSAC on unit bearings. Nothing is unwarped; a feature is
// a pixel plus its unit bearing from the camera model, which may point behind the image plane.
//
// Per frame (Tracker::track):
//  1. optional CLAHE (`equalize`);
//  2. the image pyramid (built once, reused as the next frame's previous pyramid);
//  3. forward KLT from the previous frame, each track seeded at its position predicted from the gyro
//     rotation between the two frames when IMU samples were given (addImu) — at 2.3 rad/s and 30 Hz
//     a PAL feature moves ~20 px a frame, which a seed brings back to sub-pixel;
//  4. backward KLT and the forward-backward check (`fb_max_px`); tracks that leave the band end;
//  5. RANSAC on the epipolar constraint of the bearings of the previous and the current frame (vio/
//     geometry relative pose, angular threshold `ransac_threshold_deg`); the rejected observations
//     are reported (TrackedFrame::rejected) so a scorer can measure what RANSAC removed;
//  6. detection where features are missing: corners scored only on the image tiles that hold no
//     feature, then greedy angular non-maximum suppression (`min_separation_deg`, an angle between
//     bearings, so the density is even over the sphere and not over pixels) up to `max_features`.
//
// Deterministic: no wall clock in any decision (times are only measured), RANSAC seeded per frame
// from `seed` and the frame index, OpenCV's KLT and corner scores are independent of the thread
// count. Same images and IMU in, same tracks out.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <array>
#include <deque>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "sim/camera/camera.h"
#include "sim/io/euroc.h"
#include "vio/geometry/relative_pose.h"

namespace palsim::vio {

/// Bad input to the front end (an image of the wrong size or type, IMU going backwards). The
/// message says what was expected; callers that read files prepend the file name.
class FrontendError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct TrackerOptions {
  enum class Detector { kShiTomasi, kFast };
  static constexpr int kMaxHistory = 32;

  int max_features = 200;          ///< LF-VIO's PAL setting (max_cnt)
  /// Detection runs when at least this many features are missing (1 = whenever one is): scoring
  /// the free area costs about the same for one feature as for twenty.
  int detect_min_missing = 10;
  double min_separation_deg = 6;   ///< angular NMS between features (bearings), degrees
  /// Valid band in degrees from the optical axis, [min, max]; empty = the calibration's band.
  std::optional<std::pair<double, double>> band_deg;
  Detector detector = Detector::kShiTomasi;
  double quality_level = 0.01;     ///< Shi-Tomasi: keep scores >= quality * the best score of the frame
  /// Shi-Tomasi: absolute floor of the score (the smaller eigenvalue of the 3x3 structure tensor of
  /// OpenCV's cornerMinEigenVal, normalised gradients, on the detection level).
  double min_eigenvalue = 0;
  int fast_threshold = 20;         ///< FAST: intensity difference (DN)
  /// Features keep this far (pixels) from the band's edge, so that no corner score, KLT window or
  /// reference patch reaches past it: outside the band a lens images nothing (a PAL's blind centre
  /// and its dark rim), and the edge itself is a strong, static contour. -1 = ref_patch_half_px + 2.
  int edge_margin_px = -1;
  int tile_px = 32;                ///< corners are scored only on tiles of this size with free pixels
  int detect_level = 2;            ///< pyramid level corners are scored on (<= klt_levels), 0 = full resolution
  bool equalize = false;           ///< CLAHE (clip 3, 8x8 tiles) before tracking and detection
  int klt_window_px = 15;          ///< KLT window (odd), pixels; LF-VIO uses 41 on the PAL
  int klt_levels = 2;              ///< pyramid levels above the base (OpenCV maxLevel)
  int klt_max_iterations = 10;    ///< per level; the reference-patch refinement sets the final sub-pixel position
  double klt_epsilon = 0.01;       ///< px
  double fb_max_px = 1.0;          ///< forward-backward: |p - back(forward(p))| <= this, pixels
  /// Drift-free refinement: every frame, each track's position is refined against the patch it had
  /// when it was detected, warped by the local image map that the camera rotation since then
  /// induces through the lens (see tracker.cpp). 0 = off (frame-to-frame KLT only).
  int ref_patch_half_px = 8;       ///< patch of (2h+1)^2 pixels
  int ref_max_iterations = 10;
  double ref_step_px = 0.01;       ///< the alignment stops when an update moves the patch less than this
  double ref_min_zncc = 0.9;       ///< below: the appearance changed too much, the track ends
  double ref_max_correction_px = 1.0;  ///< refinement moving further from KLT's answer ends the track
  double ransac_threshold_deg = 0.08;  ///< Sampson angle of a bearing pair to its epipolar geometry
  /// Further RANSACs between this frame and the ones this many frames back, on the tracks seen in
  /// both: a wider baseline exposes tracks that slide slowly (T-junctions, a KLT lock on a
  /// neighbouring texture) that no frame-to-frame test sees. Each in [2, kMaxHistory); empty = off.
  std::vector<int> ransac_window_frames = {3, 8, 16};
  /// Three-view depth consistency over the two widest windows (see tracker.cpp): a track whose depth
  /// from the one pair disagrees with its depth from the other by more than this many standard
  /// deviations is removed. 0 = off.
  double depth_check_sigma = 5;
  double depth_check_min_parallax_deg = 1;  ///< pairs with less parallax give no depth to compare
  double bearing_noise_deg = 0.02;          ///< per bearing, what the tracker achieves (~0.06 px on the PAL)
  int ransac_min_points = 12;      ///< fewer matched tracks: no RANSAC this frame
  bool predict_with_gyro = true;   ///< use IMU samples (when given) to seed KLT
  std::uint64_t seed = 1;

  /// Throws std::invalid_argument naming the option and what was expected.
  void validate() const;
};

/// How the IMU relates to the camera, for the gyro prediction of step 3.
struct CameraImuLink {
  Eigen::Matrix3d R_body_cam = Eigen::Matrix3d::Identity();
  double td_s = 0;  ///< t_imu = t_image + td
};

struct Feature {
  std::int64_t id = 0;               ///< unique over the tracker's life, assigned in detection order
  Eigen::Vector2d px = Eigen::Vector2d::Zero();       ///< pixel, OpenCV convention
  Eigen::Vector3d bearing = Eigen::Vector3d::UnitZ(); ///< unit, camera frame, may have z < 0
  int age = 1;                        ///< frames this feature has been observed in, this one included
  /// (f_now - f_previous) / dt over the last frame interval [1/s], 0 for a new feature: the chord rate
  /// the time-offset factor uses.
  Eigen::Vector3d bearing_velocity = Eigen::Vector3d::Zero();
};

/// The stage of the outlier rejection that discarded an observation. The values are the status
/// codes of the track files `palsim vio track` writes (eval reports recall per code).
enum class RejectionStage : int {
  kRansacFrame = 1,   ///< frame-to-frame RANSAC on bearings
  kRansacWindow = 2,  ///< wide-baseline RANSAC over ransac_window_frames
  kDepth = 3,         ///< three-view depth consistency
  kKlt = 4,           ///< KLT converged but failed the forward-backward check or left the band
  kReference = 5,     ///< failed the refinement against the track's reference patch
};

/// An observation the tracker computed and then discarded as an outlier, at the position the stage
/// that discarded it was given (KLT's result for kKlt and kReference).
struct RejectedObservation {
  std::int64_t id = 0;
  Eigen::Vector2d px = Eigen::Vector2d::Zero();
  RejectionStage stage = RejectionStage::kRansacFrame;
};

struct FrontendTiming {
  double pyramid_ms = 0, track_ms = 0, refine_ms = 0, ransac_ms = 0, detect_ms = 0, total_ms = 0;
};

struct TrackedFrame {
  std::int64_t t_ns = 0;
  std::vector<Feature> features;             ///< tracked ones first (by id), then the new ones
  std::vector<RejectedObservation> rejected; ///< removed by the outlier rejection at this frame
  int num_tracked = 0;      ///< features carried over from the previous frame
  int num_new = 0;          ///< detected in this frame
  int lost_klt = 0;         ///< KLT failure, forward-backward check, left the band (the last two in `rejected`)
  int lost_ref = 0;         ///< ended by the reference-patch refinement (in `rejected`)
  int rejected_window = 0;  ///< of `rejected`, removed by the wide-baseline RANSAC
  int rejected_depth = 0;   ///< of `rejected`, removed by the three-view depth consistency
  bool ransac_ran = false;
  bool predicted = false;   ///< KLT was seeded from the gyro
  FrontendTiming timing;
};

class Tracker {
 public:
  /// camera: the calibration (its band is replaced by options.band_deg when given). link: when set,
  /// IMU samples passed to addImu() seed KLT with the gyro rotation.
  Tracker(const camera::Camera& camera, const TrackerOptions& options,
          const std::optional<CameraImuLink>& link = std::nullopt);

  /// IMU samples, in time order (IMU clock), any time before the image they should help with.
  void addImu(const io::ImuSample& sample);

  /// One image: 8-bit, single channel, the calibration's size (else FrontendError). t_ns on the
  /// camera clock, strictly increasing.
  TrackedFrame track(std::int64_t t_ns, const cv::Mat& image);

  const camera::Camera& camera() const { return camera_; }
  const TrackerOptions& options() const { return options_; }
  /// 255 where the tracker detects and tracks: the band, edge_margin_px inside its edge.
  const cv::Mat& bandMask() const { return band_mask_; }

 private:
  struct Track {
    std::int64_t id;
    cv::Point2f px;
    Eigen::Vector3d bearing;
    int age;
    // Reference patch (detection frame): samples, their gradients, the lens's local lift there and
    // the camera orientation (gyro or RANSAC chain) at that frame.
    std::vector<float> ref, ref_gx, ref_gy;
    Eigen::Matrix<double, 6, 6> ref_H_inv = Eigen::Matrix<double, 6, 6>::Zero();  ///< inverse Gauss-Newton matrix (affine)
    Eigen::Matrix2d A = Eigen::Matrix2d::Identity();      ///< reference patch -> this image, last refined
    Eigen::Matrix2d A_rot = Eigen::Matrix2d::Identity();  ///< the rotation-predicted part of it
    Eigen::Matrix<double, 3, 2> J_f_px_ref = Eigen::Matrix<double, 3, 2>::Zero();
    Eigen::Matrix3d R_c0_cref = Eigen::Matrix3d::Identity();
    std::array<Eigen::Vector3d, TrackerOptions::kMaxHistory> history;  ///< bearing at frame k is history[k % N]
  };

  bool gyroRotation(std::int64_t t0_imu_ns, std::int64_t t1_imu_ns, Eigen::Matrix3d* R_b0_b1) const;
  void detect(const cv::Mat& image, const std::vector<cv::Mat>& pyramid, std::vector<Track>* tracks,
              std::vector<Feature>* out);
  bool makeReference(const cv::Mat& image, Track* t) const;
  bool inMask(const cv::Point2f& px) const;
  int depthConsistency(const std::vector<RelativePose>& window_pose, std::vector<Track>* tracks,
                       TrackedFrame* out) const;
  bool refine(const cv::Mat& image, Track* t) const;
  Eigen::Matrix<double, 3, 2> liftJacobian(const Eigen::Vector2d& px) const;

  camera::Camera camera_;
  TrackerOptions options_;
  std::optional<CameraImuLink> link_;
  cv::Mat band_mask_;
  cv::Mat free_mask_;  ///< detection scratch: band minus the discs around existing features
  std::vector<std::uint8_t> tile_in_band_;  ///< per detection tile: any band pixel in it
  int tiles_x_ = 0, tiles_y_ = 0;
  int nms_tile_reach_ = 1;                  ///< tiles to search around a candidate in angular NMS
  cv::Ptr<cv::CLAHE> clahe_;

  std::deque<io::ImuSample> imu_;
  std::vector<cv::Mat> prev_pyramid_;
  std::vector<Track> tracks_;
  std::int64_t prev_t_ns_ = 0;
  Eigen::Matrix3d R_c0_ck_ = Eigen::Matrix3d::Identity();  ///< orientation chain (drifts; only warps patches)
  std::int64_t frame_index_ = 0;
  std::int64_t next_id_ = 0;
};

}  // namespace palsim::vio
