#include "fusion/pipeline/log_replay.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

#include <opencv2/core/mat.hpp>

#include "fusion/core/error.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/log_check.hpp"

namespace fusion::pipeline {
namespace {

// fusion-project's outputs: scans of the cameras, not of a laser.
bool IsProjectOutput(const std::string& stream) { return stream == "camera_scan" || stream == "fused_scan"; }

// At one instant: the other lasers, the control laser, then the depth frames (a scan finds the
// frames of its own instant on the robot only when they came first: they come after here, as in
// the simulator, and are used by the next scan).
enum class EventKind { kOtherScan = 0, kScan = 1, kDepth = 2 };
struct Event {
  TimeNs t_ns;
  EventKind kind;
  std::size_t stream, index;
  bool operator<(const Event& o) const {
    return std::tie(t_ns, kind, stream, index) < std::tie(o.t_ns, o.kind, o.stream, o.index);
  }
};

}  // namespace

struct LogReplay::Streams {
  io::LogDir log;
  struct Scan {
    Isometry3 T_base_laser;
    std::vector<io::ScanRecord> records;
  };
  struct Depth {
    std::size_t index = 0;  // in the pipeline
    int width = 0, height = 0;
    std::vector<io::ImageRecord> frames;
  };
  std::vector<Scan> scans;  // [0]: the control laser
  std::vector<Depth> depths;
  std::vector<Event> events;
};

void LogReplayOptions::Validate() const {
  if (!(max_pose_extrapolation_s >= 0.0) || !std::isfinite(max_pose_extrapolation_s))
    throw InputError("max_pose_extrapolation must be a finite number of seconds >= 0");
}

Pose2 InterpolateTrajectory(const std::vector<io::PoseRecord>& traj, TimeNs t) {
  FUSION_CHECK(!traj.empty(), "empty trajectory");
  if (t <= traj.front().t_ns) return traj.front().pose;
  if (t >= traj.back().t_ns) return traj.back().pose;
  const auto it = std::upper_bound(traj.begin(), traj.end(), t, [](TimeNs a, const io::PoseRecord& r) { return a < r.t_ns; });
  const io::PoseRecord& b = *it;
  const io::PoseRecord& a = *(it - 1);
  const double s = static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  return {a.pose.x + s * (b.pose.x - a.pose.x), a.pose.y + s * (b.pose.y - a.pose.y),
          WrapAngle(a.pose.theta + s * WrapAngle(b.pose.theta - a.pose.theta))};
}

LogReplay::LogReplay(const io::LogDir& log, const PipelineOptions& options, const LogReplayOptions& replay,
                     std::optional<io::OccupancyGrid> static_map)
    : options_(replay), streams_(std::make_unique<Streams>()) {
  options_.Validate();
  Streams& s = *streams_;
  s.log = log;
  const std::string rig_origin = (log.root / "rig.yaml").string();
  const TransformTree tree = log.rig.Tree();

  // Poses: the pose stream, else odometry.
  const auto pose_streams = log.Streams(io::StreamType::kPose);
  const auto odom_streams = log.Streams(io::StreamType::kOdometry);
  if (!pose_streams.empty()) {
    pose_stream_ = std::find(pose_streams.begin(), pose_streams.end(), "pose") != pose_streams.end() ? "pose" : pose_streams.front();
    poses_ = io::ReadPoseStream(log.StreamDir(pose_stream_));
    map_poses_ = true;
  } else if (!odom_streams.empty()) {
    pose_stream_ = odom_streams.front();
    for (const auto& r : io::ReadOdometryStream(log.StreamDir(pose_stream_))) poses_.push_back({r.t_ns, r.pose});
  }
  if (poses_.empty())
    throw UnsolvableError(log.root.string() + ": no pose or odometry records: the costmap needs the robot's pose");

  // Lasers: the control one first.
  std::vector<std::string> lasers;
  for (const auto& name : log.Streams(io::StreamType::kScan))
    if (!IsProjectOutput(name)) lasers.push_back(name);
  if (!options_.laser.empty()) {
    const auto it = std::find(lasers.begin(), lasers.end(), options_.laser);
    if (it == lasers.end()) throw InputError(rig_origin + ": no scan stream '" + options_.laser + "'");
    std::rotate(lasers.begin(), it, it + 1);
  }
  for (const auto& name : lasers) {
    const auto T = tree.Find("base_link", name);
    if (!T) throw InputError(rig_origin + ": transforms: no chain connects scan sensor '" + name + "' to base_link");
    s.scans.push_back({*T, io::ReadScanStream(log.StreamDir(name))});
    scan_names_.push_back(name);
  }
  // The cameras project onto the control laser's beams (or their own without a laser).
  const Isometry3 T_base_laser = s.scans.empty() ? Isometry3::Identity() : s.scans.front().T_base_laser;
  robot_ = std::make_unique<RobotPipeline>(options);
  for (const auto& name : options_.depth ? log.Streams(io::StreamType::kDepth) : std::vector<std::string>{}) {
    const io::SensorSpec& spec = log.rig.Sensor(name);
    if (!spec.camera) throw InputError(rig_origin + ": sensors." + name + ": a depth stream needs intrinsics");
    if (!(spec.depth_scale > 0.0)) throw InputError(rig_origin + ": sensors." + name + ".depth_scale must be > 0");
    const auto T_base_cam = tree.Find("base_link", name);
    if (!T_base_cam) throw InputError(rig_origin + ": transforms: no chain connects depth sensor '" + name + "' to base_link");
    Streams::Depth d;
    d.frames = io::ReadImageStream(log.StreamDir(name));
    log.CheckFirstFrameResolution(name, d.frames);  // before the rays are built for the rig's resolution
    d.index = robot_->AddCamera(name, *spec.camera, spec.depth_scale, *T_base_cam, T_base_laser);
    d.width = spec.camera->width;
    d.height = spec.camera->height;
    s.depths.push_back(std::move(d));
    depth_names_.push_back(name);
  }

  // One clock for every stream replayed: a stream off by 1000 s is named here, not skipped
  // message by message and then blamed on another.
  std::vector<io::StreamTimeSpan> spans = {io::SpanOf(pose_stream_, poses_)};
  for (std::size_t k = 0; k < s.scans.size(); ++k)
    spans.push_back(io::SpanOf(scan_names_[k], s.scans[k].records));
  for (std::size_t k = 0; k < s.depths.size(); ++k)
    spans.push_back(io::SpanOf(depth_names_[k], s.depths[k].frames));
  io::RequireOneClock(log, spans, SecondsToNs(options_.max_pose_extrapolation_s));

  for (std::size_t k = 0; k < s.scans.size(); ++k)
    for (std::size_t i = 0; i < s.scans[k].records.size(); ++i)
      s.events.push_back({s.scans[k].records[i].t_ns, k == 0 ? EventKind::kScan : EventKind::kOtherScan, k, i});
  for (std::size_t k = 0; k < s.depths.size(); ++k)
    for (std::size_t i = 0; i < s.depths[k].frames.size(); ++i) s.events.push_back({s.depths[k].frames[i].t_ns, EventKind::kDepth, k, i});
  std::sort(s.events.begin(), s.events.end());
  start_ = s.events.empty() ? poses_.front().t_ns : s.events.front().t_ns;
  end_ = s.events.empty() ? poses_.back().t_ns : s.events.back().t_ns;
  time_ = start_;

  // Static map: given, else the log's own when the poses are in its frame.
  if (!static_map && map_poses_) {
    if (const auto yaml = log.MapYaml()) static_map = io::ReadMap(*yaml);
  }
  if (static_map) robot_->SetStaticMap(std::move(*static_map));
  robot_->StartCostmap(PoseAt(start_));
}

LogReplay::~LogReplay() = default;
LogReplay::LogReplay(LogReplay&&) noexcept = default;
LogReplay& LogReplay::operator=(LogReplay&&) noexcept = default;

Pose2 LogReplay::PoseAt(TimeNs t) const { return InterpolateTrajectory(poses_, t); }

std::vector<Pose2> LogReplay::PathSoFar() const {
  std::vector<Pose2> path;
  for (const auto& r : poses_) {
    if (r.t_ns > time_) break;
    path.push_back(r.pose);
  }
  if (path.empty()) path.push_back(PoseAt(time_));
  return path;
}

void LogReplay::AdvanceTo(TimeNs t) {
  while (next_event_ < streams_->events.size() && streams_->events[next_event_].t_ns <= t) {
    Feed(next_event_);
    time_ = std::max(time_, streams_->events[next_event_].t_ns);
    ++next_event_;
  }
  if (t > time_) time_ = std::min(t, std::max(end_, time_));
}

void LogReplay::Feed(std::size_t event_index) {
  Streams& s = *streams_;
  const Event& e = s.events[event_index];
  const TimeNs slack = SecondsToNs(options_.max_pose_extrapolation_s);
  if (e.t_ns < poses_.front().t_ns - slack || e.t_ns > poses_.back().t_ns + slack) {
    ++stats_.skipped_no_pose;
    return;
  }
  const Pose2 pose = PoseAt(e.t_ns);
  if (e.kind != EventKind::kDepth) {
    const Streams::Scan& sc = s.scans[e.stream];
    if (e.kind == EventKind::kScan) {
      const ScanTick tick = robot_->OnScan(sc.records[e.index], sc.T_base_laser, pose, plan::Velocity{}, false);
      if (on_scan) on_scan(tick);
    } else {
      robot_->AddScan(sc.records[e.index], sc.T_base_laser, pose);
    }
    ++stats_.scans;
    return;
  }
  const Streams::Depth& d = s.depths[e.stream];
  const std::filesystem::path path = s.log.ImagePath(depth_names_[e.stream], d.frames[e.index].filename);
  const cv::Mat m = io::ReadDepthImage(path);
  if (m.cols != d.width || m.rows != d.height)
    throw InputError(path.string() + ": depth image is " + std::to_string(m.cols) + "x" + std::to_string(m.rows) +
                     ", the rig says " + std::to_string(d.width) + "x" + std::to_string(d.height));
  const DepthArrival a = robot_->AddDepth(d.index, e.t_ns, m, pose);
  if (a.in_costmap) {
    ++stats_.depth_frames;
    stats_.band_points += a.band_points;
  }
}

}  // namespace fusion::pipeline
