// Target detection: dictionaries, marker detection front ends (OpenCV aruco / AprilTag 3),
// and the assembly of detections into TargetObservations per target type.
#include "fusion/calib/detect.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <set>

#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "calib/detect_internal.hpp"
#include "fusion/core/error.hpp"

namespace fusion::calib {
namespace {

struct DictName {
  const char* name;
  int id;
};

const DictName kDictionaries[] = {
    {"DICT_4X4_50", cv::aruco::DICT_4X4_50},
    {"DICT_4X4_100", cv::aruco::DICT_4X4_100},
    {"DICT_4X4_250", cv::aruco::DICT_4X4_250},
    {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000},
    {"DICT_5X5_50", cv::aruco::DICT_5X5_50},
    {"DICT_5X5_100", cv::aruco::DICT_5X5_100},
    {"DICT_5X5_250", cv::aruco::DICT_5X5_250},
    {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000},
    {"DICT_6X6_50", cv::aruco::DICT_6X6_50},
    {"DICT_6X6_100", cv::aruco::DICT_6X6_100},
    {"DICT_6X6_250", cv::aruco::DICT_6X6_250},
    {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000},
    {"DICT_7X7_50", cv::aruco::DICT_7X7_50},
    {"DICT_7X7_100", cv::aruco::DICT_7X7_100},
    {"DICT_7X7_250", cv::aruco::DICT_7X7_250},
    {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000},
    {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL},
    {"DICT_APRILTAG_16h5", cv::aruco::DICT_APRILTAG_16h5},
    {"DICT_APRILTAG_25h9", cv::aruco::DICT_APRILTAG_25h9},
    {"DICT_APRILTAG_36h10", cv::aruco::DICT_APRILTAG_36h10},
    {"DICT_APRILTAG_36h11", cv::aruco::DICT_APRILTAG_36h11},
};

bool IsAprilTagDictionary(int dict_id) {
  return dict_id == cv::aruco::DICT_APRILTAG_16h5 || dict_id == cv::aruco::DICT_APRILTAG_25h9 ||
         dict_id == cv::aruco::DICT_APRILTAG_36h10 || dict_id == cv::aruco::DICT_APRILTAG_36h11;
}

double MeanSide(const std::array<Vec2, 4>& c) {
  double s = 0.0;
  for (int i = 0; i < 4; ++i) s += (c[(i + 1) % 4] - c[i]).norm();
  return s / 4.0;
}

std::vector<MarkerDetection> DetectWithOpenCv(const cv::Mat& gray, int dict_id,
                                              const DetectOptions& options) {
  const cv::Ptr<cv::aruco::Dictionary> dictionary = cv::aruco::getPredefinedDictionary(dict_id);
  cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
  // Our own refinement runs afterwards; OpenCV's subpixel window snaps onto inner bits.
  params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_NONE;
  params->minMarkerPerimeterRate = options.min_marker_perimeter_rate;
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<int> ids;
  cv::aruco::detectMarkers(gray, dictionary, corners, ids, params);
  std::vector<MarkerDetection> out;
  out.reserve(ids.size());
  for (size_t i = 0; i < ids.size(); ++i) {
    MarkerDetection m;
    m.id = ids[i];
    for (int k = 0; k < 4; ++k) m.corners_px[k] = Vec2(corners[i][k].x, corners[i][k].y);
    out.push_back(m);
  }
  return out;
}

// Marker corners of a board in the board frame, from OpenCV's own object points.
std::map<int, std::array<Vec3, 4>> BoardMarkerCorners(const cv::aruco::Board& board) {
  std::map<int, std::array<Vec3, 4>> out;
  for (size_t i = 0; i < board.ids.size(); ++i) {
    std::array<Vec3, 4> c;
    for (int k = 0; k < 4; ++k) {
      const cv::Point3f& p = board.objPoints[i][k];
      c[k] = Vec3(p.x, p.y, p.z);
    }
    out[board.ids[i]] = c;
  }
  return out;
}

cv::Ptr<cv::aruco::CharucoBoard> MakeCharucoBoard(const io::TargetSpec& spec) {
  const cv::Ptr<cv::aruco::Dictionary> dict =
      cv::aruco::getPredefinedDictionary(PredefinedDictionaryId(spec.dictionary));
  cv::Ptr<cv::aruco::CharucoBoard> board = cv::aruco::CharucoBoard::create(
      spec.cols, spec.rows, static_cast<float>(spec.square_length_m),
      static_cast<float>(spec.marker_length_m), dict);
  for (int& id : board->ids) id += spec.first_id;
  return board;
}

cv::Ptr<cv::aruco::GridBoard> MakeGridBoard(const io::TargetSpec& spec) {
  const cv::Ptr<cv::aruco::Dictionary> dict =
      cv::aruco::getPredefinedDictionary(PredefinedDictionaryId(spec.dictionary));
  return cv::aruco::GridBoard::create(spec.cols, spec.rows,
                                      static_cast<float>(spec.marker_length_m),
                                      static_cast<float>(spec.marker_separation_m), dict,
                                      spec.first_id);
}

void CheckSpec(const io::TargetSpec& spec) {
  const auto need = [&spec](bool ok, const std::string& what) {
    if (!ok) throw InputError(spec.origin + ": " + what);
  };
  const bool markers = spec.type != io::TargetType::kCheckerboard;
  if (markers && spec.type != io::TargetType::kAprilGrid)
    need(PredefinedDictionaryId(spec.dictionary) >= 0,
         "unknown dictionary '" + spec.dictionary + "'");
  if (markers) need(spec.marker_length_m > 0.0, "marker_length must be > 0");
  if (spec.type != io::TargetType::kArucoMarkers)
    need(spec.rows > 0 && spec.cols > 0, "rows and cols must be > 0");
  if (spec.type == io::TargetType::kCharuco || spec.type == io::TargetType::kCheckerboard)
    need(spec.square_length_m > 0.0, "square_length must be > 0");
  if (spec.type == io::TargetType::kCharuco)
    need(spec.marker_length_m < spec.square_length_m,
         "marker_length must be smaller than square_length");
  if (spec.type == io::TargetType::kCheckerboard)
    need(spec.rows >= 2 && spec.cols >= 2, "a checkerboard needs at least 2x2 inner corners");
  // A board's markers are consecutive ids of its dictionary from first_id: they must exist.
  const int dictionary_id = PredefinedDictionaryId(spec.dictionary);
  if (markers && spec.type != io::TargetType::kArucoMarkers && dictionary_id >= 0) {
    const long long n = spec.type == io::TargetType::kCharuco
                            ? static_cast<long long>(spec.rows) * spec.cols / 2
                            : static_cast<long long>(spec.rows) * spec.cols;
    const int size = cv::aruco::getPredefinedDictionary(dictionary_id)->bytesList.rows;
    need(spec.first_id >= 0 && n + spec.first_id <= size,
         "a " + std::to_string(spec.rows) + " x " + std::to_string(spec.cols) + " board has " +
             std::to_string(n) + " markers from id " + std::to_string(spec.first_id) + ", more than the " +
             std::to_string(size) + " of " + spec.dictionary);
  }
}

// Kalibr aprilgrid point index and position (GridCalibrationTargetAprilgrid).
Vec3 AprilGridPoint(const io::TargetSpec& spec, int r, int c) {
  const double size = spec.marker_length_m;
  const double pitch = size + spec.marker_separation_m;
  return Vec3((c / 2) * pitch + (c % 2) * size, (r / 2) * pitch + (r % 2) * size, 0.0);
}

// OpenCV orders chessboard corners up to a 180 degree turn. Our frame says the square
// before corner 0 (centre (-s/2, -s/2)) is black; when rows + cols is odd the colours tell the
// two orders apart (else the printed pattern itself is symmetric and the order stays OpenCV's).
void OrientCheckerboard(const cv::Mat& gray, const io::TargetSpec& spec,
                        std::vector<cv::Point2f>& corners) {
  if ((spec.rows + spec.cols) % 2 == 0) return;
  std::vector<cv::Point2f> grid;
  for (int r = 0; r < spec.rows; ++r)
    for (int c = 0; c < spec.cols; ++c) grid.emplace_back(static_cast<float>(c), static_cast<float>(r));
  const cv::Mat H = cv::findHomography(grid, corners);
  if (H.empty()) return;
  const auto intensity = [&](float x, float y) {
    std::vector<cv::Point2f> in{{x, y}}, out;
    cv::perspectiveTransform(in, out, H);
    const int u = cvRound(out[0].x), v = cvRound(out[0].y);
    if (u < 0 || v < 0 || u >= gray.cols || v >= gray.rows) return -1.0;
    return static_cast<double>(gray.at<std::uint8_t>(v, u));
  };
  // Squares before corner 0 (black by definition) and after it along the row (white).
  const double black = intensity(-0.5f, -0.5f), white = intensity(0.5f, -0.5f);
  if (black < 0 || white < 0) return;
  if (black > white) std::reverse(corners.begin(), corners.end());
}

}  // namespace

void DetectOptions::Validate() const {
  const auto need = [](bool ok, const char* rule) {
    if (!ok) throw InputError(std::string("DetectOptions: ") + rule);
  };
  need(apriltag_quad_decimate >= 1.0, "apriltag_quad_decimate must be >= 1");
  need(apriltag_quad_sigma >= 0.0, "apriltag_quad_sigma must be >= 0");
  need(apriltag_threads >= 1, "apriltag_threads must be >= 1");
  need(max_hamming >= 0 && max_hamming <= 3, "max_hamming must be in 0..3");
  need(min_marker_perimeter_rate > 0.0 && min_marker_perimeter_rate < 4.0,
       "min_marker_perimeter_rate must be in (0, 4)");
  need(edge_band_px > 0.0, "edge_band_px must be > 0");
  need(edge_trim_fraction >= 0.0 && edge_trim_fraction <= 0.4,
       "edge_trim_fraction must be in 0..0.4");
  need(max_refine_shift_px > 0.0, "max_refine_shift_px must be > 0");
  need(sigma_marker_px > 0.0 && sigma_chessboard_px > 0.0, "sigmas must be > 0");
  need(min_charuco_corners >= 4, "min_charuco_corners must be >= 4");
}

int PredefinedDictionaryId(const std::string& name) {
  for (const DictName& d : kDictionaries)
    if (name == d.name) return d.id;
  return -1;
}

std::array<Vec3, 4> MarkerCornersTarget(double length_m) {
  const double h = 0.5 * length_m;
  return {Vec3(-h, h, 0), Vec3(h, h, 0), Vec3(h, -h, 0), Vec3(-h, -h, 0)};
}

TargetPoints TargetLayout(const io::TargetSpec& spec, int marker_id) {
  CheckSpec(spec);
  TargetPoints out;
  const auto add = [&out](int id, const Vec3& p) {
    out.point_ids.push_back(id);
    out.points_target_m.push_back(p);
  };
  switch (spec.type) {
    case io::TargetType::kArucoMarkers: {
      const auto c = MarkerCornersTarget(spec.marker_length_m);
      for (int k = 0; k < 4; ++k) add(marker_id * 4 + k, c[k]);
      break;
    }
    case io::TargetType::kArucoGrid: {
      for (const auto& [id, c] : BoardMarkerCorners(*MakeGridBoard(spec)))
        for (int k = 0; k < 4; ++k) add(id * 4 + k, c[k]);
      break;
    }
    case io::TargetType::kCharuco: {
      const auto board = MakeCharucoBoard(spec);
      for (size_t i = 0; i < board->chessboardCorners.size(); ++i) {
        const cv::Point3f& p = board->chessboardCorners[i];
        add(static_cast<int>(i), Vec3(p.x, p.y, p.z));
      }
      break;
    }
    case io::TargetType::kCheckerboard:
      for (int r = 0; r < spec.rows; ++r)
        for (int c = 0; c < spec.cols; ++c)
          add(r * spec.cols + c, Vec3(c * spec.square_length_m, r * spec.square_length_m, 0));
      break;
    case io::TargetType::kAprilGrid:
      for (int r = 0; r < 2 * spec.rows; ++r)
        for (int c = 0; c < 2 * spec.cols; ++c)
          add(r * 2 * spec.cols + c, AprilGridPoint(spec, r, c));
      break;
  }
  return out;
}

struct TargetDetector::Impl {
  io::TargetSpec spec;
  DetectOptions options;
  std::string dictionary;  // empty for checkerboards
  int dict_id = -1;
  std::unique_ptr<internal::AprilTagBackend> apriltag;  // AprilTag families with the library

