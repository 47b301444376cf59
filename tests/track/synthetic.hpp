#pragma once
// Synthetic 2D sensor points for the tracker's unit tests: what a planar range sensor at `eye`
// sees of circles (legs, bodies) and wall segments, first hits only, beams `step_rad` apart.
#include <cmath>
#include <optional>
#include <random>
#include <vector>

#include "fusion/core/types.hpp"

namespace fusion::track::testing {

struct Circle {
  Vec2 centre;
  double radius;
};
struct Wall {
  Vec2 a, b;
};

/// Range along the unit ray from eye to the circle's near side, if it meets it.
inline std::optional<double> RayCircle(const Vec2& eye, const Vec2& dir, const Circle& c) {
  const Vec2 m = eye - c.centre;
  const double b = m.dot(dir), cc = m.squaredNorm() - c.radius * c.radius;
  const double disc = b * b - cc;
  if (disc < 0.0) return std::nullopt;
  const double t = -b - std::sqrt(disc);
  if (t <= 0.0) return std::nullopt;
  return t;
}

inline std::optional<double> RayWall(const Vec2& eye, const Vec2& dir, const Wall& w) {
  const Vec2 e = w.b - w.a;
  const double den = dir.x() * (-e.y()) - dir.y() * (-e.x());
  if (std::abs(den) < 1e-12) return std::nullopt;
  const Vec2 r = w.a - eye;
  const double t = (r.x() * (-e.y()) - r.y() * (-e.x())) / den;
  const double s = (dir.x() * r.y() - dir.y() * r.x()) / den;
  if (t <= 0.0 || s < 0.0 || s > 1.0) return std::nullopt;
  return t;
}

/// A full 360-degree scan of circles and walls from `eye`, beams `step_rad` apart, ranges to
/// `max_range_m`, Gaussian range noise `sigma_m` (0: exact) from `rng`.
inline std::vector<Vec2> Scan(const Vec2& eye, const std::vector<Circle>& circles, const std::vector<Wall>& walls,
                              double step_rad, double max_range_m, double sigma_m, std::mt19937_64& rng) {
  std::vector<Vec2> out;
  std::normal_distribution<double> noise(0.0, 1.0);
  const int n = static_cast<int>(std::floor(2.0 * kPi / step_rad));
  for (int k = 0; k < n; ++k) {
    const double a = -kPi + k * step_rad;
    const Vec2 dir(std::cos(a), std::sin(a));
    double best = max_range_m;
    bool hit = false;
    for (const Circle& c : circles)
      if (auto t = RayCircle(eye, dir, c); t && *t < best) best = *t, hit = true;
    for (const Wall& w : walls)
      if (auto t = RayWall(eye, dir, w); t && *t < best) best = *t, hit = true;
    if (!hit) continue;
    if (sigma_m > 0.0) best += sigma_m * noise(rng);
    out.push_back(eye + best * dir);
  }
  return out;
}

}  // namespace fusion::track::testing
