#pragma once
// ROS map_server maps: map.yaml (image, resolution, origin, negate, occupied_thresh,
// free_thresh, optional mode) + a PGM/PNG image.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "fusion/core/types.hpp"

namespace fusion::io {

enum class MapMode { kTrinary, kScale, kRaw };

/// An occupancy grid as map_server interprets it. Cell (col, row) with row 0 at the *bottom*
/// (y = origin.y), as nav_msgs/OccupancyGrid; the PGM's first image row is the top.
struct OccupancyGrid {
  int width = 0;                 ///< cells
  int height = 0;                ///< cells
  double resolution_m = 0.05;    ///< metres per cell
  Pose2 origin;                  ///< pose of cell (0,0)'s lower-left corner in the map frame
  /// Occupancy per cell, row-major from the bottom row: -1 unknown, 0..100 percent.
  std::vector<std::int8_t> data;

  std::int8_t at(int col, int row) const { return data[static_cast<size_t>(row) * width + col]; }
  bool Contains(int col, int row) const { return col >= 0 && row >= 0 && col < width && row < height; }
  /// Cell of a map-frame point (floor); may lie outside the grid.
  Eigen::Vector2i CellOf(const Vec2& p_map) const;
  /// Map-frame centre of a cell.
  Vec2 CellCenter(int col, int row) const;
};

/// The YAML parameters of a map_server map.
struct MapMetadata {
  std::string image;             ///< as written in the YAML (relative to it)
  double resolution_m = 0.05;    ///< metres per cell, in [kMinResolutionM, kMaxResolutionM]
  Pose2 origin;                  ///< finite
  /// The range of resolution ReadMap accepts: a millimetre to 100 m a cell.
  static constexpr double kMinResolutionM = 1e-3, kMaxResolutionM = 100.0;
  bool negate = false;
  double occupied_thresh = 0.65;
  double free_thresh = 0.196;
  MapMode mode = MapMode::kTrinary;
};

/// Reads map.yaml and its image the way ROS 1 map_server does (p = (255 - v) / 255, or v / 255
/// with negate, v the mean of the colour channels; occupied above occupied_thresh, free below
/// free_thresh, else unknown; scale mode maps values between the thresholds to 1..99 and reads a
/// transparent pixel (alpha 0) as unknown; in trinary mode an alpha channel is averaged in, as
/// map_server does; raw mode as in map_server). Errors (kInvalidInput) name the YAML file and
/// key, or the image.
OccupancyGrid ReadMap(const std::filesystem::path& yaml_path, MapMetadata* metadata = nullptr);

/// Writes `<stem>.yaml` + `<stem>.pgm` with exactly map_server's keys. The PGM pixel of a cell is
/// given by the caller (`pixels`, row-major from the *bottom* row like OccupancyGrid::data), so
/// layers can be written as 255 - cost. Atomic (temporary names, then rename).
void WriteMapImage(const std::filesystem::path& yaml_path, int width, int height,
                   const std::vector<std::uint8_t>& pixels_bottom_up, const MapMetadata& metadata);
/// Writes `<stem>.yaml` + `<stem>.png` in map_server's `mode: scale`: an RGBA PNG whose three
/// colour channels are `pixels` where `known` is nonzero (alpha 255) and mid-grey 127 with alpha 0
/// elsewhere: map_server's unknown in scale mode, which it tests only between the thresholds (a
/// PGM cannot say it). `metadata.mode` must be kScale; the thresholds must bracket 127.
void WriteScaleMapImage(const std::filesystem::path& yaml_path, int width, int height,
                        const std::vector<std::uint8_t>& pixels_bottom_up,
                        const std::vector<std::uint8_t>& known_bottom_up, const MapMetadata& metadata);
/// Writes an OccupancyGrid in trinary form: 0 occupied (100), 254 free (0), 205 unknown (-1).
void WriteMap(const std::filesystem::path& yaml_path, const OccupancyGrid& grid);

}  // namespace fusion::io
