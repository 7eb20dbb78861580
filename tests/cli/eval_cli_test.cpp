// End-to-end tests of `palsim eval` through the real binary (PALSIM_BIN).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "tests/cli/cli_run.h"
#include "tests/eval/synthetic_vio_run.h"
#include "tests/test_files.h"
#include "trajectories/trajectory_io.h"

namespace {

namespace fs = std::filesystem;
namespace tj = palsim::trajectories;

using palsim::testing::CliRun;
using palsim::testing::lastLine;

CliRun palsim(const std::string& args, bool merge_stderr = true, const std::string& env = "") {
  return palsim::testing::runPalsim(args, "", merge_stderr, env);
}

// The three numbers of "ATE_m=<v> RPEt_pct=<v> RPEr_deg_per_m=<v>"; NaN when absent.
std::array<double, 3> summary(const std::string& out) {
  std::array<double, 3> v{NAN, NAN, NAN};
  std::sscanf(lastLine(out).c_str(), "ATE_m=%lf RPEt_pct=%lf RPEr_deg_per_m=%lf", &v[0], &v[1], &v[2]);
  return v;
}

// A 40 s, 20 Hz 3-D trajectory with changing orientation.
tj::PoseList trajectory() {
  tj::PoseList poses;
  for (int k = 0; k < 800; ++k) {
    const double t = 0.05 * k;
    tj::TimedPose p;
    p.t_ns = 1403636579763555527 + 50'000'000LL * k;
    p.p_world_body = {2 * std::cos(0.3 * t) + 0.1 * t, 1.5 * std::sin(0.25 * t), 1 + 0.3 * std::sin(0.2 * t)};
    p.q_world_body = Eigen::Quaterniond(Eigen::AngleAxisd(0.3 * t, Eigen::Vector3d::UnitZ())) *
                     Eigen::Quaterniond(Eigen::AngleAxisd(0.2 * std::sin(t), Eigen::Vector3d::UnitX()));
    poses.push_back(p);
  }
  return poses;
}

class EvalCli : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("palsim_eval_cli_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    gt_ = trajectory();
    tj::writeTum(path("gt.tum"), gt_);
  }
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(dir_, ignored);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  fs::path dir_;
  tj::PoseList gt_;
};

TEST_F(EvalCli, HelpNamesTheOptions) {
  const CliRun r = palsim("eval --help");
  EXPECT_EQ(r.exit_code, 0) << r.out;
  for (const char* key : {"GT", "EST", "--align", "posyaw", "sim3", "--json", "--plot", "--max-dt",
                          "--est-clock", "camera", "--td"})
    EXPECT_NE(r.out.find(key), std::string::npos) << key;
}

