// The on-robot pipeline (fusion::pipeline::RobotPipeline, what fusion_node runs) on the furnished
// room: the paper robot's two 848x480 D435 frames and a 961-beam Hokuyo scan rendered by the
// sim module at the room's start pose, the goal across the room. Single thread, CPU time.
//
//  BM_LiveScanTick           the scan's own work when the depth frames came with a pose (as
//                            fusion_node gives them): merge the cameras' projections, LiDAR
//                            layer, fuse, distance field, navigator (DWA on the global path).
//                            This is the compute part of fusion_node's scan -> cmd_vel latency.
//  BM_LiveScanTickReplan     the same tick when the navigator (re)plans its global path (at the
//                            first tick and every replan_period_s, 2 s).
//  BM_LiveScanTickPeriodicReplan  a tick at which the periodic re-plan (every 2 s) is due: with
//                            background_replan (default) it is requested and run on a worker
//                            thread over a copy of the fused grid; wall time of the control thread.
//  BM_LiveScanTickDeferred   the tick when the frames came without a pose (the previous
//                            design, and what a single-threaded node would do): both frames
//                            are projected and inserted into the costmap by the scan.
//  BM_LiveDepthArrival       one frame's arrival with a pose: projection onto the scan grid and
//                            insertion into the costmap (on the node's depth thread).
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include <opencv2/core.hpp>
#include <random>

#include "fusion/pipeline/robot_pipeline.hpp"
#include "fusion/sim/sensors.hpp"
#include "fusion/sim/world.hpp"

namespace fusion::pipeline {
namespace {

struct Setup {
  sim::World world = sim::LoadWorld(FUSION_SOURCE_DIR "/datasets/worlds/furnished_room.yaml");
  CameraModel camera = sim::D435DepthCamera();
  Isometry3 T_base_laser = world.rig.Tree().T("base_link", "laser");
  std::vector<std::pair<std::string, Isometry3>> cams;
  std::vector<cv::Mat> depth;
  io::ScanRecord scan;
  TimeNs t_depth = SecondsToNs(3.0);

  Setup() {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    std::mt19937_64 rng(1);
    const Isometry3 T_world_base = world.start.to3d();
    for (const char* name : {"cam_left", "cam_right"}) {
      const Isometry3 T_base_cam = world.rig.Tree().T("base_link", name);
      cams.emplace_back(name, T_base_cam);
      const sim::DepthImage img =
          sim::RenderDepth(world, t_depth, camera, T_world_base * T_base_cam, 0.001, sim::DepthNoiseOptions{}, rng);
      depth.emplace_back(img.height, img.width, CV_16UC1);
      std::copy(img.data.begin(), img.data.end(), depth.back().ptr<std::uint16_t>());
    }
    scan = sim::RenderScan(world, t_depth + SecondsToNs(0.02), T_world_base * T_base_laser, sim::ScanOptions{}, rng);
  }

  std::unique_ptr<RobotPipeline> Pipeline() const {
    auto p = std::make_unique<RobotPipeline>(PipelineOptions{});
    for (const auto& [name, T_base_cam] : cams) p->AddCamera(name, camera, 0.001, T_base_cam, T_base_laser);
    p->SetGoal(world.goal);
    io::ScanRecord first = scan;
    first.t_ns = t_depth - SecondsToNs(0.01);
    p->OnScan(first, T_base_laser, world.start, plan::Velocity{}, false);  // the beam grid and the costmap
    return p;
  }

