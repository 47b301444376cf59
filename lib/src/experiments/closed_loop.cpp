#include "fusion/experiments/closed_loop.hpp"

#include <tbb/task_group.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <random>
#include <set>

#include "fusion/core/error.hpp"
#include "fusion/pipeline/robot_pipeline.hpp"
#include "robot_motion.hpp"

namespace fusion::sim {
namespace {

constexpr double kMovingSpeed = 1e-3;   // m/s and rad/s: below this the robot counts as standing
// The camera layer's free-space evidence at full resolution: every 4th pixel in u and v (the
// robot's default, PipelineOptions::cloud_stride_px); a decimated camera keeps the same density.
constexpr int kFullResolutionCloudStridePx = 4;

void Require(bool ok, const std::string& rule) {
  if (!ok) throw InputError("closed loop: " + rule);
}

// Generator of one stream from the run's seed and the stream's name (FNV-1a of the name), so a
// stream's draws do not depend on which other streams exist.
std::mt19937_64 RngFor(std::uint64_t seed, const std::string& stream) {
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (const unsigned char ch : stream) {
    h ^= ch;
    h *= 0x100000001b3ULL;
  }
  std::seed_seq seq{static_cast<std::uint32_t>(h), static_cast<std::uint32_t>(h >> 32),
                    static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32)};
  return std::mt19937_64(seq);
}

// Instants k / rate (exact in nanoseconds, k = 0, 1, ...).
struct Schedule {
  double rate_hz = 1.0;
  long k = 0;
  bool enabled = true;
  TimeNs Next() const {
    return enabled ? SecondsToNs(static_cast<double>(k) / rate_hz) : std::numeric_limits<TimeNs>::max();
  }
  bool Due(TimeNs t) const { return enabled && Next() <= t; }
  void Advance() { ++k; }
};

Isometry3 InBase(const TransformTree& tree, const std::string& frame) {
  const auto T = tree.Find("base_link", frame);
  if (!T) throw InputError("closed loop: rig frame '" + frame + "' is not connected to base_link");
  return *T;
}

using Clock = std::chrono::steady_clock;
double Since(Clock::time_point& t0) {
  const Clock::time_point t1 = Clock::now();
  const double s = std::chrono::duration<double>(t1 - t0).count();
  t0 = t1;
  return s;
}

struct DepthSensor {
  std::string name;
  Isometry3 T_base_cam;
  double depth_scale = 0.001;
  CameraRays render_rays;
  std::mt19937_64 rng;
  std::optional<std::size_t> pipeline_index;  // registered with the robot's pipeline (fused planner)
};

// The rendered frame as the 16-bit image a driver delivers (a copy: the pipeline keeps frames).
cv::Mat DepthMat(const DepthImage& image) {
  return cv::Mat(image.height, image.width, CV_16UC1, const_cast<std::uint16_t*>(image.data.data())).clone();
}

}  // namespace

std::string ToString(PlannerMode mode) { return mode == PlannerMode::kFused ? "fused" : "lidar"; }

std::vector<Vec2> JackalFootprint() {
  const double hx = 0.508 / 2, hy = 0.430 / 2;
  return {Vec2(hx, hy), Vec2(-hx, hy), Vec2(-hx, -hy), Vec2(hx, -hy)};
}

plan::Footprint ClosedLoopOptions::RobotFootprint() const {
  plan::Footprint fp;
  fp.radius_m = robot_radius_m;
  fp.polygon_base = robot_polygon_m;
  return fp;
}

plan::NavigatorOptions ClosedLoopOptions::RobotNavigator() const {
  plan::NavigatorOptions nav = navigator;
  nav.dwa.footprint = RobotFootprint();
  nav.dwa.prediction.enabled = predict_people;
  return nav;
}

pipeline::PipelineOptions ClosedLoopOptions::RobotPipelineOptions(const World& world) const {
  pipeline::PipelineOptions po;
  po.projection = projection;
  po.projection.max_height_m = robot_height_m;  // what can hit the robot; the camera layer's band
  po.costmap = costmap;
  if (!static_map) {
    // Rolling window: large enough to hold the goal from the start.
    const double reach = (world.goal.translation() - world.start.translation()).norm();
    po.costmap.window_m = std::max(po.costmap.window_m, 2.0 * reach + 4.0);
  }
  po.cloud_stride_px = std::max(1, kFullResolutionCloudStridePx / depth_decimation);
  po.distance = distance;
  po.local_window_m = local_window_m;
  po.background_replan = false;  // deterministic: re-plans in the tick
  // An instant's frames are committed together (see RunClosedLoop): their points gathered side by
  // side (the layers are the same for any thread count).
  if (render_depth_ahead) po.costmap.camera_threads = 2;
  po.navigator = RobotNavigator();
  po.track_people = predict_people;
  po.tracking = tracking;
  return po;
}

