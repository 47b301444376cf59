#include "fusion/pipeline/options_yaml.hpp"

#include <optional>

#include "fusion/io/yaml.hpp"
#include "fusion/plan/options_yaml.hpp"
#include "fusion/track/options_yaml.hpp"

namespace fusion::pipeline {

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
  m.Finish();
  if (planner.size() > 0) c.navigator = plan::NavigatorOptionsFromYaml(planner, origin, c.navigator);
  if (tracking) c.tracking = track::ReadTrackerOptions(*tracking, c.tracking);
  return c;
}

RobotConfig ReadRobotConfig(const std::filesystem::path& path, const RobotConfig& defaults) {
  return RobotConfigFromYaml(io::LoadYamlFile(path), path.string(), defaults);
}

std::string RobotConfigToYaml(const RobotConfig& c) {
  return plan::NavigatorOptionsToYaml(c.navigator) + "tracking:\n" + track::TrackerOptionsToYaml(c.tracking, 2);
}

}  // namespace fusion::pipeline
