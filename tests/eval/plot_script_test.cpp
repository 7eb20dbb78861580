// The plotting script (tools/plots/palsim_plots.py, run through eval/plot.h) draws every picture
// from a report JSON made by the real scorer (an analytic run with a failure, a re-initialization and
// online td / extrinsic estimates), and the band-sweep picture from a small CSV: valid PNGs,
// byte-identical on a rerun; bad input names the file. A missing matplotlib FAILS these tests with
// the script's message (tools/setup.sh installs python3-matplotlib): it is never a skip.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "eval/plot.h"
#include "eval/vio_report.h"
#include "tests/eval/synthetic_vio_run.h"
#include "tests/test_files.h"

namespace palsim::eval {
namespace {

namespace fs = std::filesystem;
using palsim::testing::readFile;
using testing::RunSpec;
using testing::SyntheticRun;
using testing::SyntheticTruth;

const PlotScript kPlots{PALSIM_SOURCE_DIR "/tools/plots/palsim_plots.py", ""};

class PlotScriptTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = palsim::testing::freshTempDir("palsim_plot_script",
                                         ::testing::UnitTest::GetInstance()->current_test_info()->name());
  }
  void TearDown() override {
    std::error_code ignored;
    fs::remove_all(dir_, ignored);
  }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  /// report.json of a scored analytic run: a failure at 12 s, re-initialized at 13 s, online td and
  /// extrinsic errors decaying over 3 s.
  std::string reportJson() const {
    SyntheticTruth::write(dir_ / "seq");
    RunSpec r;
    r.init_ns = SyntheticTruth::firstMotionNs() + 1'800'000'000;
    RunSpec::Restart restart;
    restart.fail_ns = SyntheticTruth::firstMotionNs() + 10'300'000'000;
    restart.reinit_ns = SyntheticTruth::firstMotionNs() + 11'300'000'000;
    restart.R_world = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    r.restarts.push_back(restart);
    r.write_extrinsic = true;
    r.ex_rot_err0_deg = 0.5;
    r.ex_trans_err0_m = 0.01;
    r.calib_tau_s = 3;
    SyntheticRun::write(r, dir_ / "run");
    const VioRunScore s = scoreVioRun(path("seq"), path("run"));
    const std::string json = path("report.json");
    std::ofstream(json) << s.toJson().dump(2) << "\n";
    return json;
  }

  /// The picture's bytes, checked to be a PNG of some content.
  static std::string png(const std::string& file) {
    const std::string bytes = readFile(file);
    EXPECT_EQ(bytes.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8)) << file;
    EXPECT_GT(bytes.size(), 10'000u) << file;
    return bytes;
  }

  /// The EvalError message of running the script with args ("" when it succeeds).
  static std::string errorOf(const std::vector<std::string>& args, const PlotScript& plots = kPlots) {
    try {
      runPlotScript(plots, args);
    } catch (const EvalError& e) {
      return e.what();
    }
    return "";
  }

  fs::path dir_;
};

TEST_F(PlotScriptTest, DrawsEveryPictureFromAReportJsonTheSameOnARerun) {
  const std::string json = reportJson();
  for (const char* kind : {"trajectory", "rpe", "biases", "timing", "errors", "features", "online"}) {
    SCOPED_TRACE(kind);
    const std::string a = path(std::string(kind) + "_a.png"), b = path(std::string(kind) + "_b.png");
    ASSERT_NO_THROW(runPlotScript(kPlots, {kind, json, a})) << errorOf({kind, json, a});
    runPlotScript(kPlots, {kind, json, b});
    EXPECT_EQ(png(a), png(b)) << "a rerun must give the same bytes";
    EXPECT_FALSE(fs::exists(a + ".tmp"));
  }
  // `report` draws several in one run, the same pictures as one by one.
  fs::create_directories(path("all"));
  runPlotScript(kPlots, {"report", json, path("all"), "rpe", "online"});
  EXPECT_EQ(readFile(path("all/rpe.png")), readFile(path("rpe_a.png")));
  EXPECT_EQ(readFile(path("all/online.png")), readFile(path("online_a.png")));
  EXPECT_NE(errorOf({"report", json, path("all"), "trajectory", "pie"}).find("unknown picture(s) pie"),
            std::string::npos);
}

