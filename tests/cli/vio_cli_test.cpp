// `palsim vio track` end to end through the real binary, on a short rendered half-resolution PAL
// sequence with range maps: the scored summary line, the track file and its re-scoring, overlays,
// the band option and bad input.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <tuple>
#include <vector>
#include <sstream>
#include <string>
#include <utility>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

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

// The sequence of `config` (PALSIM_SOURCE standing for the source tree), made once by `palsim
// generate` and cached as `name` (which must change whenever the config does).
fs::path generatedSequence(const char* name, const char* config) {
  return palsim::testing::cachedSequence(name, [config](const fs::path& out) {
    const fs::path cfg = out.string() + ".yaml";
    std::string text = config;
    text.replace(text.find("PALSIM_SOURCE"), 13, PALSIM_SOURCE_DIR);
    std::ofstream(cfg) << text;
    const auto r = runPalsim("generate " + cfg.string() + " --out " + out.string() + " -q");
    fs::remove(cfg);
    ASSERT_EQ(r.exit_code, 0) << r.out;
  });
}

fs::path sequenceDir() { return generatedSequence("vio_cli_test_v1", kConfig); }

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

// `palsim vio SEQ`: 4 s of handheld motion at 20 Hz (initializes after about 1 s), no range maps; the
// ROS1 bag of it beside the folder (vio_run_cli_test.bag).
const char* kRunConfig = R"(name: vio_run_cli_test
seed: 12
scene: {room_texture_size: 512}
calibration: PALSIM_SOURCE/config/calib/pal_640x480_camodocal.yaml
trajectory: {type: palvio_motion, duration_s: 4.0, seed: 7}
camera: {rate_hz: 20, spp: 1, write_depth: false}
bag: {enabled: true}
)";

fs::path runSequenceDir() { return generatedSequence("vio_run_cli_test_v2", kRunConfig); }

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

std::string fileText(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// frames.csv without its timing columns (ms_*): what two runs of the same estimator share.
std::string framesWithoutTimes(const fs::path& p) {
  std::istringstream in(fileText(p));
  std::string line, out;
  std::vector<bool> keep;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    if (keep.empty())
      for (const std::string& name : f) keep.push_back(name.rfind("ms_", 0) != 0);
    for (std::size_t k = 0; k < f.size() && k < keep.size(); ++k)
      if (keep[k]) out += f[k] + ",";
    out += "\n";
  }
  return out;
}

