// `palsim vio track` end to end through the real binary, on a short rendered half-resolution PAL
// sequence with range maps: the scored summary line, the track file and its re-scoring, overlays,
// the band option and bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>

#include "tests/cli/cli_run.h"
#include "tests/test_files.h"

namespace fs = std::filesystem;
using palsim::testing::lastLine;
using palsim::testing::runPalsim;

namespace {

// 2 s of handheld motion, 20 Hz, 1 spp, the paper's PAL at 640x480, range maps on.
const char* kConfig = R"(name: vio_cli_test
seed: 11
scene: {room_texture_size: 512}
calibration: PALSIM_SOURCE/config/calib/pal_640x480_camodocal.yaml
trajectory: {type: palvio_motion, duration_s: 2.0, seed: 5}
camera: {rate_hz: 20, spp: 1}
)";

fs::path sequenceDir() {
  return palsim::testing::cachedSequence("vio_cli_test_v1", [](const fs::path& out) {
    const fs::path cfg = out.string() + ".yaml";
    std::string text = kConfig;
    text.replace(text.find("PALSIM_SOURCE"), 13, PALSIM_SOURCE_DIR);
    std::ofstream(cfg) << text;
    const auto r = runPalsim("generate " + cfg.string() + " --out " + out.string() + " -q");
    fs::remove(cfg);
    ASSERT_EQ(r.exit_code, 0) << r.out;
  });
}

// "k=v k=v ..." -> map.
std::map<std::string, double> parseLine(const std::string& line) {
  std::map<std::string, double> m;
  std::istringstream in(line);
  std::string kv;
  while (in >> kv) {
    const auto eq = kv.find('=');
    if (eq != std::string::npos) m[kv.substr(0, eq)] = std::stod(kv.substr(eq + 1));
  }
  return m;
}

TEST(VioTrackCli, ScoresEveryTrackAndRescoresItsOwnFile) {
  const fs::path seq = sequenceDir();
  const fs::path dir = palsim::testing::freshTempDir("palsim_viocli", "score");
  const auto r = runPalsim("vio track " + seq.string() + " -q --out " + (dir / "tracks.csv").string() +
                           " --overlay " + (dir / "overlay").string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto m = parseLine(lastLine(r.out));
  for (const char* k : {"track_err_px_median", "track_err_px_p95", "outliers_kept_pct", "ransac_recall_pct",
                        "tracks_per_frame", "neg_plane_pct", "frontend_ms"})
    EXPECT_TRUE(m.count(k)) << k << " missing in: " << lastLine(r.out);
  // The front end on a clean rendered sequence: sub-pixel tracks, a full band, the negative plane
  // holding its share. These are loose sanity bounds; the targets are measured on the 60 s default.
  EXPECT_LT(m.at("track_err_px_median"), 0.5) << r.out;
  EXPECT_GT(m.at("tracks_per_frame"), 100) << r.out;
  EXPECT_GT(m.at("neg_plane_pct"), 20) << r.out;
  EXPECT_TRUE(fs::exists(dir / "overlay")) << r.out;
  std::size_t pngs = 0;
  for (const auto& e : fs::directory_iterator(dir / "overlay")) pngs += e.path().extension() == ".png";
  EXPECT_EQ(pngs, 40u);

  // Scoring the written file (anyone's front end would write the same format) gives the same scores.
  const auto s = runPalsim("vio track " + seq.string() + " -q --score " + (dir / "tracks.csv").string());
  ASSERT_EQ(s.exit_code, 0) << s.out;
  auto ms = parseLine(lastLine(s.out));
  for (const char* k : {"track_err_px_median", "track_err_px_p95", "outliers_kept_pct", "tracks_per_frame",
                        "neg_plane_pct"})
    EXPECT_NEAR(ms.at(k), m.at(k), 0.0015) << k;  // the file holds pixels to 1e-4 px; the line prints 3 decimals
  fs::remove_all(dir);
}

TEST(VioTrackCli, BandOptionAndBadInput) {
  const fs::path seq = sequenceDir();
  const fs::path dir = palsim::testing::freshTempDir("palsim_viocli", "band");
  const auto r = runPalsim("vio track " + seq.string() + " -q --band 40:90 --out " + (dir / "t.csv").string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NEAR(parseLine(lastLine(r.out)).at("neg_plane_pct"), 0, 1e-9) << r.out;  // 90 deg is the image plane

  auto bad = runPalsim("vio track " + seq.string() + " --band 40-90");
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.out.find("--band '40-90': expected MIN:MAX"), std::string::npos) << bad.out;
  bad = runPalsim("vio track " + (dir / "nowhere").string());
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.out.find("nowhere"), std::string::npos) << bad.out;
  std::ofstream(dir / "junk.csv") << "#t_ns,track_id,u,v\n1,2,3\n";
  bad = runPalsim("vio track " + seq.string() + " --score " + (dir / "junk.csv").string());
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.out.find("junk.csv: line 2"), std::string::npos) << bad.out;
  fs::remove_all(dir);
}

}  // namespace

