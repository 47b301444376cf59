#include "fusion/sim/world.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "fusion/core/error.hpp"
#include "sim/scene.hpp"

namespace fusion::sim {

std::string ToString(ObjectKind kind) {
  switch (kind) {
    case ObjectKind::kWall: return "wall";
    case ObjectKind::kPolygon: return "polygon";
    case ObjectKind::kBox: return "box";
    case ObjectKind::kCylinder: return "cylinder";
    case ObjectKind::kChair: return "chair";
    case ObjectKind::kTable: return "table";
    case ObjectKind::kPerson: return "person";
    case ObjectKind::kMapCell: return "map_cell";
  }
  return "unknown";
}

// ---- People -----------------------------------------------------------------------------

namespace {

// The closed or open polyline a person walks, as visited in one period.
std::vector<Vec2> WalkPath(const Person& p) {
  std::vector<Vec2> path = p.waypoints_xy;
  if (path.size() < 2) return path;
  if (p.mode == WalkMode::kLoop) {
    path.push_back(p.waypoints_xy.front());
  } else if (p.mode == WalkMode::kPingPong) {
    for (size_t i = p.waypoints_xy.size() - 1; i-- > 0;) path.push_back(p.waypoints_xy[i]);
  }
  return path;
}

struct PathState {
  Vec2 position = Vec2::Zero();
  Vec2 direction = Vec2::Zero();  // unit, zero when standing
};

PathState StateAt(const Person& p, TimeNs t) {
  FUSION_CHECK(!p.waypoints_xy.empty(), "Person needs at least one waypoint");
  PathState st;
  st.position = p.waypoints_xy.front();
  const std::vector<Vec2> path = WalkPath(p);
  double length = 0.0;
  for (size_t i = 1; i < path.size(); ++i) length += (path[i] - path[i - 1]).norm();
  const double walked = (NsToSeconds(t) - p.start_time_s) * p.speed_mps;
  if (path.size() < 2 || length <= 0.0 || walked < 0.0 || p.speed_mps <= 0.0) return st;
  double d = walked;
  if (p.mode == WalkMode::kOnce) {
    if (d >= length) {
      st.position = path.back();
      return st;
    }
  } else {
    d = std::fmod(d, length);
  }
  for (size_t i = 1; i < path.size(); ++i) {
    const Vec2 seg = path[i] - path[i - 1];
    const double l = seg.norm();
    if (l <= 0.0) continue;
    if (d <= l || i + 1 == path.size()) {
      st.position = path[i - 1] + seg * (std::min(d, l) / l);
      st.direction = seg / l;
      return st;
    }
    d -= l;
  }
  return st;
}

}  // namespace

Vec2 Person::PositionAt(TimeNs t) const { return StateAt(*this, t).position; }

Vec2 Person::VelocityAt(TimeNs t) const { return StateAt(*this, t).direction * speed_mps; }

Cylinder Person::BodyAt(TimeNs t) const {
  Cylinder c;
  c.center_xy = PositionAt(t);
  c.radius_m = radius_m;
  c.z_min_m = 0.0;
  c.z_max_m = height_m;
  c.object = object;
  return c;
}

// ---- Building ---------------------------------------------------------------------------

int World::AddObject(ObjectKind kind, const std::string& name) {
  const int index = static_cast<int>(objects.size());
  objects.push_back({kind, name.empty() ? ToString(kind) + "_" + std::to_string(index) : name});
  return index;
}

int AddBox(World& world, Box box, const std::string& name, ObjectKind kind) {
  box.object = world.AddObject(kind, name);
  world.boxes.push_back(box);
  return box.object;
}

int AddWall(World& world, const Vec2& from_xy, const Vec2& to_xy, double thickness_m, double height_m,
            const std::string& name) {
  const Vec2 e = to_xy - from_xy;
  Box b;
  b.center_xy = 0.5 * (from_xy + to_xy);
  b.size_xy = Vec2(e.norm(), thickness_m);
  b.yaw_rad = std::atan2(e.y(), e.x());
  b.z_min_m = 0.0;
  b.z_max_m = height_m;
  return AddBox(world, b, name, ObjectKind::kWall);
}

int AddCylinder(World& world, Cylinder cylinder, const std::string& name) {
  cylinder.object = world.AddObject(ObjectKind::kCylinder, name);
  world.cylinders.push_back(cylinder);
  return cylinder.object;
}

int AddPrism(World& world, Prism prism, const std::string& name) {
  prism.object = world.AddObject(ObjectKind::kPolygon, name);
  world.prisms.push_back(std::move(prism));
  return world.prisms.back().object;
}

int AddPerson(World& world, Person person, const std::string& name) {
  person.object = world.AddObject(ObjectKind::kPerson, name);
  world.people.push_back(std::move(person));
  return world.people.back().object;
}

namespace {

void RequirePositive(double v, const char* what, const std::string& who) {
  if (!(v > 0.0) || !std::isfinite(v)) throw InputError(who + ": " + what + " must be positive and finite");
}

// A box given in a local frame (centre, size, z range) placed by `pose`.
Box LocalBox(const Pose2& pose, const Vec2& center_local, const Vec2& size, double z0, double z1, int object) {
  Box b;
  b.center_xy = pose.transform(center_local);
  b.size_xy = size;
  b.yaw_rad = pose.theta;
  b.z_min_m = z0;
  b.z_max_m = z1;
  b.object = object;
  return b;
}

}  // namespace

void ChairSpec::Validate() const {
  const std::string who = "chair";
  RequirePositive(seat_width_m, "seat_width", who);
  RequirePositive(seat_depth_m, "seat_depth", who);
  RequirePositive(seat_height_m, "seat_height", who);
  RequirePositive(seat_thickness_m, "seat_thickness", who);
  RequirePositive(leg_width_m, "leg_width", who);
  RequirePositive(backrest_thickness_m, "backrest_thickness", who);
  if (seat_thickness_m >= seat_height_m) throw InputError("chair: seat_thickness must be below seat_height");
  if (2.0 * leg_width_m > std::min(seat_width_m, seat_depth_m))
    throw InputError("chair: two legs must fit under the seat (2 * leg_width <= seat width and depth)");
  if (backrest_height_m <= seat_height_m) throw InputError("chair: backrest_height must be above seat_height");
  if (backrest_thickness_m > seat_depth_m) throw InputError("chair: backrest_thickness must not exceed seat_depth");
}

int AddChair(World& world, const ChairSpec& spec, const std::string& name) {
  spec.Validate();
  const int id = world.AddObject(ObjectKind::kChair, name);
  const double lx = 0.5 * (spec.seat_depth_m - spec.leg_width_m);
  const double ly = 0.5 * (spec.seat_width_m - spec.leg_width_m);
  const double leg_top = spec.seat_height_m - spec.seat_thickness_m;
  const Vec2 leg(spec.leg_width_m, spec.leg_width_m);
  for (double sx : {-1.0, 1.0})
    for (double sy : {-1.0, 1.0})
      world.boxes.push_back(LocalBox(spec.pose, Vec2(sx * lx, sy * ly), leg, 0.0, leg_top, id));
  world.boxes.push_back(LocalBox(spec.pose, Vec2::Zero(), Vec2(spec.seat_depth_m, spec.seat_width_m), leg_top,
                                 spec.seat_height_m, id));
  world.boxes.push_back(LocalBox(spec.pose, Vec2(-0.5 * (spec.seat_depth_m - spec.backrest_thickness_m), 0.0),
                                 Vec2(spec.backrest_thickness_m, spec.seat_width_m), spec.seat_height_m,
                                 spec.backrest_height_m, id));
  return id;
}

void TableSpec::Validate() const {
  const std::string who = "table";
  RequirePositive(length_m, "length", who);
  RequirePositive(width_m, "width", who);
  RequirePositive(height_m, "height", who);
  RequirePositive(top_thickness_m, "top_thickness", who);
  RequirePositive(leg_width_m, "leg_width", who);
  if (!(leg_inset_m >= 0.0)) throw InputError("table: leg_inset must be >= 0");
  if (top_thickness_m >= height_m) throw InputError("table: top_thickness must be below height");
  if (2.0 * (leg_inset_m + leg_width_m) > std::min(length_m, width_m))
    throw InputError("table: legs must fit under the top (2 * (leg_inset + leg_width) <= length and width)");
}

int AddTable(World& world, const TableSpec& spec, const std::string& name) {
  spec.Validate();
  const int id = world.AddObject(ObjectKind::kTable, name);
  const double lx = 0.5 * spec.length_m - spec.leg_inset_m - 0.5 * spec.leg_width_m;
  const double ly = 0.5 * spec.width_m - spec.leg_inset_m - 0.5 * spec.leg_width_m;
  const double leg_top = spec.height_m - spec.top_thickness_m;
  const Vec2 leg(spec.leg_width_m, spec.leg_width_m);
  for (double sx : {-1.0, 1.0})
    for (double sy : {-1.0, 1.0})
      world.boxes.push_back(LocalBox(spec.pose, Vec2(sx * lx, sy * ly), leg, 0.0, leg_top, id));
  world.boxes.push_back(
      LocalBox(spec.pose, Vec2::Zero(), Vec2(spec.length_m, spec.width_m), leg_top, spec.height_m, id));
  return id;
}

void ValidateWorld(const World& world) {
  const int n_objects = static_cast<int>(world.objects.size());
  auto name_of = [&](int object, const char* fallback) {
    if (object < 0 || object >= n_objects)
      throw InputError(std::string("world: a ") + fallback + " refers to object " + std::to_string(object) +
                       " of " + std::to_string(n_objects));
    return world.objects[static_cast<size_t>(object)].name;
  };
  auto z_range = [](double z0, double z1, const std::string& who) {
    if (!std::isfinite(z0) || !std::isfinite(z1) || !(z1 > z0))
      throw InputError(who + ": z range must be finite with z_max > z_min");
  };
  for (const Box& b : world.boxes) {
    const std::string who = name_of(b.object, "box");
    RequirePositive(b.size_xy.x(), "size x", who);
    RequirePositive(b.size_xy.y(), "size y", who);
    if (!b.center_xy.allFinite() || !std::isfinite(b.yaw_rad)) throw InputError(who + ": centre and yaw must be finite");
    z_range(b.z_min_m, b.z_max_m, who);
  }
  for (const Cylinder& c : world.cylinders) {
    const std::string who = name_of(c.object, "cylinder");
    RequirePositive(c.radius_m, "radius", who);
    if (!c.center_xy.allFinite()) throw InputError(who + ": centre must be finite");
    z_range(c.z_min_m, c.z_max_m, who);
  }
  for (const Prism& p : world.prisms) {
    const std::string who = name_of(p.object, "polygon");
    if (p.polygon_xy.size() < 3) throw InputError(who + ": a polygon needs at least 3 points");
    double area2 = 0.0;
    for (size_t i = 0; i < p.polygon_xy.size(); ++i) {
      const Vec2& a = p.polygon_xy[i];
      const Vec2& b = p.polygon_xy[(i + 1) % p.polygon_xy.size()];
      if (!a.allFinite()) throw InputError(who + ": points must be finite");
      area2 += a.x() * b.y() - a.y() * b.x();
    }
    if (std::abs(area2) < 1e-12) throw InputError(who + ": polygon has zero area");
    z_range(p.z_min_m, p.z_max_m, who);
  }
  for (const Person& p : world.people) {
    const std::string who = name_of(p.object, "person");
    if (p.waypoints_xy.empty()) throw InputError(who + ": a person needs at least one waypoint");
    for (const Vec2& w : p.waypoints_xy)
      if (!w.allFinite()) throw InputError(who + ": waypoints must be finite");
    if (!(p.speed_mps >= 0.0) || !std::isfinite(p.speed_mps)) throw InputError(who + ": speed must be >= 0");
    RequirePositive(p.radius_m, "radius", who);
    RequirePositive(p.height_m, "height", who);
    if (!std::isfinite(p.start_time_s)) throw InputError(who + ": start_time must be finite");
    if (!(p.set_off_within_m >= 0.0) || !std::isfinite(p.set_off_within_m))
      throw InputError(who + ": set_off_within must be a finite distance >= 0 (metres)");
  }
  if (world.ceiling_z_m && !(*world.ceiling_z_m > 0.0)) throw InputError("world: ceiling must be above the floor");
}

// ---- Maps -------------------------------------------------------------------------------

void MapWorldOptions::Validate() const {
  if (!(obstacle_height_m > 0.0)) throw InputError("map world: obstacle_height must be positive");
  if (occupied_min_percent < 0 || occupied_min_percent > 100)
    throw InputError("map world: occupied_min_percent must be in 0..100");
}

size_t AddMapObstacles(World& world, const io::OccupancyGrid& grid, const MapWorldOptions& options) {
  options.Validate();
  FUSION_CHECK(grid.data.size() == static_cast<size_t>(grid.width) * grid.height, "grid size mismatch");
  size_t added = 0;
  const double res = grid.resolution_m;
  auto occupied = [&](int col, int row) {
    const int v = grid.at(col, row);
    return v >= 0 && v >= options.occupied_min_percent;
  };
  for (int row = 0; row < grid.height; ++row) {
    int col = 0;
    while (col < grid.width) {
      if (!occupied(col, row)) {
        ++col;
        continue;
      }
      const int first = col;
      while (col < grid.width && occupied(col, row)) ++col;
      // Run [first, col) in the grid frame, then into the map frame by the origin pose.
      const Vec2 center_grid((first + col) * 0.5 * res, (row + 0.5) * res);
      Box b;
      b.center_xy = grid.origin.transform(center_grid);
      b.size_xy = Vec2((col - first) * res, res);
      b.yaw_rad = grid.origin.theta;
      b.z_min_m = 0.0;
      b.z_max_m = options.obstacle_height_m;
      AddBox(world, b, "", ObjectKind::kMapCell);
      ++added;
    }
  }
  return added;
}

World WorldFromMap(const io::OccupancyGrid& grid, const MapWorldOptions& options) {
  World world;
  AddMapObstacles(world, grid, options);
  return world;
}

World WorldFromMapFile(const std::filesystem::path& map_yaml, const MapWorldOptions& options) {
  return WorldFromMap(io::ReadMap(map_yaml), options);
}

void RasterizeOptions::Validate() const {
  if (!(resolution_m > 0.0)) throw InputError("rasterize: resolution must be positive");
  if (!(z_max_m > z_min_m)) throw InputError("rasterize: z_max must be above z_min");
  if (!(margin_m >= 0.0)) throw InputError("rasterize: margin must be >= 0");
}

io::OccupancyGrid RasterizeWorld(const World& world, TimeNs t, const RasterizeOptions& options) {
  options.Validate();
  internal::Scene scene = internal::BuildScene(world, t);
  if (!options.include_people) {
    scene.solids.resize(scene.solids.size() - world.people.size());  // people come last
  }
  // Extent of the obstacles in the band.
  internal::Aabb extent;
  std::vector<const internal::Solid*> band;
  for (const internal::Solid& s : scene.solids) {
    if (s.z1 <= options.z_min_m || s.z0 >= options.z_max_m) continue;
    band.push_back(&s);
    extent.Extend(s.aabb.min);
    extent.Extend(s.aabb.max);
  }
  io::OccupancyGrid grid;
  grid.resolution_m = options.resolution_m;
  if (band.empty()) {
    grid.width = grid.height = 1;
    grid.data.assign(1, 0);
    return grid;
  }
  const double res = options.resolution_m;
  const double x0 = std::floor((extent.min.x() - options.margin_m) / res) * res;
  const double y0 = std::floor((extent.min.y() - options.margin_m) / res) * res;
  grid.origin = Pose2{x0, y0, 0.0};
  // Counted in double before anything is cast or allocated: a 1e9 m wall is 2e10 cells a side.
  const double width = std::ceil((extent.max.x() + options.margin_m - x0) / res);
  const double height = std::ceil((extent.max.y() + options.margin_m - y0) / res);
  if (!(width * height <= RasterizeOptions::kMaxCells)) {
    std::ostringstream why;
    why << "the obstacles span " << extent.max.x() - extent.min.x() << " x "
        << extent.max.y() - extent.min.y() << " m: " << width * height << " cells at " << res
        << " m, more than the " << RasterizeOptions::kMaxCells << " a map may have";
    throw InputError(why.str());
  }
  grid.width = static_cast<int>(width);
  grid.height = static_cast<int>(height);
  grid.data.assign(static_cast<size_t>(grid.width) * grid.height, 0);
  for (const internal::Solid* s : band) {
    const int c0 = std::max(0, static_cast<int>(std::floor((s->aabb.min.x() - x0) / res)));
    const int c1 = std::min(grid.width - 1, static_cast<int>(std::floor((s->aabb.max.x() - x0) / res)));
    const int r0 = std::max(0, static_cast<int>(std::floor((s->aabb.min.y() - y0) / res)));
    const int r1 = std::min(grid.height - 1, static_cast<int>(std::floor((s->aabb.max.y() - y0) / res)));
    for (int row = r0; row <= r1; ++row) {
      for (int col = c0; col <= c1; ++col) {
        const Vec2 p(x0 + (col + 0.5) * res, y0 + (row + 0.5) * res);
        bool inside = false;
        switch (s->kind) {
          case internal::Solid::kBox: {
            const double dx = p.x() - s->cx, dy = p.y() - s->cy;
            inside = std::abs(s->c * dx + s->s * dy) <= s->hx && std::abs(-s->s * dx + s->c * dy) <= s->hy;
            break;
          }
          case internal::Solid::kCylinder:
            inside = (p - Vec2(s->cx, s->cy)).squaredNorm() <= s->r * s->r;
            break;
          case internal::Solid::kPrism:
            inside = internal::InsidePolygon(*s->polygon, p);
            break;
        }
        if (inside) grid.data[static_cast<size_t>(row) * grid.width + col] = 100;
      }
    }
  }
  return grid;
}

}  // namespace fusion::sim
