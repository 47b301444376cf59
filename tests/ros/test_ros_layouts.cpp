// Bags in the layouts that people record, made of real data: the real laser scans of
// leg_tracker's demo bag (datasets/ros) and real Kinect depth and colour frames (datasets/depth:
// PCL's grabber sequence, TUM RGB-D), written here with the rosbag C++ API in the topic, frame
// and encoding layouts of the drivers that publish them. Each test asserts what the import makes
// of it (rig, streams, pixels) and, through the real tools, the costmap as map_server reads it
// and the bag fusion-export writes back.
#include <gtest/gtest.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nav_msgs/Odometry.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/CompressedImage.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/LaserScan.h>
#include <tf2_msgs/TFMessage.h>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "common/map_server_rule.hpp"
#include "common/test_paths.hpp"
#include "fusion/core/error.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/log.hpp"
#include "fusion/io/map.hpp"
#include "fusion/io/streams.hpp"
#include "fusion/ros/bag_export.hpp"
#include "fusion/ros/bag_import.hpp"
#include "fusion/ros/convert.hpp"

namespace fs = std::filesystem;
using namespace fusion;
namespace fros = fusion::ros;
using fusion::test::RunCommand;

namespace {

constexpr double kRigTol = 1e-12;        // rig transforms through a quaternion and back
constexpr double kPoseTolM = 1e-9;       // planar poses looked up through tf2
constexpr int kScans = 30;               // 3 s of the real laser at 10 Hz
constexpr double kDepthTolM = 0.0005;    // a metre depth rounded to the millimetre

const fs::path kLaserBag = fusion::test::DatasetsDir() / "ros" / "legtracker_demo_stationary_simple.bag";
const fs::path kPclDepth = fusion::test::DatasetsDir() / "depth" / "frame_20121214T142255.814212_depth.tiff";
const fs::path kTumDepth = fusion::test::DatasetsDir() / "depth" / "TUM_depth.png";
const fs::path kTumColor = fusion::test::DatasetsDir() / "depth" / "TUM_color.png";

std::string Tool(const std::string& name) { return fusion::test::ToolPath(name).string(); }

::ros::Time Shifted(const ::ros::Time& t, double seconds) { return t + ::ros::Duration(seconds); }

// The first n scans of the real bag, as recorded (512 beams, 180 degrees, frame "laser").
std::vector<sensor_msgs::LaserScan> RealScans(int n) {
  rosbag::Bag bag(kLaserBag.string(), rosbag::bagmode::Read);
  std::vector<sensor_msgs::LaserScan> scans;
  for (const rosbag::MessageInstance& m : rosbag::View(bag, rosbag::TopicQuery("/scan"))) {
    scans.push_back(*m.instantiate<sensor_msgs::LaserScan>());
    if (static_cast<int>(scans.size()) == n) break;
  }
  return scans;
}

// PCL's real Kinect frame: 640x480, millimetres.
cv::Mat RealDepthMm() {
  cv::Mat d = cv::imread(kPclDepth.string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(d.type(), CV_16UC1);
  return d;
}

// TUM's real Kinect frame in metres (5000 units = 1 m), NaN where it has no measurement.
cv::Mat RealDepthMetres() {
  const cv::Mat raw = cv::imread(kTumDepth.string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(raw.type(), CV_16UC1);
  cv::Mat m(raw.size(), CV_32FC1);
  for (int r = 0; r < raw.rows; ++r)
    for (int c = 0; c < raw.cols; ++c) {
      const std::uint16_t v = raw.at<std::uint16_t>(r, c);
      m.at<float>(r, c) = v == 0 ? std::numeric_limits<float>::quiet_NaN() : static_cast<float>(v / 5000.0);
    }
  return m;
}

sensor_msgs::Image ImageMsg(const cv::Mat& img, const std::string& encoding, const ::ros::Time& stamp,
                            const std::string& frame) {
  sensor_msgs::Image m;
  m.header.stamp = stamp;
  m.header.frame_id = frame;
  m.width = static_cast<std::uint32_t>(img.cols);
  m.height = static_cast<std::uint32_t>(img.rows);
  m.encoding = encoding;
  m.step = static_cast<std::uint32_t>(img.cols * img.elemSize());
  m.data.resize(static_cast<std::size_t>(m.step) * img.rows);
  for (int r = 0; r < img.rows; ++r) std::memcpy(&m.data[static_cast<std::size_t>(r) * m.step], img.ptr(r), m.step);
  return m;
}

sensor_msgs::CameraInfo InfoMsg(int w, int h, double fx, double fy, double cx, double cy, const std::string& model,
                                std::vector<double> D, const ::ros::Time& stamp, const std::string& frame) {
  sensor_msgs::CameraInfo ci;
  ci.header.stamp = stamp;
  ci.header.frame_id = frame;
  ci.width = static_cast<std::uint32_t>(w);
  ci.height = static_cast<std::uint32_t>(h);
  ci.distortion_model = model;
  ci.D = std::move(D);
  ci.K = {fx, 0, cx, 0, fy, cy, 0, 0, 1};
  ci.R = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  ci.P = {fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0};
  return ci;
}

// compressed_depth_image_transport's encoder (codec.cpp, encodeCompressedDepthImage), re-derived
// from its source: a ConfigHeader {int32 format = INV_DEPTH (0), float depthParam[2]}, then a PNG.
// 16UC1: millimetres above depth_max are set to 0 and the image is written as it is. 32FC1:
// q = (uint16)(A / depth + B) with A = z0 (z0 + 1), B = 1 - A / depth_max (0 where depth is not
// below depth_max, NaN included). Defaults depth_max 10 m, z0 (depth_quantization) 100.
struct CompressedDepthParams {
  float depth_max = 10.0f, quantization = 100.0f;
  float A() const { return quantization * (quantization + 1.0f); }
  float B() const { return 1.0f - A() / depth_max; }
};
sensor_msgs::CompressedImage CompressedDepth(const cv::Mat& depth, const ::ros::Time& stamp, const std::string& frame,
                                             const std::string& format_suffix = " png", CompressedDepthParams p = {}) {
  sensor_msgs::CompressedImage m;
  m.header.stamp = stamp;
  m.header.frame_id = frame;
  std::int32_t header_format = 0;
  float param[2] = {0.0f, 0.0f};
  cv::Mat png_in;
  if (depth.type() == CV_16UC1) {
    m.format = "16UC1; compressedDepth" + format_suffix;
    png_in = depth.clone();
    const auto max_mm = static_cast<std::uint16_t>(p.depth_max * 1000.0f);
    for (auto it = png_in.begin<std::uint16_t>(); it != png_in.end<std::uint16_t>(); ++it)
      if (*it > max_mm) *it = 0;
  } else {
    m.format = "32FC1; compressedDepth" + format_suffix;
    png_in.create(depth.size(), CV_16UC1);
    param[0] = p.A();
    param[1] = p.B();
    for (int r = 0; r < depth.rows; ++r)
      for (int c = 0; c < depth.cols; ++c) {
        const float d = depth.at<float>(r, c);
        png_in.at<std::uint16_t>(r, c) = d < p.depth_max ? static_cast<std::uint16_t>(param[0] / d + param[1]) : 0;
      }
  }
  std::vector<std::uint8_t> png;
  EXPECT_TRUE(cv::imencode(".png", png_in, png, {cv::IMWRITE_PNG_COMPRESSION, 1}));
  m.data.resize(12);
  std::memcpy(&m.data[0], &header_format, 4);
  std::memcpy(&m.data[4], param, 8);
  m.data.insert(m.data.end(), png.begin(), png.end());
  return m;
}

geometry_msgs::TransformStamped Tf(const std::string& parent, const std::string& child, const Vec3& t,
                                   const Eigen::Quaterniond& q, const ::ros::Time& stamp) {
  geometry_msgs::TransformStamped e;
  e.header.stamp = stamp;
  e.header.frame_id = parent;
  e.child_frame_id = child;
  e.transform.translation.x = t.x();
  e.transform.translation.y = t.y();
  e.transform.translation.z = t.z();
  e.transform.rotation.x = q.x();
  e.transform.rotation.y = q.y();
  e.transform.rotation.z = q.z();
  e.transform.rotation.w = q.w();
  return e;
}

Eigen::Quaterniond Yaw(double yaw) { return Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Vec3::UnitZ())); }
// REP 103's optical frame under a body frame: z forward, x right, y down.
const Eigen::Quaterniond kOptical(0.5, -0.5, 0.5, -0.5);

Isometry3 Iso(const Vec3& t, const Eigen::Quaterniond& q) {
  Isometry3 T = Isometry3::Identity();
  T.linear() = q.normalized().toRotationMatrix();
  T.translation() = t;
  return T;
}

fs::path Import(const fs::path& bag, const fs::path& out, fros::ImportResult* result = nullptr,
                fros::TopicMapping* mapping = nullptr) {
  fs::create_directories(out);
  const fros::TopicMapping m = fros::AutoMapping(fros::InspectBag(bag));
  const fros::ImportResult r = fros::ImportBag(bag, m, out);
  if (result) *result = r;
  if (mapping) *mapping = m;
  return out;
}

bool Contains(const std::vector<std::string>& lines, const std::string& fragment) {
  return std::any_of(lines.begin(), lines.end(), [&](const std::string& l) { return l.find(fragment) != std::string::npos; });
}

std::string Extra(const io::SensorSpec& s, const std::string& key) {
  const auto it = s.extra.find(key);
  return it == s.extra.end() ? std::string() : YAML::Load(it->second).as<std::string>();
}

// ---- the tf1-era layout: mounts re-published on /tf ------------------------------------------
// tf's static_transform_publisher (and every bag recorded before tf2) sends the mounts on /tf
// again and again; odom -> base_link moves; map -> odom happens to stay constant during the bag
// (a localisation that did not correct), and a pan unit turns.
const Vec3 kLaserXyz(0.10, 0.0, 0.30), kCameraLinkXyz(0.15, 0.02, 0.50), kOpticalXyz(0.0, 0.015, 0.0);
const Vec3 kMapOdomXyz(1.0, 2.0, 0.0);

struct TfEraBag {
  std::vector<sensor_msgs::LaserScan> scans = RealScans(kScans);
  std::vector<int> depth_at = {0, 10, 20};  // scans at whose stamps (+5 ms) a depth frame comes
  cv::Mat depth = RealDepthMm();

