#include "fusion/costmap/layered_costmap.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#if defined(__x86_64__)
#include <immintrin.h>
#endif

#include <tbb/task_group.h>

#include "costmap/raytrace.hpp"
#include "fusion/core/error.hpp"

namespace fusion::costmap {
namespace {

std::int16_t Centi(double log_odds) { return static_cast<std::int16_t>(std::lround(log_odds * 100.0)); }

std::string Num(double v) { return std::to_string(v); }

// Integer log-odds parameters of one layer.
struct CentiUpdate {
  std::int16_t hit, miss, lo, hi;
  explicit CentiUpdate(const OccupancyUpdateOptions& o)
      : hit(Centi(o.hit_log_odds)), miss(Centi(o.miss_log_odds)), lo(Centi(o.min_log_odds)), hi(Centi(o.max_log_odds)) {}
};

template <typename T>
void ShiftGrid(Grid<T>& grid, const GridGeometry& new_geometry, int shift_col, int shift_row, T fill) {
  Grid<T> moved(new_geometry, fill);
  const GridGeometry& old = grid.geometry;
  // new (c, r) corresponds to old (c + shift_col, r + shift_row).
  const int c0 = std::max(0, -shift_col), c1 = std::min(new_geometry.width, old.width - shift_col);
  const int r0 = std::max(0, -shift_row), r1 = std::min(new_geometry.height, old.height - shift_row);
  if (c0 < c1) {
    for (int r = r0; r < r1; ++r) {
      std::copy_n(&grid.at(c0 + shift_col, r + shift_row), c1 - c0, &moved.at(c0, r));
    }
  }
  grid = std::move(moved);
}

}  // namespace

void OccupancyUpdateOptions::Validate() const {
  if (!(hit_log_odds > 0.0)) throw InputError("costmap: hit_log_odds must be > 0, got " + Num(hit_log_odds));
  if (!(miss_log_odds > 0.0)) throw InputError("costmap: miss_log_odds must be > 0, got " + Num(miss_log_odds));
  if (!(min_log_odds < 0.0)) throw InputError("costmap: min_log_odds must be < 0, got " + Num(min_log_odds));
  if (!(max_log_odds > 0.0)) throw InputError("costmap: max_log_odds must be > 0, got " + Num(max_log_odds));
  if (max_log_odds > 20.0 || min_log_odds < -20.0)
    throw InputError("costmap: log-odds clamps must lie in [-20, 20] (probabilities 1e-9 .. 1 - 1e-9)");
  if (Centi(hit_log_odds) < 1 || Centi(miss_log_odds) < 1)
    throw InputError("costmap: hit_log_odds and miss_log_odds must be >= 0.01 (log-odds are kept in hundredths)");
}

void LidarLayerOptions::Validate() const {
  update.Validate();
  if (!(no_return_clear_range_m >= 0.0))
    throw InputError("costmap: lidar no_return_clear_range_m must be >= 0, got " + Num(no_return_clear_range_m));
  if (!(max_mark_range_m > 0.0))
    throw InputError("costmap: lidar max_mark_range_m must be > 0, got " + Num(max_mark_range_m));
}

void CameraLayerOptions::Validate() const {
  update.Validate();
  if (!(min_obstacle_height_m < max_obstacle_height_m))
    throw InputError("costmap: camera min_obstacle_height_m must be < max_obstacle_height_m");
  if (!(max_clear_range_m >= 0.0)) throw InputError("costmap: camera max_clear_range_m must be >= 0");
  if (!(max_mark_range_m > 0.0)) throw InputError("costmap: camera max_mark_range_m must be > 0");
  if (!(max_clear_range_m >= max_mark_range_m))
    throw InputError("costmap: camera max_clear_range_m (" + Num(max_clear_range_m) +
                     ") must be >= max_mark_range_m (" + Num(max_mark_range_m) +
                     "): a cell marked beyond the clearing range could never be cleared");
  if (!(clear_bin_rad > 1e-5 && clear_bin_rad <= 0.1))
    throw InputError("costmap: camera clear_bin_rad must lie in (1e-5, 0.1] rad, got " + Num(clear_bin_rad));
  if (min_mark_points < 1 || min_mark_points > 255)
    throw InputError("costmap: camera min_mark_points must lie in 1..255, got " +
                     std::to_string(min_mark_points));
}

void LayeredCostmapOptions::Validate() const {
  if (!(resolution_m > 0.0)) throw InputError("costmap: resolution must be > 0 m, got " + Num(resolution_m));
  if (!(window_m >= 2.0 * resolution_m))
    throw InputError("costmap: window must be at least two cells, got " + Num(window_m) + " m");
  if (window_m / resolution_m > 20000.0)
    throw InputError("costmap: window / resolution must be <= 20000 cells a side");
  if (static_occupied_percent < 1 || static_occupied_percent > 100)
    throw InputError("costmap: static_occupied_percent must lie in 1..100");
  const double box_cells = 2.0 * camera.max_mark_range_m / resolution_m + 3.0;
  if (box_cells * box_cells >= 16777216.0)
    throw InputError("costmap: camera max_mark_range_m / resolution must be < 2000 cells (the marking box is indexed in float)");
  if (static_cast<int>(point_loop_isa) > static_cast<int>(PointLoopIsa::kPortable))
    throw InputError("costmap: point_loop_isa must be kWidest, kAvx2 or kPortable");
  if (camera_threads < 1 || camera_threads > 64)
    throw InputError("costmap: camera_threads must lie in 1..64, got " + std::to_string(camera_threads));
  lidar.Validate();
  camera.Validate();
}

LayeredCostmap::LayeredCostmap(const LayeredCostmapOptions& options, std::optional<io::OccupancyGrid> static_map,
                               const Pose2& initial_pose_map_base)
    : options_(options), static_map_(std::move(static_map)) {
  options_.Validate();
  const double res = options_.resolution_m;
  if (static_map_) {
    const io::OccupancyGrid& m = *static_map_;
    if (m.width <= 0 || m.height <= 0 || m.data.size() != static_cast<std::size_t>(m.width) * m.height ||
        !(m.resolution_m > 0.0))
      throw InputError("costmap: the static map is empty or inconsistent (" + std::to_string(m.width) + " x " +
                       std::to_string(m.height) + " cells)");
  }
  if (static_map_ && !options_.rolling) {
    // Axis-aligned bounding box of the map's extent in the pose frame.
    const io::OccupancyGrid& m = *static_map_;
    Vec2 lo(std::numeric_limits<double>::max(), std::numeric_limits<double>::max()), hi = -lo;
    for (int i = 0; i < 4; ++i) {
      const Vec2 corner((i & 1) * m.width * m.resolution_m, (i >> 1) * m.height * m.resolution_m);
      const Vec2 p = m.origin.transform(corner);
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    geometry_.resolution_m = res;
    geometry_.origin_m = lo;
    // Counted in double before the cast: a map of huge cells would overflow int.
    const double width = std::max(1.0, std::ceil((hi.x() - lo.x()) / res - 1e-6));
    const double height = std::max(1.0, std::ceil((hi.y() - lo.y()) / res - 1e-6));
    if (!(width * height <= 4e8))
      throw InputError("costmap: the static map at this resolution exceeds 4e8 cells; use a coarser --resolution");
    geometry_.width = static_cast<int>(width);
    geometry_.height = static_cast<int>(height);
  } else {
    geometry_ = WindowAt(initial_pose_map_base.translation(),
                         static_cast<int>(std::lround(options_.window_m / res)), res);
  }
  static_cost_ = Grid<std::uint8_t>(geometry_, 0);
  static_known_ = Grid<std::uint8_t>(geometry_, 0);
  for (SensorLayer* layer : {&lidar_, &camera_}) {
    layer->log_odds_centi = Grid<std::int16_t>(geometry_, 0);
    layer->cost = Grid<std::uint8_t>(geometry_, kCostPrior);
    layer->observed = Grid<std::uint8_t>(geometry_, 0);
  }
  fused_ = Grid<CellState>(geometry_, CellState::kUnknown);
  stamp_.assign(geometry_.size(), 0);

  // cost = floor(255 p) over every reachable integer log-odds.
  const CentiUpdate l(options_.lidar.update), c(options_.camera.update);
  const int lo = std::min(l.lo, c.lo), hi = std::max(l.hi, c.hi);
  lut_offset_ = -lo;
  cost_lut_.resize(static_cast<std::size_t>(hi - lo + 1));
  for (int v = lo; v <= hi; ++v) {
    const double p = 1.0 / (1.0 + std::exp(-v / 100.0));
    cost_lut_[static_cast<std::size_t>(v - lo)] = static_cast<std::uint8_t>(std::min(255.0, std::floor(255.0 * p)));
  }
  PaintStatic(CellBounds::All(geometry_));
  Fuse(CellBounds::All(geometry_));
}

void LayeredCostmap::PaintStatic(const CellBounds& b) {
  if (b.empty()) return;
  for (int r = b.min_row; r <= b.max_row; ++r) {
    for (int col = b.min_col; col <= b.max_col; ++col) {
      static_cost_.at(col, r) = 0;
      static_known_.at(col, r) = 0;
    }
  }
  if (!static_map_) return;
  const io::OccupancyGrid& m = *static_map_;
  const int occ = options_.static_occupied_percent;
  const double res = geometry_.resolution_m;
  const bool aligned = std::abs(m.origin.theta) < 1e-9;
  const Pose2 map_T_origin_inv = m.origin.inverse();
  for (int r = b.min_row; r <= b.max_row; ++r) {
    for (int col = b.min_col; col <= b.max_col; ++col) {
      bool any_occupied = false, any_unknown = false, any_known = false;
      const auto visit = [&](int mc, int mr) {
        if (!m.Contains(mc, mr)) {
          any_unknown = true;
          return;
        }
        const int v = m.at(mc, mr);
        if (v < 0) {
          any_unknown = true;
        } else {
          any_known = true;
          if (v >= occ) any_occupied = true;
        }
      };
      if (aligned) {
        // Every map cell the costmap cell overlaps: an occupied one makes it occupied. The span is
        // clamped to the map before it is walked (the cells beyond it are unknown), so that a map
        // much finer than the costmap costs its own cells, not the squared ratio per costmap cell.
        const double x0 = geometry_.origin_m.x() + col * res - m.origin.x;
        const double y0 = geometry_.origin_m.y() + r * res - m.origin.y;
        const double fc0 = std::floor(x0 / m.resolution_m + 1e-6);
        const double fc1 = std::max(fc0, std::floor((x0 + res) / m.resolution_m - 1e-6));
        const double fr0 = std::floor(y0 / m.resolution_m + 1e-6);
        const double fr1 = std::max(fr0, std::floor((y0 + res) / m.resolution_m - 1e-6));
        if (fc0 < 0.0 || fr0 < 0.0 || fc1 >= m.width || fr1 >= m.height) any_unknown = true;
        const int mc0 = static_cast<int>(std::max(fc0, 0.0));
        const int mc1 = static_cast<int>(std::min(fc1, m.width - 1.0));
        const int mr0 = static_cast<int>(std::max(fr0, 0.0));
        const int mr1 = static_cast<int>(std::min(fr1, m.height - 1.0));
        for (int mr = mr0; mr <= mr1; ++mr)
          for (int mc = mc0; mc <= mc1; ++mc) visit(mc, mr);
      } else {
        // A rotated map: sample the map cell under the costmap cell's centre.
        const Vec2 p = map_T_origin_inv.transform(geometry_.CellCenter(col, r));
        visit(static_cast<int>(std::floor(p.x() / m.resolution_m)), static_cast<int>(std::floor(p.y() / m.resolution_m)));
      }
      if (any_occupied) {
        static_cost_.at(col, r) = kCostOccupied;
        static_known_.at(col, r) = 1;
      } else if (any_known && !any_unknown) {
        static_known_.at(col, r) = 1;
      }
    }
  }
}

void LayeredCostmap::Fuse(const CellBounds& b) {
  if (b.empty()) return;
  const std::uint8_t* sc = static_cost_.cells.data();
  const std::uint8_t* sk = static_known_.cells.data();
  const std::uint8_t* lc = lidar_.cost.cells.data();
  const std::uint8_t* lo = lidar_.observed.cells.data();
  const std::uint8_t* cc = camera_.cost.cells.data();
  const std::uint8_t* co = camera_.observed.cells.data();
  CellState* out = fused_.cells.data();
  for (int r = b.min_row; r <= b.max_row; ++r) {
    const std::size_t i0 = geometry_.Index(b.min_col, r), i1 = geometry_.Index(b.max_col, r);
    // Branch-free on bytes (vectorised): cost >= 128 is bit 7, the known/observed flags are 0 or 1.
    // Unobserved sensor cells hold cost 127 (L = 0), so "cost >= 128" already implies observed.
    static_assert(kCostObstacleThreshold == 128 && static_cast<int>(CellState::kOccupied) == 1 &&
                      static_cast<int>(CellState::kUnknown) == 2 && static_cast<int>(CellState::kFree) == 0,
                  "the byte arithmetic below");
    std::uint8_t* out8 = reinterpret_cast<std::uint8_t*>(out);
    for (std::size_t i = i0; i <= i1; ++i) {
      const std::uint8_t occupied = static_cast<std::uint8_t>((sc[i] | lc[i] | cc[i]) >> 7);
      const std::uint8_t unknown = static_cast<std::uint8_t>((sk[i] | lo[i] | co[i] | occupied) ^ 1u);
      out8[i] = static_cast<std::uint8_t>(occupied | (unknown << 1));
    }
  }
}

GridGeometry LayeredCostmap::WindowAt(const Vec2& position, int n, double resolution_m) {
  GridGeometry g;
  g.width = g.height = n;
  g.resolution_m = resolution_m;
  g.origin_m = {(std::floor(position.x() / resolution_m) - n / 2) * resolution_m,
                (std::floor(position.y() / resolution_m) - n / 2) * resolution_m};
  return g;
}

void LayeredCostmap::MoveWindow(const Pose2& pose, CostmapUpdateSummary* summary) {
  if (static_map_ && !options_.rolling) return;
  const double res = geometry_.resolution_m;
  const int n = geometry_.width;
  const Vec2 new_origin = WindowAt(pose.translation(), n, res).origin_m;
  const int shift_col = static_cast<int>(std::lround((new_origin.x() - geometry_.origin_m.x()) / res));
  const int shift_row = static_cast<int>(std::lround((new_origin.y() - geometry_.origin_m.y()) / res));
  if (shift_col == 0 && shift_row == 0) return;
  GridGeometry g = geometry_;
  // Keep the origin an exact multiple of the resolution steps already taken (no drift).
  g.origin_m = geometry_.origin_m + Vec2(shift_col * res, shift_row * res);
  ShiftGrid(static_cost_, g, shift_col, shift_row, std::uint8_t{0});
  ShiftGrid(static_known_, g, shift_col, shift_row, std::uint8_t{0});
  for (SensorLayer* layer : {&lidar_, &camera_}) {
    ShiftGrid(layer->log_odds_centi, g, shift_col, shift_row, std::int16_t{0});
    ShiftGrid(layer->cost, g, shift_col, shift_row, kCostPrior);
    ShiftGrid(layer->observed, g, shift_col, shift_row, std::uint8_t{0});
  }
  ShiftGrid(fused_, g, shift_col, shift_row, CellState::kUnknown);
  geometry_ = g;
  summary->window_moved = true;
  // The newly exposed strips: paint the static map there and fuse them.
  CellBounds cols, rows;
  if (std::abs(shift_col) >= n || std::abs(shift_row) >= g.height) {
    cols = CellBounds::All(g);
  } else {
    if (shift_col > 0) cols = {n - shift_col, 0, n - 1, g.height - 1};
    if (shift_col < 0) cols = {0, 0, -shift_col - 1, g.height - 1};
    if (shift_row > 0) rows = {0, g.height - shift_row, n - 1, g.height - 1};
    if (shift_row < 0) rows = {0, 0, n - 1, -shift_row - 1};
  }
  for (const CellBounds& b : {cols, rows}) {
    PaintStatic(b);
    Fuse(b);
    summary->fused_bounds.Expand(b);
  }
}

CellState LayeredCostmap::FusedAt(const Vec2& p_map) const {
  const Eigen::Vector2i c = geometry_.CellOf(p_map);
  return geometry_.Contains(c.x(), c.y()) ? fused_.at(c.x(), c.y()) : CellState::kUnknown;
}

std::size_t LayeredCostmap::ClearSensorEvidence(const std::vector<Disc>& discs) {
  std::size_t cleared = 0;
  CellBounds touched;
  for (const Disc& d : discs) {
    if (!(d.radius_m > 0.0) || !d.center_m.allFinite()) continue;
    const Eigen::Vector2i lo = geometry_.CellOf(d.center_m - Vec2::Constant(d.radius_m));
    const Eigen::Vector2i hi = geometry_.CellOf(d.center_m + Vec2::Constant(d.radius_m));
    const int c0 = std::max(0, lo.x()), c1 = std::min(geometry_.width - 1, hi.x());
    const int r0 = std::max(0, lo.y()), r1 = std::min(geometry_.height - 1, hi.y());
    const double r2 = d.radius_m * d.radius_m;
    for (int r = r0; r <= r1; ++r)
      for (int c = c0; c <= c1; ++c) {
        if ((geometry_.CellCenter(c, r) - d.center_m).squaredNorm() > r2) continue;
        const std::size_t i = geometry_.Index(c, r);
        for (SensorLayer* layer : {&lidar_, &camera_}) {
          if (layer->log_odds_centi.cells[i] <= 0) continue;
          layer->log_odds_centi.cells[i] = 0;
          layer->cost.cells[i] = kCostPrior;
          ++cleared;
        }
        touched.Expand(c, r);
      }
  }
  Fuse(touched);
  return cleared;
}

namespace {

// The per-observation state of one layer update: two fresh stamp ids (hit, miss) so each cell is
// updated once per observation and a hit wins over misses of the same observation.
class LayerWriter {
 public:
  LayerWriter(SensorLayer& layer, const OccupancyUpdateOptions& opts, std::vector<std::uint8_t>& stamp,
              std::uint8_t& stamp_id, const std::vector<std::uint8_t>& lut, int lut_offset)
      : L_(layer.log_odds_centi.cells.data()),
        cost_(layer.cost.cells.data()),
        observed_(layer.observed.cells.data()),
        u_(opts),
        stamp_(stamp.data()),
        lut_(lut.data()),
        lut_offset_(lut_offset),
        width_(layer.cost.geometry.width) {
    // Byte stamps (a quarter of the memory the rays walk through): every ~125 observations they
    // start over from zero, so a stamp is always older than the current ids.
    if (stamp_id > std::numeric_limits<std::uint8_t>::max() - 4) {
      std::fill(stamp.begin(), stamp.end(), std::uint8_t{0});
      stamp_id = 0;
    }
    hit_id_ = ++stamp_id;
    miss_id_ = ++stamp_id;
  }

  /// Returns true when the cell was newly marked.
  bool Hit(int col, int row) {
    const std::size_t i = static_cast<std::size_t>(row) * width_ + col;
    if (stamp_[i] == hit_id_) return false;
    // A cell missed earlier in this observation (a ray crossed it first) is marked all the same:
    // undo nothing, the hit simply wins.
    stamp_[i] = hit_id_;
    const int v = std::min<int>(L_[i] + u_.hit, u_.hi);
    Set(i, v);
    return true;
  }
  void Miss(int col, int row) {
    const std::size_t i = static_cast<std::size_t>(row) * width_ + col;
    if (stamp_[i] == hit_id_ || stamp_[i] == miss_id_) return;
    stamp_[i] = miss_id_;
    const int v = std::max<int>(L_[i] - u_.miss, u_.lo);
    Set(i, v);
  }

 private:
  void Set(std::size_t i, int v) {
    L_[i] = static_cast<std::int16_t>(v);
    cost_[i] = lut_[v + lut_offset_];
    observed_[i] = 1;
  }
  std::int16_t* L_;
  std::uint8_t* cost_;
  std::uint8_t* observed_;
  CentiUpdate u_;
  std::uint8_t* stamp_;
  const std::uint8_t* lut_;
  int lut_offset_;
  std::size_t width_;
  std::uint8_t hit_id_ = 0, miss_id_ = 0;
};

// What one beam contributes: a hit at its end (a return closer than range_max and max_mark_range),
// and the distance it clears. A max-range, inf or nan beam clears without marking; a value below
// range_min is a sensor error and is no evidence of anything.
struct BeamUse {
  bool mark = false;
  double clear_m = 0.0;
};
BeamUse ClassifyBeam(const io::ScanRecord& scan, std::size_t i, const LidarLayerOptions& o) {
  const double r = scan.ranges_m[i];
  if (std::isnan(r) || std::isinf(r)) return {false, std::isinf(r) && r < 0 ? 0.0 : o.no_return_clear_range_m};
  if (r < scan.range_min_m) return {};
  if (r >= scan.range_max_m) return {false, std::min(r, o.no_return_clear_range_m)};
  if (r > o.max_mark_range_m) return {false, o.max_mark_range_m};
  return {true, r};
}

// Where ray i of a fan of rays `spacing_rad` apart needs to start, given every ray's clearing
// range `clear_m` (0: no ray). Up to the range at which a sub-fan of every 2^(k+1)-th ray is
// still at most kFanCoverage cells apart, that sub-fan alone crosses every cell, so ray i (whose
// index has k trailing zero bits) starts there, or where the shorter of its two sub-fan
// neighbours i -+ 2^k ends. By induction every cell the full fan would cross up to the
// neighbours' ranges is still crossed; near the sensor, where dozens of rays cross each cell,
// most of the traversal is saved. (Cells seen only through a gap narrower than the sub-fan
// spacing may clear a scan later: never more clearing than the full fan, only less.)
constexpr double kFanCoverage = 0.7;  // lateral ray spacing, in cells, that still covers each cell
double FanStartRange(std::size_t i, double spacing_rad, double resolution_m, const std::vector<double>& clear_m) {
  if (i == 0 || !(spacing_rad > 0.0)) return 0.0;
  int k = 0;
  while (((i >> k) & 1u) == 0 && k < 30) ++k;
  const std::size_t step = std::size_t{1} << k;
  if (i < step || i + step >= clear_m.size()) return 0.0;
  const double fan_m = kFanCoverage * resolution_m / (std::ldexp(1.0, k + 1) * spacing_rad);
  return std::min({fan_m, clear_m[i - step], clear_m[i + step]});
}

// The box of the cells a sensor's rays cross: that of their ends' cells (clamped to the grid),
// which is the box of the cells of the ends' coordinate-wise minimum and maximum, since the cell
// index floor((x - origin) / resolution) and the clamp are monotonic: two CellOf per sensor, not
// two per ray.
class RayEndBox {
 public:
  void Add(const Vec2& p) {
    lo_ = lo_.cwiseMin(p);
    hi_ = hi_.cwiseMax(p);
  }
  /// With the rays' common start, when there was a ray.
  void ExpandInto(const GridGeometry& g, const Vec2& start, CellBounds* bounds) const {
    if (!(lo_.x() <= hi_.x())) return;  // no ray
    for (const Vec2& p : {Vec2(lo_.cwiseMin(start)), Vec2(hi_.cwiseMax(start))}) {
      const Eigen::Vector2i c = g.CellOf(p);
      bounds->Expand(std::clamp(c.x(), 0, g.width - 1), std::clamp(c.y(), 0, g.height - 1));
    }
  }

 private:
  Vec2 lo_ = Vec2::Constant(std::numeric_limits<double>::infinity());
  Vec2 hi_ = Vec2::Constant(-std::numeric_limits<double>::infinity());
};

}  // namespace

// ---- Camera evidence ---------------------------------------------------------------------------
// Clearing bins are uniform in tan(bearing) over the field of view plus a margin for the tilted
// frustum's footprint; only bins that receive points clear, so the margin clears nothing unseen.
LayeredCostmap::CameraFrame LayeredCostmap::CameraFrameOf(const CameraObservation& obs, const CameraLayerOptions& o,
                                                          const GridGeometry& g) {
  LayeredCostmap::CameraFrame f;
  f.origin = obs.T_map_cam.translation().head<2>();
  f.fwd = obs.T_map_cam.linear().col(2).head<2>();
  // A camera looking (nearly) straight up or down has no bearing to bin by: it neither clears
  // nor, therefore, marks.
  if (f.fwd.norm() > 1e-3 && obs.hfov_rad > 0.0) {
    f.fwd.normalize();
    f.left = Vec2(-f.fwd.y(), f.fwd.x());
    const double half = std::min(0.5 * obs.hfov_rad * 1.25, DegToRad(80.0));
    f.t_max = std::tan(half);
    // Bins at most dt apart in bearing (tan spacing is coarsest at the centre), and their rays at
    // most kFanCoverage cells apart out to the clearing range, so that every cell is crossed.
    f.dt = std::min(o.clear_bin_rad, kFanCoverage * g.resolution_m / o.max_clear_range_m);
    f.bins = static_cast<int>(std::ceil(2.0 * f.t_max / f.dt));
  }
  // The cells within the marking range (and a cell of margin), clipped to the grid.
  const double reach = o.max_mark_range_m;
  const Eigen::Vector2i lo = g.CellOf(f.origin - Vec2::Constant(reach)), hi = g.CellOf(f.origin + Vec2::Constant(reach));
  const int c0 = std::max(0, lo.x() - 1), c1 = std::min(g.width - 1, hi.x() + 1);
  const int r0 = std::max(0, lo.y() - 1), r1 = std::min(g.height - 1, hi.y() + 1);
  if (f.bins > 0 && c0 <= c1 && r0 <= r1) {
    f.box_col0 = c0;
    f.box_row0 = r0;
    f.box_w = c1 - c0 + 1;
    f.box_h = r1 - r0 + 1;
  }
  return f;
}

namespace {

constexpr int kChunk = 256;   // points per block of the two-pass loop below
constexpr int kCopies = 4;    // interleaved per-bin accumulators (a power of two)

// Constants of the per-point loop, in float.
struct PointParams {
  float ox, oy, fx, fy, tmf, inv_dt, nbins, zmin, zmax, mark_sq, gx, gy, inv_res, c0, r0, bw, bh;
  int box_w, dump_cell;
};

// Pass A's output for one block of points: per point the index (in int32 units) of its
// accumulator pair (copy i % kCopies, bin), its marked cell (the dump cell when it marks nothing)
// and its two keys as int32 bit patterns of non-negative floats, (nearest in-band squared distance
// or +inf, minus the squared distance): both halves of a pair are kept as minima, so that one
// two-lane min updates both (SSE4.1 pminsd on the AVX2 path).
struct PointBlock {
  alignas(64) int acc_index[kChunk];
  alignas(64) int cell[kChunk];
  alignas(64) std::int32_t key[2 * kChunk];
};

// Pass A over m <= kChunk points, branch-free (selects and min/max only; -fno-trapping-math lets
// GCC vectorise it with SSE2). NaN or absurd coordinates fail d_sq < 1e12 or z == z: the dump
// bin, no mark. A point marks when it is in the band, within the marking range, in the box and
// in a bin (so a camera marks only where it can also clear).
template <bool kMarks>
void ComputeBlock(const float* q, int m, const PointParams& P, int acc_stride, int* __restrict acc_index,
                  int* __restrict cell, std::int32_t* __restrict key) {
  alignas(64) float px[kChunk], py[kChunk], pz[kChunk];
  alignas(64) int bin[kChunk];
  alignas(64) float near_key[kChunk], far_key[kChunk];
  constexpr float kInf = std::numeric_limits<float>::infinity();
  const float dump_cell = static_cast<float>(P.dump_cell), bw1 = P.bw - 1.0f, bh1 = P.bh - 1.0f;
  for (int i = 0; i < m; ++i) {  // to structure-of-arrays, so that the next loop runs 4 points at once
    px[i] = q[3 * i];
    py[i] = q[3 * i + 1];
    pz[i] = q[3 * i + 2];
  }
  for (int i = 0; i < m; ++i) {
    const float x = px[i], y = py[i], z = pz[i];
    const float dx = x - P.ox, dy = y - P.oy;
    const float d_sq = dx * dx + dy * dy;
    const float f = dx * P.fx + dy * P.fy;
    const float l = dy * P.fx - dx * P.fy;
    const float bf = (l / std::max(f, 1e-3f) + P.tmf) * P.inv_dt;
    const bool ok = (f > 1e-3f) & (bf >= 0.0f) & (bf < P.nbins) & (d_sq < 1e12f) & (z == z);
    bin[i] = static_cast<int>(ok ? bf : P.nbins);
    far_key[i] = d_sq;
    if constexpr (kMarks) {
      near_key[i] = ((z >= P.zmin) & (z <= P.zmax)) ? d_sq : kInf;
      // Cell coordinates relative to the marking box; (x - gx) / res - c0 is exact in float
      // where it is >= 0, so the cell is the one (x - gx) / res falls in.
      const float lu = (x - P.gx) * P.inv_res - P.c0, lv = (y - P.gy) * P.inv_res - P.r0;
      const float margin = std::min(std::min(std::min(lu, lv), std::min(P.bw - lu, P.bh - lv)),
                                    std::min(P.mark_sq - d_sq, std::min(z - P.zmin, P.zmax - z)));
      const float luc = std::max(0.0f, std::min(lu, bw1)), lvc = std::max(0.0f, std::min(lv, bh1));
      // Exact: the box has fewer than 2^24 cells (LayeredCostmapOptions::Validate).
      const float cf = static_cast<float>(static_cast<int>(lvc)) * P.bw + static_cast<float>(static_cast<int>(luc));
      cell[i] = static_cast<int>(((margin >= 0.0f) & ok) ? cf : dump_cell);
    }
  }
  // Squared distances are >= 0 (or +inf), so their bit patterns order as int32 (NaN ones go to
  // the dump bin, which is never read); the negation is computed without overflow.
  for (int i = 0; i < m; ++i) {
    std::int32_t far_bits, near_bits = std::numeric_limits<std::int32_t>::max();
    std::memcpy(&far_bits, &far_key[i], sizeof(far_bits));
    if constexpr (kMarks) std::memcpy(&near_bits, &near_key[i], sizeof(near_bits));
    key[2 * i] = near_bits;
    key[2 * i + 1] = static_cast<std::int32_t>(0u - static_cast<std::uint32_t>(far_bits));
    acc_index[i] = 2 * ((i & (kCopies - 1)) * acc_stride + bin[i]);
  }
}

// Per block of points: pass A computes each point's accumulator pair, keys and marked cell; pass
// B scatters them into kCopies interleaved per-bin accumulators (consecutive points of the same
// bin do not wait on each other's stores) and into the byte grid of marked cells. Points outside
// every bin go to a dump bin and never mark. acc holds kCopies * acc_stride pairs.
template <bool kMarks>
void ScatterPointsDefault(const Points3f& points, const PointParams& P, int acc_stride, std::int32_t* __restrict acc,
                          std::uint8_t* __restrict hits) {
  alignas(64) PointBlock blk;
  const float* xyz = points.empty() ? nullptr : points.data()->data();
  const std::size_t n = points.size();
  for (std::size_t base = 0; base < n; base += kChunk) {
    const int m = static_cast<int>(std::min<std::size_t>(kChunk, n - base));
    ComputeBlock<kMarks>(xyz + 3 * base, m, P, acc_stride, blk.acc_index, blk.cell, blk.key);
    for (int i = 0; i < m; ++i) {
      std::int32_t* a = acc + blk.acc_index[i];
      if constexpr (kMarks) {
        a[0] = std::min(a[0], blk.key[2 * i]);
        hits[blk.cell[i]] += hits[blk.cell[i]] != 255;  // points per cell, saturating
      }
      a[1] = std::min(a[1], blk.key[2 * i + 1]);
    }
  }
}

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define FUSION_COSTMAP_AVX2 1  // the AVX2 and AVX-512 loops
// std::min(a, b) and std::max(a, b) lane by lane, NaN cases included.
__attribute__((target("avx2"))) inline __m256 Min8(__m256 a, __m256 b) { return _mm256_min_ps(b, a); }
__attribute__((target("avx2"))) inline __m256 Max8(__m256 a, __m256 b) { return _mm256_max_ps(b, a); }

// Pass A of 8 points with AVX2: the same float operations in the same order as ComputeBlock (no
// FMA), std::min(a, b) as _mm256_min_ps(b, a) and std::max(a, b) as _mm256_max_ps(b, a) (the
// same result for NaN too), so the outputs are bit-identical. q: 8 points, xyz interleaved. The
// points come out in the lane order of the transpose, i.e. permuted within the 8; every output of
// a point stays with it.
__attribute__((target("avx2"))) inline void ComputeEightAvx2(const float* q, const PointParams& P, __m256i copy_base,
                                                             bool marks, int* acc_index, int* cell,
                                                             std::int32_t* key) {
  // AoS -> SoA of 8 points (24 floats) with in-lane shuffles.
  __m256 m03 = _mm256_castps128_ps256(_mm_loadu_ps(q));
  __m256 m14 = _mm256_castps128_ps256(_mm_loadu_ps(q + 4));
  __m256 m25 = _mm256_castps128_ps256(_mm_loadu_ps(q + 8));
  m03 = _mm256_insertf128_ps(m03, _mm_loadu_ps(q + 12), 1);
  m14 = _mm256_insertf128_ps(m14, _mm_loadu_ps(q + 16), 1);
  m25 = _mm256_insertf128_ps(m25, _mm_loadu_ps(q + 20), 1);
  const __m256 xy = _mm256_shuffle_ps(m14, m25, _MM_SHUFFLE(2, 1, 3, 2));
  const __m256 yz = _mm256_shuffle_ps(m03, m14, _MM_SHUFFLE(1, 0, 2, 1));
  const __m256 x = _mm256_shuffle_ps(m03, xy, _MM_SHUFFLE(2, 0, 3, 0));
  const __m256 y = _mm256_shuffle_ps(yz, xy, _MM_SHUFFLE(3, 1, 2, 0));
  const __m256 z = _mm256_shuffle_ps(yz, m25, _MM_SHUFFLE(3, 0, 3, 1));

  const __m256 dx = _mm256_sub_ps(x, _mm256_set1_ps(P.ox)), dy = _mm256_sub_ps(y, _mm256_set1_ps(P.oy));
  const __m256 d_sq = _mm256_add_ps(_mm256_mul_ps(dx, dx), _mm256_mul_ps(dy, dy));
  const __m256 f = _mm256_add_ps(_mm256_mul_ps(dx, _mm256_set1_ps(P.fx)), _mm256_mul_ps(dy, _mm256_set1_ps(P.fy)));
  const __m256 l = _mm256_sub_ps(_mm256_mul_ps(dy, _mm256_set1_ps(P.fx)), _mm256_mul_ps(dx, _mm256_set1_ps(P.fy)));
  const __m256 eps = _mm256_set1_ps(1e-3f);
  const __m256 bf =
      _mm256_mul_ps(_mm256_add_ps(_mm256_div_ps(l, _mm256_max_ps(eps, f)), _mm256_set1_ps(P.tmf)), _mm256_set1_ps(P.inv_dt));
  const __m256 nbins = _mm256_set1_ps(P.nbins);
  const __m256 ok = _mm256_and_ps(
      _mm256_and_ps(_mm256_and_ps(_mm256_cmp_ps(f, eps, _CMP_GT_OQ), _mm256_cmp_ps(bf, _mm256_setzero_ps(), _CMP_GE_OQ)),
                    _mm256_and_ps(_mm256_cmp_ps(bf, nbins, _CMP_LT_OQ), _mm256_cmp_ps(d_sq, _mm256_set1_ps(1e12f), _CMP_LT_OQ))),
      _mm256_cmp_ps(z, z, _CMP_EQ_OQ));
  const __m256i oki = _mm256_castps_si256(ok);
  const __m256i bin = _mm256_blendv_epi8(_mm256_set1_epi32(static_cast<int>(P.nbins)), _mm256_cvttps_epi32(bf), oki);
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(acc_index), _mm256_slli_epi32(_mm256_add_epi32(copy_base, bin), 1));
  const __m256i far_bits = _mm256_castps_si256(d_sq);
  const __m256i neg_far = _mm256_sub_epi32(_mm256_setzero_si256(), far_bits);
  __m256i near_bits = _mm256_set1_epi32(std::numeric_limits<std::int32_t>::max());
  if (marks) {
    const __m256 zmin = _mm256_set1_ps(P.zmin), zmax = _mm256_set1_ps(P.zmax);
    const __m256 band = _mm256_and_ps(_mm256_cmp_ps(z, zmin, _CMP_GE_OQ), _mm256_cmp_ps(z, zmax, _CMP_LE_OQ));
    near_bits = _mm256_castps_si256(_mm256_blendv_ps(_mm256_set1_ps(std::numeric_limits<float>::infinity()), d_sq, band));
    const __m256 bw = _mm256_set1_ps(P.bw), bh = _mm256_set1_ps(P.bh);
    const __m256 lu = _mm256_sub_ps(_mm256_mul_ps(_mm256_sub_ps(x, _mm256_set1_ps(P.gx)), _mm256_set1_ps(P.inv_res)), _mm256_set1_ps(P.c0));
    const __m256 lv = _mm256_sub_ps(_mm256_mul_ps(_mm256_sub_ps(y, _mm256_set1_ps(P.gy)), _mm256_set1_ps(P.inv_res)), _mm256_set1_ps(P.r0));
    const __m256 margin =
        Min8(Min8(Min8(lu, lv), Min8(_mm256_sub_ps(bw, lu), _mm256_sub_ps(bh, lv))),
           Min8(_mm256_sub_ps(_mm256_set1_ps(P.mark_sq), d_sq), Min8(_mm256_sub_ps(z, zmin), _mm256_sub_ps(zmax, z))));
    const __m256 luc = Max8(_mm256_setzero_ps(), Min8(lu, _mm256_set1_ps(P.bw - 1.0f)));
    const __m256 lvc = Max8(_mm256_setzero_ps(), Min8(lv, _mm256_set1_ps(P.bh - 1.0f)));
    const __m256 cf = _mm256_add_ps(_mm256_mul_ps(_mm256_cvtepi32_ps(_mm256_cvttps_epi32(lvc)), bw),
                                    _mm256_cvtepi32_ps(_mm256_cvttps_epi32(luc)));
    const __m256i marks_here = _mm256_castps_si256(_mm256_and_ps(_mm256_cmp_ps(margin, _mm256_setzero_ps(), _CMP_GE_OQ), ok));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(cell),
                        _mm256_blendv_epi8(_mm256_set1_epi32(P.dump_cell), _mm256_cvttps_epi32(cf), marks_here));
  }
  // Interleave (near, -far) per point, in the points' lane order.
  const __m256i lo = _mm256_unpacklo_epi32(near_bits, neg_far), hi = _mm256_unpackhi_epi32(near_bits, neg_far);
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(key), _mm256_permute2x128_si256(lo, hi, 0x20));
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(key + 8), _mm256_permute2x128_si256(lo, hi, 0x31));
}

