#pragma once
// ROS 1 bag -> log directory (contract: ../shared/contracts/log-format.md), through the rosbag
// storage library (any compression it reads: none, bz2, lz4).
//
// The work is a pipeline of three steps with explicit inputs and outputs:
//   InspectBag(bag)                   -> BagInfo      (topics, types, counts, image encodings)
//   AutoMapping(info) / ReadTopicMapping(yaml, info) -> TopicMapping (topic -> stream)
//   ImportBag(bag, mapping, dir)      -> ImportResult (what was written, what was dropped)
// MappingToYaml(mapping) prints a mapping in exactly the format ReadTopicMapping reads, so the
// printed auto-detection is the template of an override file.
//
// Bag errors are Errors (kInvalidInput) naming the bag: an unindexed bag (recording not closed)
// and a truncated one (cut before its index) say so and say what `rosbag reindex` would do.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "fusion/core/time.hpp"
#include "fusion/io/rig.hpp"

namespace fusion::ros {

struct BagTopic {
  std::string topic;
  std::string datatype;       ///< ROS type, e.g. "sensor_msgs/Image"
  std::uint64_t messages = 0;
  /// sensor_msgs/Image: the first message's encoding; sensor_msgs/CompressedImage: the encoding
  /// its format names ("16UC1; compressedDepth png" -> 16UC1).
  std::string image_encoding;
  /// sensor_msgs/CompressedImage: the format after the encoding ("compressedDepth png",
  /// "compressedDepth rvl", "jpeg compressed bgr8", ...); empty for other types.
  std::string compression;
};

/// One parent -> child edge of /tf or /tf_static over the whole bag.
struct TfEdge {
  std::string topic;  ///< "/tf" or "/tf_static"
  std::string parent, child;
  std::uint64_t messages = 0;
  /// Every message carried the same transform (within kTfStaticTolerance): a mount re-published
  /// on /tf (tf's static_transform_publisher, bags recorded before tf2), not a motion.
  bool constant = true;
  /// Its first transform is the identity (within kTfStaticTolerance).
  bool identity = false;
};

/// Translation (m) and rotation (quaternion components) within which two /tf messages of an edge
/// are the same transform. Re-published mounts repeat the same numbers exactly; this only
/// absorbs a float -> double round trip of a publisher.
constexpr double kTfStaticTolerance = 1e-9;

struct BagInfo {
  std::filesystem::path path;
  std::vector<BagTopic> topics;  ///< sorted by topic name
  TimeNs begin_ns = 0, end_ns = 0;  ///< bag (receive) time range
  std::uint64_t messages = 0;
  std::vector<TfEdge> tf_edges;  ///< edges of /tf and /tf_static, sorted by child

  const BagTopic* Find(const std::string& topic) const;
};

/// Opens the bag and lists its topics. Errors (kInvalidInput): missing file, not a bag,
/// unindexed, truncated.
BagInfo InspectBag(const std::filesystem::path& bag);

/// Which timestamp a record gets: the message's header.stamp (the sensor's clock; default) or
/// the time the recorder received it. Messages without a header (geometry_msgs/Twist) always
/// use the receive time.
enum class TimeSource { kHeader, kBag };

/// One topic to one log stream.
struct TopicStream {
  std::string stream;         ///< stream folder and rig sensor name
  std::string topic;
  io::StreamType type = io::StreamType::kScan;
  std::string camera_info;    ///< camera and depth streams: the sensor_msgs/CameraInfo topic
  double depth_scale = 0.001; ///< depth streams: metres per unit of the written 16-bit PNG
};

/// The pose stream computed from TF: parent -> ... -> child looked up (tf2, interpolated) at
/// each /tf message whose child_frame_id is `child`.
struct TfPoseSource {
  std::string topic = "/tf";
  std::string parent = "map";
  std::string child = "base_link";
  std::string stream = "pose";
};

struct TopicMapping {
  TimeSource time_source = TimeSource::kHeader;
  std::vector<TopicStream> streams;
  std::optional<TfPoseSource> pose_from_tf;
  std::optional<std::string> tf_static;  ///< tf2_msgs/TFMessage topic -> rig transforms
  /// tf2_msgs/TFMessage topic (/tf) whose edges that never change are mounts -> rig transforms,
  /// except the edges from the pose frame down to the robot (pose_from_tf's chain, or any edge
  /// above `base_link`), which are motion even when the robot stood still.
  std::optional<std::string> tf_mounts;
  std::optional<std::string> map;        ///< nav_msgs/OccupancyGrid topic -> map/ (its last message)
  /// Topics left out, each "topic (type): why" (printed only; not part of the YAML format).
  std::vector<std::string> ignored;

