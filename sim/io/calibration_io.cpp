// Format detection and dispatch, the annular mask, the mask PNG and the helpers the three formats
// share (io_internal.h).
#include "sim/io/calibration_io.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <optional>
#include <regex>
#include <sstream>
#include <system_error>
#include <variant>

#include "sim/io/io_internal.h"

namespace palsim::io {
namespace internal {

void fail(const std::string& path, const std::string& where, const std::string& what) {
  std::string msg = path.empty() ? std::string("<no file>") : path;
  msg += ": ";
  if (!where.empty()) msg += where + ": ";
  msg += what;
  throw CalibrationError(msg);
}

std::string keyWhere(const std::string& key) { return "key '" + key + "'"; }

std::string readTextFile(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) fail(path, "", "is a directory, expected a calibration file");
  std::ifstream in(path, std::ios::binary);
  if (!in.is_open()) fail(path, "", std::string("cannot open the file (") + std::strerror(errno) + ")");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) fail(path, "", "error while reading the file");
  return text.str();
}

void writeFileAtomically(const std::string& path, const std::string& content) {
  const std::string tmp_path = path + ".tmp";
  {
    std::ofstream out(tmp_path, std::ios::binary | std::ios::trunc);
    if (!out.is_open()) {
      fail(path, "", "cannot create '" + tmp_path + "' (" + std::strerror(errno) + ")");
    }
    out.write(content.data(), static_cast<std::streamsize>(content.size()));
    out.flush();
    if (!out.good()) {
      out.close();
      std::error_code ignored;
      std::filesystem::remove(tmp_path, ignored);
      fail(path, "", "error while writing '" + tmp_path + "'");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp_path, path, ec);
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(tmp_path, ignored);
    fail(path, "", "cannot rename '" + tmp_path + "' over it (" + ec.message() + ")");
  }
}

std::string formatDouble(double value) {
  // Shortest representation that reads back to the same double (at most 17 significant digits):
  // bit-exact round trips, and 1.000045 stays 1.000045 in the file.
  char buf[64];
  const auto result = std::to_chars(buf, buf + sizeof(buf), value);
  return std::string(buf, result.ptr);
}

std::string toLower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  return out;
}

void validateImageSize(const std::string& path, int width, int height, const std::string& width_key,
                       const std::string& height_key) {
  if (width <= 0) fail(path, width_key, "expected an image width > 0, found " + std::to_string(width));
  if (height <= 0) fail(path, height_key, "expected an image height > 0, found " + std::to_string(height));
}

namespace {

void requireFinite(const std::string& path, const std::vector<double>& params, const ParamKeys& keys) {
  for (size_t i = 0; i < params.size(); ++i) {
    if (!std::isfinite(params[i]))
      fail(path, keys.at(i), "expected a finite number, found " + formatDouble(params[i]));
  }
}

// Messages name the model's own parameter (e.g. gamma1 of mei), which the key may call otherwise
// (Kalibr's fu).
void requirePositive(const std::string& path, std::string_view model, const std::vector<double>& params,
                     const ParamKeys& keys, size_t index, const char* name) {
  if (!(params[index] > 0)) {
    fail(path, keys.at(index),
         std::string("expected ") + name + " > 0 (" + std::string(model) + " model), found " +
             formatDouble(params[index]));
  }
}

void requireUnitInterval(const std::string& path, std::string_view model, const std::vector<double>& params,
                         const ParamKeys& keys, size_t index, const char* name) {
  if (!(params[index] >= 0 && params[index] <= 1)) {
    fail(path, keys.at(index),
         std::string("expected ") + name + " in [0, 1] (" + std::string(model) + " model), found " +
             formatDouble(params[index]));
  }
}

size_t expectedParamCount(std::string_view model) {
  if (model == "mei") return 9;
  if (model == "kannala_brandt" || model == "pinhole") return 8;
  if (model == "double_sphere" || model == "eucm") return 6;
  return 0;  // scaramuzza: 5 + number of polynomial coefficients
}

}  // namespace

