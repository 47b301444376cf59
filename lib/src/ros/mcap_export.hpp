#pragma once
// The MCAP sinks of ExportLogs (bag_export.cpp writes the same messages to each sink):
//  * Ros2McapSink: ROS 2 CDR, one channel per topic, the ros2msg definitions in the schema
//    records (any MCAP reader and Foxglove decode them); latched topics carry rosbag2's
//    transient-local QoS in the channel metadata, as rosbag2 records a latched publisher.
//  * FoxgloveSink: Foxglove's well-known schemas (jsonschema + json messages): images ->
//    foxglove.RawImage, camera_info -> foxglove.CameraCalibration, scans -> foxglove.LaserScan,
//    maps and costmap layers -> foxglove.Grid, /tf and /tf_static -> foxglove.FrameTransforms,
//    poses and odometry -> foxglove.PoseInFrame, the trajectory -> foxglove.PosesInFrame on
//    /path, the robot's footprint -> foxglove.SceneUpdate on /footprint (in base_link), cmd_vel
//    -> fusion.Twist (a plain JSON object Foxglove plots).
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/Twist.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nav_msgs/Odometry.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/LaserScan.h>
#include <tf2_msgs/TFMessage.h>

#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include "fusion/core/time.hpp"
#include "fusion/core/types.hpp"
#include "fusion/ros/bag_export.hpp"
#include "fusion/rosbag2/mcap.hpp"
#include "ros/ros2_cdr.hpp"

namespace fusion::ros::internal {

/// Counts messages per topic (the ExportResult of every sink).
class TopicCounter {
 public:
  void Count(const std::string& topic, const std::string& datatype) {
    auto& c = counts_[topic];
    c.topic = topic;
    c.datatype = datatype;
    ++c.messages;
    ++total_;
  }
  ExportResult Result() const {
    ExportResult r;
    for (const auto& [topic, c] : counts_) r.topics.push_back(c);
    r.messages = total_;
    return r;
  }

 private:
  std::map<std::string, ExportTopic> counts_;
  std::size_t total_ = 0;
};

/// rosbag2's QoS profile of a latched (transient local, reliable, keep last 1) publisher, as its
/// MCAP storage plugin writes `offered_qos_profiles`.
std::string LatchedQosYaml();

class Ros2McapSink {
 public:
  Ros2McapSink(const std::filesystem::path& path, const rosbag2::McapWriterOptions& options) : writer_(path, options) {}

  template <typename Msg>
  void Write(const std::string& topic, TimeNs t_ns, const Msg& msg, bool latched = false) {
    const std::string type = Ros2TypeOf<Msg>();
    writer_.Write(Channel(topic, type, latched), Stamp(t_ns), Stamp(t_ns), EncodeCdr(msg));
    counter_.Count(topic, type);
  }
  void Close() { writer_.Close(); }
  ExportResult Result() const { return counter_.Result(); }

 private:
  static std::uint64_t Stamp(TimeNs t_ns) { return static_cast<std::uint64_t>(std::max<TimeNs>(t_ns, 0)); }
  std::uint16_t Channel(const std::string& topic, const std::string& type, bool latched);

  rosbag2::McapWriter writer_;
  std::map<std::string, std::uint16_t> schemas_, channels_;
  TopicCounter counter_;
};

/// What the Foxglove file shows besides the messages: the trajectory and the footprint.
struct FoxgloveExtras {
  std::string path_frame;              ///< frame of the trajectory (map or odom); empty: none
  std::vector<Pose2> path;             ///< the robot's poses in path_frame
  std::vector<Vec2> footprint_base;    ///< outline in base_link, closed by the writer
  std::string base_frame = "base_link";
};

class FoxgloveSink {
 public:
  FoxgloveSink(const std::filesystem::path& path, const rosbag2::McapWriterOptions& options);

  void Write(const std::string& topic, TimeNs t_ns, const sensor_msgs::Image& msg, bool latched = false);
  void Write(const std::string& topic, TimeNs t_ns, const sensor_msgs::CameraInfo& msg, bool latched = false);
  void Write(const std::string& topic, TimeNs t_ns, const sensor_msgs::LaserScan& msg, bool latched = false);
  void Write(const std::string& topic, TimeNs t_ns, const nav_msgs::Odometry& msg, bool latched = false);
  void Write(const std::string& topic, TimeNs t_ns, const geometry_msgs::PoseStamped& msg, bool latched = false);
  void Write(const std::string& topic, TimeNs t_ns, const geometry_msgs::Twist& msg, bool latched = false);
  void Write(const std::string& topic, TimeNs t_ns, const tf2_msgs::TFMessage& msg, bool latched = false);
  void Write(const std::string& topic, TimeNs t_ns, const nav_msgs::OccupancyGrid& msg, bool latched = false);
  /// The trajectory on /path and the footprint on /footprint, at `t_ns`.
  void WriteExtras(TimeNs t_ns, const FoxgloveExtras& extras);
  void Close() { writer_.Close(); }
  ExportResult Result() const { return counter_.Result(); }

 private:
  void Emit(const std::string& topic, const std::string& schema, TimeNs t_ns, const std::string& json);

  rosbag2::McapWriter writer_;
  std::map<std::string, std::uint16_t> schemas_, channels_;
  TopicCounter counter_;
};

}  // namespace fusion::ros::internal
