// The exact ground truth of a palsim sequence folder, for scoring any estimator's outputs: camera
// poses at any instant (the continuous trajectory rebuilt from sequence.yaml, not an interpolation of
// the 200 Hz csv), the calibrated camera, and the world point behind any pixel of any frame (from the
// frame's range map), projected into any other frame with its visibility there.
//
// Clocks and rows (what the generator rendered, sim/sequence/generator.cpp): image i is stamped t_i
// on the camera clock (mav0/cam0/data.csv); its row v was rendered at the IMU-clock instant
//   t_imu(i, v) = t_i + td_ns + round(v * line_delay_ns),   td_ns = round(rig.td_s * 1e9),
// with the camera at T_world_cam = T_world_body(t_imu) * T_body_cam. Motion blur (camera.exposure_s)
// is centred on that instant, and the range maps (mav0/cam0/depth/<t_i>.exr, float32 metres along the
// pixel-centre ray from the camera centre, 0 = nothing hit / outside the valid region) are cast at
// exactly that instant, so they and the poses here describe the same geometry. A sub-pixel row v
// uses the continuous v in the formula above (the rows of a rolling shutter are 1 line_delay apart).
//
// Pixels follow OpenCV: (0, 0) is the centre of the top-left pixel, u along columns, v along rows.
// Bearings are unit vectors in the camera frame (may have z < 0: the negative plane).
//
// A point from a range map (worldPoint). The range along the bearing f(p) of a sub-pixel p comes
// from the pixel centres around it through a local plane: for any plane n.X = d seen from the camera
// centre, the inverse range along a bearing f is LINEAR in f, 1/r = (n/d).f. So a = n/d is fitted
// to (f_k, 1/r_k) by least squares over the 3 x 3 pixel centres around the pixel nearest to p (they
// contain the 2 x 2 cell of centres around p) and r(p) = 1 / (a.f(p)). This is exact for a plane at
// ANY incidence angle: a floor seen at grazing angle changes range by several percent per pixel and
// is still exact, which a range-difference test cannot tell from a silhouette. Curved surfaces
// deviate from the plane by their sagitta over the patch. The patch is a "depth edge" when
//   max_k |r_k - 1/(a.f_k)| > depth_edge_footprint_fraction * r(p) * alpha   (alpha = the pixel's angular size [rad])
// or when a valid pixel of it saw nothing (range 0). Why 3 x 3 and not the 2 x 2 cell alone: a
// silhouette parallel to the pixel rows or columns (near, near | far, far) fits a (very steep)
// plane through 4 points exactly; over 3 columns a step J leaves a residual of J / 3, so every
// jump larger than about one lateral pixel footprint r * alpha is caught at the default fraction
// 0.25. A smaller jump moves the point by less than a footprint along its ray, i.e. by less than
// baseline / range px when reprojected into a frame `baseline` metres away. Sharp creases (room
// corners, table edges) can exceed it too and count as depth edges: their interpolated range is not
// trustworthy to a fraction of a footprint either. Points within about a pixel of a silhouette are
// depth edges, which is also where a tracker's patch straddles two surfaces.
//
// Surfaces beside a pixel (surfacesBeside). A tracker follows a patch, not a pixel: a feature a few
// pixels from a silhouette has both surfaces in its window and may move with either. When it moves
// with the other one it tracks a fixed point too, where the pixel's ray meets that surface's plane,
// and no geometry can call it wrong (it triangulates to a fixed point within the bearing noise). The
// pixels of a (2R+1) x (2R+1) neighbourhood are split into surfaces: 4-neighbours belong to the same
// surface when their ranges differ by at most (tan(occlusion_max_incidence_deg) +
// depth_edge_footprint_fraction) * range * alpha, a plane inclined up to that angle; a silhouette
// jumps by more. Every surface but the pixel's own one (at least 3 pixels; not the pixel's own plane
// continued, which a surface at grazing incidence splits into steps) is reported. One with at least 6
// pixels is fitted with the plane of the top (1/r linear in the bearing) over its 16 pixels nearest
// the centre and gives the point where the pixel's ray meets that plane, unless the fit's residual
// fails the 3 x 3 test (a crease, a curved surface). A point within 0.1 % of the range of the
// pixel's own point or of an earlier one (the same plane on both sides of a thin object) is no
// other surface.
//
// Visibility of a point X in frame j (project): out_of_view when X does not project into the
// valid region (model domain, band, image) at frame j's pose (rolling shutter: at its own row's
// time); otherwise compared with frame j's range map at the projected pixel q, d = |X - c_j|:
//  - when q's 3 x 3 patch is smooth (above), the range there r(q) is exact for planes, and X is
//    occluded iff r(q) < d - tol, with the point's footprint
//      tol = occlusion_footprint_fraction * d * alpha_j + X's own range uncertainty (its patch's
//            plane residual in the frame it came from);
//    a visible X matches r(q) far better than that (exact planes, float32 ranges), and something
//    less than half a lateral footprint (default fraction 0.5) in front of X is surface relief at
//    the pixel's resolution, not an occluder the range map can tell apart;
//  - at a depth edge of frame j (q within about a pixel of a silhouette), the range map places the
//    silhouette only to within a pixel: the pixel centre c nearest to q decides. X is visible iff c
//    sees at least as far as X up to tol plus a slope allowance: the range along a ray |q - c| px
//    away on a visible surface inclined by phi changes by about |q - c| * d * alpha_j * tan(phi);
//    phi up to occlusion_max_incidence_deg is allowed. A pixel with range 0 inside the valid region
//    saw nothing (range = infinity). Such projections carry at_depth_edge = true: whether a point
//    less than a pixel from an occluding contour is hidden is not decidable from range maps.
// A frame without a range map cannot check occlusion: points that project are reported visible with
// range_checked = false.
//
// SequenceTruth is not thread-safe: it keeps a small cache of range maps (loaded lazily and read
// ahead on background threads; ask for frames in increasing order to load each map once).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <future>
#include <limits>
#include <list>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "sim/camera/camera.h"
#include "sim/io/euroc.h"
#include "sim/sequence/config.h"
#include "trajectories/spline.h"

