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
  /// The distance field at a map-frame point given in cells from the origin (fx, fy), metres:
  /// bilinear between the four nearest cell centres (indices clamped at the grid's border), so
  /// continuous in the position and equal to DistanceAtCell at a cell centre. The caller checks
  /// that (fx, fy) lies on the grid.
  double InterpolatedDistance(double fx, double fy) const {
    // fx, fy >= 0: the lower centre's index is floor(f - 0.5) = trunc(f + 0.5) - 1 (no floor call).
    const int x0 = static_cast<int>(fx + 0.5) - 1, y0 = static_cast<int>(fy + 0.5) - 1;
    const double tx = (fx - 0.5) - x0, ty = (fy - 0.5) - y0;
    const int xa = x0 < 0 ? 0 : x0, xb = x0 + 1 >= width ? width - 1 : x0 + 1;
    const int ya = y0 < 0 ? 0 : y0, yb = y0 + 1 >= height ? height - 1 : y0 + 1;
    const float* ra = distance_m + static_cast<size_t>(ya) * static_cast<size_t>(width);
    const float* rb = distance_m + static_cast<size_t>(yb) * static_cast<size_t>(width);
    const double d00 = ra[xa], d10 = ra[xb], d01 = rb[xa], d11 = rb[xb];
    return (1.0 - ty) * ((1.0 - tx) * d00 + tx * d10) + ty * ((1.0 - tx) * d01 + tx * d11);
  }
  /// Distance from a map-frame point to the nearest obstacle's edge, metres: the distance field
  /// interpolated at the point (InterpolatedDistance) less half a cell (the obstacle cell's
  /// extent). Exact along the grid's axes (0 on an obstacle cell's side, -resolution/2 at its
  /// centre) and within ~0.35 cell elsewhere (next to an obstacle cell's corner); reading the
  /// point's own cell instead would be off by up to a cell and step as the point crosses cells,
  /// so a robot moving away from an obstacle could read itself coming closer. Outside the grid:
  /// -resolution/2 (unknown space is treated as an obstacle).
  double ObstacleDistance(const Vec2& p_map) const {
    const double fx = (p_map.x() - origin_m.x()) / resolution_m,
                 fy = (p_map.y() - origin_m.y()) / resolution_m;
    if (!(fx >= 0.0 && fy >= 0.0 && fx < width && fy < height)) return -0.5 * resolution_m;
    return InterpolatedDistance(fx, fy) - 0.5 * resolution_m;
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
