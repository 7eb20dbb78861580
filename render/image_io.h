// Image files the renderer writes: 8-bit PNG (gray or RGB) and float32 OpenEXR (range maps,
// normals). Every writer writes `path + ".tmp"` and renames it into place, so an interrupted run
// never leaves a file that looks complete. Output is byte-deterministic for the same pixels.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace palsim::render {

class ImageIoError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// channels: 1 (gray) or 3 (RGB, interleaved in R G B order).
void writePng(const std::string& path, int width, int height, int channels, const std::vector<std::uint8_t>& pixels);

/// One float32 channel (e.g. "Y" for a range map), row-major. `quantity` is stored as the string
/// attribute "palsim_quantity" (e.g. "range_along_ray_m") so readers know what the numbers mean.
void writeExr(const std::string& path, int width, int height, const std::vector<float>& values,
              const std::string& channel = "Y", const std::string& quantity = "");
/// Three float32 channels R G B from a vector field (e.g. world-frame normals).
void writeExrVector(const std::string& path, int width, int height, const std::vector<Eigen::Vector3f>& values,
                    const std::string& quantity = "");

/// Two uint32 channels "mesh" and "triangle" (primitive ids; 0xffffffff where nothing was hit).
void writeExrIds(const std::string& path, int width, int height, const std::vector<std::uint32_t>& mesh_id,
                 const std::vector<std::uint32_t>& triangle_id);

/// Reads one float32 channel written by writeExr.
std::vector<float> readExr(const std::string& path, int* width, int* height, const std::string& channel = "Y");

}  // namespace palsim::render
