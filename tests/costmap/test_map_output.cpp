// Layers written as map_server maps are read back by io::ReadMap with the same meaning; the real
// maps of datasets/maps load as static layers.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <opencv2/imgcodecs.hpp>

#include <set>

#include "common/test_paths.hpp"
#include "costmap/analytic.hpp"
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

TEST(MapOutput, LayersReadBackWithTheirMeaningAndMapServerKeys) {
  const LayeredCostmap map = MixedCostmap();
  const auto dir = fusion::test::ScratchDir();
  WriteLayerMaps(map, dir);
  const GridGeometry& g = map.geometry();
  int occupied_seen[4] = {0, 0, 0, 0};
  for (Layer layer : {Layer::kStatic, Layer::kLidar, Layer::kCamera, Layer::kFused}) {
    const std::string stem = ToString(layer);
    // Exactly map_server's keys.
    const YAML::Node y = YAML::LoadFile((dir / (stem + ".yaml")).string());
    std::set<std::string> keys;
    for (const auto& kv : y) keys.insert(kv.first.as<std::string>());
    const std::set<std::string> expected{"image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh"};
    EXPECT_EQ(keys, expected) << stem;
    EXPECT_EQ(y["image"].as<std::string>(), stem + ".pgm");
    EXPECT_EQ(y["negate"].as<int>(), 0);

    io::MapMetadata md;
    const io::OccupancyGrid back = io::ReadMap(dir / (stem + ".yaml"), &md);
    ASSERT_EQ(back.width, g.width);
    ASSERT_EQ(back.height, g.height);
    EXPECT_DOUBLE_EQ(back.resolution_m, g.resolution_m);
    EXPECT_NEAR(back.origin.x, g.origin_m.x(), 1e-9);
    EXPECT_NEAR(back.origin.y, g.origin_m.y(), 1e-9);
    // The raw pixels (top row first in the file) are 255 - cost.
    const cv::Mat pgm = cv::imread((dir / (stem + ".pgm")).string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(pgm.type(), CV_8UC1);
    for (int r = 0; r < g.height; ++r)
      for (int c = 0; c < g.width; ++c) {
        const int px = pgm.at<std::uint8_t>(g.height - 1 - r, c);
        const int v = back.at(c, r);
        switch (layer) {
          case Layer::kStatic:
            ASSERT_EQ(px, map.static_known().at(c, r) ? 255 - map.static_cost().at(c, r) : kPixelUnknown);
            ASSERT_EQ(v, !map.static_known().at(c, r) ? -1 : (map.static_cost().at(c, r) ? 100 : 0));
            break;
          case Layer::kLidar:
          case Layer::kCamera: {
            const SensorLayer& s = layer == Layer::kLidar ? map.lidar() : map.camera();
            if (!s.observed.at(c, r)) {
              ASSERT_EQ(px, kPixelUnknown);
            } else if (s.cost.at(c, r) != 50) {
              ASSERT_EQ(px, 255 - s.cost.at(c, r));
            }
            // map_server (trinary, occupied_thresh 0.5) reads occupied exactly at cost >= 128.
            ASSERT_EQ(v == 100, s.observed.at(c, r) && s.cost.at(c, r) >= kCostObstacleThreshold) << stem;
            break;
          }
          case Layer::kFused: {
            const CellState f = map.fused().at(c, r);
            ASSERT_EQ(px, f == CellState::kOccupied ? 0 : (f == CellState::kFree ? 254 : 205));
            ASSERT_EQ(v, f == CellState::kOccupied ? 100 : (f == CellState::kFree ? 0 : -1));
            break;
          }
        }
        occupied_seen[static_cast<int>(layer)] += v == 100;
      }
  }
  for (int k = 0; k < 4; ++k) EXPECT_GT(occupied_seen[k], 0) << k;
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
