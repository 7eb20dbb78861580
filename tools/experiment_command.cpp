// `palsim experiment`: see experiment_command.h.
#include "tools/experiment_command.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include "eval/plot.h"
#include "eval/sequence_files.h"
#include "eval/vio_report.h"
#include "sim/sequence/config.h"
#include "sim/sequence/generator.h"
#include "sim/sequence/strict_yaml.h"
#include "tools/cli_common.h"
#include "tools/cli_files.h"
#include "tools/cli_parse.h"
#include "tools/progress.h"
#include "trajectories/metrics.h"
#include "trajectories/trajectory_io.h"

extern char** environ;

namespace palsim::cli {

namespace {

namespace fs = std::filesystem;

// ---- configuration -------------------------------------------------------------------------------

struct Band {
  std::string label;                               ///< "full" or "40-120"
  std::optional<std::pair<double, double>> deg;    ///< empty = the calibration's band
};

struct ExperimentConfig {
  std::string kind;  ///< fov-sweep | table2
  std::string name;
  std::vector<std::string> profiles;
  std::vector<std::uint64_t> seeds;
  std::vector<Band> bands;
  std::string calibration;          ///< a file, or builtin:pal
  std::optional<double> duration_s; ///< empty: each profile's own
  double rate_hz = 30;
  int spp = 1;
  /// Motion blur on the fast profiles: a profile whose yaw-rate peak reaches blur_min_yaw_radps is
  /// rendered with this exposure (0 = no blur anywhere).
  double blur_min_yaw_radps = 0, blur_exposure_s = 0;
  int blur_samples = 1;
  std::string vio_config;     ///< a vio.yaml (default: config/vio/experiment.yaml; empty: the VIO's defaults)
  std::string sequences_dir;  ///< empty: DIR/sequences
};

std::vector<std::string> defaultProfiles() {
  std::vector<std::string> p;
  for (int k = 1; k <= 10; ++k) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "palvio_id%02d", k);
    p.push_back(buf);
  }
  return p;
}

ExperimentConfig defaults(const std::string& kind) {
  ExperimentConfig c;
  c.kind = kind;
  c.profiles = defaultProfiles();
  // The VIO options over its defaults that the paper's experiments use (the back end at 10 Hz).
  c.vio_config = dataDir() + "/config/vio/experiment.yaml";
  if (kind == "fov-sweep") {
    c.name = "fov_sweep";
    c.seeds = {1, 2, 3};
    for (auto [a, b] : std::vector<std::pair<double, double>>{{40, 120}, {40, 110}, {40, 100}, {40, 90}, {40, 80},
                                                              {50, 120}, {60, 120}, {70, 120}, {80, 120}, {90, 120}})
      c.bands.push_back({bandLabel(a, b), std::make_pair(a, b)});
    c.calibration = dataDir() + "/config/calib/pal_640x480_camodocal.yaml";
  } else {
    c.name = "table2";
    c.seeds = {1};
    c.bands = {{"full", std::nullopt}, {bandLabel(40, 90), std::make_pair(40.0, 90.0)}};
    c.calibration = "builtin:pal";
    // The paper's fast sequences blur: 10 ms of exposure on the profiles that turn at 1.5 rad/s or more.
    c.blur_min_yaw_radps = 1.5;
    c.blur_exposure_s = 0.01;
    c.blur_samples = 4;
  }
  return c;
}

std::string absolutePath(const std::string& p, const fs::path& base) {
  if (p.empty() || p.rfind("builtin:", 0) == 0) return p;
  const fs::path q(p);
  return (q.is_absolute() ? q : base / q).lexically_normal().string();
}

// Reads exp.yaml over the defaults of `kind` (strict: unknown keys are errors naming file and line).
ExperimentConfig loadExperimentConfig(const std::string& kind, const std::string& path) {
  ExperimentConfig c = defaults(kind);
  if (path.empty()) return c;
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw InputError(path + ": not valid YAML: " + e.what());
  }
  const fs::path base = fs::absolute(path).parent_path();
  try {
    sequence::StrictMap m(root, path, "");
    m.get("name", &c.name);
    if (m.has("profiles")) {
      const YAML::Node n = m.raw("profiles");
      if (!n.IsSequence() || n.size() == 0) m.fail("profiles", "expected a non-empty list of trajectory spec names");
      c.profiles.clear();
      for (const auto& e : n) c.profiles.push_back(e.as<std::string>());
    }
    if (m.has("seeds")) {
      const YAML::Node n = m.raw("seeds");
      if (!n.IsSequence() || n.size() == 0) m.fail("seeds", "expected a non-empty list of seeds (integers >= 0)");
      c.seeds.clear();
      for (const auto& e : n) c.seeds.push_back(e.as<std::uint64_t>());
    }
    if (m.has("bands")) {
      const YAML::Node n = m.raw("bands");
      if (!n.IsSequence() || n.size() == 0) m.fail("bands", "expected a non-empty list of [min, max] degrees or 'full'");
      c.bands.clear();
      for (const auto& e : n) {
        if (e.IsScalar() && e.as<std::string>() == "full") {
          c.bands.push_back({"full", std::nullopt});
        } else if (e.IsSequence() && e.size() == 2) {
          const double a = e[0].as<double>(), b = e[1].as<double>();
          if (!(a >= 0 && a < b && b <= 180)) m.fail("bands", "expected 0 <= min < max <= 180 degrees, got " + bandLabel(a, b));
          c.bands.push_back({bandLabel(a, b), std::make_pair(a, b)});
        } else {
          m.fail("bands", "expected [min, max] in degrees or 'full'");
        }
      }
    }
    if (m.has("calibration")) {
      std::string cal;
      m.get("calibration", &cal);
      c.calibration = absolutePath(cal, base);
    }
    if (m.has("duration_s")) {
      double d = 0;
      m.get("duration_s", &d);
      if (!(d >= 1 && d <= 3600)) m.fail("duration_s", "expected a duration in [1, 3600] s");
      c.duration_s = d;
    }
    if (m.has("camera")) {
      sequence::StrictMap cam = m.map("camera");
      cam.get("rate_hz", &c.rate_hz);
      cam.get("spp", &c.spp);
      if (!(c.rate_hz > 0 && c.rate_hz <= 1000)) cam.fail("rate_hz", "expected a rate in (0, 1000] Hz");
      if (!(c.spp >= 1 && c.spp <= 64)) cam.fail("spp", "expected 1 .. 64 samples per pixel");
      cam.finish({"rate_hz", "spp"});
    }
    if (m.has("blur")) {
      sequence::StrictMap b = m.map("blur");
      b.get("min_yaw_rate_radps", &c.blur_min_yaw_radps);
      b.get("exposure_s", &c.blur_exposure_s);
      b.get("samples", &c.blur_samples);
      if (!(c.blur_exposure_s >= 0 && c.blur_exposure_s < 0.1)) b.fail("exposure_s", "expected [0, 0.1) s");
      if (!(c.blur_samples >= 1 && c.blur_samples <= 64)) b.fail("samples", "expected 1 .. 64");
      b.finish({"min_yaw_rate_radps", "exposure_s", "samples"});
    }
    if (m.has("vio")) {
      std::string v;
      m.get("vio", &v);
      c.vio_config = absolutePath(v, base);
    }
    if (m.has("sequences_dir")) {
      std::string d;
      m.get("sequences_dir", &d);
      c.sequences_dir = absolutePath(d, base);
    }
    m.finish({"name", "profiles", "seeds", "bands", "calibration", "duration_s", "camera", "blur", "vio", "sequences_dir"});
  } catch (const YAML::Exception& e) {
    throw InputError(path + ": " + e.what());
  } catch (const std::exception& e) {
    throw InputError(e.what());
  }
  return c;
}

