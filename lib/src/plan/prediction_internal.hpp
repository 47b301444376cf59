#pragma once
// The planner's hot-loop form of the predicted-disc geometry (private to fusion::plan).
#include <cmath>
#include <limits>
#include <vector>

#include "fusion/plan/prediction.hpp"

namespace fusion::plan::internal {

/// FUSION_CHECK that an obstacle handed to the planner is finite with a positive radius.
void CheckObstacle(const MovingObstacle& obstacle);

/// Signed distance from (px, py) (base_link frame) to a simple polygon's outline: negative inside.
double PolygonDistance(const std::vector<Vec2>& polygon_base, double px, double py);

/// FootprintDiscClearance with the heading as cosine and sine and the disc as numbers.
inline double DiscClearance(const Footprint& fp, double x, double y, double c, double s, double cx, double cy,
                            double radius_m) {
  const double dx = cx - x, dy = cy - y;
  if (fp.IsCircle()) return std::sqrt(dx * dx + dy * dy) - fp.radius_m - radius_m;
  // The disc's centre in base_link.
  return PolygonDistance(fp.polygon_base, c * dx + s * dy, -s * dx + c * dy) - radius_m;
}

}  // namespace fusion::plan::internal