  void Write(const fs::path& path) const {
    rosbag::Bag bag(path.string(), rosbag::bagmode::Write);
    for (int k = 0; k < kScans; ++k) {
      sensor_msgs::LaserScan s = scans[k];
      // The real bag has no intensities; these stand in for a device's, one per beam.
      s.intensities.resize(s.ranges.size());
      for (std::size_t i = 0; i < s.ranges.size(); ++i) s.intensities[i] = std::isfinite(s.ranges[i]) ? 1000.0f / (1.0f + s.ranges[i]) : 0.0f;
      bag.write("/scan", s.header.stamp, s);
      tf2_msgs::TFMessage tf;
      const ::ros::Time t = s.header.stamp;
      tf.transforms.push_back(Tf("map", "odom", kMapOdomXyz, Yaw(0.0), t));
      tf.transforms.push_back(Tf("odom", "base_link", Vec3(0.001 * k, 0, 0), Yaw(0.0), t));
      tf.transforms.push_back(Tf("base_link", "laser", kLaserXyz, Yaw(0.0), t));
      tf.transforms.push_back(Tf("base_link", "camera_link", kCameraLinkXyz, Yaw(0.0), t));
      tf.transforms.push_back(Tf("camera_link", "camera_depth_optical_frame", kOpticalXyz, kOptical, t));
      tf.transforms.push_back(Tf("base_link", "pan_link", Vec3(0, 0, 0.6), Yaw(0.01 * k), t));
      bag.write("/tf", t, tf);
      if (std::find(depth_at.begin(), depth_at.end(), k) != depth_at.end()) {
        const ::ros::Time td = Shifted(t, 0.005);
        bag.write("/camera/depth/image_raw", td, ImageMsg(depth, "16UC1", td, "camera_depth_optical_frame"));
        bag.write("/camera/depth/camera_info", td,
                  InfoMsg(640, 480, 525, 525, 319.5, 239.5, "plumb_bob", {0, 0, 0, 0, 0}, td, "camera_depth_optical_frame"));
      }
    }
  }
};

}  // namespace

