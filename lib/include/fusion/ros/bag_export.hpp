#pragma once
// Log directories -> one ROS 1 bag that rviz and rqt_bag open, written through the rosbag
// storage library; or one MCAP file with the same topics in ROS 2 CDR (ros2msg schemas: `ros2 bag
// play`, Foxglove and any MCAP reader decode it); or, with ExportFormat::kMcapFoxglove, an MCAP
// file of Foxglove's well-known schemas in JSON that Foxglove shows without ROS (images, camera
// calibrations, laser / camera / fused scans, the map and the costmap layers as grids, the
// transform tree, poses, the trajectory on /path and the footprint on /footprint). Several logs can be merged (a recording and the outputs of fusion-project
// and fusion-plan, which are log directories too); their stream names must not collide.
//
// Topics: a stream's sensor in rig.yaml names the topic and frame it was recorded under
// (`rostopic`, `camera_info_topic`, `frame_id`, which fusion-import writes), so a bag imported and
// exported again keeps its topic names, frames and stamps. Without them:
//   camera/depth S -> /S/image (sensor_msgs/Image: mono8|bgr8; 16UC1 at depth_scale 0.001,
//                     else 32FC1 metres) and /S/camera_info (one per image, same stamp)
//   scan S         -> /S (sensor_msgs/LaserScan; camera_scan and fused_scan included; scan_time,
//                     time_increment and intensities from the stream's extra.csv when it has one)
//   odometry S     -> /S (nav_msgs/Odometry, odom -> base_link)
//   pose S         -> /S (geometry_msgs/PoseStamped in map)
//   cmd_vel S      -> /S (geometry_msgs/Twist; bag time = the row's timestamp)
// with frame ids the sensor names. A log without rig.yaml (fusion-plan's OUT) has its streams
// typed by the contract's header lines and published under its folder's name (/plan/cmd_vel).
//   rig transforms -> /tf_static (latched), map/ -> /map (latched), costmap layers
//                     (<log>/costmap/final/<layer>.yaml, map_server format) -> /costmap/<layer>
//                     in the frame costmap/final/summary.json names (map, or odom)
//   /tf            -> odom -> base_link from the first odometry stream; map -> base_link from the
//                     first pose stream when there is no odometry, map -> odom at the pose times
//                     when there is; with odometry alone map -> odom is the identity (/tf_static),
//                     so that rviz's default fixed frame `map` shows everything.
// Messages are written in time order; a message's bag time is its timestamp. Logs whose clock
// starts at 0 (fusion-sim) are shifted by kZeroClockOffsetNs, as tf reads a stamp of 0 as
// "latest" (ExportOptions::time_offset_ns overrides).
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "fusion/rosbag2/mcap.hpp"

namespace fusion::ros {

enum class BagCompression { kNone, kLz4, kBz2 };
enum class ExportFormat { kRosbag1, kMcapRos2, kMcapFoxglove };

struct ExportOptions {
  std::string map_frame = "map";         ///< frame of pose streams, maps and costmaps
  std::string odom_frame = "odom";       ///< frame of odometry streams
  std::string base_frame = "base_link";  ///< the robot's frame
  ExportFormat format = ExportFormat::kRosbag1;
  BagCompression compression = BagCompression::kLz4;  ///< chunk compression of a ROS 1 bag
  rosbag2::McapCompression mcap_compression = rosbag2::McapCompression::kZstd;  ///< of an MCAP file
  bool show_progress = false;            ///< progress bar on stderr (caller decides)
  /// Nanoseconds added to every stamp; unset: 0, or kZeroClockOffsetNs when the logs' first
  /// timestamp is 0. Negative values that make a stamp negative are an Error.
  std::optional<std::int64_t> time_offset_ns;
};

/// The shift of a log whose clock starts at 0: 1 s.
constexpr std::int64_t kZeroClockOffsetNs = 1'000'000'000;

struct ExportTopic {
  std::string topic;
  std::string datatype;
  std::size_t messages = 0;
};

struct ExportResult {
  std::vector<ExportTopic> topics;  ///< sorted by topic
  std::size_t messages = 0;
  /// Things a user should know that did not stop the export (one line each).
  std::vector<std::string> warnings;
};

/// Writes the bag at `bag_path` atomically (a temporary name in the same folder, renamed at the
/// end; removed on any failure). Errors (kInvalidInput) name the log, stream and row at fault:
/// an unreadable log, stream names that collide between logs, a negative timestamp.
ExportResult ExportLogs(const std::vector<std::filesystem::path>& logs, const std::filesystem::path& bag_path,
                        const ExportOptions& options = {});

/// *.mcap -> kMcapRos2 (kMcapFoxglove with `foxglove`), else kRosbag1; nullopt for `foxglove`
/// with a file that is not *.mcap.
std::optional<ExportFormat> ExportFormatOf(const std::filesystem::path& out, bool foxglove);

/// "none" | "lz4" | "bz2"; nullopt otherwise.
std::optional<BagCompression> ParseBagCompression(const std::string& name);

}  // namespace fusion::ros
