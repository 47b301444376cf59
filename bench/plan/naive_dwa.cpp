#include "naive_dwa.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "fusion/core/error.hpp"

namespace fusion::plan::naive {

std::vector<Vec2> ObstaclePoints(const PlanningGrid& grid) {
  std::vector<Vec2> points;
  for (int row = 0; row < grid.height; ++row) {
    for (int col = 0; col < grid.width; ++col) {
      if (grid.obstacle[static_cast<size_t>(row) * grid.width + col]) {
        points.emplace_back(grid.origin_m.x() + (col + 0.5) * grid.resolution_m,
                            grid.origin_m.y() + (row + 0.5) * grid.resolution_m);
      }
    }
  }
  return points;
}

double ReachM(const DwaOptions& o, double resolution_m) {
  return std::max(std::abs(o.v_max_mps), std::abs(o.v_min_mps)) * o.horizon_s + o.footprint.CircumscribedRadius() + o.r_m +
         o.contact_margin_m + 2.0 * resolution_m;
}

namespace {
// The cell range [c0, c1] x [r0, r1] of `grid` covering the square of half side half_m.
struct CellBox {
  int c0, r0, c1, r1;
};
CellBox BoxOf(const PlanningGrid& g, const Vec2& centre, double half_m) {
  const auto cell = [&](double m, double origin) { return static_cast<int>(std::floor((m - origin) / g.resolution_m)); };
  return {cell(centre.x() - half_m, g.origin_m.x()), cell(centre.y() - half_m, g.origin_m.y()),
          cell(centre.x() + half_m, g.origin_m.x()), cell(centre.y() + half_m, g.origin_m.y())};
}
}  // namespace

PlanningGrid CropWindow(const PlanningGrid& g, const Vec2& centre_m, double half_m) {
  const CellBox b = BoxOf(g, centre_m, half_m);
  PlanningGrid w;
  w.width = b.c1 - b.c0 + 1;
  w.height = b.r1 - b.r0 + 1;
  w.resolution_m = g.resolution_m;
  w.origin_m = g.origin_m + g.resolution_m * Vec2(b.c0, b.r0);
  w.obstacle.assign(static_cast<size_t>(w.width) * w.height, 0);
  for (int row = std::max(0, b.r0); row <= std::min(g.height - 1, b.r1); ++row)
    for (int col = std::max(0, b.c0); col <= std::min(g.width - 1, b.c1); ++col)
      w.obstacle[static_cast<size_t>(row - b.r0) * w.width + (col - b.c0)] =
          g.obstacle[static_cast<size_t>(row) * g.width + col];
  w.UpdateDistance();
  return w;
}

void ObstaclePointsNear(const PlanningGrid& g, const Vec2& centre_m, double half_m, std::vector<Vec2>* points) {
  const CellBox b = BoxOf(g, centre_m, half_m);
  points->clear();
  for (int row = std::max(0, b.r0); row <= std::min(g.height - 1, b.r1); ++row)
    for (int col = std::max(0, b.c0); col <= std::min(g.width - 1, b.c1); ++col)
      if (g.obstacle[static_cast<size_t>(row) * g.width + col])
        points->emplace_back(g.origin_m.x() + (col + 0.5) * g.resolution_m, g.origin_m.y() + (row + 0.5) * g.resolution_m);
}

DwaResult NaiveDwa(const DwaOptions& o, const std::vector<Vec2>& obstacles, const GridView& grid,
                   const DwaInput& in) {
  FUSION_CHECK(o.footprint.IsCircle() && o.normalization == Normalization::kFixed,
               "NaiveDwa: circular footprint and fixed normalisation only");
  const double inf = std::numeric_limits<double>::infinity();
  const double radius = o.footprint.radius_m, res = grid.resolution_m;
  DwaResult r;
  r.window = ComputeWindow(o, in.current, in.v_cap_mps);
  if (r.window.Empty()) return r;
  const int n = o.Steps();
  double best_g = -inf;
  for (double v : SampleAxis(r.window.v_lo, r.window.v_hi, o.v_samples)) {
    for (double w : SampleAxis(r.window.omega_lo, r.window.omega_hi, o.omega_samples)) {
      ++r.sample_count;
      // predict_trajectory: the whole array of states first.
      std::vector<Pose2> traj = {in.pose_map};
      Pose2 p = in.pose_map;
      for (int k = 0; k < n; ++k) {
        if (o.integration == Integration::kEuler) {
          p = {p.x + v * std::cos(p.theta) * o.sim_step_s, p.y + v * std::sin(p.theta) * o.sim_step_s,
               p.theta + w * o.sim_step_s};
        } else {
          p = ArcPose(p, {v, w}, o.sim_step_s);
        }
        traj.push_back(p);
      }
      // calc_obstacle_cost: every pose against every obstacle point.
      double dis = inf, d_o = inf, c0 = 0.0;
      for (size_t k = 0; k < traj.size(); ++k) {
        const double fx = (traj[k].x - grid.origin_m.x()) / res, fy = (traj[k].y - grid.origin_m.y()) / res;
        double clearance = -radius;  // outside the map: unknown, contact
        if (fx >= 0.0 && fy >= 0.0 && fx < grid.width && fy < grid.height) {
          // The distance at the pose, bilinear between the four nearest cell centres (as
          // GridView::ObstacleDistance): one pass over the obstacles, squared distances to the
          // four centres, the square roots taken once.
          const double gx = fx - 0.5, gy = fy - 0.5, x0f = std::floor(gx), y0f = std::floor(gy);
          const double tx = gx - x0f, ty = gy - y0f;
          const int x0 = static_cast<int>(x0f), y0 = static_cast<int>(y0f);
          const Vec2 c00 = grid.CellCenter(std::max(x0, 0), std::max(y0, 0));
          const Vec2 c11 =
              grid.CellCenter(std::min(x0 + 1, grid.width - 1), std::min(y0 + 1, grid.height - 1));
          double m00 = inf, m10 = inf, m01 = inf, m11 = inf;
          for (const Vec2& ob : obstacles) {
            const double ax = ob.x() - c00.x(), bx = ob.x() - c11.x(), ay = ob.y() - c00.y(),
                         by = ob.y() - c11.y();
            const double ax2 = ax * ax, bx2 = bx * bx, ay2 = ay * ay, by2 = by * by;
            m00 = std::min(m00, ax2 + ay2);
            m10 = std::min(m10, bx2 + ay2);
            m01 = std::min(m01, ax2 + by2);
            m11 = std::min(m11, bx2 + by2);
          }
          const double nearest = (1.0 - ty) * ((1.0 - tx) * std::sqrt(m00) + tx * std::sqrt(m10)) +
                                 ty * ((1.0 - tx) * std::sqrt(m01) + tx * std::sqrt(m11));
          clearance = nearest - 0.5 * res - radius;
        }
        if (k == 0) c0 = clearance;
        const bool inside_margin = c0 <= o.contact_margin_m;
        const bool touches = inside_margin ? (k > 0 && clearance < c0 - 1e-9) : clearance <= o.contact_margin_m;
        if (touches) {
          if (dis == inf) dis = static_cast<double>(k) * std::abs(v) * o.sim_step_s;
          d_o = 0.0;
        } else if (dis == inf) {
          d_o = std::min(d_o, clearance);
        }
      }
      // Va; with the reaction delay the command is held for a control period before braking.
      const double brake_dis =
          o.brake_after_control_period ? std::max(0.0, dis - std::abs(v) * o.control_period_s) : dis;
      const bool admissible =
          dis == inf || (std::abs(v) <= std::sqrt(2.0 * brake_dis * o.brake_v_mps2) &&
                         std::abs(w) <= std::sqrt(2.0 * brake_dis * o.brake_omega_radps2));
      if (!admissible) continue;
      ++r.admissible_count;
      const Pose2& end = traj.back();
      const double bearing = std::atan2(in.target_map.y() - end.y, in.target_map.x() - end.x);
      const double theta = std::abs(WrapAngle(bearing - end.theta));
      DwaSample s;
      s.u = {v, w};
      s.dis_m = dis;
      s.d_o_m = d_o;
      s.heading = 1.0 - theta / kPi;
      s.dist = d_o < o.r_m ? d_o / o.r_m : 1.0;
      s.vel = v / o.v_max_mps;
      s.admissible = true;
      s.G = o.alpha * s.heading + o.beta * s.dist + o.gamma * s.vel;
      if (s.G > best_g) {
        best_g = s.G;
        r.best = s;
        r.found = true;
        r.command = s.u;
      }
    }
  }
  return r;
}

}  // namespace fusion::plan::naive
