// Bundle adjustment: accuracy on the paper's rig against ground truth, outlier-view rejection,
// uncertainty that matches the actual errors, intrinsics estimation, the equidistant model.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "calib/synthetic_rig.hpp"
#include "fusion/calib/calibrate.hpp"

namespace fusion::calib {
namespace {

using testing::MakeSyntheticSet;
using testing::RotationErrorDeg;
using testing::SyntheticOptions;
using testing::TranslationErrorMm;

// Issue 4's acceptance on 24 instants of one 0.16 m marker.
constexpr double kPairRotationToleranceDeg = 0.2;
constexpr double kPairTranslationToleranceMm = 5.0;
// Corner noise of the accuracy tests: the edge-line refinement's error on rendered markers
// (tests/calib/test_detect*.cpp) is about 0.1 px; 0.3 px elsewhere (pessimistic).
constexpr double kRefinedCornerNoisePx = 0.12;

Isometry3 TrueRightLeft(const testing::SyntheticSet& s) { return s.T_ref_cam[2].inverse() * s.T_ref_cam[1]; }

TEST(Bundle, PaperRigPairWithinIssueTolerances) {
  SyntheticOptions o;
  o.seed = 21;
  o.noise_px = kRefinedCornerNoisePx;
  const auto set = MakeSyntheticSet(o);
  ASSERT_EQ(set.T_ref_target.size(), 24u);
  const CalibrationResult r = CalibrateRig(set.names, set.models, set.observations);
  const Isometry3 T = r.T_cam_cam("cam_right", "cam_left");
  const double rot = RotationErrorDeg(T, TrueRightLeft(set));
  const double trans = TranslationErrorMm(T, TrueRightLeft(set));
  std::printf("synthetic 24 instants, %.2f px: T_cam_right_cam_left error %.3f deg, %.2f mm; rms %.3f px; "
              "sigma left %.3f deg %.2f mm\n",
              o.noise_px, rot, trans, r.bundle.final_rms_px, r.bundle.cameras[1].sigma_rotation_norm_deg(),
              r.bundle.cameras[1].sigma_translation_norm_mm());
  EXPECT_LT(rot, kPairRotationToleranceDeg);
  EXPECT_LT(trans, kPairTranslationToleranceMm);
  EXPECT_TRUE(r.bundle.converged);
  // Per-point RMS of pure noise is sqrt(2) sigma, shrunk by the fitted degrees of freedom.
  int points = 0;
  for (const auto& c : r.bundle.cameras) points += c.points;
  const double params = 6.0 * r.bundle.T_ref_target.size() + 6.0 * 2;
  const double expected_rms_px = o.noise_px * std::sqrt(2.0) * std::sqrt(1.0 - params / (2.0 * points));
  constexpr double kRmsTolerancePx = 0.02;
  EXPECT_NEAR(r.bundle.final_rms_px, expected_rms_px, kRmsTolerancePx);
  for (const auto& c : r.bundle.cameras) EXPECT_TRUE(c.covariance_ok) << c.name;
}

TEST(Bundle, BundleAdjustmentBeatsTheInitialChain) {
  // The graph's chained single-view averages are the starting point; the joint adjustment must
  // improve on them (averaged over seeds so that one lucky start cannot pass the test).
  double init_rot = 0, ba_rot = 0, init_trans = 0, ba_trans = 0;
  constexpr int kSeeds = 5;
  for (unsigned seed = 1; seed <= kSeeds; ++seed) {
    SyntheticOptions o;
    o.seed = 100 + seed;
    const auto set = MakeSyntheticSet(o);
    const CalibrationResult r = CalibrateRig(set.names, set.models, set.observations);
    const Isometry3 truth = TrueRightLeft(set);
    const Isometry3 init = r.graph.T_ref_cam[2].inverse() * r.graph.T_ref_cam[1];
    init_rot += RotationErrorDeg(init, truth) / kSeeds;
    init_trans += TranslationErrorMm(init, truth) / kSeeds;
    ba_rot += RotationErrorDeg(r.T_cam_cam("cam_right", "cam_left"), truth) / kSeeds;
    ba_trans += TranslationErrorMm(r.T_cam_cam("cam_right", "cam_left"), truth) / kSeeds;
  }
  std::printf("mean over %d seeds: graph init %.3f deg %.2f mm -> bundle %.3f deg %.2f mm\n", kSeeds, init_rot,
              init_trans, ba_rot, ba_trans);
  EXPECT_LT(ba_rot, init_rot);
  EXPECT_LT(ba_trans, init_trans);
}

TEST(Bundle, RejectsACorruptedViewAndStaysAccurate) {
  SyntheticOptions o;
  o.seed = 22;
  auto set = MakeSyntheticSet(o);
  // A view of cam_left whose corners are off by several pixels in a non-rigid pattern (a bad
  // detection): it must be rejected with a reason, and the pair must stay within tolerance.
  int corrupted = -1;
  for (size_t i = 0; i < set.observations.size(); ++i) {
    if (set.observations[i].camera != "cam_left") continue;
    auto& px = set.observations[i].targets[0].pixels;
    px[0] += Vec2(6.0, -4.0);
    px[2] += Vec2(-5.0, 3.0);
    corrupted = static_cast<int>(i);
    break;
  }
  ASSERT_GE(corrupted, 0);
  const CalibrationResult r = CalibrateRig(set.names, set.models, set.observations);
  int rejected = 0;
  bool corrupted_rejected = false;
  for (const auto& v : r.bundle.views) {
    if (!v.rejected) continue;
    ++rejected;
    EXPECT_FALSE(v.reason.empty());
    if (r.views[v.view].image.image_path == set.observations[corrupted].image_path) corrupted_rejected = true;
  }
  EXPECT_TRUE(corrupted_rejected);
  EXPECT_LE(rejected, 3) << "clean views must not be rejected wholesale";
  EXPECT_LT(RotationErrorDeg(r.T_cam_cam("cam_right", "cam_left"), TrueRightLeft(set)), kPairRotationToleranceDeg);
  EXPECT_LT(TranslationErrorMm(r.T_cam_cam("cam_right", "cam_left"), TrueRightLeft(set)), kPairTranslationToleranceMm);
}

TEST(Bundle, UncertaintyMatchesActualErrors) {
  // Normalised errors (error / reported sigma, per axis, of cam_left's T_ref_cam and of the
  // pair T_cam_right_cam_left) over seeds: their RMS must be near 1 if the covariance is right.
  constexpr int kSeeds = 16;
  double z2_rot = 0.0, z2_trans = 0.0, pz2_rot = 0.0, pz2_trans = 0.0;
  double pair_rot2 = 0.0, pair_sigma_rot2 = 0.0;
  int n = 0;
  for (unsigned seed = 0; seed < kSeeds; ++seed) {
    SyntheticOptions o;
    o.seed = 300 + seed;
    const auto set = MakeSyntheticSet(o);
    CalibrateOptions options;
    options.bundle.loss = RobustLoss::kNone;  // the covariance is that of plain least squares
    options.bundle.reject_outliers = false;
    const CalibrationResult r = CalibrateRig(set.names, set.models, set.observations, options);
    const CameraResult& c = r.bundle.cameras[1];
    ASSERT_TRUE(c.covariance_ok);
    const Mat3 dR = c.T_ref_cam.linear() * set.T_ref_cam[1].linear().transpose();  // left perturbation
    const Eigen::AngleAxisd aa(dR);
    const Vec3 phi_deg = RadToDeg(aa.angle()) * aa.axis();
    const Vec3 dt_mm = 1e3 * (c.T_ref_cam.translation() - set.T_ref_cam[1].translation());
    // The pair: T_b_a = (Exp(w) R, t + v) in cam_right's frame.
    const Isometry3 T = r.T_cam_cam("cam_right", "cam_left");
    const Isometry3 T_true = TrueRightLeft(set);
    Vec3 ps_rot, ps_trans;
    ASSERT_TRUE(r.bundle.PairSigmas(2, 1, &ps_rot, &ps_trans));
    const Eigen::AngleAxisd paa(T.linear() * T_true.linear().transpose());
    const Vec3 pphi_deg = RadToDeg(paa.angle()) * paa.axis();
    const Vec3 pdt_mm = 1e3 * (T.translation() - T_true.translation());
    // Every seed within 3 sigma (norms: P(|e| > 3 sqrt(trace C)) < 1 % for any 3D Gaussian).
    EXPECT_LT(pphi_deg.norm(), 3.0 * ps_rot.norm()) << "seed " << o.seed;
    EXPECT_LT(pdt_mm.norm(), 3.0 * ps_trans.norm()) << "seed " << o.seed;
    pair_rot2 += pphi_deg.squaredNorm();
    pair_sigma_rot2 += ps_rot.squaredNorm();
    for (int i = 0; i < 3; ++i) {
      z2_rot += std::pow(phi_deg[i] / c.sigma_rotation_deg[i], 2);
      z2_trans += std::pow(dt_mm[i] / c.sigma_translation_mm[i], 2);
      pz2_rot += std::pow(pphi_deg[i] / ps_rot[i], 2);
      pz2_trans += std::pow(pdt_mm[i] / ps_trans[i], 2);
      ++n;
    }
  }
  const double z_rot = std::sqrt(z2_rot / n), z_trans = std::sqrt(z2_trans / n);
  const double pz_rot = std::sqrt(pz2_rot / n), pz_trans = std::sqrt(pz2_trans / n);
  std::printf("normalised error RMS over %d seeds: cam_left rotation %.2f, translation %.2f; pair rotation %.2f, "
              "translation %.2f (1 = calibrated); pair RMS error %.4f deg vs RMS sigma %.4f deg\n",
              kSeeds, z_rot, z_trans, pz_rot, pz_trans, std::sqrt(pair_rot2 / kSeeds),
              std::sqrt(pair_sigma_rot2 / kSeeds));
  constexpr double kMinZ = 0.5, kMaxZ = 1.6;  // chi-square spread of 48 samples, with margin
  EXPECT_GT(z_rot, kMinZ);
  EXPECT_LT(z_rot, kMaxZ);
  EXPECT_GT(z_trans, kMinZ);
  EXPECT_LT(z_trans, kMaxZ);
  // The pair's sigma is neither too small (errors beyond it) nor absurdly large (z far below 1).
  EXPECT_GT(pz_rot, kMinZ);
  EXPECT_LT(pz_rot, kMaxZ);
  EXPECT_GT(pz_trans, kMinZ);
  EXPECT_LT(pz_trans, kMaxZ);
}

TEST(Bundle, EstimatesIntrinsicsFromAPerturbedStart) {
  // Intrinsics need a board (single small markers do not constrain them): a 9x6 chessboard of
  // 6 cm squares, 0.2 px, tilted up to 45 deg.
  SyntheticOptions o;
  o.seed = 23;
  o.instants = 30;
  o.max_tilt_deg = 45.0;
  o.noise_px = 0.2;
  o.min_distance_ref_m = 1.6;
  io::TargetSpec board;
  board.type = io::TargetType::kCheckerboard;
  board.rows = 6, board.cols = 9, board.square_length_m = 0.06;
  o.board = board;
  const auto set = MakeSyntheticSet(o);
  std::vector<CameraModel> start = set.models;
  for (auto& m : start) {
    m.fx *= 1.01, m.fy *= 0.99, m.cx += 3.0, m.cy -= 2.0;
  }
  CalibrateOptions fixed;
  const CalibrationResult r_fixed = CalibrateRig(set.names, start, set.observations, fixed);
  CalibrateOptions estimate;
  estimate.bundle.estimate_intrinsics = true;
  const CalibrationResult r = CalibrateRig(set.names, start, set.observations, estimate);
  const double err_fixed = RotationErrorDeg(r_fixed.T_cam_cam("cam_right", "cam_left"), TrueRightLeft(set));
  const double err = RotationErrorDeg(r.T_cam_cam("cam_right", "cam_left"), TrueRightLeft(set));
  std::printf("perturbed intrinsics: fixed rms %.3f px, pair %.3f deg; estimated rms %.3f px, pair %.3f deg\n",
              r_fixed.bundle.final_rms_px, err_fixed, r.bundle.final_rms_px, err);
  EXPECT_LT(r.bundle.final_rms_px, 0.3);
  EXPECT_GT(r_fixed.bundle.final_rms_px, r.bundle.final_rms_px * 1.5);
  constexpr double kFocalTolerance = 0.005;  // relative
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(r.bundle.cameras[c].model.fx / set.models[c].fx, 1.0, kFocalTolerance) << set.names[c];
    EXPECT_NEAR(r.bundle.cameras[c].model.fy / set.models[c].fy, 1.0, kFocalTolerance) << set.names[c];
  }
  // 27 more unknowns: the pair is less certain than with exact intrinsics, but far better than
  // with the wrong ones.
  constexpr double kPairRotationWithIntrinsicsDeg = 0.5;
  EXPECT_LT(err, kPairRotationWithIntrinsicsDeg);
  EXPECT_LT(err, 0.7 * err_fixed);
}

TEST(Bundle, EquidistantCameras) {
  std::vector<testing::RigCamera> rig = testing::PaperRig();
  for (auto& c : rig) {
    c.camera.distortion = DistortionModel::kEquidistant;
    c.camera.coeffs = {0.03, -0.01, 0.002, -0.0005, 0.0};
  }
  SyntheticOptions o;
  o.seed = 24;
  o.noise_px = kRefinedCornerNoisePx;
  const auto set = MakeSyntheticSet(o, rig);
  const CalibrationResult r = CalibrateRig(set.names, set.models, set.observations);
  EXPECT_LT(RotationErrorDeg(r.T_cam_cam("cam_right", "cam_left"), TrueRightLeft(set)), kPairRotationToleranceDeg);
  EXPECT_LT(TranslationErrorMm(r.T_cam_cam("cam_right", "cam_left"), TrueRightLeft(set)), kPairTranslationToleranceMm);
  EXPECT_LT(r.bundle.final_rms_px, 0.2);
}

}  // namespace
}  // namespace fusion::calib
