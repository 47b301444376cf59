#pragma once
// The multi-camera calibration pipeline as functions: detections of a calibration set (a log
// directory of synchronised camera streams) -> instants -> PnP -> camera graph -> bundle
// adjustment. No state between the steps other than their explicit inputs and outputs.
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "fusion/calib/bundle.hpp"
#include "fusion/calib/detect.hpp"
#include "fusion/calib/graph.hpp"
#include "fusion/calib/lidar.hpp"
#include "fusion/calib/observation.hpp"
#include "fusion/calib/pnp.hpp"
#include "fusion/core/camera.hpp"
#include "fusion/io/log.hpp"
#include "fusion/io/target.hpp"

namespace fusion::calib {

/// Something wrong with one input image, reported once and skipped.
struct InputWarning {
  std::string camera;
  std::string path;
  std::string what;  ///< "missing file", "does not decode", "black frame", "no target detected"
};

struct CalibrateOptions {
  PnpOptions pnp;        ///< initial poses
  GraphOptions graph;    ///< initialisation of extrinsics and target poses
  BundleOptions bundle;  ///< the adjustment
  /// Frames of different cameras within this time of each other are one instant (ns, >= 0).
  TimeNs sync_tolerance_ns = kDefaultSyncToleranceNs;
  /// A camera whose reprojection RMS after the adjustment exceeds this many times the RMS of its
  /// corners' sigmas gets a model warning (CalibrationResult::model_warnings): its intrinsics (or
  /// distortion model) do not explain its images, and its reported sigmas, which assume they
  /// do, are too small. > 1.
  double model_warning_ratio = 3.0;
  void Validate() const;
};

struct CalibrationResult {
  bool ok = false;
  std::vector<std::string> cameras;  ///< all cameras, reference first
  int reference = 0;                 ///< always 0
  std::vector<CameraModel> initial_models;
  int instants = 0;
  std::vector<CalibView> views;  ///< every view with detections, with its PnP
  GraphResult graph;
  BundleResult bundle;
  std::vector<InputWarning> warnings;  ///< copied from detection by the caller, for reports
  /// Cameras whose model does not fit their images (CalibrateOptions::model_warning_ratio):
  /// path is empty, `what` says the RMS, the corner noise and what to do.
  std::vector<InputWarning> model_warnings;

  int CameraIndex(const std::string& name) const;
  /// T_to_from after adjustment.
  Isometry3 T_cam_cam(const std::string& to, const std::string& from) const {
    return bundle.T_cam_cam(CameraIndex(to), CameraIndex(from));
  }
};

/// Groups timestamps of all cameras into instants: sorted, a new instant starts when a time is
/// more than `tolerance_ns` after the first time of the current instant. Returns per input
/// index its instant and sets *count.
std::vector<int> AssignInstants(const std::vector<TimeNs>& t_ns, TimeNs tolerance_ns, int* count);

/// Calibrates `cameras` (reference first) from detections. Observations of cameras not listed
/// are ignored; a camera with two images in one instant keeps the first (InternalError is not
/// raised: it is valid input). Throws UnsolvableError when a camera cannot be reached; for a
/// camera whose views share no instant with any other camera's, it gives the median offset of
/// its frames to the nearest frame of another camera and the sync tolerance.
CalibrationResult CalibrateRig(const std::vector<std::string>& cameras, const std::vector<CameraModel>& models,
                               const std::vector<ImageObservation>& observations, const CalibrateOptions& options = {});

/// One camera's detections over a set, for a one-line summary and for saying why a camera
/// never sees the target.
struct CameraDetectionSummary {
  std::string camera;
  int images = 0;       ///< listed in its data.csv
  int with_target = 0;  ///< images with at least one usable target
  std::map<std::string, int> skipped;  ///< InputWarning::what -> images
  /// Decoded markers of the target's dictionary whose ids target.yaml does not list.
  std::set<int> ignored_ids;
  /// When no image has the target and the target is made of markers: another dictionary that
  /// finds markers in a few of its images ("" when none does), and the ids it finds.
  std::string other_dictionary;
  std::set<int> other_ids;

  /// "cam_left: target in 12 of 24 images (12 without the target)".
  std::string OneLine() const;
  /// Why no image has the target, as far as the set tells (wrong dictionary, ids, blank frames).
  std::string WhyNoTarget(const io::TargetSpec& target) const;
};

struct DetectedSet {
  std::vector<ImageObservation> observations;  ///< images with at least one target
  std::vector<InputWarning> warnings;
  int images = 0;  ///< images listed in the streams' data.csv
  std::vector<CameraDetectionSummary> cameras;  ///< in the order of the cameras asked for
};

/// Throws UnsolvableError (exit 3) naming the first camera of `set` without any image of the
/// target, with CameraDetectionSummary::WhyNoTarget.
void RequireTargetSeen(const DetectedSet& set, const io::TargetSpec& target);

struct DetectSetOptions {
  DetectOptions detect;  ///< target detection
  /// A frame whose gray-level standard deviation is below this is black/blank (gray levels).
  double blank_frame_max_stddev = 1.0;
  bool show_progress = false;  ///< a progress line on a terminal stderr
  void Validate() const;
};

/// Detects the target in every image of the cameras' streams. A missing file, an image that
/// does not decode, a black frame and a frame without target are warnings (one per image), not
/// errors; a missing stream or a malformed data.csv is an InputError naming it. For a camera
/// that never sees a marker target, up to 3 of its images are searched with the other
/// dictionaries (CameraDetectionSummary::other_dictionary).
DetectedSet DetectCalibrationSet(const io::LogDir& log, const std::vector<std::string>& cameras,
                                 const io::TargetSpec& target, const DetectSetOptions& options = {});

struct BoardScanSetOptions {
  DetectSetOptions detect;  ///< board detection in the camera images
  PnpOptions pnp;           ///< board pose from its points
  /// A scan belongs to an image when their timestamps differ by at most this (ns, >= 0).
  TimeNs sync_tolerance_ns = kDefaultSyncToleranceNs;
  /// The board's material beyond its outermost target points, on every side (metres, >= 0).
  double board_border_m = 0.0;
  /// A board pose whose PnP RMS exceeds this is not used (pixels, > 0).
  double max_pnp_rms_px = 2.0;
  void Validate() const;
};

struct BoardScanSet {
  std::vector<BoardScan> boards;
  CameraDetectionSummary detection;  ///< the camera's detections
  std::vector<InputWarning> warnings;  ///< bad images, images without a scan, poor poses
};

/// Camera-LiDAR data from a log: the board pose in every usable image of `camera` (PnP over
/// the target's points; the best hypothesis: boards have many points) paired with the scan of
/// `laser` nearest in time. The board rectangle is the bounding box of the target's layout
/// grown by board_border_m. Each board pose carries its covariance (PoseCovariance with the
/// corner sigma estimated from the PnP fit's residuals).
BoardScanSet CollectBoardScans(const io::LogDir& log, const std::string& camera, const std::string& laser,
                               const io::TargetSpec& target, const CameraModel& model,
                               const BoardScanSetOptions& options = {});

}  // namespace fusion::calib
