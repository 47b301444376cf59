// Costmap update and distance field, each against the baseline a user would otherwise write.
//
// Scene (bench_scene.hpp): a 12 m x 9 m room with 12 pillars and 3 people; the robot in it with the
// paper's rig: two D435 depth cameras (848 x 480, 87 deg HFOV, 0.2 m high, tilted 15 deg up, yawed
// +-40 deg) and a 1081-beam, 270-degree LiDAR; the costmap is a 20 m x 20 m window at 5 cm (400 x 400).
//
//  BM_CostmapUpdate          LayeredCostmap::Update: one scan + both cameras' depth points
//                            (arg = pixel stride: 1 = every pixel, 339k points per frame), 1 thread;
//                            the camera points' loop in AVX-512 or AVX2 where the CPU has them.
//  BM_CostmapUpdateAvx2      the same with the AVX2 loop at most (point_loop_isa = kAvx2).
//  BM_CostmapUpdatePortable  the same on the portable SSE2 loop (kPortable), as on a CPU without AVX2.
//  BM_CostmapUpdateTwoThreads the same with camera_threads = 2 (wall time; process CPU time).
//  BM_CostmapUpdateBaseline  costmap_2d's work on what its users feed it (costmap2d_baseline.hpp):
//                            each camera cloud through pcl::VoxelGrid (5 cm), then per source one
//                            Bresenham raytrace per point (clearing) and the in-band points marked,
//                            LiDAR and camera layers max-combined into the master over the bounds.
//  BM_DistanceField          ComputeDistanceField (cv::distanceTransform, exact Euclidean).
//  BM_DistanceFieldBaseline  per cell, the nearest obstacle searched in a square window of
//                            max_distance (1 m): the naive loop.
#include <benchmark/benchmark.h>

#include <cmath>
#include <limits>
#include <vector>

#include "fusion/costmap/distance_field.hpp"
#include "fusion/costmap/layered_costmap.hpp"
#include "bench_scene.hpp"
#include "costmap2d_baseline.hpp"

namespace fusion::costmap {
namespace {

using bench::Costmap2dBaseline;
using bench::Inputs;

// Updates with the same scan and frames over and over (the layers saturate; the work per update
// is the same).
void RunUpdates(benchmark::State& state, const LayeredCostmapOptions& o) {
  const Inputs in(static_cast<int>(state.range(0)));
  LayeredCostmap map(o, std::nullopt);
  const CostmapUpdateInput input = in.Input();
  for (auto _ : state) {
    const CostmapUpdateSummary s = map.Update(input);
    benchmark::DoNotOptimize(s);
  }
  state.counters["camera_points"] = static_cast<double>(in.left.size() + in.right.size());
}

void BM_CostmapUpdate(benchmark::State& state) { RunUpdates(state, LayeredCostmapOptions{}); }
BENCHMARK(BM_CostmapUpdate)->Arg(1)->Arg(2)->Arg(4)->Unit(benchmark::kMillisecond);

void RunUpdatesWith(benchmark::State& state, PointLoopIsa isa) {
  LayeredCostmapOptions o;
  o.point_loop_isa = isa;
  RunUpdates(state, o);
}
void BM_CostmapUpdateAvx2(benchmark::State& state) { RunUpdatesWith(state, PointLoopIsa::kAvx2); }
BENCHMARK(BM_CostmapUpdateAvx2)->Arg(1)->Unit(benchmark::kMillisecond);
void BM_CostmapUpdatePortable(benchmark::State& state) { RunUpdatesWith(state, PointLoopIsa::kPortable); }
BENCHMARK(BM_CostmapUpdatePortable)->Arg(1)->Unit(benchmark::kMillisecond);

// The same update with camera_threads = 2 (the two cameras' points gathered on 2 threads, as on the
// paper's 2-core robot): wall time (UseRealTime), CPU time of the whole process.
void BM_CostmapUpdateTwoThreads(benchmark::State& state) {
  LayeredCostmapOptions o;
  o.camera_threads = 2;
  RunUpdates(state, o);
  state.counters["threads"] = 2;
}
BENCHMARK(BM_CostmapUpdateTwoThreads)->Arg(1)->Arg(2)->UseRealTime()->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);

// ---- The baseline: costmap_2d (costmap2d_baseline.hpp) -----------------------------------
void BM_CostmapUpdateBaseline(benchmark::State& state) {
  const Inputs in(static_cast<int>(state.range(0)));
  Costmap2dBaseline map;
  const CostmapUpdateInput input = in.Input();
  for (auto _ : state) {
    map.Update(input);
    benchmark::DoNotOptimize(map.master().data());
  }
  state.counters["camera_points"] = static_cast<double>(in.left.size() + in.right.size());
  state.counters["voxel_points"] = static_cast<double>(map.filtered_camera_points());
}
BENCHMARK(BM_CostmapUpdateBaseline)->Arg(1)->Arg(2)->Arg(4)->Unit(benchmark::kMillisecond);

// ---- Distance field -------------------------------------------------------------------------
Grid<CellState> FusedOfScene() {
  const Inputs in(2);
  LayeredCostmap map(LayeredCostmapOptions{}, std::nullopt);
  map.Update(in.Input());
  return map.fused();
}

void BM_DistanceField(benchmark::State& state) {
  const Grid<CellState> fused = FusedOfScene();
  DistanceFieldOptions o;
  o.max_distance_m = 1.0;
  for (auto _ : state) {
    const DistanceField d = ComputeDistanceField(fused, o);
    benchmark::DoNotOptimize(d.grid().cells.data());
  }
}
BENCHMARK(BM_DistanceField)->Unit(benchmark::kMillisecond);

void BM_DistanceFieldBaseline(benchmark::State& state) {
  const Grid<CellState> fused = FusedOfScene();
  const GridGeometry& g = fused.geometry;
  const double max_d = 1.0;
  const int R = static_cast<int>(std::ceil(max_d / g.resolution_m));
  std::vector<float> out(g.size());
  for (auto _ : state) {
    for (int r = 0; r < g.height; ++r)
      for (int c = 0; c < g.width; ++c) {
        double best = max_d;
        for (int dr = -R; dr <= R; ++dr)
          for (int dc = -R; dc <= R; ++dc) {
            const int cc = c + dc, rr = r + dr;
            if (!g.Contains(cc, rr) || fused.at(cc, rr) != CellState::kOccupied) continue;
            best = std::min(best, std::hypot(dc, dr) * g.resolution_m);
          }
        out[g.Index(c, r)] = static_cast<float>(best);
      }
    benchmark::DoNotOptimize(out.data());
  }
}
BENCHMARK(BM_DistanceFieldBaseline)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace fusion::costmap

BENCHMARK_MAIN();
