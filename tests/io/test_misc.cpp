// Images, targets, PCD files, log directories and atomic outputs.
#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "common/expect_error.hpp"
#include "common/test_paths.hpp"
#include "fusion/core/error.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/calibration.hpp"
#include "fusion/io/cli.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/log.hpp"
#include "fusion/io/pcd.hpp"
#include "fusion/io/plot.hpp"
#include "fusion/io/target.hpp"
#include "fusion/io/yaml.hpp"

namespace fusion::io {
namespace {
namespace fs = std::filesystem;

using fusion::testing::InputErrorOf;

TEST(Images, DepthRoundTripAndDecodeErrors) {
  const fs::path dir = test::ScratchDir();
  cv::Mat depth(4, 6, CV_16UC1);
  for (int i = 0; i < depth.rows * depth.cols; ++i) depth.at<uint16_t>(i) = static_cast<uint16_t>(i * 1000);
  WritePng(dir / "d.png", depth);
  const cv::Mat back = ReadDepthImage(dir / "d.png");
  EXPECT_EQ(cv::norm(back, depth, cv::NORM_INF), 0.0);
  std::ofstream(dir / "broken.png") << "\x89PNG this is not a png";
  EXPECT_NE(InputErrorOf([&] { ReadDepthImage(dir / "broken.png"); }).find("broken.png: image does not decode"), std::string::npos);
  EXPECT_NE(InputErrorOf([&] { ReadGrayImage(dir / "missing.png"); }).find("missing.png: file is missing"), std::string::npos);
  WritePng(dir / "gray.png", cv::Mat(3, 3, CV_8UC1, cv::Scalar(7)));
  EXPECT_NE(InputErrorOf([&] { ReadDepthImage(dir / "gray.png"); }).find("16-bit"), std::string::npos);
  cv::Mat bgr(2, 2, CV_8UC3, cv::Scalar(10, 20, 30));
  WritePng(dir / "bgr.png", bgr);
  EXPECT_EQ(ReadGrayImage(dir / "bgr.png").type(), CV_8UC1);
  EXPECT_EQ(ReadImage(dir / "bgr.png").type(), CV_8UC3);
}

TEST(Target, ContractMarkersAndKalibrAprilgrid) {
  const TargetSpec m = ParseTarget("target_type: aruco_markers\ndictionary: DICT_6X6_250\nmarker_length: 0.16\nids: [3, 11]\n", "t.yaml");
  EXPECT_EQ(m.type, TargetType::kArucoMarkers);
  EXPECT_EQ(m.marker_length_m, 0.16);
  EXPECT_EQ(m.ids, (std::vector<int>{3, 11}));
  // Kalibr writes its aprilgrid file like this.
  const TargetSpec a = ParseTarget("target_type: 'aprilgrid'\ntagCols: 6\ntagRows: 6\ntagSize: 0.088\ntagSpacing: 0.3\n", "april.yaml");
  EXPECT_EQ(a.type, TargetType::kAprilGrid);
  EXPECT_EQ(a.cols, 6);
  EXPECT_NEAR(a.marker_separation_m, 0.0264, 1e-12);
  const TargetSpec k = ParseTarget("target_type: 'checkerboard'\ntargetCols: 9\ntargetRows: 6\nrowSpacingMeters: 0.025\ncolSpacingMeters: 0.025\n", "cb.yaml");
  EXPECT_EQ(k.type, TargetType::kCheckerboard);
  EXPECT_EQ(k.square_length_m, 0.025);
  const TargetSpec c = ParseTarget("target_type: charuco\ndictionary: DICT_6X6_250\nrows: 7\ncols: 5\nsquare_length: 0.04\nmarker_length: 0.02\n", "c.yaml");
  EXPECT_EQ(c.rows, 7);
  EXPECT_NE(InputErrorOf([] { ParseTarget("target_type: aruco_markers\ndictionary: D\nmarker_length: -1\n", "t.yaml"); })
                .find("t.yaml: marker_length: must be positive"), std::string::npos);
  EXPECT_NE(InputErrorOf([] { ParseTarget("target_type: aruco_markers\ndictionary: D\nmarker_length: 0.1\nmarkerLength: 2\n", "t.yaml"); })
                .find("t.yaml: markerLength (line 4): unknown key"), std::string::npos);
  EXPECT_NE(InputErrorOf([] { ParseTarget("target_type: aruco_markers\ndictionary: D\nmarker_length: big\n", "t.yaml"); })
                .find("t.yaml: marker_length (line 3): wrong type"), std::string::npos);
}

// Issue 20: a ChArUco target with `rows: 100000` ran past any time limit (a board of 250000
// markers built and searched for in every image). Counts along a side are at most 100.
TEST(Target, AbsurdBoardSizesAreNamed) {
  const std::string charuco =
      "target_type: charuco\ndictionary: DICT_6X6_250\nsquare_length: 0.04\nmarker_length: 0.02\n";
  EXPECT_NE(InputErrorOf([&] {
              ParseTarget(charuco + "rows: 100000\ncols: 5\n", "c.yaml");
            }).find("c.yaml: rows: must be an integer in [2, 100]"),
            std::string::npos);
  EXPECT_NE(InputErrorOf([&] {
              ParseTarget(charuco + "rows: 5\ncols: 0\n", "c.yaml");
            }).find("c.yaml: cols: must be an integer in [2, 100]"),
            std::string::npos);
  // A ChArUco board of one row reached OpenCV's CV_Assert(squaresX > 1 && squaresY > 1): exit 1.
  EXPECT_NE(InputErrorOf([&] {
              ParseTarget(charuco + "rows: 1\ncols: 5\n", "c.yaml");
            }).find("c.yaml: rows: must be an integer in [2, 100]"),
            std::string::npos);
  EXPECT_NE(InputErrorOf([] {
              ParseTarget(
                  "target_type: aprilgrid\ntagCols: 6\ntagRows: 1000\ntagSize: 0.088\ntagSpacing: 0.3\n",
                  "april.yaml");
            }).find("april.yaml: tagRows: must be an integer in [1, 100]"),
            std::string::npos);
  EXPECT_EQ(ParseTarget(charuco + "rows: 100\ncols: 100\n", "c.yaml").rows, 100);
}

TEST(Pcd, ReadsRealPclCloudsAndRoundTrips) {
  const PcdCloud milk = ReadPcd(test::DatasetsDir() / "pcd" / "milk.pcd");
  EXPECT_EQ(milk.points.size(), 13704u);
  EXPECT_FALSE(milk.organized());
  const PcdCloud table = ReadPcd(test::DatasetsDir() / "pcd" / "table_scene_mug_stereo_textured.pcd");
  EXPECT_EQ(table.width, 640);
  EXPECT_EQ(table.height, 480);
  size_t finite = 0;
  double zmin = 1e9, zmax = -1e9;
  for (const auto& p : table.points)
    if (p.allFinite()) {
      ++finite;
      zmin = std::min<double>(zmin, p.z());
      zmax = std::max<double>(zmax, p.z());
    }
  EXPECT_GT(finite, 100000u);
  EXPECT_GT(zmin, 0.3);  // a stereo camera sees a table between about half a metre and 2 m
  EXPECT_LT(zmax, 3.0);
  const fs::path out = test::ScratchDir() / "milk_copy.pcd";
  WritePcd(out, milk.points);
  const PcdCloud back = ReadPcd(out);
  ASSERT_EQ(back.points.size(), milk.points.size());
  EXPECT_EQ(back.points[100], milk.points[100]);
  std::ofstream(out.parent_path() / "bad.pcd") << "VERSION 0.7\nFIELDS x\nnonsense\n";
  EXPECT_NE(InputErrorOf([&] { ReadPcd(out.parent_path() / "bad.pcd"); }).find("bad.pcd"), std::string::npos);
}

// Issue 20: `--config /dev/zero` read the whole endless "file" into memory. Text and YAML files
// are read up to kMaxTextFileBytes and refused, naming the file, beyond it.
TEST(TextFile, EndlessOrHugeFilesAreRefusedNamingThem) {
  EXPECT_NE(InputErrorOf([] { ReadTextFile("/dev/zero"); }).find("/dev/zero: larger than 16 MiB"),
            std::string::npos);
  EXPECT_NE(InputErrorOf([] { LoadYamlFile("/dev/zero"); }).find("/dev/zero: larger than 16 MiB"),
            std::string::npos);
  const fs::path big = test::ScratchDir() / "big.yaml";
  std::ofstream(big) << "a: " << std::string(kMaxTextFileBytes, 'x') << "\n";
  EXPECT_NE(InputErrorOf([&] { LoadYamlFile(big); }).find("big.yaml"), std::string::npos);
  // Up to the cap a file is read whole.
  fs::resize_file(big, kMaxTextFileBytes);
  EXPECT_EQ(ReadTextFile(big).size(), kMaxTextFileBytes);
}

TEST(OutputDir, NothingHalfWrittenOnFailureAndReplaceOnCommit) {
  const fs::path root = test::ScratchDir();
  const fs::path out = root / "OUT";
  {
    OutputDir dir(out);
    WriteTextFile(dir.path() / "a.txt", "partial");
    // an exception would unwind here: no Commit()
  }
  EXPECT_FALSE(fs::exists(out));
  EXPECT_TRUE(fs::is_empty(root));
  {
    OutputDir dir(out);
    WriteTextFile(dir.path() / "a.txt", "first");
    dir.Commit();
  }
  {
    OutputDir dir(out);
    WriteTextFile(dir.path() / "b.txt", "second");
    dir.Commit();
  }
  EXPECT_FALSE(fs::exists(out / "a.txt"));
  EXPECT_EQ(ReadTextFile(out / "b.txt"), "second");
  size_t entries = 0;
  for (auto it = fs::directory_iterator(root); it != fs::directory_iterator(); ++it) ++entries;
  EXPECT_EQ(entries, 1u);  // no temporaries left beside it
}

TEST(OutputDir, NeverReplacesWhatItDidNotWrite) {
  const fs::path root = test::ScratchDir();
  const fs::path log = root / "log", out = root / "OUT";
  fs::create_directories(log);
  std::ofstream(log / "rig.yaml") << "sensors: {}\n";
  OutputOptions o;
  o.tool = "fusion-test";
  o.inputs = {{"--log", log}};
  // The input itself, inside it, around it, through another spelling or a link: refused.
  fs::create_directory_symlink(log, root / "link");
  for (const fs::path& bad : {log, log / "x", root, fs::path(log.string() + "/"), root / "link", root / "link" / "y"}) {
    const std::string why = InputErrorOf([&] { OutputDir d(bad, o); });
    EXPECT_NE(why.find("--out"), std::string::npos) << bad;
    EXPECT_NE(why.find("input --log"), std::string::npos) << why;
  }
  o.overwrite = true;  // never overrides an input
  EXPECT_NE(InputErrorOf([&] { OutputDir d(log, o); }).find("is the input"), std::string::npos);
  o.overwrite = false;
  EXPECT_EQ(ReadTextFile(log / "rig.yaml"), "sensors: {}\n");
  // A user's folder is kept; --overwrite replaces it.
  fs::create_directories(out);
  std::ofstream(out / "thesis.txt") << "mine";
  EXPECT_NE(InputErrorOf([&] { OutputDir d(out, o); }).find("thesis.txt"), std::string::npos);
  EXPECT_TRUE(fs::exists(out / "thesis.txt"));
  o.overwrite = true;
  {
    OutputDir d(out, o);
    WriteTextFile(d.path() / "a.txt", "a");
    d.Commit();
  }
  o.overwrite = false;
  EXPECT_FALSE(fs::exists(out / "thesis.txt"));
  EXPECT_TRUE(fs::exists(out / kOutputMarker));
  {  // its own output: replaced
    OutputDir d(out, o);
    WriteTextFile(d.path() / "sub" / "b.txt", "b");
    d.Commit();
  }
  EXPECT_FALSE(fs::exists(out / "a.txt"));
  // Another tool's output is not this tool's.
  OutputOptions other = o;
  other.tool = "fusion-other";
  EXPECT_NE(InputErrorOf([&] { OutputDir d(out, other); }).find("output of fusion-test"), std::string::npos);
  // A file added to it, or a link, makes it foreign.
  std::ofstream(out / "sub" / "notes.txt") << "x";
  EXPECT_NE(InputErrorOf([&] { OutputDir d(out, o); }).find("sub/notes.txt"), std::string::npos);
  fs::remove(out / "sub" / "notes.txt");
  fs::create_symlink(log / "rig.yaml", out / "rig.yaml");
  EXPECT_NE(InputErrorOf([&] { OutputDir d(out, o); }).find("rig.yaml"), std::string::npos);
  fs::remove(out / "rig.yaml");
  // A folder that appears while the tool runs is checked again at Commit().
  const fs::path late = root / "late";
  {
    OutputDir d(late, o);
    fs::create_directories(late);
    std::ofstream(late / "x.txt") << "x";
    EXPECT_NE(InputErrorOf([&] { d.Commit(); }).find("x.txt"), std::string::npos);
  }
  EXPECT_TRUE(fs::exists(late / "x.txt"));
  // Sibling outputs stay apart; an existing file is no folder to write into.
  o.siblings = {{"--truth", out / "truth"}};
  EXPECT_NE(InputErrorOf([&] { OutputDir d(out, o); }).find("--truth"), std::string::npos);
  o.siblings.clear();
  EXPECT_NE(InputErrorOf([&] { OutputDir d(log / "rig.yaml", OutputOptions{}); }).find("not a folder"), std::string::npos);
  // Output files: replaced only with overwrite.
  std::ofstream(root / "result.bag") << "bag";
  EXPECT_NE(InputErrorOf([&] { CheckOutputFile(root / "result.bag", o); }).find("--overwrite"), std::string::npos);
  o.overwrite = true;
  CheckOutputFile(root / "result.bag", o);
  EXPECT_NE(InputErrorOf([&] { CheckOutputFile(log / "rig.yaml", o); }).find("inside the input"), std::string::npos);
}

TEST(LogDir, OpensAndListsStreamsOfAType) {
  const fs::path root = test::ScratchDir() / "log";
  fs::create_directories(root / "laser");
  std::ofstream(root / "rig.yaml") << "sensors:\n  laser: {type: scan}\n  laser2: {type: scan}\n  pose: {type: pose}\n";
  std::ofstream(root / "laser" / "data.csv") << "#timestamp [ns],angle_min [rad],angle_increment [rad],range_min [m],range_max [m],r_0\n";
  const LogDir log = LogDir::Open(root);
  EXPECT_EQ(log.Streams(StreamType::kScan), std::vector<std::string>{"laser"});
  EXPECT_FALSE(log.MapYaml().has_value());
  EXPECT_NE(InputErrorOf([&] { LogDir::Open(root / "nope"); }).find("log directory is missing"), std::string::npos);
}

TEST(CalibrationFile, ReadsTheContractShape) {
  const fs::path p = test::ScratchDir() / "calibration.yaml";
  std::ofstream(p) << "reference: ref\ncameras:\n"
                      "  cam_left:  {T_ref_cam: [1,0,0,0.1, 0,1,0,0, 0,0,1,0, 0,0,0,1], rms_px: 0.21, views: 12}\n"
                      "  cam_right: {T_ref_cam: [0,-1,0,0, 1,0,0,0.2, 0,0,1,0, 0,0,0,1], rms_px: 0.19, views: 12}\n"
                      "pairs:\n  - {from: cam_left, to: cam_right, T_to_from: [0,1,0,-0.2, -1,0,0,-0.1, 0,0,1,0, 0,0,0,1]}\n";
  const CalibrationFile c = ReadCalibrationFile(p);
  EXPECT_EQ(c.reference, "ref");
  ASSERT_EQ(c.T_ref_cam.size(), 2u);
  ASSERT_EQ(c.pairs.size(), 1u);
  // The pair is consistent with the two poses: T_right_left = inv(T_ref_right) * T_ref_left.
  const Isometry3 expected = c.T_ref_cam.at("cam_right").inverse() * c.T_ref_cam.at("cam_left");
  EXPECT_NEAR((c.pairs[0].T_to_from.matrix() - expected.matrix()).norm(), 0.0, 1e-12);
  std::ofstream(p) << "reference: ref\ncameras:\n  cam_left: {T_ref_cam: [1, 2]}\n";
  EXPECT_NE(InputErrorOf([&] { ReadCalibrationFile(p); }).find("cameras.cam_left.T_ref_cam: expected 16 numbers"),
            std::string::npos);
}

// Issue 18: a pose flag's THETA is radians; a number beyond 2 pi is degrees written as radians.
TEST(PoseArg, ThetaInRadiansAndDegreesRefusedWithTheirRadians) {
  const PoseArg g = ParsePoseArg("10,-5,1.5708", "--goal", true);
  EXPECT_EQ(g.x_m, 10.0);
  EXPECT_EQ(g.y_m, -5.0);
  EXPECT_EQ(g.theta_rad, 1.5708);
  EXPECT_TRUE(g.has_theta);
  EXPECT_FALSE(ParsePoseArg("1,2", "--goal", true).has_theta);
  EXPECT_EQ(ParsePoseArg("0,0,-6.2831", "--start", true).theta_rad, -6.2831);  // -2 pi is still radians
  EXPECT_EQ(InputErrorOf([] { ParsePoseArg("10,5,90", "--goal", true); }),
            "--goal: '10,5,90': THETA 90 is beyond 2 pi: THETA is in radians (90 degrees is 1.5708)");
  EXPECT_EQ(InputErrorOf([] { ParsePoseArg("10,5,-180", "--goal", true); }),
            "--goal: '10,5,-180': THETA -180 is beyond 2 pi: THETA is in radians (-180 degrees is -3.1416)");
  EXPECT_EQ(InputErrorOf([] { ParsePoseArg("10,5,0", "--goal", false); }),
            "--goal: '10,5,0' is not X,Y (metres)");
  EXPECT_EQ(InputErrorOf([] { ParsePoseArg("10,x", "--goal", true); }),
            "--goal: '10,x' is not X,Y or X,Y,THETA (metres, radians)");
  EXPECT_EQ(InputErrorOf([] { ParsePoseArg("inf,0", "--goal", true); }),
            "--goal: 'inf,0': the numbers must be finite");
}

// Figures over images (issue 18): with SetYDown the image's first row is at the top (y_lo), its
// pixel (u, v) at data (u, v); without it the first row is at y_hi.
TEST(Plot, AnImageLandsWhereItsDataCoordinatesSay) {
  cv::Mat img(2, 4, CV_8UC3, cv::Scalar(0, 0, 0));
  img.at<cv::Vec3b>(0, 3) = cv::Vec3b(0, 0, 255);  // top-right pixel red
  for (const bool down : {true, false}) {
    Plot plot(500, 300, -0.5, 3.5, -0.5, 1.5, true);
    plot.SetYDown(down);
    plot.Axes("u [px]", "v [px]", "");
    plot.Image(img, -0.5, 3.5, -0.5, 1.5);
    // The red pixel's centre: data (3, 0) when y grows down, (3, 1) when up (row 0 at y_hi).
    const cv::Point2d red = plot.Px(3.0, down ? 0.0 : 1.0), black = plot.Px(0.0, down ? 0.0 : 1.0);
    EXPECT_EQ(plot.image().at<cv::Vec3b>(cv::Point(red)), cv::Vec3b(0, 0, 255)) << "down " << down;
    EXPECT_EQ(plot.image().at<cv::Vec3b>(cv::Point(black)), cv::Vec3b(0, 0, 0)) << "down " << down;
    EXPECT_EQ(plot.Px(0.0, 0.0).y < plot.Px(0.0, 1.0).y, down) << "y = 0 above y = 1 only when y grows down";
  }
}

}  // namespace
}  // namespace fusion::io
