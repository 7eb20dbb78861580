// Trajectory specs: the YAML description of where the simulated body goes, parsed into resolved
// values (every default filled in), echoed back for sequence.yaml, and built into a Trajectory.
//
// Three types (keys in snake_case with their unit in the name; times in seconds, lengths in metres):
//
//   type: palvio_motion        # generatePalvioMotion (motion_generator.h); every key optional
//   duration_s: 60             # ... and the other PalvioMotionOptions fields under their own names:
//   seed: 1                    # x_min_m x_max_m y_min_m y_max_m wall_margin_m z_min_m z_max_m
//                              # max_speed_mps max_accel_mps2 yaw_rate_peak_radps max_tilt_deg
//                              # knot_spacing_s start_still_s
//
//   type: waypoints            # fitTrajectory through timed waypoints (fit.h)
//   waypoints:                 # >= 2, t_s strictly increasing; q_xyzw (x y z w, Hamilton,
//     - {t_s: 0.0, p: [0, 0, 1.2], q_xyzw: [0, 0, 0, 1]}     # R_world_body) optional: identity
//     - {t_s: 2.0, p: [1, 0, 1.2]}
//   fit: {knot_spacing_s: 0.05}  # optional FitOptions: knot_spacing_s position_weight
//                                # rotation_weight jerk_weight angular_jerk_weight max_iterations
//
//   type: file                 # a TUM / EuRoC trajectory (trajectory_io.h readTrajectoryFile), fitted
//   path: gt/data.csv          # relative to the folder of the spec file (base_dir)
//   start_s: 0.0               # optional: skip this long after the file's first pose
//   duration_s: 30.0           # optional: keep this long from there (null / absent: to the end)
//   fit: {...}                 # optional FitOptions as above
//   The trajectory keeps the file's own time stamps (its valid range starts at the first kept pose).
//
// Errors are TrajectoryError naming the file (`where`), the line and the key path, e.g.
//   "spec.yaml: line 3: duration_s: expected a number, got 'abc'",
//   "spec.yaml: line 4: unknown key 'duraton_s' for type palvio_motion (allowed: type, duration_s, ...)",
//   "spec.yaml: line 2: duration_s must be in [1, 3600] s, got -1".
#pragma once

#include <yaml-cpp/yaml.h>

#include <cstdint>
#include <optional>
#include <string>
#include <variant>

#include "trajectories/fit.h"
#include "trajectories/motion_generator.h"
#include "trajectories/spline.h"

namespace palsim::trajectories {

/// `type: file`: poses from a trajectory file (or a sequence folder), fitted with a spline.
struct FileTrajectorySpec {
  std::string path;                  ///< absolute, lexically normal (resolved against the spec's folder)
  double start_s = 0.0;              ///< keep poses from t_first + start_s [s], >= 0 ...
  std::optional<double> duration_s;  ///< ... to t_first + start_s + duration_s [s], > 0; none: to the end
  FitOptions fit;
};

/// A parsed spec with every value resolved. `where` names its origin in error messages.
struct TrajectorySpec {
  std::string where;  ///< a file name, or e.g. "config.yaml: trajectory"
  std::variant<PalvioMotionOptions, WaypointsSpec, FileTrajectorySpec> kind;
};

/// "palvio_motion", "waypoints" or "file".
std::string specTypeName(const TrajectorySpec& spec);

/// Parses a spec map. where: the origin for messages; base_dir: the folder relative paths start from.
/// Validates every value (the options' validate(), waypoint order and quaternions, that a file path
/// exists) and throws TrajectoryError naming where, line and key.
TrajectorySpec parseTrajectorySpec(const YAML::Node& node, const std::string& where,
                                   const std::string& base_dir);

/// Reads and parses a spec file (where = path, base_dir = its folder). Throws TrajectoryError when the
/// file cannot be read or is not valid YAML (naming the file and line), or as parseTrajectorySpec.
TrajectorySpec loadTrajectorySpec(const std::string& path);

/// The resolved spec as YAML: every key of its type with the value used (defaults filled in), doubles
/// in their shortest round-trip form, so that parseTrajectorySpec of it gives the same values again
/// (a file path is written resolved, i.e. absolute).
YAML::Node specToYaml(const TrajectorySpec& spec);

/// Command-line style overrides. duration_s: palvio_motion's duration, or a file's duration_s (from
/// its start_s); a waypoints spec has no duration to override (TrajectoryError). seed: palvio_motion's
/// seed; ignored by the other types, which draw nothing at random. Re-validates (TrajectoryError).
void applyOverrides(TrajectorySpec* spec, std::optional<double> duration_s,
                    std::optional<std::uint64_t> seed);

/// The trajectory of the spec: generatePalvioMotion, trajectoryFromWaypoints, or the file read with
/// readTrajectoryFile, cut to [start_s, start_s + duration_s] after its first pose and fitted.
/// Errors are TrajectoryError prefixed with spec.where.
Trajectory buildTrajectory(const TrajectorySpec& spec);

}  // namespace palsim::trajectories
