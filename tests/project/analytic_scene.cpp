#include "analytic_scene.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "fusion/io/atomic.hpp"
#include "fusion/io/images.hpp"
#include "fusion/io/streams.hpp"

namespace fusion::test {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Slab test: entry parameter of the ray into the box (> 1e-9), or inf.
double CastBox(const AabbBox& b, const Vec3& o, const Vec3& d) {
  double t0 = -kInf, t1 = kInf;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-15) {
      if (o[a] < b.min_m[a] || o[a] > b.max_m[a]) return kInf;
      continue;
    }
    double ta = (b.min_m[a] - o[a]) / d[a], tb = (b.max_m[a] - o[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (t0 > t1 || t1 <= 1e-9) return kInf;
  return t0 > 1e-9 ? t0 : kInf;  // origins inside boxes do not occur in the tests
}

Isometry3 CameraPose(double x, double y, double z, double yaw_rad, double tilt_rad) {
  Mat3 R_base_opt;  // optical: z forward (base x), x right (base -y), y down (base -z)
  R_base_opt << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  Isometry3 T = Isometry3::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw_rad, Vec3::UnitZ()) * Eigen::AngleAxisd(-tilt_rad, Vec3::UnitY()))
                   .toRotationMatrix() *
               R_base_opt;
  T.translation() = Vec3(x, y, z);
  return T;
}

}  // namespace

double AnalyticScene::Cast(const Vec3& o, const Vec3& d, double max_s) const {
  double best = max_s;
  bool hit = false;
  auto take = [&](double s) {
    if (s > 1e-9 && s < best) {
      best = s;
      hit = true;
    }
  };
  if (floor && d.z() < 0) take(-o.z() / d.z());
  if (ceiling_z_m && d.z() > 0) take((*ceiling_z_m - o.z()) / d.z());
  for (const auto& b : boxes) take(CastBox(b, o, d));
  return hit ? best : kInf;
}

io::Rig PaperRig(double yaw_deg, double tilt_deg, int width, int height) {
  io::Rig rig;
  const CameraModel cam = CameraModel::FromHorizontalFov(width, height, DegToRad(87.0));
  for (const char* name : {"cam_left", "cam_right"}) {
    io::SensorSpec s;
    s.name = name;
    s.type = io::StreamType::kDepth;
    s.camera = cam;
    s.depth_scale = 0.001;
    rig.sensors[name] = s;
  }
  io::SensorSpec laser;
  laser.name = "laser";
  laser.type = io::StreamType::kScan;
  rig.sensors["laser"] = laser;
  const double yaw = DegToRad(yaw_deg), tilt = DegToRad(tilt_deg);
  rig.SetTransform("base_link", "cam_left", CameraPose(0.12, 0.10, 0.20, yaw, tilt));
  rig.SetTransform("base_link", "cam_right", CameraPose(0.12, -0.10, 0.20, -yaw, tilt));
  rig.SetTransform("base_link", "laser", IsometryFromXyzRpy(Vec3(0.12, 0.0, 0.30), Vec3::Zero()));
  return rig;
}

std::vector<std::uint16_t> RenderDepth(const AnalyticScene& scene, const CameraModel& camera,
                                       const Isometry3& T_base_cam, double depth_scale, double max_depth_m) {
  std::vector<std::uint16_t> img(static_cast<size_t>(camera.width) * camera.height, 0);
  const Vec3 o = T_base_cam.translation();
  for (int v = 0; v < camera.height; ++v) {
    for (int u = 0; u < camera.width; ++u) {
      const auto ray = camera.Ray(Vec2(u, v));  // (x, y, 1): the parameter is the z-depth
      if (!ray) continue;
      const double z = scene.Cast(o, T_base_cam.linear() * *ray);
      if (!(z <= max_depth_m)) continue;
      const double q = std::round(z / depth_scale);
      if (q >= 1 && q <= 65535) img[static_cast<size_t>(v) * camera.width + u] = static_cast<std::uint16_t>(q);
    }
  }
  return img;
}

double PlanarTruth(const AnalyticScene& scene, const Isometry3& T_base_laser, double angle_rad, double min_height_m,
                   double max_height_m, int* box_index) {
  const Vec3 o = T_base_laser.translation();
  const Vec3 d = T_base_laser.linear() * Vec3(std::cos(angle_rad), std::sin(angle_rad), 0.0);
  double best = kInf;
  int best_box = -1;
  for (size_t i = 0; i < scene.boxes.size(); ++i) {
    const AabbBox& b = scene.boxes[i];
    if (b.max_m.z() < min_height_m || b.min_m.z() > max_height_m) continue;
    // The footprint (a vertical prism through the laser's height).
    AabbBox prism = b;
    prism.min_m.z() = -1e6;
    prism.max_m.z() = 1e6;
    const double s = CastBox(prism, o, d);
    if (s < best) {
      best = s;
      best_box = static_cast<int>(i);
    }
  }
  if (box_index) *box_index = best_box;
  return best;
}

