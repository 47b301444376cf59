#pragma once
// Ray-traced images of calibration targets (ArUco / AprilTag markers of any OpenCV predefined
// dictionary, grid boards, ChArUco, checkerboards, Kalibr aprilgrids) seen by cameras with lens
// distortion, and whole calibration sets (log directory + ground truth beside it).
//
// Rendering: every pixel is integrated over its square footprint. Rays are traced through the
// exact inverse of the camera's distortion (CameraModel::Undistort at the pixel corners; inside
// a pixel the ray is interpolated bilinearly, an error far below 1e-4 px for any smooth lens),
// intersected with each target plane and shaded by the printed pattern. Pixels whose
// neighbourhood sees a single shade take one sample; the others are supersampled
// (options.supersampling^2 samples), so edges carry the exact area coverage. Then optional
// motion blur, a defocus disc, Gaussian blur, an illumination gradient, vignetting, gain, shot
// and read noise, 8-bit quantisation, JPEG (MarkerRenderOptions); a lens may carry terms its
// CameraModel lacks (LensResidual), and a calibration set what real cameras add
// (ImagingOptions).
// Not a homography warp: distortion bends the marker edges exactly as the lens model says.
//
// Frames: T_cam_target maps target-frame points into the camera's optical frame (z forward,
// x right, y down). Target frames are those of fusion/calib/detect.hpp.
#include <array>
#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

#include "fusion/core/camera.hpp"
#include "fusion/core/time.hpp"
#include "fusion/core/types.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/target.hpp"

