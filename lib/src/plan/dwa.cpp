#include "fusion/plan/dwa.hpp"

#include <algorithm>
#include <cmath>

#include "fusion/core/error.hpp"
#include "plan/dwa_batch.hpp"
#include "prediction_internal.hpp"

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
    return grid.InterpolatedDistance(fx, fy) - 0.5 * grid.resolution_m - fp.footprint().radius_m;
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
  Require(control_period_s >= kMinControlPeriodS && control_period_s <= kMaxControlPeriodS,
          "control_period_s must be in [0.001, 10] s");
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
  prediction.Validate();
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

template <typename Record>
TrajectoryEvaluation EvaluateTrajectoryImpl(const GridView& grid, const FootprintModel& fp, const DwaOptions& o,
                                            const Pose2& start, const Velocity& u, Record&& record) {
  TrajectoryEvaluation e;
  const double exact_below = o.r_m;
  const double arc_per_step = std::abs(u.v_mps) * o.sim_step_s;
  const double c0 = ClearanceAt(grid, fp, start.x, start.y, std::cos(start.theta), std::sin(start.theta), exact_below);
  // A robot already inside the margin, or even in contact by the map's estimate (a thin obstacle
  // seen better from close by), may still move away: there a pose touches when it comes closer
  // than the robot already is. Otherwise nothing but standing still would be admissible, for ever.
  const bool inside_margin = c0 <= o.contact_margin_m;
  auto touches = [&](double cl) { return inside_margin ? cl < c0 - 1e-9 : cl <= o.contact_margin_m; };
  bool contact = false;
  e.d_o_m = c0;
  e.final_pose = start;
  record(0, start.x, start.y, std::cos(start.theta), std::sin(start.theta));
  RollOut(start, u, o.sim_step_s, o.Steps(), o.integration,
          [&](int k, double x, double y, double th, double c, double s) {
    if (!contact) {
      // A polygon's clearance is needed exactly only where it could lower the running minimum.
      const double cl = ClearanceAt(grid, fp, x, y, c, s, std::min(exact_below, e.d_o_m));
      if (touches(cl)) {
        contact = true;
        e.dis_m = k * arc_per_step;
        e.d_o_m = 0.0;
        e.angle_to_contact_rad = k * std::abs(u.omega_radps) * o.sim_step_s;
      } else if (cl < e.d_o_m) {
        e.d_o_m = cl;
      }
    }
    e.final_pose = {x, y, th};
    record(k, x, y, c, s);
    return true;
  });
  return e;
}

// ---- moving obstacles -------------------------------------------------------------------------
// One cycle's predicted discs: for obstacle j and step k (t = k sim_step_s), the disc's centre and
// radius and the clearance of the robot's current footprint to it.
struct Scene {
  int steps = 0;       // of the roll-outs (poses k = 0..steps)
  int pred_steps = 0;  // of the prediction (>= steps): after its roll-out a sample stands
  double dt = 0.0;
  struct Track {
    std::vector<double> cx, cy, r, start_clearance;  // per step k = 0..steps
    double r_mean = 0.0;     // the disc without its uncertainty (radius + personal space), m
    std::vector<double> rr;  // circle footprint: (footprint radius + r)^2, contact when the squared distance is below
    std::vector<double> rr_near;  // (footprint radius + r + near_m)^2
    double lo_x = 0.0, lo_y = 0.0, hi_x = 0.0, hi_y = 0.0;  // bounding box of all its discs
    double vx = 0.0, vy = 0.0, speed = 0.0;  // velocity and |v|, m/s
    double max_growth = 0.0;  // largest radius increase in one step, m
    double max_radius = 0.0;  // largest radius, m
    // Slowest robot speed whose trajectory (or its braking) can reach a disc of this obstacle:
    // a robot within rho of its start touches disc k only if rho >= |c_k - start| - reach - r_k.
    double reach_speed = 0.0;  // m/s
  };
  std::vector<Track> tracks;
  bool threatened = false;
  bool hit_standing = false;  // a mean disc (no uncertainty) reaches the standing robot: escapes allowed
};

