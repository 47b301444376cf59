// Depth-to-scan projection speed: ours (precomputed rays, one pass) against the pipeline a PCL
// user would write, on one 848x480 frame of the test room (rendered: wall, table top, low box,
// floor, ceiling) from the paper's left camera (yaw 40 deg, tilt 15 deg up), single thread.
//   build-project/bin/bench_project --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "analytic_scene.hpp"
#include "fusion/project/projection.hpp"
#include "fusion/project/rig_cameras.hpp"
#include "pcl_baseline.hpp"

namespace fusion {
namespace {

struct Frame {
  io::Rig rig = test::PaperRig(40.0, 15.0);
  project::DepthCamera cam = project::MakeDepthCamera(rig, "cam_left", "laser", "bench rig");
  Isometry3 T_base_cam = rig.Tree().T("base_link", "cam_left");
  Isometry3 T_base_laser = rig.Tree().T("base_link", "laser");
  std::vector<std::uint16_t> depth = test::RenderDepth(test::TestRoom(), cam.camera, T_base_cam, 0.001);
  project::ScanGrid grid{DegToRad(-120.0), DegToRad(0.25), 961};
  DepthImageView view() const { return {depth.data(), cam.camera.width, cam.camera.height, cam.camera.width, 0.001}; }
};

const Frame& TheFrame() {
  static const Frame frame;  // built once for all benchmarks
  return frame;
}

void RunOurs(benchmark::State& state, const project::CameraRays& rays,
             const project::ProjectionOptions& options,
             project::ProjectionKernel kernel = project::ProjectionKernel::kAuto) {
  if (!project::ProjectionKernelAvailable(kernel)) {
    state.SkipWithError("this CPU lacks the kernel's instruction set");
    return;
  }
  const Frame& f = TheFrame();
  project::ScanAccumulator acc(f.grid, options.min_support_px);
  project::ProjectionScratch scratch;
  scratch.kernel = kernel;
  std::vector<float> ranges;
  project::ProjectionStats stats;
  for (auto _ : state) {
    acc.Reset();
    stats = project::AccumulateDepthFrame(rays, f.view(), options, &acc, &scratch);
    acc.Ranges(&ranges);
    benchmark::DoNotOptimize(ranges.data());
  }
  state.SetItemsProcessed(state.iterations() * f.cam.camera.width * f.cam.camera.height);
  // What the frame's pixels are (fractions): valid depth, then binned.
  state.counters["valid"] = static_cast<double>(stats.valid_depth) / static_cast<double>(stats.pixels);
  state.counters["binned"] = static_cast<double>(stats.accepted) / static_cast<double>(stats.pixels);
}

// Filters off: exactly what the PCL baseline computes (the like-for-like ratio).
project::ProjectionOptions NoFilters() {
  project::ProjectionOptions o;
  o.min_support_px = 1;
  o.edge_jump_ratio = 0.0;
  return o;
}

// Default options: the speckle (3 supporting pixels) and flying-pixel filters on. The fastest
// kernel this CPU runs (AVX-512 here), then each kernel forced.
void BM_ProjectDepthFrame(benchmark::State& state) { RunOurs(state, TheFrame().cam.rays, {}); }
BENCHMARK(BM_ProjectDepthFrame)->Unit(benchmark::kMicrosecond);
void BM_ProjectDepthFrameAvx2(benchmark::State& state) {
  RunOurs(state, TheFrame().cam.rays, {}, project::ProjectionKernel::kAvx2);
}
BENCHMARK(BM_ProjectDepthFrameAvx2)->Unit(benchmark::kMicrosecond);
void BM_ProjectDepthFramePortable(benchmark::State& state) {
  RunOurs(state, TheFrame().cam.rays, {}, project::ProjectionKernel::kPortable);
}
BENCHMARK(BM_ProjectDepthFramePortable)->Unit(benchmark::kMicrosecond);

void BM_ProjectDepthFrameNoFilters(benchmark::State& state) {
  RunOurs(state, TheFrame().cam.rays, NoFilters());
}
BENCHMARK(BM_ProjectDepthFrameNoFilters)->Unit(benchmark::kMicrosecond);
void BM_ProjectDepthFrameNoFiltersAvx2(benchmark::State& state) {
  RunOurs(state, TheFrame().cam.rays, NoFilters(), project::ProjectionKernel::kAvx2);
}
BENCHMARK(BM_ProjectDepthFrameNoFiltersAvx2)->Unit(benchmark::kMicrosecond);
void BM_ProjectDepthFrameNoFiltersPortable(benchmark::State& state) {
  RunOurs(state, TheFrame().cam.rays, NoFilters(), project::ProjectionKernel::kPortable);
}
BENCHMARK(BM_ProjectDepthFrameNoFiltersPortable)->Unit(benchmark::kMicrosecond);

// The frame's camera with radial-tangential distortion (rays then come from a per-pixel table).
CameraModel DistortedCamera() {
  CameraModel cam = TheFrame().cam.camera;
  cam.distortion = DistortionModel::kRadTan;
  cam.coeffs = {-0.05, 0.01, 0.001, -0.0005, 0.0};
  return cam;
}

// A distorted camera: rays read from the precomputed per-pixel table instead of generated.
void BM_ProjectDepthFrameDistorted(benchmark::State& state) {
  const Frame& f = TheFrame();
  static const project::CameraRays rays(DistortedCamera(), f.cam.rays.T_laser_cam(), f.T_base_laser);
  RunOurs(state, rays, {});
}
BENCHMARK(BM_ProjectDepthFrameDistorted)->Unit(benchmark::kMicrosecond);

void BM_ProjectDepthFramePcl(benchmark::State& state) {
  const Frame& f = TheFrame();
  bench::PclDepthToScan pcl;  // a node's member: its clouds are reused from frame to frame
  for (auto _ : state) {
    const std::vector<float>& ranges = pcl.Project(f.view(), f.cam.camera, f.T_base_cam, f.T_base_laser, f.grid);
    benchmark::DoNotOptimize(ranges.data());
  }
  state.SetItemsProcessed(state.iterations() * f.cam.camera.width * f.cam.camera.height);
}
BENCHMARK(BM_ProjectDepthFramePcl)->Unit(benchmark::kMicrosecond);

// One-time cost per camera (and per calibration change) of the per-pixel ray table.
void BM_CameraRaysDistorted(benchmark::State& state) {
  const Frame& f = TheFrame();
  const CameraModel cam = DistortedCamera();
  for (auto _ : state) {
    project::CameraRays rays(cam, f.cam.rays.T_laser_cam(), f.T_base_laser);
    benchmark::DoNotOptimize(&rays);
  }
}
BENCHMARK(BM_CameraRaysDistorted)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace fusion

BENCHMARK_MAIN();
