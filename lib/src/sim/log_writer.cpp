#include "fusion/sim/log_writer.hpp"

#include <opencv2/core/mat.hpp>

#include <algorithm>
#include <random>

#include "fusion/core/error.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/map.hpp"
#include "fusion/io/rig.hpp"

namespace fusion::sim {
namespace {

namespace fs = std::filesystem;

// Instants t0, t0 + 1/rate, ... up to t1 (inclusive), exact in nanoseconds.
std::vector<TimeNs> Instants(TimeNs t0, TimeNs t1, double rate_hz) {
  std::vector<TimeNs> out;
  for (long k = 0;; ++k) {
    const TimeNs t = t0 + SecondsToNs(static_cast<double>(k) / rate_hz);
    if (t > t1) break;
    if (!out.empty() && t <= out.back()) continue;
    out.push_back(t);
  }
  return out;
}

// One generator per stream, from the log seed and the stream's rank: streams stay independent
// and a stream's data do not change when another sensor is added after it.
std::mt19937_64 StreamRng(std::uint64_t seed, const std::string& stream) {
  std::uint64_t h = 1469598103934665603ULL;  // FNV-1a of the name: stable across platforms
  for (unsigned char ch : stream) h = (h ^ ch) * 1099511628211ULL;
  std::seed_seq seq{static_cast<std::uint32_t>(seed), static_cast<std::uint32_t>(seed >> 32),
                    static_cast<std::uint32_t>(h), static_cast<std::uint32_t>(h >> 32)};
  return std::mt19937_64(seq);
}

Isometry3 SensorInBase(const TransformTree& tree, const std::string& sensor) {
  const auto T = tree.Find("base_link", sensor);
  if (!T) throw InputError("rig: sensor '" + sensor + "' is not connected to base_link by the transforms");
  return *T;
}

}  // namespace

void SimLogOptions::Validate() const {
  for (const double r : {depth_rate_hz, scan_rate_hz, odometry_rate_hz, pose_rate_hz})
    if (!(r > 0.0) || !std::isfinite(r)) throw InputError("sim log: every rate must be positive and finite");
  depth.Validate();
  scan.Validate();
  odometry.Validate();
  pose.Validate();
  map.Validate();
  if (png_compression_level < -1 || png_compression_level > 9)
    throw InputError("sim log: png_compression_level must lie in -1..9 (is " + std::to_string(png_compression_level) + ")");
}

SimLogSummary WriteSimulatedLog(const fs::path& log_dir, const World& world,
                                const std::vector<io::PoseRecord>& trajectory, const SimLogOptions& options) {
  options.Validate();
  ValidateWorld(world);
  if (trajectory.empty()) throw InputError("sim log: the trajectory is empty");
  for (size_t i = 1; i < trajectory.size(); ++i)
    if (trajectory[i].t_ns <= trajectory[i - 1].t_ns)
      throw InputError("sim log: trajectory times must increase strictly (record " + std::to_string(i) + ")");
  const TimeNs t0 = trajectory.front().t_ns, t1 = trajectory.back().t_ns;
  const io::Rig& rig = world.rig;
  const TransformTree tree = rig.Tree();
  SimLogSummary summary;

  io::OutputOptions log_output = options.output;
  if (!options.truth_dir.empty()) log_output.siblings.emplace_back(options.truth_output.flag, options.truth_dir);
  io::OutputDir out(log_dir, log_output);
  io::WriteRig(out.path() / "rig.yaml", rig);

  const std::vector<TimeNs> depth_times = Instants(t0, t1, options.depth_rate_hz);
  for (const std::string& name : rig.SensorsOfType(io::StreamType::kDepth)) {
    const io::SensorSpec& spec = rig.Sensor(name);
    if (!spec.camera) throw InputError("rig: depth sensor '" + name + "' has no intrinsics");
    const Isometry3 T_base_cam = SensorInBase(tree, name);
    const CameraRays rays(*spec.camera);
    std::mt19937_64 rng = StreamRng(options.seed, name);
    const fs::path dir = out.path() / name;
    fs::create_directories(dir / "data");
    std::vector<io::ImageRecord> records;
    for (const TimeNs t : depth_times) {
      const Isometry3 T_world_cam = InterpolatePose(trajectory, t).to3d() * T_base_cam;
      DepthImage image = RenderDepth(world, t, rays, T_world_cam, spec.depth_scale, options.depth, rng);
      const cv::Mat mat(image.height, image.width, CV_16UC1, image.data.data());
      io::ImageRecord r{t, std::to_string(t) + ".png"};
      io::PngWriteOptions png;
      png.compression_level = options.png_compression_level;
      io::WritePng(dir / "data" / r.filename, mat, png);
      records.push_back(r);
    }
    io::WriteImageStream(dir, records);
    summary.depth_frames = records.size();
    summary.streams.push_back(name);
  }

  const std::vector<TimeNs> scan_times = Instants(t0, t1, options.scan_rate_hz);
  for (const std::string& name : rig.SensorsOfType(io::StreamType::kScan)) {
    const Isometry3 T_base_laser = SensorInBase(tree, name);
    std::mt19937_64 rng = StreamRng(options.seed, name);
    std::vector<io::ScanRecord> records;
    for (const TimeNs t : scan_times)
      records.push_back(RenderScan(world, t, InterpolatePose(trajectory, t).to3d() * T_base_laser, options.scan, rng));
    io::WriteScanStream(out.path() / name, records);
    summary.scans = records.size();
    summary.streams.push_back(name);
  }

  const std::vector<TimeNs> pose_times = Instants(t0, t1, options.pose_rate_hz);
  for (const std::string& name : rig.SensorsOfType(io::StreamType::kPose)) {
    std::mt19937_64 rng = StreamRng(options.seed, name);
    std::vector<io::PoseRecord> records;
    for (const TimeNs t : pose_times) records.push_back(NoisyPose(t, InterpolatePose(trajectory, t), options.pose, rng));
    io::WritePoseStream(out.path() / name, records);
    summary.poses = records.size();
    summary.streams.push_back(name);
  }

  const std::vector<TimeNs> odom_times = Instants(t0, t1, options.odometry_rate_hz);
  for (const std::string& name : rig.SensorsOfType(io::StreamType::kOdometry)) {
    std::mt19937_64 rng = StreamRng(options.seed, name);
    OdometrySimulator odom(options.odometry);
    std::vector<io::OdometryRecord> records;
    for (const TimeNs t : odom_times) records.push_back(odom.Step(t, InterpolatePose(trajectory, t), rng));
    io::WriteOdometryStream(out.path() / name, records);
    summary.odometry = records.size();
    summary.streams.push_back(name);
  }

  if (options.write_map) {
    fs::create_directories(out.path() / "map");
    io::WriteMap(out.path() / "map" / "map.yaml", RasterizeWorld(world, t0, options.map));
  }

  if (!options.truth_dir.empty()) {
    // Every instant any sensor was rendered at, with the exact pose used.
    std::vector<TimeNs> all;
    for (const auto* v : {&depth_times, &scan_times, &pose_times, &odom_times}) all.insert(all.end(), v->begin(), v->end());
    std::sort(all.begin(), all.end());
    all.erase(std::unique(all.begin(), all.end()), all.end());
    std::vector<io::PoseRecord> truth;
    for (const TimeNs t : all) truth.push_back({t, InterpolatePose(trajectory, t)});
    io::OutputOptions truth_output = options.truth_output;
    truth_output.siblings.emplace_back(log_output.flag, log_dir);
    io::OutputDir truth_out(options.truth_dir, truth_output);
    io::WritePoseStream(truth_out.path() / "truth", truth);
    io::WriteRig(truth_out.path() / "world_rig.yaml", rig);
    truth_out.Commit();
  }

  std::sort(summary.streams.begin(), summary.streams.end());
  out.Commit();
  return summary;
}

}  // namespace fusion::sim
