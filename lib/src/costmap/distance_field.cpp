#include "fusion/costmap/distance_field.hpp"

#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <string>

#include "fusion/core/error.hpp"

namespace fusion::costmap {

void DistanceFieldOptions::Validate() const {
  if (!(max_distance_m > 0.0))
    throw InputError("costmap: distance field max_distance_m must be > 0, got " + std::to_string(max_distance_m));
}

void InflationOptions::Validate() const {
  if (!(robot_radius_m >= 0.0)) throw InputError("costmap: inflation robot_radius_m must be >= 0");
  if (!(inflation_radius_m >= robot_radius_m))
    throw InputError("costmap: inflation_radius_m must be >= robot_radius_m");
  if (!(cost_scaling_factor > 0.0)) throw InputError("costmap: inflation cost_scaling_factor must be > 0");
}

DistanceField ComputeDistanceField(const Grid<CellState>& fused, const DistanceFieldOptions& options) {
  options.Validate();
  const GridGeometry& g = fused.geometry;
  FUSION_CHECK(fused.cells.size() == g.size(), "fused grid size does not match its geometry");
  Grid<float> out(g, static_cast<float>(options.max_distance_m));
  if (g.size() == 0) return DistanceField(g, std::move(out));
  // distanceTransform measures the distance to the nearest zero pixel: obstacles are 0.
  cv::Mat free_mask(g.height, g.width, CV_8UC1);
  const CellState* src = fused.cells.data();
  const bool unknown_blocks = options.unknown_is_obstacle;
  bool any_obstacle = false;
  for (int r = 0; r < g.height; ++r) {
    std::uint8_t* row = free_mask.ptr<std::uint8_t>(r);
    const CellState* s = src + static_cast<std::size_t>(r) * g.width;
    for (int c = 0; c < g.width; ++c) {
      const bool obstacle = s[c] == CellState::kOccupied || (unknown_blocks && s[c] == CellState::kUnknown);
      row[c] = obstacle ? 0 : 255;
      any_obstacle |= obstacle;
    }
  }
  if (!any_obstacle) return DistanceField(g, std::move(out));
  cv::Mat dist_px(g.height, g.width, CV_32FC1, out.cells.data());  // writes straight into the grid
  cv::distanceTransform(free_mask, dist_px, cv::DIST_L2, cv::DIST_MASK_PRECISE, CV_32F);
  FUSION_CHECK(dist_px.data == reinterpret_cast<uchar*>(out.cells.data()), "distanceTransform reallocated its output");
  const float scale = static_cast<float>(g.resolution_m), cap = static_cast<float>(options.max_distance_m);
  for (float& d : out.cells) d = std::min(d * scale, cap);
  return DistanceField(g, std::move(out));
}

double DistanceField::DistanceAt(const Vec2& p_map) const {
  const Eigen::Vector2i c = geometry_.CellOf(p_map);
  if (!geometry_.Contains(c.x(), c.y())) return 0.0;
  return distance_m_.at(c.x(), c.y());
}

double DistanceField::InterpolatedDistanceAt(const Vec2& p_map) const {
  if (!geometry_.Contains(p_map)) return 0.0;
  // Continuous coordinates with cell centres on integers.
  const double u = (p_map.x() - geometry_.origin_m.x()) / geometry_.resolution_m - 0.5;
  const double v = (p_map.y() - geometry_.origin_m.y()) / geometry_.resolution_m - 0.5;
  const int c0 = std::clamp(static_cast<int>(std::floor(u)), 0, geometry_.width - 1);
  const int r0 = std::clamp(static_cast<int>(std::floor(v)), 0, geometry_.height - 1);
  const int c1 = std::min(c0 + 1, geometry_.width - 1), r1 = std::min(r0 + 1, geometry_.height - 1);
  const double a = std::clamp(u - c0, 0.0, 1.0), b = std::clamp(v - r0, 0.0, 1.0);
  return (1 - a) * (1 - b) * at(c0, r0) + a * (1 - b) * at(c1, r0) + (1 - a) * b * at(c0, r1) + a * b * at(c1, r1);
}

Grid<std::uint8_t> InflateCosts(const DistanceField& field, const InflationOptions& options) {
  options.Validate();
  Grid<std::uint8_t> out(field.geometry(), 0);
  const auto& d = field.grid().cells;
  const double r = options.robot_radius_m, k = options.cost_scaling_factor, R = options.inflation_radius_m;
  for (std::size_t i = 0; i < d.size(); ++i) {
    const double di = d[i];
    if (di <= 0.0) {
      out.cells[i] = kInflatedLethal;
    } else if (di <= r) {
      out.cells[i] = kInflatedInscribed;
    } else if (di <= R) {
      out.cells[i] = static_cast<std::uint8_t>(std::exp(-k * (di - r)) * (kInflatedInscribed - 1));
    }
  }
  return out;
}

}  // namespace fusion::costmap
