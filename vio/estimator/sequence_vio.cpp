// The estimator over a sequence folder (see sequence_vio.h).
#include "vio/estimator/sequence_vio.h"

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <memory>
#include <mutex>
#include <stdexcept>
#include <thread>

#include <opencv2/core/utility.hpp>

#include "vio/frontend/sequence_frontend.h"

namespace palsim::vio {

namespace {

double msSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

ImuSample toVio(const io::ImuSample& s) {
  ImuSample x;
  x.t_ns = s.t_ns;
  x.acc = s.accel_mps2;
  x.gyr = s.gyro_radps;
  return x;
}

// Before image k: every IMU sample up to its t_imu and the first one after it (to interpolate at
// t_imu), i.e. samples [0, imu_end[k - first]).
// With the time offset estimated, a frame's t_imu moves with the estimate: look as far ahead as
// the estimate may move.
std::vector<std::size_t> imuEnds(const io::EurocSequence& seq, const EstimatorOptions& eo, std::int64_t first,
                                 std::int64_t end) {
  const double lookahead_s = eo.estimate_td ? eo.max_td_change_s : 0.0;
  const std::int64_t td_ns = std::llround((seq.td_s + lookahead_s) * 1e9);
  std::vector<std::size_t> imu_end(std::size_t(end - first));
  std::size_t next = 0;
  for (std::int64_t k = first; k < end; ++k) {
    const std::int64_t t_imu = seq.images[std::size_t(k)].t_ns + td_ns;
    while (next < seq.imu.size() && seq.imu[next].t_ns <= t_imu) ++next;
    if (next < seq.imu.size()) ++next;
    imu_end[std::size_t(k - first)] = next;
  }
  return imu_end;
}

Eigen::Isometry3d bodyFromCamera(const io::EurocSequence& seq) {
  Eigen::Isometry3d T_body_cam = Eigen::Isometry3d::Identity();
  T_body_cam.linear() = seq.T_body_cam.topLeftCorner<3, 3>();
  T_body_cam.translation() = seq.T_body_cam.topRightCorner<3, 1>();
  return T_body_cam;
}

void checkSequence(const io::EurocSequence& seq) {
  if (!seq.calibration) throw FrontendError(seq.root + ": no calibration (calib/ or --calib)");
  if (seq.imu.empty()) throw std::runtime_error(seq.root + ": no IMU samples (mav0/imu0/data.csv)");
}

// Image k of the run: from options.images, options.image_source or the file; the reading time is
// added to *read_ms.
cv::Mat frameImage(const io::EurocSequence& seq, const SequenceVioOptions& options, std::int64_t first, std::int64_t k,
                   double* read_ms) {
  const auto& cam = seq.calibration->camera;
  if (options.images) return (*options.images)[std::size_t(k - first)];
  const auto t0 = std::chrono::steady_clock::now();
  cv::Mat img;
  if (options.image_source) {
    img = options.image_source(k);
    checkFrontendImage(img, seq.images[std::size_t(k)].path, cam.width(), cam.height());
  } else {
    img = readFrontendImage(seq.images[std::size_t(k)].path, cam.width(), cam.height());
  }
  *read_ms += msSince(t0);
  return img;
}

}  // namespace

SequenceVioResult runVio(const io::EurocSequence& seq, const SequenceVioOptions& options) {
  // Serial: runVioMany's loop with one estimator.
  if (!options.pipelined) return std::move(runVioMany(seq, options, {options.estimator}).front());
  checkSequence(seq);
  const auto [first, end] = frameRange(seq, options.first_frame, options.end_frame, options.images, "runVio");
  Estimator est(seq.calibration->camera, bodyFromCamera(seq), seq.td_s, options.estimator);
  SequenceVioResult result;
  result.frames.reserve(std::size_t(end - first));
  const std::vector<std::size_t> imu_end = imuEnds(seq, options.estimator, first, end);
  double read_ms = 0;
  auto image = [&](std::int64_t k) { return frameImage(seq, options, first, k, &read_ms); };

  // Front end on its own thread, one or two frames ahead of the back end (this thread).
  struct Item {
    TrackedFrame tracked;
    double frontend_ms = 0;
  };
  std::mutex m;
  std::condition_variable cv_push, cv_pop;
  std::deque<Item> queue;
  bool stop = false, done = false;
  std::exception_ptr error;
  std::thread frontend([&] {
    try {
      std::size_t fed = 0;
      for (std::int64_t k = first; k < end; ++k) {
        for (; fed < imu_end[std::size_t(k - first)]; ++fed) est.addImuFrontend(toVio(seq.imu[fed]));
        const cv::Mat img = image(k);
        const auto t0 = std::chrono::steady_clock::now();
        Item it{est.tracker().track(seq.images[std::size_t(k)].t_ns, img), 0};
        it.frontend_ms = msSince(t0);
        std::unique_lock<std::mutex> lock(m);
        cv_push.wait(lock, [&] { return stop || queue.size() < 2; });
        if (stop) return;
        queue.push_back(std::move(it));
        cv_pop.notify_one();
      }
    } catch (...) {
      std::lock_guard<std::mutex> lock(m);
      error = std::current_exception();
    }
    std::lock_guard<std::mutex> lock(m);
    done = true;
    cv_pop.notify_one();
  });
  try {
    std::size_t fed = 0;
    for (std::int64_t k = first; k < end; ++k) {
      Item it;
      {
        std::unique_lock<std::mutex> lock(m);
        cv_pop.wait(lock, [&] { return !queue.empty() || done; });
        if (queue.empty()) break;  // the front end stopped early (its error is rethrown below)
        it = std::move(queue.front());
        queue.pop_front();
        cv_push.notify_one();
      }
      for (; fed < imu_end[std::size_t(k - first)]; ++fed) est.addImuBackend(toVio(seq.imu[fed]));
      result.frames.push_back(est.addTracked(std::move(it.tracked), it.frontend_ms));
      if (options.progress) options.progress(k - first + 1, end - first);
    }
  } catch (...) {
    {
      std::lock_guard<std::mutex> lock(m);
      stop = true;
      cv_push.notify_one();
    }
    frontend.join();
    throw;
  }
  frontend.join();
  if (error) std::rethrow_exception(error);
  result.read_ms = read_ms;
  result.inits = est.initRecords();
  return result;
}

std::vector<SequenceVioResult> runVioMany(const io::EurocSequence& seq, const SequenceVioOptions& options,
                                          const std::vector<EstimatorOptions>& estimators) {
  checkSequence(seq);
  const auto [first, end] = frameRange(seq, options.first_frame, options.end_frame, options.images, "runVio");
  const std::size_t n = estimators.size();
  struct Band {
    std::unique_ptr<Estimator> est;
    std::vector<std::size_t> imu_end;  ///< each estimator's own (estimate_td may differ)
    std::size_t fed = 0;
    std::exception_ptr error;
  };
  std::vector<Band> bands(n);
  std::vector<SequenceVioResult> results(n);
  for (std::size_t i = 0; i < n; ++i) {
    bands[i].est = std::make_unique<Estimator>(seq.calibration->camera, bodyFromCamera(seq), seq.td_s, estimators[i]);
    bands[i].imu_end = imuEnds(seq, estimators[i], first, end);
    results[i].frames.reserve(std::size_t(end - first));
  }
  double read_ms = 0;
  for (std::int64_t k = first; k < end; ++k) {
    const cv::Mat img = frameImage(seq, options, first, k, &read_ms);
    // One band per stripe: each touches only its own estimator and result (the same operations in
    // the same order as runVio's serial loop, whichever thread runs it).
    cv::parallel_for_(cv::Range(0, int(n)), [&](const cv::Range& r) {
      for (int i = r.start; i < r.end; ++i) {
        Band& b = bands[std::size_t(i)];
        try {
          for (; b.fed < b.imu_end[std::size_t(k - first)]; ++b.fed) b.est->addImu(toVio(seq.imu[b.fed]));
          results[std::size_t(i)].frames.push_back(b.est->addImage(seq.images[std::size_t(k)].t_ns, img));
        } catch (...) {
          b.error = std::current_exception();
        }
      }
    }, double(n));
    for (const Band& b : bands)
      if (b.error) std::rethrow_exception(b.error);
    if (options.progress) options.progress(k - first + 1, end - first);
  }
  for (std::size_t i = 0; i < n; ++i) {
    results[i].read_ms = read_ms;
    results[i].inits = bands[i].est->initRecords();
  }
  return results;
}

}  // namespace palsim::vio
