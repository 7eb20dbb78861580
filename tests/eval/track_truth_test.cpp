// Ground truth of feature tracks (eval/sequence_truth.h, eval/track_score.h) on a short rendered
// sequence. The true tracks the scores are checked against come from an independent route: the
// ground-truth TUM poses, the calibration file and the renderer itself casting the exact ray of
// every sub-pixel (no range-map interpolation, no SequenceTruth).
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <string>
#include <vector>

#include "eval/sequence_truth.h"
#include "eval/track_score.h"
#include "render/image_io.h"
#include "render/renderer.h"
#include "scenes/palvio_room.h"
#include "sim/io/calibration_io.h"
#include "sim/sequence/config.h"
#include "sim/sequence/generator.h"
#include "tests/test_files.h"
#include "trajectories/trajectory_io.h"
#include "trajectories/trajectory_spec.h"

namespace fs = std::filesystem;
using namespace palsim;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The sequences use the shipped half-resolution PAL (config/calib/pal_640x480_camodocal.yaml, the
// same lens and band at 640 x 480): a quarter of the rendering cost.
// 1.2 s of fast motion, 10 Hz, 1 spp, small textures: 12 frames.
const char* kConfig = R"(name: eval_tracks
seed: 7
calibration: pal_half.yaml
scene:
  room_texture_size: 256
trajectory:
  type: palvio_motion
  duration_s: 1.2
  seed: 3
  yaw_rate_peak_radps: 2.2
camera:
  rate_hz: 10
  spp: 1
  sensor: {gamma: 1.0, read_noise_dn: 0, electrons_per_dn: 0}
)";

sequence::SequenceConfig makeSequence(const fs::path& root, const std::string& config_text, const fs::path& out,
                                      const sequence::ConfigOverrides& ov = {}) {
  fs::copy_file(PALSIM_SOURCE_DIR "/config/calib/pal_640x480_camodocal.yaml", root / "pal_half.yaml",
                fs::copy_options::overwrite_existing);
  std::ofstream(root / "config.yaml") << config_text;
  sequence::SequenceConfig c = sequence::loadSequenceConfig((root / "config.yaml").string(), PALSIM_SOURCE_DIR, ov);
  sequence::GenerateOptions o;
  o.out_dir = out.string();
  o.data_dir = PALSIM_SOURCE_DIR;
  sequence::generateSequence(c, o);
  return c;
}

std::vector<std::int64_t> readStamps(const fs::path& csv) {
  std::ifstream in(csv);
  std::vector<std::int64_t> t;
  std::string line;
  while (std::getline(in, line))
    if (!line.empty() && line[0] != '#') t.push_back(std::stoll(line.substr(0, line.find(','))));
  return t;
}

// The independent route: poses from a pose function of the IMU clock (the TUM file or a rebuilt
// spline), T_body_cam and td from the test's own config, the camera from calib/cam0_camodocal.yaml,
// and exact ranges from the renderer casting the very rays asked for.
struct Oracle {
  std::function<Eigen::Isometry3d(std::int64_t)> T_world_body;
  Eigen::Isometry3d T_body_cam = Eigen::Isometry3d::Identity();
  std::int64_t td_ns = 0, line_delay_ns = 0;
  camera::Camera cam;
  std::vector<std::int64_t> stamps;
  std::unique_ptr<scenes::Scene> scene;
  std::unique_ptr<render::Renderer> renderer;

  std::int64_t rowOffsetNs(double row) const { return std::llround(row * double(line_delay_ns)); }
  Eigen::Isometry3d T_world_cam(std::size_t k, double row) const {
    return T_world_body(stamps[k] + td_ns + rowOffsetNs(row)) * T_body_cam;
  }
  // Ranges [m] along camera-frame bearings of frame k, each ray at its row's time (NaN: no hit).
  std::vector<double> cast(std::size_t k, const std::vector<Eigen::Vector3d>& bearings,
                           const std::vector<double>& rows) const {
    const std::size_t n = bearings.size();
    std::vector<double> out(n, kNaN);
    if (n == 0) return out;
    std::vector<std::uint32_t> index(n), slot(n);
    std::vector<float> vignetting(n, 1.f), footprint(n, 1e-3f);
    std::vector<Eigen::Vector3f> dir(n), origin(n, Eigen::Vector3f::Zero());
    std::vector<std::int64_t> slot_time(n);
    for (std::size_t i = 0; i < n; ++i) {
      index[i] = std::uint32_t(i);
      slot[i] = std::uint32_t(i);
      dir[i] = bearings[i].normalized().cast<float>();
      slot_time[i] = rowOffsetNs(rows[i]);
    }
    render::RayView v;
    v.width = int(n);
    v.height = 1;
    v.spp = 1;
    v.pixel_count = n;
    v.pixel_index = index.data();
    v.vignetting = vignetting.data();
    v.center_direction = dir.data();
    v.time_slot = slot.data();
    v.origin = origin.data();
    v.direction = dir.data();
    v.footprint_rad = footprint.data();
    v.slot_time_ns = slot_time.data();
    v.slot_count = n;
    render::RenderOptions ro;
    ro.want_range = true;
    render::RenderOutput o;
    renderer->render(
        v, [&](std::int64_t t) { return Eigen::Isometry3d(T_world_body(t + td_ns) * T_body_cam); }, stamps[k], ro, &o);
    for (std::size_t i = 0; i < n; ++i)
      if (o.range_m[i] > 0) out[i] = o.range_m[i];
    return out;
  }
  // True pixel of X in frame k (rolling shutter: the row fixes the instant). False: not in view.
  bool project(std::size_t k, const Eigen::Vector3d& X_world, Eigen::Vector2d* px, double* row_out = nullptr) const {
    double row = line_delay_ns > 0 ? 0.5 * (cam.height() - 1) : 0.0;
    bool ok = false;
    for (int it = 0; it < 20; ++it) {
      ok = cam.project(T_world_cam(k, row).inverse() * X_world, px);
      if (!px->allFinite() || line_delay_ns == 0) break;
      const double next = std::clamp(px->y(), 0.0, double(cam.height() - 1));
      if (std::abs(next - row) < 1e-7) break;
      row = next;
    }
    if (row_out) *row_out = row;
    return ok;
  }
  double pixelAngle(const Eigen::Vector2d& px) const {
    Eigen::Vector3d a, b, c, d;
    cam.unproject(px - Eigen::Vector2d(0.5, 0), &a);
    cam.unproject(px + Eigen::Vector2d(0.5, 0), &b);
    cam.unproject(px - Eigen::Vector2d(0, 0.5), &c);
    cam.unproject(px + Eigen::Vector2d(0, 0.5), &d);
    return std::sqrt((b - a).cross(d - c).norm());
  }
};

std::unique_ptr<Oracle> makeOracle(const fs::path& seq, const sequence::SequenceConfig& config,
                                   std::function<Eigen::Isometry3d(std::int64_t)> pose) {
  auto o = std::make_unique<Oracle>();
  o->T_world_body = std::move(pose);
  o->T_body_cam = config.rig.T_body_cam;
  o->td_ns = std::llround(config.rig.td_s * 1e9);
  o->line_delay_ns = config.camera.line_delay_ns;
  o->cam = io::readCalibration((seq / "calib/cam0_camodocal.yaml").string()).camera;
  o->stamps = readStamps(seq / "mav0/cam0/data.csv");
  scenes::RoomOptions ro;
  ro.seed = config.scene.room_seed;
  ro.texture_size = config.scene.room_texture_size;
  o->scene = std::make_unique<scenes::Scene>(scenes::makePalvioRoom(ro));
  o->renderer = std::make_unique<render::Renderer>(*o->scene);
  return o;
}

// A track of the independent route: the surface point behind a frame-0 sub-pixel and its true pixel,
// distance and exact range (the ray from the camera towards the point) in every frame.
struct TrueTrack {
  std::int64_t id = 0;
  Eigen::Vector2d first_px;
  Eigen::Vector3d X_world;
  std::vector<bool> in_view;
  std::vector<Eigen::Vector2d> px;
  std::vector<double> distance, exact_range, sensitivity_px_per_m;
};

