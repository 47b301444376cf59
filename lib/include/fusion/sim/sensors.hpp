#pragma once
// Sensor models rendered from a World: D435i-like depth images, Hokuyo-like 2D scans, wheel
// odometry with drift and a noisy map pose (standing in for Cartographer), and the paper's rig.
//
// Frames: T_world_cam maps points of the camera's optical frame (z forward, x right, y down) into
// the world frame; T_world_laser maps the laser frame (x forward, y left, z up; beams in its xy
// plane, angle measured from +x towards +y) into the world. Planar poses are base_link in the
// world (= map) frame. Units: metres, radians, seconds, log-clock nanoseconds.
//
// Determinism: every random draw comes from the caller's std::mt19937_64. A render draws a fixed
// number of values from it and derives its draws from them (a depth frame: counter-based, a hash
// of the pixel index), so the output for a given generator state is identical whatever the
// thread count and the instruction set the kernels were dispatched to.
#include <cstdint>
#include <random>
#include <vector>

#include "fusion/core/camera.hpp"
#include "fusion/io/rig.hpp"
#include "fusion/io/streams.hpp"
#include "fusion/sim/world.hpp"

namespace fusion::sim {

// ---- Depth camera ---------------------------------------------------------------------------

/// The D435i depth stream: distortion-free pinhole (the depth stream is rectified), principal
/// point at the centre, square pixels. Defaults: 848 x 480, 87 degrees horizontal FOV
/// (fx = fy = 424 / tan(43.5 deg) = 446.8 px).
CameraModel D435DepthCamera(int width = 848, int height = 480, double hfov_deg = 87.0);

/// Depth noise and invalid pixels. The noise is Intel's stereo RMS error model for the D400
/// series (whitepaper "Tuning depth cameras for best performance"):
///   sigma_z = subpixel_rms_px * z^2 / (fx * baseline_m)
/// which with the defaults (0.08 px, 50 mm, fx = 446.8 px) is 0.36 % at 1 m, 0.72 % at 2 m.
struct DepthNoiseOptions {
  bool noise = true;                 ///< add Gaussian depth noise with sigma_z above
  double subpixel_rms_px = 0.08;     ///< stereo matching RMS disparity error, pixels
  double baseline_m = 0.050;         ///< stereo baseline, metres (D435: 50 mm)
  double min_depth_m = 0.20;         ///< nearer surfaces give 0 (D435 min-Z at 848x480 ~ 0.2 m), metres
  double max_depth_m = 10.0;         ///< farther surfaces (or none) give 0, metres
  double max_incidence_deg = 80.0;   ///< surfaces seen more obliquely than this (angle between the ray and the normal) give 0, degrees; >= 90 disables
  double dropout_rate = 0.002;       ///< probability that a valid pixel is 0 anyway (0..1)

  /// Noise-free, no random or grazing dropout: depth is the exact z quantised to depth_scale
  /// (range limits still apply).
  static DepthNoiseOptions Exact();
  void Validate() const;  ///< Error (kInvalidInput) naming the broken rule
};

/// A 16-bit depth image as the log contract stores it: value v is v * depth_scale metres of
/// z-depth in the optical frame (not range along the ray); 0 = no measurement.
struct DepthImage {
  int width = 0;
  int height = 0;
  double depth_scale = 0.001;          ///< metres per unit
  std::vector<std::uint16_t> data;     ///< row-major, width * height

  std::uint16_t at(int u, int v) const { return data[static_cast<size_t>(v) * width + u]; }
  /// Metres at pixel (u, v); 0 when invalid.
  double DepthAt(int u, int v) const { return at(u, v) * depth_scale; }
  DepthImageView view() const { return {data.data(), width, height, width, depth_scale}; }
};

/// The per-pixel rays of a camera, computed once (undistortion is costly) and reused for every
/// frame, plus the tile bounds the renderer culls with. Immutable after construction.
class CameraRays {
 public:
  explicit CameraRays(const CameraModel& camera, int tile_px = 8);
  const CameraModel& camera() const { return camera_; }
  int tile_px() const { return tile_px_; }
  int tiles_x() const { return tiles_x_; }
  int tiles_y() const { return tiles_y_; }
  /// Ray (x/z, y/z, 1) of pixel (u, v) in the optical frame; valid(u, v) false when undistortion failed.
  const Vec3f& ray(int u, int v) const { return rays_[static_cast<size_t>(v) * camera_.width + u]; }
  bool valid(int u, int v) const { return valid_[static_cast<size_t>(v) * camera_.width + u] != 0; }
  /// Bounds of x/z and y/z over the rays of tile (tx, ty): min_x, min_y, max_x, max_y.
  const Eigen::Vector4f& tile_bounds(int tx, int ty) const { return tile_bounds_[static_cast<size_t>(ty) * tiles_x_ + tx]; }

