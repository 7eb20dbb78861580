// camodocal / VINS-Mono / LF-VIO calibration yaml (OpenCV FileStorage "%YAML:1.0").
//
// Read with cv::FileStorage, the reader these files are written for (camodocal writes them with
// it, VINS-Mono and LF-VIO read them with it), so whatever those tools accept we accept, including a
// whole estimator config with many other keys. cv::FileNode of a missing key is empty and converts
// to 0 without complaint: every required key is checked explicitly instead.
//
// Written as text (not through cv::FileStorage) to control number formatting: shortest
// round-trip digits, so write -> read is bit-exact.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <opencv2/core.hpp>
#include <regex>
#include <sstream>

#include "sim/io/calibration_io.h"
#include "sim/io/io_internal.h"

namespace palsim::io {
namespace {

using internal::fail;
using internal::keyWhere;

constexpr int kPolySize = 5;      // camodocal's SCARAMUZZA_POLY_SIZE: p0..p4
constexpr int kInvPolySize = 20;  // camodocal's SCARAMUZZA_INV_POLY_SIZE: p0..p19

// One number of the file: its section (a top-level mapping), its name inside it and the index of
// the model parameter it holds (model parameter order, see the lens headers).
struct Field {
  const char* section;
  const char* name;
  int param;
};

struct ModelType {
  const char* type;           // camodocal model_type, upper case as camodocal writes it
  const char* model;          // lens model kName
  std::vector<Field> fields;  // in camodocal's file order
};

const std::vector<ModelType>& modelTypes() {
  static const std::vector<ModelType> kTypes = {
      // Scaramuzza params [c, d, e, cx, cy, a0..a4]; inv_poly_parameters are handled apart.
      {"SCARAMUZZA",
       "scaramuzza",
       {{"poly_parameters", "p0", 5},
        {"poly_parameters", "p1", 6},
        {"poly_parameters", "p2", 7},
        {"poly_parameters", "p3", 8},
        {"poly_parameters", "p4", 9},
        {"affine_parameters", "ac", 0},
        {"affine_parameters", "ad", 1},
        {"affine_parameters", "ae", 2},
        {"affine_parameters", "cx", 3},
        {"affine_parameters", "cy", 4}}},
      // MEI params [xi, k1, k2, p1, p2, gamma1, gamma2, u0, v0].
      {"MEI",
       "mei",
       {{"mirror_parameters", "xi", 0},
        {"distortion_parameters", "k1", 1},
        {"distortion_parameters", "k2", 2},
        {"distortion_parameters", "p1", 3},
        {"distortion_parameters", "p2", 4},
        {"projection_parameters", "gamma1", 5},
        {"projection_parameters", "gamma2", 6},
        {"projection_parameters", "u0", 7},
        {"projection_parameters", "v0", 8}}},
      // Kannala-Brandt params [fx, fy, cx, cy, k1, k2, k3, k4]; camodocal's k2..k5 are our k1..k4.
      {"KANNALA_BRANDT",
       "kannala_brandt",
       {{"projection_parameters", "k2", 4},
        {"projection_parameters", "k3", 5},
        {"projection_parameters", "k4", 6},
        {"projection_parameters", "k5", 7},
        {"projection_parameters", "mu", 0},
        {"projection_parameters", "mv", 1},
        {"projection_parameters", "u0", 2},
        {"projection_parameters", "v0", 3}}},
      // Pinhole params [fx, fy, cx, cy, k1, k2, p1, p2].
      {"PINHOLE",
       "pinhole",
       {{"distortion_parameters", "k1", 4},
        {"distortion_parameters", "k2", 5},
        {"distortion_parameters", "p1", 6},
        {"distortion_parameters", "p2", 7},
        {"projection_parameters", "fx", 0},
        {"projection_parameters", "fy", 1},
        {"projection_parameters", "cx", 2},
        {"projection_parameters", "cy", 3}}},
  };
  return kTypes;
}

std::string acceptedTypes() {
  std::string s;
  for (const auto& t : modelTypes()) s += (s.empty() ? "" : ", ") + std::string(t.type);
  return s;
}

constexpr std::array<const char*, 4> kMaskKeys = {"center_x", "center_y", "min_r", "max_r"};

// ----------------------------------------------------------------------------- reading

std::string describe(const cv::FileNode& node) {
  if (node.empty() || node.isNone()) return "nothing";
  if (node.isString()) return "the string '" + static_cast<std::string>(node) + "'";
  if (node.isInt()) return "the integer " + std::to_string(static_cast<int>(node));
  if (node.isReal()) return "the number " + internal::formatDouble(static_cast<double>(node));
  if (node.isMap()) return "a mapping";
  if (node.isSeq()) return "a sequence";
  return "a value of OpenCV FileNode type " + std::to_string(node.type());
}

bool present(const cv::FileNode& node) { return !node.empty() && !node.isNone(); }

// The camodocal key as a user finds it in the file, e.g. "poly_parameters.p3".
std::string dotted(const std::string& section, const std::string& name) { return section + "." + name; }

double readNumber(const std::string& path, const cv::FileNode& node, const std::string& key) {
  if (!present(node)) fail(path, keyWhere(key), "missing, expected a number");
  double value = 0;
  if (node.isInt()) {
    value = static_cast<int>(node);
  } else if (node.isReal()) {
    value = static_cast<double>(node);
  } else {
    fail(path, keyWhere(key), "expected a number, found " + describe(node));
  }
  if (!std::isfinite(value)) fail(path, keyWhere(key), "expected a finite number, found " + describe(node));
  return value;
}

int readInt(const std::string& path, const cv::FileNode& node, const std::string& key) {
  if (!present(node)) fail(path, keyWhere(key), "missing, expected an integer");
  if (node.isInt()) return static_cast<int>(node);
  if (node.isReal()) {
    const double v = static_cast<double>(node);
    if (std::isfinite(v) && v == std::floor(v) && std::abs(v) <= std::numeric_limits<int>::max()) {
      return static_cast<int>(v);
    }
  }
  fail(path, keyWhere(key), "expected an integer, found " + describe(node));
}

const cv::FileNode requireMap(const std::string& path, const cv::FileNode& root, const std::string& key,
                              const std::string& what_for) {
  const cv::FileNode node = root[key];
  if (!present(node)) fail(path, keyWhere(key), "missing, expected a mapping with " + what_for);
  if (!node.isMap())
    fail(path, keyWhere(key), "expected a mapping with " + what_for + ", found " + describe(node));
  return node;
}

std::vector<std::string> childNames(const cv::FileNode& map) {
  std::vector<std::string> names;
  for (auto it = map.begin(); it != map.end(); ++it) names.push_back((*it).name());
  return names;
}

// Index of a "p<i>" key, or -1.
int polyIndex(const std::string& name) {
  static const std::regex kPolyKey("p(0|[1-9][0-9]*)");
  if (!std::regex_match(name, kPolyKey) || name.size() > 6) return -1;
  return std::stoi(name.substr(1));
}

// Parses with cv::FileStorage. OpenCV only recognises YAML that starts with the "%YAML" directive
// (camodocal always writes it); a hand-written file without it gets one prepended, and the line
// numbers of OpenCV's parse errors are shifted back.
void openCvYaml(const std::string& path, const std::string& text, cv::FileStorage* fs) {
  const bool has_directive = internal::startsWithYamlDirective(text);
  const std::string content = has_directive ? text : "%YAML:1.0\n" + text;
  try {
    if (!fs->open(content, cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML)) {
      fail(path, "", "OpenCV FileStorage cannot parse the file as YAML");
    }
  } catch (const cv::Exception& e) {
    // OpenCV's parse errors read "... in function '(<line>): <message>'".
    static const std::regex kLineMessage(R"(\((\d+)\): ([^']*))");
    std::smatch m;
    const std::string msg = e.msg;
    if (std::regex_search(msg, m, kLineMessage)) {
      const int line = std::stoi(m[1].str()) - (has_directive ? 0 : 1);
      fail(path, "line " + std::to_string(line), "malformed YAML (OpenCV FileStorage): " + m[2].str());
    }
    fail(path, "", "malformed YAML (OpenCV FileStorage): " + msg);
  }
}

std::vector<double> readInvPoly(const std::string& path, const cv::FileNode& root) {
  const std::string section = "inv_poly_parameters";
  const cv::FileNode node = root[section];
  if (!present(node)) return {};  // absent: the model fits one
  if (!node.isMap()) {
    fail(path, keyWhere(section), "expected a mapping with p0..p19, found " + describe(node));
  }
  std::vector<bool> seen(kInvPolySize, false);
  for (const std::string& name : childNames(node)) {
    const int i = polyIndex(name);
    if (i < 0 || i >= kInvPolySize) {
      fail(path, keyWhere(dotted(section, name)),
           "unexpected key: camodocal's inverse polynomial has the coefficients p0..p19");
    }
    seen[i] = true;
  }
  const int count = static_cast<int>(std::find(seen.rbegin(), seen.rend(), true).base() - seen.begin());
  std::vector<double> inv(count);
  for (int i = 0; i < count; ++i) {
    const std::string name = "p" + std::to_string(i);
    if (!seen[i]) {
      fail(path, keyWhere(dotted(section, name)),
           "missing: the coefficients must be p0..pN without gaps (the file has p" +
               std::to_string(count - 1) + ")");
    }
    inv[i] = readNumber(path, node[name], dotted(section, name));
  }
  // camodocal pads with zeros to 20; an all-zero polynomial means "none" (the model fits one).
  while (!inv.empty() && inv.back() == 0) inv.pop_back();
  return inv;
}

void checkPolyKeys(const std::string& path, const cv::FileNode& node) {
  for (const std::string& name : childNames(node)) {
    const int i = polyIndex(name);
    if (i < 0 || i >= kPolySize) {
      fail(path, keyWhere(dotted("poly_parameters", name)),
           "unexpected key: camodocal's SCARAMUZZA polynomial has the 5 coefficients p0..p4");
    }
  }
}

std::optional<AnnularMask> readMask(const std::string& path, const cv::FileNode& root) {
  std::vector<std::string> have, missing;
  for (const char* key : kMaskKeys) (present(root[key]) ? have : missing).push_back(key);
  if (have.empty()) return std::nullopt;
  auto join = [](const std::vector<std::string>& v) {
    std::string s;
    for (const auto& k : v) s += (s.empty() ? "" : ", ") + k;
    return s;
  };
  if (!missing.empty()) {
    fail(path, "mask keys",
         "LF-VIO's annular mask needs all of center_x, center_y, min_r, max_r; the file has " + join(have) +
             " but not " + join(missing));
  }
  AnnularMask mask;
  mask.center_x = readNumber(path, root["center_x"], "center_x");
  mask.center_y = readNumber(path, root["center_y"], "center_y");
  mask.min_r = readNumber(path, root["min_r"], "min_r");
  mask.max_r = readNumber(path, root["max_r"], "max_r");
  return mask;
}

Calibration parse(const std::string& path, const cv::FileStorage& fs) {
  const cv::FileNode root = fs.root();
  const cv::FileNode type_node = root["model_type"];
  if (!present(type_node)) fail(path, keyWhere("model_type"), "missing, expected one of " + acceptedTypes());
  if (!type_node.isString()) {
    fail(path, keyWhere("model_type"),
         "expected one of " + acceptedTypes() + ", found " + describe(type_node));
  }
  const std::string type_name = static_cast<std::string>(type_node);
  const ModelType* type = nullptr;
  for (const auto& t : modelTypes()) {
    if (internal::toLower(t.type) == internal::toLower(type_name)) type = &t;
  }
  if (type == nullptr) {
    fail(path, keyWhere("model_type"),
         "unknown model type '" + type_name + "', expected one of " + acceptedTypes() + " (any case)");
  }

  Calibration calib;
  const cv::FileNode name_node = root["camera_name"];
  if (present(name_node)) {
    if (!name_node.isString())
      fail(path, keyWhere("camera_name"), "expected a string, found " + describe(name_node));
    calib.camera_name = static_cast<std::string>(name_node);
  }
  const int width = readInt(path, root["image_width"], "image_width");
  const int height = readInt(path, root["image_height"], "image_height");
  internal::validateImageSize(path, width, height, keyWhere("image_width"), keyWhere("image_height"));

  std::vector<double> params(type->fields.size());
  internal::ParamKeys keys(type->fields.size());
  for (const Field& f : type->fields) {
    std::string what_for;
    for (const Field& g : type->fields) {
      if (std::string(g.section) == f.section)
        what_for += (what_for.empty() ? "" : ", ") + std::string(g.name);
    }
    const cv::FileNode section = requireMap(path, root, f.section, what_for);
    params[f.param] = readNumber(path, section[f.name], dotted(f.section, f.name));
    keys[f.param] = keyWhere(dotted(f.section, f.name));
  }
  std::vector<double> inv_poly;
  if (std::string(type->model) == "scaramuzza") {
    checkPolyKeys(path, root["poly_parameters"]);
    inv_poly = readInvPoly(path, root);
  }
  internal::validateParams(path, type->model, params, keys);
  calib.camera = internal::makeCamera(type->model, width, height, params, inv_poly);

  calib.mask = readMask(path, root);
  if (calib.mask)
    internal::applyMaskFromFile(path, "mask keys center_x/center_y/min_r/max_r", &calib.camera, *calib.mask);
  return calib;
}

// ----------------------------------------------------------------------------- writing

const ModelType& typeForWriting(const std::string& path, const camera::Camera& cam) {
  const std::string model = cam.modelName();
  for (const auto& t : modelTypes()) {
    if (model == t.model) return t;
  }
  fail(path, "",
       "camodocal has no model type for the " + model + " model (it has " + acceptedTypes() +
           "); write it as a Kalibr camchain instead");
}

}  // namespace

namespace internal {

bool startsWithYamlDirective(const std::string& text) {
  const std::string_view bom = "\xEF\xBB\xBF";
  std::string_view s(text);
  if (s.substr(0, bom.size()) == bom) s.remove_prefix(bom.size());
  return s.substr(0, 5) == "%YAML";
}

void commentOutYamlDirective(std::string* text) {
  const size_t at = text->find("%YAML");  // after a BOM, if any
  if (at != std::string::npos) text->insert(at, "#");
}

bool camodocalProbe(const std::string& path, const std::string& text) {
  cv::FileStorage fs;
  openCvYaml(path, text, &fs);
  return present(fs.root()["model_type"]);
}

}  // namespace internal

Calibration readCamodocalYaml(const std::string& path) {
  const std::string text = internal::readTextFile(path);
  cv::FileStorage fs;
  openCvYaml(path, text, &fs);
  return parse(path, fs);
}

void writeCamodocalYaml(const Calibration& calib, const std::string& path) {
  internal::writeFileAtomically(path, camodocalYamlText(calib, path));
}

std::string camodocalYamlText(const Calibration& calib, const std::string& path) {
  const camera::Camera& cam = calib.camera;
  const ModelType& type = typeForWriting(path, cam);
  std::vector<double> params = cam.params();
  std::vector<double> inv_poly;
  const bool scaramuzza = std::string(type.model) == "scaramuzza";
  if (scaramuzza) {
    const auto& m = std::get<camera::ScaramuzzaCamera<double>>(cam.model());
    const int poly_size = static_cast<int>(m.poly().size());
    if (poly_size > kPolySize) {
      fail(path, keyWhere("poly_parameters"),
           "camodocal's SCARAMUZZA holds at most 5 polynomial coefficients (p0..p4), the camera has " +
               std::to_string(poly_size));
    }
    if (m.invPoly().size() > kInvPolySize) {
      fail(path, keyWhere("inv_poly_parameters"),
           "camodocal's SCARAMUZZA holds at most 20 inverse polynomial coefficients (p0..p19), the camera "
           "has " +
               std::to_string(m.invPoly().size()));
    }
    params.resize(5 + kPolySize, 0.0);  // pad a0..aN with zeros to p0..p4
    inv_poly.assign(m.invPoly().data(), m.invPoly().data() + m.invPoly().size());
    inv_poly.resize(kInvPolySize, 0.0);
  }
  internal::ParamKeys keys(params.size());
  for (const Field& f : type.fields) keys[f.param] = keyWhere(dotted(f.section, f.name));
  internal::validateImageSize(path, cam.width(), cam.height(), keyWhere("image_width"),
                              keyWhere("image_height"));
  internal::validateParams(path, type.model, params, keys);
  if (calib.mask) {
    const AnnularMask& m = *calib.mask;
    if (!std::isfinite(m.center_x) || !std::isfinite(m.center_y) || !std::isfinite(m.min_r) ||
        !std::isfinite(m.max_r) || !(m.min_r >= 0) || !(m.max_r > m.min_r)) {
      fail(path, "mask keys", "expected finite center_x, center_y and 0 <= min_r < max_r");
    }
  }

  std::ostringstream out;
  out << "%YAML:1.0\n---\n";
  out << "model_type: " << type.type << "\n";
  out << "camera_name: " << internal::quoteYamlString(calib.camera_name) << "\n";
  out << "image_width: " << cam.width() << "\n";
  out << "image_height: " << cam.height() << "\n";
  std::string open_section;
  auto writeInvPoly = [&] {
    out << "inv_poly_parameters:\n";
    for (int i = 0; i < kInvPolySize; ++i)
      out << "   p" << i << ": " << internal::formatDouble(inv_poly[i]) << "\n";
  };
  for (const Field& f : type.fields) {
    if (open_section != f.section) {
      // camodocal's order: the inverse polynomial sits between the polynomial and the affine part.
      if (scaramuzza && std::string(f.section) == "affine_parameters") writeInvPoly();
      out << f.section << ":\n";
      open_section = f.section;
    }
    out << "   " << f.name << ": " << internal::formatDouble(params[f.param]) << "\n";
  }
  if (calib.mask) {
    // LF-VIO's annular mask, top level as LF-VIO reads it.
    const AnnularMask& m = *calib.mask;
    out << "center_x: " << internal::formatDouble(m.center_x) << "\n";
    out << "center_y: " << internal::formatDouble(m.center_y) << "\n";
    out << "min_r: " << internal::formatDouble(m.min_r) << "\n";
    out << "max_r: " << internal::formatDouble(m.max_r) << "\n";
  }
  return out.str();
}

}  // namespace palsim::io
