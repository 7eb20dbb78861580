// Scoring feature tracks of any front end against a sequence's exact ground truth.
//
// Track files (plain CSV, so that any front end can be scored; documented in eval/README.md):
//   t_ns,track_id,u,v[,status]
// one observation per line; lines starting with '#' (e.g. a header) and blank lines are skipped.
//   t_ns      int64: the camera-clock stamp of the image (a stamp of mav0/cam0/data.csv)
//   track_id  int64: the feature's id, the same in every frame it is tracked through
//   u, v      pixel position (OpenCV convention: (0, 0) is the centre of the top-left pixel)
//   status    optional integer 0..99: 0 = kept (default); >= 1 = removed at this frame by the front
//             end's outlier rejection, the value naming the stage that removed it (the front end's own
//             codes; 1 when it has one stage). Front ends write rejected observations too, at the
//             position the rejecting stage was given, so that the rejection's recall can be measured
//             (overall and per code).
// A track may skip frames; a (t_ns, track_id) pair appears at most once; an id is never reused for
// another feature (a track's earliest observation defines what it tracks).
//
// What is scored. The FIRST observation of a track (its earliest frame) defines the world point: the
// surface point seen at that pixel (SequenceTruth::worldPoint). Observation k of the track is then
// compared with the true pixel of that world point in frame k (SequenceTruth::project):
//   err_px = |tracked pixel - true pixel|,
// so drift along a track accumulates into its error.
//
// Tracks beside a silhouette. A tracker follows a patch, not a pixel. When another surface lies within
// support_radius_px of a track's first pixel (SequenceTruth::surfacesBeside: the window a tracker's
// patch covers spans a depth edge), the track has no unique world point: its patch may lock on to
// either surface, or on to their T-junction, which slides along both edges. Such tracks are counted
// apart (beside_edge), with their own statistics, like first pixels whose own 3 x 3 range
// neighbourhood spans a depth edge; the window decides, not the errors. Their errors are measured against the
// candidate they follow: the point where the first pixel's ray meets another surface's plane, when
// that explains the track (median error over its later observations <= follow_max_median_px, below
// the own surface's, in view in at least half as many of them; the smallest such median), else the
// first pixel's own point. Such a point continues its surface past the silhouette, so wherever it
// projects into the valid region it is in view: the range map's occlusion test is about the pixel, not
// about the patch beside it. support_radius_px = 0 gives the 3 x 3 rule alone.
//
// Nothing is dropped silently; each observation gets one TruthStatus:
//   first        the track's first observation (error 0 by definition, not in the statistics)
//   no_range     the track's first pixel has no range (outside the valid region, no range map)
//   depth_edge   the track's first pixel sits on a depth discontinuity (no unique world point)
//   beside_edge  the track's first pixel has another surface within support_radius_px (apart)
//   occluded     the world point is hidden in this frame (the truth has no pixel to track)
//   out_of_view  the world point does not project into this frame's valid region
//   scored       everything else: err_px is in the statistics
// Metrics (TrackScore): error statistics over the scored KEPT observations (median, p95, shares over
// 1 px and over the outlier threshold = "outliers kept"); the outlier rejection's recall (share of
// the true outliers — scored observations, kept or removed, with err_px > outlier threshold — that the
// front end removed) and precision (share of the removed scored observations that are true outliers);
// track lengths; features per frame and their share on the negative plane.
// Percentiles are nearest-rank: p-th = the ceil(p n)-th smallest of n values.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "eval/sequence_truth.h"