 private:
  CameraModel camera_;
  int tile_px_, tiles_x_, tiles_y_;
  std::vector<Vec3f, Eigen::aligned_allocator<Vec3f>> rays_;
  std::vector<std::uint8_t> valid_;
  std::vector<Eigen::Vector4f, Eigen::aligned_allocator<Eigen::Vector4f>> tile_bounds_;
};

/// Renders the depth image of a camera at pose T_world_cam at log time t: per pixel the z-depth
/// of the first surface (exact ray casting against the world's primitives, floor and ceiling),
/// noise and invalid pixels per `noise`, rounded to the nearest multiple of depth_scale (values
/// that do not fit 16 bits are 0). Cost, pinhole camera: O(pixels + pixels covered by the faces
/// seen of the boxes and of the prisms seen from between their caps (one multiply-add each) +
/// pixels of the cylinders' silhouettes and of the other prisms' projected bounds (one exact ray
/// test each)); a distorted camera tests every solid per pixel in its tiles. The noise is one
/// counter-based Gaussian draw per pixel (inverse CDF, vectorised). Bands of rows run in
/// parallel (TBB); about 1.4 ms of one core for an 848x480 frame of a furnished room
/// (bench/README.md). Throws InputError when `noise` or depth_scale is invalid.
DepthImage RenderDepth(const World& world, TimeNs t, const CameraRays& rays, const Isometry3& T_world_cam,
                       double depth_scale, const DepthNoiseOptions& noise, std::mt19937_64& rng);
/// Same, building the CameraRays of `camera` first (prefer the overload above for streams).
DepthImage RenderDepth(const World& world, TimeNs t, const CameraModel& camera, const Isometry3& T_world_cam,
                       double depth_scale, const DepthNoiseOptions& noise, std::mt19937_64& rng);

// ---- 2D LiDAR -------------------------------------------------------------------------------

/// A Hokuyo-like planar scanner. Defaults: 240 degrees in 0.25-degree steps (961 beams,
/// centred on +x), 0.1 .. 10 m, 1 cm range noise. Ranges beyond range_max (or no surface) and
/// below range_min are reported as +inf (no return).
struct ScanOptions {
  double angle_min_rad = -DegToRad(120.0);      ///< first beam, radians from +x
  double angle_increment_rad = DegToRad(0.25);  ///< radians between beams (> 0)
  int num_beams = 961;                          ///< beams (>= 1)
  double range_min_m = 0.10;                    ///< metres
  double range_max_m = 10.0;                    ///< metres
  double range_sigma_m = 0.01;                  ///< Gaussian range noise, metres (0: exact)
  double dropout_rate = 0.0;                    ///< probability a return is lost (reported inf)

  /// Noise-free and no dropout (range limits still apply).
  static ScanOptions Exact();
  double angle_max_rad() const { return angle_min_rad + angle_increment_rad * (num_beams - 1); }
  void Validate() const;  ///< Error (kInvalidInput) naming the broken rule
};

/// One scan from the laser at T_world_laser at log time t (t_ns of the record = t).
io::ScanRecord RenderScan(const World& world, TimeNs t, const Isometry3& T_world_laser,
                          const ScanOptions& options, std::mt19937_64& rng);

// ---- Odometry and pose --------------------------------------------------------------------

/// Wheel odometry error: a systematic part (wrong wheel radius / wheel base, fixed per run) and
/// a random walk whose variance grows with the distance and the angle travelled.
struct OdometryNoiseOptions {
  double scale_error = 0.01;                 ///< odometry distance = true distance * (1 + scale_error)
  double heading_drift_rad_per_m = 0.005;    ///< systematic heading error per metre travelled, rad/m
  double translation_sigma_m_per_sqrt_m = 0.01;    ///< random translation error, m per sqrt(m travelled)
  double rotation_sigma_rad_per_sqrt_rad = 0.01;   ///< random heading error, rad per sqrt(rad turned)
  double rotation_sigma_rad_per_sqrt_m = 0.002;    ///< random heading error, rad per sqrt(m travelled)

