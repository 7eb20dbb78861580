#include "tools/generate_command.h"

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <unistd.h>
#include <memory>
#include <string>

#include "sim/sequence/config.h"
#include "sim/sequence/generator.h"
#include "trajectories/trajectory_spec.h"
#include "tools/cli_common.h"
#include "tools/progress.h"

namespace palsim::cli {

namespace {

struct GenerateCliOptions {
  std::string config;
  std::string out;
  std::string frames;
  std::string trajectory;
  double duration_s = 0;
  std::uint64_t seed = 0;
  bool seed_given = false, duration_given = false;
  bool resume = false, merge = false, imu_only = false, quiet = false, bag = false;
};

std::pair<std::int64_t, std::int64_t> parseFrames(const std::string& s) {
  const std::size_t colon = s.find(':');
  try {
    if (colon == std::string::npos) throw std::invalid_argument("");
    std::size_t n1 = 0, n2 = 0;
    const long long a = std::stoll(s.substr(0, colon), &n1), b = std::stoll(s.substr(colon + 1), &n2);
    if (n1 != colon || n2 != s.size() - colon - 1) throw std::invalid_argument("");
    return {a, b};
  } catch (const std::logic_error&) {
    throw InputError("--frames: expected A:B (frame indices, B exclusive), got '" + s + "'");
  }
}

sequence::SequenceConfig loadConfig(const GenerateCliOptions& o) {
  const std::string config_path =
      o.config.empty() ? dataDir() + "/config/sequences/palvio_default.yaml" : o.config;
  sequence::ConfigOverrides ov;
  if (!o.trajectory.empty()) ov.trajectory_file = o.trajectory;
  if (o.duration_given) ov.duration_s = o.duration_s;
  if (o.seed_given) ov.seed = o.seed;
  ov.bag = o.bag;
  sequence::SequenceConfig config = sequence::loadSequenceConfig(config_path, dataDir(), ov);
  config.program_version = std::string("palsim ") + PALSIM_VERSION;
  return config;
}

void runGenerate(const GenerateCliOptions& o) {
  const sequence::SequenceConfig config = loadConfig(o);
  const std::string config_path = o.config.empty() ? "the default config" : o.config;
  sequence::GenerateOptions g;
  g.out_dir = o.out;
  g.data_dir = dataDir();
  if (!o.frames.empty()) g.frames = parseFrames(o.frames);
  g.resume = o.resume;
  g.merge = o.merge;
  g.imu_only = o.imu_only;
  g.log = [](const std::string& m) { std::fprintf(stderr, "palsim: %s\n", m.c_str()); };
  auto bar = std::make_shared<ProgressBar>("rendering", "frames");
  if (!o.quiet) g.progress = [bar](const sequence::GenerateProgress& p) { bar->update(p.done, p.total, p.elapsed_s); };

  std::printf("generating '%s' from %s into %s (seed %llu, %s trajectory, camera %.4g Hz %d spp, IMU %.4g Hz)\n",
              config.name.c_str(), config_path.c_str(), o.out.c_str(), (unsigned long long)config.seed,
              trajectories::specToYaml(config.trajectory)["type"].as<std::string>().c_str(), config.camera.rate_hz,
              config.camera.spp, config.imu.rate_hz);
  std::fflush(stdout);
  const sequence::GenerateSummary s = sequence::generateSequence(config, g);
  std::printf("duration %.3f s: %lld IMU samples, %lld frames (%lld rendered now, %lld present before)\n", s.duration_s,
              (long long)s.imu_samples, (long long)s.frames_total, (long long)s.frames_rendered,
              (long long)s.frames_skipped);
  std::printf("trajectory %.2f s, IMU + ground truth %.2f s (%.0f ns/sample), text files %.2f s\n", s.trajectory_s,
              s.imu_s, 1e9 * s.imu_s / double(std::max<std::int64_t>(s.imu_samples, 1)), s.text_files_s);
  if (s.frames_rendered > 0)
    std::printf("wall %.1f s, rendering alone %.1f s (%.1f ms/frame, BVH %.0f ms): generation/render = %.2f, "
                "real-time factor %.2f\n",
                s.wall_s, s.render_s, 1e3 * s.render_s / double(s.frames_rendered), s.bvh_build_ms,
                s.render_s > 0 ? s.wall_s / s.render_s : 0.0,
                s.wall_s / (s.duration_s * double(s.frames_rendered) / double(std::max<std::int64_t>(s.frames_total, 1))));
  else
    std::printf("wall %.2f s\n", s.wall_s);
  if (s.bag_s > 0)
    std::printf("bag %s/%s.bag written in %.1f s\n", o.out.c_str(), config.bag.name.c_str(), s.bag_s);
  if (s.complete)
    std::printf("complete: %s/manifest.yaml\n", o.out.c_str());
  else
    std::printf("slice done; the sequence is not complete yet (render the other slices, then --merge)\n");
}


// The generation cost against rendering alone, measured in one run on the same frames: first every
// frame rendered and discarded, then the real generation (render + encode + write, pipelined).
void runBenchGenerate(const GenerateCliOptions& o) {
  const sequence::SequenceConfig config = loadConfig(o);
  const std::filesystem::path tmp = o.out.empty()
                                        ? std::filesystem::temp_directory_path() / ("palsim_bench_generate_" + std::to_string(::getpid()))
                                        : std::filesystem::path(o.out);
  if (std::filesystem::exists(tmp) && !std::filesystem::is_empty(tmp))
    throw InputError("--out " + tmp.string() + ": must be empty or new (the benchmark writes a sequence there)");
  sequence::GenerateOptions g;
  g.data_dir = dataDir();
  g.out_dir = (tmp / "render_only").string();
  g.discard_frames = true;
  const sequence::GenerateSummary r = sequence::generateSequence(config, g);
  std::printf("render alone: %lld frames in %.2f s wall (%.1f ms/frame; renderer %.2f s)\n", (long long)r.frames_rendered,
              r.wall_s, 1e3 * r.wall_s / double(std::max<std::int64_t>(r.frames_rendered, 1)), r.render_s);
  std::fflush(stdout);
  g.out_dir = (tmp / "sequence").string();
  g.discard_frames = false;
  const sequence::GenerateSummary s = sequence::generateSequence(config, g);
  std::printf("generation:   %lld frames in %.2f s wall (%.1f ms/frame); renderer %.2f s, writer: range maps %.2f s, "
              "PNG %.2f s\n",
              (long long)s.frames_rendered, s.wall_s, 1e3 * s.wall_s / double(std::max<std::int64_t>(s.frames_rendered, 1)),
              s.render_s, s.write_range_s, s.write_png_s);
  std::uintmax_t bytes = 0;
  for (const auto& e : std::filesystem::recursive_directory_iterator(g.out_dir))
    if (e.is_regular_file()) bytes += e.file_size();
  std::printf("sequence: %.3f s of data, %.1f MB on disk\n", s.duration_s, double(bytes) / 1e6);
  if (o.out.empty()) std::filesystem::remove_all(tmp);
  std::printf("generate_wall_s=%.2f render_alone_s=%.2f ratio=%.3f realtime_factor=%.2f\n", s.wall_s, r.wall_s,
              r.wall_s > 0 ? s.wall_s / r.wall_s : 0.0, s.duration_s > 0 ? s.wall_s / s.duration_s : 0.0);
}

}  // namespace

void addGenerateCommand(CLI::App& app) {
  auto o = std::make_shared<GenerateCliOptions>();
  auto* c = app.add_subcommand("generate",
                               "Generate a sequence: images, range maps, IMU, ground truth and calibration in the "
                               "EuRoC/ASL layout");
  c->add_option("CONFIG", o->config, "Sequence config (default: config/sequences/palvio_default.yaml)");
  c->add_option("--out,-o", o->out, "Output folder")->required();
  c->add_option("--frames", o->frames, "Render only frames A:B (B exclusive), e.g. one slice per cluster job");
  c->add_flag("--resume", o->resume, "Continue an interrupted run in --out (renders only missing frames)");
  c->add_flag("--merge", o->merge, "Render nothing: check that all slices are present and finish the folder");
  c->add_option("--trajectory", o->trajectory, "Replay an EuRoC ground-truth csv or TUM file instead of the config's");
  c->add_option("--duration", o->duration_s, "Trajectory duration [s]")->each([o](const std::string&) { o->duration_given = true; });
  c->add_option("--seed", o->seed, "Master seed (trajectory, IMU noise, sensor noise)")->each([o](const std::string&) { o->seed_given = true; });
  c->add_flag("--imu-only", o->imu_only, "IMU, ground truth and calibration only (no rendering)");
  c->add_flag("--bag", o->bag, "Also write DIR/<name>.bag (ROS1: images, IMU, ground truth; PALVIO's topics)");
  c->add_flag("--quiet,-q", o->quiet, "No progress bar");
  c->callback([o] { runGenerate(*o); });

  // `palsim bench generate`: under the `bench` command that addRenderCommands created.
  CLI::App* bench = app.get_subcommand("bench");
  auto b = std::make_shared<GenerateCliOptions>();
  auto* bg = bench->add_subcommand("generate", "Generation time vs rendering alone on the same frames (pipeline overhead)");
  bg->add_option("CONFIG", b->config, "Sequence config (default: config/sequences/palvio_default.yaml)");
  bg->add_option("--duration", b->duration_s, "Trajectory duration [s]")->each([b](const std::string&) { b->duration_given = true; });
  bg->add_option("--out,-o", b->out, "Keep the generated sequence here (default: a temporary folder, removed)");
  bg->callback([b] { runBenchGenerate(*b); });
}

}  // namespace palsim::cli
