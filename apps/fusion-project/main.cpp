// fusion-project: the depth cameras of a log onto the LiDAR's scan plane (camera_scan), fused with
// the laser (fused_scan). Contract: issue 5 and ../shared/contracts/log-format.md. With a laser the
// rows are made by the robot's pipeline (pipeline::ReplayScans -> RobotPipeline::OnScan, issue 14);
// without one (instants at the depth frames), by a batch of its own below.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <limits>
#include <opencv2/core/mat.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "common/parse_args.hpp"
#include "costmap_output.hpp"  // costmap (issue 6): --costmap
#include "figures.hpp"         // issue 18: virtual_scan.png, scan_polar.png, costmap/final/layers.png
#include "fusion/core/error.hpp"
#include "fusion/core/progress.hpp"
#include "fusion/core/time.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/cli.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/log.hpp"
#include "fusion/io/log_check.hpp"
#include "fusion/io/pcd.hpp"
#include "fusion/io/streams.hpp"
#include "fusion/pipeline/options_yaml.hpp"
#include "fusion/pipeline/scan_replay.hpp"
#include "fusion/project/fusion.hpp"
#include "fusion/project/prefetch.hpp"
#include "fusion/project/projection.hpp"
#include "fusion/project/rig_cameras.hpp"
#include "fusion/project/voxel.hpp"

namespace fs = std::filesystem;
using namespace fusion;

