#pragma once
// The layers of a LayeredCostmap as ROS map_server maps and as a colour figure.
//
// Files (one YAML + PGM per layer, the same origin and resolution for all four, in the frame of
// the poses; a point p of that frame is the cell floor((p - origin) / resolution) of every layer):
//   static.{yaml,pgm}  pixel = 255 - cost: 255 free, 0 occupied, 205 unknown (not in the map)
//   lidar.{yaml,pgm}   pixel = 255 - cost for observed cells; 205 for never-observed cells
//   camera.{yaml,pgm}  (an observed cost of exactly 50 is written as 51 to stay distinct from 205)
//   fused.{yaml,pgm}   trinary: 0 occupied, 254 free, 205 unknown
// YAML: image, resolution, origin, negate: 0, occupied_thresh, free_thresh (map_server's keys).
// The layers use occupied_thresh 0.5, so map_server (trinary) reads a cell occupied exactly when
// cost >= 128, the paper's obstacle threshold, and free_thresh 0.196, so 205 reads unknown;
// fused uses map_server's defaults 0.65 / 0.196.
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "fusion/core/types.hpp"
#include "fusion/costmap/layered_costmap.hpp"
#include "fusion/io/map.hpp"

namespace fusion::costmap {

/// Pixel of an unknown cell in the written maps (map_server's convention).
constexpr std::uint8_t kPixelUnknown = 205;
constexpr double kLayerOccupiedThresh = 0.5;
constexpr double kLayerFreeThresh = 0.196;

enum class Layer { kStatic, kLidar, kCamera, kFused };
/// "static" | "lidar" | "camera" | "fused": the file stems.
std::string ToString(Layer layer);

/// The bottom-up pixels and the YAML metadata of one layer, as written by WriteLayerMaps.
std::vector<std::uint8_t> LayerPixels(const LayeredCostmap& costmap, Layer layer);
io::MapMetadata LayerMetadata(const GridGeometry& geometry, Layer layer);

/// Writes `dir/{static,lidar,camera,fused}.{yaml,pgm}` (dir is created). Each file is atomic.
void WriteLayerMaps(const LayeredCostmap& costmap, const std::filesystem::path& dir);

struct RenderOptions {
  int max_side_px = 1000;  ///< pixels; cells are drawn as squares of an integer number of pixels, the image no larger than this (at least 1 pixel a cell)
  double robot_radius_m = 0.25;  ///< metres; radius of the robot's disc at the last pose
  void Validate() const;
};

/// A BGR figure of every layer in the paper's colours: static obstacles black, LiDAR obstacles
/// green, camera obstacles red (both sensors: yellow), free white, unknown grey; the robot's path
/// (pose frame) in blue with the robot at its last pose, and a legend. North (+y) is up.
cv::Mat RenderLayers(const LayeredCostmap& costmap, const std::vector<Pose2>& path_map_base,
                     const RenderOptions& options = {});

}  // namespace fusion::costmap
