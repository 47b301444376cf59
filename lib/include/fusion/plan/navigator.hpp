#pragma once
// What a robot needs around the DWA to reach a goal: a global path (re-planned when blocked or
// at a fixed rate) whose look-ahead point is the DWA's heading target, slowing down so it can
// stop at the goal, a goal tolerance in position and heading, stopping when nothing is admissible
// followed by a bounded number of recoveries (rotate in place towards free space, then back off;
// a robot that can do neither, e.g. a rectangle wedged between posts, backs out on the short arc
// whose free stretch ends where it can turn: FindEscapeArc), and a guard against oscillation.
//
// Moving obstacles (PlannerInput::moving_obstacles, dwa.prediction): the DWA checks them (dwa.hpp),
// the global path pays global.crossing_cost_weight through their predicted sweeps over
// global.crossing_horizon_s, waiting for a person to pass (the DWA stands still or finds nothing
// admissible because of a predicted disc) counts neither as stuck nor as lack of progress, a
// recovery never rotates or backs into a predicted disc, and when a person comes at the robot (a
// predicted disc reaches its footprint within dwa.prediction.horizon_s) a recovery ends and a
// robot that has reached its goal (or turns to its heading there) goes back to tracking without
// the goal's slow-down, so that the DWA's evasion moves it out of the way; it then returns.
//
// Navigator::Plan is a step function: a closed-loop simulator, a log replay and a ROS node call
// it once per control tick with the current pose, velocity and map. Its explicit state is the
// global path, the recovery phase and counters, and the oscillation guard.
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "fusion/core/time.hpp"
#include "fusion/plan/dwa.hpp"
#include "fusion/plan/global_planner.hpp"

namespace fusion::plan {

struct OscillationOptions {
  /// Sign flips of omega (each with |omega| above min_omega_radps) tolerated before the robot has
  /// moved reset_distance_m; one more flip locks the current turning direction.
  int max_flips = 2;
  double min_omega_radps = 0.1;   ///< smaller yaw rates do not count as a turning direction, rad/s
  double reset_distance_m = 0.3;  ///< travel that clears the flip count and the lock, m
  void Validate() const;
};

/// The guard against oscillation (after base_local_planner's oscillation flags, generalised to a
/// flip count): dithering left-right-left in place locks the turning direction until the robot
/// has moved on.
class OscillationGuard {
 public:
  explicit OscillationGuard(const OscillationOptions& options = {});
  /// Records the command sent at `pose_map`.
  void Update(const Pose2& pose_map, const Velocity& command);
  /// 0: no lock; +1 / -1: only omega >= 0 / <= 0 (DwaInput::omega_sign_lock).
  int Lock() const { return lock_; }
  int flips() const { return flips_; }
  void Reset();

