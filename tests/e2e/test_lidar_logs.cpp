// Issue 17, items 2 and 9: real LiDAR-only logs through the tools. The real laser bag of a standing
// robot (datasets/ros, no odometry), the real CARMEN Intel lab log (datasets/lidar: a SICK laser,
// SLAM-corrected poses and the raw odometry) written as log directories; fusion-project's costmap
// checked as map_server reads it against the scans themselves, fusion-plan's replay against the
// logged robot's path.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "common/carmen_log.hpp"
#include "common/map_server_rule.hpp"
#include "common/test_paths.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/streams.hpp"

namespace fs = std::filesystem;

namespace fusion {
namespace {

const fs::path kIntelLog = test::DatasetsDir() / "lidar" / "intel-corrected.log.gz";
const fs::path kLaserBag = test::DatasetsDir() / "ros" / "legtracker_demo_stationary_simple.bag";

std::string Tool(const std::string& name) { return test::ToolPath(name).string(); }

/// A map_server map: its values (row-major from the bottom row) and geometry.
struct ServerMap {
  std::vector<int> v;
  int width = 0, height = 0;
  double resolution_m = 0.0;
  Vec2 origin_m = Vec2::Zero();
  /// The value at a point of the map's frame; -2 outside.
  int At(const Vec2& p) const {
    const int col = static_cast<int>(std::floor((p.x() - origin_m.x()) / resolution_m));
    const int row = static_cast<int>(std::floor((p.y() - origin_m.y()) / resolution_m));
    if (col < 0 || row < 0 || col >= width || row >= height) return -2;
    return v[static_cast<std::size_t>(row) * width + col];
  }
};

ServerMap LoadMap(const fs::path& yaml) {
  ServerMap m;
  m.v = test::LoadAsMapServer(yaml, &m.width, &m.height);
  const YAML::Node y = YAML::LoadFile(yaml.string());
  m.resolution_m = y["resolution"].as<double>();
  m.origin_m = {y["origin"][0].as<double>(), y["origin"][1].as<double>()};
  return m;
}

/// The scan's returns and the midpoints of its beams (the free space they crossed) in the frame of
/// `pose` (the laser at base_link's origin, yawed with it).
void BeamPoints(const io::ScanRecord& s, const Pose2& pose, std::vector<Vec2>* ends, std::vector<Vec2>* mids,
                double max_range_m) {
  for (std::size_t i = 0; i < s.ranges_m.size(); ++i) {
    if (!s.IsReturn(i) || s.ranges_m[i] > max_range_m || s.ranges_m[i] < 0.3) continue;
    const double a = pose.theta + s.Angle(i), r = s.ranges_m[i];
    const Vec2 d(std::cos(a), std::sin(a));
    ends->push_back(pose.translation() + r * d);
    mids->push_back(pose.translation() + 0.5 * r * d);
  }
}

/// The returns (up to 8 m) and beam midpoints of every scan of `carmen` at the odometry's pose of
/// its instant (linear between records, as the contract says); false: a scan outside the odometry.
bool ReturnsAtOdometry(const test::CarmenLog& carmen, std::vector<Vec2>* ends, std::vector<Vec2>* mids) {
  const auto& od = carmen.odometry;
  for (const auto& s : carmen.scans) {
    const auto it = std::lower_bound(od.begin(), od.end(), s.t_ns,
                                     [](const io::OdometryRecord& r, TimeNs t) { return r.t_ns < t; });
    if (it == od.begin() || it == od.end()) return false;
    const io::OdometryRecord &b = *it, &a = *(it - 1);
    const double u = static_cast<double>(s.t_ns - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
    const Pose2 p{a.pose.x + u * (b.pose.x - a.pose.x), a.pose.y + u * (b.pose.y - a.pose.y),
                  a.pose.theta + u * std::remainder(b.pose.theta - a.pose.theta, 2 * kPi)};
    BeamPoints(s, p, ends, mids, 8.0);
  }
  return true;
}

double Fraction(const ServerMap& m, const std::vector<Vec2>& points, int value) {
  std::size_t n = 0, hit = 0;
  for (const Vec2& p : points) {
    const int v = m.At(p);
    if (v == -2) continue;
    ++n;
    hit += v == value;
  }
  return n ? static_cast<double>(hit) / n : 0.0;
}

#ifdef FUSION_HAVE_BAG_TOOLS
// The real laser bag of a standing robot (no odometry, no TF): fusion-project has nothing to
// project (exit 3), no pose for a costmap (exit 3, offering --stationary), and with --stationary the
// costmap of its scans: the returns that stay put (each beam's median range over the bag: the room,
// not the people walking past) occupied, the space in front of them free.
TEST(LidarLogs, StandingRobotsLaserBagIsExitThreeWithoutStationaryAndItsCostmapWithIt) {
  const fs::path dir = test::ScratchDir();
  const fs::path log = dir / "log";
  std::string output;
  ASSERT_EQ(test::RunCommand(Tool("fusion-import") + " --bag " + kLaserBag.string() + " --out " +
                                 log.string() + " --quiet",
                             &output),
            0)
      << output;

  ASSERT_EQ(
      test::RunCommand(Tool("fusion-project") + " --log " + log.string() + " --out " + (dir / "a").string(),
                       &output),
      3)
      << output;
  EXPECT_NE(output.find("no depth stream"), std::string::npos) << output;
  EXPECT_NE(output.find("--costmap"), std::string::npos) << output;
  EXPECT_FALSE(fs::exists(dir / "a"));

  ASSERT_EQ(test::RunCommand(Tool("fusion-project") + " --log " + log.string() + " --out " +
                                 (dir / "b").string() + " --costmap",
                             &output),
            3)
      << output;
  EXPECT_NE(output.find("no pose or odometry stream"), std::string::npos) << output;
  EXPECT_NE(output.find("--stationary"), std::string::npos) << output;
  EXPECT_EQ(std::count(output.begin(), output.end(), '\n'), 1) << output;  // one line
  EXPECT_FALSE(fs::exists(dir / "b"));

  const fs::path out = dir / "c";
  ASSERT_EQ(test::RunCommand(Tool("fusion-project") + " --log " + log.string() + " --out " + out.string() +
                                 " --costmap --stationary --quiet",
                             &output),
            0)
      << output;
  EXPECT_FALSE(fs::exists(out / "camera_scan"));
  EXPECT_FALSE(fs::exists(out / "fused_scan"));
  const YAML::Node summary = YAML::LoadFile((out / "costmap" / "final" / "summary.json").string());
  EXPECT_TRUE(summary["stationary"].as<bool>());
  EXPECT_EQ(summary["frame"].as<std::string>(),
            "laser");  // the rig knows no base_link: the laser's root frame
  ASSERT_EQ(summary["scan_streams"].size(), 1u);
  EXPECT_EQ(summary["scan_streams"][0].as<std::string>(), "scan");
  EXPECT_EQ(summary["scans"].as<int>(), 1265);
  EXPECT_EQ(summary["depth_frames"].as<int>(), 0);

  // The truth: each beam's median range over the bag (the scans as imported: the bag's own values).
  const std::vector<io::ScanRecord> scans = io::ReadScanStream(log / "scan");
  ASSERT_EQ(scans.size(), 1265u);
  io::ScanRecord median = scans.front();
  for (std::size_t i = 0; i < median.ranges_m.size(); ++i) {
    std::vector<float> r;
    for (const auto& s : scans)
      if (s.IsReturn(i)) r.push_back(s.ranges_m[i]);
    median.ranges_m[i] = std::numeric_limits<float>::quiet_NaN();
    if (r.size() * 2 > scans.size()) {  // a return in most scans: something that stays
      std::nth_element(r.begin(), r.begin() + r.size() / 2, r.end());
      median.ranges_m[i] = r[r.size() / 2];
    }
  }
  std::vector<Vec2> ends, mids;
  BeamPoints(median, Pose2{}, &ends, &mids, 9.5);  // inside the 20 m window
  ASSERT_GT(ends.size(), 150u);
  const ServerMap lidar = LoadMap(out / "costmap" / "final" / "lidar.yaml");
  const ServerMap fused = LoadMap(out / "costmap" / "final" / "fused.yaml");
  EXPECT_GT(Fraction(lidar, ends, 100), 0.8) << "the room's returns, occupied";
  EXPECT_GT(Fraction(lidar, mids, 0), 0.95) << "in front of them, free";
  EXPECT_GT(Fraction(fused, ends, 100), 0.8);
  EXPECT_GT(Fraction(fused, mids, 0), 0.95);
  // Behind the robot (the laser sees 180 degrees forward): never observed.
  EXPECT_EQ(lidar.At({-2.0, 0.0}), -1);
  EXPECT_EQ(lidar.At({-5.0, 3.0}), -1);
}
#endif

// A LiDAR-only log with wheel odometry (the Intel lab's first 40 scans, its raw ODOM records) and a
// static map given: the static layer is the map and the LiDAR layer the scans at the odometry's
// poses, interpolated here independently of the tool.
TEST(LidarLogs, CarmenLogWithOdometryGetsTheStaticAndLidarLayersWithoutDepth) {
  const fs::path dir = test::ScratchDir();
  const test::CarmenLog carmen = test::ReadCarmenLog(kIntelLog, 0, 40);
  ASSERT_EQ(carmen.scans.size(), 40u);
  ASSERT_GT(carmen.odometry.size(), 400u);
  const fs::path log = dir / "log";
  test::WriteCarmenLogDir(carmen, log, /*with_pose=*/false, /*with_odometry=*/true);
  // A static map in the odom frame: 24 m square around the start, free but for a 1 m block.
  const int n = 480;
  std::string pgm = "P5\n" + std::to_string(n) + " " + std::to_string(n) + "\n255\n";
  for (int row = 0; row < n; ++row)
    for (int col = 0; col < n; ++col) {
      const bool block = row >= 20 && row < 40 && col >= 20 && col < 40;  // image rows from the top
      pgm += static_cast<char>(block ? 0 : 254);
    }
  io::WriteTextFile(dir / "map.pgm", pgm);
  io::WriteTextFile(dir / "map.yaml",
                    "image: map.pgm\nresolution: 0.05\norigin: [-12.0, -12.0, 0.0]\nnegate: 0\n"
                    "occupied_thresh: 0.65\nfree_thresh: 0.196\n");

  const fs::path out = dir / "out";
  std::string output;
  ASSERT_EQ(test::RunCommand(Tool("fusion-project") + " --log " + log.string() + " --out " + out.string() +
                                 " --costmap --map " + (dir / "map.yaml").string() + " --quiet",
                             &output),
            0)
      << output;
  const YAML::Node summary = YAML::LoadFile((out / "costmap" / "final" / "summary.json").string());
  EXPECT_EQ(summary["frame"].as<std::string>(), "odom");
  EXPECT_EQ(summary["pose_stream"].as<std::string>(), "odometry");
  EXPECT_EQ(summary["scans"].as<int>(), 40);
  EXPECT_EQ(summary["depth_frames"].as<int>(), 0);

  const ServerMap stat = LoadMap(out / "costmap" / "final" / "static.yaml");
  // The block: image rows 20..39 from the top are map rows 440..459 from the bottom.
  EXPECT_EQ(stat.At({-12.0 + 1.5, -12.0 + 0.05 * 450}), 100);
  EXPECT_EQ(stat.At({5.0, 5.0}), 0);

  // The truth: each scan at the odometry's pose of its instant (linear, as the contract says).
  std::vector<Vec2> ends, mids;
  ASSERT_TRUE(ReturnsAtOdometry(carmen, &ends, &mids));
  ASSERT_GT(ends.size(), 3000u);
  const ServerMap lidar = LoadMap(out / "costmap" / "final" / "lidar.yaml");
  // Measured: 72 % of the returns' cells occupied (the raw odometry drifts), 99.9 % of the
  // midpoints free.
  EXPECT_GT(Fraction(lidar, ends, 100), 0.65) << "the walls, occupied";
  EXPECT_GT(Fraction(lidar, mids, 0), 0.9) << "the corridors, free";
  const ServerMap fused = LoadMap(out / "costmap" / "final" / "fused.yaml");
  EXPECT_EQ(fused.At({-12.0 + 1.5, -12.0 + 0.05 * 450}), 100);  // the map's block
  EXPECT_GT(Fraction(fused, ends, 100), 0.7);
}

// Several lasers (issue 17 item 3): the Intel lab's first 40 scans cut into three lasers mounted
// 60 degrees apart (each beam at its own laser's angle: the same rays), a LiDAR-only log with
// odometry: one costmap from all of them; a laser whose mount the rig lacks is named (exit 2).
TEST(LidarLogs, ThreeLasersGiveOneCostmapAndAMissingMountIsNamed) {
  const fs::path dir = test::ScratchDir();
  const test::CarmenLog carmen = test::ReadCarmenLog(kIntelLog, 0, 40);
  ASSERT_EQ(carmen.scans.size(), 40u);
  const fs::path log = dir / "log";
  fs::create_directories(log);
  const char* names[3] = {"right_scan", "front_scan", "left_scan"};
  const double yaw[3] = {-kPi / 3, 0.0, kPi / 3};
  std::string rig = "sensors:\n  odometry: {type: odometry}\n";
  std::string mounts = "transforms:\n";
  for (int k = 0; k < 3; ++k) {
    std::vector<io::ScanRecord> part;
    for (const auto& s : carmen.scans) {
      io::ScanRecord p = s;
      p.ranges_m.assign(s.ranges_m.begin() + 60 * k, s.ranges_m.begin() + 60 * (k + 1));
      p.angle_min_rad = s.Angle(60 * k) - yaw[k];  // in the laser's own frame
      part.push_back(p);
    }
    io::WriteScanStream(log / names[k], part);
    rig += "  " + std::string(names[k]) + ": {type: scan}\n";
    char t[160];
    std::snprintf(t, sizeof t,
                  "  - {parent: base_link, child: %s, xyz: [0.0, 0.0, 0.3], rpy: [0.0, 0.0, %.17g]}\n",
                  names[k], yaw[k]);
    mounts += t;
  }
  io::WriteOdometryStream(log / "odometry", carmen.odometry);
  io::WriteTextFile(log / "rig.yaml", rig + mounts);

  const fs::path out = dir / "out";
  std::string output;
  ASSERT_EQ(test::RunCommand(Tool("fusion-project") + " --log " + log.string() + " --out " + out.string() +
                                 " --costmap --quiet",
                             &output),
            0)
      << output;
  const YAML::Node summary = YAML::LoadFile((out / "costmap" / "final" / "summary.json").string());
  EXPECT_EQ(summary["scan_streams"].size(), 3u);
  EXPECT_EQ(summary["scans"].as<int>(), 120);
  // The truth: the uncut scans at the odometry's poses.
  std::vector<Vec2> ends, mids;
  ASSERT_TRUE(ReturnsAtOdometry(carmen, &ends, &mids));
  const ServerMap lidar = LoadMap(out / "costmap" / "final" / "lidar.yaml");
  // Measured: 63 % of the returns' cells occupied (72 % from the one laser: each laser's update
  // clears cells where its rays graze the others' returns, as on a robot whose lasers are not
  // synchronised), 99.9 % of the midpoints free.
  EXPECT_GT(Fraction(lidar, ends, 100), 0.55) << "the walls, occupied";
  EXPECT_GT(Fraction(lidar, mids, 0), 0.9) << "the corridors, free";
  // --scan names the control laser of a LiDAR-only log too: one that is not there is refused.
  ASSERT_EQ(test::RunCommand(Tool("fusion-project") + " --log " + log.string() + " --out " +
                                 (dir / "c").string() + " --costmap --quiet --scan rear_scan",
                             &output),
            2)
      << output;
  EXPECT_NE(output.find("rear_scan"), std::string::npos) << output;
  EXPECT_FALSE(fs::exists(dir / "c"));

  // The right laser's mount missing from the rig: named, nothing written.
  io::WriteTextFile(log / "rig.yaml",
                    rig + mounts.substr(0, mounts.find("  - {parent: base_link, child: right_scan")) +
                        mounts.substr(mounts.find("  - {parent: base_link, child: front_scan")));
  ASSERT_EQ(test::RunCommand(Tool("fusion-project") + " --log " + log.string() + " --out " +
                                 (dir / "b").string() + " --costmap --quiet",
                             &output),
            2)
      << output;
  EXPECT_NE(output.find("'right_scan'"), std::string::npos) << output;
  EXPECT_FALSE(fs::exists(dir / "b"));
}

// The Intel lab with its corrected poses and no static map (a rolling 20 m window), the goal where
// the logged robot ends: the robot drives away (the goal leaves the window, no path: failed) and
// comes back; the replay must pick the goal up again and end at it, not stay failed.
TEST(LidarLogs, IntelLabReplayRecoversFromFailedWhenTheGoalComesBackIntoTheWindow) {
  const fs::path dir = test::ScratchDir();
  const test::CarmenLog carmen = test::ReadCarmenLog(kIntelLog);
  ASSERT_EQ(carmen.scans.size(), 906u);  // of 910 FLASER lines, 4 repeat the previous timestamp
  const fs::path log = dir / "log";
  test::WriteCarmenLogDir(carmen, log, /*with_pose=*/true, /*with_odometry=*/false);
  const Pose2 end = carmen.poses.back().pose;
  char goal[96];
  std::snprintf(goal, sizeof goal, "%.4f,%.4f,%.4f", end.x, end.y, end.theta);
  const fs::path out = dir / "out";
  std::string output;
  ASSERT_EQ(test::RunCommand(Tool("fusion-plan") + " --log " + log.string() + " --goal " + goal + " --out " +
                                 out.string() + " --layers lidar --rate 0.5 --quiet",
                             &output),
            0)
      << output;
  const std::string csv = io::ReadTextFile(out / "plan.csv");
  // Failed on the way (the goal outside the window), retried later, reached at the end.
  EXPECT_NE(csv.find("no global path: goal is outside the map"), std::string::npos);
  EXPECT_NE(csv.find(",failed,"), std::string::npos);
  EXPECT_NE(csv.find("retried (moved"), std::string::npos);
  const YAML::Node summary = YAML::LoadFile((out / "summary.json").string());
  EXPECT_EQ(summary["final_state"].as<std::string>(), "reached") << csv.substr(csv.size() - 2000);
}

// A goal the costmap can never hold is reported at once (exit 3, nothing written), not replayed
// tick after tick: never inside the rolling window around the logged poses, or off the static map.
TEST(LidarLogs, GoalThatCanNeverBePlannedToIsExitThreeAtOnce) {
  const fs::path dir = test::ScratchDir();
  const test::CarmenLog carmen = test::ReadCarmenLog(kIntelLog);
  const fs::path log = dir / "log";
  test::WriteCarmenLogDir(carmen, log, /*with_pose=*/true, /*with_odometry=*/false);
  std::string output;
  ASSERT_EQ(test::RunCommand(Tool("fusion-plan") + " --log " + log.string() + " --goal 60,0 --out " +
                                 (dir / "a").string() + " --quiet",
                             &output),
            3)
      << output;
  EXPECT_NE(output.find("--goal 60,0"), std::string::npos) << output;
  EXPECT_NE(output.find("never inside the rolling costmap window"), std::string::npos) << output;
  EXPECT_FALSE(fs::exists(dir / "a"));
  // 8 m beyond the easternmost pose: inside the window there once, so replayed, not refused; the
  // navigator that planned to it there ends failed once the window has left it again: exit 3 with
  // the reason (issue 18), the replay written.
  const auto east =
      std::max_element(carmen.poses.begin(), carmen.poses.end(),
                       [](const io::PoseRecord& a, const io::PoseRecord& b) { return a.pose.x < b.pose.x; });
  char near[64];
  std::snprintf(near, sizeof near, "%.3f,%.3f", east->pose.x + 8.0, east->pose.y);
  ASSERT_EQ(test::RunCommand(Tool("fusion-plan") + " --log " + log.string() + " --goal " + near + " --out " +
                                 (dir / "b").string() + " --quiet --rate 0.1",
                             &output),
            3)
      << output;
  EXPECT_NE(output.find(std::string("--goal ") + near +
                        ": cannot be reached: goal is outside the map (the navigator "
                        "failed at t = "),
            std::string::npos)
      << output;
  const std::string plan = io::ReadTextFile(dir / "b" / "plan.csv");
  EXPECT_NE(plan.find(",tracking,"), std::string::npos) << "never planned to: refused, not replayed";

  // The same poses with a static map of 10 m around the start (map/ of a map-frame log).
  fs::create_directories(log / "map");
  std::string pgm = "P5\n200 200\n255\n" + std::string(200 * 200, static_cast<char>(254));
  io::WriteTextFile(log / "map" / "map.pgm", pgm);
  io::WriteTextFile(log / "map" / "map.yaml",
                    "image: map.pgm\nresolution: 0.05\norigin: [-5.0, -5.0, 0.0]\nnegate: 0\n"
                    "occupied_thresh: 0.65\nfree_thresh: 0.196\n");
  ASSERT_EQ(test::RunCommand(Tool("fusion-plan") + " --log " + log.string() + " --goal 7,0 --out " +
                                 (dir / "c").string() + " --quiet",
                             &output),
            3)
      << output;
  EXPECT_NE(output.find("outside the static map"), std::string::npos) << output;
  EXPECT_FALSE(fs::exists(dir / "c"));
}

}  // namespace
}  // namespace fusion
