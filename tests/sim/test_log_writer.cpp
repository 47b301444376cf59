// The log writer's output read back through the io readers of the log contract.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <random>

#include <opencv2/core.hpp>

#include "fusion/core/error.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/log.hpp"
#include "fusion/io/map.hpp"
#include "fusion/sim/log_writer.hpp"

namespace fusion::sim {
namespace {

namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
  const fs::path p = fs::path(FUSION_BINARY_DIR) / "test_tmp" / ("sim_" + name);
  fs::remove_all(p);
  fs::create_directories(p.parent_path());
  return p;
}

// A 1 s drive of the paper robot through the furnished room, with a person walking.
struct Drive {
  World world = LoadWorld(FUSION_SOURCE_DIR "/datasets/worlds/furnished_room.yaml");
  std::vector<io::PoseRecord> trajectory;
  Drive() {
    for (int k = 0; k <= 10; ++k) {
      const double t = 0.1 * k;
      trajectory.push_back({SecondsToNs(100.0 + t), Pose2{1.0 + 0.5 * t, 1.0 + 0.3 * t, 0.5 + 0.2 * t}});
    }
  }
};

SimLogOptions FastExactOptions() {
  SimLogOptions o;
  o.depth_rate_hz = 5.0;
  o.scan_rate_hz = 10.0;
  o.odometry_rate_hz = 20.0;
  o.pose_rate_hz = 10.0;
  o.depth = DepthNoiseOptions::Exact();
  o.scan = ScanOptions::Exact();
  o.odometry = OdometryNoiseOptions::Exact();
  o.pose = PoseNoiseOptions::Exact();
  return o;
}

TEST(SimLog, ReadBackThroughTheContractReaders) {
  const Drive drive;
  const fs::path log = TempDir("log_exact");
  const fs::path truth = TempDir("log_exact_truth");
  SimLogOptions opt = FastExactOptions();
  opt.truth_dir = truth;
  const SimLogSummary summary = WriteSimulatedLog(log, drive.world, drive.trajectory, opt);
  EXPECT_EQ(summary.streams, (std::vector<std::string>{"cam_left", "cam_right", "laser", "odom", "pose"}));
  EXPECT_EQ(summary.depth_frames, 6u);  // 0, 0.2, ..., 1.0 s
  EXPECT_EQ(summary.scans, 11u);
  EXPECT_EQ(summary.odometry, 21u);
  EXPECT_EQ(summary.poses, 11u);

  const io::LogDir dir = io::LogDir::Open(log);
  EXPECT_EQ(dir.Streams(io::StreamType::kDepth), (std::vector<std::string>{"cam_left", "cam_right"}));
  ASSERT_TRUE(dir.MapYaml().has_value());
  const io::OccupancyGrid map = io::ReadMap(*dir.MapYaml());
  EXPECT_GT(map.width, 150);  // the 8 m room at 5 cm plus margins

  const TransformTree tree = dir.rig.Tree();
  for (const std::string cam : {"cam_left", "cam_right"}) {
    const auto records = io::ReadImageStream(dir.StreamDir(cam));
    ASSERT_EQ(records.size(), 6u);
    EXPECT_EQ(records.front().t_ns, drive.trajectory.front().t_ns);
    EXPECT_EQ(records.back().t_ns, drive.trajectory.back().t_ns);
    // Each frame is the exact render at the interpolated pose, people at that instant.
    const io::SensorSpec& spec = dir.rig.Sensor(cam);
    for (size_t i : {size_t{0}, size_t{3}}) {
      const cv::Mat png = io::ReadDepthImage(dir.ImagePath(cam, records[i].filename));
      const Isometry3 T = InterpolatePose(drive.trajectory, records[i].t_ns).to3d() * tree.T("base_link", cam);
      std::mt19937_64 rng(0);
      const DepthImage expected =
          RenderDepth(drive.world, records[i].t_ns, *spec.camera, T, spec.depth_scale, opt.depth, rng);
      ASSERT_EQ(png.cols, expected.width);
      ASSERT_EQ(png.rows, expected.height);
      int differ = 0, valid = 0;
      for (int v = 0; v < png.rows; ++v)
        for (int u = 0; u < png.cols; ++u) {
          differ += png.at<std::uint16_t>(v, u) != expected.at(u, v);
          valid += expected.at(u, v) != 0;
        }
      EXPECT_EQ(differ, 0) << cam << " frame " << i;
      EXPECT_GT(valid, png.rows * png.cols / 2);
    }
  }

  const auto scans = io::ReadScanStream(dir.StreamDir("laser"));
  ASSERT_EQ(scans.size(), 11u);
  {
    std::mt19937_64 rng(0);
    const Isometry3 T = InterpolatePose(drive.trajectory, scans[4].t_ns).to3d() * tree.T("base_link", "laser");
    const io::ScanRecord expected = RenderScan(drive.world, scans[4].t_ns, T, opt.scan, rng);
    ASSERT_EQ(scans[4].ranges_m.size(), expected.ranges_m.size());
    for (size_t b = 0; b < expected.ranges_m.size(); ++b) {
      if (std::isinf(expected.ranges_m[b])) {
        EXPECT_FALSE(scans[4].IsReturn(b));
      } else {
        EXPECT_NEAR(scans[4].ranges_m[b], expected.ranges_m[b], 1e-5 * expected.ranges_m[b]) << b;  // text round trip
      }
    }
    EXPECT_NEAR(scans[4].angle_increment_rad, DegToRad(0.25), 1e-12);
  }

  const auto poses = io::ReadPoseStream(dir.StreamDir("pose"));
  ASSERT_EQ(poses.size(), 11u);
  EXPECT_NEAR(poses[5].pose.x, 1.25, 1e-9);
  const auto odom = io::ReadOdometryStream(dir.StreamDir("odom"));
  ASSERT_EQ(odom.size(), 21u);
  // Exact odometry is the truth expressed relative to the start pose.
  const Pose2 rel = drive.trajectory.front().pose.inverse() * drive.trajectory.back().pose;
  EXPECT_NEAR(odom.back().pose.x, rel.x, 1e-6);
  EXPECT_NEAR(odom.back().pose.y, rel.y, 1e-6);
  EXPECT_NEAR(odom.back().pose.theta, rel.theta, 1e-6);

  // Ground truth kept beside the log, not inside it.
  EXPECT_FALSE(fs::exists(log / "truth"));
  const auto truth_poses = io::ReadPoseStream(truth / "truth");
  EXPECT_EQ(truth_poses.size(), 21u);  // the union of all sensor instants (odometry's 20 Hz covers them)
}

TEST(SimLog, DeterministicForASeedWithNoise) {
  const Drive drive;
  SimLogOptions opt;
  opt.depth_rate_hz = 2.0;
  opt.write_map = false;
  std::vector<io::PoseRecord> half(drive.trajectory.begin(), drive.trajectory.begin() + 6);
  const fs::path a = TempDir("log_seed_a"), b = TempDir("log_seed_b");
  WriteSimulatedLog(a, drive.world, half, opt);
  WriteSimulatedLog(b, drive.world, half, opt);
  const auto ra = io::ReadImageStream(a / "cam_left"), rb = io::ReadImageStream(b / "cam_left");
  ASSERT_EQ(ra.size(), rb.size());
  for (size_t i = 0; i < ra.size(); ++i) {
    const cv::Mat ia = io::ReadDepthImage(a / "cam_left" / "data" / ra[i].filename);
    const cv::Mat ib = io::ReadDepthImage(b / "cam_left" / "data" / rb[i].filename);
    EXPECT_EQ(cv::countNonZero(ia != ib), 0);
  }
  const auto sa = io::ReadScanStream(a / "laser"), sb = io::ReadScanStream(b / "laser");
  ASSERT_EQ(sa.size(), sb.size());
  for (size_t i = 0; i < sa.size(); ++i) EXPECT_EQ(sa[i].ranges_m, sb[i].ranges_m);
  EXPECT_FALSE(fs::exists(a / "map"));
}

TEST(SimLog, RejectsBadInput) {
  const Drive drive;
  SimLogOptions opt = FastExactOptions();
  EXPECT_THROW(WriteSimulatedLog(TempDir("log_bad"), drive.world, {}, opt), fusion::Error);
  std::vector<io::PoseRecord> backwards = {drive.trajectory[1], drive.trajectory[0]};
  EXPECT_THROW(WriteSimulatedLog(TempDir("log_bad"), drive.world, backwards, opt), fusion::Error);
  opt.depth_rate_hz = 0.0;
  EXPECT_THROW(WriteSimulatedLog(TempDir("log_bad"), drive.world, drive.trajectory, opt), fusion::Error);
  EXPECT_FALSE(fs::exists(fs::path(FUSION_BINARY_DIR) / "test_tmp" / "sim_log_bad"));  // nothing half-written
}

}  // namespace
}  // namespace fusion::sim
