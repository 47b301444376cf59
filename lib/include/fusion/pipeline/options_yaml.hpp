#pragma once
// The robot's configuration file, one YAML mapping for what the pipeline's planner and tracker
// take (fusion-sim --planner-config, the planner.yaml fusion-sim writes, fusion_node's nested
// parameters): the planner's sections `dwa`, `global`, `oscillation`, `navigator`
// (fusion/plan/options_yaml.hpp) and `tracking` (fusion/track/options_yaml.hpp). Every section and
// key is optional and overrides the default; anything else is an Error naming the file and key.
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <string>

#include "fusion/plan/navigator.hpp"
#include "fusion/track/tracker.hpp"

namespace fusion::pipeline {

struct RobotConfig {
  plan::NavigatorOptions navigator;
  track::TrackerOptions tracking;
};

/// Reads the mapping over `defaults` (a null node keeps them); each part validated.
RobotConfig RobotConfigFromYaml(const YAML::Node& root, const std::string& origin, const RobotConfig& defaults = {});
/// The same from a file.
RobotConfig ReadRobotConfig(const std::filesystem::path& path, const RobotConfig& defaults = {});
/// Every option as YAML in the layout above (RobotConfigFromYaml reads it back exactly).
std::string RobotConfigToYaml(const RobotConfig& config);

}  // namespace fusion::pipeline
