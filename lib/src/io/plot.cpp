#include "fusion/io/plot.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>

#include "fusion/core/error.hpp"

namespace fusion::io {
namespace {
constexpr int kLeft = 70, kRight = 20, kTop = 34, kBottom = 52;
const cv::Scalar kBlack(0, 0, 0), kGrid(225, 225, 225);

std::string TickText(double v, double step) {
  char text[32];
  const int decimals = std::max(0, static_cast<int>(std::ceil(-std::log10(step) - 1e-9)));
  std::snprintf(text, sizeof(text), "%.*f", std::min(decimals, 6), std::abs(v) < 1e-12 ? 0.0 : v);
  return text;
}
}  // namespace

double NiceStep(double span, int ticks) {
  FUSION_CHECK(span > 0 && ticks > 0 && std::isfinite(span), "NiceStep: span and ticks must be positive");
  const double raw = span / ticks;
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0})
    if (m * p >= raw) return m * p;
  return 10.0 * p;
}

Plot::Plot(int width, int height, double x_lo, double x_hi, double y_lo, double y_hi, bool equal_aspect)
    : image_(height, width, CV_8UC3, cv::Scalar(255, 255, 255)),
      area_(kLeft, kTop, width - kLeft - kRight, height - kTop - kBottom),
      x_lo_(x_lo), x_hi_(x_hi), y_lo_(y_lo), y_hi_(y_hi) {
  FUSION_CHECK(area_.width > 20 && area_.height > 20, "Plot: image too small");
  FUSION_CHECK(x_hi > x_lo && y_hi > y_lo && std::isfinite(x_hi - x_lo) && std::isfinite(y_hi - y_lo),
               "Plot: empty or infinite data range");
  if (equal_aspect) {
    const double sx = area_.width / (x_hi_ - x_lo_), sy = area_.height / (y_hi_ - y_lo_);
    if (sx > sy) {
      const double grow = (area_.width / sy - (x_hi_ - x_lo_)) / 2;
      x_lo_ -= grow, x_hi_ += grow;
    } else {
      const double grow = (area_.height / sx - (y_hi_ - y_lo_)) / 2;
      y_lo_ -= grow, y_hi_ += grow;
    }
  }
}

cv::Point2d Plot::Px(double x, double y) const {
  const double from_top = y_down_ ? y - y_lo_ : y_hi_ - y;
  return {area_.x + (x - x_lo_) / (x_hi_ - x_lo_) * area_.width,
          area_.y + from_top / (y_hi_ - y_lo_) * area_.height};
}

