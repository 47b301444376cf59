// LayeredCostmap on analytic scenes: marking and clearing of the LiDAR and camera layers, the
// paper's fusion rule with explicit unknown, the rolling window and static maps.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "common/expect_error.hpp"
#include "costmap/analytic.hpp"
#include "fusion/core/error.hpp"
#include "fusion/costmap/layered_costmap.hpp"

namespace fusion::costmap {
namespace {

using test::AnalyticCameraPoints;
using test::AnalyticScan;
using test::Disc;
using test::LevelCamera;
using test::PlanarScene;
using test::Segment;

constexpr double kLaserRateHz = 40.0;         // Hokuyo UTM-30LX
constexpr double kCameraRateHz = 30.0;        // D435 depth
constexpr double kMaxClearTimeS = 1.0;        // the "gone within 1 s of leaving the view"

PlanarScene SquareRoom(double half_m) {
  PlanarScene s;
  const Vec2 c[4] = {{-half_m, -half_m}, {half_m, -half_m}, {half_m, half_m}, {-half_m, half_m}};
  for (int i = 0; i < 4; ++i) s.walls.push_back({c[i], c[(i + 1) % 4]});
  return s;
}

CostmapUpdateInput ScanInput(const Pose2& pose, const io::ScanRecord& scan, Isometry3* T_holder) {
  *T_holder = pose.to3d();
  CostmapUpdateInput in;
  in.pose_map_base = pose;
  in.scans.push_back({*T_holder, &scan});
  return in;
}

std::uint8_t LidarCostAt(const LayeredCostmap& m, const Vec2& p) {
  const auto c = m.geometry().CellOf(p);
  return m.lidar().cost.at(c.x(), c.y());
}
bool LidarObservedAt(const LayeredCostmap& m, const Vec2& p) {
  const auto c = m.geometry().CellOf(p);
  return m.lidar().observed.at(c.x(), c.y()) != 0;
}
std::uint8_t CameraCostAt(const LayeredCostmap& m, const Vec2& p) {
  const auto c = m.geometry().CellOf(p);
  return m.camera().cost.at(c.x(), c.y());
}
bool CameraObservedAt(const LayeredCostmap& m, const Vec2& p) {
  const auto c = m.geometry().CellOf(p);
  return m.camera().observed.at(c.x(), c.y()) != 0;
}

TEST(LayeredCostmap, LidarMarksBeamEndsAndClearsAlongTheBeams) {
  LayeredCostmap map(LayeredCostmapOptions{}, std::nullopt);
  const PlanarScene room = SquareRoom(4.0);
  const io::ScanRecord scan = AnalyticScan(room, Pose2{});
  Isometry3 T;
  const CostmapUpdateSummary s = map.Update(ScanInput(Pose2{}, scan, &T));
  EXPECT_EQ(s.beams, 1081u);
  EXPECT_GT(s.lidar_hits, 100u);
  // A wall point in front (the scan covers +-135 deg): occupied; the cell half way: free.
  EXPECT_GE(LidarCostAt(map, {3.99, 0.3}), kCostObstacleThreshold);
  EXPECT_EQ(map.FusedAt({3.99, 0.3}), CellState::kOccupied);
  EXPECT_LT(LidarCostAt(map, {2.0, 0.3}), kCostObstacleThreshold);
  EXPECT_TRUE(LidarObservedAt(map, {2.0, 0.3}));
  EXPECT_EQ(map.FusedAt({2.0, 0.3}), CellState::kFree);
  // Behind the wall and in the laser's blind sector behind the robot: never observed, unknown.
  EXPECT_EQ(map.FusedAt({5.0, 0.3}), CellState::kUnknown);
  EXPECT_EQ(map.FusedAt({-3.0, 0.0}), CellState::kUnknown);
}

TEST(LayeredCostmap, PersonWhoWalksAwayIsClearedWellUnderOneSecond) {
  LayeredCostmap map(LayeredCostmapOptions{}, std::nullopt);
  PlanarScene scene = SquareRoom(6.0);
  scene.discs.push_back({{2.0, 0.0}, 0.25});
  Isometry3 T;
  for (int i = 0; i < 20; ++i) {
    const io::ScanRecord scan = AnalyticScan(scene, Pose2{});
    map.Update(ScanInput(Pose2{}, scan, &T));
  }
  const Vec2 person_front(1.76, 0.0);
  ASSERT_EQ(map.FusedAt(person_front), CellState::kOccupied);
  scene.discs.clear();
  // Every cell of the person's body must read free again.
  const auto person_gone = [&] {
    for (double x = 1.70; x <= 2.30; x += 0.02)
      for (double y = -0.30; y <= 0.30; y += 0.02)
        if (std::hypot(x - 2.0, y) <= 0.25 && map.FusedAt({x, y}) == CellState::kOccupied) return false;
    return true;
  };
  int scans = 0;
  while (!person_gone() && scans < 100) {
    const io::ScanRecord scan = AnalyticScan(scene, Pose2{});
    map.Update(ScanInput(Pose2{}, scan, &T));
    ++scans;
  }
  // ceil(max_log_odds / miss_log_odds) = ceil(2.0 / 0.4) = 5 scans with the defaults.
  const OccupancyUpdateOptions u;
  EXPECT_EQ(scans, static_cast<int>(std::ceil(u.max_log_odds / u.miss_log_odds - 1e-9)));
  EXPECT_LT(scans / kLaserRateHz, kMaxClearTimeS);
  EXPECT_LT(scans / 10.0, kMaxClearTimeS);  // even at a 10 Hz scanner
}

// Independent reference: does the segment a-b cross the open square of a cell (slab test)?
bool SegmentCrossesCell(const Vec2& a, const Vec2& b, const Vec2& lo, const Vec2& hi) {
  double t0 = 0.0, t1 = 1.0;
  const Vec2 d = b - a;
  for (int k = 0; k < 2; ++k) {
    if (std::abs(d[k]) < 1e-15) {
      if (a[k] <= lo[k] || a[k] >= hi[k]) return false;
      continue;
    }
    double u0 = (lo[k] - a[k]) / d[k], u1 = (hi[k] - a[k]) / d[k];
    if (u0 > u1) std::swap(u0, u1);
    t0 = std::max(t0, u0);
    t1 = std::min(t1, u1);
    if (t0 >= t1) return false;
  }
  return true;
}

TEST(LayeredCostmap, OneScanClearsTheCellsItsBeamsCrossAndNoOthers) {
  // The sub-fan shortcut of the ray tracer must clear (almost) every cell a beam crosses before
  // its end cell, and never a cell no beam crosses.
  LayeredCostmapOptions o;
  o.window_m = 12.0;
  LayeredCostmap map(o, std::nullopt);
  PlanarScene scene = SquareRoom(4.0);
  scene.discs.push_back({{1.5, 0.5}, 0.3});
  scene.discs.push_back({{0.8, -1.2}, 0.05});   // a chair leg
  scene.discs.push_back({{-1.0, 2.0}, 0.25});
  const Pose2 pose{0.13, -0.07, 0.4};
  const io::ScanRecord scan = AnalyticScan(scene, pose);
  Isometry3 T;
  map.Update(ScanInput(pose, scan, &T));
  const GridGeometry& g = map.geometry();
  std::vector<std::uint8_t> crossed(g.size(), 0), end_cell(g.size(), 0);
  for (std::size_t i = 0; i < scan.ranges_m.size(); ++i) {
    const double a = pose.theta + scan.Angle(i);
    const Vec2 d(std::cos(a), std::sin(a));
    const Vec2 end = pose.translation() + d * static_cast<double>(scan.ranges_m[i]);
    const auto e = g.CellOf(end);
    if (g.Contains(e.x(), e.y())) end_cell[g.Index(e.x(), e.y())] = 1;
    const auto c0 = g.CellOf(pose.translation().cwiseMin(end)), c1 = g.CellOf(pose.translation().cwiseMax(end));
    for (int r = std::max(0, c0.y()); r <= std::min(g.height - 1, c1.y()); ++r)
      for (int c = std::max(0, c0.x()); c <= std::min(g.width - 1, c1.x()); ++c) {
        const Vec2 lo = g.origin_m + Vec2(c, r) * g.resolution_m;
        if (!crossed[g.Index(c, r)] && SegmentCrossesCell(pose.translation(), end, lo, lo + Vec2::Constant(g.resolution_m)))
          crossed[g.Index(c, r)] = 1;
      }
  }
  std::size_t reference = 0, missed = 0, extra = 0;
  for (std::size_t i = 0; i < g.size(); ++i) {
    const bool observed_free = map.lidar().observed.cells[i] && map.lidar().cost.cells[i] < kCostObstacleThreshold;
    const bool expected = crossed[i] && !end_cell[i];
    reference += expected;
    missed += expected && !observed_free;
    extra += observed_free && !crossed[i];
  }
  EXPECT_EQ(extra, 0u);
  EXPECT_GT(reference, 3000u);
  RecordProperty("missed_cells", static_cast<int>(missed));
  constexpr double kMaxMissedFraction = 0.002;  // cells only grazed at a corner by one beam
  EXPECT_LE(static_cast<double>(missed), kMaxMissedFraction * reference) << missed << " of " << reference;
}

TEST(LayeredCostmap, NoReturnBeamsClearWithoutMarking) {
  LayeredCostmapOptions o;
  LayeredCostmap map(o, std::nullopt);
  const io::ScanRecord scan = AnalyticScan(PlanarScene{}, Pose2{});  // all +inf
  Isometry3 T;
  const CostmapUpdateSummary s = map.Update(ScanInput(Pose2{}, scan, &T));
  EXPECT_EQ(s.lidar_hits, 0u);
  for (std::uint8_t c : map.lidar().cost.cells) ASSERT_LT(c, kCostObstacleThreshold);
  EXPECT_TRUE(LidarObservedAt(map, {9.5, 0.0}));  // cleared out to the window's edge (10 m)
  EXPECT_EQ(map.FusedAt({5.0, 5.0}), CellState::kFree);

  // A max-range reading (r == range_max) is no return either, and NaN as well.
  io::ScanRecord maxed = scan;
  for (float& r : maxed.ranges_m) r = static_cast<float>(maxed.range_max_m);
  maxed.ranges_m[0] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(map.Update(ScanInput(Pose2{}, maxed, &T)).lidar_hits, 0u);
}

TEST(LayeredCostmap, ReadingsBelowRangeMinAreNoEvidence) {
  LayeredCostmap map(LayeredCostmapOptions{}, std::nullopt);
  io::ScanRecord scan = AnalyticScan(PlanarScene{}, Pose2{});
  for (float& r : scan.ranges_m) r = 0.02f;  // below range_min 0.1: a sensor error
  Isometry3 T;
  map.Update(ScanInput(Pose2{}, scan, &T));
  for (std::uint8_t o : map.lidar().observed.cells) ASSERT_EQ(o, 0);
}

// A 4 m x 4 m map at 5 cm: x < 0 free, a wall column at x in [1.0, 1.05), y > 1 unknown.
io::OccupancyGrid TestMap() {
  io::OccupancyGrid g;
  g.width = g.height = 80;
  g.resolution_m = 0.05;
  g.origin = Pose2{-2.0, -2.0, 0.0};
  g.data.assign(g.width * g.height, 0);
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c) {
      const Vec2 p = g.CellCenter(c, r);
      auto& v = g.data[r * g.width + c];
      if (p.y() > 1.0) v = -1;
      else if (p.x() >= 1.0 && p.x() < 1.05) v = 100;
    }
  return g;
}

TEST(LayeredCostmap, FusionRuleIsThePapersWithExplicitUnknown) {
  LayeredCostmap map(LayeredCostmapOptions{}, TestMap());
  EXPECT_EQ(map.geometry().width, 80);
  EXPECT_DOUBLE_EQ(map.geometry().origin_m.x(), -2.0);
  // Static alone: wall occupied, known free is free (the map is the prior), -1 is unknown.
  EXPECT_EQ(map.FusedAt({1.02, 0.0}), CellState::kOccupied);
  EXPECT_EQ(map.FusedAt({-1.0, 0.0}), CellState::kFree);
  EXPECT_EQ(map.FusedAt({-1.0, 1.5}), CellState::kUnknown);
  EXPECT_EQ(map.FusedAt({50.0, 0.0}), CellState::kUnknown);  // outside the grid

  // A LiDAR obstacle on known-free floor and on unknown floor; rays crossing unknown floor.
  PlanarScene scene;
  scene.discs.push_back({{0.5, 0.0}, 0.1});
  scene.discs.push_back({{-1.2, 1.6}, 0.1});
  Isometry3 T;
  const io::ScanRecord scan = AnalyticScan(scene, Pose2{-1.5, 0.0, 0.0}, 1081, DegToRad(270.0), 30.0);
  map.Update(ScanInput(Pose2{-1.5, 0.0, 0.0}, scan, &T));
  EXPECT_EQ(map.FusedAt({0.41, 0.0}), CellState::kOccupied);  // static 0, lidar >= 128
  EXPECT_EQ(map.FusedAt({-1.2, 1.51}), CellState::kOccupied);  // static unknown, lidar >= 128
  // Static unknown but seen free by the LiDAR: free; static free and seen free: free.
  EXPECT_TRUE(LidarObservedAt(map, {-1.5, 1.3}));
  EXPECT_EQ(map.FusedAt({-1.5, 1.3}), CellState::kFree);
  EXPECT_EQ(map.FusedAt({0.0, 0.0}), CellState::kFree);
  // The static wall is occupied whatever the sensors say (the ray to the disc at 0.5 does not reach it).
  EXPECT_EQ(map.FusedAt({1.02, 0.3}), CellState::kOccupied);

  // Exhaustive check of the rule on every cell.
  const GridGeometry& g = map.geometry();
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c) {
      const bool s_occ = map.static_known().at(c, r) && map.static_cost().at(c, r) == kCostOccupied;
      const bool l_occ = map.lidar().cost.at(c, r) >= 128, c_occ = map.camera().cost.at(c, r) >= 128;
      const bool free = map.static_known().at(c, r) && map.static_cost().at(c, r) == 0 && !l_occ && !c_occ;
      const CellState f = map.fused().at(c, r);
      const bool observed = map.lidar().observed.at(c, r) || map.camera().observed.at(c, r);
      const CellState expected = (s_occ || l_occ || c_occ) ? CellState::kOccupied
                                 : (free || observed)      ? CellState::kFree
                                                           : CellState::kUnknown;
      ASSERT_EQ(f, expected) << c << "," << r;
    }
}

