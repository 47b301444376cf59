// The robot's pipeline (fusion::pipeline::RobotPipeline, what fusion_node, the simulator and the
// replays drive) on scenes of known geometry, and the stale-sensor watchdog.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <chrono>
#include <memory>
#include <optional>
#include <thread>

#include "fusion/core/error.hpp"
#include "fusion/pipeline/robot_pipeline.hpp"

using namespace fusion;
namespace fp = fusion::pipeline;

namespace {
constexpr double kWallX = 2.0;            // m: a wall across the robot's path, in base_link x
constexpr double kLaserHeight = 0.3;      // m
constexpr double kBeamTolM = 0.03;        // m: half a 1-degree beam at 40 degrees off-axis, 2 m away
constexpr double kVelocityTol = 1e-9;     // m/s, rad/s

// A laser scan's header: 240 degrees from -120 in steps of increment_deg, 0.05 .. 30 m, no beams.
io::ScanRecord ScanHeader(TimeNs t_ns, double increment_deg) {
  io::ScanRecord scan;
  scan.t_ns = t_ns;
  scan.angle_min_rad = -DegToRad(120.0);
  scan.angle_increment_rad = DegToRad(increment_deg);
  scan.range_min_m = 0.05;
  scan.range_max_m = 30.0;
  return scan;
}
}  // namespace

TEST(RobotPipeline, CameraScanFusedScanCostmapAndPlanOnAWall) {
  fp::PipelineOptions options;
  options.costmap.window_m = 8.0;
  fp::RobotPipeline pipeline(options);
  // A level camera at the laser's origin looking along base_link x; the wall fills its view.
  const CameraModel cam = CameraModel::FromHorizontalFov(424, 240, DegToRad(87.0));  // 0.2 deg per column
  Isometry3 T_base_laser = Isometry3::Identity();
  T_base_laser.translation() = Vec3(0.0, 0.0, kLaserHeight);
  Isometry3 T_base_cam = T_base_laser;
  T_base_cam.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;  // optical: z forward, x right, y down
  const std::size_t c = pipeline.AddCamera("cam", cam, 0.001, T_base_cam, T_base_laser);
  // A fronto-parallel wall: every pixel's depth (along z) is the wall's distance.
  cv::Mat depth(cam.height, cam.width, CV_16UC1, cv::Scalar(static_cast<int>(kWallX * 1000)));
  pipeline.AddDepth(c, 1000, depth);
  pipeline.SetGoal({4.0, 0.0, 0.0});

  io::ScanRecord scan = ScanHeader(1000 + SecondsToNs(0.02), 1.0);
  scan.ranges_m.assign(241, 5.0f);  // the laser sees something behind: it is not the wall's height
  const fp::ScanTick tick = pipeline.OnScan(scan, T_base_laser, Pose2{}, plan::Velocity{}, true);
  EXPECT_EQ(tick.cameras_used, 1);
  ASSERT_EQ(tick.camera_scan.ranges_m.size(), scan.ranges_m.size());
  int wall_beams = 0;
  for (std::size_t i = 0; i < scan.ranges_m.size(); ++i) {
    const double a = scan.Angle(i);
    const float r = tick.camera_scan.ranges_m[i];
    if (std::abs(a) < DegToRad(40.0)) {  // well inside the 87-degree view
      EXPECT_NEAR(r, kWallX / std::cos(a), kBeamTolM) << "beam " << i;
      EXPECT_NEAR(tick.fused_scan.ranges_m[i], r, 1e-6);
      ++wall_beams;
    } else if (std::abs(a) > DegToRad(45.0)) {  // outside the view: no camera return
      EXPECT_TRUE(std::isinf(r)) << "beam " << i;
      EXPECT_EQ(tick.fused_scan.ranges_m[i], 5.0f);
    }
  }
  EXPECT_GT(wall_beams, 70);
  // The wall is in the fused costmap; the robot's own cell is not.
  const io::OccupancyGrid grid = pipeline.FusedGrid();
  const Eigen::Vector2i wall_cell = grid.CellOf({kWallX + 0.02, 0.0});
  const Eigen::Vector2i robot_cell = grid.CellOf({0.0, 0.0});
  EXPECT_EQ(grid.at(wall_cell.x(), wall_cell.y()), 100);
  EXPECT_NE(grid.at(robot_cell.x(), robot_cell.y()), 100);
  // The first command from rest lies in the dynamic window.
  ASSERT_TRUE(tick.planned);
  const plan::DwaOptions& dwa = options.navigator.dwa;
  EXPECT_GE(tick.plan.command.v_mps, -kVelocityTol);
  EXPECT_LE(tick.plan.command.v_mps, dwa.accel_v_mps2 * dwa.control_period_s + kVelocityTol);
  EXPECT_LE(std::abs(tick.plan.command.omega_radps), dwa.accel_omega_radps2 * dwa.control_period_s + kVelocityTol);

  // The next scan (40 Hz) still uses the same 30 Hz frame: the same camera_scan, and the frame's
  // evidence is not counted a second time in the camera layer.
  const auto camera_log_odds = [&pipeline](const Vec2& p) {
    const costmap::SensorLayer& layer = pipeline.costmap()->camera();
    const Eigen::Vector2i c = layer.log_odds_centi.geometry.CellOf(p);
    return layer.log_odds_centi.at(c.x(), c.y());
  };
  const Vec2 wall_point(kWallX + 0.02, 0.0);
  const std::int16_t wall_log_odds = camera_log_odds(wall_point);
  EXPECT_GT(wall_log_odds, 0);
  io::ScanRecord next = scan;
  next.t_ns += SecondsToNs(0.025);
  const fp::ScanTick again = pipeline.OnScan(next, T_base_laser, Pose2{}, plan::Velocity{}, false);
  EXPECT_EQ(again.cameras_used, 1);
  EXPECT_EQ(again.camera_scan.ranges_m, tick.camera_scan.ranges_m);
  EXPECT_EQ(camera_log_odds(wall_point), wall_log_odds);

  // A depth frame older than max_age is not used.
  scan.t_ns += SecondsToNs(options.max_age_s + 0.05);
  EXPECT_EQ(pipeline.OnScan(scan, T_base_laser, Pose2{}, plan::Velocity{}, false).cameras_used, 0);
}

