// A colour texture with its mip chain and sampler, sampled in linear colour.
//
// Storage is 8-bit RGBA in sRGB encoding (as glTF colour textures are); the mip levels are averaged
// in linear colour and stored back as sRGB, so a level is the true box-filtered mean of the level
// below. sample() returns linear RGBA (alpha is linear already).
//
// UV convention (glTF): (0, 0) is the top-left corner of the image, u to the right, v down; texel
// (i, j) covers u in [i, i + 1) / width. The level of detail is log2 of the sample's footprint
// measured in level-0 texels: <= 0 magnifies, 1 means the footprint spans 2 texels, and so on.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace palsim::scenes {

enum class WrapMode { kRepeat, kClampToEdge, kMirroredRepeat };
enum class FilterMode { kNearest, kLinear };

/// glTF sampler, reduced: mag filter, min filter with or without mip-mapping, wrap modes.
struct Sampler {
  WrapMode wrap_s = WrapMode::kRepeat;
  WrapMode wrap_t = WrapMode::kRepeat;
  FilterMode mag_filter = FilterMode::kLinear;
  FilterMode min_filter = FilterMode::kLinear;  ///< filter inside a level when minifying
  bool mipmaps = true;                          ///< glTF's *_MIPMAP_* min filters (and the default)
  FilterMode mip_filter = FilterMode::kLinear;  ///< between levels (LINEAR_MIPMAP_LINEAR = trilinear)
};

class Texture {
 public:
  Texture() = default;
  /// rgba: width * height * 4 bytes, sRGB-encoded, row 0 at v = 0. Builds the mip chain.
  Texture(std::string name, int width, int height, std::vector<std::uint8_t> rgba, Sampler sampler = {});

  const std::string& name() const { return name_; }
  int width() const { return levels_.empty() ? 0 : levels_[0].width; }
  int height() const { return levels_.empty() ? 0 : levels_[0].height; }
  int levelCount() const { return static_cast<int>(levels_.size()); }
  const Sampler& sampler() const { return sampler_; }
  /// Level-0 texels, sRGB RGBA8.
  const std::vector<std::uint8_t>& rgba() const { return levels_.at(0).rgba; }
  /// Size and sRGB RGBA8 texels of mip level `level` (0 .. levelCount() - 1; std::out_of_range else).
  int levelWidth(int level) const;
  int levelHeight(int level) const;
  const std::vector<std::uint8_t>& levelRgba(int level) const;

  /// Linear RGBA at uv with the given level of detail (see top of file).
  Eigen::Vector4f sample(const Eigen::Vector2f& uv, float lod) const;

 private:
  struct Level {
    int width = 0, height = 0;
    std::vector<std::uint8_t> rgba;
  };
  Eigen::Vector4f fetch(const Level& level, int x, int y) const;
  Eigen::Vector4f sampleLevel(int level, const Eigen::Vector2f& uv, FilterMode filter) const;

  std::string name_;
  Sampler sampler_;
  std::vector<Level> levels_;
};

/// sRGB <-> linear transfer (IEC 61966-2-1).
float srgbToLinear(float srgb);
float linearToSrgb(float linear);

}  // namespace palsim::scenes
