// Bag import and export against bags whose content is known message by message: one written
// here with the rosbag C++ API, one by python3-rosbag (tests/ros/write_bag.py, a different
// writer); an import -> export -> import round trip; bad bags through the real tool.
#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/Twist.h>
#include <gtest/gtest.h>
#include <nav_msgs/OccupancyGrid.h>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <sensor_msgs/CameraInfo.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/LaserScan.h>
#include <sensor_msgs/image_encodings.h>
#include <sensor_msgs/point_cloud2_iterator.h>
#include <tf2_msgs/TFMessage.h>

#include <opencv2/core.hpp>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>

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

namespace {

constexpr double kPoseTolM = 1e-12;      // planar positions: copied doubles
constexpr double kAngleTolRad = 1e-12;   // yaw through a quaternion and back
constexpr double kRigTolM = 1e-12;       // rig transforms through a quaternion and back
constexpr TimeNs kT0Ns = 100LL * kNsPerSecond;

fs::path FreshDir(const std::string& name) {
  const fs::path p = fs::path(FUSION_BINARY_DIR) / "test_ros" / name;
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

// Each test is its own ctest process, and ctest runs them two at a time: the command's output
// comes back through a pipe (fusion::test::RunCommand), never a shared file.
using fusion::test::RunCommand;

std::string Tool(const std::string& name) { return (fs::path(FUSION_BINARY_DIR) / "bin" / name).string(); }

::ros::Time Stamp(TimeNs t) {
  ::ros::Time s;
  s.fromNSec(static_cast<std::uint64_t>(t));
  return s;
}

geometry_msgs::Quaternion Yaw(double yaw) {
  geometry_msgs::Quaternion q;
  q.z = std::sin(yaw / 2);
  q.w = std::cos(yaw / 2);
  return q;
}

// ---- the bag written with the rosbag C++ API ------------------------------------------------
// Everything it holds, message by message, so the import can be compared with it.
struct CppBag {
  static constexpr int kW = 8, kH = 6;
  std::vector<sensor_msgs::Image> left_depth, right_depth, color;
  sensor_msgs::CameraInfo left_info, right_info, color_info;
  std::vector<sensor_msgs::LaserScan> scans;
  std::vector<nav_msgs::Odometry> odom;
  std::vector<geometry_msgs::PoseStamped> poses;
  std::vector<std::pair<TimeNs, geometry_msgs::Twist>> cmds;
  tf2_msgs::TFMessage tf_static;
  nav_msgs::OccupancyGrid map;

  CppBag() {
    auto info = [](const std::string& frame, const std::string& model, std::vector<double> D) {
      sensor_msgs::CameraInfo ci;
      ci.header.frame_id = frame;
      ci.width = kW;
      ci.height = kH;
      ci.distortion_model = model;
      ci.D = std::move(D);
      ci.K = {5.0, 0.0, 3.5, 0.0, 5.5, 2.5, 0.0, 0.0, 1.0};
      return ci;
    };
    left_info = info("cam_left_depth_optical_frame", "plumb_bob", {0.1, -0.05, 0.001, -0.002, 0.01});
    right_info = info("cam_right_depth_optical_frame", "equidistant", {0.01, -0.02, 0.003, -0.004});
    color_info = info("cam_left_color_optical_frame", "", {});
    for (int k = 0; k < 6; ++k) {
      const TimeNs t = kT0Ns + k * 33333333LL;
      sensor_msgs::Image l;
      l.header.stamp = Stamp(t);
      l.header.frame_id = left_info.header.frame_id;
      l.width = kW;
      l.height = kH;
      l.encoding = sensor_msgs::image_encodings::TYPE_16UC1;
      l.step = kW * 2;
      l.data.resize(l.step * kH);
      for (int p = 0; p < kW * kH; ++p) {
        const std::uint16_t v = p % 7 == 3 ? 0 : static_cast<std::uint16_t>(500 + 100 * k + 37 * p);
        std::memcpy(&l.data[2 * p], &v, 2);
      }
      left_depth.push_back(l);
      sensor_msgs::Image r = l;
      r.header.stamp = Stamp(t + 2000000);
      r.header.frame_id = right_info.header.frame_id;
      r.encoding = sensor_msgs::image_encodings::TYPE_32FC1;
      r.step = kW * 4;
      r.data.assign(r.step * kH, 0);
      for (int p = 0; p < kW * kH; ++p) {
        const float m = p % 5 == 1 ? std::nanf("") : 0.4f + 0.0137f * p + 0.05f * k;
        std::memcpy(&r.data[4 * p], &m, 4);
      }
      right_depth.push_back(r);
      sensor_msgs::Image c = l;
      c.header.frame_id = color_info.header.frame_id;
      c.encoding = sensor_msgs::image_encodings::RGB8;
      c.step = kW * 3;
      c.data.resize(c.step * kH);
      for (std::size_t i = 0; i < c.data.size(); ++i) c.data[i] = static_cast<std::uint8_t>((i * 7 + k * 11) % 256);
      color.push_back(c);
    }
    for (int k = 0; k < 12; ++k) {
      sensor_msgs::LaserScan s;
      s.header.stamp = Stamp(kT0Ns + k * 25000000LL);
      s.header.frame_id = "laser";
      s.angle_min = -2.0943951f;
      s.angle_increment = 0.0043633f;
      s.range_min = 0.02f;
      s.range_max = 30.0f;
      for (int i = 0; i < 60; ++i) s.ranges.push_back(0.3f + 0.011f * i + 0.002f * k);
      s.ranges[5] = std::numeric_limits<float>::infinity();
      s.ranges[6] = std::nanf("");
      s.ranges[7] = 45.0f;  // beyond range_max: kept as written, readers see no return
      if (k < 4) s.intensities.assign(s.ranges.size(), 100.0f + k);  // kept in extra.csv, NaN in the others
      scans.push_back(s);
    }
    for (int k = 0; k < 10; ++k) {
      nav_msgs::Odometry o;
      o.header.stamp = Stamp(kT0Ns + k * 50000000LL);
      o.header.frame_id = "odom";
      o.child_frame_id = "base_link";
      o.pose.pose.position.x = 0.123 * k;
      o.pose.pose.position.y = -0.045 * k;
      o.pose.pose.orientation = Yaw(0.3 * k - 1.2);
      o.twist.twist.linear.x = 0.25 + 0.01 * k;
      o.twist.twist.angular.z = -0.3 + 0.07 * k;
      odom.push_back(o);
      geometry_msgs::PoseStamped p;
      p.header.stamp = Stamp(kT0Ns + k * 100000000LL + 7);
      p.header.frame_id = "map";
      p.pose.position.x = 3.0 + 0.2 * k;
      p.pose.position.y = 1.0 - 0.1 * k;
      p.pose.orientation = Yaw(2.9 + 0.05 * k);  // crosses +-pi
      poses.push_back(p);
      geometry_msgs::Twist c;
      c.linear.x = 0.05 * k;
      c.angular.z = 0.5 - 0.1 * k;
      cmds.push_back({kT0Ns + k * 100000000LL + 11, c});
    }
    auto edge = [&](const std::string& parent, const std::string& child, double x, double y, double z,
                    const Eigen::Quaterniond& q) {
      geometry_msgs::TransformStamped t;
      t.header.stamp = Stamp(kT0Ns);
      t.header.frame_id = parent;
      t.child_frame_id = child;
      t.transform.translation.x = x;
      t.transform.translation.y = y;
      t.transform.translation.z = z;
      t.transform.rotation.x = q.x();
      t.transform.rotation.y = q.y();
      t.transform.rotation.z = q.z();
      t.transform.rotation.w = q.w();
      tf_static.transforms.push_back(t);
    };
    const Eigen::Quaterniond optical(0.5, -0.5, 0.5, -0.5);  // w x y z: z forward, x right, y down
    edge("base_link", "laser", 0.1, 0.0, 0.3, Eigen::Quaterniond::Identity());
    edge("base_link", "cam_left_link", 0.15, 0.1, 0.25,
         Eigen::Quaterniond(Eigen::AngleAxisd(0.6, Vec3::UnitZ()) * Eigen::AngleAxisd(-0.26, Vec3::UnitY())));
    edge("cam_left_link", "cam_left_depth_optical_frame", 0.0, 0.0, 0.0, optical);
    edge("cam_left_link", "cam_left_color_optical_frame", 0.0, 0.015, 0.0, optical);
    edge("base_link", "cam_right_depth_optical_frame", 0.15, -0.1, 0.25,
         Eigen::Quaterniond(Eigen::AngleAxisd(-0.6, Vec3::UnitZ())) * optical);
    map.header.stamp = Stamp(kT0Ns);
    map.header.frame_id = "map";
    map.info.resolution = 0.05f;
    map.info.width = 5;
    map.info.height = 4;
    map.info.origin.position.x = -1.0;
    map.info.origin.position.y = 2.0;
    map.info.origin.orientation.w = 1.0;
    for (int i = 0; i < 20; ++i) map.data.push_back(static_cast<std::int8_t>(i % 3 == 0 ? 100 : (i % 3 == 1 ? 0 : -1)));
  }

  void Write(const fs::path& path, rosbag::CompressionType compression) const {
    rosbag::Bag bag(path.string(), rosbag::bagmode::Write);
    bag.setCompression(compression);
    bag.write("/tf_static", Stamp(kT0Ns), tf_static);
    bag.write("/map", Stamp(kT0Ns), map);
    for (std::size_t k = 0; k < left_depth.size(); ++k) {
      sensor_msgs::CameraInfo li = left_info, ri = right_info, ci = color_info;
      li.header.stamp = left_depth[k].header.stamp;
      ri.header.stamp = right_depth[k].header.stamp;
      ci.header.stamp = color[k].header.stamp;
      bag.write("/cam_left/depth/image_rect_raw", left_depth[k].header.stamp, left_depth[k]);
      bag.write("/cam_left/depth/camera_info", li.header.stamp, li);
      bag.write("/cam_right/depth/image_rect_raw", right_depth[k].header.stamp, right_depth[k]);
      bag.write("/cam_right/depth/camera_info", ri.header.stamp, ri);
      bag.write("/cam_left/color/image_raw", color[k].header.stamp, color[k]);
      bag.write("/cam_left/color/camera_info", ci.header.stamp, ci);
    }
    for (const auto& s : scans) bag.write("/scan", s.header.stamp, s);
    for (const auto& o : odom) bag.write("/odom", o.header.stamp, o);
    for (const auto& p : poses) bag.write("/slam/pose", p.header.stamp, p);
    for (const auto& [t, c] : cmds) bag.write("/cmd_vel", Stamp(t), c);
    bag.close();
  }
};

double YawOf(const geometry_msgs::Quaternion& q) {
  return std::atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z));
}

