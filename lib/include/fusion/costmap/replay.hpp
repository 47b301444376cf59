#pragma once
// The costmap of a log up to an instant t: CostmapReplay opens a log directory and feeds its
// scans and depth frames, in time order, into a LayeredCostmap at the robot's pose of their
// instant. Shared by `fusion-project --costmap` and `fusion-plan`.
//
// Poses: the log's `pose` stream (SLAM output, map frame), else its `odometry` stream (odom
// frame); linear interpolation between records (shortest way for theta). A message more than
// `max_pose_extrapolation_s` outside the pose stream's time span is skipped (and counted).
// Static map: the one given, else the log's map/map.yaml when the poses are map poses (an odom
// frame has no relation to the map, so with odometry poses only an explicitly given map is used).
// Scans: every scan stream except `camera_scan` / `fused_scan` (fusion-project's outputs), at
// T_map_laser = T_map_base(t) * T_base_laser from the rig.
// Depth frames: the height band points come from the project module's projection
// (project::AccumulateDepthFrame: height band in base_link, range limits, flying-pixel filter),
// the free-space evidence from every `depth_stride`-th pixel with a measured depth (also beyond the
// projection's range_max: such a pixel says its ray is free up to the marking range).
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "fusion/core/time.hpp"
#include "fusion/costmap/layered_costmap.hpp"
#include "fusion/io/log.hpp"
#include "fusion/io/map.hpp"
#include "fusion/io/streams.hpp"
#include "fusion/project/projection.hpp"

namespace fusion::costmap {

struct CostmapReplayOptions {
  LayeredCostmapOptions costmap;
  /// Height band (it replaces costmap.camera's), depth range and filters of the camera points.
  project::ProjectionOptions projection;
  int depth_stride = 2;                    ///< pixels; free-space evidence from every n-th pixel of a row and column
  double max_pose_extrapolation_s = 0.1;   ///< seconds; messages farther outside the pose stream are skipped
  /// Throws InputError naming the broken rule.
  void Validate() const;
};

/// Counts of what was fed so far.
struct ReplayStats {
  std::size_t scans = 0;            ///< scans inserted
  std::size_t depth_frames = 0;     ///< depth frames inserted
  std::size_t skipped_no_pose = 0;  ///< messages outside the pose stream's span
  std::size_t band_points = 0;      ///< camera points of the height band inserted
};

class CostmapReplay {
 public:
  /// Opens every stream it needs (their CSVs are read at once, depth PNGs when fed). Errors:
  /// InputError for unreadable streams or a rig without the transforms of a sensor;
  /// UnsolvableError when the log has neither a pose nor an odometry stream.
  CostmapReplay(const io::LogDir& log, const CostmapReplayOptions& options,
                std::optional<io::OccupancyGrid> static_map = std::nullopt);

  /// Feeds every scan and depth frame with t_ns <= t in time order (t never goes back: a t older
  /// than time() does nothing).
  void AdvanceTo(TimeNs t);
  /// Feeds everything.
  void AdvanceToEnd() { AdvanceTo(end_time()); }

  const LayeredCostmap& costmap() const { return *costmap_; }
  /// Time of the last message fed (start_time() before any).
  TimeNs time() const { return time_; }
  /// Span of the scans and depth frames.
  TimeNs start_time() const { return start_; }
  TimeNs end_time() const { return end_; }
  /// The robot's pose at t (pose frame), interpolated; clamped to the stream's ends.
  Pose2 PoseAt(TimeNs t) const;
  /// The pose records up to time() (the robot's path so far).
  std::vector<Pose2> PathSoFar() const;
  /// "pose" (its stream name) or the odometry stream's name, and whether they are map poses.
  const std::string& pose_stream() const { return pose_stream_; }
  bool map_poses() const { return map_poses_; }
  /// Names of the scan and depth streams fed.
  const std::vector<std::string>& scan_streams() const { return scan_names_; }
  const std::vector<std::string>& depth_streams() const { return depth_names_; }
  const ReplayStats& stats() const { return stats_; }

  ~CostmapReplay();
  CostmapReplay(CostmapReplay&&) noexcept;
  CostmapReplay& operator=(CostmapReplay&&) noexcept;

 private:
  struct Streams;  // readers and per-camera state (defined in replay.cpp)
  void Feed(std::size_t event);

  CostmapReplayOptions options_;
  std::string pose_stream_;
  bool map_poses_ = false;
  std::vector<io::PoseRecord> poses_;
  std::vector<std::string> scan_names_, depth_names_;
  std::unique_ptr<Streams> streams_;
  std::unique_ptr<LayeredCostmap> costmap_;
  TimeNs start_ = 0, end_ = 0, time_ = 0;
  std::size_t next_event_ = 0;
  ReplayStats stats_;
};

/// Interpolated planar pose of a time-sorted, non-empty trajectory at t, clamped to its ends.
Pose2 InterpolateTrajectory(const std::vector<io::PoseRecord>& trajectory, TimeNs t);

}  // namespace fusion::costmap
