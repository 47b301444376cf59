// Rendering speed of the sim module: one 848x480 D435 depth frame and one Hokuyo scan of the
// furnished room, seen by the paper robot's left camera and laser at the room's start pose.
// Baseline: what a user would write with the public single-ray API (Raycast per pixel, every
// primitive tested, no ray table, no culling).
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include <random>

#include "fusion/sim/sensors.hpp"
#include "fusion/sim/world.hpp"

namespace fusion::sim {
namespace {

struct Setup {
  World world = LoadWorld(FUSION_SOURCE_DIR "/datasets/worlds/furnished_room.yaml");
  CameraModel camera = D435DepthCamera();
  Isometry3 T_world_cam = world.start.to3d() * world.rig.Tree().T("base_link", "cam_left");
  Isometry3 T_world_laser = world.start.to3d() * world.rig.Tree().T("base_link", "laser");
  TimeNs t = SecondsToNs(3.0);
};

const Setup& TheSetup() {
  static const Setup setup;  // benchmark fixture data, read-only
  return setup;
}

// Argument: the number of TBB threads (1 gives the per-frame CPU cost on a loaded machine).
void BM_RenderDepthFrame(benchmark::State& state) {
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, static_cast<size_t>(state.range(0)));
  const Setup& s = TheSetup();
  const CameraRays rays(s.camera);
  const DepthNoiseOptions noise;  // D435 defaults: noise, dropout, grazing cut
  std::mt19937_64 rng(1);
  for (auto _ : state) {
    DepthImage img = RenderDepth(s.world, s.t, rays, s.T_world_cam, 0.001, noise, rng);
    benchmark::DoNotOptimize(img.data.data());
  }
  state.SetItemsProcessed(state.iterations() * s.camera.width * s.camera.height);
}
BENCHMARK(BM_RenderDepthFrame)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_RenderDepthFrameExact(benchmark::State& state) {
  // Noise-free, no dropout: the ray casting alone (1 thread).
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, 1);
  const Setup& s = TheSetup();
  const CameraRays rays(s.camera);
  const DepthNoiseOptions noise = DepthNoiseOptions::Exact();
  std::mt19937_64 rng(1);
  for (auto _ : state) {
    DepthImage img = RenderDepth(s.world, s.t, rays, s.T_world_cam, 0.001, noise, rng);
    benchmark::DoNotOptimize(img.data.data());
  }
}
BENCHMARK(BM_RenderDepthFrameExact)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_RenderDepthFrameHalfResolution(benchmark::State& state) {
  // The D435's 424x240 depth mode (same FOV), D435 noise, 1 thread: a closed-loop option.
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism, 1);
  const Setup& s = TheSetup();
  const CameraRays rays(D435DepthCamera(424, 240));
  const DepthNoiseOptions noise;
  std::mt19937_64 rng(1);
  for (auto _ : state) {
    DepthImage img = RenderDepth(s.world, s.t, rays, s.T_world_cam, 0.001, noise, rng);
    benchmark::DoNotOptimize(img.data.data());
  }
}
BENCHMARK(BM_RenderDepthFrameHalfResolution)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_RenderDepthFrameWithRayTable(benchmark::State& state) {
  // Includes building the CameraRays each frame (the convenience overload).
  const Setup& s = TheSetup();
  const DepthNoiseOptions noise;
  std::mt19937_64 rng(1);
  for (auto _ : state) {
    DepthImage img = RenderDepth(s.world, s.t, s.camera, s.T_world_cam, 0.001, noise, rng);
    benchmark::DoNotOptimize(img.data.data());
  }
}
BENCHMARK(BM_RenderDepthFrameWithRayTable)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_RenderDepthFrameBaselineRaycast(benchmark::State& state) {
  const Setup& s = TheSetup();
  const CameraModel& cam = s.camera;
  std::vector<std::uint16_t> depth(static_cast<size_t>(cam.width) * cam.height);
  for (auto _ : state) {
    for (int v = 0; v < cam.height; ++v)
      for (int u = 0; u < cam.width; ++u) {
        const Vec3 ray = *cam.Ray(Vec2(u, v));
        const RayHit hit = Raycast(s.world, s.t, s.T_world_cam.translation(), s.T_world_cam.linear() * ray, 20.0);
        const double z = hit.range_m / ray.norm();
        depth[static_cast<size_t>(v) * cam.width + u] = hit.hit() && z <= 10.0 ? static_cast<std::uint16_t>(z / 0.001 + 0.5) : 0;
      }
    benchmark::DoNotOptimize(depth.data());
  }
}
BENCHMARK(BM_RenderDepthFrameBaselineRaycast)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

void BM_RenderScan(benchmark::State& state) {
  const Setup& s = TheSetup();
  const ScanOptions options;
  std::mt19937_64 rng(1);
  for (auto _ : state) {
    io::ScanRecord scan = RenderScan(s.world, s.t, s.T_world_laser, options, rng);
    benchmark::DoNotOptimize(scan.ranges_m.data());
  }
}
BENCHMARK(BM_RenderScan)->Unit(benchmark::kMicrosecond)->UseRealTime();

void BM_RenderScanBaselineRaycast(benchmark::State& state) {
  const Setup& s = TheSetup();
  const ScanOptions options;
  std::vector<float> ranges(static_cast<size_t>(options.num_beams));
  for (auto _ : state) {
    for (int i = 0; i < options.num_beams; ++i) {
      const double a = options.angle_min_rad + i * options.angle_increment_rad;
      const RayHit hit = Raycast(s.world, s.t, s.T_world_laser.translation(),
                                 s.T_world_laser.linear() * Vec3(std::cos(a), std::sin(a), 0), options.range_max_m);
      ranges[static_cast<size_t>(i)] = static_cast<float>(hit.range_m);
    }
    benchmark::DoNotOptimize(ranges.data());
  }
}
BENCHMARK(BM_RenderScanBaselineRaycast)->Unit(benchmark::kMicrosecond)->UseRealTime();

}  // namespace
}  // namespace fusion::sim

BENCHMARK_MAIN();
