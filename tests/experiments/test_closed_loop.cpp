// The closed-loop simulator against the ground truth of its worlds: reaching a goal, avoiding
// what only the cameras see, and result.json telling exactly what happened.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "common/test_paths.hpp"
#include "fusion/core/error.hpp"
#include "fusion/costmap/layered_costmap.hpp"
#include "fusion/experiments/closed_loop.hpp"
#include "fusion/experiments/evaluation.hpp"
#include "fusion/experiments/scenario.hpp"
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

// Every depth frame and the trajectory, hashed (FNV-1a) in the order the observer sees them.
class DepthHash : public ClosedLoopObserver {
 public:
  void OnDepth(const std::string& sensor, TimeNs t_ns, const DepthImage& image) override {
    for (const char c : sensor) Add(static_cast<std::uint8_t>(c));
    Add(static_cast<std::uint64_t>(t_ns));
    for (const std::uint16_t v : image.data) Add(v);
    ++frames;
  }
  std::uint64_t hash = 0xcbf29ce484222325ULL;
  int frames = 0;

 private:
  void Add(std::uint64_t x) {
    hash ^= x;
    hash *= 0x100000001b3ULL;
  }
};

TEST(ClosedLoop, DepthRenderedAheadOnASecondThreadIsBitIdentical) {
  const World w = Corridor(4.0);
  ClosedLoopOptions o = Options(PlannerMode::kFused, 3.0);
  DepthHash ahead, inline_render;
  o.render_depth_ahead = true;
  const ClosedLoopResult a = RunClosedLoop(w, o, &ahead);
  o.render_depth_ahead = false;
  const ClosedLoopResult b = RunClosedLoop(w, o, &inline_render);
  EXPECT_GE(a.depth_frames, 89u);  // 30 Hz over 3 s
  EXPECT_EQ(ahead.frames, 2 * static_cast<int>(a.depth_frames));  // both cameras
  EXPECT_EQ(ahead.frames, inline_render.frames);
  EXPECT_EQ(ahead.hash, inline_render.hash);
  ASSERT_EQ(a.trajectory.size(), b.trajectory.size());
  for (size_t i = 0; i < a.trajectory.size(); ++i) {
    ASSERT_EQ(a.trajectory[i].pose.x, b.trajectory[i].pose.x) << i;
    ASSERT_EQ(a.trajectory[i].pose.y, b.trajectory[i].pose.y) << i;
    ASSERT_EQ(a.trajectory[i].pose.theta, b.trajectory[i].pose.theta) << i;
  }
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

TEST(ClosedLoop, BenchAcrossThePathIsAvoidedWithTheFusedPlanner) {
  // A bench (a chair 1.3 m wide): its legs stand 1.3 m apart across the path, so the LiDAR at
  // 0.3 m sees room between them; its seat (0.41..0.45 m) is below the robot's 1.0 m.
  World w = Corridor(6.5);
  ChairSpec bench;
  bench.pose = {3.8, 0.0, 0.0};
  bench.seat_width_m = 1.3;
  AddChair(w, bench, "bench");
  const ClosedLoopResult fused = RunClosedLoop(w, Options(PlannerMode::kFused, 40.0));
  EXPECT_TRUE(fused.outcome.success) << fused.outcome.planner_state;
  EXPECT_FALSE(fused.outcome.collided) << fused.outcome.collision_object;
  EXPECT_GT(fused.outcome.min_clearance_m, 0.0);
  // The camera layer holds the seat: occupied cells inside the seat's footprint.
  const costmap::LayeredCostmap& cm = *fused.costmap;
  int seat_cells = 0;
  for (double x = 3.6; x <= 4.0; x += 0.05)
    for (double y = -0.6; y <= 0.6; y += 0.05) {
      const Eigen::Vector2i c = cm.geometry().CellOf({x, y});
      if (cm.geometry().Contains(c.x(), c.y()) && cm.camera().cost.at(c.x(), c.y()) >= costmap::kCostObstacleThreshold)
        ++seat_cells;
    }
  EXPECT_GT(seat_cells, 20);
  // The LiDAR alone drives under the seat: the paper's point.
  const ClosedLoopResult lidar = RunClosedLoop(w, Options(PlannerMode::kLidar, 40.0));
  EXPECT_TRUE(lidar.outcome.collided);
  EXPECT_EQ(lidar.outcome.collision_object, "bench");
  EXPECT_EQ(lidar.outcome.collision_kind, "chair");
  EXPECT_FALSE(lidar.outcome.success);
  EXPECT_EQ(lidar.outcome.min_clearance_m, 0.0);
}

TEST(ClosedLoop, BlockedCorridorTimesOut) {
  World w = Corridor(8.0);
  Box block;
  block.center_xy = {4.0, 0.0};
  block.size_xy = {0.4, 2.0 * kCorridorHalfWidthM + 0.1};
  block.z_max_m = 1.5;
  AddBox(w, block, "block");
  constexpr double kTimeoutS = 12.0;
  const ClosedLoopResult r = RunClosedLoop(w, Options(PlannerMode::kLidar, kTimeoutS));
  EXPECT_TRUE(r.outcome.timed_out);
  EXPECT_FALSE(r.outcome.collided);
  EXPECT_FALSE(r.outcome.success);
  EXPECT_DOUBLE_EQ(r.outcome.time_s, kTimeoutS);
  // It stopped in front of the block (block face at x = 3.8, robot radius 0.25).
  EXPECT_LT(r.trajectory.back().pose.x, 3.8 - 0.25);
  EXPECT_GT(r.outcome.min_clearance_m, 0.0);
}

TEST(ClosedLoop, DrivingBlindIntoAWallCollidesWhenTheFootprintTouches) {
  World w = Corridor(11.0);
  w.goal = {11.0, 1.0, 0.0};  // off the line driven: the run can only end at the wall
  ClosedLoopOptions o = Options(PlannerMode::kLidar, 60.0);
  o.controller = Controller::kConstantCommand;
  o.constant_command = {0.3, 0.0};
  o.render_depth = false;
  const ClosedLoopResult r = RunClosedLoop(w, o);
  ASSERT_TRUE(r.outcome.collided);
  EXPECT_EQ(r.outcome.collision_object, "wall_east");
  EXPECT_FALSE(r.outcome.success);
  EXPECT_FALSE(r.outcome.timed_out);
  // The east wall's face is at x = 12.0: contact when the centre reaches 11.75 (within one step).
  constexpr double kStepTravelM = 0.3 * 0.01;
  EXPECT_NEAR(r.trajectory.back().pose.x, 12.0 - 0.25, kStepTravelM + 1e-9);
  // Ramp to 0.3 m/s at 0.5 m/s^2 (0.6 s, 0.09 m), then constant: (10.75 - 0.09) / 0.3 + 0.6 s.
  EXPECT_NEAR(r.outcome.time_s, (10.75 - 0.09) / 0.3 + 0.6, 0.02);
  EXPECT_NEAR(r.outcome.path_length_m, 10.75, kStepTravelM + 1e-9);
}

TEST(ClosedLoop, APersonWithSetOffWithinWaitsUntilTheRobotComesThatCloseThenWalks) {
  // A person stands 1.2 m off the robot's line; the robot drives past blind at 0.3 m/s.
  World w = Corridor(11.0);
  Person p;
  p.waypoints_xy = {{6.0, -1.2}, {6.0, 1.2}};
  p.speed_mps = 0.5;
  p.mode = WalkMode::kOnce;
  p.start_time_s = 2.0;  // and not before 2 s, whatever the robot does
  p.set_off_within_m = 3.0;
  AddPerson(w, p, "crossing");
  ClosedLoopOptions o = Options(PlannerMode::kLidar, 25.0);
  o.controller = Controller::kConstantCommand;
  o.constant_command = {0.3, 0.0};
  o.render_depth = false;
  const ClosedLoopResult r = RunClosedLoop(w, o);
  ASSERT_EQ(r.world.people.size(), 1u);
  // The instant the true trajectory first came within 3 m of the waiting person.
  double expected = -1.0;
  for (const io::PoseRecord& q : r.trajectory) {
    if ((q.pose.translation() - Vec2(6.0, -1.2)).norm() <= 3.0) {
      expected = NsToSeconds(q.t_ns);
      break;
    }
  }
  ASSERT_GT(expected, 2.0);
  EXPECT_DOUBLE_EQ(r.world.people[0].start_time_s, expected);
  // The world as run: standing at the first waypoint until then, walking at 0.5 m/s after.
  const World& ran = r.world;
  EXPECT_TRUE(ran.people[0].PositionAt(SecondsToNs(expected - 0.5)).isApprox(Vec2(6.0, -1.2)));
  EXPECT_NEAR(ran.people[0].PositionAt(SecondsToNs(expected + 1.0)).y(), -1.2 + 0.5, 1e-9);
  // The robot met them: the walker was 0.5 m/s into the line as it passed (it drove on and hit them
  // or passed behind; either way the set-off came from its approach, not from a clock).
  EXPECT_LT(r.outcome.min_person_clearance_m, 1.0);

  // A set_off_within that is negative or not finite is refused, naming the key.
  World bad = w;
  bad.people[0].set_off_within_m = -1.0;
  try {
    ValidateWorld(bad);
    ADD_FAILURE() << "a negative set_off_within was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kInvalidInput);
    EXPECT_NE(std::string(e.what()).find("set_off_within"), std::string::npos) << e.what();
  }
}

TEST(Scenario, APersonsSetOffDistanceIsDrawnPerSeedFromItsRange) {
  const std::string yaml =
      "scenario: s\nworld:\n  rig: paper_robot\n  start: [0, 0, 0]\n  goal: [5, 0, 0]\n"
      "random:\n  people:\n    - {waypoints: [[3, -1.5], [3, 1.5]], jitter: [0, 0], set_off_within: [2.5, "
      "4.5]}\n";
  std::set<double> drawn;
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    const Scenario sc = ParseScenario(yaml, "s.yaml", ".", seed);
    ASSERT_EQ(sc.world.people.size(), 1u);
    const double d = sc.world.people[0].set_off_within_m;
    EXPECT_GE(d, 2.5);
    EXPECT_LE(d, 4.5);
    drawn.insert(d);
  }
  EXPECT_EQ(drawn.size(), 5u);  // one draw per seed
  std::string bad = yaml;
  bad.replace(bad.find("[2.5, 4.5]"), 10, "[-2, -1]");
  try {
    ParseScenario(bad, "s.yaml", ".", 1);
    ADD_FAILURE() << "a negative set_off_within was accepted";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kInvalidInput);
    EXPECT_NE(std::string(e.what()).find("set_off_within"), std::string::npos) << e.what();
  }
}

