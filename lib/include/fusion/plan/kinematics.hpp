#pragma once
// Differential-drive (unicycle) kinematics of the paper and of Fox et al.:
//   x' = v cos(theta), y' = v sin(theta), theta' = omega,
// rolled out for constant (v, omega) over a horizon at a fixed step.
#include <cmath>
#include <utility>
#include <vector>

#include "fusion/core/types.hpp"

namespace fusion::plan {

/// A velocity command of base_link: forward speed and yaw rate.
struct Velocity {
  double v_mps = 0.0;
  double omega_radps = 0.0;
};

enum class Integration {
  /// The paper's discretisation with the sampling time: x_{k+1} = x_k + v cos(theta_k) dt,
  /// y_{k+1} = y_k + v sin(theta_k) dt, theta_{k+1} = theta_k + omega dt (first-order error).
  kEuler,
  /// Fox et al.'s exact circular arc for constant (v, omega) over each step (no discretisation error).
  kExactArc,
};

/// Closed-form pose after t_s seconds of constant (v, omega) from `start` (the circular arc, or
/// the straight line when omega == 0).
Pose2 ArcPose(const Pose2& start, const Velocity& u, double t_s);

/// Rolls out n_steps steps of dt_s from `start`, calling visit(k, x, y, theta, cos_theta, sin_theta)
/// for k = 1..n_steps (k = 0 is `start` and is not visited); visit returns false to stop early.
/// theta is not wrapped.
/// Uses a rotation recurrence instead of sin/cos per step (this is the planner's hot loop).
/// The same with cos/sin of the start heading and of the step's turn (omega dt_s) given: the DWA
/// evaluates many samples from one start and one turn per omega sample.
template <typename Visit>
void RollOutWith(const Pose2& start, double cos_start, double sin_start, const Velocity& u, double dt_s,
                 double cos_turn, double sin_turn, int n_steps, Integration integration, Visit&& visit) {
  const double dth = u.omega_radps * dt_s;
  const double cd = cos_turn, sd = sin_turn;
  double c = cos_start, s = sin_start;
  double x = start.x, y = start.y, th = start.theta;
  // Exact arc: displacement over one step in the frame of the step's start heading.
  double ax = u.v_mps * dt_s, ay = 0.0;
  if (integration == Integration::kExactArc && std::abs(dth) > 1e-12) {
    const double rad = u.v_mps / u.omega_radps;
    ax = rad * sd;
    ay = rad * (1.0 - cd);
  }
  for (int k = 1; k <= n_steps; ++k) {
    x += c * ax - s * ay;
    y += s * ax + c * ay;
    th += dth;
    const double c2 = c * cd - s * sd;
    s = s * cd + c * sd;
    c = c2;
    if (!visit(k, x, y, th, c, s)) return;
  }
}

template <typename Visit>
void RollOut(const Pose2& start, const Velocity& u, double dt_s, int n_steps, Integration integration,
             Visit&& visit) {
  const double dth = u.omega_radps * dt_s;
  RollOutWith(start, std::cos(start.theta), std::sin(start.theta), u, dt_s, std::cos(dth), std::sin(dth), n_steps,
              integration, std::forward<Visit>(visit));
}

/// The n_steps + 1 poses (start included) of a roll-out; theta wrapped to (-pi, pi].
std::vector<Pose2> SimulateTrajectory(const Pose2& start, const Velocity& u, double dt_s, int n_steps,
                                      Integration integration);

}  // namespace fusion::plan
