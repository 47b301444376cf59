// The global path: A* on the 8-connected grid with wall costs, against an independent Dijkstra.
#include <gtest/gtest.h>

#include <cmath>
#include <queue>

#include "fusion/plan/global_planner.hpp"

namespace fusion::plan {
namespace {

constexpr double kRes = 0.05;  // m

// Dijkstra over the same graph and costs, written independently (no heuristic, no escape zones:
// start and goal are in open space in these tests).
double DijkstraCost(const PlanningGrid& g, const Vec2& s, const Vec2& t, const GlobalPlannerOptions& o) {
  const GridView v = g.View();
  const double d_block = o.robot_radius_m + o.safety_margin_m;
  // Clear: clearance (edge distance less the radius) above the margin, as the DWA's contact test.
  auto ok = [&](int c, int r) {
    return v.Contains(c, r) && v.DistanceAtCell(c, r) - 0.5 * kRes - o.robot_radius_m > o.safety_margin_m;
  };
  std::vector<double> dist(static_cast<size_t>(g.width) * g.height, 1e18);
  using Q = std::pair<double, int>;
  std::priority_queue<Q, std::vector<Q>, std::greater<Q>> q;
  const Eigen::Vector2i sc = v.CellOf(s), tc = v.CellOf(t);
  dist[sc.y() * g.width + sc.x()] = 0.0;
  q.push({0.0, sc.y() * g.width + sc.x()});
  while (!q.empty()) {
    auto [d, i] = q.top();
    q.pop();
    if (d > dist[i]) continue;
    const int c = i % g.width, r = i / g.width;
    if (c == tc.x() && r == tc.y()) return d;
    for (int dc = -1; dc <= 1; ++dc) {
      for (int dr = -1; dr <= 1; ++dr) {
        if ((dc == 0 && dr == 0) || !ok(c + dc, r + dr)) continue;
        if (dc != 0 && dr != 0 && (!ok(c + dc, r) || !ok(c, r + dr))) continue;
        const double clear = std::max(0.0, v.DistanceAtCell(c + dc, r + dr) - 0.5 * kRes - d_block);
        const double step =
            std::hypot(dc, dr) * kRes * (1.0 + o.wall_cost_weight * std::exp(-clear / o.wall_cost_decay_m));
        const int j = (r + dr) * g.width + (c + dc);
        if (d + step < dist[j]) {
          dist[j] = d + step;
          q.push({dist[j], j});
        }
      }
    }
  }
  return -1.0;
}

PlanningGrid Office() {
  PlanningGrid g = MakeEmptyGrid(10.0, 8.0, kRes, Vec2(-1.0, -1.0));
  g.AddBox({-1.0, -1.0}, {9.0, -0.9});
  g.AddBox({-1.0, 6.9}, {9.0, 7.0});
  g.AddBox({3.0, -1.0}, {3.3, 4.5});  // a wall with a passage at the top
  g.AddBox({5.5, 2.0}, {9.0, 2.3});   // another from the right
  g.AddDisc({6.5, 4.5}, 0.4);         // a pillar
  g.UpdateDistance();
  return g;
}

TEST(GlobalPath, AvoidsObstaclesKeepsClearanceAndIsOptimalForItsCost) {
  const PlanningGrid g = Office();
  GlobalPlannerOptions o;
  const Vec2 start(0.5, 0.5), goal(7.5, 0.5);
  const GlobalPath p = PlanGlobalPath(g.View(), start, goal, o);
  ASSERT_TRUE(p.found) << p.failure;
  EXPECT_EQ(p.points_map.front(), start);
  EXPECT_EQ(p.points_map.back(), goal);
  for (size_t k = 2; k + 1 < p.points_map.size(); ++k) {  // between cell centres: 8-connected steps
    EXPECT_LE((p.points_map[k] - p.points_map[k - 1]).norm(), std::sqrt(2.0) * kRes + 1e-9);
  }
  // Every cell keeps the robot's radius + margin.
  for (const Vec2& q : p.points_map)
    EXPECT_GE(g.View().ObstacleDistance(q), o.robot_radius_m + o.safety_margin_m - 1e-9);
  EXPECT_GE(p.min_clearance_m, o.robot_radius_m + o.safety_margin_m - 1e-9);
  // It goes over the first wall's top (y > 4.5) to get round it.
  double max_y = -1e9;
  for (const Vec2& q : p.points_map) max_y = std::max(max_y, q.y());
  EXPECT_GT(max_y, 4.5 + o.robot_radius_m);
  // A* with the octile heuristic finds the cost Dijkstra finds.
  EXPECT_NEAR(p.cost, DijkstraCost(g, start, goal, o), 1e-3);
  EXPECT_GT(p.expansions, 0);
}

TEST(GlobalPath, WallCostKeepsTheMiddleOfACorridor) {
  PlanningGrid g = MakeEmptyGrid(12.0, 2.4, kRes, Vec2(0.0, -0.2));
  g.AddBox({0.0, -0.2}, {12.0, 0.0});
  g.AddBox({0.0, 2.0}, {12.0, 2.2});
  g.UpdateDistance();
  GlobalPlannerOptions o;
  // Start and goal near the bottom wall: the path still runs along the middle in between.
  const GlobalPath p = PlanGlobalPath(g.View(), {1.0, 0.5}, {11.0, 0.5}, o);
  ASSERT_TRUE(p.found);
  int middle = 0, total = 0;
  for (const Vec2& q : p.points_map) {
    if (q.x() < 4.0 || q.x() > 8.0) continue;
    ++total;
    middle += std::abs(q.y() - 1.0) <= 0.1;
  }
  EXPECT_GT(total, 0);
  EXPECT_EQ(middle, total);
  // Without wall cost the shortest path hugs the straight line y = 0.5.
  o.wall_cost_weight = 0.0;
  const GlobalPath shortest = PlanGlobalPath(g.View(), {1.0, 0.5}, {11.0, 0.5}, o);
  ASSERT_TRUE(shortest.found);
  EXPECT_NEAR(shortest.length_m, 10.0, 0.1);
  EXPECT_LT(shortest.length_m, p.length_m);
}

TEST(GlobalPath, ReportsWhyNothingWasFound) {
  PlanningGrid g = MakeEmptyGrid(6.0, 3.0, kRes, Vec2(0.0, 0.0));
  g.AddBox({3.0, 0.0}, {3.2, 3.0});
  g.UpdateDistance();
  GlobalPlannerOptions o;
  const GlobalPath cut = PlanGlobalPath(g.View(), {1.0, 1.5}, {5.0, 1.5}, o);
  EXPECT_FALSE(cut.found);
  EXPECT_NE(cut.failure.find("not reachable"), std::string::npos);
  // A goal on the wall: the path ends at the passable cell nearest to it, within goal_tolerance_m,
  // on this side of the wall (the other side is not reachable); with no tolerance, no path.
  const GlobalPath near = PlanGlobalPath(g.View(), {1.0, 1.5}, {3.1, 1.5}, o);
  ASSERT_TRUE(near.found);
  EXPECT_TRUE(near.goal_moved);
  EXPECT_FALSE(cut.goal_moved);
  const Vec2 end = near.points_map.back();
  EXPECT_LE((end - Vec2(3.1, 1.5)).norm(), o.goal_tolerance_m + 1e-9);
  EXPECT_LT(end.x(), 3.0 - o.robot_radius_m - o.safety_margin_m + kRes);  // outside the inflated wall
  EXPECT_NEAR(end.y(), 1.5, kRes);
  GlobalPlannerOptions strict = o;
  strict.goal_tolerance_m = 0.0;
  const GlobalPath on_wall = PlanGlobalPath(g.View(), {1.0, 1.5}, {3.1, 1.5}, strict);
  EXPECT_FALSE(on_wall.found);
  EXPECT_NE(on_wall.failure.find("goal lies on an obstacle"), std::string::npos);
  // Beyond the tolerance of every passable cell: no path either.
  strict.goal_tolerance_m = 0.2;
  EXPECT_FALSE(PlanGlobalPath(g.View(), {1.0, 1.5}, {3.1, 1.5}, strict).found);
  EXPECT_FALSE(PlanGlobalPath(g.View(), {1.0, 1.5}, {50.0, 1.5}, o).found);  // goal off the map
  // A narrow gap (0.3 m) does not let a 0.2 m radius robot through.
  PlanningGrid gap = MakeEmptyGrid(6.0, 3.0, kRes, Vec2(0.0, 0.0));
  gap.AddBox({3.0, 0.0}, {3.2, 1.35});
  gap.AddBox({3.0, 1.65}, {3.2, 3.0});
  gap.UpdateDistance();
  EXPECT_FALSE(PlanGlobalPath(gap.View(), {1.0, 1.5}, {5.0, 1.5}, o).found);
  // Its middle cells are 0.125 m from the obstacle edges: clear for a 0.05 m radius (+ 0.05 margin).
  o.robot_radius_m = 0.05;
  EXPECT_TRUE(PlanGlobalPath(gap.View(), {1.0, 1.5}, {5.0, 1.5}, o).found);
}

TEST(GlobalPath, KeepoutDiscsCloseAGapUnlessTheyHoldTheStartOrTheGoal) {
  // A wall across the room with two gaps of 0.8 m: the direct one at y = 1.5, a detour at y = 4.5.
  PlanningGrid g = MakeEmptyGrid(6.0, 6.0, kRes, Vec2(0.0, 0.0));
  g.AddBox({3.0, 0.0}, {3.2, 1.1});
  g.AddBox({3.0, 1.9}, {3.2, 4.1});
  g.AddBox({3.0, 4.9}, {3.2, 6.0});
  g.UpdateDistance();
  const GlobalPlannerOptions o;
  const Vec2 start(1.0, 1.5), goal(5.0, 1.5);
  auto max_y = [](const GlobalPath& p) {
    double m = -1e9;
    for (const Vec2& q : p.points_map) m = std::max(m, q.y());
    return m;
  };
  const GlobalPath direct = PlanGlobalPath(g.View(), start, goal, o);
  ASSERT_TRUE(direct.found);
  EXPECT_LT(max_y(direct), 2.0);
  const std::vector<Keepout> gap = {{Vec2(3.1, 1.5), 0.2}};
  const GlobalPath detour = PlanGlobalPath(g.View(), start, goal, o, gap);
  ASSERT_TRUE(detour.found);
  EXPECT_GT(max_y(detour), 4.1);  // through the other gap
  for (const Vec2& q : detour.points_map) EXPECT_GT((q - gap[0].centre_m).norm(), gap[0].radius_m);
  // Both gaps kept out: no path.
  EXPECT_FALSE(PlanGlobalPath(g.View(), start, goal, o, {gap[0], {Vec2(3.1, 4.5), 0.2}}).found);
  // A disc around the start or the goal is ignored (the robot must be able to leave and arrive).
  EXPECT_TRUE(PlanGlobalPath(g.View(), start, goal, o, {{start, 0.3}, {goal, 0.3}}).found);
}

TEST(GlobalPath, LookAheadAndBlockedStretch) {
  const std::vector<Vec2> path = {{0, 0}, {1, 0}, {2, 0}, {2, 1}, {2, 2}};
  EXPECT_TRUE(LookAheadPoint(path, 0, 1.5).isApprox(Vec2(1.5, 0)));
  EXPECT_TRUE(LookAheadPoint(path, 1, 1.5).isApprox(Vec2(2, 0.5)));
  EXPECT_TRUE(LookAheadPoint(path, 0, 10.0).isApprox(Vec2(2, 2)));
  EXPECT_EQ(NearestPathIndex(path, {1.9, 0.9}, 0, 10), 3u);
  EXPECT_EQ(NearestPathIndex(path, {0.1, 0.0}, 2, 10), 2u);  // never goes backwards
  PlanningGrid g = MakeEmptyGrid(4.0, 4.0, kRes, Vec2(-1.0, -1.0));
  g.AddDisc({2.0, 1.0}, 0.1);
  g.UpdateDistance();
  EXPECT_EQ(FirstBlockedIndex(g.View(), path, 0, 0.2, 0.0, 10.0), 3);
  EXPECT_EQ(FirstBlockedIndex(g.View(), path, 0, 0.2, 0.0, 1.5), -1);  // beyond the checked length
  // (1, 0) is about 1.3 m from the disc's cells, (0, 0) about 2.1 m: radius + margin 1.4 m blocks (1, 0).
  EXPECT_EQ(FirstBlockedIndex(g.View(), path, 0, 1.3, 0.1, 10.0), 1);
}

}  // namespace
}  // namespace fusion::plan
