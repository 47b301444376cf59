#pragma once
// Shared by the sim tests: camera poses with a readable construction.
#include "fusion/core/types.hpp"

namespace fusion::sim::testing {

/// base-like frame (x forward, y left, z up) -> optical frame (z forward, x right, y down).
inline Mat3 R_body_optical() {
  Mat3 R;
  R << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  return R;
}

/// T_world_cam of a camera at `position` whose optical axis has the given yaw (about world z)
/// and pitch (positive looks down), with no roll.
inline Isometry3 CameraLooking(const Vec3& position, double yaw_rad, double pitch_down_rad = 0.0) {
  Isometry3 T = Isometry3::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw_rad, Vec3::UnitZ()) * Eigen::AngleAxisd(pitch_down_rad, Vec3::UnitY()))
                   .toRotationMatrix() *
               R_body_optical();
  T.translation() = position;
  return T;
}

/// A level laser at `position` facing `yaw_rad`.
inline Isometry3 LaserAt(const Vec3& position, double yaw_rad) {
  Isometry3 T = Isometry3::Identity();
  T.linear() = Eigen::AngleAxisd(yaw_rad, Vec3::UnitZ()).toRotationMatrix();
  T.translation() = position;
  return T;
}

}  // namespace fusion::sim::testing
