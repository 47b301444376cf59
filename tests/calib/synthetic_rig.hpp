#pragma once
// Synthetic calibration observations for the estimation tests: the paper's rig (the geometry of
// sim::PaperCalibrationRig, restated here so these unit tests do not depend on the sim module),
// single markers at random poses in front of each non-reference camera and seen by the
// reference, corners projected with each camera's exact model plus Gaussian pixel noise.
// Fast (no rendering); the end-to-end test renders images instead.
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "fusion/calib/detect.hpp"
#include "fusion/calib/observation.hpp"
#include "fusion/core/camera.hpp"

namespace fusion::calib::testing {

struct RigCamera {
  std::string name;
  CameraModel camera;
  Isometry3 T_ref_cam = Isometry3::Identity();
};

/// Wide-angle reference 1.1 m behind and 0.55 m above the robot body, 10 deg down; two D435i
/// colour cameras 16 cm apart at 0.3 m, yawed yaw_deg outwards and tilted tilt_deg up.
inline std::vector<RigCamera> PaperRig(double yaw_deg = 40.0, double tilt_deg = 15.0) {
  Mat3 R_opt;  // body (x forward, y left, z up) <- optical (z forward, x right, y down)
  R_opt << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  auto Ry = [](double a) { return Eigen::AngleAxisd(a, Vec3::UnitY()).toRotationMatrix(); };
  auto Rz = [](double a) { return Eigen::AngleAxisd(a, Vec3::UnitZ()).toRotationMatrix(); };
  auto pose = [](const Mat3& R, const Vec3& t) {
    Isometry3 T = Isometry3::Identity();
    T.linear() = R;
    T.translation() = t;
    return T;
  };
  RigCamera ref;
  ref.name = "ref";
  ref.camera = CameraModel::FromHorizontalFov(1280, 720, DegToRad(100.0));
  ref.camera.distortion = DistortionModel::kRadTan;
  ref.camera.coeffs = {-0.045, 0.012, 0.0004, -0.0003, 0.0};
  const Isometry3 T_body_ref = pose(Ry(DegToRad(10.0)) * R_opt, Vec3(-1.1, 0.0, 0.55));
  std::vector<RigCamera> out{ref};
  for (int side : {+1, -1}) {
    RigCamera c;
    c.name = side > 0 ? "cam_left" : "cam_right";
    c.camera = CameraModel::FromHorizontalFov(848, 480, DegToRad(87.0));
    c.camera.distortion = DistortionModel::kRadTan;
    c.camera.coeffs = {side > 0 ? 0.031 : 0.027, -0.018, 0.0002, 0.0003, 0.0};
    const Mat3 R = Rz(side * DegToRad(yaw_deg)) * Ry(-DegToRad(tilt_deg)) * R_opt;
    c.T_ref_cam = T_body_ref.inverse() * pose(R, Vec3(0.10, side * 0.08, 0.30));
    out.push_back(c);
  }
  return out;
}

struct SyntheticSet {
  std::vector<std::string> names;  ///< [0] = reference
  std::vector<CameraModel> models;
  std::vector<Isometry3> T_ref_cam;
  std::vector<ImageObservation> observations;
  std::vector<Isometry3> T_ref_target;  ///< per instant
};

struct SyntheticOptions {
  int instants = 24;
  double marker_length_m = 0.16;
  double noise_px = 0.3;
  double min_distance_ref_m = 1.9, max_distance_ref_m = 2.9;
  double max_tilt_deg = 25.0;
  int marker_id = 3;
  unsigned seed = 1;
  /// When set (a board type), this board replaces the single marker; target id 0.
  std::optional<io::TargetSpec> board;
};

inline Mat3 RandomSmallRotation(std::mt19937& rng, double max_deg) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Vec3 axis(u(rng), u(rng), u(rng));
  axis.normalize();
  return Eigen::AngleAxisd(DegToRad(max_deg) * std::abs(u(rng)), axis).toRotationMatrix();
}

/// Projects a target of known pose into a camera; false when not fully visible from the front.
inline bool ProjectTarget(const CameraModel& cam, const Isometry3& T_cam_target, const TargetPoints& layout,
                          int target_id, double noise_px, std::mt19937& rng, TargetObservation* out,
                          double max_incidence_deg = 70.0) {
  const Vec3 cam_in_target = T_cam_target.inverse().translation();
  if (max_incidence_deg < 180.0) {  // 180: the caller checked which side the face is on
    if (cam_in_target.z() <= 0.0) return false;  // seen from behind
    if (RadToDeg(std::acos(cam_in_target.normalized().z())) > max_incidence_deg) return false;
  }
  std::normal_distribution<double> noise(0.0, noise_px);
  TargetObservation obs;
  obs.target_id = target_id;
  obs.sigma_px = std::max(noise_px, 0.05);
  for (size_t i = 0; i < layout.points_target_m.size(); ++i) {
    const auto uv = cam.Project(T_cam_target * layout.points_target_m[i]);
    if (!uv || !cam.InImage(*uv, 2.0)) return false;
    obs.point_ids.push_back(layout.point_ids[i]);
    obs.points_target_m.push_back(layout.points_target_m[i]);
    obs.pixels.push_back(*uv + Vec2(noise(rng), noise(rng)));
  }
  *out = obs;
  return true;
}

