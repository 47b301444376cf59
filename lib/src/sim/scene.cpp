#include "sim/scene.hpp"

#include <algorithm>

#include "fusion/core/error.hpp"

namespace fusion::sim::internal {
namespace {

Solid FromBox(const Box& b) {
  Solid s;
  s.kind = Solid::kBox;
  s.object = b.object;
  s.cx = b.center_xy.x();
  s.cy = b.center_xy.y();
  s.c = std::cos(b.yaw_rad);
  s.s = std::sin(b.yaw_rad);
  s.hx = 0.5 * b.size_xy.x();
  s.hy = 0.5 * b.size_xy.y();
  s.z0 = b.z_min_m;
  s.z1 = b.z_max_m;
  const double ex = std::abs(s.c) * s.hx + std::abs(s.s) * s.hy;
  const double ey = std::abs(s.s) * s.hx + std::abs(s.c) * s.hy;
  s.aabb.min = Vec3(s.cx - ex, s.cy - ey, s.z0);
  s.aabb.max = Vec3(s.cx + ex, s.cy + ey, s.z1);
  return s;
}

Solid FromCylinder(const Cylinder& c) {
  Solid s;
  s.kind = Solid::kCylinder;
  s.object = c.object;
  s.cx = c.center_xy.x();
  s.cy = c.center_xy.y();
  s.r = c.radius_m;
  s.z0 = c.z_min_m;
  s.z1 = c.z_max_m;
  s.aabb.min = Vec3(s.cx - s.r, s.cy - s.r, s.z0);
  s.aabb.max = Vec3(s.cx + s.r, s.cy + s.r, s.z1);
  return s;
}

Solid FromPrism(const Prism& p) {
  Solid s;
  s.kind = Solid::kPrism;
  s.object = p.object;
  s.polygon = &p.polygon_xy;
  s.z0 = p.z_min_m;
  s.z1 = p.z_max_m;
  for (const Vec2& v : p.polygon_xy) {
    s.aabb.Extend(Vec3(v.x(), v.y(), s.z0));
    s.aabb.Extend(Vec3(v.x(), v.y(), s.z1));
  }
  return s;
}

// Horizontal cap at height z: the ray meets it at s = (z - oz) / dz; `inside` tests the xy point.
template <typename Inside>
void CapHit(double z, const Vec3& o, const Vec3& d, double s_min, double& s_best, Vec3& n, bool& hit,
            Inside inside) {
  if (d.z() == 0.0) return;
  const double s = (z - o.z()) / d.z();
  if (s <= s_min || s >= s_best) return;
  if (!inside(o.x() + s * d.x(), o.y() + s * d.y())) return;
  s_best = s;
  n = Vec3(0, 0, d.z() > 0 ? -1.0 : 1.0);
  hit = true;
}

bool IntersectBox(const Solid& b, const Vec3& o, const Vec3& d, double s_min, double& s_best, Vec3& n) {
  // Into the box frame (rotation about z): p_local = R^T (p - c).
  const double px = o.x() - b.cx, py = o.y() - b.cy;
  const double lx = b.c * px + b.s * py, ly = -b.s * px + b.c * py;
  const double lo[3] = {-b.hx - lx, -b.hy - ly, b.z0 - o.z()};
  const double hi[3] = {b.hx - lx, b.hy - ly, b.z1 - o.z()};
  const double ld[3] = {b.c * d.x() + b.s * d.y(), -b.s * d.x() + b.c * d.y(), d.z()};
  const double inv[3] = {1.0 / ld[0], 1.0 / ld[1], 1.0 / ld[2]};
  int axis = -1;
  if (!SlabHit(lo, hi, ld, inv, s_min, s_best, axis)) return false;
  // Normal facing the origin: against the direction along that axis, back to world.
  const double sign = ld[axis] > 0 ? -1.0 : 1.0;
  if (axis == 2) {
    n = Vec3(0, 0, sign);
  } else if (axis == 0) {
    n = Vec3(sign * b.c, sign * b.s, 0);
  } else {
    n = Vec3(-sign * b.s, sign * b.c, 0);
  }
  return true;
}

bool IntersectCylinder(const Solid& c, const Vec3& o, const Vec3& d, double s_min, double& s_best, Vec3& n) {
  bool hit = false;
  const double px = o.x() - c.cx, py = o.y() - c.cy;
  const double a = d.x() * d.x() + d.y() * d.y();
  if (a > 0.0) {
    const double bh = px * d.x() + py * d.y();  // half of b
    const double cc = px * px + py * py - c.r * c.r;
    const double disc = bh * bh - a * cc;
    if (disc >= 0.0) {
      const double sq = std::sqrt(disc);
      // Numerically stable roots.
      const double q = bh >= 0 ? -(bh + sq) : -(bh - sq);
      double r0 = q / a, r1 = q != 0.0 ? cc / q : r0;
      if (r0 > r1) std::swap(r0, r1);
      for (double s : {r0, r1}) {
        if (s <= s_min || s >= s_best) continue;
        const double z = o.z() + s * d.z();
        if (z < c.z0 || z > c.z1) continue;
        const double hx = px + s * d.x(), hy = py + s * d.y();
        Vec3 nn(hx, hy, 0.0);
        nn /= c.r;
        if (nn.dot(d) > 0) nn = -nn;
        n = nn;
        s_best = s;
        hit = true;
        break;
      }
    }
  }
  const double r2 = c.r * c.r;
  auto inside = [&](double x, double y) {
    const double dx = x - c.cx, dy = y - c.cy;
    return dx * dx + dy * dy <= r2;
  };
  CapHit(c.z0, o, d, s_min, s_best, n, hit, inside);
  CapHit(c.z1, o, d, s_min, s_best, n, hit, inside);
  return hit;
}

bool IntersectPrism(const Solid& p, const Vec3& o, const Vec3& d, double s_min, double& s_best, Vec3& n) {
  bool hit = false;
  const std::vector<Vec2>& poly = *p.polygon;
  const size_t m = poly.size();
  for (size_t i = 0; i < m; ++i) {
    const Vec2& a = poly[i];
    const Vec2& b = poly[(i + 1) % m];
    const Vec2 e = b - a;
    // o + s d = a + u e (in xy): solve the 2x2 system by Cramer's rule.
    const double den = d.x() * (-e.y()) - d.y() * (-e.x());
    if (den == 0.0) continue;  // parallel to the face: it is met edge-on only
    const double rx = a.x() - o.x(), ry = a.y() - o.y();
    const double s = (rx * (-e.y()) - ry * (-e.x())) / den;
    if (s <= s_min || s >= s_best) continue;
    const double u = (d.x() * ry - d.y() * rx) / den;
    if (u < 0.0 || u > 1.0) continue;
    const double z = o.z() + s * d.z();
    if (z < p.z0 || z > p.z1) continue;
    Vec3 nn(e.y(), -e.x(), 0.0);
    nn.normalize();
    if (nn.dot(d) > 0) nn = -nn;
    n = nn;
    s_best = s;
    hit = true;
  }
  auto inside = [&](double x, double y) { return InsidePolygon(poly, Vec2(x, y)); };
  CapHit(p.z0, o, d, s_min, s_best, n, hit, inside);
  CapHit(p.z1, o, d, s_min, s_best, n, hit, inside);
  return hit;
}

}  // namespace

bool InsidePolygon(const std::vector<Vec2>& polygon, const Vec2& p) {
  bool inside = false;
  const size_t m = polygon.size();
  for (size_t i = 0, j = m - 1; i < m; j = i++) {
    const Vec2& a = polygon[i];
    const Vec2& b = polygon[j];
    if ((a.y() > p.y()) != (b.y() > p.y())) {
      const double x = a.x() + (p.y() - a.y()) * (b.x() - a.x()) / (b.y() - a.y());
      if (p.x() < x) inside = !inside;
    }
  }
  return inside;
}

Scene BuildScene(const World& world, TimeNs t) {
  Scene scene;
  scene.floor = world.floor;
  scene.has_ceiling = world.ceiling_z_m.has_value();
  scene.ceiling_z = world.ceiling_z_m.value_or(0.0);
  scene.solids.reserve(world.boxes.size() + world.cylinders.size() + world.prisms.size() + world.people.size());
  for (const Box& b : world.boxes) scene.solids.push_back(FromBox(b));
  for (const Cylinder& c : world.cylinders) scene.solids.push_back(FromCylinder(c));
  for (const Prism& p : world.prisms) scene.solids.push_back(FromPrism(p));
  for (const Person& p : world.people) scene.solids.push_back(FromCylinder(p.BodyAt(t)));
  return scene;
}

bool Intersect(const Solid& solid, const Vec3& origin, const Vec3& dir, double s_min, double& s_best, Vec3& n) {
  switch (solid.kind) {
    case Solid::kBox:
      return IntersectBox(solid, origin, dir, s_min, s_best, n);
    case Solid::kCylinder:
      return IntersectCylinder(solid, origin, dir, s_min, s_best, n);
    case Solid::kPrism:
      return IntersectPrism(solid, origin, dir, s_min, s_best, n);
  }
  return false;
}

bool IntersectPlanes(const Scene& scene, const Vec3& o, const Vec3& d, double s_min, double& s_best, Vec3& n) {
  bool hit = false;
  if (scene.floor && d.z() < 0.0 && o.z() > 0.0) {
    const double s = -o.z() / d.z();
    if (s > s_min && s < s_best) {
      s_best = s;
      n = Vec3::UnitZ();
      hit = true;
    }
  }
  if (scene.has_ceiling && d.z() > 0.0 && o.z() < scene.ceiling_z) {
    const double s = (scene.ceiling_z - o.z()) / d.z();
    if (s > s_min && s < s_best) {
      s_best = s;
      n = -Vec3::UnitZ();
      hit = true;
    }
  }
  return hit;
}

}  // namespace fusion::sim::internal

namespace fusion::sim {

RayHit Raycast(const World& world, TimeNs t, const Vec3& origin_world, const Vec3& dir_world, double max_range_m) {
  RayHit result;
  const double norm = dir_world.norm();
  FUSION_CHECK(norm > 0.0 && std::isfinite(norm), "Raycast: direction must be finite and non-zero");
  const Vec3 d = dir_world / norm;
  const internal::Scene scene = internal::BuildScene(world, t);
  constexpr double kMinRange = 1e-9;  // metres: a ray does not hit the surface it starts on
  double s_best = std::nextafter(max_range_m, std::numeric_limits<double>::infinity());
  Vec3 n = Vec3::Zero();
  if (internal::IntersectPlanes(scene, origin_world, d, kMinRange, s_best, n)) {
    result.surface = n.z() > 0 ? HitSurface::kFloor : HitSurface::kCeiling;
    result.normal_world = n;
    result.range_m = s_best;
  }
  for (const internal::Solid& solid : scene.solids) {
    if (internal::Intersect(solid, origin_world, d, kMinRange, s_best, n)) {
      result.surface = HitSurface::kObject;
      result.object = solid.object;
      result.normal_world = n;
      result.range_m = s_best;
    }
  }
  return result;
}

}  // namespace fusion::sim