Scene PrepareScene(const DwaOptions& o, const FootprintModel& fp, const DwaInput& in) {
  Scene sc;
  sc.steps = o.Steps();
  sc.dt = o.sim_step_s;
  sc.pred_steps = std::max(sc.steps, static_cast<int>(std::lround(o.prediction.horizon_s / o.sim_step_s)));
  const double c0 = std::cos(in.pose_map.theta), s0 = std::sin(in.pose_map.theta);
  sc.tracks.reserve(in.moving_obstacles.size());
  for (const MovingObstacle& ob : in.moving_obstacles) {
    internal::CheckObstacle(ob);
    Scene::Track tr;
    const size_t n = static_cast<size_t>(sc.pred_steps) + 1;
    tr.cx.resize(n);
    tr.cy.resize(n);
    tr.r.resize(n);
    tr.start_clearance.resize(n);
    tr.rr.resize(n);
    tr.rr_near.resize(n);
    tr.lo_x = tr.lo_y = kInf;
    tr.hi_x = tr.hi_y = -kInf;
    tr.vx = ob.velocity_mps.x();
    tr.vy = ob.velocity_mps.y();
    tr.speed = ob.velocity_mps.norm();
    tr.r_mean = ob.radius_m + o.prediction.personal_space_m;
    for (size_t k = 0; k < n; ++k) {
      const PredictedDisc d = PredictDisc(ob, static_cast<double>(k) * sc.dt, o.prediction);
      tr.cx[k] = d.centre_m.x();
      tr.cy[k] = d.centre_m.y();
      tr.r[k] = d.radius_m;
      tr.rr[k] = (fp.footprint().radius_m + d.radius_m) * (fp.footprint().radius_m + d.radius_m);
      const double rn = fp.footprint().radius_m + d.radius_m + o.prediction.near_m;
      tr.rr_near[k] = rn * rn;
      if (k > 0) tr.max_growth = std::max(tr.max_growth, tr.r[k] - tr.r[k - 1]);
      tr.max_radius = std::max(tr.max_radius, tr.r[k]);
      tr.lo_x = std::min(tr.lo_x, tr.cx[k] - tr.r[k]);
      tr.lo_y = std::min(tr.lo_y, tr.cy[k] - tr.r[k]);
      tr.hi_x = std::max(tr.hi_x, tr.cx[k] + tr.r[k]);
      tr.hi_y = std::max(tr.hi_y, tr.cy[k] + tr.r[k]);
      tr.start_clearance[k] = internal::DiscClearance(fp.footprint(), in.pose_map.x, in.pose_map.y, c0, s0,
                                                      tr.cx[k], tr.cy[k], tr.r[k]);
      const double gap = std::hypot(tr.cx[k] - in.pose_map.x, tr.cy[k] - in.pose_map.y) - fp.circumscribed_radius_m() - tr.r[k];
      if (k == 0) {
        tr.reach_speed = gap <= 0.0 ? 0.0 : kInf;
      } else {
        tr.reach_speed = std::min(tr.reach_speed, std::max(gap, 0.0) / (static_cast<double>(k) * sc.dt));
      }
      if (tr.start_clearance[k] <= 0.0) sc.threatened = true;
      if (!sc.hit_standing && tr.start_clearance[k] <= 0.0 &&
          internal::DiscClearance(fp.footprint(), in.pose_map.x, in.pose_map.y, c0, s0, tr.cx[k], tr.cy[k],
                                  tr.r_mean) <= 0.0) {
        sc.hit_standing = true;
      }
    }
    sc.tracks.push_back(std::move(tr));
  }
  return sc;
}

