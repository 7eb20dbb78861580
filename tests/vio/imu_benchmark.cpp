// Timing of vio/imu (run by hand; not a ctest): one pre-integration step (raw-sample input, as the
// estimator feeds it per IMU sample), a 0.1 s window from a buffer (20 steps at 200 Hz with
// interpolated ends), a repropagation of it, and one ImuFactor evaluation with and without Jacobians.
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <cmath>
#include <vector>

#include "vio/imu/imu_factor.h"
#include "vio/imu/preintegration.h"

namespace {

using Eigen::Vector3d;
using palsim::vio::ImuFactor;
using palsim::vio::ImuNoise;
using palsim::vio::ImuSample;
using palsim::vio::Preintegration;

std::vector<ImuSample> buffer() {
  std::vector<ImuSample> out;
  for (int k = 0; k <= 40; ++k) {
    const double t = k * 5e-3;
    out.push_back(ImuSample{k * 5'000'000, Vector3d(std::sin(3 * t), 0.5 * std::cos(2 * t), 9.81 + 0.3 * t),
                            Vector3d(0.3 * std::cos(t), -0.5 * std::sin(4 * t), 1.0 + t)});
  }
  return out;
}

void BM_IntegrateStep(benchmark::State& state) {
  const std::vector<ImuSample> buf = buffer();
  Preintegration pre(Vector3d::Zero(), Vector3d::Zero(), ImuNoise{});
  std::size_t k = 0;
  for (auto _ : state) {
    const ImuSample& a = buf[k % 40];
    const ImuSample& b = buf[k % 40 + 1];
    pre.integrate(5e-3, a.acc, a.gyr, b.acc, b.gyr);
    ++k;
    if (pre.numSteps() > 1000) {
      state.PauseTiming();
      pre = Preintegration(Vector3d::Zero(), Vector3d::Zero(), ImuNoise{});
      state.ResumeTiming();
    }
  }
}
BENCHMARK(BM_IntegrateStep);

void BM_IntegrateWindow(benchmark::State& state) {
  const std::vector<ImuSample> buf = buffer();
  for (auto _ : state) {
    Preintegration pre(Vector3d::Zero(), Vector3d::Zero(), ImuNoise{});
    pre.integrate(buf, 2'500'000, 102'500'000);
    benchmark::DoNotOptimize(pre.deltaP());
  }
}
BENCHMARK(BM_IntegrateWindow);

void BM_Repropagate(benchmark::State& state) {
  const std::vector<ImuSample> buf = buffer();
  Preintegration pre(Vector3d::Zero(), Vector3d::Zero(), ImuNoise{});
  pre.integrate(buf, 2'500'000, 102'500'000);
  for (auto _ : state) {
    pre.repropagate(Vector3d(0.1, 0, 0), Vector3d(0, 0.01, 0));
    benchmark::DoNotOptimize(pre.deltaP());
  }
}
BENCHMARK(BM_Repropagate);

void BM_FactorEvaluate(benchmark::State& state) {
  const std::vector<ImuSample> buf = buffer();
  Preintegration pre(Vector3d::Zero(), Vector3d::Zero(), ImuNoise{});
  pre.integrate(buf, 2'500'000, 102'500'000);
  const ImuFactor factor(&pre, Vector3d(0, 0, -9.81));
  double pose_i[7] = {0, 0, 0, 0, 0, 0, 1}, sb_i[9] = {0}, pose_j[7] = {0.1, 0, 0, 0, 0, 0.1, 0.995},
         sb_j[9] = {0.5};
  const double* params[4] = {pose_i, sb_i, pose_j, sb_j};
  double r[15], j0[105], j1[135], j2[105], j3[135];
  double* jac[4] = {j0, j1, j2, j3};
  const bool with_jacobians = state.range(0) != 0;
  for (auto _ : state) {
    factor.Evaluate(params, r, with_jacobians ? jac : nullptr);
    benchmark::DoNotOptimize(r[0]);
  }
}
BENCHMARK(BM_FactorEvaluate)->Arg(0)->Arg(1);

}  // namespace

BENCHMARK_MAIN();