TEST(RosLayouts, MountsRepublishedOnTfBecomeTheRigAndTheMotionThePose) {
  const fs::path dir = fusion::test::ScratchDir();
  const TfEraBag truth;
  truth.Write(dir / "tf_era.bag");

  const fros::BagInfo info = fros::InspectBag(dir / "tf_era.bag");
  std::map<std::string, bool> constant;
  for (const fros::TfEdge& e : info.tf_edges) {
    EXPECT_EQ(e.topic, "/tf");
    constant[e.parent + " -> " + e.child] = e.constant;
  }
  EXPECT_EQ(constant, (std::map<std::string, bool>{{"map -> odom", true},
                                                    {"odom -> base_link", false},
                                                    {"base_link -> laser", true},
                                                    {"base_link -> camera_link", true},
                                                    {"camera_link -> camera_depth_optical_frame", true},
                                                    {"base_link -> pan_link", false}}));
  const fros::TopicMapping m = fros::AutoMapping(info);
  ASSERT_TRUE(m.tf_mounts);
  EXPECT_EQ(*m.tf_mounts, "/tf");
  ASSERT_TRUE(m.pose_from_tf);
  EXPECT_EQ(m.pose_from_tf->parent, "map");
  EXPECT_FALSE(m.tf_static);

  fros::ImportResult result;
  const fs::path log_dir = Import(dir / "tf_era.bag", dir / "log", &result);
  EXPECT_EQ(result.tf_mounts, 3u);
  EXPECT_TRUE(Contains(result.warnings, "base_link -> pan_link")) << "the turning pan unit is named, not mounted";
  const io::LogDir log = io::LogDir::Open(log_dir);
  // The mounts, exactly; none of the robot's motion (map -> odom, odom -> base_link) nor the pan.
  std::set<std::string> children;
  for (const auto& e : log.rig.transforms) children.insert(e.child);
  EXPECT_EQ(children, (std::set<std::string>{"laser", "camera_link", "camera_depth_optical_frame", "scan", "camera_depth"}));
  const TransformTree tree = log.rig.Tree();
  EXPECT_TRUE(tree.T("base_link", "laser").isApprox(Iso(kLaserXyz, Yaw(0)), kRigTol));
  const Isometry3 T_base_cam = Iso(kCameraLinkXyz, Yaw(0)) * Iso(kOpticalXyz, kOptical);
  EXPECT_TRUE(tree.T("base_link", "camera_depth").isApprox(T_base_cam, kRigTol));
  // fusion-project's chain from the camera to the laser exists now (it said "no chain" before).
  EXPECT_TRUE(tree.T("scan", "camera_depth").isApprox(Iso(kLaserXyz, Yaw(0)).inverse() * T_base_cam, kRigTol));

  // The pose from map -> odom -> base_link at every /tf message.
  const auto poses = io::ReadPoseStream(log_dir / "pose");
  ASSERT_EQ(poses.size(), static_cast<std::size_t>(kScans));
  for (int k = 0; k < kScans; ++k) {
    EXPECT_EQ(poses[k].t_ns, fros::FromRosTime(truth.scans[k].header.stamp));
    EXPECT_NEAR(poses[k].pose.x, kMapOdomXyz.x() + 0.001 * k, kPoseTolM);
    EXPECT_NEAR(poses[k].pose.y, kMapOdomXyz.y(), kPoseTolM);
  }
  // The real scans, bit for bit, with their scan_time, time_increment and intensities.
  const auto scans = io::ReadScanStream(log_dir / "scan");
  const auto extras = io::ReadScanExtras(log_dir / "scan", scans);
  ASSERT_EQ(scans.size(), static_cast<std::size_t>(kScans));
  ASSERT_EQ(extras.size(), scans.size());
  for (int k = 0; k < kScans; ++k) {
    const sensor_msgs::LaserScan& s = truth.scans[k];
    ASSERT_EQ(scans[k].ranges_m.size(), s.ranges.size());
    for (std::size_t i = 0; i < s.ranges.size(); ++i) {
      if (std::isnan(s.ranges[i])) EXPECT_TRUE(std::isnan(scans[k].ranges_m[i]));
      else EXPECT_EQ(scans[k].ranges_m[i], s.ranges[i]);
      EXPECT_EQ(extras[k].intensities[i], std::isfinite(s.ranges[i]) ? 1000.0f / (1.0f + s.ranges[i]) : 0.0f);
    }
    EXPECT_EQ(extras[k].scan_time_s, s.scan_time);
    EXPECT_EQ(extras[k].time_increment_s, s.time_increment);
  }
  EXPECT_EQ(Extra(log.rig.Sensor("scan"), "rostopic"), "/scan");
  EXPECT_EQ(Extra(log.rig.Sensor("scan"), "frame_id"), "laser");
  EXPECT_EQ(Extra(log.rig.Sensor("camera_depth"), "rostopic"), "/camera/depth/image_raw");
  EXPECT_EQ(Extra(log.rig.Sensor("camera_depth"), "camera_info_topic"), "/camera/depth/camera_info");
}

