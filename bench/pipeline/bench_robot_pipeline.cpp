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
//  BM_LiveScanTickWithPeople the whole control tick with five people walking 0.6-3.5 m around
//                            the robot (the room's two and three more, 0.6-1.2 m/s): tracking
//                            (segmentation, association, filters, the moving decision), the
//                            moving tracks cleared from the sensor layers, and the navigator with
//                            every track predicted (DWA hard constraint, time to collision,
//                            crossing zones). A 0.1 s sequence of fresh scans and frames (the
//                            frames given to the pipeline untimed, as the depth thread does);
//                            counters per tick: `people_tracked` (people with a confirmed track
//                            within 0.5 m), `moving` (confirmed moving tracks), `replans` (ticks
//                            that re-planned the global path in the tick: people on the path, and
//                            the stall re-plans of a robot that never moves), `steady_p50_ms` and
//                            `replan_p50_ms` (median wall time of the ticks without / with one).
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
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

/// The fixture's frames and scan as the next instant of a 40 Hz sequence: the tracker needs
/// strictly increasing scan times and the pipeline frames younger than its max age. The frames
/// are given as fusion_node's depth thread gives them (with a pose); call with timing paused.
struct Clock {
  const Setup& s;
  io::ScanRecord scan = s.scan;
  TimeNs t = s.t_depth;
  explicit Clock(const Setup& setup) : s(setup) {}
  const io::ScanRecord& Next(RobotPipeline& p, bool frames = true) {
    t += SecondsToNs(0.025);
    if (frames)
      for (std::size_t k = 0; k < s.depth.size(); ++k) p.AddDepth(k, t, s.depth[k], s.world.start);
    scan.t_ns = t + SecondsToNs(0.02);
    return scan;
  }
};

void BM_LiveScanTick(benchmark::State& state) {
  const Setup& s = TheSetup();
  auto p = s.PipelineWithFrames();
  Clock clock(s);
  p->OnScan(clock.Next(*p), s.T_base_laser, s.world.start, plan::Velocity{}, true);  // the global path, once
  std::int64_t replans = 0;
  for (auto _ : state) {
    state.PauseTiming();
    const io::ScanRecord& scan = clock.Next(*p);
    state.ResumeTiming();
    const ScanTick tick = p->OnScan(scan, s.T_base_laser, s.world.start, plan::Velocity{}, true);
    benchmark::DoNotOptimize(tick.plan.command);
    if (tick.cameras_used != 2 || !tick.planned) {
      state.SkipWithError("not a planned tick with both cameras");
      break;
    }
    replans += tick.plan.replanned ? 1 : 0;
  }
  // Ticks that re-planned in the tick (the robot here never moves: stall re-plans).
  state.counters["replans"] =
      benchmark::Counter(static_cast<double>(replans), benchmark::Counter::kAvgIterations);
}
BENCHMARK(BM_LiveScanTick)->Unit(benchmark::kMillisecond);

void BM_LiveScanTickReplan(benchmark::State& state) {
  const Setup& s = TheSetup();
  auto p = s.PipelineWithFrames();
  Clock clock(s);
  for (auto _ : state) {
    state.PauseTiming();
    p->SetGoal(s.world.goal);  // a new navigator: its first tick plans the global path
    const io::ScanRecord& scan = clock.Next(*p);
    state.ResumeTiming();
    const ScanTick tick = p->OnScan(scan, s.T_base_laser, s.world.start, plan::Velocity{}, true);
    if (!tick.plan.replanned) state.SkipWithError("did not re-plan");
    benchmark::DoNotOptimize(tick.plan.command);
  }
}
BENCHMARK(BM_LiveScanTickReplan)->Unit(benchmark::kMillisecond);

