// The costmap of simulated logs (sim module: exact ray casting, the paper's rig, D435 depth noise,
// Hokuyo scans), replayed through the robot pipeline (pipeline::LogReplay) exactly as fusion-project --costmap does.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "common/test_paths.hpp"
#include "fusion/core/error.hpp"
#include "fusion/pipeline/log_replay.hpp"
#include "fusion/io/log.hpp"
#include "fusion/sim/log_writer.hpp"
#include "fusion/sim/sensors.hpp"
#include "fusion/sim/world.hpp"

namespace fusion::costmap {
using pipeline::LogReplay;
namespace {

namespace fs = std::filesystem;

constexpr double kCellTolM = 0.08;        // a cell and a half: pose interpolation + depth noise
constexpr double kMaxClearTimeS = 1.0;    // gone from every layer within 1 s of leaving the view

sim::SimLogOptions LogOptions(double depth_hz, double scan_hz, bool map) {
  sim::SimLogOptions o;
  o.depth_rate_hz = depth_hz;
  o.scan_rate_hz = scan_hz;
  o.pose_rate_hz = 20.0;
  o.odometry_rate_hz = 20.0;
  o.pose = sim::PoseNoiseOptions::Exact();  // the layers' geometry is checked to a cell
  o.write_map = map;
  o.seed = 11;
  return o;
}

std::vector<io::PoseRecord> Standing(const Pose2& p, double duration_s) {
  return {{0, p}, {SecondsToNs(duration_s), p}};
}

sim::World Room() {
  sim::World w;
  w.rig = sim::PaperRobotRig();
  sim::AddWall(w, {4.0, -3.0}, {4.0, 3.0}, 0.1, 2.0, "front");
  sim::AddWall(w, {-1.0, 3.0}, {4.0, 3.0}, 0.1, 2.0, "left");
  sim::AddWall(w, {-1.0, -3.0}, {4.0, -3.0}, 0.1, 2.0, "right");
  return w;
}

struct Layers {
  std::uint8_t lidar, camera;
  CellState fused;
  bool lidar_seen, camera_seen;
};
Layers At(const LayeredCostmap& m, const Vec2& p) {
  const auto c = m.geometry().CellOf(p);
  EXPECT_TRUE(m.geometry().Contains(c.x(), c.y()));
  return {m.lidar().cost.at(c.x(), c.y()), m.camera().cost.at(c.x(), c.y()), m.fused().at(c.x(), c.y()),
          m.lidar().observed.at(c.x(), c.y()) != 0, m.camera().observed.at(c.x(), c.y()) != 0};
}

/// The highest cost of a layer within radius_m of p.
std::uint8_t MaxCost(const Grid<std::uint8_t>& layer, const Vec2& p, double radius_m) {
  const GridGeometry& g = layer.geometry;
  std::uint8_t best = 0;
  const auto lo = g.CellOf(p - Vec2::Constant(radius_m)), hi = g.CellOf(p + Vec2::Constant(radius_m));
  for (int r = std::max(0, lo.y()); r <= std::min(g.height - 1, hi.y()); ++r)
    for (int c = std::max(0, lo.x()); c <= std::min(g.width - 1, hi.x()); ++c)
      if ((g.CellCenter(c, r) - p).norm() <= radius_m) best = std::max(best, layer.at(c, r));
  return best;
}

TEST(SimScenes, UnderAChairSeatLidarIsFreeCameraAndFusedAreOccupied) {
  sim::World w = Room();
  sim::ChairSpec chair;
  chair.pose = Pose2{1.3, 0.45, 0.0};  // in the left camera's view, 1.3 m ahead
  sim::AddChair(w, chair);
  sim::Box box;
  box.center_xy = {1.6, -0.6};
  box.size_xy = {0.4, 0.4};
  box.z_max_m = 0.6;  // taller than the LiDAR plane (0.3 m)
  sim::AddBox(w, box, "box");
  const fs::path log_dir = fusion::test::ScratchDir() / "log";
  sim::WriteSimulatedLog(log_dir, w, Standing(Pose2{}, 1.0), LogOptions(10.0, 20.0, false));

  pipeline::LogReplay replay(io::LogDir::Open(log_dir), pipeline::PipelineOptions{});
  replay.AdvanceToEnd();
  EXPECT_GE(replay.stats().scans, 20u);
  EXPECT_GE(replay.stats().depth_frames, 20u);
  const LayeredCostmap& m = replay.costmap();
  EXPECT_FALSE(m.has_static_map());

  // Under the seat, between the legs: the LiDAR sees through (observed, free), the cameras see
  // the seat (occupied), and so is the fused map.
  const double inner = chair.seat_depth_m / 2 - chair.leg_width_m - kCellTolM;
  int under = 0;
  for (double dx = -inner; dx <= inner; dx += 0.05)
    for (double dy = -inner; dy <= inner; dy += 0.05) {
      const Vec2 p = chair.pose.translation() + Vec2(dx, dy);
      const Layers l = At(m, p);
      EXPECT_LT(l.lidar, kCostObstacleThreshold) << p.transpose();
      ++under;
    }
  EXPECT_GT(under, 10);
  // The LiDAR marks only the legs: every LiDAR obstacle within the chair's footprint is at a leg.
  const GridGeometry& g = m.geometry();
  int leg_cells = 0;
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c) {
      if (m.lidar().cost.at(c, r) < kCostObstacleThreshold) continue;
      const Vec2 d = g.CellCenter(c, r) - chair.pose.translation();
      if (d.cwiseAbs().maxCoeff() > chair.seat_depth_m / 2 + kCellTolM) continue;
      const double leg = chair.seat_depth_m / 2 - chair.leg_width_m / 2;
      const double to_leg = (d.cwiseAbs() - Vec2(leg, leg)).norm();
      EXPECT_LT(to_leg, chair.leg_width_m / 2 + kCellTolM) << "LiDAR obstacle off the legs at " << g.CellCenter(c, r).transpose();
      ++leg_cells;
    }
  EXPECT_GE(leg_cells, 2);  // the front legs at least (the rear ones hide behind them)
  // The seat's front edge as the cameras see it.
  const Vec2 seat_front = chair.pose.translation() + Vec2(-chair.seat_depth_m / 2 + 0.03, 0.0);
  EXPECT_GE(MaxCost(m.camera().cost, seat_front, kCellTolM), kCostObstacleThreshold);
  EXPECT_EQ(At(m, seat_front).fused, CellState::kOccupied);
  // Just in front of the chair: free in every layer.
  const Layers before = At(m, chair.pose.translation() - Vec2(0.45, 0.0));
  EXPECT_EQ(before.fused, CellState::kFree);