TEST(RosLayouts, TfEraBagThroughProjectPlanAndExportAsRosToolsReadIt) {
  const fs::path dir = fusion::test::ScratchDir();
  const TfEraBag truth;
  truth.Write(dir / "tf_era.bag");
  std::string out;
  ASSERT_EQ(RunCommand(Tool("fusion-import") + " --quiet --bag " + (dir / "tf_era.bag").string() + " --out " + (dir / "log").string(), &out), 0) << out;
  ASSERT_EQ(RunCommand(Tool("fusion-project") + " --quiet --log " + (dir / "log").string() + " --out " + (dir / "project").string() +
                           " --costmap",
                       &out),
            0)
      << out;
  // The costmap as map_server reads it: the LiDAR layer has free cells (it read only -1 and 100
  // before), the laser's own cell is free, and every cell agrees with the layer's cost file.
  const fs::path final_dir = dir / "project" / "costmap" / "final";
  int w = 0, h = 0;
  const std::vector<int> lidar = fusion::test::LoadAsMapServer(final_dir / "lidar.yaml", &w, &h);
  const std::vector<int> lidar_cost = fusion::test::LoadAsMapServer(final_dir / "lidar_cost.yaml");
  ASSERT_FALSE(lidar.empty());
  ASSERT_EQ(lidar.size(), lidar_cost.size());
  std::size_t free_cells = 0, occupied = 0;
  for (std::size_t i = 0; i < lidar.size(); ++i) {
    // Scale value: -1 unknown, 0 for cost 0, else int(1 + 98 (cost - 0.5) / 254): cost >= 128
    // reads >= 50 (int(1 + 98 * 127.5 / 254) = 50), cost 127 reads 49.
    const int want = lidar_cost[i] < 0 ? -1 : (lidar_cost[i] >= 50 ? 100 : 0);
    ASSERT_EQ(lidar[i], want) << "cell " << i;
    free_cells += lidar[i] == 0;
    occupied += lidar[i] == 100;
  }
  EXPECT_GT(free_cells, 1000u);
  EXPECT_GT(occupied, 50u);
  const io::OccupancyGrid geometry = io::ReadMap(final_dir / "lidar.yaml");
  const Vec2 laser_map = kMapOdomXyz.head<2>() + Vec2(0.001 * (kScans - 1), 0) + kLaserXyz.head<2>();
  const Eigen::Vector2i cell = geometry.CellOf(laser_map);
  ASSERT_TRUE(geometry.Contains(cell.x(), cell.y()));
  EXPECT_EQ(lidar[static_cast<std::size_t>(cell.y()) * w + cell.x()], 0) << "the laser's own cell";

  // fusion-plan's output (no rig.yaml) exports too.
  ASSERT_EQ(RunCommand(Tool("fusion-plan") + " --quiet --log " + (dir / "log").string() + " --out " + (dir / "plan").string() +
                           " --goal 2.5,2",
                       &out),
            0)
      << out;
  const auto plan_cmds = io::ReadCmdVelStream(dir / "plan" / "cmd_vel");
  ASSERT_EQ(RunCommand(Tool("fusion-export") + " --quiet --log " + (dir / "log").string() + " --log " + (dir / "project").string() +
                           " --log " + (dir / "plan").string() + " --out " + (dir / "out.bag").string(),
                       &out),
            0)
      << out;

  rosbag::Bag bag((dir / "out.bag").string(), rosbag::bagmode::Read);
  std::map<std::string, std::size_t> counts;
  std::vector<sensor_msgs::LaserScan> scans;
  std::vector<sensor_msgs::Image> depth;
  std::map<std::string, std::string> static_parent;
  std::map<std::string, std::string> costmap_frame;
  std::map<std::string, std::set<int>> costmap_values;
  std::size_t zero_stamps = 0;
  for (const rosbag::MessageInstance& m : rosbag::View(bag)) {
    ++counts[m.getTopic()];
    if (auto s = m.instantiate<sensor_msgs::LaserScan>()) {
      zero_stamps += s->header.stamp.isZero();
      if (m.getTopic() == "/scan") scans.push_back(*s);
    }
    if (auto i = m.instantiate<sensor_msgs::Image>()) {
      zero_stamps += i->header.stamp.isZero();
      depth.push_back(*i);
    }
    if (auto tf = m.instantiate<tf2_msgs::TFMessage>())
      for (const auto& t : tf->transforms) {
        zero_stamps += t.header.stamp.isZero();
        if (m.getTopic() == "/tf_static") static_parent[t.child_frame_id] = t.header.frame_id;
      }
    if (auto g = m.instantiate<nav_msgs::OccupancyGrid>()) {
      zero_stamps += g->header.stamp.isZero();
      costmap_frame[m.getTopic()] = g->header.frame_id;
      costmap_values[m.getTopic()] = std::set<int>(g->data.begin(), g->data.end());
    }
  }
  EXPECT_EQ(zero_stamps, 0u);
  // The recorded topic names, and ours for the results.
  for (const char* topic : {"/scan", "/camera/depth/image_raw", "/camera/depth/camera_info", "/tf", "/tf_static", "/pose",
                            "/camera_scan", "/fused_scan", "/costmap/lidar", "/costmap/lidar_cost", "/plan/cmd_vel"})
    EXPECT_GT(counts[topic], 0u) << topic;
  EXPECT_EQ(counts["/plan/cmd_vel"], plan_cmds.size());
  // Stamps, frames, timing and intensities as recorded.
  ASSERT_EQ(scans.size(), static_cast<std::size_t>(kScans));
  for (int k = 0; k < kScans; ++k) {
    EXPECT_EQ(scans[k].header.stamp, truth.scans[k].header.stamp);
    EXPECT_EQ(scans[k].header.frame_id, "laser");
    EXPECT_EQ(scans[k].scan_time, truth.scans[k].scan_time);
    EXPECT_EQ(scans[k].time_increment, truth.scans[k].time_increment);
    ASSERT_EQ(scans[k].intensities.size(), truth.scans[k].ranges.size());
    EXPECT_EQ(scans[k].intensities[100], std::isfinite(truth.scans[k].ranges[100]) ? 1000.0f / (1.0f + truth.scans[k].ranges[100]) : 0.0f);
  }
  ASSERT_EQ(depth.size(), truth.depth_at.size());
  for (std::size_t i = 0; i < depth.size(); ++i) {
    EXPECT_EQ(depth[i].header.stamp, Shifted(truth.scans[truth.depth_at[i]].header.stamp, 0.005));
    EXPECT_EQ(depth[i].header.frame_id, "camera_depth_optical_frame");
    EXPECT_EQ(depth[i].encoding, "16UC1");
    EXPECT_EQ(std::memcmp(depth[i].data.data(), truth.depth.data, depth[i].data.size()), 0);
  }
  EXPECT_EQ(static_parent["laser"], "base_link");
  EXPECT_EQ(static_parent["camera_depth_optical_frame"], "camera_link");
  // The costmaps (built from the map-frame pose stream) in map, with free cells that rviz shows.
  EXPECT_EQ(costmap_frame["/costmap/lidar"], "map");
  EXPECT_EQ(costmap_values["/costmap/lidar"], (std::set<int>{-1, 0, 100}));
  EXPECT_TRUE(costmap_values["/costmap/camera"].count(0));
}

