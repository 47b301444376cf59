// Moving obstacles in the planner: the predicted disc (exact geometry, growth with uncertainty
// against an eigen-decomposition), the footprint-to-disc clearance, the DWA's hard constraint
// (a person walking at a standing robot leaves standing admissible; driving into a person's way is
// not), the bit-identical static DWA without obstacles, the global path's crossing cost, options.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstring>

#include "fusion/core/error.hpp"
#include "fusion/plan/dwa.hpp"
#include "fusion/plan/global_planner.hpp"
#include "fusion/plan/options_yaml.hpp"

namespace fusion::plan {
namespace {

constexpr double kGeomTol = 1e-12;  // m: closed-form geometry
constexpr double kRes = 0.05;       // m

MovingObstacle Person(Vec2 p, Vec2 v) {
  MovingObstacle ob;
  ob.position_m = p;
  ob.velocity_mps = v;
  return ob;
}

// The robot at the origin heading +x at 0.5 m/s towards (3, 0), its samples kept.
DwaInput Cruising(const PlanningGrid& g) {
  DwaInput in;
  in.pose_map = {0.0, 0.0, 0.0};
  in.current = {0.5, 0.0};
  in.target_map = {3.0, 0.0};
  in.grid = g.View();
  in.keep_samples = true;
  return in;
}

TEST(PredictedDisc, CentreMovesAtConstantVelocityAndRadiusAddsPersonalSpace) {
  PredictionOptions o;
  o.process_noise_m2ps3 = 0.0;
  const MovingObstacle ob = Person({1.0, 2.0}, {0.5, -0.25});
  for (double t : {0.0, 0.5, 2.0, 3.7}) {
    const PredictedDisc d = PredictDisc(ob, t, o);
    EXPECT_NEAR(d.centre_m.x(), 1.0 + 0.5 * t, kGeomTol);
    EXPECT_NEAR(d.centre_m.y(), 2.0 - 0.25 * t, kGeomTol);
    EXPECT_NEAR(d.radius_m, ob.radius_m + o.personal_space_m, kGeomTol);  // no uncertainty
  }
}

TEST(PredictedDisc, GrowsWithTheLargestEigenvalueOfThePredictedCovarianceAndIsCapped) {
  PredictionOptions o;
  o.k_sigma = 2.0;
  o.max_inflation_m = 10.0;  // no cap for the first part
  o.process_noise_m2ps3 = 0.05;
  MovingObstacle ob = Person({0.0, 0.0}, {1.0, 0.0});
  // A correlated covariance of [x y vx vy].
  Eigen::Matrix4d A;
  A << 0.10, 0.02, 0.00, 0.01,  //
      0.03, 0.05, 0.02, 0.00,   //
      0.00, 0.01, 0.20, 0.03,   //
      0.02, 0.00, 0.01, 0.08;
  ob.covariance = A * A.transpose();
  double previous = 0.0;
  for (double t : {0.0, 0.5, 1.0, 2.0, 4.0}) {
    // Reference: propagate with F = [I tI; 0 I] and take the eigenvalues of the position block.
    Eigen::Matrix4d F = Eigen::Matrix4d::Identity();
    F.topRightCorner<2, 2>() = t * Eigen::Matrix2d::Identity();
    const Eigen::Matrix2d P = (F * ob.covariance * F.transpose()).topLeftCorner<2, 2>() +
                              (o.process_noise_m2ps3 * t * t * t / 3.0) * Eigen::Matrix2d::Identity();
    const double lambda = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(P).eigenvalues().maxCoeff();
    EXPECT_NEAR(PredictedPositionVariance(ob, t, o.process_noise_m2ps3), lambda, 1e-12) << t;
    const double r = PredictDisc(ob, t, o).radius_m;
    EXPECT_NEAR(r, ob.radius_m + o.personal_space_m + o.k_sigma * std::sqrt(lambda), 1e-12) << t;
    EXPECT_GE(r, previous);  // grows with time
    previous = r;
  }
  // More velocity uncertainty, a larger disc; the cap bounds the inflation.
  MovingObstacle unsure = ob;
  unsure.covariance.bottomRightCorner<2, 2>() *= 4.0;
  EXPECT_GT(PredictDisc(unsure, 2.0, o).radius_m, PredictDisc(ob, 2.0, o).radius_m);
  o.max_inflation_m = 0.3;
  EXPECT_NEAR(PredictDisc(unsure, 4.0, o).radius_m, ob.radius_m + o.personal_space_m + 0.3, kGeomTol);
}

TEST(PredictedDisc, FootprintClearanceIsExactForACircleAndAPolygon) {
  const PredictedDisc disc{{2.0, 1.0}, 0.4};
  Footprint circle;
  circle.radius_m = 0.2;
  const Pose2 pose{0.5, 1.0, 0.7};
  EXPECT_NEAR(FootprintDiscClearance(circle, pose, disc), 1.5 - 0.2 - 0.4, kGeomTol);
  // A 0.6 x 0.3 m rectangle facing +y at (0, 0): its outline spans x in [-0.15, 0.15], y in [-0.3, 0.3].
  Footprint rect;
  rect.polygon_base = {{0.3, 0.15}, {-0.3, 0.15}, {-0.3, -0.15}, {0.3, -0.15}};
  const Pose2 up{0.0, 0.0, kPi / 2};
  EXPECT_NEAR(FootprintDiscClearance(rect, up, {{0.0, 1.0}, 0.2}), 1.0 - 0.3 - 0.2, 1e-9);   // ahead of the front edge
  EXPECT_NEAR(FootprintDiscClearance(rect, up, {{1.0, 0.0}, 0.2}), 1.0 - 0.15 - 0.2, 1e-9);  // beside the long side
  EXPECT_NEAR(FootprintDiscClearance(rect, up, {{1.0, 1.0}, 0.1}), std::hypot(0.85, 0.7) - 0.1, 1e-9);  // off a corner
  EXPECT_NEAR(FootprintDiscClearance(rect, up, {{0.05, 0.0}, 0.1}), -0.10 - 0.1, 1e-9);  // centre inside: 0.10 to the side edge
}

TEST(HardConstraint, APersonWalkingAtAStandingRobotLeavesStandingAdmissible) {
  DwaOptions o;
  const FootprintModel fp(o.footprint, kRes);
  const std::vector<MovingObstacle> person = {Person({1.5, 0.0}, {-1.0, 0.0})};
  const Pose2 start{0.0, 0.0, 0.0};
  const MovingEvaluation stand = EvaluateAgainstMovingObstacles(o, fp, start, {0.0, 0.0}, person);
  EXPECT_TRUE(stand.threatened);
  EXPECT_FALSE(stand.contact);  // never worse than standing: standing itself is admissible
  EXPECT_LT(stand.ttc_s, 1.5);
  // Driving at the person is not: the braking robot (hold 0.1 s, brake 1 s) meets the disc while
  // it still moves, deeper than standing would.
  EXPECT_TRUE(EvaluateAgainstMovingObstacles(o, fp, start, {0.5, 0.0}, person).contact);
  // Backing away is admissible and collides later.
  const MovingEvaluation back = EvaluateAgainstMovingObstacles(o, fp, start, {-0.2, 0.0}, person);
  EXPECT_FALSE(back.contact);
  EXPECT_GT(back.ttc_s, stand.ttc_s);
}

TEST(HardConstraint, BrakingIntoACrossingPersonsWayIsInadmissibleWhereTheStaticDwaAcceptsIt) {
  // The robot at 0.5 m/s heading +x; a person crossing 0.6 m ahead at 1 m/s reaches the robot's
  // line 0.6 s from now: braking (0.25 m + a control period) ends in the person's way.
  DwaOptions o;
  const FootprintModel fp(o.footprint, kRes);
  const PlanningGrid g = MakeEmptyGrid(6.0, 6.0, kRes, Vec2(-3.0, -3.0));
  DwaInput in = Cruising(g);
  const DwaResult free = RunDwa(o, fp, in);
  in.moving_obstacles = {Person({0.6, -0.6}, {0.0, 1.0})};
  const DwaResult with = RunDwa(o, fp, in);
  EXPECT_EQ(free.admissible_count, free.sample_count);
  EXPECT_GT(with.moving_rejected_count, 0);
  ASSERT_EQ(with.samples.size(), free.samples.size());
  for (const DwaSample& s : with.samples) {
    if (std::abs(s.u.omega_radps) < 1e-9 && s.u.v_mps > 0.4) {
      EXPECT_FALSE(s.admissible) << s.u.v_mps;
    }
  }
}

TEST(HardConstraint, AThreatenedRobotInACrossingPersonsWayMayGoOnWhenThatEscapesButNotWhenItMeetsThem) {
  // The robot at 0.5 m/s heading +x; a person 1.8 m to its right, 0.3 m ahead, crossing its line at
  // 0.8 m/s: they reach the standing robot (0.3 m off their line), braking (0.3 m) takes it into
  // their way while it still moves, and going on at 0.5 m/s passes them.
  DwaOptions o;
  const FootprintModel fp(o.footprint, kRes);
  const PlanningGrid g = MakeEmptyGrid(8.0, 8.0, kRes, Vec2(-4.0, -4.0));
  DwaInput in = Cruising(g);
  MovingObstacle person = Person({0.3, -1.8}, {0.0, 0.8});
  person.covariance.diagonal() << 0.01, 0.01, 0.04, 0.04;  // its inflated discs are wider than the mean
  in.moving_obstacles = {person};
  const Velocity on{0.5, 0.0};
  const MovingEvaluation e = EvaluateAgainstMovingObstacles(o, fp, in.pose_map, on, in.moving_obstacles);
  EXPECT_TRUE(e.threatened);
  EXPECT_TRUE(e.contact);  // braking on the straight line is deeper in the disc than standing
  EXPECT_TRUE(e.escape);   // going on misses where the person walks
  const DwaResult r = RunDwa(o, fp, in);
  ASSERT_TRUE(r.found);
  EXPECT_GE(r.command.v_mps, 0.45);  // goes on instead of braking into the person's lane
  EXPECT_TRUE(r.best.escape);
  // The same escape checked independently: the straight line at 0.5 m/s never comes within the
  // robot's radius + the person's + personal space of the person's walk (sampled every 10 ms).
  double closest = 1e9;
  for (double t = 0.0; t <= o.prediction.horizon_s; t += 0.01)
    closest = std::min(closest, (Vec2(0.5 * t, 0.0) - (person.position_m + t * person.velocity_mps)).norm());
  EXPECT_GT(closest, o.footprint.radius_m + person.radius_m + o.prediction.personal_space_m);
  // A faster person meets the robot going on too: no escape, nothing forward at speed is admissible.
  in.moving_obstacles = {Person({0.4, -1.2}, {0.0, 1.0})};
  const DwaResult fast = RunDwa(o, fp, in);
  for (const DwaSample& s : fast.samples) {
    if (std::abs(s.u.omega_radps) < 1e-9 && s.u.v_mps > 0.4) {
      EXPECT_FALSE(s.admissible) << s.u.v_mps;
      EXPECT_FALSE(s.escape);
    }
  }
  EXPECT_FALSE(EvaluateAgainstMovingObstacles(o, fp, in.pose_map, on, in.moving_obstacles).escape);
}

TEST(StaticDwa, WithoutObstaclesOrWithPredictionOffTheCycleIsBitIdentical) {
  PlanningGrid g = MakeEmptyGrid(8.0, 8.0, kRes, Vec2(-4.0, -4.0));
  g.AddBox({0.6, -0.2}, {1.0, 0.5});
  g.UpdateDistance();
  DwaOptions o;
  o.accel_v_mps2 = 3.0;  // a wide window that reaches the box
  o.accel_omega_radps2 = 15.0;
  const FootprintModel fp(o.footprint, kRes);
  DwaInput in;
  in.pose_map = {0.0, 0.0, 0.3};
  in.current = {0.3, 0.2};
  in.target_map = {3.0, 2.0};
  in.grid = g.View();
  in.keep_samples = true;
  const DwaResult none = RunDwa(o, fp, in);  // the default: an empty obstacle list
  in.moving_obstacles = {Person({1.0, 0.8}, {0.0, -0.8}), Person({2.0, -0.5}, {-0.5, 0.2})};
  DwaOptions off = o;
  off.prediction.enabled = false;
  const DwaResult disabled = RunDwa(off, fp, in);
  const DwaResult enabled = RunDwa(o, fp, in);
  auto same = [](const DwaResult& a, const DwaResult& b) {
    if (a.samples.size() != b.samples.size() || a.admissible_count != b.admissible_count) return false;
    for (size_t i = 0; i < a.samples.size(); ++i) {
      const DwaSample &x = a.samples[i], &y = b.samples[i];
      const double xs[] = {x.u.v_mps, x.u.omega_radps, x.dis_m, x.d_o_m, x.heading, x.dist, x.vel, x.G};
      const double ys[] = {y.u.v_mps, y.u.omega_radps, y.dis_m, y.d_o_m, y.heading, y.dist, y.vel, y.G};
      if (std::memcmp(xs, ys, sizeof xs) != 0 || x.admissible != y.admissible) return false;
    }
    return std::memcmp(&a.command, &b.command, sizeof a.command) == 0;
  };
  EXPECT_TRUE(same(none, disabled));
  EXPECT_EQ(disabled.moving_obstacles_used, 0);
  EXPECT_EQ(enabled.moving_obstacles_used, 2);
  EXPECT_FALSE(same(none, enabled));  // the people do change this cycle
}

TEST(Evasion, AThreatenedStandingRobotMayReverseOnlyOverObservedFreeCells) {
  const PlanningGrid g = MakeEmptyGrid(8.0, 8.0, kRes, Vec2(-4.0, -4.0));
  DwaOptions o;
  const FootprintModel fp(o.footprint, kRes);
  DwaInput in;
  in.pose_map = {0.0, 0.0, 0.0};
  in.target_map = {3.0, 0.0};
  in.grid = g.View();
  in.keep_samples = true;
  const DwaResult calm = RunDwa(o, fp, in);
  EXPECT_GE(calm.window.v_lo, 0.0);
  in.moving_obstacles = {Person({2.5, 0.0}, {-1.0, 0.0})};
  const DwaResult threatened = RunDwa(o, fp, in);
  EXPECT_TRUE(threatened.threatened);
  EXPECT_LT(threatened.window.v_lo, 0.0);
  int reverse_admissible = 0;
  for (const DwaSample& s : threatened.samples) reverse_admissible += s.u.v_mps < 0.0 && s.admissible;
  EXPECT_GT(reverse_admissible, 0);
  // The same with everything behind the robot unobserved: no reverse sample is admissible.
  std::vector<std::uint8_t> unknown(static_cast<size_t>(g.width) * g.height, 0);
  for (int row = 0; row < g.height; ++row)
    for (int col = 0; col < g.width; ++col)
      if (g.View().CellCenter(col, row).x() < -0.2) unknown[static_cast<size_t>(row) * g.width + col] = 1;
  in.grid.unknown = unknown.data();
  const DwaResult blind = RunDwa(o, fp, in);
  for (const DwaSample& s : blind.samples) {
    if (s.u.v_mps < 0.0) {
      EXPECT_FALSE(s.admissible) << s.u.v_mps << " " << s.u.omega_radps;
    }
  }
}

TEST(GlobalPath, ACrossingZoneIsCostlyNotBlocked) {
  // Two routes around a wall: the zone on the shorter one sends the path the other way, and a
  // zone across the only corridor leaves it passable.
  PlanningGrid g = MakeEmptyGrid(10.0, 6.0, kRes, Vec2(0.0, 0.0));
  g.AddBox({4.9, 1.5}, {5.1, 4.5});  // a wall in the middle: routes below (y < 1.5) and above (y > 4.5)
  g.UpdateDistance();
  GlobalPlannerOptions o;
  const Vec2 start(1.0, 2.5), goal(9.0, 2.5);  // slightly below the middle: the lower route is shorter
  const GlobalPath plain = PlanGlobalPath(g.View(), start, goal, o);
  ASSERT_TRUE(plain.found);
  auto lowest_y_at_wall = [](const GlobalPath& p) {
    double y = 0.0;
    for (const Vec2& q : p.points_map)
      if (std::abs(q.x() - 5.0) < 0.05) y = q.y();
    return y;
  };
  EXPECT_LT(lowest_y_at_wall(plain), 1.5);
  // A person walking across the lower gap.
  const std::vector<CostZone> lower = CrossingZones({Person({5.0, 0.0}, {0.0, 0.5})}, o.crossing_horizon_s, 0.2, 0.05);
  const GlobalPath around = PlanGlobalPath(g.View(), start, goal, o, {}, lower);
  ASSERT_TRUE(around.found);
  EXPECT_GT(lowest_y_at_wall(around), 4.5);
  // Both gaps crossed: still a path (costly, not blocked), and it costs more than without zones.
  std::vector<CostZone> both = lower;
  const std::vector<CostZone> upper = CrossingZones({Person({5.0, 6.0}, {0.0, -0.5})}, o.crossing_horizon_s, 0.2, 0.05);
  both.insert(both.end(), upper.begin(), upper.end());
  const GlobalPath through = PlanGlobalPath(g.View(), start, goal, o, {}, both);
  ASSERT_TRUE(through.found);
  EXPECT_GT(through.cost, plain.cost);
}

TEST(PredictionOptions, YamlKeysAreStrictAndValidateNamesTheKey) {
  const NavigatorOptions o = ParseNavigatorOptions(
      "dwa:\n  prediction: {enabled: false, k_sigma: 3.0, horizon_s: 5.0, ttc_weight: 0.5, evasion_v_min_mps: -0.1}\n"
      "global: {crossing_cost_weight: 7.0, crossing_horizon_s: 2.0}\n",
      "plan.yaml");
  EXPECT_FALSE(o.dwa.prediction.enabled);
  EXPECT_EQ(o.dwa.prediction.k_sigma, 3.0);
  EXPECT_EQ(o.dwa.prediction.horizon_s, 5.0);
  EXPECT_EQ(o.dwa.prediction.ttc_weight, 0.5);
  EXPECT_EQ(o.dwa.prediction.evasion_v_min_mps, -0.1);
  EXPECT_EQ(o.global.crossing_cost_weight, 7.0);
  EXPECT_EQ(o.global.crossing_horizon_s, 2.0);
  EXPECT_EQ(o.dwa.prediction.personal_space_m, PredictionOptions{}.personal_space_m);
  auto message = [](const std::string& yaml) {
    try {
      ParseNavigatorOptions(yaml, "plan.yaml");
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ExitCode::kInvalidInput);
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message("dwa: {prediction: {k_sigmaa: 2}}\n").find("k_sigmaa"), std::string::npos);
  EXPECT_NE(message("dwa: {prediction: {k_sigma: -1}}\n").find("dwa.prediction.k_sigma"), std::string::npos);
  EXPECT_NE(message("dwa: {prediction: {evasion_v_min_mps: 0.2}}\n").find("evasion_v_min_mps"), std::string::npos);
  EXPECT_NE(message("dwa: {prediction: {horizon_s: 1000}}\n").find("horizon_s"), std::string::npos);
  EXPECT_NE(message("global: {crossing_cost_weight: -2}\n").find("crossing_cost_weight"), std::string::npos);
  // Round trip.
  NavigatorOptions w;
  w.dwa.prediction.k_sigma = 1.25;
  w.dwa.prediction.enabled = false;
  w.global.crossing_cost_weight = 0.5;
  const NavigatorOptions back = ParseNavigatorOptions(NavigatorOptionsToYaml(w), "round-trip");
  EXPECT_EQ(back.dwa.prediction.k_sigma, 1.25);
  EXPECT_FALSE(back.dwa.prediction.enabled);
  EXPECT_EQ(back.global.crossing_cost_weight, 0.5);
}

}  // namespace
}  // namespace fusion::plan
