// CameraModel's distortion models against independent references: OpenCV's projectPoints and
// undistortPoints with a TermCriteria (radtan with 4/5 coefficients, the 8-coefficient rational model), and
// librealsense's rs2_project_point_to_pixel / rs2_deproject_pixel_to_point for
// inverse_brown_conrady, re-derived here from its header (rsutil.h) in float as it computes.
#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>

#include <random>

#include "fusion/core/camera.hpp"

using namespace fusion;

namespace {

constexpr double kProjectTolPx = 1e-9;        // double against double: the same formula
constexpr double kUndistortTol = 1e-9;        // normalised coordinates, both iterate to convergence
constexpr double kRoundTripTol = 1e-10;       // Ray(Project(p)) against p / z
constexpr double kRealSenseFloatTolPx = 2e-3;  // librealsense computes in float

// Azure Kinect NFOV unbinned depth camera (640x576), coefficients of a real device's factory
// calibration as the Azure Kinect ROS driver publishes them (rational_polynomial, D[8]).
CameraModel AzureKinectDepth() {
  CameraModel c;
  c.width = 640;
  c.height = 576;
  c.fx = 504.3;
  c.fy = 504.4;
  c.cx = 321.7;
  c.cy = 330.2;
  c.distortion = DistortionModel::kRationalPolynomial;
  c.coeffs = {5.7161e-01, -2.7170e+00, 6.4e-04, -1.3e-04, 1.4823e+00, 4.5135e-01, -2.5475e+00, 1.4114e+00};
  return c;
}

// A RealSense D455 colour stream (inverse_brown_conrady), coefficients of a real unit.
CameraModel D455Color() {
  CameraModel c;
  c.width = 1280;
  c.height = 720;
  c.fx = 641.2;
  c.fy = 640.4;
  c.cx = 652.1;
  c.cy = 359.8;
  c.distortion = DistortionModel::kInverseBrownConrady;
  c.coeffs = {-0.0553, 0.0665, -0.0005, 0.0007, -0.0214};
  return c;
}

std::vector<cv::Point3d> PointsInView(double half_extent, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-half_extent, half_extent), z(0.5, 6.0);
  std::vector<cv::Point3d> pts;
  for (int i = 0; i < n; ++i) {
    const double depth = z(rng);
    pts.emplace_back(u(rng) * depth, u(rng) * depth, depth);
  }
  return pts;
}

std::vector<cv::Point2d> OpenCvProject(const CameraModel& c, const std::vector<cv::Point3d>& pts, int n_coeffs) {
  const cv::Mat K = (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
  cv::Mat D(1, n_coeffs, CV_64F);
  for (int i = 0; i < n_coeffs; ++i) D.at<double>(i) = c.coeffs[i];
  std::vector<cv::Point2d> uv;
  cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, D, uv);
  return uv;
}

void ExpectMatchesOpenCv(const CameraModel& c, int n_coeffs, double half_extent) {
  const auto pts = PointsInView(half_extent, 400, 11);
  const auto uv = OpenCvProject(c, pts, n_coeffs);
  const cv::Mat K = (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
  cv::Mat D(1, n_coeffs, CV_64F);
  for (int i = 0; i < n_coeffs; ++i) D.at<double>(i) = c.coeffs[i];
  std::vector<cv::Point2d> undist;
  cv::undistortPoints(uv, undist, K, D, cv::noArray(), cv::noArray(),
                          cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-15));
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const Vec3 p(pts[i].x, pts[i].y, pts[i].z);
    const auto ours = c.Project(p);
    ASSERT_TRUE(ours.has_value());
    EXPECT_NEAR(ours->x(), uv[i].x, kProjectTolPx) << i;
    EXPECT_NEAR(ours->y(), uv[i].y, kProjectTolPx) << i;
    const auto ray = c.Ray(*ours);
    ASSERT_TRUE(ray.has_value()) << i;
    EXPECT_NEAR(ray->x(), undist[i].x, kUndistortTol) << i;
    EXPECT_NEAR(ray->y(), undist[i].y, kUndistortTol) << i;
    EXPECT_NEAR(ray->x(), p.x() / p.z(), kRoundTripTol) << i;
    EXPECT_NEAR(ray->y(), p.y() / p.z(), kRoundTripTol) << i;
  }
}

}  // namespace

TEST(CameraVsOpenCv, RadTanFourAndFiveCoefficients) {
  CameraModel c = AzureKinectDepth();
  c.distortion = DistortionModel::kRadTan;
  c.coeffs = {-0.266, -0.0386, 0.00178, -0.00028, 0.0, 0, 0, 0};
  ExpectMatchesOpenCv(c, 4, 0.6);
  c.coeffs[4] = 0.238;
  ExpectMatchesOpenCv(c, 5, 0.6);
}

TEST(CameraVsOpenCv, RationalPolynomialEightCoefficients) {
  // Nonzero k4..k6: the Azure Kinect's wide-angle depth lens, over its 75 x 65 degree view.
  ExpectMatchesOpenCv(AzureKinectDepth(), 8, 0.7);
}

