#include "pcl_baseline.hpp"

#include <pcl/common/transforms.h>
#include <pcl/filters/passthrough.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cmath>
#include <limits>

namespace fusion::bench {

std::vector<float> ProjectDepthFramePcl(const DepthImageView& depth, const CameraModel& camera,
                                        const Isometry3& T_base_cam, const Isometry3& T_base_laser,
                                        const project::ScanGrid& grid, const PclBaselineOptions& options) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>(depth.width, depth.height));
  cloud->is_dense = false;
  const float fx = static_cast<float>(camera.fx), fy = static_cast<float>(camera.fy);
  const float cx = static_cast<float>(camera.cx), cy = static_cast<float>(camera.cy);
  for (int v = 0; v < depth.height; ++v) {
    for (int u = 0; u < depth.width; ++u) {
      pcl::PointXYZ& p = cloud->at(u, v);
      const float z = static_cast<float>(depth.at(u, v)) * static_cast<float>(depth.depth_scale);
      if (depth.at(u, v) == 0 || z < options.range_min_m || z > options.range_max_m) {
        p.x = p.y = p.z = nan;
        continue;
      }
      p.x = (static_cast<float>(u) - cx) * z / fx;
      p.y = (static_cast<float>(v) - cy) * z / fy;
      p.z = z;
    }
  }
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud_base(new pcl::PointCloud<pcl::PointXYZ>);
  pcl::transformPointCloud(*cloud, *cloud_base, Eigen::Affine3f(T_base_cam.matrix().cast<float>()));
  pcl::PassThrough<pcl::PointXYZ> pass;
  pass.setInputCloud(cloud_base);
  pass.setFilterFieldName("z");
  pass.setFilterLimits(static_cast<float>(options.min_height_m), static_cast<float>(options.max_height_m));
  pcl::PointCloud<pcl::PointXYZ> band;
  pass.filter(band);
  pcl::PointCloud<pcl::PointXYZ> band_laser;
  pcl::transformPointCloud(band, band_laser, Eigen::Affine3f(T_base_laser.inverse().matrix().cast<float>()));

  std::vector<float> ranges(static_cast<size_t>(grid.count), std::numeric_limits<float>::infinity());
  for (const auto& p : band_laser.points) {
    const int beam = grid.BeamOf(std::atan2(static_cast<double>(p.y), static_cast<double>(p.x)));
    if (beam < 0) continue;
    const float r = std::hypot(p.x, p.y);
    if (r < ranges[beam]) ranges[beam] = r;
  }
  return ranges;
}

}  // namespace fusion::bench
