#include "fusion/ros/bag_export.hpp"

#include <rosbag/bag.h>
#include <rosbag/exceptions.h>
#include <tf2_msgs/TFMessage.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <boost/make_shared.hpp>
#include <cctype>
#include <cmath>
#include <fstream>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <variant>

#include "fusion/core/error.hpp"
#include "fusion/core/progress.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/log.hpp"
#include "fusion/io/map.hpp"
#include "fusion/io/streams.hpp"
#include "fusion/pipeline/options_yaml.hpp"
#include "fusion/ros/convert.hpp"
#include "ros/mcap_export.hpp"

namespace fs = std::filesystem;

namespace fusion::ros {

std::optional<BagCompression> ParseBagCompression(const std::string& name) {
  if (name == "none") return BagCompression::kNone;
  if (name == "lz4") return BagCompression::kLz4;
  if (name == "bz2") return BagCompression::kBz2;
  return std::nullopt;
}

namespace {

// One stream of one log, loaded (images: the list; payloads are read when written).
struct Source {
  const io::LogDir* log = nullptr;
  std::string stream;
  std::string topic;        // the message topic (images: the Image topic)
  std::string info_topic;   // camera and depth: the CameraInfo topic
  std::string frame_id;     // header.frame_id of its messages
  std::vector<io::ScanExtraRecord> scan_extras;  // empty, or one per scan
  io::StreamType type = io::StreamType::kScan;
  const io::SensorSpec* sensor = nullptr;
  std::vector<io::ImageRecord> images;
  std::vector<io::ScanRecord> scans;
  std::vector<io::OdometryRecord> odometry;
  std::vector<io::PoseRecord> poses;
  std::vector<io::CmdVelRecord> cmds;

  std::size_t size() const {
    return images.size() + scans.size() + odometry.size() + poses.size() + cmds.size();
  }
  TimeNs TimeAt(std::size_t i) const {
    if (!images.empty()) return images[i].t_ns;
    if (!scans.empty()) return scans[i].t_ns;
    if (!odometry.empty()) return odometry[i].t_ns;
    if (!poses.empty()) return poses[i].t_ns;
    return cmds[i].t_ns;
  }
};

struct Event {
  TimeNs t_ns;
  std::size_t source;
  std::size_t index;
};

// A file written by an external writer under a temporary name and renamed into place; removed
// when destroyed before Commit().
class TempFile {
 public:
  explicit TempFile(const fs::path& final_path)
      : final_(final_path),
        tmp_(final_path.parent_path() / ("." + final_path.filename().string() + ".partial-" + std::to_string(::getpid()))) {}
  ~TempFile() {
    if (!committed_) {
      std::error_code ec;
      fs::remove(tmp_, ec);
    }
  }
  TempFile(const TempFile&) = delete;
  TempFile& operator=(const TempFile&) = delete;
  const fs::path& path() const { return tmp_; }
  void Commit() {
    std::error_code ec;
    fs::rename(tmp_, final_, ec);
    if (ec) throw InputError(final_.string() + ": cannot move the written bag into place (" + ec.message() + ")");
    committed_ = true;
  }

 private:
  fs::path final_, tmp_;
  bool committed_ = false;
};

// Writes messages to a ROS 1 bag and counts them per topic; latched topics get a connection
// header that says so, so that `rosbag play` latches them like the original publisher.
class Ros1Sink {
 public:
  explicit Ros1Sink(rosbag::Bag* bag) : bag_(bag) {}

  template <typename Msg>
  void Write(const std::string& topic, TimeNs t_ns, const Msg& msg, bool latched = false) {
    ::ros::Time t;
    t.fromNSec(static_cast<std::uint64_t>(std::max<TimeNs>(t_ns, 1)));  // bags cannot hold time 0
    if (latched) {
      auto header = boost::make_shared<::ros::M_string>();
      (*header)["type"] = ::ros::message_traits::datatype(msg);
      (*header)["md5sum"] = ::ros::message_traits::md5sum(msg);
      (*header)["message_definition"] = ::ros::message_traits::definition(msg);
      (*header)["callerid"] = "/fusion_export";
      (*header)["latching"] = "1";
      bag_->write(topic, t, msg, header);
    } else {
      bag_->write(topic, t, msg);
    }
    counter_.Count(topic, ::ros::message_traits::datatype(msg));
  }
  ExportResult Result() const { return counter_.Result(); }