void ClosedLoopOptions::Validate() const {
  auto positive = [](double x) { return x > 0.0 && std::isfinite(x); };
  Require(positive(robot_radius_m), "robot_radius_m must be > 0");
  Require(positive(robot_height_m), "robot_height_m must be > 0");
  Require(positive(success_radius_m), "success_radius_m must be > 0");
  Require(positive(timeout_s) && timeout_s <= kMaxTimeoutS, "timeout_s must lie in (0, 3600] s");
  Require(positive(physics_step_s) && physics_step_s <= 0.1, "physics_step_s must lie in (0, 0.1] s");
  Require(positive(clearance_range_m), "clearance_range_m must be > 0");
  for (const double r : {scan_rate_hz, depth_rate_hz, odometry_rate_hz, pose_rate_hz})
    Require(positive(r) && r <= 1000.0, "every stream rate must lie in (0, 1000] Hz");
  Require(render_depth || planner == PlannerMode::kLidar,
          "render_depth = false is only possible with the lidar planner (the fused planner needs depth)");
  Require(depth_decimation >= 1 && depth_decimation <= 64, "depth_decimation must lie in [1, 64]");
  Require(std::isfinite(constant_command.v_mps) && std::isfinite(constant_command.omega_radps),
          "constant_command must be finite");
  scan.Validate();
  depth.Validate();
  odometry.Validate();
  projection.Validate();
  costmap.Validate();
  distance.Validate();
  RobotNavigator().Validate();
}

namespace {
// The robot's footprint at `pose` against the world at t: the nearest touchable obstacle and the
// footprint's clearance to it (<= 0: contact). `polygon_world`: scratch for a polygonal robot.
struct FootprintContact {
  WorldClearance::Query nearest;
  double clearance_m = std::numeric_limits<double>::infinity();
};
FootprintContact ContactAt(const WorldClearance& clearance, const ClosedLoopOptions& o, const Pose2& pose,
                           TimeNs t, std::vector<Vec2>& polygon_world) {
  const bool polygon = !o.robot_polygon_m.empty();
  const double search_m = o.clearance_range_m + (polygon ? 0.0 : o.robot_radius_m);
  if (polygon) {
    polygon_world.resize(o.robot_polygon_m.size());
    for (size_t i = 0; i < polygon_world.size(); ++i) polygon_world[i] = pose.transform(o.robot_polygon_m[i]);
    const WorldClearance::Query q = clearance.NearestToPolygon(polygon_world, t, search_m);
    return {q, q.distance_m};
  }
  const WorldClearance::Query q = clearance.Nearest(pose.translation(), t, search_m);
  return {q, q.distance_m - o.robot_radius_m};
}
}  // namespace

std::optional<std::string> StartPoseContact(const World& world, const ClosedLoopOptions& options) {
  const WorldClearance clearance(world, options.robot_height_m);
  std::vector<Vec2> polygon_world;
  const FootprintContact c = ContactAt(clearance, options, world.start, 0, polygon_world);
  if (c.clearance_m > 0.0) return std::nullopt;
  char at[96];
  std::snprintf(at, sizeof at, "the start pose (%.3f, %.3f) puts the robot's footprint on ", world.start.x,
                world.start.y);
  const int object = c.nearest.object;
  return at + (object >= 0 ? "'" + world.objects[static_cast<size_t>(object)].name + "'"
                           : std::string("an obstacle"));
}

