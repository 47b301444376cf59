#include "costmap_output.hpp"

#include <cmath>
#include <cstdio>
#include <iostream>
#include <optional>
#include <sstream>
#include <set>
#include <vector>

#include "fusion/core/error.hpp"
#include "fusion/core/progress.hpp"
#include "fusion/costmap/map_output.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/map.hpp"
#include "fusion/pipeline/log_replay.hpp"
#include "fusion/track/figure.hpp"
#include "fusion/track/records.hpp"

namespace fs = std::filesystem;

namespace fusion::apps {
namespace {

// --costmap-every: a snapshot at most ten times a second of log time, and at most this many
// (each is a folder of maps and figures, a few hundred kB).
constexpr double kMinEveryS = 0.1, kMaxEveryS = 1e6;
constexpr std::size_t kMaxSnapshots = 10000;

std::string Num(double v) {
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

// Quoted, comma separated (JSON).
std::string Joined(const std::vector<std::string>& names) {
  std::string j;
  for (const auto& n : names) j += (j.empty() ? "\"" : ", \"") + n + "\"";
  return j;
}

// The costmap's frame: the pose stream's (map or odom), or base_link of a stationary robot.
std::string FrameOf(const pipeline::LogReplay& replay) {
  return replay.stationary() ? replay.sources().base_frame : replay.map_poses() ? "map" : "odom";
}
// "the map frame of 'pose'", for the tool's lines and figures.
std::string FrameText(const pipeline::LogReplay& replay) {
  if (replay.stationary()) return "the " + replay.sources().base_frame + " frame of the stationary robot";
  return "the " + FrameOf(replay) + " frame of '" + replay.pose_stream() + "'";
}

std::string SummaryJson(const pipeline::LogReplay& replay, TimeNs t, const std::string& static_source) {
  const costmap::LayeredCostmap& m = replay.costmap();
  const costmap::GridGeometry& g = m.geometry();
  std::size_t occ[4] = {0, 0, 0, 0}, free_cells = 0, unknown = 0;
  for (std::size_t i = 0; i < g.size(); ++i) {
    occ[0] += m.static_known().cells[i] && m.static_cost().cells[i] >= costmap::kCostObstacleThreshold;
    occ[1] += m.lidar().cost.cells[i] >= costmap::kCostObstacleThreshold;
    occ[2] += m.camera().cost.cells[i] >= costmap::kCostObstacleThreshold;
    occ[3] += m.fused().cells[i] == costmap::CellState::kOccupied;
    free_cells += m.fused().cells[i] == costmap::CellState::kFree;
    unknown += m.fused().cells[i] == costmap::CellState::kUnknown;
  }
  const auto& st = replay.stats();
  std::ostringstream j;
  j << "{\n"
    << "  \"timestamp_ns\": " << t << ",\n"
    << "  \"frame\": \"" << FrameOf(replay) << "\",\n"
    << "  \"pose_stream\": \"" << replay.pose_stream() << "\",\n"
    << "  \"stationary\": " << (replay.stationary() ? "true" : "false") << ",\n"
    << "  \"scan_streams\": [" << Joined(replay.scan_streams()) << "],\n"
    << "  \"depth_streams\": [" << Joined(replay.depth_streams()) << "],\n"
    << "  \"static_map\": \"" << static_source << "\",\n"
    << "  \"rolling_window\": " << (m.has_static_map() && !m.options().rolling ? "false" : "true") << ",\n"
    << "  \"width\": " << g.width << ", \"height\": " << g.height << ",\n"
    << "  \"resolution_m\": " << Num(g.resolution_m) << ",\n"
    << "  \"origin_m\": [" << Num(g.origin_m.x()) << ", " << Num(g.origin_m.y()) << "],\n"
    << "  \"occupied_cells\": {\"static\": " << occ[0] << ", \"lidar\": " << occ[1]
    << ", \"camera\": " << occ[2] << ", \"fused\": " << occ[3] << "},\n"
    << "  \"fused_free_cells\": " << free_cells << ", \"fused_unknown_cells\": " << unknown << ",\n"
    << "  \"scans\": " << st.scans << ", \"depth_frames\": " << st.depth_frames
    << ", \"skipped_without_pose\": " << st.skipped_no_pose << ", \"camera_band_points\": " << st.band_points
    << "\n"
    << "}\n";
  return j.str();
}

void WriteSnapshot(const pipeline::LogReplay& replay, TimeNs t, const fs::path& dir, const std::string& static_source) {
  costmap::WriteLayerMaps(replay.costmap(), dir);
  io::WritePng(dir / "costmap.png", costmap::RenderLayers(replay.costmap(), replay.PathSoFar()));
  io::WriteTextFile(dir / "summary.json", SummaryJson(replay, t, static_source));
}

// OUT/tracks/ (the contract's tracks stream), OUT/tracks.png and the `tracks` sensor in the rig.
void WriteTracks(const fs::path& out_dir, const pipeline::LogReplay& replay, const std::vector<io::TrackRecord>& rows,
                 const std::vector<Vec2>& points, io::Rig* rig, bool quiet) {
  io::WriteTrackStream(out_dir / "tracks", rows);
  track::TrackFigureOptions fo;
  fo.title = "tracks (confirmed) over the fused scan's returns, " + FrameText(replay);
  if (!rows.empty() || !points.empty()) track::WriteTracksFigure(out_dir / "tracks.png", points, rows, fo);
  io::SensorSpec spec;
  spec.name = "tracks";
  spec.type = io::StreamType::kTracks;
  rig->sensors["tracks"] = spec;
  if (!quiet) {
    std::set<std::int64_t> ids, moving;
    for (const auto& r : rows) {
      ids.insert(r.id);
      if (r.moving) moving.insert(r.id);
    }
    std::cout << "fusion-project: " << ids.size() << " confirmed tracks (" << moving.size()
              << " moving) in " << rows.size() << " rows; wrote tracks/ and tracks.png\n";
  }
}

}  // namespace

void AddCostmapOptions(CLI::App& app, CostmapArgs* args) {
  CLI::Option* on = app.add_flag("--costmap", args->enabled,
                                 "also write the multilayer fusion costmap (static, LiDAR, camera, fused) as map_server "
                                 "maps and figures: OUT/costmap/");
  app.add_option("--resolution", args->resolution_m, "costmap cell size [m]")->capture_default_str()->needs(on);
  app.add_option("--window", args->window_m, "side of the rolling costmap window without a static map [m]")
      ->capture_default_str()
      ->needs(on);
  app.add_option("--costmap-every", args->every_s,
                 "also write the costmap every SECONDS of log time, 0 or in [0.1, 1e6] (0 = only the final; "
                 "at most 10000 snapshots)")
      ->capture_default_str()
      ->needs(on);
  app.add_flag("--tracks", args->tracks,
               "also track people with the robot pipeline's tracker: OUT/tracks/data.csv (the tracks stream) and "
               "OUT/tracks.png");
  app.add_option("--map", args->map, "static map (map_server YAML) instead of LOG/map/map.yaml")->needs(on);
  app.add_flag(
      "--stationary", args->stationary,
      "for --costmap / --tracks of a log without pose or odometry (a laser bag of a standing robot): "
      "base_link stood at the origin for the whole log (a rig without base_link: the lasers' root frame)");
}

void ValidateCostmapArgs(const CostmapArgs& args) {
  if (args.stationary && !args.enabled && !args.tracks)
    throw InputError("--stationary: needs --costmap or --tracks (the replay it describes)");
  if (!(args.resolution_m > 0.0) || !std::isfinite(args.resolution_m))
    throw InputError("--resolution (" + Num(args.resolution_m) + ") must be > 0 metres");
  if (!(args.window_m >= 2 * args.resolution_m) || !std::isfinite(args.window_m))
    throw InputError("--window (" + Num(args.window_m) + ") must be at least two cells of --resolution");
  if (!(args.every_s == 0.0 || (args.every_s >= kMinEveryS && args.every_s <= kMaxEveryS)))
    throw InputError("--costmap-every (" + Num(args.every_s) + ") must be 0 or in [0.1, 1e6] seconds");
}

void WriteCostmapOutput(const CostmapArgs& args, const io::LogDir& log,
                        const pipeline::PipelineOptions& robot, const fs::path& out_dir, bool quiet,
                        io::Rig* rig) {
  if (!args.enabled && !args.tracks) return;
  ValidateCostmapArgs(args);

  // The robot's pipeline, fed by the log (its costmap only: no goal, no planning).
  pipeline::PipelineOptions options = robot;
  options.background_replan = false;
  std::optional<io::OccupancyGrid> static_map;
  std::string static_source = "none";
  if (!args.map.empty()) {
    static_map = io::ReadMap(args.map);
    static_source = args.map;
  }
  pipeline::LogReplayOptions replay_options;
  replay_options.laser = args.laser;
  replay_options.stationary = args.stationary;
  pipeline::LogReplay replay(log, options, replay_options, static_map);
  std::vector<io::TrackRecord> track_rows;
  std::vector<Vec2> scan_points;  // the control laser's returns in the pose frame, for the figure
  if (args.tracks) {
    if (replay.scan_streams().empty()) throw UnsolvableError(log.root.string() + ": --tracks needs a laser scan stream");
    const Isometry3 T_base_laser =
        log.rig.Tree().T(replay.sources().base_frame, replay.scan_streams().front());
    // T_base_laser by value: the callback runs after this block (AddressSanitizer saw
    // stack-use-after-scope when it was captured by reference).
    replay.on_scan = [&, T_base_laser](const pipeline::ScanTick& tick) {
      const std::vector<io::TrackRecord> rows = track::ToRecords(tick.tracks, /*confirmed_only=*/true);
      track_rows.insert(track_rows.end(), rows.begin(), rows.end());
      const Isometry3 T = replay.PoseAt(tick.fused_scan.t_ns).to3d() * T_base_laser;
      const Pose2 laser{T.translation().x(), T.translation().y(), std::atan2(T.linear()(1, 0), T.linear()(0, 0))};
      const std::vector<Vec2> returns = track::ScanPoints(tick.fused_scan, laser);
      scan_points.insert(scan_points.end(), returns.begin(), returns.end());
    };
  }
  if (!args.enabled) {
    replay.AdvanceToEnd();
    WriteTracks(out_dir, replay, track_rows, scan_points, rig, quiet);
    return;
  }
  if (!static_map && replay.costmap().has_static_map()) static_source = log.MapYaml()->string();

  const fs::path root = out_dir / "costmap";
  std::size_t frames = 0;
  if (args.every_s > 0.0) {
    const TimeNs step = std::max<TimeNs>(1, SecondsToNs(args.every_s));
    const std::size_t total = static_cast<std::size_t>((replay.end_time() - replay.start_time()) / step) + 1;
    if (total > kMaxSnapshots)
      throw InputError("--costmap-every " + Num(args.every_s) + ": " + std::to_string(total) +
                       " snapshots of the log's " +
                       Num(NsToSeconds(replay.end_time() - replay.start_time())) + " s, more than " +
                       std::to_string(kMaxSnapshots) + "; give a longer period");
    Progress progress("costmap", total, !quiet && Progress::StderrIsTerminal());
    std::string index = "#timestamp [ns],folder\n";
    for (TimeNs t = replay.start_time(); t <= replay.end_time(); t += step) {
      replay.AdvanceTo(t);
      const std::string name = std::to_string(t);
      WriteSnapshot(replay, t, root / "frames" / name, static_source);
      index += name + "," + name + "\n";
      progress.Update(++frames);
    }
    progress.Finish();
    io::WriteTextFile(root / "frames" / "data.csv", index);
  }
  replay.AdvanceToEnd();
  WriteSnapshot(replay, replay.end_time(), root / "final", static_source);
  if (args.tracks) WriteTracks(out_dir, replay, track_rows, scan_points, rig, quiet);
  if (!quiet) {
    const auto& st = replay.stats();
    const auto& g = replay.costmap().geometry();
    std::cout << "fusion-project: costmap " << g.width << "x" << g.height << " cells at " << g.resolution_m
              << " m in " << FrameText(replay) << " (static map: " << static_source << "); " << st.scans
              << " scans, " << st.depth_frames << " depth frames"
              << (st.skipped_no_pose ? ", " + std::to_string(st.skipped_no_pose) + " without pose" : "")
              << (frames ? "; " + std::to_string(frames) + " snapshots" : "") << "; wrote costmap/final\n";
  }
}

}  // namespace fusion::apps
