// fusion-import and fusion-export with ROS 2 bags, against independent writers and readers from
// npm (tests/rosbag2/node: @mcap/core, @foxglove/rosmsg2-serialization, @foxglove/wasm-zstd,
// lz4js; Debian's sqlite3 for the rosbag2 SQLite bag), installed by scripts/setup.sh:
//  * MCAPs that @mcap/core wrote (zstd chunks, lz4 chunks, no summary, cut short) and a rosbag2
//    SQLite bag are imported and compared with the formulas they were written from (NodeTruth
//    here = truth.js there);
//  * the MCAPs fusion-export writes (ROS 2 CDR, and --foxglove) are read message by message by
//    @mcap/core and rosmsg2-serialization and compared with the same formulas (check_export.js),
//    the Foxglove messages validated against @foxglove/schemas' official JSON schemas (ajv);
//  * ROS 1 bag -> log -> MCAP -> log and rosbag2 SQLite -> log -> MCAP -> log are lossless;
//  * a file that is not MCAP, a chunk with a wrong CRC, a schema we cannot decode: exit 2, one
//    line naming the file, the record offset and the topic, no output written.
#include <gtest/gtest.h>
#include <geometry_msgs/Twist.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/LaserScan.h>
#include <tf2_msgs/TFMessage.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>

#include "common/test_paths.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/log.hpp"
#include "fusion/io/map.hpp"
#include "fusion/io/rig.hpp"
#include "fusion/io/streams.hpp"

namespace fs = std::filesystem;
using namespace fusion;
using fusion::test::RunCommand;
using fusion::test::ToolPath;

namespace {

constexpr double kTolM = 1e-9;      // doubles through the log's text and a quaternion
constexpr double kTolRad = 1e-9;
constexpr double kTolIntrinsics = 1e-12;
// A planar pose's yaw goes through a quaternion (the ROS message) and back: the last bits of the
// double may change; everything else of a log comes back bit for bit.
constexpr double kYawRoundTripTolRad = 1e-12;

// truth.js, in C++.
struct NodeTruth {
  static constexpr TimeNs kT0 = 100LL * kNsPerSecond;
  static constexpr int kFrames = 5, kW = 8, kH = 6, kBeams = 9, kMapW = 4, kMapH = 3;
  static TimeNs Frame(int k) { return kT0 + k * 50000000LL; }
  static TimeNs Scan(int k) { return Frame(k) + 10000000LL; }
  static TimeNs Odom(int k) { return Frame(k) + 20000000LL; }
  static TimeNs Cmd(int k) { return Frame(k) + 30000000LL; }
  static int Depth(int k, int p) { return p % 5 == 2 ? 0 : (300 + 100 * k + 7 * p) % 65536; }
  static float Range(int k, int i) {
    return i == 4 ? std::numeric_limits<float>::infinity() : static_cast<float>(1 + 0.1 * i + 0.01 * k);
  }
  static int Cell(int i) { return i % 3 == 0 ? 100 : i % 3 == 1 ? 0 : -1; }
};

fs::path NodeDir() { return fusion::test::SourceDir() / "tests" / "rosbag2" / "node"; }

// Runs a script of tests/rosbag2/node; FAILs (not skips) when setup.sh has not installed them.
int RunNode(const std::string& args, std::string* out) {
  if (!fs::is_directory(NodeDir() / "node_modules" / "@mcap" / "core")) {
    ADD_FAILURE() << NodeDir() << "/node_modules is missing: scripts/setup.sh installs it (npm ci)";
    return -1;
  }
  return RunCommand(std::string(FUSION_NODE) + " " + (NodeDir() / args).string(), out);
}

// The interop bags of write_bags.js in `dir`; returns its JSON line (YAML reads JSON).
YAML::Node WriteNodeBags(const fs::path& dir) {
  std::string out;
  EXPECT_EQ(RunNode("write_bags.js " + dir.string(), &out), 0) << out;
  return YAML::Load(out);
}

int Import(const fs::path& bag, const fs::path& log, std::string* out, const std::string& extra = " --quiet") {
  return RunCommand(ToolPath("fusion-import").string() + extra + " --bag " + bag.string() + " --out " + log.string(), out);
}
int Export(const fs::path& log, const fs::path& out_file, std::string* out, const std::string& extra = "") {
  return RunCommand(ToolPath("fusion-export").string() + " --quiet --log " + log.string() + " --out " +
                        out_file.string() + extra,
                    out);
}

std::map<std::string, std::string> FilesOf(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file()) continue;
    std::ifstream in(e.path(), std::ios::binary);
    files[fs::relative(e.path(), dir).string()] = std::string(std::istreambuf_iterator<char>(in), {});
  }
  return files;
}

