// End-to-end tests of `palsim camera ...` through the real binary (PALSIM_BIN).
#include <gtest/gtest.h>

#include "tests/cli/cli_run.h"

#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

namespace {

using RunResult = palsim::testing::CliRun;

RunResult run(const std::string& args, const std::string& input = "", bool merge_stderr = true) {
  return palsim::testing::runPalsim(args, input, merge_stderr);
}

TEST(CameraCli, HelpListsTheSubcommands) {
  const RunResult r = run("camera --help");
  EXPECT_EQ(r.exit_code, 0) << r.out;
  for (const char* sub : {"info", "mask", "project", "unproject"}) EXPECT_NE(r.out.find(sub), std::string::npos);
}

TEST(CameraCli, InfoJsonOfTheBuiltInPal) {
  const RunResult r = run("camera info --json", "", false);
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j.at("model"), "scaramuzza");
  EXPECT_EQ(j.at("width"), 1280);
  EXPECT_EQ(j.at("height"), 960);
  EXPECT_NEAR(j.at("theta_min_deg").get<double>(), 38.1, 0.1);
  EXPECT_NEAR(j.at("theta_max_deg").get<double>(), 116.8, 0.1);
  EXPECT_NEAR(j.at("radius_at_90deg_px").get<double>(), 377, 1);
  EXPECT_NEAR(j.at("negative_plane_share").get<double>(), 0.48, 0.02);
  EXPECT_NEAR(j.at("inner_edge").at("radius_px").get<double>(), 160, 0.5);
  EXPECT_NEAR(j.at("outer_edge").at("radius_px").get<double>(), 500, 0.5);
}

TEST(CameraCli, InfoTableNamesEveryFigure) {
  const RunResult r = run("camera info");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  for (const char* key : {"scaramuzza", "1280 x 960", "valid band", "inner edge", "outer edge", "theta = 90 deg",
                          "negative plane", "radial [px/deg]", "tangential [px/deg]"})
    EXPECT_NE(r.out.find(key), std::string::npos) << key << "\n" << r.out;
}

TEST(CameraCli, ProjectAndUnprojectRoundTrip) {
  // Pixels on the annulus, both sides of 90 deg, and one in the blind centre.
  const RunResult lift = run("camera unproject", "900 486\n645 100\n300.5 700.25\n645.1 486\n", false);
  ASSERT_EQ(lift.exit_code, 0) << lift.out;
  std::istringstream ls(lift.out);
  std::ostringstream rays;
  rays.precision(17);
  std::vector<int> valid;
  for (int i = 0; i < 4; ++i) {
    double x, y, z;
    int ok;
    ASSERT_TRUE(ls >> x >> y >> z >> ok) << lift.out;
    valid.push_back(ok);
    EXPECT_NEAR(std::sqrt(x * x + y * y + z * z), 1.0, 1e-12);
    if (ok) rays << x << " " << y << " " << z << "\n";
  }
  EXPECT_EQ(valid, (std::vector<int>{1, 1, 1, 0}));  // the centre is inside the 160 px blind spot
  const RunResult back = run("camera project", rays.str(), false);
  ASSERT_EQ(back.exit_code, 0) << back.out;
  std::istringstream bs(back.out);
  for (const auto& [u0, v0] : {std::pair{900.0, 486.0}, {645.0, 100.0}, {300.5, 700.25}}) {
    double u, v;
    int ok;
    ASSERT_TRUE(bs >> u >> v >> ok) << back.out;
    EXPECT_EQ(ok, 1);
    EXPECT_NEAR(u, u0, 1e-6);  // 17 digits of the bearing carry the pixel to ~1e-12 px
    EXPECT_NEAR(v, v0, 1e-6);
  }
  const RunResult proj = run("camera project --precision 17", "0 0 1\n1 0 0\n0 0 -1\n", false);
  ASSERT_EQ(proj.exit_code, 0) << proj.out;
  std::istringstream ps(proj.out);
  std::string u, v;
  int ok;
  ps >> u >> v >> ok;
  EXPECT_EQ(ok, 0);  // the axis is outside the band
  ps >> u >> v >> ok;
  EXPECT_EQ(ok, 1);  // 90 deg is inside
  ps >> u >> v >> ok;
  EXPECT_EQ(ok, 0);
  EXPECT_EQ(u, "nan");  // straight back: outside the model domain, no pixel
}

TEST(CameraCli, BadInputGetsAClearError) {
  RunResult r = run("camera info /nonexistent/calib.yaml");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("/nonexistent/calib.yaml"), std::string::npos) << r.out;
  r = run("camera project", "1 2 3\n1 2\n");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.out.find("stdin line 2"), std::string::npos) << r.out;
  r = run("camera mask");  // --out missing
  EXPECT_NE(r.exit_code, 0);
}

TEST(CameraCli, MaskWritesAPng) {
  const auto out = std::filesystem::temp_directory_path() / ("palsim_mask_" + std::to_string(::getpid()) + ".png");
  const RunResult r = run("camera mask --out " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  std::ifstream f(out, std::ios::binary);
  char sig[8] = {};
  f.read(sig, 8);
  EXPECT_EQ(std::string(sig + 1, 3), "PNG");
  EXPECT_FALSE(std::filesystem::exists(out.string() + ".tmp"));
  std::filesystem::remove(out);
}

}  // namespace
