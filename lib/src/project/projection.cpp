#include "fusion/project/projection.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

#include "fusion/core/error.hpp"
#include "project/projection_kernel.hpp"

namespace fusion::project {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
// The k-th nearest of a beam when every binned pixel is wanted (points output): no pixel is cut.
constexpr float kInfThreshold = kInf;
constexpr double kTwoPi = 2.0 * kPi;

std::string Num(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

// Offset of angle_min so that (angle - offset) lands in [-increment/2, 2 pi - increment/2).
double WrappedAngleMin(const ScanGrid& grid) { return WrapAngle(grid.angle_min_rad); }

}  // namespace

int ScanGrid::BeamOf(double angle_rad) const {
  double d = WrapAngle(angle_rad) - WrappedAngleMin(*this);
  if (d < -0.5 * angle_increment_rad) d += kTwoPi;
  const double f = std::floor(d / angle_increment_rad + 0.5);
  if (f < 0 || f >= count) return -1;
  return static_cast<int>(f);
}

void ScanGrid::Validate() const {
  if (count < 1) throw InputError("ScanGrid.count must be >= 1 (is " + Num(count) + ")");
  if (!(angle_increment_rad > 0.0) || !std::isfinite(angle_increment_rad))
    throw InputError("ScanGrid.angle_increment_rad must be > 0 (is " + Num(angle_increment_rad) + ")");
  if (!std::isfinite(angle_min_rad)) throw InputError("ScanGrid.angle_min_rad must be finite");
  if (angle_increment_rad * (count - 1) > kTwoPi + 1e-9)
    throw InputError("ScanGrid: count * angle_increment must not exceed 2 pi");
}

void ProjectionOptions::Validate() const {
  if (!std::isfinite(min_height_m) || !std::isfinite(max_height_m) || !(min_height_m < max_height_m))
    throw InputError("ProjectionOptions: min_height_m (" + Num(min_height_m) + ") must be below max_height_m (" +
                     Num(max_height_m) + ")");
  if (!(range_min_m >= 0.0) || !std::isfinite(range_max_m) || !(range_min_m < range_max_m))
    throw InputError("ProjectionOptions: need 0 <= range_min_m (" + Num(range_min_m) + ") < range_max_m (" +
                     Num(range_max_m) + ")");
  if (min_support_px < 1 || min_support_px > 64)
    throw InputError("ProjectionOptions.min_support_px must be in [1, 64] (is " + Num(min_support_px) + ")");
  if (!(edge_jump_ratio >= 0.0) || !std::isfinite(edge_jump_ratio))
    throw InputError("ProjectionOptions.edge_jump_ratio must be >= 0 (is " + Num(edge_jump_ratio) + ")");
  if (!(edge_jump_min_m >= 0.0) || !std::isfinite(edge_jump_min_m))
    throw InputError("ProjectionOptions.edge_jump_min_m must be >= 0 (is " + Num(edge_jump_min_m) + ")");
}

// ---------------------------------------------------------------------------------------------
// CameraRays

CameraRays::CameraRays(const CameraModel& camera, const Isometry3& T_laser_cam, const Isometry3& T_base_laser)
    : width_(camera.width), height_(camera.height), T_laser_cam_(T_laser_cam), T_base_laser_(T_base_laser) {
  FUSION_CHECK(camera.width > 0 && camera.height > 0, "CameraRays: camera without resolution");
  FUSION_CHECK(camera.fx > 0 && camera.fy > 0, "CameraRays: focal lengths must be positive");
  const Mat3 R_laser_cam = T_laser_cam.linear();
  const Vec3 t_laser_cam = T_laser_cam.translation();
  // Height of a laser-frame vector in base_link: the third row of R_base_laser.
  const Vec3 h_row = T_base_laser.linear().row(2).transpose();
  tx_ = static_cast<float>(t_laser_cam.x());
  ty_ = static_cast<float>(t_laser_cam.y());
  tz_ = static_cast<float>(t_laser_cam.z());
  th_ = static_cast<float>((T_base_laser * t_laser_cam).z());

  const bool distortion_free =
      camera.distortion == DistortionModel::kNone ||
      std::all_of(camera.coeffs.begin(), camera.coeffs.end(), [](double c) { return c == 0.0; });
  affine_ = distortion_free;
  if (affine_) {
    // ray = R * [(u - cx) / fx, (v - cy) / fy, 1]: affine in u and v.
    const Vec3 c0 = R_laser_cam * Vec3(-camera.cx / camera.fx, -camera.cy / camera.fy, 1.0);
    const Vec3 cu = R_laser_cam.col(0) / camera.fx;
    const Vec3 cv = R_laser_cam.col(1) / camera.fy;
    for (int i = 0; i < 3; ++i) {
      c0_[i] = static_cast<float>(c0[i]);
      cu_[i] = static_cast<float>(cu[i]);
      cv_[i] = static_cast<float>(cv[i]);
    }
    c0_[3] = static_cast<float>(h_row.dot(c0));
    cu_[3] = static_cast<float>(h_row.dot(cu));
    cv_[3] = static_cast<float>(h_row.dot(cv));
    column_.resize(static_cast<size_t>(width_));
    for (int u = 0; u < width_; ++u) column_[u] = static_cast<float>(u);
    return;
  }
  const size_t n = static_cast<size_t>(width_) * height_;
  x_.resize(n);
  y_.resize(n);
  z_.resize(n);
  h_.resize(n);
  for (int v = 0; v < height_; ++v) {
    for (int u = 0; u < width_; ++u) {
      const size_t i = static_cast<size_t>(v) * width_ + u;
      const auto ray_cam = camera.Ray(Vec2(u, v));
      if (!ray_cam) {
        x_[i] = y_[i] = z_[i] = h_[i] = kNaN;
        continue;
      }
      const Vec3 r = R_laser_cam * *ray_cam;
      x_[i] = static_cast<float>(r.x());
      y_[i] = static_cast<float>(r.y());
      z_[i] = static_cast<float>(r.z());
      h_[i] = static_cast<float>(h_row.dot(r));
    }
  }
}

CameraRays::RowRays CameraRays::Row(int v) const {
  RowRays r;
  if (!affine_) {
    const size_t o = static_cast<size_t>(v) * width_;
    const float* tables[4] = {x_.data(), y_.data(), z_.data(), h_.data()};
    for (int c = 0; c < 4; ++c) {
      r.a[c] = tables[c] + o;
      r.b[c] = 0.0f;
      r.k[c] = 1.0f;
    }
    return r;
  }
  for (int c = 0; c < 4; ++c) {
    r.a[c] = column_.data();
    r.b[c] = c0_[c] + cv_[c] * static_cast<float>(v);
    r.k[c] = cu_[c];
  }
  return r;
}

namespace {
// Calls fn(x, y) with the laser-frame ray (per unit depth) of every pixel of the image border.
template <typename Fn>
void ForEachBorderRay(const CameraRays& rays, Fn&& fn) {
  const int w = rays.width(), h = rays.height();
  for (int v = 0; v < h; ++v) {
    const CameraRays::RowRays r = rays.Row(v);
    auto at = [&](int u) { fn(r.b[0] + r.k[0] * r.a[0][u], r.b[1] + r.k[1] * r.a[1][u]); };
    if (v == 0 || v == h - 1) {
      for (int u = 0; u < w; ++u) at(u);
    } else {
      at(0);
      at(w - 1);
    }
  }
}
}  // namespace

std::vector<double> CameraRays::BorderAnglesRad() const {
  std::vector<double> angles;
  ForEachBorderRay(*this, [&](float x, float y) {
    if (std::isfinite(x) && std::hypot(x, y) >= 1e-6)
      angles.push_back(std::atan2(static_cast<double>(y), static_cast<double>(x)));
  });
  return angles;
}

double CameraRays::MaxPlanarRange(double depth_max_m) const {
  // |ray_xy| is the norm of a linear image of K^-1 [u v 1]: largest on the image border.
  double max_norm = 0.0;
  ForEachBorderRay(*this, [&](float x, float y) {
    if (std::isfinite(x)) max_norm = std::max(max_norm, std::hypot(double{x}, double{y}));
  });
  return depth_max_m * max_norm + std::hypot(double{tx_}, double{ty_});
}

// ---------------------------------------------------------------------------------------------
// Accumulation

namespace {

using internal::KernelConstants;

// Keeps the k nearest squared ranges of a beam, sorted ascending (b[k - 1] is the k-th).
inline void InsertNearest(float* b, int k, float r2) {
  if (!(r2 < b[k - 1])) return;
  int j = k - 1;
  while (j > 0 && b[j - 1] > r2) {
    b[j] = b[j - 1];
    --j;
  }
  b[j] = r2;
}

struct RowCounts {
  int valid = 0, edge = 0, height = 0, outside = 0;
};

// Pixels per block of the row kernel: stage 2 runs on the blocks where some pixel survived stage 1.
constexpr int kBlockPx = 16;

// Per-row working arrays of ProjectRow (each of the row's width).
struct RowBuffers {
  float* x;                // stage 1: laser-frame x of the point (m)
  float* y;                // stage 1: laser-frame y (m)
  std::int32_t* pre;       // stage 1: valid, not flying, inside the height band (0 / 1)
  float* r2;               // stage 2: squared planar range (m^2), +inf if dropped
  int* beam;               // stage 2: beam (0 if outside the grid)
};

// Whether some flag of [begin, end) is set; a block of kBlockPx flags as eight 64-bit words.
inline bool AnyNonZero(const std::int32_t* flags, int begin, int end) {
  if (end - begin == kBlockPx) {
    std::uint64_t words[kBlockPx / 2];
    std::memcpy(words, flags + begin, sizeof(words));
    std::uint64_t any = 0;
    for (std::uint64_t word : words) any |= word;
    return any != 0;
  }
  return std::any_of(flags + begin, flags + end, [](std::int32_t f) { return f != 0; });
}

// One row in two vectorised stages. Stage 1 (cheap, every pixel): validity, the flying-pixel
// test, the point on the scan plane and its height. Stage 2 (the arctangent and the beam, ~2/3
// of the arithmetic) only on the blocks of kBlockPx pixels where some pixel survived stage 1:
// about half the pixels of a frame are floor, ceiling or invalid, in whole stretches of rows.
// The arithmetic of every pixel that reaches stage 2 is unchanged, so the result does not depend
// on the blocking.
// Written for the auto-vectoriser: restrict pointers, masks combined with & (no short-circuit),
// selects instead of branches (this file is compiled with -fno-trapping-math, which lets GCC
// if-convert the selects; it changes no result). Cloned for AVX-512 / AVX2 / baseline x86-64
// and picked at load time; -ffp-contract=off keeps every clone bit-identical (no FMA contraction).
// zc/zu/zd: this row and the rows above and below, padded by one pixel each side.
// The clones not under ThreadSanitizer / AddressSanitizer: the load-time resolvers of GCC's clones
// run before the sanitizer runtime is set up, and crash (instrumented code in the resolver).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_THREAD__) && !defined(__SANITIZE_ADDRESS__)
__attribute__((target_clones("avx512f", "avx2", "default")))
#endif
void ProjectRow(const KernelConstants& k, const CameraRays::RowRays& rays, int w, const float* __restrict zc,
                const float* __restrict zu, const float* __restrict zd, const RowBuffers& out,
                RowCounts* counts) {
  float* __restrict xs = out.x;
  float* __restrict ys = out.y;
  std::int32_t* __restrict pre = out.pre;
  float* __restrict r2_out = out.r2;
  int* __restrict beam_out = out.beam;
  {
    const float* __restrict ax = rays.a[0];
    const float* __restrict ay = rays.a[1];
    const float* __restrict ah = rays.a[3];
    const float bx = rays.b[0], by = rays.b[1], bh = rays.b[3];
    const float kx = rays.k[0], ky = rays.k[1], kh = rays.k[3];
    const float rmin = k.rmin, rmax = k.rmax, hmin = k.hmin, hmax = k.hmax;
    const bool edge_on = k.edge_on != 0;
    const float jratio = k.jratio, jmin = k.jmin, tx = k.tx, ty = k.ty, th = k.th;
    int c_valid = 0, c_edge = 0, c_height = 0;
    for (int u = 0; u < w; ++u) {
      const float z = zc[u + 1];
      const float thr = std::max(jmin, jratio * z);
      const bool valid = (z > 0.0f) & (z >= rmin) & (z <= rmax);
      const bool fly_h = (std::fabs(z - zc[u]) > thr) & (std::fabs(z - zc[u + 2]) > thr);
      const bool fly_v = (std::fabs(z - zu[u + 1]) > thr) & (std::fabs(z - zd[u + 1]) > thr);
      const bool fly = edge_on & (fly_h | fly_v);
      xs[u] = z * (bx + kx * ax[u]) + tx;
      ys[u] = z * (by + ky * ay[u]) + ty;
      const float hb = z * (bh + kh * ah[u]) + th;
      const bool band = (hb >= hmin) & (hb <= hmax);  // false for NaN rays
      pre[u] = valid & !fly & band;
      c_valid += valid;
      c_edge += valid & fly;
      c_height += valid & !fly & !band;
    }
    counts->valid = c_valid;
    counts->edge = c_edge;
    counts->height = c_height;
  }

  const float amin = k.amin, inv_inc = k.inv_inc, half_inc = k.half_inc, fcount = k.fcount;
  const float two_pi = k.two_pi;
  int c_outside = 0;
  auto any_pre = [&](int b) { return AnyNonZero(pre, b * kBlockPx, std::min(w, (b + 1) * kBlockPx)); };
  const int n_blocks = (w + kBlockPx - 1) / kBlockPx;
  for (int b = 0; b < n_blocks;) {
    const int b0 = b;
    const bool on = any_pre(b);
    while (b < n_blocks && any_pre(b) == on) ++b;
    const int u_begin = b0 * kBlockPx, u_end = std::min(w, b * kBlockPx);
    if (!on) {  // what stage 2 gives pixels that did not survive stage 1
      std::fill(r2_out + u_begin, r2_out + u_end, kInf);
      std::fill(beam_out + u_begin, beam_out + u_end, 0);
      continue;
    }
    for (int u = u_begin; u < u_end; ++u) {
      const float x = xs[u], y = ys[u];
      float d = FastAtan2(y, x) - amin;
      d = d < -half_inc ? d + two_pi : d;
      const float f = d * inv_inc + 0.5f;
      const bool in_grid = (f >= 0.0f) & (f < fcount);
      const bool p = pre[u] != 0;
      const bool keep = p & in_grid;
      const float r2 = keep ? x * x + y * y : kInf;
      const int beam = in_grid ? static_cast<int>(f) : 0;
      r2_out[u] = r2;
      beam_out[u] = beam;
      c_outside += p & !in_grid;
    }
  }
  counts->outside = c_outside;
}

// A row of depth pixels to metres, padded by one pixel each side (cloned as ProjectRow).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(__SANITIZE_THREAD__) && !defined(__SANITIZE_ADDRESS__)
__attribute__((target_clones("avx512f", "avx2", "default")))
#endif
void LoadDepthRow(const std::uint16_t* __restrict src, int w, float scale, float* __restrict dst) {
  for (int u = 0; u < w; ++u) dst[u + 1] = static_cast<float>(src[u]) * scale;
  dst[0] = dst[1];  // outside the image: agrees with the pixel (never a flying-pixel vote)
  dst[w + 1] = dst[w];
}

// The binning's own test, for a whole row at once: bit u % 64 of masks[u / 64] is set when
// r2[u] < kth_r2[beam[u] * kth_stride], the beam's k-th nearest squared range before the row.
// It only decreases while a frame is binned, so a pixel without its bit would never enter the k
// nearest later in the row either: the binning visits only the (rare) candidates, and its result
// is that of testing every pixel. kth_stride 0 with kth_r2 -> +inf: every binned pixel.
void CandidateMasksPortable(const float* r2, const int* beam, const float* kth_r2, int kth_stride, int w,
                            std::uint64_t* masks) {
  for (int m = 0; m * 64 < w; ++m) {
    std::uint64_t bits = 0;
    for (int u = m * 64, end = std::min(w, u + 64); u < end; ++u)
      bits |= std::uint64_t{r2[u] < kth_r2[beam[u] * kth_stride]} << (u - m * 64);
    masks[m] = bits;
  }
}

}  // namespace

void ProjectionStats::Add(const ProjectionStats& o) {
  pixels += o.pixels;
  valid_depth += o.valid_depth;
  rejected_edge += o.rejected_edge;
  rejected_height += o.rejected_height;
  outside_grid += o.outside_grid;
  accepted += o.accepted;
}

ScanAccumulator::ScanAccumulator(const ScanGrid& grid, int min_support_px) : grid_(grid), k_(min_support_px) {
  grid_.Validate();
  FUSION_CHECK(k_ >= 1, "ScanAccumulator: support must be >= 1");
  best_r2_.assign(static_cast<size_t>(grid_.count) * k_, kInf);
}

void ScanAccumulator::Reset() { std::fill(best_r2_.begin(), best_r2_.end(), kInf); }

void ScanAccumulator::Reset(const ScanGrid& grid, int min_support_px) {
  if (grid == grid_ && min_support_px == k_ && !best_r2_.empty())
    Reset();
  else
    *this = ScanAccumulator(grid, min_support_px);
}

void ScanAccumulator::Ranges(std::vector<float>* ranges_m) const {
  ranges_m->resize(static_cast<size_t>(grid_.count));
  for (int i = 0; i < grid_.count; ++i) {
    const float r2 = best_r2_[static_cast<size_t>(i) * k_ + (k_ - 1)];
    (*ranges_m)[i] = r2 < kInf ? std::sqrt(r2) : kInf;
  }
}

void ScanAccumulator::Merge(const ScanAccumulator& other) {
  FUSION_CHECK(other.k_ == k_ && other.grid_ == grid_, "ScanAccumulator::Merge: different grid or support");
  const float* b = other.best_r2_.data();
  float* a = best_r2_.data();
  const size_t beams = static_cast<size_t>(grid_.count);
  if (k_ == 1) {
    for (size_t i = 0; i < beams; ++i) a[i] = std::min(a[i], b[i]);
    return;
  }
  float merged[64];
  FUSION_CHECK(k_ <= 64, "ScanAccumulator::Merge: support above 64");
  for (size_t i = 0; i < beams; ++i, a += k_, b += k_) {
    if (!(b[0] < a[k_ - 1])) continue;  // nothing of `other` is among the k nearest
    int ia = 0, ib = 0;
    for (int j = 0; j < k_; ++j) merged[j] = b[ib] < a[ia] ? b[ib++] : a[ia++];
    std::copy(merged, merged + k_, a);
  }
}

std::vector<float> ScanAccumulator::Ranges() const {
  std::vector<float> r;
  Ranges(&r);
  return r;
}

namespace {

// The row implementation a call runs (ProjectionKernel without kAuto).
enum class RowPath { kPortable, kAvx2, kAvx512 };

#if FUSION_PROJECT_X86_KERNELS
bool CpuHasAvx512() { return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("popcnt"); }
bool CpuHasAvx2() { return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("popcnt"); }
#else
bool CpuHasAvx512() { return false; }
bool CpuHasAvx2() { return false; }
#endif

RowPath ChooseRowPath(ProjectionKernel kernel) {
  FUSION_CHECK(ProjectionKernelAvailable(kernel),
               "AccumulateDepthFrame: the requested kernel does not run here");
  switch (kernel) {
    case ProjectionKernel::kPortable:
      return RowPath::kPortable;
    case ProjectionKernel::kAvx2:
      return RowPath::kAvx2;
    case ProjectionKernel::kAvx512:
      return RowPath::kAvx512;
    case ProjectionKernel::kAuto:
      break;
  }
  return CpuHasAvx512() ? RowPath::kAvx512 : CpuHasAvx2() ? RowPath::kAvx2 : RowPath::kPortable;
}

}  // namespace

bool ProjectionKernelAvailable(ProjectionKernel kernel) {
  switch (kernel) {
    case ProjectionKernel::kAvx512:
      return CpuHasAvx512();
    case ProjectionKernel::kAvx2:
      return CpuHasAvx2();
    case ProjectionKernel::kAuto:
    case ProjectionKernel::kPortable:
      return true;
  }
  return false;
}

ProjectionStats AccumulateDepthFrame(const CameraRays& rays, const DepthImageView& depth,
                                     const ProjectionOptions& options, ScanAccumulator* acc,
                                     ProjectionScratch* scratch, const ProjectionPoints& points) {
  FUSION_CHECK(acc != nullptr && scratch != nullptr, "AccumulateDepthFrame: null accumulator or scratch");
  FUSION_CHECK(depth.data != nullptr, "AccumulateDepthFrame: empty depth view");
  FUSION_CHECK(depth.width == rays.width() && depth.height == rays.height(),
               "AccumulateDepthFrame: depth image " + std::to_string(depth.width) + "x" +
                   std::to_string(depth.height) + " does not match the camera's " + std::to_string(rays.width()) +
                   "x" + std::to_string(rays.height()));
  FUSION_CHECK(depth.stride >= depth.width, "AccumulateDepthFrame: stride below width");
  FUSION_CHECK(acc->support() == options.min_support_px,
               "AccumulateDepthFrame: accumulator support differs from options.min_support_px");
  const RowPath path = ChooseRowPath(scratch->kernel);
  const int w = depth.width, hgt = depth.height;
  // Depth rows padded by one pixel each side, and readable kKernelPadPx further (the kernels'
  // last vector of a row; those lanes are masked).
  const size_t wp = static_cast<size_t>(w) + 2 + internal::kKernelPadPx;
  scratch->depth_rows.resize(3 * wp);
  const size_t row_px = static_cast<size_t>(w);
  scratch->r2.resize(row_px + internal::kKernelPadPx);
  scratch->beam.resize(row_px + internal::kKernelPadPx);
  scratch->candidate_u.resize(row_px);
  const bool want_laser_points = points.cloud_laser != nullptr || points.planar_laser != nullptr;
  const bool want_points = want_laser_points || points.cloud_out != nullptr;
  if (path == RowPath::kPortable) {
    scratch->x.resize(row_px);
    scratch->y.resize(row_px);
    scratch->pre.resize(row_px);
    scratch->candidates.resize((row_px + 63) / 64);
  } else {
    scratch->pre.resize(row_px + 2 * internal::kKernelPadPx);
    if (want_laser_points) {
      scratch->x.resize(row_px + internal::kKernelPadPx);
      scratch->y.resize(row_px + internal::kKernelPadPx);
      scratch->z.resize(row_px + internal::kKernelPadPx);
    }
    if (points.cloud_out != nullptr) {
      scratch->out_x.resize(row_px + internal::kKernelPadPx);
      scratch->out_y.resize(row_px + internal::kKernelPadPx);
      scratch->out_z.resize(row_px + internal::kKernelPadPx);
    }
  }
  // Each beam's k-th nearest so far, contiguous (the accumulator keeps k per beam), padded for
  // the kernels' reads around a beam.
  const int k = acc->support();
  const ScanGrid& grid = acc->grid();
  scratch->kth_r2.assign(static_cast<size_t>(grid.count) + 2 * internal::kKthPad, kInf);
  float* const kth = scratch->kth_r2.data() + internal::kKthPad;
  for (int i = 0; i < grid.count; ++i) kth[i] = acc->beam(i)[k - 1];
  float* ring[3] = {scratch->depth_rows.data(), scratch->depth_rows.data() + wp, scratch->depth_rows.data() + 2 * wp};
  const RowBuffers bufs{scratch->x.data(),  scratch->y.data(),    scratch->pre.data(),
                        scratch->r2.data(), scratch->beam.data()};
  int* const candidates = scratch->candidate_u.data();

  const float scale = static_cast<float>(depth.depth_scale);
  auto load_row = [&](int v, float* dst) {
    LoadDepthRow(depth.data + static_cast<size_t>(v) * depth.stride, w, scale, dst);
  };

  KernelConstants k_row;
  k_row.amin = static_cast<float>(WrappedAngleMin(grid));
  k_row.inv_inc = static_cast<float>(1.0 / grid.angle_increment_rad);
  k_row.half_inc = static_cast<float>(0.5 * grid.angle_increment_rad);
  k_row.fcount = static_cast<float>(grid.count);
  k_row.two_pi = static_cast<float>(kTwoPi);
  k_row.rmin = static_cast<float>(options.range_min_m);
  k_row.rmax = static_cast<float>(options.range_max_m);
  k_row.hmin = static_cast<float>(options.min_height_m);
  k_row.hmax = static_cast<float>(options.max_height_m);
  k_row.edge_on = options.edge_jump_ratio > 0.0;
  k_row.jratio = static_cast<float>(options.edge_jump_ratio);
  k_row.jmin = static_cast<float>(options.edge_jump_min_m);
  k_row.tx = rays.tx();
  k_row.ty = rays.ty();
  k_row.th = rays.th();
  k_row.tz = rays.tz();
  const float tx = rays.tx(), ty = rays.ty(), tz = rays.tz();
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) k_row.T[4 * r + c] = points.T_out_laser.matrix()(r, c);
  internal::KernelPoints kernel_points;
  if (want_laser_points) {
    kernel_points.x = scratch->x.data();
    kernel_points.y = scratch->y.data();
    kernel_points.z = scratch->z.data();
  }
  if (points.cloud_out != nullptr) {
    kernel_points.out_x = scratch->out_x.data();
    kernel_points.out_y = scratch->out_y.data();
    kernel_points.out_z = scratch->out_z.data();
  }
  internal::KernelOutput kernel_out{scratch->r2.data(), scratch->beam.data(), candidates, scratch->pre.data(),
                                    want_points ? &kernel_points : nullptr};

