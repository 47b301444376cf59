// fusion-sim lidar-calibration-set -> fusion-calibrate lidar -> T_laser_cam against the rendered
// set's truth (a ChArUco board at tilted poses seen by the left camera and cut by the Hokuyo's
// scan plane; the rig.yaml seed is off by the set's 2 deg / 2 cm mounting error). Bad input:
// the contract's exit codes, nothing half-written.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "common/test_paths.hpp"
#include "fusion/core/types.hpp"
#include "fusion/io/rig.hpp"

namespace fusion {
namespace {

namespace fs = std::filesystem;

// Bounds from the noise: 1 cm range noise over 15 boards x ~90 returns, with the boards' PnP
// error, give a reported 1-sigma (norm over the axes) of 0.28-0.30 deg and 3.7-5.8 mm on these
// seeds, the laser's height the weakest (tests/calib/test_lidar.cpp checks over 16 seeds that
// this sigma matches the actual error). The bounds are 3x the largest of them.
constexpr double kRotationToleranceDeg = 0.9;
constexpr double kTranslationToleranceMm = 18.0;
constexpr double kSigmas = 3.0;  // every seed's error within 3 reported sigma (norms)
constexpr double kRangeSigmaM = 0.01;  // the set's Hokuyo noise

Isometry3 Matrix(const YAML::Node& n) { return IsometryFromRowMajor(n.as<std::vector<double>>()); }
double RotErrDeg(const Isometry3& a, const Isometry3& b) {
  return RadToDeg(RotationAngle(a.linear().transpose() * b.linear()));
}
double TransErrMm(const Isometry3& a, const Isometry3& b) { return 1e3 * (a.translation() - b.translation()).norm(); }
double Norm3(const YAML::Node& n) {
  const auto v = n.as<std::vector<double>>();
  return std::sqrt(v.at(0) * v.at(0) + v.at(1) * v.at(1) + v.at(2) * v.at(2));
}

std::string Sim() { return test::ToolPath("fusion-sim").string(); }
std::string Calibrate() { return test::ToolPath("fusion-calibrate").string(); }

int Render(const fs::path& set, const fs::path& truth, int seed, int instants, std::string* out) {
  return test::RunCommand(Sim() + " lidar-calibration-set --out " + set.string() + " --truth " + truth.string() +
                              " --seed " + std::to_string(seed) + " --instants " + std::to_string(instants) + " --quiet",
                          out);
}

std::string LidarArgs(const fs::path& set, const fs::path& out, double border) {
  return " lidar --log " + set.string() + " --camera cam_left --laser laser --board-border " + std::to_string(border) +
         " --out " + out.string() + " --quiet";
}

TEST(SimLidarCalibrationTools, RenderedBoardSetRecoversTLaserCamWithinTheNoiseBounds) {
  const fs::path dir = test::ScratchDir();
  for (int seed : {1, 2, 3}) {
    const std::string s = std::to_string(seed);
    const fs::path set = dir / ("set" + s), truth_dir = dir / ("truth" + s), out = dir / ("out" + s);
    std::string log;
    ASSERT_EQ(Render(set, truth_dir, seed, 15, &log), 0) << log;
    const YAML::Node truth = YAML::LoadFile((truth_dir / "truth.yaml").string());
    const Isometry3 T_true = Matrix(truth["T_laser_cam"]);
    const Isometry3 T_nominal = Matrix(truth["T_laser_cam_nominal"]);
    ASSERT_EQ(test::RunCommand(Calibrate() + LidarArgs(set, out, truth["board_border_m"].as<double>()), &log), 0)
        << log;
    const YAML::Node y = YAML::LoadFile((out / "lidar_calibration.yaml").string());
    const Isometry3 T = Matrix(y["T_laser_cam"]);
    const double rot = RotErrDeg(T, T_true), trans = TransErrMm(T, T_true);
    const double sigma_rot = Norm3(y["sigma_rotation_deg"]), sigma_trans = Norm3(y["sigma_translation_mm"]);
    std::printf("seed %d: T_laser_cam error %.3f deg, %.2f mm (seed transform %.2f deg, %.1f mm); sigma %.3f deg, "
                "%.2f mm; rms %.2f mm over %d points on %d boards\n",
                seed, rot, trans, RotErrDeg(T_nominal, T_true), TransErrMm(T_nominal, T_true), sigma_rot, sigma_trans,
                1e3 * y["rms_m"].as<double>(), y["points_used"].as<int>(), y["boards_used"].as<int>());
    EXPECT_LT(rot, kRotationToleranceDeg) << "seed " << seed;
    EXPECT_LT(trans, kTranslationToleranceMm) << "seed " << seed;
    EXPECT_LT(rot, kSigmas * sigma_rot) << "seed " << seed;
    EXPECT_LT(trans, kSigmas * sigma_trans) << "seed " << seed;
    EXPECT_GE(y["boards_used"].as<int>(), 12) << "seed " << seed;
    // The calibration improves on the mechanical mounting it starts from (2 deg, 20 mm off).
    EXPECT_LT(rot, 0.5 * RotErrDeg(T_nominal, T_true)) << "seed " << seed;
    // The residuals are the range noise (along the normal: at most the range sigma).
    EXPECT_LT(y["rms_m"].as<double>(), 1.2 * kRangeSigmaM);
    EXPECT_GT(y["rms_m"].as<double>(), 0.4 * kRangeSigmaM);
    // The written rig carries the calibrated camera relative to the laser.
    const io::Rig rig = io::ReadRig(out / "rig.yaml");
    EXPECT_LT((rig.Tree().T("laser", "cam_left").matrix() - T.matrix()).norm(), 1e-6);
  }
}

// Replaces every line of `file` for which `edit` returns something else.
template <typename F>
void EditLines(const fs::path& file, F edit) {
  std::ifstream in(file);
  std::string line, text;
  int number = 0;
  while (std::getline(in, line)) text += edit(line, ++number) + "\n";
  in.close();
  std::ofstream(file) << text;
}

TEST(SimLidarCalibrationTools, BadInputGivesTheContractExitCodes) {
  const fs::path dir = test::ScratchDir();
  const fs::path set = dir / "set";
  std::string log;
  ASSERT_EQ(Render(set, dir / "truth", 5, 5, &log), 0) << log;
  const double border = YAML::LoadFile((dir / "truth" / "truth.yaml").string())["board_border_m"].as<double>();

  // A frame that does not decode is warned about once and skipped; the rest still calibrates.
  {
    const fs::path s = dir / "set_corrupt";
    fs::copy(set, s, fs::copy_options::recursive);
    std::ofstream(s / "cam_left" / "data" / "corrupt.png") << "this is not a PNG";
    std::ofstream(s / "cam_left" / "data.csv", std::ios::app) << "99000000000,corrupt.png\n";
    EXPECT_EQ(test::RunCommand(Calibrate() + LidarArgs(s, dir / "out_corrupt", border), &log), 0) << log;
    EXPECT_NE(log.find("corrupt.png: does not decode"), std::string::npos) << log;
  }
  // The contract's exit 2: bad usage or invalid input, naming it; no output.
  const auto expect_2 = [&](const std::string& args, const std::string& named) {
    const fs::path out = dir / "out_bad";
    EXPECT_EQ(test::RunCommand(Calibrate() + args, &log), 2) << args << "\n" << log;
    EXPECT_NE(log.find(named), std::string::npos) << args << "\n" << log;
    EXPECT_FALSE(fs::exists(out)) << "no half-written output: " << args;
  };
  const std::string out_bad = " --out " + (dir / "out_bad").string() + " --quiet";
  expect_2(" lidar --log " + set.string() + " --camera cam_left --laser lidar_nope" + out_bad, "lidar_nope");
  expect_2(" lidar --log " + set.string() + " --camera cam_nope --laser laser" + out_bad, "cam_nope");
  expect_2(" lidar --log " + set.string() + " --camera cam_left --laser laser --range-sigma -1" + out_bad,
           "--range-sigma");
  expect_2(" lidar --log " + (dir / "no_such_log").string() + " --camera cam_left --laser laser" + out_bad,
           "no_such_log");
  {
    // A scan row with a non-number: the message names the file and line.
    const fs::path s = dir / "set_bad_scan";
    fs::copy(set, s, fs::copy_options::recursive);
    EditLines(s / "laser" / "data.csv", [](const std::string& line, int n) {
      return n == 3 ? line.substr(0, line.rfind(',')) + ",abc" : line;
    });
    expect_2(" lidar --log " + s.string() + " --camera cam_left --laser laser" + out_bad, "data.csv");
  }
  {
    // No transform between the laser and the camera to seed from.
    const fs::path rig = dir / "rig_without_transforms.yaml";
    io::Rig r = io::ReadRig(set / "rig.yaml");
    r.transforms.clear();
    io::WriteRig(rig, r);
    expect_2(" lidar --log " + set.string() + " --rig " + rig.string() + " --camera cam_left --laser laser" + out_bad,
             "transforms");
  }
  // Exit 3: valid input, no result. Scans a second late: no image has a scan within the sync
  // tolerance, so no board carries scan points.
  {
    const fs::path s = dir / "set_late_scans";
    fs::copy(set, s, fs::copy_options::recursive);
    EditLines(s / "laser" / "data.csv", [](const std::string& line, int) {
      if (line.empty() || line[0] == '#') return line;
      const auto comma = line.find(',');
      return std::to_string(std::stoll(line.substr(0, comma)) + 1'000'000'000LL) + line.substr(comma);
    });
    const fs::path out = dir / "out_late";
    EXPECT_EQ(test::RunCommand(Calibrate() + LidarArgs(s, out, border), &log), 3) << log;
    EXPECT_NE(log.find("board(s) carry scan points"), std::string::npos) << log;
    EXPECT_FALSE(fs::exists(out));
  }
}

}  // namespace
}  // namespace fusion
