#pragma once
// Analytic scenes for the projection tests: axis-aligned boxes, the floor and a ceiling in
// base_link, rendered into exact depth images by closed-form ray casting, with the planar ground
// truth of every laser beam computed from the same geometry (independently of the projection).
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "fusion/core/camera.hpp"
#include "fusion/io/rig.hpp"
#include "fusion/io/streams.hpp"

namespace fusion::test {

struct AabbBox {
  Vec3 min_m, max_m;  ///< base_link, metres
};

struct AnalyticScene {
  bool floor = true;
  std::optional<double> ceiling_z_m;
  std::vector<AabbBox> boxes;

  /// Distance along dir (unit-free: the parameter s of origin + s * dir) to the first surface.
  double Cast(const Vec3& origin, const Vec3& dir, double max_s = 1e9) const;
};

/// The paper's robot: depth cameras cam_left / cam_right (848x480 by default, 87 deg HFOV, no distortion)
/// yawed +-yaw_deg outwards and tilted tilt_deg up at (0.12, +-0.10, 0.20); laser (level) at
/// (0.12, 0, 0.30). Transforms from base_link as 4x4 matrices.
io::Rig PaperRig(double yaw_deg = 40.0, double tilt_deg = 15.0, int width = 848, int height = 480);

/// Exact z-depth image of `camera` at T_base_cam (0 where nothing within max_depth_m), quantised
/// to depth_scale.
std::vector<std::uint16_t> RenderDepth(const AnalyticScene& scene, const CameraModel& camera,
                                       const Isometry3& T_base_cam, double depth_scale, double max_depth_m = 10.0);

/// The planar range from the laser origin, along the beam direction angle_rad (laser frame) to
/// the nearest box whose z extent overlaps [min_height, max_height]; +inf when none. `box_index`
/// receives the box hit (or -1).
double PlanarTruth(const AnalyticScene& scene, const Isometry3& T_base_laser, double angle_rad, double min_height_m,
                   double max_height_m, int* box_index = nullptr);

/// Whether a point of box `box` at planar position (laser frame) p_xy, at some height within
/// the band and the box, is seen unoccluded by the camera (inside the image by margin_px).
bool VisibleFromCamera(const AnalyticScene& scene, const AabbBox& box, const Vec2& p_laser_xy,
                       const Isometry3& T_base_laser, const CameraModel& camera, const Isometry3& T_base_cam,
                       double min_height_m, double max_height_m, double margin_px);

/// Writes a log directory: rig.yaml, the depth streams of `rig` rendered at each of `depth_times`
/// (a static scene), and (if scan_times is not empty) a laser stream of exact ranges of the
/// scene's boxes in the laser plane (240 deg, 0.25 deg).
void WriteAnalyticLog(const std::filesystem::path& dir, const AnalyticScene& scene, const io::Rig& rig,
                      const std::vector<TimeNs>& depth_times, const std::vector<TimeNs>& scan_times);

/// The test room: floor, ceiling at 2.4 m, a wall 2.5 m ahead and side walls, a table top floating
/// at 0.70-0.75 m to the front left, a low box (0-0.15 m) to the front right.
AnalyticScene TestRoom();

}  // namespace fusion::test
