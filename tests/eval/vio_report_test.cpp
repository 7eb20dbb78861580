// Known-answer tests of the VIO ground-truth report (eval/vio_report.h): run folders made from an
// analytic truth with known perturbations (a yaw + translation offset, a 3 % scale, a 2° roll, a
// bias offset, an initialization 0.3 s after the first motion, failures and re-initializations with
// segments whose own ATE is known in closed form, td and T_body_cam errors decaying on a known
// curve), every score checked against its construction; bad run files give located errors; the
// report folder (pictures drawn by tools/plots/palsim_plots.py) is written completely or not at all,
// also when the plotting script fails.
#include "eval/vio_report.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <optional>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "tests/eval/synthetic_vio_run.h"
#include "tests/test_files.h"

namespace palsim::eval {
namespace {

namespace fs = std::filesystem;
using testing::RunSpec;
using testing::SyntheticRun;
using testing::SyntheticTruth;

constexpr double kDeg = std::numbers::pi / 180;

/// The source tree's plotting script (what the CLI hands in from its data dir).
const PlotScript kPlots{PALSIM_SOURCE_DIR "/tools/plots/palsim_plots.py", ""};

Eigen::Matrix3d rotZ(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }
Eigen::Matrix3d rotX(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix(); }

/// A frame instant `seconds` after the first motion (the frames are anchored at +0.3 s, 50 ms apart).
std::int64_t frameAfterMotion(double seconds) {
  return SyntheticTruth::firstMotionNs() + std::llround(seconds * 1e9);
}

/// The text of a file.
std::string slurp(const fs::path& file) {
  std::ifstream in(file);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

class VioReport : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = palsim::testing::freshTempDir("palsim_vio_report",
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
    SyntheticTruth::write(dir_ / "seq");
  }
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(dir_, ignored);
  }
  std::string seq() const { return (dir_ / "seq").string(); }
  std::string run(const std::string& name) const { return (dir_ / name).string(); }
  /// A run with the first init 1.5 s after the first motion (a window of real motion).
  static RunSpec spec() {
    RunSpec r;
    r.init_ns = frameAfterMotion(1.8);
    return r;
  }
  VioRunScore score(const RunSpec& r, const std::string& name) const {
    SyntheticRun::write(r, dir_ / name);
    return scoreVioRun(seq(), run(name));
  }
  std::string errorOf(const std::string& name) const {
    try {
      scoreVioRun(seq(), run(name));
    } catch (const EvalError& e) {
      return e.what();
    }
    return "";
  }

