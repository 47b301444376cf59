#include "fusion/ros/live_pipeline.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <limits>
#include <sstream>

#include "fusion/core/error.hpp"
#include "fusion/project/fusion.hpp"

namespace fusion::ros {

namespace {
// Frames kept per camera: a 30 Hz camera and a 40 Hz laser need two; three absorb jitter.
constexpr std::size_t kFramesKept = 3;

std::string Seconds(double s) {
  std::ostringstream o;
  o.precision(3);
  o << s;
  return o.str();
}
}  // namespace

struct LivePipeline::Camera {
  std::string name;
  CameraModel model;
  double depth_scale = 0.001;
  Isometry3 T_base_cam = Isometry3::Identity();
  project::CameraRays rays;
  double footprint_fov_rad = 0.0;  // planar field of view, for the camera layer's clearing
  double max_planar_range_m = 0.0;
  struct Frame {
    TimeNs t_ns;
    cv::Mat depth;
  };
  std::deque<Frame> frames;  // oldest first
  // A 30 Hz camera serves about 1.3 of the 40 Hz scans: its latest frame is projected once (onto
  // the scan grid, then merged into each scan's accumulator) and inserted into the costmap once.
  std::optional<TimeNs> projected_t_ns, in_costmap_t_ns;
  project::ScanAccumulator frame_acc;
  Points3f band_laser, band_map, evidence_map;
};

void LiveOptions::Validate() const {
  projection.Validate();
  if (!(max_age_s >= 0.0)) throw InputError("max_age must be >= 0 s");
  if (cloud_stride_px < 1 || cloud_stride_px > 64) throw InputError("cloud_stride must lie in 1..64 pixels");
  costmap.Validate();
  distance.Validate();
  navigator.Validate();
}

LivePipeline::LivePipeline(const LiveOptions& options) : options_(options) {
  options_.costmap.rolling = true;
  // One height band for the projection and the costmap's camera layer.
  options_.costmap.camera.min_obstacle_height_m = options_.projection.min_height_m;
  options_.costmap.camera.max_obstacle_height_m = options_.projection.max_height_m;
  options_.Validate();
}

LivePipeline::~LivePipeline() = default;

std::size_t LivePipeline::AddCamera(const std::string& name, const CameraModel& camera, double depth_scale,
                                    const Isometry3& T_base_cam, const Isometry3& T_base_laser) {
  FUSION_CHECK(!CameraIndex(name), "camera registered twice");
  FUSION_CHECK(depth_scale > 0.0, "depth_scale must be positive");
  auto c = std::make_unique<Camera>();
  c->name = name;
  c->model = camera;
  c->depth_scale = depth_scale;
  c->T_base_cam = T_base_cam;
  const Isometry3 T_laser_cam = T_base_laser.inverse() * T_base_cam;
  c->rays = project::CameraRays(camera, T_laser_cam, T_base_laser);
  const Vec3 axis_laser = T_laser_cam.linear() * Vec3::UnitZ();
  const double heading = std::atan2(axis_laser.y(), axis_laser.x());
  for (double a : c->rays.BorderAnglesRad())
    c->footprint_fov_rad = std::max(c->footprint_fov_rad, 2.0 * std::abs(WrapAngle(a - heading)));
  c->max_planar_range_m = c->rays.MaxPlanarRange(options_.projection.range_max_m);
  cameras_.push_back(std::move(c));
  return cameras_.size() - 1;
}

std::optional<std::size_t> LivePipeline::CameraIndex(const std::string& name) const {
  for (std::size_t i = 0; i < cameras_.size(); ++i)
    if (cameras_[i]->name == name) return i;
  return std::nullopt;
}

void LivePipeline::AddDepth(std::size_t camera, TimeNs t_ns, const cv::Mat& depth16) {
  FUSION_CHECK(camera < cameras_.size(), "unknown camera index");
  Camera& c = *cameras_[camera];
  FUSION_CHECK(depth16.type() == CV_16UC1 && depth16.cols == c.model.width && depth16.rows == c.model.height,
               "depth frame of the wrong type or size for " + c.name);
  if (!c.frames.empty() && t_ns <= c.frames.back().t_ns) return;  // out of order: keep the newest
  c.frames.push_back({t_ns, depth16});
  while (c.frames.size() > kFramesKept) c.frames.pop_front();
}

void LivePipeline::SetGoal(const Pose2& goal_map) {
  navigator_ = std::make_unique<plan::Navigator>(options_.navigator, goal_map);
}

void LivePipeline::SetStaticMap(io::OccupancyGrid map_pose_frame) {
  if (map_pose_frame.width <= 0 || map_pose_frame.height <= 0)
    throw InputError("static map is empty (" + std::to_string(map_pose_frame.width) + " x " +
                     std::to_string(map_pose_frame.height) + " cells)");
  if (map_pose_frame.data.size() != static_cast<std::size_t>(map_pose_frame.width) * map_pose_frame.height)
    throw InputError("static map holds " + std::to_string(map_pose_frame.data.size()) + " cells for " +
                     std::to_string(map_pose_frame.width) + " x " + std::to_string(map_pose_frame.height));
  if (!(map_pose_frame.resolution_m > 0.0)) throw InputError("static map resolution must be > 0 m");
  static_map_ = std::move(map_pose_frame);
  costmap_.reset();  // rebuilt on the map's extent at the next scan, with the current frames in it
  for (auto& c : cameras_) c->in_costmap_t_ns.reset();
}

LiveTick LivePipeline::OnScan(const io::ScanRecord& scan, const Isometry3& T_base_laser, const Pose2& pose_map_base,
                              const plan::Velocity& velocity, bool plan_now) {
  LiveTick tick;
  const int n = static_cast<int>(scan.ranges_m.size());
  FUSION_CHECK(n > 0 && scan.angle_increment_rad > 0.0, "a scan needs beams and a positive increment");
  project::ScanGrid grid;
  grid.angle_min_rad = scan.angle_min_rad;
  grid.angle_increment_rad = scan.angle_increment_rad;
  grid.count = n;
  accumulator_.Reset(grid, options_.projection.min_support_px);

  const Isometry3 T_map_base = pose_map_base.to3d();
  costmap::CostmapUpdateInput input;
  input.pose_map_base = pose_map_base;
  const TimeNs max_age_ns = SecondsToNs(options_.max_age_s);
  double camera_range_max = 0.0;
  for (auto& cp : cameras_) {
    Camera& c = *cp;
    FUSION_CHECK(c.rays.T_base_laser().isApprox(T_base_laser, 1e-9), "cameras were set up for another laser pose");
    // The latest frame not newer than the scan and not older than max_age.
    const Camera::Frame* frame = nullptr;
    for (auto it = c.frames.rbegin(); it != c.frames.rend(); ++it)
      if (it->t_ns <= scan.t_ns) {
        if (scan.t_ns - it->t_ns <= max_age_ns) frame = &*it;
        break;
      }
    if (!frame) continue;
    DepthImageView view;
    view.data = frame->depth.ptr<std::uint16_t>();
    view.width = frame->depth.cols;
    view.height = frame->depth.rows;
    view.stride = static_cast<int>(frame->depth.step1());
    view.depth_scale = c.depth_scale;
    if (c.projected_t_ns != frame->t_ns || c.frame_acc.grid() != grid ||
        c.frame_acc.support() != options_.projection.min_support_px) {
      c.frame_acc.Reset(grid, options_.projection.min_support_px);
      c.band_laser.clear();
      project::ProjectionPoints points;
      points.cloud_laser = &c.band_laser;
      project::AccumulateDepthFrame(c.rays, view, options_.projection, &c.frame_acc, &scratch_, points);
      c.projected_t_ns = frame->t_ns;
    }
    accumulator_.Merge(c.frame_acc);
    ++tick.cameras_used;
    camera_range_max = std::max(camera_range_max, c.max_planar_range_m);
    if (c.in_costmap_t_ns == frame->t_ns) continue;  // this frame's evidence is in the costmap already
    c.in_costmap_t_ns = frame->t_ns;

    // The costmap's camera evidence in the pose frame: the filtered band marks; every stride-th
    // measured pixel, also beyond range_max (too far to mark, but its ray is free up to the
    // camera layer's range all the same), is free-space evidence only.
    const Eigen::Isometry3f T_map_laser = (T_map_base * c.rays.T_base_laser()).cast<float>();
    c.band_map.resize(c.band_laser.size());
    for (std::size_t i = 0; i < c.band_laser.size(); ++i) c.band_map[i] = T_map_laser * c.band_laser[i];
    c.evidence_map.clear();
    project::SampleDepthPoints(c.rays, view, options_.cloud_stride_px, options_.projection.range_min_m,
                               std::numeric_limits<double>::infinity(), T_map_laser, &c.evidence_map);
    costmap::CameraObservation obs;
    obs.T_map_cam = T_map_base * c.T_base_cam;
    obs.hfov_rad = c.footprint_fov_rad;
    obs.points_map = &c.band_map;
    obs.free_space_points_map = &c.evidence_map;
    input.cameras.push_back(obs);
  }

  // camera_scan and fused_scan on the laser's own grid and clock.
  tick.camera_scan.t_ns = scan.t_ns;
  tick.camera_scan.angle_min_rad = scan.angle_min_rad;
  tick.camera_scan.angle_increment_rad = scan.angle_increment_rad;
  tick.camera_scan.range_min_m = 0.0;
  tick.camera_scan.range_max_m = camera_range_max;
  accumulator_.Ranges(&tick.camera_scan.ranges_m);
  tick.fused_scan = tick.camera_scan;
  tick.fused_scan.range_min_m = 0.0;  // camera ranges may lie below the laser's range_min
  tick.fused_scan.range_max_m = std::max(scan.range_max_m, camera_range_max);
  tick.fused_scan.ranges_m =
      project::FuseRanges(scan.ranges_m, scan.range_min_m, scan.range_max_m, tick.camera_scan.ranges_m);

  if (!costmap_) {
    costmap::LayeredCostmapOptions costmap_options = options_.costmap;
    costmap_options.rolling = !static_map_;  // map-sized with a map, so any goal on it has a path
    costmap_ = std::make_unique<costmap::LayeredCostmap>(costmap_options, static_map_, pose_map_base);
  }
  input.scans.push_back({T_map_base * T_base_laser, &scan});
  tick.costmap = costmap_->Update(input);

  if (plan_now && navigator_) {
    const costmap::DistanceField field = costmap::ComputeDistanceField(costmap_->fused(), options_.distance);
    plan::PlannerInput in;
    in.t_ns = scan.t_ns;
    in.pose_map = pose_map_base;
    in.velocity = velocity;
    in.grid.width = field.geometry().width;
    in.grid.height = field.geometry().height;
    in.grid.resolution_m = field.geometry().resolution_m;
    in.grid.origin_m = field.geometry().origin_m;
    in.grid.distance_m = field.grid().cells.data();
    tick.plan = navigator_->Plan(in);
    tick.planned = true;
  }
  return tick;
}

io::OccupancyGrid LivePipeline::FusedGrid() const {
  io::OccupancyGrid g;
  if (!costmap_) return g;
  const costmap::Grid<costmap::CellState>& fused = costmap_->fused();
  g.width = fused.geometry.width;
  g.height = fused.geometry.height;
  g.resolution_m = fused.geometry.resolution_m;
  g.origin = {fused.geometry.origin_m.x(), fused.geometry.origin_m.y(), 0.0};
  g.data.resize(fused.cells.size());
  for (std::size_t i = 0; i < fused.cells.size(); ++i) {
    switch (fused.cells[i]) {
      case costmap::CellState::kFree: g.data[i] = 0; break;
      case costmap::CellState::kOccupied: g.data[i] = 100; break;
      case costmap::CellState::kUnknown: g.data[i] = -1; break;
    }
  }
  return g;
}

void StaleOptions::Validate() const {
  if (!(scan_timeout_s > 0.0)) throw InputError("scan_timeout must be > 0 s");
  if (!(depth_timeout_s > 0.0)) throw InputError("depth_timeout must be > 0 s");
}

SensorWatchdog::SensorWatchdog(const StaleOptions& options, std::vector<std::string> depth_cameras, TimeNs start_ns)
    : options_(options),
      depth_names_(std::move(depth_cameras)),
      last_scan_ns_(start_ns),
      last_depth_ns_(depth_names_.size(), start_ns) {
  options_.Validate();
}

void SensorWatchdog::SeenScan(TimeNs now_ns) { last_scan_ns_ = std::max(last_scan_ns_, now_ns); }

void SensorWatchdog::SeenDepth(std::size_t camera, TimeNs now_ns) {
  FUSION_CHECK(camera < last_depth_ns_.size(), "unknown camera index");
  last_depth_ns_[camera] = std::max(last_depth_ns_[camera], now_ns);
}

SensorWatchdog::Status SensorWatchdog::Check(TimeNs now_ns) {
  Status s;
  const double scan_age = NsToSeconds(now_ns - last_scan_ns_);
  if (scan_age > options_.scan_timeout_s) {
    s.stale = true;
    s.reason = "no scan for " + Seconds(scan_age) + " s (scan_timeout " + Seconds(options_.scan_timeout_s) + " s)";
  }
  for (std::size_t i = 0; i < depth_names_.size() && !s.stale; ++i) {
    const double age = NsToSeconds(now_ns - last_depth_ns_[i]);
    if (age > options_.depth_timeout_s) {
      s.stale = true;
      s.reason = "no depth from " + depth_names_[i] + " for " + Seconds(age) + " s (depth_timeout " +
                 Seconds(options_.depth_timeout_s) + " s)";
    }
  }
  s.changed = s.stale != stale_;
  stale_ = s.stale;
  return s;
}

}  // namespace fusion::ros
