#pragma once
// BARN (Benchmark for Autonomous Robot Navigation, Perille et al., SSRR 2020): its 300 obstacle
// worlds as sim Worlds of vertical cylinders, the BARN Challenge task (start, goal, success
// radius, timeout) and the challenge's per-trial score. The geometry comes from
// datasets/barn/barn_cylinders_world_frame.csv (see datasets/barn/MANIFEST.md): Gazebo world
// frame, metres. Our runs are kinematic (no wheel slip, no odometry error): their figures are
// "BARN-2D", reported beside, never as, challenge scores.
#include <filesystem>
#include <map>
#include <vector>

#include "fusion/core/types.hpp"
#include "fusion/io/rig.hpp"
#include "fusion/sim/world.hpp"

namespace fusion::sim {

/// The BARN Challenge task (ICRA 2022-2025).
struct BarnTask {
  Pose2 start{-2.25, 3.0, 1.57};   ///< facing +y, metres / radians, Gazebo world frame
  Pose2 goal{-2.25, 13.0, 1.57};   ///< metres (the heading is not judged)
  double success_radius_m = 1.0;   ///< success: within this distance of the goal, metres
  double timeout_s = 100.0;        ///< seconds
  double cylinder_height_m = 2.0;  ///< height given to the obstacle cylinders, metres
};

/// The cylinders of every world in the CSV (`world_idx,x_m,y_m,radius_m,kind`), by world index.
/// Errors (kInvalidInput) name the file and line.
std::map<int, std::vector<Vec3>> ReadBarnCylinders(const std::filesystem::path& csv_path);

/// A World of the cylinders (x, y, radius) of one BARN world, the task's start and goal, and `rig`.
World BarnWorld(const std::vector<Vec3>& cylinders_xyr, const BarnTask& task, const io::Rig& rig);

/// The BARN Challenge per-trial score: 1[success] * OT / clip(T, a * OT, 8 * OT), with OT the
/// optimal time (path length / 2 m/s) and T the traversal time, seconds; a = 4 (2022, 2023) or
/// a = 2 (2024 on).
double BarnScore(bool success, double traversal_time_s, double optimal_time_s, double a);

}  // namespace fusion::sim
