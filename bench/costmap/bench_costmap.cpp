// Costmap update and distance field, each against the baseline a user would otherwise write.
//
// Scene: a 12 m x 9 m room with 12 pillars and 3 people; the robot in it with the paper's rig:
// two D435 depth cameras (848 x 480, 87 deg HFOV, 0.2 m high, tilted 15 deg up, yawed +-40 deg)
// and a 1081-beam, 270-degree LiDAR; the costmap is a 20 m x 20 m window at 5 cm (400 x 400).
//
//  BM_CostmapUpdate          LayeredCostmap::Update: one scan + both cameras' depth points
//                            (arg = pixel stride: 1 = every pixel, 339k points per frame), 1 thread;
//                            the camera points' loop in AVX-512 or AVX2 where the CPU has them.
//  BM_CostmapUpdateAvx2      the same with the AVX2 loop at most (point_loop_isa = kAvx2).
//  BM_CostmapUpdatePortable  the same on the portable SSE2 loop (kPortable), as on a CPU without AVX2.
//  BM_CostmapUpdateTwoThreads the same with camera_threads = 2 (wall time; process CPU time).
//  BM_CostmapUpdateBaseline  what costmap_2d's ObstacleLayer does and a user would write: float
//                            log-odds, a ray traced to every point of the clearing cloud (camera
//                            points included), cost via std::exp and the whole window re-fused.
//  BM_DistanceField          ComputeDistanceField (cv::distanceTransform, exact Euclidean).
//  BM_DistanceFieldBaseline  per cell, the nearest obstacle searched in a square window of
//                            max_distance (1 m): the naive loop.
#include <benchmark/benchmark.h>

#include <cmath>
#include <limits>
#include <vector>

#include "fusion/costmap/distance_field.hpp"
#include "fusion/costmap/layered_costmap.hpp"

namespace fusion::costmap {
namespace {

struct Scene {
  double half_x = 6.0, half_y = 4.5;
  std::vector<Vec3> pillars;  // x, y, radius

  Scene() {
    for (int i = 0; i < 12; ++i) pillars.emplace_back(-5.0 + (i % 6) * 2.0, (i < 6 ? -2.5 : 2.5), 0.15);
    pillars.emplace_back(2.0, 0.4, 0.25);  // people
    pillars.emplace_back(3.5, -1.0, 0.25);
    pillars.emplace_back(-2.5, 0.8, 0.25);
  }
  // First hit of o + t d (3D; walls and pillars are vertical, up to 2.5 m; floor z = 0).
  double Cast(const Vec3& o, const Vec3& d) const {
    double best = std::numeric_limits<double>::infinity();
    if (d.z() < -1e-9) best = -o.z() / d.z();
    const auto wall = [&](double pos, double orig, double dir) {
      if (std::abs(dir) < 1e-12) return;
      const double t = (pos - orig) / dir;
      if (t > 0 && t < best) best = t;
    };
    wall(d.x() > 0 ? half_x : -half_x, o.x(), d.x());
    wall(d.y() > 0 ? half_y : -half_y, o.y(), d.y());
    const Vec2 o2 = o.head<2>(), d2 = d.head<2>();
    const double a = d2.squaredNorm();
    if (a > 1e-12) {
      for (const Vec3& p : pillars) {
        const Vec2 m = o2 - p.head<2>();
        const double b = m.dot(d2), q = m.squaredNorm() - p.z() * p.z();
        const double disc = b * b - a * q;
        if (disc < 0) continue;
        const double t = (-b - std::sqrt(disc)) / a;
        if (t > 0 && t < best) best = t;
      }
    }
    return best;
  }
};

Isometry3 CameraPose(double yaw_deg) {
  // base_link at the origin; optical frame: z forward, x right, y down; pitched 15 deg up.
  Mat3 R_base_opt;
  R_base_opt << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  Isometry3 T = Isometry3::Identity();
  T.linear() = Eigen::AngleAxisd(DegToRad(yaw_deg), Vec3::UnitZ()).toRotationMatrix() *
               Eigen::AngleAxisd(DegToRad(-15.0), Vec3::UnitY()).toRotationMatrix() * R_base_opt;
  T.translation() = Vec3(0.12, yaw_deg > 0 ? 0.1 : -0.1, 0.2);
  return T;
}

// The depth points (map frame) of a D435 at T, every `stride`-th pixel, depth 0.2 .. 6 m.
Points3f DepthPoints(const Scene& s, const Isometry3& T, int stride) {
  const int w = 848, h = 480;
  const double f = 424.0 / std::tan(DegToRad(43.5));
  Points3f pts;
  for (int v = 0; v < h; v += stride)
    for (int u = 0; u < w; u += stride) {
      const Vec3 ray_opt((u - (w - 1) / 2.0) / f, (v - (h - 1) / 2.0) / f, 1.0);
      const Vec3 d = T.linear() * ray_opt;
      const double t = s.Cast(T.translation(), d);
      if (!(t >= 0.2 && t <= 6.0)) continue;  // t is the z-depth since ray_opt.z == 1
      pts.push_back((T.translation() + t * d).cast<float>());
    }
  return pts;
}

io::ScanRecord Scan(const Scene& s) {
  io::ScanRecord r;
  r.angle_min_rad = -DegToRad(135.0);
  r.angle_increment_rad = DegToRad(0.25);
  r.range_min_m = 0.1;
  r.range_max_m = 30.0;
  r.ranges_m.resize(1081);
  for (int i = 0; i < 1081; ++i) {
    const double a = r.Angle(i);
    r.ranges_m[i] = static_cast<float>(s.Cast(Vec3(0.12, 0, 0.3), Vec3(std::cos(a), std::sin(a), 0)));
  }
  return r;
}

struct Inputs {
  Scene scene;
  io::ScanRecord scan;
  Points3f left, right;
  Isometry3 T_left, T_right, T_laser;
  explicit Inputs(int stride)
      : scan(Scan(scene)), T_left(CameraPose(40.0)), T_right(CameraPose(-40.0)), T_laser(Isometry3::Identity()) {
    left = DepthPoints(scene, T_left, stride);
    right = DepthPoints(scene, T_right, stride);
    T_laser.translation() = Vec3(0.12, 0, 0.3);
  }
  CostmapUpdateInput Input() const {
    CostmapUpdateInput in;
    in.scans.push_back({T_laser, &scan});
    in.cameras.push_back({T_left, DegToRad(87.0), &left});
    in.cameras.push_back({T_right, DegToRad(87.0), &right});
    return in;
  }
};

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

// ---- The baseline ---------------------------------------------------------------------------
class BaselineCostmap {
 public:
  BaselineCostmap() : n_(400), res_(0.05), origin_(-10.0, -10.0), lidar_(n_ * n_, 0.f), camera_(n_ * n_, 0.f),
                      fused_(n_ * n_, CellState::kUnknown) {}
  void Update(const CostmapUpdateInput& in) {
    for (const auto& s : in.scans) {
      const Vec2 o = s.T_map_laser.translation().head<2>();
      for (std::size_t i = 0; i < s.scan->ranges_m.size(); ++i) {
        const double r = s.scan->ranges_m[i];
        const bool ret = std::isfinite(r) && r < s.scan->range_max_m;
        const double a = s.scan->Angle(i);
        const Vec2 end = o + Vec2(std::cos(a), std::sin(a)) * (ret ? r : 10.0);
        Ray(lidar_, o, end, ret);
      }
    }
    for (const auto& c : in.cameras) {
      const Vec2 o = c.T_map_cam.translation().head<2>();
      for (const Vec3f& p : *c.points_map) {
        const bool band = p.z() >= 0.05f && p.z() <= 1.5f;
        Ray(camera_, o, p.head<2>().cast<double>(), band);
      }
    }
    for (std::size_t i = 0; i < fused_.size(); ++i) {
      const double pl = 1.0 / (1.0 + std::exp(-lidar_[i])), pc = 1.0 / (1.0 + std::exp(-camera_[i]));
      const bool occ = 255.0 * pl >= 128.0 || 255.0 * pc >= 128.0;
      fused_[i] = occ ? CellState::kOccupied : (lidar_[i] != 0.f || camera_[i] != 0.f ? CellState::kFree : CellState::kUnknown);
    }
  }
  const std::vector<CellState>& fused() const { return fused_; }

