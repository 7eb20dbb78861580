// End-to-end tests of `palsim generate` through the real binary: a run killed with SIGKILL and
// resumed equals a clean run byte for byte, its ground truth scores ATE 0 in `palsim eval`,
// --imu-only and --trajectory replay, and bad input exits non-zero with a clear message.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>

#include "tests/cli/cli_run.h"
#include "tests/test_files.h"

namespace {

namespace fs = std::filesystem;
using palsim::testing::lastLine;
using palsim::testing::runPalsim;

using palsim::testing::snapshot;

fs::path tempDir(const std::string& name) { return palsim::testing::freshTempDir("palsim_gencli", name); }

// 3 s at 10 Hz, 1 spp, small textures: 30 frames, a few seconds of rendering.
const char* kConfig = R"(name: cli_sequence
seed: 5
scene: {room_texture_size: 256}
trajectory: {type: palvio_motion, duration_s: 3.0, seed: 9}
camera: {rate_hz: 10, spp: 1}
)";

std::size_t countPngs(const fs::path& d) {
  std::size_t n = 0;
  if (fs::exists(d))
    for (const auto& e : fs::directory_iterator(d)) n += e.path().extension() == ".png";
  return n;
}

}  // namespace

TEST(GenerateCli, HelpNamesTheOptions) {
  const auto r = runPalsim("generate --help");
  EXPECT_EQ(r.exit_code, 0);
  for (const char* o : {"--out", "--frames", "--resume", "--merge", "--trajectory", "--duration", "--seed", "--imu-only"})
    EXPECT_NE(r.out.find(o), std::string::npos) << o;
}

TEST(GenerateCli, KilledRunResumesToTheCleanResultAndScoresAteZero) {
  const fs::path root = tempDir("kill");
  std::ofstream(root / "seq.yaml") << kConfig;
  const std::string cfg = (root / "seq.yaml").string();
  const auto clean = runPalsim("generate " + cfg + " --out " + (root / "clean").string() + " --quiet");
  ASSERT_EQ(clean.exit_code, 0) << clean.out;
  EXPECT_NE(clean.out.find("complete:"), std::string::npos) << clean.out;

  // Start a second run in the background and SIGKILL it once a few frames are on disk.
  const fs::path killed = root / "killed";
  const std::string cmd = "exec " + palsim::testing::palsimBinary() + " generate " + cfg + " --out " + killed.string() +
                          " --quiet > " + (root / "log.txt").string() + " 2>&1 & echo $! > " + (root / "pid").string();
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  long pid = 0;
  for (int i = 0; i < 100 && pid == 0; ++i) {
    std::ifstream(root / "pid") >> pid;
    if (pid == 0) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_GT(pid, 0);
  const auto t0 = std::chrono::steady_clock::now();
  while (countPngs(killed / "mav0/cam0/data") < 4 && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60))
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_EQ(::kill(pid_t(pid), SIGKILL), 0);
  for (int i = 0; i < 200 && ::kill(pid_t(pid), 0) == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  const std::size_t before = countPngs(killed / "mav0/cam0/data");
  std::printf("killed after %zu of 30 frames\n", before);
  EXPECT_FALSE(fs::exists(killed / "manifest.yaml"));

  const auto again = runPalsim("generate " + cfg + " --out " + killed.string() + " --quiet");
  EXPECT_NE(again.exit_code, 0);
  EXPECT_NE(again.out.find("--resume"), std::string::npos) << again.out;
  const auto resumed = runPalsim("generate " + cfg + " --out " + killed.string() + " --resume --quiet");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.out;
  EXPECT_TRUE(snapshot(killed) == snapshot(root / "clean"));

  const auto eval = runPalsim("eval " + killed.string() + " " + (killed / "groundtruth.tum").string());
  ASSERT_EQ(eval.exit_code, 0) << eval.out;
  EXPECT_EQ(lastLine(eval.out), "ATE_m=0 RPEt_pct=0 RPEr_deg_per_m=0");
  fs::remove_all(root);
}

TEST(GenerateCli, ImuOnlyAndTrajectoryReplay) {
  const fs::path root = tempDir("imu");
  std::ofstream(root / "seq.yaml") << kConfig;
  const auto r = runPalsim("generate " + (root / "seq.yaml").string() + " --out " + (root / "a").string() +
                           " --imu-only --duration 120");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("24001 IMU samples"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(root / "a/mav0/cam0"));
  // Replay the generated ground truth as a trajectory file: the fit reproduces it closely.
  const auto b = runPalsim("generate " + (root / "seq.yaml").string() + " --out " + (root / "b").string() +
                           " --imu-only --trajectory " + (root / "a/groundtruth.tum").string());
  ASSERT_EQ(b.exit_code, 0) << b.out;
  const auto e = runPalsim("eval " + (root / "a").string() + " " + (root / "b/groundtruth.tum").string() + " --align none");
  ASSERT_EQ(e.exit_code, 0) << e.out;
  double ate = 1;
  std::sscanf(lastLine(e.out).c_str(), "ATE_m=%lf", &ate);
  // A spline refit of a spline sampled at 200 Hz with 50 ms knots: sub-millimetre.
  EXPECT_LT(ate, 1e-3) << e.out;
  fs::remove_all(root);
}

TEST(GenerateCli, ReplaysTheEurocViconGroundTruthWhenPresent) {
  const std::string gt = PALSIM_TESTDATA_DIR "/trajectories/euroc_V2_01_easy_groundtruth.csv";
  if (!fs::exists(gt)) GTEST_SKIP() << gt << " not present";
  const fs::path root = tempDir("euroc");
  std::ofstream(root / "seq.yaml") << kConfig;
  const auto r = runPalsim("generate " + (root / "seq.yaml").string() + " --out " + (root / "s").string() +
                           " --imu-only --trajectory " + gt);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto e = runPalsim("eval " + gt + " " + (root / "s/groundtruth.tum").string() + " --align none");
  ASSERT_EQ(e.exit_code, 0) << e.out;
  double ate = 1;
  std::sscanf(lastLine(e.out).c_str(), "ATE_m=%lf", &ate);
  std::printf("EuRoC V2_01 replay: ATE of the fitted spline vs the Vicon poses %.4g m\n", ate);
  // Vicon noise is about a millimetre; the smoothing spline stays within a few of it.
  EXPECT_LT(ate, 5e-3) << e.out;
  fs::remove_all(root);
}

TEST(GenerateCli, BadInputExitsNonZeroWithTheFileAndKey) {
  const fs::path root = tempDir("bad");
  std::ofstream(root / "seq.yaml") << std::string(kConfig) << "imu: {rate_hz: fast}\n";
  const auto r = runPalsim("generate " + (root / "seq.yaml").string() + " --out " + (root / "o").string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("seq.yaml:6: imu.rate_hz: expected a finite number, got 'fast'"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(root / "o"));
  std::ofstream(root / "good.yaml") << kConfig;
  const auto f = runPalsim("generate " + (root / "good.yaml").string() + " --out " + (root / "o").string() + " --frames 3-4");
  EXPECT_EQ(f.exit_code, 1);
  EXPECT_NE(f.out.find("--frames"), std::string::npos) << f.out;
  fs::remove_all(root);
}