TEST(LayeredCostmap, CameraClearsOnlyInsideItsFrustumUpToTheMeasuredDepth) {
  LayeredCostmap map(LayeredCostmapOptions{}, std::nullopt);
  const double hfov = DegToRad(87.0);
  PlanarScene scene = SquareRoom(6.0);
  scene.discs.push_back({{2.0, 0.0}, 0.2});
  const auto update = [&](double yaw) {
    const Pose2 cam2d{0.0, 0.0, yaw};
    const Points3f pts = AnalyticCameraPoints(scene, cam2d, hfov, 8.0);
    CostmapUpdateInput in;
    in.cameras.push_back({LevelCamera(cam2d, 0.2), hfov, &pts});
    return map.Update(in);
  };
  for (int i = 0; i < 5; ++i) update(0.0);
  const Vec2 chair(1.81, 0.0);
  ASSERT_GE(CameraCostAt(map, chair), kCostObstacleThreshold);
  ASSERT_EQ(map.FusedAt(chair), CellState::kOccupied);
  // Nothing behind the obstacle was cleared, nor behind the camera.
  EXPECT_FALSE(CameraObservedAt(map, {2.6, 0.0}));
  EXPECT_FALSE(CameraObservedAt(map, {-1.0, 0.0}));
  EXPECT_TRUE(CameraObservedAt(map, {1.0, 0.0}));

  // The obstacle leaves, but the robot has turned by 90 degrees: it stays.
  scene.discs.clear();
  for (int i = 0; i < 30; ++i) update(kPi / 2);
  EXPECT_GE(CameraCostAt(map, chair), kCostObstacleThreshold);
  EXPECT_EQ(map.FusedAt(chair), CellState::kOccupied);
  EXPECT_TRUE(CameraObservedAt(map, {0.0, 2.0}));
  // Only cells inside the 87 deg frustum footprint (plus one cell) were ever touched.
  const GridGeometry& g = map.geometry();
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c) {
      if (!map.camera().observed.at(c, r)) continue;
      const Vec2 p = g.CellCenter(c, r);
      const double a0 = std::abs(std::atan2(p.y(), p.x()));           // from +x
      const double a1 = std::abs(std::atan2(-p.x(), p.y()));          // from +y
      const double slack = std::atan2(g.resolution_m, std::max(p.norm() - g.resolution_m, 1e-3));
      ASSERT_TRUE(a0 <= hfov / 2 + slack || a1 <= hfov / 2 + slack) << p.transpose();
    }
  // Turned back: seen free, gone within 1 s at 30 Hz.
  int frames = 0;
  while (map.FusedAt(chair) == CellState::kOccupied && frames < 100) {
    update(0.0);
    ++frames;
  }
  EXPECT_LE(frames, 5);
  EXPECT_LT(frames / kCameraRateHz, kMaxClearTimeS);
}

