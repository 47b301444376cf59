#pragma once
// Calibration-target detection: from one 8-bit gray image and the target description
// (target.yaml, io::TargetSpec) to the TargetObservations that pose estimation and bundle
// adjustment consume (observation.hpp).
//
// Pixel convention of every output: OpenCV's, (0,0) is the centre of the top-left pixel.
// AprilTag 3 reports corners with (0.5,0.5) at the centre of the top-left pixel and in a
// different order (bottom-left first, counter-clockwise); both are converted here.
//
// Target frames (metres, z = 0 on the printed face):
//  * aruco_markers: per the log-format contract, origin at the marker centre, x right, y up,
//    z out of the face; corner 0 top-left, then clockwise (OpenCV order). Point id = id*4+corner.
//  * aruco_grid / charuco: OpenCV 4.6's own board frame (cv::aruco::GridBoard/CharucoBoard
//    object points): origin at the top-left outer corner, x right, y down the rows, z into the
//    face. Grid point id = marker id*4+corner; ChArUco point id = chessboard corner id
//    (OpenCV's charuco ids: row-major over the (rows-1)x(cols-1) inner corners).
//  * checkerboard: rows x cols INNER corners, point id = r*cols + c at (c*s, r*s, 0), the order
//    of cv::findChessboardCorners with patternSize (cols, rows).
//  * aprilgrid: Kalibr's convention: tag36h11 ids first_id.., tag i at row i / cols, column
//    i % cols, origin at the outer bottom-left corner of tag 0, x right, y up, z out of the
//    face; point id = Kalibr's (2*rows x 2*cols) grid index, 4 per tag.
#include <array>
#include <memory>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "fusion/calib/observation.hpp"
#include "fusion/core/types.hpp"
#include "fusion/io/target.hpp"

namespace fusion::calib {

/// How square-marker corners are refined after detection.
enum class CornerRefinement {
  /// Fits a straight line to each of the 4 outer edges of the marker with sub-pixel edge
  /// points sampled across the black/white border (gradient-weighted), and intersects the
  /// lines. Independent of the marker's inner bits, so it stays accurate for 25 px markers.
  kEdgeLines,
  /// cv::cornerSubPix with a window scaled to the marker size (side/8, clamped 2..7 px) and no
  /// zero zone; accurate enough for large markers, biased by inner bits for small ones.
  kScaledSubPix,
  /// The detector's own corners: OpenCV aruco CORNER_REFINE_NONE, AprilTag's quad fit.
  kNone,
};

struct DetectOptions {
  CornerRefinement refinement = CornerRefinement::kEdgeLines;  ///< marker corner refinement
  /// AprilTag families (DICT_APRILTAG_*, aprilgrid): use the AprilTag 3 library (true) or
  /// OpenCV's aruco detector with that dictionary (false; finds far fewer tags).
  bool use_apriltag_library = true;
  double apriltag_quad_decimate = 1.0;  ///< AprilTag quad_decimate (1 = full resolution), >= 1
  double apriltag_quad_sigma = 0.0;     ///< AprilTag Gaussian blur before quads (pixels), >= 0
  int apriltag_threads = 1;             ///< AprilTag worker threads, >= 1
  int max_hamming = 2;                  ///< AprilTag: max corrected bit errors, 0..3
  bool apriltag_refine_edges = true;    ///< AprilTag's own edge refinement of its quads
  /// OpenCV aruco: smallest marker perimeter as a fraction of the larger image side.
  double min_marker_perimeter_rate = 0.02;
  /// Edge-line refinement: half-width of the sampled band across each edge (pixels), > 0.
  double edge_band_px = 2.5;
  /// Edge-line refinement: fraction of each edge trimmed at both ends (corners blur), 0..0.4.
  double edge_trim_fraction = 0.12;
  /// Edge-line refinement: on strongly blurred edges (profile sigma > 1 px), fit both border
  /// edges (outer and inner-bit) with one blur model instead of the plain derivative centroid.
  bool edge_blur_model = true;
  /// A refined corner that moved more than this from the detector's corner is rejected (the
  /// marker is dropped): pixels, > 0.
  double max_refine_shift_px = 3.0;
  /// Checkerboard: use cv::findChessboardCornersSB (true) or findChessboardCorners +
  /// cornerSubPix (false). The latter also runs where the former finds no board (a board near
  /// the image edge under strong distortion).
  bool checkerboard_sb = true;
  /// 1-sigma noise assigned to marker corners / chessboard corners (pixels), > 0.
  double sigma_marker_px = 0.3;
  double sigma_chessboard_px = 0.15;
  /// Minimum number of ChArUco corners for a ChArUco observation, >= 4 (else PnP is ill posed).
  int min_charuco_corners = 4;

