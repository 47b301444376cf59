#pragma once
// The layers of a LayeredCostmap as ROS map_server maps and as a colour figure.
//
// Files (the same origin and resolution for all, in the frame of the poses; a point p of that
// frame is the cell floor((p - origin) / resolution) of every layer):
//   {static,lidar,camera,fused}.{yaml,pgm}  trinary maps that ROS map_server (and so rviz, and
//       io::ReadMap) reads exactly as each layer means it: pixel 0 occupied (100), 254 free (0),
//       205 unknown (-1), with map_server's default thresholds (occupied_thresh 0.65,
//       free_thresh 0.196). Occupied: cost >= 128 (the paper's obstacle threshold); free: a
//       sensor layer's observed cell below 128, a static cell of cost 0 (the fused rule needs
//       static 0); unknown: never observed, outside the static map, or a static cost 1..127.
//   {static,lidar,camera}_cost.{yaml,png}  the costs themselves, in map_server's `mode: scale`:
//       an RGBA PNG, colour 255 - cost, alpha 0 where the layer knows nothing (map_server's
//       unknown in scale mode), thresholds free 0.5/255, occupied 254.5/255, so map_server reads
//       cost 0 as 0, cost 255 as 100 and cost c in 1..254 as int(1 + 98 (c - 0.5) / 254).
// YAML: exactly map_server's keys (image, resolution, origin, negate: 0, occupied_thresh,
// free_thresh, and mode: scale for the cost files).
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "fusion/core/types.hpp"
#include "fusion/costmap/layered_costmap.hpp"
#include "fusion/io/map.hpp"

namespace fusion::costmap {

/// Pixels of the trinary maps (map_saver's convention).
constexpr std::uint8_t kPixelUnknown = 205;
constexpr std::uint8_t kPixelFree = 254;
constexpr std::uint8_t kPixelOccupied = 0;
constexpr double kLayerOccupiedThresh = 0.65;  ///< map_server's default
constexpr double kLayerFreeThresh = 0.196;     ///< map_server's default
/// Thresholds of the `mode: scale` cost files: half a pixel level inside 0 and 255.
constexpr double kCostFreeThresh = 0.5 / 255.0;
constexpr double kCostOccupiedThresh = 254.5 / 255.0;

enum class Layer { kStatic, kLidar, kCamera, kFused };
/// "static" | "lidar" | "camera" | "fused": the file stems.
std::string ToString(Layer layer);

/// The bottom-up pixels and the YAML metadata of one layer's trinary map, as WriteLayerMaps
/// writes them.
std::vector<std::uint8_t> LayerPixels(const LayeredCostmap& costmap, Layer layer);
io::MapMetadata LayerMetadata(const GridGeometry& geometry, Layer layer);

/// A layer's costs for its `mode: scale` file: pixel 255 - cost and whether the cell is known
/// (observed / in the static map). Not for kFused (it has states, not costs).
struct LayerCosts {
  std::vector<std::uint8_t> pixels;  ///< bottom-up, 255 - cost
  std::vector<std::uint8_t> known;   ///< bottom-up, 1 known, 0 unknown
};
LayerCosts LayerCostPixels(const LayeredCostmap& costmap, Layer layer);
io::MapMetadata LayerCostMetadata(const GridGeometry& geometry, Layer layer);

/// Writes `dir/{static,lidar,camera,fused}.{yaml,pgm}` and `dir/{static,lidar,camera}_cost.{yaml,png}`
/// (dir is created). Each file is atomic.
void WriteLayerMaps(const LayeredCostmap& costmap, const std::filesystem::path& dir);

struct RenderOptions {
  int max_side_px = 1000;  ///< pixels; cells are drawn as squares of an integer number of pixels, the image no larger than this (at least 1 pixel a cell)
  double robot_radius_m = 0.25;  ///< metres; radius of the robot's disc at the last pose
  /// The robot's polygonal footprint in base_link (x forward, y left), metres: drawn at the last
  /// pose instead of the disc (empty: the disc; else >= 3 vertices).
  std::vector<Vec2> robot_polygon_m;
  void Validate() const;
};

/// A BGR figure of every layer in the paper's colours: static obstacles black, LiDAR obstacles
/// green, camera obstacles red (both sensors: yellow), free white, unknown grey; the robot's path
/// (pose frame) in blue with the robot at its last pose, and a legend. North (+y) is up.
cv::Mat RenderLayers(const LayeredCostmap& costmap, const std::vector<Pose2>& path_map_base,
                     const RenderOptions& options = {});

}  // namespace fusion::costmap
