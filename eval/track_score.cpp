// Scoring feature tracks against the exact ground truth (definitions in track_score.h).
#include "eval/track_score.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <unordered_map>

#include "eval/eval_internal.h"

namespace palsim::eval {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string where(const TrackObservation& o, std::size_t index) {
  return o.line > 0 ? "line " + std::to_string(o.line) : "observation " + std::to_string(index + 1);
}

double pct(std::size_t part, std::size_t whole) { return whole > 0 ? 100.0 * double(part) / double(whole) : kNaN; }

std::string fmt(double v, int decimals) {
  if (std::isnan(v)) return "nan";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

}  // namespace

const char* toString(TruthStatus s) {
  switch (s) {
    case TruthStatus::kScored: return "scored";
    case TruthStatus::kFirst: return "first";
    case TruthStatus::kNoRange: return "no_range";
    case TruthStatus::kDepthEdge: return "depth_edge";
    case TruthStatus::kOccluded: return "occluded";
    case TruthStatus::kOutOfView: return "out_of_view";
    case TruthStatus::kBesideEdge: return "beside_edge";
  }
  return "?";
}

void TrackScoreOptions::validate() const {
  if (!(outlier_threshold_px > 0 && std::isfinite(outlier_threshold_px)))
    throw EvalError("TrackScoreOptions.outlier_threshold_px: expected a finite number > 0");
  if (!(coarse_threshold_px > 0 && std::isfinite(coarse_threshold_px)))
    throw EvalError("TrackScoreOptions.coarse_threshold_px: expected a finite number > 0");
  if (!(follow_max_median_px >= 0 && std::isfinite(follow_max_median_px)))
    throw EvalError("TrackScoreOptions.follow_max_median_px: expected a finite number >= 0");
  if (support_radius_px < 0 || support_radius_px > 64)
    throw EvalError("TrackScoreOptions.support_radius_px: expected 0..64 pixels");
  const std::vector<int>& e = length_histogram_edges;
  if (e.empty() || e.front() < 1)
    throw EvalError("TrackScoreOptions.length_histogram_edges: expected at least one edge, the first >= 1");
  for (std::size_t i = 1; i < e.size(); ++i)
    if (e[i] <= e[i - 1]) throw EvalError("TrackScoreOptions.length_histogram_edges: expected strictly increasing edges");
}

TrackScore scoreTracks(const SequenceTruth& truth, const std::vector<TrackObservation>& observations,
                       const TrackScoreOptions& options) {
  options.validate();
  TrackScore s;
  s.options = options;
  const std::string csv = (std::filesystem::path(truth.root()) / "mav0/cam0/data.csv").string();

  // Frames, then (frame, track) order: every range map is read once, and a track's first observation
  // (which fixes its world point) comes before its others.
  s.scored.resize(observations.size());
  for (std::size_t i = 0; i < observations.size(); ++i) {
    const TrackObservation& o = observations[i];
    const std::optional<std::size_t> frame = truth.frameIndex(o.t_ns);
    if (!frame)
      throw EvalError(where(o, i) + ": t_ns " + std::to_string(o.t_ns) + " is not the stamp of an image of " + csv);
    s.scored[i].obs = o;
    s.scored[i].frame = *frame;
  }
  std::stable_sort(s.scored.begin(), s.scored.end(), [](const ScoredObservation& a, const ScoredObservation& b) {
    return a.frame != b.frame ? a.frame < b.frame : a.obs.track_id < b.obs.track_id;
  });
  for (std::size_t i = 1; i < s.scored.size(); ++i)
    if (s.scored[i].frame == s.scored[i - 1].frame && s.scored[i].obs.track_id == s.scored[i - 1].obs.track_id)
      throw EvalError((s.scored[i].obs.line > 0 ? "line " + std::to_string(s.scored[i].obs.line) + ": "
                                                  : std::string()) +
                      "track " + std::to_string(s.scored[i].obs.track_id) + " has a second observation at t_ns " +
                      std::to_string(s.scored[i].obs.t_ns));

  struct Track {
    PointStatus status = PointStatus::kNoRange;
    Eigen::Vector3d X_world = Eigen::Vector3d::Zero();
    double uncertainty_m = 0;
    std::size_t kept = 0;
    std::vector<SurfacePoint> other;  ///< other surfaces in the first pixel's window (surfacesBeside)
  };
  // For the later observations of tracks beside a silhouette: each other surface's point, projected.
  struct Alternative {
    Eigen::Vector2d px;
    double err_px;
    Visibility visibility;
    bool at_depth_edge;
  };
  std::vector<std::vector<Alternative>> alternatives(s.scored.size());
  std::vector<std::uint8_t> beside(s.scored.size(), 0);  // a later observation of a track beside an edge
  std::vector<Track> tracks;
  std::unordered_map<std::int64_t, std::size_t> track_of;
  track_of.reserve(observations.size() / 4 + 1);
  const camera::Camera& cam = truth.camera();

  for (ScoredObservation& so : s.scored) {
    const TrackObservation& o = so.obs;
    Eigen::Vector3d f;
    cam.unproject(o.px, &f);
    so.negative_plane = f.allFinite() && f.z() < 0;
    const auto [it, is_new] = track_of.emplace(o.track_id, tracks.size());
    if (is_new) tracks.emplace_back();
    Track& tr = tracks[it->second];
    if (o.status == ObservationStatus::kKept) ++tr.kept;
    if (is_new) {
      const WorldPoint wp = truth.worldPoint(so.frame, o.px);
      tr.status = wp.status;
      tr.X_world = wp.X_world;
      tr.uncertainty_m = std::isfinite(wp.plane_residual_m) ? wp.plane_residual_m : 0.0;
      if (wp.status == PointStatus::kOk) tr.other = truth.surfacesBeside(so.frame, o.px, wp, options.support_radius_px);
      so.truth = TruthStatus::kFirst;
      so.true_px = o.px;
      so.err_px = 0;
      continue;
    }
    if (tr.status == PointStatus::kNoRange) {
      so.truth = TruthStatus::kNoRange;
      continue;
    }
    if (tr.status == PointStatus::kDepthEdge) {
      so.truth = TruthStatus::kDepthEdge;
      continue;
    }
    const Projection pr = truth.project(so.frame, tr.X_world, tr.uncertainty_m);
    so.true_px = pr.px;
    so.at_depth_edge = pr.at_depth_edge;
    if (pr.px.allFinite()) so.err_px = (o.px - pr.px).norm();
    so.truth = pr.visibility == Visibility::kVisible    ? TruthStatus::kScored
               : pr.visibility == Visibility::kOccluded ? TruthStatus::kOccluded
                                                        : TruthStatus::kOutOfView;
    std::vector<Alternative>& alt = alternatives[std::size_t(&so - s.scored.data())];
    beside[std::size_t(&so - s.scored.data())] = !tr.other.empty();
    for (const SurfacePoint& sp : tr.other) {
      if (!sp.has_point) continue;
      const Projection pa = truth.project(so.frame, sp.X_world, sp.plane_residual_m);
      alt.push_back({pa.px, pa.px.allFinite() ? (o.px - pa.px).norm() : kNaN, pa.visibility, pa.at_depth_edge});
    }
  }

  // Tracks beside a silhouette: counted apart, measured against the surface they follow (see the header).
  {
    std::unordered_map<std::int64_t, std::vector<std::size_t>> later;  // track -> its later observations
    for (std::size_t i = 0; i < s.scored.size(); ++i)
      if (beside[i]) later[s.scored[i].obs.track_id].push_back(i);
    std::vector<std::int64_t> ids;
    for (const auto& [id, v] : later) ids.push_back(id);
    std::sort(ids.begin(), ids.end());
    for (const std::int64_t id : ids) {
      const std::vector<std::size_t>& v = later[id];
      ++s.tracks_beside_edge;
      const std::size_t na = alternatives[v.front()].size();
      std::vector<double> e;
      auto median = [&](std::size_t c) {  // candidate c: 0 = own surface, k = alternatives[k - 1]
        e.clear();
        for (const std::size_t i : v) {
          if (c == 0 && s.scored[i].truth == TruthStatus::kScored) e.push_back(s.scored[i].err_px);
          if (c > 0 && alternatives[i][c - 1].visibility != Visibility::kOutOfView) e.push_back(alternatives[i][c - 1].err_px);
        }
        return std::make_pair(e.size(), internal::percentile(&e, 0.5));
      };
      const auto [n0, m0] = median(0);
      std::size_t best = 0;
      double best_m = n0 > 0 ? m0 : std::numeric_limits<double>::infinity();
      for (std::size_t c = 1; c <= na; ++c) {
        const auto [n, m] = median(c);
        if (n > 0 && 2 * n >= n0 && m <= options.follow_max_median_px && m < best_m) best = c, best_m = m;
      }
      if (best == 0) {
        for (const std::size_t i : v)
          if (s.scored[i].truth == TruthStatus::kScored) s.scored[i].truth = TruthStatus::kBesideEdge;
        continue;
      }
      ++s.tracks_other_surface;
      for (const std::size_t i : v) {
        ScoredObservation& so = s.scored[i];
        const Alternative& a = alternatives[i][best - 1];
        so.true_px = a.px;
        so.err_px = a.err_px;
        so.at_depth_edge = a.at_depth_edge;
        so.surface = int(best);
        // In view = scored: the point continues a surface past a silhouette, so the range map's
        // occlusion test says nothing about the patch beside it that follows the point.
        so.truth = a.visibility == Visibility::kOutOfView ? TruthStatus::kOutOfView : TruthStatus::kBesideEdge;
      }
    }
  }

  // Counts and statistics.
  s.observations = s.scored.size();
  s.tracks = tracks.size();
  for (const Track& t : tracks) {
    s.tracks_no_range += t.status == PointStatus::kNoRange;
    s.tracks_depth_edge += t.status == PointStatus::kDepthEdge;
  }
  std::vector<double> kept_err, beside_err;
  kept_err.reserve(s.scored.size());
  std::size_t over_coarse = 0, over_outlier = 0, negative = 0, removed_scored_outliers = 0;
  std::size_t first_frame = s.scored.empty() ? 0 : s.scored.front().frame;
  std::size_t last_frame = s.scored.empty() ? 0 : s.scored.back().frame;
  if (!s.scored.empty()) s.per_frame.resize(last_frame - first_frame + 1);
  for (std::size_t k = 0; k < s.per_frame.size(); ++k) {
    s.per_frame[k].frame = first_frame + k;
    s.per_frame[k].t_ns = truth.frameStamp(first_frame + k);
  }
  std::vector<std::vector<double>> frame_err(s.per_frame.size());
  for (const ScoredObservation& so : s.scored) {
    FrameTrackStats& fs = s.per_frame[so.frame - first_frame];
    const bool kept = so.obs.status == ObservationStatus::kKept;
    if (kept) {
      ++s.kept;
      ++fs.kept;
      if (so.negative_plane) ++negative, ++fs.negative_plane;
    } else {
      ++s.removed;
      ++fs.removed;
    }
    switch (so.truth) {
      case TruthStatus::kFirst: ++s.first, ++fs.first; break;
      case TruthStatus::kNoRange: ++s.obs_no_range, ++fs.unscored_track; break;
      case TruthStatus::kDepthEdge: ++s.obs_depth_edge, ++fs.unscored_track; break;
      case TruthStatus::kOccluded: ++s.occluded, ++fs.occluded; break;
      case TruthStatus::kOutOfView: ++s.out_of_view, ++fs.out_of_view; break;
      case TruthStatus::kBesideEdge: {
        const bool outlier = so.err_px > options.outlier_threshold_px;
        ++fs.unscored_track;
        if (kept) {
          ++s.beside_edge.kept;
          beside_err.push_back(so.err_px);
          s.beside_edge.outliers_kept += outlier;
        } else {
          ++s.beside_edge.removed;
          s.beside_edge.true_outliers_removed += outlier;
        }
        s.beside_edge.true_outliers += outlier;
        break;
      }
      case TruthStatus::kScored: {
        const bool outlier = so.err_px > options.outlier_threshold_px;
        s.true_outliers += outlier;
        if (kept) {
          ++s.scored_kept;
          ++fs.scored_kept;
          kept_err.push_back(so.err_px);
          frame_err[so.frame - first_frame].push_back(so.err_px);
          if (so.err_px > options.coarse_threshold_px) ++over_coarse, ++fs.over_coarse_kept;
          if (outlier) ++over_outlier, ++fs.outliers_kept;
        } else {
          ++s.scored_removed;
          ++fs.scored_removed;
          if (outlier) ++removed_scored_outliers;
          const int code = std::max(so.obs.code, 1);
          auto it = std::lower_bound(s.removed_by_code.begin(), s.removed_by_code.end(), code,
                                     [](const TrackScore::RemovedByCode& r, int c) { return r.code < c; });
          if (it == s.removed_by_code.end() || it->code != code) it = s.removed_by_code.insert(it, {code, 0, 0});
          ++it->scored_removed;
          it->true_outliers_removed += outlier;
        }
        break;
      }
    }
  }
  for (std::size_t k = 0; k < s.per_frame.size(); ++k)
    s.per_frame[k].err_median_px = internal::percentile(&frame_err[k], 0.5);
  if (!kept_err.empty()) {
    double sum = 0;
    for (double e : kept_err) sum += e;
    s.err_mean_px = sum / double(kept_err.size());
    s.err_max_px = *std::max_element(kept_err.begin(), kept_err.end());
    s.err_median_px = internal::percentile(&kept_err, 0.5);
    s.err_p95_px = internal::percentile(&kept_err, 0.95);
  }
  s.beside_edge.err_median_px = internal::percentile(&beside_err, 0.5);
  s.beside_edge.err_p95_px = internal::percentile(&beside_err, 0.95);
  s.over_coarse_pct = pct(over_coarse, s.scored_kept);
  s.outliers_kept_pct = pct(over_outlier, s.scored_kept);
  s.true_outliers_removed = removed_scored_outliers;
  s.ransac_recall_pct = pct(removed_scored_outliers, s.true_outliers);
  s.ransac_precision_pct = pct(removed_scored_outliers, s.scored_removed);

  // Track lengths (kept observations).
  std::vector<double> lengths;
  lengths.reserve(tracks.size());
  s.length_histogram.assign(options.length_histogram_edges.size(), 0);
  for (const Track& t : tracks) {
    lengths.push_back(double(t.kept));
    s.length_max = std::max(s.length_max, t.kept);
    const std::vector<int>& e = options.length_histogram_edges;
    for (std::size_t b = e.size(); b-- > 0;)
      if (t.kept >= std::size_t(e[b])) {
        ++s.length_histogram[b];
        break;
      }
  }
  s.length_median = internal::percentile(&lengths, 0.5);
  s.length_p90 = internal::percentile(&lengths, 0.9);

  // Features per frame.
  if (!s.per_frame.empty()) {
    std::size_t total = 0, mn = std::numeric_limits<std::size_t>::max();
    for (const FrameTrackStats& fs : s.per_frame) {
      total += fs.kept;
      mn = std::min(mn, fs.kept);
    }
    s.features_per_frame_mean = double(total) / double(s.per_frame.size());
    s.features_per_frame_min = mn;
  }
  s.negative_plane_pct = pct(negative, s.kept);
  return s;
}

std::string TrackScore::summaryLine() const {
  return "track_err_px_median=" + fmt(err_median_px, 3) + " track_err_px_p95=" + fmt(err_p95_px, 3) +
         " outliers_kept_pct=" + fmt(outliers_kept_pct, 2) + " ransac_recall_pct=" + fmt(ransac_recall_pct, 2) +
         " tracks_per_frame=" + fmt(features_per_frame_mean, 1) + " neg_plane_pct=" + fmt(negative_plane_pct, 2);
}

std::string TrackScore::table() const {
  std::string t;
  auto row = [&](const std::string& name, const std::string& value, const std::string& note = "") {
    char buf[256];
    std::snprintf(buf, sizeof buf, "  %-40s %14s", name.c_str(), value.c_str());
    t += buf;
    if (!note.empty()) t += "  " + note;
    t += '\n';
  };
  auto n = [](std::size_t v) { return std::to_string(v); };
  const std::string thr = fmt(options.outlier_threshold_px, 1), coarse = fmt(options.coarse_threshold_px, 1);
  t += "feature tracks against the exact ground truth\n";
  row("observations (kept / removed)", n(kept) + " / " + n(removed));
  row("tracks", n(tracks));
  row("first observations", n(first), "(define the world point; not scored)");
  row("tracks without range / their later obs", n(tracks_no_range) + " / " + n(obs_no_range), "(not scored)");
  row("tracks on a depth edge / their later obs", n(tracks_depth_edge) + " / " + n(obs_depth_edge), "(not scored)");
  row("tracks beside a depth edge / their later obs", n(tracks_beside_edge) + " / " + n(beside_edge.kept + beside_edge.removed),
      "(another surface within " + std::to_string(options.support_radius_px) + " px; apart, below)");
  row("occluded / out-of-view observations", n(occluded) + " / " + n(out_of_view), "(not scored)");
  row("scored (kept / removed)", n(scored_kept) + " / " + n(scored_removed));
  row("error median [px]", fmt(err_median_px, 3), "(scored kept)");
  row("error p95 [px]", fmt(err_p95_px, 3));
  row("error mean / max [px]", fmt(err_mean_px, 3) + " / " + fmt(err_max_px, 2));
  row("kept > " + coarse + " px [%]", fmt(over_coarse_pct, 2));
  row("outliers kept (> " + thr + " px) [%]", fmt(outliers_kept_pct, 2));
  row("true outliers (> " + thr + " px) / removed", n(true_outliers) + " / " + n(true_outliers_removed),
      "(scored, kept + removed)");
  row("outlier rejection recall [%]", fmt(ransac_recall_pct, 2), "(true outliers removed)");
  row("outlier rejection precision [%]", fmt(ransac_precision_pct, 2), "(removed that are true outliers)");
  for (const RemovedByCode& r : removed_by_code)
    row("  removed with status " + std::to_string(r.code) + ": outliers / all",
        n(r.true_outliers_removed) + " / " + n(r.scored_removed),
        "(recall share " + fmt(true_outliers > 0 ? 100.0 * double(r.true_outliers_removed) / double(true_outliers) : NAN, 2) + " %)");
  row("beside a depth edge: following the other surface", n(tracks_other_surface), "(tracks; scored against it)");
  row("  error median / p95 [px]", fmt(beside_edge.err_median_px, 3) + " / " + fmt(beside_edge.err_p95_px, 3),
      "(kept; the surface followed)");
  row("  outliers kept / true outliers / removed", n(beside_edge.outliers_kept) + " / " + n(beside_edge.true_outliers) +
      " / " + n(beside_edge.true_outliers_removed));
  row("track length median / p90 / max", fmt(length_median, 0) + " / " + fmt(length_p90, 0) + " / " + n(length_max),
      "(kept observations per track)");
  const std::vector<int>& e = options.length_histogram_edges;
  for (std::size_t b = 0; b < e.size() && b < length_histogram.size(); ++b) {
    std::string range = b + 1 < e.size() ? std::string("[") : std::string(">= ");
    range += std::to_string(e[b]);
    if (b + 1 < e.size()) range += ", " + std::to_string(e[b + 1]) + ")";
    row("  tracks of length " + range, n(length_histogram[b]));
  }
  row("features per frame mean / min", fmt(features_per_frame_mean, 1) + " / " + n(features_per_frame_min),
      std::string("(") += n(per_frame.size()) + " frames)");
  row("on the negative plane [%]", fmt(negative_plane_pct, 2), "(kept observations, bearing z < 0)");
  return t;
}

void writeScoredTracksCsv(const std::string& path, const TrackScore& score) {
  std::string s = "#t_ns,track_id,u,v,status,true_u,true_v,err_px,truth_status,surface\n";
  s.reserve(s.size() + score.scored.size() * 96);
  for (const ScoredObservation& so : score.scored) {
    s += std::to_string(so.obs.t_ns) + ',' + std::to_string(so.obs.track_id) + ',' + internal::shortest(so.obs.px.x()) +
         ',' + internal::shortest(so.obs.px.y()) + ',' + std::to_string(so.obs.status == ObservationStatus::kRemoved ? std::max(so.obs.code, 1) : 0) +
         ',' + internal::shortest(so.true_px.x()) + ',' + internal::shortest(so.true_px.y()) + ',' +
         internal::shortest(so.err_px) + ',' + toString(so.truth) + ',' + std::to_string(so.surface) + '\n';
  }
  internal::writeFileAtomic(path, s);
}

}  // namespace palsim::eval
