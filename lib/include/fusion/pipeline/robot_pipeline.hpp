#pragma once
// The robot's pipeline, written once: depth frames -> projection onto the laser's beams -> the
// multilayer costmap -> distance field -> navigator (global path + the paper's DWA). ROS-free, so
// the same object is driven by fusion_node's callbacks (through the thin adapter in `ros`), by
// the closed-loop simulator (fusion::experiments) and by the log replays of fusion-plan and
// fusion-project (pipeline/log_replay.hpp). Nothing here knows where its inputs come from.
//
// Per depth frame (AddDepth), as it arrives: the frame is projected onto the laser's beam grid
// (the last scan's; fusion::project, the height band in base_link) and, when the caller gives
// the robot's pose, its depth points go into the costmap's camera layer at once. So a scan finds
// its cameras' work done and its own path (the control latency) is short.
//
// Per laser scan (the control clock, as on the paper's robot):
//   1. camera_scan: each depth camera's latest frame not newer than the scan and not older than
//      max_age_s, merged from its projection (projected now if it was not yet: the first scan, a
//      changed beam grid); fused_scan = per beam the nearer of laser and camera
//      (project::FuseRanges);
//   2. the multilayer costmap (fusion::costmap) is updated with the scan, and with the depth
//      points of each frame that did not go in at its arrival (AddDepth without a pose, or
//      before the first scan); every frame goes in exactly once. The costmap is a rolling window
//      around the robot in the pose frame, or, once a static map is set (SetStaticMap:
//      map_server file or nav_msgs/OccupancyGrid), the map's whole extent with the map as its
//      static layer, so the global planner reaches goals anywhere on the map;
//   3. when asked (a control tick: OnScan's plan_now, or Plan() on a control clock of its own)
//      and a goal is set, the Navigator (fusion::plan: global path +
//      the paper's DWA) plans on the fused map's distance field: of a window around the robot
//      for the DWA (local_window_m), of the whole costmap when the global path is re-planned;
//      never-observed cells cost more to plan through (plan::UnknownMask), as in fusion-sim.
//
// Threads: AddDepth may run on another thread than the other calls (fusion_node gives depth
// images their own callback thread, so a scan never waits for a projection); calls for one
// camera are serialised. Everything else is called from one thread. The costmap is guarded
// internally: a scan waits at most for one camera's insertion into it. With
// background_replan the periodic global re-plans run on a worker thread (the node's mode); with
// it off, and AddDepth called from the same thread, a run is a pure function of its inputs
// (the deterministic mode of simulation and replay).
//
// SensorWatchdog decides when sensors are stale (the node then stops the robot and says why).
#include <future>
#include <memory>
#include <mutex>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <string>
#include <unordered_map>
#include <vector>

#include "fusion/core/camera.hpp"
#include "fusion/core/time.hpp"
#include "fusion/costmap/distance_field.hpp"
#include "fusion/costmap/layered_costmap.hpp"
#include "fusion/io/map.hpp"
#include "fusion/io/streams.hpp"
#include "fusion/plan/navigator.hpp"
#include "fusion/project/projection.hpp"
#include "fusion/track/tracker.hpp"