namespace palsim::eval {

/// A bad track file: "FILE: line N: what was expected".
class TrackFileError : public EvalError {
 public:
  using EvalError::EvalError;
};

enum class ObservationStatus : int {
  kKept = 0,     ///< delivered by the front end
  kRemoved = 1,  ///< removed at this frame by the front end's outlier rejection
};

/// One observation of a feature track.
struct TrackObservation {
  std::int64_t t_ns = 0;      ///< camera-clock stamp of the image [ns]
  std::int64_t track_id = 0;
  Eigen::Vector2d px = Eigen::Vector2d::Zero();  ///< pixel (OpenCV convention)
  ObservationStatus status = ObservationStatus::kKept;
  int line = 0;  ///< line in the file it was read from (0: not from a file); used in messages
  int code = 0;  ///< the status column: 0 kept, >= 1 the rejecting stage's code (kRemoved)
};

/// Reads a track file (format at the top). Throws TrackFileError "FILE: line N: ..." for a wrong
/// column count, a field that is not an integer / finite number / 0 or 1, a repeated (t_ns, track_id),
/// or a file that cannot be read.
std::vector<TrackObservation> readTrackCsv(const std::string& path);
/// The same, and every t_ns must be the stamp of one of the sequence's images ("FILE: line N: t_ns X
/// is not the stamp of an image of SEQ/mav0/cam0/data.csv").
std::vector<TrackObservation> readTrackCsv(const std::string& path, const SequenceTruth& truth);

/// Writes observations in the file format (header "#t_ns,track_id,u,v,status"; u, v as the shortest
/// decimals that read back to the same doubles, so write -> read is exact), in the given order,
/// through path + ".tmp" renamed into place. Throws EvalError when the file cannot be written.
void writeTrackCsv(const std::string& path, const std::vector<TrackObservation>& observations);

enum class TruthStatus { kScored, kFirst, kNoRange, kDepthEdge, kOccluded, kOutOfView, kBesideEdge };
/// "scored", "first", "no_range", "depth_edge", "occluded", "out_of_view".
const char* toString(TruthStatus status);

struct TrackScoreOptions {
  double outlier_threshold_px = 3.0;  ///< a true outlier has err_px > this ("outliers kept", RANSAC)
  double coarse_threshold_px = 1.0;   ///< the "share > 1 px" statistic
  /// Track-length histogram: bin b counts tracks with edges[b] <= length < edges[b + 1] (the last bin
  /// is open; a track without any kept observation is in no bin). Strictly increasing, first >= 1.
  std::vector<int> length_histogram_edges = {1, 2, 3, 5, 10, 20, 50, 100, 200};
  /// Half size of the window a tracker's patch covers [px]: a track whose first pixel has another
  /// surface this close is beside_edge (see the top). 0 = the 3 x 3 depth-edge rule only.
  int support_radius_px = 8;
  /// Another surface's point is the one a track follows only if it explains the track this well:
  /// median error over the later observations [px] (a tracker on its own surface is at ~0.1 px; a
  /// drifting track is no better explained by another depth).
  double follow_max_median_px = 0.5;
  /// Throws EvalError naming the field.
  void validate() const;
};

/// The truth of one observation.
struct ScoredObservation {
  TrackObservation obs;
  std::size_t frame = 0;  ///< index into the sequence's frames
  TruthStatus truth = TruthStatus::kScored;
  /// True pixel of the track's world point in this frame; NaN where there is none (no world point,
  /// or one the model cannot project). The first observation's true pixel is its own pixel.
  Eigen::Vector2d true_px = Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN());
  /// |obs.px - true_px| wherever true_px exists (also for occluded / out-of-view observations, for
  /// inspection); only kScored ones enter the statistics. 0 for the first observation.
  double err_px = std::numeric_limits<double>::quiet_NaN();
  bool negative_plane = false;  ///< the tracked pixel's bearing (camera.unproject) has z < 0
  /// true_px lies at a depth edge of this frame (Projection::at_depth_edge): visible / occluded was
  /// decided by the nearest pixel, to within a pixel of an occluding contour.
  bool at_depth_edge = false;
  /// The candidate the track is scored against: 0 = the surface seen at its first pixel, k >= 1 = the
  /// k-th other surface beside it (SequenceTruth::surfacesBeside, largest first).
  int surface = 0;
};

/// Counts and error statistics of one frame (kept = status 0 observations, first ones included).
struct FrameTrackStats {
  std::size_t frame = 0;
  std::int64_t t_ns = 0;
  std::size_t kept = 0, removed = 0, first = 0, negative_plane = 0;  ///< negative_plane: kept ones
  std::size_t scored_kept = 0, scored_removed = 0;
  std::size_t over_coarse_kept = 0, outliers_kept = 0;  ///< scored kept with err > 1 px / > outlier threshold
  std::size_t occluded = 0, out_of_view = 0, unscored_track = 0;  ///< unscored_track: no_range + depth_edge tracks
  double err_median_px = std::numeric_limits<double>::quiet_NaN();  ///< over scored kept
};

struct TrackScore {
  TrackScoreOptions options;

  // What was there and what could be scored (every observation is in exactly one truth status).
  std::size_t observations = 0, kept = 0, removed = 0;
  std::size_t tracks = 0;
  std::size_t first = 0;                          ///< = tracks
  std::size_t tracks_no_range = 0, tracks_depth_edge = 0;
  std::size_t obs_no_range = 0, obs_depth_edge = 0;  ///< later observations of those tracks
  /// Tracks whose first pixel has other surfaces within support_radius_px (their in-view
  /// observations are beside_edge), and those of them scored against another surface than the
  /// first pixel's (they follow it).
  std::size_t tracks_beside_edge = 0, tracks_other_surface = 0;
  /// The beside_edge observations, apart from the statistics below: errors against the surface
  /// followed, outliers (err > outlier threshold) kept, in all and removed.
  struct BesideEdge {
    std::size_t kept = 0, removed = 0, outliers_kept = 0, true_outliers = 0, true_outliers_removed = 0;
    double err_median_px = std::numeric_limits<double>::quiet_NaN();
    double err_p95_px = std::numeric_limits<double>::quiet_NaN();
  } beside_edge;
  std::size_t occluded = 0, out_of_view = 0;
  std::size_t scored_kept = 0, scored_removed = 0;