// A frame marks a cell only with min_mark_points of its band points in it: a lone near outlier
// marks nothing, a surface's many points do (pipeline::PipelineOptions sets it from the stride).
TEST(LayeredCostmap, ACameraCellIsMarkedOnlyWithMinMarkPointsInIt) {
  for (int min_points : {1, 4}) {
    LayeredCostmapOptions o;
    o.camera.min_mark_points = min_points;
    LayeredCostmap map(o, std::nullopt);
    const double hfov = DegToRad(87.0);
    const Pose2 cam2d{0.0, 0.0, 0.0};
    // Cell A at (2.025, 0.025) gets 3 points, cell B at (2.025, 0.525) 4, every frame.
    Points3f pts;
    for (int k = 0; k < 3; ++k) pts.emplace_back(2.01f + 0.01f * k, 0.02f, 0.5f);
    for (int k = 0; k < 4; ++k) pts.emplace_back(2.01f + 0.01f * k, 0.52f, 0.5f);
    for (int i = 0; i < 5; ++i) {
      CostmapUpdateInput in;
      in.cameras.push_back({LevelCamera(cam2d, 0.2), hfov, &pts});
      map.Update(in);
    }
    const auto cost = [&](const Vec2& p) {
      const auto c = map.geometry().CellOf(p);
      return map.camera().cost.at(c.x(), c.y());
    };
    EXPECT_EQ(cost({2.025, 0.025}) >= kCostObstacleThreshold, min_points <= 3) << min_points;
    EXPECT_GE(cost({2.025, 0.525}), kCostObstacleThreshold) << min_points;
  }
  LayeredCostmapOptions bad;
  bad.camera.min_mark_points = 0;
  EXPECT_THROW(bad.Validate(), Error);
}

