#include "eval/sequence_truth.h"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iterator>

#include "render/image_io.h"
#include "sim/sequence/generator.h"
#include "trajectories/trajectory_io.h"

namespace palsim::eval {

namespace fs = std::filesystem;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

}  // namespace

void SequenceTruthOptions::validate() const {
  auto bad = [](const std::string& field, const std::string& what) {
    throw EvalError("SequenceTruthOptions." + field + ": " + what);
  };
  if (range_cache_frames < 1) bad("range_cache_frames", "expected >= 1");
  if (!(pose_tolerance_m > 0)) bad("pose_tolerance_m", "expected > 0, got " + num(pose_tolerance_m));
  if (!(pose_tolerance_rad > 0)) bad("pose_tolerance_rad", "expected > 0, got " + num(pose_tolerance_rad));
  if (!(depth_edge_footprint_fraction > 0 && std::isfinite(depth_edge_footprint_fraction)))
    bad("depth_edge_footprint_fraction", "expected a finite number > 0, got " + num(depth_edge_footprint_fraction));
  if (!(occlusion_footprint_fraction > 0 && std::isfinite(occlusion_footprint_fraction)))
    bad("occlusion_footprint_fraction", "expected a finite number > 0, got " + num(occlusion_footprint_fraction));
  if (!(occlusion_max_incidence_deg >= 0 && occlusion_max_incidence_deg < 90))
    bad("occlusion_max_incidence_deg", "expected [0, 90), got " + num(occlusion_max_incidence_deg));
}

const char* toString(PointStatus s) {
  switch (s) {
    case PointStatus::kOk: return "ok";
    case PointStatus::kNoRange: return "no_range";
    case PointStatus::kDepthEdge: return "depth_edge";
  }
  return "?";
}

const char* toString(Visibility v) {
  switch (v) {
    case Visibility::kVisible: return "visible";
    case Visibility::kOccluded: return "occluded";
    case Visibility::kOutOfView: return "out_of_view";
  }
  return "?";
}

// The 3 x 3 pixel centres around the pixel nearest to a sub-pixel position; they contain the 2 x 2
// cell of pixel centres around it (in_cell).
struct SequenceTruth::Patch {
  static constexpr int kSize = 9;
  int u[kSize], v[kSize];
  bool in_cell[kSize];
  bool valid[kSize];  // inside the image and the camera's valid region
  bool hit[kSize];    // valid with a range > 0
  double r[kSize];    // m (0 when !hit)
  Eigen::Vector3d f[kSize];  // pixel-centre bearings (valid ones)
  int cell_valid = 0, cell_hit = 0;
  int ring_valid = 0, ring_hit = 0;
};

namespace {

// Inverse range 1/r = a.f on a plane (see the header): a fitted to the patch's hit pixels by least
// squares. Returns false when fewer than 4 pixels are hit or the fit puts one of them or `f_at`
// behind the plane. residual_m = max_k |r_k - 1 / (a.f_k)| over the hit pixels.
template <class Patch>
bool fitPlane(const Patch& p, const Eigen::Vector3d& f_at, double* r_at, double* residual_m) {
  Eigen::Matrix<double, Patch::kSize, 3> A;
  Eigen::Matrix<double, Patch::kSize, 1> b;
  int n = 0;
  for (int k = 0; k < Patch::kSize; ++k) {
    if (!p.hit[k]) continue;
    A.row(n) = p.f[k].transpose();
    b[n] = 1.0 / p.r[k];
    ++n;
  }
  if (n < 4) return false;
  // Columns along the bearings are ~1, across them ~ a few pixel angles: Householder QR keeps the
  // conditioning at ~1 / pixel angle (normal equations would square it).
  const Eigen::Vector3d a = A.topRows(n).colPivHouseholderQr().solve(b.head(n));
  double res = 0;
  for (int k = 0; k < Patch::kSize; ++k) {
    if (!p.hit[k]) continue;
    const double w = a.dot(p.f[k]);
    if (!(w > 0)) return false;
    res = std::max(res, std::abs(p.r[k] - 1.0 / w));
  }
  const double w_at = a.dot(f_at);
  if (!(w_at > 0)) return false;
  *r_at = 1.0 / w_at;
  *residual_m = res;
  return true;
}

}  // namespace

