// End-to-end: the built fusion-calibrate on a ray-traced calibration set of the paper's rig
// (sim/markers.hpp: 24 instants, one 0.16 m marker, lens distortion, blur, noise), with
// known ground truth; bad inputs mixed in; the same set under realistic imaging; the
// contract's exit codes.
#include <gtest/gtest.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <sstream>

#include "fusion/core/types.hpp"
#include "fusion/io/rig.hpp"
#include "fusion/sim/markers.hpp"

namespace fusion::calib {
namespace {

namespace fs = std::filesystem;

// T_cam_right_cam_left on this data (seed 7): twice what README.md publishes for it
// (0.017 deg, 0.46 mm), so a 2x regression fails. Issue 4 asked for 0.2 deg / 5 mm.
constexpr double kPairRotationToleranceDeg = 0.035;
constexpr double kPairTranslationToleranceMm = 0.92;
constexpr double kMaxRmsPx = 0.5;  // rendered corners after edge-line refinement
// The same set rendered as real cameras image it (sim::ImagingOptions::Realistic, seed 7):
// twice what README.md publishes for it (pair 0.031 deg, 1.61 mm; the worse camera in the
// reference 0.040 deg, 1.18 mm).
constexpr double kRealisticPairRotationToleranceDeg = 0.062;
constexpr double kRealisticPairTranslationToleranceMm = 3.2;
constexpr double kRealisticCameraRotationToleranceDeg = 0.08;
constexpr double kRealisticCameraTranslationToleranceMm = 2.4;

const fs::path kTool = fs::path(FUSION_BINARY_DIR) / "bin" / "fusion-calibrate";

struct ToolRun {
  int exit_code = -1;
  std::string stderr_text;
};

ToolRun RunTool(const std::string& args, const fs::path& dir) {
  const fs::path err = dir / "stderr.txt";
  const std::string cmd = kTool.string() + " " + args + " 2> " + err.string() + " > /dev/null";
  const int status = std::system(cmd.c_str());
  ToolRun r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(err);
  std::stringstream ss;
  ss << in.rdbuf();
  r.stderr_text = ss.str();
  return r;
}

Isometry3 Matrix(const YAML::Node& n) { return IsometryFromRowMajor(n.as<std::vector<double>>()); }

double RotErrDeg(const Isometry3& a, const Isometry3& b) {
  return RadToDeg(RotationAngle(a.linear().transpose() * b.linear()));
}
double TransErrMm(const Isometry3& a, const Isometry3& b) { return 1e3 * (a.translation() - b.translation()).norm(); }

int Count(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t pos = text.find(what); pos != std::string::npos; pos = text.find(what, pos + 1)) ++n;
  return n;
}

class CalibrateE2e : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { Build("calib_e2e", 24); }
  // ctest runs every test of a suite in its own process, concurrently under -j: each process
  // renders its set into its own folder (a shared one was wiped by the other process's
  // SetUpTestSuite mid-run: the flaky failure of session 1).
  static void Build(const std::string& name, int instants, const sim::ImagingOptions& imaging = {},
                    bool bad_inputs = true) {
    root_ = fs::path(FUSION_BINARY_DIR) / "test_tmp" / (name + "_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
    sim::CalibrationSetOptions options;  // the paper rig, one 0.16 m marker
    options.instants = instants;
    options.imaging = imaging;
    truth_ = new sim::CalibrationSetTruth(sim::WriteCalibrationSet(root_ / "set", root_ / "truth", options));
    if (bad_inputs) AddBadInputs(root_ / "set" / "cam_left");
  }
  static void TearDownTestSuite() {
    std::error_code ec;
    fs::remove_all(root_, ec);
    delete truth_;
    truth_ = nullptr;
  }

  // Appends four bad frames to a camera stream: one that does not decode, one listed but
  // missing, a black frame, and a frame without marker.
  static void AddBadInputs(const fs::path& stream) {
    std::ifstream in(stream / "data.csv");
    std::string line, last;
    std::string text;
    while (std::getline(in, line)) {
      text += line + "\n";
      if (!line.empty() && line[0] != '#') last = line;
    }
    long long t = std::stoll(last.substr(0, last.find(',')));
    std::ofstream(stream / "data" / "corrupt.png") << "this is not a PNG";
    cv::imwrite((stream / "data" / "black.png").string(), cv::Mat(480, 848, CV_8UC1, cv::Scalar(0)));
    cv::Mat texture(480, 848, CV_8UC1);
    cv::randu(texture, 60, 200);
    cv::imwrite((stream / "data" / "nomarker.png").string(), texture);
    for (const char* name : {"corrupt.png", "missing.png", "black.png", "nomarker.png"})
      text += std::to_string(t += 100'000'000) + "," + name + "\n";
    std::ofstream(stream / "data.csv") << text;
  }

  const sim::SimCamera& Cam(const std::string& name) const {
    for (const auto& c : truth_->cameras)
      if (c.name == name) return c;
    throw std::runtime_error("no camera " + name);
  }

  static fs::path root_;
  static sim::CalibrationSetTruth* truth_;
};
fs::path CalibrateE2e::root_;
sim::CalibrationSetTruth* CalibrateE2e::truth_ = nullptr;

TEST_F(CalibrateE2e, RenderedPaperSetMeetsTheIssueAccuracyDespiteBadFrames) {
  const fs::path out = root_ / "out";
  const ToolRun run = RunTool("--log " + (root_ / "set").string() + " --reference ref --cameras cam_left,cam_right --out " +
                              out.string() + " --quiet",
                          root_);
  ASSERT_EQ(run.exit_code, 0) << run.stderr_text;
  // Every broken frame warned about exactly once, even with --quiet; a frame without the marker
  // is normal in a calibration set: counted in the camera's one line, listed in report.json.
  for (const char* what : {"corrupt.png: does not decode", "missing.png: missing file", "black.png: black frame"})
    EXPECT_EQ(Count(run.stderr_text, what), 1) << what << "\n" << run.stderr_text;
  EXPECT_EQ(Count(run.stderr_text, "nomarker.png"), 0) << run.stderr_text;
  EXPECT_EQ(Count(run.stderr_text, "cam_left: target in 12 of 28 images (skipped: 1 black frame, 1 does not decode, "
                                   "1 missing file, 13 no target detected)"),
            1)
      << run.stderr_text;
  {
    std::ifstream report(out / "report.json");
    const std::string json((std::istreambuf_iterator<char>(report)), std::istreambuf_iterator<char>());
    EXPECT_EQ(Count(json, "nomarker.png"), 1) << "report.json lists every skipped image";
  }

  const YAML::Node y = YAML::LoadFile((out / "calibration.yaml").string());
  ASSERT_EQ(y["reference"].as<std::string>(), "ref");
  const Isometry3 truth = Cam("cam_right").T_ref_cam.inverse() * Cam("cam_left").T_ref_cam;
  ASSERT_EQ(y["pairs"].size(), 1u);
  EXPECT_EQ(y["pairs"][0]["from"].as<std::string>(), "cam_left");
  EXPECT_EQ(y["pairs"][0]["to"].as<std::string>(), "cam_right");
  const Isometry3 T = Matrix(y["pairs"][0]["T_to_from"]);
  const double rot = RotErrDeg(T, truth), trans = TransErrMm(T, truth);
  std::printf("rendered set: T_cam_right_cam_left error %.3f deg, %.2f mm; rms left %.3f right %.3f px\n", rot, trans,
              y["cameras"]["cam_left"]["rms_px"].as<double>(), y["cameras"]["cam_right"]["rms_px"].as<double>());
  EXPECT_LT(rot, kPairRotationToleranceDeg);
  EXPECT_LT(trans, kPairTranslationToleranceMm);
  for (const char* cam : {"cam_left", "cam_right"}) {
    const YAML::Node c = y["cameras"][cam];
    EXPECT_LT(RotErrDeg(Matrix(c["T_ref_cam"]), Cam(cam).T_ref_cam), 2 * kPairRotationToleranceDeg) << cam;
    EXPECT_LT(TransErrMm(Matrix(c["T_ref_cam"]), Cam(cam).T_ref_cam), 4 * kPairTranslationToleranceMm) << cam;
    EXPECT_LT(c["rms_px"].as<double>(), kMaxRmsPx) << cam;
    EXPECT_GE(c["views"].as<int>(), 10) << cam;
    EXPECT_EQ(c["sigma_rotation_deg"].size(), 3u) << cam;
  }
  // The other outputs.
  for (const char* f : {"report.json", "camchain.yaml", "urdf_joints.xml", "rig.yaml", "figures/residuals.png"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  int figures = 0;
  for (const auto& e : fs::directory_iterator(out / "figures")) figures += e.path().extension() == ".png";
  EXPECT_GE(figures, 1 + 3 * 3);
  // Kalibr camchain: cam2's T_cn_cnm1 is T_cam_right_cam_left.
  const YAML::Node kalibr = YAML::LoadFile((out / "camchain.yaml").string());
  Mat4 M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = kalibr["cam2"]["T_cn_cnm1"][r][c].as<double>();
  EXPECT_LT((M - T.matrix()).norm(), 1e-6);
  // rig.yaml: the pair is in the tree.
  const io::Rig rig = io::ReadRig(out / "rig.yaml");
  EXPECT_LT((rig.Tree().T("cam_right", "cam_left").matrix() - T.matrix()).norm(), 1e-6);
  // --pnp epnp (the paper's method) as the start: consensus and adjustment still get there.
  const ToolRun epnp_run = RunTool("--log " + (root_ / "set").string() +
                              " --reference ref --cameras cam_left,cam_right --pnp epnp --quiet --out " +
                              (root_ / "out_epnp").string(),
                          root_);
  ASSERT_EQ(epnp_run.exit_code, 0) << epnp_run.stderr_text;
  const YAML::Node y_epnp = YAML::LoadFile((root_ / "out_epnp" / "calibration.yaml").string());
  EXPECT_LT(RotErrDeg(Matrix(y_epnp["pairs"][0]["T_to_from"]), truth), kPairRotationToleranceDeg)
      << "the cross-view consensus and the adjustment recover from EPnP's starts";
}

// What real cameras do (defocus, motion blur, shot noise at gain, vignetting, JPEG, lens terms
// the model lacks, 3 instants with one camera exposed 33 ms off while the target moves).
class CalibrateE2eRealistic : public CalibrateE2e {
 protected:
  static void SetUpTestSuite() { Build("calib_e2e_realistic", 24, sim::ImagingOptions::Realistic(), false); }
};

TEST_F(CalibrateE2eRealistic, RealImagingKeepsTheAccuracyTheReadmePublishes) {
  const fs::path out = root_ / "out";
  const ToolRun run =
      RunTool("--log " + (root_ / "set").string() +
                  " --reference ref --cameras cam_left,cam_right --quiet --out " + out.string(),
              root_);
  ASSERT_EQ(run.exit_code, 0) << run.stderr_text;
  const YAML::Node y = YAML::LoadFile((out / "calibration.yaml").string());
  const Isometry3 truth = Cam("cam_right").T_ref_cam.inverse() * Cam("cam_left").T_ref_cam;
  const Isometry3 T = Matrix(y["pairs"][0]["T_to_from"]);
  const double rot = RotErrDeg(T, truth), trans = TransErrMm(T, truth);
  std::printf(
      "realistic imaging: T_cam_right_cam_left error %.3f deg, %.2f mm; rms left %.3f right %.3f px\n", rot,
      trans, y["cameras"]["cam_left"]["rms_px"].as<double>(),
      y["cameras"]["cam_right"]["rms_px"].as<double>());
  EXPECT_LT(rot, kRealisticPairRotationToleranceDeg);
  EXPECT_LT(trans, kRealisticPairTranslationToleranceMm);
  for (const char* cam : {"cam_left", "cam_right"}) {
    const Isometry3 T_ref_cam = Matrix(y["cameras"][cam]["T_ref_cam"]);
    std::printf("  %s: %.3f deg, %.2f mm\n", cam, RotErrDeg(T_ref_cam, Cam(cam).T_ref_cam),
                TransErrMm(T_ref_cam, Cam(cam).T_ref_cam));
    EXPECT_LT(RotErrDeg(T_ref_cam, Cam(cam).T_ref_cam), kRealisticCameraRotationToleranceDeg) << cam;
    EXPECT_LT(TransErrMm(T_ref_cam, Cam(cam).T_ref_cam), kRealisticCameraTranslationToleranceMm) << cam;
  }
  // The view rejection finds the instants at which a camera was exposed off the reference (their
  // views fit to 0.2-1.6 px among views at 0.03-0.1 px), and only those.
  std::set<TimeNs> unsync, rejected;
  for (size_t i = 0; i < truth_->t_ns.size(); ++i)
    for (double offset_s : truth_->exposure_offset_s[i])
      if (offset_s != 0.0) unsync.insert(truth_->t_ns[i]);
  ASSERT_EQ(unsync.size(), 3u);
  std::ifstream report(out / "report.json");
  const YAML::Node json =
      YAML::Load(std::string(std::istreambuf_iterator<char>(report), {}));  // JSON is YAML
  for (const auto& v : json["per_view"])
    if (v["rejected"].as<bool>()) rejected.insert(v["t_ns"].as<TimeNs>());
  EXPECT_EQ(rejected, unsync);
}

// Exit codes need a set, not accuracy: 4 instants render in a fraction of the time.
class CalibrateE2eSmall : public CalibrateE2e {
 protected:
  static void SetUpTestSuite() { Build("calib_e2e_small", 4); }
};

TEST_F(CalibrateE2eSmall, CameraNeverSeenWithTheReferenceIsExitCode3) {
  // cam_right's frames shifted by a quarter second: never at the same instant as anything.
  const fs::path set = root_ / "set_shifted";
  fs::remove_all(set);
  fs::copy(root_ / "set", set, fs::copy_options::recursive);
  std::ifstream in(set / "cam_right" / "data.csv");
  std::string line, text;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') {
      text += line + "\n";
      continue;
    }
    const auto comma = line.find(',');
    text += std::to_string(std::stoll(line.substr(0, comma)) + 250'000'000LL) + line.substr(comma) + "\n";
  }
  in.close();
  std::ofstream(set / "cam_right" / "data.csv") << text;
  const ToolRun run = RunTool("--log " + set.string() + " --reference ref --cameras cam_left,cam_right --quiet --out " +
                              (root_ / "out_shifted").string(),
                          root_);
  EXPECT_EQ(run.exit_code, 3) << run.stderr_text;
  EXPECT_NE(run.stderr_text.find("cam_right"), std::string::npos) << run.stderr_text;
  EXPECT_FALSE(fs::exists(root_ / "out_shifted")) << "no half-written output";
}

TEST_F(CalibrateE2eSmall, BadUsageIsExitCode2) {
  EXPECT_EQ(RunTool("--log " + (root_ / "nope").string() + " --reference ref --cameras cam_left --out x", root_).exit_code, 2);
  EXPECT_EQ(RunTool("--log " + (root_ / "set").string() + " --reference ref --cameras cam_left --pnp bogus --out " +
                        (root_ / "out_bogus").string(),
                    root_)
                .exit_code,
            2);
  const ToolRun unknown = RunTool("--log " + (root_ / "set").string() + " --reference ref --cameras cam_nope --out " +
                                  (root_ / "out_nope").string(),
                              root_);
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_NE(unknown.stderr_text.find("cam_nope"), std::string::npos) << unknown.stderr_text;
}

}  // namespace
}  // namespace fusion::calib