void ExpectSameFloat(float a, float b, const std::string& what) {
  if (std::isnan(a)) EXPECT_TRUE(std::isnan(b)) << what;
  else EXPECT_EQ(a, b) << what;
}

Isometry3 FromTf(const geometry_msgs::Transform& t) {
  Isometry3 T = Isometry3::Identity();
  T.linear() = Eigen::Quaterniond(t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z).normalized().toRotationMatrix();
  T.translation() = Vec3(t.translation.x, t.translation.y, t.translation.z);
  return T;
}

// Checks an imported log against the C++ bag, message by message.
void ExpectLogHoldsCppBag(const fs::path& root, const CppBag& truth) {
  const io::LogDir log = io::LogDir::Open(root);
  // Depth, 16UC1: copied.
  const auto left = io::ReadImageStream(log.StreamDir("cam_left_depth"));
  ASSERT_EQ(left.size(), truth.left_depth.size());
  for (std::size_t k = 0; k < left.size(); ++k) {
    EXPECT_EQ(left[k].t_ns, fros::FromRosTime(truth.left_depth[k].header.stamp));
    const cv::Mat d = io::ReadDepthImage(log.ImagePath("cam_left_depth", left[k].filename));
    ASSERT_EQ(d.cols, CppBag::kW);
    for (int p = 0; p < CppBag::kW * CppBag::kH; ++p) {
      std::uint16_t v;
      std::memcpy(&v, &truth.left_depth[k].data[2 * p], 2);
      EXPECT_EQ(d.at<std::uint16_t>(p / CppBag::kW, p % CppBag::kW), v) << "frame " << k << " pixel " << p;
    }
  }
  // Depth, 32FC1 metres -> millimetres; NaN -> 0.
  const auto right = io::ReadImageStream(log.StreamDir("cam_right_depth"));
  ASSERT_EQ(right.size(), truth.right_depth.size());
  for (std::size_t k = 0; k < right.size(); ++k) {
    EXPECT_EQ(right[k].t_ns, fros::FromRosTime(truth.right_depth[k].header.stamp));
    const cv::Mat d = io::ReadDepthImage(log.ImagePath("cam_right_depth", right[k].filename));
    for (int p = 0; p < CppBag::kW * CppBag::kH; ++p) {
      float m;
      std::memcpy(&m, &truth.right_depth[k].data[4 * p], 4);
      const int expected = std::isnan(m) ? 0 : static_cast<int>(std::lround(static_cast<double>(m) / 0.001));
      EXPECT_EQ(d.at<std::uint16_t>(p / CppBag::kW, p % CppBag::kW), expected) << "frame " << k << " pixel " << p;
    }
  }
  // Colour, rgb8 -> BGR.
  const auto color = io::ReadImageStream(log.StreamDir("cam_left_color"));
  ASSERT_EQ(color.size(), truth.color.size());
  for (std::size_t k = 0; k < color.size(); ++k) {
    const cv::Mat c = io::ReadImage(log.ImagePath("cam_left_color", color[k].filename));
    ASSERT_EQ(c.type(), CV_8UC3);
    for (int p = 0; p < CppBag::kW * CppBag::kH; ++p) {
      const cv::Vec3b bgr = c.at<cv::Vec3b>(p / CppBag::kW, p % CppBag::kW);
      EXPECT_EQ(bgr[0], truth.color[k].data[3 * p + 2]);
      EXPECT_EQ(bgr[1], truth.color[k].data[3 * p + 1]);
      EXPECT_EQ(bgr[2], truth.color[k].data[3 * p + 0]);
    }
  }
  // Intrinsics and distortion models.
  const auto& ls = log.rig.Sensor("cam_left_depth");
  EXPECT_EQ(ls.type, io::StreamType::kDepth);
  ASSERT_TRUE(ls.camera);
  EXPECT_EQ(ls.camera->distortion, DistortionModel::kRadTan);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(ls.camera->coeffs[i], truth.left_info.D[i]);
  EXPECT_EQ(ls.camera->fx, 5.0);
  EXPECT_EQ(ls.camera->fy, 5.5);
  EXPECT_EQ(ls.camera->cx, 3.5);
  EXPECT_EQ(ls.camera->cy, 2.5);
  EXPECT_EQ(ls.camera->width, CppBag::kW);
  EXPECT_EQ(ls.depth_scale, 0.001);
  const auto& rs = log.rig.Sensor("cam_right_depth");
  ASSERT_TRUE(rs.camera);
  EXPECT_EQ(rs.camera->distortion, DistortionModel::kEquidistant);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(rs.camera->coeffs[i], truth.right_info.D[i]);
  const auto& cs = log.rig.Sensor("cam_left_color");
  EXPECT_EQ(cs.type, io::StreamType::kCamera);
  ASSERT_TRUE(cs.camera);
  EXPECT_EQ(cs.camera->distortion, DistortionModel::kNone);
  // Scans: bit for bit.
  const auto scans = io::ReadScanStream(log.StreamDir("scan"));
  ASSERT_EQ(scans.size(), truth.scans.size());
  for (std::size_t k = 0; k < scans.size(); ++k) {
    const auto& s = truth.scans[k];
    EXPECT_EQ(scans[k].t_ns, fros::FromRosTime(s.header.stamp));
    EXPECT_EQ(static_cast<float>(scans[k].angle_min_rad), s.angle_min);
    EXPECT_EQ(static_cast<float>(scans[k].angle_increment_rad), s.angle_increment);
    EXPECT_EQ(static_cast<float>(scans[k].range_min_m), s.range_min);
    EXPECT_EQ(static_cast<float>(scans[k].range_max_m), s.range_max);
    ASSERT_EQ(scans[k].ranges_m.size(), s.ranges.size());
    for (std::size_t i = 0; i < s.ranges.size(); ++i) ExpectSameFloat(s.ranges[i], scans[k].ranges_m[i], "beam " + std::to_string(i));
    EXPECT_FALSE(scans[k].IsReturn(7));
  }
  const auto odom = io::ReadOdometryStream(log.StreamDir("odom"));
  ASSERT_EQ(odom.size(), truth.odom.size());
  for (std::size_t k = 0; k < odom.size(); ++k) {
    const auto& o = truth.odom[k];
    EXPECT_EQ(odom[k].t_ns, fros::FromRosTime(o.header.stamp));
    EXPECT_NEAR(odom[k].pose.x, o.pose.pose.position.x, kPoseTolM);
    EXPECT_NEAR(odom[k].pose.y, o.pose.pose.position.y, kPoseTolM);
    EXPECT_NEAR(WrapAngle(odom[k].pose.theta - YawOf(o.pose.pose.orientation)), 0.0, kAngleTolRad);
    EXPECT_EQ(odom[k].v_mps, o.twist.twist.linear.x);
    EXPECT_EQ(odom[k].omega_radps, o.twist.twist.angular.z);
  }
  const auto poses = io::ReadPoseStream(log.StreamDir("slam_pose"));
  ASSERT_EQ(poses.size(), truth.poses.size());
  for (std::size_t k = 0; k < poses.size(); ++k) {
    EXPECT_EQ(poses[k].t_ns, fros::FromRosTime(truth.poses[k].header.stamp));
    EXPECT_NEAR(poses[k].pose.x, truth.poses[k].pose.position.x, kPoseTolM);
    EXPECT_NEAR(poses[k].pose.y, truth.poses[k].pose.position.y, kPoseTolM);
    EXPECT_NEAR(WrapAngle(poses[k].pose.theta - YawOf(truth.poses[k].pose.orientation)), 0.0, kAngleTolRad);
  }
  const auto cmds = io::ReadCmdVelStream(log.StreamDir("cmd_vel"));
  ASSERT_EQ(cmds.size(), truth.cmds.size());
  for (std::size_t k = 0; k < cmds.size(); ++k) {
    EXPECT_EQ(cmds[k].t_ns, truth.cmds[k].first);  // Twist has no header: the bag time
    EXPECT_EQ(cmds[k].v_mps, truth.cmds[k].second.linear.x);
    EXPECT_EQ(cmds[k].omega_radps, truth.cmds[k].second.angular.z);
  }
  // /tf_static: every edge, and the sensors placed under their message frames.
  const TransformTree tree = log.rig.Tree();
  for (const auto& t : truth.tf_static.transforms) {
    const Isometry3 T = tree.T(t.header.frame_id, t.child_frame_id);
    EXPECT_TRUE(T.matrix().isApprox(FromTf(t.transform).matrix(), kRigTolM)) << t.child_frame_id;
  }
  const Isometry3 T_base_depth = tree.T("base_link", "cam_left_depth");
  const Isometry3 T_expected = FromTf(truth.tf_static.transforms[1].transform) * FromTf(truth.tf_static.transforms[2].transform);
  EXPECT_TRUE(T_base_depth.matrix().isApprox(T_expected.matrix(), kRigTolM));
  EXPECT_TRUE(tree.T("laser", "scan").matrix().isApprox(Mat4::Identity(), kRigTolM));
  // The static map, cell by cell.
  ASSERT_TRUE(log.MapYaml());
  const io::OccupancyGrid grid = io::ReadMap(*log.MapYaml());
  EXPECT_EQ(grid.width, 5);
  EXPECT_EQ(grid.height, 4);
  EXPECT_EQ(static_cast<float>(grid.resolution_m), truth.map.info.resolution);
  EXPECT_NEAR(grid.origin.x, -1.0, kPoseTolM);
  EXPECT_NEAR(grid.origin.y, 2.0, kPoseTolM);
  EXPECT_EQ(grid.data, truth.map.data);
}

