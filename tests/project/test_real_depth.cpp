// Real depth data (datasets/depth/MANIFEST.md): Kinect / PrimeSense frames from PCL, Open3D
// (Redwood) and TUM RGB-D.
//  * PCL's Kinect frame: our per-pixel rays times depth reproduce PCL's own organized cloud of the
//    same frame (deprojected by PCL's grabber) to 1 mm, pixel for pixel, with the same holes.
//  * five_people.pcd (a real organized Kinect cloud): its pinhole intrinsics are recovered from
//    the cloud itself, its z turned into a 16-bit depth image; our camera_scan equals binning
//    PCL's points directly, beam by beam.
//  * Every frame, mounted as the paper's left camera (0.2 m high, yawed 40 deg, tilted 15 deg up),
//    runs through the projection without error and gives plausible output: the pixel counts add
//    up and match an independent count, the flying-pixel test drops only a few percent of real
//    pixels, filtering never makes a beam nearer, the unfiltered scan equals the PCL pipeline's to
//    1 mm, and there are obstacles within the height band in a good part of the field of view.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <regex>

#include "analytic_scene.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/pcd.hpp"
#include "fusion/project/projection.hpp"
#include "fusion/project/rig_cameras.hpp"
#include "pcl_baseline.hpp"
#include "scalar_reference.hpp"

namespace fs = std::filesystem;