// The rest of a block of m points whose first `done` went through a vector pass A: the others
// through the portable one, then pass B for all, one two-lane min (pminsd) per point.
template <bool kMarks>
__attribute__((target("sse4.1"), always_inline)) inline void FinishBlock(const float* q, int done, int m,
                                                                          const PointParams& P, int acc_stride,
                                                                          PointBlock* blk, std::int32_t* __restrict acc,
                                                                          std::uint8_t* __restrict hits) {
  if (done < m)
    ComputeBlock<kMarks>(q + 3 * done, m - done, P, acc_stride, blk->acc_index + done, blk->cell + done,
                         blk->key + 2 * done);
  for (int i = 0; i < m; ++i) {
    std::int32_t* a = acc + blk->acc_index[i];
    const __m128i k = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(blk->key + 2 * i));
    const __m128i v = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(a));
    _mm_storel_epi64(reinterpret_cast<__m128i*>(a), _mm_min_epi32(v, k));
    if constexpr (kMarks) hits[blk->cell[i]] += hits[blk->cell[i]] != 255;
  }
}

template <bool kMarks>
__attribute__((target("avx2"))) void ScatterPointsAvx2(const Points3f& points, const PointParams& P, int acc_stride,
                                                       std::int32_t* __restrict acc, std::uint8_t* __restrict hits) {
  alignas(64) PointBlock blk;
  const float* xyz = points.empty() ? nullptr : points.data()->data();
  const std::size_t n = points.size();
  const __m256i copy_base = _mm256_setr_epi32(0, acc_stride, 2 * acc_stride, 3 * acc_stride, 0, acc_stride,
                                              2 * acc_stride, 3 * acc_stride);
  static_assert(kCopies == 4 && kChunk % 8 == 0, "copy_base and the groups of 8 below");
  for (std::size_t base = 0; base < n; base += kChunk) {
    const int m = static_cast<int>(std::min<std::size_t>(kChunk, n - base));
    const float* q = xyz + 3 * base;
    const int m8 = m & ~7;
    for (int i = 0; i < m8; i += 8)
      ComputeEightAvx2(q + 3 * i, P, copy_base, kMarks, blk.acc_index + i, blk.cell + i, blk.key + 2 * i);
    FinishBlock<kMarks>(q, m8, m, P, acc_stride, &blk, acc, hits);
  }
}

