// fusion-calibrate: camera-to-camera extrinsics through a reference camera (PnP, camera graph,
// Ceres bundle adjustment) and, with the `lidar` subcommand, camera-to-LiDAR extrinsics.
#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "common/parse_args.hpp"
#include "fusion/calib/calibrate.hpp"
#include "fusion/calib/export.hpp"
#include "fusion/calib/lidar.hpp"
#include "fusion/core/error.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/cli.hpp"
#include "fusion/io/log.hpp"
#include "fusion/io/rig.hpp"
#include "fusion/io/target.hpp"

namespace {

using namespace fusion;

constexpr int kMaxFigureViews = 100;  // --figure-views: images drawn per camera

std::vector<std::string> SplitList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

CameraModel ModelOf(const io::Rig& rig, const std::map<std::string, CameraModel>& overrides,
                    const std::string& name, const std::string& rig_origin) {
  if (const auto it = overrides.find(name); it != overrides.end()) return it->second;
  const io::SensorSpec& s = rig.Sensor(name);
  if (!s.camera) throw InputError(rig_origin + ": sensors." + name + ": no intrinsics (give them or use --intrinsics)");
  return *s.camera;
}

// Images without the target are normal in a calibration set: counted in one line per camera
// (each is in report.json). Broken images (missing, not decoding, black, no scan) are named
// one by one, --quiet or not, and then the camera's line too.
void PrintDetections(const calib::CameraDetectionSummary& c, const std::vector<calib::InputWarning>& warnings,
                     bool quiet) {
  bool unusual = false;
  for (const auto& w : warnings)
    if (w.camera == c.camera && w.what != "no target detected") {
      std::cerr << "fusion-calibrate: warning: " << w.path << ": " << w.what << ", skipped\n";
      unusual = true;
    }
  // With --quiet only when images were skipped, as a warning: stderr's lines other than the
  // warnings are the one error line.
  if (!quiet) std::cerr << "fusion-calibrate: " << c.OneLine() << "\n";
  else if (unusual) std::cerr << "fusion-calibrate: warning: " << c.OneLine() << "\n";
}

std::string Pose(const Isometry3& T) {
  const Vec3 t = T.translation(), r = RpyFromRotation(T.linear());
  char text[160];
  std::snprintf(text, sizeof(text), "xyz [%.4f, %.4f, %.4f] m, rpy [%.3f, %.3f, %.3f] deg", t.x(), t.y(), t.z(),
                RadToDeg(r.x()), RadToDeg(r.y()), RadToDeg(r.z()));
  return text;
}

std::string Fixed(double v, int decimals) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.*f", decimals, v);
  return text;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Calibrates camera extrinsics against a reference camera from a log of synchronised images of "
               "markers or a board (PnP, camera graph, Ceres bundle adjustment), or camera-to-LiDAR extrinsics "
               "(subcommand lidar)."};
  app.footer(
      "Example:\n"
      "  fusion-calibrate --log out/demo/calib_set --reference ref --cameras cam_left,cam_right --out out/calib\n"
      "  fusion-calibrate lidar --log out/demo/lidar_set --camera cam_left --laser laser --board-border 0.14 --out out/lidar_calib\n"
      "(out/demo/: the outputs of scripts/demo.sh; docs/your-robot.md records a set of your own.)\n"
      "Writes OUT/calibration.yaml (log-format contract), report.json, camchain.yaml (Kalibr), rig.yaml,\n"
      "urdf_joints.xml and figures/. Exit codes: 0 done, 1 internal, 2 bad input, 3 unsolvable.");
  std::string log_path, reference, cameras_csv, out_path, rig_path, target_path, pnp = "ippe", loss = "huber";
  std::vector<std::string> intrinsics_files;
  bool estimate_intrinsics = false, quiet = false, no_reject = false, overwrite = false;
  double sync_ms = 5.0;
  int figure_views = 3;
  app.add_option("--log", log_path, "calibration set: a log directory of camera streams")->check(fusion::apps::ExistingDirectory());
  app.add_option("--reference", reference, "the reference camera (its frame is `ref` of T_ref_cam)");
  app.add_option("--cameras", cameras_csv, "cameras to calibrate, comma separated (pairs: consecutive ones)");
  app.add_option("--out", out_path, "output directory (written atomically; an existing one is replaced only when it is this tool's earlier output, see --overwrite)");
  app.add_option("--rig", rig_path, "rig.yaml (default: LOG/rig.yaml)")->check(fusion::apps::ExistingFile());
  app.add_option("--target", target_path, "target.yaml (default: LOG/target.yaml)")->check(fusion::apps::ExistingFile());
  app.add_option("--intrinsics", intrinsics_files, "Kalibr camchain.yaml or ROS camera_info YAML (repeatable)")
      ->check(fusion::apps::ExistingFile());
  app.add_option("--pnp", pnp, "initial poses: ippe (IPPE/IPPE_SQUARE + LM), sqpnp, epnp")->capture_default_str();
  app.add_option("--loss", loss, "robust loss: huber, cauchy, none")->capture_default_str();
  app.add_flag("--estimate-intrinsics", estimate_intrinsics, "also adjust intrinsics and distortion");
  app.add_flag("--no-reject", no_reject, "keep every view (no outlier rejection)");
  app.add_option("--sync-tolerance-ms", sync_ms, "frames this close in time are one instant (ms, in [0, 1000])")->capture_default_str();
  app.add_option("--figure-views", figure_views, "images per camera drawn under figures/, in [0, 100]")
      ->capture_default_str();
  app.add_flag("--quiet", quiet, "no progress or summary");
  app.add_flag("--overwrite", overwrite, "replace --out even when it is not an earlier fusion-calibrate output");

  CLI::App* lidar = app.add_subcommand("lidar", "camera-to-LiDAR extrinsics from a board crossed by the scan line");
  std::string l_log, l_camera, l_laser, l_out, l_rig, l_target;
  double l_border = 0.0, l_sigma = 0.01, l_gate = 0.10;
  bool l_quiet = false, l_overwrite = false;
  lidar->add_option("--log", l_log, "log directory with the camera and scan streams")->required()->check(fusion::apps::ExistingDirectory());
  lidar->add_option("--camera", l_camera, "camera that sees the board")->required();
  lidar->add_option("--laser", l_laser, "scan stream (2D LiDAR)")->required();
  lidar->add_option("--out", l_out, "output directory")->required();
  lidar->add_option("--rig", l_rig, "rig.yaml (default: LOG/rig.yaml); its laser-camera transform seeds the solve")
      ->check(fusion::apps::ExistingFile());
  lidar->add_option("--target", l_target, "target.yaml (default: LOG/target.yaml)")->check(fusion::apps::ExistingFile());
  lidar->add_option("--board-border", l_border, "board material beyond the outermost target points (m)")->capture_default_str();
  lidar->add_option("--range-sigma", l_sigma, "1-sigma LiDAR range noise (m)")->capture_default_str();
  lidar->add_option("--initial-gate", l_gate, "first assignment gate to the board plane (m)")->capture_default_str();
  lidar->add_flag("--quiet", l_quiet, "no summary");
  lidar->add_flag("--overwrite", l_overwrite, "replace --out even when it is not an earlier fusion-calibrate output");
  lidar->footer(
      "Example:\n"
      "  fusion-calibrate lidar --log out/demo/lidar_set --camera cam_left --laser laser --board-border 0.14 --out out/lidar_calib\n"
      "Writes OUT/lidar_calibration.yaml, OUT/rig.yaml and OUT/figures/lidar_residuals.png.");

  if (const auto code = fusion::apps::ParseArgs(app, argc, argv, "fusion-calibrate")) return *code;

  return io::RunTool("fusion-calibrate", [&]() -> int {
    if (lidar->parsed()) {
      if (!(l_sigma > 0.0)) throw InputError("--range-sigma must be > 0 (metres)");
      if (!(l_gate > 0.0)) throw InputError("--initial-gate must be > 0 (metres)");
      if (!(l_border >= 0.0)) throw InputError("--board-border must be >= 0 (metres)");
      io::OutputOptions out_options;
      out_options.tool = "fusion-calibrate";
      out_options.inputs = {{"--log", l_log}, {"--rig", l_rig}, {"--target", l_target}};
      out_options.overwrite = l_overwrite;
      io::CheckOutputPath(l_out, out_options);  // before the work: nothing is lost, no time is wasted
      const io::LogDir log = io::LogDir::Open(l_log, l_rig.empty() ? std::nullopt : std::optional<std::filesystem::path>(l_rig));
      const io::TargetSpec target = io::ReadTarget(l_target.empty() ? log.root / "target.yaml" : std::filesystem::path(l_target));
      const CameraModel model = ModelOf(log.rig, {}, l_camera, "rig.yaml");
      log.rig.Sensor(l_laser);
      const auto seed = log.rig.Tree().Find(l_laser, l_camera);
      if (!seed)
        throw InputError("rig.yaml: transforms: no chain between " + l_laser + " and " + l_camera +
                         " to seed from (give the mechanical mounting)");
      calib::BoardScanSetOptions set_options;
      set_options.board_border_m = l_border;
      set_options.detect.show_progress = !l_quiet;
      const calib::BoardScanSet set = calib::CollectBoardScans(log, l_camera, l_laser, target, model, set_options);
      PrintDetections(set.detection, set.warnings, l_quiet);
      if (set.detection.with_target == 0) throw UnsolvableError(set.detection.WhyNoTarget(target) + ": no extrinsics");
      calib::LidarCalibOptions options;
      options.point_sigma_m = l_sigma;
      options.initial_gate_m = l_gate;
      const calib::LidarCalibResult result = calib::CalibrateCameraLidar(set.boards, *seed, options);
      io::OutputDir out(l_out, out_options);
      io::WriteTextFile(out.path() / "lidar_calibration.yaml", calib::LidarCalibrationYaml(result, l_camera, l_laser));
      std::filesystem::create_directories(out.path() / "figures");
      io::WritePng(out.path() / "figures" / "lidar_residuals.png",
                   calib::LidarResultPlot(set.boards, result, l_camera, l_laser));
      // The laser keeps its mounting; the camera is placed relative to it.
      io::WriteRig(out.path() / "rig.yaml",
                   calib::RigWithRelativeTransform(log.rig, l_laser, l_camera, result.T_laser_cam));
      out.Commit();
      if (!l_quiet) {
        std::cout << "T_" << l_laser << "_" << l_camera << ": " << Pose(result.T_laser_cam) << "\n  rms "
                  << Fixed(result.rms_m * 1e3, 2) << " mm over " << result.points_used << " points on "
                  << result.boards_used << " boards; sigma rot " << Fixed(result.sigma_rotation_deg.norm(), 3)
                  << " deg, trans " << Fixed(result.sigma_translation_mm.norm(), 2) << " mm\n"
                  << "outputs: " << l_out << "/lidar_calibration.yaml, rig.yaml; figure: " << l_out
                  << "/figures/lidar_residuals.png\n";
      }
      return 0;
    }
    if (log_path.empty() || reference.empty() || cameras_csv.empty() || out_path.empty())
      throw InputError("--log, --reference, --cameras and --out are required (see --help)");
    if (figure_views < 0 || figure_views > kMaxFigureViews)
      throw InputError("--figure-views must be in [0, " + std::to_string(kMaxFigureViews) + "]");
    io::OutputOptions out_options;
    out_options.tool = "fusion-calibrate";
    out_options.inputs = {{"--log", log_path}, {"--rig", rig_path}, {"--target", target_path}};
    for (const auto& f : intrinsics_files) out_options.inputs.emplace_back("--intrinsics", f);
    out_options.overwrite = overwrite;
    io::CheckOutputPath(out_path, out_options);
    const io::LogDir log = io::LogDir::Open(log_path, rig_path.empty() ? std::nullopt : std::optional<std::filesystem::path>(rig_path));
    const std::filesystem::path target_file = target_path.empty() ? log.root / "target.yaml" : std::filesystem::path(target_path);
    const io::TargetSpec target = io::ReadTarget(target_file);
    std::vector<std::string> listed = SplitList(cameras_csv);
    if (listed.empty()) throw InputError("--cameras: no camera given");
    std::vector<std::string> all = {reference};
    for (const auto& c : listed)
      if (std::find(all.begin(), all.end(), c) == all.end()) all.push_back(c);
      else if (c != reference) throw InputError("--cameras: '" + c + "' is listed twice");
    listed.erase(std::remove(listed.begin(), listed.end(), reference), listed.end());
    if (listed.empty()) throw InputError("--cameras: only the reference was given");
    std::map<std::string, CameraModel> overrides;
    for (const auto& f : intrinsics_files)
      for (auto& [name, m] : calib::ReadIntrinsicsFile(f, all)) overrides[name] = m;
    std::vector<CameraModel> models;
    for (const auto& c : all) models.push_back(ModelOf(log.rig, overrides, c, (log.root / "rig.yaml").string()));

    calib::CalibrateOptions options;
    options.pnp.method = calib::ParsePnpMethod(pnp);
    options.bundle.loss = calib::ParseRobustLoss(loss);
    options.bundle.estimate_intrinsics = estimate_intrinsics;
    options.bundle.reject_outliers = !no_reject;
    // inf passed ">= 0" and overflowed the nanoseconds (named then as CalibrateOptions' field).
    if (!(sync_ms >= 0 && sync_ms <= 1000)) throw InputError("--sync-tolerance-ms must be in [0, 1000] ms");
    options.sync_tolerance_ns = static_cast<TimeNs>(sync_ms * 1e6);
    calib::DetectSetOptions detect_options;
    detect_options.show_progress = !quiet;

    const calib::DetectedSet set = calib::DetectCalibrationSet(log, all, target, detect_options);
    for (const auto& c : set.cameras) PrintDetections(c, set.warnings, quiet);
    calib::RequireTargetSeen(set, target);
    calib::CalibrationResult result = calib::CalibrateRig(all, models, set.observations, options);
    result.warnings = set.warnings;
    for (const auto& w : result.model_warnings) std::cerr << "fusion-calibrate: warning: camera " << w.camera << ": " << w.what << "\n";

    std::ostringstream summary;
    summary << "pnp=" << pnp << " loss=" << loss << " estimate_intrinsics=" << (estimate_intrinsics ? 1 : 0)
            << " reject_outliers=" << (no_reject ? 0 : 1) << " sync_tolerance_ms=" << sync_ms
            << " target=" << io::ToString(target.type);
    io::OutputDir out(out_path, out_options);
    calib::WriteCalibrationOutputs(out.path(), result, listed, &log.rig, summary.str(), figure_views);
    out.Commit();
    if (!quiet) {
      const io::Rig calibrated = calib::RigWithCalibration(log.rig, result, listed);
      const TransformTree tree = calibrated.Tree();
      for (const auto& c : result.bundle.cameras) {
        std::cout << c.name << ": rms " << Fixed(c.rms_px, 3) << " px, " << c.views << " views (" << c.rejected_views
                  << " rejected), sigma rot " << Fixed(c.sigma_rotation_norm_deg(), 3) << " deg, trans "
                  << Fixed(c.sigma_translation_norm_mm(), 2) << " mm\n";
        if (c.name == reference) continue;
        std::cout << "  T_" << reference << "_" << c.name << ": " << Pose(c.T_ref_cam) << "\n";
        if (const auto T = tree.Find(io::kBaseFrame, c.name); T && log.rig.Tree().HasFrame(io::kBaseFrame))
          std::cout << "  T_" << io::kBaseFrame << "_" << c.name << ": " << Pose(*T) << "\n";
      }
      for (size_t i = 0; i + 1 < listed.size(); ++i) {
        const Isometry3 T = result.T_cam_cam(listed[i + 1], listed[i]);
        std::cout << "T_" << listed[i + 1] << "_" << listed[i] << ": rotation " << Fixed(RadToDeg(RotationAngle(T.linear())), 3)
                  << " deg, baseline " << Fixed(T.translation().norm() * 1e3, 1) << " mm";
        Vec3 sr, st;
        if (result.bundle.PairSigmas(result.CameraIndex(listed[i + 1]), result.CameraIndex(listed[i]), &sr, &st))
          std::cout << ", sigma rot " << Fixed(sr.norm(), 3) << " deg, trans " << Fixed(st.norm(), 2) << " mm";
        std::cout << "\n  " << Pose(T) << "\n";
      }
      std::cout << "outputs: " << out_path << "/{calibration.yaml, report.json, camchain.yaml, rig.yaml, urdf_joints.xml}\n"
                << "figures: " << out_path << "/figures/{residuals.png, rig_top.png, rig_side.png} and views drawn per camera\n";
    }
    return 0;
  });
}
