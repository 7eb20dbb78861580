// The VIO pipeline (overview in estimator.h).
#include "vio/estimator/estimator.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cmath>
#include <stdexcept>

#include "vio/backend/marginalization.h"
#include "vio/backend/visual_factor.h"
#include "vio/geometry/bearing.h"
#include "vio/geometry/relative_pose.h"
#include "vio/geometry/triangulation.h"
#include "vio/imu/imu_factor.h"

namespace palsim::vio {

namespace {

constexpr double kDeg = M_PI / 180;

double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

Eigen::Map<Eigen::Vector3d> posOf(double* pose) { return Eigen::Map<Eigen::Vector3d>(pose); }
Eigen::Map<Eigen::Quaterniond> rotOf(double* pose) { return Eigen::Map<Eigen::Quaterniond>(pose + 3); }
Eigen::Vector3d posOf(const double* pose) { return Eigen::Map<const Eigen::Vector3d>(pose); }
Eigen::Quaterniond rotOf(const double* pose) { return Eigen::Map<const Eigen::Quaterniond>(pose + 3); }

double yawOf(const Eigen::Matrix3d& R) { return std::atan2(R(1, 0), R(0, 0)); }

void check(bool ok, const std::string& field, const std::string& what) {
  if (!ok) throw std::invalid_argument("EstimatorOptions." + field + ": expected " + what);
}

}  // namespace

const char* toString(FrameStatus s) {
  switch (s) {
    case FrameStatus::kInitializing: return "initializing";
    case FrameStatus::kInitialized: return "initialized";
    case FrameStatus::kTracking: return "tracking";
    case FrameStatus::kFailed: return "failed";
    case FrameStatus::kSkipped: return "skipped";
  }
  return "?";
}

void EstimatorOptions::validate() const {
  tracker.validate();
  init.validate();
  imu_noise.validate();
  check(std::isfinite(g_norm) && g_norm > 0, "g_norm", "a positive number [m/s^2]");
  check(window_size >= 4 && window_size <= 50, "window_size", "an integer in [4, 50]");
  check(std::isfinite(gyro_saturation_radps) && gyro_saturation_radps >= 0, "gyro_saturation_radps", ">= 0 [rad/s] (0 = not known)");
  check(std::isfinite(accel_saturation_mps2) && accel_saturation_mps2 >= 0, "accel_saturation_mps2", ">= 0 [m/s^2] (0 = not known)");
  check(std::isfinite(saturated_imu_weight) && saturated_imu_weight > 0 && saturated_imu_weight <= 1, "saturated_imu_weight", "in (0, 1]");
  check(std::isfinite(backend_rate_hz) && backend_rate_hz >= 0, "backend_rate_hz", ">= 0 [Hz] (0 = every frame)");
  check(std::isfinite(keyframe_parallax_deg) && keyframe_parallax_deg >= 0, "keyframe_parallax_deg", ">= 0 [deg]");
  check(keyframe_min_common >= 0, "keyframe_min_common", ">= 0");
  check(std::isfinite(init_keyframe_spacing_s) && init_keyframe_spacing_s >= 0, "init_keyframe_spacing_s", ">= 0 [s]");
  check(std::isfinite(bearing_sigma_deg) && bearing_sigma_deg > 0, "bearing_sigma_deg", "> 0 [deg]");
  check(std::isfinite(loss_scale_sigma) && loss_scale_sigma > 0, "loss_scale_sigma", "> 0");
  check(max_iterations >= 1 && max_iterations <= 1000, "max_iterations", "an integer in [1, 1000]");
  check(init_max_iterations >= 1 && init_max_iterations <= 1000, "init_max_iterations", "an integer in [1, 1000]");
  check(std::isfinite(repropagate_threshold_rad) && repropagate_threshold_rad > 0, "repropagate_threshold_rad", "> 0 [rad]");
  check(std::isfinite(triangulation_min_parallax_deg) && triangulation_min_parallax_deg >= 0,
        "triangulation_min_parallax_deg", ">= 0 [deg]");
  check(std::isfinite(outlier_threshold_deg) && outlier_threshold_deg > 0, "outlier_threshold_deg", "> 0 [deg]");
  check(std::isfinite(min_depth_m) && min_depth_m > 0 && std::isfinite(max_depth_m) && max_depth_m > min_depth_m,
        "min_depth_m/max_depth_m", "0 < min_depth_m < max_depth_m");
  check(max_acc_bias > 0 && max_gyro_bias > 0 && max_speed > 0 && max_jump_m > 0 && max_jump_deg > 0,
        "max_acc_bias/max_gyro_bias/max_speed/max_jump_m/max_jump_deg", "positive bounds");
  check(min_landmarks >= 0, "min_landmarks", ">= 0");
  check(std::isfinite(max_td_change_s) && max_td_change_s > 0 && max_td_change_s <= 1, "max_td_change_s",
        "in (0, 1] [s]");
  check(std::isfinite(extrinsic_rotation_min_excitation) && extrinsic_rotation_min_excitation > 0,
        "extrinsic_rotation_min_excitation", "> 0");
}

struct Estimator::Prior {
  MarginalPrior prior;
};

Estimator::Estimator(const camera::Camera& camera, const Eigen::Isometry3d& T_body_cam, double td_s,
                     const EstimatorOptions& options)
    : camera_(camera),
      options_((options.validate(), options)),
      tracker_(camera, options.tracker,
               options.calibrate_extrinsic_rotation ? std::nullopt
                                                    : std::optional<CameraImuLink>(CameraImuLink{T_body_cam.rotation(), td_s})),
      td0_(td_s),
      prior_(std::make_unique<Prior>()),
      pose_manifold_(std::make_unique<PoseManifold>()) {
  Eigen::Map<Eigen::Vector3d>{ex_} = T_body_cam.translation();
  Eigen::Map<Eigen::Quaterniond>(ex_ + 3) = Eigen::Quaterniond(T_body_cam.rotation()).normalized();
  td_[0] = td_s;
  rotation_calibrated_ = !options_.calibrate_extrinsic_rotation;
}

Estimator::~Estimator() = default;

void Estimator::addImu(const ImuSample& s) {
  addImuBackend(s);
  addImuFrontend(s);
}

Estimator::Frame* Estimator::frameById(std::int64_t id) {
  for (auto& f : window_)
    if (f->id == id) return f.get();
  return nullptr;
}

Eigen::Isometry3d Estimator::T_world_cam(const Frame& f) const {
  Eigen::Isometry3d T_wb = Eigen::Isometry3d::Identity(), T_bc = Eigen::Isometry3d::Identity();
  T_wb.linear() = rotOf(f.pose).toRotationMatrix();
  T_wb.translation() = posOf(f.pose);
  T_bc.linear() = rotOf(ex_).toRotationMatrix();
  T_bc.translation() = posOf(ex_);
  return T_wb * T_bc;
}

FrameResult Estimator::addImage(std::int64_t t_ns, const cv::Mat& image) {
  const auto t_start = std::chrono::steady_clock::now();
  TrackedFrame tf = tracker_.track(t_ns, image);
  return addTracked(std::move(tf), msSince(t_start));
}

void Estimator::addImuFrontend(const ImuSample& s) {
  io::ImuSample t;
  t.t_ns = s.t_ns;
  t.gyro_radps = s.gyr;
  t.accel_mps2 = s.acc;
  tracker_.addImu(t);
}

void Estimator::addImuBackend(const ImuSample& s) { imu_.push_back(s); }

FrameResult Estimator::addTracked(TrackedFrame tf, double frontend_ms) {
  const auto t_back = std::chrono::steady_clock::now();
  const std::int64_t t_ns = tf.t_ns;
  FrameResult out;
  out.t_ns = t_ns;
  // A frame's state lives at t_ns + the time offset estimated when it came (as VINS-Mono): its
  // observations are then moved along their bearing rate by (td - td0) only, a few ms at most.
  const double frame_td0 = options_.estimate_td ? td_[0] : td0_;
  out.t_imu_ns = t_ns + std::llround(frame_td0 * 1e9);
  out.td_s = td_[0];
  out.q_body_cam = rotOf(ex_);
  out.p_body_cam = posOf(ex_);
  out.extrinsic_rotation_calibrated = rotation_calibrated_;
  out.timing.frontend_ms = frontend_ms;
  const std::int64_t prev_image_t_ns = prev_image_t_ns_;
  prev_image_t_ns_ = t_ns;
  if (options_.backend_rate_hz > 0) {
    bool send = false;
    if (rate_ref_t_ns_ < 0) {
      rate_ref_t_ns_ = t_ns;
    } else {
      const double span_s = 1e-9 * double(t_ns - rate_ref_t_ns_);
      const double rate = double(rate_count_) / span_s;
      if (span_s > 0 && std::round(rate) <= options_.backend_rate_hz) {
        send = true;
        if (std::abs(rate - options_.backend_rate_hz) < 0.01 * options_.backend_rate_hz) {
          rate_ref_t_ns_ = t_ns;
          rate_count_ = 0;
        }
        ++rate_count_;
      }
    }
    if (!send) {
      out.status = FrameStatus::kSkipped;
      out.message = "skipped: not sent to the back end (backend_rate_hz)";
      out.timing.backend_ms = msSince(t_back);
      out.timing.total_ms = out.timing.frontend_ms + out.timing.backend_ms;
      return out;
    }
  }

  auto frame = std::make_unique<Frame>();
  frame->id = next_frame_id_++;
  frame->t_ns = t_ns;
  frame->t_imu_ns = out.t_imu_ns;
  frame->td0 = frame_td0;
  const Eigen::Vector3d g_w(0, 0, -options_.g_norm);
  if (!window_.empty()) {
    const Frame& prev = *window_.back();
    const Eigen::Vector3d b_a(prev.sb + 3), b_g(prev.sb + 6);
    auto pre = std::make_shared<Preintegration>(b_a, b_g, options_.imu_noise);
    if (!pre->integrate(imu_, prev.t_imu_ns, frame->t_imu_ns)) {
      // The IMU does not cover the interval: nothing can bridge it; start again from this frame.
      const bool was = initialized_;
      reset();
      out.status = was ? FrameStatus::kFailed : FrameStatus::kInitializing;
      out.message = "no IMU samples cover the interval since the previous frame";
    } else if (pre->numSteps() < 2) {
      // One integration step, between two samples around an IMU gap: its covariance is singular
      // (position and velocity driven by the same noise), so it cannot weigh a factor. The frame is
      // left out; the next one integrates from the previous window frame over the samples that come.
      out.status = FrameStatus::kSkipped;
      out.message = "skipped: fewer than 2 IMU samples since the previous window frame (IMU gap)";
      out.timing.backend_ms = msSince(t_back);
      out.timing.total_ms = out.timing.frontend_ms + out.timing.backend_ms;
      return out;
    } else {
      frame->imu = pre;
      frame->clipped = clippedSamples(prev.t_imu_ns, frame->t_imu_ns);
      std::copy(prev.sb, prev.sb + 9, frame->sb);
      if (initialized_) {
        const double dt = pre->dtS();
        const Eigen::Quaterniond q_i = rotOf(prev.pose);
        const Eigen::Vector3d p_i = posOf(prev.pose), v_i(prev.sb);
        posOf(frame->pose) = p_i + v_i * dt + 0.5 * g_w * dt * dt + q_i * pre->deltaP(b_a, b_g);
        Eigen::Map<Eigen::Vector3d>(frame->sb) = v_i + g_w * dt + q_i * pre->deltaV(b_a, b_g);
        rotOf(frame->pose) = (q_i * pre->deltaQ(b_g)).normalized();
      } else {
        std::copy(prev.pose, prev.pose + 7, frame->pose);
      }
    }
  }
  // The bearing rate of an observation (for the time offset): the front end gives the backward
  // difference over the last frame interval; when the next image tracks the feature again, the
  // previous window frame's observation gets the central difference over both intervals (second-
  // order accurate), or, for a feature new in it, the forward difference (it had none).
  const Frame* prev_frame = window_.empty() ? nullptr : window_.back().get();
  const bool consecutive = prev_frame && prev_frame->t_ns == prev_image_t_ns;
  const double dt_img_s = 1e-9 * double(t_ns - prev_image_t_ns);
  window_.push_back(std::move(frame));
  const Frame& cur = *window_.back();
  for (const Feature& f : tf.features) {
    ++out.features;
    out.features_neg += f.bearing.z() < 0;
    if (ignored_.count(f.id)) continue;
    Landmark& lm = landmarks_[f.id];
    const bool tracked = f.age >= 2 && prev_image_t_ns >= 0;
    if (tracked && consecutive && !lm.obs.empty() && lm.obs.back().frame_id == prev_frame->id) {
      Observation& last = lm.obs.back();
      last.fdot = last.dt > 0 ? (last.fdot * last.dt + f.bearing_velocity * dt_img_s) / (last.dt + dt_img_s)
                              : Eigen::Vector3d(f.bearing_velocity);
      last.dt = last.dt + dt_img_s;
    }
    lm.obs.push_back({cur.id, f.bearing, f.bearing_velocity, tracked ? dt_img_s : 0.0});
  }

  const FrameResult prev_out = last_good_;
  if (!initialized_) {
    // The window must span window_size keyframe intervals. With frame times that are an exact
    // multiple of the spacing apart, the window can lock into a cycle that keeps it just short of
    // that (the newest frame follows the last keyframe by less than one interval, and at one
    // interval the oldest goes): once the window has been full for that long a time without
    // reaching the span, the attempt is made anyway.
    const double span_s =
        window_.empty() ? 0 : 1e-9 * double(window_.back()->t_imu_ns - window_.front()->t_imu_ns);
    const double need_s = 0.999 * options_.window_size * options_.init_keyframe_spacing_s;
    if (int(window_.size()) < options_.window_size + 1 || span_s >= need_s) full_since_ns_ = -1;
    else if (full_since_ns_ < 0) full_since_ns_ = window_.back()->t_imu_ns;
    const bool locked = full_since_ns_ >= 0 && 1e-9 * double(window_.back()->t_imu_ns - full_since_ns_) >= need_s;
    if (!rotation_calibrated_) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "extrinsic rotation not calibrated yet: %zu rotation pairs, excitation %.3f (needs %d, %.3f)",
                    rotation_pairs_.size(), rotation_excitation_, options_.window_size,
                    options_.extrinsic_rotation_min_excitation);
      out.message = buf;
    }
    if (rotation_calibrated_ && int(window_.size()) == options_.window_size + 1 &&
        (span_s >= need_s || locked)) {
      const auto t_init = std::chrono::steady_clock::now();
      const bool ok = tryInitialize(&out);
      out.timing.init_ms = msSince(t_init);
      if (ok) {
        out.status = FrameStatus::kInitialized;
        fillState(&out);
      }
    }
  } else {
    triangulateNew();
    const auto t_solve = std::chrono::steady_clock::now();
    optimize(options_.max_iterations);
    out.timing.solve_ms = msSince(t_solve);
    removeOutliers();
    out.status = FrameStatus::kTracking;
    fillState(&out);
    const std::string why = detectFailure(prev_out);
    if (!why.empty()) {
      out.status = FrameStatus::kFailed;
      out.message = why;
      out.has_state = false;
      reset();
    }
  }
  if (out.has_state) {
    last_good_ = out;
    have_last_good_ = true;
  }
  if (int(window_.size()) == options_.window_size + 1) {
    const auto t_marg = std::chrono::steady_clock::now();
    int common = 0;
    const double parallax = secondNewestParallaxDeg(&common);
    out.keyframe = parallax >= options_.keyframe_parallax_deg || common < options_.keyframe_min_common;
    if (!initialized_) {
      // The initialization window spans window_size keyframe intervals of at least this much time:
      // the visual-inertial alignment needs the accelerations of a longer stretch than 11 frames.
      const std::size_t n = window_.size();
      const double dt_s = 1e-9 * double(window_[n - 2]->t_imu_ns - window_[n - 3]->t_imu_ns);
      out.keyframe = out.keyframe && dt_s >= options_.init_keyframe_spacing_s;
      if (out.keyframe && !rotation_calibrated_) addRotationPair(*window_[n - 3], *window_[n - 2]);
    }
    if (out.keyframe)
      marginalizeOldest();
    else
      dropSecondNewest();
    out.timing.marginalize_ms = msSince(t_marg);
  }
  // Keep the IMU from the window's oldest frame (and from the last good pose while a
  // re-initialization that should continue from it is pending).
  std::int64_t keep_from = window_.empty() ? out.t_imu_ns : window_.front()->t_imu_ns;
  if (place_on_last_good_ && have_last_good_) keep_from = std::min(keep_from, last_good_.t_imu_ns);
  std::size_t drop = 0;
  while (drop + 1 < imu_.size() && imu_[drop + 1].t_ns <= keep_from) ++drop;
  if (drop > 0) imu_.erase(imu_.begin(), imu_.begin() + std::ptrdiff_t(drop));

  for (const auto& [id, lm] : landmarks_) out.landmarks += lm.has_depth && lm.obs.size() >= 2;
  out.timing.backend_ms = msSince(t_back);
  out.timing.total_ms = out.timing.frontend_ms + out.timing.backend_ms;
  return out;
}