TEST(CameraVsOpenCv, InverseBrownConradyWithoutTangentialIsOpenCvRadial) {
  // Without p1, p2 the model is the radial part alone, which OpenCV computes as (k1 k2 0 0 k3).
  CameraModel c = D455Color();
  c.coeffs[2] = c.coeffs[3] = 0.0;
  ExpectMatchesOpenCv(c, 5, 0.8);
}

namespace {
// librealsense, include/librealsense2/rsutil.h: rs2_project_point_to_pixel and
// rs2_deproject_pixel_to_point for RS2_DISTORTION_INVERSE_BROWN_CONRADY, in float.
void RsProject(const CameraModel& c, const float point[3], float pixel[2]) {
  const float k[5] = {float(c.coeffs[0]), float(c.coeffs[1]), float(c.coeffs[2]), float(c.coeffs[3]), float(c.coeffs[4])};
  float x = point[0] / point[2], y = point[1] / point[2];
  const float r2 = x * x + y * y;
  const float f = 1 + k[0] * r2 + k[1] * r2 * r2 + k[4] * r2 * r2 * r2;
  x *= f;
  y *= f;
  const float dx = x + 2 * k[2] * x * y + k[3] * (r2 + 2 * x * x);
  const float dy = y + 2 * k[3] * x * y + k[2] * (r2 + 2 * y * y);
  pixel[0] = dx * float(c.fx) + float(c.cx);
  pixel[1] = dy * float(c.fy) + float(c.cy);
}
void RsDeproject(const CameraModel& c, const float pixel[2], float xy[2]) {
  const float k[5] = {float(c.coeffs[0]), float(c.coeffs[1]), float(c.coeffs[2]), float(c.coeffs[3]), float(c.coeffs[4])};
  float x = (pixel[0] - float(c.cx)) / float(c.fx);
  float y = (pixel[1] - float(c.cy)) / float(c.fy);
  const float x0 = x, y0 = y;
  for (int i = 0; i < 10; i++) {
    const float r2 = x * x + y * y;
    const float icdist = 1.0f / (1 + ((k[4] * r2 + k[1]) * r2 + k[0]) * r2);
    const float xq = x / icdist, yq = y / icdist;
    const float delta_x = 2 * k[2] * xq * yq + k[3] * (r2 + 2 * xq * xq);
    const float delta_y = 2 * k[3] * xq * yq + k[2] * (r2 + 2 * yq * yq);
    x = (x0 - delta_x) * icdist;
    y = (y0 - delta_y) * icdist;
  }
  xy[0] = x;
  xy[1] = y;
}
}  // namespace

TEST(CameraVsRealSense, InverseBrownConradyProjectAndDeproject) {
  const CameraModel c = D455Color();
  for (const cv::Point3d& p : PointsInView(0.8, 400, 5)) {
    const float pf[3] = {float(p.x), float(p.y), float(p.z)};
    float rs_px[2];
    RsProject(c, pf, rs_px);
    const auto ours = c.Project(Vec3(p.x, p.y, p.z));
    ASSERT_TRUE(ours.has_value());
    EXPECT_NEAR(ours->x(), rs_px[0], kRealSenseFloatTolPx);
    EXPECT_NEAR(ours->y(), rs_px[1], kRealSenseFloatTolPx);
    float rs_xy[2];
    const float uv[2] = {float(ours->x()), float(ours->y())};
    RsDeproject(c, uv, rs_xy);
    const auto ray = c.Ray(*ours);
    ASSERT_TRUE(ray.has_value());
    // Both invert the same projection: compare in pixels.
    EXPECT_NEAR(ray->x() * c.fx, rs_xy[0] * c.fx, kRealSenseFloatTolPx);
    EXPECT_NEAR(ray->y() * c.fy, rs_xy[1] * c.fy, kRealSenseFloatTolPx);
    EXPECT_NEAR(ray->x(), p.x / p.z, kRoundTripTol);
    EXPECT_NEAR(ray->y(), p.y / p.z, kRoundTripTol);
  }
}

TEST(CameraModels, NamesAndCoefficientCounts) {
  EXPECT_EQ(ParseDistortionModel("rational_polynomial"), DistortionModel::kRationalPolynomial);
  EXPECT_EQ(ParseDistortionModel("inverse_brown_conrady"), DistortionModel::kInverseBrownConrady);
  EXPECT_EQ(ParseDistortionModel("brown_conrady"), DistortionModel::kRadTan);
  EXPECT_EQ(ParseDistortionModel("plumb_bob"), DistortionModel::kRadTan);
  EXPECT_FALSE(ParseDistortionModel("modified_brown_conrady").has_value());
  for (DistortionModel m : {DistortionModel::kRationalPolynomial, DistortionModel::kInverseBrownConrady})
    EXPECT_EQ(ParseDistortionModel(ToString(m)), m);
  EXPECT_TRUE(ValidCoefficientCount(DistortionModel::kRationalPolynomial, 8));
  EXPECT_FALSE(ValidCoefficientCount(DistortionModel::kRationalPolynomial, 5));
  EXPECT_TRUE(ValidCoefficientCount(DistortionModel::kInverseBrownConrady, 5));
  EXPECT_FALSE(ValidCoefficientCount(DistortionModel::kInverseBrownConrady, 4));
}
