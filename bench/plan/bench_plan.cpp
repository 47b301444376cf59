// One DWA control cycle of the paper's planner: 21 x 41 velocity samples, a 2 s horizon at
// 0.05 s, on a 20 m x 20 m map at 5 cm. BM_DwaCycle reads clearances from the distance field;
// BM_DwaCycleNaive is the textbook cycle a user would otherwise write (every trajectory pose
// against every obstacle point, as PythonRobotics does), fed the obstacle cells within reach of
// the cycle (naive::ReachM), as any local window would. BM_DwaTick / BM_DwaTickNaive are the whole
// control tick: ours computes the distance field of the window within reach, then the cycle; the
// textbook one gathers the obstacle points of the same window, then its cycle. tests/plan checks
// both choose the same (v, omega) on fixed inputs, also from the cropped window. BM_DwaCycleWithPeople is BM_DwaCycle
// with five moving people (predicted discs, time to collision).
#include <benchmark/benchmark.h>

#include <random>

#include "fusion/plan/dwa.hpp"
#include "fusion/plan/global_planner.hpp"
#include "naive_dwa.hpp"

namespace fusion::plan {
namespace {

// A 20 m x 20 m room at 5 cm: walls, and 40 boxes of 0.2..0.8 m (seeded), none within 1.2 m of
// the robot at the centre.
const PlanningGrid& World() {
  static const PlanningGrid grid = [] {
    PlanningGrid g = MakeEmptyGrid(20.0, 20.0, 0.05, Vec2(-10.0, -10.0));
    g.AddBox({-10.0, -10.0}, {10.0, -9.9});
    g.AddBox({-10.0, 9.9}, {10.0, 10.0});
    g.AddBox({-10.0, -10.0}, {-9.9, 10.0});
    g.AddBox({9.9, -10.0}, {10.0, 10.0});
    std::mt19937 rng(42);
    std::uniform_real_distribution<double> pos(-9.0, 9.0), size(0.2, 0.8);
    for (int placed = 0; placed < 40;) {
      const Vec2 lo(pos(rng), pos(rng));
      const Vec2 hi = lo + Vec2(size(rng), size(rng));
      if ((0.5 * (lo + hi)).norm() < 1.2 + 0.6) continue;
      g.AddBox(lo, hi);
      ++placed;
    }
    // A box 0.7 m ahead of the robot, within reach of most trajectories.
    g.AddBox({0.9, -0.1}, {1.3, 0.6});
    g.UpdateDistance();
    return g;
  }();
  return grid;
}

DwaInput Input(const PlanningGrid& g) {
  DwaInput in;
  in.pose_map = {0.0, 0.0, 0.3};
  in.current = {0.3, 0.2};
  in.target_map = {6.0, 4.0};
  in.grid = g.View();
  return in;
}

DwaOptions Options() {
  DwaOptions o;  // the defaults: 21 x 41 samples, 2 s at 0.05 s, circle r = 0.2 m
  // A wider window than one step allows, so trajectories reach the boxes (worst case for both).
  o.accel_v_mps2 = 3.0;
  o.accel_omega_radps2 = 15.0;
  return o;
}

void BM_DwaCycle(benchmark::State& state) {
  const PlanningGrid& g = World();
  const DwaOptions o = Options();
  const FootprintModel fp(o.footprint, g.resolution_m);
  const DwaInput in = Input(g);
  DwaResult r;
  for (auto _ : state) {
    r = RunDwa(o, fp, in);
    benchmark::DoNotOptimize(r.command);
  }
  state.counters["samples"] = r.sample_count;
  state.counters["admissible"] = r.admissible_count;
  state.counters["v"] = r.command.v_mps;
  state.counters["omega"] = r.command.omega_radps;
}
BENCHMARK(BM_DwaCycle)->Unit(benchmark::kMillisecond);

// Five people around the robot, 1-3.5 m away, walking at 0.3-1.1 m/s across, towards and along
// its way (tracker-like covariances): every one of them is within reach of some trajectory.
std::vector<MovingObstacle> People() {
  std::vector<MovingObstacle> people;
  auto add = [&](Vec2 p, Vec2 v) {
    MovingObstacle ob;
    ob.position_m = p;
    ob.velocity_mps = v;
    ob.covariance.diagonal() << 0.01, 0.01, 0.04, 0.04;
    people.push_back(ob);
  };
  add({1.5, 1.5}, {0.0, -0.8});   // crossing from the left
  add({2.5, -1.0}, {-0.2, 1.1});  // crossing from the right
  add({3.5, 1.0}, {-1.0, -0.3});  // coming head-on
  add({1.0, -1.2}, {0.5, 0.1});   // walking alongside
  add({-1.0, 1.0}, {0.3, 0.0});   // behind, slow
  return people;
}

// Arg: the prediction horizon in seconds (4: the default; 2: the roll-outs' own horizon, where
// fewer samples are refused early and more are checked to the end).
void BM_DwaCycleWithPeople(benchmark::State& state) {
  const PlanningGrid& g = World();
  DwaOptions o = Options();
  o.prediction.horizon_s = static_cast<double>(state.range(0));
  const FootprintModel fp(o.footprint, g.resolution_m);
  DwaInput in = Input(g);
  in.moving_obstacles = People();
  DwaResult r;
  for (auto _ : state) {
    r = RunDwa(o, fp, in);
    benchmark::DoNotOptimize(r.command);
  }
  state.counters["people"] = r.moving_obstacles_used;
  state.counters["admissible"] = r.admissible_count;
  state.counters["rejected_by_people"] = r.moving_rejected_count;
  state.counters["v"] = r.command.v_mps;
  state.counters["omega"] = r.command.omega_radps;
}
BENCHMARK(BM_DwaCycleWithPeople)->Arg(4)->Arg(2)->Unit(benchmark::kMillisecond);

void BM_DwaCyclePolygon(benchmark::State& state) {
  const PlanningGrid& g = World();
  DwaOptions o = Options();
  o.footprint.polygon_base = {{0.3, 0.2}, {-0.2, 0.2}, {-0.2, -0.2}, {0.3, -0.2}};
  const FootprintModel fp(o.footprint, g.resolution_m);
  const DwaInput in = Input(g);
  DwaResult r;
  for (auto _ : state) {
    r = RunDwa(o, fp, in);
    benchmark::DoNotOptimize(r.command);
  }
  state.counters["admissible"] = r.admissible_count;
}
BENCHMARK(BM_DwaCyclePolygon)->Unit(benchmark::kMillisecond);

void BM_DwaCycleNaive(benchmark::State& state) {
  const PlanningGrid& g = World();
  const DwaOptions o = Options();
  const DwaInput in = Input(g);
  std::vector<Vec2> obstacles;
  naive::ObstaclePointsNear(g, in.pose_map.translation(), naive::ReachM(o, g.resolution_m), &obstacles);
  DwaResult r;
  for (auto _ : state) {
    r = naive::NaiveDwa(o, obstacles, g.View(), in);
    benchmark::DoNotOptimize(r.command);
  }
  state.counters["obstacle_points"] = static_cast<double>(obstacles.size());
  state.counters["admissible"] = r.admissible_count;
  state.counters["v"] = r.command.v_mps;
  state.counters["omega"] = r.command.omega_radps;
}
BENCHMARK(BM_DwaCycleNaive)->Unit(benchmark::kMillisecond);

// The whole tick, ours: the distance field of the window the cycle can reach (crop of the
// obstacle grid + cv::distanceTransform), then the cycle on it.
void BM_DwaTick(benchmark::State& state) {
  const PlanningGrid& g = World();
  const DwaOptions o = Options();
  const FootprintModel fp(o.footprint, g.resolution_m);
  const double reach = naive::ReachM(o, g.resolution_m);
  DwaInput in = Input(g);
  DwaResult r;
  int cells = 0;
  for (auto _ : state) {
    const PlanningGrid window = naive::CropWindow(g, in.pose_map.translation(), reach);
    in.grid = window.View();
    r = RunDwa(o, fp, in);
    benchmark::DoNotOptimize(r.command);
    cells = window.width * window.height;
  }
  state.counters["window_cells"] = cells;
  state.counters["v"] = r.command.v_mps;
  state.counters["omega"] = r.command.omega_radps;
}
BENCHMARK(BM_DwaTick)->Unit(benchmark::kMillisecond);

// The whole tick, textbook: the obstacle points of the same window (buffer reused), then its cycle.
void BM_DwaTickNaive(benchmark::State& state) {
  const PlanningGrid& g = World();
  const DwaOptions o = Options();
  const double reach = naive::ReachM(o, g.resolution_m);
  const DwaInput in = Input(g);
  std::vector<Vec2> obstacles;
  DwaResult r;
  for (auto _ : state) {
    naive::ObstaclePointsNear(g, in.pose_map.translation(), reach, &obstacles);
    r = naive::NaiveDwa(o, obstacles, g.View(), in);
    benchmark::DoNotOptimize(r.command);
  }
  state.counters["obstacle_points"] = static_cast<double>(obstacles.size());
  state.counters["v"] = r.command.v_mps;
  state.counters["omega"] = r.command.omega_radps;
}
BENCHMARK(BM_DwaTickNaive)->Unit(benchmark::kMillisecond);

void BM_GlobalPlan(benchmark::State& state) {
  const PlanningGrid& g = World();
  GlobalPlannerOptions o;
  GlobalPath p;
  for (auto _ : state) {
    p = PlanGlobalPath(g.View(), {0.0, 0.0}, {8.5, 8.5}, o);
    benchmark::DoNotOptimize(p.points_map.data());  // an input-only use: the (T&) overload may clobber a double
  }
  state.counters["found"] = p.found;
  state.counters["expansions"] = p.expansions;
  state.counters["length_m"] = p.length_m;
}
BENCHMARK(BM_GlobalPlan)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace fusion::plan

BENCHMARK_MAIN();