// Two log directories with the same files, byte for byte.
void ExpectSameLog(const fs::path& a, const fs::path& b) {
  const auto fa = FilesOf(a), fb = FilesOf(b);
  ASSERT_FALSE(fa.empty());
  std::vector<std::string> na, nb;
  for (const auto& [k, v] : fa) na.push_back(k);
  for (const auto& [k, v] : fb) nb.push_back(k);
  ASSERT_EQ(na, nb) << a << " vs " << b;
  const io::Rig rig = io::ReadRig(a / "rig.yaml");
  for (const auto& [name, bytes] : fa) {
    const std::string stream = fs::path(name).parent_path().string();
    const auto sensor = rig.sensors.find(stream);
    const bool planar = sensor != rig.sensors.end() && (sensor->second.type == io::StreamType::kOdometry ||
                                                         sensor->second.type == io::StreamType::kPose);
    if (!planar || fs::path(name).filename() != "data.csv") {
      EXPECT_TRUE(bytes == fb.at(name)) << name << " differs: " << a << " vs " << b;
      continue;
    }
    // x, y, v, omega and times exact; theta (column 3) within kYawRoundTripTolRad.
    std::istringstream ra(bytes), rb(fb.at(name));
    std::string la, lb;
    int row = 0;
    while (std::getline(ra, la)) {
      ASSERT_TRUE(std::getline(rb, lb)) << name;
      ++row;
      if (la == lb) continue;
      std::istringstream ca(la), cb(lb);
      std::string va, vb;
      for (int col = 0; std::getline(ca, va, ','); ++col) {
        ASSERT_TRUE(std::getline(cb, vb, ',')) << name << " row " << row;
        if (col == 3) EXPECT_NEAR(std::stod(va), std::stod(vb), kYawRoundTripTolRad) << name << " row " << row;
        else EXPECT_EQ(va, vb) << name << " row " << row << " column " << col;
      }
    }
    EXPECT_FALSE(std::getline(rb, lb)) << name << " has more rows in " << b;
  }
}

