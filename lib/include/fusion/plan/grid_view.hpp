#pragma once
// The map the planner reads: a non-owning view of a 2D grid and its Euclidean distance field
// (what the costmap module produces), plus a small owning grid for callers that start from an
// obstacle mask (tests, benchmarks, synthetic worlds).
//
// Grid convention (as nav_msgs/OccupancyGrid and fusion::io::OccupancyGrid): cell (col, row),
// row-major from the *bottom* row, axis-aligned with the map frame; cell (0,0)'s lower-left
// corner sits at `origin_m`.
#include <cmath>
#include <cstdint>
#include <vector>

#include "fusion/core/types.hpp"

namespace fusion::plan {

/// A read-only view over plain buffers owned by the caller. Cheap to copy.
struct GridView {
  int width = 0;                 ///< cells
  int height = 0;                ///< cells
  double resolution_m = 0.05;    ///< metres per cell
  Vec2 origin_m = Vec2::Zero();  ///< map-frame position of cell (0,0)'s lower-left corner, metres
  /// Per cell: metres from the cell's centre to the centre of the nearest obstacle cell (0 on an
  /// obstacle cell), width * height floats, row-major from the bottom row. An "obstacle" is any
  /// cell that is not free in the fused costmap.
  const float* distance_m = nullptr;
  /// Optional, width * height bytes in the same order: non-zero where the cell was never observed
  /// (unknown space, planned through but at a price: GlobalPlannerOptions::unknown_cost_weight).
  /// nullptr: every cell counts as observed.
  const std::uint8_t* unknown = nullptr;

  bool Contains(int col, int row) const { return col >= 0 && row >= 0 && col < width && row < height; }
  /// Cell of a map-frame point (floor); may lie outside the grid.
  Eigen::Vector2i CellOf(const Vec2& p_map) const {
    return {static_cast<int>(std::floor((p_map.x() - origin_m.x()) / resolution_m)),
            static_cast<int>(std::floor((p_map.y() - origin_m.y()) / resolution_m))};
  }
  /// Whether a map-frame point lies on the grid.
  bool Contains(const Vec2& p_map) const {
    const Eigen::Vector2i c = CellOf(p_map);
    return Contains(c.x(), c.y());
  }
  Vec2 CellCenter(int col, int row) const {
    return {origin_m.x() + (col + 0.5) * resolution_m, origin_m.y() + (row + 0.5) * resolution_m};
  }
  bool UnknownAtCell(int col, int row) const {
    return unknown != nullptr && unknown[static_cast<size_t>(row) * static_cast<size_t>(width) + static_cast<size_t>(col)] != 0;
  }
  float DistanceAtCell(int col, int row) const {
    return distance_m[static_cast<size_t>(row) * static_cast<size_t>(width) + static_cast<size_t>(col)];
  }
  /// Distance from a map-frame point to the nearest obstacle's edge, metres: the distance field
  /// at the point's cell less half a cell (the obstacle cell's extent), so accurate to within a
  /// cell (the point may sit anywhere in its cell); -resolution/2 on an obstacle cell, and the same outside the grid (unknown space is
  /// treated as an obstacle).
  double ObstacleDistance(const Vec2& p_map) const {
    const Eigen::Vector2i c = CellOf(p_map);
    if (!Contains(c.x(), c.y())) return -0.5 * resolution_m;
    return static_cast<double>(DistanceAtCell(c.x(), c.y())) - 0.5 * resolution_m;
  }
  /// Throws fusion::InternalError naming the broken rule (a view is built by code, not read).
  void Validate() const;
};

/// An owning grid + distance field, for callers that have an obstacle mask rather than a costmap.
struct PlanningGrid {
  int width = 0;
  int height = 0;
  double resolution_m = 0.05;
  Vec2 origin_m = Vec2::Zero();
  std::vector<std::uint8_t> obstacle;  ///< 1 = obstacle, 0 = free; row-major from the bottom row
  std::vector<float> distance_m;       ///< see GridView::distance_m

  GridView View() const;
  /// Marks every cell whose centre lies in the axis-aligned box [lo, hi] (map frame, metres).
  void AddBox(const Vec2& lo_m, const Vec2& hi_m);
  /// Marks every cell whose centre lies within radius_m of centre_m.
  void AddDisc(const Vec2& centre_m, double radius_m);
  /// Recomputes distance_m from `obstacle` with OpenCV's exact Euclidean distance transform
  /// (cv::distanceTransform, DIST_L2, DIST_MASK_PRECISE). O(cells).
  void UpdateDistance();
};

/// An empty (all free) grid of width_m x height_m at resolution_m with its lower-left corner at
/// origin_m; distance field computed.
PlanningGrid MakeEmptyGrid(double width_m, double height_m, double resolution_m, const Vec2& origin_m);

}  // namespace fusion::plan