SequenceTruth::SequenceTruth(const std::string& dir, const SequenceTruthOptions& options)
    : root_(dir), options_(options) {
  options_.validate();
  const fs::path d(dir);
  if (!fs::is_directory(d)) throw EvalError(dir + ": not a folder (expected a palsim sequence)");
  // The images and the calibration, through the reader the VIO uses too.
  try {
    io::EurocReadOptions ro;
    ro.read_imu = false;
    ro.check_image_files = true;
    euroc_ = io::readEurocSequence(dir, ro);
  } catch (const io::EurocError& e) {
    throw EvalError(e.what());
  } catch (const io::CalibrationError& e) {
    throw EvalError(e.what());
  }
  if (!euroc_.calibration)
    throw EvalError((d / "calib").string() + ": no calibration found (expected cam0_camodocal.yaml, "
                    "lfvio_config.yaml or kalibr_camchain_imucam.yaml)");
  camera_ = euroc_.calibration->camera;
  mask_ = camera_.mask();

  // The exact ground truth: the resolved config and its continuous trajectory.
  const std::string seq_yaml = (d / "sequence.yaml").string();
  if (!fs::exists(seq_yaml)) throw EvalError(seq_yaml + ": missing (not a palsim sequence: no exact ground truth)");
  try {
    config_ = sequence::loadSequenceConfig(seq_yaml, options_.data_dir);
  } catch (const std::exception& e) {
    throw EvalError(seq_yaml + ": cannot reload the sequence's config to rebuild its exact ground truth: " + e.what());
  }
  const std::string traj_kind = trajectories::specTypeName(config_.trajectory);
  std::string traj_origin = "trajectory (type " + traj_kind;
  if (const auto* f = std::get_if<trajectories::FileTrajectorySpec>(&config_.trajectory.kind))
    traj_origin += ", fitted to " + f->path;
  traj_origin += ")";
  try {
    trajectory_ = std::make_unique<trajectories::Trajectory>(trajectories::buildTrajectory(config_.trajectory));
  } catch (const std::exception& e) {
    throw EvalError(seq_yaml + ": cannot rebuild the " + traj_origin + ": " + e.what());
  }

  // It must reproduce the ground-truth file at every stamp.
  const std::string gt_csv = (d / "mav0/state_groundtruth_estimate0/data.csv").string();
  if (!fs::exists(gt_csv)) throw EvalError(gt_csv + ": missing (the ground truth to check the rebuilt trajectory against)");
  trajectories::PoseList gt;
  try {
    gt = trajectories::readEurocGroundTruth(gt_csv);
  } catch (const std::exception& e) {
    throw EvalError(e.what());
  }
  for (std::size_t k = 0; k < gt.size(); ++k) {
    const trajectories::TimedPose& g = gt[k];
    if (!trajectory_->contains(g.t_ns))
      throw EvalError(gt_csv + ": pose " + std::to_string(k + 1) + " (t_ns " + std::to_string(g.t_ns) +
                      ") lies outside the " + traj_origin + " rebuilt from " + seq_yaml + " [" +
                      std::to_string(trajectory_->startNs()) + ", " + std::to_string(trajectory_->endNs()) +
                      "] ns: the sequence was not made from this sequence.yaml");
    const trajectories::TimedPose x = trajectory_->timedPose(g.t_ns);
    const double dp = (x.p_world_body - g.p_world_body).norm();
    const double dq = x.q_world_body.angularDistance(g.q_world_body);
    if (!(dp <= options_.pose_tolerance_m && dq <= options_.pose_tolerance_rad))
      throw EvalError(gt_csv + ": pose " + std::to_string(k + 1) + " (t_ns " + std::to_string(g.t_ns) +
                      ") differs from the " + traj_origin + " rebuilt from " + seq_yaml + " by " + num(dp) +
                      " m / " + num(dq) + " rad (tolerance " + num(options_.pose_tolerance_m) + " m / " +
                      num(options_.pose_tolerance_rad) +
                      " rad): the sequence was not made from this sequence.yaml, or its trajectory file changed");
  }

  // Rig and clocks: sequence.yaml against the EuRoC / calibration files the estimators read.
  T_body_cam_ = config_.rig.T_body_cam;
  td_ns_ = std::llround(config_.rig.td_s * 1e9);
  line_delay_ns_ = config_.camera.line_delay_ns;
  const double dT = (euroc_.T_body_cam - T_body_cam_.matrix()).cwiseAbs().maxCoeff();
  if (!(dT <= 1e-9))
    throw EvalError(dir + ": T_body_cam of " + (euroc_.T_body_cam_source.empty() ? "<none>" : euroc_.T_body_cam_source) +
                    " differs from " + seq_yaml + " rig.T_body_cam by " + num(dT) + " (expected the same extrinsic)");
  if (!(std::abs(euroc_.td_s - config_.rig.td_s) <= 1e-9))
    throw EvalError(dir + ": td " + num(euroc_.td_s) + " s of " +
                    (euroc_.td_source.empty() ? "<none: 0>" : euroc_.td_source) + " differs from " + seq_yaml +
                    " rig.td_s " + num(config_.rig.td_s) + " s");
  stamps_.reserve(euroc_.images.size());
  for (const io::EurocImage& im : euroc_.images) stamps_.push_back(im.t_ns);
  const std::vector<std::int64_t> expected = sequence::cameraStamps(*trajectory_, config_, camera_.height());
  if (stamps_ != expected) {
    std::size_t k = 0;
    while (k < stamps_.size() && k < expected.size() && stamps_[k] == expected[k]) ++k;
    const std::string csv = (d / "mav0/cam0/data.csv").string();
    throw EvalError(csv + ": image " + std::to_string(k + 1) + ": stamp " +
                    (k < stamps_.size() ? std::to_string(stamps_[k]) : std::string("<none>")) +
                    " is not the generator's " +
                    (k < expected.size() ? std::to_string(expected[k]) : std::string("<none>")) + " for " + seq_yaml +
                    " (" + std::to_string(stamps_.size()) + " images, expected " + std::to_string(expected.size()) +
                    ")");
  }
}

