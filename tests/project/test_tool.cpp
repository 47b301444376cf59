// fusion-project end to end: the built tool on logs written here (analytic scenes), its outputs
// checked against the scene, and every bad input of the contract (exit 2, a message naming the
// file / line / key, no OUT left behind).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <opencv2/core.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <tuple>

#include "analytic_scene.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/log.hpp"
#include "fusion/io/pcd.hpp"
#include "fusion/io/streams.hpp"
#include "fusion/pipeline/robot_pipeline.hpp"

namespace fs = std::filesystem;

namespace fusion {
namespace {

constexpr double kBeamTolM = 0.01;   // camera_scan vs the truth of the scene
constexpr TimeNs kMs = 1000000;

const fs::path kTool = fs::path(FUSION_BINARY_DIR) / "bin" / "fusion-project";

struct RunResult {
  int code = -1;
  std::string err, out;
};

RunResult RunTool(const std::string& args, const fs::path& dir) {
  const fs::path err = dir / "stderr.txt", out = dir / "stdout.txt";
  const std::string cmd = kTool.string() + " " + args + " >" + out.string() + " 2>" + err.string();
  const int status = std::system(cmd.c_str());
  RunResult r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.err = io::ReadTextFile(err);
  r.out = io::ReadTextFile(out);
  return r;
}

class ToolTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fs::temp_directory_path() / ("fusion_project_tool_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
    // Depth at 30 Hz from t = 1 s, laser at 40 Hz from t = 1.010 s; the left camera's stream is
    // missing one frame in the middle (t = 1.0667 s): scans around it must use older ones, or
    // none when older than --max-age.
    std::vector<TimeNs> depth_t, scan_t;
    for (int i = 0; i < 4; ++i) depth_t.push_back(1000 * kMs + i * 33333333);
    for (int i = 0; i < 5; ++i) scan_t.push_back(1010 * kMs + i * 25 * kMs);
    test::WriteAnalyticLog(root_ / "log", test::TestRoom(), test::PaperRig(), depth_t, scan_t);
    test::WriteAnalyticLog(root_ / "log_noscan", test::TestRoom(), test::PaperRig(), depth_t, {});
    // Bad inputs are tested on a small copy (quarter resolution) to keep the suite fast.
    test::WriteAnalyticLog(root_ / "log_small", test::TestRoom(), test::PaperRig(40.0, 15.0, 212, 120), depth_t,
                           scan_t);
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }

  fs::path Fresh(const std::string& name) {
    const fs::path p = root_ / name;
    fs::remove_all(p);
    return p;
  }
  // A copy of the good log to break.
  fs::path CopyLog(const std::string& name) {
    const fs::path p = Fresh(name);
    fs::copy(root_ / "log_small", p, fs::copy_options::recursive);
    return p;
  }

