#include "fusion/ros/bag_import.hpp"

#include <console_bridge/console.h>
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/Twist.h>
#include <geometry_msgs/TwistStamped.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/exceptions.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/LaserScan.h>
#include <sensor_msgs/image_encodings.h>
#include <tf2/buffer_core.h>
#include <tf2/exceptions.h>
#include <tf2_msgs/TFMessage.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <sstream>
#include <tuple>

#include "fusion/core/error.hpp"
#include "fusion/core/progress.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/map.hpp"
#include "fusion/io/streams.hpp"
#include "fusion/io/yaml.hpp"
#include "fusion/ros/convert.hpp"
#include "ros/bag_internal.hpp"
#include "ros/bag_source.hpp"

namespace fs = std::filesystem;

namespace fusion::ros {

namespace internal {

void OpenBagForReading(const fs::path& path, rosbag::Bag* bag) {
  const std::string p = path.string();
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(p + ": no such bag file");
  CheckRos1BagRecords(path);
  // rosbag reports damage through console_bridge on stderr ("Error:   Received an invalid TCPROS
  // header ...") before it throws: the exception becomes the tool's one line, the log is noise.
  console_bridge::setLogLevel(console_bridge::CONSOLE_BRIDGE_LOG_NONE);
  try {
    bag->open(p, rosbag::bagmode::Read);
  } catch (const rosbag::BagUnindexedException&) {
    throw InputError(p + ": the bag is unindexed (its recording was not closed cleanly, so it has no index); "
                     "`rosbag reindex " + p + "` would rebuild the index from the messages in its chunks "
                     "(keeping the original as .orig.bag), and the reindexed bag can then be imported");
  } catch (const rosbag::BagIOException& e) {
    throw InputError(p + ": the bag is truncated (" + e.what() + "): it ends before the index its header points to; "
                     "`rosbag reindex " + p + "` would rebuild the index from the chunks that are complete "
                     "(dropping the cut-off tail, keeping the original as .orig.bag)");
  } catch (const rosbag::BagException& e) {
    throw InputError(p + ": not a readable ROS 1 bag (" + e.what() + ")");
  }
}

std::string BagReadFailure(const fs::path& path, const std::string& what) {
  return path.string() + ": the bag is truncated or corrupt (" + what + "); `rosbag reindex " + path.string() +
         "` would rebuild its index from the chunks that are intact";
}

}  // namespace internal

namespace {

namespace enc = sensor_msgs::image_encodings;

const char* const kImage = "sensor_msgs/Image";
const char* const kCompressedImage = "sensor_msgs/CompressedImage";
const char* const kCameraInfo = "sensor_msgs/CameraInfo";
const char* const kLaserScan = "sensor_msgs/LaserScan";
const char* const kOdometry = "nav_msgs/Odometry";
const char* const kPoseStamped = "geometry_msgs/PoseStamped";
const char* const kTwist = "geometry_msgs/Twist";
const char* const kTwistStamped = "geometry_msgs/TwistStamped";
const char* const kOccupancyGrid = "nav_msgs/OccupancyGrid";
const char* const kTfMessage = "tf2_msgs/TFMessage";

bool IsDepthEncoding(const std::string& e) { return e == enc::TYPE_16UC1 || e == enc::MONO16 || e == enc::TYPE_32FC1; }
bool IsCameraEncoding(const std::string& e) { return e == enc::MONO8 || e == enc::BGR8 || e == enc::RGB8; }

// "/camera1/depth/image_rect_raw" -> "/camera1/depth"; "/image" -> "".
std::string Namespace(const std::string& topic) {
  const auto slash = topic.find_last_of('/');
  return slash == std::string::npos ? std::string() : topic.substr(0, slash);
}

// A topic as a stream folder name: leading '/' dropped, other characters outside [A-Za-z0-9_-]
// become '_'.
std::string Sanitise(const std::string& topic) {
  std::string s;
  for (char c : topic) {
    if (s.empty() && c == '/') continue;
    s += (std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-') ? c : '_';
  }
  return s.empty() ? "stream" : s;
}

bool IsImageType(const std::string& datatype) { return datatype == kImage || datatype == kCompressedImage; }

// image_transport's compressedDepth in PNG (the only compression its older versions have, and
// the default of the newer ones, which write "compressedDepth png").
bool IsCompressedDepthPng(const BagTopic& t) {
  return t.datatype == kCompressedImage && (t.compression == "compressedDepth" || t.compression == "compressedDepth png") &&
         (t.image_encoding == enc::TYPE_16UC1 || t.image_encoding == enc::MONO16 || t.image_encoding == enc::TYPE_32FC1);
}

// The Image topic an image_transport topic was published from: /cam/depth/image_rect_raw for
// /cam/depth/image_rect_raw/compressedDepth; an Image topic is its own.
std::string ImageTopicOf(const BagTopic& t) {
  if (t.datatype == kCompressedImage) {
    const auto slash = t.topic.find_last_of('/');
    if (slash != std::string::npos && slash > 0) return t.topic.substr(0, slash);
  }
  return t.topic;
}

// Streams a ROS type can feed, given the first image's encoding.
std::optional<io::StreamType> NaturalType(const BagTopic& t) {
  if (t.datatype == kImage) {
    if (IsDepthEncoding(t.image_encoding)) return io::StreamType::kDepth;
    if (IsCameraEncoding(t.image_encoding)) return io::StreamType::kCamera;
    return std::nullopt;
  }
  if (t.datatype == kCompressedImage) {
    if (IsCompressedDepthPng(t)) return io::StreamType::kDepth;
    return std::nullopt;
  }
  if (t.datatype == kLaserScan) return io::StreamType::kScan;
  if (t.datatype == kOdometry) return io::StreamType::kOdometry;
  if (t.datatype == kPoseStamped) return io::StreamType::kPose;
  if (t.datatype == kTwist || t.datatype == kTwistStamped) return io::StreamType::kCmdVel;
  return std::nullopt;
}

bool Accepts(io::StreamType type, const std::string& datatype) {
  switch (type) {
    case io::StreamType::kCamera: return datatype == kImage;
    case io::StreamType::kDepth: return IsImageType(datatype);
    case io::StreamType::kScan: return datatype == kLaserScan;
    case io::StreamType::kOdometry: return datatype == kOdometry;
    case io::StreamType::kPose: return datatype == kPoseStamped;
    case io::StreamType::kCmdVel: return datatype == kTwist || datatype == kTwistStamped;
    case io::StreamType::kTracks: return false;  // no ROS message type imports as tracks
  }
  return false;
}

bool ValidStreamName(const std::string& s) {
  if (s.empty() || s[0] == '.' || s == "map") return false;
  return std::all_of(s.begin(), s.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-' || c == '.';
  });
}

// Sorts records by time (stable) and drops repeated timestamps, keeping the first; returns how
// many were dropped.
template <typename Record>
std::size_t SortUnique(std::vector<Record>* records) {
  std::stable_sort(records->begin(), records->end(), [](const Record& a, const Record& b) { return a.t_ns < b.t_ns; });
  const std::size_t before = records->size();
  records->erase(std::unique(records->begin(), records->end(),
                             [](const Record& a, const Record& b) { return a.t_ns == b.t_ns; }),
                 records->end());
  return before - records->size();
}

bool SameTransform(const geometry_msgs::Transform& a, const geometry_msgs::Transform& b) {
  const double d[7] = {a.translation.x - b.translation.x, a.translation.y - b.translation.y,
                       a.translation.z - b.translation.z, a.rotation.x - b.rotation.x,
                       a.rotation.y - b.rotation.y,       a.rotation.z - b.rotation.z,
                       a.rotation.w - b.rotation.w};
  return std::all_of(std::begin(d), std::end(d), [](double v) { return std::abs(v) <= kTfStaticTolerance; });
}

// Frames above `frame` in a child -> parent map (its parent, the parent's parent, ...).
std::set<std::string> Ancestors(const std::map<std::string, std::string>& parent_of, const std::string& frame) {
  std::set<std::string> up;
  for (auto it = parent_of.find(frame); it != parent_of.end() && up.insert(it->second).second; it = parent_of.find(it->second)) {
  }
  return up;
}

std::string Where(const fs::path& bag, const std::string& topic, std::size_t index) {
  return bag.string() + ": " + topic + " message #" + std::to_string(index);
}

}  // namespace

const BagTopic* BagInfo::Find(const std::string& topic) const {
  for (const auto& t : topics)
    if (t.topic == topic) return &t;
  return nullptr;
}

BagInfo InspectBag(const fs::path& path) {
  const auto source = internal::OpenBagSource(path);
  BagInfo info;
  info.path = path;
  try {
    internal::MessageView all = source->View({});
    info.messages = all.size();
    if (info.messages > 0) {
      info.begin_ns = FromRosTime(all.getBeginTime());
      info.end_ns = FromRosTime(all.getEndTime());
    }
    for (BagTopic& t : source->Topics()) {
      if (t.datatype == kImage && t.messages > 0) {
        for (const internal::BagMessage& m : source->View({t.topic})) {
          const auto image = m.instantiate<sensor_msgs::Image>();
          if (image) t.image_encoding = image->encoding;
          break;
        }
      }
      if (t.datatype == kCompressedImage && t.messages > 0) {
        boost::shared_ptr<sensor_msgs::CompressedImage> image;
        for (const internal::BagMessage& m : source->View({t.topic})) {
          image = m.instantiate<sensor_msgs::CompressedImage>();
          break;
        }
        if (image) {
          // "16UC1; compressedDepth png": the encoding, then the compression after "; ".
          const auto semi = image->format.find(';');
          t.image_encoding = image->format.substr(0, semi);
          if (semi != std::string::npos) {
            std::string rest = image->format.substr(semi + 1);
            while (!rest.empty() && rest.front() == ' ') rest.erase(rest.begin());
            t.compression = rest;
          }
        }
      }
      if (t.datatype == kTfMessage && (t.topic == "/tf" || t.topic == "/tf_static")) {
        // Every edge, and whether it ever changes (a mount re-published on /tf does not).
        std::map<std::pair<std::string, std::string>, std::pair<TfEdge, geometry_msgs::Transform>> edges;
        for (const internal::BagMessage& m : source->View({t.topic})) {
          const auto tf = m.instantiate<tf2_msgs::TFMessage>();
          if (!tf) continue;
          for (const auto& e : tf->transforms) {
            auto [it, inserted] = edges.try_emplace({e.header.frame_id, e.child_frame_id});
            auto& [edge, first] = it->second;
            if (inserted) {
              edge.topic = t.topic;
              edge.parent = e.header.frame_id;
              edge.child = e.child_frame_id;
              first = e.transform;
              geometry_msgs::Transform identity;
              identity.rotation.w = 1.0;
              edge.identity = SameTransform(e.transform, identity);
            } else if (edge.constant && !SameTransform(first, e.transform)) {
              edge.constant = false;
            }
            ++edge.messages;
          }
        }
        for (auto& [key, value] : edges) info.tf_edges.push_back(value.first);
        std::sort(info.tf_edges.begin(), info.tf_edges.end(), [](const TfEdge& a, const TfEdge& b) {
          return std::tie(a.child, a.parent, a.topic) < std::tie(b.child, b.parent, b.topic);
        });
      }
      info.topics.push_back(std::move(t));
    }
  } catch (const rosbag::BagException& e) {
    throw InputError(internal::BagReadFailure(path, e.what()));
  } catch (const ::ros::Exception& e) {
    throw InputError(internal::BagReadFailure(path, e.what()));
  }
  return info;
}

void TopicMapping::Validate(const std::string& where) const {
  std::set<std::string> names;
  auto add_name = [&](const std::string& name) {
    if (!ValidStreamName(name))
      throw InputError(where + ": stream name '" + name + "' is not a valid folder name (letters, digits, _ - .; not 'map')");
    if (!names.insert(name).second) throw InputError(where + ": stream name '" + name + "' is used twice");
  };
  for (const auto& s : streams) {
    add_name(s.stream);
    if (s.type == io::StreamType::kCamera || s.type == io::StreamType::kDepth) {
      if (s.camera_info.empty()) throw InputError(where + ": stream " + s.stream + " needs a camera_info topic");
    }
    if (s.type == io::StreamType::kDepth && !(s.depth_scale > 0.0))
      throw InputError(where + ": stream " + s.stream + ": depth_scale must be positive");
  }
  if (pose_from_tf) {
    add_name(pose_from_tf->stream);
    if (pose_from_tf->parent.empty() || pose_from_tf->child.empty() || pose_from_tf->parent == pose_from_tf->child)
      throw InputError(where + ": pose_from_tf needs two different frames (parent, child)");
  }
}

namespace {

// The physical camera of a depth topic: the namespace above the image's folder (/camera for
// /camera/depth/image_rect_raw, /camera/aligned_depth_to_color/image_raw and
// /camera/depth/image_rect_raw/compressedDepth).
std::string CameraOf(const BagTopic& t) { return Namespace(Namespace(ImageTopicOf(t))); }

// Depth registered to another sensor's image (realsense2_camera's aligned_depth_to_color,
// openni's depth_registered, Azure Kinect's depth_to_rgb): the same measurements resampled, so
// the camera's own is preferred.
bool IsRegisteredDepth(const BagTopic& t) {
  const std::string folder = Namespace(ImageTopicOf(t));
  const std::string leaf = folder.substr(folder.find_last_of('/') + 1);
  return leaf.rfind("aligned_depth_to_", 0) == 0 || leaf.rfind("depth_to_", 0) == 0 ||
         leaf.find("registered") != std::string::npos;
}

// Lower is preferred: own depth, a raw Image, 16-bit, a *_raw topic; then the name.
std::tuple<bool, bool, bool, bool, std::string> DepthPreference(const BagTopic& t) {
  const std::string image = ImageTopicOf(t);
  const bool raw_name = image.size() >= 4 && image.compare(image.size() - 4, 4, "_raw") == 0;
  return {IsRegisteredDepth(t), t.datatype != kImage, t.image_encoding == enc::TYPE_32FC1, !raw_name, t.topic};
}

}  // namespace

TopicMapping AutoMapping(const BagInfo& info) {
  TopicMapping m;
  auto ignore = [&](const BagTopic& t, const std::string& why) {
    m.ignored.push_back(t.topic + " (" + t.datatype + "): " + why);
  };
  // One depth stream per physical camera.
  std::map<std::string, const BagTopic*> depth_of_camera;
  for (const auto& t : info.topics) {
    if (t.messages == 0 || NaturalType(t) != io::StreamType::kDepth) continue;
    const BagTopic* ci = info.Find(Namespace(ImageTopicOf(t)) + "/camera_info");
    if (!ci || ci->datatype != kCameraInfo || ci->messages == 0) continue;  // reported below
    auto [it, inserted] = depth_of_camera.emplace(CameraOf(t), &t);
    if (!inserted && DepthPreference(t) < DepthPreference(*it->second)) it->second = &t;
  }
  // Image streams are named by their namespace; namespaces that hold two mapped image topics
  // fall back to the full topic name for both.
  auto mapped_image = [&](const BagTopic& t) {
    const auto type = NaturalType(t);
    if (!type || !IsImageType(t.datatype)) return false;
    if (*type != io::StreamType::kDepth) return true;
    const auto it = depth_of_camera.find(CameraOf(t));
    return it != depth_of_camera.end() && it->second == &t;
  };
  std::map<std::string, int> image_namespaces;
  for (const auto& t : info.topics)
    if (mapped_image(t)) ++image_namespaces[Namespace(ImageTopicOf(t))];
  std::set<std::string> used;
  auto unique_name = [&](std::string name) {
    if (name == "map") name = "map_stream";
    std::string candidate = name;
    for (int k = 2; used.count(candidate); ++k) candidate = name + "_" + std::to_string(k);
    used.insert(candidate);
    return candidate;
  };
  bool any_pose_topic = false;
  std::vector<const BagTopic*> grids;
  for (const auto& t : info.topics) {
    if (t.messages == 0) {
      ignore(t, "no messages");
      continue;
    }
    if (t.datatype == kCameraInfo) continue;  // consumed with its image topic (or reported below)
    if (t.datatype == kTfMessage) {
      if (t.topic == "/tf_static") m.tf_static = t.topic;
      else if (t.topic != "/tf") ignore(t, "TF messages are read from /tf and /tf_static only");
      continue;
    }
    if (t.datatype == kOccupancyGrid) {
      grids.push_back(&t);
      continue;
    }
    const auto type = NaturalType(t);
    if (!type) {
      if (t.datatype == kImage) ignore(t, "image encoding '" + t.image_encoding + "' is not supported (16UC1, 32FC1, mono8, bgr8, rgb8)");
      else if (t.datatype == kCompressedImage)
        ignore(t, "format '" + t.image_encoding + (t.compression.empty() ? "" : "; " + t.compression) +
                      "' is not supported (image_transport's compressedDepth PNG of 16UC1 or 32FC1 depth)");
      else ignore(t, "no stream type of the log contract holds this message type");
      continue;
    }
    TopicStream s;
    s.topic = t.topic;
    s.type = *type;
    if (IsImageType(t.datatype)) {
      const std::string ns = Namespace(ImageTopicOf(t));
      const std::string info_topic = ns + "/camera_info";
      const BagTopic* ci = info.Find(info_topic);
      if (!ci || ci->datatype != kCameraInfo || ci->messages == 0) {
        ignore(t, "no sensor_msgs/CameraInfo on " + info_topic + " (a topics file can name one)");
        continue;
      }
      if (!mapped_image(t)) {
        const BagTopic* chosen = depth_of_camera.at(CameraOf(t));
        ignore(t, "camera " + (CameraOf(t).empty() ? std::string("/") : CameraOf(t)) + " is mapped once, from " +
                      chosen->topic + " (its own depth, raw before compressed, 16UC1 before 32FC1); a topics file can choose this one");
        continue;
      }
      s.camera_info = info_topic;
      s.stream = unique_name(Sanitise(!ns.empty() && image_namespaces[ns] == 1 ? ns : ImageTopicOf(t)));
    } else {
      s.stream = unique_name(Sanitise(t.topic));
    }
    if (s.type == io::StreamType::kPose) any_pose_topic = true;
    m.streams.push_back(std::move(s));
  }
  for (const auto& t : info.topics) {
    if (t.datatype != kCameraInfo || t.messages == 0) continue;
    const bool used_info = std::any_of(m.streams.begin(), m.streams.end(),
                                       [&](const TopicStream& s) { return s.camera_info == t.topic; });
    if (!used_info) ignore(t, "no image topic beside it");
  }
  // /tf: the robot's pose (map -> base_link) and the mounts re-published on it.
  if (const BagTopic* tf = info.Find("/tf"); tf && tf->datatype == kTfMessage && tf->messages > 0) {
    std::map<std::string, std::string> parent_of;
    for (const TfEdge& e : info.tf_edges) parent_of[e.child] = e.parent;
    const TfPoseSource pose;
    const std::set<std::string> above_base = Ancestors(parent_of, pose.child);
    const bool has_pose_chain = above_base.count(pose.parent) > 0;
    std::vector<std::string> uses;
    // map -> odom as an identity on /tf_static beside an odometry topic (what fusion-export writes
    // for a log with odometry and no pose): map -> base_link would only repeat the odometry.
    const bool odometry_mapped = std::any_of(m.streams.begin(), m.streams.end(),
                                             [](const TopicStream& s) { return s.type == io::StreamType::kOdometry; });
    const bool map_is_odom = std::any_of(info.tf_edges.begin(), info.tf_edges.end(), [&](const TfEdge& e) {
      return e.topic == "/tf_static" && e.parent == pose.parent && e.constant && e.identity && above_base.count(e.child);
    });
    if (any_pose_topic) {
      ignore(*tf, "a geometry_msgs/PoseStamped topic gives the pose stream");
    } else if (has_pose_chain && odometry_mapped && map_is_odom) {
      ignore(*tf, pose.parent + " -> " + pose.child + " is the odometry (an identity " + pose.parent +
                      " -> odom on /tf_static): no pose stream");
    } else if (has_pose_chain) {
      m.pose_from_tf = pose;
      uses.push_back("the pose stream");
    }
    const bool mounts = std::any_of(info.tf_edges.begin(), info.tf_edges.end(), [&](const TfEdge& e) {
      return e.topic == tf->topic && e.constant && e.child != pose.child && !above_base.count(e.child);
    });
    if (mounts) {
      m.tf_mounts = tf->topic;
      uses.push_back("mounts");
    }
    if (!any_pose_topic && !has_pose_chain && !mounts)
      ignore(*tf, "no " + pose.parent + " -> " + pose.child + " chain and no transform that stays the same");
  }
  if (m.pose_from_tf) m.pose_from_tf->stream = unique_name(m.pose_from_tf->stream);
  for (const BagTopic* g : grids) {
    const bool is_map = g->topic == "/map" || (grids.size() == 1);
    if (is_map && !m.map) m.map = g->topic;
    else ignore(*g, "only the static map (/map) is imported, to map/");
  }
  m.Validate(info.path.string() + ": auto-detected topics");
  return m;
}

TopicMapping ReadTopicMapping(const fs::path& yaml, const BagInfo& info) {
  const YAML::Node root_node = io::LoadYamlFile(yaml);
  io::StrictMap root(root_node, yaml.string());
  TopicMapping m;
  const std::string time_source = root.Get<std::string>("time_source", "header");
  if (time_source == "header") m.time_source = TimeSource::kHeader;
  else if (time_source == "bag") m.time_source = TimeSource::kBag;
  else throw InputError(root.WhereKey("time_source") + ": '" + time_source + "' is not header or bag");

  auto require_topic = [&](const std::string& topic, const std::string& where, const std::vector<std::string>& types) {
    const BagTopic* t = info.Find(topic);
    if (!t) throw InputError(where + ": topic " + topic + " is not in " + info.path.string());
    if (std::find(types.begin(), types.end(), t->datatype) == types.end())
      throw InputError(where + ": topic " + topic + " is " + t->datatype + ", not " + types.front());
    return t;
  };

  const YAML::Node streams = root.Node("streams");
  if (!streams.IsMap()) throw InputError(root.WhereKey("streams") + ": expected a mapping of stream name -> topic");
  for (const auto& kv : streams) {
    const std::string name = io::As<std::string>(kv.first, root.WhereKey("streams"));
    io::StrictMap s(kv.second, root.WhereKey("streams") + "." + name);
    TopicStream ts;
    ts.stream = name;
    ts.topic = s.Required<std::string>("topic");
    const BagTopic* t = info.Find(ts.topic);
    if (!t) throw InputError(s.WhereKey("topic") + ": topic " + ts.topic + " is not in " + info.path.string());
    if (s.Has("type")) {
      const std::string type = s.Required<std::string>("type");
      const auto parsed = io::ParseStreamType(type);
      if (!parsed) throw InputError(s.WhereKey("type") + ": unknown stream type '" + type + "'");
      ts.type = *parsed;
    } else {
      const auto natural = NaturalType(*t);
      if (!natural) throw InputError(s.WhereKey("topic") + ": topic " + ts.topic + " (" + t->datatype + ") needs an explicit type");
      ts.type = *natural;
    }
    if (!Accepts(ts.type, t->datatype))
      throw InputError(s.WhereKey("topic") + ": a " + io::ToString(ts.type) + " stream cannot be read from " + t->datatype);
    if (ts.type == io::StreamType::kCamera || ts.type == io::StreamType::kDepth) {
      ts.camera_info = s.Get<std::string>("camera_info", Namespace(ImageTopicOf(*t)) + "/camera_info");
      require_topic(ts.camera_info, s.WhereKey("camera_info"), {kCameraInfo});
    }
    if (ts.type == io::StreamType::kDepth) ts.depth_scale = s.Get<double>("depth_scale", ts.depth_scale);
    s.Finish();
    m.streams.push_back(std::move(ts));
  }
  if (root.Has("pose_from_tf")) {
    io::StrictMap p = root.Map("pose_from_tf");
    TfPoseSource src;
    src.topic = p.Get<std::string>("topic", src.topic);
    src.parent = p.Get<std::string>("parent", src.parent);
    src.child = p.Get<std::string>("child", src.child);
    src.stream = p.Get<std::string>("stream", src.stream);
    p.Finish();
    require_topic(src.topic, p.where(), {kTfMessage});
    m.pose_from_tf = src;
  }
  if (root.Has("tf_static")) {
    m.tf_static = root.Required<std::string>("tf_static");
    require_topic(*m.tf_static, root.WhereKey("tf_static"), {kTfMessage});
  }
  if (root.Has("tf_mounts")) {
    m.tf_mounts = root.Required<std::string>("tf_mounts");
    require_topic(*m.tf_mounts, root.WhereKey("tf_mounts"), {kTfMessage});
  }
  if (root.Has("map")) {
    m.map = root.Required<std::string>("map");
    require_topic(*m.map, root.WhereKey("map"), {kOccupancyGrid});
  }
  root.Finish();
  m.Validate(yaml.string());
  return m;
}

std::string MappingToYaml(const TopicMapping& m) {
  std::ostringstream y;
  y.precision(17);
  y << "time_source: " << (m.time_source == TimeSource::kHeader ? "header" : "bag") << "\n";
  y << "streams:\n";
  if (m.streams.empty()) y << "  {}\n";
  for (const auto& s : m.streams) {
    y << "  " << s.stream << ": {topic: " << s.topic << ", type: " << io::ToString(s.type);
    if (!s.camera_info.empty()) y << ", camera_info: " << s.camera_info;
    if (s.type == io::StreamType::kDepth) y << ", depth_scale: " << s.depth_scale;
    y << "}\n";
  }
  if (m.pose_from_tf) {
    const auto& p = *m.pose_from_tf;
    y << "pose_from_tf: {topic: " << p.topic << ", parent: " << p.parent << ", child: " << p.child
      << ", stream: " << p.stream << "}\n";
  }
  if (m.tf_static) y << "tf_static: " << *m.tf_static << "\n";
  if (m.tf_mounts) y << "tf_mounts: " << *m.tf_mounts << "\n";
  if (m.map) y << "map: " << *m.map << "\n";
  for (const auto& i : m.ignored) y << "# ignored: " << i << "\n";
  return y.str();
}

namespace {

// A string as YAML text (quoted when it needs to be), the form rig extras are kept in.
std::string YamlScalar(const std::string& value) {
  YAML::Emitter e;
  e << value;
  return e.c_str();
}

// What the import collects for one stream while reading.
struct StreamState {
  const TopicStream* spec = nullptr;
  std::string frame_id;  // of its first message
  std::vector<io::ImageRecord> images;
  std::set<TimeNs> image_times;
  int image_width = 0, image_height = 0;
  struct Scan {
    TimeNs t_ns = 0;
    io::ScanRecord scan;
    io::ScanExtraRecord extra;
  };
  std::vector<Scan> scans;
  bool scan_extras = false;  // any scan_time, time_increment or intensities
  std::string compressed_from;  // a compressed topic's Image topic
  std::vector<io::OdometryRecord> odometry;
  std::vector<io::PoseRecord> poses;
  std::vector<io::CmdVelRecord> cmds;
  std::size_t duplicates = 0;
  std::size_t depth_out_of_range = 0;
  std::size_t scans_with_intensities = 0;
};

struct StaticEdge {
  std::string parent;
  Isometry3 T_parent_child;
};

// An edge of the tf_mounts topic while reading: its first transform and whether it changed.
struct MountEdge {
  std::string parent;
  geometry_msgs::Transform first;
  bool constant = true;
};

}  // namespace

ImportResult ImportBag(const fs::path& bag_path, const TopicMapping& mapping, const fs::path& log_dir,
                       const ImportOptions& options) {
  mapping.Validate(bag_path.string());
  const auto source = internal::OpenBagSource(bag_path);

  std::map<std::string, std::vector<StreamState*>> by_topic;  // a topic may feed two streams
  std::vector<StreamState> states(mapping.streams.size());
  std::set<std::string> topics;
  std::map<std::string, sensor_msgs::CameraInfo::ConstPtr> camera_infos;
  std::set<std::string> changing_camera_infos;
  for (std::size_t i = 0; i < mapping.streams.size(); ++i) {
    states[i].spec = &mapping.streams[i];
    by_topic[mapping.streams[i].topic].push_back(&states[i]);
    topics.insert(mapping.streams[i].topic);
    if (!mapping.streams[i].camera_info.empty()) {
      topics.insert(mapping.streams[i].camera_info);
      camera_infos[mapping.streams[i].camera_info] = nullptr;
    }
  }
  if (mapping.tf_static) topics.insert(*mapping.tf_static);
  if (mapping.pose_from_tf) topics.insert(mapping.pose_from_tf->topic);
  if (mapping.tf_mounts) topics.insert(*mapping.tf_mounts);
  if (mapping.map) topics.insert(*mapping.map);

  ImportResult result;
  result.warnings = source->warnings();
  std::map<std::string, StaticEdge> static_edges;  // child -> edge
  std::vector<std::string> static_order;
  std::map<std::string, MountEdge> mount_edges;     // child -> edge, of tf_mounts
  std::vector<std::string> mount_order;
  nav_msgs::OccupancyGrid::ConstPtr last_grid;
  std::size_t grid_index = 0;
  std::vector<::ros::Time> tf_pose_times;
  std::unique_ptr<tf2::BufferCore> tf_buffer;

  try {
    internal::MessageView view = source->View(std::vector<std::string>(topics.begin(), topics.end()));
    if (mapping.pose_from_tf) {
      // Keep the whole bag in the TF cache: poses are looked up after reading.
      const double span_s = view.size() > 0 ? (view.getEndTime() - view.getBeginTime()).toSec() : 0.0;
      tf_buffer = std::make_unique<tf2::BufferCore>(::ros::Duration(span_s + 3600.0));
    }
    Progress progress("fusion-import: " + bag_path.filename().string(), view.size(), options.show_progress);
    std::map<std::string, std::size_t> index_of_topic;
    std::size_t done = 0;
    for (const internal::BagMessage& m : view) {
      const std::string& topic = m.getTopic();
      const std::size_t index = index_of_topic[topic]++;
      const TimeNs bag_t = FromRosTime(m.getTime());
      auto stamp = [&](const std_msgs::Header& h) {
        return mapping.time_source == TimeSource::kHeader ? FromRosTime(h.stamp) : bag_t;
      };
      ++done;
      if (done % 64 == 0) progress.Update(done);

      if (camera_infos.count(topic)) {
        auto ci = m.instantiate<sensor_msgs::CameraInfo>();
        if (!ci) throw InputError(Where(bag_path, topic, index) + ": not a sensor_msgs/CameraInfo");
        auto& slot = camera_infos[topic];
        if (!slot) slot = ci;
        else if (ci->K != slot->K || ci->D != slot->D || ci->width != slot->width || ci->height != slot->height)
          changing_camera_infos.insert(topic);
      }
      if (mapping.tf_static && topic == *mapping.tf_static) {
        auto tf = m.instantiate<tf2_msgs::TFMessage>();
        if (!tf) throw InputError(Where(bag_path, topic, index) + ": not a tf2_msgs/TFMessage");
        for (const auto& t : tf->transforms) {
          if (t.child_frame_id.empty() || t.header.frame_id.empty())
            throw InputError(Where(bag_path, topic, index) + ": a transform without frame names");
          if (!static_edges.count(t.child_frame_id)) static_order.push_back(t.child_frame_id);
          static_edges[t.child_frame_id] = {t.header.frame_id, IsometryFromMsg(t.transform)};
          if (tf_buffer) tf_buffer->setTransform(t, "bag", true);
        }
      }
      if (mapping.tf_mounts && topic == *mapping.tf_mounts) {
        auto tf = m.instantiate<tf2_msgs::TFMessage>();
        if (!tf) throw InputError(Where(bag_path, topic, index) + ": not a tf2_msgs/TFMessage");
        for (const auto& t : tf->transforms) {
          if (t.child_frame_id.empty() || t.header.frame_id.empty())
            throw InputError(Where(bag_path, topic, index) + ": a transform without frame names");
          auto [it, inserted] = mount_edges.try_emplace(t.child_frame_id);
          if (inserted) {
            it->second.parent = t.header.frame_id;
            it->second.first = t.transform;
            mount_order.push_back(t.child_frame_id);
          } else if (it->second.parent != t.header.frame_id || !SameTransform(it->second.first, t.transform)) {
            it->second.constant = false;
          }
        }
      }
      if (mapping.pose_from_tf && topic == mapping.pose_from_tf->topic) {
        auto tf = m.instantiate<tf2_msgs::TFMessage>();
        if (!tf) throw InputError(Where(bag_path, topic, index) + ": not a tf2_msgs/TFMessage");
        for (const auto& t : tf->transforms) {
          tf_buffer->setTransform(t, "bag", false);
          if (t.child_frame_id == mapping.pose_from_tf->child)
            tf_pose_times.push_back(mapping.time_source == TimeSource::kHeader ? t.header.stamp : m.getTime());
        }
      }
      if (mapping.map && topic == *mapping.map) {
        last_grid = m.instantiate<nav_msgs::OccupancyGrid>();
        if (!last_grid) throw InputError(Where(bag_path, topic, index) + ": not a nav_msgs/OccupancyGrid");
        grid_index = index;
      }
      const auto it = by_topic.find(topic);
      if (it == by_topic.end()) continue;
      for (StreamState* st : it->second) {
        const TopicStream& spec = *st->spec;
        const std::string where = Where(bag_path, topic, index);
        switch (spec.type) {
          case io::StreamType::kCamera:
          case io::StreamType::kDepth: {
            sensor_msgs::Image::ConstPtr img;
            sensor_msgs::CompressedImage::ConstPtr compressed;
            if (m.getDataType() == kCompressedImage) {
              compressed = m.instantiate<sensor_msgs::CompressedImage>();
              BagTopic t;
              t.topic = topic;
              t.datatype = kCompressedImage;
              st->compressed_from = ImageTopicOf(t);
            } else {
              img = m.instantiate<sensor_msgs::Image>();
            }
            if (!img && !compressed) throw InputError(where + ": not a sensor_msgs/Image or CompressedImage");
            const std_msgs::Header& header = img ? img->header : compressed->header;
            const TimeNs t = stamp(header);
            if (st->frame_id.empty()) st->frame_id = header.frame_id;
            if (!st->image_times.insert(t).second) {
              ++st->duplicates;
              break;
            }
            cv::Mat image;
            if (spec.type == io::StreamType::kDepth) {
              DepthConversion d = img ? DepthImageFromMsg(*img, spec.depth_scale, where)
                                      : DepthImageFromCompressedMsg(*compressed, spec.depth_scale, where);
              st->depth_out_of_range += d.out_of_range;
              image = d.depth;
            } else {
              image = CameraImageFromMsg(*img, where);
            }
            if (st->images.empty()) {
              st->image_width = image.cols;
              st->image_height = image.rows;
            } else if (image.cols != st->image_width || image.rows != st->image_height) {
              throw InputError(where + ": image size " + std::to_string(image.cols) + "x" + std::to_string(image.rows) +
                               " differs from the stream's first image (" + std::to_string(st->image_width) + "x" +
                               std::to_string(st->image_height) + ")");
            }
            io::ImageRecord rec;
            rec.t_ns = t;
            rec.filename = std::to_string(t) + ".png";
            // Depth as the bag holds it, uncompressed (PNG level 0: the fastest to replay); colour
            // at OpenCV's default level.
            io::PngWriteOptions png;
            if (spec.type == io::StreamType::kDepth) png.compression_level = 0;
            io::WritePng(log_dir / spec.stream / "data" / rec.filename, image, png);
            st->images.push_back(rec);
            break;
          }
          case io::StreamType::kScan: {
            auto scan = m.instantiate<sensor_msgs::LaserScan>();
            if (!scan) throw InputError(where + ": not a sensor_msgs/LaserScan");
            if (st->frame_id.empty()) st->frame_id = scan->header.frame_id;
            if (!scan->intensities.empty()) ++st->scans_with_intensities;
            // What the scan reader (io::ReadScanStream) holds every data.csv row to: a finite beam
            // geometry and one beam count for the stream, at least one beam. NaN angles and a
            // stream of 86 then 10,000,005 beams were written, then refused by every tool.
            for (const auto& [name, v] : {std::pair<const char*, float>{"angle_min", scan->angle_min},
                                          {"angle_increment", scan->angle_increment},
                                          {"range_min", scan->range_min},
                                          {"range_max", scan->range_max}})
              if (!std::isfinite(v))
                throw InputError(where + ": sensor_msgs/LaserScan " + name + " is " + std::to_string(v) +
                                 "; a scan's beam geometry must be finite");
            if (scan->ranges.empty()) throw InputError(where + ": sensor_msgs/LaserScan without ranges");
            if (!st->scans.empty() && scan->ranges.size() != st->scans.front().scan.ranges_m.size())
              throw InputError(where + ": " + std::to_string(scan->ranges.size()) +
                               " ranges, the topic's first scan had " +
                               std::to_string(st->scans.front().scan.ranges_m.size()) +
                               " (a scan stream keeps one beam count)");
            StreamState::Scan rec;
            rec.t_ns = stamp(scan->header);
            rec.scan = ScanFromMsg(*scan);
            rec.scan.t_ns = rec.t_ns;
            rec.extra = ScanExtraFromMsg(*scan, where);
            rec.extra.t_ns = rec.t_ns;
            st->scan_extras |= rec.extra.scan_time_s != 0.0f || rec.extra.time_increment_s != 0.0f || !rec.extra.intensities.empty();
            st->scans.push_back(std::move(rec));
            break;
          }
          case io::StreamType::kOdometry: {
            auto odom = m.instantiate<nav_msgs::Odometry>();
            if (!odom) throw InputError(where + ": not a nav_msgs/Odometry");
            io::OdometryRecord rec = OdometryFromMsg(*odom);
            rec.t_ns = stamp(odom->header);
            st->odometry.push_back(rec);
            break;
          }
          case io::StreamType::kPose: {
            auto pose = m.instantiate<geometry_msgs::PoseStamped>();
            if (!pose) throw InputError(where + ": not a geometry_msgs/PoseStamped");
            io::PoseRecord rec = PoseFromMsg(*pose);
            rec.t_ns = stamp(pose->header);
            st->poses.push_back(rec);
            break;
          }
          case io::StreamType::kCmdVel: {
            if (m.getDataType() == kTwistStamped) {
              auto tw = m.instantiate<geometry_msgs::TwistStamped>();
              if (!tw) throw InputError(where + ": not a geometry_msgs/TwistStamped");
              st->cmds.push_back(CmdVelFromMsg(tw->twist, stamp(tw->header)));
            } else {
              auto tw = m.instantiate<geometry_msgs::Twist>();
              if (!tw) throw InputError(where + ": not a geometry_msgs/Twist");
              st->cmds.push_back(CmdVelFromMsg(*tw, bag_t));
            }
            break;
          }
          case io::StreamType::kTracks: FUSION_CHECK(false, "no topic maps to a tracks stream (Accepts)");
        }
      }
    }
    progress.Update(done);
    progress.Finish();
    result.messages_read = done;
  } catch (const rosbag::BagException& e) {
    throw InputError(internal::BagReadFailure(bag_path, e.what()));
  } catch (const ::ros::Exception& e) {
    throw InputError(internal::BagReadFailure(bag_path, e.what()));
  }

  // Mounts re-published on /tf: the edges that never changed, except those from the pose frame
  // down to the robot (motion, even when the robot stood still during the bag).
  if (mapping.tf_mounts) {
    std::map<std::string, std::string> parent_of;
    for (const auto& [child, e] : mount_edges) parent_of[child] = e.parent;
    for (const auto& [child, e] : static_edges) parent_of.emplace(child, e.parent);
    const std::string base = mapping.pose_from_tf ? mapping.pose_from_tf->child : TfPoseSource{}.child;
    std::set<std::string> motion = Ancestors(parent_of, base);
    motion.insert(base);
    std::size_t mounts = 0;
    std::vector<std::string> moving;
    for (const std::string& child : mount_order) {
      const MountEdge& e = mount_edges[child];
      if (motion.count(child)) continue;
      if (!e.constant) {
        moving.push_back(e.parent + " -> " + child);
        continue;
      }
      if (static_edges.count(child)) continue;  // /tf_static gives it
      static_order.push_back(child);
      static_edges[child] = {e.parent, IsometryFromMsg(e.first)};
      ++mounts;
    }
    result.tf_mounts = mounts;
    if (!moving.empty()) {
      std::string list;
      for (const auto& e : moving) list += (list.empty() ? "" : ", ") + e;
      result.warnings.push_back(*mapping.tf_mounts + ": transforms that move and are not the robot's pose are not in the rig: " + list);
    }
  }

  // fusion-export's identity map -> odom for a log with odometry and no pose (AutoMapping derives
  // no pose from it): not a mount, and the export writes it again; kept out of the rig so that
  // export -> import gives back the log it started from.
  const bool odometry_mapped = std::any_of(mapping.streams.begin(), mapping.streams.end(),
                                           [](const TopicStream& s) { return s.type == io::StreamType::kOdometry; });
  if (!mapping.pose_from_tf && odometry_mapped) {
    // The edge map -> X whose X holds no static child: only the moving odom -> base_link hangs
    // below it (mounts hang below base_link).
    std::set<std::string> static_parents;
    for (const auto& [child, e] : static_edges) static_parents.insert(e.parent);
    const TfPoseSource pose;
    for (auto it = static_order.begin(); it != static_order.end();) {
      const StaticEdge& e = static_edges[*it];
      if (e.parent == pose.parent && !static_parents.count(*it) &&
          e.T_parent_child.isApprox(Isometry3::Identity(), kTfStaticTolerance)) {
        static_edges.erase(*it);
        it = static_order.erase(it);
      } else {
        ++it;
      }
    }
  }
  // The rig's transforms are a tree (io::ReadRig refuses a cycle): a /tf_static whose edges
  // close one (a -> b, b -> a) was written as a rig.yaml no tool would read.
  for (const std::string& start : static_order) {
    std::string chain = start;
    std::set<std::string> seen = {start};
    for (auto e = static_edges.find(start); e != static_edges.end();
         e = static_edges.find(e->second.parent)) {
      chain += " <- " + e->second.parent;
      if (!seen.insert(e->second.parent).second)
        throw InputError(bag_path.string() + ": " +
                         (mapping.tf_static ? *mapping.tf_static : std::string("/tf")) +
                         ": the transforms close a cycle (" + chain + "); a rig's transforms are a tree");
    }
  }
  io::Rig rig;
  for (const std::string& child : static_order) rig.SetTransform(static_edges[child].parent, child, static_edges[child].T_parent_child);
  std::set<std::string> tf_frames;
  for (const auto& [child, edge] : static_edges) {
    tf_frames.insert(child);
    tf_frames.insert(edge.parent);
  }

  for (StreamState& st : states) {
    const TopicStream& spec = *st.spec;
    const fs::path dir = log_dir / spec.stream;
    StreamSummary summary;
    summary.stream = spec.stream;
    summary.type = spec.type;
    summary.duplicate_times = st.duplicates;
    summary.depth_out_of_range_px = st.depth_out_of_range;
    summary.scans_with_intensities = st.scans_with_intensities;
    io::SensorSpec sensor;
    sensor.name = spec.stream;
    sensor.type = spec.type;
    // Where the stream came from, for fusion-export to publish it back under the same names.
    sensor.extra["rostopic"] = YamlScalar(st.compressed_from.empty() ? spec.topic : st.compressed_from);
    if (!st.frame_id.empty()) sensor.extra["frame_id"] = YamlScalar(st.frame_id);
    if (!spec.camera_info.empty()) sensor.extra["camera_info_topic"] = YamlScalar(spec.camera_info);
    switch (spec.type) {
      case io::StreamType::kCamera:
      case io::StreamType::kDepth: {
        const auto& ci = camera_infos[spec.camera_info];
        if (!ci)
          throw InputError(bag_path.string() + ": " + spec.topic + ": no sensor_msgs/CameraInfo message on " + spec.camera_info +
                           " (a topics file can name another camera_info topic)");
        CameraModel cam = CameraModelFromMsg(*ci, bag_path.string() + ": " + spec.camera_info);
        if (!st.images.empty() && (cam.width != st.image_width || cam.height != st.image_height))
          throw InputError(bag_path.string() + ": " + spec.camera_info + " says " + std::to_string(cam.width) + "x" +
                           std::to_string(cam.height) + " but " + spec.topic + " has " + std::to_string(st.image_width) + "x" +
                           std::to_string(st.image_height) + " images");
        if (changing_camera_infos.count(spec.camera_info))
          result.warnings.push_back(spec.camera_info + ": the intrinsics change during the bag; the first message's are used");
        sensor.camera = cam;
        if (spec.type == io::StreamType::kDepth) sensor.depth_scale = spec.depth_scale;
        summary.duplicate_times += SortUnique(&st.images);
        summary.written = st.images.size();
        if (!st.images.empty()) io::WriteImageStream(dir, st.images);
        break;
      }
      case io::StreamType::kScan: {
        summary.duplicate_times += SortUnique(&st.scans);
        summary.written = st.scans.size();
        if (st.scans.empty()) break;
        std::vector<io::ScanRecord> scans;
        std::vector<io::ScanExtraRecord> extras;
        scans.reserve(st.scans.size());
        for (auto& r : st.scans) {
          scans.push_back(std::move(r.scan));
          extras.push_back(std::move(r.extra));
        }
        // Every row of extra.csv has as many intensities as the scan has beams, or none: scans
        // without intensities among ones with get NaN (no intensity) for each beam.
        if (st.scans_with_intensities > 0)
          for (std::size_t i = 0; i < extras.size(); ++i)
            if (extras[i].intensities.empty())
              extras[i].intensities.assign(scans[i].ranges_m.size(), std::numeric_limits<float>::quiet_NaN());
        io::WriteScanStream(dir, scans);
        if (st.scan_extras) io::WriteScanExtras(dir, extras);
        break;
      }
      case io::StreamType::kOdometry:
        summary.duplicate_times += SortUnique(&st.odometry);
        summary.written = st.odometry.size();
        if (!st.odometry.empty()) io::WriteOdometryStream(dir, st.odometry);
        break;
      case io::StreamType::kPose:
        summary.duplicate_times += SortUnique(&st.poses);
        summary.written = st.poses.size();
        if (!st.poses.empty()) io::WritePoseStream(dir, st.poses);
        break;
      case io::StreamType::kCmdVel:
        summary.duplicate_times += SortUnique(&st.cmds);
        summary.written = st.cmds.size();
        if (!st.cmds.empty()) io::WriteCmdVelStream(dir, st.cmds);
        break;
      case io::StreamType::kTracks: FUSION_CHECK(false, "no topic maps to a tracks stream (Accepts)");
    }
    if (summary.written == 0) {
      result.warnings.push_back(spec.stream + " (" + spec.topic + "): no messages; stream not written");
      continue;
    }
    if (summary.duplicate_times > 0)
      result.warnings.push_back(spec.stream + ": dropped " + std::to_string(summary.duplicate_times) +
                                " messages whose timestamp repeated an earlier one");
    if (summary.depth_out_of_range_px > 0)
      result.warnings.push_back(spec.stream + ": " + std::to_string(summary.depth_out_of_range_px) +
                                " depth pixels beyond 65535 x depth_scale set to 0 (no measurement)");
    rig.sensors[sensor.name] = sensor;
    // The sensor's frame is named as the sensor: hang it under the message's frame with an
    // identity, so the TF tree places it.
    if (!st.frame_id.empty() && st.frame_id != spec.stream) {
      if (tf_frames.count(spec.stream))
        result.warnings.push_back(spec.stream + ": the TF tree already has a frame of that name; not linked to frame " + st.frame_id);
      else
        rig.SetTransform(st.frame_id, spec.stream, Isometry3::Identity());
    }
    result.streams.push_back(summary);
  }

  if (mapping.pose_from_tf) {
    const TfPoseSource& src = *mapping.pose_from_tf;
    std::vector<io::PoseRecord> poses;
    std::size_t failed = 0;
    std::string first_failure;
    for (const ::ros::Time& t : tf_pose_times) {
      try {
        const auto T = tf_buffer->lookupTransform(src.parent, src.child, t);
        io::PoseRecord rec;
        rec.t_ns = FromRosTime(t);
        rec.pose = PlanarPose(IsometryFromMsg(T.transform));
        poses.push_back(rec);
      } catch (const tf2::TransformException& e) {
        if (failed++ == 0) first_failure = e.what();
      }
    }
    StreamSummary summary;
    summary.stream = src.stream;
    summary.type = io::StreamType::kPose;
    summary.duplicate_times = SortUnique(&poses);
    summary.written = poses.size();
    if (poses.empty()) {
      result.warnings.push_back("no pose stream: " + src.topic + " has no " + src.parent + " -> " + src.child + " chain" +
                                (first_failure.empty() ? std::string() : " (" + first_failure + ")"));
    } else {
      io::WritePoseStream(log_dir / src.stream, poses);
      io::SensorSpec sensor;
      sensor.name = src.stream;
      sensor.type = io::StreamType::kPose;
      rig.sensors[sensor.name] = sensor;
      result.streams.push_back(summary);
      if (failed > 0)
        result.warnings.push_back(src.stream + ": " + std::to_string(failed) + " of " + std::to_string(tf_pose_times.size()) +
                                  " TF times had no " + src.parent + " -> " + src.child + " transform (" + first_failure + ")");
    }
  }

  if (last_grid) {
    const io::OccupancyGrid grid = GridFromMsg(*last_grid, Where(bag_path, *mapping.map, grid_index));
    io::WriteMap(log_dir / "map" / "map.yaml", grid);
    result.map_written = true;
  } else if (mapping.map) {
    result.warnings.push_back(*mapping.map + ": no OccupancyGrid message; no map/ written");
  }
  result.rig_transforms = rig.transforms.size();
  io::WriteRig(log_dir / "rig.yaml", rig);
  // Every log it writes passes the readers of the tools: what the checks above missed is still
  // bad input of the bag, named by it, and the output is not committed.
  try {
    io::ReadRig(log_dir / "rig.yaml");
    if (result.map_written) io::ReadMap(log_dir / "map" / "map.yaml");
  } catch (const Error& e) {
    throw InputError(bag_path.string() + ": the log it gives is refused: " + e.what());
  }
  return result;
}

}  // namespace fusion::ros
