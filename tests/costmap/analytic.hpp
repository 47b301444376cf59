#pragma once
// Analytic planar scenes for the costmap tests: vertical discs (people, legs) and wall segments,
// with exact ranges of a planar scanner and exact camera points (no renderer involved).
#include <cmath>
#include <limits>
#include <vector>

#include "fusion/core/types.hpp"
#include "fusion/io/streams.hpp"

namespace fusion::costmap::test {

struct Disc {
  Vec2 center;
  double radius_m;
};
struct Segment {
  Vec2 a, b;
};
struct PlanarScene {
  std::vector<Disc> discs;
  std::vector<Segment> walls;

  /// Distance along the unit direction d from o to the first surface, or +inf.
  double Cast(const Vec2& o, const Vec2& d) const {
    double best = std::numeric_limits<double>::infinity();
    for (const Disc& c : discs) {
      const Vec2 m = o - c.center;
      const double b = m.dot(d), q = m.squaredNorm() - c.radius_m * c.radius_m;
      const double disc = b * b - q;
      if (disc < 0) continue;
      const double t = -b - std::sqrt(disc);
      if (t > 0 && t < best) best = t;
    }
    for (const Segment& s : walls) {
      const Vec2 e = s.b - s.a;
      const double den = d.x() * e.y() - d.y() * e.x();
      if (std::abs(den) < 1e-12) continue;
      const Vec2 w = s.a - o;
      const double t = (w.x() * e.y() - w.y() * e.x()) / den;
      const double u = (w.x() * d.y() - w.y() * d.x()) / den;
      if (t > 0 && u >= 0 && u <= 1 && t < best) best = t;
    }
    return best;
  }
};

/// A Hokuyo UTM-30LX-like scan (1081 beams over 270 degrees, 0.1 .. 30 m) of the scene from a
/// laser at `pose_map_laser`; no return = +inf.
inline io::ScanRecord AnalyticScan(const PlanarScene& scene, const Pose2& pose_map_laser, int beams = 1081,
                                   double fov_rad = DegToRad(270.0), double range_max_m = 30.0) {
  io::ScanRecord s;
  s.angle_min_rad = -fov_rad / 2;
  s.angle_increment_rad = fov_rad / (beams - 1);
  s.range_min_m = 0.1;
  s.range_max_m = range_max_m;
  s.ranges_m.resize(beams);
  for (int i = 0; i < beams; ++i) {
    const double a = pose_map_laser.theta + s.Angle(i);
    const double r = scene.Cast(pose_map_laser.translation(), Vec2(std::cos(a), std::sin(a)));
    s.ranges_m[i] = r <= range_max_m ? static_cast<float>(r) : std::numeric_limits<float>::infinity();
  }
  return s;
}

/// A level camera at height `height_m` on pose `pose_map_cam2d` (x forward in the plane): its
/// optical frame in the map frame.
inline Isometry3 LevelCamera(const Pose2& pose_map_cam2d, double height_m) {
  Isometry3 T = Isometry3::Identity();
  Mat3 R_base_opt;  // optical z = forward (x), x = right (-y), y = down (-z)
  R_base_opt << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  T.linear() = Eigen::AngleAxisd(pose_map_cam2d.theta, Vec3::UnitZ()).toRotationMatrix() * R_base_opt;
  T.translation() = Vec3(pose_map_cam2d.x, pose_map_cam2d.y, height_m);
  return T;
}

/// Points a camera at `pose_map_cam2d` (hfov, range limit) would measure of the scene: per
/// bearing (step `bearing_step_rad`) the floor from `floor_from_m` up to the nearest surface, and
/// a column of points on that surface between heights z0 and z1 (if within range).
inline Points3f AnalyticCameraPoints(const PlanarScene& scene, const Pose2& pose_map_cam2d, double hfov_rad,
                                     double max_range_m, double z0_m = 0.1, double z1_m = 1.0,
                                     double bearing_step_rad = 0.004, double floor_from_m = 0.3,
                                     double floor_step_m = 0.04) {
  Points3f pts;
  for (double b = -hfov_rad / 2; b <= hfov_rad / 2; b += bearing_step_rad) {
    const double a = pose_map_cam2d.theta + b;
    const Vec2 d(std::cos(a), std::sin(a));
    const double hit = scene.Cast(pose_map_cam2d.translation(), d);
    const double floor_to = std::min(hit, max_range_m);
    for (double r = floor_from_m; r < floor_to; r += floor_step_m) {
      const Vec2 p = pose_map_cam2d.translation() + d * r;
      pts.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.0f);
    }
    if (hit <= max_range_m) {
      const Vec2 p = pose_map_cam2d.translation() + d * hit;
      for (double z = z0_m; z <= z1_m; z += 0.05)
        pts.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(z));
    }
  }
  return pts;
}

}  // namespace fusion::costmap::test