 private:
  OscillationOptions options_;
  std::optional<Vec2> anchor_;  // where the flip count started
  int last_sign_ = 0;
  int flips_ = 0;
  int lock_ = 0;
};

struct NavigatorOptions {
  DwaOptions dwa;  ///< the local planner (its footprint is the robot's)
  /// robot_radius_m and safety_margin_m are overwritten by the footprint's inscribed radius and
  /// dwa.contact_margin_m: the path and the DWA share one clearance rule (IsClear).
  GlobalPlannerOptions global;
  OscillationOptions oscillation;
  /// The heading target is lookahead_m + |v| * dwa.horizon_s of arc length past the nearest path
  /// point: always beyond where the simulated trajectories end (the heading term is read at their
  /// final pose), and close enough not to cut corners at low speed, m, in (0, kMaxLookaheadM].
  double lookahead_m = 0.6;
  static constexpr double kMaxLookaheadM = 50.0;
  double replan_period_s = 2.0;       ///< re-plan the global path at least this often, s (also when blocked)
  double xy_goal_tolerance_m = 0.15;  ///< goal reached in position within this distance, m
  double yaw_goal_tolerance_rad = 0.15;  ///< and in heading within this angle, rad (>= pi: heading ignored)
  double goal_rotate_gain = 2.0;  ///< yaw rate per rad of heading error when turning to the goal heading, 1/s
  /// Consecutive time without admissible motion (nothing admissible, or only standing still) that
  /// starts a recovery, s.
  double stuck_timeout_s = 1.0;
  /// Or: moving less than progress_distance_m within progress_timeout_s starts a recovery.
  double progress_timeout_s = 8.0;    ///< s
  double progress_distance_m = 0.15;  ///< m
  /// When the robot stalls on its path (stuck or no progress), the path's narrowest point ahead
  /// becomes a keep-out disc of this radius and the path is re-planned around it before any
  /// recovery; the discs are kept (so the robot does not come back to a gap it cannot pass) until
  /// no path avoids them all, m.
  double stall_keepout_radius_m = 0.2;
  int max_keepouts = 8;  ///< at most this many keep-out discs at once (0: never re-plan around a stall)
  int max_recovery_attempts = 3;            ///< recoveries without progress before reporting failure
  double recovery_reset_distance_m = 1.0;   ///< travel after a recovery that resets the attempt count, m
  double recovery_omega_radps = 0.8;        ///< yaw rate of the in-place rotation, rad/s
  double recovery_yaw_tolerance_rad = 0.1;  ///< the rotation ends this close to the free direction, rad
  double recovery_rotate_timeout_s = 6.0;   ///< s
  double free_space_range_m = 3.0;          ///< how far rays look for free space, m
  double backoff_speed_mps = 0.1;           ///< speed of backing off (driven as -backoff_speed_mps), m/s
  double backoff_distance_m = 0.3;          ///< m
  double backoff_timeout_s = 5.0;           ///< s
  /// A failed navigator tries again when the situation has changed since it failed (or last
  /// tried): the robot moved failed_retry_distance_m (for a goal off the map: and the map, moved
  /// with the robot as a rolling window is, would hold it), or its map observed
  /// failed_retry_new_cells more cells; at most once per
  /// failed_retry_period_s. A try is one global re-plan: a path resumes tracking (with the
  /// recoveries counted afresh), none leaves it failed (no recoveries are replayed).
  double failed_retry_period_s = 2.0;    ///< s, > 0
  double failed_retry_distance_m = 0.5;  ///< m, > 0
  int failed_retry_new_cells = 200;      ///< cells, >= 1
  /// Throws fusion::InputError naming the broken rule.
  void Validate() const;
};

/// One control tick's input.
struct PlannerInput {
  TimeNs t_ns = 0;    ///< the tick's time (monotonic)
  Pose2 pose_map;     ///< base_link in the map frame
  Velocity velocity;  ///< measured (or last commanded) velocity
  GridView grid;      ///< the map and its distance field at this instant
  /// The map for the global planner, when it is not `grid`: a node with a map-sized costmap gives
  /// `grid` as a window around the robot (the DWA, the path and recovery checks read only a few
  /// metres) and the whole map's distance field only when the navigator re-plans. Called at most
  /// once per Plan, and only to re-plan; the view must stay valid until Plan returns. Empty: `grid`.
  std::function<GridView()> global_grid = nullptr;
  bool keep_samples = false;  ///< keep the DWA's samples in the output (plots)
  /// A periodic re-plan (the path is still clear, replan_period_s has passed) is not computed in
  /// this tick but requested (PlannerOutput::replan_request), for the caller to compute off the
  /// control thread (PlanRequestedPath) and hand back with Navigator::AcceptGlobalPath; the path
  /// is followed meanwhile. A blocked path, no path, the end of a recovery and a stall are still
  /// re-planned in the tick. False: every re-plan in the tick (a simulator's determinism).
  bool defer_periodic_replan = false;
  /// People and other moving obstacles in the map frame at t_ns (a tracker's output); empty: none.
  std::vector<MovingObstacle> moving_obstacles{};
};

enum class NavState {
  kTracking,         ///< following the global path with the DWA
  kRotatingToGoal,   ///< in position, turning to the goal heading
  kRecoveryRotate,   ///< recovery: rotating in place towards free space
  kRecoveryBackoff,  ///< recovery: backing off (straight, or on an escape arc)
  kReached,          ///< goal reached (command zero)
  kFailed,  ///< the goal off the map, or recoveries exhausted (command: brake; retried when the situation
            ///< changes)
};
const char* ToString(NavState state);

/// A global re-plan for the caller to run (PlannerInput::defer_periodic_replan).
struct GlobalPlanRequest {
  TimeNs t_ns = 0;  ///< the tick that asked (identifies the request)
  Vec2 start_map = Vec2::Zero();
  Vec2 goal_map = Vec2::Zero();
  std::vector<Keepout> keepouts;  ///< where the robot stalled
  GlobalPlannerOptions options;
  std::vector<CostZone> crossing_zones;  ///< moving obstacles' predicted sweeps (costly cells)
};

/// What a request gave.
struct GlobalPlanResult {
  GlobalPlanRequest request;
  GlobalPath path;
  bool keepouts_dropped = false;  ///< no path avoided the keep-out discs: planned without them
};

/// Runs a request on `grid` (the whole map's view) as the navigator's own re-plan does: around
/// the keep-out discs, and without them if no path avoids them all.
GlobalPlanResult PlanRequestedPath(const GridView& grid, const GlobalPlanRequest& request);

struct PlannerOutput {
  Velocity command;  ///< what to send now (always within the acceleration limits)
  NavState state = NavState::kFailed;
  bool dwa_ran = false;  ///< dwa holds this tick's DWA cycle
  DwaResult dwa;
  bool replanned = false;          ///< the global path was re-planned this tick
  Vec2 target_map = Vec2::Zero();  ///< the heading target (look-ahead point)
  int recovery_attempts = 0;
  int oscillation_lock = 0;  ///< the lock applied to this tick's DWA
  std::string event;         ///< what changed this tick ("recovery 1: rotate", "no path: ...", ...)
  /// The robot waits for a moving obstacle: the DWA stood still or found nothing admissible, and
  /// some samples were refused because of predicted discs (not counted as stuck).
  bool yielding = false;
  /// With PlannerInput::defer_periodic_replan: the re-plan this tick asks the caller to run.
  std::optional<GlobalPlanRequest> replan_request;
};

class Navigator {
 public:
  /// Validates the options (InputError naming the rule) and sets the goal (map frame).
  Navigator(const NavigatorOptions& options, const Pose2& goal_map);

