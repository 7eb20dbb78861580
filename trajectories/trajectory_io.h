// Trajectory files in and out: TUM text files and EuRoC/ASL ground-truth csv (DESIGN.md §5).
//
//  - TUM: one pose per line, "t tx ty tz qx qy qz qw" separated by spaces or tabs, t in seconds
//    (decimal), quaternion in TUM order (x y z w). Lines starting with '#' and blank lines are
//    skipped.
//  - EuRoC state_groundtruth_estimate0/data.csv: comma separated,
//    "#timestamp, p_RS_R_x, p_RS_R_y, p_RS_R_z, q_RS_w, q_RS_x, q_RS_y, q_RS_z, v..., b_w..., b_a...",
//    t in integer nanoseconds, quaternion in EuRoC order (w x y z). Only the first 8 columns are
//    read; any further columns are ignored.
//
// Time is exact: TUM seconds are converted to int64 nanoseconds from the decimal string (rounded
// to the nearest nanosecond), never through a double, so "1403636579.763555527" becomes exactly
// 1403636579763555527 ns and write -> read is bit-exact in t_ns.
//
// Every reader validates each row and throws TrajectoryError "FILE: line N: what was expected" on:
// a wrong column count, a field that is not a number, a non-finite number, a quaternion whose norm
// is farther than kQuaternionNormTolerance from 1 (smaller deviations, e.g. from printing with few
// digits, are normalised away), a time stamp not strictly greater than the previous one, and a file
// without any pose.
#pragma once

#include <string>

#include "trajectories/timed_pose.h"

namespace palsim::trajectories {

/// |q| must lie within 1 ± this for a quaternion read from a file; it is then normalised.
inline constexpr double kQuaternionNormTolerance = 1e-2;

/// TUM file: "t[s] tx ty tz qx qy qz qw" (qx qy qz qw order), exactly 8 columns per pose.
PoseList readTumFile(const std::string& path);

/// EuRoC ground truth csv (state_groundtruth_estimate0/data.csv): "t[ns], px, py, pz, qw, qx, qy,
/// qz, ..." (qw qx qy qz order); at least 8 columns, the rest (velocity, biases) is ignored. The
/// '#' header line is optional.
PoseList readEurocGroundTruth(const std::string& path);

/// Any trajectory a user hands palsim, detected by content rather than by name:
///  - a directory is a generated sequence (DESIGN.md §5): DIR/groundtruth.tum, or, when that does
///    not exist, DIR/mav0/state_groundtruth_estimate0/data.csv (a EuRoC/ASL sequence folder);
///  - a file whose first non-blank line is a '#' header naming "timestamp" with commas, or whose
///    first data line is comma separated, is EuRoC;
///  - anything else is read as TUM (whose reader says so when a stamp looks like nanoseconds).
PoseList readTrajectoryFile(const std::string& path);

/// Writes a TUM file with a "# t[s] tx ty tz qx qy qz qw" header: t with 9 decimals (exact
/// nanoseconds), positions and quaternions as the shortest digits that read back to the same double.
/// Written to `path + ".tmp"` and renamed over `path`, so an interrupted write never leaves a file
/// that looks complete. Throws TrajectoryError when the file cannot be written.
void writeTum(const std::string& path, const PoseList& poses);
/// The text writeTum writes, for callers that write it themselves (several files all or nothing);
/// `path` only names the file in the TrajectoryError for a non-finite or out-of-order pose.
std::string formatTum(const PoseList& poses, const std::string& path);

/// Formats t_ns as seconds with exactly 9 decimals ("-0.000000001", "1403636579.763555527").
std::string formatSeconds(std::int64_t t_ns);

/// Parses a decimal seconds string ("12", "-0.5", "1403636579.763555527", "1.4e9") to nanoseconds,
/// rounding half away from zero at the nanosecond. Returns false for anything else or on overflow.
bool parseSecondsToNs(const std::string& text, std::int64_t* t_ns);

}  // namespace palsim::trajectories
