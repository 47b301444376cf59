#pragma once
// A log directory replayed through the robot's pipeline: LogReplay opens a log and feeds its
// scans and depth frames, in time order, to a RobotPipeline (the object fusion_node and the
// simulator drive) at the robot's pose of their instant. Shared by `fusion-plan` (which plans on
// it at its control ticks) and `fusion-project --costmap`.
//
// Poses: the log's `pose` stream (SLAM output, map frame), else its `odometry` stream (odom
// frame); linear interpolation between records (shortest way for theta). A message more than
// `max_pose_extrapolation_s` outside the pose stream's time span is skipped (and counted).
// Static map: the one given, else the log's map/map.yaml when the poses are map poses (an odom
// frame has no relation to the map, so with odometry poses only an explicitly given map is used).
// Scans: the control laser's scans go through RobotPipeline::OnScan (camera_scan / fused_scan,
// the LiDAR layer); every other scan stream (except fusion-project's `camera_scan` /
// `fused_scan`) through AddScan, at its own T_base_laser from the rig: one costmap from every laser.
// Depth frames: RobotPipeline::AddDepth with the pose of their instant (projection, height band,
// free-space evidence: the pipeline's own, as on the robot).
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "fusion/core/time.hpp"
#include "fusion/io/log.hpp"
#include "fusion/io/map.hpp"
#include "fusion/io/streams.hpp"
#include "fusion/pipeline/robot_pipeline.hpp"

namespace fusion::pipeline {

struct LogReplayOptions {
  double max_pose_extrapolation_s = 0.1;  ///< seconds; messages farther outside the pose stream are skipped
  /// The laser whose scans are the robot's control clock (camera_scan / fused_scan are made on its
  /// beams); "" = the first scan stream of the rig. The others feed the LiDAR layer only.
  std::string laser;
  bool depth = true;  ///< feed the depth streams (false: the LiDAR-only robot; the cameras are not registered)
  /// Throws InputError naming the broken rule.
  void Validate() const;
};

/// Counts of what was fed so far.
struct ReplayStats {
  std::size_t scans = 0;            ///< scans inserted (every laser)
  std::size_t depth_frames = 0;     ///< depth frames inserted
  std::size_t skipped_no_pose = 0;  ///< messages outside the pose stream's span
  std::size_t band_points = 0;      ///< camera points of the height band inserted
};

class LogReplay {
 public:
  /// Opens every stream it needs (their CSVs are read at once, depth PNGs when fed) and sets up
  /// the pipeline with the rig's cameras and lasers. Errors: InputError for unreadable streams or
  /// a rig without the transforms of a sensor; UnsolvableError when the log has neither a pose
  /// nor an odometry stream.
  LogReplay(const io::LogDir& log, const PipelineOptions& options, const LogReplayOptions& replay = {},
            std::optional<io::OccupancyGrid> static_map = std::nullopt);
  ~LogReplay();
  LogReplay(LogReplay&&) noexcept;
  LogReplay& operator=(LogReplay&&) noexcept;

  /// Feeds every scan and depth frame with t_ns <= t in time order (t never goes back: a t older
  /// than time() does nothing).
  void AdvanceTo(TimeNs t);
  /// Feeds everything.
  void AdvanceToEnd() { AdvanceTo(end_time()); }

  /// The pipeline being fed (plan on it with Plan(), read its costmap).
  RobotPipeline& robot() { return *robot_; }
  const RobotPipeline& robot() const { return *robot_; }
  const costmap::LayeredCostmap& costmap() const { return *robot_->costmap(); }
  /// Called with the pipeline's output for each scan of the control laser, in time order.
  std::function<void(const ScanTick&)> on_scan;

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
  /// Names of the scan and depth streams fed (the control laser first).
  const std::vector<std::string>& scan_streams() const { return scan_names_; }
  const std::vector<std::string>& depth_streams() const { return depth_names_; }
  const ReplayStats& stats() const { return stats_; }

 private:
  struct Streams;  // readers and per-stream state (defined in log_replay.cpp)
  void Feed(std::size_t event);

  LogReplayOptions options_;
  std::string pose_stream_;
  bool map_poses_ = false;
  std::vector<io::PoseRecord> poses_;
  std::vector<std::string> scan_names_, depth_names_;
  std::unique_ptr<Streams> streams_;
  std::unique_ptr<RobotPipeline> robot_;
  TimeNs start_ = 0, end_ = 0, time_ = 0;
  std::size_t next_event_ = 0;
  ReplayStats stats_;
};

/// Interpolated planar pose of a time-sorted, non-empty trajectory at t, clamped to its ends.
Pose2 InterpolateTrajectory(const std::vector<io::PoseRecord>& trajectory, TimeNs t);

}  // namespace fusion::pipeline
