// End-to-end tests of `palsim eval` through the real binary (PALSIM_BIN).
#include <gtest/gtest.h>

#include "tests/cli/cli_run.h"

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

#include "trajectories/trajectory_io.h"

namespace {

namespace fs = std::filesystem;
namespace tj = palsim::trajectories;

using palsim::testing::CliRun;
using palsim::testing::lastLine;

CliRun palsim(const std::string& args, bool merge_stderr = true) { return palsim::testing::runPalsim(args, "", merge_stderr); }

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
  for (const char* key : {"GT", "EST", "--align", "posyaw", "sim3", "--json", "--plot", "--max-dt"})
    EXPECT_NE(r.out.find(key), std::string::npos) << key;
}

TEST_F(EvalCli, AFileAgainstItselfIsExactlyZero) {
  const CliRun r = palsim("eval " + path("gt.tum") + " " + path("gt.tum"));
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_EQ(lastLine(r.out), "ATE_m=0 RPEt_pct=0 RPEr_deg_per_m=0") << r.out;
  for (const char* key :
       {"matched poses     800", "posyaw", "ATE [m]", "RPEt [%]", "RPEr [deg/m]", "10.0 %", "50.0 %"})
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
  std::ifstream p(png, std::ios::binary);
  std::array<char, 8> magic{};
  p.read(magic.data(), magic.size());
  EXPECT_EQ(std::string(magic.data(), 8), std::string("\x89PNG\r\n\x1a\n", 8));
  EXPECT_GT(fs::file_size(png), 10'000u);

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

}  // namespace