// Several bands in one pass (each image decoded once): each band's outputs are those of a run of
// that band alone, bit for bit; the band labels name the folders; misuse is an error that writes
// nothing.
TEST(VioRunCli, SeveralBandsInOnePassEqualOneRunPerBand) {
  const fs::path seq = runSequenceDir();
  const fs::path out = palsim::testing::freshTempDir("palsim_vio_run", "bands");
  const auto r = runPalsim("vio " + seq.string() + " --band 40:120 --band 50:90 --band full --out " +
                           (out / "{band}" / "est.tum").string() + " --threads 2 -q");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("== band 50-90 =="), std::string::npos) << r.out;
  for (const std::string band : {"40:120", "50:90", "full"}) {
    const std::string label = band == "full" ? "full" : (band == "40:120" ? "40-120" : "50-90");
    const fs::path alone = out / ("alone_" + label);
    const auto a = runPalsim("vio " + seq.string() + (band == "full" ? "" : " --band " + band) + " --out " +
                             (alone / "est.tum").string() + " -q");
    ASSERT_EQ(a.exit_code, 0) << a.out;
    EXPECT_GT(dataLines(alone / "est.tum"), 15u) << label;
    EXPECT_EQ(fileText(out / label / "est.tum"), fileText(alone / "est.tum")) << label;
    EXPECT_EQ(fileText(out / label / "init.csv"), fileText(alone / "init.csv")) << label;
    EXPECT_EQ(fileText(out / label / "vio.yaml"), fileText(alone / "vio.yaml")) << label;
    EXPECT_EQ(framesWithoutTimes(out / label / "frames.csv"), framesWithoutTimes(alone / "frames.csv")) << label;
  }
  // The bands differ (the mask is the front end's): 50-90 is not 40-120.
  EXPECT_NE(fileText(out / "50-90" / "est.tum"), fileText(out / "40-120" / "est.tum"));

  const auto no_pattern = runPalsim("vio " + seq.string() + " --band 40:120 --band 50:90 --out " +
                                    (out / "x" / "est.tum").string() + " -q");
  EXPECT_NE(no_pattern.exit_code, 0);
  EXPECT_NE(no_pattern.out.find("{band}"), std::string::npos) << no_pattern.out;
  const auto twice = runPalsim("vio " + seq.string() + " --band 40:120 --band 40:120 --out " +
                               (out / "y" / "{band}" / "est.tum").string() + " -q");
  EXPECT_NE(twice.exit_code, 0);
  EXPECT_NE(twice.out.find("given twice"), std::string::npos) << twice.out;
  const auto bad = runPalsim("vio " + seq.string() + " --band 40:120 --band 90:40 --out " +
                             (out / "z" / "{band}" / "est.tum").string() + " -q");
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.out.find("0 <= MIN < MAX <= 180"), std::string::npos) << bad.out;
  for (const char* d : {"x", "y", "z"}) EXPECT_FALSE(fs::exists(out / d)) << d;
  fs::remove_all(out);
}

