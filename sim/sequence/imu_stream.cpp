#include "sim/sequence/imu_stream.h"

#include <cmath>

namespace palsim::sequence {

std::vector<std::int64_t> imuSampleTimes(std::int64_t start_ns, std::int64_t end_ns, double rate_hz) {
  std::vector<std::int64_t> t;
  const double period_ns = 1e9 / rate_hz;
  t.reserve(std::size_t(double(end_ns - start_ns) / period_ns) + 2);
  for (std::int64_t i = 0;; ++i) {
    const std::int64_t ti = start_ns + std::llround(double(i) * period_ns);
    if (ti > end_ns) break;
    t.push_back(ti);
  }
  return t;
}

ImuStream simulateImu(const trajectories::Trajectory& trajectory, const ImuConfig& config) {
  const std::vector<std::int64_t> times = imuSampleTimes(trajectory.startNs(), trajectory.endNs(), config.rate_hz);
  ImuStream s;
  s.measured.resize(times.size());
  s.ideal.resize(times.size());
  s.biases.resize(times.size());
  s.truth.resize(times.size());
  // The trajectory is evaluated in parallel-friendly independent calls; the noise model is sequential
  // (bias random walk).
  for (std::size_t i = 0; i < times.size(); ++i) {
    const trajectories::KinematicState x = trajectory.state(times[i]);
    s.truth[i] = x;
    s.ideal[i].t_ns = times[i];
    s.ideal[i].gyro_radps = x.omega_body;
    s.ideal[i].accel_mps2 = imu::specificForce(x.q_world_body, x.a_world, config.g_mps2);
  }
  imu::ImuSimulator sim(config.noise, config.rate_hz, config.seed);
  for (std::size_t i = 0; i < times.size(); ++i)
    s.measured[i] = sim.measure(times[i], s.ideal[i].gyro_radps, s.ideal[i].accel_mps2, &s.biases[i]);
  return s;
}

}  // namespace palsim::sequence
