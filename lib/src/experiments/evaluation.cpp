#include "fusion/experiments/evaluation.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <sstream>

#include "fusion/core/error.hpp"
#include "fusion/plan/kinematics.hpp"
#include "robot_motion.hpp"

namespace fusion::sim {
namespace {

bool Touchable(double z_min_m, double z_max_m, double height_m) { return z_min_m < height_m && z_max_m > 0.0; }

double SegmentDistance(const Vec2& a, const Vec2& b, const Vec2& p) {
  const Vec2 ab = b - a;
  const double l2 = ab.squaredNorm();
  const double s = l2 > 0.0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
  return (a + s * ab - p).norm();
}

bool InsidePolygon(const std::vector<Vec2>& poly, const Vec2& p) {
  bool inside = false;
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) {
    const Vec2& a = poly[i];
    const Vec2& b = poly[j];
    if ((a.y() > p.y()) != (b.y() > p.y()) && p.x() < (b.x() - a.x()) * (p.y() - a.y()) / (b.y() - a.y()) + a.x())
      inside = !inside;
  }
  return inside;
}

// Do segments ab and cd cross at a point interior to both? (Touching and collinear overlaps
// are found by the endpoint-to-segment distances, which are then 0.)
bool SegmentsCross(const Vec2& a, const Vec2& b, const Vec2& c, const Vec2& d) {
  const auto cross = [](const Vec2& o, const Vec2& p, const Vec2& q) {
    return (p.x() - o.x()) * (q.y() - o.y()) - (p.y() - o.y()) * (q.x() - o.x());
  };
  const double d1 = cross(c, d, a), d2 = cross(c, d, b), d3 = cross(a, b, c), d4 = cross(a, b, d);
  return ((d1 > 0 && d2 < 0) || (d1 < 0 && d2 > 0)) && ((d3 > 0 && d4 < 0) || (d3 < 0 && d4 > 0));
}

double PointToPolygon(const std::vector<Vec2>& poly, const Vec2& p) {
  if (InsidePolygon(poly, p)) return 0.0;
  double d = std::numeric_limits<double>::infinity();
  for (size_t i = 0, j = poly.size() - 1; i < poly.size(); j = i++) d = std::min(d, SegmentDistance(poly[j], poly[i], p));
  return d;
}

std::string Num(double x) {
  if (!std::isfinite(x)) return "null";
  std::ostringstream s;
  s << std::setprecision(9) << x;
  return s.str();
}

std::string Quote(const std::string& text) {
  std::string out = "\"";
  for (const char c : text) {
    if (c == '"' || c == '\\') out += '\\';
    if (static_cast<unsigned char>(c) < 0x20) continue;
    out += c;
  }
  return out + "\"";
}

}  // namespace

double DistanceToBox(const Box& box, const Vec2& p_world) {
  const double c = std::cos(box.yaw_rad), s = std::sin(box.yaw_rad);
  const Vec2 d = p_world - box.center_xy;
  const Vec2 local(c * d.x() + s * d.y(), -s * d.x() + c * d.y());
  const Vec2 half = 0.5 * box.size_xy;
  const Vec2 outside((std::abs(local.x()) - half.x()), (std::abs(local.y()) - half.y()));
  return Vec2(std::max(outside.x(), 0.0), std::max(outside.y(), 0.0)).norm();
}

double DistanceToCylinder(const Cylinder& cylinder, const Vec2& p_world) {
  return std::max(0.0, (p_world - cylinder.center_xy).norm() - cylinder.radius_m);
}

double DistanceToPrism(const Prism& prism, const Vec2& p_world) {
  const auto& poly = prism.polygon_xy;
  if (poly.size() < 3) return std::numeric_limits<double>::infinity();
  return PointToPolygon(poly, p_world);
}