TEST(LayeredCostmap, CameraDoesNotClearBehindWhatItSees) {
  LayeredCostmap map(LayeredCostmapOptions{}, std::nullopt);
  const double hfov = DegToRad(87.0);
  PlanarScene scene = SquareRoom(6.0);
  scene.discs.push_back({{3.0, 0.0}, 0.2});
  const auto update = [&] {
    const Pose2 cam2d{0.0, 0.0, 0.0};
    const Points3f pts = AnalyticCameraPoints(scene, cam2d, hfov, 8.0);
    CostmapUpdateInput in;
    in.cameras.push_back({LevelCamera(cam2d, 0.2), hfov, &pts});
    map.Update(in);
  };
  for (int i = 0; i < 3; ++i) update();
  const Vec2 far_obstacle(2.81, 0.0);
  ASSERT_EQ(map.FusedAt(far_obstacle), CellState::kOccupied);
  // A wide box appears in front: the far obstacle is hidden and must stay.
  scene.walls.push_back({{1.5, -1.0}, {1.5, 1.0}});
  for (int i = 0; i < 30; ++i) update();
  EXPECT_EQ(map.FusedAt(far_obstacle), CellState::kOccupied);
  EXPECT_EQ(map.FusedAt({1.51, 0.0}), CellState::kOccupied);
}