TEST(RosLayouts, PoseChainSplitOverTfStaticAndTf) {
  // map -> odom latched on /tf_static (a fixed localisation), odom -> base_link and the laser's
  // mount on /tf: the pose chain is found across both, the mount still becomes the rig.
  const fs::path dir = fusion::test::ScratchDir();
  const auto scans = RealScans(5);
  {
    rosbag::Bag bag((dir / "split.bag").string(), rosbag::bagmode::Write);
    tf2_msgs::TFMessage latched;
    latched.transforms.push_back(Tf("map", "odom", kMapOdomXyz, Yaw(0.3), scans[0].header.stamp));
    bag.write("/tf_static", scans[0].header.stamp, latched);
    for (int k = 0; k < 5; ++k) {
      bag.write("/scan", scans[k].header.stamp, scans[k]);
      tf2_msgs::TFMessage tf;
      tf.transforms.push_back(Tf("odom", "base_link", Vec3(0.01 * k, 0, 0), Yaw(0), scans[k].header.stamp));
      tf.transforms.push_back(Tf("base_link", "laser", kLaserXyz, Yaw(0), scans[k].header.stamp));
      bag.write("/tf", scans[k].header.stamp, tf);
    }
  }
  fros::TopicMapping m;
  fros::ImportResult result;
  const fs::path log_dir = Import(dir / "split.bag", dir / "log", &result, &m);
  ASSERT_TRUE(m.pose_from_tf);
  ASSERT_TRUE(m.tf_mounts);
  EXPECT_EQ(result.tf_mounts, 1u);
  const auto poses = io::ReadPoseStream(log_dir / "pose");
  ASSERT_EQ(poses.size(), 5u);
  const Isometry3 T = Iso(kMapOdomXyz, Yaw(0.3)) * Iso(Vec3(0.04, 0, 0), Yaw(0));
  EXPECT_NEAR(poses[4].pose.x, T.translation().x(), kPoseTolM);
  EXPECT_NEAR(poses[4].pose.y, T.translation().y(), kPoseTolM);
  EXPECT_NEAR(poses[4].pose.theta, 0.3, kPoseTolM);
  EXPECT_TRUE(io::LogDir::Open(log_dir).rig.Tree().T("base_link", "laser").isApprox(Iso(kLaserXyz, Yaw(0)), kRigTol));
}

// ---- realsense2_camera: depth, aligned depth, its compressed copy, colour -------------------------
TEST(RosLayouts, RealSenseLayoutMapsOneDepthStreamPerCameraAndTheColourModel) {
  const fs::path dir = fusion::test::ScratchDir();
  const cv::Mat depth = RealDepthMm();
  const cv::Mat color = cv::imread(kTumColor.string(), cv::IMREAD_COLOR);
  ASSERT_EQ(color.type(), CV_8UC3);
  const std::vector<double> kD455Color = {-0.0553, 0.0665, -0.0005, 0.0007, -0.0214};
  const auto scans = RealScans(3);
  {
    rosbag::Bag bag((dir / "rs.bag").string(), rosbag::bagmode::Write);
    const ::ros::Time t0 = scans[0].header.stamp;
    tf2_msgs::TFMessage tf;
    tf.transforms.push_back(Tf("base_link", "camera_link", Vec3(0.2, 0, 0.4), Yaw(0), t0));
    tf.transforms.push_back(Tf("camera_link", "camera_depth_frame", Vec3(0, 0, 0), Yaw(0), t0));
    tf.transforms.push_back(Tf("camera_depth_frame", "camera_depth_optical_frame", Vec3(0, 0, 0), kOptical, t0));
    tf.transforms.push_back(Tf("camera_link", "camera_color_frame", Vec3(0, 0.015, 0), Yaw(0), t0));
    tf.transforms.push_back(Tf("camera_color_frame", "camera_color_optical_frame", Vec3(0, 0, 0), kOptical, t0));
    tf.transforms.push_back(Tf("camera_link", "camera_aligned_depth_to_color_frame", Vec3(0, 0.015, 0), Yaw(0), t0));
    tf.transforms.push_back(Tf("base_link", "laser", kLaserXyz, Yaw(0), t0));
    bag.write("/tf_static", t0, tf);
    for (int k = 0; k < 3; ++k) {
      bag.write("/scan", scans[k].header.stamp, scans[k]);
      const ::ros::Time t = Shifted(scans[k].header.stamp, 0.01);
      const auto depth_info = InfoMsg(640, 480, 525, 525, 319.5, 239.5, "plumb_bob", {0, 0, 0, 0, 0}, t, "camera_depth_optical_frame");
      bag.write("/camera/depth/image_rect_raw", t, ImageMsg(depth, "16UC1", t, "camera_depth_optical_frame"));
      bag.write("/camera/depth/image_rect_raw/compressedDepth", t, CompressedDepth(depth, t, "camera_depth_optical_frame"));
      bag.write("/camera/depth/camera_info", t, depth_info);
      const auto color_info = InfoMsg(640, 480, 517.3, 516.5, 318.6, 255.3, "inverse_brown_conrady", kD455Color, t, "camera_color_optical_frame");
      bag.write("/camera/aligned_depth_to_color/image_raw", t, ImageMsg(depth, "16UC1", t, "camera_color_optical_frame"));
      bag.write("/camera/aligned_depth_to_color/camera_info", t, color_info);
      bag.write("/camera/color/image_raw", t, ImageMsg(color, "bgr8", t, "camera_color_optical_frame"));
      bag.write("/camera/color/camera_info", t, color_info);
    }
  }
  fros::ImportResult result;
  fros::TopicMapping m;
  const fs::path log_dir = Import(dir / "rs.bag", dir / "log", &result, &m);
  std::map<std::string, std::string> topic_of;
  for (const auto& s : m.streams) topic_of[s.stream] = s.topic;
  EXPECT_EQ(topic_of, (std::map<std::string, std::string>{{"camera_color", "/camera/color/image_raw"},
                                                          {"camera_depth", "/camera/depth/image_rect_raw"},
                                                          {"scan", "/scan"}}));
  // The two copies of the same sensor are listed with the one chosen.
  for (const char* other : {"/camera/aligned_depth_to_color/image_raw", "/camera/depth/image_rect_raw/compressedDepth"})
    EXPECT_TRUE(Contains(m.ignored, std::string(other) + " (sensor_msgs/") && Contains(m.ignored, "mapped once, from /camera/depth/image_rect_raw"))
        << other;
  const io::LogDir log = io::LogDir::Open(log_dir);
  const auto frames = io::ReadImageStream(log_dir / "camera_depth");
  ASSERT_EQ(frames.size(), 3u);
  const cv::Mat back = io::ReadDepthImage(log.ImagePath("camera_depth", frames[1].filename));
  EXPECT_EQ(cv::countNonZero(back != depth), 0);
  const CameraModel& cam = *log.rig.Sensor("camera_color").camera;
  EXPECT_EQ(cam.distortion, DistortionModel::kInverseBrownConrady);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(cam.coeffs[i], kD455Color[i]);
  EXPECT_EQ(log.rig.Sensor("camera_depth").camera->distortion, DistortionModel::kNone);
  EXPECT_TRUE(log.rig.Tree().T("laser", "camera_depth").isApprox(
      Iso(kLaserXyz, Yaw(0)).inverse() * Iso(Vec3(0.2, 0, 0.4), Yaw(0)) * Iso(Vec3::Zero(), kOptical), kRigTol));
  // A topics file picks the aligned copy instead.
  std::ofstream(dir / "topics.yaml") << "streams:\n  aligned: {topic: /camera/aligned_depth_to_color/image_raw, type: depth}\n";
  std::string out;
  ASSERT_EQ(RunCommand(Tool("fusion-import") + " --bag " + (dir / "rs.bag").string() + " --out " + (dir / "log2").string() +
                           " --topics " + (dir / "topics.yaml").string(),
                       &out),
            0)
      << out;
  EXPECT_EQ(io::LogDir::Open(dir / "log2").rig.Sensor("aligned").camera->distortion, DistortionModel::kInverseBrownConrady);
}

