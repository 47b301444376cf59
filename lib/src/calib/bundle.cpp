#include "fusion/calib/bundle.hpp"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <numeric>
#include <set>
#include <sstream>

#include "fusion/core/error.hpp"
#include "solve_internal.hpp"

namespace fusion::calib {

RobustLoss ParseRobustLoss(const std::string& name) {
  if (name == "none") return RobustLoss::kNone;
  if (name == "huber") return RobustLoss::kHuber;
  if (name == "cauchy") return RobustLoss::kCauchy;
  throw InputError("--loss: unknown robust loss '" + name + "' (expected none, huber or cauchy)");
}

std::string ToString(RobustLoss loss) {
  switch (loss) {
    case RobustLoss::kNone: return "none";
    case RobustLoss::kHuber: return "huber";
    case RobustLoss::kCauchy: return "cauchy";
  }
  return "none";
}

void BundleOptions::Validate() const {
  if (!(loss_scale > 0.0)) throw InputError("BundleOptions.loss_scale must be > 0");
  if (max_iterations < 1) throw InputError("BundleOptions.max_iterations must be >= 1");
  if (!(function_tolerance > 0.0)) throw InputError("BundleOptions.function_tolerance must be > 0");
  if (!(outlier_mads > 0.0)) throw InputError("BundleOptions.outlier_mads must be > 0");
  if (!(outlier_ratio >= 1.0)) throw InputError("BundleOptions.outlier_ratio must be >= 1");
  if (!(min_outlier_rms_px >= 0.0)) throw InputError("BundleOptions.min_outlier_rms_px must be >= 0");
  if (max_rejection_rounds < 0) throw InputError("BundleOptions.max_rejection_rounds must be >= 0");
  if (num_threads < 1) throw InputError("BundleOptions.num_threads must be >= 1");
}

using internal::FromPose6;
using internal::Median;
using internal::Pose6;
using internal::ToPose6;

namespace {

// Parameter block layouts.
constexpr int kPoseSize = 6;        // angle-axis (3) of R_ref_x, then t_ref_x (3), metres
constexpr int kIntrinsicsSize = 4;  // fx, fy, cx, cy
constexpr int kDistortionSize = 5;  // fusion::CameraModel::coeffs

// The same distortion as fusion::CameraModel::Distort, templated for automatic derivatives.
template <typename T>
void DistortT(DistortionModel model, const T* d, const T& x, const T& y, T* xd, T* yd) {
  switch (model) {
    case DistortionModel::kNone:
      *xd = x, *yd = y;
      return;
    case DistortionModel::kRadTan: {
      const T r2 = x * x + y * y;
      const T radial = T(1.0) + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
      *xd = x * radial + T(2.0) * d[2] * x * y + d[3] * (r2 + T(2.0) * x * x);
      *yd = y * radial + d[2] * (r2 + T(2.0) * y * y) + T(2.0) * d[3] * x * y;
      return;
    }
    case DistortionModel::kEquidistant: {
      const T r2 = x * x + y * y;
      if (r2 < T(1e-24)) {
        *xd = x, *yd = y;
        return;
      }
      const T r = ceres::sqrt(r2);
      const T th = ceres::atan(r);
      const T th2 = th * th;
      const T thd = th * (T(1.0) + th2 * (d[0] + th2 * (d[1] + th2 * (d[2] + th2 * d[3]))));
      *xd = x * thd / r, *yd = y * thd / r;
      return;
    }
    case DistortionModel::kRationalPolynomial:
    case DistortionModel::kInverseBrownConrady:
      break;  // rejected by RunBundleAdjustment before any cost is built
  }
  *xd = x, *yd = y;
}

struct ReprojectionCost {
  ReprojectionCost(const Vec3& p_target, const Vec2& uv, double inv_sigma, DistortionModel model)
      : p_target_(p_target), uv_(uv), inv_sigma_(inv_sigma), model_(model) {}

