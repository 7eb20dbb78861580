// `palsim vio track` and `palsim bench vio-frontend`. Thin: the front end is vio/frontend, the
// ground truth and the scores are eval/; this file parses options, prints and writes files.
#include "tools/vio_command.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <unistd.h>
#include <memory>
#include <numeric>
#include <opencv2/core/utility.hpp>
#include <string>
#include <vector>

#include "eval/track_score.h"
#include "eval/sequence_truth.h"
#include "sim/io/euroc.h"
#include "sim/sequence/config.h"
#include "sim/sequence/generator.h"
#include "tools/cli_common.h"
#include "tools/cli_parse.h"
#include "tools/progress.h"
#include "tools/vio_run.h"
#include "vio/frontend/sequence_frontend.h"

namespace palsim::cli {

namespace {

namespace fs = std::filesystem;

// The front end's options, shared by `vio track` and `bench vio-frontend`.
struct FrontendCliOptions {
  std::string band;  // MIN:MAX degrees
  std::string detector = "shi_tomasi";
  vio::TrackerOptions tracker;  // every other option binds here (defaults from the struct)
  bool no_imu = false;
  int threads = -1;
};

struct TrackCliOptions {
  std::string seq;
  std::string calib;
  std::string frames;  // A:B
  std::string out;
  std::string overlay;
  std::string score_file;  // score this track file instead of running the front end
  std::string scored_out;  // per-observation truth
  int support_px = eval::TrackScoreOptions().support_radius_px;
  FrontendCliOptions fe;
  bool quiet = false;
};

struct BenchCliOptions {
  std::string seq;
  int frames = 300;
  FrontendCliOptions fe;
};

vio::TrackerOptions trackerOptions(const FrontendCliOptions& o) {
  vio::TrackerOptions t = o.tracker;
  if (o.detector == "shi_tomasi") t.detector = vio::TrackerOptions::Detector::kShiTomasi;
  else if (o.detector == "fast") t.detector = vio::TrackerOptions::Detector::kFast;
  else throw InputError("--detector '" + o.detector + "': expected shi_tomasi or fast");
  std::erase(t.ransac_window_frames, 0);
  t.predict_with_gyro = !o.no_imu;
  if (!o.band.empty()) t.band_deg = parseRange(o.band, "--band");
  try {
    t.validate();
  } catch (const std::invalid_argument& e) {
    throw InputError(e.what());
  }
  return t;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const double idx = p / 100 * double(v.size() - 1);
  const std::size_t i = std::size_t(idx);
  const double f = idx - double(i);
  return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
}

double mean(const std::vector<double>& v) {
  return v.empty() ? 0 : std::accumulate(v.begin(), v.end(), 0.0) / double(v.size());
}

struct StageStats {
  std::vector<double> pyramid, track, refine, ransac, detect, total, total_detect, total_nodetect;
};

StageStats stageStats(const std::vector<vio::TrackedFrame>& frames) {
  StageStats s;
  for (const vio::TrackedFrame& f : frames) {
    s.pyramid.push_back(f.timing.pyramid_ms);
    s.track.push_back(f.timing.track_ms);
    s.refine.push_back(f.timing.refine_ms);
    s.ransac.push_back(f.timing.ransac_ms);
    s.detect.push_back(f.timing.detect_ms);
    s.total.push_back(f.timing.total_ms);
    (f.num_new > 0 ? s.total_detect : s.total_nodetect).push_back(f.timing.total_ms);
  }
  return s;
}

void printStageTable(const StageStats& s) {
  std::printf("%-22s %8s %8s %8s %8s\n", "stage [ms/frame]", "mean", "median", "p99", "max");
  auto row = [](const char* name, const std::vector<double>& v) {
    std::printf("%-22s %8.2f %8.2f %8.2f %8.2f\n", name, mean(v), percentile(v, 50), percentile(v, 99),
                v.empty() ? 0.0 : *std::max_element(v.begin(), v.end()));
  };
  row("pyramid", s.pyramid);
  row("track (KLT + fb)", s.track);
  row("refine (ref. patch)", s.refine);
  row("RANSAC", s.ransac);
  row("detect", s.detect);
  row("total", s.total);
  std::printf("%-22s %8.2f %8.2f %8.2f   (%zu frames)\n", "total, detection", mean(s.total_detect),
              percentile(s.total_detect, 50), percentile(s.total_detect, 99), s.total_detect.size());
  std::printf("%-22s %8.2f %8.2f %8.2f   (%zu frames)\n", "total, no detection", mean(s.total_nodetect),
              percentile(s.total_nodetect, 50), percentile(s.total_nodetect, 99), s.total_nodetect.size());
}

std::vector<eval::TrackObservation> observationsOf(const std::vector<vio::TrackedFrame>& frames) {
  std::vector<eval::TrackObservation> obs;
  for (const vio::TrackedFrame& f : frames) {
    for (const vio::Feature& x : f.features) obs.push_back({f.t_ns, x.id, x.px, eval::ObservationStatus::kKept, 0});
    for (const vio::RejectedObservation& x : f.rejected)
      obs.push_back({f.t_ns, x.id, x.px, eval::ObservationStatus::kRemoved, 0, int(x.stage)});
  }
  return obs;
}

// Scores the tracks against the sequence's ground truth when it has one (palsim's sequence.yaml),
// prints the table, writes the overlays, and prints the one-line summary last.
void scoreAndReport(const TrackCliOptions& o, const std::vector<vio::TrackedFrame>& frames) {
  const bool has_truth = fs::exists(fs::path(o.seq) / "sequence.yaml");
  const double frontend_ms = frames.empty() ? std::nan("") : mean(stageStats(frames).total);
  char tail[64];
  std::snprintf(tail, sizeof tail, " frontend_ms=%.3f", frontend_ms);
  if (!has_truth) {
    if (!o.score_file.empty()) throw InputError(o.seq + ": no ground truth (sequence.yaml) to score " + o.score_file + " with");
    if (!o.overlay.empty()) throw InputError(o.seq + ": --overlay colours tracks by ground-truth error; the sequence has none");
    std::printf("%s: no palsim ground truth (sequence.yaml): tracks not scored\n", o.seq.c_str());
    std::printf("track_err_px_median=nan track_err_px_p95=nan outliers_kept_pct=nan ransac_recall_pct=nan "
                "tracks_per_frame=nan neg_plane_pct=nan%s\n", tail);
    return;
  }
  const eval::SequenceTruth truth(o.seq);
  const std::vector<eval::TrackObservation> obs =
      o.score_file.empty() ? observationsOf(frames) : eval::readTrackCsv(o.score_file, truth);
  eval::TrackScoreOptions so;
  so.support_radius_px = o.support_px;
  const eval::TrackScore score = eval::scoreTracks(truth, obs, so);
  std::printf("%s", score.table().c_str());
  if (!o.scored_out.empty()) eval::writeScoredTracksCsv(o.scored_out, score);
  if (!o.overlay.empty()) {
    eval::TrackOverlayOptions ov;
    ov.out_dir = o.overlay;
    if (!score.per_frame.empty()) {
      ov.first_frame = score.per_frame.front().frame;
      ov.last_frame = score.per_frame.back().frame + 1;
    }
    const std::size_t n = eval::writeTrackOverlays(truth, score, ov);
    std::printf("overlays: %zu PNGs in %s\n", n, o.overlay.c_str());
  }
  std::printf("%s%s\n", score.summaryLine().c_str(), o.score_file.empty() ? tail : "");
}

void runTrack(const TrackCliOptions& o) {
  if (o.fe.threads > 0) cv::setNumThreads(o.fe.threads);
  io::EurocReadOptions ro;
  const io::EurocSequence seq = io::readEurocSequence(o.seq, ro, o.calib);
  vio::SequenceFrontendOptions so;
  so.tracker = trackerOptions(o.fe);
  if (!o.frames.empty()) {
    const auto [a, b] = parseRange(o.frames, "--frames");
    so.first_frame = std::int64_t(a);
    so.end_frame = std::int64_t(b);
  }
  std::vector<vio::TrackedFrame> frames;
  if (o.score_file.empty()) {
    ProgressBar bar("vio track", "frames");
    const auto t0 = std::chrono::steady_clock::now();
    if (!o.quiet)
      so.progress = [&](std::int64_t done, std::int64_t total) {
        bar.update(done, total, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      };
    vio::SequenceFrontendResult r = vio::runFrontend(seq, so);
    frames = std::move(r.frames);
    const auto& cam = seq.calibration->camera;
    std::printf("front end: %zu frames, %dx%d, band %.1f..%.1f deg, detector %s, KLT %dx%d %d levels, gyro %s\n",
                frames.size(), cam.width(), cam.height(),
                so.tracker.band_deg ? so.tracker.band_deg->first : cam.thetaMinRad() * 180 / M_PI,
                so.tracker.band_deg ? so.tracker.band_deg->second : cam.thetaMaxRad() * 180 / M_PI, o.fe.detector.c_str(),
                so.tracker.klt_window_px, so.tracker.klt_window_px, so.tracker.klt_levels, (so.tracker.predict_with_gyro && !seq.imu.empty()) ? "on" : "off");
    printStageTable(stageStats(frames));
    double lk = 0, lr = 0, rj = 0, rw = 0, rd = 0, nn = 0;
    for (const vio::TrackedFrame& f : frames) {
      lk += f.lost_klt;
      lr += f.lost_ref;
      for (const vio::RejectedObservation& x : f.rejected)
        rj += x.stage == vio::RejectionStage::kRansacFrame || x.stage == vio::RejectionStage::kRansacWindow;
      rw += f.rejected_window;
      rd += f.rejected_depth;
      nn += f.num_new;
    }
    const double nf = double(std::max<std::size_t>(frames.size(), 1));
    std::printf("per frame: %.1f new, %.2f lost in KLT / fb / band, %.2f ended by the reference patch, %.2f removed by "
                "RANSAC (%.2f of them over the wider baselines) and %.2f by the three-view depth check\n",
                nn / nf, lk / nf, lr / nf, rj / nf, rw / nf, rd / nf);
    if (!o.out.empty()) eval::writeTrackCsv(o.out, observationsOf(frames));
  }
  // Scoring against the ground truth, when the sequence has it.
  scoreAndReport(o, frames);
}

// The front end's own time per frame, images decoded beforehand (I/O is not the front end's), over the first `frames` images of SEQ, or of a 10 s default sequence
// rendered at 1 spp into a temporary folder when SEQ is not given.
void runBenchFrontend(const BenchCliOptions& b) {
  if (b.fe.threads > 0) cv::setNumThreads(b.fe.threads);
  std::string seq_dir = b.seq;
  fs::path tmp;
  if (seq_dir.empty()) {
    tmp = fs::temp_directory_path() / ("palsim_bench_vio_frontend_" + std::to_string(::getpid()));
    fs::remove_all(tmp);
    sequence::ConfigOverrides ov;
    ov.duration_s = std::max(2.0, b.frames / 30.0 + 1.0);
    sequence::SequenceConfig config =
        sequence::loadSequenceConfig(dataDir() + "/config/sequences/palvio_default.yaml", dataDir(), ov);
    config.camera.spp = 1;
    config.camera.write_depth = false;
    sequence::GenerateOptions g;
    g.out_dir = (tmp / "seq").string();
    g.data_dir = dataDir();
    std::printf("rendering a %.0f s default sequence at 1 spp into %s ...\n", *ov.duration_s, g.out_dir.c_str());
    std::fflush(stdout);
    sequence::generateSequence(config, g);
    seq_dir = g.out_dir;
  }
  const io::EurocSequence seq = io::readEurocSequence(seq_dir);
  if (!seq.calibration) throw InputError(seq_dir + ": no calibration in calib/");
  const camera::Camera& cam = seq.calibration->camera;
  const std::size_t n = std::min<std::size_t>(seq.images.size(), std::size_t(std::max(b.frames, 2)));
  std::vector<cv::Mat> images;
  for (std::size_t k = 0; k < n; ++k) images.push_back(vio::readFrontendImage(seq.images[k].path, cam.width(), cam.height()));
  vio::SequenceFrontendOptions so;
  so.tracker = trackerOptions(b.fe);
  so.end_frame = std::int64_t(n);
  so.images = &images;
  const std::vector<vio::TrackedFrame> frames = vio::runFrontend(seq, so).frames;
  double features = 0;
  for (const vio::TrackedFrame& f : frames) features += double(f.features.size());
  std::printf("front end on %zu frames of %s: %dx%d, %d features max (%.1f per frame), %s, gyro %s, %d OpenCV threads\n",
              n, seq_dir.c_str(), cam.width(), cam.height(), so.tracker.max_features, features / double(n),
              b.fe.detector.c_str(), (so.tracker.predict_with_gyro && !seq.imu.empty()) ? "on" : "off",
              cv::getNumThreads());
  const StageStats s = stageStats(frames);
  printStageTable(s);
  std::printf("frontend_ms_mean=%.3f frontend_ms_median=%.3f frontend_ms_p99=%.3f frontend_ms_max=%.3f "
              "detect_frames=%zu detect_frame_ms_mean=%.3f\n",
              mean(s.total), percentile(s.total, 50), percentile(s.total, 99),
              *std::max_element(s.total.begin(), s.total.end()), s.total_detect.size(), mean(s.total_detect));
  if (!tmp.empty()) fs::remove_all(tmp);
}

void addFrontendOptions(CLI::App* c, FrontendCliOptions* o) {
  vio::TrackerOptions& t = o->tracker;
  c->add_option("--band", o->band, "Valid band MIN:MAX in degrees from the optical axis (default: the calibration's)");
  c->add_option("--detector", o->detector, "shi_tomasi or fast")->capture_default_str();
  c->add_option("--max-features", t.max_features, "Features per frame")->capture_default_str();
  c->add_option("--min-sep-deg", t.min_separation_deg, "Angular separation of features [deg]")->capture_default_str();
  c->add_option("--window", t.klt_window_px, "KLT window [px], odd")->capture_default_str();
  c->add_option("--levels", t.klt_levels, "KLT pyramid levels")->capture_default_str();
  c->add_option("--klt-iterations", t.klt_max_iterations, "KLT iterations per level")->capture_default_str();
  c->add_option("--fb-px", t.fb_max_px, "Forward-backward threshold [px] (0: off)")->capture_default_str();
  c->add_option("--ransac-deg", t.ransac_threshold_deg, "RANSAC threshold: bearing to epipolar plane [deg]")->capture_default_str();
  c->add_option("--ransac-window", t.ransac_window_frames, "RANSAC also against the frames this many back (e.g. 4,12; 0: none)")->delimiter(',')->capture_default_str();
  c->add_option("--depth-sigma", t.depth_check_sigma, "Three-view depth check: sigmas (0: off)")->capture_default_str();
  c->add_option("--depth-parallax-deg", t.depth_check_min_parallax_deg, "Three-view depth check: minimum parallax [deg]")->capture_default_str();
  c->add_option("--bearing-noise-deg", t.bearing_noise_deg, "Bearing noise the depth check assumes [deg]")->capture_default_str();
  c->add_option("--ref-half", t.ref_patch_half_px, "Reference-patch refinement: half size [px] (0: off)")->capture_default_str();
  c->add_option("--ref-zncc", t.ref_min_zncc, "Reference patch: minimum normalised correlation")->capture_default_str();
  c->add_option("--ref-max-px", t.ref_max_correction_px, "Reference patch: largest correction of KLT [px]")->capture_default_str();
  c->add_option("--ref-step", t.ref_step_px, "Reference patch: stop when an update is below this [px]")->capture_default_str();
  c->add_option("--detect-level", t.detect_level, "Pyramid level corners are scored on")->capture_default_str();
  c->add_option("--detect-min-missing", t.detect_min_missing, "Detect when at least this many features are missing")->capture_default_str();
  c->add_option("--quality", t.quality_level, "Shi-Tomasi: scores >= this times the frame's best")->capture_default_str();
  c->add_option("--edge-margin", t.edge_margin_px, "Distance of features from the band's edge [px] (-1: auto)")->capture_default_str();
  c->add_option("--tile", t.tile_px, "Detection tile [px]")->capture_default_str();
  c->add_option("--min-eigen", t.min_eigenvalue, "Shi-Tomasi: absolute floor of the corner score")->capture_default_str();
  c->add_flag("--equalize", t.equalize, "CLAHE before tracking");
  c->add_flag("--no-imu", o->no_imu, "Do not seed KLT with the gyro rotation");
  c->add_option("--threads", o->threads, "OpenCV threads (default: all cores)");
}

}  // namespace

void addVioCommands(CLI::App& app) {
  auto* vio = app.add_subcommand("vio",
                                 "The in-tree VIO: `palsim vio SEQ` runs the estimator, `palsim vio track SEQ` the front end alone");
  auto o = std::make_shared<TrackCliOptions>();
  auto* t = vio->add_subcommand("track",
                                "Run the front end over a sequence (EuRoC layout) and, when it has palsim's ground "
                                "truth, score every track observation against it");
  t->add_option("SEQ", o->seq, "Sequence folder (EuRoC layout; palsim sequences carry ground truth)")->required();
  t->add_option("--calib", o->calib, "Calibration file instead of SEQ/calib/ (camodocal, Kalibr, OCamCalib)");
  t->add_option("--frames", o->frames, "Frames A:B of the image list (B exclusive)");
  t->add_option("--out,-o", o->out, "Write the tracks (csv: t_ns,track_id,u,v,status)");
  t->add_option("--overlay", o->overlay, "Write PNGs of the annulus with tracks coloured by ground-truth error");
  t->add_option("--scored", o->scored_out, "Write every observation with its true pixel, error and truth status (csv)");
  t->add_option("--score", o->score_file, "Score this track file (anyone's front end) instead of running ours");
  t->add_option("--support-px", o->support_px,
                "Scoring: a track whose first pixel has another surface this close [px] is scored against the "
                "surface it follows (0: the first pixel's only)")
      ->capture_default_str()
      ->check(CLI::Range(0, 64));
  addFrontendOptions(t, &o->fe);
  t->add_flag("--quiet,-q", o->quiet, "No progress bar");
  t->callback([o] { runTrack(*o); });

  CLI::App* bench = app.get_subcommand("bench");
  auto b = std::make_shared<BenchCliOptions>();
  auto* bf = bench->add_subcommand("vio-frontend", "Front-end time per frame (detection frames included), images in memory");
  bf->add_option("SEQ", b->seq, "Sequence folder (default: render a short default sequence at 1 spp)");
  bf->add_option("--frames", b->frames, "Frames to run")->capture_default_str();
  addFrontendOptions(bf, &b->fe);
  bf->callback([b] { runBenchFrontend(*b); });
  addVioRun(app, vio);
}

}  // namespace palsim::cli
