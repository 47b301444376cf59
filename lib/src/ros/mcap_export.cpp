#include "ros/mcap_export.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "fusion/rosbag2/ros2msg.hpp"

namespace fs = std::filesystem;

namespace fusion::ros::internal {

std::string LatchedQosYaml() {
  // rosbag2 (Humble+) enum values: history 1 keep_last, reliability 1 reliable, durability 1
  // transient_local, liveliness 1 automatic; the "infinite" durations as rmw spells them.
  const std::string inf = "    sec: 2147483647\n    nsec: 4294967295\n";
  return "- history: 1\n  depth: 1\n  reliability: 1\n  durability: 1\n  deadline:\n" + inf + "  lifespan:\n" + inf +
         "  liveliness: 1\n  liveliness_lease_duration:\n" + inf + "  avoid_ros_namespace_conventions: false\n";
}

std::uint16_t Ros2McapSink::Channel(const std::string& topic, const std::string& type, bool latched) {
  const auto it = channels_.find(topic);
  if (it != channels_.end()) return it->second;
  auto s = schemas_.find(type);
  if (s == schemas_.end()) {
    const auto def = rosbag2::Ros2MessageDefinition(type);
    FUSION_CHECK(def.has_value(), "no ros2msg definition of " + type);
    s = schemas_.emplace(type, writer_.AddSchema(type, "ros2msg", *def)).first;
  }
  std::map<std::string, std::string> meta;
  meta["offered_qos_profiles"] = latched ? LatchedQosYaml() : "";
  const std::uint16_t id = writer_.AddChannel(topic, "cdr", s->second, meta);
  channels_[topic] = id;
  return id;
}

namespace {

// ---- JSON ----------------------------------------------------------------------------------
std::string Num(double v) {
  if (!std::isfinite(v)) return "null";  // JSON has no inf / NaN
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}
// A float as the double it is exactly, so a JSON reader gets the very value (not the nearest
// double of a 9-digit decimal).
std::string NumF(float v) { return Num(static_cast<double>(v)); }
std::string Str(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') out += '\\', out += c;
    else if (static_cast<unsigned char>(c) < 0x20) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\u%04x", c);
      out += buf;
    } else out += c;
  }
  return out + "\"";
}
std::string Base64(const std::uint8_t* p, std::size_t n) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((n + 2) / 3 * 4 + 2);
  out += '"';
  std::size_t i = 0;
  for (; i + 2 < n; i += 3) {
    const std::uint32_t v = (p[i] << 16) | (p[i + 1] << 8) | p[i + 2];
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i < n) {
    const std::uint32_t v = (p[i] << 16) | (i + 1 < n ? p[i + 1] << 8 : 0);
    out += kAlphabet[v >> 18];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < n ? kAlphabet[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out + '"';
}
std::string Time(const ::ros::Time& t) {
  return "{\"sec\":" + std::to_string(t.sec) + ",\"nsec\":" + std::to_string(t.nsec) + "}";
}
std::string TimeNsJson(TimeNs t) {
  const TimeNs c = std::max<TimeNs>(t, 0);
  return "{\"sec\":" + std::to_string(c / 1000000000) + ",\"nsec\":" + std::to_string(c % 1000000000) + "}";
}
std::string Vec3(double x, double y, double z) { return "{\"x\":" + Num(x) + ",\"y\":" + Num(y) + ",\"z\":" + Num(z) + "}"; }
std::string Quat(const geometry_msgs::Quaternion& q) {
  return "{\"x\":" + Num(q.x) + ",\"y\":" + Num(q.y) + ",\"z\":" + Num(q.z) + ",\"w\":" + Num(q.w) + "}";
}
std::string PoseJson(const geometry_msgs::Pose& p) {
  return "{\"position\":" + Vec3(p.position.x, p.position.y, p.position.z) + ",\"orientation\":" + Quat(p.orientation) + "}";
}
std::string PlanarPoseJson(const Pose2& p) {
  geometry_msgs::Pose pose;
  pose.position.x = p.x;
  pose.position.y = p.y;
  pose.orientation.z = std::sin(p.theta / 2);
  pose.orientation.w = std::cos(p.theta / 2);
  return PoseJson(pose);
}
template <typename T, typename F>
std::string Array(const T& values, F&& each) {
  std::string s = "[";
  bool first = true;
  for (const auto& v : values) {
    if (!first) s += ',';
    first = false;
    s += each(v);
  }
  return s + "]";
}

// ---- JSON schemas of Foxglove's well-known types (the fields we write) -----------------------
const std::string kTimeSchema =
    R"({"type":"object","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}}})";