// The poses of one roll-out (k = 0..steps) and their bounding box.
struct Poses {
  std::vector<double> x, y, c, s;
  double lo_x = 0.0, lo_y = 0.0, hi_x = 0.0, hi_y = 0.0;
  void Reset(int steps) {
    const size_t n = static_cast<size_t>(steps) + 1;
    x.resize(n);
    y.resize(n);
    c.resize(n);
    s.resize(n);
    lo_x = lo_y = kInf;
    hi_x = hi_y = -kInf;
  }
  void Record(int k, double px, double py, double pc, double ps) {
    const size_t i = static_cast<size_t>(k);
    x[i] = px;
    y[i] = py;
    c[i] = pc;
    s[i] = ps;
    lo_x = std::min(lo_x, px);
    lo_y = std::min(lo_y, py);
    hi_x = std::max(hi_x, px);
    hi_y = std::max(hi_y, py);
  }
};

struct MovingCheck {
  double ttc_s = kInf;  // first overlap of the constant-velocity trajectory
  double clearance_m = kInf;  // its smallest clearance to a disc before that (below near_m)
  bool contact = false; // the braking manoeuvre makes an overlap worse than standing (hard)
};

// Both checks step through time with the largest skip the clearance's rate of change allows: from
// a step with clearance g > 0 it cannot reach 0 within floor(g / bound) steps (bound: the most the
// robot and the disc's edge move in one step).

// Steps [k_in, k_out] during which the obstacle's disc centre, moving at constant velocity, is
// within the box [lo, hi] grown by its largest radius (the slab test of a ray against a box);
// k_in > k_out: never.
void ActiveSteps(const Scene::Track& tr, double lo_x, double lo_y, double hi_x, double hi_y, double dt, int K,
                 int& k_in, int& k_out) {
  double t0 = 0.0, t1 = K * dt;
  auto slab = [&](double c, double v, double lo, double hi) {
    lo -= tr.max_radius;
    hi += tr.max_radius;
    if (std::abs(v) < 1e-12) {
      if (c < lo || c > hi) t1 = -1.0;
      return;
    }
    double ta = (lo - c) / v, tb = (hi - c) / v;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  };
  slab(tr.cx[0], tr.vx, lo_x, hi_x);
  slab(tr.cy[0], tr.vy, lo_y, hi_y);
  if (t1 < t0) {
    k_in = 1;
    k_out = 0;
    return;
  }
  k_in = std::max(0, static_cast<int>(std::floor(t0 / dt)));
  k_out = std::min(K, static_cast<int>(std::ceil(t1 / dt)));
}

// Distance from point q to the segment a-b.
inline double PointSegment(double qx, double qy, double ax, double ay, double bx, double by) {
  const double ex = bx - ax, ey = by - ay, len2 = ex * ex + ey * ey;
  const double t = len2 > 0.0 ? std::clamp(((qx - ax) * ex + (qy - ay) * ey) / len2, 0.0, 1.0) : 0.0;
  const double dx = qx - ax - t * ex, dy = qy - ay - t * ey;
  return std::sqrt(dx * dx + dy * dy);
}