// The same sequence as a folder and as a ROS1 bag with the generated LF-VIO config, given as it is
// (topics, camera, extrinsics and td from it): the same trajectory, byte for byte, with the IMU
// noise fixed in a vio.yaml for both runs and with the defaults (the folder's noise from its
// sensor.yaml in Kalibr units, the bag's from the config's VINS-convention keys).
TEST(VioRunCli, BagAndFolderGiveTheSameTrajectory) {
  const fs::path seq = runSequenceDir();
  const fs::path bag = seq / "vio_run_cli_test.bag";
  ASSERT_TRUE(fs::exists(bag));
  const fs::path out = palsim::testing::freshTempDir("palsim_vio_run", "bag");
  std::ofstream(out / "noise.yaml") << "imu:\n  noise_from_sequence: false\n  acc_n: 0.002\n  gyr_n: 0.00017\n"
                                       "  acc_w: 0.003\n  gyr_w: 2.0e-5\n";
  const std::string cfg = " --config " + (out / "noise.yaml").string();
  const std::string lfvio = " --calib " + (seq / "calib" / "lfvio_config.yaml").string();
  // The generated LF-VIO config, unchanged, for both: its tuning keys (max_cnt, min_dist, freq,
  // equalize, keyframe_parallax, ...) apply to both runs alike.
  const auto folder =
      runPalsim("vio " + seq.string() + lfvio + cfg + " --out " + (out / "folder" / "est.tum").string() + " -q");
  ASSERT_EQ(folder.exit_code, 0) << folder.out;
  const auto from_bag = runPalsim("vio " + bag.string() + lfvio + cfg + " --out " + (out / "bag" / "est.tum").string() + " -q");
  ASSERT_EQ(from_bag.exit_code, 0) << from_bag.out;
  EXPECT_NE(from_bag.out.find("/mindvision/mindvision/left/image_mono"), std::string::npos) << from_bag.out;
  EXPECT_NE(from_bag.out.find("freq 10 -> window.backend_rate_hz 10"), std::string::npos) << from_bag.out;
  EXPECT_NE(from_bag.out.find("ignored (not used by palsim's VIO) output_path"), std::string::npos) << from_bag.out;
  const std::string a = fileText(out / "folder" / "est.tum"), b = fileText(out / "bag" / "est.tum");
  EXPECT_GT(dataLines(out / "bag" / "est.tum"), 5u);
  EXPECT_EQ(a, b);

  // With the defaults the bag's noise comes from the config's acc_n .. gyr_w at the bag's IMU rate,
  // the folder's from sensor.yaml: the conversion lands on the same densities, and on the same bytes.
  // The shipped vio.yaml sets every option, so it overrides the LF-VIO config's tuning keys: the bag
  // run is then the folder's default run.
  const std::string shipped = " --config " + std::string(PALSIM_SOURCE_DIR) + "/config/vio/vio.yaml";
  const auto defaults =
      runPalsim("vio " + bag.string() + lfvio + shipped + " --out " + (out / "bag_defaults" / "est.tum").string() + " -q");
  ASSERT_EQ(defaults.exit_code, 0) << defaults.out;
  EXPECT_NE(defaults.out.find("VINS convention at 200.0 Hz"), std::string::npos) << defaults.out;
  EXPECT_NE(defaults.out.find("max_cnt (frontend.max_features: --config's value kept)"), std::string::npos) << defaults.out;
  EXPECT_EQ(defaults.out.find(": applied "), std::string::npos) << defaults.out;
  const auto folder_defaults = runPalsim("vio " + seq.string() + " --out " + (out / "folder_defaults" / "est.tum").string() + " -q");
  ASSERT_EQ(folder_defaults.exit_code, 0) << folder_defaults.out;
  EXPECT_GT(dataLines(out / "folder_defaults" / "est.tum"), 15u);
  EXPECT_EQ(fileText(out / "bag_defaults" / "est.tum"), fileText(out / "folder_defaults" / "est.tum"));

  // Bad input: no calibration, a topic that is not there (the message lists those that are), topic
  // options on a folder; nothing written.
  const auto no_calib = runPalsim("vio " + bag.string() + " --out " + (out / "x" / "est.tum").string());
  EXPECT_NE(no_calib.exit_code, 0);
  EXPECT_NE(no_calib.out.find("needs --calib"), std::string::npos) << no_calib.out;
  const auto no_topic = runPalsim("vio " + bag.string() + " --calib " + (seq / "calib" / "lfvio_config.yaml").string() +
                                  " --image-topic /cam0/image_raw --out " + (out / "x" / "est.tum").string());
  EXPECT_NE(no_topic.exit_code, 0);
  EXPECT_NE(no_topic.out.find("/cam0/image_raw"), std::string::npos) << no_topic.out;
  EXPECT_NE(no_topic.out.find("/mindvision/mindvision/left/image_mono"), std::string::npos) << no_topic.out;
  const auto folder_topic = runPalsim("vio " + seq.string() + " --imu-topic /imu --out " + (out / "x" / "est.tum").string());
  EXPECT_NE(folder_topic.exit_code, 0);
  EXPECT_NE(folder_topic.out.find("for ROS bags"), std::string::npos) << folder_topic.out;
  // Images of another size than the calibration: the error names the bag message and both sizes.
  const auto wrong_size = runPalsim("vio " + bag.string() + " --calib " + std::string(PALSIM_SOURCE_DIR) +
                                    "/config/calib/pal_camodocal.yaml --out " + (out / "x" / "est.tum").string() + " -q");
  EXPECT_NE(wrong_size.exit_code, 0);
  EXPECT_NE(wrong_size.out.find("message 0"), std::string::npos) << wrong_size.out;
  EXPECT_NE(wrong_size.out.find("expected 1280x960 pixels (the calibration's size), got 640x480"), std::string::npos)
      << wrong_size.out;
  EXPECT_FALSE(fs::exists(out / "x"));
  fs::remove_all(out);
}