  fs::path dir_;
};

TEST_F(VioReport, TheTruthItselfScoresZero) {
  const RunSpec r = spec();
  const VioRunScore s = score(r, "exact");
  ASSERT_TRUE(s.trajectory_available) << s.trajectory_note;
  EXPECT_EQ(s.t0_ns, SyntheticTruth::kT0Ns);
  ASSERT_TRUE(s.first_motion_ns);
  EXPECT_EQ(*s.first_motion_ns, SyntheticTruth::firstMotionNs());
  EXPECT_LT(s.trajectory.ate_m.max, 1e-9);
  EXPECT_LT(s.trajectory.rpe_t_pct, 1e-7);
  EXPECT_LT(s.gravity_err_deg_stats.max, 1e-6);
  EXPECT_LT(s.velocity_err_mps.max, 1e-9);
  EXPECT_LT(s.bg_err_radps.max, 1e-15);
  ASSERT_EQ(s.inits.size(), 1u);
  const VioInitScore& i = s.inits[0];
  EXPECT_EQ(i.window_frames, 10u);
  EXPECT_EQ(i.t_init_ns, r.init_ns);
  EXPECT_NEAR(i.time_to_init_s, 1.8, 1e-12);
  EXPECT_TRUE(std::isnan(i.time_since_failure_s));
  EXPECT_LT(i.gravity_err_deg, 1e-6);
  EXPECT_NEAR(i.scale_err_pct, 0.0, 1e-8);
  EXPECT_LT(i.velocity_err_rms_mps, 1e-9);
  EXPECT_EQ(i.velocity_alignment, "posyaw");
  EXPECT_LT(i.bg_err_radps, 1e-15);
  EXPECT_LT(i.ba_err_mps2, 1e-15);
  EXPECT_TRUE(i.note.empty()) << i.note;
  // The RPE lengths come from the whole ground truth (the estimate starts 3.8 s late).
  double whole = 0;
  for (std::int64_t t = SyntheticTruth::kT0Ns + SyntheticTruth::kDtNs; t <= SyntheticTruth::endNs();
       t += SyntheticTruth::kDtNs)
    whole += (SyntheticTruth::at(t).p - SyntheticTruth::at(t - SyntheticTruth::kDtNs).p).norm();
  EXPECT_NEAR(s.trajectory.gt_path_length_m, whole, 1e-9);
  EXPECT_LT(s.trajectory.matched_gt_path_length_m, whole - 1.0);
  EXPECT_NEAR(s.trajectory.rpe[0].length_m, 0.1 * whole, 1e-9);
  // The sequence's td against the estimate's (td + 0.5 ms).
  ASSERT_TRUE(s.td_true);
  EXPECT_EQ(s.td_true->td_s, SyntheticTruth::kTdS);
  EXPECT_NEAR(s.td_final_s - s.td_true->td_s, 0.0005, 1e-12);
}

TEST_F(VioReport, PosYawRemovesAYawAndTranslationOfTheWorld) {
  RunSpec r = spec();
  r.R_world = rotZ(40 * kDeg);
  r.t_world = {3, -2, 0.5};
  const VioRunScore s = score(r, "yaw");
  ASSERT_TRUE(s.trajectory_available) << s.trajectory_note;
  EXPECT_LT(s.trajectory.ate_m.max, 1e-9);
  EXPECT_NEAR(std::atan2(s.trajectory.S_gt_est.R_gt_est(1, 0), s.trajectory.S_gt_est.R_gt_est(0, 0)),
              -40 * kDeg, 1e-12);
  EXPECT_LT(s.trajectory.rpe_t_pct, 1e-7);
  EXPECT_LT(s.gravity_err_deg_stats.max, 1e-6);  // a yaw keeps "up"
  EXPECT_LT(s.velocity_err_mps.max, 1e-9);       // the global alignment's rotation applies to v
  EXPECT_LT(s.inits[0].velocity_err_rms_mps, 1e-9);
  EXPECT_NEAR(s.inits[0].scale_err_pct, 0.0, 1e-8);
  // Without alignment the same run is metres off.
  VioReportOptions none;
  none.trajectory.align = trajectories::Alignment::kNone;
  EXPECT_GT(scoreVioRun(seq(), run("yaw"), none).trajectory.ate_m.rmse, 2.0);
}

TEST_F(VioReport, AThreePercentScaleIsTheInitScaleErrorAndTheDrift) {
  RunSpec r = spec();
  r.scale = 1.03;
  r.R_world = rotZ(-25 * kDeg);
  const VioRunScore s = score(r, "scale");
  const VioInitScore& i = s.inits.at(0);
  EXPECT_NEAR(i.scale_err_pct, 3.0, 1e-8);
  // v_gt - R v_est = -0.03 v_gt: the RMS of 3 % of the true speeds over the window.
  const std::vector<std::int64_t> times = SyntheticRun::frameTimes();
  double sum_sq = 0;
  int n = 0;
  for (const std::int64_t t : times)
    if (t <= r.init_ns && t > r.init_ns - 10 * SyntheticRun::kFrameDtNs) {
      sum_sq += std::pow(0.03 * SyntheticTruth::at(t).v.norm(), 2);
      ++n;
    }
  ASSERT_EQ(n, 10);
  EXPECT_NEAR(i.velocity_err_rms_mps, std::sqrt(sum_sq / n), 1e-9);
  EXPECT_LT(i.gravity_err_deg, 1e-6);
  // Every 10 s window sees the same 3 %.
  ASSERT_GT(s.scale_drift_pct.size(), 100u);
  for (const double v : s.scale_drift_pct) EXPECT_NEAR(v, 3.0, 1e-8);
  EXPECT_NEAR(s.scale_drift_max_abs_pct, 3.0, 1e-8);
  // On the curve the chord is shorter than the path: RPEt <= 3 %, and close to it.
  EXPECT_LE(s.trajectory.rpe_t_pct, 3.0 + 1e-9);
  EXPECT_GT(s.trajectory.rpe_t_pct, 1.0);
}

TEST_F(VioReport, ATwoDegreeRollIsTheGravityError) {
  RunSpec r = spec();
  r.R_world = rotZ(10 * kDeg) * rotX(2 * kDeg);  // the estimate's world is tilted by 2 deg
  const VioRunScore s = score(r, "roll");
  EXPECT_NEAR(s.inits.at(0).gravity_err_deg, 2.0, 1e-9);
  EXPECT_NEAR(s.gravity_err_deg_stats.min, 2.0, 1e-9);
  EXPECT_NEAR(s.gravity_err_deg_stats.max, 2.0, 1e-9);
  EXPECT_EQ(s.gravity_err_deg_stats.count, s.est_poses);
  EXPECT_GT(s.trajectory.ate_m.rmse, 1e-3);  // posyaw cannot remove a tilt
}

TEST_F(VioReport, ABiasOffsetIsTheBiasError) {
  RunSpec r = spec();
  r.dbg = {0.002, -0.001, 0.0005};
  r.dba = {0.03, 0.02, -0.01};
  const VioRunScore s = score(r, "bias");
  EXPECT_NEAR(s.inits.at(0).bg_err_radps, r.dbg.norm(), 1e-15);
  EXPECT_NEAR(s.inits.at(0).ba_err_mps2, r.dba.norm(), 1e-14);
  EXPECT_NEAR(s.bg_err_radps.min, r.dbg.norm(), 1e-15);
  EXPECT_NEAR(s.bg_err_radps.max, r.dbg.norm(), 1e-15);
  EXPECT_NEAR(s.ba_err_mps2.mean, r.dba.norm(), 1e-14);
  EXPECT_NEAR(s.bg_err_final_radps, r.dbg.norm(), 1e-15);
  EXPECT_EQ(s.bg_err_radps.count, s.initialized_frames);
  // The true biases are the state csv's, interpolated to the frame (here: exactly at a sample).
  const VioFrameScore& last = s.frame_scores.back();
  EXPECT_NEAR((last.b_a_true - SyntheticTruth::at(s.frames.back().t_imu_ns).b_a).norm(), 0.0, 1e-15);
  EXPECT_LT(s.trajectory.ate_m.max, 1e-9);  // biases do not touch the trajectory
}

TEST_F(VioReport, InitializationTimeAfterTheFirstMotion) {
  RunSpec r = spec();
  r.init_ns = frameAfterMotion(0.3);  // a 0.3 s late start after the first motion
  const VioRunScore s = score(r, "late");
  ASSERT_EQ(s.inits.size(), 1u);
  EXPECT_NEAR(s.inits[0].time_to_init_s, 0.3, 1e-12);
  EXPECT_EQ(s.est_poses,
            static_cast<std::size_t>(std::count_if(s.frames.begin(), s.frames.end(), [&](const VioFrame& f) {
              return f.t_imu_ns >= r.init_ns;
            })));
  EXPECT_NE(s.table().find("first state with speed > 0.05 m/s or angular rate > 0.05 rad/s"),
            std::string::npos);
  const std::string line = s.summaryLine();
  EXPECT_NE(line.find(" init_s=0.3 "), std::string::npos) << line;
}

TEST_F(VioReport, AWindowAtRestHasNoScaleAndTakesItsYawFromTheOrientation) {
  // An initialization in the rest period: the window's ground truth does not move.
  RunSpec r = spec();
  r.init_ns = frameAfterMotion(0.3) - 30 * SyntheticRun::kFrameDtNs;  // 1.2 s before the first motion
  r.R_world = rotZ(70 * kDeg);
  const VioRunScore s = score(r, "rest");
  const VioInitScore& i = s.inits.at(0);
  EXPECT_LT(i.window_spread_m, 1e-12);
  EXPECT_TRUE(std::isnan(i.scale_err_pct));
  EXPECT_NE(i.note.find("scale not scored"), std::string::npos) << i.note;
  EXPECT_EQ(i.velocity_alignment, "orientation");
  EXPECT_LT(i.velocity_err_rms_mps, 1e-12);
  EXPECT_NEAR(i.time_to_init_s, -1.2, 1e-12);  // before the first motion: negative
  EXPECT_NE(s.summaryLine().find("scale_err_pct=nan"), std::string::npos) << s.summaryLine();
}

TEST_F(VioReport, FailureAndReinitialization) {
  RunSpec r = spec();
  RunSpec::Restart x;
  x.fail_ns = frameAfterMotion(10.3);
  x.reinit_ns = x.fail_ns + 1'000'000'000;
  r.restarts = {x};
  const VioRunScore s = score(r, "fail");
  EXPECT_EQ(s.failures, 1u);
  EXPECT_EQ(s.initializations, 2u);
  ASSERT_EQ(s.inits.size(), 2u);
  EXPECT_EQ(s.inits[1].init, 1);
  EXPECT_NEAR(s.inits[1].time_since_failure_s, 1.0, 1e-12);
  EXPECT_NEAR(s.inits[1].time_to_init_s, 11.3, 1e-12);
  EXPECT_LT(s.inits[1].velocity_err_rms_mps, 1e-9);
  // No pose between the failure and the re-initialization.
  for (const std::int64_t t : s.pose_t_ns) EXPECT_FALSE(t >= x.fail_ns && t < x.reinit_ns) << t;
  const std::string line = s.summaryLine();
  EXPECT_NE(line.find(" inits=2 failures=1 "), std::string::npos) << line;
  EXPECT_NE(s.table().find("failed       at"), std::string::npos) << s.table();
}

TEST_F(VioReport, FrameCountsTimingAndNegativePlane) {
  const RunSpec r = spec();
  const VioRunScore s = score(r, "counts");
  const std::vector<std::int64_t> times = SyntheticRun::frameTimes();
  ASSERT_EQ(s.frames.size(), times.size());
  double sum_total = 0, sum_features = 0, sum_neg = 0;
  std::size_t keyframes = 0;
  for (std::size_t j = 0; j < times.size(); ++j) {
    sum_total += 28.5 + 0.1 * (j % 10) + static_cast<double>(j % 13);
    const int features = 150 + static_cast<int>(j % 7);
    sum_features += features;
    sum_neg += features / 2 - static_cast<int>(j % 3);
    keyframes += j % 4 == 0;
  }
  EXPECT_NEAR(s.ms_total.mean, sum_total / times.size(), 1e-9);
  EXPECT_EQ(s.ms_total.count, times.size());
  EXPECT_NEAR(s.negative_plane_pct, 100 * sum_neg / sum_features, 1e-12);
  EXPECT_NEAR(s.features_mean, sum_features / times.size(), 1e-12);
  EXPECT_EQ(s.keyframes, keyframes);
  EXPECT_NEAR(s.ms_frontend.max, 8.9, 1e-12);
  EXPECT_GE(s.ms_total.p99, s.ms_total.median);
}

TEST_F(VioReport, SummaryLineExtendsTheEvalLineAndMatchesTheJson) {
  const VioRunScore s = score(spec(), "summary");
  const std::string line = s.summaryLine();
  EXPECT_EQ(line.rfind("ATE_m=", 0), 0u) << line;
  std::istringstream in(line);
  std::vector<std::string> keys;
  for (std::string kv; in >> kv;) keys.push_back(kv.substr(0, kv.find('=')));
  const std::vector<std::string> expected = {
      "ATE_m",         "RPEt_pct",         "RPEr_deg_per_m",    "init_s",           "grav_err_deg",
      "scale_err_pct", "init_vel_err_mps", "init_bg_err_radps", "init_ba_err_mps2", "inits",
      "failures",      "vel_err_mps",      "grav_err_rmse_deg", "scale_drift_pct",  "ms_total_mean"};
  EXPECT_EQ(keys, expected);
  // The JSON summary: the line's keys, then the online calibration's.
  std::vector<std::string> json_keys = expected;
  for (const char* key : {"td_err_final_ms", "td_converged_s", "ex_rot_err_final_deg", "ex_rot_converged_s",
                          "ex_trans_err_final_mm", "ex_trans_converged_s"})
    json_keys.push_back(key);
  const nlohmann::ordered_json j = s.toJson();
  std::size_t k = 0;
  for (const auto& [key, value] : j.at("summary").items()) {
    ASSERT_LT(k, json_keys.size());
    EXPECT_EQ(key, json_keys[k++]);
  }
  EXPECT_EQ(k, json_keys.size());
  EXPECT_NEAR(j.at("summary").at("td_err_final_ms").get<double>(), 0.5, 1e-9);
  EXPECT_EQ(j.at("summary").at("ATE_m").get<double>(), s.trajectory.ate_m.rmse);
  EXPECT_EQ(j.at("initialization").at("inits").size(), 1u);
  EXPECT_EQ(j.at("frames").at("frames").get<std::size_t>(), s.frames.size());
  EXPECT_EQ(j.at("series").at("frames").at("t_s").size(), s.frames.size());
  EXPECT_EQ(j.at("trajectory").at("rpe_t_pct").get<double>(), s.trajectory.rpe_t_pct);
}

TEST_F(VioReport, MissingOptionalFilesAreNotAvailable) {
  RunSpec r = spec();
  r.write_frames = false;
  r.write_init = false;
  const VioRunScore s = score(r, "bare");
  EXPECT_TRUE(s.trajectory_available);
  EXPECT_FALSE(s.frames_available);
  EXPECT_FALSE(s.init_available);
  EXPECT_TRUE(s.inits.empty());
  const std::string t = s.table();
  EXPECT_NE(t.find("not available: " + run("bare") + "/frames.csv not found"), std::string::npos) << t;
  EXPECT_NE(t.find("not available: " + run("bare") + "/init.csv not found"), std::string::npos) << t;
  EXPECT_NE(s.summaryLine().find("init_s=nan"), std::string::npos);
  EXPECT_NE(s.summaryLine().find("failures=nan"), std::string::npos);
  writeVioReport(s, run("bare_report"), kPlots);
  EXPECT_TRUE(fs::exists(run("bare_report") + "/trajectory.png"));
  EXPECT_FALSE(fs::exists(run("bare_report") + "/biases.png"));
  // An estimate without poses (never initialized) is reported, not an error.
  std::ofstream(run("bare") + "/est.tum") << "# t[s] tx ty tz qx qy qz qw\n";
  const VioRunScore empty = scoreVioRun(seq(), run("bare"));
  EXPECT_FALSE(empty.trajectory_available);
  EXPECT_NE(empty.trajectory_note.find("has no poses"), std::string::npos);
  EXPECT_EQ(empty.summaryLine().rfind("ATE_m=nan RPEt_pct=nan RPEr_deg_per_m=nan", 0), 0u)
      << empty.summaryLine();
  EXPECT_NO_THROW(writeVioReport(empty, run("empty_report"), kPlots));
  EXPECT_TRUE(fs::exists(run("empty_report") + "/index.html"));
}

TEST_F(VioReport, ColumnsAreReadByNameAndMayBeExtended) {
  const RunSpec r = spec();
  SyntheticRun::write(r, dir_ / "reordered");
  // Swap two columns, append an unknown one, and put a comment line before the header.
  std::ifstream in(run("reordered") + "/frames.csv");
  std::ostringstream out;
  out << "# frames of some other estimator\n";
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    std::swap(f[4], f[6]);
    f.push_back(f[0].front() == '#' ? "cpu_pct" : "42");
    if (f[0].front() == '#') f[0] = "#t_ns";
    for (std::size_t k = 0; k < f.size(); ++k) out << (k ? "," : "") << f[k];
    out << "\n";
  }
  in.close();
  std::ofstream(run("reordered") + "/frames.csv") << out.str();
  const VioRunScore a = scoreVioRun(seq(), run("reordered"));
  SyntheticRun::write(r, dir_ / "plain");
  const VioRunScore b = scoreVioRun(seq(), run("plain"));
  ASSERT_EQ(a.frames.size(), b.frames.size());
  for (std::size_t k = 0; k < a.frames.size(); ++k) {
    EXPECT_EQ(a.frames[k].features, b.frames[k].features);
    EXPECT_EQ(a.frames[k].landmarks, b.frames[k].landmarks);
  }
}

