// The palvio_room textures: one recipe per material, each from its own seed stream. Every recipe
// layers, largest first: a base (paint, tiles, planks, panels, plaid) modulated by multi-octave value
// noise, structure of the material (grout, bricks, seams, rivets), many random shapes over several
// octaves of size (rectangles, discs, rings, strokes, blobs, glyphs) and text/codes, and finally a
// fine scatter at 1-3 cm so that there is texture at every viewing distance between 1 and 5 m.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <exception>
#include <mutex>
#include <thread>

#include "scenes/palvio_room_internal.h"
#include "scenes/procedural_texture.h"

namespace palsim::scenes::room {

using procedural::Canvas;
using procedural::Color;
using procedural::Rng;
using procedural::ScatterStyle;

const char* materialName(int id) {
  static constexpr const char* kNames[kMaterialCount] = {"floor",      "ceiling",    "wall_west", "wall_east",
                                                         "wall_south", "wall_north", "wood",      "fabric",
                                                         "metal",      "concrete",   "posters",   "lamp"};
  return kNames[id];
}

TextureExtent textureExtent(int material) {
  switch (material) {
    case kFloor:
    case kCeiling:
      return {2 * kHalfX, 2 * kHalfY};
    case kWallWest:
    case kWallEast:
      return {2 * kHalfY, kHeight};
    case kWallSouth:
    case kWallNorth:
      return {2 * kHalfX, kHeight};
    case kPosters:
      return {kPosterGrid * 1.0, kPosterGrid * 1.0};  // nominally 1 m per design
    case kLamp:
      return {0.6, 1.2};
    default:
      return {kAtlasMetres, kAtlasMetres};
  }
}

void textureSize(int material, const RoomOptions& options, int* width, int* height) {
  const double n = options.texture_size;
  // Texels per metre: the 10 m walls/floor edge gets the full size; atlases half of it over 3 m; the
  // poster atlas half of it over its 4 x 4 designs; a lamp panel an eighth over its 1.2 m.
  double ppm = n / (2 * kHalfY);
  if (material >= kWood && material <= kConcrete) ppm = 0.5 * n / kAtlasMetres;
  if (material == kPosters) ppm = 0.5 * n / kPosterGrid;
  if (material == kLamp) ppm = 0.125 * n / 1.2;
  const TextureExtent e = textureExtent(material);
  auto round8 = [](double v) { return std::max(8, static_cast<int>(std::lround(v / 8.0)) * 8); };
  *width = round8(e.width_m * ppm);
  *height = round8(e.height_m * ppm);
}

namespace {

constexpr float kPi = 3.14159265358979f;

const std::vector<Color> kMural = {{0.85f, 0.15f, 0.12f}, {0.95f, 0.55f, 0.1f},  {0.95f, 0.85f, 0.15f},
                                   {0.2f, 0.65f, 0.25f},  {0.1f, 0.55f, 0.6f},   {0.15f, 0.3f, 0.75f},
                                   {0.5f, 0.2f, 0.6f},    {0.05f, 0.05f, 0.06f}, {0.95f, 0.95f, 0.93f},
                                   {0.45f, 0.28f, 0.15f}};
const std::vector<Color> kGreys = {{0.05f, 0.05f, 0.05f},
                                   {0.25f, 0.25f, 0.26f},
                                   {0.5f, 0.5f, 0.5f},
                                   {0.75f, 0.75f, 0.74f},
                                   {0.95f, 0.95f, 0.94f}};
const std::vector<Color> kDarkLight = {{0.06f, 0.06f, 0.07f}, {0.93f, 0.93f, 0.9f}};
constexpr Color kInk{0.06f, 0.06f, 0.08f};
constexpr Color kPaper{0.93f, 0.92f, 0.86f};

// The fine scatter every texture gets last: 1-3 cm dark and light marks.
void fineDetail(Canvas& c, Rng& rng, double coverage, float alpha_lo = 0.35f) {
  ScatterStyle s;
  s.min_size_m = 0.01;
  s.max_size_m = 0.035;
  s.coverage = coverage;
  s.palette = kDarkLight;
  s.brightness_lo = 0.8f;
  s.alpha_lo = alpha_lo;
  s.alpha_hi = 0.85f;
  s.ring = 0.5f;
  s.blob = 0.5f;
  procedural::scatter(c, rng, s);
}

// A few paper notes with text, sizes in metres, inside the texel rectangle [x0, x1) x [y0, y1).
void notes(Canvas& c, Rng& rng, int count, double min_m, double max_m, float x0, float y0, float x1,
           float y1) {
  const float ppm = static_cast<float>(c.ppm());
  for (int i = 0; i < count; ++i) {
    const float w = static_cast<float>(rng.uniform(min_m, max_m)) * ppm;
    const float h = w * static_cast<float>(rng.uniform(0.5, 1.4));
    if (w >= x1 - x0 || h >= y1 - y0) continue;
    const float x = static_cast<float>(rng.uniform(x0, x1 - w)),
                y = static_cast<float>(rng.uniform(y0, y1 - h));
    const Color paper = rng.chance(0.7) ? kPaper : procedural::pick(rng, kMural, 0.8f, 1.f);
    c.rect(x, y, x + w, y + h, paper);
    const float glyph_h = std::max(3.f, static_cast<float>(rng.uniform(0.012, 0.04)) * ppm);
    const float margin = std::max(1.f, 0.08f * w);
    procedural::textBlock(c, rng, x + margin, y + margin, x + w - margin, y + h - margin, glyph_h,
                          rng.chance(0.8) ? kInk : Color{0.7f, 0.1f, 0.1f});
  }
}

void floorTexture(Canvas& c, Rng& rng) {
  const float ppm = static_cast<float>(c.ppm()), w = static_cast<float>(c.width()),
              h = static_cast<float>(c.height());
  // Terrazzo tiles, 0.6 m, with grout and per-tile tone.
  c.fill({0.2f, 0.19f, 0.18f});
  const std::vector<Color> tiles = {
      {0.62f, 0.6f, 0.56f}, {0.5f, 0.5f, 0.52f}, {0.7f, 0.66f, 0.6f}, {0.45f, 0.42f, 0.4f}};
  const float tile = 0.6f * ppm, grout = std::max(1.f, 0.006f * ppm);
  for (float y = 0; y < h; y += tile) {
    for (float x = 0; x < w; x += tile) {
      c.rect(x + grout, y + grout, x + tile, y + tile, procedural::pick(rng, tiles, 0.8f, 1.15f));
    }
  }
  c.modulate(procedural::fbm(c.width(), c.height(), 1.5f * ppm, 2.f, 0.6f, rng), 0.22f);
  // Chips.
  ScatterStyle chips;
  chips.min_size_m = 0.01;
  chips.max_size_m = 0.05;
  chips.coverage = 0.45;
  chips.palette = {{0.9f, 0.88f, 0.84f}, {0.12f, 0.12f, 0.13f}, {0.6f, 0.35f, 0.25f},
                   {0.4f, 0.47f, 0.42f}, {0.75f, 0.62f, 0.4f},  {0.35f, 0.4f, 0.5f}};
  chips.brightness_lo = 0.8f;
  chips.brightness_hi = 1.05f;
  chips.rect = 1;
  chips.rotated_rect = 3;
  chips.disc = 2;
  chips.ring = 0;
  chips.line = 0.5f;
  chips.blob = 2;
  chips.glyph = 0;
  procedural::scatter(c, rng, chips);
  // Patterned tiles: about one in six is a mosaic, a code or a target.
  for (float y = 0; y < h; y += tile) {
    for (float x = 0; x < w; x += tile) {
      if (!rng.chance(0.16)) continue;
      const float x1 = std::min(x + tile, w), y1 = std::min(y + tile, h);
      switch (rng.below(3)) {
        case 0:
          procedural::mosaic(c, rng, x + grout, y + grout, x1, y1,
                             tile / static_cast<float>(4 + rng.below(6)), kMural, grout,
                             {0.15f, 0.15f, 0.15f});
          break;
        case 1:
          procedural::binaryCode(c, rng, x + grout, y + grout, tile - grout, 4 + rng.below(4));
          break;
        default:
          for (int k = 5; k >= 1; --k) {
            c.disc(x + 0.5f * tile, y + 0.5f * tile, 0.09f * tile * static_cast<float>(k),
                   k % 2 ? kInk : procedural::pick(rng, kMural));
          }
      }
    }
  }
  // Mats: mosaic carpets in the free centre.
  for (int i = 0; i < 3; ++i) {
    const float mw = static_cast<float>(rng.uniform(1.2, 2.2)) * ppm,
                mh = static_cast<float>(rng.uniform(0.9, 1.6)) * ppm;
    const float x = static_cast<float>(rng.uniform(0.15 * w, 0.85 * w - mw));
    const float y = static_cast<float>(rng.uniform(0.1 * h, 0.9 * h - mh));
    const float border = 0.08f * ppm;
    c.rect(x, y, x + mw, y + mh, procedural::pick(rng, kMural, 0.3f, 0.5f));
    procedural::mosaic(c, rng, x + border, y + border, x + mw - border, y + mh - border,
                       static_cast<float>(rng.uniform(0.04, 0.09)) * ppm, kMural, 0.f);
  }
  // Tape: lines and crosses.
  const std::vector<Color> tape = {
      {0.95f, 0.8f, 0.1f}, {0.95f, 0.95f, 0.93f}, {0.85f, 0.15f, 0.12f}, {0.15f, 0.35f, 0.75f}};
  for (int i = 0; i < 40; ++i) {
    const Color col = procedural::pick(rng, tape);
    const float x = static_cast<float>(rng.uniform(0, w)), y = static_cast<float>(rng.uniform(0, h));
    const float len = static_cast<float>(rng.uniform(0.2, 2.0)) * ppm, half = std::max(1.f, 0.025f * ppm);
    const float angle = rng.chance(0.7) ? 0.5f * kPi * static_cast<float>(rng.below(2))
                                        : static_cast<float>(rng.uniform(0.0, kPi));
    c.box(x, y, 0.5f * len, half, angle, col);
    if (rng.chance(0.4)) c.box(x, y, 0.5f * len, half, angle + 0.5f * kPi, col);  // a cross
  }
  // Marks, scuffs and stickers.
  ScatterStyle marks;
  marks.min_size_m = 0.04;
  marks.max_size_m = 0.35;
  marks.coverage = 0.2;
  marks.palette = kMural;
  marks.alpha_lo = 0.55f;
  procedural::scatter(c, rng, marks);
  notes(c, rng, 30, 0.08, 0.3, 0, 0, w, h);
  fineDetail(c, rng, 0.1);
}

void ceilingTexture(Canvas& c, Rng& rng) {
  const float ppm = static_cast<float>(c.ppm()), w = static_cast<float>(c.width()),
              h = static_cast<float>(c.height());
  c.fill({0.86f, 0.86f, 0.84f});
  c.modulate(procedural::fbm(c.width(), c.height(), 2.f * ppm, 2.f, 0.55f, rng), 0.08f);
  // Fissured acoustic tiles: dense short dark strokes and pits.
  ScatterStyle fissures;
  fissures.min_size_m = 0.012;
  fissures.max_size_m = 0.06;
  fissures.coverage = 0.45;
  fissures.palette = {{0.3f, 0.3f, 0.31f}, {0.45f, 0.44f, 0.43f}, {0.6f, 0.6f, 0.58f}};
  fissures.rect = 0.5f;
  fissures.rotated_rect = 1;
  fissures.disc = 1.5f;
  fissures.ring = 0.3f;
  fissures.line = 4;
  fissures.blob = 0.5f;
  fissures.glyph = 1;
  procedural::scatter(c, rng, fissures);
  // Stains.
  ScatterStyle stains;
  stains.min_size_m = 0.08;
  stains.max_size_m = 0.5;
  stains.coverage = 0.25;
  stains.palette = {{0.55f, 0.45f, 0.3f}, {0.4f, 0.4f, 0.42f}, {0.2f, 0.2f, 0.22f}};
  stains.alpha_lo = 0.3f;
  stains.alpha_hi = 0.6f;
  stains.blob = 4;
  stains.disc = 2;
  stains.glyph = 0;
  procedural::scatter(c, rng, stains);
  // Fixtures in some tiles: vents, speakers, sprinklers, detectors, signs.
  const float tile = 0.6f * ppm;
  for (float y = 0; y < h; y += tile) {
    for (float x = 0; x < w; x += tile) {
      const float cx = x + 0.5f * tile, cy = y + 0.5f * tile;
      const double r = rng.uniform();
      if (r < 0.05) {  // vent: concentric squares
        const int rings = 4 + rng.below(6);
        for (int k = rings; k >= 1; --k) {
          const float e = 0.44f * tile * static_cast<float>(k) / static_cast<float>(rings);
          c.rect(cx - e, cy - e, cx + e, cy + e, k % 2 ? Color{0.2f, 0.2f, 0.21f} : Color{0.9f, 0.9f, 0.88f});
        }
      } else if (r < 0.1) {  // speaker
        c.disc(cx, cy, 0.3f * tile, {0.93f, 0.93f, 0.92f});
        for (int k = 1; k <= 4; ++k)
          c.ring(cx, cy, 0.065f * tile * static_cast<float>(k), 0.02f * tile, kInk);
      } else if (r < 0.25) {  // sprinkler / detector
        const float px = x + static_cast<float>(rng.uniform(0.2, 0.8)) * tile;
        const float py = y + static_cast<float>(rng.uniform(0.2, 0.8)) * tile;
        c.disc(px, py, 0.04f * ppm, {0.95f, 0.95f, 0.95f});
        c.ring(px, py, 0.04f * ppm, std::max(1.f, 0.006f * ppm), kInk);
        c.disc(px, py, std::max(1.f, 0.012f * ppm), {0.75f, 0.15f, 0.1f});
      } else if (r < 0.28) {  // sign
        c.rect(x + 0.1f * tile, y + 0.35f * tile, x + 0.9f * tile, y + 0.65f * tile, {0.1f, 0.55f, 0.25f});
        procedural::textBlock(c, rng, x + 0.14f * tile, y + 0.4f * tile, x + 0.86f * tile, y + 0.62f * tile,
                              0.16f * tile, {0.95f, 0.95f, 0.95f});
      }
    }
  }
  // Grid: T-bars with a dark shadow line.
  const float bar = std::max(1.f, 0.024f * ppm), shadow = std::max(1.f, 0.005f * ppm);
  for (float y = 0; y < h; y += tile) {
    c.rect(0, y - bar - shadow, w, y + bar + shadow, {0.25f, 0.25f, 0.26f});
    c.rect(0, y - bar, w, y + bar, {0.7f, 0.7f, 0.68f});
  }
  for (float x = 0; x < w; x += tile) {
    c.rect(x - bar - shadow, 0, x + bar + shadow, h, {0.25f, 0.25f, 0.26f});
    c.rect(x - bar, 0, x + bar, h, {0.7f, 0.7f, 0.68f});
  }
  ScatterStyle marks;
  marks.min_size_m = 0.03;
  marks.max_size_m = 0.25;
  marks.coverage = 0.3;
  marks.palette = kGreys;
  marks.alpha_lo = 0.6f;
  procedural::scatter(c, rng, marks);
  notes(c, rng, 12, 0.1, 0.3, 0, 0, w, h);
  fineDetail(c, rng, 0.08);
}

void wallTexture(Canvas& c, Rng& rng, Color paint) {
  const float ppm = static_cast<float>(c.ppm()), w = static_cast<float>(c.width()),
              h = static_cast<float>(c.height());
  auto row = [&](double z) { return static_cast<float>((kHeight - z) * ppm); };  // v = 0 at the ceiling
  c.fill(paint);
  c.modulate(procedural::fbm(c.width(), c.height(), 1.5f * ppm, 2.f, 0.6f, rng), 0.14f);
  // Murals and marks above the rail.
  ScatterStyle mural;
  mural.min_size_m = 0.03;
  mural.max_size_m = 0.6;
  mural.coverage = 0.6;
  mural.palette = kMural;
  mural.y0 = row(2.9);
  mural.y1 = row(1.06);
  procedural::scatter(c, rng, mural);
  notes(c, rng, 14, 0.2, 0.7, 0, row(2.85), w, row(1.1));
  for (int i = 0; i < 6; ++i) {
    const float s = static_cast<float>(rng.uniform(0.15, 0.35)) * ppm;
    const float x = static_cast<float>(rng.uniform(0, w - s)),
                y = static_cast<float>(rng.uniform(row(2.8), row(1.1) - s));
    procedural::binaryCode(c, rng, x, y, s, 4 + rng.below(4));
  }
  // Wainscot of bricks with random colours below the rail.
  const std::vector<Color> bricks = {{0.62f, 0.25f, 0.18f}, {0.75f, 0.55f, 0.35f}, {0.45f, 0.4f, 0.38f},
                                     {0.85f, 0.8f, 0.7f},   {0.3f, 0.22f, 0.2f},   {0.55f, 0.6f, 0.65f}};
  const float brick_w = 0.2f * ppm, brick_h = 0.1f * ppm, mortar = std::max(1.f, 0.008f * ppm);
  c.rect(0, row(1.0), w, row(0.12), {0.78f, 0.76f, 0.72f});
  int course = 0;
  for (float y = row(1.0); y < row(0.12); y += brick_h, ++course) {
    const float y1 = std::min(y + brick_h, row(0.12));
    for (float x = (course % 2 ? -0.5f : 0.f) * brick_w; x < w; x += brick_w) {
      c.rect(std::max(0.f, x) + mortar, y + mortar, x + brick_w, y1,
             procedural::pick(rng, bricks, 0.6f, 1.2f));
    }
  }
  ScatterStyle scuffs;
  scuffs.min_size_m = 0.02;
  scuffs.max_size_m = 0.15;
  scuffs.coverage = 0.2;
  scuffs.palette = kMural;
  scuffs.alpha_lo = 0.6f;
  scuffs.y0 = row(1.0);
  scuffs.y1 = row(0.12);
  procedural::scatter(c, rng, scuffs);
  // Rail, skirting and cornice.
  c.rect(0, row(1.06), w, row(1.0), {0.5f, 0.33f, 0.18f});
  c.rect(0, row(1.06), w, row(1.06) + mortar, kInk);
  c.rect(0, row(0.12), w, h, {0.22f, 0.15f, 0.1f});
  c.rect(0, 0, w, row(2.9), {0.9f, 0.9f, 0.88f});
  c.rect(0, row(2.9) - mortar, w, row(2.9), kInk);
  ScatterStyle grain;
  grain.min_size_m = 0.03;
  grain.max_size_m = 0.12;
  grain.coverage = 0.5;
  grain.palette = {{0.4f, 0.28f, 0.18f}, {0.1f, 0.07f, 0.05f}, {0.6f, 0.5f, 0.4f}};
  grain.y0 = row(0.12);
  grain.y1 = h;
  procedural::scatter(c, rng, grain);
  // Sockets and switches.
  for (float x = static_cast<float>(rng.uniform(0.3, 1.5)) * ppm; x < w - 0.1f * ppm;
       x += static_cast<float>(rng.uniform(1.0, 2.5)) * ppm) {
    const bool socket = rng.chance(0.6);
    const float cy = row(socket ? 0.3 : 1.2), e = 0.045f * ppm;
    c.rect(x - e, cy - e, x + e, cy + e, {0.96f, 0.96f, 0.94f});
    c.rect(x - e, cy - e, x + e, cy - e + mortar, {0.5f, 0.5f, 0.5f});
    if (socket) {
      c.disc(x - 0.4f * e, cy, 0.12f * e, kInk);
      c.disc(x + 0.4f * e, cy, 0.12f * e, kInk);
    } else {
      c.rect(x - 0.3f * e, cy - 0.5f * e, x + 0.3f * e, cy + 0.5f * e, {0.75f, 0.75f, 0.73f});
    }
  }
  fineDetail(c, rng, 0.1);
}

void woodTexture(Canvas& c, Rng& rng) {
  const float ppm = static_cast<float>(c.ppm()), w = static_cast<float>(c.width()),
              h = static_cast<float>(c.height());
  c.fillMix(procedural::fbm(c.width(), c.height(), 0.4f * ppm, 2.f, 0.6f, rng, 6.f), {0.72f, 0.52f, 0.32f},
            {0.42f, 0.26f, 0.14f});
  procedural::Noise grain(c.width());  // long thin cells: the grain runs along u
  grain.addOctave(0.8f * ppm, std::max(1.5f, 0.004f * ppm), 1.f, c.height(), rng);
  grain.addOctave(0.3f * ppm, std::max(1.5f, 0.01f * ppm), 0.6f, c.height(), rng);
  c.modulate(grain, 0.18f);
  // Planks with seams and per-plank tone.
  for (float y = 0; y < h;) {
    const float ph = static_cast<float>(rng.uniform(0.08, 0.3)) * ppm;
    c.rect(0, y, w, y + ph,
           procedural::pick(rng, {{0.6f, 0.4f, 0.22f}, {0.3f, 0.18f, 0.1f}, {0.8f, 0.65f, 0.45f}}), 0.35f);
    c.rect(0, y, w, y + std::max(1.f, 0.003f * ppm), {0.15f, 0.09f, 0.05f});
    y += ph;
  }
  for (int i = 0; i < static_cast<int>(w * h / (ppm * ppm) * 6); ++i) {  // knots
    const float x = static_cast<float>(rng.uniform(0, w)), y = static_cast<float>(rng.uniform(0, h));
    const float r = static_cast<float>(rng.uniform(0.006, 0.03)) * ppm;
    c.box(x, y, 1.8f * r, r, 0.f, {0.25f, 0.14f, 0.07f}, 0.8f);
    c.disc(x, y, 0.5f * r, {0.12f, 0.07f, 0.04f});
  }
  ScatterStyle labels;
  labels.min_size_m = 0.02;
  labels.max_size_m = 0.25;
  labels.coverage = 0.25;
  labels.palette = kMural;
  labels.rect = 5;
  labels.glyph = 2;
  procedural::scatter(c, rng, labels);
  notes(c, rng, 40, 0.06, 0.25, 0, 0, w, h);
  fineDetail(c, rng, 0.1);
}

void fabricTexture(Canvas& c, Rng& rng) {
  const float ppm = static_cast<float>(c.ppm()), w = static_cast<float>(c.width()),
              h = static_cast<float>(c.height());
  const std::vector<Color> threads = {{0.55f, 0.12f, 0.12f}, {0.12f, 0.2f, 0.45f}, {0.15f, 0.35f, 0.2f},
                                      {0.85f, 0.8f, 0.65f},  {0.08f, 0.08f, 0.1f}, {0.7f, 0.55f, 0.15f}};
  auto stripes = [&](int n) {
    std::vector<Color> out(static_cast<size_t>(n));
    for (int i = 0; i < n;) {
      const int width = std::max(1, static_cast<int>(rng.uniform(0.008, 0.08) * ppm));
      const Color col = procedural::pick(rng, threads, 0.7f, 1.1f);
      for (int k = 0; k < width && i < n; ++k) out[static_cast<size_t>(i++)] = col;
    }
    return out;
  };
  c.fillCross(stripes(c.width()), stripes(c.height()));
  c.modulate(procedural::fbm(c.width(), c.height(), 0.8f * ppm, 2.f, 0.6f, rng), 0.15f);
  ScatterStyle prints;
  prints.min_size_m = 0.02;
  prints.max_size_m = 0.4;
  prints.coverage = 0.25;
  prints.palette = kMural;
  prints.alpha_lo = 0.7f;
  prints.disc = 3;
  prints.blob = 3;
  prints.ring = 2;
  procedural::scatter(c, rng, prints);
  notes(c, rng, 15, 0.05, 0.15, 0, 0, w, h);
  fineDetail(c, rng, 0.08);
}

void metalTexture(Canvas& c, Rng& rng) {
  const float ppm = static_cast<float>(c.ppm()), w = static_cast<float>(c.width()),
              h = static_cast<float>(c.height());
  const std::vector<Color> paints = {{0.35f, 0.45f, 0.55f}, {0.4f, 0.5f, 0.4f},  {0.6f, 0.6f, 0.6f},
                                     {0.15f, 0.2f, 0.35f},  {0.7f, 0.2f, 0.15f}, {0.85f, 0.85f, 0.82f}};
  const float seam = std::max(1.f, 0.004f * ppm);
  c.fill(kInk);
  // Panels: rows of random heights, each split into random widths, rivets along the edges.
  for (float y = 0; y < h;) {
    const float ph = static_cast<float>(rng.uniform(0.15, 0.8)) * ppm;
    for (float x = 0; x < w;) {
      const float pw = static_cast<float>(rng.uniform(0.2, 1.0)) * ppm;
      c.rect(x + seam, y + seam, x + pw, y + ph, procedural::pick(rng, paints, 0.75f, 1.1f));
      const float step = static_cast<float>(rng.uniform(0.03, 0.06)) * ppm, r = std::max(0.8f, 0.004f * ppm);
      for (float rx = x + step; rx < x + pw - 0.5f * step; rx += step) {
        c.disc(rx, y + 3 * r, r, {0.15f, 0.15f, 0.16f});
        c.disc(rx, y + ph - 3 * r, r, {0.15f, 0.15f, 0.16f});
      }
      x += pw;
    }
    y += ph;
  }
  c.modulate(procedural::fbm(c.width(), c.height(), 0.6f * ppm, 2.f, 0.6f, rng), 0.12f);
  for (int i = 0; i < 8; ++i) {  // hazard patches
    const float pw = static_cast<float>(rng.uniform(0.2, 0.6)) * ppm,
                ph = static_cast<float>(rng.uniform(0.05, 0.2)) * ppm;
    const float x = static_cast<float>(rng.uniform(0, w - pw)),
                y = static_cast<float>(rng.uniform(0, h - ph));
    procedural::mosaic(c, rng, x, y, x + pw, y + ph, ph * 0.5f, {{0.95f, 0.8f, 0.1f}, kInk});
  }
  ScatterStyle labels;
  labels.min_size_m = 0.02;
  labels.max_size_m = 0.2;
  labels.coverage = 0.2;
  labels.palette = kMural;
  labels.rect = 5;
  procedural::scatter(c, rng, labels);
  ScatterStyle scratches;
  scratches.min_size_m = 0.02;
  scratches.max_size_m = 0.15;
  scratches.coverage = 0.12;
  scratches.palette = {{0.9f, 0.9f, 0.9f}, {0.1f, 0.1f, 0.1f}};
  scratches.alpha_lo = 0.4f;
  scratches.alpha_hi = 0.8f;
  scratches.rect = scratches.rotated_rect = scratches.disc = scratches.ring = scratches.blob =
      scratches.glyph = 0;
  procedural::scatter(c, rng, scratches);
  for (int i = 0; i < 20; ++i) {
    const float s = static_cast<float>(rng.uniform(0.06, 0.2)) * ppm;
    procedural::binaryCode(c, rng, static_cast<float>(rng.uniform(0, w - s)),
                           static_cast<float>(rng.uniform(0, h - s)), s, 4 + rng.below(3));
  }
  notes(c, rng, 30, 0.05, 0.2, 0, 0, w, h);
  fineDetail(c, rng, 0.08);
}

void concreteTexture(Canvas& c, Rng& rng) {
  const float ppm = static_cast<float>(c.ppm()), w = static_cast<float>(c.width()),
              h = static_cast<float>(c.height());
  c.fillMix(procedural::fbm(c.width(), c.height(), 1.f * ppm, 2.f, 0.65f, rng), {0.38f, 0.38f, 0.37f},
            {0.75f, 0.74f, 0.71f});
  const float line = std::max(1.f, 0.004f * ppm);
  for (float y = 0.3f * ppm; y < h; y += 0.6f * ppm) c.rect(0, y, w, y + line, {0.25f, 0.25f, 0.25f});
  for (float x = 0.4f * ppm; x < w; x += 1.2f * ppm) c.rect(x, 0, x + line, h, {0.25f, 0.25f, 0.25f});
  for (float y = 0.15f * ppm; y < h; y += 0.3f * ppm) {
    for (float x = 0.1f * ppm; x < w; x += 0.3f * ppm) {
      c.disc(x, y, 0.012f * ppm, {0.2f, 0.2f, 0.2f});
      c.ring(x, y, 0.02f * ppm, std::max(1.f, 0.004f * ppm), {0.55f, 0.55f, 0.53f});
    }
  }
  ScatterStyle pores;
  pores.min_size_m = 0.006;
  pores.max_size_m = 0.02;
  pores.coverage = 0.15;
  pores.palette = {{0.2f, 0.2f, 0.2f}, {0.3f, 0.3f, 0.29f}};
  pores.rect = pores.rotated_rect = pores.ring = pores.line = pores.glyph = 0;
  procedural::scatter(c, rng, pores);
  ScatterStyle graffiti;
  graffiti.min_size_m = 0.05;
  graffiti.max_size_m = 0.5;
  graffiti.coverage = 0.3;
  graffiti.palette = kMural;
  graffiti.alpha_lo = 0.7f;
  graffiti.line = 4;
  graffiti.blob = 2;
  procedural::scatter(c, rng, graffiti);
  notes(c, rng, 25, 0.1, 0.35, 0, 0, w, h);
  fineDetail(c, rng, 0.1);
}

// One poster design in the texel rectangle [x0, x1) x [y0, y1).
void posterDesign(Canvas& c, Rng& rng, int design, float x0, float y0, float x1, float y1) {
  const float w = x1 - x0, h = y1 - y0, s = std::min(w, h);
  c.rect(x0, y0, x1, y1, kPaper);
  const float m = 0.05f * s;  // white margin
  x0 += m, y0 += m, x1 -= m, y1 -= m;
  switch (design) {
    case 0: {  // Mondrian: random splits, black bars
      c.rect(x0, y0, x1, y1, kInk);
      struct R {
        float a, b, c, d;
      };
      std::vector<R> cells = {{x0, y0, x1, y1}};
      for (int i = 0; i < 14; ++i) {
        const size_t k = static_cast<size_t>(rng.below(static_cast<int>(cells.size())));
        R r = cells[k];
        const bool vertical = (r.c - r.a) > (r.d - r.b) ? rng.chance(0.8) : rng.chance(0.2);
        const float t = static_cast<float>(rng.uniform(0.25, 0.75));
        if (vertical) {
          const float x = r.a + t * (r.c - r.a);
          cells[k] = {r.a, r.b, x, r.d};
          cells.push_back({x, r.b, r.c, r.d});
        } else {
          const float y = r.b + t * (r.d - r.b);
          cells[k] = {r.a, r.b, r.c, y};
          cells.push_back({r.a, y, r.c, r.d});
        }
      }
      const float bar = std::max(1.f, 0.02f * s);
      for (const R& r : cells) {
        c.rect(r.a + bar, r.b + bar, r.c - bar, r.d - bar,
               rng.chance(0.4) ? kPaper : procedural::pick(rng, kMural, 0.9f, 1.f));
      }
      break;
    }
    case 1: {  // codes and text
      const float code = 0.55f * s;
      procedural::binaryCode(c, rng, x0 + 0.5f * (w - 2 * m - code), y0, code, 5 + rng.below(4));
      procedural::textBlock(c, rng, x0, y0 + code + 0.05f * s, x1, y1, std::max(3.f, 0.04f * s), kInk);
      break;
    }
    case 2: {  // target with rays
      const float cx = 0.5f * (x0 + x1), cy = 0.5f * (y0 + y1), r = 0.45f * std::min(x1 - x0, y1 - y0);
      const Color a = procedural::pick(rng, kMural), b = procedural::pick(rng, kMural);
      for (int k = 10; k >= 1; --k) c.disc(cx, cy, r * static_cast<float>(k) / 10.f, k % 2 ? a : b);
      for (int k = 0; k < 12; ++k) {
        const float t = static_cast<float>(k) * kPi / 6.f + static_cast<float>(rng.uniform(0, 0.2));
        c.capsule(cx, cy, cx + r * std::cos(t), cy + r * std::sin(t), std::max(0.7f, 0.012f * s), kInk);
      }
      break;
    }
    case 3: {  // text poster with header and pictures
      const Color head = procedural::pick(rng, kMural, 0.8f, 1.f);
      c.rect(x0, y0, x1, y0 + 0.18f * (y1 - y0), head);
      procedural::textBlock(c, rng, x0 + 0.03f * s, y0 + 0.03f * s, x1, y0 + 0.16f * (y1 - y0), 0.1f * s,
                            kPaper);
      const float py = y0 + 0.22f * (y1 - y0);
      c.rect(x0, py, x0 + 0.45f * (x1 - x0), py + 0.35f * (y1 - y0),
             procedural::pick(rng, kMural, 0.4f, 0.7f));
      ScatterStyle pic;
      pic.min_size_m = 0.01;
      pic.max_size_m = 0.12;
      pic.coverage = 1.5;
      pic.palette = kMural;
      const float pad = 0.06f * static_cast<float>(c.ppm());  // half the largest shape: stay inside
      pic.x0 = x0 + pad;
      pic.y0 = py + pad;
      pic.x1 = x0 + 0.45f * (x1 - x0) - pad;
      pic.y1 = py + 0.35f * (y1 - y0) - pad;
      if (pic.x1 > pic.x0 && pic.y1 > pic.y0) procedural::scatter(c, rng, pic);
      procedural::textBlock(c, rng, x0 + 0.5f * (x1 - x0), py, x1, y1, std::max(3.f, 0.035f * s), kInk);
      procedural::textBlock(c, rng, x0, py + 0.4f * (y1 - y0), x0 + 0.45f * (x1 - x0), y1,
                            std::max(3.f, 0.035f * s), kInk);
      break;
    }
    case 4: {  // checkerboard of random colours
      const int n = 6 + rng.below(5);
      const float cw = (x1 - x0) / static_cast<float>(n), ch = (y1 - y0) / static_cast<float>(n);
      for (int j = 0; j < n; ++j) {
        for (int i = 0; i < n; ++i) {
          const float cx = x0 + static_cast<float>(i) * cw, cy = y0 + static_cast<float>(j) * ch;
          c.rect(cx, cy, cx + cw, cy + ch, (i + j) % 2 ? kInk : procedural::pick(rng, kMural, 0.9f, 1.f));
        }
      }
      break;
    }
    case 5: {  // shape art over a colour cloud
      const Color a = procedural::pick(rng, kMural), b = procedural::pick(rng, kMural);
      c.rect(x0, y0, x1, y1, mixed(a, b, 0.5f));
      ScatterStyle art;
      art.min_size_m = 0.01;
      art.max_size_m = 0.3;
      art.coverage = 2.0;
      art.palette = kMural;
      art.x0 = x0;
      art.y0 = y0;
      art.x1 = x1;
      art.y1 = y1;
      // Keep shapes inside the design: scatter() centres shapes inside the region, so shrink it.
      const float pad = 0.15f * static_cast<float>(c.ppm());
      art.x0 += pad, art.y0 += pad, art.x1 -= pad, art.y1 -= pad;
      if (art.x1 > art.x0 && art.y1 > art.y0) procedural::scatter(c, rng, art);
      break;
    }
    default:  // mosaic
      procedural::mosaic(c, rng, x0, y0, x1, y1,
                         std::max(2.f, static_cast<float>(rng.uniform(0.03, 0.07)) * s), kMural,
                         std::max(1.f, 0.005f * s), kInk);
      break;
  }
}

void postersTexture(Canvas& c, Rng& rng) {
  const float cw = static_cast<float>(c.width()) / kPosterGrid,
              ch = static_cast<float>(c.height()) / kPosterGrid;
  c.fill(kPaper);
  constexpr int kDesigns = 7;
  for (int j = 0; j < kPosterGrid; ++j) {
    for (int i = 0; i < kPosterGrid; ++i) {
      const int design = (j * kPosterGrid + i + rng.below(kDesigns)) % kDesigns;
      const float x = static_cast<float>(i) * cw, y = static_cast<float>(j) * ch;
      posterDesign(c, rng, design, x, y, x + cw, y + ch);
    }
  }
  fineDetail(c, rng, 0.05, 0.3f);
}

void lampTexture(Canvas& c, Rng& rng) {
  const float ppm = static_cast<float>(c.ppm()), w = static_cast<float>(c.width()),
              h = static_cast<float>(c.height());
  c.fill({0.55f, 0.55f, 0.56f});
  const float frame = std::max(1.f, 0.03f * ppm), bar = std::max(1.f, 0.008f * ppm);
  c.rect(frame, frame, w - frame, h - frame, {0.98f, 0.97f, 0.93f});
  const int cells_x = 3, cells_y = 6;
  for (int i = 1; i < cells_x; ++i) {
    const float x = w * static_cast<float>(i) / cells_x;
    c.rect(x - bar, frame, x + bar, h - frame, {0.6f, 0.6f, 0.62f});
  }
  for (int j = 1; j < cells_y; ++j) {
    const float y = h * static_cast<float>(j) / cells_y;
    c.rect(frame, y - bar, w - frame, y + bar, {0.6f, 0.6f, 0.62f});
  }
  (void)rng;
}

TextureImage makeTexture(int material, const RoomOptions& options) {
  TextureImage out;
  out.name = materialName(material);
  textureSize(material, options, &out.width, &out.height);
  const TextureExtent e = textureExtent(material);
  Canvas canvas(out.width, out.height, out.width / e.width_m);
  Rng rng(procedural::streamSeed(options.seed, std::string("texture/") + out.name));
  switch (material) {
    case kFloor:
      floorTexture(canvas, rng);
      break;
    case kCeiling:
      ceilingTexture(canvas, rng);
      break;
    case kWallWest:
      wallTexture(canvas, rng, {0.72f, 0.78f, 0.84f});
      break;
    case kWallEast:
      wallTexture(canvas, rng, {0.86f, 0.82f, 0.7f});
      break;
    case kWallSouth:
      wallTexture(canvas, rng, {0.74f, 0.82f, 0.72f});
      break;
    case kWallNorth:
      wallTexture(canvas, rng, {0.8f, 0.76f, 0.82f});
      break;
    case kWood:
      woodTexture(canvas, rng);
      break;
    case kFabric:
      fabricTexture(canvas, rng);
      break;
    case kMetal:
      metalTexture(canvas, rng);
      break;
    case kConcrete:
      concreteTexture(canvas, rng);
      break;
    case kPosters:
      postersTexture(canvas, rng);
      break;
    default:
      lampTexture(canvas, rng);
      break;
  }
  out.rgba = canvas.release();
  return out;
}

}  // namespace

void parallelFor(int count, const std::function<void(int)>& job) {
  std::atomic<int> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto work = [&] {
    for (int k; (k = next.fetch_add(1)) < count;) {
      try {
        job(k);
      } catch (...) {
        const std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
      }
    }
  };
  const int workers =
      std::min(count, std::clamp(static_cast<int>(std::thread::hardware_concurrency()), 1, 16)) - 1;
  std::vector<std::thread> pool;
  for (int i = 0; i < workers; ++i) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

std::vector<TextureImage> buildTextures(const RoomOptions& options) {
  std::vector<TextureImage> out(kMaterialCount);
  // Largest first; every texture has its own seed stream, so the schedule does not change a texel.
  std::vector<int> order(kMaterialCount);
  for (int i = 0; i < kMaterialCount; ++i) order[static_cast<size_t>(i)] = i;
  auto texels = [&](int m) {
    int w = 0, h = 0;
    textureSize(m, options, &w, &h);
    return static_cast<long>(w) * h;
  };
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return texels(a) > texels(b); });
  parallelFor(kMaterialCount, [&](int k) {
    const int m = order[static_cast<size_t>(k)];
    out[static_cast<size_t>(m)] = makeTexture(m, options);
  });
  return out;
}

}  // namespace palsim::scenes::room
