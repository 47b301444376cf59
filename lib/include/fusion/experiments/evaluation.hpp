#pragma once
// Ground-truth evaluation of a robot run: the clearance of the robot's footprint (a disc or a
// polygon) to the true
// 3D shape of every obstacle it can touch, and the outcome record (result.json) of a run.
//
// Collision model: the robot is a vertical cylinder of radius R from the floor to height H. It
// touches an obstacle primitive (box, cylinder, prism, person at time t) when the primitive's
// height range [z_min, z_max] overlaps (0, H) and its 2D footprint comes within R of the robot's
// centre. So a chair seat at 0.41..0.45 m or a table top at 0.71..0.75 m is an obstacle for a
// 1 m tall robot even though a LiDAR at 0.3 m sees only the legs; a shelf above H is not.
// A polygonal robot (e.g. the Jackal's 0.508 x 0.430 m rectangle) is the vertical prism over its
// polygon instead, judged by the exact polygon-to-footprint distance.
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "fusion/core/time.hpp"
#include "fusion/core/types.hpp"
#include "fusion/sim/world.hpp"

namespace fusion::sim {

/// The exact 2D distance from a point to the footprint of a primitive (metres; 0 inside it).
double DistanceToBox(const Box& box, const Vec2& p_world);
double DistanceToCylinder(const Cylinder& cylinder, const Vec2& p_world);
double DistanceToPrism(const Prism& prism, const Vec2& p_world);
/// The exact 2D distance between two simple polygons (>= 3 vertices each, in order; 0 when they
/// overlap or one contains the other), metres.
double PolygonDistance(const std::vector<Vec2>& a, const std::vector<Vec2>& b);
/// The corners of a box's footprint, counter-clockwise, world frame.
std::vector<Vec2> BoxCorners(const Box& box);

/// The obstacles of a world a robot of a given height can touch, indexed for fast clearance
/// queries (a uniform bucket grid over the static primitives; people are checked at query time).
/// Immutable after construction; cheap queries (O(primitives near the point)).
class WorldClearance {
 public:
  /// `robot_height_m` > 0: primitives whose z range does not overlap (0, robot_height_m) are ignored.
  /// The world must outlive this object (people are read from it at query time).
  WorldClearance(const World& world, double robot_height_m, double bucket_m = 1.0);

  struct Query {
    double distance_m = std::numeric_limits<double>::infinity();  ///< centre to nearest obstacle footprint, metres (0 inside)
    int object = -1;  ///< index into World::objects of the nearest obstacle (-1: none within range)
  };
  /// Distance from p_world to the nearest touchable obstacle at time t, searched up to
  /// `max_range_m` (farther obstacles are reported as +infinity).
  Query Nearest(const Vec2& p_world, TimeNs t, double max_range_m) const;
  /// The same for a polygonal robot: the exact 2D distance from the polygon (world frame, >= 3
  /// vertices in order, simple) to the nearest touchable obstacle footprint (0 when they overlap),
  /// searched up to `max_range_m` from the polygon.
  Query NearestToPolygon(const std::vector<Vec2>& polygon_world, TimeNs t, double max_range_m) const;

  size_t static_primitives() const { return boxes_.size() + cylinders_.size() + prisms_.size(); }

 private:
  struct Bounds {
    Vec2 lo, hi;
  };
  template <typename F>
  void ForBuckets(const Vec2& lo, const Vec2& hi, F f) const;

