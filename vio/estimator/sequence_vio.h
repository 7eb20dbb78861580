// The estimator run over a whole EuRoC-layout sequence folder: IMU and images fed in time order
// (every IMU sample up to an image's t_imu = t_image + td, and the first one after it, before the
// image), every frame's result kept. Used by `palsim vio` and its benchmark.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include <opencv2/core.hpp>

#include "sim/io/euroc.h"
#include "vio/estimator/estimator.h"

namespace palsim::vio {

struct SequenceVioOptions {
  EstimatorOptions estimator;
  std::int64_t first_frame = 0;  ///< index into the sequence's image list
  std::int64_t end_frame = -1;   ///< one past the last frame; -1 = to the end
  /// When set: the decoded images of [first_frame, end_frame), used instead of reading the files.
  const std::vector<cv::Mat>* images = nullptr;
  /// When set (and `images` is not): image k (an index into seq.images) comes from here instead of
  /// the file seq.images[k].path - a ROS bag's message, say (seq.images[k].path then names it in
  /// errors). Called in frame order from one thread at a time; the image must be 8-bit one-channel
  /// and of the calibration's size (FrontendError otherwise).
  std::function<cv::Mat(std::int64_t)> image_source;
  /// Called after each frame with (frames done, frames total).
  std::function<void(std::int64_t, std::int64_t)> progress;
  /// The front end of frame k+1 runs on a second thread while the back end works on frame k (the
  /// front end does not depend on the back end: the results are identical either way, bit for bit).
  bool pipelined = true;
};

struct SequenceVioResult {
  std::vector<FrameResult> frames;
  std::vector<InitRecord> inits;
  double read_ms = 0;  ///< reading and decoding the images (not part of the estimator's time)
};

/// Runs the estimator over seq's images [first_frame, end_frame) with seq's calibration, T_body_cam
/// and td. FrontendError when seq has no calibration or an image is bad; std::invalid_argument for
/// bad options; EurocError-like std::runtime_error when seq has no IMU.
SequenceVioResult runVio(const io::EurocSequence& seq, const SequenceVioOptions& options);

/// Several estimators over the same frames, each image read and decoded once (a band sweep on one
/// sequence): result i is what runVio gives with options.estimator = estimators[i], bit for bit.
/// Per frame the estimators run side by side on OpenCV's threads (one after the other under
/// cv::setNumThreads(1)); options.estimator and options.pipelined are not used. read_ms is the
/// shared reading time, in every result.
std::vector<SequenceVioResult> runVioMany(const io::EurocSequence& seq, const SequenceVioOptions& options,
                                          const std::vector<EstimatorOptions>& estimators);

}  // namespace palsim::vio
