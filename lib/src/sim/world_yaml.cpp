// World files (docs/world-format.md), read strictly through io::StrictMap.
#include <cmath>

#include "fusion/io/atomic.hpp"
#include "fusion/io/yaml.hpp"
#include "fusion/sim/sensors.hpp"
#include "fusion/sim/world.hpp"

namespace fusion::sim {
namespace {

using io::StrictMap;

std::string Where(const std::string& origin, const std::string& list, size_t i) {
  return origin + ": " + list + "[" + std::to_string(i) + "]";
}

Vec2 ReadXy(StrictMap& m, const std::string& key) {
  const auto v = m.Required<std::vector<double>>(key);
  if (v.size() != 2) throw InputError(m.WhereKey(key) + ": expected [x, y]");
  return {v[0], v[1]};
}

// [x, y, yaw_deg] -> Pose2 (radians inside).
Pose2 ReadPose(StrictMap& m, const std::string& key) {
  const auto v = m.Required<std::vector<double>>(key);
  if (v.size() != 3) throw InputError(m.WhereKey(key) + ": expected [x, y, yaw_deg]");
  return {v[0], v[1], WrapAngle(DegToRad(v[2]))};
}

// [z_min, z_max]
void ReadZ(StrictMap& m, const std::string& key, double& z0, double& z1) {
  const auto v = m.Required<std::vector<double>>(key);
  if (v.size() != 2 || !(v[1] > v[0])) throw InputError(m.WhereKey(key) + ": expected [z_min, z_max] with z_max > z_min");
  z0 = v[0];
  z1 = v[1];
}

std::vector<Vec2> ReadPoints(StrictMap& m, const std::string& key) {
  const YAML::Node node = m.Node(key);
  if (!node.IsSequence()) throw InputError(m.WhereKey(key) + ": expected a list of [x, y]");
  std::vector<Vec2> pts;
  for (size_t i = 0; i < node.size(); ++i) {
    const std::string where = m.WhereKey(key) + "[" + std::to_string(i) + "]";
    const auto v = io::As<std::vector<double>>(node[i], where);
    if (v.size() != 2) throw InputError(where + ": expected [x, y]");
    pts.emplace_back(v[0], v[1]);
  }
  return pts;
}

// Runs `f(StrictMap&, where)` for each mapping of the list `key`, then checks no key was left unread.
template <typename F>
void ForEach(StrictMap& top, const std::string& origin, const std::string& key, F f) {
  if (!top.Has(key)) return;
  const YAML::Node list = top.Node(key);
  if (!list.IsSequence()) throw InputError(top.WhereKey(key) + ": expected a list");
  for (size_t i = 0; i < list.size(); ++i) {
    const std::string where = Where(origin, key, i);
    StrictMap m(list[i], where);
    f(m, where);
    m.Finish();
  }
}

io::Rig ReadWorldRig(StrictMap& top, const std::filesystem::path& base_dir) {
  const YAML::Node node = top.Node("rig");
  if (node.IsScalar()) {
    const std::string value = node.as<std::string>();
    if (value == "paper_robot") return PaperRobotRig();
    const std::filesystem::path p = base_dir / value;  // an absolute value replaces base_dir
    return io::ReadRig(p);
  }
  if (node.IsMap()) {
    YAML::Emitter e;
    e << node;
    return io::ParseRig(e.c_str(), top.WhereKey("rig"));
  }
  throw InputError(top.WhereKey("rig") + ": expected 'paper_robot', a rig file name or a rig mapping");
}

}  // namespace

World ParseWorld(const std::string& yaml_text, const std::string& origin, const std::filesystem::path& base_dir) {
  const YAML::Node root = io::LoadYamlString(yaml_text, origin);
  StrictMap top(root, origin);
  World world;
  world.floor = top.Get<bool>("floor", true);
  if (top.Has("ceiling")) {
    world.ceiling_z_m = top.Required<double>("ceiling");
    if (!(*world.ceiling_z_m > 0.0)) throw InputError(top.WhereKey("ceiling") + ": must be above the floor (> 0)");
  }
  if (top.Has("start")) world.start = ReadPose(top, "start");
  if (top.Has("goal")) world.goal = ReadPose(top, "goal");
  if (top.Has("rig")) world.rig = ReadWorldRig(top, base_dir);

  if (top.Has("map")) {
    StrictMap m = top.Map("map");
    const std::string file = m.Required<std::string>("yaml");
    MapWorldOptions options;
    options.obstacle_height_m = m.Get<double>("obstacle_height", options.obstacle_height_m);
    options.occupied_min_percent = m.Get<int>("occupied_min_percent", options.occupied_min_percent);
    m.Finish();
    try {
      options.Validate();
    } catch (const Error& e) {
      throw InputError(top.WhereKey("map") + ": " + e.what());
    }
    const std::filesystem::path p = base_dir / file;  // an absolute file replaces base_dir
    AddMapObstacles(world, io::ReadMap(p), options);
  }

  ForEach(top, origin, "walls", [&](StrictMap& m, const std::string&) {
    const Vec2 from = ReadXy(m, "from"), to = ReadXy(m, "to");
    const double thickness = m.Get<double>("thickness", 0.1);
    const double height = m.Get<double>("height", 2.5);
    const std::string name = m.Get<std::string>("name", "");
    if (!((to - from).norm() > 0.0)) throw InputError(m.WhereKey("to") + ": a wall needs two distinct ends");
    AddWall(world, from, to, thickness, height, name);
  });
  ForEach(top, origin, "boxes", [&](StrictMap& m, const std::string&) {
    Box b;
    b.center_xy = ReadXy(m, "center");
    b.size_xy = ReadXy(m, "size");
    b.yaw_rad = DegToRad(m.Get<double>("yaw_deg", 0.0));
    ReadZ(m, "z", b.z_min_m, b.z_max_m);
    AddBox(world, b, m.Get<std::string>("name", ""));
  });
  ForEach(top, origin, "cylinders", [&](StrictMap& m, const std::string&) {
    Cylinder c;
    c.center_xy = ReadXy(m, "center");
    c.radius_m = m.Required<double>("radius");
    ReadZ(m, "z", c.z_min_m, c.z_max_m);
    AddCylinder(world, c, m.Get<std::string>("name", ""));
  });
  ForEach(top, origin, "polygons", [&](StrictMap& m, const std::string&) {
    Prism p;
    p.polygon_xy = ReadPoints(m, "points");
    ReadZ(m, "z", p.z_min_m, p.z_max_m);
    AddPrism(world, p, m.Get<std::string>("name", ""));
  });
  ForEach(top, origin, "chairs", [&](StrictMap& m, const std::string& where) {
    ChairSpec c;
    c.pose = ReadPose(m, "pose");
    c.seat_width_m = m.Get<double>("seat_width", c.seat_width_m);
    c.seat_depth_m = m.Get<double>("seat_depth", c.seat_depth_m);
    c.seat_height_m = m.Get<double>("seat_height", c.seat_height_m);
    c.seat_thickness_m = m.Get<double>("seat_thickness", c.seat_thickness_m);
    c.leg_width_m = m.Get<double>("leg_width", c.leg_width_m);
    c.backrest_height_m = m.Get<double>("backrest_height", c.backrest_height_m);
    c.backrest_thickness_m = m.Get<double>("backrest_thickness", c.backrest_thickness_m);
    try {
      c.Validate();
    } catch (const Error& e) {
      throw InputError(where + ": " + e.what());
    }
    AddChair(world, c, m.Get<std::string>("name", ""));
  });
  ForEach(top, origin, "tables", [&](StrictMap& m, const std::string& where) {
    TableSpec t;
    t.pose = ReadPose(m, "pose");
    t.length_m = m.Get<double>("length", t.length_m);
    t.width_m = m.Get<double>("width", t.width_m);
    t.height_m = m.Get<double>("height", t.height_m);
    t.top_thickness_m = m.Get<double>("top_thickness", t.top_thickness_m);
    t.leg_width_m = m.Get<double>("leg_width", t.leg_width_m);
    t.leg_inset_m = m.Get<double>("leg_inset", t.leg_inset_m);
    try {
      t.Validate();
    } catch (const Error& e) {
      throw InputError(where + ": " + e.what());
    }
    AddTable(world, t, m.Get<std::string>("name", ""));
  });
  ForEach(top, origin, "people", [&](StrictMap& m, const std::string&) {
    Person p;
    p.waypoints_xy = ReadPoints(m, "waypoints");
    p.speed_mps = m.Get<double>("speed", p.speed_mps);
    p.radius_m = m.Get<double>("radius", p.radius_m);
    p.height_m = m.Get<double>("height", p.height_m);
    p.start_time_s = m.Get<double>("start_time", p.start_time_s);
    p.set_off_within_m = m.Get<double>("set_off_within", p.set_off_within_m);
    const std::string mode = m.Get<std::string>("mode", "loop");
    if (mode == "loop") {
      p.mode = WalkMode::kLoop;
    } else if (mode == "pingpong") {
      p.mode = WalkMode::kPingPong;
    } else if (mode == "once") {
      p.mode = WalkMode::kOnce;
    } else {
      throw InputError(m.WhereKey("mode") + ": expected loop, pingpong or once, got '" + mode + "'");
    }
    AddPerson(world, p, m.Get<std::string>("name", ""));
  });
  top.Finish();
  try {
    ValidateWorld(world);
  } catch (const Error& e) {
    throw InputError(origin + ": " + e.what());
  }
  return world;
}

World LoadWorld(const std::filesystem::path& yaml_path) {
  return ParseWorld(io::ReadTextFile(yaml_path), yaml_path.string(), yaml_path.parent_path());
}

}  // namespace fusion::sim
