// Real photographs: OpenCV's stereo chessboard pair (13 pairs, 9x6 inner corners, 25 mm).
// Our bundle adjustment (intrinsics estimated) against cv::stereoCalibrate on the same corners:
// same extrinsics and RMS, and pair 02 (a genuine outlier) found by the view rejection.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>

#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "fusion/calib/bundle.hpp"
#include "fusion/calib/calibrate.hpp"

namespace fusion::calib {
namespace {

namespace fs = std::filesystem;

constexpr int kCols = 9, kRows = 6;
constexpr double kSquareM = 0.025;
// Agreement with OpenCV's solution on the same (kept) views.
constexpr double kRotationAgreementDeg = 0.05;
constexpr double kTranslationAgreementMm = 0.5;
constexpr double kRmsAgreementPx = 0.02;

struct PairCorners {
  std::string name;  // "01"
  std::vector<cv::Point2f> left, right;
};

std::vector<PairCorners> DetectPairs() {
  const fs::path dir = fs::path(FUSION_SOURCE_DIR) / "datasets" / "calibration" / "opencv_stereo_chessboard";
  std::vector<PairCorners> pairs;
  for (const char* n : {"01", "02", "03", "04", "05", "06", "07", "08", "09", "11", "12", "13", "14"}) {
    PairCorners p;
    p.name = n;
    bool ok = true;
    for (const char* side : {"left", "right"}) {
      const cv::Mat gray = cv::imread((dir / (std::string(side) + n + ".jpg")).string(), cv::IMREAD_GRAYSCALE);
      std::vector<cv::Point2f> corners;
      if (gray.empty() || !cv::findChessboardCorners(gray, cv::Size(kCols, kRows), corners,
                                                     cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
        ok = false;
        break;
      }
      // The refinement of OpenCV's stereo_calib sample.
      cv::cornerSubPix(gray, corners, cv::Size(11, 11), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 30, 0.01));
      (std::string(side) == "left" ? p.left : p.right) = corners;
    }
    if (ok) pairs.push_back(p);
  }
  return pairs;
}

std::vector<cv::Point3f> BoardPoints() {
  std::vector<cv::Point3f> pts;
  for (int r = 0; r < kRows; ++r)
    for (int c = 0; c < kCols; ++c) pts.emplace_back(static_cast<float>(c * kSquareM), static_cast<float>(r * kSquareM), 0.f);
  return pts;
}

CameraModel ToModel(const cv::Mat& K, const cv::Mat& D) {
  CameraModel m;
  m.width = 640, m.height = 480;
  m.fx = K.at<double>(0, 0), m.fy = K.at<double>(1, 1), m.cx = K.at<double>(0, 2), m.cy = K.at<double>(1, 2);
  m.distortion = DistortionModel::kRadTan;
  for (int i = 0; i < 5; ++i) m.coeffs[i] = D.at<double>(i);
  return m;
}

struct CvStereo {
  double rms = 0.0;
  Isometry3 T_right_left = Isometry3::Identity();
};

CvStereo OpenCvStereo(const std::vector<PairCorners>& pairs, cv::Mat K1, cv::Mat D1, cv::Mat K2, cv::Mat D2) {
  std::vector<std::vector<cv::Point3f>> obj(pairs.size(), BoardPoints());
  std::vector<std::vector<cv::Point2f>> l, r;
  for (const auto& p : pairs) l.push_back(p.left), r.push_back(p.right);
  cv::Mat R, T, E, F;
  CvStereo out;
  out.rms = cv::stereoCalibrate(obj, l, r, K1, D1, K2, D2, cv::Size(640, 480), R, T, E, F, cv::CALIB_USE_INTRINSIC_GUESS,
                                cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-10));
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) out.T_right_left.linear()(i, j) = R.at<double>(i, j);
    out.T_right_left.translation()(i) = T.at<double>(i);
  }
  return out;
}

// Intrinsics of each camera from cv::calibrateCamera on its own corners.
void OwnIntrinsics(const std::vector<PairCorners>& pairs, cv::Mat K[2], cv::Mat D[2]) {
  for (int side = 0; side < 2; ++side) {
    std::vector<std::vector<cv::Point3f>> obj(pairs.size(), BoardPoints());
    std::vector<std::vector<cv::Point2f>> img;
    for (const auto& p : pairs) img.push_back(side == 0 ? p.left : p.right);
    std::vector<cv::Mat> rv, tv;
    cv::calibrateCamera(obj, img, cv::Size(640, 480), K[side], D[side], rv, tv);
  }
}

std::vector<ImageObservation> Observations(const std::vector<PairCorners>& pairs) {
  std::vector<ImageObservation> obs;
  const auto board = BoardPoints();
  for (size_t k = 0; k < pairs.size(); ++k) {
    for (int side = 0; side < 2; ++side) {
      ImageObservation o;
      o.camera = side == 0 ? "left" : "right";
      o.t_ns = static_cast<TimeNs>(k) * 1'000'000'000LL;
      o.image_path = o.camera + pairs[k].name + ".jpg";
      TargetObservation t;
      t.target_id = 0;
      t.sigma_px = 0.15;
      const auto& px = side == 0 ? pairs[k].left : pairs[k].right;
      for (size_t i = 0; i < px.size(); ++i) {
        t.point_ids.push_back(static_cast<int>(i));
        t.points_target_m.emplace_back(board[i].x, board[i].y, 0.0);
        t.pixels.emplace_back(px[i].x, px[i].y);
      }
      o.targets = {t};
      obs.push_back(o);
    }
  }
  return obs;
}

