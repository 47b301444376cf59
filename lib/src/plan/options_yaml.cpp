#include "fusion/plan/options_yaml.hpp"

#include <iomanip>
#include <sstream>

#include "fusion/io/yaml.hpp"

namespace fusion::plan {
namespace {

template <typename T>
void Read(io::StrictMap& m, const std::string& key, T& field) {
  field = m.Get<T>(key, field);
}

void ReadFootprint(io::StrictMap m, Footprint& fp) {
  const bool has_radius = m.Has("radius_m"), has_polygon = m.Has("polygon");
  if (has_radius && has_polygon)
    throw InputError(m.WhereKey("polygon") + ": give radius_m or polygon, not both");
  if (has_radius) {
    fp.radius_m = m.Required<double>("radius_m");
    fp.polygon_base.clear();
  }
  if (has_polygon) {
    const auto vertices = m.Required<std::vector<std::vector<double>>>("polygon");
    fp.polygon_base.clear();
    for (size_t i = 0; i < vertices.size(); ++i) {
      if (vertices[i].size() != 2) {
        throw InputError(m.WhereKey("polygon") + ": vertex " + std::to_string(i) + " must be [x, y]");
      }
      fp.polygon_base.emplace_back(vertices[i][0], vertices[i][1]);
    }
  }
  m.Finish();
  try {
    fp.Validate();
  } catch (const Error& e) {
    throw InputError(m.where() + ": " + e.what());
  }
}

void ReadPrediction(io::StrictMap m, PredictionOptions& o) {
  Read(m, "enabled", o.enabled);
  Read(m, "k_sigma", o.k_sigma);
  Read(m, "max_inflation_m", o.max_inflation_m);
  Read(m, "process_noise_m2ps3", o.process_noise_m2ps3);
  Read(m, "personal_space_m", o.personal_space_m);
  Read(m, "horizon_s", o.horizon_s);
  Read(m, "ttc_weight", o.ttc_weight);
  Read(m, "near_m", o.near_m);
  Read(m, "evasion_v_min_mps", o.evasion_v_min_mps);
  Read(m, "oncoming_horizon_s", o.oncoming_horizon_s);
  Read(m, "oncoming_angle_rad", o.oncoming_angle_rad);
  m.Finish();
}

void ReadDwa(io::StrictMap m, DwaOptions& o) {
  Read(m, "v_min_mps", o.v_min_mps);
  Read(m, "v_max_mps", o.v_max_mps);
  Read(m, "omega_max_radps", o.omega_max_radps);
  Read(m, "accel_v_mps2", o.accel_v_mps2);
  Read(m, "accel_omega_radps2", o.accel_omega_radps2);
  Read(m, "brake_v_mps2", o.brake_v_mps2);
  Read(m, "brake_omega_radps2", o.brake_omega_radps2);
  Read(m, "control_period_s", o.control_period_s);
  Read(m, "v_samples", o.v_samples);
  Read(m, "omega_samples", o.omega_samples);
  Read(m, "horizon_s", o.horizon_s);
  Read(m, "sim_step_s", o.sim_step_s);
  if (auto s = m.Optional<std::string>("integration")) {
    if (*s == "euler") {
      o.integration = Integration::kEuler;
    } else if (*s == "exact_arc") {
      o.integration = Integration::kExactArc;
    } else {
      throw InputError(m.WhereKey("integration") + ": '" + *s + "' is not one of euler, exact_arc");
    }
  }
  Read(m, "alpha", o.alpha);
  Read(m, "beta", o.beta);
  Read(m, "gamma", o.gamma);
  Read(m, "r_m", o.r_m);
  Read(m, "contact_margin_m", o.contact_margin_m);
  Read(m, "brake_after_control_period", o.brake_after_control_period);
  if (auto s = m.Optional<std::string>("normalization")) {
    if (*s == "fixed") {
      o.normalization = Normalization::kFixed;
    } else if (*s == "window") {
      o.normalization = Normalization::kWindow;
    } else {
      throw InputError(m.WhereKey("normalization") + ": '" + *s + "' is not one of fixed, window");
    }
  }
  if (m.Has("footprint")) ReadFootprint(m.Map("footprint"), o.footprint);
  if (m.Has("prediction")) ReadPrediction(m.Map("prediction"), o.prediction);
  m.Finish();
}

void ReadGlobal(io::StrictMap m, GlobalPlannerOptions& o) {
  Read(m, "wall_cost_weight", o.wall_cost_weight);
  Read(m, "wall_cost_decay_m", o.wall_cost_decay_m);
  Read(m, "escape_radius_m", o.escape_radius_m);
  Read(m, "unknown_cost_weight", o.unknown_cost_weight);
  Read(m, "crossing_cost_weight", o.crossing_cost_weight);
  Read(m, "crossing_horizon_s", o.crossing_horizon_s);
  Read(m, "goal_tolerance_m", o.goal_tolerance_m);
  m.Finish();
}

void ReadOscillation(io::StrictMap m, OscillationOptions& o) {
  Read(m, "max_flips", o.max_flips);
  Read(m, "min_omega_radps", o.min_omega_radps);
  Read(m, "reset_distance_m", o.reset_distance_m);
  m.Finish();
}

void ReadNavigator(io::StrictMap m, NavigatorOptions& o) {
  Read(m, "lookahead_m", o.lookahead_m);
  Read(m, "replan_period_s", o.replan_period_s);
  Read(m, "xy_goal_tolerance_m", o.xy_goal_tolerance_m);
  Read(m, "yaw_goal_tolerance_rad", o.yaw_goal_tolerance_rad);
  Read(m, "goal_rotate_gain", o.goal_rotate_gain);
  Read(m, "stuck_timeout_s", o.stuck_timeout_s);
  Read(m, "progress_timeout_s", o.progress_timeout_s);
  Read(m, "progress_distance_m", o.progress_distance_m);
  Read(m, "stall_keepout_radius_m", o.stall_keepout_radius_m);
  Read(m, "max_keepouts", o.max_keepouts);
  Read(m, "max_recovery_attempts", o.max_recovery_attempts);
  Read(m, "recovery_reset_distance_m", o.recovery_reset_distance_m);
  Read(m, "recovery_omega_radps", o.recovery_omega_radps);
  Read(m, "recovery_yaw_tolerance_rad", o.recovery_yaw_tolerance_rad);
  Read(m, "recovery_rotate_timeout_s", o.recovery_rotate_timeout_s);
  Read(m, "free_space_range_m", o.free_space_range_m);
  Read(m, "backoff_speed_mps", o.backoff_speed_mps);
  Read(m, "backoff_distance_m", o.backoff_distance_m);
  Read(m, "backoff_timeout_s", o.backoff_timeout_s);
  Read(m, "failed_retry_period_s", o.failed_retry_period_s);
  Read(m, "failed_retry_distance_m", o.failed_retry_distance_m);
  Read(m, "failed_retry_new_cells", o.failed_retry_new_cells);
  m.Finish();
}

NavigatorOptions FromNode(const YAML::Node& root, const std::string& origin,
                          const NavigatorOptions& defaults) {
  NavigatorOptions o = defaults;
  if (root.IsNull()) return o;  // an empty file keeps every default
  if (!root.IsMap()) throw InputError(origin + ": the planner options must be a YAML mapping");
  io::StrictMap m(root, origin);
  if (m.Has("dwa")) ReadDwa(m.Map("dwa"), o.dwa);
  if (m.Has("global")) ReadGlobal(m.Map("global"), o.global);
  if (m.Has("oscillation")) ReadOscillation(m.Map("oscillation"), o.oscillation);
  if (m.Has("navigator")) ReadNavigator(m.Map("navigator"), o);
  m.Finish();
  try {
    o.Validate();
  } catch (const Error& e) {
    throw InputError(origin + ": " + e.what());
  }
  return o;
}

}  // namespace

NavigatorOptions NavigatorOptionsFromYaml(const YAML::Node& root, const std::string& origin,
                                          const NavigatorOptions& defaults) {
  return FromNode(root, origin, defaults);
}

NavigatorOptions ReadNavigatorOptions(const std::filesystem::path& path, const NavigatorOptions& defaults) {
  return FromNode(io::LoadYamlFile(path), path.string(), defaults);
}

NavigatorOptions ParseNavigatorOptions(const std::string& yaml_text, const std::string& origin,
                                       const NavigatorOptions& defaults) {
  return FromNode(io::LoadYamlString(yaml_text, origin), origin, defaults);
}

std::string NavigatorOptionsToYaml(const NavigatorOptions& o) {
  std::ostringstream s;
  s << std::setprecision(17);
  const DwaOptions& d = o.dwa;
  s << "dwa:\n"
    << "  v_min_mps: " << d.v_min_mps << "\n  v_max_mps: " << d.v_max_mps
    << "\n  omega_max_radps: " << d.omega_max_radps << "\n  accel_v_mps2: " << d.accel_v_mps2
    << "\n  accel_omega_radps2: " << d.accel_omega_radps2 << "\n  brake_v_mps2: " << d.brake_v_mps2
    << "\n  brake_omega_radps2: " << d.brake_omega_radps2 << "\n  control_period_s: " << d.control_period_s
    << "\n  v_samples: " << d.v_samples << "\n  omega_samples: " << d.omega_samples
    << "\n  horizon_s: " << d.horizon_s << "\n  sim_step_s: " << d.sim_step_s
    << "\n  integration: " << (d.integration == Integration::kEuler ? "euler" : "exact_arc")
    << "\n  alpha: " << d.alpha << "\n  beta: " << d.beta << "\n  gamma: " << d.gamma << "\n  r_m: " << d.r_m
    << "\n  contact_margin_m: " << d.contact_margin_m
    << "\n  brake_after_control_period: " << (d.brake_after_control_period ? "true" : "false")
    << "\n  normalization: " << (d.normalization == Normalization::kFixed ? "fixed" : "window")
    << "\n  footprint:\n";
  if (d.footprint.IsCircle()) {
    s << "    radius_m: " << d.footprint.radius_m << "\n";
  } else {
    s << "    polygon: [";
    for (size_t i = 0; i < d.footprint.polygon_base.size(); ++i) {
      s << (i ? ", " : "") << "[" << d.footprint.polygon_base[i].x() << ", "
        << d.footprint.polygon_base[i].y() << "]";
    }
    s << "]\n";
  }
  const PredictionOptions& p = d.prediction;
  s << "  prediction:\n    enabled: " << (p.enabled ? "true" : "false") << "\n    k_sigma: " << p.k_sigma
    << "\n    max_inflation_m: " << p.max_inflation_m
    << "\n    process_noise_m2ps3: " << p.process_noise_m2ps3
    << "\n    personal_space_m: " << p.personal_space_m << "\n    horizon_s: " << p.horizon_s
    << "\n    ttc_weight: " << p.ttc_weight << "\n    near_m: " << p.near_m
    << "\n    evasion_v_min_mps: " << p.evasion_v_min_mps
    << "\n    oncoming_horizon_s: " << p.oncoming_horizon_s
    << "\n    oncoming_angle_rad: " << p.oncoming_angle_rad << "\n";
  s << "global:\n  wall_cost_weight: " << o.global.wall_cost_weight
    << "\n  wall_cost_decay_m: " << o.global.wall_cost_decay_m
    << "\n  escape_radius_m: " << o.global.escape_radius_m
    << "\n  unknown_cost_weight: " << o.global.unknown_cost_weight
    << "\n  crossing_cost_weight: " << o.global.crossing_cost_weight
    << "\n  crossing_horizon_s: " << o.global.crossing_horizon_s
    << "\n  goal_tolerance_m: " << o.global.goal_tolerance_m << "\n";
  s << "oscillation:\n  max_flips: " << o.oscillation.max_flips
    << "\n  min_omega_radps: " << o.oscillation.min_omega_radps
    << "\n  reset_distance_m: " << o.oscillation.reset_distance_m << "\n";
  s << "navigator:\n  lookahead_m: " << o.lookahead_m << "\n  replan_period_s: " << o.replan_period_s
    << "\n  xy_goal_tolerance_m: " << o.xy_goal_tolerance_m
    << "\n  yaw_goal_tolerance_rad: " << o.yaw_goal_tolerance_rad
    << "\n  goal_rotate_gain: " << o.goal_rotate_gain << "\n  stuck_timeout_s: " << o.stuck_timeout_s
    << "\n  progress_timeout_s: " << o.progress_timeout_s
    << "\n  progress_distance_m: " << o.progress_distance_m
    << "\n  stall_keepout_radius_m: " << o.stall_keepout_radius_m << "\n  max_keepouts: " << o.max_keepouts
    << "\n  max_recovery_attempts: " << o.max_recovery_attempts
    << "\n  recovery_reset_distance_m: " << o.recovery_reset_distance_m
    << "\n  recovery_omega_radps: " << o.recovery_omega_radps
    << "\n  recovery_yaw_tolerance_rad: " << o.recovery_yaw_tolerance_rad
    << "\n  recovery_rotate_timeout_s: " << o.recovery_rotate_timeout_s
    << "\n  free_space_range_m: " << o.free_space_range_m << "\n  backoff_speed_mps: " << o.backoff_speed_mps
    << "\n  backoff_distance_m: " << o.backoff_distance_m << "\n  backoff_timeout_s: " << o.backoff_timeout_s
    << "\n  failed_retry_period_s: " << o.failed_retry_period_s
    << "\n  failed_retry_distance_m: " << o.failed_retry_distance_m
    << "\n  failed_retry_new_cells: " << o.failed_retry_new_cells << "\n";
  return s.str();
}

}  // namespace fusion::plan
