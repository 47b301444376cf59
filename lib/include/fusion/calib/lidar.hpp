#pragma once
// Camera to 2D LiDAR extrinsics from a planar board (Zhang & Pless, IROS 2004, in Ceres).
//
// At each instant the camera gives the board's plane (its pose from the markers, PnP or bundle
// adjustment) and the LiDAR's scan line crosses the board. Every scan point on the board must
// lie on that plane: n_cam . (T_cam_laser * p_laser) = d_cam. Minimising these point-on-plane
// distances over many board poses (at least three non-parallel planes) determines T_laser_cam.
// The solve is seeded by the mechanical mounting; scan points are assigned to the board by
// gating against the board's rectangle under the current estimate, and re-assigned after each
// solve.
//
// Uncertainty: the board poses come from PnP and carry errors of their own, common to every
// point of a board (a board tilted by 0.05 deg moves its points by 0.2 mm at 0.25 m; its depth
// is good to ~0.5 mm at 1.5 m, against 1 cm per range but ~1 mm per board's mean). So each board
// with a pose covariance gets a 6-DoF correction of its pose, estimated jointly with T_laser_cam
// under a Gaussian prior of that covariance (equivalent to adjusting the board poses against
// their corners, linearised); the reported covariance of T_laser_cam is the marginal of that
// joint problem and so includes the board-pose error. The range sigma is estimated from the
// point residuals of the previous round.
#include <string>
#include <vector>

#include "fusion/calib/bundle.hpp"
#include "fusion/calib/pnp.hpp"
#include "fusion/core/time.hpp"
#include "fusion/core/types.hpp"

namespace fusion::calib {

/// One instant: the board seen by the camera, and the whole scan of that instant.
struct BoardScan {
  TimeNs t_ns = 0;
  Isometry3 T_cam_board = Isometry3::Identity();  ///< board plane = board frame's z = 0
  /// Board rectangle in its own frame (metres): x in [min.x, max.x], y in [min.y, max.y].
  Vec2 board_min_m = Vec2::Zero();
  Vec2 board_max_m = Vec2::Zero();
  std::vector<Vec2> scan_points_laser_m;  ///< every valid return of the scan, laser frame (z = 0)
  /// Covariance of T_cam_board as a perturbation (w, v): the true pose is
  /// (Exp(w) * R_cam_board, t_cam_board + v), w in radians about the camera's axes, v in
  /// metres (calib::PoseCovariance of the board's PnP). Zero: the pose is taken as exact.
  Mat6 cov_T_cam_board = Mat6::Zero();
};

struct LidarCalibOptions {
  RobustLoss loss = RobustLoss::kHuber;  ///< robust loss on the whitened point-to-plane distance
  double loss_scale = 2.0;               ///< in sigmas, > 0
  double point_sigma_m = 0.01;           ///< 1-sigma range noise of the LiDAR (metres), > 0
  /// Re-estimate the range sigma from the point residuals after each round (the first round
  /// uses point_sigma_m); false keeps point_sigma_m throughout.
  bool estimate_point_sigma = true;
  /// Adjust every board pose that has a covariance jointly, under its prior (see the top).
  bool adjust_board_poses = true;
  /// First assignment of scan points to the board: at most this far from the board plane
  /// (metres) and inside the rectangle grown by board_margin_m, under the seed.
  double initial_gate_m = 0.10;
  double board_margin_m = 0.0;  ///< metres, >= 0 (negative would cut the board's edges)
  /// Later assignments use max(final_gate_sigmas * rms, min_gate_m) (unitless, metres).
  double final_gate_sigmas = 3.0;
  double min_gate_m = 0.02;
  /// Points within this of the rectangle's edge are not used (metres): mixed pixels.
  double edge_exclusion_m = 0.01;
  int segmentation_rounds = 3;  ///< assign-then-solve rounds, >= 1
  int min_boards = 3;           ///< boards with points needed (>= 3: three planes fix 6 DoF)
  int min_points_per_board = 3; ///< fewer points on a board: the board is not used (>= 2)
  int max_iterations = 100;     ///< Ceres iterations per solve, >= 1
  bool compute_covariance = true;
  void Validate() const;
};

struct BoardResidual {
  TimeNs t_ns = 0;
  int points = 0;
  double rms_m = 0.0;
  std::vector<double> residuals_m;  ///< signed point-to-plane distances
  bool used = false;                ///< enough points on the board
};

struct LidarCalibResult {
  bool converged = false;
  Isometry3 T_laser_cam = Isometry3::Identity();
  double initial_rms_m = 0.0;  ///< at the seed, first assignment
  double rms_m = 0.0;          ///< final, over all used points
  int boards_used = 0;
  int points_used = 0;
  int iterations = 0;
  std::vector<BoardResidual> boards;  ///< per input board
  /// Per input board, its pose after the joint adjustment (the input when not adjusted).
  std::vector<Isometry3> T_cam_board;
  double point_sigma_m = 0.0;  ///< range sigma of the last round (estimated or given), metres
  bool covariance_ok = false;
  /// 1-sigma of T_laser_cam's rotation about the laser's x, y, z axes (degrees) and of its
  /// translation (millimetres), including the board-pose error when the boards carry
  /// covariances and adjust_board_poses is set.
  Vec3 sigma_rotation_deg = Vec3::Zero();
  Vec3 sigma_translation_mm = Vec3::Zero();
  std::string solver_report;
};

/// Estimates T_laser_cam. Throws UnsolvableError when fewer than min_boards boards carry
/// scan points (the plane constraints cannot fix all 6 degrees of freedom).
LidarCalibResult CalibrateCameraLidar(const std::vector<BoardScan>& boards, const Isometry3& T_laser_cam_seed,
                                      const LidarCalibOptions& options = {});

/// The scan points (laser frame) assigned to a board under T_laser_cam: within gate_m of its
/// plane and inside its rectangle grown by margin_m and shrunk by edge_exclusion_m.
std::vector<Vec2> PointsOnBoard(const BoardScan& board, const Isometry3& T_laser_cam, double gate_m,
                                double margin_m, double edge_exclusion_m);

}  // namespace fusion::calib
