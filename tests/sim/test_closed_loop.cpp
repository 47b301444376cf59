// The closed-loop simulator against the ground truth of its worlds: reaching a goal, avoiding
// what only the cameras see, and result.json telling exactly what happened.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "common/test_paths.hpp"
#include "fusion/costmap/layered_costmap.hpp"
#include "fusion/sim/closed_loop.hpp"
#include "fusion/sim/evaluation.hpp"
#include "fusion/sim/scenario.hpp"
#include "fusion/sim/sensors.hpp"

namespace fusion::sim {
namespace {

constexpr double kCorridorHalfWidthM = 1.5;  // inner half width of the test corridor
constexpr double kWallClearM = 0.3;          // cells nearer the walls than this may be marked
constexpr int kDecimation = 8;               // cheap depth (106 x 60) keeps the tests fast

// A 12 m x 3 m corridor with the paper's rig, start at x = 1 facing +x.
World Corridor(double goal_x) {
  World w;
  w.rig = PaperRobotRig();
  const double h = kCorridorHalfWidthM + 0.05;
  AddWall(w, {0, -h}, {12, -h}, 0.1, 2.5, "wall_south");
  AddWall(w, {0, h}, {12, h}, 0.1, 2.5, "wall_north");
  AddWall(w, {-0.05, -h}, {-0.05, h}, 0.1, 2.5, "wall_west");
  AddWall(w, {12.05, -h}, {12.05, h}, 0.1, 2.5, "wall_east");
  w.start = {1.0, 0.0, 0.0};
  w.goal = {goal_x, 0.0, 0.0};
  return w;
}

ClosedLoopOptions Options(PlannerMode mode, double timeout_s) {
  ClosedLoopOptions o;
  o.planner = mode;
  o.timeout_s = timeout_s;
  o.seed = 7;
  o.depth_decimation = kDecimation;
  return o;
}

TEST(ClosedLoop, EmptyCorridorReachesTheGoal) {
  const World w = Corridor(6.0);
  const ClosedLoopResult r = RunClosedLoop(w, Options(PlannerMode::kLidar, 30.0));
  EXPECT_TRUE(r.outcome.success);
  EXPECT_FALSE(r.outcome.collided);
  EXPECT_FALSE(r.outcome.timed_out);
  const Vec2 end = r.trajectory.back().pose.translation();
  EXPECT_LE((end - w.goal.translation()).norm(), 0.3 + 1e-9);
  // The path is about the 5 m straight line (the success radius cuts 0.3 m off it).
  EXPECT_GT(r.outcome.path_length_m, 4.6);
  EXPECT_LT(r.outcome.path_length_m, 5.5);
  // Never near the walls (1.5 m from the centre line); the clearance is the footprint's (0.25 m).
  EXPECT_GT(r.outcome.min_clearance_m, 0.5);
  EXPECT_LT(r.outcome.min_clearance_m, kCorridorHalfWidthM - 0.25 + 1e-6);
  // At 0.5 m/s with 0.5 m/s^2 of acceleration, 4.7 m take at least 9.4 + 1 s.
  EXPECT_GT(r.outcome.time_s, 10.0);
}

TEST(ClosedLoop, IsDeterministicForASeed) {
  const World w = Corridor(4.0);
  const ClosedLoopResult a = RunClosedLoop(w, Options(PlannerMode::kFused, 15.0));
  const ClosedLoopResult b = RunClosedLoop(w, Options(PlannerMode::kFused, 15.0));
  ASSERT_EQ(a.trajectory.size(), b.trajectory.size());
  for (size_t i = 0; i < a.trajectory.size(); ++i) {
    ASSERT_EQ(a.trajectory[i].pose.x, b.trajectory[i].pose.x) << i;
    ASSERT_EQ(a.trajectory[i].pose.y, b.trajectory[i].pose.y) << i;
  }
  EXPECT_EQ(a.outcome.time_s, b.outcome.time_s);
}

TEST(ClosedLoop, TurningInPlaceMarksNoFloorInTheCameraLayer) {
  // Spin on the spot for 8 s: the cameras sweep the whole corridor. Whatever the camera layer
  // marks must be an obstacle: here only the walls exist.
  World w = Corridor(11.0);
  w.start = {4.0, 0.0, 0.0};
  ClosedLoopOptions o = Options(PlannerMode::kFused, 8.0);
  o.controller = Controller::kConstantCommand;
  o.constant_command = {0.0, 0.8};
  const ClosedLoopResult r = RunClosedLoop(w, o);
  EXPECT_TRUE(r.outcome.timed_out);
  EXPECT_FALSE(r.outcome.collided);
  const costmap::LayeredCostmap& cm = *r.costmap;
  const auto& g = cm.geometry();
  int marked_inside = 0, observed_inside = 0;
  for (int row = 0; row < g.height; ++row)
    for (int col = 0; col < g.width; ++col) {
      const Vec2 c = g.CellCenter(col, row);
      if (std::abs(c.y()) > kCorridorHalfWidthM - kWallClearM || c.x() < kWallClearM || c.x() > 12.0 - kWallClearM) continue;
      if (cm.camera().observed.at(col, row)) ++observed_inside;
      if (cm.camera().observed.at(col, row) && cm.camera().cost.at(col, row) >= costmap::kCostObstacleThreshold)
        ++marked_inside;
    }
  EXPECT_GT(observed_inside, 1000);  // the cameras did see the floor around the robot
  EXPECT_EQ(marked_inside, 0);
}

}  // namespace
}  // namespace fusion::sim
