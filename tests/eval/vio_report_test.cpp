// Known-answer tests of the VIO ground-truth report (eval/vio_report.h): run folders made from an
// analytic truth with known perturbations (a yaw + translation offset, a 3 % scale, a 2° roll, a
// bias offset, an initialization 0.3 s after the first motion, a failure and re-initialization),
// every score checked against its construction; bad run files give located errors; the report
// folder is written completely or not at all.
#include "eval/vio_report.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>

#include "tests/eval/synthetic_vio_run.h"
#include "tests/test_files.h"

namespace palsim::eval {
namespace {

namespace fs = std::filesystem;
using testing::RunSpec;
using testing::SyntheticRun;
using testing::SyntheticTruth;

constexpr double kDeg = std::numbers::pi / 180;

Eigen::Matrix3d rotZ(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }
Eigen::Matrix3d rotX(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix(); }

/// A frame instant `seconds` after the first motion (the frames are anchored at +0.3 s, 50 ms apart).
std::int64_t frameAfterMotion(double seconds) {
  return SyntheticTruth::firstMotionNs() + std::llround(seconds * 1e9);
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
  r.fail_ns = frameAfterMotion(10.3);
  r.reinit_ns = *r.fail_ns + 1'000'000'000;
  const VioRunScore s = score(r, "fail");
  EXPECT_EQ(s.failures, 1u);
  EXPECT_EQ(s.initializations, 2u);
  ASSERT_EQ(s.inits.size(), 2u);
  EXPECT_EQ(s.inits[1].init, 1);
  EXPECT_NEAR(s.inits[1].time_since_failure_s, 1.0, 1e-12);
  EXPECT_NEAR(s.inits[1].time_to_init_s, 11.3, 1e-12);
  EXPECT_LT(s.inits[1].velocity_err_rms_mps, 1e-9);
  // No pose between the failure and the re-initialization.
  for (const std::int64_t t : s.pose_t_ns) EXPECT_FALSE(t >= *r.fail_ns && t < r.reinit_ns) << t;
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
  const nlohmann::ordered_json j = s.toJson();
  std::size_t k = 0;
  for (const auto& [key, value] : j.at("summary").items()) {
    ASSERT_LT(k, expected.size());
    EXPECT_EQ(key, expected[k++]);
  }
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
  writeVioReport(s, run("bare_report"));
  EXPECT_TRUE(fs::exists(run("bare_report") + "/trajectory.png"));
  EXPECT_FALSE(fs::exists(run("bare_report") + "/biases.png"));
  // An estimate without poses (never initialized) is reported, not an error.
  std::ofstream(run("bare") + "/est.tum") << "# t[s] tx ty tz qx qy qz qw\n";
  const VioRunScore empty = scoreVioRun(seq(), run("bare"));
  EXPECT_FALSE(empty.trajectory_available);
  EXPECT_NE(empty.trajectory_note.find("has no poses"), std::string::npos);
  EXPECT_EQ(empty.summaryLine().rfind("ATE_m=nan RPEt_pct=nan RPEr_deg_per_m=nan", 0), 0u)
      << empty.summaryLine();
  EXPECT_NO_THROW(writeVioReport(empty, run("empty_report")));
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
  writeVioReport(s, out);
  for (const char* f : {"index.html", "report.json", "trajectory.png", "biases.png", "errors.png",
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
  for (const char* f : {"trajectory.png", "biases.png", "errors.png", "features.png", "timing.png"})
    EXPECT_NE(h.find(std::string("src=\"") + f + "\""), std::string::npos) << f;
  std::ifstream js(out + "/report.json");
  const auto j = nlohmann::json::parse(js);
  EXPECT_EQ(j.at("summary").at("inits").get<int>(), 1);
  // Written again: replaced, no temporaries left.
  std::ofstream(out + "/stale.txt") << "old";
  writeVioReport(s, out);
  EXPECT_FALSE(fs::exists(out + "/stale.txt"));
  for (const auto& e : fs::directory_iterator(run("r")))  // no temporary or previous folder left
    EXPECT_TRUE(e.path().filename() == "report" || e.path().filename().string().find("report") != 0)
        << e.path();
  // A folder that is not a report is never replaced.
  try {
    writeVioReport(s, run("r"));
    ADD_FAILURE() << "expected an EvalError";
  } catch (const EvalError& e) {
    EXPECT_NE(std::string(e.what()).find("exists and is not a report folder"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::exists(run("r") + "/est.tum"));
  // An output that cannot be created leaves nothing behind.
  std::ofstream(run("file")) << "x";
  EXPECT_THROW(writeVioReport(s, run("file") + "/report"), EvalError);
  EXPECT_FALSE(fs::exists(run("file") + "/report"));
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
}

}  // namespace
}  // namespace palsim::eval
