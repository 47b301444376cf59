#pragma once
// The Dynamic Window Approach (Fox, Burgard, Thrun 1997) as the paper (Canh et al., "Obstacle
// avoidance algorithm") uses it:
//   V  = Vm ∩ Vd ∩ Va
//   Vm = [v_min, v_max] x [-omega_max, omega_max]                       (the robot's limits)
//   Vd = [v_c - a_v dt, v_c + a_v dt] x [w_c - a_w dt, w_c + a_w dt]    (reachable in one control step dt)
//   Va = {(v, w) : |v| <= sqrt(2 dis(v,w) v_b) and |w| <= sqrt(2 dis(v,w) w_b)}
//   G  = alpha heading + beta dist + gamma vel,
//        heading = 1 - theta/pi   (theta: angle between the final simulated heading and the
//                                  direction from the final position to the target),
//        dist    = d_o / r if d_o < r else 1   (d_o: smallest clearance along the trajectory),
//        vel     = v / v_max.
// dis(v, w) is the arc length along the simulated trajectory to the first pose whose footprint
// touches an obstacle (clearance <= contact_margin_m; infinite when none does within the horizon),
// read from the distance field.
//
// Moving obstacles (DwaInput::moving_obstacles, DwaOptions::prediction; none, or prediction
// disabled: the above exactly, bit for bit). Each sample is checked against every obstacle's
// predicted disc at the same future time (prediction.hpp):
//  * Hard constraint, the dynamic form of Va. Va assumes the robot brakes along the sample's curve;
//    for a static obstacle that is "dis covers the braking distance". A moving disc keeps moving
//    while the robot brakes, so neither "the whole trajectory must miss every disc" (a person
//    walking at a standing robot would make every sample inadmissible, standing still included)
//    nor "cut dis at the first contact" (the braking robot arrives later, possibly just when a
//    crossing person does) is right. What is checked is the manoeuvre Va promises: hold (v, omega)
//    for control_period_s, then brake along the same curve at brake_v / brake_omega. It is
//    inadmissible when, at a step before it has stopped, its footprint overlaps that step's disc
//    AND is deeper in it than the robot would be standing at its current pose (passive safety:
//    the robot is never moving into a person; standing still is always admissible, so a person
//    walking at the robot does not freeze the DWA, and a robot already inside an uncertain disc may
//    still move out of it). Except an escape: when the robot standing is hit by where the person
//    most likely walks (a mean disc, radius + personal space without the uncertainty, reaches its
//    footprint within the horizon: braking is no refuge), a sample whose roll-out, continued at its final
//    velocity up to prediction.horizon_s, misses every obstacle's mean disc (radius + personal
//    space, without the uncertainty) is admissible although braking on its curve would be
//    deeper in a disc: a robot braking in a crossing person's lane stops where the person walks,
//    one that goes on may be out of it in time (DwaSample::escape).
//  * Score: G += prediction.ttc_weight * people, people in [0, 1]: 0.5 t_c / H when the sample's
//    trajectory, then standing at its end up to H = max(prediction.horizon_s, horizon_s), first
//    overlaps a disc at t_c (time to collision), else 0.5 + 0.5 min(clearance, near_m) / near_m.
//    So stopping in a person's way is allowed but scores low: the robot yields before the way.
// Evasion: when a disc reaches the robot's current footprint within H (DwaResult::threatened) or
// the robot reverses, the window may reach down to prediction.evasion_v_min_mps (below
// v_min_mps, unless DwaInput::evasion_reverse is false), and those reverse samples must stay on
// observed free cells (no unknown cell, no contact with the map) for the whole roll-out.
// Cost: obstacles whose discs cannot reach a sample's bounding box (or are too far for its speed)
// are skipped; the others are checked step by step by squared distances (circle footprint) or
// stepped by the bound on how fast the clearance can change (polygon).
#include <limits>
#include <vector>

#include "fusion/core/types.hpp"
#include "fusion/plan/footprint.hpp"
#include "fusion/plan/grid_view.hpp"
#include "fusion/plan/kinematics.hpp"
#include "fusion/plan/prediction.hpp"