  // The box, taller than the LiDAR plane: occupied in all layers at its front face.
  const Vec2 box_front(box.center_xy.x() - box.size_xy.x() / 2 + 0.02, box.center_xy.y());
  EXPECT_GE(MaxCost(m.lidar().cost, box_front, kCellTolM), kCostObstacleThreshold);
  EXPECT_GE(MaxCost(m.camera().cost, box_front, kCellTolM), kCostObstacleThreshold);
  EXPECT_EQ(At(m, box_front).fused, CellState::kOccupied);
}

// The camera layer at the D435's full 848 x 480: a frame marks a cell only with as many band
// points as a cloud_stride_px-th pixel's share (16 with the default stride of 4), so the depth
// noise's near outliers (sigma 5.7 cm at 4 m) do not mark the cells in front of a wall (with any
// point marking, they marked most of the strip 0.15-0.3 m in front of a corridor's wall and
// closed paper_corridor_15m's gaps).
double MarkedFractionInFront(const LayeredCostmap& m, double face_x, double from_m, double to_m) {
  const GridGeometry& g = m.geometry();
  int marked = 0, cells = 0;
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c) {
      const Vec2 p = g.CellCenter(c, r);
      if (std::abs(p.y()) > 2.0 || p.x() > face_x - from_m || p.x() < face_x - to_m) continue;
      ++cells;
      if (m.camera().cost.at(c, r) >= kCostObstacleThreshold) ++marked;
    }
  EXPECT_GT(cells, 100);
  return static_cast<double>(marked) / std::max(cells, 1);
}

