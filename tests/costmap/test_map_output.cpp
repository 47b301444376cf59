// Layers written as map_server maps are read back by io::ReadMap with the same meaning; the real
// maps of datasets/maps load as static layers.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <opencv2/imgcodecs.hpp>
#include <set>

#include "common/map_server_rule.hpp"
#include "common/test_paths.hpp"
#include "costmap/analytic.hpp"
#include "fusion/core/error.hpp"
#include "fusion/costmap/layered_costmap.hpp"
#include "fusion/costmap/map_output.hpp"
#include "fusion/io/map.hpp"

namespace fusion::costmap {
namespace {

// A costmap with every kind of cell: a static map with walls and unknown, LiDAR and camera obstacles.
LayeredCostmap MixedCostmap() {
  io::OccupancyGrid m;
  m.width = 120;
  m.height = 90;
  m.resolution_m = 0.05;
  m.origin = Pose2{-3.0, -2.0, 0.0};
  m.data.assign(m.width * m.height, 0);
  for (int r = 0; r < m.height; ++r)
    for (int c = 0; c < m.width; ++c) {
      if (r < 2 || c < 2) m.data[r * m.width + c] = 100;
      if (r > 80) m.data[r * m.width + c] = -1;
    }
  LayeredCostmap map(LayeredCostmapOptions{}, m);
  test::PlanarScene scene;
  scene.discs.push_back({{1.0, 0.5}, 0.2});
  scene.discs.push_back({{-1.0, -1.0}, 0.3});
  const io::ScanRecord scan = test::AnalyticScan(scene, Pose2{}, 1081, DegToRad(270.0), 2.5);
  const Points3f pts = test::AnalyticCameraPoints(scene, Pose2{}, DegToRad(87.0), 4.0);
  CostmapUpdateInput in;
  in.scans.push_back({Isometry3::Identity(), &scan});
  in.cameras.push_back({test::LevelCamera(Pose2{}, 0.2), DegToRad(87.0), &pts});
  map.Update(in);
  return map;
}

using fusion::test::MapServerValue;
using fusion::test::MapServerYaml;
using fusion::test::ReadYamlAsMapServer;

TEST(MapOutput, MapServerReadsEachLayerExactlyAsItMeans) {
  const LayeredCostmap map = MixedCostmap();
  const auto dir = fusion::test::ScratchDir();
  WriteLayerMaps(map, dir);
  const GridGeometry& g = map.geometry();
  int seen[4][3] = {};  // per layer: occupied, free, unknown
  for (Layer layer : {Layer::kStatic, Layer::kLidar, Layer::kCamera, Layer::kFused}) {
    const std::string stem = ToString(layer);
    const YAML::Node y = YAML::LoadFile((dir / (stem + ".yaml")).string());
    std::set<std::string> keys;
    for (const auto& kv : y) keys.insert(kv.first.as<std::string>());
    const std::set<std::string> expected{"image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh"};
    EXPECT_EQ(keys, expected) << stem;
    const MapServerYaml ms = ReadYamlAsMapServer(dir / (stem + ".yaml"));
    EXPECT_EQ(ms.image, stem + ".pgm");
    const cv::Mat pgm = cv::imread((dir / ms.image).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(pgm.type(), CV_8UC1);
    ASSERT_EQ(pgm.cols, g.width);
    ASSERT_EQ(pgm.rows, g.height);
    const io::OccupancyGrid ours = io::ReadMap(dir / (stem + ".yaml"));
    for (int r = 0; r < g.height; ++r)
      for (int c = 0; c < g.width; ++c) {
        const int v = MapServerValue(pgm, g.height - 1 - r, c, ms);  // image row 0 is the top
        int want = -1;
        switch (layer) {
          case Layer::kStatic:
            if (map.static_known().at(c, r))
              want = map.static_cost().at(c, r) >= kCostObstacleThreshold ? 100 : (map.static_cost().at(c, r) == 0 ? 0 : -1);
            break;
          case Layer::kLidar:
          case Layer::kCamera: {
            const SensorLayer& s = layer == Layer::kLidar ? map.lidar() : map.camera();
            if (s.observed.at(c, r)) want = s.cost.at(c, r) >= kCostObstacleThreshold ? 100 : 0;
            break;
          }
          case Layer::kFused: {
            const CellState f = map.fused().at(c, r);
            want = f == CellState::kOccupied ? 100 : (f == CellState::kFree ? 0 : -1);
            break;
          }
        }
        ASSERT_EQ(v, want) << stem << " cell " << c << "," << r;
        ASSERT_EQ(ours.at(c, r), v) << stem << ": io::ReadMap differs from map_server";
        ++seen[static_cast<int>(layer)][v == 100 ? 0 : (v == 0 ? 1 : 2)];
      }
  }
  // Every layer has occupied, free (observed) and unknown cells: none of the three is empty.
  for (int k = 0; k < 4; ++k)
    for (int kind = 0; kind < 3; ++kind) EXPECT_GT(seen[k][kind], 0) << "layer " << k << " kind " << kind;
}

TEST(MapOutput, ScaleFilesCarryTheCostsAsMapServerReadsThem) {
  const LayeredCostmap map = MixedCostmap();
  const auto dir = fusion::test::ScratchDir();
  WriteLayerMaps(map, dir);
  const GridGeometry& g = map.geometry();
  EXPECT_FALSE(std::filesystem::exists(dir / "fused_cost.yaml"));
  for (Layer layer : {Layer::kStatic, Layer::kLidar, Layer::kCamera}) {
    const std::string stem = ToString(layer) + "_cost";
    const MapServerYaml ms = ReadYamlAsMapServer(dir / (stem + ".yaml"));
    ASSERT_TRUE(ms.scale) << stem;
    EXPECT_EQ(ms.image, stem + ".png");
    const cv::Mat png = cv::imread((dir / ms.image).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(png.type(), CV_8UC4) << stem;  // SDL loads it as RGBA too
    const io::OccupancyGrid ours = io::ReadMap(dir / (stem + ".yaml"));
    std::set<int> intermediate;
    for (int r = 0; r < g.height; ++r)
      for (int c = 0; c < g.width; ++c) {
        const bool known = layer == Layer::kStatic ? map.static_known().at(c, r)
                                                   : (layer == Layer::kLidar ? map.lidar() : map.camera()).observed.at(c, r);
        const int cost = layer == Layer::kStatic ? map.static_cost().at(c, r)
                                                 : (layer == Layer::kLidar ? map.lidar() : map.camera()).cost.at(c, r);
        const int v = MapServerValue(png, g.height - 1 - r, c, ms);
        // The documented reading: unknown -1, cost 0 -> 0, 255 -> 100, else int(1 + 98 (c - 0.5) / 254).
        const int want = !known ? -1 : (cost == 0 ? 0 : (cost == 255 ? 100 : static_cast<int>(1 + 98 * (cost - 0.5) / 254)));
        ASSERT_EQ(v, want) << stem << " cell " << c << "," << r << " cost " << cost;
        ASSERT_EQ(ours.at(c, r), v) << stem << ": io::ReadMap differs from map_server";
        if (v > 0 && v < 100) intermediate.insert(v);
      }
    if (layer != Layer::kStatic) {
      EXPECT_FALSE(intermediate.empty()) << stem << ": the sensor layers hold costs between 0 and 255";
    }
  }
}

TEST(MapOutput, RenderShowsLayersInThePapersColours) {
  const LayeredCostmap map = MixedCostmap();
  const std::vector<Pose2> path{{-1.0, 0.0, 0.0}, {-0.5, 0.1, 0.2}, {0.0, 0.0, 0.0}};
  const cv::Mat img = RenderLayers(map, path);
  ASSERT_EQ(img.type(), CV_8UC3);
  const GridGeometry& g = map.geometry();
  const int scale = img.cols / g.width;
  ASSERT_GE(scale, 1);
  const auto pixel = [&](const Vec2& p) {
    const auto c = g.CellOf(p);
    return img.at<cv::Vec3b>((g.height - 1 - c.y()) * scale, c.x() * scale);
  };
  EXPECT_EQ(pixel({-2.97, 0.0}), cv::Vec3b(0, 0, 0));  // static wall: black
  // The disc at (1, 0.5): seen by both sensors at its front; the LiDAR green / camera red / both.
  const cv::Vec3b front = pixel({0.81, 0.5});
  EXPECT_EQ(front[0], 0);
  EXPECT_TRUE(front[1] > 100 || front[2] > 100);
}

// A polygonal robot (the Jackal) is drawn as its polygon at the last pose, not as a disc.
TEST(MapOutput, RenderDrawsAPolygonRobotAsItsPolygon) {
  const LayeredCostmap map = MixedCostmap();
  const std::vector<Pose2> path{{-0.5, -2.0, kPi / 2}, {-0.5, -1.0, kPi / 2}};  // from below, facing +y
  RenderOptions o;
  o.robot_radius_m = 0.5;
  o.robot_polygon_m = {{0.5, 0.1}, {-0.5, 0.1}, {-0.5, -0.1}, {0.5, -0.1}};  // 1.0 x 0.2 m, long along x
  const cv::Mat poly = RenderLayers(map, path, o);
  o.robot_polygon_m.clear();
  const cv::Mat disc = RenderLayers(map, path, o);
  const GridGeometry& g = map.geometry();
  const int scale = poly.cols / g.width;
  const auto blue = [&](const cv::Mat& img, const Vec2& p) {
    const Vec2 u = (p - g.origin_m) / g.resolution_m * scale;
    const cv::Vec3b v = img.at<cv::Vec3b>(static_cast<int>(std::lround(g.height * scale - u.y())),
                                          static_cast<int>(std::lround(u.x())));
    return v[0] > 150 && v[1] < 140 && v[2] < 60;  // the path's blue (200, 90, 0)
  };
  // Facing +y, the polygon's long side runs from y = -1.5 to -0.5 at x = -0.6 and -0.4.
  EXPECT_TRUE(blue(poly, {-0.6, -1.25}));
  EXPECT_TRUE(blue(poly, {-0.4, -0.75}));
  EXPECT_FALSE(blue(disc, {-0.6, -1.25}));  // inside the disc: nothing drawn there
  EXPECT_TRUE(blue(disc, {-1.0, -1.0}));    // the disc's rim, 0.5 m to the side (off the path)
  EXPECT_FALSE(blue(poly, {-1.0, -1.0}));   // ... where the polygon draws nothing
  o.robot_polygon_m = {{0.5, 0.1}, {-0.5, 0.1}};
  try {
    RenderLayers(map, path, o);
    ADD_FAILURE() << "a 2-vertex polygon was drawn";
  } catch (const fusion::Error& e) {
    EXPECT_EQ(e.code(), fusion::ExitCode::kInvalidInput);
  }
}

TEST(MapOutput, RealMapsLoadAsStaticLayers) {
  const auto dir = fusion::test::DatasetsDir() / "maps";
  for (const auto& yaml : {dir / "willow-2010-02-18-0.10.yaml", dir / "depot.yaml"}) {
    const io::OccupancyGrid m = io::ReadMap(yaml);
    LayeredCostmapOptions o;
    o.resolution_m = m.resolution_m;  // the map's own resolution: one costmap cell per map cell
    const LayeredCostmap map(o, m);
    ASSERT_EQ(map.geometry().width, m.width) << yaml;
    ASSERT_EQ(map.geometry().height, m.height) << yaml;
    EXPECT_NEAR(map.geometry().origin_m.x(), m.origin.x, 1e-9);
    int map_occ = 0, map_known = 0, occ = 0, known = 0;
    for (int r = 0; r < m.height; ++r)
      for (int c = 0; c < m.width; ++c) {
        const int v = m.at(c, r);
        map_occ += v >= 50;
        map_known += v >= 0;
        ASSERT_EQ(map.static_known().at(c, r) != 0, v >= 0) << yaml << " " << c << "," << r;
        ASSERT_EQ(map.static_cost().at(c, r) == kCostOccupied, v >= 50);
        occ += map.fused().at(c, r) == CellState::kOccupied;
        known += map.fused().at(c, r) != CellState::kUnknown;
      }
    EXPECT_GT(map_occ, 300) << yaml;  // willow_2010 is a grey probability map: 544 cells above 0.65
    EXPECT_EQ(occ, map_occ) << yaml;
    EXPECT_EQ(known, map_known) << yaml;
    // At the default 5 cm a 10 cm map keeps every wall: each occupied map cell covers 4 occupied cells.
    LayeredCostmap fine(LayeredCostmapOptions{}, m);
    int fine_occ = 0;
    for (auto s : fine.fused().cells) fine_occ += s == CellState::kOccupied;
    const double cells_per_map_cell = std::pow(m.resolution_m / 0.05, 2);
    EXPECT_NEAR(fine_occ, map_occ * cells_per_map_cell, 1e-6 + map_occ * cells_per_map_cell * 0.001) << yaml;
  }
}

}  // namespace
}  // namespace fusion::costmap
