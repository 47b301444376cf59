#pragma once
// Calibration results in the formats people and other tools read: the contract's
// calibration.yaml, a JSON report, Kalibr's camchain.yaml, rig.yaml with the transforms filled
// in, URDF joint snippets, figures (PNG); and intrinsics read from Kalibr camchain and ROS
// camera_info YAML files.
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <opencv2/core/mat.hpp>

#include "fusion/calib/calibrate.hpp"
#include "fusion/calib/lidar.hpp"
#include "fusion/io/rig.hpp"

namespace fusion::calib {

/// The contract's OUT/calibration.yaml: `reference`, `cameras` (the listed cameras, each with
/// T_ref_cam, rms_px, views, plus uncertainty and rejection keys), `pairs` (consecutive listed
/// cameras: from cameras[i] to cameras[i+1], T_to_from), plus extra keys.
std::string CalibrationYaml(const CalibrationResult& result, const std::vector<std::string>& listed);

/// OUT/report.json: options, counts, per-camera results, pairs, per-view residuals, rejected
/// views and why, input warnings, graph edges and chains.
std::string ReportJson(const CalibrationResult& result, const std::vector<std::string>& listed,
                       const std::string& options_summary);

/// Kalibr camchain.yaml: cam0 = the reference, then the listed cameras, each with intrinsics
/// and T_cn_cnm1 (cam n-1 -> cam n) for n >= 1.
std::string KalibrCamchainYaml(const CalibrationResult& result, const std::vector<std::string>& listed);

/// The rig with the calibrated transforms: the first listed camera keeps its place in the
/// tree (or hangs from the reference when it has none); every other listed camera is set so
/// that T(first, camera) is the calibrated one (RigWithRelativeTransform); the reference is added under the first
/// camera when it is not in the tree. Estimated intrinsics replace the rig's.
io::Rig RigWithCalibration(io::Rig rig, const CalibrationResult& result, const std::vector<std::string>& listed);

/// Sets `moved`'s transform so that T(anchor, moved) = T_anchor_moved: under its existing
/// parent when neither that parent nor the anchor hangs below `moved`, else under `anchor`.
io::Rig RigWithRelativeTransform(io::Rig rig, const std::string& anchor, const std::string& moved,
                                const Isometry3& T_anchor_moved);

/// URDF <joint> elements (fixed) for reference -> camera of every listed camera and for each
/// pair (from -> to).
std::string UrdfJoints(const CalibrationResult& result, const std::vector<std::string>& listed);

/// One image with the measured corners (green circles), the adjusted model's reprojections
/// (red crosses) and the view's RMS written on it. Gray or BGR input, BGR output.
cv::Mat DrawView(const cv::Mat& image, const CalibView& view, const ViewResidual& residual,
                 const CameraModel& model, const Isometry3& T_cam_ref, const BundleResult& bundle);

/// A residual scatter plot per camera (du, dv in pixels, axes scaled to the camera's residuals,
/// active views green, rejected red) and a bar chart of per-view RMS by camera with the
/// rejection threshold, with axes and legends: a BGR image.
cv::Mat ResidualPlot(const CalibrationResult& result);

/// The camera-to-LiDAR result in the laser frame: the scan points, those on each board, each
/// board's cut by the scan plane under the calibrated transform, the camera's place; and every
/// point's signed distance to its board plane per board (mm) with the range sigma. `result`
/// must come from CalibrateCameraLidar(boards, ...).
cv::Mat LidarResultPlot(const std::vector<BoardScan>& boards, const LidarCalibResult& result, const std::string& camera,
                        const std::string& laser);

/// Writes every output of a calibration into `dir` (an io::OutputDir's path): calibration.yaml,
/// report.json, camchain.yaml, rig.yaml (when `rig` is given), urdf_joints.xml, figures/
/// (residuals.png; rig_top.png and rig_side.png of the calibrated rig when `rig` is given).
/// `figure_views_per_camera` images per camera are drawn (re-read from their paths; an image
/// that cannot be read again is skipped).
void WriteCalibrationOutputs(const std::filesystem::path& dir, const CalibrationResult& result,
                             const std::vector<std::string>& listed, const io::Rig* rig,
                             const std::string& options_summary, int figure_views_per_camera = 3);

/// Camera-LiDAR result as YAML (T_laser_cam, rms, uncertainty, per-board residuals).
std::string LidarCalibrationYaml(const LidarCalibResult& result, const std::string& camera, const std::string& laser);

/// Intrinsics from a Kalibr camchain.yaml (cam0, cam1, ...: camera_model pinhole, intrinsics,
/// distortion_model, distortion_coeffs, resolution, rostopic) or a ROS camera_info YAML
/// (image_width, image_height, camera_name, camera_matrix, distortion_model,
/// distortion_coefficients, ...). Kalibr entries are named by a rostopic that contains
/// "/<camera>/", else by their position in `camera_order`; camera_info by camera_name.
/// Errors (kInvalidInput) name the file and key; with a non-empty `camera_order`, so is a
/// camera that is none of them (its intrinsics would otherwise be silently ignored).
std::map<std::string, CameraModel> ReadIntrinsicsFile(const std::filesystem::path& path,
                                                      const std::vector<std::string>& camera_order);

}  // namespace fusion::calib
