// The EuRoC / ASL sequence-folder reader (euroc.h): two CSV files parsed by hand (stamps as int64
// from the decimal text), cam0/sensor.yaml and the Kalibr camchain through yaml-cpp, the LF-VIO /
// VINS config through cv::FileStorage (its "%YAML:1.0" and !!opencv-matrix are OpenCV's dialect),
// the camera itself through readCalibration() and friends.
#include "sim/io/euroc.h"

#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <sstream>
#include <string_view>
#include <system_error>

#include "sim/io/io_internal.h"

namespace palsim::io {
namespace {

namespace fs = std::filesystem;
using internal::formatDouble;

// Two sources of the same quantity agree when they differ by at most this much (see euroc.h).
constexpr double kExtrinsicTolerance = 1e-6;  // per matrix entry (rotation: unitless, translation: m)
constexpr double kTdToleranceS = 0.5e-9;      // half a nanosecond: stamps have 1 ns resolution
// A matrix read as a rigid transform: |R^T R - I| and the bottom row's deviation from [0 0 0 1].
constexpr double kRotationTolerance = 1e-6;

[[noreturn]] void fail(const std::string& path, const std::string& where, const std::string& what) {
  std::string msg = path.empty() ? std::string("<no file>") : path;
  msg += ": ";
  if (!where.empty()) msg += where + ": ";
  throw EurocError(msg + what);
}

std::string lineWhere(int line) { return "line " + std::to_string(line); }

std::string join(const fs::path& a, const std::string& b) { return (a / b).string(); }

bool isFile(const std::string& path) {
  std::error_code ec;
  return fs::is_regular_file(path, ec);
}

// Whole file; `expected` says what the file should have been ("the image list ...").
std::string readText(const std::string& path, const std::string& expected) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) fail(path, "", "is a folder, expected " + expected);
  std::ifstream in(path, std::ios::binary);
  if (!in.is_open())
    fail(path, "", std::string("cannot open (") + std::strerror(errno) + "), expected " + expected);
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) fail(path, "", "error while reading the file");
  return text.str();
}

