// The palvio_room geometry, designed in the world frame (z up): the shell (floor, ceiling, four walls)
// tessellated into grids, furniture along the walls, posters, ceiling beams, lamps and pipes.
// Front faces are counter-clockwise around their normal, which points into the room for the shell and
// out of every solid for the furniture.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "scenes/palvio_room_internal.h"
#include "scenes/procedural_texture.h"

namespace palsim::scenes::room {

Primitive& Object::primitive(int material) {
  for (Primitive& p : primitives) {
    if (p.material == material) return p;
  }
  primitives.push_back(Primitive{});
  primitives.back().material = material;
  return primitives.back();
}

namespace {

using Eigen::Matrix3d;
using Eigen::Vector2d;
using Eigen::Vector3d;
using procedural::Rng;

constexpr double kPi = 3.14159265358979323846;

/// Texture coordinates over a parametric patch: uv(a, b) = origin + a * du + b * dv, a, b in [0, 1].
struct UvMap {
  Vector2d origin, du, dv;
};

/// A footprint on the floor, to keep furniture from overlapping.
struct Footprint {
  double x0, y0, x1, y1;
  bool overlaps(const Footprint& o, double margin = 0.0) const {
    return x0 < o.x1 + margin && o.x0 < x1 + margin && y0 < o.y1 + margin && o.y0 < y1 + margin;
  }
};

int steps(double length, double cell) {
  return std::max(1, static_cast<int>(std::ceil(length / cell - 1e-9)));
}

void pushVertex(Primitive& p, const Vector3d& x, const Vector3d& n, const Vector2d& uv) {
  p.positions.insert(p.positions.end(),
                     {static_cast<float>(x.x()), static_cast<float>(x.y()), static_cast<float>(x.z())});
  p.normals.insert(p.normals.end(),
                   {static_cast<float>(n.x()), static_cast<float>(n.y()), static_cast<float>(n.z())});
  p.uvs.insert(p.uvs.end(), {static_cast<float>(uv.x()), static_cast<float>(uv.y())});
}

// A planar grid from o spanned by u and v (normal u x v, counter-clockwise front), nu x nv cells.
void grid(Primitive& p, const Vector3d& o, const Vector3d& u, const Vector3d& v, int nu, int nv,
          const UvMap& uv) {
  const Vector3d n = u.cross(v).normalized();
  const std::uint32_t base = p.vertexCount();
  for (int j = 0; j <= nv; ++j) {
    for (int i = 0; i <= nu; ++i) {
      const double a = static_cast<double>(i) / nu, b = static_cast<double>(j) / nv;
      pushVertex(p, o + a * u + b * v, n, uv.origin + a * uv.du + b * uv.dv);
    }
  }
  const auto stride = static_cast<std::uint32_t>(nu + 1);
  for (int j = 0; j < nv; ++j) {
    for (int i = 0; i < nu; ++i) {
      const std::uint32_t v00 = base + static_cast<std::uint32_t>(j) * stride + static_cast<std::uint32_t>(i);
      const std::uint32_t v10 = v00 + 1, v01 = v00 + stride, v11 = v01 + 1;
      p.indices.insert(p.indices.end(), {v00, v10, v11, v00, v11, v01});
    }
  }
}

class Builder {
 public:
  explicit Builder(const RoomOptions& options)
      : detail_(options.detail),
        cell_(0.105 / std::sqrt(options.detail)),
        rng_(procedural::streamSeed(options.seed, "geometry")) {}

  Rng& rng() { return rng_; }
  double detail() const { return detail_; }
  double cell() const { return cell_; }
  std::vector<Object>& objects() { return objects_; }

  /// A random patch of an atlas for a w x h metre face (upright: v decreases along the face's "up").
  UvMap atlasPatch(double w, double h) {
    const double k = std::min(1.0, kAtlasMetres / std::max(w, h));
    const double eu = w * k / kAtlasMetres, ev = h * k / kAtlasMetres;
    const double u0 = rng_.uniform(0.0, 1.0 - eu), v0 = rng_.uniform(0.0, 1.0 - ev);
    return {Vector2d(u0, v0 + ev), Vector2d(eu, 0), Vector2d(0, -ev)};
  }

  /// A face grid with its own atlas patch (or the given uv map).
  void face(Object& obj, int material, const Vector3d& o, const Vector3d& u, const Vector3d& v,
            const UvMap* uv = nullptr) {
    const UvMap patch = uv ? *uv : atlasPatch(u.norm(), v.norm());
    grid(obj.primitive(material), o, u, v, steps(u.norm(), cell_), steps(v.norm(), cell_), patch);
  }

  enum Faces : unsigned { kPX = 1, kNX = 2, kPY = 4, kNY = 8, kPZ = 16, kNZ = 32, kAll = 63 };

