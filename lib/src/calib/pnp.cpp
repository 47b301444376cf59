#include "fusion/calib/pnp.hpp"

#include <opencv2/calib3d.hpp>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>

#include "fusion/core/error.hpp"
#include "solve_internal.hpp"

namespace fusion::calib {

PnpMethod ParsePnpMethod(const std::string& name) {
  if (name == "ippe") return PnpMethod::kIppe;
  if (name == "sqpnp") return PnpMethod::kSqpnp;
  if (name == "epnp") return PnpMethod::kEpnp;
  throw InputError("--pnp: unknown method '" + name + "' (expected ippe, sqpnp or epnp)");
}

std::string ToString(PnpMethod method) {
  switch (method) {
    case PnpMethod::kIppe: return "ippe";
    case PnpMethod::kSqpnp: return "sqpnp";
    case PnpMethod::kEpnp: return "epnp";
  }
  return "ippe";
}

void PnpOptions::Validate() const {
  if (!(ambiguity_ratio >= 1.0)) throw InputError("PnpOptions.ambiguity_ratio must be >= 1");
  if (!(planarity_tolerance >= 0.0)) throw InputError("PnpOptions.planarity_tolerance must be >= 0");
}

double ReprojectionRms(const TargetObservation& target, const CameraModel& camera,
                       const Isometry3& T_cam_target) {
  if (target.pixels.empty()) return 0.0;
  double sum2 = 0.0;
  for (size_t i = 0; i < target.pixels.size(); ++i) {
    const auto uv = camera.Project(T_cam_target * target.points_target_m[i]);
    const double e = uv ? (*uv - target.pixels[i]).norm() : 1e3;
    sum2 += e * e;
  }
  return std::sqrt(sum2 / static_cast<double>(target.pixels.size()));
}

Mat6 PoseCovariance(const TargetObservation& target, const CameraModel& camera, const Isometry3& T_cam_target,
                    double sigma_px) {
  const size_t n = target.pixels.size();
  if (n < 3) return Mat6::Zero();
  // Central differences: the projection is smooth, 1e-6 rad / m is far from both rounding and
  // curvature at calibration distances.
  constexpr double kStep = 1e-6;
  const auto project = [&](const Vec6& d, size_t i, Vec2* uv) {
    const auto p = camera.Project(internal::PerturbLeft(T_cam_target, d.head<3>(), d.tail<3>()) * target.points_target_m[i]);
    if (p) *uv = *p;
    return p.has_value();
  };
  Mat6 info = Mat6::Zero();
  for (size_t i = 0; i < n; ++i) {
    Eigen::Matrix<double, 2, 6> J;
    for (int k = 0; k < 6; ++k) {
      Vec6 d = Vec6::Zero();
      Vec2 plus, minus;
      d[k] = kStep;
      const bool ok_plus = project(d, i, &plus);
      d[k] = -kStep;
      if (!ok_plus || !project(d, i, &minus)) return Mat6::Zero();
      J.col(k) = (plus - minus) / (2.0 * kStep);
    }
    info += J.transpose() * J;
  }
  const Eigen::SelfAdjointEigenSolver<Mat6> eig(info);
  if (eig.info() != Eigen::Success || !(eig.eigenvalues().minCoeff() > 1e-12 * eig.eigenvalues().maxCoeff()))
    return Mat6::Zero();
  return sigma_px * sigma_px * eig.eigenvectors() * eig.eigenvalues().cwiseInverse().asDiagonal() *
         eig.eigenvectors().transpose();
}

namespace {

// Whether the 4 points are OpenCV's IPPE_SQUARE layout: (-s,s), (s,s), (s,-s), (-s,-s), z = 0.
bool IsSquareLayout(const std::vector<Vec3>& p) {
  if (p.size() != 4) return false;
  const double s = std::abs(p[1].x());
  if (s <= 0.0) return false;
  const Vec3 expected[4] = {{-s, s, 0}, {s, s, 0}, {s, -s, 0}, {-s, -s, 0}};
  for (int i = 0; i < 4; ++i)
    if ((p[i] - expected[i]).norm() > 1e-9 * std::max(1.0, s)) return false;
  return true;
}

bool IsPlanar(const std::vector<Vec3>& p, double tolerance) {
  Vec3 mean = Vec3::Zero();
  for (const auto& q : p) mean += q;
  mean /= static_cast<double>(p.size());
  Mat3 C = Mat3::Zero();
  double extent = 0.0;
  for (const auto& q : p) {
    C += (q - mean) * (q - mean).transpose();
    extent = std::max(extent, (q - mean).norm());
  }
  Eigen::SelfAdjointEigenSolver<Mat3> es(C);
  const double off_plane = std::sqrt(std::max(0.0, es.eigenvalues()(0)) / static_cast<double>(p.size()));
  return off_plane <= tolerance * std::max(extent, 1e-12) + 1e-12;
}

Isometry3 ToIsometry(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Isometry3 T = Isometry3::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = R.at<double>(r, c);
    T.translation()(r) = tvec.at<double>(r);
  }
  return T;
}

}  // namespace

