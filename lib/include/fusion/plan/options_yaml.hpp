#pragma once
// The planner's options as YAML, read strictly (fusion::io::StrictMap): every key is optional and
// overrides the default; an unknown or misspelt key, a wrong type or a broken rule is an Error
// (kInvalidInput) naming the file and key. Layout (every section optional):
//
//   dwa:         {v_min_mps, v_max_mps, omega_max_radps, accel_v_mps2, accel_omega_radps2,
//                 brake_v_mps2, brake_omega_radps2, control_period_s, v_samples, omega_samples,
//                 horizon_s, sim_step_s, integration: euler|exact_arc, alpha, beta, gamma, r_m,
//                 contact_margin_m, brake_after_control_period,
//                 normalization: fixed|window,
//                 footprint: {radius_m: 0.2} | {polygon: [[x, y], ...]},
//                 prediction: {enabled, k_sigma, max_inflation_m, process_noise_m2ps3,
//                              personal_space_m, horizon_s, ttc_weight, evasion_v_min_mps}}
//   global:      {wall_cost_weight, wall_cost_decay_m, escape_radius_m, unknown_cost_weight,
//                 crossing_cost_weight, crossing_horizon_s} (its radius and clearance
//                 margin are the DWA's footprint and contact_margin_m: one clearance rule)
//   oscillation: {max_flips, min_omega_radps, reset_distance_m}
//   navigator:   {lookahead_m, replan_period_s, xy_goal_tolerance_m, yaw_goal_tolerance_rad, ...
//                 every other field of NavigatorOptions by its name}
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <string>

#include "fusion/plan/navigator.hpp"

namespace fusion::plan {

/// Reads a YAML file over `defaults`; the result is validated.
NavigatorOptions ReadNavigatorOptions(const std::filesystem::path& path, const NavigatorOptions& defaults = {});
/// The same from text; `origin` names it in messages.
NavigatorOptions ParseNavigatorOptions(const std::string& yaml_text, const std::string& origin,
                                       const NavigatorOptions& defaults = {});
/// The same from a parsed mapping (a null node keeps every default); `origin` names it.
NavigatorOptions NavigatorOptionsFromYaml(const YAML::Node& root, const std::string& origin,
                                          const NavigatorOptions& defaults = {});
/// All options as YAML in the layout above (ParseNavigatorOptions reads it back exactly).
std::string NavigatorOptionsToYaml(const NavigatorOptions& options);

}  // namespace fusion::plan