namespace {
// The wall scene of the test above, for pipelines fed in different orders.
struct WallRig {
  CameraModel cam = CameraModel::FromHorizontalFov(424, 240, DegToRad(87.0));
  Isometry3 T_base_laser = Isometry3::Identity(), T_base_cam = Isometry3::Identity();
  cv::Mat depth;
  WallRig() {
    T_base_laser.translation() = Vec3(0.0, 0.0, kLaserHeight);
    T_base_cam = T_base_laser;
    T_base_cam.linear() << 0, 0, 1, -1, 0, 0, 0, -1, 0;
    depth = cv::Mat(cam.height, cam.width, CV_16UC1, cv::Scalar(static_cast<int>(kWallX * 1000)));
  }
  io::ScanRecord Scan(TimeNs t_ns) const {
    io::ScanRecord scan = ScanHeader(t_ns, 1.0);
    scan.ranges_m.assign(241, 5.0f);
    return scan;
  }
};

std::int16_t CameraLogOdds(const fp::RobotPipeline& pipeline, const Vec2& p) {
  const costmap::SensorLayer& layer = pipeline.costmap()->camera();
  const Eigen::Vector2i c = layer.log_odds_centi.geometry.CellOf(p);
  return layer.log_odds_centi.at(c.x(), c.y());
}
}  // namespace