namespace palsim::eval {

/// Bad input to eval (a folder that is not a complete palsim sequence, a ground truth that cannot be
/// rebuilt, a bad track file). The message names the file (and line or key) and what was expected.
class EvalError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct SequenceTruthOptions {
  /// Where palsim's built-in resources live (config/calib, trajectories/specs); only needed when
  /// sequence.yaml names a `builtin:` trajectory spec file, which palsim's own sequence.yaml never does.
  std::string data_dir;
  /// Range maps kept in memory (each is width * height float32: 4.9 MB at 1280 x 960).
  std::size_t range_cache_frames = 4;
  /// When frame i's range map is asked for, frames i+1 .. i+prefetch are read ahead on background
  /// threads (decoding an EXR takes ~17 ms; a scoring pass reads the frames in order). 0 = off.
  std::size_t prefetch_frames = 2;
  /// The rebuilt trajectory must reproduce every pose of state_groundtruth_estimate0/data.csv to this.
  double pose_tolerance_m = 1e-9;
  double pose_tolerance_rad = 1e-9;
  /// Depth edge: plane residual of the 3 x 3 patch > this * range * pixel angular size (see the top).
  double depth_edge_footprint_fraction = 0.25;
  /// Occlusion tolerance: this * distance * pixel angular size (+ the point's range uncertainty).
  double occlusion_footprint_fraction = 0.5;
  /// Slope allowance at depth edges of the target frame: surfaces inclined up to this [deg].
  double occlusion_max_incidence_deg = 75;

  /// Throws EvalError naming the field.
  void validate() const;
};

/// One frame's range map: float32 metres along the pixel-centre ray, row-major (index v * width + u),
/// 0 where nothing was hit or the pixel is outside the valid region.
struct RangeMap {
  int width = 0, height = 0;
  std::vector<float> range_m;
  float at(int u, int v) const { return range_m[std::size_t(v) * std::size_t(width) + std::size_t(u)]; }
};

enum class PointStatus {
  kOk,         ///< X_world is the surface point seen at the pixel
  kNoRange,    ///< no range map, a pixel outside the valid region, or one of its 2 x 2 cell with range 0
  kDepthEdge,  ///< the 3 x 3 patch spans a range discontinuity (or a sharp crease); see the top
};

struct WorldPoint {
  PointStatus status = PointStatus::kNoRange;
  Eigen::Vector3d X_world = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());  ///< m; NaN unless kOk
  double range_m = std::numeric_limits<double>::quiet_NaN();  ///< along bearing_cam from the camera centre; NaN unless kOk
  Eigen::Vector3d bearing_cam = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());  ///< unit, camera frame
  /// max_k |r_k - plane(f_k)| over the 3 x 3 patch [m] (the depth-edge measure; NaN when not fitted).
  double plane_residual_m = std::numeric_limits<double>::quiet_NaN();
  double pixel_angle_rad = std::numeric_limits<double>::quiet_NaN();  ///< angular size of one pixel there
  std::int64_t t_imu_ns = 0;  ///< IMU-clock instant of the pixel's row
};

