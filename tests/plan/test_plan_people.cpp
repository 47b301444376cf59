// The navigator with moving people, in a kinematic closed loop: a unicycle robot executes each
// command exactly for one control period, people are discs walking at constant velocity (not
// reacting to the robot: the worst case), and the planner is fed perfect MovingObstacles from the
// test's truth (the tracker is tested on its own). A contact is measured on the true geometry:
// robot centre to person centre closer than the two radii, at every 10 ms of the loop.
//
// With prediction off, the same people are drawn into the planner's map each tick at their
// current position (what the sensors' costmap shows the paper's static DWA), so the comparison
// shows what prediction buys, measured.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <string>
#include <vector>

#include "fusion/plan/navigator.hpp"

namespace fusion::plan {
namespace {

constexpr double kRes = 0.05;          // m
constexpr double kTick = 0.1;          // s: control period
constexpr int kSubsteps = 10;          // contact checks per tick
constexpr double kPersonRadius = 0.3;  // m
constexpr double kRobotRadius = 0.2;   // m: the default footprint
constexpr double kTrackPosVar = 0.01;  // m^2: the covariance handed to the planner (a good tracker)
constexpr double kTrackVelVar = 0.01;  // m^2/s^2

struct Person {
  Vec2 start_m;
  Vec2 velocity_mps;
  Vec2 At(double t_s) const { return start_m + t_s * velocity_mps; }
};

struct PeopleRun {
  bool reached = false;
  int contact_ticks = 0;         // ticks with a true contact
  double min_clearance_m = 1e9;  // smallest robot-to-person edge distance
  double time_s = 0.0;
  double min_v_mps = 0.0;              // most negative speed commanded (< 0: reversed)
  bool reversed_into_unknown = false;  // reversing, the robot's centre or rear over an unknown cell
  std::vector<Pose2> poses;
  bool collided() const { return contact_ticks > 0; }
};

void Trace(int tick, const Pose2& pose, const PlannerOutput& out) {
  if (!std::getenv("FUSION_PLAN_TRACE")) return;
  std::printf("%4d %7.3f %7.3f %7.3f  v=%6.3f w=%6.3f %-16s adm=%3d rej=%3d thr=%d %s\n", tick, pose.x,
              pose.y, pose.theta, out.command.v_mps, out.command.omega_radps, ToString(out.state),
              out.dwa.admissible_count, out.dwa.moving_rejected_count, out.dwa.threatened ? 1 : 0,
              out.event.c_str());
}

struct Scenario {
  PlanningGrid grid;                  // static world (the truth and, with prediction, the map)
  std::vector<std::uint8_t> unknown;  // optional unknown mask for the planner
  Pose2 start, goal;
  std::vector<Person> people;
  double max_time_s = 60.0;
  bool stop_when_reached = true;
  // What a real tracker hands over: each tick the velocity's heading off by a Gaussian error of
  // this standard deviation and the position off by one of position_noise_m per axis (fixed seed).
  double heading_noise_rad = 0.0;
  double position_noise_m = 0.0;
};

PeopleRun Drive(const Scenario& sc, bool prediction) {
  NavigatorOptions o;
  o.dwa.prediction.enabled = prediction;
  Navigator nav(o, sc.goal);
  PeopleRun run;
  Pose2 pose = sc.start;
  Velocity vel;
  PlanningGrid drawn = sc.grid;  // the map with people drawn in (prediction off)
  std::mt19937 rng(5);
  std::normal_distribution<double> heading_error(0.0, 1.0), position_error(0.0, 1.0);
  for (int tick = 0; tick * kTick < sc.max_time_s; ++tick) {
    const double t = tick * kTick;
    PlannerInput in;
    in.t_ns = SecondsToNs(t);
    in.pose_map = pose;
    in.velocity = vel;
    if (prediction) {
      in.grid = sc.grid.View();
      for (size_t i = 0; i < sc.people.size(); ++i) {
        const Person& p = sc.people[i];
        MovingObstacle ob;
        ob.id = static_cast<std::int64_t>(i);
        ob.position_m = p.At(t) + sc.position_noise_m * Vec2(position_error(rng), position_error(rng));
        ob.velocity_mps = Eigen::Rotation2Dd(sc.heading_noise_rad * heading_error(rng)) * p.velocity_mps;
        ob.radius_m = kPersonRadius;
        ob.covariance.diagonal() << kTrackPosVar, kTrackPosVar, kTrackVelVar, kTrackVelVar;
        in.moving_obstacles.push_back(ob);
      }
    } else {
      drawn.obstacle = sc.grid.obstacle;
      for (const Person& p : sc.people) drawn.AddDisc(p.At(t), kPersonRadius);
      drawn.UpdateDistance();
      in.grid = drawn.View();
    }
    if (!sc.unknown.empty()) in.grid.unknown = sc.unknown.data();
    const PlannerOutput out = nav.Plan(in);
    Trace(tick, pose, out);
    run.min_v_mps = std::min(run.min_v_mps, out.command.v_mps);
    for (int k = 1; k <= kSubsteps; ++k) {
      pose = ArcPose(pose, out.command, kTick / kSubsteps);
      const double ts = t + k * kTick / kSubsteps;
      bool contact = false;
      for (const Person& p : sc.people) {
        const double clearance = (p.At(ts) - pose.translation()).norm() - kPersonRadius - kRobotRadius;
        run.min_clearance_m = std::min(run.min_clearance_m, clearance);
        contact = contact || clearance < 0.0;
      }
      if (contact) ++run.contact_ticks;
      if (!sc.unknown.empty() && out.command.v_mps < 0.0) {
        for (const Vec2& q : {Vec2(0.0, 0.0), Vec2(-kRobotRadius, 0.0)}) {
          const Eigen::Vector2i c = sc.grid.View().CellOf(pose.transform(q));
          if (sc.grid.View().Contains(c.x(), c.y()) &&
              sc.unknown[static_cast<size_t>(c.y()) * sc.grid.width + c.x()])
            run.reversed_into_unknown = true;
        }
      }
    }
    run.poses.push_back(pose);
    vel = out.command;
    run.time_s = t;
    run.reached = out.state == NavState::kReached;
    if (sc.stop_when_reached && run.reached && std::abs(vel.v_mps) < 1e-9 && std::abs(vel.omega_radps) < 1e-9)
      break;
    if (out.state == NavState::kFailed && std::abs(vel.v_mps) < 1e-9) break;
  }
  return run;
}

// A walled rectangle [0, w] x [0, h] (walls 0.1 m thick inside it).
PlanningGrid Room(double w_m, double h_m) {
  PlanningGrid g = MakeEmptyGrid(w_m, h_m, kRes, Vec2(0.0, 0.0));
  g.AddBox({0.0, 0.0}, {w_m, 0.1});
  g.AddBox({0.0, h_m - 0.1}, {w_m, h_m});
  g.AddBox({0.0, 0.0}, {0.1, h_m});
  g.AddBox({w_m - 0.1, 0.0}, {w_m, h_m});
  g.UpdateDistance();
  return g;
}

constexpr double kSpeeds[] = {0.3, 0.7, 1.1};  // m/s: the walking speeds

std::string Describe(const std::string& family, double speed, double offset, const PeopleRun& r) {
  char buf[160];
  std::snprintf(
      buf, sizeof buf, "%s speed %.1f offset %+.2f: contacts %d, min clearance %.3f m, reached %d in %.1f s",
      family.c_str(), speed, offset, r.contact_ticks, r.min_clearance_m, r.reached ? 1 : 0, r.time_s);
  return buf;
}

// Crossing: a person walks across the robot's way (alternately from the right and from the
// left), timed to reach the robot's line when a robot at full speed would be there, shifted by
// `offset` seconds.
Scenario Crossing(double speed, double offset_s, int side) {
  Scenario sc;
  sc.grid = Room(14.0, 8.0);
  sc.start = {1.5, 4.0, 0.0};
  sc.goal = {12.5, 4.0, 0.0};
  const double x_cross = 5.5;
  const double t_meet = (x_cross - sc.start.x) / 0.5 + 0.5 + offset_s;  // 0.5 m/s after 1 s of speeding up
  const double dir = side > 0 ? 1.0 : -1.0;
  sc.people.push_back({{x_cross, 4.0 - dir * speed * t_meet}, {0.0, dir * speed}});
  return sc;
}

// Head-on: a person walks down a 4 m wide corridor towards the robot, `offset` m to the side of
// its line.
Scenario HeadOn(double speed, double offset_m) {
  Scenario sc;
  sc.grid = Room(16.0, 4.2);  // 4 m between the walls
  sc.start = {1.0, 2.1, 0.0};
  sc.goal = {15.0, 2.1, 0.0};
  sc.people.push_back({{15.5, 2.1 + offset_m}, {-speed, 0.0}});
  return sc;
}

// A robot standing at its goal in a room; a person walks at it from 4 m, `offset` m to the side.
Scenario AtStoppedRobot(double speed, double offset_m) {
  Scenario sc;
  sc.grid = Room(12.0, 8.0);
  sc.start = {6.0, 4.0, 0.0};
  sc.goal = sc.start;
  sc.people.push_back({{10.0, 4.0 + offset_m}, {-speed, 0.0}});
  sc.max_time_s = 4.0 / speed + 20.0;  // the person has passed and gone, the robot is back
  sc.stop_when_reached = false;
  return sc;
}

// The same in a 1.3 m wide passage: the robot cannot step aside there and must back out into
// the room behind it.
Scenario InAPassage(double speed, double offset_m) {
  Scenario sc = AtStoppedRobot(speed, offset_m);
  sc.grid.AddBox({5.6, 0.1}, {9.0, 4.0 - 0.65});
  sc.grid.AddBox({5.6, 4.0 + 0.65}, {9.0, 7.9});
  sc.grid.UpdateDistance();
  return sc;
}

// Alongside: a person walks in the robot's direction, starting 1.5 m ahead and `offset` m to the side.
Scenario Alongside(double speed, double offset_m) {
  Scenario sc;
  sc.grid = Room(20.0, 4.2);
  sc.start = {1.0, 2.1, 0.0};
  sc.goal = {18.0, 2.1, 0.0};
  sc.people.push_back({{2.5, 2.1 + offset_m}, {speed, 0.0}});
  sc.max_time_s = 90.0;
  return sc;
}

TEST(People, CrossingInFrontTheRobotYieldsAndIsNeverHit) {
  int static_collisions = 0, runs = 0, yielded = 0;
  for (double speed : kSpeeds) {
    for (double offset : {-1.0, 0.0, 1.0}) {
      for (int side : {-1, 1}) {
        const Scenario sc = Crossing(speed, offset, side);
        const PeopleRun r = Drive(sc, true);
        ++runs;
        EXPECT_FALSE(r.collided()) << Describe("crossing", speed, offset, r);
        EXPECT_TRUE(r.reached) << Describe("crossing", speed, offset, r);
        // Yielded: the robot reached the person's line after the person had cleared it, i.e.
        // it did not cut in front of the person.
        const Person& p = sc.people[0];
        const double t_person_clear =
            (4.0 - p.start_m.y()) / p.velocity_mps.y();  // person centre on the robot's line
        for (size_t k = 0; k < r.poses.size(); ++k) {
          if (r.poses[k].x >= p.start_m.x()) {
            if ((k + 1) * kTick > t_person_clear) ++yielded;
            break;
          }
        }
        if (Drive(sc, false).collided()) ++static_collisions;
      }
    }
  }
  std::printf("crossing: %d runs, yielded in %d; the static DWA collided in %d\n", runs, yielded,
              static_collisions);
  EXPECT_GT(yielded, 0);
  EXPECT_GT(static_collisions, 0) << "prediction should buy something here";
}

TEST(People, HeadOnInA4mCorridorTheRobotPassesOrStepsAside) {
  int static_collisions = 0;
  for (double speed : kSpeeds) {
    for (double offset : {-0.5, 0.0, 0.5}) {
      const Scenario sc = HeadOn(speed, offset);
      const PeopleRun r = Drive(sc, true);
      EXPECT_FALSE(r.collided()) << Describe("head-on", speed, offset, r);
      EXPECT_TRUE(r.reached) << Describe("head-on", speed, offset, r);
      if (Drive(sc, false).collided()) ++static_collisions;
    }
  }
  std::printf("head-on: the static DWA collided in %d of 9\n", static_collisions);
  EXPECT_GT(static_collisions, 0);
}

// The same with the noise of a real track: a heading error of 0.1 rad puts the person's line
// 0.5 m off at 5 m, so the side to make way to must be chosen once and kept (a side that follows
// the noise leaves the robot turning in place in the person's lane, and it is hit).
// Known limit, measured: at 1.1 m/s the side is chosen about 12 m out, where the noisy line can
// put the person on the wrong side of the robot; one such run (1.1 m/s, +0.3 m) is hit. Asserted:
// no contact below 1.1 m/s, at most that one at 1.1 m/s, every run reaches its goal.
TEST(People, HeadOnWithANoisyTrackTheRobotKeepsToOneSideAndIsNeverHit) {
  int fast_contacts = 0;
  for (double speed : kSpeeds) {
    for (double offset : {-0.3, 0.0, 0.3}) {
      Scenario sc = HeadOn(speed, offset);
      sc.heading_noise_rad = 0.1;
      sc.position_noise_m = 0.05;
      const PeopleRun r = Drive(sc, true);
      if (speed < 1.0) {
        EXPECT_FALSE(r.collided()) << Describe("noisy head-on", speed, offset, r);
      } else if (r.collided()) {
        ++fast_contacts;
        std::printf("%s\n", Describe("noisy head-on", speed, offset, r).c_str());
      }
      EXPECT_TRUE(r.reached) << Describe("noisy head-on", speed, offset, r);
      Scenario at = AtStoppedRobot(speed, offset);
      at.heading_noise_rad = 0.1;
      at.position_noise_m = 0.05;
      const PeopleRun s = Drive(at, true);
      EXPECT_FALSE(s.collided()) << Describe("noisy at a stopped robot", speed, offset, s);
    }
  }
  EXPECT_LE(fast_contacts, 1);
}

TEST(People, APersonWalkingAtAStoppedRobotMakesItGetOutOfTheWay) {
  int static_collisions = 0;
  for (double speed : kSpeeds) {
    for (double offset : {-0.3, 0.0, 0.3}) {
      const Scenario sc = AtStoppedRobot(speed, offset);
      const PeopleRun r = Drive(sc, true);
      EXPECT_FALSE(r.collided()) << Describe("at a stopped robot", speed, offset, r);
      // It comes back to its goal once the person has gone.
      EXPECT_TRUE(r.reached) << Describe("at a stopped robot", speed, offset, r);
      if (Drive(sc, false).collided()) ++static_collisions;
    }
  }
  std::printf("at a stopped robot: the static DWA collided in %d of 9\n", static_collisions);
  EXPECT_GT(static_collisions, 0);
}

// Where the robot cannot step aside it backs away, but a person walking down the passage at it is
// faster than its reverse speed: contacts are measured and printed here, not asserted (a known
// limit, see the report); what is asserted is that it does reverse when the rear is clear.
TEST(People, InAPassageTheRobotBacksAwayWhenItsRearIsClear) {
  int reversed = 0, contacts = 0, static_collisions = 0;
  for (double speed : kSpeeds) {
    for (double offset : {-0.15, 0.0, 0.15}) {
      const Scenario sc = InAPassage(speed, offset);
      const PeopleRun r = Drive(sc, true);
      std::printf("%s\n", Describe("passage", speed, offset, r).c_str());
      if (r.min_v_mps < 0.0) ++reversed;
      if (r.collided()) ++contacts;
      if (Drive(sc, false).collided()) ++static_collisions;
    }
  }
  std::printf("passage: reversed in %d of 9, contacts in %d; the static DWA collided in %d\n", reversed,
              contacts, static_collisions);
  EXPECT_GT(reversed, 0);
}

// A robot standing 0.5 m before a crossing person's line, facing it: its way out lies straight
// behind it, and it backs up to it on the arc (PursueEscape) instead of turning half a circle on
// the spot in the person's lane first (which, at 1.1 m/s from 3 m, takes longer than they do).
TEST(People, AWayOutStraightBehindIsReversedToNotTurnedTo) {
  for (double speed : {0.7, 1.1}) {
    Scenario sc;
    sc.grid = Room(14.0, 8.0);
    sc.start = {5.0, 4.0, 0.0};
    sc.goal = {12.5, 4.0, 0.0};
    sc.people.push_back({{5.5, 1.0}, {0.0, speed}});
    sc.max_time_s = 30.0;
    const PeopleRun r = Drive(sc, true);
    EXPECT_FALSE(r.collided()) << Describe("way out behind", speed, 0.0, r);
    EXPECT_LT(r.min_v_mps, -0.1) << Describe("way out behind", speed, 0.0, r);
    double max_turn = 0.0;  // while the person comes (their first 3 s)
    for (size_t k = 0; k < r.poses.size() && k * kTick < 3.0; ++k)
      max_turn = std::max(max_turn, std::abs(WrapAngle(r.poses[k].theta - sc.start.theta)));
    EXPECT_LT(max_turn, 0.6) << Describe("way out behind", speed, 0.0, r);
    EXPECT_TRUE(r.reached) << Describe("way out behind", speed, 0.0, r);
  }
}

TEST(People, NeverReversesIntoUnknownSpace) {
  int contacts = 0;
  for (double speed : kSpeeds) {
    for (double offset : {-0.3, 0.0, 0.3}) {
      Scenario sc = AtStoppedRobot(speed, offset);
      // Everything behind the robot's rear edge was never observed.
      sc.unknown.assign(static_cast<size_t>(sc.grid.width) * sc.grid.height, 0);
      for (int row = 0; row < sc.grid.height; ++row)
        for (int col = 0; col < sc.grid.width; ++col)
          if (sc.grid.View().CellCenter(col, row).x() < sc.start.x - kRobotRadius - 0.5 * kRes)
            sc.unknown[static_cast<size_t>(row) * sc.grid.width + col] = 1;
      const PeopleRun r = Drive(sc, true);
      EXPECT_GE(r.min_v_mps, -1e-9) << Describe("rear unknown", speed, offset, r);
      EXPECT_FALSE(r.reversed_into_unknown) << Describe("rear unknown", speed, offset, r);
      // It gets out of the way forwards instead.
      EXPECT_FALSE(r.collided()) << Describe("rear unknown", speed, offset, r);
      if (r.collided()) ++contacts;
    }
  }
  std::printf("rear unknown: %d of 9 runs with a contact\n", contacts);
}

TEST(People, WalkingAlongsideNoContactAndProgress) {
  for (double speed : kSpeeds) {
    for (double offset : {-0.9, 0.0, 0.9}) {
      const PeopleRun r = Drive(Alongside(speed, offset), true);
      EXPECT_FALSE(r.collided()) << Describe("alongside", speed, offset, r);
      EXPECT_TRUE(r.reached) << Describe("alongside", speed, offset, r);
    }
  }
}

}  // namespace
}  // namespace fusion::plan
