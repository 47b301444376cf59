#pragma once
// Internal to the plan module: the static DWA's roll-outs of a circle footprint, 8 samples at
// once with AVX-512 (RunDwa's hot loop). Each sample gets exactly what EvaluateTrajectory gives
// it, bit for bit: the same double operations in the same order, lane by lane (dwa_batch.cpp is
// compiled without FMA contraction), only without a branch per pose, the 8 samples' independent
// chains side by side and the distance field read by gathers
// (tests/plan: Dwa.BatchedRollOutsEqualEvaluateTrajectoryBitForBit).
#include "fusion/plan/dwa.hpp"

namespace fusion::plan::internal {

/// What the roll-outs of one cycle share.
struct CircleRollOuts {
  const GridView* grid = nullptr;
  double radius_m = 0.0;        ///< the circle footprint's radius
  double sim_step_s = 0.0;      ///< DwaOptions::sim_step_s
  int steps = 0;                ///< DwaOptions::Steps()
  Integration integration = Integration::kExactArc;
  double contact_margin_m = 0.0;  ///< DwaOptions::contact_margin_m
  Pose2 start;
  double start_clearance_m = 0.0;  ///< the footprint's clearance at `start` (ClearanceAt)
};

/// What EvaluateTrajectory would use for a circle `fp` under `o` from `start` (dwa.cpp).
CircleRollOuts MakeCircleRollOuts(const DwaOptions& o, const FootprintModel& fp, const GridView& grid,
                                  const Pose2& start);

/// Whether this CPU runs EvaluateCircleTrajectories (AVX-512F; elsewhere RunDwa evaluates the
/// samples one by one with EvaluateTrajectory, the same results).
bool BatchedRollOutsAvailable();

/// out[i] = EvaluateTrajectory(*r.grid, circle, options, r.start, u[i]) for i < n, 8 samples at
/// a time (FUSION_CHECK: BatchedRollOutsAvailable()).
void EvaluateCircleTrajectories(const CircleRollOuts& r, const Velocity* u, int n, TrajectoryEvaluation* out);

}  // namespace fusion::plan::internal
