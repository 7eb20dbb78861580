// The VIO's configuration file (vio.yaml): every option of vio::EstimatorOptions, strict (unknown
// keys and wrong types are errors naming file, line and key), and the same table writes the
// resolved configuration back out, commented (config/vio/vio.yaml is that output for the defaults;
// a test keeps the two identical).
#pragma once

#include <string>

#include "vio/estimator/estimator.h"

namespace palsim::cli {

struct VioConfig {
  vio::EstimatorOptions estimator;
  /// Take the IMU noise densities from the sequence's mav0/imu0/sensor.yaml when it has one
  /// (imu.noise_from_sequence); the values under imu: otherwise.
  bool noise_from_sequence = true;
};

/// Reads a vio.yaml over the defaults in `config` (absent keys keep their value). Throws
/// sequence::ConfigError "FILE:LINE: key: what was expected" for a bad file, and for options that
/// fail EstimatorOptions::validate (naming the option).
void loadVioConfig(const std::string& path, VioConfig* config);

/// The configuration as a commented vio.yaml that loadVioConfig reads back to the same values.
std::string writeVioConfig(const VioConfig& config);

}  // namespace palsim::cli
