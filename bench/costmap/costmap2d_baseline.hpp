#pragma once
// The costmap_2d baseline of bench_costmap (BM_CostmapUpdateBaseline) and of
// tests/costmap/test_costmap2d_agreement: what a costmap_2d user's ROS 1 stack does with the
// same measurements, written without ROS. Per camera the cloud goes through pcl::VoxelGrid (5 cm
// leaves, as the usual voxel-filter nodelet in front of costmap_2d); then, as
// costmap_2d::ObstacleLayer does per observation source, one Bresenham raytrace from the sensor to
// every point of the clearing cloud (cells set FREE_SPACE, clipped at raytrace_range) and then
// every in-band point within obstacle_range marked LETHAL_OBSTACLE; the LiDAR's beams the same
// (a beam without a return clears to its raytrace range). Two obstacle layers (LiDAR, cameras) are
// combined into the master grid with costmap_2d's updateWithMax over the updated bounds (the
// master's bounds reset to NO_INFORMATION first: track_unknown_space). Binary cells, no
// log-odds, no decay: a cell is what its last observation made it. Buffers are members reused
// from update to update. PCL stays behind this header.
#include <cstdint>
#include <memory>
#include <vector>

#include "fusion/costmap/layered_costmap.hpp"

namespace fusion::costmap::bench {

struct Costmap2dBaselineOptions {
  int size_cells = 400;                      ///< square grid side, cells
  double resolution_m = 0.05;                ///< metres per cell
  Vec2 origin_m{-10.0, -10.0};               ///< lower-left corner of cell (0, 0), metres
  double voxel_leaf_m = 0.05;                ///< pcl::VoxelGrid leaf size (cubic), metres; <= 0: no filter
  double min_obstacle_height_m = 0.05;       ///< marking band (map z), metres
  double max_obstacle_height_m = 1.5;
  double camera_obstacle_range_m = 6.0;      ///< horizontal, from the camera, metres
  double camera_raytrace_range_m = 6.0;
  double laser_obstacle_range_m = 30.0;
  double laser_raytrace_range_m = 10.0;      ///< also the clearing length of a beam without a return
};

class Costmap2dBaseline {
 public:
  static constexpr std::uint8_t kFree = 0, kLethal = 254, kNoInformation = 255;

  explicit Costmap2dBaseline(const Costmap2dBaselineOptions& options = {});
  ~Costmap2dBaseline();
  Costmap2dBaseline(const Costmap2dBaseline&) = delete;
  Costmap2dBaseline& operator=(const Costmap2dBaseline&) = delete;

  void Update(const CostmapUpdateInput& input);
  /// Master grid, row-major from the bottom row: kFree, kLethal or kNoInformation.
  const std::vector<std::uint8_t>& master() const { return master_; }
  const Costmap2dBaselineOptions& options() const { return options_; }
  /// Camera points after the voxel filter in the last update.
  std::size_t filtered_camera_points() const { return filtered_points_; }

 private:
  struct Layer {
    std::vector<std::uint8_t> cost;
    int x0, y0, x1, y1;  // bounds touched by this update (cells, inclusive)
  };
  struct Pcl;
  void Raytrace(Layer& layer, const Vec2& origin, Vec2 end, double max_range_m);
  void Mark(Layer& layer, const Vec2& p);
  Costmap2dBaselineOptions options_;
  std::unique_ptr<Pcl> pcl_;
  Layer lidar_, camera_;
  std::vector<std::uint8_t> master_;
  std::size_t filtered_points_ = 0;
};

}  // namespace fusion::costmap::bench
