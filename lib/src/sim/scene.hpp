#pragma once
// Private to the sim module: the world at one instant flattened into a list of solids with their
// bounds, closed-form ray intersections, and a small deterministic random generator.
#include <cmath>
#include <utility>
#include <cstdint>
#include <limits>
#include <vector>

#include "fusion/sim/world.hpp"

namespace fusion::sim::internal {

struct Aabb {
  Vec3 min = Vec3::Constant(std::numeric_limits<double>::infinity());
  Vec3 max = Vec3::Constant(-std::numeric_limits<double>::infinity());
  void Extend(const Vec3& p) {
    min = min.cwiseMin(p);
    max = max.cwiseMax(p);
  }
  /// Euclidean distance from p to the box (0 inside).
  double Distance(const Vec3& p) const {
    const Vec3 d = (min - p).cwiseMax(p - max).cwiseMax(Vec3::Zero());
    return d.norm();
  }
  /// Corner k (bit 0: x, bit 1: y, bit 2: z).
  Vec3 Corner(int k) const {
    return {(k & 1) ? max.x() : min.x(), (k & 2) ? max.y() : min.y(), (k & 4) ? max.z() : min.z()};
  }
};

/// One primitive in world coordinates, ready for intersection.
struct Solid {
  enum Kind : std::uint8_t { kBox, kCylinder, kPrism };
  Kind kind = kBox;
  int object = -1;
  double cx = 0, cy = 0;      // box centre / cylinder axis
  double c = 1, s = 0;        // box: cos / sin of yaw
  double hx = 0, hy = 0;      // box: half extents
  double r = 0;               // cylinder radius
  double z0 = 0, z1 = 0;      // z range
  const std::vector<Vec2>* polygon = nullptr;  // prism vertices (owned by the World)
  Aabb aabb;
};

/// The world at one instant: static primitives plus the people's bodies at t.
struct Scene {
  std::vector<Solid> solids;
  bool floor = true;
  bool has_ceiling = false;
  double ceiling_z = 0.0;
};

Scene BuildScene(const World& world, TimeNs t);

/// Smallest ray parameter s in (s_min, s_best) at which origin + s * dir meets the solid's
/// surface; on success updates s_best and n (unit normal facing the origin) and returns true.
/// dir need not be unit (s is then in units of |dir|).
bool Intersect(const Solid& solid, const Vec3& origin, const Vec3& dir, double s_min, double& s_best, Vec3& n);

/// Slab test of a ray against an axis-aligned box given relative to the ray's origin
/// (lo[i] = box_min[i] - origin[i], hi[i] = box_max[i] - origin[i]); d is the direction and inv_d
/// its reciprocal per axis (ignored where d is 0). A ray starting inside meets the exit face.
/// On a hit in (s_min, s_best) sets s_best and the axis of the face met, and returns true.
inline bool SlabHit(const double lo[3], const double hi[3], const double d[3], const double inv_d[3], double s_min,
                    double& s_best, int& axis) {
  double t_enter = -std::numeric_limits<double>::infinity(), t_exit = std::numeric_limits<double>::infinity();
  int enter_axis = -1, exit_axis = -1;
  for (int i = 0; i < 3; ++i) {
    if (d[i] == 0.0) {
      if (lo[i] > 0.0 || hi[i] < 0.0) return false;
      continue;
    }
    double t0 = lo[i] * inv_d[i], t1 = hi[i] * inv_d[i];
    if (t0 > t1) std::swap(t0, t1);
    if (t0 > t_enter) {
      t_enter = t0;
      enter_axis = i;
    }
    if (t1 < t_exit) {
      t_exit = t1;
      exit_axis = i;
    }
    if (t_enter > t_exit || t_enter >= s_best) return false;
  }
  double t;
  int a;
  if (t_enter > s_min) {
    t = t_enter;
    a = enter_axis;
  } else if (t_exit > s_min) {
    t = t_exit;
    a = exit_axis;
  } else {
    return false;
  }
  if (t >= s_best || a < 0) return false;
  s_best = t;
  axis = a;
  return true;
}

/// Floor and ceiling: same contract as Intersect.
bool IntersectPlanes(const Scene& scene, const Vec3& origin, const Vec3& dir, double s_min, double& s_best,
                     Vec3& n);

/// Point-in-polygon (even-odd rule; points on the boundary count as inside up to rounding).
bool InsidePolygon(const std::vector<Vec2>& polygon, const Vec2& p);

/// xoshiro256** seeded through SplitMix64: cheap to seed per image row, identical on every
/// platform (the standard distributions are not), so renders are reproducible bit for bit.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) {
    for (auto& w : s_) {
      seed += 0x9E3779B97F4A7C15ULL;
      std::uint64_t z = seed;
      z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
      z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
      w = z ^ (z >> 31);
    }
  }
  std::uint64_t Next() {
    const std::uint64_t result = Rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = Rotl(s_[3], 45);
    return result;
  }
  /// Uniform in [0, 1).
  double Uniform() { return static_cast<double>(Next() >> 11) * 0x1.0p-53; }
  /// Standard normal (Marsaglia's polar method: no trigonometry, one log per two values).
  double Normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    double a, b, r2;
    do {
      a = 2.0 * Uniform() - 1.0;
      b = 2.0 * Uniform() - 1.0;
      r2 = a * a + b * b;
    } while (r2 >= 1.0 || r2 == 0.0);
    const double f = std::sqrt(-2.0 * std::log(r2) / r2);
    spare_ = b * f;
    has_spare_ = true;
    return a * f;
  }

 private:
  static std::uint64_t Rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4];
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace fusion::sim::internal