  /// One control tick. Never throws for a hard situation: it reports kFailed instead.
  PlannerOutput Plan(const PlannerInput& input);

  NavState state() const { return state_; }
  const GlobalPath& path() const { return path_; }
  /// Installs the result of the newest replan_request (an older one, one of another goal, or one
  /// overtaken by a re-plan in a tick is ignored: returns false); a request that found no path
  /// changes nothing (the path in use was clear when it was asked for).
  bool AcceptGlobalPath(const GlobalPlanResult& result);
  /// Keep-out discs of the places where the robot stalled (the path avoids them).
  const std::vector<Keepout>& keepouts() const { return keepouts_; }
  const Pose2& goal() const { return goal_; }
  const NavigatorOptions& options() const { return options_; }

 private:
  /// in.global_grid's view (made once per Plan), or in.grid.
  const GridView& GlobalGrid(const PlannerInput& in);
  bool Replan(const PlannerInput& in, PlannerOutput& out);
  bool ReplanAroundStall(const PlannerInput& in, PlannerOutput& out);
  void StartRecovery(const PlannerInput& in, PlannerOutput& out);
  /// Progress is measured afresh from `pos` at t_ns (no stall, no oscillation so far).
  void ResetProgress(const Vec2& pos, TimeNs t_ns);
  Velocity Limit(const Velocity& desired, const Velocity& current) const;
  Velocity Brake(const Velocity& current) const;
  double FreeDirection(const PlannerInput& in, const Vec2& toward_map) const;
  bool RotationIsFree(const PlannerInput& in, double to_theta) const;
  bool BackoffIsFree(const PlannerInput& in) const;
  /// The DWA's options for checking a backing manoeuvre of length_m at speed_mps, in steps of at
  /// most step_s, with the bare footprint (no contact margin).
  DwaOptions BackingOptions(double length_m, double speed_mps, double step_s) const;
  /// A robot that can neither turn towards free space nor back off straight (a rectangle wedged
  /// between obstacles): the backward arc (or shorter straight backing) whose free stretch, swept
  /// with the bare footprint, ends where turning towards recovery_theta_ is free, else where the
  /// footprint is clearest (only if clearer than now). The command and the stretch's length.
  struct EscapeArc {
    Velocity command;
    double length_m = 0.0;
  };
  std::optional<EscapeArc> FindEscapeArc(const PlannerInput& in) const;
  /// The free stretch (arc length, m, at most length_m) of backing on `command` from `from`,
  /// the bare footprint checked every sim step, people's predicted discs too.
  double FreeBackingLength(const PlannerInput& in, const Pose2& from, const Velocity& command,
                           double length_m) const;
  void EndRecovery(const PlannerInput& in, PlannerOutput& out, const std::string& why);
  /// Records the situation a failure (or a failed retry) was met in; `off_map`: the global grid
  /// the goal lay outside of (a motion retries only once that grid, moved with the robot as a
  /// rolling window is, would hold the goal).
  void MarkFailed(const PlannerInput& in, const GridView* off_map = nullptr);
  /// What changed since then, when a retry is due (failed_retry_*); empty: nothing (or too soon).
  std::string RetryReason(const PlannerInput& in) const;
  /// The moving obstacles' predicted sweeps for the global path (none when prediction is off).
  std::vector<CostZone> Zones(const PlannerInput& in) const;
  /// The moving obstacle whose predicted disc reaches the standing robot's footprint first: within
  /// dwa.prediction.horizon_s, or oncoming_horizon_s for one walking at the robot; none: no threat.
  const MovingObstacle* FirstThreat(const PlannerInput& in) const;
  /// FirstThreat, or else the person the robot is making way for (way_id_) while they still come
  /// at it: a track's velocity swings with its detections, and a robot that stops making way
  /// whenever the prediction misses it by a few centimetres turns back into the person's lane.
  const MovingObstacle* Threat(const PlannerInput& in) const;
  /// Where to go out of the way of `threat`: sideways off its line far enough for it to pass,
  /// else backwards, on observed cells reachable in a straight line with the path's clearance
  /// (`backwards` says which); none: no such point. The side is kept while making way for the
  /// same person (unless the robot is clearly on the other side of the line); a new one is the
  /// robot's side of the line when it is clearly on one, else the side it is heading to, else the
  /// side with more room, the robot's right on a tie.
  std::optional<Vec2> EscapePoint(const PlannerInput& in, const MovingObstacle& threat, bool& backwards);
  /// The DWA towards out.target_map (making_way: no slow-down for the goal; reverse: evasion may
  /// reverse), recorded in out.dwa.
  Velocity RunLocalPlanner(const PlannerInput& in, PlannerOutput& out, const FootprintModel& fp,
                           bool making_way, bool reverse, double goal_dist);
  /// The DWA's command towards EscapePoint (out.target_map, out.event set); none: no escape point.
  /// A way out ahead (within 1 rad) or straight behind (within ~30 deg) is driven to on the arc
  /// through it (PursueEscape) when that arc is admissible for the map and the predicted people.
  std::optional<Velocity> MakeWay(const PlannerInput& in, const MovingObstacle& threat, PlannerOutput& out,
                                  const FootprintModel& fp);
  /// The arc through `escape` (pure pursuit; backwards when it lies behind), one control step at
  /// the acceleration limits; none when it is not admissible (RunDwa's checks: braking distance
  /// to the map, the predicted people's discs) or the way out is neither ahead nor behind.
  std::optional<Velocity> PursueEscape(const PlannerInput& in, const Vec2& escape) const;