// The log fusion-import made of write_bags.js's bag, against the formulas: `frames` messages per
// stream (fewer for a cut file: then `cmd_frames` cmd_vel rows).
void ExpectNodeTruth(const fs::path& log_dir, int frames, int cmd_frames) {
  const io::LogDir log = io::LogDir::Open(log_dir);
  const auto images = io::ReadImageStream(log.StreamDir("camera_depth"));
  ASSERT_EQ(static_cast<int>(images.size()), frames);
  for (int k = 0; k < frames; ++k) {
    EXPECT_EQ(images[k].t_ns, NodeTruth::Frame(k));
    const cv::Mat d = io::ReadDepthImage(log.ImagePath("camera_depth", images[k].filename));
    ASSERT_EQ(d.cols, NodeTruth::kW);
    ASSERT_EQ(d.rows, NodeTruth::kH);
    for (int p = 0; p < NodeTruth::kW * NodeTruth::kH; ++p)
      ASSERT_EQ(d.at<std::uint16_t>(p / NodeTruth::kW, p % NodeTruth::kW), NodeTruth::Depth(k, p)) << k << " " << p;
  }
  const io::SensorSpec& cam = log.rig.Sensor("camera_depth");
  ASSERT_TRUE(cam.camera);
  EXPECT_NEAR(cam.camera->fx, 5.0, kTolIntrinsics);
  EXPECT_NEAR(cam.camera->fy, 5.5, kTolIntrinsics);
  EXPECT_NEAR(cam.camera->cx, 3.5, kTolIntrinsics);
  EXPECT_NEAR(cam.camera->cy, 2.5, kTolIntrinsics);
  EXPECT_DOUBLE_EQ(cam.depth_scale, 0.001);
  const auto scans = io::ReadScanStream(log.StreamDir("scan"));
  ASSERT_EQ(static_cast<int>(scans.size()), frames);
  for (int k = 0; k < frames; ++k) {
    EXPECT_EQ(scans[k].t_ns, NodeTruth::Scan(k));
    EXPECT_EQ(scans[k].angle_min_rad, -1.0);
    EXPECT_EQ(scans[k].angle_increment_rad, 0.25);
    ASSERT_EQ(static_cast<int>(scans[k].ranges_m.size()), NodeTruth::kBeams);
    for (int i = 0; i < NodeTruth::kBeams; ++i) EXPECT_EQ(scans[k].ranges_m[i], NodeTruth::Range(k, i)) << k << " " << i;
  }
  const auto odom = io::ReadOdometryStream(log.StreamDir("odom"));
  ASSERT_EQ(static_cast<int>(odom.size()), frames);
  for (int k = 0; k < frames; ++k) {
    EXPECT_EQ(odom[k].t_ns, NodeTruth::Odom(k));
    EXPECT_NEAR(odom[k].pose.x, 0.1 * k, kTolM);
    EXPECT_NEAR(odom[k].pose.y, -0.05 * k, kTolM);
    EXPECT_NEAR(odom[k].pose.theta, 0.1 * k, kTolRad);
    EXPECT_NEAR(odom[k].v_mps, 0.2, kTolM);
    EXPECT_NEAR(odom[k].omega_radps, 0.1, kTolRad);
  }
  const auto cmds = io::ReadCmdVelStream(log.StreamDir("cmd_vel"));
  ASSERT_EQ(static_cast<int>(cmds.size()), cmd_frames);
  for (int k = 0; k < cmd_frames; ++k) {
    EXPECT_EQ(cmds[k].t_ns, NodeTruth::Cmd(k));  // Twist has no header: the receive time
    EXPECT_NEAR(cmds[k].v_mps, 0.3 + 0.01 * k, kTolM);
    EXPECT_NEAR(cmds[k].omega_radps, -0.2 + 0.02 * k, kTolRad);
  }
  const TransformTree tree = log.rig.Tree();
  const Isometry3 T_base_laser = tree.T("base_link", "laser");
  EXPECT_NEAR((T_base_laser.translation() - Vec3(0.1, 0, 0.3)).norm(), 0.0, kTolM);
  const Isometry3 T_base_cam = tree.T("base_link", "camera_depth");  // through the optical frame
  EXPECT_NEAR((T_base_cam.translation() - Vec3(0.2, 0.05, 0.4)).norm(), 0.0, kTolM);
  // The optical rotation: camera z (forward) is base x, camera x (right) is base -y.
  EXPECT_NEAR((T_base_cam.linear().col(2) - Vec3(1, 0, 0)).norm(), 0.0, kTolRad);
  EXPECT_NEAR((T_base_cam.linear().col(0) - Vec3(0, -1, 0)).norm(), 0.0, kTolRad);
  const auto map_yaml = log.MapYaml();
  ASSERT_TRUE(map_yaml);
  const io::OccupancyGrid grid = io::ReadMap(*map_yaml);
  ASSERT_EQ(grid.width, NodeTruth::kMapW);
  ASSERT_EQ(grid.height, NodeTruth::kMapH);
  EXPECT_NEAR(grid.resolution_m, 0.5, 1e-6);
  EXPECT_NEAR(grid.origin.x, -1.0, kTolM);
  for (int i = 0; i < NodeTruth::kMapW * NodeTruth::kMapH; ++i) EXPECT_EQ(grid.data[i], NodeTruth::Cell(i)) << i;
}

