// The ray-traced target renderer against independent references: exact area coverage of a
// black square (supersampling and geometry), rendered marker corners against
// cv::projectPoints with the same distortion, and the calibration-set writer's output.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>

#include "calib/test_detect_util.hpp"
#include "common/test_paths.hpp"
#include "fusion/calib/detect.hpp"
#include "fusion/core/error.hpp"
#include "fusion/io/rig.hpp"
#include "fusion/io/streams.hpp"
#include "fusion/io/target.hpp"
#include "fusion/sim/markers.hpp"

#include <opencv2/imgcodecs.hpp>

namespace fusion::sim {
namespace {

using calib::testing::PoseFacingCamera;
using calib::testing::ProjectCv;
using calib::testing::WideCamera;

TEST(MarkerRender, BlackSquareCoversItsExactProjectedArea) {
  // Pinhole camera: the square projects to a quadrilateral whose area the shoelace formula
  // gives exactly; the rendered darkness must integrate to it.
  constexpr double kMaxRelAreaError = 1e-3;
  const CameraModel cam = CameraModel::FromHorizontalFov(640, 480, DegToRad(70.0));
  const PixelCornerRays rays = ComputePixelCornerRays(cam);
  PrintedTarget t;
  t.black_squares_m.push_back({Vec2(-0.05, -0.04), Vec2(0.06, 0.05)});
  t.sheet_min_m = Vec2(-5.0, -5.0);  // the sheet fills the whole image
  t.sheet_max_m = Vec2(5.0, 5.0);
  t.face_normal_target = -Vec3::UnitZ();
  MarkerRenderOptions ro;
  ro.white_albedo = 1.0;
  ro.black_albedo = 0.0;
  ro.supersampling = 16;
  ro.background_albedo = 1.0;
  ro.background_texture = 0.0;
  std::mt19937_64 rng(4);
  for (int trial = 0; trial < 3; ++trial) {
    Isometry3 T = Isometry3::Identity();
    T.linear() = (Eigen::AngleAxisd(0.3 * trial - 0.2, Vec3::UnitX()) *
                  Eigen::AngleAxisd(0.25 + 0.1 * trial, Vec3::UnitY()) *
                  Eigen::AngleAxisd(0.4 * trial, Vec3::UnitZ())).toRotationMatrix();
    T.translation() = Vec3(0.01 * trial, -0.02, 0.6 + 0.1 * trial);
    const cv::Mat img = RenderTargets(rays, {{&t, T}}, ro);
    double dark = 0.0;
    for (int v = 0; v < img.rows; ++v)
      for (int u = 0; u < img.cols; ++u) dark += (255.0 - img.at<std::uint8_t>(v, u)) / 255.0;
    const auto& sq = t.black_squares_m[0];
    const Vec3 corners[4] = {Vec3(sq[0].x(), sq[0].y(), 0), Vec3(sq[1].x(), sq[0].y(), 0),
                             Vec3(sq[1].x(), sq[1].y(), 0), Vec3(sq[0].x(), sq[1].y(), 0)};
    double area = 0.0;
    for (int k = 0; k < 4; ++k) {
      const Vec2 a = *cam.Project(T * corners[k]), b = *cam.Project(T * corners[(k + 1) % 4]);
      area += 0.5 * (a.x() * b.y() - b.x() * a.y());
    }
    area = std::abs(area);
    EXPECT_NEAR(dark, area, kMaxRelAreaError * area) << "trial " << trial;
  }
}

TEST(MarkerRender, CornersAgreeWithOpenCvProjectionUnderDistortion) {
  // Sharp, noise-free renders through a distorted wide-angle lens: corners measured on the
  // image (edge fits of the marker border) against cv::projectPoints of the true corners.
  constexpr double kMaxCornerErrorPx = 0.05;
  const CameraModel cam = WideCamera();
  const PixelCornerRays rays = ComputePixelCornerRays(cam);
  io::TargetSpec spec;
  spec.type = io::TargetType::kArucoMarkers;
  spec.dictionary = "DICT_5X5_100";
  spec.marker_length_m = 0.16;
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  double worst = 0.0;
  int found = 0;
  const int kTrials = 6;
  for (int t = 0; t < kTrials; ++t) {
    const PrintedTarget target = MakePrintedTarget(spec, 7 + t);
    const Vec2 uv(cam.width * (0.2 + 0.6 * U(rng)), cam.height * (0.2 + 0.6 * U(rng)));
    const Isometry3 T = PoseFacingCamera(cam, uv, 60.0 + 12.0 * t, spec.marker_length_m,
                                         Vec3::UnitZ(), Vec3::UnitY(), Vec3::Zero(), 30.0, rng);
    const cv::Mat img = RenderTargets(rays, {{&target, T}}, {});
    const auto c3 = calib::MarkerCornersTarget(spec.marker_length_m);
    const std::vector<Vec2> truth = ProjectCv(cam, T, {c3.begin(), c3.end()});
    for (const calib::TargetObservation& o : calib::DetectTargets(img, spec).targets) {
      if (o.target_id != 7 + t) continue;
      ++found;
      for (int k = 0; k < 4; ++k) worst = std::max(worst, (o.pixels[k] - truth[k]).norm());
      std::printf("marker %d (%.0f px): worst so far %.4f px\n", o.target_id, 60.0 + 12.0 * t, worst);
    }
  }
  EXPECT_EQ(found, kTrials);
  std::printf("worst rendered-corner error vs cv::projectPoints: %.4f px\n", worst);
  EXPECT_LT(worst, kMaxCornerErrorPx);
}

TEST(MarkerRender, CalibrationSetIsAReadableLogWithTruthBeside) {
  const auto dir = test::ScratchDir();
  CalibrationSetOptions o;
  o.instants = 4;
  const CalibrationSetTruth truth = WriteCalibrationSet(dir / "set", dir / "set_truth", o);
  const io::Rig rig = io::ReadRig(dir / "set" / "rig.yaml");
  EXPECT_EQ(rig.SensorsOfType(io::StreamType::kCamera),
            (std::vector<std::string>{"cam_left", "cam_right", "ref"}));
  const io::TargetSpec spec = io::ReadTarget(dir / "set" / "target.yaml");
  EXPECT_EQ(spec.type, io::TargetType::kArucoMarkers);
  EXPECT_DOUBLE_EQ(spec.marker_length_m, 0.16);
  EXPECT_TRUE(std::filesystem::exists(dir / "set_truth" / "truth.yaml"));
  EXPECT_FALSE(std::filesystem::exists(dir / "set" / "truth.yaml"));
  ASSERT_EQ(truth.T_ref_target.size(), 4u);
  for (const char* cam : {"ref", "cam_left", "cam_right"}) {
    const auto records = io::ReadImageStream(dir / "set" / cam);
    ASSERT_EQ(records.size(), 4u) << cam;
    EXPECT_EQ(records[0].t_ns, truth.t_ns[0]);
  }
  // Half the instants in front of each rig camera, each seen by the reference too; the marker
  // is small in the reference image (the 25-45 px).
  for (int i = 0; i < 4; ++i) {
    const auto& vis = truth.visible[i];
    EXPECT_NE(std::find(vis.begin(), vis.end(), 0), vis.end());
    EXPECT_NE(std::find(vis.begin(), vis.end(), i < 2 ? 1 : 2), vis.end());
    const SimCamera& ref = truth.cameras[0];
    const auto c3 = calib::MarkerCornersTarget(0.16);
    const Isometry3 T = ref.T_ref_cam.inverse() * truth.T_ref_target[i];
    const double side = (*ref.camera.Project(T * c3[0]) - *ref.camera.Project(T * c3[1])).norm();
    EXPECT_GT(side, 22.0);
    EXPECT_LT(side, 55.0);
    // The detector finds the marker in the reference image at the true corners.
    const cv::Mat img = cv::imread((dir / "set" / "ref" / "data" / (std::to_string(truth.t_ns[i]) + ".png")).string(),
                                   cv::IMREAD_GRAYSCALE);
    const auto det = calib::DetectTargets(img, spec);
    ASSERT_EQ(det.targets.size(), 1u) << "instant " << i;
    for (int k = 0; k < 4; ++k)
      EXPECT_LT((det.targets[0].pixels[k] - *ref.camera.Project(T * c3[k])).norm(), 0.5);
  }
  EXPECT_THROW(WriteCalibrationSet(dir / "set2", dir / "set2" / "truth", o), Error);
}

}  // namespace
}  // namespace fusion::sim
