// The report plotting toolkit (plot.h).
#include "eval/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "eval/sequence_truth.h"

namespace palsim::eval::plot {

namespace {
constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
}

double niceStep(double span, int target) {
  const double raw = span / std::max(target, 1);
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (const double m : {1.0, 2.0, 5.0})
    if (m * p >= raw) return m * p;
  return 10 * p;
}

std::string tickLabel(double v, double step) {
  const int decimals = std::max(0, -static_cast<int>(std::floor(std::log10(step) + 1e-9)));
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", decimals, std::abs(v) < step * 1e-6 ? 0.0 : v);
  return buf;
}

void putText(cv::Mat& img, const std::string& s, cv::Point at, double scale, const cv::Scalar& color,
             int thickness) {
  cv::putText(img, s, at, kFont, scale, color, thickness, cv::LINE_AA);
}

int textWidth(const std::string& s, double scale) {
  int baseline = 0;
  return cv::getTextSize(s, kFont, scale, 1, &baseline).width;
}

std::pair<double, double> paddedRange(double lo, double hi, double min_span) {
  double span = hi - lo;
  const double mid = 0.5 * (lo + hi);
  span = std::max(span * 1.1, min_span);
  return {mid - span / 2, mid + span / 2};
}

std::pair<double, double> finiteRange(const std::vector<double>& values) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (const double v : values) {
    if (!std::isfinite(v)) continue;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  return {lo, hi};
}

cv::Point2d Axes::px(double x, double y) const {
  return {area.x + (x - x0) / (x1 - x0) * area.width,
          area.y + area.height - (y - y0) / (y1 - y0) * area.height};
}

cv::Point Axes::fixed(double x, double y) const {
  const cv::Point2d p = px(x, y);
  // Clamped far outside the image, so that int conversion cannot overflow for wild data.
  const double lim = 1e6;
  return {static_cast<int>(std::lround(std::clamp(p.x, -lim, lim) * 16)),
          static_cast<int>(std::lround(std::clamp(p.y, -lim, lim) * 16))};
}

void Axes::drawFrame(cv::Mat& img, const std::string& x_label, const std::string& y_label) const {
  const double sx = niceStep(x1 - x0, std::max(3, area.width / 110));
  const double sy = niceStep(y1 - y0, std::max(3, area.height / 70));
  for (double x = std::ceil(x0 / sx) * sx; x <= x1 + 1e-9 * sx; x += sx) {
    const int u = static_cast<int>(std::lround(px(x, y0).x));
    cv::line(img, {u, area.y}, {u, area.y + area.height}, kGrid, 1);
    cv::line(img, {u, area.y + area.height}, {u, area.y + area.height + 5}, kAxis, 1);
    const std::string s = tickLabel(x, sx);
    putText(img, s, {u - textWidth(s, 0.45) / 2, area.y + area.height + 22}, 0.45);
  }
  int widest = 0;
  for (double y = std::ceil(y0 / sy) * sy; y <= y1 + 1e-9 * sy; y += sy) {
    const int v = static_cast<int>(std::lround(px(x0, y).y));
    cv::line(img, {area.x, v}, {area.x + area.width, v}, kGrid, 1);
    cv::line(img, {area.x - 5, v}, {area.x, v}, kAxis, 1);
    const std::string s = tickLabel(y, sy);
    widest = std::max(widest, textWidth(s, 0.45));
    putText(img, s, {area.x - 9 - textWidth(s, 0.45), v + 5}, 0.45);
  }
  cv::rectangle(img, area, kAxis, 1);
  putText(img, x_label, {area.x + area.width / 2 - textWidth(x_label) / 2, area.y + area.height + 44});
  // The y label reads upwards, left of the tick labels.
  const int w = textWidth(y_label), h = 22;
  cv::Mat label(h, w + 4, img.type(), kWhite);
  putText(label, y_label, {2, 16});
  cv::Mat rotated;
  cv::rotate(label, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
  const int left = std::max(0, area.x - 9 - widest - 6 - rotated.cols);
  const int top =
      std::clamp(area.y + area.height / 2 - rotated.rows / 2, 0, std::max(0, img.rows - rotated.rows));
  if (left + rotated.cols <= img.cols && top + rotated.rows <= img.rows)
    rotated.copyTo(img(cv::Rect(left, top, rotated.cols, rotated.rows)));
}

void Axes::polyline(cv::Mat& img, const std::vector<Eigen::Vector2d>& pts, const cv::Scalar& color,
                    int thickness) const {
  std::vector<cv::Point> run;
  auto flush = [&] {
    if (run.size() >= 2) cv::polylines(img, run, false, color, thickness, cv::LINE_AA, 4);
    if (run.size() == 1) cv::circle(img, run.front(), thickness * 16, color, cv::FILLED, cv::LINE_AA, 4);
    run.clear();
  };
  run.reserve(pts.size());
  for (const Eigen::Vector2d& q : pts) {
    if (!q.allFinite()) {
      flush();
      continue;
    }
    run.push_back(fixed(q.x(), q.y()));
  }
  flush();
}

void Axes::series(cv::Mat& img, const std::vector<double>& xs, const std::vector<double>& ys,
                  const cv::Scalar& color, int thickness) const {
  std::vector<Eigen::Vector2d> pts;
  pts.reserve(xs.size());
  for (std::size_t k = 0; k < xs.size() && k < ys.size(); ++k) pts.emplace_back(xs[k], ys[k]);
  polyline(img, pts, color, thickness);
}

void Axes::dashedHorizontal(cv::Mat& img, double y, const cv::Scalar& color) const {
  if (!std::isfinite(y)) return;
  const int v = static_cast<int>(std::lround(std::clamp(px(x0, y).y, -1e6, 1e6)));
  for (int u = area.x; u < area.x + area.width; u += 12)
    cv::line(img, {u, v}, {std::min(u + 6, area.x + area.width), v}, color, 1, cv::LINE_AA);
}

void Axes::vertical(cv::Mat& img, double x, const cv::Scalar& color, int thickness) const {
  if (!std::isfinite(x) || x < x0 || x > x1) return;
  const int u = static_cast<int>(std::lround(px(x, y0).x));
  cv::line(img, {u, area.y}, {u, area.y + area.height}, color, thickness, cv::LINE_AA);
}

void legend(cv::Mat& img, const cv::Rect& area,
            const std::vector<std::pair<std::string, cv::Scalar>>& entries, int line_thickness) {
  if (entries.empty()) return;
  int widest = 0;
  for (const auto& e : entries) widest = std::max(widest, textWidth(e.first));
  const int lx = area.x + 12, ly = area.y + 12;
  const int w = widest + 62, h = 22 * static_cast<int>(entries.size()) + 14;
  cv::rectangle(img, {lx, ly, w, h}, kWhite, cv::FILLED);
  cv::rectangle(img, {lx, ly, w, h}, kAxis, 1);
  for (std::size_t k = 0; k < entries.size(); ++k) {
    const int y = ly + 18 + 22 * static_cast<int>(k);
    cv::line(img, {lx + 10, y}, {lx + 40, y}, entries[k].second, line_thickness, cv::LINE_AA);
    putText(img, entries[k].first, {lx + 50, y + 5});
  }
}

int legendRow(cv::Mat& img, int x, int y, const std::vector<std::pair<std::string, cv::Scalar>>& entries,
              int line_thickness) {
  int u = x;
  for (const auto& [label, color] : entries) {
    const int w = 40 + textWidth(label) + 24;
    if (u > x && u + w > img.cols - 20) {
      u = x;
      y += 22;
    }
    cv::line(img, {u, y - 5}, {u + 30, y - 5}, color, line_thickness, cv::LINE_AA);
    putText(img, label, {u + 38, y});
    u += w;
  }
  return y;
}

std::string encodePng(const cv::Mat& img, const std::string& what) {
  std::vector<unsigned char> png;
  if (!cv::imencode(".png", img, png)) throw EvalError(what + ": cannot encode the picture as PNG");
  return std::string(png.begin(), png.end());
}

}  // namespace palsim::eval::plot
