// Run-file readers, scoring, table, summary line and JSON of a VIO run (vio_report.h); the pictures
// and the report folder are in vio_report_plots.cpp.
#include "eval/vio_report.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <set>
#include <stdexcept>
#include <utility>

#include "eval/eval_internal.h"
#include "eval/trajectory_report.h"
#include "trajectories/trajectory_io.h"

namespace palsim::eval {

namespace fs = std::filesystem;
namespace tj = trajectories;
using internal::CsvFile;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kRadToDeg = 180.0 / std::numbers::pi;

constexpr const char* kFrameColumns[] = {"t_ns",         "t_imu_ns",  "status",      "keyframe",   "features",
                                         "features_neg", "landmarks", "ms_frontend", "ms_backend", "ms_total",
                                         "vx",           "vy",        "vz",          "ba_x",       "ba_y",
                                         "ba_z",         "bg_x",      "bg_y",        "bg_z",       "td_s"};
/// Optional: the frame's estimated T_body_cam (read when all seven are there).
constexpr const char* kExtrinsicColumns[] = {"ex_px", "ex_py", "ex_pz", "ex_qx", "ex_qy", "ex_qz", "ex_qw"};
constexpr const char* kInitColumns[] = {"init", "t_ns", "t_imu_ns", "px",   "py",  "pz", "qx",
                                        "qy",   "qz",   "qw",       "vx",   "vy",  "vz", "ba_x",
                                        "ba_y", "ba_z", "bg_x",     "bg_y", "bg_z"};

template <std::size_t N>
std::string joined(const char* const (&names)[N]) {
  std::string s;
  for (std::size_t i = 0; i < N; ++i) {
    if (i > 0) s += ',';
    s += names[i];
  }
  return s;
}

/// Column index of every required name, in order; located errors for a missing header or column and
/// for a name that appears twice.
template <std::size_t N>
std::vector<std::size_t> requiredColumns(const CsvFile& f, const char* const (&names)[N]) {
  if (f.header.empty())
    internal::csvFail(f.path, f.rows.empty() ? 0 : f.rows.front().line,
                      "expected the header line '#" + joined(names) + "' before the data");
  std::set<std::string> seen;
  for (const std::string& h : f.header)
    if (!h.empty() && !seen.insert(h).second)
      internal::csvFail(f.path, f.header_line, "header: column '" + h + "' appears twice");
  std::vector<std::size_t> cols;
  for (const char* name : names) {
    const std::optional<std::size_t> c = f.column(name);
    if (!c)
      internal::csvFail(f.path, f.header_line,
                        std::string("header: missing the required column '") + name + "' (expected '#" +
                            joined(names) + "'; further columns are allowed)");
    cols.push_back(*c);
  }
  return cols;
}

void requireColumnCount(const CsvFile& f, const CsvFile::Row& row) {
  if (row.fields.size() != f.header.size())
    internal::csvFail(f.path, row.line,
                      "expected " + std::to_string(f.header.size()) +
                          " comma-separated columns as in the header on line " +
                          std::to_string(f.header_line) + ", got " + std::to_string(row.fields.size()));
}

int countField(const CsvFile& f, const CsvFile::Row& row, std::size_t col, const char* name) {
  const std::int64_t v = internal::csvInt(f, row, col, name);
  if (v < 0 || v > 100'000'000)
    internal::csvFail(f.path, row.line,
                      std::string("column '") + name + "': expected a count >= 0, got " + std::to_string(v));
  return static_cast<int>(v);
}

double msField(const CsvFile& f, const CsvFile::Row& row, std::size_t col, const char* name) {
  const double v = internal::csvNumber(f, row, col, name, true);
  if (v < 0)
    internal::csvFail(
        f.path, row.line,
        std::string("column '") + name + "': expected a time >= 0 ms or nan, got " + row.fields[col]);
  return v;
}

void requireIncreasing(const CsvFile& f, const CsvFile::Row& row, const char* name, std::int64_t prev,
                       std::int64_t now) {
  if (now <= prev)
    internal::csvFail(f.path, row.line,
                      std::string("column '") + name + "': expected a stamp after the previous row's " +
                          std::to_string(prev) + ", got " + std::to_string(now));
}

std::string fmt(double v, int prec = 4) { return internal::fixed(v, prec); }

std::string fmtG(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

/// The quaternion of four columns (x, y, z, w read in that order), normalised; a located error
/// naming the columns when its norm is not 1 within 1e-2.
Eigen::Quaterniond unitQuaternion(const CsvFile& f, const CsvFile::Row& row, const double (&xyzw)[4],
                                  const std::string& columns) {
  const Eigen::Quaterniond q(xyzw[3], xyzw[0], xyzw[1], xyzw[2]);
  if (!(std::abs(q.norm() - 1.0) <= 1e-2))
    internal::csvFail(f.path, row.line,
                      "columns '" + columns + "': expected a unit quaternion, got norm " + fmtG(q.norm()));
  return q.normalized();
}

double secondsFrom(std::int64_t t0_ns, std::int64_t t_ns) { return static_cast<double>(t_ns - t0_ns) * 1e-9; }

/// Angle between the body's "up" (world z in body axes) of two orientations [deg]: roll/pitch error.
double gravityErrorDeg(const Eigen::Quaterniond& q_world_body_est,
                       const Eigen::Quaterniond& q_world_body_gt) {
  const Eigen::Vector3d a = q_world_body_est.conjugate() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d b = q_world_body_gt.conjugate() * Eigen::Vector3d::UnitZ();
  return std::atan2(a.cross(b).norm(), a.dot(b)) * kRadToDeg;
}

/// RMS distance of the columns from their centroid (rows: the coordinates used).
double rmsSpread(const Eigen::MatrixXd& p) {
  if (p.cols() == 0) return 0;
  const Eigen::VectorXd mu = p.rowwise().mean();
  return std::sqrt((p.colwise() - mu).squaredNorm() / static_cast<double>(p.cols()));
}

/// Umeyama scale s of p_est ≈ s R p_gt + t (the estimate's size relative to the truth).
double scaleOfEstimate(const Eigen::Matrix3Xd& p_est, const Eigen::Matrix3Xd& p_gt) {
  return tj::alignPositions(p_est, p_gt, tj::Alignment::kSim3).scale;
}

tj::ErrorStats statsOfFinite(const std::vector<double>& values) {
  std::vector<double> v;
  v.reserve(values.size());
  for (const double x : values)
    if (std::isfinite(x)) v.push_back(x);
  return tj::errorStats(std::move(v));
}

TimingStats timingOf(const std::vector<VioFrame>& frames, double VioFrame::*field) {
  std::vector<double> v;
  for (const VioFrame& f : frames)
    if (std::isfinite(f.*field)) v.push_back(f.*field);
  TimingStats t;
  t.count = v.size();
  if (v.empty()) return t;
  double sum = 0;
  for (const double x : v) sum += x;
  t.mean = sum / static_cast<double>(v.size());
  t.max = *std::max_element(v.begin(), v.end());
  t.median = internal::percentile(&v, 0.5);
  t.p99 = internal::percentile(&v, 0.99);
  return t;
}

/// Whether a TUM file has a pose line (true when it cannot be read: the reader then says why).
bool hasDataLines(const std::string& path) {
  std::ifstream in(path);
  if (!in) return true;
  std::string line;
  while (std::getline(in, line)) {
    const auto b = line.find_first_not_of(" \t\r");
    if (b != std::string::npos && line[b] != '#') return true;
  }
  return false;
}

nlohmann::ordered_json statsJson(const tj::ErrorStats& s) {
  return {{"count", s.count},   {"rmse", s.rmse}, {"mean", s.mean},
          {"median", s.median}, {"min", s.min},   {"max", s.max}};
}

nlohmann::ordered_json timingJson(const TimingStats& t) {
  return {{"count", t.count}, {"mean", t.mean}, {"median", t.median}, {"p99", t.p99}, {"max", t.max}};
}

}  // namespace

const char* toString(VioFrameStatus s) {
  switch (s) {
    case VioFrameStatus::kInitializing:
      return "initializing";
    case VioFrameStatus::kInitialized:
      return "initialized";
    case VioFrameStatus::kTracking:
      return "tracking";
    case VioFrameStatus::kFailed:
      return "failed";
    case VioFrameStatus::kSkipped:
      return "skipped";
  }
  return "?";
}

// ---------------------------------------------------------------------------------------------
// Readers.

std::vector<VioFrame> readVioFramesCsv(const std::string& path, VioFramesColumns* columns) {
  const CsvFile f = internal::readCsvFile(path);
  const std::vector<std::size_t> c = requiredColumns(f, kFrameColumns);
  VioFramesColumns optional;
  const std::optional<std::size_t> c_message = f.column("message");
  optional.message = c_message.has_value();
  std::vector<std::size_t> c_ex;
  std::string missing;
  for (const char* name : kExtrinsicColumns) {
    if (const std::optional<std::size_t> col = f.column(name))
      c_ex.push_back(*col);
    else
      missing += std::string(missing.empty() ? "" : ",") + name;
  }
  optional.extrinsic = missing.empty();
  if (c_ex.empty())
    optional.extrinsic_note = "frames.csv has no columns " + joined(kExtrinsicColumns);
  else if (!optional.extrinsic)
    optional.extrinsic_note = "frames.csv has only some of the columns " + joined(kExtrinsicColumns) +
                              " (missing " + missing + "); the extrinsic is not read";
  if (columns) *columns = optional;
  std::vector<VioFrame> out;
  out.reserve(f.rows.size());
  for (const CsvFile::Row& row : f.rows) {
    requireColumnCount(f, row);
    VioFrame fr;
    fr.t_ns = internal::csvInt(f, row, c[0], kFrameColumns[0]);
    fr.t_imu_ns = internal::csvInt(f, row, c[1], kFrameColumns[1]);
    const std::string& st = row.fields[c[2]];
    bool known = false;
    for (const VioFrameStatus s :
         {VioFrameStatus::kInitializing, VioFrameStatus::kInitialized, VioFrameStatus::kTracking,
          VioFrameStatus::kFailed, VioFrameStatus::kSkipped}) {
      if (st == toString(s)) {
        fr.status = s;
        known = true;
      }
    }
    if (!known)
      internal::csvFail(
          path, row.line,
          "column 'status': expected initializing, initialized, tracking, failed or skipped, got '" + st +
              "'");
    const std::int64_t kf = internal::csvInt(f, row, c[3], kFrameColumns[3]);
    if (kf != 0 && kf != 1)
      internal::csvFail(path, row.line, "column 'keyframe': expected 0 or 1, got " + row.fields[c[3]]);
    fr.keyframe = kf == 1;
    fr.features = countField(f, row, c[4], kFrameColumns[4]);
    fr.features_neg = countField(f, row, c[5], kFrameColumns[5]);
    if (fr.features_neg > fr.features)
      internal::csvFail(path, row.line,
                        "column 'features_neg': expected at most features (" + std::to_string(fr.features) +
                            "), got " + std::to_string(fr.features_neg));
    fr.landmarks = countField(f, row, c[6], kFrameColumns[6]);
    fr.ms_frontend = msField(f, row, c[7], kFrameColumns[7]);
    fr.ms_backend = msField(f, row, c[8], kFrameColumns[8]);
    fr.ms_total = msField(f, row, c[9], kFrameColumns[9]);
    double v[10];
    for (int k = 0; k < 10; ++k) v[k] = internal::csvNumber(f, row, c[10 + k], kFrameColumns[10 + k], true);
    fr.v_world = {v[0], v[1], v[2]};
    fr.b_a = {v[3], v[4], v[5]};
    fr.b_g = {v[6], v[7], v[8]};
    fr.td_s = v[9];
    if (optional.message) {
      const std::string& m = row.fields[*c_message];
      if (m.empty())
        internal::csvFail(path, row.line,
                          "column 'message': expected a text ('-' when there is none), got an empty field");
      if (m != "-") fr.message = m;
    }
    if (optional.extrinsic) {
      double e[7];
      int finite = 0;
      for (int k = 0; k < 7; ++k) {
        e[k] = internal::csvNumber(f, row, c_ex[static_cast<std::size_t>(k)], kExtrinsicColumns[k], true);
        finite += std::isfinite(e[k]) ? 1 : 0;
      }
      if (finite == 7) {
        fr.p_body_cam = {e[0], e[1], e[2]};
        fr.q_body_cam = unitQuaternion(f, row, {e[3], e[4], e[5], e[6]}, "ex_qx,ex_qy,ex_qz,ex_qw");
      } else if (finite > 0) {
        internal::csvFail(path, row.line,
                          "columns '" + joined(kExtrinsicColumns) +
                              "': expected 7 numbers (the frame's T_body_cam) or 7 nan (no state), got " +
                              std::to_string(finite) + " numbers");
      }
    }
    if (!out.empty()) {
      requireIncreasing(f, row, "t_ns", out.back().t_ns, fr.t_ns);
      requireIncreasing(f, row, "t_imu_ns", out.back().t_imu_ns, fr.t_imu_ns);
    }
    out.push_back(fr);
  }
  return out;
}

std::vector<VioInitFrame> readVioInitCsv(const std::string& path) {
  const CsvFile f = internal::readCsvFile(path);
  const std::vector<std::size_t> c = requiredColumns(f, kInitColumns);
  std::vector<VioInitFrame> out;
  out.reserve(f.rows.size());
  for (const CsvFile::Row& row : f.rows) {
    requireColumnCount(f, row);
    VioInitFrame r;
    const std::int64_t init = internal::csvInt(f, row, c[0], "init");
    if (init < 0 || init > 1'000'000)
      internal::csvFail(path, row.line, "column 'init': expected 0, 1, 2, ..., got " + row.fields[c[0]]);
    r.init = static_cast<int>(init);
    r.t_ns = internal::csvInt(f, row, c[1], "t_ns");
    r.t_imu_ns = internal::csvInt(f, row, c[2], "t_imu_ns");
    double v[16];
    for (int k = 0; k < 16; ++k) v[k] = internal::csvNumber(f, row, c[3 + k], kInitColumns[3 + k], false);
    r.p_world_body = {v[0], v[1], v[2]};
    r.q_world_body = unitQuaternion(f, row, {v[3], v[4], v[5], v[6]}, "qx,qy,qz,qw");
    r.v_world = {v[7], v[8], v[9]};
    r.b_a = {v[10], v[11], v[12]};
    r.b_g = {v[13], v[14], v[15]};
    if (!out.empty()) {
      if (r.init < out.back().init)
        internal::csvFail(path, row.line,
                          "column 'init': " + std::to_string(r.init) + " after " +
                              std::to_string(out.back().init) +
                              " (expected the inits in increasing order, each init's rows together)");
      if (r.init == out.back().init) requireIncreasing(f, row, "t_imu_ns", out.back().t_imu_ns, r.t_imu_ns);
    }
    out.push_back(r);
  }
  return out;
}

void VioReportOptions::validate() const {
  auto bad = [](const std::string& field, const std::string& what, double v) {
    throw EvalError("VioReportOptions." + field + ": expected " + what + ", got " + fmtG(v));
  };
  try {
    trajectory.validate();
  } catch (const std::invalid_argument& e) {
    throw EvalError(std::string("VioReportOptions.trajectory.") + e.what());
  }
  auto positive = [&](const char* field, double v) {
    if (!(v > 0 && std::isfinite(v))) bad(field, "> 0", v);
  };
  positive("motion_speed_mps", motion_speed_mps);
  positive("motion_rate_radps", motion_rate_radps);
  positive("min_window_spread_m", min_window_spread_m);
  positive("scale_window_s", scale_window_s);
  positive("min_scale_window_spread_m", min_scale_window_spread_m);
  if (!(timing_bin_ms >= 0 && std::isfinite(timing_bin_ms)))
    bad("timing_bin_ms", ">= 0 (0 = automatic)", timing_bin_ms);
  positive("td_converged_ms", td_converged_ms);
  positive("ex_rot_converged_deg", ex_rot_converged_deg);
  positive("ex_trans_converged_mm", ex_trans_converged_mm);
}

// ---------------------------------------------------------------------------------------------
// Scoring.

namespace {

std::optional<std::int64_t> firstMotion(const std::vector<GroundTruthState>& states,
                                        const VioReportOptions& o) {
  for (std::size_t k = 0; k < states.size(); ++k) {
    double rate = 0;
    const std::size_t a = k + 1 < states.size() ? k : (k > 0 ? k - 1 : k);
    if (a + 1 < states.size()) {
      const double dt = secondsFrom(states[a].t_ns, states[a + 1].t_ns);
      rate = states[a].q_world_body.angularDistance(states[a + 1].q_world_body) / dt;
    }
    if (states[k].v_world.norm() > o.motion_speed_mps || rate > o.motion_rate_radps) return states[k].t_ns;
  }
  return std::nullopt;
}

VioInitScore scoreInit(const std::vector<VioInitFrame>& rows, const std::vector<GroundTruthState>& states,
                       const std::vector<VioFrame>& frames, const std::optional<std::int64_t>& first_motion,
                       const VioReportOptions& o) {
  VioInitScore s;
  s.init = rows.front().init;
  s.window_frames = rows.size();
  const VioInitFrame& last = rows.back();
  s.t_init_ns = last.t_imu_ns;
  if (first_motion) s.time_to_init_s = secondsFrom(*first_motion, s.t_init_ns);
  for (auto it = frames.rbegin(); it != frames.rend(); ++it) {
    if (it->status == VioFrameStatus::kFailed && it->t_imu_ns < s.t_init_ns) {
      s.time_since_failure_s = secondsFrom(it->t_imu_ns, s.t_init_ns);
      break;
    }
  }
  std::vector<GroundTruthState> gt;
  for (const VioInitFrame& r : rows) {
    const std::optional<GroundTruthState> g = interpolateState(states, r.t_imu_ns);
    if (!g) {
      s.note = "window frame at t_imu " + std::to_string(r.t_imu_ns) + " ns lies outside the ground truth";
      return s;
    }
    gt.push_back(*g);
  }
  const GroundTruthState& g_init = gt.back();
  s.gravity_err_deg = gravityErrorDeg(last.q_world_body, g_init.q_world_body);
  s.bg_err_radps = (last.b_g - g_init.b_g).norm();
  s.ba_err_mps2 = (last.b_a - g_init.b_a).norm();

  const Eigen::Index n = static_cast<Eigen::Index>(rows.size());
  Eigen::Matrix3Xd p_est(3, n), p_gt(3, n);
  for (Eigen::Index k = 0; k < n; ++k) {
    p_est.col(k) = rows[static_cast<std::size_t>(k)].p_world_body;
    p_gt.col(k) = gt[static_cast<std::size_t>(k)].p_world_body;
  }
  s.window_spread_m = rmsSpread(p_gt);
  std::vector<std::string> notes;
  if (n >= 3 && s.window_spread_m >= o.min_window_spread_m) {
    s.scale_err_pct = (scaleOfEstimate(p_est, p_gt) - 1.0) * 100.0;
  } else {
    notes.push_back("scale not scored: the window's " + std::to_string(n) +
                    " ground-truth positions spread " + fmt(s.window_spread_m, 4) + " m (RMS), below " +
                    fmt(o.min_window_spread_m, 4) + " m or fewer than 3");
  }
  // Velocity: the window's yaw from its positions, or from the init frame's orientation.
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  const double xy_spread = rmsSpread(p_gt.topRows(2));
  if (n >= 2 && xy_spread >= o.min_window_spread_m) {
    R = tj::alignPositions(p_gt, p_est, tj::Alignment::kPosYaw).R_gt_est;
    s.velocity_alignment = "posyaw";
  } else {
    const Eigen::Matrix3d R_rel =
        g_init.q_world_body.toRotationMatrix() * last.q_world_body.toRotationMatrix().transpose();
    R = Eigen::AngleAxisd(std::atan2(R_rel(1, 0), R_rel(0, 0)), Eigen::Vector3d::UnitZ()).toRotationMatrix();
    s.velocity_alignment = "orientation";
  }
  double sum_sq = 0;
  for (std::size_t k = 0; k < rows.size(); ++k) sum_sq += (gt[k].v_world - R * rows[k].v_world).squaredNorm();
  s.velocity_err_rms_mps = std::sqrt(sum_sq / static_cast<double>(rows.size()));
  for (std::size_t k = 0; k < notes.size(); ++k) {
    if (k > 0) s.note += "; ";
    s.note += notes[k];
  }
  return s;
}

/// Whether a frame's estimate (one of its fields, read by `get`) takes more than one value over
/// the frames that have it.
template <typename Get>
bool estimateChanges(const std::vector<VioFrame>& frames, Get get) {
  const VioFrame* first = nullptr;
  for (const VioFrame& f : frames) {
    const auto v = get(f);
    if (!v) continue;
    if (!first)
      first = &f;
    else if (*v != *get(*first))
      return true;
  }
  return false;
}

/// The convergence of one per-frame error (see VioCalibConvergence); `note` says why there is none
/// when no frame has it.
VioCalibConvergence convergenceOf(const VioRunScore& s, double VioFrameScore::*err, double threshold,
                                  bool estimated, const std::string& note) {
  VioCalibConvergence c;
  c.threshold = threshold;
  c.estimated = estimated;
  std::optional<std::size_t> last_above;  // the last frame whose |error| is not below the threshold
  std::optional<std::size_t> first;
  for (std::size_t k = 0; k < s.frame_scores.size(); ++k) {
    const double e = s.frame_scores[k].*err;
    if (!std::isfinite(e)) continue;
    if (!first) first = k;
    ++c.frames;
    c.final_err = e;
    c.max_abs_err = std::isnan(c.max_abs_err) ? std::abs(e) : std::max(c.max_abs_err, std::abs(e));
    if (!(std::abs(e) < threshold)) last_above = k;
  }
  if (c.frames == 0) {
    c.note = note;
    return c;
  }
  c.available = true;
  // The first frame with an error after the last one above the threshold.
  std::optional<std::size_t> from = last_above ? std::nullopt : first;
  if (last_above)
    for (std::size_t k = *last_above + 1; k < s.frame_scores.size() && !from; ++k)
      if (std::isfinite(s.frame_scores[k].*err)) from = k;
  if (from) c.converged_s = secondsFrom(s.t0_ns, s.frames[*from].t_imu_ns);
  return c;
}

/// est.tum split at the failed frames (a pose at a failure's instant belongs to the segment that
/// failure ends), each segment evaluated on its own.
std::vector<VioSegment> segmentsOf(const tj::PoseList& gt, const tj::PoseList& est,
                                   const std::vector<VioFailure>& failures, const tj::EvalOptions& o) {
  std::vector<std::int64_t> t_fail;
  for (const VioFailure& f : failures) t_fail.push_back(f.t_imu_ns);
  auto segmentOf = [&](const tj::TimedPose& p) {
    return static_cast<std::size_t>(
        std::lower_bound(t_fail.begin(), t_fail.end(), p.t_ns + o.est_time_offset_ns) - t_fail.begin());
  };
  std::vector<VioSegment> out;
  for (std::size_t b = 0; b < est.size();) {
    const std::size_t k = segmentOf(est[b]);
    std::size_t e = b;
    while (e < est.size() && segmentOf(est[e]) == k) ++e;
    VioSegment seg;
    seg.first_pose = b;
    seg.poses = e - b;
    seg.t_start_ns = est[b].t_ns + o.est_time_offset_ns;
    seg.t_end_ns = est[e - 1].t_ns + o.est_time_offset_ns;
    if (k < t_fail.size()) seg.ended_by = k;
    const tj::PoseList part(est.begin() + static_cast<std::ptrdiff_t>(b),
                            est.begin() + static_cast<std::ptrdiff_t>(e));
    try {
      const tj::EvalResult r = tj::evaluate(gt, part, o);
      seg.ate_available = true;
      seg.matched = r.matches.size();
      seg.length_m = r.matched_gt_path_length_m;
      seg.ate_m = r.ate_m;
    } catch (const tj::TrajectoryError& err) {
      seg.note = err.what();
    }
    out.push_back(seg);
    b = e;
  }
  return out;
}

}  // namespace

VioRunScore scoreVioRun(const std::string& seq_dir, const std::string& run_dir,
                        const VioReportOptions& options) {
  options.validate();
  VioRunScore s;
  s.seq_dir = seq_dir;
  s.run_dir = run_dir;
  s.options = options;
  std::error_code ec;
  if (!fs::is_directory(seq_dir, ec))
    throw EvalError(seq_dir + ": not a folder (expected a palsim sequence)");
  if (!fs::is_directory(run_dir, ec))
    throw EvalError(run_dir + ": not a folder (expected a VIO run folder with est.tum)");

  // Ground truth.
  const fs::path seq(seq_dir), run(run_dir);
  s.gt_path = fs::exists(seq / "groundtruth.tum", ec)
                  ? (seq / "groundtruth.tum").string()
                  : (seq / "mav0/state_groundtruth_estimate0/data.csv").string();
  tj::PoseList gt;
  try {
    gt = tj::readTrajectoryFile(seq_dir);
  } catch (const tj::TrajectoryError& e) {
    throw EvalError(e.what());
  }
  s.gt_poses = gt.size();
  s.t0_ns = gt.front().t_ns;
  s.t_end_ns = gt.back().t_ns;
  s.states_path = (seq / "mav0/state_groundtruth_estimate0/data.csv").string();
  if (!fs::exists(s.states_path, ec))
    throw EvalError(s.states_path + ": missing (the ground-truth velocities and biases of the sequence)");
  const std::vector<GroundTruthState> states = readGroundTruthStates(s.states_path);
  s.gt_states = states.size();
  s.first_motion_ns = firstMotion(states, options);
  s.td_true = sequenceTd(seq_dir);
  s.T_body_cam_true = sequenceTBodyCam(seq_dir);

  // Run files (read all before scoring: a bad file fails early).
  s.est_path = (run / options.est_file).string();
  if (!fs::exists(s.est_path, ec))
    throw EvalError(s.est_path +
                    ": missing (expected the estimate's trajectory, TUM 't_s tx ty tz qx qy qz qw')");
  tj::PoseList est;
  if (hasDataLines(s.est_path)) {
    try {
      est = tj::readTumFile(s.est_path);
    } catch (const tj::TrajectoryError& e) {
      throw EvalError(e.what());
    }
  }
  s.est_poses = est.size();
  s.frames_path = (run / "frames.csv").string();
  if (fs::exists(s.frames_path, ec)) {
    s.frames = readVioFramesCsv(s.frames_path, &s.columns);
    s.frames_available = true;
  } else {
    s.frames_note = "not available: " + s.frames_path + " not found";
  }
  s.init_path = (run / "init.csv").string();
  std::vector<VioInitFrame> init_rows;
  if (fs::exists(s.init_path, ec)) {
    init_rows = readVioInitCsv(s.init_path);
    s.init_available = true;
    if (init_rows.empty()) s.init_note = "init.csv has no rows (no initialization succeeded)";
  } else {
    s.init_note = "not available: " + s.init_path + " not found";
  }

  // Trajectory.
  if (est.empty()) {
    s.trajectory_note = "not available: " + s.est_path + " has no poses (the estimator never initialized?)";
  } else {
    try {
      s.trajectory = tj::evaluate(gt, est, options.trajectory);
      s.trajectory_available = true;
    } catch (const tj::TrajectoryError& e) {
      s.trajectory_note = std::string("not available: ") + e.what();
    }
  }
  // Per pose: gravity error; sliding-window scale.
  std::vector<Eigen::Vector3d> pose_p_est, pose_p_gt;
  for (const tj::TimedPose& p : est) {
    const std::int64_t t = p.t_ns + options.trajectory.est_time_offset_ns;
    const std::optional<GroundTruthState> g = interpolateState(states, t);
    if (!g) continue;
    s.pose_t_ns.push_back(t);
    s.gravity_err_deg.push_back(gravityErrorDeg(p.q_world_body, g->q_world_body));
    pose_p_est.push_back(p.p_world_body);
    pose_p_gt.push_back(g->p_world_body);
  }
  s.gravity_err_deg_stats = tj::errorStats(s.gravity_err_deg);
  const std::int64_t window_ns = std::llround(options.scale_window_s * 1e9);
  std::size_t begin = 0;
  for (std::size_t k = 0; k < s.pose_t_ns.size(); ++k) {
    if (s.pose_t_ns[k] - s.pose_t_ns.front() < window_ns) continue;
    while (s.pose_t_ns[begin] <= s.pose_t_ns[k] - window_ns) ++begin;
    const Eigen::Index n = static_cast<Eigen::Index>(k - begin + 1);
    if (n < 3) continue;
    Eigen::Matrix3Xd pe(3, n), pg(3, n);
    for (Eigen::Index j = 0; j < n; ++j) {
      pe.col(j) = pose_p_est[begin + static_cast<std::size_t>(j)];
      pg.col(j) = pose_p_gt[begin + static_cast<std::size_t>(j)];
    }
    if (rmsSpread(pg) < options.min_scale_window_spread_m) continue;
    s.scale_drift_t_ns.push_back(s.pose_t_ns[k]);
    s.scale_drift_pct.push_back((scaleOfEstimate(pe, pg) - 1.0) * 100.0);
  }
  for (const double v : s.scale_drift_pct)
    s.scale_drift_max_abs_pct = std::isnan(s.scale_drift_max_abs_pct)
                                    ? std::abs(v)
                                    : std::max(s.scale_drift_max_abs_pct, std::abs(v));

  // Per frame.
  if (s.frames_available) {
    std::vector<double> vel, bg, ba;
    double sum_features = 0, sum_neg = 0, sum_landmarks = 0;
    for (const VioFrame& f : s.frames) {
      VioFrameScore fs_;
      if (const std::optional<GroundTruthState> g = interpolateState(states, f.t_imu_ns)) {
        fs_.has_truth = true;
        fs_.b_g_true = g->b_g;
        fs_.b_a_true = g->b_a;
        if (s.trajectory_available && f.v_world.allFinite())
          fs_.velocity_err_mps = (g->v_world - s.trajectory.S_gt_est.R_gt_est * f.v_world).norm();
        if (f.b_g.allFinite()) fs_.bg_err_radps = (f.b_g - g->b_g).norm();
        if (f.b_a.allFinite()) fs_.ba_err_mps2 = (f.b_a - g->b_a).norm();
      }
      if (s.td_true && std::isfinite(f.td_s)) fs_.td_err_ms = (f.td_s - s.td_true->td_s) * 1e3;
      if (s.T_body_cam_true && f.p_body_cam.allFinite()) {
        const Eigen::Isometry3d& T = s.T_body_cam_true->T_body_cam;
        fs_.ex_rot_err_deg = Eigen::Quaterniond(T.linear()).angularDistance(f.q_body_cam) * kRadToDeg;
        fs_.ex_trans_err_mm = (f.p_body_cam - T.translation()).norm() * 1e3;
      }
      vel.push_back(fs_.velocity_err_mps);
      bg.push_back(fs_.bg_err_radps);
      ba.push_back(fs_.ba_err_mps2);
      if (std::isfinite(fs_.bg_err_radps)) s.bg_err_final_radps = fs_.bg_err_radps;
      if (std::isfinite(fs_.ba_err_mps2)) s.ba_err_final_mps2 = fs_.ba_err_mps2;
      if (std::isfinite(f.td_s)) s.td_final_s = f.td_s;
      s.frame_scores.push_back(fs_);
      s.keyframes += f.keyframe ? 1 : 0;
      s.initialized_frames +=
          (f.status == VioFrameStatus::kInitialized || f.status == VioFrameStatus::kTracking) ? 1 : 0;
      s.failures += f.status == VioFrameStatus::kFailed ? 1 : 0;
      s.initializations += f.status == VioFrameStatus::kInitialized ? 1 : 0;
      sum_features += f.features;
      sum_neg += f.features_neg;
      sum_landmarks += f.landmarks;
    }
    s.velocity_err_mps = statsOfFinite(vel);
    s.bg_err_radps = statsOfFinite(bg);
    s.ba_err_mps2 = statsOfFinite(ba);
    if (!s.frames.empty()) {
      s.features_mean = sum_features / static_cast<double>(s.frames.size());
      s.landmarks_mean = sum_landmarks / static_cast<double>(s.frames.size());
    }
    if (sum_features > 0) s.negative_plane_pct = 100.0 * sum_neg / sum_features;
    s.ms_frontend = timingOf(s.frames, &VioFrame::ms_frontend);
    s.ms_backend = timingOf(s.frames, &VioFrame::ms_backend);
    s.ms_total = timingOf(s.frames, &VioFrame::ms_total);

    // Failures and the initializations after them.
    std::optional<std::size_t> pending;  // the last failure since the previous initialization
    for (std::size_t k = 0; k < s.frames.size(); ++k) {
      const VioFrame& f = s.frames[k];
      if (f.status == VioFrameStatus::kFailed) {
        pending = s.failure_events.size();
        s.failure_events.push_back({k, f.t_imu_ns, f.message});
      } else if (f.status == VioFrameStatus::kInitialized) {
        VioInitEvent e;
        e.frame = k;
        e.t_imu_ns = f.t_imu_ns;
        if (pending) {
          e.after_failure = pending;
          e.since_failure_s = secondsFrom(s.failure_events[*pending].t_imu_ns, f.t_imu_ns);
        }
        pending.reset();
        s.init_events.push_back(e);
      }
    }

    // Online calibration.
    s.td_convergence = convergenceOf(
        s, &VioFrameScore::td_err_ms, options.td_converged_ms,
        estimateChanges(
            s.frames,
            [](const VioFrame& f) { return std::isfinite(f.td_s) ? std::optional(f.td_s) : std::nullopt; }),
        s.td_true ? "no frame has a td estimate" : "the sequence states no td");
    const std::string ex_note = !s.columns.extrinsic ? s.columns.extrinsic_note
                                : !s.T_body_cam_true ? "the sequence states no T_body_cam"
                                                     : "no frame has a T_body_cam estimate";
    s.ex_rot_convergence = convergenceOf(
        s, &VioFrameScore::ex_rot_err_deg, options.ex_rot_converged_deg,
        estimateChanges(s.frames,
                        [](const VioFrame& f) {
                          return f.p_body_cam.allFinite() ? std::optional(f.q_body_cam.coeffs().eval())
                                                          : std::nullopt;
                        }),
        ex_note);
    s.ex_trans_convergence = convergenceOf(
        s, &VioFrameScore::ex_trans_err_mm, options.ex_trans_converged_mm,
        estimateChanges(s.frames,
                        [](const VioFrame& f) {
                          return f.p_body_cam.allFinite() ? std::optional(f.p_body_cam) : std::nullopt;
                        }),
        ex_note);
  }

  // Segments: est.tum between failures, each aligned on its own.
  if (!s.frames_available) {
    s.segments_note = "not available: without frames.csv the failures are not known";
  } else if (est.empty()) {
    s.segments_note = "not available: " + s.est_path + " has no poses";
  } else {
    s.segments = segmentsOf(gt, est, s.failure_events, options.trajectory);
    s.segments_available = true;
  }

  // Initializations.
  for (std::size_t b = 0; b < init_rows.size();) {
    std::size_t e = b;
    while (e < init_rows.size() && init_rows[e].init == init_rows[b].init) ++e;
    const std::vector<VioInitFrame> window(init_rows.begin() + static_cast<std::ptrdiff_t>(b),
                                           init_rows.begin() + static_cast<std::ptrdiff_t>(e));
    s.inits.push_back(scoreInit(window, states, s.frames, s.first_motion_ns, options));
    b = e;
  }
  if (!s.frames_available) s.initializations = s.inits.size();
  return s;
}

// ---------------------------------------------------------------------------------------------
// Table, summary line, JSON.

namespace {

/// The summary line's keys and values, in order (see summaryLine in the header).
std::vector<std::pair<std::string, double>> summaryValues(const VioRunScore& s) {
  const bool traj = s.trajectory_available;
  const VioInitScore* first = s.inits.empty() ? nullptr : &s.inits.front();
  auto init_value = [&](double VioInitScore::*field) { return first ? first->*field : kNaN; };
  const bool counts = s.frames_available || s.init_available;
  return {
      {"ATE_m", traj ? s.trajectory.ate_m.rmse : kNaN},
      {"RPEt_pct", traj ? s.trajectory.rpe_t_pct : kNaN},
      {"RPEr_deg_per_m", traj ? s.trajectory.rpe_r_deg_per_m : kNaN},
      {"init_s", init_value(&VioInitScore::time_to_init_s)},
      {"grav_err_deg", init_value(&VioInitScore::gravity_err_deg)},
      {"scale_err_pct", init_value(&VioInitScore::scale_err_pct)},
      {"init_vel_err_mps", init_value(&VioInitScore::velocity_err_rms_mps)},
      {"init_bg_err_radps", init_value(&VioInitScore::bg_err_radps)},
      {"init_ba_err_mps2", init_value(&VioInitScore::ba_err_mps2)},
      {"inits", counts ? static_cast<double>(s.initializations) : kNaN},
      {"failures", s.frames_available ? static_cast<double>(s.failures) : kNaN},
      {"vel_err_mps", s.velocity_err_mps.count > 0 ? s.velocity_err_mps.rmse : kNaN},
      {"grav_err_rmse_deg", s.gravity_err_deg_stats.count > 0 ? s.gravity_err_deg_stats.rmse : kNaN},
      {"scale_drift_pct", s.scale_drift_max_abs_pct},
      {"ms_total_mean", s.ms_total.mean},
  };
}

/// The online calibration's keys of the JSON summary (after summaryValues; see toJson in the header).
std::vector<std::pair<std::string, double>> calibrationSummaryValues(const VioRunScore& s) {
  return {
      {"td_err_final_ms", s.td_convergence.final_err},
      {"td_converged_s", s.td_convergence.converged_s},
      {"ex_rot_err_final_deg", s.ex_rot_convergence.final_err},
      {"ex_rot_converged_s", s.ex_rot_convergence.converged_s},
      {"ex_trans_err_final_mm", s.ex_trans_convergence.final_err},
      {"ex_trans_converged_s", s.ex_trans_convergence.converged_s},
  };
}

}  // namespace

std::string VioRunScore::summaryLine() const {
  std::string line;
  for (const auto& [key, value] : summaryValues(*this)) {
    if (!line.empty()) line += ' ';
    line += key;
    line += '=';
    line += fmtG(value);
  }
  return line;
}

std::string VioRunScore::table() const {
  std::string t;
  char buf[512];
  auto line = [&](const char* f, auto... args) {
    std::snprintf(buf, sizeof buf, f, args...);
    t += buf;
    t += '\n';
  };
  auto at = [&](std::int64_t t_ns) { return secondsFrom(t0_ns, t_ns); };
  line("VIO run %s against the ground truth of %s", run_dir.c_str(), seq_dir.c_str());
  line("ground truth      %s (%zu poses); states %s (%zu)", gt_path.c_str(), gt_poses, states_path.c_str(),
       gt_states);
  line("time base         seconds from the first ground-truth stamp t0 = %s s (IMU clock)",
       tj::formatSeconds(t0_ns).c_str());
  if (first_motion_ns)
    line("first motion      %.3f s (first state with speed > %g m/s or angular rate > %g rad/s)",
         at(*first_motion_ns), options.motion_speed_mps, options.motion_rate_radps);
  else
    line("first motion      none (the ground truth never exceeds %g m/s or %g rad/s)",
         options.motion_speed_mps, options.motion_rate_radps);
  line("estimate          %s (%zu poses)", est_path.c_str(), est_poses);

  t += "\ntrajectory (est.tum)\n";
  if (trajectory_available) {
    t += trajectoryTable(trajectory, options.trajectory);
  } else {
    t += "  " + trajectory_note + "\n";
  }
  if (gravity_err_deg_stats.count > 0)
    line("gravity error     rmse %.4f  mean %.4f  max %.4f deg  (roll/pitch, %zu poses)",
         gravity_err_deg_stats.rmse, gravity_err_deg_stats.mean, gravity_err_deg_stats.max,
         gravity_err_deg_stats.count);
  if (!scale_drift_pct.empty())
    line("scale drift       max |s - 1| %.3f %% over %zu sliding %.0f s windows (sim3 of the positions)",
         scale_drift_max_abs_pct, scale_drift_pct.size(), options.scale_window_s);
  else
    line("scale drift       no %.0f s window with %.2f m of ground-truth spread", options.scale_window_s,
         options.min_scale_window_spread_m);

  t += "\ninitialization (init.csv)\n";
  if (!init_available || inits.empty()) {
    t += "  " + init_note + "\n";
  } else {
    t += "  init frames   at [s]  after motion [s]  after failure [s]  gravity [deg]  scale [%]  vel rms "
         "[m/s]  "
         "|bg err| [rad/s]  |ba err| [m/s^2]\n";
    for (const VioInitScore& i : inits) {
      line("  %4d %6zu %8.3f %17s %18s %14s %10s %14s %17s %17s", i.init, i.window_frames, at(i.t_init_ns),
           fmt(i.time_to_init_s, 3).c_str(), fmt(i.time_since_failure_s, 3).c_str(),
           fmt(i.gravity_err_deg, 4).c_str(), fmt(i.scale_err_pct, 3).c_str(),
           fmt(i.velocity_err_rms_mps, 4).c_str(), fmt(i.bg_err_radps, 5).c_str(),
           fmt(i.ba_err_mps2, 4).c_str());
      if (i.velocity_alignment == "orientation")
        line(
            "       (init %d: window too short for a posyaw fit; velocity yaw from the init frame's "
            "orientation)",
            i.init);
      if (!i.note.empty()) line("       (init %d: %s)", i.init, i.note.c_str());
    }
  }

  t += "\nframes (frames.csv)\n";
  if (!frames_available) {
    t += "  " + frames_note + "\n";
  } else {
    line("  frames %zu, keyframes %zu, initialized %zu, initializations %zu, failures %zu", frames.size(),
         keyframes, initialized_frames, initializations, failures);
    for (const VioFrame& f : frames)
      if (f.status == VioFrameStatus::kFailed || f.status == VioFrameStatus::kInitialized)
        line("    %-12s at %.3f s", toString(f.status), at(f.t_imu_ns));
    auto stats_line = [&](const char* name, const tj::ErrorStats& e, const char* unit) {
      if (e.count == 0)
        line("  %-26s not available", name);
      else
        line("  %-26s rmse %.5g  mean %.5g  median %.5g  max %.5g %s (%zu frames)", name, e.rmse, e.mean,
             e.median, e.max, unit, e.count);
    };
    stats_line("velocity error", velocity_err_mps, "m/s");
    stats_line("gyro bias error", bg_err_radps, "rad/s");
    stats_line("acc bias error", ba_err_mps2, "m/s^2");
    line("  %-26s gyro %s rad/s, acc %s m/s^2", "bias error (last frame)", fmt(bg_err_final_radps, 5).c_str(),
         fmt(ba_err_final_mps2, 4).c_str());
    if (td_true)
      line("  %-26s %s s (true %+.6f s, %s; error %s ms)", "td estimate (last)", fmt(td_final_s, 6).c_str(),
           td_true->td_s, td_true->source.c_str(), fmt((td_final_s - td_true->td_s) * 1e3, 3).c_str());
    else
      line("  %-26s %s s (the sequence states no td)", "td estimate (last)", fmt(td_final_s, 6).c_str());
    auto calib_line = [&](const char* name, const VioCalibConvergence& c, const char* unit, int prec) {
      if (!c.available) {
        line("  %-26s not available: %s", name, c.note.c_str());
        return;
      }
      char thr[32], final_err[48];
      std::snprintf(thr, sizeof thr, "%g %s", c.threshold, unit);
      std::snprintf(final_err, sizeof final_err, "%+.*f", prec, c.final_err);
      const std::string conv = std::isnan(c.converged_s)
                                   ? std::string("not below ") + thr + " at the end"
                                   : std::string("below ") + thr + " from " + fmt(c.converged_s, 3) + " s on";
      line("  %-26s final %s %s, max |err| %s %s; %s; %s (%zu frames)", name, final_err, unit,
           fmt(c.max_abs_err, prec).c_str(), unit, conv.c_str(),
           c.estimated ? "estimated online" : "held fixed", c.frames);
    };
    calib_line("td error", td_convergence, "ms", 3);
    calib_line("extrinsic rotation error", ex_rot_convergence, "deg", 4);
    calib_line("extrinsic translation err.", ex_trans_convergence, "mm", 2);
    line("  %-26s features %.1f, landmarks %.1f; negative plane %s %% of the features", "per frame (mean)",
         features_mean, landmarks_mean, fmt(negative_plane_pct, 2).c_str());
    line("  time per frame [ms]        mean    median   p99      max");
    for (const auto& [name, ts] : {std::pair<const char*, const TimingStats*>{"front end", &ms_frontend},
                                   {"back end", &ms_backend},
                                   {"total", &ms_total}})
      line("    %-22s %8s %8s %8s %8s", name, fmt(ts->mean, 2).c_str(), fmt(ts->median, 2).c_str(),
           fmt(ts->p99, 2).c_str(), fmt(ts->max, 2).c_str());
  }

  t += "\nfailures and segments (frames.csv; est.tum split at the failures)\n";
  if (!frames_available) {
    t += "  " + frames_note + "\n";
  } else {
    if (failure_events.empty()) {
      t += "  failures: none\n";
    } else {
      t += "  failure   at [s]    frame  reason\n";
      for (std::size_t k = 0; k < failure_events.size(); ++k)
        line("  %7zu %8.3f %8zu  %s", k, at(failure_events[k].t_imu_ns), failure_events[k].frame,
             failure_events[k].message.empty() ? "(not stated)" : failure_events[k].message.c_str());
    }
    if (init_events.empty()) {
      t += "  initializations: none\n";
    } else {
      t += "  init      at [s]    frame  after failure  after [s]\n";
      for (std::size_t k = 0; k < init_events.size(); ++k) {
        const VioInitEvent& e = init_events[k];
        line("  %4zu %11.3f %8zu %14s %10s", k, at(e.t_imu_ns), e.frame,
             e.after_failure ? std::to_string(*e.after_failure).c_str() : "-",
             e.after_failure ? fmt(e.since_failure_s, 3).c_str() : "-");
      }
    }
  }
  if (!segments_available) {
    t += "  segments " + segments_note + "\n";
  } else {
    line("  segments, each aligned on its own (%s; the global ATE above aligns the whole run once)",
         tj::alignmentName(options.trajectory.align).c_str());
    t += "  segment from [s]  to [s]  poses  matched  length [m]  ATE rmse [m]  ATE max [m]  ends at\n";
    for (std::size_t k = 0; k < segments.size(); ++k) {
      const VioSegment& g = segments[k];
      const std::string ends = g.ended_by ? "failure " + std::to_string(*g.ended_by) : std::string("the end");
      line("  %7zu %9.3f %8.3f %6zu %8zu %11s %13s %12s  %s", k, at(g.t_start_ns), at(g.t_end_ns), g.poses,
           g.matched, fmt(g.length_m, 3).c_str(), g.ate_available ? fmt(g.ate_m.rmse, 5).c_str() : "nan",
           g.ate_available ? fmt(g.ate_m.max, 5).c_str() : "nan", ends.c_str());
      if (!g.note.empty()) line("          (segment %zu: %s)", k, g.note.c_str());
    }
  }
  return t;
}

nlohmann::ordered_json VioRunScore::toJson() const {
  using J = nlohmann::ordered_json;
  auto at = [&](std::int64_t t_ns) { return secondsFrom(t0_ns, t_ns); };
  J j;
  j["seq_dir"] = seq_dir;
  j["run_dir"] = run_dir;
  j["options"] = {{"alignment", tj::alignmentName(options.trajectory.align)},
                  {"max_dt_s", static_cast<double>(options.trajectory.max_dt_ns) * 1e-9},
                  {"est_time_offset_s", static_cast<double>(options.trajectory.est_time_offset_ns) * 1e-9},
                  {"rpe_fractions", options.trajectory.rpe_fractions},
                  {"rpe_tolerance", options.trajectory.rpe_tolerance},
                  {"motion_speed_mps", options.motion_speed_mps},
                  {"motion_rate_radps", options.motion_rate_radps},
                  {"min_window_spread_m", options.min_window_spread_m},
                  {"scale_window_s", options.scale_window_s},
                  {"min_scale_window_spread_m", options.min_scale_window_spread_m},
                  {"td_converged_ms", options.td_converged_ms},
                  {"ex_rot_converged_deg", options.ex_rot_converged_deg},
                  {"ex_trans_converged_mm", options.ex_trans_converged_mm},
                  {"timing_bin_ms", options.timing_bin_ms}};
  J summary = J::object();
  for (const auto& [key, value] : summaryValues(*this)) summary[key] = value;
  for (const auto& [key, value] : calibrationSummaryValues(*this)) summary[key] = value;
  j["summary"] = summary;
  j["ground_truth"] = {{"poses_file", gt_path},
                       {"poses", gt_poses},
                       {"states_file", states_path},
                       {"states", gt_states},
                       {"t0_ns", t0_ns},
                       {"t_end_s", at(t_end_ns)},
                       {"first_motion_s", first_motion_ns ? J(at(*first_motion_ns)) : J(nullptr)},
                       {"td_s", td_true ? J(td_true->td_s) : J(nullptr)},
                       {"td_source", td_true ? J(td_true->source) : J(nullptr)}};
  J traj = {{"est_file", est_path}, {"est_poses", est_poses}, {"available", trajectory_available}};
  if (trajectory_available)
    traj.update(trajectoryJson(trajectory, options.trajectory, gt_poses, est_poses, t0_ns));
  else
    traj["note"] = trajectory_note;
  traj["gravity_err_deg"] = statsJson(gravity_err_deg_stats);
  traj["scale_drift"] = {{"window_s", options.scale_window_s},
                         {"windows", scale_drift_pct.size()},
                         {"max_abs_pct", scale_drift_max_abs_pct}};
  j["trajectory"] = traj;

  J init = {{"file", init_path}, {"available", init_available}};
  if (!init_note.empty()) init["note"] = init_note;
  J list = J::array();
  for (const VioInitScore& i : inits) {
    list.push_back({{"init", i.init},
                    {"window_frames", i.window_frames},
                    {"t_init_s", at(i.t_init_ns)},
                    {"time_to_init_s", i.time_to_init_s},
                    {"time_since_failure_s", i.time_since_failure_s},
                    {"gravity_err_deg", i.gravity_err_deg},
                    {"scale_err_pct", i.scale_err_pct},
                    {"window_spread_m", i.window_spread_m},
                    {"velocity_err_rms_mps", i.velocity_err_rms_mps},
                    {"velocity_alignment", i.velocity_alignment},
                    {"bg_err_radps", i.bg_err_radps},
                    {"ba_err_mps2", i.ba_err_mps2},
                    {"note", i.note}});
  }
  init["inits"] = list;
  j["initialization"] = init;

  J fr = {{"file", frames_path}, {"available", frames_available}};
  if (frames_available) {
    J fail_t = J::array(), init_t = J::array();
    for (const VioFrame& f : frames) {
      if (f.status == VioFrameStatus::kFailed) fail_t.push_back(at(f.t_imu_ns));
      if (f.status == VioFrameStatus::kInitialized) init_t.push_back(at(f.t_imu_ns));
    }
    fr.update(J{{"frames", frames.size()},
                {"keyframes", keyframes},
                {"initialized_frames", initialized_frames},
                {"initializations", initializations},
                {"failures", failures},
                {"initializations_t_s", init_t},
                {"failures_t_s", fail_t},
                {"velocity_err_mps", statsJson(velocity_err_mps)},
                {"bg_err_radps", statsJson(bg_err_radps)},
                {"ba_err_mps2", statsJson(ba_err_mps2)},
                {"bg_err_final_radps", bg_err_final_radps},
                {"ba_err_final_mps2", ba_err_final_mps2},
                {"td_final_s", td_final_s},
                {"td_err_final_s", td_true ? J(td_final_s - td_true->td_s) : J(nullptr)},
                {"features_mean", features_mean},
                {"landmarks_mean", landmarks_mean},
                {"negative_plane_pct", negative_plane_pct},
                {"ms_frontend", timingJson(ms_frontend)},
                {"ms_backend", timingJson(ms_backend)},
                {"ms_total", timingJson(ms_total)}});
  } else {
    fr["note"] = frames_note;
  }
  j["frames"] = fr;

  auto convergence_json = [&](const VioCalibConvergence& c, const char* unit) {
    J o = {{"available", c.available}, {"unit", unit}};
    if (!c.available) {
      o["note"] = c.note;
      return o;
    }
    o.update(J{{"estimated", c.estimated},
               {"frames", c.frames},
               {"final_err", c.final_err},
               {"max_abs_err", c.max_abs_err},
               {"threshold", c.threshold},
               {"converged_s", c.converged_s}});
    return o;
  };
  J truth_ex = nullptr;
  if (T_body_cam_true) {
    const Eigen::Quaterniond q(T_body_cam_true->T_body_cam.linear());
    const Eigen::Vector3d& p = T_body_cam_true->T_body_cam.translation();
    truth_ex = {{"p_body_cam", {p.x(), p.y(), p.z()}},
                {"q_body_cam_xyzw", {q.x(), q.y(), q.z(), q.w()}},
                {"source", T_body_cam_true->source}};
  }
  j["online_calibration"] = {{"td", convergence_json(td_convergence, "ms")},
                             {"ex_rotation", convergence_json(ex_rot_convergence, "deg")},
                             {"ex_translation", convergence_json(ex_trans_convergence, "mm")},
                             {"T_body_cam_true", truth_ex},
                             {"frames_have_extrinsic", columns.extrinsic},
                             {"frames_have_message", columns.message}};

  J failures_json = J::array(), inits_json = J::array(), segments_json = J::array();
  for (const VioFailure& f : failure_events)
    failures_json.push_back({{"t_s", at(f.t_imu_ns)}, {"frame", f.frame}, {"message", f.message}});
  for (const VioInitEvent& e : init_events)
    inits_json.push_back({{"t_s", at(e.t_imu_ns)},
                          {"frame", e.frame},
                          {"after_failure", e.after_failure ? J(*e.after_failure) : J(nullptr)},
                          {"since_failure_s", e.since_failure_s}});
  for (const VioSegment& g : segments) {
    J seg = {{"t_start_s", at(g.t_start_ns)},
             {"t_end_s", at(g.t_end_ns)},
             {"first_pose", g.first_pose},
             {"poses", g.poses},
             {"ended_by_failure", g.ended_by ? J(*g.ended_by) : J(nullptr)},
             {"ate_available", g.ate_available},
             {"matched", g.matched},
             {"length_m", g.length_m},
             {"ate_m", statsJson(g.ate_m)}};
    if (!g.note.empty()) seg["note"] = g.note;
    segments_json.push_back(seg);
  }
  j["failures"] = {
      {"available", frames_available}, {"failures", failures_json}, {"initializations", inits_json}};
  J segs = {{"available", segments_available}, {"alignment", tj::alignmentName(options.trajectory.align)}};
  if (!segments_available) segs["note"] = segments_note;
  segs["segments"] = segments_json;
  j["segments"] = segs;

  // Series for plotting elsewhere: per frame and per pose, seconds from t0.
  J series_frames = {{"t_s", J::array()},
                     {"status", J::array()},
                     {"velocity_err_mps", J::array()},
                     {"bg_err_radps", J::array()},
                     {"ba_err_mps2", J::array()},
                     {"td_err_ms", J::array()},
                     {"ex_rot_err_deg", J::array()},
                     {"ex_trans_err_mm", J::array()},
                     {"features", J::array()},
                     {"features_neg", J::array()},
                     {"landmarks", J::array()},
                     {"ms_frontend", J::array()},
                     {"ms_backend", J::array()},
                     {"ms_total", J::array()},
                     {"b_g_radps", J::array()},
                     {"b_g_true_radps", J::array()},
                     {"b_a_mps2", J::array()},
                     {"b_a_true_mps2", J::array()},
                     {"td_s", J::array()}};
  auto xyz = [](const Eigen::Vector3d& v) { return J::array({v.x(), v.y(), v.z()}); };
  for (std::size_t k = 0; k < frames.size() && k < frame_scores.size(); ++k) {
    const VioFrame& f = frames[k];
    series_frames["features"].push_back(f.features);
    series_frames["features_neg"].push_back(f.features_neg);
    series_frames["landmarks"].push_back(f.landmarks);
    series_frames["ms_frontend"].push_back(f.ms_frontend);
    series_frames["ms_backend"].push_back(f.ms_backend);
    series_frames["ms_total"].push_back(f.ms_total);
    series_frames["b_g_radps"].push_back(xyz(f.b_g));
    series_frames["b_g_true_radps"].push_back(xyz(frame_scores[k].b_g_true));
    series_frames["b_a_mps2"].push_back(xyz(f.b_a));
    series_frames["b_a_true_mps2"].push_back(xyz(frame_scores[k].b_a_true));
    series_frames["td_s"].push_back(f.td_s);
    series_frames["t_s"].push_back(at(frames[k].t_imu_ns));
    series_frames["status"].push_back(toString(frames[k].status));
    series_frames["velocity_err_mps"].push_back(frame_scores[k].velocity_err_mps);
    series_frames["bg_err_radps"].push_back(frame_scores[k].bg_err_radps);
    series_frames["ba_err_mps2"].push_back(frame_scores[k].ba_err_mps2);
    series_frames["td_err_ms"].push_back(frame_scores[k].td_err_ms);
    series_frames["ex_rot_err_deg"].push_back(frame_scores[k].ex_rot_err_deg);
    series_frames["ex_trans_err_mm"].push_back(frame_scores[k].ex_trans_err_mm);
  }
  J series_poses = {{"t_s", J::array()}, {"gravity_err_deg", gravity_err_deg}};
  for (const std::int64_t t : pose_t_ns) series_poses["t_s"].push_back(at(t));
  J series_scale = {{"t_end_s", J::array()}, {"scale_err_pct", scale_drift_pct}};
  for (const std::int64_t t : scale_drift_t_ns) series_scale["t_end_s"].push_back(at(t));
  j["series"] = {{"frames", series_frames}, {"poses", series_poses}, {"scale_drift", series_scale}};
  return j;
}

VioRunScore scoreVioRun(const std::string& seq_dir, const std::string& run_dir) {
  const VioReportOptions options;
  return scoreVioRun(seq_dir, run_dir, options);
}

}  // namespace palsim::eval
