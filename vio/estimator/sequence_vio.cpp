// The estimator over a sequence folder (see sequence_vio.h).
#include "vio/estimator/sequence_vio.h"

#include <chrono>
#include <cmath>
#include <stdexcept>

#include "vio/frontend/sequence_frontend.h"

namespace palsim::vio {

SequenceVioResult runVio(const io::EurocSequence& seq, const SequenceVioOptions& options) {
  if (!seq.calibration) throw FrontendError(seq.root + ": no calibration (calib/ or --calib)");
  if (seq.imu.empty()) throw std::runtime_error(seq.root + ": no IMU samples (mav0/imu0/data.csv)");
  const std::int64_t n_images = std::int64_t(seq.images.size());
  const std::int64_t first = options.first_frame;
  const std::int64_t end = options.end_frame < 0 ? n_images : std::min(options.end_frame, n_images);
  if (first < 0 || first >= end)
    throw FrontendError(seq.root + ": frame range " + std::to_string(first) + ":" + std::to_string(end) +
                        " is empty (the sequence has " + std::to_string(n_images) + " images)");
  const auto& cam = seq.calibration->camera;
  Eigen::Isometry3d T_body_cam = Eigen::Isometry3d::Identity();
  T_body_cam.linear() = seq.T_body_cam.topLeftCorner<3, 3>();
  T_body_cam.translation() = seq.T_body_cam.topRightCorner<3, 1>();
  Estimator est(cam, T_body_cam, seq.td_s, options.estimator);
  SequenceVioResult result;
  result.frames.reserve(std::size_t(end - first));
  const std::int64_t td_ns = std::llround(seq.td_s * 1e9);
  std::size_t next_imu = 0;
  auto feed = [&](const io::ImuSample& s) {
    ImuSample x;
    x.t_ns = s.t_ns;
    x.acc = s.accel_mps2;
    x.gyr = s.gyro_radps;
    est.addImu(x);
  };
  for (std::int64_t k = first; k < end; ++k) {
    const io::EurocImage& im = seq.images[std::size_t(k)];
    const std::int64_t t_imu = im.t_ns + td_ns;
    while (next_imu < seq.imu.size() && seq.imu[next_imu].t_ns <= t_imu) feed(seq.imu[next_imu++]);
    if (next_imu < seq.imu.size()) feed(seq.imu[next_imu++]);  // the one after, to interpolate at t_imu
    if (options.images) {
      result.frames.push_back(est.addImage(im.t_ns, (*options.images)[std::size_t(k - first)]));
    } else {
      const auto t0 = std::chrono::steady_clock::now();
      const cv::Mat img = readFrontendImage(im.path, cam.width(), cam.height());
      result.read_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      result.frames.push_back(est.addImage(im.t_ns, img));
    }
    if (options.progress) options.progress(k - first + 1, end - first);
  }
  result.inits = est.initRecords();
  return result;
}

}  // namespace palsim::vio
