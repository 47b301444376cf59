// PNG decoding of one 848x480 16-bit depth frame: io::PngReader (chunk parser, libdeflate, un-filter
// + byte swap) against cv::imread / cv::imdecode (libpng + zlib), single thread. The frame: the
// project tests' rendered test room from the paper's left camera with D400-like depth noise
// (sigma = 0.0037 z^2 m), written by io::WritePng with its default (OpenCV's: zlib level 1, Z_RLE,
// Sub filter: what the sim log writer produces) and, for the *Level args, other zlib levels.
//   build-project/bin/bench_io_images --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
//   build-project/bin/bench_io_images [benchmark flags] [FILE.png]   (decode FILE.png instead)
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <map>
#include <random>

#include "analytic_scene.hpp"
#include "fusion/io/images.hpp"

namespace fusion {
namespace {
namespace fs = std::filesystem;

std::string g_user_png;  // a PNG given on the command line

cv::Mat NoisyTestRoomFrame() {
  const io::Rig rig = test::PaperRig(40.0, 15.0);
  const CameraModel& cam = *rig.Sensor("cam_left").camera;
  std::vector<std::uint16_t> depth =
      test::RenderDepth(test::TestRoom(), cam, rig.Tree().T("base_link", "cam_left"), 0.001);
  std::mt19937 rng(1);
  std::normal_distribution<double> unit(0.0, 1.0);
  for (auto& d : depth) {
    if (d == 0) continue;
    const double z = d * 0.001;
    d = static_cast<std::uint16_t>(std::clamp(std::lround(1000.0 * (z + 0.0037 * z * z * unit(rng))), 1L, 65535L));
  }
  return cv::Mat(cam.height, cam.width, CV_16UC1, depth.data()).clone();
}

/// The frame's PNG file at zlib level `level` (-1: the default), written once per level.
const fs::path& FramePng(int level) {
  static std::map<int, fs::path> files;
  auto it = files.find(level);
  if (it != files.end()) return it->second;
  fs::path p;
  if (!g_user_png.empty() && level == -1) {
    p = g_user_png;
  } else {
    static const cv::Mat frame = NoisyTestRoomFrame();
    p = fs::temp_directory_path() / ("bench_io_images_level" + std::to_string(level + 1) + ".png");
    io::PngWriteOptions o;
    o.compression_level = level;
    io::WritePng(p, frame, o);
  }
  return files.emplace(level, p).first->second;
}

std::vector<std::uint8_t> FileBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::vector<std::uint8_t>((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

int LevelArg(const benchmark::State& state) { return static_cast<int>(state.range(0)); }

void Label(benchmark::State& state, const fs::path& p, const cv::Mat& image) {
  state.SetLabel(std::to_string(fs::file_size(p) / 1024) + " kB file");
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * image.total() * image.elemSize()));
}

// Whole file: read + decode.
void BM_ReadDepthPngOurs(benchmark::State& state) {
  const fs::path& p = FramePng(LevelArg(state));
  io::PngReader reader;
  cv::Mat depth;
  for (auto _ : state) {
    reader.ReadDepth(p, &depth);
    benchmark::DoNotOptimize(depth.data);
  }
  Label(state, p, depth);
}
void BM_ReadDepthPngOpenCv(benchmark::State& state) {
  const fs::path& p = FramePng(LevelArg(state));
  cv::Mat depth;
  for (auto _ : state) {
    depth = cv::imread(p.string(), cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
    benchmark::DoNotOptimize(depth.data);
  }
  Label(state, p, depth);
}
// From memory (no file I/O): the decoders alone.
void BM_DecodeDepthPngOurs(benchmark::State& state) {
  const fs::path& p = FramePng(LevelArg(state));
  const auto bytes = FileBytes(p);
  io::PngReader reader;
  cv::Mat depth;
  for (auto _ : state) {
    reader.Decode(bytes.data(), bytes.size(), p.string(), &depth);
    benchmark::DoNotOptimize(depth.data);
  }
  Label(state, p, depth);
}
void BM_DecodeDepthPngOpenCv(benchmark::State& state) {
  const fs::path& p = FramePng(LevelArg(state));
  const auto bytes = FileBytes(p);
  cv::Mat depth;
  for (auto _ : state) {
    depth = cv::imdecode(bytes, cv::IMREAD_ANYDEPTH | cv::IMREAD_ANYCOLOR);
    benchmark::DoNotOptimize(depth.data);
  }
  Label(state, p, depth);
}
// Writing the frame (the sim log writer's cost per frame).
void BM_WriteDepthPng(benchmark::State& state) {
  static const cv::Mat frame = NoisyTestRoomFrame();
  const fs::path p = fs::temp_directory_path() / "bench_io_images_write.png";
  io::PngWriteOptions o;
  o.compression_level = LevelArg(state);
  for (auto _ : state) io::WritePng(p, frame, o);
  Label(state, p, frame);
}

BENCHMARK(BM_ReadDepthPngOurs)->Arg(-1)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_ReadDepthPngOpenCv)->Arg(-1)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_DecodeDepthPngOurs)->Arg(-1)->Arg(0)->Arg(6)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_DecodeDepthPngOpenCv)->Arg(-1)->Arg(0)->Arg(6)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_WriteDepthPng)->Arg(-1)->Arg(0)->Arg(6)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace fusion

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (argc > 2) {
    std::cerr << "usage: bench_io_images [benchmark flags] [FILE.png]\n";
    return 2;
  }
  if (argc == 2) fusion::g_user_png = argv[1];
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
