#include "fusion/track/detect.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <string>

#include <Eigen/Eigenvalues>

#include "fusion/core/error.hpp"

namespace fusion::track {
namespace {

// The pi/4 offset of detect.hpp's file comment: the points of a circle's visible half, uniform
// across its chord, have a mean depth of E[sqrt(r^2 - y^2)] = pi/4 r in front of its axis.
constexpr double kArcCentroidOffset = kPi / 4.0;

void RequirePositive(double v, const char* field) {
  if (!(v > 0.0) || !std::isfinite(v))
    throw InputError(std::string("tracking.detection.") + field + " must be positive and finite");
}

// Union-find over point or segment indices.
class DisjointSets {
 public:
  explicit DisjointSets(int n) : parent_(static_cast<size_t>(n)) { std::iota(parent_.begin(), parent_.end(), 0); }
  int Find(int i) {
    while (parent_[static_cast<size_t>(i)] != i) {
      parent_[static_cast<size_t>(i)] = parent_[static_cast<size_t>(parent_[static_cast<size_t>(i)])];
      i = parent_[static_cast<size_t>(i)];
    }
    return i;
  }
  void Join(int a, int b) {
    a = Find(a);
    b = Find(b);
    if (a != b) parent_[static_cast<size_t>(std::max(a, b))] = std::min(a, b);
  }

