// Camera graph: robust SE(3) averaging, chains through other cameras, the unsolvable case.
#include <gtest/gtest.h>

#include <random>

#include "calib/synthetic_rig.hpp"
#include "fusion/calib/calibrate.hpp"
#include "fusion/calib/graph.hpp"
#include "fusion/core/error.hpp"

namespace fusion::calib {
namespace {

using testing::RotationErrorDeg;
using testing::TranslationErrorMm;

TEST(Graph, RobustMeanIgnoresGrossOutliers) {
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0.0, 1.0);
  Isometry3 truth = Isometry3::Identity();
  truth.linear() = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  truth.translation() = Vec3(0.3, -0.1, 1.2);
  std::vector<Isometry3> samples;
  for (int i = 0; i < 20; ++i) {  // 1 deg, 5 mm noise
    Isometry3 s = truth;
    s.linear() = Eigen::AngleAxisd(DegToRad(1.0) * std::abs(n(rng)), Vec3(n(rng), n(rng), n(rng)).normalized()) * s.linear();
    s.translation() += 0.005 * Vec3(n(rng), n(rng), n(rng));
    samples.push_back(s);
  }
  for (int i = 0; i < 6; ++i) {  // mirrored-pose-like outliers: tens of degrees, decimetres
    Isometry3 s = truth;
    s.linear() = Eigen::AngleAxisd(DegToRad(40.0 + 5 * i), Vec3(n(rng), n(rng), n(rng)).normalized()) * s.linear();
    s.translation() += Vec3(0.2, 0.1 * i, -0.1);
    samples.push_back(s);
  }
  const RobustMeanResult r = RobustMeanSe3(samples);
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.inliers, 20);
  for (int i = 20; i < 26; ++i) EXPECT_FALSE(r.inlier[i]);
  constexpr double kMeanRotationDeg = 0.6, kMeanTranslationMm = 4.0;  // ~3x the standard error
  EXPECT_LT(RotationErrorDeg(r.mean, truth), kMeanRotationDeg);
  EXPECT_LT(TranslationErrorMm(r.mean, truth), kMeanTranslationMm);
}

// A fourth camera that never sees a target together with the reference, only with cam_right.
testing::SyntheticSet WithChainedCamera(unsigned seed) {
  std::vector<testing::RigCamera> rig = testing::PaperRig();
  testing::RigCamera far = rig[2];
  far.name = "cam_far";
  Isometry3 T_right_far = Isometry3::Identity();
  T_right_far.linear() = Eigen::AngleAxisd(DegToRad(12.0), Vec3::UnitY()).toRotationMatrix();
  T_right_far.translation() = Vec3(0.12, 0.01, -0.02);
  far.T_ref_cam = rig[2].T_ref_cam * T_right_far;
  rig.push_back(far);
  testing::SyntheticOptions o;
  o.seed = seed;
  o.instants = 36;
  testing::SyntheticSet set = testing::MakeSyntheticSet(o, rig);
  // cam_far's group (the last third of the instants): no reference view; elsewhere no cam_far
  // view. cam_far then shares targets with cam_right only.
  std::vector<ImageObservation> kept;
  for (const auto& obs : set.observations) {
    const int instant = static_cast<int>((obs.t_ns - 1'000'000'000LL) / 500'000'000LL);
    const bool far_group = instant >= 2 * o.instants / 3;
    if (far_group && obs.camera == "ref") continue;
    if (!far_group && obs.camera == "cam_far") continue;
    kept.push_back(obs);
  }
  set.observations = kept;
  return set;
}

TEST(Graph, ReachesACameraThroughAnotherCamera) {
  const testing::SyntheticSet set = WithChainedCamera(5);
  const int far = 3;
  bool far_with_ref = false;
  for (const auto& a : set.observations)
    for (const auto& b : set.observations)
      if (a.camera == "cam_far" && b.camera == "ref" && std::llabs(a.t_ns - b.t_ns) < 1'000'000) far_with_ref = true;
  ASSERT_FALSE(far_with_ref) << "the test needs cam_far never seen with the reference";
  const CalibrationResult r = CalibrateRig(set.names, set.models, set.observations);
  ASSERT_EQ(r.graph.chain[far].size(), 3u);
  EXPECT_EQ(r.graph.chain[far][0], 0);
  EXPECT_EQ(r.graph.chain[far][1], 2) << "through cam_right";
  constexpr double kInitRotationDeg = 5.0, kInitTranslationMm = 100.0;  // a start, not a result
  EXPECT_LT(RotationErrorDeg(r.graph.T_ref_cam[far], set.T_ref_cam[far]), kInitRotationDeg);
  EXPECT_LT(TranslationErrorMm(r.graph.T_ref_cam[far], set.T_ref_cam[far]), kInitTranslationMm);
  constexpr double kBundleRotationDeg = 0.5, kBundleTranslationMm = 10.0;  // 0.3 px corners
  const Isometry3 est = r.bundle.cameras[far].T_ref_cam;
  EXPECT_LT(RotationErrorDeg(est, set.T_ref_cam[far]), kBundleRotationDeg);
  EXPECT_LT(TranslationErrorMm(est, set.T_ref_cam[far]), kBundleTranslationMm);
}

TEST(Graph, CameraNeverConnectedIsUnsolvableAndNamed) {
  testing::SyntheticSet set = WithChainedCamera(6);
  // Drop cam_right's views where cam_far sees the marker: cam_far is then an island.
  std::set<TimeNs> far_instants;
  for (const auto& obs : set.observations)
    if (obs.camera == "cam_far") far_instants.insert(obs.t_ns / 1'000'000);
  std::vector<ImageObservation> kept;
  for (const auto& obs : set.observations)
    if (!(obs.camera == "cam_right" && far_instants.count(obs.t_ns / 1'000'000))) kept.push_back(obs);
  try {
    CalibrateRig(set.names, set.models, kept);
    FAIL() << "expected an UnsolvableError";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kUnsolvable);
    EXPECT_NE(std::string(e.what()).find("cam_far"), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find("cam_right"), std::string::npos) << "only the island is named: " << e.what();
  }
}

}  // namespace
}  // namespace fusion::calib
