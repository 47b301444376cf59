// The row kernel of AccumulateDepthFrame over a vector type V, V::N pixels at a time: included by
// projection_avx512.cpp and projection_avx2.cpp after they define V and FUSION_PROJECT_ROW_KERNEL,
// the name of the entry point (see projection_kernel.hpp).
//   Pass 1, every vector of the row: valid depth, the flying-pixel test, the height band. The
//     vectors with a pixel left are listed; the rest of the row (floor, ceiling, holes: about half
//     a frame) costs nothing more.
//   Pass 2, the listed vectors, without a branch: the point on the scan plane, its arctangent and
//     beam, and the binning's candidate test (nearer than the beam's k-th nearest before the row).
//     With points wanted, the binned pixels' points in the laser frame too (compressed in order).
//   Pass 3: the candidates' columns (rare once the beams fill).
// The float operations on a pixel are those of the portable ProjectRow (projection.cpp) and of
// FastAtan2 (projection.hpp), in their order and without FMA contraction (these files are compiled
// with -ffp-contract=off), so the results are bit-identical to theirs.
//
// V: F (N floats), I (N int32), M (N lane flags); set1, load, load_first (the first n lanes, 0
// beyond), iota (0, 1, ..., N-1); add, sub, mul, div, min, max, abs, neg (sign flip); lt, le,
// gt, ge (ordered: false with NaN); and_, or_, andnot (a and not b), bits (lane i -> bit i),
// first_n, from_bits; kInterleave (vectors per step of pass 2); sel (m ? a : b); cvtt (truncation); count (adds 1 to the lanes of m of an I);
// sum (of an I's lanes); lookup (table[index] where m, any value elsewhere); storeu, storeu_i;
// compress (the lanes of m, in order, to dst[0..count): writes N floats; returns the count).