// The AVX-512 operations used below, through their zero-masked forms with every lane enabled (the
// same instructions): GCC 12's plain forms read an undefined source that -Wmaybe-uninitialized flags.
__attribute__((target("avx512f"))) inline __m512 Min16(__m512 a, __m512 b) { return _mm512_maskz_min_ps(0xFFFF, a, b); }
__attribute__((target("avx512f"))) inline __m512 Max16(__m512 a, __m512 b) { return _mm512_maskz_max_ps(0xFFFF, a, b); }
__attribute__((target("avx512f"))) inline __m512i Trunc16(__m512 a) { return _mm512_maskz_cvttps_epi32(0xFFFF, a); }
__attribute__((target("avx512f"))) inline __m512 ToFloat16(__m512i a) { return _mm512_maskz_cvtepi32_ps(0xFFFF, a); }
__attribute__((target("avx512f"))) inline __m512i Twice16(__m512i a) { return _mm512_maskz_add_epi32(0xFFFF, a, a); }

// Pass A of 16 points with AVX-512 (F): the same operations as ComputeEightAvx2, in point order.
__attribute__((target("avx512f"))) inline void ComputeSixteenAvx512(const float* q, const PointParams& P,
                                                                    __m512i copy_base, bool marks, int* acc_index,
                                                                    int* cell, std::int32_t* key) {
  // AoS -> SoA of 16 points (48 floats): x = q[0, 3, .., 45], y = q[1, 4, .., 46], z = q[2, 5, .., 47].
  const __m512 a = _mm512_loadu_ps(q), b = _mm512_loadu_ps(q + 16), c = _mm512_loadu_ps(q + 32);
  const __m512i ix1 = _mm512_setr_epi32(0, 3, 6, 9, 12, 15, 18, 21, 24, 27, 30, 0, 0, 0, 0, 0);
  const __m512i ix2 = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 17, 20, 23, 26, 29);
  const __m512i iy1 = _mm512_setr_epi32(1, 4, 7, 10, 13, 16, 19, 22, 25, 28, 31, 0, 0, 0, 0, 0);
  const __m512i iy2 = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 18, 21, 24, 27, 30);
  const __m512i iz1 = _mm512_setr_epi32(2, 5, 8, 11, 14, 17, 20, 23, 26, 29, 0, 0, 0, 0, 0, 0);
  const __m512i iz2 = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 16, 19, 22, 25, 28, 31);
  const __m512 x = _mm512_permutex2var_ps(_mm512_permutex2var_ps(a, ix1, b), ix2, c);
  const __m512 y = _mm512_permutex2var_ps(_mm512_permutex2var_ps(a, iy1, b), iy2, c);
  const __m512 z = _mm512_permutex2var_ps(_mm512_permutex2var_ps(a, iz1, b), iz2, c);

  const __m512 dx = _mm512_sub_ps(x, _mm512_set1_ps(P.ox)), dy = _mm512_sub_ps(y, _mm512_set1_ps(P.oy));
  const __m512 d_sq = _mm512_add_ps(_mm512_mul_ps(dx, dx), _mm512_mul_ps(dy, dy));
  const __m512 f = _mm512_add_ps(_mm512_mul_ps(dx, _mm512_set1_ps(P.fx)), _mm512_mul_ps(dy, _mm512_set1_ps(P.fy)));
  const __m512 l = _mm512_sub_ps(_mm512_mul_ps(dy, _mm512_set1_ps(P.fx)), _mm512_mul_ps(dx, _mm512_set1_ps(P.fy)));
  const __m512 eps = _mm512_set1_ps(1e-3f);
  const __m512 bf = _mm512_mul_ps(_mm512_add_ps(_mm512_div_ps(l, Max16(eps, f)), _mm512_set1_ps(P.tmf)),
                                  _mm512_set1_ps(P.inv_dt));
  const __mmask16 ok = _mm512_cmp_ps_mask(f, eps, _CMP_GT_OQ) & _mm512_cmp_ps_mask(bf, _mm512_setzero_ps(), _CMP_GE_OQ) &
                       _mm512_cmp_ps_mask(bf, _mm512_set1_ps(P.nbins), _CMP_LT_OQ) &
                       _mm512_cmp_ps_mask(d_sq, _mm512_set1_ps(1e12f), _CMP_LT_OQ) & _mm512_cmp_ps_mask(z, z, _CMP_EQ_OQ);
  const __m512i bin = _mm512_mask_blend_epi32(ok, _mm512_set1_epi32(static_cast<int>(P.nbins)), Trunc16(bf));
  _mm512_storeu_si512(acc_index, Twice16(_mm512_add_epi32(copy_base, bin)));
  const __m512i neg_far = _mm512_sub_epi32(_mm512_setzero_si512(), _mm512_castps_si512(d_sq));
  __m512i near_bits = _mm512_set1_epi32(std::numeric_limits<std::int32_t>::max());
  if (marks) {
    const __m512 zmin = _mm512_set1_ps(P.zmin), zmax = _mm512_set1_ps(P.zmax);
    const __mmask16 band = _mm512_cmp_ps_mask(z, zmin, _CMP_GE_OQ) & _mm512_cmp_ps_mask(z, zmax, _CMP_LE_OQ);
    near_bits = _mm512_castps_si512(_mm512_mask_blend_ps(band, _mm512_set1_ps(std::numeric_limits<float>::infinity()), d_sq));
    const __m512 bw = _mm512_set1_ps(P.bw), bh = _mm512_set1_ps(P.bh), inv_res = _mm512_set1_ps(P.inv_res);
    const __m512 lu = _mm512_sub_ps(_mm512_mul_ps(_mm512_sub_ps(x, _mm512_set1_ps(P.gx)), inv_res), _mm512_set1_ps(P.c0));
    const __m512 lv = _mm512_sub_ps(_mm512_mul_ps(_mm512_sub_ps(y, _mm512_set1_ps(P.gy)), inv_res), _mm512_set1_ps(P.r0));
    // std::min(a, b) = Min16(b, a), std::max(a, b) = Max16(b, a).
    const __m512 m1 = Min16(lv, lu), m2 = Min16(_mm512_sub_ps(bh, lv), _mm512_sub_ps(bw, lu));
    const __m512 m3 = Min16(_mm512_sub_ps(zmax, z), _mm512_sub_ps(z, zmin));
    const __m512 m4 = Min16(m3, _mm512_sub_ps(_mm512_set1_ps(P.mark_sq), d_sq));
    const __m512 margin = Min16(m4, Min16(m2, m1));
    const __m512 luc = Max16(Min16(_mm512_set1_ps(P.bw - 1.0f), lu), _mm512_setzero_ps());
    const __m512 lvc = Max16(Min16(_mm512_set1_ps(P.bh - 1.0f), lv), _mm512_setzero_ps());
    const __m512 cf = _mm512_add_ps(_mm512_mul_ps(ToFloat16(Trunc16(lvc)), bw),
                                    ToFloat16(Trunc16(luc)));
    const __mmask16 marks_here = _mm512_cmp_ps_mask(margin, _mm512_setzero_ps(), _CMP_GE_OQ) & ok;
    _mm512_storeu_si512(cell, _mm512_mask_blend_epi32(marks_here, _mm512_set1_epi32(P.dump_cell), Trunc16(cf)));
  }
  // Interleave (near, -far) per point.
  const __m512i lo = _mm512_setr_epi32(0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23);
  const __m512i hi = _mm512_setr_epi32(8, 24, 9, 25, 10, 26, 11, 27, 12, 28, 13, 29, 14, 30, 15, 31);
  _mm512_storeu_si512(key, _mm512_permutex2var_epi32(near_bits, lo, neg_far));
  _mm512_storeu_si512(key + 16, _mm512_permutex2var_epi32(near_bits, hi, neg_far));
}

