// The tracker's per-scan update, and its detection stage against the baseline a user would
// otherwise write.
//
// Scene: a 12 m x 9 m room (its four walls) with 6 pillars and 5 people walking back and forth,
// each seen as two legs (0.06 m radius, swinging +-0.15 m at 1 Hz); a 1081-beam, 270-degree laser
// (0.25 degrees, 1 cm noise) at 40 Hz on a robot standing in the room. 2000 scans (50 s) are
// rendered before timing; every iteration is the next scan.
//
//  BM_TrackerUpdate         Tracker::Update: detection, prediction, gated GNN association
//                           (Hungarian), Kalman updates, management; no static map.
//  BM_TrackerUpdateWithMap  the same with a StaticQuery dropping the walls' and pillars' points.
//  BM_DetectPeople          the detection stage alone.
//  BM_DetectNaiveClustering the baseline: the same single-linkage segmentation by comparing every
//                           pair of points (O(n^2)), as a first implementation would.
#include <benchmark/benchmark.h>

#include <cmath>
#include <optional>
#include <random>
#include <vector>

#include "fusion/track/records.hpp"
#include "fusion/track/tracker.hpp"

namespace fusion::track {
namespace {

constexpr int kBeams = 1081;
constexpr double kIncrementRad = 0.25 * kPi / 180.0;
constexpr int kScans = 2000;
constexpr TimeNs kPeriodNs = 25'000'000;

struct Scene {
  double half_x = 6.0, half_y = 4.5;
  std::vector<Vec3> pillars;  // x, y, radius
  std::vector<std::vector<Vec3>> legs;  // per scan: circles
  std::vector<std::vector<Vec2>> scans;

  Scene() {
    for (int i = 0; i < 6; ++i) pillars.emplace_back(-4.0 + (i % 3) * 4.0, i < 3 ? -3.0 : 3.0, 0.15);
    std::mt19937_64 rng(1);
    std::normal_distribution<double> noise(0.0, 0.01);
    const Vec2 start[5] = {{-4, -1.5}, {4, 1.5}, {-2, 2}, {2, -2.5}, {-5, 0.5}};
    const Vec2 vel[5] = {{0.9, 0.3}, {-0.7, -0.2}, {0.5, -0.8}, {-0.4, 0.9}, {1.0, 0.0}};
    for (int k = 0; k < kScans; ++k) {
      const double t = k * 0.025;
      std::vector<Vec3> circles = pillars;
      for (int p = 0; p < 5; ++p) {
        // Back and forth over 8 s legs of the walk.
        const double phase = std::fmod(t, 16.0), s = phase < 8.0 ? phase : 16.0 - phase;
        const Vec2 c = start[p] + vel[p] * s;
        const Vec2 f = vel[p].normalized() * (phase < 8.0 ? 1.0 : -1.0), side(-f.y(), f.x());
        const double swing = 0.15 * std::sin(2.0 * kPi * t + p);
        const Vec2 l = c + 0.12 * side + swing * f, r = c - 0.12 * side - swing * f;
        circles.emplace_back(l.x(), l.y(), 0.06);
        circles.emplace_back(r.x(), r.y(), 0.06);
      }
      std::vector<Vec2> pts;
      pts.reserve(kBeams);
      for (int b = 0; b < kBeams; ++b) {
        const double a = -0.75 * kPi + b * kIncrementRad;
        const Vec2 d(std::cos(a), std::sin(a));
        double best = 1e300;
        for (double wall : {half_x, -half_x})
          if (std::abs(d.x()) > 1e-12 && wall / d.x() > 0) best = std::min(best, wall / d.x());
        for (double wall : {half_y, -half_y})
          if (std::abs(d.y()) > 1e-12 && wall / d.y() > 0) best = std::min(best, wall / d.y());
        for (const Vec3& c : circles) {
          const Vec2 m = -c.head<2>();
          const double bb = m.dot(d), q = m.squaredNorm() - c.z() * c.z(), disc = bb * bb - q;
          if (disc < 0) continue;
          const double tt = -bb - std::sqrt(disc);
          if (tt > 0 && tt < best) best = tt;
        }
        if (best < 10.0) pts.push_back((best + noise(rng)) * d);
      }
      scans.push_back(std::move(pts));
    }
  }