SequenceTruth::~SequenceTruth() = default;
SequenceTruth::SequenceTruth(SequenceTruth&&) noexcept = default;
SequenceTruth& SequenceTruth::operator=(SequenceTruth&&) noexcept = default;

std::optional<std::size_t> SequenceTruth::frameIndex(std::int64_t t_ns) const {
  const auto it = std::lower_bound(stamps_.begin(), stamps_.end(), t_ns);
  if (it == stamps_.end() || *it != t_ns) return std::nullopt;
  return std::size_t(it - stamps_.begin());
}

std::string SequenceTruth::rangeMapPath(std::size_t i) const {
  return (fs::path(root_) / "mav0/cam0/depth" / (std::to_string(stamps_.at(i)) + ".exr")).string();
}

std::int64_t SequenceTruth::frameTimeImuNs(std::size_t i, double row) const {
  return stamps_.at(i) + td_ns_ + std::llround(row * double(line_delay_ns_));
}

Eigen::Isometry3d SequenceTruth::T_world_body(std::int64_t t_imu_ns) const { return trajectory_->pose(t_imu_ns); }

Eigen::Isometry3d SequenceTruth::T_world_cam(std::size_t frame, double row) const {
  return trajectory_->pose(frameTimeImuNs(frame, row)) * T_body_cam_;
}

namespace {

// Reads one range map (nullptr when the file does not exist). Runs on prefetch threads too: it
// touches nothing but its arguments.
std::shared_ptr<const RangeMap> loadRangeMap(const std::string& path, int width, int height) {
  if (!fs::exists(path)) return nullptr;
  auto m = std::make_shared<RangeMap>();
  try {
    m->range_m = render::readExr(path, &m->width, &m->height, "Y");
  } catch (const std::exception& e) {
    throw EvalError(std::string("range map: ") + e.what());
  }
  if (m->width != width || m->height != height)
    throw EvalError(path + ": range map is " + std::to_string(m->width) + "x" + std::to_string(m->height) +
                    ", expected the camera's " + std::to_string(width) + "x" + std::to_string(height));
  return m;
}

}  // namespace

