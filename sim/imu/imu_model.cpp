#include "sim/imu/imu_model.h"

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "sim/imu/random.h"

namespace palsim::imu {
namespace {

// Random channels: one per term and axis (axis added to the base). Fixed forever: changing them
// changes every generated dataset.
enum Channel : std::uint32_t {
  kGyroWhite = 0,
  kAccelWhite = 3,
  kGyroWalk = 6,
  kAccelWalk = 9,
  kGyroTurnOn = 12,
  kAccelTurnOn = 15,
};

std::string str(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

void requireNonNegative(double v, const char* field, const char* unit) {
  if (!std::isfinite(v) || v < 0) {
    throw std::invalid_argument(std::string("ImuNoiseOptions.") + field + ": expected a finite value >= 0 [" +
                                unit + "], got " + str(v));
  }
}

void requireFinite(const Eigen::Vector3d& v, const char* field) {
  if (!v.allFinite()) {
    throw std::invalid_argument(std::string("ImuNoiseOptions.") + field + ": expected finite values, got (" +
                                str(v.x()) + ", " + str(v.y()) + ", " + str(v.z()) + ")");
  }
}

void requireInvertible(const Eigen::Matrix3d& m, const char* field) {
  if (!m.allFinite()) {
    throw std::invalid_argument(std::string("ImuNoiseOptions.") + field +
                                ": expected a finite 3x3 matrix (y = M * x_true)");
  }
  // Relative test: a well-formed M is close to the identity, so |det| near 1.
  const double det = m.determinant();
  if (!(std::abs(det) > 1e-9 * std::max(1.0, m.cwiseAbs().maxCoeff()))) {
    throw std::invalid_argument(std::string("ImuNoiseOptions.") + field +
                                ": expected an invertible matrix (y = M * x_true), got determinant " +
                                str(det));
  }
}

double periodS(double rate_hz, const char* what) {
  if (!std::isfinite(rate_hz) || rate_hz <= 0) {
    throw std::invalid_argument(std::string(what) + ": rate_hz: expected a finite value > 0 [Hz], got " +
                                str(rate_hz));
  }
  return 1.0 / rate_hz;
}

void requireVins(double v, const char* key) {
  if (!std::isfinite(v) || v < 0) {
    throw std::invalid_argument(std::string("ImuNoiseOptions::fromVins: ") + key +
                                ": expected a finite value >= 0, got " + str(v));
  }
}

// Saturation, then quantization, per axis (see the header for the order).
Eigen::Vector3d limit(Eigen::Vector3d y, double saturation, double resolution) {
  for (int i = 0; i < 3; ++i) {
    if (saturation > 0) y[i] = std::clamp(y[i], -saturation, saturation);
    if (resolution > 0) y[i] = resolution * std::round(y[i] / resolution);
  }
  return y;
}

Eigen::Vector3d draw3(std::uint64_t seed, std::int64_t k, std::uint32_t channel, double sigma) {
  if (sigma == 0) return Eigen::Vector3d::Zero();
  const auto counter = std::uint64_t(k);
  return sigma * Eigen::Vector3d(standardNormal(seed, counter, channel),
                                 standardNormal(seed, counter, channel + 1),
                                 standardNormal(seed, counter, channel + 2));
}

}  // namespace

void ImuNoiseOptions::validate() const {
  requireNonNegative(gyroscope_noise_density, "gyroscope_noise_density", "rad/s/sqrt(Hz)");
  requireNonNegative(gyroscope_random_walk, "gyroscope_random_walk", "rad/s^2/sqrt(Hz)");
  requireNonNegative(accelerometer_noise_density, "accelerometer_noise_density", "m/s^2/sqrt(Hz)");
  requireNonNegative(accelerometer_random_walk, "accelerometer_random_walk", "m/s^3/sqrt(Hz)");
  requireFinite(gyroscope_bias_initial, "gyroscope_bias_initial");
  requireFinite(accelerometer_bias_initial, "accelerometer_bias_initial");
  requireNonNegative(gyroscope_bias_initial_sigma, "gyroscope_bias_initial_sigma", "rad/s");
  requireNonNegative(accelerometer_bias_initial_sigma, "accelerometer_bias_initial_sigma", "m/s^2");
  requireInvertible(gyroscope_scale_misalignment, "gyroscope_scale_misalignment");
  requireInvertible(accelerometer_scale_misalignment, "accelerometer_scale_misalignment");
  requireNonNegative(gyroscope_saturation_radps, "gyroscope_saturation_radps", "rad/s, 0 = off");
  requireNonNegative(accelerometer_saturation_mps2, "accelerometer_saturation_mps2", "m/s^2, 0 = off");
  requireNonNegative(gyroscope_resolution_radps, "gyroscope_resolution_radps", "rad/s, 0 = off");
  requireNonNegative(accelerometer_resolution_mps2, "accelerometer_resolution_mps2", "m/s^2, 0 = off");
}

// Derivation in the header: sigma = ACC_N sqrt(dt/2), sigma_b = ACC_W sqrt(dt).
ImuNoiseOptions ImuNoiseOptions::fromVins(double acc_n, double gyr_n, double acc_w, double gyr_w,
                                          double rate_hz) {
  const double dt = periodS(rate_hz, "ImuNoiseOptions::fromVins");
  requireVins(acc_n, "acc_n");
  requireVins(gyr_n, "gyr_n");
  requireVins(acc_w, "acc_w");
  requireVins(gyr_w, "gyr_w");
  ImuNoiseOptions o;
  o.accelerometer_noise_density = acc_n * std::sqrt(dt / 2);
  o.gyroscope_noise_density = gyr_n * std::sqrt(dt / 2);
  o.accelerometer_random_walk = acc_w * std::sqrt(dt);
  o.gyroscope_random_walk = gyr_w * std::sqrt(dt);
  return o;
}

VinsNoise toVins(const ImuNoiseOptions& options, double rate_hz) {
  const double dt = periodS(rate_hz, "toVins");
  VinsNoise v;
  v.acc_n = options.accelerometer_noise_density * std::sqrt(2 / dt);
  v.gyr_n = options.gyroscope_noise_density * std::sqrt(2 / dt);
  v.acc_w = options.accelerometer_random_walk / std::sqrt(dt);
  v.gyr_w = options.gyroscope_random_walk / std::sqrt(dt);
  return v;
}

std::string describe(const ImuNoiseOptions& o) {
  std::ostringstream os;
  os.precision(10);
  const auto vec = [&](const Eigen::Vector3d& v) {
    os << "[" << v.x() << ", " << v.y() << ", " << v.z() << "]\n";
  };
  const auto mat = [&](const Eigen::Matrix3d& m) {
    os << "[";
    for (int i = 0; i < 9; ++i) os << m(i / 3, i % 3) << (i < 8 ? ", " : "]\n");
  };
  os << "enabled: " << (o.enabled ? "true" : "false") << "\n";
  os << "gyroscope_noise_density: " << o.gyroscope_noise_density << "  # rad/s/sqrt(Hz)\n";
  os << "gyroscope_random_walk: " << o.gyroscope_random_walk << "  # rad/s^2/sqrt(Hz)\n";
  os << "accelerometer_noise_density: " << o.accelerometer_noise_density << "  # m/s^2/sqrt(Hz)\n";
  os << "accelerometer_random_walk: " << o.accelerometer_random_walk << "  # m/s^3/sqrt(Hz)\n";
  os << "gyroscope_bias_initial: ";
  vec(o.gyroscope_bias_initial);
  os << "accelerometer_bias_initial: ";
  vec(o.accelerometer_bias_initial);
  os << "gyroscope_bias_initial_sigma: " << o.gyroscope_bias_initial_sigma << "\n";
  os << "accelerometer_bias_initial_sigma: " << o.accelerometer_bias_initial_sigma << "\n";
  os << "gyroscope_scale_misalignment: ";
  mat(o.gyroscope_scale_misalignment);
  os << "accelerometer_scale_misalignment: ";
  mat(o.accelerometer_scale_misalignment);
  os << "gyroscope_saturation_radps: " << o.gyroscope_saturation_radps << "\n";
  os << "accelerometer_saturation_mps2: " << o.accelerometer_saturation_mps2 << "\n";
  os << "gyroscope_resolution_radps: " << o.gyroscope_resolution_radps << "\n";
  os << "accelerometer_resolution_mps2: " << o.accelerometer_resolution_mps2 << "\n";
  return os.str();
}

Eigen::Vector3d specificForce(const Eigen::Quaterniond& q_world_body, const Eigen::Vector3d& a_world,
                              double g_mps2) {
  const Eigen::Vector3d g_world(0, 0, -g_mps2);
  return q_world_body.conjugate() * (a_world - g_world);
}

ImuSimulator::ImuSimulator(const ImuNoiseOptions& options, double rate_hz, std::uint64_t seed)
    : options_(options), rate_hz_(rate_hz), seed_(seed) {
  options_.validate();
  const double dt = periodS(rate_hz, "ImuSimulator");
  const double sqrt_dt = std::sqrt(dt);
  gyro_white_sigma_ = options_.gyroscope_noise_density / sqrt_dt;
  accel_white_sigma_ = options_.accelerometer_noise_density / sqrt_dt;
  gyro_walk_sigma_ = options_.gyroscope_random_walk * sqrt_dt;
  accel_walk_sigma_ = options_.accelerometer_random_walk * sqrt_dt;
  bias_ = initialBiases();
}

ImuBiases ImuSimulator::initialBiases() const {
  ImuBiases b;
  if (!options_.enabled) return b;
  // The random part uses counter 0 of its own channels (the walk starts at counter 1).
  b.gyro_radps =
      options_.gyroscope_bias_initial + draw3(seed_, 0, kGyroTurnOn, options_.gyroscope_bias_initial_sigma);
  b.accel_mps2 = options_.accelerometer_bias_initial +
                 draw3(seed_, 0, kAccelTurnOn, options_.accelerometer_bias_initial_sigma);
  return b;
}

void ImuSimulator::stepBiasWalk(std::int64_t k) {
  if (!options_.enabled) return;
  bias_.gyro_radps += draw3(seed_, k, kGyroWalk, gyro_walk_sigma_);
  bias_.accel_mps2 += draw3(seed_, k, kAccelWalk, accel_walk_sigma_);
}

ImuMeasurement ImuSimulator::measure(std::int64_t t_ns, const Eigen::Vector3d& omega_body,
                                     const Eigen::Vector3d& specific_force_body, ImuBiases* true_biases) {
  ImuMeasurement m;
  m.t_ns = t_ns;
  if (true_biases) *true_biases = bias_;
  if (!options_.enabled) {
    m.gyro_radps = omega_body;
    m.accel_mps2 = specific_force_body;
  } else {
    const Eigen::Vector3d gyro = options_.gyroscope_scale_misalignment * omega_body + bias_.gyro_radps +
                                 draw3(seed_, k_, kGyroWhite, gyro_white_sigma_);
    const Eigen::Vector3d accel = options_.accelerometer_scale_misalignment * specific_force_body +
                                  bias_.accel_mps2 + draw3(seed_, k_, kAccelWhite, accel_white_sigma_);
    m.gyro_radps = limit(gyro, options_.gyroscope_saturation_radps, options_.gyroscope_resolution_radps);
    m.accel_mps2 =
        limit(accel, options_.accelerometer_saturation_mps2, options_.accelerometer_resolution_mps2);
  }
  ++k_;
  stepBiasWalk(k_);
  return m;
}

void ImuSimulator::seek(std::int64_t sample_index) {
  if (sample_index < 0) {
    throw std::invalid_argument("ImuSimulator::seek: sample_index: expected >= 0, got " +
                                std::to_string(sample_index));
  }
  // Same additions in the same order as the sequential run, so the biases match bit for bit.
  bias_ = initialBiases();
  for (std::int64_t k = 1; k <= sample_index; ++k) stepBiasWalk(k);
  k_ = sample_index;
}

}  // namespace palsim::imu