  template <typename T>
  bool operator()(const T* ref_cam, const T* ref_target, const T* K, const T* D, T* residual) const {
    const T p[3] = {T(p_target_.x()), T(p_target_.y()), T(p_target_.z())};
    T p_ref[3];
    ceres::AngleAxisRotatePoint(ref_target, p, p_ref);
    for (int i = 0; i < 3; ++i) p_ref[i] += ref_target[3 + i];
    const T d[3] = {p_ref[0] - ref_cam[3], p_ref[1] - ref_cam[4], p_ref[2] - ref_cam[5]};
    const T inv_rot[3] = {-ref_cam[0], -ref_cam[1], -ref_cam[2]};
    T p_cam[3];
    ceres::AngleAxisRotatePoint(inv_rot, d, p_cam);
    if (p_cam[2] <= T(1e-9)) return false;  // behind the camera: the step is rejected
    T xd = p_cam[0], yd = p_cam[1];
    DistortT(model_, D, p_cam[0] / p_cam[2], p_cam[1] / p_cam[2], &xd, &yd);
    residual[0] = (K[0] * xd + K[2] - T(uv_.x())) * T(inv_sigma_);
    residual[1] = (K[1] * yd + K[3] - T(uv_.y())) * T(inv_sigma_);
    return true;
  }

