#include "fusion/plan/prediction.hpp"

#include <algorithm>
#include <cmath>
#include <string>

#include "fusion/core/error.hpp"
#include "prediction_internal.hpp"

namespace fusion::plan {
namespace {

void Require(bool ok, const std::string& rule) {
  if (!ok) throw InputError("dwa.prediction." + rule);
}

}  // namespace

void PredictionOptions::Validate() const {
  auto finite_nonneg = [](double x) { return x >= 0.0 && std::isfinite(x); };
  Require(finite_nonneg(k_sigma), "k_sigma must be >= 0");
  Require(finite_nonneg(max_inflation_m), "max_inflation_m must be >= 0");
  Require(finite_nonneg(process_noise_m2ps3), "process_noise_m2ps3 must be >= 0");
  Require(finite_nonneg(personal_space_m), "personal_space_m must be >= 0");
  Require(finite_nonneg(ttc_weight), "ttc_weight must be >= 0");
  Require(near_m > 0.0 && std::isfinite(near_m), "near_m must be > 0");
  Require(horizon_s >= 0.0 && horizon_s <= 60.0, "horizon_s must be in [0, 60]");
  Require(evasion_v_min_mps <= 0.0 && std::isfinite(evasion_v_min_mps), "evasion_v_min_mps must be <= 0");
  Require(oncoming_horizon_s >= horizon_s && oncoming_horizon_s <= 60.0,
          "oncoming_horizon_s must be in [horizon_s, 60]");
  Require(oncoming_angle_rad >= 0.0 && oncoming_angle_rad <= 0.5 * kPi,
          "oncoming_angle_rad must be in [0, pi/2]");
}

double PredictedPositionVariance(const MovingObstacle& ob, double t, double q) {
  const Eigen::Matrix4d& C = ob.covariance;
  const Eigen::Matrix2d P =
      C.topLeftCorner<2, 2>() + t * (C.topRightCorner<2, 2>() + C.bottomLeftCorner<2, 2>()) +
      t * t * C.bottomRightCorner<2, 2>() + (q * t * t * t / 3.0) * Eigen::Matrix2d::Identity();
  // Largest eigenvalue of the symmetric part, in closed form.
  const double a = P(0, 0), d = P(1, 1), b = 0.5 * (P(0, 1) + P(1, 0));
  const double mean = 0.5 * (a + d), half = std::sqrt(0.25 * (a - d) * (a - d) + b * b);
  return std::max(0.0, mean + half);
}

PredictedDisc PredictDisc(const MovingObstacle& ob, double t, const PredictionOptions& o) {
  const double sigma = std::sqrt(PredictedPositionVariance(ob, t, o.process_noise_m2ps3));
  return {ob.position_m + t * ob.velocity_mps,
          ob.radius_m + o.personal_space_m + std::min(o.k_sigma * sigma, o.max_inflation_m)};
}

double FootprintDiscClearance(const Footprint& fp, const Pose2& pose, const PredictedDisc& disc) {
  return internal::DiscClearance(fp, pose.x, pose.y, std::cos(pose.theta), std::sin(pose.theta),
                                 disc.centre_m.x(), disc.centre_m.y(), disc.radius_m);
}

std::vector<CostZone> CrossingZones(const std::vector<MovingObstacle>& obstacles, double horizon_s,
                                    double robot_radius_m, double margin_m) {
  std::vector<CostZone> zones;
  zones.reserve(obstacles.size());
  for (const MovingObstacle& ob : obstacles) {
    zones.push_back({ob.position_m, ob.position_m + horizon_s * ob.velocity_mps,
                     ob.radius_m + robot_radius_m + margin_m});
  }
  return zones;
}

namespace internal {

void CheckObstacle(const MovingObstacle& ob) {
  FUSION_CHECK(ob.position_m.allFinite() && ob.velocity_mps.allFinite() && ob.covariance.allFinite(),
               "MovingObstacle: position, velocity and covariance must be finite");
  FUSION_CHECK(ob.radius_m > 0.0 && std::isfinite(ob.radius_m), "MovingObstacle: radius_m must be > 0");
}

double PolygonDistance(const std::vector<Vec2>& poly, double px, double py) {
  double best2 = std::numeric_limits<double>::infinity();
  bool inside = false;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const double ax = poly[j].x(), ay = poly[j].y(), bx = poly[i].x(), by = poly[i].y();
    const double ex = bx - ax, ey = by - ay;
    const double len2 = ex * ex + ey * ey;
    const double t = std::clamp(((px - ax) * ex + (py - ay) * ey) / len2, 0.0, 1.0);
    const double dx = px - (ax + t * ex), dy = py - (ay + t * ey);
    best2 = std::min(best2, dx * dx + dy * dy);
    if ((by > py) != (ay > py) && px < (ax - bx) * (py - by) / (ay - by) + bx) inside = !inside;
  }
  const double d = std::sqrt(best2);
  return inside ? -d : d;
}

}  // namespace internal
}  // namespace fusion::plan