// The same check over two logs: every stream, record and pixel equal.
void ExpectSameLogs(const fs::path& a_root, const fs::path& b_root) {
  const io::LogDir a = io::LogDir::Open(a_root), b = io::LogDir::Open(b_root);
  ASSERT_EQ(a.rig.sensors.size(), b.rig.sensors.size());
  for (const auto& [name, sa] : a.rig.sensors) {
    SCOPED_TRACE(name);
    const io::SensorSpec& sb = b.rig.Sensor(name);
    ASSERT_EQ(sa.type, sb.type);
    const fs::path da = a.StreamDir(name), db = b.StreamDir(name);
    switch (sa.type) {
      case io::StreamType::kCamera:
      case io::StreamType::kDepth: {
        ASSERT_TRUE(sa.camera && sb.camera);
        EXPECT_EQ(sa.camera->distortion, sb.camera->distortion);
        EXPECT_EQ(sa.camera->coeffs, sb.camera->coeffs);
        EXPECT_EQ(sa.camera->K(), sb.camera->K());
        EXPECT_EQ(sa.depth_scale, sb.depth_scale);
        const auto ia = io::ReadImageStream(da), ib = io::ReadImageStream(db);
        ASSERT_EQ(ia.size(), ib.size());
        for (std::size_t k = 0; k < ia.size(); ++k) {
          EXPECT_EQ(ia[k].t_ns, ib[k].t_ns);
          const cv::Mat ma = sa.type == io::StreamType::kDepth ? io::ReadDepthImage(a.ImagePath(name, ia[k].filename))
                                                               : io::ReadImage(a.ImagePath(name, ia[k].filename));
          const cv::Mat mb = sa.type == io::StreamType::kDepth ? io::ReadDepthImage(b.ImagePath(name, ib[k].filename))
                                                               : io::ReadImage(b.ImagePath(name, ib[k].filename));
          ASSERT_EQ(ma.type(), mb.type());
          EXPECT_EQ(cv::norm(ma, mb, cv::NORM_INF), 0.0) << "frame " << k;
        }
        break;
      }
      case io::StreamType::kScan: {
        const auto ra = io::ReadScanStream(da), rb = io::ReadScanStream(db);
        ASSERT_EQ(ra.size(), rb.size());
        for (std::size_t k = 0; k < ra.size(); ++k) {
          EXPECT_EQ(ra[k].t_ns, rb[k].t_ns);
          EXPECT_EQ(ra[k].angle_min_rad, rb[k].angle_min_rad);
          EXPECT_EQ(ra[k].angle_increment_rad, rb[k].angle_increment_rad);
          EXPECT_EQ(ra[k].range_min_m, rb[k].range_min_m);
          EXPECT_EQ(ra[k].range_max_m, rb[k].range_max_m);
          ASSERT_EQ(ra[k].ranges_m.size(), rb[k].ranges_m.size());
          for (std::size_t i = 0; i < ra[k].ranges_m.size(); ++i) ExpectSameFloat(ra[k].ranges_m[i], rb[k].ranges_m[i], "beam");
        }
        break;
      }
      case io::StreamType::kOdometry: {
        const auto ra = io::ReadOdometryStream(da), rb = io::ReadOdometryStream(db);
        ASSERT_EQ(ra.size(), rb.size());
        for (std::size_t k = 0; k < ra.size(); ++k) {
          EXPECT_EQ(ra[k].t_ns, rb[k].t_ns);
          EXPECT_NEAR(ra[k].pose.x, rb[k].pose.x, kPoseTolM);
          EXPECT_NEAR(ra[k].pose.y, rb[k].pose.y, kPoseTolM);
          EXPECT_NEAR(WrapAngle(ra[k].pose.theta - rb[k].pose.theta), 0.0, kAngleTolRad);
          EXPECT_EQ(ra[k].v_mps, rb[k].v_mps);
          EXPECT_EQ(ra[k].omega_radps, rb[k].omega_radps);
        }
        break;
      }
      case io::StreamType::kPose: {
        const auto ra = io::ReadPoseStream(da), rb = io::ReadPoseStream(db);
        ASSERT_EQ(ra.size(), rb.size());
        for (std::size_t k = 0; k < ra.size(); ++k) {
          EXPECT_EQ(ra[k].t_ns, rb[k].t_ns);
          EXPECT_NEAR(ra[k].pose.x, rb[k].pose.x, kPoseTolM);
          EXPECT_NEAR(ra[k].pose.y, rb[k].pose.y, kPoseTolM);
          EXPECT_NEAR(WrapAngle(ra[k].pose.theta - rb[k].pose.theta), 0.0, kAngleTolRad);
        }
        break;
      }
      case io::StreamType::kCmdVel: {
        const auto ra = io::ReadCmdVelStream(da), rb = io::ReadCmdVelStream(db);
        ASSERT_EQ(ra.size(), rb.size());
        for (std::size_t k = 0; k < ra.size(); ++k) {
          EXPECT_EQ(ra[k].t_ns, rb[k].t_ns);
          EXPECT_EQ(ra[k].v_mps, rb[k].v_mps);
          EXPECT_EQ(ra[k].omega_radps, rb[k].omega_radps);
        }
        break;
      }
      case io::StreamType::kTracks: ADD_FAILURE() << "bags carry no tracks streams"; break;
    }
  }
  const TransformTree ta = a.rig.Tree(), tb = b.rig.Tree();
  for (const auto& e : ta.Edges()) {
    const Isometry3 T = tb.T(e.parent, e.child);
    EXPECT_TRUE(T.matrix().isApprox(e.T_parent_child.matrix(), kRigTolM)) << e.parent << " -> " << e.child;
  }
  EXPECT_EQ(ta.Edges().size(), tb.Edges().size());
  ASSERT_EQ(a.MapYaml().has_value(), b.MapYaml().has_value());
  if (a.MapYaml()) {
    EXPECT_EQ(io::ReadMap(*a.MapYaml()).data, io::ReadMap(*b.MapYaml()).data);
  }
}

