#pragma once
// Internal to the project module: the hand-vectorised row kernels of AccumulateDepthFrame
// (projection.cpp). projection_kernel.inc holds the kernel once, written over a small vector
// type; projection_avx512.cpp and projection_avx2.cpp compile it with their instruction set
// enabled (their own compile flags, see CMakeLists.txt), and projection.cpp calls them only on a
// CPU that has that set. Those two translation units include nothing but <cstdint> and the
// intrinsics: a header's inline function compiled there could be the copy the linker keeps for
// the whole program, and would then run AVX-512 instructions on any CPU.
//
// A kernel computes exactly what projection.cpp's portable ProjectRow + CandidateMasksPortable
// compute (same float operations in the same order, no FMA contraction), so every kernel gives
// bit-identical beams, counts and points (Projection.KernelsAgreeBitForBitWithAScalarReference).
#include <cstdint>

namespace fusion::project::internal {

/// The options and grid of a frame, as the kernels use them (float, as the portable path).
struct KernelConstants {
  // Grid: wrapped angle_min (rad), 1 / increment (1/rad), half the increment (rad), beam count,
  // and 2 pi (rad), all in float.
  float amin = 0, inv_inc = 0, half_inc = 0, fcount = 0, two_pi = 0;
  float rmin = 0, rmax = 0, hmin = 0, hmax = 0;  // range limits (m), height band (m)
  int edge_on = 0;                               // flying-pixel test on
  float jratio = 0, jmin = 0;                    // its threshold: max(jmin, jratio * z)
  float tx = 0, ty = 0, th = 0;                  // camera origin: laser x, y (m); base height (m)
  float tz = 0;                                  // camera origin: laser z (m)
  float T[12] = {};                              // KernelPoints' out frame from the laser: row-major [R | t]
};

/// The binned pixels of a row as points in the laser frame, in increasing column order: x[i],
/// y[i], z[i] for i < n (arrays of w + kKernelPadPx floats, owned by the caller; n is set).
struct KernelPoints {
  float* x = nullptr;
  float* y = nullptr;
  float* z = nullptr;
  int n = 0;
  // The same points mapped by KernelConstants::T, ((R0 x + R1 y) + R2 z) + t per component as
  // Eigen's T * p; nullptr: not wanted.
  float* out_x = nullptr;
  float* out_y = nullptr;
  float* out_z = nullptr;
};

/// One image row.
struct KernelRow {
  int w = 0;  // pixels
  // Rays per unit depth: component c (0 laser x, 1 laser y, 2 base_link height, 3 laser z) of
  // pixel u is b[c] + k[c] * a[c][u]; a[c] == nullptr for affine cameras, whose a[c][u] is u.
  // Component 3 is read only when points are wanted (KernelOutput::points).
  const float* a[4] = {nullptr, nullptr, nullptr, nullptr};
  float b[4] = {0, 0, 0, 0}, k[4] = {0, 0, 0, 0};
  // Depth in metres of this row and the rows above and below: pixel u at index u + 1, index 0
  // and w + 1 the replicated border pixels; readable (any value) up to index w + 1 + kKernelPadPx.
  const float* zc = nullptr;
  const float* zu = nullptr;
  const float* zd = nullptr;
  // The binning's candidate test: pixel u is a candidate when r2 < kth_r2[beam], its beam's k-th
  // nearest squared range (m^2) before the row; readable (any value) from index -kKthPad to
  // beams - 1 + kKthPad. nullptr: every binned pixel is a candidate.
  const float* kth_r2 = nullptr;
};

/// Readable floats before and after the beams of KernelRow::kth_r2 (the AVX-512 kernel reads
/// the 32 beams around a vector's first, see projection_avx512.cpp).
constexpr int kKthPad = 16;

/// Readable floats past index w + 1 of a depth row (the widest kernel's vector).
constexpr int kKernelPadPx = 16;

/// Pixel counts of a row (added to).
struct KernelCounts {
  std::int64_t valid = 0;       // depth within [range_min, range_max]
  std::int64_t not_flying = 0;  // of those, passing the flying-pixel test
  std::int64_t in_band = 0;     // of those, inside the height band
  std::int64_t kept = 0;        // of those, inside the grid: binned
};

/// What a kernel gives for a row (arrays owned by the caller).
struct KernelOutput {
  float* r2 = nullptr;        // per pixel (w + kKernelPadPx): squared planar range (m^2), set at candidates
  int* beam = nullptr;        // per pixel (w + kKernelPadPx): the beam, set at candidates
  int* candidates = nullptr;  // the candidates' columns, increasing (w)
  int* work = nullptr;        // the kernel's working memory (w + 2 * kKernelPadPx)
  KernelPoints* points = nullptr;  // nullptr: no points wanted
};

/// Returns the number of candidates.
int ProjectRowAvx512(const KernelConstants& k, const KernelRow& row, KernelCounts* counts,
                     const KernelOutput& out);
int ProjectRowAvx2(const KernelConstants& k, const KernelRow& row, KernelCounts* counts,
                   const KernelOutput& out);

/// out[3 i + c] = (x, y, z)[c][i] for i < n: a row's points (KernelPoints) as xyz triples.
void InterleaveXyzAvx512(const float* x, const float* y, const float* z, int n, float* out);

}  // namespace fusion::project::internal
