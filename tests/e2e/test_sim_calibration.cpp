// fusion-sim calibration-set -> fusion-calibrate -> fusion-sim calibration-error, as demo.sh runs
// them: the rendered set's truth is the independent reference.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>

#include "common/test_paths.hpp"

namespace fusion {
namespace {

constexpr double kPairRotationToleranceDeg = 0.2;  // issue 4's bound
constexpr double kPairTranslationToleranceMm = 5.0;
constexpr double kSelfComparisonTolerance = 1e-9;

TEST(SimCalibrationTools, RenderedSetCalibratesWithinTheIssueBoundsAgainstItsTruth) {
  const auto dir = test::ScratchDir();
  const std::string sim = test::ToolPath("fusion-sim").string();
  std::string out;
  ASSERT_EQ(test::RunCommand(sim + " calibration-set --out " + (dir / "set").string() + " --truth " +
                                 (dir / "truth").string() + " --seed 3 --quiet", &out), 0) << out;
  ASSERT_EQ(test::RunCommand(test::ToolPath("fusion-calibrate").string() + " --log " + (dir / "set").string() +
                                 " --reference ref --cameras cam_left,cam_right --out " + (dir / "calib").string() +
                                 " --quiet", &out), 0) << out;
  ASSERT_EQ(test::RunCommand(sim + " calibration-error --calibration " + (dir / "calib" / "calibration.yaml").string() +
                                 " --truth " + (dir / "truth").string() + " --json " + (dir / "err.json").string(), &out), 0)
      << out;
  const YAML::Node err = YAML::LoadFile((dir / "err.json").string());  // JSON is YAML
  ASSERT_EQ(err["pairs"].size(), 1u);
  EXPECT_LT(err["pairs"][0]["rotation_deg"].as<double>(), kPairRotationToleranceDeg);
  EXPECT_LT(err["pairs"][0]["translation_mm"].as<double>(), kPairTranslationToleranceMm);
  EXPECT_TRUE(err["cameras"]["cam_left"]) << out;
  EXPECT_TRUE(err["cameras"]["cam_right"]) << out;
  // The pair's reported 1-sigma covers the actual error (3 sigma, norms over the axes) and is
  // small enough to mean something (a quarter of the issue's bounds; measured on seed 3:
  // 0.013 deg, 0.47 mm for an error of 0.0095 deg, 0.33 mm).
  const YAML::Node pair = YAML::LoadFile((dir / "calib" / "calibration.yaml").string())["pairs"][0];
  const auto norm = [](const YAML::Node& n) {
    double s2 = 0.0;
    for (const auto& v : n) s2 += v.as<double>() * v.as<double>();
    return std::sqrt(s2);
  };
  ASSERT_TRUE(pair["sigma_rotation_deg"]) << "the pair carries its uncertainty";
  const double sigma_rot = norm(pair["sigma_rotation_deg"]), sigma_trans = norm(pair["sigma_translation_mm"]);
  EXPECT_LT(err["pairs"][0]["rotation_deg"].as<double>(), 3.0 * sigma_rot);
  EXPECT_LT(err["pairs"][0]["translation_mm"].as<double>(), 3.0 * sigma_trans);
  EXPECT_LT(sigma_rot, 0.25 * kPairRotationToleranceDeg);
  EXPECT_LT(sigma_trans, 0.25 * kPairTranslationToleranceMm);

  // The truth compared with itself is exact: the comparison itself is not biased.
  ASSERT_EQ(test::RunCommand(sim + " calibration-error --calibration " + (dir / "truth" / "truth.yaml").string() +
                                 " --truth " + (dir / "truth").string() + " --json " + (dir / "self.json").string(), &out), 0)
      << out;
  const YAML::Node self = YAML::LoadFile((dir / "self.json").string());
  EXPECT_NEAR(self["pairs"][0]["rotation_deg"].as<double>(), 0.0, kSelfComparisonTolerance);
  EXPECT_NEAR(self["pairs"][0]["translation_mm"].as<double>(), 0.0, kSelfComparisonTolerance);

  // A missing calibration file is bad usage (exit 2), not a crash.
  EXPECT_EQ(test::RunCommand(sim + " calibration-error --calibration " + (dir / "none.yaml").string() + " --truth " +
                                 (dir / "truth").string(), &out), 2) << out;
}

}  // namespace
}  // namespace fusion
