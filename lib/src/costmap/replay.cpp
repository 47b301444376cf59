#include "fusion/costmap/replay.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>

#include <opencv2/core/mat.hpp>

#include "fusion/core/error.hpp"
#include "fusion/io/images.hpp"
#include "fusion/project/rig_cameras.hpp"

namespace fusion::costmap {
namespace {

// fusion-project's outputs: scans of the cameras, not of a laser.
bool IsProjectOutput(const std::string& stream) { return stream == "camera_scan" || stream == "fused_scan"; }

enum class EventKind { kScan = 0, kDepth = 1 };
struct Event {
  TimeNs t_ns;
  EventKind kind;
  std::size_t stream, index;
  bool operator<(const Event& o) const {
    return std::tie(t_ns, kind, stream, index) < std::tie(o.t_ns, o.kind, o.stream, o.index);
  }
};

}  // namespace

struct CostmapReplay::Streams {
  io::LogDir log;
  struct Scan {
    Isometry3 T_base_laser;
    std::vector<io::ScanRecord> records;
  };
  struct Depth {
    project::DepthCamera cam;
    Isometry3 T_base_cam;
    double footprint_fov_rad = 0.0;
    std::vector<io::ImageRecord> frames;
  };
  std::vector<Scan> scans;
  std::vector<Depth> depths;
  std::vector<Event> events;
  // Scratch reused between frames.
  project::ScanAccumulator acc;
  project::ProjectionScratch scratch;
  Points3f band_base, band_map, evidence_map;
};

void CostmapReplayOptions::Validate() const {
  costmap.Validate();
  projection.Validate();
  if (depth_stride < 1 || depth_stride > 64) throw InputError("costmap replay: depth_stride must lie in 1..64");
  if (!(max_pose_extrapolation_s >= 0.0)) throw InputError("costmap replay: max_pose_extrapolation_s must be >= 0");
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

CostmapReplay::CostmapReplay(const io::LogDir& log, const CostmapReplayOptions& options,
                             std::optional<io::OccupancyGrid> static_map)
    : options_(options), streams_(std::make_unique<Streams>()) {
  options_.Validate();
  // One height band: the projection's (its points are the camera layer's marks).
  options_.costmap.camera.min_obstacle_height_m = options_.projection.min_height_m;
  options_.costmap.camera.max_obstacle_height_m = options_.projection.max_height_m;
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

  // Sensors.
  for (const auto& name : log.Streams(io::StreamType::kScan)) {
    if (IsProjectOutput(name)) continue;
    const auto T = tree.Find("base_link", name);
    if (!T) throw InputError(rig_origin + ": transforms: no chain connects scan sensor '" + name + "' to base_link");
    s.scans.push_back({*T, io::ReadScanStream(log.StreamDir(name))});
    scan_names_.push_back(name);
  }
  for (const auto& name : log.Streams(io::StreamType::kDepth)) {
    Streams::Depth d;
    d.cam = project::MakeDepthCamera(log.rig, name, "base_link", rig_origin);
    d.T_base_cam = tree.T("base_link", name);
    // The frustum's footprint: the spread of its border rays' planar angles about its heading.
    const Vec3 z = d.T_base_cam.linear().col(2);
    const double heading = std::atan2(z.y(), z.x());
    for (double a : d.cam.rays.BorderAnglesRad())
      d.footprint_fov_rad = std::max(d.footprint_fov_rad, 2.0 * std::abs(WrapAngle(a - heading)));
    d.frames = io::ReadImageStream(log.StreamDir(name));
    s.depths.push_back(std::move(d));
    depth_names_.push_back(name);
  }

  for (std::size_t k = 0; k < s.scans.size(); ++k)
    for (std::size_t i = 0; i < s.scans[k].records.size(); ++i) s.events.push_back({s.scans[k].records[i].t_ns, EventKind::kScan, k, i});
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
  costmap_ = std::make_unique<LayeredCostmap>(options_.costmap, std::move(static_map), PoseAt(start_));
}

CostmapReplay::~CostmapReplay() = default;
CostmapReplay::CostmapReplay(CostmapReplay&&) noexcept = default;
CostmapReplay& CostmapReplay::operator=(CostmapReplay&&) noexcept = default;

Pose2 CostmapReplay::PoseAt(TimeNs t) const { return InterpolateTrajectory(poses_, t); }

std::vector<Pose2> CostmapReplay::PathSoFar() const {
  std::vector<Pose2> path;
  for (const auto& r : poses_) {
    if (r.t_ns > time_) break;
    path.push_back(r.pose);
  }
  if (path.empty()) path.push_back(PoseAt(time_));
  return path;
}

void CostmapReplay::AdvanceTo(TimeNs t) {
  while (next_event_ < streams_->events.size() && streams_->events[next_event_].t_ns <= t) {
    Feed(next_event_);
    time_ = std::max(time_, streams_->events[next_event_].t_ns);
    ++next_event_;
  }
  if (t > time_) time_ = std::min(t, std::max(end_, time_));
}

void CostmapReplay::Feed(std::size_t event_index) {
  Streams& s = *streams_;
  const Event& e = s.events[event_index];
  const TimeNs slack = SecondsToNs(options_.max_pose_extrapolation_s);
  if (e.t_ns < poses_.front().t_ns - slack || e.t_ns > poses_.back().t_ns + slack) {
    ++stats_.skipped_no_pose;
    return;
  }
  const Pose2 pose = PoseAt(e.t_ns);
  const Isometry3 T_map_base = pose.to3d();
  CostmapUpdateInput in;
  in.pose_map_base = pose;
  if (e.kind == EventKind::kScan) {
    const Streams::Scan& sc = s.scans[e.stream];
    in.scans.push_back({T_map_base * sc.T_base_laser, &sc.records[e.index]});
    costmap_->Update(in);
    ++stats_.scans;
    return;
  }
  Streams::Depth& d = s.depths[e.stream];
  const std::filesystem::path path = s.log.ImagePath(depth_names_[e.stream], d.frames[e.index].filename);
  const cv::Mat m = io::ReadDepthImage(path);
  if (m.cols != d.cam.camera.width || m.rows != d.cam.camera.height)
    throw InputError(path.string() + ": depth image is " + std::to_string(m.cols) + "x" + std::to_string(m.rows) +
                     ", the rig says " + std::to_string(d.cam.camera.width) + "x" + std::to_string(d.cam.camera.height));
  DepthImageView view;
  view.data = m.ptr<std::uint16_t>();
  view.width = m.cols;
  view.height = m.rows;
  view.stride = static_cast<int>(m.step1());
  view.depth_scale = d.cam.depth_scale;

  // The height band, filtered, from the project module (laser frame = base_link here).
  const project::ScanGrid grid = project::CombinedFovGrid({&d.cam.rays}, DegToRad(0.25));
  s.acc.Reset(grid, options_.projection.min_support_px);
  s.band_base.clear();
  project::ProjectionPoints out;
  out.cloud_laser = &s.band_base;
  project::AccumulateDepthFrame(d.cam.rays, view, options_.projection, &s.acc, &s.scratch, out);
  const Eigen::Isometry3f T = T_map_base.cast<float>();
  s.band_map.resize(s.band_base.size());
  for (std::size_t i = 0; i < s.band_base.size(); ++i) s.band_map[i] = T * s.band_base[i];

  // Free-space evidence: every stride-th pixel with a measured depth, also beyond the projection's
  // range_max (too noisy there to mark, but the ray is free up to the marking range all the same,
  // as a LiDAR's max-range beam; without it a person who walks away into open space, where nothing
  // is measured within range_max, could not be cleared). 0 (no measurement) is no evidence.
  s.evidence_map.clear();
  project::SampleDepthPoints(d.cam.rays, view, options_.depth_stride, options_.projection.range_min_m,
                             std::numeric_limits<double>::infinity(), T, &s.evidence_map);
  in.cameras.push_back({T_map_base * d.T_base_cam, d.footprint_fov_rad, &s.band_map, &s.evidence_map});
  costmap_->Update(in);
  ++stats_.depth_frames;
  stats_.band_points += s.band_map.size();
}

}  // namespace fusion::costmap
