#include "fusion/calib/lidar.hpp"

#include <ceres/ceres.h>
#include <ceres/normal_prior.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <cmath>

#include "fusion/core/error.hpp"
#include "solve_internal.hpp"

namespace fusion::calib {

void LidarCalibOptions::Validate() const {
  if (!(loss_scale > 0.0)) throw InputError("LidarCalibOptions.loss_scale must be > 0");
  if (!(point_sigma_m > 0.0)) throw InputError("LidarCalibOptions.point_sigma_m must be > 0");
  if (!(initial_gate_m > 0.0)) throw InputError("LidarCalibOptions.initial_gate_m must be > 0");
  if (!(board_margin_m >= 0.0)) throw InputError("LidarCalibOptions.board_margin_m must be >= 0");
  if (!(final_gate_sigmas > 0.0)) throw InputError("LidarCalibOptions.final_gate_sigmas must be > 0");
  if (!(min_gate_m > 0.0)) throw InputError("LidarCalibOptions.min_gate_m must be > 0");
  if (!(edge_exclusion_m >= 0.0)) throw InputError("LidarCalibOptions.edge_exclusion_m must be >= 0");
  if (segmentation_rounds < 1) throw InputError("LidarCalibOptions.segmentation_rounds must be >= 1");
  if (min_boards < 3) throw InputError("LidarCalibOptions.min_boards must be >= 3");
  if (min_points_per_board < 2) throw InputError("LidarCalibOptions.min_points_per_board must be >= 2");
  if (max_iterations < 1) throw InputError("LidarCalibOptions.max_iterations must be >= 1");
}

std::vector<Vec2> PointsOnBoard(const BoardScan& board, const Isometry3& T_laser_cam, double gate_m,
                                double margin_m, double edge_exclusion_m) {
  const Isometry3 T_board_laser = board.T_cam_board.inverse() * T_laser_cam.inverse();
  const double grow = margin_m - edge_exclusion_m;
  std::vector<Vec2> on;
  for (const Vec2& p : board.scan_points_laser_m) {
    const Vec3 q = T_board_laser * Vec3(p.x(), p.y(), 0.0);
    if (std::abs(q.z()) > gate_m) continue;
    if (q.x() < board.board_min_m.x() - grow || q.x() > board.board_max_m.x() + grow) continue;
    if (q.y() < board.board_min_m.y() - grow || q.y() > board.board_max_m.y() + grow) continue;
    on.push_back(p);
  }
  return on;
}

namespace {

// Parameters: angle-axis of R_laser_cam and t_laser_cam (6); the board's pose correction (w, v)
// (6): plane normal Exp(w) n0, through t0 + v (camera frame).
struct PointOnPlaneCost {
  PointOnPlaneCost(const Vec2& p_laser, const Vec3& n0_cam, const Vec3& t0_cam, double inv_sigma)
      : p_(p_laser), n0_(n0_cam), t0_(t0_cam), inv_sigma_(inv_sigma) {}
  template <typename T>
  bool operator()(const T* laser_cam, const T* board, T* residual) const {
    const T diff[3] = {T(p_.x()) - laser_cam[3], T(p_.y()) - laser_cam[4], -laser_cam[5]};
    const T inv_rot[3] = {-laser_cam[0], -laser_cam[1], -laser_cam[2]};
    T p_cam[3];
    ceres::AngleAxisRotatePoint(inv_rot, diff, p_cam);
    const T n0[3] = {T(n0_.x()), T(n0_.y()), T(n0_.z())};
    T n[3];
    ceres::AngleAxisRotatePoint(board, n0, n);
    T r = T(0.0);
    for (int i = 0; i < 3; ++i) r += n[i] * (p_cam[i] - T(t0_[i]) - board[3 + i]);
    residual[0] = r * T(inv_sigma_);
    return true;
  }
  Vec2 p_;
  Vec3 n0_, t0_;
  double inv_sigma_;
};

Isometry3 Corrected(const Isometry3& T_cam_board, const internal::Pose6& delta) {
  return internal::PerturbLeft(T_cam_board, Vec3(delta[0], delta[1], delta[2]), Vec3(delta[3], delta[4], delta[5]));
}

// Signed point-to-plane distances of the points under T_laser_cam (metres).
std::vector<double> Distances(const Isometry3& T_cam_board, const std::vector<Vec2>& points,
                              const Isometry3& T_laser_cam) {
  const Vec3 n = T_cam_board.linear().col(2);
  const double d = n.dot(T_cam_board.translation());
  const Isometry3 T_cam_laser = T_laser_cam.inverse();
  std::vector<double> out;
  for (const Vec2& p : points) out.push_back(n.dot(T_cam_laser * Vec3(p.x(), p.y(), 0.0)) - d);
  return out;
}

}  // namespace

LidarCalibResult CalibrateCameraLidar(const std::vector<BoardScan>& boards, const Isometry3& T_laser_cam_seed,
                                      const LidarCalibOptions& options) {
  options.Validate();
  LidarCalibResult result;
  internal::Pose6 params = internal::ToPose6(T_laser_cam_seed);
  std::vector<internal::Pose6> delta(boards.size(), internal::Pose6{0, 0, 0, 0, 0, 0});
  // Square-root information of each board pose with a usable covariance: prior residual
  // A (x - 0) with A^T A = C^-1 (A = L^T of C^-1 = L L^T).
  std::vector<bool> adjusted(boards.size(), false);
  std::vector<Mat6> sqrt_info(boards.size(), Mat6::Zero());
  for (size_t b = 0; b < boards.size() && options.adjust_board_poses; ++b) {
    const Mat6& C = boards[b].cov_T_cam_board;
    if (!C.allFinite() || !(C.diagonal().minCoeff() > 0.0)) continue;
    const Eigen::LLT<Mat6> llt(C.inverse());
    if (llt.info() != Eigen::Success) continue;
    sqrt_info[b] = llt.matrixL().transpose();
    adjusted[b] = sqrt_info[b].allFinite();
  }
  auto board_pose = [&](size_t b) { return Corrected(boards[b].T_cam_board, delta[b]); };
  double gate = options.initial_gate_m;
  double sigma = options.point_sigma_m;
  std::unique_ptr<ceres::Problem> last;
  std::vector<std::vector<Vec2>> assigned(boards.size());
  // Sum of squared point residuals (metres^2) and their count, over the assigned points.
  auto point_sum2 = [&](const Isometry3& T_laser_cam, int* count) {
    double s2 = 0.0;
    *count = 0;
    for (size_t b = 0; b < boards.size(); ++b)
      for (double d : Distances(board_pose(b), assigned[b], T_laser_cam)) s2 += d * d, ++*count;
    return s2;
  };
  for (int round = 0; round < options.segmentation_rounds; ++round) {
    const Isometry3 T_current = internal::FromPose6(params.data());
    int used_boards = 0;
    for (size_t b = 0; b < boards.size(); ++b) {
      BoardScan corrected = boards[b];
      corrected.T_cam_board = board_pose(b);
      assigned[b] = PointsOnBoard(corrected, T_current, gate, options.board_margin_m, options.edge_exclusion_m);
      if (static_cast<int>(assigned[b].size()) >= options.min_points_per_board) ++used_boards;
      else assigned[b].clear();
    }
    if (used_boards < options.min_boards) {
      throw UnsolvableError("camera-LiDAR calibration: only " + std::to_string(used_boards) +
                            " board(s) carry scan points, at least " + std::to_string(options.min_boards) +
                            " non-parallel boards are needed (check the seed transform and the scan)");
    }
    if (round == 0) {
      int n = 0;
      const double s2 = point_sum2(T_current, &n);
      result.initial_rms_m = n > 0 ? std::sqrt(s2 / n) : 0.0;
    }
    auto problem = std::make_unique<ceres::Problem>();
    for (size_t b = 0; b < boards.size(); ++b) {
      if (assigned[b].empty()) continue;
      const Vec3 n0 = boards[b].T_cam_board.linear().col(2);
      const Vec3 t0 = boards[b].T_cam_board.translation();
      for (const Vec2& p : assigned[b]) {
        problem->AddResidualBlock(new ceres::AutoDiffCostFunction<PointOnPlaneCost, 1, 6, 6>(
                                      new PointOnPlaneCost(p, n0, t0, 1.0 / sigma)),
                                  internal::MakeLoss(options.loss, options.loss_scale), params.data(),
                                  delta[b].data());
      }
      if (adjusted[b]) {
        problem->AddResidualBlock(new ceres::NormalPrior(sqrt_info[b], Vec6::Zero()), nullptr, delta[b].data());
      } else {
        problem->SetParameterBlockConstant(delta[b].data());
      }
    }
    ceres::Solver::Options solver_options;
    solver_options.linear_solver_type = ceres::DENSE_SCHUR;
    solver_options.max_num_iterations = options.max_iterations;
    solver_options.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, problem.get(), &summary);
    result.iterations += static_cast<int>(summary.iterations.size());
    result.converged = summary.IsSolutionUsable();
    result.solver_report = summary.BriefReport();
    last = std::move(problem);
    result.point_sigma_m = sigma;
    // Re-assign with a gate from the achieved fit; the next round weighs the points by it.
    int count = 0;
    const double s2 = point_sum2(internal::FromPose6(params.data()), &count);
    const double rms = count > 0 ? std::sqrt(s2 / count) : 0.0;
    gate = std::max(options.final_gate_sigmas * rms, options.min_gate_m);
    if (options.estimate_point_sigma && count > 6 && round + 1 < options.segmentation_rounds)
      sigma = std::max(std::sqrt(s2 / (count - 6)), 1e-6);
  }

