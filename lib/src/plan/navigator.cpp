#include "fusion/plan/navigator.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "fusion/core/error.hpp"

namespace fusion::plan {
namespace {

constexpr double kMovingV = 1e-3;      // m/s: below this the robot is not translating
constexpr double kMovingOmega = 1e-3;  // rad/s: below this it is not turning

double Seconds(TimeNs a, TimeNs b) { return NsToSeconds(b - a); }

// A person walking at the robot: its velocity within oncoming_angle_rad of the line to the robot.
bool Oncoming(const MovingObstacle& ob, const Vec2& robot_map, const PredictionOptions& po) {
  const Vec2 rel = robot_map - ob.position_m;
  const double speed = ob.velocity_mps.norm();
  return po.oncoming_angle_rad > 0.0 && speed > 0.05 &&
         ob.velocity_mps.dot(rel) >= speed * rel.norm() * std::cos(po.oncoming_angle_rad);
}

void Require(bool ok, const std::string& rule) {
  if (!ok) throw InputError(rule);
}

int Sign(double x, double eps) { return x > eps ? 1 : (x < -eps ? -1 : 0); }

// Every point of the segment a-b (half a cell apart) is at least clearance_m from obstacles,
// except where it starts inside less clearance (the robot may already be close to a wall).
bool SegmentIsClear(const GridView& grid, const Vec2& a, const Vec2& b, double clearance_m) {
  const double length = (b - a).norm();
  const int n = std::max(1, static_cast<int>(std::ceil(length / (0.5 * grid.resolution_m))));
  double need = std::min(clearance_m, grid.ObstacleDistance(a));
  for (int k = 1; k <= n; ++k) {
    const double d = grid.ObstacleDistance(a + (b - a) * (static_cast<double>(k) / n));
    if (d < need) return false;
    need = std::max(need, std::min(clearance_m, d));
  }
  return true;
}

}  // namespace

const char* ToString(NavState s) {
  switch (s) {
    case NavState::kTracking:
      return "tracking";
    case NavState::kRotatingToGoal:
      return "rotating_to_goal";
    case NavState::kRecoveryRotate:
      return "recovery_rotate";
    case NavState::kRecoveryBackoff:
      return "recovery_backoff";
    case NavState::kReached:
      return "reached";
    case NavState::kFailed:
      return "failed";
  }
  return "?";
}

// ---------------------------------------------------------------------------------------------
void OscillationOptions::Validate() const {
  Require(max_flips >= 0, "oscillation.max_flips must be >= 0");
  Require(min_omega_radps >= 0.0 && std::isfinite(min_omega_radps),
          "oscillation.min_omega_radps must be >= 0");
  Require(reset_distance_m > 0.0 && std::isfinite(reset_distance_m),
          "oscillation.reset_distance_m must be > 0");
}

OscillationGuard::OscillationGuard(const OscillationOptions& options) : options_(options) {
  options_.Validate();
}

void OscillationGuard::Reset() {
  anchor_.reset();
  last_sign_ = 0;
  flips_ = 0;
  lock_ = 0;
}

void OscillationGuard::Update(const Pose2& pose_map, const Velocity& command) {
  const Vec2 p = pose_map.translation();
  if (!anchor_) anchor_ = p;
  if ((p - *anchor_).norm() >= options_.reset_distance_m) {
    anchor_ = p;
    flips_ = 0;
    lock_ = 0;
  }
  const int sign = Sign(command.omega_radps, options_.min_omega_radps);
  if (sign == 0) return;
  if (last_sign_ != 0 && sign != last_sign_) {
    ++flips_;
    if (flips_ > options_.max_flips) lock_ = sign;
  }
  last_sign_ = sign;
}

// ---------------------------------------------------------------------------------------------
void NavigatorOptions::Validate() const {
  dwa.Validate();
  global.Validate();
  oscillation.Validate();
  auto positive = [](double x) { return x > 0.0 && std::isfinite(x); };
  // The target is pulled back along the path a cell at a time: a bounded look-ahead bounds that.
  Require(positive(lookahead_m) && lookahead_m <= kMaxLookaheadM,
          "navigator.lookahead_m must be in (0, 50] m");
  Require(positive(replan_period_s), "navigator.replan_period_s must be > 0");
  Require(positive(xy_goal_tolerance_m), "navigator.xy_goal_tolerance_m must be > 0");
  Require(positive(yaw_goal_tolerance_rad), "navigator.yaw_goal_tolerance_rad must be > 0");
  Require(positive(goal_rotate_gain), "navigator.goal_rotate_gain must be > 0");
  Require(positive(stuck_timeout_s), "navigator.stuck_timeout_s must be > 0");
  Require(positive(progress_timeout_s), "navigator.progress_timeout_s must be > 0");
  Require(progress_distance_m >= 0.0 && std::isfinite(progress_distance_m),
          "navigator.progress_distance_m must be >= 0");
  Require(positive(stall_keepout_radius_m), "navigator.stall_keepout_radius_m must be > 0");
  Require(max_keepouts >= 0, "navigator.max_keepouts must be >= 0");
  Require(max_recovery_attempts >= 0, "navigator.max_recovery_attempts must be >= 0");
  Require(positive(recovery_reset_distance_m), "navigator.recovery_reset_distance_m must be > 0");
  Require(positive(recovery_omega_radps) && recovery_omega_radps <= dwa.omega_max_radps,
          "navigator.recovery_omega_radps must be in (0, dwa.omega_max_radps]");
  Require(positive(recovery_yaw_tolerance_rad), "navigator.recovery_yaw_tolerance_rad must be > 0");
  Require(positive(recovery_rotate_timeout_s), "navigator.recovery_rotate_timeout_s must be > 0");
  Require(positive(free_space_range_m), "navigator.free_space_range_m must be > 0");
  Require(positive(backoff_speed_mps), "navigator.backoff_speed_mps must be > 0");
  Require(positive(backoff_distance_m), "navigator.backoff_distance_m must be > 0");
  Require(positive(backoff_timeout_s), "navigator.backoff_timeout_s must be > 0");
  Require(positive(failed_retry_period_s), "navigator.failed_retry_period_s must be > 0");
  Require(positive(failed_retry_distance_m), "navigator.failed_retry_distance_m must be > 0");
  Require(failed_retry_new_cells >= 1, "navigator.failed_retry_new_cells must be >= 1");
}

Navigator::Navigator(const NavigatorOptions& options, const Pose2& goal_map)
    : options_(options), goal_(goal_map), oscillation_(options.oscillation) {
  options_.Validate();
  Require(std::isfinite(goal_map.x) && std::isfinite(goal_map.y) && std::isfinite(goal_map.theta),
          "navigator: the goal must be finite");
  // One clearance rule for the path and the DWA (IsClear): the path never leads through a cell
  // whose poses the DWA would reject as touching.
  options_.global.robot_radius_m = options_.dwa.footprint.InscribedRadius();
  options_.global.safety_margin_m = options_.dwa.contact_margin_m;
}

const FootprintModel& Navigator::Footprint(double resolution_m) {
  if (!footprint_ || std::abs(footprint_res_ - resolution_m) > 1e-12) {
    footprint_.emplace(options_.dwa.footprint, resolution_m);
    footprint_res_ = resolution_m;
  }
  return *footprint_;
}

Velocity Navigator::Limit(const Velocity& desired, const Velocity& current) const {
  const DwaOptions& d = options_.dwa;
  const double dv = d.accel_v_mps2 * d.control_period_s, dw = d.accel_omega_radps2 * d.control_period_s;
  Velocity u;
  u.v_mps = std::clamp(desired.v_mps, current.v_mps - dv, current.v_mps + dv);
  // Reverse: down to the back-off speed, or to the evasion's while people are predicted.
  const double v_lo = std::min({d.v_min_mps, -options_.backoff_speed_mps,
                                d.prediction.enabled ? d.prediction.evasion_v_min_mps : 0.0});
  u.v_mps = std::clamp(u.v_mps, v_lo, d.v_max_mps);
  u.omega_radps = std::clamp(desired.omega_radps, current.omega_radps - dw, current.omega_radps + dw);
  u.omega_radps = std::clamp(u.omega_radps, -d.omega_max_radps, d.omega_max_radps);
  return u;
}

Velocity Navigator::Brake(const Velocity& current) const { return Limit({0.0, 0.0}, current); }

const GridView& Navigator::GlobalGrid(const PlannerInput& in) {
  if (!in.global_grid) return in.grid;
  if (!global_view_) {
    global_view_ = in.global_grid();
    global_view_->Validate();
  }
  return *global_view_;
}

GlobalPlanResult PlanRequestedPath(const GridView& grid, const GlobalPlanRequest& request) {
  GlobalPlanResult r;
  r.request = request;
  r.path = PlanGlobalPath(grid, request.start_map, request.goal_map, request.options, request.keepouts,
                          request.crossing_zones);
  if (!r.path.found && !request.keepouts.empty()) {
    // The places where the robot stalled may be the only way after all: try them again.
    r.keepouts_dropped = true;
    r.path = PlanGlobalPath(grid, request.start_map, request.goal_map, request.options, {},
                            request.crossing_zones);
  }
  return r;
}

bool Navigator::AcceptGlobalPath(const GlobalPlanResult& result) {
  if (!pending_request_t_ || result.request.t_ns != *pending_request_t_ ||
      result.request.goal_map != goal_.translation())
    return false;
  pending_request_t_.reset();
  if (!result.path.found || state_ != NavState::kTracking) return false;
  path_ = result.path;
  path_index_ = 0;
  if (result.keepouts_dropped) keepouts_.clear();
  return true;
}

bool Navigator::Replan(const PlannerInput& in, PlannerOutput& out) {
  last_plan_t_ = in.t_ns;
  out.replanned = true;
  pending_request_t_.reset();  // this re-plan overtakes any requested one (this tick's too)
  out.replan_request.reset();
  GlobalPlanRequest request;
  request.start_map = in.pose_map.translation();
  request.goal_map = goal_.translation();
  request.keepouts = keepouts_;
  request.options = options_.global;
  request.crossing_zones = Zones(in);
  GlobalPlanResult r = PlanRequestedPath(GlobalGrid(in), request);
  path_ = std::move(r.path);
  if (r.keepouts_dropped) keepouts_.clear();
  path_index_ = 0;
  if (!path_.found) out.event = "no global path: " + path_.failure;
  return path_.found;
}

bool Navigator::ReplanAroundStall(const PlannerInput& in, PlannerOutput& out) {
  if (!path_.found || static_cast<int>(keepouts_.size()) >= options_.max_keepouts) return false;
  const Vec2 pos = in.pose_map.translation();
  const double radius = options_.stall_keepout_radius_m;
  // The narrowest point of the path ahead, within what the DWA's trajectories reach, outside a
  // disc around the robot (the new path must be able to leave) and not at the goal.
  const double reach = options_.lookahead_m + options_.dwa.v_max_mps * options_.dwa.horizon_s;
  double length = 0.0, narrowest = std::numeric_limits<double>::infinity();
  std::optional<Vec2> spot;
  for (size_t k = path_index_; k < path_.points_map.size(); ++k) {
    if (k > path_index_) length += (path_.points_map[k] - path_.points_map[k - 1]).norm();
    if (length > reach) break;
    const Vec2& p = path_.points_map[k];
    if ((p - pos).norm() <= radius + in.grid.resolution_m || (p - goal_.translation()).norm() <= radius)
      continue;
    const double d = in.grid.ObstacleDistance(p);
    if (d < narrowest) {
      narrowest = d;
      spot = p;
    }
  }
  if (!spot) return false;
  keepouts_.push_back({*spot, radius});
  GlobalPath around =
      PlanGlobalPath(GlobalGrid(in), pos, goal_.translation(), options_.global, keepouts_, Zones(in));
  if (!around.found) {
    keepouts_.clear();  // no other way: recover, then try the old ones again
    return false;
  }
  path_ = std::move(around);
  path_index_ = 0;
  last_plan_t_ = in.t_ns;
  pending_request_t_.reset();
  out.replan_request.reset();
  out.replanned = true;
  ResetProgress(pos, in.t_ns);
  char where[64];
  std::snprintf(where, sizeof where, "(%.2f, %.2f)", spot->x(), spot->y());
  out.event = "stalled: re-planned around " + std::string(where);
  return true;
}

double Navigator::FreeDirection(const PlannerInput& in, const Vec2& toward_map) const {
  // Rays every 5 degrees, marched through the distance field (sphere tracing): the free length
  // is how far the footprint's circumscribed circle can travel before touching an obstacle.
  const double radius = options_.dwa.footprint.CircumscribedRadius();
  const Vec2 p0 = in.pose_map.translation();
  const Vec2 to = toward_map - p0;
  const double a_toward = to.norm() > 1e-9 ? std::atan2(to.y(), to.x()) : in.pose_map.theta;
  double best_score = -1.0, best_a = in.pose_map.theta;
  for (int k = 0; k < 72; ++k) {
    const double a = in.pose_map.theta + k * (2.0 * kPi / 72.0);
    const Vec2 dir(std::cos(a), std::sin(a));
    // A robot in contact by the map's estimate measures from where it stands: the ray ends where
    // it comes closer to an obstacle than the robot is.
    const double d0 = in.grid.ObstacleDistance(p0) - radius;
    double s = 0.0;
    while (s < options_.free_space_range_m) {
      const double d = in.grid.ObstacleDistance(p0 + s * dir) - radius;
      if (d <= 0.0 && (d0 > 0.0 || d < d0 - 1e-9)) break;
      s += std::max(d, 0.5 * in.grid.resolution_m);
    }
    s = std::min(s, options_.free_space_range_m);
    // Prefer the most free space, and among similar ones the side of the path.
    const double score = s * (1.0 + 0.25 * std::cos(WrapAngle(a - a_toward)));
    if (score > best_score) {
      best_score = score;
      best_a = a;
    }
  }
  return WrapAngle(best_a);
}

std::vector<CostZone> Navigator::Zones(const PlannerInput& in) const {
  if (!options_.dwa.prediction.enabled) return {};
  // A person walking at the robot sweeps its way over the oncoming horizon: the path leaves the
  // person's lane early rather than meeting the person in it.
  const PredictionOptions& po = options_.dwa.prediction;
  std::vector<CostZone> zones;
  for (const MovingObstacle& ob : in.moving_obstacles) {
    const double h = Oncoming(ob, in.pose_map.translation(), po)
                         ? std::max(options_.global.crossing_horizon_s, po.oncoming_horizon_s)
                         : options_.global.crossing_horizon_s;
    const std::vector<CostZone> z =
        CrossingZones({ob}, h, options_.global.robot_radius_m, options_.global.safety_margin_m);
    zones.insert(zones.end(), z.begin(), z.end());
  }
  return zones;
}

const MovingObstacle* Navigator::FirstThreat(const PlannerInput& in) const {
  const plan::Footprint& f = options_.dwa.footprint;
  const PredictionOptions& po = options_.dwa.prediction;
  const Vec2 pos = in.pose_map.translation();
  const double dt = options_.dwa.sim_step_s;
  const double horizon = std::max(po.horizon_s, options_.dwa.horizon_s);
  const MovingObstacle* first = nullptr;
  double t_first = std::numeric_limits<double>::infinity();
  for (const MovingObstacle& ob : in.moving_obstacles) {
    const double h = Oncoming(ob, pos, po) ? std::max(horizon, po.oncoming_horizon_s) : horizon;
    const int steps = static_cast<int>(std::lround(h / dt));
    for (int k = 0; k <= steps && k * dt < t_first; ++k) {
      if (FootprintDiscClearance(f, in.pose_map, PredictDisc(ob, k * dt, po)) <= 0.0) {
        first = &ob;
        t_first = k * dt;
        break;
      }
    }
  }
  return first;
}

const MovingObstacle* Navigator::Threat(const PlannerInput& in) const {
  if (const MovingObstacle* first = FirstThreat(in)) return first;
  constexpr double kWayKeep_s = 1.5;
  if (way_id_ < 0 || Seconds(escape_t_, in.t_ns) > kWayKeep_s) return nullptr;
  const PredictionOptions& po = options_.dwa.prediction;
  for (const MovingObstacle& ob : in.moving_obstacles) {
    if (ob.id != way_id_) continue;
    // Still coming (not yet level with the robot), within the oncoming horizon's reach, and the
    // robot not yet out of their lane (EscapePoint's passing distance).
    const Vec2 rel = in.pose_map.translation() - ob.position_m;
    const double speed = ob.velocity_mps.norm();
    const double reach =
        speed * po.oncoming_horizon_s + ob.radius_m + options_.dwa.footprint.CircumscribedRadius();
    if (speed <= 0.05 || ob.velocity_mps.dot(rel) <= 0.0 || rel.norm() > reach) continue;
    const double off = std::abs(Vec2(-ob.velocity_mps.y(), ob.velocity_mps.x()).dot(rel)) / speed;
    const double pass =
        ob.radius_m + options_.dwa.footprint.CircumscribedRadius() + po.personal_space_m + po.max_inflation_m;
    if (off < pass) return &ob;
  }
  return nullptr;
}

std::optional<Vec2> Navigator::EscapePoint(const PlannerInput& in, const MovingObstacle& threat,
                                           bool& backwards) {
  backwards = false;
  const plan::Footprint& f = options_.dwa.footprint;
  const PredictionOptions& po = options_.dwa.prediction;
  const Vec2 pos = in.pose_map.translation();
  const MovingObstacle* first = &threat;
  // Sideways off its line, by enough to let it pass; else backwards.
  const Vec2 rel = pos - first->position_m;
  Vec2 n = first->velocity_mps.norm() > 0.05
               ? Vec2(-first->velocity_mps.y(), first->velocity_mps.x()).normalized()
               : Vec2(-rel.y(), rel.x()).normalized();
  if (n.dot(rel) < 0.0) n = -n;  // n: towards the robot's side of the line
  const double off = std::abs(n.dot(rel));
  const double pass = first->radius_m + f.CircumscribedRadius() + po.personal_space_m + po.max_inflation_m;
  const double radius = options_.global.robot_radius_m + options_.global.safety_margin_m;
  auto usable = [&](const Vec2& e) {
    const Eigen::Vector2i c = in.grid.CellOf(e);
    return in.grid.Contains(c.x(), c.y()) && !in.grid.UnknownAtCell(c.x(), c.y()) &&
           SegmentIsClear(in.grid, pos, e, radius);
  };
  auto need_on = [&](const Vec2& side) {
    return std::max(side.dot(rel) >= 0.0 ? pass - off : pass + off, 0.0);
  };
  auto point = [&](const Vec2& side) { return Vec2(pos + side * (need_on(side) + 0.2)); };
  // The farthest usable point towards `side`, up to point(side), stepping by half a cell; none
  // when it falls short of what the person's body needs (their disc, the robot's and the personal
  // space, without the prediction's inflation) by more than kShort_m (a side that passes or fails
  // by a cell from one tick to the next, against a wall, must not flip the choice). A way out
  // short of the inflated disc still beats backing up along the person's path at a third of their
  // speed (the room's seed 4: backing up, then turning sideways, was walked into).
  constexpr double kShort_m = 0.15;
  auto reachable = [&](const Vec2& side) -> std::optional<Vec2> {
    const double need = need_on(side), full = need + 0.2, step = 0.5 * in.grid.resolution_m;
    const double body_need = std::max(need - po.max_inflation_m, 0.0);
    if (usable(pos + side * full)) return Vec2(pos + side * full);
    for (double d = full - step; d >= std::min(body_need, pass) - kShort_m && d > 0.0; d -= step)
      if (usable(pos + side * d)) return Vec2(pos + side * d);
    return std::nullopt;
  };
  constexpr double kSideKeep_s = 1.5, kClearlyOff_m = 0.15, kSwitchOff_m = 0.4, kRoomTie_m = 0.1,
                   kClearlyHeading = 0.2, kOffPerMetre = 0.1;
  // Kept for the same person (or when ids are unknown) while making way for them lasts, across a
  // tick or two where the noisy prediction misses the robot.
  const bool kept = escape_side_.squaredNorm() > 0.0 && Seconds(escape_t_, in.t_ns) <= kSideKeep_s &&
                    (threat.id < 0 || way_id_ < 0 || threat.id == way_id_);
  const Vec2 heading(std::cos(in.pose_map.theta), std::sin(in.pose_map.theta));
  Vec2 first_side = n;
  // The offset from the person's line is known only to |rel| times the error of their heading
  // (0.1 rad at 5 m: 0.5 m): it decides a side only when it clearly exceeds that.
  const double off_noise = kOffPerMetre * rel.norm();
  if (kept) {
    if (n.dot(escape_side_) < 0.0 && off < kSwitchOff_m + off_noise) first_side = -n;
  } else if (off >= kClearlyOff_m + off_noise) {
    first_side = n;
  } else if (std::abs(heading.dot(n)) >= kClearlyHeading) {
    if (heading.dot(n) < 0.0) first_side = -n;
  } else {
    const double room_n = in.grid.ObstacleDistance(point(n)), room_m = in.grid.ObstacleDistance(point(-n));
    const Vec2 right(heading.y(), -heading.x());
    if (room_m > room_n + kRoomTie_m ||
        (std::abs(room_m - room_n) <= kRoomTie_m && (-n).dot(right) > n.dot(right)))
      first_side = -n;
  }
  // Towards where the person comes from, when the robot faces that way and the person is far
  // enough: the robot steps aside while it goes on (a target straight sideways makes a
  // differential-drive robot turn a quarter circle in the person's lane first).
  const double speed = first->velocity_mps.norm();
  const Vec2 along = speed > 0.05 ? Vec2(-first->velocity_mps / speed) : Vec2::Zero();
  const double ahead = heading.dot(along) > 0.0 ? std::clamp(0.25 * (rel.norm() - pass), 0.0, 1.0) : 0.0;
  // The far side of the person's line only while the robot can cross it before the person is
  // level with it (a side that flips to the far one in the last second walks into the person);
  // a robot on the line (within its noise) has no far side.
  const double t_level = speed > 0.05 ? std::max(0.0, first->velocity_mps.dot(rel) / speed) / speed : 0.0;
  auto crossable = [&](const Vec2& side) {
    if (side.dot(n) >= 0.0 || speed <= 0.05 || off < kClearlyOff_m + off_noise)
      return true;  // near the line: no far side
    constexpr double kCrossSlack_s = 1.0;
    return (pass + off) / options_.dwa.v_max_mps + kCrossSlack_s <= t_level;
  };
  for (const Vec2& side : {first_side, Vec2(-first_side)}) {
    if (!crossable(side)) continue;
    if (const std::optional<Vec2> e = reachable(side)) {
      escape_side_ = side;
      escape_t_ = in.t_ns;
      way_id_ = threat.id;
      const Vec2 forward = *e + along * ahead;
      return ahead > 0.0 && usable(forward) ? forward : *e;
    }
  }
  escape_side_ = Vec2::Zero();
  way_id_ = threat.id;
  escape_t_ = in.t_ns;
  // No way out sideways: straight away from the person, backwards when the robot faces them,
  // forwards when it faces away (backing up would then close on them).
  const bool facing_away = heading.dot(rel) > 0.0;
  const Vec2 away = pos + (facing_away ? heading : Vec2(-heading)) * pass;
  if (!usable(away)) return std::nullopt;
  backwards = !facing_away;
  return away;
}

bool Navigator::RotationIsFree(const PlannerInput& in, double to_theta) const {
  const double err = WrapAngle(to_theta - in.pose_map.theta);
  // Turning, then braking, must not sweep into a predicted person (a circle sweeps nothing).
  if (!options_.dwa.footprint.IsCircle() &&
      EvaluateAgainstMovingObstacles(options_.dwa, *footprint_, in.pose_map,
                                     {0.0, std::copysign(options_.recovery_omega_radps, err)},
                                     in.moving_obstacles)
          .contact) {
    return false;
  }
  if (options_.dwa.footprint.IsCircle()) return true;  // a circle sweeps nothing when it turns
  const int n = std::max(1, static_cast<int>(std::ceil(std::abs(err) / DegToRad(5.0))));
  for (int k = 1; k <= n; ++k) {
    Pose2 p = in.pose_map;
    p.theta = in.pose_map.theta + err * k / n;
    if (footprint_->Clearance(in.grid, p, 0.0) <= 0.0) return false;
  }
  return true;
}

DwaOptions Navigator::BackingOptions(double length_m, double speed_mps, double step_s) const {
  DwaOptions o = options_.dwa;
  // The bare footprint, as the rotation's check: a recovery is a slow manoeuvre re-checked every
  // tick (the DWA's contact margin covers its roll-outs' speed and the control period). With the
  // margin, a rectangle wedged 0.1 m from two cylinders, inside it, could neither turn nor back
  // off (BARN worlds 137, 246, 253 with the Jackal).
  o.contact_margin_m = 0.0;
  o.horizon_s = length_m / speed_mps;
  o.sim_step_s = std::min(step_s, o.horizon_s);
  return o;
}

bool Navigator::BackoffIsFree(const PlannerInput& in) const {
  const DwaOptions o =
      BackingOptions(options_.backoff_distance_m, options_.backoff_speed_mps, options_.dwa.sim_step_s);
  const TrajectoryEvaluation e =
      EvaluateTrajectory(in.grid, *footprint_, o, in.pose_map, {-options_.backoff_speed_mps, 0.0});
  if (e.collides()) return false;
  // Nor into a predicted person: backing off for a control period, then braking (re-checked each tick).
  return !EvaluateAgainstMovingObstacles(options_.dwa, *footprint_, in.pose_map,
                                         {-options_.backoff_speed_mps, 0.0}, in.moving_obstacles)
              .contact;
}

double Navigator::FreeBackingLength(const PlannerInput& in, const Pose2& from, const Velocity& command,
                                    double length_m) const {
  const double speed = std::abs(command.v_mps);
  const DwaOptions o =
      BackingOptions(length_m, speed, 0.25 * in.grid.resolution_m / speed);  // a quarter cell a step
  const TrajectoryEvaluation e = EvaluateTrajectory(in.grid, *footprint_, o, from, command);
  // The last pose before the first contact (a step short of it).
  const double free_m = e.collides() ? std::max(0.0, e.dis_m - speed * o.sim_step_s) : length_m;
  if (free_m <= 0.0) return 0.0;
  if (EvaluateAgainstMovingObstacles(options_.dwa, *footprint_, from, command, in.moving_obstacles).contact)
    return 0.0;
  return free_m;
}

std::optional<Navigator::EscapeArc> Navigator::FindEscapeArc(const PlannerInput& in) const {
  constexpr double kMinEscape_m = 0.05;  // shorter is no way out, only a shuffle
  const double speed = options_.backoff_speed_mps;
  struct Candidate {
    EscapeArc arc;
    bool turn_free = false;
    double clearance = -std::numeric_limits<double>::infinity();
  };
  std::optional<Candidate> best;
  for (const double omega : {0.0, 0.25, -0.25, 0.5, -0.5, 1.0, -1.0}) {
    const Velocity u{-speed, omega};
    const double free_m = FreeBackingLength(in, in.pose_map, u, options_.backoff_distance_m);
    if (free_m < kMinEscape_m) continue;
    const double t = free_m / speed;
    const int steps = std::max(1, static_cast<int>(std::ceil(t / 0.05)));
    PlannerInput there = in;
    there.pose_map = SimulateTrajectory(in.pose_map, u, t / steps, steps, options_.dwa.integration).back();
    Candidate c;
    c.arc = {u, free_m};
    c.turn_free = RotationIsFree(there, recovery_theta_);
    c.clearance = footprint_->Clearance(in.grid, there.pose_map, std::numeric_limits<double>::infinity());
    if (!best || (c.turn_free && !best->turn_free) ||
        (c.turn_free == best->turn_free && c.clearance > best->clearance))
      best = c;
  }
  if (!best) return std::nullopt;
  const double now = footprint_->Clearance(in.grid, in.pose_map, std::numeric_limits<double>::infinity());
  if (!best->turn_free && !(best->clearance > now + 0.5 * in.grid.resolution_m)) return std::nullopt;
  return best->arc;
}

void Navigator::ResetProgress(const Vec2& pos, TimeNs t_ns) {
  stuck_since_.reset();
  progress_anchor_ = pos;
  progress_t_ = t_ns;
  oscillation_.Reset();
}

void Navigator::StartRecovery(const PlannerInput& in, PlannerOutput& out) {
  ResetProgress(in.pose_map.translation(), in.t_ns);
  ++recovery_attempts_;
  if (recovery_attempts_ > options_.max_recovery_attempts) {
    state_ = NavState::kFailed;
    MarkFailed(in);
    out.event =
        "failed: still blocked after " + std::to_string(options_.max_recovery_attempts) + " recoveries";
    return;
  }
  phase_start_t_ = in.t_ns;
  phase_start_pose_ = in.pose_map;
  const Vec2 toward =
      path_.found ? LookAheadPoint(path_.points_map, path_index_, options_.lookahead_m) : goal_.translation();
  recovery_theta_ = FreeDirection(in, toward);
  const std::string n = "recovery " + std::to_string(recovery_attempts_) + ": ";
  if (RotationIsFree(in, recovery_theta_)) {
    state_ = NavState::kRecoveryRotate;
    out.event = n + "rotate to free space";
  } else if (BackoffIsFree(in)) {
    state_ = NavState::kRecoveryBackoff;
    escape_.reset();
    out.event = n + "back off";
  } else if ((escape_ = FindEscapeArc(in))) {
    // Wedged: back out on the arc that frees the turn (BARN: a Jackal between cylinders).
    state_ = NavState::kRecoveryBackoff;
    std::ostringstream e;
    e.precision(2);
    e << n << "back off on an arc (omega " << escape_->command.omega_radps << " rad/s, " << escape_->length_m
      << " m)";
    out.event = e.str();
  } else {
    // The attempt ends here: the count is kept until the robot has moved recovery_reset_distance_m
    // from this place (it was measured from the last recovery's end, or from (0, 0) before the
    // first, so a wedged robot could be "attempt 1" for ever and never fail).
    recovery_end_ = in.pose_map.translation();
    out.event = n + "neither rotating nor backing off is free";
  }
}

void Navigator::EndRecovery(const PlannerInput& in, PlannerOutput& out, const std::string& why) {
  state_ = NavState::kTracking;
  recovery_end_ = in.pose_map.translation();
  last_plan_t_.reset();  // re-plan at once
  ResetProgress(in.pose_map.translation(), in.t_ns);
  out.event = why;
}

namespace {
std::size_t ObservedCells(const GridView& grid) {
  const std::size_t n = static_cast<std::size_t>(grid.width) * static_cast<std::size_t>(grid.height);
  if (grid.unknown == nullptr) return n;
  return static_cast<std::size_t>(std::count(grid.unknown, grid.unknown + n, std::uint8_t{0}));
}
}  // namespace

void Navigator::MarkFailed(const PlannerInput& in, const GridView* off_map) {
  failed_t_ = in.t_ns;
  failed_pos_ = in.pose_map.translation();
  failed_observed_ = ObservedCells(in.grid);
  failed_off_map_.reset();
  if (off_map) {
    failed_off_map_ = *off_map;  // the extent only: the buffers are not kept
    failed_off_map_->distance_m = nullptr;
    failed_off_map_->unknown = nullptr;
  }
}

std::string Navigator::RetryReason(const PlannerInput& in) const {
  if (Seconds(failed_t_, in.t_ns) < options_.failed_retry_period_s) return {};
  char why[96];
  const Vec2 shift = in.pose_map.translation() - failed_pos_;
  bool goal_may_be_on_map = true;
  if (failed_off_map_) {
    GridView moved_map = *failed_off_map_;
    moved_map.origin_m += shift;
    goal_may_be_on_map = moved_map.Contains(goal_.translation());
  }
  if (shift.norm() >= options_.failed_retry_distance_m && goal_may_be_on_map) {
    std::snprintf(why, sizeof why, "moved %.2f m", shift.norm());
    return why;
  }
  const std::size_t observed = ObservedCells(in.grid);
  if (observed >= failed_observed_ + static_cast<std::size_t>(options_.failed_retry_new_cells)) {
    std::snprintf(why, sizeof why, "%zu more observed cells", observed - failed_observed_);
    return why;
  }
  return {};
}

Velocity Navigator::RunLocalPlanner(const PlannerInput& in, PlannerOutput& out, const FootprintModel& fp,
                                    bool making_way, bool reverse, double goal_dist) {
  DwaInput di;
  di.pose_map = in.pose_map;
  di.current = in.velocity;
  di.target_map = out.target_map;
  di.grid = in.grid;
  // Slow down so that braking at brake_v stops the robot inside the goal tolerance.
  // (Not while making way for a person.)
  di.v_cap_mps = making_way ? std::numeric_limits<double>::infinity()
                            : std::sqrt(2.0 * options_.dwa.brake_v_mps2 *
                                        std::max(0.0, goal_dist - 0.5 * options_.xy_goal_tolerance_m));
  // Making way turns whichever way the escape lies (a lock from dithering before must not keep
  // the robot from turning out of the person's way).
  di.omega_sign_lock = making_way ? 0 : oscillation_.Lock();
  di.keep_samples = in.keep_samples;
  di.moving_obstacles = in.moving_obstacles;
  di.evasion_reverse = reverse;
  out.oscillation_lock = di.omega_sign_lock;
  out.dwa = RunDwa(options_.dwa, fp, di);
  out.dwa_ran = true;
  return out.dwa.command;
}

std::optional<Velocity> Navigator::MakeWay(const PlannerInput& in, const MovingObstacle& threat,
                                           PlannerOutput& out, const FootprintModel& fp) {
  bool backwards = false;
  const std::optional<Vec2> escape = EscapePoint(in, threat, backwards);
  if (!escape) return std::nullopt;
  out.target_map = *escape;
  if (out.event.empty()) out.event = backwards ? "making way backwards" : "making way sideways";
  // A way out ahead, or straight behind (backing up beats turning half a circle in their lane).
  if (const std::optional<Velocity> u = PursueEscape(in, *escape)) {
    out.event += " (on the arc to the way out)";
    return *u;
  }
  // A robot (nearly) at rest that faces away from its way out turns on the spot at full rate
  // first: a slow arc spends the seconds the person needs to arrive inside their lane.
  constexpr double kTurnFirst_rad = 1.0, kAtRest_mps = 0.1;
  const Vec2 to = *escape - in.pose_map.translation();
  if (!backwards && to.norm() > 1e-6 && std::abs(in.velocity.v_mps) < kAtRest_mps) {
    const double bearing = std::atan2(to.y(), to.x());
    const double err = WrapAngle(bearing - in.pose_map.theta);
    if (std::abs(err) > kTurnFirst_rad && RotationIsFree(in, bearing)) {
      out.event += " (turning first)";
      return Limit({0.0, std::copysign(options_.dwa.omega_max_radps, err)}, in.velocity);
    }
  }
  // Reversing only when there is no way out sideways.
  return RunLocalPlanner(in, out, fp, true, backwards, 0.0);
}

std::optional<Velocity> Navigator::PursueEscape(const PlannerInput& in, const Vec2& escape) const {
  const DwaOptions& d = options_.dwa;
  const Vec2 to = escape - in.pose_map.translation();
  const double dist = to.norm();
  constexpr double kThere_m = 0.05, kAhead_rad = 1.0, kBehind_rad = 2.6;
  if (dist < kThere_m) return std::nullopt;
  const double err = WrapAngle(std::atan2(to.y(), to.x()) - in.pose_map.theta);
  // Pure pursuit: the arc tangent to the heading (to the rear, backwards) through the way out has
  // curvature 2 sin(a) / dist; a turn beyond omega_max slows the robot to keep that arc.
  Velocity want;
  if (std::abs(err) <= kAhead_rad) {
    want.v_mps =
        std::min(d.v_max_mps, std::sqrt(2.0 * d.accel_v_mps2 * dist) + d.accel_v_mps2 * d.control_period_s);
    want.omega_radps = 2.0 * want.v_mps * std::sin(err) / dist;
  } else if (std::abs(err) >= kBehind_rad && d.prediction.evasion_v_min_mps < 0.0) {
    const double rear_err = WrapAngle(err - kPi);
    const double speed = std::min(-d.prediction.evasion_v_min_mps, std::sqrt(2.0 * d.accel_v_mps2 * dist));
    want.v_mps = -speed;
    want.omega_radps = 2.0 * speed * std::sin(rear_err) / dist;
  } else {
    return std::nullopt;
  }
  if (std::abs(want.omega_radps) > d.omega_max_radps) {
    want.v_mps *= d.omega_max_radps / std::abs(want.omega_radps);
    want.omega_radps = std::copysign(d.omega_max_radps, want.omega_radps);
  }
  const Velocity u = Limit(want, in.velocity);
  const TrajectoryEvaluation e = EvaluateTrajectory(in.grid, *footprint_, d, in.pose_map, u);
  // Clear of the map by the global planner's margin over the whole roll-out, not merely able to
  // brake in time: near obstacles the DWA's clearance term decides.
  if (!IsAdmissible(d, u, e.dis_m, e.angle_to_contact_rad) || e.d_o_m < options_.global.safety_margin_m)
    return std::nullopt;
  if (EvaluateAgainstMovingObstacles(d, *footprint_, in.pose_map, u, in.moving_obstacles).contact)
    return std::nullopt;
  return u;
}

PlannerOutput Navigator::Plan(const PlannerInput& in) {
  in.grid.Validate();
  global_view_.reset();
  PlannerOutput out;
  const FootprintModel& fp = Footprint(in.grid.resolution_m);
  const Vec2 pos = in.pose_map.translation();
  const double goal_dist = (goal_.translation() - pos).norm();
  if (!progress_started_) {
    progress_started_ = true;
    progress_anchor_ = pos;
    progress_t_ = in.t_ns;
  }
  auto finish = [&](const Velocity& cmd) {
    out.command = cmd;
    out.state = state_;
    out.recovery_attempts = recovery_attempts_;
    return out;
  };

  // A person coming at the robot (predicted to reach its footprint) makes a robot that has
  // reached its goal, or is turning to its heading, make way: the DWA evades, then comes back.
  const MovingObstacle* threat =
      options_.dwa.prediction.enabled && !in.moving_obstacles.empty() ? Threat(in) : nullptr;
  const bool threatened = threat != nullptr;
  if (threatened && (state_ == NavState::kReached || state_ == NavState::kRotatingToGoal)) {
    state_ = NavState::kTracking;
    out.event = "making way for a moving obstacle";
  }
  if (state_ == NavState::kFailed && threatened) {
    // A robot that has given up still gets out of a person's way (and stays failed).
    if (const std::optional<Velocity> evade = MakeWay(in, *threat, out, fp)) return finish(*evade);
  }
  if (state_ == NavState::kFailed) {
    // The situation changed (the robot moved, the map grew): one global re-plan; with a path the
    // robot tracks again, its recoveries counted afresh.
    const std::string why = RetryReason(in);
    if (why.empty()) return finish(Brake(in.velocity));
    if (!Replan(in, out)) {
      const GridView& whole = GlobalGrid(in);  // made by Replan
      MarkFailed(in, whole.Contains(goal_.translation()) ? nullptr : &whole);
      out.event = "failed: retried (" + why + "): " + out.event;
      return finish(Brake(in.velocity));
    }
    state_ = NavState::kTracking;
    recovery_attempts_ = 0;
    keepouts_.clear();
    ResetProgress(pos, in.t_ns);
    out.event = "retried (" + why + "): re-planned";
  }
  if (state_ == NavState::kReached) return finish(Brake(in.velocity));

  if (state_ == NavState::kTracking && goal_dist <= options_.xy_goal_tolerance_m && !threatened) {
    state_ = NavState::kRotatingToGoal;
    out.event = "in position";
  }
  if (state_ == NavState::kRotatingToGoal) {
    const double yaw_err = WrapAngle(goal_.theta - in.pose_map.theta);
    if (options_.yaw_goal_tolerance_rad >= kPi || std::abs(yaw_err) <= options_.yaw_goal_tolerance_rad) {
      state_ = NavState::kReached;
      out.event = "goal reached";
      return finish(Brake(in.velocity));
    }
    out.target_map = goal_.translation();
    const double w = std::clamp(options_.goal_rotate_gain * yaw_err, -options_.recovery_omega_radps,
                                options_.recovery_omega_radps);
    return finish(Limit({0.0, w}, in.velocity));
  }

  if (recovery_attempts_ > 0 && (pos - recovery_end_).norm() >= options_.recovery_reset_distance_m &&
      state_ == NavState::kTracking) {
    recovery_attempts_ = 0;
  }

  // A person coming at the robot ends a recovery: the DWA's evasion takes over.
  if ((state_ == NavState::kRecoveryRotate || state_ == NavState::kRecoveryBackoff) && threatened) {
    EndRecovery(in, out, "recovery: interrupted by a moving obstacle");
  }
  if (state_ == NavState::kRecoveryRotate) {
    const double err = WrapAngle(recovery_theta_ - in.pose_map.theta);
    const bool timed_out = Seconds(phase_start_t_, in.t_ns) > options_.recovery_rotate_timeout_s;
    if (std::abs(err) > options_.recovery_yaw_tolerance_rad && !timed_out) {
      const double w = std::clamp(options_.goal_rotate_gain * err, -options_.recovery_omega_radps,
                                  options_.recovery_omega_radps);
      return finish(Limit({0.0, w}, in.velocity));
    }
    // Facing free space: go on if the DWA finds a way, else back off.
    DwaInput di{in.pose_map, in.velocity, goal_.translation(), in.grid};
    di.moving_obstacles = in.moving_obstacles;
    const DwaResult probe = RunDwa(options_.dwa, fp, di);
    if (probe.found && probe.command.v_mps > kMovingV) {
      EndRecovery(in, out, "recovery: free direction reached");
    } else if (BackoffIsFree(in)) {
      state_ = NavState::kRecoveryBackoff;
      escape_.reset();
      phase_start_t_ = in.t_ns;
      phase_start_pose_ = in.pose_map;
      out.event = "recovery " + std::to_string(recovery_attempts_) + ": back off";
    } else {
      EndRecovery(in, out, "recovery: rotation done, backing off is not free");
    }
  }
  if (state_ == NavState::kRecoveryBackoff) {
    const double moved = (pos - phase_start_pose_.translation()).norm();
    const bool timed_out = Seconds(phase_start_t_, in.t_ns) > options_.backoff_timeout_s;
    if (!escape_) {
      if (moved < options_.backoff_distance_m && !timed_out && BackoffIsFree(in)) {
        return finish(Limit({-options_.backoff_speed_mps, 0.0}, in.velocity));
      }
    } else {
      // The escape arc, as far as it was free, re-checked from here for what is left of it.
      const double left = escape_->length_m - moved;
      if (left > 0.0 && !timed_out &&
          FreeBackingLength(in, in.pose_map, escape_->command, left) >= std::min(left, 0.02)) {
        return finish(Limit(escape_->command, in.velocity));
      }
    }
    escape_.reset();
    EndRecovery(in, out, "recovery: backed off");
  }

  // Tracking: the global path, its look-ahead point, the DWA.
  const bool due = !last_plan_t_ || Seconds(*last_plan_t_, in.t_ns) >= options_.replan_period_s;
  // A periodic re-plan of a path in use can be left to the caller (off the control thread).
  const bool deferred = due && in.defer_periodic_replan && path_.found && last_plan_t_.has_value();
  if (deferred) {
    GlobalPlanRequest request;
    request.t_ns = in.t_ns;
    request.start_map = pos;
    request.goal_map = goal_.translation();
    request.keepouts = keepouts_;
    request.options = options_.global;
    request.crossing_zones = Zones(in);
    out.replan_request = std::move(request);
    pending_request_t_ = in.t_ns;
    last_plan_t_ = in.t_ns;
  }
  bool have_path = path_.found && (!due || deferred);
  if (have_path) {
    path_index_ =
        NearestPathIndex(path_.points_map, pos, path_index_,
                         static_cast<size_t>(4.0 * options_.lookahead_m / in.grid.resolution_m) + 8);
    // Skip the stretch next to the robot (it may be parked beside a wall), check the next few metres.
    size_t from = path_index_;
    while (from + 1 < path_.points_map.size() &&
           (path_.points_map[from] - pos).norm() < options_.global.escape_radius_m) {
      ++from;
    }
    if (FirstBlockedIndex(in.grid, path_.points_map, from, options_.global.robot_radius_m,
                          options_.global.safety_margin_m, 3.0 * options_.lookahead_m + 2.0) >= 0) {
      have_path = false;
      out.event = "path blocked";
    }
  }
  if (!have_path) {
    const std::string why = out.event;
    have_path = Replan(in, out);
    if (have_path && !why.empty()) out.event = why + ": re-planned";
    // A goal off the map: no recovery brings it onto it (a rolling window holds it again only
    // once the robot has moved, and then the failed state tries again).
    if (!have_path && !GlobalGrid(in).Contains(goal_.translation())) {  // GlobalGrid: made by Replan
      state_ = NavState::kFailed;
      MarkFailed(in, &GlobalGrid(in));
      out.event = "failed: " + out.event;
      return finish(Brake(in.velocity));
    }
  }

  bool moving = false;
  Velocity cmd = Brake(in.velocity);
  std::optional<Vec2> target;
  if (have_path) {
    path_index_ =
        NearestPathIndex(path_.points_map, pos, path_index_,
                         static_cast<size_t>(4.0 * options_.lookahead_m / in.grid.resolution_m) + 8);
    // The look-ahead point, pulled back along the path until the robot can see it (the straight
    // line to it keeps the path's clearance), so that the heading term never aims across a corner.
    const double lookahead = options_.lookahead_m + std::abs(in.velocity.v_mps) * options_.dwa.horizon_s;
    const double sight_clearance = options_.global.robot_radius_m + options_.global.safety_margin_m;
    for (double l = lookahead;; l -= in.grid.resolution_m) {
      out.target_map = LookAheadPoint(path_.points_map, path_index_, std::max(l, 0.0));
      if (l <= in.grid.resolution_m || SegmentIsClear(in.grid, pos, out.target_map, sight_clearance)) break;
    }
    target = out.target_map;
  }
  // A person coming at the robot: the heading target becomes a point out of the person's way
  // (the DWA's roll-outs are too short to find a way out that starts by turning), also when
  // there is no path to the goal.
  bool making_way = false;
  if (threatened) {
    if (const std::optional<Velocity> evade = MakeWay(in, *threat, out, fp)) {
      cmd = *evade;
      target.reset();
      making_way = true;
    }
  }
  if (target) {
    out.target_map = *target;
    cmd = RunLocalPlanner(in, out, fp, threatened, true, goal_dist);
  }
  moving = out.dwa_ran && out.dwa.found &&
           (std::abs(cmd.v_mps) > kMovingV || std::abs(cmd.omega_radps) > kMovingOmega);

  // Waiting for a person to pass is neither being stuck nor a lack of progress.
  out.yielding = !moving && out.dwa_ran && out.dwa.moving_rejected_count > 0;
  if (out.yielding) progress_t_ = in.t_ns;
  // Stuck: nothing admissible (or only standing still) for stuck_timeout_s, or no progress.
  if (!moving && !out.yielding) {
    if (!stuck_since_) stuck_since_ = in.t_ns;
  } else {
    stuck_since_.reset();
  }
  if ((pos - progress_anchor_).norm() >= options_.progress_distance_m) {
    progress_anchor_ = pos;
    progress_t_ = in.t_ns;
  }
  const bool stuck = stuck_since_ && Seconds(*stuck_since_, in.t_ns) >= options_.stuck_timeout_s;
  const bool no_progress = Seconds(progress_t_, in.t_ns) >= options_.progress_timeout_s;
  if (stuck || no_progress) {
    // Stalled on the path: first a path around the place where the DWA gave up, then recoveries.
    if (ReplanAroundStall(in, out)) return finish(Brake(in.velocity));
    StartRecovery(in, out);
    if (state_ == NavState::kFailed && !have_path) out.event += " (" + path_.failure + ")";
    return finish(Brake(in.velocity));
  }
  // Turning out of a person's way is no dithering: it neither counts nor leaves a lock behind.
  if (making_way) {
    oscillation_.Reset();
  } else {
    oscillation_.Update(in.pose_map, cmd);
  }
  return finish(cmd);
}

}  // namespace fusion::plan
