// The row kernel of AccumulateDepthFrame with AVX-512F, 16 pixels at a time (see
// projection_kernel.hpp). Compiled with -mavx512f; called only where the CPU has it.
// GCC 12's AVX-512 intrinsics pass _mm512_undefined_ps() (initialised with itself) to their
// masked builtins, which -W(maybe-)uninitialized reports at every use: a false positive.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <immintrin.h>

#include <cstdint>

#include "project/projection_kernel.hpp"

namespace fusion::project::internal {
namespace {

struct V {
  static constexpr int kInterleave = 4;
  static constexpr int N = 16;
  using F = __m512;
  using I = __m512i;
  using M = __mmask16;
  static F set1(float x) { return _mm512_set1_ps(x); }
  static F load(const float* p) { return _mm512_loadu_ps(p); }
  static F load_first(const float* p, int n) { return _mm512_maskz_loadu_ps(first_n(n), p); }
  static F iota() { return _mm512_setr_ps(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15); }
  static F add(F a, F b) { return _mm512_add_ps(a, b); }
  static F sub(F a, F b) { return _mm512_sub_ps(a, b); }
  static F mul(F a, F b) { return _mm512_mul_ps(a, b); }
  static F div(F a, F b) { return _mm512_div_ps(a, b); }
  static F min(F a, F b) { return _mm512_min_ps(a, b); }
  static F max(F a, F b) { return _mm512_max_ps(a, b); }
  static F abs(F a) { return _mm512_abs_ps(a); }
  static F neg(F a) {
    return _mm512_castsi512_ps(_mm512_xor_si512(_mm512_castps_si512(a), _mm512_set1_epi32(INT32_MIN)));
  }
  static M lt(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_LT_OQ); }
  static M le(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_LE_OQ); }
  static M gt(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_GT_OQ); }
  static M ge(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_GE_OQ); }
  static M and_(M a, M b) { return _kand_mask16(a, b); }
  static M or_(M a, M b) { return _kor_mask16(a, b); }
  static M andnot(M a, M b) { return _kandn_mask16(b, a); }  // a and not b
  static unsigned bits(M m) { return m; }
  static M first_n(int n) { return static_cast<M>((1u << n) - 1u); }  // 0 < n < 16
  static M from_bits(unsigned b) { return static_cast<M>(b); }
  static F sel(M m, F a, F b) { return _mm512_mask_blend_ps(m, b, a); }
  static I cvtt(F a) { return _mm512_cvttps_epi32(a); }
  // table[index] in the lanes of m: the 32 entries around the first lane's index in two loads
  // and a permutation (a vector's pixels are a few beams apart), a gather for lanes beyond them.
  static F lookup(const float* table, I index, M m) {
    const int first = _mm_cvtsi128_si32(_mm512_castsi512_si128(_mm512_maskz_compress_epi32(m, index)));
    const int base = first - kKthPad;
    const I rel = _mm512_sub_epi32(index, _mm512_set1_epi32(base));
    const M inside = _mm512_mask_cmplt_epu32_mask(m, rel, _mm512_set1_epi32(2 * kKthPad));
    F t = _mm512_permutex2var_ps(_mm512_loadu_ps(table + base), rel, _mm512_loadu_ps(table + base + 16));
    if (inside != m) t = _mm512_mask_i32gather_ps(t, _kandn_mask16(inside, m), index, table, 4);
    return t;
  }
  static I zero_i() { return _mm512_setzero_si512(); }
  static I count(I c, M m) { return _mm512_mask_sub_epi32(c, m, c, _mm512_set1_epi32(-1)); }
  static int sum(I c) { return _mm512_reduce_add_epi32(c); }
  static void storeu(float* p, F a) { _mm512_storeu_ps(p, a); }
  static void storeu_i(int* p, I a) { _mm512_storeu_si512(p, a); }
  // In a register, then one store: the memory form of vcompressps is slow on some CPUs (Zen 4).
  static int compress(float* dst, M m, F a) {
    _mm512_storeu_ps(dst, _mm512_maskz_compress_ps(m, a));
    return __builtin_popcount(m);
  }
};

}  // namespace
}  // namespace fusion::project::internal

namespace fusion::project::internal {

void InterleaveXyzAvx512(const float* x, const float* y, const float* z, int n, float* out) {
  // Output vector k holds the floats 16 k .. 16 k + 15 of 16 triples: float f is component f % 3
  // of point f / 3. First x and y by index (z's slots left), then z into its slots.
  alignas(64) int first[3][16], second[3][16];
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < 16; ++j) {
      const int f = 16 * k + j, point = f / 3, comp = f % 3;
      first[k][j] = comp == 0 ? point : comp == 1 ? 16 + point : 0;
      second[k][j] = comp == 2 ? 16 + point : j;
    }
  __m512i i1[3], i2[3];
  for (int k = 0; k < 3; ++k) {
    i1[k] = _mm512_load_si512(first[k]);
    i2[k] = _mm512_load_si512(second[k]);
  }
  int i = 0;
  for (; i + 16 <= n; i += 16, out += 48) {
    const __m512 vx = _mm512_loadu_ps(x + i), vy = _mm512_loadu_ps(y + i), vz = _mm512_loadu_ps(z + i);
    for (int k = 0; k < 3; ++k)
      _mm512_storeu_ps(out + 16 * k, _mm512_permutex2var_ps(_mm512_permutex2var_ps(vx, i1[k], vy), i2[k], vz));
  }
  for (; i < n; ++i, out += 3) {
    out[0] = x[i];
    out[1] = y[i];
    out[2] = z[i];
  }
}

}  // namespace fusion::project::internal

// Defines ProjectRowAvx512 with V.
#define FUSION_PROJECT_ROW_KERNEL ProjectRowAvx512
#include "project/projection_kernel.inc"