std::shared_ptr<const RangeMap> SequenceTruth::rangeMap(std::size_t frame) const {
  if (frame >= stamps_.size()) throw EvalError("rangeMap: frame " + std::to_string(frame) + " out of range");
  auto find = [&](std::size_t f) {
    for (auto it = cache_.begin(); it != cache_.end(); ++it)
      if (it->first == f) return it;
    return cache_.end();
  };
  auto it = find(frame);
  if (it == cache_.end()) {
    std::promise<std::shared_ptr<const RangeMap>> now;
    now.set_value(loadRangeMap(rangeMapPath(frame), camera_.width(), camera_.height()));
    cache_.emplace_front(frame, now.get_future().share());
  } else if (it != cache_.begin()) {
    cache_.splice(cache_.begin(), cache_, it);
  }
  const std::shared_future<std::shared_ptr<const RangeMap>> wanted = cache_.front().second;
  // Read ahead (inserted behind the front: the next frames are the next ones asked for).
  for (std::size_t f = frame + 1; f <= frame + options_.prefetch_frames && f < stamps_.size(); ++f)
    if (find(f) == cache_.end())
      cache_.emplace(std::next(cache_.begin()), f,
                     std::async(std::launch::async, loadRangeMap, rangeMapPath(f), camera_.width(), camera_.height())
                         .share());
  while (cache_.size() > options_.range_cache_frames + options_.prefetch_frames) cache_.pop_back();
  return wanted.get();
}

void SequenceTruth::patchAt(const RangeMap& map, const Eigen::Vector2d& px, Patch* p) const {
  // The cell [u0, u0 + 1] x [v0, v0 + 1] containing px (clamped so that the last row / column of
  // pixel centres still has a cell) and the 3 x 3 pixels around the nearest pixel, which contain it.
  const int u0 = std::clamp(int(std::floor(px.x())), 0, std::max(camera_.width() - 2, 0));
  const int v0 = std::clamp(int(std::floor(px.y())), 0, std::max(camera_.height() - 2, 0));
  const int un = std::clamp(int(std::lround(px.x())), u0, u0 + 1);
  const int vn = std::clamp(int(std::lround(px.y())), v0, v0 + 1);
  for (int k = 0; k < Patch::kSize; ++k) {
    p->u[k] = un - 1 + k % 3;
    p->v[k] = vn - 1 + k / 3;
    p->in_cell[k] = (p->u[k] == u0 || p->u[k] == u0 + 1) && (p->v[k] == v0 || p->v[k] == v0 + 1);
    p->valid[k] = validPixel(p->u[k], p->v[k]) && camera_.unproject(Eigen::Vector2d(p->u[k], p->v[k]), &p->f[k]);
    const float r = p->valid[k] ? map.at(p->u[k], p->v[k]) : 0.f;
    p->hit[k] = p->valid[k] && r > 0 && std::isfinite(r);
    p->r[k] = p->hit[k] ? double(r) : 0.0;
    (p->in_cell[k] ? p->cell_valid : p->ring_valid) += p->valid[k];
    (p->in_cell[k] ? p->cell_hit : p->ring_hit) += p->hit[k];
  }
}

SequenceTruth::Smoothness SequenceTruth::smoothRange(const Patch& p, const Eigen::Vector3d& f, double alpha,
                                                     double* r, double* residual) const {
  if (p.cell_hit < 4) return Smoothness::kNoRange;
  // A valid ring pixel that saw nothing (range 0) next to the point: a silhouette against the void.
  if (p.ring_hit < p.ring_valid || !std::isfinite(alpha)) return Smoothness::kEdge;
  if (!fitPlane(p, f, r, residual)) return Smoothness::kEdge;
  return *residual <= options_.depth_edge_footprint_fraction * (*r) * alpha ? Smoothness::kSmooth : Smoothness::kEdge;
}

