// A small plotting toolkit on OpenCV for eval's report pictures (`palsim eval --plot`, the eval-vio
// report): axes with "nice" ticks, rotated y labels, antialiased polylines that break at NaN,
// legends, vertical event markers, bars, and PNG encoding. White background, grey grid, one style
// for every picture. Not a general plotting library: just what the reports draw.
//
// Data coordinates grow to the right and upwards; Axes maps them into a pixel rectangle of the
// image (OpenCV pixel coordinates, y down).
#pragma once

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>
#include <utility>
#include <vector>

namespace palsim::eval::plot {

// BGR colours of every report picture.
inline const cv::Scalar kWhite(255, 255, 255), kBlack(0, 0, 0), kGrid(225, 225, 225), kAxis(90, 90, 90);
inline const cv::Scalar kGtColor(40, 40, 40), kEstColor(30, 90, 230);  // dark grey, orange-red
inline const cv::Scalar kRed(40, 40, 210), kGreen(60, 160, 40), kBlue(200, 90, 20);
inline const cv::Scalar kLightRed(150, 150, 245), kLightGreen(150, 220, 150), kLightBlue(240, 190, 150);
// Events marked in time plots (distinct from the per-axis colours).
inline const cv::Scalar kFailureColor(200, 0, 200), kInitColor(150, 150, 0);  // magenta, teal

/// A "nice" tick step (1, 2 or 5 times a power of ten) giving about `target` ticks over span > 0.
double niceStep(double span, int target);
/// v printed with as many decimals as the step needs.
std::string tickLabel(double v, double step);

void putText(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.5,
             const cv::Scalar& color = kBlack, int thickness = 1);
int textWidth(const std::string& s, double scale = 0.5);

/// [lo, hi] of values padded by 5 % on each side, at least min_span wide (centred).
std::pair<double, double> paddedRange(double lo, double hi, double min_span);
/// The finite range of values ([+inf, -inf] when none is finite).
std::pair<double, double> finiteRange(const std::vector<double>& values);

/// Maps data (x, y) into the pixel rectangle `area`.
struct Axes {
  cv::Rect area;
  double x0 = 0, x1 = 1, y0 = 0, y1 = 1;

  cv::Point2d px(double x, double y) const;
  /// Fixed point with 4 fractional bits (shift 4) for sub-pixel antialiased drawing.
  cv::Point fixed(double x, double y) const;
  /// Grid, ticks, tick labels, the frame, the x label below and the y label (rotated) on the left.
  void drawFrame(cv::Mat& img, const std::string& x_label, const std::string& y_label) const;
  /// A polyline through pts; a point with a NaN coordinate breaks it.
  void polyline(cv::Mat& img, const std::vector<Eigen::Vector2d>& pts, const cv::Scalar& color,
                int thickness) const;
  /// The same through (xs[k], ys[k]).
  void series(cv::Mat& img, const std::vector<double>& xs, const std::vector<double>& ys,
              const cv::Scalar& color, int thickness) const;
  /// A dashed horizontal line at data y across the area.
  void dashedHorizontal(cv::Mat& img, double y, const cv::Scalar& color) const;
  /// A vertical line at data x across the area (events: failures, initializations).
  void vertical(cv::Mat& img, double x, const cv::Scalar& color, int thickness = 1) const;
};

/// A boxed legend at the top-left corner of `area` + (12, 12): one line sample and label per entry.
void legend(cv::Mat& img, const cv::Rect& area,
            const std::vector<std::pair<std::string, cv::Scalar>>& entries, int line_thickness = 2);

/// The same entries in one row starting at (x, baseline y), wrapping at img's right margin; for a
/// legend above a panel, where it hides no data. Returns the baseline of the last row.
int legendRow(cv::Mat& img, int x, int y, const std::vector<std::pair<std::string, cv::Scalar>>& entries,
              int line_thickness = 2);

/// PNG bytes of img; EvalError naming `what` when OpenCV cannot encode it.
std::string encodePng(const cv::Mat& img, const std::string& what);

}  // namespace palsim::eval::plot