// A frame given with the robot's pose goes into the costmap as it arrives (so the scan that
// follows has less to do), exactly once, with the same result as a frame inserted at the scan.
TEST(RobotPipeline, FrameWithAPoseGoesIntoTheCostmapOnArrivalOnce) {
  fp::PipelineOptions options;
  options.costmap.window_m = 8.0;
  const WallRig rig;
  fp::RobotPipeline at_scan(options), on_arrival(options);
  for (fp::RobotPipeline* p : {&at_scan, &on_arrival}) {
    p->AddCamera("cam", rig.cam, 0.001, rig.T_base_cam, rig.T_base_laser);
    p->OnScan(rig.Scan(1000), rig.T_base_laser, Pose2{}, plan::Velocity{}, false);  // grid and costmap
  }
  const Vec2 wall_point(kWallX + 0.02, 0.0), free_point(1.0, 0.0);
  const std::int16_t prior = CameraLogOdds(on_arrival, wall_point);
  const std::int16_t free_prior = CameraLogOdds(on_arrival, free_point);
  at_scan.AddDepth(0, 2000, rig.depth);
  on_arrival.AddDepth(0, 2000, rig.depth, Pose2{});
  EXPECT_EQ(CameraLogOdds(at_scan, wall_point), prior);   // waits for the scan
  EXPECT_GT(CameraLogOdds(on_arrival, wall_point), prior);  // in at once
  EXPECT_LT(CameraLogOdds(on_arrival, free_point), free_prior);
  const std::int16_t after_arrival = CameraLogOdds(on_arrival, wall_point);
  fp::ScanTick ticks[2];
  for (TimeNs dt : {SecondsToNs(0.02), SecondsToNs(0.045)}) {
    ticks[0] = at_scan.OnScan(rig.Scan(2000 + dt), rig.T_base_laser, Pose2{}, plan::Velocity{}, false);
    ticks[1] = on_arrival.OnScan(rig.Scan(2000 + dt), rig.T_base_laser, Pose2{}, plan::Velocity{}, false);
    EXPECT_EQ(ticks[0].cameras_used, 1);
    EXPECT_EQ(ticks[1].cameras_used, 1);
    EXPECT_EQ(ticks[0].camera_scan.ranges_m, ticks[1].camera_scan.ranges_m);
    EXPECT_EQ(CameraLogOdds(on_arrival, wall_point), after_arrival);  // not a second time
    EXPECT_EQ(CameraLogOdds(at_scan, wall_point), after_arrival);
    EXPECT_EQ(CameraLogOdds(at_scan, free_point), CameraLogOdds(on_arrival, free_point));
  }
  EXPECT_EQ(ticks[0].camera_scan.ranges_m, ticks[1].camera_scan.ranges_m);
}

// AddDepth on a thread of its own (as fusion_node runs it) while scans go on: every frame is in
// the costmap exactly once. Integer log-odds add, so away from the clamps the order does not
// matter: the wall cell ends where a sequential run puts it.
TEST(RobotPipeline, DepthOnAnotherThreadThanTheScans) {
  fp::PipelineOptions options;
  options.costmap.window_m = 8.0;
  options.costmap.camera.update.hit_log_odds = 0.05;  // kFrames hits stay below the clamp
  const WallRig rig;
  constexpr int kFrames = 6, kScans = 40;
  const Vec2 wall_point(kWallX + 0.02, 0.0);
  const auto run = [&](bool threaded) {
    auto p = std::make_unique<fp::RobotPipeline>(options);
    p->AddCamera("cam", rig.cam, 0.001, rig.T_base_cam, rig.T_base_laser);
    p->OnScan(rig.Scan(1000), rig.T_base_laser, Pose2{}, plan::Velocity{}, false);
    const std::int16_t prior = CameraLogOdds(*p, wall_point);
    const auto frames = [&] {
      for (int k = 0; k < kFrames; ++k) p->AddDepth(0, 2000 + SecondsToNs(0.033 * k), rig.depth, Pose2{});
    };
    std::thread depth_thread;
    if (threaded) depth_thread = std::thread(frames);
    else frames();
    for (int k = 0; k < kScans; ++k)
      p->OnScan(rig.Scan(2000 + SecondsToNs(0.025 * k)), rig.T_base_laser, Pose2{}, plan::Velocity{}, false);
    if (threaded) depth_thread.join();
    return CameraLogOdds(*p, wall_point) - prior;
  };
  const int sequential = run(false);
  EXPECT_GT(sequential, 0);
  for (int attempt = 0; attempt < 3; ++attempt) EXPECT_EQ(run(true), sequential) << "attempt " << attempt;
}

