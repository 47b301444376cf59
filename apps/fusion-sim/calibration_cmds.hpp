#pragma once
// fusion-sim's calibration subcommands: render a calibration set of the paper's rig with its
// ground truth kept beside it, compare a calibration.yaml against that truth, and render a
// camera-to-LiDAR calibration set (board images + scans) with its truth.
#include <CLI/CLI.hpp>

#include <cstdint>
#include <string>

namespace fusion::apps {

struct CalibrationCommands {
  CLI::App* set = nullptr;    ///< `calibration-set`
  CLI::App* error = nullptr;  ///< `calibration-error`
  CLI::App* lidar_set = nullptr;  ///< `lidar-calibration-set`
  std::string out, truth, calibration, json;
  std::string imaging = "ideal", imaging_config;  ///< calibration-set's imaging preset and YAML
  std::uint64_t seed = 7;
  int instants = 24;
  double yaw_deg = 40.0, tilt_deg = 15.0;
  bool quiet = false, overwrite = false;
  int lidar_instants = 15;
  double mounting_error_deg = 2.0, mounting_error_m = 0.02, range_sigma_m = 0.01;
};

/// Registers the subcommands on `app`.
void AddCalibrationCommands(CLI::App& app, CalibrationCommands& c);
/// Runs whichever subcommand was parsed; returns its exit code.
int RunCalibrationSetCommand(const CalibrationCommands& c);
int RunCalibrationErrorCommand(const CalibrationCommands& c);
int RunLidarCalibrationSetCommand(const CalibrationCommands& c);

}  // namespace fusion::apps
