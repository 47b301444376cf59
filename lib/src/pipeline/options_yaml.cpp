#include "fusion/pipeline/options_yaml.hpp"

#include <iomanip>
#include <optional>
#include <sstream>
#include <type_traits>

#include "fusion/io/yaml.hpp"
#include "fusion/plan/options_yaml.hpp"
#include "fusion/track/options_yaml.hpp"

namespace fusion::pipeline {
namespace {

// The one list of each section's keys: f(key, field) for every field the file may set.
template <typename O, typename F>
void PipelineFields(O& o, F&& f) {
  f("max_age_s", o.max_age_s);
  f("cloud_stride_px", o.cloud_stride_px);
  f("local_window_m", o.local_window_m);
  f("track_people", o.track_people);
  f("moving_clear_margin_m", o.moving_clear_margin_m);
}
template <typename O, typename F>
void ProjectionFields(O& o, F&& f) {
  f("min_height_m", o.min_height_m);
  f("max_height_m", o.max_height_m);
  f("range_min_m", o.range_min_m);
  f("range_max_m", o.range_max_m);
  f("min_support_px", o.min_support_px);
  f("edge_jump_ratio", o.edge_jump_ratio);
  f("edge_jump_min_m", o.edge_jump_min_m);
}
template <typename O, typename F>
void UpdateFields(O& o, F&& f) {
  f("hit_log_odds", o.hit_log_odds);
  f("miss_log_odds", o.miss_log_odds);
  f("min_log_odds", o.min_log_odds);
  f("max_log_odds", o.max_log_odds);
}
template <typename O, typename F>
void CostmapFields(O& o, F&& f) {
  f("resolution_m", o.resolution_m);
  f("static_occupied_percent", o.static_occupied_percent);
  f("window_m", o.window_m);
}
template <typename O, typename F>
void LidarFields(O& o, F&& f) {
  f("no_return_clear_range_m", o.no_return_clear_range_m);
  f("max_mark_range_m", o.max_mark_range_m);
}
template <typename O, typename F>
void CameraFields(O& o, F&& f) {
  f("min_obstacle_height_m", o.min_obstacle_height_m);
  f("max_obstacle_height_m", o.max_obstacle_height_m);
  f("max_mark_range_m", o.max_mark_range_m);
  f("max_clear_range_m", o.max_clear_range_m);
  f("clear_bin_rad", o.clear_bin_rad);
  f("min_mark_points", o.min_mark_points);
}
template <typename O, typename F>
void DistanceFields(O& o, F&& f) {
  f("unknown_is_obstacle", o.unknown_is_obstacle);
  f("max_distance_m", o.max_distance_m);
}

auto Reader(io::StrictMap& m) {
  return [&m](const char* key, auto& field) { field = m.Get(key, field); };
}

// A section's rule broken ("camera.max_clear_range_m must be ..."): the file and the rule.
template <typename Fn>
void ValidateIn(const io::StrictMap& m, const std::string& section, Fn&& validate) {
  try {
    validate();
  } catch (const Error& e) {
    throw InputError(m.File() + ": " + section + ": " + e.what());
  }
}

// A sensor layer's section: its own keys (`fields`) and its `update` log-odds.
template <typename Layer, typename Fields>
void ReadLayer(io::StrictMap m, Layer& layer, Fields&& fields) {
  fields(layer, Reader(m));
  if (m.Has("update")) {
    io::StrictMap u = m.Map("update");
    UpdateFields(layer.update, Reader(u));
    u.Finish();
  }
  m.Finish();
}

void ReadCostmap(io::StrictMap m, costmap::LayeredCostmapOptions& o) {
  CostmapFields(o, Reader(m));
  if (m.Has("lidar")) ReadLayer(m.Map("lidar"), o.lidar, [](auto& l, auto&& f) { LidarFields(l, f); });
  if (m.Has("camera")) ReadLayer(m.Map("camera"), o.camera, [](auto& c, auto&& f) { CameraFields(c, f); });
  m.Finish();
  ValidateIn(m, "costmap", [&] { o.Validate(); });
}

template <typename T>
std::string Text(const T& v) {
  std::ostringstream s;
  s << std::setprecision(17);
  if constexpr (std::is_same_v<T, bool>) {
    s << (v ? "true" : "false");
  } else {
    s << v;
  }
  return s.str();
}

auto Writer(std::ostringstream& s, const std::string& pad) {
  return [&s, pad](const char* key, const auto& v) { s << pad << key << ": " << Text(v) << "\n"; };
}

}  // namespace

RobotConfig RobotConfigFromYaml(const YAML::Node& root, const std::string& origin, const RobotConfig& defaults) {
  RobotConfig c = defaults;
  if (!root || root.IsNull()) return c;
  if (!root.IsMap()) throw InputError(origin + ": the robot's options must be a YAML mapping");
  io::StrictMap m(root, origin);
  // The planner's sections go to its reader as one mapping (its nodes keep their lines).
  YAML::Node planner(YAML::NodeType::Map);
  for (const char* section : {"dwa", "global", "oscillation", "navigator"})
    if (m.Has(section)) planner[section] = m.Node(section);
  std::optional<io::StrictMap> tracking;
  if (m.Has("tracking")) tracking.emplace(m.Map("tracking"));
  // A flat section: its keys, then its own rule (the pipeline's rules are checked at the end).
  auto section = [&m](const char* key, auto& o, auto&& fields, auto&& validate) {
    if (!m.Has(key)) return;
    io::StrictMap s = m.Map(key);
    fields(o, Reader(s));
    s.Finish();
    ValidateIn(s, key, validate);
  };
  section(
      "pipeline", c, [](auto& o, auto&& f) { PipelineFields(o, f); }, [] {});
  section(
      "projection", c.projection, [](auto& o, auto&& f) { ProjectionFields(o, f); },
      [&] { c.projection.Validate(); });
  if (m.Has("costmap")) ReadCostmap(m.Map("costmap"), c.costmap);
  section(
      "distance", c.distance, [](auto& o, auto&& f) { DistanceFields(o, f); },
      [&] { c.distance.Validate(); });
  m.Finish();
  if (planner.size() > 0) c.navigator = plan::NavigatorOptionsFromYaml(planner, origin, c.navigator);
  if (tracking) c.tracking = track::ReadTrackerOptions(*tracking, c.tracking);
  // The pipeline's own rules (e.g. pipeline.cloud_stride_px in 1..64), named by the file.
  ValidateIn(m, "pipeline", [&] { c.Validate(); });
  return c;
}

RobotConfig ReadRobotConfig(const std::filesystem::path& path, const RobotConfig& defaults) {
  return RobotConfigFromYaml(io::LoadYamlFile(path), path.string(), defaults);
}

std::string RobotConfigToYaml(const RobotConfig& p) {
  std::ostringstream s;
  s << "pipeline:\n";
  PipelineFields(p, Writer(s, "  "));
  s << "projection:\n";
  ProjectionFields(p.projection, Writer(s, "  "));
  s << "costmap:\n";
  CostmapFields(p.costmap, Writer(s, "  "));
  s << "  lidar:\n";
  LidarFields(p.costmap.lidar, Writer(s, "    "));
  s << "    update:\n";
  UpdateFields(p.costmap.lidar.update, Writer(s, "      "));
  s << "  camera:\n";
  CameraFields(p.costmap.camera, Writer(s, "    "));
  s << "    update:\n";
  UpdateFields(p.costmap.camera.update, Writer(s, "      "));
  s << "distance:\n";
  DistanceFields(p.distance, Writer(s, "  "));
  return plan::NavigatorOptionsToYaml(p.navigator) + "tracking:\n" +
         track::TrackerOptionsToYaml(p.tracking, 2) + s.str();
}

}  // namespace fusion::pipeline