namespace fusion::pipeline {

struct PipelineOptions {
  project::ProjectionOptions projection;  ///< height band, depth range, speckle filters
  double max_age_s = 0.1;   ///< oldest depth frame used for a scan, s (fusion-project --max-age)
  /// Every n-th pixel in u and v is the camera layer's free-space evidence, and a frame marks a
  /// cell with at least n^2 of its band points (all of them count: a cell as well supported as by
  /// one such pixel, so that the depth noise's near outliers of a dense image mark nothing;
  /// costmap.camera.min_mark_points is set from it, at most 255), pixels (1..64).
  int cloud_stride_px = 4;
  /// The costmap: resolution_m and window_m are fusion-project's --resolution and --window. It is
  /// a rolling window of window_m until a static map is set, then map-sized (`rolling` is set
  /// from that, not from here).
  costmap::LayeredCostmapOptions costmap;
  costmap::DistanceFieldOptions distance;  ///< the planner's distance field over the fused grid
  /// Side of the square around the robot over which each control tick computes the distance
  /// field for the DWA and the path checks, m; the global planner gets the whole costmap's field,
  /// computed only when it re-plans. A value within r of the robot is exact up to
  /// local_window_m / 2 - r (the DWA reads about 2 m, the path check 4 m, the recoveries' rays
  /// 3 m; beyond the window a cell counts as an obstacle). 0: the whole costmap every tick.
  double local_window_m = 10.0;
  /// Periodic global re-plans (every navigator.replan_period_s) run on a worker thread over a copy
  /// of the fused grid, and the path in use is followed until the new one is in
  /// (PlannerInput::defer_periodic_replan), so a control tick never waits for the whole map's
  /// distance field and A*. Re-plans for a blocked path, after a recovery or a stall stay in the tick.
  /// false: the re-plans run in the tick (deterministic: simulation and replay).
  bool background_replan = true;
  plan::NavigatorOptions navigator;  ///< global path + DWA (plan.yaml of fusion-plan)
  /// People (issue 15): every scan of the control laser, its returns and the cameras' beams
  /// (camera_scan) in the pose frame go through the tracker (fusion::track). A confirmed moving
  /// track is cleared from the LiDAR and camera layers (no trail: the corridor behind a person is
  /// free once the person has left it) and handed to the navigator as a predicted obstacle
  /// (navigator.dwa.prediction: disc growing with the track's uncertainty, a hard constraint,
  /// time to collision). false: every obstacle is static (the paper's planner).
  bool track_people = true;
  track::TrackerOptions tracking;  ///< segmentation, association, the moving decision
  /// Beyond a moving track's radius: the disc whose sensor evidence is cleared, m (>= 0).
  double moving_clear_margin_m = 0.1;
  /// camera_scan / fused_scan only (fusion-project's rows, pipeline::ReplayScans): no costmap, no
  /// people tracking, no planning; the poses given to AddDepth and OnScan are not used.
  /// camera_scan and fused_scan are exactly those of the full pipeline fed the same frames.
  bool scans_only = false;
  /// With scans_only: every frame keeps its binned points in the laser frame for the scans that
  /// take it (ScanFrame::band_laser; fusion-project --clouds / --points). Costs ~30 % of a projection.
  bool keep_band_points = false;
  /// Throws InputError naming the broken rule.
  void Validate() const;
};

/// What one depth frame's arrival did.
struct DepthArrival {
  bool kept = false;            ///< false: older than the camera's newest frame, dropped
  bool in_costmap = false;      ///< its points went into the costmap now (a pose was given)
  std::size_t band_points = 0;  ///< its points in the height band
};

/// A depth frame that went into a scan's camera_scan.
struct ScanFrame {
  std::size_t camera = 0;          ///< index (AddCamera)
  TimeNs t_ns = 0;                 ///< the frame's timestamp
  project::ProjectionStats stats;  ///< of its projection onto the scan's grid
  /// Its binned points (in the band and the beams) in the laser frame, in pixel order; kept with
  /// PipelineOptions::scans_only and keep_band_points, else null.
  std::shared_ptr<const Points3f> band_laser;
};

/// The output of one scan.
struct ScanTick {
  /// The scan's grid and time; +inf where no camera saw an obstacle. range_max_m: the farthest
  /// planar range of the cameras that gave a frame (0 when none did: nothing measured).
  io::ScanRecord camera_scan;
  io::ScanRecord fused_scan;      ///< per beam min(laser return, camera); range_max: the larger one's
  int cameras_used = 0;           ///< depth frames that went into camera_scan (frames.size())
  std::vector<ScanFrame> frames;  ///< those frames, in camera order
  costmap::CostmapUpdateSummary costmap;
  /// Every live track after this scan (tentative and confirmed; empty without track_people).
  std::vector<track::Track> tracks;
  bool planned = false;  ///< `plan` holds this tick's planner output
  plan::PlannerOutput plan;
};

class RobotPipeline {
 public:
  explicit RobotPipeline(const PipelineOptions& options);
  ~RobotPipeline();
  RobotPipeline(const RobotPipeline&) = delete;
  RobotPipeline& operator=(const RobotPipeline&) = delete;

  /// Registers a depth camera (intrinsics of its 16-bit images at depth_scale, extrinsics in
  /// base_link). The laser's extrinsics T_base_laser must be the scans' (one laser). Returns its index.
  std::size_t AddCamera(const std::string& name, const CameraModel& camera, double depth_scale,
                        const Isometry3& T_base_cam, const Isometry3& T_base_laser);
  std::size_t cameras() const;
  /// Index of a camera by name, if registered.
  std::optional<std::size_t> CameraIndex(const std::string& name) const;

