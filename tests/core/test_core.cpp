#include <gtest/gtest.h>

#include <random>

#include "fusion/core/camera.hpp"
#include "fusion/core/error.hpp"
#include "fusion/core/frames.hpp"
#include "fusion/core/time.hpp"
#include "fusion/core/types.hpp"

namespace fusion {
namespace {

constexpr double kTightTol = 1e-9;

TEST(Types, Pose2ComposeAndInverse) {
  const Pose2 a{1.0, 2.0, 0.5}, b{-0.3, 0.7, -1.2};
  const Pose2 ab = a * b;
  const Vec2 p(0.4, -0.9);
  EXPECT_NEAR((ab.transform(p) - a.transform(b.transform(p))).norm(), 0.0, kTightTol);
  const Pose2 id = a * a.inverse();
  EXPECT_NEAR(id.x, 0.0, kTightTol);
  EXPECT_NEAR(id.y, 0.0, kTightTol);
  EXPECT_NEAR(id.theta, 0.0, kTightTol);
  // The 3D isometry agrees with the planar transform.
  EXPECT_NEAR((a.to3d() * Vec3(p.x(), p.y(), 0)).head<2>().x(), a.transform(p).x(), kTightTol);
}

TEST(Types, WrapAngle) {
  EXPECT_NEAR(WrapAngle(3 * kPi), kPi, kTightTol);
  EXPECT_NEAR(WrapAngle(-3 * kPi / 2), kPi / 2, kTightTol);
  EXPECT_NEAR(WrapAngle(0.3), 0.3, kTightTol);
}

TEST(Types, XyzRpyRoundTripMatchesUrdfConvention) {
  const Vec3 rpy(0.1, -0.26, 0.7);
  const Isometry3 T = IsometryFromXyzRpy(Vec3(1, 2, 3), rpy);
  // URDF: R = Rz(yaw) * Ry(pitch) * Rx(roll).
  const Mat3 R = (Eigen::AngleAxisd(0.7, Vec3::UnitZ()) * Eigen::AngleAxisd(-0.26, Vec3::UnitY()) *
                  Eigen::AngleAxisd(0.1, Vec3::UnitX())).toRotationMatrix();
  EXPECT_NEAR((T.linear() - R).norm(), 0.0, kTightTol);
  EXPECT_NEAR((RpyFromRotation(T.linear()) - rpy).norm(), 0.0, kTightTol);
  const Isometry3 T2 = IsometryFromRowMajor(RowMajor(T));
  EXPECT_NEAR((T2.matrix() - T.matrix()).norm(), 0.0, kTightTol);
}

TEST(Frames, ChainsAndInverts) {
  TransformTree tree;
  const Isometry3 T_base_laser = IsometryFromXyzRpy({0.1, 0, 0.3}, {0, 0, 0});
  const Isometry3 T_base_cam = IsometryFromXyzRpy({0.15, 0.05, 0.4}, {-1.83, 0, -2.27});
  tree.Add("base_link", "laser", T_base_laser);
  tree.Add("base_link", "cam_left", T_base_cam);
  const Isometry3 T_laser_cam = tree.T("laser", "cam_left");
  EXPECT_NEAR((T_laser_cam.matrix() - (T_base_laser.inverse() * T_base_cam).matrix()).norm(), 0, kTightTol);
  EXPECT_NEAR((tree.T("cam_left", "laser").matrix() - T_laser_cam.inverse().matrix()).norm(), 0, kTightTol);
  EXPECT_FALSE(tree.Find("laser", "nowhere").has_value());
  try {
    tree.T("laser", "nowhere");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kUnsolvable);
    EXPECT_NE(std::string(e.what()).find("nowhere"), std::string::npos);
  }
}

TEST(Frames, RejectsTwoParentsAndCycles) {
  TransformTree tree;
  tree.Add("a", "b", Isometry3::Identity());
  tree.Add("b", "c", Isometry3::Identity());
  EXPECT_THROW(tree.Add("x", "b", Isometry3::Identity()), Error);
  EXPECT_THROW(tree.Add("c", "a", Isometry3::Identity()), Error);
}

TEST(Time, NearestAndLatest) {
  const std::vector<TimeNs> t = {100, 200, 300, 400};
  EXPECT_EQ(NearestWithin(t, 260, 50).value(), 2u);
  EXPECT_FALSE(NearestWithin(t, 250, 40).has_value());
  EXPECT_EQ(LatestNotNewer(t, 399, 1000).value(), 2u);
  EXPECT_EQ(LatestNotNewer(t, 400, 0).value(), 3u);
  EXPECT_FALSE(LatestNotNewer(t, 99, 1000).has_value());
  EXPECT_FALSE(LatestNotNewer(t, 350, 49).has_value());
}

TEST(Time, AssociatePairsEachFrameOnceByClosestTime) {
  // Two 30 Hz cameras with jitter, one with a dropped frame.
  const std::vector<TimeNs> a = {0, 33'000'000, 66'000'000, 100'000'000};
  const std::vector<TimeNs> b = {1'000'000, 34'500'000, 99'000'000, 101'000'000};
  const auto pairs = Associate(a, b, 5'000'000);
  ASSERT_EQ(pairs.size(), 3u);
  EXPECT_EQ(pairs[0], std::make_pair(size_t{0}, size_t{0}));
  EXPECT_EQ(pairs[1], std::make_pair(size_t{1}, size_t{1}));
  EXPECT_EQ(pairs[2], std::make_pair(size_t{3}, size_t{2}));
}

TEST(Camera, RadTanMatchesClosedFormAndUndistorts) {
  CameraModel c;
  c.width = 640; c.height = 480; c.fx = 535.9; c.fy = 535.9; c.cx = 342.3; c.cy = 235.6;
  c.distortion = DistortionModel::kRadTan;
  c.coeffs = {-0.266, -0.0386, 0.00178, -0.00028, 0.238};
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(-0.5, 0.5);
  for (int i = 0; i < 200; ++i) {
    const Vec3 p(U(rng), U(rng) * 0.8, 1.0);
    const auto uv = c.Project(p);
    ASSERT_TRUE(uv.has_value());
    const auto ray = c.Ray(*uv);
    ASSERT_TRUE(ray.has_value());
    EXPECT_NEAR((*ray - p).norm(), 0.0, 1e-8);
  }
}

TEST(Camera, EquidistantRoundTrip) {
  CameraModel c = CameraModel::FromHorizontalFov(848, 480, DegToRad(87));
  c.distortion = DistortionModel::kEquidistant;
  c.coeffs = {0.02, -0.01, 0.003, -0.0005, 0};
  for (double x = -0.9; x <= 0.9; x += 0.1) {
    const Vec3 p(x, 0.3 * x, 1.0);
    const auto ray = c.Ray(*c.Project(p));
    ASSERT_TRUE(ray.has_value());
    EXPECT_NEAR((*ray - p).norm(), 0.0, 1e-8);
  }
}

TEST(Camera, FromHorizontalFovSpansTheImage) {
  const CameraModel c = CameraModel::FromHorizontalFov(848, 480, DegToRad(87));
  const double half = DegToRad(87) / 2;
  const auto left = c.Project(Vec3(-std::tan(half), 0, 1));
  EXPECT_NEAR(left->x(), -0.5, 1e-9);  // the edge of pixel 0
}

TEST(Check, ThrowsInternalErrorInEveryBuild) {
  EXPECT_THROW(FUSION_CHECK(1 + 1 == 3, "arithmetic"), InternalError);
}

}  // namespace
}  // namespace fusion
