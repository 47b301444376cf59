// Rendered camera-to-LiDAR calibration sets (markers_lidar.hpp): board poses the camera sees
// whole and the scan plane cuts, images, scans against the room and the board, truth beside.
#include <algorithm>
#include <cmath>
#include <iomanip>
#include <limits>
#include <random>
#include <sstream>

#include "fusion/calib/detect.hpp"
#include "fusion/core/error.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/rig.hpp"
#include "fusion/io/streams.hpp"
#include "fusion/sim/markers.hpp"
#include "fusion/sim/markers_lidar.hpp"
#include "fusion/sim/world.hpp"
#include "sim/markers_internal.hpp"
#include "sim/scene.hpp"

namespace fusion::sim {
namespace {

using internal::MakePose;
using internal::Matrix16;

// A uniformly random unit vector.
Vec3 RandomDirection(std::mt19937_64& rng) {
  std::normal_distribution<double> N(0.0, 1.0);
  Vec3 v;
  do v = Vec3(N(rng), N(rng), N(rng));
  while (v.norm() < 1e-6);
  return v.normalized();
}

// Length of the chord that the laser's plane (z_laser = 0) cuts from the rectangle [lo, hi] of
// the board plane (board z = 0); 0 when it misses. `mid` receives the chord's middle (board).
double ScanChord(const Isometry3& T_laser_board, const Vec2& lo, const Vec2& hi, Vec3* mid) {
  // z_laser of board point (x, y, 0) = a x + b y + c.
  const double a = T_laser_board.linear()(2, 0), b = T_laser_board.linear()(2, 1);
  const double c = T_laser_board.translation().z();
  std::vector<Vec2> cuts;
  const Vec2 corners[4] = {lo, Vec2(hi.x(), lo.y()), hi, Vec2(lo.x(), hi.y())};
  for (int k = 0; k < 4; ++k) {
    const Vec2 p = corners[k], q = corners[(k + 1) % 4];
    const double fp = a * p.x() + b * p.y() + c, fq = a * q.x() + b * q.y() + c;
    if ((fp > 0) == (fq > 0) || fp == fq) continue;
    cuts.push_back(p + (q - p) * (fp / (fp - fq)));
  }
  if (cuts.size() < 2) return 0.0;
  const Vec2 m = 0.5 * (cuts[0] + cuts[1]);
  *mid = Vec3(m.x(), m.y(), 0.0);
  return (cuts[0] - cuts[1]).norm();
}

}  // namespace

LidarCalibrationSetOptions::LidarCalibrationSetOptions() {
  camera.distortion = DistortionModel::kRadTan;
  camera.coeffs = {0.031, -0.018, 0.0002, 0.0003, 0.0};
  const PaperRigOptions paper;  // the robot's mounting (sensors.hpp)
  T_base_cam_nominal =
      MakePose(internal::Rz(DegToRad(paper.camera_yaw_deg)) * internal::Ry(-DegToRad(paper.camera_tilt_deg)) *
                   internal::R_body_optical(),
               Vec3(paper.camera_x_m, paper.camera_y_m, paper.camera_z_m));
  T_base_laser = MakePose(Mat3::Identity(), Vec3(paper.laser_x_m, 0.0, paper.laser_z_m));
  target.type = io::TargetType::kCharuco;
  target.dictionary = "DICT_6X6_250";
  target.rows = 5;
  target.cols = 7;
  target.square_length_m = 0.07;
  target.marker_length_m = 0.052;
}

void LidarCalibrationSetOptions::Validate() const {
  const auto need = [](bool ok, const char* rule) {
    if (!ok) throw InputError(std::string("LidarCalibrationSetOptions: ") + rule);
  };
  need(!camera_name.empty() && !laser_name.empty() && camera_name != laser_name,
       "camera_name and laser_name must be distinct and non-empty");
  need(camera.width > 0 && camera.height > 0, "the camera needs a size");
  need(instants >= 3, "instants must be >= 3 (three planes fix six degrees of freedom)");
  need(mounting_error_deg >= 0.0 && mounting_error_m >= 0.0, "mounting errors must be >= 0");
  need(min_distance_m > 0.0 && max_distance_m >= min_distance_m, "0 < min_distance_m <= max_distance_m");
  need(max_tilt_deg >= 0.0 && max_tilt_deg < 80.0, "max_tilt_deg must be in [0, 80)");
  need(max_roll_deg >= 0.0 && max_roll_deg <= 180.0, "max_roll_deg must be in [0, 180]");
  need(max_incidence_deg > 0.0 && max_incidence_deg < 89.0, "max_incidence_deg must be in (0, 89)");
  need(min_scan_chord_m > 0.0, "min_scan_chord_m must be > 0");
  need(room_half_size_m > max_distance_m + 0.5, "room_half_size_m must exceed max_distance_m by 0.5 m");
  need(max_blur_sigma_px >= 0.0 && noise_sigma >= 0.0, "blur and noise must be >= 0");
  need(min_gain > 0.0 && max_gain >= min_gain, "0 < min_gain <= max_gain");
  need(max_light_gradient >= 0.0 && max_light_gradient < 2.0, "max_light_gradient in [0, 2)");
  need(dt_ns > 0 && scan_offset_ns >= 0 && scan_offset_ns < dt_ns, "0 < dt_ns, 0 <= scan_offset_ns < dt_ns");
  need(target.type != io::TargetType::kArucoMarkers || target.marker_length_m > 0.0,
       "the target needs a size");
  scan.Validate();
}

LidarCalibrationSetTruth WriteLidarCalibrationSet(const std::filesystem::path& log_dir,
                                                  const std::filesystem::path& truth_dir,
                                                  const LidarCalibrationSetOptions& options) {
  options.Validate();
  // Before rendering: neither folder may hold the other or replace what is not ours.
  const internal::SetOutputs outputs(options.output, log_dir, options.truth_output, truth_dir);
  io::CheckOutputPath(log_dir, outputs.log);
  io::CheckOutputPath(truth_dir, outputs.truth);
  const io::TargetSpec& spec = options.target;
  const int marker_id = spec.type == io::TargetType::kArucoMarkers && !spec.ids.empty() ? spec.ids[0] : 0;
  const PrintedTarget target = MakePrintedTarget(spec, marker_id);
  const calib::TargetPoints layout = calib::TargetLayout(spec, marker_id);
  const std::vector<Vec3> outline = internal::Outline(target, layout);
  const Vec3 centre_t = internal::SheetCentre(target);
  Vec2 pattern_lo(1e9, 1e9), pattern_hi(-1e9, -1e9);
  for (const Vec3& p : layout.points_target_m) pattern_lo = pattern_lo.cwiseMin(p.head<2>()), pattern_hi = pattern_hi.cwiseMax(p.head<2>());
  constexpr double kChordInsetM = 0.02;  // the chord must stay this far inside the pattern
  const Vec2 chord_lo = (pattern_lo.array() + kChordInsetM).matrix();
  const Vec2 chord_hi = (pattern_hi.array() - kChordInsetM).matrix();
  Vec3 up_t = -Vec3::UnitY();  // target "up": marker image up (corner 3 -> corner 0)
  if (!target.markers.empty()) {
    const auto& c = target.markers.front().corners_target_m;
    up_t = (c[0] - c[3]).normalized();
  }

  std::mt19937_64 rng(options.seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  LidarCalibrationSetTruth truth;
  truth.T_base_laser = options.T_base_laser;
  truth.T_base_cam = options.T_base_cam_nominal;
  truth.T_base_cam.linear() =
      Eigen::AngleAxisd(DegToRad(options.mounting_error_deg), RandomDirection(rng)).toRotationMatrix() *
      options.T_base_cam_nominal.linear();
  truth.T_base_cam.translation() += options.mounting_error_m * RandomDirection(rng);
  truth.T_laser_cam = truth.T_base_laser.inverse() * truth.T_base_cam;
  truth.T_laser_cam_nominal = truth.T_base_laser.inverse() * options.T_base_cam_nominal;
  truth.board_border_m = std::min({pattern_lo.x() - target.sheet_min_m.x(), pattern_lo.y() - target.sheet_min_m.y(),
                                   target.sheet_max_m.x() - pattern_hi.x(), target.sheet_max_m.y() - pattern_hi.y()});

  const Isometry3 T_cam_base = truth.T_base_cam.inverse();
  const Vec3 cam_base = truth.T_base_cam.translation();
  const Vec3 laser_base = truth.T_base_laser.translation();
  const Vec3 cam_axis = truth.T_base_cam.linear().col(2);
  const double cam_azimuth = std::atan2(cam_axis.y(), cam_axis.x());
  const double cos_max_incidence = std::cos(DegToRad(options.max_incidence_deg));
  std::vector<Isometry3> T_base_board;
  for (int i = 0; i < options.instants; ++i) {
    bool found = false;
    for (int attempt = 0; attempt < 20000 && !found; ++attempt) {
      const double azimuth = cam_azimuth + DegToRad(30.0) * (2.0 * U(rng) - 1.0);
      const double dist = options.min_distance_m + (options.max_distance_m - options.min_distance_m) * U(rng);
      const Vec3 c = laser_base + dist * Vec3(std::cos(azimuth), std::sin(azimuth), 0.0) +
                     Vec3(0.0, 0.0, 0.5 * (chord_hi.y() - chord_lo.y()) * (2.0 * U(rng) - 1.0));
      // Face the camera, upright, then a random tilt and in-plane roll.
      const Vec3 n = (cam_base - c).normalized();
      Vec3 up = Vec3::UnitZ() - n * n.dot(Vec3::UnitZ());
      if (up.norm() < 1e-3) continue;
      up.normalize();
      Mat3 A, B;
      A << target.face_normal_target, up_t, target.face_normal_target.cross(up_t);
      B << n, up, n.cross(up);
      const double tilt = DegToRad(options.max_tilt_deg) * std::sqrt(U(rng));
      const double tilt_dir = 2.0 * kPi * U(rng);
      const Vec3 axis = (std::cos(tilt_dir) * up + std::sin(tilt_dir) * n.cross(up)).normalized();
      const double roll = DegToRad(options.max_roll_deg) * (2.0 * U(rng) - 1.0);
      const Mat3 R = Eigen::AngleAxisd(tilt, axis).toRotationMatrix() * Eigen::AngleAxisd(roll, n).toRotationMatrix() *
                     B * A.transpose();
      const Isometry3 T = MakePose(R, c - R * centre_t);
      // Above the floor.
      bool ok = true;
      for (int k = 0; k < 4 && ok; ++k) {
        const Vec3 corner((k & 1) ? target.sheet_max_m.x() : target.sheet_min_m.x(),
                          (k & 2) ? target.sheet_max_m.y() : target.sheet_min_m.y(), 0.0);
        ok = (T * corner).z() >= options.min_board_height_m;
      }
      if (!ok) continue;
      // The camera sees the whole board, not too obliquely.
      const Isometry3 T_cam_board = T_cam_base * T;
      if (internal::FaceCosine(target, T_cam_board) < cos_max_incidence) continue;
      const std::vector<Vec2> uv = internal::ProjectAll(options.camera, T_cam_board, outline);
      constexpr double kMarginPx = 4.0;
      if (uv.empty() ||
          !std::all_of(uv.begin(), uv.end(), [&](const Vec2& p) { return options.camera.InImage(p, kMarginPx); }))
        continue;
      // The scan line crosses the pattern, not too obliquely.
      const Isometry3 T_laser_board = truth.T_base_laser.inverse() * T;
      Vec3 mid_board;
      if (ScanChord(T_laser_board, chord_lo, chord_hi, &mid_board) < options.min_scan_chord_m) continue;
      const Vec3 to_mid = (T * mid_board - laser_base).normalized();
      if (std::abs(R.col(2).dot(to_mid)) < cos_max_incidence) continue;
      T_base_board.push_back(T);
      found = true;
    }
    if (!found)
      throw InputError("WriteLidarCalibrationSet: no board pose seen whole by '" + options.camera_name +
                       "' and cut by the scan plane within the distance range; widen it");
    truth.t_ns.push_back(options.t0_ns + static_cast<TimeNs>(i) * options.dt_ns);
    truth.T_cam_board.push_back(T_cam_base * T_base_board.back());
  }

  // The room the scans see behind the boards.
  World world;
  const double h = options.room_half_size_m;
  const Vec2 room[4] = {Vec2(-h, -h), Vec2(h, -h), Vec2(h, h), Vec2(-h, h)};
  for (int k = 0; k < 4; ++k) AddWall(world, room[k], room[(k + 1) % 4], 0.1, 2.5);

  io::OutputDir out(log_dir, outputs.log);
  io::OutputDir truth_out(truth_dir, outputs.truth);
  io::Rig rig;
  {
    io::SensorSpec cam;
    cam.name = options.camera_name;
    cam.type = io::StreamType::kCamera;
    cam.camera = options.camera;
    rig.sensors[cam.name] = cam;
    io::SensorSpec laser;
    laser.name = options.laser_name;
    laser.type = io::StreamType::kScan;
    laser.extra["model"] = "Hokuyo";
    rig.sensors[laser.name] = laser;
    rig.transforms.push_back({"base_link", options.laser_name, options.T_base_laser, io::TransformSpelling::kMatrix});
    rig.transforms.push_back(
        {"base_link", options.camera_name, options.T_base_cam_nominal, io::TransformSpelling::kMatrix});
  }
  io::WriteRig(out.path() / "rig.yaml", rig);
  io::WriteTextFile(out.path() / "target.yaml", TargetYaml(spec));

  const PixelCornerRays rays = ComputePixelCornerRays(options.camera);
  std::vector<io::ImageRecord> images;
  std::vector<io::ScanRecord> scans;
  std::filesystem::create_directories(out.path() / options.camera_name / "data");
  const ScanOptions exact = [&] {
    ScanOptions o = options.scan;
    o.range_sigma_m = 0.0;
    o.dropout_rate = 0.0;
    return o;
  }();
  const Mat3 R_base_laser = truth.T_base_laser.linear();
  for (int i = 0; i < options.instants; ++i) {
    const MarkerRenderOptions ro =
        internal::DrawImageConditions(options.max_blur_sigma_px, options.noise_sigma, options.min_gain, options.max_gain,
                                      options.max_light_gradient, options.seed * 1000003ULL + static_cast<std::uint64_t>(i), rng);
    const cv::Mat img = RenderTargets(rays, {TargetInView{&target, truth.T_cam_board[i]}}, ro);
    io::ImageRecord rec;
    rec.t_ns = truth.t_ns[i];
    rec.filename = std::to_string(rec.t_ns) + ".png";
    io::WritePng(out.path() / options.camera_name / "data" / rec.filename, img);
    images.push_back(rec);

    // The world's exact return, then the plate if nearer, then the Hokuyo's noise.
    const TimeNs t_scan = truth.t_ns[i] + options.scan_offset_ns;
    io::ScanRecord scan = RenderScan(world, t_scan, truth.T_base_laser, exact, rng);
    const Isometry3& T_b = T_base_board[static_cast<size_t>(i)];
    const Isometry3 T_board_base = T_b.inverse();
    const Vec3 n = T_b.linear().col(2);
    internal::Rng noise(options.seed * 7919ULL + static_cast<std::uint64_t>(i));
    int on_board = 0;
    for (size_t k = 0; k < scan.ranges_m.size(); ++k) {
      const double a = scan.Angle(k);
      const Vec3 d = R_base_laser * Vec3(std::cos(a), std::sin(a), 0.0);
      double r = scan.IsReturn(k) ? scan.ranges_m[k] : std::numeric_limits<double>::infinity();
      const double denom = n.dot(d);
      if (std::abs(denom) > 1e-12) {
        const double s = n.dot(T_b.translation() - laser_base) / denom;
        const Vec3 q = T_board_base * (laser_base + s * d);
        if (s > 0.0 && s < r && q.x() >= target.sheet_min_m.x() && q.x() <= target.sheet_max_m.x() &&
            q.y() >= target.sheet_min_m.y() && q.y() <= target.sheet_max_m.y()) {
          r = s;
          ++on_board;
        }
      }
      if (!std::isfinite(r)) continue;
      if (options.scan.dropout_rate > 0.0 && noise.Uniform() < options.scan.dropout_rate) r = -1.0;
      else r += options.scan.range_sigma_m * noise.Normal();
      scan.ranges_m[k] = r >= scan.range_min_m && r <= scan.range_max_m ? static_cast<float>(r)
                                                                         : std::numeric_limits<float>::infinity();
    }
    truth.board_returns.push_back(on_board);
    scans.push_back(std::move(scan));
  }
  io::WriteImageStream(out.path() / options.camera_name, images);
  io::WriteScanStream(out.path() / options.laser_name, scans);

  std::ostringstream y;
  y << std::setprecision(12);
  y << "# Ground truth of the rendered camera-LiDAR set " << log_dir.filename().string()
    << " (T_a_b: 16 numbers row-major, p_a = T_a_b p_b)\n";
  y << "camera: " << options.camera_name << "\nlaser: " << options.laser_name << "\n";
  y << "T_laser_cam: " << Matrix16(truth.T_laser_cam) << "\n";
  y << "T_laser_cam_nominal: " << Matrix16(truth.T_laser_cam_nominal) << "  # rig.yaml's mounting\n";
  y << "T_base_cam: " << Matrix16(truth.T_base_cam) << "\n";
  y << "T_base_laser: " << Matrix16(truth.T_base_laser) << "\n";
  y << "board_border_m: " << truth.board_border_m << "\n";
  y << "range_sigma_m: " << options.scan.range_sigma_m << "\n";
  y << "instants:\n";
  for (size_t i = 0; i < truth.t_ns.size(); ++i)
    y << "  - {t_ns: " << truth.t_ns[i] << ", T_cam_board: " << Matrix16(truth.T_cam_board[i])
      << ", board_returns: " << truth.board_returns[i] << "}\n";
  io::WriteTextFile(truth_out.path() / "truth.yaml", y.str());
  out.Commit();
  truth_out.Commit();
  return truth;
}

}  // namespace fusion::sim
