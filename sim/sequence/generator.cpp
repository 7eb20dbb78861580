#include "sim/sequence/generator.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <sstream>
#include <thread>

#include "render/image_io.h"
#include "render/renderer.h"
#include "scenes/palvio_room.h"
#include "scenes/scene.h"
#include "sim/camera/ray_table.h"
#include "sim/io/calibration_io.h"
#include "sim/sequence/dataset_writer.h"
#include "sim/sequence/imu_stream.h"
#include "sim/sequence/ray_view.h"
#include "sim/rosbag/rosbag_io.h"

namespace palsim::sequence {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;
double secondsSince(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// The resolved config without its program_version and bag sections: what must match to continue a
// sequence (a bag can be added to a finished sequence with --resume --bag).
std::string comparable(const SequenceConfig& c) {
  SequenceConfig x = c;
  x.program_version.clear();
  x.bag = BagConfig{};
  return configToYaml(x);
}

std::string firstDifference(const std::string& a, const std::string& b) {
  std::istringstream sa(a), sb(b);
  std::string la, lb;
  while (true) {
    const bool ha = bool(std::getline(sa, la)), hb = bool(std::getline(sb, lb));
    if (!ha && !hb) return "";
    if (!ha || !hb || la != lb) return "'" + (ha ? la : std::string("<end>")) + "' vs '" + (hb ? lb : std::string("<end>")) + "'";
  }
}

void prepareOutput(const SequenceConfig& config, const GenerateOptions& o) {
  const fs::path dir(o.out_dir);
  if (fs::exists(dir) && !fs::is_directory(dir)) throw ConfigError(o.out_dir + ": exists and is not a folder");
  const bool nonempty = fs::exists(dir) && !fs::is_empty(dir);
  if (!nonempty) {
    if (o.merge) throw ConfigError(o.out_dir + ": --merge needs a folder that holds the slices of a sequence");
    fs::create_directories(dir);
    return;
  }
  const fs::path seq = dir / "sequence.yaml";
  if (!fs::exists(seq))
    throw ConfigError(o.out_dir + ": the folder is not empty and holds no palsim sequence (no sequence.yaml); "
                      "choose an empty or new folder");
  SequenceConfig existing;
  try {
    existing = loadSequenceConfig(seq.string(), o.data_dir);
  } catch (const ConfigError& e) {
    throw ConfigError(o.out_dir + ": cannot read its sequence.yaml: " + e.what());
  }
  const std::string a = comparable(existing), b = comparable(config);
  if (a != b)
    throw ConfigError(o.out_dir + ": holds a different sequence (sequence.yaml differs: " + firstDifference(a, b) +
                      "); choose another --out");
  if (!o.resume && !o.merge && !o.frames)
    throw ConfigError(o.out_dir + ": already holds this sequence; pass --resume to continue it, --merge to "
                      "finish a set of --frames slices, or choose another --out");
}

scenes::Scene loadScene(const SceneConfig& s, const GenerateOptions& o) {
  if (s.path == kBuiltinRoom) {
    scenes::RoomOptions ro;
    ro.seed = s.room_seed;
    ro.texture_size = s.room_texture_size;
    return scenes::makePalvioRoom(ro);
  }
  if (s.path.rfind("builtin:", 0) == 0)
    throw ConfigError("scene.path: unknown built-in scene '" + s.path + "' (have: " + kBuiltinRoom + ")");
  std::vector<std::string> warnings;
  scenes::Scene scene = scenes::loadGltf(s.path, &warnings);
  if (o.log)
    for (const auto& w : warnings) o.log("warning: " + w);
  return scene;
}

struct FramePaths {
  std::string png, exr;
};

FramePaths framePaths(const fs::path& dir, std::int64_t t_ns) {
  const std::string name = std::to_string(t_ns);
  return {(dir / "mav0/cam0/data" / (name + ".png")).string(), (dir / "mav0/cam0/depth" / (name + ".exr")).string()};
}

bool frameComplete(const FramePaths& p, bool depth) { return fs::exists(p.png) && (!depth || fs::exists(p.exr)); }

void removeTemporaries(const fs::path& d) {
  if (!fs::exists(d)) return;
  for (const auto& e : fs::directory_iterator(d))
    if (e.path().extension() == ".tmp") fs::remove(e.path());
}

// A frame rendered and waiting for the writer thread.
struct Job {
  std::int64_t t_ns = 0;
  std::unique_ptr<render::RenderOutput> out;
};

// Bounded hand-over between the rendering thread and the writer thread.
class FrameQueue {
 public:
  explicit FrameQueue(int depth) {
    for (int i = 0; i < depth; ++i) free_.push_back(std::make_unique<render::RenderOutput>());
  }
  std::unique_ptr<render::RenderOutput> takeFree() {
    std::unique_lock<std::mutex> lock(m_);
    cv_.wait(lock, [&] { return !free_.empty() || failed_; });
    if (failed_) return nullptr;
    auto b = std::move(free_.front());
    free_.pop_front();
    return b;
  }
  void push(Job j) {
    std::lock_guard<std::mutex> lock(m_);
    full_.push_back(std::move(j));
    cv_.notify_all();
  }
  bool pop(Job* j) {
    std::unique_lock<std::mutex> lock(m_);
    cv_.wait(lock, [&] { return !full_.empty() || closed_; });
    if (full_.empty()) return false;
    *j = std::move(full_.front());
    full_.pop_front();
    return true;
  }
  void giveBack(std::unique_ptr<render::RenderOutput> b) {
    std::lock_guard<std::mutex> lock(m_);
    free_.push_back(std::move(b));
    cv_.notify_all();
  }
  void close() {
    std::lock_guard<std::mutex> lock(m_);
    closed_ = true;
    cv_.notify_all();
  }
  void fail() {
    std::lock_guard<std::mutex> lock(m_);
    failed_ = true;
    cv_.notify_all();
  }

 private:
  std::mutex m_;
  std::condition_variable cv_;
  std::deque<std::unique_ptr<render::RenderOutput>> free_;
  std::deque<Job> full_;
  bool closed_ = false, failed_ = false;
};

std::string manifestYaml(const SequenceConfig& config, const GenerateSummary& s, const std::vector<std::int64_t>& stamps,
                         const fs::path& dir, const std::vector<std::string>& files) {
  std::string m = "# palsim manifest: written last; its presence means the sequence is complete.\n";
  m += "palsim_manifest: 1\nname: " + config.name + "\nprogram_version: " + config.program_version + "\n";
  m += "complete: true\nimu_samples: " + std::to_string(s.imu_samples) + "\n";
  m += "frames: " + std::to_string(stamps.size()) + "\n";
  if (!stamps.empty())
    m += "first_frame_ns: " + std::to_string(stamps.front()) + "\nlast_frame_ns: " + std::to_string(stamps.back()) + "\n";
  m += "duration_s: " + formatDouble(s.duration_s) + "\nfiles:\n";
  for (const std::string& f : files)
    m += "  " + f + ": " + std::to_string(fs::file_size(dir / f)) + "  # bytes\n";
  return m;
}

}  // namespace

std::vector<std::int64_t> cameraStamps(const trajectories::Trajectory& traj, const SequenceConfig& config,
                                       int image_height) {
  const std::int64_t td_ns = std::llround(config.rig.td_s * 1e9);
  const std::int64_t half_exposure_ns = std::llround(0.5 * config.camera.exposure_s * 1e9) + 1;
  const std::int64_t readout_ns = std::int64_t(std::max(image_height - 1, 0)) * config.camera.line_delay_ns;
  const std::int64_t first = traj.startNs() - td_ns + half_exposure_ns;
  const double period_ns = 1e9 / config.camera.rate_hz;
  std::vector<std::int64_t> t;
  for (std::int64_t k = 0;; ++k) {
    const std::int64_t tk = first + std::llround(double(k) * period_ns);
    if (tk + td_ns + readout_ns + half_exposure_ns > traj.endNs()) break;
    t.push_back(tk);
  }
  return t;
}

GenerateSummary generateSequence(const SequenceConfig& config, const GenerateOptions& o) {
  const Clock::time_point t_start = Clock::now();
  config.validate();
  GenerateSummary summary;
  // Everything that can fail on bad input is read before the output folder is touched.
  const Clock::time_point t_traj = Clock::now();
  trajectories::Trajectory trajectory = [&] {
    try {
      return trajectories::buildTrajectory(config.trajectory);
    } catch (const std::exception& e) {
      throw ConfigError(std::string("trajectory: ") + e.what());
    }
  }();
  summary.trajectory_s = secondsSince(t_traj);
  summary.duration_s = double(trajectory.endNs() - trajectory.startNs()) * 1e-9;
  io::Calibration calib;
  try {
    calib = io::readCalibration(calibrationPath(config, o.data_dir));
  } catch (const io::CalibrationError& e) {
    throw ConfigError(std::string("calibration: ") + e.what());
  }
  std::unique_ptr<scenes::Scene> scene;
  if (!o.imu_only && !o.merge) {
    try {
      scene = std::make_unique<scenes::Scene>(loadScene(config.scene, o));
    } catch (const scenes::SceneError& e) {
      throw ConfigError(std::string("scene.path: ") + e.what());
    }
  }
  prepareOutput(config, o);
  const fs::path dir(o.out_dir);

  // A stale manifest would claim completeness while frames are being (re)written.
  fs::remove(dir / "manifest.yaml");
  writeFileAtomic((dir / "sequence.yaml").string(), configToYaml(config));

  // IMU and ground truth: cheap, rewritten identically by every run and slice.
  const Clock::time_point t_imu = Clock::now();
  const ImuStream imu = simulateImu(trajectory, config.imu);
  summary.imu_s = secondsSince(t_imu);
  summary.imu_samples = std::int64_t(imu.measured.size());
  const Clock::time_point t_text = Clock::now();
  fs::create_directories(dir / "mav0/imu0");
  fs::create_directories(dir / "mav0/state_groundtruth_estimate0");
  writeFileAtomic((dir / "mav0/imu0/data.csv").string(), imuCsv(imu.measured));
  writeFileAtomic((dir / "mav0/imu0/data_noise_free.csv").string(), imuCsv(imu.ideal));
  writeFileAtomic((dir / "mav0/imu0/sensor.yaml").string(), imuSensorYaml(config.imu));
  writeFileAtomic((dir / "mav0/state_groundtruth_estimate0/data.csv").string(), groundTruthCsv(imu));
  writeFileAtomic((dir / "groundtruth.tum").string(), groundTruthTum(imu));
  writeCalibrationFolder((dir / "calib").string(), calib, config);
  summary.text_files_s = secondsSince(t_text);
  std::vector<std::string> files = {"sequence.yaml",
                                    "mav0/imu0/data.csv",
                                    "mav0/imu0/data_noise_free.csv",
                                    "mav0/imu0/sensor.yaml",
                                    "mav0/state_groundtruth_estimate0/data.csv",
                                    "groundtruth.tum"};
  for (const auto& e : fs::directory_iterator(dir / "calib")) files.push_back("calib/" + e.path().filename().string());
  std::sort(files.begin() + 6, files.end());

  std::vector<std::int64_t> stamps;
  if (!o.imu_only) {
    stamps = cameraStamps(trajectory, config, calib.camera.height());
    if (stamps.empty()) throw ConfigError("trajectory: too short for a single camera frame");
    fs::create_directories(dir / "mav0/cam0/data");
    if (config.camera.write_depth) fs::create_directories(dir / "mav0/cam0/depth");
    writeFileAtomic((dir / "mav0/cam0/sensor.yaml").string(), cameraSensorYaml(calib, config));
    files.push_back("mav0/cam0/sensor.yaml");
    removeTemporaries(dir / "mav0/cam0/data");
    removeTemporaries(dir / "mav0/cam0/depth");
  }
  summary.frames_total = std::int64_t(stamps.size());

  std::int64_t first = 0, last = summary.frames_total;
  if (o.frames && !o.imu_only) {
    first = o.frames->first;
    last = o.frames->second;
    if (first < 0 || first >= last || last > summary.frames_total)
      throw ConfigError("--frames " + std::to_string(first) + ":" + std::to_string(last) +
                        ": expected 0 <= A < B <= " + std::to_string(summary.frames_total) +
                        " (the sequence has " + std::to_string(summary.frames_total) + " frames)");
  }
  std::vector<std::int64_t> todo;
  for (std::int64_t k = first; k < last && !o.merge && !o.imu_only; ++k) {
    if (!o.discard_frames && frameComplete(framePaths(dir, stamps[k]), config.camera.write_depth)) {
      ++summary.frames_skipped;
    } else {
      todo.push_back(k);
    }
  }

  if (!todo.empty()) {
    render::Renderer renderer(*scene);
    summary.bvh_build_ms = renderer.stats().bvh_build_ms;
    camera::RayTableOptions to;
    to.spp = config.camera.spp;
    to.seed = config.camera.seed;
    to.line_delay_ns = config.camera.line_delay_ns;
    to.vignetting_k1 = config.camera.vignetting_k1;
    to.vignetting_k2 = config.camera.vignetting_k2;
    const std::shared_ptr<const camera::RayTable> table = camera::cachedRayTable(calib.camera, to);
    render::RenderOptions ro;
    ro.shading = config.camera.shading;
    ro.sensor = config.camera.sensor;
    ro.sensor.seed = config.camera.seed;
    ro.motion.exposure_ns = std::llround(config.camera.exposure_s * 1e9);
    ro.motion.blur_samples = config.camera.exposure_s > 0 ? config.camera.blur_samples : 1;
    ro.want_range = config.camera.write_depth;
    const std::int64_t td_ns = std::llround(config.rig.td_s * 1e9);
    const Eigen::Isometry3d T_body_cam = config.rig.T_body_cam;
    const render::PoseFunction pose = [&](std::int64_t t_stamp_ns) {
      return Eigen::Isometry3d(trajectory.pose(t_stamp_ns + td_ns) * T_body_cam);
    };

    FrameQueue queue(std::max(o.queue_depth, 1));
    std::exception_ptr writer_error;
    std::int64_t written = 0;
    const Clock::time_point t_render0 = Clock::now();
    std::thread writer([&] {
      Job job;
      while (queue.pop(&job)) {
        try {
          const FramePaths p = framePaths(dir, job.t_ns);
          const render::RenderOutput& out = *job.out;
          if (!o.discard_frames) {
            const Clock::time_point a = Clock::now();
            if (config.camera.write_depth)
              render::writeExr(p.exr, out.width, out.height, out.range_m, "Y", "range_along_ray_m");
            const Clock::time_point b = Clock::now();
            render::writePng(p.png, out.width, out.height, out.channels, out.image);  // last: marks the frame done
            summary.write_range_s += std::chrono::duration<double>(b - a).count();
            summary.write_png_s += secondsSince(b);
          }
        } catch (...) {
          writer_error = std::current_exception();
          queue.fail();
          return;
        }
        queue.giveBack(std::move(job.out));
        ++written;
        if (o.progress) o.progress({written, std::int64_t(todo.size()), secondsSince(t_render0)});
      }
    });
    try {
      for (std::int64_t k : todo) {
        std::unique_ptr<render::RenderOutput> buffer = queue.takeFree();
        if (!buffer) break;  // the writer failed
        const Clock::time_point a = Clock::now();
        renderer.render(viewOf(*table), pose, stamps[k], ro, buffer.get());
        summary.render_s += secondsSince(a);
        queue.push({stamps[k], std::move(buffer)});
        ++summary.frames_rendered;
      }
    } catch (...) {
      queue.close();
      writer.join();
      throw;
    }
    queue.close();
    writer.join();
    if (writer_error) std::rethrow_exception(writer_error);
  }

  // Complete? Every frame of the sequence present (all slices), then cam0/data.csv, manifest last.
  std::vector<std::int64_t> missing;
  for (std::size_t k = 0; k < stamps.size(); ++k)
    if (!frameComplete(framePaths(dir, stamps[k]), config.camera.write_depth)) missing.push_back(std::int64_t(k));
  if (o.discard_frames) {
    summary.wall_s = secondsSince(t_start);
    return summary;
  }
  if (!missing.empty()) {
    if (o.merge) {
      std::string ranges;
      int shown = 0;
      for (std::size_t i = 0; i < missing.size() && shown < 8; ++shown) {
        std::size_t j = i;
        while (j + 1 < missing.size() && missing[j + 1] == missing[j] + 1) ++j;
        ranges += (ranges.empty() ? "" : ", ") + std::to_string(missing[i]) + ":" + std::to_string(missing[j] + 1);
        i = j + 1;
      }
      throw ConfigError(o.out_dir + ": --merge: " + std::to_string(missing.size()) + " of " +
                        std::to_string(stamps.size()) + " frames are missing (frame ranges " + ranges +
                        "); render them with --frames A:B and merge again");
    }
  } else {
    if (!o.imu_only) {
      writeFileAtomic((dir / "mav0/cam0/data.csv").string(), cameraCsv(stamps));
      files.push_back("mav0/cam0/data.csv");
    }
    if (config.bag.enabled) {
      std::vector<rosbag_io::Frame> frames;
      frames.reserve(stamps.size());
      for (std::int64_t t : stamps) frames.push_back({t, framePaths(dir, t).png});
      std::vector<rosbag_io::ImuSample> samples(imu.measured.size());
      std::vector<rosbag_io::Pose> poses(imu.truth.size());
      for (std::size_t i = 0; i < samples.size(); ++i) {
        samples[i] = {imu.measured[i].t_ns, imu.measured[i].gyro_radps, imu.measured[i].accel_mps2};
        poses[i] = {imu.truth[i].t_ns, imu.truth[i].q_world_body, imu.truth[i].p_world_body};
      }
      // The messages' covariance diagonals: per-sample white-noise variances sigma^2 / dt.
      const imu::ImuNoiseOptions& n = config.imu.noise;
      const double rate = config.imu.rate_hz;
      const double gyro_var = n.enabled ? n.gyroscope_noise_density * n.gyroscope_noise_density * rate : 0.0;
      const double accel_var = n.enabled ? n.accelerometer_noise_density * n.accelerometer_noise_density * rate : 0.0;
      const Clock::time_point a = Clock::now();
      const rosbag_io::Topics topics{config.bag.topics.image, config.bag.topics.imu, config.bag.topics.groundtruth};
      rosbag_io::writeSequenceBag((dir / (config.bag.name + ".bag")).string(), topics, config.bag.compression, samples,
                                  poses, gyro_var, accel_var, frames);
      summary.bag_s = secondsSince(a);
      files.push_back(config.bag.name + ".bag");
    }
    writeFileAtomic((dir / "manifest.yaml").string(), manifestYaml(config, summary, stamps, dir, files));
    summary.complete = true;
  }
  summary.wall_s = secondsSince(t_start);
  return summary;
}

}  // namespace palsim::sequence
