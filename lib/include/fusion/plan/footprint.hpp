#pragma once
// The robot's footprint and its clearance to obstacles, read from a distance field (no loop over
// obstacles): a circle of radius R has clearance ObstacleDistance(centre) - R; a polygon has the
// smallest ObstacleDistance over points along its edges (spacing <= half a cell), and is in
// contact when the distance at its centre is below its inscribed radius (an obstacle inside it).
#include <vector>

#include "fusion/core/types.hpp"
#include "fusion/plan/grid_view.hpp"

namespace fusion::plan {

/// The one clearance rule of the global path and the DWA: a robot of radius radius_m at a point
/// whose obstacle distance is obstacle_distance_m (GridView::ObstacleDistance: the distance field
/// at the point's cell less half a cell) is clear of obstacles when its clearance
/// obstacle_distance_m - radius_m exceeds margin_m. The DWA's pose "touches" exactly when this is
/// false (DwaOptions::contact_margin_m), and the navigator gives the global planner the DWA's
/// radius and margin, so the global path never leads through a cell that the DWA refuses.
inline bool IsClear(double obstacle_distance_m, double radius_m, double margin_m) {
  return obstacle_distance_m - radius_m > margin_m;
}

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

/// A footprint prepared for one grid resolution.
class FootprintModel {
 public:
  FootprintModel(const Footprint& footprint, double resolution_m);

  /// Clearance of the footprint at `pose_map` to the nearest obstacle edge, metres (<= 0: in
  /// contact), accurate to within a cell (GridView::ObstacleDistance) when below `exact_below_m`.
  /// A polygon whose clearance is at least exact_below_m reports a lower bound that is itself at
  /// least min(exact_below_m, centre distance - circumscribed radius). Cost: one lookup for a
  /// circle or a polygon far from obstacles; otherwise edge points half a cell apart, skipping
  /// stretches that the distance field proves cannot come below the running minimum.
  double Clearance(const GridView& grid, const Pose2& pose_map, double exact_below_m) const;
  /// The same with the heading given as its cosine and sine (the roll-out's hot loop has them).
  double Clearance(const GridView& grid, double x_m, double y_m, double cos_theta, double sin_theta,
                   double exact_below_m) const;

  const Footprint& footprint() const { return footprint_; }
  double circumscribed_radius_m() const { return circumscribed_m_; }
  double inscribed_radius_m() const { return inscribed_m_; }

 private:
  Footprint footprint_;
  double spacing_m_ = 0.0;
  double circumscribed_m_ = 0.0;
  double inscribed_m_ = 0.0;
};

}  // namespace fusion::plan
