// Private to scenes/: the building blocks of procedural textures (a portable PRNG, value noise and
// anti-aliased shapes painted on an RGBA8 canvas). Everything here is deterministic: the same calls
// with the same seeds give the same texels on every platform that has IEEE float and the same libm.
#pragma once

#include <cstdint>
#include <string_view>
#include <vector>

#include "common/splitmix64.h"

namespace palsim::scenes::procedural {

/// splitmix64 (Steele, Lea, Flood 2014): tiny, fast, passes BigCrush. std::*_distribution is not used
/// anywhere because its output differs between standard libraries.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : gen_(seed) {}

  std::uint64_t next() { return gen_.next(); }
  /// Uniform in [0, 1), 53 bits.
  double uniform() { return gen_.uniform01(); }
  double uniform(double lo, double hi) { return gen_.uniform(lo, hi); }
  /// Uniform in [lo, hi) in log space (lo, hi > 0).
  double logUniform(double lo, double hi);
  /// Uniform integer in [0, n), n >= 1 (and < 2^32).
  int below(int n) { return static_cast<int>(((next() >> 32) * static_cast<std::uint64_t>(n)) >> 32); }
  bool chance(double p) { return uniform() < p; }
  /// A new, independent generator (for a sub-task whose draw count must not shift the others).
  Rng split() { return Rng(next()); }

 private:
  SplitMix64 gen_;  // common/splitmix64.h
};

/// Seed of a named stream: the same (seed, tag) always gives the same value; different tags give
/// unrelated values (FNV-1a of the tag mixed through splitmix64).
std::uint64_t streamSeed(std::uint64_t seed, std::string_view tag);

/// sRGB-encoded colour, components nominally in [0, 1].
struct Color {
  float r = 0, g = 0, b = 0;
};
Color scaled(Color c, float k);
Color mixed(Color a, Color b, float t);
/// Picks a palette entry and varies its brightness by a factor in [lo, hi].
Color pick(Rng& rng, const std::vector<Color>& palette, float lo = 1.f, float hi = 1.f);

/// A sum of value-noise octaves over a width x height texel grid, evaluated one row at a time (no
/// full-size buffer). Each octave: random lattice values in [-1, 1] every cell_x by cell_y texels with a
/// random phase, smoothstep-interpolated, times its amplitude.
class Noise {
 public:
  explicit Noise(int width) : width_(width) {}
  void addOctave(float cell_x, float cell_y, float amplitude, int height, Rng& rng);
  /// Multiplies every octave's amplitude by k.
  void scale(float k);
  /// out[x] = noise at texel (x, y) for x in [0, width). scratch is reused between calls.
  void row(int y, float* out, std::vector<float>& scratch) const;
  int width() const { return width_; }

 private:
  struct Octave {
    int lattice_width;
    float cell_y, phase_y, amplitude;
    std::vector<float> lattice;
    std::vector<int> ix;    // lattice column left of texel x
    std::vector<float> tx;  // smoothstep weight of the right column
  };
  int width_;
  std::vector<Octave> octaves_;
};

/// Fractal sum of octaves from largest_cell down to smallest_cell texels (halving), octave k weighted
/// by gain^k, scaled so that values spread over about [-1, 1]. aspect stretches the cells in x.
Noise fbm(int width, int height, float largest_cell, float smallest_cell, float gain, Rng& rng,
          float aspect = 1.f);

/// An RGBA8 image (sRGB, alpha 255) that shapes are painted on. Shape coordinates are in texels:
/// texel (i, j) covers [i, i + 1) x [j, j + 1), its centre is (i + 0.5, j + 0.5), j = 0 is the top row
/// (glTF v = 0). Edges are anti-aliased over about one texel by their signed distance.
class Canvas {
 public:
  Canvas(int width, int height, double texels_per_metre);

  int width() const { return width_; }
  int height() const { return height_; }
  /// Texels per metre of the surface this canvas covers (square texels).
  double ppm() const { return ppm_; }

  void fill(Color c);
  /// Sets every texel to mix(a, b, 0.5 + 0.5 * noise) (clamped).
  void fillMix(const Noise& noise, Color a, Color b);
  /// Multiplies every texel by 1 + amount * noise.
  void modulate(const Noise& noise, float amount);
  /// Woven/plaid fill: texel (x, y) = (columns[x] + rows[y]) / 2 (sizes width and height).
  void fillCross(const std::vector<Color>& columns, const std::vector<Color>& rows);

  void disc(float cx, float cy, float radius, Color c, float alpha = 1.f);
  void ring(float cx, float cy, float radius, float thickness, Color c, float alpha = 1.f);
  /// Rectangle of half extents (hx, hy) rotated by angle (radians) about its centre.
  void box(float cx, float cy, float hx, float hy, float angle, Color c, float alpha = 1.f);
  /// Axis-aligned rectangle [x0, x1) x [y0, y1) (exact box-filtered coverage).
  void rect(float x0, float y0, float x1, float y1, Color c, float alpha = 1.f);
  /// Segment with round caps (a stroke of width 2 * radius).
  void capsule(float x0, float y0, float x1, float y1, float radius, Color c, float alpha = 1.f);

  /// The texels, RGBA8 rows top to bottom (moves them out; the canvas is empty afterwards).
  std::vector<std::uint8_t> release() { return std::move(rgba_); }

 private:
  // Paints the rows that [y0, y1) (texel coordinates) touches; span(py, &xa, &xb) bounds the texels
  // row py touches (false: none), coverage(px, py) is in [0, 1].
  template <class Span, class Coverage>
  void paint(float y0, float y1, Color c, float alpha, Span span, Coverage coverage);

  int width_, height_;
  double ppm_;
  std::vector<std::uint8_t> rgba_;
};

/// What scatter() paints: many random shapes with sizes log-distributed between min and max (metres)
/// such that every octave of size covers the same share of the area, larger ones first.
struct ScatterStyle {
  double min_size_m = 0.02, max_size_m = 0.3;
  double coverage = 1.0;  ///< summed shape area / region area
  std::vector<Color> palette;
  float brightness_lo = 0.6f, brightness_hi = 1.15f;
  float alpha_lo = 0.85f, alpha_hi = 1.f;
  // Relative weights of the shape kinds.
  float rect = 4, rotated_rect = 2, disc = 2, ring = 1, line = 2, blob = 1, glyph = 1.5f;
  /// Region in texels (default: the whole canvas).
  float x0 = 0, y0 = 0, x1 = -1, y1 = -1;
};
void scatter(Canvas& canvas, Rng& rng, const ScatterStyle& style);

/// One letter-like glyph: 2-5 strokes between nodes of a 3 x 5 grid, height h texels, top-left (x, y).
void glyph(Canvas& canvas, Rng& rng, float x, float y, float h, Color c);
/// Lines of glyph "words" filling [x0, x1) x [y0, y1) with glyphs of height h.
void textBlock(Canvas& canvas, Rng& rng, float x0, float y0, float x1, float y1, float h, Color c);
/// A random binary code (like a fiducial tag): cells x cells random bits inside a one-cell black border
/// on a one-cell white margin, square of side `size` texels at top-left (x, y).
void binaryCode(Canvas& canvas, Rng& rng, float x, float y, float size, int cells);
/// A mosaic of cells of size `cell` texels, each a random palette colour, filling the rectangle.
void mosaic(Canvas& canvas, Rng& rng, float x0, float y0, float x1, float y1, float cell,
            const std::vector<Color>& palette, float gap = 0.f, Color gap_color = {});

}  // namespace palsim::scenes::procedural
