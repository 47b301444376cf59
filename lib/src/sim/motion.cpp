// Odometry with drift, noisy map poses, trajectory interpolation, and the paper's rig.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

#include "fusion/core/error.hpp"
#include "fusion/sim/sensors.hpp"
#include "sim/scene.hpp"

namespace fusion::sim {
namespace {
// Round-trip precision for numbers kept as YAML text in a rig's extra keys.
std::string Exact(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}
}  // namespace

OdometryNoiseOptions OdometryNoiseOptions::Exact() {
  OdometryNoiseOptions o;
  o.scale_error = 0.0;
  o.heading_drift_rad_per_m = 0.0;
  o.translation_sigma_m_per_sqrt_m = 0.0;
  o.rotation_sigma_rad_per_sqrt_rad = 0.0;
  o.rotation_sigma_rad_per_sqrt_m = 0.0;
  return o;
}

void OdometryNoiseOptions::Validate() const {
  if (!(scale_error > -1.0) || !std::isfinite(scale_error)) throw InputError("odometry noise: scale_error must be > -1");
  if (!std::isfinite(heading_drift_rad_per_m)) throw InputError("odometry noise: heading_drift_rad_per_m must be finite");
  if (!(translation_sigma_m_per_sqrt_m >= 0.0) || !(rotation_sigma_rad_per_sqrt_rad >= 0.0) ||
      !(rotation_sigma_rad_per_sqrt_m >= 0.0))
    throw InputError("odometry noise: sigmas must be >= 0");
}

OdometrySimulator::OdometrySimulator(const OdometryNoiseOptions& options, const Pose2& odom_start)
    : options_(options), odom_(odom_start) {
  options_.Validate();
}

io::OdometryRecord OdometrySimulator::Step(TimeNs t, const Pose2& true_pose_world, std::mt19937_64& rng) {
  io::OdometryRecord rec;
  rec.t_ns = t;
  if (!started_) {
    started_ = true;
    last_true_ = true_pose_world;
    last_t_ = t;
    rec.pose = odom_;
    return rec;
  }
  FUSION_CHECK(t > last_t_, "OdometrySimulator::Step: times must increase");
  // The true motion in the body frame of the previous pose, corrupted, then integrated.
  const Pose2 delta = last_true_.inverse() * true_pose_world;
  const double dist = std::hypot(delta.x, delta.y);
  const double turn = std::abs(delta.theta);
  internal::Rng gen(rng());
  const double sigma_t = options_.translation_sigma_m_per_sqrt_m * std::sqrt(dist);
  const double sigma_r = std::sqrt(std::pow(options_.rotation_sigma_rad_per_sqrt_rad, 2) * turn +
                                   std::pow(options_.rotation_sigma_rad_per_sqrt_m, 2) * dist);
  Pose2 noisy;
  noisy.x = delta.x * (1.0 + options_.scale_error) + sigma_t * gen.Normal();
  noisy.y = delta.y * (1.0 + options_.scale_error) + sigma_t * gen.Normal();
  noisy.theta = delta.theta + options_.heading_drift_rad_per_m * dist + sigma_r * gen.Normal();
  odom_ = odom_ * noisy;
  const double dt_s = NsToSeconds(t - last_t_);
  rec.pose = odom_;
  rec.v_mps = std::copysign(std::hypot(noisy.x, noisy.y), noisy.x) / dt_s;
  rec.omega_radps = noisy.theta / dt_s;
  last_true_ = true_pose_world;
  last_t_ = t;
  return rec;
}

io::OdometryRecord OdometrySimulator::Step(TimeNs t, const Pose2& true_pose_world, double true_v_mps,
                                           double true_omega_radps, std::mt19937_64& rng) {
  io::OdometryRecord rec = Step(t, true_pose_world, rng);
  rec.v_mps = true_v_mps;
  rec.omega_radps = true_omega_radps;
  return rec;
}

std::vector<io::OdometryRecord> SimulateOdometry(const std::vector<io::PoseRecord>& truth,
                                                 const OdometryNoiseOptions& options, std::mt19937_64& rng) {
  OdometrySimulator sim(options);
  std::vector<io::OdometryRecord> out;
  out.reserve(truth.size());
  for (const io::PoseRecord& r : truth) out.push_back(sim.Step(r.t_ns, r.pose, rng));
  return out;
}

PoseNoiseOptions PoseNoiseOptions::Exact() { return {0.0, 0.0}; }

void PoseNoiseOptions::Validate() const {
  if (!(sigma_xy_m >= 0.0) || !(sigma_theta_rad >= 0.0)) throw InputError("pose noise: sigmas must be >= 0");
}

io::PoseRecord NoisyPose(TimeNs t, const Pose2& true_pose_world, const PoseNoiseOptions& options,
                         std::mt19937_64& rng) {
  options.Validate();
  internal::Rng gen(rng());
  io::PoseRecord r;
  r.t_ns = t;
  r.pose.x = true_pose_world.x + options.sigma_xy_m * gen.Normal();
  r.pose.y = true_pose_world.y + options.sigma_xy_m * gen.Normal();
  r.pose.theta = WrapAngle(true_pose_world.theta + options.sigma_theta_rad * gen.Normal());
  return r;
}

Pose2 InterpolatePose(const std::vector<io::PoseRecord>& trajectory, TimeNs t) {
  FUSION_CHECK(!trajectory.empty(), "InterpolatePose: empty trajectory");
  if (t <= trajectory.front().t_ns) return trajectory.front().pose;
  if (t >= trajectory.back().t_ns) return trajectory.back().pose;
  const auto it = std::upper_bound(trajectory.begin(), trajectory.end(), t,
                                   [](TimeNs tt, const io::PoseRecord& r) { return tt < r.t_ns; });
  const io::PoseRecord& b = *it;
  const io::PoseRecord& a = *(it - 1);
  const double f = static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  Pose2 p;
  p.x = a.pose.x + f * (b.pose.x - a.pose.x);
  p.y = a.pose.y + f * (b.pose.y - a.pose.y);
  p.theta = WrapAngle(a.pose.theta + f * WrapAngle(b.pose.theta - a.pose.theta));
  return p;
}

io::Rig PaperRobotRig(const PaperRigOptions& options) {
  io::Rig rig;
  const CameraModel camera = D435DepthCamera();
  // base_link (x forward, y left, z up) -> optical (z forward, x right, y down).
  Mat3 R_body_optical;
  R_body_optical << 0, 0, 1, -1, 0, 0, 0, -1, 0;
  for (const double side : {1.0, -1.0}) {
    io::SensorSpec s;
    s.name = side > 0 ? "cam_left" : "cam_right";
    s.type = io::StreamType::kDepth;
    s.camera = camera;
    s.depth_scale = options.depth_scale;
    s.extra["model"] = "D435i";
    s.extra["rate_hz"] = "30";
    rig.sensors[s.name] = s;
    Isometry3 T = Isometry3::Identity();
    // Yaw outwards about z, then pitch up (a negative pitch about y lifts +x towards +z).
    T.linear() = (Eigen::AngleAxisd(side * DegToRad(options.camera_yaw_deg), Vec3::UnitZ()) *
                  Eigen::AngleAxisd(-DegToRad(options.camera_tilt_deg), Vec3::UnitY()))
                     .toRotationMatrix() *
                 R_body_optical;
    T.translation() = Vec3(options.camera_x_m, side * options.camera_y_m, options.camera_z_m);
    rig.transforms.push_back({"base_link", s.name, T, io::TransformSpelling::kXyzRpy});
  }
  {
    io::SensorSpec s;
    s.name = "laser";
    s.type = io::StreamType::kScan;
    const ScanOptions scan;
    s.extra["model"] = "Hokuyo";
    s.extra["angle_min"] = Exact(scan.angle_min_rad);
    s.extra["angle_max"] = Exact(scan.angle_max_rad());
    s.extra["angle_increment"] = Exact(scan.angle_increment_rad);
    s.extra["range_min"] = Exact(scan.range_min_m);
    s.extra["range_max"] = Exact(scan.range_max_m);
    rig.sensors[s.name] = s;
    Isometry3 T = Isometry3::Identity();
    T.translation() = Vec3(options.laser_x_m, 0.0, options.laser_z_m);
    rig.transforms.push_back({"base_link", s.name, T, io::TransformSpelling::kXyzRpy});
  }
  io::SensorSpec pose;
  pose.name = "pose";
  pose.type = io::StreamType::kPose;
  rig.sensors[pose.name] = pose;
  io::SensorSpec odom;
  odom.name = "odom";
  odom.type = io::StreamType::kOdometry;
  rig.sensors[odom.name] = odom;
  return rig;
}

}  // namespace fusion::sim
