// Detection against ray-traced renders of known geometry: corner accuracy across marker sizes
// and blur (the 25-200 px), AprilTag corner order and pixel convention, boards.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <random>

#include <opencv2/aruco.hpp>

#include "calib/test_detect_util.hpp"
#include "fusion/core/error.hpp"
#include "fusion/calib/detect.hpp"
#include "fusion/sim/markers.hpp"

namespace fusion::calib {
namespace {

using testing::PoseFacingCamera;
using testing::ProjectCv;
using testing::WideCamera;

struct CornerStats {
  int markers = 0;
  int found = 0;
  double sum_sq = 0.0;
  double max_err = 0.0;
  double rms() const { return found ? std::sqrt(sum_sq / (4.0 * found)) : 0.0; }
  void Add(const std::vector<Vec2>& got, const std::vector<Vec2>& truth) {
    ++markers;
    if (got.size() != 4) return;
    ++found;
    for (int k = 0; k < 4; ++k) {
      const double e = (got[k] - truth[k]).norm();
      sum_sq += e * e;
      max_err = std::max(max_err, e);
    }
  }
};

struct MethodStats {
  CornerStats edge, none, opencv_subpix;
};

// Renders `trials` single markers of about side_px pixels (noise 1.5 gray levels, tilt up to
// 35 deg, anywhere in a wide-angle image) and measures the corner errors of DetectTargets
// with edge-line refinement, without refinement, and of cv::aruco::detectMarkers with
// CORNER_REFINE_SUBPIX, all on the same images.
MethodStats MeasureCorners(const std::string& dictionary, double side_px, double blur_px,
                           int trials, std::uint64_t seed, bool with_opencv = true) {
  const CameraModel cam = WideCamera();
  static const sim::PixelCornerRays rays = sim::ComputePixelCornerRays(WideCamera());
  io::TargetSpec spec;
  spec.type = io::TargetType::kArucoMarkers;
  spec.dictionary = dictionary;
  spec.marker_length_m = 0.16;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  MethodStats st;
  for (int t = 0; t < trials; ++t) {
    const int id = static_cast<int>(U(rng) * 29);  // 16h5 has 30 ids
    const sim::PrintedTarget target = sim::MakePrintedTarget(spec, id);
    // A pose whose marker and quiet zone lie well inside the image.
    Isometry3 T;
    for (bool inside = false; !inside;) {
      const Vec2 uv(cam.width * (0.15 + 0.7 * U(rng)), cam.height * (0.15 + 0.7 * U(rng)));
      T = PoseFacingCamera(cam, uv, side_px, spec.marker_length_m, Vec3::UnitZ(), Vec3::UnitY(),
                           Vec3::Zero(), 35.0, rng);
      inside = true;
      for (const Vec3& c : MarkerCornersTarget(2.0 * spec.marker_length_m)) {
        const auto p = cam.Project(T * c);
        inside = inside && p && cam.InImage(*p, 5.0);
      }
    }
    sim::MarkerRenderOptions ro;
    ro.blur_sigma_px = blur_px;
    ro.noise_sigma = 1.5;
    ro.seed = seed * 7919 + t;
    const cv::Mat img = sim::RenderTargets(rays, {{&target, T}}, ro);
    const auto c3 = MarkerCornersTarget(spec.marker_length_m);
    const std::vector<Vec2> truth = ProjectCv(cam, T, {c3.begin(), c3.end()});
    for (CornerRefinement r : {CornerRefinement::kEdgeLines, CornerRefinement::kNone}) {
      DetectOptions opt;
      opt.refinement = r;
      std::vector<Vec2> got;
      for (const TargetObservation& o : DetectTargets(img, spec, opt).targets)
        if (o.target_id == id) got = o.pixels;
      (r == CornerRefinement::kEdgeLines ? st.edge : st.none).Add(got, truth);
      if (std::getenv("FUSION_DEBUG_CORNERS") && got.size() == 4)
        for (int k = 0; k < 4; ++k)
          std::printf("  id %d corner %d got (%.2f %.2f) truth (%.2f %.2f)\n", id, k, got[k].x(),
                      got[k].y(), truth[k].x(), truth[k].y());
    }
    if (!with_opencv) continue;
    auto params = cv::aruco::DetectorParameters::create();
    params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
    std::vector<std::vector<cv::Point2f>> corners;
    std::vector<int> ids;
    cv::aruco::detectMarkers(img, cv::aruco::getPredefinedDictionary(PredefinedDictionaryId(dictionary)),
                             corners, ids, params);
    std::vector<Vec2> got;
    for (size_t i = 0; i < ids.size(); ++i)
      if (ids[i] == id)
        for (const auto& p : corners[i]) got.emplace_back(p.x, p.y);
    st.opencv_subpix.Add(got, truth);
  }
  return st;
}

// Bounds achieved by the edge-line refinement on these renders (deterministic seeds), per
// marker size, for sharp / moderately blurred (sigma <= 0.8 px) and strongly blurred
// (sigma 1.5 px) images. Strong blur on a 25-32 px marker merges the one-cell black border
// with the inner bits; the blur model of the border (DetectOptions::edge_blur_model) removes
// most of the outward bias a plain edge estimate has there (0.44 -> 0.18 px RMS at 25 px).
struct SizeCase {
  double side_px;
  double max_rms_px, max_err_px;            // blur <= 0.8 px
  double max_rms_blur_px, max_err_blur_px;  // blur 1.5 px
};
constexpr int kTrialsPerCase = 4;
constexpr double kMinDetectionRate = 0.85;

TEST(DetectCorners, EdgeRefinementAccurateAcrossSizesAndBlur) {
  const SizeCase cases[] = {{25, 0.15, 0.35, 0.30, 0.50}, {32, 0.08, 0.20, 0.15, 0.30},
                            {40, 0.06, 0.15, 0.08, 0.15}, {60, 0.10, 0.30, 0.10, 0.30},
                            {100, 0.05, 0.15, 0.06, 0.15}, {200, 0.05, 0.15, 0.05, 0.15}};
  const double blurs[] = {0.0, 0.8, 1.5};
  std::printf("side_px blur_px found  edge_rms edge_max | none_rms | cv_subpix_rms cv_subpix_max\n");
  for (const SizeCase& c : cases) {
    for (double blur : blurs) {
      const std::uint64_t seed = static_cast<std::uint64_t>(c.side_px * 10 + blur * 100);
      const MethodStats st = MeasureCorners("DICT_6X6_250", c.side_px, blur, kTrialsPerCase, seed);
      const CornerStats& ours = st.edge;
      std::printf("%7.0f %7.1f %2d/%2d %8.3f %8.3f | %8.3f | %13.3f %13.3f\n", c.side_px, blur,
                  ours.found, ours.markers, ours.rms(), ours.max_err, st.none.rms(),
                  st.opencv_subpix.rms(), st.opencv_subpix.max_err);
      const bool strong = blur > 1.0;
      EXPECT_GE(ours.found, kMinDetectionRate * ours.markers) << c.side_px << " px, blur " << blur;
      EXPECT_LT(ours.rms(), strong ? c.max_rms_blur_px : c.max_rms_px) << c.side_px << " px, blur " << blur;
      EXPECT_LT(ours.max_err, strong ? c.max_err_blur_px : c.max_err_px) << c.side_px << " px, blur " << blur;
      // The failure mode: OpenCV's subpixel window snaps onto the inner bits of small
      // markers; ours must be at least twice as accurate there.
      if (c.side_px <= 40) {
        ASSERT_GT(st.opencv_subpix.found, 0);
        EXPECT_LT(2.0 * ours.rms(), st.opencv_subpix.rms()) << c.side_px << " px, blur " << blur;
      }
    }
  }
}

TEST(DetectCorners, AprilTagOrderAndPixelConventionMatchOpenCv) {
  // 36h11 through AprilTag 3 (its own quad fit, no refinement of ours): a wrong corner order
  // gives errors of a marker side, a missing half-pixel shift 0.7 px.
  constexpr double kMaxErrPx = 0.35;
  const CornerStats at = MeasureCorners("DICT_APRILTAG_36h11", 80, 0.5, kTrialsPerCase, 5, false).none;
  EXPECT_EQ(at.found, at.markers);
  EXPECT_LT(at.max_err, kMaxErrPx);
  const CornerStats refined = MeasureCorners("DICT_APRILTAG_36h11", 30, 0.8, kTrialsPerCase, 6, false).edge;
  EXPECT_GE(refined.found, kMinDetectionRate * refined.markers);
  EXPECT_LT(refined.rms(), 0.12);
  for (const char* dict : {"DICT_APRILTAG_16h5", "DICT_APRILTAG_25h9", "DICT_APRILTAG_36h10"}) {
    const CornerStats s = MeasureCorners(dict, 60, 0.5, 2, 8, false).edge;
    EXPECT_EQ(s.found, s.markers) << dict;
    EXPECT_LT(s.rms(), 0.1) << dict;
  }
}

// Renders a board target and checks every detected point against its true projection.
void CheckBoard(const io::TargetSpec& spec, double feature_px, double length_m, double max_err_px,
                size_t min_points) {
  const CameraModel cam = WideCamera();
  static const sim::PixelCornerRays rays = sim::ComputePixelCornerRays(WideCamera());
  const sim::PrintedTarget target = sim::MakePrintedTarget(spec);
  const Vec3 centre(0.5 * (target.sheet_min_m.x() + target.sheet_max_m.x()),
                    0.5 * (target.sheet_min_m.y() + target.sheet_max_m.y()), 0);
  const Vec3 up = target.markers.empty()
                      ? Vec3(-Vec3::UnitY())
                      : Vec3((target.markers[0].corners_target_m[0] - target.markers[0].corners_target_m[3]).normalized());
  std::mt19937_64 rng(11);
  const Isometry3 T = PoseFacingCamera(cam, Vec2(600, 380), feature_px, length_m,
                                       target.face_normal_target, up, centre, 25.0, rng);
  sim::MarkerRenderOptions ro;
  ro.blur_sigma_px = 0.6;
  ro.noise_sigma = 1.0;
  const cv::Mat img = sim::RenderTargets(rays, {{&target, T}}, ro);
  const DetectionResult r = DetectTargets(img, spec);
  ASSERT_EQ(r.targets.size(), 1u) << io::ToString(spec.type);
  const TargetObservation& o = r.targets[0];
  EXPECT_GE(o.point_ids.size(), min_points) << io::ToString(spec.type);
  const TargetPoints layout = TargetLayout(spec);
  std::map<int, Vec3> by_id;
  for (size_t i = 0; i < layout.point_ids.size(); ++i) by_id[layout.point_ids[i]] = layout.points_target_m[i];
  double worst = 0.0;
  for (size_t i = 0; i < o.point_ids.size(); ++i) {
    ASSERT_TRUE(by_id.count(o.point_ids[i]));
    EXPECT_TRUE(o.points_target_m[i].isApprox(by_id[o.point_ids[i]], 1e-9) ||
                (o.points_target_m[i] - by_id[o.point_ids[i]]).norm() < 1e-9);
    const Vec2 truth = ProjectCv(cam, T, {o.points_target_m[i]})[0];
    worst = std::max(worst, (o.pixels[i] - truth).norm());
  }
  std::printf("%s: %zu points, worst error %.3f px\n", io::ToString(spec.type).c_str(),
              o.point_ids.size(), worst);
  EXPECT_LT(worst, max_err_px) << io::ToString(spec.type);
}

TEST(DetectBoards, GridBoardPointsMatchTruth) {
  io::TargetSpec s;
  s.type = io::TargetType::kArucoGrid;
  s.dictionary = "DICT_5X5_100";
  s.rows = 4;
  s.cols = 5;
  s.marker_length_m = 0.04;
  s.marker_separation_m = 0.01;
  s.first_id = 10;
  CheckBoard(s, 45.0, 0.04, 0.2, 80);
}

TEST(DetectBoards, CharucoChessboardCornersMatchTruth) {
  io::TargetSpec s;
  s.type = io::TargetType::kCharuco;
  s.dictionary = "DICT_6X6_250";
  s.rows = 5;
  s.cols = 7;
  s.square_length_m = 0.04;
  s.marker_length_m = 0.028;
  CheckBoard(s, 50.0, 0.04, 0.15, 24);
}

TEST(DetectBoards, CheckerboardCornersMatchTruth) {
  io::TargetSpec s;
  s.type = io::TargetType::kCheckerboard;
  s.rows = 6;
  s.cols = 9;
  s.square_length_m = 0.025;
  CheckBoard(s, 40.0, 0.025, 0.15, 54);
}

TEST(DetectBoards, KalibrAprilGridPointsMatchTruth) {
  io::TargetSpec s;
  s.type = io::TargetType::kAprilGrid;
  s.rows = 4;
  s.cols = 5;
  s.marker_length_m = 0.03;
  s.marker_separation_m = 0.3 * 0.03;
  CheckBoard(s, 45.0, 0.03, 0.2, 80);
}

TEST(DetectMarkersTest, SeveralMarkersAreSeveralObservationsAndIdsFilter) {
  const CameraModel cam = WideCamera();
  const sim::PixelCornerRays rays = sim::ComputePixelCornerRays(cam);
  io::TargetSpec spec;
  spec.type = io::TargetType::kArucoMarkers;
  spec.dictionary = "DICT_4X4_50";
  spec.marker_length_m = 0.1;
  spec.ids = {3, 11};
  std::vector<sim::PrintedTarget> targets;
  for (int id : {3, 11, 20}) targets.push_back(sim::MakePrintedTarget(spec, id));
  std::mt19937_64 rng(3);
  std::vector<sim::TargetInView> views;
  const Vec2 where[] = {{300, 300}, {700, 400}, {1000, 250}};
  for (int i = 0; i < 3; ++i)
    views.push_back({&targets[i], PoseFacingCamera(cam, where[i], 70, 0.1, Vec3::UnitZ(), Vec3::UnitY(),
                                                    Vec3::Zero(), 20.0, rng)});
  const cv::Mat img = sim::RenderTargets(rays, views, {});
  const DetectionResult r = DetectTargets(img, spec);
  ASSERT_EQ(r.targets.size(), 2u);
  EXPECT_EQ(r.markers_ignored, 1);
  std::vector<int> ids{r.targets[0].target_id, r.targets[1].target_id};
  std::sort(ids.begin(), ids.end());
  EXPECT_EQ(ids, (std::vector<int>{3, 11}));
  for (const auto& o : r.targets) {
    ASSERT_EQ(o.point_ids.size(), 4u);
    EXPECT_EQ(o.point_ids[0], o.target_id * 4);
  }
}

TEST(DetectOptionsTest, ValidateNamesTheBrokenRule) {
  DetectOptions o;
  o.max_hamming = 5;
  try {
    o.Validate();
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("max_hamming"), std::string::npos);
    EXPECT_EQ(e.code(), ExitCode::kInvalidInput);
  }
  io::TargetSpec spec;
  spec.dictionary = "DICT_9X9_1";
  spec.marker_length_m = 0.1;
  EXPECT_THROW(DetectTargets(cv::Mat(10, 10, CV_8UC1, cv::Scalar(0)), spec), Error);
  spec.dictionary = "DICT_4X4_50";
  EXPECT_THROW(DetectTargets(cv::Mat(10, 10, CV_8UC3), spec), Error);
}

}  // namespace
}  // namespace fusion::calib