double PolygonDistance(const std::vector<Vec2>& a, const std::vector<Vec2>& b) {
  FUSION_CHECK(a.size() >= 3 && b.size() >= 3, "PolygonDistance: polygons need >= 3 vertices");
  // One inside the other (no edges cross) or overlapping (some edges cross): distance 0.
  if (InsidePolygon(b, a.front()) || InsidePolygon(a, b.front())) return 0.0;
  double d = std::numeric_limits<double>::infinity();
  for (size_t i = 0, j = a.size() - 1; i < a.size(); j = i++)
    for (size_t k = 0, l = b.size() - 1; k < b.size(); l = k++) {
      if (SegmentsCross(a[j], a[i], b[l], b[k])) return 0.0;
      // Two disjoint segments: the nearest pair has an endpoint of one of them.
      d = std::min({d, SegmentDistance(b[l], b[k], a[i]), SegmentDistance(a[j], a[i], b[k])});
    }
  return d;
}

std::vector<Vec2> BoxCorners(const Box& box) {
  const double c = std::cos(box.yaw_rad), s = std::sin(box.yaw_rad);
  const Vec2 h = 0.5 * box.size_xy;
  std::vector<Vec2> out;
  for (const Vec2& l : {Vec2(h.x(), h.y()), Vec2(-h.x(), h.y()), Vec2(-h.x(), -h.y()), Vec2(h.x(), -h.y())})
    out.push_back(box.center_xy + Vec2(c * l.x() - s * l.y(), s * l.x() + c * l.y()));
  return out;
}

WorldClearance::WorldClearance(const World& world, double robot_height_m, double bucket_m)
    : world_(&world), height_m_(robot_height_m), bucket_m_(bucket_m) {
  FUSION_CHECK(robot_height_m > 0.0 && bucket_m > 0.0, "WorldClearance: height and bucket size must be > 0");
  std::vector<Bounds> bounds;
  for (const Box& b : world.boxes) {
    if (!Touchable(b.z_min_m, b.z_max_m, height_m_)) continue;
    const double r = 0.5 * b.size_xy.norm();
    boxes_.push_back(b);
    bounds.push_back({b.center_xy - Vec2(r, r), b.center_xy + Vec2(r, r)});
  }
  for (const Cylinder& c : world.cylinders) {
    if (!Touchable(c.z_min_m, c.z_max_m, height_m_)) continue;
    cylinders_.push_back(c);
    bounds.push_back({c.center_xy - Vec2(c.radius_m, c.radius_m), c.center_xy + Vec2(c.radius_m, c.radius_m)});
  }
  for (const Prism& p : world.prisms) {
    if (!Touchable(p.z_min_m, p.z_max_m, height_m_) || p.polygon_xy.size() < 3) continue;
    Vec2 lo = p.polygon_xy.front(), hi = lo;
    for (const Vec2& v : p.polygon_xy) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    prisms_.push_back(p);
    bounds.push_back({lo, hi});
  }
  for (const Person& person : world.people)
    if (Touchable(0.0, person.height_m, height_m_)) people_.push_back(&person);

  if (bounds.empty()) return;
  Vec2 lo = bounds.front().lo, hi = bounds.front().hi;
  for (const Bounds& b : bounds) {
    lo = lo.cwiseMin(b.lo);
    hi = hi.cwiseMax(b.hi);
  }
  origin_ = lo;
  nx_ = std::max(1, static_cast<int>(std::ceil((hi.x() - lo.x()) / bucket_m_)) + 1);
  ny_ = std::max(1, static_cast<int>(std::ceil((hi.y() - lo.y()) / bucket_m_)) + 1);
  FUSION_CHECK(static_cast<double>(nx_) * ny_ < 5e7, "WorldClearance: world extent too large for the bucket size");
  buckets_.resize(static_cast<size_t>(nx_) * ny_);
  for (std::uint32_t id = 0; id < bounds.size(); ++id)
    ForBuckets(bounds[id].lo, bounds[id].hi, [&](size_t bucket) { buckets_[bucket].push_back(id); });
}