namespace {

// `palsim vio SEQ`: 4 s of handheld motion at 20 Hz (initializes after about 1 s), no range maps.
const char* kRunConfig = R"(name: vio_run_cli_test
seed: 12
scene: {room_texture_size: 512}
calibration: PALSIM_SOURCE/config/calib/pal_640x480_camodocal.yaml
trajectory: {type: palvio_motion, duration_s: 4.0, seed: 7}
camera: {rate_hz: 20, spp: 1, write_depth: false}
)";

fs::path runSequenceDir() {
  return palsim::testing::cachedSequence("vio_run_cli_test_v1", [](const fs::path& out) {
    const fs::path cfg = out.string() + ".yaml";
    std::string text = kRunConfig;
    text.replace(text.find("PALSIM_SOURCE"), 13, PALSIM_SOURCE_DIR);
    std::ofstream(cfg) << text;
    const auto r = runPalsim("generate " + cfg.string() + " --out " + out.string() + " -q");
    fs::remove(cfg);
    ASSERT_EQ(r.exit_code, 0) << r.out;
  });
}

std::size_t dataLines(const fs::path& p) {
  std::ifstream in(p);
  std::string line;
  std::size_t n = 0;
  while (std::getline(in, line)) n += !line.empty() && line[0] != '#';
  return n;
}

// The shipped config/vio/vio.yaml is exactly what the defaults print (so it documents them), and
// reading it back changes nothing.
TEST(VioRunCli, ShippedConfigIsTheDefaults) {
  const auto r = runPalsim("vio --print-config");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  std::ifstream in(std::string(PALSIM_SOURCE_DIR) + "/config/vio/vio.yaml");
  std::stringstream ss;
  ss << in.rdbuf();
  EXPECT_EQ(r.out, ss.str());
  const auto back = runPalsim("vio --print-config --config " + std::string(PALSIM_SOURCE_DIR) + "/config/vio/vio.yaml");
  EXPECT_EQ(back.out, r.out);
}

// A run writes the trajectory, the per-frame csv, the init window and the resolved config, prints the
// ground-truth table with the summary line last, and writes the report.
TEST(VioRunCli, RunsScoresAndReports) {
  const fs::path seq = runSequenceDir();
  const fs::path out = palsim::testing::freshTempDir("palsim_vio_run", "run");
  const auto r = runPalsim("vio " + seq.string() + " --out " + (out / "est.tum").string() + " --report " +
                           (out / "report").string() + " -q");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const std::map<std::string, double> m = parseLine(lastLine(r.out));
  ASSERT_TRUE(m.count("ATE_m")) << lastLine(r.out);
  EXPECT_LT(m.at("ATE_m"), 0.05) << r.out;
  EXPECT_EQ(m.at("inits"), 1);
  EXPECT_EQ(m.at("failures"), 0);
  EXPECT_EQ(dataLines(out / "frames.csv"), 80u);  // one row per image
  EXPECT_GT(dataLines(out / "est.tum"), 15u);  // initialized after the 1 s window, well before the end
  EXPECT_EQ(dataLines(out / "init.csv"), 11u);   // the window: 10 keyframes + the newest
  EXPECT_TRUE(fs::exists(out / "vio.yaml"));
  EXPECT_TRUE(fs::exists(out / "report" / "index.html"));
  EXPECT_TRUE(fs::exists(out / "report" / "report.json"));
  // The resolved config it wrote reproduces the run.
  const auto again = runPalsim("vio " + seq.string() + " --config " + (out / "vio.yaml").string() + " --out " +
                               (out / "again" / "est.tum").string() + " -q");
  ASSERT_EQ(again.exit_code, 0) << again.out;
  std::ifstream a(out / "est.tum"), b(out / "again" / "est.tum");
  std::stringstream sa, sb;
  sa << a.rdbuf();
  sb << b.rdbuf();
  EXPECT_EQ(sa.str(), sb.str());
  fs::remove_all(out);
}

// Bad input: a config with an unknown or mistyped key names file, line and key, and nothing is written.
TEST(VioRunCli, BadConfigNamesFileLineAndKeyAndWritesNothing) {
  const fs::path dir = palsim::testing::freshTempDir("palsim_vio_run", "bad");
  std::ofstream(dir / "typo.yaml") << "window:\n  window_size: 10\n  max_iteration: 4\n";
  std::ofstream(dir / "type.yaml") << "window:\n  window_size: ten\n";
  const auto r1 = runPalsim("vio " + runSequenceDir().string() + " --config " + (dir / "typo.yaml").string() +
                            " --out " + (dir / "out" / "est.tum").string());
  EXPECT_NE(r1.exit_code, 0);
  EXPECT_NE(r1.out.find("typo.yaml:3: window.max_iteration: unknown key"), std::string::npos) << r1.out;
  const auto r2 = runPalsim("vio " + runSequenceDir().string() + " --config " + (dir / "type.yaml").string() +
                            " --out " + (dir / "out" / "est.tum").string());
  EXPECT_NE(r2.exit_code, 0);
  EXPECT_NE(r2.out.find("type.yaml:2: window.window_size: expected an integer"), std::string::npos) << r2.out;
  EXPECT_FALSE(fs::exists(dir / "out"));
  const auto r3 = runPalsim("vio " + (dir / "no_such_sequence").string());
  EXPECT_NE(r3.exit_code, 0);
  fs::remove_all(dir);
}

}  // namespace