std::vector<TrueTrack> trueTracks(const Oracle& o, std::size_t first_frame, double step_u, double step_v) {
  std::vector<Eigen::Vector2d> pxs;
  std::vector<Eigen::Vector3d> bearings;
  std::vector<double> rows;
  for (double v = 3.37; v < o.cam.height() - 2; v += step_v)
    for (double u = 2.71; u < o.cam.width() - 2; u += step_u) {
      Eigen::Vector3d f;
      if (!o.cam.unproject(Eigen::Vector2d(u, v), &f)) continue;
      pxs.emplace_back(u, v);
      bearings.push_back(f);
      rows.push_back(v);
    }
  const std::vector<double> r0 = o.cast(first_frame, bearings, rows);
  std::vector<TrueTrack> tracks;
  for (std::size_t i = 0; i < pxs.size(); ++i) {
    if (!std::isfinite(r0[i])) continue;
    TrueTrack t;
    t.id = std::int64_t(1000 + i);
    t.first_px = pxs[i];
    t.X_world = o.T_world_cam(first_frame, rows[i]) * (r0[i] * bearings[i]);
    tracks.push_back(t);
  }
  const std::size_t n_frames = o.stamps.size();
  for (TrueTrack& t : tracks) {
    t.in_view.assign(n_frames, false);
    t.px.assign(n_frames, Eigen::Vector2d::Constant(kNaN));
    t.distance.assign(n_frames, kNaN);
    t.exact_range.assign(n_frames, kNaN);
    t.sensitivity_px_per_m.assign(n_frames, kNaN);
  }
  for (std::size_t k = first_frame + 1; k < n_frames; ++k) {
    std::vector<Eigen::Vector3d> dirs;
    std::vector<double> krows;
    std::vector<std::size_t> who;
    for (std::size_t i = 0; i < tracks.size(); ++i) {
      TrueTrack& t = tracks[i];
      double row = 0;
      t.in_view[k] = o.project(k, t.X_world, &t.px[k], &row);
      if (!t.px[k].allFinite()) continue;
      const Eigen::Vector3d X_cam = o.T_world_cam(k, row).inverse() * t.X_world;
      t.distance[k] = X_cam.norm();
      // px per metre of displacement along the first ray: how a range error shows in frame k.
      const Eigen::Vector3d f_world =
          (t.X_world - o.T_world_cam(first_frame, t.first_px.y()).translation()).normalized();
      Eigen::Vector2d px2;
      o.project(k, t.X_world + 1e-3 * f_world, &px2);
      t.sensitivity_px_per_m[k] = (px2 - t.px[k]).norm() / 1e-3;
      if (!t.in_view[k]) continue;
      dirs.push_back(X_cam);
      krows.push_back(row);
      who.push_back(i);
    }
    const std::vector<double> r = o.cast(k, dirs, krows);
    for (std::size_t j = 0; j < who.size(); ++j) tracks[who[j]].exact_range[k] = r[j];
  }
  return tracks;
}

// The track file of the true tracks: the first pixel, then the true pixel in every frame it projects
// into the valid region.
std::vector<eval::TrackObservation> trackFile(const std::vector<TrueTrack>& tracks, const Oracle& o,
                                              std::size_t first_frame = 0) {
  std::vector<eval::TrackObservation> obs;
  for (const TrueTrack& t : tracks) {
    obs.push_back({o.stamps[first_frame], t.id, t.first_px, eval::ObservationStatus::kKept, 0});
    for (std::size_t k = first_frame + 1; k < o.stamps.size(); ++k)
      if (t.in_view[k]) obs.push_back({o.stamps[k], t.id, t.px[k], eval::ObservationStatus::kKept, 0});
  }
  return obs;
}

double median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  std::nth_element(v.begin(), v.begin() + std::ptrdiff_t(v.size() / 2), v.end());
  return v[v.size() / 2];
}
double quantile(std::vector<double> v, double p) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, std::size_t(std::ceil(p * double(v.size()))) - 1)];
}

class TrackTruth : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const auto t0 = std::chrono::steady_clock::now();
    root_ = palsim::testing::freshTempDir("palsim_eval", "tracks");
    seq_ = root_ / "seq";
    config_ = makeSequence(root_, kConfig, seq_);
    const auto t1 = std::chrono::steady_clock::now();
    truth_ = std::make_unique<eval::SequenceTruth>(seq_.string());
    // Independent poses: groundtruth.tum at the frame instants (the generator puts t_k + td 1 ns
    // after an IMU stamp when the exposure is 0; the body moves < 1e-8 m in 2 ns).
    auto tum = std::make_shared<trajectories::PoseList>(trajectories::readTumFile((seq_ / "groundtruth.tum").string()));
    oracle_ = makeOracle(seq_, config_, [tum](std::int64_t t) {
      const auto it = std::lower_bound(tum->begin(), tum->end(), t - 2,
                                       [](const trajectories::TimedPose& p, std::int64_t x) { return p.t_ns < x; });
      if (it == tum->end() || std::llabs(it->t_ns - t) > 2)
        throw std::runtime_error("no TUM pose within 2 ns of " + std::to_string(t));
      return it->T_world_body();
    });
    tracks_ = trueTracks(*oracle_, 0, 9.3, 8.9);
    clean_ = trackFile(tracks_, *oracle_);
    const auto t2 = std::chrono::steady_clock::now();
    score_ = eval::scoreTracks(*truth_, clean_);
    const auto t3 = std::chrono::steady_clock::now();
    auto s = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };
    std::printf("generate %.2f s, independent tracks %.2f s, scoring %zu observations of %zu tracks %.3f s\n%s\n%s",
                s(t0, t1), s(t1, t2), clean_.size(), tracks_.size(), s(t2, t3), score_.summaryLine().c_str(),
                score_.table().c_str());
  }
  static void TearDownTestSuite() {
    truth_.reset();
    oracle_.reset();
    fs::remove_all(root_);
  }

  // The clean score's entry of (track, frame), or nullptr.
  static const eval::ScoredObservation* find(const eval::TrackScore& s, std::int64_t id, std::size_t frame) {
    for (const eval::ScoredObservation& so : s.scored)
      if (so.obs.track_id == id && so.frame == frame) return &so;
    return nullptr;
  }
  static const TrueTrack& track(std::int64_t id) {
    for (const TrueTrack& t : tracks_)
      if (t.id == id) return t;
    throw std::runtime_error("no track");
  }

  static fs::path root_, seq_;
  static sequence::SequenceConfig config_;
  static std::unique_ptr<eval::SequenceTruth> truth_;
  static std::unique_ptr<Oracle> oracle_;
  static std::vector<TrueTrack> tracks_;
  static std::vector<eval::TrackObservation> clean_;
  static eval::TrackScore score_;
};
fs::path TrackTruth::root_, TrackTruth::seq_;
sequence::SequenceConfig TrackTruth::config_;
std::unique_ptr<eval::SequenceTruth> TrackTruth::truth_;
std::unique_ptr<Oracle> TrackTruth::oracle_;
std::vector<TrueTrack> TrackTruth::tracks_;
std::vector<eval::TrackObservation> TrackTruth::clean_;
eval::TrackScore TrackTruth::score_;

}  // namespace

