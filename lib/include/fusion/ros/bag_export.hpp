#pragma once
// Log directories -> one ROS 1 bag that rviz and rqt_bag open, written through the rosbag
// storage library; or one MCAP file with the same topics in ROS 2 CDR (ros2msg schemas: `ros2 bag
// play`, Foxglove and any MCAP reader decode it); or, with ExportFormat::kMcapFoxglove, an MCAP
// file of Foxglove's well-known schemas in JSON that Foxglove shows without ROS (images, camera
// calibrations, laser / camera / fused scans, the map and the costmap layers as grids, the
// transform tree, poses, the trajectory on /path and the footprint on /footprint). Several logs can be merged (a recording and the outputs of fusion-project
// and fusion-plan, which are log directories too); their stream names must not collide.
//
// Topics (frame ids are the rig's sensor names, which are their frames):
//   camera/depth S -> /S/image (sensor_msgs/Image: mono8|bgr8; 16UC1 at depth_scale 0.001,
//                     else 32FC1 metres) and /S/camera_info (one per image, same stamp)
//   scan S         -> /S (sensor_msgs/LaserScan; camera_scan and fused_scan included)
//   odometry S     -> /S (nav_msgs/Odometry, odom -> base_link)
//   pose S         -> /S (geometry_msgs/PoseStamped in map)
//   cmd_vel S      -> /S (geometry_msgs/Twist; bag time = the row's timestamp)
//   rig transforms -> /tf_static (latched), map/ -> /map (latched), costmap layers
//                     (<log>/costmap/final/<layer>.yaml, map_server format) -> /costmap/<layer>
//   /tf            -> odom -> base_link from the first odometry stream, or map -> base_link
//                     from the first pose stream when there is no odometry (for rviz).
// Messages are written in time order; a message's bag time is its timestamp (ROS bags cannot
// hold time 0: such a message is recorded at 1 ns, its header keeps 0).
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
};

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