double SequenceTruth::pixelAngle(const Eigen::Vector2d& px) const {
  // As the ray table computes the texture footprint: central differences over one pixel.
  Eigen::Vector3d fu0, fu1, fv0, fv1;
  camera_.unproject(px - Eigen::Vector2d(0.5, 0), &fu0);
  camera_.unproject(px + Eigen::Vector2d(0.5, 0), &fu1);
  camera_.unproject(px - Eigen::Vector2d(0, 0.5), &fv0);
  camera_.unproject(px + Eigen::Vector2d(0, 0.5), &fv1);
  const double a = std::sqrt((fu1 - fu0).cross(fv1 - fv0).norm());
  return std::isfinite(a) ? a : kNaN;
}

WorldPoint SequenceTruth::worldPoint(std::size_t frame, const Eigen::Vector2d& px) const {
  WorldPoint w;
  if (frame >= stamps_.size()) throw EvalError("worldPoint: frame " + std::to_string(frame) + " out of range");
  w.t_imu_ns = frameTimeImuNs(frame, std::clamp(px.y(), 0.0, double(camera_.height() - 1)));
  Eigen::Vector3d f;
  if (!px.allFinite() || !camera_.unproject(px, &f)) return w;  // outside the valid region
  w.bearing_cam = f;
  const std::shared_ptr<const RangeMap> map = rangeMap(frame);
  if (!map) return w;
  Patch patch;
  patchAt(*map, px, &patch);
  w.pixel_angle_rad = pixelAngle(px);
  double r = 0, residual = 0;
  const Smoothness sm = smoothRange(patch, f, w.pixel_angle_rad, &r, &residual);
  if (sm == Smoothness::kNoRange) return w;
  if (std::isfinite(residual) && residual > 0) w.plane_residual_m = residual;
  if (sm == Smoothness::kEdge) {
    w.status = PointStatus::kDepthEdge;
    return w;
  }
  w.plane_residual_m = residual;
  w.status = PointStatus::kOk;
  w.range_m = r;
  w.X_world = trajectory_->pose(w.t_imu_ns) * T_body_cam_ * (r * f);
  return w;
}