// (a) True tracks score at the error the truth's own construction allows. Derivation of the bound,
// per observation k of a track first seen at sub-pixel p of frame 0:
//  - poses: SequenceTruth's spline reproduces the TUM poses to 1e-9 m (checked at load), the TUM
//    pose is 1 ns from the frame instant: < 1e-8 m, i.e. < 1e-5 px here;
//  - the world point: the range at p comes from a plane through the cell's four pixel-centre ranges
//    (float32, rendered with float32 poses: ~1e-6 m), exact for planes; for a non-planar patch the
//    error along the ray is at most about three times the patch's plane residual (a step J through
//    3 x 3 centres leaves a residual J / 3; the residual is below a quarter footprint, else the
//    track is a depth edge). A range error dr moves the point's pixel in frame k
//    by sensitivity_k * dr (px per metre along the first ray, computed by the test);
//  - lateral float32 errors (renderer positions, directions): ~1e-6 m at > 1 m: < 1e-3 px.
// bound_k = sensitivity_k * (3 * residual + 4e-6 * range + 2e-6) + 1e-3 px. Sub-pixel thin
// structures (thinner than the cell, missing all four centres) escape any range-map truth: a few
// observations per thousand may exceed it.
TEST_F(TrackTruth, TrueTracksScoreWithinTheDerivedBound) {
  ASSERT_GT(score_.scored_kept, 3000u);
  std::vector<double> err, bound;
  std::size_t over = 0;
  for (const eval::ScoredObservation& so : score_.scored) {
    if (so.truth != eval::TruthStatus::kScored) continue;
    const TrueTrack& t = track(so.obs.track_id);
    const eval::WorldPoint wp = truth_->worldPoint(0, t.first_px);
    ASSERT_EQ(wp.status, eval::PointStatus::kOk);
    const double b = t.sensitivity_px_per_m[so.frame] * (3 * wp.plane_residual_m + 4e-6 * wp.range_m + 2e-6) + 1e-3;
    err.push_back(so.err_px);
    bound.push_back(b);
    if (so.err_px > b) {
      ++over;
      if (over <= 5)
        std::printf("over the bound: track %lld frame %zu err %.4f px bound %.4f px (first px %.2f %.2f)\n",
                    (long long)so.obs.track_id, so.frame, so.err_px, b, t.first_px.x(), t.first_px.y());
    }
  }
  std::printf("true tracks: %zu scored, err median %.2e p95 %.2e max %.2e px; bound median %.2e p95 %.2e px; "
              "%zu over the bound\n",
              err.size(), median(err), quantile(err, 0.95), quantile(err, 1.0), median(bound), quantile(bound, 0.95),
              over);
  EXPECT_LE(double(over), 0.005 * double(err.size()));
  // The bound's floor dominates on planar cells (most of a room): median and p95 far below 0.01 px.
  EXPECT_LT(score_.err_median_px, 2e-3);
  EXPECT_LT(score_.err_p95_px, 1e-2);
  EXPECT_EQ(score_.outliers_kept_pct, 0.0);
  // The world point itself: SequenceTruth's against the exact ray's.
  std::vector<double> dX;
  for (const TrueTrack& t : tracks_) {
    const eval::WorldPoint wp = truth_->worldPoint(0, t.first_px);
    if (wp.status == eval::PointStatus::kOk) dX.push_back((wp.X_world - t.X_world).norm());
  }
  std::printf("world points: %zu, |X_truth - X_exact| median %.2e p95 %.2e m\n", dX.size(), median(dX),
              quantile(dX, 0.95));
  EXPECT_LT(median(dX), 1e-5);
}

// Render <-> truth: for visible observations, frame k's range map at the true pixel and the exact ray
// towards the point both give |X - c_k|.
TEST_F(TrackTruth, RangeMapsAgreeWithTheTrueDistanceOfVisiblePoints) {
  std::map<std::size_t, std::vector<float>> maps;
  const int w = oracle_->cam.width(), h = oracle_->cam.height();
  std::vector<double> rel_map, rel_exact;
  std::size_t within_fp = 0, n_map = 0;
  for (const eval::ScoredObservation& so : score_.scored) {
    if (so.truth != eval::TruthStatus::kScored) continue;
    const TrueTrack& t = track(so.obs.track_id);
    const double d = t.distance[so.frame];
    if (std::isfinite(t.exact_range[so.frame])) rel_exact.push_back(std::abs(t.exact_range[so.frame] - d) / d);
    if (!maps.count(so.frame)) {
      int ww = 0, hh = 0;
      maps[so.frame] = render::readExr(truth_->rangeMapPath(so.frame), &ww, &hh);
      ASSERT_EQ(ww, w);
    }
    const std::vector<float>& m = maps[so.frame];
    const Eigen::Vector2d& q = t.px[so.frame];
    const int u0 = int(std::floor(q.x())), v0 = int(std::floor(q.y()));
    if (u0 < 0 || v0 < 0 || u0 + 1 >= w || v0 + 1 >= h) continue;
    double inv[4];
    bool all = true;
    for (int c = 0; c < 4; ++c) {
      const float r = m[std::size_t(v0 + c / 2) * w + u0 + c % 2];
      all = all && r > 0;
      inv[c] = 1.0 / r;
    }
    if (!all) continue;
    // Bilinear in inverse range (linear in the bearing on a plane).
    const double fx = q.x() - u0, fy = q.y() - v0;
    const double r = 1.0 / ((1 - fy) * ((1 - fx) * inv[0] + fx * inv[1]) + fy * ((1 - fx) * inv[2] + fx * inv[3]));
    ++n_map;
    rel_map.push_back(std::abs(r - d) / d);
    if (std::abs(r - d) <= 0.5 * d * oracle_->pixelAngle(q)) ++within_fp;
  }
  std::printf("range map at the true pixel: %zu, |r - d| / d median %.2e p95 %.2e; within half a footprint %.2f %%; "
              "exact ray |r - d| / d median %.2e p99 %.2e\n",
              n_map, median(rel_map), quantile(rel_map, 0.95), 100.0 * double(within_fp) / double(n_map),
              median(rel_exact), quantile(rel_exact, 0.99));
  ASSERT_GT(n_map, 3000u);
  EXPECT_LT(median(rel_map), 1e-4);
  EXPECT_GE(double(within_fp), 0.98 * double(n_map));
  EXPECT_LT(quantile(rel_exact, 0.99), 1e-4);
}

// (b) An injected offset of 2 px is measured as 2 px, up to the observation's own true error
// (|e + o| lies in [|o| - |e|, |o| + |e|]); a drifting track's errors grow as injected.
TEST_F(TrackTruth, OffsetsAndDriftAreMeasuredAsInjected) {
  std::vector<eval::TrackObservation> obs = clean_;
  std::map<std::pair<std::int64_t, std::int64_t>, Eigen::Vector2d> injected;
  std::size_t n = 0;
  for (const eval::ScoredObservation& so : score_.scored)
    if (so.truth == eval::TruthStatus::kScored && (n++ % 7) == 0) injected[{so.obs.t_ns, so.obs.track_id}] = {2.0, 0.0};
  // Drift: tracks scored in every frame get 0.3 px per frame along v.
  std::vector<std::int64_t> drifting;
  for (const TrueTrack& t : tracks_) {
    bool all = true;
    for (std::size_t k = 1; k < oracle_->stamps.size(); ++k) {
      const eval::ScoredObservation* so = find(score_, t.id, k);
      all = all && so && so->truth == eval::TruthStatus::kScored;
    }
    if (all && drifting.size() < 5) drifting.push_back(t.id);
  }
  ASSERT_EQ(drifting.size(), 5u);
  for (std::int64_t id : drifting)
    for (std::size_t k = 1; k < oracle_->stamps.size(); ++k) injected[{oracle_->stamps[k], id}] = {0.0, 0.3 * double(k)};
  for (eval::TrackObservation& o : obs) {
    const auto it = injected.find({o.t_ns, o.track_id});
    if (it != injected.end()) o.px += it->second;
  }
  const eval::TrackScore s = eval::scoreTracks(*truth_, obs);
  std::size_t checked = 0;
  for (const eval::ScoredObservation& so : s.scored) {
    const auto it = injected.find({so.obs.t_ns, so.obs.track_id});
    if (it == injected.end()) continue;
    const eval::ScoredObservation* clean = find(score_, so.obs.track_id, so.frame);
    ASSERT_TRUE(clean);
    ASSERT_EQ(so.truth, eval::TruthStatus::kScored);
    const double o = it->second.norm();
    EXPECT_GE(so.err_px, o - clean->err_px - 1e-9);
    EXPECT_LE(so.err_px, o + clean->err_px + 1e-9);
    ++checked;
  }
  EXPECT_GT(checked, 500u);
  for (std::int64_t id : drifting)
    for (std::size_t k = 2; k < oracle_->stamps.size(); ++k)
      EXPECT_GT(find(s, id, k)->err_px, find(s, id, k - 1)->err_px + 0.29) << id << " " << k;
}