void Plot::Axes(const std::string& x_label, const std::string& y_label, const std::string& title) {
  const double sx = NiceStep(x_hi_ - x_lo_, 8), sy = NiceStep(y_hi_ - y_lo_, 6);
  const double y_bottom = y_down_ ? y_hi_ : y_lo_, y_top = y_down_ ? y_lo_ : y_hi_;
  for (double x = std::ceil(x_lo_ / sx) * sx; x <= x_hi_ + 1e-9 * sx; x += sx) {
    const cv::Point2d a = Px(x, y_bottom), b = Px(x, y_top);
    cv::line(image_, a, b, kGrid, 1);
    cv::line(image_, a, a + cv::Point2d(0, 5), kBlack, 1);
    const std::string t = TickText(x, sx);
    int base = 0;
    const cv::Size size = cv::getTextSize(t, cv::FONT_HERSHEY_SIMPLEX, 0.4, 1, &base);
    cv::putText(image_, t, a + cv::Point2d(-size.width / 2.0, 18), cv::FONT_HERSHEY_SIMPLEX, 0.4, kBlack, 1, cv::LINE_AA);
  }
  for (double y = std::ceil(y_lo_ / sy) * sy; y <= y_hi_ + 1e-9 * sy; y += sy) {
    const cv::Point2d a = Px(x_lo_, y), b = Px(x_hi_, y);
    cv::line(image_, a, b, kGrid, 1);
    cv::line(image_, a, a - cv::Point2d(5, 0), kBlack, 1);
    const std::string t = TickText(y, sy);
    int base = 0;
    const cv::Size size = cv::getTextSize(t, cv::FONT_HERSHEY_SIMPLEX, 0.4, 1, &base);
    cv::putText(image_, t, a + cv::Point2d(-size.width - 8, 4), cv::FONT_HERSHEY_SIMPLEX, 0.4, kBlack, 1, cv::LINE_AA);
  }
  cv::rectangle(image_, area_, kBlack, 1);
  int base = 0;
  const cv::Size xs = cv::getTextSize(x_label, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, &base);
  cv::putText(image_, x_label, cv::Point(area_.x + (area_.width - xs.width) / 2, image_.rows - 10),
              cv::FONT_HERSHEY_SIMPLEX, 0.45, kBlack, 1, cv::LINE_AA);
  // The y label, rotated: drawn on its own image and turned.
  const cv::Size ys = cv::getTextSize(y_label, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, &base);
  cv::Mat label(ys.height + base + 4, ys.width + 4, CV_8UC3, cv::Scalar(255, 255, 255));
  cv::putText(label, y_label, cv::Point(2, ys.height + 1), cv::FONT_HERSHEY_SIMPLEX, 0.45, kBlack, 1, cv::LINE_AA);
  cv::rotate(label, label, cv::ROTATE_90_COUNTERCLOCKWISE);
  const int ly = std::max(0, area_.y + (area_.height - label.rows) / 2);
  if (label.cols <= 20 && ly + label.rows <= image_.rows) label.copyTo(image_(cv::Rect(2, ly, label.cols, label.rows)));
  cv::putText(image_, title, cv::Point(area_.x, 22), cv::FONT_HERSHEY_SIMPLEX, 0.5, kBlack, 1, cv::LINE_AA);
}

// Data are drawn into the plot area only (clipped at its frame).
cv::Mat Plot::Area() { return image_(area_); }
cv::Point2d Plot::InArea(double x, double y) const { return Px(x, y) - cv::Point2d(area_.x, area_.y); }

void Plot::Line(double x0, double y0, double x1, double y1, const cv::Scalar& colour, int thickness) {
  cv::Mat a = Area();
  cv::line(a, InArea(x0, y0), InArea(x1, y1), colour, thickness, cv::LINE_AA);
}

void Plot::Polyline(const std::vector<cv::Point2d>& points, bool closed, const cv::Scalar& colour, int thickness) {
  std::vector<cv::Point> px;
  for (const auto& p : points) px.push_back(InArea(p.x, p.y));
  cv::Mat a = Area();
  cv::polylines(a, px, closed, colour, thickness, cv::LINE_AA);
}

void Plot::Fill(const std::vector<cv::Point2d>& points, const cv::Scalar& colour, double alpha) {
  std::vector<cv::Point> px;
  for (const auto& p : points) px.push_back(InArea(p.x, p.y));
  cv::Mat a = Area();
  cv::Mat layer = a.clone();
  cv::fillPoly(layer, std::vector<std::vector<cv::Point>>{px}, colour, cv::LINE_AA);
  cv::addWeighted(layer, alpha, a, 1.0 - alpha, 0.0, a);
}

void Plot::BandY(double y0, double y1, const cv::Scalar& colour, double alpha) {
  Fill({{x_lo_, y0}, {x_hi_, y0}, {x_hi_, y1}, {x_lo_, y1}}, colour, alpha);
}

void Plot::Dot(double x, double y, const cv::Scalar& colour, int radius_px) {
  cv::Mat a = Area();
  cv::circle(a, InArea(x, y), radius_px, colour, cv::FILLED, cv::LINE_AA);
}

void Plot::Cross(double x, double y, const cv::Scalar& colour, int h) {
  const cv::Point2d p = InArea(x, y);
  cv::Mat a = Area();
  cv::line(a, p - cv::Point2d(h, h), p + cv::Point2d(h, h), colour, 1, cv::LINE_AA);
  cv::line(a, p - cv::Point2d(h, -h), p + cv::Point2d(h, -h), colour, 1, cv::LINE_AA);
}

