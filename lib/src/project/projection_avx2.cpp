// The row kernel of AccumulateDepthFrame with AVX2, 8 pixels at a time (see
// projection_kernel.hpp). Compiled with -mavx2; called only where the CPU has it.
#include <immintrin.h>

#include <cstdint>

#include "project/projection_kernel.hpp"

namespace fusion::project::internal {
namespace {

// Per 8-lane mask, the indices of its set lanes in order, one byte each (V::compress).
struct CompressTable {
  std::uint64_t lanes[256];
};
constexpr CompressTable MakeCompressTable() {
  CompressTable t{};
  for (unsigned m = 0; m < 256; ++m) {
    int n = 0;
    for (unsigned lane = 0; lane < 8; ++lane)
      if ((m >> lane) & 1u) t.lanes[m] |= std::uint64_t{lane} << (8 * n++);
  }
  return t;
}
constexpr CompressTable kCompressTable = MakeCompressTable();

struct V {
  static constexpr int kInterleave = 8;
  static constexpr int N = 8;
  using F = __m256;
  using I = __m256i;
  using M = __m256;  // all bits of a lane set or clear
  static F set1(float x) { return _mm256_set1_ps(x); }
  static F load(const float* p) { return _mm256_loadu_ps(p); }
  static F load_first(const float* p, int n) {
    return _mm256_maskload_ps(p, _mm256_castps_si256(first_n(n)));
  }
  static F iota() { return _mm256_setr_ps(0, 1, 2, 3, 4, 5, 6, 7); }
  static F add(F a, F b) { return _mm256_add_ps(a, b); }
  static F sub(F a, F b) { return _mm256_sub_ps(a, b); }
  static F mul(F a, F b) { return _mm256_mul_ps(a, b); }
  static F div(F a, F b) { return _mm256_div_ps(a, b); }
  static F min(F a, F b) { return _mm256_min_ps(a, b); }
  static F max(F a, F b) { return _mm256_max_ps(a, b); }
  static F abs(F a) { return _mm256_and_ps(a, _mm256_castsi256_ps(_mm256_set1_epi32(INT32_MAX))); }
  static F neg(F a) { return _mm256_xor_ps(a, _mm256_castsi256_ps(_mm256_set1_epi32(INT32_MIN))); }
  static M lt(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_LT_OQ); }
  static M le(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_LE_OQ); }
  static M gt(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_GT_OQ); }
  static M ge(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_GE_OQ); }
  static M and_(M a, M b) { return _mm256_and_ps(a, b); }
  static M or_(M a, M b) { return _mm256_or_ps(a, b); }
  static M andnot(M a, M b) { return _mm256_andnot_ps(b, a); }  // a and not b
  static unsigned bits(M m) { return static_cast<unsigned>(_mm256_movemask_ps(m)); }
  static M first_n(int n) { return _mm256_cmp_ps(iota(), _mm256_set1_ps(static_cast<float>(n)), _CMP_LT_OQ); }
  static M from_bits(unsigned b) {
    const __m256i lane = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
    return _mm256_castsi256_ps(
        _mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32(static_cast<int>(b)), lane), lane));
  }
  static F sel(M m, F a, F b) { return _mm256_blendv_ps(b, a, m); }
  static I cvtt(F a) { return _mm256_cvttps_epi32(a); }
  static F lookup(const float* table, I index, M m) {
    return _mm256_mask_i32gather_ps(_mm256_set1_ps(0.0f), table, index, m, 4);
  }
  static I zero_i() { return _mm256_setzero_si256(); }
  static I count(I c, M m) { return _mm256_sub_epi32(c, _mm256_castps_si256(m)); }  // m's lanes are -1
  static int sum(I c) {
    const __m128i s4 = _mm_add_epi32(_mm256_castsi256_si128(c), _mm256_extracti128_si256(c, 1));
    const __m128i s2 = _mm_add_epi32(s4, _mm_shuffle_epi32(s4, _MM_SHUFFLE(1, 0, 3, 2)));
    return _mm_cvtsi128_si32(_mm_add_epi32(s2, _mm_shuffle_epi32(s2, _MM_SHUFFLE(2, 3, 0, 1))));
  }
  static void storeu(float* p, F a) { _mm256_storeu_ps(p, a); }
  static void storeu_i(int* p, I a) { _mm256_storeu_si256(reinterpret_cast<__m256i*>(p), a); }
  static int compress(float* dst, M m, F a) {
    const unsigned b = bits(m);
    const __m256i idx =
        _mm256_cvtepu8_epi32(_mm_cvtsi64_si128(static_cast<long long>(kCompressTable.lanes[b])));
    _mm256_storeu_ps(dst, _mm256_permutevar8x32_ps(a, idx));
    return __builtin_popcount(b);
  }
};

}  // namespace
}  // namespace fusion::project::internal

// Defines ProjectRowAvx2 with V.
#define FUSION_PROJECT_ROW_KERNEL ProjectRowAvx2
#include "project/projection_kernel.inc"
