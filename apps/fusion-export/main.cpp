// fusion-export: log directories (a recording and the results of our tools) to one ROS 1 bag,
// one ROS 2 MCAP file, or one MCAP file of Foxglove's schemas.
#include <CLI/CLI.hpp>

#include <cmath>
#include <iostream>
#include <optional>

#include "common/parse_args.hpp"
#include "fusion/core/error.hpp"
#include "fusion/core/progress.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/cli.hpp"
#include "fusion/ros/bag_export.hpp"

int main(int argc, char** argv) {
  CLI::App app{"Exports log directories to a ROS 1 bag for rviz and rqt_bag, or (--out *.mcap) to an MCAP file in "
               "ROS 2 CDR with the message definitions (Foxglove, any MCAP reader; profile ros2): images + camera_info, "
               "scans (camera_scan, fused_scan too), odometry, poses, cmd_vel (geometry_msgs/Twist), rig -> /tf_static, "
               "map/ -> /map, costmap/final/*.yaml -> /costmap/<layer> (nav_msgs/OccupancyGrid), /tf for map, odom "
               "and base_link. Imported logs keep the bag's topic names, frames and stamps; a log without rig.yaml "
               "(fusion-plan's OUT) is published under its folder's name. --foxglove writes Foxglove's own schemas "
               "instead (RawImage, CameraCalibration, LaserScan, Grid, FrameTransforms, PoseInFrame, the trajectory "
               "on /path, the footprint on /footprint)."};
  std::vector<std::string> logs;
  std::string out, compression, map_frame = "map", odom_frame = "odom", base_frame = "base_link";
  bool quiet = false, overwrite = false, foxglove = false;
  std::optional<double> time_offset_s;
  app.add_option("--log", logs, "log directory; repeat to merge logs (e.g. a recording and fusion-project's OUT)")
      ->required();
  app.add_option("--out", out, "output bag, or *.mcap (written under a temporary name, renamed at the end)")->required();
  app.add_option("--compression", compression, "chunk compression: none, lz4, bz2 (bag; default lz4); none, zstd, lz4 (MCAP; default zstd)");
  app.add_flag("--foxglove", foxglove, "with --out *.mcap: Foxglove's well-known schemas (JSON) instead of ROS 2 CDR");
  app.add_option("--map-frame", map_frame, "frame of poses, maps and costmaps")->capture_default_str();
  app.add_option("--odom-frame", odom_frame, "frame of odometry")->capture_default_str();
  app.add_option("--base-frame", base_frame, "the robot's frame")->capture_default_str();
  app.add_option("--time-offset", time_offset_s,
                 "seconds added to every stamp (default: 0, or 1 when the logs' clock starts at 0, which tf reads as "
                 "\"latest\")");
  app.add_flag("--quiet", quiet, "print nothing but errors; no progress bar");
  app.add_flag("--overwrite", overwrite, "replace an existing --out file");
  app.footer(
      "Example:\n"
      "  fusion-export --log out/demo/run --log out/demo/project --out out/robot_fused.bag\n"
      "  rqt_bag out/robot_fused.bag\n"
      "  fusion-export --log out/demo/run --log out/demo/project --out out/robot_fused.mcap\n"
      "  fusion-export --log out/demo/run --log out/demo/project --out out/robot_fused_foxglove.mcap --foxglove\n"
      "(.mcap: ROS 2 CDR with the message definitions; --foxglove: Foxglove's own schemas)\n"
      "Exit codes: 0 done, 2 bad usage or unreadable log, 1 internal error.");
  if (const auto code = fusion::apps::ParseArgs(app, argc, argv, "fusion-export")) return *code;
  return fusion::io::RunTool("fusion-export", [&] {
    fusion::io::OutputOptions out_options;
    out_options.tool = "fusion-export";
    for (const auto& l : logs) out_options.inputs.emplace_back("--log", l);
    out_options.overwrite = overwrite;
    fusion::io::CheckOutputFile(out, out_options);  // an input, or a file not asked to be replaced, is never lost
    fusion::ros::ExportOptions options;
    const auto format = fusion::ros::ExportFormatOf(out, foxglove);
    if (!format) throw fusion::InputError("--foxglove: needs --out *.mcap (got " + out + ")");
    options.format = *format;
    if (options.format == fusion::ros::ExportFormat::kRosbag1) {
      const auto c = fusion::ros::ParseBagCompression(compression.empty() ? "lz4" : compression);
      if (!c) throw fusion::InputError("--compression: '" + compression + "' is not none, lz4 or bz2 (a ROS 1 bag)");
      options.compression = *c;
    } else {
      const auto c = fusion::rosbag2::ParseMcapCompression(compression.empty() ? "zstd" : compression);
      if (!c) throw fusion::InputError("--compression: '" + compression + "' is not none, zstd or lz4 (an MCAP file)");
      options.mcap_compression = *c;
    }
    options.map_frame = map_frame;
    options.odom_frame = odom_frame;
    options.base_frame = base_frame;
    options.show_progress = !quiet && fusion::Progress::StderrIsTerminal();
    if (time_offset_s) {
      if (!std::isfinite(*time_offset_s) || std::abs(*time_offset_s) > 1e9)
        throw fusion::InputError("--time-offset: must be a finite number of seconds");
      options.time_offset_ns = static_cast<std::int64_t>(std::llround(*time_offset_s * 1e9));
    }
    std::vector<std::filesystem::path> paths(logs.begin(), logs.end());
    const fusion::ros::ExportResult result = fusion::ros::ExportLogs(paths, out, options);
    for (const auto& w : result.warnings) std::cerr << "fusion-export: warning: " << w << "\n";
    if (!quiet) {
      std::cout << out << ": " << result.messages << " messages\n";
      for (const auto& t : result.topics) std::cout << "  " << t.topic << " (" << t.datatype << "): " << t.messages << "\n";
    }
    return 0;
  });
}
