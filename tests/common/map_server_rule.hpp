#pragma once
// ROS 1 map_server's rule (navigation/map_server/src/image_loader.cpp, loadMapFromFile),
// re-derived here from its source for tests, independent of io::ReadMap: the mean of the colour
// channels (alpha averaged in too in trinary mode, left out in scale mode),
// occ = (255 - mean) / 255, > occupied_thresh -> 100, < free_thresh -> 0, else trinary -> -1,
// scale -> -1 where alpha is 0 and otherwise (int)(1 + 98 (occ - free) / (occ_th - free)).
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <opencv2/core/mat.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace fusion::test {

struct MapServerYaml {
  std::string image;
  double occupied_thresh = 0, free_thresh = 0;
  bool scale = false;
};

inline MapServerYaml ReadYamlAsMapServer(const std::filesystem::path& yaml) {
  const YAML::Node y = YAML::LoadFile(yaml.string());
  MapServerYaml m;
  m.image = y["image"].as<std::string>();
  m.occupied_thresh = y["occupied_thresh"].as<double>();
  m.free_thresh = y["free_thresh"].as<double>();
  m.scale = y["mode"] && y["mode"].as<std::string>() == "scale";
  EXPECT_EQ(y["negate"].as<int>(), 0);
  return m;
}

/// The OccupancyGrid value map_server gives the pixel at (image_row, col) (image row 0 = top).
inline int MapServerValue(const cv::Mat& img, int image_row, int col, const MapServerYaml& m) {
  const int n = img.channels();
  const std::uint8_t* p = img.ptr<std::uint8_t>(image_row) + static_cast<std::size_t>(col) * n;
  const bool alpha_channel = n == 2 || n == 4;
  const int avg_channels = (!m.scale || !alpha_channel) ? n : n - 1;
  int sum = 0;
  for (int k = 0; k < avg_channels; ++k) sum += p[k];
  const double color_avg = sum / static_cast<double>(avg_channels);
  const int alpha = n == 1 ? 1 : p[n - 1];
  const double occ = (255 - color_avg) / 255.0;
  if (occ > m.occupied_thresh) return 100;
  if (occ < m.free_thresh) return 0;
  if (!m.scale || alpha < 1.0) return -1;
  const double ratio = (occ - m.free_thresh) / (m.occupied_thresh - m.free_thresh);
  return static_cast<int>(1 + 98 * ratio);
}

/// A whole map as map_server loads it: values row-major from the bottom row (OccupancyGrid).
inline std::vector<int> LoadAsMapServer(const std::filesystem::path& yaml, int* width = nullptr, int* height = nullptr) {
  const MapServerYaml m = ReadYamlAsMapServer(yaml);
  const cv::Mat img = cv::imread((yaml.parent_path() / m.image).string(), cv::IMREAD_UNCHANGED);
  std::vector<int> v;
  if (img.empty()) return v;
  v.resize(static_cast<std::size_t>(img.cols) * img.rows);
  for (int r = 0; r < img.rows; ++r)
    for (int c = 0; c < img.cols; ++c) v[static_cast<std::size_t>(r) * img.cols + c] = MapServerValue(img, img.rows - 1 - r, c, m);
  if (width) *width = img.cols;
  if (height) *height = img.rows;
  return v;
}

}  // namespace fusion::test