void validateParams(const std::string& path, std::string_view model, const std::vector<double>& params,
                    const ParamKeys& keys) {
  if (keys.size() != params.size()) {
    throw std::logic_error("validateParams: " + std::to_string(keys.size()) + " keys for " +
                           std::to_string(params.size()) + " parameters");
  }
  const size_t expected = expectedParamCount(model);
  if (model == "scaramuzza") {
    if (params.size() < 6) fail(path, "", "the Scaramuzza model needs at least one polynomial coefficient");
  } else if (expected == 0) {
    fail(path, "", "unknown lens model '" + std::string(model) + "'");
  } else if (params.size() != expected) {
    fail(path, "",
         "model " + std::string(model) + " has " + std::to_string(expected) + " parameters, got " +
             std::to_string(params.size()));
  }
  requireFinite(path, params, keys);

  if (model == "scaramuzza") {
    // [c, d, e, cx, cy, a0, ...]: a0 < 0 puts the image centre on the +z axis; A must be invertible.
    if (!(params[5] < 0))
      fail(path, keys[5], "expected a0 < 0 (scaramuzza model), found " + formatDouble(params[5]));
    const double det = params[0] - params[1] * params[2];
    if (det == 0 || !std::isfinite(det)) {
      fail(path, keys[0] + ", " + keys[1] + ", " + keys[2],
           "expected an invertible affine matrix (c - d e != 0), found c - d e = " + formatDouble(det));
    }
  } else if (model == "mei") {  // [xi, k1, k2, p1, p2, gamma1, gamma2, u0, v0]
    if (!(params[0] >= 0))
      fail(path, keys[0], "expected xi >= 0 (mei model), found " + formatDouble(params[0]));
    requirePositive(path, model, params, keys, 5, "gamma1");
    requirePositive(path, model, params, keys, 6, "gamma2");
  } else if (model == "kannala_brandt" || model == "pinhole") {  // [fx, fy, cx, cy, ...]
    requirePositive(path, model, params, keys, 0, "fx");
    requirePositive(path, model, params, keys, 1, "fy");
  } else if (model == "double_sphere") {  // [fx, fy, cx, cy, xi, alpha]
    requirePositive(path, model, params, keys, 0, "fx");
    requirePositive(path, model, params, keys, 1, "fy");
    requireUnitInterval(path, model, params, keys, 5, "alpha");
  } else if (model == "eucm") {  // [fx, fy, cx, cy, alpha, beta]
    requirePositive(path, model, params, keys, 0, "fx");
    requirePositive(path, model, params, keys, 1, "fy");
    requireUnitInterval(path, model, params, keys, 4, "alpha");
    requirePositive(path, model, params, keys, 5, "beta");
  }
}

camera::Camera makeCamera(std::string_view model, int width, int height, const std::vector<double>& params,
                          const std::vector<double>& inv_poly) {
  const Eigen::Map<const Eigen::VectorXd> p(params.data(), static_cast<Eigen::Index>(params.size()));
  if (model == "scaramuzza") {
    const Eigen::VectorXd poly = p.tail(p.size() - 5);
    const Eigen::VectorXd inv =
        Eigen::Map<const Eigen::VectorXd>(inv_poly.data(), static_cast<Eigen::Index>(inv_poly.size()));
    return camera::Camera(
        camera::ScaramuzzaCamera<double>(width, height, poly, inv, p(0), p(1), p(2), p(3), p(4)));
  }
  if (model == "mei") return camera::Camera(camera::MeiCamera<double>(width, height, p.head<9>()));
  if (model == "kannala_brandt") {
    return camera::Camera(camera::KannalaBrandtCamera<double>(width, height, p.head<8>()));
  }
  if (model == "pinhole")
    return camera::Camera(camera::PinholeRadtanCamera<double>(width, height, p.head<8>()));
  if (model == "double_sphere") {
    return camera::Camera(camera::DoubleSphereCamera<double>(width, height, p.head<6>()));
  }
  if (model == "eucm") return camera::Camera(camera::EucmCamera<double>(width, height, p.head<6>()));
  throw std::logic_error("makeCamera: unknown model " + std::string(model));
}

