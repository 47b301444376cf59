#include "calibration_cmds.hpp"

#include <cstdio>
#include <iostream>
#include <sstream>

#include "common/parse_args.hpp"
#include "fusion/core/error.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/calibration.hpp"
#include "fusion/sim/markers.hpp"
#include "fusion/sim/markers_lidar.hpp"

namespace fusion::apps {

void AddCalibrationCommands(CLI::App& app, CalibrationCommands& c) {
  c.set = app.add_subcommand("calibration-set",
                             "render a calibration set of the paper's rig (reference camera + two D435i cameras "
                             "yawed outwards and tilted up, one 0.16 m ArUco marker) with ground truth beside it");
  c.set->add_option("--out", c.out, "calibration set (log directory: rig.yaml, target.yaml, camera streams)")->required();
  c.set->add_option("--truth", c.truth, "ground-truth folder (truth.yaml, corners.csv), outside --out")->required();
  c.set->add_option("--seed", c.seed, "seed of poses, blur, noise and lighting")->capture_default_str();
  c.set->add_option("--instants", c.instants, "synchronised instants")->capture_default_str();
  c.set->add_option("--yaw-deg", c.yaw_deg, "cameras' outward yaw, degrees")->capture_default_str();
  c.set->add_option("--tilt-deg", c.tilt_deg, "cameras' upward tilt, degrees")->capture_default_str();
  c.set
      ->add_option(
          "--imaging", c.imaging,
          "what the cameras add to the ideal renders: ideal (per-image Gaussian blur, gain, light gradient, "
          "read noise) or realistic (also defocus, motion blur, shot noise at analog gain, vignetting, JPEG, "
          "lens terms the model lacks, 3 unsynchronised instants: sim::ImagingOptions::Realistic)")
      ->capture_default_str();
  c.set
      ->add_option("--imaging-config", c.imaging_config,
                   "YAML of imaging keys applied on top of --imaging (the truth's imaging.yaml has them all)")
      ->check(fusion::apps::ExistingFile());
  c.set->add_flag("--quiet", c.quiet, "no summary line");
  c.set->add_flag("--overwrite", c.overwrite, "replace --out / --truth even when they are not earlier fusion-sim outputs");
  c.set->footer(
      "Example:\n  fusion-sim calibration-set --out /tmp/set --truth /tmp/truth --seed 1\n"
      "  fusion-calibrate --log /tmp/set --reference ref --cameras cam_left,cam_right --out /tmp/calib");

  c.error = app.add_subcommand("calibration-error", "compare a calibration.yaml with a rendered set's truth.yaml");
  c.error->add_option("--calibration", c.calibration, "calibration.yaml written by fusion-calibrate")
      ->required()->check(fusion::apps::ExistingFile());
  c.error->add_option("--truth", c.truth, "ground-truth folder or its truth.yaml")->required()->check(CLI::ExistingPath);
  c.error->add_option("--json", c.json, "also write the errors as JSON to this file");
  c.error->footer("Example:\n  fusion-sim calibration-error --calibration /tmp/calib/calibration.yaml --truth /tmp/truth");

  c.lidar_set = app.add_subcommand(
      "lidar-calibration-set",
      "render a camera-to-LiDAR calibration set: a ChArUco board at tilted poses seen by the paper robot's left "
      "camera and cut by the Hokuyo's scan plane (images + scans), with ground truth beside it");
  c.lidar_set->add_option("--out", c.out, "log directory (rig.yaml with the nominal mounting, target.yaml, cam_left/, laser/)")
      ->required();
  c.lidar_set->add_option("--truth", c.truth, "ground-truth folder (truth.yaml), outside --out")->required();
  c.lidar_set->add_option("--seed", c.seed, "seed of mounting error, poses, blur, image and range noise")->capture_default_str();
  c.lidar_set->add_option("--instants", c.lidar_instants, "board poses (>= 3)")->capture_default_str();
  c.lidar_set->add_option("--mounting-error-deg", c.mounting_error_deg, "true camera mounting vs rig.yaml: rotation, degrees")
      ->capture_default_str();
  c.lidar_set->add_option("--mounting-error-m", c.mounting_error_m, "... and translation, metres")->capture_default_str();
  c.lidar_set->add_option("--range-sigma", c.range_sigma_m, "1-sigma range noise of the scan, metres")->capture_default_str();
  c.lidar_set->add_flag("--quiet", c.quiet, "no summary line");
  c.lidar_set->add_flag("--overwrite", c.overwrite, "replace --out / --truth even when they are not earlier fusion-sim outputs");
  c.lidar_set->footer(
      "Example:\n  fusion-sim lidar-calibration-set --out /tmp/lset --truth /tmp/ltruth --seed 1\n"
      "  fusion-calibrate lidar --log /tmp/lset --camera cam_left --laser laser --board-border 0.14 --out /tmp/lcal");
}

int RunLidarCalibrationSetCommand(const CalibrationCommands& c) {
  sim::LidarCalibrationSetOptions options;
  options.instants = c.lidar_instants;
  options.seed = c.seed;
  options.mounting_error_deg = c.mounting_error_deg;
  options.mounting_error_m = c.mounting_error_m;
  options.scan.range_sigma_m = c.range_sigma_m;
  options.output = {"fusion-sim", "--out", {}, {}, c.overwrite};
  options.truth_output = {"fusion-sim", "--truth", {}, {}, c.overwrite};
  const auto truth = sim::WriteLidarCalibrationSet(c.out, c.truth, options);
  if (!c.quiet) {
    int returns = 0;
    for (int n : truth.board_returns) returns += n;
    std::cerr << "fusion-sim: camera-LiDAR set of " << truth.t_ns.size() << " board poses (" << returns
              << " scan returns on the board, board border " << truth.board_border_m << " m) -> " << c.out
              << " (truth: " << c.truth << ")\n";
  }
  return 0;
}

int RunCalibrationSetCommand(const CalibrationCommands& c) {
  sim::CalibrationSetOptions options;
  options.cameras = sim::PaperCalibrationRig(c.yaw_deg, c.tilt_deg);
  options.instants = c.instants;
  options.seed = c.seed;
  options.imaging = sim::ImagingPreset(c.imaging, "--imaging");
  if (!c.imaging_config.empty()) options.imaging = sim::ReadImagingOptions(c.imaging_config, options.imaging);
  if (options.imaging.unsync_instants > c.instants)
    throw InputError((c.imaging_config.empty() ? "--imaging " + c.imaging : c.imaging_config) +
                     ": unsync_instants " + std::to_string(options.imaging.unsync_instants) +
                     " exceeds --instants " + std::to_string(c.instants));
  options.output = {"fusion-sim", "--out", {}, {}, c.overwrite};
  options.truth_output = {"fusion-sim", "--truth", {}, {}, c.overwrite};
  options.Validate();
  const auto truth = sim::WriteCalibrationSet(c.out, c.truth, options);
  if (!c.quiet)
    std::cerr << "fusion-sim: calibration set of " << truth.cameras.size() << " cameras x " << truth.t_ns.size()
              << " instants -> " << c.out << " (truth: " << c.truth << ")\n";
  return 0;
}

namespace {
struct PoseError {
  double rotation_deg = 0.0, translation_mm = 0.0;
};
PoseError Compare(const Isometry3& estimate, const Isometry3& truth) {
  const Isometry3 d = truth.inverse() * estimate;
  return {RadToDeg(RotationAngle(d.linear())), 1000.0 * d.translation().norm()};
}
}  // namespace

int RunCalibrationErrorCommand(const CalibrationCommands& c) {
  std::filesystem::path truth_path = c.truth;
  if (std::filesystem::is_directory(truth_path)) truth_path /= "truth.yaml";
  const io::CalibrationFile est = io::ReadCalibrationFile(c.calibration);
  const io::CalibrationFile truth = io::ReadCalibrationFile(truth_path);
  if (est.reference != truth.reference)
    throw InputError(c.calibration + ": reference '" + est.reference + "' differs from the truth's '" +
                     truth.reference + "'");
  std::ostringstream json, table;
  json << "{\n  \"cameras\": {";
  table << "error against ground truth (" << truth_path.string() << ")\n";
  char line[256];
  bool first = true;
  for (const auto& [name, T_true] : truth.T_ref_cam) {
    auto it = est.T_ref_cam.find(name);
    if (it == est.T_ref_cam.end() || name == truth.reference) continue;
    const PoseError e = Compare(it->second, T_true);
    std::snprintf(line, sizeof line, "  T_%s_%s   %8.4f deg  %7.2f mm\n", truth.reference.c_str(), name.c_str(),
                  e.rotation_deg, e.translation_mm);
    table << line;
    json << (first ? "" : ",") << "\n    \"" << name << "\": {\"rotation_deg\": " << e.rotation_deg
         << ", \"translation_mm\": " << e.translation_mm << "}";
    first = false;
  }
  json << "\n  },\n  \"pairs\": [";
  first = true;
  for (const auto& tp : truth.pairs)
    for (const auto& ep : est.pairs)
      if (ep.from == tp.from && ep.to == tp.to) {
        const PoseError e = Compare(ep.T_to_from, tp.T_to_from);
        std::snprintf(line, sizeof line, "  T_%s_%s   %8.4f deg  %7.2f mm\n", tp.to.c_str(), tp.from.c_str(),
                      e.rotation_deg, e.translation_mm);
        table << line;
        json << (first ? "" : ",") << "\n    {\"from\": \"" << tp.from << "\", \"to\": \"" << tp.to
             << "\", \"rotation_deg\": " << e.rotation_deg << ", \"translation_mm\": " << e.translation_mm << "}";
        first = false;
      }
  json << "\n  ]\n}\n";
  std::cout << table.str();
  if (!c.json.empty()) io::WriteTextFile(c.json, json.str());
  return 0;
}

}  // namespace fusion::apps
