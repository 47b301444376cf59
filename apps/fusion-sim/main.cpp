// fusion-sim: the closed-loop simulator. A robot with the paper's rig (two D435 depth cameras and
// a 2D LiDAR) drives from the start to the goal of a world (or of a map_server map) with the
// plan module's navigator on the costmap built from its simulated sensors. Writes a log directory
// of the contract (../shared/contracts/log-format.md) with result.json and a figure.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "common/parse_args.hpp"
#include "calibration_cmds.hpp"
#include "fusion/core/error.hpp"
#include "fusion/core/progress.hpp"
#include "fusion/costmap/map_output.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/cli.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/map.hpp"
#include "fusion/pipeline/options_yaml.hpp"
#include "fusion/experiments/closed_loop.hpp"
#include "fusion/experiments/scenario.hpp"
#include "fusion/sim/sensors.hpp"

namespace fs = std::filesystem;
using namespace fusion;

namespace {

constexpr const char* kTool = "fusion-sim";

struct Args {
  std::string world, map, start, goal, out, planner, planner_config, drive, static_map, prediction = "on";
  std::uint64_t seed = 1;
  std::optional<double> robot_radius_m, robot_height_m, timeout_s;
  std::string robot;  // "" | "jackal"
  double v_max_mps = 0.5;
  double success_radius_m = 0.3;
  bool known_map = false, no_depth_log = false, quiet = false, verbose = false, overwrite = false;
  int depth_decimation = 4, depth_every = 1, png_level = 0;
};

// io::ParseNumberList with exactly n numbers, all finite (poses and commands).
std::vector<double> ParseNumbers(const std::string& text, size_t n, const std::string& option) {
  const std::vector<double> v = io::ParseNumberList(text, {n}, option);
  for (const double x : v)
    if (!std::isfinite(x)) throw InputError(option + " '" + text + "': numbers must be finite");
  return v;
}

// Forwards the run to the log writer and shows progress in simulated seconds.
class AppObserver : public sim::RunLogWriter {
 public:
  AppObserver(const fs::path& dir, const io::Rig& rig, const sim::RunLogOptions& options, Progress* progress)
      : RunLogWriter(dir, rig, options), progress_(progress) {}
  void OnControl(const sim::ControlTick& tick) override {
    progress_->Update(static_cast<size_t>(NsToSeconds(tick.t_ns)));
    if (!tick.event.empty() || tick.state != last_state_) {
      char row[160];
      std::snprintf(row, sizeof row, "%.3f,%.3f,%.3f,%.4f,%s,", NsToSeconds(tick.t_ns), tick.pose_world.x,
                    tick.pose_world.y, tick.pose_world.theta, tick.state.c_str());
      std::string event = tick.event;
      std::replace(event.begin(), event.end(), ',', ';');  // one CSV field
      events_ += row + event + "\n";
      last_state_ = tick.state;
    }
  }
  /// The navigator's state changes and events, CSV (what explains a failed run).
  std::string EventsCsv() const { return "#t [s],x [m],y [m],theta [rad],state,event\n" + events_; }