std::string quoteYamlString(const std::string& s) {
  static const char* kHex = "0123456789ABCDEF";
  std::string out = "\"";
  for (const char ch : s) {
    const auto byte = static_cast<unsigned char>(ch);
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += ch;
    } else if (ch == '\n') {
      out += "\\n";
    } else if (ch == '\t') {
      out += "\\t";
    } else if (byte < 0x20 || byte == 0x7f) {
      out += "\\x";
      out += kHex[byte >> 4];
      out += kHex[byte & 0xf];
    } else {
      out += ch;  // UTF-8 bytes pass through
    }
  }
  return out + "\"";
}

void applyMaskFromFile(const std::string& path, const std::string& keys, camera::Camera* camera,
                       const AnnularMask& mask) {
  try {
    applyAnnularMask(camera, mask);
  } catch (const CalibrationError& e) {
    fail(path, keys, e.what());
  }
}

}  // namespace internal

using internal::fail;

std::string formatName(CalibrationFormat format) {
  switch (format) {
    case CalibrationFormat::kCamodocalYaml:
      return "camodocal_yaml";
    case CalibrationFormat::kKalibrYaml:
      return "kalibr_yaml";
    case CalibrationFormat::kOcamCalibTxt:
      return "ocamcalib_txt";
  }
  return "unknown";
}

CalibrationFormat detectFormat(const std::string& path) {
  const std::string text = internal::readTextFile(path);
  // OpenCV-style YAML first: cv::FileStorage is the reader camodocal files are made for. A "%YAML"
  // file OpenCV cannot parse may still be plain YAML (e.g. "%YAML 1.2" Kalibr output), so its
  // error is only reported when nothing else matches.
  std::optional<std::string> opencv_error;
  if (internal::startsWithYamlDirective(text)) {
    try {
      if (internal::camodocalProbe(path, text)) return CalibrationFormat::kCamodocalYaml;
    } catch (const CalibrationError& e) {
      opencv_error = e.what();
    }
  }
  std::string yaml_error;
  if (const auto yaml = internal::yamlCppProbe(text, &yaml_error)) return *yaml;
  if (opencv_error) throw CalibrationError(*opencv_error);
  try {
    internal::ocamCalibProbe(path, text);
    return CalibrationFormat::kOcamCalibTxt;
  } catch (const CalibrationError& e) {
    std::string why = e.what();
    const std::string prefix = path + ": ";
    if (why.rfind(prefix, 0) == 0) why.erase(0, prefix.size());
    // A YAML syntax error is the likelier reason when the text is not even YAML.
    const std::string yaml_why = yaml_error.empty() ? "" : " (not parsable as YAML: " + yaml_error + ")";
    fail(path, "",
         "unknown calibration format: not a camodocal yaml (a YAML file with model_type), not a Kalibr "
         "camchain (a YAML mapping with a camN key holding camera_model)" +
             yaml_why + ", not an OCamCalib calib_results.txt (" + why + ")");
  }
}

Calibration readCalibration(const std::string& path) {
  switch (detectFormat(path)) {
    case CalibrationFormat::kCamodocalYaml:
      return readCamodocalYaml(path);
    case CalibrationFormat::kKalibrYaml:
      return readKalibrYaml(path);
    case CalibrationFormat::kOcamCalibTxt:
      return readOcamCalibTxt(path);
  }
  fail(path, "", "unknown calibration format");
}

void writeCalibration(const Calibration& calib, const std::string& path, CalibrationFormat format) {
  switch (format) {
    case CalibrationFormat::kCamodocalYaml:
      writeCamodocalYaml(calib, path);
      return;
    case CalibrationFormat::kKalibrYaml: {
      static const std::regex kCamKey("cam[0-9]+");
      writeKalibrYaml(calib, path, std::regex_match(calib.camera_name, kCamKey) ? calib.camera_name : "cam0");
      return;
    }
    case CalibrationFormat::kOcamCalibTxt:
      writeOcamCalibTxt(calib, path);
      return;
  }
  fail(path, "", "unknown calibration format");
}