// (b2) A feature beside a silhouette may follow the other surface: its patch has both in view. Such
// tracks are counted apart (beside_edge), their errors against the point where the first pixel's ray
// meets the surface they follow. Built here the independent way: three pixel centres of the other
// surface (exact rays of the renderer) span its plane, the first ray meets it at X_ref, and a track
// follows X_ref's true pixels. It must be measured against that surface (surface >= 1) with the error
// the truth's float32 construction allows, and against the first pixel's surface when
// support_radius_px = 0 (errors of the parallax between the two depths). A drift of 5 px on top
// still shows, as an outlier of the bucket: no candidate explains it. The clean tracks, which follow
// their own surface, never switch.
TEST_F(TrackTruth, TracksBesideASilhouetteAreScoredAgainstTheSurfaceTheyFollow) {
  EXPECT_GT(score_.tracks_beside_edge, 0u);
  EXPECT_EQ(score_.tracks_other_surface, 0u);
  for (const eval::ScoredObservation& so : score_.scored) ASSERT_EQ(so.surface, 0);

  const int R = eval::TrackScoreOptions().support_radius_px;
  int ww = 0, hh = 0;
  const std::vector<float> m0 = render::readExr(truth_->rangeMapPath(0), &ww, &hh);
  const std::vector<std::int64_t>& t = oracle_->stamps;
  std::vector<eval::TrackObservation> obs, drifted;
  std::vector<std::int64_t> ids;
  std::int64_t id = 1;
  for (int v = 12; v + 12 < hh && ids.size() < 6; v += 2)
    for (int u = 12; u + 12 < ww && ids.size() < 6; u += 2) {
      const Eigen::Vector2d p(u + 0.25, v + 0.25);
      const eval::WorldPoint wp = truth_->worldPoint(0, p);
      if (wp.status != eval::PointStatus::kOk) continue;
      const std::vector<eval::SurfacePoint> other = truth_->surfacesBeside(0, p, wp, R);
      if (other.size() != 1 || std::abs(other[0].range_m - wp.range_m) < 0.25 * wp.range_m) continue;
      // A clean silhouette: every pixel of the window within 8 % of either depth (two surfaces that
      // are not seen at grazing incidence). The other surface's pixel centres are those near its depth.
      bool clean = true;
      std::vector<std::pair<double, Eigen::Vector2d>> cand;
      for (int y = v - R; y <= v + R && clean; ++y)
        for (int x = u - R; x <= u + R && clean; ++x) {
          const double r = m0[std::size_t(y) * ww + x];
          const bool at_own = std::abs(r - wp.range_m) < 0.08 * wp.range_m;
          const bool at_other = std::abs(r - other[0].range_m) < 0.08 * other[0].range_m;
          clean = at_own || at_other;
          if (at_other && !at_own) cand.emplace_back((Eigen::Vector2d(x, y) - p).norm(), Eigen::Vector2d(x, y));
        }
      if (!clean) continue;
      std::sort(cand.begin(), cand.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
      if (cand.size() < 12) continue;
      // Three well-spread centres among the nearest twelve: the first, the farthest from it, and the
      // one farthest from their line.
      std::vector<Eigen::Vector2d> q = {cand[0].second};
      std::size_t b = 1;
      for (std::size_t i = 1; i < 12; ++i)
        if ((cand[i].second - q[0]).norm() > (cand[b].second - q[0]).norm()) b = i;
      q.push_back(cand[b].second);
      const Eigen::Vector2d d = (q[1] - q[0]).normalized();
      std::size_t c = 1;
      auto off = [&](const Eigen::Vector2d& x) { return std::abs(d.x() * (x - q[0]).y() - d.y() * (x - q[0]).x()); };
      for (std::size_t i = 1; i < 12; ++i)
        if (off(cand[i].second) > off(cand[c].second)) c = i;
      if (off(cand[c].second) < 1.5) continue;  // collinear: no plane
      q.push_back(cand[c].second);
      std::vector<Eigen::Vector3d> f(3);
      std::vector<double> rows(3);
      for (int i = 0; i < 3; ++i) {
        oracle_->cam.unproject(q[std::size_t(i)], &f[std::size_t(i)]);
        rows[std::size_t(i)] = q[std::size_t(i)].y();
      }
      const std::vector<double> r = oracle_->cast(0, f, rows);
      if (!std::isfinite(r[0]) || !std::isfinite(r[1]) || !std::isfinite(r[2])) continue;
      const Eigen::Isometry3d T0 = oracle_->T_world_cam(0, p.y());
      const Eigen::Vector3d X0 = r[0] * f[0], X1 = r[1] * f[1], X2 = r[2] * f[2];  // camera frame 0
      const Eigen::Vector3d n = (X1 - X0).cross(X2 - X0).normalized();
      Eigen::Vector3d fp;
      oracle_->cam.unproject(p, &fp);
      const double lambda = n.dot(X0) / n.dot(fp);
      if (!(lambda > 0)) continue;
      const Eigen::Vector3d X_ref = T0 * (lambda * fp);
      // The truth's candidate is that point (float32 ranges; a few 1e-4 m at a few metres).
      EXPECT_NEAR((other[0].X_world - X_ref).norm(), 0.0, 2e-4 * lambda + 1e-4)
          << p.transpose() << " own " << wp.range_m << " other " << other[0].range_m << " (" << other.size()
          << ") lambda " << lambda << " q " << q[0].transpose() << " / " << q[1].transpose() << " / "
          << q[2].transpose() << " map " << m0[std::size_t(q[0].y()) * ww + std::size_t(q[0].x())] << " cast " << r[0]
          << " " << r[1] << " " << r[2];
      std::size_t in_view = 0;
      obs.push_back({t[0], id, p, eval::ObservationStatus::kKept, 0});
      drifted.push_back(obs.back());
      for (std::size_t k = 1; k < t.size(); ++k) {
        Eigen::Vector2d px;
        if (!oracle_->project(k, X_ref, &px)) continue;
        ++in_view;
        obs.push_back({t[k], id, px, eval::ObservationStatus::kKept, 0});
        drifted.push_back({t[k], id, px + Eigen::Vector2d(0, k >= 3 ? 5.0 : 0.0), eval::ObservationStatus::kKept, 0});
      }
      if (in_view < 6) {
        while (!obs.empty() && obs.back().track_id == id) obs.pop_back();
        while (!drifted.empty() && drifted.back().track_id == id) drifted.pop_back();
        continue;
      }
      ids.push_back(id++);
    }
  ASSERT_GE(ids.size(), 3u);

  const eval::TrackScore s = eval::scoreTracks(*truth_, obs);
  EXPECT_EQ(s.tracks_other_surface, ids.size());
  // Apart from the statistics: none of them is scored, none is an outlier against the surface followed.
  EXPECT_EQ(s.scored_kept, 0u);
  EXPECT_EQ(s.beside_edge.kept, obs.size() - ids.size() - s.out_of_view);
  EXPECT_EQ(s.beside_edge.outliers_kept, 0u);
  eval::TrackScoreOptions own_only;
  own_only.support_radius_px = 0;
  const eval::TrackScore s0 = eval::scoreTracks(*truth_, obs, own_only);
  EXPECT_EQ(s0.tracks_beside_edge, 0u);
  EXPECT_EQ(s0.tracks_other_surface, 0u);
  const eval::TrackScore sd = eval::scoreTracks(*truth_, drifted);
  EXPECT_GT(sd.beside_edge.outliers_kept, 0u);
  EXPECT_EQ(sd.beside_edge.true_outliers, sd.beside_edge.outliers_kept);
  EXPECT_EQ(sd.true_outliers, 0u);  // beside_edge tracks are counted apart
  for (const std::int64_t i : ids) {
    double worst = 0, worst_own = 0;
    std::size_t scored = 0;
    for (const eval::ScoredObservation& so : s.scored) {
      if (so.obs.track_id != i || so.truth == eval::TruthStatus::kFirst) continue;
      EXPECT_GE(so.surface, 1);
      if (so.truth != eval::TruthStatus::kBesideEdge) continue;
      ++scored;
      worst = std::max(worst, so.err_px);
    }
    for (const eval::ScoredObservation& so : s0.scored)
      if (so.obs.track_id == i && so.truth == eval::TruthStatus::kScored) worst_own = std::max(worst_own, so.err_px);
    std::printf("track %lld beside a silhouette: %zu scored, worst error %.2g px against the surface it follows, %.2f px "
                "against its first pixel's\n", (long long)i, scored, worst, worst_own);
    EXPECT_GE(scored, 3u) << i;
    EXPECT_LT(worst, 0.01) << i;       // the other surface's point, as followed
    EXPECT_GT(worst_own, 0.3) << i;    // the first pixel's point: the two depths' parallax
    // Whichever candidate the drifted track is scored against, 5 px of drift show (less at most the
    // distance of that candidate's pixel from the followed one).
    for (const eval::ScoredObservation& so : sd.scored)
      if (so.obs.track_id == i && so.truth == eval::TruthStatus::kBesideEdge && so.frame >= 3) {
        const eval::ScoredObservation* own = find(s0, i, so.frame);
        ASSERT_TRUE(own);
        EXPECT_GE(so.err_px, 5.0 - std::max(find(s, i, so.frame)->err_px, own->err_px) - 0.01) << i << " " << so.frame;
        EXPECT_GT(so.err_px, 1.0) << i << " " << so.frame;
      }
  }
}

// (c) Status 1 and > 3 px injections: recall, precision and outliers kept are exact counts.
TEST_F(TrackTruth, OutlierRejectionRecallAndPrecisionAreExact) {
  std::vector<eval::TrackObservation> obs = clean_;
  // Scored observations of the clean run, in a fixed order; groups: A kept +5 px (missed outliers),
  // B removed +5 px (caught), C removed unchanged (wrongly removed), D kept +2 px (> 1 px, inliers).
  std::map<std::pair<std::int64_t, std::int64_t>, char> group;
  std::size_t i = 0, a = 0, b = 0, c = 0, dd = 0;
  for (const eval::ScoredObservation& so : score_.scored) {
    if (so.truth != eval::TruthStatus::kScored) continue;
    const std::size_t slot = i++ % 13;
    char g = 0;
    if (slot == 0 && a < 30) g = 'A', ++a;
    else if (slot == 3 && b < 20) g = 'B', ++b;
    else if (slot == 6 && c < 10) g = 'C', ++c;
    else if (slot == 9 && dd < 15) g = 'D', ++dd;
    if (g) group[{so.obs.t_ns, so.obs.track_id}] = g;
  }
  ASSERT_EQ(a + b + c + dd, 75u);
  for (eval::TrackObservation& o : obs) {
    const auto it = group.find({o.t_ns, o.track_id});
    if (it == group.end()) continue;
    if (it->second == 'A' || it->second == 'B') o.px += Eigen::Vector2d(3.0, 4.0);  // 5 px
    if (it->second == 'D') o.px += Eigen::Vector2d(0.0, 2.0);
    if (it->second == 'B' || it->second == 'C') o.status = eval::ObservationStatus::kRemoved;
    // B (5 px, removed) split between two stage codes: codes 3 and 7 (C: no code, counts as 1).
    if (it->second == 'B') o.code = (o.track_id % 2) ? 3 : 7;
  }
  const eval::TrackScore s = eval::scoreTracks(*truth_, obs);
  ASSERT_EQ(score_.over_coarse_pct, 0.0);  // the clean run has no error above 1 px
  EXPECT_EQ(s.removed, 30u);
  EXPECT_EQ(s.scored_removed, 30u);
  EXPECT_EQ(s.scored_kept, score_.scored_kept - 30);
  EXPECT_EQ(s.true_outliers, 50u);
  EXPECT_EQ(s.true_outliers_removed, 20u);
  EXPECT_DOUBLE_EQ(s.ransac_recall_pct, 100.0 * 20 / 50);
  EXPECT_DOUBLE_EQ(s.ransac_precision_pct, 100.0 * 20 / 30);
  EXPECT_DOUBLE_EQ(s.outliers_kept_pct, 100.0 * 30 / double(s.scored_kept));
  EXPECT_DOUBLE_EQ(s.over_coarse_pct, 100.0 * 45 / double(s.scored_kept));
  // Per stage code: C (10, none an outlier) under 1, B's 20 outliers under 3 and 7.
  ASSERT_EQ(s.removed_by_code.size(), 3u);
  EXPECT_EQ(s.removed_by_code[0].code, 1);
  EXPECT_EQ(s.removed_by_code[0].scored_removed, 10u);
  EXPECT_EQ(s.removed_by_code[0].true_outliers_removed, 0u);
  EXPECT_EQ(s.removed_by_code[1].code, 3);
  EXPECT_EQ(s.removed_by_code[2].code, 7);
  EXPECT_EQ(s.removed_by_code[1].true_outliers_removed + s.removed_by_code[2].true_outliers_removed, 20u);
  EXPECT_EQ(s.removed_by_code[1].scored_removed, s.removed_by_code[1].true_outliers_removed);
  EXPECT_NE(s.table().find("removed with status 3"), std::string::npos);
  // The summary line carries them.
  const std::string line = s.summaryLine();
  EXPECT_NE(line.find("ransac_recall_pct=40.00"), std::string::npos) << line;
  EXPECT_NE(line.find("outliers_kept_pct="), std::string::npos);
  EXPECT_NE(line.find("neg_plane_pct="), std::string::npos);
  // Per-frame counts add up.
  std::size_t kept = 0, removed = 0, outliers = 0;
  for (const eval::FrameTrackStats& f : s.per_frame) kept += f.kept, removed += f.removed, outliers += f.outliers_kept;
  EXPECT_EQ(kept, s.kept);
  EXPECT_EQ(removed, 30u);
  EXPECT_EQ(outliers, 30u);
}

// (d) No range, depth edges, occlusions and out-of-view observations are counted apart, each checked
// against the independent route.
TEST_F(TrackTruth, UnscorableCasesAreCountedApart) {
  const int w = oracle_->cam.width(), h = oracle_->cam.height();
  std::vector<eval::TrackObservation> obs = clean_;
  const std::vector<std::int64_t>& t = oracle_->stamps;
  // No range: inside the lens's central hole, outside the image.
  const std::vector<Eigen::Vector2d> no_range = {{0.5 * w + 0.3, 0.5 * h + 0.2}, {-3, -3}, {w + 2.0, 10}};
  std::int64_t id = 1;
  for (const Eigen::Vector2d& p : no_range) {
    obs.push_back({t[0], id, p, eval::ObservationStatus::kKept, 0});
    obs.push_back({t[1], id, p, eval::ObservationStatus::kKept, 0});
    obs.push_back({t[2], id, p, eval::ObservationStatus::kKept, 0});
    ++id;
  }
  // Depth edges: cells of frame 0 whose horizontal neighbours jump by more than 30 % in range.
  int ww = 0, hh = 0;
  const std::vector<float> m0 = render::readExr(truth_->rangeMapPath(0), &ww, &hh);
  std::vector<Eigen::Vector2d> edges;
  for (int v = 10; v + 1 < h && edges.size() < 6; v += 7)
    for (int u = 10; u + 1 < w && edges.size() < 6; ++u) {
      const float a = m0[std::size_t(v) * w + u], b = m0[std::size_t(v) * w + u + 1];
      const float c = m0[std::size_t(v + 1) * w + u], d = m0[std::size_t(v + 1) * w + u + 1];
      if (a > 0 && b > 0 && c > 0 && d > 0 && std::max(a, b) > 1.3f * std::min(a, b) &&
          std::max(c, d) > 1.3f * std::min(c, d)) {
        edges.emplace_back(u + 0.5, v + 0.5);
        u += 40;
      }
    }
  ASSERT_GE(edges.size(), 3u);
  const std::int64_t first_edge_id = id;
  for (const Eigen::Vector2d& p : edges) {
    EXPECT_EQ(truth_->worldPoint(0, p).status, eval::PointStatus::kDepthEdge) << p.transpose();
    obs.push_back({t[0], id, p, eval::ObservationStatus::kKept, 0});
    obs.push_back({t[3], id, p, eval::ObservationStatus::kKept, 0});
    ++id;
  }
  // Out of view: observations of the true tracks in frames where they do not project (those of
  // tracks without a world point count under their track's status).
  std::size_t added_out = 0, added_no_range = 0, added_edge = 0;
  for (const TrueTrack& tr : tracks_) {
    const eval::PointStatus st = truth_->worldPoint(0, tr.first_px).status;
    for (std::size_t k = 1; k < t.size(); ++k)
      if (!tr.in_view[k]) {
        obs.push_back({t[k], tr.id, tr.first_px, eval::ObservationStatus::kKept, 0});
        ++(st == eval::PointStatus::kOk ? added_out : st == eval::PointStatus::kNoRange ? added_no_range : added_edge);
      }
  }
  const eval::TrackScore s = eval::scoreTracks(*truth_, obs);
  std::printf("no_range %zu/%zu depth_edge %zu/%zu occluded %zu out_of_view %zu (added %zu) scored %zu\n",
              s.tracks_no_range, s.obs_no_range, s.tracks_depth_edge, s.obs_depth_edge, s.occluded, s.out_of_view,
              added_out, s.scored_kept);
  EXPECT_EQ(s.tracks_no_range, score_.tracks_no_range + no_range.size());
  EXPECT_EQ(s.obs_no_range, score_.obs_no_range + 2 * no_range.size() + added_no_range);
  EXPECT_EQ(s.tracks_depth_edge, score_.tracks_depth_edge + edges.size());
  EXPECT_EQ(s.obs_depth_edge, score_.obs_depth_edge + edges.size() + added_edge);
  EXPECT_EQ(s.out_of_view, score_.out_of_view + added_out);
  EXPECT_EQ(s.occluded, score_.occluded);
  EXPECT_EQ(s.observations, s.first + s.obs_no_range + s.obs_depth_edge + s.occluded + s.out_of_view + s.scored_kept +
                                s.scored_removed + s.beside_edge.kept + s.beside_edge.removed);
  for (const eval::ScoredObservation& so : s.scored)
    if (so.obs.track_id >= first_edge_id && so.obs.track_id < id && so.truth != eval::TruthStatus::kFirst) {
      EXPECT_EQ(so.truth, eval::TruthStatus::kDepthEdge);
    }

  // Occlusions of the clean true tracks, against the exact ray from the camera towards the point:
  // every observation the truth calls occluded has something clearly nearer on that ray, and every
  // observation with an occluder nearer by more than 5 cm + a footprint is called occluded — except
  // where the true pixel is within a pixel of an occluding contour (at_depth_edge), which a range
  // map cannot resolve; those are few.
  std::size_t occluded = 0, clear_occlusions = 0, at_edge = 0, later = 0;
  for (const eval::ScoredObservation& so : score_.scored) {
    if (so.truth == eval::TruthStatus::kFirst || so.truth == eval::TruthStatus::kNoRange ||
        so.truth == eval::TruthStatus::kDepthEdge)
      continue;
    const TrueTrack& tr = track(so.obs.track_id);
    const double d = tr.distance[so.frame], r = tr.exact_range[so.frame];
    ++later;
    if (so.at_depth_edge) {
      ++at_edge;
      continue;
    }
    if (so.truth == eval::TruthStatus::kOccluded) {
      ++occluded;
      EXPECT_LT(r, d - 1e-3) << so.obs.track_id << " frame " << so.frame;
    }
    if (tr.in_view[so.frame] && r < d - 0.05 - d * oracle_->pixelAngle(tr.px[so.frame])) {
      ++clear_occlusions;
      const eval::Projection pr = truth_->project(so.frame, tr.X_world);
      EXPECT_EQ(so.truth, eval::TruthStatus::kOccluded)
          << so.obs.track_id << " frame " << so.frame << " d " << d << " exact " << r << " map " << pr.map_range_m
          << " px " << pr.px.transpose() << " indep px " << tr.px[so.frame].transpose();
    }
    if (so.truth == eval::TruthStatus::kOutOfView) {
      EXPECT_FALSE(tr.in_view[so.frame]);
    }
  }
  std::printf("occluded %zu (clear occlusions by the exact ray %zu); true pixel at a depth edge %zu of %zu\n",
              occluded, clear_occlusions, at_edge, later);
  EXPECT_GT(clear_occlusions, 0u);
  EXPECT_LT(double(at_edge), 0.08 * double(later));

  // Grazing planes are not depth edges: floor cells (every corner's range equals the ray's
  // intersection with z = 0) seen more than 70 degrees from the floor normal.
  std::size_t floor_cells = 0;
  double max_step = 0;
  const Eigen::Isometry3d T0 = oracle_->T_world_cam(0, 0);
  for (int v = 2; v + 2 < h; v += 3)
    for (int u = 2; u + 2 < w; u += 3) {
      bool on_floor = true;
      double cos_inc = 1, r_min = 1e9, r_max = 0;
      for (int c = 0; c < 16 && on_floor; ++c) {  // the 4 x 4 pixels around the cell
        const int uu = u - 1 + c % 4, vv = v - 1 + c / 4;
        Eigen::Vector3d f;
        const float r = m0[std::size_t(vv) * w + uu];
        if (!oracle_->cam.unproject(Eigen::Vector2d(uu, vv), &f) || !(r > 0)) {
          on_floor = false;
          break;
        }
        const Eigen::Vector3d dir = T0.linear() * f;
        const double s_floor = dir.z() < 0 ? -T0.translation().z() / dir.z() : -1;
        on_floor = s_floor > 0 && std::abs(s_floor - r) < 1e-4 * s_floor;
        cos_inc = std::abs(dir.z());
        r_min = std::min<double>(r_min, r), r_max = std::max<double>(r_max, r);
      }
      if (!on_floor || cos_inc > std::cos(70 * M_PI / 180)) continue;
      ++floor_cells;
      max_step = std::max(max_step, r_max / r_min - 1);
      const eval::WorldPoint wp = truth_->worldPoint(0, Eigen::Vector2d(u + 0.37, v + 0.61));
      EXPECT_EQ(wp.status, eval::PointStatus::kOk) << u << " " << v;
      EXPECT_LT(std::abs(wp.X_world.z()), 1e-5) << u << " " << v;
    }
  std::printf("grazing floor cells: %zu, largest range change across a cell %.1f %%\n", floor_cells, 100 * max_step);
  EXPECT_GT(floor_cells, 20u);
  EXPECT_GT(max_step, 0.03);
}

// Occlusion and visibility of constructed points: behind a surface, in front of it, above the lens.
TEST_F(TrackTruth, ConstructedPointsBehindInFrontAndOutOfView) {
  const std::size_t k = 4;
  const Eigen::Isometry3d T = truth_->T_world_cam(k);
  std::size_t tested = 0;
  for (const TrueTrack& tr : tracks_) {
    if (!tr.in_view[k] || tested >= 50) continue;
    const eval::WorldPoint wp = truth_->worldPoint(k, tr.px[k]);
    if (wp.status != eval::PointStatus::kOk) continue;
    const Eigen::Vector3d ray = (wp.X_world - T.translation()).normalized();
    const eval::Projection behind = truth_->project(k, wp.X_world + 0.2 * ray);
    const eval::Projection on = truth_->project(k, wp.X_world);
    const eval::Projection front = truth_->project(k, wp.X_world - 0.2 * ray);
    EXPECT_EQ(behind.visibility, eval::Visibility::kOccluded);
    EXPECT_EQ(on.visibility, eval::Visibility::kVisible);
    EXPECT_LT((on.px - tr.px[k]).norm(), 0.05);
    EXPECT_EQ(front.visibility, eval::Visibility::kVisible);
    EXPECT_TRUE(behind.range_checked);
    ++tested;
  }
  EXPECT_EQ(tested, 50u);
  // On the optical axis (inside the central hole of the annulus) and behind the image plane's band.
  EXPECT_EQ(truth_->project(k, T * Eigen::Vector3d(0, 0, 2)).visibility, eval::Visibility::kOutOfView);
  EXPECT_EQ(truth_->project(k, T * Eigen::Vector3d(0, 0, -2)).visibility, eval::Visibility::kOutOfView);
}

// (e) Bad track files: errors name the file and the line.
TEST_F(TrackTruth, BadTrackFilesNameFileAndLine) {
  const std::string t0 = std::to_string(oracle_->stamps[0]);
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"#t_ns,track_id,u,v\n" + t0 + ",1,10,10\n123,1,10,10\n", "line 3: t_ns 123 is not the stamp of an image"},
      {t0 + ",1,abc,10\n", "line 1: u: expected a finite number"},
      {t0 + ",1,10,nan\n", "line 1: v: expected a finite number"},
      {"\n" + t0 + ",1,10\n", "line 2: expected 4 or 5 comma-separated columns"},
      {t0 + ",1,10,10,0,5\n", "line 1: expected 4 or 5"},
      {t0 + ",1,10,10,100\n", "line 1: status: expected 0 (kept) or 1..99"},
      {t0 + ",1,10,10,-1\n", "line 1: status: expected 0 (kept) or 1..99"},
      {t0 + ",1,10,10,1.5\n", "line 1: status: expected 0 (kept) or 1..99"},
      {t0 + ",1,10,10,\n", "line 1: status"},
      {t0 + ".5,1,10,10\n", "line 1: t_ns: expected an integer"},
      {t0 + ",x,10,10\n", "line 1: track_id: expected an integer"},
      {t0 + ",1,10,10\n" + t0 + ",1,11,10\n", "line 2: track 1 already has an observation at t_ns " + t0 + " (line 1)"},
  };
  int n = 0;
  for (const auto& [text, expected] : cases) {
    const std::string path = (root_ / ("bad" + std::to_string(n++) + ".csv")).string();
    std::ofstream(path) << text;
    try {
      eval::readTrackCsv(path, *truth_);
      ADD_FAILURE() << "no error for: " << text;
    } catch (const eval::TrackFileError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(msg.rfind(path + ": ", 0), 0u) << msg;
      EXPECT_NE(msg.find(expected), std::string::npos) << msg;
    }
  }
  EXPECT_THROW(eval::readTrackCsv((root_ / "missing.csv").string()), eval::TrackFileError);
  // Without the sequence, stamps are not checked; scoring then names the line.
  const std::string path = (root_ / "bad_stamp.csv").string();
  std::ofstream(path) << t0 + ",1,10,10\n" + "777,1,10,10\n";
  const std::vector<eval::TrackObservation> obs = eval::readTrackCsv(path);
  try {
    eval::scoreTracks(*truth_, obs);
    ADD_FAILURE() << "no error";
  } catch (const eval::EvalError& e) {
    EXPECT_NE(std::string(e.what()).find("line 2: t_ns 777 is not the stamp"), std::string::npos) << e.what();
  }
}

