#pragma once
// Simulated log directories: a world (static, or with walking people) rendered along a given
// trajectory of the robot into a log directory of the contract (../shared/contracts/log-format.md)
// that every tool reads unchanged.
#include <cstdint>
#include <filesystem>
#include <vector>

#include "fusion/io/atomic.hpp"
#include "fusion/io/streams.hpp"
#include "fusion/sim/sensors.hpp"
#include "fusion/sim/world.hpp"

namespace fusion::sim {

struct SimLogOptions {
  double depth_rate_hz = 30.0;      ///< depth frames per second (all depth sensors at the same instants)
  double scan_rate_hz = 10.0;       ///< scans per second
  double odometry_rate_hz = 50.0;   ///< odometry records per second
  double pose_rate_hz = 10.0;       ///< map pose records per second
  DepthNoiseOptions depth;          ///< depth model of every depth sensor
  ScanOptions scan;                 ///< model of every scan sensor
  OdometryNoiseOptions odometry;
  PoseNoiseOptions pose;
  std::uint64_t seed = 1;           ///< seeds every random draw of the log
  bool write_map = true;            ///< write map/map.yaml + map.pgm rasterised from the world (static obstacles)
  /// zlib level of the depth PNGs (io::PngWriteOptions). Default 0: stored and unfiltered, as
  /// large as the raw frames (what a rosbag of the D435 holds), and read at memory speed:
  /// fusion-project replays such a log 2.5x faster than one at -1 (OpenCV's level 1, ~1.8x
  /// smaller, decode-bound: inflating a noisy 848x480 frame costs ~1.8 ms).
  int png_compression_level = 0;
  RasterizeOptions map;             ///< how the map is rasterised
  /// When not empty: a folder (not inside the log) receiving the ground truth: `truth/data.csv`
  /// (pose stream of the true base_link pose at every sensor instant) and `world_rig.yaml`.
  std::filesystem::path truth_dir;
  /// What log_dir and truth_dir may replace (io::OutputDir): the tool's name, --overwrite.
  io::OutputOptions output;
  io::OutputOptions truth_output{"fusion", "--truth", {}, {}, false};
  void Validate() const;            ///< Error (kInvalidInput) naming the broken rule
};

struct SimLogSummary {
  size_t depth_frames = 0;    ///< per depth sensor
  size_t scans = 0;           ///< per scan sensor
  size_t poses = 0;
  size_t odometry = 0;
  std::vector<std::string> streams;  ///< stream folders written, sorted
};

/// Renders `world` along `trajectory` (true base_link poses in the world frame, strictly
/// increasing times, >= 1 record; poses between records are interpolated) and writes the log
/// directory `log_dir` atomically (io::OutputDir): rig.yaml (= world.rig), one stream per
/// sensor of the rig of type depth, scan, pose or odometry (camera and cmd_vel sensors are not
/// rendered here), and map/ when options.write_map. Sensor instants start at the trajectory's
/// first time and step by 1 / rate up to its last time. Deterministic for options.seed.
/// Errors: InputError when the rig lacks base_link transforms of its sensors or options are invalid.
SimLogSummary WriteSimulatedLog(const std::filesystem::path& log_dir, const World& world,
                                const std::vector<io::PoseRecord>& trajectory, const SimLogOptions& options);

}  // namespace fusion::sim
