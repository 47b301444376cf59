// Calibrating 3 cameras x 200 instants (synthetic single-marker observations of the paper's rig,
// 0.3 px corners): our pipeline (PnP, camera graph, Ceres bundle adjustment with covariance) and
// its parts, against the baseline a user would otherwise write: the paper's chain of EPnP poses
// per instant (c2_M_o * inv(c1_M_o)) averaged over instants.
#include <benchmark/benchmark.h>

#include "calib/synthetic_rig.hpp"
#include "fusion/calib/calibrate.hpp"

namespace {

using namespace fusion;
using namespace fusion::calib;

const testing::SyntheticSet& Set() {
  static const testing::SyntheticSet set = [] {
    testing::SyntheticOptions o;
    o.instants = 200;
    o.seed = 9;
    return testing::MakeSyntheticSet(o);
  }();
  return set;
}

void BM_CalibrateRig(benchmark::State& state) {
  const auto& set = Set();
  CalibrateOptions options;
  options.bundle.compute_covariance = state.range(0) != 0;
  double err_deg = 0.0;
  for (auto _ : state) {
    CalibrationResult r = CalibrateRig(set.names, set.models, set.observations, options);
    benchmark::DoNotOptimize(r.bundle.final_rms_px);
    err_deg = testing::RotationErrorDeg(r.T_cam_cam("cam_right", "cam_left"), set.T_ref_cam[2].inverse() * set.T_ref_cam[1]);
  }
  state.counters["views"] = static_cast<double>(set.observations.size());
  state.counters["pair_err_deg"] = err_deg;
}
BENCHMARK(BM_CalibrateRig)->Arg(1)->Arg(0)->ArgName("covariance")->Unit(benchmark::kMillisecond);

void BM_BundleOnly(benchmark::State& state) {
  const auto& set = Set();
  CalibrateOptions options;
  options.bundle.compute_covariance = false;
  options.bundle.max_iterations = 1;  // only to build views + initial values once
  const CalibrationResult init = CalibrateRig(set.names, set.models, set.observations, options);
  BundleProblem problem;
  problem.cameras = set.names;
  problem.models = set.models;
  problem.views = init.views;
  problem.T_ref_cam = init.graph.T_ref_cam;
  problem.T_ref_target = init.graph.T_ref_target;
  BundleOptions bundle;
  bundle.compute_covariance = false;
  for (auto _ : state) {
    BundleResult r = RunBundleAdjustment(problem, bundle);
    benchmark::DoNotOptimize(r.final_rms_px);
  }
}
BENCHMARK(BM_BundleOnly)->Unit(benchmark::kMillisecond);

// Baseline: the paper's method. Per instant, EPnP in both cameras, chain through the target,
// then the chordal mean of the chained poses (no adjustment, no outlier handling).
void BM_PaperEpnpChain(benchmark::State& state) {
  const auto& set = Set();
  PnpOptions epnp;
  epnp.method = PnpMethod::kEpnp;
  double err_deg = 0.0;
  for (auto _ : state) {
    std::vector<Isometry3> samples[3];
    Isometry3 T_ref_cam[3];
    std::map<TimeNs, Isometry3> ref_pose;
    for (const auto& obs : set.observations)
      if (obs.camera == "ref") ref_pose[obs.t_ns / 1'000'000] = SolvePnp(obs.targets[0], set.models[0], epnp).best().T_cam_target;
    for (const auto& obs : set.observations) {
      if (obs.camera == "ref") continue;
      const int c = obs.camera == "cam_left" ? 1 : 2;
      const auto it = ref_pose.find(obs.t_ns / 1'000'000);
      if (it == ref_pose.end()) continue;
      const PnpResult p = SolvePnp(obs.targets[0], set.models[c], epnp);
      if (p.ok) samples[c].push_back(it->second * p.best().T_cam_target.inverse());  // T_ref_cam
    }
    for (int c = 1; c < 3; ++c) {
      RobustMeanOptions plain;
      plain.max_iterations = 1;
      plain.outlier_sigmas = 1e9;
      T_ref_cam[c] = RobustMeanSe3(samples[c], plain).mean;
    }
    err_deg = testing::RotationErrorDeg(T_ref_cam[2].inverse() * T_ref_cam[1], set.T_ref_cam[2].inverse() * set.T_ref_cam[1]);
  }
  state.counters["pair_err_deg"] = err_deg;
}
BENCHMARK(BM_PaperEpnpChain)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
