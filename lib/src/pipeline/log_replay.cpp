#include "fusion/pipeline/log_replay.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <opencv2/core/mat.hpp>
#include <tuple>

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
  if (a.t_ns == t) return a.pose;  // exactly what was logged (WrapAngle may move an angle by an ulp)
  const double s = static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  return {a.pose.x + s * (b.pose.x - a.pose.x), a.pose.y + s * (b.pose.y - a.pose.y),
          WrapAngle(a.pose.theta + s * WrapAngle(b.pose.theta - a.pose.theta))};
}

namespace {

// The root frame of `frames` in `tree` (the frame that has no parent above them), if they share one.
std::optional<std::string> CommonRoot(const TransformTree& tree, const std::vector<std::string>& frames) {
  std::map<std::string, std::string> parent;
  for (const auto& e : tree.Edges()) parent[e.child] = e.parent;
  std::optional<std::string> root;
  for (std::string f : frames) {
    for (std::size_t hops = 0; parent.count(f) && hops <= parent.size(); ++hops) f = parent.at(f);
    if (root && *root != f) return std::nullopt;
    root = f;
  }
  return root;
}

}  // namespace

ReplaySources FindReplaySources(const io::LogDir& log, const LogReplayOptions& options) {
  options.Validate();
  ReplaySources src;
  const std::string rig_origin = (log.root / "rig.yaml").string();
  // Poses: the pose stream, else odometry, else (only when told) a robot standing still.
  const auto pose_streams = log.Streams(io::StreamType::kPose);
  const auto odom_streams = log.Streams(io::StreamType::kOdometry);
  if (!pose_streams.empty()) {
    src.pose_stream = std::find(pose_streams.begin(), pose_streams.end(), "pose") != pose_streams.end()
                          ? "pose"
                          : pose_streams.front();
    src.map_poses = true;
  } else if (!odom_streams.empty()) {
    src.pose_stream = odom_streams.front();
  }
  if (options.stationary && !src.pose_stream.empty())
    throw InputError("--stationary: " + log.root.string() + " has the " +
                     (src.map_poses ? "pose" : "odometry") + " stream '" + src.pose_stream +
                     "', which says where the robot was");
  if (src.pose_stream.empty() && !options.stationary)
    throw UnsolvableError(
        log.root.string() +
        ": no pose or odometry stream: the robot's pose is needed (a pose or odometry stream in " +
        rig_origin + ", or --stationary for a robot that stood at the origin for the whole log)");
  src.stationary = options.stationary;

  // Lasers: the control one first.
  for (const auto& name : log.Streams(io::StreamType::kScan))
    if (!IsProjectOutput(name)) src.lasers.push_back(name);
  if (!options.laser.empty()) {
    const auto it = std::find(src.lasers.begin(), src.lasers.end(), options.laser);
    if (it == src.lasers.end()) throw InputError(rig_origin + ": no scan stream '" + options.laser + "'");
    std::rotate(src.lasers.begin(), it, it + 1);
  }
  if (options.depth) src.depth = log.Streams(io::StreamType::kDepth);
  // A standing robot's rig may know only its sensors (a laser bag without TF): the frame its
  // lasers hang from stands at the origin.
  const TransformTree tree = log.rig.Tree();
  if (src.stationary && !tree.HasFrame("base_link") && !src.lasers.empty() && src.depth.empty()) {
    if (const auto root = CommonRoot(tree, src.lasers)) src.base_frame = *root;
  }
  return src;
}