TEST(ClosedLoop, TheJackalRectangleCollidesWhereItsFrontCornersTouchNotItsDisc) {
  // The same blind drive with the Jackal's 0.508 x 0.430 m outline: contact when the front edge
  // (0.254 m ahead of the centre) reaches the wall, not the circumscribed disc (0.333 m) and not
  // a disc of the half width.
  World w = Corridor(11.0);
  w.goal = {11.0, 1.0, 0.0};
  ClosedLoopOptions o = Options(PlannerMode::kLidar, 60.0);
  o.controller = Controller::kConstantCommand;
  o.constant_command = {0.3, 0.0};
  o.render_depth = false;
  o.robot_polygon_m = JackalFootprint();
  const ClosedLoopResult r = RunClosedLoop(w, o);
  ASSERT_TRUE(r.outcome.collided);
  EXPECT_EQ(r.outcome.collision_object, "wall_east");
  constexpr double kStepTravelM = 0.3 * 0.01;
  EXPECT_NEAR(r.trajectory.back().pose.x, 12.0 - 0.254, kStepTravelM + 1e-9);
  EXPECT_EQ(r.outcome.min_clearance_m, 0.0);
}

TEST(Evaluation, PolygonToPrimitiveDistancesAreExact) {
  const std::vector<Vec2> square = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  // Apart along x, diagonally (corner to corner), overlapping, one inside the other, crossing
  // without any vertex inside the other (a plus sign), touching.
  EXPECT_NEAR(PolygonDistance(square, {{3, 0}, {4, 0}, {4, 1}, {3, 1}}), 2.0, 1e-12);
  EXPECT_NEAR(PolygonDistance(square, {{2, 2}, {3, 2}, {3, 3}, {2, 3}}), std::sqrt(2.0), 1e-12);
  EXPECT_EQ(PolygonDistance(square, {{0.5, 0.5}, {2, 0.5}, {2, 2}, {0.5, 2}}), 0.0);
  EXPECT_EQ(PolygonDistance(square, {{0.2, 0.2}, {0.8, 0.2}, {0.8, 0.8}, {0.2, 0.8}}), 0.0);
  EXPECT_EQ(PolygonDistance({{0.2, 0.2}, {0.8, 0.2}, {0.8, 0.8}, {0.2, 0.8}}, square), 0.0);
  EXPECT_EQ(PolygonDistance(square, {{-1, 0.4}, {2, 0.4}, {2, 0.6}, {-1, 0.6}}), 0.0);
  EXPECT_EQ(PolygonDistance(square, {{1, 0}, {2, 0}, {2, 1}, {1, 1}}), 0.0);
  // A rotated box's corners and a polygon robot near a cylinder, a box and a prism.
  Box b;
  b.center_xy = {5, 0};
  b.size_xy = {2, 2};
  b.yaw_rad = kPi / 4;  // a diamond with its left corner at x = 5 - sqrt(2)
  EXPECT_NEAR(PolygonDistance(square, BoxCorners(b)), 5 - std::sqrt(2.0) - 1, 1e-12);
  World w;
  AddBox(w, b, "diamond");
  Cylinder c;
  c.center_xy = {0.5, -2};
  c.radius_m = 0.5;
  c.z_max_m = 1;
  AddCylinder(w, c, "post");
  const WorldClearance wc(w, 1.0);
  const WorldClearance::Query q = wc.NearestToPolygon(square, 0, 10.0);
  EXPECT_NEAR(q.distance_m, 1.5, 1e-12);  // the post: 2 - 0.5 below the square's bottom edge
  EXPECT_EQ(w.objects[q.object].name, "post");
  const WorldClearance::Query far = wc.NearestToPolygon(square, 0, 1.0);
  EXPECT_FALSE(std::isfinite(far.distance_m));
}