  NavigatorOptions options_;
  Pose2 goal_;
  const FootprintModel& Footprint(double resolution_m);
  std::optional<FootprintModel> footprint_;  // prepared for the grid resolution of the last tick
  double footprint_res_ = 0.0;
  NavState state_ = NavState::kTracking;
  GlobalPath path_;
  size_t path_index_ = 0;
  std::vector<Keepout> keepouts_;  // where the robot stalled (map frame)
  std::optional<TimeNs> last_plan_t_;
  std::optional<TimeNs> stuck_since_;
  TimeNs progress_t_ = 0;
  Vec2 progress_anchor_ = Vec2::Zero();
  bool progress_started_ = false;
  int recovery_attempts_ = 0;
  Vec2 recovery_end_ = Vec2::Zero();
  TimeNs phase_start_t_ = 0;
  Pose2 phase_start_pose_;
  double recovery_theta_ = 0.0;
  std::optional<EscapeArc> escape_;  // the backing phase follows this arc (nullopt: straight back)
  OscillationGuard oscillation_;
  TimeNs failed_t_ = 0;                      // when it failed or last retried
  Vec2 failed_pos_ = Vec2::Zero();           // where
  std::size_t failed_observed_ = 0;          // observed cells of the grid then
  std::optional<GridView> failed_off_map_;   // the global grid's extent when the goal lay off it (no buffers)
  std::optional<GridView> global_view_;      // this Plan's in.global_grid()
  std::optional<TimeNs> pending_request_t_;  // the newest replan_request not yet answered
  Vec2 escape_side_ = Vec2::Zero();          // the side chosen to make way (map frame, unit; zero: none)
  TimeNs escape_t_ = 0;                      // when it was last used
  std::int64_t way_id_ = -1;                 // the moving obstacle the robot makes way for (-1: none)
};

}  // namespace fusion::plan