// ---- image_transport's compressedDepth: 16UC1 PNG and 32FC1 inverse depth -----------------------
TEST(RosLayouts, CompressedDepthTopicsDecodeAsThePluginDoes) {
  const fs::path dir = fusion::test::ScratchDir();
  const cv::Mat mm = RealDepthMm();
  const cv::Mat metres = RealDepthMetres();
  const CompressedDepthParams p;
  const auto scans = RealScans(2);
  {
    rosbag::Bag bag((dir / "cd.bag").string(), rosbag::bagmode::Write);
    for (int k = 0; k < 2; ++k) {
      const ::ros::Time t = Shifted(scans[k].header.stamp, 0.02);
      bag.write("/camera/depth/image_rect_raw/compressedDepth", t, CompressedDepth(mm, t, "camera_depth_optical_frame"));
      bag.write("/camera/depth/camera_info", t, InfoMsg(640, 480, 525, 525, 319.5, 239.5, "plumb_bob", {0, 0, 0, 0, 0}, t, "camera_depth_optical_frame"));
      // An older plugin: "32FC1; compressedDepth" without the " png".
      bag.write("/kinect/depth/image/compressedDepth", t, CompressedDepth(metres, t, "kinect_depth_optical_frame", ""));
      bag.write("/kinect/depth/camera_info", t, InfoMsg(640, 480, 517.3, 516.5, 318.6, 255.3, "plumb_bob", {0, 0, 0, 0, 0}, t, "kinect_depth_optical_frame"));
      bag.write("/rvl/depth/image_raw/compressedDepth", t, [&] {
        auto c = CompressedDepth(mm, t, "rvl_optical_frame");
        c.format = "16UC1; compressedDepth rvl";
        return c;
      }());
      bag.write("/rvl/depth/camera_info", t, InfoMsg(640, 480, 525, 525, 319.5, 239.5, "plumb_bob", {0, 0, 0, 0, 0}, t, "rvl_optical_frame"));
    }
  }
  fros::TopicMapping m;
  const fs::path log_dir = Import(dir / "cd.bag", dir / "log", nullptr, &m);
  EXPECT_TRUE(Contains(m.ignored, "/rvl/depth/image_raw/compressedDepth (sensor_msgs/CompressedImage): format '16UC1; compressedDepth rvl'"));
  const io::LogDir log = io::LogDir::Open(log_dir);
  EXPECT_EQ(Extra(log.rig.Sensor("camera_depth"), "rostopic"), "/camera/depth/image_rect_raw");
  EXPECT_EQ(Extra(log.rig.Sensor("kinect_depth"), "rostopic"), "/kinect/depth/image");
  EXPECT_EQ(log.rig.Sensor("kinect_depth").camera->fx, 517.3);
  // 16UC1: lossless, millimetres above depth_max zeroed by the encoder.
  const auto f16 = io::ReadImageStream(log_dir / "camera_depth");
  ASSERT_EQ(f16.size(), 2u);
  const cv::Mat d16 = io::ReadDepthImage(log.ImagePath("camera_depth", f16[0].filename));
  const auto max_mm = static_cast<std::uint16_t>(p.depth_max * 1000.0f);
  std::size_t kept = 0;
  for (int r = 0; r < mm.rows; ++r)
    for (int c = 0; c < mm.cols; ++c) {
      const std::uint16_t v = mm.at<std::uint16_t>(r, c);
      ASSERT_EQ(d16.at<std::uint16_t>(r, c), v > max_mm ? 0 : v);
      kept += v != 0 && v <= max_mm;
    }
  EXPECT_GT(kept, 200000u);
  // 32FC1: the plugin's decoding A / (q - B) of its quantisation, to the millimetre, within the
  // quantisation step d^2 / A of the true depth.
  const auto f32 = io::ReadImageStream(log_dir / "kinect_depth");
  ASSERT_EQ(f32.size(), 2u);
  const cv::Mat d32 = io::ReadDepthImage(log.ImagePath("kinect_depth", f32[1].filename));
  std::size_t valid = 0;
  for (int r = 0; r < metres.rows; ++r)
    for (int c = 0; c < metres.cols; ++c) {
      const float d = metres.at<float>(r, c);
      const int got = d32.at<std::uint16_t>(r, c);
      if (!(d < p.depth_max)) {
        ASSERT_EQ(got, 0);
        continue;
      }
      const auto q = static_cast<std::uint16_t>(p.A() / d + p.B());
      const float decoded = p.A() / (static_cast<float>(q) - p.B());
      ASSERT_EQ(got, static_cast<int>(std::lround(decoded / 0.001))) << r << "," << c;
      ASSERT_NEAR(got * 0.001, d, d * d / p.A() + kDepthTolM) << r << "," << c;
      ++valid;
    }
  EXPECT_GT(valid, 200000u);
  EXPECT_TRUE(fs::exists(log_dir / "kinect_depth" / "data"));
}

