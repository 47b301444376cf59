// fusion-sim's closed-loop command line itself, both forms of the contract:
//   fusion-sim --world WORLD.yaml --out OUT [--planner fused|lidar] [--seed N]
//   fusion-sim --map MAP.yaml --start X,Y,THETA --goal X,Y --out OUT [...]
// against what happened in the (known) world: reaching the goal, driving into a wall, a blocked
// corridor, and bad input. Runs are short and use cheap depth (--depth-decimation 8).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <regex>
#include <sstream>
#include <string>

#include "common/test_paths.hpp"
#include "fusion/io/streams.hpp"

namespace fusion::sim {
namespace {

namespace fs = std::filesystem;
using fusion::test::RunCommand;
using fusion::test::ScratchDir;
using fusion::test::ToolPath;

std::string ReadFile(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void WriteFile(const fs::path& p, const std::string& text) {
  std::ofstream out(p);
  out << text;
}

// result.json as key -> raw value text (a flat object of numbers, booleans and strings).
std::map<std::string, std::string> ReadResult(const fs::path& out) {
  const std::string text = ReadFile(out / "result.json");
  std::map<std::string, std::string> kv;
  const std::regex entry("\"([a-z_]+)\"\\s*:\\s*(\"[^\"]*\"|[^,}\\s]+)");
  for (auto it = std::sregex_iterator(text.begin(), text.end(), entry); it != std::sregex_iterator(); ++it)
    kv[(*it)[1]] = (*it)[2];
  return kv;
}

bool IsBool(const std::string& v) { return v == "true" || v == "false"; }
double Number(const std::string& v) {
  size_t used = 0;
  const double x = std::stod(v, &used);
  EXPECT_EQ(used, v.size()) << v;
  return x;
}

// A corridor 3 m wide (inner faces at y = +-1.5) from x = 0 to x = length, the paper's robot
// at (1, 0) facing +x; `extra` is appended to the YAML (e.g. a box).
std::string CorridorWorld(double length_m, double goal_x, double goal_y, const std::string& extra = "") {
  std::ostringstream s;
  s << "rig: paper_robot\n"
    << "start: [1.0, 0.0, 0]\n"
    << "goal: [" << goal_x << ", " << goal_y << ", 0]\n"
    << "walls:\n"
    << "  - {from: [0, -1.55], to: [" << length_m << ", -1.55], thickness: 0.1, height: 2.5, name: wall_south}\n"
    << "  - {from: [0, 1.55], to: [" << length_m << ", 1.55], thickness: 0.1, height: 2.5, name: wall_north}\n"
    << "  - {from: [-0.05, -1.6], to: [-0.05, 1.6], thickness: 0.1, height: 2.5, name: wall_west}\n"
    << "  - {from: [" << length_m + 0.05 << ", -1.6], to: [" << length_m + 0.05
    << ", 1.6], thickness: 0.1, height: 2.5, name: wall_east}\n"
    << extra;
  return s.str();
}

std::string Sim(const std::string& args) { return ToolPath("fusion-sim").string() + " --quiet --depth-decimation 8 " + args; }

// fusion-sim ARGS --out OUT: true when it exited 0 (else the failure shows its output).
bool RunSimTo(const std::string& args, const fs::path& out) {
  std::string log;
  const int code = RunCommand(Sim(args + " --out " + out.string()), &log);
  EXPECT_EQ(code, 0) << log;
  return code == 0;
}

TEST(FusionSimCli, WorldFormReachesTheGoalAndWritesTheContract) {
  const fs::path dir = ScratchDir();
  WriteFile(dir / "corridor.yaml", CorridorWorld(6.0, 3.5, 0.0));
  const fs::path out = dir / "run";
  ASSERT_TRUE(RunSimTo("--world " + (dir / "corridor.yaml").string() + " --planner fused --seed 3", out));
  // result.json: exactly the contract's six keys, with their types.
  const auto r = ReadResult(out);
  const std::vector<std::string> keys = {"success", "collided", "timed_out", "time_s", "path_length_m", "min_clearance_m"};
  ASSERT_EQ(r.size(), keys.size()) << ReadFile(out / "result.json");
  for (const std::string& k : keys) ASSERT_TRUE(r.count(k)) << k;
  for (const char* k : {"success", "collided", "timed_out"}) EXPECT_TRUE(IsBool(r.at(k))) << k;
  EXPECT_EQ(r.at("success"), "true");
  EXPECT_EQ(r.at("collided"), "false");
  EXPECT_EQ(r.at("timed_out"), "false");
  // 2.5 m straight ahead less the 0.3 m success radius, at <= 0.5 m/s after a 1 s ramp.
  EXPECT_GT(Number(r.at("path_length_m")), 2.1);
  EXPECT_LT(Number(r.at("path_length_m")), 2.8);
  EXPECT_GT(Number(r.at("time_s")), 2.2 / 0.5);
  // The nearest obstacle is the west wall behind the start (face at x = 0, the disc of 0.25 m
  // centred at x = 1): 0.75 m, unless the robot backed towards it; the side walls are 1.25 m away.
  EXPECT_GT(Number(r.at("min_clearance_m")), 0.7);
  EXPECT_LE(Number(r.at("min_clearance_m")), 0.75 + 1e-6);
  // The log directory of the contract.
  for (const char* f :
       {"rig.yaml", "cam_left/data.csv", "cam_right/data.csv", "laser/data.csv", "pose/data.csv",
        "odom/data.csv", "cmd_vel/data.csv", "map/map.yaml", "world_map/map.yaml", "run.png"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  EXPECT_FALSE(fs::is_empty(out / "cam_left" / "data"));
  // planner_events.csv: the header, the first state at t = 0 at the start pose, and no failure
  // on the way.
  const std::string events = ReadFile(out / "planner_events.csv");
  EXPECT_EQ(events.rfind("#t [s],x [m],y [m],theta [rad],state,event\n", 0), 0u) << events;
  const std::size_t first_row = events.find('\n') + 1;
  EXPECT_EQ(events.compare(first_row, 18, "0.000,1.000,0.000,"), 0) << events;
  EXPECT_EQ(events.find("failed"), std::string::npos) << events;
}

// The log of a simulated run and its planner.yaml are everything the robot had: fusion-plan on
// them (the same RobotPipeline, fed from the files) sends the run's commands, row for row, to
// the last digit. The control: the same replay without the pipeline's sections of planner.yaml
// (projection, costmap, ...: the defaults instead of the simulated robot's) does not.
TEST(FusionSimCli, FusionPlanOnASimulatedLogWithItsPlannerYamlSendsTheRunsCommands) {
  const fs::path dir = ScratchDir();
  const fs::path sim = dir / "sim";
  ASSERT_TRUE(RunSimTo(
      "--world " + (fusion::test::SourceDir() / "datasets/worlds/people_corridor_crossing.yaml").string() +
          " --planner fused --prediction on --seed 3 --timeout 8",
      sim));
  auto plan = [&](const fs::path& config, const fs::path& out) {
    std::string log;
    const int code = RunCommand(ToolPath("fusion-plan").string() + " --quiet --log " + sim.string() +
                                    " --config " + config.string() + " --goal 16,0 --out " + out.string(),
                                &log);
    EXPECT_EQ(code, 0) << log;
    return ReadFile(out / "cmd_vel" / "data.csv");
  };
  // The robot's tracks are in the log (the contract's tracks stream, declared in rig.yaml): the
  // crossing person is a confirmed moving track walking across the corridor (y), none else moves.
  EXPECT_NE(ReadFile(sim / "rig.yaml").find("  tracks:\n    type: tracks\n"), std::string::npos);
  const std::vector<fusion::io::TrackRecord> tracks = fusion::io::ReadTrackStream(sim / "tracks");
  std::map<std::int64_t, int> moving_rows;
  for (const auto& t : tracks) {
    EXPECT_TRUE(t.confirmed);
    if (!t.moving) continue;
    ++moving_rows[t.id];
    EXPECT_GT(std::abs(t.vy_mps), 2.0 * std::abs(t.vx_mps)) << "track " << t.id << " at " << t.t_ns;
  }
  EXPECT_EQ(moving_rows.size(), 1u);
  const std::string logged = ReadFile(sim / "cmd_vel" / "data.csv");
  ASSERT_GT(std::count(logged.begin(), logged.end(), '\n'), 70);  // 8 s at 10 Hz
  EXPECT_EQ(plan(sim / "planner.yaml", dir / "plan"), logged);
  const std::string yaml = ReadFile(sim / "planner.yaml");
  const std::size_t own = yaml.find("\npipeline:\n");
  ASSERT_NE(own, std::string::npos);
  WriteFile(dir / "planner_only.yaml", yaml.substr(0, own + 1));
  EXPECT_NE(plan(dir / "planner_only.yaml", dir / "plan_defaults"), logged);
}

TEST(FusionSimCli, MapFormReachesTheGoal) {
  // A 6 m x 3 m room of 0.05 m cells: a border of occupied cells, free inside (P2 PGM: 0 is
  // occupied, 254 free with the map_server's default thresholds, negate 0).
  const fs::path dir = ScratchDir();
  constexpr int kW = 120, kH = 60;
  std::ostringstream pgm;
  pgm << "P2\n" << kW << " " << kH << "\n255\n";
  for (int r = 0; r < kH; ++r) {
    for (int c = 0; c < kW; ++c) pgm << ((r < 2 || r >= kH - 2 || c < 2 || c >= kW - 2) ? 0 : 254) << " ";
    pgm << "\n";
  }
  WriteFile(dir / "room.pgm", pgm.str());
  WriteFile(dir / "room.yaml",
            "image: room.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n");
  const fs::path out = dir / "run";
  ASSERT_TRUE(RunSimTo("--map " + (dir / "room.yaml").string() +
                       " --start 1,1.5,0 --goal 4,1.5 --planner lidar --robot-radius 0.25 --v-max 0.5 --timeout 30",
                       out));
  const auto r = ReadResult(out);
  EXPECT_EQ(r.at("success"), "true") << ReadFile(out / "result.json");
  EXPECT_EQ(r.at("collided"), "false");
  EXPECT_GT(Number(r.at("path_length_m")), 2.5);
  EXPECT_LT(Number(r.at("path_length_m")), 3.2);
  // The robot had no static map (no --known-map): the log has none either, and the world's
  // obstacles are in world_map/ (the truth).
  EXPECT_FALSE(fs::exists(out / "map"));
  EXPECT_TRUE(fs::exists(out / "world_map" / "map.yaml"));
  EXPECT_TRUE(fs::exists(out / "laser" / "data.csv"));
  // planner.yaml is what the robot ran: the judged disc of --robot-radius (it held the DWA's
  // default 0.2 m disc, which the run replaces).
  const std::string planner = ReadFile(out / "planner.yaml");
  EXPECT_NE(planner.find("  footprint:\n    radius_m: 0.25\n"), std::string::npos) << planner;
}

// The paper room's seed 7: the robot swings round a box it has marked at 0.5 m/s. With the
// paper's Va (braking from the sampled velocity at once) it arrives one control period deep in its
// braking distance and ends inside the DWA's 0.05 m contact margin of the box (true clearance
// 0.048 m; with the clearance read at the pose's cell, before the distance field was interpolated,
// it touched the box at 0.07 m/s); with the reaction delay (the default,
// DwaOptions::brake_after_control_period) it keeps about twice the margin.
TEST(FusionSimCli, TheReactionDelayKeepsThePaperRoomsSeed7OffTheBoxItMarked) {
  const fs::path dir = ScratchDir();
  const std::string world = "--world " +
                            (fusion::test::DatasetsDir() / "worlds" / "paper_room_10m.yaml").string() +
                            " --planner fused --prediction off --seed 7 --no-depth-log --timeout 12";
  ASSERT_TRUE(RunSimTo(world, dir / "delay"));
  const auto delay = ReadResult(dir / "delay");
  EXPECT_FALSE(fs::exists(dir / "delay" / "tracks")) << "no tracker without --prediction on";
  EXPECT_EQ(delay.at("collided"), "false");
  EXPECT_GT(Number(delay.at("min_clearance_m")), 0.08);
  std::string planner = ReadFile(dir / "delay" / "planner.yaml");
  const std::string key = "brake_after_control_period: true";
  ASSERT_NE(planner.find(key), std::string::npos) << planner;
  WriteFile(dir / "paper_va.yaml",
            planner.replace(planner.find(key), key.size(), "brake_after_control_period: false"));
  ASSERT_TRUE(RunSimTo(world + " --planner-config " + (dir / "paper_va.yaml").string(), dir / "paper_va"));
  const auto paper_va = ReadResult(dir / "paper_va");
  EXPECT_LT(Number(paper_va.at("min_clearance_m")), 0.05);
  EXPECT_LT(Number(paper_va.at("min_clearance_m")), Number(delay.at("min_clearance_m")) - 0.03);
}

TEST(FusionSimCli, DrivingIntoAWallReportsCollided) {
  const fs::path dir = ScratchDir();
  WriteFile(dir / "corridor.yaml", CorridorWorld(3.0, 2.5, 1.0));  // goal off the line driven
  const fs::path out = dir / "run";
  ASSERT_TRUE(RunSimTo("--world " + (dir / "corridor.yaml").string() +
                       " --planner lidar --no-depth-log --drive 0.5,0 --timeout 30", out));
  const auto r = ReadResult(out);
  EXPECT_EQ(r.at("collided"), "true");
  EXPECT_EQ(r.at("success"), "false");
  EXPECT_EQ(r.at("timed_out"), "false");
  EXPECT_EQ(Number(r.at("min_clearance_m")), 0.0);
  // The east wall's face is at x = 3: the disc touches it when the centre reaches 2.75.
  EXPECT_NEAR(Number(r.at("path_length_m")), 1.75, 0.5 * 0.01 + 1e-6);
}

// Issue 18 item 5: the per-stage wall seconds (profiling) only with --verbose; the outcome line always.
TEST(FusionSimCli, TheProfilingLineIsBehindVerbose) {
  const fs::path dir = ScratchDir();
  WriteFile(dir / "corridor.yaml", CorridorWorld(3.0, 2.5, 1.0));
  const std::string run = ToolPath("fusion-sim").string() + " --world " + (dir / "corridor.yaml").string() +
                          " --planner lidar --no-depth-log --drive 0.5,0 --timeout 30 --out ";
  std::string plain, verbose;
  ASSERT_EQ(RunCommand(run + (dir / "plain").string(), &plain), 0) << plain;
  ASSERT_EQ(RunCommand(run + (dir / "verbose").string() + " --verbose", &verbose), 0) << verbose;
  EXPECT_NE(plain.find("fusion-sim: collided with wall_east after "), std::string::npos) << plain;
  EXPECT_EQ(plain.find("wall seconds"), std::string::npos) << plain;
  EXPECT_NE(verbose.find("fusion-sim: collided with wall_east after "), std::string::npos) << verbose;
  EXPECT_NE(verbose.find("fusion-sim: wall seconds: render scan "), std::string::npos) << verbose;
}

TEST(FusionSimCli, BlockedCorridorReportsTimedOut) {
  const fs::path dir = ScratchDir();
  WriteFile(dir / "corridor.yaml",
            CorridorWorld(6.0, 5.0, 0.0, "boxes:\n  - {center: [3.0, 0.0], size: [0.4, 3.1], z: [0, 1.5], name: block}\n"));
  const fs::path out = dir / "run";
  ASSERT_TRUE(RunSimTo("--world " + (dir / "corridor.yaml").string() + " --planner lidar --no-depth-log --timeout 8", out));
  const auto r = ReadResult(out);
  EXPECT_EQ(r.at("timed_out"), "true");
  EXPECT_EQ(r.at("success"), "false");
  EXPECT_EQ(r.at("collided"), "false");
  EXPECT_DOUBLE_EQ(Number(r.at("time_s")), 8.0);
  // It never touched the block (its face at x = 2.8) nor the walls.
  EXPECT_GT(Number(r.at("min_clearance_m")), 0.0);
}

TEST(FusionSimCli, BadInputExitsWithTwoAndWritesNothing) {
  const fs::path dir = ScratchDir();
  const fs::path out = dir / "run";
  std::string log;
  // A misspelt key in the world file: the message names the file and the key.
  WriteFile(dir / "bad.yaml", CorridorWorld(6.0, 3.5, 0.0) + "chiars: []\n");
  EXPECT_EQ(RunCommand(Sim("--world " + (dir / "bad.yaml").string() + " --out " + out.string()), &log), 2) << log;
  EXPECT_NE(log.find("bad.yaml"), std::string::npos) << log;
  EXPECT_NE(log.find("chiars"), std::string::npos) << log;
  EXPECT_FALSE(fs::exists(out));
  // The map form without a start and goal, a malformed start, and a missing file.
  WriteFile(dir / "m.pgm", "P2\n4 4\n255\n254 254 254 254\n254 254 254 254\n254 254 254 254\n254 254 254 254\n");
  WriteFile(dir / "m.yaml", "image: m.pgm\nresolution: 0.05\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n");
  EXPECT_EQ(RunCommand(Sim("--map " + (dir / "m.yaml").string() + " --out " + out.string()), &log), 2) << log;
  EXPECT_EQ(RunCommand(Sim("--map " + (dir / "m.yaml").string() + " --start 1,x,0 --goal 1,1 --out " + out.string()), &log), 2)
      << log;
  EXPECT_NE(log.find("--start"), std::string::npos) << log;
  // A start heading in degrees (issue 18): refused with its value in radians, as fusion-plan's --goal.
  EXPECT_EQ(RunCommand(Sim("--map " + (dir / "m.yaml").string() +
                           " --start 0.1,0.1,90 --goal 0.15,0.1 --out " + out.string()),
                       &log),
            2)
      << log;
  EXPECT_NE(
      log.find("--start: '0.1,0.1,90': THETA 90 is beyond 2 pi: THETA is in radians (90 degrees is 1.5708)"),
      std::string::npos)
      << log;
  EXPECT_EQ(RunCommand(Sim("--world " + (dir / "missing.yaml").string() + " --out " + out.string()), &log), 2) << log;
  EXPECT_FALSE(fs::exists(out));
  // The fuzzer's (issue 20): a start on a wall (a world whose start was left out: (0, 0) is on the
  // west wall) made a run with no scan and no costmap, whose outputs dereferenced it (exit 1);
  // a robot height below the obstacle band's bottom named an internal struct, not the flag.
  std::string no_start = CorridorWorld(6.0, 3.5, 0.0);
  no_start.erase(no_start.find("start: "),
                 no_start.find('\n', no_start.find("start: ")) - no_start.find("start: ") + 1);
  WriteFile(dir / "no_start.yaml", no_start);
  EXPECT_EQ(RunCommand(Sim("--world " + (dir / "no_start.yaml").string() + " --out " + out.string()), &log),
            2)
      << log;
  EXPECT_NE(
      log.find("no_start.yaml: start: the start pose (0.000, 0.000) puts the robot's footprint on 'wall_"),
      std::string::npos)
      << log;
  EXPECT_EQ(std::count(log.begin(), log.end(), '\n'), 1) << log;
  EXPECT_FALSE(fs::exists(out));
  WriteFile(dir / "ok.yaml", CorridorWorld(6.0, 3.5, 0.0));
  EXPECT_EQ(RunCommand(
                Sim("--world " + (dir / "ok.yaml").string() + " --robot-height 1e-320 --out " + out.string()),
                &log),
            2)
      << log;
  EXPECT_NE(log.find("--robot-height (9.99989e-321 m) must be above the lowest obstacle point"),
            std::string::npos)
      << log;
  EXPECT_FALSE(fs::exists(out));
  // Runs that end before the first scan (a timeout of 1e-320 s, the fuzzer's; a goal at the start)
  // are runs: exit 0 with their result and the robot's (empty) costmap, not a bad_alloc.
  for (const std::string& args :
       {std::string(" --timeout 1e-320"), std::string(" --drive 0,0 --timeout 0.001")}) {
    fs::remove_all(out);
    EXPECT_EQ(
        RunCommand(Sim("--world " + (dir / "ok.yaml").string() + args + " --out " + out.string()), &log), 0)
        << args << ": " << log;
    EXPECT_EQ(ReadResult(out).at("timed_out"), "true") << args;
    EXPECT_TRUE(fs::exists(out / "costmap" / "fused.yaml")) << args;
    EXPECT_TRUE(fs::exists(out / "run.png")) << args;
  }
  WriteFile(dir / "at_goal.yaml", CorridorWorld(6.0, 1.0, 0.0));  // the goal is the start
  fs::remove_all(out);
  EXPECT_EQ(RunCommand(Sim("--world " + (dir / "at_goal.yaml").string() + " --out " + out.string()), &log), 0)
      << log;
  EXPECT_EQ(ReadResult(out).at("success"), "true");
  EXPECT_TRUE(fs::exists(out / "costmap" / "fused.yaml"));
}

// Issue 20: a world with a 1e9 m wall made the log's map a grid of 2e10 x 2 cells (an int
// overflow, then the allocation); a planner config with a control period of 1 ns or a look-ahead
// of 1e20 m ran the closed loop for ever. Each is bad input naming the file and key, at once.
TEST(FusionSimCli, HugeWorldsAndHangingPlannerOptionsExitTwo) {
  const fs::path dir = ScratchDir();
  const fs::path out = dir / "run";
  std::string log;
  WriteFile(dir / "huge.yaml",
            CorridorWorld(6.0, 3.5, 0.0) +
                "  - {from: [0, 3], to: [1e9, 3], thickness: 0.1, height: 2.5, name: wall_far}\n");
  EXPECT_EQ(RunCommand("ulimit -v 4000000 && " +
                           Sim("--world " + (dir / "huge.yaml").string() + " --out " + out.string()),
                       &log),
            2)
      << log;
  EXPECT_NE(log.find("huge.yaml: the obstacles span"), std::string::npos) << log;
  EXPECT_NE(log.find("more than the 1e+08 a map may have"), std::string::npos) << log;
  WriteFile(dir / "world.yaml", CorridorWorld(6.0, 3.5, 0.0));
  for (const std::string& config :
       {std::string("dwa: {control_period_s: 1e-9}\n"), std::string("navigator: {lookahead_m: 1e20}\n")}) {
    WriteFile(dir / "plan.yaml", config);
    EXPECT_EQ(
        RunCommand("timeout 60 " + Sim("--world " + (dir / "world.yaml").string() + " --planner-config " +
                                       (dir / "plan.yaml").string() + " --out " + out.string()),
                   &log),
        2)
        << log;
    EXPECT_NE(log.find("plan.yaml: " + config.substr(0, config.find(':'))), std::string::npos) << log;
  }
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace fusion::sim
