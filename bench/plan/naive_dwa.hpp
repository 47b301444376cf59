#pragma once
// The DWA cycle the textbook way (PythonRobotics' dynamic_window_approach.py): every trajectory
// is predicted into an array of poses, and every pose is compared with every obstacle point.
// The baseline of BM_DwaCycleNaive and the independent reference of the test that checks the
// distance-field DWA chooses the same (v, omega). Circular footprint, the paper's fixed
// normalisation; the same quantisation as the grid version (a pose's distance is interpolated
// between its four nearest cell centres, obstacles are the centres of obstacle cells, their extent
// is half a cell).
#include <vector>

#include "fusion/plan/dwa.hpp"
#include "fusion/plan/grid_view.hpp"

namespace fusion::plan::naive {

/// Map-frame centres of the obstacle cells of a grid.
std::vector<Vec2> ObstaclePoints(const PlanningGrid& grid);

/// How far from the robot an obstacle can still change a cycle's choice, metres: the longest
/// trajectory (v_max x horizon) + the footprint's circumscribed radius + r_m (beyond it a
/// clearance saturates the dist term) + contact_margin_m + two cells of quantisation.
double ReachM(const DwaOptions& options, double resolution_m);

/// The cells of `grid` within `half_m` (a square) of `centre_m`, as the local window a node
/// crops for its DWA; its distance field computed (UpdateDistance). Cells outside `grid` are free.
PlanningGrid CropWindow(const PlanningGrid& grid, const Vec2& centre_m, double half_m);

/// The obstacle-cell centres of `grid` within `half_m` (a square) of `centre_m`, appended to
/// `points` after clearing it (its capacity is reused): what the textbook DWA is fed each tick.
void ObstaclePointsNear(const PlanningGrid& grid, const Vec2& centre_m, double half_m, std::vector<Vec2>* points);

/// One cycle; `grid` supplies only the geometry (origin, resolution, size) for the quantisation.
/// Fills found, command, best (terms, G, dis, d_o), sample_count and admissible_count.
DwaResult NaiveDwa(const DwaOptions& options, const std::vector<Vec2>& obstacles_map, const GridView& grid,
                   const DwaInput& input);

}  // namespace fusion::plan::naive