fs::path ImportWithLibrary(const fs::path& bag, const fs::path& out) {
  fs::create_directories(out);
  const fros::BagInfo info = fros::InspectBag(bag);
  fros::ImportBag(bag, fros::AutoMapping(info), out);
  return out;
}

}  // namespace

TEST(RosBagImport, CppWrittenBagMessageByMessage) {
  const fs::path dir = FreshDir("cpp");
  const CppBag truth;
  for (auto [name, compression] : {std::pair{"none", rosbag::compression::Uncompressed},
                                   std::pair{"lz4", rosbag::compression::LZ4}, std::pair{"bz2", rosbag::compression::BZ2}}) {
    SCOPED_TRACE(name);
    const fs::path bag = dir / (std::string(name) + ".bag");
    truth.Write(bag, compression);
    const fros::BagInfo info = fros::InspectBag(bag);
    const fros::TopicMapping m = fros::AutoMapping(info);
    std::vector<std::string> names;
    for (const auto& s : m.streams) names.push_back(s.stream);
    EXPECT_EQ(names, (std::vector<std::string>{"cam_left_color", "cam_left_depth", "cam_right_depth", "cmd_vel", "odom",
                                               "scan", "slam_pose"}));
    EXPECT_FALSE(m.pose_from_tf);
    ASSERT_TRUE(m.map);
    EXPECT_EQ(*m.map, "/map");
    ExpectLogHoldsCppBag(ImportWithLibrary(bag, dir / (std::string(name) + "_log")), truth);
  }
  // Intensities are kept beside the scan stream (extra.csv): bit for bit where the bag had them,
  // NaN in the scans that had none.
  const fs::path out = dir / "intensities_log";
  fs::create_directories(out);
  const fs::path bag = dir / "none.bag";
  const fros::ImportResult result = fros::ImportBag(bag, fros::AutoMapping(fros::InspectBag(bag)), out);
  const auto scan = std::find_if(result.streams.begin(), result.streams.end(),
                                 [](const fros::StreamSummary& s) { return s.stream == "scan"; });
  ASSERT_NE(scan, result.streams.end());
  EXPECT_EQ(scan->scans_with_intensities, 4u);
  const auto scans = io::ReadScanStream(out / "scan");
  const auto extras = io::ReadScanExtras(out / "scan", scans);
  ASSERT_EQ(extras.size(), truth.scans.size());
  for (std::size_t k = 0; k < extras.size(); ++k) {
    ASSERT_EQ(extras[k].intensities.size(), truth.scans[k].ranges.size());
    for (std::size_t i = 0; i < extras[k].intensities.size(); ++i) {
      if (k < 4) EXPECT_EQ(extras[k].intensities[i], truth.scans[k].intensities[i]);
      else EXPECT_TRUE(std::isnan(extras[k].intensities[i]));
    }
  }
}

TEST(RosBagImport, PythonWrittenBagMessageByMessage) {
  const fs::path dir = FreshDir("python");
  std::string out;
  ASSERT_EQ(RunCommand("/usr/bin/python3 " FUSION_SOURCE_DIR "/tests/ros/write_bag.py " + (dir / "py.bag").string() + " closed", &out), 0) << out;
  const fs::path log_dir = dir / "log";
  ASSERT_EQ(RunCommand(Tool("fusion-import") + " --bag " + (dir / "py.bag").string() + " --out " + log_dir.string(), &out), 0) << out;
  EXPECT_NE(out.find("camera_depth: {topic: /camera/depth/image_rect_raw, type: depth"), std::string::npos) << out;
  const io::LogDir log = io::LogDir::Open(log_dir);
  // The formulas of write_bag.py.
  const auto scans = io::ReadScanStream(log.StreamDir("scan"));
  ASSERT_EQ(scans.size(), 40u);
  for (int k = 0; k < 40; ++k) {
    EXPECT_EQ(scans[k].t_ns, kT0Ns + k * 25000000LL);  // header stamp, not the bag time (+1 us)
    EXPECT_EQ(static_cast<float>(scans[k].angle_min_rad), static_cast<float>(-2.0944));
    ASSERT_EQ(scans[k].ranges_m.size(), 100u);
    for (int i = 0; i < 100; ++i) {
      if (i == 7) EXPECT_TRUE(std::isinf(scans[k].ranges_m[i]));
      else if (i == 9) EXPECT_TRUE(std::isnan(scans[k].ranges_m[i]));
      else EXPECT_EQ(scans[k].ranges_m[i], static_cast<float>(0.5 + 0.01 * i + 0.001 * k)) << k << " " << i;
    }
  }
  const auto odom = io::ReadOdometryStream(log.StreamDir("odom"));
  ASSERT_EQ(odom.size(), 20u);
  for (int k = 0; k < 20; ++k) {
    EXPECT_EQ(odom[k].t_ns, kT0Ns + k * 50000000LL);
    EXPECT_NEAR(odom[k].pose.x, 0.1 * k, kPoseTolM);
    EXPECT_NEAR(odom[k].pose.y, 0.05 * k, kPoseTolM);
    EXPECT_NEAR(odom[k].pose.theta, 0.01 * k, kAngleTolRad);
    EXPECT_EQ(odom[k].v_mps, 0.2);
    EXPECT_EQ(odom[k].omega_radps, 0.1);
  }
  const auto depth = io::ReadImageStream(log.StreamDir("camera_depth"));
  ASSERT_EQ(depth.size(), 5u);
  for (int k = 0; k < 5; ++k) {
    const cv::Mat d = io::ReadDepthImage(log.ImagePath("camera_depth", depth[k].filename));
    for (int p = 0; p < 12; ++p) EXPECT_EQ(d.at<std::uint16_t>(p / 4, p % 4), 1000 + 10 * k + p);
  }
  const auto& cam = log.rig.Sensor("camera_depth");
  ASSERT_TRUE(cam.camera);
  EXPECT_EQ(cam.camera->distortion, DistortionModel::kRadTan);
  EXPECT_EQ(cam.camera->coeffs, (std::array<double, 8>{0.1, -0.2, 0.001, 0.002, 0.05}));
  EXPECT_EQ(cam.camera->fy, 301.0);
  const auto cmds = io::ReadCmdVelStream(log.StreamDir("cmd_vel"));
  ASSERT_EQ(cmds.size(), 10u);
  for (int k = 0; k < 10; ++k) {
    EXPECT_EQ(cmds[k].t_ns, kT0Ns + k * 100000000LL + 5);
    EXPECT_EQ(cmds[k].v_mps, 0.01 * k);
    EXPECT_EQ(cmds[k].omega_radps, -0.02 * k);
  }
  // The camera's optical frame from /tf_static: z forward = base_link x.
  const Isometry3 T_base_cam = log.rig.Tree().T("base_link", "camera_depth");
  EXPECT_TRUE((T_base_cam.linear() * Vec3::UnitZ()).isApprox(Vec3::UnitX(), kRigTolM));
  EXPECT_TRUE(T_base_cam.translation().isApprox(Vec3(0.2, 0.05, 0.25), kRigTolM));
  EXPECT_TRUE(log.rig.Tree().T("base_link", "scan").translation().isApprox(Vec3(0.1, 0.0, 0.3), kRigTolM));
}

