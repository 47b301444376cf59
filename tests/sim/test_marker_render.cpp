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

TEST(MarkerRender, LensResidualMovesTheRenderedCornersWhereItsProjectionSays) {
  // A thin prism and an r^8 term far stronger than the realistic preset's: the corners measured
  // on sharp renders follow ProjectThroughLens (the renderer inverts the whole lens), not the
  // model's projection.
  constexpr double kMaxCornerErrorPx = 0.05;
  constexpr double kMinShiftPx = 1.0;
  const CameraModel cam = WideCamera();
  LensResidual lens;
  lens.thin_prism = {0.01, 0.002, -0.008, 0.0};
  lens.radial_r8 = 0.01;
  const PixelCornerRays rays = ComputePixelCornerRays(cam, lens);
  io::TargetSpec spec;
  spec.type = io::TargetType::kArucoMarkers;
  spec.dictionary = "DICT_5X5_100";
  spec.marker_length_m = 0.16;
  std::mt19937_64 rng(5);
  int found = 0;
  double worst = 0.0, least_shift = 1e9;
  for (int t = 0; t < 3; ++t) {
    const PrintedTarget target = MakePrintedTarget(spec, 3 + t);
    const Vec2 uv = Vec2(cam.width, cam.height)
                        .cwiseProduct(t == 0   ? Vec2(0.2, 0.25)
                                      : t == 1 ? Vec2(0.75, 0.3)
                                               : Vec2(0.3, 0.75));
    const Isometry3 T = PoseFacingCamera(cam, uv, 70.0, spec.marker_length_m, Vec3::UnitZ(), Vec3::UnitY(),
                                         Vec3::Zero(), 20.0, rng);
    const cv::Mat img = RenderTargets(rays, {{&target, T}}, {});
    const auto c3 = calib::MarkerCornersTarget(spec.marker_length_m);
    for (const calib::TargetObservation& o : calib::DetectTargets(img, spec).targets) {
      if (o.target_id != 3 + t) continue;
      ++found;
      for (int k = 0; k < 4; ++k) {
        worst = std::max(worst, (o.pixels[k] - *ProjectThroughLens(cam, lens, T * c3[k])).norm());
        least_shift = std::min(least_shift, (o.pixels[k] - *cam.Project(T * c3[k])).norm());
      }
    }
  }
  EXPECT_EQ(found, 3);
  EXPECT_LT(worst, kMaxCornerErrorPx);
  EXPECT_GT(least_shift, kMinShiftPx) << "the residual terms must show in the image";
}

TEST(MarkerRender, ImagingTermsOfRealCameras) {
  // A uniform white sheet filling the image, then one term at a time against its definition.
  const CameraModel cam = CameraModel::FromHorizontalFov(320, 240, DegToRad(70.0));
  const PixelCornerRays rays = ComputePixelCornerRays(cam);
  PrintedTarget sheet;
  sheet.sheet_min_m = Vec2(-5.0, -5.0);
  sheet.sheet_max_m = Vec2(5.0, 5.0);
  sheet.face_normal_target = -Vec3::UnitZ();
  Isometry3 T = Isometry3::Identity();
  T.translation() = Vec3(0, 0, 1.0);
  MarkerRenderOptions ro;
  ro.white_albedo = 0.8;
  ro.gain = 250.0;  // gray 200
  // Vignetting: the corner pixels lose `vignetting` of the centre's light.
  ro.vignetting = 0.4;
  const cv::Mat vig = RenderTargets(rays, {{&sheet, T}}, ro);
  EXPECT_NEAR(vig.at<std::uint8_t>(120, 160), 200, 1);
  EXPECT_NEAR(vig.at<std::uint8_t>(0, 0), 200 * (1 - 0.4), 2);
  // Shot + read noise: variance g / electrons_per_gray + read^2 (here 200 / 10 + 9 = 29).
  ro.vignetting = 0.0;
  ro.electrons_per_gray = 10.0;
  ro.noise_sigma = 3.0;
  const cv::Mat noisy = RenderTargets(rays, {{&sheet, T}}, ro);
  cv::Scalar mean, stddev;
  cv::meanStdDev(noisy, mean, stddev);
  EXPECT_NEAR(mean[0], 200.0, 0.3);
  EXPECT_NEAR(stddev[0] * stddev[0], 29.0, 29.0 * 0.05);
  // JPEG: lossy (the image changes), yet close to what it compressed.
  ro.jpeg_quality = 60;
  const cv::Mat jpeg = RenderTargets(rays, {{&sheet, T}}, ro);
  const double mean_abs = cv::norm(jpeg, noisy, cv::NORM_L1) / jpeg.total();
  EXPECT_GT(mean_abs, 0.5);
  EXPECT_LT(mean_abs, 5.0);
}

