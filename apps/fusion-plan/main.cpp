// fusion-plan: the paper's Dynamic Window Approach replayed open-loop on a log (issue 7). At each
// control tick the costmap is built from the log's data up to that instant, the logged pose and
// velocity are taken, and the navigator (global path + DWA) plans; the commands, per-tick terms,
// figures and a summary are written to OUT.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "common/parse_args.hpp"
#include "fusion/core/error.hpp"
#include "fusion/core/progress.hpp"
#include "fusion/core/time.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/cli.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/log.hpp"
#include "fusion/io/log_check.hpp"
#include "fusion/io/plot.hpp"
#include "fusion/io/streams.hpp"
#include "fusion/pipeline/log_replay.hpp"
#include "fusion/pipeline/options_yaml.hpp"
#include "fusion/plan/costmap_map.hpp"
#include "fusion/plan/navigator.hpp"

namespace fs = std::filesystem;
using namespace fusion;

namespace {

constexpr const char* kTool = "fusion-plan";
constexpr double kDiffV = 0.1;       // m/s: a command differs from the logged one by more than this
constexpr double kDiffOmega = 0.3;   // rad/s
constexpr int kTrajectoryEvery = 5;  // ticks between chosen trajectories drawn in the figure

struct Args {
  std::string log, goal, out, config, layers = "fused";
  double rate_hz = 10.0;
  bool quiet = false, overwrite = false, stationary = false;
};

// X,Y or X,Y,THETA (radians; a THETA beyond 2 pi, degrees written as radians, is refused).
Pose2 ParseGoal(const std::string& text) {
  const io::PoseArg g = io::ParsePoseArg(text, "--goal", /*theta_allowed=*/true);
  return {g.x_m, g.y_m, g.theta_rad};
}

// A replay tick and the logged command of its instant.
struct Tick : pipeline::LogReplay::Tick {
  std::optional<io::CmdVelRecord> logged;
};

std::string Num(double x) {
  if (!std::isfinite(x)) return x > 0 ? "inf" : (x < 0 ? "-inf" : "nan");
  std::ostringstream s;
  s << std::setprecision(6) << x;
  return s.str();
}
std::string JsonNum(double x) { return std::isfinite(x) ? Num(x) : "null"; }

// The figure: the planning grid (free white, unknown grey, obstacle black) on metric axes of the
// pose frame, the logged path, the last global path, every kTrajectoryEvery-th chosen DWA
// trajectory, the start and the goal; the legend lists all of them.
cv::Mat RenderFigure(const plan::GridView& grid, const costmap::Grid<costmap::CellState>& cells,
                     const std::vector<Tick>& ticks, const plan::GlobalPath& path, const Pose2& goal,
                     const std::string& frame, const std::string& title) {
  const cv::Vec3b kFreeCell(255, 255, 255), kUnknownCell(200, 200, 200), kObstacleCell(0, 0, 0);
  const cv::Scalar kLoggedPath(200, 90, 0), kGlobalPath(0, 170, 0), kTrajectory(0, 140, 255),
      kGoal(0, 0, 230), kStart(120, 0, 120);
  cv::Mat img(grid.height, grid.width, CV_8UC3);
  for (int row = 0; row < grid.height; ++row)
    for (int col = 0; col < grid.width; ++col) {
      const auto st = cells.at(col, row);
      img.at<cv::Vec3b>(grid.height - 1 - row, col) = st == costmap::CellState::kOccupied ? kObstacleCell
                                                      : st == costmap::CellState::kFree   ? kFreeCell
                                                                                          : kUnknownCell;
    }
  const double x0 = grid.origin_m.x(), y0 = grid.origin_m.y();
  const double x1 = x0 + grid.width * grid.resolution_m, y1 = y0 + grid.height * grid.resolution_m;
  const int height = std::clamp(static_cast<int>(910.0 * (y1 - y0) / (x1 - x0)) + 86, 400, 1000);
  io::Plot plot(1000, height, x0, x1, y0, y1, true);
  plot.Axes("x [m] (" + frame + ")", "y [m]", title);
  plot.Image(img, x0, x1, y0, y1);
  std::vector<cv::Point2d> line;
  for (const Vec2& p : path.points_map) line.push_back({p.x(), p.y()});
  const bool have_path = line.size() >= 2;
  if (have_path) plot.Polyline(line, false, kGlobalPath, 2);
  bool have_trajectory = false;
  for (size_t i = 0; i < ticks.size(); i += kTrajectoryEvery) {
    line.clear();
    for (const Pose2& p : ticks[i].out.dwa.best_trajectory) line.push_back({p.x, p.y});
    if (line.size() >= 2) plot.Polyline(line, false, kTrajectory, 1), have_trajectory = true;
  }
  line.clear();
  for (const Tick& t : ticks) line.push_back({t.pose.x, t.pose.y});
  if (line.size() >= 2) plot.Polyline(line, false, kLoggedPath, 2);
  plot.Dot(ticks.front().pose.x, ticks.front().pose.y, kStart, 5);
  plot.Dot(goal.x, goal.y, kGoal, 5);
  std::vector<io::Plot::LegendEntry> legend = {
      {"free", cv::Scalar(kFreeCell[0], kFreeCell[1], kFreeCell[2]), io::Plot::Mark::kPatch},
      {"unknown", cv::Scalar(kUnknownCell[0], kUnknownCell[1], kUnknownCell[2]), io::Plot::Mark::kPatch},
      {"obstacle", cv::Scalar(0, 0, 0), io::Plot::Mark::kPatch},
      {"logged path (the poses planned from)", kLoggedPath, io::Plot::Mark::kLine}};
  if (have_path) legend.push_back({"global path (last)", kGlobalPath, io::Plot::Mark::kLine});
  if (have_trajectory)
    legend.push_back({"chosen DWA trajectory, every " + std::to_string(kTrajectoryEvery) + "th tick",
                      kTrajectory, io::Plot::Mark::kLine});
  legend.push_back({"start", kStart, io::Plot::Mark::kDot});
  legend.push_back({"goal", kGoal, io::Plot::Mark::kDot});
  plot.Legend(legend, io::Plot::kOutsideRight);
  return plot.image();
}

std::string JsonText(std::string s) {
  std::string out;
  for (const char c : s) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  return out;
}

// Why the replay ended as it did, in words: the goal reached, the navigator's failure (its last
// failed event, and the global planner's reason when it found no path), or the log's end.
std::string WhyItEnded(const std::vector<Tick>& ticks, const plan::GlobalPath& path, const Pose2& goal) {
  const Tick& last = ticks.back();
  const double t0 = NsToSeconds(ticks.front().t_ns);
  char text[200];
  if (last.out.state == plan::NavState::kReached) {
    for (const Tick& t : ticks)
      if (t.out.state == plan::NavState::kReached) {
        std::snprintf(text, sizeof text, "goal reached at t = %.1f s", NsToSeconds(t.t_ns) - t0);
        return text;
      }
  }
  if (last.out.state == plan::NavState::kFailed) {
    // The global planner's reason when it has no path; beside it the navigator's failure that
    // the replay ended in (the first tick of its last failed stretch: a failed navigator retries).
    const Tick* first = &last;
    while (first != &ticks.front() && (first - 1)->out.state == plan::NavState::kFailed) --first;
    std::string event = first->out.event;
    if (event.rfind("failed: ", 0) == 0) event.erase(0, 8);
    if (path.found || path.failure.empty())
      return event.empty() ? std::string("the navigator failed") : event;
    const std::string said = " (" + path.failure + ")";  // the event names the planner's reason too
    if (const auto at = event.find(said); at != std::string::npos) event.erase(at, said.size());
    std::snprintf(text, sizeof text, " (the navigator failed at t = %.1f s",
                  first ? NsToSeconds(first->t_ns) - t0 : 0.0);
    return path.failure + text + (event.empty() ? std::string() : ": " + event) + ")";
  }
  std::snprintf(text, sizeof text, "the log ended %.2f m from the goal",
                (last.pose.translation() - goal.translation()).norm());
  return text;
}

// Planned vs logged (v, omega) over time: two panels, the DWA's command, the logged cmd_vel and
// the measured velocity (odometry, or the poses' finite difference).
cv::Mat RenderCommands(const std::vector<Tick>& ticks, bool have_logged) {
  const double t0 = NsToSeconds(ticks.front().t_ns);
  const double t1 = std::max(t0 + 1e-3, NsToSeconds(ticks.back().t_ns));
  const cv::Scalar kPlanned(0, 110, 230), kLogged(200, 90, 0), kMeasured(100, 100, 100), kStuck(0, 0, 200);
  std::vector<cv::Mat> rows;
  for (int k = 0; k < 2; ++k) {
    const auto planned = [&](const Tick& t) {
      return k == 0 ? t.out.command.v_mps : t.out.command.omega_radps;
    };
    const auto measured = [&](const Tick& t) { return k == 0 ? t.measured.v_mps : t.measured.omega_radps; };
    const auto logged = [&](const Tick& t) { return k == 0 ? t.logged->v_mps : t.logged->omega_radps; };
    double lo = 0.0, hi = 0.0;
    for (const Tick& t : ticks) {
      for (const double v : {planned(t), measured(t)})
        if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
      if (t.logged && std::isfinite(logged(t))) lo = std::min(lo, logged(t)), hi = std::max(hi, logged(t));
    }
    const double pad = std::max(0.05, 0.1 * (hi - lo));
    io::Plot plot(1000, 360, 0.0, t1 - t0, lo - pad, hi + pad, false);
    plot.Axes("t [s] since the log's first tick", k == 0 ? "v [m/s]" : "omega [rad/s]",
              k == 0 ? "linear velocity: planned (DWA) vs logged" : "angular velocity (counter-clockwise +)");
    plot.Line(0.0, 0.0, t1 - t0, 0.0, cv::Scalar(0, 0, 0));
    std::vector<cv::Point2d> p, m, l;
    for (const Tick& t : ticks) {
      const double x = NsToSeconds(t.t_ns) - t0;
      p.push_back({x, planned(t)});
      if (std::isfinite(measured(t))) m.push_back({x, measured(t)});
      if (t.logged) l.push_back({x, logged(t)});
    }
    plot.Polyline(m, false, kMeasured, 1);
    if (l.size() >= 2) plot.Polyline(l, false, kLogged, 2);
    plot.Polyline(p, false, kPlanned, 2);
    bool stuck = false;  // the DWA found no admissible velocity: the command brakes
    for (const Tick& t : ticks)
      if (t.out.dwa_ran && !t.out.dwa.found)
        plot.Cross(NsToSeconds(t.t_ns) - t0, planned(t), kStuck, 4), stuck = true;
    std::vector<io::Plot::LegendEntry> legend = {
        {"planned (fusion-plan's command)", kPlanned, io::Plot::Mark::kLine}};
    if (stuck) legend.push_back({"no admissible velocity: braking", kStuck, io::Plot::Mark::kCross});
    if (have_logged) legend.push_back({"logged cmd_vel", kLogged, io::Plot::Mark::kLine});
    legend.push_back({"measured (odometry or pose difference)", kMeasured, io::Plot::Mark::kLine});
    legend.push_back({"zero", cv::Scalar(0, 0, 0), io::Plot::Mark::kLine});
    plot.Legend(legend, io::Plot::kOutsideRight);
    rows.push_back(plot.image());
  }
  cv::Mat out;
  cv::vconcat(rows, out);
  return out;
}

io::OutputOptions OutputOptionsOf(const Args& a) {
  io::OutputOptions o;
  o.tool = kTool;
  o.inputs = {{"--log", a.log}, {"--config", a.config}};
  o.overwrite = a.overwrite;
  return o;
}

int Run(const Args& a) {
  io::CheckOutputPath(a.out, OutputOptionsOf(a));  // before the work: an input is never replaced
  // The range of dwa.control_period_s (DwaOptions::Validate), named by the flag the user wrote.
  if (!(a.rate_hz >= 1.0 / plan::DwaOptions::kMaxControlPeriodS &&
        a.rate_hz <= 1.0 / plan::DwaOptions::kMinControlPeriodS))
    throw InputError("--rate must be in [" + Num(1.0 / plan::DwaOptions::kMaxControlPeriodS) + ", " +
                     Num(1.0 / plan::DwaOptions::kMinControlPeriodS) + "] Hz");
  if (a.layers != "fused" && a.layers != "lidar") throw InputError("--layers: '" + a.layers + "' is not fused or lidar");
  const Pose2 goal = ParseGoal(a.goal);
  pipeline::RobotConfig config;
  if (!a.config.empty()) config = pipeline::ReadRobotConfig(a.config);
  plan::NavigatorOptions& options = config.navigator;
  // The dynamic window spans what the accelerations reach until the next tick.
  options.dwa.control_period_s = 1.0 / a.rate_hz;
  options.Validate();
  const plan::PlanLayers layers = a.layers == "fused" ? plan::PlanLayers::kFused : plan::PlanLayers::kLidar;

  const io::LogDir log = io::LogDir::Open(a.log);
  io::RequireNanosecondTimestamps(log);  // a stream in milliseconds is named, not met as "another clock"
  // The robot's own pipeline, fed by the log; planned on at each control tick (deterministic:
  // re-plans in the tick). The LiDAR-only robot is the same pipeline without the cameras.
  // Everything the file gives (fusion-sim's planner.yaml: the simulated robot's whole pipeline).
  config.navigator = options;
  pipeline::PipelineOptions robot_options = config;
  robot_options.background_replan = false;
  pipeline::LogReplayOptions replay_options;
  replay_options.depth = layers == plan::PlanLayers::kFused;
  replay_options.stationary = a.stationary;
  pipeline::LogReplay replay(log, robot_options, replay_options);
  // Reported at once, not replayed tick after tick with recoveries the logged robot never drove.
  if (const auto why = replay.WhyGoalIsNeverInCostmap(goal.translation()))
    throw UnsolvableError("--goal " + a.goal + ": " + *why);
  std::vector<io::CmdVelRecord> logged_cmd;
  if (log.HasStream("cmd_vel")) logged_cmd = io::ReadCmdVelStream(log.StreamDir("cmd_vel"));
  const std::vector<TimeNs> cmd_t = io::Timestamps(logged_cmd);

  const TimeNs period_ns = SecondsToNs(1.0 / a.rate_hz);
  if (replay.end_time() <= replay.start_time()) {
    throw UnsolvableError(a.log + ": the log's scans and depth frames span no time to plan over");
  }
  const std::size_t n_ticks = static_cast<std::size_t>((replay.end_time() - replay.start_time()) / period_ns) + 1;
  replay.robot().SetGoal(goal);
  Progress progress(std::string(kTool) + ": planning", n_ticks, !a.quiet && Progress::StderrIsTerminal());
  std::vector<Tick> ticks;
  ticks.reserve(n_ticks);
  for (std::size_t i = 0; i < n_ticks; ++i) {
    // The logged pose and velocity (odometry's twist, else the pose's finite difference).
    Tick tick{replay.PlanAt(replay.start_time() + static_cast<TimeNs>(i) * period_ns, period_ns),
              std::nullopt};
    if (const auto k = LatestNotNewer(cmd_t, tick.t_ns, 5 * period_ns)) tick.logged = logged_cmd[*k];
    ticks.push_back(std::move(tick));
    progress.Update(i + 1);
  }
  progress.Finish();

  io::OutputDir out(a.out, OutputOptionsOf(a));
  {
    io::StreamCsvWriter w(out.path() / "cmd_vel", io::kCmdVelHeader);
    for (const Tick& t : ticks) w.Write(io::CmdVelRecord{t.t_ns, t.out.command.v_mps, t.out.command.omega_radps});
    w.Close();
  }
  std::ostringstream csv;
  csv << "#timestamp [ns],x [m],y [m],theta [rad],v_measured [m/s],omega_measured [rad/s],state,"
         "v [m/s],omega [rad/s],heading,dist,vel,G,d_o [m],dis [m],admissible,samples,"
         "target_x [m],target_y [m],logged_v [m/s],logged_omega [rad/s],event\n";
  std::size_t no_admissible = 0, dwa_ticks = 0, compared = 0, differing = 0;
  double min_clearance = std::numeric_limits<double>::infinity(), sum_dv = 0.0, sum_dw = 0.0, max_dv = 0.0,
         max_dw = 0.0;
  std::vector<std::string> differing_times;
  for (const Tick& t : ticks) {
    const auto& d = t.out.dwa;
    csv << t.t_ns << ',' << Num(t.pose.x) << ',' << Num(t.pose.y) << ',' << Num(t.pose.theta) << ','
        << Num(t.measured.v_mps) << ',' << Num(t.measured.omega_radps) << ',' << plan::ToString(t.out.state) << ','
        << Num(t.out.command.v_mps) << ',' << Num(t.out.command.omega_radps) << ',';
    if (t.out.dwa_ran && d.found) {
      csv << Num(d.best.heading) << ',' << Num(d.best.dist) << ',' << Num(d.best.vel) << ',' << Num(d.best.G) << ','
          << Num(d.best.d_o_m) << ',' << Num(d.best.dis_m);
      min_clearance = std::min(min_clearance, d.best.d_o_m);
    } else {
      csv << "nan,nan,nan,nan,nan,nan";
    }
    csv << ',' << (t.out.dwa_ran ? d.admissible_count : 0) << ',' << (t.out.dwa_ran ? d.sample_count : 0) << ','
        << Num(t.out.target_map.x()) << ',' << Num(t.out.target_map.y()) << ',';
    if (t.logged) {
      csv << Num(t.logged->v_mps) << ',' << Num(t.logged->omega_radps);
      const double dv = std::abs(t.logged->v_mps - t.out.command.v_mps);
      const double dw = std::abs(t.logged->omega_radps - t.out.command.omega_radps);
      ++compared;
      sum_dv += dv;
      sum_dw += dw;
      max_dv = std::max(max_dv, dv);
      max_dw = std::max(max_dw, dw);
      if (dv > kDiffV || dw > kDiffOmega) {
        ++differing;
        if (differing_times.size() < 20) differing_times.push_back(Num(NsToSeconds(t.t_ns - ticks.front().t_ns)));
      }
    } else {
      csv << "nan,nan";
    }
    std::string event = t.out.event;
    std::replace(event.begin(), event.end(), ',', ';');
    csv << ',' << event << '\n';
    if (t.out.dwa_ran) {
      ++dwa_ticks;
      if (!d.found) ++no_admissible;
    }
  }
  io::WriteTextFile(out.path() / "plan.csv", csv.str());
  io::WriteTextFile(out.path() / "plan.yaml", pipeline::RobotConfigToYaml(config));

  const costmap::Grid<costmap::CellState> cells =
      layers == plan::PlanLayers::kFused ? replay.costmap().fused() : plan::FuseStaticAndLidar(replay.costmap());
  const plan::CostmapPlanningMap map = plan::MakePlanningMap(replay.costmap(), layers);
  const std::string why_ended = WhyItEnded(ticks, replay.robot().navigator()->path(), goal);
  const std::string frame = replay.stationary() ? "base_link of the standing robot"
                                                : std::string(replay.map_poses() ? "map" : "odom") +
                                                      " frame of '" + replay.pose_stream() + "'";
  io::WritePng(out.path() / "plan.png",
               RenderFigure(map.View(), cells, ticks, replay.robot().navigator()->path(), goal, frame,
                            a.layers + " layers: " + plan::ToString(ticks.back().out.state) + ", " +
                                why_ended.substr(0, why_ended.find(" ("))));
  io::WritePng(out.path() / "commands.png", RenderCommands(ticks, !logged_cmd.empty()));

  std::ostringstream js;
  js << "{\n  \"log\": \"" << a.log << "\",\n  \"layers\": \"" << a.layers
     << "\",\n  \"rate_hz\": " << Num(a.rate_hz) << ",\n  \"goal\": [" << Num(goal.x) << ", " << Num(goal.y)
     << ", " << Num(goal.theta) << "],\n  \"ticks\": " << ticks.size() << ",\n  \"dwa_ticks\": " << dwa_ticks
     << ",\n  \"ticks_without_admissible_velocity\": " << no_admissible
     << ",\n  \"smallest_predicted_clearance_m\": " << JsonNum(min_clearance) << ",\n  \"final_state\": \""
     << plan::ToString(ticks.back().out.state) << "\",\n  \"ended\": \"" << JsonText(why_ended)
     << "\",\n  \"pose_stream\": \"" << replay.pose_stream() << "\",\n  \"logged_cmd_vel\": ";
  if (compared == 0) {
    js << "null";
  } else {
    js << "{\"ticks_compared\": " << compared << ", \"ticks_differing\": " << differing
       << ", \"threshold_v_mps\": " << Num(kDiffV) << ", \"threshold_omega_radps\": " << Num(kDiffOmega)
       << ", \"mean_abs_dv_mps\": " << Num(sum_dv / compared) << ", \"max_abs_dv_mps\": " << Num(max_dv)
       << ", \"mean_abs_domega_radps\": " << Num(sum_dw / compared) << ", \"max_abs_domega_radps\": " << Num(max_dw)
       << ", \"first_differing_s\": [";
    for (size_t i = 0; i < differing_times.size(); ++i) js << (i ? ", " : "") << differing_times[i];
    js << "]}";
  }
  js << "\n}\n";
  io::WriteTextFile(out.path() / "summary.json", js.str());
  out.Commit();
  if (!a.quiet) {
    std::cerr << kTool << ": " << ticks.size() << " ticks, " << no_admissible
              << " without an admissible velocity, "
              << "final state " << plan::ToString(ticks.back().out.state) << " (" << why_ended << ") -> "
              << a.out << "\n";
  }
  // A goal the navigator gave up on is no plan to follow: exit 3 with the reason (the replay's
  // outputs stay, they show where it failed).
  if (ticks.back().out.state == plan::NavState::kFailed)
    throw UnsolvableError("--goal " + a.goal + ": cannot be reached: " + why_ended + " (the replay is in " +
                          a.out + ": plan.csv, plan.png)");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Replays a log open-loop through the paper's Dynamic Window Approach planner (global path + DWA):\n"
      "at each control tick the costmap is built from the log up to that instant and the logged pose\n"
      "and velocity are planned from. Writes OUT/cmd_vel/data.csv, OUT/plan.csv, OUT/plan.png,\n"
      "OUT/plan.yaml (the options used), OUT/commands.png (planned vs logged v and omega over time) and\n"
      "OUT/summary.json (with why the replay ended)."};
  Args a;
  app.add_option("--log", a.log, "log directory")->required();
  app.add_option("--goal", a.goal,
                 "goal X,Y or X,Y,THETA in the pose frame (metres, THETA in radians as every angle of the "
                 "project; beyond 2 pi it is refused as degrees)")
      ->required();
  app.add_option("--out", a.out, "output directory (written atomically; an existing one is replaced only when it is this tool's earlier output, see --overwrite)")->required();
  app.add_option("--config", a.config,
                 "the robot's options YAML: the planner's sections dwa, global, oscillation, navigator, the "
                 "tracker's, tracking, and the pipeline's, pipeline, projection, costmap, distance "
                 "(fusion/pipeline/options_yaml.hpp; fusion-sim's planner.yaml is one: with it and the sim's "
                 "log the replay is the simulated run's, command for command)");
  app.add_option("--layers", a.layers, "map to plan on: fused (static+LiDAR+camera) or lidar (static+LiDAR)")
      ->capture_default_str();
  app.add_option("--rate", a.rate_hz,
                 "control rate, Hz, in [0.1, 1000] (sets dwa.control_period_s = 1 / rate)")
      ->capture_default_str();
  app.add_flag(
      "--stationary", a.stationary,
      "a log without pose or odometry (a standing robot's laser bag): base_link at the origin throughout");
  app.add_flag("--quiet", a.quiet, "no progress or summary on stderr");
  app.add_flag("--overwrite", a.overwrite, "replace --out even when it is not an earlier fusion-plan output");
  app.footer(
      "Example:\n"
      "  fusion-plan --log out/demo/run --goal 10,5 --out out/plan --config out/demo/run/planner.yaml "
      "--layers "
      "lidar\n"
      "(out/demo/run: the log of scripts/demo.sh's closed-loop run; planner.yaml: the planner it ran.)\n"
      "A goal that the costmap can never hold (outside the static map, or never inside the rolling window "
      "around the logged poses) exits 3 at once. A navigator that failed tries again when the logged robot "
      "has moved or its map has grown (navigator.failed_retry_*). A replay that ends with the navigator "
      "failed "
      "(the goal on an obstacle, no path with the robot's clearance) exits 3 with the reason, its outputs "
      "written.");
  if (const auto code = fusion::apps::ParseArgs(app, argc, argv, kTool)) return *code;
  return io::RunTool(kTool, [&] { return Run(a); });
}
