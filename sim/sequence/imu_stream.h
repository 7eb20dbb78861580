// The IMU and ground-truth streams of a sequence, sampled from the continuous trajectory at the IMU
// rate: ideal (noise-free) readings, the readings of the noise model, the true biases and the true
// kinematic state at every sample.
#pragma once

#include <cstdint>
#include <vector>

#include "sim/imu/imu_model.h"
#include "sim/sequence/config.h"
#include "common/huge_page_allocator.h"
#include "trajectories/spline.h"

namespace palsim::sequence {

/// A per-sample array of a sequence (huge pages: see common/huge_page_allocator.h).
template <class T>
using SampleVector = HugePageVector<T>;

struct ImuStream {
  SampleVector<imu::ImuMeasurement> measured;  ///< what the noise model reads (imu0/data.csv)
  SampleVector<imu::ImuMeasurement> ideal;     ///< noise-free (imu0/data_noise_free.csv)
  SampleVector<imu::ImuBiases> biases;         ///< true biases of each measured sample
  SampleVector<trajectories::KinematicState> truth;  ///< T_world_body, v, a, omega at each sample
};

/// IMU sample times: t_i = start + round(i * 1e9 / rate_hz) for every t_i in [start, end] (ns, IMU clock).
std::vector<std::int64_t> imuSampleTimes(std::int64_t start_ns, std::int64_t end_ns, double rate_hz);

/// Samples the trajectory at imuSampleTimes(trajectory range): gyro = body angular velocity,
/// accel = specific force R_world_body^T (a_world - g_world), g_world = (0, 0, -g); then the noise
/// model of config.noise seeded with config.seed.
ImuStream simulateImu(const trajectories::Trajectory& trajectory, const ImuConfig& config);

}  // namespace palsim::sequence
