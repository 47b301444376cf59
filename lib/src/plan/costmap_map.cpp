#include "fusion/plan/costmap_map.hpp"

#include "fusion/core/error.hpp"

namespace fusion::plan {

costmap::Grid<costmap::CellState> FuseStaticAndLidar(const costmap::LayeredCostmap& c) {
  using costmap::CellState;
  costmap::Grid<CellState> out(c.geometry(), CellState::kUnknown);
  const auto& st = c.static_cost().cells;
  const auto& known = c.static_known().cells;
  const auto& cost = c.lidar().cost.cells;
  const auto& seen = c.lidar().observed.cells;
  for (size_t i = 0; i < out.cells.size(); ++i) {
    const bool static_known = c.has_static_map() && known[i] != 0;
    if ((static_known && st[i] != 0) || (seen[i] && cost[i] >= costmap::kCostObstacleThreshold)) {
      out.cells[i] = CellState::kOccupied;
    } else if ((static_known && st[i] == 0) || (!static_known && seen[i])) {
      out.cells[i] = CellState::kFree;
    }
  }
  return out;
}

std::vector<std::uint8_t> UnknownMask(const costmap::Grid<costmap::CellState>& cells) {
  std::vector<std::uint8_t> mask(cells.cells.size());
  for (size_t i = 0; i < mask.size(); ++i) mask[i] = cells.cells[i] == costmap::CellState::kUnknown ? 1 : 0;
  return mask;
}

GridView CostmapPlanningMap::View() const {
  FUSION_CHECK(!field.empty(), "CostmapPlanningMap: empty distance field");
  GridView v;
  v.width = field.geometry().width;
  v.height = field.geometry().height;
  v.resolution_m = field.geometry().resolution_m;
  v.origin_m = field.geometry().origin_m;
  v.distance_m = field.grid().cells.data();
  FUSION_CHECK(unknown.empty() || unknown.size() == field.grid().cells.size(),
               "CostmapPlanningMap: the unknown mask must hold one byte per cell");
  v.unknown = unknown.empty() ? nullptr : unknown.data();
  return v;
}

CostmapPlanningMap MakePlanningMap(const costmap::LayeredCostmap& c, PlanLayers layers,
                                   const costmap::DistanceFieldOptions& options) {
  CostmapPlanningMap m;
  if (layers == PlanLayers::kFused) {
    m.field = costmap::ComputeDistanceField(c.fused(), options);
    m.unknown = UnknownMask(c.fused());
  } else {
    const costmap::Grid<costmap::CellState> cells = FuseStaticAndLidar(c);
    m.field = costmap::ComputeDistanceField(cells, options);
    m.unknown = UnknownMask(cells);
  }
  return m;
}

}  // namespace fusion::plan