namespace fusion::sim {

/// One square fiducial printed on a target: its id in the target's dictionary and its 4 outer
/// corners (black border) in the target frame, in OpenCV order (top-left, top-right,
/// bottom-right, bottom-left of the marker image).
struct PrintedMarker {
  int id = 0;
  std::array<Vec3, 4> corners_target_m;
};

/// A planar printed target: a white sheet with black squares and markers. z = 0 is the face.
struct PrintedTarget {
  std::string dictionary = "DICT_6X6_250";  ///< cv::aruco predefined name of the markers
  std::vector<PrintedMarker> markers;
  /// Black squares (chessboard fields): axis-aligned [min, max] corners in target x, y (m).
  std::vector<std::array<Vec2, 2>> black_squares_m;
  Vec2 sheet_min_m{0, 0}, sheet_max_m{0, 0};  ///< the white sheet, target x, y (metres)
  /// Normal of the printed face in the target frame: +z (contract markers, aprilgrid) or -z
  /// (OpenCV boards and checkerboards, whose y axis runs down the rows). Seen from behind, the
  /// target shows its plain back.
  Vec3 face_normal_target = Vec3::UnitZ();
};

/// The printed target that target.yaml describes. aruco_markers: the single marker
/// `marker_id` (each independent marker is its own target); boards ignore marker_id.
/// The white margin around the pattern is `margin_m` (< 0: a quarter of the marker side for
/// markers, one square for checkerboards and ChArUco, the separation for grids and aprilgrids).
PrintedTarget MakePrintedTarget(const io::TargetSpec& spec, int marker_id = 0,
                                double margin_m = -1.0);

/// Rays of every pixel corner of a camera: computed once (one Undistort per pixel corner),
/// reused for every image of that camera. (sim::CameraRays holds pixel-centre rays for depth.)
struct PixelCornerRays {
  CameraModel camera;
  /// (width+1) x (height+1) unit-z rays (x/z, y/z) at pixel corners (u - 0.5, v - 0.5);
  /// NaN where the distortion model cannot be inverted.
  std::vector<Eigen::Vector2d> corner_rays;
};
PixelCornerRays ComputePixelCornerRays(const CameraModel& camera);

/// Lens terms a calibration's camera model does not have, added to the model's distorted
/// normalised coordinates: x_d = camera.Distort(x_n) + lens.Offset(x_n). A thin prism (OpenCV's
/// s1..s4: dx = s1 r^2 + s2 r^4, dy = s3 r^2 + s4 r^4) and an 8th-order radial term
/// (radial_r8 r^8 x_n), r = |x_n|. All dimensionless; zero: the lens is the model.
struct LensResidual {
  std::array<double, 4> thin_prism{0, 0, 0, 0};  ///< s1, s2, s3, s4
  double radial_r8 = 0.0;                        ///< coefficient of r^8
  bool IsZero() const;
  Vec2 Offset(const Vec2& xn) const;
};

/// The pixel of a camera-frame point through the camera's model and the residual lens terms;
/// nullopt when z <= 0 (as CameraModel::Project).
std::optional<Vec2> ProjectThroughLens(const CameraModel& camera, const LensResidual& lens,
                                       const Vec3& p_cam);

/// Pixel-corner rays through the camera's model plus `lens` (its inverse by fixed-point
/// iteration on the model's Undistort, to 1e-10; NaN where it does not converge).
PixelCornerRays ComputePixelCornerRays(const CameraModel& camera, const LensResidual& lens);

struct TargetInView {
  const PrintedTarget* target = nullptr;  ///< not owned
  Isometry3 T_cam_target = Isometry3::Identity();
};

struct MarkerRenderOptions {
  int supersampling = 6;          ///< samples per axis in pixels at edges, 1..16
  double white_albedo = 0.90;     ///< paper, 0..1
  double black_albedo = 0.06;     ///< ink, 0..1
  double back_albedo = 0.50;      ///< back of a target, 0..1
  double background_albedo = 0.40;  ///< mean of the background, 0..1
  double background_texture = 0.15;  ///< amplitude of the smooth background pattern, 0..1
  double gain = 255.0;            ///< gray level of albedo 1 under full light, > 0
  /// Illumination change across the image: factor (1 + g * (u / width - 0.5)), |g| < 2.
  double light_gradient = 0.0;
  double blur_sigma_px = 0.0;     ///< Gaussian blur (defocus), pixels, >= 0
  double noise_sigma = 0.0;       ///< Gaussian (read) noise, gray levels, >= 0
  // What real cameras add (all off by default). In this order after the shading: the motion
  // line kernel, the defocus disc, the Gaussian blur, gain x gradient x vignetting, shot and
  // read noise, 8-bit quantisation, JPEG.
  /// Image displacement of the target over the exposure (pixels): a line kernel of this length
  /// and direction (the target's motion at its centre, uniform over the image: the targets
  /// span tens of pixels, and their rotation during an exposure moves their corners < 0.1 px).
  Vec2 motion_blur_px{0.0, 0.0};
  double defocus_radius_px = 0.0;  ///< circle of confusion: a disc kernel of this radius, px, >= 0
  /// Relative illumination loss at the image corners: factor 1 - vignetting (r / r_corner)^2,
  /// r from the principal point, 0..0.95.
  double vignetting = 0.0;
  /// Shot noise: a gray level g gets variance g / electrons_per_gray (0: none), >= 0.
  double electrons_per_gray = 0.0;
  int jpeg_quality = 0;           ///< 0: lossless; 1..100: JPEG-compressed at this quality
  std::uint64_t seed = 1;         ///< seeds the noise
  void Validate() const;          ///< InputError naming the broken rule
};

/// Renders the targets seen by one camera into an 8-bit gray image (height x width).
/// Nearer targets occlude farther ones. Cost: the 72 images of a default calibration set
/// (1280x720 + 2 x 848x480, with their PNGs) took 14-21 s wall on the team's loaded 2 cores.
cv::Mat RenderTargets(const PixelCornerRays& rays, const std::vector<TargetInView>& targets,
                      const MarkerRenderOptions& options);

// ---- Calibration sets -----------------------------------------------------------------------

struct SimCamera {
  std::string name;
  CameraModel camera;
  Isometry3 T_ref_cam = Isometry3::Identity();  ///< pose in the reference camera's frame
};

/// The paper's setting: a wide-angle reference camera `ref` (1280x720, 100 deg HFOV, radtan
/// distortion, Zed2-like) 1.1 m behind and 0.25 m above the rig, looking forward and 10 deg
/// down, and two D435i colour cameras `cam_left`, `cam_right` (848x480, 87 deg HFOV, mild
/// radtan) 16 cm apart, yawed `yaw_deg` outwards and tilted `tilt_deg` up.
/// Element 0 is the reference.
std::vector<SimCamera> PaperCalibrationRig(double yaw_deg = 40.0, double tilt_deg = 15.0);

/// What real cameras do to a calibration set beyond CalibrationSetOptions' per-image blur, gain,
/// gradient and read noise. All off by default (the ideal renders: the figures published for
/// them stay reproducible); Realistic() is `fusion-sim calibration-set --imaging realistic`.
/// Drawn from its own random stream (seeded by the set's seed), so turning a term on does not
/// move the target poses.
struct ImagingOptions {
  double max_defocus_radius_px = 0.0;  ///< per image disc radius drawn in [0, max], pixels, >= 0
  double exposure_s = 0.0;             ///< exposure time, seconds, >= 0: the target's motion blurs
  double max_speed_mps = 0.0;          ///< per instant target speed in [0, max], random direction, m/s
  double max_rate_dps = 0.0;           ///< per instant rotation rate about its centre in [0, max], deg/s
  /// Shot noise at unity gain, electrons per gray level (0: none), >= 0.
  double electrons_per_gray = 0.0;
  /// Per image analog gain in [1, max] (auto-exposure keeps the brightness): divides
  /// electrons_per_gray and multiplies the read noise (CalibrationSetOptions::noise_sigma), >= 1.
  double max_analog_gain = 1.0;
  double vignetting = 0.0;  ///< MarkerRenderOptions::vignetting of every image, 0..0.95
  int jpeg_quality = 0;     ///< 0: lossless PNGs; 1..100: every image through JPEG at this quality
  /// Lens terms the model lacks (LensResidual), for every camera: a thin prism of this magnitude
  /// (s1, s3 = magnitude x (cos, sin) of a per-camera drawn direction), and radial_r8. Dimensionless.
  double thin_prism = 0.0;
  double radial_r8 = 0.0;
  /// Instants at which the camera that is not the reference (the one the target is in front
  /// of) is exposed unsync_offset_s after the reference while the target moves; their stamps
  /// stay equal (host stamps of unsynchronised cameras do not show the offset). >= 0.
  int unsync_instants = 0;
  double unsync_offset_s = 0.0;  ///< seconds
  void Validate() const;         ///< InputError naming the broken key
  /// Defocus up to 1.2 px, 15 ms exposure with the target moving up to 0.3 m/s and 20 deg/s,
  /// shot noise of 20 e-/gray at gain 1..3, vignetting 0.35, JPEG quality 75, thin prism 4e-4
  /// and r^8 2e-4, 3 instants with one camera exposed 33 ms (a frame at 30 Hz) off.
  static ImagingOptions Realistic();
};

/// The preset named `name` ("ideal": all off, "realistic"); InputError naming `flag` otherwise.
ImagingOptions ImagingPreset(const std::string& name, const std::string& flag);
/// `base` with the keys of a YAML file (the field names above) applied on top, read strictly
/// (an unknown key is an error naming the file and key); validated.
ImagingOptions ReadImagingOptions(const std::filesystem::path& path, ImagingOptions base);
/// The YAML text of every field (the keys ReadImagingOptions reads).
std::string ImagingYaml(const ImagingOptions& imaging);

struct CalibrationSetOptions {
  /// What the log folder and the truth folder may replace (io::OutputDir): the tool's name,
  /// --overwrite; each is also kept apart from the other.
  io::OutputOptions output;
  io::OutputOptions truth_output{"fusion", "--truth", {}, {}, false};
  std::vector<SimCamera> cameras = PaperCalibrationRig();  ///< [0] = reference
  io::TargetSpec target;        ///< default: one DICT_6X6_250 marker id 3 of 0.16 m
  int instants = 24;            ///< synchronised instants, >= 1
  /// Distance of the target centre from the reference camera (metres): with the paper rig and
  /// a 0.16 m marker, 2.4-3.4 m gives the 28-45 px markers of the issue in the reference.
  double min_distance_ref_m = 2.4;
  double max_distance_ref_m = 3.4;
  double max_tilt_deg = 25.0;   ///< random tilt of the face away from the cameras' bisector
  double max_incidence_deg = 60.0;  ///< a pose seen more obliquely by a camera is re-drawn
  double min_side_px = 20.0;    ///< a pose smaller than this in a camera is re-drawn
  double max_blur_sigma_px = 0.7;  ///< per image blur drawn in [0, max]
  double noise_sigma = 2.0;     ///< gray levels
  double min_gain = 180.0, max_gain = 255.0;  ///< per image gain drawn in [min, max]
  double max_light_gradient = 0.3;  ///< per image |gradient| drawn in [0, max]
  ImagingOptions imaging;           ///< what real cameras add (default: nothing)
  TimeNs t0_ns = 1'000'000'000;  ///< first instant
  TimeNs dt_ns = 500'000'000;    ///< between instants
  std::uint64_t seed = 7;
  void Validate() const;         ///< InputError naming the broken rule
};

struct CalibrationSetTruth {
  std::vector<SimCamera> cameras;             ///< as rendered
  std::vector<TimeNs> t_ns;                   ///< per instant
  std::vector<Isometry3> T_ref_target;        ///< per instant
  /// Per instant, the cameras (index into cameras) that see the whole target.
  std::vector<std::vector<int>> visible;
  std::vector<LensResidual> lens;  ///< per camera, the lens terms its model lacks
  /// Per instant, the target's velocity (m/s) and rotation rate (rad/s) in the reference frame.
  std::vector<Vec3> v_ref_mps, w_ref_radps;
  /// Per instant, per camera: its exposure's offset from the reference's (seconds).
  std::vector<std::vector<double>> exposure_offset_s;
};

/// Renders a calibration set: instants are split into equal consecutive groups, group k with
/// the target in front of non-reference camera k (seen by it and by the reference, fully
/// inside both images). Every camera writes an image at every instant.
/// Writes `log_dir` (atomically): rig.yaml (intrinsics only, no transforms), target.yaml,
/// one camera stream per camera. Writes `truth_dir` (must not be inside log_dir):
/// truth.yaml (every camera's T_ref_cam, T_cam_right_cam_left-style pairs of consecutive
/// non-reference cameras, per instant T_ref_target and visibility; with imaging terms on, the
/// imaging section, each camera's residual lens terms and per instant the target's motion and
/// each camera's exposure offset), imaging.yaml (ReadImagingOptions reads it back) and
/// corners.csv (the true projected pixel of every target point in every image that sees the
/// target, at that image's exposure, through the lens with its residual terms).
CalibrationSetTruth WriteCalibrationSet(const std::filesystem::path& log_dir,
                                        const std::filesystem::path& truth_dir,
                                        const CalibrationSetOptions& options);

/// The YAML text of target.yaml for a spec (the keys io::ReadTarget parses).
std::string TargetYaml(const io::TargetSpec& spec);

}  // namespace fusion::sim