// An LF-VIO config's estimator keys take effect (here: online td and extrinsic, a keyframe parallax
// converted from LF-VIO's pixels), are written into the resolved vio.yaml, and a mistyped or out-of-
// range one is an error naming the file and the key, with nothing written.
TEST(VioRunCli, LfvioConfigKeysAreAppliedOrRejected) {
  const fs::path seq = runSequenceDir();
  const fs::path dir = palsim::testing::freshTempDir("palsim_vio_run", "lfvio_keys");
  std::string text = fileText(seq / "calib" / "lfvio_config.yaml");
  auto set = [](std::string t, const std::string& key, const std::string& value) {
    const std::size_t a = t.find("\n" + key + ":");
    EXPECT_NE(a, std::string::npos) << key;
    const std::size_t e = t.find_first_of("#\n", a + key.size() + 2);
    return t.substr(0, a + key.size() + 2) + " " + value + (t[e] == '#' ? "   " : "") + t.substr(e);
  };
  text = set(set(set(text, "estimate_td", "1"), "estimate_extrinsic", "1"), "keyframe_parallax", "16.0");
  std::ofstream(dir / "online.yaml") << text;
  const auto r = runPalsim("vio " + seq.string() + " --calib " + (dir / "online.yaml").string() + " --out " +
                           (dir / "run" / "est.tum").string() + " -q");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("estimate_td 1 -> online.estimate_td true"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("estimate_extrinsic 1 -> online.estimate_extrinsic true"), std::string::npos) << r.out;
  // 16 / 1600 rad = 0.01 rad.
  EXPECT_NE(r.out.find("window.keyframe_parallax_deg 0.572958"), std::string::npos) << r.out;
  const std::string resolved = fileText(dir / "run" / "vio.yaml");
  EXPECT_NE(resolved.find("estimate_td: true"), std::string::npos);
  EXPECT_NE(resolved.find("estimate_extrinsic: true"), std::string::npos);
  // The estimates move: td and T_body_cam are states now (the rows after initialization differ).
  std::ifstream frames(dir / "run" / "frames.csv");
  std::set<std::string> td_values;
  for (std::string line; std::getline(frames, line);) {
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    ASSERT_GT(f.size(), 19u);
    if (f[19] != "nan") td_values.insert(f[19]);
  }
  EXPECT_GT(td_values.size(), 3u);

  for (const auto& [key, value, what] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"max_cnt", "many", "key 'max_cnt': expected a number, got 'many'"},
           {"estimate_extrinsic", "3", "key 'estimate_extrinsic': expected 0 (fixed), 1 (refine) or 2 (no prior), got 3"},
           {"min_dist", "-5", "key 'min_dist': expected a distance > 0 [px], got -5"}}) {
    std::ofstream(dir / "bad.yaml") << set(fileText(seq / "calib" / "lfvio_config.yaml"), key, value);
    const auto b = runPalsim("vio " + seq.string() + " --calib " + (dir / "bad.yaml").string() + " --out " +
                             (dir / "bad" / "est.tum").string() + " -q");
    EXPECT_NE(b.exit_code, 0) << key;
    EXPECT_NE(b.out.find("bad.yaml: " + what), std::string::npos) << b.out;
    EXPECT_FALSE(fs::exists(dir / "bad"));
  }
  fs::remove_all(dir);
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

namespace {

// `palsim vio` on a TUM-VI-style folder: a rendered Kannala-Brandt sequence (TUM-VI's cam0 at
// 512x512) re-laid out as TUM-VI's euroc/dso export ships it. 8 s: with this motion the fisheye's
// window first initializes after about 5.6 s (4 s are not enough).
const char* kTumviConfig = R"(name: vio_tumvi_cli_test
seed: 13
scene: {room_texture_size: 512}
calibration: PALSIM_SOURCE/config/calib/tumvi_512_cam0_kalibr.yaml
trajectory: {type: palvio_motion, duration_s: 8.0, seed: 7}
camera: {rate_hz: 20, spp: 1, write_depth: false}
)";

