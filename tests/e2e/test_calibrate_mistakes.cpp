// fusion-calibrate on a rendered calibration set with the usual mistakes made to it: what it says
// and which exit code it gives. A wrong ArUco dictionary (which dictionary and ids were seen), a
// camera whose clock is 12 ms off (the offset and the tolerance flag), a --intrinsics file for a
// camera that is not calibrated, a marker length in millimetres; and the normal run, which is one
// line per camera, not one per image without the marker.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include <unistd.h>

#include "common/test_paths.hpp"

namespace fusion {
namespace {
namespace fs = std::filesystem;

constexpr long long kShiftNs = 12'000'000;  // the camera clock offset of the issue

bool Has(const std::string& text, const std::string& fragment) { return text.find(fragment) != std::string::npos; }

std::string Read(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void Write(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

class CalibrateMistakes : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // One folder per process: ctest runs each test in its own process, maybe in parallel.
    dir_ = new fs::path(fs::path(FUSION_BINARY_DIR) / "test-scratch" / ("CalibrateMistakes-" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    fs::create_directories(*dir_);
    std::string out;
    ASSERT_EQ(test::RunCommand(test::ToolPath("fusion-sim").string() + " calibration-set --out " + Set().string() +
                                   " --truth " + (*dir_ / "truth").string() + " --seed 1 --quiet",
                               &out),
              0)
        << out;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  static fs::path Set() { return *dir_ / "set"; }
  static fs::path Dir() { return *dir_; }
  // fusion-calibrate ARGS (tool false: the shell command ARGS).
  static int Calibrate(const std::string& args, std::string* out, bool tool = true) {
    return test::RunCommand(tool ? test::ToolPath("fusion-calibrate").string() + " " + args : args, out);
  }
  static std::string Base(const fs::path& log) {
    return "--log " + log.string() + " --reference ref --cameras cam_left,cam_right";
  }
  static fs::path* dir_;
};
fs::path* CalibrateMistakes::dir_ = nullptr;

TEST_F(CalibrateMistakes, NormalRunSaysOneLinePerCameraAndWhereTheOutputsWent) {
  std::string out;
  const fs::path calib = Dir() / "calib";
  ASSERT_EQ(Calibrate(Base(Set()) + " --out " + calib.string(), &out), 0) << out;
  EXPECT_FALSE(Has(out, "no target detected, skipped")) << out;  // the per-image lines of before
  for (const char* cam : {"ref", "cam_left", "cam_right"}) {
    const std::regex line(std::string("fusion-calibrate: ") + cam + ": target in [0-9]+ of [0-9]+ images");
    EXPECT_TRUE(std::regex_search(out, line)) << cam << "\n" << out;
  }
  EXPECT_TRUE(std::regex_search(out, std::regex(R"(T_ref_cam_left: xyz \[-?[0-9]+\.[0-9]{4}, )"))) << out;
  EXPECT_TRUE(std::regex_search(out, std::regex(R"(T_cam_right_cam_left: rotation [0-9]+\.[0-9]{3} deg, baseline [0-9]+\.[0-9] mm)")))
      << out;
  EXPECT_TRUE(Has(out, "outputs: " + calib.string() + "/{calibration.yaml")) << out;
  for (const char* f : {"residuals.png", "rig_top.png", "rig_side.png"})
    EXPECT_TRUE(fs::is_regular_file(calib / "figures" / f)) << f;
  // --quiet: nothing about images without the marker, which is normal in a calibration set.
  ASSERT_EQ(Calibrate(Base(Set()) + " --out " + (Dir() / "calib_quiet").string() + " --quiet", &out), 0) << out;
  EXPECT_EQ(out, "");
}

TEST_F(CalibrateMistakes, WrongDictionarySaysWhichDictionaryAndIdsTheImagesHold) {
  const std::string target = Read(Set() / "target.yaml");
  const std::smatch m = [&] {
    std::smatch r;
    std::regex_search(target, r, std::regex("dictionary: *(DICT_[A-Za-z0-9_]+)"));
    return r;
  }();
  ASSERT_EQ(m.size(), 2u) << target;
  const std::string truth_dictionary = m[1];
  ASSERT_EQ(truth_dictionary.rfind("DICT_6X6", 0), 0u) << "the test assumes a 6x6 set: " << truth_dictionary;
  const fs::path wrong = Dir() / "target_4x4.yaml";
  Write(wrong, std::regex_replace(target, std::regex("DICT_[A-Za-z0-9_]+"), "DICT_4X4_50"));
  std::string out;
  EXPECT_EQ(Calibrate(Base(Set()) + " --target " + wrong.string() + " --out " + (Dir() / "c1").string(), &out), 3) << out;
  EXPECT_TRUE(Has(out, "never sees the calibration target (aruco_markers of DICT_4X4_50)")) << out;
  EXPECT_TRUE(Has(out, "its images hold markers of DICT_6X6_")) << out;
  EXPECT_TRUE(Has(out, "is target.yaml's dictionary wrong?")) << out;
  // The ids it names are the set's own (those in the images it searched).
  std::smatch listed, named;
  ASSERT_TRUE(std::regex_search(target, listed, std::regex("ids: *\\[([0-9, ]+)\\]"))) << target;
  ASSERT_TRUE(std::regex_search(out, named, std::regex("DICT_6X6_[0-9]+ \\(ids ([0-9, ]+)[;)]"))) << out;
  std::istringstream seen(named[1]);
  std::string id;
  int n = 0;
  while (std::getline(seen, id, ',')) {
    ++n;
    EXPECT_TRUE(std::regex_search(std::string(listed[1]), std::regex("(^|[ ,])" + std::to_string(std::stoi(id)) + "($|[ ,])")))
        << "id " << id << " is not one of the set's " << listed[1];
  }
  EXPECT_GT(n, 0);
}

TEST_F(CalibrateMistakes, ACameraTwelveMillisecondsOffSaysTheOffsetAndTheFlag) {
  // A copy of the set whose cam_right data.csv is stamped 12 ms late (images shared).
  const fs::path log = Dir() / "shifted";
  fs::create_directories(log / "cam_right");
  for (const char* f : {"rig.yaml", "target.yaml"}) fs::copy_file(Set() / f, log / f, fs::copy_options::overwrite_existing);
  for (const char* s : {"ref", "cam_left"})
    if (!fs::exists(log / s)) fs::create_directory_symlink(Set() / s, log / s);
  if (!fs::exists(log / "cam_right" / "data")) fs::create_directory_symlink(Set() / "cam_right" / "data", log / "cam_right" / "data");
  std::istringstream csv(Read(Set() / "cam_right" / "data.csv"));
  std::string line, shifted;
  while (std::getline(csv, line)) {
    if (line.empty() || line[0] == '#') {
      shifted += line + "\n";
      continue;
    }
    const size_t comma = line.find(',');
    shifted += std::to_string(std::stoll(line.substr(0, comma)) + kShiftNs) + line.substr(comma) + "\n";
  }
  Write(log / "cam_right" / "data.csv", shifted);
  std::string out;
  EXPECT_EQ(Calibrate(Base(log) + " --out " + (Dir() / "c2").string(), &out), 3) << out;
  EXPECT_TRUE(Has(out, "camera cam_right is never seen at the same instant as another camera: its frames with the "
                       "target are 12.0 ms (median) from the nearest frame of another camera"))
      << out;
  EXPECT_TRUE(Has(out, "beyond the sync tolerance of 5.0 ms")) << out;
  EXPECT_TRUE(Has(out, "--sync-tolerance-ms 18")) << out;
  // The flag it names makes it work.
  EXPECT_EQ(Calibrate(Base(log) + " --sync-tolerance-ms 18 --quiet --out " + (Dir() / "c3").string(), &out), 0) << out;
}

TEST_F(CalibrateMistakes, IntrinsicsForACameraThatIsNotCalibratedAreRefused) {
  const fs::path info = Dir() / "camera_info.yaml";
  Write(info, "image_width: 848\nimage_height: 480\ncamera_name: cam_lft\n"
              "camera_matrix: {rows: 3, cols: 3, data: [430.1, 0, 421.5, 0, 430.7, 239.2, 0, 0, 1]}\n"
              "distortion_coefficients: {rows: 1, cols: 5, data: [0, 0, 0, 0, 0]}\n");
  std::string out;
  EXPECT_EQ(Calibrate(Base(Set()) + " --intrinsics " + info.string() + " --out " + (Dir() / "c4").string(), &out), 2)
      << out;
  EXPECT_TRUE(Has(out, info.string() + ": camera_name: camera 'cam_lft' is none of the cameras calibrated (ref, "
                                       "cam_left, cam_right) (did you mean 'cam_left'?)"))
      << out;
}

TEST_F(CalibrateMistakes, MarkerLengthInMillimetresIsRefused) {
  const fs::path mm = Dir() / "target_mm.yaml";
  Write(mm, std::regex_replace(Read(Set() / "target.yaml"), std::regex("marker_length: *[0-9.]+"), "marker_length: 160"));
  std::string out;
  EXPECT_EQ(Calibrate(Base(Set()) + " --target " + mm.string() + " --out " + (Dir() / "c5").string(), &out), 2) << out;
  EXPECT_TRUE(Has(out, mm.string() + ": marker_length: 160 m is not a printable target; lengths are metres")) << out;
}

// Issue 20: `--figure-views 1e8` and a ChArUco target of `rows: 100000` ran past any time limit
// (a hundred million figure picks; a board of 250000 markers). Both are bad input naming the flag
// or the file and key, before any image is read.
TEST_F(CalibrateMistakes, AbsurdFigureCountsAndBoardSizesExitTwo) {
  std::string out;
  EXPECT_EQ(Calibrate("timeout 60 " + test::ToolPath("fusion-calibrate").string() + " " + Base(Set()) +
                          " --figure-views 100000000 --out " + (Dir() / "c6").string(),
                      &out, /*tool=*/false),
            2)
      << out;
  EXPECT_TRUE(Has(out, "--figure-views must be in [0, 100]")) << out;
  const fs::path board = Dir() / "charuco_huge.yaml";
  Write(board,
        "target_type: charuco\ndictionary: DICT_6X6_250\nrows: 100000\ncols: 5\nsquare_length: 0.04\n"
        "marker_length: 0.02\n");
  EXPECT_EQ(Calibrate("timeout 60 " + test::ToolPath("fusion-calibrate").string() + " " + Base(Set()) +
                          " --target " + board.string() + " --out " + (Dir() / "c7").string(),
                      &out, /*tool=*/false),
            2)
      << out;
  EXPECT_TRUE(Has(out, board.string() + ": rows: must be an integer in [2, 100]")) << out;
  EXPECT_FALSE(fs::exists(Dir() / "c6"));
  EXPECT_FALSE(fs::exists(Dir() / "c7"));
}

}  // namespace
}  // namespace fusion