TEST(SensorWatchdog, StaleOnceWithTheReasonAndBackAgain) {
  fp::StaleOptions o;
  fp::SensorWatchdog w(o, {"/cam_left/image", "/cam_right/image"}, 0);
  EXPECT_FALSE(w.Check(SecondsToNs(0.4)).stale);
  w.SeenScan(SecondsToNs(0.45));
  w.SeenDepth(0, SecondsToNs(0.45));
  w.SeenDepth(1, SecondsToNs(0.45));
  EXPECT_FALSE(w.Check(SecondsToNs(0.9)).stale);
  w.SeenScan(SecondsToNs(0.9));
  w.SeenDepth(0, SecondsToNs(0.9));
  fp::SensorWatchdog::Status s = w.Check(SecondsToNs(1.0));  // cam_right last seen 0.55 s ago
  EXPECT_TRUE(s.stale);
  EXPECT_TRUE(s.changed);
  EXPECT_NE(s.reason.find("/cam_right/image"), std::string::npos) << s.reason;
  s = w.Check(SecondsToNs(1.05));
  EXPECT_TRUE(s.stale);
  EXPECT_FALSE(s.changed);  // said once
  w.SeenDepth(1, SecondsToNs(1.1));
  s = w.Check(SecondsToNs(1.1));
  EXPECT_FALSE(s.stale);
  EXPECT_TRUE(s.changed);
  s = w.Check(SecondsToNs(2.0));
  EXPECT_TRUE(s.stale);
  EXPECT_NE(s.reason.find("no scan for"), std::string::npos) << s.reason;
}

namespace {
// A 40 m x 4 m corridor as a map_server-style grid: walls one cell thick along y = 0 and y = 4.
io::OccupancyGrid CorridorMap() {
  io::OccupancyGrid map;
  map.resolution_m = 0.05;
  map.width = 800;
  map.height = 80;
  map.origin = {0.0, 0.0, 0.0};
  map.data.assign(static_cast<std::size_t>(map.width) * map.height, 0);
  for (int col = 0; col < map.width; ++col) {
    map.data[col] = 100;
    map.data[static_cast<std::size_t>(map.height - 1) * map.width + col] = 100;
  }
  return map;
}

// What a level laser at (x, 2) sees of the corridor's walls (y = 0.05 and y = 3.95 faces).
io::ScanRecord CorridorScan(TimeNs t_ns) {
  io::ScanRecord scan = ScanHeader(t_ns, 0.5);
  for (int i = 0; i < 481; ++i) {
    const double s = std::sin(scan.Angle(i));
    scan.ranges_m.push_back(std::abs(s) < 1e-6 ? std::numeric_limits<float>::infinity()
                                               : static_cast<float>(std::min(30.5, 1.95 / std::abs(s))));
  }
  return scan;
}
}  // namespace