  ProjectionStats stats;
  stats.pixels = static_cast<std::int64_t>(w) * hgt;
  std::int64_t n_valid = 0, n_edge = 0, n_height = 0, n_outside = 0;
  internal::KernelCounts kernel_counts;

  load_row(0, ring[1]);
  if (hgt > 1) load_row(1, ring[2]);
  for (int v = 0; v < hgt; ++v) {
    // ring[0] = row above (or this row at the top), ring[1] = this row, ring[2] = row below.
    const float* zu = v > 0 ? ring[0] : ring[1];
    const float* zc = ring[1];
    const float* zd = v + 1 < hgt ? ring[2] : ring[1];
    const CameraRays::RowRays row_rays = rays.Row(v);

    // The row's candidates for the binning: pixels binned (valid, not flying, in the height band
    // and the grid) and nearer than their beam's k-th nearest before the row. That only decreases
    // while a frame is binned, so a pixel left out would never enter the k nearest later in the
    // row either: the binning visits the (rare) candidates, with the result of testing every pixel.
    float* const best = acc->beam(0);
    int n_candidates = 0;
    if (path == RowPath::kPortable) {
      // Two compiler-vectorised passes (ProjectRow), then the candidate test.
      RowCounts counts;
      ProjectRow(k_row, row_rays, w, zc, zu, zd, bufs, &counts);
      n_valid += counts.valid;
      n_edge += counts.edge;
      n_height += counts.height;
      n_outside += counts.outside;
      std::uint64_t* masks = scratch->candidates.data();
      CandidateMasksPortable(bufs.r2, bufs.beam, want_points ? &kInfThreshold : kth, want_points ? 0 : 1, w,
                             masks);
      for (int m = 0; m * 64 < w; ++m) {
        for (std::uint64_t bits = masks[m]; bits != 0; bits &= bits - 1)
          candidates[n_candidates++] = m * 64 + __builtin_ctzll(bits);
      }
    } else {
      // One hand-vectorised pass that stops, vector by vector, where no pixel is left.
      internal::KernelRow row;
      row.w = w;
      const int components[4] = {0, 1, 3, 2};  // laser x, y; base_link height; laser z
      for (int c = 0; c < 4; ++c) {
        row.a[c] = rays.affine() ? nullptr : row_rays.a[components[c]];
        row.b[c] = row_rays.b[components[c]];
        row.k[c] = row_rays.k[components[c]];
      }
      row.zc = zc;
      row.zu = zu;
      row.zd = zd;
      row.kth_r2 = kth;
      n_candidates = path == RowPath::kAvx512
                         ? internal::ProjectRowAvx512(k_row, row, &kernel_counts, kernel_out)
                         : internal::ProjectRowAvx2(k_row, row, &kernel_counts, kernel_out);
      if (want_points) {
        // The kernel made the row's points (every binned pixel, in column order).
        const int n = kernel_points.n;
        const float *px = kernel_points.x, *py = kernel_points.y, *pz = kernel_points.z;
        auto append = [n, path](const float* x, const float* y, const float* z, Points3f* cloud) {
          const size_t at = cloud->size();
          cloud->resize(at + static_cast<size_t>(n));
          float* out = (*cloud)[at].data();
          if (path == RowPath::kAvx512) return internal::InterleaveXyzAvx512(x, y, z, n, out);
          for (int i = 0; i < n; ++i) {
            out[3 * i] = x[i];
            out[3 * i + 1] = y[i];
            out[3 * i + 2] = z[i];
          }
        };
        if (n > 0 && points.cloud_laser) append(px, py, pz, points.cloud_laser);
        if (n > 0 && points.cloud_out)
          append(kernel_points.out_x, kernel_points.out_y, kernel_points.out_z, points.cloud_out);
        if (points.planar_laser) {
          std::vector<Vec2f>& planar = *points.planar_laser;
          const size_t at = planar.size();
          planar.resize(at + static_cast<size_t>(n));
          for (int i = 0; i < n; ++i) planar[at + i] = Vec2f(px[i], py[i]);
        }
      }
    }
    const bool points_here = want_points && path == RowPath::kPortable;

    // The binning write (k nearest per beam, sorted) of the candidates.
    for (int i = 0; i < n_candidates; ++i) {
      const int u = candidates[i];
      const float r2 = bufs.r2[u];
      const int beam = bufs.beam[u];
      float* b = best + static_cast<size_t>(beam) * k;
      if (k == 1)
        b[0] = std::min(b[0], r2);
      else
        InsertNearest(b, k, r2);
      kth[beam] = b[k - 1];
      if (points_here) {
        const float z = zc[u + 1];
        float ray[4];
        for (int c = 0; c < 4; ++c) ray[c] = row_rays.b[c] + row_rays.k[c] * row_rays.a[c][u];
        const float x = z * ray[0] + tx, y = z * ray[1] + ty;
        const Vec3f p(x, y, z * ray[2] + tz);
        if (points.cloud_laser) points.cloud_laser->push_back(p);
        if (points.planar_laser) points.planar_laser->emplace_back(x, y);
        if (points.cloud_out) points.cloud_out->push_back(points.T_out_laser * p);
      }
    }

    // Rotate the ring: the row below becomes this row.
    std::rotate(ring, ring + 1, ring + 3);
    if (v + 2 < hgt) load_row(v + 2, ring[2]);
  }
  if (path != RowPath::kPortable) {
    n_valid = kernel_counts.valid;
    n_edge = kernel_counts.valid - kernel_counts.not_flying;
    n_height = kernel_counts.not_flying - kernel_counts.in_band;
    n_outside = kernel_counts.in_band - kernel_counts.kept;
  }
  stats.valid_depth = n_valid;
  stats.rejected_edge = n_edge;
  stats.rejected_height = n_height;
  stats.outside_grid = n_outside;
  stats.accepted = n_valid - n_edge - n_height - n_outside;
  return stats;
}