// Regression (session 2): the camera marked up to 6 m but cleared only up to 4 m, so a person
// walking away between 4 and 6 m left a trail of obstacles that nothing cleared.
TEST(LayeredCostmap, CameraClearsEveryCellItCanMarkPersonWalkingAwayBetweenFourAndSixMetres) {
  LayeredCostmap map(LayeredCostmapOptions{}, std::nullopt);
  const CameraLayerOptions& o = map.options().camera;
  ASSERT_GE(o.max_clear_range_m, o.max_mark_range_m);
  const double hfov = DegToRad(87.0);
  const Pose2 cam2d{0.0, 0.0, 0.0};
  PlanarScene scene = SquareRoom(9.0);
  scene.discs.push_back({{0.0, 0.0}, 0.25});
  const auto update = [&] {
    const Points3f pts = AnalyticCameraPoints(scene, cam2d, hfov, 8.0);  // the D435 measures beyond 6 m
    CostmapUpdateInput in;
    in.cameras.push_back({LevelCamera(cam2d, 0.2), hfov, &pts});
    map.Update(in);
  };
  // The person walks away from 4 m at 1.2 m/s, seen at 30 Hz; its front leaves the marking range
  // at centre x = 6.25. Walk on until one second after that.
  const double speed_mps = 1.2, leave_x = o.max_mark_range_m + 0.25;
  bool marked_between_4_and_6 = false;
  for (double x = 4.25; x <= leave_x + speed_mps * kMaxClearTimeS; x += speed_mps / kCameraRateHz) {
    scene.discs[0].center = {x, 0.0};
    update();
    if (x > 5.0 && x < 5.5 && CameraCostAt(map, {x - 0.25, 0.0}) >= kCostObstacleThreshold) marked_between_4_and_6 = true;
  }
  EXPECT_TRUE(marked_between_4_and_6);
  // Nothing it marked on the way is left, in the camera layer or the fused map.
  for (double px = 3.9; px <= 6.1; px += 0.02)
    for (double py = -0.3; py <= 0.3; py += 0.02) {
      ASSERT_LT(CameraCostAt(map, {px, py}), kCostObstacleThreshold) << px << ", " << py;
      ASSERT_NE(map.FusedAt({px, py}), CellState::kOccupied) << px << ", " << py;
    }
  // The wall at 9 m and the person at 7.5 m are beyond the marking range: never marked.
  EXPECT_LT(CameraCostAt(map, {8.99, 0.0}), kCostObstacleThreshold);
}

