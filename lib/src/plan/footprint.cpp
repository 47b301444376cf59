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

// GridView::ObstacleDistance without the division and floor (the polygon's inner loop).
inline double FastObstacleDistance(const GridView& g, double inv_res, double x, double y) {
  const double fx = (x - g.origin_m.x()) * inv_res, fy = (y - g.origin_m.y()) * inv_res;
  if (!(fx >= 0.0 && fy >= 0.0 && fx < g.width && fy < g.height)) return -0.5 * g.resolution_m;
  return g.InterpolatedDistance(fx, fy) - 0.5 * g.resolution_m;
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
  // Edge points at most half a cell apart, so that no obstacle cell can sit between two of them.
  spacing_m_ = 0.5 * resolution_m;
}

double FootprintModel::Clearance(const GridView& grid, const Pose2& pose_map, double exact_below_m) const {
  return Clearance(grid, pose_map.x, pose_map.y, std::cos(pose_map.theta), std::sin(pose_map.theta), exact_below_m);
}

double FootprintModel::Clearance(const GridView& grid, double x, double y, double c, double s,
                                 double exact_below_m) const {
  const double d_centre = grid.ObstacleDistance(Vec2(x, y));
  if (footprint_.IsCircle()) return d_centre - footprint_.radius_m;
  // An obstacle inside the polygon (deeper than the inscribed circle) is contact.
  if (d_centre < inscribed_m_) return d_centre - inscribed_m_;
  const double lower_bound = d_centre - circumscribed_m_;
  if (lower_bound >= exact_below_m) return lower_bound;
  // Along each edge, the distance field is 1-Lipschitz: from a point at distance d, the next
  // (d - best) metres (less the cell quantisation) cannot come below the running minimum `best`,
  // so they are skipped.
  double best = exact_below_m;
  const double inv_res = 1.0 / grid.resolution_m;
  const double quantisation_m = std::sqrt(2.0) * grid.resolution_m;
  const auto& poly = footprint_.polygon_base;
  for (size_t i = 0; i < poly.size(); ++i) {
    const Vec2& a = poly[i];
    const Vec2& b = poly[(i + 1) % poly.size()];
    const Vec2 A(x + c * a.x() - s * a.y(), y + s * a.x() + c * a.y());
    const Vec2 B(x + c * b.x() - s * b.y(), y + s * b.x() + c * b.y());
    const double length = (B - A).norm();
    const Vec2 dir = (B - A) / length;
    for (double t = 0.0; t < length;) {
      const double d = FastObstacleDistance(grid, inv_res, A.x() + t * dir.x(), A.y() + t * dir.y());
      if (d <= 0.0) return d;  // contact: no need to look further
      if (d < best) best = d;
      // The lookups are 1-Lipschitz only up to a cell diagonal (the field is sampled at centres).
      t += std::max(spacing_m_, d - best - quantisation_m);
    }
  }
  return std::max(best, lower_bound);
}

}  // namespace fusion::plan