namespace fusion::plan {

/// How the three terms of G are scaled before weighting.
enum class Normalization {
  /// The paper: heading = 1 - theta/pi, dist = min(d_o / r, 1), vel = v / v_max (fixed scales).
  kFixed,
  /// Fox et al.: each term divided by its sum over the admissible samples of the window, so the
  /// weights act on relative differences within the current window.
  kWindow,
};

struct DwaOptions {
  double v_min_mps = 0.0;             ///< Vm: slowest forward speed, m/s (0: never reverse)
  double v_max_mps = 0.5;             ///< Vm: fastest forward speed, m/s
  double omega_max_radps = 1.5;       ///< Vm: |yaw rate| limit, rad/s
  double accel_v_mps2 = 0.5;          ///< Vd: linear acceleration (and deceleration) limit, m/s^2
  double accel_omega_radps2 = 3.0;    ///< Vd: angular acceleration limit, rad/s^2
  double brake_v_mps2 = 0.5;          ///< Va: v_b, the braking deceleration, m/s^2
  double brake_omega_radps2 = 3.0;    ///< Va: w_b, the angular braking deceleration, rad/s^2
  double control_period_s = 0.1;      ///< dt of Vd: time until the next command, s, in [0.001, 10]
  int v_samples = 21;                 ///< samples of v across the window (>= 1; 1 = its centre)
  int omega_samples = 41;             ///< samples of omega across the window (>= 1)
  double horizon_s = 2.0;             ///< simulated time of each trajectory, s
  double sim_step_s = 0.05;           ///< step of the simulated trajectory, s
  Integration integration = Integration::kEuler;  ///< the paper's Euler step or the exact arc
  // Weights and r: d_o is a minimum over the whole trajectory, so entering a gap or passing a corner
  // lowers dist at once while vel rises only by what one control step allows; with beta >= gamma
  // the robot stalls in front of 0.8 m gaps (tests/plan closed loop). These defaults pass them.
  double alpha = 0.8;                 ///< weight of heading, unitless
  double beta = 0.05;                 ///< weight of dist, unitless
  double gamma = 0.15;                ///< weight of vel, unitless
  double r_m = 0.15;                  ///< r: clearance at which dist saturates at 1, m
  Normalization normalization = Normalization::kFixed;  ///< the paper's or Fox's scaling
  Footprint footprint;                ///< circle (default radius 0.2 m) or polygon
  /// A pose touches an obstacle when its footprint's clearance is <= this, m: covers the grid's
  /// one-cell quantisation of clearances and the control period before braking starts (0: the
  /// bare footprint, exactly the paper's rule). A robot already inside the margin but not touching
  /// may move away: for it, a pose touches when it is closer than the start (or at <= 0).
  double contact_margin_m = 0.05;
  /// Va with the reaction delay: the command is held for control_period_s before braking, so
  /// dis - |v| dt and angle - |omega| dt must cover the braking (false: the paper's Va exactly,
  /// which lets a robot that brakes only at its next tick arrive at 0.5 m/s one control period
  /// deep into its braking distance: the paper room's seed 7 drove into a box it had marked).
  bool brake_after_control_period = true;
  /// Moving obstacles: the predicted discs, the time-to-collision term and evasion (see above).
  PredictionOptions prediction;

  /// The range of control_period_s: a control loop of 1 kHz at most (a loop run in simulated or
  /// log time ticks that often) and 0.1 Hz at least.
  static constexpr double kMinControlPeriodS = 1e-3, kMaxControlPeriodS = 10.0;