namespace fusion::project::internal {
namespace {

template <bool B>
struct Flag {
  static constexpr bool value = B;
};

template <int P>
struct Count {
  static constexpr int value = P;
};

template <bool kAffine, bool kEdge, bool kPoints>
int ProjectRowT(const KernelConstants& k, const KernelRow& row, KernelCounts* counts, const KernelOutput& out) {
  using F = V::F;
  using I = V::I;
  using M = V::M;
  constexpr int N = V::N;
  const int w = row.w;
  const int w_full = w - w % N;  // pixels in whole vectors
  const F zero = V::set1(0.0f);
  const float* const zc = row.zc;
  const float* const a_x = row.a[0];
  const float* const a_y = row.a[1];
  const float* const a_h = row.a[2];
  float* const out_r2 = out.r2;
  int* const out_beam = out.beam;
  const float* const kth_r2 = row.kth_r2;
  // Component c of the rays of pixels u.. per unit depth: b + k * a, a = u for affine cameras
  // (uf: float(u) of each lane, exact below 2^24, as their a[c][u]) or read from the table.
  auto ray = [&](const float* a, float b, float kc, int u, const F& uf, auto tail) {
    F av = uf;
    if constexpr (!kAffine) av = decltype(tail)::value ? V::load_first(a + u, w - u) : V::load(a + u);
    return V::add(V::set1(b), V::mul(V::set1(kc), av));
  };

  // Pass 1. The list holds (first pixel, lane bits) per vector with a pixel left.
  int* const list = out.work;
  int n_list = 0;
  {
    const F rmin = V::set1(k.rmin), rmax = V::set1(k.rmax), hmin = V::set1(k.hmin), hmax = V::set1(k.hmax);
    const F jratio = V::set1(k.jratio), jmin = V::set1(k.jmin), th = V::set1(k.th);
    const float bh = row.b[2], kh = row.k[2];
    const float* const zu = row.zu;
    const float* const zd = row.zd;
    I n_valid = V::zero_i(), n_not_flying = V::zero_i(), n_in_band = V::zero_i();
    auto pass1 = [&](int u, const F& uf, auto tail) {
      const F z = V::load(zc + 1 + u);
      M valid = V::and_(V::and_(V::gt(z, zero), V::ge(z, rmin)), V::le(z, rmax));
      if constexpr (decltype(tail)::value) valid = V::and_(valid, V::first_n(w - u));
      if (V::bits(valid) == 0) return;  // holes, far: whole stretches of real frames
      n_valid = V::count(n_valid, valid);
      M not_flying = valid;
      if constexpr (kEdge) {
        const F thr = V::max(jmin, V::mul(jratio, z));
        const M fly_h = V::and_(V::gt(V::abs(V::sub(z, V::load(zc + u))), thr),
                                V::gt(V::abs(V::sub(z, V::load(zc + u + 2))), thr));
        const M fly_v = V::and_(V::gt(V::abs(V::sub(z, V::load(zu + u + 1))), thr),
                                V::gt(V::abs(V::sub(z, V::load(zd + u + 1))), thr));
        not_flying = V::andnot(valid, V::or_(fly_h, fly_v));
        n_not_flying = V::count(n_not_flying, not_flying);
      }
      const F hb = V::add(V::mul(z, ray(a_h, bh, kh, u, uf, tail)), th);
      const M in_band = V::and_(not_flying, V::and_(V::ge(hb, hmin), V::le(hb, hmax)));  // false for NaN rays
      n_in_band = V::count(n_in_band, in_band);
      const unsigned in_band_bits = V::bits(in_band);
      list[2 * n_list] = u;
      list[2 * n_list + 1] = static_cast<int>(in_band_bits);
      n_list += in_band_bits != 0;
    };
    F uf = V::iota();
    const F step = V::set1(static_cast<float>(N));
    int u = 0;
    for (; u < w_full; u += N, uf = V::add(uf, step)) pass1(u, uf, Flag<false>());
    if (u < w) pass1(u, uf, Flag<true>());
    const std::int64_t valid = V::sum(n_valid);
    counts->valid += valid;
    counts->not_flying += kEdge ? V::sum(n_not_flying) : valid;
    counts->in_band += V::sum(n_in_band);
  }

  // Pass 2. The list's lane bits become those of the candidates.
  {
    const F tx = V::set1(k.tx), ty = V::set1(k.ty), tz = V::set1(k.tz);
    const float bx = row.b[0], kx = row.k[0], by = row.b[1], ky = row.k[1], bz = row.b[3], kz = row.k[3];
    const float* const a_z = row.a[3];
    KernelPoints* const pts = out.points;
    if constexpr (kPoints) pts->n = 0;
    const F amin = V::set1(k.amin), inv_inc = V::set1(k.inv_inc), neg_half_inc = V::set1(-k.half_inc);
    const F fcount = V::set1(k.fcount), two_pi = V::set1(k.two_pi), half = V::set1(0.5f);
    I n_kept = V::zero_i();
    // V::kInterleave listed vectors at a time, their operations interleaved: each vector is one
    // long chain of dependent operations, which the CPU overlaps little on its own (on the
    // benchmark frame, AVX-512: 0.31 -> 0.25 ms with 4; AVX2: 0.58 -> 0.36 ms with 8).
    auto pass2 = [&](int j0, auto count, auto tail) {
      constexpr int kP = decltype(count)::value;
      int u[kP];
      M in_band[kP];
      F x[kP], y[kP], zs[kP], uf[kP];
      for (int p = 0; p < kP; ++p) {
        u[p] = list[2 * (j0 + p)];
        in_band[p] = V::from_bits(static_cast<unsigned>(list[2 * (j0 + p) + 1]));
        zs[p] = V::load(zc + 1 + u[p]);
        uf[p] = kAffine ? V::add(V::set1(static_cast<float>(u[p])), V::iota()) : zero;
        x[p] = V::add(V::mul(zs[p], ray(a_x, bx, kx, u[p], uf[p], tail)), tx);
        y[p] = V::add(V::mul(zs[p], ray(a_y, by, ky, u[p], uf[p], tail)), ty);
      }
      // FastAtan2(y, x), operation for operation.
      F fx[kP], fy[kP], a[kP], s[kP], r[kP];
      for (int p = 0; p < kP; ++p) {
        fx[p] = V::abs(x[p]);
        fy[p] = V::abs(y[p]);
        a[p] = V::div(V::min(fx[p], fy[p]), V::max(V::max(fx[p], fy[p]), V::set1(1e-30f)));
        s[p] = V::mul(a[p], a[p]);
        r[p] = V::set1(0.0028662257f);
      }
      for (int p = 0; p < kP; ++p) r[p] = V::sub(V::mul(r[p], s[p]), V::set1(0.0161657367f));
      for (int p = 0; p < kP; ++p) r[p] = V::add(V::mul(r[p], s[p]), V::set1(0.0429096138f));
      for (int p = 0; p < kP; ++p) r[p] = V::sub(V::mul(r[p], s[p]), V::set1(0.0752896400f));
      for (int p = 0; p < kP; ++p) r[p] = V::add(V::mul(r[p], s[p]), V::set1(0.1065626393f));
      for (int p = 0; p < kP; ++p) r[p] = V::sub(V::mul(r[p], s[p]), V::set1(0.1420889944f));
      for (int p = 0; p < kP; ++p) r[p] = V::add(V::mul(r[p], s[p]), V::set1(0.1999355085f));
      for (int p = 0; p < kP; ++p) r[p] = V::sub(V::mul(r[p], s[p]), V::set1(0.3333314528f));
      for (int p = 0; p < kP; ++p) {
        r[p] = V::add(V::mul(V::mul(r[p], s[p]), a[p]), a[p]);
        r[p] = V::sel(V::gt(fy[p], fx[p]), V::sub(V::set1(1.57079632679f), r[p]), r[p]);
        r[p] = V::sel(V::lt(x[p], zero), V::sub(V::set1(3.14159265359f), r[p]), r[p]);
        r[p] = V::sel(V::lt(y[p], zero), V::neg(r[p]), r[p]);
      }
      for (int p = 0; p < kP; ++p) {
        // The beam, as the portable path (ScanGrid::BeamOf in float).
        F d = V::sub(r[p], amin);
        d = V::sel(V::lt(d, neg_half_inc), V::add(d, two_pi), d);
        const F f = V::add(V::mul(d, inv_inc), half);
        const M kept = V::and_(in_band[p], V::and_(V::ge(f, zero), V::lt(f, fcount)));
        n_kept = V::count(n_kept, kept);
        const F r2 = V::add(V::mul(x[p], x[p]), V::mul(y[p], y[p]));
        const I beam = V::cvtt(f);
        const M candidate = kth_r2 == nullptr ? kept : V::and_(kept, V::lt(r2, V::lookup(kth_r2, beam, kept)));
        V::storeu(out_r2 + u[p], r2);
        V::storeu_i(out_beam + u[p], beam);
        list[2 * (j0 + p) + 1] = static_cast<int>(V::bits(candidate));
        if constexpr (kPoints) {
          // The binned pixels' points, as the portable path makes them (z * ray + origin).
          const F zl = V::add(V::mul(zs[p], ray(a_z, bz, kz, u[p], uf[p], tail)), tz);
          if (pts->out_x != nullptr) {
            F o[3];
            for (int c = 0; c < 3; ++c)
              o[c] = V::add(V::add(V::add(V::mul(V::set1(k.T[4 * c]), x[p]), V::mul(V::set1(k.T[4 * c + 1]), y[p])),
                                   V::mul(V::set1(k.T[4 * c + 2]), zl)),
                            V::set1(k.T[4 * c + 3]));
            V::compress(pts->out_x + pts->n, kept, o[0]);
            V::compress(pts->out_y + pts->n, kept, o[1]);
            V::compress(pts->out_z + pts->n, kept, o[2]);
          }
          if (pts->x != nullptr) {
            V::compress(pts->x + pts->n, kept, x[p]);
            V::compress(pts->y + pts->n, kept, y[p]);
            V::compress(pts->z + pts->n, kept, zl);
          }
          pts->n += static_cast<int>(__builtin_popcount(V::bits(kept)));
        }
      }
    };
    // Only the last listed vector can be the row's partial one.
    const int n_whole = n_list > 0 && list[2 * (n_list - 1)] + N > w ? n_list - 1 : n_list;
    constexpr int kP = V::kInterleave;
    int j = 0;
    for (; j + kP <= n_whole; j += kP) pass2(j, Count<kP>(), Flag<false>());
    for (; j < n_whole; ++j) pass2(j, Count<1>(), Flag<false>());
    if (n_whole < n_list) pass2(n_whole, Count<1>(), Flag<true>());
    counts->kept += V::sum(n_kept);
  }

  // Pass 3.
  int n = 0;
  for (int j = 0; j < n_list; ++j) {
    for (unsigned bits = static_cast<unsigned>(list[2 * j + 1]); bits != 0; bits &= bits - 1)
      out.candidates[n++] = list[2 * j] + __builtin_ctz(bits);
  }
  return n;
}

}  // namespace

// The entry point, named by the including file (projection_kernel.hpp).
int FUSION_PROJECT_ROW_KERNEL(const KernelConstants& k, const KernelRow& row, KernelCounts* counts,
                              const KernelOutput& out) {
  const bool affine = row.a[0] == nullptr;
  auto run = [&](auto points) {
    constexpr bool kPoints = decltype(points)::value;
    if (k.edge_on != 0)
      return affine ? ProjectRowT<true, true, kPoints>(k, row, counts, out)
                    : ProjectRowT<false, true, kPoints>(k, row, counts, out);
    return affine ? ProjectRowT<true, false, kPoints>(k, row, counts, out)
                  : ProjectRowT<false, false, kPoints>(k, row, counts, out);
  };
  return out.points != nullptr ? run(Flag<true>()) : run(Flag<false>());
}

}  // namespace fusion::project::internal

#undef FUSION_PROJECT_ROW_KERNEL