// The hard constraint first (its contact makes the sample inadmissible: then the time to
// collision is only computed when ttc_after_contact), then the time to collision.
MovingCheck CheckMoving(const DwaOptions& o, const FootprintModel& fp, const Scene& sc, const Poses& p,
                        const Velocity& u, bool ttc_after_contact) {
  MovingCheck m;
  const Footprint& f = fp.footprint();
  const double reach = fp.circumscribed_radius_m();
  const double dt = sc.dt, inv_dt = 1.0 / sc.dt;
  const int K = sc.steps, Ke = sc.pred_steps;
  const size_t last_pose = static_cast<size_t>(K), last = static_cast<size_t>(Ke);
  const double lo_x = p.lo_x - reach, lo_y = p.lo_y - reach, hi_x = p.hi_x + reach, hi_y = p.hi_y + reach;
  const double robot_step = std::abs(u.v_mps) * dt + (f.IsCircle() ? 0.0 : std::abs(u.omega_radps) * reach * dt);
  // The braking manoeuvre as a phase on the roll-out: tau(t) = t while the command is held, then
  // decelerating to a stop after t_b (the slower of the two axes), then standing.
  const double hold = o.control_period_s;
  const double t_b = std::max(std::abs(u.v_mps) / o.brake_v_mps2, std::abs(u.omega_radps) / o.brake_omega_radps2);
  const double half_inv_tb = t_b > 0.0 ? 0.5 / t_b : 0.0;
  const int k_stop = std::min(Ke, static_cast<int>(std::ceil((hold + t_b) * inv_dt)));
  const double f_stop = std::min((hold + 0.5 * t_b) * inv_dt, static_cast<double>(K));
  // The braking path lies within a circle around the midpoint of its chord, of radius half its
  // length (plus the footprint's reach).
  const int k_end = std::min(K, static_cast<int>(std::ceil(f_stop)));
  const double path_len = std::abs(u.v_mps) * k_end * dt;
  const double mid_x = 0.5 * (p.x[0] + p.x[static_cast<size_t>(k_end)]);
  const double mid_y = 0.5 * (p.y[0] + p.y[static_cast<size_t>(k_end)]);
  const double brake_reach = 0.5 * path_len + reach;
  const double speed = std::abs(u.v_mps);
  const bool circle = f.IsCircle();
  for (const Scene::Track& tr : sc.tracks) {
    if (speed < tr.reach_speed) continue;  // too slow to reach any of its discs
    if (tr.lo_x > hi_x || tr.hi_x < lo_x || tr.lo_y > hi_y || tr.hi_y < lo_y) continue;
    int k_in = 0, k_out = 0;
    ActiveSteps(tr, lo_x, lo_y, hi_x, hi_y, dt, Ke, k_in, k_out);
    if (k_in > k_out) continue;  // its discs never come near the trajectory
    const double obstacle_step = tr.speed * dt + tr.max_growth;
    const double bound = robot_step + obstacle_step;
    const double inv_bound = bound > 0.0 ? 1.0 / bound : 0.0, inv_obstacle_step = obstacle_step > 0.0 ? 1.0 / obstacle_step : 0.0;
    auto skip = [](double g, double inv) { return inv > 0.0 ? std::max(1, static_cast<int>(g * inv)) : (1 << 30); };
    // The braking manoeuvre: nothing to check when the obstacle's sweep never comes near its path.
    if (PointSegment(mid_x, mid_y, tr.cx[0], tr.cy[0], tr.cx[last], tr.cy[last]) > tr.max_radius + brake_reach) continue;
    if (circle) {
      // Every step, by squared distances (independent iterations pipeline better than stepping
      // by the clearance bound, whose chain of square roots is latency-bound).
      for (int k = std::max(k_in, 1); k <= std::min(k_out, k_stop); ++k) {
        const size_t i = static_cast<size_t>(k);
        double fk = f_stop;
        if (k < k_stop) {
          const double a = std::max(k * dt - hold, 0.0);
          fk = std::min((k * dt - a * a * half_inv_tb) * inv_dt, f_stop);
        }
        const int k0 = std::min(static_cast<int>(fk), std::max(K - 1, 0));
        const double w = std::min(fk - k0, 1.0);
        const size_t j0 = static_cast<size_t>(k0), j1 = std::min(j0 + 1, last_pose);
        const double dx = p.x[j0] + w * (p.x[j1] - p.x[j0]) - tr.cx[i], dy = p.y[j0] + w * (p.y[j1] - p.y[j0]) - tr.cy[i];
        const double d2 = dx * dx + dy * dy;
        if (d2 <= tr.rr[i] && std::sqrt(d2) - f.radius_m - tr.r[i] < tr.start_clearance[i] - 1e-9) {
          m.contact = true;
          break;
        }
      }
      if (m.contact && !ttc_after_contact) return m;
      continue;
    }
    // Never faster than the roll-out; once stopped only the disc moves.
    for (int k = std::max(k_in, 1); k <= std::min(k_out, k_stop);) {
      const size_t i = static_cast<size_t>(k);
      const double t = k * dt;
      double fk = f_stop;
      if (k < k_stop) {
        const double a = std::max(t - hold, 0.0);
        fk = std::min((t - a * a * half_inv_tb) * inv_dt, f_stop);
      }
      const int k0 = std::min(static_cast<int>(fk), std::max(K - 1, 0));
      const double w = std::min(fk - k0, 1.0);
      const size_t j0 = static_cast<size_t>(k0), j1 = std::min(j0 + 1, last_pose);
      const size_t jn = w < 0.5 ? j0 : j1;
      const double g = internal::DiscClearance(f, p.x[j0] + w * (p.x[j1] - p.x[j0]), p.y[j0] + w * (p.y[j1] - p.y[j0]),
                                               p.c[jn], p.s[jn], tr.cx[i], tr.cy[i], tr.r[i]);
      if (g <= 0.0) {
        if (g < tr.start_clearance[i] - 1e-9) {
          m.contact = true;
          break;
        }
        ++k;
      } else if (k >= k_stop) {
        // Standing from here on: done when the rest of the sweep passes the footprint by more
        // than the largest radius.
        const double qx = p.x[j0] + w * (p.x[j1] - p.x[j0]), qy = p.y[j0] + w * (p.y[j1] - p.y[j0]);
        if (PointSegment(qx, qy, tr.cx[i], tr.cy[i], tr.cx[last], tr.cy[last]) > tr.max_radius + reach) break;
        k += skip(g, inv_obstacle_step);
      } else {
        k += skip(g, inv_bound);
      }
    }
    if (m.contact && !ttc_after_contact) return m;
  }
  // Time to collision along the constant-velocity trajectory then standing at its end (only while
  // it can still lower t_c), and until one is found the smallest clearance, saturated at near.
  const double near = o.prediction.near_m;
  const double nlo_x = lo_x - near, nlo_y = lo_y - near, nhi_x = hi_x + near, nhi_y = hi_y + near;
  for (const Scene::Track& tr : sc.tracks) {
    if (tr.lo_x > nhi_x || tr.hi_x < nlo_x || tr.lo_y > nhi_y || tr.hi_y < nlo_y) continue;
    int k_in = 0, k_out = 0;
    ActiveSteps(tr, nlo_x, nlo_y, nhi_x, nhi_y, dt, Ke, k_in, k_out);
    const double bound = robot_step + tr.speed * dt + tr.max_growth;
    const double inv_bound = bound > 0.0 ? 1.0 / bound : 0.0;
    const int k_ttc_end = std::isfinite(m.ttc_s) ? std::min(k_out, static_cast<int>(m.ttc_s * inv_dt)) : k_out;
    if (circle) {
      // Standing after the roll-out only the disc moves: every second step is enough for a score.
      // The clearance's square root only where it improves on the best so far:
      // sqrt(d2) - R < best  <=>  d2 < (best + R)^2.
      double best = std::min(m.clearance_m, near);
      for (int k = k_in; k <= k_ttc_end; k += k < K ? 1 : 2) {
        const size_t i = static_cast<size_t>(k), j = std::min(i, last_pose);
        const double dx = p.x[j] - tr.cx[i], dy = p.y[j] - tr.cy[i];
        const double d2 = dx * dx + dy * dy;
        if (d2 <= tr.rr[i]) {
          m.ttc_s = std::min(m.ttc_s, k * dt);
          break;
        }
        const double reach_k = best + f.radius_m + tr.r[i];
        if (d2 < reach_k * reach_k) best = std::sqrt(d2) - f.radius_m - tr.r[i];
      }
      if (best < near) m.clearance_m = std::min(m.clearance_m, best);
      continue;
    }
    for (int k = k_in; k <= k_ttc_end;) {
      const size_t i = static_cast<size_t>(k), j = std::min(i, last_pose);
      const double g = internal::DiscClearance(f, p.x[j], p.y[j], p.c[j], p.s[j], tr.cx[i], tr.cy[i], tr.r[i]);
      if (g <= 0.0) {
        m.ttc_s = std::min(m.ttc_s, k * dt);
        break;
      }
      m.clearance_m = std::min(m.clearance_m, g);
      k += inv_bound > 0.0 ? std::max(1, static_cast<int>(std::max(g - near, 0.0) * inv_bound)) : (1 << 30);
    }
  }
  return m;
}

