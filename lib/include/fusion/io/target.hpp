#pragma once
// target.yaml of calibration sets: the contract's independent ArUco markers plus the types the
// project adds. Parsed strictly (unknown keys are errors).
#include <filesystem>
#include <string>
#include <vector>

namespace fusion::io {

enum class TargetType {
  kArucoMarkers,  ///< independent square markers, each its own rigid target (contract)
  kArucoGrid,     ///< cv::aruco::GridBoard: rows x cols markers, marker_length, marker_separation
  kCharuco,       ///< cv::aruco::CharucoBoard: rows x cols squares, square_length, marker_length
  kCheckerboard,  ///< rows x cols inner corners, square_length
  kAprilGrid,     ///< Kalibr aprilgrid: tagRows, tagCols, tagSize, tagSpacing (ratio), codeOffset
};

struct TargetSpec {
  TargetType type = TargetType::kArucoMarkers;
  std::string dictionary = "DICT_6X6_250";  ///< cv::aruco predefined name (or DICT_APRILTAG_*)
  double marker_length_m = 0.0;             ///< markers, grid, charuco, aprilgrid (tagSize)
  std::vector<int> ids;                     ///< aruco_markers: accepted ids (empty: all)
  int rows = 0;                             ///< grid/charuco/checkerboard/aprilgrid
  int cols = 0;
  double square_length_m = 0.0;             ///< charuco, checkerboard
  double marker_separation_m = 0.0;         ///< grid; aprilgrid: tagSize * tagSpacing
  int first_id = 0;                         ///< grid/charuco first marker id; aprilgrid codeOffset
  std::string origin = "target";            ///< the file it was read from, for messages
};

/// Reads target.yaml: either the project's keys (target_type: aruco_markers | aruco_grid |
/// charuco | checkerboard | aprilgrid) or Kalibr's own files (target_type: 'aprilgrid' with
/// tagCols/tagRows/tagSize/tagSpacing, 'checkerboard' with targetCols/targetRows/rowSpacingMeters).
TargetSpec ReadTarget(const std::filesystem::path& path);
TargetSpec ParseTarget(const std::string& yaml_text, const std::string& origin);
std::string ToString(TargetType type);

}  // namespace fusion::io
