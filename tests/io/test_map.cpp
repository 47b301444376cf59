// map_server maps: the real Willow Garage and Nav2 depot maps, both negate values, scale mode,
// and a write-read round trip with exactly map_server's keys.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "common/test_paths.hpp"
#include "fusion/core/error.hpp"
#include "fusion/io/map.hpp"

namespace fusion::io {
namespace {
namespace fs = std::filesystem;

const fs::path kWillow = test::DatasetsDir() / "maps" / "willow-2010-02-18-0.10.yaml";

// Counts of (occupied, free, unknown) cells.
std::array<size_t, 3> Census(const OccupancyGrid& g) {
  std::array<size_t, 3> c{0, 0, 0};
  for (int8_t v : g.data) c[v == 100 ? 0 : (v == 0 ? 1 : 2)]++;
  return c;
}

TEST(Map, ReadsTheRealWillowMapAsMapServerDoes) {
  MapMetadata md;
  const OccupancyGrid g = ReadMap(kWillow, &md);
  const cv::Mat img = cv::imread(kWillow.parent_path().string() + "/willow-2010-02-18-0.10.pgm", cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(g.width, img.cols);
  EXPECT_EQ(g.height, img.rows);
  EXPECT_EQ(g.resolution_m, 0.1);
  EXPECT_FALSE(md.negate);
  // Independent re-computation of map_server's rule on the raw pixels, with the row flip.
  size_t mismatches = 0;
  for (int row = 0; row < g.height; ++row)
    for (int col = 0; col < g.width; ++col) {
      const int v = img.at<uint8_t>(g.height - 1 - row, col);
      const double occ = (255.0 - v) / 255.0;
      const int8_t expected = occ > 0.65 ? 100 : (occ < 0.196 ? 0 : -1);
      mismatches += g.at(col, row) != expected;
    }
  EXPECT_EQ(mismatches, 0u);
  const auto c = Census(g);
  EXPECT_GT(c[0], 300u);  // walls (the GIMP-cleaned map keeps few pure-black cells)
  EXPECT_GT(c[1], 80000u);  // 88,758 pixels are 254 (free)
}

TEST(Map, NegateInvertsOccupancy) {
  const fs::path dir = test::ScratchDir();
  fs::copy_file(kWillow.parent_path() / "willow-2010-02-18-0.10.pgm", dir / "w.pgm");
  std::ofstream(dir / "neg.yaml") << "image: w.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 1\n"
                                     "occupied_thresh: 0.65\nfree_thresh: 0.196\n";
  const OccupancyGrid plain = ReadMap(kWillow);
  const OccupancyGrid neg = ReadMap(dir / "neg.yaml");
  const cv::Mat img = cv::imread((dir / "w.pgm").string(), cv::IMREAD_GRAYSCALE);
  size_t mismatches = 0;
  for (int row = 0; row < neg.height; ++row)
    for (int col = 0; col < neg.width; ++col) {
      const int v = 255 - img.at<uint8_t>(neg.height - 1 - row, col);
      const double occ = (255.0 - v) / 255.0;
      mismatches += neg.at(col, row) != (occ > 0.65 ? 100 : (occ < 0.196 ? 0 : -1));
    }
  EXPECT_EQ(mismatches, 0u);
  // Every cell that was free (white) is occupied under negate.
  for (size_t i = 0; i < plain.data.size(); ++i) {
    if (plain.data[i] == 0) { ASSERT_EQ(neg.data[i], 100) << i; }
  }
}

TEST(Map, ScaleModeAndTrinaryDepot) {
  const OccupancyGrid depot = ReadMap(test::DatasetsDir() / "maps" / "depot.yaml");
  EXPECT_GT(Census(depot)[0], 100u);
  MapMetadata md;
  const OccupancyGrid speed = ReadMap(test::DatasetsDir() / "maps" / "depot_speed.yaml", &md);
  EXPECT_EQ(md.mode, MapMode::kScale);
  bool intermediate = false;
  for (int8_t v : speed.data) intermediate |= v > 0 && v < 100;
  EXPECT_TRUE(intermediate) << "scale mode keeps intermediate values";
}

TEST(Map, WriteReadRoundTripWithMapServerKeys) {
  OccupancyGrid g;
  g.width = 7;
  g.height = 5;
  g.resolution_m = 0.05;
  g.origin = {-1.25, 3.5, 0.0};
  g.data.assign(35, 0);
  g.data[0] = 100;               // bottom-left
  g.data[34] = -1;               // top-right
  g.data[2 * 7 + 3] = 100;
  const fs::path y = test::ScratchDir() / "fused.yaml";
  WriteMap(y, g);
  const OccupancyGrid back = ReadMap(y);
  EXPECT_EQ(back.data, g.data);
  EXPECT_EQ(back.origin.x, -1.25);
  EXPECT_EQ(back.origin.y, 3.5);
  const YAML::Node node = YAML::LoadFile(y.string());
  std::set<std::string> keys;
  for (const auto& kv : node) keys.insert(kv.first.as<std::string>());
  EXPECT_EQ(keys, (std::set<std::string>{"image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh"}));
  // The PGM's top row is the map's last row.
  const cv::Mat img = cv::imread((y.parent_path() / "fused.pgm").string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(img.at<uint8_t>(4, 0), 0);    // occupied, bottom-left
  EXPECT_EQ(img.at<uint8_t>(0, 6), 205);  // unknown, top-right
  EXPECT_EQ(img.at<uint8_t>(0, 0), 254);  // free
  // Cell lookup of a world point.
  EXPECT_EQ(back.CellOf(back.CellCenter(3, 2)), Eigen::Vector2i(3, 2));
}

TEST(Map, BadKeysAreNamed) {
  const fs::path dir = test::ScratchDir();
  std::ofstream(dir / "m.yaml") << "image: none.pgm\nresolution: fine\norigin: [0, 0, 0]\nnegate: 0\n"
                                   "occupied_thresh: 0.65\nfree_thresh: 0.196\n";
  try {
    ReadMap(dir / "m.yaml");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("m.yaml: resolution"), std::string::npos) << e.what();
  }
  std::ofstream(dir / "m2.yaml") << "image: none.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nnegate: 0\n"
                                    "occupied_thresh: 0.65\nfree_thresh: 0.196\n";
  try {
    ReadMap(dir / "m2.yaml");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("none.pgm: file is missing"), std::string::npos) << e.what();
  }
}

// Issue 20: `resolution: 1e-9` made the costmap paint the static map for ever; a NaN or infinite
// origin gave origin_m = DBL_MAX and a signed overflow. Both are bad input naming the key.
TEST(Map, AbsurdResolutionAndNonFiniteOriginAreNamed) {
  const fs::path dir = test::ScratchDir();
  auto message = [&](const std::string& resolution, const std::string& origin) {
    std::ofstream(dir / "m.yaml") << "image: none.pgm\nresolution: " << resolution << "\norigin: " << origin
                                  << "\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
    try {
      ReadMap(dir / "m.yaml");
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ExitCode::kInvalidInput);
      return std::string(e.what());
    }
    return std::string();
  };
  for (const char* r : {"1e-9", "100000", ".nan", ".inf", "0"})
    EXPECT_NE(message(r, "[0, 0, 0]").find("m.yaml: resolution: must be in [0.001, 100] m"),
              std::string::npos)
        << r;
  for (const char* o : {"[.nan, 0, 0]", "[0, .inf, 0]", "[0, 0, -.inf]"})
    EXPECT_NE(message("0.05", o).find("m.yaml: origin: must be finite"), std::string::npos)
        << o << ": " << message("0.05", o);
  // In range and finite: on to the image.
  EXPECT_NE(message("0.001", "[-1e6, 2, 3]").find("none.pgm: file is missing"), std::string::npos);
  // Thresholds are probabilities.
  std::ofstream(dir / "t.yaml") << "image: none.pgm\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
                                   "occupied_thresh: .nan\nfree_thresh: 0.196\n";
  try {
    ReadMap(dir / "t.yaml");
    ADD_FAILURE() << "a NaN threshold was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("t.yaml: occupied_thresh: must be in [0, 1]"), std::string::npos)
        << e.what();
  }
}

// Issue 20 (sizes read in files): a map image whose header claims far more pixels than the file
// holds is refused before it is decoded (OpenCV allocates the claimed image first), one line
// naming the image; a true PGM of the same kind still reads.
TEST(Map, AnImageHeaderClaimingMoreThanItsFileIsRefused) {
  const fs::path dir = test::ScratchDir();
  const std::string yaml =
      "resolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";
  std::ofstream(dir / "big.yaml") << "image: big.pgm\n" << yaml;
  std::ofstream(dir / "big.pgm", std::ios::binary) << "P5\n# a comment\n30000 30000\n255\n"
                                                   << std::string(1000, '\xfe');
  try {
    ReadMap(dir / "big.yaml");
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kInvalidInput);
    EXPECT_NE(std::string(e.what()).find("big.pgm: the PGM header claims 30000x30000 pixels"),
              std::string::npos)
        << e.what();
  }
  std::ofstream(dir / "ascii.yaml") << "image: ascii.pgm\n" << yaml;
  std::ofstream(dir / "ascii.pgm") << "P2\n40000 40000\n255\n0 0 0 0\n";
  EXPECT_THROW(ReadMap(dir / "ascii.yaml"), Error);
  std::ofstream(dir / "small.yaml") << "image: small.pgm\n" << yaml;
  std::ofstream(dir / "small.pgm", std::ios::binary) << "P5 3 2 255\n" << std::string(6, '\xfe');
  const OccupancyGrid g = ReadMap(dir / "small.yaml");
  EXPECT_EQ(g.width, 3);
  EXPECT_EQ(g.height, 2);
  EXPECT_EQ(g.at(2, 1), 0);
}

}  // namespace
}  // namespace fusion::io
