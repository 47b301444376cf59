// The OpenCV adapter of the track module: figures only.
#include "fusion/track/figure.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "fusion/core/error.hpp"
#include "fusion/io/images.hpp"

namespace fusion::track {
namespace {

// Ten colours that stay apart on white (Tableau 10, BGR).
const cv::Scalar kPalette[10] = {{180, 119, 31}, {14, 127, 255}, {44, 160, 44}, {40, 39, 214}, {189, 103, 148},
                                 {75, 86, 140},  {194, 119, 227}, {127, 127, 127}, {34, 189, 188}, {207, 190, 23}};
const cv::Scalar kPointColour(175, 175, 175), kAxis(0, 0, 0), kGrid(230, 230, 230);

cv::Scalar ColourOf(std::int64_t id) { return kPalette[static_cast<size_t>(id % 10)]; }

// A "nice" tick step (1, 2 or 5 x 10^k) giving about `target` ticks over `span`.
double NiceStep(double span, int target) {
  const double raw = span / std::max(1, target);
  const double p = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * p >= raw) return m * p;
  return 10.0 * p;
}

std::string Format(double v) {
  std::ostringstream s;
  s.precision(3);
  s << (std::abs(v) < 1e-9 ? 0.0 : v);
  return s.str();
}

void Text(cv::Mat& img, const std::string& s, cv::Point at, double scale = 0.45, cv::Scalar c = kAxis) {
  cv::putText(img, s, at, cv::FONT_HERSHEY_SIMPLEX, scale, c, 1, cv::LINE_AA);
}

}  // namespace

void TrackFigureOptions::Validate() const {
  if (plot_side_px < 100 || plot_side_px > 8000) throw InputError("track figure: plot_side_px must be in [100, 8000]");
  if (!(margin_m >= 0.0) || !std::isfinite(margin_m)) throw InputError("track figure: margin_m must be >= 0");
  if (max_legend_ids < 0) throw InputError("track figure: max_legend_ids must be >= 0");
}

