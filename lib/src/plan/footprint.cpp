#include "fusion/plan/footprint.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "fusion/core/error.hpp"

namespace fusion::plan {
namespace {

double PointSegmentDistance(const Vec2& p, const Vec2& a, const Vec2& b) {
  const Vec2 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

// Even-odd rule.
bool Inside(const std::vector<Vec2>& poly, const Vec2& p) {
  bool in = false;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Vec2& a = poly[i];
    const Vec2& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) &&
        p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x()) {
      in = !in;
    }
  }
  return in;
}

}  // namespace

double Footprint::CircumscribedRadius() const {
  if (IsCircle()) return radius_m;
  double r = 0.0;
  for (const Vec2& p : polygon_base) r = std::max(r, p.norm());
  return r;
}

double Footprint::InscribedRadius() const {
  if (IsCircle()) return radius_m;
  double r = std::numeric_limits<double>::infinity();
  for (size_t i = 0; i < polygon_base.size(); ++i) {
    r = std::min(r, PointSegmentDistance(Vec2::Zero(), polygon_base[i],
                                         polygon_base[(i + 1) % polygon_base.size()]));
  }
  return r;
}

void Footprint::Validate() const {
  if (IsCircle()) {
    if (!(radius_m > 0.0) || !std::isfinite(radius_m)) throw InputError("footprint.radius_m must be > 0");
    return;
  }
  if (polygon_base.size() < 3) throw InputError("footprint.polygon needs at least 3 vertices");
  for (size_t i = 0; i < polygon_base.size(); ++i) {
    if (!polygon_base[i].allFinite()) throw InputError("footprint.polygon: vertex " + std::to_string(i) + " is not finite");
    if ((polygon_base[i] - polygon_base[(i + 1) % polygon_base.size()]).norm() < 1e-6) {
      throw InputError("footprint.polygon: edge " + std::to_string(i) + " has zero length");
    }
  }
  if (!Inside(polygon_base, Vec2::Zero()) || InscribedRadius() <= 0.0) {
    throw InputError("footprint.polygon must contain base_link's origin (0, 0) strictly inside");
  }
}

FootprintModel::FootprintModel(const Footprint& footprint, double resolution_m) : footprint_(footprint) {
  footprint_.Validate();
  FUSION_CHECK(resolution_m > 0.0, "FootprintModel: resolution_m must be > 0");
  circumscribed_m_ = footprint_.CircumscribedRadius();
  inscribed_m_ = footprint_.InscribedRadius();
  if (footprint_.IsCircle()) return;
  // Edge samples at most half a cell apart, vertices included, so that no obstacle cell can sit
  // between two samples without one of them falling in it or next to it.
  const double spacing = 0.5 * resolution_m;
  const auto& poly = footprint_.polygon_base;
  for (size_t i = 0; i < poly.size(); ++i) {
    const Vec2& a = poly[i];
    const Vec2& b = poly[(i + 1) % poly.size()];
    const int n = std::max(1, static_cast<int>(std::ceil((b - a).norm() / spacing)));
    for (int k = 0; k < n; ++k) samples_base_.push_back(a + (b - a) * (static_cast<double>(k) / n));
  }
}

double FootprintModel::Clearance(const GridView& grid, const Pose2& pose_map, double exact_below_m) const {
  const double d_centre = grid.ObstacleDistance(pose_map.translation());
  if (footprint_.IsCircle()) return d_centre - footprint_.radius_m;
  // An obstacle inside the polygon (deeper than the inscribed circle) is contact.
  if (d_centre < inscribed_m_) return d_centre - inscribed_m_;
  const double lower_bound = d_centre - circumscribed_m_;
  if (lower_bound >= exact_below_m) return lower_bound;
  const double c = std::cos(pose_map.theta), s = std::sin(pose_map.theta);
  double best = std::numeric_limits<double>::infinity();
  for (const Vec2& q : samples_base_) {
    const Vec2 p(pose_map.x + c * q.x() - s * q.y(), pose_map.y + s * q.x() + c * q.y());
    best = std::min(best, grid.ObstacleDistance(p));
  }
  return best;
}

}  // namespace fusion::plan