ProjectionResult ProjectDepthFrame(const CameraRays& rays, const DepthImageView& depth, const ScanGrid& grid,
                                   const ProjectionOptions& options) {
  options.Validate();
  ScanAccumulator acc(grid, options.min_support_px);
  ProjectionScratch scratch;
  ProjectionResult result;
  result.stats = AccumulateDepthFrame(rays, depth, options, &acc, &scratch);
  acc.Ranges(&result.ranges_m);
  result.beams_with_return = static_cast<int>(
      std::count_if(result.ranges_m.begin(), result.ranges_m.end(), [](float r) { return std::isfinite(r); }));
  result.ok = true;
  return result;
}

void SampleDepthPoints(const CameraRays& rays, const DepthImageView& depth, int stride_px, double range_min_m,
                       double range_max_m, const Eigen::Isometry3f& T_out_laser, Points3f* out) {
  FUSION_CHECK(depth.width == rays.width() && depth.height == rays.height(), "depth frame and rays differ in size");
  FUSION_CHECK(stride_px >= 1, "stride must be >= 1 pixel");
  const float zmin = static_cast<float>(range_min_m), zmax = static_cast<float>(range_max_m);
  const float tx = rays.tx(), ty = rays.ty(), tz = rays.tz();
  for (int v = 0; v < depth.height; v += stride_px) {
    const CameraRays::RowRays r = rays.Row(v);
    for (int u = 0; u < depth.width; u += stride_px) {
      const float z = static_cast<float>(depth.at(u, v) * depth.depth_scale);
      if (!(z >= zmin && z <= zmax)) continue;
      const Vec3f ray(r.b[0] + r.k[0] * r.a[0][u], r.b[1] + r.k[1] * r.a[1][u], r.b[2] + r.k[2] * r.a[2][u]);
      if (!ray.allFinite()) continue;  // a pixel without a ray
      out->push_back(T_out_laser * Vec3f(z * ray.x() + tx, z * ray.y() + ty, z * ray.z() + tz));
    }
  }
}