TEST(MarkerRender, MotionBlurAndDefocusSpreadAnEdgeAndKeepItsCentre) {
  // A black half-plane (x > 0 of the target) seen head-on: its vertical edge at the image
  // centre. The 10-90 % fall of the row's profile (linear between pixels): 1.6 px sharp (the
  // edge halves a pixel), 0.8 d under motion along u over d px, 1.37 r under a disc of radius r
  // (the disc's segment beyond a line at 0.687 r holds 10 % of its area); both kernels are
  // symmetric: the 50 % crossing stays at the edge.
  const CameraModel cam = CameraModel::FromHorizontalFov(201, 101, DegToRad(60.0));
  const PixelCornerRays rays = ComputePixelCornerRays(cam);
  PrintedTarget t;
  t.black_squares_m.push_back({Vec2(0.0, -5.0), Vec2(5.0, 5.0)});
  t.sheet_min_m = Vec2(-5.0, -5.0);
  t.sheet_max_m = Vec2(5.0, 5.0);
  t.face_normal_target = -Vec3::UnitZ();
  Isometry3 T = Isometry3::Identity();
  T.translation() = Vec3(0, 0, 1.0);
  const auto rise = [&](const MarkerRenderOptions& ro, double* centre_px) {
    const cv::Mat img = RenderTargets(rays, {{&t, T}}, ro);
    std::vector<double> row;
    for (int u = 0; u < img.cols; ++u) row.push_back(img.at<std::uint8_t>(50, u));
    const double hi = row.front(), lo = row.back();
    const auto crossing = [&](double f) {  // where the profile falls through lo + f (hi - lo)
      const double level = lo + f * (hi - lo);
      for (size_t u = 1; u < row.size(); ++u)
        if (row[u - 1] >= level && row[u] < level)
          return u - 1 + (row[u - 1] - level) / (row[u - 1] - row[u]);
      return -1.0;
    };
    *centre_px = crossing(0.5);
    return crossing(0.1) - crossing(0.9);
  };
  MarkerRenderOptions ro;
  ro.supersampling = 16;
  double centre = 0.0;
  const double sharp = rise(ro, &centre);
  EXPECT_NEAR(sharp, 1.6, 0.05);
  EXPECT_NEAR(centre, cam.cx, 0.05);
  ro.motion_blur_px = Vec2(8.0, 3.0);  // only its u component spreads a vertical edge
  EXPECT_NEAR(rise(ro, &centre), 0.8 * 8.0, 0.7);
  EXPECT_NEAR(centre, cam.cx, 0.1);
  ro.motion_blur_px = Vec2::Zero();
  ro.defocus_radius_px = 4.0;
  EXPECT_NEAR(rise(ro, &centre), 1.37 * 4.0, 0.4);
  EXPECT_NEAR(centre, cam.cx, 0.1);
}

TEST(MarkerRender, RealisticCalibrationSetWritesItsImagingIntoTheTruth) {
  const auto dir = test::ScratchDir();
  CalibrationSetOptions o;
  o.instants = 4;
  o.imaging = ImagingOptions::Realistic();
  o.imaging.unsync_instants = 2;
  const CalibrationSetTruth truth = WriteCalibrationSet(dir / "set", dir / "truth", o);
  // imaging.yaml reads back as what rendered the set.
  const ImagingOptions back = ReadImagingOptions(dir / "truth" / "imaging.yaml", ImagingOptions{});
  EXPECT_EQ(ImagingYaml(back), ImagingYaml(o.imaging));
  // Two instants with one camera exposed 33 ms off, the reference never.
  int unsync = 0;
  for (const auto& offsets : truth.exposure_offset_s) {
    EXPECT_EQ(offsets[0], 0.0);
    for (double s : offsets) unsync += s != 0.0;
  }
  EXPECT_EQ(unsync, 2);
  ASSERT_EQ(truth.lens.size(), 3u);
  EXPECT_FALSE(truth.lens[1].IsZero());
  // A misspelt key is an error naming the file and the key.
  std::ofstream(dir / "bad.yaml") << "jpeg_qualty: 50\n";
  try {
    ReadImagingOptions(dir / "bad.yaml", ImagingOptions{});
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("jpeg_qualty"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("bad.yaml"), std::string::npos) << e.what();
  }
  std::ofstream(dir / "range.yaml") << "vignetting: 1.5\n";
  EXPECT_THROW(ReadImagingOptions(dir / "range.yaml", ImagingOptions{}), Error);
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
