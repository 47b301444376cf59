#include "fusion/plan/dwa.hpp"

#include <algorithm>
#include <cmath>

#include "fusion/core/error.hpp"

namespace fusion::plan {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

void Require(bool ok, const std::string& rule) {
  if (!ok) throw InputError("dwa." + rule);
}

// Clearance of the footprint at (x, y, theta): inlined for the circle (the common, hot case).
inline double ClearanceAt(const GridView& grid, const FootprintModel& fp, double x, double y, double c,
                          double s, double exact_below_m) {
  if (fp.footprint().IsCircle()) {
    const double fx = (x - grid.origin_m.x()) / grid.resolution_m;
    const double fy = (y - grid.origin_m.y()) / grid.resolution_m;
    // Outside the grid is unknown space: contact.
    if (!(fx >= 0.0 && fy >= 0.0 && fx < grid.width && fy < grid.height)) return -fp.footprint().radius_m;
    const double d = grid.DistanceAtCell(static_cast<int>(fx), static_cast<int>(fy));
    return d - 0.5 * grid.resolution_m - fp.footprint().radius_m;
  }
  return fp.Clearance(grid, x, y, c, s, exact_below_m);
}

}  // namespace

int DwaOptions::Steps() const { return static_cast<int>(std::lround(horizon_s / sim_step_s)); }

void DwaOptions::Validate() const {
  Require(std::isfinite(v_min_mps) && std::isfinite(v_max_mps), "v_min_mps and v_max_mps must be finite");
  Require(v_max_mps > v_min_mps, "v_max_mps must be > v_min_mps");
  Require(v_max_mps > 0.0, "v_max_mps must be > 0");
  Require(omega_max_radps > 0.0 && std::isfinite(omega_max_radps), "omega_max_radps must be > 0");
  Require(accel_v_mps2 > 0.0 && std::isfinite(accel_v_mps2), "accel_v_mps2 must be > 0");
  Require(accel_omega_radps2 > 0.0 && std::isfinite(accel_omega_radps2), "accel_omega_radps2 must be > 0");
  Require(brake_v_mps2 > 0.0 && std::isfinite(brake_v_mps2), "brake_v_mps2 must be > 0");
  Require(brake_omega_radps2 > 0.0 && std::isfinite(brake_omega_radps2), "brake_omega_radps2 must be > 0");
  Require(control_period_s > 0.0 && std::isfinite(control_period_s), "control_period_s must be > 0");
  Require(v_samples >= 1 && v_samples <= 1000, "v_samples must be in [1, 1000]");
  Require(omega_samples >= 1 && omega_samples <= 1000, "omega_samples must be in [1, 1000]");
  Require(sim_step_s > 0.0 && std::isfinite(sim_step_s), "sim_step_s must be > 0");
  Require(horizon_s >= sim_step_s && std::isfinite(horizon_s), "horizon_s must be >= sim_step_s");
  Require(Steps() <= 100000, "horizon_s / sim_step_s must be <= 100000 steps");
  Require(alpha >= 0.0 && beta >= 0.0 && gamma >= 0.0, "alpha, beta and gamma must be >= 0");
  Require(alpha + beta + gamma > 0.0, "alpha + beta + gamma must be > 0");
  Require(r_m > 0.0 && std::isfinite(r_m), "r_m must be > 0");
  Require(contact_margin_m >= 0.0 && std::isfinite(contact_margin_m), "contact_margin_m must be >= 0");
  footprint.Validate();
}

VelocityWindow ComputeWindow(const DwaOptions& o, const Velocity& c, double v_cap_mps) {
  const double dv = o.accel_v_mps2 * o.control_period_s;
  const double dw = o.accel_omega_radps2 * o.control_period_s;
  VelocityWindow w;
  w.v_lo = std::max(o.v_min_mps, c.v_mps - dv);
  // The cap lowers Vm's top speed, but never below what the strongest braking reaches.
  const double v_top = std::min(o.v_max_mps, std::max(v_cap_mps, std::max(o.v_min_mps, c.v_mps - dv)));
  w.v_hi = std::min(v_top, c.v_mps + dv);
  w.omega_lo = std::max(-o.omega_max_radps, c.omega_radps - dw);
  w.omega_hi = std::min(o.omega_max_radps, c.omega_radps + dw);
  return w;
}

