// Sequence folder lookup, td, T_body_cam, the EuRoC state csv (sequence_files.h).
#include "eval/sequence_files.h"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <system_error>

#include "eval/eval_internal.h"
#include "eval/sequence_truth.h"
#include "sim/io/euroc.h"
#include "sim/sequence/config.h"
#include "sim/sequence/strict_yaml.h"

namespace palsim::eval {

namespace fs = std::filesystem;

std::optional<std::string> sequenceFolderOf(const std::string& gt_path) {
  std::error_code ec;
  const fs::path p(gt_path);
  if (fs::is_directory(p, ec)) return gt_path;
  const fs::path parent = p.has_parent_path() ? p.parent_path() : fs::path(".");
  if (fs::exists(parent / "sequence.yaml", ec) || fs::is_directory(parent / "calib", ec))
    return parent.string();
  // SEQ/mav0/state_groundtruth_estimate0/data.csv
  if (p.filename() == "data.csv" && parent.filename() == "state_groundtruth_estimate0" &&
      parent.parent_path().filename() == "mav0") {
    const fs::path root = parent.parent_path().parent_path();
    return root.empty() ? std::string(".") : root.string();
  }
  return std::nullopt;
}

namespace {

/// DIR/sequence.yaml parsed; std::nullopt when the folder has none. EvalError when unreadable.
std::optional<YAML::Node> loadSequenceYaml(const fs::path& yaml) {
  std::error_code ec;
  if (!fs::exists(yaml, ec)) return std::nullopt;
  try {
    return YAML::LoadFile(yaml.string());
  } catch (const YAML::Exception& e) {
    throw EvalError(yaml.string() + ": not readable as YAML (" + e.what() + ")");
  }
}

/// What io::readEurocSequence finds in DIR's calibration files (no IMU, no images needed);
/// EvalError saying what was being read.
io::EurocSequence readCalibrationFiles(const std::string& seq_dir, const std::string& what) {
  io::EurocReadOptions ro;
  ro.read_imu = false;
  ro.check_image_files = false;
  ro.require_images = false;
  try {
    return io::readEurocSequence(seq_dir, ro);
  } catch (const std::exception& e) {
    throw EvalError("reading " + what + " of " + seq_dir + ": " + e.what());
  }
}

}  // namespace

std::optional<SequenceTd> sequenceTd(const std::string& seq_dir) {
  const fs::path yaml = fs::path(seq_dir) / "sequence.yaml";
  if (const std::optional<YAML::Node> root = loadSequenceYaml(yaml)) {
    double td_s = sequence::RigConfig().td_s;  // the config's default when the key is absent
    try {
      if (root->IsMap() && (*root)["rig"] && (*root)["rig"].IsMap() && (*root)["rig"]["td_s"])
        td_s = (*root)["rig"]["td_s"].as<double>();
    } catch (const YAML::Exception&) {
      throw EvalError(yaml.string() + ": key 'rig.td_s': expected a number of seconds");
    }
    if (!std::isfinite(td_s) || std::abs(td_s) > 1e6)
      throw EvalError(yaml.string() + ": key 'rig.td_s': expected a finite number of seconds");
    return SequenceTd{td_s, yaml.string() + " (rig.td_s)"};
  }
  const io::EurocSequence seq = readCalibrationFiles(seq_dir, "the camera-IMU offset td");
  if (seq.td_source.empty()) return std::nullopt;
  return SequenceTd{seq.td_s, seq.td_source};
}

std::optional<SequenceTBodyCam> sequenceTBodyCam(const std::string& seq_dir) {
  const fs::path yaml = fs::path(seq_dir) / "sequence.yaml";
  if (const std::optional<YAML::Node> root = loadSequenceYaml(yaml)) {
    const YAML::Node& doc = *root;
    if (doc.IsMap() && doc["rig"] && doc["rig"].IsMap() && doc["rig"]["T_body_cam"]) {
      Eigen::Matrix4d T;
      try {
        sequence::StrictMap rig(doc["rig"], yaml.string(), "rig");
        rig.get("T_body_cam", &T);
      } catch (const sequence::ConfigError& e) {
        throw EvalError(e.what());
      }
      const Eigen::Matrix3d R = T.topLeftCorner<3, 3>();
      if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0 ||
          (T.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 0)
        throw EvalError(yaml.string() +
                        ": key 'rig.T_body_cam': expected a rigid transform (rotation with det +1, last row "
                        "0 0 0 1)");
      SequenceTBodyCam out;
      out.T_body_cam.linear() = Eigen::Quaterniond(R).normalized().toRotationMatrix();
      out.T_body_cam.translation() = T.topRightCorner<3, 1>();
      out.source = yaml.string() + " (rig.T_body_cam)";
      return out;
    }
  }
  const io::EurocSequence seq = readCalibrationFiles(seq_dir, "the camera-IMU extrinsic T_body_cam");
  if (seq.T_body_cam_source.empty()) return std::nullopt;
  SequenceTBodyCam out;
  out.T_body_cam.matrix() = seq.T_body_cam;
  out.source = seq.T_body_cam_source;
  return out;
}

std::vector<GroundTruthState> readGroundTruthStates(const std::string& path) {
  const internal::CsvFile f = internal::readCsvFile(path);
  static const char* const kNames[17] = {"t_ns",  "p_x",   "p_y",   "p_z",   "q_w",  "q_x",
                                         "q_y",   "q_z",   "v_x",   "v_y",   "v_z",  "b_w_x",
                                         "b_w_y", "b_w_z", "b_a_x", "b_a_y", "b_a_z"};
  std::vector<GroundTruthState> out;
  out.reserve(f.rows.size());
  for (const internal::CsvFile::Row& row : f.rows) {
    // A header without '#' ("timestamp,p_RS_R_x,...") on the first row.
    if (out.empty() && !row.fields.empty() && !row.fields[0].empty() &&
        std::isalpha(static_cast<unsigned char>(row.fields[0][0])))
      continue;
    if (row.fields.size() != 17)
      internal::csvFail(path, row.line,
                        "expected 17 comma-separated columns 't[ns], p xyz, q wxyz, v xyz, b_w xyz, b_a xyz' "
                        "(EuRoC state ground truth), got " +
                            std::to_string(row.fields.size()));
    GroundTruthState s;
    s.t_ns = internal::csvInt(f, row, 0, kNames[0]);
    double v[17];
    for (std::size_t c = 1; c < 17; ++c) v[c] = internal::csvNumber(f, row, c, kNames[c], false);
    s.p_world_body = {v[1], v[2], v[3]};
    Eigen::Quaterniond q(v[4], v[5], v[6], v[7]);
    if (!(std::abs(q.norm() - 1.0) <= 1e-2)) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.6g", q.norm());
      internal::csvFail(path, row.line,
                        std::string("expected a unit quaternion (q_w q_x q_y q_z), got norm ") + buf);
    }
    if (q.squaredNorm() != 1.0) q.normalize();
    s.q_world_body = q;
    s.v_world = {v[8], v[9], v[10]};
    s.b_g = {v[11], v[12], v[13]};
    s.b_a = {v[14], v[15], v[16]};
    if (!out.empty() && s.t_ns <= out.back().t_ns)
      internal::csvFail(path, row.line,
                        "expected a stamp after the previous row's " + std::to_string(out.back().t_ns) +
                            " ns, got " + std::to_string(s.t_ns) + " (stamps must increase strictly)");
    out.push_back(s);
  }
  if (out.empty())
    internal::csvFail(path, 0, "contains no states, expected EuRoC state rows 't[ns], p, q, v, b_w, b_a'");
  return out;
}

std::optional<GroundTruthState> interpolateState(const std::vector<GroundTruthState>& states,
                                                 std::int64_t t_ns) {
  if (states.empty() || t_ns < states.front().t_ns || t_ns > states.back().t_ns) return std::nullopt;
  // First sample with t >= t_ns.
  const auto it = std::lower_bound(states.begin(), states.end(), t_ns,
                                   [](const GroundTruthState& s, std::int64_t t) { return s.t_ns < t; });
  if (it->t_ns == t_ns) return *it;
  const GroundTruthState& a = *(it - 1);
  const GroundTruthState& b = *it;
  const double u = static_cast<double>(t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  GroundTruthState s;
  s.t_ns = t_ns;
  s.p_world_body = a.p_world_body + u * (b.p_world_body - a.p_world_body);
  s.q_world_body = a.q_world_body.slerp(u, b.q_world_body);
  s.v_world = a.v_world + u * (b.v_world - a.v_world);
  s.b_g = a.b_g + u * (b.b_g - a.b_g);
  s.b_a = a.b_a + u * (b.b_a - a.b_a);
  return s;
}

}  // namespace palsim::eval