std::vector<SurfacePoint> SequenceTruth::surfacesBeside(std::size_t frame, const Eigen::Vector2d& px,
                                                         const WorldPoint& wp, int radius_px) const {
  std::vector<SurfacePoint> out;
  if (radius_px < 1) return out;
  if (wp.status != PointStatus::kOk || !std::isfinite(wp.pixel_angle_rad)) return out;
  const std::shared_ptr<const RangeMap> map = rangeMap(frame);
  const int R = radius_px, S = 2 * R + 1;
  const int uc = int(std::lround(px.x())), vc = int(std::lround(px.y()));
  std::vector<double> r(std::size_t(S) * S, 0.0);
  std::vector<Eigen::Vector3d> f(r.size(), Eigen::Vector3d::Zero());
  for (int y = 0; y < S; ++y)
    for (int x = 0; x < S; ++x) {
      const int u = uc - R + x, v = vc - R + y;
      const std::size_t k = std::size_t(y) * S + x;
      if (!validPixel(u, v) || !camera_.unproject(Eigen::Vector2d(u, v), &f[k])) continue;
      const float rr = map->at(u, v);
      if (rr > 0 && std::isfinite(rr)) r[k] = double(rr);
    }
  // Surfaces: connected components of pixels with a range, neighbours joined across at most the step
  // a plane inclined by occlusion_max_incidence_deg makes from one pixel to the next.
  const double step = (std::tan(options_.occlusion_max_incidence_deg * M_PI / 180.0) +
                       options_.depth_edge_footprint_fraction) * wp.pixel_angle_rad;
  std::vector<int> label(r.size(), -1);
  std::vector<int> size;
  std::vector<std::size_t> queue;
  for (std::size_t seed = 0; seed < r.size(); ++seed) {
    if (r[seed] == 0 || label[seed] >= 0) continue;
    const int l = int(size.size());
    size.push_back(0);
    queue.assign(1, seed);
    label[seed] = l;
    while (!queue.empty()) {
      const std::size_t k = queue.back();
      queue.pop_back();
      ++size[std::size_t(l)];
      const int x = int(k % S), y = int(k / S);
      const int nx[4] = {x - 1, x + 1, x, x}, ny[4] = {y, y, y - 1, y + 1};
      for (int n = 0; n < 4; ++n) {
        if (nx[n] < 0 || ny[n] < 0 || nx[n] >= S || ny[n] >= S) continue;
        const std::size_t j = std::size_t(ny[n]) * S + nx[n];
        if (r[j] == 0 || label[j] >= 0) continue;
        if (std::abs(r[j] - r[k]) > step * std::max(r[j], r[k])) continue;
        label[j] = l;
        queue.push_back(j);
      }
    }
  }
  const int own = label[std::size_t(R) * S + R];  // the pixel's own surface (its 3 x 3 patch is smooth)
  constexpr int kMinSurfacePixels = 3, kMinPlanePixels = 6, kFitPixels = 16;
  // A component's pixels nearest the centre (ties by index: deterministic) and the plane through them.
  struct Fit {
    std::vector<std::size_t> pixels;
    Eigen::Vector3d a = Eigen::Vector3d::Zero();  // 1/r = a.f
    double residual_m = 0, r_max = 0;
    bool ok = false;
  };
  auto fit = [&](int l) {
    Fit out_fit;
    std::vector<std::pair<double, std::size_t>> near;
    for (std::size_t k = 0; k < r.size(); ++k)
      if (label[k] == l) near.emplace_back(std::hypot(double(int(k % S) - R), double(int(k / S) - R)), k);
    std::sort(near.begin(), near.end());
    const int n = std::min(int(near.size()), kFitPixels);
    Eigen::MatrixXd A(n, 3);
    Eigen::VectorXd b(n);
    for (int i = 0; i < n; ++i) {
      out_fit.pixels.push_back(near[std::size_t(i)].second);
      A.row(i) = f[near[std::size_t(i)].second].transpose();
      b[i] = 1.0 / r[near[std::size_t(i)].second];
    }
    const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(A);
    if (n < 3 || qr.rank() < 3) return out_fit;  // pixels on one line: no plane
    out_fit.a = qr.solve(b);
    out_fit.ok = true;
    for (const std::size_t k : out_fit.pixels) {
      const double w = out_fit.a.dot(f[k]);
      out_fit.ok = out_fit.ok && w > 0;
      out_fit.residual_m = std::max(out_fit.residual_m, std::abs(r[k] - 1.0 / w));
      out_fit.r_max = std::max(out_fit.r_max, r[k]);
    }
    return out_fit;
  };
  const Fit own_fit = fit(own);
  for (int l = 0; l < int(size.size()); ++l) {
    if (l == own || size[std::size_t(l)] < kMinSurfacePixels) continue;
    const Fit c = fit(l);
    const Eigen::Vector3d& a = c.a;
    const double res = c.residual_m;
    const double w = a.dot(wp.bearing_cam);
    // The pixel's own plane continued: a surface seen at grazing incidence steps by more than the
    // split allows between neighbours, yet it is the same plane (its ranges within 0.5 % of the own
    // plane's; a silhouette jumps by several %).
    if (own_fit.ok) {
      bool on_own_plane = true;
      for (const std::size_t k : c.pixels) {
        const double wo = own_fit.a.dot(f[k]);
        on_own_plane = on_own_plane && wo > 0 && std::abs(r[k] - 1.0 / wo) <= 5e-3 * r[k];
      }
      if (on_own_plane) continue;
    }
    SurfacePoint sp;
    sp.pixels = size[std::size_t(l)];
    if (size[std::size_t(l)] < kMinPlanePixels || !c.ok || !(w > 0) ||
        res > options_.depth_edge_footprint_fraction * c.r_max * wp.pixel_angle_rad) {
      out.push_back(sp);  // another surface, but no plane to continue: no point
      continue;
    }
    // The same point as the pixel's own or an earlier candidate (one plane seen on both sides of a
    // thin object): not another candidate. 0.1 % of the range is far above float32 ranges (1e-5) and
    // far below a silhouette's jump (the split needs several % between neighbours).
    auto same = [&](double range) { return std::abs(1.0 / w - range) <= 1e-3 * range; };
    if (same(wp.range_m) ||
        std::any_of(out.begin(), out.end(), [&](const SurfacePoint& o) { return o.has_point && same(o.range_m); }))
      continue;
    sp.has_point = true;
    sp.range_m = 1.0 / w;
    sp.X_world = trajectory_->pose(wp.t_imu_ns) * T_body_cam_ * (sp.range_m * wp.bearing_cam);
    sp.plane_residual_m = res;
    out.push_back(sp);
  }
  std::stable_sort(out.begin(), out.end(),
                   [](const SurfacePoint& a, const SurfacePoint& b) { return a.pixels > b.pixels; });
  return out;
}