TEST(RosBagImport, PoseFromTfChainMapOdomBaseLink) {
  const fs::path dir = FreshDir("tf");
  const fs::path bag_path = dir / "tf.bag";
  const Pose2 map_odom{1.0, 2.0, 0.5};
  {
    rosbag::Bag bag(bag_path.string(), rosbag::bagmode::Write);
    auto tf = [&](const std::string& parent, const std::string& child, TimeNs t, const Pose2& p) {
      tf2_msgs::TFMessage m;
      geometry_msgs::TransformStamped s;
      s.header.stamp = Stamp(t);
      s.header.frame_id = parent;
      s.child_frame_id = child;
      s.transform.translation.x = p.x;
      s.transform.translation.y = p.y;
      s.transform.rotation = Yaw(p.theta);
      m.transforms.push_back(s);
      bag.write("/tf", Stamp(t), m);
    };
    for (int k = 0; k <= 10; ++k) {
      if (k % 2 == 0) tf("map", "odom", kT0Ns + k * 50000000LL, map_odom);
      tf("odom", "base_link", kT0Ns + k * 50000000LL, Pose2{0.1 * k, 0.0, 0.02 * k});
    }
    tf("odom", "base_link", kT0Ns + 11 * 50000000LL, Pose2{1.1, 0.0, 0.22});  // after the last map -> odom
    bag.close();
  }
  const fros::BagInfo info = fros::InspectBag(bag_path);
  const fros::TopicMapping m = fros::AutoMapping(info);
  ASSERT_TRUE(m.pose_from_tf);
  fs::create_directories(dir / "log");
  const fros::ImportResult r = fros::ImportBag(bag_path, m, dir / "log");
  EXPECT_EQ(r.warnings.size(), 1u);  // the last odom -> base_link has no map -> odom after it
  const auto poses = io::ReadPoseStream(dir / "log" / "pose");
  ASSERT_EQ(poses.size(), 11u);
  for (int k = 0; k <= 10; ++k) {
    const Pose2 expected = map_odom * Pose2{0.1 * k, 0.0, 0.02 * k};
    EXPECT_EQ(poses[k].t_ns, kT0Ns + k * 50000000LL);
    EXPECT_NEAR(poses[k].pose.x, expected.x, 1e-9);
    EXPECT_NEAR(poses[k].pose.y, expected.y, 1e-9);
    EXPECT_NEAR(WrapAngle(poses[k].pose.theta - expected.theta), 0.0, 1e-9);
  }
}

TEST(RosBagRoundTrip, ImportExportImportIsLossless) {
  const fs::path dir = FreshDir("roundtrip");
  const CppBag truth;
  truth.Write(dir / "in.bag", rosbag::compression::LZ4);
  const fs::path log1 = ImportWithLibrary(dir / "in.bag", dir / "log1");
  // A costmap layer beside the log, as fusion-project writes it.
  io::OccupancyGrid layer;
  layer.width = 3;
  layer.height = 2;
  layer.resolution_m = 0.1;
  layer.origin = {0.5, -0.5, 0.0};
  layer.data = {0, 100, -1, 100, 0, 0};
  io::WriteMap(log1 / "costmap" / "final" / "fused.yaml", layer);

  std::string out;
  const fs::path bag2 = dir / "out.bag";
  ASSERT_EQ(RunCommand(Tool("fusion-export") + " --log " + log1.string() + " --out " + bag2.string(), &out), 0) << out;
  const fs::path log2 = dir / "log2";
  ASSERT_EQ(RunCommand(Tool("fusion-import") + " --quiet --bag " + bag2.string() + " --out " + log2.string(), &out), 0) << out;
  ExpectSameLogs(log1, log2);
  ExpectLogHoldsCppBag(log2, truth);

  // The costmap, read back with rosbag itself.
  rosbag::Bag bag(bag2.string(), rosbag::bagmode::Read);
  rosbag::View view(bag, rosbag::TopicQuery("/costmap/fused"));
  ASSERT_EQ(view.size(), 1u);
  const auto grid = view.begin()->instantiate<nav_msgs::OccupancyGrid>();
  ASSERT_TRUE(grid);
  EXPECT_EQ(grid->data, layer.data);
  EXPECT_EQ(grid->info.width, 3u);
  EXPECT_EQ(grid->header.frame_id, "map");
  // /tf_static is latched, as a recorder of a latched publisher writes it.
  rosbag::View tf_view(bag, rosbag::TopicQuery("/tf_static"));
  ASSERT_EQ(tf_view.size(), 1u);
  const auto header = tf_view.begin()->getConnectionHeader();
  ASSERT_TRUE(header);
  EXPECT_EQ((*header)["latching"], "1");
  // And a different reader (python3-rosbag) agrees on the message count.
  rosbag::View all(bag);
  ASSERT_EQ(RunCommand("/usr/bin/python3 -c \"import rosbag; print(rosbag.Bag('" + bag2.string() + "').get_message_count())\"", &out), 0) << out;
  EXPECT_EQ(std::stoul(out), all.size());
}

TEST(RosBagImport, UnindexedBagExits2AndSaysReindex) {
  const fs::path dir = FreshDir("unindexed");
  std::string out;
  ASSERT_EQ(RunCommand("/usr/bin/python3 " FUSION_SOURCE_DIR "/tests/ros/write_bag.py " + (dir / "cut.bag").string() + " unindexed", &out), 0) << out;
  ASSERT_EQ(RunCommand(Tool("fusion-import") + " --bag " + (dir / "cut.bag").string() + " --out " + (dir / "log").string(), &out), 2) << out;
  EXPECT_NE(out.find("unindexed"), std::string::npos) << out;
  EXPECT_NE(out.find("rosbag reindex"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir / "log"));
}

// Issue 20, item 7: bags whose log the tools' readers refuse (a TF cycle, a map of infinite
// resolution, NaN scan angles, a beam count that changes) were imported with exit 0; each is
// refused, naming the bag and the topic (and message), and no log is left.
TEST(RosBagImport, BagsWhoseLogTheReadersWouldRefuseExit2NamingTopicAndMessage) {
  const fs::path dir = FreshDir("refused");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"tf_cycle", ".bag: /tf_static: the transforms close a cycle ("},
      {"nan_angle", ".bag: /scan message #3: sensor_msgs/LaserScan angle_min is nan"},
      {"beam_count", ".bag: /scan message #5: 86 ranges, the topic's first scan had 100"},
      {"map_inf", ".bag: /map message #0: OccupancyGrid resolution inf m is outside [0.001"},
  };
  for (const auto& [mode, expect] : cases) {
    SCOPED_TRACE(mode);
    const fs::path bag = dir / (mode + ".bag");
    std::string out;
    ASSERT_EQ(RunCommand("/usr/bin/python3 " FUSION_SOURCE_DIR "/tests/ros/write_bag.py " + bag.string() +
                             " " + mode,
                         &out),
              0)
        << out;
    const std::string before = io::ReadTextFile(bag);
    ASSERT_EQ(RunCommand(Tool("fusion-import") + " --quiet --bag " + bag.string() + " --out " +
                             (dir / mode).string(),
                         &out),
              2)
        << out;
    EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
    EXPECT_EQ(out.rfind("fusion-import: " + bag.string(), 0), 0u) << out;
    EXPECT_NE(out.find(expect), std::string::npos) << out;
    EXPECT_FALSE(fs::exists(dir / mode));
    EXPECT_EQ(io::ReadTextFile(bag), before);
  }
}

