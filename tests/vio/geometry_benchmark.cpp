// Timing of vio/geometry at front-end sizes (not a test: run by hand, numbers go to
// vio/geometry/README.md). 200 correspondences, 0.5 m baseline, PAL band 38.1..116.8 deg, noise
// σ = 2.0e-3 rad (0.5 px of the paper's PAL), outliers = random bearings.
//   vio_geometry_benchmark --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "tests/vio/geometry_scenes.h"
#include "vio/geometry/absolute_pose.h"
#include "vio/geometry/relative_pose.h"
#include "vio/geometry/triangulation.h"

namespace palsim::vio {
namespace {

using testing::kDeg;
constexpr double kSigma = 2.02e-3;
const testing::Band kBand{38.1 * kDeg, 116.8 * kDeg};

struct Pairs {
  std::vector<Eigen::Vector3d> f1, f2;
};

Pairs makePairs(int n, int outlier_percent, double baseline_m, std::uint64_t seed) {
  SplitMix64 rng(seed);
  const auto s = testing::makeTwoViewScene(rng, n, baseline_m, 30 * kDeg, kBand, kBand);
  Pairs p{s.f1, s.f2};
  for (int k = 0; k < n; ++k) {
    p.f1[std::size_t(k)] = testing::perturb(rng, p.f1[std::size_t(k)], kSigma);
    p.f2[std::size_t(k)] = k % 100 < outlier_percent ? testing::bandBearing(rng, kBand.lo_rad, kBand.hi_rad)
                                                     : testing::perturb(rng, p.f2[std::size_t(k)], kSigma);
  }
  return p;
}

void relativePose(benchmark::State& state, RelativePoseOptions::Solver solver, double baseline_m) {
  const Pairs p = makePairs(200, int(state.range(0)), baseline_m, 7);
  RelativePoseOptions o;
  o.solver = solver;
  int iterations = 0, inliers = 0;
  for (auto _ : state) {
    const RelativePose rp = estimateRelativePose(p.f1, p.f2, o);
    benchmark::DoNotOptimize(rp.R_2_1.data());
    iterations = rp.iterations;
    inliers = rp.num_inliers;
  }
  state.counters["ransac_iterations"] = iterations;
  state.counters["inliers"] = inliers;
}

void BM_RelativePoseStewenius(benchmark::State& s) {
  relativePose(s, RelativePoseOptions::Solver::kStewenius, 0.5);
}
void BM_RelativePoseNister(benchmark::State& s) {
  relativePose(s, RelativePoseOptions::Solver::kNister, 0.5);
}
void BM_RelativePoseEightPoint(benchmark::State& s) {
  relativePose(s, RelativePoseOptions::Solver::kEightPoint, 0.5);
}
// The front end's common case: 30 Hz, a few millimetres between frames.
void BM_RelativePoseTinyBaseline(benchmark::State& s) {
  relativePose(s, RelativePoseOptions::Solver::kStewenius, 0.005);
}
BENCHMARK(BM_RelativePoseStewenius)->Arg(0)->Arg(5)->Arg(30)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RelativePoseNister)->Arg(0)->Arg(5)->Arg(30)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RelativePoseEightPoint)->Arg(0)->Arg(5)->Arg(30)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_RelativePoseTinyBaseline)->Arg(0)->Arg(5)->Arg(30)->Unit(benchmark::kMicrosecond);

void BM_AbsolutePose(benchmark::State& state) {
  SplitMix64 rng(8);
  auto s = testing::makePnpScene(rng, 100, kBand);
  for (int k = 0; k < 100; ++k)
    s.f_cam[std::size_t(k)] = k % 100 < state.range(0)
                                  ? testing::bandBearing(rng, kBand.lo_rad, kBand.hi_rad)
                                  : testing::perturb(rng, s.f_cam[std::size_t(k)], kSigma);
  int iterations = 0;
  for (auto _ : state) {
    const AbsolutePose ap = estimateAbsolutePose(s.f_cam, s.p_world, {});
    benchmark::DoNotOptimize(ap.R_world_cam.data());
    iterations = ap.iterations;
  }
  state.counters["ransac_iterations"] = iterations;
}
BENCHMARK(BM_AbsolutePose)->Arg(0)->Arg(30)->Unit(benchmark::kMicrosecond);

void BM_TriangulateTwoViews(benchmark::State& state) {
  SplitMix64 rng(9);
  const auto s = testing::makeTwoViewScene(rng, 256, 0.5, 30 * kDeg, kBand, kBand, 1 * kDeg);
  std::size_t k = 0;
  for (auto _ : state) {
    const auto X = triangulate(
        {{Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), s.f1[k]}, {s.R_2_1, s.t_2_1, s.f2[k]}});
    benchmark::DoNotOptimize(X);
    k = (k + 1) % s.f1.size();
  }
}
BENCHMARK(BM_TriangulateTwoViews)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace palsim::vio

BENCHMARK_MAIN();
