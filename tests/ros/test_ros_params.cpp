// fusion_node's parameters: the same names as the tools, read strictly.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "fusion/core/error.hpp"
#include "fusion/io/yaml.hpp"
#include "fusion/ros/node_params.hpp"

using namespace fusion;
namespace fros = fusion::ros;

TEST(NodeParams, SameNamesAsTheToolsAndStrict) {
  const fros::NodeOptions defaults = fros::ReadNodeOptions(YAML::Node(), "params");
  EXPECT_EQ(defaults.stale.scan_timeout_s, 0.5);
  EXPECT_EQ(defaults.live.projection.min_height_m, project::ProjectionOptions{}.min_height_m);
  EXPECT_EQ(defaults.live.navigator.dwa.v_max_mps, plan::NavigatorOptions{}.dwa.v_max_mps);
  const fros::NodeOptions o = fros::ReadNodeOptions(
      io::LoadYamlString("{scan_topic: /laser, depth_timeout: 0.3, max_height: 1.0, window: 10,"
                         " dwa: {v_max_mps: 0.35}, navigator: {lookahead_m: 1.5},"
                         " tracking: {gate_chi2: 5.99, detection: {cluster_gap_m: 0.2}}}",
                         "t"),
      "params");
  EXPECT_EQ(o.scan_topic, "/laser");
  EXPECT_EQ(o.stale.depth_timeout_s, 0.3);
  EXPECT_EQ(o.live.projection.max_height_m, 1.0);
  EXPECT_EQ(o.live.costmap.window_m, 10.0);
  EXPECT_EQ(o.live.navigator.dwa.v_max_mps, 0.35);
  EXPECT_EQ(o.live.navigator.lookahead_m, 1.5);
  EXPECT_EQ(o.live.tracking.gate_chi2, 5.99);  // ~tracking/...: the robot's options file's section
  EXPECT_EQ(o.live.tracking.detection.cluster_gap_m, 0.2);
  EXPECT_EQ(o.live.tracking.confirm_hits, track::TrackerOptions{}.confirm_hits);
  // roscpp passes `_depth_topics:='[a, b]'` from the command line as the string "[a, b]".
  for (const char* given : {"{depth_topics: '[/a/image, /b/image]'}", "{depth_topics: '/a/image,/b/image'}",
                            "{depth_topics: [/a/image, /b/image]}"}) {
    const fros::NodeOptions t = fros::ReadNodeOptions(io::LoadYamlString(given, "t"), "params");
    EXPECT_EQ(t.depth_topics, (std::vector<std::string>{"/a/image", "/b/image"})) << given;
  }
  auto message = [](const std::string& yaml) {
    try {
      fros::ReadNodeOptions(io::LoadYamlString(yaml, "t"), "params");
    } catch (const Error& e) {
      EXPECT_EQ(e.code(), ExitCode::kInvalidInput);
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message("{scan_timout: 0.5}").find("scan_timout"), std::string::npos);
  EXPECT_NE(message("{dwa: {v_max: 0.5}}").find("v_max"), std::string::npos);
  EXPECT_NE(message("{tracking: {gate_chi: 9}}").find("params: tracking.gate_chi"), std::string::npos);
  EXPECT_NE(message("{pose_source: gps}").find("pose_source"), std::string::npos);
  EXPECT_NE(message("{scan_timeout: fast}").find("scan_timeout"), std::string::npos);
  EXPECT_NE(message("{map_topic: map, map_file: m.yaml}").find("map_topic"), std::string::npos);
  EXPECT_EQ(fros::ReadNodeOptions(io::LoadYamlString("{map_topic: /map}", "t"), "params").map_topic, "/map");
}