TEST(RosBagImport, TruncatedBagExits2AndLeavesNothing) {
  const fs::path dir = FreshDir("truncated");
  CppBag().Write(dir / "full.bag", rosbag::compression::Uncompressed);
  const auto size = fs::file_size(dir / "full.bag");
  fs::copy_file(dir / "full.bag", dir / "cut.bag");
  fs::resize_file(dir / "cut.bag", size / 2);
  std::string out;
  ASSERT_EQ(RunCommand(Tool("fusion-import") + " --bag " + (dir / "cut.bag").string() + " --out " + (dir / "log").string(), &out), 2) << out;
  EXPECT_NE(out.find("truncated"), std::string::npos) << out;
  EXPECT_NE(out.find("rosbag reindex"), std::string::npos) << out;
  for (const auto& e : fs::directory_iterator(dir)) EXPECT_EQ(e.path().filename().string().find("log"), std::string::npos) << e.path();
  // Not a bag at all.
  std::ofstream(dir / "text.bag") << "hello\n";
  ASSERT_EQ(RunCommand(Tool("fusion-import") + " --bag " + (dir / "text.bag").string() + " --out " + (dir / "log").string(), &out), 2) << out;
  ASSERT_EQ(RunCommand(Tool("fusion-import") + " --bag " + (dir / "missing.bag").string() + " --out " + (dir / "log").string(), &out), 2) << out;
  EXPECT_NE(out.find("missing.bag"), std::string::npos) << out;
}

// The top-level records of a ROS 1 bag (format 2.0: "#ROSBAG V2.0\n", then <header_len u32>
// <header: <field_len u32><name>=<value>...><data_len u32><data>), read here independently of
// the importer, to patch the lengths and counts the hostile-input tests corrupt.
struct BagRecord {
  std::size_t pos = 0;  // of header_len; data_len is at pos + 4 + header_len
  std::uint32_t header_len = 0;
  std::uint8_t op = 0;
  std::map<std::string, std::size_t> value_pos;  // where each field's value starts
};
std::vector<BagRecord> TopLevelRecords(const std::string& bag) {
  auto u32 = [&](std::size_t at) {
    std::uint32_t v;
    std::memcpy(&v, bag.data() + at, 4);
    return v;
  };
  std::vector<BagRecord> out;
  for (std::size_t pos = 13; pos + 8 <= bag.size();) {
    BagRecord r;
    r.pos = pos;
    r.header_len = u32(pos);
    for (std::size_t f = pos + 4; f < pos + 4 + r.header_len;) {
      const std::uint32_t len = u32(f);
      const std::string field = bag.substr(f + 4, len);
      const std::size_t eq = field.find('=');
      r.value_pos[field.substr(0, eq)] = f + 4 + eq + 1;
      if (field.substr(0, eq) == "op") r.op = static_cast<std::uint8_t>(field[eq + 1]);
      f += 4 + len;
    }
    out.push_back(r);
    pos += 4 + r.header_len + 4 + u32(pos + 4 + r.header_len);
  }
  return out;
}

// Issue 20: a record length, header length or index count of 0xFFFFFFFF made rosbag allocate the
// 4 GiB it claims (under a memory cap: Buffer::ensureCapacity asserts, the process aborts). Each
// is bad input now, exit 2 naming the bag, checked before rosbag reads it; run under a 2 GB cap.
// `bad` written as dir/name and imported under a 2 GB address-space cap: exit 2, one line naming
// the bag, no log left.
void ExpectImportRefusedUnderACap(const fs::path& dir, const std::string& name, const std::string& bad) {
  std::ofstream(dir / name, std::ios::binary) << bad;
  std::string out;
  EXPECT_EQ(RunCommand("ulimit -v 2000000 && " + Tool("fusion-import") + " --quiet --bag " +
                           (dir / name).string() + " --out " + (dir / "log").string(),
                       &out),
            2)
      << name << ": " << out;
  EXPECT_NE(out.find(name), std::string::npos) << out;
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), 1) << out;
  EXPECT_FALSE(fs::exists(dir / "log"));
}

TEST(RosBagImport, HugeRecordLengthsAndCountsExit2UnderAMemoryCap) {
  const fs::path dir = FreshDir("huge_lengths");
  constexpr std::uint8_t kIndexData = 0x04, kConnection = 0x07;
  for (const auto compression : {rosbag::compression::Uncompressed, rosbag::compression::LZ4}) {
    const fs::path good = dir / "good.bag";
    CppBag().Write(good, compression);
    const std::string bytes = io::ReadTextFile(good);
    const std::vector<BagRecord> records = TopLevelRecords(bytes);
    struct Patch {
      std::uint8_t op;
      std::string what;  // header_len, data_len or a field
    };
    for (const Patch& p :
         {Patch{kConnection, "header_len"}, Patch{kConnection, "data_len"}, Patch{kIndexData, "header_len"},
          Patch{kIndexData, "data_len"}, Patch{kIndexData, "count"}}) {
      const auto r =
          std::find_if(records.begin(), records.end(), [&](const BagRecord& x) { return x.op == p.op; });
      ASSERT_NE(r, records.end());
      const std::size_t at = p.what == "header_len" ? r->pos
                             : p.what == "data_len" ? r->pos + 4 + r->header_len
                                                    : r->value_pos.at(p.what);
      std::string bad = bytes;
      std::memset(&bad[at], 0xFF, 4);
      const std::string name = "op" + std::to_string(p.op) + "_" + p.what + "_" +
                               std::to_string(static_cast<int>(compression)) + ".bag";
      ExpectImportRefusedUnderACap(dir, name, bad);
    }
    // The unpatched bag still imports under the same cap.
    std::string out;
    ASSERT_EQ(RunCommand("ulimit -v 2000000 && " + Tool("fusion-import") + " --quiet --bag " + good.string() +
                             " --out " + (dir / "log").string(),
                         &out),
              0)
        << out;
    fs::remove_all(dir / "log");
  }
}

// Issue 20, the 10,000-case fuzzing run (seed 7): a bag header's index_pos moved into the middle
// of a record made rosbag parse garbage as a header and allocate what it claimed (bad_alloc under
// the memory cap, exit 1), and a connection record whose data (itself a header: topic, type, ...)
// holds a field longer than the record made rosbag read past it (SIGSEGV). Both exit 2 now,
// naming the bag, checked before rosbag opens it.
TEST(RosBagImport, AnIndexPosInsideARecordAndAnOverlongConnectionFieldExit2) {
  const fs::path dir = FreshDir("index_pos");
  const fs::path good = dir / "good.bag";
  CppBag().Write(good, rosbag::compression::Uncompressed);
  const std::string bytes = io::ReadTextFile(good);
  const std::vector<BagRecord> records = TopLevelRecords(bytes);
  constexpr std::uint8_t kBagHeader = 0x03, kConnection = 0x07;
  const auto header =
      std::find_if(records.begin(), records.end(), [](const BagRecord& r) { return r.op == kBagHeader; });
  const auto connection =
      std::find_if(records.begin(), records.end(), [](const BagRecord& r) { return r.op == kConnection; });
  ASSERT_NE(header, records.end());
  ASSERT_NE(connection, records.end());
  std::string mid = bytes;
  std::uint64_t index_pos;
  std::memcpy(&index_pos, &mid[header->value_pos.at("index_pos")], 8);
  index_pos += 5;
  std::memcpy(&mid[header->value_pos.at("index_pos")], &index_pos, 8);
  std::string overlong = bytes;
  const std::uint32_t field_len = 524288;
  std::memcpy(&overlong[connection->pos + 4 + connection->header_len + 4], &field_len, 4);
  for (const auto& [name, bad] :
       {std::pair<std::string, std::string>{"mid_index.bag", mid}, {"overlong_field.bag", overlong}}) {
    ExpectImportRefusedUnderACap(dir, name, bad);
  }
}

