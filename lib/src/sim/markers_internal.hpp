#pragma once
// Private to the sim module: geometry helpers shared by the rendered calibration sets
// (markers_set.cpp: camera-camera, markers_lidar_set.cpp: camera-LiDAR).
#include <cstdint>
#include <filesystem>
#include <iomanip>
#include <random>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "fusion/calib/detect.hpp"
#include "fusion/core/camera.hpp"
#include "fusion/core/types.hpp"
#include "fusion/sim/markers.hpp"

namespace fusion::sim::internal {

inline Mat3 Ry(double a) { return Eigen::AngleAxisd(a, Vec3::UnitY()).toRotationMatrix(); }
inline Mat3 Rz(double a) { return Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix(); }

/// Optical frame (z forward, x right, y down) in a body frame (x forward, y left, z up).
inline Mat3 R_body_optical() {
  Mat3 R;
  R.col(0) = Vec3(0, -1, 0);
  R.col(1) = Vec3(0, 0, -1);
  R.col(2) = Vec3(1, 0, 0);
  return R;
}

inline Isometry3 MakePose(const Mat3& R, const Vec3& t) {
  Isometry3 T = Isometry3::Identity();
  T.linear() = R;
  T.translation() = t;
  return T;
}

/// 16 numbers row-major in brackets, 12 significant digits (truth files).
inline std::string Matrix16(const Isometry3& T) {
  std::ostringstream s;
  s << std::setprecision(12) << "[";
  const Mat4 M = T.matrix();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) s << (r + c ? ", " : "") << M(r, c);
  s << "]";
  return s.str();
}

/// A set's two outputs (the log and the truth beside it), each kept apart from the other; both
/// checked at once (before any rendering) by Check().
struct SetOutputs {
  io::OutputOptions log, truth;
  SetOutputs(io::OutputOptions log_options, const std::filesystem::path& log_dir, io::OutputOptions truth_options,
             const std::filesystem::path& truth_dir)
      : log(std::move(log_options)), truth(std::move(truth_options)) {
    log.siblings.emplace_back(truth.flag, truth_dir);
    truth.siblings.emplace_back(log.flag, log_dir);
  }
};

/// Projected points of the whole target in a camera, or empty when one is behind it.
inline std::vector<Vec2> ProjectAll(const CameraModel& cam, const Isometry3& T_cam_target,
                                    const std::vector<Vec3>& pts) {
  std::vector<Vec2> out;
  for (const Vec3& p : pts) {
    const auto uv = cam.Project(T_cam_target * p);
    if (!uv) return {};
    out.push_back(*uv);
  }
  return out;
}

/// The outline of the printed pattern (sheet corners and every layout point): it must be inside
/// the image for a view to count as "sees the whole target".
inline std::vector<Vec3> Outline(const PrintedTarget& t, const calib::TargetPoints& layout) {
  std::vector<Vec3> pts = layout.points_target_m;
  pts.emplace_back(t.sheet_min_m.x(), t.sheet_min_m.y(), 0);
  pts.emplace_back(t.sheet_max_m.x(), t.sheet_min_m.y(), 0);
  pts.emplace_back(t.sheet_max_m.x(), t.sheet_max_m.y(), 0);
  pts.emplace_back(t.sheet_min_m.x(), t.sheet_max_m.y(), 0);
  return pts;
}

/// Centre of the printed sheet in the target frame.
inline Vec3 SheetCentre(const PrintedTarget& t) {
  return Vec3(0.5 * (t.sheet_min_m.x() + t.sheet_max_m.x()), 0.5 * (t.sheet_min_m.y() + t.sheet_max_m.y()), 0.0);
}

/// Cosine of the angle between the printed face's normal and the line of sight to the sheet's
/// centre (1: seen head-on; <= 0: seen from behind).
inline double FaceCosine(const PrintedTarget& t, const Isometry3& T_cam_target) {
  const Vec3 face = T_cam_target.linear() * t.face_normal_target;
  return -face.dot((T_cam_target * SheetCentre(t)).normalized());
}

/// Per-image conditions as the calibration sets draw them, in this order from `rng`: blur in
/// [0, max_blur_sigma_px], gain in [min_gain, max_gain], light gradient in +-max_light_gradient.
inline MarkerRenderOptions DrawImageConditions(double max_blur_sigma_px, double noise_sigma, double min_gain,
                                               double max_gain, double max_light_gradient, std::uint64_t seed,
                                               std::mt19937_64& rng) {
  std::uniform_real_distribution<double> U(0.0, 1.0);
  MarkerRenderOptions ro;
  ro.blur_sigma_px = max_blur_sigma_px * U(rng);
  ro.noise_sigma = noise_sigma;
  ro.gain = min_gain + (max_gain - min_gain) * U(rng);
  ro.light_gradient = max_light_gradient * (2.0 * U(rng) - 1.0);
  ro.seed = seed;
  return ro;
}

}  // namespace fusion::sim::internal