  // Unrefined markers from the back end.
  std::vector<MarkerDetection> Raw(const cv::Mat& gray) const {
    return apriltag ? apriltag->Detect(gray) : DetectWithOpenCv(gray, dict_id, options);
  }
};

namespace {

std::unique_ptr<TargetDetector::Impl> MakeImpl(const io::TargetSpec& spec, const std::string& dictionary,
                                               const DetectOptions& options) {
  options.Validate();
  auto impl = std::make_unique<TargetDetector::Impl>();
  impl->spec = spec;
  impl->options = options;
  if (spec.type == io::TargetType::kCheckerboard) return impl;
  impl->dictionary = dictionary;
  impl->dict_id = PredefinedDictionaryId(dictionary);
  if (impl->dict_id < 0) throw InputError(spec.origin + ": unknown dictionary '" + dictionary + "'");
  if (IsAprilTagDictionary(impl->dict_id) && options.use_apriltag_library)
    impl->apriltag = std::make_unique<internal::AprilTagBackend>(dictionary, options);
  return impl;
}

void CheckImage(const cv::Mat& gray) {
  if (gray.empty() || gray.type() != CV_8UC1)
    throw InputError("target detection: the image must be 8-bit single-channel and not empty");
}

}  // namespace

TargetDetector::TargetDetector(const io::TargetSpec& spec, const DetectOptions& options) {
  CheckSpec(spec);
  impl_ = MakeImpl(spec,
                   spec.type == io::TargetType::kAprilGrid ? "DICT_APRILTAG_36h11" : spec.dictionary,
                   options);
}
TargetDetector::~TargetDetector() = default;
TargetDetector::TargetDetector(TargetDetector&&) noexcept = default;
TargetDetector& TargetDetector::operator=(TargetDetector&&) noexcept = default;

std::vector<MarkerDetection> DetectMarkers(const cv::Mat& gray, const std::string& dictionary,
                                           const DetectOptions& options) {
  CheckImage(gray);
  io::TargetSpec spec;
  spec.dictionary = dictionary;
  const auto impl = MakeImpl(spec, dictionary, options);
  std::vector<MarkerDetection> raw = impl->Raw(gray);
  std::vector<MarkerDetection> out;
  out.reserve(raw.size());
  for (MarkerDetection& m : raw) {
    if (options.refinement != CornerRefinement::kNone) {
      m.refined = RefineMarkerCorners(gray, m.corners_px, options);
      if (!m.refined) continue;  // never hand on a corner we could not refine
    }
    m.side_px = MeanSide(m.corners_px);
    out.push_back(m);
  }
  return out;
}

DetectionResult DetectTargets(const cv::Mat& gray, const io::TargetSpec& spec,
                              const DetectOptions& options) {
  CheckImage(gray);
  return TargetDetector(spec, options).Detect(gray);
}

DetectionResult TargetDetector::Detect(const cv::Mat& gray) const {
  CheckImage(gray);
  const io::TargetSpec& spec = impl_->spec;
  const DetectOptions& options = impl_->options;
  DetectionResult result;
  result.ran = true;

  if (spec.type == io::TargetType::kCheckerboard) {
    result.detector = options.checkerboard_sb ? "chessboard-sb" : "chessboard";
    const cv::Size pattern(spec.cols, spec.rows);
    std::vector<cv::Point2f> corners;
    bool found = false;
    if (options.checkerboard_sb) {
      found = cv::findChessboardCornersSB(
          gray, pattern, corners,
          cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY);
      // The sector-based detector misses boards whose outer row runs within a square of the
      // border under strong distortion (right09.jpg of OpenCV's stereo pair), which the
      // quad-based one finds: it gets its turn.
      if (!found) result.detector = "chessboard (chessboard-sb found none)";
    }
    if (!found) {
      found = cv::findChessboardCorners(
          gray, pattern, corners, cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE);
      if (found) {
        // Window about a third of the smallest square, so it never reaches the next corner.
        double min_step = 1e9;
        for (int r = 0; r < spec.rows; ++r)
          for (int c = 0; c + 1 < spec.cols; ++c)
            min_step = std::min<double>(
                min_step, cv::norm(corners[r * spec.cols + c + 1] - corners[r * spec.cols + c]));
        const int half = std::clamp(static_cast<int>(min_step / 3.0), 2, 11);
        cv::cornerSubPix(gray, corners, cv::Size(half, half), cv::Size(-1, -1),
                         cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 50, 1e-3));
      }
    }
    if (found && corners.size() == static_cast<size_t>(spec.rows * spec.cols))
      OrientCheckerboard(gray, spec, corners);
    if (found && corners.size() == static_cast<size_t>(spec.rows * spec.cols)) {
      TargetObservation obs;
      obs.target_id = 0;
      obs.sigma_px = options.sigma_chessboard_px;
      const TargetPoints layout = TargetLayout(spec);
      for (size_t i = 0; i < corners.size(); ++i) {
        obs.point_ids.push_back(layout.point_ids[i]);
        obs.points_target_m.push_back(layout.points_target_m[i]);
        obs.pixels.emplace_back(corners[i].x, corners[i].y);
      }
      result.targets.push_back(std::move(obs));
    }
    return result;
  }

