// OCamCalib calib_results.txt (Scaramuzza's OCamCalib toolbox, the file its C code reads with
// get_ocam_model). Layout: '#' comment lines and blank lines anywhere; the data lines, in order:
//   N a0 a1 .. a(N-1)     direct polynomial (ocam_model.ss, used by cam2world)
//   M i0 i1 .. i(M-1)     inverse polynomial (ocam_model.invpol, used by world2cam)
//   xc yc                 centre as ROW then COLUMN, 0-based (C convention)
//   c d e                 affine parameters
//   height width          image size
//
// Conversion to the camodocal convention of ScaramuzzaCamera (exact, no approximation):
//
// OCamCalib: [row; col] = [[c, d], [e, 1]] [x; y] + [xc; yc], ray (x, y, f(rho)), rho = |(x, y)|,
// f(rho) = sum a_i rho^i with a0 < 0, in OCamCalib's camera frame: x along rows, y along columns,
// optical axis along -z. camodocal (ours): [u; v] = [[C, D], [E, 1]] [X; Y] + [cx; cy] with
// u = column, v = row, ray (X, Y, -g(rho')), rho' = |(X, Y)|.
//
// 1. Frame. Take X = y, Y = x, Z = -z: swapping two axes and flipping the third is a proper
//    rotation (det +1), and it puts +Z on the optical axis, X along columns, Y along rows as our
//    camera frame wants. The ray becomes (X, Y, -f(rho)) with rho = |(X, Y)|.
// 2. Pixels. col = e x + y + yc = X + e Y + yc and row = c x + d y + xc = d X + c Y + xc, so
//    [u; v] = [[1, e], [d, c]] [X; Y] + [yc; xc]: the affine matrix acts on the other axis, and its
//    (2, 2) entry is c, not 1 as camodocal's form requires.
// 3. Scale. Let X' = c X, Y' = c Y (c > 0). Then [[1, e], [d, c]] [X; Y] = [[1/c, e/c], [d/c, 1]]
//    [X'; Y'], which is camodocal's form with C = 1/c, D = e/c, E = d/c, cx = yc, cy = xc. The ray
//    (X, Y, -f(rho)) is parallel to c (X, Y, -f(rho)) = (X', Y', -c f(rho'/c)), so
//    g(rho') = c f(rho'/c) = sum a_i c^(1-i) rho'^i:  g_i = a_i c^(1-i).
// 4. Inverse polynomial. Both map the elevation atan(z_oc / |(x, y)|) = atan2(-Z, |(X, Y)|) (the
//    same angle, since -Z = z_oc) to a sensor radius; ours is c times OCamCalib's: inv'_i = c inv_i.
// Writing is the inverse: c = 1/C, d = E/C, e = D/C, xc = cy, yc = cx, a_i = g_i c^(i-1),
// inv_i = inv'_i / c.
//
// Copying c, d, e across unchanged (with only the centre swapped) treats d and e as acting on the
// wrong axes and c on the wrong axis; on a real PAL (c - 1 ~ 5e-5) that is ~0.04 px at the rim.
#include <charconv>
#include <cmath>
#include <sstream>
#include <system_error>

#include "sim/io/calibration_io.h"
#include "sim/io/io_internal.h"

