#include "fusion/plan/kinematics.hpp"

namespace fusion::plan {

Pose2 ArcPose(const Pose2& start, const Velocity& u, double t_s) {
  const double th1 = start.theta + u.omega_radps * t_s;
  if (std::abs(u.omega_radps) < 1e-12) {
    return {start.x + u.v_mps * t_s * std::cos(start.theta), start.y + u.v_mps * t_s * std::sin(start.theta),
            WrapAngle(th1)};
  }
  const double rad = u.v_mps / u.omega_radps;
  return {start.x + rad * (std::sin(th1) - std::sin(start.theta)),
          start.y - rad * (std::cos(th1) - std::cos(start.theta)), WrapAngle(th1)};
}

std::vector<Pose2> SimulateTrajectory(const Pose2& start, const Velocity& u, double dt_s, int n_steps,
                                      Integration integration) {
  std::vector<Pose2> poses;
  poses.reserve(static_cast<size_t>(n_steps) + 1);
  poses.push_back(start);
  RollOut(start, u, dt_s, n_steps, integration, [&](int, double x, double y, double th, double, double) {
    poses.push_back({x, y, WrapAngle(th)});
    return true;
  });
  return poses;
}

}  // namespace fusion::plan
