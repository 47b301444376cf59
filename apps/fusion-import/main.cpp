// fusion-import: a ROS 1 or ROS 2 bag to a log directory (contract: ../shared/contracts/log-format.md).
#include <CLI/CLI.hpp>

#include <iostream>

#include "common/parse_args.hpp"
#include "fusion/core/progress.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/cli.hpp"
#include "fusion/io/rig.hpp"
#include "fusion/ros/bag_import.hpp"

int main(int argc, char** argv) {
  CLI::App app{"Imports a ROS 1 bag (uncompressed, bz2 or lz4) or a ROS 2 bag (a rosbag2 directory with metadata.yaml "
               "and .mcap or .db3 files, or a bare .mcap / .db3; MCAP chunks none, zstd, lz4) into a log directory: depth and colour images "
               "(+ camera_info -> rig intrinsics), scans, odometry, poses (PoseStamped or TF map -> base_link), "
               "cmd_vel, /tf_static -> rig transforms, /map -> map/."};
  std::string bag, out, topics;
  bool quiet = false, overwrite = false;
  app.add_option("--bag", bag, "input bag: ROS 1 .bag, rosbag2 directory, .mcap or .db3")->required();
  app.add_option("--out", out, "output log directory (written atomically; an existing one is replaced only when it is an earlier fusion-import output, see --overwrite)")->required();
  app.add_option("--topics", topics,
                 "YAML topic mapping that replaces auto-detection (the format printed by a run without it)");
  app.add_flag("--quiet", quiet, "print nothing but errors; no progress bar");
  app.add_flag("--overwrite", overwrite, "replace --out even when it is not an earlier fusion-import output");
  app.footer(
      "Example:\n"
      "  fusion-import --bag out/robot_fused.bag --out out/imported > out/topics.yaml\n"
      "  fusion-import --bag out/robot_fused.bag --out out/imported --topics out/topics.yaml\n"
      "  fusion-import --bag out/robot_fused.mcap --out out/imported_mcap\n"
      "(--bag also takes a rosbag2 directory with metadata.yaml, a bare .mcap or a .db3)\n"
      "The detected mapping is printed as YAML; save it, edit it, pass it with --topics.\n"
      "A truncated MCAP file is read up to the damage, with a warning.\n"
      "Exit codes: 0 done, 2 bad usage or unreadable bag (unindexed, truncated ROS 1 bag; damaged chunk, undecodable schema), 1 internal error.");
  if (const auto code = fusion::apps::ParseArgs(app, argc, argv, "fusion-import")) return *code;
  return fusion::io::RunTool("fusion-import", [&] {
    fusion::io::OutputOptions out_options;
    out_options.tool = "fusion-import";
    out_options.inputs = {{"--bag", bag}, {"--topics", topics}};
    out_options.overwrite = overwrite;
    fusion::io::CheckOutputPath(out, out_options);  // before reading the bag: an input is never replaced
    const fusion::ros::BagInfo info = fusion::ros::InspectBag(bag);
    const fusion::ros::TopicMapping mapping =
        topics.empty() ? fusion::ros::AutoMapping(info) : fusion::ros::ReadTopicMapping(topics, info);
    if (!quiet) {
      std::cout << "# " << bag << ": " << info.messages << " messages on " << info.topics.size() << " topics, "
                << fusion::NsToSeconds(info.end_ns - info.begin_ns) << " s\n"
                << "# topic mapping" << (topics.empty() ? " (auto-detected; override with --topics FILE)" : " (" + topics + ")")
                << ":\n"
                << fusion::ros::MappingToYaml(mapping) << std::flush;
    }
    fusion::io::OutputDir dir(out, out_options);
    fusion::ros::ImportOptions options;
    options.show_progress = !quiet && fusion::Progress::StderrIsTerminal();
    const fusion::ros::ImportResult result = fusion::ros::ImportBag(bag, mapping, dir.path(), options);
    dir.Commit();
    for (const auto& w : result.warnings) std::cerr << "fusion-import: warning: " << w << "\n";
    if (!quiet) {
      std::cout << "# wrote " << out << ":";
      for (const auto& s : result.streams)
        std::cout << " " << s.stream << " (" << fusion::io::ToString(s.type) << ", " << s.written << ")";
      std::cout << "; " << result.rig_transforms << " rig transforms" << (result.map_written ? "; map/" : "") << "\n";
    }
    return 0;
  });
}
