#pragma once
// The closed-loop simulator: a differential-drive robot in a World, its sensors rendered from the
// world as it moves (depth from every depth camera of the rig, the 2D LiDAR scan, odometry) and
// fed, message by message, to the robot's own pipeline (fusion::pipeline::RobotPipeline, the
// object fusion_node drives: projection, multilayer costmap, distance field, navigator), whose
// commands move the robot. Nothing of the pipeline is re-implemented here. Never on the ground
// truth: the truth is only used to render the sensors, to move the people and to judge the run
// (evaluation.hpp); the pose given to the pipeline is the true pose, standing in for localisation,
// and its velocity is what the rig's first odometry stream last reported (the wheel encoders'
// twist, as fusion_node takes it; the true velocity for a rig without odometry).
//
// The log of a run (RunLogWriter) holds everything the pipeline was given: each scan and depth
// frame as rendered, a pose record at every instant the pipeline was given a pose, the odometry it
// took its velocity from. So pipeline::LogReplay, with RobotPipelineOptions(world) and the same
// static map, drives the same pipeline to the same commands, bit for bit
// (tests/experiments/test_sim_replay.cpp).
//
// Timing (log clock, nanoseconds, t = 0 at the start): every stream has its own rate; events at
// the same instant run in the order pose, odometry, scan, depth, control, so a control tick sees
// the measurements of its own instant. Between events the robot is integrated in steps of at most
// physics_step_s with the exact arc of its current (v, omega), which follows the last command
// within the acceleration limits (the paper's unicycle kinematics, x' = v cos th, y' = v sin th,
// th' = omega). After every step the footprint is checked against the world at that time.
//
// Determinism: each stream draws from its own generator, seeded from (seed, stream name); the
// renderers are thread-count independent, so a run is a pure function of (world, options).
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <string>
#include <vector>

#include "fusion/core/time.hpp"
#include "fusion/costmap/distance_field.hpp"
#include "fusion/costmap/layered_costmap.hpp"
#include "fusion/experiments/evaluation.hpp"
#include "fusion/io/map.hpp"
#include "fusion/io/streams.hpp"
#include "fusion/pipeline/robot_pipeline.hpp"
#include "fusion/plan/navigator.hpp"
#include "fusion/project/projection.hpp"
#include "fusion/sim/sensors.hpp"
#include "fusion/sim/world.hpp"
#include "fusion/track/tracker.hpp"

