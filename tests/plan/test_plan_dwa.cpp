// The DWA of the paper: kinematics, the window Vm ∩ Vd, Va, the objective and its variants,
// footprints, and agreement with the textbook (per-obstacle) implementation.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "fusion/core/error.hpp"
#include "fusion/plan/dwa.hpp"
#include "plan/dwa_batch.hpp"  // lib/src: the batched roll-outs
#include "plan/naive_dwa.hpp"

namespace fusion::plan {
namespace {

constexpr double kExactTol = 1e-9;   // m, rad: closed-form agreement
constexpr double kRes = 0.05;        // m: grid resolution of the synthetic worlds

PlanningGrid Room(double w_m, double h_m) { return MakeEmptyGrid(w_m, h_m, kRes, Vec2(0.0, 0.0)); }

TEST(Kinematics, ExactArcMatchesClosedFormArc) {
  const Pose2 start{1.0, -2.0, 0.7};
  for (const Velocity u : {Velocity{0.5, 1.0}, Velocity{0.3, -1.5}, Velocity{0.4, 0.0}, Velocity{-0.2, 0.6},
                           Velocity{0.0, 1.2}}) {
    const auto poses = SimulateTrajectory(start, u, 0.05, 40, Integration::kExactArc);
    ASSERT_EQ(poses.size(), 41u);
    for (size_t k = 0; k < poses.size(); ++k) {
      const double t = 0.05 * static_cast<double>(k);
      // The arc written independently: centre and radius of the turning circle.
      double x, y;
      if (u.omega_radps == 0.0) {
        x = start.x + u.v_mps * t * std::cos(start.theta);
        y = start.y + u.v_mps * t * std::sin(start.theta);
      } else {
        const double R = u.v_mps / u.omega_radps;
        const double cx = start.x - R * std::sin(start.theta), cy = start.y + R * std::cos(start.theta);
        const double th = start.theta + u.omega_radps * t;
        x = cx + R * std::sin(th);
        y = cy - R * std::cos(th);
      }
      EXPECT_NEAR(poses[k].x, x, kExactTol) << "k=" << k;
      EXPECT_NEAR(poses[k].y, y, kExactTol) << "k=" << k;
      EXPECT_NEAR(WrapAngle(poses[k].theta - (start.theta + u.omega_radps * t)), 0.0, kExactTol);
      const Pose2 a = ArcPose(start, u, t);
      EXPECT_NEAR(a.x, x, kExactTol);
      EXPECT_NEAR(a.y, y, kExactTol);
    }
  }
}

TEST(Kinematics, EulerIsTheDiscretisedModelAndConvergesToTheArcAtFirstOrder) {
  const Pose2 start{0.0, 0.0, 0.3};
  const Velocity u{0.5, 1.2};
  // One step is exactly the discretised equations.
  const auto one = SimulateTrajectory(start, u, 0.05, 1, Integration::kEuler);
  EXPECT_NEAR(one[1].x, 0.5 * std::cos(0.3) * 0.05, kExactTol);
  EXPECT_NEAR(one[1].y, 0.5 * std::sin(0.3) * 0.05, kExactTol);
  EXPECT_NEAR(one[1].theta, 0.3 + 1.2 * 0.05, kExactTol);
  // Halving the step halves the end-point error (first-order scheme) over a 2 s horizon.
  auto end_error = [&](double dt) {
    const int n = static_cast<int>(std::lround(2.0 / dt));
    const Pose2 e = SimulateTrajectory(start, u, dt, n, Integration::kEuler).back();
    const Pose2 a = ArcPose(start, u, 2.0);
    return std::hypot(e.x - a.x, e.y - a.y);
  };
  const double e1 = end_error(0.05), e2 = end_error(0.025);
  // The Euler chord error over a 2 s arc is about v*omega*T*dt/2 = 0.03 m at 0.05 s.
  EXPECT_LT(e1, 0.5 * 1.2 * 2.0 * 0.05);
  EXPECT_GT(e1, 1e-3);
  EXPECT_NEAR(e1 / e2, 2.0, 0.1);
}

TEST(Window, VmAndVdBoundTheSamplesExactly) {
  DwaOptions o;  // a_v 0.5, a_w 3.0, dt 0.1
  const VelocityWindow w = ComputeWindow(o, {0.2, 0.3});
  EXPECT_NEAR(w.v_lo, 0.15, kExactTol);
  EXPECT_NEAR(w.v_hi, 0.25, kExactTol);
  EXPECT_NEAR(w.omega_lo, 0.0, kExactTol);
  EXPECT_NEAR(w.omega_hi, 0.6, kExactTol);
  const VelocityWindow clipped = ComputeWindow(o, {0.48, 1.4});
  EXPECT_NEAR(clipped.v_hi, 0.5, kExactTol);       // Vm
  EXPECT_NEAR(clipped.v_lo, 0.43, kExactTol);      // Vd
  EXPECT_NEAR(clipped.omega_hi, 1.5, kExactTol);   // Vm
  EXPECT_NEAR(clipped.omega_lo, 1.1, kExactTol);   // Vd
  const VelocityWindow stopped = ComputeWindow(o, {0.0, 0.0});
  EXPECT_NEAR(stopped.v_lo, 0.0, kExactTol);       // Vm: no reverse
  // The cap lowers the top speed but never below the strongest braking.
  EXPECT_NEAR(ComputeWindow(o, {0.4, 0.0}, 0.1).v_hi, 0.35, kExactTol);
  EXPECT_NEAR(ComputeWindow(o, {0.4, 0.0}, 0.37).v_hi, 0.37, kExactTol);

  const PlanningGrid g = Room(6.0, 6.0);
  DwaInput in;
  in.pose_map = {3.0, 3.0, 0.0};
  in.current = {0.2, 0.3};
  in.target_map = {5.0, 3.0};
  in.grid = g.View();
  in.keep_samples = true;
  const DwaResult r = RunDwa(o, in);
  ASSERT_EQ(r.samples.size(), 21u * 41u);
  EXPECT_EQ(r.sample_count, 21 * 41);
  double vmin = 1e9, vmax = -1e9, wmin = 1e9, wmax = -1e9;
  for (const DwaSample& s : r.samples) {
    vmin = std::min(vmin, s.u.v_mps);
    vmax = std::max(vmax, s.u.v_mps);
    wmin = std::min(wmin, s.u.omega_radps);
    wmax = std::max(wmax, s.u.omega_radps);
  }
  EXPECT_NEAR(vmin, 0.15, kExactTol);
  EXPECT_NEAR(vmax, 0.25, kExactTol);
  EXPECT_NEAR(wmin, 0.0, kExactTol);
  EXPECT_NEAR(wmax, 0.6, kExactTol);
  ASSERT_TRUE(r.found);
  EXPECT_EQ(r.admissible_count, 21 * 41);  // nothing within reach of any trajectory
  // Open room, target straight ahead: the fastest straight sample wins.
  EXPECT_NEAR(r.command.v_mps, 0.25, kExactTol);
  EXPECT_NEAR(r.command.omega_radps, 0.0, 0.6 / 40 + kExactTol);
}

// A wall across the room at x = wall_x (cells with centres beyond it are obstacles).
PlanningGrid WallAhead(double wall_x) {
  PlanningGrid g = Room(6.0, 6.0);
  g.AddBox({wall_x, 0.0}, {6.0, 6.0});
  g.UpdateDistance();
  return g;
}

TEST(Va, DisIsTheArcLengthToTheFirstContactFromTheDistanceField) {
  const double wall_x = 2.0;          // first obstacle cell centre at 2.025, its edge at 2.0
  const PlanningGrid g = WallAhead(wall_x);
  DwaOptions o;
  const FootprintModel fp(o.footprint, kRes);
  const Pose2 start{1.0, 3.0, 0.0};
  for (double v : {0.1, 0.3, 0.5}) {
    const TrajectoryEvaluation e = EvaluateTrajectory(g.View(), fp, o, start, {v, 0.0});
    const double free_run = v * o.horizon_s;
    const double to_contact = wall_x - o.footprint.radius_m - start.x;  // 0.8 m
    if (free_run < to_contact - kRes) {
      EXPECT_FALSE(e.collides());
      EXPECT_NEAR(e.d_o_m, to_contact - free_run, kRes);
    } else {
      ASSERT_TRUE(e.collides());
      // Contact is found at the first step at or past it, on the grid's half-cell accuracy.
      EXPECT_NEAR(e.dis_m, to_contact, 0.5 * kRes + v * o.sim_step_s);
      EXPECT_EQ(e.d_o_m, 0.0);
    }
  }
}

TEST(Va, AdmissibilityIsExactlyTheBrakingInequalities) {
  DwaOptions o;
  o.brake_after_control_period = false;  // the paper's Va (the default holds the command first)
  o.brake_v_mps2 = 0.5;
  o.brake_omega_radps2 = 2.0;
  const double dis = 0.1;  // sqrt(2 * 0.1 * 0.5) = 0.31623, sqrt(2 * 0.1 * 2) = 0.63246
  EXPECT_TRUE(IsAdmissible(o, {0.3162, 0.0}, dis));
  EXPECT_FALSE(IsAdmissible(o, {0.3163, 0.0}, dis));
  EXPECT_TRUE(IsAdmissible(o, {0.1, 0.6324}, dis));
  EXPECT_FALSE(IsAdmissible(o, {0.1, -0.6325}, dis));
  EXPECT_TRUE(IsAdmissible(o, {0.0, 0.0}, 0.0));
  EXPECT_FALSE(IsAdmissible(o, {0.0, 0.01}, 0.0));
  EXPECT_TRUE(IsAdmissible(o, {0.5, 1.5}, std::numeric_limits<double>::infinity()));
  // With the reaction delay, dis - |v| dt must cover the braking: v = 0.3 holds 0.03 m, then
  // needs 0.09 m: dis 0.12 is just enough, 0.119 is not.
  DwaOptions delayed = o;
  delayed.brake_after_control_period = true;
  EXPECT_TRUE(DwaOptions{}.brake_after_control_period);
  EXPECT_TRUE(IsAdmissible(delayed, {0.3, 0.0}, 0.1201));
  EXPECT_FALSE(IsAdmissible(delayed, {0.3, 0.0}, 0.119));
  EXPECT_TRUE(IsAdmissible(o, {0.3, 0.0}, 0.119));
  // A polygon must also stop its turn in the angle swept before contact.
  DwaOptions poly = o;
  poly.footprint.polygon_base = {{0.3, 0.15}, {-0.3, 0.15}, {-0.3, -0.15}, {0.3, -0.15}};
  EXPECT_TRUE(IsAdmissible(poly, {0.0, 0.6}, 1.0, 0.09));    // 0.6^2 / (2 * 2) = 0.09 rad
  EXPECT_FALSE(IsAdmissible(poly, {0.0, 0.6}, 1.0, 0.089));
  EXPECT_TRUE(IsAdmissible(o, {0.0, 0.6}, 1.0, 0.0));        // a circle: the paper's rule only
}

TEST(Va, AWallStraightAheadLeavesOnlyVelocitiesThatCanStopInTime) {
  const double wall_x = 2.0;
  const PlanningGrid g = WallAhead(wall_x);
  DwaOptions o;
  o.omega_samples = 21;
  o.brake_after_control_period = false;  // the paper's Va, as the inequalities below
  DwaInput in;
  in.pose_map = {1.45, 3.0, 0.0};  // 0.35 m of free run before the footprint touches
  in.current = {0.4, 0.0};
  in.target_map = {5.0, 3.0};
  in.grid = g.View();
  in.keep_samples = true;
  const DwaResult r = RunDwa(o, in);
  const double free_run = wall_x - o.footprint.radius_m - in.pose_map.x;
  int straight_admissible = 0, straight_rejected = 0;
  for (const DwaSample& s : r.samples) {
    // Every sample is judged exactly by Va with its dis.
    const bool va = s.dis_m == std::numeric_limits<double>::infinity() ||
                    (std::abs(s.u.v_mps) <= std::sqrt(2.0 * s.dis_m * o.brake_v_mps2) &&
                     std::abs(s.u.omega_radps) <= std::sqrt(2.0 * s.dis_m * o.brake_omega_radps2));
    EXPECT_EQ(s.admissible, va) << s.u.v_mps << " " << s.u.omega_radps;
    if (std::abs(s.u.omega_radps) > 1e-9) continue;
    // Straight ahead: admissible exactly when braking at v_b stops before the wall.
    const double stop_m = s.u.v_mps * s.u.v_mps / (2.0 * o.brake_v_mps2);
    if (s.admissible) {
      ++straight_admissible;
      EXPECT_LE(stop_m, free_run + 0.5 * kRes + s.u.v_mps * o.sim_step_s) << s.u.v_mps;
    } else {
      ++straight_rejected;
      EXPECT_GT(stop_m, free_run - 0.5 * kRes - s.u.v_mps * o.sim_step_s) << s.u.v_mps;
    }
  }
  // sqrt(2 * 0.35 * 0.5) = 0.59 > 0.45: all straight samples can stop; move closer to split them.
  EXPECT_GT(straight_admissible, 0);
  in.pose_map.x = 1.64;  // free run 0.16 m: v <= sqrt(0.16) = 0.40 (0.42 with dis rounded up by a step)
  const DwaResult r2 = RunDwa(o, in);
  straight_admissible = straight_rejected = 0;
  const double free2 = wall_x - o.footprint.radius_m - in.pose_map.x;
  for (const DwaSample& s : r2.samples) {
    if (std::abs(s.u.omega_radps) > 1e-9) continue;
    const double stop_m = s.u.v_mps * s.u.v_mps / (2.0 * o.brake_v_mps2);
    if (s.admissible) {
      ++straight_admissible;
      EXPECT_LE(stop_m, free2 + 0.5 * kRes + s.u.v_mps * o.sim_step_s) << s.u.v_mps;
    } else {
      ++straight_rejected;
      EXPECT_GT(stop_m, free2 - 0.5 * kRes - s.u.v_mps * o.sim_step_s) << s.u.v_mps;
    }
  }
  EXPECT_GT(straight_admissible, 0);
  EXPECT_GT(straight_rejected, 0);
  ASSERT_TRUE(r2.found);
  EXPECT_TRUE(IsAdmissible(o, r2.command, r2.best.dis_m));
}

TEST(Va, NothingAdmissibleBrakesAsHardAsVdAllows) {
  // Moving at 0.5 m/s with the footprint 2 cm from a wall: no reachable velocity can stop.
  const PlanningGrid g = WallAhead(2.0);
  DwaOptions o;
  DwaInput in;
  in.pose_map = {1.78, 3.0, 0.0};
  in.current = {0.5, 0.2};
  in.target_map = {5.0, 3.0};
  in.grid = g.View();
  const DwaResult r = RunDwa(o, in);
  EXPECT_FALSE(r.found);
  EXPECT_EQ(r.admissible_count, 0);
  EXPECT_NEAR(r.command.v_mps, 0.5 - o.accel_v_mps2 * o.control_period_s, kExactTol);
  EXPECT_NEAR(r.command.omega_radps, 0.0, kExactTol);  // 0.2 - 0.3 would overshoot zero
}

TEST(Objective, FixedTermsAreThePapersFormulas) {
  PlanningGrid g = Room(6.0, 6.0);
  g.AddBox({1.4, 0.0}, {2.0, 2.6});  // an obstacle to the right of the straight path
  g.UpdateDistance();
  DwaOptions o;
  DwaInput in;
  in.pose_map = {1.0, 3.0, 0.2};
  in.current = {0.3, 0.0};
  in.target_map = {5.0, 4.0};
  in.grid = g.View();
  in.keep_samples = true;
  const DwaResult r = RunDwa(o, in);
  const FootprintModel fp(o.footprint, kRes);
  int checked = 0;
  for (const DwaSample& s : r.samples) {
    if (!s.admissible) continue;
    const TrajectoryEvaluation e = EvaluateTrajectory(g.View(), fp, o, in.pose_map, s.u);
    const Pose2 end = e.final_pose;
    const double theta = std::abs(WrapAngle(std::atan2(4.0 - end.y, 5.0 - end.x) - end.theta));
    EXPECT_NEAR(s.heading, 1.0 - theta / kPi, kExactTol);
    EXPECT_NEAR(s.dist, e.d_o_m < o.r_m ? e.d_o_m / o.r_m : 1.0, kExactTol);
    EXPECT_NEAR(s.vel, s.u.v_mps / o.v_max_mps, kExactTol);
    EXPECT_NEAR(s.G, o.alpha * s.heading + o.beta * s.dist + o.gamma * s.vel, kExactTol);
    EXPECT_LE(s.G, r.best.G);
    ++checked;
  }
  EXPECT_GT(checked, 100);
  EXPECT_LT(r.min_clearance_m, o.r_m);  // the box is within r of some trajectories
}

TEST(Objective, WindowNormalisationDividesEachTermByItsSumOverTheWindow) {
  PlanningGrid g = Room(6.0, 6.0);
  g.AddBox({2.2, 2.6}, {2.6, 3.0});
  g.UpdateDistance();
  DwaOptions fixed;
  fixed.alpha = 0.3;  // weights where the scaling changes the choice
  fixed.beta = 0.5;
  fixed.gamma = 0.2;
  DwaOptions window = fixed;
  window.normalization = Normalization::kWindow;
  DwaInput in;
  in.pose_map = {1.2, 3.0, 0.0};
  in.current = {0.3, 0.0};
  in.target_map = {5.0, 3.2};
  in.grid = g.View();
  in.keep_samples = true;
  const DwaResult rf = RunDwa(fixed, in);
  const DwaResult rw = RunDwa(window, in);
  ASSERT_EQ(rf.samples.size(), rw.samples.size());
  double sh = 0, sd = 0, sv = 0;
  for (const DwaSample& s : rf.samples) {
    if (!s.admissible) continue;
    sh += s.heading;
    sd += s.dist;
    sv += s.vel;
  }
  double best_g = -1e9, sum_h = 0.0;
  Velocity best_u;
  for (size_t i = 0; i < rf.samples.size(); ++i) {
    const DwaSample& f = rf.samples[i];
    const DwaSample& w = rw.samples[i];
    ASSERT_EQ(f.admissible, w.admissible);
    if (!f.admissible) continue;
    EXPECT_NEAR(w.heading, f.heading / sh, kExactTol);
    EXPECT_NEAR(w.dist, f.dist / sd, kExactTol);
    EXPECT_NEAR(w.vel, f.vel / sv, kExactTol);
    sum_h += w.heading;
    const double G = 0.3 * f.heading / sh + 0.5 * f.dist / sd + 0.2 * f.vel / sv;
    if (G > best_g) {
      best_g = G;
      best_u = f.u;
    }
  }
  EXPECT_NEAR(sum_h, 1.0, 1e-9);
  ASSERT_TRUE(rw.found);
  EXPECT_EQ(rw.command.v_mps, best_u.v_mps);
  EXPECT_EQ(rw.command.omega_radps, best_u.omega_radps);
  EXPECT_NEAR(rw.best.G, best_g, kExactTol);
}

TEST(Objective, OmegaSignLockExcludesTheOtherTurningDirection) {
  PlanningGrid g = Room(6.0, 6.0);
  DwaOptions o;
  DwaInput in;
  in.pose_map = {3.0, 3.0, 0.0};
  in.current = {0.1, 0.0};
  in.target_map = {3.0, 1.0};  // to the right: the free choice turns right (omega < 0)
  in.grid = g.View();
  const DwaResult free_choice = RunDwa(o, in);
  ASSERT_TRUE(free_choice.found);
  EXPECT_LT(free_choice.command.omega_radps, 0.0);
  in.omega_sign_lock = +1;
  in.keep_samples = true;
  const DwaResult locked = RunDwa(o, in);
  ASSERT_TRUE(locked.found);
  EXPECT_GE(locked.command.omega_radps, 0.0);
  for (const DwaSample& s : locked.samples) {
    if (s.u.omega_radps < 0.0) {
      EXPECT_FALSE(s.admissible);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Footprints

Footprint Rectangle(double length_m, double width_m) {
  Footprint f;
  f.polygon_base = {{length_m / 2, width_m / 2}, {-length_m / 2, width_m / 2}, {-length_m / 2, -width_m / 2},
                    {length_m / 2, -width_m / 2}};
  return f;
}

TEST(Footprint, ClearanceOfCircleAndPolygonAgainstAWall) {
  PlanningGrid g = Room(6.0, 6.0);
  g.AddBox({0.0, 3.5}, {6.0, 6.0});  // wall with its edge at y = 3.5
  g.UpdateDistance();
  const FootprintModel rect(Rectangle(0.6, 0.3), kRes);
  Footprint circle;
  circle.radius_m = 0.2;
  const FootprintModel disc(circle, kRes);
  // A point is looked up at its cell: clearance is accurate to within a cell.
  const double kCellTol = kRes;
  // Robot centre at y = 3.0, 0.5 m from the wall's edge.
  EXPECT_NEAR(rect.Clearance(g.View(), {3.0, 3.0, 0.0}, 1.0), 0.5 - 0.15, kCellTol);
  EXPECT_NEAR(rect.Clearance(g.View(), {3.0, 3.0, kPi / 2}, 1.0), 0.5 - 0.3, kCellTol);
  EXPECT_NEAR(disc.Clearance(g.View(), {3.0, 3.0, 0.0}, 1.0), 0.5 - 0.2, kCellTol);
  EXPECT_LE(rect.Clearance(g.View(), {3.0, 3.25, kPi / 2}, 1.0), 0.0);  // corner in the wall
  // Far from obstacles the polygon may report the (never larger) centre bound.
  const double bound = rect.Clearance(g.View(), {3.0, 1.5, 0.0}, 0.1);
  EXPECT_LE(bound, 2.0 - 0.15 + kCellTol);
  EXPECT_GE(bound, 2.0 - rect.circumscribed_radius_m() - kCellTol);
  // An obstacle inside the polygon (smaller than the polygon) is contact.
  PlanningGrid pillar = Room(6.0, 6.0);
  pillar.AddDisc({3.0, 3.0}, 0.04);
  pillar.UpdateDistance();
  EXPECT_LE(rect.Clearance(pillar.View(), {3.05, 3.0, 0.0}, 1.0), 0.0);
}

TEST(Footprint, PolygonCannotTurnInPlaceWhereTheCircleCan) {
  // Corridor 0.44 m wide: the 0.6 x 0.3 m rectangle fits lengthwise but cannot turn; the circle of
  // its inscribed radius turns freely.
  PlanningGrid g = Room(6.0, 3.0);
  g.AddBox({0.0, 0.0}, {6.0, 1.28});
  g.AddBox({0.0, 1.72}, {6.0, 3.0});
  g.UpdateDistance();
  DwaOptions poly;
  poly.footprint = Rectangle(0.6, 0.3);
  poly.contact_margin_m = 0.0;  // the bare footprints: the circle has 7 cm to either wall
  DwaOptions circ = poly;
  circ.footprint = Footprint{};
  circ.footprint.radius_m = 0.15;
  DwaInput in;
  in.pose_map = {3.0, 1.5, 0.0};
  in.current = {0.0, 0.0};
  in.target_map = {3.0, 5.0};  // straight to the left: wants to turn
  in.grid = g.View();
  in.keep_samples = true;
  const DwaResult rp = RunDwa(poly, in);
  const DwaResult rc = RunDwa(circ, in);
  auto admissible_turns = [](const DwaResult& r) {
    int n = 0;
    for (const DwaSample& s : r.samples) n += (s.admissible && s.u.v_mps == 0.0 && s.u.omega_radps > 0.2);
    return n;
  };
  EXPECT_EQ(admissible_turns(rp), 0);
  EXPECT_GT(admissible_turns(rc), 0);
  ASSERT_TRUE(rp.found);  // driving straight on is still admissible
  EXPECT_LT(std::abs(rp.command.omega_radps), 0.35);
}

// The obstacle distance is read between cell centres: exact along the grid's axes, and a robot
// moving straight away from an obstacle never reads itself coming closer (reading the pose's own
// cell steps: moving diagonally away from a post, crossing into the next column can read a cell
// whose centre is nearer, and the DWA's rule for a robot inside its margin, "no pose closer than
// the start", then refused every way out of a 0.8 m table-chair gap; paper corridor 15 m seed 4).
TEST(Footprint, ObstacleDistanceIsContinuousExactAlongTheAxesAndGrowsAwayFromAnObstacle) {
  PlanningGrid g = MakeEmptyGrid(4.0, 4.0, kRes, Vec2(0.0, 0.0));
  g.AddBox({2.0, 2.0}, {2.04, 2.04});  // one cell: [2.0, 2.05]^2
  g.UpdateDistance();
  const GridView v = g.View();
  // Along +x from the cell's right side: exactly the distance to the side.
  for (double t = 0.0; t <= 0.5; t += 0.0125) {
    EXPECT_NEAR(v.ObstacleDistance({2.05 + t, 2.025}), t, 1e-5) << t;
  }
  EXPECT_NEAR(v.ObstacleDistance({2.025, 2.025}), -0.5 * kRes, 1e-6);  // at the cell's centre
  // Straight away from the cell in many directions: never decreasing, and within 0.4 cell of the
  // true distance to the square.
  for (double a = 0.0; a < 2.0 * kPi; a += 0.1) {
    const Vec2 dir(std::cos(a), std::sin(a));
    double last = -1.0;
    for (double t = 0.04; t <= 0.6; t += 0.002) {
      const Vec2 p = Vec2(2.025, 2.025) + t * dir;
      const double d = v.ObstacleDistance(p);
      EXPECT_GE(d, last - 1e-6) << "angle " << a << " t " << t;
      last = d;
      const Vec2 q(std::clamp(p.x(), 2.0, 2.05), std::clamp(p.y(), 2.0, 2.05));
      EXPECT_NEAR(d, (p - q).norm(), 0.4 * kRes) << "angle " << a << " t " << t;
    }
  }
}

TEST(Footprint, ValidateNamesTheBrokenRule) {
  Footprint f;
  f.radius_m = -1.0;
  EXPECT_THROW(f.Validate(), Error);
  Footprint outside;
  outside.polygon_base = {{1.0, 1.0}, {2.0, 1.0}, {2.0, 2.0}};
  try {
    outside.Validate();
    FAIL() << "a polygon not containing the origin must be rejected";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("origin"), std::string::npos);
  }
  DwaOptions o;
  o.v_max_mps = -0.1;
  try {
    o.Validate();
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("dwa.v_max_mps"), std::string::npos);
  }
}

// ---------------------------------------------------------------------------------------------
// Agreement with the textbook implementation (bench/plan/naive_dwa.cpp).

TEST(Naive, DistanceFieldDwaChoosesTheSameVelocityAsThePerObstacleDwa) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(1.0, 7.0), uy(1.0, 7.0), usize(0.1, 0.6);
  int compared = 0, found = 0;
  for (int scene = 0; scene < 4; ++scene) {
    PlanningGrid g = MakeEmptyGrid(8.0, 8.0, kRes, Vec2(-1.0, 2.0));
    for (int b = 0; b < 12; ++b) {
      const Vec2 lo(ux(rng) - 1.0, uy(rng) + 2.0);
      const double s = usize(rng);
      g.AddBox(lo, lo + Vec2(s, 1.5 * s));
    }
    g.UpdateDistance();
    const std::vector<Vec2> obstacles = naive::ObstaclePoints(g);
    for (int trial = 0; trial < 3; ++trial) {
      DwaOptions o;
      o.v_samples = 11;
      o.omega_samples = 21;
      o.integration = trial == 2 ? Integration::kExactArc : Integration::kEuler;
      DwaInput in;
      in.grid = g.View();
      // A start pose in free space.
      do {
        in.pose_map = {ux(rng) - 1.0, uy(rng) + 2.0, 2.0 * kPi * ux(rng) / 7.0};
      } while (g.View().ObstacleDistance(in.pose_map.translation()) < 0.3);
      in.current = {0.1 * trial + 0.1, 0.4 * (trial - 1)};
      in.target_map = {ux(rng) - 1.0, uy(rng) + 2.0};
      const DwaResult ours = RunDwa(o, in);
      const DwaResult ref = naive::NaiveDwa(o, obstacles, g.View(), in);
      ASSERT_EQ(ours.found, ref.found);
      EXPECT_EQ(ours.admissible_count, ref.admissible_count);
      EXPECT_EQ(ours.sample_count, ref.sample_count);
      if (ours.found) {
        ++found;
        EXPECT_DOUBLE_EQ(ours.command.v_mps, ref.command.v_mps) << "scene " << scene << " trial " << trial;
        EXPECT_DOUBLE_EQ(ours.command.omega_radps, ref.command.omega_radps) << "scene " << scene;
        EXPECT_NEAR(ours.best.G, ref.best.G, 1e-6);
        EXPECT_NEAR(ours.best.d_o_m, ref.best.d_o_m, 1e-6);
      }
      // The benchmarks' tick: the textbook DWA fed only the obstacles within reach, ours on the
      // distance field of that window alone. Both still choose what the whole map gives.
      const double reach = naive::ReachM(o, kRes);
      std::vector<Vec2> near;
      naive::ObstaclePointsNear(g, in.pose_map.translation(), reach, &near);
      EXPECT_LE(near.size(), obstacles.size());
      const PlanningGrid window = naive::CropWindow(g, in.pose_map.translation(), reach);
      DwaInput win_in = in;
      win_in.grid = window.View();
      const DwaResult ours_win = RunDwa(o, win_in);
      const DwaResult ref_near = naive::NaiveDwa(o, near, g.View(), in);
      ASSERT_EQ(ours_win.found, ours.found);
      ASSERT_EQ(ref_near.found, ours.found);
      EXPECT_EQ(ours_win.admissible_count, ours.admissible_count);
      EXPECT_EQ(ref_near.admissible_count, ours.admissible_count);
      if (ours.found) {
        EXPECT_DOUBLE_EQ(ours_win.command.v_mps, ours.command.v_mps) << "scene " << scene << " trial " << trial;
        EXPECT_DOUBLE_EQ(ours_win.command.omega_radps, ours.command.omega_radps);
        EXPECT_DOUBLE_EQ(ref_near.command.v_mps, ours.command.v_mps);
        EXPECT_DOUBLE_EQ(ref_near.command.omega_radps, ours.command.omega_radps);
        EXPECT_NEAR(ours_win.best.G, ours.best.G, 1e-6);
        EXPECT_NEAR(ref_near.best.G, ours.best.G, 1e-6);
      }
      ++compared;
    }
  }
  EXPECT_EQ(compared, 12);
  EXPECT_GE(found, 10);
}

}  // namespace
}  // namespace fusion::plan

