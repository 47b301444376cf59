#include "figures.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <regex>
#include <sstream>

#include "fusion/core/error.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/map.hpp"
#include "fusion/io/plot.hpp"

namespace fs = std::filesystem;

namespace fusion::apps {
namespace {

const cv::Scalar kLaser(200, 90, 0), kCamera(0, 140, 255), kFused(0, 0, 0), kRing(200, 200, 200),
    kBeamPixel(255, 0, 255), kNoDepth(220, 245, 255), kUnknown(235, 205, 160);

std::string Fmt(const char* fmt, double a, double b = 0.0) {
  char text[160];
  std::snprintf(text, sizeof text, fmt, a, b);
  return text;
}

cv::Vec3b Turbo(double v, double lo, double hi) {
  const double f = std::clamp((v - lo) / (hi - lo), 0.0, 1.0);
  cv::Mat one(1, 1, CV_8UC1, cv::Scalar(std::round(f * 255.0))), c;
  cv::applyColorMap(one, c, cv::COLORMAP_TURBO);
  return c.at<cv::Vec3b>(0, 0);
}
cv::Scalar TurboScalar(double v, double lo, double hi) {
  const cv::Vec3b c = Turbo(v, lo, hi);
  return {static_cast<double>(c[0]), static_cast<double>(c[1]), static_cast<double>(c[2])};
}
cv::Scalar CostGrey(double v, double, double) {
  const double g = 255.0 - std::clamp(v, 0.0, 255.0);
  return {g, g, g};
}

bool Finite(float r) { return std::isfinite(r) && r > 0.0f; }

// One camera's panel: its depth frame coloured by depth inside the height band (grey outside it or
// dropped as a flying pixel), and the pixel that sets each camera_scan beam this camera decided.
cv::Mat CameraPanel(const ScanFigureInput& in, const FigureCamera& fc, int* beams_set) {
  const project::DepthCamera& cam = *fc.camera;
  const int w = cam.camera.width, h = cam.camera.height;
  const double lo = in.options.range_min_m, hi = in.options.range_max_m;
  cv::Mat colour(h, w, CV_8UC3, cv::Scalar(kNoDepth[0], kNoDepth[1], kNoDepth[2]));
  std::vector<cv::Point2d> beam_pixels;
  if (!fc.depth.empty()) {
    // The frame projected as the scan projected it, with its points kept.
    DepthImageView view;
    view.data = fc.depth.ptr<std::uint16_t>();
    view.width = fc.depth.cols;
    view.height = fc.depth.rows;
    view.stride = static_cast<int>(fc.depth.step1());
    view.depth_scale = cam.depth_scale;
    project::ScanAccumulator acc(in.grid, in.options.min_support_px);
    project::ProjectionScratch scratch;
    Points3f cloud_laser;
    project::ProjectionPoints points;
    points.cloud_laser = &cloud_laser;
    project::AccumulateDepthFrame(cam.rays, view, in.options, &acc, &scratch, points);

    // Valid depth: grey by depth (the band's pixels are coloured below).
    cv::Mat index(h, w, CV_8UC1, cv::Scalar(0)), turbo;
    cv::Mat valid(h, w, CV_8UC1, cv::Scalar(0));
    for (int v = 0; v < h; ++v) {
      const std::uint16_t* row = fc.depth.ptr<std::uint16_t>(v);
      for (int u = 0; u < w; ++u) {
        const double d = row[u] * cam.depth_scale;
        if (row[u] == 0 || d < lo || d > hi) continue;
        const double f = (d - lo) / (hi - lo);
        index.at<uchar>(v, u) = static_cast<uchar>(std::round(f * 255.0));
        valid.at<uchar>(v, u) = 1;
        const uchar g = static_cast<uchar>(70 + 150 * f);
        colour.at<cv::Vec3b>(v, u) = cv::Vec3b(g, g, g);
      }
    }
    cv::applyColorMap(index, turbo, cv::COLORMAP_TURBO);
    // The binned points back into the image: their pixels in colour, and per beam the point whose
    // planar range is the beam's camera_scan range (the beam's deciding pixel, when this camera
    // decided it: the other camera's frame may have been nearer).
    std::vector<double> best_diff(static_cast<size_t>(in.grid.count),
                                  std::numeric_limits<double>::infinity());
    std::vector<cv::Point2d> best_px(static_cast<size_t>(in.grid.count));
    for (const Vec3f& p : cloud_laser) {
      const std::optional<Vec2> uv = cam.camera.Project(fc.T_cam_laser * p.cast<double>());
      if (!uv) continue;
      const int u = static_cast<int>(std::lround(uv->x())), v = static_cast<int>(std::lround(uv->y()));
      if (u < 0 || v < 0 || u >= w || v >= h) continue;
      if (valid.at<uchar>(v, u)) colour.at<cv::Vec3b>(v, u) = turbo.at<cv::Vec3b>(v, u);
      const int b = in.grid.BeamOf(std::atan2(p.y(), p.x()));
      if (b < 0 || static_cast<size_t>(b) >= in.camera_m.size() || !Finite(in.camera_m[b])) continue;
      const double diff = std::abs(std::hypot(p.x(), p.y()) - in.camera_m[b]);
      if (diff < best_diff[b]) best_diff[b] = diff, best_px[b] = {uv->x(), uv->y()};
    }
    constexpr double kSameRangeM = 1e-3;  // float planar ranges of the same point
    for (size_t b = 0; b < best_px.size(); ++b)
      if (best_diff[b] < kSameRangeM) beam_pixels.push_back(best_px[b]);
  }
  *beams_set = static_cast<int>(beam_pixels.size());

  io::Plot plot(960, 640, -0.5, w - 0.5, -0.5, h - 0.5, true);
  plot.SetYDown(true);
  const std::string when =
      fc.depth.empty() ? std::string("no frame within --max-age")
                       : Fmt("its frame at t = %.3f s", NsToSeconds(fc.frame_t_ns - in.t_ns) + in.t_s);
  plot.Axes("u [px]", "v [px]",
            cam.name + " (" + when + "): " + std::to_string(beam_pixels.size()) + " of " +
                std::to_string(in.grid.count) + " camera_scan beams set by its pixels");
  plot.Image(colour, -0.5, w - 0.5, -0.5, h - 0.5);
  for (const cv::Point2d& p : beam_pixels) plot.Dot(p.x, p.y, kBeamPixel, 2);
  const cv::Vec3b mid = Turbo(0.5 * (lo + hi), lo, hi);
  plot.Legend({{Fmt("in the height band %.2f..%.2f m (colour: depth)", in.options.min_height_m,
                    in.options.max_height_m),
                cv::Scalar(mid[0], mid[1], mid[2]), io::Plot::Mark::kPatch},
               {"outside the band, or a flying pixel (grey: depth)", cv::Scalar(140, 140, 140),
                io::Plot::Mark::kPatch},
               {Fmt("no depth within --range-min..--range-max (%.2f..%.1f m)", lo, hi), kNoDepth,
                io::Plot::Mark::kPatch},
               {"the pixel that sets a camera_scan beam", kBeamPixel, io::Plot::Mark::kDot}},
              io::Plot::kOutsideRight);
  return plot.image();
}

// Top view of the laser frame: the three scans of the instant on range rings and bearings.
cv::Mat PolarPlot(const ScanFigureInput& in) {
  double reach = 1.0;
  for (const auto* scan : {&in.laser_m, &in.camera_m, &in.fused_m})
    for (const float r : *scan)
      if (Finite(r)) reach = std::max(reach, static_cast<double>(r));
  reach = std::min(reach, 2.0 * in.options.range_max_m) * 1.05;
  io::Plot plot(900, 860, -reach, reach, -reach, reach, true);
  const std::string source = in.laser_stream ? "'" + *in.laser_stream + "'" : std::string("the cameras");
  plot.Axes("x [m] (" + in.laser_frame + " frame, forward)", "y [m] (left)",
            Fmt("scans at t = %.3f s on the beams of ", in.t_s) + source);
  const double ring = io::NiceStep(reach, 4);
  for (double r = ring; r <= reach + 1e-9; r += ring) {
    std::vector<cv::Point2d> circle;
    for (int k = 0; k <= 120; ++k) circle.push_back({r * std::cos(k * kPi / 60), r * std::sin(k * kPi / 60)});
    plot.Polyline(circle, true, kRing);
    plot.Text(r * std::cos(0.3), r * std::sin(0.3), Fmt("%g m", r), cv::Scalar(120, 120, 120), 0.4);
  }
  for (int deg = 0; deg < 360; deg += 30) {
    const double a = deg * kPi / 180.0;
    plot.Line(0, 0, reach * std::cos(a), reach * std::sin(a), kRing);
  }
  const auto point = [&](size_t i, float r) {
    const double a = in.grid.Angle(static_cast<int>(i));
    return cv::Point2d(r * std::cos(a), r * std::sin(a));
  };
  for (size_t i = 0; i < in.laser_m.size(); ++i)
    if (Finite(in.laser_m[i])) plot.Dot(point(i, in.laser_m[i]).x, point(i, in.laser_m[i]).y, kLaser, 2);
  for (size_t i = 0; i < in.camera_m.size(); ++i)
    if (Finite(in.camera_m[i])) plot.Dot(point(i, in.camera_m[i]).x, point(i, in.camera_m[i]).y, kCamera, 2);
  // The fused scan as lines between neighbouring returns, broken at gaps and at range jumps
  // (an object's edge: no surface between), over the laser's and the cameras' returns.
  std::vector<cv::Point2d> run;
  for (size_t i = 0; i <= in.fused_m.size(); ++i) {
    const bool ret = i < in.fused_m.size() && Finite(in.fused_m[i]);
    const bool jump = ret && i > 0 && Finite(in.fused_m[i - 1]) &&
                      std::abs(in.fused_m[i] - in.fused_m[i - 1]) > 0.2 + 0.05 * in.fused_m[i];
    if (!ret || jump) {
      if (run.size() >= 2) plot.Polyline(run, false, kFused, 1);
      run.clear();
    }
    if (ret) run.push_back(point(i, in.fused_m[i]));
  }
  plot.Cross(0, 0, kFused, 6);
  std::vector<io::Plot::LegendEntry> legend;
  if (in.laser_stream)
    legend.push_back({"laser returns (" + *in.laser_stream + ")", kLaser, io::Plot::Mark::kDot});
  legend.push_back({"camera_scan (depth in the height band)", kCamera, io::Plot::Mark::kDot});
  legend.push_back({"fused_scan (nearer of the two per beam)", kFused, io::Plot::Mark::kLine});
  legend.push_back(
      {Fmt("range rings every %g m, bearings every 30 deg", ring), kRing, io::Plot::Mark::kLine});
  legend.push_back({"laser frame origin", kFused, io::Plot::Mark::kCross});
  plot.Legend(legend, io::Plot::kOutsideRight);
  return plot.image();
}

std::string CsvRange(float r) { return Finite(r) ? Fmt("%.4f", r) : std::string("nan"); }

// The costmap frame's name from the summary.json written beside the maps.
std::string FrameOfSummary(const fs::path& final_dir) {
  std::ifstream f(final_dir / "summary.json");
  std::stringstream text;
  text << f.rdbuf();
  std::smatch m;
  const std::string s = text.str();
  if (std::regex_search(s, m, std::regex("\"frame\": \"([^\"]*)\""))) return m[1];
  return "pose";
}

// A layer's panel. Cost layers: their `mode: scale` PNG as written (grey 255 - cost, alpha 0 where
// unknown), the costs themselves rather than map_server's reading of them; the fused layer: its
// trinary map (free, occupied, unknown).
cv::Mat LayerPanel(const fs::path& yaml, const std::string& title, const std::string& frame, bool trinary,
                   bool legend) {
  const io::OccupancyGrid grid = io::ReadMap(yaml);  // geometry (and the fused layer's states)
  cv::Mat img(grid.height, grid.width, CV_8UC3);
  const cv::Vec3b unknown(static_cast<uchar>(kUnknown[0]), static_cast<uchar>(kUnknown[1]),
                          static_cast<uchar>(kUnknown[2]));
  if (trinary) {
    for (int row = 0; row < grid.height; ++row)
      for (int col = 0; col < grid.width; ++col) {
        const int occ = grid.at(col, row);
        const uchar g = occ >= 65 ? 0 : 255;
        img.at<cv::Vec3b>(grid.height - 1 - row, col) = occ < 0 ? unknown : cv::Vec3b(g, g, g);
      }
  } else {
    fs::path png = yaml;
    png.replace_extension(".png");
    const cv::Mat rgba = cv::imread(png.string(), cv::IMREAD_UNCHANGED);
    FUSION_CHECK(rgba.type() == CV_8UC4 && rgba.cols == grid.width && rgba.rows == grid.height,
                 png.string() + ": not the scale map fusion-project wrote");
    for (int r = 0; r < grid.height; ++r)
      for (int c = 0; c < grid.width; ++c) {
        const cv::Vec4b p = rgba.at<cv::Vec4b>(r, c);
        img.at<cv::Vec3b>(r, c) = p[3] == 0 ? unknown : cv::Vec3b(p[0], p[0], p[0]);
      }
  }
  const double x0 = grid.origin.x, y0 = grid.origin.y;
  const double x1 = x0 + grid.width * grid.resolution_m, y1 = y0 + grid.height * grid.resolution_m;
  // As tall as the map's aspect wants (the plot's margins: 90 px across, 86 down).
  const int height = std::clamp(static_cast<int>(470.0 * (y1 - y0) / (x1 - x0)) + 86, 320, 900);
  io::Plot plot(560, height, x0, x1, y0, y1, true);
  plot.Axes("x [m] (" + frame + " frame)", "y [m]", title);
  plot.Image(img, x0, x1, y0, y1);
  // Beside the plot, not over the map: the cost panels share one legend (beside the last of them).
  if (trinary)
    plot.Legend({{"free", cv::Scalar(255, 255, 255), io::Plot::Mark::kPatch},
                 {"occupied", cv::Scalar(0, 0, 0), io::Plot::Mark::kPatch},
                 {"unknown", kUnknown, io::Plot::Mark::kPatch}},
                io::Plot::kOutsideRight);
  else if (legend)
    plot.Legend({{"cost 0 (white) .. 255 (black)", cv::Scalar(200, 200, 200), io::Plot::Mark::kPatch},
                 {"an obstacle: cost 128 and above", cv::Scalar(90, 90, 90), io::Plot::Mark::kPatch},
                 {"unknown (never observed)", kUnknown, io::Plot::Mark::kPatch}},
                io::Plot::kOutsideRight);
  return plot.image();
}

}  // namespace

void WriteScanFigures(const ScanFigureInput& in, const fs::path& out_dir) {
  std::vector<cv::Mat> panels;
  std::string json = "{\n  \"timestamp_ns\": " + std::to_string(in.t_ns) + ",\n  \"cameras\": {";
  for (const FigureCamera& c : in.cameras) {
    int beams = 0;
    panels.push_back(CameraPanel(in, c, &beams));
    json += std::string(panels.size() > 1 ? "," : "") + "\n    \"" + c.camera->name +
            "\": {\"beams_set\": " + std::to_string(beams) + ", \"frame_timestamp_ns\": " +
            (c.depth.empty() ? std::string("null") : std::to_string(c.frame_t_ns)) + "}";
  }
  json += "\n  }\n}\n";
  io::WriteTextFile(out_dir / "virtual_scan.json", json);
  if (!panels.empty()) {
    // The panels one above the other, the colour bar beside them.
    int width = 0, height = 0;
    for (const auto& p : panels) width = std::max(width, p.cols), height += p.rows;
    cv::Mat stack(height, width, CV_8UC3, cv::Scalar(255, 255, 255));
    int y = 0;
    for (const auto& p : panels) p.copyTo(stack(cv::Rect(0, y, p.cols, p.rows))), y += p.rows;
    const cv::Mat bar = io::ColourBar(std::min(height, 640), in.options.range_min_m, in.options.range_max_m,
                                      "depth [m]", "depth", &TurboScalar);
    io::WritePng(out_dir / "virtual_scan.png", io::SideBySide({stack, bar}));
  }
  io::WritePng(out_dir / "scan_polar.png", PolarPlot(in));
  std::string csv = "#timestamp [ns],beam,angle [rad],laser [m],camera_scan [m],fused_scan [m]\n";
  for (int i = 0; i < in.grid.count; ++i) {
    const auto at = [&](const std::vector<float>& v) {
      return static_cast<size_t>(i) < v.size() ? v[i] : std::numeric_limits<float>::quiet_NaN();
    };
    csv += std::to_string(in.t_ns) + "," + std::to_string(i) + "," + Fmt("%.6f", in.grid.Angle(i)) + "," +
           CsvRange(at(in.laser_m)) + "," + CsvRange(at(in.camera_m)) + "," + CsvRange(at(in.fused_m)) + "\n";
  }
  io::WriteTextFile(out_dir / "scan_polar.csv", csv);
}

void WriteLayersFigure(const fs::path& final_dir) {
  const std::string frame = FrameOfSummary(final_dir);
  std::vector<cv::Mat> panels;
  for (const auto& [file, title] :
       std::vector<std::pair<std::string, std::string>>{{"static_cost.yaml", "static layer"},
                                                        {"lidar_cost.yaml", "LiDAR layer"},
                                                        {"camera_cost.yaml", "camera layer"}})
    panels.push_back(LayerPanel(final_dir / file, title, frame, false, file == "camera_cost.yaml"));
  panels.push_back(LayerPanel(final_dir / "fused.yaml", "fused: free iff static 0, both sensors < 128", frame,
                              true, true));
  panels.push_back(io::ColourBar(panels.front().rows, 0.0, 255.0, "cost", "cost", &CostGrey));
  io::WritePng(final_dir / "layers.png", io::SideBySide(panels));
}

}  // namespace fusion::apps