bool IsAdmissible(const DwaOptions& o, const Velocity& u, double dis_m, double angle_to_contact_rad) {
  if (dis_m == kInf) return true;
  if (o.brake_after_control_period) {
    dis_m = std::max(0.0, dis_m - std::abs(u.v_mps) * o.control_period_s);
    angle_to_contact_rad = std::max(0.0, angle_to_contact_rad - std::abs(u.omega_radps) * o.control_period_s);
  }
  const bool paper = std::abs(u.v_mps) <= std::sqrt(2.0 * dis_m * o.brake_v_mps2) &&
                     std::abs(u.omega_radps) <= std::sqrt(2.0 * dis_m * o.brake_omega_radps2);
  if (o.footprint.IsCircle() || !paper) return paper;
  return std::abs(u.omega_radps) <= std::sqrt(2.0 * angle_to_contact_rad * o.brake_omega_radps2);
}

std::vector<double> SampleAxis(double lo, double hi, int n) {
  FUSION_CHECK(n >= 1 && lo <= hi, "SampleAxis: need n >= 1 and lo <= hi");
  if (n == 1 || lo == hi) return {0.5 * (lo + hi)};
  std::vector<double> values(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) values[static_cast<size_t>(i)] = lo + (hi - lo) * i / (n - 1);
  values.back() = hi;
  return values;
}