TEST(RobotPipeline, StaticMapLetsTheGoalLieBeyondTheRollingWindow) {
  fp::PipelineOptions options;  // 20 m rolling window
  Isometry3 T_base_laser = Isometry3::Identity();
  T_base_laser.translation() = Vec3(0.0, 0.0, kLaserHeight);
  const Pose2 start{1.0, 2.0, 0.0};
  const Pose2 goal{35.0, 2.0, 0.0};  // 34 m ahead: outside a 20 m window around the start

  // Without a map: the window does not hold the goal, so there is no global path to it.
  fp::RobotPipeline rolling(options);
  rolling.SetGoal(goal);
  const fp::ScanTick no_map = rolling.OnScan(CorridorScan(1000), T_base_laser, start, plan::Velocity{}, true);
  ASSERT_TRUE(no_map.planned);
  EXPECT_NE(no_map.plan.event.find("no global path: goal is outside the map"), std::string::npos) << no_map.plan.event;
  EXPECT_FALSE(rolling.has_static_map());

  // With the map: map-sized costmap, the far walls are there from the static layer, and the
  // robot drives off along the corridor.
  fp::RobotPipeline mapped(options);
  mapped.SetStaticMap(CorridorMap());
  EXPECT_TRUE(mapped.has_static_map());
  mapped.SetGoal(goal);
  Pose2 pose = start;
  plan::Velocity velocity;
  fp::ScanTick tick;
  for (int k = 0; k < 10; ++k) {
    tick = mapped.OnScan(CorridorScan(1000 + SecondsToNs(0.1 * k)), T_base_laser, pose, velocity, true);
    ASSERT_TRUE(tick.planned);
    EXPECT_EQ(tick.plan.state, plan::NavState::kTracking) << "tick " << k << ": " << tick.plan.event;
    EXPECT_EQ(tick.plan.event.find("no global path"), std::string::npos) << "tick " << k << ": " << tick.plan.event;
    if (k == 0) {
      EXPECT_TRUE(tick.plan.replanned);
    }
    velocity = tick.plan.command;
  }
  EXPECT_GT(velocity.v_mps, 0.05);                       // accelerating towards the goal
  EXPECT_GT(tick.plan.target_map.x(), start.x + 0.5);    // the look-ahead lies down the corridor
  EXPECT_NEAR(tick.plan.target_map.y(), start.y, 0.3);   // ... in its middle
  const io::OccupancyGrid grid = mapped.FusedGrid();
  EXPECT_EQ(grid.width, 800);
  EXPECT_EQ(grid.height, 80);
  const Eigen::Vector2i far_wall = grid.CellOf({30.0, 0.02});  // 29 m away: only the map knows it
  EXPECT_EQ(grid.at(far_wall.x(), far_wall.y()), 100);
  const Eigen::Vector2i far_middle = grid.CellOf({30.0, 2.0});
  EXPECT_EQ(grid.at(far_middle.x(), far_middle.y()), 0);     // the map says free

  auto rejected = [&mapped](io::OccupancyGrid map) {
    try {
      mapped.SetStaticMap(std::move(map));
    } catch (const Error& e) {
      return e.code() == ExitCode::kInvalidInput;
    }
    return false;
  };
  io::OccupancyGrid broken = CorridorMap();
  broken.data.pop_back();
  EXPECT_TRUE(rejected(broken));
  EXPECT_TRUE(rejected(io::OccupancyGrid{}));
  EXPECT_TRUE(mapped.has_static_map());  // the good map stays
}

// The periodic re-plans (every 2 s) run on the pipeline's worker thread: the tick that asks does
// not plan, and a later tick installs the new path, which starts where the robot was when asked.
TEST(RobotPipeline, PeriodicReplansRunOnAWorkerAndTheirPathIsInstalled) {
  fp::PipelineOptions options;
  ASSERT_TRUE(options.background_replan);  // the default
  Isometry3 T_base_laser = Isometry3::Identity();
  T_base_laser.translation() = Vec3(0.0, 0.0, kLaserHeight);
  fp::RobotPipeline p(options);
  p.SetStaticMap(CorridorMap());
  p.SetGoal({35.0, 2.0, 0.0});
  Pose2 pose{2.0, 2.0, 0.0};
  plan::Velocity velocity;
  int requests = 0, installed = 0, in_tick = 0;
  std::optional<Vec2> asked_from;
  for (int k = 0; k < 50; ++k) {
    const fp::ScanTick tick = p.OnScan(CorridorScan(1000 + SecondsToNs(0.1 * k)), T_base_laser, pose, velocity, true);
    ASSERT_TRUE(tick.planned);
    ASSERT_EQ(tick.plan.state, plan::NavState::kTracking) << "tick " << k << ": " << tick.plan.event;
    if (asked_from && (p.navigator()->path().points_map.front() - *asked_from).norm() < 1e-9) {
      ++installed;  // the worker's path, installed at this tick
      asked_from.reset();
    }
    in_tick += tick.plan.replanned ? 1 : 0;
    if (tick.plan.replan_request) {
      EXPECT_FALSE(tick.plan.replanned) << "tick " << k;
      ++requests;
      asked_from = tick.plan.replan_request->start_map;
      EXPECT_NEAR(asked_from->x(), pose.x, 1e-9);
      std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the worker: A* over 800 x 80 cells
    }
    velocity = tick.plan.command;
    pose.x += velocity.v_mps * 0.1;  // along the corridor (the scan stays that of its middle)
  }
  EXPECT_EQ(in_tick, 1);     // only the first path was planned in a tick
  EXPECT_GE(requests, 2);    // at 2 s and 4 s
  EXPECT_EQ(installed, requests - (asked_from ? 1 : 0));
  EXPECT_GT(pose.x, 3.0);    // and the robot drove on meanwhile
}