TEST(Evaluation, ClearanceToPrimitivesIsExact) {
  Box b;
  b.center_xy = {1.0, 2.0};
  b.size_xy = {2.0, 1.0};
  b.yaw_rad = kPi / 2;  // now 1 m along x, 2 m along y
  EXPECT_NEAR(DistanceToBox(b, {2.5, 2.0}), 1.0, 1e-12);
  EXPECT_NEAR(DistanceToBox(b, {1.0, 4.0}), 1.0, 1e-12);
  EXPECT_NEAR(DistanceToBox(b, {2.5, 4.0}), std::hypot(1.0, 1.0), 1e-12);
  EXPECT_EQ(DistanceToBox(b, {1.2, 2.5}), 0.0);
  Cylinder c;
  c.center_xy = {0, 0};
  c.radius_m = 0.5;
  EXPECT_NEAR(DistanceToCylinder(c, {2.0, 0.0}), 1.5, 1e-12);
  Prism p;
  p.polygon_xy = {{0, 0}, {2, 0}, {2, 2}, {1, 1}, {0, 2}};  // a notch at the top
  EXPECT_EQ(DistanceToPrism(p, {0.5, 0.5}), 0.0);
  EXPECT_NEAR(DistanceToPrism(p, {1.0, 1.8}), 0.8 / std::sqrt(2.0), 1e-12);  // in the notch: to its edges
  // Only what is below the robot's height counts.
  World w;
  Box shelf;
  shelf.center_xy = {0, 0};
  shelf.size_xy = {1, 1};
  shelf.z_min_m = 1.2;
  shelf.z_max_m = 1.5;
  AddBox(w, shelf, "shelf");
  Box seat = shelf;
  seat.center_xy = {3, 0};
  seat.z_min_m = 0.41;
  seat.z_max_m = 0.45;
  AddBox(w, seat, "seat");
  const WorldClearance wc(w, 1.0);
  const WorldClearance::Query q = wc.Nearest({0, 0}, 0, 10.0);
  EXPECT_NEAR(q.distance_m, 2.5, 1e-12);
  EXPECT_EQ(w.objects[q.object].name, "seat");
}

