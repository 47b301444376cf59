#include "fusion/plan/global_planner.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <queue>

#include "fusion/core/error.hpp"

namespace fusion::plan {

void GlobalPlannerOptions::Validate() const {
  auto require = [](bool ok, const char* rule) {
    if (!ok) throw InputError(std::string("global.") + rule);
  };
  require(robot_radius_m >= 0.0 && std::isfinite(robot_radius_m), "robot_radius_m must be >= 0");
  require(safety_margin_m >= 0.0 && std::isfinite(safety_margin_m), "safety_margin_m must be >= 0");
  require(wall_cost_weight >= 0.0 && std::isfinite(wall_cost_weight), "wall_cost_weight must be >= 0");
  require(wall_cost_decay_m > 0.0 && std::isfinite(wall_cost_decay_m), "wall_cost_decay_m must be > 0");
  require(escape_radius_m >= 0.0 && std::isfinite(escape_radius_m), "escape_radius_m must be >= 0");
  require(unknown_cost_weight >= 0.0 && std::isfinite(unknown_cost_weight),
          "unknown_cost_weight must be >= 0");
  require(crossing_cost_weight >= 0.0 && std::isfinite(crossing_cost_weight),
          "crossing_cost_weight must be >= 0");
  require(crossing_horizon_s >= 0.0 && std::isfinite(crossing_horizon_s), "crossing_horizon_s must be >= 0");
  require(goal_tolerance_m >= 0.0 && goal_tolerance_m <= 10.0, "goal_tolerance_m must be in [0, 10]");
}

GlobalPath PlanGlobalPath(const GridView& grid, const Vec2& start_map, const Vec2& goal_map,
                          const GlobalPlannerOptions& o, const std::vector<Keepout>& keepouts,
                          const std::vector<CostZone>& cost_zones) {
  grid.Validate();
  o.Validate();
  GlobalPath out;
  const Eigen::Vector2i s = grid.CellOf(start_map);
  Eigen::Vector2i g = grid.CellOf(goal_map);
  if (!grid.Contains(s.x(), s.y())) {
    out.failure = "start is outside the map";
    return out;
  }
  if (!grid.Contains(g.x(), g.y())) {
    out.failure = "goal is outside the map";
    return out;
  }
  const int W = grid.width, H = grid.height;
  const size_t n = static_cast<size_t>(W) * H;
  const double res = grid.resolution_m;
  const double d_block = o.robot_radius_m + o.safety_margin_m;
  auto index = [W](int c, int r) { return static_cast<size_t>(r) * W + c; };
  auto obstacle_distance = [&](size_t i) { return static_cast<double>(grid.distance_m[i]) - 0.5 * res; };
  auto in_escape = [&](int c, int r) {
    const Vec2 p = grid.CellCenter(c, r);
    return (p - start_map).norm() <= o.escape_radius_m || (p - goal_map).norm() <= o.escape_radius_m;
  };
  std::vector<Keepout> keep;  // those that hold neither the start nor the goal
  for (const Keepout& k : keepouts) {
    if ((k.centre_m - start_map).norm() > k.radius_m && (k.centre_m - goal_map).norm() > k.radius_m)
      keep.push_back(k);
  }
  auto kept_out = [&](int c, int r) {
    const Vec2 p = grid.CellCenter(c, r);
    for (const Keepout& k : keep)
      if ((p - k.centre_m).norm() <= k.radius_m) return true;
    return false;
  };
  auto passable = [&](int c, int r) {
    const size_t i = index(c, r);
    if (!keep.empty() && kept_out(c, r)) return false;
    if (IsClear(obstacle_distance(i), o.robot_radius_m, o.safety_margin_m)) return true;
    return grid.distance_m[i] > 0.0f && in_escape(c, r);
  };
  if (grid.distance_m[index(s.x(), s.y())] <= 0.0f) {
    out.failure = "start lies on an obstacle";
    return out;
  }
  Vec2 path_end = goal_map;
  if (!passable(g.x(), g.y())) {
    // The clear cell nearest to the goal within goal_tolerance_m.
    const int reach = static_cast<int>(std::ceil(o.goal_tolerance_m / res));
    double best = std::numeric_limits<double>::infinity();
    Eigen::Vector2i found(-1, -1);
    for (int r = std::max(0, g.y() - reach); r <= std::min(H - 1, g.y() + reach); ++r) {
      for (int c = std::max(0, g.x() - reach); c <= std::min(W - 1, g.x() + reach); ++c) {
        const double d = (grid.CellCenter(c, r) - goal_map).norm();
        // Clear by the robot's clearance rule itself (the goal's escape zone would let a cell at
        // the obstacle's edge pass).
        if (d <= o.goal_tolerance_m && d < best &&
            IsClear(obstacle_distance(index(c, r)), o.robot_radius_m, o.safety_margin_m) &&
            (keep.empty() || !kept_out(c, r))) {
          best = d;
          found = {c, r};
        }
      }
    }
    if (found.x() < 0) {
      out.failure = "goal lies on an obstacle or closer to one than the robot's radius";
      return out;
    }
    g = found;
    path_end = grid.CellCenter(g.x(), g.y());
    out.goal_moved = true;
  }

  // The crossing zones, rasterised once (only their bounding boxes are visited).
  std::vector<std::uint8_t> crossing;
  if (!cost_zones.empty() && o.crossing_cost_weight > 0.0) {
    crossing.assign(n, 0);
    for (const CostZone& z : cost_zones) {
      FUSION_CHECK(
          z.from_m.allFinite() && z.to_m.allFinite() && std::isfinite(z.radius_m) && z.radius_m >= 0.0,
          "PlanGlobalPath: a cost zone must be finite");
      const Vec2 lo = z.from_m.cwiseMin(z.to_m) - Vec2::Constant(z.radius_m);
      const Vec2 hi = z.from_m.cwiseMax(z.to_m) + Vec2::Constant(z.radius_m);
      const Eigen::Vector2i c0 = grid.CellOf(lo).cwiseMax(Eigen::Vector2i(0, 0));
      const Eigen::Vector2i c1 = grid.CellOf(hi).cwiseMin(Eigen::Vector2i(W - 1, H - 1));
      const Vec2 ab = z.to_m - z.from_m;
      const double len2 = ab.squaredNorm();
      for (int r = c0.y(); r <= c1.y(); ++r) {
        for (int c = c0.x(); c <= c1.x(); ++c) {
          const Vec2 p = grid.CellCenter(c, r);
          const double t = len2 > 0.0 ? std::clamp((p - z.from_m).dot(ab) / len2, 0.0, 1.0) : 0.0;
          if ((p - (z.from_m + t * ab)).norm() <= z.radius_m) crossing[index(c, r)] = 1;
        }
      }
    }
  }

  std::vector<float> cost_to(n, std::numeric_limits<float>::infinity());
  std::vector<std::int32_t> parent(n, -1);
  std::vector<std::uint8_t> closed(n, 0);
  struct Entry {
    double f;
    std::int32_t i;
    bool operator<(const Entry& e) const { return f > e.f; }  // min-heap
  };
  std::priority_queue<Entry> open;
  auto heuristic = [&](int c, int r) {
    const double dx = std::abs(c - g.x()), dy = std::abs(r - g.y());
    return res * (std::max(dx, dy) + (std::sqrt(2.0) - 1.0) * std::min(dx, dy));
  };
  const size_t si = index(s.x(), s.y()), gi = index(g.x(), g.y());
  cost_to[si] = 0.0f;
  open.push({heuristic(s.x(), s.y()), static_cast<std::int32_t>(si)});
  static const int kDc[8] = {1, -1, 0, 0, 1, 1, -1, -1};
  static const int kDr[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  while (!open.empty()) {
    const Entry e = open.top();
    open.pop();
    const size_t i = static_cast<size_t>(e.i);
    if (closed[i]) continue;
    closed[i] = 1;
    ++out.expansions;
    if (i == gi) break;
    const int c = static_cast<int>(i % W), r = static_cast<int>(i / W);
    for (int k = 0; k < 8; ++k) {
      const int nc = c + kDc[k], nr = r + kDr[k];
      if (!grid.Contains(nc, nr)) continue;
      const size_t ni = index(nc, nr);
      if (closed[ni] || !passable(nc, nr)) continue;
      // No corner cutting: a diagonal step needs both side cells passable.
      if (k >= 4 && (!passable(c + kDc[k], r) || !passable(c, r + kDr[k]))) continue;
      const double step = (k >= 4 ? std::sqrt(2.0) : 1.0) * res;
      const double d = std::max(0.0, obstacle_distance(ni) - d_block);
      const double w = 1.0 + o.wall_cost_weight * std::exp(-d / o.wall_cost_decay_m) +
                       (grid.UnknownAtCell(nc, nr) ? o.unknown_cost_weight : 0.0) +
                       (!crossing.empty() && crossing[ni] ? o.crossing_cost_weight : 0.0);
      const double cand = cost_to[i] + step * w;
      if (cand < cost_to[ni]) {
        cost_to[ni] = static_cast<float>(cand);
        parent[ni] = static_cast<std::int32_t>(i);
        open.push({cand + heuristic(nc, nr), static_cast<std::int32_t>(ni)});
      }
    }
  }
  if (!closed[gi]) {
    out.failure = "no path: the goal is not reachable with the robot's clearance";
    return out;
  }
  std::vector<Vec2> cells;
  for (std::int32_t i = static_cast<std::int32_t>(gi); i >= 0; i = parent[static_cast<size_t>(i)]) {
    const int c = i % W, r = i / W;
    cells.push_back(grid.CellCenter(c, r));
    if (!in_escape(c, r))
      out.min_clearance_m = std::min(out.min_clearance_m, obstacle_distance(static_cast<size_t>(i)));
  }
  std::reverse(cells.begin(), cells.end());
  out.points_map.push_back(start_map);
  for (size_t k = 1; k + 1 < cells.size(); ++k) out.points_map.push_back(cells[k]);
  out.points_map.push_back(path_end);
  for (size_t k = 1; k < out.points_map.size(); ++k)
    out.length_m += (out.points_map[k] - out.points_map[k - 1]).norm();
  out.cost = cost_to[gi];
  out.found = true;
  return out;
}

size_t NearestPathIndex(const std::vector<Vec2>& path, const Vec2& p, size_t from, size_t search_ahead) {
  FUSION_CHECK(!path.empty(), "NearestPathIndex: empty path");
  from = std::min(from, path.size() - 1);
  const size_t last = std::min(path.size() - 1, from + search_ahead);
  size_t best = from;
  double best_d2 = (path[from] - p).squaredNorm();
  for (size_t k = from + 1; k <= last; ++k) {
    const double d2 = (path[k] - p).squaredNorm();
    if (d2 < best_d2) {
      best_d2 = d2;
      best = k;
    }
  }
  return best;
}

Vec2 LookAheadPoint(const std::vector<Vec2>& path, size_t from, double lookahead_m) {
  FUSION_CHECK(!path.empty(), "LookAheadPoint: empty path");
  from = std::min(from, path.size() - 1);
  double left = lookahead_m;
  for (size_t k = from; k + 1 < path.size(); ++k) {
    const double seg = (path[k + 1] - path[k]).norm();
    if (seg >= left && seg > 0.0) return path[k] + (path[k + 1] - path[k]) * (left / seg);
    left -= seg;
  }
  return path.back();
}

long FirstBlockedIndex(const GridView& grid, const std::vector<Vec2>& path, size_t from, double radius_m,
                       double margin_m, double max_length_m) {
  double length = 0.0;
  for (size_t k = from; k < path.size(); ++k) {
    if (k > from) length += (path[k] - path[k - 1]).norm();
    if (length > max_length_m) break;
    if (!IsClear(grid.ObstacleDistance(path[k]), radius_m, margin_m)) return static_cast<long>(k);
  }
  return -1;
}

}  // namespace fusion::plan
