#pragma once
// fusion-project --costmap (issue 6; owned by the costmap module): the multilayer fusion costmap of
// the log, replayed from its scans, depth frames and poses, written as ROS map_server maps and
// colour figures under OUT/costmap/.
//
//   OUT/costmap/final/{static,lidar,camera,fused}.{yaml,pgm}   the costmap after the whole log
//   OUT/costmap/final/costmap.png                              all layers in the paper's colours + path
//   OUT/costmap/final/summary.json                             grid, pose source, counts
//   OUT/costmap/frames/<t_ns>/...                              the same every --costmap-every seconds
//   OUT/costmap/frames/data.csv                                #timestamp [ns],folder
// fusion-project --tracks: the people the robot pipeline's tracker follows in the same replay,
//   OUT/tracks/data.csv   the `tracks` stream (docs/log-format.md): every confirmed track after
//                         every scan of the control laser, pose frame
//   OUT/tracks.png        their trajectories over the laser's returns (metric axes, legend)
#include <CLI/CLI.hpp>
#include <filesystem>
#include <string>

#include "fusion/io/log.hpp"
#include "fusion/pipeline/robot_pipeline.hpp"
#include "fusion/project/projection.hpp"

namespace fusion::apps {

struct CostmapArgs {
  bool enabled = false;        ///< --costmap
  double resolution_m = 0.05;  ///< --resolution, metres per cell
  double window_m = 20.0;      ///< --window, metres (rolling window side, without a static map)
  double every_s = 0.0;        ///< --costmap-every, seconds (0: final only)
  std::string map;             ///< --map, a map_server YAML overriding the log's map/
  bool tracks = false;         ///< --tracks
  bool stationary = false;     ///< --stationary: no pose stream, the robot stood at the origin
  std::string laser;           ///< the control laser (the tool's --scan choice); "": the rig's first
};

/// Adds --costmap, --resolution, --window, --costmap-every, --map (the last four need --costmap),
/// --tracks and --stationary to `app`.
void AddCostmapOptions(CLI::App& app, CostmapArgs* args);

/// Checks the options with the flags' names (InputError): call before the work.
void ValidateCostmapArgs(const CostmapArgs& args);

/// Replays the log into the costmap and writes `out_dir`/costmap/ (out_dir: the tool's temporary
/// output directory, committed by the caller). `robot`: the pipeline's options (the tool's own
/// projection, so scans and costmap agree, and --resolution / --window in robot.costmap). Errors: InputError
/// for invalid options or unreadable input (naming the option or file), UnsolvableError without poses (and
/// without --stationary).
/// With args.tracks, also writes OUT/tracks/ and OUT/tracks.png and adds the `tracks` sensor to
/// *rig (the output's rig.yaml). Does nothing when neither --costmap nor --tracks was given.
void WriteCostmapOutput(const CostmapArgs& args, const io::LogDir& log,
                        const pipeline::PipelineOptions& robot, const std::filesystem::path& out_dir,
                        bool quiet, io::Rig* rig);

}  // namespace fusion::apps
