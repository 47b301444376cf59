#include "fusion/experiments/scenario.hpp"

#include <random>

#include "fusion/experiments/closed_loop.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/yaml.hpp"

namespace fusion::sim {
namespace {

// The random lists and the key each perturbs.
struct RandomList {
  const char* list;
  const char* pose_key;  // "pose" ([x, y, yaw_deg]), "center" ([x, y] + optional yaw_deg), "waypoints"
};
constexpr RandomList kRandomLists[] = {
    {"chairs", "pose"}, {"tables", "pose"}, {"boxes", "center"}, {"cylinders", "center"}, {"people", "waypoints"}};

double Uniform(std::mt19937_64& rng, double half_width) {
  if (half_width <= 0.0) return 0.0;
  return std::uniform_real_distribution<double>(-half_width, half_width)(rng);
}

std::vector<double> Numbers(const YAML::Node& node, const std::string& where, size_t min_n, size_t max_n) {
  const auto v = io::As<std::vector<double>>(node, where);
  if (v.size() < min_n || v.size() > max_n)
    throw InputError(where + ": expected " + std::to_string(min_n) + (min_n == max_n ? "" : ".." + std::to_string(max_n)) +
                     " numbers");
  return v;
}

// A number or a [lo, hi] range drawn uniformly.
double NumberOrRange(const YAML::Node& node, const std::string& where, std::mt19937_64& rng) {
  if (node.IsScalar()) return io::As<double>(node, where);
  const auto v = Numbers(node, where, 2, 2);
  if (!(v[1] >= v[0])) throw InputError(where + ": expected [lo, hi] with hi >= lo");
  return v[0] + std::uniform_real_distribution<double>(0.0, 1.0)(rng) * (v[1] - v[0]);
}

YAML::Node Perturb(const YAML::Node& entry, const RandomList& kind, const std::string& where, std::mt19937_64& rng) {
  if (!entry.IsMap()) throw InputError(where + ": expected a mapping");
  YAML::Node out = YAML::Clone(entry);
  std::vector<double> jitter = {0.0, 0.0, 0.0};
  if (entry["jitter"]) {
    const auto j = Numbers(entry["jitter"], where + ".jitter", 2, 3);
    for (size_t i = 0; i < j.size(); ++i) {
      if (!(j[i] >= 0.0)) throw InputError(where + ".jitter: half-widths must be >= 0");
      jitter[i] = j[i];
    }
    out.remove("jitter");
  }
  // Draw all three in a fixed order whatever the kind, so adding a key never shifts later draws.
  const double dx = Uniform(rng, jitter[0]), dy = Uniform(rng, jitter[1]), dyaw = Uniform(rng, jitter[2]);
  const std::string key = kind.pose_key;
  if (!entry[key]) throw InputError(where + ": required key '" + key + "' is missing");
  if (key == "pose") {
    auto p = Numbers(entry[key], where + "." + key, 3, 3);
    out[key] = std::vector<double>{p[0] + dx, p[1] + dy, p[2] + dyaw};
  } else if (key == "center") {
    auto c = Numbers(entry[key], where + "." + key, 2, 2);
    out[key] = std::vector<double>{c[0] + dx, c[1] + dy};
    if (std::string(kind.list) == "boxes") {
      const double yaw = entry["yaw_deg"] ? io::As<double>(entry["yaw_deg"], where + ".yaw_deg") : 0.0;
      out["yaw_deg"] = yaw + dyaw;
    } else if (jitter[2] != 0.0) {
      throw InputError(where + ".jitter: a cylinder has no yaw to jitter");
    }
  } else {  // waypoints
    const YAML::Node wps = entry[key];
    if (!wps.IsSequence()) throw InputError(where + ".waypoints: expected a list of [x, y]");
    YAML::Node moved(YAML::NodeType::Sequence);
    for (size_t i = 0; i < wps.size(); ++i) {
      const auto w = Numbers(wps[i], where + ".waypoints[" + std::to_string(i) + "]", 2, 2);
      moved.push_back(std::vector<double>{w[0] + dx, w[1] + dy});
    }
    out[key] = moved;
    if (jitter[2] != 0.0) throw InputError(where + ".jitter: a person's walk has no yaw to jitter");
    for (const char* k : {"start_time", "speed", "set_off_within"})
      if (entry[k]) out[k] = NumberOrRange(entry[k], where + "." + k, rng);
  }
  return out;
}

}  // namespace

StaticMapPolicy ParseStaticMapPolicy(const std::string& text, const std::string& where) {
  if (text == "none") return StaticMapPolicy::kNone;
  if (text == "walls") return StaticMapPolicy::kWalls;
  if (text == "all") return StaticMapPolicy::kAll;
  throw InputError(where + ": expected none, walls or all, got '" + text + "'");
}

std::string ToString(StaticMapPolicy policy) {
  switch (policy) {
    case StaticMapPolicy::kNone: return "none";
    case StaticMapPolicy::kWalls: return "walls";
    case StaticMapPolicy::kAll: return "all";
  }
  return "?";
}

Scenario ParseScenario(const std::string& yaml_text, const std::string& origin, const std::filesystem::path& base_dir,
                       std::uint64_t seed) {
  const YAML::Node root = io::LoadYamlString(yaml_text, origin);
  Scenario sc;
  sc.seed = seed;
  if (!root.IsMap() || !root["scenario"]) {
    // A plain world file.
    sc.world = ParseWorld(yaml_text, origin, base_dir);
    sc.name = std::filesystem::path(origin).stem().string();
    return sc;
  }
  io::StrictMap top(root, origin);
  sc.name = top.Required<std::string>("scenario");
  sc.description = top.Get<std::string>("description", "");
  sc.timeout_s = top.Get<double>("timeout_s", sc.timeout_s);
  if (!(sc.timeout_s > 0.0 && sc.timeout_s <= ClosedLoopOptions::kMaxTimeoutS))
    throw InputError(top.WhereKey("timeout_s") + ": must be in (0, 3600] s");
  if (top.Has("robot")) {
    io::StrictMap robot = top.Map("robot");
    sc.robot_radius_m = robot.Optional<double>("radius");
    sc.robot_height_m = robot.Optional<double>("height");
    robot.Finish();
    // As fusion-sim's --robot-radius and --robot-height.
    const auto length = [](const std::optional<double>& v) { return !v || (*v > 0.0 && *v <= 10.0); };
    if (!length(sc.robot_radius_m)) throw InputError(top.WhereKey("robot") + ".radius: must be in (0, 10] m");
    if (!length(sc.robot_height_m)) throw InputError(top.WhereKey("robot") + ".height: must be in (0, 10] m");
  }
  if (top.Has("static_map"))
    sc.static_map = ParseStaticMapPolicy(top.Required<std::string>("static_map"), top.WhereKey("static_map"));

  YAML::Node world = YAML::Clone(top.Node("world"));
  if (!world.IsMap()) throw InputError(top.WhereKey("world") + ": expected a world mapping");
  if (top.Has("random")) {
    const YAML::Node random = top.Node("random");
    if (!random.IsMap()) throw InputError(top.WhereKey("random") + ": expected a mapping of lists");
    for (const auto& kv : random) {
      const std::string list = kv.first.as<std::string>();
      bool known = false;
      for (const RandomList& k : kRandomLists) known = known || list == k.list;
      if (!known) throw InputError(top.WhereKey("random") + "." + list + ": unknown key (expected chairs, tables, boxes, cylinders or people)");
    }
    std::mt19937_64 rng(seed);
    for (const RandomList& kind : kRandomLists) {
      const YAML::Node entries = random[kind.list];
      if (!entries) continue;
      const std::string where = top.WhereKey("random") + "." + kind.list;
      if (!entries.IsSequence()) throw InputError(where + ": expected a list");
      YAML::Node target = world[kind.list];
      if (!target) {
        target = YAML::Node(YAML::NodeType::Sequence);
      } else if (!target.IsSequence()) {
        throw InputError(top.WhereKey("world") + "." + kind.list + ": expected a list");
      }
      for (size_t i = 0; i < entries.size(); ++i) {
        target.push_back(Perturb(entries[i], kind, where + "[" + std::to_string(i) + "]", rng));
        sc.randomized = true;
      }
      world[kind.list] = target;
    }
  }
  top.Finish();
  YAML::Emitter e;
  e << world;
  sc.world = ParseWorld(e.c_str(), origin + ": world (seed " + std::to_string(seed) + ")", base_dir);
  return sc;
}

Scenario LoadScenario(const std::filesystem::path& path, std::uint64_t seed) {
  return ParseScenario(io::ReadTextFile(path), path.string(), path.parent_path(), seed);
}

}  // namespace fusion::sim
