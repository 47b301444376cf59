// The planner's YAML options: strict reading, defaults kept, round trip.
#include <gtest/gtest.h>

#include "fusion/core/error.hpp"
#include "fusion/plan/options_yaml.hpp"

namespace fusion::plan {
namespace {

std::string MessageOf(const std::string& yaml) {
  try {
    ParseNavigatorOptions(yaml, "plan.yaml");
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kInvalidInput);
    return e.what();
  }
  return "";
}

TEST(OptionsYaml, OverridesOnlyWhatIsGiven) {
  const NavigatorOptions o = ParseNavigatorOptions(
      "dwa:\n  v_max_mps: 0.8\n  normalization: window\n  integration: exact_arc\n"
      "  footprint: {polygon: [[0.3, 0.2], [-0.2, 0.2], [-0.2, -0.2], [0.3, -0.2]]}\n"
      "navigator: {lookahead_m: 1.2, max_recovery_attempts: 5}\n",
      "plan.yaml");
  EXPECT_EQ(o.dwa.v_max_mps, 0.8);
  EXPECT_EQ(o.dwa.normalization, Normalization::kWindow);
  EXPECT_EQ(o.dwa.integration, Integration::kExactArc);
  ASSERT_EQ(o.dwa.footprint.polygon_base.size(), 4u);
  EXPECT_EQ(o.lookahead_m, 1.2);
  EXPECT_EQ(o.max_recovery_attempts, 5);
  const NavigatorOptions defaults;
  EXPECT_EQ(o.dwa.omega_max_radps, defaults.dwa.omega_max_radps);
  EXPECT_EQ(o.dwa.v_samples, defaults.dwa.v_samples);
  EXPECT_EQ(o.replan_period_s, defaults.replan_period_s);
  // An empty file keeps every default.
  EXPECT_EQ(ParseNavigatorOptions("", "empty.yaml").dwa.alpha, defaults.dwa.alpha);
}

TEST(OptionsYaml, UnknownKeysWrongTypesAndBrokenRulesNameTheKey) {
  EXPECT_NE(MessageOf("dwa: {v_maxx_mps: 1.0}\n").find("v_maxx_mps"), std::string::npos);
  EXPECT_NE(MessageOf("planner: {}\n").find("planner"), std::string::npos);
  EXPECT_NE(MessageOf("dwa: {v_samples: many}\n").find("v_samples"), std::string::npos);
  EXPECT_NE(MessageOf("dwa: {normalization: fox}\n").find("normalization"), std::string::npos);
  EXPECT_NE(MessageOf("dwa: {v_max_mps: -1}\n").find("v_max_mps"), std::string::npos);
  EXPECT_NE(MessageOf("dwa: {footprint: {radius_m: 0.2, polygon: [[1, 0], [0, 1], [-1, 0]]}}\n").find("not both"),
            std::string::npos);
  EXPECT_NE(MessageOf("dwa: {footprint: {polygon: [[1, 0], [0, 1]]}}\n").find("3 vertices"), std::string::npos);
  EXPECT_NE(MessageOf("navigator: {lookahead_m: 0}\n").find("lookahead_m"), std::string::npos);
  EXPECT_NE(MessageOf("- 1\n- 2\n").find("mapping"), std::string::npos);
}

// Issue 20: values that made the closed loop or the DWA run for ever are outside their documented
// ranges: a look-ahead of 1e20 m (the target was pulled back a cell at a time from there) and a
// control period of a nanosecond.
TEST(OptionsYaml, ValuesThatHangTheLoopAreOutOfRangeNamingTheKey) {
  const std::string lookahead = MessageOf("navigator: {lookahead_m: 1e20}\n");
  EXPECT_NE(lookahead.find("plan.yaml: navigator.lookahead_m must be in (0, 50] m"), std::string::npos)
      << lookahead;
  const std::string period = MessageOf("dwa: {control_period_s: 1e-9}\n");
  EXPECT_NE(period.find("plan.yaml: dwa.control_period_s must be in [0.001, 10] s"), std::string::npos)
      << period;
  EXPECT_NE(MessageOf("dwa: {control_period_s: 1e9}\n").find("dwa.control_period_s"), std::string::npos);
  // The ends of the ranges are valid.
  EXPECT_EQ(MessageOf("navigator: {lookahead_m: 50}\ndwa: {control_period_s: 0.001}\n"), "");
}

TEST(OptionsYaml, WrittenOptionsReadBackExactly) {
  NavigatorOptions o;
  o.dwa.alpha = 0.123456789;
  o.dwa.normalization = Normalization::kWindow;
  o.dwa.footprint.polygon_base = {{0.25, 0.2}, {-0.25, 0.2}, {-0.25, -0.2}, {0.25, -0.2}};
  o.dwa.brake_after_control_period = false;  // not the default
  o.oscillation.max_flips = 4;
  o.backoff_distance_m = 0.7;
  const NavigatorOptions back = ParseNavigatorOptions(NavigatorOptionsToYaml(o), "round-trip");
  EXPECT_EQ(back.dwa.alpha, o.dwa.alpha);
  EXPECT_EQ(back.dwa.normalization, o.dwa.normalization);
  EXPECT_EQ(back.dwa.footprint.polygon_base, o.dwa.footprint.polygon_base);
  EXPECT_FALSE(back.dwa.brake_after_control_period);
  EXPECT_EQ(back.oscillation.max_flips, 4);
  EXPECT_EQ(back.backoff_distance_m, 0.7);
  EXPECT_EQ(NavigatorOptionsToYaml(back), NavigatorOptionsToYaml(o));
}

}  // namespace
}  // namespace fusion::plan
