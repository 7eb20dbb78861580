#include "vio/frontend/sequence_frontend.h"

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <opencv2/imgcodecs.hpp>

namespace palsim::vio {

cv::Mat readFrontendImage(const std::string& path, int width, int height) {
  cv::Mat img = cv::imread(path, cv::IMREAD_UNCHANGED);
  if (img.empty()) throw FrontendError(path + ": cannot read the image (missing or not an image file)");
  if (img.type() == CV_16UC1) {
    // 16-bit gray (TUM-VI's *_16 exports): the high byte, as cv::imread(IMREAD_GRAYSCALE) reads such
    // a PNG. An exact shift, not convertTo's rounding division, so v * 257 reads back as v.
    cv::Mat gray(img.rows, img.cols, CV_8UC1);
    for (int r = 0; r < img.rows; ++r) {
      const std::uint16_t* in = img.ptr<std::uint16_t>(r);
      std::uint8_t* out = gray.ptr<std::uint8_t>(r);
      for (int c = 0; c < img.cols; ++c) out[c] = std::uint8_t(in[c] >> 8);
    }
    img = gray;
  }
  checkFrontendImage(img, path, width, height);
  return img;
}

void checkFrontendImage(const cv::Mat& img, const std::string& what, int width, int height) {
  if (img.type() != CV_8UC1)
    throw FrontendError(what + ": expected an 8-bit single-channel (gray) image, got " + std::to_string(img.channels()) +
                        " channel(s) of " + (img.depth() == CV_8U ? "8" : img.depth() == CV_16U ? "16" : "other") +
                        "-bit samples");
  if (img.cols != width || img.rows != height)
    throw FrontendError(what + ": expected " + std::to_string(width) + "x" + std::to_string(height) +
                        " pixels (the calibration's size), got " + std::to_string(img.cols) + "x" +
                        std::to_string(img.rows));
}

std::pair<std::int64_t, std::int64_t> frameRange(const io::EurocSequence& seq, std::int64_t first_frame,
                                                 std::int64_t end_frame, const std::vector<cv::Mat>* images,
                                                 const char* caller) {
  const std::int64_t n_images = std::int64_t(seq.images.size());
  const std::int64_t end = end_frame < 0 ? n_images : std::min(end_frame, n_images);
  if (first_frame < 0 || first_frame >= end)
    throw FrontendError(seq.root + ": frame range " + std::to_string(first_frame) + ":" + std::to_string(end) +
                        " is empty (the sequence has " + std::to_string(n_images) + " images)");
  if (images && std::int64_t(images->size()) != end - first_frame) {
    // A caller's bug, not bad input.
    std::fprintf(stderr, "%s:%d: %s: %zu images given for %lld frames\n", __FILE__, __LINE__, caller, images->size(),
                 (long long)(end - first_frame));
    std::abort();
  }
  return {first_frame, end};
}

SequenceFrontendResult runFrontend(const io::EurocSequence& seq, const SequenceFrontendOptions& options) {
  if (!seq.calibration) throw FrontendError(seq.root + ": no calibration found (calib/) and none given");
  const camera::Camera& cam = seq.calibration->camera;
  const auto [first, end] = frameRange(seq, options.first_frame, options.end_frame, options.images, "runFrontend");

  std::optional<CameraImuLink> link;
  if (options.tracker.predict_with_gyro && !seq.imu.empty()) {
    link = CameraImuLink{seq.T_body_cam.topLeftCorner<3, 3>(), seq.td_s};
  }
  Tracker tracker(cam, options.tracker, link);
  SequenceFrontendResult result;
  result.frames.reserve(std::size_t(end - first));
  std::size_t next_imu = 0;
  const std::int64_t td_ns = std::llround(seq.td_s * 1e9);
  for (std::int64_t k = first; k < end; ++k) {
    const io::EurocImage& im = seq.images[std::size_t(k)];
    if (link) {
      // Everything up to one sample past this image's IMU-clock time.
      const std::int64_t t_imu = im.t_ns + td_ns;
      while (next_imu < seq.imu.size()) {
        tracker.addImu(seq.imu[next_imu]);
        if (seq.imu[next_imu++].t_ns > t_imu) break;
      }
    }
    if (options.images) {
      result.frames.push_back(tracker.track(im.t_ns, (*options.images)[std::size_t(k - first)]));
    } else {
      const auto t0 = std::chrono::steady_clock::now();
      const cv::Mat img = readFrontendImage(im.path, cam.width(), cam.height());
      result.read_ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
      result.frames.push_back(tracker.track(im.t_ns, img));
    }
    if (options.progress) options.progress(k - first + 1, end - first);
  }
  return result;
}

}  // namespace palsim::vio