namespace fusion::plan {
namespace {

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// RunDwa's batched roll-outs of a circle (8 samples at once with AVX-512, dwa_batch.cpp) give
// every sample exactly what EvaluateTrajectory gives it alone: the distances, the terms and the
// final pose, bit for bit. Starts in the open, inside the contact margin of a box (the "no pose
// closer than the start" rule), next to the grid's edge (roll-outs leave the grid), with the
// exact arc and Euler integration, the window straddling omega = 0 and a sample count that is
// not a multiple of 8.
TEST(Dwa, BatchedRollOutsEqualEvaluateTrajectoryBitForBit) {
  PlanningGrid g = MakeEmptyGrid(6.0, 5.0, kRes, Vec2(-3.0, -2.5));
  g.AddBox({0.6, -0.3}, {0.9, 0.4});
  g.AddBox({-1.2, 0.8}, {-0.4, 1.1});
  g.AddDisc({0.3, -1.0}, 0.15);
  g.AddDisc({-0.8, -0.9}, 0.05);  // a leg
  g.UpdateDistance();
  const FootprintModel fp(DwaOptions{}.footprint, kRes);
  ASSERT_TRUE(fp.footprint().IsCircle());
  struct Case {
    Pose2 start;
    Velocity current;
  };
  const Case cases[] = {
      {{0.0, 0.0, 0.3}, {0.3, 0.2}},
      {{0.36, 0.05, 0.1}, {0.1, -0.3}},  // 0.04 m from the box: inside the 0.05 m margin
      {{2.6, 2.1, 0.8}, {0.4, 0.5}},     // near the grid's corner: roll-outs leave it
      {{-0.4, -0.9, -2.0}, {0.2, 1.0}},
  };
  int compared = 0, in_contact = 0, inside_margin = 0;
  for (const Integration integration : {Integration::kExactArc, Integration::kEuler}) {
    for (const Case& c : cases) {
      DwaOptions o;
      o.accel_v_mps2 = 3.0;  // a wide window: roll-outs reach the obstacles
      o.accel_omega_radps2 = 15.0;
      o.v_samples = 7;
      o.omega_samples = 13;  // 91 samples: 11 blocks of 8 and 3
      o.integration = integration;
      DwaInput in;
      in.pose_map = c.start;
      in.current = c.current;
      in.target_map = {2.0, 1.0};
      in.grid = g.View();
      in.keep_samples = true;
      const DwaResult r = RunDwa(o, fp, in);
      ASSERT_EQ(r.samples.size(), 91u);
      if (fp.Clearance(in.grid, c.start, o.r_m) <= o.contact_margin_m) ++inside_margin;
      for (const DwaSample& s : r.samples) {
        const TrajectoryEvaluation e = EvaluateTrajectory(in.grid, fp, o, in.pose_map, s.u);
        ASSERT_TRUE(SameBits(s.dis_m, e.dis_m))
            << s.u.v_mps << ", " << s.u.omega_radps << ": " << s.dis_m << " vs " << e.dis_m;
        ASSERT_TRUE(SameBits(s.d_o_m, e.d_o_m))
            << s.u.v_mps << ", " << s.u.omega_radps << ": " << s.d_o_m << " vs " << e.d_o_m;
        ASSERT_TRUE(SameBits(s.heading, HeadingTerm(e.final_pose, in.target_map)))
            << s.u.v_mps << ", " << s.u.omega_radps;
        ASSERT_EQ(s.admissible, IsAdmissible(o, s.u, e.dis_m, e.angle_to_contact_rad));
        in_contact += e.collides();
        ++compared;
      }
      // The batch itself (what RunDwa used on this CPU): the turn to contact and the final pose too.
      if (internal::BatchedRollOutsAvailable()) {
        std::vector<Velocity> us;
        for (const DwaSample& s : r.samples) us.push_back(s.u);
        const internal::CircleRollOuts ro = internal::MakeCircleRollOuts(o, fp, in.grid, in.pose_map);
        std::vector<TrajectoryEvaluation> batch(us.size());
        internal::EvaluateCircleTrajectories(ro, us.data(), static_cast<int>(us.size()), batch.data());
        for (size_t i = 0; i < us.size(); ++i) {
          const TrajectoryEvaluation e = EvaluateTrajectory(in.grid, fp, o, in.pose_map, us[i]);
          ASSERT_TRUE(SameBits(batch[i].angle_to_contact_rad, e.angle_to_contact_rad)) << i;
          ASSERT_TRUE(SameBits(batch[i].final_pose.x, e.final_pose.x)) << i;
          ASSERT_TRUE(SameBits(batch[i].final_pose.y, e.final_pose.y)) << i;
          ASSERT_TRUE(SameBits(batch[i].final_pose.theta, e.final_pose.theta)) << i;
        }
      }
    }
  }
  EXPECT_EQ(compared, 2 * 4 * 91);
  EXPECT_GT(in_contact, 50);             // the comparison covers contacts ...
  EXPECT_LT(in_contact, compared - 50);  // ... and free roll-outs
  EXPECT_EQ(inside_margin, 2);           // and the start inside the margin (both integrations)
}

}  // namespace
}  // namespace fusion::plan