  /// Axis-aligned box [lo, hi], outward normals. `front` (optional) maps the face in `front_face`.
  void box(Object& obj, int material, const Vector3d& lo, const Vector3d& hi, unsigned faces = kAll,
           unsigned front_face = 0, const UvMap* front = nullptr) {
    const Vector3d d = hi - lo;
    const Vector3d ex(d.x(), 0, 0), ey(0, d.y(), 0), ez(0, 0, d.z());
    auto uv = [&](unsigned f) { return f == front_face ? front : nullptr; };
    if (faces & kPX) face(obj, material, Vector3d(hi.x(), lo.y(), lo.z()), ey, ez, uv(kPX));
    if (faces & kNX) face(obj, material, Vector3d(lo.x(), hi.y(), lo.z()), -ey, ez, uv(kNX));
    if (faces & kPY) face(obj, material, Vector3d(hi.x(), hi.y(), lo.z()), -ex, ez, uv(kPY));
    if (faces & kNY) face(obj, material, Vector3d(lo.x(), lo.y(), lo.z()), ex, ez, uv(kNY));
    if (faces & kPZ) face(obj, material, Vector3d(lo.x(), lo.y(), hi.z()), ex, ey, uv(kPZ));
    if (faces & kNZ) face(obj, material, Vector3d(lo.x(), hi.y(), lo.z()), ex, -ey, uv(kNZ));
  }

  /// Segments of a round object of radius r: 64 for a 0.2 m pillar at detail 1, fewer when smaller.
  int segments(double r) const {
    const double s = 64.0 * std::sqrt(detail_) * std::clamp(std::sqrt(r / 0.2), 0.35, 1.3);
    return std::max(12, static_cast<int>(std::lround(s / 4.0)) * 4);
  }

  /// Vertical cylinder on base (centre of the bottom), outward smooth normals.
  void cylinder(Object& obj, int material, const Vector3d& base, double r, double height, bool bottom_cap,
                bool top_cap) {
    Primitive& p = obj.primitive(material);
    const int segs = segments(r), rings = steps(height, 2 * cell_);  // straight along z: coarser
    const UvMap side = atlasPatch(2 * kPi * r, height);
    const std::uint32_t first = p.vertexCount();
    for (int j = 0; j <= rings; ++j) {
      for (int i = 0; i <= segs; ++i) {
        const double a = static_cast<double>(i) / segs, b = static_cast<double>(j) / rings;
        const Vector3d n(std::cos(2 * kPi * a), std::sin(2 * kPi * a), 0);
        pushVertex(p, base + r * n + Vector3d(0, 0, b * height), n, side.origin + a * side.du + b * side.dv);
      }
    }
    const auto stride = static_cast<std::uint32_t>(segs + 1);
    for (int j = 0; j < rings; ++j) {
      for (int i = 0; i < segs; ++i) {
        const std::uint32_t v00 =
            first + static_cast<std::uint32_t>(j) * stride + static_cast<std::uint32_t>(i);
        const std::uint32_t v10 = v00 + 1, v01 = v00 + stride, v11 = v01 + 1;
        p.indices.insert(p.indices.end(), {v00, v10, v11, v00, v11, v01});
      }
    }
    for (int cap = 0; cap < 2; ++cap) {
      if (!(cap == 0 ? bottom_cap : top_cap)) continue;
      const double z = cap == 0 ? 0.0 : height;
      const Vector3d n(0, 0, cap == 0 ? -1.0 : 1.0);
      const UvMap uv = atlasPatch(2 * r, 2 * r);
      const Vector2d centre = uv.origin + 0.5 * uv.du + 0.5 * uv.dv;
      const std::uint32_t c = p.vertexCount();
      pushVertex(p, base + Vector3d(0, 0, z), n, centre);
      for (int i = 0; i <= segs; ++i) {
        const double t = 2 * kPi * i / segs;
        pushVertex(p, base + Vector3d(r * std::cos(t), r * std::sin(t), z), n,
                   centre + 0.5 * std::cos(t) * uv.du + 0.5 * std::sin(t) * uv.dv);
      }
      for (int i = 0; i < segs; ++i) {
        const std::uint32_t a = c + 1 + static_cast<std::uint32_t>(i), b = a + 1;
        if (cap == 0) {
          p.indices.insert(p.indices.end(), {c, b, a});
        } else {
          p.indices.insert(p.indices.end(), {c, a, b});
        }
      }
    }
  }

  /// Moves obj by p_world = R * p_local + t and adds it to the scene.
  void place(Object obj, const Matrix3d& R, const Vector3d& t) {
    for (Primitive& p : obj.primitives) {
      for (size_t i = 0; i < p.positions.size(); i += 3) {
        const Vector3d x = R * Vector3d(p.positions[i], p.positions[i + 1], p.positions[i + 2]) + t;
        const Vector3d n = R * Vector3d(p.normals[i], p.normals[i + 1], p.normals[i + 2]);
        for (int k = 0; k < 3; ++k) {
          p.positions[i + static_cast<size_t>(k)] = static_cast<float>(x[k]);
          p.normals[i + static_cast<size_t>(k)] = static_cast<float>(n[k]);
        }
      }
    }
    objects_.push_back(std::move(obj));
  }
  void add(Object obj) { objects_.push_back(std::move(obj)); }

