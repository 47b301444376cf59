#pragma once
// The baseline a PCL user would write for depth-to-scan (what BM_ProjectDepthFramePcl times and
// what test_project_pcl checks our projection against): an organized pcl::PointCloud from the
// depth image with K^-1, pcl::transformPointCloud into base_link, pcl::PassThrough on z for the
// height band, pcl::transformPointCloud into the laser frame, then std::atan2 / std::hypot
// binning with the nearest point per beam. PCL stays behind this header (it compiles slowly).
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

/// Ranges per beam of `grid` (+inf: none). Pinhole only (the baseline ignores distortion, as
/// pcl::io's OpenNI/RealSense grabbers do for rectified depth).
std::vector<float> ProjectDepthFramePcl(const DepthImageView& depth, const CameraModel& camera,
                                        const Isometry3& T_base_cam, const Isometry3& T_base_laser,
                                        const project::ScanGrid& grid, const PclBaselineOptions& options);

}  // namespace fusion::bench