namespace fusion {
namespace {

constexpr double kDeprojectTolM = 0.001;   // our 3D points vs PCL's cloud of the same frame
constexpr double kAgreeM = 0.001;          // our beams vs the PCL pipeline's
constexpr double kQuantisedAgreeM = 0.002; // vs PCL's float cloud after rounding z to 1 mm
constexpr double kFitTolPx = 0.05;         // intrinsics recovered from an organized cloud
constexpr double kMaxFlyingFraction = 0.05;

const fs::path kData = fs::path(FUSION_SOURCE_DIR) / "datasets" / "depth";

double XmlValue(const std::string& xml, const std::string& block, const std::string& key) {
  const auto b = xml.find("<" + block + ">");
  const auto p = xml.find("<" + key + ">", b);
  EXPECT_NE(b, std::string::npos);
  EXPECT_NE(p, std::string::npos);
  return std::stod(xml.substr(p + key.size() + 2));
}

struct RealFrame {
  std::string name;
  cv::Mat depth;  // CV_16UC1
  CameraModel camera;
  double depth_scale = 0.001;
};

CameraModel Pinhole(int w, int h, double fx, double fy, double cx, double cy) {
  CameraModel c;
  c.width = w;
  c.height = h;
  c.fx = fx;
  c.fy = fy;
  c.cx = cx;
  c.cy = cy;
  return c;
}

RealFrame PclKinectFrame() {
  RealFrame f;
  f.name = "pcl_kinect";
  f.depth = cv::imread((kData / "frame_20121214T142255.814212_depth.tiff").string(), cv::IMREAD_UNCHANGED);
  const std::string xml = io::ReadTextFile(kData / "frame_20121214T142255.814212.xml");
  f.camera = Pinhole(f.depth.cols, f.depth.rows, XmlValue(xml, "depth", "focal_length_x"),
                     XmlValue(xml, "depth", "focal_length_y"), XmlValue(xml, "depth", "principal_point_x"),
                     XmlValue(xml, "depth", "principal_point_y"));
  f.depth_scale = XmlValue(xml, "depth", "z_multiplication_factor");
  return f;
}

DepthImageView View(const RealFrame& f) {
  return {f.depth.ptr<std::uint16_t>(), f.depth.cols, f.depth.rows, static_cast<int>(f.depth.step1()), f.depth_scale};
}

TEST(RealDepth, PclKinectFrameDeprojectsExactlyLikePcl) {
  const RealFrame f = PclKinectFrame();
  ASSERT_EQ(f.depth.type(), CV_16UC1);
  const io::PcdCloud pcd = io::ReadPcd(kData / "frame_20121214T142255.814212.pcd");
  ASSERT_EQ(pcd.width, f.depth.cols);
  ASSERT_EQ(pcd.height, f.depth.rows);
  const project::CameraRays rays(f.camera, Isometry3::Identity(), Isometry3::Identity());
  int both = 0, holes_differ = 0;
  double worst = 0.0;
  for (int v = 0; v < f.depth.rows; ++v) {
    const auto row = rays.Row(v);
    for (int u = 0; u < f.depth.cols; ++u) {
      const Vec3f& q = pcd.points[static_cast<size_t>(v) * pcd.width + u];
      const std::uint16_t d = f.depth.at<std::uint16_t>(v, u);
      if ((d == 0) != !q.allFinite()) {
        ++holes_differ;
        continue;
      }
      if (d == 0) continue;
      const float z = static_cast<float>(d * f.depth_scale);
      Vec3f p;
      for (int c = 0; c < 3; ++c) p[c] = z * (row.b[c] + row.k[c] * row.a[c][u]);
      worst = std::max(worst, static_cast<double>((p - q).norm()));
      ++both;
    }
  }
  EXPECT_EQ(holes_differ, 0);
  EXPECT_GT(both, 200000);
  EXPECT_LT(worst, kDeprojectTolM);
}

// five_people.pcd as a depth image: intrinsics by least squares on u = fx x/z + cx (and v).
RealFrame FivePeopleFrame(io::PcdCloud* cloud_out) {
  const io::PcdCloud pcd = io::ReadPcd(kData / "five_people.pcd");
  Eigen::Matrix2d Au = Eigen::Matrix2d::Zero(), Av = Eigen::Matrix2d::Zero();
  Eigen::Vector2d bu = Eigen::Vector2d::Zero(), bv = Eigen::Vector2d::Zero();
  for (int v = 0; v < pcd.height; ++v)
    for (int u = 0; u < pcd.width; ++u) {
      const Vec3f& q = pcd.points[static_cast<size_t>(v) * pcd.width + u];
      if (!q.allFinite() || q.z() <= 0) continue;
      const Eigen::Vector2d ju(q.x() / q.z(), 1.0), jv(q.y() / q.z(), 1.0);
      Au += ju * ju.transpose();
      bu += ju * u;
      Av += jv * jv.transpose();
      bv += jv * v;
    }
  const Eigen::Vector2d su = Au.ldlt().solve(bu), sv = Av.ldlt().solve(bv);
  RealFrame f;
  f.name = "five_people";
  f.camera = Pinhole(pcd.width, pcd.height, su[0], sv[0], su[1], sv[1]);
  f.depth = cv::Mat(pcd.height, pcd.width, CV_16UC1, cv::Scalar(0));
  double worst_px = 0.0;
  for (int v = 0; v < pcd.height; ++v)
    for (int u = 0; u < pcd.width; ++u) {
      const Vec3f& q = pcd.points[static_cast<size_t>(v) * pcd.width + u];
      if (!q.allFinite() || q.z() <= 0) continue;
      worst_px = std::max({worst_px, std::abs(su[0] * q.x() / q.z() + su[1] - u),
                           std::abs(sv[0] * q.y() / q.z() + sv[1] - v)});
      f.depth.at<std::uint16_t>(v, u) = static_cast<std::uint16_t>(std::lround(q.z() * 1000.0));
    }
  EXPECT_LT(worst_px, kFitTolPx) << "five_people.pcd is not a pinhole deprojection";
  EXPECT_NEAR(f.camera.fx, 525.0, 5.0);  // a Kinect
  if (cloud_out) *cloud_out = pcd;
  return f;
}

std::vector<RealFrame> AllFrames() {
  std::vector<RealFrame> frames;
  frames.push_back(PclKinectFrame());
  RealFrame p;
  p.name = "open3d_primesense";
  p.depth = io::ReadDepthImage(kData / "open3d_primesense_depth_00000.png");
  p.camera = Pinhole(640, 480, 525.0, 525.0, 319.5, 239.5);  // open3d_camera_primesense.json
  frames.push_back(p);
  RealFrame t;
  t.name = "tum";
  t.depth = io::ReadDepthImage(kData / "TUM_depth.png");
  t.camera = Pinhole(640, 480, 525.0, 525.0, 319.5, 239.5);  // Kinect defaults (MANIFEST)
  t.depth_scale = 1.0 / 5000.0;                              // TUM: 5000 units per metre
  frames.push_back(t);
  frames.push_back(FivePeopleFrame(nullptr));
  return frames;
}

TEST(RealDepth, EveryFrameGivesAPlausibleCameraScan) {
  const io::Rig rig = test::PaperRig(40.0, 15.0);
  const TransformTree tree = rig.Tree();
  const Isometry3 T_base_cam = tree.T("base_link", "cam_left"), T_base_laser = tree.T("base_link", "laser");
  const project::ScanGrid grid{DegToRad(-120.0), DegToRad(0.25), 961};
  for (const RealFrame& f : AllFrames()) {
    SCOPED_TRACE(f.name);
    ASSERT_EQ(f.depth.type(), CV_16UC1);
    const project::CameraRays rays(f.camera, T_base_laser.inverse() * T_base_cam, T_base_laser);
    const project::ProjectionOptions on;
    project::ProjectionOptions off;
    off.min_support_px = 1;
    off.edge_jump_ratio = 0.0;
    const auto filtered = project::ProjectDepthFrame(rays, View(f), grid, on);
    const auto raw = project::ProjectDepthFrame(rays, View(f), grid, off);
    ASSERT_TRUE(filtered.ok);
    // Counts add up and match an independent count of in-range pixels.
    std::int64_t in_range = 0;
    for (int v = 0; v < f.depth.rows; ++v)
      for (int u = 0; u < f.depth.cols; ++u) {
        const double z = f.depth.at<std::uint16_t>(v, u) * f.depth_scale;
        in_range += f.depth.at<std::uint16_t>(v, u) > 0 && z >= on.range_min_m && z <= on.range_max_m;
      }
    const auto& s = filtered.stats;
    EXPECT_EQ(s.pixels, static_cast<std::int64_t>(f.depth.total()));
    EXPECT_EQ(s.valid_depth, in_range);
    EXPECT_GT(s.valid_depth, static_cast<std::int64_t>(f.depth.total() / 2));
    EXPECT_EQ(s.accepted + s.rejected_edge + s.rejected_height + s.outside_grid, s.valid_depth);
    EXPECT_LT(s.rejected_edge, kMaxFlyingFraction * s.valid_depth);
    EXPECT_GT(s.rejected_edge, 0);  // real depth has some
    // Obstacles in the band over a good part of the camera's ~60 deg field of view (240 beams).
    EXPECT_GT(filtered.beams_with_return, 100);
    const double bound = rays.MaxPlanarRange(on.range_max_m);
    for (int i = 0; i < grid.count; ++i) {
      if (std::isfinite(raw.ranges_m[i])) {
        EXPECT_GE(filtered.ranges_m[i], raw.ranges_m[i]) << "beam " << i;  // filters only remove
        EXPECT_LE(raw.ranges_m[i], bound);
      } else {
        EXPECT_TRUE(std::isinf(filtered.ranges_m[i])) << "beam " << i;
      }
    }
    // The PCL pipeline on the same real frame.
    const auto pcl = bench::ProjectDepthFramePcl(View(f), f.camera, T_base_cam, T_base_laser, grid, {});
    for (int i = 0; i < grid.count; ++i) {
      ASSERT_EQ(std::isfinite(raw.ranges_m[i]), std::isfinite(pcl[i])) << "beam " << i;
      if (std::isfinite(pcl[i])) {
        EXPECT_NEAR(raw.ranges_m[i], pcl[i], kAgreeM) << "beam " << i;
      }
    }
  }
}

TEST(RealDepth, FivePeopleScanMatchesPclsOwnCloud) {
  io::PcdCloud cloud;
  const RealFrame f = FivePeopleFrame(&cloud);
  const io::Rig rig = test::PaperRig(40.0, 15.0);
  const TransformTree tree = rig.Tree();
  const Isometry3 T_laser_cam = tree.T("laser", "cam_left"), T_base_laser = tree.T("base_link", "laser");
  const project::ScanGrid grid{DegToRad(-120.0), DegToRad(0.25), 961};
  const project::CameraRays rays(f.camera, T_laser_cam, T_base_laser);
  project::ProjectionOptions off;
  off.min_support_px = 1;
  off.edge_jump_ratio = 0.0;
  const auto ours = project::ProjectDepthFrame(rays, View(f), grid, off);
  // Bin PCL's points directly (the truth of this frame).
  std::vector<double> truth(grid.count, INFINITY);
  for (const Vec3f& q : cloud.points) {
    if (!q.allFinite() || q.z() < off.range_min_m || q.z() > off.range_max_m) continue;
    const Vec3 p_laser = T_laser_cam * q.cast<double>();
    const double h = (T_base_laser * p_laser).z();
    if (h < off.min_height_m || h > off.max_height_m) continue;
    const int b = grid.BeamOf(std::atan2(p_laser.y(), p_laser.x()));
    if (b >= 0) truth[b] = std::min(truth[b], std::hypot(p_laser.x(), p_laser.y()));
  }
  int compared = 0, only_one_side = 0;
  for (int i = 0; i < grid.count; ++i) {
    if (std::isfinite(truth[i]) != std::isfinite(ours.ranges_m[i])) {
      // A lone point within 1 mm of the band's limits may fall either way after z is rounded.
      ++only_one_side;
      continue;
    }
    if (!std::isfinite(truth[i])) continue;
    EXPECT_NEAR(ours.ranges_m[i], truth[i], kQuantisedAgreeM) << "beam " << i;
    ++compared;
  }
  EXPECT_LE(only_one_side, 2);
  EXPECT_GT(compared, 200);
}

// The kernels (portable, AVX2, AVX-512: each that this CPU has) against a plain scalar
// implementation of the contract on every real frame, bit for bit (beams, counts, points): mounted
// as the paper's left camera, then yawed 170 deg onto a grid that wraps through +-180 deg; the
// full frame and a 633-pixel-wide crop (a partial last vector, a stride wider than the row); the
// filters on (the defaults) and off; the frame alone and after the previous frame (an
// accumulator that already holds points).
TEST(RealDepth, EveryKernelEqualsAScalarReferenceBitForBit) {
  const io::Rig rig = test::PaperRig(40.0, 15.0);
  const TransformTree tree = rig.Tree();
  const Isometry3 T_base_laser = tree.T("base_link", "laser");
  const Isometry3 T_laser_cam = tree.T("laser", "cam_left");
  const Isometry3 T_laser_back(Eigen::AngleAxisd(DegToRad(170.0), Vec3::UnitZ()));
  const project::ScanGrid front{DegToRad(-120.0), DegToRad(0.25), 961};
  const project::ScanGrid back{DegToRad(150.0), DegToRad(0.25), 240};  // 150 deg to -150 deg
  project::ProjectionOptions off;
  off.min_support_px = 1;
  off.edge_jump_ratio = 0.0;
  const std::vector<RealFrame> frames = AllFrames();
  for (size_t i = 0; i < frames.size(); ++i) {
    const RealFrame& f = frames[i];
    const RealFrame& previous = frames[(i + frames.size() - 1) % frames.size()];
    for (const int width : {f.depth.cols, 633}) {
      CameraModel camera = f.camera, previous_camera = previous.camera;
      camera.width = previous_camera.width = width;
      DepthImageView view = View(f), previous_view = View(previous);
      view.width = previous_view.width = width;
      for (const bool behind : {false, true}) {
        SCOPED_TRACE(f.name + ", width " + std::to_string(width) + (behind ? ", yawed 170 deg" : ""));
        const Isometry3 T = behind ? T_laser_back * T_laser_cam : T_laser_cam;
        const project::CameraRays rays(camera, T, T_base_laser),
            previous_rays(previous_camera, T, T_base_laser);
        const project::ScanGrid& grid = behind ? back : front;
        for (const auto& options : {project::ProjectionOptions{}, off}) {
          const test::ReferenceScan alone =
              test::ExpectEveryKernelMatchesReference({{&rays, view}}, grid, options);
          EXPECT_GT(alone.stats.accepted, 10000);
          EXPECT_GT(std::count_if(alone.ranges_m.begin(), alone.ranges_m.end(),
                                  [](float r) { return std::isfinite(r); }),
                    100);
          test::ExpectEveryKernelMatchesReference({{&previous_rays, previous_view}, {&rays, view}}, grid,
                                                  options);
        }
      }
    }
  }
}

}  // namespace
}  // namespace fusion
