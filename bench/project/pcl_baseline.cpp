#include "pcl_baseline.hpp"

#include <pcl/common/transforms.h>
#include <pcl/filters/passthrough.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cmath>
#include <cstdint>
#include <limits>

namespace fusion::bench {

struct PclDepthToScan::Clouds {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud{new pcl::PointCloud<pcl::PointXYZ>};
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud_base{new pcl::PointCloud<pcl::PointXYZ>};
  pcl::PointCloud<pcl::PointXYZ> band;
  pcl::PointCloud<pcl::PointXYZ> band_laser;
  pcl::PassThrough<pcl::PointXYZ> pass;
};

PclDepthToScan::PclDepthToScan(const PclBaselineOptions& options) : options_(options), clouds_(new Clouds) {
  clouds_->pass.setInputCloud(clouds_->cloud_base);
  clouds_->pass.setFilterFieldName("z");
  clouds_->pass.setFilterLimits(static_cast<float>(options.min_height_m), static_cast<float>(options.max_height_m));
}

PclDepthToScan::~PclDepthToScan() = default;

const std::vector<float>& PclDepthToScan::Project(const DepthImageView& depth, const CameraModel& camera,
                                                  const Isometry3& T_base_cam, const Isometry3& T_base_laser,
                                                  const project::ScanGrid& grid) {
  // The valid pixels as a dense cloud: clear() keeps the capacity, so after the first frame
  // push_back never allocates. (An organized cloud with NaNs would be wrong with reused outputs:
  // pcl::transformPointCloud skips non-finite points and leaves the previous frame's point there.)
  pcl::PointCloud<pcl::PointXYZ>& cloud = *clouds_->cloud;
  cloud.clear();
  cloud.reserve(static_cast<size_t>(depth.width) * depth.height);
  const float fx = static_cast<float>(camera.fx), fy = static_cast<float>(camera.fy);
  const float cx = static_cast<float>(camera.cx), cy = static_cast<float>(camera.cy);
  const float scale = static_cast<float>(depth.depth_scale);
  for (int v = 0; v < depth.height; ++v) {
    for (int u = 0; u < depth.width; ++u) {
      const std::uint16_t d = depth.at(u, v);
      const float z = static_cast<float>(d) * scale;
      if (d == 0 || z < options_.range_min_m || z > options_.range_max_m) continue;
      cloud.push_back(pcl::PointXYZ((static_cast<float>(u) - cx) * z / fx, (static_cast<float>(v) - cy) * z / fy, z));
    }
  }
  cloud.is_dense = true;
  // The output clouds keep their capacity: PCL resizes them in place, no allocation per frame.
  pcl::transformPointCloud(cloud, *clouds_->cloud_base, Eigen::Affine3f(T_base_cam.matrix().cast<float>()));
  clouds_->pass.filter(clouds_->band);
  pcl::transformPointCloud(clouds_->band, clouds_->band_laser,
                           Eigen::Affine3f(T_base_laser.inverse().matrix().cast<float>()));

  ranges_.assign(static_cast<size_t>(grid.count), std::numeric_limits<float>::infinity());
  for (const auto& p : clouds_->band_laser.points) {
    const int beam = grid.BeamOf(std::atan2(static_cast<double>(p.y), static_cast<double>(p.x)));
    if (beam < 0) continue;
    const float r = std::hypot(p.x, p.y);
    if (r < ranges_[beam]) ranges_[beam] = r;
  }
  return ranges_;
}

std::vector<float> ProjectDepthFramePcl(const DepthImageView& depth, const CameraModel& camera,
                                        const Isometry3& T_base_cam, const Isometry3& T_base_laser,
                                        const project::ScanGrid& grid, const PclBaselineOptions& options) {
  PclDepthToScan pcl(options);
  return pcl.Project(depth, camera, T_base_cam, T_base_laser, grid);
}

}  // namespace fusion::bench
