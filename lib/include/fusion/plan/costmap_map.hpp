#pragma once
// The planner's map from the multilayer costmap: the distance field of its fused grid, or of the
// static and LiDAR layers alone (the paper's comparison of fused vs LiDAR-only planning), and the
// GridView the planner reads.
#include <cstdint>
#include <vector>

#include "fusion/costmap/distance_field.hpp"
#include "fusion/costmap/layered_costmap.hpp"
#include "fusion/plan/grid_view.hpp"

namespace fusion::plan {

enum class PlanLayers {
  kFused,  ///< static + LiDAR + camera (the paper's fused map)
  kLidar,  ///< static + LiDAR only
};

/// The fused grid of only the static and LiDAR layers, by the costmap's rule (occupied if static
/// is occupied or an observed LiDAR cell has cost >= 128; free if the static map knows it free, or
/// it does not know it and the LiDAR observed it; unknown otherwise).
costmap::Grid<costmap::CellState> FuseStaticAndLidar(const costmap::LayeredCostmap& costmap);

/// GridView::unknown of a fused grid: 1 where the cell is kUnknown, else 0. O(cells).
std::vector<std::uint8_t> UnknownMask(const costmap::Grid<costmap::CellState>& cells);

/// The distance field of the chosen layers and their unknown mask, plus the view over them (keep
/// this object alive while the view is used). Cost: one distance transform of the grid.
struct CostmapPlanningMap {
  costmap::DistanceField field;
  std::vector<std::uint8_t> unknown;  ///< GridView::unknown (empty: every cell observed)
  GridView View() const;
};
CostmapPlanningMap MakePlanningMap(const costmap::LayeredCostmap& costmap, PlanLayers layers,
                                   const costmap::DistanceFieldOptions& options = {});

}  // namespace fusion::plan