namespace {

// What every sample of a cycle shares: the start's heading and clearance.
struct StartState {
  double cos_theta = 1.0, sin_theta = 0.0;
  double clearance_m = 0.0;
};

StartState StartOf(const GridView& grid, const FootprintModel& fp, const DwaOptions& o, const Pose2& start) {
  StartState st;
  st.cos_theta = std::cos(start.theta);
  st.sin_theta = std::sin(start.theta);
  st.clearance_m = ClearanceAt(grid, fp, start.x, start.y, st.cos_theta, st.sin_theta, o.r_m);
  return st;
}

TrajectoryEvaluation Evaluate(const GridView& grid, const FootprintModel& fp, const DwaOptions& o, const Pose2& start,
                              const StartState& st, const Velocity& u, double cos_turn, double sin_turn) {
  TrajectoryEvaluation e;
  const double exact_below = o.r_m;
  const double arc_per_step = std::abs(u.v_mps) * o.sim_step_s;
  const double c0 = st.clearance_m;
  // A robot already inside the margin, or even in contact by the map's estimate (a thin obstacle
  // seen better from close by), may still move away: there a pose touches when it comes closer
  // than the robot already is. Otherwise nothing but standing still would be admissible, for ever.
  const bool inside_margin = c0 <= o.contact_margin_m;
  const double touch_below = inside_margin ? c0 - 1e-9 : o.contact_margin_m;  // touches: cl < c0 - 1e-9 | cl <= margin
  auto touches = [&](double cl) { return inside_margin ? cl < touch_below : cl <= touch_below; };
  e.d_o_m = c0;
  e.final_pose = start;
  int contact_k = 0;
  double fx = start.x, fy = start.y, fth = start.theta;
  if (fp.footprint().IsCircle()) {
    // The hot case, written out: the grid's geometry in locals (stores to the running values
    // could otherwise alias it), the same arithmetic as RollOutWith and ClearanceAt, bit for bit.
    const double ox = grid.origin_m.x(), oy = grid.origin_m.y(), res = grid.resolution_m;
    const double half = 0.5 * res, radius = fp.footprint().radius_m;
    const double gw = grid.width, gh = grid.height;
    const float* dist = grid.distance_m;
    const size_t stride = static_cast<size_t>(grid.width);
    const double dth = u.omega_radps * o.sim_step_s;
    const double cd = cos_turn, sd = sin_turn;
    double ax = u.v_mps * o.sim_step_s, ay = 0.0;
    if (o.integration == Integration::kExactArc && std::abs(dth) > 1e-12) {
      const double rad = u.v_mps / u.omega_radps;
      ax = rad * sd;
      ay = rad * (1.0 - cd);
    }
    double c = st.cos_theta, sn = st.sin_theta, x = start.x, y = start.y, th = start.theta, d_o = c0;
    const int n = o.Steps();
    int k = 1;
    for (; k <= n; ++k) {
      x += c * ax - sn * ay;
      y += sn * ax + c * ay;
      th += dth;
      const double c2 = c * cd - sn * sd;
      sn = sn * cd + c * sd;
      c = c2;
      const double gx = (x - ox) / res, gy = (y - oy) / res;
      double cl = -radius;  // outside the grid is unknown space: contact
      if (gx >= 0.0 && gy >= 0.0 && gx < gw && gy < gh)
        cl = static_cast<double>(dist[static_cast<size_t>(static_cast<int>(gy)) * stride + static_cast<size_t>(static_cast<int>(gx))]) -
             half - radius;
      if (touches(cl)) {
        contact_k = k;
        ++k;
        break;
      }
      d_o = std::min(d_o, cl);
    }
    for (; k <= n; ++k) {  // after the contact: only the final pose is needed
      x += c * ax - sn * ay;
      y += sn * ax + c * ay;
      th += dth;
      const double c2 = c * cd - sn * sd;
      sn = sn * cd + c * sd;
      c = c2;
    }
    e.d_o_m = d_o;
    fx = x;
    fy = y;
    fth = th;
  } else {
  RollOutWith(start, st.cos_theta, st.sin_theta, u, o.sim_step_s, cos_turn, sin_turn, o.Steps(), o.integration,
              [&](int k, double x, double y, double th, double c, double s) {
                fx = x;
                fy = y;
                fth = th;
                if (contact_k == 0) {
                  // A polygon's clearance is needed exactly only where it could lower the running minimum.
                  const double cl = ClearanceAt(grid, fp, x, y, c, s, std::min(exact_below, e.d_o_m));
                  if (touches(cl)) {
                    contact_k = k;
                  } else if (cl < e.d_o_m) {
                    e.d_o_m = cl;
                  }
                }
                return true;
              });
  }
  if (contact_k > 0) {
    e.dis_m = contact_k * arc_per_step;
    e.d_o_m = 0.0;
    e.angle_to_contact_rad = contact_k * std::abs(u.omega_radps) * o.sim_step_s;
  }
  e.final_pose = {fx, fy, fth};
  return e;
}

}  // namespace

TrajectoryEvaluation EvaluateTrajectory(const GridView& grid, const FootprintModel& fp, const DwaOptions& o,
                                        const Pose2& start, const Velocity& u) {
  const double dth = u.omega_radps * o.sim_step_s;
  return Evaluate(grid, fp, o, start, StartOf(grid, fp, o, start), u, std::cos(dth), std::sin(dth));
}

double HeadingTerm(const Pose2& final_pose, const Vec2& target_map) {
  const Vec2 d = target_map - final_pose.translation();
  if (d.squaredNorm() < 1e-18) return 1.0;
  const double theta = std::abs(WrapAngle(std::atan2(d.y(), d.x()) - final_pose.theta));
  return 1.0 - theta / kPi;
}

DwaResult RunDwa(const DwaOptions& options, const DwaInput& input) {
  const FootprintModel fp(options.footprint, input.grid.resolution_m);
  return RunDwa(options, fp, input);
}

