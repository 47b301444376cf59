// Interoperability: Kalibr camchain written and read back, ROS camera_info read, strictness,
// rig.yaml with the calibrated transforms under the existing robot tree.
#include <gtest/gtest.h>

#include <filesystem>

#include "calib/synthetic_rig.hpp"
#include "fusion/calib/export.hpp"
#include "fusion/core/error.hpp"
#include "fusion/io/atomic.hpp"

namespace fusion::calib {
namespace {

namespace fs = std::filesystem;

const CalibrationResult& Result() {
  static const CalibrationResult r = [] {
    testing::SyntheticOptions o;
    o.seed = 31;
    const auto set = testing::MakeSyntheticSet(o);
    return CalibrateRig(set.names, set.models, set.observations);
  }();
  return r;
}

fs::path TmpDir() {
  const fs::path d = fs::path(FUSION_BINARY_DIR) / "test_tmp" / "calib_export";
  fs::create_directories(d);
  return d;
}

TEST(Export, KalibrCamchainRoundTrip) {
  const CalibrationResult& r = Result();
  const fs::path f = TmpDir() / "camchain.yaml";
  io::WriteTextFile(f, KalibrCamchainYaml(r, {"cam_left", "cam_right"}));
  const auto models = ReadIntrinsicsFile(f, {"ref", "cam_left", "cam_right"});
  ASSERT_EQ(models.size(), 3u);
  for (const auto& c : r.bundle.cameras) {
    const CameraModel& m = models.at(c.name);
    constexpr double kWrittenPrecision = 1e-9;  // 15 significant digits in the YAML
    EXPECT_NEAR(m.fx, c.model.fx, kWrittenPrecision);
    EXPECT_NEAR(m.cy, c.model.cy, kWrittenPrecision);
    EXPECT_EQ(m.width, c.model.width);
    EXPECT_EQ(m.distortion, c.model.distortion);
    for (int i = 0; i < 5; ++i) EXPECT_NEAR(m.coeffs[i], c.model.coeffs[i], 1e-12);
  }
}

TEST(Export, RosCameraInfoIsReadAndStrict) {
  const fs::path f = TmpDir() / "camera_info.yaml";
  io::WriteTextFile(f,
                    "image_width: 848\nimage_height: 480\ncamera_name: cam_left\n"
                    "camera_matrix: {rows: 3, cols: 3, data: [430.1, 0, 421.5, 0, 430.7, 239.2, 0, 0, 1]}\n"
                    "distortion_model: plumb_bob\n"
                    "distortion_coefficients: {rows: 1, cols: 5, data: [0.03, -0.02, 0.001, 0.0005, 0.0]}\n"
                    "rectification_matrix: {rows: 3, cols: 3, data: [1, 0, 0, 0, 1, 0, 0, 0, 1]}\n"
                    "projection_matrix: {rows: 3, cols: 4, data: [430.1, 0, 421.5, 0, 0, 430.7, 239.2, 0, 0, 0, 1, 0]}\n");
  const auto models = ReadIntrinsicsFile(f, {});
  ASSERT_EQ(models.count("cam_left"), 1u);
  const CameraModel& m = models.at("cam_left");
  EXPECT_DOUBLE_EQ(m.fx, 430.1);
  EXPECT_DOUBLE_EQ(m.fy, 430.7);
  EXPECT_DOUBLE_EQ(m.cx, 421.5);
  EXPECT_DOUBLE_EQ(m.cy, 239.2);
  EXPECT_EQ(m.distortion, DistortionModel::kRadTan);
  EXPECT_DOUBLE_EQ(m.coeffs[0], 0.03);

  io::WriteTextFile(f, "image_width: 848\nimage_height: 480\ncamera_name: cam_left\nfocal: 3\n"
                       "camera_matrix: {rows: 3, cols: 3, data: [430.1, 0, 421.5, 0, 430.7, 239.2, 0, 0, 1]}\n");
  try {
    ReadIntrinsicsFile(f, {});
    FAIL() << "an unknown key must be an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kInvalidInput);
    EXPECT_NE(std::string(e.what()).find("focal"), std::string::npos) << e.what();
  }
}

TEST(Export, RigKeepsTheRobotTreeAndGetsThePair) {
  const CalibrationResult& r = Result();
  io::Rig rig;
  for (const char* name : {"ref", "cam_left", "cam_right"}) {
    io::SensorSpec s;
    s.name = name;
    s.camera = r.bundle.cameras[r.CameraIndex(name)].model;
    rig.sensors[name] = s;
  }
  Isometry3 T_base_left = Isometry3::Identity();
  T_base_left.translation() = Vec3(0.1, 0.08, 0.3);
  rig.SetTransform("base_link", "cam_left", T_base_left);
  rig.SetTransform("base_link", "cam_right", Isometry3::Identity());  // a wrong mounting
  const io::Rig out = RigWithCalibration(rig, r, {"cam_left", "cam_right"});
  const TransformTree tree = out.Tree();
  EXPECT_LT((tree.T("base_link", "cam_left").matrix() - T_base_left.matrix()).norm(), 1e-12) << "anchor kept";
  EXPECT_LT((tree.T("cam_right", "cam_left").matrix() - r.T_cam_cam("cam_right", "cam_left").matrix()).norm(), 1e-9);
  for (const auto& t : out.transforms) {
    if (t.child == "cam_right") {
      EXPECT_EQ(t.parent, "base_link") << "cam_right keeps its parent";
    }
  }
  EXPECT_TRUE(tree.HasFrame("ref"));
}

}  // namespace
}  // namespace fusion::calib