LogReplay::LogReplay(const io::LogDir& log, const PipelineOptions& options, const LogReplayOptions& replay,
                     std::optional<io::OccupancyGrid> static_map)
    : options_(replay), sources_(FindReplaySources(log, replay)), streams_(std::make_unique<Streams>()) {
  Streams& s = *streams_;
  s.log = log;
  const std::string rig_origin = (log.root / "rig.yaml").string();
  const TransformTree tree = log.rig.Tree();
  const std::string& base = sources_.base_frame;

  const auto odometry_streams = log.Streams(io::StreamType::kOdometry);
  if (!odometry_streams.empty()) {
    odometry_ = io::ReadOdometryStream(log.StreamDir(odometry_streams.front()));
    odometry_t_ = io::Timestamps(odometry_);
  }
  if (sources_.map_poses) {
    poses_ = io::ReadPoseStream(log.StreamDir(sources_.pose_stream));
  } else if (!sources_.stationary) {
    const std::vector<io::OdometryRecord> odometry =
        sources_.pose_stream == (odometry_streams.empty() ? "" : odometry_streams.front())
            ? odometry_
            : io::ReadOdometryStream(log.StreamDir(sources_.pose_stream));
    for (const auto& r : odometry) poses_.push_back({r.t_ns, r.pose});
  }
  if (poses_.empty() && !sources_.stationary)
    throw UnsolvableError(io::DataCsv(log.StreamDir(sources_.pose_stream)).string() +
                          ": no records: the costmap needs the robot's pose");

  for (const auto& name : sources_.lasers) {
    const auto T = tree.Find(base, name);
    if (!T)
      throw InputError(rig_origin + ": transforms: no chain connects scan sensor '" + name + "' to " + base);
    s.scans.push_back({*T, io::ReadScanStream(log.StreamDir(name))});
  }
  // The cameras project onto the control laser's beams (or their own without a laser).
  const Isometry3 T_base_laser = s.scans.empty() ? Isometry3::Identity() : s.scans.front().T_base_laser;
  robot_ = std::make_unique<RobotPipeline>(options);
  for (const auto& name : sources_.depth) {
    const io::SensorSpec& spec = log.rig.Sensor(name);
    if (!spec.camera) throw InputError(rig_origin + ": sensors." + name + ": a depth stream needs intrinsics");
    if (!(spec.depth_scale > 0.0)) throw InputError(rig_origin + ": sensors." + name + ".depth_scale must be > 0");
    const auto T_base_cam = tree.Find(base, name);
    if (!T_base_cam)
      throw InputError(rig_origin + ": transforms: no chain connects depth sensor '" + name + "' to " + base);
    Streams::Depth d;
    d.frames = io::ReadImageStream(log.StreamDir(name));
    log.CheckFirstFrameResolution(name, d.frames);  // before the rays are built for the rig's resolution
    d.index = robot_->AddCamera(name, *spec.camera, spec.depth_scale, *T_base_cam, T_base_laser);
    d.width = spec.camera->width;
    d.height = spec.camera->height;
    s.depths.push_back(std::move(d));
  }

  // One clock for every stream replayed: a stream off by 1000 s is named here, not skipped
  // message by message and then blamed on another.
  std::vector<io::StreamTimeSpan> spans;
  if (!sources_.stationary) spans.push_back(io::SpanOf(sources_.pose_stream, poses_));
  for (std::size_t k = 0; k < s.scans.size(); ++k)
    spans.push_back(io::SpanOf(sources_.lasers[k], s.scans[k].records));
  for (std::size_t k = 0; k < s.depths.size(); ++k)
    spans.push_back(io::SpanOf(sources_.depth[k], s.depths[k].frames));
  io::RequireOneClock(log, spans, SecondsToNs(options_.max_pose_extrapolation_s));

  for (std::size_t k = 0; k < s.scans.size(); ++k)
    for (std::size_t i = 0; i < s.scans[k].records.size(); ++i)
      s.events.push_back({s.scans[k].records[i].t_ns, k == 0 ? EventKind::kScan : EventKind::kOtherScan, k, i});
  for (std::size_t k = 0; k < s.depths.size(); ++k)
    for (std::size_t i = 0; i < s.depths[k].frames.size(); ++i) s.events.push_back({s.depths[k].frames[i].t_ns, EventKind::kDepth, k, i});
  std::sort(s.events.begin(), s.events.end());
  if (sources_.stationary) {
    if (s.events.empty())
      throw UnsolvableError(log.root.string() + ": a stationary robot's log without scans or depth frames");
    // Standing at the origin from the first message to the last.
    poses_ = {{s.events.front().t_ns, Pose2{}}, {s.events.back().t_ns, Pose2{}}};
  }
  start_ = s.events.empty() ? poses_.front().t_ns : s.events.front().t_ns;
  end_ = s.events.empty() ? poses_.back().t_ns : s.events.back().t_ns;
  time_ = start_;

  // Static map: given, else the log's own when the poses are in its frame.
  if (!static_map && sources_.map_poses) {
    if (const auto yaml = log.MapYaml()) static_map = io::ReadMap(*yaml);
  }
  if (static_map) robot_->SetStaticMap(std::move(*static_map));
  robot_->StartCostmap(PoseAt(start_));
}