/// Writes a run, then replaces line `line_no` (1-based) of `file` with `text`.
void editLine(const fs::path& file, int line_no, const std::string& text) {
  std::ifstream in(file);
  std::ostringstream out;
  int n = 0;
  for (std::string line; std::getline(in, line);) out << (++n == line_no ? text : line) << "\n";
  in.close();
  std::ofstream(file) << out.str();
}

TEST_F(VioReport, BadRunFilesGiveLocatedErrors) {
  const RunSpec r = spec();
  auto fresh = [&](const std::string& name) {
    SyntheticRun::write(r, dir_ / name);
    return dir_ / name;
  };
  const std::string frames_header =
      "#t_ns,t_imu_ns,status,keyframe,features,features_neg,landmarks,ms_frontend,ms_backend,ms_total,vx,vy,"
      "vz,ba_x,"
      "ba_y,ba_z,bg_x,bg_y,bg_z,td_s";
  // A missing required column.
  editLine(
      fresh("a") / "frames.csv", 1,
      "#t_ns,t_imu_ns,status,keyframe,features,features_neg,lm,ms_frontend,ms_backend,ms_total,vx,vy,vz,ba_x,"
      "ba_y,ba_z,bg_x,bg_y,bg_z,td_s");
  EXPECT_NE(
      errorOf("a").find(run("a") + "/frames.csv: line 1: header: missing the required column 'landmarks'"),
      std::string::npos)
      << errorOf("a");
  // An unknown status.
  editLine(fresh("b") / "frames.csv", 5,
           "1200000000,1190000000,lost,0,1,0,1,1,1,1,nan,nan,nan,nan,nan,nan,nan,nan,nan,nan");
  EXPECT_NE(errorOf("b").find(run("b") +
                              "/frames.csv: line 5: column 'status': expected initializing, initialized, "
                              "tracking, failed or skipped, got 'lost'"),
            std::string::npos)
      << errorOf("b");
  // A wrong column count.
  editLine(fresh("c") / "frames.csv", 3, "1,2,tracking,0");
  EXPECT_NE(errorOf("c").find(run("c") +
                              "/frames.csv: line 3: expected 20 comma-separated columns as in the header "
                              "on line 1, got 4"),
            std::string::npos)
      << errorOf("c");
  // No header.
  {
    const fs::path d = fresh("d");
    std::ifstream in(d / "frames.csv");
    std::string all((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    in.close();
    std::ofstream(d / "frames.csv") << all.substr(all.find('\n') + 1);
  }
  EXPECT_NE(
      errorOf("d").find(run("d") + "/frames.csv: line 1: expected the header line '" + frames_header + "'"),
      std::string::npos)
      << errorOf("d");
  // features_neg > features.
  editLine(fresh("e") / "frames.csv", 2,
           "1000000000,990000000,initializing,0,10,11,1,1,1,1,nan,nan,nan,nan,nan,nan,nan,nan,nan,nan");
  EXPECT_NE(
      errorOf("e").find("frames.csv: line 2: column 'features_neg': expected at most features (10), got 11"),
      std::string::npos)
      << errorOf("e");
  // A field that is not a number in init.csv.
  {
    const fs::path d = fresh("f");
    std::ifstream in(d / "init.csv");
    std::string header, row;
    std::getline(in, header);
    std::getline(in, row);
    in.close();
    std::vector<std::string> f;
    std::stringstream ss(row);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    f[11] = "fast";
    std::string bad;
    for (std::size_t k = 0; k < f.size(); ++k) bad += (k ? "," : "") + f[k];
    editLine(d / "init.csv", 3, bad);
  }
  EXPECT_NE(
      errorOf("f").find(run("f") + "/init.csv: line 3: column 'vy': expected a finite number, got 'fast'"),
      std::string::npos)
      << errorOf("f");
  // A bad est.tum line and a missing est.tum.
  editLine(fresh("g") / "est.tum", 4, "12.5 0 0 zero 0 0 0 1");
  EXPECT_NE(errorOf("g").find(run("g") + "/est.tum: line 4: expected a number for tz, got 'zero'"),
            std::string::npos)
      << errorOf("g");
  fs::remove(fresh("h") / "est.tum");
  EXPECT_NE(errorOf("h").find(run("h") + "/est.tum: missing"), std::string::npos) << errorOf("h");
  // Inits out of order.
  {
    const fs::path d = fresh("i");
    std::ifstream in(d / "init.csv");
    std::string header, row;
    std::getline(in, header);
    std::getline(in, row);
    in.close();
    editLine(d / "init.csv", 4, "1" + row.substr(row.find(',')));
  }
  EXPECT_NE(errorOf("i").find("init.csv: line 5: column 'init': 0 after 1"), std::string::npos)
      << errorOf("i");
  // A broken ground truth names its file.
  std::ofstream(dir_ / "seq/mav0/state_groundtruth_estimate0/data.csv", std::ios::app) << "1,2,3\n";
  SyntheticRun::write(r, dir_ / "j");
  EXPECT_NE(errorOf("j").find(
                "state_groundtruth_estimate0/data.csv: line 6003: expected 17 comma-separated columns"),
            std::string::npos)
      << errorOf("j");
}

TEST_F(VioReport, ReportFolderIsWrittenWholeOrNotAtAll) {
  const VioRunScore s = score(spec(), "r");
  const std::string out = run("r") + "/report";
  writeVioReport(s, out, kPlots);
  for (const char* f : {"index.html", "report.json", "trajectory.png", "rpe.png", "biases.png", "errors.png",
                        "features.png", "timing.png"}) {
    EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
    if (std::string(f).ends_with(".png")) {
      std::ifstream p(out + "/" + f, std::ios::binary);
      std::array<char, 8> magic{};
      p.read(magic.data(), magic.size());
      EXPECT_EQ(std::string(magic.data(), 8), std::string("\x89PNG\r\n\x1a\n", 8)) << f;
      EXPECT_GT(fs::file_size(out + "/" + f), 5'000u) << f;
    }
  }
  std::ifstream html(out + "/index.html");
  const std::string h((std::istreambuf_iterator<char>(html)), std::istreambuf_iterator<char>());
  EXPECT_NE(h.find("href=\"report.json\""), std::string::npos);
  for (const char* f : {"trajectory.png", "rpe.png", "biases.png", "errors.png", "features.png", "timing.png"})
    EXPECT_NE(h.find(std::string("src=\"") + f + "\""), std::string::npos) << f;
  std::ifstream js(out + "/report.json");
  const auto j = nlohmann::json::parse(js);
  EXPECT_EQ(j.at("summary").at("inits").get<int>(), 1);
  // Written again: replaced, no temporaries left.
  std::ofstream(out + "/stale.txt") << "old";
  writeVioReport(s, out, kPlots);
  EXPECT_FALSE(fs::exists(out + "/stale.txt"));
  for (const auto& e : fs::directory_iterator(run("r")))  // no temporary or previous folder left
    EXPECT_TRUE(e.path().filename() == "report" || e.path().filename().string().find("report") != 0)
        << e.path();
  // A folder that is not a report is never replaced.
  try {
    writeVioReport(s, run("r"), kPlots);
    ADD_FAILURE() << "expected an EvalError";
  } catch (const EvalError& e) {
    EXPECT_NE(std::string(e.what()).find("exists and is not a report folder"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::exists(run("r") + "/est.tum"));
  // A plotting script that fails: an EvalError with its message, the previous report untouched and
  // no temporary folder left.
  const std::string before = slurp(out + "/report.json");
  fs::create_directories(run("bin"));
  std::ofstream(run("bin") + "/python") << "#!/bin/sh\necho 'the plots broke' >&2\nexit 7\n";
  fs::permissions(run("bin") + "/python", fs::perms::owner_all);
  try {
    writeVioReport(s, out, PlotScript{kPlots.script, run("bin") + "/python"});
    ADD_FAILURE() << "expected an EvalError";
  } catch (const EvalError& e) {
    EXPECT_NE(std::string(e.what()).find("palsim_plots.py report: failed (exit code 7"), std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("the plots broke"), std::string::npos) << e.what();
  }
  EXPECT_EQ(slurp(out + "/report.json"), before);
  for (const auto& e : fs::directory_iterator(run("r")))
    EXPECT_TRUE(e.path().filename() == "report" || e.path().filename().string().find("report") != 0)
        << e.path();
  // An output that cannot be created leaves nothing behind.
  std::ofstream(run("file")) << "x";
  EXPECT_THROW(writeVioReport(s, run("file") + "/report", kPlots), EvalError);
  EXPECT_FALSE(fs::exists(run("file") + "/report"));
}


/// Index of a frame instant in SyntheticRun::frameTimes().
std::size_t frameIndex(std::int64_t t_ns) {
  const std::vector<std::int64_t> times = SyntheticRun::frameTimes();
  const auto it = std::find(times.begin(), times.end(), t_ns);
  EXPECT_NE(it, times.end()) << t_ns << " is not a frame instant";
  return static_cast<std::size_t>(it - times.begin());
}

TEST_F(VioReport, FramesCsvReadsWithAndWithoutTheOptionalColumns) {
  const RunSpec old = spec();
  RunSpec extended = spec();
  extended.write_message = true;
  extended.write_extrinsic = true;
  const VioRunScore a = score(old, "old");
  const VioRunScore b = score(extended, "extended");
  // Without them: no message, no extrinsic, and why.
  EXPECT_FALSE(a.columns.message);
  EXPECT_FALSE(a.columns.extrinsic);
  EXPECT_EQ(a.columns.extrinsic_note, "frames.csv has no columns ex_px,ex_py,ex_pz,ex_qx,ex_qy,ex_qz,ex_qw");
  EXPECT_FALSE(a.ex_rot_convergence.available);
  EXPECT_EQ(a.ex_rot_convergence.note, a.columns.extrinsic_note);
  for (const VioFrame& f : a.frames) {
    EXPECT_TRUE(f.message.empty());
    EXPECT_TRUE(std::isnan(f.p_body_cam.x()));
  }
  // With them: "-" is empty, ex_* is the frame's T_body_cam (nan without a state).
  EXPECT_TRUE(b.columns.message);
  EXPECT_TRUE(b.columns.extrinsic);
  ASSERT_EQ(a.frames.size(), b.frames.size());
  const Eigen::Isometry3d T = SyntheticTruth::bodyCam();
  for (std::size_t k = 0; k < b.frames.size(); ++k) {
    const VioFrame& f = b.frames[k];
    const bool state = f.status == VioFrameStatus::kInitialized || f.status == VioFrameStatus::kTracking;
    EXPECT_EQ(f.message, state ? "" : "no parallax") << k;
    if (state) {
      EXPECT_LT((f.p_body_cam - T.translation()).norm(), 1e-15) << k;
      EXPECT_LT(f.q_body_cam.angularDistance(Eigen::Quaterniond(T.linear())), 1e-14) << k;
    } else {
      EXPECT_TRUE(std::isnan(f.p_body_cam.x()) && std::isnan(f.q_body_cam.w())) << k;
    }
    // Every documented column reads as before.
    EXPECT_EQ(f.t_imu_ns, a.frames[k].t_imu_ns);
    EXPECT_EQ(f.features, a.frames[k].features);
    EXPECT_TRUE(f.td_s == a.frames[k].td_s || (std::isnan(f.td_s) && std::isnan(a.frames[k].td_s))) << k;
  }
  EXPECT_EQ(a.summaryLine(), b.summaryLine());  // the new columns change no old score
  // The extrinsic equals the truth of sequence.yaml and is held fixed: reported, not estimated.
  ASSERT_TRUE(b.T_body_cam_true);
  EXPECT_NE(b.T_body_cam_true->source.find("sequence.yaml (rig.T_body_cam)"), std::string::npos);
  ASSERT_TRUE(b.ex_rot_convergence.available) << b.ex_rot_convergence.note;
  EXPECT_FALSE(b.ex_rot_convergence.estimated);
  EXPECT_LT(b.ex_rot_convergence.max_abs_err, 1e-12);
  EXPECT_LT(b.ex_trans_convergence.max_abs_err, 1e-12);
  // Only some of the seven: not read, and said so.
  {
    std::istringstream in(slurp(run("extended") + "/frames.csv"));
    std::ostringstream out;
    for (std::string line; std::getline(in, line);)
      out << line.substr(0, line.rfind(',', line.rfind(',') - 1)) << "," << line.substr(line.rfind(',') + 1)
          << "\n";
    std::ofstream(run("extended") + "/frames.csv") << out.str();  // ex_qw dropped
  }
  const VioRunScore c = scoreVioRun(seq(), run("extended"));
  EXPECT_FALSE(c.columns.extrinsic);
  EXPECT_TRUE(c.columns.message);
  EXPECT_NE(c.columns.extrinsic_note.find("(missing ex_qw)"), std::string::npos) << c.columns.extrinsic_note;
  EXPECT_EQ(c.frames.at(0).message, "no parallax");
}

TEST_F(VioReport, TwoFailuresGiveTheFailuresTheReinitializationsAndTheSegmentsOwnAte) {
  // Segment 0 exact in a yawed world; after each failure a new world (yaw + shift, which posyaw
  // removes) and a z offset of +-delta alternating with the frame index. Posyaw moves only xy by a
  // yaw and all three coordinates by a translation: the xy parts are exact, so the yaw is the true
  // one, and the best z shift removes the mean of the offsets n_j. The segment's ATE is then
  // exactly the RMS of n_j - mean(n): delta for an even number N of poses, delta sqrt(1 - 1/N^2)
  // for an odd one (mean = +-delta / N).
  RunSpec r = spec();
  r.R_world = rotZ(10 * kDeg);
  r.t_world = {0.5, 0.5, 0};
  r.write_message = true;
  RunSpec::Restart a, b;
  a.fail_ns = frameAfterMotion(8.3);
  a.reinit_ns = a.fail_ns + 1'000'000'000;
  a.R_world = rotZ(30 * kDeg);
  a.t_world = {1, -2, 0.5};
  a.z_noise_m = 0.02;
  a.message = "too few features (12 < 20)";
  b.fail_ns = frameAfterMotion(18.3);
  b.reinit_ns = b.fail_ns + 1'500'000'000;
  b.R_world = rotZ(-70 * kDeg);
  b.t_world = {-3, 0, 1};
  b.z_noise_m = 0.05;
  b.message = "IMU gap; reset";
  r.restarts = {a, b};
  const VioRunScore s = score(r, "two");

  ASSERT_EQ(s.failure_events.size(), 2u);
  EXPECT_EQ(s.failure_events[0].frame, frameIndex(a.fail_ns));
  EXPECT_EQ(s.failure_events[0].t_imu_ns, a.fail_ns);
  EXPECT_EQ(s.failure_events[0].message, a.message);
  EXPECT_EQ(s.failure_events[1].frame, frameIndex(b.fail_ns));
  EXPECT_EQ(s.failure_events[1].message, b.message);
  ASSERT_EQ(s.init_events.size(), 3u);
  EXPECT_FALSE(s.init_events[0].after_failure);
  EXPECT_EQ(s.init_events[0].t_imu_ns, r.init_ns);
  EXPECT_EQ(s.init_events[1].after_failure, std::optional<std::size_t>(0));
  EXPECT_NEAR(s.init_events[1].since_failure_s, 1.0, 1e-12);
  EXPECT_EQ(s.init_events[2].after_failure, std::optional<std::size_t>(1));
  EXPECT_NEAR(s.init_events[2].since_failure_s, 1.5, 1e-12);
  EXPECT_EQ(s.init_events[2].frame, frameIndex(b.reinit_ns));

  ASSERT_TRUE(s.segments_available) << s.segments_note;
  ASSERT_EQ(s.segments.size(), 3u);
  const std::vector<std::int64_t> times = SyntheticRun::frameTimes();
  const std::int64_t starts[3] = {r.init_ns, a.reinit_ns, b.reinit_ns};
  const std::int64_t ends[3] = {a.fail_ns - SyntheticRun::kFrameDtNs, b.fail_ns - SyntheticRun::kFrameDtNs,
                                times.back()};
  const double delta[3] = {0, a.z_noise_m, b.z_noise_m};
  std::size_t first_pose = 0;
  for (int k = 0; k < 3; ++k) {
    const VioSegment& g = s.segments[static_cast<std::size_t>(k)];
    const std::size_t n = frameIndex(ends[k]) - frameIndex(starts[k]) + 1;
    EXPECT_EQ(g.t_start_ns, starts[k]) << k;
    EXPECT_EQ(g.t_end_ns, ends[k]) << k;
    EXPECT_EQ(g.poses, n) << k;
    EXPECT_EQ(g.matched, n) << k;
    EXPECT_EQ(g.first_pose, first_pose) << k;
    first_pose += n;
    if (k < 2)
      EXPECT_EQ(g.ended_by, std::optional<std::size_t>(static_cast<std::size_t>(k))) << k;
    else
      EXPECT_FALSE(g.ended_by);
    double length = 0;
    for (std::int64_t t = starts[k] + SyntheticRun::kFrameDtNs; t <= ends[k]; t += SyntheticRun::kFrameDtNs)
      length += (SyntheticTruth::at(t).p - SyntheticTruth::at(t - SyntheticRun::kFrameDtNs).p).norm();
    EXPECT_NEAR(g.length_m, length, 1e-9) << k;
    ASSERT_TRUE(g.ate_available) << g.note;
    const double nd = static_cast<double>(n);
    const double expected = delta[k] * std::sqrt(1.0 - static_cast<double>(n % 2) / (nd * nd));
    // Rounding in the alignment of ~200 points a few metres away: far below 1e-9 m.
    EXPECT_NEAR(g.ate_m.rmse, expected, 1e-9) << k;
    EXPECT_NEAR(g.ate_m.max, delta[k] * (1.0 + static_cast<double>(n % 2) / nd), 1e-9) << k;
  }
  EXPECT_EQ(first_pose, s.est_poses);
  // The global alignment still aligns the three worlds once: metres off.
  EXPECT_GT(s.trajectory.ate_m.rmse, 0.5);

  const std::string t = s.table();
  for (const std::string& key :
       {std::string("failures and segments"), a.message, b.message,
        std::string("segments, each aligned on its own (posyaw"), std::string("failure 1")})
    EXPECT_NE(t.find(key), std::string::npos) << key << "\n" << t;
  const nlohmann::ordered_json j = s.toJson();
  EXPECT_EQ(j.at("failures").at("failures").size(), 2u);
  EXPECT_EQ(j.at("failures").at("failures")[1].at("message").get<std::string>(), b.message);
  EXPECT_EQ(j.at("failures").at("initializations")[2].at("after_failure").get<int>(), 1);
  EXPECT_EQ(j.at("segments").at("segments").size(), 3u);
  EXPECT_EQ(j.at("segments").at("segments")[1].at("ate_m").at("rmse").get<double>(),
            s.segments[1].ate_m.rmse);
  writeVioReport(s, run("two_report"), kPlots);
  const std::string h = slurp(run("two_report") + "/index.html");
  for (const std::string& key :
       {std::string("<h2 id=\"failures\">Failures and segments</h2>"),
        std::string("<td>too few features (12 &lt; 20)</td>"), std::string("of that segment alone")})
    EXPECT_NE(h.find(key), std::string::npos) << key;
}

TEST_F(VioReport, WithoutFailuresOneSegmentScoresAsTheWholeRun) {
  RunSpec r = spec();
  r.R_world = rotZ(40 * kDeg);
  r.t_world = {3, -2, 0.5};
  const VioRunScore s = score(r, "nofail");
  EXPECT_TRUE(s.failure_events.empty());
  ASSERT_EQ(s.segments.size(), 1u);
  EXPECT_EQ(s.segments[0].poses, s.est_poses);
  EXPECT_EQ(s.segments[0].ate_m.rmse, s.trajectory.ate_m.rmse);
  EXPECT_NE(s.table().find("failures: none"), std::string::npos);
  writeVioReport(s, run("nofail_report"), kPlots);
  EXPECT_NE(slurp(run("nofail_report") + "/index.html").find("<h3>Failures</h3>\n<p>none</p>"),
            std::string::npos);
  // Without frames.csv the failures are not known: no segments.
  r.write_frames = false;
  const VioRunScore bare = score(r, "noframes");
  EXPECT_FALSE(bare.segments_available);
  EXPECT_NE(bare.segments_note.find("without frames.csv"), std::string::npos);
}

TEST_F(VioReport, OnlineCalibrationConvergesOnAKnownCurve) {
  // Errors e(t) = e0 exp(-(t - t_init) / tau): |e| < threshold from t_init + tau ln(e0 / threshold)
  // on, so the convergence time is the first frame after that instant. With tau = 2 s: td 20 ms ->
  // 1 ms at +5.991 s, rotation 1 deg -> 0.1 deg at +4.605 s, translation 30 mm -> 5 mm at +3.584 s;
  // each at least 5 ms from a frame instant (frames every 50 ms from t_init), so rounding cannot move
  // it to the neighbouring frame.
  RunSpec r = spec();
  r.write_extrinsic = true;
  r.td_err0_s = 0.020;
  r.ex_rot_err0_deg = 1;
  r.ex_trans_err0_m = 0.030;
  r.calib_tau_s = 2;
  const VioRunScore s = score(r, "online");
  const std::vector<std::int64_t> times = SyntheticRun::frameTimes();
  const double t_last = static_cast<double>(times.back() - r.init_ns) * 1e-9;
  auto converged = [&](double e0, double threshold) {
    const double after = r.calib_tau_s * std::log(e0 / threshold);
    for (const std::int64_t t : times) {
      const double dt = static_cast<double>(t - r.init_ns) * 1e-9;
      if (t < r.init_ns || dt <= after) continue;
      EXPECT_GT(dt - after, 0.005);
      EXPECT_GT(after - (dt - 0.05), 0.005);
      return static_cast<double>(t - SyntheticTruth::kT0Ns) * 1e-9;
    }
    return std::nan("");
  };
  const double decay_last = std::exp(-t_last / r.calib_tau_s);
  struct Case {
    const VioCalibConvergence* c;
    double e0, threshold, tolerance;
  } cases[] = {
      // td_s - td within a few ulps of 0.01 s (1e-15 ms); angles from normalized quaternions
      // (1e-13 deg); positions exact to 1e-16 m.
      {&s.td_convergence, 20.0, 1.0, 1e-12},
      {&s.ex_rot_convergence, 1.0, 0.1, 1e-10},
      {&s.ex_trans_convergence, 30.0, 5.0, 1e-9},
  };
  for (const Case& c : cases) {
    ASSERT_TRUE(c.c->available) << c.c->note;
    EXPECT_TRUE(c.c->estimated);
    EXPECT_EQ(c.c->threshold, c.threshold);
    EXPECT_NEAR(c.c->final_err, c.e0 * decay_last, c.tolerance);
    EXPECT_NEAR(c.c->max_abs_err, c.e0, c.tolerance * 1e3);
    EXPECT_NEAR(c.c->converged_s, converged(c.e0, c.threshold), 1e-12);
  }
  // Per frame, against the curve.
  for (std::size_t k = 0; k < s.frames.size(); ++k) {
    if (!std::isfinite(s.frames[k].td_s)) {
      EXPECT_TRUE(std::isnan(s.frame_scores[k].td_err_ms));
      continue;
    }
    const double d = SyntheticRun::decay(r, s.frames[k].t_imu_ns);
    EXPECT_NEAR(s.frame_scores[k].td_err_ms, 20.0 * d, 1e-12) << k;
    EXPECT_NEAR(s.frame_scores[k].ex_rot_err_deg, 1.0 * d, 1e-10) << k;
    EXPECT_NEAR(s.frame_scores[k].ex_trans_err_mm, 30.0 * d, 1e-9) << k;
  }
  char conv[32];
  std::snprintf(conv, sizeof conv, "%.3f", s.td_convergence.converged_s);
  const std::string line = std::string("below 1 ms from ") + conv + " s on; estimated online";
  EXPECT_NE(s.table().find(line), std::string::npos) << line << "\n" << s.table();
  const nlohmann::ordered_json j = s.toJson();
  EXPECT_EQ(j.at("summary").at("ex_rot_converged_s").get<double>(), s.ex_rot_convergence.converged_s);
  EXPECT_EQ(j.at("online_calibration").at("ex_translation").at("estimated").get<bool>(), true);
  writeVioReport(s, run("online_report"), kPlots);
  EXPECT_TRUE(fs::exists(run("online_report") + "/online.png"));
  EXPECT_GT(fs::file_size(run("online_report") + "/online.png"), 5'000u);
  EXPECT_NE(slurp(run("online_report") + "/index.html").find("src=\"online.png\""), std::string::npos);

  // Errors that never get below the thresholds: NaN.
  VioReportOptions strict;
  strict.td_converged_ms = 1e-6;
  const VioRunScore never = scoreVioRun(seq(), run("online"), strict);
  EXPECT_TRUE(std::isnan(never.td_convergence.converged_s));
  EXPECT_NE(never.table().find("not below 1e-06 ms at the end"), std::string::npos) << never.table();
}

TEST_F(VioReport, HeldFixedCalibrationIsReportedAndOnlinePngOnlyWhenItShowsSomething) {
  // Nothing estimated and everything equal to the truth: no online.png, and index.html says why.
  RunSpec r = spec();
  r.write_extrinsic = true;
  r.td_err0_s = 0;
  const VioRunScore exact = score(r, "fixed");
  EXPECT_FALSE(exact.td_convergence.estimated);
  EXPECT_EQ(exact.td_convergence.max_abs_err, 0.0);
  EXPECT_EQ(exact.td_convergence.converged_s, static_cast<double>(r.init_ns - SyntheticTruth::kT0Ns) * 1e-9);
  writeVioReport(exact, run("fixed_report"), kPlots);
  EXPECT_FALSE(fs::exists(run("fixed_report") + "/online.png"));
  const std::string h = slurp(run("fixed_report") + "/index.html");
  EXPECT_NE(h.find("online calibration (online.png): nothing to show: td held fixed, 0 ms from the truth; "
                   "T_body_cam rotation held fixed"),
            std::string::npos)
      << h;
  // A constant offset (held fixed, off the truth): its error is still reported, and drawn.
  r.ex_trans_err0_m = 0.002;
  const VioRunScore offset = score(r, "offset");
  const VioCalibConvergence& c = offset.ex_trans_convergence;
  ASSERT_TRUE(c.available);
  EXPECT_FALSE(c.estimated);
  EXPECT_NEAR(c.final_err, 2.0, 1e-12);
  EXPECT_NEAR(c.max_abs_err, 2.0, 1e-12);
  EXPECT_EQ(c.converged_s,
            static_cast<double>(r.init_ns - SyntheticTruth::kT0Ns) * 1e-9);  // 2 < 5 mm throughout
  EXPECT_NE(offset.table().find("final +2.00 mm, max |err| 2.00 mm"), std::string::npos) << offset.table();
  EXPECT_NE(offset.table().find("held fixed"), std::string::npos);
  writeVioReport(offset, run("offset_report"), kPlots);
  EXPECT_TRUE(fs::exists(run("offset_report") + "/online.png"));
  // A sequence that states no extrinsic: not available, and why.
  SyntheticTruth::write(dir_ / "seq_noex", false);
  const VioRunScore unknown = scoreVioRun((dir_ / "seq_noex").string(), run("offset"));
  EXPECT_FALSE(unknown.T_body_cam_true);
  EXPECT_FALSE(unknown.ex_trans_convergence.available);
  EXPECT_EQ(unknown.ex_trans_convergence.note, "the sequence states no T_body_cam");
  EXPECT_NE(
      unknown.table().find("extrinsic rotation error   not available: the sequence states no T_body_cam"),
      std::string::npos)
      << unknown.table();
}

TEST_F(VioReport, SequenceTBodyCamComesFromSequenceYamlElseTheCalibration) {
  const std::optional<SequenceTBodyCam> a = sequenceTBodyCam(seq());
  ASSERT_TRUE(a);
  EXPECT_EQ(a->source, seq() + "/sequence.yaml (rig.T_body_cam)");
  EXPECT_LT((a->T_body_cam.matrix() - SyntheticTruth::bodyCam().matrix()).norm(), 1e-15);
  // No sequence.yaml: EuRoC's cam0/sensor.yaml T_BS.
  const fs::path euroc = dir_ / "euroc";
  fs::create_directories(euroc / "mav0/cam0");
  std::ofstream(euroc / "mav0/cam0/sensor.yaml")
      << "T_BS:\n  cols: 4\n  rows: 4\n  data: [0, -1, 0, 0.1, 1, 0, 0, 0.2, 0, 0, 1, 0.3, 0, 0, 0, 1]\n";
  const std::optional<SequenceTBodyCam> b = sequenceTBodyCam(euroc.string());
  ASSERT_TRUE(b);
  EXPECT_NE(b->source.find("sensor.yaml"), std::string::npos) << b->source;
  EXPECT_EQ((b->T_body_cam.translation() - Eigen::Vector3d(0.1, 0.2, 0.3)).norm(), 0.0);
  EXPECT_LT((b->T_body_cam.linear() - rotZ(90 * kDeg)).norm(), 1e-15);
  // Nothing stated anywhere (sequence.yaml without the key, no calibration): none.
  SyntheticTruth::write(dir_ / "bare", false);
  EXPECT_FALSE(sequenceTBodyCam((dir_ / "bare").string()));
  // A bad rig.T_body_cam names the file and the key.
  for (const std::string& value :
       {std::string("[1, 0, 0]"), std::string("[2,0,0,0, 0,1,0,0, 0,0,1,0, 0,0,0,1]")}) {
    std::ofstream(dir_ / "bare/sequence.yaml") << "rig:\n  T_body_cam: " << value << "\n";
    try {
      sequenceTBodyCam((dir_ / "bare").string());
      ADD_FAILURE() << "expected an EvalError for " << value;
    } catch (const EvalError& e) {
      EXPECT_NE(std::string(e.what()).find("sequence.yaml"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("rig.T_body_cam"), std::string::npos) << e.what();
    }
  }
}

TEST_F(VioReport, BadMessageOrExtrinsicColumnsGiveLocatedErrors) {
  RunSpec r = spec();
  r.write_message = true;
  r.write_extrinsic = true;
  const std::size_t j = frameIndex(r.init_ns) + 3;  // a tracking frame
  const int line = static_cast<int>(j) + 2;         // after the header (line 1)
  // A fresh run with fields of frame j's row replaced (ex_px is column 20, ex_qx 23, message 27).
  auto edited = [&](const std::string& name, const std::vector<std::pair<std::size_t, std::string>>& fields) {
    SyntheticRun::write(r, dir_ / name);
    std::istringstream in(slurp(dir_ / name / "frames.csv"));
    std::string row;
    for (int n = 0; n < line; ++n) std::getline(in, row);
    std::vector<std::string> f;
    std::stringstream ss(row);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    EXPECT_EQ(f.size(), 28u);
    for (const auto& [col, text] : fields) f.at(col) = text;
    std::string out;
    for (std::size_t k = 0; k < f.size(); ++k) out += (k ? "," : "") + f[k];
    editLine(dir_ / name / "frames.csv", line, out);
  };
  const std::string at = "/frames.csv: line " + std::to_string(line) + ": ";
  edited("a", {{23, "x"}});
  EXPECT_NE(errorOf("a").find(run("a") + at + "column 'ex_qx': expected a finite number or nan, got 'x'"),
            std::string::npos)
      << errorOf("a");
  edited("b", {{23, "0"}, {24, "0"}, {25, "0"}, {26, "2"}});
  EXPECT_NE(errorOf("b").find(run("b") + at +
                              "columns 'ex_qx,ex_qy,ex_qz,ex_qw': expected a unit quaternion, got norm 2"),
            std::string::npos)
      << errorOf("b");
  edited("c", {{20, "nan"}, {21, "nan"}, {22, "nan"}});
  EXPECT_NE(errorOf("c").find(run("c") + at +
                              "columns 'ex_px,ex_py,ex_pz,ex_qx,ex_qy,ex_qz,ex_qw': expected 7 "
                              "numbers (the frame's T_body_cam) or 7 nan (no state), got 4 numbers"),
            std::string::npos)
      << errorOf("c");
  // A message with a comma in it (a writer that did not replace it): one column too many.
  edited("d", {{27, "too few features, 12"}});
  EXPECT_NE(errorOf("d").find(run("d") + at +
                              "expected 28 comma-separated columns as in the header on line 1, got 29"),
            std::string::npos)
      << errorOf("d");
  // An empty message where it is not the last column ("-" says "nothing").
  {
    edited("e", {{27, ""}});
    std::istringstream in(slurp(dir_ / "e/frames.csv"));
    std::ostringstream out;
    for (std::string l; std::getline(in, l);) out << l << (l.front() == '#' ? ",cpu_pct" : ",12") << "\n";
    std::ofstream(dir_ / "e/frames.csv") << out.str();
  }
  EXPECT_NE(errorOf("e").find(run("e") + at +
                              "column 'message': expected a text ('-' when there is none), got an "
                              "empty field"),
            std::string::npos)
      << errorOf("e");
}

TEST(VioReportOptionsTest, ValidateNamesTheField) {
  VioReportOptions o;
  EXPECT_NO_THROW(o.validate());
  o.scale_window_s = 0;
  try {
    o.validate();
    ADD_FAILURE();
  } catch (const EvalError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("VioReportOptions.scale_window_s:", 0), 0u) << e.what();
  }
  o = VioReportOptions();
  o.trajectory.rpe_tolerance = 2;
  try {
    o.validate();
    ADD_FAILURE();
  } catch (const EvalError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("VioReportOptions.trajectory.rpe_tolerance:", 0), 0u) << e.what();
  }
  o = VioReportOptions();
  o.ex_rot_converged_deg = -1;
  try {
    o.validate();
    ADD_FAILURE();
  } catch (const EvalError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("VioReportOptions.ex_rot_converged_deg:", 0), 0u) << e.what();
  }
}

}  // namespace
}  // namespace palsim::eval
