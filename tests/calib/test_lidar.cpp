// Camera to 2D LiDAR (point-on-plane) on synthetic boards with known truth: the scan is
// ray-cast against each board rectangle, with range noise; the board poses carry PnP-like noise.
#include <gtest/gtest.h>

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

std::vector<BoardScan> MakeBoards(int n, unsigned seed, const Isometry3& T_laser_cam) {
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
    Isometry3 T_cam_board = T_laser_cam.inverse() * T_laser_board;
    T_cam_board.linear() = testing::RandomSmallRotation(rng, kBoardRotNoiseDeg) * T_cam_board.linear();
    T_cam_board.translation() += kBoardTransNoiseM * Vec3(noise(rng), noise(rng), noise(rng));
    b.T_cam_board = T_cam_board;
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
