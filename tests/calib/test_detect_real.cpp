// Detection on real photographs with independent references: AprilTag 3's own test photos
// (47 tag36h11 tags, reference corners from the library's test suite) and the gold marker
// corners of OpenCV contrib 4.6.0's aruco tests; OpenCV's stereo chessboard photos against
// OpenCV's chessboard detector.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <opencv2/aruco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "common/test_paths.hpp"
#include "fusion/calib/detect.hpp"

namespace fusion::calib {
namespace {

struct RefTag {
  int id = 0;
  std::array<Vec2, 4> p_apriltag;  // AprilTag order and pixel convention
};

std::vector<RefTag> ReadAprilTagReference(const std::filesystem::path& txt) {
  std::ifstream in(txt);
  std::vector<RefTag> out;
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    for (char& c : line)
      if (c == ',' || c == '(' || c == ')') c = ' ';
    std::istringstream s(line);
    RefTag t;
    s >> t.id;
    for (auto& p : t.p_apriltag) s >> p.x() >> p.y();
    if (s) out.push_back(t);
  }
  return out;
}

// The upstream test's tolerance for its own reference corners is 0.1 px; the reference was
// produced at apriltag commit 1c21707, the installed library (Debian 3.3) differs by up to
// 0.14 px on a few corners.
constexpr double kAprilTagReferenceTolPx = 0.15;
// AprilTag corner k of the reference is OpenCV corner kCvOf[k] (AprilTag: top-right first,
// counter-clockwise; OpenCV: top-left first, clockwise), and AprilTag pixel coordinates are
// OpenCV's + 0.5.
constexpr int kCvOf[4] = {1, 0, 3, 2};

TEST(DetectReal, AprilTagPhotosReproduceLibraryReferenceCorners) {
  const auto dir = test::DatasetsDir() / "calibration" / "apriltag_test";
  const char* images[] = {"33369213973_9d9bb4cc96_c", "34085369442_304b6bafd9_c",
                          "34139872896_defdb2f8d9_c"};
  DetectOptions opt;  // the reference was produced with quad_decimate 1, refine_edges 0
  opt.refinement = CornerRefinement::kNone;
  opt.apriltag_refine_edges = false;
  int total_ref = 0, total_matched = 0, opencv_found = 0;
  for (const char* name : images) {
    const cv::Mat gray = cv::imread((dir / (std::string(name) + ".jpg")).string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(gray.empty()) << name;
    const std::vector<RefTag> ref = ReadAprilTagReference(dir / (std::string(name) + ".txt"));
    ASSERT_FALSE(ref.empty());
    const std::vector<MarkerDetection> det = DetectMarkers(gray, "DICT_APRILTAG_36h11", opt);
    EXPECT_EQ(det.size(), ref.size()) << name;
    total_ref += static_cast<int>(ref.size());
    for (const RefTag& r : ref) {
      const Vec2 centre_cv = 0.25 * (r.p_apriltag[0] + r.p_apriltag[1] + r.p_apriltag[2] + r.p_apriltag[3]) -
                             Vec2(0.5, 0.5);
      const MarkerDetection* best = nullptr;
      double best_d = 1e9;
      for (const MarkerDetection& d : det) {
        const Vec2 c = 0.25 * (d.corners_px[0] + d.corners_px[1] + d.corners_px[2] + d.corners_px[3]);
        if ((c - centre_cv).norm() < best_d) {
          best_d = (c - centre_cv).norm();
          best = &d;
        }
      }
      ASSERT_NE(best, nullptr);
      ASSERT_LT(best_d, 1.0) << name;
      EXPECT_EQ(best->id, r.id);
      for (int k = 0; k < 4; ++k) {
        const Vec2 expected = r.p_apriltag[k] - Vec2(0.5, 0.5);
        EXPECT_LT((best->corners_px[kCvOf[k]] - expected).norm(), kAprilTagReferenceTolPx)
            << name << " corner " << k;
      }
      ++total_matched;
    }
    // OpenCV 4.6's own AprilTag decoder on the same photo, for the record.
    std::vector<std::vector<cv::Point2f>> corners;
    std::vector<int> ids;
    cv::aruco::detectMarkers(gray, cv::aruco::getPredefinedDictionary(cv::aruco::DICT_APRILTAG_36h11),
                             corners, ids);
    opencv_found += static_cast<int>(ids.size());
  }
  EXPECT_EQ(total_ref, 47);
  EXPECT_EQ(total_matched, 47);
  std::printf("AprilTag 3: %d of 47 reference tags; OpenCV 4.6 aruco: %d\n", total_matched, opencv_found);
  EXPECT_LT(opencv_found, total_matched);
}

TEST(DetectReal, AprilTagPhotosWithEdgeRefinementStayNearReference) {
  // Our refinement moves corners onto the fitted border; on real (JPEG, blurred) tags it must
  // stay close to the library's own quad fit.
  constexpr double kMaxMedianShiftPx = 0.5;
  const auto dir = test::DatasetsDir() / "calibration" / "apriltag_test";
  const cv::Mat gray = cv::imread((dir / "34139872896_defdb2f8d9_c.jpg").string(), cv::IMREAD_GRAYSCALE);
  const std::vector<RefTag> ref = ReadAprilTagReference(dir / "34139872896_defdb2f8d9_c.txt");
  const std::vector<MarkerDetection> det = DetectMarkers(gray, "DICT_APRILTAG_36h11", {});
  EXPECT_GE(det.size(), ref.size() - 1);
  std::vector<double> shifts;
  for (const MarkerDetection& d : det)
    for (const RefTag& r : ref)
      for (int k = 0; k < 4; ++k) {
        const double s = (d.corners_px[kCvOf[k]] - (r.p_apriltag[k] - Vec2(0.5, 0.5))).norm();
        if (s < 3.0) shifts.push_back(s);
      }
  ASSERT_GE(shifts.size(), 4 * (ref.size() - 1));
  std::nth_element(shifts.begin(), shifts.begin() + shifts.size() / 2, shifts.end());
  EXPECT_LT(shifts[shifts.size() / 2], kMaxMedianShiftPx);
}

struct Gold {
  std::vector<int> ids;
  std::vector<std::array<Vec2, 4>> corners;
};

Gold ReadGold(const std::string& key) {
  const auto path = test::DatasetsDir() / "calibration" / "opencv_contrib_aruco" /
                    "gold_marker_corners_from_opencv_contrib_4.6.0_tests.yml";
  cv::FileStorage fs(path.string(), cv::FileStorage::READ);
  Gold g;
  fs[key]["ids"] >> g.ids;
  for (const cv::FileNode& n : fs[key]["corners"]) {
    std::vector<int> v;
    n >> v;
    std::array<Vec2, 4> c;
    for (int k = 0; k < 4; ++k) c[k] = Vec2(v[2 * k], v[2 * k + 1]);
    g.corners.push_back(c);
  }
  return g;
}

// Upstream's tolerance for its gold corners (integer values of unrefined corners).
constexpr double kGoldTolPx = 1.0;

void CheckGold(const std::string& key, const std::string& image) {
  const Gold gold = ReadGold(key);
  ASSERT_FALSE(gold.ids.empty());
  ASSERT_EQ(gold.ids.size(), gold.corners.size());
  const cv::Mat gray = cv::imread(
      (test::DatasetsDir() / "calibration" / "opencv_contrib_aruco" / image).string(), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(gray.empty());
  for (CornerRefinement ref : {CornerRefinement::kNone, CornerRefinement::kEdgeLines}) {
    DetectOptions opt;
    opt.refinement = ref;
    opt.min_marker_perimeter_rate = 0.03;  // OpenCV's default, as upstream
    const std::vector<MarkerDetection> det = DetectMarkers(gray, "DICT_6X6_250", opt);
    for (size_t i = 0; i < gold.ids.size(); ++i) {
      const MarkerDetection* m = nullptr;
      for (const MarkerDetection& d : det)
        if (d.id == gold.ids[i]) m = &d;
      ASSERT_NE(m, nullptr) << key << " id " << gold.ids[i];
      // Upstream checks each coordinate; our refinement may move a corner by up to half a
      // pixel more (the gold values are OpenCV's unrefined integer corners).
      const double tol = kGoldTolPx + (ref == CornerRefinement::kNone ? 0.0 : 0.5);
      for (int k = 0; k < 4; ++k) {
        EXPECT_LE(std::abs(m->corners_px[k].x() - gold.corners[i][k].x()), tol)
            << key << " id " << gold.ids[i] << " corner " << k;
        EXPECT_LE(std::abs(m->corners_px[k].y() - gold.corners[i][k].y()), tol)
            << key << " id " << gold.ids[i] << " corner " << k;
      }
    }
  }
}

TEST(DetectReal, OpenCvGoldCornersSingleMarkers) { CheckGold("singlemarkersoriginal", "singlemarkersoriginal.jpg"); }
TEST(DetectReal, OpenCvGoldCornersCharucoPhoto) { CheckGold("choriginal", "img_01.jpg"); }

TEST(DetectReal, CharucoPhotoGivesChessboardCorners) {
  io::TargetSpec spec;
  spec.type = io::TargetType::kCharuco;
  spec.dictionary = "DICT_6X6_250";
  spec.cols = 5;
  spec.rows = 7;
  spec.square_length_m = 0.04;
  spec.marker_length_m = 0.02;
  const cv::Mat gray = cv::imread(
      (test::DatasetsDir() / "calibration" / "opencv_contrib_aruco" / "img_01.jpg").string(), cv::IMREAD_GRAYSCALE);
  const DetectionResult r = DetectTargets(gray, spec);
  ASSERT_EQ(r.targets.size(), 1u);
  // 4 x 6 = 24 inner corners on the 5 x 7 board, all visible in this photo.
  EXPECT_EQ(r.targets[0].point_ids.size(), 24u);
}

// OpenCV's stereo chessboard pair (9 x 6 inner corners): right09.jpg, the board near the image
// edge under the lens's strong distortion (an inner corner 49 px from the border), which
// findChessboardCornersSB misses, is found as OpenCV's findChessboardCorners finds it, at its
// corners (refined here by cornerSubPix with a window a third of a square, there with OpenCV's
// 5 x 5). Its pair left09.jpg stays with the default detector.
TEST(DetectReal, StereoChessboardNearTheImageEdgeIsFound) {
  constexpr double kMaxCornerDifferencePx = 0.3;
  io::TargetSpec spec;
  spec.type = io::TargetType::kCheckerboard;
  spec.cols = 9;
  spec.rows = 6;
  spec.square_length_m = 0.025;
  const auto dir = test::DatasetsDir() / "calibration" / "opencv_stereo_chessboard";
  for (const char* name : {"right09.jpg", "left09.jpg"}) {
    const cv::Mat gray = cv::imread((dir / name).string(), cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(gray.empty()) << name;
    const DetectionResult r = DetectTargets(gray, spec);
    ASSERT_EQ(r.targets.size(), 1u) << name << ": not found (" << r.detector << ")";
    ASSERT_EQ(r.targets[0].pixels.size(), 54u) << name;
    std::vector<cv::Point2f> cv_corners;
    ASSERT_TRUE(cv::findChessboardCorners(gray, cv::Size(9, 6), cv_corners,
                                          cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE))
        << name;
    cv::cornerSubPix(gray, cv_corners, cv::Size(5, 5), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 30, 0.01));
    // Each of ours at OpenCV's nearest (the orientation conventions may differ).
    double worst = 0.0, min_border = 1e9;
    for (const Vec2& p : r.targets[0].pixels) {
      double best = 1e9;
      for (const cv::Point2f& q : cv_corners) best = std::min(best, (p - Vec2(q.x, q.y)).norm());
      worst = std::max(worst, best);
      min_border = std::min({min_border, p.x(), p.y(), gray.cols - 1 - p.x(), gray.rows - 1 - p.y()});
    }
    std::printf("%s (%s): worst corner %.3f px from OpenCV's, nearest corner %.1f px from the border\n", name,
                r.detector.c_str(), worst, min_border);
    // The sector-based detector's corners differ from the quad-based one's by up to 1.2 px on
    // left09 (which of them is nearer the truth, a photo does not say): compared only where
    // the quad-based one ran.
    if (std::string(name) == "right09.jpg") {
      EXPECT_EQ(r.detector, "chessboard (chessboard-sb found none)");
      EXPECT_LT(worst, kMaxCornerDifferencePx) << name;
    } else {
      EXPECT_EQ(r.detector, "chessboard-sb");
    }
  }
}

}  // namespace
}  // namespace fusion::calib