  /// Throws fusion::InputError naming the first broken rule.
  void Validate() const;
};

/// One square marker found in an image (any family), corners in OpenCV order and pixels.
struct MarkerDetection {
  int id = -1;
  std::array<Vec2, 4> corners_px;  ///< top-left, top-right, bottom-right, bottom-left (marker)
  double side_px = 0.0;            ///< mean edge length in pixels
  bool refined = false;            ///< corners came from the chosen refinement
};

struct DetectionResult {
  bool ran = false;  ///< false: not run / invalid image
  /// What the caller consumes: one observation per independent marker (aruco_markers), or
  /// one observation of target_id 0 for a board; empty when nothing usable was seen.
  std::vector<TargetObservation> targets;
  /// Diagnostics: every decoded marker (also those not in target.ids), after refinement.
  std::vector<MarkerDetection> markers;
  int markers_ignored = 0;        ///< decoded markers whose id the target does not list
  int markers_refine_failed = 0;  ///< markers dropped because refinement failed or jumped
  std::string detector;           ///< "opencv-aruco", "apriltag3", "chessboard-sb", ...
};

/// A detector prepared for one target and options: dictionary, boards and the AprilTag decoder
/// (whose tables take ~150 ms to build for max_hamming 2) are built once, then Detect() runs on
/// many images. Detect() is const but not thread-safe (AprilTag keeps scratch state in its
/// detector): use one TargetDetector per thread. Throws fusion::InputError for an invalid spec
/// or options.
class TargetDetector {
 public:
  explicit TargetDetector(const io::TargetSpec& spec, const DetectOptions& options = {});
  ~TargetDetector();
  TargetDetector(TargetDetector&&) noexcept;
  TargetDetector& operator=(TargetDetector&&) noexcept;
  /// As DetectTargets below.
  DetectionResult Detect(const cv::Mat& gray) const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

/// Detects the target of `spec` in an 8-bit single-channel image (a TargetDetector built for
/// this one call: prefer TargetDetector for image sequences of AprilTag targets). Markers whose refinement
/// fails are dropped (counted), never reported with a bad corner. Cost for a 1280x720 image
/// with 8 markers, one core (bench/README.md): ~9 ms ArUco with edge refinement, ~75 ms for
/// AprilTag 3 at full resolution (plus ~150 ms to build its decoder: see TargetDetector). Throws fusion::InputError for an unknown dictionary
/// or an image that is not CV_8UC1.
DetectionResult DetectTargets(const cv::Mat& gray, const io::TargetSpec& spec,
                              const DetectOptions& options = {});

/// Lower level: all markers of a dictionary (OpenCV predefined name, e.g. "DICT_6X6_250",
/// "DICT_APRILTAG_36h11"), refined as options say.
std::vector<MarkerDetection> DetectMarkers(const cv::Mat& gray, const std::string& dictionary,
                                           const DetectOptions& options = {});

/// Refines the 4 corners of one marker in place by options.refinement. Returns false (corners
/// untouched) when the refinement fails or moves a corner by more than max_refine_shift_px.
bool RefineMarkerCorners(const cv::Mat& gray, std::array<Vec2, 4>& corners_px,
                         const DetectOptions& options);

/// The OpenCV predefined dictionary of that name (cv::aruco::PREDEFINED_DICTIONARY_NAME),
/// or -1 when unknown.
int PredefinedDictionaryId(const std::string& name);

/// The 4 corners of a marker of side length_m in the contract's marker frame (OpenCV order).
std::array<Vec3, 4> MarkerCornersTarget(double length_m);

/// All points of a board target in its frame, with their ids (see the frames above): what a
/// full view of the board would produce. For aruco_markers: the 4 corners of one marker with
/// the ids of marker `marker_id`.
struct TargetPoints {
  std::vector<int> point_ids;
  std::vector<Vec3> points_target_m;
};
TargetPoints TargetLayout(const io::TargetSpec& spec, int marker_id = 0);

}  // namespace fusion::calib