  /// A depth frame (CV_16UC1 of the camera's size; FUSION_CHECK) taken at t_ns. Before the
  /// first scan (or without a laser at all) a frame with a pose is projected onto the camera's
  /// own field of view for the costmap, which then starts at that pose. The last few
  /// frames per camera are kept so that a scan finds the latest one not newer than itself. Once a
  /// scan has given the beam grid, the frame is projected here; with `pose_map_base` (base_link
  /// in the pose frame when the frame was taken) and once the costmap exists, its points also go
  /// into the costmap here, else at the first scan that uses it. A frame older than the newest
  /// one of its camera is dropped. May run concurrently with the other calls (see above).
  DepthArrival AddDepth(std::size_t camera, TimeNs t_ns, const cv::Mat& depth16,
                        const std::optional<Pose2>& pose_map_base = std::nullopt);

  /// AddDepth in two steps, for callers that overlap their cameras (the simulator renders and
  /// prepares one camera's frame on its second core while another camera's is committed):
  /// PrepareDepth does the frame's own work (the projection onto the beam grid and, with a
  /// pose, its costmap evidence) and holds the camera's arrival until CommitDepth puts the frame
  /// into the costmap and publishes it (or the PreparedDepth is destroyed: nothing happened).
  /// AddDepth is CommitDepth(PrepareDepth(...)). PrepareDepth of different cameras may run
  /// concurrently with each other and with the other calls; committing them in a fixed order,
  /// with no scan between a prepare and its commit, gives what AddDepth in that order gives.
  /// With scans_only and not keep_band_points a PreparedDepth holds nothing: frames of one camera
  /// may also be prepared side by side, and are committed in time order (a frame prepared before
  /// a scan with other beams is projected again by the scan that takes it).
  class PreparedDepth {
   public:
    PreparedDepth(PreparedDepth&&) noexcept;
    PreparedDepth& operator=(PreparedDepth&&) noexcept;
    ~PreparedDepth();

   private:
    friend class RobotPipeline;
    struct State;
    explicit PreparedDepth(std::unique_ptr<State> state);
    std::unique_ptr<State> state_;
  };
  PreparedDepth PrepareDepth(std::size_t camera, TimeNs t_ns, const cv::Mat& depth16,
                             const std::optional<Pose2>& pose_map_base = std::nullopt);
  DepthArrival CommitDepth(PreparedDepth prepared);
  /// Several prepared frames (of different cameras) committed as CommitDepth one by one in this
  /// order would, with the same result; those taken at one pose go into the costmap in one
  /// update, which gathers their points on costmap.camera_threads threads side by side.
  std::vector<DepthArrival> CommitDepth(std::vector<PreparedDepth> prepared);

  /// A scan of another laser than the control one (T_base_laser of its own): it updates the
  /// LiDAR layer only (no camera_scan, no plan), so a robot with several lasers gets one costmap.
  costmap::CostmapUpdateSummary AddScan(const io::ScanRecord& scan, const Isometry3& T_base_laser,
                                        const Pose2& pose_map_base);

  void SetGoal(const Pose2& goal_map);
  bool has_goal() const { return navigator_ != nullptr; }
  /// The navigator (nullptr without a goal), for inspection from the thread that calls OnScan.
  const plan::Navigator* navigator() const { return navigator_.get(); }

  /// The static layer: a map in the pose frame (its origin and resolution say where; occupancy
  /// -1 unknown, 0..100 percent). The costmap is rebuilt on the map's extent at the next scan, so
  /// the sensor layers start again from the prior (a new map is a new world). Throws InputError
  /// for an empty map or one whose cells do not match its size.
  void SetStaticMap(io::OccupancyGrid map_pose_frame);
  bool has_static_map() const { return static_map_.has_value(); }

  /// Processes a scan taken at scan.t_ns by the laser at T_base_laser (the one the cameras were
  /// added with), base_link at `pose_map_base` (the pose frame: map or odom) moving at
  /// `velocity`; plans when `plan_now` and a goal is set.
  ScanTick OnScan(const io::ScanRecord& scan, const Isometry3& T_base_laser, const Pose2& pose_map_base,
                  const plan::Velocity& velocity, bool plan_now);