ScanGrid CombinedFovGrid(const std::vector<const CameraRays*>& cameras, double increment_rad) {
  FUSION_CHECK(increment_rad > 0.0, "CombinedFovGrid: increment must be > 0");
  std::vector<double> angles;
  for (const CameraRays* c : cameras) {
    FUSION_CHECK(c != nullptr, "CombinedFovGrid: null camera");
    const auto a = c->BorderAnglesRad();
    angles.insert(angles.end(), a.begin(), a.end());
  }
  if (angles.empty()) throw UnsolvableError("no camera ray reaches the scan plane: cannot build a scan grid");
  double sx = 0.0, sy = 0.0;
  for (double a : angles) {
    sx += std::cos(a);
    sy += std::sin(a);
  }
  const double mean = std::atan2(sy, sx);
  double lo = 0.0, hi = 0.0;
  for (double a : angles) {
    const double rel = WrapAngle(a - mean);
    lo = std::min(lo, rel);
    hi = std::max(hi, rel);
  }
  ScanGrid grid;
  grid.angle_increment_rad = increment_rad;
  grid.angle_min_rad = increment_rad * std::floor((mean + lo) / increment_rad);
  const int max_count = static_cast<int>(std::floor(kTwoPi / increment_rad));
  grid.count = std::min(max_count, static_cast<int>(std::ceil((mean + hi - grid.angle_min_rad) / increment_rad)) + 1);
  return grid;
}

}  // namespace fusion::project