TEST(RosLayouts, CompressedDepthWithAnAbsurdSizeIsRefusedBeforeDecoding) {
  const fs::path dir = fusion::test::ScratchDir();
  const auto scans = RealScans(1);
  const ::ros::Time t = scans[0].header.stamp;
  auto c = CompressedDepth(RealDepthMm(), t, "cam_optical_frame");
  // IHDR width and height (big-endian) at PNG bytes 16..23, after the 12-byte header: 100000 x 100000.
  const std::uint8_t huge[8] = {0x00, 0x01, 0x86, 0xa0, 0x00, 0x01, 0x86, 0xa0};
  std::memcpy(&c.data[12 + 16], huge, 8);
  {
    rosbag::Bag bag((dir / "huge.bag").string(), rosbag::bagmode::Write);
    bag.write("/cam/depth/image_raw/compressedDepth", t, c);
    bag.write("/cam/depth/camera_info", t, InfoMsg(640, 480, 525, 525, 319.5, 239.5, "plumb_bob", {0, 0, 0, 0, 0}, t, "cam_optical_frame"));
  }
  std::string out;
  EXPECT_EQ(RunCommand(Tool("fusion-import") + " --bag " + (dir / "huge.bag").string() + " --out " + (dir / "log").string(), &out), 2) << out;
  EXPECT_NE(out.find("/cam/depth/image_raw/compressedDepth message #0: compressedDepth PNG claims 100000x100000 pixels"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir / "log"));
}

// ---- Azure Kinect: rational_polynomial with nonzero k4..k6, and depth_to_rgb --------------------
TEST(RosLayouts, AzureKinectRationalPolynomialDepthImportsWithItsModel) {
  const fs::path dir = fusion::test::ScratchDir();
  const cv::Mat depth = RealDepthMm();
  const std::vector<double> D = {0.57161, -2.717, 0.00064, -0.00013, 1.4823, 0.45135, -2.5475, 1.4114};
  const auto scans = RealScans(2);
  {
    rosbag::Bag bag((dir / "k4a.bag").string(), rosbag::bagmode::Write);
    for (int k = 0; k < 2; ++k) {
      const ::ros::Time t = Shifted(scans[k].header.stamp, 0.01);
      bag.write("/depth/image_raw", t, ImageMsg(depth, "16UC1", t, "depth_camera_link"));
      bag.write("/depth/camera_info", t, InfoMsg(640, 480, 504.3, 504.4, 321.7, 250.2, "rational_polynomial", D, t, "depth_camera_link"));
      bag.write("/depth_to_rgb/image_raw", t, ImageMsg(depth, "16UC1", t, "rgb_camera_link"));
      bag.write("/depth_to_rgb/camera_info", t, InfoMsg(640, 480, 600, 600, 320, 240, "rational_polynomial", D, t, "rgb_camera_link"));
    }
  }
  fros::TopicMapping m;
  const fs::path log_dir = Import(dir / "k4a.bag", dir / "log", nullptr, &m);
  ASSERT_EQ(m.streams.size(), 1u);
  EXPECT_EQ(m.streams[0].topic, "/depth/image_raw");
  EXPECT_TRUE(Contains(m.ignored, "/depth_to_rgb/image_raw (sensor_msgs/Image): camera / is mapped once, from /depth/image_raw"));
  const io::LogDir log = io::LogDir::Open(log_dir);
  const CameraModel& cam = *log.rig.Sensor(m.streams[0].stream).camera;
  ASSERT_EQ(cam.distortion, DistortionModel::kRationalPolynomial);
  for (int i = 0; i < 8; ++i) EXPECT_EQ(cam.coeffs[i], D[i]);
  // The imported model's rays are OpenCV's undistortion with the 8 coefficients.
  const cv::Mat K = (cv::Mat_<double>(3, 3) << 504.3, 0, 321.7, 0, 504.4, 250.2, 0, 0, 1);
  const std::vector<cv::Point2d> px = {{10, 10}, {320, 240}, {600, 50}, {100, 470}};
  std::vector<cv::Point2d> und;
  cv::undistortPoints(px, und, K, cv::Mat(D), cv::noArray(), cv::noArray(),
                      cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 200, 1e-15));
  for (std::size_t i = 0; i < px.size(); ++i) {
    const auto ray = cam.Ray(Vec2(px[i].x, px[i].y));
    ASSERT_TRUE(ray.has_value());
    EXPECT_NEAR(ray->x(), und[i].x, 1e-9);
    EXPECT_NEAR(ray->y(), und[i].y, 1e-9);
  }
  // And it goes back out as rational_polynomial with the same 8 numbers.
  const sensor_msgs::CameraInfo ci = fros::CameraInfoToMsg(cam, ::ros::Time(1), "depth_camera_link");
  EXPECT_EQ(ci.distortion_model, "rational_polynomial");
  EXPECT_EQ(ci.D, D);
}

