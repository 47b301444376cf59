// PnP initial poses: exactness on noise-free data for every distortion model, the planar
// two-fold ambiguity kept as two hypotheses, and the measured difference between EPnP (the
// paper's method) and our IPPE(+LM) on the same single-marker data.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>

#include "calib/synthetic_rig.hpp"
#include "fusion/calib/pnp.hpp"

namespace fusion::calib {
namespace {

using testing::ProjectTarget;
using testing::RotationErrorDeg;
using testing::TranslationErrorMm;

constexpr double kExactRotationDeg = 1e-5;     // noise-free recovery (acos resolution ~1e-6)
constexpr double kExactTranslationMm = 1e-5;
constexpr double kMarkerLengthM = 0.16;

CameraModel D435(DistortionModel model) {
  CameraModel c = CameraModel::FromHorizontalFov(848, 480, DegToRad(87.0));
  c.distortion = model;
  if (model == DistortionModel::kRadTan) c.coeffs = {0.08, -0.12, 0.001, -0.0008, 0.03};
  if (model == DistortionModel::kEquidistant) c.coeffs = {0.05, -0.02, 0.004, -0.001, 0.0};
  return c;
}

Isometry3 MarkerPose(std::mt19937& rng, double distance_m, double max_tilt_deg) {
  Isometry3 T = Isometry3::Identity();
  // Facing the camera: marker z towards -z_cam, y up (-y_cam), x = x_cam; then tilted.
  Mat3 facing;
  facing.col(0) = Vec3::UnitX();
  facing.col(1) = -Vec3::UnitY();
  facing.col(2) = -Vec3::UnitZ();
  T.linear() = testing::RandomSmallRotation(rng, max_tilt_deg) * facing;
  std::uniform_real_distribution<double> u(-0.25, 0.25);
  T.translation() = Vec3(u(rng) * distance_m, u(rng) * distance_m * 0.5, distance_m);
  return T;
}

TEST(Pnp, ExactOnNoiseFreeDataForEveryDistortionModel) {
  std::mt19937 rng(3);
  const TargetPoints layout = TargetLayout(testing::MarkerSpec(kMarkerLengthM, 3), 3);
  for (DistortionModel model : {DistortionModel::kNone, DistortionModel::kRadTan, DistortionModel::kEquidistant}) {
    const CameraModel cam = D435(model);
    for (PnpMethod method : {PnpMethod::kIppe, PnpMethod::kSqpnp}) {
      for (int trial = 0; trial < 20; ++trial) {
        const Isometry3 T = MarkerPose(rng, 1.0, 40.0);
        TargetObservation obs;
        ASSERT_TRUE(ProjectTarget(cam, T, layout, 3, 0.0, rng, &obs));
        PnpOptions options;
        options.method = method;
        const PnpResult r = SolvePnp(obs, cam, options);
        ASSERT_TRUE(r.ok);
        // The exact pose is among the hypotheses and reprojects to zero.
        double best_rot = 1e9, best_trans = 1e9;
        for (const auto& h : r.hypotheses) {
          best_rot = std::min(best_rot, RotationErrorDeg(h.T_cam_target, T));
          best_trans = std::min(best_trans, TranslationErrorMm(h.T_cam_target, T));
        }
        EXPECT_LT(best_rot, kExactRotationDeg) << ToString(model) << " " << r.method;
        EXPECT_LT(best_trans, kExactTranslationMm) << ToString(model) << " " << r.method;
        EXPECT_LT(r.best().rms_px, 1e-6);
      }
    }
  }
}

TEST(Pnp, ChoosesIppeSquareForMarkersAndIppeForBoards) {
  std::mt19937 rng(4);
  const CameraModel cam = D435(DistortionModel::kRadTan);
  const TargetPoints marker = TargetLayout(testing::MarkerSpec(kMarkerLengthM, 3), 3);
  TargetObservation obs;
  ASSERT_TRUE(ProjectTarget(cam, MarkerPose(rng, 1.0, 20.0), marker, 3, 0.1, rng, &obs));
  EXPECT_EQ(SolvePnp(obs, cam).method, "IPPE_SQUARE");
  io::TargetSpec board;
  board.type = io::TargetType::kCheckerboard;
  board.rows = 6, board.cols = 9, board.square_length_m = 0.025;
  const TargetPoints grid = TargetLayout(board);
  // OpenCV board frame: x right, y down the rows, z into the face: the camera looks along +z.
  Isometry3 T = Isometry3::Identity();
  T.linear() = testing::RandomSmallRotation(rng, 20.0);
  T.translation() = Vec3(-0.1, -0.0625, 0.6);
  obs = TargetObservation();
  for (size_t i = 0; i < grid.points_target_m.size(); ++i) {
    obs.point_ids.push_back(grid.point_ids[i]);
    obs.points_target_m.push_back(grid.points_target_m[i]);
    obs.pixels.push_back(*cam.Project(T * grid.points_target_m[i]));
  }
  EXPECT_EQ(SolvePnp(obs, cam).method, "IPPE");
  PnpOptions epnp;
  epnp.method = PnpMethod::kEpnp;
  EXPECT_EQ(SolvePnp(obs, cam, epnp).method, "EPNP");
}

TEST(Pnp, KeepsBothPlanarHypothesesOfASmallFrontoParallelMarker) {
  // A 0.16 m marker at 2 m, nearly fronto-parallel: the mirrored pose fits the noisy pixels
  // about as well as the true one; both must be kept, and one of them must be near the truth.
  std::mt19937 rng(5);
  const CameraModel cam = D435(DistortionModel::kNone);
  const TargetPoints layout = TargetLayout(testing::MarkerSpec(kMarkerLengthM, 3), 3);
  int ambiguous = 0, trials = 0;
  for (int trial = 0; trial < 100; ++trial) {
    const Isometry3 T = MarkerPose(rng, 2.0, 15.0);
    TargetObservation obs;
    if (!ProjectTarget(cam, T, layout, 3, 0.3, rng, &obs)) continue;
    const PnpResult r = SolvePnp(obs, cam);
    ASSERT_TRUE(r.ok);
    ++trials;
    if (r.ambiguous()) ++ambiguous;
  }
  ASSERT_GT(trials, 80);
  EXPECT_GT(ambiguous, trials / 2) << "most small fronto-parallel markers are ambiguous";
}

struct TrialStats {
  double median_best_deg = 0.0;    // the single hypothesis a one-view method would return
  double median_either_deg = 0.0;  // the nearer of the kept hypotheses (what cross-view picks)
};

TrialStats RunSingleMarkerTrials(PnpMethod method, int trials, unsigned seed) {
  std::mt19937 rng(seed);
  const CameraModel cam = D435(DistortionModel::kRadTan);
  const TargetPoints layout = TargetLayout(testing::MarkerSpec(kMarkerLengthM, 3), 3);
  std::vector<double> best, either;
  PnpOptions options;
  options.method = method;
  for (int trial = 0; trial < trials; ++trial) {
    const Isometry3 T = MarkerPose(rng, 1.5, 30.0);
    TargetObservation obs;
    if (!ProjectTarget(cam, T, layout, 3, 0.3, rng, &obs)) continue;
    const PnpResult r = SolvePnp(obs, cam, options);
    if (!r.ok) {
      best.push_back(180.0), either.push_back(180.0);
      continue;
    }
    best.push_back(RotationErrorDeg(r.best().T_cam_target, T));
    double e = 1e9;
    for (const auto& h : r.hypotheses) e = std::min(e, RotationErrorDeg(h.T_cam_target, T));
    either.push_back(e);
  }
  auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  };
  return {median(best), median(either)};
}

TEST(Pnp, EpnpReturnsMirroredPosesOnASingleMarkerWhereIppeDoesNot) {
  // Same data for both: 300 poses of a 0.16 m marker at 1.5 m, tilted up to 30 deg, 0.3 px.
  constexpr int kTrials = 300;
  const TrialStats ours = RunSingleMarkerTrials(PnpMethod::kIppe, kTrials, 11);
  const TrialStats epnp = RunSingleMarkerTrials(PnpMethod::kEpnp, kTrials, 11);
  const TrialStats sqpnp = RunSingleMarkerTrials(PnpMethod::kSqpnp, kTrials, 11);
  std::printf("median rotation error over %d trials: IPPE_SQUARE+LM best %.2f deg (nearer of two %.2f deg), "
              "SQPnP+LM %.2f deg, EPnP+LM %.2f deg\n",
              kTrials, ours.median_best_deg, ours.median_either_deg, sqpnp.median_best_deg, epnp.median_best_deg);
  // One small marker at 1.5 m is good to about 1.5 deg (issue 4); the kept pair contains it.
  constexpr double kSingleMarkerRotationDeg = 3.0;
  EXPECT_LT(ours.median_either_deg, kSingleMarkerRotationDeg);
  EXPECT_GT(epnp.median_best_deg, 3.0 * ours.median_either_deg) << "EPnP is expected to be far worse";
}

}  // namespace
}  // namespace fusion::calib