  /// Records a footprint of fixed furniture.
  void reserve(const Footprint& f) { taken_.push_back(f); }
  /// Records f if it keeps `margin` from everything recorded; false if not.
  bool claim(const Footprint& f, double margin) {
    for (const Footprint& o : taken_) {
      if (f.overlaps(o, margin)) return false;
    }
    taken_.push_back(f);
    return true;
  }

 private:
  double detail_, cell_;
  Rng rng_;
  std::vector<Object> objects_;
  std::vector<Footprint> taken_;
};

Matrix3d yaw(double angle) { return Eigen::AngleAxisd(angle, Vector3d::UnitZ()).toRotationMatrix(); }

// --- The shell ------------------------------------------------------------------------------------

void shell(Builder& b) {
  // (origin, u = "right" seen from inside, v = "up"/"north"): u x v points into the room.
  struct Surface {
    int material;
    Vector3d o, u, v;
  };
  const double X = kHalfX, Y = kHalfY, Z = kHeight;
  const Surface surfaces[] = {
      {kFloor, {-X, -Y, 0}, {2 * X, 0, 0}, {0, 2 * Y, 0}},
      {kCeiling, {-X, Y, Z}, {2 * X, 0, 0}, {0, -2 * Y, 0}},
      {kWallWest, {-X, -Y, 0}, {0, 2 * Y, 0}, {0, 0, Z}},
      {kWallEast, {X, Y, 0}, {0, -2 * Y, 0}, {0, 0, Z}},
      {kWallSouth, {X, -Y, 0}, {-2 * X, 0, 0}, {0, 0, Z}},
      {kWallNorth, {-X, Y, 0}, {2 * X, 0, 0}, {0, 0, Z}},
  };
  for (const Surface& s : surfaces) {
    Object obj{materialName(s.material), {}};
    // The texture covers the whole surface once: u along u, v = 0 at the far end of v (the top of a
    // wall, the north edge of the floor); the ceiling's image runs the other way, seen from below.
    const UvMap uv = s.material == kCeiling ? UvMap{Vector2d(0, 0), Vector2d(1, 0), Vector2d(0, 1)}
                                            : UvMap{Vector2d(0, 1), Vector2d(1, 0), Vector2d(0, -1)};
    b.face(obj, s.material, s.o, s.u, s.v, &uv);
    b.add(std::move(obj));
  }
}

// --- Furniture: local frames with x = the front (into the room), y = the piece's left, z up -----------

Object table(Builder& b, const std::string& name, double length, double depth, double height) {
  Object obj{name, {}};
  const double top = 0.04, leg = 0.05, inset = 0.04;
  b.box(obj, kWood, Vector3d(-0.5 * depth, -0.5 * length, height - top),
        Vector3d(0.5 * depth, 0.5 * length, height));
  for (int sx = -1; sx <= 1; sx += 2) {
    for (int sy = -1; sy <= 1; sy += 2) {
      const double cx = sx * (0.5 * depth - inset - 0.5 * leg), cy = sy * (0.5 * length - inset - 0.5 * leg);
      b.box(obj, kMetal, Vector3d(cx - 0.5 * leg, cy - 0.5 * leg, 0),
            Vector3d(cx + 0.5 * leg, cy + 0.5 * leg, height - top),
            Builder::kAll & ~Builder::kNZ & ~Builder::kPZ);
    }
  }
  // An apron under one long edge of the top.
  b.box(obj, kMetal, Vector3d(-0.5 * depth + inset, -0.5 * length + inset + leg, height - top - 0.12),
        Vector3d(-0.5 * depth + inset + 0.02, 0.5 * length - inset - leg, height - top));
  return obj;
}

// A chair facing +x (the sitter looks along +x; the backrest is at -x).
Object chair(Builder& b, const std::string& name) {
  Object obj{name, {}};
  const double s = 0.22, seat = 0.45, leg = 0.035;
  b.box(obj, kFabric, Vector3d(-s, -s, seat - 0.05), Vector3d(s, s, seat));
  for (int sx = -1; sx <= 1; sx += 2) {
    for (int sy = -1; sy <= 1; sy += 2) {
      const double cx = sx * (s - leg), cy = sy * (s - leg);
      const double top = sx < 0 ? 0.92 : seat - 0.05;  // the rear legs carry the backrest
      b.box(obj, kMetal, Vector3d(cx - 0.5 * leg, cy - 0.5 * leg, 0),
            Vector3d(cx + 0.5 * leg, cy + 0.5 * leg, top), Builder::kAll & ~Builder::kNZ);
    }
  }
  b.box(obj, kFabric, Vector3d(-s - 0.005, -s + leg, 0.55), Vector3d(-s + 0.03, s - leg, 0.9));
  return obj;
}

// Shelf unit against a wall behind it (-x local), opening towards +x.
Object shelves(Builder& b, const std::string& name, double width, double depth, double height) {
  Object obj{name, {}};
  const double t = 0.02, hw = 0.5 * width;
  b.box(obj, kWood, Vector3d(0, -hw, 0), Vector3d(0.01, hw, height));        // back
  b.box(obj, kWood, Vector3d(0, -hw, 0), Vector3d(depth, -hw + t, height));  // sides
  b.box(obj, kWood, Vector3d(0, hw - t, 0), Vector3d(depth, hw, height));
  const int levels = 5;
  for (int k = 0; k < levels; ++k) {
    const double z = k == 0 ? 0.06 : 0.06 + (height - 0.08) * k / (levels - 1);
    b.box(obj, kWood, Vector3d(0.01, -hw + t, z - t), Vector3d(depth, hw - t, z));
    if (k == levels - 1) break;
    // Books, binders and boxes: fill part of the shelf.
    const double fill = std::clamp(0.25 + 0.6 * b.detail(), 0.25, 0.92);
    double y = -hw + t + 0.01;
    while (y < hw - t - 0.05) {
      const double wdt = b.rng().uniform(0.025, 0.12);
      if (y + wdt > hw - t - 0.01) break;
      if (b.rng().uniform() < fill) {
        const double hgt = std::min(b.rng().uniform(0.12, 0.32), (height - 0.08) / (levels - 1) - 0.04);
        const double dpt = b.rng().uniform(0.18, depth - 0.03);
        const int mats[] = {kFabric, kMetal, kWood};
        b.box(obj, mats[b.rng().below(3)], Vector3d(0.02, y, z), Vector3d(0.02 + dpt, y + wdt, z + hgt),
              Builder::kAll & ~Builder::kNZ);
        y += wdt + 0.003;
      } else {
        y += wdt;
      }
    }
  }
  return obj;
}

// A closed cabinet against a wall behind it (-x local), doors towards +x, with handles.
Object cabinet(Builder& b, const std::string& name, int material, double width, double depth, double height,
               int doors) {
  Object obj{name, {}};
  b.box(obj, material, Vector3d(0, -0.5 * width, 0.05), Vector3d(depth, 0.5 * width, height),
        Builder::kAll & ~Builder::kNZ);
  b.box(obj, kMetal, Vector3d(0.03, -0.5 * width + 0.03, 0), Vector3d(depth - 0.03, 0.5 * width - 0.03, 0.05),
        Builder::kAll & ~Builder::kNZ & ~Builder::kPZ);  // plinth
  for (int d = 0; d < doors; ++d) {
    const double y = -0.5 * width + (d + 0.5) * width / doors;
    const double z = std::min(height - 0.15, 1.05);
    b.box(obj, kMetal, Vector3d(depth, y + 0.3 * width / doors - 0.01, z - 0.1),
          Vector3d(depth + 0.025, y + 0.3 * width / doors + 0.01, z + 0.1));
    // The joint between two doors: a thin strip standing proud of the front.
    b.box(obj, kMetal, Vector3d(depth, y + 0.5 * width / doors - 0.004, 0.08),
          Vector3d(depth + 0.004, y + 0.5 * width / doors + 0.004, height - 0.03));
  }
  return obj;
}

// A sofa against a wall behind it (-x local), seat towards +x.
Object sofa(Builder& b, const std::string& name, double length, double depth) {
  Object obj{name, {}};
  const double hl = 0.5 * length, arm = 0.18;
  b.box(obj, kFabric, Vector3d(0.01, -hl + arm, 0.1), Vector3d(depth - 0.02, hl - arm, 0.4));  // base
  b.box(obj, kFabric, Vector3d(0.01, -hl + arm, 0.4), Vector3d(0.24, hl - arm, 0.85));         // back
  b.box(obj, kFabric, Vector3d(0.01, -hl, 0.1), Vector3d(depth, -hl + arm, 0.62));             // arms
  b.box(obj, kFabric, Vector3d(0.01, hl - arm, 0.1), Vector3d(depth, hl, 0.62));
  const int cushions = 3;
  const double cw = (length - 2 * arm) / cushions;
  for (int k = 0; k < cushions; ++k) {
    const double y0 = -hl + arm + k * cw;
    b.box(obj, kFabric, Vector3d(0.24, y0 + 0.01, 0.4), Vector3d(depth - 0.01, y0 + cw - 0.01, 0.53));
    b.box(obj, kFabric, Vector3d(0.25, y0 + 0.03, 0.53),
          Vector3d(0.38, y0 + cw - 0.03, 0.8));  // back cushion
  }
  for (int sx = 0; sx <= 1; ++sx) {
    for (int sy = -1; sy <= 1; sy += 2) {
      b.cylinder(obj, kMetal, Vector3d(0.08 + sx * (depth - 0.18), sy * (hl - 0.08), 0), 0.03, 0.1, false,
                 false);
    }
  }
  return obj;
}

// Boxes on the footprint [x0, x1] x [y0, y1] (world), some with a smaller box on top, below max_height.
void crates(Builder& b, const std::string& name, double x0, double y0, double x1, double y1,
            double max_height) {
  Object obj{name, {}};
  Rng& rng = b.rng();
  auto material = [&] { return rng.chance(0.6) ? kWood : (rng.chance(0.5) ? kFabric : kMetal); };
  for (double y = y0; y < y1 - 0.15;) {
    const double dy = std::min(rng.uniform(0.25, 0.55), y1 - y);
    for (double x = x0; x < x1 - 0.15;) {
      const double dx = std::min(rng.uniform(0.25, 0.55), x1 - x);
      const double h = rng.uniform(0.2, 0.5), in = rng.uniform(0.005, 0.02);
      b.box(obj, material(), Vector3d(x + in, y + in, 0), Vector3d(x + dx - in, y + dy - in, h),
            Builder::kAll & ~Builder::kNZ);
      if (rng.chance(0.65)) {  // a smaller box on top
        const double top = std::min(h + rng.uniform(0.15, 0.45), max_height), e = rng.uniform(0.03, 0.08);
        b.box(obj, material(), Vector3d(x + in + e, y + in + e, h),
              Vector3d(x + dx - in - e, y + dy - in - e, top), Builder::kAll & ~Builder::kNZ);
      }
      x += dx;
    }
    y += dy;
  }
  b.add(std::move(obj));
}

// A wall seen from inside the room.
struct Wall {
  Vector3d left;   // bottom-left corner seen from inside
  Vector3d right;  // unit "right" direction seen from inside
  Vector3d in;     // unit normal into the room
  double length;
};

Wall wall(int material) {
  const double X = kHalfX, Y = kHalfY;
  switch (material) {
    case kWallWest:
      return {{-X, -Y, 0}, {0, 1, 0}, {1, 0, 0}, 2 * Y};
    case kWallEast:
      return {{X, Y, 0}, {0, -1, 0}, {-1, 0, 0}, 2 * Y};
    case kWallSouth:
      return {{X, -Y, 0}, {-1, 0, 0}, {0, 1, 0}, 2 * X};
    default:
      return {{-X, Y, 0}, {1, 0, 0}, {0, -1, 0}, 2 * X};
  }
}

// Rotation taking local +x (furniture front) to the wall's inward normal.
Matrix3d facing(const Wall& w) { return yaw(std::atan2(w.in.y(), w.in.x())); }

// World position of a point on a wall: s along "right", distance d into the room, height z.
Vector3d onWall(const Wall& w, double s, double d, double z) {
  return w.left + s * w.right + d * w.in + Vector3d(0, 0, z);
}

// A poster (a thin board) on a wall from s0 to s0 + width along the wall's "right", z0 to z0 + height,
// showing one design (cell) of the poster atlas.
void poster(Builder& b, const std::string& name, const Wall& w, double s0, double width, double z0,
            double height, int cell) {
  Object obj{name, {}};
  const double ci = cell % kPosterGrid, cj = static_cast<double>(cell / kPosterGrid);
  const double c = 1.0 / kPosterGrid, inset = kPosterCellInset;
  // Largest sub-rectangle of the (square) cell with the poster's aspect.
  const double su = width >= height ? c - 2 * inset : (c - 2 * inset) * width / height;
  const double sv = width >= height ? (c - 2 * inset) * height / width : c - 2 * inset;
  const UvMap front{Vector2d((ci + 0.5) * c - 0.5 * su, (cj + 0.5) * c + 0.5 * sv), Vector2d(su, 0),
                    Vector2d(0, -sv)};
  // Local frame: x into the room, y to the right (seen from the room), z up; 8 mm thick, 4 mm off the wall.
  b.box(obj, kPosters, Vector3d(0.004, -0.5 * width, 0), Vector3d(0.012, 0.5 * width, height),
        Builder::kAll & ~Builder::kNX, Builder::kPX, &front);
  b.place(std::move(obj), facing(w), onWall(w, s0 + 0.5 * width, 0, z0));
}

void furniture(Builder& b) {
  Rng& rng = b.rng();
  auto jitter = [&](double a) { return rng.uniform(-a, a); };
  int count = 0;
  auto id = [&](const char* kind) { return std::string(kind) + "_" + std::to_string(count++); };

  // Pillars (full height, close to the long walls) on plinths.
  const Vector2d pillars[] = {
      {3.72, -3.3 + jitter(0.1)}, {3.72, 3.4 + jitter(0.1)}, {-3.72, -2.3 + jitter(0.1)}};
  for (const Vector2d& p : pillars) {
    Object obj{id("pillar"), {}};
    b.cylinder(obj, kConcrete, Vector3d(p.x(), p.y(), 0.1), 0.2, kHeight - 0.1, false, false);
    const double e = 0.25;
    b.box(obj, kConcrete, Vector3d(p.x() - e, p.y() - e, 0), Vector3d(p.x() + e, p.y() + e, 0.1),
          Builder::kAll & ~Builder::kNZ);
    b.reserve({p.x() - e, p.y() - e, p.x() + e, p.y() + e});
    b.add(std::move(obj));
  }

  // East wall: two desks with chairs, monitors and things on them.
  const Wall east = wall(kWallEast);
  for (int k = 0; k < 2; ++k) {
    const double yc = (k == 0 ? -1.6 : 1.4) + jitter(0.15), len = 1.6, dep = 0.8;
    b.place(table(b, id("table"), len, dep, 0.75), Matrix3d::Identity(),
            Vector3d(4.0 - 0.01 - 0.5 * dep, yc, 0));
    b.reserve({4.0 - dep, yc - 0.5 * len, 4.0, yc + 0.5 * len});
    Object monitor{id("monitor"), {}};
    b.box(monitor, kMetal, Vector3d(3.8, yc - 0.1, 0.75), Vector3d(3.9, yc + 0.1, 0.77));       // foot
    b.box(monitor, kMetal, Vector3d(3.84, yc - 0.025, 0.77), Vector3d(3.87, yc + 0.025, 0.9));  // stand
    b.box(monitor, kMetal, Vector3d(3.77, yc - 0.3, 0.86), Vector3d(3.8, yc + 0.3, 1.22));      // screen
    b.box(monitor, kMetal, Vector3d(3.45, yc - 0.22, 0.75), Vector3d(3.6, yc + 0.22, 0.77));    // keyboard
    b.add(std::move(monitor));
    Object things{id("desk_items"), {}};
    const int items = 2 + static_cast<int>(std::lround(3 * b.detail()));
    for (int i = 0; i < items; ++i) {
      // Behind the keyboard (x >= 3.5 even with the half size: may be taller than 0.95 m) and on the top.
      const double y = yc + (i % 2 ? 1 : -1) * rng.uniform(0.35, 0.66), x = rng.uniform(3.63, 3.85);
      const double sx = rng.uniform(0.05, 0.12), sy = rng.uniform(0.05, 0.12), h = rng.uniform(0.03, 0.3);
      b.box(things, rng.chance(0.5) ? kWood : kFabric, Vector3d(x - sx, y - sy, 0.75),
            Vector3d(x + sx, y + sy, 0.75 + h), Builder::kAll & ~Builder::kNZ);
    }
    b.add(std::move(things));
    for (int c = 0; c < (k == 0 ? 2 : 1); ++c) {
      const double cy = yc + (k == 0 ? (c == 0 ? -0.4 : 0.4) : 0.0) + jitter(0.05);
      const double cx = 3.0 + jitter(0.05);
      b.place(chair(b, id("chair")), yaw(jitter(0.3)), Vector3d(cx, cy, 0));
      b.reserve({cx - 0.32, cy - 0.32, cx + 0.32, cy + 0.32});
    }
  }
  crates(b, id("crates"), 3.0, 4.5, 3.97, 4.97, 1.1);
  b.reserve({3.0, 4.5, 3.97, 4.97});

  // West wall: two shelf units, a cabinet with boxes on top.
  const Wall west = wall(kWallWest);
  for (const double yc : {1.6, -0.9}) {
    const double width = 1.4;
    b.place(shelves(b, id("shelves"), width, 0.38, 2.0), Matrix3d::Identity(), Vector3d(-3.99, yc, 0));
    b.reserve({-4.0, yc - 0.5 * width, -3.6, yc + 0.5 * width});
  }
  b.place(cabinet(b, id("cabinet"), kWood, 1.5, 0.45, 1.0, 3), Matrix3d::Identity(),
          Vector3d(-3.99, -3.8, 0));
  b.reserve({-4.0, -4.55, -3.51, -3.05});
  {
    Object top{id("boxes"), {}};
    for (int i = 0; i < 3; ++i) {
      const double y = -4.4 + 0.45 * i + jitter(0.03), h = rng.uniform(0.15, 0.4);
      b.box(top, i == 1 ? kFabric : kWood, Vector3d(-3.95, y, 1.0),
            Vector3d(-3.6 + jitter(0.05), y + 0.38, 1.0 + h), Builder::kAll & ~Builder::kNZ);
    }
    b.add(std::move(top));
  }

  // North wall: a sofa and a sideboard with a plant pot and boxes.
  const Wall north = wall(kWallNorth);
  b.place(sofa(b, id("sofa"), 2.2, 0.88), facing(north), Vector3d(-1.6, 4.99, 0));
  b.reserve({-2.7, 4.1, -0.5, 5.0});
  b.place(cabinet(b, id("sideboard"), kMetal, 2.0, 0.45, 0.9, 4), facing(north), Vector3d(1.4, 4.99, 0));
  b.reserve({0.4, 4.53, 2.4, 5.0});
  {
    Object pot{id("plant"), {}};
    b.cylinder(pot, kConcrete, Vector3d(0.8, 4.76, 0.9), 0.12, 0.28, false, true);
    b.cylinder(pot, kFabric, Vector3d(0.8, 4.76, 1.18), 0.05, 0.35, false, true);
    b.add(std::move(pot));
    Object stuff{id("boxes"), {}};
    for (int i = 0; i < 3; ++i) {
      const double x = 1.3 + 0.35 * i, h = rng.uniform(0.08, 0.35);
      b.box(stuff, i % 2 ? kMetal : kWood, Vector3d(x, 4.6, 0.9), Vector3d(x + 0.28, 4.92, 0.9 + h),
            Builder::kAll & ~Builder::kNZ);
    }
    b.add(std::move(stuff));
  }

  // South wall: the door, lockers, a small desk with a chair, a bin.
  const Wall south = wall(kWallSouth);
  {
    Object door{id("door"), {}};
    const double x0 = 0.8, x1 = 1.7, top = 2.1, post = 0.07, proud = 0.06;
    b.box(door, kWood, Vector3d(x0, -4.998, 0), Vector3d(x1, -4.97, top),
          Builder::kAll & ~Builder::kNZ);  // leaf
    b.box(door, kMetal, Vector3d(x0 - post, -5.0, 0), Vector3d(x0, -5.0 + proud, top + post),
          Builder::kAll & ~Builder::kNZ);
    b.box(door, kMetal, Vector3d(x1, -5.0, 0), Vector3d(x1 + post, -5.0 + proud, top + post),
          Builder::kAll & ~Builder::kNZ);
    b.box(door, kMetal, Vector3d(x0, -5.0, top), Vector3d(x1, -5.0 + proud, top + post));
    b.box(door, kMetal, Vector3d(x1 - 0.12, -4.97, 0.98), Vector3d(x1 - 0.04, -4.93, 1.02));  // handle
    b.box(door, kMetal, Vector3d(x1 - 0.1, -4.97, 0.93), Vector3d(x1 - 0.07, -4.955, 1.08));  // escutcheon
    b.box(door, kMetal, Vector3d(x0 + 0.1, -4.97, 0.0), Vector3d(x1 - 0.1, -4.965, 0.25));    // kick plate
    b.add(std::move(door));
    b.reserve({x0 - post, -5.0, x1 + post, -4.0});  // keep the swing free
  }
  b.place(cabinet(b, id("lockers"), kMetal, 1.2, 0.43, 1.9, 4), facing(south), Vector3d(-2.7, -4.99, 0));
  b.reserve({-3.3, -5.0, -2.1, -4.55});
  b.place(table(b, id("table"), 1.2, 0.6, 0.72), yaw(0.5 * kPi), Vector3d(-0.9, -4.69, 0));
  b.reserve({-1.5, -5.0, -0.3, -4.38});
  b.place(chair(b, id("chair")), yaw(-0.5 * kPi + jitter(0.3)), Vector3d(-0.9 + jitter(0.1), -4.1, 0));
  b.reserve({-1.25, -4.45, -0.55, -3.75});
  {
    Object bin{id("bin"), {}};
    b.cylinder(bin, kMetal, Vector3d(2.4, -4.75, 0), 0.15, 0.42, false, true);
    b.add(std::move(bin));
    b.reserve({2.25, -4.9, 2.55, -4.6});
  }

  // Clutter along the walls: boxes and stools where there is room (more with detail).
  const int clutter = 4 + static_cast<int>(std::lround(8 * b.detail()));
  const Wall walls[] = {east, west, north, south};
  for (int i = 0, tries = 0; i < clutter && tries < 400; ++tries) {
    const Wall& w = walls[rng.below(4)];
    const double s = rng.uniform(0.3, w.length - 0.3), d = rng.uniform(0.02, 0.3);
    const double sx = rng.uniform(0.25, 0.5), sy = rng.uniform(0.25, 0.5), h = rng.uniform(0.2, 0.6);
    const Vector3d c = onWall(w, s, d + 0.5 * sx, 0);
    const bool round = rng.chance(0.3);
    const double ex = round ? 0.18 : (std::abs(w.in.x()) > 0.5 ? 0.5 * sx : 0.5 * sy);
    const double ey = round ? 0.18 : (std::abs(w.in.x()) > 0.5 ? 0.5 * sy : 0.5 * sx);
    if (!b.claim({c.x() - ex, c.y() - ey, c.x() + ex, c.y() + ey}, 0.05)) continue;
    Object obj{id(round ? "stool" : "box"), {}};
    if (round) {
      b.cylinder(obj, kFabric, Vector3d(c.x(), c.y(), 0.38), 0.18, 0.07, true, true);
      b.cylinder(obj, kMetal, Vector3d(c.x(), c.y(), 0), 0.025, 0.38, false, false);
      b.cylinder(obj, kMetal, Vector3d(c.x(), c.y(), 0), 0.15, 0.02, false, true);
    } else {
      const int m = rng.chance(0.5) ? kWood : (rng.chance(0.5) ? kFabric : kMetal);
      b.box(obj, m, Vector3d(c.x() - ex, c.y() - ey, 0), Vector3d(c.x() + ex, c.y() + ey, h),
            Builder::kAll & ~Builder::kNZ);
    }
    b.add(std::move(obj));
    ++i;
  }

  // Posters: walk along each wall, skipping what stands in front of it; every design at most once.
  struct Blocked {
    int wall;
    double s0, s1;
  };
  const Blocked blocked[] = {
      {kWallWest, 5.0 + 1.6 - 0.75, 5.0 + 1.6 + 0.75},
      {kWallWest, 5.0 - 0.9 - 0.75, 5.0 - 0.9 + 0.75},
      {kWallWest, 5.0 - 2.3 - 0.3, 5.0 - 2.3 + 0.3},
      {kWallEast, 5.0 - 3.4 - 0.35, 5.0 - 3.4 + 0.35},
      {kWallEast, 5.0 + 3.3 - 0.35, 5.0 + 3.3 + 0.35},
      {kWallSouth, 4.0 - 1.8, 4.0 - 0.7},
      {kWallSouth, 4.0 + 2.1, 4.0 + 3.3},
  };
  std::vector<int> cells(kPosterGrid * kPosterGrid);
  for (size_t i = 0; i < cells.size(); ++i) cells[i] = static_cast<int>(i);
  for (size_t i = cells.size() - 1; i > 0; --i)
    std::swap(cells[i], cells[static_cast<size_t>(rng.below(static_cast<int>(i) + 1))]);
  size_t next_cell = 0;
  for (const int m : {kWallNorth, kWallEast, kWallSouth, kWallWest}) {
    const Wall w = wall(m);
    for (double s = rng.uniform(0.2, 0.6); next_cell < cells.size();) {
      const double width = rng.uniform(0.5, 1.2), height = rng.uniform(0.5, 1.0);
      if (s + width > w.length - 0.2) break;
      bool free = true;
      for (const Blocked& bl : blocked) {
        if (bl.wall == m && s < bl.s1 + 0.05 && bl.s0 < s + width + 0.05) free = false;
      }
      if (free) {
        const double z0 = rng.uniform(1.2, 2.7 - height);
        poster(b, id("poster"), w, s, width, z0, height, cells[next_cell++]);
        s += width + rng.uniform(0.3, 0.9);
      } else {
        s += 0.25;
      }
    }
  }
}

void ceilingFixtures(Builder& b) {
  int count = 0;
  auto id = [&](const char* kind) { return std::string(kind) + "_" + std::to_string(count++); };
  // Beams across the room.
  for (const double y : {-1.6, 1.6}) {
    Object obj{id("beam"), {}};
    b.box(obj, kConcrete, Vector3d(-3.99, y - 0.15, 2.72), Vector3d(3.99, y + 0.15, 2.995),
          Builder::kAll & ~Builder::kPZ);
    b.add(std::move(obj));
  }
  // Lamp panels: the bottom shows the whole lamp texture, the sides its grey frame.
  const UvMap panel{Vector2d(0, 0), Vector2d(1, 0), Vector2d(0, 1)};
  const UvMap rim{Vector2d(0.002, 0.002), Vector2d(0.01, 0), Vector2d(0, 0.01)};
  for (const double x : {-1.5, 1.5}) {
    for (const double y : {-3.3, 0.0, 3.3}) {
      Object obj{id("lamp"), {}};
      const Vector3d lo(x - 0.3, y - 0.6, 2.95), hi(x + 0.3, y + 0.6, 2.99);
      const Vector3d d = hi - lo, ex(d.x(), 0, 0), ey(0, d.y(), 0), ez(0, 0, d.z());
      b.face(obj, kLamp, Vector3d(lo.x(), hi.y(), lo.z()), ex, -ey, &panel);
      b.face(obj, kLamp, Vector3d(hi.x(), lo.y(), lo.z()), ey, ez, &rim);
      b.face(obj, kLamp, Vector3d(lo.x(), hi.y(), lo.z()), -ey, ez, &rim);
      b.face(obj, kLamp, Vector3d(hi.x(), hi.y(), lo.z()), -ex, ez, &rim);
      b.face(obj, kLamp, Vector3d(lo.x(), lo.y(), lo.z()), ex, ez, &rim);
      b.add(std::move(obj));
    }
  }
  // A pipe along the west wall and a duct along the east wall, under the beams.
  {
    Object pipe{id("pipe"), {}};
    b.cylinder(pipe, kMetal, Vector3d(0, 0, 0), 0.07, 2 * kHalfY - 0.02, false, false);
    // Local z along world +y: rotate -90 deg about x.
    const Matrix3d R = Eigen::AngleAxisd(-0.5 * kPi, Vector3d::UnitX()).toRotationMatrix();
    b.place(std::move(pipe), R, Vector3d(-3.3, -kHalfY + 0.01, 2.62));
    Object brackets{id("pipe_brackets"), {}};
    for (int k = -3; k <= 3; ++k) {
      const double y = 1.4 * k;
      b.box(brackets, kMetal, Vector3d(-3.32, y - 0.02, 2.69), Vector3d(-3.28, y + 0.02, 2.995),
            Builder::kAll & ~Builder::kPZ);
    }
    b.add(std::move(brackets));
  }
  {
    Object obj{id("duct"), {}};
    b.box(obj, kMetal, Vector3d(2.9, -4.99, 2.45), Vector3d(3.5, 4.99, 2.7),
          Builder::kAll & ~Builder::kPY & ~Builder::kNY);
    b.add(std::move(obj));
  }
}

}  // namespace

std::vector<Object> buildGeometry(const RoomOptions& options) {
  Builder b(options);
  shell(b);
  furniture(b);
  ceilingFixtures(b);
  return std::move(b.objects());
}

}  // namespace palsim::scenes::room
