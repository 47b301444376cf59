// Worlds (YAML, maps, people, rasterisation) and the motion models (odometry, pose noise).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>

#include "fusion/core/error.hpp"
#include "fusion/io/map.hpp"
#include "fusion/sim/sensors.hpp"
#include "fusion/sim/world.hpp"

namespace fusion::sim {
namespace {

namespace fs = std::filesystem;
constexpr double kGeomTol = 1e-9;  // metres

fs::path TempDir(const std::string& name) {
  const fs::path p = fs::path(FUSION_BINARY_DIR) / "test_tmp" / ("sim_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

// Expects an InputError whose message contains `needle`.
template <typename F>
void ExpectInputError(F f, const std::string& needle) {
  try {
    f();
    ADD_FAILURE() << "no error; expected one mentioning '" << needle << "'";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kInvalidInput);
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(WorldYaml, ExampleRoomLoads) {
  const World w = LoadWorld(FUSION_SOURCE_DIR "/datasets/worlds/furnished_room.yaml");
  int chairs = 0, tables = 0, walls = 0, people = 0;
  for (const ObjectInfo& o : w.objects) {
    chairs += o.kind == ObjectKind::kChair;
    tables += o.kind == ObjectKind::kTable;
    walls += o.kind == ObjectKind::kWall;
    people += o.kind == ObjectKind::kPerson;
  }
  EXPECT_EQ(chairs, 6);
  EXPECT_EQ(tables, 2);
  EXPECT_EQ(walls, 4);
  EXPECT_EQ(people, 2);
  EXPECT_EQ(w.boxes.size(), 4u + 6u * 6u + 2u * 5u + 3u);
  ASSERT_TRUE(w.ceiling_z_m.has_value());
  EXPECT_DOUBLE_EQ(*w.ceiling_z_m, 2.8);
  EXPECT_NEAR(w.start.theta, DegToRad(30.0), 1e-12);
  EXPECT_EQ(w.rig.SensorsOfType(io::StreamType::kDepth), (std::vector<std::string>{"cam_left", "cam_right"}));
  // The armless chair's own seat height was read.
  for (size_t i = 0; i < w.objects.size(); ++i)
    if (w.objects[i].name == "armless_chair") {
      const RayHit hit = Raycast(w, 0, Vec3(2.0, 4.5, 2.0), Vec3(0, 0, -1), 10.0);
      EXPECT_EQ(hit.object, static_cast<int>(i));
      EXPECT_NEAR(hit.range_m, 2.0 - 0.48, kGeomTol);
    }
}

TEST(WorldYaml, IsStrict) {
  ExpectInputError([] { ParseWorld("walls:\n  - {from: [0, 0], to: [1, 0], hieght: 2}\n", "w.yaml", "."); },
                   "walls[0].hieght");
  ExpectInputError([] { ParseWorld("chairz: []\n", "w.yaml", "."); }, "chairz");
  ExpectInputError([] { ParseWorld("chairs:\n  - {pose: [0, 0]}\n", "w.yaml", "."); }, "chairs[0].pose");
  ExpectInputError([] { ParseWorld("chairs:\n  - {pose: [0, 0, 0], seat_height: 0.9, backrest_height: 0.8}\n", "w.yaml", "."); },
                   "backrest_height");
  ExpectInputError([] { ParseWorld("boxes:\n  - {center: [0, 0], size: [1, 1], z: [1, 0]}\n", "w.yaml", "."); },
                   "boxes[0].z");
  ExpectInputError([] { ParseWorld("people:\n  - {waypoints: [[0, 0]], mode: zigzag}\n", "w.yaml", "."); },
                   "mode");
  ExpectInputError([] { ParseWorld("rig: missing_rig.yaml\n", "w.yaml", "/nonexistent"); }, "missing_rig.yaml");
  ExpectInputError([] { LoadWorld("/nonexistent/world.yaml"); }, "/nonexistent/world.yaml");
}

TEST(WorldYaml, InlineRigAndPolygon) {
  const World w = ParseWorld(R"(
floor: false
rig:
  sensors:
    laser: {type: scan}
  transforms:
    - {parent: base_link, child: laser, xyz: [0.1, 0, 0.3], rpy: [0, 0, 0]}
polygons:
  - {points: [[0, 0], [1, 0], [0, 1]], z: [0, 1]}
)",
                             "inline.yaml", ".");
  EXPECT_FALSE(w.floor);
  EXPECT_EQ(w.rig.Sensor("laser").type, io::StreamType::kScan);
  ASSERT_EQ(w.prisms.size(), 1u);
  EXPECT_NEAR(Raycast(w, 0, Vec3(0.25, 0.25, 5), Vec3(0, 0, -1), 10).range_m, 4.0, kGeomTol);
  EXPECT_FALSE(Raycast(w, 0, Vec3(0.75, 0.75, 5), Vec3(0, 0, -1), 10).hit());
}

TEST(Person, WalksItsWaypoints) {
  Person p;
  p.waypoints_xy = {{0, 0}, {4, 0}, {4, 3}};
  p.speed_mps = 2.0;
  p.start_time_s = 1.0;
  p.mode = WalkMode::kLoop;  // tour length 4 + 3 + 5 = 12 m, 6 s
  EXPECT_TRUE(p.PositionAt(SecondsToNs(0.5)).isApprox(Vec2(0, 0)));
  EXPECT_TRUE(p.PositionAt(SecondsToNs(2.0)).isApprox(Vec2(2, 0)));
  EXPECT_TRUE(p.PositionAt(SecondsToNs(4.0)).isApprox(Vec2(4, 2)));
  EXPECT_TRUE(p.PositionAt(SecondsToNs(1.0 + 6.0 + 1.0)).isApprox(Vec2(2, 0)));  // second lap
  EXPECT_TRUE(p.VelocityAt(SecondsToNs(4.0)).isApprox(Vec2(0, 2)));
  EXPECT_TRUE(p.VelocityAt(SecondsToNs(0.5)).isZero());
  p.mode = WalkMode::kPingPong;  // 7 m out, 7 m back: 7 s period
  EXPECT_TRUE(p.PositionAt(SecondsToNs(1.0 + 3.5 + 1.0)).isApprox(Vec2(4, 1)));  // on the way back
  EXPECT_TRUE(p.VelocityAt(SecondsToNs(1.0 + 3.5 + 1.0)).isApprox(Vec2(0, -2)));
  p.mode = WalkMode::kOnce;
  EXPECT_TRUE(p.PositionAt(SecondsToNs(100.0)).isApprox(Vec2(4, 3)));
  EXPECT_TRUE(p.VelocityAt(SecondsToNs(100.0)).isZero());
  const Cylinder body = p.BodyAt(SecondsToNs(2.0));
  EXPECT_DOUBLE_EQ(body.z_max_m, p.height_m);
  EXPECT_DOUBLE_EQ(body.radius_m, p.radius_m);
}

io::OccupancyGrid SmallGrid() {
  io::OccupancyGrid g;
  g.width = 20;
  g.height = 10;
  g.resolution_m = 0.1;
  g.origin = Pose2{-1.0, -0.5, 0.0};
  g.data.assign(200, 0);
  for (int col = 5; col < 15; ++col) g.data[3 * 20 + col] = 100;  // a 1 m wall, row 3
  g.data[7 * 20 + 2] = 100;                                          // an isolated cell
  g.data[7 * 20 + 3] = -1;                                           // unknown: free space here
  return g;
}

TEST(MapWorld, OccupiedCellsBecomeTwoMetreBoxes) {
  const fs::path dir = TempDir("map_world");
  io::WriteMap(dir / "map.yaml", SmallGrid());
  const World w = WorldFromMapFile(dir / "map.yaml");
  ASSERT_EQ(w.boxes.size(), 2u);  // one run per row of consecutive occupied cells
  for (const Box& b : w.boxes) {
    EXPECT_DOUBLE_EQ(b.z_min_m, 0.0);
    EXPECT_DOUBLE_EQ(b.z_max_m, 2.0);
  }
  // Row 3 spans y in [-0.5 + 0.3, -0.5 + 0.4]; the run covers x in [-1 + 0.5, -1 + 1.5].
  const RayHit south = Raycast(w, 0, Vec3(0.0, -2.0, 1.0), Vec3(0, 1, 0), 10.0);
  EXPECT_EQ(south.surface, HitSurface::kObject);
  EXPECT_NEAR(south.range_m, 2.0 - 0.2, 1e-9);
  const RayHit end = Raycast(w, 0, Vec3(3.0, -0.15, 1.0), Vec3(-1, 0, 0), 10.0);
  EXPECT_NEAR(end.range_m, 3.0 - 0.5, 1e-9);
  EXPECT_FALSE(Raycast(w, 0, Vec3(0.0, -2.0, 2.1), Vec3(0, 1, 0), 10.0).hit());  // above 2 m
  // The unknown cell is not an obstacle.
  EXPECT_FALSE(Raycast(w, 0, Vec3(-0.65, -2.0, 1.0), Vec3(0, 1, 0), 10.0).hit());
  // A real map (Willow Garage, 0.10 m): the boxes cover exactly the occupied cells.
  const io::OccupancyGrid willow = io::ReadMap(FUSION_SOURCE_DIR "/datasets/maps/willow-2010-02-18-0.10.yaml");
  size_t occupied = 0;
  for (auto v : willow.data) occupied += v >= 65;
  const World ww = WorldFromMap(willow);
  double cells = 0.0;
  for (const Box& b : ww.boxes) cells += b.size_xy.x() * b.size_xy.y() / (willow.resolution_m * willow.resolution_m);
  EXPECT_EQ(occupied, 544u);  // counted independently from the PGM: pixels with (255 - v) / 255 > 0.65
  EXPECT_NEAR(cells, static_cast<double>(occupied), 1e-6 * occupied);
  EXPECT_LT(ww.boxes.size(), occupied);  // runs merge neighbouring cells
}

TEST(MapWorld, RasterizeRecoversTheMap) {
  World w = WorldFromMap(SmallGrid());
  RasterizeOptions opt;
  opt.resolution_m = 0.1;
  opt.margin_m = 0.0;
  const io::OccupancyGrid g = RasterizeWorld(w, 0, opt);
  // The rasterised grid's cells are the original cells (same resolution and alignment).
  const io::OccupancyGrid src = SmallGrid();
  int occupied = 0;
  for (int row = 0; row < g.height; ++row)
    for (int col = 0; col < g.width; ++col) {
      const Vec2 c(g.origin.x + (col + 0.5) * 0.1, g.origin.y + (row + 0.5) * 0.1);
      const int sc = static_cast<int>(std::floor((c.x() - src.origin.x) / 0.1));
      const int sr = static_cast<int>(std::floor((c.y() - src.origin.y) / 0.1));
      ASSERT_TRUE(src.Contains(sc, sr));
      const bool src_occ = src.at(sc, sr) == 100;
      EXPECT_EQ(g.at(col, row) == 100, src_occ) << col << "," << row;
      occupied += g.at(col, row) == 100;
    }
  EXPECT_EQ(occupied, 11);
  // A band above the obstacles is empty.
  opt.z_min_m = 2.5;
  opt.z_max_m = 3.0;
  const io::OccupancyGrid above = RasterizeWorld(w, 0, opt);
  for (auto v : above.data) EXPECT_EQ(v, 0);
}

TEST(Odometry, ExactIsTruthAndDriftGrowsWithDistance) {
  std::vector<io::PoseRecord> truth;
  for (int k = 0; k <= 200; ++k) {  // 10 m straight at 1 m/s, 20 Hz, then nothing
    const double t = k * 0.05;
    truth.push_back({SecondsToNs(t), Pose2{t, 0.0, 0.0}});
  }
  std::mt19937_64 rng(5);
  const auto exact = SimulateOdometry(truth, OdometryNoiseOptions::Exact(), rng);
  ASSERT_EQ(exact.size(), truth.size());
  EXPECT_NEAR(exact.back().pose.x, 10.0, 1e-9);
  EXPECT_NEAR(exact[100].v_mps, 1.0, 1e-6);
  // Systematic drift only: 1 % distance scale, 0.005 rad/m heading.
  OdometryNoiseOptions sys = OdometryNoiseOptions::Exact();
  sys.scale_error = 0.01;
  sys.heading_drift_rad_per_m = 0.005;
  const auto drift = SimulateOdometry(truth, sys, rng);
  EXPECT_NEAR(drift.back().pose.theta, 0.05, 1e-9);
  const double dist = std::hypot(drift.back().pose.x, drift.back().pose.y);
  // Path length 10.1 m along an arc of total turn 0.05 rad: chord = L * sinc(0.025) to first order.
  EXPECT_NEAR(dist, 10.1, 0.01);
  EXPECT_NEAR(drift.back().pose.y, 10.1 * 0.025, 0.01);  // the arc's lateral offset ~ L * theta / 2
  // Random walk: the spread of the final x over runs is translation_sigma * sqrt(10 m).
  OdometryNoiseOptions rnd = OdometryNoiseOptions::Exact();
  rnd.translation_sigma_m_per_sqrt_m = 0.02;
  double sum2 = 0;
  constexpr int kRuns = 300;
  for (int r = 0; r < kRuns; ++r) {
    const double e = SimulateOdometry(truth, rnd, rng).back().pose.x - 10.0;
    sum2 += e * e;
  }
  EXPECT_NEAR(std::sqrt(sum2 / kRuns), 0.02 * std::sqrt(10.0), 0.02 * std::sqrt(10.0) * 0.15);
}

TEST(PoseNoise, RadialRmsOfFiveCentimetres) {
  std::mt19937_64 rng(9);
  double sum2 = 0;
  constexpr int kN = 20000;
  for (int i = 0; i < kN; ++i) {
    const io::PoseRecord r = NoisyPose(i, Pose2{1.0, 2.0, 3.0}, PoseNoiseOptions{}, rng);
    sum2 += (r.pose.translation() - Vec2(1.0, 2.0)).squaredNorm();
  }
  EXPECT_NEAR(std::sqrt(sum2 / kN), 0.035 * std::sqrt(2.0), 0.002);
  const io::PoseRecord exact = NoisyPose(7, Pose2{1.0, 2.0, 3.0}, PoseNoiseOptions::Exact(), rng);
  EXPECT_EQ(exact.t_ns, 7);
  EXPECT_DOUBLE_EQ(exact.pose.x, 1.0);
}

TEST(InterpolatePose, LinearWithShortestTurn) {
  const std::vector<io::PoseRecord> traj = {{0, Pose2{0, 0, 3.0}}, {SecondsToNs(1.0), Pose2{2, 4, -3.0}}};
  const Pose2 mid = InterpolatePose(traj, SecondsToNs(0.5));
  EXPECT_NEAR(mid.x, 1.0, 1e-12);
  EXPECT_NEAR(mid.y, 2.0, 1e-12);
  EXPECT_NEAR(std::abs(mid.theta), kPi, 1e-9);  // through pi, not through 0
  EXPECT_DOUBLE_EQ(InterpolatePose(traj, -5).x, 0.0);
  EXPECT_DOUBLE_EQ(InterpolatePose(traj, SecondsToNs(9.0)).x, 2.0);
}

}  // namespace
}  // namespace fusion::sim