  result.T_laser_cam = internal::FromPose6(params.data());
  result.boards.resize(boards.size());
  result.T_cam_board.resize(boards.size());
  double s2 = 0.0;
  for (size_t b = 0; b < boards.size(); ++b) {
    BoardResidual& br = result.boards[b];
    br.t_ns = boards[b].t_ns;
    result.T_cam_board[b] = board_pose(b);
    br.residuals_m = Distances(result.T_cam_board[b], assigned[b], result.T_laser_cam);
    br.points = static_cast<int>(br.residuals_m.size());
    br.used = br.points > 0;
    double b2 = 0.0;
    for (double d : br.residuals_m) b2 += d * d;
    br.rms_m = br.points > 0 ? std::sqrt(b2 / br.points) : 0.0;
    s2 += b2;
    result.points_used += br.points;
    if (br.used) ++result.boards_used;
  }
  result.rms_m = result.points_used > 0 ? std::sqrt(s2 / result.points_used) : 0.0;

  if (options.compute_covariance && last) {
    ceres::Covariance::Options cov_options;
    ceres::Covariance covariance(cov_options);
    const std::vector<std::pair<const double*, const double*>> blocks = {{params.data(), params.data()}};
    Eigen::Matrix<double, 6, 6, Eigen::RowMajor> C;
    if (covariance.Compute(blocks, last.get()) &&
        covariance.GetCovarianceBlock(params.data(), params.data(), C.data())) {
      // Without a re-estimated sigma the given one is an assumption: scale by the posterior
      // variance factor of the points instead.
      if (!options.estimate_point_sigma || options.segmentation_rounds < 2) {
        const int dof = result.points_used - 6;
        if (dof > 0) C *= s2 / (result.point_sigma_m * result.point_sigma_m) / dof;
      }
      internal::PoseSigmas(C, params, &result.sigma_rotation_deg, &result.sigma_translation_mm);
      result.covariance_ok = true;
    }
  }
  return result;
}

}  // namespace fusion::calib