// "key: value" of a flat line of a palsim sensor.yaml.
std::string yamlLine(const std::string& text, const std::string& key) {
  const std::size_t a = text.find("\n" + key + ":");
  EXPECT_NE(a, std::string::npos) << key;
  const std::size_t v = a + key.size() + 2, e = text.find_first_of("#\n", v);
  std::string value = text.substr(v, e - v);
  while (!value.empty() && (value.front() == ' ')) value.erase(0, 1);
  while (!value.empty() && (value.back() == ' ')) value.pop_back();
  return value;
}

// The Kalibr imu yaml of `imu_sensor_yaml`'s noise: flat (TUM-VI's dso/imu_config.yaml) or nested.
std::string kalibrImuYaml(const std::string& imu_sensor_yaml, bool nested) {
  const std::string in = nested ? "  " : "";
  std::string s = nested ? "%YAML:1.0\nimu0:\n" : "";
  for (const char* k : {"accelerometer_noise_density", "accelerometer_random_walk", "gyroscope_noise_density",
                        "gyroscope_random_walk"})
    s += in + k + ": " + yamlLine(imu_sensor_yaml, k) + "\n";
  return s + in + "rostopic: /imu0\n" + in + "update_rate: 200.0\n";
}

// seq (palsim's layout) as TUM-VI's dataset-<name>_512_16: 16-bit PNGs (v * 257: the high byte is v),
// cam0/sensor.yaml with T_BS and the camera in EuRoC's form (pinhole + equidistant), a cam1 that
// must not be read, dso/camchain.yaml (the Kalibr camchain: T_cam_imu, timeshift_cam_imu),
// dso/imu_config.yaml (flat Kalibr imu yaml), no imu0/sensor.yaml, no palsim ground truth.
fs::path tumviLayout(const fs::path& seq, const fs::path& dir) {
  const fs::path t = dir / "dataset-room1_512_16";
  fs::create_directories(t / "mav0/cam0/data");
  fs::create_directories(t / "mav0/cam1/data");
  fs::create_directories(t / "mav0/imu0");
  fs::create_directories(t / "dso");
  fs::copy_file(seq / "mav0/cam0/data.csv", t / "mav0/cam0/data.csv");
  std::ofstream(t / "mav0/cam1/data.csv") << "#timestamp [ns],filename\n1,not_there.png\n";
  for (const auto& e : fs::directory_iterator(seq / "mav0/cam0/data")) {
    const cv::Mat gray = cv::imread(e.path().string(), cv::IMREAD_UNCHANGED);
    EXPECT_EQ(gray.type(), CV_8UC1) << e.path();
    cv::Mat wide;
    gray.convertTo(wide, CV_16U, 257);  // exact: v * 257 <= 65535
    EXPECT_TRUE(cv::imwrite((t / "mav0/cam0/data" / e.path().filename()).string(), wide));
  }
  fs::copy_file(seq / "mav0/imu0/data.csv", t / "mav0/imu0/data.csv");
  const std::string sensor = fileText(seq / "mav0/cam0/sensor.yaml");
  // palsim's camera lines (its own model names) replaced by EuRoC's / TUM-VI's camera block, with
  // the digits of the calibration the sequence was rendered with.
  std::ofstream(t / "mav0/cam0/sensor.yaml")
      << sensor.substr(0, sensor.find("camera_model:"))
      << "camera_model: pinhole\nintrinsics: [190.97847715128717, 190.9733070521226, 254.93170605935475, "
         "256.8974428996504] #fu, fv, cu, cv\ndistortion_model: equidistant\ndistortion_coefficients: "
         "[0.0034823894022493434, 0.0007150348452162257, -0.0020532361418706202, 0.00020293673591811182]\n";
  fs::copy_file(seq / "calib/kalibr_camchain_imucam.yaml", t / "dso/camchain.yaml");
  std::ofstream(t / "dso/imu_config.yaml") << kalibrImuYaml(fileText(seq / "mav0/imu0/sensor.yaml"), false);
  std::ofstream(t / "mav0/mocap0_not_read.csv") << "#timestamp [ns], p_RS_R_x [m]\n";
  return t;
}

