#include "fusion/ros/node_params.hpp"

#include "fusion/core/error.hpp"
#include "fusion/io/yaml.hpp"
#include "fusion/pipeline/options_yaml.hpp"

namespace fusion::ros {

void NodeOptions::Validate() const {
  if (scan_topic.empty()) throw InputError("scan_topic must not be empty");
  if (depth_topics.empty()) throw InputError("depth_topics must name at least one depth image topic");
  if (pose_source != "odom" && pose_source != "tf") throw InputError("pose_source must be odom or tf, not '" + pose_source + "'");
  if (pose_source == "odom" && odom_topic.empty()) throw InputError("odom_topic must not be empty with pose_source odom");
  if (!(costmap_period_s > 0.0)) throw InputError("costmap_period must be > 0 s");
  if (!map_topic.empty() && !map_file.empty())
    throw InputError("map_topic and map_file both set: give the static map one way");
  stale.Validate();
  live.Validate();
}

NodeOptions ReadNodeOptions(const YAML::Node& params, const std::string& origin) {
  NodeOptions o;
  if (!params || params.IsNull()) {
    o.Validate();
    return o;
  }
  io::StrictMap p(params, origin);
  o.scan_topic = p.Get("scan_topic", o.scan_topic);
  if (p.Has("depth_topics")) {
    // roscpp sets a command-line `_depth_topics:='[a, b]'` as the string "[a, b]" (it does not
    // parse YAML as rosparam does): a string is read as a YAML list or "a,b".
    const YAML::Node n = p.Node("depth_topics");
    if (n.IsScalar()) {
      const std::string text = n.as<std::string>();
      const YAML::Node list = io::LoadYamlString(text, p.WhereKey("depth_topics"));
      if (list.IsSequence()) {
        o.depth_topics = io::As<std::vector<std::string>>(list, p.WhereKey("depth_topics"));
      } else {
        o.depth_topics.clear();
        size_t start = 0;
        for (size_t comma = text.find(','); start <= text.size(); comma = text.find(',', start)) {
          const std::string item = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
          if (!item.empty()) o.depth_topics.push_back(item);
          if (comma == std::string::npos) break;
          start = comma + 1;
        }
      }
    } else {
      o.depth_topics = io::As<std::vector<std::string>>(n, p.WhereKey("depth_topics"));
    }
  }
  o.odom_topic = p.Get("odom_topic", o.odom_topic);
  o.goal_topic = p.Get("goal_topic", o.goal_topic);
  o.pose_source = p.Get("pose_source", o.pose_source);
  o.map_frame = p.Get("map_frame", o.map_frame);
  o.base_frame = p.Get("base_frame", o.base_frame);
  o.map_topic = p.Get("map_topic", o.map_topic);
  o.map_file = p.Get("map_file", o.map_file);
  o.costmap_period_s = p.Get("costmap_period", o.costmap_period_s);
  o.stale.scan_timeout_s = p.Get("scan_timeout", o.stale.scan_timeout_s);
  o.stale.depth_timeout_s = p.Get("depth_timeout", o.stale.depth_timeout_s);
  project::ProjectionOptions& pr = o.live.projection;
  pr.min_height_m = p.Get("min_height", pr.min_height_m);
  pr.max_height_m = p.Get("max_height", pr.max_height_m);
  pr.range_min_m = p.Get("range_min", pr.range_min_m);
  pr.range_max_m = p.Get("range_max", pr.range_max_m);
  pr.min_support_px = p.Get("min_support", pr.min_support_px);
  pr.edge_jump_ratio = p.Get("edge_jump", pr.edge_jump_ratio);
  o.live.max_age_s = p.Get("max_age", o.live.max_age_s);
  o.live.costmap.resolution_m = p.Get("resolution", o.live.costmap.resolution_m);
  o.live.costmap.window_m = p.Get("window", o.live.costmap.window_m);
  o.live.local_window_m = p.Get("local_window", o.live.local_window_m);
  o.live.background_replan = p.Get("background_replan", o.live.background_replan);
  o.live.distance.unknown_is_obstacle = p.Get("unknown_is_obstacle", o.live.distance.unknown_is_obstacle);
  // The planner's and the tracker's sections go to the robot's configuration reader, as the
  // file fusion-sim --planner-config reads.
  YAML::Node robot_yaml(YAML::NodeType::Map);
  for (const char* section : {"dwa", "global", "oscillation", "navigator", "tracking", "pipeline",
                              "projection", "costmap", "distance"})
    if (p.Has(section)) robot_yaml[section] = p.Node(section);
  p.Finish();
  o.live =
      pipeline::RobotConfigFromYaml(robot_yaml, origin, o.live);  // background_replan kept (not in the file)
  o.Validate();
  return o;
}

YAML::Node YamlFromXmlRpc(XmlRpc::XmlRpcValue& v) {
  switch (v.getType()) {
    case XmlRpc::XmlRpcValue::TypeBoolean: return YAML::Node(static_cast<bool>(v));
    case XmlRpc::XmlRpcValue::TypeInt: return YAML::Node(static_cast<int>(v));
    case XmlRpc::XmlRpcValue::TypeDouble: return YAML::Node(static_cast<double>(v));
    case XmlRpc::XmlRpcValue::TypeString: return YAML::Node(static_cast<std::string>(v));
    case XmlRpc::XmlRpcValue::TypeArray: {
      YAML::Node seq(YAML::NodeType::Sequence);
      for (int i = 0; i < v.size(); ++i) seq.push_back(YamlFromXmlRpc(v[i]));
      return seq;
    }
    case XmlRpc::XmlRpcValue::TypeStruct: {
      YAML::Node map(YAML::NodeType::Map);
      for (auto& kv : v) map[kv.first] = YamlFromXmlRpc(kv.second);
      return map;
    }
    default: throw InputError("parameter server: a parameter of an unsupported type (date, binary)");
  }
}

std::string CameraInfoTopic(const std::string& image_topic) {
  const auto slash = image_topic.find_last_of('/');
  return slash == std::string::npos ? std::string("camera_info") : image_topic.substr(0, slash) + "/camera_info";
}

}  // namespace fusion::ros
