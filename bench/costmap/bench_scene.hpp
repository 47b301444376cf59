#pragma once
// The costmap benchmarks' scene (bench_costmap and tests/costmap/test_costmap2d_agreement): a
// 12 m x 9 m room with 12 pillars and 3 people; the robot at the origin with the paper's rig:
// two D435 depth cameras (848 x 480, 87 deg HFOV, 0.2 m high, tilted 15 deg up, yawed +-40 deg)
// and a 1081-beam, 270-degree LiDAR.
#include <cmath>
#include <limits>
#include <vector>

#include "fusion/costmap/layered_costmap.hpp"

namespace fusion::costmap::bench {

struct Scene {
  double half_x = 6.0, half_y = 4.5;
  std::vector<Vec3> pillars;  // x, y, radius

  Scene() {
    for (int i = 0; i < 12; ++i) pillars.emplace_back(-5.0 + (i % 6) * 2.0, (i < 6 ? -2.5 : 2.5), 0.15);
    pillars.emplace_back(2.0, 0.4, 0.25);  // people
    pillars.emplace_back(3.5, -1.0, 0.25);
    pillars.emplace_back(-2.5, 0.8, 0.25);
  }
  // First hit of o + t d (3D; walls and pillars are vertical, up to 2.5 m; floor z = 0).
  double Cast(const Vec3& o, const Vec3& d) const {
    double best = std::numeric_limits<double>::infinity();
    if (d.z() < -1e-9) best = -o.z() / d.z();
    const auto wall = [&](double pos, double orig, double dir) {
      if (std::abs(dir) < 1e-12) return;
      const double t = (pos - orig) / dir;
      if (t > 0 && t < best) best = t;
    };
    wall(d.x() > 0 ? half_x : -half_x, o.x(), d.x());
    wall(d.y() > 0 ? half_y : -half_y, o.y(), d.y());
    const Vec2 o2 = o.head<2>(), d2 = d.head<2>();
    const double a = d2.squaredNorm();
    if (a > 1e-12) {
      for (const Vec3& p : pillars) {
        const Vec2 m = o2 - p.head<2>();
        const double b = m.dot(d2), q = m.squaredNorm() - p.z() * p.z();
        const double disc = b * b - a * q;
        if (disc < 0) continue;
        const double t = (-b - std::sqrt(disc)) / a;
        if (t > 0 && t < best) best = t;
      }
    }
    return best;
  }
};

inline Isometry3 CameraPose(double yaw_deg) {
  // base_link at the origin; optical frame: z forward, x right, y down; pitched 15 deg up.
  Mat3 R_base_opt;
  R_base_opt << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  Isometry3 T = Isometry3::Identity();
  T.linear() = Eigen::AngleAxisd(DegToRad(yaw_deg), Vec3::UnitZ()).toRotationMatrix() *
               Eigen::AngleAxisd(DegToRad(-15.0), Vec3::UnitY()).toRotationMatrix() * R_base_opt;
  T.translation() = Vec3(0.12, yaw_deg > 0 ? 0.1 : -0.1, 0.2);
  return T;
}

// The depth points (map frame) of a D435 at T, every `stride`-th pixel, depth 0.2 .. 6 m.
inline Points3f DepthPoints(const Scene& s, const Isometry3& T, int stride) {
  const int w = 848, h = 480;
  const double f = 424.0 / std::tan(DegToRad(43.5));
  Points3f pts;
  for (int v = 0; v < h; v += stride)
    for (int u = 0; u < w; u += stride) {
      const Vec3 ray_opt((u - (w - 1) / 2.0) / f, (v - (h - 1) / 2.0) / f, 1.0);
      const Vec3 d = T.linear() * ray_opt;
      const double t = s.Cast(T.translation(), d);
      if (!(t >= 0.2 && t <= 6.0)) continue;  // t is the z-depth since ray_opt.z == 1
      pts.push_back((T.translation() + t * d).cast<float>());
    }
  return pts;
}

inline io::ScanRecord Scan(const Scene& s) {
  io::ScanRecord r;
  r.angle_min_rad = -DegToRad(135.0);
  r.angle_increment_rad = DegToRad(0.25);
  r.range_min_m = 0.1;
  r.range_max_m = 30.0;
  r.ranges_m.resize(1081);
  for (int i = 0; i < 1081; ++i) {
    const double a = r.Angle(i);
    r.ranges_m[i] = static_cast<float>(s.Cast(Vec3(0.12, 0, 0.3), Vec3(std::cos(a), std::sin(a), 0)));
  }
  return r;
}

struct Inputs {
  Scene scene;
  io::ScanRecord scan;
  Points3f left, right;
  Isometry3 T_left, T_right, T_laser;
  explicit Inputs(int stride)
      : scan(Scan(scene)), T_left(CameraPose(40.0)), T_right(CameraPose(-40.0)), T_laser(Isometry3::Identity()) {
    left = DepthPoints(scene, T_left, stride);
    right = DepthPoints(scene, T_right, stride);
    T_laser.translation() = Vec3(0.12, 0, 0.3);
  }
  CostmapUpdateInput Input() const {
    CostmapUpdateInput in;
    in.scans.push_back({T_laser, &scan});
    in.cameras.push_back({T_left, DegToRad(87.0), &left});
    in.cameras.push_back({T_right, DegToRad(87.0), &right});
    return in;
  }
};

}  // namespace fusion::costmap::bench