TEST(SimScenes, AtFullResolutionTheCameraMarksOfANoisyWallStayAtItsFace) {
  const sim::World w = Room();  // the front wall's face at x = 3.95 m, 4 m ahead
  ASSERT_EQ(w.rig.sensors.at("cam_left").camera->width, 848);
  const fs::path log_dir = fusion::test::ScratchDir() / "log";
  sim::WriteSimulatedLog(log_dir, w, Standing(Pose2{}, 2.0), LogOptions(10.0, 20.0, false));
  const double face_x = 3.95;
  pipeline::LogReplay replay(io::LogDir::Open(log_dir), pipeline::PipelineOptions{});
  replay.AdvanceToEnd();
  EXPECT_GE(replay.stats().depth_frames, 40u);
  const LayeredCostmap& m = replay.costmap();
  // The face is marked where both cameras see it...
  EXPECT_GE(MaxCost(m.camera().cost, {face_x, 0.0}, kCellTolM), kCostObstacleThreshold);
  EXPECT_GE(MaxCost(m.camera().cost, {face_x, 1.0}, kCellTolM), kCostObstacleThreshold);
  // ... and the strip 0.15-0.3 m in front of it (2.6-5 sigma) is not (measured: none of its cells).
  const double in_front = MarkedFractionInFront(m, face_x, 0.15, 0.3);
  EXPECT_LE(in_front, 0.01) << in_front;
  // Any point marking (stride 1: a cell by a single point, measured: 27 % of the strip marked)
  // the test tells apart.
  pipeline::PipelineOptions dense;
  dense.cloud_stride_px = 1;
  pipeline::LogReplay every(io::LogDir::Open(log_dir), dense);
  every.AdvanceToEnd();
  const double dense_in_front = MarkedFractionInFront(every.costmap(), face_x, 0.15, 0.3);
  EXPECT_GT(dense_in_front, 5.0 * std::max(in_front, 0.01)) << dense_in_front;
}

TEST(SimScenes, PersonWhoCrossesAndLeavesIsGoneFromEveryLayerWithinOneSecond) {
  sim::World w = Room();
  sim::Person person;
  person.waypoints_xy = {{1.8, -2.0}, {1.8, 4.5}};  // crosses in front of the robot, leaves behind the left wall
  person.speed_mps = 1.6;
  person.mode = sim::WalkMode::kOnce;
  person.start_time_s = 0.5;
  sim::AddPerson(w, person, "walker");
  const double duration_s = 5.0;
  const fs::path log_dir = fusion::test::ScratchDir() / "log";
  sim::WriteSimulatedLog(log_dir, w, Standing(Pose2{}, duration_s), LogOptions(10.0, 20.0, false));

  // The layers' own marking and ray-traced clearing: the pipeline's people tracking (which
  // would take the walker out of the layers while it moves: tests/pipeline/test_pipeline_people)
  // is off here.
  pipeline::PipelineOptions no_tracking;
  no_tracking.track_people = false;
  pipeline::LogReplay replay(io::LogDir::Open(log_dir), no_tracking);
  // While crossing (at x = 1.8 - r, y = 0 at t = 0.5 + 2 / 1.6 s): seen in every layer.
  const double t_centre = 0.5 + 2.0 / person.speed_mps;
  replay.AdvanceTo(SecondsToNs(t_centre));
  const Vec2 front(1.8 - person.radius_m, 0.0);
  EXPECT_GE(MaxCost(replay.costmap().lidar().cost, front, 0.15), kCostObstacleThreshold);
  EXPECT_GE(MaxCost(replay.costmap().camera().cost, front, 0.15), kCostObstacleThreshold);
  // Out of view once it is behind the left wall (y > 3 + r).
  const double t_left = 0.5 + (3.0 + 0.05 + person.radius_m + 2.0) / person.speed_mps;
  ASSERT_LT(t_left + kMaxClearTimeS, duration_s);
  replay.AdvanceTo(SecondsToNs(t_left + kMaxClearTimeS));
  // Nothing is occupied along its path inside the room any more, in any layer.
  const LayeredCostmap& m = replay.costmap();
  for (double y = -1.7; y <= 2.5; y += 0.05) {  // clear of the side walls (inner faces at |y| = 2.95)
    const Vec2 p(1.8, y);
    EXPECT_LT(MaxCost(m.lidar().cost, p, person.radius_m + 0.05), kCostObstacleThreshold) << "lidar at y " << y;
    EXPECT_LT(MaxCost(m.camera().cost, p, person.radius_m + 0.05), kCostObstacleThreshold) << "camera at y " << y;
  }
}

