#include "plan/dwa_batch.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "fusion/core/error.hpp"

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define FUSION_PLAN_AVX512 1
#endif

namespace fusion::plan::internal {

#ifdef FUSION_PLAN_AVX512
namespace {

constexpr int kLanes = 8;

// One block of 8 samples with AVX-512F, 8 doubles per register, the lanes' masks in k registers.
// The operations are those of EvaluateTrajectory (RollOutWith, ClearanceAt,
// GridView::InterpolatedDistance) in their order, without FMA: bit-identical per lane.
__attribute__((target("avx512f"))) void EvaluateBlockAvx512(const CircleRollOuts& r, const Velocity* u,
                                                            TrajectoryEvaluation* out) {
  const GridView& grid = *r.grid;
  const double dt = r.sim_step_s;
  // The roll-out's constants per lane, as RollOut computes them.
  alignas(64) double ax_l[kLanes], ay_l[kLanes], dth_l[kLanes], cd_l[kLanes], sd_l[kLanes], arc_l[kLanes],
      turn_l[kLanes];
  for (int l = 0; l < kLanes; ++l) {
    const double w = u[l].omega_radps * dt;
    dth_l[l] = w;
    cd_l[l] = std::cos(w);
    sd_l[l] = std::sin(w);
    ax_l[l] = u[l].v_mps * dt;
    ay_l[l] = 0.0;
    if (r.integration == Integration::kExactArc && std::abs(w) > 1e-12) {
      const double rad = u[l].v_mps / u[l].omega_radps;
      ax_l[l] = rad * sd_l[l];
      ay_l[l] = rad * (1.0 - cd_l[l]);
    }
    arc_l[l] = std::abs(u[l].v_mps) * dt;
    turn_l[l] = std::abs(u[l].omega_radps);
  }
  const __m512d ax = _mm512_load_pd(ax_l), ay = _mm512_load_pd(ay_l), dth = _mm512_load_pd(dth_l);
  const __m512d cd = _mm512_load_pd(cd_l), sd = _mm512_load_pd(sd_l), arc = _mm512_load_pd(arc_l);
  const __m512d turn = _mm512_load_pd(turn_l), vdt = _mm512_set1_pd(dt);
  __m512d x = _mm512_set1_pd(r.start.x), y = _mm512_set1_pd(r.start.y), th = _mm512_set1_pd(r.start.theta);
  __m512d c = _mm512_set1_pd(std::cos(r.start.theta)), s = _mm512_set1_pd(std::sin(r.start.theta));
  const double c0 = r.start_clearance_m;
  const bool inside_margin = c0 <= r.contact_margin_m;
  const __m512d touch_limit = _mm512_set1_pd(inside_margin ? c0 - 1e-9 : r.contact_margin_m);
  const double inf = std::numeric_limits<double>::infinity();
  __m512d d_o = _mm512_set1_pd(c0), dis = _mm512_set1_pd(inf), angle = _mm512_set1_pd(inf);
  __mmask8 open = 0xFF;  // lanes not yet in contact
  const __m512d ox = _mm512_set1_pd(grid.origin_m.x()), oy = _mm512_set1_pd(grid.origin_m.y());
  const __m512d res = _mm512_set1_pd(grid.resolution_m);
  const __m512d width = _mm512_set1_pd(grid.width), height = _mm512_set1_pd(grid.height);
  const __m512d zero = _mm512_setzero_pd(), half = _mm512_set1_pd(0.5), one = _mm512_set1_pd(1.0);
  const __m512d half_cell = _mm512_set1_pd(0.5 * grid.resolution_m), radius = _mm512_set1_pd(r.radius_m);
  const __m512d minus_radius = _mm512_set1_pd(-r.radius_m);
  const __m256i one_i = _mm256_set1_epi32(1), zero_i = _mm256_setzero_si256();
  const __m256i w_i = _mm256_set1_epi32(grid.width), w_last = _mm256_set1_epi32(grid.width - 1);
  const __m256i h_last = _mm256_set1_epi32(grid.height - 1);
  const float* const field = grid.distance_m;
  for (int k = 1; k <= r.steps; ++k) {
    x = _mm512_add_pd(x, _mm512_sub_pd(_mm512_mul_pd(c, ax), _mm512_mul_pd(s, ay)));
    y = _mm512_add_pd(y, _mm512_add_pd(_mm512_mul_pd(s, ax), _mm512_mul_pd(c, ay)));
    th = _mm512_add_pd(th, dth);
    const __m512d c2 = _mm512_sub_pd(_mm512_mul_pd(c, cd), _mm512_mul_pd(s, sd));
    s = _mm512_add_pd(_mm512_mul_pd(s, cd), _mm512_mul_pd(c, sd));
    c = c2;
    if (open == 0) continue;  // every lane in contact: the map is not read any more
    // ClearanceAt: outside the grid -radius (those lanes read cell (0, 0), then discard it).
    const __m512d fx = _mm512_div_pd(_mm512_sub_pd(x, ox), res), fy = _mm512_div_pd(_mm512_sub_pd(y, oy), res);
    const __mmask8 inside = _mm512_cmp_pd_mask(fx, zero, _CMP_GE_OQ) & _mm512_cmp_pd_mask(fy, zero, _CMP_GE_OQ) &
                            _mm512_cmp_pd_mask(fx, width, _CMP_LT_OQ) & _mm512_cmp_pd_mask(fy, height, _CMP_LT_OQ);
    const __m512d fxs = _mm512_mask_blend_pd(inside, half, fx), fys = _mm512_mask_blend_pd(inside, half, fy);
    // InterpolatedDistance: the lower centre's index trunc(f + 0.5) - 1, clamped neighbours.
    const __m256i x0 = _mm256_sub_epi32(_mm512_cvttpd_epi32(_mm512_add_pd(fxs, half)), one_i);
    const __m256i y0 = _mm256_sub_epi32(_mm512_cvttpd_epi32(_mm512_add_pd(fys, half)), one_i);
    const __m512d tx = _mm512_sub_pd(_mm512_sub_pd(fxs, half), _mm512_cvtepi32_pd(x0));
    const __m512d ty = _mm512_sub_pd(_mm512_sub_pd(fys, half), _mm512_cvtepi32_pd(y0));
    const __m256i xa = _mm256_max_epi32(x0, zero_i), xb = _mm256_min_epi32(_mm256_add_epi32(x0, one_i), w_last);
    const __m256i ya = _mm256_max_epi32(y0, zero_i), yb = _mm256_min_epi32(_mm256_add_epi32(y0, one_i), h_last);
    const __m256i ra = _mm256_mullo_epi32(ya, w_i), rb = _mm256_mullo_epi32(yb, w_i);
    const __m512d d00 = _mm512_cvtps_pd(_mm256_i32gather_ps(field, _mm256_add_epi32(ra, xa), 4));
    const __m512d d10 = _mm512_cvtps_pd(_mm256_i32gather_ps(field, _mm256_add_epi32(ra, xb), 4));
    const __m512d d01 = _mm512_cvtps_pd(_mm256_i32gather_ps(field, _mm256_add_epi32(rb, xa), 4));
    const __m512d d11 = _mm512_cvtps_pd(_mm256_i32gather_ps(field, _mm256_add_epi32(rb, xb), 4));
    const __m512d one_tx = _mm512_sub_pd(one, tx), one_ty = _mm512_sub_pd(one, ty);
    const __m512d lower = _mm512_add_pd(_mm512_mul_pd(one_tx, d00), _mm512_mul_pd(tx, d10));
    const __m512d upper = _mm512_add_pd(_mm512_mul_pd(one_tx, d01), _mm512_mul_pd(tx, d11));
    const __m512d interpolated = _mm512_add_pd(_mm512_mul_pd(one_ty, lower), _mm512_mul_pd(ty, upper));
    const __m512d cl =
        _mm512_mask_blend_pd(inside, minus_radius, _mm512_sub_pd(_mm512_sub_pd(interpolated, half_cell), radius));
    // The contact test, the first contact's distance and turn, the smallest clearance before it.
    const __mmask8 touches = inside_margin ? _mm512_cmp_pd_mask(cl, touch_limit, _CMP_LT_OQ)
                                           : _mm512_cmp_pd_mask(cl, touch_limit, _CMP_LE_OQ);
    const __mmask8 now = open & touches;
    const __m512d kd = _mm512_set1_pd(static_cast<double>(k));
    dis = _mm512_mask_blend_pd(now, dis, _mm512_mul_pd(kd, arc));
    angle = _mm512_mask_blend_pd(now, angle, _mm512_mul_pd(_mm512_mul_pd(kd, turn), vdt));
    const __mmask8 closer = open & static_cast<__mmask8>(~touches) & _mm512_cmp_pd_mask(cl, d_o, _CMP_LT_OQ);
    d_o = _mm512_mask_blend_pd(now, _mm512_mask_blend_pd(closer, d_o, cl), zero);
    open = static_cast<__mmask8>(open & ~now);
  }
  alignas(64) double xs[kLanes], ys[kLanes], ths[kLanes], dis_l[kLanes], d_o_l[kLanes], angle_l[kLanes];
  _mm512_store_pd(xs, x);
  _mm512_store_pd(ys, y);
  _mm512_store_pd(ths, th);
  _mm512_store_pd(dis_l, dis);
  _mm512_store_pd(d_o_l, d_o);
  _mm512_store_pd(angle_l, angle);
  for (int l = 0; l < kLanes; ++l) {
    out[l].dis_m = dis_l[l];
    out[l].d_o_m = d_o_l[l];
    out[l].angle_to_contact_rad = angle_l[l];
    out[l].final_pose = {xs[l], ys[l], ths[l]};
  }
}

}  // namespace

bool BatchedRollOutsAvailable() { return __builtin_cpu_supports("avx512f"); }

void EvaluateCircleTrajectories(const CircleRollOuts& r, const Velocity* u, int n, TrajectoryEvaluation* out) {
  FUSION_CHECK(BatchedRollOutsAvailable(), "EvaluateCircleTrajectories: this CPU has no AVX-512");
  for (int i = 0; i < n; i += kLanes) {
    const int m = std::min(kLanes, n - i);
    if (m == kLanes) {
      EvaluateBlockAvx512(r, u + i, out + i);
      continue;
    }
    Velocity block[kLanes];
    TrajectoryEvaluation result[kLanes];
    for (int l = 0; l < kLanes; ++l) block[l] = u[i + std::min(l, m - 1)];  // padded with the last sample
    EvaluateBlockAvx512(r, block, result);
    std::copy(result, result + m, out + i);
  }
}

#else

bool BatchedRollOutsAvailable() { return false; }

void EvaluateCircleTrajectories(const CircleRollOuts&, const Velocity*, int, TrajectoryEvaluation*) {
  FUSION_CHECK(false, "EvaluateCircleTrajectories: not built for this CPU");
}

#endif

}  // namespace fusion::plan::internal
