#include "fusion/track/options_yaml.hpp"

#include <iomanip>
#include <sstream>

namespace fusion::track {
namespace {

// The one list of the options' names: f(key, field) for every field of the detection section,
// then g(key, field) for every field of the tracker itself.
template <typename O, typename F>
void DetectionFields(O& d, F&& f) {
  f("cluster_gap_m", d.cluster_gap_m);
  f("min_segment_points", d.min_segment_points);
  f("max_segment_length_m", d.max_segment_length_m);
  f("wall_min_length_m", d.wall_min_length_m);
  f("wall_max_thickness_ratio", d.wall_max_thickness_ratio);
  f("max_depth_to_width", d.max_depth_to_width);
  f("depth_noise_m", d.depth_noise_m);
  f("max_group_distance_m", d.max_group_distance_m);
  f("min_radius_m", d.min_radius_m);
  f("max_person_radius_m", d.max_person_radius_m);
}

template <typename O, typename F>
void TrackerFields(O& o, F&& f) {
  f("accel_density", o.accel_density);
  f("measurement_sigma_m", o.measurement_sigma_m);
  f("initial_speed_sigma_mps", o.initial_speed_sigma_mps);
  f("gate_chi2", o.gate_chi2);
  f("max_association_distance_m", o.max_association_distance_m);
  f("min_birth_separation_m", o.min_birth_separation_m);
  f("confirm_hits", o.confirm_hits);
  f("confirm_window", o.confirm_window);
  f("max_coast_tentative_s", o.max_coast_tentative_s);
  f("max_coast_confirmed_s", o.max_coast_confirmed_s);
  f("max_coast_unseen_s", o.max_coast_unseen_s);
  f("max_position_sigma_m", o.max_position_sigma_m);
  f("merge_distance_m", o.merge_distance_m);
  f("merge_speed_difference_mps", o.merge_speed_difference_mps);
  f("moving_on_speed_mps", o.moving_on_speed_mps);
  f("moving_off_speed_mps", o.moving_off_speed_mps);
  f("moving_window_s", o.moving_window_s);
  f("moving_min_age_s", o.moving_min_age_s);
  f("moving_on_duration_s", o.moving_on_duration_s);
  f("moving_max_hit_gap_s", o.moving_max_hit_gap_s);
  f("max_radius_jump_m", o.max_radius_jump_m);
  f("moving_min_displacement_m", o.moving_min_displacement_m);
  f("early_min_displacement_m", o.early_min_displacement_m);
  f("maybe_moving_coast_s", o.maybe_moving_coast_s);
  f("persistence_cell_m", o.persistence_cell_m);
  f("persistence_rise_s", o.persistence_rise_s);
  f("persistence_decay_s", o.persistence_decay_s);
  f("persistent_level", o.persistent_level);
  f("max_persistent_fraction", o.max_persistent_fraction);
  f("radius_smoothing", o.radius_smoothing);
}

}  // namespace

TrackerOptions ReadTrackerOptions(io::StrictMap m, const TrackerOptions& defaults) {
  TrackerOptions o = defaults;
  auto reader = [](io::StrictMap& map) {
    return [&map](const char* key, auto& field) { field = map.Get(key, field); };
  };
  if (m.Has("detection")) {
    io::StrictMap d = m.Map("detection");
    DetectionFields(o.detection, reader(d));
    d.Finish();
  }
  TrackerFields(o, reader(m));
  m.Finish();
  try {
    o.Validate();
  } catch (const Error& e) {
    // The rule names the field from the tracking section ("tracking.gate_chi2 must be ..."): the
    // file (the part of where() before the key path) and that.
    throw InputError(m.File() + ": " + e.what());
  }
  return o;
}

std::string TrackerOptionsToYaml(const TrackerOptions& o, int indent) {
  std::ostringstream s;
  s << std::setprecision(17);
  const std::string pad(static_cast<size_t>(std::max(indent, 0)), ' ');
  s << pad << "detection:\n";
  DetectionFields(o.detection, [&](const char* key, const auto& v) { s << pad << "  " << key << ": " << v << "\n"; });
  TrackerFields(o, [&](const char* key, const auto& v) { s << pad << key << ": " << v << "\n"; });
  return s.str();
}

}  // namespace fusion::track
