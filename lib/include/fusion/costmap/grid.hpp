#pragma once
// A 2D grid axis-aligned with a planar frame (the map frame of the poses, or odom): cell (col, row)
// covers [origin + (col, row) * resolution, origin + (col + 1, row + 1) * resolution). Row 0 is at
// the *bottom* (smallest y), as nav_msgs/OccupancyGrid and fusion::io::OccupancyGrid; cells are
// stored row-major from the bottom row.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "fusion/core/types.hpp"

namespace fusion::costmap {

struct GridGeometry {
  int width = 0;               ///< cells along x
  int height = 0;              ///< cells along y
  double resolution_m = 0.05;  ///< metres per cell side
  Vec2 origin_m{0.0, 0.0};     ///< lower-left corner of cell (0, 0) in the grid's frame, metres

  std::size_t size() const { return static_cast<std::size_t>(width) * static_cast<std::size_t>(height); }
  bool Contains(int col, int row) const { return col >= 0 && row >= 0 && col < width && row < height; }
  bool Contains(const Vec2& p) const {
    const Eigen::Vector2i c = CellOf(p);
    return Contains(c.x(), c.y());
  }
  std::size_t Index(int col, int row) const {
    return static_cast<std::size_t>(row) * static_cast<std::size_t>(width) + static_cast<std::size_t>(col);
  }
  /// The cell containing a point of the grid's frame (floor); may lie outside the grid.
  Eigen::Vector2i CellOf(const Vec2& p) const {
    return {static_cast<int>(std::floor((p.x() - origin_m.x()) / resolution_m)),
            static_cast<int>(std::floor((p.y() - origin_m.y()) / resolution_m))};
  }
  /// Centre of a cell in the grid's frame, metres.
  Vec2 CellCenter(int col, int row) const {
    return {origin_m.x() + (col + 0.5) * resolution_m, origin_m.y() + (row + 0.5) * resolution_m};
  }
  double width_m() const { return width * resolution_m; }
  double height_m() const { return height * resolution_m; }

  bool operator==(const GridGeometry& o) const {
    return width == o.width && height == o.height && resolution_m == o.resolution_m && origin_m == o.origin_m;
  }
  bool operator!=(const GridGeometry& o) const { return !(*this == o); }
};

/// Cells of one value type over a GridGeometry.
template <typename T>
struct Grid {
  GridGeometry geometry;
  std::vector<T> cells;  ///< row-major from the bottom row; size() == geometry.size()

  Grid() = default;
  Grid(const GridGeometry& g, T fill) : geometry(g), cells(g.size(), fill) {}

  T& at(int col, int row) { return cells[geometry.Index(col, row)]; }
  const T& at(int col, int row) const { return cells[geometry.Index(col, row)]; }
};

/// An inclusive rectangle of cells, empty when min > max (the default).
struct CellBounds {
  int min_col = 1, min_row = 1, max_col = 0, max_row = 0;

  bool empty() const { return min_col > max_col || min_row > max_row; }
  void Expand(int col, int row) {
    if (empty()) {
      min_col = max_col = col;
      min_row = max_row = row;
      return;
    }
    if (col < min_col) min_col = col;
    if (col > max_col) max_col = col;
    if (row < min_row) min_row = row;
    if (row > max_row) max_row = row;
  }
  void Expand(const CellBounds& o) {
    if (o.empty()) return;
    Expand(o.min_col, o.min_row);
    Expand(o.max_col, o.max_row);
  }
  static CellBounds All(const GridGeometry& g) { return {0, 0, g.width - 1, g.height - 1}; }
};

}  // namespace fusion::costmap
