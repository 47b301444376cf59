// Marker detection in a 1280x720 image: DetectTargets (edge-line refinement, or none) against
// what a user would otherwise write, cv::aruco::detectMarkers with default parameters (and
// with CORNER_REFINE_SUBPIX); AprilTag 36h11 through AprilTag 3 against OpenCV's decoder.
// The image: 8 markers of 25-110 px ray-traced through a distorted wide-angle lens, blur
// 0.6 px, noise 1.5 gray levels (sim/markers.hpp).
#include <benchmark/benchmark.h>

#include <random>

#include <opencv2/aruco.hpp>

#include "fusion/calib/detect.hpp"
#include "fusion/sim/markers.hpp"

namespace {

using namespace fusion;

CameraModel Camera() {
  CameraModel cam = CameraModel::FromHorizontalFov(1280, 720, DegToRad(100.0));
  cam.distortion = DistortionModel::kRadTan;
  cam.coeffs = {-0.045, 0.012, 0.0004, -0.0003, 0.0};
  return cam;
}

cv::Mat Scene(const std::string& dictionary) {
  const CameraModel cam = Camera();
  const sim::PixelCornerRays rays = sim::ComputePixelCornerRays(cam);
  io::TargetSpec spec;
  spec.type = io::TargetType::kArucoMarkers;
  spec.dictionary = dictionary;
  spec.marker_length_m = 0.16;
  std::vector<sim::PrintedTarget> targets;
  for (int i = 0; i < 8; ++i) targets.push_back(sim::MakePrintedTarget(spec, i + 1));
  std::vector<sim::TargetInView> views;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int i = 0; i < 8; ++i) {
    const Vec2 uv(160.0 + 320.0 * (i % 4), 180.0 + 360.0 * (i / 4));
    const double side_px = 25.0 + 12.0 * i;
    const Vec3 ray = cam.Ray(uv)->normalized();
    Isometry3 T = Isometry3::Identity();
    // Facing the camera (marker z towards it, y up in the image), tilted a little.
    Mat3 R;
    R.col(2) = -ray;
    R.col(0) = Vec3(0, -1, 0).cross(R.col(2)).normalized();
    R.col(1) = R.col(2).cross(R.col(0));
    T.linear() = Eigen::AngleAxisd(0.3 * U(rng), Vec3::UnitX()).toRotationMatrix() * R;
    T.translation() = cam.fx * spec.marker_length_m / side_px * ray;
    views.push_back({&targets[i], T});
  }
  sim::MarkerRenderOptions ro;
  ro.blur_sigma_px = 0.6;
  ro.noise_sigma = 1.5;
  return sim::RenderTargets(rays, views, ro);
}

io::TargetSpec Spec(const std::string& dictionary) {
  io::TargetSpec spec;
  spec.dictionary = dictionary;
  spec.marker_length_m = 0.16;
  return spec;
}

void BM_DetectTargets(benchmark::State& state, const std::string& dictionary,
                      calib::CornerRefinement refinement, double apriltag_decimate = 1.0,
                      int max_hamming = 2) {
  cv::setNumThreads(1);  // one core for every variant: CPU times compare like for like
  const cv::Mat img = Scene(dictionary);
  calib::DetectOptions opt;
  opt.refinement = refinement;
  opt.apriltag_quad_decimate = apriltag_decimate;
  opt.max_hamming = max_hamming;
  // Built once, as for an image sequence (the AprilTag decoder's tables cost ~150 ms).
  const calib::TargetDetector detector(Spec(dictionary), opt);
  size_t found = 0;
  for (auto _ : state) {
    const calib::DetectionResult r = detector.Detect(img);
    found = r.targets.size();
    benchmark::DoNotOptimize(found);
  }
  state.counters["markers"] = static_cast<double>(found);
}

void BM_OpenCvDetectMarkers(benchmark::State& state, const std::string& dictionary, int refinement) {
  cv::setNumThreads(1);
  const cv::Mat img = Scene(dictionary);
  const auto dict = cv::aruco::getPredefinedDictionary(calib::PredefinedDictionaryId(dictionary));
  auto params = cv::aruco::DetectorParameters::create();
  params->cornerRefinementMethod = refinement;
  size_t found = 0;
  for (auto _ : state) {
    std::vector<std::vector<cv::Point2f>> corners;
    std::vector<int> ids;
    cv::aruco::detectMarkers(img, dict, corners, ids, params);
    found = ids.size();
    benchmark::DoNotOptimize(found);
  }
  state.counters["markers"] = static_cast<double>(found);
}

BENCHMARK_CAPTURE(BM_DetectTargets, aruco6x6_edge_lines, "DICT_6X6_250", calib::CornerRefinement::kEdgeLines)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_DetectTargets, aruco6x6_no_refine, "DICT_6X6_250", calib::CornerRefinement::kNone)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OpenCvDetectMarkers, aruco6x6_default, "DICT_6X6_250", cv::aruco::CORNER_REFINE_NONE)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OpenCvDetectMarkers, aruco6x6_subpix, "DICT_6X6_250", cv::aruco::CORNER_REFINE_SUBPIX)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_DetectTargets, apriltag36h11_apriltag3_edge_lines, "DICT_APRILTAG_36h11",
                  calib::CornerRefinement::kEdgeLines)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_DetectTargets, apriltag36h11_apriltag3_decimate2_edge_lines, "DICT_APRILTAG_36h11",
                  calib::CornerRefinement::kEdgeLines, 2.0)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_DetectTargets, apriltag36h11_apriltag3_hamming0_edge_lines, "DICT_APRILTAG_36h11",
                  calib::CornerRefinement::kEdgeLines, 1.0, 0)
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_OpenCvDetectMarkers, apriltag36h11_opencv_default, "DICT_APRILTAG_36h11",
                  cv::aruco::CORNER_REFINE_NONE)
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