  static OdometryNoiseOptions Exact();  ///< all zero: odometry = truth relative to the start
  void Validate() const;
};

/// Integrates odometry along a true trajectory, step by step (for the closed loop) or over a
/// whole trajectory (SimulateOdometry). The odom frame starts at `odom_start` at the first Step.
class OdometrySimulator {
 public:
  explicit OdometrySimulator(const OdometryNoiseOptions& options, const Pose2& odom_start = Pose2{});
  /// The odometry record at t for the robot's true pose (world frame) at t. Times must increase.
  /// v and omega are the noisy increments over the step divided by its duration (0 at the first).
  io::OdometryRecord Step(TimeNs t, const Pose2& true_pose_world, std::mt19937_64& rng);
  /// The same pose, with v and omega the wheel encoders' rates at t (what a driver publishes as
  /// the twist, and what a robot takes as its velocity): the true body velocity. The odometry's
  /// errors are those of its integrated pose; errors of the rates themselves are not modelled.
  io::OdometryRecord Step(TimeNs t, const Pose2& true_pose_world, double true_v_mps, double true_omega_radps,
                          std::mt19937_64& rng);

 private:
  OdometryNoiseOptions options_;
  Pose2 odom_;
  Pose2 last_true_;
  TimeNs last_t_ = 0;
  bool started_ = false;
};

std::vector<io::OdometryRecord> SimulateOdometry(const std::vector<io::PoseRecord>& truth,
                                                 const OdometryNoiseOptions& options,
                                                 std::mt19937_64& rng);

/// Map pose noise of a SLAM system: independent Gaussian per axis and heading. Defaults give a
/// radial RMS of 5 cm (0.035 m per axis), the paper's Cartographer accuracy.
struct PoseNoiseOptions {
  double sigma_xy_m = 0.035;      ///< per axis, metres
  double sigma_theta_rad = 0.01;  ///< radians
  static PoseNoiseOptions Exact();
  void Validate() const;
};
io::PoseRecord NoisyPose(TimeNs t, const Pose2& true_pose_world, const PoseNoiseOptions& options,
                         std::mt19937_64& rng);

/// Pose of a trajectory at t: linear interpolation of x, y and (shortest-way) theta between the
/// surrounding records, clamped to the ends. `trajectory` sorted by time, non-empty.
Pose2 InterpolatePose(const std::vector<io::PoseRecord>& trajectory, TimeNs t);

// ---- The paper's robot --------------------------------------------------------------------

struct PaperRigOptions {
  double camera_yaw_deg = 40.0;     ///< each camera yawed outwards by this, degrees (left +, right -)
  double camera_tilt_deg = 15.0;    ///< both cameras pitched up by this, degrees
  double camera_x_m = 0.12;         ///< camera optical centres, base_link x, metres
  double camera_y_m = 0.10;         ///< ... +-y (left camera at +y), metres
  double camera_z_m = 0.20;         ///< ... height above the floor, metres
  double laser_x_m = 0.12;          ///< laser centre, base_link x, metres
  double laser_z_m = 0.30;          ///< laser height above the floor, metres
  double depth_scale = 0.001;       ///< metres per unit of the depth PNGs
};

/// The robot of the paper: sensors `cam_left` and `cam_right` (type depth, D435DepthCamera(),
/// optical frames), `laser` (scan, level, between the cameras), `pose` (pose) and `odom`
/// (odometry), with transforms from base_link given as xyz + rpy.
io::Rig PaperRobotRig(const PaperRigOptions& options = {});

}  // namespace fusion::sim