  const World* world_;
  double height_m_;
  double bucket_m_;
  Vec2 origin_ = Vec2::Zero();
  int nx_ = 0, ny_ = 0;
  std::vector<Box> boxes_;
  std::vector<Cylinder> cylinders_;
  std::vector<Prism> prisms_;
  std::vector<const Person*> people_;
  // Per bucket: primitive ids (0..boxes-1 boxes, then cylinders, then prisms).
  std::vector<std::vector<std::uint32_t>> buckets_;
};

/// The robot's true state at one instant (the judge's record of a run).
struct RobotState {
  TimeNs t_ns = 0;
  Pose2 pose;                ///< base_link in the world frame
  double v_mps = 0.0;        ///< linear velocity, m/s
  double omega_radps = 0.0;  ///< angular velocity, rad/s
};

/// A differential-drive robot's limits for the escape analysis (the planner's Vm, Vd).
struct EscapeLimits {
  double v_min_mps = -0.25;         ///< fastest reverse, m/s (<= 0)
  double v_max_mps = 0.5;           ///< m/s (> 0)
  double omega_max_radps = 1.5;     ///< rad/s (> 0)
  double accel_v_mps2 = 0.5;        ///< m/s^2 (> 0)
  double accel_omega_radps2 = 1.5;  ///< rad/s^2 (> 0)
};

/// The judge's view of a contact (the truth, never what the robot knew): the latest instant t0 of
/// `states` (tried every 0.1 s, back to lookback_s before the contact at t_contact) from which the
/// disc robot of radius robot_radius_m, holding one command (v, omega) of a 9 x 11 grid over
/// `limits` (reached at the acceleration limits), stays clear of everything `clearance` can touch,
/// people included, from t0 until 3 s after the contact. -1 when none in the look-back. A contact
/// with a person whose latest escape lies before the person set off could not have been avoided
/// by any robot that reacts to the person's motion (only by one that foresaw it). Cost: up to
/// lookback / 0.1 s x 99 roll-outs of 20 ms steps, one clearance query each (stopping at contact).
double LatestEscapeS(const WorldClearance& clearance, double robot_radius_m,
                     const std::vector<RobotState>& states, TimeNs t_contact, const EscapeLimits& limits,
                     double lookback_s = 6.0);

/// What happened in a run: the contract's result.json plus what explains it.
struct RunOutcome {
  bool success = false;        ///< within the success radius of the goal, no collision, before the timeout
  bool collided = false;       ///< the footprint touched an obstacle's true shape (the run ends there)
  bool timed_out = false;      ///< neither reached nor collided when the timeout expired
  double time_s = 0.0;         ///< simulated time until the run ended, seconds
  double path_length_m = 0.0;  ///< length of the true path driven, metres
  double min_clearance_m = std::numeric_limits<double>::infinity();  ///< smallest footprint-to-obstacle distance (>= 0), metres
  /// Smallest footprint-to-person distance (>= 0) over the run, metres (infinity: no person in the world).
  double min_person_clearance_m = std::numeric_limits<double>::infinity();
  // Extras.
  double first_motion_s = -1.0;   ///< time of the first non-zero motion, seconds (-1: never moved)
  std::string collision_object;   ///< name of the object touched ("" when none)
  std::string collision_kind;     ///< its ObjectKind ("chair", "table", ...)
  /// The robot's speed |v| at the contact, m/s (0 when none): a walker (non-reactive in the
  /// simulator) who walks into a robot that has stopped leaves it at 0.
  double collision_speed_mps = 0.0;
  /// A contact with a person: when the person set off (their walk's start time, s; -1 otherwise)
  /// and the latest time from which one held command still avoided the contact (LatestEscapeS;
  /// -1: none in the 6 s before it, or no contact with a person).
  double person_set_off_s = -1.0;
  double escape_deadline_s = -1.0;
  double final_goal_distance_m = 0.0;  ///< distance from the robot to the goal at the end, metres
  std::string planner_state;      ///< the navigator's last state
  bool planner_failed = false;    ///< the navigator gave up (no path or recoveries exhausted)
  int recoveries = 0;             ///< recovery manoeuvres started
  std::string planner;            ///< "fused" | "lidar" | "open_loop"
  std::uint64_t seed = 0;
  double wall_time_s = 0.0;       ///< computing time of the simulation, seconds
  double realtime_factor = 0.0;   ///< time_s / wall_time_s
};

/// result.json of the contract: exactly its six keys ("success", "collided", "timed_out",
/// "time_s", "path_length_m", "min_clearance_m"); with_details appends the extras (fusion-sim's
/// details.json). min_clearance_m is written as a number (a run that never came within range
/// writes the search range it used, `clearance_range_m`).
std::string RunOutcomeToJson(const RunOutcome& outcome, double clearance_range_m, bool with_details = false);

}  // namespace fusion::sim