// (f) Write -> read is exact; the reader takes headers, comments, blank lines, CRLF, spaces, 4 columns.
TEST_F(TrackTruth, TrackCsvRoundTrips) {
  std::vector<eval::TrackObservation> obs;
  std::uint64_t x = 12345;
  auto next = [&] { return double((x = x * 6364136223846793005ull + 1442695040888963407ull) >> 11) / 9007199254740992.0; };
  for (int i = 0; i < 500; ++i)
    obs.push_back({oracle_->stamps[std::size_t(i) % oracle_->stamps.size()], std::int64_t(i / 3) - 5,
                   Eigen::Vector2d(640 * next() - 0.5, 480 * next() - 0.5),
                   i % 4 == 0 ? eval::ObservationStatus::kRemoved : eval::ObservationStatus::kKept, 0,
                   i % 4 == 0 ? 1 + (i / 4) % 5 : 0});
  const std::string path = (root_ / "roundtrip.csv").string();
  eval::writeTrackCsv(path, obs);
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  const std::vector<eval::TrackObservation> back = eval::readTrackCsv(path, *truth_);
  ASSERT_EQ(back.size(), obs.size());
  for (std::size_t i = 0; i < obs.size(); ++i) {
    EXPECT_EQ(back[i].t_ns, obs[i].t_ns);
    EXPECT_EQ(back[i].track_id, obs[i].track_id);
    EXPECT_EQ(back[i].px, obs[i].px);  // bit-exact
    EXPECT_EQ(back[i].status, obs[i].status);
    EXPECT_EQ(back[i].code, obs[i].code);
    EXPECT_EQ(back[i].line, int(i) + 2);
  }
  const std::string t0 = std::to_string(oracle_->stamps[0]);
  const std::string loose = (root_ / "loose.csv").string();
  std::ofstream(loose) << "# t_ns, track_id, u, v, status\r\n\r\n " + t0 + " , 7 , 1.5e2 , +3 \r\n# comment\n" + t0 +
                              ",8,-0.25,4,1\n";
  const std::vector<eval::TrackObservation> l = eval::readTrackCsv(loose, *truth_);
  ASSERT_EQ(l.size(), 2u);
  EXPECT_EQ(l[0].track_id, 7);
  EXPECT_EQ(l[0].px, Eigen::Vector2d(150, 3));
  EXPECT_EQ(l[0].status, eval::ObservationStatus::kKept);
  EXPECT_EQ(l[0].line, 3);
  EXPECT_EQ(l[1].status, eval::ObservationStatus::kRemoved);
}