 private:
  // Bresenham from o to end; misses on the way, a hit at the end when `hit`.
  void Ray(std::vector<float>& L, const Vec2& o, const Vec2& end, bool hit) {
    int x0 = static_cast<int>(std::floor((o.x() - origin_.x()) / res_)), y0 = static_cast<int>(std::floor((o.y() - origin_.y()) / res_));
    const int x1 = static_cast<int>(std::floor((end.x() - origin_.x()) / res_)), y1 = static_cast<int>(std::floor((end.y() - origin_.y()) / res_));
    const int dx = std::abs(x1 - x0), dy = -std::abs(y1 - y0), sx = x0 < x1 ? 1 : -1, sy = y0 < y1 ? 1 : -1;
    int err = dx + dy;
    for (;;) {
      const bool inside = x0 >= 0 && y0 >= 0 && x0 < n_ && y0 < n_;
      if (x0 == x1 && y0 == y1) {
        if (inside) L[y0 * n_ + x0] = hit ? std::min(L[y0 * n_ + x0] + 0.85f, 2.0f) : std::max(L[y0 * n_ + x0] - 0.4f, -1.2f);
        break;
      }
      if (inside) L[y0 * n_ + x0] = std::max(L[y0 * n_ + x0] - 0.4f, -1.2f);
      const int e2 = 2 * err;
      if (e2 >= dy) { err += dy; x0 += sx; }
      if (e2 <= dx) { err += dx; y0 += sy; }
    }
  }
  int n_;
  double res_;
  Vec2 origin_;
  std::vector<float> lidar_, camera_;
  std::vector<CellState> fused_;
};

void BM_CostmapUpdateBaseline(benchmark::State& state) {
  const Inputs in(static_cast<int>(state.range(0)));
  BaselineCostmap map;
  const CostmapUpdateInput input = in.Input();
  for (auto _ : state) {
    map.Update(input);
    benchmark::DoNotOptimize(map.fused().data());
  }
  state.counters["camera_points"] = static_cast<double>(in.left.size() + in.right.size());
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