TEST(StereoReal, MatchesOpenCvStereoCalibrateAndRejectsPair02) {
  const std::vector<PairCorners> pairs = DetectPairs();
  ASSERT_EQ(pairs.size(), 13u);
  // Intrinsics of each camera from cv::calibrateCamera (the start of both adjustments).
  cv::Mat K[2], D[2];
  OwnIntrinsics(pairs, K, D);
  const CvStereo cv_all = OpenCvStereo(pairs, K[0].clone(), D[0].clone(), K[1].clone(), D[1].clone());

  // Ours: the same corners as observations, both cameras, intrinsics estimated.
  const std::vector<ImageObservation> obs = Observations(pairs);
  CalibrateOptions options;
  options.bundle.estimate_intrinsics = true;
  options.bundle.loss = RobustLoss::kNone;  // plain least squares, as stereoCalibrate
  const CalibrationResult r = CalibrateRig({"left", "right"}, {ToModel(K[0], D[0]), ToModel(K[1], D[1])}, obs, options);
  std::vector<std::string> rejected;
  std::vector<PairCorners> kept;
  for (size_t k = 0; k < pairs.size(); ++k) {
    bool any = false;
    for (const auto& v : r.bundle.views)
      if (v.instant == static_cast<int>(k) && v.rejected) {
        any = true;
        rejected.push_back(r.views[v.view].image.image_path);
        std::printf("rejected %s: %s\n", rejected.back().c_str(), v.reason.c_str());
      }
    if (!any) kept.push_back(pairs[k]);
  }
  const CvStereo cv_kept = OpenCvStereo(kept, K[0].clone(), D[0].clone(), K[1].clone(), D[1].clone());
  const Isometry3 T = r.T_cam_cam("right", "left");
  std::string rejected_list;
  for (const auto& s : rejected) rejected_list += s + " ";
  std::printf("OpenCV stereoCalibrate, 13 pairs: rms %.3f px, baseline %.2f mm; on the %zu kept pairs: rms %.3f px, "
              "baseline %.2f mm\nours: rms %.3f px, baseline %.2f mm, rejected: %s\n"
              "ours vs OpenCV (kept pairs): %.4f deg, %.3f mm\n",
              cv_all.rms, 1e3 * cv_all.T_right_left.translation().norm(), kept.size(), cv_kept.rms,
              1e3 * cv_kept.T_right_left.translation().norm(), r.bundle.final_rms_px, 1e3 * T.translation().norm(),
              rejected_list.c_str(),
              RadToDeg(RotationAngle(T.linear().transpose() * cv_kept.T_right_left.linear())),
              1e3 * (T.translation() - cv_kept.T_right_left.translation()).norm());
  EXPECT_TRUE(rejected_list.find("02.jpg") != std::string::npos) << "pair 02 is the outlier: " << rejected_list;
  EXPECT_LE(rejected.size(), 2u);
  EXPECT_LT(RadToDeg(RotationAngle(T.linear().transpose() * cv_kept.T_right_left.linear())), kRotationAgreementDeg);
  EXPECT_LT(1e3 * (T.translation() - cv_kept.T_right_left.translation()).norm(), kTranslationAgreementMm);
  EXPECT_NEAR(r.bundle.final_rms_px, cv_kept.rms, kRmsAgreementPx);
  EXPECT_LT(r.bundle.final_rms_px, cv_all.rms) << "without the outlier the fit is better than OpenCV's with it";
  EXPECT_TRUE(r.model_warnings.empty()) << r.model_warnings.front().camera << ": " << r.model_warnings.front().what;
}

// Fixed intrinsics: each camera's own (from cv::calibrateCamera) fit, no model warning; the right
// camera seeded with the left's (a plausible mistake: two "identical" cameras) gives a rotation
// error far beyond its reported sigma, and the summary must say so.
TEST(StereoReal, WarnsWhenTheGivenIntrinsicsDoNotFitTheImages) {
  const std::vector<PairCorners> pairs = DetectPairs();
  ASSERT_EQ(pairs.size(), 13u);
  cv::Mat K[2], D[2];
  OwnIntrinsics(pairs, K, D);
  const std::vector<ImageObservation> obs = Observations(pairs);
  CalibrateOptions options;
  options.bundle.estimate_intrinsics = false;
  const CalibrationResult own = CalibrateRig({"left", "right"}, {ToModel(K[0], D[0]), ToModel(K[1], D[1])}, obs, options);
  const CalibrationResult seeded = CalibrateRig({"left", "right"}, {ToModel(K[0], D[0]), ToModel(K[0], D[0])}, obs, options);
  const double err_deg = RadToDeg(RotationAngle(seeded.T_cam_cam("right", "left").linear().transpose() *
                                                own.T_cam_cam("right", "left").linear()));
  Vec3 sigma_rot, sigma_t;
  ASSERT_TRUE(seeded.bundle.PairSigmas(1, 0, &sigma_rot, &sigma_t));
  std::printf("own intrinsics: rms %.3f / %.3f px; the left's for the right: rms %.3f / %.3f px, rotation %.3f deg "
              "from the own-intrinsics answer, reported sigma %.4f deg\n",
              own.bundle.cameras[0].rms_px, own.bundle.cameras[1].rms_px, seeded.bundle.cameras[0].rms_px,
              seeded.bundle.cameras[1].rms_px, err_deg, sigma_rot.norm());
  for (const auto& w : seeded.model_warnings) std::printf("warning: %s: %s\n", w.camera.c_str(), w.what.c_str());
  EXPECT_TRUE(own.model_warnings.empty()) << own.model_warnings.front().camera << ": " << own.model_warnings.front().what;
  ASSERT_EQ(seeded.model_warnings.size(), 1u);
  EXPECT_EQ(seeded.model_warnings.front().camera, "right");
  EXPECT_GT(err_deg, 10.0 * sigma_rot.norm()) << "the case the warning is for: an error far beyond the sigma";
}

}  // namespace
}  // namespace fusion::calib