namespace fusion::calib {
namespace {

// Issue 20: a board's markers are consecutive ids of its dictionary from first_id; a board with
// more (a 100 x 100 ChArUco of DICT_6X6_250, within the target file's size limits) is bad input
// saying how many, not an assertion inside OpenCV.
TEST(DetectBoards, ABoardWithMoreMarkersThanItsDictionaryIsBadInput) {
  io::TargetSpec spec;
  spec.type = io::TargetType::kCharuco;
  spec.dictionary = "DICT_6X6_250";
  spec.rows = spec.cols = 100;
  spec.square_length_m = 0.04;
  spec.marker_length_m = 0.02;
  try {
    TargetLayout(spec);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_EQ(e.code(), ExitCode::kInvalidInput);
    EXPECT_NE(std::string(e.what()).find(
                  "target: a 100 x 100 board has 5000 markers from id 0, more than the 250 of "
                  "DICT_6X6_250"),
              std::string::npos)
        << e.what();
  }
  spec.rows = spec.cols = 22;  // 242 markers
  spec.first_id = 8;           // the last is id 249
  EXPECT_NO_THROW(TargetLayout(spec));
  spec.first_id = 9;
  EXPECT_THROW(TargetLayout(spec), Error);
}

TEST(DetectMarkersTest, BlackFrameAndEmptySceneGiveNoObservations) {
  io::TargetSpec markers;
  markers.dictionary = "DICT_6X6_250";
  markers.marker_length_m = 0.16;
  io::TargetSpec april = markers;
  april.dictionary = "DICT_APRILTAG_36h11";
  io::TargetSpec board;
  board.type = io::TargetType::kCheckerboard;
  board.rows = 6;
  board.cols = 9;
  board.square_length_m = 0.025;
  // 640x360: findChessboardCornersSB's exhaustive search is slow on frames without a board.
  const cv::Mat black(360, 640, CV_8UC1, cv::Scalar(0));
  // A scene without targets: the renderer's textured background only.
  const sim::PixelCornerRays rays =
      sim::ComputePixelCornerRays(CameraModel::FromHorizontalFov(640, 360, DegToRad(90.0)));
  sim::MarkerRenderOptions ro;
  ro.noise_sigma = 2.0;
  const cv::Mat empty = sim::RenderTargets(rays, {}, ro);
  for (const cv::Mat* img : {&black, &empty})
    for (const io::TargetSpec* spec : {&markers, &april, &board}) {
      const DetectionResult r = DetectTargets(*img, *spec);
      EXPECT_TRUE(r.ran);
      EXPECT_TRUE(r.targets.empty()) << io::ToString(spec->type) << " " << spec->dictionary;
    }
}

TEST(DetectMarkersTest, PreparedDetectorGivesTheSameResultAsDetectTargets) {
  io::TargetSpec spec;
  spec.dictionary = "DICT_APRILTAG_36h11";
  spec.marker_length_m = 0.16;
  const CameraModel cam = WideCamera();
  const sim::PixelCornerRays rays = sim::ComputePixelCornerRays(cam);
  const sim::PrintedTarget t = sim::MakePrintedTarget(spec, 4);
  std::mt19937_64 rng(2);
  const Isometry3 T = PoseFacingCamera(cam, Vec2(640, 360), 50, 0.16, Vec3::UnitZ(), Vec3::UnitY(),
                                       Vec3::Zero(), 20.0, rng);
  const cv::Mat img = sim::RenderTargets(rays, {{&t, T}}, {});
  const TargetDetector detector(spec);
  for (int repeat = 0; repeat < 2; ++repeat) {
    const DetectionResult a = detector.Detect(img);
    const DetectionResult b = DetectTargets(img, spec);
    ASSERT_EQ(a.targets.size(), 1u);
    ASSERT_EQ(b.targets.size(), 1u);
    EXPECT_EQ(a.detector, "apriltag3");
    for (int k = 0; k < 4; ++k) EXPECT_EQ(a.targets[0].pixels[k], b.targets[0].pixels[k]);
  }
}

}  // namespace
}  // namespace fusion::calib