 private:
  std::vector<int> parent_;
};

// Single-linkage clusters of `points` at distance `gap`: a sorted grid of gap-sized cells, each
// point compared with the points of its own and the 8 neighbouring cells. Returns per point its
// cluster label (the smallest point index of the cluster).
std::vector<int> Cluster(const std::vector<Vec2>& points, double gap) {
  const int n = static_cast<int>(points.size());
  struct Keyed {
    std::int64_t key;
    int index;
  };
  const auto cell = [gap](double v) { return static_cast<std::int64_t>(std::floor(v / gap)); };
  // Cells far outside any real scene still fit: a key packs two 31-bit cell coordinates (shifted
  // as unsigned: a left shift of a negative coordinate is undefined in C++17; the same bits).
  const auto key = [](std::int64_t cx, std::int64_t cy) {
    return static_cast<std::int64_t>((static_cast<std::uint64_t>(cx) << 32) ^
                                     (static_cast<std::uint64_t>(cy) & 0xffffffffULL));
  };
  std::vector<Keyed> keyed(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i)
    keyed[static_cast<size_t>(i)] = {key(cell(points[static_cast<size_t>(i)].x()), cell(points[static_cast<size_t>(i)].y())), i};
  std::sort(keyed.begin(), keyed.end(), [](const Keyed& a, const Keyed& b) { return a.key < b.key || (a.key == b.key && a.index < b.index); });
  DisjointSets sets(n);
  const double gap2 = gap * gap;
  const auto join_close = [&](size_t a_begin, size_t a_end, size_t b_begin, size_t b_end, bool same) {
    for (size_t a = a_begin; a < a_end; ++a) {
      const Vec2& p = points[static_cast<size_t>(keyed[a].index)];
      for (size_t b = same ? a + 1 : b_begin; b < b_end; ++b)
        if ((points[static_cast<size_t>(keyed[b].index)] - p).squaredNorm() < gap2) sets.Join(keyed[a].index, keyed[b].index);
    }
  };
  // Cell by cell (a run of equal keys): pairs within the cell, then with the 4 neighbouring cells
  // that come after it, so that each pair of cells is visited once and each lookup serves a cell.
  for (size_t begin = 0; begin < keyed.size();) {
    size_t end = begin;
    while (end < keyed.size() && keyed[end].key == keyed[begin].key) ++end;
    join_close(begin, end, begin, end, true);
    const Vec2& p = points[static_cast<size_t>(keyed[begin].index)];
    const std::int64_t cx = cell(p.x()), cy = cell(p.y());
    for (const auto& [dx, dy] : {std::pair<int, int>{0, 1}, {1, -1}, {1, 0}, {1, 1}}) {
      const std::int64_t k = key(cx + dx, cy + dy);
      auto it = std::lower_bound(keyed.begin(), keyed.end(), k, [](const Keyed& a, std::int64_t v) { return a.key < v; });
      auto last = it;
      while (last != keyed.end() && last->key == k) ++last;
      if (it != last)
        join_close(begin, end, static_cast<size_t>(it - keyed.begin()), static_cast<size_t>(last - keyed.begin()), false);
    }
    begin = end;
  }
  std::vector<int> label(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) label[static_cast<size_t>(i)] = sets.Find(i);
  return label;
}

// The segments of one sensor's points.
void Segments(const std::vector<Vec2>& points, std::uint8_t source, const Vec2& viewpoint,
              const DetectionOptions& o, std::vector<Segment>* out) {
  if (points.empty()) return;
  const std::vector<int> label = Cluster(points, o.cluster_gap_m);
  // Group the point indices by label (labels are point indices, so a counting pass suffices).
  const int n = static_cast<int>(points.size());
  std::vector<int> start(static_cast<size_t>(n) + 1, 0);
  for (int i = 0; i < n; ++i) ++start[static_cast<size_t>(label[static_cast<size_t>(i)]) + 1];
  for (int i = 0; i < n; ++i) start[static_cast<size_t>(i) + 1] += start[static_cast<size_t>(i)];
  std::vector<int> order(static_cast<size_t>(n));
  {
    std::vector<int> fill(start.begin(), start.end() - 1);
    for (int i = 0; i < n; ++i) order[static_cast<size_t>(fill[static_cast<size_t>(label[static_cast<size_t>(i)])]++)] = i;
  }
  for (int l = 0; l < n; ++l) {
    const int b = start[static_cast<size_t>(l)], e = start[static_cast<size_t>(l) + 1];
    if (b == e) continue;
    Segment s;
    s.source = source;
    s.points = e - b;
    Vec2 mean = Vec2::Zero();
    for (int k = b; k < e; ++k) mean += points[static_cast<size_t>(order[static_cast<size_t>(k)])];
    mean /= s.points;
    Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
    for (int k = b; k < e; ++k) {
      const Vec2 d = points[static_cast<size_t>(order[static_cast<size_t>(k)])] - mean;
      cov += d * d.transpose();
    }
    cov /= s.points;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(cov);
    const Vec2 major = eig.eigenvectors().col(1);
    Vec2 los = mean - viewpoint;
    if (los.norm() < 1e-9) los = Vec2::UnitX();
    los.normalize();
    const Vec2 across(-los.y(), los.x());
    double lo = 1e300, hi = -1e300, alo = 1e300, ahi = -1e300, dlo = 1e300, dhi = -1e300;
    for (int k = b; k < e; ++k) {
      const Vec2& p = points[static_cast<size_t>(order[static_cast<size_t>(k)])];
      const double t = (p - mean).dot(major), a = (p - mean).dot(across), d = (p - mean).dot(los);
      lo = std::min(lo, t);
      hi = std::max(hi, t);
      alo = std::min(alo, a);
      ahi = std::max(ahi, a);
      dlo = std::min(dlo, d);
      dhi = std::max(dhi, d);
    }
    s.depth_m = dhi - dlo;
    s.centroid_m = mean;
    s.length_m = hi - lo;
    s.thickness_ratio = std::sqrt(std::max(0.0, eig.eigenvalues()(0))) / std::max(1e-12, std::sqrt(std::max(0.0, eig.eigenvalues()(1))));
    s.radius_m = 0.5 * (ahi - alo);
    s.centre_m = mean + kArcCentroidOffset * s.radius_m * los;
    s.rejected = s.points < o.min_segment_points || s.length_m > o.max_segment_length_m ||
                 (s.length_m >= o.wall_min_length_m && s.thickness_ratio < o.wall_max_thickness_ratio) ||
                 s.depth_m > o.max_depth_to_width * 2.0 * s.radius_m + o.depth_noise_m;
    out->push_back(s);
  }
}

}  // namespace

void DetectionOptions::Validate() const {
  RequirePositive(cluster_gap_m, "cluster_gap_m");
  if (min_segment_points < 1) throw InputError("tracking.detection.min_segment_points must be >= 1");
  RequirePositive(max_segment_length_m, "max_segment_length_m");
  RequirePositive(wall_min_length_m, "wall_min_length_m");
  if (!(wall_max_thickness_ratio >= 0.0 && wall_max_thickness_ratio < 1.0))
    throw InputError("tracking.detection.wall_max_thickness_ratio must be in [0, 1)");
  RequirePositive(max_depth_to_width, "max_depth_to_width");
  if (!(depth_noise_m >= 0.0) || !std::isfinite(depth_noise_m))
    throw InputError("tracking.detection.depth_noise_m must be >= 0 and finite");
  RequirePositive(max_group_distance_m, "max_group_distance_m");
  RequirePositive(min_radius_m, "min_radius_m");
  RequirePositive(max_person_radius_m, "max_person_radius_m");
  if (!(min_radius_m <= max_person_radius_m))
    throw InputError("tracking.detection.min_radius_m must be <= max_person_radius_m");
}

DetectionResult DetectPeople(const DetectionInput& input, const DetectionOptions& options) {
  options.Validate();
  DetectionResult result;
  std::vector<Vec2> kept;
  for (const auto& [list, source] : {std::pair{input.laser_points_m, kSourceLaser}, std::pair{input.camera_points_m, kSourceCamera}}) {
    if (!list) continue;
    const std::vector<Vec2>* points = list;
    if (input.is_static) {
      kept.clear();
      kept.reserve(list->size());
      for (const Vec2& p : *list) {
        if (input.is_static(p)) ++result.static_points;
        else kept.push_back(p);
      }
      points = &kept;
    }
    Segments(*points, static_cast<std::uint8_t>(source), input.viewpoint_m, options, &result.segments);
  }

  // Complete-linkage grouping of the surviving segments, closest pairs first.
  std::vector<int> alive;
  for (int i = 0; i < static_cast<int>(result.segments.size()); ++i)
    if (!result.segments[static_cast<size_t>(i)].rejected) alive.push_back(i);
  const int m = static_cast<int>(alive.size());
  struct Pair {
    double d;
    int a, b;
  };
  std::vector<Pair> pairs;
  const auto centre = [&](int k) -> const Vec2& { return result.segments[static_cast<size_t>(alive[static_cast<size_t>(k)])].centre_m; };
  for (int a = 0; a < m; ++a)
    for (int b = a + 1; b < m; ++b) {
      const double d = (centre(a) - centre(b)).norm();
      if (d <= options.max_group_distance_m) pairs.push_back({d, a, b});
    }
  std::sort(pairs.begin(), pairs.end(), [](const Pair& x, const Pair& y) { return x.d < y.d || (x.d == y.d && (x.a < y.a || (x.a == y.a && x.b < y.b))); });
  // Groups as member lists (group[i]: the group of segment i), so that a merge costs the sizes
  // of the two groups, not the number of segments.
  std::vector<int> group(static_cast<size_t>(m));
  std::iota(group.begin(), group.end(), 0);
  std::vector<std::vector<int>> members(static_cast<size_t>(m));
  for (int i = 0; i < m; ++i) members[static_cast<size_t>(i)] = {i};
  const auto segment = [&](int i) -> const Segment& { return result.segments[static_cast<size_t>(alive[static_cast<size_t>(i)])]; };
  // The detection of the segments of groups ga and gb (gb < 0: ga alone): the mean of each
  // source's mean centre, and how far its segments reach from it.
  const auto detection_of = [&](int ga, int gb) {
    Vec2 sum[2] = {Vec2::Zero(), Vec2::Zero()};
    int count[2] = {0, 0};
    Detection det;
    for (int g : {ga, gb}) {
      if (g < 0) continue;
      for (int i : members[static_cast<size_t>(g)]) {
        const Segment& s = segment(i);
        const int src = s.source == kSourceLaser ? 0 : 1;
        sum[src] += s.centre_m;
        ++count[src];
        det.points += s.points;
        ++det.segments;
        det.sources |= s.source;
      }
    }
    if (det.segments == 0) return det;
    int sources = 0;
    for (int src = 0; src < 2; ++src)
      if (count[src] > 0) {
        det.position_m += sum[src] / count[src];
        ++sources;
      }
    det.position_m /= sources;
    for (int g : {ga, gb}) {
      if (g < 0) continue;
      for (int i : members[static_cast<size_t>(g)])
        det.radius_m = std::max(det.radius_m, (segment(i).centre_m - det.position_m).norm() + segment(i).radius_m);
    }
    return det;
  };
  for (const Pair& p : pairs) {
    const int ga = group[static_cast<size_t>(p.a)], gb = group[static_cast<size_t>(p.b)];
    if (ga == gb) continue;
    bool ok = true;
    for (int i : members[static_cast<size_t>(ga)])
      for (int j : members[static_cast<size_t>(gb)])
        if ((centre(i) - centre(j)).norm() > options.max_group_distance_m) ok = false;
    // Two people side by side are not one: the merged group must still be one person's size.
    if (!ok || detection_of(ga, gb).radius_m > options.max_person_radius_m) continue;
    for (int j : members[static_cast<size_t>(gb)]) {
      group[static_cast<size_t>(j)] = ga;
      members[static_cast<size_t>(ga)].push_back(j);
    }
    members[static_cast<size_t>(gb)].clear();
  }

  for (int g = 0; g < m; ++g) {
    if (members[static_cast<size_t>(g)].empty()) continue;
    Detection det = detection_of(g, -1);
    if (det.radius_m > options.max_person_radius_m) continue;
    det.radius_m = std::max(options.min_radius_m, det.radius_m);
    result.detections.push_back(det);
  }
  return result;
}

}  // namespace fusion::track