bool Estimator::tryInitialize(FrameResult* out) {
  std::vector<InitFrame> frames;
  frames.reserve(window_.size());
  for (const auto& f : window_) {
    InitFrame in;
    in.t_imu_ns = f->t_imu_ns;
    in.imu = f->imu;
    frames.push_back(std::move(in));
  }
  for (const auto& [id, lm] : landmarks_)
    for (const Observation& o : lm.obs)
      for (std::size_t k = 0; k < window_.size(); ++k)
        if (window_[k]->id == o.frame_id) frames[k].features.emplace_back(id, o.f);
  const Eigen::Matrix3d R_bc = rotOf(ex_).toRotationMatrix();
  InitOptions init = options_.init;
  init.g_norm = options_.g_norm;  // one |g| for the whole estimator
  const InitResult r = initialize(frames, R_bc, posOf(ex_), init);
  if (!r.ok) {
    out->message = "initialization: " + r.reason;
    return false;
  }
  // Continue the trajectory from the last good pose after a failure: dead-reckon it to the new
  // window's first frame with the IMU and put the new world's origin and yaw there.
  Eigen::Matrix3d R_fix = Eigen::Matrix3d::Identity();
  Eigen::Vector3d p_from = r.p_world_body[0], p_to = r.p_world_body[0];
  if (place_on_last_good_ && have_last_good_) {
    Preintegration pre(last_good_.b_a, last_good_.b_g, options_.imu_noise);
    if (pre.integrate(imu_, last_good_.t_imu_ns, window_.front()->t_imu_ns)) {
      const double dt = pre.dtS();
      const Eigen::Vector3d g_w(0, 0, -options_.g_norm);
      const Eigen::Quaterniond q0 = last_good_.q_world_body;
      const Eigen::Vector3d p_pred = last_good_.p_world_body + last_good_.v_world * dt + 0.5 * g_w * dt * dt +
                                     q0 * pre.deltaP(last_good_.b_a, last_good_.b_g);
      const Eigen::Quaterniond q_pred = q0 * pre.deltaQ(last_good_.b_g);
      const double yaw = yawOf(q_pred.toRotationMatrix()) - yawOf(r.q_world_body[0].toRotationMatrix());
      R_fix = Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
      p_to = p_pred;
    }
  }
  place_on_last_good_ = false;
  const Eigen::Quaterniond q_fix(R_fix);
  for (std::size_t k = 0; k < window_.size(); ++k) {
    Frame& f = *window_[k];
    posOf(f.pose) = R_fix * (r.p_world_body[k] - p_from) + p_to;
    rotOf(f.pose) = (q_fix * r.q_world_body[k]).normalized();
    Eigen::Map<Eigen::Vector3d>(f.sb) = R_fix * r.v_world[k];
    Eigen::Map<Eigen::Vector3d>(f.sb + 3) = r.b_a;
    Eigen::Map<Eigen::Vector3d>(f.sb + 6) = r.b_g;
    if (f.imu) f.imu->repropagate(r.b_a, r.b_g);
  }
  for (auto& [id, lm] : landmarks_) {
    lm.has_depth = false;
    const auto it = r.landmarks_world.find(id);
    if (it == r.landmarks_world.end()) continue;
    const Frame* anchor = frameById(lm.obs.front().frame_id);
    if (!anchor) continue;
    const Eigen::Vector3d X_w = R_fix * (it->second - p_from) + p_to;
    const Eigen::Vector3d X_c = T_world_cam(*anchor).inverse() * X_w;
    if (X_c.dot(lm.obs.front().f) <= 0) continue;
    lm.inv_depth = 1.0 / X_c.norm();
    lm.has_depth = true;
  }
  InitRecord rec;
  rec.index = int(init_records_.size());
  for (const auto& f : window_) {
    InitRecord::Row row;
    row.t_ns = f->t_ns;
    row.t_imu_ns = f->t_imu_ns;
    row.q_world_body = rotOf(f->pose);
    row.p_world_body = posOf(f->pose);
    row.v_world = Eigen::Vector3d(f->sb);
    row.b_a = Eigen::Vector3d(f->sb + 3);
    row.b_g = Eigen::Vector3d(f->sb + 6);
    rec.rows.push_back(row);
  }
  init_records_.push_back(std::move(rec));
  initialized_ = true;
  triangulateNew();
  optimize(options_.init_max_iterations);
  removeOutliers();
  return true;
}