  result.detector = impl_->apriltag ? "apriltag3" : "opencv-aruco";
  std::vector<MarkerDetection> raw = impl_->Raw(gray);
  for (MarkerDetection& m : raw) {
    if (options.refinement != CornerRefinement::kNone) {
      m.refined = RefineMarkerCorners(gray, m.corners_px, options);
      if (!m.refined) {
        ++result.markers_refine_failed;
        continue;
      }
      m.side_px = MeanSide(m.corners_px);
    }
    result.markers.push_back(m);
  }

  switch (spec.type) {
    case io::TargetType::kArucoMarkers: {
      const std::set<int> accepted(spec.ids.begin(), spec.ids.end());
      const auto corners_m = MarkerCornersTarget(spec.marker_length_m);
      // The same id twice in one image is ambiguous: keep neither.
      std::map<int, int> count;
      for (const MarkerDetection& m : result.markers) ++count[m.id];
      for (const MarkerDetection& m : result.markers) {
        if (!accepted.empty() && !accepted.count(m.id)) {
          ++result.markers_ignored;
          continue;
        }
        if (count[m.id] > 1) continue;
        TargetObservation obs;
        obs.target_id = m.id;
        obs.sigma_px = options.sigma_marker_px;
        for (int k = 0; k < 4; ++k) {
          obs.point_ids.push_back(m.id * 4 + k);
          obs.points_target_m.push_back(corners_m[k]);
          obs.pixels.push_back(m.corners_px[k]);
        }
        result.targets.push_back(std::move(obs));
      }
      break;
    }
    case io::TargetType::kArucoGrid:
    case io::TargetType::kAprilGrid: {
      TargetObservation obs;
      obs.target_id = 0;
      obs.sigma_px = options.sigma_marker_px;
      std::map<int, std::array<Vec3, 4>> board_corners;
      std::map<int, std::array<int, 4>> board_ids;
      if (spec.type == io::TargetType::kArucoGrid) {
        board_corners = BoardMarkerCorners(*MakeGridBoard(spec));
        for (const auto& kv : board_corners)
          board_ids[kv.first] = {kv.first * 4, kv.first * 4 + 1, kv.first * 4 + 2, kv.first * 4 + 3};
      } else {
        const int cols2 = 2 * spec.cols;
        for (int i = 0; i < spec.rows * spec.cols; ++i) {
          const int tr = i / spec.cols, tc = i % spec.cols;
          const int base = 2 * tr * cols2 + 2 * tc;
          // Kalibr: p[0..3] = bottom-left, bottom-right, top-right, top-left of the tag
          // -> grid points base, base+1, base+cols2+1, base+cols2. In OpenCV order (tl, tr,
          // br, bl) that is base+cols2, base+cols2+1, base+1, base.
          const std::array<int, 4> idx = {base + cols2, base + cols2 + 1, base + 1, base};
          std::array<Vec3, 4> p;
          for (int k = 0; k < 4; ++k)
            p[k] = AprilGridPoint(spec, idx[k] / cols2, idx[k] % cols2);
          board_corners[spec.first_id + i] = p;
          board_ids[spec.first_id + i] = idx;
        }
      }
      std::map<int, int> count;
      for (const MarkerDetection& m : result.markers) ++count[m.id];
      for (const MarkerDetection& m : result.markers) {
        const auto it = board_corners.find(m.id);
        if (it == board_corners.end()) {
          ++result.markers_ignored;
          continue;
        }
        if (count[m.id] > 1) continue;
        for (int k = 0; k < 4; ++k) {
          obs.point_ids.push_back(board_ids[m.id][k]);
          obs.points_target_m.push_back(it->second[k]);
          obs.pixels.push_back(m.corners_px[k]);
        }
      }
      if (!obs.point_ids.empty()) result.targets.push_back(std::move(obs));
      break;
    }
    case io::TargetType::kCharuco: {
      const auto board = MakeCharucoBoard(spec);
      std::vector<std::vector<cv::Point2f>> marker_corners;
      std::vector<int> marker_ids;
      const std::set<int> board_ids(board->ids.begin(), board->ids.end());
      for (const MarkerDetection& m : result.markers) {
        if (!board_ids.count(m.id)) {
          ++result.markers_ignored;
          continue;
        }
        std::vector<cv::Point2f> c(4);
        for (int k = 0; k < 4; ++k)
          c[k] = cv::Point2f(static_cast<float>(m.corners_px[k].x()),
                             static_cast<float>(m.corners_px[k].y()));
        marker_corners.push_back(c);
        marker_ids.push_back(m.id);
      }
      if (marker_ids.empty()) break;
      std::vector<cv::Point2f> charuco_corners;
      std::vector<int> charuco_ids;
      // Without intrinsics OpenCV interpolates with local homographies, then runs cornerSubPix
      // on the chessboard corners (saddle points: no inner-bit bias).
      cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, gray, board,
                                           charuco_corners, charuco_ids, cv::noArray(),
                                           cv::noArray(), 2);
      if (static_cast<int>(charuco_ids.size()) < options.min_charuco_corners) break;
      // OpenCV's window may reach the markers inside the white squares; refine again with a
      // window that stays within the white gap between a chessboard corner and the markers.
      double px_per_m = 0.0;
      for (const auto& c : marker_corners)
        px_per_m += 0.25 * (cv::norm(c[1] - c[0]) + cv::norm(c[2] - c[1]) + cv::norm(c[3] - c[2]) +
                            cv::norm(c[0] - c[3])) / spec.marker_length_m;
      px_per_m /= static_cast<double>(marker_corners.size());
      const double gap_px = 0.5 * (spec.square_length_m - spec.marker_length_m) * px_per_m;
      const int half = std::clamp(static_cast<int>(0.8 * gap_px), 2, 10);
      cv::cornerSubPix(gray, charuco_corners, cv::Size(half, half), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::EPS | cv::TermCriteria::COUNT, 50, 1e-3));
      if (cv::aruco::testCharucoCornersCollinear(board, charuco_ids)) break;
      TargetObservation obs;
      obs.target_id = 0;
      obs.sigma_px = options.sigma_chessboard_px;
      for (size_t i = 0; i < charuco_ids.size(); ++i) {
        const cv::Point3f& p = board->chessboardCorners[charuco_ids[i]];
        obs.point_ids.push_back(charuco_ids[i]);
        obs.points_target_m.push_back(Vec3(p.x, p.y, p.z));
        obs.pixels.emplace_back(charuco_corners[i].x, charuco_corners[i].y);
      }
      result.targets.push_back(std::move(obs));
      break;
    }
    case io::TargetType::kCheckerboard:
      break;  // handled above
  }
  return result;
}

}  // namespace fusion::calib