// The scored CSV and the overlay images.
TEST_F(TrackTruth, ScoredCsvAndOverlays) {
  const std::string csv = (root_ / "scored.csv").string();
  eval::writeScoredTracksCsv(csv, score_);
  std::ifstream in(csv);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "#t_ns,track_id,u,v,status,true_u,true_v,err_px,truth_status,surface");
  std::size_t rows = 0, first = 0;
  while (std::getline(in, line)) {
    ++rows;
    first += line.size() > 8 && line.compare(line.size() - 8, 8, ",first,0") == 0;
  }
  EXPECT_EQ(rows, score_.observations);
  EXPECT_EQ(first, score_.first);

  // A removed observation shows magenta, a true one green (both away from the legend, top left).
  std::vector<eval::TrackObservation> obs = clean_;
  std::int64_t removed_id = -1;
  for (eval::TrackObservation& o : obs)
    if (o.t_ns == oracle_->stamps[2] && removed_id < 0 && o.px.y() > 200) {
      const eval::ScoredObservation* so = find(score_, o.track_id, 2);
      if (so && so->truth == eval::TruthStatus::kScored) {
        o.status = eval::ObservationStatus::kRemoved;
        removed_id = o.track_id;
      }
    }
  const eval::TrackScore s = eval::scoreTracks(*truth_, obs);
  eval::TrackOverlayOptions oo;
  oo.out_dir = (root_ / "overlay").string();
  oo.first_frame = 1;
  oo.last_frame = 3;
  EXPECT_EQ(eval::writeTrackOverlays(*truth_, s, oo), 2u);
  for (const auto& e : fs::directory_iterator(oo.out_dir)) EXPECT_NE(e.path().extension(), ".tmp");
  const cv::Mat img = cv::imread((fs::path(oo.out_dir) / (std::to_string(oracle_->stamps[2]) + ".png")).string(),
                                 cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, oracle_->cam.width());
  EXPECT_EQ(img.rows, oracle_->cam.height());
  std::size_t green = 0, n = 0;
  for (const eval::ScoredObservation& so : s.scored) {
    if (so.frame != 2) continue;
    const int cu = int(std::lround(so.obs.px.x())), cv_ = int(std::lround(so.obs.px.y()));
    const cv::Vec3b c = img.at<cv::Vec3b>(cv_, cu);
    if (so.obs.track_id == removed_id) {  // its dot: magenta pixels around the centre (others may cross it)
      int magenta = 0;
      for (int dv = -2; dv <= 2; ++dv)
        for (int du = -2; du <= 2; ++du) {
          const cv::Vec3b m = img.at<cv::Vec3b>(cv_ + dv, cu + du);
          magenta += m[0] > 200 && m[1] < 120 && m[2] > 200;
        }
      EXPECT_GE(magenta, 3);
    }
    if (so.truth == eval::TruthStatus::kScored && so.obs.track_id != removed_id && so.obs.px.y() > 150) {
      ++n;
      green += c[1] > 150 && c[0] < 120 && c[2] < 120;
    }
  }
  EXPECT_GT(double(green), 0.8 * double(n));
}

