// The navigator around the DWA, in a kinematic closed loop on synthetic grids: the robot executes
// each command exactly for one control period (a unicycle integrated in fine steps), and the test
// checks what the issue asks: it reaches a goal 15 m down a corridor on a straight path, passes a
// box with clearance, never commands a velocity that leads into an obstacle of its map, recovers
// (rotate, back off) with a bounded number of tries, and does not oscillate.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <vector>
#include <algorithm>

#include "fusion/core/error.hpp"
#include "fusion/plan/navigator.hpp"

namespace fusion::plan {
namespace {

constexpr double kRes = 0.05;            // m
constexpr double kTick = 0.1;            // s: control period (the DWA's default)
constexpr double kAccelSlack = 1e-9;     // m/s, rad/s: commands within the acceleration limits

struct LoopRun {
  std::vector<Pose2> poses;
  std::vector<PlannerOutput> outputs;
  NavState final_state = NavState::kTracking;
  double min_clearance_m = 1e9;          // true clearance of the executed motion
  double min_braking_clearance_m = 1e9;  // clearance of "this command, then brake" (Fox's safety)
  int recovery_events = 0;
  double time_s = 0.0;
};

// Clearance of the circular robot at p, straight from the obstacle cells (not the planner's code).
double TrueClearance(const PlanningGrid& g, const Vec2& p, double radius_m) {
  double best = 1e9;
  const int reach = static_cast<int>(std::ceil((radius_m + 0.5) / g.resolution_m));
  const Eigen::Vector2i c = g.View().CellOf(p);
  for (int row = c.y() - reach; row <= c.y() + reach; ++row) {
    for (int col = c.x() - reach; col <= c.x() + reach; ++col) {
      if (!g.View().Contains(col, row)) continue;
      if (!g.obstacle[static_cast<size_t>(row) * g.width + col]) continue;
      // Distance from p to the obstacle cell's square.
      const Vec2 lo = g.View().CellCenter(col, row) - Vec2::Constant(0.5 * g.resolution_m);
      const Vec2 hi = lo + Vec2::Constant(g.resolution_m);
      const Vec2 q = p.cwiseMax(lo).cwiseMin(hi);
      best = std::min(best, (p - q).norm());
    }
  }
  return best - radius_m;
}

// FUSION_PLAN_TRACE=1 prints every tick (for debugging a failing scenario).
void Trace(int tick, const Pose2& pose, const PlannerOutput& out) {
  if (!std::getenv("FUSION_PLAN_TRACE")) return;
  std::printf("%4d %7.3f %7.3f %7.3f  v=%6.3f w=%6.3f %-16s adm=%3d %s\n", tick, pose.x, pose.y, pose.theta,
              out.command.v_mps, out.command.omega_radps, ToString(out.state), out.dwa.admissible_count,
              out.event.c_str());
}

// The planner reads `view` when given (e.g. with an unknown mask), else g.View(); the truth is g.
LoopRun Simulate(Navigator& nav, const PlanningGrid& g, Pose2 pose, double max_time_s,
                 const GridView* view = nullptr) {
  LoopRun run;
  const DwaOptions& d = nav.options().dwa;
  const double radius = d.footprint.radius_m;
  Velocity vel;
  for (int tick = 0; tick * kTick < max_time_s; ++tick) {
    PlannerInput in;
    in.t_ns = SecondsToNs(tick * kTick);
    in.pose_map = pose;
    in.velocity = vel;
    in.grid = view ? *view : g.View();
    const PlannerOutput out = nav.Plan(in);
    Trace(tick, pose, out);
    run.outputs.push_back(out);
    run.poses.push_back(pose);
    if (!out.event.empty() && out.event.rfind("recovery ", 0) == 0) ++run.recovery_events;
    // The command is reachable within one step.
    EXPECT_LE(std::abs(out.command.v_mps - vel.v_mps), d.accel_v_mps2 * kTick + kAccelSlack) << tick;
    EXPECT_LE(std::abs(out.command.omega_radps - vel.omega_radps), d.accel_omega_radps2 * kTick + kAccelSlack);
    // "Never commands a velocity that leads into an obstacle": holding it for one period and then
    // braking at the limits stops short of every obstacle of the map.
    {
      Pose2 p = pose;
      Velocity u = out.command;
      double t = 0.0;
      while (std::abs(u.v_mps) > 1e-9 || std::abs(u.omega_radps) > 1e-9) {
        p = ArcPose(p, u, 0.01);
        t += 0.01;
        run.min_braking_clearance_m = std::min(run.min_braking_clearance_m, TrueClearance(g, p.translation(), radius));
        if (t >= kTick - 1e-9) {
          auto toward0 = [](double x, double step) { return x > 0 ? std::max(0.0, x - step) : std::min(0.0, x + step); };
          u.v_mps = toward0(u.v_mps, d.brake_v_mps2 * 0.01);
          u.omega_radps = toward0(u.omega_radps, d.brake_omega_radps2 * 0.01);
        }
        if (t > 10.0) break;
      }
    }
    // Execute exactly for one period.
    for (int k = 0; k < 10; ++k) {
      pose = ArcPose(pose, out.command, kTick / 10);
      run.min_clearance_m = std::min(run.min_clearance_m, TrueClearance(g, pose.translation(), radius));
    }
    vel = out.command;
    run.final_state = out.state;
    run.time_s = tick * kTick;
    if (out.state == NavState::kReached && std::abs(vel.v_mps) < 1e-9 && std::abs(vel.omega_radps) < 1e-9) break;
    if (out.state == NavState::kFailed && std::abs(vel.v_mps) < 1e-9 && std::abs(vel.omega_radps) < 1e-9) break;
  }
  run.poses.push_back(pose);
  return run;
}

// A corridor along x: walls of 0.1 m at y = 0 and y = width_m, closed at both ends.
PlanningGrid Corridor(double length_m, double width_m) {
  PlanningGrid g = MakeEmptyGrid(length_m, width_m + 0.4, kRes, Vec2(0.0, -0.2));
  g.AddBox({0.0, -0.2}, {length_m, 0.0});
  g.AddBox({0.0, width_m}, {length_m, width_m + 0.2});
  g.AddBox({0.0, -0.2}, {0.1, width_m + 0.2});
  g.AddBox({length_m - 0.1, -0.2}, {length_m, width_m + 0.2});
  g.UpdateDistance();
  return g;
}

TEST(ClosedLoop, Reaches15mDownAnEmptyCorridorOnAStraightPath) {
  const PlanningGrid g = Corridor(17.0, 2.0);
  NavigatorOptions o;
  const Pose2 goal{16.0, 1.0, 0.0};
  Navigator nav(o, goal);
  const LoopRun run = Simulate(nav, g, {1.0, 1.0, 0.0}, 60.0);
  ASSERT_EQ(run.final_state, NavState::kReached) << "after " << run.time_s << " s";
  const Pose2 end = run.poses.back();
  EXPECT_LE(std::hypot(end.x - goal.x, end.y - goal.y), o.xy_goal_tolerance_m);
  EXPECT_LE(std::abs(WrapAngle(end.theta - goal.theta)), o.yaw_goal_tolerance_rad);
  // Straight: the robot stays within 5 cm of the centre line and never turns back.
  constexpr double kStraightTolM = 0.05;
  for (const Pose2& p : run.poses) EXPECT_NEAR(p.y, 1.0, kStraightTolM);
  // 15 m at up to 0.5 m/s: about 30 s plus speeding up and slowing down.
  EXPECT_LT(run.time_s, 40.0);
  EXPECT_GT(run.min_clearance_m, 0.7);
  EXPECT_EQ(run.recovery_events, 0);
}

// A BARN-like start (issue: every BARN run began with a loop of about 1 m): the robot stands in a
// U-shaped pen facing +y, an obstacle field ahead leaves a 0.8 m channel, the goal lies beyond it.
// Its LiDAR sees 240 degrees: the stretch of the pen's back wall in the 60-degree sector behind it
// is unseen (unknown in its map, not an obstacle), like everything outside the pen and beyond the
// field's front. Through the unseen back wall and round the pen is
// shorter for a planner that costs unknown space like free space and walls heavily than the
// channel: the first path went backwards and the robot circled. Unknown space must cost more.
struct BlindStart {
  PlanningGrid grid;
  std::vector<std::uint8_t> unknown;
  Pose2 start{2.25, 3.0, kPi / 2};
  Pose2 goal{2.25, 13.0, kPi / 2};
  GridView View() const {
    GridView v = grid.View();
    v.unknown = unknown.data();
    return v;
  }
};

BlindStart MakeBlindStart() {
  BlindStart b;
  b.grid = MakeEmptyGrid(12.5, 18.0, kRes, Vec2(-4.0, -3.0));
  b.grid.AddBox({0.0, 0.0}, {0.1, 5.0});   // the pen's sides
  b.grid.AddBox({4.4, 0.0}, {4.5, 5.0});
  b.grid.AddBox({0.0, 5.0}, {1.85, 9.5});  // the field, with a 0.8 m channel at x in [1.85, 2.65]
  b.grid.AddBox({2.65, 5.0}, {4.5, 9.5});
  b.unknown.assign(b.grid.obstacle.size(), 0);
  const Vec2 p0 = b.start.translation();
  for (int row = 0; row < b.grid.height; ++row) {
    for (int col = 0; col < b.grid.width; ++col) {
      const Vec2 c = b.grid.View().CellCenter(col, row);
      const Vec2 d = c - p0;
      const bool behind = d.norm() > 1e-9 && std::acos(std::clamp(-d.y() / d.norm(), -1.0, 1.0)) < DegToRad(30.0);
      const bool outside = c.x() < 0.0 || c.x() > 4.5 || c.y() < 0.0 || c.y() > 5.0;
      const size_t i = static_cast<size_t>(row) * b.grid.width + col;
      // The back wall (y in [0, 0.1]) is seen only outside the blind sector.
      if (c.y() >= 0.0 && c.y() <= 0.1 && c.x() >= 0.0 && c.x() <= 4.5 && !behind) b.grid.obstacle[i] = 1;
      b.unknown[i] = (behind || outside) && !b.grid.obstacle[i] ? 1 : 0;
    }
  }
  b.grid.UpdateDistance();
  return b;
}

// A node with a large map gives the DWA a window around the robot and the global planner the
// whole map, computed only when it re-plans (PlannerInput::global_grid).
TEST(ClosedLoop, ALocalWindowForTheDwaAndTheWholeMapOnlyWhenReplanning) {
  const PlanningGrid g = Corridor(17.0, 2.0);
  const GridView whole = g.View();
  constexpr int kHalfCells = 60;  // a 6 m window: the goal, 15 m away, lies outside it
  std::vector<float> window;
  const auto local_view = [&](const Pose2& pose) {
    const Eigen::Vector2i c = whole.CellOf(pose.translation());
    const int c0 = std::max(0, c.x() - kHalfCells), c1 = std::min(whole.width - 1, c.x() + kHalfCells);
    const int r0 = std::max(0, c.y() - kHalfCells), r1 = std::min(whole.height - 1, c.y() + kHalfCells);
    GridView v = whole;
    v.width = c1 - c0 + 1;
    v.height = r1 - r0 + 1;
    v.origin_m = whole.origin_m + Vec2(c0, r0) * whole.resolution_m;
    window.resize(static_cast<std::size_t>(v.width) * v.height);
    for (int r = 0; r < v.height; ++r)
      for (int col = 0; col < v.width; ++col)
        window[static_cast<std::size_t>(r) * v.width + col] = whole.DistanceAtCell(c0 + col, r0 + r);
    v.distance_m = window.data();
    return v;
  };
  const auto run = [&](bool give_whole_map, int* global_calls, int* replans) {
    Navigator nav(NavigatorOptions{}, {16.0, 1.0, 0.0});
    Pose2 pose{1.0, 1.0, 0.0};
    Velocity vel;
    NavState state = NavState::kTracking;
    for (int tick = 0; tick < 600 && state != NavState::kReached && state != NavState::kFailed; ++tick) {
      PlannerInput in;
      in.t_ns = SecondsToNs(tick * kTick);
      in.pose_map = pose;
      in.velocity = vel;
      in.grid = local_view(pose);
      if (give_whole_map) in.global_grid = [&] { ++*global_calls; return whole; };
      const PlannerOutput out = nav.Plan(in);
      *replans += out.replanned ? 1 : 0;
      for (int k = 0; k < 10; ++k) pose = ArcPose(pose, out.command, kTick / 10);
      vel = out.command;
      state = out.state;
    }
    return state;
  };
  int calls = 0, replans = 0;
  EXPECT_EQ(run(true, &calls, &replans), NavState::kReached);
  EXPECT_GE(replans, 2);         // the first tick and every replan_period_s (2 s) of a ~35 s drive
  EXPECT_EQ(calls, replans);     // the whole map is made exactly when the path is re-planned
  // The window alone has no path to a goal outside it.
  int no_calls = 0, no_replans = 0;
  EXPECT_EQ(run(false, &no_calls, &no_replans), NavState::kFailed);
  EXPECT_EQ(no_calls, 0);
}

TEST(ClosedLoop, StartsTowardsTheGoalWhenItCannotSeeBehindIt) {
  const BlindStart b = MakeBlindStart();
  NavigatorOptions o;
  {
    // The cause, kept visible: unknown space priced like free space sends the path backwards.
    GlobalPlannerOptions free_unknown = o.global;
    free_unknown.robot_radius_m = o.dwa.footprint.radius_m;
    free_unknown.safety_margin_m = o.dwa.contact_margin_m;
    free_unknown.unknown_cost_weight = 0.0;
    const GlobalPath back = PlanGlobalPath(b.View(), b.start.translation(), b.goal.translation(), free_unknown);
    ASSERT_TRUE(back.found);
    double min_y = 1e9;
    for (const Vec2& q : back.points_map) min_y = std::min(min_y, q.y());
    EXPECT_LT(min_y, 0.0) << "the unseen back wall is no longer the cheaper way: the test lost its point";
  }
  Navigator nav(o, b.goal);
  const GridView view = b.View();
  const LoopRun run = Simulate(nav, b.grid, b.start, 60.0, &view);
  ASSERT_EQ(run.final_state, NavState::kReached);
  // No loop: the driven path is within 5 % of the straight line, and the heading never turns
  // more than 30 degrees away from +y (the direction of the goal and of the channel).
  double length = 0.0, worst_heading = 0.0;
  for (size_t k = 1; k < run.poses.size(); ++k) {
    length += (run.poses[k].translation() - run.poses[k - 1].translation()).norm();
    worst_heading = std::max(worst_heading, std::abs(WrapAngle(run.poses[k].theta - kPi / 2)));
  }
  const double straight = (b.goal.translation() - b.start.translation()).norm();
  constexpr double kMaxDetour = 1.05;
  const double kMaxHeadingOffRad = DegToRad(30.0);
  EXPECT_LT(length, kMaxDetour * straight);
  EXPECT_LT(worst_heading, kMaxHeadingOffRad);
  EXPECT_GT(run.min_clearance_m, 0.0);
}

TEST(ClosedLoop, PassesABoxWithClearanceAndNeverCommandsIntoAnObstacle) {
  PlanningGrid g = Corridor(17.0, 3.0);
  g.AddBox({7.0, 1.0}, {7.8, 2.2});  // a 0.8 x 1.2 m box in the middle of the corridor
  g.UpdateDistance();
  NavigatorOptions o;
  const Pose2 goal{16.0, 1.5, 0.0};
  Navigator nav(o, goal);
  const LoopRun run = Simulate(nav, g, {1.0, 1.5, 0.0}, 90.0);
  ASSERT_EQ(run.final_state, NavState::kReached) << "after " << run.time_s << " s";
  // It went round the box (passing its x range off the box's y range) with clearance.
  bool passed = false;
  for (const Pose2& p : run.poses) passed = passed || (p.x > 7.0 && p.x < 7.8);
  EXPECT_TRUE(passed);
  constexpr double kMinClearanceM = 0.1;
  EXPECT_GT(run.min_clearance_m, kMinClearanceM);
  EXPECT_GT(run.min_braking_clearance_m, 0.0);
  EXPECT_EQ(run.recovery_events, 0);
}

TEST(ClosedLoop, FoxWindowNormalisationAndAPolygonFootprintAlsoPassTheBox) {
  PlanningGrid g = Corridor(12.0, 3.0);
  g.AddBox({5.0, 1.0}, {5.8, 2.2});
  g.UpdateDistance();
  for (const bool polygon : {false, true}) {
    NavigatorOptions o;
    o.dwa.normalization = Normalization::kWindow;
    if (polygon) o.dwa.footprint.polygon_base = {{0.25, 0.18}, {-0.2, 0.18}, {-0.2, -0.18}, {0.25, -0.18}};
    Navigator nav(o, {11.0, 1.5, 0.0});
    const LoopRun run = Simulate(nav, g, {1.0, 1.5, 0.0}, 90.0);
    EXPECT_EQ(run.final_state, NavState::kReached) << "polygon " << polygon << " after " << run.time_s << " s";
    // The circle of the polygon's circumscribed radius bounds it: its true clearance stays positive.
    EXPECT_GT(run.min_clearance_m + o.dwa.footprint.CircumscribedRadius() - 0.2, 0.0) << "polygon " << polygon;
  }
}

TEST(ClosedLoop, ReplansWhenAnObstacleAppearsOnThePath) {
  PlanningGrid g = Corridor(12.0, 3.0);
  NavigatorOptions o;
  o.replan_period_s = 100.0;  // only a blocked path re-plans
  Navigator nav(o, {11.0, 1.5, 0.0});
  Pose2 pose{1.0, 1.5, 0.0};
  Velocity vel;
  bool blocked_replan = false;
  PlanningGrid changed = g;
  changed.AddBox({6.0, 0.8}, {6.6, 2.2});
  changed.UpdateDistance();
  double min_clear = 1e9;
  for (int tick = 0; tick < 400; ++tick) {
    const PlanningGrid& map = tick < 20 ? g : changed;  // the box shows up after 2 s
    PlannerInput in{SecondsToNs(tick * kTick), pose, vel, map.View()};
    const PlannerOutput out = nav.Plan(in);
    Trace(tick, pose, out);
    if (tick >= 20 && out.replanned && out.event.find("path blocked") != std::string::npos) blocked_replan = true;
    for (int k = 0; k < 10; ++k) {
      pose = ArcPose(pose, out.command, kTick / 10);
      min_clear = std::min(min_clear, TrueClearance(changed, pose.translation(), o.dwa.footprint.radius_m));
    }
    vel = out.command;
    if (out.state == NavState::kReached) break;
  }
  EXPECT_TRUE(blocked_replan);
  EXPECT_EQ(nav.state(), NavState::kReached);
  // The box appears 4 m ahead of a robot at full speed: it must not touch it.
  EXPECT_GT(min_clear, 0.0);
  // The new path avoids the box.
  for (const Vec2& p : nav.path().points_map) {
    EXPECT_GE(changed.View().ObstacleDistance(p), o.dwa.footprint.radius_m) << p.transpose();
  }
}

// With defer_periodic_replan (fusion_node runs the periodic re-plans on a worker thread), the
// periodic re-plans are requested, not computed, and the newest answer is installed; a path that
// becomes blocked is still re-planned in the tick.
TEST(ClosedLoop, DeferredPeriodicReplansAreRequestedAndABlockedPathStillReplansInTheTick) {
  PlanningGrid g = Corridor(12.0, 3.0);
  PlanningGrid changed = g;
  changed.AddBox({6.0, 0.8}, {6.6, 2.2});
  changed.UpdateDistance();
  NavigatorOptions o;
  o.replan_period_s = 1.0;
  Navigator nav(o, {11.0, 1.5, 0.0});
  Pose2 pose{1.0, 1.5, 0.0};
  Velocity vel;
  int in_tick = 0, requests = 0, accepted = 0, blocked_in_tick = 0;
  std::optional<GlobalPlanResult> answer;  // the caller's worker: answers at the next tick
  for (int tick = 0; tick < 400; ++tick) {
    const PlanningGrid& map = tick < 20 ? g : changed;  // the box shows up after 2 s
    if (answer) {
      accepted += nav.AcceptGlobalPath(*answer) ? 1 : 0;
      EXPECT_FALSE(nav.AcceptGlobalPath(*answer)) << "answered twice";
      answer.reset();
    }
    PlannerInput in;
    in.t_ns = SecondsToNs(tick * kTick);
    in.pose_map = pose;
    in.velocity = vel;
    in.grid = map.View();
    in.defer_periodic_replan = true;
    const PlannerOutput out = nav.Plan(in);
    in_tick += out.replanned ? 1 : 0;
    if (out.replanned && out.event.find("path blocked") != std::string::npos) ++blocked_in_tick;
    if (out.replan_request) {
      EXPECT_FALSE(out.replanned);
      ++requests;
      answer = PlanRequestedPath(map.View(), *out.replan_request);
    }
    for (int k = 0; k < 10; ++k) pose = ArcPose(pose, out.command, kTick / 10);
    vel = out.command;
    if (out.state == NavState::kReached) break;
  }
  EXPECT_EQ(nav.state(), NavState::kReached);
  EXPECT_GE(blocked_in_tick, 1);            // the box: re-planned at once, not left to the worker
  EXPECT_EQ(in_tick, 1 + blocked_in_tick);  // the first path and the blocked ones; no periodic one
  EXPECT_GE(requests, 5);                   // ~1 s apart over a ~25 s drive
  EXPECT_GE(accepted, requests - blocked_in_tick - 1);  // all but one overtaken by a blocked re-plan
  for (const Vec2& p : nav.path().points_map)
    EXPECT_GE(changed.View().ObstacleDistance(p), o.dwa.footprint.radius_m) << p.transpose();
  // An answer to an older request (or of another goal) is not installed.
  GlobalPlanResult stale;
  stale.request.t_ns = 1;
  stale.request.goal_map = Vec2(11.0, 1.5);
  stale.path.found = true;
  EXPECT_FALSE(nav.AcceptGlobalPath(stale));
}

TEST(Recovery, UnreachableGoalFailsAfterTheBoundedNumberOfTries) {
  PlanningGrid g = Corridor(8.0, 2.0);
  g.AddBox({4.0, 0.0}, {4.2, 2.0});  // the corridor is cut in two
  g.UpdateDistance();
  NavigatorOptions o;
  o.max_recovery_attempts = 2;
  Navigator nav(o, {7.0, 1.0, 0.0});
  const LoopRun run = Simulate(nav, g, {1.0, 1.0, 0.0}, 120.0);
  EXPECT_EQ(run.final_state, NavState::kFailed);
  EXPECT_EQ(run.recovery_events, 2);
  EXPECT_NE(run.outputs.back().event.find("failed"), std::string::npos) << run.outputs.back().event;
  EXPECT_GT(run.min_clearance_m, 0.0);
  EXPECT_LT(run.time_s, 60.0);  // bounded: it gives up rather than trying for ever
}

// Issue 17 item 9: an open-loop replay (the pose comes from the log, not from the commands) with
// a rolling window (10 m around the robot) whose goal lies outside it: failed at once; no
// re-plan while nothing changes, nor while the robot walks without the window reaching the goal;
// tracking again as soon as the window can hold the goal.
TEST(Recovery, AFailedNavigatorRetriesWhenTheWindowCanHoldTheGoalAndOnlyThen) {
  NavigatorOptions o;
  Navigator nav(o, {14.0, 5.0, 0.0});
  int tick = 0;
  auto plan = [&](double x) {
    const PlanningGrid window = MakeEmptyGrid(10.0, 10.0, kRes, {x - 5.0, 0.0});
    PlannerInput in;
    in.t_ns = SecondsToNs(tick++ * kTick);
    in.pose_map = {x, 5.0, 0.0};
    in.grid = window.View();
    return nav.Plan(in);
  };
  const PlannerOutput first = plan(2.0);
  ASSERT_EQ(first.state, NavState::kFailed) << first.event;
  for (int i = 0; i < 200; ++i) {  // 20 s standing
    const PlannerOutput out = plan(2.0);
    ASSERT_EQ(out.state, NavState::kFailed);
    ASSERT_FALSE(out.replanned) << "t = " << tick * kTick << " s: " << out.event;
  }
  for (int i = 0; i < 200; ++i) {  // walking 6 m in 20 s: the window ends at x = 13, short of the goal
    const PlannerOutput out = plan(2.0 + 0.03 * i);
    ASSERT_EQ(out.state, NavState::kFailed);
    ASSERT_FALSE(out.replanned) << "t = " << tick * kTick << " s: " << out.event;
  }
  std::optional<PlannerOutput> resumed;
  double x = 8.0;
  for (int i = 0; i < 100 && !resumed; ++i, x += 0.03) {
    const PlannerOutput out = plan(x);
    if (out.state != NavState::kFailed) resumed = out;
  }
  ASSERT_TRUE(resumed.has_value()) << "still failed with the goal in the window";
  EXPECT_GT(x, 9.0);                                                   // not before the window could hold it
  EXPECT_LT(x, 9.0 + 0.03 * (o.failed_retry_period_s / kTick) + 0.1);  // and at the first try after
  EXPECT_EQ(resumed->state, NavState::kTracking);
  EXPECT_NE(resumed->event.find("retried (moved"), std::string::npos) << resumed->event;
  EXPECT_GT(resumed->command.v_mps, 0.0);  // towards the goal (+x)
  EXPECT_GT(resumed->target_map.x(), x);
}

// A goal on the map that no path reaches (walled in): failed after the recoveries; while the
// robot walks, one re-plan per failed_retry_period_s at most, each failing again.
TEST(Recovery, AFailedNavigatorRetriesAtMostOncePerPeriodWhileTheRobotMoves) {
  NavigatorOptions o;
  o.max_recovery_attempts = 0;  // fail at the first stall
  Navigator nav(o, {14.0, 5.0, 0.0});
  PlanningGrid g = MakeEmptyGrid(20.0, 10.0, kRes, {0.0, 0.0});
  g.AddBox({13.0, 4.0}, {15.0, 4.2});
  g.AddBox({13.0, 5.8}, {15.0, 6.0});
  g.AddBox({13.0, 4.0}, {13.2, 6.0});
  g.AddBox({14.8, 4.0}, {15.0, 6.0});
  g.UpdateDistance();
  int tick = 0;
  auto plan = [&](double x) {
    PlannerInput in;
    in.t_ns = SecondsToNs(tick++ * kTick);
    in.pose_map = {x, 5.0, 0.0};
    in.grid = g.View();
    return nav.Plan(in);
  };
  bool failed = false;
  for (int i = 0; i < 50 && !failed; ++i) failed = plan(2.0).state == NavState::kFailed;
  ASSERT_TRUE(failed);
  for (int i = 0; i < 100; ++i) ASSERT_FALSE(plan(2.0).replanned);
  int tries = 0;
  for (int i = 0; i < 200; ++i) {  // 6 m in 20 s
    const PlannerOutput out = plan(2.0 + 0.03 * i);
    ASSERT_EQ(out.state, NavState::kFailed);
    if (!out.replanned) continue;
    ++tries;
    EXPECT_NE(out.event.find("failed: retried (moved"), std::string::npos) << out.event;
    EXPECT_NE(out.event.find("no global path"), std::string::npos) << out.event;
  }
  EXPECT_GE(tries, 5);
  EXPECT_LE(tries, static_cast<int>(20.0 / o.failed_retry_period_s) + 1);
}

// No recovery brings a goal off the map onto it: failed at the first tick, none tried.
TEST(Recovery, AGoalOffTheMapFailsAtOnceWithoutRecoveries) {
  Navigator nav(NavigatorOptions{}, {14.0, 5.0, 0.0});
  const PlanningGrid g = MakeEmptyGrid(10.0, 10.0, kRes, {0.0, 0.0});
  PlannerInput in;
  in.pose_map = {2.0, 5.0, 0.0};
  in.grid = g.View();
  const PlannerOutput out = nav.Plan(in);
  EXPECT_EQ(out.state, NavState::kFailed);
  EXPECT_EQ(out.event, "failed: no global path: goal is outside the map");
  EXPECT_EQ(out.recovery_attempts, 0);
}

TEST(Recovery, AFailedNavigatorStandingStillRetriesWhenItsMapHasGrown) {
  NavigatorOptions o;
  o.max_recovery_attempts = 0;
  Navigator nav(o, {14.0, 5.0, 0.0});
  const PlanningGrid g = MakeEmptyGrid(10.0, 10.0, kRes, {0.0, 0.0});
  // Half the grid observed, then (the laser saw more) every cell.
  std::vector<std::uint8_t> half(static_cast<std::size_t>(g.width) * g.height, 0);
  std::fill(half.begin(), half.begin() + static_cast<std::ptrdiff_t>(half.size() / 2), std::uint8_t{1});
  GridView partly = g.View();
  partly.unknown = half.data();
  int tick = 0;
  auto plan = [&](const GridView& view) {
    PlannerInput in;
    in.t_ns = SecondsToNs(tick++ * kTick);
    in.pose_map = {2.0, 5.0, 0.0};
    in.grid = view;
    return nav.Plan(in);
  };
  bool failed = false;
  for (int i = 0; i < 50 && !failed; ++i) failed = plan(partly).state == NavState::kFailed;
  ASSERT_TRUE(failed);
  for (int i = 0; i < 50; ++i) ASSERT_FALSE(plan(partly).replanned);
  const PlannerOutput out = plan(g.View());
  EXPECT_TRUE(out.replanned);
  EXPECT_EQ(out.state, NavState::kFailed);  // the goal is still outside the map
  EXPECT_NE(out.event.find("more observed cells"), std::string::npos) << out.event;
  for (int i = 0; i < 50; ++i) ASSERT_FALSE(plan(g.View()).replanned);  // and not again
}

// An 8 x 6 m walled room with a dead end for a 0.6 x 0.3 m rectangle: open at x = 5.0, closed at
// x = end_x, between walls whose boxes reach up to lo_y and down from hi_y (AddBox: cell centres).
PlanningGrid RoomWithDeadEnd(double lo_y, double hi_y, double end_x) {
  PlanningGrid g = MakeEmptyGrid(8.0, 6.0, kRes, Vec2(0.0, 0.0));
  g.AddBox({0.0, 0.0}, {8.0, 0.1});
  g.AddBox({0.0, 5.9}, {8.0, 6.0});
  g.AddBox({0.0, 0.0}, {0.1, 6.0});
  g.AddBox({7.9, 0.0}, {8.0, 6.0});
  g.AddBox({5.0, 0.0}, {8.0, lo_y});
  g.AddBox({5.0, hi_y}, {8.0, 6.0});
  g.AddBox({end_x, 0.0}, {8.0, 6.0});
  return g;
}
// The rectangle's corners and edge midpoints (base_link frame), where contact is checked.
const std::vector<Vec2> kRectangleChecks = {Vec2(0.3, 0.15),  Vec2(-0.3, 0.15), Vec2(-0.3, -0.15),
                                            Vec2(0.3, -0.15), Vec2(0.3, 0.0),   Vec2(-0.3, 0.0),
                                            Vec2(0.0, 0.15),  Vec2(0.0, -0.15)};

TEST(Recovery, BacksOffWhenItCannotTurnAndThenReachesTheGoal) {
  // A 0.6 x 0.3 m rectangular robot has driven into a 0.5 m wide dead end: it cannot turn in
  // place there and the DWA never reverses (v_min = 0). The goal is behind it, in the room.
  // The dead end: x in [5.0, 6.2], y in [2.75, 3.25], closed at x = 6.2.
  PlanningGrid g = RoomWithDeadEnd(2.74, 3.26, 6.2);
  g.UpdateDistance();
  NavigatorOptions o;
  o.dwa.footprint.polygon_base = {{0.3, 0.15}, {-0.3, 0.15}, {-0.3, -0.15}, {0.3, -0.15}};
  // Turning swings the corners 0.335 m out: a wider margin for the one-cell quantisation and the
  // control period (as the BARN challenge pads its footprint by 0.1 m).
  o.dwa.contact_margin_m = 0.1;
  o.dwa.brake_after_control_period = true;
  o.backoff_distance_m = 1.2;
  o.backoff_timeout_s = 15.0;
  Navigator nav(o, {2.0, 3.0, kPi});
  Pose2 pose{5.77, 3.0, 0.0};  // front 0.13 m from the dead end's end
  Velocity vel;
  bool backed_off = false;
  for (int tick = 0; tick < 900; ++tick) {
    PlannerInput in{SecondsToNs(tick * kTick), pose, vel, g.View()};
    const PlannerOutput out = nav.Plan(in);
    backed_off = backed_off || out.state == NavState::kRecoveryBackoff;
    Trace(tick, pose, out);
    if (out.state == NavState::kRecoveryBackoff) {
      EXPECT_LT(out.command.v_mps, 1e-9);
    }
    for (int k = 0; k < 10; ++k) pose = ArcPose(pose, out.command, kTick / 10);
    // The rectangle never touches a wall (checked at its corners and edge midpoints).
    for (const Vec2& q : kRectangleChecks) {
      ASSERT_GT(g.View().ObstacleDistance(pose.transform(q)), -1e-9) << "tick " << tick;
    }
    vel = out.command;
    if (out.state == NavState::kReached || out.state == NavState::kFailed) break;
  }
  EXPECT_TRUE(backed_off);
  EXPECT_EQ(nav.state(), NavState::kReached);
}

// A rectangle wedged in a slot that it can neither leave forwards, turn in, nor back out of:
// each recovery finds neither rotating nor backing off free, and after max_recovery_attempts the
// navigator fails (it counted the attempts from (0, 0), more than 1 m away, so it restarted at
// attempt 1 every time and stood there until the run's timeout: BARN world 237 with the Jackal).
TEST(Recovery, AWedgedRobotThatCanNeitherTurnNorBackOffFailsAfterTheBoundedAttempts) {
  PlanningGrid g = MakeEmptyGrid(6.0, 6.0, kRes, Vec2(0.0, 0.0));
  // The slot around the robot at (3, 3), heading +x: 0.6 x 0.3 m, walls 0.06 m from every edge.
  g.AddBox({2.55, 2.0}, {3.45, 2.78});  // below
  g.AddBox({2.55, 3.22}, {3.45, 4.0});  // above
  g.AddBox({2.0, 2.0}, {2.63, 4.0});    // behind
  g.AddBox({3.37, 2.0}, {4.0, 4.0});    // ahead
  g.UpdateDistance();
  NavigatorOptions o;
  o.dwa.footprint.polygon_base = {{0.3, 0.15}, {-0.3, 0.15}, {-0.3, -0.15}, {0.3, -0.15}};
  Navigator nav(o, {5.5, 5.5, 0.0});
  const Pose2 pose{3.0, 3.0, 0.0};
  int neither = 0;
  for (int tick = 0; tick < 600 && nav.state() != NavState::kFailed; ++tick) {
    const PlannerOutput out = nav.Plan({SecondsToNs(tick * kTick), pose, {}, g.View()});
    if (out.event.find("neither rotating nor backing off is free") != std::string::npos) ++neither;
  }
  EXPECT_EQ(nav.state(), NavState::kFailed);
  EXPECT_EQ(neither, o.max_recovery_attempts);
}

// Backing off is checked with the bare footprint, as turning is: a rectangle 0.08 m from the walls
// of a dead end (it cannot turn there, the DWA never reverses) whose way back passes a post 0.03 m
// from its side, inside the DWA's 0.05 m contact margin but clear. With the margin it could
// neither turn nor back off and failed (the Jackal wedged between BARN cylinders); it backs out
// past the post without touching it and reaches the goal behind it.
TEST(Recovery, BacksOffPastAnObstacleInsideTheContactMarginButClear) {
  // The dead end: x in [5.0, 5.9], y in [2.75, 3.25] (robot 0.6 x 0.3 m at (5.5, 2.98): 0.08 m
  // from the wall below, whose cells end at y = 2.75).
  PlanningGrid g = RoomWithDeadEnd(2.76, 3.24, 5.9);
  // The post behind: its cells' top edge at y = 2.80, 0.03 m below the robot's side (2.83).
  g.AddBox({4.85, 2.71}, {4.95, 2.79});
  g.UpdateDistance();
  NavigatorOptions o;
  o.dwa.footprint.polygon_base = {{0.3, 0.15}, {-0.3, 0.15}, {-0.3, -0.15}, {0.3, -0.15}};
  o.backoff_distance_m = 1.2;
  o.backoff_timeout_s = 15.0;
  Navigator nav(o, {1.0, 3.0, kPi});
  Pose2 pose{5.5, 2.98, 0.0};
  Velocity vel;
  bool backed_off = false;
  double closest = 1e9;
  for (int tick = 0; tick < 1200; ++tick) {
    PlannerInput in{SecondsToNs(tick * kTick), pose, vel, g.View()};
    const PlannerOutput out = nav.Plan(in);
    backed_off = backed_off || out.state == NavState::kRecoveryBackoff;
    Trace(tick, pose, out);
    for (int k = 0; k < 10; ++k) pose = ArcPose(pose, out.command, kTick / 10);
    for (const Vec2& q : kRectangleChecks) {
      const double d = g.View().ObstacleDistance(pose.transform(q));
      closest = std::min(closest, d);
      ASSERT_GT(d, -1e-9) << "tick " << tick;
    }
    vel = out.command;
    if (out.state == NavState::kReached || out.state == NavState::kFailed) break;
  }
  EXPECT_TRUE(backed_off);
  EXPECT_LT(closest, o.dwa.contact_margin_m) << "the way back passes inside the margin (the test's premise)";
  EXPECT_EQ(nav.state(), NavState::kReached);
}

TEST(Oscillation, DitheringInPlaceLocksTheTurningDirectionUntilTheRobotMovesOn) {
  OscillationOptions o;
  o.max_flips = 2;
  OscillationGuard guard(o);
  const Pose2 here{1.0, 1.0, 0.0};
  guard.Update(here, {0.0, 0.5});   // left
  guard.Update(here, {0.0, -0.5});  // right: flip 1
  EXPECT_EQ(guard.Lock(), 0);
  guard.Update(here, {0.0, 0.05});  // too slow to count
  guard.Update(here, {0.0, 0.5});   // left: flip 2
  EXPECT_EQ(guard.Lock(), 0);
  guard.Update(here, {0.0, -0.5});  // right: flip 3 > 2 -> locked to turning right
  EXPECT_EQ(guard.Lock(), -1);
  guard.Update({1.1, 1.0, 0.0}, {0.2, -0.3});
  EXPECT_EQ(guard.Lock(), -1);      // moved 0.1 m < reset distance
  guard.Update({1.0 + o.reset_distance_m, 1.0, 0.0}, {0.2, 0.3});
  EXPECT_EQ(guard.Lock(), 0);       // moved on: cleared
  EXPECT_EQ(guard.flips(), 1);      // the flip at the new anchor counts afresh
}

TEST(Oscillation, NavigatorHoldsOneSideInFrontOfASymmetricObstacle) {
  // A wall segment straight ahead, symmetric about the robot's line, the goal right behind it.
  PlanningGrid g = MakeEmptyGrid(10.0, 6.0, kRes, Vec2(0.0, 0.0));
  g.AddBox({4.0, 1.5}, {4.3, 4.5});
  g.UpdateDistance();
  NavigatorOptions o;
  Navigator nav(o, {6.0, 3.0, 0.0});
  const LoopRun run = Simulate(nav, g, {2.0, 3.0, 0.0}, 60.0);
  EXPECT_EQ(run.final_state, NavState::kReached);
  // Count turning-direction flips while the robot was slow (dithering) before passing the wall.
  int flips = 0, last = 0;
  for (size_t i = 0; i < run.outputs.size(); ++i) {
    const Velocity& u = run.outputs[i].command;
    if (run.poses[i].x > 4.0 || std::abs(u.omega_radps) < o.oscillation.min_omega_radps) continue;
    const int s = u.omega_radps > 0 ? 1 : -1;
    if (last != 0 && s != last && std::abs(u.v_mps) < 0.1) ++flips;
    last = s;
  }
  EXPECT_LE(flips, o.oscillation.max_flips + 1);
  EXPECT_GT(run.min_clearance_m, 0.05);
}

TEST(Goal, RotatesInPlaceToTheGoalHeading) {
  const PlanningGrid g = MakeEmptyGrid(6.0, 6.0, kRes, Vec2(0.0, 0.0));
  NavigatorOptions o;
  Navigator nav(o, {3.0, 3.0, kPi / 2});
  const LoopRun run = Simulate(nav, g, {3.05, 3.0, 0.0}, 20.0);  // already in position
  ASSERT_EQ(run.final_state, NavState::kReached);
  EXPECT_EQ(run.outputs.front().state, NavState::kRotatingToGoal);
  EXPECT_NEAR(WrapAngle(run.poses.back().theta - kPi / 2), 0.0, o.yaw_goal_tolerance_rad);
  EXPECT_NEAR(run.poses.back().x, 3.05, 1e-9);  // turned in place
}

TEST(Options, ValidateNamesTheRule) {
  NavigatorOptions o;
  o.lookahead_m = 0.0;
  try {
    Navigator nav(o, {0, 0, 0});
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("navigator.lookahead_m"), std::string::npos);
  }
}

}  // namespace
}  // namespace fusion::plan