PnpResult SolvePnp(const TargetObservation& target, const CameraModel& camera, const PnpOptions& options) {
  options.Validate();
  PnpResult result;
  const size_t n = target.pixels.size();
  FUSION_CHECK(target.points_target_m.size() == n, "TargetObservation: points and pixels differ in number");
  if (n < 4) return result;

  // Undistorted normalised image coordinates: the solvers then see an ideal pinhole with K = I.
  std::vector<cv::Point3d> object;
  std::vector<cv::Point2d> normalised;
  object.reserve(n);
  normalised.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    const auto ray = camera.Ray(target.pixels[i]);
    if (!ray) continue;
    const Vec3& p = target.points_target_m[i];
    object.emplace_back(p.x(), p.y(), p.z());
    normalised.emplace_back(ray->x(), ray->y());
  }
  if (object.size() < 4) return result;

  const bool planar = IsPlanar(target.points_target_m, options.planarity_tolerance);
  int flag = cv::SOLVEPNP_SQPNP;
  switch (options.method) {
    case PnpMethod::kIppe:
      if (planar) {
        flag = IsSquareLayout(target.points_target_m) && object.size() == 4 ? cv::SOLVEPNP_IPPE_SQUARE
                                                                            : cv::SOLVEPNP_IPPE;
      } else {
        flag = cv::SOLVEPNP_SQPNP;
      }
      break;
    case PnpMethod::kSqpnp: flag = cv::SOLVEPNP_SQPNP; break;
    case PnpMethod::kEpnp: flag = cv::SOLVEPNP_EPNP; break;
  }
  if (flag == cv::SOLVEPNP_SQPNP && object.size() < 3) return result;
  result.method = flag == cv::SOLVEPNP_IPPE_SQUARE ? "IPPE_SQUARE"
                  : flag == cv::SOLVEPNP_IPPE      ? "IPPE"
                  : flag == cv::SOLVEPNP_EPNP      ? "EPNP"
                                                   : "SQPNP";

  const cv::Mat K = cv::Mat::eye(3, 3, CV_64F);
  const cv::Mat no_distortion;
  std::vector<cv::Mat> rvecs, tvecs;
  try {
    cv::solvePnPGeneric(object, normalised, K, no_distortion, rvecs, tvecs, false,
                        static_cast<cv::SolvePnPMethod>(flag));
  } catch (const cv::Exception&) {
    return result;  // degenerate geometry: no pose from this view
  }
  for (size_t h = 0; h < rvecs.size(); ++h) {
    cv::Mat rvec = rvecs[h].clone(), tvec = tvecs[h].clone();
    rvec.convertTo(rvec, CV_64F);
    tvec.convertTo(tvec, CV_64F);
    if (!cv::checkRange(rvec) || !cv::checkRange(tvec)) continue;
    if (options.refine_lm) {
      try {
        cv::solvePnPRefineLM(object, normalised, K, no_distortion, rvec, tvec);
      } catch (const cv::Exception&) {
        // keep the unrefined pose
      }
    }
    PnpHypothesis hyp;
    hyp.T_cam_target = ToIsometry(rvec, tvec);
    if (hyp.T_cam_target.translation().z() <= 0.0) continue;  // target behind the camera
    hyp.rms_px = ReprojectionRms(target, camera, hyp.T_cam_target);
    result.hypotheses.push_back(hyp);
  }
  if (result.hypotheses.empty()) return result;
  std::sort(result.hypotheses.begin(), result.hypotheses.end(),
            [](const PnpHypothesis& a, const PnpHypothesis& b) { return a.rms_px < b.rms_px; });
  // Drop the second planar pose when the pixels clearly reject it; also drop duplicates (LM may
  // take both starting points to the same minimum).
  if (result.hypotheses.size() > 1) {
    const auto& a = result.hypotheses[0];
    const auto& b = result.hypotheses[1];
    const double floor_px = 0.05;  // below this both fit to noise level; keep the pair
    const bool clearly_worse = b.rms_px > options.ambiguity_ratio * std::max(a.rms_px, floor_px);
    const bool same = RotationAngle(a.T_cam_target.linear().transpose() * b.T_cam_target.linear()) < 1e-4 &&
                      (a.T_cam_target.translation() - b.T_cam_target.translation()).norm() < 1e-6;
    if (clearly_worse || same) result.hypotheses.resize(1);
  }
  result.ok = true;
  return result;
}

}  // namespace fusion::calib
