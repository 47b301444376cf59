#pragma once
// Simulated worlds: the ground truth that the toolkit's tests and the closed-loop simulator
// render sensors from.
//
// Frames and units. The world frame is the map frame of the log contract: x and y on the floor,
// z up, metres; the floor is the plane z = 0. Yaw angles are radians about +z, counter-clockwise
// seen from above. Time is the log clock (TimeNs); only people move, and their position is a pure
// function of time (Person::PositionAt), so a world can be rendered at any instant in any order.
//
// Geometry is a list of exact primitives: boxes (rotated about z, with a z range), vertical
// cylinders, and simple polygons extruded between two heights. Furniture (chairs, tables) and
// walls are made of boxes; every primitive carries the index of the object it belongs to in
// World::objects, so a ray hit tells which chair, table or person it met.
//
// World files (YAML, docs/world-format.md) are read strictly: unknown keys are Errors
// (kInvalidInput) naming the file and key.
#include <cstdint>
#include <filesystem>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "fusion/core/time.hpp"
#include "fusion/core/types.hpp"
#include "fusion/io/map.hpp"
#include "fusion/io/rig.hpp"

namespace fusion::sim {

enum class ObjectKind { kWall, kPolygon, kBox, kCylinder, kChair, kTable, kPerson, kMapCell };
std::string ToString(ObjectKind kind);

/// One named thing of the world; its primitives point back to it by index.
struct ObjectInfo {
  ObjectKind kind = ObjectKind::kBox;
  std::string name;  ///< from the world file, or generated ("chair_2")
};

/// A box rotated by yaw about z, spanning [z_min_m, z_max_m] in height.
struct Box {
  Vec2 center_xy = Vec2::Zero();  ///< metres, world frame
  Vec2 size_xy = Vec2::Ones();    ///< full extents along the box's own x and y axes, metres
  double yaw_rad = 0.0;           ///< rotation of the box's x axis from world x, radians
  double z_min_m = 0.0;           ///< bottom face height, metres
  double z_max_m = 1.0;           ///< top face height, metres
  int object = -1;                ///< index into World::objects
};

/// A vertical cylinder (axis parallel to z) with flat caps.
struct Cylinder {
  Vec2 center_xy = Vec2::Zero();  ///< axis position, metres, world frame
  double radius_m = 0.1;          ///< metres
  double z_min_m = 0.0;           ///< bottom cap height, metres
  double z_max_m = 1.0;           ///< top cap height, metres
  int object = -1;                ///< index into World::objects
};

/// A simple polygon (not self-intersecting, either winding) extruded from z_min_m to z_max_m.
struct Prism {
  std::vector<Vec2> polygon_xy;  ///< vertices in order, metres, world frame (>= 3, not closed)
  double z_min_m = 0.0;          ///< bottom cap height, metres
  double z_max_m = 1.0;          ///< top cap height, metres
  int object = -1;               ///< index into World::objects
};

/// How a person walks its waypoints.
enum class WalkMode {
  kLoop,      ///< w0 -> w1 -> ... -> wn -> w0 -> ... (a closed tour)
  kPingPong,  ///< w0 -> ... -> wn -> ... -> w0 -> ... (back and forth)
  kOnce,      ///< w0 -> ... -> wn, then stands at wn
};

/// A person: a vertical cylinder on the floor walking its waypoints at constant speed.
struct Person {
  std::vector<Vec2> waypoints_xy;  ///< metres, world frame (>= 1; one waypoint = standing still)
  double speed_mps = 1.0;          ///< walking speed along the path, metres per second (>= 0)
  double radius_m = 0.25;          ///< body radius, metres
  double height_m = 1.75;          ///< body height, metres
  WalkMode mode = WalkMode::kLoop;
  double start_time_s = 0.0;       ///< log time (seconds) at which it is at waypoint 0 and starts
  /// > 0: the person waits at waypoint 0 until, at or after start_time_s, a robot's centre comes
  /// within this distance of them (metres), and sets off then (the closed loop sets start_time_s
  /// to that instant: sim::RunClosedLoop). 0: they set off at start_time_s whatever the robot does.
  double set_off_within_m = 0.0;
  int object = -1;                 ///< index into World::objects