const std::string kVec3Schema =
    R"({"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}})";
const std::string kQuatSchema =
    R"({"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}})";
const std::string kPoseSchema = R"({"type":"object","properties":{"position":)" + kVec3Schema +
                                R"(,"orientation":)" + kQuatSchema + "}}";
const std::string kBytes = R"({"type":"string","contentEncoding":"base64"})";
const std::string kNumbers = R"({"type":"array","items":{"type":"number"}})";

std::string ObjectSchema(const std::string& title, const std::vector<std::pair<std::string, std::string>>& props) {
  std::string s = R"({"title":")" + title + R"(","type":"object","properties":{)";
  for (std::size_t i = 0; i < props.size(); ++i) s += (i ? "," : "") + Str(props[i].first) + ":" + props[i].second;
  return s + "}}";
}

const std::map<std::string, std::string>& Schemas() {
  static const std::map<std::string, std::string> s = {
      {"foxglove.RawImage",
       ObjectSchema("foxglove.RawImage", {{"timestamp", kTimeSchema}, {"frame_id", R"({"type":"string"})"},
                                          {"width", R"({"type":"integer"})"}, {"height", R"({"type":"integer"})"},
                                          {"encoding", R"({"type":"string"})"}, {"step", R"({"type":"integer"})"},
                                          {"data", kBytes}})},
      {"foxglove.CameraCalibration",
       ObjectSchema("foxglove.CameraCalibration",
                    {{"timestamp", kTimeSchema}, {"frame_id", R"({"type":"string"})"}, {"width", R"({"type":"integer"})"},
                     {"height", R"({"type":"integer"})"}, {"distortion_model", R"({"type":"string"})"}, {"D", kNumbers},
                     {"K", kNumbers}, {"R", kNumbers}, {"P", kNumbers}})},
      {"foxglove.LaserScan",
       ObjectSchema("foxglove.LaserScan",
                    {{"timestamp", kTimeSchema}, {"frame_id", R"({"type":"string"})"}, {"pose", kPoseSchema},
                     {"start_angle", R"({"type":"number"})"}, {"end_angle", R"({"type":"number"})"},
                     {"ranges", kNumbers}, {"intensities", kNumbers}})},
      {"foxglove.Grid",
       ObjectSchema("foxglove.Grid",
                    {{"timestamp", kTimeSchema}, {"frame_id", R"({"type":"string"})"}, {"pose", kPoseSchema},
                     {"column_count", R"({"type":"integer"})"},
                     {"cell_size", R"({"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"}}})"},
                     {"row_stride", R"({"type":"integer"})"}, {"cell_stride", R"({"type":"integer"})"},
                     {"fields",
                      R"({"type":"array","items":{"type":"object","properties":{"name":{"type":"string"},"offset":{"type":"integer"},"type":{"type":"integer"}}}})"},
                     {"data", kBytes}})},
      {"foxglove.FrameTransforms",
       ObjectSchema("foxglove.FrameTransforms",
                    {{"transforms", R"({"type":"array","items":)" +
                                        ObjectSchema("foxglove.FrameTransform",
                                                     {{"timestamp", kTimeSchema},
                                                      {"parent_frame_id", R"({"type":"string"})"},
                                                      {"child_frame_id", R"({"type":"string"})"},
                                                      {"translation", kVec3Schema},
                                                      {"rotation", kQuatSchema}}) +
                                        "}"}})},
      {"foxglove.PoseInFrame",
       ObjectSchema("foxglove.PoseInFrame",
                    {{"timestamp", kTimeSchema}, {"frame_id", R"({"type":"string"})"}, {"pose", kPoseSchema}})},
      {"foxglove.PosesInFrame",
       ObjectSchema("foxglove.PosesInFrame", {{"timestamp", kTimeSchema},
                                              {"frame_id", R"({"type":"string"})"},
                                              {"poses", R"({"type":"array","items":)" + kPoseSchema + "}"}})},
      {"foxglove.SceneUpdate",
       ObjectSchema(
           "foxglove.SceneUpdate",
           {{"deletions", R"({"type":"array","items":{"type":"object"}})"},
            {"entities",
             R"({"type":"array","items":)" +
                 ObjectSchema("foxglove.SceneEntity",
                              {{"timestamp", kTimeSchema},
                               {"frame_id", R"({"type":"string"})"},
                               {"id", R"({"type":"string"})"},
                               {"lifetime", kTimeSchema},
                               {"frame_locked", R"({"type":"boolean"})"},
                               {"lines",
                                R"({"type":"array","items":)" +
                                    ObjectSchema("foxglove.LinePrimitive",
                                                 {{"type", R"({"type":"integer"})"},
                                                  {"pose", kPoseSchema},
                                                  {"thickness", R"({"type":"number"})"},
                                                  {"scale_invariant", R"({"type":"boolean"})"},
                                                  {"points", R"({"type":"array","items":)" + kVec3Schema + "}"},
                                                  {"color", R"({"type":"object","properties":{"r":{"type":"number"},"g":{"type":"number"},"b":{"type":"number"},"a":{"type":"number"}}})"},
                                                  {"colors", R"({"type":"array","items":{"type":"object"}})"},
                                                  {"indices", R"({"type":"array","items":{"type":"integer"}})"}}) +
                                    "}"}}) +
                 "}"}})},
      {"fusion.Twist", ObjectSchema("fusion.Twist", {{"linear", kVec3Schema}, {"angular", kVec3Schema}})},
  };
  return s;
}