  static fs::path root_;
};
fs::path ToolTest::root_;

TEST_F(ToolTest, WritesCameraAndFusedScansOnTheLaserGrid) {
  const fs::path out = Fresh("out_ok");
  const RunResult r = RunTool("--log " + (root_ / "log").string() + " --out " + out.string() + " --clouds --voxel 0.05 --points", root_);
  ASSERT_EQ(r.code, 0) << r.err;
  const io::LogDir log = io::LogDir::Open(out);
  ASSERT_TRUE(log.rig.sensors.count("camera_scan"));
  ASSERT_TRUE(log.rig.sensors.count("fused_scan"));
  EXPECT_EQ(log.rig.Sensor("camera_scan").type, io::StreamType::kScan);
  EXPECT_TRUE(log.rig.Tree().Find("laser", "camera_scan")->isApprox(Isometry3::Identity()));
  const auto cam = io::ReadScanStream(out / "camera_scan");
  const auto fused = io::ReadScanStream(out / "fused_scan");
  const auto laser = io::ReadScanStream(root_ / "log" / "laser");
  ASSERT_EQ(cam.size(), laser.size());
  ASSERT_EQ(fused.size(), laser.size());
  const auto scene = test::TestRoom();
  const Isometry3 T_base_laser = log.rig.Tree().T("base_link", "laser");
  for (size_t s = 0; s < cam.size(); ++s) {
    EXPECT_EQ(cam[s].t_ns, laser[s].t_ns);
    EXPECT_EQ(cam[s].angle_min_rad, laser[s].angle_min_rad);
    EXPECT_EQ(cam[s].angle_increment_rad, laser[s].angle_increment_rad);
    ASSERT_EQ(cam[s].ranges_m.size(), laser[s].ranges_m.size());
    int table_beams = 0;
    for (size_t i = 0; i < cam[s].ranges_m.size(); ++i) {
      const float c = cam[s].IsReturn(i) ? cam[s].ranges_m[i] : INFINITY;
      const float l = laser[s].IsReturn(i) ? laser[s].ranges_m[i] : INFINITY;
      const float f = fused[s].IsReturn(i) ? fused[s].ranges_m[i] : INFINITY;
      EXPECT_EQ(f, std::min(c, l)) << "scan " << s << " beam " << i;
      int box = -1;
      const double truth = test::PlanarTruth(scene, T_base_laser, cam[s].Angle(i), 0.05, 1.2, &box);
      if (box == 3 && std::isfinite(c) && std::abs(c - truth) < kBeamTolM && c < l - 0.5) ++table_beams;
    }
    // The table top above the LiDAR plane: in camera_scan and fused_scan, not in the laser.
    EXPECT_GT(table_beams, 20) << "scan " << s;
  }
  // Clouds: one PCD per scan in the laser frame, downsampled to 5 cm voxels; points as CSV.
  const auto clouds = io::ReadImageStream(out / "camera_cloud");
  ASSERT_EQ(clouds.size(), cam.size());
  const io::PcdCloud pcd = io::ReadPcd(out / "camera_cloud" / "data" / clouds[0].filename);
  EXPECT_GT(pcd.points.size(), 1000u);
  for (const auto& p : pcd.points) {
    const Vec3 p_base = T_base_laser * p.cast<double>();
    EXPECT_GT(p_base.z(), 0.05 - 0.05);  // voxel centroids of in-band points
    EXPECT_LT(p_base.z(), 1.2 + 0.05);
  }
  const auto points = io::ReadImageStream(out / "camera_points");
  ASSERT_EQ(points.size(), cam.size());
  const std::string csv = io::ReadTextFile(out / "camera_points" / "data" / points[0].filename);
  EXPECT_EQ(csv.rfind("#x [m],y [m]\n", 0), 0u);
  EXPECT_GT(std::count(csv.begin(), csv.end(), '\n'), 10000);
}

TEST_F(ToolTest, WithoutAScanStreamEmitsAtEachDepthFrameOnAQuarterDegreeGrid) {
  const fs::path out = Fresh("out_noscan");
  const RunResult r = RunTool("--log " + (root_ / "log_noscan").string() + " --out " + out.string() + " --quiet", root_);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_TRUE(r.out.empty());
  const auto cam = io::ReadScanStream(out / "camera_scan");
  const auto depth = io::ReadImageStream(root_ / "log_noscan" / "cam_left");
  ASSERT_EQ(cam.size(), depth.size());
  for (size_t s = 0; s < cam.size(); ++s) {
    EXPECT_EQ(cam[s].t_ns, depth[s].t_ns);
    EXPECT_NEAR(cam[s].angle_increment_rad, DegToRad(0.25), 1e-12);
    // Two cameras yawed +-40 deg with 87 deg HFOV: about 167 deg in all.
    const double span = RadToDeg(cam[s].angle_increment_rad * (cam[s].ranges_m.size() - 1));
    EXPECT_GT(span, 160.0);
    EXPECT_LT(span, 185.0);  // tilted 15 deg up, the top corners reach wider
  }
}

TEST_F(ToolTest, MissingAndLateFramesAreSkipped) {
  const fs::path log = Fresh("log_gap");
  fs::copy(root_ / "log", log, fs::copy_options::recursive);
  // Drop the right camera's frames after the first: scans later than --max-age after it get
  // only the left camera.
  {
    auto frames = io::ReadImageStream(log / "cam_right");
    frames.resize(1);
    io::WriteImageStream(log / "cam_right", frames);
  }
  const fs::path out = Fresh("out_gap");
  const RunResult r = RunTool("--log " + log.string() + " --out " + out.string() + " --max-age 0.05", root_);
  ASSERT_EQ(r.code, 0) << r.err;
  const auto cam = io::ReadScanStream(out / "camera_scan");
  ASSERT_EQ(cam.size(), 5u);
  const auto scene = test::TestRoom();
  auto low_box_beams = [&](const io::ScanRecord& s) {  // the low box is seen by cam_right only
    int n = 0;
    for (size_t i = 0; i < s.ranges_m.size(); ++i) {
      int box = -1;
      const double truth = test::PlanarTruth(scene, IsometryFromXyzRpy(Vec3(0.12, 0, 0.3), Vec3::Zero()), s.Angle(i),
                                             0.05, 1.2, &box);
      if (box == 4 && s.IsReturn(i) && std::abs(s.ranges_m[i] - truth) < kBeamTolM) ++n;
    }
    return n;
  };
  EXPECT_GT(low_box_beams(cam[0]), 20);  // t = 1.010: right frame of t = 1.000 is 10 ms old
  EXPECT_EQ(low_box_beams(cam[4]), 0);   // t = 1.110: it is 110 ms old > 50 ms
  EXPECT_NE(r.out.find("missing or older than --max-age"), std::string::npos);
}

// Issue 14: the rows are the robot's own. An independent driver here feeds every depth frame
// and scan of a log, in time order (a frame of a scan's instant before it), to a full
// RobotPipeline (costmap, tracker) and compares its OnScan rows with the tool's, byte for byte.
// The log has scans before any frame (no camera: range_max 0, nothing measured), scans at a
// frame's own instant (that frame is taken), and a camera silent for longer than --max-age.
TEST_F(ToolTest, RowsAreTheRobotPipelinesOnScanRowsByteForByte) {
  const fs::path log_dir = Fresh("log_pipeline");
  std::vector<TimeNs> depth_t, scan_t;
  for (int i = 0; i < 6; ++i) depth_t.push_back(1000 * kMs + i * 33333333);
  for (int i = 0; i < 10; ++i) scan_t.push_back(950 * kMs + i * 25 * kMs);  // 1.000 s: a frame's instant
  test::WriteAnalyticLog(log_dir, test::TestRoom(), test::PaperRig(40.0, 15.0, 212, 120), depth_t, scan_t);
  {
    auto frames = io::ReadImageStream(log_dir / "cam_right");  // silent from 1.033 s to 1.133 s
    frames.erase(frames.begin() + 1, frames.begin() + 4);
    io::WriteImageStream(log_dir / "cam_right", frames);
  }
  const fs::path out = Fresh("out_pipeline");
  const RunResult r =
      RunTool("--log " + log_dir.string() + " --out " + out.string() + " --max-age 0.05 --quiet", root_);
  ASSERT_EQ(r.code, 0) << r.err;

  const io::LogDir log = io::LogDir::Open(log_dir);
  const TransformTree tree = log.rig.Tree();
  pipeline::PipelineOptions o;
  o.max_age_s = 0.05;
  o.background_replan = false;
  pipeline::RobotPipeline robot(o);
  const Isometry3 T_base_laser = tree.T("base_link", "laser");
  struct Event {
    TimeNs t;
    int kind;  // 0 depth, 1 scan
    size_t stream, index;
  };
  std::vector<Event> events;
  const std::vector<std::string> cameras = {"cam_left", "cam_right"};
  std::vector<std::vector<io::ImageRecord>> frames;
  for (size_t c = 0; c < cameras.size(); ++c) {
    const io::SensorSpec& spec = log.rig.Sensor(cameras[c]);
    ASSERT_EQ(robot.AddCamera(cameras[c], *spec.camera, spec.depth_scale, tree.T("base_link", cameras[c]),
                              T_base_laser),
              c);
    frames.push_back(io::ReadImageStream(log_dir / cameras[c]));
    for (size_t i = 0; i < frames[c].size(); ++i) events.push_back({frames[c][i].t_ns, 0, c, i});
  }
  const auto scans = io::ReadScanStream(log_dir / "laser");
  for (size_t i = 0; i < scans.size(); ++i) events.push_back({scans[i].t_ns, 1, 0, i});
  std::stable_sort(events.begin(), events.end(), [](const Event& a, const Event& b) {
    return std::tie(a.t, a.kind) < std::tie(b.t, b.kind);
  });
  const fs::path ref = Fresh("ref_pipeline");
  io::StreamCsvWriter camera_csv(ref / "camera_scan", io::kScanHeader),
      fused_csv(ref / "fused_scan", io::kScanHeader);
  int without_camera = 0, one_camera = 0, same_instant = 0;
  for (const Event& e : events) {
    if (e.kind == 0) {
      robot.AddDepth(e.stream, e.t,
                     io::ReadDepthImage(log.ImagePath(cameras[e.stream], frames[e.stream][e.index].filename)),
                     Pose2{});
      continue;
    }
    const pipeline::ScanTick tick =
        robot.OnScan(scans[e.index], T_base_laser, Pose2{}, plan::Velocity{}, false);
    camera_csv.Write(tick.camera_scan);
    fused_csv.Write(tick.fused_scan);
    without_camera += tick.cameras_used == 0;
    one_camera += tick.cameras_used == 1;
    for (const auto& f : tick.frames) same_instant += f.t_ns == e.t;
  }
  camera_csv.Close();
  fused_csv.Close();
  EXPECT_EQ(without_camera, 2);  // 0.950 and 0.975 s: before the first frame
  EXPECT_GE(one_camera, 2);      // cam_right older than 50 ms
  EXPECT_EQ(same_instant, 2);    // 1.000 s: both cameras' first frames
  for (const char* stream : {"camera_scan", "fused_scan"}) {
    std::istringstream tool(io::ReadTextFile(out / stream / "data.csv")),
        robot(io::ReadTextFile(ref / stream / "data.csv"));
    std::string a, b;
    int line = 1;
    for (; std::getline(robot, b); ++line) {
      ASSERT_TRUE(std::getline(tool, a)) << stream << ": the tool's rows end at line " << line;
      ASSERT_EQ(a, b) << stream << " line " << line
                      << " differs (tool, then OnScan; first 120 characters): " << a.substr(0, 120) << " | "
                      << b.substr(0, 120);
    }
    EXPECT_FALSE(std::getline(tool, a)) << stream << ": the tool has more rows than " << line - 2;
  }
}

// --config: the robot's options file (pipeline::ReadRobotConfig) sets the projection and the
// frame age; a flag given overrides its key; a wrong key or a rule broken between file and flag
// is exit 2 naming the file's key and the flag, nothing written.
TEST_F(ToolTest, ConfigFileSetsTheProjectionAndTheFlagsGivenOverrideIt) {
  const fs::path log = root_ / "log_small";
  const fs::path config = root_ / "robot.yaml";
  io::WriteTextFile(config, "projection:\n  min_height_m: 0.3\npipeline:\n  max_age_s: 0.02\n");
  auto rows = [&](const std::string& name, const std::string& flags) {
    const fs::path out = Fresh(name);
    const RunResult r =
        RunTool("--log " + log.string() + " --out " + out.string() + " --quiet " + flags, root_);
    EXPECT_EQ(r.code, 0) << name << ": " << r.err;
    return io::ReadTextFile(out / "camera_scan" / "data.csv");
  };
  const std::string by_flags = rows("cfg_flags", "--min-height 0.3 --max-age 0.02");
  const std::string defaults = rows("cfg_defaults", "");
  ASSERT_NE(by_flags, defaults);  // the low box (0 - 0.15 m) and the frames older than 20 ms are gone
  EXPECT_EQ(rows("cfg_file", "--config " + config.string()), by_flags);
  EXPECT_EQ(rows("cfg_file_flags", "--config " + config.string() + " --min-height 0.05 --max-age 0.1"),
            defaults);

  const fs::path out = Fresh("cfg_bad");
  RunResult r = RunTool("--log " + log.string() + " --out " + out.string() + " --config " + config.string() +
                            " --max-height 0.2",
                        root_);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find(config.string() + ": projection.min_height_m (0.3) must be below --max-height (0.2)"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(out));
  io::WriteTextFile(config, "projection:\n  min_hieght_m: 0.3\n");
  r = RunTool("--log " + log.string() + " --out " + out.string() + " --config " + config.string(), root_);
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find(config.string() + ": projection.min_hieght_m"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

// A LiDAR-only log (issue 17 item 2) is valid input: nothing to project (exit 3 naming --costmap),
// and with --costmap its costmap from the laser alone, without camera_scan / fused_scan.
TEST_F(ToolTest, LogWithoutDepthIsExitThreeAndGetsItsCostmapWithCostmap) {
  const fs::path log = Fresh("log_no_depth");
  fs::copy(root_ / "log", log, fs::copy_options::recursive);
  fs::remove_all(log / "cam_left");
  fs::remove_all(log / "cam_right");
  const fs::path out = Fresh("out_no_depth");
  RunResult r = RunTool("--log " + log.string() + " --out " + out.string(), root_);
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(r.err.find("no depth stream"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--costmap"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
  r = RunTool("--log " + log.string() + " --out " + out.string() + " --stationary", root_);
  EXPECT_EQ(r.code, 2) << r.err;  // --stationary describes a replay: it needs --costmap or --tracks
  EXPECT_NE(r.err.find("--stationary"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

// Several lasers (issue 17 item 3): the cameras onto the rig's first scan stream, the costmap
// from every laser at its own mount; a laser whose mount the rig lacks is named (exit 2).
TEST_F(ToolTest, SeveralLasersProjectOntoTheFirstAndAllFeedTheCostmap) {
  const fs::path log = CopyLog("log_two_lasers");
  // A rear laser (its own returns do not matter here) and the robot standing at the origin.
  std::vector<io::ScanRecord> rear = io::ReadScanStream(log / "laser");
  for (auto& s : rear) std::fill(s.ranges_m.begin(), s.ranges_m.end(), 2.0f);
  io::WriteScanStream(log / "laser_rear", rear);
  std::vector<io::PoseRecord> poses;
  for (const auto& s : rear) poses.push_back({s.t_ns, Pose2{}});
  io::WritePoseStream(log / "pose", poses);
  io::Rig rig = io::ReadRig(log / "rig.yaml");
  for (const char* name : {"laser_rear", "pose"}) {
    io::SensorSpec spec;
    spec.name = name;
    spec.type = std::string(name) == "pose" ? io::StreamType::kPose : io::StreamType::kScan;
    rig.sensors[name] = spec;
  }
  const io::Rig without_mount = rig;
  rig.SetTransform("base_link", "laser_rear", IsometryFromXyzRpy(Vec3(-0.2, 0, 0.3), Vec3(0, 0, kPi)));
  io::WriteRig(log / "rig.yaml", rig);

  const fs::path out = Fresh("out_two_lasers");
  RunResult r = RunTool("--log " + log.string() + " --out " + out.string() + " --costmap", root_);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("into the grid of 'laser' (the first of 2 lasers"), std::string::npos) << r.out;
  const auto laser = io::ReadScanStream(log / "laser");
  const auto cam = io::ReadScanStream(out / "camera_scan");
  ASSERT_EQ(cam.size(), laser.size());
  EXPECT_EQ(cam[0].angle_min_rad, laser[0].angle_min_rad);
  const std::string summary = io::ReadTextFile(out / "costmap" / "final" / "summary.json");
  EXPECT_NE(summary.find("\"scan_streams\": [\"laser\", \"laser_rear\"]"), std::string::npos) << summary;
  EXPECT_NE(summary.find("\"scans\": " + std::to_string(2 * laser.size()) + ","), std::string::npos)
      << summary;

  io::WriteRig(log / "rig.yaml", without_mount);
  const fs::path out2 = Fresh("out_two_lasers_no_mount");
  r = RunTool("--log " + log.string() + " --out " + out2.string() + " --costmap", root_);
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("'laser_rear'"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out2));
}

// Issue 18 item 4: a camera whose rig entry reads its millimetre images with depth_scale 1 (every
// depth beyond --range-max) contributes nothing: the summary counts each camera, and a warning names
// the camera, the depth its images read as and the scale they want. The other camera is unaffected.
TEST_F(ToolTest, ADepthScaleOfOneIsNamedWithPerCameraCounts) {
  const fs::path log = CopyLog("log_depth_scale_1");
  io::Rig rig = io::ReadRig(log / "rig.yaml");
  rig.sensors.at("cam_right").depth_scale = 1.0;
  io::WriteRig(log / "rig.yaml", rig);
  const fs::path out = Fresh("out_depth_scale_1");
  const RunResult r = RunTool("--log " + log.string() + " --out " + out.string(), root_);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("fusion-project:   cam_right: 5 frames used, pixels accepted 0 of 0 valid (-)"),
            std::string::npos)
      << r.out;
  const auto left = r.out.find("fusion-project:   cam_left: 5 frames used, pixels accepted ");
  ASSERT_NE(left, std::string::npos) << r.out;
  EXPECT_GT(std::stol(r.out.substr(left + 59)), 1000) << r.out;
  EXPECT_NE(r.err.find("warning: cam_right contributed no point to camera_scan (5 frames): no depth within "
                       "--range-min 0.2 .. --range-max 6 m; its images read as a median depth of "),
            std::string::npos)
      << r.err;
  EXPECT_NE(
      r.err.find("m with depth_scale 1 (" + (log / "rig.yaml").string() +
                 ": sensors.cam_right.depth_scale; 16-bit millimetre images, as the D435's, want 0.001)"),
      std::string::npos)
      << r.err;
  EXPECT_EQ(r.err.find("cam_left"), std::string::npos) << r.err;
  // The same log as written: no warning, both cameras count points.
  const RunResult ok =
      RunTool("--log " + (root_ / "log_small").string() + " --out " + Fresh("out_scale_ok").string(), root_);
  ASSERT_EQ(ok.code, 0) << ok.err;
  EXPECT_EQ(ok.err.find("warning"), std::string::npos) << ok.err;
}

// The other reasons a camera contributes nothing: every pixel outside the height band (a band no
// obstacle of the room reaches), and frames all newer than every scan (its clock 0.2 s late: the
// spans still meet within --max-age, so it is not another clock).
TEST_F(ToolTest, ACameraThatContributesNothingIsNamedWithTheReason) {
  RunResult r = RunTool("--log " + (root_ / "log_small").string() + " --out " + Fresh("out_band").string() +
                            " --min-height 2.5 --max-height 3",
                        root_);
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* cam : {"cam_left", "cam_right"})
    EXPECT_NE(
        r.err.find(std::string("warning: ") + cam + " contributed no point to camera_scan (5 frames): all "),
        std::string::npos)
        << r.err;
  EXPECT_NE(r.err.find("pixels with depth are outside the height band --min-height 2.5 .. --max-height 3 m"),
            std::string::npos)
      << r.err;

  const fs::path log = CopyLog("log_late_camera");
  auto frames = io::ReadImageStream(log / "cam_right");
  for (auto& f : frames) f.t_ns += 200 * kMs;
  io::WriteImageStream(log / "cam_right", frames);
  r = RunTool("--log " + log.string() + " --out " + Fresh("out_late_camera").string(), root_);
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(
      r.err.find("warning: cam_right contributed nothing: none of its 4 frames is within --max-age before a "
                 "scan"),
      std::string::npos)
      << r.err;
  EXPECT_EQ(r.err.find("cam_left"), std::string::npos) << r.err;
}

// Issue 18 item 4: a laser and a camera whose time spans do not meet (another clock) are exit 3
// saying so, not "0 of 0 pixels" and exit 0.
TEST_F(ToolTest, StreamsThatShareNoTimeAreExitThreeSayingSo) {
  const fs::path log = CopyLog("log_apart");
  auto scans = io::ReadScanStream(log / "laser");
  for (auto& s : scans) s.t_ns += 1000 * kNsPerSecond;
  io::WriteScanStream(log / "laser", scans);
  const fs::path out = Fresh("out_apart");
  const RunResult r =
      RunTool("--log " + log.string() + " --out " + out.string() + " --cameras cam_left", root_);
  EXPECT_EQ(r.code, 3) << r.err;
  EXPECT_NE(
      r.err.find("the streams share no time: laser from 1001.010 s to 1001.110 s, cam_left from 1.000 s to "
                 "1.100 s"),
      std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(out));
}

// Issue 18 item 6: the figures of one instant and the layers side by side. The instant is the scan
// where the cameras see most that the laser misses (the table top above the laser's plane); its
// scan_polar.csv is that instant's rows of camera_scan and fused_scan, beam for beam, and every
// camera_scan beam with a return is set by a pixel of a camera (virtual_scan.json).
TEST_F(ToolTest, FiguresShowTheScansOfOneInstantAndTheLayersSideBySide) {
  const fs::path out = Fresh("out_figures");
  const RunResult r = RunTool(
      "--log " + (root_ / "log").string() + " --out " + out.string() + " --costmap --stationary", root_);
  ASSERT_EQ(r.code, 0) << r.err;
  for (const char* png : {"virtual_scan.png", "scan_polar.png", "costmap/final/layers.png"}) {
    const cv::Mat img = io::ReadImage(out / png);
    EXPECT_GT(img.cols, 1000) << png;
    EXPECT_GT(img.rows, 500) << png;
  }
  std::istringstream csv(io::ReadTextFile(out / "scan_polar.csv"));
  std::string line;
  std::getline(csv, line);
  EXPECT_EQ(line, "#timestamp [ns],beam,angle [rad],laser [m],camera_scan [m],fused_scan [m]");
  const auto cam = io::ReadScanStream(out / "camera_scan");
  const auto fused = io::ReadScanStream(out / "fused_scan");
  const auto laser = io::ReadScanStream(root_ / "log" / "laser");
  size_t rows = 0, camera_returns = 0;
  std::optional<size_t> scan;
  while (std::getline(csv, line)) {
    std::vector<std::string> f;
    std::stringstream ls(line);
    for (std::string item; std::getline(ls, item, ',');) f.push_back(item);
    ASSERT_EQ(f.size(), 6u) << line;
    if (!scan) {
      for (size_t s = 0; s < cam.size(); ++s)
        if (std::to_string(cam[s].t_ns) == f[0]) scan = s;
      ASSERT_TRUE(scan) << "no camera_scan row at " << f[0];
    }
    const size_t b = std::stoul(f[1]);
    ASSERT_EQ(b, rows);
    const auto check = [&](const io::ScanRecord& rec, const std::string& text) {
      if (!rec.IsReturn(b)) {
        EXPECT_EQ(text, "nan") << "beam " << b;
      } else {
        EXPECT_NEAR(std::stod(text), rec.ranges_m[b], 1e-4) << "beam " << b;
      }
    };
    check(cam[*scan], f[4]);
    check(fused[*scan], f[5]);
    check(laser[*scan], f[3]);
    camera_returns += cam[*scan].IsReturn(b);
    ++rows;
  }
  ASSERT_TRUE(scan);
  EXPECT_EQ(rows, cam[*scan].ranges_m.size());
  // The chosen scan has the most beams the cameras see nearer than the laser (by 5 cm).
  const auto nearer = [&](size_t s) {
    int n = 0;
    for (size_t b = 0; b < cam[s].ranges_m.size(); ++b)
      n += cam[s].IsReturn(b) &&
           cam[s].ranges_m[b] < (laser[s].IsReturn(b) ? laser[s].ranges_m[b] : INFINITY) - 0.05f;
    return n;
  };
  for (size_t s = 0; s < cam.size(); ++s) EXPECT_LE(nearer(s), nearer(*scan)) << "scan " << s;
  EXPECT_GT(nearer(*scan), 20);
  const std::string json = io::ReadTextFile(out / "virtual_scan.json");
  size_t beams_set = 0;
  for (const char* name : {"cam_left", "cam_right"}) {
    const std::string key = "\"" + std::string(name) + "\": {\"beams_set\": ";
    const auto at = json.find(key);
    ASSERT_NE(at, std::string::npos) << json;
    const size_t n = std::stoul(json.substr(at + key.size()));
    EXPECT_GT(n, 0u) << json;
    EXPECT_LE(n, camera_returns) << json;
    beams_set += n;
  }
  // Where both cameras see the same surface both may hold a pixel at the beam's range.
  EXPECT_GE(beams_set, camera_returns) << json;
}

struct BadCase {
  std::string name;
  std::string args;       // {LOG} and {OUT} replaced
  std::string expect;     // substring of the error line
  std::function<void(const fs::path&)> damage;  // applied to a copy of the log
};

TEST_F(ToolTest, EveryBadInputExitsTwoNamingTheCulpritAndWritesNothing) {
  const auto write = [](const fs::path& p, const std::string& text) { std::ofstream(p) << text; };
  const std::vector<BadCase> cases = {
      {"no_log", "--log {LOG}/nope --out {OUT}", "log directory is missing", nullptr},
      {"no_rig", "--log {LOG} --out {OUT}", "rig.yaml",
       [](const fs::path& l) { fs::remove(l / "rig.yaml"); }},
      {"bad_rig_key", "--log {LOG} --out {OUT}", "rig.yaml",
       [&](const fs::path& l) {
         write(l / "rig.yaml", io::ReadTextFile(l / "rig.yaml") + "bogus_key: 1\n");
       }},
      {"rig_override_missing", "--log {LOG} --out {OUT} --rig {LOG}/other.yaml", "other.yaml", nullptr},
      {"height_band", "--log {LOG} --out {OUT} --min-height 1.5 --max-height 1.2", "--min-height", nullptr},
      {"range_limits", "--log {LOG} --out {OUT} --range-min 7", "--range-min", nullptr},
      {"max_age", "--log {LOG} --out {OUT} --max-age -1", "--max-age", nullptr},
      {"voxel", "--log {LOG} --out {OUT} --clouds --voxel -0.1", "--voxel", nullptr},
      {"unknown_option", "--log {LOG} --out {OUT} --frobnicate", "frobnicate", nullptr},
      {"missing_out", "--log {LOG}", "--out", nullptr},
      {"camera_unknown", "--log {LOG} --out {OUT} --cameras cam_left,cam_middle", "cam_middle", nullptr},
      {"camera_not_depth", "--log {LOG} --out {OUT} --cameras laser", "laser", nullptr},
      {"scan_unknown", "--log {LOG} --out {OUT} --scan lidar2", "lidar2", nullptr},
      {"scan_not_scan", "--log {LOG} --out {OUT} --scan cam_left", "cam_left", nullptr},
      {"out_is_log", "--log {LOG} --out {LOG}", "--out", nullptr},
      {"depth_csv_bad_row", "--log {LOG} --out {OUT}", "cam_left/data.csv",
       [&](const fs::path& l) {
         write(l / "cam_left" / "data.csv", "#timestamp [ns],filename\n1000,a.png\nxyz,b.png\n");
       }},
      {"depth_csv_time_order", "--log {LOG} --out {OUT}", "cam_left/data.csv",
       [&](const fs::path& l) {
         write(l / "cam_left" / "data.csv", "#timestamp [ns],filename\n2000,a.png\n1000,b.png\n");
       }},
      {"depth_png_missing", "--log {LOG} --out {OUT}", ".png",
       [](const fs::path& l) {
         const auto f = io::ReadImageStream(l / "cam_right");
         fs::remove(l / "cam_right" / "data" / f[2].filename);
       }},
      {"depth_png_garbage", "--log {LOG} --out {OUT}", ".png",
       [](const fs::path& l) {
         const auto f = io::ReadImageStream(l / "cam_left");
         std::ofstream(l / "cam_left" / "data" / f[1].filename) << "not a png";
       }},
      {"depth_png_8bit", "--log {LOG} --out {OUT}", "16-bit",
       [](const fs::path& l) {
         const auto f = io::ReadImageStream(l / "cam_left");
         io::WritePng(l / "cam_left" / "data" / f[3].filename, cv::Mat(120, 212, CV_8UC1, cv::Scalar(10)));
       }},
      {"depth_size_mismatch", "--log {LOG} --out {OUT}", "212x120",
       [&](const fs::path& l) {
         std::string rig = io::ReadTextFile(l / "rig.yaml");
         const auto pos = rig.find("212");
         rig.replace(pos, 3, "210");
         write(l / "rig.yaml", rig);
       }},
      {"scan_csv_bad", "--log {LOG} --out {OUT}", "laser/data.csv",
       [&](const fs::path& l) {
         write(l / "laser" / "data.csv",
               io::ReadTextFile(l / "laser" / "data.csv") + "5000000000,0.1,oops\n");
       }},
      {"scan_increment_zero", "--log {LOG} --out {OUT}", "laser/data.csv: line 2",
       [&](const fs::path& l) {
         auto scans = io::ReadScanStream(l / "laser");
         scans[0].angle_increment_rad = 0.0;
         io::WriteScanStream(l / "laser", scans);
       }},
      // Issue 20: hostile sizes and periods. A snapshot per nanosecond of log time; a rig
      // resolution that made CameraRays allocate rays for 2^31 pixels; a depth PNG whose IHDR
      // claims 65535 x 65535 16-bit in a few hundred bytes (8.6 GB of rows allocated before).
      {"costmap_every_ns", "--log {LOG} --out {OUT} --costmap --costmap-every 1e-9",
       "--costmap-every (1e-09) must be 0 or in [0.1, 1e6] seconds", nullptr},
      {"rig_resolution_huge", "--log {LOG} --out {OUT}", "sensors.cam_left.resolution: [2147483647, 1]",
       [&](const fs::path& l) {
         std::string rig = io::ReadTextFile(l / "rig.yaml");
         const auto pos = rig.find("212, 120");
         ASSERT_NE(pos, std::string::npos) << rig;
         rig.replace(pos, 8, "2147483647, 1");
         write(l / "rig.yaml", rig);
       }},
      {"rig_resolution_not_the_pngs", "--log {LOG} --out {OUT}", "image is 212x120, the rig says 7680x4320",
       [&](const fs::path& l) {
         std::string rig = io::ReadTextFile(l / "rig.yaml");
         rig.replace(rig.find("212, 120"), 8, "7680, 4320");
         write(l / "rig.yaml", rig);
       }},
      {"depth_png_ihdr_huge", "--log {LOG} --out {OUT}", "IHDR's 65535x65535 pixels",
       [](const fs::path& l) {
         const auto f = io::ReadImageStream(l / "cam_left");
         const fs::path p =
             l / "cam_left" / "data" / f[1].filename;  // not the first: its size is checked first
         std::string png = io::ReadTextFile(p);
         // IHDR's width and height (bytes 16..23) to 65535 each; its CRC (bytes 29..32) recomputed.
         for (int i = 16; i < 24; ++i) png[i] = (i % 4 < 2) ? '\0' : '\xff';
         std::uint32_t crc = 0xFFFFFFFFu;
         for (int i = 12; i < 29; ++i) {
           crc ^= static_cast<std::uint8_t>(png[i]);
           for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
         }
         crc = ~crc;
         for (int k = 0; k < 4; ++k) png[29 + k] = static_cast<char>(crc >> (24 - 8 * k));
         std::ofstream(p, std::ios::binary) << png;
       }},
      {"camera_on_another_clock", "--log {LOG} --out {OUT}", "cam_left/data.csv: its records (",
       [](const fs::path& l) {
         auto frames = io::ReadImageStream(l / "cam_left");
         for (auto& f : frames) f.t_ns -= 1000 * kNsPerSecond;  // another clock, 1000 s before
         io::WriteImageStream(l / "cam_left", frames);
       }},
      // Issue 18: a 40 Hz scan stamped in milliseconds (25 "ns" apart), named by its data.csv, not
      // met as a stream on another clock.
      {"scan_in_milliseconds", "--log {LOG} --out {OUT}",
       "laser/data.csv: the median step between records is 25 ns (4e+07 Hz): timestamps are not nanoseconds",
       [](const fs::path& l) {
         auto scans = io::ReadScanStream(l / "laser");
         for (auto& s : scans) s.t_ns /= kMs;
         io::WriteScanStream(l / "laser", scans);
       }},
      {"no_transform", "--log {LOG} --out {OUT}", "cam_left",
       [&](const fs::path& l) {
         io::Rig rig = io::ReadRig(l / "rig.yaml");
         rig.transforms.erase(std::remove_if(rig.transforms.begin(), rig.transforms.end(),
                                             [](const io::RigTransform& t) { return t.child == "cam_left"; }),
                              rig.transforms.end());
         io::WriteRig(l / "rig.yaml", rig);
       }},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const fs::path log = c.damage ? CopyLog("bad_" + c.name) : root_ / "log_small";
    if (c.damage) c.damage(log);
    const fs::path out = Fresh("out_bad_" + c.name);
    std::string args = c.args;
    for (std::string key : {"{LOG}", "{OUT}"}) {
      const std::string value = key == "{LOG}" ? log.string() : out.string();
      for (size_t p; (p = args.find(key)) != std::string::npos;) args.replace(p, key.size(), value);
    }
    const RunResult r = RunTool(args, root_);
    EXPECT_EQ(r.code, 2) << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
    // One line (CLI11's usage errors add a "Run with --help" hint line).
    EXPECT_LE(std::count(r.err.begin(), r.err.end(), '\n'), 2) << r.err;
    EXPECT_NE(r.err.substr(0, r.err.find('\n')).find(c.expect), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out)) << "half-written output";
    for (const auto& e : fs::directory_iterator(root_))
      EXPECT_EQ(e.path().filename().string().find("out_bad_" + c.name + ".partial"), std::string::npos);
  }
}

}  // namespace
}  // namespace fusion