io::Rig DecimateDepthSensors(const io::Rig& rig, int factor) {
  if (factor < 1) throw InputError("depth decimation must be >= 1 (is " + std::to_string(factor) + ")");
  io::Rig out = rig;
  if (factor == 1) return out;
  for (auto& [name, spec] : out.sensors) {
    if (spec.type != io::StreamType::kDepth || !spec.camera) continue;
    CameraModel& c = *spec.camera;
    if (c.width / factor < 8 || c.height / factor < 8)
      throw InputError("depth decimation " + std::to_string(factor) + " leaves fewer than 8 pixels of sensor '" + name + "'");
    const double f = static_cast<double>(factor);
    c.width /= factor;
    c.height /= factor;
    c.fx /= f;
    c.fy /= f;
    // Pixel centres: the decimated pixel (0,0) covers original pixels 0..factor-1.
    c.cx = (c.cx + 0.5) / f - 0.5;
    c.cy = (c.cy + 0.5) / f - 0.5;
  }
  return out;
}

io::OccupancyGrid StaticMapOf(const World& world, const std::vector<ObjectKind>& kinds, double resolution_m,
                              double margin_m) {
  const std::set<ObjectKind> keep(kinds.begin(), kinds.end());
  auto kept = [&](int object) {
    return object >= 0 && object < static_cast<int>(world.objects.size()) && keep.count(world.objects[object].kind) > 0;
  };
  World w;
  w.floor = world.floor;
  w.objects = world.objects;
  for (const Box& b : world.boxes)
    if (kept(b.object)) w.boxes.push_back(b);
  for (const Cylinder& c : world.cylinders)
    if (kept(c.object)) w.cylinders.push_back(c);
  for (const Prism& p : world.prisms)
    if (kept(p.object)) w.prisms.push_back(p);
  if (w.boxes.empty() && w.cylinders.empty() && w.prisms.empty())
    throw InputError("static map: the world has no objects of the kinds asked for");
  RasterizeOptions r;
  r.resolution_m = resolution_m;
  r.margin_m = margin_m;
  return RasterizeWorld(w, 0, r);
}

