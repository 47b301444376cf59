#include "fusion/core/types.hpp"

#include <algorithm>

#include "fusion/core/error.hpp"

namespace fusion {

Isometry3 IsometryFromRowMajor(const std::vector<double>& m16) {
  FUSION_CHECK(m16.size() == 16, "a 4x4 matrix needs 16 numbers");
  Mat4 M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = m16[static_cast<size_t>(r * 4 + c)];
  const Mat3 R = M.topLeftCorner<3, 3>();
  FUSION_CHECK((R * R.transpose() - Mat3::Identity()).norm() < 1e-6 && R.determinant() > 0,
               "rotation part is not a rotation");
  Isometry3 T = Isometry3::Identity();
  T.linear() = R;
  T.translation() = M.topRightCorner<3, 1>();
  return T;
}

std::vector<double> RowMajor(const Isometry3& T) {
  std::vector<double> out(16);
  const Mat4 M = T.matrix();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out[static_cast<size_t>(r * 4 + c)] = M(r, c);
  return out;
}

Isometry3 IsometryFromXyzRpy(const Vec3& xyz_m, const Vec3& rpy_rad) {
  Isometry3 T = Isometry3::Identity();
  T.linear() = (Eigen::AngleAxisd(rpy_rad.z(), Vec3::UnitZ()) *
                Eigen::AngleAxisd(rpy_rad.y(), Vec3::UnitY()) *
                Eigen::AngleAxisd(rpy_rad.x(), Vec3::UnitX()))
                   .toRotationMatrix();
  T.translation() = xyz_m;
  return T;
}

Vec3 RpyFromRotation(const Mat3& R) {
  // R = Rz(y) Ry(p) Rx(r): R(2,0) = -sin(p).
  const double pitch = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  double roll, yaw;
  if (std::abs(std::cos(pitch)) > 1e-9) {
    roll = std::atan2(R(2, 1), R(2, 2));
    yaw = std::atan2(R(1, 0), R(0, 0));
  } else {  // gimbal lock: put everything in yaw
    roll = 0.0;
    yaw = std::atan2(-R(0, 1), R(1, 1));
  }
  return {roll, pitch, yaw};
}

double RotationAngle(const Mat3& R) {
  return std::acos(std::clamp((R.trace() - 1.0) * 0.5, -1.0, 1.0));
}

}  // namespace fusion