DwaResult RunDwa(const DwaOptions& o, const FootprintModel& fp, const DwaInput& in) {
  in.grid.Validate();
  DwaResult r;
  r.window = ComputeWindow(o, in.current, in.v_cap_mps);
  // Without a safe sample the command is the strongest braking Vd allows.
  const double dv = o.accel_v_mps2 * o.control_period_s, dw = o.accel_omega_radps2 * o.control_period_s;
  r.command.v_mps = in.current.v_mps > 0.0 ? std::max(0.0, in.current.v_mps - dv) : std::min(0.0, in.current.v_mps + dv);
  r.command.omega_radps = in.current.omega_radps > 0.0 ? std::max(0.0, in.current.omega_radps - dw)
                                                       : std::min(0.0, in.current.omega_radps + dw);
  if (r.window.Empty()) return r;

  const std::vector<double> vs = SampleAxis(r.window.v_lo, r.window.v_hi, o.v_samples);
  const std::vector<double> ws = SampleAxis(r.window.omega_lo, r.window.omega_hi, o.omega_samples);
  const StartState start = StartOf(in.grid, fp, o, in.pose_map);
  std::vector<double> cos_turn(ws.size()), sin_turn(ws.size());
  for (size_t j = 0; j < ws.size(); ++j) {
    cos_turn[j] = std::cos(ws[j] * o.sim_step_s);
    sin_turn[j] = std::sin(ws[j] * o.sim_step_s);
  }
  std::vector<DwaSample> samples;
  samples.reserve(vs.size() * ws.size());
  double sum_heading = 0.0, sum_dist = 0.0, sum_vel = 0.0;
  for (double v : vs) {
    for (size_t j = 0; j < ws.size(); ++j) {
      const double w = ws[j];
      DwaSample s;
      s.u = {v, w};
      const bool locked_out = (in.omega_sign_lock > 0 && w < 0.0) || (in.omega_sign_lock < 0 && w > 0.0);
      if (!locked_out) {
        const TrajectoryEvaluation e = Evaluate(in.grid, fp, o, in.pose_map, start, s.u, cos_turn[j], sin_turn[j]);
        s.dis_m = e.dis_m;
        s.d_o_m = e.d_o_m;
        s.admissible = IsAdmissible(o, s.u, e.dis_m, e.angle_to_contact_rad);
        s.heading = HeadingTerm(e.final_pose, in.target_map);
        s.dist = std::min(std::max(e.d_o_m, 0.0) / o.r_m, 1.0);
        s.vel = v / o.v_max_mps;
        if (s.admissible) {
          sum_heading += s.heading;
          sum_dist += s.dist;
          sum_vel += s.vel;
          ++r.admissible_count;
          r.min_clearance_m = std::min(r.min_clearance_m, e.d_o_m);
        }
      }
      samples.push_back(s);
    }
  }
  r.sample_count = static_cast<int>(samples.size());

  const bool window_norm = o.normalization == Normalization::kWindow;
  auto scale = [](double x, double sum) { return sum > 0.0 ? x / sum : 0.0; };
  int best = -1;
  for (size_t i = 0; i < samples.size(); ++i) {
    DwaSample& s = samples[i];
    if (!s.admissible) continue;
    if (window_norm) {
      s.heading = scale(s.heading, sum_heading);
      s.dist = scale(s.dist, sum_dist);
      s.vel = scale(s.vel, sum_vel);
    }
    s.G = o.alpha * s.heading + o.beta * s.dist + o.gamma * s.vel;
    if (best < 0 || s.G > samples[static_cast<size_t>(best)].G) best = static_cast<int>(i);
  }
  if (best >= 0) {
    r.found = true;
    r.best = samples[static_cast<size_t>(best)];
    r.command = r.best.u;
    r.best_trajectory = SimulateTrajectory(in.pose_map, r.command, o.sim_step_s, o.Steps(), o.integration);
  }
  if (in.keep_samples) r.samples = std::move(samples);
  return r;
}

}  // namespace fusion::plan
