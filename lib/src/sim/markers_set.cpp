// Rendered calibration sets: the paper's rig, random target poses seen by the reference and one
// rig camera at a time, the log directory, and the ground truth beside it.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <random>
#include <sstream>

#include "fusion/calib/detect.hpp"
#include "fusion/core/error.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/rig.hpp"
#include "fusion/io/streams.hpp"
#include "fusion/sim/markers.hpp"
#include "sim/markers_internal.hpp"

namespace fusion::sim {
namespace {

using internal::MakePose;
using internal::Matrix16;
using internal::Outline;
using internal::ProjectAll;
using internal::R_body_optical;
using internal::Ry;
using internal::Rz;

struct ViewCheck {
  bool sees = false;
  double side_px = 0.0;
};

ViewCheck Check(const SimCamera& cam, const Isometry3& T_ref_target, const PrintedTarget& target,
                const std::vector<Vec3>& outline, const CalibrationSetOptions& o) {
  ViewCheck out;
  const Isometry3 T_cam_target = cam.T_ref_cam.inverse() * T_ref_target;
  if (internal::FaceCosine(target, T_cam_target) < std::cos(DegToRad(o.max_incidence_deg))) return out;
  const std::vector<Vec2> uv = ProjectAll(cam.camera, T_cam_target, outline);
  if (uv.empty()) return out;
  constexpr double kMarginPx = 4.0;
  for (const Vec2& p : uv)
    if (!cam.camera.InImage(p, kMarginPx)) return out;
  // Smallest feature size: the side of the smallest marker / square in pixels, from the first
  // four layout points (a marker's corners, or a row of chessboard corners).
  double side = 1e9;
  if (!target.markers.empty()) {
    for (const PrintedMarker& m : target.markers) {
      const auto c = ProjectAll(cam.camera, T_cam_target,
                                {m.corners_target_m.begin(), m.corners_target_m.end()});
      for (int k = 0; k < 4; ++k) side = std::min(side, (c[(k + 1) % 4] - c[k]).norm());
    }
  } else {
    side = (uv[1] - uv[0]).norm();
  }
  out.side_px = side;
  out.sees = side >= o.min_side_px;
  return out;
}

}  // namespace

std::vector<SimCamera> PaperCalibrationRig(double yaw_deg, double tilt_deg) {
  // Body frame of the robot: x forward, y left, z up.
  const Mat3 R_opt = R_body_optical();
  SimCamera ref;
  ref.name = "ref";
  ref.camera = CameraModel::FromHorizontalFov(1280, 720, DegToRad(100.0));
  ref.camera.distortion = DistortionModel::kRadTan;
  ref.camera.coeffs = {-0.045, 0.012, 0.0004, -0.0003, 0.0};
  const Isometry3 T_body_ref = MakePose(Ry(DegToRad(10.0)) * R_opt, Vec3(-1.1, 0.0, 0.55));
  std::vector<SimCamera> out{ref};
  for (int side : {+1, -1}) {
    SimCamera c;
    c.name = side > 0 ? "cam_left" : "cam_right";
    c.camera = CameraModel::FromHorizontalFov(848, 480, DegToRad(87.0));
    c.camera.distortion = DistortionModel::kRadTan;
    c.camera.coeffs = {side > 0 ? 0.031 : 0.027, -0.018, 0.0002, 0.0003, 0.0};
    // Yaw outwards (left camera to +y), then tilt up: R = Rz(yaw) Ry(-tilt) R_opt.
    const Mat3 R = Rz(side * DegToRad(yaw_deg)) * Ry(-DegToRad(tilt_deg)) * R_opt;
    const Isometry3 T_body_cam = MakePose(R, Vec3(0.10, side * 0.08, 0.30));
    c.T_ref_cam = T_body_ref.inverse() * T_body_cam;
    out.push_back(c);
  }
  return out;
}

void CalibrationSetOptions::Validate() const {
  const auto need = [](bool ok, const char* rule) {
    if (!ok) throw InputError(std::string("CalibrationSetOptions: ") + rule);
  };
  need(cameras.size() >= 2, "needs a reference and at least one other camera");
  need(instants >= 1, "instants must be >= 1");
  need(min_distance_ref_m > 0.0 && max_distance_ref_m >= min_distance_ref_m,
       "0 < min_distance_ref_m <= max_distance_ref_m");
  need(max_tilt_deg >= 0.0 && max_tilt_deg < 80.0, "max_tilt_deg must be in [0, 80)");
  need(max_incidence_deg > 0.0 && max_incidence_deg < 89.0, "max_incidence_deg must be in (0, 89)");
  need(min_side_px > 0.0, "min_side_px must be > 0");
  need(max_blur_sigma_px >= 0.0 && noise_sigma >= 0.0, "blur and noise must be >= 0");
  need(min_gain > 0.0 && max_gain >= min_gain, "0 < min_gain <= max_gain");
  need(max_light_gradient >= 0.0 && max_light_gradient < 2.0, "max_light_gradient in [0, 2)");
  need(dt_ns > 0, "dt_ns must be > 0");
  imaging.Validate();
  need(imaging.unsync_instants <= instants, "imaging: unsync_instants must be <= instants");
  for (const SimCamera& c : cameras)
    need(!c.name.empty() && c.camera.width > 0 && c.camera.height > 0, "a camera without name or size");
}

std::string TargetYaml(const io::TargetSpec& spec) {
  std::ostringstream s;
  s << std::setprecision(10);
  const auto ids = [&] {
    s << "ids: [";
    for (size_t i = 0; i < spec.ids.size(); ++i) s << (i ? ", " : "") << spec.ids[i];
    s << "]\n";
  };
  switch (spec.type) {
    case io::TargetType::kArucoMarkers:
      s << "target_type: aruco_markers\ndictionary: " << spec.dictionary
        << "\nmarker_length: " << spec.marker_length_m << "\n";
      if (!spec.ids.empty()) ids();
      break;
    case io::TargetType::kArucoGrid:
      s << "target_type: aruco_grid\ndictionary: " << spec.dictionary << "\nrows: " << spec.rows
        << "\ncols: " << spec.cols << "\nmarker_length: " << spec.marker_length_m
        << "\nmarker_separation: " << spec.marker_separation_m << "\nfirst_id: " << spec.first_id
        << "\n";
      break;
    case io::TargetType::kCharuco:
      s << "target_type: charuco\ndictionary: " << spec.dictionary << "\nrows: " << spec.rows
        << "\ncols: " << spec.cols << "\nsquare_length: " << spec.square_length_m
        << "\nmarker_length: " << spec.marker_length_m << "\nfirst_id: " << spec.first_id << "\n";
      break;
    case io::TargetType::kCheckerboard:
      s << "target_type: checkerboard\nrows: " << spec.rows << "\ncols: " << spec.cols
        << "\nsquare_length: " << spec.square_length_m << "\n";
      break;
    case io::TargetType::kAprilGrid:  // as Kalibr writes it
      s << "target_type: 'aprilgrid'\ntagCols: " << spec.cols << "\ntagRows: " << spec.rows
        << "\ntagSize: " << spec.marker_length_m
        << "\ntagSpacing: " << spec.marker_separation_m / spec.marker_length_m
        << "\ncodeOffset: " << spec.first_id << "\n";
      break;
  }
  return s.str();
}

CalibrationSetTruth WriteCalibrationSet(const std::filesystem::path& log_dir,
                                        const std::filesystem::path& truth_dir,
                                        const CalibrationSetOptions& options) {
  options.Validate();
  // Before rendering: neither folder may hold the other or replace what is not ours.
  const internal::SetOutputs outputs(options.output, log_dir, options.truth_output, truth_dir);
  io::CheckOutputPath(log_dir, outputs.log);
  io::CheckOutputPath(truth_dir, outputs.truth);
  io::TargetSpec spec = options.target;
  if (spec.marker_length_m <= 0.0) {  // the default target of the issue
    spec.type = io::TargetType::kArucoMarkers;
    spec.dictionary = "DICT_6X6_250";
    spec.marker_length_m = 0.16;
    spec.ids = {3};
  }
  const int marker_id = spec.type == io::TargetType::kArucoMarkers && !spec.ids.empty() ? spec.ids[0] : 0;
  const PrintedTarget target = MakePrintedTarget(spec, marker_id);
  const calib::TargetPoints layout = calib::TargetLayout(spec, marker_id);
  const std::vector<Vec3> outline = Outline(target, layout);
  const Vec3 centre_t = internal::SheetCentre(target);
  // Target "up" in its own frame: marker image up (corner 3 -> corner 0).
  Vec3 up_t = -Vec3::UnitY();
  if (!target.markers.empty()) {
    const auto& c = target.markers.front().corners_target_m;
    up_t = (c[0] - c[3]).normalized();
  }

  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const auto& cams = options.cameras;
  const SimCamera& ref = cams[0];
  const int n_others = static_cast<int>(cams.size()) - 1;

  CalibrationSetTruth truth;
  truth.cameras = cams;
  for (int i = 0; i < options.instants; ++i) {
    const int focus = 1 + std::min(n_others - 1, i * n_others / options.instants);
    const SimCamera& fc = cams[focus];
    Isometry3 T_ref_target;
    bool found = false;
    for (int attempt = 0; attempt < 5000 && !found; ++attempt) {
      // A direction through the central part of the focus camera's image, at a distance from
      // the reference drawn in the configured range.
      const Vec2 uv(fc.camera.width * (0.2 + 0.6 * U(rng)), fc.camera.height * (0.2 + 0.6 * U(rng)));
      const auto ray = fc.camera.Ray(uv);
      if (!ray) continue;
      const Vec3 d_ref = (fc.T_ref_cam.linear() * ray->normalized()).normalized();
      const Vec3 o_ref = fc.T_ref_cam.translation();
      const double dist = options.min_distance_ref_m +
                          (options.max_distance_ref_m - options.min_distance_ref_m) * U(rng);
      // |o + s d| = dist, s > 0.
      const double b = o_ref.dot(d_ref), c = o_ref.squaredNorm() - dist * dist;
      const double disc = b * b - c;
      if (disc < 0) continue;
      const double s = -b + std::sqrt(disc);
      if (s <= 0.2) continue;
      const Vec3 p_ref = o_ref + s * d_ref;
      // Face towards the bisector of the two viewing directions, upright in the reference
      // image, then a random tilt and in-plane rotation.
      const Vec3 to_ref = (-p_ref).normalized();
      const Vec3 to_cam = (o_ref - p_ref).normalized();
      const Vec3 n = (to_ref + to_cam).normalized();
      Vec3 up = Vec3(0, -1, 0) - n * n.dot(Vec3(0, -1, 0));
      if (up.norm() < 1e-3) continue;
      up.normalize();
      Mat3 A, B;
      A << target.face_normal_target, up_t, target.face_normal_target.cross(up_t);
      B << n, up, n.cross(up);
      Mat3 R = B * A.transpose();
      const double tilt = DegToRad(options.max_tilt_deg) * std::sqrt(U(rng));
      const double tilt_dir = 2.0 * kPi * U(rng);
      const Vec3 axis = (std::cos(tilt_dir) * up + std::sin(tilt_dir) * n.cross(up)).normalized();
      const double roll = DegToRad(40.0) * (2.0 * U(rng) - 1.0);
      R = Eigen::AngleAxisd(tilt, axis).toRotationMatrix() * Eigen::AngleAxisd(roll, n).toRotationMatrix() * R;
      T_ref_target = MakePose(R, p_ref - R * centre_t);
      found = Check(ref, T_ref_target, target, outline, options).sees &&
              Check(fc, T_ref_target, target, outline, options).sees;
    }
    if (!found)
      throw InputError("WriteCalibrationSet: no target pose seen by both '" + ref.name + "' and '" +
                       fc.name + "' within the distance range; widen it");
    truth.t_ns.push_back(options.t0_ns + static_cast<TimeNs>(i) * options.dt_ns);
    truth.T_ref_target.push_back(T_ref_target);
    std::vector<int> vis;
    for (size_t k = 0; k < cams.size(); ++k)
      if (Check(cams[k], T_ref_target, target, outline, options).sees) vis.push_back(static_cast<int>(k));
    truth.visible.push_back(vis);
  }

  // What real cameras add, from a stream of its own (the poses above do not move with it).
  const ImagingOptions& im = options.imaging;
  std::mt19937_64 imaging_rng(options.seed * 0x9E3779B97F4A7C15ULL + 0x1D8E4E27C47D124FULL);
  const auto random_unit = [&] {
    std::normal_distribution<double> N(0.0, 1.0);
    Vec3 d(N(imaging_rng), N(imaging_rng), N(imaging_rng));
    return d.norm() > 1e-9 ? Vec3(d.normalized()) : Vec3(Vec3::UnitX());
  };
  for (size_t k = 0; k < cams.size(); ++k) {
    LensResidual lens;
    const double phi = 2.0 * kPi * U(imaging_rng);
    lens.thin_prism = {im.thin_prism * std::cos(phi), 0.0, im.thin_prism * std::sin(phi), 0.0};
    lens.radial_r8 = im.radial_r8;
    truth.lens.push_back(lens);
  }
  for (int i = 0; i < options.instants; ++i) {
    truth.v_ref_mps.push_back(im.max_speed_mps * U(imaging_rng) * random_unit());
    truth.w_ref_radps.push_back(DegToRad(im.max_rate_dps) * U(imaging_rng) * random_unit());
    truth.exposure_offset_s.emplace_back(cams.size(), 0.0);
  }
  // The unsynchronised instants, spread over the set: the camera the target is in front of.
  for (int j = 0; j < im.unsync_instants; ++j) {
    const int i = (2 * j + 1) * options.instants / (2 * im.unsync_instants);
    const int focus = 1 + std::min(n_others - 1, i * n_others / options.instants);
    truth.exposure_offset_s[i][focus] = im.unsync_offset_s;
  }
  // The target's pose dt_s after instant i (moving with its velocity, turning about its centre).
  const auto pose_at = [&](int i, double dt_s) {
    const Isometry3& T = truth.T_ref_target[i];
    const Vec3 w = truth.w_ref_radps[i] * dt_s;
    const Mat3 R_turn =
        w.norm() > 0.0 ? Mat3(Eigen::AngleAxisd(w.norm(), w.normalized())) : Mat3(Mat3::Identity());
    const Vec3 c_ref = T * centre_t + truth.v_ref_mps[i] * dt_s;
    return MakePose(R_turn * T.linear(), c_ref - R_turn * T.linear() * centre_t);
  };

  // Render and write the log.
  io::OutputDir out(log_dir, outputs.log);
  io::OutputDir truth_out(truth_dir, outputs.truth);
  io::Rig rig;
  for (const SimCamera& c : cams) {
    io::SensorSpec s;
    s.name = c.name;
    s.type = io::StreamType::kCamera;
    s.camera = c.camera;
    rig.sensors[c.name] = s;
  }
  io::WriteRig(out.path() / "rig.yaml", rig);
  io::WriteTextFile(out.path() / "target.yaml", TargetYaml(spec));
  std::ostringstream corners_csv;
  corners_csv << std::setprecision(10) << "#camera,timestamp [ns],point_id,u [px],v [px]\n";
  for (size_t k = 0; k < cams.size(); ++k) {
    const SimCamera& cam = cams[k];
    const LensResidual& lens = truth.lens[k];
    const PixelCornerRays rays = ComputePixelCornerRays(cam.camera, lens);
    std::vector<io::ImageRecord> records;
    std::filesystem::create_directories(out.path() / cam.name / "data");
    for (int i = 0; i < options.instants; ++i) {
      MarkerRenderOptions ro = internal::DrawImageConditions(
          options.max_blur_sigma_px, options.noise_sigma, options.min_gain, options.max_gain,
          options.max_light_gradient, options.seed * 1000003ULL + k * 1009ULL + static_cast<std::uint64_t>(i),
          rng);
      const double offset_s = truth.exposure_offset_s[i][k];
      const Isometry3 T_cam_ref = cam.T_ref_cam.inverse();
      const Isometry3 T_cam_target = T_cam_ref * pose_at(i, offset_s);
      ro.defocus_radius_px = im.max_defocus_radius_px * U(imaging_rng);
      const double analog_gain = 1.0 + (im.max_analog_gain - 1.0) * U(imaging_rng);
      ro.noise_sigma *= analog_gain;
      ro.electrons_per_gray = im.electrons_per_gray / analog_gain;
      ro.vignetting = im.vignetting;
      ro.jpeg_quality = im.jpeg_quality;
      if (im.exposure_s > 0.0) {
        const auto a = cam.camera.Project(T_cam_ref * pose_at(i, offset_s - 0.5 * im.exposure_s) * centre_t);
        const auto b = cam.camera.Project(T_cam_ref * pose_at(i, offset_s + 0.5 * im.exposure_s) * centre_t);
        // Only where the target's centre is in view (elsewhere the projection of a point far
        // off the image says nothing of what the image shows of it).
        if (a && b && cam.camera.InImage(*a) && cam.camera.InImage(*b)) ro.motion_blur_px = *b - *a;
      }
      const cv::Mat img = RenderTargets(rays, {TargetInView{&target, T_cam_target}}, ro);
      io::ImageRecord rec;
      rec.t_ns = truth.t_ns[i];
      rec.filename = std::to_string(rec.t_ns) + ".png";
      io::WritePng(out.path() / cam.name / "data" / rec.filename, img);
      records.push_back(rec);
      const auto& vis = truth.visible[i];
      if (std::find(vis.begin(), vis.end(), static_cast<int>(k)) == vis.end()) continue;
      for (size_t p = 0; p < layout.point_ids.size(); ++p) {
        const auto uv = ProjectThroughLens(cam.camera, lens, T_cam_target * layout.points_target_m[p]);
        if (!uv) continue;
        corners_csv << cam.name << "," << rec.t_ns << "," << layout.point_ids[p] << "," << uv->x()
                    << "," << uv->y() << "\n";
      }
    }
    io::WriteImageStream(out.path() / cam.name, records);
  }

  // Ground truth beside the log.
  std::ostringstream y;
  y << "# Ground truth of the rendered calibration set " << log_dir.filename().string()
    << " (T_a_b: 16 numbers row-major, p_a = T_a_b p_b)\n";
  y << "reference: " << ref.name << "\ncameras:\n";
  for (size_t k = 0; k < cams.size(); ++k) {
    const LensResidual& l = truth.lens[k];
    y << "  " << cams[k].name << ": {T_ref_cam: " << Matrix16(cams[k].T_ref_cam);
    if (!l.IsZero())
      y << ", lens_residual: {thin_prism: [" << l.thin_prism[0] << ", " << l.thin_prism[1] << ", "
        << l.thin_prism[2] << ", " << l.thin_prism[3] << "], radial_r8: " << l.radial_r8 << "}";
    y << "}\n";
  }
  y << "pairs:\n";
  for (size_t k = 1; k + 1 < cams.size(); ++k)
    y << "  - {from: " << cams[k].name << ", to: " << cams[k + 1].name
      << ", T_to_from: " << Matrix16(cams[k + 1].T_ref_cam.inverse() * cams[k].T_ref_cam) << "}\n";
  y << "instants:\n";
  for (size_t i = 0; i < truth.t_ns.size(); ++i) {
    y << "  - {t_ns: " << truth.t_ns[i] << ", T_ref_target: " << Matrix16(truth.T_ref_target[i])
      << ", visible_in: [";
    for (size_t j = 0; j < truth.visible[i].size(); ++j)
      y << (j ? ", " : "") << cams[truth.visible[i][j]].name;
    y << "]";
    if (truth.v_ref_mps[i].norm() > 0.0 || truth.w_ref_radps[i].norm() > 0.0) {
      const Vec3 &v = truth.v_ref_mps[i], &w = truth.w_ref_radps[i];
      y << ", v_ref_mps: [" << v.x() << ", " << v.y() << ", " << v.z() << "], w_ref_radps: [" << w.x() << ", "
        << w.y() << ", " << w.z() << "]";
    }
    std::string offsets;
    for (size_t k = 0; k < cams.size(); ++k)
      if (truth.exposure_offset_s[i][k] != 0.0)
        offsets += (offsets.empty() ? "" : ", ") + cams[k].name + ": " +
                   std::to_string(truth.exposure_offset_s[i][k]);
    if (!offsets.empty()) y << ", exposure_offset_s: {" << offsets << "}";
    y << "}\n";
  }
  y << "# what real cameras added (imaging.yaml beside this file: fusion-sim calibration-set "
       "--imaging-config)\n"
    << "imaging:\n";
  {
    std::istringstream lines(ImagingYaml(im));
    for (std::string line; std::getline(lines, line);) y << "  " << line << "\n";
  }
  io::WriteTextFile(truth_out.path() / "truth.yaml", y.str());
  io::WriteTextFile(truth_out.path() / "corners.csv", corners_csv.str());
  io::WriteTextFile(truth_out.path() / "imaging.yaml", ImagingYaml(im));
  out.Commit();
  truth_out.Commit();
  return truth;
}

}  // namespace fusion::sim
