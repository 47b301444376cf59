#pragma once
// The tracker's options as YAML, read strictly (fusion::io::StrictMap), one field list for reading
// and writing (every key optional, overriding the default; unknown or misspelt keys, wrong types
// and broken rules are Errors naming the file and key). Layout, the struct's own names:
//
//   detection: {cluster_gap_m, min_segment_points, max_segment_length_m, wall_min_length_m,
//               wall_max_thickness_ratio, max_depth_to_width, depth_noise_m,
//               max_group_distance_m, min_radius_m, max_person_radius_m}
//   accel_density, measurement_sigma_m, initial_speed_sigma_mps, gate_chi2,
//   max_association_distance_m, min_birth_separation_m, confirm_hits, confirm_window,
//   max_coast_tentative_s, max_coast_confirmed_s, max_coast_unseen_s, max_position_sigma_m,
//   merge_distance_m, merge_speed_difference_mps, moving_on_speed_mps, moving_off_speed_mps,
//   moving_window_s, moving_min_age_s, moving_on_duration_s, moving_max_hit_gap_s, max_radius_jump_m,
//   moving_min_displacement_m,
//   early_min_displacement_m, maybe_moving_coast_s, persistence_cell_m, persistence_rise_s,
//   persistence_decay_s, persistent_level, max_persistent_fraction, radius_smoothing
//
// The robot's configuration files hold it as their `tracking:` section (fusion-sim
// --planner-config, fusion_node's ~tracking/... parameters; see fusion/pipeline/options_yaml.hpp).
#include <string>

#include "fusion/io/yaml.hpp"
#include "fusion/track/tracker.hpp"

namespace fusion::track {

/// Reads the mapping over `defaults`; the result is validated, a broken rule named as
/// "<where>: tracking.<key> ...".
TrackerOptions ReadTrackerOptions(io::StrictMap map, const TrackerOptions& defaults = {});
/// Every option as YAML in the layout above, each line indented by `indent` spaces
/// (ReadTrackerOptions reads it back exactly).
std::string TrackerOptionsToYaml(const TrackerOptions& options, int indent = 0);

}  // namespace fusion::track
