// The robot pipeline with people (issue 15): a person crossing in front of a standing robot,
// rendered by the simulator (the test's truth), seen only through the rendered Hokuyo scans.
// The pipeline must track the person (a confirmed moving track on the person, with the person's
// velocity), keep the person out of the sensor layers (no trail: the cells the person stands on
// and has left are not obstacles), leave the walls alone, and hand the person to the navigator.
// The same pipeline with track_people off is the reference: there the person is in the LiDAR layer.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "fusion/costmap/layered_costmap.hpp"
#include "fusion/pipeline/robot_pipeline.hpp"
#include "fusion/sim/sensors.hpp"
#include "fusion/sim/world.hpp"

namespace fusion::pipeline {
namespace {

constexpr TimeNs kScanPeriodNs = 25'000'000;  // 40 Hz
constexpr double kTrackPositionTolM = 0.25;   // a confirmed track on the person's axis
constexpr double kTrackVelocityTolMps = 0.3;  // its velocity
constexpr double kProbeRadiusM = 0.15;        // cells around the person's axis that are probed
constexpr double kLaserHeightM = 0.3;

sim::ScanOptions Hokuyo() {
  sim::ScanOptions o;
  o.angle_min_rad = -DegToRad(120.0);
  o.angle_increment_rad = DegToRad(0.25);
  o.num_beams = 961;
  o.range_max_m = 10.0;
  return o;
}

// A 4 m wide corridor; a person crosses it 3 m in front of the robot at 0.8 m/s.
sim::World CrossingWorld() {
  sim::World w;
  sim::AddWall(w, {-2, -2.05}, {12, -2.05}, 0.1, 2.5, "wall_south");
  sim::AddWall(w, {-2, 2.05}, {12, 2.05}, 0.1, 2.5, "wall_north");
  sim::Person p;
  p.waypoints_xy = {Vec2(3.0, -1.5), Vec2(3.0, 1.5)};
  p.speed_mps = 0.8;
  p.start_time_s = 0.5;
  p.mode = sim::WalkMode::kOnce;
  p.radius_m = 0.22;
  sim::AddPerson(w, p, "person");
  return w;
}

// The largest LiDAR-layer cost within r of p.
int MaxLidarCost(const costmap::LayeredCostmap& m, const Vec2& p, double r) {
  int best = 0;
  const costmap::GridGeometry& g = m.geometry();
  for (double dx = -r; dx <= r; dx += g.resolution_m)
    for (double dy = -r; dy <= r; dy += g.resolution_m) {
      const Eigen::Vector2i c = g.CellOf(p + Vec2(dx, dy));
      if (g.Contains(c.x(), c.y())) best = std::max<int>(best, m.lidar().cost.at(c.x(), c.y()));
    }
  return best;
}

TEST(RobotPipelinePeople, TracksACrossingPersonKeepsNoTrailAndPlansAroundThePrediction) {
  const sim::World world = CrossingWorld();
  PipelineOptions with_options, without_options;
  without_options.track_people = false;
  RobotPipeline with(with_options), without(without_options);
  const Pose2 robot{0.0, 0.0, 0.0};
  for (RobotPipeline* p : {&with, &without}) p->SetGoal({8.0, 0.0, 0.0});
  Isometry3 T_base_laser = Isometry3::Identity();
  T_base_laser.translation().z() = kLaserHeightM;
  std::mt19937_64 rng(7);
  const sim::ScanOptions laser = Hokuyo();

  bool checked_mid_crossing = false;
  for (TimeNs t = 0; t <= SecondsToNs(5.5); t += kScanPeriodNs) {
    const io::ScanRecord scan = sim::RenderScan(world, t, robot.to3d() * T_base_laser, laser, rng);
    const ScanTick tick = with.OnScan(scan, T_base_laser, robot, plan::Velocity{}, true);
    without.OnScan(scan, T_base_laser, robot, plan::Velocity{}, false);
    const Vec2 truth = world.people[0].PositionAt(t);
    const Vec2 truth_v = world.people[0].VelocityAt(t);
    if (NsToSeconds(t) < 2.0 || NsToSeconds(t) > 4.0)
      continue;  // confirmed and moving; still in the corridor
    // The person is tracked, as one confirmed moving track, with its velocity.
    int on_person = 0;
    for (const track::Track& tr : with.moving_tracks()) {
      if ((tr.position_m - truth).norm() > kTrackPositionTolM) continue;
      ++on_person;
      EXPECT_LT((tr.velocity_mps - truth_v).norm(), kTrackVelocityTolMps) << "t = " << NsToSeconds(t);
    }
    EXPECT_EQ(on_person, 1) << "t = " << NsToSeconds(t);
    // The navigator got it as a moving obstacle.
    ASSERT_TRUE(tick.planned);
    ASSERT_TRUE(tick.plan.dwa_ran) << plan::ToString(tick.plan.state) << " " << tick.plan.event;
    EXPECT_GE(tick.plan.dwa.moving_obstacles_used, 1) << "t = " << NsToSeconds(t);
    // Not in the LiDAR layer where it stands, nor where it stood a second ago; the reference
    // pipeline (no tracking) has it there.
    EXPECT_LT(MaxLidarCost(*with.costmap(), truth, kProbeRadiusM), costmap::kCostObstacleThreshold)
        << "t = " << NsToSeconds(t);
    const Vec2 before = world.people[0].PositionAt(t - SecondsToNs(1.0));
    EXPECT_LT(MaxLidarCost(*with.costmap(), before, kProbeRadiusM), costmap::kCostObstacleThreshold);
    if (!checked_mid_crossing && std::abs(truth.y()) < 0.3) {
      EXPECT_GE(MaxLidarCost(*without.costmap(), truth, kProbeRadiusM), costmap::kCostObstacleThreshold);
      checked_mid_crossing = true;
    }
  }
  EXPECT_TRUE(checked_mid_crossing);
  // The walls stay: nothing static was cleared (the wall in front of the person's path).
  for (const double x : {2.0, 3.0, 4.0})
    for (const double y : {-2.0, 2.0})
      EXPECT_GE(MaxLidarCost(*with.costmap(), {x, y}, 0.1), costmap::kCostObstacleThreshold)
          << x << ", " << y;
}

// A person walking straight at a standing robot: every cell behind the person lies in the
// person's own shadow, where no beam clears it, so what the scans marked before the track became
// moving (about a second of walking) stays unless the track's trail is cleared. The reference
// pipeline without tracking keeps it.
TEST(RobotPipelinePeople, APersonWalkingAtTheRobotLeavesNoTrailInTheirShadow) {
  sim::World world;
  sim::AddWall(world, {-2, -2.05}, {12, -2.05}, 0.1, 2.5, "wall_south");
  sim::AddWall(world, {-2, 2.05}, {12, 2.05}, 0.1, 2.5, "wall_north");
  sim::Person walker;
  walker.waypoints_xy = {Vec2(8.0, 0.0), Vec2(1.5, 0.0)};
  walker.speed_mps = 1.0;
  walker.start_time_s = 0.0;
  walker.mode = sim::WalkMode::kOnce;
  walker.radius_m = 0.22;
  sim::AddPerson(world, walker, "person");
  PipelineOptions with_options, without_options;
  without_options.track_people = false;
  RobotPipeline with(with_options), without(without_options);
  const Pose2 robot{0.0, 0.0, 0.0};
  Isometry3 T_base_laser = Isometry3::Identity();
  T_base_laser.translation().z() = kLaserHeightM;
  std::mt19937_64 rng(11);
  const sim::ScanOptions laser = Hokuyo();
  const Vec2 first_seen = world.people[0].PositionAt(SecondsToNs(0.2));
  int probes = 0;
  for (TimeNs t = 0; t <= SecondsToNs(4.0); t += kScanPeriodNs) {
    const io::ScanRecord scan = sim::RenderScan(world, t, robot.to3d() * T_base_laser, laser, rng);
    with.OnScan(scan, T_base_laser, robot, plan::Velocity{}, false);
    without.OnScan(scan, T_base_laser, robot, plan::Velocity{}, false);
    if (NsToSeconds(t) < 2.5) continue;  // the track is moving by now
    ASSERT_FALSE(with.moving_tracks().empty()) << "t = " << NsToSeconds(t);
    // Where the person was first seen, and every half metre up to a metre behind them now.
    const Vec2 now = world.people[0].PositionAt(t);
    for (double x = first_seen.x(); x > now.x() + 1.0; x -= 0.5) {
      EXPECT_LT(MaxLidarCost(*with.costmap(), {x, 0.0}, kProbeRadiusM), costmap::kCostObstacleThreshold)
          << "x = " << x << ", t = " << NsToSeconds(t);
      ++probes;
    }
  }
  EXPECT_GT(probes, 0);
  // Without tracking the first sighting is still an obstacle: the trail is real, and in shadow.
  EXPECT_GE(MaxLidarCost(*without.costmap(), first_seen, kProbeRadiusM), costmap::kCostObstacleThreshold);
  for (const double x : {2.0, 4.0, 6.0})
    for (const double y : {-2.0, 2.0})
      EXPECT_GE(MaxLidarCost(*with.costmap(), {x, y}, 0.1), costmap::kCostObstacleThreshold)
          << x << ", " << y;
}

}  // namespace
}  // namespace fusion::pipeline
