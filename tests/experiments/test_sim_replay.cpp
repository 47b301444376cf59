// One robot pipeline (issue 14): a simulated run drives pipeline::RobotPipeline message by
// message; the replay of that run's log (pipeline::LogReplay, what fusion-plan and fusion-project
// run) drives the same pipeline from the files. Both must give the same commands, bit for bit,
// tick by tick, and end with the same costmap: the log holds everything the robot was given, and
// the replay feeds it exactly so.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <vector>

#include "common/test_paths.hpp"
#include "fusion/experiments/closed_loop.hpp"
#include "fusion/experiments/scenario.hpp"
#include "fusion/io/log.hpp"
#include "fusion/pipeline/log_replay.hpp"

namespace fusion::sim {
namespace {

namespace fs = std::filesystem;

// The run's control ticks as the robot saw them, and its log.
class Recorder : public RunLogWriter {
 public:
  using RunLogWriter::RunLogWriter;
  void OnControl(const ControlTick& tick) override { ticks.push_back(tick); }
  std::vector<ControlTick> ticks;
};

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

struct SimRun {
  ClosedLoopResult result;
  std::vector<ControlTick> ticks;
  ClosedLoopOptions options;
  World world;
};

SimRun Simulate(const fs::path& log_dir, const std::string& scenario, std::uint64_t seed, PlannerMode mode,
             double timeout_s, bool pose_at_robot_inputs = true) {
  Scenario sc = LoadScenario(test::DatasetsDir() / "worlds" / (scenario + ".yaml"), seed);
  SimRun run;
  run.world = sc.world;
  ClosedLoopOptions& o = run.options;
  o.planner = mode;
  o.seed = seed;
  o.timeout_s = timeout_s;
  o.robot_radius_m = sc.robot_radius_m.value_or(0.25);
  o.depth_decimation = 8;  // 106 x 60: a fast run; the replay reads the PNGs as rendered
  o.pose_at_robot_inputs = pose_at_robot_inputs;
  o.static_map = StaticMapOf(run.world, {ObjectKind::kWall}, o.costmap.resolution_m);
  Recorder log(log_dir, DecimateDepthSensors(run.world.rig, o.depth_decimation), RunLogOptions{});
  run.result = RunClosedLoop(run.world, o, &log);
  log.Close();
  run.ticks = log.ticks;
  return run;
}

struct Comparison {
  std::size_t ticks = 0, same = 0, moving = 0;
  std::size_t first_differing = 0;  // index of the first differing tick (ticks when none)
  std::size_t differing_cells = 0;
};

Comparison Replay(const fs::path& log_dir, const SimRun& run) {
  const io::LogDir log = io::LogDir::Open(log_dir);
  pipeline::LogReplayOptions ro;
  ro.depth = run.options.planner == PlannerMode::kFused;
  pipeline::LogReplay replay(log, run.options.RobotPipelineOptions(run.world), ro, run.options.static_map);
  replay.robot().SetGoal(run.world.goal);
  const TimeNs period = SecondsToNs(run.options.navigator.dwa.control_period_s);
  Comparison c;
  c.ticks = run.ticks.size();
  c.first_differing = c.ticks;
  for (std::size_t i = 0; i < run.ticks.size(); ++i) {
    const ControlTick& sim = run.ticks[i];
    const pipeline::LogReplay::Tick tick = replay.PlanAt(sim.t_ns, period);
    const bool same = SameBits(tick.out.command.v_mps, sim.command.v_mps) &&
                      SameBits(tick.out.command.omega_radps, sim.command.omega_radps) &&
                      plan::ToString(tick.out.state) == sim.state;
    if (same) ++c.same;
    if (!same && c.first_differing == c.ticks) c.first_differing = i;
    if (sim.command.v_mps != 0.0 || sim.command.omega_radps != 0.0) ++c.moving;
  }
  // The robot's costmap at the end of the run against the replay's after the same messages
  // (the scans after the last control tick too).
  replay.AdvanceToEnd();
  const costmap::LayeredCostmap& a = *run.result.costmap;
  const costmap::LayeredCostmap& b = replay.costmap();
  EXPECT_EQ(a.geometry().width, b.geometry().width);
  EXPECT_EQ(a.geometry().height, b.geometry().height);
  if (a.geometry().width == b.geometry().width && a.geometry().height == b.geometry().height) {
    for (std::size_t i = 0; i < a.lidar().log_odds_centi.cells.size(); ++i)
      if (a.lidar().log_odds_centi.cells[i] != b.lidar().log_odds_centi.cells[i] ||
          a.camera().log_odds_centi.cells[i] != b.camera().log_odds_centi.cells[i])
        ++c.differing_cells;
  }
  return c;
}

TEST(SimReplay, TheFusedRobotWithPeopleGivesTheSameCommandsBitForBitFromItsLog) {
  const fs::path dir = test::ScratchDir();
  // Two people cross the corridor; the tracker, the prediction and the camera layer all act.
  const SimRun run = Simulate(dir / "log", "people_corridor_crossing", 3, PlannerMode::kFused, 16.0);
  ASSERT_GT(run.ticks.size(), 100u);
  ASSERT_GT(run.result.outcome.path_length_m, 3.0);  // the robot drove: the commands matter
  const Comparison c = Replay(dir / "log", run);
  EXPECT_EQ(c.same, c.ticks) << "first differing tick " << c.first_differing << " at t = "
                             << NsToSeconds(run.ticks[std::min(c.first_differing, c.ticks - 1)].t_ns) << " s";
  EXPECT_GT(c.moving, c.ticks / 2);
  EXPECT_EQ(c.differing_cells, 0u);
}

TEST(SimReplay, TheLidarRobotGivesTheSameCommandsBitForBitFromItsLog) {
  const fs::path dir = test::ScratchDir();
  const SimRun run = Simulate(dir / "log", "paper_room_5m", 2, PlannerMode::kLidar, 10.0);
  ASSERT_GT(run.result.outcome.path_length_m, 2.0);
  const Comparison c = Replay(dir / "log", run);
  EXPECT_EQ(c.same, c.ticks) << "first differing tick " << c.first_differing;
  EXPECT_EQ(c.differing_cells, 0u);
}

TEST(SimReplay, WithoutThePosesTheRobotWasGivenTheReplayDrifts) {
  // The control: with the 50 Hz pose stream only, the replay interpolates the poses of the
  // scans between records (chords of the robot's arcs), and its costmap parts from the robot's:
  // the comparison above sees a difference this small.
  const fs::path dir = test::ScratchDir();
  const SimRun run =
      Simulate(dir / "log", "paper_room_5m", 2, PlannerMode::kLidar, 10.0, /*pose_at_robot_inputs=*/false);
  const Comparison c = Replay(dir / "log", run);
  EXPECT_GT(c.differing_cells, 0u);
}

}  // namespace
}  // namespace fusion::sim