template <bool kMarks>
__attribute__((target("avx512f"))) void ScatterPointsAvx512(const Points3f& points, const PointParams& P,
                                                            int acc_stride, std::int32_t* __restrict acc,
                                                            std::uint8_t* __restrict hits) {
  alignas(64) PointBlock blk;
  const float* xyz = points.empty() ? nullptr : points.data()->data();
  const std::size_t n = points.size();
  const int s = acc_stride;
  const __m512i copy_base = _mm512_setr_epi32(0, s, 2 * s, 3 * s, 0, s, 2 * s, 3 * s, 0, s, 2 * s, 3 * s, 0, s, 2 * s, 3 * s);
  static_assert(kCopies == 4 && kChunk % 16 == 0, "copy_base and the groups of 16 below");
  for (std::size_t base = 0; base < n; base += kChunk) {
    const int m = static_cast<int>(std::min<std::size_t>(kChunk, n - base));
    const float* q = xyz + 3 * base;
    const int m16 = m & ~15;
    for (int i = 0; i < m16; i += 16)
      ComputeSixteenAvx512(q + 3 * i, P, copy_base, kMarks, blk.acc_index + i, blk.cell + i, blk.key + 2 * i);
    FinishBlock<kMarks>(q, m16, m, P, acc_stride, &blk, acc, hits);
  }
}
#endif