// Regression (session 2): the camera layer marked up to 6 m but cleared only up to 4 m, so a
// person walking away between 4 and 6 m left a trail that blocked the paper's corridor.
TEST(SimScenes, PersonWalkingAwayBetweenFourAndSixMetresLeavesNoTrail) {
  sim::World w;
  w.rig = sim::PaperRobotRig();
  sim::AddWall(w, {11.0, -2.5}, {11.0, 2.5}, 0.1, 2.0, "front");
  sim::AddWall(w, {-1.0, 2.5}, {11.0, 2.5}, 0.1, 2.0, "left");
  sim::AddWall(w, {-1.0, -2.5}, {11.0, -2.5}, 0.1, 2.0, "right");
  sim::Person person;
  person.waypoints_xy = {{4.3, 0.3}, {10.0, 0.3}};  // straight away from the robot, in both cameras' view
  person.speed_mps = 1.0;
  person.mode = sim::WalkMode::kOnce;
  person.start_time_s = 0.5;
  sim::AddPerson(w, person, "walker");
  const fs::path log_dir = fusion::test::ScratchDir() / "log";
  sim::WriteSimulatedLog(log_dir, w, Standing(Pose2{}, 4.5), LogOptions(10.0, 20.0, false));
  pipeline::PipelineOptions no_tracking;  // the camera layer's own clearing (see above)
  no_tracking.track_people = false;
  pipeline::LogReplay replay(io::LogDir::Open(log_dir), no_tracking);
  const CameraLayerOptions& o = replay.costmap().options().camera;
  const double cam_x = sim::PaperRigOptions{}.camera_x_m;

  // Half way (centre at 5.2 m, its front 4.8 m from the cameras): marked by the cameras.
  const double x_half = 5.2;
  replay.AdvanceTo(SecondsToNs(person.start_time_s + (x_half - 4.3) / person.speed_mps));
  EXPECT_GE(MaxCost(replay.costmap().camera().cost, {x_half - person.radius_m, 0.3}, 0.15), kCostObstacleThreshold);
  // Its front leaves the cameras' marking range (from either camera, 0.1 m off the axis).
  const double x_leave = cam_x + o.max_mark_range_m + person.radius_m + 0.05;
  const double t_leave = person.start_time_s + (x_leave - 4.3) / person.speed_mps;
  ASSERT_LT(t_leave + kMaxClearTimeS, 4.5);
  replay.AdvanceTo(SecondsToNs(t_leave + kMaxClearTimeS));
  const LayeredCostmap& m = replay.costmap();
  const GridGeometry& g = m.geometry();
  // Everything it covered between 4 and 6 m is free again in the camera layer and the fused map.
  int cells = 0;
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c) {
      const Vec2 p = g.CellCenter(c, r);
      if (p.x() < 4.0 || p.x() > cam_x + o.max_mark_range_m || std::abs(p.y() - 0.3) > person.radius_m + 0.05) continue;
      EXPECT_LT(m.camera().cost.at(c, r), kCostObstacleThreshold) << "camera at " << p.transpose();
      EXPECT_NE(m.fused().at(c, r), CellState::kOccupied) << "fused at " << p.transpose();
      EXPECT_TRUE(m.camera().observed.at(c, r)) << "camera at " << p.transpose();
      ++cells;
    }
  EXPECT_GT(cells, 300);
}