/// Another surface beside a pixel (SequenceTruth::surfacesBeside) and, when its plane can be
/// continued, the point where the pixel's ray meets that plane.
struct SurfacePoint {
  bool has_point = false;        ///< false: too small, or not one plane (a crease, a curve)
  Eigen::Vector3d X_world = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());  ///< m
  double range_m = std::numeric_limits<double>::quiet_NaN();  ///< along the pixel's bearing
  double plane_residual_m = 0;   ///< max |r_k - plane(f_k)| over the pixels fitted [m]
  int pixels = 0;                ///< pixels of that surface in the neighbourhood
};

enum class Visibility {
  kVisible,    ///< projects into the valid region and is not hidden (see the top)
  kOccluded,   ///< projects, but frame j's range map sees something nearer
  kOutOfView,  ///< does not project into the valid region (behind, outside the band or the image)
};

struct Projection {
  Visibility visibility = Visibility::kOutOfView;
  /// True pixel of X in the frame (OpenCV convention); also set for occluded points and for points
  /// outside the band / image when the model's math can project them; NaN otherwise.
  Eigen::Vector2d px = Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  double distance_m = std::numeric_limits<double>::quiet_NaN();  ///< |X - c_j| [m]
  /// Frame j's range map at px (the plane-interpolated range on a smooth patch, else the nearest
  /// pixel's range; infinity where it saw nothing) [m]; NaN when not checked.
  double map_range_m = std::numeric_limits<double>::quiet_NaN();
  bool range_checked = false;  ///< false: no range map (or no valid pixel) to check occlusion with
  /// px lies at a depth edge of this frame (or a partial cell at the rim of the valid region):
  /// visibility was decided by the nearest pixel.
  bool at_depth_edge = false;
  std::int64_t t_imu_ns = 0;   ///< IMU-clock instant of the row px lies on
};

const char* toString(PointStatus status);
const char* toString(Visibility visibility);

class SequenceTruth {
 public:
  /// Reads the sequence folder `dir`: mav0/cam0/data.csv and calib/ through io::readEurocSequence
  /// (the camera of calib/, band included), sequence.yaml (sequence::loadSequenceConfig), and
  /// rebuilds the trajectory (trajectories::buildTrajectory). Checks, and throws EvalError naming the
  /// file otherwise: the rebuilt trajectory reproduces every pose of
  /// mav0/state_groundtruth_estimate0/data.csv (options tolerances); T_body_cam and td of the
  /// EuRoC/calib files agree with sequence.yaml (1e-9); the image stamps are the ones the generator
  /// makes for this config (sequence::cameraStamps). A sequence made with `--trajectory FILE` is
  /// rebuilt from that file (sequence.yaml holds its absolute path): it must still exist, unchanged.
  explicit SequenceTruth(const std::string& dir, const SequenceTruthOptions& options = {});
  ~SequenceTruth();
  SequenceTruth(SequenceTruth&&) noexcept;
  SequenceTruth& operator=(SequenceTruth&&) noexcept;
  SequenceTruth(const SequenceTruth&) = delete;
  SequenceTruth& operator=(const SequenceTruth&) = delete;

  const std::string& root() const { return root_; }
  const SequenceTruthOptions& options() const { return options_; }
  const io::EurocSequence& euroc() const { return euroc_; }
  const sequence::SequenceConfig& config() const { return config_; }
  const camera::Camera& camera() const { return camera_; }
  const trajectories::Trajectory& trajectory() const { return *trajectory_; }
  const Eigen::Isometry3d& T_body_cam() const { return T_body_cam_; }
  std::int64_t tdNs() const { return td_ns_; }
  std::int64_t lineDelayNs() const { return line_delay_ns_; }