void Estimator::triangulateNew() {
  const double min_par = options_.triangulation_min_parallax_deg * kDeg;
  std::map<std::int64_t, Eigen::Isometry3d> T_cw;
  for (const auto& f : window_) T_cw[f->id] = T_world_cam(*f).inverse();
  for (auto& [id, lm] : landmarks_) {
    if (lm.has_depth || lm.obs.size() < 2) continue;
    std::vector<TriangulationView> views;
    views.reserve(lm.obs.size());
    for (const Observation& o : lm.obs) {
      const auto it = T_cw.find(o.frame_id);
      if (it == T_cw.end()) continue;
      views.push_back({it->second.linear(), it->second.translation(), o.f});
    }
    if (views.size() < 2) continue;
    const std::optional<Eigen::Vector3d> X = triangulate(views, min_par);
    if (!X) continue;
    const Eigen::Vector3d X_c = T_cw.at(lm.obs.front().frame_id) * *X;
    const double d = X_c.norm();
    if (!(d >= options_.min_depth_m && d <= options_.max_depth_m)) continue;
    lm.inv_depth = 1.0 / d;
    lm.has_depth = true;
  }
}

void Estimator::optimize(int max_iterations) {
  // Intervals whose start frame's gyro bias moved too far from their linearization point are
  // re-integrated (the first-order bias correction holds near it only).
  for (std::size_t k = 1; k < window_.size(); ++k) {
    Frame& a = *window_[k - 1];
    Frame& b = *window_[k];
    const Eigen::Vector3d b_a(a.sb + 3), b_g(a.sb + 6);
    if (b.imu && b.imu->needsRepropagation(b_a, b_g, options_.repropagate_threshold_rad)) b.imu->repropagate(b_a, b_g);
  }
  ceres::Problem::Options po;
  po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;  // one loss for all bearing factors
  // The blocks and factors are built here from the window's own state, not from a user: Ceres's
  // per-block consistency checks (a third of the problem's construction time) are left out.
  po.disable_all_safety_checks = true;
  ceres::Problem problem(po);
  const ceres::CauchyLoss loss(options_.loss_scale_sigma);
  ceres::ScaledLoss saturated(nullptr, options_.saturated_imu_weight, ceres::DO_NOT_TAKE_OWNERSHIP);
  // No explicit elimination ordering: Ceres's ParameterBlockOrdering sorts a group by block address,
  // which differs between runs and would change the order of floating-point sums in the Schur
  // complement (results no longer byte-identical); Ceres's own ordering follows insertion order.
  for (auto& f : window_) {
    problem.AddParameterBlock(f->pose, 7, pose_manifold_.get());
    problem.AddParameterBlock(f->sb, 9);
  }
  problem.AddParameterBlock(ex_, 7, pose_manifold_.get());
  problem.AddParameterBlock(td_, 1);
  if (!options_.estimate_extrinsic && !options_.calibrate_extrinsic_rotation) problem.SetParameterBlockConstant(ex_);
  if (!options_.estimate_td) {
    problem.SetParameterBlockConstant(td_);
  } else {
    problem.SetParameterLowerBound(td_, 0, td0_ - options_.max_td_change_s);
    problem.SetParameterUpperBound(td_, 0, td0_ + options_.max_td_change_s);
  }
  if (!prior_->prior.empty())
    problem.AddResidualBlock(new PriorFactor(prior_->prior), nullptr, prior_->prior.blocks);
  const Eigen::Vector3d g_w(0, 0, -options_.g_norm);
  for (std::size_t k = 1; k < window_.size(); ++k) {
    Frame& a = *window_[k - 1];
    Frame& b = *window_[k];
    if (!b.imu) continue;
    problem.AddResidualBlock(new ImuFactor(b.imu.get(), g_w), b.clipped > 0 ? &saturated : nullptr, a.pose, a.sb,
                             b.pose, b.sb);
  }
  const double sigma = options_.bearing_sigma_deg * kDeg;
  for (auto& [id, lm] : landmarks_) {
    if (!lm.has_depth || lm.obs.size() < 2) continue;
    Frame* anchor = frameById(lm.obs.front().frame_id);
    const Observation& oa = lm.obs.front();
    for (std::size_t j = 1; j < lm.obs.size(); ++j) {
      Frame* fj = frameById(lm.obs[j].frame_id);
      problem.AddResidualBlock(
          BearingResidual::create(oa.f, lm.obs[j].f, oa.fdot, lm.obs[j].fdot, anchor->td0, fj->td0, sigma),
          const_cast<ceres::CauchyLoss*>(&loss), anchor->pose, fj->pose, ex_, &lm.inv_depth, td_);
    }
  }
  // The gauge (position, yaw) is free: remember the oldest frame's, put it back afterwards.
  Frame& f0 = *window_.front();
  const Eigen::Vector3d p0_before = posOf(f0.pose);
  const double yaw0_before = yawOf(rotOf(f0.pose).toRotationMatrix());

  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_SCHUR;
  so.trust_region_strategy_type = ceres::DOGLEG;
  so.max_num_iterations = max_iterations;
  so.num_threads = 1;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  ceres::Solve(so, &problem, &summary);

  const Eigen::Vector3d p0_after = posOf(f0.pose);
  const double dyaw = yaw0_before - yawOf(rotOf(f0.pose).toRotationMatrix());
  const Eigen::Matrix3d Rz = Eigen::AngleAxisd(dyaw, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Quaterniond qz(Rz);
  for (auto& f : window_) {
    posOf(f->pose) = Rz * (posOf(f->pose) - p0_after) + p0_before;
    rotOf(f->pose) = (qz * rotOf(f->pose)).normalized();
    Eigen::Map<Eigen::Vector3d>(f->sb) = Rz * Eigen::Vector3d(f->sb);
  }
}

void Estimator::removeOutliers() {
  std::map<std::int64_t, Eigen::Isometry3d> T_wc;
  for (const auto& f : window_) T_wc[f->id] = T_world_cam(*f);
  const double thr = options_.outlier_threshold_deg * kDeg;
  for (auto it = landmarks_.begin(); it != landmarks_.end();) {
    Landmark& lm = it->second;
    bool bad = false;
    if (lm.has_depth) {
      const double d = lm.inv_depth > 0 ? 1.0 / lm.inv_depth : -1;
      if (!(d >= options_.min_depth_m && d <= options_.max_depth_m)) {
        bad = true;
      } else {
        const Eigen::Vector3d X_w = T_wc.at(lm.obs.front().frame_id) * (lm.obs.front().f * d);
        for (std::size_t j = 1; j < lm.obs.size() && !bad; ++j) {
          const Eigen::Vector3d X_c = T_wc.at(lm.obs[j].frame_id).inverse() * X_w;
          bad = angleRad(X_c, lm.obs[j].f) > thr;
        }
      }
    }
    if (bad) {
      ignored_[it->first] = true;
      it = landmarks_.erase(it);
    } else {
      ++it;
    }
  }
}

int Estimator::clippedSamples(std::int64_t t0_ns, std::int64_t t1_ns) const {
  const double g = 0.999 * options_.gyro_saturation_radps, a = 0.999 * options_.accel_saturation_mps2;
  if (!(g > 0) && !(a > 0)) return 0;
  int n = 0;
  for (const ImuSample& s : imu_) {
    if (s.t_ns < t0_ns || s.t_ns > t1_ns) continue;
    n += (g > 0 && s.gyr.cwiseAbs().maxCoeff() >= g) || (a > 0 && s.acc.cwiseAbs().maxCoeff() >= a);
  }
  return n;
}

std::string Estimator::detectFailure(const FrameResult& prev) const {
  std::string why = detectFailureReason(prev);
  if (why.empty()) return why;
  int clipped = 0;
  for (const auto& f : window_) clipped += f->clipped;
  if (clipped > 0) why += "; the IMU was saturated (" + std::to_string(clipped) + " clipped samples in the window)";
  return why;
}

std::string Estimator::detectFailureReason(const FrameResult& prev) const {
  const Frame& f = *window_.back();
  const Eigen::Vector3d v(f.sb), b_a(f.sb + 3), b_g(f.sb + 6);
  char buf[160];
  if (b_a.norm() > options_.max_acc_bias) {
    std::snprintf(buf, sizeof buf, "accelerometer bias %.3f m/s^2 > max_acc_bias", b_a.norm());
    return buf;
  }
  if (b_g.norm() > options_.max_gyro_bias) {
    std::snprintf(buf, sizeof buf, "gyroscope bias %.3f rad/s > max_gyro_bias", b_g.norm());
    return buf;
  }
  if (v.norm() > options_.max_speed) {
    std::snprintf(buf, sizeof buf, "speed %.2f m/s > max_speed", v.norm());
    return buf;
  }
  int n = 0;
  for (const auto& [id, lm] : landmarks_) n += lm.has_depth && lm.obs.size() >= 2;
  if (n < options_.min_landmarks) {
    std::snprintf(buf, sizeof buf, "%d landmarks in the window < min_landmarks", n);
    return buf;
  }
  if (prev.has_state && prev.status != FrameStatus::kFailed) {
    const double jump = (posOf(f.pose) - prev.p_world_body).norm();
    if (jump > options_.max_jump_m) {
      std::snprintf(buf, sizeof buf, "position jump %.3f m > max_jump_m", jump);
      return buf;
    }
    if (f.imu) {
      const Eigen::Quaterniond q_pred = prev.q_world_body * f.imu->deltaQ(b_g);
      const double ang = q_pred.angularDistance(rotOf(f.pose)) / kDeg;
      if (ang > options_.max_jump_deg) {
        std::snprintf(buf, sizeof buf, "orientation jump %.1f deg > max_jump_deg", ang);
        return buf;
      }
    }
  }
  return "";
}

double Estimator::secondNewestParallaxDeg(int* common) const {
  const std::size_t n = window_.size();
  const Frame& a = *window_[n - 3];
  const Frame& b = *window_[n - 2];
  Eigen::Matrix3d R_b_a;  // camera a -> camera b
  const Eigen::Matrix3d R_bc = rotOf(ex_).toRotationMatrix();
  if (initialized_) {
    R_b_a = (rotOf(b.pose).toRotationMatrix() * R_bc).transpose() * (rotOf(a.pose).toRotationMatrix() * R_bc);
  } else {
    const Eigen::Matrix3d R_ba_bb = b.imu ? b.imu->deltaQ(Eigen::Vector3d(b.sb + 6)).toRotationMatrix()
                                          : Eigen::Matrix3d::Identity();
    R_b_a = (R_bc.transpose() * R_ba_bb * R_bc).transpose();
  }
  double sum = 0;
  int k = 0;
  for (const auto& [id, lm] : landmarks_) {
    const Eigen::Vector3d* fa = nullptr;
    const Eigen::Vector3d* fb = nullptr;
    for (const Observation& o : lm.obs) {
      if (o.frame_id == a.id) fa = &o.f;
      if (o.frame_id == b.id) fb = &o.f;
    }
    if (!fa || !fb) continue;
    sum += parallaxRad(*fa, *fb, R_b_a);
    ++k;
  }
  *common = k;
  return k > 0 ? sum / k / kDeg : 0.0;
}

void Estimator::blockLayout(std::map<const double*, const ceres::Manifold*>* manifold_of,
                            std::map<const double*, int>* size_of) const {
  for (const auto& f : window_) {
    (*manifold_of)[f->pose] = pose_manifold_.get();
    (*size_of)[f->pose] = 7;
    (*size_of)[f->sb] = 9;
  }
  (*manifold_of)[ex_] = pose_manifold_.get();
  (*size_of)[ex_] = 7;
  (*size_of)[td_] = 1;
}

// The landmark's anchor (obs[0], in the camera T_wc_anchor) is about to go: its depth moves to the
// next observation's camera, if the point is in front of it and not too near.
void Estimator::reanchor(Landmark* lm, const Eigen::Isometry3d& T_wc_anchor) {
  if (!lm->has_depth) return;
  const Eigen::Vector3d X_w = T_wc_anchor * (lm->obs.front().f / lm->inv_depth);
  const Frame* na = frameById(lm->obs[1].frame_id);
  const Eigen::Vector3d X_c = T_world_cam(*na).inverse() * X_w;
  lm->has_depth = X_c.dot(lm->obs[1].f) > 0 && X_c.norm() >= options_.min_depth_m;
  if (lm->has_depth) lm->inv_depth = 1.0 / X_c.norm();
}

void Estimator::marginalizeOldest() {
  Frame& f0 = *window_[0];
  Frame& f1 = *window_[1];
  if (initialized_) {
    std::vector<std::unique_ptr<ceres::CostFunction>> costs;
    std::vector<std::unique_ptr<ceres::LossFunction>> losses;
    std::vector<MarginalFactor> factors;
    std::map<const double*, const ceres::Manifold*> manifold_of;
    std::map<const double*, int> size_of;
    blockLayout(&manifold_of, &size_of);
    if (!prior_->prior.empty()) {
      costs.push_back(std::make_unique<PriorFactor>(prior_->prior));
      MarginalFactor mf{costs.back().get(), nullptr, prior_->prior.blocks, {}};
      for (std::size_t k = 0; k < mf.blocks.size(); ++k)
        if (mf.blocks[k] == f0.pose || mf.blocks[k] == f0.sb) mf.remove.push_back(int(k));
      factors.push_back(std::move(mf));
    }
    const Eigen::Vector3d g_w(0, 0, -options_.g_norm);
    if (f1.imu) {
      costs.push_back(std::make_unique<ImuFactor>(f1.imu.get(), g_w));
      ceres::LossFunction* l = nullptr;
      if (f1.clipped > 0) {
        losses.push_back(std::make_unique<ceres::ScaledLoss>(nullptr, options_.saturated_imu_weight, ceres::TAKE_OWNERSHIP));
        l = losses.back().get();
      }
      factors.push_back({costs.back().get(), l, {f0.pose, f0.sb, f1.pose, f1.sb}, {0, 1}});
    }
    const double sigma = options_.bearing_sigma_deg * kDeg;
    for (auto& [id, lm] : landmarks_) {
      if (!lm.has_depth || lm.obs.size() < 2 || lm.obs.front().frame_id != f0.id) continue;
      size_of[&lm.inv_depth] = 1;
      const Observation& oa = lm.obs.front();
      for (std::size_t j = 1; j < lm.obs.size(); ++j) {
        Frame* fj = frameById(lm.obs[j].frame_id);
        costs.emplace_back(
            BearingResidual::create(oa.f, lm.obs[j].f, oa.fdot, lm.obs[j].fdot, f0.td0, fj->td0, sigma));
        losses.push_back(std::make_unique<ceres::CauchyLoss>(options_.loss_scale_sigma));
        factors.push_back({costs.back().get(), losses.back().get(), {f0.pose, fj->pose, ex_, &lm.inv_depth, td_}, {0, 3}});
      }
    }
    prior_->prior = marginalize(factors, manifold_of, size_of);
  }
  // Landmarks anchored in the removed frame move to their next observation.
  const Eigen::Isometry3d T_wc0 = T_world_cam(f0);
  for (auto it = landmarks_.begin(); it != landmarks_.end();) {
    Landmark& lm = it->second;
    if (lm.obs.front().frame_id != f0.id) {
      ++it;
      continue;
    }
    if (lm.obs.size() < 2) {
      it = landmarks_.erase(it);
      continue;
    }
    reanchor(&lm, T_wc0);
    lm.obs.erase(lm.obs.begin());
    ++it;
  }
  f1.imu.reset();
  window_.pop_front();
}

void Estimator::dropSecondNewest() {
  const std::size_t n = window_.size();
  Frame& b = *window_[n - 3];
  Frame& s = *window_[n - 2];
  Frame& nw = *window_[n - 1];
  if (initialized_ && (prior_->prior.involves(s.pose) || prior_->prior.involves(s.sb))) {
    std::map<const double*, const ceres::Manifold*> manifold_of;
    std::map<const double*, int> size_of;
    blockLayout(&manifold_of, &size_of);
    PriorFactor pf(prior_->prior);
    MarginalFactor mf{&pf, nullptr, prior_->prior.blocks, {}};
    for (std::size_t k = 0; k < mf.blocks.size(); ++k)
      if (mf.blocks[k] == s.pose || mf.blocks[k] == s.sb) mf.remove.push_back(int(k));
    prior_->prior = marginalize({mf}, manifold_of, size_of);
  }
  // The newest frame's IMU interval now starts at b.
  if (nw.imu && s.imu) {
    auto pre = std::make_shared<Preintegration>(s.imu->linearizedBa(), s.imu->linearizedBg(), options_.imu_noise);
    if (pre->integrate(imu_, b.t_imu_ns, nw.t_imu_ns)) {
      nw.imu = pre;
      nw.clipped = clippedSamples(b.t_imu_ns, nw.t_imu_ns);
    }
  }
  const Eigen::Isometry3d T_wcs = T_world_cam(s);
  for (auto it = landmarks_.begin(); it != landmarks_.end();) {
    Landmark& lm = it->second;
    auto o = std::find_if(lm.obs.begin(), lm.obs.end(), [&](const Observation& x) { return x.frame_id == s.id; });
    if (o == lm.obs.end()) {
      ++it;
      continue;
    }
    if (o == lm.obs.begin()) {
      if (lm.obs.size() < 2) {
        it = landmarks_.erase(it);
        continue;
      }
      reanchor(&lm, T_wcs);
    }
    lm.obs.erase(o);
    ++it;
  }
  window_.erase(window_.begin() + std::ptrdiff_t(n - 2));
}

namespace {

// Quaternion products as matrices on [w, x, y, z]: a (x) b = left(a) b = right(b) a.
Eigen::Matrix4d quatLeft(const Eigen::Quaterniond& q) {
  Eigen::Matrix4d m;
  m << q.w(), -q.x(), -q.y(), -q.z(),  //
      q.x(), q.w(), -q.z(), q.y(),     //
      q.y(), q.z(), q.w(), -q.x(),     //
      q.z(), -q.y(), q.x(), q.w();
  return m;
}
Eigen::Matrix4d quatRight(const Eigen::Quaterniond& q) {
  Eigen::Matrix4d m;
  m << q.w(), -q.x(), -q.y(), -q.z(),  //
      q.x(), q.w(), q.z(), -q.y(),     //
      q.y(), -q.z(), q.w(), q.x(),     //
      q.z(), q.y(), -q.x(), q.w();
  return m;
}

}  // namespace

// calibrate_extrinsic_rotation: one more pair of rotations between the keyframes a and b (b's IMU
// interval starts at a), then R_body_cam solved from all pairs so far. With q_b = R_ba_bb (the
// gyro's pre-integrated rotation, the bias still unknown: 0) and q_c = R_ca_cb (from the bearings
// the two frames share: vio/geometry's relative pose), a rigid rig gives q_b (x) q_bc = q_bc (x) q_c,
// i.e. (left(q_b) - right(q_c)) q_bc = 0: four rows per pair, stacked, each pair weighted by a
// Huber weight on its angular misfit under the previous solution (1 below 5 deg, 5 deg / misfit
// above: a pair with a bad vision rotation counts little), q_bc the right singular vector of the
// smallest singular value. The rotation is observable once the second-smallest singular value is
// large (rotations about two different axes at least); a single axis leaves a one-dimensional
// family of solutions, and the second-smallest singular value near zero.
void Estimator::addRotationPair(const Frame& a, const Frame& b) {
  if (!b.imu) return;
  std::vector<Eigen::Vector3d> fa, fb;
  for (const auto& [id, lm] : landmarks_) {
    const Observation* oa = nullptr;
    const Observation* ob = nullptr;
    for (const Observation& o : lm.obs) {
      if (o.frame_id == a.id) oa = &o;
      if (o.frame_id == b.id) ob = &o;
    }
    if (oa && ob) {
      fa.push_back(oa->f);
      fb.push_back(ob->f);
    }
  }
  RelativePoseOptions ro;
  ro.threshold_rad = options_.tracker.ransac_threshold_deg * kDeg * 2;
  ro.seed = options_.tracker.seed + std::uint64_t(b.id);
  if (int(fa.size()) < 20) return;
  const RelativePose rp = estimateRelativePose(fa, fb, ro);
  if (!rp.ok || rp.num_inliers < 20) return;
  const Eigen::Quaterniond q_c(rp.R_2_1.transpose());  // R_ca_cb
  const Eigen::Quaterniond q_b = b.imu->deltaQ(Eigen::Vector3d::Zero());
  rotation_pairs_.emplace_back(q_b.normalized(), q_c.normalized());

  const Eigen::Quaterniond q_prev = rotOf(ex_);
  const std::size_t n = rotation_pairs_.size();
  Eigen::MatrixXd A(4 * n, 4);
  for (std::size_t k = 0; k < n; ++k) {
    const auto& [qb, qc] = rotation_pairs_[k];
    double w = 1;
    if (n > 1) {
      // The misfit of this pair under the previous solution: R_c against R_bc^T R_b R_bc.
      const Eigen::Quaterniond pred = q_prev.conjugate() * qb * q_prev;
      const double err_deg = qc.angularDistance(pred) / kDeg;
      if (err_deg > 5) w = 5 / err_deg;
    }
    A.block<4, 4>(4 * std::ptrdiff_t(k), 0) = w * (quatLeft(qb) - quatRight(qc));
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(A, Eigen::ComputeFullV);
  const Eigen::Vector4d x = svd.matrixV().col(3);
  Eigen::Quaterniond q_bc(x(0), x(1), x(2), x(3));
  q_bc.normalize();
  rotOf(ex_) = q_bc;
  rotation_excitation_ = svd.singularValues()(2);
  if (int(n) >= options_.window_size && rotation_excitation_ >= options_.extrinsic_rotation_min_excitation)
    rotation_calibrated_ = true;
}

void Estimator::reset() {
  window_.clear();
  landmarks_.clear();
  prior_->prior = MarginalPrior();
  if (initialized_) place_on_last_good_ = have_last_good_;
  initialized_ = false;
}

void Estimator::fillState(FrameResult* out) const {
  const Frame& f = *window_.back();
  out->has_state = true;
  out->q_world_body = rotOf(f.pose);
  out->p_world_body = posOf(f.pose);
  out->v_world = Eigen::Vector3d(f.sb);
  out->b_a = Eigen::Vector3d(f.sb + 3);
  out->b_g = Eigen::Vector3d(f.sb + 6);
  out->td_s = td_[0];
  out->q_body_cam = rotOf(ex_);
  out->p_body_cam = posOf(ex_);
}

}  // namespace palsim::vio