// An escape of a threatened robot: the roll-out, continued at its last step's velocity up to the
// prediction horizon (the robot keeps going; the cycles after check the map ahead as it comes),
// misses every obstacle's mean disc (its uncertainty left out: where the person most likely is).
bool MissesMeanDiscs(const FootprintModel& fp, const Scene& sc, const Poses& p) {
  const Footprint& f = fp.footprint();
  const size_t K = static_cast<size_t>(sc.steps);
  const double ex = K > 0 ? p.x[K] - p.x[K - 1] : 0.0, ey = K > 0 ? p.y[K] - p.y[K - 1] : 0.0;
  for (const Scene::Track& tr : sc.tracks) {
    for (size_t k = 1; k < tr.cx.size(); ++k) {
      const size_t j = std::min(k, K);
      const double beyond = static_cast<double>(k - j);
      if (internal::DiscClearance(f, p.x[j] + beyond * ex, p.y[j] + beyond * ey, p.c[j], p.s[j], tr.cx[k],
                                  tr.cy[k], tr.r_mean) <= 0.0) {
        return false;
      }
    }
  }
  return true;
}

// Reverse evasion: every pose of the roll-out on observed free cells (the rear half of the
// footprint's outline, where it moves into, checked at least every half cell of travel).
bool ReverseStaysOnObservedCells(const GridView& grid, const FootprintModel& fp, const Poses& p, int steps) {
  const Footprint& f = fp.footprint();
  std::vector<Vec2> rear;  // base_link points that lead when reversing
  if (f.IsCircle()) {
    for (double a : {-0.5 * kPi, -0.25 * kPi, 0.0, 0.25 * kPi, 0.5 * kPi}) {
      rear.emplace_back(-f.radius_m * std::cos(a), f.radius_m * std::sin(a));
    }
  } else {
    for (const Vec2& q : f.polygon_base)
      if (q.x() <= 0.0) rear.push_back(q);
    rear.emplace_back(-fp.inscribed_radius_m(), 0.0);
  }
  auto observed_free = [&](size_t i) {
    for (const Vec2& q : rear) {
      const Vec2 w(p.x[i] + p.c[i] * q.x() - p.s[i] * q.y(), p.y[i] + p.s[i] * q.x() + p.c[i] * q.y());
      const Eigen::Vector2i cell = grid.CellOf(w);
      if (!grid.Contains(cell.x(), cell.y()) || grid.UnknownAtCell(cell.x(), cell.y()) ||
          grid.DistanceAtCell(cell.x(), cell.y()) <= 0.0f) {
        return false;
      }
    }
    return true;
  };
  double since = kInf;
  for (int k = 1; k <= steps; ++k) {
    const size_t i = static_cast<size_t>(k);
    since += std::hypot(p.x[i] - p.x[i - 1], p.y[i] - p.y[i - 1]);
    if (since < 0.5 * grid.resolution_m && k < steps) continue;
    if (!observed_free(i)) return false;
    since = 0.0;
  }
  return true;
}

}  // namespace