TEST_F(EvalCli, AFileAgainstItselfIsExactlyZero) {
  const CliRun r = palsim("eval " + path("gt.tum") + " " + path("gt.tum"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(lastLine(r.out), "ATE_m=0 RPEt_pct=0 RPEr_deg_per_m=0") << r.out;
  for (const char* key :
       {"matched poses     800", "posyaw", "ATE [m]", "RPEt [%]", "RPEr [deg/m]", "10.0 %", "50.0 %",
        "all pairs pooled", "mean of the per-length means", "estimate clock    imu"})
    EXPECT_NE(r.out.find(key), std::string::npos) << key << "\n" << r.out;
}

TEST_F(EvalCli, PosYawRemovesAShiftAndYawNoneDoesNot) {
  tj::PoseList est = gt_;
  const Eigen::Quaterniond yaw(Eigen::AngleAxisd(-1.1, Eigen::Vector3d::UnitZ()));
  for (tj::TimedPose& p : est) {
    p.p_world_body = yaw * p.p_world_body + Eigen::Vector3d(5, -3, 0.4);
    p.q_world_body = yaw * p.q_world_body;
  }
  tj::writeTum(path("est.tum"), est);
  const CliRun posyaw = palsim("eval " + path("gt.tum") + " " + path("est.tum") + " --align posyaw");
  ASSERT_EQ(posyaw.exit_code, 0) << posyaw.out;
  const auto a = summary(posyaw.out);
  EXPECT_LT(a[0], 1e-9) << posyaw.out;
  EXPECT_LT(a[1], 1e-9);
  EXPECT_LT(a[2], 1e-9);
  const CliRun none = palsim("eval " + path("gt.tum") + " " + path("est.tum") + " --align none");
  ASSERT_EQ(none.exit_code, 0) << none.out;
  const auto b = summary(none.out);
  EXPECT_GT(b[0], 3.0) << none.out;
  EXPECT_LT(b[1], 1e-9);  // RPE does not see a rigid transform
}

TEST_F(EvalCli, JsonAndPlot) {
  tj::PoseList est = gt_;
  for (std::size_t k = 0; k < est.size(); ++k) est[k].p_world_body *= 1.02;
  tj::writeTum(path("est.tum"), est);
  const std::string json = path("report.json"), png = path("plot.png");
  const CliRun r = palsim("eval " + path("gt.tum") + " " + path("est.tum") + " --align sim3 --json " + json +
                          " --plot " + png);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_FALSE(fs::exists(json + ".tmp"));
  EXPECT_FALSE(fs::exists(png + ".tmp"));
  std::ifstream in(json);
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j.at("alignment"), "sim3");
  EXPECT_EQ(j.at("gt_poses"), 800);
  EXPECT_EQ(j.at("est_poses"), 800);
  EXPECT_EQ(j.at("matched_poses"), 800);
  EXPECT_NEAR(j.at("S_gt_est").at("scale").get<double>(), 1 / 1.02, 1e-12);
  EXPECT_LT(j.at("ate_m").at("rmse").get<double>(), 1e-9);
  ASSERT_EQ(j.at("rpe").size(), 5u);
  EXPECT_NEAR(j.at("rpe")[0].at("fraction").get<double>(), 0.1, 1e-15);
  EXPECT_GT(j.at("rpe")[4].at("count").get<int>(), 100);
  EXPECT_NEAR(j.at("rpe")[4].at("length_m").get<double>(), 0.5 * j.at("gt_path_length_m").get<double>(),
              1e-9);
  const auto s = summary(r.out);
  EXPECT_EQ(j.at("summary").at("ATE_m").get<double>(), j.at("ate_m").at("rmse").get<double>());
  EXPECT_NEAR(j.at("summary").at("ATE_m").get<double>(), s[0], 1e-5 * std::abs(s[0]));
  EXPECT_NEAR(j.at("rpe_t_pct").get<double>(), s[1], 1e-5 * std::abs(s[1]) + 1e-12);
  // The headline is the pooled mean; the mean of the per-length means is kept beside it.
  EXPECT_EQ(j.at("rpe_t_pct").get<double>(), j.at("rpe_pooled").at("trans_pct").at("mean").get<double>());
  std::size_t pairs = 0;
  for (const auto& row : j.at("rpe")) pairs += row.at("count").get<std::size_t>();
  EXPECT_EQ(j.at("rpe_pooled").at("trans_pct").at("count").get<std::size_t>(), pairs);
  EXPECT_TRUE(j.contains("rpe_t_pct_length_mean"));
  EXPECT_TRUE(j.contains("rpe_r_deg_per_m_length_mean"));
  EXPECT_EQ(j.at("est_clock"), "imu");
  EXPECT_EQ(j.at("est_time_offset_s").get<double>(), 0.0);
  EXPECT_EQ(j.at("gt_path_length_m").get<double>(), j.at("matched_gt_path_length_m").get<double>());
  std::ifstream p(png, std::ios::binary);
  std::array<char, 8> magic{};
  p.read(magic.data(), magic.size());
  EXPECT_EQ(std::string(magic.data(), 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_GT(fs::file_size(png), 10'000u);
  // What the picture is drawn from: per matched pose its time from the first ground-truth stamp and
  // both positions, per length every pair's error.
  const auto& per_pose = j.at("per_pose");
  EXPECT_EQ(per_pose.at("t0_ns").get<std::int64_t>(), gt_.front().t_ns);
  ASSERT_EQ(per_pose.at("t_s").size(), 800u);
  EXPECT_EQ(per_pose.at("t_s")[0].get<double>(), 0.0);
  EXPECT_NEAR(per_pose.at("t_s")[799].get<double>(), 39.95, 1e-9);
  EXPECT_NEAR(per_pose.at("gt_p_m")[10][0].get<double>(), gt_[10].p_world_body.x(), 1e-12);
  EXPECT_NEAR(per_pose.at("est_aligned_p_m")[10][1].get<double>(), gt_[10].p_world_body.y(), 1e-9);
  EXPECT_EQ(per_pose.at("ate_err_m").size(), 800u);
  for (const auto& row : j.at("rpe")) {
    EXPECT_EQ(row.at("pairs_trans_pct").size(), row.at("count").get<std::size_t>());
    EXPECT_EQ(row.at("pairs_rot_deg_per_m").size(), row.at("count").get<std::size_t>());
  }
  // Drawn again: the same bytes.
  const std::string png2 = path("plot2.png");
  ASSERT_EQ(palsim("eval " + path("gt.tum") + " " + path("est.tum") + " --align sim3 --plot " + png2).exit_code, 0);
  EXPECT_EQ(palsim::testing::readFile(png2), palsim::testing::readFile(png));
  // Without the plotting script (a data dir that lacks it): a clear error, neither file written.
  const CliRun no_script = palsim("eval " + path("gt.tum") + " " + path("est.tum") + " --json " + path("j2.json") +
                                  " --plot " + path("p3.png"), true, "PALSIM_DATA_DIR=" + path("empty"));
  EXPECT_EQ(no_script.exit_code, 1) << no_script.out;
  EXPECT_NE(no_script.out.find(path("empty") + "/tools/plots/palsim_plots.py: the plotting script is not there"),
            std::string::npos)
      << no_script.out;
  EXPECT_FALSE(fs::exists(path("j2.json")));
  EXPECT_FALSE(fs::exists(path("p3.png")));

  // Without alignment the 2 % scale error shows in RPEt; the straight-line prediction of 2 % is an
  // upper bound on a curved path (|p_j - p_i| <= path distance).
  const CliRun none = palsim("eval " + path("gt.tum") + " " + path("est.tum") + " --align none");
  ASSERT_EQ(none.exit_code, 0) << none.out;
  const auto n = summary(none.out);
  EXPECT_GT(n[1], 1.0);
  EXPECT_LE(n[1], 2.0 + 1e-9);
}

TEST_F(EvalCli, GroundTruthAsSequenceFolderOrEurocCsv) {
  fs::create_directories(path("seq"));
  fs::copy_file(path("gt.tum"), path("seq/groundtruth.tum"));
  const CliRun dir = palsim("eval " + path("seq") + " " + path("gt.tum"));
  ASSERT_EQ(dir.exit_code, 0) << dir.out;
  EXPECT_EQ(lastLine(dir.out), "ATE_m=0 RPEt_pct=0 RPEr_deg_per_m=0");

  std::ofstream csv(path("data.csv"));
  csv << "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z []\n";
  csv.precision(17);
  for (const tj::TimedPose& p : gt_) {
    const Eigen::Quaterniond& q = p.q_world_body;
    csv << p.t_ns << "," << p.p_world_body.x() << "," << p.p_world_body.y() << "," << p.p_world_body.z()
        << "," << q.w() << "," << q.x() << "," << q.y() << "," << q.z() << "\n";
  }
  csv.close();
  const CliRun euroc = palsim("eval " + path("data.csv") + " " + path("gt.tum"));
  ASSERT_EQ(euroc.exit_code, 0) << euroc.out;
  EXPECT_LT(summary(euroc.out)[0], 1e-12) << euroc.out;
}

TEST_F(EvalCli, MaxDtWidensTheAssociation) {
  tj::PoseList est = gt_;
  // Halfway between the 20 Hz ground-truth stamps: 25 ms from both, no match within 20 ms.
  for (tj::TimedPose& p : est) p.t_ns += 25'000'000;
  tj::writeTum(path("late.tum"), est);
  const CliRun tight = palsim("eval " + path("gt.tum") + " " + path("late.tum"));
  EXPECT_EQ(tight.exit_code, 1) << tight.out;
  EXPECT_NE(tight.out.find("within 0.02 s"), std::string::npos) << tight.out;
  const CliRun wide = palsim("eval " + path("gt.tum") + " " + path("late.tum") + " --max-dt 0.03");
  ASSERT_EQ(wide.exit_code, 0) << wide.out;
  EXPECT_NE(wide.out.find("matched poses     800"), std::string::npos) << wide.out;
}

// A 200 Hz ground truth and a 20 Hz estimate at its exact poses, stamped on the camera clock by an
// estimator like LF-VIO: t_cam = t_imu - td with td = -8 ms (2 ms off the 5 ms ground-truth grid).
class EvalCliClock : public EvalCli {
 protected:
  void SetUp() override {
    EvalCli::SetUp();
    tj::PoseList gt200, cam;
    for (int k = 0; k < 4000; ++k) {
      const double t = 0.005 * k;
      tj::TimedPose p;
      p.t_ns = 1'000'000'000 + 5'000'000LL * k;
      p.p_world_body = {2 * std::cos(0.3 * t) + 0.1 * t, 1.5 * std::sin(0.25 * t),
                        1 + 0.3 * std::sin(0.2 * t)};
      p.q_world_body = Eigen::Quaterniond(Eigen::AngleAxisd(0.3 * t, Eigen::Vector3d::UnitZ()));
      gt200.push_back(p);
      if (k >= 200 && k % 10 == 0 && k < 3900) {
        p.t_ns += 8'000'000;  // t_cam = t_imu - td
        cam.push_back(p);
      }
    }
    tj::writeTum(path("gt200.tum"), gt200);
    tj::writeTum(path("cam.tum"), cam);
    fs::create_directories(path("seq"));
    tj::writeTum(path("seq/groundtruth.tum"), gt200);
    std::ofstream(path("seq/sequence.yaml")) << "name: clock_test\nrig:\n  td_s: -0.008\n";
  }
};

TEST_F(EvalCliClock, CameraClockEstimateIsShiftedByTd) {
  // Unshifted, every pose is compared with the ground truth 10 ms later: a few mm of error.
  const CliRun imu = palsim("eval " + path("gt200.tum") + " " + path("cam.tum"));
  ASSERT_EQ(imu.exit_code, 0) << imu.out;
  EXPECT_GT(summary(imu.out)[0], 1e-3) << imu.out;
  // Shifted by --td: exact.
  const CliRun given =
      palsim("eval " + path("gt200.tum") + " " + path("cam.tum") + " --est-clock camera --td -0.008");
  ASSERT_EQ(given.exit_code, 0) << given.out;
  EXPECT_EQ(lastLine(given.out), "ATE_m=0 RPEt_pct=0 RPEr_deg_per_m=0") << given.out;
  EXPECT_NE(given.out.find("estimate clock    camera: stamps + td = -0.008 s (--td)"), std::string::npos)
      << given.out;
  // td from the sequence: the folder, or its groundtruth.tum.
  for (const std::string& gt : {path("seq"), path("seq/groundtruth.tum")}) {
    const std::string json = path("clock.json");
    const CliRun seq = palsim("eval " + gt + " " + path("cam.tum") + " --est-clock camera --json " + json);
    ASSERT_EQ(seq.exit_code, 0) << seq.out;
    EXPECT_EQ(lastLine(seq.out), "ATE_m=0 RPEt_pct=0 RPEr_deg_per_m=0") << seq.out;
    EXPECT_NE(seq.out.find("sequence.yaml (rig.td_s)"), std::string::npos) << seq.out;
    std::ifstream in(json);
    const auto j = nlohmann::json::parse(in);
    EXPECT_EQ(j.at("est_clock"), "camera");
    EXPECT_EQ(j.at("td_s").get<double>(), -0.008);
    EXPECT_NEAR(j.at("est_time_offset_s").get<double>(), -0.008, 1e-15);
  }
  // --td wins over the sequence's.
  const CliRun wrong_td =
      palsim("eval " + path("seq") + " " + path("cam.tum") + " --est-clock camera --td 0.002");
  ASSERT_EQ(wrong_td.exit_code, 0) << wrong_td.out;
  EXPECT_GT(summary(wrong_td.out)[0], 1e-3) << wrong_td.out;
}

TEST_F(EvalCliClock, CameraClockWithoutATdIsAnError) {
  const CliRun none = palsim("eval " + path("gt200.tum") + " " + path("cam.tum") + " --est-clock camera");
  EXPECT_EQ(none.exit_code, 1) << none.out;
  EXPECT_NE(none.out.find("--est-clock camera: no camera-IMU offset td known for " + path("gt200.tum")),
            std::string::npos)
      << none.out;
  const CliRun td_with_imu = palsim("eval " + path("gt200.tum") + " " + path("cam.tum") + " --td -0.008");
  EXPECT_EQ(td_with_imu.exit_code, 1) << td_with_imu.out;
  EXPECT_NE(td_with_imu.out.find("--td: only used with --est-clock camera"), std::string::npos)
      << td_with_imu.out;
  EXPECT_NE(palsim("eval " + path("gt200.tum") + " " + path("cam.tum") + " --est-clock image").exit_code, 0);
  std::ofstream(path("seq/sequence.yaml")) << "rig:\n  td_s: soon\n";
  const CliRun bad = palsim("eval " + path("seq") + " " + path("cam.tum") + " --est-clock camera");
  EXPECT_EQ(bad.exit_code, 1) << bad.out;
  EXPECT_NE(bad.out.find(path("seq/sequence.yaml") + ": key 'rig.td_s'"), std::string::npos) << bad.out;
}

TEST_F(EvalCli, BadInputNamesTheFileAndLeavesNoOutput) {
  std::ofstream(path("bad.tum")) << "# t tx ty tz qx qy qz qw\n1 0 0 0 0 0 0 1\n2 0 0 zero 0 0 0 1\n";
  const std::string json = path("report.json"), png = path("plot.png");
  const CliRun r =
      palsim("eval " + path("gt.tum") + " " + path("bad.tum") + " --json " + json + " --plot " + png);
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_NE(
      r.out.find("palsim: error: " + path("bad.tum") + ": line 3: expected a number for tz, got 'zero'"),
      std::string::npos)
      << r.out;
  EXPECT_FALSE(fs::exists(json));
  EXPECT_FALSE(fs::exists(png));

  const CliRun missing = palsim("eval " + path("nope.tum") + " " + path("gt.tum"));
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.out.find(path("nope.tum") + ": cannot open the file"), std::string::npos) << missing.out;

  // An unwritable output: nothing is left behind, not even the other file.
  const CliRun unwritable = palsim("eval " + path("gt.tum") + " " + path("gt.tum") + " --plot " + png +
                                   " --json " + path("no/dir/r.json"));
  EXPECT_EQ(unwritable.exit_code, 1) << unwritable.out;
  EXPECT_NE(unwritable.out.find(path("no/dir/r.json") + ": cannot create"), std::string::npos)
      << unwritable.out;
  EXPECT_FALSE(fs::exists(png));
  EXPECT_FALSE(fs::exists(png + ".tmp"));

  EXPECT_NE(palsim("eval " + path("gt.tum") + " " + path("gt.tum") + " --align yaw").exit_code, 0);
  const CliRun neg = palsim("eval " + path("gt.tum") + " " + path("gt.tum") + " --max-dt -1");
  EXPECT_EQ(neg.exit_code, 1);
  EXPECT_NE(neg.out.find("--max-dt"), std::string::npos) << neg.out;
}

// `palsim eval-vio SEQ RUN_DIR`: a run made from an analytic truth (tests/eval/synthetic_vio_run.h)
// with its world turned by 30 deg and shifted, which posyaw removes.
class EvalVioCli : public EvalCli {
 protected:
  void SetUp() override {
    EvalCli::SetUp();
    palsim::testing::SyntheticTruth::write(path("vseq"));
    run_.init_ns = palsim::testing::SyntheticTruth::firstMotionNs() + 1'800'000'000;
    run_.R_world = Eigen::AngleAxisd(0.5236, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    run_.t_world = {1, 2, 0.3};
    palsim::testing::SyntheticRun::write(run_, path("run"));
  }
  palsim::testing::RunSpec run_;
};

TEST_F(EvalVioCli, PrintsTheTableAndTheSummaryLastAndWritesTheReport) {
  const CliRun r = palsim("eval-vio " + path("vseq") + " " + path("run"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const std::string last = lastLine(r.out);
  EXPECT_EQ(last.rfind("ATE_m=", 0), 0u) << last;
  const auto s = summary(r.out);
  EXPECT_LT(s[0], 1e-9) << last;
  EXPECT_LT(s[1], 1e-6) << last;
  for (const char* key :
       {" init_s=1.8 ", " grav_err_deg=", " scale_err_pct=", " inits=1 failures=0 ", " ms_total_mean="})
    EXPECT_NE(last.find(key), std::string::npos) << key << "\n" << last;
  for (const char* key :
       {"initialization (init.csv)", "frames (frames.csv)", "all pairs pooled", "first motion"})
    EXPECT_NE(r.out.find(key), std::string::npos) << key << "\n" << r.out;
  for (const char* f : {"index.html", "report.json", "trajectory.png", "rpe.png", "biases.png", "errors.png",
                        "features.png", "timing.png"})
    EXPECT_TRUE(fs::exists(path("run/report/") + f)) << f;
  std::ifstream in(path("run/report/report.json"));
  const auto j = nlohmann::json::parse(in);
  EXPECT_NEAR(j.at("summary").at("init_s").get<double>(), 1.8, 1e-12);
  // --out elsewhere; a second run replaces the report.
  const CliRun again = palsim("eval-vio " + path("vseq") + " " + path("run") + " --out " + path("rep"));
  ASSERT_EQ(again.exit_code, 0) << again.out;
  EXPECT_EQ(lastLine(again.out), last);
  EXPECT_TRUE(fs::exists(path("rep/index.html")));
  EXPECT_EQ(palsim("eval-vio " + path("vseq") + " " + path("run") + " --out " + path("rep")).exit_code, 0);
  for (const auto& e : fs::directory_iterator(dir_))  // no temporary or previous report left beside it
    EXPECT_TRUE(e.path().filename() == "rep" || e.path().filename().string().rfind("rep.", 0) != 0)
        << e.path();
}

TEST_F(EvalVioCli, BadRunFileNamesItsLineAndWritesNothing) {
  std::ofstream(path("run/frames.csv"), std::ios::app) << "1,2,3\n";
  const CliRun r = palsim("eval-vio " + path("vseq") + " " + path("run"));
  EXPECT_EQ(r.exit_code, 1) << r.out;
  EXPECT_NE(r.out.find("palsim: error: " + path("run/frames.csv") + ": line "), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("expected 20 comma-separated columns"), std::string::npos) << r.out;
  for (const auto& e : fs::directory_iterator(path("run")))
    EXPECT_NE(e.path().filename().string().rfind("report", 0), 0u) << e.path();
  // --out at a folder that is not a report: refused, untouched.
  palsim::testing::SyntheticRun::write(run_, path("run"));
  const CliRun refuse = palsim("eval-vio " + path("vseq") + " " + path("run") + " --out " + path("vseq"));
  EXPECT_EQ(refuse.exit_code, 1) << refuse.out;
  EXPECT_NE(refuse.out.find("is not a report folder"), std::string::npos) << refuse.out;
  EXPECT_TRUE(fs::exists(path("vseq/groundtruth.tum")));
  const CliRun help = palsim("eval-vio --help");
  EXPECT_EQ(help.exit_code, 0);
  for (const char* key : {"SEQ", "RUN_DIR", "--out", "--max-dt"})
    EXPECT_NE(help.out.find(key), std::string::npos) << key;
}

}  // namespace
