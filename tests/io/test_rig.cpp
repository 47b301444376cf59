// rig.yaml: both transform spellings, intrinsics and distortion, strict keys, exact errors.
#include <gtest/gtest.h>

#include "common/test_paths.hpp"
#include "fusion/core/error.hpp"
#include "fusion/io/rig.hpp"

namespace fusion::io {
namespace {

constexpr double kTol = 1e-9;

const char* kRigYaml = R"(
sensors:
  cam_left:
    type: depth
    camera_model: pinhole
    intrinsics: [425.0, 425.5, 423.5, 239.5]
    distortion_model: radtan
    distortion_coeffs: [0.01, -0.02, 0.001, 0.002]
    resolution: [848, 480]
    depth_scale: 0.001
  ref:
    type: camera
    intrinsics: [700, 700, 640, 360]
    distortion_model: equidistant
    distortion_coeffs: [0.1, 0.01, -0.002, 0.0003]
    resolution: [1280, 720]
  laser: {type: scan, range_max: 5.6}
  pose: {type: pose}
transforms:
  - parent: base_link
    child: laser
    T: [1, 0, 0, 0.1,  0, 1, 0, 0,  0, 0, 1, 0.3,  0, 0, 0, 1]
  - parent: base_link
    child: cam_left
    xyz: [0.15, 0.05, 0.4]
    rpy: [-1.8326, 0, -0.8727]
)";

TEST(Rig, ParsesSensorsAndBothTransformSpellings) {
  const Rig rig = ParseRig(kRigYaml, "rig.yaml");
  ASSERT_EQ(rig.sensors.size(), 4u);
  const auto& cam = rig.Sensor("cam_left");
  EXPECT_EQ(cam.type, StreamType::kDepth);
  ASSERT_TRUE(cam.camera.has_value());
  EXPECT_EQ(cam.camera->width, 848);
  EXPECT_EQ(cam.camera->fy, 425.5);
  EXPECT_EQ(cam.camera->distortion, DistortionModel::kRadTan);
  EXPECT_EQ(cam.camera->coeffs[3], 0.002);
  EXPECT_EQ(cam.camera->coeffs[4], 0.0);
  EXPECT_EQ(cam.depth_scale, 0.001);
  EXPECT_EQ(rig.Sensor("ref").camera->distortion, DistortionModel::kEquidistant);
  EXPECT_EQ(rig.Sensor("laser").extra.at("range_max"), "5.6");
  const TransformTree tree = rig.Tree();
  const Isometry3 T_base_laser = tree.T("base_link", "laser");
  EXPECT_NEAR((T_base_laser.translation() - Vec3(0.1, 0, 0.3)).norm(), 0, kTol);
  const Isometry3 T_base_cam = tree.T("base_link", "cam_left");
  const Isometry3 expected = IsometryFromXyzRpy({0.15, 0.05, 0.4}, {-1.8326, 0, -0.8727});
  EXPECT_NEAR((T_base_cam.matrix() - expected.matrix()).norm(), 0, kTol);
  // T_laser_cam composes through base_link.
  EXPECT_NEAR((tree.T("laser", "cam_left").matrix() - (T_base_laser.inverse() * T_base_cam).matrix()).norm(), 0, kTol);
  EXPECT_EQ(rig.SensorsOfType(StreamType::kScan), std::vector<std::string>{"laser"});
}

TEST(Rig, WriteReadRoundTripKeepsEverything) {
  const Rig rig = ParseRig(kRigYaml, "rig.yaml");
  const auto path = test::ScratchDir() / "rig.yaml";
  WriteRig(path, rig);
  const Rig back = ReadRig(path);
  ASSERT_EQ(back.sensors.size(), rig.sensors.size());
  EXPECT_EQ(back.Sensor("cam_left").camera->coeffs, rig.Sensor("cam_left").camera->coeffs);
  EXPECT_EQ(back.Sensor("ref").camera->cx, 640.0);
  EXPECT_EQ(back.Sensor("laser").extra, rig.Sensor("laser").extra);
  ASSERT_EQ(back.transforms.size(), 2u);
  EXPECT_EQ(back.transforms[1].spelling, TransformSpelling::kXyzRpy);
  for (size_t i = 0; i < 2; ++i)
    EXPECT_NEAR((back.transforms[i].T_parent_child.matrix() - rig.transforms[i].T_parent_child.matrix()).norm(), 0, 1e-9);
}

TEST(Rig, DriverDistortionModelsRoundTrip) {
  // rational_polynomial (Azure Kinect, 8 coefficients) and inverse_brown_conrady (RealSense, 5)
  // are read and written back whole; brown_conrady is radtan by another name.
  const Rig rig = ParseRig(R"(
sensors:
  kinect_depth: {type: depth, camera_model: pinhole, intrinsics: [504.3, 504.4, 321.7, 330.2], resolution: [640, 576],
                 distortion_model: rational_polynomial, depth_scale: 0.001,
                 distortion_coeffs: [0.57161, -2.717, 0.00064, -0.00013, 1.4823, 0.45135, -2.5475, 1.4114]}
  rs_color: {type: camera, camera_model: pinhole, intrinsics: [641.2, 640.4, 652.1, 359.8], resolution: [1280, 720],
             distortion_model: inverse_brown_conrady, distortion_coeffs: [-0.0553, 0.0665, -0.0005, 0.0007, -0.0214]}
  rs_depth: {type: depth, camera_model: pinhole, intrinsics: [425, 425, 424, 240], resolution: [848, 480],
             distortion_model: brown_conrady, distortion_coeffs: [0.01, 0, 0, 0, 0.002], depth_scale: 0.001}
)",
                           "rig.yaml");
  EXPECT_EQ(rig.Sensor("kinect_depth").camera->distortion, DistortionModel::kRationalPolynomial);
  EXPECT_EQ(rig.Sensor("kinect_depth").camera->coeffs[7], 1.4114);
  EXPECT_EQ(rig.Sensor("rs_color").camera->distortion, DistortionModel::kInverseBrownConrady);
  EXPECT_EQ(rig.Sensor("rs_depth").camera->distortion, DistortionModel::kRadTan);
  const auto path = test::ScratchDir() / "rig_models.yaml";
  WriteRig(path, rig);
  const Rig back = ReadRig(path);
  for (const char* name : {"kinect_depth", "rs_color", "rs_depth"}) {
    EXPECT_EQ(back.Sensor(name).camera->distortion, rig.Sensor(name).camera->distortion) << name;
    EXPECT_EQ(back.Sensor(name).camera->coeffs, rig.Sensor(name).camera->coeffs) << name;
  }
}