template <bool kMarks>
void ScatterPoints(const Points3f& points, const PointParams& P, int acc_stride, PointLoopIsa isa, std::int32_t* acc,
                   std::uint8_t* hits) {
#ifdef FUSION_COSTMAP_AVX2
  if (isa == PointLoopIsa::kWidest && __builtin_cpu_supports("avx512f"))
    return ScatterPointsAvx512<kMarks>(points, P, acc_stride, acc, hits);
  if (isa != PointLoopIsa::kPortable && __builtin_cpu_supports("avx2"))
    return ScatterPointsAvx2<kMarks>(points, P, acc_stride, acc, hits);
#else
  (void)isa;
#endif
  ScatterPointsDefault<kMarks>(points, P, acc_stride, acc, hits);
}

}  // namespace

void LayeredCostmap::GatherCameraEvidence(const CameraObservation& obs, const CameraLayerOptions& o,
                                          const GridGeometry& g, PointLoopIsa isa, CameraScratch* s) {
  const LayeredCostmap::CameraFrame& f = s->frame;
  const int bins = f.bins;
  const std::size_t stride = static_cast<std::size_t>(bins) + 1;  // + the dump bin
  s->acc.resize(kCopies * stride * 2);
  // Pairs (nearest in-band, minus farthest) as int32 bit patterns: (+inf, -0.0f's bits = 0).
  std::int32_t inf_bits;
  const float inf = std::numeric_limits<float>::infinity();
  std::memcpy(&inf_bits, &inf, sizeof(inf_bits));
  for (std::size_t i = 0; i < s->acc.size(); i += 2) {
    s->acc[i] = inf_bits;
    s->acc[i + 1] = 0;
  }
  const std::size_t box = static_cast<std::size_t>(f.box_w) * f.box_h;
  if (s->hits.size() < box + 1) s->hits.assign(box + 1, 0);  // kept all zero between updates
  s->near_sq.assign(static_cast<std::size_t>(bins), std::numeric_limits<float>::infinity());
  s->far_sq.assign(static_cast<std::size_t>(bins), 0.0f);
  if (bins == 0) return;

  PointParams P;
  P.ox = static_cast<float>(f.origin.x());
  P.oy = static_cast<float>(f.origin.y());
  P.fx = static_cast<float>(f.fwd.x());
  P.fy = static_cast<float>(f.fwd.y());
  P.tmf = static_cast<float>(f.t_max);
  P.inv_dt = static_cast<float>(1.0 / f.dt);
  P.nbins = static_cast<float>(bins);
  P.zmin = static_cast<float>(o.min_obstacle_height_m);
  P.zmax = static_cast<float>(o.max_obstacle_height_m);
  P.mark_sq = static_cast<float>(o.max_mark_range_m * o.max_mark_range_m);
  P.gx = static_cast<float>(g.origin_m.x());
  P.gy = static_cast<float>(g.origin_m.y());
  P.inv_res = static_cast<float>(1.0 / g.resolution_m);
  P.c0 = static_cast<float>(f.box_col0);
  P.r0 = static_cast<float>(f.box_row0);
  P.bw = static_cast<float>(f.box_w);
  P.bh = static_cast<float>(f.box_h);
  P.box_w = f.box_w;
  P.dump_cell = static_cast<int>(box);
  const int acc_stride = static_cast<int>(stride);
  ScatterPoints<true>(*obs.points_map, P, acc_stride, isa, s->acc.data(), s->hits.data());
  if (obs.free_space_points_map != nullptr)
    ScatterPoints<false>(*obs.free_space_points_map, P, acc_stride, isa, s->acc.data(), nullptr);
  for (int b = 0; b < bins; ++b) {
    for (int k = 0; k < kCopies; ++k) {
      const std::int32_t* a = s->acc.data() + (static_cast<std::size_t>(k) * stride + static_cast<std::size_t>(b)) * 2;
      const std::int32_t far_bits = static_cast<std::int32_t>(0u - static_cast<std::uint32_t>(a[1]));
      float near_sq, far_sq;
      std::memcpy(&near_sq, &a[0], sizeof(near_sq));
      std::memcpy(&far_sq, &far_bits, sizeof(far_sq));
      s->near_sq[b] = std::min(s->near_sq[b], near_sq);
      s->far_sq[b] = std::max(s->far_sq[b], far_sq);
    }
  }
}