TEST(SimScenes, NothingIsClearedOutsideTheCameraFrustum) {
  sim::World w = Room();
  // A person stands 1.5 m ahead-left, seen by the left camera, then walks away behind the left
  // wall while the robot turns right by 90 degrees: that place is now outside both cameras'
  // fields of view (but still inside the LiDAR's 240 degrees).
  sim::Person person;
  person.waypoints_xy = {{1.5, 0.55}, {1.5, 5.0}};
  person.speed_mps = 2.0;
  person.mode = sim::WalkMode::kOnce;
  person.start_time_s = 2.2;
  sim::AddPerson(w, person, "stander");
  const std::vector<io::PoseRecord> traj{{0, Pose2{}}, {SecondsToNs(1.0), Pose2{}},
                                         {SecondsToNs(2.0), Pose2{0, 0, -DegToRad(90.0)}},
                                         {SecondsToNs(4.5), Pose2{0, 0, -DegToRad(90.0)}}};
  const fs::path log_dir = fusion::test::ScratchDir() / "log";
  sim::WriteSimulatedLog(log_dir, w, traj, LogOptions(10.0, 20.0, false));
  pipeline::LogReplay replay(io::LogDir::Open(log_dir), pipeline::PipelineOptions{});
  replay.AdvanceTo(SecondsToNs(1.0));
  const Vec2 front = Vec2(1.5, 0.55) - Vec2(1.5, 0.55).normalized() * person.radius_m;
  ASSERT_GE(MaxCost(replay.costmap().camera().cost, front, 0.1), kCostObstacleThreshold);
  replay.AdvanceToEnd();
  const LayeredCostmap& m = replay.costmap();
  // The camera layer keeps it (never seen free), the LiDAR has cleared it, the fused map keeps it.
  EXPECT_GE(MaxCost(m.camera().cost, front, 0.1), kCostObstacleThreshold);
  EXPECT_LT(MaxCost(m.lidar().cost, front, 0.1), kCostObstacleThreshold);
  const auto c = m.geometry().CellOf(front);
  bool fused_occupied = false;
  for (int dr = -2; dr <= 2; ++dr)
    for (int dc = -2; dc <= 2; ++dc) fused_occupied |= m.fused().at(c.x() + dc, c.y() + dr) == CellState::kOccupied;
  EXPECT_TRUE(fused_occupied);
}

TEST(SimScenes, TheLogsMapIsTheStaticLayerInThePoseFrame) {
  sim::World w = Room();
  const fs::path log_dir = fusion::test::ScratchDir() / "log";
  sim::WriteSimulatedLog(log_dir, w, Standing(Pose2{0.5, 0.2, 0.3}, 0.5), LogOptions(4.0, 10.0, true));
  const io::LogDir log = io::LogDir::Open(log_dir);
  const io::OccupancyGrid map = io::ReadMap(*log.MapYaml());
  pipeline::LogReplay replay(log, pipeline::PipelineOptions{});
  replay.AdvanceToEnd();
  const LayeredCostmap& m = replay.costmap();
  ASSERT_TRUE(m.has_static_map());
  EXPECT_EQ(m.geometry().width, map.width);
  EXPECT_NEAR(m.geometry().origin_m.x(), map.origin.x, 1e-9);
  // The front wall is a static obstacle and the LiDAR sees it at the same place.
  const Vec2 wall(3.96, 0.0);
  EXPECT_EQ(m.FusedAt(wall), CellState::kOccupied);
  EXPECT_GE(MaxCost(m.static_cost(), wall, kCellTolM), kCostOccupied);
  EXPECT_GE(MaxCost(m.lidar().cost, wall, kCellTolM), kCostObstacleThreshold);
  EXPECT_EQ(replay.pose_stream(), "pose");
  EXPECT_TRUE(replay.map_poses());

  // Without the pose stream: odometry poses (odom frame), so the map's frame no longer applies and
  // the costmap is a rolling window of the sensors alone.
  fs::remove_all(log_dir / "pose");
  pipeline::LogReplay odom(io::LogDir::Open(log_dir), pipeline::PipelineOptions{});
  odom.AdvanceToEnd();
  EXPECT_EQ(odom.pose_stream(), "odom");
  EXPECT_FALSE(odom.map_poses());
  EXPECT_FALSE(odom.costmap().has_static_map());
  EXPECT_EQ(odom.costmap().geometry().width, 400);
  EXPECT_GT(odom.stats().scans, 0u);
  // Without poses at all: the costmap cannot be computed (exit code 3).
  fs::remove_all(log_dir / "odom");
  try {
    pipeline::LogReplay none(io::LogDir::Open(log_dir), pipeline::PipelineOptions{});
    FAIL() << "no error without poses";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kUnsolvable);
  }
}