cv::Mat RenderTracksFigure(const std::vector<Vec2>& points_m, const std::vector<io::TrackRecord>& all_rows,
                           const TrackFigureOptions& options) {
  options.Validate();
  std::map<std::int64_t, std::vector<const io::TrackRecord*>> by_id;
  for (const io::TrackRecord& r : all_rows)
    if ((!options.confirmed_only || r.confirmed) && (!options.moving_only || r.moving)) by_id[r.id].push_back(&r);
  Vec2 lo(1e300, 1e300), hi(-1e300, -1e300);
  for (const Vec2& p : points_m) {
    if (!p.allFinite()) continue;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  for (const auto& [id, rows] : by_id)
    for (const io::TrackRecord* r : rows) {
      lo = lo.cwiseMin(Vec2(r->x_m - r->radius_m, r->y_m - r->radius_m));
      hi = hi.cwiseMax(Vec2(r->x_m + r->radius_m, r->y_m + r->radius_m));
    }
  if (!(lo.x() <= hi.x())) throw InputError("track figure: nothing to draw (no point and no track row)");
  lo -= Vec2::Constant(options.margin_m);
  hi += Vec2::Constant(options.margin_m);
  const Vec2 span = (hi - lo).cwiseMax(Vec2::Constant(1e-3));
  const double px_per_m = options.plot_side_px / std::max(span.x(), span.y());
  const int pw = static_cast<int>(std::ceil(span.x() * px_per_m)), ph = static_cast<int>(std::ceil(span.y() * px_per_m));
  const int left = 70, top = options.title.empty() ? 16 : 40, bottom = 60, legend_w = 230;
  const int W = left + pw + 20 + legend_w, H = std::max(top + ph + bottom, 420);
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  const auto to_px = [&](double x, double y) {
    return cv::Point(left + static_cast<int>(std::lround((x - lo.x()) * px_per_m)),
                     top + ph - static_cast<int>(std::lround((y - lo.y()) * px_per_m)));
  };

  // Grid, axes and ticks (metres).
  const double step = NiceStep(std::max(span.x(), span.y()), 8);
  for (double x = std::ceil(lo.x() / step) * step; x <= hi.x(); x += step) {
    cv::line(img, to_px(x, lo.y()), to_px(x, hi.y()), kGrid, 1);
    const cv::Point p = to_px(x, lo.y());
    cv::line(img, p, p + cv::Point(0, 5), kAxis, 1);
    Text(img, Format(x), p + cv::Point(-10, 20), 0.4);
  }
  for (double y = std::ceil(lo.y() / step) * step; y <= hi.y(); y += step) {
    cv::line(img, to_px(lo.x(), y), to_px(hi.x(), y), kGrid, 1);
    const cv::Point p = to_px(lo.x(), y);
    cv::line(img, p, p - cv::Point(5, 0), kAxis, 1);
    Text(img, Format(y), p + cv::Point(-50, 4), 0.4);
  }
  cv::rectangle(img, to_px(lo.x(), hi.y()), to_px(hi.x(), lo.y()), kAxis, 1);
  Text(img, "x [m]", cv::Point(left + pw / 2 - 15, top + ph + 40), 0.5);
  Text(img, "y [m]", cv::Point(8, top + ph + 24), 0.5);  // under the y tick labels, clear of them
  if (!options.title.empty()) Text(img, options.title, cv::Point(left, 26), 0.55);

  for (const Vec2& p : points_m)
    if (p.allFinite()) {
      const cv::Point q = to_px(p.x(), p.y());
      cv::rectangle(img, q, q, kPointColour, cv::FILLED);
    }
  for (const auto& [id, rows] : by_id) {
    const cv::Scalar c = ColourOf(id);
    for (size_t k = 1; k < rows.size(); ++k)
      cv::line(img, to_px(rows[k - 1]->x_m, rows[k - 1]->y_m), to_px(rows[k]->x_m, rows[k]->y_m), c, 2, cv::LINE_AA);
    cv::circle(img, to_px(rows.front()->x_m, rows.front()->y_m), 4, c, 1, cv::LINE_AA);
    const io::TrackRecord& last = *rows.back();
    cv::circle(img, to_px(last.x_m, last.y_m), std::max(2, static_cast<int>(std::lround(last.radius_m * px_per_m))), c,
               cv::FILLED, cv::LINE_AA);
  }

  // Scale bar under the plot.
  const double bar_m = NiceStep(span.x(), 4);
  const cv::Point b0(left + pw - static_cast<int>(bar_m * px_per_m), top + ph + 50);
  cv::line(img, b0, b0 + cv::Point(static_cast<int>(bar_m * px_per_m), 0), kAxis, 3);
  Text(img, Format(bar_m) + " m", b0 + cv::Point(-60, 5), 0.45);

  // Legend panel.
  int x = left + pw + 20, y = top + 14;
  Text(img, "legend", cv::Point(x, y), 0.5);
  y += 22;
  cv::rectangle(img, cv::Point(x + 8, y - 4), cv::Point(x + 10, y - 2), kPointColour, cv::FILLED);
  Text(img, "scan points", cv::Point(x + 28, y), 0.42);
  y += 20;
  cv::circle(img, cv::Point(x + 9, y - 4), 4, kAxis, 1, cv::LINE_AA);
  Text(img, "track start", cv::Point(x + 28, y), 0.42);
  y += 20;
  cv::circle(img, cv::Point(x + 9, y - 4), 5, kAxis, cv::FILLED, cv::LINE_AA);
  Text(img, "last position, radius", cv::Point(x + 28, y), 0.42);
  y += 24;
  Text(img, std::string(options.confirmed_only ? "confirmed " : "") + (options.moving_only ? "moving " : "") + "tracks: " +
                std::to_string(by_id.size()),
       cv::Point(x, y), 0.42);
  y += 20;
  int listed = 0;
  for (const auto& [id, rows] : by_id) {
    if (listed == options.max_legend_ids || y > H - 30) break;
    cv::line(img, cv::Point(x, y - 4), cv::Point(x + 20, y - 4), ColourOf(id), 2, cv::LINE_AA);
    Text(img, "id " + std::to_string(id) + " (" + std::to_string(rows.size()) + " rows)", cv::Point(x + 28, y), 0.4);
    y += 17;
    ++listed;
  }
  if (listed < static_cast<int>(by_id.size())) {
    Text(img, "+" + std::to_string(by_id.size() - static_cast<size_t>(listed)) + " more: colour = id mod 10", cv::Point(x, y), 0.4);
    y += 17;
    for (int k = 0; k < 10; ++k)
      cv::line(img, cv::Point(x + k * 20, y), cv::Point(x + k * 20 + 16, y), kPalette[k], 3);
  }
  return img;
}

void WriteTracksFigure(const std::filesystem::path& png, const std::vector<Vec2>& points_m,
                       const std::vector<io::TrackRecord>& rows, const TrackFigureOptions& options) {
  io::WritePng(png, RenderTracksFigure(points_m, rows, options));
}

}  // namespace fusion::track