  Vec3 p_target_;
  Vec2 uv_;
  double inv_sigma_;
  DistortionModel model_;
};

// Whether every camera reaches the reference through target nodes of the active views.
bool AllConnected(const BundleProblem& problem, const std::vector<bool>& active) {
  const int n_cam = static_cast<int>(problem.cameras.size());
  std::map<TargetKey, int> node_index;
  std::vector<int> parent(n_cam);
  std::iota(parent.begin(), parent.end(), 0);
  std::function<int(int)> find = [&](int x) { return parent[x] == x ? x : parent[x] = find(parent[x]); };
  for (size_t v = 0; v < problem.views.size(); ++v) {
    if (!active[v]) continue;
    for (const auto& t : problem.views[v].image.targets) {
      const TargetKey key{problem.views[v].instant, t.target_id};
      auto it = node_index.find(key);
      if (it == node_index.end()) {
        it = node_index.emplace(key, static_cast<int>(parent.size())).first;
        parent.push_back(static_cast<int>(parent.size()));
      }
      parent[find(it->second)] = find(problem.views[v].camera);
    }
  }
  for (int c = 0; c < n_cam; ++c)
    if (find(c) != find(problem.reference)) return false;
  return true;
}

}  // namespace

bool BundleResult::PairCovariance(int b, int a, Eigen::Matrix<double, 6, 6>* cov) const {
  const int n = static_cast<int>(cameras.size());
  if (extrinsics_covariance.rows() != 6 * n || a < 0 || b < 0 || a >= n || b >= n) return false;
  // Numerical Jacobian of T_b_a's perturbation with respect to the two cameras' perturbations
  // (exact to ~1e-9 relative: the map is smooth and the step tiny).
  const Isometry3 T0 = T_cam_cam(b, a);
  auto perturbed = [&](int cam, const Eigen::Matrix<double, 6, 1>& d) {
    return internal::PerturbLeft(cameras[cam].T_ref_cam, d.head<3>(), d.tail<3>());
  };
  auto error = [&](const Isometry3& T) {
    const Eigen::AngleAxisd aa(T.linear() * T0.linear().transpose());
    Eigen::Matrix<double, 6, 1> e;
    e.head<3>() = aa.angle() * aa.axis();
    e.tail<3>() = T.translation() - T0.translation();
    return e;
  };
  constexpr double kStep = 1e-7;
  Eigen::Matrix<double, 6, 12> J;
  for (int k = 0; k < 12; ++k) {
    Eigen::Matrix<double, 6, 1> d = Eigen::Matrix<double, 6, 1>::Zero();
    d[k % 6] = kStep;
    const bool is_a = k < 6;
    const Isometry3 plus = is_a ? perturbed(b, Eigen::Matrix<double, 6, 1>::Zero()).inverse() * perturbed(a, d)
                                : perturbed(b, d).inverse() * cameras[a].T_ref_cam;
    d = -d;
    const Isometry3 minus = is_a ? cameras[b].T_ref_cam.inverse() * perturbed(a, d)
                                 : perturbed(b, d).inverse() * cameras[a].T_ref_cam;
    J.col(k) = (error(plus) - error(minus)) / (2.0 * kStep);
  }
  Eigen::Matrix<double, 12, 12> C;
  C.topLeftCorner<6, 6>() = extrinsics_covariance.block<6, 6>(6 * a, 6 * a);
  C.topRightCorner<6, 6>() = extrinsics_covariance.block<6, 6>(6 * a, 6 * b);
  C.bottomLeftCorner<6, 6>() = extrinsics_covariance.block<6, 6>(6 * b, 6 * a);
  C.bottomRightCorner<6, 6>() = extrinsics_covariance.block<6, 6>(6 * b, 6 * b);
  *cov = J * C * J.transpose();
  return true;
}

bool BundleResult::PairSigmas(int b, int a, Vec3* sigma_rotation_deg, Vec3* sigma_translation_mm) const {
  Eigen::Matrix<double, 6, 6> C;
  if (!PairCovariance(b, a, &C)) return false;
  for (int i = 0; i < 3; ++i) {
    (*sigma_rotation_deg)[i] = RadToDeg(std::sqrt(std::max(0.0, C(i, i))));
    (*sigma_translation_mm)[i] = 1e3 * std::sqrt(std::max(0.0, C(3 + i, 3 + i)));
  }
  return true;
}

BundleResult RunBundleAdjustment(const BundleProblem& problem, const BundleOptions& options) {
  options.Validate();
  const int n_cam = static_cast<int>(problem.cameras.size());
  FUSION_CHECK(static_cast<int>(problem.models.size()) == n_cam, "BundleProblem: one model per camera");
  FUSION_CHECK(static_cast<int>(problem.T_ref_cam.size()) == n_cam, "BundleProblem: one T_ref_cam per camera");
  FUSION_CHECK(problem.reference >= 0 && problem.reference < n_cam, "BundleProblem: reference out of range");
  for (int c = 0; c < n_cam; ++c) {
    const DistortionModel dm = problem.models[c].distortion;
    if (dm != DistortionModel::kNone && dm != DistortionModel::kRadTan && dm != DistortionModel::kEquidistant)
      throw InputError("calibration: camera " + problem.cameras[c] + " has distortion model " + ToString(dm) +
                       "; the bundle adjustment refines none, radtan or equidistant (give it one of those)");
  }

  // Parameter storage (kept across rounds: each round starts from the last solution).
  std::vector<Pose6> cam_pose(n_cam);
  std::vector<std::array<double, kIntrinsicsSize>> intrinsics(n_cam);
  std::vector<std::array<double, kDistortionSize>> distortion(n_cam);
  for (int c = 0; c < n_cam; ++c) {
    cam_pose[c] = ToPose6(c == problem.reference ? Isometry3::Identity() : problem.T_ref_cam[c]);
    const CameraModel& m = problem.models[c];
    intrinsics[c] = {m.fx, m.fy, m.cx, m.cy};
    for (int i = 0; i < kDistortionSize; ++i) distortion[c][i] = m.coeffs[i];
  }
  std::map<TargetKey, Pose6> target_pose;
  for (const auto& view : problem.views)
    for (const auto& t : view.image.targets) {
      const TargetKey key{view.instant, t.target_id};
      const auto it = problem.T_ref_target.find(key);
      FUSION_CHECK(it != problem.T_ref_target.end(), "BundleProblem: a target node has no initial pose");
      target_pose[key] = ToPose6(it->second);
    }

  auto current_model = [&](int c) {
    CameraModel m = problem.models[c];
    m.fx = intrinsics[c][0], m.fy = intrinsics[c][1], m.cx = intrinsics[c][2], m.cy = intrinsics[c][3];
    for (int i = 0; i < kDistortionSize; ++i) m.coeffs[i] = distortion[c][i];
    return m;
  };

  BundleResult result;
  result.views.resize(problem.views.size());
  std::vector<bool> active(problem.views.size(), true);

  // Residuals of every view with the current parameters (full camera model, pixels).
  auto evaluate_views = [&]() {
    for (size_t v = 0; v < problem.views.size(); ++v) {
      const CalibView& view = problem.views[v];
      ViewResidual& r = result.views[v];
      r.view = static_cast<int>(v);
      r.camera = view.camera;
      r.instant = view.instant;
      r.t_ns = view.image.t_ns;
      r.image_path = view.image.image_path;
      r.residuals_px.clear();
      const CameraModel model = current_model(view.camera);
      const Isometry3 T_cam_ref = FromPose6(cam_pose[view.camera].data()).inverse();
      double sum2 = 0.0, max_e = 0.0;
      for (const auto& t : view.image.targets) {
        const Isometry3 T_cam_target = T_cam_ref * FromPose6(target_pose.at({view.instant, t.target_id}).data());
        for (size_t i = 0; i < t.pixels.size(); ++i) {
          const auto uv = model.Project(T_cam_target * t.points_target_m[i]);
          const Vec2 e = uv ? Vec2(*uv - t.pixels[i]) : Vec2(1e3, 1e3);
          r.residuals_px.push_back(e);
          sum2 += e.squaredNorm();
          max_e = std::max(max_e, e.norm());
        }
      }
      r.points = static_cast<int>(r.residuals_px.size());
      r.rms_px = r.points > 0 ? std::sqrt(sum2 / r.points) : 0.0;
      r.max_px = max_e;
    }
  };
  auto pooled_rms = [&](int camera) {
    double sum2 = 0.0;
    int n = 0;
    for (size_t v = 0; v < problem.views.size(); ++v) {
      if (!active[v] || (camera >= 0 && problem.views[v].camera != camera)) continue;
      sum2 += result.views[v].rms_px * result.views[v].rms_px * result.views[v].points;
      n += result.views[v].points;
    }
    return n > 0 ? std::sqrt(sum2 / n) : 0.0;
  };
  evaluate_views();
  result.initial_rms_px = pooled_rms(-1);

  std::unique_ptr<ceres::Problem> last_problem;
  for (int round = 0; round <= options.max_rejection_rounds; ++round) {
    for (int c = 0; c < n_cam; ++c) {
      const bool seen = std::any_of(problem.views.begin(), problem.views.end(), [&](const CalibView& v) {
        return v.camera == c && active[&v - problem.views.data()] && !v.image.targets.empty();
      });
      if (!seen) throw UnsolvableError("camera " + problem.cameras[c] + " has no usable view left for bundle adjustment");
    }
    ceres::Problem::Options problem_options;
    problem_options.loss_function_ownership = ceres::TAKE_OWNERSHIP;
    auto ceres_problem = std::make_unique<ceres::Problem>(problem_options);
    int free_parameters = 0;
    std::set<const double*> added;
    for (size_t v = 0; v < problem.views.size(); ++v) {
      if (!active[v]) continue;
      const CalibView& view = problem.views[v];
      const int c = view.camera;
      for (const auto& t : view.image.targets) {
        double* tgt = target_pose.at({view.instant, t.target_id}).data();
        const double inv_sigma = 1.0 / std::max(t.sigma_px, 1e-6);
        for (size_t i = 0; i < t.pixels.size(); ++i) {
          auto* cost = new ceres::AutoDiffCostFunction<ReprojectionCost, 2, kPoseSize, kPoseSize, kIntrinsicsSize,
                                                       kDistortionSize>(
              new ReprojectionCost(t.points_target_m[i], t.pixels[i], inv_sigma, problem.models[c].distortion));
          ceres_problem->AddResidualBlock(cost, internal::MakeLoss(options.loss, options.loss_scale), cam_pose[c].data(), tgt, intrinsics[c].data(),
                                          distortion[c].data());
        }
        if (added.insert(tgt).second) free_parameters += kPoseSize;
      }
    }
    for (int c = 0; c < n_cam; ++c) {
      if (!ceres_problem->HasParameterBlock(cam_pose[c].data())) continue;
      if (c == problem.reference) ceres_problem->SetParameterBlockConstant(cam_pose[c].data());
      else free_parameters += kPoseSize;
      const DistortionModel dm = problem.models[c].distortion;
      if (!options.estimate_intrinsics) {
        ceres_problem->SetParameterBlockConstant(intrinsics[c].data());
        ceres_problem->SetParameterBlockConstant(distortion[c].data());
        continue;
      }
      free_parameters += kIntrinsicsSize;
      if (dm == DistortionModel::kNone) {
        ceres_problem->SetParameterBlockConstant(distortion[c].data());
      } else if (dm == DistortionModel::kEquidistant) {
        ceres_problem->SetManifold(distortion[c].data(), new ceres::SubsetManifold(kDistortionSize, {4}));
        free_parameters += 4;
      } else {
        free_parameters += kDistortionSize;
      }
    }

    ceres::Solver::Options solver_options;
    solver_options.linear_solver_type = ceres::SPARSE_SCHUR;
    solver_options.max_num_iterations = options.max_iterations;
    solver_options.function_tolerance = options.function_tolerance;
    solver_options.num_threads = options.num_threads;
    solver_options.logging_type = ceres::SILENT;
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, ceres_problem.get(), &summary);
    ++result.rounds;
    result.iterations += static_cast<int>(summary.iterations.size());
    result.converged = summary.IsSolutionUsable();
    result.solver_report = summary.BriefReport();
    const int dof = ceres_problem->NumResiduals() - free_parameters;
    double chi2 = 0.0;
    ceres::Problem::EvaluateOptions eval;
    std::vector<double> residuals;
    ceres_problem->Evaluate(eval, nullptr, &residuals, nullptr, nullptr);
    for (double r : residuals) chi2 += r * r;
    result.posterior_variance_factor = dof > 0 ? chi2 / dof : 1.0;
    last_problem = std::move(ceres_problem);

    evaluate_views();
    if (!options.reject_outliers || round == options.max_rejection_rounds) break;
    std::vector<double> rms;
    for (size_t v = 0; v < problem.views.size(); ++v)
      if (active[v]) rms.push_back(result.views[v].rms_px);
    const double med = Median(rms);
    std::vector<double> dev;
    for (double r : rms) dev.push_back(std::abs(r - med));
    const double mad = 1.4826 * Median(dev);
    // The threshold comes from the first solve, whose robust statistics already discount the
    // outliers; recomputing it after each rejection would tighten it round after round and
    // eat into the good views.
    if (round == 0) {
      result.rejection_threshold_px =
          std::max({med + options.outlier_mads * mad, options.outlier_ratio * med, options.min_outlier_rms_px});
    }
    const double threshold = result.rejection_threshold_px;
    std::vector<size_t> candidates;
    for (size_t v = 0; v < problem.views.size(); ++v)
      if (active[v] && result.views[v].rms_px > threshold) candidates.push_back(v);
    std::sort(candidates.begin(), candidates.end(),
              [&](size_t a, size_t b) { return result.views[a].rms_px > result.views[b].rms_px; });
    int rejected_now = 0;
    for (size_t v : candidates) {
      active[v] = false;
      if (!AllConnected(problem, active)) {
        active[v] = true;  // the only link of a camera: keep it, the report shows its RMS
        continue;
      }
      std::ostringstream why;
      why.precision(3);
      why << "rms " << result.views[v].rms_px << " px > threshold " << threshold << " px (median " << med
          << " px, robust sigma " << mad << " px of " << rms.size() << " views, round " << round + 1 << ")";
      result.views[v].rejected = true;
      result.views[v].reason = why.str();
      result.views[v].rejected_in_round = round + 1;
      ++rejected_now;
    }
    if (rejected_now == 0) break;
  }

