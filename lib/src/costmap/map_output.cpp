#include "fusion/costmap/map_output.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>

#include "fusion/core/error.hpp"
#include "fusion/io/images.hpp"

namespace fusion::costmap {
namespace fs = std::filesystem;

std::string ToString(Layer layer) {
  switch (layer) {
    case Layer::kStatic: return "static";
    case Layer::kLidar: return "lidar";
    case Layer::kCamera: return "camera";
    case Layer::kFused: return "fused";
  }
  return "?";
}

std::vector<std::uint8_t> LayerPixels(const LayeredCostmap& costmap, Layer layer) {
  const std::size_t n = costmap.geometry().size();
  std::vector<std::uint8_t> px(n);
  auto trinary = [](bool known, bool occupied, bool free) {
    return !known ? kPixelUnknown : (occupied ? kPixelOccupied : (free ? kPixelFree : kPixelUnknown));
  };
  switch (layer) {
    case Layer::kStatic: {
      const auto& cost = costmap.static_cost().cells;
      const auto& known = costmap.static_known().cells;
      for (std::size_t i = 0; i < n; ++i)
        px[i] = trinary(known[i], cost[i] >= kCostObstacleThreshold, cost[i] == 0);
      break;
    }
    case Layer::kLidar:
    case Layer::kCamera: {
      const SensorLayer& s = layer == Layer::kLidar ? costmap.lidar() : costmap.camera();
      for (std::size_t i = 0; i < n; ++i)
        px[i] = trinary(s.observed.cells[i], s.cost.cells[i] >= kCostObstacleThreshold, true);
      break;
    }
    case Layer::kFused: {
      const auto& f = costmap.fused().cells;
      for (std::size_t i = 0; i < n; ++i)
        px[i] = trinary(f[i] != CellState::kUnknown, f[i] == CellState::kOccupied, f[i] == CellState::kFree);
      break;
    }
  }
  return px;
}

io::MapMetadata LayerMetadata(const GridGeometry& geometry, Layer layer) {
  io::MapMetadata md;
  md.image = ToString(layer) + ".pgm";
  md.resolution_m = geometry.resolution_m;
  md.origin = Pose2{geometry.origin_m.x(), geometry.origin_m.y(), 0.0};
  md.negate = false;
  md.mode = io::MapMode::kTrinary;
  md.occupied_thresh = kLayerOccupiedThresh;
  md.free_thresh = kLayerFreeThresh;
  return md;
}

LayerCosts LayerCostPixels(const LayeredCostmap& costmap, Layer layer) {
  FUSION_CHECK(layer != Layer::kFused, "the fused layer has no costs");
  const std::size_t n = costmap.geometry().size();
  LayerCosts out;
  out.pixels.resize(n);
  out.known.resize(n);
  const auto* cost = layer == Layer::kStatic ? &costmap.static_cost().cells
                                             : &(layer == Layer::kLidar ? costmap.lidar() : costmap.camera()).cost.cells;
  const auto* known = layer == Layer::kStatic ? &costmap.static_known().cells
                                              : &(layer == Layer::kLidar ? costmap.lidar() : costmap.camera()).observed.cells;
  for (std::size_t i = 0; i < n; ++i) {
    out.pixels[i] = static_cast<std::uint8_t>(255 - (*cost)[i]);
    out.known[i] = (*known)[i] ? 1 : 0;
  }
  return out;
}

io::MapMetadata LayerCostMetadata(const GridGeometry& geometry, Layer layer) {
  io::MapMetadata md = LayerMetadata(geometry, layer);
  md.image = ToString(layer) + "_cost.png";
  md.mode = io::MapMode::kScale;
  md.occupied_thresh = kCostOccupiedThresh;
  md.free_thresh = kCostFreeThresh;
  return md;
}

void WriteLayerMaps(const LayeredCostmap& costmap, const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw InputError("costmap: cannot create " + dir.string() + ": " + ec.message());
  const GridGeometry& g = costmap.geometry();
  for (Layer layer : {Layer::kStatic, Layer::kLidar, Layer::kCamera, Layer::kFused}) {
    io::WriteMapImage(dir / (ToString(layer) + ".yaml"), g.width, g.height, LayerPixels(costmap, layer),
                      LayerMetadata(g, layer));
    if (layer == Layer::kFused) continue;
    const LayerCosts costs = LayerCostPixels(costmap, layer);
    io::WriteScaleMapImage(dir / (ToString(layer) + "_cost.yaml"), g.width, g.height, costs.pixels, costs.known,
                           LayerCostMetadata(g, layer));
  }
}

void RenderOptions::Validate() const {
  if (max_side_px < 1) throw InputError("costmap: render max_side_px must be >= 1");
  if (!(robot_radius_m >= 0.0)) throw InputError("costmap: render robot_radius_m must be >= 0");
  if (!robot_polygon_m.empty() && robot_polygon_m.size() < 3)
    throw InputError("costmap: render robot_polygon_m needs >= 3 vertices, got " +
                     std::to_string(robot_polygon_m.size()));
}

cv::Mat RenderLayers(const LayeredCostmap& costmap, const std::vector<Pose2>& path, const RenderOptions& options) {
  options.Validate();
  const GridGeometry& g = costmap.geometry();
  const int scale = std::max(1, options.max_side_px / std::max(1, std::max(g.width, g.height)));
  const int legend_h = 28;
  cv::Mat img(g.height * scale + legend_h, g.width * scale, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Vec3b kUnknown(190, 190, 190), kFree(255, 255, 255), kStatic(0, 0, 0), kLidar(0, 170, 0),
      kCamera(0, 0, 230), kBoth(0, 200, 230);
  const auto& sc = costmap.static_cost().cells;
  const auto& sk = costmap.static_known().cells;
  const auto& lc = costmap.lidar().cost.cells;
  const auto& cc = costmap.camera().cost.cells;
  const auto& f = costmap.fused().cells;
  for (int r = 0; r < g.height; ++r) {
    for (int c = 0; c < g.width; ++c) {
      const std::size_t i = g.Index(c, r);
      cv::Vec3b colour = f[i] == CellState::kUnknown ? kUnknown : kFree;
      const bool lidar = lc[i] >= kCostObstacleThreshold, camera = cc[i] >= kCostObstacleThreshold;
      if (lidar && camera) colour = kBoth;
      else if (lidar) colour = kLidar;
      else if (camera) colour = kCamera;
      if (sk[i] && sc[i] >= kCostObstacleThreshold) colour = kStatic;
      const int y0 = (g.height - 1 - r) * scale, x0 = c * scale;
      for (int dy = 0; dy < scale; ++dy)
        for (int dx = 0; dx < scale; ++dx) img.at<cv::Vec3b>(y0 + dy, x0 + dx) = colour;
    }
  }
  const auto to_px = [&](const Vec2& p) {
    const Vec2 u = (p - g.origin_m) / g.resolution_m * scale;
    return cv::Point(static_cast<int>(std::lround(u.x())), static_cast<int>(std::lround(g.height * scale - u.y())));
  };
  const cv::Scalar kPath(200, 90, 0);
  for (std::size_t k = 1; k < path.size(); ++k)
    cv::line(img, to_px(path[k - 1].translation()), to_px(path[k].translation()), kPath, 1, cv::LINE_AA);
  if (!path.empty()) {
    const Pose2& p = path.back();
    if (options.robot_polygon_m.empty()) {
      const int radius_px =
          std::max(2, static_cast<int>(std::lround(options.robot_radius_m / g.resolution_m * scale)));
      cv::circle(img, to_px(p.translation()), radius_px, kPath, 1, cv::LINE_AA);
    } else {
      std::vector<cv::Point> outline;
      for (const Vec2& v : options.robot_polygon_m) outline.push_back(to_px(p.transform(v)));
      cv::polylines(img, outline, true, kPath, 1, cv::LINE_AA);
    }
    const Vec2 nose = p.translation() + Vec2(std::cos(p.theta), std::sin(p.theta)) * std::max(options.robot_radius_m, g.resolution_m * 3);
    cv::line(img, to_px(p.translation()), to_px(nose), kPath, 1, cv::LINE_AA);
  }
  // Legend.
  const int y = g.height * scale + 4;
  int x = 4;
  const struct {
    cv::Vec3b colour;
    const char* label;
  } items[] = {{kStatic, "static"}, {kLidar, "LiDAR"}, {kCamera, "camera"}, {kBoth, "both"}, {kUnknown, "unknown"}};
  for (const auto& it : items) {
    cv::rectangle(img, cv::Rect(x, y, 18, 18), cv::Scalar(it.colour[0], it.colour[1], it.colour[2]), cv::FILLED);
    cv::rectangle(img, cv::Rect(x, y, 18, 18), cv::Scalar(0, 0, 0), 1);
    cv::putText(img, it.label, cv::Point(x + 22, y + 14), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    x += 22 + 8 * static_cast<int>(std::string(it.label).size()) + 16;
  }
  cv::putText(img, "path", cv::Point(x + 22, y + 14), cv::FONT_HERSHEY_SIMPLEX, 0.45, kPath, 1, cv::LINE_AA);
  cv::line(img, cv::Point(x, y + 9), cv::Point(x + 18, y + 9), kPath, 2);
  return img;
}

}  // namespace fusion::costmap
