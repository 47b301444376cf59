#pragma once
// Pose of a planar (or general) target from one image: Perspective-n-Point.
//
// Default: IPPE_SQUARE for a single square marker, IPPE for other planar targets, SQPnP for
// non-planar point sets, each refined by Levenberg-Marquardt (cv::solvePnPRefineLM). A planar
// target seen small or nearly fronto-parallel has two poses that explain the pixels almost
// equally well (the mirror about the line of sight); both are kept as hypotheses and the choice
// is made by consistency across views (graph.hpp, bundle.hpp), never from one image alone.
// EPnP (the paper's choice) is available for comparison; on planar targets it often returns the
// mirrored pose (see tests/calib/test_pnp.cpp).
//
// Pixels are undistorted with the camera model (radtan or equidistant) first, so every model of
// fusion::CameraModel is handled the same way. Cost: microseconds per target.
#include <string>
#include <vector>

#include "fusion/calib/observation.hpp"
#include "fusion/core/camera.hpp"
#include "fusion/core/types.hpp"

namespace fusion::calib {

enum class PnpMethod {
  kIppe,   ///< IPPE_SQUARE for a single square marker, IPPE for other planar targets; SQPnP otherwise
  kSqpnp,  ///< SQPnP (globally optimal; one solution)
  kEpnp,   ///< EPnP (the paper's method; one solution, often mirrored on planar targets)
};

/// "ippe" | "sqpnp" | "epnp"; an InputError naming the value otherwise.
PnpMethod ParsePnpMethod(const std::string& name);
std::string ToString(PnpMethod method);

struct PnpOptions {
  PnpMethod method = PnpMethod::kIppe;  ///< initial solver
  bool refine_lm = true;                ///< refine every hypothesis with cv::solvePnPRefineLM
  /// Keep the second planar hypothesis when its RMS is at most this multiple of the best's
  /// (unitless; >= 1). Larger keeps more ambiguous pairs for cross-view resolution.
  double ambiguity_ratio = 4.0;
  /// Points off the best-fit plane by more than this fraction of the target's extent make the
  /// target non-planar (unitless).
  double planarity_tolerance = 1e-6;
  void Validate() const;
};

/// One pose hypothesis of a target in a camera.
struct PnpHypothesis {
  Isometry3 T_cam_target = Isometry3::Identity();
  double rms_px = 0.0;  ///< reprojection RMS with the full camera model, pixels
};

struct PnpResult {
  bool ok = false;  ///< false: too few points, degenerate, or the solver failed
  /// Best first. One entry for non-planar targets, SQPnP and EPnP; up to two for IPPE.
  std::vector<PnpHypothesis> hypotheses;
  std::string method;  ///< the cv::SOLVEPNP_* used ("IPPE_SQUARE", "IPPE", "SQPNP", "EPNP")
  const PnpHypothesis& best() const { return hypotheses.front(); }
  /// Whether the two planar poses are both plausible (a second hypothesis was kept).
  bool ambiguous() const { return hypotheses.size() > 1; }
};

/// Solves the pose of `target` in a camera. Needs at least 4 points (planar) or 6 (non-planar
/// with SQPnP/EPnP also 4); fewer -> ok = false. Never throws on bad geometry.
PnpResult SolvePnp(const TargetObservation& target, const CameraModel& camera,
                   const PnpOptions& options = {});

using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

/// Covariance of a target pose from its corners (Gauss-Newton at T_cam_target): sigma_px^2 *
/// (J^T J)^-1, J the Jacobian of the projected corners (full camera model) with respect to the
/// perturbation (w, v) of the pose (Exp(w) * R_cam_target, t_cam_target + v): w radians about the
/// camera's axes, v metres. Zero when fewer than 3 points or the information is singular.
Mat6 PoseCovariance(const TargetObservation& target, const CameraModel& camera, const Isometry3& T_cam_target,
                    double sigma_px);

/// Reprojection RMS (pixels) of `target` under T_cam_target with the full camera model; points
/// behind the camera count as 1e3 px.
double ReprojectionRms(const TargetObservation& target, const CameraModel& camera,
                       const Isometry3& T_cam_target);

}  // namespace fusion::calib
