#include "costmap2d_baseline.hpp"

#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace fusion::costmap::bench {

struct Costmap2dBaseline::Pcl {
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud{new pcl::PointCloud<pcl::PointXYZ>};
  pcl::PointCloud<pcl::PointXYZ> filtered;
  pcl::VoxelGrid<pcl::PointXYZ> voxel;
};

Costmap2dBaseline::Costmap2dBaseline(const Costmap2dBaselineOptions& o) : options_(o), pcl_(new Pcl) {
  const std::size_t n = static_cast<std::size_t>(o.size_cells) * o.size_cells;
  lidar_.cost.assign(n, kNoInformation);
  camera_.cost.assign(n, kNoInformation);
  master_.assign(n, kNoInformation);
  const float leaf = static_cast<float>(o.voxel_leaf_m);
  pcl_->voxel.setLeafSize(leaf, leaf, leaf);
  pcl_->voxel.setInputCloud(pcl_->cloud);
}

Costmap2dBaseline::~Costmap2dBaseline() = default;

// costmap_2d::Costmap2D::raytraceLine with ClearCell: Bresenham from the origin's cell to the end's
// cell (both included), at most max_range_m long.
void Costmap2dBaseline::Raytrace(Layer& L, const Vec2& o, Vec2 end, double max_range_m) {
  const Vec2 d = end - o;
  const double len = d.norm();
  if (len > max_range_m) end = o + d * (max_range_m / len);
  const double res = options_.resolution_m;
  const int n = options_.size_cells;
  int x0 = static_cast<int>(std::floor((o.x() - options_.origin_m.x()) / res));
  int y0 = static_cast<int>(std::floor((o.y() - options_.origin_m.y()) / res));
  const int x1 = static_cast<int>(std::floor((end.x() - options_.origin_m.x()) / res));
  const int y1 = static_cast<int>(std::floor((end.y() - options_.origin_m.y()) / res));
  L.x0 = std::min({L.x0, x0, x1});
  L.y0 = std::min({L.y0, y0, y1});
  L.x1 = std::max({L.x1, x0, x1});
  L.y1 = std::max({L.y1, y0, y1});
  const int dx = std::abs(x1 - x0), dy = -std::abs(y1 - y0), sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
  int err = dx + dy;
  for (;;) {
    if (x0 >= 0 && y0 >= 0 && x0 < n && y0 < n) L.cost[static_cast<std::size_t>(y0) * n + x0] = kFree;
    if (x0 == x1 && y0 == y1) break;
    const int e2 = 2 * err;
    if (e2 >= dy) {
      err += dy;
      x0 += sx;
    }
    if (e2 <= dx) {
      err += dx;
      y0 += sy;
    }
  }
}

void Costmap2dBaseline::Mark(Layer& L, const Vec2& p) {
  const double res = options_.resolution_m;
  const int n = options_.size_cells;
  const int x = static_cast<int>(std::floor((p.x() - options_.origin_m.x()) / res));
  const int y = static_cast<int>(std::floor((p.y() - options_.origin_m.y()) / res));
  if (x < 0 || y < 0 || x >= n || y >= n) return;
  L.cost[static_cast<std::size_t>(y) * n + x] = kLethal;
  L.x0 = std::min(L.x0, x);
  L.y0 = std::min(L.y0, y);
  L.x1 = std::max(L.x1, x);
  L.y1 = std::max(L.y1, y);
}

void Costmap2dBaseline::Update(const CostmapUpdateInput& in) {
  const Costmap2dBaselineOptions& o = options_;
  const int big = std::numeric_limits<int>::max(), small = std::numeric_limits<int>::min();
  for (Layer* L : {&lidar_, &camera_}) {
    L->x0 = L->y0 = big;
    L->x1 = L->y1 = small;
  }
  // LiDAR source: clearing first, then marking (ObstacleLayer::updateBounds).
  for (const auto& s : in.scans) {
    const Vec2 origin = s.T_map_laser.translation().head<2>();
    const double yaw = std::atan2(s.T_map_laser.linear()(1, 0), s.T_map_laser.linear()(0, 0));
    for (std::size_t i = 0; i < s.scan->ranges_m.size(); ++i) {
      const double r = s.scan->ranges_m[i];
      const bool ret = std::isfinite(r) && r >= s.scan->range_min_m && r < s.scan->range_max_m;
      const double a = yaw + s.scan->Angle(i);
      Raytrace(lidar_, origin, origin + Vec2(std::cos(a), std::sin(a)) * (ret ? r : o.laser_raytrace_range_m),
               o.laser_raytrace_range_m);
    }
    for (std::size_t i = 0; i < s.scan->ranges_m.size(); ++i) {
      const double r = s.scan->ranges_m[i];
      if (!(std::isfinite(r) && r >= s.scan->range_min_m && r < s.scan->range_max_m) || r >= o.laser_obstacle_range_m)
        continue;
      const double a = yaw + s.scan->Angle(i);
      Mark(lidar_, origin + Vec2(std::cos(a), std::sin(a)) * r);
    }
  }
  // Camera sources: the voxel-filtered cloud clears (every point) and marks (the band).
  filtered_points_ = 0;
  for (const auto& c : in.cameras) {
    pcl::PointCloud<pcl::PointXYZ>& cloud = *pcl_->cloud;
    cloud.clear();
    cloud.reserve(c.points_map->size());
    for (const Vec3f& p : *c.points_map) cloud.push_back(pcl::PointXYZ(p.x(), p.y(), p.z()));
    cloud.is_dense = true;
    const pcl::PointCloud<pcl::PointXYZ>* pts = &cloud;
    if (o.voxel_leaf_m > 0.0) {
      pcl_->voxel.filter(pcl_->filtered);
      pts = &pcl_->filtered;
    }
    filtered_points_ += pts->size();
    const Vec2 origin = c.T_map_cam.translation().head<2>();
    for (const auto& p : pts->points) Raytrace(camera_, origin, Vec2(p.x, p.y), o.camera_raytrace_range_m);
    const double r2 = o.camera_obstacle_range_m * o.camera_obstacle_range_m;
    for (const auto& p : pts->points) {
      if (p.z < o.min_obstacle_height_m || p.z > o.max_obstacle_height_m) continue;
      if ((Vec2(p.x, p.y) - origin).squaredNorm() >= r2) continue;
      Mark(camera_, Vec2(p.x, p.y));
    }
  }
  // Master: reset the updated bounds, then updateWithMax of each layer over them.
  const int n = o.size_cells;
  const int x0 = std::max(0, std::min(lidar_.x0, camera_.x0)), y0 = std::max(0, std::min(lidar_.y0, camera_.y0));
  const int x1 = std::min(n - 1, std::max(lidar_.x1, camera_.x1)), y1 = std::min(n - 1, std::max(lidar_.y1, camera_.y1));
  for (int y = y0; y <= y1; ++y) {
    std::uint8_t* m = &master_[static_cast<std::size_t>(y) * n];
    std::fill(m + x0, m + x1 + 1, kNoInformation);
    for (const Layer* L : {&lidar_, &camera_}) {
      const std::uint8_t* l = &L->cost[static_cast<std::size_t>(y) * n];
      for (int x = x0; x <= x1; ++x) {
        if (l[x] == kNoInformation) continue;
        if (m[x] == kNoInformation || m[x] < l[x]) m[x] = l[x];
      }
    }
  }
}

}  // namespace fusion::costmap::bench