inline io::TargetSpec MarkerSpec(double length_m, int id) {
  io::TargetSpec spec;
  spec.type = io::TargetType::kArucoMarkers;
  spec.marker_length_m = length_m;
  spec.ids = {id};
  return spec;
}

/// Instants in equal groups, group k with the marker in front of camera k+1.
inline SyntheticSet MakeSyntheticSet(const SyntheticOptions& o,
                                     const std::vector<RigCamera>& cameras = PaperRig()) {
  SyntheticSet set;
  for (const auto& c : cameras) {
    set.names.push_back(c.name);
    set.models.push_back(c.camera);
    set.T_ref_cam.push_back(c.T_ref_cam);
  }
  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<double> u01(0.0, 1.0);
  const TargetPoints layout =
      o.board ? TargetLayout(*o.board) : TargetLayout(MarkerSpec(o.marker_length_m, o.marker_id), o.marker_id);
  const int target_id = o.board ? 0 : o.marker_id;
  // OpenCV boards face -z (y down the rows) and have their origin at a corner.
  const bool face_minus_z = o.board && o.board->type != io::TargetType::kAprilGrid;
  Vec3 centre = Vec3::Zero();
  for (const Vec3& p : layout.points_target_m) centre += p / static_cast<double>(layout.points_target_m.size());
  const int groups = static_cast<int>(cameras.size()) - 1;
  for (int i = 0; i < o.instants; ++i) {
    const int k = 1 + std::min(groups - 1, i * groups / o.instants);
    for (int attempt = 0; attempt < 10000; ++attempt) {
      // Target centre along a direction near camera k's axis, at a distance from the reference
      // in the window; face towards the bisector of camera k and the reference, tilted.
      const Isometry3& T_ref_k = set.T_ref_cam[k];
      const Vec3 dir_k = (T_ref_k.linear() * RandomSmallRotation(rng, 18.0) * Vec3::UnitZ()).normalized();
      const double d = 0.6 + 2.4 * u01(rng);
      const Vec3 p_ref = T_ref_k.translation() + d * dir_k;
      const double d_ref = p_ref.norm();
      if (d_ref < o.min_distance_ref_m || d_ref > o.max_distance_ref_m) continue;
      const Vec3 to_k = (T_ref_k.translation() - p_ref).normalized();
      const Vec3 to_ref = (-p_ref).normalized();
      const Vec3 z_t = (RandomSmallRotation(rng, o.max_tilt_deg) * (to_k + to_ref).normalized()).normalized();
      const Vec3 up_ref(0.0, -1.0, 0.0);
      const Vec3 y_t = (up_ref - up_ref.dot(z_t) * z_t).normalized();
      const Vec3 x_t = y_t.cross(z_t);
      Isometry3 T_ref_target = Isometry3::Identity();
      T_ref_target.linear().col(0) = x_t;
      T_ref_target.linear().col(1) = y_t;
      T_ref_target.linear().col(2) = z_t;
      T_ref_target.linear() = T_ref_target.linear() *
                              Eigen::AngleAxisd(DegToRad(30.0 * (2 * u01(rng) - 1)), Vec3::UnitZ()).toRotationMatrix();
      if (face_minus_z) T_ref_target.linear() = T_ref_target.linear() * Eigen::AngleAxisd(kPi, Vec3::UnitX());
      T_ref_target.translation() = p_ref - T_ref_target.linear() * centre;
      std::vector<ImageObservation> seen;
      for (int c = 0; c < static_cast<int>(cameras.size()); ++c) {
        TargetObservation obs;
        const Isometry3 flip(Eigen::AngleAxisd(face_minus_z ? kPi : 0.0, Vec3::UnitX()));
        // The facing check is done in a frame whose +z is the printed face's normal.
        const Isometry3 T_cam_target = set.T_ref_cam[c].inverse() * T_ref_target;
        if ((T_cam_target * flip).inverse().translation().z() <= 0.0) continue;
        if (!ProjectTarget(set.models[c], T_cam_target, layout, target_id, o.noise_px, rng, &obs, face_minus_z ? 180.0 : 70.0))
          continue;
        ImageObservation img;
        img.camera = set.names[c];
        img.t_ns = 1'000'000'000LL + static_cast<TimeNs>(i) * 500'000'000LL + c * 1000;  // 1 us skew
        img.image_path = set.names[c] + "/" + std::to_string(i) + ".png";
        img.targets = {obs};
        seen.push_back(img);
      }
      const bool ref_sees = std::any_of(seen.begin(), seen.end(), [&](const ImageObservation& s) { return s.camera == set.names[0]; });
      const bool k_sees = std::any_of(seen.begin(), seen.end(), [&](const ImageObservation& s) { return s.camera == set.names[k]; });
      if (!ref_sees || !k_sees) continue;
      for (auto& s : seen) set.observations.push_back(std::move(s));
      set.T_ref_target.push_back(T_ref_target);
      break;
    }
  }
  return set;
}

inline double RotationErrorDeg(const Isometry3& a, const Isometry3& b) {
  return RadToDeg(RotationAngle(a.linear().transpose() * b.linear()));
}
inline double TranslationErrorMm(const Isometry3& a, const Isometry3& b) {
  return 1e3 * (a.translation() - b.translation()).norm();
}

}  // namespace fusion::calib::testing