// A world of one person (radius 0.25 m) walking from `from` to `to` once, setting off at start_s.
World Walker(const Vec2& from, const Vec2& to, double speed_mps, double start_s) {
  World w;
  Person p;
  p.waypoints_xy = {from, to};
  p.speed_mps = speed_mps;
  p.start_time_s = start_s;
  p.mode = WalkMode::kOnce;
  p.radius_m = 0.25;
  AddPerson(w, p, "walker");
  return w;
}

// The judge's escape analysis against bounds worked out by hand: a standing robot facing +y, a
// person walking along y = 0 at it at 0.5 m/s, passing x = 0 at t = 14 s. No motion escapes after
// 12.5 s (from rest at 0.5 m/s^2 up to 0.5 m/s the robot needs 1.5 s to be the two radii, 0.5 m,
// off the person's line when they pass); driving straight on escapes from 12.086 s (the tangency,
// solved numerically off-line), so the analysis, stepping back by 0.1 s from 12.9 s, finds 12.0 s
// or later.
TEST(Evaluation, LatestEscapeOfAStandingRobotMatchesTheClosedFormAndAPersonSettingOffAtItIsUnavoidable) {
  const World w = Walker({-6.0, 0.0}, {6.0, 0.0}, 0.5, 2.0);
  const WorldClearance wc(w, 1.0);
  const double t_pass = 2.0 + 6.0 / 0.5;                                      // the person's centre at x = 0
  const TimeNs t_contact = SecondsToNs(t_pass - std::sqrt(0.5 * 0.5) / 0.5);  // 0.5 m away along the line
  std::vector<RobotState> standing;
  for (TimeNs t = 0; t <= t_contact; t += SecondsToNs(0.01))
    standing.push_back({t, Pose2{0.0, 0.0, kPi / 2}, 0.0, 0.0});
  const EscapeLimits lim;
  const double deadline = LatestEscapeS(wc, 0.25, standing, t_contact, lim);
  EXPECT_LE(deadline, t_pass - 1.5) << deadline;
  EXPECT_GE(deadline, 12.0 - 1e-9);
  // The same person standing 0.6 m off the robot's front and setting off at it at 1.1 m/s: no held
  // command escapes once they walk (0.1 m to cover in 0.09 s); the latest escape lies before.
  const World w2 = Walker({0.0, 0.6}, {0.0, -6.0}, 1.1, 3.0);
  const WorldClearance wc2(w2, 1.0);
  const TimeNs t_hit = SecondsToNs(3.0 + 0.1 / 1.1);
  std::vector<RobotState> before;
  for (TimeNs t = 0; t <= t_hit; t += SecondsToNs(0.01))
    before.push_back({t, Pose2{0.0, 0.0, kPi / 2}, 0.0, 0.0});
  const double d2 = LatestEscapeS(wc2, 0.25, before, t_hit, lim);
  EXPECT_LT(d2, 3.0) << d2;
  EXPECT_GE(d2, 0.0);  // standing there, the robot could still have left before they set off
}

}  // namespace
}  // namespace fusion::sim
