// Shared pieces of the calibration readers and writers (not part of the public API): error
// messages, file access, number formatting and the model checks every format applies.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "sim/io/calibration_io.h"

namespace palsim::io::internal {

/// Throws CalibrationError "<path>: <where>: <what>". `where` is "key 'x'", "line 7", ... and may
/// be empty.
[[noreturn]] void fail(const std::string& path, const std::string& where, const std::string& what);

/// "key 'name'".
std::string keyWhere(const std::string& key);

/// Whole file as text; CalibrationError if it cannot be opened or read.
std::string readTextFile(const std::string& path);

/// Writes `path + ".tmp"`, then renames it over `path`. On failure the temporary is removed and
/// CalibrationError thrown; an existing file at `path` is left as it was.
void writeFileAtomically(const std::string& path, const std::string& content);

/// 17 significant digits: enough for every double to read back bit-exactly.
std::string formatDouble(double value);

/// Lower-case copy (ASCII).
std::string toLower(std::string_view s);

/// Where each model parameter came from (or goes to) in a file, in the model's parameter order
/// (see the lens headers); used to name the offending key in validation messages.
using ParamKeys = std::vector<std::string>;

/// The checks every reader applies (and every writer, before writing): finite numbers, image size >
/// 0, focal lengths / gammas > 0, Scaramuzza a0 < 0 and c - d e != 0, MEI xi >= 0, DS alpha in
/// [0, 1], EUCM alpha in [0, 1] and beta > 0. `model` is the lens model's kName.
void validateImageSize(const std::string& path, int width, int height, const std::string& width_key,
                       const std::string& height_key);
void validateParams(const std::string& path, std::string_view model, const std::vector<double>& params,
                    const ParamKeys& keys);

/// Builds the camera for params in the model's parameter order (sizes already checked). For
/// Scaramuzza, params are [c, d, e, cx, cy, a0..aN] and inv_poly may be empty (one is fitted).
camera::Camera makeCamera(std::string_view model, int width, int height, const std::vector<double>& params,
                          const std::vector<double>& inv_poly = {});

/// Applies a mask read from `path`, naming the mask keys if it is unusable.
void applyMaskFromFile(const std::string& path, const std::string& keys, camera::Camera* camera,
                       const AnnularMask& mask);

/// Double-quoted YAML scalar (escapes '"', '\\' and control characters); both cv::FileStorage and
/// yaml-cpp read it back verbatim.
std::string quoteYamlString(const std::string& s);

// Format probes for detectFormat, each next to its format's reader.
/// True iff the text starts (after an optional UTF-8 BOM) with a "%YAML" directive.
bool startsWithYamlDirective(const std::string& text);
/// Comments out that directive in place ("%YAML:1.0" is OpenCV's, not valid YAML for yaml-cpp), so
/// line numbers stay those of the file.
void commentOutYamlDirective(std::string* text);
/// Parses with cv::FileStorage; true iff there is a top-level model_type. Throws CalibrationError
/// if OpenCV cannot parse the text.
bool camodocalProbe(const std::string& path, const std::string& text);
/// Parses with yaml-cpp: camodocal for a mapping with model_type, Kalibr for a mapping with a camN
/// key holding camera_model, nothing otherwise. For text yaml-cpp cannot parse, also nothing, with
/// the syntax error ("line 3, column 5: ...") in *yaml_error.
std::optional<CalibrationFormat> yamlCppProbe(const std::string& text, std::string* yaml_error);
/// Throws CalibrationError (with the line) unless the text has the OCamCalib layout.
void ocamCalibProbe(const std::string& path, const std::string& text);

}  // namespace palsim::io::internal