// Loading checks: a sequence.yaml that does not describe the ground truth is an error naming it.
TEST_F(TrackTruth, SequenceWhoseConfigDoesNotMatchItsGroundTruthIsRejected) {
  const fs::path copy = root_ / "edited";
  fs::create_directories(copy / "mav0");
  for (const char* p : {"calib", "mav0/cam0", "mav0/state_groundtruth_estimate0"})
    fs::copy(seq_ / p, copy / p, fs::copy_options::recursive);
  fs::copy(seq_ / "sequence.yaml", copy / "sequence.yaml");
  // Unchanged: loads.
  EXPECT_NO_THROW(eval::SequenceTruth(copy.string()));
  std::string yaml = palsim::testing::readFile(copy / "sequence.yaml");
  const std::size_t at = yaml.find("yaw_rate_peak_radps: 2.2");
  ASSERT_NE(at, std::string::npos);
  yaml.replace(at, 24, "yaw_rate_peak_radps: 2.3");
  std::ofstream(copy / "sequence.yaml") << yaml;
  try {
    eval::SequenceTruth t(copy.string());
    ADD_FAILURE() << "no error";
  } catch (const eval::EvalError& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("state_groundtruth_estimate0/data.csv: pose 1"), std::string::npos) << msg;
    EXPECT_NE(msg.find("not made from this sequence.yaml"), std::string::npos) << msg;
  }
  fs::remove(copy / "sequence.yaml");
  EXPECT_THROW(eval::SequenceTruth(copy.string()), eval::EvalError);
  EXPECT_THROW(eval::SequenceTruth((root_ / "nowhere").string()), eval::EvalError);
}