TEST(LayeredCostmap, CameraThreadsGiveTheSameLayersAsOneThread) {
  LayeredCostmapOptions one, two;
  two.camera_threads = 2;
  LayeredCostmap a(one, std::nullopt), b(two, std::nullopt);
  PlanarScene scene = SquareRoom(5.0);
  scene.discs.push_back({{2.0, 0.5}, 0.25});
  scene.discs.push_back({{1.0, -2.0}, 0.2});
  const double hfov = DegToRad(87.0);
  for (int i = 0; i < 6; ++i) {
    const Pose2 left{0.0, 0.1, DegToRad(40.0) + 0.05 * i}, right{0.0, -0.1, DegToRad(-40.0) + 0.05 * i};
    const Points3f pl = AnalyticCameraPoints(scene, left, hfov, 8.0), pr = AnalyticCameraPoints(scene, right, hfov, 8.0);
    if (i == 3) scene.discs.pop_back();  // something to clear
    CostmapUpdateInput in;
    in.cameras.push_back({LevelCamera(left, 0.2), hfov, &pl});
    in.cameras.push_back({LevelCamera(right, 0.2), hfov, &pr});
    const CostmapUpdateSummary sa = a.Update(in), sb = b.Update(in);
    EXPECT_EQ(sa.camera_hits, sb.camera_hits);
    EXPECT_GT(sa.camera_hits, 0u);
  }
  EXPECT_EQ(a.camera().log_odds_centi.cells, b.camera().log_odds_centi.cells);
  EXPECT_EQ(a.camera().observed.cells, b.camera().observed.cells);
  EXPECT_EQ(a.fused().cells, b.fused().cells);
}