// Issue 20: a stream that starts 1000 s before the others (another clock) was accepted, every one
// of its messages skipped, and a later check blamed another stream. It is bad input named by its
// own file; so is the pose stream when it is the one off.
TEST(SimScenes, AStreamOnAnotherClockIsBadInputNamedByItsFile) {
  sim::World w = Room();
  const fs::path log_dir = fusion::test::ScratchDir() / "log";
  sim::WriteSimulatedLog(log_dir, w, Standing(Pose2{0.5, 0.2, 0.3}, 0.5), LogOptions(4.0, 2.0, true));
  const auto shift = [&](const std::string& stream, TimeNs by_ns) {
    if (stream == "pose") {
      auto poses = io::ReadPoseStream(log_dir / stream);
      for (auto& r : poses) r.t_ns += by_ns;
      io::WritePoseStream(log_dir / stream, poses);
    } else {
      auto scans = io::ReadScanStream(log_dir / stream);
      for (auto& r : scans) r.t_ns += by_ns;
      io::WriteScanStream(log_dir / stream, scans);
    }
  };
  for (const std::string stream : {"laser", "pose"}) {
    SCOPED_TRACE(stream);
    shift(stream, -1000 * kNsPerSecond);
    try {
      pipeline::LogReplay replay(io::LogDir::Open(log_dir), pipeline::PipelineOptions{});
      ADD_FAILURE() << "a stream 1000 s before the others was accepted";
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ExitCode::kInvalidInput) << e.what();
      const std::string what = e.what();
      EXPECT_EQ(what.rfind((log_dir / stream / "data.csv").string() + ": its records (", 0), 0u) << what;
      EXPECT_NE(what.find("share no time with the other streams"), std::string::npos) << what;
    }
    shift(stream, 1000 * kNsPerSecond);
  }
  pipeline::LogReplay replay(io::LogDir::Open(log_dir),
                             pipeline::PipelineOptions{});  // all on one clock again
}

}  // namespace
}  // namespace fusion::costmap

