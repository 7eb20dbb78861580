// The front end run over a whole EuRoC-layout sequence folder: images read and checked, the IMU
// fed in time order for the gyro prediction, and every frame's tracks kept. Used by `palsim vio
// track` and its benchmark (which hands the images over decoded, so that it times no I/O).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

#include "sim/io/euroc.h"
#include "vio/frontend/tracker.h"

namespace palsim::vio {

struct SequenceFrontendOptions {
  TrackerOptions tracker;
  std::int64_t first_frame = 0;  ///< index into the sequence's image list
  std::int64_t end_frame = -1;   ///< one past the last frame; -1 = to the end
  /// When set: the decoded images of [first_frame, end_frame), used instead of reading the files.
  const std::vector<cv::Mat>* images = nullptr;
  /// Called after each frame with (frames done, frames total).
  std::function<void(std::int64_t, std::int64_t)> progress;
};

struct SequenceFrontendResult {
  std::vector<TrackedFrame> frames;
  double read_ms = 0;  ///< reading and decoding the images (not part of the front end's time)
};

/// Reads one image for the front end: 8-bit gray, the calibration's size. A 16-bit gray file (TUM-VI's
/// *_16 exports) is read as its high byte (v >> 8). FrontendError naming the file and what was
/// expected otherwise (unreadable, colour, another depth, another size).
cv::Mat readFrontendImage(const std::string& path, int width, int height);

/// The checks of readFrontendImage on an image from elsewhere (a bag message): 8-bit one channel,
/// width x height; FrontendError starting with `what` otherwise.
void checkFrontendImage(const cv::Mat& img, const std::string& what, int width, int height);

/// The frames [first, end) a runner processes: end_frame < 0 means to the end, a range past it is
/// cut; FrontendError naming seq when the range is empty. `images`, when given, must hold one
/// decoded image per frame of the range (else a bug: abort naming `caller`).
std::pair<std::int64_t, std::int64_t> frameRange(const io::EurocSequence& seq, std::int64_t first_frame,
                                                 std::int64_t end_frame, const std::vector<cv::Mat>* images,
                                                 const char* caller);

/// Runs the tracker over seq's images [first_frame, end_frame). The calibration is seq's
/// (FrontendError if it has none); T_body_cam and td of seq link the IMU to the camera, whose
/// samples seed KLT when seq has them and options.tracker.predict_with_gyro is set.
SequenceFrontendResult runFrontend(const io::EurocSequence& seq, const SequenceFrontendOptions& options);

}  // namespace palsim::vio