bool NoOutput(const fs::path& dir, const std::string& name) {
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().rfind(name, 0) == 0) return false;
  return true;
}

}  // namespace

TEST(Rosbag2Import, McapsOfAnIndependentWriterAreRead) {
  const fs::path dir = fusion::test::ScratchDir();
  const YAML::Node facts = WriteNodeBags(dir / "bags");
  ASSERT_TRUE(facts["zstd"]);
  // zstd chunks with a summary: read through it; against the formulas.
  std::string out;
  ASSERT_EQ(Import(dir / "bags" / "zstd.mcap", dir / "zstd", &out), 0) << out;
  ExpectNodeTruth(dir / "zstd", NodeTruth::kFrames, NodeTruth::kFrames);
  // lz4 chunks, and a file without a summary (its footer says summary_start 0): the same log.
  EXPECT_GT(facts["lz4"]["summary_start"].as<std::uint64_t>(), 0u);
  EXPECT_EQ(facts["nosummary"]["summary_start"].as<std::uint64_t>(), 0u);
  for (const char* name : {"lz4", "nosummary"}) {
    ASSERT_EQ(Import(dir / "bags" / (std::string(name) + ".mcap"), dir / name, &out), 0) << name << ": " << out;
    ExpectSameLog(dir / "zstd", dir / name);
  }
  // The rosbag2 SQLite bag (metadata.yaml + .db3), by its directory.
  ASSERT_EQ(Import(dir / "bags" / "sqlite_bag", dir / "sqlite", &out), 0) << out;
  ExpectSameLog(dir / "zstd", dir / "sqlite");
}

TEST(Rosbag2Import, TruncatedMcapIsReadUpToTheDamageWithAWarning) {
  const fs::path dir = fusion::test::ScratchDir();
  const YAML::Node facts = WriteNodeBags(dir / "bags");
  // What @mcap/core's stream reader reads of the cut file is what we must read.
  const YAML::Node counts = facts["truncated"]["counts"];
  ASSERT_FALSE(facts["truncated"]["done"].as<bool>());
  const int frames = counts["/scan"].as<int>();
  const int cmd_frames = counts["/cmd_vel"] ? counts["/cmd_vel"].as<int>() : 0;
  ASSERT_GT(frames, 0);
  ASSERT_LT(frames, NodeTruth::kFrames);
  ASSERT_EQ(counts["/camera/depth/image_rect_raw"].as<int>(), frames);
  ASSERT_EQ(counts["/odom"].as<int>(), frames);
  std::string out;
  ASSERT_EQ(Import(dir / "bags" / "truncated.mcap", dir / "log", &out, ""), 0) << out;
  EXPECT_NE(out.find("fusion-import: warning: " + (dir / "bags" / "truncated.mcap").string() + ": truncated at offset"),
            std::string::npos)
      << out;
  ExpectNodeTruth(dir / "log", frames, cmd_frames);
}

