// A complete LF-VIO / VINS-Mono estimator config for a generated sequence (calib/lfvio_config.yaml),
// in their OpenCV FileStorage "%YAML:1.0" format: topics, the lens (camodocal keys; model_type
// scaramuzza with 5 poly + 20 inv_poly coefficients and the affine terms, or MEI / KANNALA_BRANDT /
// PINHOLE), LF-VIO's annular mask keys, the extrinsic imu^R_cam / imu^T_cam, td, the IMU noise in
// VINS's discrete convention and g_norm. Someone running LF-VIO changes nothing but output_path.
//
// IMU noise: VINS-Mono's pre-integration (integration_base.h, midpoint) propagates per-sample noise
// ACC_N, GYR_N and per-step bias noise ACC_W, GYR_W; the values written are the ones for which that
// covariance grows like the simulated discrete noise does: ACC_N = sigma_a sqrt(2 / dt),
// GYR_N = sigma_g sqrt(2 / dt), ACC_W = sigma_ba / sqrt(dt), GYR_W = sigma_bg / sqrt(dt), with the
// Kalibr densities sigma and dt = 1 / imu rate. The derivation is in sim/imu/imu_model.h (toVins).
#pragma once

#include <string>

#include "sim/io/calibration_io.h"
#include "sim/sequence/config.h"

namespace palsim::sequence {

/// The annular mask LF-VIO needs: the calibration's own if it has one, else derived from the lens
/// band (centre = where the optical axis projects; min_r = the largest radius of the inner band edge,
/// max_r = the smallest of the outer edge, over 3600 azimuths, so the annulus lies inside the band).
io::AnnularMask annularMaskOf(const io::Calibration& calib);

/// The config text. Throws ConfigError for a lens LF-VIO cannot read (double sphere, EUCM).
std::string lfvioConfigYaml(const io::Calibration& calib, const SequenceConfig& config, const RosTopics& topics);

}  // namespace palsim::sequence