void applyAnnularMask(camera::Camera* camera, const AnnularMask& mask) {
  if (camera == nullptr) throw CalibrationError("applyAnnularMask: no camera given");
  if (!std::isfinite(mask.center_x) || !std::isfinite(mask.center_y) || !std::isfinite(mask.min_r) ||
      !std::isfinite(mask.max_r)) {
    throw CalibrationError("annular mask: expected finite center_x, center_y, min_r, max_r");
  }
  if (!(mask.min_r >= 0)) {
    throw CalibrationError("annular mask: expected min_r >= 0, found " + internal::formatDouble(mask.min_r));
  }
  if (!(mask.max_r > mask.min_r)) {
    throw CalibrationError(
        "annular mask: expected max_r > min_r, found min_r = " + internal::formatDouble(mask.min_r) +
        ", max_r = " + internal::formatDouble(mask.max_r));
  }
  std::visit(
      [&](auto& model) {
        // unproject() writes the bearing whenever the pixel is in the model domain, whatever the
        // current band and image: a finite bearing is what counts here, not the return value.
        constexpr int kAzimuths = 3600;
        double theta_min_rad = 0;
        double theta_max_rad = std::numeric_limits<double>::infinity();
        Eigen::Vector3d bearing;
        for (int i = 0; i < kAzimuths; ++i) {
          const double phi = 2.0 * std::numbers::pi * i / kAzimuths;
          const Eigen::Vector2d dir(std::cos(phi), std::sin(phi));
          const Eigen::Vector2d center(mask.center_x, mask.center_y);
          model.unproject(center + mask.min_r * dir, &bearing);
          if (!bearing.allFinite()) {
            throw CalibrationError("annular mask: the inner circle (min_r = " +
                                   internal::formatDouble(mask.min_r) + ") leaves the model domain");
          }
          theta_min_rad = std::max(theta_min_rad, camera::thetaOfRay<double>(bearing));
          // Outer-circle points outside the model domain cannot be valid pixels anyway.
          model.unproject(center + mask.max_r * dir, &bearing);
          if (bearing.allFinite())
            theta_max_rad = std::min(theta_max_rad, camera::thetaOfRay<double>(bearing));
        }
        if (!std::isfinite(theta_max_rad)) theta_max_rad = model.thetaLimitRad();
        theta_max_rad = std::min(theta_max_rad, static_cast<double>(model.thetaLimitRad()));
        if (!(theta_min_rad < theta_max_rad)) {
          throw CalibrationError("annular mask: empty band (inner circle reaches " +
                                 internal::formatDouble(theta_min_rad * 180 / std::numbers::pi) +
                                 " deg, outer circle " +
                                 internal::formatDouble(theta_max_rad * 180 / std::numbers::pi) + " deg)");
        }
        model.setBand(theta_min_rad, theta_max_rad);
      },
      camera->model());
}

void writeMaskPng(const camera::MaskImage& mask, const std::string& path) {
  if (mask.width <= 0 || mask.height <= 0 ||
      mask.data.size() != static_cast<size_t>(mask.width) * static_cast<size_t>(mask.height)) {
    fail(path, "",
         "cannot write a mask of " + std::to_string(mask.width) + "x" + std::to_string(mask.height) +
             " with " + std::to_string(mask.data.size()) + " pixels");
  }
  // cv::Mat does not modify the data; the const_cast only satisfies its constructor.
  const cv::Mat image(mask.height, mask.width, CV_8UC1, const_cast<std::uint8_t*>(mask.data.data()));
  std::vector<uchar> png;
  try {
    // imencode + our own write instead of imwrite: imwrite picks the encoder from the file name,
    // which would be the temporary's ".tmp".
    if (!cv::imencode(".png", image, png)) fail(path, "", "PNG encoding failed");
  } catch (const cv::Exception& e) {
    fail(path, "", std::string("PNG encoding failed: ") + e.what());
  }
  internal::writeFileAtomically(path, std::string(png.begin(), png.end()));
}

}  // namespace palsim::io
