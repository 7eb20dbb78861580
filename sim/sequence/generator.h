// `palsim generate`: turns a SequenceConfig into a dataset folder (DESIGN.md §5) — images and range
// maps rendered along the trajectory, IMU and ground truth sampled from it, calibration files.
//
// Nothing is lost or half-written: every file goes to a temporary name and is renamed into place;
// a frame is complete when its PNG exists (its range map is renamed into place before it); the
// sequence is complete only when manifest.yaml exists, which is written last. A rerun with
// `resume` renders only the frames that are missing, and because every frame depends only on the
// config and its index, the result is byte-identical to an uninterrupted run. `frames` renders a
// slice [first, last) so that many machines can share one sequence; `merge` renders nothing, checks
// that every frame is present and finishes the folder (cam0/data.csv, manifest.yaml).
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "sim/sequence/config.h"
#include "trajectories/spline.h"

namespace palsim::sequence {

struct GenerateProgress {
  std::int64_t done = 0;   ///< frames finished in this run (rendered and written)
  std::int64_t total = 0;  ///< frames this run has to render
  double elapsed_s = 0;
};

struct GenerateOptions {
  std::string out_dir;
  std::string data_dir;  ///< where built-in resources live (config/calib, trajectories/specs)
  std::optional<std::pair<std::int64_t, std::int64_t>> frames;  ///< [first, last) frame indices
  bool resume = false;
  bool merge = false;
  bool imu_only = false;  ///< IMU, ground truth and calibration only: no scene, no rendering
  int queue_depth = 3;    ///< frames in flight between the renderer and the writer thread
  /// Benchmark only: render every frame of the range but write no image files (the IMU, ground truth
  /// and calibration are still written; the sequence is never complete). Gives the render-alone time.
  bool discard_frames = false;
  std::function<void(const GenerateProgress&)> progress;  ///< called after each written frame
  std::function<void(const std::string&)> log;            ///< warnings and notes (may be empty)
};

struct GenerateSummary {
  std::int64_t frames_total = 0;     ///< frames of the whole sequence
  std::int64_t frames_rendered = 0;  ///< rendered in this run
  std::int64_t frames_skipped = 0;   ///< already present (resume / slices)
  std::int64_t imu_samples = 0;
  double duration_s = 0;   ///< trajectory length
  double wall_s = 0;       ///< this run, end to end
  double render_s = 0;     ///< sum of the renderer's frame times alone
  double write_range_s = 0, write_png_s = 0;  ///< writer thread: range-map EXR and PNG encoding + writing
  double bvh_build_ms = 0;
  double bag_s = 0;        ///< writing the ROS1 bag (0 when none)
  double trajectory_s = 0; ///< building the trajectory (generation or fit)
  double imu_s = 0;        ///< sampling the IMU and ground truth from it (noise model included)
  double text_files_s = 0; ///< formatting and writing the IMU, ground-truth and calibration files
  bool complete = false;   ///< manifest written
};

/// Camera stamps (camera clock, ns): t_k = t_first + round(k * 1e9 / rate), every frame whose
/// exposure (rolling shutter rows and motion blur included) lies inside the trajectory's range on
/// the IMU clock (t_imu = t_stamp + td).
std::vector<std::int64_t> cameraStamps(const trajectories::Trajectory& trajectory, const SequenceConfig& config,
                                       int image_height);

/// Runs the generation. Throws ConfigError for a bad config / output folder (names the path and what
/// was expected) and std::runtime_error when a file cannot be written.
GenerateSummary generateSequence(const SequenceConfig& config, const GenerateOptions& options);

}  // namespace palsim::sequence
