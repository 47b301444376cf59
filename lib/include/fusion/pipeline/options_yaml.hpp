#pragma once
// The robot's configuration file, one YAML mapping for everything the robot's pipeline takes
// (fusion-sim --planner-config, the planner.yaml fusion-sim writes, fusion-plan / fusion-project
// --config, fusion_node's nested parameters): the planner's sections `dwa`, `global`,
// `oscillation`, `navigator` (fusion/plan/options_yaml.hpp), `tracking`
// (fusion/track/options_yaml.hpp), and the pipeline's own: `pipeline` (PipelineOptions: max_age_s,
// cloud_stride_px, local_window_m, track_people, moving_clear_margin_m), `projection`
// (project::ProjectionOptions), `costmap` (costmap::LayeredCostmapOptions: resolution_m,
// static_occupied_percent, window_m, `lidar` and `camera` with their `update` log-odds) and
// `distance` (costmap::DistanceFieldOptions). Keys are the fields' names, units in the names;
// defaults and meanings are the structs' (their headers). Every section and key is optional and
// overrides the default; anything else is an Error naming the file and key, and a broken rule
// names the file and section ("planner.yaml: costmap: ...").
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <string>

#include "fusion/pipeline/robot_pipeline.hpp"
#include "fusion/plan/navigator.hpp"
#include "fusion/track/tracker.hpp"

namespace fusion::pipeline {

/// What the file holds: the pipeline's options (background_replan is the caller's, not the file's).
using RobotConfig = PipelineOptions;

/// Reads the mapping over `defaults` (a null node keeps them); each part validated.
RobotConfig RobotConfigFromYaml(const YAML::Node& root, const std::string& origin, const RobotConfig& defaults = {});
/// The same from a file.
RobotConfig ReadRobotConfig(const std::filesystem::path& path, const RobotConfig& defaults = {});
/// Every option as YAML in the layout above (RobotConfigFromYaml reads it back exactly).
std::string RobotConfigToYaml(const RobotConfig& config);

}  // namespace fusion::pipeline
