// The estimator over a sequence folder (see sequence_vio.h).
#include "vio/estimator/sequence_vio.h"

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <stdexcept>
#include <thread>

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

}  // namespace

SequenceVioResult runVio(const io::EurocSequence& seq, const SequenceVioOptions& options) {
  if (!seq.calibration) throw FrontendError(seq.root + ": no calibration (calib/ or --calib)");
  if (seq.imu.empty()) throw std::runtime_error(seq.root + ": no IMU samples (mav0/imu0/data.csv)");
  const auto [first, end] = frameRange(seq, options.first_frame, options.end_frame, options.images, "runVio");
  const auto& cam = seq.calibration->camera;
  Eigen::Isometry3d T_body_cam = Eigen::Isometry3d::Identity();
  T_body_cam.linear() = seq.T_body_cam.topLeftCorner<3, 3>();
  T_body_cam.translation() = seq.T_body_cam.topRightCorner<3, 1>();
  Estimator est(cam, T_body_cam, seq.td_s, options.estimator);
  SequenceVioResult result;
  result.frames.reserve(std::size_t(end - first));

  // Before image k: every IMU sample up to its t_imu and the first one after it (to interpolate at
  // t_imu), i.e. samples [0, imu_end[k]).
  // With the time offset estimated, a frame's t_imu moves with the estimate: look as far ahead as
  // the estimate may move.
  const double lookahead_s = options.estimator.estimate_td ? options.estimator.max_td_change_s : 0.0;
  const std::int64_t td_ns = std::llround((seq.td_s + lookahead_s) * 1e9);
  std::vector<std::size_t> imu_end(std::size_t(end - first));
  {
    std::size_t next = 0;
    for (std::int64_t k = first; k < end; ++k) {
      const std::int64_t t_imu = seq.images[std::size_t(k)].t_ns + td_ns;
      while (next < seq.imu.size() && seq.imu[next].t_ns <= t_imu) ++next;
      if (next < seq.imu.size()) ++next;
      imu_end[std::size_t(k - first)] = next;
    }
  }
  double read_ms = 0;
  auto image = [&](std::int64_t k) {
    if (options.images) return (*options.images)[std::size_t(k - first)];
    const auto t0 = std::chrono::steady_clock::now();
    cv::Mat img;
    if (options.image_source) {
      img = options.image_source(k);
      checkFrontendImage(img, seq.images[std::size_t(k)].path, cam.width(), cam.height());
    } else {
      img = readFrontendImage(seq.images[std::size_t(k)].path, cam.width(), cam.height());
    }
    read_ms += msSince(t0);
    return img;
  };

  if (!options.pipelined) {
    std::size_t fed = 0;
    for (std::int64_t k = first; k < end; ++k) {
      for (; fed < imu_end[std::size_t(k - first)]; ++fed) est.addImu(toVio(seq.imu[fed]));
      const cv::Mat img = image(k);
      result.frames.push_back(est.addImage(seq.images[std::size_t(k)].t_ns, img));
      if (options.progress) options.progress(k - first + 1, end - first);
    }
  } else {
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
  }
  result.read_ms = read_ms;
  result.inits = est.initRecords();
  return result;
}

}  // namespace palsim::vio
