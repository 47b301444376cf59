#pragma once
// The baseline a PCL user would write for depth-to-scan (what BM_ProjectDepthFramePcl times and
// what test_project_pcl checks our projection against): a pcl::PointCloud of the depth image's
// valid pixels (K^-1, range band), pcl::transformPointCloud into base_link, pcl::PassThrough on z for the
// height band, pcl::transformPointCloud into the laser frame, then std::atan2 / std::hypot
// binning with the nearest point per beam. As a node would hold it: the clouds, the filter and
// the ranges are members reused from frame to frame (no allocation after the first frame of a
// size). PCL stays behind this header (it compiles slowly).
#include <memory>
#include <vector>

#include "fusion/core/camera.hpp"
#include "fusion/project/projection.hpp"

namespace fusion::bench {

struct PclBaselineOptions {
  double min_height_m = 0.05;  ///< z in base_link (m)
  double max_height_m = 1.2;   ///< z in base_link (m)
  double range_min_m = 0.2;    ///< depth along the camera's z (m)
  double range_max_m = 6.0;    ///< depth along the camera's z (m)
};

/// The PCL pipeline with its buffers kept across frames. Pinhole only (the baseline ignores
/// distortion, as pcl::io's OpenNI/RealSense grabbers do for rectified depth).
class PclDepthToScan {
 public:
  explicit PclDepthToScan(const PclBaselineOptions& options = {});
  ~PclDepthToScan();
  PclDepthToScan(const PclDepthToScan&) = delete;
  PclDepthToScan& operator=(const PclDepthToScan&) = delete;

  /// Ranges per beam of `grid` (+inf: none); valid until the next call.
  const std::vector<float>& Project(const DepthImageView& depth, const CameraModel& camera, const Isometry3& T_base_cam,
                                    const Isometry3& T_base_laser, const project::ScanGrid& grid);

 private:
  struct Clouds;
  PclBaselineOptions options_;
  std::unique_ptr<Clouds> clouds_;
  std::vector<float> ranges_;
};

/// One frame through a fresh PclDepthToScan (tests).
std::vector<float> ProjectDepthFramePcl(const DepthImageView& depth, const CameraModel& camera,
                                        const Isometry3& T_base_cam, const Isometry3& T_base_laser,
                                        const project::ScanGrid& grid, const PclBaselineOptions& options);

}  // namespace fusion::bench
