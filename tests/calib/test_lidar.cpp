// Camera to 2D LiDAR (point-on-plane) on synthetic boards with known truth: the scan is
// ray-cast against each board rectangle, with range noise; the board poses carry PnP-like
// Gaussian noise of known covariance (the covariance a board's PnP reports).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "calib/synthetic_rig.hpp"
#include "fusion/calib/lidar.hpp"
#include "fusion/core/error.hpp"

namespace fusion::calib {
namespace {

using testing::RotationErrorDeg;
using testing::TranslationErrorMm;

constexpr double kRangeNoiseM = 0.01;       // Hokuyo-like 1-sigma
constexpr double kBoardRotNoiseDeg = 0.05;  // board pose from a ChArUco board at ~1.5 m
constexpr double kBoardTransNoiseM = 0.0005;

struct BoardNoise {
  double rotation_deg = kBoardRotNoiseDeg;  // 1-sigma per axis
  double translation_m = kBoardTransNoiseM;
};

// T_laser_cam of the paper's left camera: laser at 0.3 m between the cameras, camera yawed 40
// deg out and tilted 15 deg up, 8 cm to the side and a few cm above.
Isometry3 TrueLaserCam() {
  Mat3 R_opt;
  R_opt << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  Isometry3 T = Isometry3::Identity();
  T.linear() = Eigen::AngleAxisd(DegToRad(40.0), Vec3::UnitZ()) * Eigen::AngleAxisd(DegToRad(-15.0), Vec3::UnitY()) *
               R_opt;
  T.translation() = Vec3(0.10, 0.08, 0.05);
  return T;
}

std::vector<BoardScan> MakeBoards(int n, unsigned seed, const Isometry3& T_laser_cam, const BoardNoise& bn = {}) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<BoardScan> boards;
  const Vec2 half(0.3, 0.2);  // a 0.6 x 0.4 m board, frame at its centre
  while (static_cast<int>(boards.size()) < n) {
    // Board centre on the scan plane (z_laser = 0 +- 0.1 m) in front of the camera, face
    // towards the camera, tilted randomly.
    const double range = 0.8 + 1.2 * (u(rng) + 1) / 2;
    const double bearing = DegToRad(40.0) + DegToRad(30.0) * u(rng);
    const Vec3 c_laser(range * std::cos(bearing), range * std::sin(bearing), 0.1 * u(rng));
    const Vec3 normal_towards = (-c_laser).normalized();
    const Vec3 z = (testing::RandomSmallRotation(rng, 35.0) * normal_towards).normalized();
    const Vec3 up(0, 0, 1);
    const Vec3 y = (up - up.dot(z) * z).normalized();
    Isometry3 T_laser_board = Isometry3::Identity();
    T_laser_board.linear().col(0) = y.cross(z);
    T_laser_board.linear().col(1) = y;
    T_laser_board.linear().col(2) = z;
    T_laser_board.translation() = c_laser;
    BoardScan b;
    b.t_ns = static_cast<TimeNs>(boards.size()) * 100'000'000LL;
    b.board_min_m = -half, b.board_max_m = half;
    // Scan: 240 deg at 0.25 deg, ray-cast against the board rectangle, plus a back wall at 4 m.
    const Isometry3 T_board_laser = T_laser_board.inverse();
    for (double a = DegToRad(-120.0); a <= DegToRad(120.0); a += DegToRad(0.25)) {
      const Vec3 d(std::cos(a), std::sin(a), 0.0);
      const Vec3 o_b = T_board_laser.translation(), d_b = T_board_laser.linear() * d;
      double r = 4.0;
      if (std::abs(d_b.z()) > 1e-9) {
        const double t = -o_b.z() / d_b.z();
        const Vec3 hit = o_b + t * d_b;
        if (t > 0 && std::abs(hit.x()) <= half.x() && std::abs(hit.y()) <= half.y()) r = t;
      }
      r += kRangeNoiseM * noise(rng);
      b.scan_points_laser_m.emplace_back(r * d.x(), r * d.y());
    }
    // PnP-like error: (Exp(w) R, t + v), w and v Gaussian with the covariance the board reports.
    Isometry3 T_cam_board = T_laser_cam.inverse() * T_laser_board;
    const Vec3 w = DegToRad(bn.rotation_deg) * Vec3(noise(rng), noise(rng), noise(rng));
    if (w.norm() > 0.0) T_cam_board.linear() = Eigen::AngleAxisd(w.norm(), w.normalized()) * T_cam_board.linear();
    T_cam_board.translation() += bn.translation_m * Vec3(noise(rng), noise(rng), noise(rng));
    b.T_cam_board = T_cam_board;
    b.cov_T_cam_board.setZero();
    b.cov_T_cam_board.diagonal() << Vec3::Constant(std::pow(DegToRad(bn.rotation_deg), 2)),
        Vec3::Constant(bn.translation_m * bn.translation_m);
    boards.push_back(b);
  }
  return boards;
}

TEST(Lidar, RecoversTheExtrinsicsFromAPerturbedMountingSeed) {
  const Isometry3 truth = TrueLaserCam();
  const std::vector<BoardScan> boards = MakeBoards(30, 3, truth);
  Isometry3 seed = truth;  // the mechanical drawing: 3 deg and 3 cm off
  seed.linear() = Eigen::AngleAxisd(DegToRad(3.0), Vec3(1, -1, 0.5).normalized()) * seed.linear();
  seed.translation() += Vec3(0.03, -0.02, 0.02);
  const LidarCalibResult r = CalibrateCameraLidar(boards, seed);
  ASSERT_TRUE(r.converged);
  const double rot = RotationErrorDeg(r.T_laser_cam, truth), trans = TranslationErrorMm(r.T_laser_cam, truth);
  std::printf("camera-LiDAR, 30 boards, 1 cm range noise: %.3f deg, %.2f mm; rms %.2f mm (seed %.2f mm); sigma %.3f "
              "deg, %.2f mm; %d points\n",
              rot, trans, 1e3 * r.rms_m, 1e3 * r.initial_rms_m, r.sigma_rotation_deg.norm(),
              r.sigma_translation_mm.norm(), r.points_used);
  constexpr double kRotationToleranceDeg = 1.0, kTranslationToleranceMm = 12.0;  // ~3 sigma
  EXPECT_LT(rot, kRotationToleranceDeg);
  EXPECT_LT(trans, kTranslationToleranceMm);
  EXPECT_NEAR(r.rms_m, kRangeNoiseM, 0.4 * kRangeNoiseM);  // residuals at the noise level
  EXPECT_LT(r.rms_m, r.initial_rms_m);
  ASSERT_TRUE(r.covariance_ok);
  // The reported uncertainty is of the size of the actual error (within a factor of 4).
  EXPECT_LT(rot, 4.0 * r.sigma_rotation_deg.norm() + 0.05);
  EXPECT_LT(trans, 4.0 * r.sigma_translation_mm.norm() + 1.0);
  EXPECT_EQ(r.boards_used, 30);
}

// Normalised errors (error / reported sigma, per axis of T_laser_cam's rotation about the
// laser's axes and its translation) over seeds, and the ratio of the RMS error to the RMS
// reported sigma (norms).
struct Calibration {
  double z_rot = 0.0, z_trans = 0.0;
  double rms_rot_deg = 0.0, rms_sigma_rot_deg = 0.0, rms_trans_mm = 0.0, rms_sigma_trans_mm = 0.0;
  int beyond_3_sigma = 0;
};

Calibration OverSeeds(int seeds, const BoardNoise& bn, bool adjust_board_poses) {
  const Isometry3 truth = TrueLaserCam();
  Calibration c;
  int n = 0;
  for (int s = 0; s < seeds; ++s) {
    const std::vector<BoardScan> boards = MakeBoards(15, 500 + s, truth, bn);
    LidarCalibOptions options;
    options.loss = RobustLoss::kNone;  // the covariance is that of plain least squares
    options.adjust_board_poses = adjust_board_poses;
    const LidarCalibResult r = CalibrateCameraLidar(boards, truth, options);
    EXPECT_TRUE(r.covariance_ok);
    // Left perturbation in the laser frame, as PoseSigmas reports it.
    const Eigen::AngleAxisd aa(r.T_laser_cam.linear() * truth.linear().transpose());
    const Vec3 phi_deg = RadToDeg(aa.angle()) * aa.axis();
    const Vec3 dt_mm = 1e3 * (r.T_laser_cam.translation() - truth.translation());
    for (int i = 0; i < 3; ++i, ++n) {
      c.z_rot += std::pow(phi_deg[i] / r.sigma_rotation_deg[i], 2);
      c.z_trans += std::pow(dt_mm[i] / r.sigma_translation_mm[i], 2);
    }
    c.rms_rot_deg += phi_deg.squaredNorm(), c.rms_sigma_rot_deg += r.sigma_rotation_deg.squaredNorm();
    c.rms_trans_mm += dt_mm.squaredNorm(), c.rms_sigma_trans_mm += r.sigma_translation_mm.squaredNorm();
    c.beyond_3_sigma += phi_deg.norm() > 3.0 * r.sigma_rotation_deg.norm() ||
                        dt_mm.norm() > 3.0 * r.sigma_translation_mm.norm();
  }
  c.z_rot = std::sqrt(c.z_rot / n), c.z_trans = std::sqrt(c.z_trans / n);
  for (double* v : {&c.rms_rot_deg, &c.rms_sigma_rot_deg, &c.rms_trans_mm, &c.rms_sigma_trans_mm})
    *v = std::sqrt(*v / seeds);
  return c;
}

TEST(Lidar, UncertaintyIncludesTheBoardPoseError) {
  // Board poses as a ChArUco's PnP gives them at 2-3 m (0.1 deg, 2 mm per axis; the depth
  // error dominates): the board error moves all of a board's ~60 points together, twice as
  // much as their 1 cm range noise moves their mean. The joint adjustment's sigma must cover
  // it; the points alone understate it.
  constexpr int kSeeds = 16;
  const BoardNoise bn{0.1, 0.002};
  const Calibration joint = OverSeeds(kSeeds, bn, true);
  const Calibration points_only = OverSeeds(kSeeds, bn, false);
  std::printf("camera-LiDAR over %d seeds, 15 boards: normalised error RMS rotation %.2f translation %.2f (joint), "
              "%.2f %.2f (board poses taken as exact); RMS error %.3f deg %.2f mm vs RMS sigma %.3f deg %.2f mm "
              "(joint), %.3f deg %.2f mm (exact boards); beyond 3 sigma: %d (joint), %d\n",
              kSeeds, joint.z_rot, joint.z_trans, points_only.z_rot, points_only.z_trans, joint.rms_rot_deg,
              joint.rms_trans_mm, joint.rms_sigma_rot_deg, joint.rms_sigma_trans_mm, points_only.rms_sigma_rot_deg,
              points_only.rms_sigma_trans_mm, joint.beyond_3_sigma, points_only.beyond_3_sigma);
  constexpr double kMinZ = 0.5, kMaxZ = 1.6;  // chi-square spread of 48 samples, with margin
  EXPECT_GT(joint.z_rot, kMinZ);
  EXPECT_LT(joint.z_rot, kMaxZ);
  EXPECT_GT(joint.z_trans, kMinZ);
  EXPECT_LT(joint.z_trans, kMaxZ);
  // A norm beyond 3 sigma-norms has a probability of at most ~0.3 % per estimate for a
  // calibrated Gaussian (both checks, 16 seeds: ~10 % for one): at most one is allowed.
  EXPECT_LE(joint.beyond_3_sigma, 1);
  // Ignoring the board-pose error understates the uncertainty (the bug this guards).
  EXPECT_GT(std::max(points_only.z_rot, points_only.z_trans), kMaxZ);
}

TEST(Lidar, TooFewBoardsIsUnsolvable) {
  const Isometry3 truth = TrueLaserCam();
  const std::vector<BoardScan> boards = MakeBoards(2, 4, truth);
  try {
    CalibrateCameraLidar(boards, truth);
    FAIL() << "two planes cannot fix six degrees of freedom";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kUnsolvable);
  }
}

}  // namespace
}  // namespace fusion::calib
