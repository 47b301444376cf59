#pragma once
// The robot's footprint and its clearance to obstacles, read from a distance field (no loop over
// obstacles): a circle of radius R has clearance ObstacleDistance(centre) - R; a polygon has the
// smallest ObstacleDistance over points sampled along its edges (spacing <= half a cell), and is
// in contact when the distance at its centre is below its inscribed radius (an obstacle inside it).
#include <vector>

#include "fusion/core/types.hpp"
#include "fusion/plan/grid_view.hpp"

namespace fusion::plan {

struct Footprint {
  /// Radius of a circular robot, metres (used when `polygon_base` is empty).
  double radius_m = 0.2;
  /// Convex or simple polygon in base_link (x forward, y left), metres, >= 3 vertices in order
  /// (either orientation); empty = circular footprint.
  std::vector<Vec2> polygon_base;

  bool IsCircle() const { return polygon_base.empty(); }
  /// Largest distance from base_link's origin to the footprint's outline, metres.
  double CircumscribedRadius() const;
  /// Smallest distance from base_link's origin to the outline, metres (the origin must lie inside).
  double InscribedRadius() const;
  /// Throws fusion::InputError naming the broken rule (radius <= 0, fewer than 3 vertices, origin
  /// outside the polygon, zero-length edge).
  void Validate() const;
};

/// A footprint prepared for one grid resolution: the edge samples of a polygon in base_link.
class FootprintModel {
 public:
  FootprintModel(const Footprint& footprint, double resolution_m);

  /// Clearance of the footprint at `pose_map` to the nearest obstacle edge, metres (<= 0: in
  /// contact). Accurate to within a cell (GridView::ObstacleDistance) for clearances below `exact_below_m`; larger clearances
  /// of a polygon may be reported as a lower bound (centre distance less circumscribed radius),
  /// which is never above the true value. Cost: one lookup for a circle, or for a polygon far from
  /// obstacles; one lookup per edge sample otherwise.
  double Clearance(const GridView& grid, const Pose2& pose_map, double exact_below_m) const;

  const Footprint& footprint() const { return footprint_; }
  const std::vector<Vec2>& edge_samples_base() const { return samples_base_; }
  double circumscribed_radius_m() const { return circumscribed_m_; }
  double inscribed_radius_m() const { return inscribed_m_; }

 private:
  Footprint footprint_;
  std::vector<Vec2> samples_base_;
  double circumscribed_m_ = 0.0;
  double inscribed_m_ = 0.0;
};

}  // namespace fusion::plan