TEST(Rosbag2Import, BadInputExits2NamingFileOffsetAndTopicAndWritesNothing) {
  const fs::path dir = fusion::test::ScratchDir();
  const YAML::Node facts = WriteNodeBags(dir / "bags");
  struct Case {
    std::string file;
    std::vector<std::string> says;
  };
  const std::vector<Case> cases = {
      {"not_mcap.mcap", {"not_mcap.mcap: offset 0: not an MCAP file"}},
      {"bad_crc.mcap", {"bad_crc.mcap: chunk record at offset ", "CRC mismatch", "/camera/depth/image_rect_raw"}},
      {"bad_schema.mcap",
       {"bad_schema.mcap: channel record ", "offset ", "topic /scan", "schema sensor_msgs/msg/LaserScan cannot be decoded",
        "float64[] ranges"}},
  };
  for (const Case& c : cases) {
    std::string out;
    EXPECT_EQ(Import(dir / "bags" / c.file, dir / ("log_" + c.file), &out), 2) << c.file << ": " << out;
    EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
    for (const auto& s : c.says) EXPECT_NE(out.find(s), std::string::npos) << c.file << " should say '" << s << "': " << out;
    EXPECT_TRUE(NoOutput(dir, "log_" + c.file)) << c.file;
  }
  // The CRC check is what caught the damage: the byte write_bags.js changed is inside the chunk.
  EXPECT_GT(facts["bad_crc_byte"].as<int>(), 0);

  // A SQLite bag whose message log time is INT64_MAX (a valid ROS 2 time, past what the import's
  // ros::Time holds: the fuzzer's finding, an exit 1 "Time is out of dual 32-bit range"), or negative.
  const std::vector<std::pair<std::string, std::vector<std::string>>> times = {
      {"9223372036854775807", {"topic /", "9223372036854775807 ns is after", "the latest a ROS time holds"}},
      {"-5", {"messages row id", "negative timestamp"}}};
  for (const auto& [t, says] : times) {
    const fs::path db3 = dir / (std::string("time_") + (t[0] == '-' ? "negative" : "max") + ".db3");
    fs::copy_file(dir / "bags" / "sqlite_bag" / "sqlite_bag_0.db3", db3);
    std::string sql_out;
    ASSERT_EQ(fusion::test::RunCommand("sqlite3 " + db3.string() + " 'UPDATE messages SET timestamp = " + t +
                                           " WHERE id = (SELECT min(id) FROM messages)'",
                                       &sql_out),
              0)
        << sql_out;
    std::string out;
    EXPECT_EQ(Import(db3, dir / ("log_" + db3.filename().string()), &out), 2) << out;
    EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
    EXPECT_NE(out.find(db3.filename().string()), std::string::npos) << out;
    for (const std::string& said : says)
      EXPECT_NE(out.find(said), std::string::npos) << "should say '" << said << "': " << out;
    EXPECT_TRUE(NoOutput(dir, "log_" + db3.filename().string()));
  }
}

TEST(Rosbag2Export, IndependentReadersDecodeEveryMessageOfOurMcaps) {
  const fs::path dir = fusion::test::ScratchDir();
  WriteNodeBags(dir / "bags");
  std::string out;
  ASSERT_EQ(Import(dir / "bags" / "zstd.mcap", dir / "log", &out), 0) << out;
  // A costmap layer beside the log, as fusion-project writes it (check_export.js: /costmap/fused).
  io::OccupancyGrid layer;
  layer.width = 3;
  layer.height = 2;
  layer.resolution_m = 0.1;
  layer.origin = {0.5, -0.5, 0.0};
  layer.data = {0, 100, -1, 100, 0, 0};
  io::WriteMap(dir / "log" / "costmap" / "final" / "fused.yaml", layer);
  struct Case {
    std::string file, flags, mode;
    int messages;
  };
  // ROS 2: 5 x (image, camera_info, scan, odom, /tf, cmd_vel) + /tf_static + /map +
  // /costmap/fused = 33; Foxglove: the same + /path + /footprint.
  for (const Case& c : {Case{"ros2_zstd.mcap", "", "ros2", 33}, Case{"ros2_lz4.mcap", " --compression lz4", "ros2", 33},
                        Case{"ros2_none.mcap", " --compression none", "ros2", 33},
                        Case{"foxglove.mcap", " --foxglove", "foxglove", 35}}) {
    ASSERT_EQ(Export(dir / "log", dir / c.file, &out, c.flags), 0) << c.file << ": " << out;
    ASSERT_EQ(RunNode("check_export.js " + (dir / c.file).string() + " " + c.mode, &out), 0) << c.file << ": " << out;
    EXPECT_NE(out.find("checked " + std::to_string(c.messages) + " messages"), std::string::npos) << c.file << ": " << out;
  }
  // --foxglove needs an .mcap; --compression is checked per format.
  EXPECT_EQ(Export(dir / "log", dir / "x.bag", &out, " --foxglove"), 2) << out;
  EXPECT_EQ(Export(dir / "log", dir / "y.mcap", &out, " --compression bz2"), 2) << out;
  EXPECT_TRUE(NoOutput(dir, "x.bag") && NoOutput(dir, "y.mcap"));
}