std::string Header(const std_msgs::Header& h) { return "\"timestamp\":" + Time(h.stamp) + ",\"frame_id\":" + Str(h.frame_id); }

}  // namespace

FoxgloveSink::FoxgloveSink(const fs::path& path, const rosbag2::McapWriterOptions& options) : writer_(path, options) {}

void FoxgloveSink::Emit(const std::string& topic, const std::string& schema, TimeNs t_ns, const std::string& json) {
  auto ch = channels_.find(topic);
  if (ch == channels_.end()) {
    auto s = schemas_.find(schema);
    if (s == schemas_.end()) s = schemas_.emplace(schema, writer_.AddSchema(schema, "jsonschema", Schemas().at(schema))).first;
    ch = channels_.emplace(topic, writer_.AddChannel(topic, "json", s->second)).first;
  }
  const std::uint64_t t = static_cast<std::uint64_t>(std::max<TimeNs>(t_ns, 0));
  writer_.Write(ch->second, t, t, json);
  counter_.Count(topic, schema);
}

void FoxgloveSink::Write(const std::string& topic, TimeNs t_ns, const sensor_msgs::Image& m, bool) {
  Emit(topic, "foxglove.RawImage", t_ns,
       "{" + Header(m.header) + ",\"width\":" + std::to_string(m.width) + ",\"height\":" + std::to_string(m.height) +
           ",\"encoding\":" + Str(m.encoding) + ",\"step\":" + std::to_string(m.step) +
           ",\"data\":" + Base64(m.data.data(), m.data.size()) + "}");
}

void FoxgloveSink::Write(const std::string& topic, TimeNs t_ns, const sensor_msgs::CameraInfo& m, bool) {
  auto nums = [](const auto& a) { return Array(a, [](double v) { return Num(v); }); };
  Emit(topic, "foxglove.CameraCalibration", t_ns,
       "{" + Header(m.header) + ",\"width\":" + std::to_string(m.width) + ",\"height\":" + std::to_string(m.height) +
           ",\"distortion_model\":" + Str(m.distortion_model) + ",\"D\":" + nums(m.D) + ",\"K\":" + nums(m.K) +
           ",\"R\":" + nums(m.R) + ",\"P\":" + nums(m.P) + "}");
}

void FoxgloveSink::Write(const std::string& topic, TimeNs t_ns, const sensor_msgs::LaserScan& m, bool) {
  // foxglove.LaserScan spaces the beams evenly from start_angle to end_angle (inclusive).
  const double end = m.ranges.empty() ? m.angle_min : m.angle_min + m.angle_increment * (m.ranges.size() - 1);
  geometry_msgs::Pose identity;
  identity.orientation.w = 1.0;
  Emit(topic, "foxglove.LaserScan", t_ns,
       "{" + Header(m.header) + ",\"pose\":" + PoseJson(identity) + ",\"start_angle\":" + NumF(m.angle_min) +
           ",\"end_angle\":" + Num(end) + ",\"ranges\":" + Array(m.ranges, [](float v) { return NumF(v); }) +
           ",\"intensities\":" + Array(m.intensities, [](float v) { return NumF(v); }) + "}");
}

void FoxgloveSink::Write(const std::string& topic, TimeNs t_ns, const nav_msgs::Odometry& m, bool) {
  Emit(topic, "foxglove.PoseInFrame", t_ns, "{" + Header(m.header) + ",\"pose\":" + PoseJson(m.pose.pose) + "}");
}

