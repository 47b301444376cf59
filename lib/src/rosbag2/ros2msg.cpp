#include "fusion/rosbag2/ros2msg.hpp"

#include <map>
#include <set>
#include <sstream>

namespace fusion::rosbag2 {

namespace {

// The .msg texts (ROS 2 Humble / Jazzy; comments left out).
const std::map<std::string, std::string>& Definitions() {
  static const std::map<std::string, std::string> defs = {
      {"builtin_interfaces/msg/Time", "int32 sec\nuint32 nanosec\n"},
      {"std_msgs/msg/Header", "builtin_interfaces/Time stamp\nstring frame_id\n"},
      {"sensor_msgs/msg/Image",
       "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\nuint32 step\nuint8[] data\n"},
      {"sensor_msgs/msg/CompressedImage", "std_msgs/Header header\nstring format\nuint8[] data\n"},
      {"sensor_msgs/msg/RegionOfInterest",
       "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n"},
      {"sensor_msgs/msg/CameraInfo",
       "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] d\nfloat64[9] k\n"
       "float64[9] r\nfloat64[12] p\nuint32 binning_x\nuint32 binning_y\nRegionOfInterest roi\n"},
      {"sensor_msgs/msg/LaserScan",
       "std_msgs/Header header\nfloat32 angle_min\nfloat32 angle_max\nfloat32 angle_increment\nfloat32 time_increment\n"
       "float32 scan_time\nfloat32 range_min\nfloat32 range_max\nfloat32[] ranges\nfloat32[] intensities\n"},
      {"geometry_msgs/msg/Point", "float64 x\nfloat64 y\nfloat64 z\n"},
      {"geometry_msgs/msg/Vector3", "float64 x\nfloat64 y\nfloat64 z\n"},
      {"geometry_msgs/msg/Quaternion", "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"},
      {"geometry_msgs/msg/Pose", "Point position\nQuaternion orientation\n"},
      {"geometry_msgs/msg/PoseWithCovariance", "Pose pose\nfloat64[36] covariance\n"},
      {"geometry_msgs/msg/PoseStamped", "std_msgs/Header header\nPose pose\n"},
      {"geometry_msgs/msg/Twist", "Vector3 linear\nVector3 angular\n"},
      {"geometry_msgs/msg/TwistWithCovariance", "Twist twist\nfloat64[36] covariance\n"},
      {"geometry_msgs/msg/TwistStamped", "std_msgs/Header header\nTwist twist\n"},
      {"geometry_msgs/msg/Transform", "Vector3 translation\nQuaternion rotation\n"},
      {"geometry_msgs/msg/TransformStamped", "std_msgs/Header header\nstring child_frame_id\nTransform transform\n"},
      {"nav_msgs/msg/Odometry",
       "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
       "geometry_msgs/TwistWithCovariance twist\n"},
      {"nav_msgs/msg/MapMetaData",
       "builtin_interfaces/Time map_load_time\nfloat32 resolution\nuint32 width\nuint32 height\ngeometry_msgs/Pose origin\n"},
      {"nav_msgs/msg/OccupancyGrid", "std_msgs/Header header\nMapMetaData info\nint8[] data\n"},
      {"tf2_msgs/msg/TFMessage", "geometry_msgs/TransformStamped[] transforms\n"},
  };
  return defs;
}

const std::set<std::string>& Primitives() {
  static const std::set<std::string> p = {"bool",  "byte",   "char",  "float32", "float64", "int8",   "uint8", "int16",
                                          "uint16", "int32", "uint32", "int64",   "uint64",  "string", "wstring"};
  return p;
}

struct Field {
  std::string type;   // as written, without the array part: "Point", "std_msgs/Header", "float64"
  std::string array;  // "", "[]" (also bounded sequences), "[N]"
  std::string name;
  std::string base() const {
    const auto slash = type.rfind('/');
    std::string b = slash == std::string::npos ? type : type.substr(slash + 1);
    if (b == "byte" || b == "char") b = "uint8";
    return b;
  }
  std::string Text() const { return type + array + " " + name; }
};

std::string Trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return std::string();
  return s.substr(a, s.find_last_not_of(" \t\r") - a + 1);
}

std::vector<Field> ParseFields(const std::string& text) {
  std::vector<Field> fields;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    const auto hash = line.find('#');
    if (hash != std::string::npos) line = line.substr(0, hash);
    line = Trim(line);
    if (line.empty()) continue;
    std::istringstream ls(line);
    std::string type, rest;
    ls >> type;
    std::getline(ls, rest);
    rest = Trim(rest);
    if (rest.find('=') != std::string::npos) continue;  // a constant
    Field f;
    const auto bound = type.find("<=");
    const auto bracket = type.find('[');
    if (bracket != std::string::npos) {
      f.array = type.substr(bracket);
      if (f.array.find("<=") != std::string::npos) f.array = "[]";  // bounded sequence: same wire form
      type = type.substr(0, bracket);
    } else if (bound != std::string::npos) {
      type = type.substr(0, bound);  // bounded string
    }
    const auto b2 = type.find("<=");
    if (b2 != std::string::npos) type = type.substr(0, b2);
    f.type = type;
    std::istringstream rs(rest);
    rs >> f.name;
    fields.push_back(f);
  }
  return fields;
}