// Issue 20, fuzzing (FuzzShortRun's case 84): a zero run over a /tf message's first bytes left an
// array count of 0xFF000001 in front of 87 bytes, and roscpp sized the vector from it before
// reading an element (std::bad_alloc under the memory cap, exit 1). Every count of a message is
// now checked against its bytes before rosbag deserialises it: exit 2 naming the bag and topic.
TEST(RosBagImport, AMessageWhoseArrayCountExceedsItsBytesExit2) {
  const fs::path dir = FreshDir("huge_count");
  tf2_msgs::TFMessage tf;
  geometry_msgs::TransformStamped t;
  t.header.stamp = ::ros::Time(1, 0);
  t.header.frame_id = "base_link";
  t.child_frame_id = "laser";
  t.transform.rotation.w = 1.0;
  tf.transforms.push_back(t);
  sensor_msgs::LaserScan scan;
  scan.header.stamp = ::ros::Time(1, 5000000);
  scan.header.frame_id = "laser";
  scan.angle_min = -1.0f;
  scan.angle_max = 1.0f;
  scan.angle_increment = 0.5f;
  scan.range_min = 0.1f;
  scan.range_max = 10.0f;
  scan.ranges = {1.0f, 1.5f, 2.0f, 2.5f, 3.0f};
  {
    rosbag::Bag bag((dir / "good.bag").string(), rosbag::bagmode::Write);
    bag.write("/tf_static", ::ros::Time(1, 0), tf);
    for (int k = 0; k < 3; ++k) {
      scan.header.stamp = ::ros::Time(1, 5000000 + 25000000 * k);
      bag.write("/scan", scan.header.stamp, scan);
    }
  }
  const std::string bytes = io::ReadTextFile(dir / "good.bag");
  // The serialised message as it lies in the bag; its first four bytes are the transforms' count.
  auto serialised = [](const auto& msg) {
    std::string b(::ros::serialization::serializationLength(msg), '\0');
    ::ros::serialization::OStream s(reinterpret_cast<std::uint8_t*>(&b[0]),
                                    static_cast<std::uint32_t>(b.size()));
    ::ros::serialization::serialize(s, msg);
    return b;
  };
  const std::size_t tf_at = bytes.find(serialised(tf));
  ASSERT_NE(tf_at, std::string::npos);
  std::string bad_tf = bytes;
  const std::uint32_t huge = 0xFF000001u;
  std::memcpy(&bad_tf[tf_at], &huge, 4);
  ExpectImportRefusedUnderACap(dir, "tf_count.bag", bad_tf);
  // A scan's ranges: count after the header and the seven floats.
  const std::string scan_bytes = serialised(scan);
  const std::size_t scan_at = bytes.rfind(scan_bytes);
  ASSERT_NE(scan_at, std::string::npos);
  std::string bad_scan = bytes;
  const std::size_t ranges_count = 4 + 8 + 4 + scan.header.frame_id.size() + 7 * 4;
  std::memcpy(&bad_scan[scan_at + ranges_count], &huge, 4);
  ExpectImportRefusedUnderACap(dir, "scan_count.bag", bad_scan);
  std::string out;
  RunCommand(Tool("fusion-import") + " --quiet --bag " + (dir / "tf_count.bag").string() + " --out " +
                 (dir / "log").string(),
             &out);
  EXPECT_NE(out.find("topic /tf_static"), std::string::npos) << out;
  EXPECT_NE(out.find("4278190081 elements"), std::string::npos) << out;
  // The unpatched bag is not refused.
  EXPECT_NE(RunCommand(Tool("fusion-import") + " --quiet --bag " + (dir / "good.bag").string() + " --out " +
                           (dir / "good_log").string(),
                       &out),
            2)
      << out;
}

TEST(RosBagImport, TopicsFileOverridesAndIsStrict) {
  const fs::path dir = FreshDir("topics");
  CppBag().Write(dir / "in.bag", rosbag::compression::Uncompressed);
  std::ofstream(dir / "topics.yaml") << "streams:\n  laser: {topic: /scan}\n"
                                        "  cam: {topic: /cam_right/depth/image_rect_raw, type: depth, depth_scale: 0.0005}\n"
                                        "tf_static: /tf_static\n";
  std::string out;
  ASSERT_EQ(RunCommand(Tool("fusion-import") + " --bag " + (dir / "in.bag").string() + " --out " + (dir / "log").string() +
                    " --topics " + (dir / "topics.yaml").string(), &out), 0) << out;
  const io::LogDir log = io::LogDir::Open(dir / "log");
  EXPECT_EQ(log.rig.sensors.size(), 2u);
  EXPECT_EQ(io::ReadScanStream(log.StreamDir("laser")).size(), 12u);
  EXPECT_EQ(log.rig.Sensor("cam").depth_scale, 0.0005);
  EXPECT_FALSE(log.MapYaml());
  // Half-millimetre units: twice the millimetre values of the 32FC1 metres.
  const CppBag truth;
  const cv::Mat d = io::ReadDepthImage(log.ImagePath("cam", io::ReadImageStream(log.StreamDir("cam"))[0].filename));
  float m;
  std::memcpy(&m, &truth.right_depth[0].data[0], 4);
  EXPECT_EQ(d.at<std::uint16_t>(0, 0), std::lround(static_cast<double>(m) / 0.0005));

  std::ofstream(dir / "bad.yaml") << "streams:\n  laser: {topic: /scan, typo: 1}\n";
  ASSERT_EQ(RunCommand(Tool("fusion-import") + " --bag " + (dir / "in.bag").string() + " --out " + (dir / "log2").string() +
                    " --topics " + (dir / "bad.yaml").string(), &out), 2) << out;
  EXPECT_NE(out.find("typo"), std::string::npos) << out;
  std::ofstream(dir / "wrong.yaml") << "streams:\n  laser: {topic: /odom, type: scan}\n";
  ASSERT_EQ(RunCommand(Tool("fusion-import") + " --bag " + (dir / "in.bag").string() + " --out " + (dir / "log2").string() +
                    " --topics " + (dir / "wrong.yaml").string(), &out), 2) << out;
  EXPECT_NE(out.find("nav_msgs/Odometry"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir / "log2"));
}

TEST(RosConvert, CameraInfoDistortionModels) {
  sensor_msgs::CameraInfo ci;
  ci.width = 640;
  ci.height = 480;
  ci.K = {600.0, 0.0, 320.0, 0.0, 601.0, 240.0, 0.0, 0.0, 1.0};
  ci.distortion_model = "rational_polynomial";
  ci.D = {0.1, 0.2, 0.01, 0.02, 0.3, 0.0, 0.0, 0.0};
  CameraModel cam = fros::CameraModelFromMsg(ci, "test");
  EXPECT_EQ(cam.distortion, DistortionModel::kRadTan);
  EXPECT_EQ(cam.coeffs[4], 0.3);
  ci.D[6] = 0.5;  // k5: the 8-coefficient rational model, kept whole
  cam = fros::CameraModelFromMsg(ci, "test");
  EXPECT_EQ(cam.distortion, DistortionModel::kRationalPolynomial);
  EXPECT_EQ(cam.coeffs, (std::array<double, 8>{0.1, 0.2, 0.01, 0.02, 0.3, 0.0, 0.5, 0.0}));
  ci.D.resize(5);
  EXPECT_THROW(fros::CameraModelFromMsg(ci, "test"), Error);  // rational_polynomial needs 8
  ci.distortion_model = "Inverse Brown Conrady";  // librealsense's recorder spells it out
  EXPECT_EQ(fros::CameraModelFromMsg(ci, "test").distortion, DistortionModel::kInverseBrownConrady);
  ci.distortion_model = "brown_conrady";
  EXPECT_EQ(fros::CameraModelFromMsg(ci, "test").distortion, DistortionModel::kRadTan);
  ci.distortion_model = "unknown_model";
  EXPECT_THROW(fros::CameraModelFromMsg(ci, "test"), Error);
  ci.distortion_model = "plumb_bob";
  ci.D = {0, 0, 0, 0, 0};
  EXPECT_EQ(fros::CameraModelFromMsg(ci, "test").distortion, DistortionModel::kNone);
  ci.binning_x = 2;
  EXPECT_THROW(fros::CameraModelFromMsg(ci, "test"), Error);
  // Back and forth for each model.
  for (DistortionModel model : {DistortionModel::kNone, DistortionModel::kRadTan, DistortionModel::kEquidistant,
                                DistortionModel::kRationalPolynomial, DistortionModel::kInverseBrownConrady}) {
    CameraModel c;
    c.width = 848;
    c.height = 480;
    c.fx = 420.5;
    c.fy = 421.0;
    c.cx = 423.1;
    c.cy = 239.7;
    c.distortion = model;
    if (model != DistortionModel::kNone)
      c.coeffs = {0.1, -0.2, 0.003, -0.004, model == DistortionModel::kEquidistant ? 0.0 : 0.05};
    if (model == DistortionModel::kRationalPolynomial) c.coeffs[5] = 0.02, c.coeffs[6] = -0.01, c.coeffs[7] = 0.004;
    const CameraModel back = fros::CameraModelFromMsg(fros::CameraInfoToMsg(c, Stamp(1), "cam"), "test");
    EXPECT_EQ(back.distortion, model);
    EXPECT_EQ(back.coeffs, c.coeffs);
    EXPECT_EQ(back.K(), c.K());
  }
}

