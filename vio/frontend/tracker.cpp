#include "vio/frontend/tracker.h"

#include <Eigen/Geometry>
#include <Eigen/Cholesky>
#include <Eigen/SVD>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <opencv2/core/utility.hpp>
#include <opencv2/features2d.hpp>
#include <opencv2/video/tracking.hpp>
#include <string>

#include "sim/camera/lens_info.h"
#include "vio/geometry/relative_pose.h"

namespace palsim::vio {

namespace {

constexpr double kDegToRad = std::numbers::pi / 180;

double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

[[noreturn]] void badOption(const std::string& key, const std::string& what) {
  throw std::invalid_argument("front end option '" + key + "': " + what);
}

/// exp of a rotation vector (Rodrigues), exact for every angle.
Eigen::Matrix3d expSO3(const Eigen::Vector3d& w) {
  const double a = w.norm();
  if (a < 1e-12) {
    Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
    R(0, 1) = -w.z(); R(0, 2) = w.y();
    R(1, 0) = w.z();  R(1, 2) = -w.x();
    R(2, 0) = -w.y(); R(2, 1) = w.x();
    return R;
  }
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

Eigen::Vector3d interpolateGyro(const io::ImuSample& a, const io::ImuSample& b, std::int64_t t_ns) {
  if (b.t_ns == a.t_ns) return a.gyro_radps;
  const double s = double(t_ns - a.t_ns) / double(b.t_ns - a.t_ns);
  return (1 - s) * a.gyro_radps + s * b.gyro_radps;
}

}  // namespace

void TrackerOptions::validate() const {
  if (max_features < 1) badOption("max_features", "expected >= 1, got " + std::to_string(max_features));
  if (detect_min_missing < 1) badOption("detect_min_missing", "expected >= 1");
  if (!(min_separation_deg >= 0 && min_separation_deg < 90))
    badOption("min_separation_deg", "expected an angle in [0, 90) degrees");
  if (band_deg) {
    const auto [lo, hi] = *band_deg;
    if (!(std::isfinite(lo) && std::isfinite(hi) && lo >= 0 && hi > lo && hi <= 180))
      badOption("band_deg", "expected [min, max] with 0 <= min < max <= 180 degrees");
  }
  if (!(quality_level > 0 && quality_level < 1)) badOption("quality_level", "expected a value in (0, 1)");
  if (!(min_eigenvalue >= 0)) badOption("min_eigenvalue", "expected >= 0");
  if (fast_threshold < 1 || fast_threshold > 254) badOption("fast_threshold", "expected 1..254");
  if (tile_px < 8 || tile_px > 512) badOption("tile_px", "expected 8..512 pixels");
  if (klt_window_px < 5 || klt_window_px % 2 == 0) badOption("klt_window_px", "expected an odd size >= 5");
  if (klt_levels < 0 || klt_levels > 8) badOption("klt_levels", "expected 0..8");
  if (detect_level < 0 || detect_level > 3) badOption("detect_level", "expected 0..3");
  if (klt_max_iterations < 1) badOption("klt_max_iterations", "expected >= 1");
  if (!(klt_epsilon > 0)) badOption("klt_epsilon", "expected > 0");
  if (!(fb_max_px >= 0)) badOption("fb_max_px", "expected >= 0 pixels (0: no backward check)");
  if (!(ransac_threshold_deg > 0 && ransac_threshold_deg < 10))
    badOption("ransac_threshold_deg", "expected (0, 10) degrees");
  if (edge_margin_px < -1 || edge_margin_px > 64) badOption("edge_margin_px", "expected -1 (auto) or 0..64 pixels");
  if (ransac_min_points < 8) badOption("ransac_min_points", "expected >= 8");
  if (ransac_window_frames.size() > 4) badOption("ransac_window_frames", "expected at most 4 windows");
  for (int w : ransac_window_frames)
    if (w < 2 || w >= kMaxHistory) badOption("ransac_window_frames", "expected windows of 2.." + std::to_string(kMaxHistory - 1) + " frames");
  if (!(depth_check_sigma >= 0)) badOption("depth_check_sigma", "expected >= 0 (0: off)");
  if (!(depth_check_min_parallax_deg > 0 && depth_check_min_parallax_deg < 90))
    badOption("depth_check_min_parallax_deg", "expected (0, 90) degrees");
  if (!(bearing_noise_deg > 0)) badOption("bearing_noise_deg", "expected > 0 degrees");
  if (ref_patch_half_px < 0 || ref_patch_half_px > 32) badOption("ref_patch_half_px", "expected 0..32 pixels");
  if (ref_max_iterations < 1) badOption("ref_max_iterations", "expected >= 1");
  if (!(ref_min_zncc > -1 && ref_min_zncc < 1)) badOption("ref_min_zncc", "expected a value in (-1, 1)");
  if (!(ref_max_correction_px > 0)) badOption("ref_max_correction_px", "expected > 0 pixels");
}

Tracker::Tracker(const camera::Camera& camera, const TrackerOptions& options,
                 const std::optional<CameraImuLink>& link)
    : camera_(camera), options_(options), link_(link) {
  options_.validate();
  if (options_.band_deg) camera_.setBand(options_.band_deg->first * kDegToRad, options_.band_deg->second * kDegToRad);
  if (!(camera_.thetaMaxRad() > camera_.thetaMinRad()))
    badOption("band_deg", "the band is empty for this camera (its model ends at " +
                              std::to_string(camera_.thetaLimitRad() / kDegToRad) + " deg)");
  const camera::MaskImage m = camera_.mask();
  band_mask_ = cv::Mat(m.height, m.width, CV_8UC1);
  std::copy(m.data.begin(), m.data.end(), band_mask_.data);
  const int margin = options_.edge_margin_px >= 0 ? options_.edge_margin_px : options_.ref_patch_half_px + 2;
  if (margin > 0) {
    // Pixels outside the image count as outside the band.
    cv::Mat padded;
    cv::copyMakeBorder(band_mask_, padded, margin, margin, margin, margin, cv::BORDER_CONSTANT, cv::Scalar(0));
    cv::erode(padded, padded, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(2 * margin + 1, 2 * margin + 1)));
    padded(cv::Rect(margin, margin, m.width, m.height)).copyTo(band_mask_);
  }
  if (cv::countNonZero(band_mask_) == 0)
    badOption("edge_margin_px", "no pixel of the band is " + std::to_string(margin) + " px inside its edge");