template <typename F>
void WorldClearance::ForBuckets(const Vec2& lo, const Vec2& hi, F f) const {
  if (buckets_.empty()) return;
  const int x0 = std::max(0, static_cast<int>(std::floor((lo.x() - origin_.x()) / bucket_m_)));
  const int y0 = std::max(0, static_cast<int>(std::floor((lo.y() - origin_.y()) / bucket_m_)));
  const int x1 = std::min(nx_ - 1, static_cast<int>(std::floor((hi.x() - origin_.x()) / bucket_m_)));
  const int y1 = std::min(ny_ - 1, static_cast<int>(std::floor((hi.y() - origin_.y()) / bucket_m_)));
  for (int y = y0; y <= y1; ++y)
    for (int x = x0; x <= x1; ++x)
      f(static_cast<size_t>(y) * nx_ + x);
}

WorldClearance::Query WorldClearance::Nearest(const Vec2& p, TimeNs t, double max_range_m) const {
  Query q;
  const auto consider = [&](double d, int object) {
    if (d < q.distance_m && d <= max_range_m) {
      q.distance_m = d;
      q.object = object;
    }
  };
  const size_t nb = boxes_.size(), nc = cylinders_.size();
  // A primitive is visited once per bucket it overlaps; the query is cheap enough not to dedupe.
  ForBuckets(p - Vec2(max_range_m, max_range_m), p + Vec2(max_range_m, max_range_m),
             [&](size_t bucket) {
               for (const std::uint32_t id : buckets_[bucket]) {
                 if (id < nb) {
                   consider(DistanceToBox(boxes_[id], p), boxes_[id].object);
                 } else if (id < nb + nc) {
                   const Cylinder& c = cylinders_[id - nb];
                   consider(DistanceToCylinder(c, p), c.object);
                 } else {
                   const Prism& pr = prisms_[id - nb - nc];
                   consider(DistanceToPrism(pr, p), pr.object);
                 }
               }
             });
  for (const Person* person : people_) consider(DistanceToCylinder(person->BodyAt(t), p), person->object);
  return q;
}

WorldClearance::Query WorldClearance::NearestToPolygon(const std::vector<Vec2>& poly, TimeNs t, double max_range_m) const {
  FUSION_CHECK(poly.size() >= 3, "WorldClearance::NearestToPolygon: the polygon needs >= 3 vertices");
  Query q;
  const auto consider = [&](double d, int object) {
    if (d < q.distance_m && d <= max_range_m) {
      q.distance_m = d;
      q.object = object;
    }
  };
  Vec2 lo = poly.front(), hi = lo;
  for (const Vec2& v : poly) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  const auto to_cylinder = [&](const Cylinder& c) { return std::max(0.0, PointToPolygon(poly, c.center_xy) - c.radius_m); };
  const size_t nb = boxes_.size(), nc = cylinders_.size();
  ForBuckets(lo - Vec2(max_range_m, max_range_m), hi + Vec2(max_range_m, max_range_m), [&](size_t bucket) {
    for (const std::uint32_t id : buckets_[bucket]) {
      if (id < nb) {
        consider(PolygonDistance(poly, BoxCorners(boxes_[id])), boxes_[id].object);
      } else if (id < nb + nc) {
        consider(to_cylinder(cylinders_[id - nb]), cylinders_[id - nb].object);
      } else {
        consider(PolygonDistance(poly, prisms_[id - nb - nc].polygon_xy), prisms_[id - nb - nc].object);
      }
    }
  });
  for (const Person* person : people_) consider(to_cylinder(person->BodyAt(t)), person->object);
  return q;
}