 private:
  Progress* progress_;
  std::string events_, last_state_;
};

int Run(const Args& a) {
  io::OutputOptions out_options;
  out_options.tool = kTool;
  out_options.inputs = {{"--world", a.world}, {"--map", a.map}, {"--planner-config", a.planner_config}};
  out_options.overwrite = a.overwrite;
  io::CheckOutputPath(a.out, out_options);  // before the run: an input is never replaced
  const bool map_form = !a.map.empty();
  if (map_form && (a.start.empty() || a.goal.empty())) throw InputError("--map needs --start X,Y,THETA and --goal X,Y");
  if (!map_form && (!a.start.empty() || !a.goal.empty()))
    throw InputError("--start and --goal belong to the --map form (a world file has its own start and goal)");
  if (map_form && !a.static_map.empty()) throw InputError("--static-map belongs to the --world form (use --known-map)");

  // ---- The world and what the robot knows ----
  sim::World world;
  std::optional<io::OccupancyGrid> static_map;
  io::OccupancyGrid log_map;
  double timeout_s = 100.0;
  std::optional<double> radius, height;
  std::string name;
  sim::StaticMapPolicy policy = sim::StaticMapPolicy::kNone;
  if (map_form) {
    const io::OccupancyGrid grid = io::ReadMap(a.map);
    world = sim::WorldFromMap(grid);
    world.rig = sim::PaperRobotRig();
    const io::PoseArg s = io::ParsePoseArg(a.start, "--start", /*theta_allowed=*/true);
    const io::PoseArg g = io::ParsePoseArg(a.goal, "--goal", /*theta_allowed=*/false);
    world.start = {s.x_m, s.y_m, WrapAngle(s.theta_rad)};
    world.goal = {g.x_m, g.y_m, 0.0};
    if (a.known_map) static_map = grid;
    log_map = grid;
    name = fs::path(a.map).stem().string();
  } else {
    sim::Scenario sc = sim::LoadScenario(a.world, a.seed);
    world = std::move(sc.world);
    if (world.rig.sensors.empty()) world.rig = sim::PaperRobotRig();
    timeout_s = sc.timeout_s;
    radius = sc.robot_radius_m;
    height = sc.robot_height_m;
    policy = sc.static_map;
    name = sc.name;
    if (a.known_map) policy = sim::StaticMapPolicy::kAll;
    if (!a.static_map.empty()) policy = sim::ParseStaticMapPolicy(a.static_map, "--static-map");
    // The log's map is the world's static obstacles, as a mapping run would have recorded them.
    try {
      log_map = sim::RasterizeWorld(world, 0);
    } catch (const Error& e) {
      throw Error(e.code(), a.world + ": " + e.what());  // the grid's size comes from the world file
    }
  }
  if (a.timeout_s) timeout_s = *a.timeout_s;
  if (a.robot_radius_m) radius = a.robot_radius_m;
  if (a.robot_height_m) height = a.robot_height_m;

  // ---- Options ----
  sim::ClosedLoopOptions o;
  if (!a.planner_config.empty()) {
    pipeline::RobotConfig defaults;
    defaults.navigator = o.navigator;
    defaults.tracking = o.tracking;
    defaults.projection = o.projection;
    defaults.costmap = o.costmap;
    defaults.distance = o.distance;
    defaults.local_window_m = o.local_window_m;
    const pipeline::RobotConfig config = pipeline::ReadRobotConfig(a.planner_config, defaults);
    // The simulated robot's own stay its own: the height band from its height, the cloud stride
    // from --depth-decimation, a rolling window that holds the goal
    // (ClosedLoopOptions::RobotPipelineOptions).
    o.navigator = config.navigator;
    o.tracking = config.tracking;
    o.projection = config.projection;
    o.costmap = config.costmap;
    o.distance = config.distance;
    o.local_window_m = config.local_window_m;
  }
  std::string planner = a.planner.empty() ? (map_form ? "lidar" : "fused") : a.planner;
  if (planner == "fused") {
    o.planner = sim::PlannerMode::kFused;
  } else if (planner == "lidar") {
    o.planner = sim::PlannerMode::kLidar;
  } else {
    throw InputError("--planner must be fused or lidar, got '" + planner + "'");
  }
  if (a.prediction != "on" && a.prediction != "off")
    throw InputError("--prediction must be on or off, got '" + a.prediction + "'");
  o.predict_people = a.prediction == "on";
  if (!a.drive.empty()) {
    const auto d = ParseNumbers(a.drive, 2, "--drive");
    o.controller = sim::Controller::kConstantCommand;
    o.constant_command = {d[0], d[1]};
  }
  o.navigator.dwa.v_max_mps = a.v_max_mps;
  o.robot_radius_m = radius.value_or(0.25);
  if (a.robot == "jackal") {
    if (a.robot_radius_m) throw InputError("--robot jackal and --robot-radius exclude each other");
    o.robot_polygon_m = sim::JackalFootprint();
    o.robot_radius_m = o.RobotFootprint().CircumscribedRadius();
  } else if (!a.robot.empty() && a.robot != "disc") {
    throw InputError("--robot must be disc or jackal, got '" + a.robot + "'");
  }
  o.robot_height_m = height.value_or(1.0);
  // The robot's height is the top of its obstacle band: it must lie above the band's bottom.
  if (!(o.robot_height_m > o.projection.min_height_m)) {
    char why[160];
    std::snprintf(why, sizeof why,
                  " (%g m) must be above the lowest obstacle point, projection.min_height_m (%g m)",
                  o.robot_height_m, o.projection.min_height_m);
    throw InputError((a.robot_height_m ? std::string("--robot-height") : a.world + ": robot.height") + why);
  }
  o.timeout_s = timeout_s;
  o.success_radius_m = a.success_radius_m;
  o.seed = a.seed;
  o.render_depth = !(a.no_depth_log && o.planner == sim::PlannerMode::kLidar);
  if (!map_form && policy != sim::StaticMapPolicy::kNone) {
    std::vector<sim::ObjectKind> kinds = {sim::ObjectKind::kWall};
    if (policy == sim::StaticMapPolicy::kAll)
      kinds = {sim::ObjectKind::kWall, sim::ObjectKind::kPolygon, sim::ObjectKind::kBox, sim::ObjectKind::kCylinder,
               sim::ObjectKind::kChair, sim::ObjectKind::kTable, sim::ObjectKind::kMapCell};
    bool any = false;
    for (const auto& obj : world.objects)
      for (const auto k : kinds) any = any || obj.kind == k;
    if (any) static_map = sim::StaticMapOf(world, kinds, o.costmap.resolution_m);
  }
  o.static_map = static_map;
  o.depth_decimation = a.depth_decimation;
  o.Validate();
  // A start on an obstacle, named by what the user wrote: the flag (--map form) or the world's start.
  if (const std::optional<std::string> why = sim::StartPoseContact(world, o))
    throw InputError((map_form ? "--start " + a.start : a.world + ": start") + ": " + *why);
  const pipeline::PipelineOptions robot =
      o.RobotPipelineOptions(world);  // what the robot runs (planner.yaml)
  sim::RunLogOptions log_options;
  log_options.write_depth = !a.no_depth_log;
  log_options.depth_every = a.depth_every;
  log_options.png_compression_level = a.png_level;
  log_options.write_tracks = o.predict_people;
  log_options.Validate();

  // ---- Run ----
  io::OutputDir out(a.out, out_options);
  Progress progress(std::string(kTool) + ": simulated seconds", static_cast<size_t>(std::ceil(o.timeout_s)),
                    Progress::StderrIsTerminal() && !a.quiet);
  AppObserver observer(out.path(), sim::DecimateDepthSensors(world.rig, o.depth_decimation), log_options, &progress);
  const sim::ClosedLoopResult result = sim::RunClosedLoop(world, o, &observer);
  observer.Close();
  progress.Finish();

  const sim::RunOutcome& r = result.outcome;
  // map/: the static map the robot had (none: no map/), so that a replay of the log with
  // planner.yaml is the robot's run; world_map/: every static obstacle of the world (the truth).
  if (o.static_map) {
    fs::create_directories(out.path() / "map");
    io::WriteMap(out.path() / "map" / "map.yaml", *o.static_map);
  }
  fs::create_directories(out.path() / "world_map");
  io::WriteMap(out.path() / "world_map" / "map.yaml", log_map);
  costmap::WriteLayerMaps(*result.costmap, out.path() / "costmap");
  io::WriteTextFile(out.path() / "planner.yaml", pipeline::RobotConfigToYaml(robot));
  io::WriteTextFile(out.path() / "result.json", sim::RunOutcomeToJson(r, o.clearance_range_m));
  io::WriteTextFile(out.path() / "details.json", sim::RunOutcomeToJson(r, o.clearance_range_m, true));
  io::WriteTextFile(out.path() / "planner_events.csv", observer.EventsCsv());
  sim::RunFigureOptions fo;
  fo.robot_radius_m = o.robot_radius_m;
  fo.robot_polygon_m = o.robot_polygon_m;
  fo.robot_height_m = o.robot_height_m;
  std::ostringstream title;
  title.setf(std::ios::fixed);
  title.precision(2);
  title << name << "  planner=" << r.planner << " seed=" << a.seed << "  "
        << (r.success ? "SUCCESS" : r.collided ? "COLLISION (" + r.collision_object + ")" : "TIMEOUT") << "  t=" << r.time_s
        << " s  path=" << r.path_length_m << " m  min clearance=" << (std::isfinite(r.min_clearance_m) ? r.min_clearance_m : o.clearance_range_m) << " m";
  io::WritePng(out.path() / "run.png",
               sim::RenderRunFigure(result.world, result, o.success_radius_m, fo, title.str()));
  out.Commit();

  if (!a.quiet) {
    std::cout << kTool << ": " << (r.success ? "success" : r.collided ? "collided with " + r.collision_object : "timed out")
              << " after " << r.time_s << " s, path " << r.path_length_m << " m, min clearance "
              << (std::isfinite(r.min_clearance_m) ? r.min_clearance_m : o.clearance_range_m) << " m ("
              << r.realtime_factor << "x real time) -> " << a.out << "\n";
  }
  if (a.verbose && !a.quiet) {  // where the wall time went (profiling, not a result)
    const auto& tm = result.timing;
    std::cout << kTool << ": wall seconds: render scan " << tm.render_scan_s << ", render depth " << tm.render_depth_s
              << ", project " << tm.project_s << ", costmap " << tm.costmap_s << ", plan " << tm.plan_s << ", log "
              << tm.observers_s << ", motion+judge " << tm.motion_s << "\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  CLI::App app{"fusion-sim: closed-loop simulation of the paper's robot (depth cameras + LiDAR -> layered costmap -> "
               "DWA navigator) in a world or a map; writes a log directory with result.json and run.png"};
  auto* world_opt = app.add_option("--world", a.world, "world or scenario YAML (datasets/worlds/)")->check(fusion::apps::ExistingFile());
  auto* map_opt = app.add_option("--map", a.map, "map_server map.yaml: occupied cells become 2 m obstacles")->check(fusion::apps::ExistingFile());
  world_opt->excludes(map_opt);
  app.add_option("--start", a.start,
                 "--map form: start pose X,Y or X,Y,THETA (metres, map frame; THETA in radians, beyond 2 pi "
                 "refused as degrees)");
  app.add_option("--goal", a.goal, "--map form: goal X,Y (metres, map frame)");
  app.add_option("--out", a.out, "output log directory (written atomically; required; an existing one is replaced only when it is an earlier fusion-sim output, see --overwrite)");
  app.add_option("--planner", a.planner, "fused (static + LiDAR + camera layers; default with --world) or lidar "
                                         "(static + LiDAR; default with --map)");
  app.add_option("--seed", a.seed, "seed of the scenario's random placement and of every sensor's noise (default 1)");
  app.add_option("--robot-radius", a.robot_radius_m, "robot disc radius, m (default: the scenario's, else 0.25)")
      ->check(fusion::apps::InRange(0, 10, "m", true));
  app.add_option("--robot", a.robot,
                 "robot footprint: disc (default, --robot-radius) or jackal (0.508 x 0.430 m rectangle, planner and judge)");
  app.add_option("--robot-height", a.robot_height_m, "robot height, m: lower obstacles can be hit (default: the scenario's, else 1.0)")
      ->check(fusion::apps::InRange(0, 10, "m", true));
  app.add_option("--v-max", a.v_max_mps, "the planner's top speed, m/s (default 0.5)")
      ->check(fusion::apps::InRange(0, 10, "m/s", true));
  app.add_option("--timeout", a.timeout_s, "simulated seconds before the run counts as timed out, in (0, 3600] (default: the scenario's, else 100)")
      ->check(fusion::apps::InRange(0, 3600, "s", true));
  app.add_option("--success-radius", a.success_radius_m, "success when this close to the goal, m (default 0.3)")
      ->check(fusion::apps::InRange(0, 100, "m", true));
  app.add_flag("--known-map", a.known_map, "the robot's static layer holds the map (--map) or every static obstacle (--world); "
                                           "default: none with --map, the scenario's static_map with --world");
  app.add_option("--static-map", a.static_map, "--world form: none|walls|all overrides the scenario's static_map");
  app.add_option("--planner-config", a.planner_config,
                 "the robot's options YAML: the planner's sections dwa, global, oscillation, navigator, the "
                 "tracker's, tracking, and the pipeline's, pipeline, projection, costmap, distance "
                 "(fusion/pipeline/options_yaml.hpp; fusion-sim's planner.yaml is one); --v-max, the robot's "
                 "radius and height, --depth-decimation (the cloud stride) and --prediction override it")
      ->check(fusion::apps::ExistingFile());
  app.add_option("--depth-decimation", a.depth_decimation, "render the 848x480 depth cameras at 1/N resolution, same field of view "
                                                           "(default 4: 212x120; 1 = full resolution, ~8x slower with the log)")
      ->check(fusion::apps::InRange(1, 64, ""));
  app.add_option("--depth-every", a.depth_every, "write every N-th depth frame to the log (default 1: all of them)")
      ->check(fusion::apps::InRange(1, 1e6, ""));
  app.add_option("--png-level", a.png_level, "zlib level of the depth PNGs written: 0 (default: stored, rows unfiltered, as large "
                                             "as the raw frames and the fastest to write and replay) .. 9; -1: OpenCV's (level 1, "
                                             "~1.8x smaller, 2.5x slower to replay)")
      ->check(fusion::apps::InRange(-1, 9, ""));
  app.add_flag("--no-depth-log", a.no_depth_log, "write no depth streams; with --planner lidar the cameras are not rendered at all (fast benchmarks)");
  app.add_option("--drive", a.drive, "test hook: ignore the planner and send the constant command V,OMEGA (m/s, rad/s)");
  app.add_option("--prediction", a.prediction,
                 "on: people are tracked from the sensors and predicted in the planner; off: the paper's DWA, "
                 "every obstacle static")
      ->capture_default_str();
  app.add_flag("-q,--quiet", a.quiet, "no progress and no summary line");
  app.add_flag("-v,--verbose", a.verbose,
               "also print where the wall time went (render, project, costmap, plan, log)");
  app.add_flag("--overwrite", a.overwrite, "replace --out even when it is not an earlier fusion-sim output");
  app.footer(
      "Examples:\n"
      "  fusion-sim --world datasets/worlds/paper_corridor_10m.yaml --out /tmp/run --planner fused --seed 3\n"
      "  fusion-sim --map datasets/maps/depot.yaml --start 2,2,0 --goal 10,5 --out /tmp/depot --planner "
      "lidar \\\n"
      "             --robot-radius 0.25 --v-max 0.5 --timeout 100\n"
      "OUT: rig.yaml, cam_left/ cam_right/ (depth PNGs), laser/ (scan), pose/ (ground truth), odom/, "
      "cmd_vel/,\ntracks/ (with --prediction on: the robot's confirmed tracks after each scan, world frame), "
      "map/ (the static map the robot had; none without one), world_map/ (every static obstacle: the "
      "truth),\n"
      "costmap/ (the robot's layers at the end), planner.yaml (the robot's pipeline options: with "
      "fusion-plan\n"
      "--config OUT/planner.yaml on OUT the replay gives the run's commands), result.json {success, "
      "collided, timed_out, time_s,\n"
      "path_length_m, min_clearance_m}, details.json (the same plus what explains it), planner_events.csv "
      "(the\n"
      "navigator's state changes and events with the pose), run.png.\n"
      "Exit codes: 0 done (whatever the run's outcome), 2 bad input, 1 bug.\n"
      "Calibration sets: fusion-sim calibration-set --help, fusion-sim calibration-error --help");
  fusion::apps::CalibrationCommands calib;
  fusion::apps::AddCalibrationCommands(app, calib);
  if (const auto code = fusion::apps::ParseArgs(app, argc, argv, kTool)) return *code;
  return io::RunTool(kTool, [&] {
    if (calib.set->parsed()) return fusion::apps::RunCalibrationSetCommand(calib);
    if (calib.error->parsed()) return fusion::apps::RunCalibrationErrorCommand(calib);
    if (calib.lidar_set->parsed()) return fusion::apps::RunLidarCalibrationSetCommand(calib);
    if (a.out.empty()) throw InputError("--out is required (see --help)");
    if (a.world.empty() && a.map.empty()) throw InputError("give --world WORLD.yaml or --map MAP.yaml (see --help)");
    return Run(a);
  });
}
