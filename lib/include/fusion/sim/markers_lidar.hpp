#pragma once
// Rendered camera-to-LiDAR calibration sets: a planar board (a printed calibration target on a
// rigid plate) held at several poses in front of one of the robot's cameras, tilted so that the
// 2D LiDAR's scan plane cuts it along lines of different directions. The camera images are
// ray-traced as in markers.hpp; the scans are ray-cast against the world (floor and the walls of
// a room) and the board, whichever is nearer, with the Hokuyo's range noise.
//
// The board is a zero-thickness rectangle (the printed sheet) with a full 3D pose. It is not one
// of World's primitives (those are boxes rotated about z only, so a board on them would be
// vertical, and vertical boards leave the laser's roll, pitch and height unobservable); the scan
// takes the nearer of the world's exact return (RenderScan, noise-free) and the board's exact
// intersection, then adds the scan's noise.
//
// Frames: base_link (x forward, y left, z up, on the floor) is the world frame (the robot stands
// at the origin). The log's rig.yaml carries the *nominal* (mechanical-drawing) mounting of the
// camera; the truth, beside the log, carries the true one, off by a random mounting error, so
// that a calibration seeded from rig.yaml has something to find.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "fusion/core/camera.hpp"
#include "fusion/core/time.hpp"
#include "fusion/core/types.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/target.hpp"
#include "fusion/sim/sensors.hpp"

namespace fusion::sim {

struct LidarCalibrationSetOptions {
  /// What the log folder and the truth folder may replace (io::OutputDir): the tool's name,
  /// --overwrite; each is also kept apart from the other.
  io::OutputOptions output;
  io::OutputOptions truth_output{"fusion", "--truth", {}, {}, false};
  std::string camera_name = "cam_left";
  std::string laser_name = "laser";
  /// The colour camera (848x480, 87 deg HFOV, mild radtan: PaperCalibrationRig's cam_left).
  CameraModel camera = CameraModel::FromHorizontalFov(848, 480, DegToRad(87.0));
  /// Nominal mountings in base_link: the paper robot's left camera (yawed 40 deg out, tilted 15
  /// deg up, PaperRigOptions' position) and the level laser at 0.30 m.
  Isometry3 T_base_cam_nominal = Isometry3::Identity();
  Isometry3 T_base_laser = Isometry3::Identity();
  /// The true camera mounting differs from the nominal by a rotation of this angle about a
  /// random axis (degrees) and a translation of this length in a random direction (metres).
  double mounting_error_deg = 2.0;
  double mounting_error_m = 0.02;
  ScanOptions scan;  ///< the Hokuyo: 240 deg at 0.25 deg, 1 cm range noise
  /// The board: default a ChArUco of 5 x 7 squares of 7 cm (DICT_6X6_250, 5.2 cm markers) with
  /// one square of white margin, a 0.63 x 0.49 m plate.
  io::TargetSpec target;
  int instants = 15;  ///< board poses, >= 3
  /// Horizontal distance of the board's centre from the laser (metres).
  double min_distance_m = 0.9, max_distance_m = 2.0;
  double max_tilt_deg = 35.0;      ///< random tilt of the board away from facing the camera
  double max_roll_deg = 20.0;      ///< random in-plane rotation of the board
  double max_incidence_deg = 60.0; ///< camera or laser seeing the board more obliquely: re-drawn
  /// The scan line must cross the board's pattern (the target's points' bounding box, shrunk by
  /// 2 cm) over at least this length (metres).
  double min_scan_chord_m = 0.15;
  double min_board_height_m = 0.02;  ///< the plate's lowest corner above the floor (metres)
  double room_half_size_m = 4.0;     ///< walls of a square room around the robot (metres)
  double max_blur_sigma_px = 0.7;    ///< per image blur drawn in [0, max]
  double noise_sigma = 2.0;          ///< image noise, gray levels
  double min_gain = 180.0, max_gain = 255.0;
  double max_light_gradient = 0.3;
  TimeNs t0_ns = 1'000'000'000;
  TimeNs dt_ns = 500'000'000;        ///< between instants
  TimeNs scan_offset_ns = 2'000'000; ///< scan time - image time (within the 5 ms sync tolerance)
  std::uint64_t seed = 11;

  LidarCalibrationSetOptions();  ///< fills the mountings, camera distortion and target above
  void Validate() const;         ///< InputError naming the broken rule
};

struct LidarCalibrationSetTruth {
  Isometry3 T_base_cam = Isometry3::Identity();  ///< true
  Isometry3 T_base_laser = Isometry3::Identity();
  Isometry3 T_laser_cam = Isometry3::Identity();          ///< true
  Isometry3 T_laser_cam_nominal = Isometry3::Identity();  ///< rig.yaml's (the seed)
  /// The plate beyond the target's points' bounding box on every side (metres): what
  /// `fusion-calibrate lidar --board-border` takes.
  double board_border_m = 0.0;
  std::vector<TimeNs> t_ns;               ///< image times
  std::vector<Isometry3> T_cam_board;     ///< per instant, in the target's frame
  std::vector<int> board_returns;         ///< per instant, scan returns on the plate
};

/// Renders the set. Writes `log_dir` (atomically): rig.yaml (the camera's intrinsics, the
/// laser, the nominal transforms base_link -> camera and base_link -> laser), target.yaml, the
/// camera stream and the scan stream. Writes `truth_dir` (outside log_dir): truth.yaml with
/// T_laser_cam, T_laser_cam_nominal, T_base_cam, T_base_laser, board_border_m, range_sigma_m
/// and per instant t_ns, T_cam_board and board_returns. InputError when no valid pose is found.
LidarCalibrationSetTruth WriteLidarCalibrationSet(const std::filesystem::path& log_dir,
                                                  const std::filesystem::path& truth_dir,
                                                  const LidarCalibrationSetOptions& options);

}  // namespace fusion::sim