CostmapUpdateSummary LayeredCostmap::Update(const CostmapUpdateInput& input) {
  CostmapUpdateSummary summary;
  MoveWindow(input.pose_map_base, &summary);
  const GridGeometry& g = geometry_;
  CellBounds dirty;

  for (const ScanObservation& obs : input.scans) {
    FUSION_CHECK(obs.scan != nullptr, "ScanObservation without a scan");
    const io::ScanRecord& scan = *obs.scan;
    const LidarLayerOptions& o = options_.lidar;
    LayerWriter writer(lidar_, o.update, stamp_, stamp_id_, cost_lut_, lut_offset_);
    // A level (or upside-down) laser: the beam direction in the plane is R_xy * (cos a, sin a).
    const Eigen::Matrix2d R = obs.T_map_laser.linear().topLeftCorner<2, 2>();
    const Vec2 origin = obs.T_map_laser.translation().head<2>();
    const std::size_t n = scan.ranges_m.size();
    // Beam directions in the pose frame by rotating the first one (no trigonometry per beam).
    beam_dir_.resize(n);
    {
      const double c = std::cos(scan.angle_increment_rad), s = std::sin(scan.angle_increment_rad);
      Vec2 d(std::cos(scan.angle_min_rad), std::sin(scan.angle_min_rad));
      for (std::size_t i = 0; i < n; ++i) {
        beam_dir_[i] = R * d;
        d = Vec2(c * d.x() - s * d.y(), s * d.x() + c * d.y());
        if ((i & 63u) == 63u) d = Vec2(std::cos(scan.Angle(i + 1)), std::sin(scan.Angle(i + 1)));  // no drift
      }
    }
    const double spacing = std::abs(scan.angle_increment_rad);
    ray_clear_.resize(n);
    for (std::size_t i = 0; i < n; ++i) ray_clear_[i] = ClassifyBeam(scan, i, o).clear_m;
    // Pass 1: the hits (so the misses of other beams in this scan cannot clear them).
    for (std::size_t i = 0; i < n; ++i) {
      const BeamUse use = ClassifyBeam(scan, i, o);
      if (!use.mark) continue;
      const Vec2 end = origin + beam_dir_[i] * static_cast<double>(scan.ranges_m[i]);
      const Eigen::Vector2i c = g.CellOf(end);
      if (!g.Contains(c.x(), c.y())) continue;
      if (writer.Hit(c.x(), c.y())) ++summary.lidar_hits;
      dirty.Expand(c.x(), c.y());
    }
    // Pass 2: misses along every beam, up to (not including) the cell of its hit.
    RayEndBox ray_box;
    for (std::size_t i = 0; i < n; ++i) {
      const BeamUse use = ClassifyBeam(scan, i, o);
      if (use.clear_m <= 0.0) continue;
      const double start_m = FanStartRange(i, spacing, g.resolution_m, ray_clear_);
      if (start_m >= use.clear_m) continue;
      const Vec2 end = origin + beam_dir_[i] * use.clear_m;
      internal::TraceSegment(g, origin + beam_dir_[i] * start_m, end, !use.mark,
                             [&](int col, int row) { writer.Miss(col, row); });
      ray_box.Add(end);
      ++summary.beams;
    }
    ray_box.ExpandInto(g, origin, &dirty);
  }

  // Cameras: first each camera's evidence is gathered from its points without touching the layers
  // (in parallel with options.camera_threads), then applied to the camera layer in input order,
  // so the result does not depend on the thread count.
  const CameraLayerOptions& co = options_.camera;
  const std::size_t n_cams = input.cameras.size();
  if (camera_scratch_.size() < n_cams) camera_scratch_.resize(n_cams);
  for (std::size_t k = 0; k < n_cams; ++k) {
    const CameraObservation& obs = input.cameras[k];
    FUSION_CHECK(obs.points_map != nullptr, "CameraObservation without points");
    camera_scratch_[k].frame = CameraFrameOf(obs, co, g);
    summary.camera_points += obs.points_map->size();
    if (obs.free_space_points_map != nullptr) summary.camera_points += obs.free_space_points_map->size();
  }
  const std::size_t n_threads = std::min<std::size_t>(static_cast<std::size_t>(options_.camera_threads), n_cams);
  const auto gather = [&](std::size_t first) {
    for (std::size_t k = first; k < n_cams; k += std::max<std::size_t>(n_threads, 1))
      GatherCameraEvidence(input.cameras[k], co, g, options_.point_loop_isa, &camera_scratch_[k]);
  };
  if (n_threads > 1) {
    // Tasks of the process's TBB pool (no thread started per update; a caller that runs its own
    // TBB tasks shares the pool's threads with them instead of competing for the cores).
    tbb::task_group workers;
    for (std::size_t t = 1; t < n_threads; ++t) workers.run([&gather, t] { gather(t); });
    gather(0);
    workers.wait();
  } else {
    gather(0);
  }

  for (std::size_t k = 0; k < n_cams; ++k) {
    CameraScratch& cs = camera_scratch_[k];
    const CameraFrame& cf = cs.frame;
    LayerWriter writer(camera_, co.update, stamp_, stamp_id_, cost_lut_, lut_offset_);
    // The marks first (so that the clearing rays of this frame cannot clear them).
    for (int lr = 0; lr < cf.box_h; ++lr) {
      std::uint8_t* row = cs.hits.data() + static_cast<std::size_t>(lr) * cf.box_w;
      for (int lc = 0; lc < cf.box_w;) {
        if (lc + 8 <= cf.box_w) {
          std::uint64_t word;
          std::memcpy(&word, row + lc, sizeof(word));
          if (word == 0) {
            lc += 8;
            continue;
          }
        }
        if (row[lc] != 0) {
          const bool mark = row[lc] >= co.min_mark_points;
          row[lc] = 0;
          if (mark) {
            const int col = cf.box_col0 + lc, r = cf.box_row0 + lr;
            if (writer.Hit(col, r)) ++summary.camera_hits;
            dirty.Expand(col, r);
          }
        }
        ++lc;
      }
    }
    cs.hits[static_cast<std::size_t>(cf.box_w) * cf.box_h] = 0;  // the dump cell of non-marking points

    // Each bin clears up to its nearest in-band point (an obstacle; never behind it), else up to
    // its farthest measured point (never beyond what was measured), stopping before that point's
    // cell; where the clearing range binds first, through the cell at that range (a point marked
    // there is cleared too), unless the obstacle or the last measurement lies in that same cell.
    const int bins = cf.bins;
    ray_clear_.assign(static_cast<std::size_t>(bins), 0.0);
    cs.bin_dir.resize(static_cast<std::size_t>(bins));
    cs.clear_end_cell.assign(static_cast<std::size_t>(bins), 0);
    if (cs.bin_cos_sin.size() != static_cast<std::size_t>(bins) || cs.cos_sin_dt != cf.dt || cs.cos_sin_t_max != cf.t_max) {
      cs.bin_cos_sin.resize(static_cast<std::size_t>(bins));
      for (int b = 0; b < bins; ++b) {
        const double bearing = std::atan((b + 0.5) * cf.dt - cf.t_max);
        cs.bin_cos_sin[b] = Vec2(std::cos(bearing), std::sin(bearing));
      }
      cs.cos_sin_dt = cf.dt;
      cs.cos_sin_t_max = cf.t_max;
    }
    for (int b = 0; b < bins; ++b) {
      if (cs.far_sq[b] <= 0.0f) continue;  // nothing measured along this bearing: no evidence
      const Vec2 dir = cf.fwd * cs.bin_cos_sin[b].x() + cf.left * cs.bin_cos_sin[b].y();
      cs.bin_dir[b] = dir;
      // The in-band points are among the measured ones, so near <= far whenever near is finite.
      const double seen_m =
          std::min(std::sqrt(static_cast<double>(cs.far_sq[b])), std::sqrt(static_cast<double>(cs.near_sq[b])));
      if (seen_m > co.max_clear_range_m) {
        ray_clear_[b] = co.max_clear_range_m;
        cs.clear_end_cell[b] = g.CellOf(cf.origin + dir * co.max_clear_range_m) != g.CellOf(cf.origin + dir * seen_m);
      } else {
        ray_clear_[b] = seen_m;
      }
    }
    RayEndBox ray_box;
    for (int b = 0; b < bins; ++b) {
      const double clear_m = ray_clear_[b];
      if (clear_m <= 0.0) continue;
      const Vec2 dir = cs.bin_dir[b];
      const Vec2 end = cf.origin + dir * clear_m;
      const double start_m = FanStartRange(static_cast<std::size_t>(b), cf.dt, g.resolution_m, ray_clear_);
      if (start_m >= clear_m) continue;
      internal::TraceSegment(g, cf.origin + dir * start_m, end, cs.clear_end_cell[b] != 0,
                             [&](int col, int row) { writer.Miss(col, row); });
      ray_box.Add(end);
    }
    ray_box.ExpandInto(g, cf.origin, &dirty);
  }

  Fuse(dirty);
  summary.fused_bounds.Expand(dirty);
  return summary;
}

}  // namespace fusion::costmap
