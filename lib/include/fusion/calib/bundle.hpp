#pragma once
// Bundle adjustment of a multi-camera rig over a calibration target (Ceres).
//
// One problem over every camera's T_ref_cam (the reference camera fixes the gauge), every
// target node's T_ref_target (one per rigid target per instant) and, optionally, every camera's
// intrinsics and distortion. Residual: the measured corner minus the projection of
// T_cam_ref * T_ref_target * p_target with the camera's own model (radtan / equidistant / none,
// exactly fusion::CameraModel), divided by the corner's sigma, under a robust loss.
// Views (one camera, one instant) whose RMS is an outlier among all views are rejected and the
// problem solved again, as long as rejection does not disconnect a camera from the reference.
// The 1-sigma uncertainty of each extrinsic, and of each camera pair T_b_a (the two cameras'
// joint covariance, cross terms included, propagated through inv(T_ref_b) * T_ref_a), comes from
// ceres::Covariance scaled by the posterior variance factor (reduced chi-square) of the final
// solution.
//
// Cost: sparse Schur; 3 cameras x 200 instants solve in well under a second (bench/README.md).
#include <map>
#include <string>
#include <vector>

#include "fusion/calib/graph.hpp"
#include "fusion/core/camera.hpp"
#include "fusion/core/types.hpp"

namespace fusion::calib {

enum class RobustLoss { kNone, kHuber, kCauchy };
/// "none" | "huber" | "cauchy"; InputError otherwise.
RobustLoss ParseRobustLoss(const std::string& name);
std::string ToString(RobustLoss loss);

struct BundleOptions {
  RobustLoss loss = RobustLoss::kHuber;  ///< robust loss on the whitened residual
  double loss_scale = 2.0;               ///< loss scale in sigmas (whitened units), > 0
  bool estimate_intrinsics = false;      ///< also fx, fy, cx, cy and distortion of every camera
  int max_iterations = 100;              ///< Ceres iterations per solve, >= 1
  double function_tolerance = 1e-10;     ///< Ceres relative cost change to stop
  /// Outlier views: a view's RMS (pixels) above max(median + outlier_mads * 1.4826 * MAD,
  /// outlier_ratio * median, min_outlier_rms_px) over all views of the first solve is rejected
  /// (the threshold is kept for the re-solves).
  bool reject_outliers = true;
  double outlier_mads = 4.0;       ///< unitless, > 0
  double outlier_ratio = 3.0;      ///< unitless, >= 1
  /// Pixels, >= 0: never reject views fitting better than this. 0.1, not 0.5: a view exposed 33 ms
  /// off the reference's while the target moved fits to 0.2-0.5 px among views at 0.03-0.1 px
  /// (rendered sets under realistic imaging), and kept it cost up to 0.5 deg (CalibrateE2eRealistic).
  double min_outlier_rms_px = 0.1;
  int max_rejection_rounds = 3;    ///< re-solves after rejection, >= 0
  bool compute_covariance = true;  ///< 1-sigma extrinsic uncertainties from ceres::Covariance
  int num_threads = 1;             ///< Ceres threads, >= 1
  void Validate() const;
};

/// The data of a bundle adjustment.
struct BundleProblem {
  std::vector<std::string> cameras;  ///< names
  std::vector<CameraModel> models;   ///< initial intrinsics (fixed unless estimate_intrinsics)
  int reference = 0;                 ///< index of the camera whose frame is `ref`
  std::vector<CalibView> views;      ///< the detections (CalibView.pnp is not used here)
  std::vector<Isometry3> T_ref_cam;  ///< initial extrinsics, per camera
  std::map<TargetKey, Isometry3> T_ref_target;  ///< initial target poses (graph.hpp)
};

/// Residuals of one view.
struct ViewResidual {
  int view = -1;  ///< index into BundleProblem::views
  int camera = -1;
  int instant = -1;
  TimeNs t_ns = 0;
  std::string image_path;
  int points = 0;
  double rms_px = 0.0;
  double max_px = 0.0;
  bool rejected = false;
  std::string reason;  ///< why it was rejected (empty when kept)
  int rejected_in_round = -1;
  std::vector<Vec2> residuals_px;  ///< projected minus measured, per point
};

struct CameraResult {
  std::string name;
  Isometry3 T_ref_cam = Isometry3::Identity();
  CameraModel model;  ///< final intrinsics (the input when not estimated)
  double rms_px = 0.0;  ///< over the camera's active views
  int views = 0;        ///< active views
  int rejected_views = 0;
  int points = 0;
  bool covariance_ok = false;
  /// 1-sigma of the rotation of T_ref_cam about the reference's x, y, z axes (degrees) and of
  /// its translation along x, y, z (millimetres); the norms are of the 3-vectors.
  Vec3 sigma_rotation_deg = Vec3::Zero();
  Vec3 sigma_translation_mm = Vec3::Zero();
  double sigma_rotation_norm_deg() const { return sigma_rotation_deg.norm(); }
  double sigma_translation_norm_mm() const { return sigma_translation_mm.norm(); }
};

struct BundleResult {
  bool converged = false;  ///< Ceres reported a usable solution in the last round
  int rounds = 0;          ///< solves performed
  int iterations = 0;      ///< Ceres iterations over all rounds
  double initial_rms_px = 0.0;  ///< before the first solve, all views
  double final_rms_px = 0.0;    ///< after the last solve, active views
  double posterior_variance_factor = 1.0;  ///< reduced chi-square of the whitened residuals
  /// Outlier threshold of the view rejection (pixels; 0 when none was computed).
  double rejection_threshold_px = 0.0;
  std::vector<CameraResult> cameras;
  std::vector<ViewResidual> views;
  std::map<TargetKey, Isometry3> T_ref_target;
  std::string solver_report;  ///< Ceres BriefReport of the last round
  /// Joint covariance of every camera's T_ref_cam (6 rows per camera, in camera order: the
  /// rotation perturbation w about the reference's axes, radians, R = Exp(w) R_ref_cam, then the
  /// translation, metres), posterior-variance scaled, cross terms included; the reference's rows
  /// are zero. Empty when not computed (compute_covariance off or Ceres failed).
  Eigen::MatrixXd extrinsics_covariance;

  /// T_b_a = inv(T_ref_b) * T_ref_a for cameras a, b (indices).
  Isometry3 T_cam_cam(int b, int a) const { return cameras[b].T_ref_cam.inverse() * cameras[a].T_ref_cam; }
  /// Covariance of T_b_a as the perturbation (w, v) in b's frame, T_b_a = (Exp(w) R, t + v), from
  /// extrinsics_covariance (both cameras' uncertainties and their correlation). False when that
  /// is empty.
  bool PairCovariance(int b, int a, Eigen::Matrix<double, 6, 6>* cov) const;
  /// 1-sigma per axis of PairCovariance: rotation about b's axes (degrees), translation along
  /// them (millimetres).
  bool PairSigmas(int b, int a, Vec3* sigma_rotation_deg, Vec3* sigma_translation_mm) const;
};

/// Runs the adjustment. Throws fusion::UnsolvableError when a camera has no active view left.
BundleResult RunBundleAdjustment(const BundleProblem& problem, const BundleOptions& options = {});

}  // namespace fusion::calib
