#pragma once
// Common geometric types. Naming: T_a_b maps points from frame b into frame a (p_a = T_a_b * p_b).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <vector>

namespace fusion {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Vec2f = Eigen::Vector2f;
using Vec3f = Eigen::Vector3f;
using Mat3 = Eigen::Matrix3d;
using Mat4 = Eigen::Matrix4d;
using Isometry3 = Eigen::Isometry3d;

/// A point list of float 3D points (the currency of clouds: 12 bytes a point).
using Points3f = std::vector<Vec3f, Eigen::aligned_allocator<Vec3f>>;

constexpr double kPi = 3.14159265358979323846;

/// Wraps an angle to (-pi, pi].
inline double WrapAngle(double angle_rad) {
  angle_rad = std::fmod(angle_rad + kPi, 2.0 * kPi);
  if (angle_rad <= 0.0) angle_rad += 2.0 * kPi;
  return angle_rad - kPi;
}

inline double DegToRad(double deg) { return deg * kPi / 180.0; }
inline double RadToDeg(double rad) { return rad * 180.0 / kPi; }

/// A planar pose (x, y in metres, theta in radians): the pose of base_link in a planar frame.
struct Pose2 {
  double x = 0.0;
  double y = 0.0;
  double theta = 0.0;

  Vec2 translation() const { return {x, y}; }
  /// Composition: (this * other), i.e. T_a_c = T_a_b * T_b_c for this = T_a_b.
  Pose2 operator*(const Pose2& o) const {
    const double c = std::cos(theta), s = std::sin(theta);
    return {x + c * o.x - s * o.y, y + s * o.x + c * o.y, WrapAngle(theta + o.theta)};
  }
  Pose2 inverse() const {
    const double c = std::cos(theta), s = std::sin(theta);
    return {-(c * x + s * y), -(-s * x + c * y), WrapAngle(-theta)};
  }
  /// Maps a point of this pose's child frame into its parent frame.
  Vec2 transform(const Vec2& p) const {
    const double c = std::cos(theta), s = std::sin(theta);
    return {x + c * p.x() - s * p.y(), y + s * p.x() + c * p.y()};
  }
  /// The 3D isometry (rotation about z) of this planar pose.
  Isometry3 to3d() const {
    Isometry3 T = Isometry3::Identity();
    T.linear() = Eigen::AngleAxisd(theta, Vec3::UnitZ()).toRotationMatrix();
    T.translation() = Vec3(x, y, 0.0);
    return T;
  }
};

/// Isometry from 16 row-major numbers (the YAML spelling of the contract). Throws InternalError
/// if the rotation part is not orthonormal to 1e-6; callers validating input check first.
Isometry3 IsometryFromRowMajor(const std::vector<double>& m16);
std::vector<double> RowMajor(const Isometry3& T);

/// Isometry from URDF-style xyz + rpy (fixed-axis XYZ: R = Rz(yaw) Ry(pitch) Rx(roll)).
Isometry3 IsometryFromXyzRpy(const Vec3& xyz_m, const Vec3& rpy_rad);
/// Roll, pitch, yaw of a rotation (inverse of IsometryFromXyzRpy's convention).
Vec3 RpyFromRotation(const Mat3& R);

/// Rotation angle of R in radians (0..pi).
double RotationAngle(const Mat3& R);

}  // namespace fusion