  /// Position at log time t (before start_time_s: at waypoint 0). Pure function of t.
  Vec2 PositionAt(TimeNs t) const;
  /// Velocity at t, metres per second (zero when standing).
  Vec2 VelocityAt(TimeNs t) const;
  /// The body as a cylinder at time t.
  Cylinder BodyAt(TimeNs t) const;
};

/// A simulated world. Plain data: build it with the Add* helpers or LoadWorld.
struct World {
  bool floor = true;                   ///< the plane z = 0 is a surface rays hit
  std::optional<double> ceiling_z_m;   ///< a horizontal ceiling at this height, metres
  std::vector<ObjectInfo> objects;
  std::vector<Box> boxes;
  std::vector<Cylinder> cylinders;     ///< static cylinders (pillars, bins)
  std::vector<Prism> prisms;
  std::vector<Person> people;
  Pose2 start;                         ///< robot start (base_link in the world frame)
  Pose2 goal;                          ///< robot goal
  io::Rig rig;                         ///< the robot's sensors (log contract rig.yaml)

  /// Appends an ObjectInfo and returns its index; an empty name becomes "<kind>_<index>".
  int AddObject(ObjectKind kind, const std::string& name = "");
};

// ---- Building worlds --------------------------------------------------------------------

/// A straight wall from `from_xy` to `to_xy` (its centre line), as one box. Returns the object.
int AddWall(World& world, const Vec2& from_xy, const Vec2& to_xy, double thickness_m,
            double height_m, const std::string& name = "");
/// Adds the primitive as a new object of the given kind (its `object` field is overwritten).
int AddBox(World& world, Box box, const std::string& name = "", ObjectKind kind = ObjectKind::kBox);
int AddCylinder(World& world, Cylinder cylinder, const std::string& name = "");
int AddPrism(World& world, Prism prism, const std::string& name = "");
int AddPerson(World& world, Person person, const std::string& name = "");

/// A four-legged chair. Local frame: origin on the floor under the seat centre, x the direction
/// a seated person faces, the backrest on the -x edge. Legs are square posts at the seat corners
/// from the floor to the underside of the seat.
struct ChairSpec {
  Pose2 pose;                        ///< chair frame in the world (x, y metres; theta radians)
  double seat_width_m = 0.45;        ///< seat extent along local y, metres
  double seat_depth_m = 0.45;        ///< seat extent along local x, metres
  double seat_height_m = 0.45;       ///< height of the seat's top surface, metres
  double seat_thickness_m = 0.04;    ///< metres
  double leg_width_m = 0.035;        ///< side of the square legs, metres
  double backrest_height_m = 0.90;   ///< height of the backrest's top edge above the floor, metres
  double backrest_thickness_m = 0.03;///< metres
  void Validate() const;             ///< Error (kInvalidInput) naming the broken rule
};
/// Adds a chair (4 legs, seat, backrest: 6 boxes of one object). Returns the object index.
int AddChair(World& world, const ChairSpec& spec, const std::string& name = "");

/// A four-legged table. Local frame: origin on the floor under the top's centre.
struct TableSpec {
  Pose2 pose;                      ///< table frame in the world
  double length_m = 1.2;           ///< top extent along local x, metres
  double width_m = 0.8;            ///< top extent along local y, metres
  double height_m = 0.75;          ///< height of the top surface, metres
  double top_thickness_m = 0.04;   ///< metres
  double leg_width_m = 0.05;       ///< side of the square legs, metres
  double leg_inset_m = 0.05;       ///< distance from the top's edges to the legs' outer faces, metres
  void Validate() const;           ///< Error (kInvalidInput) naming the broken rule
};
/// Adds a table (4 legs and the top: 5 boxes of one object). Returns the object index.
int AddTable(World& world, const TableSpec& spec, const std::string& name = "");

/// Checks the whole world (sizes positive, z ranges ordered, polygons simple enough, people's
/// speeds >= 0, object indices valid); Error (kInvalidInput) naming the object and the rule.
void ValidateWorld(const World& world);

// ---- World files and maps -----------------------------------------------------------------

/// Reads a world YAML file (docs/world-format.md). Relative paths inside (rig file, map) are
/// relative to the file's folder. Errors (kInvalidInput) name the file and key.
World LoadWorld(const std::filesystem::path& yaml_path);
/// Parses world YAML text; `origin` names it in messages, `base_dir` resolves relative paths.
World ParseWorld(const std::string& yaml_text, const std::string& origin,
                 const std::filesystem::path& base_dir);

struct MapWorldOptions {
  double obstacle_height_m = 2.0;  ///< occupied cells become boxes from the floor to this height, metres
  int occupied_min_percent = 65;   ///< a cell with occupancy >= this (0..100) is an obstacle; unknown (-1) is not
  void Validate() const;
};
/// Adds the occupied cells of a map_server grid to `world` as boxes (one object per run of
/// consecutive occupied cells in a grid row, kind kMapCell; the boxes cover the cells exactly).
/// The map frame is the world frame. Returns the number of boxes added.
size_t AddMapObstacles(World& world, const io::OccupancyGrid& grid, const MapWorldOptions& options = {});
/// A world of just the floor and the map's obstacles (empty rig, start = goal = origin).
World WorldFromMap(const io::OccupancyGrid& grid, const MapWorldOptions& options = {});
/// WorldFromMap(io::ReadMap(map_yaml)).
World WorldFromMapFile(const std::filesystem::path& map_yaml, const MapWorldOptions& options = {});

/// Rasterises the world's obstacles into an occupancy grid (a static map for the costmap):
/// a cell is occupied (100) when the footprint of a primitive overlapping [z_min_m, z_max_m]
/// covers the cell's centre, else free (0).
struct RasterizeOptions {
  double resolution_m = 0.05;          ///< metres per cell
  double z_min_m = 0.01;               ///< obstacles must reach above this height, metres
  double z_max_m = 2.0;                ///< ... and start below this height, metres
  bool include_people = false;         ///< people at time t count as obstacles
  double margin_m = 0.5;               ///< border around the world's obstacles' extent, metres
  /// The largest grid rasterized (1e8 cells: 100 MB, 500 m x 500 m at 5 cm).
  static constexpr double kMaxCells = 1e8;
  void Validate() const;
};
/// The obstacles of the height band at time t as an occupancy grid (occupied or free) covering
/// their extent plus the margin. InputError when that grid would exceed RasterizeOptions::kMaxCells.
io::OccupancyGrid RasterizeWorld(const World& world, TimeNs t, const RasterizeOptions& options = {});

// ---- Ray casting (ground truth) ----------------------------------------------------------

enum class HitSurface { kNone, kFloor, kCeiling, kObject };

struct RayHit {
  double range_m = std::numeric_limits<double>::infinity();  ///< distance along the unit ray, metres
  HitSurface surface = HitSurface::kNone;
  int object = -1;                         ///< index into World::objects when surface == kObject
  Vec3 normal_world = Vec3::Zero();        ///< unit surface normal facing the ray origin
  bool hit() const { return surface != HitSurface::kNone; }
};

/// The first surface met by the ray origin_world + s * dir_world (dir need not be unit; range_m
/// is in metres along the normalised direction), for 0 < s <= max_range_m, at log time t (people
/// at their positions at t). Exact: closed-form intersections with every primitive, the floor and
/// the ceiling. A ray starting inside a primitive hits the primitive's far side. Cost: linear in
/// the number of primitives (use RenderDepth / RenderScan for whole images, which cull).
RayHit Raycast(const World& world, TimeNs t, const Vec3& origin_world, const Vec3& dir_world,
               double max_range_m);

}  // namespace fusion::sim
