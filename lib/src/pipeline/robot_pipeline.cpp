#include "fusion/pipeline/robot_pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <deque>
#include <limits>
#include <memory>
#include <mutex>
#include <sstream>

#include "fusion/core/error.hpp"
#include "fusion/plan/costmap_map.hpp"
#include "fusion/project/fusion.hpp"
#include "fusion/track/records.hpp"

namespace fusion::pipeline {

namespace {
// Frames kept per camera: a 30 Hz camera and a 40 Hz laser need two; three absorb jitter.
constexpr std::size_t kFramesKept = 3;
// Beam spacing of a camera's own grid (frames with no scan to project onto): 0.25 deg.
constexpr double kOwnGridIncrementRad = 0.25 * kPi / 180.0;

std::string Seconds(double s) {
  std::ostringstream o;
  o.precision(3);
  o << s;
  return o.str();
}
}  // namespace

struct RobotPipeline::Camera {
  // Set by AddCamera, then constant.
  std::string name;
  CameraModel model;
  double depth_scale = 0.001;
  Isometry3 T_base_cam = Isometry3::Identity();
  project::CameraRays rays;
  double footprint_fov_rad = 0.0;  // planar field of view, for the camera layer's clearing
  double max_planar_range_m = 0.0;
  project::ScanGrid fov_grid;  // its own beams, for frames that come before any scan