namespace {

constexpr const char* kTool = "fusion-project";
constexpr const char* kCameraScan = "camera_scan";
constexpr const char* kFusedScan = "fused_scan";
constexpr const char* kCloudStream = "camera_cloud";    // --clouds: <t>.pcd per output scan
constexpr const char* kPointsStream = "camera_points";  // --points: <t>.csv per output scan
constexpr double kGridIncrementRad = 0.25 * kPi / 180.0;  // camera_scan grid without a laser
constexpr size_t kPrefetchFrames = 8;  // depth frames decoded and projected ahead of the output

struct Args {
  std::string log, out, rig;
  double min_height_m = 0.05, max_height_m = 1.2;
  std::vector<std::string> cameras;
  std::string scan;
  double max_age_s = 0.1;
  double range_min_m = 0.2, range_max_m = 6.0;
  int min_support_px = 3;
  double edge_jump_ratio = 0.1;
  bool clouds = false, points = false, quiet = false, overwrite = false;
  double voxel_m = 0.0;
  std::string config;           // --config: the robot's options YAML
  std::set<std::string> given;  // the flags on the command line (they override --config's keys)
  apps::CostmapArgs costmap;  // costmap (issue 6): --costmap, --resolution, --window, --costmap-every, --map
};

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

/// The robot's options: --config's file (pipeline::ReadRobotConfig) or the defaults, with the
/// flags the user gave over its keys (without --config every flag, given or default). Checks the
/// numbers with the names the user wrote: the flag, or FILE: section.key for a file's value.
pipeline::PipelineOptions OptionsFromArgs(const Args& a) {
  pipeline::RobotConfig c;
  if (!a.config.empty()) c = pipeline::ReadRobotConfig(a.config);
  const auto flag = [&](const char* f) { return a.config.empty() || a.given.count(f) > 0; };
  const auto name = [&](const char* f, const char* key) {
    return flag(f) ? std::string(f) : a.config + ": " + key;
  };
  project::ProjectionOptions& o = c.projection;
  if (flag("--min-height")) o.min_height_m = a.min_height_m;
  if (flag("--max-height")) o.max_height_m = a.max_height_m;
  if (flag("--range-min")) o.range_min_m = a.range_min_m;
  if (flag("--range-max")) o.range_max_m = a.range_max_m;
  if (flag("--min-support")) o.min_support_px = a.min_support_px;
  if (flag("--edge-jump")) o.edge_jump_ratio = a.edge_jump_ratio;
  if (flag("--max-age")) c.max_age_s = a.max_age_s;
  if (flag("--resolution")) c.costmap.resolution_m = a.costmap.resolution_m;
  if (flag("--window")) c.costmap.window_m = a.costmap.window_m;
  if (!std::isfinite(o.min_height_m) || !std::isfinite(o.max_height_m) || !(o.min_height_m < o.max_height_m))
    throw InputError(name("--min-height", "projection.min_height_m") + " (" + Num(o.min_height_m) +
                     ") must be below " + name("--max-height", "projection.max_height_m") + " (" +
                     Num(o.max_height_m) + ")");
  if (!(o.range_min_m >= 0.0) || !std::isfinite(o.range_max_m) || !(o.range_min_m < o.range_max_m))
    throw InputError(name("--range-min", "projection.range_min_m") + " (" + Num(o.range_min_m) + ") and " +
                     name("--range-max", "projection.range_max_m") + " (" + Num(o.range_max_m) +
                     ") must satisfy 0 <= range-min < range-max");
  if (!(c.max_age_s >= 0.0) || !std::isfinite(c.max_age_s))
    throw InputError(name("--max-age", "pipeline.max_age_s") + " (" + Num(c.max_age_s) +
                     ") must be >= 0 seconds");
  if (!(a.voxel_m >= 0.0) || !std::isfinite(a.voxel_m))
    throw InputError("--voxel (" + Num(a.voxel_m) + ") must be > 0 metres (or 0: no downsampling)");
  if (o.min_support_px < 1 || o.min_support_px > 64)
    throw InputError(name("--min-support", "projection.min_support_px") + " (" + Num(o.min_support_px) +
                     ") must be in [1, 64]");
  if (!(o.edge_jump_ratio >= 0.0) || !std::isfinite(o.edge_jump_ratio))
    throw InputError(name("--edge-jump", "projection.edge_jump_ratio") + " (" + Num(o.edge_jump_ratio) +
                     ") must be >= 0");
  if (!(c.costmap.window_m >= 2 * c.costmap.resolution_m))
    throw InputError(name("--window", "costmap.window_m") + " (" + Num(c.costmap.window_m) +
                     ") must be at least two cells of " + name("--resolution", "costmap.resolution_m") +
                     " (" + Num(c.costmap.resolution_m) + ")");
  o.Validate();
  c.Validate();
  return c;
}

/// One depth camera of the log: its rays and its frames.
struct CameraStream {
  project::DepthCamera cam;
  fs::path dir;
  std::vector<io::ImageRecord> frames;
  std::vector<TimeNs> times;
};

/// Reads the depth frame `index` of `s` into *m (memory reused), checked against the rig's resolution.
void LoadDepthFrame(const io::LogDir& log, const CameraStream& s, size_t index, io::PngReader* reader, cv::Mat* m) {
  const fs::path path = log.ImagePath(s.cam.name, s.frames[index].filename);
  reader->ReadDepth(path, m);
  if (m->cols != s.cam.camera.width || m->rows != s.cam.camera.height)
    throw InputError(path.string() + ": depth image is " + std::to_string(m->cols) + "x" + std::to_string(m->rows) +
                     ", the rig says " + std::to_string(s.cam.camera.width) + "x" +
                     std::to_string(s.cam.camera.height) + " for sensor " + s.cam.name);
}

/// The frame a camera gave one output instant, and its projection's counts.
struct CameraUse {
  std::optional<size_t> frame;  // none: no frame within --max-age
  project::ProjectionStats stats;
};

/// Without a laser: one depth frame projected onto the combined FOV grid, computed once, used by
/// every instant that associates with the frame (ScanAccumulator::Merge gives exactly the result
/// of projecting the frame into each instant's accumulator).
struct FrameJob {
  size_t camera = 0, frame = 0;
};
struct ProjectedFrame {
  project::ScanAccumulator acc;
  project::ProjectionStats stats;
  Points3f cloud;              // --clouds
  std::vector<Vec2f> planar;   // --points
};
/// Per worker thread: reused decode and projection memory.
struct WorkerScratch {
  io::PngReader reader;
  cv::Mat depth;
  project::ProjectionScratch projection;
};

/// The laser frame of the projection and its scan stream (if the log has one).
struct LaserChoice {
  std::string frame = "base_link";
  std::optional<std::string> stream;
  std::size_t lasers = 0;  ///< scan streams of the log (the others feed only the costmap)
};

LaserChoice ChooseLaser(const io::LogDir& log, const Args& args, const std::string& rig_origin) {
  LaserChoice choice;
  if (!args.scan.empty()) {
    const io::SensorSpec& s = log.rig.Sensor(args.scan);
    if (s.type != io::StreamType::kScan)
      throw InputError("--scan " + args.scan + ": " + rig_origin + " says its type is " + io::ToString(s.type));
    if (!log.HasStream(args.scan))
      throw InputError("--scan " + args.scan + ": " + io::DataCsv(log.StreamDir(args.scan)).string() + " is missing");
    choice.frame = args.scan;
    choice.stream = args.scan;
    return choice;
  }
  std::vector<std::string> present = log.Streams(io::StreamType::kScan);
  present.erase(std::remove_if(present.begin(), present.end(),
                               [](const std::string& n) { return n == kCameraScan || n == kFusedScan; }),
                present.end());
  // Several lasers: the cameras go onto the first one's beams (the replay's control laser, the
  // rig's first scan stream); the costmap takes every one at its own mount.
  choice.lasers = present.size();
  if (!present.empty()) {
    choice.frame = present[0];
    choice.stream = present[0];
    return choice;
  }
  // No scan stream: project onto the plane of the rig's scan sensor if it has exactly one.
  const auto sensors = log.rig.SensorsOfType(io::StreamType::kScan);
  if (sensors.size() == 1) choice.frame = sensors[0];
  return choice;
}

std::vector<std::string> ChooseCameras(const io::LogDir& log, const Args& args, const std::string& rig_origin) {
  if (args.cameras.empty()) {
    auto names = log.Streams(io::StreamType::kDepth);
    if (names.empty())
      throw InputError(log.root.string() + ": no depth stream (a depth sensor of " + rig_origin +
                       " with <name>/data.csv)");
    return names;
  }
  std::set<std::string> seen;
  for (const auto& name : args.cameras) {
    if (!seen.insert(name).second) throw InputError("--cameras: " + name + " is listed twice");
    if (!log.rig.sensors.count(name)) throw InputError("--cameras: " + name + ": no such sensor in " + rig_origin);
    if (log.rig.sensors.at(name).type != io::StreamType::kDepth)
      throw InputError("--cameras: " + name + ": " + rig_origin + " says its type is " +
                       io::ToString(log.rig.sensors.at(name).type) + ", not depth");
    if (!log.HasStream(name))
      throw InputError("--cameras: " + name + ": " + io::DataCsv(log.StreamDir(name)).string() + " is missing");
  }
  return args.cameras;
}

std::string Percent(std::int64_t part, std::int64_t whole) {
  if (whole <= 0) return "-";
  char text[32];
  std::snprintf(text, sizeof text, "%.0f %%", 100.0 * static_cast<double>(part) / static_cast<double>(whole));
  return text;
}

/// Why a camera put no point into camera_scan ("" when it did): no frame near any scan, no depth
/// within the range limits (with the depth its images read as: depth_scale 1 for millimetre
/// images reads 1.5 m as 1500 m), or every point outside the height band or the scan's beams.
std::string SilentCameraProblem(const io::LogDir& log, const CameraStream& s,
                                const project::ProjectionStats& st, size_t frames_used,
                                const project::ProjectionOptions& o, const std::string& rig_origin) {
  const std::string name = s.cam.name;
  if (frames_used == 0)
    return name + " contributed nothing: none of its " + std::to_string(s.frames.size()) +
           " frames is within --max-age before a scan (another clock, or the stream is late)";
  if (st.accepted > 0) return "";
  std::ostringstream why;
  why << name << " contributed no point to camera_scan (" << frames_used << " frames): ";
  if (st.valid_depth == 0) {
    // The depth its images hold, as the rig's depth_scale reads it: one frame's median non-zero value.
    io::PngReader reader;
    cv::Mat depth;
    LoadDepthFrame(log, s, s.frames.size() / 2, &reader, &depth);
    std::vector<std::uint16_t> values;
    for (int v = 0; v < depth.rows; ++v)
      for (int u = 0; u < depth.cols; ++u)
        if (const std::uint16_t d = depth.at<std::uint16_t>(v, u)) values.push_back(d);
    why << "no depth within --range-min " << o.range_min_m << " .. --range-max " << o.range_max_m << " m";
    if (values.empty()) {
      why << " (its frames hold no depth at all)";
    } else {
      std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2),
                       values.end());
      const double median_m = values[values.size() / 2] * s.cam.depth_scale;
      why << "; its images read as a median depth of " << median_m << " m with depth_scale "
          << s.cam.depth_scale << " (" << rig_origin << ": sensors." << name << ".depth_scale";
      if (median_m > o.range_max_m) why << "; 16-bit millimetre images, as the D435's, want 0.001";
      why << ")";
    }
  } else if (st.rejected_height + st.rejected_edge >= st.valid_depth) {
    why << "all " << st.valid_depth << " pixels with depth are outside the height band --min-height "
        << o.min_height_m << " .. --max-height " << o.max_height_m << " m (is its mount in " << rig_origin
        << " tilted or placed wrong? fusion-rig draws it)";
  } else {
    why << "its " << st.outside_grid << " points in the band lie outside the laser's beams";
  }
  return why.str();
}

