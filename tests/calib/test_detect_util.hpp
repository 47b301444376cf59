#pragma once
// Rendered marker views of known geometry for the detection tests.
#include <random>
#include <vector>

#include "fusion/calib/detect.hpp"
#include "fusion/sim/markers.hpp"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

namespace fusion::calib::testing {

/// A 1280x720 wide-angle camera with visible radial distortion (the reference camera's kind).
inline CameraModel WideCamera() {
  CameraModel cam = CameraModel::FromHorizontalFov(1280, 720, DegToRad(100.0));
  cam.distortion = DistortionModel::kRadTan;
  cam.coeffs = {-0.045, 0.012, 0.0004, -0.0003, 0.0};
  return cam;
}

/// A pose of a target whose centre `centre_t` appears near pixel `uv` at a distance giving
/// about `side_px` pixels for a feature of `length_m`, facing the camera within `max_tilt_deg`.
inline Isometry3 PoseFacingCamera(const CameraModel& cam, const Vec2& uv, double side_px,
                                  double length_m, const Vec3& face_t, const Vec3& up_t,
                                  const Vec3& centre_t, double max_tilt_deg, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const Vec3 ray = cam.Ray(uv)->normalized();
  const double dist = cam.fx * length_m / side_px;
  const Vec3 n = -ray;
  Vec3 up = Vec3(0, -1, 0) - n * n.dot(Vec3(0, -1, 0));
  up.normalize();
  Mat3 A, B;
  A << face_t, up_t, face_t.cross(up_t);
  B << n, up, n.cross(up);
  Mat3 R = B * A.transpose();
  const double tilt = DegToRad(max_tilt_deg) * U(rng);
  const double dir = 2 * kPi * U(rng);
  const Vec3 axis = std::cos(dir) * up + std::sin(dir) * n.cross(up);
  const double roll = DegToRad(180.0) * (2 * U(rng) - 1);
  R = Eigen::AngleAxisd(tilt, axis).toRotationMatrix() * Eigen::AngleAxisd(roll, n).toRotationMatrix() * R;
  Isometry3 T = Isometry3::Identity();
  T.linear() = R;
  T.translation() = dist * ray - R * centre_t;
  return T;
}

/// cv::projectPoints of target points (an implementation independent of CameraModel).
inline std::vector<Vec2> ProjectCv(const CameraModel& cam, const Isometry3& T_cam_target,
                                   const std::vector<Vec3>& pts) {
  cv::Mat K = (cv::Mat_<double>(3, 3) << cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
  cv::Mat dist = (cv::Mat_<double>(1, 5) << cam.coeffs[0], cam.coeffs[1], cam.coeffs[2],
                  cam.coeffs[3], cam.coeffs[4]);
  cv::Mat R, rvec, tvec;
  cv::eigen2cv(Mat3(T_cam_target.linear()), R);
  cv::Rodrigues(R, rvec);
  cv::eigen2cv(Vec3(T_cam_target.translation()), tvec);
  std::vector<cv::Point3d> obj;
  for (const Vec3& p : pts) obj.emplace_back(p.x(), p.y(), p.z());
  std::vector<cv::Point2d> img;
  cv::projectPoints(obj, rvec, tvec, K, dist, img);
  std::vector<Vec2> out;
  for (const auto& p : img) out.emplace_back(p.x, p.y);
  return out;
}

}  // namespace fusion::calib::testing