// ---- round trips -----------------------------------------------------------------------------

namespace {

::ros::Time Stamp(TimeNs t) {
  ::ros::Time s;
  s.fromNSec(static_cast<std::uint64_t>(t));
  return s;
}

// A small ROS 1 bag through the rosbag C++ API: 16UC1 and 32FC1 depth with camera_info, a scan,
// odometry, Twist, /tf_static, /map.
void WriteRos1Bag(const fs::path& path) {
  rosbag::Bag bag;
  bag.open(path.string(), rosbag::bagmode::Write);
  const TimeNs t0 = 50LL * kNsPerSecond;
  tf2_msgs::TFMessage tf;
  geometry_msgs::TransformStamped t;
  t.header.stamp = Stamp(t0);
  t.header.frame_id = "base_link";
  t.child_frame_id = "laser";
  t.transform.translation.x = 0.12;
  t.transform.translation.z = 0.25;
  t.transform.rotation.z = std::sin(0.05);
  t.transform.rotation.w = std::cos(0.05);
  tf.transforms.push_back(t);
  t.child_frame_id = "cam_optical";
  t.transform.translation.y = 0.07;
  t.transform.rotation.x = -0.5, t.transform.rotation.y = 0.5, t.transform.rotation.z = -0.5, t.transform.rotation.w = 0.5;
  tf.transforms.push_back(t);
  bag.write("/tf_static", Stamp(t0), tf);
  nav_msgs::OccupancyGrid grid;
  grid.header.stamp = Stamp(t0);
  grid.header.frame_id = "map";
  grid.info.resolution = 0.25f;
  grid.info.width = 5;
  grid.info.height = 4;
  grid.info.origin.position.x = -0.5;
  grid.info.origin.orientation.w = 1;
  for (int i = 0; i < 20; ++i) grid.data.push_back(static_cast<std::int8_t>(i % 4 == 0 ? 100 : i % 4 == 1 ? -1 : 0));
  bag.write("/map", Stamp(t0), grid);
  for (int k = 0; k < 4; ++k) {
    const TimeNs tk = t0 + k * 40000000LL;
    for (const char* ns : {"/cam/depth", "/cam2/depth"}) {
      const bool metres = std::string(ns) == "/cam2/depth";
      sensor_msgs::Image img;
      img.header.stamp = Stamp(tk);
      img.header.frame_id = "cam_optical";
      img.width = 6;
      img.height = 4;
      img.encoding = metres ? "32FC1" : "16UC1";
      img.step = img.width * (metres ? 4 : 2);
      img.data.resize(img.step * img.height);
      for (int p = 0; p < 24; ++p) {
        if (metres) {
          const float v = p % 6 == 1 ? std::numeric_limits<float>::quiet_NaN() : 0.5f + 0.125f * p + 0.25f * k;
          std::memcpy(&img.data[4 * p], &v, 4);
        } else {
          const std::uint16_t v = static_cast<std::uint16_t>(p % 4 == 0 ? 0 : 400 + 13 * p + 50 * k);
          std::memcpy(&img.data[2 * p], &v, 2);
        }
      }
      bag.write(std::string(ns) + "/image", Stamp(tk), img);
      sensor_msgs::CameraInfo ci;
      ci.header = img.header;
      ci.width = 6;
      ci.height = 4;
      ci.distortion_model = metres ? "equidistant" : "plumb_bob";
      ci.D = metres ? std::vector<double>{0.01, -0.02, 0.003, 0.0004} : std::vector<double>{0.1, -0.2, 0.001, 0.002, 0.03};
      ci.K = {4.0, 0, 2.5, 0, 4.5, 1.5, 0, 0, 1};
      bag.write(std::string(ns) + "/camera_info", Stamp(tk), ci);
    }
    sensor_msgs::LaserScan scan;
    scan.header.stamp = Stamp(tk + 5000000);
    scan.header.frame_id = "laser";
    scan.angle_min = -2.0f;
    scan.angle_increment = 0.01f;
    scan.range_min = 0.1f;
    scan.range_max = 20.0f;
    for (int i = 0; i < 401; ++i)
      scan.ranges.push_back(i % 50 == 7 ? std::numeric_limits<float>::infinity() : 0.3f + 0.017f * i + 0.1f * k);
    bag.write("/scan", scan.header.stamp, scan);
    nav_msgs::Odometry odom;
    odom.header.stamp = Stamp(tk + 7000000);
    odom.header.frame_id = "odom";
    odom.child_frame_id = "base_link";
    odom.pose.pose.position.x = 0.3 * k + 0.1;
    odom.pose.pose.position.y = 0.01 * k * k;
    odom.pose.pose.orientation.z = std::sin(0.2 * k / 2);
    odom.pose.pose.orientation.w = std::cos(0.2 * k / 2);
    odom.twist.twist.linear.x = 0.25;
    odom.twist.twist.angular.z = -0.125;
    bag.write("/odom", odom.header.stamp, odom);
    geometry_msgs::Twist tw;
    tw.linear.x = 0.5 - 0.0625 * k;
    tw.angular.z = 0.03125 * k;
    bag.write("/cmd_vel", Stamp(tk + 9000000), tw);
  }
  bag.close();
}

}  // namespace