namespace fusion::sim {

/// Which sensor layers feed the planner's costmap.
enum class PlannerMode {
  kFused,  ///< static + LiDAR + camera layers (the paper's fusion)
  kLidar,  ///< static + LiDAR layers only (the depth cameras are not used for planning)
};
/// "fused" | "lidar".
std::string ToString(PlannerMode mode);

/// Clearpath Jackal's outline, 0.508 m long x 0.430 m wide, centred on base_link (circumscribed
/// radius 0.333 m).
std::vector<Vec2> JackalFootprint();

/// Who drives: the navigator, or a constant command (a test hook: drive blind into a wall).
enum class Controller { kNavigator, kConstantCommand };

struct ClosedLoopOptions {
  PlannerMode planner = PlannerMode::kFused;
  Controller controller = Controller::kNavigator;
  plan::Velocity constant_command;   ///< kConstantCommand: the command sent at every control tick
  /// The planner. dwa.footprint is replaced by the body that is judged (a disc of robot_radius_m,
  /// or robot_polygon_m), dwa.control_period_s sets the control rate.
  plan::NavigatorOptions navigator;
  /// People tracked from the robot's sensors and predicted in the planner (the pipeline's
  /// track_people and navigator.dwa.prediction.enabled); false: the paper's DWA, every obstacle
  /// static.
  bool predict_people = true;
  track::TrackerOptions tracking;    ///< the tracker's options (the pipeline's PipelineOptions::tracking)
  double robot_radius_m = 0.25;      ///< the robot's disc footprint, metres (when robot_polygon_m is empty)
  /// The robot's polygonal footprint in base_link (x forward, y left), metres, >= 3 vertices in
  /// order, base_link's origin inside; empty = the disc. Used by the planner and by the judge
  /// (exact polygon-to-obstacle distance). E.g. the Jackal: JackalFootprint().
  std::vector<Vec2> robot_polygon_m;
  /// The footprint this body gives the planner (the disc or the polygon).
  plan::Footprint RobotFootprint() const;
  /// The planner the robot runs: navigator with dwa.footprint = RobotFootprint() and
  /// dwa.prediction.enabled = predict_people (what fusion-sim writes as planner.yaml).
  plan::NavigatorOptions RobotNavigator() const;
  double robot_height_m = 1.0;       ///< obstacles starting below this height can be hit, metres; also the camera layer's top
  double success_radius_m = 0.3;     ///< success when the centre is this close to the goal, metres
  double timeout_s = 100.0;          ///< the run ends (timed out) at this simulated time, seconds
  /// The longest run, simulated seconds: a 1e9 s timeout simulated for days of wall time.
  static constexpr double kMaxTimeoutS = 3600.0;
  double physics_step_s = 0.01;      ///< longest integration / collision-check step, seconds
  double clearance_range_m = 5.0;    ///< obstacles farther than this do not count for min clearance, metres
  double scan_rate_hz = 40.0;        ///< LiDAR scans per second (Hokuyo UST: 40 Hz)
  double depth_rate_hz = 30.0;       ///< depth frames per second, every depth sensor at the same instants
  double odometry_rate_hz = 50.0;    ///< odometry records per second
  double pose_rate_hz = 50.0;        ///< ground-truth pose records per second
  /// Also a pose record at every instant the robot's pipeline is given a pose (each scan, depth
  /// frame and control tick), so that a replay of the log gives it exactly those poses (the
  /// pose stream is then up to ~100 Hz with the default rates).
  bool pose_at_robot_inputs = true;
  /// Render the depth cameras at all. false is only valid with PlannerMode::kLidar (then nothing
  /// is rendered for them: the fast mode of map benchmarks).
  bool render_depth = true;
  /// Render every depth sensor of the rig at 1/N of its resolution (same field of view; see
  /// DecimateDepthSensors); the stereo noise is scaled so that it stays the full-resolution
  /// sensor's (its disparity error is in full-resolution pixels). 1 = as in the rig.
  int depth_decimation = 1;
  /// Render every depth camera's frame but the first, and prepare it in the robot's pipeline
  /// (RobotPipeline::PrepareDepth: projection, costmap evidence), on a second thread while the
  /// first camera's is rendered, prepared and committed on the loop's thread; the frames are
  /// committed into the costmap in camera order either way, so results are bit-identical.
  bool render_depth_ahead = true;
  ScanOptions scan;                  ///< the LiDAR model (its beams must match the rig's laser)
  DepthNoiseOptions depth;           ///< the depth model of every depth camera
  /// Wheel odometry errors: the odometry stream's pose drifts with them (logged; the robot uses
  /// the true pose); its twist (the true velocity) is the velocity the planner is given.
  OdometryNoiseOptions odometry;
  /// The depth-to-points projection (flying-pixel filter etc.). Its height band is widened to
  /// keep floor points: the camera layer needs them as evidence of free space.
  project::ProjectionOptions projection;
  /// The robot's costmap. Without a static map the window rolls with the robot (window_m).
  costmap::LayeredCostmapOptions costmap;
  costmap::DistanceFieldOptions distance;
  /// Side of the square around the robot whose distance field the DWA reads each control tick,
  /// m (pipeline::PipelineOptions::local_window_m: the robot's own default; 0 = the whole costmap).
  double local_window_m = 10.0;
  /// The robot's prior map (the static layer), or none (the robot knows nothing in advance).
  std::optional<io::OccupancyGrid> static_map;
  std::uint64_t seed = 1;            ///< seeds every random draw

