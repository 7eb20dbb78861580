// TUM / EuRoC trajectory readers, detection and the TUM writer: exact time, validation messages,
// the real EuRoC V2_01_easy ground truth, and a bit-exact write -> read round trip.
#include "trajectories/trajectory_io.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

namespace palsim::trajectories {
namespace {

namespace fs = std::filesystem;

class TempDir {
 public:
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() / ("palsim_trajio_" + std::to_string(::getpid()) + "_" +
                                        info->test_suite_name() + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  ~TempDir() {
    std::error_code ignored;
    fs::remove_all(dir_, ignored);
  }
  std::string write(const std::string& name, const std::string& content) const {
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary) << content;
    return p.string();
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

 private:
  fs::path dir_;
};

// The TrajectoryError message of fn(), or "" when it does not throw.
template <class Fn>
std::string errorOf(Fn&& fn) {
  try {
    fn();
  } catch (const TrajectoryError& e) {
    return e.what();
  }
  return "";
}

#define EXPECT_CONTAINS(haystack, needle)                          \
  EXPECT_NE(std::string(haystack).find(needle), std::string::npos) \
      << "'" << (haystack) << "' lacks '" << (needle) << "'"

TEST(SecondsToNs, ExactDecimalConversion) {
  std::int64_t t = 0;
  ASSERT_TRUE(parseSecondsToNs("1403636579.763555527", &t));
  EXPECT_EQ(t, 1403636579763555527);  // a double holds only ~16 digits: ...763555584
  const std::pair<const char*, std::int64_t> cases[] = {
      {"0", 0},
      {"12", 12'000'000'000},
      {"+12.", 12'000'000'000},
      {".5", 500'000'000},
      {"-0.5", -500'000'000},
      {"1.4e9", 1'400'000'000'000'000'000},
      {"1403636579763555527e-9", 1403636579763555527},
      {"2.5E-3", 2'500'000},
      {"0.0000000005", 1},  // half a nanosecond rounds away from zero
      {"-0.0000000005", -1},
      {"0.00000000049999", 0},
      {"0.0000000014999", 1},
      {"1.0000000015", 1'000'000'002},
      {"0.000000000000001", 0},
      {"9223372036.854775807", 9223372036854775807},
  };
  for (const auto& [text, expected] : cases) {
    ASSERT_TRUE(parseSecondsToNs(text, &t)) << text;
    EXPECT_EQ(t, expected) << text;
  }
  for (const char* bad : {"", "-", ".", "abc", "1.2.3", "1e", "1e+", "12s", " 1", "nan", "inf", "0x10",
                          "9223372036.854775808", "1e20", "1403636579763555527"}) {
    EXPECT_FALSE(parseSecondsToNs(bad, &t)) << bad;
  }
}

TEST(SecondsToNs, FormatIsTheInverse) {
  EXPECT_EQ(formatSeconds(0), "0.000000000");
  EXPECT_EQ(formatSeconds(1403636579763555527), "1403636579.763555527");
  EXPECT_EQ(formatSeconds(-1), "-0.000000001");
  EXPECT_EQ(formatSeconds(-1'500'000'000), "-1.500000000");
  for (const std::int64_t t : {std::int64_t{0}, std::int64_t{1}, std::int64_t{-7}, std::int64_t{999'999'999},
                               std::int64_t{1413393325480760576}, std::numeric_limits<std::int64_t>::max()}) {
    std::int64_t back = 0;
    ASSERT_TRUE(parseSecondsToNs(formatSeconds(t), &back)) << t;
    EXPECT_EQ(back, t);
  }
}

TEST(ReadTum, CommentsBlankLinesTabsAndCrlf) {
  TempDir tmp;
  const std::string path =
      tmp.write("traj.tum",
                "# t[s] tx ty tz qx qy qz qw\n"
                "\n"
                "1403636579.763555527 1 2 3 0 0 0 1\r\n"
                "   # indented comment\n"
                "1403636579.813555527\t-1.5 0.25 1e-3\t0 0 0.7071067811865476 0.7071067811865476\n"
                "1403636580 0 0 0 1 0 0 0");  // no final newline
  const PoseList poses = readTumFile(path);
  ASSERT_EQ(poses.size(), 3u);
  EXPECT_EQ(poses[0].t_ns, 1403636579763555527);
  EXPECT_EQ(poses[1].t_ns, 1403636579813555527);
  EXPECT_EQ(poses[2].t_ns, 1403636580000000000);
  EXPECT_EQ(poses[0].p_world_body, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(poses[1].p_world_body, Eigen::Vector3d(-1.5, 0.25, 1e-3));
  // TUM order is qx qy qz qw: line 2 is 90 deg about z, line 3 is 180 deg about x.
  EXPECT_NEAR(poses[1].q_world_body.z(), std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(poses[1].q_world_body.w(), std::sqrt(0.5), 1e-15);
  EXPECT_EQ(poses[2].q_world_body.x(), 1.0);
  EXPECT_EQ(poses[2].q_world_body.w(), 0.0);
}

TEST(ReadTum, SmallQuaternionDeviationsAreNormalised) {
  TempDir tmp;
  const PoseList poses = readTumFile(tmp.write("q.tum", "0 0 0 0 0 0 0.7072 0.7072\n1 0 0 0 0 0 0 1.004\n"));
  ASSERT_EQ(poses.size(), 2u);
  for (const TimedPose& p : poses) EXPECT_NEAR(p.q_world_body.norm(), 1.0, 1e-15);
  EXPECT_NEAR(poses[0].q_world_body.z(), std::sqrt(0.5), 1e-15);
}

TEST(ReadTum, ErrorsNameFileLineAndExpectation) {
  TempDir tmp;
  const std::string head = "# comment\n0 0 0 0 0 0 0 1\n";  // line 3 is the bad one below
  struct Case {
    const char* line;
    const char* expect;
  };
  const Case cases[] = {
      {"1 0 0 0 0 0 1", "expected 8 whitespace-separated columns"},
      {"1 0 0 0 0 0 0 1 5", "got 9"},
      {"1,0,0,0,0,0,0,1", "comma separated?"},
      {"1 0 x 0 0 0 0 1", "expected a number for ty, got 'x'"},
      {"1 0 0 nan 0 0 0 1", "expected a finite number for tz"},
      {"1 0 0 0 0 0 0 inf", "expected a finite number for qw"},
      {"1 0 0 0 0 0 0 1e999", "finite number for qw"},
      {"1 0 0 0 0 0 0 1.1", "expected a unit quaternion (TUM order qx qy qz qw), got norm 1.1"},
      {"1 0 0 0 0 0 0 0", "got norm 0"},
      {"0 0 0 0 0 0 0 1", "stamps must increase strictly"},
      {"-1 0 0 0 0 0 0 1", "after the previous pose's 0.000000000 s, got -1.000000000 s"},
      {"1s 0 0 0 0 0 0 1", "expected a time stamp in seconds, got '1s'"},
      {"1413393213480760576 0 0 0 0 0 0 1", "is it a nanosecond stamp?"},
  };
  for (const Case& c : cases) {
    const std::string path = tmp.write("bad.tum", head + c.line + "\n");
    const std::string msg = errorOf([&] { readTumFile(path); });
    EXPECT_CONTAINS(msg, path + ": line 3: ");
    EXPECT_CONTAINS(msg, c.expect);
  }
  const std::string empty = tmp.write("empty.tum", "# nothing\n\n");
  EXPECT_CONTAINS(errorOf([&] { readTumFile(empty); }), empty + ": contains no poses");
  const std::string missing = tmp.path("missing.tum");
  EXPECT_CONTAINS(errorOf([&] { readTumFile(missing); }), missing + ": cannot open the file");
}

TEST(ReadEuroc, ColumnOrderAndExtraColumns) {
  TempDir tmp;
  const std::string path =
      tmp.write("data.csv",
                "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], "
                "q_RS_y [], q_RS_z []\n"
                "1403636579763555527,1,2,3,0,1,0,0,9,9,9\r\n"
                "1403636579768555527, 4, 5, 6, 0.7071067811865476, 0, 0, 0.7071067811865476\n");
  const PoseList poses = readEurocGroundTruth(path);
  ASSERT_EQ(poses.size(), 2u);
  EXPECT_EQ(poses[0].t_ns, 1403636579763555527);
  EXPECT_EQ(poses[1].t_ns, 1403636579768555527);
  EXPECT_EQ(poses[0].p_world_body, Eigen::Vector3d(1, 2, 3));
  EXPECT_EQ(poses[1].p_world_body, Eigen::Vector3d(4, 5, 6));
  // EuRoC order is qw qx qy qz.
  EXPECT_EQ(poses[0].q_world_body.x(), 1.0);
  EXPECT_EQ(poses[0].q_world_body.w(), 0.0);
  EXPECT_NEAR(poses[1].q_world_body.w(), std::sqrt(0.5), 1e-15);
  EXPECT_NEAR(poses[1].q_world_body.z(), std::sqrt(0.5), 1e-15);
  // A header without '#'.
  const PoseList bare =
      readEurocGroundTruth(tmp.write("bare.csv", "timestamp,x,y,z,qw,qx,qy,qz\n5,0,0,0,1,0,0,0\n"));
  ASSERT_EQ(bare.size(), 1u);
  EXPECT_EQ(bare[0].t_ns, 5);
}

TEST(ReadEuroc, Errors) {
  TempDir tmp;
  const std::string head = "#timestamp,x,y,z,qw,qx,qy,qz\n100,0,0,0,1,0,0,0\n";
  struct Case {
    const char* line;
    const char* expect;
  };
  const Case cases[] = {
      {"200,0,0,0,1,0,0", "expected at least 8 comma-separated columns"},
      {"200.5,0,0,0,1,0,0,0", "expected an integer time stamp in nanoseconds, got '200.5'"},
      {"200,0,,0,1,0,0,0", "expected a number for p_y, got ''"},
      {"200,0,0,0,2,0,0,0", "expected a unit quaternion (EuRoC order qw qx qy qz)"},
      {"100,0,0,0,1,0,0,0", "stamps must increase strictly"},
      {"200,0,0,0,1,0,0,-nan", "finite number for q_z"},
  };
  for (const Case& c : cases) {
    const std::string path = tmp.write("bad.csv", head + c.line + "\n");
    const std::string msg = errorOf([&] { readEurocGroundTruth(path); });
    EXPECT_CONTAINS(msg, path + ": line 3: ");
    EXPECT_CONTAINS(msg, c.expect);
  }
}

TEST(ReadEuroc, RealV201EasyGroundTruth) {
  const std::string path = PALSIM_TESTDATA_DIR "/trajectories/euroc_V2_01_easy_groundtruth.csv";
  if (!fs::exists(path)) GTEST_SKIP() << path << " is not available";
  const PoseList poses = readEurocGroundTruth(path);
  ASSERT_EQ(poses.size(), 22401u);
  EXPECT_EQ(poses.front().t_ns, 1413393213480760576);
  EXPECT_EQ(poses.back().t_ns, 1413393325480760576);
  EXPECT_EQ(poses.front().p_world_body, Eigen::Vector3d(-1.076119, 0.492468, 1.329941));
  const Eigen::Quaterniond q0 = Eigen::Quaterniond(0.606377, -0.005788, -0.795108, 0.008771).normalized();
  EXPECT_NEAR(poses.front().q_world_body.angularDistance(q0), 0.0, 1e-12);
  EXPECT_EQ(poses.back().p_world_body, Eigen::Vector3d(-2.908331, -0.450494, 0.955040));
  // Detection by content reads it the same way.
  const PoseList detected = readTrajectoryFile(path);
  ASSERT_EQ(detected.size(), poses.size());
  EXPECT_EQ(detected.back().t_ns, poses.back().t_ns);
}

TEST(ReadTrajectoryFile, DetectsTheFormat) {
  TempDir tmp;
  // TUM.
  const PoseList tum =
      readTrajectoryFile(tmp.write("a.txt", "# t tx ty tz qx qy qz qw\n1.5 1 2 3 0 0 0 1\n"));
  ASSERT_EQ(tum.size(), 1u);
  EXPECT_EQ(tum[0].t_ns, 1'500'000'000);
  // EuRoC by its header, and by commas alone.
  const PoseList euroc =
      readTrajectoryFile(tmp.write("b.txt", "#timestamp, x, y, z, qw, qx, qy, qz\n7,1,2,3,0,1,0,0\n"));
  ASSERT_EQ(euroc.size(), 1u);
  EXPECT_EQ(euroc[0].t_ns, 7);
  EXPECT_EQ(euroc[0].q_world_body.x(), 1.0);
  const PoseList commas = readTrajectoryFile(tmp.write("c.txt", "\n7,1,2,3,0,1,0,0\n"));
  ASSERT_EQ(commas.size(), 1u);
  EXPECT_EQ(commas[0].q_world_body.x(), 1.0);
  // TUM layout with nanosecond stamps (as ORB-SLAM3 writes its EuRoC results).
  const PoseList ns = readTrajectoryFile(tmp.write("d.txt", "1403636579763555527.000000 1 2 3 1 0 0 0\n"));
  ASSERT_EQ(ns.size(), 1u);
  EXPECT_EQ(ns[0].t_ns, 1403636579763555527);
  EXPECT_EQ(ns[0].q_world_body.x(), 1.0);
  // A generated sequence folder.
  fs::create_directories(tmp.path("seq"));
  tmp.write("seq/groundtruth.tum", "2 0 0 0 0 0 0 1\n3 1 0 0 0 0 0 1\n");
  EXPECT_EQ(readTrajectoryFile(tmp.path("seq")).size(), 2u);
  // A EuRoC/ASL folder without groundtruth.tum.
  fs::create_directories(tmp.path("asl/mav0/state_groundtruth_estimate0"));
  tmp.write("asl/mav0/state_groundtruth_estimate0/data.csv",
            "#timestamp\n1,0,0,0,1,0,0,0\n2,0,0,0,1,0,0,0\n3,0,0,0,1,0,0,0\n");
  EXPECT_EQ(readTrajectoryFile(tmp.path("asl")).size(), 3u);
  fs::create_directories(tmp.path("emptydir"));
  EXPECT_CONTAINS(errorOf([&] { readTrajectoryFile(tmp.path("emptydir")); }), "without groundtruth.tum");
  EXPECT_CONTAINS(errorOf([&] { readTumFile(tmp.path("emptydir")); }), "is a directory");
}

TEST(WriteTum, RoundTripIsBitExact) {
  TempDir tmp;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-100, 100);
  PoseList poses;
  std::int64_t t = 1403636579763555527;
  for (int i = 0; i < 200; ++i) {
    TimedPose p;
    p.t_ns = t;
    t += 1 + static_cast<std::int64_t>(rng() % 50'000'000);
    p.p_world_body = {u(rng), u(rng) * 1e-7, u(rng) * 1e5};
    p.q_world_body = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized();
    poses.push_back(p);
  }
  poses[3].t_ns = poses[2].t_ns + 1;  // 1 ns apart
  const std::string path = tmp.path("out.tum");
  writeTum(path, poses);
  EXPECT_FALSE(fs::exists(path + ".tmp"));
  std::ifstream in(path);
  std::string first_line;
  std::getline(in, first_line);
  EXPECT_EQ(first_line, "# t[s] tx ty tz qx qy qz qw");
  const PoseList back = readTumFile(path);
  ASSERT_EQ(back.size(), poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) {
    EXPECT_EQ(back[i].t_ns, poses[i].t_ns) << i;
    EXPECT_EQ(back[i].p_world_body, poses[i].p_world_body) << i;
    EXPECT_NEAR((back[i].q_world_body.coeffs() - poses[i].q_world_body.coeffs()).norm(), 0.0, 1e-15) << i;
  }
  EXPECT_EQ(readTrajectoryFile(path).size(), poses.size());
}

TEST(WriteTum, RefusesWhatCannotBeReadBack) {
  TempDir tmp;
  PoseList poses(2);
  poses[0].t_ns = 5;
  poses[1].t_ns = 5;
  const std::string path = tmp.path("out.tum");
  EXPECT_CONTAINS(errorOf([&] { writeTum(path, poses); }), "does not come after the previous one");
  poses[1].t_ns = 6;
  poses[1].p_world_body.x() = std::nan("");
  EXPECT_CONTAINS(errorOf([&] { writeTum(path, poses); }), "pose 1 is not finite");
  EXPECT_FALSE(fs::exists(path));
  const std::string no_dir = tmp.path("no/such/dir/out.tum");
  EXPECT_CONTAINS(errorOf([&] { writeTum(no_dir, PoseList(1)); }), no_dir + ": cannot create");
}

}  // namespace
}  // namespace palsim::trajectories
