// `palsim experiment`: a small FoV sweep and a small Table II end to end, the collector rebuilding
// the tables bit for bit from the run folders, a killed experiment resuming without redoing its
// finished runs, and the jobs file run through GNU parallel giving the same table as one process.
// The sequences (6 s of palvio_id05 at 640x480) are shared by the tests through sequences_dir.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>
#include <thread>

#include "tests/cli/cli_run.h"
#include "tests/test_files.h"

namespace fs = std::filesystem;
using palsim::testing::palsimBinary;
using palsim::testing::readFile;
using palsim::testing::runPalsim;

namespace {

fs::path sharedSequences() { return fs::path(PALSIM_TEST_CACHE_DIR) / "experiment_sequences_v1"; }

// Three bands of one 6 s sequence.
fs::path sweepConfig(const fs::path& dir) {
  const fs::path p = dir / "sweep.yaml";
  std::ofstream(p) << "name: small_sweep\nprofiles: [palvio_id05]\nseeds: [1]\nbands: [[40, 120], [40, 90], [60, 120]]\n"
                      "duration_s: 6\nsequences_dir: "
                   << sharedSequences().string() << "\n";
  return p;
}

std::string tableFiles(const fs::path& dir) {
  return readFile(dir / "table.csv") + "\n--\n" + readFile(dir / "table.md") + "\n--\n" + readFile(dir / "runs.csv");
}

std::size_t lines(const std::string& s) { return std::size_t(std::count(s.begin(), s.end(), '\n')); }

TEST(ExperimentCli, SweepRunsCollectsBitForBitAndResumes) {
  const fs::path dir = palsim::testing::freshTempDir("palsim_experiment", "sweep");
  const fs::path out = dir / "exp";
  const auto r = runPalsim("experiment fov-sweep -c " + sweepConfig(dir).string() + " --out " + out.string() + " -j 2");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("3 runs, 3 to do"), std::string::npos) << r.out;
  for (const char* f : {"experiment.yaml", "vio.yaml", "table.csv", "table.md", "runs.csv", "report.html"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  // The table's ATE of a band is the run's own score (one run per band here: the mean, std 0).
  std::ifstream in(out / "runs" / "palvio_id05_s1" / "40-120" / "eval.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  const double ate = j["summary"]["ATE_m"].get<double>();
  EXPECT_GT(ate, 0);
  EXPECT_LT(ate, 0.05);
  char buf[64];
  std::snprintf(buf, sizeof buf, "40-120,40,120,1,1,0,%.6g,0,", ate);
  EXPECT_NE(readFile(out / "table.csv").find(buf), std::string::npos) << readFile(out / "table.csv");
  EXPECT_NE(readFile(out / "report.html").find("<table>\n<tr><th> band [deg] </th>"), std::string::npos)
      << readFile(out / "report.html");

  // --collect rebuilds the same bytes from the run folders.
  const std::string tables = tableFiles(out);
  for (const char* f : {"table.csv", "table.md", "runs.csv", "report.html"}) fs::remove(out / f);
  const auto c = runPalsim("experiment fov-sweep --out " + out.string() + " --collect -q");
  ASSERT_EQ(c.exit_code, 0) << c.out;
  EXPECT_EQ(tableFiles(out), tables);

  // An experiment folder is not overwritten; --resume redoes only what is not finished.
  const auto again = runPalsim("experiment fov-sweep -c " + sweepConfig(dir).string() + " --out " + out.string());
  EXPECT_NE(again.exit_code, 0);
  EXPECT_NE(again.out.find("--resume"), std::string::npos) << again.out;
  const fs::path kept = out / "runs" / "palvio_id05_s1" / "40-90" / "run.yaml";
  const std::string kept_text = readFile(kept);
  const auto kept_time = fs::last_write_time(kept);
  fs::remove_all(out / "runs" / "palvio_id05_s1" / "60-120");
  const auto resumed = runPalsim("experiment fov-sweep -c " + sweepConfig(dir).string() + " --out " + out.string() + " --resume -q");
  ASSERT_EQ(resumed.exit_code, 0) << resumed.out;
  EXPECT_NE(resumed.out.find("3 runs, 1 to do"), std::string::npos) << resumed.out;
  EXPECT_EQ(readFile(kept), kept_text);
  EXPECT_EQ(fs::last_write_time(kept), kept_time);
  EXPECT_EQ(tableFiles(out), tables);  // the redone run is the same run, bit for bit

  // Another configuration in the same folder is refused.
  std::ofstream(dir / "other.yaml") << "name: other\nprofiles: [palvio_id05]\nseeds: [2]\nduration_s: 6\n";
  const auto other = runPalsim("experiment fov-sweep -c " + (dir / "other.yaml").string() + " --out " + out.string() + " --resume");
  EXPECT_NE(other.exit_code, 0);
  EXPECT_NE(other.out.find("differs"), std::string::npos) << other.out;
  fs::remove_all(dir);
}

// Killed in the middle (every process of it, as a cluster's kill or a power cut would), the
// experiment resumes: runs that finished are not redone, and nothing unfinished looks finished.
TEST(ExperimentCli, KilledExperimentResumesWithoutRedoingFinishedRuns) {
  const fs::path dir = palsim::testing::freshTempDir("palsim_experiment", "killed");
  const fs::path out = dir / "exp";
  // One process per run (--bands-per-job 1), so that some finish before the kill.
  const std::string cmd = palsimBinary() + " experiment fov-sweep -c " + sweepConfig(dir).string() + " --out " +
                          out.string() + " -j 1 --bands-per-job 1 -q";
  const fs::path pidfile = dir / "pid";
  ASSERT_EQ(std::system(("setsid sh -c '" + cmd + "' > " + (dir / "log").string() + " 2>&1 & echo $! > " +
                         pidfile.string()).c_str()),
            0);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const pid_t pgid = pid_t(std::stol(readFile(pidfile)));
  // Wait for the first finished run, then kill everything.
  const fs::path first = out / "runs" / "palvio_id05_s1" / "40-120" / "run.yaml";
  for (int k = 0; k < 1200 && !fs::exists(first); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_TRUE(fs::exists(first)) << readFile(dir / "log");
  // Every process at once: the experiment's group and the runs, which lead groups of their own.
  // ("[p]alsim" keeps the pattern from matching the shell that runs pkill.)
  ::kill(-pgid, SIGKILL);
  const int pkill_rc = std::system(("pkill -KILL -f '[p]alsim .*" + out.string() + "'").c_str());
  (void)pkill_rc;  // 1 when nothing was left to kill
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  int done = 0;
  for (const char* b : {"40-120", "40-90", "60-120"}) {
    const fs::path rd = out / "runs" / "palvio_id05_s1" / b;
    if (fs::exists(rd)) {
      EXPECT_TRUE(fs::exists(rd / "run.yaml")) << rd;  // a run folder in place is a finished one
      EXPECT_TRUE(fs::exists(rd / "eval.json")) << rd;
      ++done;
    }
  }
  ASSERT_GE(done, 1);
  ASSERT_LT(done, 3) << "the experiment finished before it was killed; nothing to resume";
  const std::string first_text = readFile(first);
  const auto first_time = fs::last_write_time(first);
  const auto r = runPalsim("experiment fov-sweep -c " + sweepConfig(dir).string() + " --out " + out.string() + " --resume -q");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("3 runs, " + std::to_string(3 - done) + " to do"), std::string::npos) << r.out;
  EXPECT_EQ(readFile(first), first_text);
  EXPECT_EQ(fs::last_write_time(first), first_time);
  EXPECT_NE(r.out.find("3 of 3 runs finished"), std::string::npos) << r.out;
  // No temporaries left behind.
  for (const auto& e : fs::directory_iterator(out / "runs" / "palvio_id05_s1"))
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
  fs::remove_all(dir);
}

// Interrupted (SIGINT to the experiment process alone, as a scheduler's signal or a Ctrl-C passed
// on), the experiment stops the runs in flight with their `palsim vio` children, says so, exits
// non-zero without a table, and resumes like a killed one.
TEST(ExperimentCli, InterruptedExperimentStopsItsRunsAndResumes) {
  const fs::path dir = palsim::testing::freshTempDir("palsim_experiment", "interrupted");
  const fs::path out = dir / "exp";
  const std::string cmd = palsimBinary() + " experiment fov-sweep -c " + sweepConfig(dir).string() + " --out " +
                          out.string() + " -j 2 -q";
  const fs::path pidfile = dir / "pid", rcfile = dir / "rc";
  ASSERT_EQ(std::system(("sh -c '" + cmd + " > " + (dir / "log").string() + " 2>&1 & echo $! > " + pidfile.string() +
                         "; wait $!; echo $? > " + rcfile.string() + "' &")
                            .c_str()),
            0);
  // Wait until runs are in flight (their temporary folders exist), then interrupt.
  const fs::path seq_runs = out / "runs" / "palvio_id05_s1";
  auto inFlight = [&] {
    if (!fs::exists(seq_runs)) return false;
    for (const auto& e : fs::directory_iterator(seq_runs))
      if (e.path().filename().string().find(".tmp-") != std::string::npos) return true;
    return false;
  };
  for (int k = 0; k < 1200 && !(fs::exists(pidfile) && inFlight()); ++k)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_TRUE(inFlight()) << readFile(dir / "log");
  const pid_t pid = pid_t(std::stol(readFile(pidfile)));
  ::kill(pid, SIGINT);
  for (int k = 0; k < 600 && !fs::exists(rcfile); ++k) std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_TRUE(fs::exists(rcfile)) << "the experiment did not stop";
  EXPECT_NE(std::stoi(readFile(rcfile)), 0);
  const std::string log = readFile(dir / "log");
  EXPECT_NE(log.find("interrupted by signal 2"), std::string::npos) << log;
  EXPECT_NE(log.find("--resume"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(out / "table.csv"));
  // No process of this experiment is left (the runs and their palsim vio children).
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  // ("[p]alsim" keeps the pattern from matching the shell that runs pgrep.)
  EXPECT_NE(std::system(("pgrep -f '[p]alsim (experiment run|vio) .*" + out.string() + "' > /dev/null").c_str()), 0);
  const auto r = runPalsim("experiment fov-sweep -c " + sweepConfig(dir).string() + " --out " + out.string() + " --resume -q");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("3 of 3 runs finished"), std::string::npos) << r.out;
  for (const auto& e : fs::directory_iterator(seq_runs))
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
  fs::remove_all(dir);
}

// The jobs file through GNU parallel, then --collect: the same table as a run in one process.
// The experiment in one process runs the three bands in one palsim vio (the default); the jobs
// file splits them two and one (--bands-per-job 2): the same bytes either way.
TEST(ExperimentCli, JobsFileThroughGnuParallelGivesTheSameTable) {
  ASSERT_EQ(std::system("parallel --version > /dev/null 2>&1"), 0)
      << "GNU parallel is missing (Debian package 'parallel'; tools/setup.sh installs it)";
  const fs::path dir = palsim::testing::freshTempDir("palsim_experiment", "parallel");
  const fs::path one = dir / "one", par = dir / "par";
  const auto o = runPalsim("experiment fov-sweep -c " + sweepConfig(dir).string() + " --out " + one.string() + " -q");
  ASSERT_EQ(o.exit_code, 0) << o.out;
  EXPECT_NE(o.out.find("3 to do in 1 jobs"), std::string::npos) << o.out;
  EXPECT_NE(readFile(one / "runs" / "palvio_id05_s1" / "60-120" / "run.yaml").find("runs_in_process: 3"),
            std::string::npos);
  const auto j = runPalsim("experiment fov-sweep -c " + sweepConfig(dir).string() + " --out " + par.string() +
                           " --bands-per-job 2 --jobs-file " + (dir / "jobs.txt").string());
  ASSERT_EQ(j.exit_code, 0) << j.out;
  const std::string jobs = readFile(dir / "jobs.txt");
  EXPECT_EQ(lines(jobs), 2u);
  EXPECT_NE(jobs.find(" experiment run "), std::string::npos);
  EXPECT_NE(jobs.find(" palvio_id05_s1/40-120 palvio_id05_s1/40-90\n"), std::string::npos) << jobs;
  EXPECT_NE(jobs.find(" palvio_id05_s1/60-120\n"), std::string::npos) << jobs;
  ASSERT_EQ(std::system(("parallel -j 2 < " + (dir / "jobs.txt").string() + " > " + (dir / "parallel.log").string() + " 2>&1").c_str()), 0)
      << readFile(dir / "parallel.log");
  const auto c = runPalsim("experiment fov-sweep --out " + par.string() + " --collect -q");
  ASSERT_EQ(c.exit_code, 0) << c.out;
  EXPECT_EQ(tableFiles(par), tableFiles(one));
  fs::remove_all(dir);
}

// Table II's layout: a row per sequence, columns per band and per external estimator; an external
// estimator's file (here the full-band run's own trajectory) is scored by the same code.
TEST(ExperimentCli, Table2RowsAndAnExternalEstimator) {
  const fs::path dir = palsim::testing::freshTempDir("palsim_experiment", "table2");
  std::ofstream(dir / "t2.yaml") << "name: small_t2\nprofiles: [palvio_id05]\nseeds: [1]\nduration_s: 6\nblur: {exposure_s: 0}\n"
                                    "calibration: "
                                 << PALSIM_SOURCE_DIR << "/config/calib/pal_640x480_camodocal.yaml\nsequences_dir: "
                                 << sharedSequences().string() << "\n";
  const fs::path out = dir / "exp";
  const auto r = runPalsim("experiment table2 -c " + (dir / "t2.yaml").string() + " --out " + out.string() + " -q");
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("mean ATE full / 40-90 = "), std::string::npos) << r.out;
  fs::create_directories(dir / "ext");
  fs::copy_file(out / "runs" / "palvio_id05_s1" / "full" / "est.tum", dir / "ext" / "palvio_id05_s1.tum");
  const auto c = runPalsim("experiment table2 --out " + out.string() + " --collect -q --external other=" + (dir / "ext").string());
  ASSERT_EQ(c.exit_code, 0) << c.out;
  const std::string csv = readFile(out / "table.csv");
  EXPECT_NE(csv.find("full_ate_m"), std::string::npos);
  EXPECT_NE(csv.find("other_ate_m"), std::string::npos);
  // The row: sequence, then 4 columns per band and per estimator; the external's ATE = the full band's.
  const std::size_t row = csv.find("\npalvio_id05_s1,");
  ASSERT_NE(row, std::string::npos) << csv;
  std::vector<std::string> f;
  std::stringstream ss(csv.substr(row + 1, csv.find('\n', row + 1) - row - 1));
  for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
  ASSERT_EQ(f.size(), 13u) << csv;
  EXPECT_EQ(f[1], f[9]);    // ATE
  EXPECT_EQ(f[2], f[10]);   // RPEt
  EXPECT_EQ(f[3], f[11]);   // RPEr
  // report.html: the mean row in bold, not as markdown asterisks.
  const std::string html = readFile(out / "report.html");
  EXPECT_NE(html.find("<td> <b>mean</b> </td>"), std::string::npos) << html;
  // The per-sequence bars, from the table with the external's column.
  EXPECT_TRUE(fs::exists(out / "plots" / "table2.png"));
  EXPECT_NE(html.find("<img src=\"plots/table2.png\">"), std::string::npos) << html;
  EXPECT_EQ(html.find("**"), std::string::npos) << html;
  fs::remove_all(dir);
}

TEST(ExperimentCli, BadConfigNamesFileAndKey) {
  const fs::path dir = palsim::testing::freshTempDir("palsim_experiment", "bad");
  std::ofstream(dir / "typo.yaml") << "name: x\nseed: [1]\n";
  const auto a = runPalsim("experiment fov-sweep -c " + (dir / "typo.yaml").string() + " --out " + (dir / "a").string());
  EXPECT_NE(a.exit_code, 0);
  EXPECT_NE(a.out.find("typo.yaml"), std::string::npos) << a.out;
  EXPECT_NE(a.out.find("seed"), std::string::npos) << a.out;
  std::ofstream(dir / "band.yaml") << "bands: [[90, 40]]\n";
  const auto b = runPalsim("experiment fov-sweep -c " + (dir / "band.yaml").string() + " --out " + (dir / "b").string());
  EXPECT_NE(b.exit_code, 0);
  EXPECT_NE(b.out.find("0 <= min < max <= 180"), std::string::npos) << b.out;
  EXPECT_FALSE(fs::exists(dir / "a"));
  EXPECT_FALSE(fs::exists(dir / "b"));
  const auto c = runPalsim("experiment fov-sweep --out " + (dir / "nothing").string() + " --collect");
  EXPECT_NE(c.exit_code, 0);
  EXPECT_NE(c.out.find("not an experiment folder"), std::string::npos) << c.out;
  fs::remove_all(dir);
}

}  // namespace