  /// Stream names unique, valid folder names, not "map"; depth_scale > 0; camera/depth streams
  /// have a camera_info topic. Error (kInvalidInput) prefixed with `where` naming the rule.
  void Validate(const std::string& where) const;
};

/// Auto-detection by type: Image (by the first message's encoding: 16UC1/32FC1 depth, mono8/
/// bgr8/rgb8 camera) and CompressedImage in image_transport's compressedDepth PNG format (16UC1
/// or 32FC1) with the sibling `<namespace>/camera_info` of the image (for
/// /camera/depth/image_rect_raw/compressedDepth: /camera/depth/camera_info); LaserScan -> scan;
/// Odometry -> odometry; PoseStamped -> pose; Twist/TwistStamped -> cmd_vel; /tf_static -> rig;
/// /tf edges that never change and are not above base_link -> rig (tf_mounts); the
/// OccupancyGrid on /map (or the only one) -> map/; the TF chain map -> base_link -> `pose`
/// when /tf has it and no PoseStamped topic exists.
/// One depth stream per physical camera (the namespace above the image's folder: /camera for
/// /camera/depth/image_rect_raw and /camera/aligned_depth_to_color/image_raw): the camera's own
/// depth rather than one registered to another sensor (aligned_depth_to_*, depth_registered),
/// then a raw Image rather than its compressed copy, then 16UC1 rather than 32FC1; the others
/// are listed in `ignored` with the one chosen. Stream names: an image topic's namespace
/// (/camera1/depth/image_rect_raw -> camera1_depth), other topics their name (/scan -> scan).
TopicMapping AutoMapping(const BagInfo& info);

/// Reads a topics file strictly (unknown keys, wrong types, a topic that is not in the bag or
/// has a type its stream cannot take are Errors naming the file and key). The file replaces
/// the auto-detected mapping entirely. Format (MappingToYaml writes it):
///   time_source: header            # header | bag
///   streams:
///     camera1_depth: {topic: /camera1/depth/image_rect_raw, type: depth,
///                     camera_info: /camera1/depth/camera_info, depth_scale: 0.001}
///     scan: {topic: /scan, type: scan}
///   pose_from_tf: {topic: /tf, parent: map, child: base_link, stream: pose}
///   tf_static: /tf_static
///   tf_mounts: /tf
///   map: /map
TopicMapping ReadTopicMapping(const std::filesystem::path& yaml, const BagInfo& info);
std::string MappingToYaml(const TopicMapping& mapping);

struct ImportOptions {
  /// Show a progress bar on stderr (the caller decides: a terminal and not --quiet).
  bool show_progress = false;
};

struct StreamSummary {
  std::string stream;
  io::StreamType type = io::StreamType::kScan;
  std::size_t written = 0;
  /// Messages dropped because their timestamp repeated an earlier one of the stream (the
  /// contract needs strictly increasing times; out-of-order messages are sorted, not dropped).
  std::size_t duplicate_times = 0;
  std::size_t depth_out_of_range_px = 0;  ///< depth pixels too far for 16 bits at depth_scale
  /// LaserScans that carried intensities (kept, with scan_time and time_increment, in the
  /// stream's extra.csv: io::ReadScanExtras).
  std::size_t scans_with_intensities = 0;
};

struct ImportResult {
  std::vector<StreamSummary> streams;
  std::size_t rig_transforms = 0;   ///< transforms written to rig.yaml
  std::size_t tf_mounts = 0;        ///< of which mounts re-published on /tf (tf_mounts)
  bool map_written = false;
  std::size_t messages_read = 0;
  /// Things a user should know that do not stop the import (one line each).
  std::vector<std::string> warnings;
};

/// Imports into `log_dir` (an existing, empty directory: the caller's io::OutputDir temporary,
/// so that a failure leaves nothing half-written): one folder per stream, rig.yaml, map/.
/// Every stream's sensor in rig.yaml records where it came from, so that fusion-export
/// publishes it back under the same names: `rostopic` (the Image topic; for compressedDepth the
/// image topic it was compressed from), `frame_id` (the messages' frame) and, for cameras,
/// `camera_info_topic`. Scans with scan_time, time_increment or intensities also get extra.csv.
/// Errors (kInvalidInput) name the bag, the topic and the message index.
ImportResult ImportBag(const std::filesystem::path& bag, const TopicMapping& mapping,
                       const std::filesystem::path& log_dir, const ImportOptions& options = {});

}  // namespace fusion::ros