namespace palsim::io {
namespace {

using internal::fail;
using internal::formatDouble;

// What the file says, in OCamCalib's own convention, with the line of each section.
struct OcamModel {
  std::vector<double> poly, inv_poly;  // a0..a(N-1), i0..i(M-1)
  double xc = 0, yc = 0;               // row, column of the centre
  double c = 1, d = 0, e = 0;
  int height = 0, width = 0;
  int poly_line = 0, inv_poly_line = 0, center_line = 0, affine_line = 0, size_line = 0;
};

std::string lineWhere(int line) { return "line " + std::to_string(line); }

// The whole token as a double; locale-independent (std::from_chars), a leading '+' allowed.
bool parseDouble(const std::string& token, double* value) {
  const char* begin = token.data();
  const char* end = token.data() + token.size();
  if (begin != end && *begin == '+') ++begin;
  const auto result = std::from_chars(begin, end, *value);
  return result.ec == std::errc() && result.ptr == end;
}

struct Section {
  const char* what;  // for messages, e.g. "the inverse polynomial 'M i0 .. i(M-1)'"
  bool counted;      // first token is the number of values that follow
  size_t fixed;      // number of values when not counted
};

const Section kSections[] = {
    {"the direct polynomial 'N a0 .. a(N-1)'", true, 0},   // ocam_model.ss
    {"the inverse polynomial 'M i0 .. i(M-1)'", true, 0},  // ocam_model.invpol
    {"the centre 'xc yc' (row, column)", false, 2},        //
    {"the affine parameters 'c d e'", false, 3},           //
    {"the image size 'height width'", false, 2},           //
};
constexpr int kNumSections = sizeof(kSections) / sizeof(kSections[0]);

OcamModel parseOcam(const std::string& path, const std::string& text) {
  OcamModel m;
  std::istringstream in(text);
  std::string line;
  int line_number = 0, section = 0, last_data_line = 0;
  std::vector<std::vector<double>> values(kNumSections);
  std::vector<int> lines(kNumSections, 0);
  while (std::getline(in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream tokens(line);
    std::vector<std::string> words;
    for (std::string w; tokens >> w;) words.push_back(w);
    if (words.empty() || words[0][0] == '#') continue;
    if (section == kNumSections) {
      fail(path, lineWhere(line_number), "unexpected data after the image size: '" + line + "'");
    }
    const Section& s = kSections[section];
    std::vector<double> numbers;
    for (const std::string& w : words) {
      double v = 0;
      if (!parseDouble(w, &v))
        fail(path, lineWhere(line_number),
             std::string("expected ") + s.what + ", found '" + w + "' (not a number)");
      if (!std::isfinite(v))
        fail(path, lineWhere(line_number),
             std::string("expected ") + s.what + ", found the non-finite '" + w + "'");
      numbers.push_back(v);
    }
    if (s.counted) {
      const double count = numbers[0];
      if (count != std::floor(count) || count < 0 || count > 1000) {
        fail(
            path, lineWhere(line_number),
            std::string("expected ") + s.what + ", the count " + words[0] + " is not a non-negative integer");
      }
      const size_t n = static_cast<size_t>(count);
      if (numbers.size() - 1 != n) {
        fail(path, lineWhere(line_number),
             std::string("expected ") + s.what + " with " + words[0] + " numbers after the count, found " +
                 std::to_string(numbers.size() - 1));
      }
      numbers.erase(numbers.begin());
    } else if (numbers.size() != s.fixed) {
      fail(path, lineWhere(line_number),
           std::string("expected ") + s.what + " (" + std::to_string(s.fixed) + " numbers), found " +
               std::to_string(numbers.size()));
    }
    values[section] = numbers;
    lines[section] = line_number;
    last_data_line = line_number;
    ++section;
  }
  if (section < kNumSections) {
    fail(path, "end of file (line " + std::to_string(line_number) + ")",
         std::string("expected ") + kSections[section].what +
             (last_data_line > 0 ? " after line " + std::to_string(last_data_line) : std::string()) +
             ": the file is truncated or not an OCamCalib calib_results.txt");
  }
  if (values[0].empty())
    fail(path, lineWhere(lines[0]), "expected at least one direct polynomial coefficient");
  m.poly = values[0];
  m.inv_poly = values[1];
  m.xc = values[2][0];
  m.yc = values[2][1];
  m.c = values[3][0];
  m.d = values[3][1];
  m.e = values[3][2];
  for (int i = 0; i < 2; ++i) {
    const double v = values[4][i];
    if (v != std::floor(v) || std::abs(v) > 1e9) {
      fail(path, lineWhere(lines[4]),
           std::string("expected integer ") + (i == 0 ? "height" : "width") + ", found " + formatDouble(v));
    }
  }
  m.height = static_cast<int>(values[4][0]);
  m.width = static_cast<int>(values[4][1]);
  m.poly_line = lines[0];
  m.inv_poly_line = lines[1];
  m.center_line = lines[2];
  m.affine_line = lines[3];
  m.size_line = lines[4];
  return m;
}

}  // namespace

namespace internal {

void ocamCalibProbe(const std::string& path, const std::string& text) { parseOcam(path, text); }

}  // namespace internal

Calibration readOcamCalibTxt(const std::string& path) {
  const OcamModel m = parseOcam(path, internal::readTextFile(path));
  internal::validateImageSize(path, m.width, m.height, lineWhere(m.size_line) + " (width)",
                              lineWhere(m.size_line) + " (height)");
  const std::string affine = lineWhere(m.affine_line);
  if (!(m.c > 0)) fail(path, affine + " (c)", "expected c > 0, found " + formatDouble(m.c));
  if (m.c - m.d * m.e == 0) fail(path, affine, "expected an invertible affine matrix (c - d e != 0)");

  // See the derivation at the top of the file.
  const double c = m.c;
  std::vector<double> params = {1.0 / c, m.e / c, m.d / c, m.yc, m.xc};
  internal::ParamKeys keys = {affine + " (c)", affine + " (e, c)", affine + " (d, c)",
                              lineWhere(m.center_line) + " (yc)", lineWhere(m.center_line) + " (xc)"};
  for (size_t i = 0; i < m.poly.size(); ++i) {
    params.push_back(m.poly[i] * std::pow(c, 1.0 - static_cast<double>(i)));
    keys.push_back(lineWhere(m.poly_line) + " (a" + std::to_string(i) + ")");
  }
  std::vector<double> inv_poly;
  for (double v : m.inv_poly) inv_poly.push_back(c * v);
  while (!inv_poly.empty() && inv_poly.back() == 0) inv_poly.pop_back();
  internal::validateParams(path, "scaramuzza", params, keys);

  Calibration calib;
  calib.camera = internal::makeCamera("scaramuzza", m.width, m.height, params, inv_poly);
  return calib;
}

void writeOcamCalibTxt(const Calibration& calib, const std::string& path) {
  const auto* model = std::get_if<camera::ScaramuzzaCamera<double>>(&calib.camera.model());
  if (model == nullptr) {
    fail(path, "",
         "OCamCalib calib_results.txt holds only the Scaramuzza model, the camera is " +
             calib.camera.modelName());
  }
  const std::vector<double> params = calib.camera.params();
  internal::ParamKeys keys = {"affine c", "affine d", "affine e", "centre column", "centre row"};
  for (size_t i = 5; i < params.size(); ++i) keys.push_back("polynomial a" + std::to_string(i - 5));
  internal::validateImageSize(path, model->width(), model->height(), "image width", "image height");
  internal::validateParams(path, "scaramuzza", params, keys);
  if (!(model->c() > 0)) {
    fail(path, "affine c", "OCamCalib's form needs camodocal's ac > 0, found " + formatDouble(model->c()));
  }

  // Inverse of the conversion at the top of the file.
  const double c = 1.0 / model->c();
  const double d = model->e() / model->c();
  const double e = model->d() / model->c();
  std::ostringstream out;
  out << "#polynomial coefficients for the DIRECT mapping function (ocam_model.ss in MATLAB). These are "
         "used by cam2world\n\n";
  out << model->poly().size();
  for (int i = 0; i < model->poly().size(); ++i) {
    out << " " << formatDouble(model->poly()(i) * std::pow(c, static_cast<double>(i) - 1.0));
  }
  out << "\n\n#polynomial coefficients for the inverse mapping function (ocam_model.invpol in MATLAB). "
         "These are used by world2cam\n\n";
  out << model->invPoly().size();
  for (int i = 0; i < model->invPoly().size(); ++i) out << " " << formatDouble(model->invPoly()(i) / c);
  out << "\n\n#center: \"row\" and \"column\", starting from 0 (C convention)\n\n";
  out << formatDouble(model->cy()) << " " << formatDouble(model->cx()) << "\n";
  out << "\n#affine parameters \"c\", \"d\", \"e\"\n\n";
  out << formatDouble(c) << " " << formatDouble(d) << " " << formatDouble(e) << "\n";
  out << "\n#image size: \"height\" and \"width\"\n\n";
  out << model->height() << " " << model->width() << "\n";
  internal::writeFileAtomically(path, out.str());
}

}  // namespace palsim::io