/// The instants to emit camera_scan at: the laser's scans, or every depth frame.
struct Instant {
  TimeNs t_ns = 0;
  const io::ScanRecord* laser = nullptr;  // null without a scan stream
};

void WritePointsCsv(const fs::path& path, const std::vector<Vec2f>& points) {
  std::string text = "#x [m],y [m]\n";
  text.reserve(points.size() * 20 + 16);
  char buf[64];
  for (const Vec2f& p : points) {
    const int n = std::snprintf(buf, sizeof(buf), "%.4f,%.4f\n", p.x(), p.y());
    text.append(buf, static_cast<size_t>(n));
  }
  io::WriteTextFile(path, text);
}

/// A log without depth streams: nothing to project; the costmap (static and LiDAR layers) and the
/// tracks when asked for, else exit 3.
int RunLidarOnly(const Args& args, const io::LogDir& log, const pipeline::PipelineOptions& robot_options,
                 const io::OutputOptions& out_options, const std::string& rig_origin) {
  if (!args.costmap.enabled && !args.costmap.tracks)
    throw UnsolvableError(
        log.root.string() + ": no depth stream (a depth sensor of " + rig_origin +
        " with <name>/data.csv): nothing to project onto the laser's plane; a LiDAR-only log "
        "gets its costmap (static and LiDAR layers) with --costmap");
  io::OutputDir out(args.out, out_options);
  io::Rig rig = log.rig;
  apps::CostmapArgs costmap_args = args.costmap;
  costmap_args.laser = args.scan;  // the control laser (the tracker's clock); "" = the rig's first
  apps::WriteCostmapOutput(costmap_args, log, robot_options, out.path(), args.quiet, &rig);
  if (args.costmap.enabled) apps::WriteLayersFigure(out.path() / "costmap" / "final");
  io::WriteRig(out.path() / "rig.yaml", rig);
  out.Commit();
  if (!args.quiet)
    std::cout << kTool << ": no depth stream: no camera_scan / fused_scan, only what the lasers give; wrote "
              << args.out << "\n";
  return 0;
}