double LatestEscapeS(const WorldClearance& clearance, double robot_radius_m,
                     const std::vector<RobotState>& states, TimeNs t_contact, const EscapeLimits& lim,
                     double lookback_s) {
  FUSION_CHECK(robot_radius_m > 0.0 && lim.v_min_mps <= 0.0 && lim.v_max_mps > 0.0 &&
                   lim.omega_max_radps > 0.0 && lim.accel_v_mps2 > 0.0 && lim.accel_omega_radps2 > 0.0 &&
                   lookback_s >= 0.0,
               "LatestEscapeS: invalid limits");
  if (states.empty()) return -1.0;
  constexpr double kTryEvery_s = 0.1, kStep_s = 0.02, kAfter_s = 3.0;
  constexpr int kV = 9, kW = 11;
  const TimeNs t_end = t_contact + SecondsToNs(kAfter_s);
  const TimeNs step = SecondsToNs(kStep_s);
  // From state s, holding (v, w): clear until t_end?
  auto escapes = [&](const RobotState& s0, double v_cmd, double w_cmd) {
    Pose2 pose = s0.pose;
    plan::Velocity u{s0.v_mps, s0.omega_radps};
    for (TimeNs t = s0.t_ns; t < t_end; t += step) {
      u = internal::TrackCommand(u, {v_cmd, w_cmd}, lim.accel_v_mps2, lim.accel_omega_radps2, kStep_s);
      pose = plan::ArcPose(pose, u, kStep_s);
      if (clearance.Nearest(pose.translation(), t + step, robot_radius_m + 0.05).distance_m <= robot_radius_m)
        return false;
    }
    return true;
  };
  const TimeNs t_first = t_contact - SecondsToNs(lookback_s);
  size_t i = states.size();
  for (TimeNs t0 = t_contact - SecondsToNs(kTryEvery_s); t0 >= t_first; t0 -= SecondsToNs(kTryEvery_s)) {
    while (i > 0 && states[i - 1].t_ns > t0) --i;  // the last state at or before t0
    if (i == 0) break;
    const RobotState& s0 = states[i - 1];
    for (int a = 0; a < kV; ++a) {
      const double v = lim.v_min_mps + (lim.v_max_mps - lim.v_min_mps) * a / (kV - 1);
      for (int b = 0; b < kW; ++b) {
        const double w = lim.omega_max_radps * (2.0 * b / (kW - 1) - 1.0);
        if (escapes(s0, v, w)) return NsToSeconds(s0.t_ns);
      }
    }
  }
  return -1.0;
}

std::string RunOutcomeToJson(const RunOutcome& o, double clearance_range_m, bool with_details) {
  const double clearance = std::isfinite(o.min_clearance_m) ? o.min_clearance_m : clearance_range_m;
  std::ostringstream s;
  s << "{\n"
    << "  \"success\": " << (o.success ? "true" : "false") << ",\n"
    << "  \"collided\": " << (o.collided ? "true" : "false") << ",\n"
    << "  \"timed_out\": " << (o.timed_out ? "true" : "false") << ",\n"
    << "  \"time_s\": " << Num(o.time_s) << ",\n"
    << "  \"path_length_m\": " << Num(o.path_length_m) << ",\n"
    << "  \"min_clearance_m\": " << Num(clearance);
  if (with_details) {
    s << ",\n"
      << "  \"first_motion_s\": " << Num(o.first_motion_s) << ",\n"
      << "  \"collision_object\": " << Quote(o.collision_object) << ",\n"
      << "  \"collision_kind\": " << Quote(o.collision_kind) << ",\n"
      << "  \"collision_speed_mps\": " << Num(o.collision_speed_mps) << ",\n"
      << "  \"person_set_off_s\": " << Num(o.person_set_off_s) << ",\n"
      << "  \"escape_deadline_s\": " << Num(o.escape_deadline_s) << ",\n"
      << "  \"min_person_clearance_m\": "
      << (std::isfinite(o.min_person_clearance_m) ? Num(o.min_person_clearance_m) : std::string("null"))
      << ",\n"
      << "  \"final_goal_distance_m\": " << Num(o.final_goal_distance_m) << ",\n"
      << "  \"planner\": " << Quote(o.planner) << ",\n"
      << "  \"planner_state\": " << Quote(o.planner_state) << ",\n"
      << "  \"planner_failed\": " << (o.planner_failed ? "true" : "false") << ",\n"
      << "  \"recoveries\": " << o.recoveries << ",\n"
      << "  \"seed\": " << o.seed << ",\n"
      << "  \"wall_time_s\": " << Num(o.wall_time_s) << ",\n"
      << "  \"realtime_factor\": " << Num(o.realtime_factor);
  }
  s << "\n}\n";
  return s.str();
}

}  // namespace fusion::sim
