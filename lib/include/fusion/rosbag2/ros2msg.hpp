#pragma once
// ROS 2 message definitions of the types the toolkit reads and writes, in the `ros2msg` schema
// encoding of rosbag2 (docs/message_definition_encoding.md of rosbag2): the top-level .msg text,
// then each dependency after a line of 80 '=' and a line `MSG: pkg/msg/Type`.
//
// Known types: builtin_interfaces/msg/Time, std_msgs/msg/Header, sensor_msgs/msg/{Image,
// CompressedImage, CameraInfo, RegionOfInterest, LaserScan}, geometry_msgs/msg/{Point, Vector3,
// Quaternion, Pose, PoseWithCovariance, PoseStamped, Twist, TwistWithCovariance, TwistStamped,
// Transform, TransformStamped}, nav_msgs/msg/{Odometry, OccupancyGrid, MapMetaData},
// tf2_msgs/msg/TFMessage.
#include <optional>
#include <string>
#include <vector>

namespace fusion::rosbag2 {

/// "sensor_msgs/msg/Image" -> "sensor_msgs/Image" (the ROS 1 spelling the topic mapping uses);
/// a name without "/msg/" is returned as it is.
std::string Ros1TypeName(const std::string& type);
/// "sensor_msgs/Image" -> "sensor_msgs/msg/Image"; a name with "/msg/" is returned as it is.
std::string Ros2TypeName(const std::string& type);

/// The complete ros2msg definition (dependencies included) of a known type (either spelling);
/// nullopt for a type this file does not know.
std::optional<std::string> Ros2MessageDefinition(const std::string& type);

/// Whether a schema stored in a bag describes the layout our decoder of `type` reads: the
/// encoding must be "ros2msg" (or empty data, which rosbag2's SQLite storage and some MCAP
/// writers leave, when the type is known by name) and every field of the type and of the types
/// it contains must have the name, type and array form of our definition (comments, constants
/// and default values do not matter). Returns an empty string when it does, else why not.
std::string Ros2SchemaMismatch(const std::string& type, const std::string& encoding, const std::string& data);

}  // namespace fusion::rosbag2