  const int T = options_.tile_px;
  tiles_x_ = (m.width + T - 1) / T;
  tiles_y_ = (m.height + T - 1) / T;
  tile_in_band_.assign(std::size_t(tiles_x_) * tiles_y_, 0);
  for (int v = 0; v < m.height; ++v)
    for (int u = 0; u < m.width; ++u)
      if (band_mask_.at<std::uint8_t>(v, u)) tile_in_band_[std::size_t(v / T) * tiles_x_ + u / T] = 1;

  // The largest pixel distance the separation angle spans anywhere in the band bounds how many
  // tiles the NMS has to look at around a candidate.
  double px_per_rad = 0;
  const int kRings = 32;
  for (int i = 0; i <= kRings; ++i) {
    const double th = camera_.thetaMinRad() + (camera_.thetaMaxRad() - camera_.thetaMinRad()) * i / kRings;
    const camera::RingResolution r = camera::ringResolution(camera_, th);
    px_per_rad = std::max({px_per_rad, r.radial_px_per_deg / kDegToRad, r.tangential_px_per_deg / kDegToRad});
  }
  const double reach_px = options_.min_separation_deg * kDegToRad * px_per_rad;
  nms_tile_reach_ = std::max(1, int(std::ceil(reach_px / T)));
  if (options_.equalize) clahe_ = cv::createCLAHE(3.0, cv::Size(8, 8));
}

bool Tracker::inMask(const cv::Point2f& p) const {
  const int u = int(std::lround(p.x)), v = int(std::lround(p.y));
  return u >= 0 && v >= 0 && u < band_mask_.cols && v < band_mask_.rows && band_mask_.at<std::uint8_t>(v, u) != 0;
}

void Tracker::addImu(const io::ImuSample& sample) {
  if (!imu_.empty() && sample.t_ns <= imu_.back().t_ns)
    throw FrontendError("IMU sample at t_ns=" + std::to_string(sample.t_ns) + ": expected a stamp after " +
                        std::to_string(imu_.back().t_ns));
  imu_.push_back(sample);
}

bool Tracker::gyroRotation(std::int64_t t0, std::int64_t t1, Eigen::Matrix3d* R_b0_b1) const {
  // Needs samples covering [t0, t1]; integrates the linearly interpolated rate by the midpoint rule
  // over the sub-intervals the samples cut (exact for a constant rate).
  if (imu_.size() < 2 || imu_.front().t_ns > t0 || imu_.back().t_ns < t1) return false;
  std::size_t k = 0;
  while (k + 1 < imu_.size() && imu_[k + 1].t_ns <= t0) ++k;
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  std::int64_t t = t0;
  while (t < t1 && k + 1 < imu_.size()) {
    const std::int64_t t_next = std::min(t1, imu_[k + 1].t_ns);
    if (t_next > t) {
      const Eigen::Vector3d w = interpolateGyro(imu_[k], imu_[k + 1], t + (t_next - t) / 2);
      R = R * expSO3(w * (1e-9 * double(t_next - t)));
      t = t_next;
    }
    if (t >= imu_[k + 1].t_ns) ++k;
  }
  *R_b0_b1 = R;
  return t >= t1;
}

TrackedFrame Tracker::track(std::int64_t t_ns, const cv::Mat& image_in) {
  const auto t_start = std::chrono::steady_clock::now();
  if (image_in.type() != CV_8UC1)
    throw FrontendError("image at t_ns=" + std::to_string(t_ns) + ": expected an 8-bit single-channel image, got " +
                        std::to_string(image_in.channels()) + " channel(s) of depth code " +
                        std::to_string(image_in.depth()));
  if (image_in.cols != camera_.width() || image_in.rows != camera_.height())
    throw FrontendError("image at t_ns=" + std::to_string(t_ns) + ": expected " + std::to_string(camera_.width()) +
                        "x" + std::to_string(camera_.height()) + " (the calibration's size), got " +
                        std::to_string(image_in.cols) + "x" + std::to_string(image_in.rows));
  if (frame_index_ > 0 && t_ns <= prev_t_ns_)
    throw FrontendError("image at t_ns=" + std::to_string(t_ns) + ": expected a stamp after " +
                        std::to_string(prev_t_ns_));

  TrackedFrame out;
  out.t_ns = t_ns;
  cv::Mat image = image_in;
  if (clahe_) clahe_->apply(image_in, image);

  auto t0 = std::chrono::steady_clock::now();
  const cv::Size win(options_.klt_window_px, options_.klt_window_px);
  std::vector<cv::Mat> pyramid;
  cv::buildOpticalFlowPyramid(image, pyramid, win, options_.klt_levels, true);
  out.timing.pyramid_ms = msSince(t0);

  // --- tracking ------------------------------------------------------------------------------
  t0 = std::chrono::steady_clock::now();
  std::vector<Track> survivors;
  std::vector<Eigen::Vector3d> f_prev, f_cur;
  bool have_gyro = false;
  Eigen::Matrix3d R_prev_cur = Eigen::Matrix3d::Identity();  // camera at this frame in the previous one
  if (!tracks_.empty()) {
    std::vector<cv::Point2f> p0(tracks_.size()), p1(tracks_.size());
    for (std::size_t i = 0; i < tracks_.size(); ++i) p0[i] = p1[i] = tracks_[i].px;
    int flags = 0;
    Eigen::Matrix3d R_b0_b1;
    if (options_.predict_with_gyro && link_) {
      const std::int64_t td_ns = std::llround(link_->td_s * 1e9);
      if (gyroRotation(prev_t_ns_ + td_ns, t_ns + td_ns, &R_b0_b1)) {
        // R_c0_c1 = R_cb R_b0_b1 R_bc; a point moves as X_c1 = R_c1_c0 X_c0.
        R_prev_cur = link_->R_body_cam.transpose() * R_b0_b1 * link_->R_body_cam;
        have_gyro = true;
        const Eigen::Matrix3d R_c1_c0 = R_prev_cur.transpose();
        for (std::size_t i = 0; i < tracks_.size(); ++i) {
          Eigen::Vector2d px;
          if (camera_.project(R_c1_c0 * tracks_[i].bearing, &px)) p1[i] = cv::Point2f(float(px.x()), float(px.y()));
        }
        flags = cv::OPTFLOW_USE_INITIAL_FLOW;
        out.predicted = true;
      }
    }
    const cv::TermCriteria crit(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, options_.klt_max_iterations,
                                options_.klt_epsilon);
    std::vector<std::uint8_t> st, st_back;
    std::vector<float> err;
    cv::calcOpticalFlowPyrLK(prev_pyramid_, pyramid, p0, p1, st, err, win, options_.klt_levels, crit, flags);
    std::vector<cv::Point2f> pb = p0;
    // The backward pass starts where the track came from: a good track converges there within a
    // fraction of a pixel, so the base level suffices (a third of the forward pass's cost); a bad
    // one lands farther than fb_max_px, or fails.
    if (options_.fb_max_px > 0)
      cv::calcOpticalFlowPyrLK(pyramid, prev_pyramid_, p1, pb, st_back, err, win, 0, crit,
                               cv::OPTFLOW_USE_INITIAL_FLOW);
    else
      st_back.assign(p0.size(), 1);
    const double fb2 = options_.fb_max_px > 0 ? options_.fb_max_px * options_.fb_max_px : HUGE_VAL;
    for (std::size_t i = 0; i < tracks_.size(); ++i) {
      const cv::Point2f d = pb[i] - p0[i];
      Eigen::Vector3d f;
      if (!st[i] || !st_back[i] || double(d.x) * d.x + double(d.y) * d.y > fb2 || !inMask(p1[i]) ||
          !camera_.unproject(Eigen::Vector2d(p1[i].x, p1[i].y), &f)) {
        ++out.lost_klt;
        // KLT converged to a position that the checks then discarded: an outlier candidate the
        // rejection removed (a failed KLT has no position to report).
        if (st[i] && std::isfinite(p1[i].x) && std::isfinite(p1[i].y))
          out.rejected.push_back({tracks_[i].id, Eigen::Vector2d(p1[i].x, p1[i].y), RejectionStage::kKlt});
        continue;
      }
      f_prev.push_back(tracks_[i].bearing);
      f_cur.push_back(f);
      Track t = std::move(tracks_[i]);
      t.px = p1[i];
      t.bearing = f;
      ++t.age;
      survivors.push_back(std::move(t));
    }
  }
  out.timing.track_ms = msSince(t0);

  // --- RANSAC on bearings, frame to frame -------------------------------------------------------
  t0 = std::chrono::steady_clock::now();
  auto removeOutliers = [&](const std::vector<std::size_t>& idx, const std::vector<Eigen::Vector3d>& fa,
                            const std::vector<Eigen::Vector3d>& fb, std::uint64_t seed, bool window,
                            RelativePose* pose) {
    if (int(idx.size()) < options_.ransac_min_points) return false;
    RelativePoseOptions ro;
    ro.threshold_rad = options_.ransac_threshold_deg * kDegToRad;
    ro.seed = seed;
    const RelativePose rp = estimateRelativePose(fa, fb, ro);
    if (!rp.ok) return false;
    out.ransac_ran = true;
    for (std::size_t i = 0; i < idx.size(); ++i) {
      if (rp.inliers[i]) continue;
      Track& t = survivors[idx[i]];
      out.rejected.push_back(
          {t.id, Eigen::Vector2d(t.px.x, t.px.y), window ? RejectionStage::kRansacWindow : RejectionStage::kRansacFrame});
      out.rejected_window += window;
      t.age = -1;  // marked for removal
    }
    *pose = rp;
    return true;
  };
  auto dropMarked = [&](std::vector<Eigen::Vector3d>* fp) {
    std::size_t w = 0;
    for (std::size_t i = 0; i < survivors.size(); ++i) {
      if (survivors[i].age < 0) continue;
      if (fp) (*fp)[w] = (*fp)[i];
      if (w != i) survivors[w] = std::move(survivors[i]);
      ++w;
    }
    survivors.resize(w);
    if (fp) fp->resize(w);
  };
  {
    std::vector<std::size_t> idx(survivors.size());
    for (std::size_t i = 0; i < idx.size(); ++i) idx[i] = i;
    RelativePose rp;
    const std::uint64_t seed = options_.seed + 8 * std::uint64_t(frame_index_);
    if (removeOutliers(idx, f_prev, f_cur, seed, false, &rp) && !have_gyro) R_prev_cur = rp.R_2_1.transpose();
    dropMarked(&f_prev);
  }
  out.timing.ransac_ms = msSince(t0);
  R_c0_ck_ = R_c0_ck_ * R_prev_cur;

  // --- drift-free refinement against each track's reference patch --------------------------------
  t0 = std::chrono::steady_clock::now();
  if (options_.ref_patch_half_px > 0) {
    // Tracks are independent: refined in parallel, each writing only its own entry, so the result
    // does not depend on the thread count.
    std::vector<std::uint8_t> ok(survivors.size(), 0);
    cv::parallel_for_(cv::Range(0, int(survivors.size())), [&](const cv::Range& r) {
      for (int i = r.start; i < r.end; ++i) ok[std::size_t(i)] = refine(image, &survivors[std::size_t(i)]);
    });
    for (std::size_t i = 0; i < survivors.size(); ++i)
      if (!ok[i]) {
        // refine() leaves the track untouched when it fails: px is KLT's result.
        survivors[i].age = -1;
        ++out.lost_ref;
        out.rejected.push_back({survivors[i].id, Eigen::Vector2d(survivors[i].px.x, survivors[i].px.y),
                                RejectionStage::kReference});
      }
    dropMarked(&f_prev);
  }
  out.timing.refine_ms = msSince(t0);

  // --- RANSAC over a wider baseline ---------------------------------------------------------------
  t0 = std::chrono::steady_clock::now();
  const int N = TrackerOptions::kMaxHistory;
  for (Track& t : survivors) t.history[std::size_t(frame_index_ % N)] = t.bearing;
  std::vector<RelativePose> window_pose(options_.ransac_window_frames.size());
  for (std::size_t w = 0; w < options_.ransac_window_frames.size(); ++w) {
    const int W = options_.ransac_window_frames[w];
    if (frame_index_ < W) continue;
    std::vector<std::size_t> idx;
    std::vector<Eigen::Vector3d> fa, fb;
    for (std::size_t i = 0; i < survivors.size(); ++i)
      if (survivors[i].age > W) {
        idx.push_back(i);
        fa.push_back(survivors[i].history[std::size_t((frame_index_ - W) % N)]);
        fb.push_back(survivors[i].bearing);
      }
    removeOutliers(idx, fa, fb, options_.seed + 8 * std::uint64_t(frame_index_) + 1 + w, true, &window_pose[w]);
    dropMarked(&f_prev);
  }
  out.rejected_depth = depthConsistency(window_pose, &survivors, &out);
  if (out.rejected_depth > 0) dropMarked(&f_prev);
  out.timing.ransac_ms += msSince(t0);

  const double dt_s = frame_index_ > 0 ? 1e-9 * double(t_ns - prev_t_ns_) : 0;
  out.features.reserve(std::size_t(options_.max_features));
  for (std::size_t i = 0; i < survivors.size(); ++i) {
    Feature f;
    f.id = survivors[i].id;
    f.px = Eigen::Vector2d(survivors[i].px.x, survivors[i].px.y);
    f.bearing = survivors[i].bearing;
    f.age = survivors[i].age;
    f.bearing_velocity = (survivors[i].bearing - f_prev[i]) / dt_s;
    out.features.push_back(f);
  }
  out.num_tracked = int(survivors.size());

  // --- detection where features are missing -----------------------------------------------------
  t0 = std::chrono::steady_clock::now();
  if (options_.max_features - int(survivors.size()) >= std::min(options_.detect_min_missing, options_.max_features))
    detect(image, pyramid, &survivors, &out.features);
  out.num_new = int(out.features.size()) - out.num_tracked;
  out.timing.detect_ms = msSince(t0);

  tracks_.swap(survivors);
  prev_pyramid_.swap(pyramid);
  prev_t_ns_ = t_ns;
  ++frame_index_;
  // IMU samples older than this frame are no longer needed (keep one before it for interpolation).
  if (link_) {
    const std::int64_t t_imu = t_ns + std::llround(link_->td_s * 1e9);
    while (imu_.size() > 2 && imu_[1].t_ns <= t_imu) imu_.pop_front();
  }
  out.timing.total_ms = msSince(t_start);
  return out;
}

void Tracker::detect(const cv::Mat& image, const std::vector<cv::Mat>& pyramid, std::vector<Track>* tracks,
                     std::vector<Feature>* out) {
  const int T = options_.tile_px;
  const int W = image.cols, H = image.rows;
  // Where a new feature could still be accepted: the band minus a disc around every feature whose
  // radius in pixels the separation angle spans at least (min_separation / the largest angle a
  // pixel covers there), so no pixel that could pass the angular NMS is masked. Tiles without a
  // free pixel are not scored at all. Existing features also seed the angular NMS.
  std::vector<std::vector<Eigen::Vector3d>> tile_bearings(std::size_t(tiles_x_) * tiles_y_);
  band_mask_.copyTo(free_mask_);
  const double sep_rad = options_.min_separation_deg * kDegToRad;
  for (const Track& t : *tracks) {
    const Eigen::Matrix<double, 3, 2> J = liftJacobian(Eigen::Vector2d(t.px.x, t.px.y));
    const double rad_per_px = Eigen::JacobiSVD<Eigen::Matrix<double, 3, 2>>(J).singularValues()[0];
    if (!(rad_per_px > 0)) continue;
    const int r = int(std::floor(sep_rad / rad_per_px)) - 1;
    if (r > 0) cv::circle(free_mask_, cv::Point(int(std::lround(t.px.x)), int(std::lround(t.px.y))), r, cv::Scalar(0), cv::FILLED);
  }
  std::vector<std::uint8_t> occupied(tile_bearings.size(), 0);
  for (int ty = 0; ty < tiles_y_; ++ty)
    for (int tx = 0; tx < tiles_x_; ++tx) {
      const std::size_t k = std::size_t(ty) * tiles_x_ + tx;
      if (!tile_in_band_[k]) continue;
      const cv::Rect r(tx * T, ty * T, std::min(T, W - tx * T), std::min(T, H - ty * T));
      occupied[k] = cv::countNonZero(free_mask_(r)) == 0;
    }
  auto tileOf = [&](double u, double v) {
    const int tx = std::clamp(int(std::floor((u + 0.5) / T)), 0, tiles_x_ - 1);
    const int ty = std::clamp(int(std::floor((v + 0.5) / T)), 0, tiles_y_ - 1);
    return std::pair<int, int>(tx, ty);
  };
  for (const Track& t : *tracks) {
    const auto [tx, ty] = tileOf(t.px.x, t.px.y);
    tile_bearings[std::size_t(ty) * tiles_x_ + tx].push_back(t.bearing);
  }

  struct Candidate {
    float score;
    int u, v;
  };
  std::vector<Candidate> cands;
  // Corners are scored on pyramid level L (detect_level): a quarter of the pixels per level, and
  // the corners found there are the ones KLT's coarse levels lock on to. A candidate is then placed
  // on the best level-0 pixel of its footprint (refineCorner below).
  const int L = std::min(options_.detect_level, options_.klt_levels);
  const int S = 1 << L;
  const cv::Mat& img = pyramid[std::size_t(2 * L)];  // buildOpticalFlowPyramid with derivatives: image, gradient, ...
  const cv::Rect img_rect(0, 0, img.cols, img.rows);
  // Runs of free tiles along each tile row are scored in one call each; the ROI is grown by a
  // border so the corner score at the run's edge sees real neighbours.
  const int border = 3;
  float best = 0;
  for (int ty = 0; ty < tiles_y_; ++ty) {
    int tx = 0;
    while (tx < tiles_x_) {
      const std::size_t k = std::size_t(ty) * tiles_x_ + tx;
      if (!tile_in_band_[k] || occupied[k]) {
        ++tx;
        continue;
      }
      int tx_end = tx;
      while (tx_end < tiles_x_ && tile_in_band_[std::size_t(ty) * tiles_x_ + tx_end] &&
             !occupied[std::size_t(ty) * tiles_x_ + tx_end])
        ++tx_end;
      const cv::Rect inner0(tx * T, ty * T, std::min(tx_end * T, W) - tx * T, std::min((ty + 1) * T, H) - ty * T);
      const cv::Rect inner = cv::Rect(inner0.x / S, inner0.y / S, (inner0.width + S - 1) / S, (inner0.height + S - 1) / S) & img_rect;
      const cv::Rect outer = (cv::Rect(inner.x - border, inner.y - border, inner.width + 2 * border,
                                       inner.height + 2 * border)) & img_rect;
      const cv::Mat roi = img(outer);
      const int ox = inner.x - outer.x, oy = inner.y - outer.y;
      auto freeAt = [&](int x, int y) {  // ROI coordinates at level L -> the level-0 free mask
        const int u = std::min((outer.x + x) * S + S / 2, W - 1), v = std::min((outer.y + y) * S + S / 2, H - 1);
        return free_mask_.at<std::uint8_t>(v, u) != 0;
      };
      if (options_.detector == TrackerOptions::Detector::kShiTomasi) {
        cv::Mat eig;
        cv::cornerMinEigenVal(roi, eig, 3, 3);
        // 3x3 local maxima on free pixels.
        for (int y = std::max(oy, 1); y < std::min(oy + inner.height, eig.rows - 1); ++y) {
          const float* r0 = eig.ptr<float>(y - 1);
          const float* r1 = eig.ptr<float>(y);
          const float* r2 = eig.ptr<float>(y + 1);
          for (int x = std::max(ox, 1); x < std::min(ox + inner.width, eig.cols - 1); ++x) {
            const float sc = r1[x];
            if (sc <= 0) continue;
            if (sc < r1[x - 1] || sc <= r1[x + 1] || sc < r0[x - 1] || sc < r0[x] || sc < r0[x + 1] ||
                sc <= r2[x - 1] || sc <= r2[x] || sc <= r2[x + 1])
              continue;
            if (!freeAt(x, y)) continue;
            cands.push_back({sc, outer.x + x, outer.y + y});
            best = std::max(best, sc);
          }
        }
      } else {
        std::vector<cv::KeyPoint> kps;
        cv::FAST(roi, kps, options_.fast_threshold, true);
        for (const cv::KeyPoint& kp : kps) {
          const int x = int(kp.pt.x), y = int(kp.pt.y);
          if (x < ox || y < oy || x >= ox + inner.width || y >= oy + inner.height) continue;
          if (!freeAt(x, y)) continue;
          cands.push_back({kp.response, outer.x + x, outer.y + y});
        }
      }
      tx = tx_end;
    }
  }
  if (options_.detector == TrackerOptions::Detector::kShiTomasi) {
    const float floor_score = std::max(float(options_.quality_level) * best, float(options_.min_eigenvalue));
    std::erase_if(cands, [&](const Candidate& c) { return c.score < floor_score; });
  }
  // Strongest first; ties by pixel index so the order never depends on the sort's internals.
  std::sort(cands.begin(), cands.end(), [&](const Candidate& a, const Candidate& b) {
    if (a.score != b.score) return a.score > b.score;
    return std::size_t(a.v) * std::size_t(img.cols) + a.u < std::size_t(b.v) * std::size_t(img.cols) + b.u;
  });

  const double cos_sep = std::cos(options_.min_separation_deg * kDegToRad);
  const int reach = nms_tile_reach_;
  int n = int(tracks->size());
  for (const Candidate& c0 : cands) {
    if (n >= options_.max_features) break;
    Candidate c = c0;
    if (S > 1) {
      // The best level-0 corner score within the candidate's footprint (S x S pixels, plus one).
      const cv::Rect foot = cv::Rect(c0.u * S - 1, c0.v * S - 1, S + 2, S + 2) & cv::Rect(0, 0, W, H);
      const cv::Rect ext = cv::Rect(foot.x - 2, foot.y - 2, foot.width + 4, foot.height + 4) & cv::Rect(0, 0, W, H);
      cv::Mat eig;
      cv::cornerMinEigenVal(image(ext), eig, 3, 3);
      float bs = -1;
      for (int y = foot.y; y < foot.y + foot.height; ++y)
        for (int x = foot.x; x < foot.x + foot.width; ++x) {
          const float e = eig.at<float>(y - ext.y, x - ext.x);
          if (e > bs && free_mask_.at<std::uint8_t>(y, x)) {
            bs = e;
            c.u = x;
            c.v = y;
          }
        }
      if (bs < 0) continue;
    }
    Eigen::Vector3d f;
    if (!camera_.unproject(Eigen::Vector2d(c.u, c.v), &f)) continue;
    const auto [tx, ty] = tileOf(c.u, c.v);
    bool free = true;
    for (int y = std::max(0, ty - reach); y <= std::min(tiles_y_ - 1, ty + reach) && free; ++y)
      for (int x = std::max(0, tx - reach); x <= std::min(tiles_x_ - 1, tx + reach) && free; ++x)
        for (const Eigen::Vector3d& g : tile_bearings[std::size_t(y) * tiles_x_ + x])
          if (f.dot(g) > cos_sep) {
            free = false;
            break;
          }
    if (!free) continue;
    Track t;
    t.px = cv::Point2f(float(c.u), float(c.v));
    t.bearing = f;
    t.age = 1;
    if (options_.ref_patch_half_px > 0 && !makeReference(image, &t)) continue;
    tile_bearings[std::size_t(ty) * tiles_x_ + tx].push_back(f);
    t.id = next_id_++;
    t.history[std::size_t(frame_index_ % TrackerOptions::kMaxHistory)] = f;
    Feature feat;
    feat.id = t.id;
    feat.px = Eigen::Vector2d(c.u, c.v);
    feat.bearing = f;
    feat.age = 1;
    out->push_back(feat);
    tracks->push_back(std::move(t));
    ++n;
  }
}

// Three views: this frame k and the frames k - Wa, k - Wb of the two widest RANSAC windows. Each
// pair's pose (unit baseline) triangulates the track's depth in frame k, by the midpoint of the two
// rays; for every static point the two depths have the same ratio, |t_k_b| / |t_k_a|, which the
// median over the tracks estimates. A track whose log depth ratio is off that median by more than
// depth_check_sigma times its first-order standard deviation (bearing noise over the sine of each
// pair's rotation-compensated parallax, both rays noisy) is no fixed point of the scene: a
// T-junction, or a patch sliding along its epipolar line, which no two-view test can see.
int Tracker::depthConsistency(const std::vector<RelativePose>& window_pose, std::vector<Track>* tracks,
                              TrackedFrame* out) const {
  const std::size_t nw = options_.ransac_window_frames.size();
  if (!(options_.depth_check_sigma > 0) || nw < 2) return 0;
  // The two widest windows.
  std::size_t ia = 0, ib = 0;
  for (std::size_t w = 0; w < nw; ++w)
    if (options_.ransac_window_frames[w] > options_.ransac_window_frames[ib]) ib = w;
  ia = ib == 0 ? 1 : 0;
  for (std::size_t w = 0; w < nw; ++w)
    if (w != ib && options_.ransac_window_frames[w] > options_.ransac_window_frames[ia]) ia = w;
  const RelativePose& pa = window_pose[ia];
  const RelativePose& pb = window_pose[ib];
  if (!pa.ok || !pb.ok) return 0;
  const int Wa = options_.ransac_window_frames[ia], Wb = options_.ransac_window_frames[ib];
  const int N = TrackerOptions::kMaxHistory;
  const double min_sin = std::sin(options_.depth_check_min_parallax_deg * kDegToRad);
  const double sigma_theta = options_.bearing_noise_deg * kDegToRad;
  // Depth along f_k of the point seen as f_1 in frame 1, X_k = R_k_1 X_1 + t_k_1 (least squares of
  // lambda_k f_k - lambda_1 R f_1 = t). Returns false for parallax below the minimum or a point
  // behind either view.
  auto depth = [&](const RelativePose& p, const Eigen::Vector3d& f1, const Eigen::Vector3d& fk, double* log_d,
                   double* sin_par) {
    const Eigen::Vector3d g = p.R_2_1 * f1;
    const double c = fk.dot(g), s2 = 1 - c * c;
    if (!(s2 > min_sin * min_sin)) return false;
    const double ft = fk.dot(p.t_2_1), gt = g.dot(p.t_2_1);
    const double lk = (ft - c * gt) / s2, l1 = (c * ft - gt) / s2;
    if (!(lk > 0 && l1 > 0)) return false;
    *log_d = std::log(lk);
    *sin_par = std::sqrt(s2);
    return true;
  };
  struct Entry {
    std::size_t i;
    double r, sigma;
  };
  std::vector<Entry> e;
  for (std::size_t i = 0; i < tracks->size(); ++i) {
    const Track& t = (*tracks)[i];
    if (t.age <= Wb) continue;
    double la, lb, sa, sb;
    if (!depth(pa, t.history[std::size_t((frame_index_ - Wa) % N)], t.bearing, &la, &sa)) continue;
    if (!depth(pb, t.history[std::size_t((frame_index_ - Wb) % N)], t.bearing, &lb, &sb)) continue;
    e.push_back({i, la - lb, std::sqrt(2.0) * sigma_theta * std::sqrt(1 / (sa * sa) + 1 / (sb * sb))});
  }
  if (int(e.size()) < options_.ransac_min_points) return 0;
  std::vector<double> r(e.size());
  for (std::size_t k = 0; k < e.size(); ++k) r[k] = e[k].r;
  std::nth_element(r.begin(), r.begin() + std::ptrdiff_t(r.size() / 2), r.end());
  const double median = r[r.size() / 2];
  int n = 0;
  for (const Entry& x : e)
    if (std::abs(x.r - median) > options_.depth_check_sigma * x.sigma) {
      Track& t = (*tracks)[x.i];
      out->rejected.push_back({t.id, Eigen::Vector2d(t.px.x, t.px.y), RejectionStage::kDepth});
      t.age = -1;
      ++n;
    }
  return n;
}

Eigen::Matrix<double, 3, 2> Tracker::liftJacobian(const Eigen::Vector2d& px) const {
  // Central differences of the lift over one pixel; the model's math is used regardless of the band
  // (unproject writes the bearing wherever the model is defined).
  Eigen::Matrix<double, 3, 2> J;
  for (int a = 0; a < 2; ++a) {
    Eigen::Vector2d d = Eigen::Vector2d::Zero();
    d[a] = 0.5;
    Eigen::Vector3d fp, fm;
    camera_.unproject(px + d, &fp);
    camera_.unproject(px - d, &fm);
    J.col(a) = fp - fm;
  }
  return J;
}

// The reference patch of a new track: (2h+1)^2 samples at integer offsets around its (integer)
// detection pixel, normalised to zero mean and unit variance (so gain and offset changes of the
// image do not matter), their central-difference gradients and the inverse Gauss-Newton matrix of
// the inverse-compositional affine alignment below, which stays the same for the track's life.
bool Tracker::makeReference(const cv::Mat& image, Track* t) const {
  const int h = options_.ref_patch_half_px, P = 2 * h + 1;
  const int u0 = int(std::lround(t->px.x)), v0 = int(std::lround(t->px.y));
  if (u0 - h - 1 < 0 || v0 - h - 1 < 0 || u0 + h + 1 >= image.cols || v0 + h + 1 >= image.rows) return false;
  t->ref.resize(std::size_t(P) * P);
  t->ref_gx.resize(t->ref.size());
  t->ref_gy.resize(t->ref.size());
  double sum = 0, sum2 = 0;
  for (int y = -h; y <= h; ++y)
    for (int x = -h; x <= h; ++x) {
      const double I = image.at<std::uint8_t>(v0 + y, u0 + x);
      t->ref[std::size_t(y + h) * P + (x + h)] = float(I);
      sum += I;
      sum2 += I * I;
    }
  const double n = double(P) * P, mu = sum / n, var = sum2 / n - mu * mu;
  if (!(var > 1.0)) return false;  // flat patch: nothing to align
  const double sigma = std::sqrt(var);
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  for (int y = -h; y <= h; ++y)
    for (int x = -h; x <= h; ++x) {
      const std::size_t k = std::size_t(y + h) * P + (x + h);
      const double gx =
          0.5 * (double(image.at<std::uint8_t>(v0 + y, u0 + x + 1)) - image.at<std::uint8_t>(v0 + y, u0 + x - 1)) / sigma;
      const double gy =
          0.5 * (double(image.at<std::uint8_t>(v0 + y + 1, u0 + x)) - image.at<std::uint8_t>(v0 + y - 1, u0 + x)) / sigma;
      t->ref[k] = float((t->ref[k] - mu) / sigma);
      t->ref_gx[k] = float(gx);
      t->ref_gy[k] = float(gy);
      Eigen::Matrix<double, 6, 1> sd;
      sd << gx * x, gx * y, gy * x, gy * y, gx, gy;
      H.noalias() += sd * sd.transpose();
    }
  const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(H);
  // A corner constrains all six parameters; an edge or a blob leaves some directions weak.
  if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 1e-6 * ldlt.vectorD().maxCoeff())) return false;
  t->ref_H_inv = ldlt.solve(Eigen::Matrix<double, 6, 6>::Identity());
  t->J_f_px_ref = liftJacobian(Eigen::Vector2d(u0, v0));
  t->R_c0_cref = R_c0_ck_;
  t->A.setIdentity();
  t->A_rot.setIdentity();
  t->px = cv::Point2f(float(u0), float(v0));
  return true;
}

