// Trajectory specs (trajectories/trajectory_spec.h): every shipped profile parses, builds and keeps
// its limits; the resolved YAML round-trips; the three types build; errors name file, line and key.
#include "trajectories/trajectory_spec.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <vector>

namespace palsim::trajectories {
namespace {

namespace fs = std::filesystem;

const fs::path kSpecDir = fs::path(PALSIM_SOURCE_DIR) / "trajectories" / "specs";

// A fresh directory under the system temp dir, removed at the end of the test.
class TempDir {
 public:
  TempDir() {
    std::string pattern = (fs::temp_directory_path() / "palsim_spec_test_XXXXXX").string();
    if (mkdtemp(pattern.data()) == nullptr) throw std::runtime_error("mkdtemp failed");
    path_ = pattern;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const fs::path& path() const { return path_; }
  fs::path write(const std::string& name, const std::string& text) const {
    const fs::path p = path_ / name;
    std::ofstream(p) << text;
    return p;
  }

 private:
  fs::path path_;
};

std::string errorOf(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const TrajectoryError& e) {
    return e.what();
  }
  return "(no error)";
}

std::string emit(const YAML::Node& node) {
  YAML::Emitter out;
  out << node;
  return out.c_str();
}

TEST(TrajectorySpec, EveryShippedProfileParsesBuildsAndKeepsItsLimits) {
  std::set<std::uint64_t> seeds;
  double yaw_low = 1e9, yaw_high = 0, speed_low = 1e9, speed_high = 0;
  for (int id = 1; id <= 10; ++id) {
    char name[32];
    std::snprintf(name, sizeof name, "palvio_id%02d.yaml", id);
    const fs::path path = kSpecDir / name;
    ASSERT_TRUE(fs::exists(path)) << path;
    // The one-line comment saying what it is.
    std::ifstream in(path);
    std::string first_line;
    std::getline(in, first_line);
    EXPECT_EQ(first_line.rfind("# ID", 0), 0u) << path << ": " << first_line;

    const TrajectorySpec spec = loadTrajectorySpec(path.string());
    ASSERT_EQ(specTypeName(spec), "palvio_motion") << path;
    const auto& o = std::get<PalvioMotionOptions>(spec.kind);
    seeds.insert(o.seed);
    yaw_low = std::min(yaw_low, o.yaw_rate_peak_radps);
    yaw_high = std::max(yaw_high, o.yaw_rate_peak_radps);
    speed_low = std::min(speed_low, o.max_speed_mps);
    speed_high = std::max(speed_high, o.max_speed_mps);

    const Trajectory trajectory = buildTrajectory(spec);
    // 1 ms steps, 5x denser than the generator's own check (motion_generator_test checks the
    // generator independently of measureMotion).
    const MotionExtremes m = measureMotion(trajectory, 1'000'000);
    EXPECT_GE(trajectory.endNs(), static_cast<std::int64_t>(std::llround(o.duration_s * 1e9))) << name;
    EXPECT_GE(m.p_min_m.x(), o.x_min_m + o.wall_margin_m - 1e-12) << name;
    EXPECT_LE(m.p_max_m.x(), o.x_max_m - o.wall_margin_m + 1e-12) << name;
    EXPECT_GE(m.p_min_m.y(), o.y_min_m + o.wall_margin_m - 1e-12) << name;
    EXPECT_LE(m.p_max_m.y(), o.y_max_m - o.wall_margin_m + 1e-12) << name;
    EXPECT_GE(m.p_min_m.z(), o.z_min_m - 1e-12) << name;
    EXPECT_LE(m.p_max_m.z(), o.z_max_m + 1e-12) << name;
    EXPECT_LE(m.speed_max_mps, o.max_speed_mps * (1 + 1e-12)) << name;
    // Holds exactly unless the pursuit touched the region's edge (motion_generator.h); the shipped
    // profiles do not, so this guards them.
    EXPECT_LE(m.accel_max_mps2, o.max_accel_mps2 * (1 + 1e-12)) << name;
    EXPECT_LE(m.tilt_max_deg, o.max_tilt_deg) << name;
    EXPECT_LE(m.yaw_rate_max_radps, o.yaw_rate_peak_radps) << name;
    EXPECT_GE(m.yaw_rate_max_radps, 0.97 * o.yaw_rate_peak_radps) << name;
    std::printf(
        "[ %s ] %.0f s: x [%.2f, %.2f] y [%.2f, %.2f] z [%.2f, %.2f] m, speed %.2f/%.2f m/s, accel %.2f "
        "m/s^2, tilt %.2f/%.0f deg, |omega_z| %.3f/%.2f rad/s, |omega| %.2f rad/s\n",
        name, o.duration_s, m.p_min_m.x(), m.p_max_m.x(), m.p_min_m.y(), m.p_max_m.y(), m.p_min_m.z(),
        m.p_max_m.z(), m.speed_max_mps, o.max_speed_mps, m.accel_max_mps2, m.tilt_max_deg, o.max_tilt_deg,
        m.yaw_rate_max_radps, o.yaw_rate_peak_radps, m.omega_max_radps);
  }
  // The spread of PALVIO ID01..ID10.
  EXPECT_EQ(seeds.size(), 10u);
  EXPECT_LE(yaw_low, 0.6);
  EXPECT_GE(yaw_high, 2.3);
  EXPECT_LE(speed_low, 0.5);
  EXPECT_GE(speed_high, 1.5);
}

TEST(TrajectorySpec, ResolvedYamlHasEveryKeyAndRoundTrips) {
  const TrajectorySpec spec = loadTrajectorySpec((kSpecDir / "palvio_id03.yaml").string());
  const YAML::Node resolved = specToYaml(spec);
  for (const char* key : {"type", "duration_s", "seed", "start_time_s", "x_min_m", "x_max_m", "y_min_m", "y_max_m",
                          "wall_margin_m", "z_min_m", "z_max_m", "max_speed_mps", "max_accel_mps2",
                          "yaw_rate_peak_radps", "max_tilt_deg", "knot_spacing_s", "start_still_s"}) {
    EXPECT_TRUE(resolved[key]) << key;
  }
  EXPECT_EQ(resolved.size(), 17u);
  EXPECT_EQ(resolved["knot_spacing_s"].Scalar(), "0.05");  // shortest form, not 0.050000000000000003
  const TrajectorySpec again = parseTrajectorySpec(YAML::Load(emit(resolved)), "again", "/");
  const auto& a = std::get<PalvioMotionOptions>(spec.kind);
  const auto& b = std::get<PalvioMotionOptions>(again.kind);
  EXPECT_EQ(a.seed, b.seed);
  EXPECT_EQ(a.duration_s, b.duration_s);
  EXPECT_EQ(a.yaw_rate_peak_radps, b.yaw_rate_peak_radps);
  EXPECT_EQ(a.x_min_m, b.x_min_m);
  EXPECT_EQ(emit(specToYaml(again)), emit(resolved));

  // Waypoints: times, positions and quaternions survive exactly.
  const TrajectorySpec w = parseTrajectorySpec(YAML::Load(R"(
type: waypoints
waypoints:
  - {t_s: 0.1, p: [0, 0, 1.2]}
  - {t_s: 1.123456789, p: [1.0, 0.3, 1.25], q_xyzw: [0, 0, 0.3826834323650898, 0.9238795325112867]}
fit: {jerk_weight: 0.01}
)"),
                                               "inline", "/");
  const TrajectorySpec w2 = parseTrajectorySpec(YAML::Load(emit(specToYaml(w))), "again", "/");
  const auto& wa = std::get<WaypointsSpec>(w.kind);
  const auto& wb = std::get<WaypointsSpec>(w2.kind);
  ASSERT_EQ(wb.waypoints.size(), 2u);
  EXPECT_EQ(wb.waypoints[1].t_ns, 1'123'456'789);
  EXPECT_EQ(wa.waypoints[1].p_world_body, wb.waypoints[1].p_world_body);
  EXPECT_EQ(wa.waypoints[1].q_world_body.coeffs(), wb.waypoints[1].q_world_body.coeffs());
  EXPECT_EQ(wa.waypoints[0].q_world_body.coeffs(), Eigen::Quaterniond::Identity().coeffs());
  EXPECT_EQ(wb.fit.jerk_weight, 0.01);
  EXPECT_EQ(wb.fit.knot_spacing_s, FitOptions{}.knot_spacing_s);
}

TEST(TrajectorySpec, WaypointsAndFileTypesBuild) {
  const TrajectorySpec w = parseTrajectorySpec(YAML::Load(R"(
type: waypoints
waypoints:
  - {t_s: 0.0, p: [0, 0, 1.2]}
  - {t_s: 1.5, p: [1.0, 0.5, 1.3], q_xyzw: [0, 0, 0.3826834323650898, 0.9238795325112867]}
  - {t_s: 3.0, p: [0.0, 1.5, 1.2]}
)"),
                                               "inline", "/");
  const Trajectory tw = buildTrajectory(w);
  EXPECT_EQ(tw.startNs(), 0);
  EXPECT_GE(tw.endNs(), 3'000'000'000);
  // fit_test: sparse waypoints are met to 1e-6 with the default weights.
  EXPECT_LT((tw.timedPose(1'500'000'000).p_world_body - Eigen::Vector3d(1.0, 0.5, 1.3)).norm(), 1e-6);

  // A TUM file of a smooth motion at 100 Hz with absolute stamps, written with 9 decimals.
  TempDir dir;
  std::string tum = "# t tx ty tz qx qy qz qw\n";
  const std::int64_t t0 = 1'403'636'579'763'555'527;
  auto truth = [](double s) {
    TimedPose p;
    p.p_world_body = Eigen::Vector3d(std::sin(0.8 * s), std::cos(0.6 * s), 1.5 + 0.2 * std::sin(1.1 * s));
    p.q_world_body = so3::expMap(Eigen::Vector3d(0.2 * std::sin(0.9 * s), 0.1, 0.7 * s));
    return p;
  };
  for (int i = 0; i <= 1000; ++i) {  // 10 s
    const std::int64_t t = t0 + i * 10'000'000LL;
    const TimedPose p = truth(i * 0.01);
    char line[256];
    std::snprintf(line, sizeof line, "%lld.%09lld %.9f %.9f %.9f %.9f %.9f %.9f %.9f\n",
                  static_cast<long long>(t / 1'000'000'000), static_cast<long long>(t % 1'000'000'000),
                  p.p_world_body.x(), p.p_world_body.y(), p.p_world_body.z(), p.q_world_body.x(),
                  p.q_world_body.y(), p.q_world_body.z(), p.q_world_body.w());
    tum += line;
  }
  dir.write("gt.tum", tum);
  const fs::path spec_path =
      dir.write("spec.yaml", "type: file\npath: gt.tum\nstart_s: 2.0\nduration_s: 5.0\n");
  const TrajectorySpec f = loadTrajectorySpec(spec_path.string());
  EXPECT_EQ(std::get<FileTrajectorySpec>(f.kind).path, (dir.path() / "gt.tum").lexically_normal().string());
  const Trajectory tf = buildTrajectory(f);
  // The file's own time base, cut to [2 s, 7 s] after its first pose (a multiple of the 0.05 s
  // knot spacing: the range is exactly that).
  EXPECT_EQ(tf.startNs(), t0 + 2'000'000'000);
  EXPECT_EQ(tf.endNs(), t0 + 7'000'000'000);
  // 9 decimals round to 5e-10; the default fit reproduces smooth motion to ~1e-9 away from the ends
  // (fit_test) and to ~1e-6 m near them: 1e-5 m / rad is the claim at the stamps.
  for (std::int64_t t = tf.startNs(); t <= tf.endNs(); t += 10'000'000) {
    const TimedPose expected = truth(static_cast<double>(t - t0) * 1e-9);
    const TimedPose got = tf.timedPose(t);
    EXPECT_LT((got.p_world_body - expected.p_world_body).norm(), 1e-5) << t;
    EXPECT_LT(so3::angleBetween(got.q_world_body, expected.q_world_body), 1e-5) << t;
  }
  // The resolved YAML names the absolute path and the range; a duration override replaces it.
  const YAML::Node resolved = specToYaml(f);
  EXPECT_EQ(resolved["path"].Scalar(), (dir.path() / "gt.tum").lexically_normal().string());
  EXPECT_EQ(resolved["duration_s"].Scalar(), "5");
  EXPECT_TRUE(resolved["fit"]["jerk_weight"]);
  TrajectorySpec shorter = f;
  applyOverrides(&shorter, 1.0, 99);
  EXPECT_EQ(buildTrajectory(shorter).endNs(), t0 + 3'000'000'000);
  // Too little left of the file: named.
  TrajectorySpec late = f;
  std::get<FileTrajectorySpec>(late.kind).start_s = 20.0;
  const std::string msg = errorOf([&] { buildTrajectory(late); });
  EXPECT_NE(msg.find("gt.tum: only 0 of its 1001 poses"), std::string::npos) << msg;
}

TEST(TrajectorySpec, OverridesChangeDurationAndSeed) {
  TrajectorySpec spec = loadTrajectorySpec((kSpecDir / "palvio_id01.yaml").string());
  applyOverrides(&spec, 5.0, 77);
  const auto& o = std::get<PalvioMotionOptions>(spec.kind);
  EXPECT_EQ(o.duration_s, 5.0);
  EXPECT_EQ(o.seed, 77u);
  applyOverrides(&spec, std::nullopt, std::nullopt);
  EXPECT_EQ(o.duration_s, 5.0);
  EXPECT_EQ(buildTrajectory(spec).endNs(), 1'000'000'000 + 5'000'000'000);  // start_time_s 1 + 5 s
  // Invalid after overriding: named, the spec unchanged.
  std::string msg = errorOf([&] { applyOverrides(&spec, -1.0, std::nullopt); });
  EXPECT_NE(msg.find("duration_s"), std::string::npos) << msg;
  EXPECT_EQ(o.duration_s, 5.0);
  TrajectorySpec w = parseTrajectorySpec(
      YAML::Load("{type: waypoints, waypoints: [{t_s: 0, p: [0,0,1]}, {t_s: 1, p: [1,0,1]}]}"),
      "config.yaml: trajectory", "/");
  EXPECT_NO_THROW(applyOverrides(&w, std::nullopt, 5));  // nothing random: the seed does not apply
  msg = errorOf([&] { applyOverrides(&w, 3.0, std::nullopt); });
  EXPECT_EQ(msg.rfind("config.yaml: trajectory: ", 0), 0u) << msg;
  EXPECT_NE(msg.find("duration"), std::string::npos) << msg;
}

TEST(TrajectorySpec, ErrorsNameFileLineAndKey) {
  TempDir dir;
  auto load = [&](const std::string& text) {
    const fs::path p = dir.write("bad.yaml", text);
    return errorOf([&] { loadTrajectorySpec(p.string()); });
  };
  const std::string file = (dir.path() / "bad.yaml").string();
  auto expectHas = [](const std::string& msg, const std::vector<std::string>& parts) {
    for (const std::string& part : parts) {
      EXPECT_NE(msg.find(part), std::string::npos) << "'" << part << "' in: " << msg;
    }
  };
  // Unknown key: file, line, key and the allowed keys.
  expectHas(load("type: palvio_motion\nduration_s: 10\nduraton_s: 5\n"),
            {file + ": line 3: ", "unknown key 'duraton_s' for type palvio_motion",
             "allowed: type, duration_s, seed, start_time_s, x_min_m", "yaw_rate_peak_radps"});
  // Wrong type.
  expectHas(load("type: palvio_motion\nduration_s: abc\n"),
            {file + ": line 2: duration_s: expected a number, got 'abc'"});
  expectHas(load("type: palvio_motion\nduration_s: [1, 2]\n"),
            {"line 2: duration_s: expected a number, got a list"});
  expectHas(load("type: palvio_motion\nseed: -1\n"), {"line 2: seed: expected a non-negative integer"});
  expectHas(load("type: palvio_motion\nseed: 0x1F\n"), {"(no error)"});
  // Out of range: the key and its line.
  expectHas(load("type: palvio_motion\nseed: 4\nduration_s: -5\n"),
            {file + ": line 3: duration_s must be in [1, 3600] s, got -5"});
  expectHas(load("type: palvio_motion\nwall_margin_m: 0.2\n"),
            {"line 2: wall_margin_m must be in [0.5, 1000] m"});
  // Type problems.
  expectHas(load("duration_s: 5\n"),
            {file + ": line 1: type: missing (expected one of palvio_motion, waypoints, file)"});
  expectHas(load("type: spiral\n"), {"line 1: type: unknown type 'spiral'"});
  expectHas(load("- 1\n- 2\n"), {file + ": line 1: expected a map of keys, got a list"});
  expectHas(load("type: palvio_motion\nduration_s: [1\n"), {file + ": line ", "invalid YAML"});
  // Waypoints and fit.
  expectHas(load("type: waypoints\nwaypoints:\n  - {t_s: 0, p: [0, 0, 1]}\n  - {t_s: 0, p: [1, 0, 1]}\n"),
            {"line 4: waypoints[1].t_s: 0 s is not after waypoints[0].t_s = 0 s"});
  expectHas(load("type: waypoints\nwaypoints:\n  - {t_s: 0, p: [0, 0, 1]}\n  - {t_s: 1, p: [1, 0]}\n"),
            {"line 4: waypoints[1].p: expected a list of 3 numbers"});
  expectHas(load("type: waypoints\nwaypoints:\n  - {t_s: 0, p: [0, 0, 1], q_xyzw: [0, 0, 0, 2]}\n  - {t_s: "
                 "1, p: [1, 0, 1]}\n"),
            {"line 3: waypoints[0].q_xyzw: expected a unit quaternion"});
  expectHas(load("type: waypoints\nwaypoints:\n  - {t_s: 0, p: [0, 0, 1]}\n"),
            {"waypoints: needs at least 2 waypoints, got 1"});
  expectHas(load("type: waypoints\nwaypoints: [{t_s: 0, p: [0,0,1]}, {t_s: 1, p: [1,0,1]}]\nfit:\n  "
                 "knot_spacing: 0.1\n"),
            {"line 4: unknown key 'fit.knot_spacing' in fit (allowed: knot_spacing_s"});
  expectHas(load("type: waypoints\nwaypoints: [{t_s: 0, p: [0,0,1]}, {t_s: 1, p: [1,0,1]}]\nfit:\n  "
                 "jerk_weight: -2\n"),
            {"line 4: fit.jerk_weight must be finite and >= 0, got -2"});
  // Missing files: the spec itself, and the trajectory file it names (resolved against its folder).
  expectHas(errorOf([&] { loadTrajectorySpec((dir.path() / "nope.yaml").string()); }),
            {(dir.path() / "nope.yaml").string(), "cannot read"});
  expectHas(load("type: file\npath: missing/gt.csv\n"),
            {file + ": line 2: path: no such file or directory '" + (dir.path() / "missing/gt.csv").string() +
             "'"});
  expectHas(load("type: file\n"), {"path: missing"});
  // In a config file, `where` is what the caller says.
  const std::string msg = errorOf([] {
    parseTrajectorySpec(YAML::Load("type: palvio_motion\nmax_speed_mps: fast\n"), "config.yaml: trajectory",
                        "/");
  });
  EXPECT_EQ(msg.rfind("config.yaml: trajectory: line 2: max_speed_mps: expected a number, got 'fast'", 0), 0u)
      << msg;
}

}  // namespace
}  // namespace palsim::trajectories