// The camera points' AVX-512 and AVX2 loops (picked at run time) and the portable one must give
// the same bits:
// the same float operations in the same order, minima of the same integers. Points include NaN,
// infinite, behind-the-camera and out-of-window ones, clouds whose length is no multiple of the
// vector width, free-space-only points and an obstacle that leaves (something to clear).
TEST(LayeredCostmap, EveryPointLoopIsaGivesTheSameLayers) {
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
  if (!__builtin_cpu_supports("avx512f")) std::printf("note: this CPU has no AVX-512: kWidest runs the AVX2 or portable loop\n");
  if (!__builtin_cpu_supports("avx2")) std::printf("note: this CPU has no AVX2: every map runs the portable loop\n");
#endif
  LayeredCostmapOptions widest, avx2, portable;
  avx2.point_loop_isa = PointLoopIsa::kAvx2;
  portable.point_loop_isa = PointLoopIsa::kPortable;
  widest.window_m = avx2.window_m = portable.window_m = 12.0;  // the room's far wall lies outside the window
  LayeredCostmap a(widest, std::nullopt), b(portable, std::nullopt), c(avx2, std::nullopt);
  PlanarScene scene = SquareRoom(7.0);
  scene.discs.push_back({{2.0, 0.5}, 0.25});
  scene.discs.push_back({{1.0, -2.0}, 0.2});
  const double hfov = DegToRad(87.0);
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
  for (int i = 0; i < 6; ++i) {
    const Pose2 left{0.1 * i, 0.1, DegToRad(40.0) + 0.05 * i}, right{0.1 * i, -0.1, DegToRad(-40.0) + 0.05 * i};
    Points3f pl = AnalyticCameraPoints(scene, left, hfov, 8.0), pr = AnalyticCameraPoints(scene, right, hfov, 8.0);
    for (Points3f* p : {&pl, &pr}) {
      p->insert(p->begin() + 17, Vec3f(nan, 1.0f, 0.5f));
      p->insert(p->begin() + 40, Vec3f(1.0f, 1.0f, nan));
      p->insert(p->begin() + 63, Vec3f(inf, -inf, 0.5f));
      p->push_back(Vec3f(1e20f, -1e20f, 0.5f));
      p->push_back(Vec3f(static_cast<float>(left.x), 0.1f, 0.5f));  // at a camera
      p->push_back(Vec3f(-3.0f, 0.2f, 0.5f));                       // behind both
      p->resize(p->size() - static_cast<std::size_t>(i));            // tails of every length
    }
    // Points scattered over 7 m around the left camera, so that some lie on the edges of the
    // bins, of the marking range, of the height band and of the (window-clipped) marking box.
    std::mt19937 rng(42 + i);
    std::uniform_real_distribution<float> u(-7.0f, 7.0f);
    const float band_z[] = {0.0f, 0.05f, 0.3f, 1.5f, 1.6f};
    for (int k = 0; k < 20000; ++k)
      pl.push_back(Vec3f(static_cast<float>(left.x) + u(rng), 0.1f + u(rng), band_z[k % 5]));
    const Points3f free_space = AnalyticCameraPoints(scene, right, hfov, 8.0, 0.1, 1.0, 0.0037, 0.2, 0.05);
    if (i == 3) scene.discs.pop_back();  // something to clear
    CostmapUpdateInput in;
    in.pose_map_base = Pose2{0.1 * i, 0.0, 0.05 * i};
    in.cameras.push_back({LevelCamera(left, 0.2), hfov, &pl});
    in.cameras.push_back({LevelCamera(right, 0.2), hfov, &pr, i % 2 == 0 ? &free_space : nullptr});
    const CostmapUpdateSummary sa = a.Update(in), sb = b.Update(in), sc = c.Update(in);
    EXPECT_EQ(sa.camera_hits, sb.camera_hits);
    EXPECT_EQ(sc.camera_hits, sb.camera_hits);
    EXPECT_GT(sa.camera_hits, 0u);
    EXPECT_EQ(a.camera().log_odds_centi.cells, b.camera().log_odds_centi.cells) << "update " << i;
    EXPECT_EQ(c.camera().log_odds_centi.cells, b.camera().log_odds_centi.cells) << "update " << i;
  }
  for (const LayeredCostmap* m : {&a, &c}) {
    EXPECT_EQ(m->camera().observed.cells, b.camera().observed.cells);
    EXPECT_EQ(m->fused().cells, b.fused().cells);
  }
}

TEST(LayeredCostmap, RollingWindowKeepsObstaclesAtTheirWorldPosition) {
  LayeredCostmapOptions o;
  o.window_m = 10.0;
  LayeredCostmap map(o, std::nullopt);
  PlanarScene scene = SquareRoom(20.0);
  scene.discs.push_back({{3.0, 1.0}, 0.2});
  Isometry3 T;
  const io::ScanRecord scan = AnalyticScan(scene, Pose2{});
  map.Update(ScanInput(Pose2{}, scan, &T));
  ASSERT_EQ(map.FusedAt({2.81, 1.0}), CellState::kOccupied);
  const GridGeometry before = map.geometry();
  // Move (no new scan): the window shifts by whole cells, the obstacle stays put in the world.
  CostmapUpdateInput in;
  in.pose_map_base = Pose2{1.37, -0.52, 0.3};
  const CostmapUpdateSummary s = map.Update(in);
  EXPECT_TRUE(s.window_moved);
  const GridGeometry& after = map.geometry();
  EXPECT_EQ(after.width, before.width);
  const double shift_x = (after.origin_m.x() - before.origin_m.x()) / after.resolution_m;
  const double shift_y = (after.origin_m.y() - before.origin_m.y()) / after.resolution_m;
  EXPECT_NEAR(shift_x, std::round(shift_x), 1e-9);
  EXPECT_NEAR(shift_y, std::round(shift_y), 1e-9);
  EXPECT_NEAR(shift_x, 27.0, 1e-9);
  EXPECT_NEAR(shift_y, -11.0, 1e-9);
  EXPECT_EQ(map.FusedAt({2.81, 1.0}), CellState::kOccupied);
  EXPECT_TRUE(after.Contains(Vec2(1.37, -0.52)));
  // Newly exposed cells (beyond the old window's +x edge) start unknown.
  EXPECT_EQ(map.FusedAt({before.origin_m.x() + before.width_m() + 0.3, 0.0}), CellState::kUnknown);
}

