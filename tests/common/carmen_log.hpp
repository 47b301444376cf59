#pragma once
// A CARMEN laser log (the Radish / Freiburg "corrected" logs: datasets/lidar/) written as a log
// directory for tests, read with zlib as the file comes (gzip). Line formats (CARMEN's logger):
//   FLASER n r_1 .. r_n x y theta odom_x odom_y odom_theta ipc_timestamp host logger_timestamp
//   ODOM x y theta tv rv accel ipc_timestamp host logger_timestamp
// A SICK LMS front laser: n beams over 180 degrees from -90 (n = 180: 1-degree steps), ranges in
// metres, 81.83 m and more = no return. In a corrected log the FLASER pose is the SLAM-corrected
// pose (written as the `pose` stream, map frame); ODOM lines are the raw wheel odometry (written
// as the `odometry` stream). The laser sits at base_link (robot_frontlaser_offset 0).
#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <cstddef>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "fusion/core/types.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/streams.hpp"

namespace fusion::test {

struct CarmenLog {
  std::vector<io::ScanRecord> scans;
  std::vector<io::PoseRecord> poses;         ///< corrected, one per FLASER
  std::vector<io::OdometryRecord> odometry;  ///< ODOM lines
};

constexpr double kCarmenNoReturnM = 81.83;  // the SICK's maximum reading: no return

/// FLASER scans first_scan .. first_scan + max_scans - 1 and the ODOM records of their span.
inline CarmenLog ReadCarmenLog(const std::filesystem::path& gz, std::size_t first_scan = 0,
                               std::size_t max_scans = static_cast<std::size_t>(-1)) {
  CarmenLog log;
  gzFile f = gzopen(gz.string().c_str(), "rb");
  EXPECT_NE(f, nullptr) << gz;
  if (f == nullptr) return log;
  std::vector<io::OdometryRecord> odometry;
  std::size_t flaser = 0;
  std::vector<char> buf(1 << 16);
  auto ns = [](double s) { return static_cast<TimeNs>(std::llround(s * 1e9)); };
  while (gzgets(f, buf.data(), static_cast<int>(buf.size())) != nullptr) {
    std::istringstream line(buf.data());
    std::string kind;
    line >> kind;
    if (kind == "ODOM") {
      io::OdometryRecord r;
      double accel = 0, t = 0;
      line >> r.pose.x >> r.pose.y >> r.pose.theta >> r.v_mps >> r.omega_radps >> accel >> t;
      r.t_ns = ns(t);
      if (odometry.empty() || r.t_ns > odometry.back().t_ns) odometry.push_back(r);
    } else if (kind == "FLASER") {
      const std::size_t index = flaser++;
      if (index < first_scan || index - first_scan >= max_scans) continue;
      int n = 0;
      line >> n;
      io::ScanRecord s;
      s.angle_min_rad = -0.5 * kPi;
      s.angle_increment_rad = kPi / n;
      s.range_min_m = 0.0;
      s.range_max_m = kCarmenNoReturnM - 0.01;
      s.ranges_m.resize(static_cast<std::size_t>(n));
      for (float& r : s.ranges_m) line >> r;
      Pose2 pose, odom;
      double t = 0;
      line >> pose.x >> pose.y >> pose.theta >> odom.x >> odom.y >> odom.theta >> t;
      s.t_ns = ns(t);
      if (!log.scans.empty() && s.t_ns <= log.scans.back().t_ns) continue;
      log.scans.push_back(s);
      log.poses.push_back({s.t_ns, pose});
    }
  }
  gzclose(f);
  for (const auto& r : odometry)
    if (!log.scans.empty() && r.t_ns >= log.scans.front().t_ns - 1000000000 &&
        r.t_ns <= log.scans.back().t_ns + 1000000000)
      log.odometry.push_back(r);
  return log;
}

/// Writes `log` as a log directory: `laser` (scan) and, when asked, `pose` and `odometry`.
inline void WriteCarmenLogDir(const CarmenLog& log, const std::filesystem::path& dir, bool with_pose,
                              bool with_odometry) {
  std::filesystem::create_directories(dir);
  std::string rig = "sensors:\n  laser: {type: scan}\n";
  if (with_pose) rig += "  pose: {type: pose}\n";
  if (with_odometry) rig += "  odometry: {type: odometry}\n";
  rig +=
      "transforms:\n  - parent: base_link\n    child: laser\n    xyz: [0.0, 0.0, 0.3]\n    rpy: [0.0, 0.0, "
      "0.0]\n";
  io::WriteTextFile(dir / "rig.yaml", rig);
  io::WriteScanStream(dir / "laser", log.scans);
  if (with_pose) io::WritePoseStream(dir / "pose", log.poses);
  if (with_odometry) io::WriteOdometryStream(dir / "odometry", log.odometry);
}

}  // namespace fusion::test
