#pragma once
// The global path: A* over the 8-connected grid of the fused costmap's distance field. Cells that
// fail the clearance rule (IsClear: obstacle distance - robot radius > margin, the very test the
// DWA applies to each pose of its trajectories) are impassable (the costmap inflated by the
// robot), and so are the cells of keep-out discs (where the robot stalled); the others cost their
// step length times (1 + w exp(-(d - d_block) / decay) + u [cell unknown]), so the path keeps away
// from walls, runs down the middle of corridors and prefers seen space. Cells in the floor that
// moving obstacles are predicted to sweep (CostZone, from CrossingZones) cost
// crossing_cost_weight more: costly, not blocked, so a path across a person's way stays possible
// and does not flip between sides as the person moves. The octile distance is an
// admissible heuristic (every step costs at least its length), so the path is optimal for the cost.
#include <limits>
#include <string>
#include <vector>

#include "fusion/core/types.hpp"
#include "fusion/plan/footprint.hpp"
#include "fusion/plan/grid_view.hpp"
#include "fusion/plan/prediction.hpp"

namespace fusion::plan {

/// A disc of cells the path must not cross (map frame): the navigator puts one where the DWA
/// stalled, so that the re-planned path takes another way.
struct Keepout {
  Vec2 centre_m = Vec2::Zero();  ///< map frame, metres
  double radius_m = 0.0;         ///< metres
};

struct GlobalPlannerOptions {
  /// Radius of the robot, m (the navigator sets the DWA footprint's inscribed radius).
  double robot_radius_m = 0.2;
  /// Clearance margin of IsClear, m (the navigator sets dwa.contact_margin_m, the DWA's margin).
  double safety_margin_m = 0.05;
  double wall_cost_weight =
      10.0;  ///< w: extra cost factor at the impassable boundary, unitless (0: shortest path)
  double wall_cost_decay_m = 0.25;  ///< decay length of the wall cost, m
  /// Within this distance of the start or the goal, impassable cells that are not obstacles may
  /// be crossed (a robot parked beside a wall can still leave), m.
  double escape_radius_m = 0.4;
  /// Extra cost factor of unknown cells (GridView::unknown), unitless: a step through space never
  /// observed costs (1 + this) times a step through free space (plus the wall cost). Unknown space
  /// stays passable (the robot has to explore), but a path through seen free space is preferred to
  /// a detour through space the sensors have not seen: without it, a robot whose LiDAR cannot see
  /// behind it plans through the unseen wall behind and first drives a loop (BARN starts).
  double unknown_cost_weight = 2.0;
  /// Extra cost factor of a cell inside a moving obstacle's predicted sweep (CostZone), unitless.
  double crossing_cost_weight = 3.0;
  /// How far ahead a moving obstacle's sweep reaches (the navigator's CrossingZones), s.
  double crossing_horizon_s = 3.0;
  /// A goal on an obstacle (or closer to one than the robot's clearance) is replaced by the
  /// clear cell (IsClear) nearest to it within this distance, m (as navfn's tolerance): the path ends
  /// there (GlobalPath::goal_moved), the robot gets closer and its sensors see again whether the
  /// goal is free (a person who walked over it leaves a trail until then). 0: such a goal fails.
  double goal_tolerance_m = 0.5;
  /// Throws fusion::InputError naming the broken rule.
  void Validate() const;
};

struct GlobalPath {
  bool found = false;            ///< false: no path (see failure)
  std::vector<Vec2> points_map;  ///< start, cell centres, goal (map frame, metres)
  double length_m = 0.0;         ///< polyline length
  double cost = 0.0;             ///< A* cost (metres weighted by the wall cost)
  double min_clearance_m = std::numeric_limits<double>::infinity();  ///< smallest obstacle distance of its
                                                                     ///< cells (outside the escape zones)
  int expansions = 0;                                                ///< cells expanded by A*
  std::string failure;                                               ///< why nothing was found
  bool goal_moved =
      false;  ///< the goal was blocked: the path ends at the clear cell nearest to it (goal_tolerance_m)
};

/// Plans from start to goal (map frame), never through a keep-out disc (a disc that holds the
/// start or the goal is ignored). Cost O(N log N) in the cells explored.
/// Cells whose centre lies in a cost zone cost crossing_cost_weight more (never impassable).
GlobalPath PlanGlobalPath(const GridView& grid, const Vec2& start_map, const Vec2& goal_map,
                          const GlobalPlannerOptions& options, const std::vector<Keepout>& keepouts = {},
                          const std::vector<CostZone>& cost_zones = {});

/// Index of the path point nearest to p among points [from, from + search_ahead] (progress along
/// the path never goes backwards).
size_t NearestPathIndex(const std::vector<Vec2>& path, const Vec2& p, size_t from, size_t search_ahead);
/// The point lookahead_m of arc length past path[from] (the last point when the path is shorter).
Vec2 LookAheadPoint(const std::vector<Vec2>& path, size_t from, double lookahead_m);
/// First index >= from whose point fails IsClear(ObstacleDistance, radius_m, margin_m) within
/// max_length_m of arc length, or -1 when the stretch is clear (the path is blocked by something new).
long FirstBlockedIndex(const GridView& grid, const std::vector<Vec2>& path, size_t from, double radius_m,
                       double margin_m, double max_length_m);

}  // namespace fusion::plan