namespace fusion::costmap {
using pipeline::LogReplay;
namespace {

// fusion-project --costmap end to end on a rendered log.
TEST(CostmapTool, WritesTheFourLayersAsMapServerMapsAndFigures) {
  sim::World w = Room();
  sim::ChairSpec chair;
  chair.pose = Pose2{1.3, 0.45, 0.0};
  sim::AddChair(w, chair);
  const fs::path dir = fusion::test::ScratchDir();
  const fs::path log_dir = dir / "log", out = dir / "out";
  sim::WriteSimulatedLog(log_dir, w, Standing(Pose2{0.3, -0.2, 0.1}, 1.0), LogOptions(5.0, 10.0, true));
  const std::string tool = fusion::test::ToolPath("fusion-project").string();
  std::string output;
  ASSERT_EQ(fusion::test::RunCommand(tool + " --log " + log_dir.string() + " --out " + out.string() +
                                         " --costmap --resolution 0.05 --costmap-every 0.5 --quiet",
                                     &output),
            0)
      << output;
  const io::OccupancyGrid log_map = io::ReadMap(log_dir / "map" / "map.yaml");
  for (const fs::path& snap : {out / "costmap" / "final", out / "costmap" / "frames" / "500000000"}) {
    io::OccupancyGrid first;
    for (const char* layer : {"static", "lidar", "camera", "fused"}) {
      const io::OccupancyGrid g = io::ReadMap(snap / (std::string(layer) + ".yaml"));
      if (first.width == 0) first = g;
      EXPECT_EQ(g.width, first.width) << layer;
      EXPECT_EQ(g.height, first.height) << layer;
      EXPECT_EQ(g.origin.x, first.origin.x) << layer;
      EXPECT_EQ(g.origin.y, first.origin.y) << layer;
    }
    // A map-sized costmap: the log's map frame, origin and extent.
    EXPECT_NEAR(first.origin.x, log_map.origin.x, 1e-9);
    EXPECT_EQ(first.width, log_map.width);
    EXPECT_TRUE(fs::exists(snap / "costmap.png"));
    EXPECT_TRUE(fs::exists(snap / "summary.json"));
  }
  // The chair's seat front: occupied in the fused map read back by map_server's rules.
  const io::OccupancyGrid fused = io::ReadMap(out / "costmap" / "final" / "fused.yaml");
  const Vec2 seat_front = chair.pose.translation() + Vec2(-chair.seat_depth_m / 2 + 0.03, 0.0);
  bool occupied = false;
  const auto c = fused.CellOf(seat_front);
  for (int dr = -1; dr <= 1; ++dr)
    for (int dc = -1; dc <= 1; ++dc) occupied |= fused.at(c.x() + dc, c.y() + dr) == 100;
  EXPECT_TRUE(occupied);
  EXPECT_TRUE(fs::exists(out / "costmap" / "frames" / "data.csv"));

  // Usage errors exit 2: a costmap option without --costmap, a bad resolution, a missing map.
  EXPECT_EQ(fusion::test::RunCommand(tool + " --log " + log_dir.string() + " --out " + (dir / "o2").string() +
                                     " --resolution 0.1"),
            2);
  EXPECT_EQ(fusion::test::RunCommand(tool + " --log " + log_dir.string() + " --out " + (dir / "o3").string() +
                                     " --costmap --resolution -1"),
            2);
  EXPECT_EQ(fusion::test::RunCommand(tool + " --log " + log_dir.string() + " --out " + (dir / "o4").string() +
                                     " --costmap --map " + (dir / "nope.yaml").string()),
            2);
  EXPECT_FALSE(fs::exists(dir / "o3"));
}

}  // namespace
}  // namespace fusion::costmap

namespace fusion::costmap {
namespace {

// fusion-project --tracks end to end: a rendered walker is a confirmed moving track of the tracks
// stream (read back by the contract's reader) on the walker's true path; the rig lists the stream
// and the figure is written.
TEST(TracksTool, AWalkerIsAConfirmedMovingTrackOfTheTracksStream) {
  constexpr double kOnPathM = 0.4;  // a track row within this of the walker's true position
  sim::World w = Room();
  sim::Person person;
  person.waypoints_xy = {{1.8, -2.0}, {1.8, 4.5}};
  person.speed_mps = 0.8;
  person.mode = sim::WalkMode::kOnce;
  person.start_time_s = 0.5;
  sim::AddPerson(w, person, "walker");
  const fs::path dir = fusion::test::ScratchDir();
  const fs::path log_dir = dir / "log", out = dir / "out";
  sim::WriteSimulatedLog(log_dir, w, Standing(Pose2{}, 7.0), LogOptions(10.0, 20.0, false));
  std::string output;
  ASSERT_EQ(fusion::test::RunCommand(fusion::test::ToolPath("fusion-project").string() + " --quiet --tracks --log " +
                                         log_dir.string() + " --out " + out.string(),
                                     &output),
            0)
      << output;
  const std::vector<io::TrackRecord> rows = io::ReadTrackStream(out / "tracks");
  const sim::Person& walker = w.people.back();
  int on_path = 0, moving_on_path = 0;
  for (const io::TrackRecord& r : rows) {
    EXPECT_TRUE(r.confirmed);  // the tool writes confirmed tracks only
    if ((walker.PositionAt(r.t_ns) - Vec2(r.x_m, r.y_m)).norm() > kOnPathM) continue;
    ++on_path;
    moving_on_path += r.moving;
  }
  EXPECT_GT(on_path, 20);
  EXPECT_GT(moving_on_path, 10);
  EXPECT_TRUE(fs::exists(out / "tracks.png"));
  EXPECT_EQ(io::LogDir::Open(out).rig.Sensor("tracks").type, io::StreamType::kTracks);
}

}  // namespace
}  // namespace fusion::costmap
