// fusion-rig: checks a rig.yaml (prints the transform tree, warns about the usual mistakes, draws
// a top and a side view) and prints the rpy of a camera's optical frame from its body angles.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <iostream>
#include <sstream>

#include "common/parse_args.hpp"
#include "fusion/core/error.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/cli.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/rig_check.hpp"

namespace {

using namespace fusion;

std::string Json(const io::RigCheck& check, const std::string& rig_path) {
  std::ostringstream j;
  auto esc = [](std::string s) {
    std::string o;
    for (char c : s) o += (c == '"' || c == '\\') ? std::string("\\") + c : std::string(1, c);
    return o;
  };
  j << "{\n  \"rig\": \"" << esc(rig_path) << "\",\n  \"sensors\": [";
  for (size_t i = 0; i < check.sensors.size(); ++i) {
    const auto& s = check.sensors[i];
    const Vec3 p = s.T_base_sensor.translation();
    char text[256];
    std::snprintf(text, sizeof(text), "%s\n    {\"name\": \"%s\", \"type\": \"%s\", \"connected\": %s, \"xyz_m\": [%.6f, %.6f, %.6f]}",
                  i ? "," : "", esc(s.name).c_str(), io::ToString(s.type).c_str(), s.connected ? "true" : "false",
                  p.x(), p.y(), p.z());
    j << text;
  }
  j << "\n  ],\n  \"warnings\": [";
  for (size_t i = 0; i < check.warnings.size(); ++i)
    j << (i ? "," : "") << "\n    {\"key\": \"" << esc(check.warnings[i].key) << "\", \"what\": \""
      << esc(check.warnings[i].what) << "\"}";
  j << "\n  ]\n}\n";
  return j.str();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Checks a rig.yaml: prints the transform tree, warns about probable mistakes (degrees as radians, "
               "camera_link angles for an optical frame, cameras that miss the height band, millimetres as metres) "
               "and draws a top and a side view of the rig."};
  app.footer(
      "Examples:\n"
      "  fusion-rig --rig docs/examples/my_robot_rig.yaml --out out/rig_check\n"
      "  fusion-rig optical-rpy --tilt-up-deg 15 --yaw-left-deg 30\n"
      "Writes OUT/rig_top.png, OUT/rig_side.png and OUT/rig_check.json. Exit codes: 0 done (warnings are printed),\n"
      "1 internal, 2 bad input, 3 warnings found with --strict.");
  std::string rig_path, log_path, out_path;
  io::RigCheckOptions options;
  bool strict = false, quiet = false, overwrite = false;
  app.add_option("--rig", rig_path, "rig.yaml to check")->check(fusion::apps::ExistingFile());
  app.add_option("--log", log_path, "or a log directory (its rig.yaml)")->check(fusion::apps::ExistingDirectory());
  app.add_option("--out", out_path, "write the figures and rig_check.json here (replaced atomically)");
  app.add_option("--min-height", options.band_min_m, "height band bottom in base_link (m)")
      ->capture_default_str()
      ->check(fusion::apps::InRange(-100, 100, "m"));
  app.add_option("--max-height", options.band_max_m, "height band top in base_link (m)")
      ->capture_default_str()
      ->check(fusion::apps::InRange(-100, 100, "m"));
  app.add_option("--camera-range", options.camera_range_m, "range of cameras without range_max (m)")
      ->capture_default_str()
      ->check(fusion::apps::InRange(0, 1000, "m", true));
  app.add_option("--figure-range", options.figure_range_m, "frustums and laser field of view drawn to (m)")
      ->capture_default_str()
      ->check(fusion::apps::InRange(0, 1000, "m", true));
  app.add_flag("--strict", strict, "exit 3 when there is any warning");
  app.add_flag("--overwrite", overwrite, "replace --out even when it is not an earlier fusion-rig output");
  app.add_flag("--quiet", quiet, "print only the warnings");

  CLI::App* optical = app.add_subcommand(
      "optical-rpy", "the rpy (radians) of a camera's optical frame (z forward, x right, y down) for rig.yaml, from the "
                     "angles of its body (camera_link: x forward, y left, z up)");
  double tilt_up_deg = 0.0, yaw_left_deg = 0.0, roll_deg = 0.0;
  std::string body_rpy;
  optical->add_option("--tilt-up-deg", tilt_up_deg, "camera tilted up by (deg; down is negative)")->capture_default_str();
  optical->add_option("--yaw-left-deg", yaw_left_deg, "camera turned left by (deg; right is negative)")->capture_default_str();
  optical->add_option("--roll-deg", roll_deg, "camera rolled about its viewing axis (deg)")->capture_default_str();
  optical->add_option("--body-rpy", body_rpy, "or the body's rpy as URDF writes it: roll,pitch,yaw (radians)");
  optical->footer("Example:\n  fusion-rig optical-rpy --tilt-up-deg 15 --yaw-left-deg 30");

  if (const auto code = fusion::apps::ParseArgs(app, argc, argv, "fusion-rig")) return *code;

  return io::RunTool("fusion-rig", [&]() -> int {
    if (optical->parsed()) {
      // Tilting up is a negative pitch about y (left): +pitch turns x towards -z.
      Vec3 body(DegToRad(roll_deg), -DegToRad(tilt_up_deg), DegToRad(yaw_left_deg));
      if (!body_rpy.empty()) {
        const auto v = io::ParseNumberList(body_rpy, {3}, "--body-rpy");
        body = Vec3(v[0], v[1], v[2]);
      }
      Vec3 rpy = io::OpticalFrameRpy(body);
      for (int k = 0; k < 3; ++k) rpy[k] = std::abs(rpy[k]) < 5e-7 ? 0.0 : rpy[k];  // no "-0.000000"
      body = body.unaryExpr([](double v) { return std::abs(v) < 5e-7 ? 0.0 : v; });
      std::printf("# camera body rpy %.6f, %.6f, %.6f rad (x forward, y left, z up)\n", body.x(), body.y(), body.z());
      std::printf("# optical frame = body * rpy(-pi/2, 0, -pi/2); put this in rig.yaml's transform of the camera:\n");
      std::printf("rpy: [%.6f, %.6f, %.6f]\n", rpy.x(), rpy.y(), rpy.z());
      return 0;
    }
    if (rig_path.empty() == log_path.empty()) throw InputError("give --rig FILE or --log DIR (one of them; see --help)");
    if (!(options.band_max_m > options.band_min_m)) throw InputError("--max-height must be above --min-height");
    const std::filesystem::path path = rig_path.empty() ? std::filesystem::path(log_path) / "rig.yaml" : std::filesystem::path(rig_path);
    const io::Rig rig = io::ReadRig(path);
    const io::RigCheck check = io::CheckRig(rig, options);
    if (!quiet) std::cout << io::TransformTreeText(rig);
    for (const auto& w : check.warnings) std::cerr << "fusion-rig: warning: " << path.string() << ": " << w.key << ": " << w.what << "\n";
    if (!out_path.empty()) {
      io::OutputOptions out_options;
      out_options.tool = "fusion-rig";
      out_options.inputs = {{"--rig", rig_path}, {"--log", log_path}};
      out_options.overwrite = overwrite;
      io::OutputDir out(out_path, out_options);
      io::WritePng(out.path() / "rig_top.png", io::DrawRigTopView(rig, options, "top view of " + path.filename().string()));
      io::WritePng(out.path() / "rig_side.png", io::DrawRigSideView(rig, options, "side view of " + path.filename().string()));
      io::WriteTextFile(out.path() / "rig_check.json", Json(check, path.string()));
      out.Commit();
      if (!quiet) std::cout << "figures: " << out_path << "/rig_top.png, " << out_path << "/rig_side.png; " << out_path << "/rig_check.json\n";
    }
    if (!quiet) std::cout << check.warnings.size() << " warning(s)\n";
    return strict && !check.warnings.empty() ? 3 : 0;
  });
}