// A frame that went into the costmap on arrival (its band points straight in the map frame, no
// laser-frame copy kept) goes into the costmap SetStaticMap rebuilds, at the next scan, projected
// anew: the same evidence as a frame that came without a pose and waited for that scan.
TEST(RobotPipeline, AFrameInsertedOnArrivalGoesIntoTheCostmapAStaticMapRebuilds) {
  fp::PipelineOptions options;
  const WallRig rig;
  const Pose2 pose{1.0, 2.0, 0.0};  // in the corridor, the rig's wall 2 m ahead
  const Vec2 wall_point(pose.x + kWallX + 0.02, pose.y), free_point(pose.x + 1.0, pose.y);
  fp::RobotPipeline posed(options), deferred(options), fresh(options);
  for (fp::RobotPipeline* p : {&posed, &deferred, &fresh}) {
    p->AddCamera("cam", rig.cam, 0.001, rig.T_base_cam, rig.T_base_laser);
    p->OnScan(rig.Scan(1000), rig.T_base_laser, pose, plan::Velocity{}, false);  // the beam grid
  }
  posed.AddDepth(0, 2000, rig.depth, pose);
  deferred.AddDepth(0, 2000, rig.depth);
  for (fp::RobotPipeline* p : {&posed, &deferred, &fresh}) p->SetStaticMap(CorridorMap());
  fresh.StartCostmap(pose);
  const std::int16_t prior = CameraLogOdds(fresh, wall_point), free_prior = CameraLogOdds(fresh, free_point);
  const fp::ScanTick a = posed.OnScan(rig.Scan(2020), rig.T_base_laser, pose, plan::Velocity{}, false);
  const fp::ScanTick b = deferred.OnScan(rig.Scan(2020), rig.T_base_laser, pose, plan::Velocity{}, false);
  EXPECT_EQ(a.cameras_used, 1);
  EXPECT_EQ(a.camera_scan.ranges_m, b.camera_scan.ranges_m);
  EXPECT_GT(CameraLogOdds(posed, wall_point), prior);
  EXPECT_LT(CameraLogOdds(posed, free_point), free_prior);
  EXPECT_EQ(CameraLogOdds(posed, wall_point), CameraLogOdds(deferred, wall_point));
  EXPECT_EQ(CameraLogOdds(posed, free_point), CameraLogOdds(deferred, free_point));
  // ... once: the next scan does not insert it again.
  const std::int16_t after = CameraLogOdds(posed, wall_point);
  posed.OnScan(rig.Scan(2040), rig.T_base_laser, pose, plan::Velocity{}, false);
  EXPECT_EQ(CameraLogOdds(posed, wall_point), after);
}