// The TUM-VI layout runs and gives the trajectory of the palsim layout byte for byte (same camera
// read through the same Kalibr table, same T_body_cam and td, images equal after >> 8, the noise of
// dso/imu_config.yaml equal to sensor.yaml's); without dso/, sensor.yaml's equidistant camera with
// --td and --imu-calib (flat form) does too.
TEST(VioRunCli, TumviLayoutRunsLikeThePalsimLayout) {
  const fs::path seq = generatedSequence("vio_tumvi_cli_test_v2", kTumviConfig);
  const fs::path dir = palsim::testing::freshTempDir("palsim_vio_run", "tumvi");
  const fs::path t = tumviLayout(seq, dir);

  const auto ref = runPalsim("vio " + seq.string() + " --calib " + (seq / "calib/kalibr_camchain_imucam.yaml").string() +
                             " --out " + (dir / "ref" / "est.tum").string() + " -q");
  ASSERT_EQ(ref.exit_code, 0) << ref.out;
  EXPECT_GT(dataLines(dir / "ref" / "est.tum"), 15u) << ref.out;

  const auto r = runPalsim("vio " + t.string() + " --out " + (dir / "tumvi" / "est.tum").string() + " -q");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("calibration " + (t / "dso/camchain.yaml").string()), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("T_body_cam from " + (t / "mav0/cam0/sensor.yaml").string() + " (T_BS)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("td -0.008000 s from " + (t / "dso/camchain.yaml").string()), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("IMU noise from " + (t / "dso/imu_config.yaml").string() + " (acc_n "), std::string::npos) << r.out;
  EXPECT_EQ(dataLines(dir / "tumvi" / "frames.csv"), 160u);
  EXPECT_EQ(fileText(dir / "tumvi" / "est.tum"), fileText(dir / "ref" / "est.tum"));

  // No dso/: the camera is sensor.yaml's; td and the noise given on the command line.
  fs::rename(t / "dso", dir / "dso_aside");
  const auto s = runPalsim("vio " + t.string() + " --td -0.008 --imu-calib " + (dir / "dso_aside/imu_config.yaml").string() +
                           " --out " + (dir / "sensor" / "est.tum").string() + " -q");
  ASSERT_EQ(s.exit_code, 0) << s.out;
  EXPECT_NE(s.out.find("calibration " + (t / "mav0/cam0/sensor.yaml").string()), std::string::npos) << s.out;
  EXPECT_NE(s.out.find("IMU noise from " + (dir / "dso_aside/imu_config.yaml").string()), std::string::npos) << s.out;
  EXPECT_EQ(fileText(dir / "sensor" / "est.tum"), fileText(dir / "ref" / "est.tum"));
  fs::remove_all(dir);
}

// --imu-calib in both Kalibr forms sets the noise the run prints and writes into vio.yaml (here
// values that differ from sensor.yaml's); a bad value is an error naming the file and the key, with
// nothing written.
TEST(VioRunCli, KalibrImuYamlSetsTheNoiseOrIsRejected) {
  const fs::path seq = runSequenceDir();
  const fs::path dir = palsim::testing::freshTempDir("palsim_vio_run", "imu_calib");
  const std::string flat =
      "accelerometer_noise_density: 0.0028\naccelerometer_random_walk: 0.00086\ngyroscope_noise_density: 0.00016\n"
      "gyroscope_random_walk: 0.000022\nrostopic: /imu0\nupdate_rate: 200.0\n";
  std::ofstream(dir / "imu_flat.yaml") << flat;
  std::ofstream(dir / "imu_nested.yaml") << "%YAML:1.0\nimu0:\n  T_i_b:\n  - [1.0, 0.0, 0.0, 0.0]\n  - [0.0, 1.0, 0.0, 0.0]\n"
                                            "  - [0.0, 0.0, 1.0, 0.0]\n  - [0.0, 0.0, 0.0, 1.0]\n"
                                            "  accelerometer_noise_density: 0.0031\n  accelerometer_random_walk: 0.0009\n"
                                            "  gyroscope_noise_density: 0.00019\n  gyroscope_random_walk: 0.000025\n"
                                            "  model: calibrated\n  rostopic: /imu0\n  time_offset: 0.0\n  update_rate: 200.0\n";
  for (const auto& [file, values] : std::vector<std::pair<std::string, std::vector<std::string>>>{
           {"imu_flat.yaml", {"0.0028", "0.00016", "0.00086", "2.2e-05"}},
           {"imu_nested.yaml", {"0.0031", "0.00019", "0.0009", "2.5e-05"}}}) {
    const fs::path out = dir / ("run_" + file);
    const auto r = runPalsim("vio " + seq.string() + " --imu-calib " + (dir / file).string() + " --frames 0:10 --out " +
                             (out / "est.tum").string() + " -q");
    ASSERT_EQ(r.exit_code, 0) << r.out;
    EXPECT_NE(r.out.find("IMU noise from " + (dir / file).string() + " (acc_n " + values[0] + ", gyr_n " + values[1] +
                         ", acc_w " + values[2] + ", gyr_w " + values[3] + ")"),
              std::string::npos)
        << r.out;
    const std::string resolved = fileText(out / "vio.yaml");
    EXPECT_NE(resolved.find("acc_n: " + values[0]), std::string::npos) << resolved;
    EXPECT_NE(resolved.find("gyr_w: " + values[3]), std::string::npos) << resolved;
  }
  for (const auto& [from, to, what] : std::vector<std::tuple<std::string, std::string, std::string>>{
           {"gyroscope_noise_density: 0.00016", "gyroscope_noise_density: -0.00016",
            "key 'gyroscope_noise_density' (line 3): expected a noise density or random walk >= 0"},
           {"accelerometer_random_walk: 0.00086", "accelerometer_random_walk: lots",
            "key 'accelerometer_random_walk' (line 2): expected a number, found 'lots'"},
           {"gyroscope_random_walk: 0.000022\n", "", "key 'gyroscope_random_walk': missing"},
           {"update_rate: 200.0", "update_rate: 0", "key 'update_rate' (line 6): expected a rate > 0 [Hz]"}}) {
    std::string text = flat;
    text.replace(text.find(from), from.size(), to);
    std::ofstream(dir / "bad.yaml") << text;
    const auto b = runPalsim("vio " + seq.string() + " --imu-calib " + (dir / "bad.yaml").string() + " --out " +
                             (dir / "bad" / "est.tum").string() + " -q");
    EXPECT_NE(b.exit_code, 0) << what;
    EXPECT_NE(b.out.find((dir / "bad.yaml").string() + ": " + what), std::string::npos) << b.out;
    EXPECT_FALSE(fs::exists(dir / "bad"));
  }
  // A bag: with a calibration that names no IMU topic (camodocal), the imu yaml's rostopic is the
  // one read (here one the bag does not have, so the run stops naming it).
  std::string wrong_topic = flat;
  wrong_topic.replace(wrong_topic.find("rostopic: /imu0"), 15, "rostopic: /imu_not_there");
  std::ofstream(dir / "topic.yaml") << wrong_topic;
  const auto t = runPalsim("vio " + (seq / "vio_run_cli_test.bag").string() + " --calib " +
                           (seq / "calib/cam0_camodocal.yaml").string() + " --imu-calib " + (dir / "topic.yaml").string() +
                           " --out " + (dir / "bag" / "est.tum").string() + " -q");
  EXPECT_NE(t.exit_code, 0);
  EXPECT_NE(t.out.find("/imu_not_there"), std::string::npos) << t.out;
  EXPECT_FALSE(fs::exists(dir / "bag"));
  fs::remove_all(dir);
}

}  // namespace
