#pragma once
// Grid traversal of a segment (Amanatides & Woo's DDA over cell boundaries), clipped to the grid.
// Private to the costmap module.
#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "fusion/costmap/grid.hpp"

namespace fusion::costmap::internal {

/// Calls visit(col, row) for every cell the segment start_m -> end_m crosses inside the grid, in
/// order from the start. The cell containing end_m is visited only when include_end is true (a
/// segment that leaves the grid visits every cell up to the border). Returns the number of cells
/// visited. Both points are in the grid's frame, metres.
template <typename Visit>
std::size_t TraceSegment(const GridGeometry& g, const Vec2& start_m, const Vec2& end_m, bool include_end,
                         Visit&& visit) {
  // Cell units.
  const double inv_res = 1.0 / g.resolution_m;
  const double sx = (start_m.x() - g.origin_m.x()) * inv_res, sy = (start_m.y() - g.origin_m.y()) * inv_res;
  const double ex = (end_m.x() - g.origin_m.x()) * inv_res, ey = (end_m.y() - g.origin_m.y()) * inv_res;
  const double dx = ex - sx, dy = ey - sy;
  // Liang-Barsky clipping of the parameter t in [0, 1] to the box [0, W] x [0, H].
  double t0 = 0.0, t1 = 1.0;
  const auto clip = [&](double p, double q) {
    if (p == 0.0) return q >= 0.0;
    const double r = q / p;
    if (p < 0.0) {
      if (r > t1) return false;
      if (r > t0) t0 = r;
    } else {
      if (r < t0) return false;
      if (r < t1) t1 = r;
    }
    return true;
  };
  if (!clip(-dx, sx) || !clip(dx, g.width - sx) || !clip(-dy, sy) || !clip(dy, g.height - sy)) return 0;
  const bool end_inside = t1 >= 1.0;
  const double px = sx + t0 * dx, py = sy + t0 * dy;
  const double qx = sx + t1 * dx, qy = sy + t1 * dy;
  int cx = std::clamp(static_cast<int>(std::floor(px)), 0, g.width - 1);
  int cy = std::clamp(static_cast<int>(std::floor(py)), 0, g.height - 1);
  const int end_x = std::clamp(static_cast<int>(std::floor(qx)), 0, g.width - 1);
  const int end_y = std::clamp(static_cast<int>(std::floor(qy)), 0, g.height - 1);
  const int step_x = dx > 0 ? 1 : -1, step_y = dy > 0 ? 1 : -1;
  const double adx = std::abs(dx), ady = std::abs(dy);
  constexpr double kHuge = 1e300;
  const double t_delta_x = adx > 0 ? 1.0 / adx : kHuge, t_delta_y = ady > 0 ? 1.0 / ady : kHuge;
  double t_max_x = adx > 0 ? (dx > 0 ? (cx + 1 - px) : (px - cx)) / adx : kHuge;
  double t_max_y = ady > 0 ? (dy > 0 ? (cy + 1 - py) : (py - cy)) / ady : kHuge;
  int steps = std::abs(end_x - cx) + std::abs(end_y - cy);
  std::size_t visited = 0;
  for (;;) {
    const bool at_end = steps == 0;
    if (at_end && end_inside && !include_end) break;
    visit(cx, cy);
    ++visited;
    if (at_end) break;
    // Step along the axis whose boundary comes first, but never past the end cell on an axis
    // (rounding could otherwise walk one cell too far).
    if ((t_max_x < t_max_y && cx != end_x) || cy == end_y) {
      cx += step_x;
      t_max_x += t_delta_x;
    } else {
      cy += step_y;
      t_max_y += t_delta_y;
    }
    --steps;
  }
  return visited;
}

}  // namespace fusion::costmap::internal