  // Results per camera.
  result.final_rms_px = pooled_rms(-1);
  result.cameras.resize(n_cam);
  for (int c = 0; c < n_cam; ++c) {
    CameraResult& cr = result.cameras[c];
    cr.name = problem.cameras[c];
    cr.T_ref_cam = c == problem.reference ? Isometry3::Identity() : FromPose6(cam_pose[c].data());
    cr.model = current_model(c);
    cr.rms_px = pooled_rms(c);
    for (size_t v = 0; v < problem.views.size(); ++v) {
      if (problem.views[v].camera != c) continue;
      if (active[v]) ++cr.views, cr.points += result.views[v].points;
      else ++cr.rejected_views;
    }
  }
  for (const auto& [key, pose] : target_pose) result.T_ref_target[key] = FromPose6(pose.data());

  if (options.compute_covariance && last_problem) {
    ceres::Covariance::Options cov_options;
    cov_options.num_threads = options.num_threads;
    ceres::Covariance covariance(cov_options);
    std::vector<std::pair<const double*, const double*>> blocks;
    for (int c = 0; c < n_cam; ++c)
      if (c != problem.reference && last_problem->HasParameterBlock(cam_pose[c].data()))
        blocks.emplace_back(cam_pose[c].data(), cam_pose[c].data());
    std::vector<int> free_cams;
    for (int c = 0; c < n_cam; ++c)
      if (c != problem.reference && last_problem->HasParameterBlock(cam_pose[c].data())) free_cams.push_back(c);
    for (size_t i = 0; i < free_cams.size(); ++i)
      for (size_t k = i + 1; k < free_cams.size(); ++k)
        blocks.emplace_back(cam_pose[free_cams[i]].data(), cam_pose[free_cams[k]].data());
    if (!blocks.empty() && covariance.Compute(blocks, last_problem.get())) {
      // Joint covariance in the tangent convention of extrinsics_covariance: d(angle-axis) maps
      // to the rotation perturbation about the reference's axes by the left Jacobian.
      result.extrinsics_covariance = Eigen::MatrixXd::Zero(6 * n_cam, 6 * n_cam);
      bool all_blocks = true;
      auto tangent = [&](int c) {
        Eigen::Matrix<double, 6, 6> G = Eigen::Matrix<double, 6, 6>::Identity();
        G.topLeftCorner<3, 3>() = internal::LeftJacobianSo3(Vec3(cam_pose[c][0], cam_pose[c][1], cam_pose[c][2]));
        return G;
      };
      for (int c : free_cams)
        for (int d : free_cams) {
          if (d < c) continue;
          Eigen::Matrix<double, 6, 6, Eigen::RowMajor> B;
          if (!covariance.GetCovarianceBlock(cam_pose[c].data(), cam_pose[d].data(), B.data())) {
            all_blocks = false;
            continue;
          }
          const Eigen::Matrix<double, 6, 6> T = result.posterior_variance_factor * tangent(c) * B * tangent(d).transpose();
          result.extrinsics_covariance.block<6, 6>(6 * c, 6 * d) = T;
          result.extrinsics_covariance.block<6, 6>(6 * d, 6 * c) = T.transpose();
        }
      if (!all_blocks) result.extrinsics_covariance.resize(0, 0);
      for (int c = 0; c < n_cam; ++c) {
        if (c == problem.reference || !last_problem->HasParameterBlock(cam_pose[c].data())) continue;
        Eigen::Matrix<double, 6, 6, Eigen::RowMajor> C;
        if (!covariance.GetCovarianceBlock(cam_pose[c].data(), cam_pose[c].data(), C.data())) continue;
        C *= result.posterior_variance_factor;
        CameraResult& cr = result.cameras[c];
        internal::PoseSigmas(C, cam_pose[c], &cr.sigma_rotation_deg, &cr.sigma_translation_mm);
        cr.covariance_ok = true;
      }
    }
    result.cameras[problem.reference].covariance_ok = true;  // the gauge: exact by definition
  }
  return result;
}

}  // namespace fusion::calib