ClosedLoopResult RunClosedLoop(const World& world_in, const ClosedLoopOptions& options,
                               ClosedLoopObserver* observer) {
  options.Validate();
  ValidateWorld(world_in);
  // A robot that touches something where it starts was never placed: bad input, not a run.
  if (const std::optional<std::string> why = StartPoseContact(world_in, options)) throw InputError(*why);
  // The world as it runs: a person with set_off_within_m waits (start_time_s beyond any run) until
  // the robot comes that close; everything below (render, judge) reads this copy.
  World world = world_in;
  constexpr double kWaiting_s = 1e12;
  std::vector<double> earliest_set_off_s(world.people.size());
  for (size_t i = 0; i < world.people.size(); ++i) {
    Person& p = world.people[i];
    earliest_set_off_s[i] = p.start_time_s;
    if (p.set_off_within_m > 0.0) p.start_time_s = kWaiting_s;
  }
  auto set_off_people = [&](TimeNs t_now, const Pose2& robot_pose) {
    for (size_t i = 0; i < world.people.size(); ++i) {
      Person& p = world.people[i];
      if (p.start_time_s != kWaiting_s || NsToSeconds(t_now) < earliest_set_off_s[i]) continue;
      if ((p.waypoints_xy.front() - robot_pose.translation()).norm() <= p.set_off_within_m)
        p.start_time_s = NsToSeconds(t_now);
    }
  };
  const auto wall_start = std::chrono::steady_clock::now();
  ClosedLoopObserver null_observer;
  ClosedLoopObserver& obs = observer ? *observer : null_observer;

  // ---- The rig -------------------------------------------------------------------------------
  const io::Rig rig = DecimateDepthSensors(world.rig, options.depth_decimation);
  DepthNoiseOptions depth_noise = options.depth;
  depth_noise.subpixel_rms_px /= options.depth_decimation;
  const TransformTree tree = rig.Tree();
  const std::vector<std::string> lasers = rig.SensorsOfType(io::StreamType::kScan);
  Require(lasers.size() == 1, "the rig needs exactly one scan sensor (has " + std::to_string(lasers.size()) + ")");
  const std::string laser = lasers.front();
  const Isometry3 T_base_laser = InBase(tree, laser);
  std::mt19937_64 scan_rng = RngFor(options.seed, laser);

  // ---- The robot: its pipeline (fusion::pipeline, exactly what fusion_node runs) -------------
  pipeline::RobotPipeline robot(options.RobotPipelineOptions(world));
  if (options.static_map) robot.SetStaticMap(*options.static_map);
  robot.SetGoal(world.goal);
  const plan::NavigatorOptions& nav_options = robot.options().navigator;

  std::vector<DepthSensor> cameras;
  if (options.render_depth) {
    for (const std::string& name : rig.SensorsOfType(io::StreamType::kDepth)) {
      const io::SensorSpec& spec = rig.Sensor(name);
      Require(spec.camera.has_value(), "depth sensor '" + name + "' has no intrinsics");
      const Isometry3 T_base_cam = InBase(tree, name);
      const CameraModel& cam = *spec.camera;
      DepthSensor d{name, T_base_cam, spec.depth_scale, CameraRays(cam), RngFor(options.seed, name), std::nullopt};
      // The LiDAR-only planner never sees the cameras (they are rendered for the log only).
      if (options.planner == PlannerMode::kFused)
        d.pipeline_index = robot.AddCamera(name, cam, spec.depth_scale, T_base_cam, T_base_laser);
      cameras.push_back(std::move(d));
    }
    Require(options.planner != PlannerMode::kFused || !cameras.empty(),
            "the fused planner needs at least one depth sensor in the rig");
  }
  const std::vector<std::string> pose_streams = rig.SensorsOfType(io::StreamType::kPose);
  const std::vector<std::string> odom_streams = rig.SensorsOfType(io::StreamType::kOdometry);
  std::vector<std::mt19937_64> odom_rngs;
  std::vector<OdometrySimulator> odom_sims;
  for (const std::string& name : odom_streams) {
    odom_rngs.push_back(RngFor(options.seed, name));
    odom_sims.emplace_back(options.odometry);
  }
  std::vector<DepthImage> depth_images(cameras.size());  // the frames of one depth instant

  const double control_rate_hz = 1.0 / nav_options.dwa.control_period_s;
  const double a_v = nav_options.dwa.accel_v_mps2, a_w = nav_options.dwa.accel_omega_radps2;

  const WorldClearance clearance(world, options.robot_height_m);
  const bool polygon_robot = !options.robot_polygon_m.empty();
  std::vector<Vec2> polygon_world;  // ContactAt's scratch

  Schedule pose_s{options.pose_rate_hz}, odom_s{options.odometry_rate_hz}, scan_s{options.scan_rate_hz},
      depth_s{options.depth_rate_hz}, control_s{control_rate_hz};
  pose_s.enabled = !pose_streams.empty();
  odom_s.enabled = !odom_streams.empty();
  depth_s.enabled = !cameras.empty();
  const TimeNs t_end = SecondsToNs(options.timeout_s);
  const TimeNs max_step = std::max<TimeNs>(1, SecondsToNs(options.physics_step_s));

  ClosedLoopResult result;
  RunOutcome& out = result.outcome;
  out.planner = options.controller == Controller::kConstantCommand ? "open_loop" : ToString(options.planner);
  out.seed = options.seed;
  Pose2 pose = world.start;
  plan::Velocity velocity, command;
  TimeNs t = 0;
  plan::NavState last_state = plan::NavState::kTracking;
  result.trajectory.push_back({t, pose});
  std::vector<RobotState> states{{t, pose, 0.0, 0.0}};  // the judge's record, for the escape analysis
  int hit_object = -1;
  // The velocity the robot measures: its first odometry stream's last twist (the truth without one).
  std::optional<plan::Velocity> odometry_twist;

  // Judges the pose at time t; returns true when the run ends.
  auto judge = [&]() {
    const FootprintContact contact = ContactAt(clearance, options, pose, t, polygon_world);
    const WorldClearance::Query& q = contact.nearest;
    const double c = contact.clearance_m;
    if (std::isfinite(q.distance_m)) out.min_clearance_m = std::min(out.min_clearance_m, std::max(0.0, c));
    for (const Person& person : world.people)
      out.min_person_clearance_m = std::min(
          out.min_person_clearance_m,
          std::max(0.0, (person.PositionAt(t) - pose.translation()).norm() - person.radius_m - options.robot_radius_m));
    if (c <= 0.0) {
      out.collided = true;
      out.collision_speed_mps = std::abs(velocity.v_mps);
      hit_object = q.object;
      if (q.object >= 0) {
        out.collision_object = world.objects[q.object].name;
        out.collision_kind = ToString(world.objects[q.object].kind);
      }
      return true;
    }
    if ((world.goal.translation() - pose.translation()).norm() <= options.success_radius_m) {
      out.success = true;
      return true;
    }
    if (t >= t_end) {
      out.timed_out = true;
      return true;
    }
    return false;
  };

  ClosedLoopResult::Timing& tm = result.timing;
  Clock::time_point tic = Clock::now();
  set_off_people(t, pose);
  bool done = judge();
  while (!done) {
    // ---- Events at t ----
    const bool robot_input = scan_s.Due(t) || depth_s.Due(t) || control_s.Due(t);
    if (pose_s.Due(t) || (robot_input && options.pose_at_robot_inputs)) {
      tm.motion_s += Since(tic);
      for (const std::string& name : pose_streams) obs.OnPose(name, {t, pose});
      if (pose_s.Due(t)) pose_s.Advance();
      tm.observers_s += Since(tic);
    }
    if (odom_s.Due(t)) {
      tm.motion_s += Since(tic);
      for (size_t i = 0; i < odom_streams.size(); ++i) {
        const io::OdometryRecord r =
            odom_sims[i].Step(t, pose, velocity.v_mps, velocity.omega_radps, odom_rngs[i]);
        if (i == 0) odometry_twist = plan::Velocity{r.v_mps, r.omega_radps};
        obs.OnOdometry(odom_streams[i], r);
      }
      odom_s.Advance();
      tm.observers_s += Since(tic);
    }
    if (scan_s.Due(t)) {
      tm.motion_s += Since(tic);
      const Isometry3 T_world_laser = pose.to3d() * T_base_laser;
      const io::ScanRecord scan = RenderScan(world, t, T_world_laser, options.scan, scan_rng);
      tm.render_scan_s += Since(tic);
      obs.OnScan(laser, scan);
      tm.observers_s += Since(tic);
      // The robot: camera_scan / fused_scan on the scan's beams, the LiDAR layer (pose: the
      // truth, standing in for localisation). Control ticks run on their own clock below.
      const pipeline::ScanTick tick = robot.OnScan(scan, T_base_laser, pose, velocity, /*plan_now=*/false);
      tm.costmap_s += Since(tic);
      if (options.predict_people) {
        obs.OnTracks(tick.tracks);
        tm.observers_s += Since(tic);
      }
      ++result.scans;
      scan_s.Advance();
    }
    if (depth_s.Due(t)) {
      tm.motion_s += Since(tic);
      // Every camera's frame of this instant, rendered and prepared by the robot's pipeline
      // (projection, costmap evidence: RobotPipeline::PrepareDepth), the other cameras' on the
      // second thread (render_depth_ahead) while camera 0's is done here; committed into the
      // costmap here in camera order, as AddDepth in that order would. Each camera draws only
      // from its own generator, so nothing depends on which thread did what.
      using Prepared = pipeline::RobotPipeline::PreparedDepth;
      std::vector<std::optional<Prepared>> prepared(cameras.size());
      auto render = [&](size_t i) {
        DepthSensor& cam = cameras[i];
        depth_images[i] = RenderDepth(world, t, cam.render_rays, pose.to3d() * cam.T_base_cam, cam.depth_scale,
                                      depth_noise, cam.rng);
      };
      auto prepare = [&](size_t i) {
        if (cameras[i].pipeline_index)
          prepared[i] = robot.PrepareDepth(*cameras[i].pipeline_index, t, DepthMat(depth_images[i]), pose);
      };
      // Declared after what their tasks use: destroyed (and waited for) first.
      std::vector<std::unique_ptr<tbb::task_group>> ahead;
      if (options.render_depth_ahead)
        for (size_t i = 1; i < cameras.size(); ++i) {
          ahead.push_back(std::make_unique<tbb::task_group>());
          ahead.back()->run([&render, &prepare, i] {
            render(i);
            prepare(i);
          });
        }
      for (size_t i = 0; i < cameras.size(); ++i) {
        if (i == 0 || !options.render_depth_ahead) {
          render(i);
          tm.render_depth_s += Since(tic);
          prepare(i);
          tm.project_s += Since(tic);
        } else {
          ahead[i - 1]->wait();
          tm.render_depth_s += Since(tic);
        }
        obs.OnDepth(cameras[i].name, t, depth_images[i]);
        tm.observers_s += Since(tic);
      }
      // The robot's pipeline: the frames as they arrive, with the pose of their instant (one
      // costmap update, the cameras' points gathered side by side).
      std::vector<Prepared> frames;
      for (std::optional<Prepared>& p : prepared)
        if (p) frames.push_back(std::move(*p));
      robot.CommitDepth(std::move(frames));
      tm.project_s += Since(tic);
      ++result.depth_frames;
      depth_s.Advance();
    }
    if (control_s.Due(t)) {
      tm.motion_s += Since(tic);
      ControlTick tick;
      tick.t_ns = t;
      tick.pose_world = pose;
      tick.velocity = odom_streams.empty() ? velocity : odometry_twist.value_or(plan::Velocity{});
      if (options.controller == Controller::kConstantCommand) {
        command = options.constant_command;
        tick.state = "open_loop";
      } else if (const std::optional<plan::PlannerOutput> po_out = robot.Plan(t, pose, tick.velocity)) {
        const plan::PlannerOutput& po = *po_out;
        command = po.command;
        const bool recovering = po.state == plan::NavState::kRecoveryRotate || po.state == plan::NavState::kRecoveryBackoff;
        const bool was_recovering =
            last_state == plan::NavState::kRecoveryRotate || last_state == plan::NavState::kRecoveryBackoff;
        if (recovering && !was_recovering) ++out.recoveries;
        if (po.state == plan::NavState::kFailed) out.planner_failed = true;
        last_state = po.state;
        tick.state = plan::ToString(po.state);
        tick.event = po.event;
      } else {
        command = {};  // no costmap yet (before the first scan): stand
        tick.state = "waiting";
      }
      tick.command = command;
      tm.plan_s += Since(tic);
      obs.OnCommand({t, command.v_mps, command.omega_radps});
      obs.OnControl(tick);
      ++result.control_ticks;
      control_s.Advance();
      tm.observers_s += Since(tic);
    }

    // ---- Motion to the next instant ----
    TimeNs t_next = std::min({t + max_step, t_end, pose_s.Next(), odom_s.Next(), scan_s.Next(), depth_s.Next(),
                              control_s.Next()});
    FUSION_CHECK(t_next > t, "closed loop: time must advance");
    const double dt = NsToSeconds(t_next - t);
    velocity = internal::TrackCommand(velocity, command, a_v, a_w, dt);
    const Pose2 next = plan::ArcPose(pose, velocity, dt);
    out.path_length_m += (next.translation() - pose.translation()).norm();
    pose = {next.x, next.y, WrapAngle(next.theta)};
    t = t_next;
    if (out.first_motion_s < 0.0 &&
        (std::abs(velocity.v_mps) > kMovingSpeed || std::abs(velocity.omega_radps) > kMovingSpeed))
      out.first_motion_s = NsToSeconds(t);
    result.trajectory.push_back({t, pose});
    states.push_back({t, pose, velocity.v_mps, velocity.omega_radps});
    set_off_people(t, pose);
    done = judge();
  }

  tm.motion_s += Since(tic);
  // A contact with a person: could one held command still have avoided it once they set off?
  for (const Person& person : world.people) {
    if (!out.collided || hit_object < 0 || person.object != hit_object || polygon_robot) continue;
    // A person hit before they set off was standing: no set-off to escape (the report's -1).
    out.person_set_off_s = person.start_time_s <= NsToSeconds(t) ? person.start_time_s : -1.0;
    EscapeLimits lim;
    lim.v_min_mps = std::min(nav_options.dwa.v_min_mps, nav_options.dwa.prediction.evasion_v_min_mps);
    lim.v_max_mps = nav_options.dwa.v_max_mps;
    lim.omega_max_radps = nav_options.dwa.omega_max_radps;
    lim.accel_v_mps2 = a_v;
    lim.accel_omega_radps2 = a_w;
    out.escape_deadline_s = LatestEscapeS(clearance, options.robot_radius_m, states, t, lim);
  }
  out.time_s = NsToSeconds(t);
  out.final_goal_distance_m = (world.goal.translation() - pose.translation()).norm();
  out.planner_state = options.controller == Controller::kConstantCommand ? "open_loop" : plan::ToString(robot.navigator()->state());
  result.global_path = robot.navigator()->path().points_map;
  // A run that ended before the first scan (success at the start, a timeout shorter than a scan
  // period) still has the robot's costmap: empty, where it stood.
  if (!robot.costmap()) robot.StartCostmap(pose);
  result.costmap.emplace(*robot.costmap());
  result.world = world;
  out.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  out.realtime_factor = out.wall_time_s > 0.0 ? out.time_s / out.wall_time_s : 0.0;
  return result;
}

}  // namespace fusion::sim
