// Overlay images of scored tracks (OpenCV imgproc / imgcodecs).
#include <algorithm>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <unordered_map>
#include <vector>

#include "eval/eval_internal.h"
#include "eval/track_score.h"

namespace palsim::eval {

namespace {

// BGR.
const cv::Scalar kGreen(60, 200, 60), kYellow(0, 230, 255), kOrange(0, 140, 255), kRed(40, 40, 230),
    kMagenta(230, 60, 230), kGrey(150, 150, 150);

cv::Scalar colourOf(const ScoredObservation& so, const TrackScoreOptions& o) {
  if (so.obs.status == ObservationStatus::kRemoved) return kMagenta;
  if (so.truth != TruthStatus::kScored) return kGrey;
  if (so.err_px < 0.5) return kGreen;
  if (so.err_px < o.coarse_threshold_px) return kYellow;
  if (so.err_px < o.outlier_threshold_px) return kOrange;
  return kRed;
}

cv::Point2f toCv(const Eigen::Vector2d& p) { return cv::Point2f(float(p.x()), float(p.y())); }

void drawLegend(cv::Mat* img, const TrackScoreOptions& o) {
  const std::string c = internal::shortest(o.coarse_threshold_px), t = internal::shortest(o.outlier_threshold_px);
  const std::vector<std::pair<std::string, cv::Scalar>> items = {
      {"err < 0.5 px", kGreen},       {"err < " + c + " px", kYellow}, {"err < " + t + " px", kOrange},
      {"err >= " + t + " px", kRed},  {"removed (RANSAC)", kMagenta},  {"unscored", kGrey}};
  const int x0 = 8, y0 = 8, line_h = 18, w = 190;
  cv::rectangle(*img, cv::Rect(x0, y0, w, line_h * int(items.size()) + 8), cv::Scalar(0, 0, 0), cv::FILLED);
  for (std::size_t i = 0; i < items.size(); ++i) {
    const int y = y0 + 4 + line_h * int(i);
    cv::rectangle(*img, cv::Rect(x0 + 6, y + 3, 12, 12), items[i].second, cv::FILLED);
    cv::putText(*img, items[i].first, cv::Point(x0 + 26, y + 14), cv::FONT_HERSHEY_SIMPLEX, 0.45,
                cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
  }
}

}  // namespace

std::size_t writeTrackOverlays(const SequenceTruth& truth, const TrackScore& score, const TrackOverlayOptions& options) {
  if (options.out_dir.empty()) throw EvalError("TrackOverlayOptions.out_dir: expected a folder");
  if (options.tail_frames < 1) throw EvalError("TrackOverlayOptions.tail_frames: expected >= 1");
  std::error_code ec;
  std::filesystem::create_directories(options.out_dir, ec);
  if (!std::filesystem::is_directory(options.out_dir))
    throw EvalError(options.out_dir + ": cannot create the overlay folder");
  const std::size_t last = std::min(options.last_frame, truth.numFrames());
  if (options.first_frame >= last) return 0;

  // Per track, its observations in frame order (score.scored is sorted by frame); per frame, the
  // observations in it with their position in their track.
  std::unordered_map<std::int64_t, std::vector<std::size_t>> by_track;
  std::vector<std::vector<std::pair<std::size_t, std::size_t>>> by_frame(last - options.first_frame);
  for (std::size_t i = 0; i < score.scored.size(); ++i) {
    const ScoredObservation& so = score.scored[i];
    std::vector<std::size_t>& tr = by_track[so.obs.track_id];
    tr.push_back(i);
    if (so.frame >= options.first_frame && so.frame < last)
      by_frame[so.frame - options.first_frame].emplace_back(i, tr.size() - 1);
  }

  std::size_t written = 0;
  for (std::size_t frame = options.first_frame; frame < last; ++frame) {
    const std::string& image_path = truth.imagePath(frame);
    const cv::Mat gray = cv::imread(image_path, cv::IMREAD_GRAYSCALE);
    if (gray.empty()) throw EvalError(image_path + ": cannot read the image");
    cv::Mat img;
    cv::cvtColor(gray, img, cv::COLOR_GRAY2BGR);
    const std::vector<std::pair<std::size_t, std::size_t>>& here = by_frame[frame - options.first_frame];
    // The polylines first: observations of the last tail_frames frames, each segment coloured by its
    // newer end; then every current observation's dot on top.
    for (const auto& [index, pos] : here) {
      const std::vector<std::size_t>& tr = by_track.at(score.scored[index].obs.track_id);
      std::size_t k = pos;
      while (k > 0 && score.scored[tr[k - 1]].frame + options.tail_frames > frame) --k;
      for (std::size_t j = k; j < pos; ++j) {
        const ScoredObservation& a = score.scored[tr[j]];
        const ScoredObservation& b = score.scored[tr[j + 1]];
        cv::line(img, toCv(a.obs.px), toCv(b.obs.px), colourOf(b, score.options), 1, cv::LINE_AA);
      }
    }
    for (const auto& entry : here) {
      const ScoredObservation& cur = score.scored[entry.first];
      cv::circle(img, toCv(cur.obs.px), 2, colourOf(cur, score.options), cv::FILLED, cv::LINE_AA);
    }
    if (options.legend) drawLegend(&img, score.options);
    std::vector<uchar> bytes;
    if (!cv::imencode(".png", img, bytes)) throw EvalError(image_path + ": PNG encoding of the overlay failed");
    const std::string out =
        (std::filesystem::path(options.out_dir) / (std::to_string(truth.frameStamp(frame)) + ".png")).string();
    internal::writeFileAtomic(out, std::string(bytes.begin(), bytes.end()));
    ++written;
  }
  return written;
}

}  // namespace palsim::eval