TrajectoryEvaluation EvaluateTrajectory(const GridView& grid, const FootprintModel& fp, const DwaOptions& o,
                                        const Pose2& start, const Velocity& u) {
  return EvaluateTrajectoryImpl(grid, fp, o, start, u, [](int, double, double, double, double) {});
}

namespace {
// The people term: an overlap at t_c scores 0.5 t_c / H, none 0.5 + 0.5 min(clearance, near) / near.
double PeopleTerm(const MovingCheck& m, double horizon_s, double near_m) {
  if (std::isfinite(m.ttc_s)) return 0.5 * std::min(m.ttc_s, horizon_s) / horizon_s;
  return 0.5 + 0.5 * std::min(m.clearance_m, near_m) / near_m;
}
}  // namespace

MovingEvaluation EvaluateAgainstMovingObstacles(const DwaOptions& o, const FootprintModel& fp, const Pose2& start,
                                                const Velocity& u, const std::vector<MovingObstacle>& obstacles) {
  MovingEvaluation r;
  if (!o.prediction.enabled || obstacles.empty()) return r;
  DwaInput in;
  in.pose_map = start;
  in.moving_obstacles = obstacles;
  const Scene scene = PrepareScene(o, fp, in);
  Poses poses;
  poses.Reset(scene.steps);
  poses.Record(0, start.x, start.y, std::cos(start.theta), std::sin(start.theta));
  RollOut(start, u, o.sim_step_s, scene.steps, o.integration,
          [&](int k, double x, double y, double, double c, double s) {
            poses.Record(k, x, y, c, s);
            return true;
          });
  const MovingCheck m = CheckMoving(o, fp, scene, poses, u, true);
  r.ttc_s = m.ttc_s;
  r.contact = m.contact;
  r.escape = scene.hit_standing && m.contact && MissesMeanDiscs(fp, scene, poses);
  r.threatened = scene.threatened;
  return r;
}

