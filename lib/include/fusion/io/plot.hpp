#pragma once
// A small metric plot on an OpenCV image for the tools' figures: a panel with data ranges, axes
// with ticks at round steps and their values, axis labels, a title, and a legend that lists what
// was drawn. Drawing is in data units (metres, pixels, ...); y grows upwards as in a plot.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace fusion::io {

/// A round step (1, 2 or 5 times a power of ten) that splits `span` into about `ticks` parts.
double NiceStep(double span, int ticks);

class Plot {
 public:
  enum class Mark { kLine, kDot, kCross, kPatch };
  struct LegendEntry {
    std::string label;
    cv::Scalar colour;
    Mark mark = Mark::kLine;
  };

  /// A width x height BGR image (white) whose plot area shows [x_lo, x_hi] x [y_lo, y_hi]. With
  /// `equal_aspect` one data unit has the same length on both axes (the ranges grow to fit).
  Plot(int width, int height, double x_lo, double x_hi, double y_lo, double y_hi, bool equal_aspect);

  /// y grows downwards (y_lo at the top), as image rows do: for figures drawn over an image in
  /// pixel coordinates. Call before drawing.
  void SetYDown(bool down) { y_down_ = down; }
  /// The image pixel of a data point. Lines, fills and marks are clipped at the plot area.
  cv::Point2d Px(double x, double y) const;
  double x_lo() const { return x_lo_; }
  double x_hi() const { return x_hi_; }
  double y_lo() const { return y_lo_; }
  double y_hi() const { return y_hi_; }

  /// Grid, frame, ticks with their values, axis labels and the title (call first).
  void Axes(const std::string& x_label, const std::string& y_label, const std::string& title);
  void Line(double x0, double y0, double x1, double y1, const cv::Scalar& colour, int thickness = 1);
  void Polyline(const std::vector<cv::Point2d>& points_data, bool closed, const cv::Scalar& colour, int thickness = 1);
  /// A filled polygon blended with `alpha` (0..1) over what is drawn.
  void Fill(const std::vector<cv::Point2d>& points_data, const cv::Scalar& colour, double alpha);
  /// A horizontal band y_lo..y_hi across the plot, blended.
  void BandY(double y0, double y1, const cv::Scalar& colour, double alpha);
  void Dot(double x, double y, const cv::Scalar& colour, int radius_px = 2);
  void Cross(double x, double y, const cv::Scalar& colour, int half_px = 4);
  /// A BGR image stretched over the data rectangle [x0, x1] x [y0, y1] (its first row at y1, or
  /// at y0 with SetYDown), nearest-neighbour, clipped at the plot area.
  void Image(const cv::Mat& bgr, double x0, double x1, double y0, double y1);
  void Text(double x, double y, const std::string& text, const cv::Scalar& colour, double scale = 0.45);
  /// A label beside a data point, moved down past the labels placed before it so that labels
  /// of points close together stay readable.
  void Label(double x, double y, const std::string& text, const cv::Scalar& colour);
  /// Text at a pixel position inside the plot area (from its top-left corner).
  void Note(int px, int py, const std::string& text, const cv::Scalar& colour = cv::Scalar(0, 0, 0));
  /// The legend in a corner of the plot area: 0 top-left, 1 top-right, 2 bottom-left,
  /// 3 bottom-right, -1 the corner where it hides the least of what is drawn, kOutsideRight
  /// beside the plot area (the image grows to the right). Call it last.
  static constexpr int kOutsideRight = 4;
  void Legend(const std::vector<LegendEntry>& entries, int corner = -1);

  cv::Mat& image() { return image_; }
  const cv::Mat& image() const { return image_; }

 private:
  void Text(int px, int py, const std::string& text, const cv::Scalar& colour, bool avoid_overlap);
  void DrawLegend(const std::vector<LegendEntry>& entries, const cv::Rect& box);
  cv::Mat Area();
  cv::Point2d InArea(double x, double y) const;
  cv::Mat image_;
  cv::Rect area_;
  std::vector<cv::Rect> labels_;
  double x_lo_, x_hi_, y_lo_, y_hi_;
  bool y_down_ = false;
};

/// A vertical colour bar: a narrow plot whose y axis (`label`, e.g. "depth [m]") spans [lo, hi]
/// in the colours colour(v) gives, `height` pixels tall like the figure it stands beside.
cv::Mat ColourBar(int height, double lo, double hi, const std::string& label, const std::string& title,
                  cv::Scalar (*colour)(double v, double lo, double hi));

/// Panels side by side (heights padded to the tallest), for figures of several plots.
cv::Mat SideBySide(const std::vector<cv::Mat>& panels);

}  // namespace fusion::io
