#pragma once
// Helpers shared by the estimation sources of fusion::calib (not installed).
#include <ceres/loss_function.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "fusion/calib/bundle.hpp"
#include "fusion/core/types.hpp"

namespace fusion::calib::internal {

/// A pose as Ceres parameters: angle-axis of the rotation (3), then the translation (3).
using Pose6 = std::array<double, 6>;

inline Pose6 ToPose6(const Isometry3& T) {
  const Eigen::AngleAxisd aa(T.linear());
  const Vec3 v = aa.angle() * aa.axis();
  return {v.x(), v.y(), v.z(), T.translation().x(), T.translation().y(), T.translation().z()};
}

inline Isometry3 FromPose6(const double* p) {
  Isometry3 T = Isometry3::Identity();
  const Vec3 v(p[0], p[1], p[2]);
  if (v.norm() > 0.0) T.linear() = Eigen::AngleAxisd(v.norm(), v.normalized()).toRotationMatrix();
  T.translation() = Vec3(p[3], p[4], p[5]);
  return T;
}

/// T perturbed on the left, the tangent convention of every calibration covariance: the rotation
/// exp(dw) applied about the parent frame's axes, then dt added to the translation.
inline Isometry3 PerturbLeft(const Isometry3& T, const Vec3& dw, const Vec3& dt) {
  Isometry3 out = T;
  if (dw.norm() > 0.0) out.linear() = Eigen::AngleAxisd(dw.norm(), dw.normalized()).toRotationMatrix() * T.linear();
  out.translation() += dt;
  return out;
}

/// Left Jacobian of SO(3) at rotation vector w: exp(w + dw) ~ exp(J_l(w) dw) exp(w). Maps an
/// angle-axis covariance to that of a rotation perturbation in the parent frame.
inline Mat3 LeftJacobianSo3(const Vec3& w) {
  const double th = w.norm();
  if (th < 1e-9) return Mat3::Identity();
  Mat3 W;
  W << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  return Mat3::Identity() + (1.0 - std::cos(th)) / (th * th) * W + (th - std::sin(th)) / (th * th * th) * W * W;
}

/// 1-sigma per axis (degrees, millimetres) of a 6x6 covariance of Pose6 at `p`.
inline void PoseSigmas(const Eigen::Matrix<double, 6, 6, Eigen::RowMajor>& C, const Pose6& p, Vec3* sigma_rot_deg,
                       Vec3* sigma_trans_mm) {
  const Mat3 J = LeftJacobianSo3(Vec3(p[0], p[1], p[2]));
  const Mat3 C_rot = J * C.topLeftCorner<3, 3>() * J.transpose();
  for (int i = 0; i < 3; ++i) {
    (*sigma_rot_deg)[i] = RadToDeg(std::sqrt(std::max(0.0, C_rot(i, i))));
    (*sigma_trans_mm)[i] = 1e3 * std::sqrt(std::max(0.0, C(3 + i, 3 + i)));
  }
}

/// The Ceres loss of a RobustLoss (nullptr for none); the caller's problem takes ownership.
inline ceres::LossFunction* MakeLoss(RobustLoss loss, double scale) {
  if (loss == RobustLoss::kHuber) return new ceres::HuberLoss(scale);
  if (loss == RobustLoss::kCauchy) return new ceres::CauchyLoss(scale);
  return nullptr;
}

inline double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  return v[mid];
}

}  // namespace fusion::calib::internal