  /// Frames = the images of mav0/cam0/data.csv, in stamp order.
  std::size_t numFrames() const { return stamps_.size(); }
  /// Camera-clock stamp of frame i [ns] (i < numFrames()).
  std::int64_t frameStamp(std::size_t i) const { return stamps_.at(i); }
  const std::vector<std::int64_t>& frameStamps() const { return stamps_; }
  /// The frame with this camera-clock stamp, if any.
  std::optional<std::size_t> frameIndex(std::int64_t t_ns) const;
  /// mav0/cam0/data/... of frame i.
  const std::string& imagePath(std::size_t i) const { return euroc_.images.at(i).path; }
  /// mav0/cam0/depth/<t_i>.exr (whether or not it exists).
  std::string rangeMapPath(std::size_t i) const;

  /// IMU-clock instant at which row `row` (pixels, may be fractional) of frame i was rendered [ns].
  std::int64_t frameTimeImuNs(std::size_t i, double row = 0) const;
  /// T_world_body at an IMU-clock instant inside the trajectory's range (TrajectoryError outside).
  Eigen::Isometry3d T_world_body(std::int64_t t_imu_ns) const;
  /// T_world_cam of frame i at row `row` (rolling shutter; any row for a global shutter).
  Eigen::Isometry3d T_world_cam(std::size_t frame, double row = 0) const;

  /// The range map of frame i, from the cache or read now (older ones dropped; the next
  /// options.prefetch_frames are read ahead); nullptr when the file does not exist. Throws EvalError
  /// for an unreadable file or one of the wrong size.
  std::shared_ptr<const RangeMap> rangeMap(std::size_t frame) const;

  /// The world point seen at pixel px of frame i (see the top of this file).
  WorldPoint worldPoint(std::size_t frame, const Eigen::Vector2d& px) const;

  /// The other surfaces in the (2 radius_px + 1)^2 pixels around px of frame i (see the top), largest
  /// first. `wp` is worldPoint(frame, px), which the caller already has; empty when it is not kOk or
  /// radius_px < 1.
  std::vector<SurfacePoint> surfacesBeside(std::size_t frame, const Eigen::Vector2d& px, const WorldPoint& wp,
                                           int radius_px) const;

  /// X_world [m] in frame j: its true pixel and visibility (see the top). `range_uncertainty_m`
  /// widens the occlusion tolerance by X's own uncertainty along the ray (e.g. WorldPoint's
  /// plane_residual_m).
  Projection project(std::size_t frame, const Eigen::Vector3d& X_world, double range_uncertainty_m = 0) const;

  /// Whether the pixel centre (u, v) is in the camera's valid region (u, v integers inside the image).
  bool validPixel(int u, int v) const {
    return u >= 0 && v >= 0 && u < mask_.width && v < mask_.height && mask_.at(u, v) != 0;
  }

 private:
  struct Patch;
  enum class Smoothness { kNoRange, kEdge, kSmooth };
  /// The 3 x 3 pixel centres around the pixel nearest to px (they contain the 2 x 2 cell around px)
  /// with their bearings and ranges in `map`.
  void patchAt(const RangeMap& map, const Eigen::Vector2d& px, Patch* patch) const;
  /// The plane test of the top of this file; on kSmooth (and kEdge when the fit exists) r = the
  /// range along f, residual = the plane residual [m].
  Smoothness smoothRange(const Patch& patch, const Eigen::Vector3d& f, double alpha, double* r,
                         double* residual) const;
  /// Angular size of one pixel at px [rad]: sqrt of the solid angle of a unit pixel step.
  double pixelAngle(const Eigen::Vector2d& px) const;

  std::string root_;
  SequenceTruthOptions options_;
  io::EurocSequence euroc_;
  sequence::SequenceConfig config_;
  camera::Camera camera_;
  camera::MaskImage mask_;
  std::unique_ptr<trajectories::Trajectory> trajectory_;  // no default constructor
  Eigen::Isometry3d T_body_cam_ = Eigen::Isometry3d::Identity();
  std::int64_t td_ns_ = 0;
  std::int64_t line_delay_ns_ = 0;
  std::vector<std::int64_t> stamps_;
  // Most recent first; entries being read ahead are futures still running.
  mutable std::list<std::pair<std::size_t, std::shared_future<std::shared_ptr<const RangeMap>>>> cache_;
};

}  // namespace palsim::eval