// ---- export: map -> odom, a clock from 0, costmaps in odom --------------------------------------
TEST(RosLayouts, ExportPublishesMapToOdomAndNoZeroStamps) {
  const fs::path dir = fusion::test::ScratchDir();
  // A log as fusion-sim writes it: a clock from 0, a pose (map) and odometry (odom) that drift
  // apart, and a costmap built in odom.
  const fs::path log = dir / "sim";
  std::vector<io::PoseRecord> poses;
  std::vector<io::OdometryRecord> odom;
  for (int k = 0; k < 20; ++k) {
    const TimeNs t = k * 50'000'000LL;
    odom.push_back({t, Pose2{0.1 * k, 0.0, 0.02 * k}, 2.0, 0.4});
    if (k % 4 == 1) poses.push_back({t + 10'000'000LL, Pose2{0.5 + 0.1 * k, 0.3, 0.02 * k + 0.1}});
  }
  io::WritePoseStream(log / "pose", poses);
  io::WriteOdometryStream(log / "odom", odom);
  io::Rig rig;
  rig.sensors["pose"] = io::SensorSpec{};
  rig.sensors["pose"].name = "pose";
  rig.sensors["pose"].type = io::StreamType::kPose;
  rig.sensors["odom"] = io::SensorSpec{};
  rig.sensors["odom"].name = "odom";
  rig.sensors["odom"].type = io::StreamType::kOdometry;
  io::WriteRig(log / "rig.yaml", rig);
  io::OccupancyGrid grid;
  grid.width = 4;
  grid.height = 3;
  grid.data = {0, 0, 100, -1, 0, 0, 0, 0, 100, 100, -1, 0};
  io::WriteMap(log / "costmap" / "final" / "fused.yaml", grid);
  io::WriteTextFile(log / "costmap" / "final" / "summary.json", "{\n  \"frame\": \"odom\",\n  \"pose_stream\": \"odom\"\n}\n");

  fros::ExportResult r = fros::ExportLogs({log}, dir / "out.bag");
  EXPECT_TRUE(Contains(r.warnings, "shifted by 1")) << "the shift is said";
  rosbag::Bag bag((dir / "out.bag").string(), rosbag::bagmode::Read);
  std::map<TimeNs, Isometry3> T_odom_base, T_map_odom;
  std::size_t zero = 0;
  std::string costmap_frame;
  for (const rosbag::MessageInstance& m : rosbag::View(bag)) {
    if (auto tf = m.instantiate<tf2_msgs::TFMessage>())
      for (const auto& t : tf->transforms) {
        zero += t.header.stamp.isZero();
        const Isometry3 T = fros::IsometryFromMsg(t.transform);
        if (t.header.frame_id == "odom" && t.child_frame_id == "base_link") T_odom_base[fros::FromRosTime(t.header.stamp)] = T;
        if (t.header.frame_id == "map" && t.child_frame_id == "odom") T_map_odom[fros::FromRosTime(t.header.stamp)] = T;
      }
    if (auto o = m.instantiate<nav_msgs::Odometry>()) zero += o->header.stamp.isZero();
    if (auto g = m.instantiate<nav_msgs::OccupancyGrid>()) costmap_frame = g->header.frame_id;
  }
  EXPECT_EQ(zero, 0u);
  EXPECT_EQ(costmap_frame, "odom");
  ASSERT_EQ(T_odom_base.size(), odom.size());
  EXPECT_EQ(T_odom_base.begin()->first, fros::kZeroClockOffsetNs);
  ASSERT_EQ(T_map_odom.size(), poses.size());
  // map -> odom -> base_link at a pose's time is the pose, with odometry interpolated there.
  for (const io::PoseRecord& p : poses) {
    const TimeNs t = p.t_ns + fros::kZeroClockOffsetNs;
    ASSERT_TRUE(T_map_odom.count(t));
    const auto after = std::find_if(odom.begin(), odom.end(), [&](const io::OdometryRecord& o) { return o.t_ns > p.t_ns; });
    const auto before = after - 1;
    const double f = static_cast<double>(p.t_ns - before->t_ns) / static_cast<double>(after->t_ns - before->t_ns);
    const Pose2 o{before->pose.x + f * (after->pose.x - before->pose.x), 0.0, before->pose.theta + f * (after->pose.theta - before->pose.theta)};
    const Isometry3 T_map_base = T_map_odom[t] * Iso(Vec3(o.x, o.y, 0), Yaw(o.theta));
    EXPECT_TRUE(T_map_base.isApprox(Iso(Vec3(p.pose.x, p.pose.y, 0), Yaw(p.pose.theta)), 1e-9));
  }

  // Odometry alone: map is odom (identity on /tf_static), so rviz's fixed frame map works.
  fs::remove_all(log / "pose");
  rig.sensors.erase("pose");
  io::WriteRig(log / "rig.yaml", rig);
  fros::ExportOptions keep;
  keep.time_offset_ns = 0;
  fros::ExportLogs({log}, dir / "odom_only.bag", keep);
  rosbag::Bag odom_bag((dir / "odom_only.bag").string(), rosbag::bagmode::Read);
  bool identity = false;
  for (const rosbag::MessageInstance& m : rosbag::View(odom_bag, rosbag::TopicQuery("/tf_static")))
    for (const auto& t : m.instantiate<tf2_msgs::TFMessage>()->transforms)
      identity |= t.header.frame_id == "map" && t.child_frame_id == "odom" && fros::IsometryFromMsg(t.transform).isApprox(Isometry3::Identity());
  EXPECT_TRUE(identity);
}