  int Steps() const;  ///< simulated steps per trajectory: round(horizon / step)
  /// Throws fusion::InputError naming the broken rule ("dwa.v_max_mps must be > v_min_mps", ...).
  void Validate() const;
};

/// The rectangle Vm ∩ Vd in (v, omega); empty when lo > hi in either axis.
struct VelocityWindow {
  double v_lo = 0.0, v_hi = 0.0;
  double omega_lo = 0.0, omega_hi = 0.0;
  bool Empty() const { return v_lo > v_hi || omega_lo > omega_hi; }
};

/// Vm ∩ Vd around the current velocity, with Vm's upper speed lowered to v_cap_mps when given
/// (slowing down for the goal); an empty window means the current velocity is outside what the
/// limits can reach in one step.
VelocityWindow ComputeWindow(const DwaOptions& options, const Velocity& current,
                             double v_cap_mps = std::numeric_limits<double>::infinity());

/// Va: |v| <= sqrt(2 dis v_b) and |omega| <= sqrt(2 dis w_b) (dis may be +infinity). A polygon can
/// also touch by turning alone, which dis (an arc length) does not see: for a polygon footprint
/// the turn must also stop in the angle swept before contact, |omega| <= sqrt(2 angle w_b).
bool IsAdmissible(const DwaOptions& options, const Velocity& u, double dis_m,
                  double angle_to_contact_rad = std::numeric_limits<double>::infinity());

/// The sample values along one axis of the window: n evenly spaced values from lo to hi (both
/// included), or the centre when n == 1 or lo == hi.
std::vector<double> SampleAxis(double lo, double hi, int n);

/// One trajectory's evaluation against the map.
struct TrajectoryEvaluation {
  double dis_m = std::numeric_limits<double>::infinity();  ///< arc length to the first contact
  double d_o_m = std::numeric_limits<double>::infinity();  ///< smallest footprint clearance, m (0 once in contact)
  double angle_to_contact_rad = std::numeric_limits<double>::infinity();  ///< heading change to the first contact
  Pose2 final_pose;  ///< pose at the end of the horizon (theta not wrapped)
  bool collides() const { return dis_m < std::numeric_limits<double>::infinity(); }
};

/// Rolls out (v, omega) from `start` and reads each pose's footprint clearance from the grid;
/// stops reading the map at the first contact. O(steps) lookups (O(steps * edge samples) for a
/// polygon near obstacles).
TrajectoryEvaluation EvaluateTrajectory(const GridView& grid, const FootprintModel& footprint,
                                        const DwaOptions& options, const Pose2& start, const Velocity& u);

/// One trajectory against the moving obstacles, as RunDwa checks each sample (see the top).
struct MovingEvaluation {
  double ttc_s = std::numeric_limits<double>::infinity();  ///< first overlap of the constant-(v, omega) trajectory, s
  bool contact = false;     ///< the hard constraint fails: braking along it overlaps a disc deeper than standing
  bool threatened = false;  ///< a predicted disc reaches the robot's footprint at `start` within the horizon
  bool escape = false;      ///< contact, but a mean disc hits the standing robot and this misses them all:
                            ///< admissible (file comment)
};
/// Rolls out (v, omega) from `start` over options.horizon_s and checks it against the predicted
/// discs of `obstacles` (options.prediction; disabled or none: the default, nothing found).
MovingEvaluation EvaluateAgainstMovingObstacles(const DwaOptions& options, const FootprintModel& footprint,
                                                const Pose2& start, const Velocity& u,
                                                const std::vector<MovingObstacle>& obstacles);

/// heading = 1 - theta / pi for a final pose and a target (map frame).
double HeadingTerm(const Pose2& final_pose, const Vec2& target_map);

struct DwaInput {
  Pose2 pose_map;                  ///< base_link in the map frame
  Velocity current;                ///< the robot's measured velocity
  Vec2 target_map = Vec2::Zero();  ///< heading target (a look-ahead point of the global path)
  GridView grid;                   ///< map + distance field
  /// Upper speed for this cycle, m/s (infinity: v_max); see ComputeWindow.
  double v_cap_mps = std::numeric_limits<double>::infinity();
  /// 0: any omega; +1: only omega >= 0; -1: only omega <= 0 (the oscillation guard's lock).
  int omega_sign_lock = 0;
  bool keep_samples = false;       ///< fill DwaResult::samples (for plots and tests)
  /// Moving obstacles in the map frame at this cycle's time (people from a tracker); empty: none.
  std::vector<MovingObstacle> moving_obstacles{};
  /// Evasion may reverse (below v_min_mps); false: it may only slow, turn or go forward (the
  /// navigator allows reversing only when no sideways way out exists).
  bool evasion_reverse = true;
};

struct DwaSample {
  Velocity u;
  double dis_m = 0.0, d_o_m = 0.0;
  double heading = 0.0, dist = 0.0, vel = 0.0;  ///< the terms as weighted (after normalisation)
  /// Moving obstacles: first time the constant-velocity trajectory overlaps a predicted disc, s
  /// (infinity: none within the horizon), and its term min(t_c, horizon) / horizon (0 without them).
  double ttc_s = std::numeric_limits<double>::infinity();
  double ttc = 0.0;
  bool moving_contact = false;  ///< inadmissible because of a moving obstacle (or, reversing, unseen space)
  bool escape = false;          ///< admissible only as an escape of a threatened robot (see the file comment)
  double G = -std::numeric_limits<double>::infinity();
  bool admissible = false;
};

struct DwaResult {
  bool found = false;         ///< an admissible sample was chosen (false: brake, nothing is safe)
  Velocity command;           ///< the chosen (v, omega); when !found, the strongest braking in Vd
  DwaSample best;             ///< the chosen sample's terms, G, dis and d_o
  VelocityWindow window;      ///< Vm ∩ Vd of this cycle
  int sample_count = 0;       ///< samples evaluated
  int admissible_count = 0;   ///< samples in Va (and passing the sign lock)
  double min_clearance_m = std::numeric_limits<double>::infinity();  ///< smallest d_o over admissible samples
  int moving_obstacles_used = 0;  ///< moving obstacles considered this cycle (0: the static DWA ran)
  int moving_rejected_count = 0;  ///< samples admissible by the map but not by the moving obstacles
  /// A predicted disc reaches the robot's current footprint within the horizon (evasion allowed).
  bool threatened = false;
  std::vector<Pose2> best_trajectory;  ///< the chosen trajectory's poses (start included)
  std::vector<DwaSample> samples;      ///< all samples when DwaInput::keep_samples
};

/// One DWA control cycle. Ties in G go to the first sample in (v ascending, omega ascending)
/// order. Cost: v_samples * omega_samples roll-outs of Steps() poses, one distance lookup each.
DwaResult RunDwa(const DwaOptions& options, const DwaInput& input);
/// The same with a footprint model prepared once by the caller (saves its allocation per cycle).
DwaResult RunDwa(const DwaOptions& options, const FootprintModel& footprint, const DwaInput& input);

}  // namespace fusion::plan