 private:
  rosbag::Bag* bag_;
  internal::TopicCounter counter_;
};

// The TF message of one pose: header.frame_id -> child.
tf2_msgs::TFMessage TfOf(const std_msgs::Header& header, const std::string& child, const geometry_msgs::Pose& pose) {
  geometry_msgs::TransformStamped t;
  t.header = header;
  t.child_frame_id = child;
  t.transform.translation.x = pose.position.x;
  t.transform.translation.y = pose.position.y;
  t.transform.translation.z = pose.position.z;
  t.transform.rotation = pose.orientation;
  tf2_msgs::TFMessage tf;
  tf.transforms.push_back(t);
  return tf;
}

// A rig sensor's extra key as a string (rig extras are kept as YAML text); "" when absent.
std::string ExtraString(const io::SensorSpec& sensor, const std::string& key) {
  const auto it = sensor.extra.find(key);
  if (it == sensor.extra.end()) return "";
  try {
    return YAML::Load(it->second).as<std::string>();
  } catch (const YAML::Exception&) {
    return "";
  }
}

std::string ParentTopic(const std::string& topic) {
  const auto slash = topic.find_last_of('/');
  return slash == std::string::npos ? std::string() : topic.substr(0, slash);
}

// A log of our tools that has no rig.yaml (fusion-plan's OUT): its streams typed by the contract
// header line of their data.csv. Image streams cannot be typed without intrinsics: warned.
io::Rig RigFromStreamHeaders(const fs::path& root, std::vector<std::string>* warnings) {
  io::Rig rig;
  std::error_code ec;
  std::vector<fs::path> dirs;
  for (const auto& entry : fs::directory_iterator(root, ec))
    if (entry.is_directory() && fs::is_regular_file(io::DataCsv(entry.path()))) dirs.push_back(entry.path());
  std::sort(dirs.begin(), dirs.end());
  const std::pair<const char*, io::StreamType> kHeaders[] = {{io::kScanHeader, io::StreamType::kScan},
                                                             {io::kPoseHeader, io::StreamType::kPose},
                                                             {io::kOdometryHeader, io::StreamType::kOdometry},
                                                             {io::kCmdVelHeader, io::StreamType::kCmdVel}};
  for (const fs::path& dir : dirs) {
    std::ifstream f(io::DataCsv(dir));
    std::string header;
    std::getline(f, header);
    if (!header.empty() && header.back() == '\r') header.pop_back();
    bool typed = false;
    for (const auto& [text, type] : kHeaders) {
      if (header != text) continue;
      io::SensorSpec sensor;
      sensor.name = dir.filename().string();
      sensor.type = type;
      rig.sensors[sensor.name] = sensor;
      typed = true;
    }
    if (!typed)
      warnings->push_back(io::DataCsv(dir).string() + ": no rig.yaml says what this stream is and its header is not one of the "
                          "contract's scan, pose, odometry or cmd_vel headers; not exported");
  }
  return rig;
}

// The frame of the costmaps in `dir` (costmap/final/summary.json's "frame": "map" or "odom", as
// fusion-project writes it); nullopt when it does not say.
std::optional<std::string> CostmapFrame(const fs::path& dir) {
  std::ifstream f(dir / "summary.json");
  if (!f) return std::nullopt;
  std::stringstream text;
  text << f.rdbuf();
  static const std::regex kFrame("\"frame\"\\s*:\\s*\"([^\"]*)\"");
  std::smatch m;
  const std::string body = text.str();
  if (!std::regex_search(body, m, kFrame)) return std::nullopt;
  return m[1].str();
}

// Planar odometry at time t, linear between the two records around it (the shorter way round in
// theta); nullopt outside the stream's time range.
std::optional<Pose2> OdometryAt(const std::vector<io::OdometryRecord>& odom, TimeNs t) {
  if (odom.empty() || t < odom.front().t_ns || t > odom.back().t_ns) return std::nullopt;
  const auto it = std::lower_bound(odom.begin(), odom.end(), t, [](const io::OdometryRecord& r, TimeNs v) { return r.t_ns < v; });
  if (it->t_ns == t) return it->pose;
  const io::OdometryRecord& b = *it;
  const io::OdometryRecord& a = *(it - 1);
  const double f = static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  const double dtheta = std::remainder(b.pose.theta - a.pose.theta, 2.0 * M_PI);
  return Pose2{a.pose.x + f * (b.pose.x - a.pose.x), a.pose.y + f * (b.pose.y - a.pose.y), a.pose.theta + f * dtheta};
}

Isometry3 Planar3(const Pose2& p) {
  Isometry3 T = Isometry3::Identity();
  T.linear() = Eigen::AngleAxisd(p.theta, Vec3::UnitZ()).toRotationMatrix();
  T.translation() = Vec3(p.x, p.y, 0.0);
  return T;
}

std::string RowWhere(const Source& s, std::size_t i) {
  return (s.log->root / s.stream / "data.csv").string() + ": row " + std::to_string(i + 1);
}

}  // namespace

namespace {

// Everything the export writes, loaded and ordered before anything is written; the same plan
// drives the ROS 1 bag and the MCAP writers.
struct ExportPlan {
  std::vector<io::LogDir> logs;
  std::vector<std::string> warnings;
  std::vector<Source> sources;
  std::map<std::string, std::pair<std::string, Isometry3>> edges;  // child -> (parent, T)
  std::vector<std::string> edge_order;
  std::vector<Event> events;  // times already shifted by `offset`
  TimeNs offset = 0;          // added to every log timestamp (ExportOptions::time_offset_ns)
  TimeNs t_first = kZeroClockOffsetNs, t_last = kZeroClockOffsetNs;
  static constexpr std::size_t kNone = static_cast<std::size_t>(-1);
  std::size_t tf_odometry = kNone, tf_pose = kNone;  // the streams that drive /tf for rviz
};

ExportPlan LoadExport(const std::vector<fs::path>& log_paths, const ExportOptions& options) {
  FUSION_CHECK(!log_paths.empty(), "ExportLogs needs at least one log");
  ExportPlan ep;
  std::vector<std::string>& warnings = ep.warnings;
  std::vector<io::LogDir>& logs = ep.logs;
  std::vector<bool> rigless;  // a tool's output without rig.yaml: streams typed by their headers
  logs.reserve(log_paths.size());
  for (const auto& p : log_paths) {
    std::error_code ec;
    if (fs::is_directory(p, ec) && !fs::exists(p / "rig.yaml", ec)) {
      io::LogDir log;
      log.root = p;
      log.rig = RigFromStreamHeaders(p, &warnings);
      if (log.rig.sensors.empty())
        throw InputError((p / "rig.yaml").string() + ": rig file is missing, and no stream of " + p.string() +
                         " has a contract header that says its type");
      logs.push_back(std::move(log));
      rigless.push_back(true);
    } else {
      logs.push_back(io::LogDir::Open(p));
      rigless.push_back(false);
    }
  }

  std::vector<Source>& sources = ep.sources;
  std::map<std::string, fs::path> owner;  // stream -> log that holds it
  // rig transforms merged by child; the first log that names a child wins.
  auto& edges = ep.edges;
  auto& edge_order = ep.edge_order;
  std::map<std::string, std::string> topic_owner;  // topic -> "log/stream" that publishes it
  for (std::size_t li = 0; li < logs.size(); ++li) {
    const io::LogDir& log = logs[li];
    // A rig-less tool output publishes under its folder's name (/plan/cmd_vel), beside the
    // recording's own streams of the same name.
    std::string prefix;
    if (rigless[li]) {
      for (char c : fs::absolute(log.root).lexically_normal().filename().string())
        prefix += (std::isalnum(static_cast<unsigned char>(c)) || c == '_') ? c : '_';
      prefix = "/" + (prefix.empty() ? std::string("log") : prefix);
    }
    for (const auto& [name, sensor] : log.rig.sensors) {
      if (!log.HasStream(name)) continue;
      const std::string key = prefix + "/" + name;
      if (owner.count(key))
        throw InputError(log.root.string() + ": stream " + name + " is also in " + owner[key].string() +
                         "; streams of merged logs must have different names");
      owner[key] = log.root;
      Source s;
      s.log = &log;
      s.stream = name;
      s.type = sensor.type;
      s.sensor = &sensor;
      // The names it was recorded under (fusion-import keeps them in the rig), else our own.
      const std::string rostopic = ExtraString(sensor, "rostopic");
      const bool image = sensor.type == io::StreamType::kCamera || sensor.type == io::StreamType::kDepth;
      s.topic = !rostopic.empty() ? rostopic : prefix + "/" + name + (image ? "/image" : "");
      if (image) {
        const std::string info = ExtraString(sensor, "camera_info_topic");
        s.info_topic = !info.empty() ? info : ParentTopic(s.topic) + "/camera_info";
      }
      const std::string frame = ExtraString(sensor, "frame_id");
      s.frame_id = !frame.empty() ? frame : name;
      for (const std::string& t : {s.topic, s.info_topic}) {
        if (t.empty()) continue;
        auto [it, inserted] = topic_owner.emplace(t, (log.root / name).string());
        if (!inserted)
          throw InputError((log.root / name).string() + ": topic " + t + " is also published by " + it->second +
                           "; rename one of the streams or its rig rostopic");
      }
      const fs::path dir = log.StreamDir(name);
      switch (sensor.type) {
        case io::StreamType::kCamera:
        case io::StreamType::kDepth:
          if (!sensor.camera) throw InputError(log.root.string() + "/rig.yaml: sensor " + name + " has no intrinsics");
          s.images = io::ReadImageStream(dir);
          break;
        case io::StreamType::kScan:
          s.scans = io::ReadScanStream(dir);
          s.scan_extras = io::ReadScanExtras(dir, s.scans);
          break;
        case io::StreamType::kOdometry: s.odometry = io::ReadOdometryStream(dir); break;
        case io::StreamType::kPose: s.poses = io::ReadPoseStream(dir); break;
        case io::StreamType::kCmdVel: s.cmds = io::ReadCmdVelStream(dir); break;
        case io::StreamType::kTracks: break;  // no ROS message type of the contract yet: not exported
      }
      if (s.size() > 0) sources.push_back(std::move(s));
    }
    for (const auto& e : log.rig.transforms) {
      auto it = edges.find(e.child);
      if (it == edges.end()) {
        edges[e.child] = {e.parent, e.T_parent_child};
        edge_order.push_back(e.child);
      } else if (it->second.first != e.parent ||
                 !it->second.second.matrix().isApprox(e.T_parent_child.matrix(), 1e-9)) {
        warnings.push_back(log.root.string() + "/rig.yaml: transform " + e.parent + " -> " + e.child +
                           " differs from an earlier log's; the earlier one is exported");
      }
    }
  }

  std::vector<Event>& events = ep.events;
  for (std::size_t si = 0; si < sources.size(); ++si)
    for (std::size_t i = 0; i < sources[si].size(); ++i) events.push_back({sources[si].TimeAt(i), si, i});
  std::stable_sort(events.begin(), events.end(), [](const Event& a, const Event& b) { return a.t_ns < b.t_ns; });
  // Stamps are the logs' own (fusion-import keeps the bag's header stamps). A clock that starts
  // at 0 (fusion-sim) would stamp the first messages 0, which tf reads as "the latest": such
  // logs are shifted by kZeroClockOffsetNs unless options.time_offset_ns says otherwise.
  TimeNs& offset = ep.offset;
  if (options.time_offset_ns) {
    offset = *options.time_offset_ns;
  } else if (!events.empty() && events.front().t_ns == 0) {
    offset = kZeroClockOffsetNs;
    warnings.push_back("the logs' clock starts at 0 (tf reads a stamp of 0 as \"latest\"): every stamp is shifted by " +
                       std::to_string(NsToSeconds(offset)) + " s (--time-offset 0 keeps them)");
  }
  // Every stamp written is a ROS time (ToRosTime's range) after the offset; checked on the
  // first and last event, before the addition (INT64_MAX + 1 s overflowed), and named by the
  // stream's data.csv (a negative first stamp was blamed on the "rig transforms" stamped with it).
  for (const Event* e :
       {events.empty() ? nullptr : &events.front(), events.empty() ? nullptr : &events.back()}) {
    if (!e) continue;
    // |offset| <= 1e18 ns (--time-offset is at most 1e9 s): neither bound overflows.
    const bool fits = e->t_ns >= -offset && e->t_ns <= kMaxRosTimeNs - offset;
    if (!fits) {
      const Source& s = sources[e->source];
      throw InputError((s.log->root / s.stream / "data.csv").string() + ": timestamp " +
                       std::to_string(e->t_ns) + " ns + " + std::to_string(offset) +
                       " ns of time offset is outside a ROS time (0 to " + std::to_string(kMaxRosTimeNs) +
                       " ns)");
    }
  }
  for (Event& e : events) e.t_ns += offset;
  ep.t_first = events.empty() ? kZeroClockOffsetNs : events.front().t_ns;
  ep.t_last = events.empty() ? kZeroClockOffsetNs : events.back().t_ns;

  // The streams that drive /tf for rviz: odom -> base_link from the first odometry stream; the
  // first pose stream gives map -> base_link without odometry and map -> odom with it (the pose
  // times, T_map_odom = T_map_base * T_odom_base^-1 with odometry interpolated there); with
  // odometry alone the map frame is the odom frame (identity on /tf_static).
  constexpr std::size_t kNone = ExportPlan::kNone;
  std::size_t& tf_odometry = ep.tf_odometry;
  std::size_t& tf_pose = ep.tf_pose;
  for (std::size_t si = 0; si < sources.size(); ++si) {
    if (sources[si].type == io::StreamType::kOdometry && tf_odometry == kNone) tf_odometry = si;
    if (sources[si].type == io::StreamType::kPose && tf_pose == kNone) tf_pose = si;
  }
  const bool map_is_odom = tf_odometry != kNone && tf_pose == kNone;
  if (map_is_odom && !edges.count(options.odom_frame) && options.map_frame != options.odom_frame) {
    edges[options.odom_frame] = {options.map_frame, Isometry3::Identity()};
    edge_order.push_back(options.odom_frame);
  }

  return ep;
}

// The trajectory (the stream that drives /tf) and the robot's outline, for the Foxglove file.
internal::FoxgloveExtras FoxgloveExtrasOf(const ExportPlan& ep, const ExportOptions& options) {
  internal::FoxgloveExtras e;
  e.base_frame = options.base_frame;
  if (ep.tf_odometry != ExportPlan::kNone) {
    e.path_frame = options.odom_frame;
    for (const auto& o : ep.sources[ep.tf_odometry].odometry) e.path.push_back(o.pose);
  } else if (ep.tf_pose != ExportPlan::kNone) {
    e.path_frame = options.map_frame;
    for (const auto& p : ep.sources[ep.tf_pose].poses) e.path.push_back(p.pose);
  }
  // The footprint fusion-plan used (its OUT/plan.yaml) when a log is one, else the default robot's.
  plan::NavigatorOptions nav;
  for (const io::LogDir& log : ep.logs) {
    std::error_code ec;
    if (fs::is_regular_file(log.root / "plan.yaml", ec)) {
      nav = pipeline::ReadRobotConfig(log.root / "plan.yaml").navigator;
      break;
    }
  }
  const plan::Footprint& f = nav.dwa.footprint;
  if (f.IsCircle()) {
    constexpr int kCircleVertices = 32;
    for (int i = 0; i < kCircleVertices; ++i) {
      const double a = 2.0 * M_PI * i / kCircleVertices;
      e.footprint_base.emplace_back(f.radius_m * std::cos(a), f.radius_m * std::sin(a));
    }
  } else {
    e.footprint_base = f.polygon_base;
  }
  return e;
}

// Writes the plan's messages, in time order, to a sink (Ros1Sink, Ros2McapSink, FoxgloveSink).
template <class Sink>
void WriteAll(ExportPlan& ep, Sink& sink, const fs::path& bag_path, const ExportOptions& options) {
  const std::vector<io::LogDir>& logs = ep.logs;
  std::vector<std::string>& warnings = ep.warnings;
  const std::vector<Source>& sources = ep.sources;
  auto& edges = ep.edges;
  const auto& edge_order = ep.edge_order;
  const TimeNs t_first = ep.t_first, t_last = ep.t_last;
  constexpr std::size_t kNone = ExportPlan::kNone;
  const std::size_t tf_odometry = ep.tf_odometry, tf_pose = ep.tf_pose;
  const TimeNs offset = ep.offset;
  const std::vector<Event>& events = ep.events;
  std::error_code ec;
  if constexpr (std::is_same_v<Sink, internal::FoxgloveSink>) sink.WriteExtras(t_first, FoxgloveExtrasOf(ep, options));
  // Latched, once, at the start: the rig and the static map.
  if (!edges.empty()) {
    tf2_msgs::TFMessage tf;
    for (const std::string& child : edge_order) {
      geometry_msgs::TransformStamped t;
      t.header.stamp = ToRosTime(t_first, "rig transforms");
      t.header.frame_id = edges[child].first;
      t.child_frame_id = child;
      t.transform = IsometryToMsg(edges[child].second);
      tf.transforms.push_back(t);
    }
    sink.Write("/tf_static", t_first, tf, true);
  }
  bool map_written = false;
  for (const io::LogDir& log : logs) {
    const auto map_yaml = log.MapYaml();
    if (!map_yaml) continue;
    if (map_written) {
      warnings.push_back(map_yaml->string() + ": a second static map; only the first log's is exported");
      continue;
    }
    const io::OccupancyGrid grid = io::ReadMap(*map_yaml);
    sink.Write("/map", t_first, GridToMsg(grid, ToRosTime(t_first, map_yaml->string()), options.map_frame), true);
    map_written = true;
  }

  Progress progress("fusion-export: " + bag_path.filename().string(), events.size(), options.show_progress);
  std::size_t done = 0;
  std::size_t map_odom_skipped = 0;
  for (const Event& ev : events) {
    const Source& s = sources[ev.source];
    const std::string where = RowWhere(s, ev.index);
    const ::ros::Time stamp = ToRosTime(ev.t_ns, where);
    switch (s.type) {
      case io::StreamType::kCamera:
      case io::StreamType::kDepth: {
        const io::ImageRecord& rec = s.images[ev.index];
        const fs::path png = s.log->ImagePath(s.stream, rec.filename);
        sensor_msgs::Image img =
            s.type == io::StreamType::kDepth
                ? DepthImageToMsg(io::ReadDepthImage(png), s.sensor->depth_scale, stamp, s.frame_id)
                : CameraImageToMsg(io::ReadImage(png), stamp, s.frame_id);
        const CameraModel& cam = *s.sensor->camera;
        if (static_cast<int>(img.width) != cam.width || static_cast<int>(img.height) != cam.height)
          throw InputError(png.string() + ": image is " + std::to_string(img.width) + "x" + std::to_string(img.height) +
                           " but rig.yaml gives " + s.stream + " a resolution of " + std::to_string(cam.width) + "x" +
                           std::to_string(cam.height));
        sink.Write(s.topic, ev.t_ns, img);
        sink.Write(s.info_topic, ev.t_ns, CameraInfoToMsg(cam, stamp, s.frame_id));
        break;
      }
      case io::StreamType::kScan: {
        io::ScanRecord scan = s.scans[ev.index];
        scan.t_ns = ev.t_ns;
        sink.Write(s.topic, ev.t_ns,
                   ScanToMsg(scan, s.frame_id, where, s.scan_extras.empty() ? nullptr : &s.scan_extras[ev.index]));
        break;
      }
      case io::StreamType::kOdometry: {
        io::OdometryRecord rec = s.odometry[ev.index];
        rec.t_ns = ev.t_ns;
        const nav_msgs::Odometry odom = OdometryToMsg(rec, options.odom_frame, options.base_frame, where);
        sink.Write(s.topic, ev.t_ns, odom);
        if (tf_odometry == ev.source) sink.Write("/tf", ev.t_ns, TfOf(odom.header, options.base_frame, odom.pose.pose));
        break;
      }
      case io::StreamType::kPose: {
        io::PoseRecord rec = s.poses[ev.index];
        rec.t_ns = ev.t_ns;
        const geometry_msgs::PoseStamped pose = PoseToMsg(rec, options.map_frame, where);
        sink.Write(s.topic, ev.t_ns, pose);
        if (tf_pose == ev.source && tf_odometry == kNone) {
          sink.Write("/tf", ev.t_ns, TfOf(pose.header, options.base_frame, pose.pose));
        } else if (tf_pose == ev.source) {
          const auto odom = OdometryAt(sources[tf_odometry].odometry, ev.t_ns - offset);
          if (!odom) {
            ++map_odom_skipped;
            break;
          }
          const Isometry3 T_map_odom = Planar3(rec.pose) * Planar3(*odom).inverse();
          geometry_msgs::TransformStamped t;
          t.header.stamp = stamp;
          t.header.frame_id = options.map_frame;
          t.child_frame_id = options.odom_frame;
          t.transform = IsometryToMsg(T_map_odom);
          tf2_msgs::TFMessage tf;
          tf.transforms.push_back(t);
          sink.Write("/tf", ev.t_ns, tf);
        }
        break;
      }
      case io::StreamType::kCmdVel:
        if (ev.t_ns < 0) throw InputError(where + ": timestamp " + std::to_string(ev.t_ns) + " ns is negative; a ROS time cannot hold it");
        sink.Write(s.topic, ev.t_ns, CmdVelToMsg(s.cmds[ev.index]));
        break;
      case io::StreamType::kTracks: FUSION_CHECK(false, "tracks streams are not exported");
    }
    if (++done % 64 == 0) progress.Update(done);
  }
  progress.Update(done);
  progress.Finish();
  if (map_odom_skipped > 0)
    warnings.push_back(std::to_string(map_odom_skipped) + " poses outside the odometry's time range: no map -> " +
                       options.odom_frame + " at their times");

  // Costmap layers of the logs' results: the final maps, at the end of the recording, in the
  // frame their summary.json names (odom when they were built from odometry).
  std::set<std::string> costmap_topics;
  for (const io::LogDir& log : logs) {
    const fs::path dir = log.root / "costmap" / "final";
    if (!fs::is_directory(dir, ec)) continue;
    const std::optional<std::string> frame = CostmapFrame(dir);
    const std::string& frame_id = frame && *frame == "odom" ? options.odom_frame : options.map_frame;
    std::vector<fs::path> yamls;
    for (const auto& entry : fs::directory_iterator(dir))
      if (entry.path().extension() == ".yaml") yamls.push_back(entry.path());
    std::sort(yamls.begin(), yamls.end());
    for (const fs::path& yaml : yamls) {
      const std::string topic = "/costmap/" + yaml.stem().string();
      if (!costmap_topics.insert(topic).second) {
        warnings.push_back(yaml.string() + ": " + topic + " already exported from an earlier log; skipped");
        continue;
      }
      const io::OccupancyGrid grid = io::ReadMap(yaml);
      sink.Write(topic, t_last, GridToMsg(grid, ToRosTime(t_last, yaml.string()), frame_id), true);
    }
  }
}

}  // namespace

std::optional<ExportFormat> ExportFormatOf(const fs::path& out, bool foxglove) {
  if (out.extension() == ".mcap") return foxglove ? ExportFormat::kMcapFoxglove : ExportFormat::kMcapRos2;
  if (foxglove) return std::nullopt;
  return ExportFormat::kRosbag1;
}

ExportResult ExportLogs(const std::vector<fs::path>& log_paths, const fs::path& bag_path, const ExportOptions& options) {
  ExportPlan ep = LoadExport(log_paths, options);
  std::error_code ec;
  if (!bag_path.parent_path().empty()) fs::create_directories(bag_path.parent_path(), ec);
  TempFile tmp(bag_path);
  ExportResult result;
  rosbag2::McapWriterOptions mcap;
  mcap.compression = options.mcap_compression;
  switch (options.format) {
    case ExportFormat::kRosbag1: {
      rosbag::Bag bag;
      try {
        bag.open(tmp.path().string(), rosbag::bagmode::Write);
      } catch (const rosbag::BagException& e) {
        throw InputError(bag_path.string() + ": cannot write the bag (" + e.what() + ")");
      }
      switch (options.compression) {
        case BagCompression::kNone: bag.setCompression(rosbag::compression::Uncompressed); break;
        case BagCompression::kLz4: bag.setCompression(rosbag::compression::LZ4); break;
        case BagCompression::kBz2: bag.setCompression(rosbag::compression::BZ2); break;
      }
      Ros1Sink sink(&bag);
      try {
        WriteAll(ep, sink, bag_path, options);
        result = sink.Result();
        bag.close();
      } catch (const rosbag::BagException& e) {
        throw InputError(bag_path.string() + ": writing the bag failed (" + e.what() + ")");
      }
      break;
    }
    case ExportFormat::kMcapRos2: {
      internal::Ros2McapSink sink(tmp.path(), mcap);
      WriteAll(ep, sink, bag_path, options);
      sink.Close();
      result = sink.Result();
      break;
    }
    case ExportFormat::kMcapFoxglove: {
      mcap.profile = "";  // not a rosbag2 file: Foxglove's schemas, JSON messages
      internal::FoxgloveSink sink(tmp.path(), mcap);
      WriteAll(ep, sink, bag_path, options);
      sink.Close();
      result = sink.Result();
      break;
    }
  }
  tmp.Commit();
  result.warnings = std::move(ep.warnings);
  return result;
}

}  // namespace fusion::ros
