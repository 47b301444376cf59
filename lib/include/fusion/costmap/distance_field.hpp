#pragma once
// Distance to the nearest fused obstacle, in metres, for the planner (inflation by the robot's
// radius): computed with cv::distanceTransform (exact Euclidean, DIST_MASK_PRECISE) over the
// fused grid, whose obstacles are the kOccupied cells (and kUnknown ones if asked).
// Distances are between cell centres: an obstacle cell has distance 0, its 8 neighbours one
// resolution (or sqrt(2) of it). Cost: one pass over the grid (see bench/costmap: < 2 ms for
// 400 x 400 cells).
#include <cstdint>
#include <utility>

#include "fusion/costmap/grid.hpp"
#include "fusion/costmap/layered_costmap.hpp"

namespace fusion::costmap {

struct DistanceFieldOptions {
  bool unknown_is_obstacle = false;  ///< treat kUnknown cells as obstacles (a cautious planner)
  double max_distance_m = 5.0;       ///< metres; distances are capped there (also with no obstacle at all)
  void Validate() const;
};

class DistanceField {
 public:
  DistanceField() = default;
  DistanceField(GridGeometry geometry, Grid<float> distance_m) : geometry_(geometry), distance_m_(std::move(distance_m)) {}

  const GridGeometry& geometry() const { return geometry_; }
  /// Distance in metres of a cell to the nearest obstacle cell (capped at max_distance_m).
  float at(int col, int row) const { return distance_m_.at(col, row); }
  const Grid<float>& grid() const { return distance_m_; }
  bool empty() const { return distance_m_.cells.empty(); }

  /// Distance in metres at a point of the pose frame (its cell's value); 0 outside the grid
  /// (beyond the window nothing is known, so nothing is safe).
  double DistanceAt(const Vec2& p_map) const;
  /// Bilinear interpolation between cell centres (smooth for a planner's cost); 0 outside.
  double InterpolatedDistanceAt(const Vec2& p_map) const;
  /// A disc of `radius_m` at p_map touches an obstacle cell centre (DistanceAt(p) <= radius).
  bool Collides(const Vec2& p_map, double radius_m) const { return DistanceAt(p_map) <= radius_m; }

 private:
  GridGeometry geometry_;
  Grid<float> distance_m_;
};

/// The distance field of a fused grid. Throws InputError on invalid options.
DistanceField ComputeDistanceField(const Grid<CellState>& fused, const DistanceFieldOptions& options = {});

/// costmap_2d-style inflation of a distance field (the values Nav2 and move_base planners expect).
struct InflationOptions {
  double robot_radius_m = 0.25;       ///< metres; inscribed radius of the footprint
  double inflation_radius_m = 0.55;   ///< metres; cost 0 beyond
  double cost_scaling_factor = 10.0;  ///< 1/metres; exponential decay outside the inscribed radius
  void Validate() const;
};

constexpr std::uint8_t kInflatedLethal = 254;     ///< an obstacle cell
constexpr std::uint8_t kInflatedInscribed = 253;  ///< the robot's centre here touches an obstacle

/// Per cell: 254 at an obstacle, 253 within robot_radius, 252 * exp(-k (d - r)) up to the
/// inflation radius, 0 beyond (costmap_2d's InflationLayer::computeCost).
Grid<std::uint8_t> InflateCosts(const DistanceField& field, const InflationOptions& options = {});

}  // namespace fusion::costmap