LogReplay::~LogReplay() = default;
LogReplay::LogReplay(LogReplay&&) noexcept = default;
LogReplay& LogReplay::operator=(LogReplay&&) noexcept = default;

Pose2 LogReplay::PoseAt(TimeNs t) const { return InterpolateTrajectory(poses_, t); }

plan::Velocity LogReplay::VelocityAt(TimeNs t, TimeNs period_ns) const {
  FUSION_CHECK(period_ns > 0, "LogReplay::VelocityAt: the period must be > 0");
  if (const auto k = LatestNotNewer(odometry_t_, t, 5 * period_ns))
    return {odometry_[*k].v_mps, odometry_[*k].omega_radps};
  if (t - period_ns < start_) return {};
  const Pose2 now = PoseAt(t), prev = PoseAt(t - period_ns);
  const double dt = NsToSeconds(period_ns);
  const Vec2 d = now.translation() - prev.translation();
  const double forward = std::cos(prev.theta) * d.x() + std::sin(prev.theta) * d.y();
  return {forward / dt, WrapAngle(now.theta - prev.theta) / dt};
}

LogReplay::Tick LogReplay::PlanAt(TimeNs t, TimeNs period_ns) {
  FUSION_CHECK(robot_->has_goal(), "LogReplay::PlanAt: set a goal first");
  AdvanceTo(t);
  Tick tick;
  tick.t_ns = t;
  tick.pose = PoseAt(t);
  tick.measured = VelocityAt(t, period_ns);
  std::optional<plan::PlannerOutput> out = robot_->Plan(t, tick.pose, tick.measured);
  FUSION_CHECK(out.has_value(), "the replay's pipeline has a goal and a costmap");
  tick.out = std::move(*out);
  return tick;
}

std::vector<Pose2> LogReplay::PathSoFar() const {
  std::vector<Pose2> path;
  for (const auto& r : poses_) {
    if (r.t_ns > time_) break;
    path.push_back(r.pose);
  }
  if (path.empty()) path.push_back(PoseAt(time_));
  return path;
}

std::optional<std::string> LogReplay::WhyGoalIsNeverInCostmap(const Vec2& goal) const {
  const costmap::GridGeometry& g = costmap().geometry();
  char text[256];
  if (costmap().has_static_map()) {
    if (g.Contains(goal)) return std::nullopt;
    std::snprintf(text, sizeof text,
                  "(%.3f, %.3f) is outside the static map: x in [%.3f, %.3f], y in [%.3f, %.3f] m", goal.x(),
                  goal.y(), g.origin_m.x(), g.origin_m.x() + g.width_m(), g.origin_m.y(),
                  g.origin_m.y() + g.height_m());
    return std::string(text);
  }
  // The window at pose p is the one LayeredCostmap moves to: n cells, origin (floor(p / res) - n / 2) * res.
  const double res = g.resolution_m;
  const int n = g.width;
  auto inside = [&](const Vec2& p) {
    const Vec2 origin((std::floor(p.x() / res) - n / 2) * res, (std::floor(p.y() / res) - n / 2) * res);
    const costmap::GridGeometry at{n, n, res, origin};
    return at.Contains(goal);
  };
  // The poses of the replay's span: its records, and points at most a cell apart between them.
  std::vector<Vec2> path = {PoseAt(start_).translation()};
  for (const auto& r : poses_)
    if (r.t_ns > start_ && r.t_ns < end_) path.push_back(r.pose.translation());
  path.push_back(PoseAt(end_).translation());
  double nearest = std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < path.size(); ++k) {
    const Vec2 a = path[k], b = k + 1 < path.size() ? path[k + 1] : path[k];
    const int steps = std::max(1, static_cast<int>(std::ceil((b - a).norm() / res)));
    for (int i = 0; i <= steps; ++i) {
      const Vec2 p = a + (b - a) * (static_cast<double>(i) / steps);
      if (inside(p)) return std::nullopt;
      nearest = std::min(nearest, (goal - p).cwiseAbs().maxCoeff());
    }
  }
  std::snprintf(
      text, sizeof text,
      "(%.3f, %.3f) is never inside the rolling costmap window (%.2f m square around the robot): the "
      "logged poses come no nearer than %.2f m along x or y",
      goal.x(), goal.y(), n * res, nearest);
  return std::string(text);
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
  const std::filesystem::path path = s.log.ImagePath(sources_.depth[e.stream], d.frames[e.index].filename);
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