double HeadingTerm(const Pose2& final_pose, const Vec2& target_map) {
  const Vec2 d = target_map - final_pose.translation();
  if (d.squaredNorm() < 1e-18) return 1.0;
  const double theta = std::abs(WrapAngle(std::atan2(d.y(), d.x()) - final_pose.theta));
  return 1.0 - theta / kPi;
}

namespace internal {
CircleRollOuts MakeCircleRollOuts(const DwaOptions& o, const FootprintModel& fp, const GridView& grid,
                                  const Pose2& start) {
  CircleRollOuts ro;
  ro.grid = &grid;
  ro.radius_m = fp.footprint().radius_m;
  ro.sim_step_s = o.sim_step_s;
  ro.steps = o.Steps();
  ro.integration = o.integration;
  ro.contact_margin_m = o.contact_margin_m;
  ro.start = start;
  ro.start_clearance_m =
      ClearanceAt(grid, fp, start.x, start.y, std::cos(start.theta), std::sin(start.theta), o.r_m);
  return ro;
}
}  // namespace internal

DwaResult RunDwa(const DwaOptions& options, const DwaInput& input) {
  const FootprintModel fp(options.footprint, input.grid.resolution_m);
  return RunDwa(options, fp, input);
}

DwaResult RunDwa(const DwaOptions& o, const FootprintModel& fp, const DwaInput& in) {
  in.grid.Validate();
  DwaResult r;
  // Moving obstacles: none (or prediction off) runs the static DWA exactly.
  const bool dynamic = o.prediction.enabled && !in.moving_obstacles.empty();
  Scene scene;
  if (dynamic) {
    scene = PrepareScene(o, fp, in);
    r.moving_obstacles_used = static_cast<int>(scene.tracks.size());
    r.threatened = scene.threatened;
  }
  // Evasion lowers Vm's reverse limit while a person comes at the robot (and while it still reverses).
  const bool evasion = dynamic && in.evasion_reverse && o.prediction.evasion_v_min_mps < o.v_min_mps &&
                       (scene.threatened || in.current.v_mps < o.v_min_mps);
  if (evasion) {
    DwaOptions oe = o;
    oe.v_min_mps = o.prediction.evasion_v_min_mps;
    r.window = ComputeWindow(oe, in.current, in.v_cap_mps);
  } else {
    r.window = ComputeWindow(o, in.current, in.v_cap_mps);
  }
  // Without a safe sample the command is the strongest braking Vd allows.
  const double dv = o.accel_v_mps2 * o.control_period_s, dw = o.accel_omega_radps2 * o.control_period_s;
  r.command.v_mps = in.current.v_mps > 0.0 ? std::max(0.0, in.current.v_mps - dv) : std::min(0.0, in.current.v_mps + dv);
  r.command.omega_radps = in.current.omega_radps > 0.0 ? std::max(0.0, in.current.omega_radps - dw)
                                                       : std::min(0.0, in.current.omega_radps + dw);
  if (r.window.Empty()) return r;

  const std::vector<double> vs = SampleAxis(r.window.v_lo, r.window.v_hi, o.v_samples);
  const std::vector<double> ws = SampleAxis(r.window.omega_lo, r.window.omega_hi, o.omega_samples);
  std::vector<DwaSample> samples;
  samples.reserve(vs.size() * ws.size());
  double sum_heading = 0.0, sum_dist = 0.0, sum_vel = 0.0;
  Poses poses;
  const double horizon = std::max(o.Steps(), scene.pred_steps) * o.sim_step_s;  // of the time to collision
  // The static roll-outs of a circle: all at once, several side by side (the same results as
  // EvaluateTrajectory one by one, bit for bit; plan/dwa_batch.hpp).
  const bool batched = !dynamic && fp.footprint().IsCircle() && internal::BatchedRollOutsAvailable();
  std::vector<TrajectoryEvaluation> batch;
  if (batched) {
    std::vector<Velocity> us;
    us.reserve(vs.size() * ws.size());
    for (double v : vs)
      for (double w : ws) us.push_back({v, w});
    const internal::CircleRollOuts ro = internal::MakeCircleRollOuts(o, fp, in.grid, in.pose_map);
    batch.resize(us.size());
    internal::EvaluateCircleTrajectories(ro, us.data(), static_cast<int>(us.size()), batch.data());
  }
  for (double v : vs) {
    for (double w : ws) {
      DwaSample s;
      s.u = {v, w};
      const bool locked_out = (in.omega_sign_lock > 0 && w < 0.0) || (in.omega_sign_lock < 0 && w > 0.0);
      if (!locked_out) {
        TrajectoryEvaluation e;
        if (batched) {
          e = batch[samples.size()];
        } else if (!dynamic) {
          e = EvaluateTrajectory(in.grid, fp, o, in.pose_map, s.u);
        } else {
          poses.Reset(o.Steps());
          e = EvaluateTrajectoryImpl(in.grid, fp, o, in.pose_map, s.u,
                                     [&](int k, double x, double y, double c, double sn) { poses.Record(k, x, y, c, sn); });
        }
        s.dis_m = e.dis_m;
        s.d_o_m = e.d_o_m;
        s.admissible = IsAdmissible(o, s.u, e.dis_m, e.angle_to_contact_rad);
        if (dynamic && s.admissible) {  // a sample the map already refuses needs no more checks
          const MovingCheck m = CheckMoving(o, fp, scene, poses, s.u, false);
          const bool escape = scene.hit_standing && m.contact && MissesMeanDiscs(fp, scene, poses);
          s.escape = escape;
          s.ttc_s = m.ttc_s;
          s.ttc = PeopleTerm(m, horizon, o.prediction.near_m);
          // Evasion below v_min: only on cells observed free, clear of the map for the whole horizon.
          const bool bad_reverse = v < o.v_min_mps &&
                                   (e.collides() || !ReverseStaysOnObservedCells(in.grid, fp, poses, o.Steps()));
          s.moving_contact = (m.contact && !escape) || bad_reverse;
          if (s.admissible && s.moving_contact) {
            s.admissible = false;
            ++r.moving_rejected_count;
          }
        }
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
    if (dynamic) s.G += o.prediction.ttc_weight * s.ttc;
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
