#pragma once
// A log directory replayed through the robot's pipeline: LogReplay opens a log and feeds its
// scans and depth frames, in time order, to a RobotPipeline (the object fusion_node and the
// simulator drive) at the robot's pose of their instant. Shared by `fusion-plan` (which plans on
// it at its control ticks) and `fusion-project --costmap`.
//
// Poses: the log's `pose` stream (SLAM output, map frame), else its `odometry` stream (odom
// frame); linear interpolation between records (shortest way for theta). A message more than
// `max_pose_extrapolation_s` outside the pose stream's time span is skipped (and counted).
// A log with neither is replayed only as a stationary robot (LogReplayOptions::stationary):
// base_link at the origin for the whole log, the costmap in base_link's frame.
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
  /// The robot never moved (a log without pose or odometry, e.g. a laser bag of a standing
  /// robot): base_link stands at the origin for the whole log. A rig without a base_link frame
  /// then takes the one root frame its lasers hang from as base_link. Refused with a pose or
  /// odometry stream (they say where the robot was).
  bool stationary = false;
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

/// What a log gives the replay, found from its rig and stream folders before any stream is read
/// (LogReplay replays exactly these; fusion-project decides with it what it can write).
struct ReplaySources {
  std::string pose_stream;  ///< the pose (map frame) or odometry stream; "" when stationary
  bool map_poses = false;   ///< pose_stream is a pose stream (map frame), not odometry
  bool stationary = false;  ///< no pose stream: base_link at the origin (LogReplayOptions::stationary)
  /// The frame that stands for base_link: "base_link", or with `stationary` and a rig without
  /// one, the root frame of the lasers.
  std::string base_frame = "base_link";
  std::vector<std::string> lasers;  ///< scan streams, the control laser first (not camera_scan / fused_scan)
  std::vector<std::string> depth;   ///< depth streams to feed (none with LogReplayOptions::depth false)
};

/// The sources of `log` under `options`. Errors: InputError for an options.laser that is not a
/// scan stream of the log, or `stationary` with a pose or odometry stream; UnsolvableError when
/// the log has neither a pose nor an odometry stream and is not replayed as stationary (the
/// message says what would give the pose).
ReplaySources FindReplaySources(const io::LogDir& log, const LogReplayOptions& options);

class LogReplay {
 public:
  /// Opens every stream it needs (their CSVs are read at once, depth PNGs when fed) and sets up
  /// the pipeline with the rig's cameras and lasers. Errors: those of FindReplaySources,
  /// InputError for unreadable streams or a rig without the transforms of a sensor (naming it),
  /// UnsolvableError for a pose or odometry stream without records.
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
  /// The robot's pose at t (pose frame), interpolated; clamped to the stream's ends; a record's
  /// own pose at its instant.
  Pose2 PoseAt(TimeNs t) const;
  /// The robot's measured velocity at t, as the robot takes it: the twist of the log's first
  /// odometry stream's latest record not newer than t and at most 5 control periods old; without
  /// one, the pose's finite difference over [t - period_ns, t] (forward speed and turn rate;
  /// zero when t - period_ns is before the log). period_ns > 0.
  plan::Velocity VelocityAt(TimeNs t, TimeNs period_ns) const;

  /// One control tick of a replay: everything up to t fed, then the pipeline plans at the
  /// logged pose and measured velocity of t (what fusion-plan does at each tick, and what the
  /// simulator's robot did at the same instant).
  struct Tick {
    TimeNs t_ns = 0;
    Pose2 pose;               ///< PoseAt(t)
    plan::Velocity measured;  ///< VelocityAt(t, period)
    plan::PlannerOutput out;  ///< the navigator's output
  };
  /// Needs a goal (RobotPipeline::SetGoal); t never goes back (as AdvanceTo).
  Tick PlanAt(TimeNs t, TimeNs period_ns);
  /// The pose records up to time() (the robot's path so far).
  std::vector<Pose2> PathSoFar() const;
  /// "pose" (its stream name) or the odometry stream's name ("" when stationary), and whether
  /// they are map poses.
  const std::string& pose_stream() const { return sources_.pose_stream; }
  bool map_poses() const { return sources_.map_poses; }
  /// The robot stood at the origin for the whole log (LogReplayOptions::stationary).
  bool stationary() const { return sources_.stationary; }
  const ReplaySources& sources() const { return sources_; }
  /// Names of the scan and depth streams fed (the control laser first).
  const std::vector<std::string>& scan_streams() const { return sources_.lasers; }
  const std::vector<std::string>& depth_streams() const { return sources_.depth; }
  const ReplayStats& stats() const { return stats_; }
  /// Why a goal at `goal` (pose frame) can never be planned to in this replay, or nullopt when it
  /// can: outside the static map's grid, or (a rolling window, without a static map) outside the
  /// window around every pose the robot takes from start_time() to end_time(). O(path length /
  /// resolution).
  std::optional<std::string> WhyGoalIsNeverInCostmap(const Vec2& goal) const;

 private:
  struct Streams;  // readers and per-stream state (defined in log_replay.cpp)
  void Feed(std::size_t event);

  LogReplayOptions options_;
  ReplaySources sources_;
  std::vector<io::PoseRecord> poses_;
  std::vector<io::OdometryRecord> odometry_;  // the first odometry stream (its twist: VelocityAt)
  std::vector<TimeNs> odometry_t_;
  std::unique_ptr<Streams> streams_;
  std::unique_ptr<RobotPipeline> robot_;
  TimeNs start_ = 0, end_ = 0, time_ = 0;
  std::size_t next_event_ = 0;
  ReplayStats stats_;
};

/// Interpolated planar pose of a time-sorted, non-empty trajectory at t, clamped to its ends.
Pose2 InterpolateTrajectory(const std::vector<io::PoseRecord>& trajectory, TimeNs t);

}  // namespace fusion::pipeline
