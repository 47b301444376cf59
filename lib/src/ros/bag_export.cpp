#include "fusion/ros/bag_export.hpp"

#include <boost/make_shared.hpp>
#include <rosbag/bag.h>
#include <rosbag/exceptions.h>
#include <tf2_msgs/TFMessage.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <variant>

#include "fusion/core/error.hpp"
#include "fusion/core/progress.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/log.hpp"
#include "fusion/io/map.hpp"
#include "fusion/io/streams.hpp"
#include "fusion/plan/options_yaml.hpp"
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

std::string RowWhere(const Source& s, std::size_t i) {
  return (s.log->root / s.stream / "data.csv").string() + ": row " + std::to_string(i + 1);
}

}  // namespace

namespace {

// Everything the export writes, loaded and ordered before anything is written.
struct ExportPlan {
  std::vector<io::LogDir> logs;
  std::vector<std::string> warnings;
  std::vector<Source> sources;
  std::map<std::string, std::pair<std::string, Isometry3>> edges;  // child -> (parent, T)
  std::vector<std::string> edge_order;
  std::vector<Event> events;
  TimeNs t_first = 1, t_last = 1;
  static constexpr std::size_t kNone = static_cast<std::size_t>(-1);
  std::size_t tf_odometry = kNone, tf_pose = kNone;  // the streams that drive /tf for rviz
};

ExportPlan LoadExport(const std::vector<fs::path>& log_paths) {
  FUSION_CHECK(!log_paths.empty(), "ExportLogs needs at least one log");
  ExportPlan ep;
  std::vector<io::LogDir>& logs = ep.logs;
  logs.reserve(log_paths.size());
  for (const auto& p : log_paths) logs.push_back(io::LogDir::Open(p));

  std::vector<std::string>& warnings = ep.warnings;
  std::vector<Source>& sources = ep.sources;
  std::map<std::string, fs::path> owner;  // stream -> log that holds it
  // rig transforms merged by child; the first log that names a child wins.
  auto& edges = ep.edges;
  auto& edge_order = ep.edge_order;
  for (const io::LogDir& log : logs) {
    for (const auto& [name, sensor] : log.rig.sensors) {
      if (!log.HasStream(name)) continue;
      if (owner.count(name))
        throw InputError(log.root.string() + ": stream " + name + " is also in " + owner[name].string() +
                         "; streams of merged logs must have different names");
      owner[name] = log.root;
      Source s;
      s.log = &log;
      s.stream = name;
      s.type = sensor.type;
      s.sensor = &sensor;
      const fs::path dir = log.StreamDir(name);
      switch (sensor.type) {
        case io::StreamType::kCamera:
        case io::StreamType::kDepth:
          if (!sensor.camera) throw InputError(log.root.string() + "/rig.yaml: sensor " + name + " has no intrinsics");
          s.images = io::ReadImageStream(dir);
          break;
        case io::StreamType::kScan: s.scans = io::ReadScanStream(dir); break;
        case io::StreamType::kOdometry: s.odometry = io::ReadOdometryStream(dir); break;
        case io::StreamType::kPose: s.poses = io::ReadPoseStream(dir); break;
        case io::StreamType::kCmdVel: s.cmds = io::ReadCmdVelStream(dir); break;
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
  ep.t_first = events.empty() ? 1 : events.front().t_ns;
  ep.t_last = events.empty() ? 1 : events.back().t_ns;

  constexpr std::size_t kNone = ExportPlan::kNone;
  std::size_t& tf_odometry = ep.tf_odometry;
  std::size_t& tf_pose = ep.tf_pose;
  for (std::size_t si = 0; si < sources.size(); ++si) {
    if (sources[si].type == io::StreamType::kOdometry && tf_odometry == kNone) tf_odometry = si;
    if (sources[si].type == io::StreamType::kPose && tf_pose == kNone) tf_pose = si;
  }
  if (tf_odometry != kNone) tf_pose = kNone;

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
      nav = plan::ReadNavigatorOptions(log.root / "plan.yaml");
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
  const std::size_t tf_odometry = ep.tf_odometry, tf_pose = ep.tf_pose;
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
                ? DepthImageToMsg(io::ReadDepthImage(png), s.sensor->depth_scale, stamp, s.stream)
                : CameraImageToMsg(io::ReadImage(png), stamp, s.stream);
        const CameraModel& cam = *s.sensor->camera;
        if (static_cast<int>(img.width) != cam.width || static_cast<int>(img.height) != cam.height)
          throw InputError(png.string() + ": image is " + std::to_string(img.width) + "x" + std::to_string(img.height) +
                           " but rig.yaml gives " + s.stream + " a resolution of " + std::to_string(cam.width) + "x" +
                           std::to_string(cam.height));
        sink.Write("/" + s.stream + "/image", ev.t_ns, img);
        sink.Write("/" + s.stream + "/camera_info", ev.t_ns, CameraInfoToMsg(cam, stamp, s.stream));
        break;
      }
      case io::StreamType::kScan:
        sink.Write("/" + s.stream, ev.t_ns, ScanToMsg(s.scans[ev.index], s.stream, where));
        break;
      case io::StreamType::kOdometry: {
        const nav_msgs::Odometry odom = OdometryToMsg(s.odometry[ev.index], options.odom_frame, options.base_frame, where);
        sink.Write("/" + s.stream, ev.t_ns, odom);
        if (tf_odometry == ev.source) sink.Write("/tf", ev.t_ns, TfOf(odom.header, options.base_frame, odom.pose.pose));
        break;
      }
      case io::StreamType::kPose: {
        const geometry_msgs::PoseStamped pose = PoseToMsg(s.poses[ev.index], options.map_frame, where);
        sink.Write("/" + s.stream, ev.t_ns, pose);
        if (tf_pose == ev.source) sink.Write("/tf", ev.t_ns, TfOf(pose.header, options.base_frame, pose.pose));
        break;
      }
      case io::StreamType::kCmdVel:
        if (ev.t_ns < 0) throw InputError(where + ": timestamp " + std::to_string(ev.t_ns) + " ns is negative; a ROS time cannot hold it");
        sink.Write("/" + s.stream, ev.t_ns, CmdVelToMsg(s.cmds[ev.index]));
        break;
    }
    if (++done % 64 == 0) progress.Update(done);
  }
  progress.Update(done);
  progress.Finish();

  // Costmap layers of the logs' results: the final maps, at the end of the recording.
  std::set<std::string> costmap_topics;
  for (const io::LogDir& log : logs) {
    const fs::path dir = log.root / "costmap" / "final";
    if (!fs::is_directory(dir, ec)) continue;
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
      sink.Write(topic, t_last, GridToMsg(grid, ToRosTime(t_last, yaml.string()), options.map_frame), true);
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
  ExportPlan ep = LoadExport(log_paths);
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
