// 2D LiDAR rendering: exact ray casting per beam with angular culling. A solid can only be met by
// beams whose angle lies in the angular interval its bounding box covers seen from the laser
// (projected onto the scan plane), and only if the box crosses the scan plane at all.
#include <algorithm>
#include <cmath>

#include "fusion/core/error.hpp"
#include "fusion/sim/sensors.hpp"
#include "sim/scene.hpp"

namespace fusion::sim {

ScanOptions ScanOptions::Exact() {
  ScanOptions o;
  o.range_sigma_m = 0.0;
  o.dropout_rate = 0.0;
  return o;
}

void ScanOptions::Validate() const {
  if (!std::isfinite(angle_min_rad)) throw InputError("scan: angle_min_rad must be finite");
  if (!(angle_increment_rad > 0.0)) throw InputError("scan: angle_increment_rad must be positive");
  if (num_beams < 1) throw InputError("scan: num_beams must be >= 1");
  if (angle_increment_rad * (num_beams - 1) > 2.0 * kPi + 1e-9)
    throw InputError("scan: the beams must span at most 360 degrees");
  if (!(range_min_m >= 0.0)) throw InputError("scan: range_min_m must be >= 0");
  if (!(range_max_m > range_min_m) || !std::isfinite(range_max_m))
    throw InputError("scan: range_max_m must be finite and above range_min_m");
  if (!(range_sigma_m >= 0.0)) throw InputError("scan: range_sigma_m must be >= 0");
  if (!(dropout_rate >= 0.0 && dropout_rate <= 1.0)) throw InputError("scan: dropout_rate must be in [0, 1]");
}

io::ScanRecord RenderScan(const World& world, TimeNs t, const Isometry3& T_world_laser, const ScanOptions& options,
                          std::mt19937_64& rng) {
  options.Validate();
  const internal::Scene scene = internal::BuildScene(world, t);
  const Mat3 R_world_laser = T_world_laser.linear();
  const Mat3 R_laser_world = R_world_laser.transpose();
  const Vec3 o = T_world_laser.translation();
  const int n = options.num_beams;

  struct Candidate {
    double min_range;
    int solid;
  };
  std::vector<Candidate> cands;
  for (size_t i = 0; i < scene.solids.size(); ++i) {
    const internal::Aabb& box = scene.solids[i].aabb;
    const double dist = box.Distance(o);
    if (dist > options.range_max_m) continue;
    cands.push_back({dist, static_cast<int>(i)});
  }
  std::sort(cands.begin(), cands.end(), [](const Candidate& a, const Candidate& b) {
    return a.min_range < b.min_range || (a.min_range == b.min_range && a.solid < b.solid);
  });

  // Beam lists, in candidate (distance) order.
  std::vector<std::vector<int>> beams(static_cast<size_t>(n));
  for (const Candidate& c : cands) {
    const internal::Aabb& box = scene.solids[static_cast<size_t>(c.solid)].aabb;
    Vec3 p[8];
    double zmin = std::numeric_limits<double>::infinity(), zmax = -zmin;
    double xmin = zmin, xmax = -zmin, ymin = zmin, ymax = -zmin;
    for (int k = 0; k < 8; ++k) {
      p[k] = R_laser_world * (box.Corner(k) - o);
      zmin = std::min(zmin, p[k].z());
      zmax = std::max(zmax, p[k].z());
      xmin = std::min(xmin, p[k].x());
      xmax = std::max(xmax, p[k].x());
      ymin = std::min(ymin, p[k].y());
      ymax = std::max(ymax, p[k].y());
    }
    if (zmin > 0.0 || zmax < 0.0) continue;  // does not cross the scan plane
    int first = 0, last = n - 1;
    bool all = xmin <= 0.0 && xmax >= 0.0 && ymin <= 0.0 && ymax >= 0.0;
    double centre = 0.0, half = 0.0;
    if (!all) {
      // The laser is outside the (convex) projected box: its angular extent is < pi.
      centre = std::atan2(0.5 * (ymin + ymax), 0.5 * (xmin + xmax));
      for (int k = 0; k < 8; ++k) half = std::max(half, std::abs(WrapAngle(std::atan2(p[k].y(), p[k].x()) - centre)));
    }
    auto add_range = [&](int a, int b) {
      for (int i = std::max(a, 0); i <= std::min(b, n - 1); ++i) beams[static_cast<size_t>(i)].push_back(c.solid);
    };
    if (all) {
      add_range(first, last);
      continue;
    }
    for (int wrap = -1; wrap <= 1; ++wrap) {
      const double lo = centre - half + 2.0 * kPi * wrap - options.angle_min_rad;
      const double hi = centre + half + 2.0 * kPi * wrap - options.angle_min_rad;
      const double a = std::ceil(lo / options.angle_increment_rad - 1e-9);
      const double b = std::floor(hi / options.angle_increment_rad + 1e-9);
      if (b < 0.0 || a > n - 1) continue;
      add_range(static_cast<int>(std::max(a, 0.0)), static_cast<int>(std::min(b, n - 1.0)));
    }
  }

  io::ScanRecord scan;
  scan.t_ns = t;
  scan.angle_min_rad = options.angle_min_rad;
  scan.angle_increment_rad = options.angle_increment_rad;
  scan.range_min_m = options.range_min_m;
  scan.range_max_m = options.range_max_m;
  scan.ranges_m.assign(static_cast<size_t>(n), std::numeric_limits<float>::infinity());

  internal::Rng gen(rng());
  const double s_limit = std::nextafter(options.range_max_m, std::numeric_limits<double>::infinity());
  constexpr double kMinS = 1e-9;
  std::vector<double> min_range_of(scene.solids.size(), 0.0);
  for (const Candidate& c : cands) min_range_of[static_cast<size_t>(c.solid)] = c.min_range;
  for (int i = 0; i < n; ++i) {
    const double a = options.angle_min_rad + options.angle_increment_rad * i;
    const Vec3 d = R_world_laser * Vec3(std::cos(a), std::sin(a), 0.0);
    double s = s_limit;
    Vec3 normal;
    bool hit = internal::IntersectPlanes(scene, o, d, kMinS, s, normal);
    for (int solid : beams[static_cast<size_t>(i)]) {
      if (min_range_of[static_cast<size_t>(solid)] > s) break;
      hit |= internal::Intersect(scene.solids[static_cast<size_t>(solid)], o, d, kMinS, s, normal);
    }
    if (!hit) continue;
    double r = s;
    if (options.dropout_rate > 0.0 && gen.Uniform() < options.dropout_rate) continue;
    if (options.range_sigma_m > 0.0) r += options.range_sigma_m * gen.Normal();
    if (r < options.range_min_m || r > options.range_max_m) continue;
    scan.ranges_m[static_cast<size_t>(i)] = static_cast<float>(r);
  }
  return scan;
}

}  // namespace fusion::sim