// Refines a track's KLT position against its reference patch with an affine warp x -> A x + p
// (x: offset in the reference patch, p: the track's pixel now), inverse-compositional Gauss-Newton
// on zero-mean, unit-variance samples (Baker & Matthews). The warp is seeded with the image map a
// pure camera rotation induces through the lens, A_rot = J_px_ray(f) R_now_ref J_f_px(ref) (on a PAL
// a yaw turns a patch about the image centre, a pitch changes its radial scale), times what the
// previous refinements found beyond it (perspective change from translation). Because the patch is
// always the one seen at detection, errors do not accumulate from frame to frame. The track ends
// when the alignment moves further than ref_max_correction_px from KLT's answer or its final
// normalised correlation is below ref_min_zncc (occlusion, appearance change, a T-junction
// sliding).
bool Tracker::refine(const cv::Mat& image, Track* t) const {
  const int h = options_.ref_patch_half_px, P = 2 * h + 1;
  const std::size_t n = std::size_t(P) * P;
  Eigen::Vector2d px;
  Eigen::Matrix<double, 2, 3> J_px_f;
  camera_.project(t->bearing, &px, &J_px_f);
  if (!J_px_f.allFinite()) return false;
  const Eigen::Matrix3d R_now_ref = R_c0_ck_.transpose() * t->R_c0_cref;
  const Eigen::Matrix2d A_rot = J_px_f * R_now_ref * t->J_f_px_ref;
  Eigen::Matrix2d A = A_rot * t->A_rot.inverse() * t->A;
  const Eigen::Vector2d p_klt(t->px.x, t->px.y);
  Eigen::Vector2d p = p_klt;
  thread_local std::vector<float> In;  // per worker thread: refine runs in parallel over tracks
  In.resize(n);
  double zncc = -1;
  for (int it = 0; it < options_.ref_max_iterations; ++it) {
    const double reach = h * (A.cwiseAbs().rowwise().sum().maxCoeff()) + 1;
    if (p.x() - reach < 0 || p.y() - reach < 0 || p.x() + reach >= image.cols - 1 || p.y() + reach >= image.rows - 1)
      return false;
    double sum = 0, sum2 = 0;
    for (int y = -h; y <= h; ++y)
      for (int x = -h; x <= h; ++x) {
        const double qx = p.x() + A(0, 0) * x + A(0, 1) * y, qy = p.y() + A(1, 0) * x + A(1, 1) * y;
        const int ix = int(std::floor(qx)), iy = int(std::floor(qy));
        const double ax = qx - ix, ay = qy - iy;
        const std::uint8_t* r0 = image.ptr<std::uint8_t>(iy) + ix;
        const std::uint8_t* r1 = image.ptr<std::uint8_t>(iy + 1) + ix;
        const double I = (1 - ay) * ((1 - ax) * r0[0] + ax * r0[1]) + ay * ((1 - ax) * r1[0] + ax * r1[1]);
        In[std::size_t(y + h) * P + (x + h)] = float(I);
        sum += I;
        sum2 += I * I;
      }
    const double mu = sum / double(n), var = sum2 / double(n) - mu * mu;
    if (!(var > 1e-6)) return false;
    const double inv_sigma = 1 / std::sqrt(var);
    Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
    double corr = 0;
    for (int y = -h; y <= h; ++y)
      for (int x = -h; x <= h; ++x) {
        const std::size_t k = std::size_t(y + h) * P + (x + h);
        const double i_n = (In[k] - mu) * inv_sigma;
        const double e = t->ref[k] - i_n;
        const double gx = t->ref_gx[k] * e, gy = t->ref_gy[k] * e;
        b[0] += gx * x;
        b[1] += gx * y;
        b[2] += gy * x;
        b[3] += gy * y;
        b[4] += gx;
        b[5] += gy;
        corr += t->ref[k] * i_n;
      }
    zncc = corr / double(n);
    const Eigen::Matrix<double, 6, 1> d = -t->ref_H_inv * b;
    // W <- W o W(d)^-1: A <- A M^-1, p <- p - A M^-1 dt with M = I + dA.
    Eigen::Matrix2d M;
    M << 1 + d[0], d[1], d[2], 1 + d[3];
    if (!(std::abs(M.determinant()) > 0.5)) return false;
    const Eigen::Matrix2d A_new = A * M.inverse();
    const Eigen::Vector2d step = A_new * Eigen::Vector2d(d[4], d[5]);
    A = A_new;
    p -= step;
    if ((p - p_klt).norm() > options_.ref_max_correction_px) return false;
    if (step.squaredNorm() < options_.ref_step_px * options_.ref_step_px) break;
  }
  if (zncc < options_.ref_min_zncc) return false;
  // The shape beyond the rotation's may only be a moderate perspective change.
  const Eigen::JacobiSVD<Eigen::Matrix2d> svd(A_rot.inverse() * A);
  if (svd.singularValues()[0] > 2 || svd.singularValues()[1] < 0.5) return false;
  Eigen::Vector3d f;
  if (!inMask(cv::Point2f(float(p.x()), float(p.y()))) || !camera_.unproject(p, &f)) return false;
  t->px = cv::Point2f(float(p.x()), float(p.y()));
  t->bearing = f;
  t->A = A;
  t->A_rot = A_rot;
  return true;
}

}  // namespace palsim::vio