void BM_LiveScanTickPeriodicReplan(benchmark::State& state) {
  const Setup& s = TheSetup();
  auto p = s.PipelineWithFrames();
  Clock clock(s);
  int requests = 0;
  for (auto _ : state) {
    state.PauseTiming();
    p->SetGoal(s.world.goal);  // a fresh navigator plans its first path in the tick (not timed)
    p->OnScan(clock.Next(*p), s.T_base_laser, s.world.start, plan::Velocity{}, true);
    clock.t += SecondsToNs(2.05);  // the periodic re-plan is due (the depth frames are too old to be used)
    const io::ScanRecord& later = clock.Next(*p, /*frames=*/false);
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

/// The furnished room with five people walking near the robot, rendered every 0.1 s.
struct PeopleSetup {
  static constexpr int kTicks = 120;  // 12 s of scans and frames
  static constexpr int kWarmUp = 30;  // 3 s: every walker is a confirmed moving track by then
  sim::World world = sim::LoadWorld(FUSION_SOURCE_DIR "/datasets/worlds/furnished_room.yaml");
  CameraModel camera = sim::D435DepthCamera();
  Isometry3 T_base_laser = world.rig.Tree().T("base_link", "laser");
  std::vector<std::pair<std::string, Isometry3>> cams;
  std::vector<TimeNs> t;                    // scan times
  std::vector<io::ScanRecord> scans;        // at t
  std::vector<std::vector<cv::Mat>> depth;  // per tick, per camera, 20 ms before its scan

  PeopleSetup() {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    // The room's walker (y = 3.3) and visitor (x = 2.3) and three more, clear of the furniture.
    auto walker = [&](Vec2 a, Vec2 b, double speed) {
      sim::Person p;
      p.waypoints_xy = {a, b};
      p.speed_mps = speed;
      p.mode = sim::WalkMode::kPingPong;
      sim::AddPerson(world, p);
    };
    walker({2.5, 0.4}, {6.0, 0.4}, 0.9);  // along the south wall, 0.6 m beside the robot's side
    walker({1.6, 1.8}, {1.6, 4.6}, 0.6);  // across the robot's front, 0.6-3.6 m
    walker({4.0, 3.2}, {4.0, 5.6}, 1.2);  // behind the desk
    std::mt19937_64 rng(1);
    const Isometry3 T_world_base = world.start.to3d();
    for (const char* name : {"cam_left", "cam_right"})
      cams.emplace_back(name, world.rig.Tree().T("base_link", name));
    for (int i = 0; i < kTicks; ++i) {
      const TimeNs ti = SecondsToNs(0.5 + 0.1 * i);
      t.push_back(ti);
      depth.emplace_back();
      for (const auto& [name, T_base_cam] : cams) {
        const sim::DepthImage img =
            sim::RenderDepth(world, ti - SecondsToNs(0.02), camera, T_world_base * T_base_cam, 0.001,
                             sim::DepthNoiseOptions{}, rng);
        depth.back().emplace_back(img.height, img.width, CV_16UC1);
        std::copy(img.data.begin(), img.data.end(), depth.back().back().ptr<std::uint16_t>());
      }
      scans.push_back(sim::RenderScan(world, ti, T_world_base * T_base_laser, sim::ScanOptions{}, rng));
    }
  }

  /// A pipeline that has run ticks [0, kWarmUp).
  std::unique_ptr<RobotPipeline> WarmPipeline() const {
    auto p = std::make_unique<RobotPipeline>(PipelineOptions{});
    for (const auto& [name, T_base_cam] : cams) p->AddCamera(name, camera, 0.001, T_base_cam, T_base_laser);
    p->SetGoal(world.goal);
    for (int i = 0; i < kWarmUp; ++i) Feed(*p, i);
    return p;
  }
  void AddFrames(RobotPipeline& p, int i) const {
    for (std::size_t k = 0; k < cams.size(); ++k)
      p.AddDepth(k, t[i] - SecondsToNs(0.02), depth[i][k], world.start);
  }
  ScanTick Tick(RobotPipeline& p, int i) const {
    return p.OnScan(scans[i], T_base_laser, world.start, plan::Velocity{}, true);
  }
  ScanTick Feed(RobotPipeline& p, int i) const {
    AddFrames(p, i);
    return Tick(p, i);
  }
};

void BM_LiveScanTickWithPeople(benchmark::State& state) {
  static const PeopleSetup s;  // benchmark fixture data, read-only
  std::unique_ptr<RobotPipeline> p;
  int i = PeopleSetup::kTicks;
  constexpr double kTrackedWithinM = 0.5;  // a person is tracked when a confirmed track is this near
  std::int64_t ticks = 0, moving = 0, tracked = 0, replans = 0;
  std::vector<double> steady_ms, replan_ms;  // wall time of each tick, without / with an in-tick re-plan
  for (auto _ : state) {
    state.PauseTiming();
    if (i == PeopleSetup::kTicks) {  // start the sequence again with a fresh pipeline
      p = s.WarmPipeline();
      i = PeopleSetup::kWarmUp;
    }
    s.AddFrames(*p, i);
    state.ResumeTiming();
    const auto tic = std::chrono::steady_clock::now();
    const ScanTick tick = s.Tick(*p, i++);
    benchmark::DoNotOptimize(tick.plan.command);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - tic).count();
    state.PauseTiming();
    (tick.plan.replanned ? replan_ms : steady_ms).push_back(ms);
    if (tick.cameras_used != 2 || !tick.planned) {
      state.SkipWithError("not a planned tick with both cameras");
      break;
    }
    for (const track::Track& tr : tick.tracks) moving += tr.confirmed() && tr.moving ? 1 : 0;
    for (const sim::Person& q : s.world.people) {  // the truth, here only to report what the tracker saw
      const Vec2 x = q.PositionAt(s.t[i - 1]);
      for (const track::Track& tr : tick.tracks)
        if (tr.confirmed() && (tr.position_m - x).norm() < kTrackedWithinM) {
          ++tracked;
          break;
        }
    }
    replans += tick.plan.replanned ? 1 : 0;
    ++ticks;
    state.ResumeTiming();
  }
  const double n = std::max<double>(1.0, static_cast<double>(ticks));
  state.counters["moving"] = static_cast<double>(moving) / n;
  state.counters["people_tracked"] = static_cast<double>(tracked) / n;
  state.counters["replans"] = static_cast<double>(replans) / n;
  auto median = [](std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  state.counters["steady_p50_ms"] = median(steady_ms);
  state.counters["replan_p50_ms"] = median(replan_ms);
}
BENCHMARK(BM_LiveScanTickWithPeople)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace fusion::pipeline

BENCHMARK_MAIN();