  // Errors over the scored kept observations [px]; NaN when there are none.
  double err_median_px = std::numeric_limits<double>::quiet_NaN();
  double err_p95_px = std::numeric_limits<double>::quiet_NaN();
  double err_mean_px = std::numeric_limits<double>::quiet_NaN();
  double err_max_px = std::numeric_limits<double>::quiet_NaN();
  double over_coarse_pct = std::numeric_limits<double>::quiet_NaN();  ///< share > coarse_threshold_px
  double outliers_kept_pct = std::numeric_limits<double>::quiet_NaN();  ///< share > outlier_threshold_px

  // Outlier rejection, over the scored observations (kept + removed).
  std::size_t true_outliers = 0;          ///< err > outlier threshold, kept or removed
  std::size_t true_outliers_removed = 0;  ///< ... of which removed
  double ransac_recall_pct = std::numeric_limits<double>::quiet_NaN();     ///< removed / true outliers
  double ransac_precision_pct = std::numeric_limits<double>::quiet_NaN();  ///< true outliers / removed (scored)
  /// Per status code of the removed observations: {code, removed scored, of which true outliers}.
  struct RemovedByCode {
    int code = 0;
    std::size_t scored_removed = 0, true_outliers_removed = 0;
  };
  std::vector<RemovedByCode> removed_by_code;  ///< ascending code

  // Track length = the number of KEPT observations of a track (the first included).
  double length_median = std::numeric_limits<double>::quiet_NaN();
  double length_p90 = std::numeric_limits<double>::quiet_NaN();
  std::size_t length_max = 0;
  std::vector<std::size_t> length_histogram;  ///< per bin of options.length_histogram_edges

  // Features per frame (kept observations), over the frames from the first to the last frame that
  // holds an observation (frames in between without any count as 0).
  double features_per_frame_mean = std::numeric_limits<double>::quiet_NaN();
  std::size_t features_per_frame_min = 0;
  double negative_plane_pct = std::numeric_limits<double>::quiet_NaN();  ///< of kept observations

  std::vector<FrameTrackStats> per_frame;        ///< those frames, in order
  std::vector<ScoredObservation> scored;         ///< every observation, sorted by (frame, track_id)

  /// One line: "track_err_px_median=… track_err_px_p95=… outliers_kept_pct=… ransac_recall_pct=…
  /// tracks_per_frame=… neg_plane_pct=…" (nan where undefined).
  std::string summaryLine() const;
  /// A printable multi-line table of every metric and count (and the length histogram).
  std::string table() const;
};

/// Scores the observations (any order) against the truth. Reads each frame's range map once, in
/// frame order. Throws EvalError when an observation's t_ns is not a frame of the sequence or a
/// (t_ns, track_id) pair repeats (naming the line when the observation came from a file), or for
/// invalid options.
TrackScore scoreTracks(const SequenceTruth& truth, const std::vector<TrackObservation>& observations,
                       const TrackScoreOptions& options = {});

/// Per observation: "#t_ns,track_id,u,v,status,true_u,true_v,err_px,truth_status,surface"
/// (truth_status as toString(TruthStatus); "nan" where there is no true pixel; surface as
/// ScoredObservation::surface), sorted by (frame, track_id); atomic.
void writeScoredTracksCsv(const std::string& path, const TrackScore& score);

struct TrackOverlayOptions {
  std::string out_dir;                 ///< created if missing; one <t_ns>.png per frame
  std::size_t first_frame = 0;         ///< frame indices [first_frame, last_frame)
  std::size_t last_frame = std::numeric_limits<std::size_t>::max();  ///< clamped to the sequence
  std::size_t tail_frames = 10;        ///< a track's polyline covers its observations in the last
                                       ///< tail_frames frames (this one included)
  bool legend = true;
};

/// For each frame in the range: the gray image (mav0/cam0/data) with every track observed in that
/// frame drawn as its recent polyline, coloured by the current observation's ground-truth error:
/// green < 0.5 px, yellow < 1, orange < 3, red >= 3, magenta = removed by the front end, grey =
/// unscored (first observation, no range, depth edge, occluded, out of view); a legend in the corner.
/// Written as PNG through a temporary file renamed into place. Returns the number of images written.
/// Throws EvalError when an image cannot be read or a file cannot be written.
std::size_t writeTrackOverlays(const SequenceTruth& truth, const TrackScore& score, const TrackOverlayOptions& options);

}  // namespace palsim::eval