// The tracks topic's cloud, read by ROS's own PointCloud2 iterators (what RViz and a user's node
// use) and by TracksFromMsg; bad clouds are refused naming the field.
TEST(RosConvert, TracksCloudReadsBackAndIsWhatRosIteratorsSee) {
  std::vector<fusion::io::TrackRecord> in(2);
  for (int i = 0; i < 2; ++i) {
    in[i].t_ns = 5'000'000'123;
    in[i].id = 7 + 100 * i;
    in[i].x_m = 1.25 + i;
    in[i].y_m = -0.5 * i;
    in[i].vx_mps = 0.1 * (i + 1);
    in[i].vy_mps = -1.1;
    in[i].radius_m = 0.22;
    in[i].moving = i == 1;
    in[i].confirmed = true;
    Eigen::Matrix4d A = Eigen::Matrix4d::Random();
    in[i].covariance = A * A.transpose();
  }
  const sensor_msgs::PointCloud2 msg = fros::TracksToMsg(in, fros::ToRosTime(in[0].t_ns, "t"), "map", "test");
  EXPECT_EQ(msg.width, 2u);
  EXPECT_EQ(msg.header.frame_id, "map");
  sensor_msgs::PointCloud2ConstIterator<double> x(msg, "x"), vy(msg, "vy"), cxvy(msg, "cov_xvy");
  sensor_msgs::PointCloud2ConstIterator<std::uint32_t> id(msg, "id");
  sensor_msgs::PointCloud2ConstIterator<std::uint8_t> moving(msg, "moving");
  for (int i = 0; i < 2; ++i, ++x, ++vy, ++cxvy, ++id, ++moving) {
    EXPECT_EQ(*x, in[i].x_m);
    EXPECT_EQ(x[1], in[i].y_m);  // y follows x
    EXPECT_EQ(x[2], 0.0);        // z
    EXPECT_EQ(*vy, in[i].vy_mps);
    EXPECT_EQ(*cxvy, in[i].covariance(0, 3));
    EXPECT_EQ(*id, static_cast<std::uint32_t>(in[i].id));
    EXPECT_EQ(*moving, in[i].moving ? 1 : 0);
  }
  const std::vector<fusion::io::TrackRecord> out = fros::TracksFromMsg(msg, "test");
  ASSERT_EQ(out.size(), 2u);
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(out[i].t_ns, in[i].t_ns);
    EXPECT_EQ(out[i].id, in[i].id);
    EXPECT_EQ(out[i].x_m, in[i].x_m);
    EXPECT_EQ(out[i].y_m, in[i].y_m);
    EXPECT_EQ(out[i].vx_mps, in[i].vx_mps);
    EXPECT_EQ(out[i].vy_mps, in[i].vy_mps);
    EXPECT_EQ(out[i].radius_m, in[i].radius_m);
    EXPECT_EQ(out[i].moving, in[i].moving);
    EXPECT_EQ(out[i].confirmed, in[i].confirmed);
    EXPECT_EQ(out[i].covariance, in[i].covariance);
  }
  EXPECT_TRUE(fros::TracksFromMsg(fros::TracksToMsg({}, ::ros::Time(1, 0), "map", "test"), "test").empty());

  auto refused = [](const sensor_msgs::PointCloud2& m) {
    try {
      fros::TracksFromMsg(m, "bag.bag: /tracks #3");
    } catch (const fusion::Error& e) {
      EXPECT_EQ(e.code(), fusion::ExitCode::kInvalidInput);
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  sensor_msgs::PointCloud2 bad = msg;
  bad.data.pop_back();
  EXPECT_NE(refused(bad).find("bag.bag: /tracks #3: tracks cloud holds"), std::string::npos) << refused(bad);
  bad = msg;
  bad.fields.erase(bad.fields.begin() + 3);  // vx
  EXPECT_NE(refused(bad).find("no field 'vx'"), std::string::npos) << refused(bad);
  bad = msg;
  bad.fields[4].datatype = sensor_msgs::PointField::FLOAT32;  // vy
  EXPECT_NE(refused(bad).find("field 'vy' has datatype 7"), std::string::npos) << refused(bad);
  bad = msg;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::memcpy(bad.data.data() + msg.point_step + 3 * 8, &nan, 8);  // the second track's vx
  EXPECT_NE(refused(bad).find("track 1: field 'vx' must be finite"), std::string::npos) << refused(bad);
  std::vector<fusion::io::TrackRecord> mixed = in;
  mixed[1].t_ns += 1;
  EXPECT_THROW(fros::TracksToMsg(mixed, ::ros::Time(5, 0), "map", "test"), fusion::Error);
}

TEST(RosConvert, DepthEncodingsAndScales) {
  sensor_msgs::Image img;
  img.width = 3;
  img.height = 1;
  img.encoding = "16UC1";
  img.is_bigendian = 1;
  img.step = 6;
  img.data = {0x03, 0xE8, 0x1B, 0x58, 0x00, 0x00};  // 1000 mm, 7000 mm, none (big-endian)
  fros::DepthConversion d = fros::DepthImageFromMsg(img, 0.001, "test");
  EXPECT_EQ(d.depth.at<std::uint16_t>(0, 0), 1000);
  EXPECT_EQ(d.depth.at<std::uint16_t>(0, 1), 7000);
  EXPECT_EQ(d.depth.at<std::uint16_t>(0, 2), 0);
  d = fros::DepthImageFromMsg(img, 0.0001, "test");  // 0.1 mm units: 7 m no longer fits in 16 bits
  EXPECT_EQ(d.depth.at<std::uint16_t>(0, 0), 10000);
  EXPECT_EQ(d.depth.at<std::uint16_t>(0, 1), 0);
  EXPECT_EQ(d.out_of_range, 1u);
  img.step = 4;  // smaller than a row
  EXPECT_THROW(fros::DepthImageFromMsg(img, 0.001, "test"), Error);
  img.step = 6;
  img.encoding = "bgr8";
  EXPECT_THROW(fros::DepthImageFromMsg(img, 0.001, "test"), Error);
  // 32FC1 out at a non-REP-118 scale, and back.
  cv::Mat depth(1, 3, CV_16UC1);
  depth.at<std::uint16_t>(0, 0) = 0;
  depth.at<std::uint16_t>(0, 1) = 12345;
  depth.at<std::uint16_t>(0, 2) = 65535;
  const sensor_msgs::Image f = fros::DepthImageToMsg(depth, 0.0002, Stamp(1), "cam");
  EXPECT_EQ(f.encoding, "32FC1");
  EXPECT_EQ(cv::norm(fros::DepthImageFromMsg(f, 0.0002, "test").depth, depth, cv::NORM_INF), 0.0);
  EXPECT_THROW(fros::ToRosTime(-1, "test"), Error);
}

// Issue 20: a bag image of width 2^31, or of 100000 x 100000, made the import allocate the depth
// image the header claims before the data's length was looked at. Both are bad input naming the
// message, whatever the encoding, and nothing of their size is allocated.
TEST(RosConvert, ImageSizesAreCheckedAgainstTheDataBeforeAllocating) {
  for (const std::string encoding : {"16UC1", "32FC1", "mono8", "bgr8"}) {
    const std::uint32_t bytes = encoding == "32FC1"   ? 4
                                : encoding == "bgr8"  ? 3
                                : encoding == "16UC1" ? 2
                                                      : 1;
    for (const auto& [w, h] : {std::pair<std::uint32_t, std::uint32_t>{1u << 31, 1}, {100000, 100000}}) {
      sensor_msgs::Image img;
      img.width = w;
      img.height = h;
      img.encoding = encoding;
      img.step = static_cast<std::uint32_t>(std::min<std::uint64_t>(std::uint64_t{w} * bytes, 0xFFFFFFFFu));
      img.data.assign(100, 0);
      const std::string where = "bag.bag: /cam " + encoding + " " + std::to_string(w);
      const bool depth = encoding == "16UC1" || encoding == "32FC1";
      try {
        if (depth)
          fros::DepthImageFromMsg(img, 0.001, where);
        else
          fros::CameraImageFromMsg(img, where);
        ADD_FAILURE() << where << ": no error";
      } catch (const Error& e) {
        EXPECT_EQ(e.code(), ExitCode::kInvalidInput) << e.what();
        EXPECT_EQ(std::string(e.what()).rfind(where + ": ", 0), 0u) << e.what();
      }
    }
  }
}