TEST(LayeredCostmap, StaticMapIsResampledWithoutLosingThinWalls) {
  io::OccupancyGrid m = TestMap();
  for (double res : {0.025, 0.05, 0.1, 0.2}) {
    LayeredCostmapOptions o;
    o.resolution_m = res;
    LayeredCostmap map(o, m);
    // The one-cell wall at x in [1.0, 1.05) is an obstacle at every resolution.
    for (double y = -1.9; y < 0.9; y += 0.1) ASSERT_EQ(map.FusedAt({1.02, y}), CellState::kOccupied) << res << " " << y;
    EXPECT_EQ(map.FusedAt({-1.0, 0.0}), CellState::kFree) << res;
    EXPECT_EQ(map.FusedAt({-1.0, 1.6}), CellState::kUnknown) << res;
  }
}

TEST(LayeredCostmap, RollingWindowInsideAStaticMapRepaintsTheExposedCells) {
  LayeredCostmapOptions o;
  o.rolling = true;
  o.window_m = 2.0;
  const io::OccupancyGrid m = TestMap();
  LayeredCostmap map(o, m);
  EXPECT_EQ(map.geometry().width, 40);
  for (const Pose2& p : {Pose2{-1.0, -1.0, 0.0}, Pose2{0.37, 0.12, 0.0}, Pose2{1.4, 0.9, 0.0}, Pose2{-0.2, -1.6, 0.0}}) {
    CostmapUpdateInput in;
    in.pose_map_base = p;
    map.Update(in);
    const GridGeometry& g = map.geometry();
    for (int r = 0; r < g.height; ++r)
      for (int c = 0; c < g.width; ++c) {
        const auto mc = m.CellOf(g.CellCenter(c, r));
        const int v = m.Contains(mc.x(), mc.y()) ? m.at(mc.x(), mc.y()) : -1;
        const CellState expected = v < 0 ? CellState::kUnknown : (v >= 50 ? CellState::kOccupied : CellState::kFree);
        ASSERT_EQ(map.fused().at(c, r), expected) << p.x << "," << p.y << " cell " << c << "," << r;
      }
  }
}

// Issue 20: a static map far finer than the costmap (map.yaml `resolution: 1e-9`) made PaintStatic
// walk the squared resolution ratio of map cells per costmap cell, beyond the map as well: for
// ever. The walk is clamped to the map, so it costs the map's own cells; the result is unchanged.
TEST(LayeredCostmap, AStaticMapFarFinerThanTheCostmapPaintsAtOnce) {
  io::OccupancyGrid m;
  m.width = m.height = 10;
  m.resolution_m = 1e-6;  // 10 um: (0.05 / 1e-6)^2 = 2.5e9 map cells per costmap cell before
  m.origin = Pose2{0.01, 0.02, 0.0};
  m.data.assign(100, 100);
  LayeredCostmapOptions o;
  o.rolling = true;
  o.window_m = 2.0;
  const LayeredCostmap map(o, m);
  const GridGeometry& g = map.geometry();
  const Eigen::Vector2i hit = g.CellOf({0.01, 0.02});
  for (int r = 0; r < g.height; ++r)
    for (int c = 0; c < g.width; ++c)
      ASSERT_EQ(map.fused().at(c, r),
                c == hit.x() && r == hit.y() ? CellState::kOccupied : CellState::kUnknown)
          << c << "," << r;
}

TEST(LayeredCostmap, InvalidOptionsAreInputErrorsNamingTheRule) {
  LayeredCostmapOptions o;
  o.resolution_m = 0.0;
  EXPECT_NE(testing::InputErrorOf([&] { LayeredCostmap map(o, std::nullopt); }).find("resolution"), std::string::npos);
  LayeredCostmapOptions p;
  p.lidar.update.min_log_odds = 0.5;
  EXPECT_THROW(LayeredCostmap(p, std::nullopt), Error);
  LayeredCostmapOptions q;
  q.camera.min_obstacle_height_m = 2.0;
  EXPECT_THROW(LayeredCostmap(q, std::nullopt), Error);
  EXPECT_THROW(LayeredCostmap(LayeredCostmapOptions{}, io::OccupancyGrid{}), Error);
  // Clearing shorter than marking would leave cells nothing can clear.
  LayeredCostmapOptions c;
  c.camera.max_clear_range_m = 4.0;
  c.camera.max_mark_range_m = 6.0;
  EXPECT_NE(testing::InputErrorOf([&] { LayeredCostmap map(c, std::nullopt); }).find("max_clear_range_m"),
            std::string::npos);
}

}  // namespace
}  // namespace fusion::costmap
