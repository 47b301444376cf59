#pragma once
// The simulated robot's motion (internal to the experiments module): its velocity tracks the
// command within the acceleration limits, then it moves along the arc. One model for the closed
// loop and for the judge's escape analysis.
#include <algorithm>

#include "fusion/plan/kinematics.hpp"

namespace fusion::sim::internal {

/// The velocity after dt_s of tracking `command` at accelerations up to a_v (m/s^2), a_w (rad/s^2).
inline plan::Velocity TrackCommand(const plan::Velocity& current, const plan::Velocity& command, double a_v,
                                   double a_w, double dt_s) {
  auto approach = [](double x, double target, double max_step) { return x + std::clamp(target - x, -max_step, max_step); };
  return {approach(current.v_mps, command.v_mps, a_v * dt_s), approach(current.omega_radps, command.omega_radps, a_w * dt_s)};
}

}  // namespace fusion::sim::internal
