#include "scenes/procedural_texture.h"

#include <algorithm>
#include <cmath>

namespace palsim::scenes::procedural {

namespace {

constexpr float kPi = 3.14159265358979f;

inline float clamp01(float x) { return x < 0.f ? 0.f : (x > 1.f ? 1.f : x); }

// Overlap of the texel [p - 0.5, p + 0.5) with [a, b): the exact box-filtered coverage in one axis.
inline float overlap(float p, float a, float b) {
  return clamp01(std::min(p + 0.5f, b) - std::max(p - 0.5f, a));
}

}  // namespace

double Rng::logUniform(double lo, double hi) { return lo * std::exp(uniform() * std::log(hi / lo)); }

std::uint64_t streamSeed(std::uint64_t seed, std::string_view tag) {
  std::uint64_t h = 0xCBF29CE484222325ull;  // FNV-1a
  for (const char ch : tag) {
    h ^= static_cast<unsigned char>(ch);
    h *= 0x100000001B3ull;
  }
  Rng rng(seed ^ (h * kSplitMix64Gamma));
  rng.next();
  return rng.next();
}

Color scaled(Color c, float k) { return {c.r * k, c.g * k, c.b * k}; }

Color mixed(Color a, Color b, float t) {
  return {a.r + t * (b.r - a.r), a.g + t * (b.g - a.g), a.b + t * (b.b - a.b)};
}

Color pick(Rng& rng, const std::vector<Color>& palette, float lo, float hi) {
  const Color c = palette[static_cast<size_t>(rng.below(static_cast<int>(palette.size())))];
  return scaled(c, static_cast<float>(rng.uniform(lo, hi)));
}

namespace {

// The set of x with lo < a * x + b < hi, intersected into [*x0, *x1].
void clipLinear(float a, float b, float lo, float hi, float* x0, float* x1) {
  if (std::abs(a) < 1e-9f) {
    if (!(lo < b && b < hi)) *x1 = -1e30f;  // empty
    return;
  }
  float u = (lo - b) / a, v = (hi - b) / a;
  if (u > v) std::swap(u, v);
  *x0 = std::max(*x0, u);
  *x1 = std::min(*x1, v);
}

// Half-width of the chord of a circle of radius r at distance d from its centre (false: none).
bool chord(float r, float d, float* half) {
  const float h2 = r * r - d * d;
  if (h2 <= 0.f) return false;
  *half = std::sqrt(h2);
  return true;
}

// Row span [xa, xb] of the disc of radius r around (cx, cy) at row py; false if the row misses it.
auto circleSpan(float cx, float cy, float r) {
  return [=](float py, float* xa, float* xb) {
    float h;
    if (!chord(r, py - cy, &h)) return false;
    *xa = cx - h, *xb = cx + h;
    return true;
  };
}

inline std::uint8_t toByte(float v) { return static_cast<std::uint8_t>(std::clamp(v, 0.f, 255.f) + 0.5f); }

}  // namespace

void Noise::addOctave(float cell_x, float cell_y, float amplitude, int height, Rng& rng) {
  Octave o;
  o.lattice_width = static_cast<int>(std::ceil(static_cast<float>(width_) / cell_x)) + 3;
  const int lattice_height = static_cast<int>(std::ceil(static_cast<float>(height) / cell_y)) + 3;
  o.lattice.resize(static_cast<size_t>(o.lattice_width) * lattice_height);
  for (float& v : o.lattice) v = static_cast<float>(rng.uniform(-1.0, 1.0));
  const float phase_x = static_cast<float>(rng.uniform());
  o.phase_y = static_cast<float>(rng.uniform());
  o.cell_y = cell_y;
  o.amplitude = amplitude;
  o.ix.resize(static_cast<size_t>(width_));
  o.tx.resize(static_cast<size_t>(width_));
  for (int x = 0; x < width_; ++x) {
    const float f = (static_cast<float>(x) + 0.5f) / cell_x + phase_x;
    const int i = std::min(static_cast<int>(f), o.lattice_width - 2);
    const float t = f - static_cast<float>(i);
    o.ix[static_cast<size_t>(x)] = i;
    o.tx[static_cast<size_t>(x)] = t * t * (3.f - 2.f * t);
  }
  octaves_.push_back(std::move(o));
}

void Noise::scale(float k) {
  for (Octave& o : octaves_) o.amplitude *= k;
}

void Noise::row(int y, float* out, std::vector<float>& scratch) const {
  std::fill(out, out + width_, 0.f);
  for (const Octave& o : octaves_) {
    const float f = (static_cast<float>(y) + 0.5f) / o.cell_y + o.phase_y;
    const int lattice_height = static_cast<int>(o.lattice.size()) / o.lattice_width;
    const int j = std::min(static_cast<int>(f), lattice_height - 2);
    const float s = f - static_cast<float>(j), t = s * s * (3.f - 2.f * s);
    const float* r0 = &o.lattice[static_cast<size_t>(j) * o.lattice_width];
    const float* r1 = r0 + o.lattice_width;
    scratch.resize(static_cast<size_t>(o.lattice_width));
    float* line = scratch.data();
    for (int k = 0; k < o.lattice_width; ++k) line[k] = o.amplitude * (r0[k] + t * (r1[k] - r0[k]));
    const int* ix = o.ix.data();
    const float* tx = o.tx.data();
    for (int x = 0; x < width_; ++x) {
      const float va = line[ix[x]], vb = line[ix[x] + 1];
      out[x] += va + tx[x] * (vb - va);
    }
  }
}

Noise fbm(int width, int height, float largest_cell, float smallest_cell, float gain, Rng& rng,
          float aspect) {
  Noise noise(width);
  smallest_cell = std::max(smallest_cell, 1.5f);
  float amplitude = 1.f, total = 0.f;
  for (float cell = largest_cell; cell >= smallest_cell; cell *= 0.5f) {
    noise.addOctave(cell * aspect, cell, amplitude, height, rng);
    total += amplitude;
    amplitude *= gain;
  }
  if (total > 0.f) noise.scale(1.6f / total);  // value-noise sums rarely reach their bound: stretch a little
  return noise;
}

Canvas::Canvas(int width, int height, double texels_per_metre)
    : width_(width),
      height_(height),
      ppm_(texels_per_metre),
      rgba_(static_cast<size_t>(width) * height * 4) {}

void Canvas::fill(Color c) {
  const std::uint8_t px[4] = {toByte(255.f * c.r), toByte(255.f * c.g), toByte(255.f * c.b), 255};
  for (size_t i = 0; i < rgba_.size(); i += 4) std::copy(px, px + 4, &rgba_[i]);
}

void Canvas::fillMix(const Noise& noise, Color a, Color b) {
  std::vector<float> row(static_cast<size_t>(width_)), scratch;
  for (int y = 0; y < height_; ++y) {
    noise.row(y, row.data(), scratch);
    std::uint8_t* p = &rgba_[static_cast<size_t>(y) * width_ * 4];
    for (int x = 0; x < width_; ++x, p += 4) {
      const float t = clamp01(0.5f + 0.5f * row[static_cast<size_t>(x)]);
      p[0] = toByte(255.f * (a.r + t * (b.r - a.r)));
      p[1] = toByte(255.f * (a.g + t * (b.g - a.g)));
      p[2] = toByte(255.f * (a.b + t * (b.b - a.b)));
      p[3] = 255;
    }
  }
}

void Canvas::modulate(const Noise& noise, float amount) {
  std::vector<float> row(static_cast<size_t>(width_)), scratch;
  for (int y = 0; y < height_; ++y) {
    noise.row(y, row.data(), scratch);
    std::uint8_t* p = &rgba_[static_cast<size_t>(y) * width_ * 4];
    for (int x = 0; x < width_; ++x, p += 4) {
      const float k = 1.f + amount * row[static_cast<size_t>(x)];
      p[0] = toByte(k * p[0]);
      p[1] = toByte(k * p[1]);
      p[2] = toByte(k * p[2]);
    }
  }
}

void Canvas::fillCross(const std::vector<Color>& columns, const std::vector<Color>& rows) {
  for (int y = 0; y < height_; ++y) {
    const Color rc = rows[static_cast<size_t>(y)];
    std::uint8_t* p = &rgba_[static_cast<size_t>(y) * width_ * 4];
    for (int x = 0; x < width_; ++x, p += 4) {
      const Color cc = columns[static_cast<size_t>(x)];
      p[0] = toByte(127.5f * (cc.r + rc.r));
      p[1] = toByte(127.5f * (cc.g + rc.g));
      p[2] = toByte(127.5f * (cc.b + rc.b));
      p[3] = 255;
    }
  }
}

template <class Span, class Coverage>
void Canvas::paint(float y0, float y1, Color c, float alpha, Span span, Coverage coverage) {
  const float tr = 255.f * clamp01(c.r), tg = 255.f * clamp01(c.g), tb = 255.f * clamp01(c.b);
  const int iy0 = std::max(0, static_cast<int>(std::floor(y0 - 0.5f)));
  const int iy1 = std::min(height_ - 1, static_cast<int>(std::ceil(y1 - 0.5f)));
  for (int y = iy0; y <= iy1; ++y) {
    const float py = static_cast<float>(y) + 0.5f;
    float xa = -1e30f, xb = 1e30f;
    if (!span(py, &xa, &xb) || !(xa < xb)) continue;
    const int ix0 = std::max(0, static_cast<int>(std::floor(std::max(xa, -1.f) - 0.5f)));
    const int ix1 = std::min(
        width_ - 1, static_cast<int>(std::ceil(std::min(xb, static_cast<float>(width_) + 1.f) - 0.5f)));
    std::uint8_t* p = &rgba_[(static_cast<size_t>(y) * width_ + static_cast<size_t>(std::max(ix0, 0))) * 4];
    for (int x = ix0; x <= ix1; ++x, p += 4) {
      const float a = alpha * coverage(static_cast<float>(x) + 0.5f, py);
      if (a <= 0.f) continue;
      p[0] = static_cast<std::uint8_t>(p[0] + a * (tr - p[0]) + 0.5f);
      p[1] = static_cast<std::uint8_t>(p[1] + a * (tg - p[1]) + 0.5f);
      p[2] = static_cast<std::uint8_t>(p[2] + a * (tb - p[2]) + 0.5f);
    }
  }
}

void Canvas::disc(float cx, float cy, float radius, Color c, float alpha) {
  const float outer = radius + 0.5f, inner = std::max(0.f, radius - 0.5f), inner2 = inner * inner;
  paint(
      cy - outer, cy + outer, c, alpha,
      circleSpan(cx, cy, outer),
      [=](float px, float py) {
        const float dx = px - cx, dy = py - cy, d2 = dx * dx + dy * dy;
        return d2 <= inner2 ? 1.f : clamp01(outer - std::sqrt(d2));
      });
}

void Canvas::ring(float cx, float cy, float radius, float thickness, Color c, float alpha) {
  const float half = 0.5f * thickness, outer = radius + half + 0.5f;
  paint(
      cy - outer, cy + outer, c, alpha,
      circleSpan(cx, cy, outer),
      [=](float px, float py) {
        const float dx = px - cx, dy = py - cy;
        return clamp01(half + 0.5f - std::abs(std::sqrt(dx * dx + dy * dy) - radius));
      });
}

void Canvas::box(float cx, float cy, float hx, float hy, float angle, Color c, float alpha) {
  const float ca = std::cos(angle), sa = std::sin(angle);
  const float ox = hx + 0.5f, oy = hy + 0.5f;  // support: |lx| < ox, |ly| < oy
  const float ey = std::abs(sa) * ox + std::abs(ca) * oy;
  paint(
      cy - ey, cy + ey, c, alpha,
      [=](float py, float* xa, float* xb) {
        const float dy = py - cy;
        float x0 = -1e30f, x1 = 1e30f;
        clipLinear(ca, sa * dy, -ox, ox, &x0, &x1);   // lx = ca dx + sa dy
        clipLinear(-sa, ca * dy, -oy, oy, &x0, &x1);  // ly = -sa dx + ca dy
        *xa = cx + x0, *xb = cx + x1;
        return x0 < x1;
      },
      [=](float px, float py) {
        const float dx = px - cx, dy = py - cy;
        const float lx = ca * dx + sa * dy, ly = -sa * dx + ca * dy;
        return clamp01(0.5f - std::max(std::abs(lx) - hx, std::abs(ly) - hy));
      });
}

void Canvas::rect(float x0, float y0, float x1, float y1, Color c, float alpha) {
  paint(
      y0 - 0.5f, y1 + 0.5f, c, alpha,
      [=](float, float* xa, float* xb) {
        *xa = x0 - 0.5f, *xb = x1 + 0.5f;
        return true;
      },
      [=](float px, float py) { return overlap(px, x0, x1) * overlap(py, y0, y1); });
}

void Canvas::capsule(float x0, float y0, float x1, float y1, float radius, Color c, float alpha) {
  const float ux = x1 - x0, uy = y1 - y0, len2 = std::max(1e-12f, ux * ux + uy * uy), len = std::sqrt(len2);
  const float inv_len2 = 1.f / len2, outer = radius + 0.5f;
  paint(
      std::min(y0, y1) - outer, std::max(y0, y1) + outer, c, alpha,
      [=](float py, float* xa, float* xb) {
        // The support is convex: the union of the slab part and the two end discs is one interval.
        float lo = 1e30f, hi = -1e30f, h;
        if (chord(outer, py - y0, &h)) lo = std::min(lo, x0 - h), hi = std::max(hi, x0 + h);
        if (chord(outer, py - y1, &h)) lo = std::min(lo, x1 - h), hi = std::max(hi, x1 + h);
        float s0 = -1e30f, s1 = 1e30f;                                             // in x - x0
        clipLinear(-uy / len, ux * (py - y0) / len, -outer, outer, &s0, &s1);      // distance to the line
        clipLinear(ux * inv_len2, uy * (py - y0) * inv_len2, 0.f, 1.f, &s0, &s1);  // projection in [0, 1]
        if (s0 < s1) lo = std::min(lo, x0 + s0), hi = std::max(hi, x0 + s1);
        *xa = lo, *xb = hi;
        return lo < hi;
      },
      [=](float px, float py) {
        const float dx = px - x0, dy = py - y0;
        const float t = clamp01((dx * ux + dy * uy) * inv_len2);
        const float ex = dx - t * ux, ey = dy - t * uy;
        return clamp01(outer - std::sqrt(ex * ex + ey * ey));
      });
}

void glyph(Canvas& canvas, Rng& rng, float x, float y, float h, Color c) {
  const float w = 0.6f * h, radius = std::max(0.6f, 0.08f * h);
  const int strokes = 2 + rng.below(4);
  static constexpr int kDirs[8][2] = {{1, 0}, {0, 1}, {1, 1}, {1, -1}, {-1, 0}, {0, -1}, {-1, -1}, {-1, 1}};
  for (int s = 0; s < strokes; ++s) {
    const int c0 = rng.below(3), r0 = rng.below(5);
    const int* d = kDirs[rng.below(8)];
    const int steps = 1 + rng.below(d[1] == 0 ? 2 : 4);
    const int c1 = std::clamp(c0 + d[0] * steps, 0, 2), r1 = std::clamp(r0 + d[1] * steps, 0, 4);
    if (c1 == c0 && r1 == r0) continue;
    canvas.capsule(x + static_cast<float>(c0) * 0.5f * w, y + static_cast<float>(r0) * 0.25f * h,
                   x + static_cast<float>(c1) * 0.5f * w, y + static_cast<float>(r1) * 0.25f * h, radius, c);
  }
}

void textBlock(Canvas& canvas, Rng& rng, float x0, float y0, float x1, float y1, float h, Color c) {
  const float advance = 0.85f * h;
  for (float y = y0; y + h <= y1; y += 1.6f * h) {
    if (rng.chance(0.12)) continue;  // paragraph break
    float x = x0 + (rng.chance(0.2) ? 2.f * advance : 0.f);
    while (true) {
      const int letters = 2 + rng.below(7);
      if (x + static_cast<float>(letters) * advance > x1) break;
      for (int i = 0; i < letters; ++i, x += advance) glyph(canvas, rng, x, y, h, c);
      x += 0.7f * h;
    }
  }
}

void binaryCode(Canvas& canvas, Rng& rng, float x, float y, float size, int cells) {
  const float cell = size / static_cast<float>(cells + 4);
  canvas.rect(x, y, x + size, y + size, {0.95f, 0.95f, 0.93f});
  canvas.rect(x + cell, y + cell, x + size - cell, y + size - cell, {0.04f, 0.04f, 0.05f});
  for (int j = 0; j < cells; ++j) {
    for (int i = 0; i < cells; ++i) {
      if (rng.chance(0.5)) continue;
      const float cx = x + static_cast<float>(i + 2) * cell, cy = y + static_cast<float>(j + 2) * cell;
      canvas.rect(cx, cy, cx + cell, cy + cell, {0.95f, 0.95f, 0.93f});
    }
  }
}

void mosaic(Canvas& canvas, Rng& rng, float x0, float y0, float x1, float y1, float cell,
            const std::vector<Color>& palette, float gap, Color gap_color) {
  if (gap > 0.f) canvas.rect(x0, y0, x1, y1, gap_color);
  for (float y = y0; y < y1; y += cell) {
    for (float x = x0; x < x1; x += cell) {
      canvas.rect(x + 0.5f * gap, y + 0.5f * gap, std::min(x + cell, x1) - 0.5f * gap,
                  std::min(y + cell, y1) - 0.5f * gap, pick(rng, palette, 0.55f, 1.1f));
    }
  }
}

void scatter(Canvas& canvas, Rng& rng, const ScatterStyle& style) {
  const float rx0 = style.x0, ry0 = style.y0;
  const float rx1 = style.x1 < 0 ? static_cast<float>(canvas.width()) : style.x1;
  const float ry1 = style.y1 < 0 ? static_cast<float>(canvas.height()) : style.y1;
  const double area = static_cast<double>(rx1 - rx0) * (ry1 - ry0);
  const double smin = std::max(style.min_size_m * canvas.ppm(), 3.0);
  const double smax = style.max_size_m * canvas.ppm();
  if (smax < smin || area <= 0.0 || style.palette.empty()) return;
  const int bins = std::max(1, static_cast<int>(std::ceil(std::log2(smax / smin))));
  const float weights[7] = {style.rect, style.rotated_rect, style.disc, style.ring,
                            style.line, style.blob,         style.glyph};
  float weight_sum = 0.f;
  for (const float w : weights) weight_sum += w;

  for (int bin = bins - 1; bin >= 0; --bin) {  // large shapes first, small ones on top
    const double lo = smin * std::exp2(bin), hi = std::min(smax, 2.0 * lo);
    const double mid = std::sqrt(lo * hi);
    const double count_f = style.coverage / bins * area / (0.5 * mid * mid);
    const long count = static_cast<long>(count_f) + (rng.uniform() < count_f - std::floor(count_f) ? 1 : 0);
    for (long n = 0; n < count; ++n) {
      const float s = static_cast<float>(rng.logUniform(lo, hi));
      const float cx = static_cast<float>(rng.uniform(rx0, rx1)),
                  cy = static_cast<float>(rng.uniform(ry0, ry1));
      const Color c = pick(rng, style.palette, style.brightness_lo, style.brightness_hi);
      const float alpha = static_cast<float>(rng.uniform(style.alpha_lo, style.alpha_hi));
      float k = static_cast<float>(rng.uniform()) * weight_sum;
      int kind = 0;
      while (kind < 6 && k >= weights[kind]) k -= weights[kind++];
      switch (kind) {
        case 0:
        case 1: {
          const float hx = 0.5f * s, hy = 0.5f * s * static_cast<float>(rng.uniform(0.15, 1.0));
          const bool swap = rng.chance(0.5);
          const float angle = kind == 1 ? static_cast<float>(rng.uniform(0.0, kPi)) : 0.f;
          if (kind == 0) {
            const float ax = swap ? hy : hx, ay = swap ? hx : hy;
            canvas.rect(cx - ax, cy - ay, cx + ax, cy + ay, c, alpha);
          } else {
            canvas.box(cx, cy, hx, hy, angle, c, alpha);
          }
          break;
        }
        case 2:
          canvas.disc(cx, cy, 0.5f * s, c, alpha);
          break;
        case 3:
          canvas.ring(cx, cy, 0.4f * s, std::max(1.2f, s * static_cast<float>(rng.uniform(0.08, 0.2))), c,
                      alpha);
          break;
        case 4: {
          const float angle = static_cast<float>(rng.uniform(0.0, kPi));
          const float dx = 0.5f * s * std::cos(angle), dy = 0.5f * s * std::sin(angle);
          canvas.capsule(cx - dx, cy - dy, cx + dx, cy + dy,
                         std::max(0.7f, s * static_cast<float>(rng.uniform(0.03, 0.08))), c, alpha);
          break;
        }
        case 5: {
          const int parts = 3 + rng.below(3);
          for (int p = 0; p < parts; ++p) {
            canvas.disc(cx + static_cast<float>(rng.uniform(-0.3, 0.3)) * s,
                        cy + static_cast<float>(rng.uniform(-0.3, 0.3)) * s,
                        s * static_cast<float>(rng.uniform(0.15, 0.3)), c, alpha);
          }
          break;
        }
        default:
          glyph(canvas, rng, cx - 0.3f * s, cy - 0.5f * s, s, c);
          break;
      }
    }
  }
}

}  // namespace palsim::scenes::procedural
