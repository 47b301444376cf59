#pragma once
// What a person checks before trusting a rig.yaml: the transform tree in words, a top and a side
// view of the sensors (frames, camera frustums, the laser's plane and field of view, the height
// band), and warnings for the usual mistakes: angles written in degrees where rpy wants radians,
// camera_link's convention (x forward, z up) used for an optical frame (z forward, x right,
// y down), cameras that cannot see the height band, sensors implausibly far apart (millimetres
// written as metres), sensors below the floor, sensors not connected to base_link.
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "fusion/io/rig.hpp"

namespace fusion::io {

struct RigCheckOptions {
  double band_min_m = 0.05;       ///< the height band's bottom in base_link (metres), as fusion-project --min-height
  double band_max_m = 1.2;        ///< its top (metres), > band_min_m
  /// Range of a camera without `range_max` in its sensor entry (metres, > 0): its frustum must
  /// meet the band within it.
  double camera_range_m = 4.0;
  /// A sensor farther than this from base_link's origin, or two sensors farther apart, is
  /// probably in millimetres (metres, > 0).
  double max_sensor_distance_m = 3.0;
  double max_sensor_height_m = 3.0;  ///< above this: probably millimetres (metres, > 0)
  /// A camera whose optical axis is more than this above or below the horizontal is probably
  /// in the wrong convention (degrees, 0..90).
  double max_optical_elevation_deg = 60.0;
  /// Depth to which the figures draw frustums and the laser's field of view (metres, > 0).
  double figure_range_m = 1.0;
  /// The figures draw the floor and the height band (false for a rig without a floor frame,
  /// e.g. a calibration set's, drawn in the first camera's body frame).
  bool draw_floor = true;
  void Validate() const;
};

struct RigWarning {
  std::string key;   ///< "transforms[2] (cam_left)", "sensors.cam_left", ...
  std::string what;  ///< one sentence, with the fix when there is an obvious one
};

struct RigSensorPose {
  std::string name;
  StreamType type = StreamType::kCamera;
  bool connected = false;  ///< reachable from base_link in the tree
  Isometry3 T_base_sensor = Isometry3::Identity();
};

struct RigCheck {
  std::vector<RigSensorPose> sensors;  ///< every sensor of the rig, by name
  std::vector<RigWarning> warnings;
};

/// Checks a rig (see the header comment). Never throws for a valid Rig.
RigCheck CheckRig(const Rig& rig, const RigCheckOptions& options = {});

/// The transform tree as indented text: each frame under its parent with xyz (m) and rpy (deg)
/// of T_parent_child, its sensor type, and for cameras where the optical axis looks in base_link
/// (azimuth left of forward, elevation above the horizontal).
std::string TransformTreeText(const Rig& rig);

/// The rpy (radians, fixed-axis XYZ as in URDF and rig.yaml) of a camera's optical frame given
/// the rpy of its body (camera_link: x forward, y left, z up) in the same parent:
/// R_optical = Rz(yaw) Ry(pitch) Rx(roll) * Rz(-pi/2) Rx(-pi/2), the ROS optical rotation
/// (rpy -pi/2, 0, -pi/2 from camera_link). A camera tilted up by t and yawed left by y has body
/// rpy (0, -t, y).
Vec3 OpticalFrameRpy(const Vec3& body_rpy_rad);

/// The top view (base_link x-y) and the side view (x-z) of the rig as BGR images with metric
/// axes, frames, frustums, the laser's plane and field of view, the band and a legend.
cv::Mat DrawRigTopView(const Rig& rig, const RigCheckOptions& options, const std::string& title);
cv::Mat DrawRigSideView(const Rig& rig, const RigCheckOptions& options, const std::string& title);

}  // namespace fusion::io