  bool IsStatic(const Vec2& p) const {
    if (std::abs(p.x()) > half_x - 0.1 || std::abs(p.y()) > half_y - 0.1) return true;
    for (const Vec3& c : pillars)
      if ((p - c.head<2>()).norm() < c.z() + 0.1) return true;
    return false;
  }
};

const Scene& TheScene() {
  static const Scene scene;
  return scene;
}

void RunTracker(benchmark::State& state, bool with_map) {
  const Scene& scene = TheScene();
  std::optional<Tracker> tracker;
  tracker.emplace();
  int k = 0;
  int tracks = 0, confirmed_scans = 0, counted = 0;
  StaticQuery is_static;
  if (with_map) is_static = [&scene](const Vec2& p) { return scene.IsStatic(p); };
  TrackerInput in;
  in.is_static = is_static;
  for (auto _ : state) {
    if (k == kScans) {
      state.PauseTiming();
      tracker.emplace();
      k = 0;
      state.ResumeTiming();
    }
    in.t_ns = k * kPeriodNs;
    in.laser_points_m = scene.scans[static_cast<size_t>(k)];
    const TrackerResult r = tracker->Update(in);
    benchmark::DoNotOptimize(r.tracks.data());
    if (k >= 200) {
      tracks += static_cast<int>(r.Confirmed(true).size());
      ++confirmed_scans;
    }
    ++counted;
    ++k;
  }
  state.counters["moving_tracks"] = confirmed_scans ? static_cast<double>(tracks) / confirmed_scans : 0.0;
  state.counters["points"] = static_cast<double>(scene.scans[0].size());
}

void BM_TrackerUpdate(benchmark::State& state) { RunTracker(state, false); }
void BM_TrackerUpdateWithMap(benchmark::State& state) { RunTracker(state, true); }

void BM_DetectPeople(benchmark::State& state) {
  const Scene& scene = TheScene();
  int k = 0;
  size_t dets = 0;
  for (auto _ : state) {
    DetectionInput in;
    in.laser_points_m = &scene.scans[static_cast<size_t>(k)];
    const DetectionResult r = DetectPeople(in, DetectionOptions{});
    dets += r.detections.size();
    benchmark::DoNotOptimize(r.detections.data());
    k = (k + 1) % kScans;
  }
  state.counters["detections"] = static_cast<double>(dets) / static_cast<double>(state.iterations());
}

// The baseline: the same single-linkage clusters by comparing every pair of points.
void BM_DetectNaiveClustering(benchmark::State& state) {
  const Scene& scene = TheScene();
  const double gap2 = DetectionOptions{}.cluster_gap_m * DetectionOptions{}.cluster_gap_m;
  int k = 0;
  size_t clusters = 0;
  for (auto _ : state) {
    const std::vector<Vec2>& pts = scene.scans[static_cast<size_t>(k)];
    std::vector<int> label(pts.size());
    for (size_t i = 0; i < pts.size(); ++i) label[i] = static_cast<int>(i);
    const auto find = [&label](int i) {
      while (label[static_cast<size_t>(i)] != i) i = label[static_cast<size_t>(i)];
      return i;
    };
    for (size_t i = 0; i < pts.size(); ++i)
      for (size_t j = i + 1; j < pts.size(); ++j)
        if ((pts[i] - pts[j]).squaredNorm() < gap2) {
          const int a = find(static_cast<int>(i)), b = find(static_cast<int>(j));
          if (a != b) label[static_cast<size_t>(std::max(a, b))] = std::min(a, b);
        }
    size_t n = 0;
    for (size_t i = 0; i < pts.size(); ++i) n += find(static_cast<int>(i)) == static_cast<int>(i);
    clusters += n;
    benchmark::DoNotOptimize(label.data());
    k = (k + 1) % kScans;
  }
  state.counters["clusters"] = static_cast<double>(clusters) / static_cast<double>(state.iterations());
}

BENCHMARK(BM_TrackerUpdate)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_TrackerUpdateWithMap)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_DetectPeople)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_DetectNaiveClustering)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace fusion::track

BENCHMARK_MAIN();