std::string configYaml(const ExperimentConfig& c) {
  YAML::Emitter y;
  y << YAML::BeginMap;
  y << YAML::Key << "kind" << YAML::Value << c.kind;
  y << YAML::Key << "name" << YAML::Value << c.name;
  y << YAML::Key << "program_version" << YAML::Value << std::string("palsim ") + PALSIM_VERSION;
  y << YAML::Key << "profiles" << YAML::Value << YAML::Flow << c.profiles;
  y << YAML::Key << "seeds" << YAML::Value << YAML::Flow << c.seeds;
  y << YAML::Key << "bands" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const Band& b : c.bands) {
    if (b.deg) y << YAML::Flow << std::vector<double>{b.deg->first, b.deg->second};
    else y << "full";
  }
  y << YAML::EndSeq;
  y << YAML::Key << "calibration" << YAML::Value << c.calibration;
  y << YAML::Key << "duration_s" << YAML::Value;
  if (c.duration_s) y << *c.duration_s;
  else y << YAML::Null;
  y << YAML::Key << "camera" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "rate_hz" << YAML::Value
    << c.rate_hz << YAML::Key << "spp" << YAML::Value << c.spp << YAML::EndMap;
  y << YAML::Key << "blur" << YAML::Value << YAML::Flow << YAML::BeginMap << YAML::Key << "min_yaw_rate_radps"
    << YAML::Value << c.blur_min_yaw_radps << YAML::Key << "exposure_s" << YAML::Value << c.blur_exposure_s
    << YAML::Key << "samples" << YAML::Value << c.blur_samples << YAML::EndMap;
  y << YAML::Key << "vio" << YAML::Value << c.vio_config;
  y << YAML::Key << "sequences_dir" << YAML::Value << c.sequences_dir;
  y << YAML::EndMap;
  return std::string(y.c_str()) + "\n";
}

// Reads DIR/experiment.yaml back (what `run` and --collect work from).
ExperimentConfig readResolved(const fs::path& dir) {
  const fs::path p = dir / "experiment.yaml";
  if (!fs::exists(p)) throw InputError(dir.string() + ": not an experiment folder (no experiment.yaml)");
  const YAML::Node r = YAML::LoadFile(p.string());
  ExperimentConfig c;
  c.kind = r["kind"].as<std::string>();
  c.name = r["name"].as<std::string>();
  for (const auto& e : r["profiles"]) c.profiles.push_back(e.as<std::string>());
  for (const auto& e : r["seeds"]) c.seeds.push_back(e.as<std::uint64_t>());
  for (const auto& e : r["bands"]) {
    if (e.IsScalar()) c.bands.push_back({"full", std::nullopt});
    else c.bands.push_back({bandLabel(e[0].as<double>(), e[1].as<double>()), std::make_pair(e[0].as<double>(), e[1].as<double>())});
  }
  c.calibration = r["calibration"].as<std::string>();
  if (!r["duration_s"].IsNull()) c.duration_s = r["duration_s"].as<double>();
  c.rate_hz = r["camera"]["rate_hz"].as<double>();
  c.spp = r["camera"]["spp"].as<int>();
  c.blur_min_yaw_radps = r["blur"]["min_yaw_rate_radps"].as<double>();
  c.blur_exposure_s = r["blur"]["exposure_s"].as<double>();
  c.blur_samples = r["blur"]["samples"].as<int>();
  c.vio_config = r["vio"].IsNull() ? "" : r["vio"].as<std::string>();
  c.sequences_dir = r["sequences_dir"].IsNull() ? "" : r["sequences_dir"].as<std::string>();
  return c;
}

// ---- runs ----------------------------------------------------------------------------------------

struct RunId {
  std::string profile;
  std::uint64_t seed = 0;
  Band band;
  std::string seq() const { return profile + "_s" + std::to_string(seed); }
  std::string id() const { return seq() + "/" + band.label; }
};

std::vector<RunId> runsOf(const ExperimentConfig& c) {
  std::vector<RunId> r;
  for (const std::string& p : c.profiles)
    for (const std::uint64_t s : c.seeds)
      for (const Band& b : c.bands) r.push_back({p, s, b});
  return r;
}

fs::path sequencesDir(const ExperimentConfig& c, const fs::path& dir) {
  return c.sequences_dir.empty() ? dir / "sequences" : fs::path(c.sequences_dir);
}
fs::path runDir(const fs::path& dir, const RunId& r) { return dir / "runs" / r.seq() / r.band.label; }
bool finished(const fs::path& dir, const RunId& r) { return fs::exists(runDir(dir, r) / "run.yaml"); }

std::string selfExe() {
  std::error_code ec;
  std::string p = fs::read_symlink("/proc/self/exe", ec).string();
  if (ec) return "palsim";
  // A binary replaced while it runs (a rebuild during a long experiment) reads "PATH (deleted)": the
  // jobs then start the new one at the same path.
  const std::string deleted = " (deleted)";
  if (p.size() > deleted.size() && p.compare(p.size() - deleted.size(), deleted.size(), deleted) == 0)
    p.resize(p.size() - deleted.size());
  return p;
}