Projection SequenceTruth::project(std::size_t frame, const Eigen::Vector3d& X_world, double range_uncertainty_m) const {
  Projection p;
  if (frame >= stamps_.size()) throw EvalError("project: frame " + std::to_string(frame) + " out of range");
  if (!X_world.allFinite()) return p;
  // Rolling shutter: the row the point lands on fixes the instant, which moves the point; a fixed
  // point iteration converges at once (a row's time shifts the image by far less than a row).
  const double last_row = double(camera_.height() - 1);
  double row = line_delay_ns_ > 0 ? 0.5 * last_row : 0.0;
  Eigen::Vector3d X_cam;
  Eigen::Vector2d q;
  bool in_view = false;
  for (int it = 0; it < 10; ++it) {
    p.t_imu_ns = frameTimeImuNs(frame, row);
    X_cam = (trajectory_->pose(p.t_imu_ns) * T_body_cam_).inverse() * X_world;
    in_view = camera_.project(X_cam, &q);
    if (!q.allFinite() || line_delay_ns_ == 0) break;
    const double next = std::clamp(q.y(), 0.0, last_row);
    if (std::abs(next - row) < 1e-6) break;
    row = next;
  }
  p.px = q;
  p.distance_m = X_cam.norm();
  if (!in_view) {
    p.visibility = Visibility::kOutOfView;
    return p;
  }
  p.visibility = Visibility::kVisible;
  const std::shared_ptr<const RangeMap> map = rangeMap(frame);
  if (!map) return p;
  Patch patch;
  patchAt(*map, q, &patch);
  if (patch.cell_valid == 0) return p;
  p.range_checked = true;
  const double d = p.distance_m;
  const double alpha = pixelAngle(q);
  const double a = std::isfinite(alpha) ? alpha : 0.0;
  const double tol = options_.occlusion_footprint_fraction * d * a + std::max(range_uncertainty_m, 0.0) +
                     1e-6 * d;  // + float32 range resolution
  // Smooth patch: the plane-interpolated range is exact, compare it with the distance directly.
  double r = 0, residual = 0;
  if (smoothRange(patch, X_cam.normalized(), alpha, &r, &residual) == Smoothness::kSmooth) {
    p.map_range_m = r;
    if (r < d - tol) p.visibility = Visibility::kOccluded;
    return p;
  }
  // Depth edge (or a partial cell): the range map places a silhouette only to within a pixel, so
  // the pixel centre nearest to q decides: X is visible iff it sees at least as far as X, up to the
  // tolerance and the slope allowance for that centre's distance from q.
  p.at_depth_edge = true;
  const double tan_phi = std::tan(options_.occlusion_max_incidence_deg * M_PI / 180.0);
  int nearest = -1;
  double nearest_px = kInf;
  for (int k = 0; k < Patch::kSize; ++k) {
    if (!patch.in_cell[k] || !patch.valid[k]) continue;
    const double offset_px = (q - Eigen::Vector2d(patch.u[k], patch.v[k])).norm();
    if (offset_px < nearest_px) nearest = k, nearest_px = offset_px;
  }
  const double rk = patch.hit[nearest] ? patch.r[nearest] : kInf;  // range 0 inside the valid region: saw nothing
  p.map_range_m = rk;
  if (rk < d - (tol + nearest_px * d * a * tan_phi)) p.visibility = Visibility::kOccluded;
  return p;

}

}  // namespace palsim::eval
