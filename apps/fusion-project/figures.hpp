#pragma once
// fusion-project's figures (issue 18 item 6), drawn with io::Plot from what the tool computed:
//   OUT/virtual_scan.png   each camera's depth frame of one scan instant, the pixels inside the
//                          height band in colour, the rest grey, and the pixel that sets each beam
//                          of camera_scan (one panel per camera, a depth colour bar)
//   OUT/virtual_scan.json  per camera: how many camera_scan beams its pixels set, the frame's time
//   OUT/scan_polar.png     laser, camera_scan and fused_scan of the same instant, top view of the
//                          laser frame with range rings and bearings
//   OUT/scan_polar.csv     those three scans, beam by beam
//   OUT/costmap/final/layers.png   (--costmap) the static, LiDAR, camera and fused layers side by
//                          side on metric axes, read back from the maps written beside it
#include <filesystem>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "fusion/core/time.hpp"
#include "fusion/project/projection.hpp"
#include "fusion/project/rig_cameras.hpp"

namespace fusion::apps {

struct FigureCamera {
  const project::DepthCamera* camera = nullptr;
  cv::Mat depth;                                  ///< its 16-bit frame used at the instant; empty: none
  TimeNs frame_t_ns = 0;                          ///< that frame's timestamp
  Isometry3 T_cam_laser = Isometry3::Identity();  ///< laser frame -> the camera's optical frame
};

struct ScanFigureInput {
  TimeNs t_ns = 0;   ///< the instant (a laser scan's timestamp, or a depth frame's)
  double t_s = 0.0;  ///< seconds since the log's first instant, for the titles
  std::string laser_frame;
  std::optional<std::string> laser_stream;  ///< the laser projected onto (none: no laser ranges)
  project::ScanGrid grid;
  std::vector<float> laser_m, camera_m, fused_m;  ///< per beam; non-finite = no return
  std::vector<FigureCamera> cameras;
  project::ProjectionOptions options;  ///< the tool's, to re-project the frames as the scan did
};

/// Writes OUT/virtual_scan.png, OUT/scan_polar.png and OUT/scan_polar.csv (see the header).
void WriteScanFigures(const ScanFigureInput& in, const std::filesystem::path& out_dir);

/// Writes OUT/costmap/final/layers.png from {static,lidar,camera}_cost.yaml and fused.yaml there.
void WriteLayersFigure(const std::filesystem::path& final_dir);

}  // namespace fusion::apps
