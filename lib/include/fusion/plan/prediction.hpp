#pragma once
// Moving obstacles (people) for the planner: what a tracker hands over, and their prediction as
// discs at future times.
//
// A moving obstacle is a disc moving at constant velocity, with the covariance of its state
// [x, y, vx, vy] at the planning time. At t seconds ahead its predicted disc is centred at
// p + v t and has radius
//     R(t) = radius_m + personal_space_m + min(k_sigma * sigma(t), max_inflation_m),
//     sigma(t)^2 = largest eigenvalue of P(t),
//     P(t) = P_pp + t (P_pv + P_vp) + t^2 P_vv + (q t^3 / 3) I
// (the constant-velocity model's position covariance, plus a white-acceleration process noise of
// spectral density q = process_noise_m2ps3).
//
// The planner never depends on the tracker: the caller (a node, the simulator, a test) fills
// std::vector<MovingObstacle> in the map frame at the planning instant.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "fusion/core/types.hpp"
#include "fusion/plan/footprint.hpp"

namespace fusion::plan {

/// One moving obstacle in the map frame at the planning time.
struct MovingObstacle {
  Vec2 position_m = Vec2::Zero();    ///< centre, map frame, m
  Vec2 velocity_mps = Vec2::Zero();  ///< map frame, m/s
  /// Covariance of [x, y, vx, vy] (m^2, m^2/s, m^2/s^2 blocks); zero: known exactly.
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Zero();
  double radius_m = 0.3;  ///< radius of the obstacle's disc (a person: ~0.3), m
  /// The tracker's id, the same from one planning cycle to the next (-1: unknown). The navigator
  /// uses it to keep making way for the same person until they have passed.
  std::int64_t id = -1;
};

/// How moving obstacles are predicted and how the DWA treats them (DwaOptions::prediction).
struct PredictionOptions {
  /// false: moving obstacles are ignored (the static DWA, bit-identical to a cycle without them).
  bool enabled = true;
  double k_sigma = 2.0;  ///< disc inflation in standard deviations of the predicted position, unitless
  double max_inflation_m = 0.5;       ///< cap of k_sigma * sigma(t), m
  double process_noise_m2ps3 = 0.05;  ///< q: white-acceleration spectral density of the prediction, m^2/s^3
  /// Extra clearance kept to a person beyond touching (the robot "touches" a predicted disc when
  /// its footprint comes within this of the obstacle's uncertain disc), m.
  double personal_space_m = 0.1;
  /// How far ahead obstacles are predicted, s (at least dwa.horizon_s): after its roll-out a sample
  /// is taken to stand at its final pose up to here, for the hard constraint's standing phase, the
  /// time to collision and the threat that allows evasion; longer than the roll-out so that a
  /// robot sees a person walking at it early enough to get out of the way.
  double horizon_s = 4.0;
  /// delta: weight of the people term added to G. Its value, in [0, 1]: 0.5 t_c / H when the
  /// sample's constant-velocity trajectory, then standing at its end, first overlaps a predicted
  /// disc at t_c (the time to collision; H: the larger of horizon_s and dwa.horizon_s), and
  /// 0.5 + 0.5 min(c, near_m) / near_m when it never does (c: its smallest clearance to the discs),
  /// so that the robot gets out of a person's way before any sample would touch, unitless.
  double ttc_weight = 1.0;
  double near_m = 1.0;  ///< clearance to a predicted disc at which the people term saturates, m
  /// Evasion: when a predicted disc reaches the robot's current footprint within horizon_s (a
  /// person coming at the robot) or the robot is already reversing, the window's lower speed is
  /// lowered to this (if below dwa.v_min_mps). Reverse samples are admissible only if every pose of
  /// their trajectory stays on observed free cells (GridView::unknown). 0: never reverse, m/s (<= 0).
  double evasion_v_min_mps = -0.25;
  /// A person walking at the robot (its velocity within oncoming_angle_rad of the line from it to
  /// the robot) threatens the robot, and so makes it give way sideways (Navigator), when its
  /// predicted disc would reach the standing robot's footprint within this horizon rather than
  /// horizon_s: in a corridor a robot must leave the person's lane long before the person is
  /// close, or stand in it, s (>= horizon_s).
  double oncoming_horizon_s = 8.0;
  double oncoming_angle_rad = 0.6;  ///< see oncoming_horizon_s, rad (0 .. pi/2; 0: never oncoming)
  /// Throws fusion::InputError naming the key ("dwa.prediction.k_sigma must be >= 0", ...).
  void Validate() const;
};

/// sigma(t)^2: largest eigenvalue of the predicted position covariance P(t) (see above), m^2.
double PredictedPositionVariance(const MovingObstacle& obstacle, double t_s, double process_noise_m2ps3);

/// The predicted disc of `obstacle` t_s ahead: centre p + v t and radius R(t) (see above).
struct PredictedDisc {
  Vec2 centre_m = Vec2::Zero();
  double radius_m = 0.0;
};
PredictedDisc PredictDisc(const MovingObstacle& obstacle, double t_s, const PredictionOptions& options);

/// Clearance between the footprint at pose_map and a disc, m: (distance from the disc's centre to
/// the footprint's outline, negative when the centre is inside the footprint) - disc radius; <= 0
/// means they overlap. Exact for a circle and a polygon. O(polygon edges).
double FootprintDiscClearance(const Footprint& footprint, const Pose2& pose_map, const PredictedDisc& disc);

/// The stretch of floor a moving obstacle sweeps over horizon_s (a capsule: segment p -> p + v T,
/// radius radius_m + robot_radius_m + margin_m), for the global path's crossing cost
/// (GlobalPlannerOptions::crossing_cost_weight).
struct CostZone {
  Vec2 from_m = Vec2::Zero();  ///< map frame, m
  Vec2 to_m = Vec2::Zero();    ///< map frame, m
  double radius_m = 0.0;       ///< m
};
std::vector<CostZone> CrossingZones(const std::vector<MovingObstacle>& obstacles, double horizon_s,
                                    double robot_radius_m, double margin_m);

}  // namespace fusion::plan