// A field as quoted in messages (long ones cut).
std::string quoteField(std::string_view s) {
  if (s.empty()) return "nothing";
  if (s.size() > 40) return "'" + std::string(s.substr(0, 37)) + "...'";
  return "'" + std::string(s) + "'";
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

// ----------------------------------------------------------------------------- CSV

// Calls row(line_number, fields) for every data line of a EuRoC CSV: a UTF-8 BOM is skipped, "\r\n"
// reads as "\n", lines that are blank or start with '#' (the header) are skipped, and fields are
// split at commas with the spaces and tabs around them removed.
template <typename RowFn>
void forEachCsvRow(const std::string& text, RowFn&& row) {
  std::string_view rest(text);
  if (rest.substr(0, 3) == "\xEF\xBB\xBF") rest.remove_prefix(3);
  std::vector<std::string_view> fields;
  for (int line = 1; !rest.empty(); ++line) {
    const size_t eol = rest.find('\n');
    const std::string_view raw = rest.substr(0, eol);
    rest = eol == std::string_view::npos ? std::string_view() : rest.substr(eol + 1);
    const std::string_view content = trim(raw);
    if (content.empty() || content.front() == '#') continue;
    fields.clear();
    for (size_t start = 0;;) {
      const size_t comma = content.find(',', start);
      fields.push_back(trim(content.substr(start, comma == std::string_view::npos ? comma : comma - start)));
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    row(line, fields);
  }
}

std::string columnList(const std::vector<const char*>& names) {
  std::string s;
  for (const char* n : names) s += (s.empty() ? "" : ", ") + std::string(n);
  return s;
}

void checkColumnCount(const std::string& path, int line, const std::vector<std::string_view>& fields,
                      const std::vector<const char*>& names) {
  if (fields.size() != names.size()) {
    fail(path, lineWhere(line),
         "expected " + std::to_string(names.size()) + " comma-separated columns (" + columnList(names) +
             "), found " + std::to_string(fields.size()));
  }
}

std::string columnWhere(int line, size_t index, const std::vector<const char*>& names) {
  return lineWhere(line) + ": column " + std::to_string(index + 1) + " (" + names[index] + ")";
}

std::int64_t parseStamp(const std::string& path, int line, std::string_view field,
                        const std::vector<const char*>& names) {
  std::int64_t t = 0;
  const auto [ptr, ec] = std::from_chars(field.data(), field.data() + field.size(), t);
  if (ec == std::errc::result_out_of_range) {
    fail(path, columnWhere(line, 0, names),
         "expected an integer number of nanoseconds that fits in 64 bits, found " + quoteField(field));
  }
  if (ec != std::errc() || ptr != field.data() + field.size() || field.empty()) {
    fail(path, columnWhere(line, 0, names),
         "expected an integer number of nanoseconds, found " + quoteField(field));
  }
  return t;
}

double parseFinite(const std::string& path, int line, size_t index, std::string_view field,
                   const std::vector<const char*>& names) {
  // from_chars takes a '-' but no '+'; one leading '+' is accepted here, a second sign is not.
  std::string_view digits = field;
  if (!digits.empty() && digits.front() == '+') digits.remove_prefix(1);
  double v = 0;
  const char* end = digits.data() + digits.size();
  const auto [ptr, ec] = std::from_chars(digits.data(), end, v);
  const bool signed_twice = digits.size() != field.size() && !digits.empty() && digits.front() == '-';
  if (ec == std::errc::invalid_argument || ptr != end || digits.empty() || signed_twice) {
    fail(path, columnWhere(line, index, names), "expected a number, found " + quoteField(field));
  }
  if (ec == std::errc::result_out_of_range || !std::isfinite(v)) {
    fail(path, columnWhere(line, index, names), "expected a finite number, found " + quoteField(field));
  }
  return v;
}

// Strictly increasing stamps: `prev_line` is 0 before the first row.
void checkIncreasing(const std::string& path, int line, std::int64_t t_ns, int prev_line,
                     std::int64_t prev_t_ns) {
  if (prev_line > 0 && !(t_ns > prev_t_ns)) {
    fail(path, lineWhere(line),
         "expected a timestamp greater than the previous row's " + std::to_string(prev_t_ns) + " (line " +
             std::to_string(prev_line) + "), found " + std::to_string(t_ns));
  }
}

const std::vector<const char*>& imageColumns() {
  static const std::vector<const char*> kNames = {"timestamp [ns]", "filename"};
  return kNames;
}

const std::vector<const char*>& imuColumns() {
  static const std::vector<const char*> kNames = {"timestamp [ns]", "w_x [rad/s]", "w_y [rad/s]",
                                                  "w_z [rad/s]",    "a_x [m/s^2]", "a_y [m/s^2]",
                                                  "a_z [m/s^2]"};
  return kNames;
}

// ----------------------------------------------------------------------------- transforms

// Rigid inverse [R^T, -R^T t]: exact for the transforms palsim writes.
Eigen::Matrix4d rigidInverse(const Eigen::Matrix4d& T) {
  Eigen::Matrix4d inv = Eigen::Matrix4d::Identity();
  inv.topLeftCorner<3, 3>() = T.topLeftCorner<3, 3>().transpose();
  inv.topRightCorner<3, 1>() = -(T.topLeftCorner<3, 3>().transpose() * T.topRightCorner<3, 1>());
  return inv;
}

void checkRotation(const std::string& path, const std::string& where, const Eigen::Matrix3d& R) {
  const double ortho = (R.transpose() * R - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  if (!(ortho <= kRotationTolerance) || !(R.determinant() > 0)) {
    fail(path, where,
         "expected a rotation (R^T R = I within " + formatDouble(kRotationTolerance) +
             ", det R = +1), found |R^T R - I| = " + formatDouble(ortho) +
             ", det R = " + formatDouble(R.determinant()));
  }
}

void checkRigid(const std::string& path, const std::string& where, const Eigen::Matrix4d& T) {
  const Eigen::RowVector4d bottom(0, 0, 0, 1);
  if (!((T.row(3) - bottom).cwiseAbs().maxCoeff() <= kRotationTolerance)) {
    fail(path, where,
         "expected a rigid transform with the last row [0, 0, 0, 1], found [" + formatDouble(T(3, 0)) + ", " +
             formatDouble(T(3, 1)) + ", " + formatDouble(T(3, 2)) + ", " + formatDouble(T(3, 3)) + "]");
  }
  checkRotation(path, where, T.topLeftCorner<3, 3>());
}

// One value of T_body_cam or td and where it came from: `where` for messages ("key 'k'"), `what`
// for EurocSequence's *_source ("k, inverted").
struct ExtrinsicSource {
  Eigen::Matrix4d T_body_cam;
  std::string path, where, what;
};
struct TdSource {
  double td_s;
  std::string path, where, what;
};
struct Sources {
  std::vector<ExtrinsicSource> extrinsics;  // in precedence order
  std::vector<TdSource> tds;                // in precedence order
};

std::string sourceName(const std::string& path, const std::string& what) { return path + " (" + what + ")"; }

// "0.001" rather than "0.000999999999999987": for differences in messages.
std::string threeDigits(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// ----------------------------------------------------------------------------- yaml-cpp files

std::string where(const std::string& key, const YAML::Node& node) {
  std::string w = internal::keyWhere(key);
  if (node.IsDefined() && !node.Mark().is_null()) w += " (line " + std::to_string(node.Mark().line + 1) + ")";
  return w;
}

std::string describe(const YAML::Node& node) {
  if (!node.IsDefined() || node.IsNull()) return "nothing";
  if (node.IsScalar()) return quoteField(node.Scalar());
  if (node.IsSequence()) return "a sequence of " + std::to_string(node.size());
  if (node.IsMap()) return "a mapping";
  return "an unknown node";
}

bool present(const YAML::Node& node) { return node.IsDefined() && !node.IsNull(); }

double yamlNumber(const std::string& path, const YAML::Node& node, const std::string& key) {
  if (!node.IsScalar()) fail(path, where(key, node), "expected a number, found " + describe(node));
  double v = 0;
  try {
    v = node.as<double>();
  } catch (const YAML::Exception&) {
    fail(path, where(key, node), "expected a number, found " + describe(node));
  }
  if (!std::isfinite(v)) fail(path, where(key, node), "expected a finite number, found " + describe(node));
  return v;
}

// Loads a YAML file with yaml-cpp. OpenCV's "%YAML:1.0" directive (not valid YAML) is commented
// out in place, so line numbers stay those of the file.
YAML::Node loadYaml(const std::string& path, const std::string& expected) {
  std::string text = readText(path, expected);
  if (internal::startsWithYamlDirective(text)) internal::commentOutYamlDirective(&text);
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    const std::string at =
        e.mark.is_null() ? "" : lineWhere(e.mark.line + 1) + ", column " + std::to_string(e.mark.column + 1);
    fail(path, at, "YAML syntax error: " + e.msg + " (expected " + expected + ")");
  }
}

// cam0/sensor.yaml: T_BS {cols: 4, rows: 4, data: [16 numbers, row-major]} (EuRoC's and palsim's form).
void readSensorYaml(const std::string& path, Sources* sources) {
  const YAML::Node root = loadYaml(path, "EuRoC's cam0/sensor.yaml");
  if (!present(root)) return;
  if (!root.IsMap()) fail(path, "", "expected a mapping (EuRoC's sensor.yaml), found " + describe(root));
  const YAML::Node t = root["T_BS"];
  if (!present(t)) return;
  if (!t.IsMap())
    fail(path, where("T_BS", t),
         "expected a mapping with cols: 4, rows: 4, data: [16 numbers], found " + describe(t));
  for (const char* k : {"rows", "cols"}) {
    const YAML::Node n = t[k];
    if (!present(n)) continue;
    const std::string key = std::string("T_BS.") + k;
    if (yamlNumber(path, n, key) != 4) fail(path, where(key, n), "expected 4, found " + describe(n));
  }
  const YAML::Node data = t["data"];
  if (!present(data)) fail(path, where("T_BS", t), "missing data, expected data: [16 numbers, row-major]");
  if (!data.IsSequence() || data.size() != 16) {
    fail(path, where("T_BS.data", data),
         "expected 16 numbers (a 4x4 matrix, row-major), found " + describe(data));
  }
  Eigen::Matrix4d T;
  for (int i = 0; i < 16; ++i)
    T(i / 4, i % 4) = yamlNumber(path, data[i], "T_BS.data[" + std::to_string(i) + "]");
  checkRigid(path, where("T_BS.data", data), T);
  sources->extrinsics.push_back({T, path, internal::keyWhere("T_BS"), "T_BS"});
}

// Kalibr camchain-imucam: cam0.T_cam_imu (4 rows of 4, IMU -> camera) and cam0.timeshift_cam_imu
// (t_imu = t_cam + shift), both optional.
void readKalibrExtras(const std::string& path, Sources* sources) {
  const YAML::Node root = loadYaml(path, "a Kalibr camchain");
  if (!root.IsMap())
    fail(path, "", "expected a Kalibr camchain (a mapping of cam0, cam1, ...), found " + describe(root));
  const YAML::Node cam = root["cam0"];
  if (!present(cam)) fail(path, internal::keyWhere("cam0"), "missing, expected the camera of cam0/data.csv");
  if (!cam.IsMap()) fail(path, where("cam0", cam), "expected a mapping, found " + describe(cam));
  if (const YAML::Node t = cam["T_cam_imu"]; present(t)) {
    if (!t.IsSequence() || t.size() != 4) {
      fail(path, where("cam0.T_cam_imu", t), "expected 4 rows of 4 numbers, found " + describe(t));
    }
    Eigen::Matrix4d T;
    for (int r = 0; r < 4; ++r) {
      const std::string row_key = "cam0.T_cam_imu[" + std::to_string(r) + "]";
      if (!t[r].IsSequence() || t[r].size() != 4)
        fail(path, where(row_key, t[r]), "expected 4 numbers, found " + describe(t[r]));
      for (int c = 0; c < 4; ++c)
        T(r, c) = yamlNumber(path, t[r][c], row_key + "[" + std::to_string(c) + "]");
    }
    checkRigid(path, where("cam0.T_cam_imu", t), T);
    sources->extrinsics.push_back(
        {rigidInverse(T), path, internal::keyWhere("cam0.T_cam_imu"), "cam0.T_cam_imu, inverted"});
  }
  if (const YAML::Node s = cam["timeshift_cam_imu"]; present(s)) {
    sources->tds.push_back({yamlNumber(path, s, "cam0.timeshift_cam_imu"), path,
                            internal::keyWhere("cam0.timeshift_cam_imu"), "cam0.timeshift_cam_imu"});
  }
}

// ----------------------------------------------------------------------------- OpenCV FileStorage

bool present(const cv::FileNode& node) { return !node.empty() && !node.isNone(); }

double cvNumber(const std::string& path, const cv::FileNode& node, const std::string& key) {
  double v = 0;
  if (node.isInt()) {
    v = static_cast<int>(node);
  } else if (node.isReal()) {
    v = static_cast<double>(node);
  } else {
    fail(path, internal::keyWhere(key), "expected a number");
  }
  if (!std::isfinite(v))
    fail(path, internal::keyWhere(key), "expected a finite number, found " + formatDouble(v));
  return v;
}

// An !!opencv-matrix of `count` finite numbers (shape checked by the caller), as doubles.
cv::Mat cvMatrix(const std::string& path, const cv::FileNode& node, const std::string& key,
                 const std::string& shape) {
  cv::Mat m;
  try {
    node >> m;
  } catch (const cv::Exception& e) {
    fail(path, internal::keyWhere(key), "expected an !!opencv-matrix (" + shape + "): " + e.msg);
  }
  if (m.empty() || m.channels() != 1)
    fail(path, internal::keyWhere(key), "expected an !!opencv-matrix (" + shape + ")");
  cv::Mat d;
  m.convertTo(d, CV_64F);
  for (int r = 0; r < d.rows; ++r)
    for (int c = 0; c < d.cols; ++c)
      if (!std::isfinite(d.at<double>(r, c))) fail(path, internal::keyWhere(key), "expected finite numbers");
  return d;
}

// LF-VIO / VINS-Mono estimator config: td (t_imu = t_image + td) and extrinsicRotation /
// extrinsicTranslation (imu^R_cam, imu^p_cam = T_body_cam), unless estimate_extrinsic is 2 (VINS:
// "no prior", the matrices are not a calibration then). All optional.
void readLfvioExtras(const std::string& path, Sources* sources) {
  std::string text = readText(path, "an LF-VIO / VINS-Mono config");
  if (!internal::startsWithYamlDirective(text)) text = "%YAML:1.0\n" + text;
  cv::FileStorage fs;
  try {
    if (!fs.open(text, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML)) {
      fail(path, "", "OpenCV FileStorage cannot parse the file as YAML");
    }
  } catch (const cv::Exception& e) {
    fail(path, "", "malformed YAML (OpenCV FileStorage): " + e.msg);
  }
  const cv::FileNode root = fs.root();
  const cv::FileNode rot = root["extrinsicRotation"], trans = root["extrinsicTranslation"];
  const bool no_prior = present(root["estimate_extrinsic"]) &&
                        cvNumber(path, root["estimate_extrinsic"], "estimate_extrinsic") == 2;
  if (!no_prior && (present(rot) || present(trans))) {
    if (!present(rot) || !present(trans)) {
      fail(path, internal::keyWhere(present(rot) ? "extrinsicTranslation" : "extrinsicRotation"),
           "missing, expected both extrinsicRotation (3x3) and extrinsicTranslation (3x1)");
    }
    const cv::Mat R = cvMatrix(path, rot, "extrinsicRotation", "3x3");
    const cv::Mat t = cvMatrix(path, trans, "extrinsicTranslation", "3x1");
    if (R.rows != 3 || R.cols != 3) {
      fail(path, internal::keyWhere("extrinsicRotation"),
           "expected a 3x3 matrix, found " + std::to_string(R.rows) + "x" + std::to_string(R.cols));
    }
    if (t.total() != 3) {
      fail(path, internal::keyWhere("extrinsicTranslation"),
           "expected a 3x1 matrix, found " + std::to_string(t.rows) + "x" + std::to_string(t.cols));
    }
    Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) T(r, c) = R.at<double>(r, c);
      T(r, 3) = t.at<double>(r);
    }
    checkRotation(path, internal::keyWhere("extrinsicRotation"), T.topLeftCorner<3, 3>());
    sources->extrinsics.push_back({T, path, "keys 'extrinsicRotation', 'extrinsicTranslation'",
                                   "extrinsicRotation, extrinsicTranslation"});
  }
  if (const cv::FileNode td = root["td"]; present(td)) {
    sources->tds.push_back({cvNumber(path, td, "td"), path, internal::keyWhere("td"), "td"});
  }
}

// ----------------------------------------------------------------------------- precedence

// The first source wins; every other one must agree with it.
void resolve(const Sources& s, EurocSequence* seq) {
  if (!s.extrinsics.empty()) {
    const ExtrinsicSource& first = s.extrinsics.front();
    for (size_t i = 1; i < s.extrinsics.size(); ++i) {
      const ExtrinsicSource& other = s.extrinsics[i];
      const double diff = (other.T_body_cam - first.T_body_cam).cwiseAbs().maxCoeff();
      if (!(diff <= kExtrinsicTolerance)) {
        fail(other.path, other.where,
             "expected the same T_body_cam as " + sourceName(first.path, first.what) + " (within " +
                 formatDouble(kExtrinsicTolerance) + " per entry), differs by up to " + threeDigits(diff));
      }
    }
    seq->T_body_cam = first.T_body_cam;
    seq->T_body_cam_source = sourceName(first.path, first.what);
  }
  if (!s.tds.empty()) {
    const TdSource& first = s.tds.front();
    for (size_t i = 1; i < s.tds.size(); ++i) {
      const TdSource& other = s.tds[i];
      if (!(std::abs(other.td_s - first.td_s) <= kTdToleranceS)) {
        fail(other.path, other.where,
             "expected the same td as " + sourceName(first.path, first.what) + " (" +
                 formatDouble(first.td_s) + " s; both mean t_imu = t_image + td), found " +
                 formatDouble(other.td_s) + " s");
      }
    }
    seq->td_s = first.td_s;
    seq->td_source = sourceName(first.path, first.what);
  }
}

}  // namespace

