// The robot's options file (fusion/pipeline/options_yaml.hpp): the planner's sections and the
// tracker's, read strictly, written and read back exactly, each error naming the file and key.
#include <gtest/gtest.h>

#include "fusion/core/error.hpp"
#include "fusion/io/yaml.hpp"
#include "fusion/pipeline/options_yaml.hpp"
#include "fusion/track/options_yaml.hpp"

namespace fusion::pipeline {
namespace {

RobotConfig Parse(const std::string& yaml) {
  return RobotConfigFromYaml(io::LoadYamlString(yaml, "robot.yaml"), "robot.yaml");
}

std::string MessageOf(const std::string& yaml) {
  try {
    Parse(yaml);
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kInvalidInput);
    return e.what();
  }
  return "no error";
}

TEST(RobotConfigYaml, PlannerAndTrackerSectionsOverrideOnlyWhatIsGiven) {
  const RobotConfig c = Parse(
      "dwa: {v_max_mps: 0.8}\n"
      "tracking:\n  gate_chi2: 5.99\n  confirm_hits: 2\n  detection: {cluster_gap_m: 0.2, min_segment_points: 4}\n");
  const RobotConfig d;
  EXPECT_EQ(c.navigator.dwa.v_max_mps, 0.8);
  EXPECT_EQ(c.navigator.lookahead_m, d.navigator.lookahead_m);
  EXPECT_EQ(c.tracking.gate_chi2, 5.99);
  EXPECT_EQ(c.tracking.confirm_hits, 2);
  EXPECT_EQ(c.tracking.detection.cluster_gap_m, 0.2);
  EXPECT_EQ(c.tracking.detection.min_segment_points, 4);
  EXPECT_EQ(c.tracking.accel_density, d.tracking.accel_density);
  EXPECT_EQ(c.tracking.detection.max_person_radius_m, d.tracking.detection.max_person_radius_m);
  // An empty file keeps every default.
  EXPECT_EQ(Parse("").tracking.moving_min_displacement_m, d.tracking.moving_min_displacement_m);
}

TEST(RobotConfigYaml, WrittenOptionsReadBackExactly) {
  RobotConfig c;
  c.navigator.dwa.alpha = 0.123456789012345;
  c.tracking.measurement_sigma_m = 0.0712345678901234;
  c.tracking.confirm_window = 7;
  c.tracking.detection.depth_noise_m = 0.0333333333333333;
  const RobotConfig back = Parse(RobotConfigToYaml(c));
  EXPECT_EQ(back.navigator.dwa.alpha, c.navigator.dwa.alpha);
  EXPECT_EQ(back.tracking.measurement_sigma_m, c.tracking.measurement_sigma_m);
  EXPECT_EQ(back.tracking.confirm_window, 7);
  EXPECT_EQ(back.tracking.detection.depth_noise_m, c.tracking.detection.depth_noise_m);
  // Every field: the text written again is the same text.
  EXPECT_EQ(RobotConfigToYaml(back), RobotConfigToYaml(c));
}

TEST(RobotConfigYaml, ThePipelinesSectionsReadBackExactlyAndGoIntoPipeline) {
  RobotConfig c;
  c.cloud_stride_px = 8;
  c.track_people = false;
  c.projection.max_height_m = 0.987654321;
  c.costmap.window_m = 31.5;
  c.costmap.camera.update.hit_log_odds = 0.91;
  c.costmap.lidar.max_mark_range_m = 12.25;
  c.distance.unknown_is_obstacle = true;
  c.navigator.dwa.alpha = 0.3;
  const RobotConfig back = Parse(RobotConfigToYaml(c));
  EXPECT_EQ(RobotConfigToYaml(back), RobotConfigToYaml(c));
  const PipelineOptions& p = back;
  EXPECT_EQ(p.cloud_stride_px, 8);
  EXPECT_FALSE(p.track_people);
  EXPECT_EQ(p.projection.max_height_m, 0.987654321);
  EXPECT_EQ(p.costmap.window_m, 31.5);
  EXPECT_EQ(p.costmap.camera.update.hit_log_odds, 0.91);
  EXPECT_EQ(p.costmap.lidar.max_mark_range_m, 12.25);
  EXPECT_TRUE(p.distance.unknown_is_obstacle);
  EXPECT_EQ(p.navigator.dwa.alpha, 0.3);  // the navigator and tracker come from their sections
  // Only what is given changes.
  const PipelineOptions d = Parse("costmap: {resolution_m: 0.1}\n");
  EXPECT_EQ(d.costmap.resolution_m, 0.1);
  EXPECT_EQ(d.costmap.window_m, PipelineOptions{}.costmap.window_m);
  EXPECT_EQ(d.projection.max_height_m, PipelineOptions{}.projection.max_height_m);
}

TEST(RobotConfigYaml, ThePipelinesKeysAndRulesAreNamedWithTheFile) {
  const std::string typo = MessageOf("costmap: {resolution: 0.1}\n");
  EXPECT_NE(typo.find("robot.yaml: costmap.resolution"), std::string::npos) << typo;
  EXPECT_NE(typo.find("did you mean 'resolution_m'"), std::string::npos) << typo;
  const std::string nested = MessageOf("costmap: {camera: {update: {hit: 1}}}\n");
  EXPECT_NE(nested.find("robot.yaml: costmap.camera.update.hit"), std::string::npos) << nested;
  const std::string rule =
      MessageOf("costmap: {camera: {max_clear_range_m: 1}}\n");  // below max_mark_range_m
  EXPECT_NE(rule.find("robot.yaml: costmap: "), std::string::npos) << rule;
  EXPECT_NE(rule.find("max_clear_range_m"), std::string::npos) << rule;
  const std::string band = MessageOf("projection: {min_height_m: 2, max_height_m: 1}\n");
  EXPECT_NE(band.find("robot.yaml: projection: "), std::string::npos) << band;
  const std::string stride = MessageOf("pipeline: {cloud_stride_px: 0}\n");
  EXPECT_NE(stride.find("robot.yaml: pipeline: "), std::string::npos) << stride;
  EXPECT_NE(stride.find("cloud_stride_px"), std::string::npos) << stride;
  const std::string type = MessageOf("distance: {unknown_is_obstacle: maybe}\n");
  EXPECT_NE(type.find("distance.unknown_is_obstacle"), std::string::npos) << type;
  for (const std::string& m : {typo, nested, rule, band, stride, type})
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
}

TEST(RobotConfigYaml, UnknownKeysWrongTypesAndBrokenRulesNameTheFileAndKey) {
  const std::string typo = MessageOf("tracking: {gate_chi: 9}\n");
  EXPECT_NE(typo.find("robot.yaml: tracking.gate_chi"), std::string::npos) << typo;
  EXPECT_NE(typo.find("did you mean 'gate_chi2'"), std::string::npos) << typo;
  const std::string nested = MessageOf("tracking: {detection: {cluster_gap: 0.1}}\n");
  EXPECT_NE(nested.find("robot.yaml: tracking.detection.cluster_gap"), std::string::npos) << nested;
  const std::string type = MessageOf("tracking: {confirm_hits: three}\n");
  EXPECT_NE(type.find("tracking.confirm_hits"), std::string::npos) << type;
  const std::string rule = MessageOf("tracking: {moving_off_speed_mps: 0.5}\n");  // above moving_on_speed_mps
  EXPECT_NE(rule.find("robot.yaml: tracking.moving_off_speed_mps must be in [0, moving_on_speed_mps]"),
            std::string::npos)
      << rule;
  const std::string det = MessageOf("tracking: {detection: {cluster_gap_m: -1}}\n");
  EXPECT_NE(det.find("robot.yaml: tracking.detection.cluster_gap_m must be positive"), std::string::npos) << det;
  const std::string section = MessageOf("traking: {gate_chi2: 9}\n");
  EXPECT_NE(section.find("robot.yaml: traking"), std::string::npos) << section;
  EXPECT_NE(section.find("did you mean 'tracking'"), std::string::npos) << section;
  EXPECT_NE(MessageOf("dwa: {v_max_mps: -1}\n").find("v_max_mps"), std::string::npos);
  EXPECT_NE(MessageOf("- 1\n").find("mapping"), std::string::npos);
  // Each message is one line.
  for (const std::string& m : {typo, nested, type, rule, det, section}) EXPECT_EQ(m.find('\n'), std::string::npos) << m;
}

}  // namespace
}  // namespace fusion::pipeline