bool VisibleFromCamera(const AnalyticScene& scene, const AabbBox& box, const Vec2& p_laser_xy,
                       const Isometry3& T_base_laser, const CameraModel& camera, const Isometry3& T_base_cam,
                       double min_height_m, double max_height_m, double margin_px) {
  const double z_lo = std::max(min_height_m, box.min_m.z()), z_hi = std::min(max_height_m, box.max_m.z());
  const Vec3 p_base_xy = T_base_laser * Vec3(p_laser_xy.x(), p_laser_xy.y(), 0.0);
  const Isometry3 T_cam_base = T_base_cam.inverse();
  for (int k = 0; k <= 10; ++k) {
    const Vec3 p(p_base_xy.x(), p_base_xy.y(), z_lo + (z_hi - z_lo) * k / 10.0);
    const Vec3 p_cam = T_cam_base * p;
    const auto uv = camera.Project(p_cam);
    if (!uv || !camera.InImage(*uv, margin_px)) continue;
    const Vec3 o = T_base_cam.translation();
    const double s = scene.Cast(o, p - o, 2.0);
    if (std::abs(s - 1.0) * (p - o).norm() < 1e-3) return true;
  }
  return false;
}

void WriteAnalyticLog(const std::filesystem::path& dir, const AnalyticScene& scene, const io::Rig& rig,
                      const std::vector<TimeNs>& depth_times, const std::vector<TimeNs>& scan_times) {
  std::filesystem::create_directories(dir);
  io::WriteRig(dir / "rig.yaml", rig);
  const TransformTree tree = rig.Tree();
  for (const auto& name : rig.SensorsOfType(io::StreamType::kDepth)) {
    const io::SensorSpec& s = rig.Sensor(name);
    const auto img = RenderDepth(scene, *s.camera, tree.T("base_link", name), s.depth_scale);
    const cv::Mat m(s.camera->height, s.camera->width, CV_16UC1, const_cast<std::uint16_t*>(img.data()));
    std::vector<io::ImageRecord> records;
    for (TimeNs t : depth_times) {
      const std::string file = std::to_string(t) + ".png";
      io::WritePng(dir / name / "data" / file, m);
      records.push_back({t, file});
    }
    io::WriteImageStream(dir / name, records);
  }
  if (!scan_times.empty()) {
    const Isometry3 T_base_laser = tree.T("base_link", "laser");
    io::ScanRecord scan;
    scan.angle_min_rad = DegToRad(-120.0);
    scan.angle_increment_rad = DegToRad(0.25);
    scan.range_min_m = 0.05;
    scan.range_max_m = 10.0;
    const Vec3 o = T_base_laser.translation();
    for (int i = 0; i < 961; ++i) {
      const double a = scan.Angle(i);
      const double s = scene.Cast(o, T_base_laser.linear() * Vec3(std::cos(a), std::sin(a), 0.0), 10.0);
      scan.ranges_m.push_back(static_cast<float>(s));
    }
    std::vector<io::ScanRecord> scans;
    for (TimeNs t : scan_times) {
      scan.t_ns = t;
      scans.push_back(scan);
    }
    io::WriteScanStream(dir / "laser", scans);
  }
}

AnalyticScene TestRoom() {
  AnalyticScene s;
  s.floor = true;
  s.ceiling_z_m = 2.4;
  s.boxes.push_back({Vec3(2.6, -4.0, 0.0), Vec3(2.7, 4.0, 2.4)});     // 0: front wall
  s.boxes.push_back({Vec3(-1.0, 2.2, 0.0), Vec3(2.6, 2.3, 2.4)});     // 1: left wall
  s.boxes.push_back({Vec3(-1.0, -2.3, 0.0), Vec3(2.6, -2.2, 2.4)});   // 2: right wall
  s.boxes.push_back({Vec3(1.0, 0.5, 0.70), Vec3(1.6, 1.3, 0.75)});    // 3: floating table top (front left)
  s.boxes.push_back({Vec3(1.3, -1.1, 0.0), Vec3(1.6, -0.7, 0.15)});   // 4: low box (front right)
  return s;
}

}  // namespace fusion::test