std::vector<EurocImage> readEurocImageList(const std::string& csv_path, const std::string& image_dir,
                                           bool check_files) {
  const std::string text = readText(csv_path, "a EuRoC image list (#timestamp [ns],filename)");
  const auto& names = imageColumns();
  std::vector<EurocImage> images;
  int prev_line = 0;
  forEachCsvRow(text, [&](int line, const std::vector<std::string_view>& fields) {
    checkColumnCount(csv_path, line, fields, names);
    EurocImage im;
    im.t_ns = parseStamp(csv_path, line, fields[0], names);
    checkIncreasing(csv_path, line, im.t_ns, prev_line, prev_line ? images.back().t_ns : 0);
    if (fields[1].empty())
      fail(csv_path, columnWhere(line, 1, names), "expected an image file name, found nothing");
    im.path = join(image_dir, std::string(fields[1]));
    if (check_files && !isFile(im.path)) {
      fail(csv_path, lineWhere(line), "expected the image file '" + im.path + "', which does not exist");
    }
    images.push_back(std::move(im));
    prev_line = line;
  });
  return images;
}

std::vector<ImuSample> readEurocImu(const std::string& csv_path) {
  const std::string text = readText(csv_path, "a EuRoC IMU file (#timestamp [ns],w_x,w_y,w_z,a_x,a_y,a_z)");
  const auto& names = imuColumns();
  std::vector<ImuSample> samples;
  samples.reserve(text.size() / 100);
  int prev_line = 0;
  forEachCsvRow(text, [&](int line, const std::vector<std::string_view>& fields) {
    checkColumnCount(csv_path, line, fields, names);
    ImuSample s;
    s.t_ns = parseStamp(csv_path, line, fields[0], names);
    checkIncreasing(csv_path, line, s.t_ns, prev_line, prev_line ? samples.back().t_ns : 0);
    for (int i = 0; i < 3; ++i) {
      s.gyro_radps[i] = parseFinite(csv_path, line, 1 + i, fields[1 + i], names);
      s.accel_mps2[i] = parseFinite(csv_path, line, 4 + i, fields[4 + i], names);
    }
    samples.push_back(s);
    prev_line = line;
  });
  return samples;
}