// A sequence made with --trajectory FILE rebuilds from that file (sequence.yaml holds its path);
// once the file is gone or changed, loading says so.
TEST(SequenceTruthTrajectoryFile, RebuildsFromTheFileAndFailsClearlyWithoutIt) {
  const fs::path root = palsim::testing::freshTempDir("palsim_eval", "trajfile");
  // A trajectory file: 1.5 s of TUM poses from a generated motion.
  trajectories::PalvioMotionOptions mo;
  mo.duration_s = 1.5;
  mo.seed = 9;
  const trajectories::Trajectory motion = trajectories::generatePalvioMotion(mo);
  trajectories::PoseList poses;
  for (std::int64_t t = motion.startNs(); t <= motion.endNs(); t += 5'000'000) poses.push_back(motion.timedPose(t));
  const fs::path tum = root / "replay.tum";
  trajectories::writeTum(tum.string(), poses);
  const char* cfg = R"(name: eval_replay
seed: 3
calibration: pal_half.yaml
scene:
  room_texture_size: 64
camera:
  rate_hz: 5
  spp: 1
  write_depth: false
)";
  sequence::ConfigOverrides ov;
  ov.trajectory_file = tum.string();
  const fs::path seq = root / "seq";
  makeSequence(root, cfg, seq, ov);
  {
    const eval::SequenceTruth truth(seq.string());
    EXPECT_GT(truth.numFrames(), 3u);
    EXPECT_EQ(truth.rangeMap(0), nullptr);  // write_depth: false
    EXPECT_EQ(truth.worldPoint(0, Eigen::Vector2d(100, 240)).status, eval::PointStatus::kNoRange);
  }
  // Changed file: the rebuilt trajectory no longer reproduces the ground truth.
  poses[100].p_world_body.x() += 0.01;
  trajectories::writeTum(tum.string(), poses);
  try {
    eval::SequenceTruth t(seq.string());
    ADD_FAILURE() << "no error";
  } catch (const eval::EvalError& e) {
    EXPECT_NE(std::string(e.what()).find("fitted to " + tum.string()), std::string::npos) << e.what();
  }
  // Missing file.
  fs::remove(tum);
  try {
    eval::SequenceTruth t(seq.string());
    ADD_FAILURE() << "no error";
  } catch (const eval::EvalError& e) {
    EXPECT_NE(std::string(e.what()).find("replay.tum"), std::string::npos) << e.what();
  }
  fs::remove_all(root);
}

// Rolling shutter and motion blur: the truth's pixel of a point is where the renderer, at that row's
// instant, sees it (rows 1 line delay apart: a 29 ms readout at 2 rad/s moves the image by ~10 px).
TEST(SequenceTruthRollingShutter, ProjectionsLandWhereTheRendererSeesThePoint) {
  const fs::path root = palsim::testing::freshTempDir("palsim_eval", "rolling");
  const std::string cfg = std::string(kConfig).substr(0, std::string(kConfig).find("camera:")) +
                          "camera:\n  rate_hz: 10\n  spp: 1\n  line_delay_ns: 60000\n  exposure_s: 0.004\n"
                          "  blur_samples: 2\n";
  const fs::path seq = root / "seq";
  const sequence::SequenceConfig config = makeSequence(root, cfg, seq);
  const eval::SequenceTruth truth(seq.string());
  EXPECT_EQ(truth.lineDelayNs(), 60000);
  const auto traj = std::make_shared<trajectories::Trajectory>(trajectories::buildTrajectory(config.trajectory));
  const std::unique_ptr<Oracle> oracle = makeOracle(seq, config, [traj](std::int64_t t) { return traj->pose(t); });
  // World points of frame 2 from the truth, projected into frame 6 by the truth; the exact ray of the
  // true pixel at its row's instant must hit the point.
  const std::size_t i = 2, j = 6;
  std::vector<Eigen::Vector3d> X, dirs;
  std::vector<double> rows, dist;
  std::vector<Eigen::Vector2d> q;
  double max_row_shift = 0;
  for (double v = 7.3; v < 470; v += 11.1)
    for (double u = 5.9; u < 635; u += 10.7) {
      const eval::WorldPoint wp = truth.worldPoint(i, Eigen::Vector2d(u, v));
      if (wp.status != eval::PointStatus::kOk) continue;
      const eval::Projection p = truth.project(j, wp.X_world, wp.plane_residual_m);
      if (p.visibility != eval::Visibility::kVisible) continue;
      // The row-0 instant would put the point elsewhere.
      Eigen::Vector2d q0;
      oracle->cam.project(oracle->T_world_cam(j, 0).inverse() * wp.X_world, &q0);
      max_row_shift = std::max(max_row_shift, (q0 - p.px).norm());
      Eigen::Vector3d f;
      ASSERT_TRUE(oracle->cam.unproject(p.px, &f));
      X.push_back(wp.X_world);
      dirs.push_back(f);
      rows.push_back(p.px.y());
      q.push_back(p.px);
      dist.push_back(p.distance_m);
    }
  ASSERT_GT(X.size(), 500u);
  const std::vector<double> r = oracle->cast(j, dirs, rows);
  std::vector<double> miss;
  for (std::size_t k = 0; k < X.size(); ++k) {
    if (!std::isfinite(r[k])) continue;
    const Eigen::Vector3d hit = oracle->T_world_cam(j, rows[k]) * (r[k] * dirs[k]);
    miss.push_back((hit - X[k]).norm() / (dist[k] * oracle->pixelAngle(q[k])));  // in footprints
  }
  std::printf("rolling shutter: %zu points, row-0 instant would be off by up to %.1f px; exact ray misses the point "
              "by median %.2e p95 %.2e footprints\n",
              miss.size(), max_row_shift, median(miss), quantile(miss, 0.95));
  EXPECT_GT(max_row_shift, 3.0);
  EXPECT_LT(median(miss), 1e-3);
  EXPECT_LT(quantile(miss, 0.95), 0.05);
  // Tracks along the same route score like global-shutter ones.
  const std::vector<TrueTrack> tracks = trueTracks(*oracle, 1, 13.1, 12.7);
  const eval::TrackScore s = eval::scoreTracks(truth, trackFile(tracks, *oracle, 1));
  std::printf("rolling shutter tracks: %s\n", s.summaryLine().c_str());
  EXPECT_LT(s.err_median_px, 2e-3);
  EXPECT_LT(s.err_p95_px, 1e-2);
  fs::remove_all(root);
}