void Plot::Image(const cv::Mat& bgr, double x0, double x1, double y0, double y1) {
  FUSION_CHECK(bgr.type() == CV_8UC3 && !bgr.empty(), "Plot::Image: a BGR image");
  const cv::Point2d a = Px(x0, y_down_ ? y0 : y1), b = Px(x1, y_down_ ? y1 : y0);  // top-left, bottom-right
  const cv::Rect target(cv::Point(static_cast<int>(std::lround(a.x)), static_cast<int>(std::lround(a.y))),
                        cv::Point(static_cast<int>(std::lround(b.x)), static_cast<int>(std::lround(b.y))));
  if (target.width <= 0 || target.height <= 0) return;
  cv::Mat scaled;
  cv::resize(bgr, scaled, target.size(), 0, 0, cv::INTER_NEAREST);
  const cv::Rect visible = target & area_;
  if (visible.area() <= 0) return;
  scaled(visible - target.tl()).copyTo(image_(visible));
  cv::rectangle(image_, area_, kBlack, 1);  // the frame Axes drew, under the image's edge
}

void Plot::Text(double x, double y, const std::string& text, const cv::Scalar& colour, double scale) {
  cv::putText(image_, text, Px(x, y) + cv::Point2d(4, -4), cv::FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv::LINE_AA);
}

void Plot::Label(double x, double y, const std::string& text, const cv::Scalar& colour) {
  const cv::Point2d p = Px(x, y) + cv::Point2d(6, -6);
  Text(static_cast<int>(p.x), static_cast<int>(p.y), text, colour, true);
}

void Plot::Note(int px, int py, const std::string& text, const cv::Scalar& colour) {
  cv::putText(image_, text, cv::Point(area_.x + px, area_.y + py), cv::FONT_HERSHEY_SIMPLEX, 0.42, colour, 1, cv::LINE_AA);
}

void Plot::Text(int px, int py, const std::string& text, const cv::Scalar& colour, bool avoid_overlap) {
  int base = 0;
  const cv::Size size = cv::getTextSize(text, cv::FONT_HERSHEY_SIMPLEX, 0.45, 1, &base);
  cv::Rect box(px, py - size.height, size.width, size.height + base);
  // Labels of sensors a few centimetres apart would print over each other: move down a row.
  for (int tries = 0; avoid_overlap && tries < 12; ++tries) {
    const bool clash = std::any_of(labels_.begin(), labels_.end(), [&](const cv::Rect& r) { return (r & box).area() > 0; });
    if (!clash) break;
    box.y += size.height + 4;
  }
  labels_.push_back(box);
  cv::putText(image_, text, cv::Point(box.x, box.y + size.height), cv::FONT_HERSHEY_SIMPLEX, 0.45, colour, 1, cv::LINE_AA);
}

void Plot::Legend(const std::vector<LegendEntry>& entries, int corner) {
  if (entries.empty()) return;
  int width = 0, base = 0;
  for (const auto& e : entries)
    width = std::max(width, cv::getTextSize(e.label, cv::FONT_HERSHEY_SIMPLEX, 0.42, 1, &base).width);
  const int row = 18, w = std::min(width + 44, area_.width - 12), h = std::min(row * static_cast<int>(entries.size()) + 8, area_.height - 12);
  auto place = [&](int c) {
    return cv::Rect((c % 2 == 0) ? area_.x + 6 : area_.x + area_.width - w - 6,
                    (c < 2) ? area_.y + 6 : area_.y + area_.height - h - 6, w, h);
  };
  if (corner == kOutsideRight) {  // beside the plot: the image grows to the right
    cv::Mat wider(image_.rows, image_.cols + w + 12, CV_8UC3, cv::Scalar(255, 255, 255));
    image_.copyTo(wider(cv::Rect(0, 0, image_.cols, image_.rows)));
    image_ = wider;
    const int x = area_.x + area_.width + kRight, y = area_.y;
    DrawLegend(entries, cv::Rect(x, y, w, h));
    return;
  }
  if (corner < 0) {  // the corner that hides the least of what is drawn
    size_t best = 0;
    for (int c = 0; c < 4; ++c) {
      cv::Mat region;
      cv::inRange(image_(place(c)), cv::Scalar(250, 250, 250), cv::Scalar(255, 255, 255), region);
      const size_t white = static_cast<size_t>(cv::countNonZero(region));
      if (corner < 0 || white > best) best = white, corner = c;
    }
  }
  DrawLegend(entries, place(corner));
}

