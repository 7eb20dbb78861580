// An LF-VIO / VINS-Mono estimator config (the file users pass as --calib, e.g. PALVIO's
// mindvision.yaml) read unchanged. The calibration part (model_type and its parameters, the annular
// mask, extrinsicRotation / extrinsicTranslation, td) is read by sim/io; the topics and the IMU
// noise keys by `palsim vio` for bags. This file maps the estimator's tuning keys onto vio.yaml
// options and accounts for every other key:
//
//   max_cnt            -> frontend.max_features
//   min_dist [px]      -> frontend.min_separation_deg: min_dist times the lens's angular size of a
//                         pixel at the middle of the band (mean of the radial and tangential sizes
//                         at four azimuths; the VIO separates features by angle, not by pixels)
//   equalize 0/1       -> frontend.equalize (CLAHE)
//   freq [Hz]          -> window.backend_rate_hz (VINS's rule; freq 0 means 100, as in VINS)
//   keyframe_parallax  -> window.keyframe_parallax_deg: VINS-Mono compares the mean parallax on the
//                         normalized plane with keyframe_parallax / 460 (about an angle near the
//                         centre); LF-VIO (model_type scaramuzza) compares 10 acos(f_i . f_j) with
//                         keyframe_parallax / 160, so the angle is keyframe_parallax / 1600 rad.
//                         palsim's parallax is rotation-compensated (LF-VIO's is not).
//   g_norm             -> imu.g_norm
//   estimate_td 0/1    -> online.estimate_td
//   estimate_extrinsic -> 0: fixed; 1: online.estimate_extrinsic; 2 (no prior):
//                         online.calibrate_extrinsic_rotation
//
// An option the --config file sets itself keeps the --config value (reported as overridden). Keys
// that the VIO does not use (output_path, F_threshold, max_solver_time, loop_closure, ...) are
// listed as ignored, with the reason where there is one. A mapped key of the wrong type or out of
// range is an InputError naming the file and the key.
#pragma once

#include <set>
#include <string>
#include <vector>

#include "sim/camera/camera.h"
#include "tools/vio_config.h"

namespace palsim::cli {

struct VinsConfigReport {
  std::vector<std::string> applied;     ///< "max_cnt 150 -> frontend.max_features 150"
  std::vector<std::string> overridden;  ///< "max_cnt (frontend.max_features: --config's value kept)"
  std::vector<std::string> ignored;     ///< "output_path", "freq (...)": keys the VIO does not use
};

/// True when `path` is an LF-VIO / VINS-Mono estimator config (a camodocal-style yaml with any of the
/// estimator's keys: imu_topic, image_topic, estimate_extrinsic, max_cnt, acc_n, ...), not a bare
/// camera calibration.
bool isVinsConfig(const std::string& path);

/// The "section.key" names a vio.yaml sets (an empty path: none).
std::set<std::string> vioConfigKeys(const std::string& path);

/// Applies the tuning keys of the LF-VIO / VINS config at `path` to `config` (see the top of this
/// file). camera: the calibration read from the same file (for min_dist). for_bag: the topics and the
/// IMU noise keys are used (a folder takes its noise from mav0/imu0/sensor.yaml: they are listed as
/// ignored then).
VinsConfigReport applyVinsConfig(const std::string& path, const camera::Camera& camera,
                                 const std::set<std::string>& explicit_keys, bool for_bag, VioConfig* config);

/// Degrees per pixel of `camera` at the middle of its band (see min_dist above).
double degreesPerPixelAtMidBand(const camera::Camera& camera);

}  // namespace palsim::cli