// "pkg/msg/T" of a field type used in the definition of `owner` (same package when unqualified).
std::string Resolve(const std::string& field_type, const std::string& owner) {
  if (field_type.find('/') == std::string::npos) return owner.substr(0, owner.find('/')) + "/msg/" + field_type;
  return Ros2TypeName(field_type);
}

void Dependencies(const std::string& type, std::vector<std::string>* order, std::set<std::string>* seen) {
  for (const Field& f : ParseFields(Definitions().at(type))) {
    if (Primitives().count(f.type)) continue;
    const std::string dep = Resolve(f.type, type);
    if (seen->insert(dep).second) {
      order->push_back(dep);
      Dependencies(dep, order, seen);
    }
  }
}

std::string BaseName(const std::string& type) {
  const auto slash = type.rfind('/');
  return slash == std::string::npos ? type : type.substr(slash + 1);
}

}  // namespace

std::string Ros1TypeName(const std::string& type) {
  const auto p = type.find("/msg/");
  return p == std::string::npos ? type : type.substr(0, p) + "/" + type.substr(p + 5);
}

std::string Ros2TypeName(const std::string& type) {
  if (type.find("/msg/") != std::string::npos) return type;
  const auto slash = type.find('/');
  return slash == std::string::npos ? type : type.substr(0, slash) + "/msg/" + type.substr(slash + 1);
}

std::optional<std::string> Ros2MessageDefinition(const std::string& type) {
  const std::string name = Ros2TypeName(type);
  if (!Definitions().count(name)) return std::nullopt;
  std::string text = Definitions().at(name);
  std::vector<std::string> deps;
  std::set<std::string> seen = {name};
  Dependencies(name, &deps, &seen);
  // "MSG: pkg/Type" (without "/msg/"): the form @foxglove/rosmsg, Foxglove's parser, resolves.
  for (const std::string& d : deps) text += std::string(80, '=') + "\nMSG: " + Ros1TypeName(d) + "\n" + Definitions().at(d);
  return text;
}

std::string Ros2SchemaMismatch(const std::string& type, const std::string& encoding, const std::string& data) {
  const std::string name = Ros2TypeName(type);
  if (!Definitions().count(name)) return "no decoder for the type " + name;
  if (data.empty()) return std::string();  // no definition stored: the type is known by name
  if (encoding != "ros2msg") return "schema encoding '" + encoding + "' is not ros2msg";
  // Sections of the stored definition, by the base name of their type.
  std::map<std::string, std::vector<Field>> sections;
  std::vector<Field> top;
  {
    std::istringstream in(data);
    std::string line, current, text;
    bool in_top = true;
    auto close = [&] {
      if (in_top) top = ParseFields(text);
      else sections[BaseName(current)] = ParseFields(text);
      text.clear();
    };
    while (std::getline(in, line)) {
      const std::string t = Trim(line);
      if (t.size() >= 3 && t.find_first_not_of('=') == std::string::npos) {
        close();
        in_top = false;
        current.clear();
        continue;
      }
      if (!in_top && current.empty() && t.rfind("MSG:", 0) == 0) {
        current = Trim(t.substr(4));
        continue;
      }
      text += line + "\n";
    }
    close();
  }
  // Compare our type tree with theirs.
  std::vector<std::pair<std::string, const std::vector<Field>*>> todo = {{name, &top}};
  std::set<std::string> done;
  while (!todo.empty()) {
    const auto [ours_name, theirs] = todo.back();
    todo.pop_back();
    if (!done.insert(ours_name).second) continue;
    const std::vector<Field> ours = ParseFields(Definitions().at(ours_name));
    if (theirs->size() != ours.size())
      return ours_name + " has " + std::to_string(theirs->size()) + " fields in the schema, " + std::to_string(ours.size()) +
             " in the definition we decode";
    for (std::size_t i = 0; i < ours.size(); ++i) {
      const Field& a = ours[i];
      const Field& b = (*theirs)[i];
      if (a.base() != b.base() || a.array != b.array || a.name != b.name)
        return ours_name + " field " + std::to_string(i + 1) + " is '" + b.Text() + "' in the schema, '" + a.Text() +
               "' in the definition we decode";
      if (Primitives().count(a.type)) continue;
      const std::string dep = Resolve(a.type, ours_name);
      const auto it = sections.find(BaseName(dep));
      if (it == sections.end()) return "the schema has no definition of " + dep + " (field " + a.name + ")";
      todo.emplace_back(dep, &it->second);
    }
  }
  return std::string();
}

}  // namespace fusion::rosbag2
