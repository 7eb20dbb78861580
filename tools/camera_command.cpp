#include "tools/camera_command.h"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "sim/camera/lens_info.h"
#include "sim/io/calibration_io.h"
#include "tools/cli_common.h"

namespace palsim::cli {

namespace {

struct CameraOptions {
  std::string file;
  bool json = false;
  std::string out;
  int precision = 17;
};

io::Calibration load(const CameraOptions& opt) {
  return io::readCalibration(opt.file.empty() ? builtinCalibrationPath() : opt.file);
}

nlohmann::json ringJson(const camera::RingResolution& r) {
  return {{"theta_deg", r.theta_deg},
          {"radius_px", r.radius_px},
          {"radial_px_per_deg", r.radial_px_per_deg},
          {"tangential_px_per_deg", r.tangential_px_per_deg},
          {"azimuthal_px_per_deg", r.azimuthal_px_per_deg}};
}

void printInfo(const CameraOptions& opt) {
  const std::string path = opt.file.empty() ? builtinCalibrationPath() : opt.file;
  const io::Calibration calib = io::readCalibration(path);
  const camera::LensInfo info = camera::computeLensInfo(calib.camera);
  if (opt.json) {
    nlohmann::json params = nlohmann::json::object();
    for (size_t i = 0; i < info.params.size(); ++i) params[info.param_names[i]] = info.params[i];
    nlohmann::json j = {
        {"file", path},
        {"model", info.model},
        {"width", info.width},
        {"height", info.height},
        {"params", params},
        {"theta_min_deg", info.theta_min_deg},
        {"theta_max_deg", info.theta_max_deg},
        {"theta_limit_deg", info.theta_limit_deg},
        {"principal_point_px", {info.principal_u, info.principal_v}},
        {"inner_edge", ringJson(info.inner)},
        {"outer_edge", ringJson(info.outer)},
        {"radius_at_90deg_px", info.radius_at_90deg_px ? nlohmann::json(*info.radius_at_90deg_px) : nullptr},
        {"valid_pixels", info.valid_pixels},
        {"negative_plane_share", info.negative_plane_share},
    };
    if (calib.mask) {
      j["mask"] = {{"center_x", calib.mask->center_x},
                   {"center_y", calib.mask->center_y},
                   {"min_r", calib.mask->min_r},
                   {"max_r", calib.mask->max_r}};
    }
    std::cout << j.dump(2) << "\n";
    return;
  }
  std::printf("file              %s\n", path.c_str());
  std::printf("model             %s\n", info.model.c_str());
  std::printf("image             %d x %d px\n", info.width, info.height);
  std::printf("parameters       ");
  for (size_t i = 0; i < info.params.size(); ++i) std::printf(" %s=%.10g", info.param_names[i].c_str(), info.params[i]);
  std::printf("\n");
  std::printf("principal point   (%.3f, %.3f) px\n", info.principal_u, info.principal_v);
  std::printf("valid band        %.2f .. %.2f deg from the optical axis (model domain ends at %.2f deg)\n",
              info.theta_min_deg, info.theta_max_deg, info.theta_limit_deg);
  if (calib.mask) {
    std::printf("annular mask      centre (%.3f, %.3f), radius %.1f .. %.1f px (LF-VIO mask keys)\n",
                calib.mask->center_x, calib.mask->center_y, calib.mask->min_r, calib.mask->max_r);
  }
  std::printf("                  radius [px]  theta [deg]  radial [px/deg]  tangential [px/deg]  "
              "azimuthal [px/deg]\n");
  for (const auto& [name, ring] : {std::pair{"inner edge", info.inner}, std::pair{"outer edge", info.outer}}) {
    std::printf("%-16s  %11.2f  %11.2f  %15.3f  %19.3f  %18.3f\n", name, ring.radius_px, ring.theta_deg,
                ring.radial_px_per_deg, ring.tangential_px_per_deg, ring.azimuthal_px_per_deg);
  }
  if (info.radius_at_90deg_px) {
    std::printf("theta = 90 deg    at %.2f px from the principal point\n", *info.radius_at_90deg_px);
  } else {
    std::printf("theta = 90 deg    outside the model domain\n");
  }
  std::printf("(radial: along the meridian; tangential: per degree of arc across it; azimuthal: per "
              "degree of azimuth)\n");
  std::printf("valid pixels      %ld, %.1f %% of them on the negative plane (z < 0)\n", info.valid_pixels,
              100.0 * info.negative_plane_share);
}

// Reads whitespace-separated rows of `n` numbers from stdin; blank lines and lines starting with '#'
// are skipped. Calls row(values) for each; a bad row is an InputError naming its line.
template <class Fn>
void forEachInputRow(int n, const char* what, Fn&& row) {
  std::string line;
  long line_no = 0;
  std::vector<double> v(n);
  while (std::getline(std::cin, line)) {
    ++line_no;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream ss(line);
    for (int i = 0; i < n; ++i) {
      if (!(ss >> v[i])) {
        throw InputError("stdin line " + std::to_string(line_no) + ": expected " + std::to_string(n) +
                         " numbers '" + what + "', got '" + line + "'");
      }
    }
    std::string rest;
    if (ss >> rest) {
      throw InputError("stdin line " + std::to_string(line_no) + ": expected " + std::to_string(n) +
                       " numbers '" + what + "', got extra '" + rest + "'");
    }
    row(v);
  }
}

void projectRays(const CameraOptions& opt) {
  const io::Calibration calib = load(opt);
  std::visit(
      [&](const auto& cam) {
        forEachInputRow(3, "x y z", [&](const std::vector<double>& v) {
          Eigen::Vector2d px;
          const bool valid = cam.project(Eigen::Vector3d(v[0], v[1], v[2]), &px);
          std::printf("%.*g %.*g %d\n", opt.precision, px.x(), opt.precision, px.y(), valid ? 1 : 0);
        });
      },
      calib.camera.model());
}

void unprojectPixels(const CameraOptions& opt) {
  const io::Calibration calib = load(opt);
  std::visit(
      [&](const auto& cam) {
        forEachInputRow(2, "u v", [&](const std::vector<double>& v) {
          Eigen::Vector3d f;
          const bool valid = cam.unproject(Eigen::Vector2d(v[0], v[1]), &f);
          std::printf("%.*g %.*g %.*g %d\n", opt.precision, f.x(), opt.precision, f.y(), opt.precision, f.z(),
                      valid ? 1 : 0);
        });
      },
      calib.camera.model());
}

void writeMask(const CameraOptions& opt) {
  const io::Calibration calib = load(opt);
  const camera::MaskImage mask = calib.camera.mask();
  io::writeMaskPng(mask, opt.out);
  long valid = 0;
  for (auto p : mask.data) valid += p != 0;
  std::printf("wrote %s (%d x %d, %ld valid pixels)\n", opt.out.c_str(), mask.width, mask.height, valid);
}

}  // namespace

void addCameraCommand(CLI::App& app) {
  auto* camera = app.add_subcommand("camera", "Lens models: inspect a calibration, its mask, project and lift");
  camera->require_subcommand(1);
  auto opt = std::make_shared<CameraOptions>();
  const std::string file_help =
      "Calibration file: camodocal/VINS/LF-VIO yaml, Kalibr camchain yaml or OCamCalib calib_results.txt "
      "(default: the built-in PAL calibration)";

  auto* info = camera->add_subcommand("info", "Print the lens table: model, band, radii, px/deg, negative plane");
  info->add_option("FILE", opt->file, file_help);
  info->add_flag("--json", opt->json, "Print one JSON object instead of the table");
  info->callback([opt] { printInfo(*opt); });

  auto* mask = camera->add_subcommand("mask", "Write the valid-region mask as an 8-bit PNG (255 = valid)");
  mask->add_option("FILE", opt->file, file_help);
  mask->add_option("--out,-o", opt->out, "Output PNG")->required();
  mask->callback([opt] { writeMask(*opt); });

  auto* project = camera->add_subcommand(
      "project", "Read rays 'x y z' (camera frame, one per line) on stdin, write 'u v valid' (NaN if none)");
  project->add_option("FILE", opt->file, file_help);
  project->add_option("--precision", opt->precision, "Significant digits of the output")->capture_default_str();
  project->callback([opt] { projectRays(*opt); });

  auto* unproject = camera->add_subcommand(
      "unproject", "Read pixels 'u v' on stdin, write unit bearings 'x y z valid' (z < 0: negative plane)");
  unproject->add_option("FILE", opt->file, file_help);
  unproject->add_option("--precision", opt->precision, "Significant digits of the output")->capture_default_str();
  unproject->callback([opt] { unprojectPixels(*opt); });
}

}  // namespace palsim::cli