  /// The same, with both cameras' frames in, as they arrive on fusion_node's depth thread (with a pose).
  std::unique_ptr<RobotPipeline> PipelineWithFrames() const {
    auto p = Pipeline();
    for (std::size_t k = 0; k < depth.size(); ++k) p->AddDepth(k, t_depth, depth[k], world.start);
    return p;
  }
};

const Setup& TheSetup() {
  static const Setup setup;  // benchmark fixture data, read-only
  return setup;
}

void BM_LiveScanTick(benchmark::State& state) {
  const Setup& s = TheSetup();
  auto p = s.PipelineWithFrames();
  p->OnScan(s.scan, s.T_base_laser, s.world.start, plan::Velocity{}, true);  // the global path, once
  for (auto _ : state) {
    const ScanTick tick = p->OnScan(s.scan, s.T_base_laser, s.world.start, plan::Velocity{}, true);
    if (tick.cameras_used != 2 || !tick.planned || tick.plan.replanned) state.SkipWithError("not a steady tick");
    benchmark::DoNotOptimize(tick.plan.command);
  }
}
BENCHMARK(BM_LiveScanTick)->Unit(benchmark::kMillisecond);

void BM_LiveScanTickReplan(benchmark::State& state) {
  const Setup& s = TheSetup();
  auto p = s.PipelineWithFrames();
  for (auto _ : state) {
    state.PauseTiming();
    p->SetGoal(s.world.goal);  // a new navigator: its first tick plans the global path
    state.ResumeTiming();
    const ScanTick tick = p->OnScan(s.scan, s.T_base_laser, s.world.start, plan::Velocity{}, true);
    if (!tick.plan.replanned) state.SkipWithError("did not re-plan");
    benchmark::DoNotOptimize(tick.plan.command);
  }
}
BENCHMARK(BM_LiveScanTickReplan)->Unit(benchmark::kMillisecond);

void BM_LiveScanTickPeriodicReplan(benchmark::State& state) {
  const Setup& s = TheSetup();
  auto p = s.PipelineWithFrames();
  int requests = 0;
  for (auto _ : state) {
    state.PauseTiming();
    p->SetGoal(s.world.goal);  // a fresh navigator plans its first path in the tick (not timed)
    p->OnScan(s.scan, s.T_base_laser, s.world.start, plan::Velocity{}, true);
    io::ScanRecord later = s.scan;
    later.t_ns += SecondsToNs(2.05);  // the periodic re-plan is due (the depth frames are too old to be used)
    state.ResumeTiming();
    const ScanTick tick = p->OnScan(later, s.T_base_laser, s.world.start, plan::Velocity{}, true);
    if (tick.plan.replanned || !tick.plan.replan_request) state.SkipWithError("not a deferred periodic re-plan");
    requests += tick.plan.replan_request ? 1 : 0;
    benchmark::DoNotOptimize(tick.plan.command);
  }
  state.counters["requests"] = requests;
}
BENCHMARK(BM_LiveScanTickPeriodicReplan)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_LiveScanTickDeferred(benchmark::State& state) {
  const Setup& s = TheSetup();
  auto p = s.Pipeline();
  p->OnScan(s.scan, s.T_base_laser, s.world.start, plan::Velocity{}, true);
  TimeNs t = s.t_depth;
  for (auto _ : state) {
    state.PauseTiming();
    t += SecondsToNs(0.033);  // new frames, as at 30 Hz, given without a pose
    for (std::size_t k = 0; k < s.depth.size(); ++k) p->AddDepth(k, t, s.depth[k]);
    io::ScanRecord scan = s.scan;
    scan.t_ns = t + SecondsToNs(0.02);
    state.ResumeTiming();
    const ScanTick tick = p->OnScan(scan, s.T_base_laser, s.world.start, plan::Velocity{}, true);
    if (tick.cameras_used != 2) state.SkipWithError("cameras not used");
    benchmark::DoNotOptimize(tick.plan.command);
  }
}
BENCHMARK(BM_LiveScanTickDeferred)->Unit(benchmark::kMillisecond);

void BM_LiveDepthArrival(benchmark::State& state) {
  const Setup& s = TheSetup();
  auto p = s.Pipeline();
  TimeNs t = s.t_depth;
  for (auto _ : state) {
    t += SecondsToNs(0.033);
    p->AddDepth(0, t, s.depth[0], s.world.start);
  }
}
BENCHMARK(BM_LiveDepthArrival)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace fusion::pipeline

BENCHMARK_MAIN();