void Plot::DrawLegend(const std::vector<LegendEntry>& entries, const cv::Rect& box) {
  const int row = 18, x = box.x, y = box.y, w = box.width, h = box.height;
  cv::rectangle(image_, cv::Rect(x, y, w, h), cv::Scalar(255, 255, 255), cv::FILLED);
  cv::rectangle(image_, cv::Rect(x, y, w, h), cv::Scalar(120, 120, 120), 1);
  for (size_t i = 0; i < entries.size(); ++i) {
    const auto& e = entries[i];
    const int cy = y + 4 + row * static_cast<int>(i) + row / 2;
    switch (e.mark) {
      case Mark::kLine: cv::line(image_, {x + 6, cy}, {x + 30, cy}, e.colour, 2, cv::LINE_AA); break;
      case Mark::kDot: cv::circle(image_, {x + 18, cy}, 3, e.colour, cv::FILLED, cv::LINE_AA); break;
      case Mark::kCross:
        cv::line(image_, {x + 14, cy - 4}, {x + 22, cy + 4}, e.colour, 1, cv::LINE_AA);
        cv::line(image_, {x + 14, cy + 4}, {x + 22, cy - 4}, e.colour, 1, cv::LINE_AA);
        break;
      case Mark::kPatch:  // outlined: a white patch (free cells) shows too
        cv::rectangle(image_, cv::Rect(x + 6, cy - 6, 24, 12), e.colour, cv::FILLED);
        cv::rectangle(image_, cv::Rect(x + 6, cy - 6, 24, 12), cv::Scalar(150, 150, 150), 1);
        break;
    }
    cv::putText(image_, e.label, {x + 38, cy + 5}, cv::FONT_HERSHEY_SIMPLEX, 0.42, kBlack, 1, cv::LINE_AA);
  }
}

cv::Mat ColourBar(int height, double lo, double hi, const std::string& label, const std::string& title,
                  cv::Scalar (*colour)(double v, double lo, double hi)) {
  FUSION_CHECK(hi > lo, "ColourBar: empty range");
  Plot bar(150, height, 0.0, 1.0, lo, hi, false);
  cv::Mat strip(256, 1, CV_8UC3);
  for (int r = 0; r < strip.rows; ++r) {
    const double v = hi - (hi - lo) * (r + 0.5) / strip.rows;
    const cv::Scalar c = colour(v, lo, hi);
    strip.at<cv::Vec3b>(r, 0) =
        cv::Vec3b(static_cast<uchar>(c[0]), static_cast<uchar>(c[1]), static_cast<uchar>(c[2]));
  }
  bar.Axes("", label, title);
  bar.Image(strip, 0.0, 1.0, lo, hi);
  cv::Mat& img = bar.image();  // no x axis: the bar's width means nothing
  img(cv::Rect(0, img.rows - kBottom + 1, img.cols, kBottom - 1)).setTo(cv::Scalar(255, 255, 255));
  return img;
}

cv::Mat SideBySide(const std::vector<cv::Mat>& panels) {
  FUSION_CHECK(!panels.empty(), "SideBySide: no panels");
  int width = 0, height = 0;
  for (const auto& p : panels) width += p.cols, height = std::max(height, p.rows);
  cv::Mat out(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
  int x = 0;
  for (const auto& p : panels) {
    p.copyTo(out(cv::Rect(x, 0, p.cols, p.rows)));
    x += p.cols;
  }
  return out;
}

}  // namespace fusion::io