TEST_F(PlotScriptTest, DrawsTheBandSweepFromASmallCsv) {
  std::ofstream(path("bands.csv"))
      << "band,min_deg,max_deg,runs,ok,failed,ate_mean_m,ate_std_m,rpet_mean_pct,rpet_std_pct,"
         "rper_mean_deg_per_m,rper_std_deg_per_m\n"
         "a,40,120,3,3,0,0.031,0.004,0.21,0.03,0.012,0.002\n"
         "b,60,120,3,2,1,0.045,0.010,0.30,0.05,0.015,0.004\n"
         "c,90,120,3,0,3,nan,nan,nan,nan,nan,nan\n";
  ASSERT_EQ(errorOf({"band-sweep", path("bands.csv"), path("a.png")}), "");
  runPlotScript(kPlots, {"band-sweep", path("bands.csv"), path("b.png")});
  EXPECT_EQ(png(path("a.png")), png(path("b.png")));
  // A column missing, a bad number: the file and the place are named.
  std::ofstream(path("short.csv")) << "band,min_deg,max_deg\na,40,120\n";
  const std::string missing = errorOf({"band-sweep", path("short.csv"), path("c.png")});
  EXPECT_NE(missing.find(path("short.csv") + ": line 1: missing column(s) runs, ok"), std::string::npos)
      << missing;
  std::ofstream(path("bad.csv"))
      << "band,min_deg,max_deg,runs,ok,failed,ate_mean_m,ate_std_m,rpet_mean_pct,rpet_std_pct,"
         "rper_mean_deg_per_m,rper_std_deg_per_m\na,40,120,3,3,0,small,0,0,0,0,0\n";
  const std::string bad = errorOf({"band-sweep", path("bad.csv"), path("c.png")});
  EXPECT_NE(bad.find(path("bad.csv") + ": line 2: column 'ate_mean_m': expected a number, got 'small'"),
            std::string::npos)
      << bad;
  EXPECT_FALSE(fs::exists(path("c.png")));
}

TEST_F(PlotScriptTest, DrawsTable2FromASmallCsv) {
  const std::string header =
      "sequence,full_ate_m,full_rpet_pct,full_rper_deg_per_m,full_failures,40-90_ate_m,40-90_rpet_pct,"
      "40-90_rper_deg_per_m,40-90_failures\n";
  std::ofstream(path("t2.csv")) << header << "s1,0.003,0.05,0.008,0,0.004,0.06,0.01,0\n"
                                << "s2,0.002,0.04,0.007,0,nan,nan,nan,1\nmean,0.0025,0.045,0.0075,nan,0.004,0.06,0.01,nan\n";
  ASSERT_EQ(errorOf({"table2", path("t2.csv"), path("a.png")}), "");
  runPlotScript(kPlots, {"table2", path("t2.csv"), path("b.png")});
  EXPECT_EQ(png(path("a.png")), png(path("b.png")));
  std::ofstream(path("short.csv")) << "sequence,full_ate_m,full_rpet_pct\ns1,0.003,0.05\n";
  const std::string missing = errorOf({"table2", path("short.csv"), path("c.png")});
  EXPECT_NE(missing.find(path("short.csv") + ": line 1: missing column full_rper_deg_per_m"), std::string::npos)
      << missing;
  std::ofstream(path("bad.csv")) << header << "s1,0.003,0.05,0.008,0,0.004,0.06,tiny,0\n";
  const std::string bad = errorOf({"table2", path("bad.csv"), path("c.png")});
  EXPECT_NE(bad.find(path("bad.csv") + ": line 2: column '40-90_rper_deg_per_m': expected a number, got 'tiny'"),
            std::string::npos)
      << bad;
  EXPECT_FALSE(fs::exists(path("c.png")));
}

TEST_F(PlotScriptTest, BadJsonNamesTheFile) {
  std::ofstream(path("broken.json")) << "{\"trajectory\": [1, 2,";
  const std::string broken = errorOf({"trajectory", path("broken.json"), path("t.png")});
  EXPECT_NE(broken.find("palsim_plots.py: " + path("broken.json") + ": not valid JSON"), std::string::npos)
      << broken;
  std::ofstream(path("other.json")) << "{\"seq_dir\": \"x\"}";
  const std::string other = errorOf({"biases", path("other.json"), path("t.png")});
  EXPECT_NE(other.find(path("other.json") + ": key 'series.frames.t_s' is missing"), std::string::npos) << other;
  const std::string absent = errorOf({"rpe", path("absent.json"), path("t.png")});
  EXPECT_NE(absent.find(path("absent.json") + ": cannot read the file"), std::string::npos) << absent;
  EXPECT_FALSE(fs::exists(path("t.png")));
  const std::string no_script = errorOf({"rpe", path("other.json"), path("t.png")}, {path("nope.py"), ""});
  EXPECT_NE(no_script.find(path("nope.py") + ": the plotting script is not there"), std::string::npos)
      << no_script;
}

TEST_F(PlotScriptTest, AMissingMatplotlibSaysWhatToInstall) {
  // Debian's Python without its site packages (-S) has the standard library but no matplotlib.
  fs::create_directories(path("bin"));
  std::ofstream(path("bin/python")) << "#!/bin/sh\nexec /usr/bin/python3 -S \"$@\"\n";
  fs::permissions(path("bin/python"), fs::perms::owner_all);
  std::ofstream(path("r.json")) << "{}";
  const std::string e = errorOf({"trajectory", path("r.json"), path("t.png")}, {kPlots.script, path("bin/python")});
  EXPECT_NE(e.find("matplotlib is not available"), std::string::npos) << e;
  EXPECT_NE(e.find("install Debian's python3-matplotlib (tools/setup.sh installs it)"), std::string::npos) << e;
  // The interpreter the C++ picks by default has it (PALSIM_PYTHON, else /usr/bin/python3 with it).
  const char* env = std::getenv("PALSIM_PYTHON");
  if (!env || !*env) {
    EXPECT_EQ(plotPython(), "/usr/bin/python3");
  }
}

}  // namespace
}  // namespace palsim::eval
