#pragma once
// fusion-sim's calibration subcommands: render a calibration set of the paper's rig with its
// ground truth kept beside it, and compare a calibration.yaml against that truth.
#include <CLI/CLI.hpp>

#include <cstdint>
#include <string>

namespace fusion::apps {

struct CalibrationCommands {
  CLI::App* set = nullptr;    ///< `calibration-set`
  CLI::App* error = nullptr;  ///< `calibration-error`
  std::string out, truth, calibration, json;
  std::uint64_t seed = 7;
  int instants = 24;
  double yaw_deg = 40.0, tilt_deg = 15.0;
  bool quiet = false;
};

/// Registers the two subcommands on `app`.
void AddCalibrationCommands(CLI::App& app, CalibrationCommands& c);
/// Runs whichever subcommand was parsed; returns its exit code.
int RunCalibrationSetCommand(const CalibrationCommands& c);
int RunCalibrationErrorCommand(const CalibrationCommands& c);

}  // namespace fusion::apps