// AddDepth in two steps: a prepared frame changes nothing until it is committed (dropped
// uncommitted, nothing happened and the camera takes frames again); two cameras prepared on two
// threads and committed in order give the costmap and camera_scan of AddDepth in that order.
TEST(RobotPipeline, PreparedFramesChangeNothingUntilCommittedAndCommitInOrderAsAddDepth) {
  fp::PipelineOptions options;
  options.costmap.window_m = 8.0;
  const WallRig rig;
  Isometry3 T_base_left = rig.T_base_cam;  // a second camera 20 degrees to the left
  T_base_left.linear() =
      Eigen::AngleAxisd(DegToRad(20.0), Vec3::UnitZ()).toRotationMatrix() * rig.T_base_cam.linear();
  fp::RobotPipeline added(options), prepared(options), together(options);
  for (fp::RobotPipeline* p : {&added, &prepared, &together}) {
    p->AddCamera("front", rig.cam, 0.001, rig.T_base_cam, rig.T_base_laser);
    p->AddCamera("left", rig.cam, 0.001, T_base_left, rig.T_base_laser);
    p->OnScan(rig.Scan(1000), rig.T_base_laser, Pose2{}, plan::Velocity{}, false);
  }
  const Vec2 wall_point(kWallX + 0.02, 0.0);
  const std::int16_t prior = CameraLogOdds(prepared, wall_point);
  {
    fp::RobotPipeline::PreparedDepth dropped = prepared.PrepareDepth(0, 1500, rig.depth, Pose2{});
    EXPECT_EQ(CameraLogOdds(prepared, wall_point), prior);  // not in the costmap before the commit
  }
  EXPECT_EQ(prepared.OnScan(rig.Scan(1600), rig.T_base_laser, Pose2{}, plan::Velocity{}, false).cameras_used,
            0);
  EXPECT_EQ(CameraLogOdds(prepared, wall_point), prior);

  added.AddDepth(0, 2000, rig.depth, Pose2{});
  added.AddDepth(1, 2000, rig.depth, Pose2{});
  std::optional<fp::RobotPipeline::PreparedDepth> left;
  std::thread other([&] { left = prepared.PrepareDepth(1, 2000, rig.depth, Pose2{}); });
  fp::RobotPipeline::PreparedDepth front = prepared.PrepareDepth(0, 2000, rig.depth, Pose2{});
  other.join();
  EXPECT_TRUE(prepared.CommitDepth(std::move(front)).in_costmap);
  EXPECT_TRUE(prepared.CommitDepth(std::move(*left)).in_costmap);
  EXPECT_GT(CameraLogOdds(prepared, wall_point), prior);
  EXPECT_EQ(prepared.costmap()->camera().log_odds_centi.cells,
            added.costmap()->camera().log_odds_centi.cells);
  // Both in one commit: one costmap update, the same layers.
  {
    std::vector<fp::RobotPipeline::PreparedDepth> both;
    both.push_back(together.PrepareDepth(0, 2000, rig.depth, Pose2{}));
    both.push_back(together.PrepareDepth(1, 2000, rig.depth, Pose2{}));
    const std::vector<fp::DepthArrival> arrivals = together.CommitDepth(std::move(both));
    ASSERT_EQ(arrivals.size(), 2u);
    EXPECT_TRUE(arrivals[0].in_costmap && arrivals[1].in_costmap);
  }
  EXPECT_EQ(together.costmap()->camera().log_odds_centi.cells,
            added.costmap()->camera().log_odds_centi.cells);
  EXPECT_EQ(together.FusedGrid().data, added.FusedGrid().data);
  const fp::ScanTick a = added.OnScan(rig.Scan(2020), rig.T_base_laser, Pose2{}, plan::Velocity{}, false);
  const fp::ScanTick b = prepared.OnScan(rig.Scan(2020), rig.T_base_laser, Pose2{}, plan::Velocity{}, false);
  EXPECT_EQ(a.cameras_used, 2);
  EXPECT_EQ(b.cameras_used, 2);
  EXPECT_EQ(a.camera_scan.ranges_m, b.camera_scan.ranges_m);
}