  /// The robot's pipeline in `world`: the options above mapped onto pipeline::PipelineOptions
  /// (the camera layer's band up to robot_height_m, a rolling window that holds the goal from the
  /// start, the cloud stride of the decimated cameras, re-plans in the tick: deterministic).
  pipeline::PipelineOptions RobotPipelineOptions(const World& world) const;

  /// Throws InputError naming the broken rule.
  void Validate() const;
};

/// One control tick, as seen by observers.
struct ControlTick {
  TimeNs t_ns = 0;
  Pose2 pose_world;
  plan::Velocity velocity;    ///< the velocity the planner was given (the odometry's last twist)
  plan::Velocity command;     ///< the command sent
  std::string state;          ///< navigator state
  std::string event;          ///< navigator event ("" if none)
};

/// Receives everything the robot measured and did, in time order per stream. Default: ignore.
class ClosedLoopObserver {
 public:
  virtual ~ClosedLoopObserver() = default;
  virtual void OnPose(const std::string& /*sensor*/, const io::PoseRecord& /*truth*/) {}
  virtual void OnOdometry(const std::string& /*sensor*/, const io::OdometryRecord& /*record*/) {}
  virtual void OnScan(const std::string& /*sensor*/, const io::ScanRecord& /*scan*/) {}
  virtual void OnDepth(const std::string& /*sensor*/, TimeNs /*t_ns*/, const DepthImage& /*image*/) {}
  virtual void OnCommand(const io::CmdVelRecord& /*command*/) {}
  virtual void OnControl(const ControlTick& /*tick*/) {}
  /// Every live track of the robot's tracker after a scan (world frame, each at the scan's time),
  /// when it tracks people.
  virtual void OnTracks(const std::vector<track::Track>& /*tracks*/) {}
};

struct ClosedLoopResult {
  RunOutcome outcome;
  std::vector<io::PoseRecord> trajectory;   ///< true base_link poses at every integration step
  std::optional<costmap::LayeredCostmap>
      costmap;  ///< the robot's costmap at the end (always set; empty before any scan)
  std::vector<Vec2> global_path;            ///< the navigator's last global path (map frame)
  size_t scans = 0;          ///< scans rendered
  size_t depth_frames = 0;   ///< depth frames rendered per camera
  size_t control_ticks = 0;
  /// The world as the run rendered and judged it: a person's start_time_s is when they set off
  /// (with set_off_within_m, the instant the robot came that close; one still waiting at the end
  /// has a start_time_s beyond any run: they stood for the whole run).
  World world;
  /// Wall-clock seconds spent per stage (for the speed report).
  struct Timing {
    double render_scan_s = 0.0, render_depth_s = 0.0, project_s = 0.0, costmap_s = 0.0, plan_s = 0.0,
           observers_s = 0.0, motion_s = 0.0;
  } timing;
};

/// None when the robot stands clear at world.start at t = 0; else what its footprint touches
/// there ("the start pose (x, y) puts the robot's footprint on 'wall_west'"), which RunClosedLoop
/// refuses as bad input (callers check first to name the key or flag the start came from).
std::optional<std::string> StartPoseContact(const World& world, const ClosedLoopOptions& options);

/// Runs the robot from world.start towards world.goal until success, collision or timeout.
/// The depth sensors are rendered as DecimateDepthSensors(world.rig, options.depth_decimation).
/// The rig (world.rig) must have one scan sensor and, for PlannerMode::kFused with render_depth,
/// at least one depth sensor, all connected to base_link. Throws InputError for invalid options
/// or rig. Cost: dominated by depth rendering (pixels x primitives per frame) and the distance
/// field of the costmap per control tick.
ClosedLoopResult RunClosedLoop(const World& world, const ClosedLoopOptions& options,
                               ClosedLoopObserver* observer = nullptr);

/// The rig with every depth sensor's image reduced by an integer factor (intrinsics scaled so the
/// field of view is unchanged): the cheaper depth stream of benchmarks, written to rig.yaml as
/// rendered. factor 1 returns the rig unchanged.
io::Rig DecimateDepthSensors(const io::Rig& rig, int factor);

/// The static map a robot would have of a world: the objects of the given kinds (walls by
/// default: furniture and people move) rasterised (RasterizeWorld) at `resolution_m`.
io::OccupancyGrid StaticMapOf(const World& world, const std::vector<ObjectKind>& kinds, double resolution_m,
                              double margin_m = 1.0);

// ---- Output of a run ---------------------------------------------------------------------------

struct RunLogOptions {
  bool write_depth = true;  ///< write the depth streams (16-bit PNGs: the slow, large part of a log)
  int depth_every = 1;      ///< with write_depth: keep every N-th rendered depth frame (>= 1)
  /// zlib level of the depth PNGs: 0 (default; stored and unfiltered: ~1.8x larger files,
  /// almost free to write and read, see SimLogOptions) .. 9; -1 = OpenCV's default (level 1).
  int png_compression_level = 0;
  /// declare and write a `tracks` stream: the robot's confirmed tracks after each scan (what
  /// fusion_node publishes; fusion-sim sets it with --prediction on)
  bool write_tracks = false;
  void Validate() const;
};

/// Writes what a run measured into a log directory of the contract (../shared/contracts/
/// log-format.md): rig.yaml (the rig plus a `cmd_vel` stream), one folder per stream (depth
/// PNGs, scan, pose = ground truth, odometry, cmd_vel). The directory must exist (e.g. an
/// io::OutputDir's temporary path); streams are closed by Close() (each data.csv is atomic).
class RunLogWriter : public ClosedLoopObserver {
 public:
  RunLogWriter(const std::filesystem::path& dir, const io::Rig& rig, const RunLogOptions& options);
  ~RunLogWriter() override;
  void OnPose(const std::string& sensor, const io::PoseRecord& truth) override;
  void OnOdometry(const std::string& sensor, const io::OdometryRecord& record) override;
  void OnScan(const std::string& sensor, const io::ScanRecord& scan) override;
  void OnDepth(const std::string& sensor, TimeNs t_ns, const DepthImage& image) override;
  void OnCommand(const io::CmdVelRecord& command) override;
  /// Writes the confirmed ones (with write_tracks).
  void OnTracks(const std::vector<track::Track>& tracks) override;
  /// Closes every stream (data.csv renamed into place). Streams never written get a header only.
  void Close();
  /// The rig as written (with the cmd_vel sensor).
  const io::Rig& rig() const { return rig_; }