void FoxgloveSink::Write(const std::string& topic, TimeNs t_ns, const geometry_msgs::PoseStamped& m, bool) {
  Emit(topic, "foxglove.PoseInFrame", t_ns, "{" + Header(m.header) + ",\"pose\":" + PoseJson(m.pose) + "}");
}

void FoxgloveSink::Write(const std::string& topic, TimeNs t_ns, const geometry_msgs::Twist& m, bool) {
  Emit(topic, "fusion.Twist", t_ns,
       "{\"linear\":" + Vec3(m.linear.x, m.linear.y, m.linear.z) + ",\"angular\":" + Vec3(m.angular.x, m.angular.y, m.angular.z) +
           "}");
}

void FoxgloveSink::Write(const std::string& topic, TimeNs t_ns, const tf2_msgs::TFMessage& m, bool) {
  Emit(topic, "foxglove.FrameTransforms", t_ns,
       "{\"transforms\":" + Array(m.transforms, [](const geometry_msgs::TransformStamped& t) {
         return "{\"timestamp\":" + Time(t.header.stamp) + ",\"parent_frame_id\":" + Str(t.header.frame_id) +
                ",\"child_frame_id\":" + Str(t.child_frame_id) + ",\"translation\":" +
                Vec3(t.transform.translation.x, t.transform.translation.y, t.transform.translation.z) +
                ",\"rotation\":" + Quat(t.transform.rotation) + "}";
       }) + "}");
}

void FoxgloveSink::Write(const std::string& topic, TimeNs t_ns, const nav_msgs::OccupancyGrid& m, bool) {
  // Grid cells as int8 (-1 unknown, 0..100), row 0 at the origin, as nav_msgs/OccupancyGrid.
  constexpr int kNumericTypeInt8 = 2;  // foxglove.NumericType.INT8
  Emit(topic, "foxglove.Grid", t_ns,
       "{" + Header(m.header) + ",\"pose\":" + PoseJson(m.info.origin) + ",\"column_count\":" + std::to_string(m.info.width) +
           ",\"cell_size\":{\"x\":" + NumF(m.info.resolution) + ",\"y\":" + NumF(m.info.resolution) +
           "},\"row_stride\":" + std::to_string(m.info.width) + ",\"cell_stride\":1,\"fields\":[{\"name\":\"occupancy\",\"offset\":0,\"type\":" +
           std::to_string(kNumericTypeInt8) + "}],\"data\":" +
           Base64(reinterpret_cast<const std::uint8_t*>(m.data.data()), m.data.size()) + "}");
}

void FoxgloveSink::WriteExtras(TimeNs t_ns, const FoxgloveExtras& e) {
  if (!e.path_frame.empty() && !e.path.empty())
    Emit("/path", "foxglove.PosesInFrame", t_ns,
         "{\"timestamp\":" + TimeNsJson(t_ns) + ",\"frame_id\":" + Str(e.path_frame) +
             ",\"poses\":" + Array(e.path, [](const Pose2& p) { return PlanarPoseJson(p); }) + "}");
  if (e.footprint_base.size() >= 3) {
    std::vector<Vec2> closed = e.footprint_base;
    closed.push_back(e.footprint_base.front());
    geometry_msgs::Pose identity;
    identity.orientation.w = 1.0;
    constexpr int kLineStrip = 0;  // foxglove.LinePrimitive.Type.LINE_STRIP
    Emit("/footprint", "foxglove.SceneUpdate", t_ns,
         "{\"deletions\":[],\"entities\":[{\"timestamp\":" + TimeNsJson(t_ns) + ",\"frame_id\":" + Str(e.base_frame) +
             ",\"id\":\"footprint\",\"lifetime\":{\"sec\":0,\"nsec\":0},\"frame_locked\":true,\"metadata\":[],\"arrows\":[],\"cubes\":[],\"spheres\":[],\"cylinders\":[],\"triangles\":[],\"texts\":[],\"models\":[],\"lines\":[{\"type\":" +
             std::to_string(kLineStrip) + ",\"pose\":" + PoseJson(identity) +
             ",\"thickness\":0.02,\"scale_invariant\":false,\"points\":" +
             Array(closed, [](const Vec2& v) { return Vec3(v.x(), v.y(), 0.0); }) +
             ",\"color\":{\"r\":1,\"g\":0.5,\"b\":0,\"a\":1},\"colors\":[],\"indices\":[]}]}]}");
  }
}

}  // namespace fusion::ros::internal
