#pragma once
// fusion_node's parameters (its private namespace ~ on the ROS parameter server), read once at
// start, strictly: an unknown or misspelt parameter, a wrong type or a broken rule is an Error
// (kInvalidInput) naming it. Names and defaults are those of the CLI tools:
//   topics and frames   scan_topic: scan, depth_topics: [cam_left/depth/image_rect_raw,
//                       cam_right/depth/image_rect_raw] (camera_info beside each: <ns>/camera_info),
//                       odom_topic: odom, goal_topic: /move_base_simple/goal,
//                       pose_source: odom | tf (TF map_frame -> base_frame), map_frame: map,
//                       base_frame: base_link
//   static map          map_topic: "" (e.g. map: a latched nav_msgs/OccupancyGrid from map_server
//                       or Cartographer; "" = none), map_file: "" (a map_server YAML read at
//                       start; "" = none). Either makes the costmap map-sized with the map as its
//                       static layer; the map must be in the pose frame (map_frame with
//                       pose_source tf, the odometry's frame with odom)
//   stale sensors       scan_timeout: 0.5, depth_timeout: 0.5 (s)
//   projection          fusion-project's options: min_height 0.05, max_height 1.2, max_age 0.1,
//                       range_min 0.2, range_max 6.0, min_support 3, edge_jump 0.1
//   costmap             fusion-project --costmap's: resolution 0.05, window 20; costmap_period 0.5
//                       (s between published costmaps); unknown_is_obstacle false
//   planner, tracker    the robot's options file (fusion-sim --planner-config), as nested
//                       parameters: dwa/..., global/..., oscillation/..., navigator/...,
//                       tracking/... (fusion/pipeline/options_yaml.hpp)
#include <string>
#include <vector>

#include <xmlrpcpp/XmlRpcValue.h>
#include <yaml-cpp/yaml.h>

#include "fusion/pipeline/robot_pipeline.hpp"

namespace fusion::ros {

struct NodeOptions {
  std::string scan_topic = "scan";
  std::vector<std::string> depth_topics = {"cam_left/depth/image_rect_raw", "cam_right/depth/image_rect_raw"};
  std::string odom_topic = "odom";
  std::string goal_topic = "/move_base_simple/goal";
  std::string pose_source = "odom";  ///< "odom" (nav_msgs/Odometry, odom frame) or "tf" (map_frame -> base_frame)
  std::string map_frame = "map";     ///< pose frame with pose_source tf
  std::string base_frame = "base_link";
  std::string map_topic;             ///< nav_msgs/OccupancyGrid static map topic ("" = none)
  std::string map_file;              ///< map_server YAML loaded at start ("" = none)
  double costmap_period_s = 0.5;     ///< s between published fused costmaps
  pipeline::StaleOptions stale;
  pipeline::PipelineOptions live;  ///< the robot pipeline's options (the tools' names)
  void Validate() const;
};

/// Reads the parameters from a YAML mapping (the private namespace as YAML; `origin` names it in
/// messages, e.g. "parameter server /fusion_node"). Missing keys keep their defaults.
NodeOptions ReadNodeOptions(const YAML::Node& params, const std::string& origin);

/// A parameter-server value as YAML (structs -> maps, arrays -> sequences, scalars as such).
YAML::Node YamlFromXmlRpc(XmlRpc::XmlRpcValue& value);

/// The camera_info topic beside an image topic: <namespace>/camera_info.
std::string CameraInfoTopic(const std::string& image_topic);

}  // namespace fusion::ros