 private:
  io::StreamCsvWriter& Stream(const std::string& sensor, const char* header);
  std::filesystem::path dir_;
  io::Rig rig_;
  RunLogOptions options_;
  std::map<std::string, std::unique_ptr<io::StreamCsvWriter>> streams_;
  std::map<std::string, long> depth_count_;
  /// Depth PNGs are encoded and written by one background thread (the simulation goes on
  /// meanwhile); Close() waits for them and rethrows the first write error.
  struct PngQueue;
  std::unique_ptr<PngQueue> png_queue_;
};

struct RunFigureOptions {
  int max_side_px = 1200;       ///< the figure's longest side, pixels (approximately)
  bool draw_truth = true;       ///< outline the true footprints of touchable obstacles (grey)
  double robot_height_m = 1.0;  ///< which obstacles are touchable (z_min below this), metres
  double robot_radius_m = 0.25; ///< robot disc at the end pose, metres
  /// The robot's polygon in base_link, metres (ClosedLoopOptions::robot_polygon_m): drawn at the
  /// end pose instead of the disc when not empty.
  std::vector<Vec2> robot_polygon_m;
};

/// The top-down figure of a run, as in the paper's figures: the robot's costmap at the end
/// (static map black, LiDAR layer green, camera layer red, both yellow, unknown grey), the true
/// obstacle outlines, the path driven (blue), the start and the goal (magenta cross with the
/// success radius), and a title line. BGR, north (+y) up.
cv::Mat RenderRunFigure(const World& world, const ClosedLoopResult& result, double success_radius_m,
                        const RunFigureOptions& options, const std::string& title);

}  // namespace fusion::sim
