#include "fusion/io/rig_check.hpp"

#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <optional>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "fusion/core/error.hpp"
#include "fusion/io/plot.hpp"

namespace fusion::io {
namespace {

constexpr double kTwoPi = 2.0 * M_PI;

// Printed values without "-0.00": anything that rounds to zero prints as 0.
double Z(double v) { return std::abs(v) < 5e-7 ? 0.0 : v; }

std::string Fmt(const char* fmt, double a, double b = 0, double c = 0, double d = 0) {
  char text[256];
  std::snprintf(text, sizeof(text), fmt, Z(a), Z(b), Z(c), Z(d));
  return text;
}

std::optional<double> ExtraNumber(const SensorSpec& s, const std::string& key) {
  const auto it = s.extra.find(key);
  if (it == s.extra.end()) return std::nullopt;
  try {
    return YAML::Load(it->second).as<double>();
  } catch (const YAML::Exception&) {
    return std::nullopt;
  }
}

bool IsCamera(StreamType t) { return t == StreamType::kCamera || t == StreamType::kDepth; }

// The frustum of a camera: its origin and the 4 image corners at depth `range_m`, in base_link.
std::vector<Vec3> Frustum(const CameraModel& c, const Isometry3& T_base_cam, double range_m) {
  std::vector<Vec3> out = {T_base_cam.translation()};
  const double u[4] = {-0.5, c.width - 0.5, c.width - 0.5, -0.5};
  const double v[4] = {-0.5, -0.5, c.height - 0.5, c.height - 0.5};
  for (int i = 0; i < 4; ++i) {
    const Vec3 ray((u[i] - c.cx) / c.fx, (v[i] - c.cy) / c.fy, 1.0);
    out.push_back(T_base_cam * (ray * range_m));
  }
  return out;
}

// Azimuth (left of forward) and elevation (above horizontal) of the optical axis, degrees.
std::pair<double, double> AxisAngles(const Isometry3& T_base_cam) {
  const Vec3 z = T_base_cam.linear().col(2);
  return {RadToDeg(std::atan2(z.y(), z.x())), RadToDeg(std::asin(std::clamp(z.z(), -1.0, 1.0)))};
}

const cv::Scalar kCameraColours[] = {{200, 90, 0}, {0, 140, 230}, {160, 0, 160}, {0, 160, 80}, {90, 90, 200}};
const cv::Scalar kLaser(0, 90, 230), kBand(120, 200, 120), kRed(0, 0, 220), kGreen(0, 160, 0), kBlue(220, 60, 0);

}  // namespace

void RigCheckOptions::Validate() const {
  if (!(band_max_m > band_min_m)) throw InputError("RigCheckOptions: band_max_m must be > band_min_m");
  if (!(camera_range_m > 0)) throw InputError("RigCheckOptions.camera_range_m must be > 0 (metres)");
  if (!(max_sensor_distance_m > 0)) throw InputError("RigCheckOptions.max_sensor_distance_m must be > 0 (metres)");
  if (!(max_sensor_height_m > 0)) throw InputError("RigCheckOptions.max_sensor_height_m must be > 0 (metres)");
  if (!(max_optical_elevation_deg >= 0 && max_optical_elevation_deg <= 90))
    throw InputError("RigCheckOptions.max_optical_elevation_deg must be in 0..90 (degrees)");
  if (!(figure_range_m > 0)) throw InputError("RigCheckOptions.figure_range_m must be > 0 (metres)");
}

Vec3 OpticalFrameRpy(const Vec3& body_rpy_rad) {
  const Mat3 R_body = IsometryFromXyzRpy(Vec3::Zero(), body_rpy_rad).linear();
  const Mat3 R_body_optical = IsometryFromXyzRpy(Vec3::Zero(), Vec3(-M_PI / 2, 0.0, -M_PI / 2)).linear();
  return RpyFromRotation(R_body * R_body_optical);
}

RigCheck CheckRig(const Rig& rig, const RigCheckOptions& options) {
  options.Validate();
  RigCheck check;
  const TransformTree tree = rig.Tree();
  auto warn = [&](const std::string& key, const std::string& what) { check.warnings.push_back({key, what}); };

  // Angles as written.
  for (size_t i = 0; i < rig.transforms.size(); ++i) {
    const RigTransform& t = rig.transforms[i];
    if (t.spelling != TransformSpelling::kXyzRpy) continue;
    for (int k = 0; k < 3; ++k) {
      const double a = t.rpy_written[k];
      if (std::abs(a) > kTwoPi) {
        static const char* names[] = {"roll", "pitch", "yaw"};
        warn("transforms[" + std::to_string(i) + "] (" + t.child + ").rpy",
             std::string(names[k]) + Fmt(" %g is more than 2 pi: degrees written as radians? (%g deg = %.4f rad)", a, a,
                                         DegToRad(a)));
      }
    }
  }

  const bool has_base = tree.HasFrame(kBaseFrame);
  for (const auto& [name, s] : rig.sensors) {
    RigSensorPose pose;
    pose.name = name;
    pose.type = s.type;
    if (s.type == StreamType::kPose || s.type == StreamType::kOdometry || s.type == StreamType::kCmdVel) {
      check.sensors.push_back(pose);
      continue;  // streams of the base itself, not mounted sensors
    }
    const auto T = has_base ? tree.Find(kBaseFrame, name) : std::nullopt;
    pose.connected = T.has_value();
    if (T) pose.T_base_sensor = *T;
    check.sensors.push_back(pose);
    const std::string key = "sensors." + name;
    if (!T) {
      warn(key, "not connected to " + (rig.base_frame == kBaseFrame ? kBaseFrame : rig.base_frame) +
                    " in transforms: the tools cannot place it");
      continue;
    }
    const Vec3 p = T->translation();
    if (p.norm() > options.max_sensor_distance_m)
      warn(key, Fmt("%.3f m from base_link's origin (xyz %g, %g, %g): millimetres written as metres?", p.norm(), p.x(),
                    p.y(), p.z()));
    else if (p.z() > options.max_sensor_height_m)
      warn(key, Fmt("%.3f m above the floor: millimetres written as metres?", p.z()));
    if (p.z() < -1e-3)
      warn(key, Fmt("%.3f m below the floor: base_link is on the floor (x forward, y left, z up); if your base_link is "
                    "the body above the floor (REP-105), name the floor frame in rig.yaml's base_frame (e.g. "
                    "base_footprint)",
                    -p.z()));
    if (!IsCamera(s.type) || !s.camera) continue;
    const auto [azimuth, elevation] = AxisAngles(*T);
    const Vec3 x_cam = T->linear().col(0), y_cam = T->linear().col(1);
    if (std::abs(elevation) > options.max_optical_elevation_deg) {
      std::string what = Fmt("the optical axis (z) points %.0f deg ", std::abs(elevation)) + (elevation > 0 ? "above" : "below") +
             " the horizontal";
      if (x_cam.x() > 0.7 || y_cam.z() > 0.5 || std::abs(T->linear().col(1).y()) > 0.7) {
        what += ": this looks like camera_link's convention (x forward, y left, z up); an optical frame has z forward, "
                "x right, y down";
        for (const auto& t : rig.transforms)
          if (t.child == name && t.spelling == TransformSpelling::kXyzRpy) {
            const Vec3 r = OpticalFrameRpy(t.rpy_written);
            what += Fmt(" (rpy %.4f, %.4f, %.4f rad for this body", r.x(), r.y(), r.z()) +
                    Fmt(" rpy; fusion-rig optical-rpy --body-rpy %g,%g,%g)", t.rpy_written.x(), t.rpy_written.y(),
                        t.rpy_written.z());
          }
      }
      warn(key, what);
    } else if (y_cam.z() > 0.5) {
      warn(key, "upside down: the image's y (down) points up; fine if the camera is mounted upside down, else roll by pi");
    }
    // Does the frustum meet the height band within range?
    const double range = ExtraNumber(s, "range_max").value_or(options.camera_range_m);
    const std::vector<Vec3> f = Frustum(*s.camera, *T, range);
    double z_lo = f[0].z(), z_hi = f[0].z();
    for (const auto& q : f) z_lo = std::min(z_lo, q.z()), z_hi = std::max(z_hi, q.z());
    if (z_hi < options.band_min_m || z_lo > options.band_max_m)
      warn(key, Fmt("its frustum (to %.1f m) spans heights %.2f..%.2f m", range, z_lo, z_hi) +
                    Fmt(" and never meets the band %.2f..%.2f m: it contributes nothing (tilt or height wrong?)",
                        options.band_min_m, options.band_max_m));
  }
  // Implausible distances between mounted sensors; identical poses.
  for (size_t a = 0; a < check.sensors.size(); ++a)
    for (size_t b = a + 1; b < check.sensors.size(); ++b) {
      const RigSensorPose &A = check.sensors[a], &B = check.sensors[b];
      if (!A.connected || !B.connected) continue;
      const double d = (A.T_base_sensor.translation() - B.T_base_sensor.translation()).norm();
      if (d > options.max_sensor_distance_m)
        warn("sensors." + A.name + ", sensors." + B.name,
             Fmt("%.3f m apart: a robot's sensors are centimetres to a metre apart; millimetres written as metres?", d));
      const double angle = RotationAngle(A.T_base_sensor.linear().transpose() * B.T_base_sensor.linear());
      if (IsCamera(A.type) && IsCamera(B.type) && d < 1e-4 && angle < 1e-3)
        warn("sensors." + A.name + ", sensors." + B.name, "identical poses: one transform copied for both?");
    }
  return check;
}

std::string TransformTreeText(const Rig& rig) {
  const TransformTree tree = rig.Tree();
  std::ostringstream out;
  std::function<void(const std::string&, int)> print = [&](const std::string& frame, int depth) {
    for (const auto& e : tree.Edges()) {
      if (e.parent != frame) continue;
      const Vec3 xyz = e.T_parent_child.translation();
      const Vec3 rpy = RpyFromRotation(e.T_parent_child.linear());
      std::string line = std::string(2 * depth, ' ') + "- " + e.child;
      line.resize(std::max<size_t>(line.size() + 1, 22), ' ');
      line += Fmt("xyz [%.3f, %.3f, %.3f] m", xyz.x(), xyz.y(), xyz.z()) +
              Fmt("  rpy [%.2f, %.2f, %.2f] deg", RadToDeg(rpy.x()), RadToDeg(rpy.y()), RadToDeg(rpy.z()));
      const auto it = rig.sensors.find(e.child);
      if (it != rig.sensors.end()) {
        line += "  (" + ToString(it->second.type) + ")";
        const auto T = tree.Find(kBaseFrame, e.child);
        if (IsCamera(it->second.type) && T) {
          const auto [az, el] = AxisAngles(*T);
          line += Fmt("  looks %.1f deg left, %.1f deg up", az, el);
        }
      }
      out << line << "\n";
      print(e.child, depth + 1);
    }
  };
  std::vector<std::string> roots;
  for (const auto& e : tree.Edges()) {
    bool has_parent = false;
    for (const auto& f : tree.Edges()) has_parent = has_parent || f.child == e.parent;
    if (!has_parent && std::find(roots.begin(), roots.end(), e.parent) == roots.end()) roots.push_back(e.parent);
  }
  for (const auto& r : roots) {
    out << r << (r == rig.base_frame ? "  (base frame: on the floor, x forward, y left, z up)" : "") << "\n";
    print(r, 1);
  }
  for (const auto& [name, s] : rig.sensors)
    if (!tree.HasFrame(name) && s.type != StreamType::kPose && s.type != StreamType::kOdometry &&
        s.type != StreamType::kCmdVel)
      out << name << "  (" << ToString(s.type) << ", in no transform)\n";
  return out.str();
}

namespace {

struct Drawn {
  std::vector<Plot::LegendEntry> legend;
};

// Shared by both views: `axes` picks the base_link coordinates shown (0 = x, 1 = y, 2 = z).
cv::Mat DrawRig(const Rig& rig, const RigCheckOptions& options, const std::string& title, int ax_h, int ax_v) {
  options.Validate();
  const RigCheck check = CheckRig(rig, options);
  const bool side = ax_v == 2;
  const double R = options.figure_range_m;
  // Extent: every sensor, frustum and the laser's field of view.
  double lo_h = -0.3, hi_h = 0.3, lo_v = side ? -0.1 : -0.3, hi_v = side ? options.band_max_m + 0.1 : 0.3;
  auto grow = [&](const Vec3& p) {
    lo_h = std::min(lo_h, p[ax_h]), hi_h = std::max(hi_h, p[ax_h]);
    lo_v = std::min(lo_v, p[ax_v]), hi_v = std::max(hi_v, p[ax_v]);
  };
  std::map<std::string, std::vector<Vec3>> frustums;
  for (const auto& s : check.sensors) {
    if (!s.connected) continue;
    grow(s.T_base_sensor.translation());
    const SensorSpec& spec = rig.sensors.at(s.name);
    if (IsCamera(s.type) && spec.camera) {
      frustums[s.name] = Frustum(*spec.camera, s.T_base_sensor, R);
      for (const auto& q : frustums[s.name]) grow(q);
    }
    if (s.type == StreamType::kScan) grow(s.T_base_sensor * Vec3(R, 0, 0)), grow(s.T_base_sensor * Vec3(-R, 0, 0)),
        grow(s.T_base_sensor * Vec3(0, R, 0)), grow(s.T_base_sensor * Vec3(0, -R, 0));
  }
  if (side && options.draw_floor) lo_v = std::max(lo_v, -0.3);  // below the floor: only frustum ends
  const double pad = 0.05 * std::max(hi_h - lo_h, hi_v - lo_v);
  Plot plot(860, 700, lo_h - pad, hi_h + pad, lo_v - pad, hi_v + pad, true);
  static const char* names[] = {"x", "y", "z"};
  plot.Axes(std::string(names[ax_h]) + " in " + rig.base_frame + " (m)", std::string(names[ax_v]) + " (m)", title);
  std::vector<Plot::LegendEntry> legend;
  auto P = [&](const Vec3& p) { return cv::Point2d(p[ax_h], p[ax_v]); };

  if (side && options.draw_floor) {
    plot.BandY(options.band_min_m, options.band_max_m, kBand, 0.25);
    plot.BandY(plot.y_lo(), 0.0, cv::Scalar(150, 150, 150), 0.35);
    plot.Line(plot.x_lo(), 0.0, plot.x_hi(), 0.0, cv::Scalar(60, 60, 60), 2);
    legend.push_back({Fmt("height band %.2f..%.2f m", options.band_min_m, options.band_max_m), kBand, Plot::Mark::kPatch});
    legend.push_back({"floor (z = 0 in " + rig.base_frame + ")", cv::Scalar(150, 150, 150), Plot::Mark::kPatch});
  }
  // Laser: its field of view (top) or its plane (side).
  for (const auto& s : check.sensors) {
    if (!s.connected || s.type != StreamType::kScan) continue;
    const SensorSpec& spec = rig.sensors.at(s.name);
    const auto a_min = ExtraNumber(spec, "angle_min"), a_max = ExtraNumber(spec, "angle_max");
    const double r = std::min(R, ExtraNumber(spec, "range_max").value_or(R));
    if (!side) {
      std::vector<cv::Point2d> wedge;
      const double lo = a_min.value_or(-M_PI), hi = a_max.value_or(M_PI);
      if (a_min && a_max) wedge.push_back(P(s.T_base_sensor.translation()));
      for (int k = 0; k <= 96; ++k) {
        const double a = lo + (hi - lo) * k / 96.0;
        wedge.push_back(P(s.T_base_sensor * Vec3(r * std::cos(a), r * std::sin(a), 0)));
      }
      plot.Fill(wedge, kLaser, 0.12);
      plot.Polyline(wedge, a_min && a_max, kLaser, 1);
      legend.push_back({s.name + (a_min && a_max ? Fmt(" field of view %.0f deg (to %.1f m)", RadToDeg(hi - lo), r)
                                                 : std::string(" (no angle_min/max in rig.yaml)")),
                        kLaser, Plot::Mark::kPatch});
    } else {
      const Vec3 a = s.T_base_sensor * Vec3(-r, 0, 0), b = s.T_base_sensor * Vec3(r, 0, 0);
      plot.Line(a[ax_h], a[ax_v], b[ax_h], b[ax_v], kLaser, 2);
      legend.push_back({s.name + Fmt(" scan plane (z = %.3f m)", s.T_base_sensor.translation().z()), kLaser,
                        Plot::Mark::kLine});
    }
  }
  // Camera frustums: the pyramid's edges and its far rectangle, filled lightly.
  int k = 0;
  for (const auto& [name, f] : frustums) {
    const cv::Scalar colour = kCameraColours[k++ % 5];
    std::vector<cv::Point2d> hull_in, hull;
    for (const auto& q : f) hull_in.push_back(P(q));
    std::vector<cv::Point2f> in32(hull_in.begin(), hull_in.end()), out32;
    cv::convexHull(in32, out32);
    for (const auto& q : out32) hull.emplace_back(q.x, q.y);
    plot.Fill(hull, colour, 0.15);
    for (int i = 1; i <= 4; ++i) {
      plot.Line(f[0][ax_h], f[0][ax_v], f[i][ax_h], f[i][ax_v], colour, 1);
      const Vec3& a = f[i];
      const Vec3& b = f[i % 4 + 1];
      plot.Line(a[ax_h], a[ax_v], b[ax_h], b[ax_v], colour, 1);
    }
    // A lambda captures a structured binding only from C++20 (clang refuses it in C++17).
    const std::string& camera = name;
    const auto& s = *std::find_if(check.sensors.begin(), check.sensors.end(),
                                  [&](const auto& x) { return x.name == camera; });
    const Vec3 axis = s.T_base_sensor * Vec3(0, 0, R);
    plot.Line(f[0][ax_h], f[0][ax_v], axis[ax_h], axis[ax_v], colour, 1);
    const auto [az, el] = AxisAngles(s.T_base_sensor);
    legend.push_back({name + Fmt(" frustum to %.1f m (axis %.0f deg left, %.0f deg up)", R, az, el), colour,
                      Plot::Mark::kPatch});
  }
  // Frames: each mounted sensor's axes (x red, y green, z blue), 8 % of the view, and its name.
  const double L = 0.08 * std::max(plot.x_hi() - plot.x_lo(), plot.y_hi() - plot.y_lo()) / 2;
  for (const auto& s : check.sensors) {
    if (!s.connected) continue;
    const Vec3 o = s.T_base_sensor.translation();
    const cv::Scalar colours[] = {kRed, kGreen, kBlue};
    for (int a = 0; a < 3; ++a) {
      const Vec3 e = o + L * s.T_base_sensor.linear().col(a);
      plot.Line(o[ax_h], o[ax_v], e[ax_h], e[ax_v], colours[a], 2);
    }
    plot.Dot(o[ax_h], o[ax_v], cv::Scalar(0, 0, 0), 3);
    plot.Label(o[ax_h], o[ax_v], s.name, cv::Scalar(0, 0, 0));
  }
  for (int a = 0; a < 3; ++a) {
    const cv::Scalar colours[] = {kRed, kGreen, kBlue};
    const Vec3 e = L * Vec3::Unit(a);
    plot.Line(0, 0, e[ax_h], e[ax_v], colours[a], 3);
  }
  plot.Label(0, 0, rig.base_frame, cv::Scalar(0, 0, 0));
  legend.push_back({"frame axes: x", kRed, Plot::Mark::kLine});
  legend.push_back({"y", kGreen, Plot::Mark::kLine});
  legend.push_back({"z (optical frames: z = viewing axis)", kBlue, Plot::Mark::kLine});
  legend.push_back({"frame origin", cv::Scalar(0, 0, 0), Plot::Mark::kDot});
  // Warnings along the bottom of the plot, then the legend where it hides the least.
  const int notes = static_cast<int>(std::min<size_t>(check.warnings.size(), 6));
  for (int row = 0; row < notes; ++row) {
    const RigWarning& w = check.warnings[static_cast<size_t>(row)];
    std::string text = "warning: " + w.key + ": " + w.what;
    if (text.size() > 118) text = text.substr(0, 115) + "...";
    plot.Note(8, static_cast<int>(plot.Px(0, plot.y_lo()).y) - 34 - 8 - 16 * (notes - 1 - row), text, kRed);
  }
  plot.Legend(legend, Plot::kOutsideRight);
  return plot.image();
}

}  // namespace

cv::Mat DrawRigTopView(const Rig& rig, const RigCheckOptions& options, const std::string& title) {
  return DrawRig(rig, options, title, 0, 1);
}

cv::Mat DrawRigSideView(const Rig& rig, const RigCheckOptions& options, const std::string& title) {
  return DrawRig(rig, options, title, 0, 2);
}

}  // namespace fusion::io
