// Closed-loop simulation speed: the paper's room scenario (datasets/worlds/paper_room_10m.yaml,
// seed 1, fused planner, static map of the walls) as fusion-sim runs it: both 848x480 depth
// cameras at 30 Hz, the LiDAR at 40 Hz, the costmap and the navigator at their rates, and
// (argument 2) the log directory written by RunLogWriter (0: none, 1: OpenCV's default PNG
// compression, 2: stored PNGs, zlib level 0). Each iteration is one whole run (it
// ends at the goal or after 60 simulated seconds); the figures are simulated seconds per wall
// second (`x_realtime`) and per CPU second of the whole process (`x_realtime_cpu`, the reliable
// one on a loaded machine). Arguments: depth decimation (1 = full resolution), the log (0/1/2),
// and whether each camera's frame is rendered ahead on a second thread while the previous one is
// projected (ClosedLoopOptions::render_depth_ahead; 0 is the single-threaded baseline).
#include <benchmark/benchmark.h>

#include <chrono>
#include <ctime>
#include <filesystem>
#include <string>
#include <unistd.h>

#include "fusion/experiments/closed_loop.hpp"
#include "fusion/experiments/scenario.hpp"

namespace fusion::sim {
namespace {

namespace fs = std::filesystem;

void BM_ClosedLoopSecond(benchmark::State& state) {
  const int decimation = static_cast<int>(state.range(0));
  const bool write_log = state.range(1) != 0;
  const bool render_ahead = state.range(2) != 0;
  RunLogOptions log_options;
  if (state.range(1) == 2) log_options.png_compression_level = 0;
  Scenario sc = LoadScenario(FUSION_SOURCE_DIR "/datasets/worlds/paper_room_10m.yaml", 1);
  if (sc.world.rig.sensors.empty()) sc.world.rig = PaperRobotRig();
  ClosedLoopOptions o;
  o.planner = PlannerMode::kFused;
  o.timeout_s = 60.0;
  o.seed = 1;
  o.robot_radius_m = sc.robot_radius_m.value_or(0.25);
  o.robot_height_m = sc.robot_height_m.value_or(1.0);
  o.depth_decimation = decimation;
  o.render_depth_ahead = render_ahead;
  o.static_map = StaticMapOf(sc.world, {ObjectKind::kWall}, o.costmap.resolution_m);
  const fs::path dir = fs::temp_directory_path() / ("bench_closed_loop_" + std::to_string(::getpid()));
  double sim_s = 0.0, wall_s = 0.0, cpu_s = 0.0;
  for (auto _ : state) {
    fs::remove_all(dir);
    fs::create_directories(dir);
    const auto wall0 = std::chrono::steady_clock::now();
    const std::clock_t cpu0 = std::clock();
    ClosedLoopResult r;
    if (write_log) {
      RunLogWriter log(dir, DecimateDepthSensors(sc.world.rig, decimation), log_options);
      r = RunClosedLoop(sc.world, o, &log);
      log.Close();
    } else {
      r = RunClosedLoop(sc.world, o);
    }
    cpu_s += static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC;
    wall_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    sim_s += r.outcome.time_s;
    benchmark::DoNotOptimize(r.outcome.success);
  }
  fs::remove_all(dir);
  state.counters["sim_s"] = sim_s / static_cast<double>(state.iterations());
  state.counters["x_realtime"] = sim_s / wall_s;
  state.counters["x_realtime_cpu"] = sim_s / cpu_s;
}
BENCHMARK(BM_ClosedLoopSecond)
    ->ArgNames({"decimation", "log", "ahead"})
    ->Args({1, 1, 1})
    ->Args({1, 2, 1})
    ->Args({1, 0, 1})
    ->Args({1, 0, 0})
    ->Args({2, 1, 1})
    ->Args({4, 1, 1})
    ->Args({4, 2, 1})
    ->Args({4, 0, 1})
    ->Args({4, 0, 0})
    ->Unit(benchmark::kSecond)
    ->UseRealTime()
    ->Iterations(1);

}  // namespace
}  // namespace fusion::sim

BENCHMARK_MAIN();