int Run(const Args& args) {
  const pipeline::PipelineOptions robot_options = OptionsFromArgs(args);
  const project::ProjectionOptions& options = robot_options.projection;
  const double max_age_s = robot_options.max_age_s;
  apps::ValidateCostmapArgs(args.costmap);
  io::OutputOptions out_options;
  out_options.tool = "fusion-project";
  out_options.inputs = {
      {"--log", args.log}, {"--rig", args.rig}, {"--map", args.costmap.map}, {"--config", args.config}};
  out_options.overwrite = args.overwrite;
  io::CheckOutputPath(args.out, out_options);  // before the work: an input is never replaced
  const std::optional<fs::path> rig_override = args.rig.empty() ? std::nullopt : std::optional<fs::path>(args.rig);
  const io::LogDir log = io::LogDir::Open(args.log, rig_override);
  const std::string rig_origin = rig_override ? args.rig : (log.root / "rig.yaml").string();
  if (args.cameras.empty() && log.Streams(io::StreamType::kDepth).empty())
    return RunLidarOnly(args, log, robot_options, out_options, rig_origin);

  // ---- input: laser, cameras, frames ---------------------------------------------------------
  const LaserChoice laser = ChooseLaser(log, args, rig_origin);
  apps::CostmapArgs costmap_args = args.costmap;
  if (laser.stream) costmap_args.laser = *laser.stream;  // the control laser: the one projected onto
  std::vector<io::ScanRecord> scans;
  if (laser.stream) scans = io::ReadScanStream(log.StreamDir(*laser.stream));

  std::vector<CameraStream> streams;
  for (const auto& name : ChooseCameras(log, args, rig_origin)) {
    CameraStream s;
    s.dir = log.StreamDir(name);
    s.frames = io::ReadImageStream(s.dir);
    log.CheckFirstFrameResolution(name, s.frames);  // before the rays are built for the rig's resolution
    s.cam = project::MakeDepthCamera(log.rig, name, laser.frame, rig_origin);
    s.times = io::Timestamps(s.frames);
    streams.push_back(std::move(s));
  }

  // Timestamps in nanoseconds (a scan in milliseconds is named, not met as "another clock"), then
  // one clock: a stream off by 1000 s is named, not left without a single frame for any scan.
  io::RequireNanosecondTimestamps(log);
  std::vector<io::StreamTimeSpan> spans;
  if (laser.stream) spans.push_back(io::SpanOf(*laser.stream, scans));
  for (const auto& s : streams) spans.push_back(io::SpanOf(s.cam.name, s.frames));
  io::RequireOneClock(log, spans, SecondsToNs(max_age_s));

  std::vector<Instant> instants;
  if (laser.stream) {
    for (const auto& s : scans) instants.push_back({s.t_ns, &s});
  } else {
    std::set<TimeNs> t;
    for (const auto& s : streams) t.insert(s.times.begin(), s.times.end());
    for (TimeNs ti : t) instants.push_back({ti, nullptr});
  }
  std::vector<const project::CameraRays*> all_rays;
  double camera_range_max_m = 0.0;
  for (const auto& s : streams) {
    all_rays.push_back(&s.cam.rays);
    camera_range_max_m = std::max(camera_range_max_m, s.cam.rays.MaxPlanarRange(options.range_max_m));
  }
  const project::ScanGrid fov_grid =
      laser.stream ? project::ScanGrid{} : project::CombinedFovGrid(all_rays, kGridIncrementRad);
  // The grid of every laser scan must be usable before anything is written.
  const fs::path scan_csv = laser.stream ? io::DataCsv(log.StreamDir(*laser.stream)) : fs::path();
  for (size_t i = 0; i < scans.size(); ++i) {
    const project::ScanGrid g{scans[i].angle_min_rad, scans[i].angle_increment_rad,
                              static_cast<int>(scans[i].ranges_m.size())};
    try {
      g.Validate();
    } catch (const Error& e) {
      throw InputError(scan_csv.string() + ": line " + std::to_string(i + 2) + ": " + e.what());
    }
  }

  // ---- output --------------------------------------------------------------------------------
  io::OutputDir out(args.out, out_options);
  io::StreamCsvWriter camera_scan_csv(out.path() / kCameraScan, io::kScanHeader);
  io::StreamCsvWriter fused_scan_csv(out.path() / kFusedScan, io::kScanHeader);
  std::optional<io::StreamCsvWriter> cloud_index, points_index;
  if (args.clouds) cloud_index.emplace(out.path() / kCloudStream, io::kImageHeader);
  if (args.points) points_index.emplace(out.path() / kPointsStream, io::kImageHeader);

  project::ProjectionStats total;
  std::vector<project::ProjectionStats> per_camera(streams.size());
  std::vector<size_t> used_per_camera(streams.size(), 0);
  size_t frames_used = 0, frames_missing = 0;
  // The figures' instant: the scan where the cameras see most that the laser misses (beams nearer
  // than the laser's by kFigureNearerM), else the one with the most camera beams; the first of equals.
  constexpr float kFigureNearerM = 0.05f;
  std::optional<size_t> figure_instant;
  int figure_score = -1;
  project::ScanGrid figure_grid;
  std::vector<float> figure_camera, figure_fused;
  std::vector<std::optional<size_t>> figure_frames(streams.size());
  Progress progress("project", instants.size(), !args.quiet && Progress::StderrIsTerminal());

  // -- one instant's outputs: its rows, the figure's choice, the point outputs and the counts;
  // uses[c]: the frame camera c gave it (and its projection's counts), if any.
  auto emit = [&](size_t i, const io::ScanRecord& camera_row, const io::ScanRecord& fused_row,
                  const std::vector<CameraUse>& uses, const Points3f& cloud,
                  const std::vector<Vec2f>& planar) {
    const Instant& instant = instants[i];
    for (size_t c = 0; c < streams.size(); ++c) {
      if (!uses[c].frame) {
        ++frames_missing;
        continue;
      }
      total.Add(uses[c].stats);
      per_camera[c].Add(uses[c].stats);
      ++used_per_camera[c];
      ++frames_used;
    }
    camera_scan_csv.Write(camera_row);
    fused_scan_csv.Write(fused_row);
    const std::vector<float>& camera_ranges = camera_row.ranges_m;
    int score = 0;
    for (size_t b = 0; b < camera_ranges.size(); ++b) {
      const bool camera_return = std::isfinite(camera_ranges[b]);
      if (!instant.laser) {
        score += camera_return;
      } else if (camera_return) {
        const float l = instant.laser->IsReturn(b) ? instant.laser->ranges_m[b] : INFINITY;
        score += camera_ranges[b] < l - kFigureNearerM;
      }
    }
    if (score > figure_score) {
      figure_score = score;
      figure_instant = i;
      figure_grid = {camera_row.angle_min_rad, camera_row.angle_increment_rad,
                     static_cast<int>(camera_ranges.size())};
      figure_camera = camera_ranges;
      figure_fused = fused_row.ranges_m;
      for (size_t c = 0; c < streams.size(); ++c) figure_frames[c] = uses[c].frame;
    }
    const std::string stem = std::to_string(instant.t_ns);
    if (args.clouds) {
      io::WritePcd(out.path() / kCloudStream / "data" / (stem + ".pcd"),
                   args.voxel_m > 0.0 ? project::VoxelDownsample(cloud, args.voxel_m) : cloud);
      cloud_index->Write(io::ImageRecord{instant.t_ns, stem + ".pcd"});
    }
    if (args.points) {
      WritePointsCsv(out.path() / kPointsStream / "data" / (stem + ".csv"), planar);
      points_index->Write(io::ImageRecord{instant.t_ns, stem + ".csv"});
    }
    progress.Update(i + 1);
  };

  const size_t n_threads = std::max(1u, std::thread::hardware_concurrency());
  if (laser.stream) {
    // ---- a control laser: the robot's pipeline makes the rows (pipeline::ReplayScans) ---------
    const TransformTree tree = log.rig.Tree();
    pipeline::ScanReplayInput in;
    in.T_base_laser = tree.T("base_link", laser.frame);  // MakeDepthCamera checked the chain
    in.scans = &scans;
    for (const CameraStream& s : streams)
      in.cameras.push_back(
          {s.cam.name, s.cam.camera, s.cam.depth_scale, tree.T("base_link", s.cam.name), s.times});
    std::vector<io::PngReader> readers(n_threads);
    in.load = [&](size_t camera, size_t frame, size_t thread, cv::Mat* depth) {
      LoadDepthFrame(log, streams[camera], frame, &readers[thread], depth);
    };
    in.threads = n_threads;
    in.window = kPrefetchFrames;
    pipeline::PipelineOptions pipeline_options = robot_options;
    pipeline_options.keep_band_points = args.clouds || args.points;
    std::vector<CameraUse> uses(streams.size());
    Points3f cloud;
    std::vector<Vec2f> planar;
    pipeline::ReplayScans(pipeline_options, in, [&](size_t i, const pipeline::ScanTick& tick) {
      std::fill(uses.begin(), uses.end(), CameraUse{});
      cloud.clear();
      planar.clear();
      for (const pipeline::ScanFrame& f : tick.frames) {
        const std::vector<TimeNs>& times = streams[f.camera].times;
        uses[f.camera] = {
            static_cast<size_t>(std::lower_bound(times.begin(), times.end(), f.t_ns) - times.begin()),
            f.stats};
        if (args.clouds) cloud.insert(cloud.end(), f.band_laser->begin(), f.band_laser->end());
        if (args.points)
          for (const Vec3f& p : *f.band_laser) planar.emplace_back(p.x(), p.y());
      }
      emit(i, tick.camera_scan, tick.fused_scan, uses, cloud, planar);
    });
  } else {
    // ---- no laser: an instant at every depth frame on the cameras' combined FOV grid, a batch of
    // its own (RobotPipeline has no scan-less clock): each camera's latest frame not newer than the
    // instant and not older than max-age, each projected once on all cores (PNG decoding
    // dominates), in the order the output first needs it.
    const TimeNs max_age_ns = SecondsToNs(max_age_s);
    std::vector<FrameJob> jobs;
    std::vector<std::vector<std::optional<size_t>>> use(instants.size());  // job per camera
    std::vector<size_t> last_use;                                          // instant, per job
    {
      std::vector<std::optional<size_t>> last_job(streams.size());
      for (size_t i = 0; i < instants.size(); ++i) {
        for (size_t c = 0; c < streams.size(); ++c) {
          const std::optional<size_t> frame = LatestNotNewer(streams[c].times, instants[i].t_ns, max_age_ns);
          if (!frame) {
            use[i].push_back(std::nullopt);
            continue;
          }
          const FrameJob job{c, *frame};
          const auto& prev = last_job[c];
          if (!prev || jobs[*prev].frame != job.frame) {
            last_job[c] = jobs.size();
            jobs.push_back(job);
            last_use.push_back(i);
          }
          use[i].push_back(last_job[c]);
          last_use[*last_job[c]] = i;
        }
      }
    }
    std::vector<WorkerScratch> worker_scratch(n_threads);
    project::OrderedPrefetch<ProjectedFrame> frames(
        jobs.size(), kPrefetchFrames, n_threads, [&](size_t j, size_t thread) {
          const FrameJob& job = jobs[j];
          const CameraStream& s = streams[job.camera];
          WorkerScratch& w = worker_scratch[thread];
          LoadDepthFrame(log, s, job.frame, &w.reader, &w.depth);
          DepthImageView view;
          view.data = w.depth.ptr<std::uint16_t>();
          view.width = w.depth.cols;
          view.height = w.depth.rows;
          view.stride = static_cast<int>(w.depth.step1());
          view.depth_scale = s.cam.depth_scale;
          ProjectedFrame out;
          out.acc = project::ScanAccumulator(fov_grid, options.min_support_px);
          project::ProjectionPoints point_out;
          if (args.clouds) point_out.cloud_laser = &out.cloud;
          if (args.points) point_out.planar_laser = &out.planar;
          out.stats =
              project::AccumulateDepthFrame(s.cam.rays, view, options, &out.acc, &w.projection, point_out);
          return out;
        });
    project::ScanAccumulator acc;
    Points3f cloud;
    std::vector<Vec2f> planar;
    std::vector<CameraUse> uses(streams.size());
    io::ScanRecord row;
    for (size_t i = 0; i < instants.size(); ++i) {
      acc.Reset(fov_grid, options.min_support_px);
      cloud.clear();
      planar.clear();
      for (size_t c = 0; c < streams.size(); ++c) {
        uses[c] = CameraUse{};
        const auto& job = use[i][c];
        if (!job) continue;
        const ProjectedFrame& f = frames.Get(*job);
        acc.Merge(f.acc);
        uses[c] = {jobs[*job].frame, f.stats};
        if (args.clouds) cloud.insert(cloud.end(), f.cloud.begin(), f.cloud.end());
        if (args.points) planar.insert(planar.end(), f.planar.begin(), f.planar.end());
      }
      row.t_ns = instants[i].t_ns;
      row.angle_min_rad = fov_grid.angle_min_rad;
      row.angle_increment_rad = fov_grid.angle_increment_rad;
      row.range_min_m = 0.0;
      row.range_max_m = camera_range_max_m;
      acc.Ranges(&row.ranges_m);
      emit(i, row, row, uses, cloud, planar);  // without a laser the fused scan is the camera scan
      for (size_t c = 0; c < streams.size(); ++c)
        if (use[i][c] && last_use[*use[i][c]] == i) frames.Release(*use[i][c]);
    }
  }
  progress.Finish();
  camera_scan_csv.Close();
  fused_scan_csv.Close();
  if (cloud_index) cloud_index->Close();
  if (points_index) points_index->Close();
  // ---- rig.yaml with the two new scan sensors (in the laser frame) ----------------------------
  io::Rig rig = log.rig;
  for (const char* name : {kCameraScan, kFusedScan}) {
    io::SensorSpec spec;
    spec.name = name;
    spec.type = io::StreamType::kScan;
    rig.sensors[name] = spec;
    rig.SetTransform(laser.frame, name, Isometry3::Identity());
  }
  // ---- the figures of one instant (figures.hpp) ----------------------------------------------
  if (figure_instant) {
    const Instant& instant = instants[*figure_instant];
    apps::ScanFigureInput fig;
    fig.t_ns = instant.t_ns;
    fig.t_s = NsToSeconds(instant.t_ns - instants.front().t_ns);
    fig.laser_frame = laser.frame;
    fig.laser_stream = laser.stream;
    fig.grid = figure_grid;
    if (instant.laser)
      for (size_t b = 0; b < instant.laser->ranges_m.size(); ++b)
        fig.laser_m.push_back(instant.laser->IsReturn(b) ? instant.laser->ranges_m[b] : NAN);
    fig.camera_m = figure_camera;
    fig.fused_m = figure_fused;
    fig.options = options;
    const TransformTree tree = log.rig.Tree();
    io::PngReader reader;
    for (size_t c = 0; c < streams.size(); ++c) {
      apps::FigureCamera fc;
      fc.camera = &streams[c].cam;
      fc.T_cam_laser = tree.T(streams[c].cam.name, laser.frame);
      if (figure_frames[c]) {
        LoadDepthFrame(log, streams[c], *figure_frames[c], &reader, &fc.depth);
        fc.frame_t_ns = streams[c].frames[*figure_frames[c]].t_ns;
      }
      fig.cameras.push_back(std::move(fc));
    }
    apps::WriteScanFigures(fig, out.path());
  }

  // --costmap / --tracks: the log replayed through the robot's pipeline.
  apps::WriteCostmapOutput(costmap_args, log, robot_options, out.path(), args.quiet, &rig);
  if (args.costmap.enabled) apps::WriteLayersFigure(out.path() / "costmap" / "final");
  io::WriteRig(out.path() / "rig.yaml", rig);
  out.Commit();

  // A camera that contributed nothing is a mistake of its rig entry or mount, not a result.
  for (size_t c = 0; c < streams.size(); ++c) {
    if (const std::string why =
            SilentCameraProblem(log, streams[c], per_camera[c], used_per_camera[c], options, rig_origin);
        !why.empty())
      std::cerr << kTool << ": warning: " << why << "\n";
  }

  if (!args.quiet) {
    std::cout << kTool << ": " << instants.size() << " scans from " << streams.size() << " camera(s) into "
              << (laser.stream ? "the grid of '" + *laser.stream + "'" : std::string("a 0.25-degree grid"))
              << (laser.lasers > 1
                      ? " (the first of " + std::to_string(laser.lasers) + " lasers; the costmap takes all)"
                      : std::string())
              << "; camera frames used " << frames_used << ", missing or older than --max-age "
              << frames_missing << "; pixels accepted " << total.accepted << " of " << total.valid_depth
              << " valid (flying " << total.rejected_edge << ", outside height band " << total.rejected_height
              << "); wrote " << args.out << "\n";
    for (size_t c = 0; c < streams.size(); ++c) {
      const project::ProjectionStats& st = per_camera[c];
      std::cout << kTool << ":   " << streams[c].cam.name << ": " << used_per_camera[c]
                << " frames used, pixels accepted " << st.accepted << " of " << st.valid_depth << " valid ("
                << Percent(st.accepted, st.valid_depth) << ")\n";
    }
    std::cout << kTool << ": figures "
              << (figure_instant ? "virtual_scan.png, scan_polar.png (.csv)" : "none")
              << (args.costmap.enabled ? ", costmap/final/layers.png" : "") << "\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  CLI::App app{"Projects the depth cameras of a log onto the LiDAR's scan plane: camera_scan (nearest "
               "obstacle per beam within a height band above the floor) and fused_scan (min of laser and "
               "camera), written as a log directory."};
  app.add_option("--log", args.log, "input log directory")->required();
  app.add_option("--out", args.out, "output log directory (written atomically; an existing one is replaced only when it is this tool's earlier output, see --overwrite)")->required();
  app.add_option("--rig", args.rig, "rig.yaml to use instead of LOG/rig.yaml");
  app.add_option(
      "--config", args.config,
      "the robot's options YAML (fusion/pipeline/options_yaml.hpp: projection, pipeline.max_age_s, "
      "costmap, tracking, ...; fusion-sim's planner.yaml is one): the projection, costmap and tracks "
      "as that robot's; the flags given below override its keys");
  app.add_option("--min-height", args.min_height_m, "lowest obstacle point, z above the floor in base_link [m]")
      ->capture_default_str();
  app.add_option("--max-height", args.max_height_m, "highest obstacle point, z in base_link [m]")
      ->capture_default_str();
  app.add_option("--cameras", args.cameras, "depth streams to use, comma separated (default: all)")->delimiter(',');
  app.add_option(
      "--scan", args.scan,
      "laser scan stream the cameras are projected onto (default: the rig's first scan stream; the "
      "costmap takes every laser at its own mount)");
  app.add_option("--max-age", args.max_age_s, "oldest camera frame used for a scan [s]")->capture_default_str();
  app.add_option("--range-min", args.range_min_m, "nearest valid depth [m]")->capture_default_str();
  app.add_option("--range-max", args.range_max_m, "farthest valid depth [m]")->capture_default_str();
  app.add_option("--min-support", args.min_support_px,
                 "speckle filter: pixels a beam needs at or nearer than its range (1 = plain minimum)")
      ->capture_default_str();
  app.add_option("--edge-jump", args.edge_jump_ratio,
                 "flying-pixel filter: relative depth jump to both neighbours that drops a pixel (0 = off)")
      ->capture_default_str();
  app.add_flag("--clouds", args.clouds, "write the 3D points per scan (laser frame) as PCD: OUT/camera_cloud/");
  app.add_flag("--points", args.points, "write the projected 2D points per scan as CSV: OUT/camera_points/");
  app.add_option("--voxel", args.voxel_m, "voxel size for --clouds [m] (0 = no downsampling)")->capture_default_str();
  app.add_flag("--quiet", args.quiet, "no progress and no summary");
  app.add_flag("--overwrite", args.overwrite, "replace --out even when it is not an earlier fusion-project output");
  apps::AddCostmapOptions(app, &args.costmap);  // costmap (issue 6)
  app.footer(
      "Example:\n"
      "  fusion-project --log out/demo/run --out out/run_projected --min-height 0.05 --max-height 1.2 "
      "--clouds "
      "--voxel 0.05\n"
      "(out/demo/run: the log of scripts/demo.sh's closed-loop run.)\n"
      "Each camera_scan row has the timestamp and grid of a laser scan (or, without a scan stream, of each "
      "depth frame on a 0.25-degree grid over the cameras' field of view); each camera contributes its "
      "latest "
      "frame not newer than the scan and not older than --max-age. With a laser the rows are those of the "
      "robot's "
      "pipeline (RobotPipeline::OnScan, what fusion_node publishes); camera_scan's range_max is the farthest "
      "planar "
      "range of the cameras that gave the row a frame (0 when none did: nothing measured).\n"
      "A log without depth streams (a LiDAR-only robot) has nothing to project: with --costmap only costmap/ "
      "(static and LiDAR layers, from every laser) and rig.yaml are written (with --tracks also tracks/), "
      "without "
      "either the tool exits 3. The costmap needs the robot's pose: a pose or odometry stream, or "
      "--stationary.\n"
      "Also written: virtual_scan.png (each camera's depth frame of one scan: the height band's pixels in "
      "colour, "
      "the pixel that sets each camera_scan beam; virtual_scan.json), scan_polar.png / .csv (laser, "
      "camera_scan, "
      "fused_scan of that scan in the laser frame), the scan being the one where the cameras see most that "
      "the "
      "laser misses; with --costmap costmap/final/layers.png (the four layers side by side).\n"
      "The summary has a line per camera; a camera that contributes no point is warned about on stderr with "
      "the reason (e.g. depth_scale 1 for millimetre images).");
  if (const auto code = fusion::apps::ParseArgs(app, argc, argv, kTool)) return *code;
  for (const char* f : {"--min-height", "--max-height", "--range-min", "--range-max", "--min-support",
                        "--edge-jump", "--max-age", "--resolution", "--window"})
    if (app.get_option(f)->count() > 0) args.given.insert(f);
  return io::RunTool(kTool, [&] { return Run(args); });
}