  /// One control tick on its own clock (the simulator's, a replay's): plans on the costmap as it
  /// is now, base_link at `pose_map_base` moving at `velocity`. Nothing without a goal or before
  /// the first scan. OnScan(..., plan_now = true) is this after the scan's update.
  std::optional<plan::PlannerOutput> Plan(TimeNs t_ns, const Pose2& pose_map_base,
                                          const plan::Velocity& velocity);

  /// Starts the costmap at a pose now (it otherwise starts with the first scan or posed frame):
  /// a replay's costmap exists from the log's first instant. Does nothing once it exists.
  void StartCostmap(const Pose2& pose_map_base);

  /// The confirmed moving tracks of the last scan (pose frame): cleared from the sensor layers.
  const std::vector<track::Track>& moving_tracks() const { return moving_; }
  /// The navigator's moving obstacles: the moving tracks and those that may be starting to move
  /// (track::Track::maybe_moving; predicted, never cleared from the map).
  const std::vector<track::Track>& planned_tracks() const { return planned_; }

  /// The costmap (nullptr before the first scan). Not synchronised: read it only while no
  /// AddDepth runs (tests, single-threaded callers).
  const costmap::LayeredCostmap* costmap() const { return costmap_.get(); }
  bool has_costmap() const;
  /// The fused grid as an occupancy grid in the pose frame: 100 occupied, 0 free, -1 unknown.
  io::OccupancyGrid FusedGrid() const;
  const PipelineOptions& options() const { return options_; }

 private:
  struct Camera;
  Camera* CameraAt(std::size_t camera) const;
  std::optional<project::ScanGrid> Grid() const;
  void EnsureCostmapLocked(const Pose2& pose_map_base);  // costmap_mutex_ held

  PipelineOptions options_;
  mutable std::mutex cameras_mutex_;  // the cameras_ vector (AddCamera against AddDepth)
  std::vector<std::unique_ptr<Camera>> cameras_;
  mutable std::mutex grid_mutex_;          // grid_
  std::optional<project::ScanGrid> grid_;  // the last scan's beam grid: frames are projected onto it
  std::optional<io::OccupancyGrid> static_map_;
  mutable std::mutex costmap_mutex_;  // costmap_ and its contents
  std::unique_ptr<costmap::LayeredCostmap> costmap_;
  std::unique_ptr<plan::Navigator> navigator_;
  // Used by OnScan and Plan only (the control thread).
  std::optional<track::Tracker> tracker_;
  track::StaticQuery static_query_;   // the static map's structure, for the tracker
  std::vector<track::Track> moving_;  // the confirmed moving tracks of the last scan
  std::vector<track::Track> planned_;  // ... and those maybe moving: the navigator's moving obstacles
  // Where each live track has been (pose frame), since birth or since its trail was last cleared.
  std::unordered_map<std::int64_t, std::vector<Vec2>> trails_;
  std::vector<costmap::LayeredCostmap::Disc> TrailDiscs(const std::vector<track::Track>& tracks);
  std::vector<costmap::LayeredCostmap::Disc> MovingDiscs(TimeNs t_ns) const;
  std::future<plan::GlobalPlanResult> replan_;  // the periodic re-plan running in the background
  project::ScanAccumulator accumulator_;
  project::ProjectionScratch scratch_;
};

struct StaleOptions {
  double scan_timeout_s = 0.5;   ///< no scan for this long stops the robot, s
  double depth_timeout_s = 0.5;  ///< no frame from a depth camera for this long stops the robot, s
  void Validate() const;
};

/// Which sensors are stale. Sensors are "scan" and the depth cameras by name; a sensor never
/// seen is stale once its timeout has passed since Start().
class SensorWatchdog {
 public:
  SensorWatchdog(const StaleOptions& options, std::vector<std::string> depth_cameras, TimeNs start_ns);
  void SeenScan(TimeNs now_ns);
  void SeenDepth(std::size_t camera, TimeNs now_ns);

  struct Status {
    bool stale = false;
    std::string reason;    ///< why, when stale ("no scan for 0.73 s (scan_timeout 0.5 s)")
    bool changed = false;  ///< stale flipped with this check: the moment to say it, once
  };
  Status Check(TimeNs now_ns);

 private:
  StaleOptions options_;
  std::vector<std::string> depth_names_;
  TimeNs last_scan_ns_;
  std::vector<TimeNs> last_depth_ns_;
  bool stale_ = false;
};

}  // namespace fusion::pipeline