// Spawns argv with stdout and stderr into `log` (no shell); returns the pid. own_group: the child
// leads a new process group (its own children join it), so that one kill(-pid) stops its whole tree.
pid_t spawn(const std::vector<std::string>& argv, const std::string& log, bool own_group = false) {
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  sigset_t none;
  sigemptyset(&none);
  posix_spawnattr_setsigmask(&attr, &none);  // the caller may block signals around spawn()
  short flags = POSIX_SPAWN_SETSIGMASK;
  if (own_group) {
    flags |= POSIX_SPAWN_SETPGROUP;
    posix_spawnattr_setpgroup(&attr, 0);
  }
  posix_spawnattr_setflags(&attr, flags);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  if (!log.empty()) {
    posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
  }
  std::vector<char*> a;
  for (const std::string& s : argv) a.push_back(const_cast<char*>(s.c_str()));
  a.push_back(nullptr);
  pid_t pid = 0;
  const int rc = posix_spawn(&pid, a[0], &fa, &attr, a.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  if (rc != 0) throw InputError("cannot start " + argv[0] + ": " + std::strerror(rc));
  return pid;
}

// The runs in flight, for the signal handler (async-signal-safe: a fixed array of process groups).
constexpr int kMaxRunning = 256;
volatile sig_atomic_t g_running[kMaxRunning] = {};
volatile sig_atomic_t g_interrupted = 0;

// SIGINT / SIGTERM to the experiment: stop every run's process tree; the main loop then waits for
// them and stops. Their temporary folders stay behind for --resume to clear.
void onExperimentSignal(int sig) {
  g_interrupted = sig;
  for (int i = 0; i < kMaxRunning; ++i)
    if (g_running[i] > 0) ::kill(-pid_t(g_running[i]), SIGTERM);
}

int waitFor(pid_t pid) {
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

// The sequence of a run, generated once: the first job to need it renders it under an exclusive
// lock (flock on <seq>.lock beside it), the others wait; the generator resumes a partial one.
// The sequence config of a run: the profile with this seed, the experiment's calibration and camera,
// blur on the fast profiles.
sequence::SequenceConfig sequenceConfig(const ExperimentConfig& c, const fs::path& seqs, const RunId& r) {
  std::ostringstream y;
  y << "name: " << r.seq() << "\nseed: " << r.seed << "\ncalibration: " << c.calibration
    << "\ntrajectory: builtin:" << r.profile << "\ncamera: {rate_hz: " << c.rate_hz << ", spp: " << c.spp
    << ", write_depth: false}\n";
  const fs::path cfg_path = seqs / (r.seq() + ".yaml");
  writeFilesAtomically({{cfg_path.string(), y.str()}});
  sequence::ConfigOverrides ov;
  ov.seed = r.seed;
  if (c.duration_s) ov.duration_s = *c.duration_s;
  sequence::SequenceConfig sc = sequence::loadSequenceConfig(cfg_path.string(), dataDir(), ov);
  if (c.blur_exposure_s > 0) {
    const auto* pm = std::get_if<trajectories::PalvioMotionOptions>(&sc.trajectory.kind);
    if (pm && pm->yaw_rate_peak_radps >= c.blur_min_yaw_radps) {
      sc.camera.exposure_s = c.blur_exposure_s;
      sc.camera.blur_samples = c.blur_samples;
    }
  }
  sc.program_version = std::string("palsim ") + PALSIM_VERSION;
  return sc;
}

// The sequence of a run, generated once: the first job to need it renders it under an exclusive
// lock (flock on <seq>.lock beside it), the others wait; the generator resumes a partial one. A
// complete sequence of that name must be this rendering (its sequence.yaml, the resolved config),
// else another experiment's sequences_dir is being mixed in: an error.
fs::path ensureSequence(const ExperimentConfig& c, const fs::path& dir, const RunId& r) {
  const fs::path seqs = sequencesDir(c, dir);
  fs::create_directories(seqs);
  const fs::path seq = seqs / r.seq();
  const std::string lock_path = (seqs / (r.seq() + ".lock")).string();
  const int fd = ::open(lock_path.c_str(), O_RDWR | O_CREAT, 0644);
  if (fd < 0) throw InputError(lock_path + ": cannot open the lock file");
  while (flock(fd, LOCK_EX) != 0 && errno == EINTR) {
  }
  try {
    const sequence::SequenceConfig sc = sequenceConfig(c, seqs, r);
    if (fs::exists(seq / "manifest.yaml")) {
      std::ifstream in(seq / "sequence.yaml");
      const std::string have((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      if (have != sequence::configToYaml(sc))
        throw InputError(seq.string() + ": holds another rendering of " + r.seq() +
                         " (its sequence.yaml differs from this experiment's); use another sequences_dir");
    } else {
      sequence::GenerateOptions g;
      g.out_dir = seq.string();
      g.data_dir = dataDir();
      g.resume = fs::exists(seq);
      sequence::generateSequence(sc, g);
    }
  } catch (...) {
    ::close(fd);
    throw;
  }
  ::close(fd);
  return seq;
}

std::string runYaml(const ExperimentConfig& c, const RunId& r, const std::vector<std::string>& cmd, double wall_s,
                    std::size_t runs_in_process) {
  YAML::Emitter y;
  y << YAML::BeginMap;
  y << YAML::Key << "experiment" << YAML::Value << c.name;
  y << YAML::Key << "kind" << YAML::Value << c.kind;
  y << YAML::Key << "run" << YAML::Value << r.id();
  y << YAML::Key << "profile" << YAML::Value << r.profile;
  y << YAML::Key << "seed" << YAML::Value << r.seed;
  y << YAML::Key << "band" << YAML::Value << r.band.label;
  y << YAML::Key << "program_version" << YAML::Value << std::string("palsim ") + PALSIM_VERSION;
  std::string line;
  for (const std::string& a : cmd) line += (line.empty() ? "" : " ") + a;
  y << YAML::Key << "command" << YAML::Value << line;
  y << YAML::Key << "wall_s" << YAML::Value << wall_s;
  y << YAML::Key << "runs_in_process" << YAML::Value << runs_in_process;
  y << YAML::EndMap;
  return std::string(y.c_str()) + "\n";
}

// Runs of one sequence in one process: the sequence (generated if needed), one `palsim vio` over
// all their bands (each image decoded once; each band's result is that of a run by itself, bit for
// bit) into temporary folders, each run's score (eval.json), run.yaml last, then the renames into
// place. threads > 0: the OpenCV threads of palsim vio.
void runOne(const fs::path& dir, const std::vector<std::string>& run_ids, int threads) {
  const ExperimentConfig c = readResolved(dir);
  std::vector<RunId> runs;
  for (const std::string& id : run_ids) {
    std::optional<RunId> found;
    for (const RunId& r : runsOf(c))
      if (r.id() == id) found = r;
    if (!found) throw InputError(dir.string() + ": no run '" + id + "' in experiment.yaml");
    if (!runs.empty() && found->seq() != runs.front().seq())
      throw InputError(id + ": not a run of " + runs.front().seq() + " (the runs of one process share a sequence)");
    if (finished(dir, *found)) {
      std::printf("%s: finished already\n", id.c_str());
      continue;
    }
    runs.push_back(*found);
  }
  if (runs.empty()) return;
  const auto t0 = std::chrono::steady_clock::now();
  const fs::path seq = ensureSequence(c, dir, runs.front());
  const std::string suffix = ".tmp-" + std::to_string(::getpid());
  const fs::path seq_runs = runDir(dir, runs.front()).parent_path();
  auto tmpOf = [&](const RunId& r) { return seq_runs / (r.band.label + suffix); };
  std::vector<std::string> cmd = {selfExe(), "vio", seq.string(), "--config", (dir / "vio.yaml").string(), "--out",
                                  (seq_runs / ("{band}" + suffix) / "est.tum").string(), "-q"};
  if (threads > 0) cmd.insert(cmd.end(), {"--threads", std::to_string(threads)});
  for (const RunId& r : runs) {
    const fs::path tmp = tmpOf(r);
    fs::remove_all(tmp);
    fs::create_directories(tmp);
    cmd.insert(cmd.end(), {"--band", r.band.deg ? std::to_string(r.band.deg->first) + ":" + std::to_string(r.band.deg->second)
                                                : std::string("full")});
  }
  const fs::path first_tmp = tmpOf(runs.front());
  const int rc = waitFor(spawn(cmd, (first_tmp / "vio.log").string()));
  if (rc != 0)
    throw InputError(runs.front().seq() + ": palsim vio exited with " + std::to_string(rc) + " (its log: " +
                     (first_tmp / "vio.log").string() + ")");
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // The log of the process goes into each of its runs.
  for (const RunId& r : runs) {
    const fs::path tmp = tmpOf(r);
    if (tmp != first_tmp) fs::copy_file(first_tmp / "vio.log", tmp / "vio.log", fs::copy_options::overwrite_existing);
  }
  for (const RunId& r : runs) {
    const fs::path tmp = tmpOf(r);
    eval::VioRunScore score = eval::scoreVioRun(seq.string(), tmp.string());
    nlohmann::ordered_json j = score.toJson();
    const fs::path final_dir = runDir(dir, r);
    j["run_dir"] = final_dir.string();
    writeFilesAtomically({{(tmp / "eval.json").string(), j.dump(1) + "\n"}});
    writeFilesAtomically({{(tmp / "run.yaml").string(), runYaml(c, r, cmd, wall_s, runs.size())}});
    fs::remove_all(final_dir);
    fs::rename(tmp, final_dir);
    std::printf("%s: done (%zu run(s) in one process, %.1f s)\n", r.id().c_str(), runs.size(), wall_s);
  }
}

// Temporaries of runs whose process is gone (a killed experiment).
void clearDeadTemporaries(const fs::path& dir) {
  const fs::path runs = dir / "runs";
  if (!fs::exists(runs)) return;
  for (const auto& seq : fs::directory_iterator(runs)) {
    if (!seq.is_directory()) continue;
    for (const auto& e : fs::directory_iterator(seq.path())) {
      const std::string n = e.path().filename().string();
      const std::size_t k = n.find(".tmp-");
      if (k == std::string::npos) continue;
      const pid_t pid = pid_t(std::stol(n.substr(k + 5)));
      if (::kill(pid, 0) != 0 && errno == ESRCH) fs::remove_all(e.path());
    }
  }
}

// ---- collection ----------------------------------------------------------------------------------

struct RunResult {
  RunId id;
  bool finished = false;
  bool scored = false;  ///< a trajectory that could be scored
  double ate = NAN, rpet = NAN, rper = NAN;
  int failures = 0, inits = 0;
};

double num(const nlohmann::json& j, const char* key) {
  const auto it = j.find(key);
  return it == j.end() || it->is_null() ? NAN : it->get<double>();
}

RunResult readRun(const fs::path& dir, const RunId& r) {
  RunResult out;
  out.id = r;
  if (!finished(dir, r)) return out;
  out.finished = true;
  const fs::path p = runDir(dir, r) / "eval.json";
  nlohmann::json j;
  try {
    std::ifstream in(p);
    j = nlohmann::json::parse(in);
  } catch (const std::exception& e) {
    throw InputError(p.string() + ": not a palsim eval-vio JSON: " + e.what());
  }
  const nlohmann::json& s = j.at("summary");
  out.ate = num(s, "ATE_m");
  out.rpet = num(s, "RPEt_pct");
  out.rper = num(s, "RPEr_deg_per_m");
  const double f = num(s, "failures"), i = num(s, "inits");
  out.failures = std::isfinite(f) ? int(f) : 0;
  out.inits = std::isfinite(i) ? int(i) : 0;
  out.scored = std::isfinite(out.ate);
  return out;
}

std::string g(double x, int digits = 6) {
  if (!std::isfinite(x)) return "nan";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.*g", digits, x);
  return buf;
}

struct Stats {
  int n = 0;
  double mean = NAN, std = NAN;
};
Stats stats(const std::vector<double>& v) {
  Stats s;
  s.n = int(v.size());
  if (v.empty()) return s;
  double sum = 0;
  for (const double x : v) sum += x;
  s.mean = sum / double(v.size());
  double ss = 0;
  for (const double x : v) ss += (x - s.mean) * (x - s.mean);
  s.std = v.size() > 1 ? std::sqrt(ss / double(v.size() - 1)) : 0.0;  // sample standard deviation
  return s;
}

std::string pm(const Stats& s, int digits = 4) { return g(s.mean, digits) + " ± " + g(s.std, digits); }

// An external estimator's trajectories: NAME=DIR, DIR/<profile>_s<seed>.tum (or DIR/<profile>.tum),
// stamps on the IMU clock, or on the camera clock with "@camera" (then shifted by the sequence's td).
struct External {
  std::string name, dir;
  bool camera_clock = false;
};

External parseExternal(const std::string& s) {
  const std::size_t eq = s.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == s.size())
    throw InputError("--external: expected NAME=DIR[@camera], got '" + s + "'");
  External e{s.substr(0, eq), s.substr(eq + 1)};
  if (e.dir.size() > 7 && e.dir.compare(e.dir.size() - 7, 7, "@camera") == 0) {
    e.camera_clock = true;
    e.dir.resize(e.dir.size() - 7);
  }
  if (!fs::is_directory(e.dir)) throw InputError("--external " + e.name + ": " + e.dir + " is not a folder");
  return e;
}

RunResult scoreExternal(const ExperimentConfig& c, const fs::path& dir, const External& e, const RunId& r) {
  RunResult out;
  out.id = r;
  fs::path est = fs::path(e.dir) / (r.seq() + ".tum");
  if (!fs::exists(est)) est = fs::path(e.dir) / (r.profile + ".tum");
  if (!fs::exists(est)) return out;
  out.finished = true;
  const fs::path seq = sequencesDir(c, dir) / r.seq();
  trajectories::EvalOptions o;
  if (e.camera_clock) {
    const auto td = eval::sequenceTd(seq.string());
    o.est_time_offset_ns = td ? std::llround(td->td_s * 1e9) : 0;
  }
  const trajectories::EvalResult res =
      trajectories::evaluate(trajectories::readTumFile((seq / "groundtruth.tum").string()),
                             trajectories::readTumFile(est.string()), o);
  out.ate = res.ate_m.rmse;
  out.rpet = res.rpe_t_pct;
  out.rper = res.rpe_r_deg_per_m;
  out.scored = std::isfinite(out.ate);
  return out;
}

std::string runsCsv(const std::vector<RunResult>& rs) {
  std::string s = "#run,profile,seed,band,finished,scored,ate_m,rpet_pct,rper_deg_per_m,inits,failures\n";
  for (const RunResult& r : rs)
    s += r.id.id() + "," + r.id.profile + "," + std::to_string(r.id.seed) + "," + r.id.band.label + "," +
         (r.finished ? "1" : "0") + "," + (r.scored ? "1" : "0") + "," + g(r.ate) + "," + g(r.rpet) + "," + g(r.rper) +
         "," + std::to_string(r.inits) + "," + std::to_string(r.failures) + "\n";
  return s;
}

struct Tables {
  std::string csv, md;
  std::string summary;  ///< a line for the terminal
};

// fov-sweep: per band over profiles x seeds. A run is ok when it initialized and never failed;
// failed otherwise (its failures counted); the error statistics are over the runs with a scored
// trajectory (failed ones included, as the paper's table does), and their count is stated.
Tables sweepTables(const ExperimentConfig& c, const std::vector<RunResult>& rs) {
  Tables t;
  t.csv = "band,min_deg,max_deg,runs,ok,failed,ate_mean_m,ate_std_m,rpet_mean_pct,rpet_std_pct,rper_mean_deg_per_m,"
          "rper_std_deg_per_m,scored,failures,missing\n";
  t.md = "| band [deg] | runs | ok | failed (failures) | ATE [m] | RPEt [%] | RPEr [deg/m] |\n|---|---|---|---|---|---|---|\n";
  for (const Band& b : c.bands) {
    std::vector<double> ate, rpet, rper;
    int runs = 0, ok = 0, failed = 0, failures = 0, missing = 0;
    for (const RunResult& r : rs) {
      if (r.id.band.label != b.label) continue;
      ++runs;
      if (!r.finished) {
        ++missing;
        continue;
      }
      const bool good = r.inits >= 1 && r.failures == 0 && r.scored;
      ok += good;
      failed += !good;
      failures += r.failures;
      if (r.scored) {
        ate.push_back(r.ate);
        rpet.push_back(r.rpet);
        rper.push_back(r.rper);
      }
    }
    const Stats a = stats(ate), p = stats(rpet), q = stats(rper);
    t.csv += b.label + "," + (b.deg ? g(b.deg->first) : "nan") + "," + (b.deg ? g(b.deg->second) : "nan") + "," +
             std::to_string(runs) + "," + std::to_string(ok) + "," + std::to_string(failed) + "," + g(a.mean) + "," +
             g(a.std) + "," + g(p.mean) + "," + g(p.std) + "," + g(q.mean) + "," + g(q.std) + "," + std::to_string(a.n) +
             "," + std::to_string(failures) + "," + std::to_string(missing) + "\n";
    t.md += "| " + b.label + " | " + std::to_string(runs) + (missing ? " (" + std::to_string(missing) + " missing)" : "") +
            " | " + std::to_string(ok) + " | " + std::to_string(failed) + " (" + std::to_string(failures) + ") | " +
            pm(a) + " | " + pm(p, 3) + " | " + pm(q, 3) + " |\n";
  }
  t.md += "\nmean ± sample standard deviation over the runs with a scored trajectory; ok = initialized and never failed.\n";
  return t;
}

// table2: per sequence (profile x seed) one row; per band (and per external estimator) ATE, RPEt,
// RPEr; then the mean over the sequences, and the ratio of the first band's mean ATE to the others'.
Tables table2Tables(const ExperimentConfig& c, const std::vector<RunResult>& rs,
                    const std::vector<std::pair<std::string, std::vector<RunResult>>>& ext) {
  Tables t;
  std::vector<std::string> cols;
  for (const Band& b : c.bands) cols.push_back(b.label);
  for (const auto& [name, v] : ext) cols.push_back(name);
  t.csv = "sequence";
  t.md = "| sequence |";
  std::string sep = "|---|";
  for (const std::string& col : cols) {
    t.csv += "," + col + "_ate_m," + col + "_rpet_pct," + col + "_rper_deg_per_m," + col + "_failures";
    t.md += " " + col + " ATE [m] | RPEt [%] | RPEr [deg/m] |";
    sep += "---|---|---|";
  }
  t.csv += "\n";
  t.md += "\n" + sep + "\n";
  std::vector<std::vector<double>> ate_cols(cols.size());
  auto cell = [&](const RunResult* r, std::size_t col, std::string* csv, std::string* md) {
    if (!r || !r->finished) {
      *csv += ",nan,nan,nan,nan";
      *md += " missing | | |";
      return;
    }
    *csv += "," + g(r->ate) + "," + g(r->rpet) + "," + g(r->rper) + "," + std::to_string(r->failures);
    *md += " " + g(r->ate, 4) + (r->failures ? " (" + std::to_string(r->failures) + " failures)" : "") + " | " +
           g(r->rpet, 3) + " | " + g(r->rper, 3) + " |";
    if (r->scored) ate_cols[col].push_back(r->ate);
  };
  std::vector<std::vector<double>> rpet_cols(cols.size()), rper_cols(cols.size());
  for (const std::string& p : c.profiles)
    for (const std::uint64_t s : c.seeds) {
      const std::string seq = p + "_s" + std::to_string(s);
      t.csv += seq;
      t.md += "| " + seq + " |";
      std::size_t col = 0;
      auto find = [&](const std::vector<RunResult>& v, const std::string& band) -> const RunResult* {
        for (const RunResult& r : v)
          if (r.id.seq() == seq && (band.empty() || r.id.band.label == band)) return &r;
        return nullptr;
      };
      for (const Band& b : c.bands) {
        const RunResult* r = find(rs, b.label);
        if (r && r->scored) rpet_cols[col].push_back(r->rpet), rper_cols[col].push_back(r->rper);
        cell(r, col++, &t.csv, &t.md);
      }
      for (const auto& [name, v] : ext) {
        const RunResult* r = find(v, "");
        if (r && r->scored) rpet_cols[col].push_back(r->rpet), rper_cols[col].push_back(r->rper);
        cell(r, col++, &t.csv, &t.md);
      }
      t.csv += "\n";
      t.md += "\n";
    }
  t.csv += "mean";
  t.md += "| **mean** |";
  for (std::size_t k = 0; k < cols.size(); ++k) {
    t.csv += "," + g(stats(ate_cols[k]).mean) + "," + g(stats(rpet_cols[k]).mean) + "," + g(stats(rper_cols[k]).mean) + ",nan";
    t.md += " **" + g(stats(ate_cols[k]).mean, 4) + "** | " + g(stats(rpet_cols[k]).mean, 3) + " | " +
            g(stats(rper_cols[k]).mean, 3) + " |";
  }
  t.csv += "\n";
  t.md += "\n";
  if (cols.size() >= 2) {
    const double a0 = stats(ate_cols[0]).mean;
    for (std::size_t k = 1; k < cols.size(); ++k) {
      const std::string line = "mean ATE " + cols[0] + " / " + cols[k] + " = " + g(a0 / stats(ate_cols[k]).mean, 4);
      t.md += "\n" + line + "\n";
      t.summary += (t.summary.empty() ? "" : "; ") + line;
    }
  }
  return t;
}

std::string htmlEscape(const std::string& s) {
  std::string o;
  for (const char ch : s) {
    if (ch == '<') o += "&lt;";
    else if (ch == '>') o += "&gt;";
    else if (ch == '&') o += "&amp;";
    else o += ch;
  }
  return o;
}

// A markdown table (as written above) as an HTML table; other lines as paragraphs.
std::string mdToHtml(const std::string& md) {
  std::string h;
  std::istringstream in(md);
  bool table = false;
  for (std::string line; std::getline(in, line);) {
    if (line.rfind("|", 0) == 0) {
      if (line.rfind("|---", 0) == 0) continue;
      const bool header = !table;  // a table's first row names its columns
      if (!table) h += "<table>\n", table = true;
      h += "<tr>";
      std::string cell;
      std::istringstream cells(line.substr(1));
      while (std::getline(cells, cell, '|')) {
        std::string c = htmlEscape(cell);
        // **bold** (the mean rows) as <b>.
        for (std::size_t a = c.find("**"); a != std::string::npos; a = c.find("**", a)) {
          const std::size_t b = c.find("**", a + 2);
          if (b == std::string::npos) break;
          c = c.substr(0, a) + "<b>" + c.substr(a + 2, b - a - 2) + "</b>" + c.substr(b + 2);
        }
        h += std::string(header ? "<th>" : "<td>") + c + (header ? "</th>" : "</td>");
      }
      h += "</tr>\n";
    } else {
      if (table) h += "</table>\n", table = false;
      if (!line.empty()) h += "<p>" + htmlEscape(line) + "</p>\n";
    }
  }
  if (table) h += "</table>\n";
  return h;
}

// Builds runs.csv, the tables, the plots and report.html from the finished run folders.
void collect(const fs::path& dir, const std::vector<External>& externals, bool quiet) {
  const ExperimentConfig c = readResolved(dir);
  std::vector<RunResult> rs;
  for (const RunId& r : runsOf(c)) rs.push_back(readRun(dir, r));
  std::vector<std::pair<std::string, std::vector<RunResult>>> ext;
  for (const External& e : externals) {
    std::vector<RunResult> v;
    for (const RunId& r : runsOf(c))
      if (r.band.label == c.bands.front().label) v.push_back(scoreExternal(c, dir, e, r));
    ext.emplace_back(e.name, std::move(v));
  }
  const Tables t = c.kind == "table2" ? table2Tables(c, rs, ext) : sweepTables(c, rs);
  int done = 0;
  for (const RunResult& r : rs) done += r.finished;
  writeFilesAtomically({{(dir / "runs.csv").string(), runsCsv(rs)},
                        {(dir / "table.csv").string(), t.csv},
                        {(dir / "table.md").string(), "# " + c.name + " (" + c.kind + ")\n\n" + t.md}});

  // Pictures: matplotlib through tools/plots/palsim_plots.py (eval/plot.h). A picture that cannot be
  // drawn is named on the page with the reason; the tables stand without it.
  eval::PlotScript plots;
  plots.script = plotScriptPath();
  std::vector<std::pair<std::string, std::string>> pictures;  // file, caption
  std::string plot_note;
  fs::create_directories(dir / "plots");
  auto draw = [&](const std::vector<std::string>& args, const std::string& file, const std::string& caption) {
    try {
      eval::runPlotScript(plots, args);
      pictures.emplace_back("plots/" + file, caption);
    } catch (const std::exception& e) {
      plot_note += file + " not drawn: " + e.what() + " ";
    }
  };
  if (c.kind == "fov-sweep")
    draw({"band-sweep", (dir / "table.csv").string(), (dir / "plots/band_sweep.png").string()}, "band_sweep.png",
         "ATE against the band (mean ± std over the runs)");
  if (c.kind == "table2")
    draw({"table2", (dir / "table.csv").string(), (dir / "plots/table2.png").string()}, "table2.png",
         "ATE, RPEt and RPEr per sequence, one bar per band or estimator");
  // Per sequence of the first seed: its trajectory and relative errors in the first band.
  for (const RunResult& r : rs) {
    if (!r.finished || !r.scored || r.id.band.label != c.bands.front().label || r.id.seed != c.seeds.front()) continue;
    const std::string name = r.id.seq() + "_" + r.id.band.label;
    const std::string json = (runDir(dir, r.id) / "eval.json").string();
    draw({"trajectory", json, (dir / "plots" / (name + "_trajectory.png")).string()}, name + "_trajectory.png",
         r.id.id() + ": top view and ATE over time");
    draw({"rpe", json, (dir / "plots" / (name + "_rpe.png")).string()}, name + "_rpe.png",
         r.id.id() + ": relative errors over distance");
  }
  std::string html = "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>" + htmlEscape(c.name) +
                     "</title>\n<style>body{font-family:sans-serif;max-width:1200px;margin:2em auto}table{border-collapse:"
                     "collapse}td,th{border:1px solid #ccc;padding:2px 8px}th{background:#eee}img{max-width:100%}</style></head><body>\n";
  html += "<h1>" + htmlEscape(c.name) + " (" + htmlEscape(c.kind) + ")</h1>\n<p>" + std::to_string(done) + " of " +
          std::to_string(rs.size()) + " runs finished. Configuration: <a href=\"experiment.yaml\">experiment.yaml</a>, "
          "<a href=\"vio.yaml\">vio.yaml</a>; tables: <a href=\"table.md\">table.md</a>, <a href=\"table.csv\">table.csv"
          "</a>, every run: <a href=\"runs.csv\">runs.csv</a>.</p>\n";
  html += mdToHtml(t.md);
  if (!plot_note.empty()) html += "<p>" + htmlEscape(plot_note) + "</p>\n";
  for (const auto& [file, caption] : pictures)
    html += "<figure><img src=\"" + file + "\"><figcaption>" + htmlEscape(caption) + "</figcaption></figure>\n";
  html += "<h2>Runs</h2>\n<ul>\n";
  for (const RunResult& r : rs)
    if (r.finished)
      html += "<li><a href=\"runs/" + r.id.id() + "/eval.json\">" + htmlEscape(r.id.id()) + "</a> ATE " + g(r.ate, 4) +
              " m, " + std::to_string(r.failures) + " failures</li>\n";
  html += "</ul>\n</body></html>\n";
  writeFilesAtomically({{(dir / "report.html").string(), html}});
  if (!quiet) std::fputs(t.md.c_str(), stdout);
  std::printf("%d of %zu runs finished; wrote %s/table.md, table.csv, runs.csv, report.html%s\n", done, rs.size(),
              dir.c_str(), t.summary.empty() ? "" : ("\n" + t.summary).c_str());
}

// ---- the experiment command ------------------------------------------------------------------------

struct ExperimentCliOptions {
  std::string kind, config, out, jobs_file;
  bool resume = false, collect_only = false, quiet = false;
  int jobs = 0;
  int bands_per_job = 0;  ///< runs of a sequence in one process (0: all its unfinished ones)
  std::vector<std::string> externals;
};

void runExperiment(const ExperimentCliOptions& o) {
  const fs::path dir(o.out);
  std::vector<External> externals;
  for (const std::string& e : o.externals) externals.push_back(parseExternal(e));
  if (o.collect_only) {
    collect(dir, externals, o.quiet);
    return;
  }
  ExperimentConfig c = loadExperimentConfig(o.kind, o.config);
  // The VIO options every run uses, resolved once (the defaults when none are given).
  std::vector<std::string> print = {selfExe(), "vio", "--print-config"};
  if (!c.vio_config.empty()) print.insert(print.end(), {"--config", c.vio_config});
  const std::string yaml = configYaml(c);
  if (fs::exists(dir / "experiment.yaml")) {
    std::ifstream in(dir / "experiment.yaml");
    const std::string old((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (!o.resume)
      throw InputError(dir.string() + ": holds an experiment already; --resume continues it, --collect rebuilds its tables");
    if (old != yaml)
      throw InputError(dir.string() + "/experiment.yaml: differs from this configuration (another experiment, or another "
                       "palsim version); use another --out");
  } else if (fs::exists(dir) && !fs::is_empty(dir)) {
    throw InputError(dir.string() + ": exists and is not an experiment folder; use a new --out");
  }
  fs::create_directories(dir);
  {
    const fs::path vio_tmp = dir / "vio.yaml.print";
    const int rc = waitFor(spawn(print, vio_tmp.string()));
    if (rc != 0) {
      std::ifstream in(vio_tmp);
      const std::string msg((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      fs::remove(vio_tmp);
      throw InputError("vio options: " + msg);
    }
    std::ifstream in(vio_tmp);
    const std::string v((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    fs::remove(vio_tmp);
    writeFilesAtomically({{(dir / "experiment.yaml").string(), yaml}, {(dir / "vio.yaml").string(), v}});
  }
  clearDeadTemporaries(dir);
  std::vector<RunId> todo;
  const std::vector<RunId> all = runsOf(c);
  for (const RunId& r : all)
    if (!finished(dir, r)) todo.push_back(r);
  // Jobs: the unfinished runs of a sequence, o.bands_per_job at a time (0: all of them), in one
  // process each (the images decoded once for all its bands).
  std::vector<std::vector<RunId>> jobs_todo;
  for (const RunId& r : todo) {
    if (jobs_todo.empty() || jobs_todo.back().front().seq() != r.seq() ||
        (o.bands_per_job > 0 && int(jobs_todo.back().size()) >= o.bands_per_job))
      jobs_todo.push_back({});
    jobs_todo.back().push_back(r);
  }
  std::printf("experiment %s (%s): %zu sequences x %zu bands = %zu runs, %zu to do in %zu jobs, into %s\n",
              c.name.c_str(), c.kind.c_str(), c.profiles.size() * c.seeds.size(), c.bands.size(), all.size(),
              todo.size(), jobs_todo.size(), dir.c_str());
  std::fflush(stdout);
  auto runCommand = [&](const std::vector<RunId>& job) {
    std::vector<std::string> a = {selfExe(), "experiment", "run", fs::absolute(dir).string()};
    for (const RunId& r : job) a.push_back(r.id());
    return a;
  };
  if (!o.jobs_file.empty()) {
    std::string lines;
    for (const auto& job : jobs_todo) {
      std::string line;
      for (const std::string& a : runCommand(job)) line += (line.empty() ? "" : " ") + a;
      lines += line + "\n";
    }
    writeFilesAtomically({{o.jobs_file, lines}});
    std::printf("wrote %zu job lines (%zu runs) to %s; run them (GNU parallel, tools/cluster/), then --collect\n",
                jobs_todo.size(), todo.size(), o.jobs_file.c_str());
    return;
  }
  const int cores = std::max(1, int(std::thread::hardware_concurrency()));
  const int jobs = o.jobs > 0 ? o.jobs : cores;
  // The cores shared out: each job's palsim vio gets cores / jobs OpenCV threads (at least one).
  const int threads = std::max(1, cores / jobs);
  ProgressBar bar("experiment", "runs");
  const auto t0 = std::chrono::steady_clock::now();
  std::map<pid_t, std::vector<RunId>> running;
  std::size_t next = 0, done = 0;
  std::vector<std::string> errors;
  fs::create_directories(dir / "logs");
  // Each run leads its own process group; a signal to the experiment stops them all (see above).
  g_interrupted = 0;
  struct sigaction sa = {}, old_int = {}, old_term = {};
  sa.sa_handler = onExperimentSignal;
  sigemptyset(&sa.sa_mask);
  ::sigaction(SIGINT, &sa, &old_int);
  ::sigaction(SIGTERM, &sa, &old_term);
  sigset_t block;
  sigemptyset(&block);
  sigaddset(&block, SIGINT);
  sigaddset(&block, SIGTERM);
  auto slot = [](pid_t pid, pid_t value) {
    for (int i = 0; i < kMaxRunning; ++i)
      if (g_running[i] == pid) {
        g_running[i] = value;
        return;
      }
  };
  while ((next < jobs_todo.size() && !g_interrupted) || !running.empty()) {
    while (!g_interrupted && next < jobs_todo.size() && int(running.size()) < jobs && int(running.size()) < kMaxRunning) {
      const std::vector<RunId>& job = jobs_todo[next++];
      std::string log_name = job.front().id();
      if (job.size() > 1) log_name = job.front().seq() + "_" + std::to_string(job.size()) + "runs_from_" + job.front().band.label;
      std::replace(log_name.begin(), log_name.end(), '/', '_');
      std::vector<std::string> argv = runCommand(job);
      argv.insert(argv.end(), {"--threads", std::to_string(threads)});
      // Signals wait until the new job is in the table, so the handler cannot miss it.
      sigset_t old;
      ::sigprocmask(SIG_BLOCK, &block, &old);
      const pid_t pid = spawn(argv, (dir / "logs" / (log_name + ".log")).string(), true);
      running[pid] = job;
      slot(0, pid);
      ::sigprocmask(SIG_SETMASK, &old, nullptr);
    }
    int status = 0;
    const pid_t pid = ::wait(&status);
    if (pid < 0) {
      if (errno == EINTR) continue;
      break;
    }
    const auto it = running.find(pid);
    if (it == running.end()) continue;
    slot(pid, 0);
    const std::vector<RunId> job = it->second;
    running.erase(it);
    if (g_interrupted) continue;
    for (const RunId& r : job)
      if (!WIFEXITED(status) || WEXITSTATUS(status) != 0 || !finished(dir, r)) errors.push_back(r.id());
    done += job.size();
    if (!o.quiet)
      bar.update(std::int64_t(done), std::int64_t(todo.size()),
                 std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  ::sigaction(SIGINT, &old_int, nullptr);
  ::sigaction(SIGTERM, &old_term, nullptr);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (g_interrupted) {
    if (!o.quiet) std::printf("\n");
    throw InputError("interrupted by signal " + std::to_string(int(g_interrupted)) + " after " +
                     std::to_string(done) + " of " + std::to_string(todo.size()) + " runs (" +
                     std::to_string(int(wall_s)) + " s); the runs in flight were stopped and left no run folder; " +
                     "--resume continues");
  }
  std::printf("%zu runs in %.1f s, %zu jobs on %d at a time\n", done, wall_s, jobs_todo.size(), jobs);
  collect(dir, externals, o.quiet);
  if (!errors.empty()) {
    std::string list;
    for (const std::string& e : errors) list += (list.empty() ? "" : ", ") + e;
    throw InputError(std::to_string(errors.size()) + " run(s) did not finish: " + list + " (logs in " +
                     (dir / "logs").string() + ")");
  }
}

}  // namespace

void addExperimentCommand(CLI::App& app) {
  CLI::App* e = app.add_subcommand("experiment", "The paper's experiments on synthetic data (FoV sweep, Table II)");
  e->require_subcommand(1);
  auto common = [](CLI::App* s, ExperimentCliOptions* o) {
    s->add_option("--config,-c", o->config, "exp.yaml: profiles, seeds, bands, calibration, duration_s, camera, blur, vio, sequences_dir");
    s->add_option("--out,-o", o->out, "Experiment folder")->required();
    s->add_flag("--resume", o->resume, "Continue an experiment in --out: finished runs are not redone");
    s->add_option("--jobs,-j", o->jobs, "Jobs at a time (default: the number of cores)");
    s->add_option("--bands-per-job", o->bands_per_job,
                  "Runs of one sequence in one process, which decodes its images once for all of them (default 0: "
                  "all its bands; 1: one process per run). The results are the same bit for bit")
        ->check(CLI::NonNegativeNumber);
    s->add_option("--jobs-file", o->jobs_file, "Write one command line per unfinished run and stop (GNU parallel, Slurm)");
    s->add_flag("--collect", o->collect_only, "Build the tables, plots and report.html from the finished run folders");
    s->add_option("--external", o->externals, "NAME=DIR[@camera]: another estimator's TUM files DIR/<profile>_s<seed>.tum, scored alike");
    s->add_flag("--quiet,-q", o->quiet, "No progress bar, no table on the terminal");
  };
  for (const char* kind : {"fov-sweep", "table2"}) {
    auto o = std::make_shared<ExperimentCliOptions>();
    o->kind = kind;
    CLI::App* s = e->add_subcommand(kind, std::string(kind) == "fov-sweep"
                                              ? "The band ablation (Table III): bands x profiles x seeds"
                                              : "Ten PALVIO-like sequences, full band vs 40-90 (Table II)");
    common(s, o.get());
    s->callback([o] { runExperiment(*o); });
  }
  struct RunCli {
    std::string dir;
    std::vector<std::string> ids;
    int threads = -1;
  };
  auto run = std::make_shared<RunCli>();
  CLI::App* r = e->add_subcommand("run", "Runs of one sequence of an experiment folder, in one process (what --jobs-file lists)");
  r->add_option("DIR", run->dir, "Experiment folder")->required();
  r->add_option("RUN_ID", run->ids, "<profile>_s<seed>/<band>, one or more of the same sequence")->required();
  r->add_option("--threads", run->threads, "OpenCV threads of palsim vio (default: all cores)");
  r->callback([run] { runOne(run->dir, run->ids, run->threads); });
}

}  // namespace palsim::cli