  // A frame with its projection onto a beam grid (a 30 Hz camera serves about 1.3 of the 40 Hz
  // scans: projected once, merged into each scan's accumulator) and whether its depth points are
  // in the costmap (each frame goes in once). The projection is immutable once made, so a scan
  // holds it by pointer while AddDepth goes on.
  struct Frame {
    TimeNs t_ns = 0;
    cv::Mat depth;
    std::shared_ptr<const project::ScanAccumulator> projection;  // null: not projected yet
    std::shared_ptr<const Points3f> band_laser;  // its band points, laser frame (frames without a pose)
    project::ProjectionStats stats;              // of `projection`
    bool in_costmap = false;
  };
  std::mutex state_mutex;    // frames
  std::deque<Frame> frames;  // oldest first
  std::mutex arrival_mutex;  // serialises AddDepth of this camera (its working memory below)
  project::ProjectionScratch scratch;
  // Band clouds of earlier frames, for reuse once no frame or scan holds them (a full-resolution
  // frame has ~10^5 band points: a fresh vector each frame costs its growth and page faults).
  std::vector<std::shared_ptr<Points3f>> band_pool;
  Points3f band_map, evidence_map;            // AddDepth's costmap evidence
  Points3f scan_band_map, scan_evidence_map;  // OnScan's, for frames inserted at a scan
};

namespace {

DepthImageView ViewOf(const cv::Mat& depth16, double depth_scale) {
  DepthImageView view;
  view.data = depth16.ptr<std::uint16_t>();
  view.width = depth16.cols;
  view.height = depth16.rows;
  view.stride = static_cast<int>(depth16.step1());
  view.depth_scale = depth_scale;
  return view;
}

// An empty band cloud from `pool` that nothing else holds (the caller serialises the camera's
// arrivals, so none can be handed out twice), or a new one kept in the pool for later frames.
std::shared_ptr<Points3f> BandBuffer(std::vector<std::shared_ptr<Points3f>>* pool) {
  for (const std::shared_ptr<Points3f>& b : *pool)
    if (b.use_count() == 1) {
      b->clear();
      return b;
    }
  auto b = std::make_shared<Points3f>();
  if (pool->size() < kFramesKept + 2) pool->push_back(b);
  return b;
}

// One frame projected onto `grid`: its accumulator, and its band points in the laser frame into
// `band_laser` and mapped by T_map_laser into `band_map` (each appended to, when not null).
std::shared_ptr<const project::ScanAccumulator> ProjectFrame(
    const project::CameraRays& rays, const DepthImageView& view, const project::ProjectionOptions& o,
    const project::ScanGrid& grid, project::ProjectionScratch* scratch, Points3f* band_laser,
    const Eigen::Isometry3f& T_map_laser, Points3f* band_map, project::ProjectionStats* stats) {
  auto acc = std::make_shared<project::ScanAccumulator>(grid, o.min_support_px);
  project::ProjectionPoints points;
  points.cloud_laser = band_laser;
  points.cloud_out = band_map;
  points.T_out_laser = T_map_laser;
  *stats = project::AccumulateDepthFrame(rays, view, o, acc.get(), scratch, points);
  return acc;
}

}  // namespace

void PipelineOptions::Validate() const {
  projection.Validate();
  if (!(max_age_s >= 0.0)) throw InputError("max_age_s must be >= 0 s");
  if (cloud_stride_px < 1 || cloud_stride_px > 64)
    throw InputError("cloud_stride_px must lie in 1..64 pixels");
  if (!(local_window_m >= 0.0) || !std::isfinite(local_window_m))
    throw InputError("local_window_m must be a finite number of metres >= 0 (0: the whole costmap)");
  costmap.Validate();
  distance.Validate();
  navigator.Validate();
  tracking.Validate();
  if (!(moving_clear_margin_m >= 0.0) || !std::isfinite(moving_clear_margin_m))
    throw InputError("moving_clear_margin_m must be a finite number of metres >= 0");
}

RobotPipeline::RobotPipeline(const PipelineOptions& options) : options_(options) {
  options_.costmap.rolling = true;
  // One height band for the projection and the costmap's camera layer.
  options_.costmap.camera.min_obstacle_height_m = options_.projection.min_height_m;
  options_.costmap.camera.max_obstacle_height_m = options_.projection.max_height_m;
  options_.Validate();
  // Marks from every band pixel, a cell by as many as a stride-th pixel's share of them.
  options_.costmap.camera.min_mark_points =
      std::min(255, options_.cloud_stride_px * options_.cloud_stride_px);
  if (options_.track_people && !options_.scans_only) tracker_.emplace(options_.tracking);
}

RobotPipeline::~RobotPipeline() = default;

std::size_t RobotPipeline::AddCamera(const std::string& name, const CameraModel& camera, double depth_scale,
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
  c->fov_grid = project::CombinedFovGrid({&c->rays}, kOwnGridIncrementRad);
  const std::lock_guard<std::mutex> lock(cameras_mutex_);
  cameras_.push_back(std::move(c));
  return cameras_.size() - 1;
}

std::size_t RobotPipeline::cameras() const {
  const std::lock_guard<std::mutex> lock(cameras_mutex_);
  return cameras_.size();
}

std::optional<std::size_t> RobotPipeline::CameraIndex(const std::string& name) const {
  const std::lock_guard<std::mutex> lock(cameras_mutex_);
  for (std::size_t i = 0; i < cameras_.size(); ++i)
    if (cameras_[i]->name == name) return i;
  return std::nullopt;
}

RobotPipeline::Camera* RobotPipeline::CameraAt(std::size_t camera) const {
  const std::lock_guard<std::mutex> lock(cameras_mutex_);
  FUSION_CHECK(camera < cameras_.size(), "unknown camera index");
  return cameras_[camera].get();
}

std::optional<project::ScanGrid> RobotPipeline::Grid() const {
  const std::lock_guard<std::mutex> lock(grid_mutex_);
  return grid_;
}

bool RobotPipeline::has_costmap() const {
  const std::lock_guard<std::mutex> lock(costmap_mutex_);
  return costmap_ != nullptr;
}

namespace {

// The cells of `grid` within half_m (per axis) of `center`, clipped to the grid; nothing (use the
// grid itself) when half_m is 0 or the square covers the grid or misses it.
std::optional<costmap::Grid<costmap::CellState>> CropAround(const costmap::Grid<costmap::CellState>& grid,
                                                            const Vec2& center, double half_m) {
  const costmap::GridGeometry& g = grid.geometry;
  const Eigen::Vector2i lo = g.CellOf(center - Vec2::Constant(half_m)),
                        hi = g.CellOf(center + Vec2::Constant(half_m));
  const int c0 = std::max(0, lo.x()), c1 = std::min(g.width - 1, hi.x());
  const int r0 = std::max(0, lo.y()), r1 = std::min(g.height - 1, hi.y());
  if (half_m <= 0.0 || (c0 == 0 && r0 == 0 && c1 == g.width - 1 && r1 == g.height - 1) || c0 > c1 || r0 > r1)
    return std::nullopt;
  costmap::GridGeometry w = g;
  w.width = c1 - c0 + 1;
  w.height = r1 - r0 + 1;
  w.origin_m = g.origin_m + Vec2(c0, r0) * g.resolution_m;
  costmap::Grid<costmap::CellState> out(w, costmap::CellState::kUnknown);
  for (int r = 0; r < w.height; ++r)
    std::copy_n(grid.cells.begin() + static_cast<std::ptrdiff_t>(g.Index(c0, r0 + r)), w.width,
                out.cells.begin() + static_cast<std::ptrdiff_t>(w.Index(0, r)));
  return out;
}

Eigen::Isometry3f MapFromLaser(const project::CameraRays& rays, const Isometry3& T_map_base) {
  return (T_map_base * rays.T_base_laser()).cast<float>();
}

// The camera layer's evidence of one frame in the pose frame: the filtered band marks (band_map,
// already there); every stride-th measured pixel, also beyond range_max (too far to mark, but its
// ray is free up to the camera layer's range all the same), is free-space evidence only.
costmap::CameraObservation CameraEvidence(const project::CameraRays& rays, const DepthImageView& view,
                                          const Points3f* band_map, const Isometry3& T_map_base,
                                          const Isometry3& T_base_cam, double hfov_rad, int stride_px,
                                          double range_min_m, Points3f* evidence_map) {
  const Eigen::Isometry3f T_map_laser = MapFromLaser(rays, T_map_base);
  evidence_map->clear();
  project::SampleDepthPoints(rays, view, stride_px, range_min_m, std::numeric_limits<double>::infinity(),
                             T_map_laser, evidence_map);
  costmap::CameraObservation obs;
  obs.T_map_cam = T_map_base * T_base_cam;
  obs.hfov_rad = hfov_rad;
  obs.points_map = band_map;
  obs.free_space_points_map = evidence_map;
  return obs;
}

}  // namespace

struct RobotPipeline::PreparedDepth::State {
  Camera* camera = nullptr;
  std::unique_lock<std::mutex> arrival;  // the camera's arrival_mutex, held until committed
  DepthArrival result;
  Camera::Frame frame;
  std::optional<costmap::CostmapUpdateInput> input;  // the frame's evidence, if it goes in now
};

RobotPipeline::PreparedDepth::PreparedDepth(std::unique_ptr<State> state) : state_(std::move(state)) {}
RobotPipeline::PreparedDepth::PreparedDepth(PreparedDepth&&) noexcept = default;
RobotPipeline::PreparedDepth& RobotPipeline::PreparedDepth::operator=(PreparedDepth&&) noexcept = default;
RobotPipeline::PreparedDepth::~PreparedDepth() = default;

DepthArrival RobotPipeline::AddDepth(std::size_t camera, TimeNs t_ns, const cv::Mat& depth16,
                                     const std::optional<Pose2>& pose_map_base) {
  return CommitDepth(PrepareDepth(camera, t_ns, depth16, pose_map_base));
}

RobotPipeline::PreparedDepth RobotPipeline::PrepareDepth(std::size_t camera, TimeNs t_ns,
                                                         const cv::Mat& depth16,
                                                         const std::optional<Pose2>& pose_given) {
  // scans_only: no costmap, so a frame is kept as one without a pose (its points in the laser frame).
  const std::optional<Pose2> pose_map_base = options_.scans_only ? std::nullopt : pose_given;
  Camera& c = *CameraAt(camera);
  FUSION_CHECK(depth16.type() == CV_16UC1 && depth16.cols == c.model.width && depth16.rows == c.model.height,
               "depth frame of the wrong type or size for " + c.name);
  auto st = std::make_unique<PreparedDepth::State>();
  st->camera = &c;
  // The beams alone (scans_only without band points) use no memory of the camera's: several
  // frames of one camera may be prepared side by side (on a scratch of the thread's own).
  const bool beams_only = options_.scans_only && !options_.keep_band_points;
  if (!beams_only) st->arrival = std::unique_lock<std::mutex>(c.arrival_mutex);
  {
    const std::lock_guard<std::mutex> lock(c.state_mutex);
    if (!c.frames.empty() && t_ns <= c.frames.back().t_ns)
      return PreparedDepth(std::move(st));  // out of order: keep the newest
  }
  st->result.kept = true;
  Camera::Frame& frame = st->frame;
  frame.t_ns = t_ns;
  frame.depth = depth16;
  const DepthImageView view = ViewOf(frame.depth, c.depth_scale);
  std::optional<project::ScanGrid> grid = Grid();
  if (!grid && pose_map_base) grid = c.fov_grid;  // no scan yet: the camera's own beams
  if (grid && beams_only) {
    // Its beams only: no costmap to give its points to.
    thread_local project::ProjectionScratch scratch;
    frame.projection = ProjectFrame(c.rays, view, options_.projection, *grid, &scratch, nullptr,
                                    Eigen::Isometry3f::Identity(), nullptr, &frame.stats);
  } else if (grid && !pose_map_base) {
    // Kept in the laser frame, for the scan that will give it a pose.
    std::shared_ptr<Points3f> band = BandBuffer(&c.band_pool);
    frame.projection = ProjectFrame(c.rays, view, options_.projection, *grid, &c.scratch, band.get(),
                                    Eigen::Isometry3f::Identity(), nullptr, &frame.stats);
    st->result.band_points = band->size();
    frame.band_laser = std::move(band);
  } else if (grid) {
    // Its band points straight into the map frame (the laser frame's copy is not kept: a scan
    // that needs them again, after SetStaticMap, projects the frame anew). The evidence is made
    // outside the costmap's lock; only the insertion holds it.
    const Isometry3 T_map_base = pose_map_base->to3d();
    c.band_map.clear();
    frame.projection = ProjectFrame(c.rays, view, options_.projection, *grid, &c.scratch, nullptr,
                                    MapFromLaser(c.rays, T_map_base), &c.band_map, &frame.stats);
    st->result.band_points = c.band_map.size();
    st->input.emplace();
    st->input->pose_map_base = *pose_map_base;
    st->input->cameras.push_back(CameraEvidence(c.rays, view, &c.band_map, T_map_base, c.T_base_cam,
                                                c.footprint_fov_rad, options_.cloud_stride_px,
                                                options_.projection.range_min_m, &c.evidence_map));
  }
  return PreparedDepth(std::move(st));
}

DepthArrival RobotPipeline::CommitDepth(PreparedDepth prepared) {
  std::vector<PreparedDepth> one;
  one.push_back(std::move(prepared));
  return CommitDepth(std::move(one)).front();
}

std::vector<DepthArrival> RobotPipeline::CommitDepth(std::vector<PreparedDepth> prepared) {
  for (const PreparedDepth& p : prepared)
    FUSION_CHECK(p.state_ != nullptr, "CommitDepth: a PreparedDepth moved from");
  // The costmap: runs of frames with evidence at one pose in one update each. An update applies
  // its cameras one after the other, each as its own observation; the window moves once for the
  // pose and the fused layer is a function of the layers, so that is what updates one by one do.
  {
    const std::lock_guard<std::mutex> lock(costmap_mutex_);
    std::size_t i = 0;
    while (i < prepared.size()) {
      PreparedDepth::State& first = *prepared[i].state_;
      if (!first.result.kept || !first.input) {
        ++i;
        continue;
      }
      costmap::CostmapUpdateInput input = std::move(*first.input);
      std::vector<PreparedDepth::State*> in_update{&first};
      for (++i; i < prepared.size(); ++i) {
        PreparedDepth::State& next = *prepared[i].state_;
        if (!next.result.kept) continue;
        if (!next.input || !(next.input->pose_map_base.x == input.pose_map_base.x &&
                             next.input->pose_map_base.y == input.pose_map_base.y &&
                             next.input->pose_map_base.theta == input.pose_map_base.theta))
          break;
        for (costmap::CameraObservation& obs : next.input->cameras) input.cameras.push_back(std::move(obs));
        in_update.push_back(&next);
      }
      EnsureCostmapLocked(input.pose_map_base);
      costmap_->Update(input);
      for (PreparedDepth::State* st : in_update) {
        st->frame.in_costmap = true;
        st->result.in_costmap = true;
      }
    }
  }
  // Published only now, whole: a scan sees a frame with its projection (or none) and knows
  // whether it is in the costmap.
  std::vector<DepthArrival> results;
  for (PreparedDepth& p : prepared) {
    PreparedDepth::State& st = *p.state_;
    results.push_back(st.result);
    if (!st.result.kept) continue;
    Camera& c = *st.camera;
    const std::lock_guard<std::mutex> lock(c.state_mutex);
    c.frames.push_back(std::move(st.frame));
    while (c.frames.size() > kFramesKept) c.frames.pop_front();
  }
  return results;
}

void RobotPipeline::EnsureCostmapLocked(const Pose2& pose_map_base) {
  if (costmap_) return;
  costmap::LayeredCostmapOptions costmap_options = options_.costmap;
  costmap_options.rolling = !static_map_;  // map-sized with a map, so any goal on it has a path
  costmap_ = std::make_unique<costmap::LayeredCostmap>(costmap_options, static_map_, pose_map_base);
}

void RobotPipeline::StartCostmap(const Pose2& pose_map_base) {
  const std::lock_guard<std::mutex> lock(costmap_mutex_);
  EnsureCostmapLocked(pose_map_base);
}

costmap::CostmapUpdateSummary RobotPipeline::AddScan(const io::ScanRecord& scan,
                                                     const Isometry3& T_base_laser,
                                                     const Pose2& pose_map_base) {
  if (options_.scans_only) return {};  // no costmap
  costmap::CostmapUpdateInput input;
  input.pose_map_base = pose_map_base;
  input.scans.push_back({pose_map_base.to3d() * T_base_laser, &scan});
  const std::lock_guard<std::mutex> lock(costmap_mutex_);
  EnsureCostmapLocked(pose_map_base);
  return costmap_->Update(input);
}

void RobotPipeline::SetGoal(const Pose2& goal_map) {
  navigator_ = std::make_unique<plan::Navigator>(options_.navigator, goal_map);
}

void RobotPipeline::SetStaticMap(io::OccupancyGrid map_pose_frame) {
  if (map_pose_frame.width <= 0 || map_pose_frame.height <= 0)
    throw InputError("static map is empty (" + std::to_string(map_pose_frame.width) + " x " +
                     std::to_string(map_pose_frame.height) + " cells)");
  if (map_pose_frame.data.size() != static_cast<std::size_t>(map_pose_frame.width) * map_pose_frame.height)
    throw InputError("static map holds " + std::to_string(map_pose_frame.data.size()) + " cells for " +
                     std::to_string(map_pose_frame.width) + " x " + std::to_string(map_pose_frame.height));
  if (!(map_pose_frame.resolution_m > 0.0)) throw InputError("static map resolution must be > 0 m");
  const std::lock_guard<std::mutex> lock(costmap_mutex_);
  static_query_ = track::StaticMapQuery(map_pose_frame);  // read by OnScan, on the same thread
  static_map_ = std::move(map_pose_frame);
  costmap_.reset();  // rebuilt on the map's extent at the next scan, with the current frames in it
  const std::lock_guard<std::mutex> cameras(cameras_mutex_);
  for (auto& cp : cameras_) {
    const std::lock_guard<std::mutex> state(cp->state_mutex);
    for (Camera::Frame& f : cp->frames) f.in_costmap = false;
  }
}

ScanTick RobotPipeline::OnScan(const io::ScanRecord& scan, const Isometry3& T_base_laser,
                               const Pose2& pose_map_base, const plan::Velocity& velocity, bool plan_now) {
  ScanTick tick;
  const int n = static_cast<int>(scan.ranges_m.size());
  FUSION_CHECK(n > 0 && scan.angle_increment_rad > 0.0, "a scan needs beams and a positive increment");
  project::ScanGrid grid;
  grid.angle_min_rad = scan.angle_min_rad;
  grid.angle_increment_rad = scan.angle_increment_rad;
  grid.count = n;
  {
    const std::lock_guard<std::mutex> lock(grid_mutex_);
    grid_ = grid;
  }
  accumulator_.Reset(grid, options_.projection.min_support_px);

  const Isometry3 T_map_base = pose_map_base.to3d();
  costmap::CostmapUpdateInput input;
  input.pose_map_base = pose_map_base;
  const TimeNs max_age_ns = SecondsToNs(options_.max_age_s);
  double camera_range_max = 0.0;
  std::vector<std::pair<Camera*, TimeNs>> inserted;  // frames that go into the costmap with this scan
  std::vector<Camera*> cameras;
  {
    const std::lock_guard<std::mutex> lock(cameras_mutex_);
    for (auto& cp : cameras_) cameras.push_back(cp.get());
  }
  for (std::size_t cp_index = 0; cp_index < cameras.size(); ++cp_index) {
    Camera* cp = cameras[cp_index];
    Camera& c = *cp;
    FUSION_CHECK(c.rays.T_base_laser().isApprox(T_base_laser, 1e-9),
                 "cameras were set up for another laser pose");
    // The latest frame not newer than the scan and not older than max_age: copied out (its
    // image and projection are shared, immutable), so AddDepth is not held up.
    std::optional<Camera::Frame> frame;
    {
      const std::lock_guard<std::mutex> lock(c.state_mutex);
      for (auto it = c.frames.rbegin(); it != c.frames.rend(); ++it)
        if (it->t_ns <= scan.t_ns) {
          if (scan.t_ns - it->t_ns <= max_age_ns) frame = *it;
          break;
        }
    }
    if (!frame) continue;
    const DepthImageView view = ViewOf(frame->depth, c.depth_scale);
    const bool projected = frame->projection && frame->projection->grid() == grid &&
                           frame->projection->support() == options_.projection.min_support_px;
    // This frame's evidence is not in the costmap yet (scans_only: there is none).
    const bool insert = !frame->in_costmap && !options_.scans_only;
    const Eigen::Isometry3f T_map_laser = MapFromLaser(c.rays, T_map_base);
    if (insert) c.scan_band_map.clear();
    if (!projected || (insert && !frame->band_laser)) {
      // Not projected yet (before the first scan) or onto another grid, or its band points were
      // not kept: project it now, once, with its band points in the map frame if it goes in
      // (scans_only: in the laser frame, kept with it).
      std::shared_ptr<Points3f> band_laser =
          options_.scans_only && options_.keep_band_points ? std::make_shared<Points3f>() : nullptr;
      frame->projection = ProjectFrame(c.rays, view, options_.projection, grid, &scratch_, band_laser.get(),
                                       T_map_laser, insert ? &c.scan_band_map : nullptr, &frame->stats);
      frame->band_laser = band_laser;
      const std::lock_guard<std::mutex> lock(c.state_mutex);
      for (Camera::Frame& f : c.frames)
        if (f.t_ns == frame->t_ns) {
          f.projection = frame->projection;
          f.stats = frame->stats;
          f.band_laser = band_laser;  // of this grid (null: of the old grid, if any, is dropped)
        }
    } else if (insert) {
      c.scan_band_map.resize(frame->band_laser->size());
      for (std::size_t i = 0; i < frame->band_laser->size(); ++i)
        c.scan_band_map[i] = T_map_laser * (*frame->band_laser)[i];
    }
    accumulator_.Merge(*frame->projection);
    ++tick.cameras_used;
    tick.frames.push_back(
        {cp_index, frame->t_ns, frame->stats, options_.scans_only ? frame->band_laser : nullptr});
    camera_range_max = std::max(camera_range_max, c.max_planar_range_m);
    if (!insert) continue;
    input.cameras.push_back(CameraEvidence(c.rays, view, &c.scan_band_map, T_map_base, c.T_base_cam,
                                           c.footprint_fov_rad, options_.cloud_stride_px,
                                           options_.projection.range_min_m, &c.scan_evidence_map));
    inserted.emplace_back(&c, frame->t_ns);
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

  if (options_.scans_only) return tick;  // no costmap, no tracks, no plan
  input.scans.push_back({T_map_base * T_base_laser, &scan});
  if (tracker_) {
    // The laser's returns and the cameras' beams on the floor plane of the pose frame; known
    // static structure (the static map's occupied cells) is not a person.
    const Isometry3 T_map_laser = T_map_base * T_base_laser;  // a level laser: its planar pose
    const Pose2 T_pose_laser{T_map_laser.translation().x(), T_map_laser.translation().y(),
                             std::atan2(T_map_laser.linear()(1, 0), T_map_laser.linear()(0, 0))};
    track::TrackerInput tin;
    tin.t_ns = scan.t_ns;
    tin.robot_pose = pose_map_base;
    tin.laser_points_m = track::ScanPoints(scan, T_pose_laser);
    tin.camera_points_m = track::ScanPoints(tick.camera_scan, T_pose_laser);
    tin.is_static = static_query_;
    // The laser's field of view (the cameras look inside it): a person behind the robot, or at the
    // edge of its view, is not missed, only unseen, and coasts (TrackerOptions::max_coast_unseen_s).
    // Within 15 degrees of the field's edge a person shows too few returns to be detected.
    constexpr double kEdgeRad = 15.0 * kPi / 180.0;
    const double a_min = scan.angle_min_rad + kEdgeRad, r_max = scan.range_max_m;
    const double a_max =
        (scan.ranges_m.empty() ? scan.angle_min_rad : scan.Angle(scan.ranges_m.size() - 1)) - kEdgeRad;
    tin.in_view = [T_pose_laser, a_min, a_max, r_max](const Vec2& p) {
      const Vec2 d = p - Vec2(T_pose_laser.x, T_pose_laser.y);
      const double a = WrapAngle(std::atan2(d.y(), d.x()) - T_pose_laser.theta);
      return a >= a_min && a <= a_max && d.norm() <= r_max;
    };
    track::TrackerResult tracked = tracker_->Update(tin);
    moving_ = tracked.Confirmed(/*moving_only=*/true);
    planned_ = tracked.ConfirmedMaybeMoving();
    tick.tracks = std::move(tracked.tracks);
  }
  std::vector<costmap::LayeredCostmap::Disc> clear = TrailDiscs(tick.tracks);
  {
    const std::lock_guard<std::mutex> lock(costmap_mutex_);
    EnsureCostmapLocked(pose_map_base);
    tick.costmap = costmap_->Update(input);
    if (!moving_.empty()) {
      const std::vector<costmap::LayeredCostmap::Disc> now = MovingDiscs(scan.t_ns);
      clear.insert(clear.end(), now.begin(), now.end());
    }
    if (!clear.empty()) costmap_->ClearSensorEvidence(clear);
    // Marked while the costmap is locked, so a SetStaticMap cannot fall in between.
    for (const auto& [c, t_ns] : inserted) {
      const std::lock_guard<std::mutex> state(c->state_mutex);
      for (Camera::Frame& f : c->frames)
        if (f.t_ns == t_ns) f.in_costmap = true;
    }
  }
  if (plan_now) {
    if (std::optional<plan::PlannerOutput> out = Plan(scan.t_ns, pose_map_base, velocity)) {
      tick.plan = std::move(*out);
      tick.planned = true;
    }
  }
  return tick;
}

std::vector<costmap::LayeredCostmap::Disc> RobotPipeline::TrailDiscs(
    const std::vector<track::Track>& tracks) {
  // A person is marked in the sensor layers from the first scan that sees them, but becomes a
  // moving track only a second or so later: the trail left meanwhile (in a person's own shadow
  // when they walk at the robot, where no ray clears it) is cleared once the track is moving.
  constexpr size_t kMaxTrail = 64;  // positions kept per track (6.4 s at 10 Hz)
  std::vector<costmap::LayeredCostmap::Disc> discs;
  std::unordered_map<std::int64_t, std::vector<Vec2>> next;
  for (const track::Track& tr : tracks) {
    std::vector<Vec2> trail;
    if (auto it = trails_.find(tr.id); it != trails_.end()) trail = std::move(it->second);
    // Only where it was seen: a coasting track's predicted positions (a person unseen behind the
    // robot is kept for seconds) must never erase what the sensors hold there.
    if (tr.misses == 0) {
      if (trail.size() >= kMaxTrail) trail.erase(trail.begin());
      trail.push_back(tr.position_m);
    }
    if (tr.confirmed() && tr.moving && tr.misses == 0) {
      for (const Vec2& p : trail) discs.push_back({p, tr.radius_m + options_.moving_clear_margin_m});
      trail.erase(trail.begin(), trail.end() - 1);
    }
    next.emplace(tr.id, std::move(trail));
  }
  trails_ = std::move(next);
  return discs;
}

std::vector<costmap::LayeredCostmap::Disc> RobotPipeline::MovingDiscs(TimeNs t_ns) const {
  std::vector<costmap::LayeredCostmap::Disc> discs;
  for (const track::Track& tr : moving_) {
    if (tr.misses > 0) continue;  // coasting: predicted, not seen (see TrailDiscs)
    const track::TrackPrediction at = tracker_->PredictAt(tr, std::max(t_ns, tr.t_ns));
    discs.push_back({at.position_m, tr.radius_m + options_.moving_clear_margin_m});
  }
  return discs;
}

std::optional<plan::PlannerOutput> RobotPipeline::Plan(TimeNs t_ns, const Pose2& pose_map_base,
                                                       const plan::Velocity& velocity) {
  if (!navigator_) return std::nullopt;
  std::optional<plan::CostmapPlanningMap> local;  // the DWA's map: a window around the robot
  bool local_is_whole = true;
  {
    const std::lock_guard<std::mutex> lock(costmap_mutex_);
    if (!costmap_) return std::nullopt;
    // Depth frames since the scan may have marked a tracked person again.
    if (!moving_.empty()) costmap_->ClearSensorEvidence(MovingDiscs(t_ns));
    const std::optional<costmap::Grid<costmap::CellState>> window =
        CropAround(costmap_->fused(), pose_map_base.translation(), 0.5 * options_.local_window_m);
    const costmap::Grid<costmap::CellState>& cells = window ? *window : costmap_->fused();
    local_is_whole = !window;
    local.emplace();
    local->field = costmap::ComputeDistanceField(cells, options_.distance);
    local->unknown = plan::UnknownMask(cells);
  }
  // A background re-plan that has finished hands its path to the navigator (which ignores one
  // it no longer waits for: another goal, or a re-plan in a tick since).
  if (replan_.valid() && replan_.wait_for(std::chrono::seconds(0)) == std::future_status::ready)
    navigator_->AcceptGlobalPath(replan_.get());
  plan::PlannerInput in;
  in.defer_periodic_replan = options_.background_replan;
  in.t_ns = t_ns;
  // The people, predicted to now: position, velocity and their covariance (pose frame); those
  // that may only be starting to move too (a person who stood at the wall and sets off is
  // declared moving 0.8 s later, when they may be in the robot's way already).
  for (const track::Track& tr : planned_) {
    plan::MovingObstacle m;
    const track::TrackPrediction at = tracker_->PredictAt(tr, std::max(t_ns, tr.t_ns));
    m.position_m = at.position_m;
    m.velocity_mps = tr.velocity_mps;
    m.covariance = tr.covariance;
    m.covariance.topLeftCorner<2, 2>() = at.covariance_m2;
    m.radius_m = tr.radius_m;
    m.id = tr.id;
    in.moving_obstacles.push_back(m);
  }
  in.pose_map = pose_map_base;
  in.velocity = velocity;
  in.grid = local->View();
  // The whole costmap's field, made only if the navigator re-plans this tick.
  std::optional<plan::CostmapPlanningMap> global;
  if (!local_is_whole) {
    in.global_grid = [this, &global] {
      const std::lock_guard<std::mutex> lock(costmap_mutex_);
      global = plan::MakePlanningMap(*costmap_, plan::PlanLayers::kFused, options_.distance);
      return global->View();
    };
  }
  plan::PlannerOutput out = navigator_->Plan(in);
  if (out.replan_request && !replan_.valid()) {
    costmap::Grid<costmap::CellState> cells;
    {
      const std::lock_guard<std::mutex> lock(costmap_mutex_);
      cells = costmap_->fused();  // a copy: the worker never touches the live costmap
    }
    replan_ = std::async(std::launch::async, [cells = std::move(cells), request = *out.replan_request,
                                              distance = options_.distance] {
      plan::CostmapPlanningMap map;
      map.field = costmap::ComputeDistanceField(cells, distance);
      map.unknown = plan::UnknownMask(cells);
      return plan::PlanRequestedPath(map.View(), request);
    });
  }
  return out;
}

io::OccupancyGrid RobotPipeline::FusedGrid() const {
  io::OccupancyGrid g;
  const std::lock_guard<std::mutex> lock(costmap_mutex_);
  if (!costmap_) return g;
  const costmap::Grid<costmap::CellState>& fused = costmap_->fused();
  g.width = fused.geometry.width;
  g.height = fused.geometry.height;
  g.resolution_m = fused.geometry.resolution_m;
  g.origin = {fused.geometry.origin_m.x(), fused.geometry.origin_m.y(), 0.0};
  g.data.resize(fused.cells.size());
  for (std::size_t i = 0; i < fused.cells.size(); ++i) {
    switch (fused.cells[i]) {
      case costmap::CellState::kFree:
        g.data[i] = 0;
        break;
      case costmap::CellState::kOccupied:
        g.data[i] = 100;
        break;
      case costmap::CellState::kUnknown:
        g.data[i] = -1;
        break;
    }
  }
  return g;
}

void StaleOptions::Validate() const {
  if (!(scan_timeout_s > 0.0)) throw InputError("scan_timeout must be > 0 s");
  if (!(depth_timeout_s > 0.0)) throw InputError("depth_timeout must be > 0 s");
}

SensorWatchdog::SensorWatchdog(const StaleOptions& options, std::vector<std::string> depth_cameras,
                               TimeNs start_ns)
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
    s.reason =
        "no scan for " + Seconds(scan_age) + " s (scan_timeout " + Seconds(options_.scan_timeout_s) + " s)";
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

}  // namespace fusion::pipeline
