// BARN-2D regression guard: a few BARN worlds (datasets/barn/) the navigator must keep solving
// with the LiDAR-only planner, and the challenge's score formula.
#include <gtest/gtest.h>

#include "common/test_paths.hpp"
#include "fusion/experiments/barn.hpp"
#include "fusion/experiments/closed_loop.hpp"
#include "fusion/sim/sensors.hpp"

namespace fusion::sim {
namespace {

TEST(Barn, ScoreFollowsTheChallengeFormula) {
  constexpr double kOt = 6.0;
  EXPECT_DOUBLE_EQ(BarnScore(false, 10.0, kOt, 4.0), 0.0);
  EXPECT_DOUBLE_EQ(BarnScore(true, 10.0, kOt, 4.0), 0.25);       // clipped at a OT: the maximum
  EXPECT_DOUBLE_EQ(BarnScore(true, 30.0, kOt, 4.0), kOt / 30.0);
  EXPECT_DOUBLE_EQ(BarnScore(true, 90.0, kOt, 4.0), 0.125);      // clipped at 8 OT: the minimum
  EXPECT_DOUBLE_EQ(BarnScore(true, 10.0, kOt, 2.0), kOt / 12.0);  // 2024: a = 2
}

TEST(Barn, WorldsHaveTheirCylinders) {
  const auto worlds = ReadBarnCylinders(test::DatasetsDir() / "barn" / "barn_cylinders_world_frame.csv");
  ASSERT_EQ(worlds.size(), 300u);
  EXPECT_EQ(worlds.at(0).size(), 113u + 96u);  // grid + containment wall (barn_world_stats: 113 filled)
  for (const Vec3& c : worlds.at(0)) EXPECT_DOUBLE_EQ(c.z(), 0.075);
}

// Worlds the navigator solves today (scripts/barn.sh), at 0.5 m/s with a 0.2 m disc.
class BarnRegression : public ::testing::TestWithParam<int> {};

TEST_P(BarnRegression, ReachesTheGoalWithoutCollision) {
  static const auto worlds = ReadBarnCylinders(test::DatasetsDir() / "barn" / "barn_cylinders_world_frame.csv");
  const BarnTask task;
  const World w = BarnWorld(worlds.at(GetParam()), task, PaperRobotRig());
  ClosedLoopOptions o;
  o.planner = PlannerMode::kLidar;
  o.render_depth = false;
  o.robot_radius_m = 0.2;
  o.success_radius_m = task.success_radius_m;
  o.timeout_s = task.timeout_s;
  const ClosedLoopResult r = RunClosedLoop(w, o);
  EXPECT_TRUE(r.outcome.success) << "world " << GetParam() << ": " << r.outcome.planner_state << ", "
                                 << r.outcome.final_goal_distance_m << " m left";
  EXPECT_FALSE(r.outcome.collided) << r.outcome.collision_object;
  EXPECT_GT(r.outcome.min_clearance_m, 0.0);
}

// 62 and 255 (hard): session 1 stalled there in front of a gap the global path led into and the
// DWA refused, did 3 recoveries and failed (one clearance rule and re-planning around stalls since).
INSTANTIATE_TEST_SUITE_P(Worlds, BarnRegression, ::testing::Values(0, 6, 12, 62, 255));

// The Jackal (0.508 x 0.430 m rectangle, planner and judge) at 0.5 m/s in worlds where it ends up
// wedged between cylinders, able neither to turn in place nor to back off straight: it backs out
// on an arc whose free stretch ends where turning is free (Navigator::FindEscapeArc), and goes on.
// Before, "neither rotating nor backing off is free" three times and the run failed (timeout).
class BarnJackalWedged : public ::testing::TestWithParam<int> {};

TEST_P(BarnJackalWedged, BacksOutOnAnArcAndReachesTheGoalWithoutCollision) {
  static const auto worlds =
      ReadBarnCylinders(test::DatasetsDir() / "barn" / "barn_cylinders_world_frame.csv");
  const BarnTask task;
  const World w = BarnWorld(worlds.at(GetParam()), task, PaperRobotRig());
  ClosedLoopOptions o;
  o.planner = PlannerMode::kLidar;
  o.render_depth = false;
  o.robot_polygon_m = JackalFootprint();
  o.success_radius_m = task.success_radius_m;
  o.timeout_s = task.timeout_s;
  struct Arcs : ClosedLoopObserver {
    int count = 0;
    void OnControl(const ControlTick& tick) override {
      count += tick.event.find("back off on an arc") != std::string::npos;
    }
  } observer;
  const ClosedLoopResult r = RunClosedLoop(w, o, &observer);
  const int arcs = observer.count;
  EXPECT_GT(arcs, 0) << "world " << GetParam() << ": the premise (the robot wedged) no longer holds";
  EXPECT_TRUE(r.outcome.success) << "world " << GetParam() << ": " << r.outcome.planner_state << ", "
                                 << r.outcome.final_goal_distance_m << " m left";
  EXPECT_FALSE(r.outcome.collided) << r.outcome.collision_object;
  EXPECT_GT(r.outcome.min_clearance_m, 0.0);
}

INSTANTIATE_TEST_SUITE_P(Worlds, BarnJackalWedged, ::testing::Values(26, 243));

}  // namespace
}  // namespace fusion::sim