// Parses `yaml` expecting an input error that contains `fragment`.
void ExpectRigError(const std::string& yaml, const std::string& fragment) {
  try {
    ParseRig(yaml, "rig.yaml");
    FAIL() << "expected an error containing " << fragment;
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kInvalidInput);
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
  }
}

TEST(Rig, ErrorsNameTheKey) {
  ExpectRigError("sensors:\n  cam: {type: camera, intrinsics: [1, 2, x, 4], resolution: [10, 10]}\n",
                 "rig.yaml: sensors.cam.intrinsics");
  ExpectRigError("sensors:\n  cam: {type: camera, intrinsics: [1, 2, 3, 4], resolution: [10, 10], distorsion_model: radtan}\n",
                 "sensors.cam.distorsion_model (line 2): unknown key");
  ExpectRigError("sensors:\n  cam: {type: lidar}\n", "sensors.cam.type: unknown stream type 'lidar'");
  ExpectRigError("sensors:\n  cam: {type: camera, intrinsics: [1, 2, 3, 4], resolution: [10, 10], distortion_model: rational_polynomial,"
                 " distortion_coeffs: [1, 2, 3, 4, 5]}\n",
                 "sensors.cam.distortion_coeffs: wrong number of coefficients for 'rational_polynomial'");
  ExpectRigError("sensors:\n  cam: {type: camera, resolution: [10, 10]}\n", "sensors.cam.intrinsics: required key is missing");
  ExpectRigError("transforms:\n  - {parent: a, child: b, T: [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1]}\n",
                 "transforms[0].T: the rotation part is not a rotation");
  ExpectRigError("transforms:\n  - {parent: a, child: b, T: [1, 2, 3]}\n", "transforms[0].T: expected 16 numbers");
  ExpectRigError("transforms:\n  - {parent: a, child: b, xyz: [0, 0, 0]}\n  - {parent: c, child: b, xyz: [0, 0, 0]}\n",
                 "two parents");
  ExpectRigError("sensors: [1, 2\n", "rig.yaml:");
  ExpectRigError("sensors:\n  cam: {type: depth, intrinsics: [1, 2, 3, 4], resolution: [10, 10], depth_scale: fast}\n",
                 "sensors.cam.depth_scale");
}

// Issue 20: `resolution: [2147483647, 1]` made CameraRays allocate rays for that many pixels
// (the PNGs were 212x120), and a NaN translation was copied into the outputs. A resolution is
// bounded, and every number of a transform or the intrinsics must be finite; each names its key.
TEST(Rig, HugeResolutionsAndNonFiniteNumbersAreNamed) {
  const std::string cam =
      "sensors:\n  cam: {type: depth, depth_scale: 0.001, intrinsics: [100, 100, 50, 50], resolution: ";
  ExpectRigError(cam + "[2147483647, 1]}\n",
                 "rig.yaml: sensors.cam.resolution: [2147483647, 1] is larger than a camera");
  ExpectRigError(cam + "[1, 65536]}\n", "sensors.cam.resolution");
  ExpectRigError(cam + "[10000, 10000]}\n", "sensors.cam.resolution");  // 1e8 pixels
  ExpectRigError("sensors:\n  cam: {type: camera, intrinsics: [100, 100, .nan, 50], resolution: [10, 10]}\n",
                 "rig.yaml: sensors.cam.intrinsics: must be finite");
  ExpectRigError("transforms:\n  - {parent: base_link, child: laser, xyz: [.nan, 0, 0.3]}\n",
                 "rig.yaml: transforms[0].xyz: must be finite");
  ExpectRigError("transforms:\n  - {parent: base_link, child: laser, xyz: [0, 0, 0], rpy: [0, .inf, 0]}\n",
                 "rig.yaml: transforms[0].rpy: must be finite");
  ExpectRigError(
      "transforms:\n  - {parent: a, child: b, T: [1, 0, 0, .nan, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]}\n",
      "rig.yaml: transforms[0].T: must be finite");
  // The largest camera that is allowed still reads.
  EXPECT_EQ(ParseRig(cam + "[7680, 4320]}\n", "rig.yaml").Sensor("cam").camera->width, 7680);
}

TEST(Rig, MissingFileIsNamed) {
  try {
    ReadRig("/nonexistent/rig.yaml");
    FAIL();
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kInvalidInput);
    EXPECT_NE(std::string(e.what()).find("/nonexistent/rig.yaml"), std::string::npos);
  }
}

}  // namespace
}  // namespace fusion::io