namespace {

// The calibration given as a file: the camera, and the extrinsic and td sources it holds.
void readGivenCalibration(const std::string& calib_path, EurocSequence* seq, Sources* sources) {
  seq->calibration = readCalibration(calib_path);
  seq->calibration_path = calib_path;
  switch (detectFormat(calib_path)) {
    case CalibrationFormat::kKalibrYaml:
      readKalibrExtras(calib_path, sources);
      break;
    case CalibrationFormat::kCamodocalYaml:
      readLfvioExtras(calib_path, sources);
      break;
    case CalibrationFormat::kOcamCalibTxt:
      break;
  }
}

}  // namespace

EurocSequence readCalibrationAsSequence(const std::string& calib_path) {
  EurocSequence seq;
  seq.root = calib_path;
  Sources sources;
  readGivenCalibration(calib_path, &seq, &sources);
  resolve(sources, &seq);
  return seq;
}

EurocSequence readEurocSequence(const std::string& dir, const EurocReadOptions& options,
                                const std::string& calib_path) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    fail(dir, "", "no such folder, expected a EuRoC / ASL sequence folder (DIR/mav0/cam0/data.csv, ...)");
  }
  const fs::path root(dir);
  EurocSequence seq;
  seq.root = dir;

  const std::string image_csv = join(root, "mav0/cam0/data.csv");
  if (options.require_images || isFile(image_csv)) {
    seq.images = readEurocImageList(image_csv, join(root, "mav0/cam0/data"), options.check_image_files);
  }
  const std::string imu_csv = join(root, "mav0/imu0/data.csv");
  if (options.read_imu && isFile(imu_csv)) seq.imu = readEurocImu(imu_csv);

  Sources sources;
  const std::string sensor_yaml = join(root, "mav0/cam0/sensor.yaml");
  if (isFile(sensor_yaml)) readSensorYaml(sensor_yaml, &sources);

  if (!calib_path.empty()) {
    readGivenCalibration(calib_path, &seq, &sources);
  } else {
    const fs::path calib_dir = root / "calib";
    const std::string camodocal = join(calib_dir, "cam0_camodocal.yaml");
    const std::string lfvio = join(calib_dir, "lfvio_config.yaml");
    const std::string kalibr = join(calib_dir, "kalibr_camchain_imucam.yaml");
    // TUM-VI's euroc/dso export: a Kalibr camchain in DIR/dso/, used when calib/ has none of these.
    const std::string dso = join(root / "dso", "camchain.yaml");
    if (isFile(camodocal)) {
      seq.calibration = readCamodocalYaml(camodocal);
      seq.calibration_path = camodocal;
    } else if (isFile(lfvio)) {
      seq.calibration = readCamodocalYaml(lfvio);
      seq.calibration_path = lfvio;
    } else if (isFile(kalibr)) {
      seq.calibration = readKalibrYaml(kalibr, "cam0");
      seq.calibration_path = kalibr;
    } else if (isFile(dso)) {
      seq.calibration = readKalibrYaml(dso, "cam0");
      seq.calibration_path = dso;
      readKalibrExtras(dso, &sources);
    } else if (isFile(sensor_yaml)) {
      // Last: the camera block of EuRoC's own sensor.yaml, when it has one.
      seq.calibration = readEurocSensorYaml(sensor_yaml);
      if (seq.calibration) seq.calibration_path = sensor_yaml;
    }
    // Precedence of the extrinsic and td sources: Kalibr before LF-VIO (see euroc.h).
    if (isFile(kalibr)) readKalibrExtras(kalibr, &sources);
    if (isFile(lfvio)) readLfvioExtras(lfvio, &sources);
  }
  resolve(sources, &seq);
  return seq;
}

}  // namespace palsim::io