TEST(Rosbag2RoundTrip, Ros1BagToLogToMcapToLogIsLossless) {
  const fs::path dir = fusion::test::ScratchDir();
  WriteRos1Bag(dir / "in.bag");
  std::string out;
  ASSERT_EQ(Import(dir / "in.bag", dir / "log1", &out), 0) << out;
  for (const char* streams : {"cam_depth", "cam2_depth", "scan", "odom", "cmd_vel"})
    ASSERT_TRUE(fs::is_regular_file(dir / "log1" / streams / "data.csv")) << streams;
  for (const char* compression : {"zstd", "lz4", "none"}) {
    const fs::path mcap = dir / (std::string(compression) + ".mcap");
    ASSERT_EQ(Export(dir / "log1", mcap, &out, std::string(" --compression ") + compression), 0) << out;
    const fs::path log2 = dir / (std::string("log2_") + compression);
    ASSERT_EQ(Import(mcap, log2, &out), 0) << out;
    ExpectSameLog(dir / "log1", log2);  // every stream, the rig and the map, byte for byte
  }
}

TEST(Rosbag2RoundTrip, SqliteBagOfAnIndependentWriterToLogToMcapToLogIsLossless) {
  const fs::path dir = fusion::test::ScratchDir();
  WriteNodeBags(dir / "bags");
  std::string out;
  ASSERT_EQ(Import(dir / "bags" / "sqlite_bag" / "metadata.yaml", dir / "log1", &out), 0) << out;
  ExpectNodeTruth(dir / "log1", NodeTruth::kFrames, NodeTruth::kFrames);
  ASSERT_EQ(Export(dir / "log1", dir / "out.mcap", &out), 0) << out;
  ASSERT_EQ(Import(dir / "out.mcap", dir / "log2", &out), 0) << out;
  ExpectSameLog(dir / "log1", dir / "log2");
}
