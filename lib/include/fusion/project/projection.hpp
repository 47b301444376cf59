#pragma once
// Depth images onto the LiDAR's scan plane: the paper's "LiDAR and depth camera data fusion"
// (p_laser = T_laser_cam * p_cam, then drop z) made robust the way pointcloud_to_laserscan and
// depthimage_to_laserscan users know it has to be (height band, range limits, angular binning),
// plus a flying-pixel / speckle filter for D435 depth, and fast.
//
// Frames: the camera's optical frame (z forward, x right, y down), the laser frame (its x-y plane
// is the scan plane, angles counter-clockwise from x), base_link (z up, on the floor). The height
// band is applied to z in base_link, so tilted cameras and a LiDAR above the floor are handled
// exactly: the floor never becomes an obstacle, a table top above the LiDAR plane does.
//
// Cost: CameraRays precomputes, once per camera, the ray R * K^-1 [u v 1]^T of every pixel with
// the distortion model undone (for distortion-free cameras the rays are affine in u and v and are
// generated per row instead of stored). A frame is then, row by row, a vectorised pass over the
// pixels with a few multiply-adds each (valid depth, flying pixels, height band), a branch-free
// arctangent only for the vectors of pixels that survive it, and a binning write only for the
// pixels that can enter their beam's k nearest; AVX-512 or AVX2 kernels where the CPU has them
// (picked at run time; ProjectionKernel), bit-identical to the portable path. ~0.33 ms per
// 848x480 frame with the filters on, 0.26 ms off, on this shared 2-core AVX-512 machine (see
// bench/README.md); no allocation after the first frame, no file I/O, safe to call from any
// thread on distinct accumulators.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "fusion/core/camera.hpp"
#include "fusion/core/types.hpp"

namespace fusion::project {

/// The angular grid of a planar scan (ROS LaserScan convention): beam i is the direction
/// angle_min + i * increment and collects the points whose planar angle lies within half an
/// increment of it. Angles in the laser frame, counter-clockwise from its x axis.
struct ScanGrid {
  double angle_min_rad = 0.0;        ///< direction of beam 0 (rad)
  double angle_increment_rad = 0.0;  ///< between consecutive beams (rad, > 0)
  int count = 0;                     ///< number of beams

  double Angle(int i) const { return angle_min_rad + angle_increment_rad * i; }
  /// Beam of a planar angle (any value; wrapped by 2 pi), or -1 outside the grid.
  int BeamOf(double angle_rad) const;
  /// Throws InputError naming the broken rule (count >= 1, increment > 0, span <= 2 pi).
  void Validate() const;
  /// The same beams (exact comparison: grids are copied from scans, never recomputed).
  bool operator==(const ScanGrid& o) const {
    return count == o.count && angle_min_rad == o.angle_min_rad && angle_increment_rad == o.angle_increment_rad;
  }
  bool operator!=(const ScanGrid& o) const { return !(*this == o); }
};

/// Options of ProjectDepthFrame / AccumulateDepthFrame.
struct ProjectionOptions {
  double min_height_m = 0.05;  ///< lowest point that is an obstacle: z in base_link (m)
  double max_height_m = 1.2;   ///< highest point that is an obstacle: z in base_link (m)
  double range_min_m = 0.2;    ///< nearest valid depth, along the camera's z (m; D435: 0.2)
  double range_max_m = 6.0;    ///< farthest valid depth, along the camera's z (m; D435 useful: 6)
  /// Speckle filter per beam: a beam reports the range of its min_support_px-th nearest point, so
  /// an obstacle needs at least this many pixels (of any camera) at or nearer than the reported
  /// range; isolated speckle nearer than the true surface is ignored. 1 = plain minimum (pixels).
  int min_support_px = 3;
  /// Flying-pixel / isolated-speckle test (depth-discontinuity test): a pixel is dropped when its
  /// depth differs from BOTH horizontal neighbours, or from BOTH vertical neighbours, by more
  /// than max(edge_jump_min_m, edge_jump_ratio * depth). Pixels between a foreground and a
  /// background (the D435's flying pixels) and single-pixel speckle fail it; true edges, where
  /// one neighbour agrees, and slanted surfaces up to ~89 deg of incidence pass. A missing
  /// neighbour (0 depth) disagrees; neighbours outside the image agree. 0 ratio disables the test.
  double edge_jump_ratio = 0.1;  ///< fraction of the pixel's depth (unitless, >= 0)
  double edge_jump_min_m = 0.05; ///< absolute floor of the jump threshold (m, >= 0)

  /// Throws InputError naming the broken rule.
  void Validate() const;
};

/// Precomputed per-pixel rays of one depth camera, expressed for the projection: for a pixel of
/// depth z (metres along the optical axis) the point is p_laser = z * ray_laser(u, v) +
/// t_laser_cam and its height is z * ray_height(u, v) + height_cam (z in base_link).
/// Build once per camera (and again when its calibration changes).
class CameraRays {
 public:
  CameraRays() = default;
  /// `camera`: intrinsics and distortion of the depth image; T_laser_cam, T_base_laser: extrinsics.
  /// Pixels whose ray cannot be undistorted (outside the model's valid region) never project.
  CameraRays(const CameraModel& camera, const Isometry3& T_laser_cam, const Isometry3& T_base_laser);

  int width() const { return width_; }
  int height() const { return height_; }
  /// True when rays are affine in (u, v) and generated per row instead of stored.
  bool affine() const { return affine_; }
  const Isometry3& T_laser_cam() const { return T_laser_cam_; }
  const Isometry3& T_base_laser() const { return T_base_laser_; }

  /// The rays of one image row: component c of the ray of pixel u (per unit depth) is
  /// b[c] + k[c] * a[c][u], c = 0..3 for laser-frame x, y, z and base_link height. Affine
  /// cameras share one array a = (0, 1, 2, ...) with a row base b and a column step k; table
  /// cameras point a at their stored row with b = 0, k = 1 (exact in float). A pixel without a
  /// ray has NaN components.
  struct RowRays {
    const float* a[4];
    float b[4];
    float k[4];
  };
  RowRays Row(int v) const;
  /// The planar angles (laser frame) of the rays of the image border, at infinite depth: the
  /// camera's field of view on the scan plane (rad; for a combined grid over several cameras).
  std::vector<double> BorderAnglesRad() const;
  /// Bound on the planar range (laser frame, m) of any point of depth <= depth_max_m: a scan
  /// written from this camera declares it as its range_max.
  double MaxPlanarRange(double depth_max_m) const;

  float tx() const { return tx_; }
  float ty() const { return ty_; }
  float tz() const { return tz_; }
  float th() const { return th_; }

 private:
  int width_ = 0, height_ = 0;
  bool affine_ = true;
  Isometry3 T_laser_cam_ = Isometry3::Identity();
  Isometry3 T_base_laser_ = Isometry3::Identity();
  float tx_ = 0, ty_ = 0, tz_ = 0, th_ = 0;  // camera origin: laser x, y, z; base_link height
  // Affine mode: ray(u, v) = c0 + u * cu + v * cv for each of the 4 components (x, y, z, h).
  float c0_[4] = {0, 0, 0, 0}, cu_[4] = {0, 0, 0, 0}, cv_[4] = {0, 0, 0, 0};
  std::vector<float> column_;  // affine mode: 0, 1, ..., width - 1
  // Table mode: row-major width * height floats per component.
  std::vector<float> x_, y_, z_, h_;
};

/// What happened to the pixels of the frames accumulated (counts of pixels).
struct ProjectionStats {
  std::int64_t pixels = 0;          ///< pixels visited
  std::int64_t valid_depth = 0;     ///< non-zero depth within [range_min, range_max]
  std::int64_t rejected_edge = 0;   ///< of those, dropped by the flying-pixel test
  std::int64_t rejected_height = 0; ///< of the rest, outside the height band
  std::int64_t outside_grid = 0;    ///< of the rest, at a planar angle outside the scan grid
  std::int64_t accepted = 0;        ///< binned into a beam
  void Add(const ProjectionStats& o);
};

/// Optional per-point outputs of a frame (metres), for points that were binned (depth valid, not
/// flying, inside the height band and the grid), in the order of their pixels. Appended to.
struct ProjectionPoints {
  Points3f* cloud_laser = nullptr;             ///< 3D points in the laser frame
  std::vector<Vec2f>* planar_laser = nullptr;  ///< the same points dropped onto the scan plane
  /// The same points mapped into another frame (e.g. the map) by T_out_laser, exactly as
  /// `T_out_laser * p` maps the cloud_laser point p (bit for bit): one pass over the frame.
  Points3f* cloud_out = nullptr;
  Eigen::Isometry3f T_out_laser = Eigen::Isometry3f::Identity();
};

/// Per-beam state across the frames of one scan instant (several cameras): the min_support_px
/// nearest squared planar ranges per beam. Reusable: Reset() between scans keeps the memory.
class ScanAccumulator {
 public:
  ScanAccumulator() = default;
  ScanAccumulator(const ScanGrid& grid, int min_support_px);
  void Reset();
  /// Empty on `grid` with `min_support_px`: reuses the memory when both are unchanged.
  void Reset(const ScanGrid& grid, int min_support_px);
  const ScanGrid& grid() const { return grid_; }
  int support() const { return k_; }
  /// Ranges per beam (planar distance from the laser origin, m); +inf where fewer than
  /// min_support_px points fell into the beam.
  std::vector<float> Ranges() const;
  void Ranges(std::vector<float>* ranges_m) const;
  /// Adds the frames accumulated into `other` (same grid and support, FUSION_CHECK): the result is
  /// exactly that of accumulating all their frames into this one (per beam, the min_support_px
  /// smallest of the union), so a frame projected once can serve every scan that uses it.
  void Merge(const ScanAccumulator& other);

  /// Internal: the k sorted squared ranges of beam i.
  float* beam(int i) { return &best_r2_[static_cast<size_t>(i) * k_]; }

 private:
  ScanGrid grid_;
  int k_ = 1;
  std::vector<float> best_r2_;
};

/// The implementations of AccumulateDepthFrame's per-row work. All give bit-identical beams, counts
/// and points (Projection.KernelsAgreeBitForBitWithAScalarReference); they differ in speed only.
enum class ProjectionKernel {
  kAuto,      ///< the fastest this CPU runs: kAvx512, else kAvx2, else kPortable
  kPortable,  ///< compiler-vectorised passes over a row (any CPU; on x86-64 GCC, cloned per ISA)
  kAvx2,      ///< one pass, 8 pixels at a time, stopping where no pixel is left (x86-64 AVX2)
  kAvx512,    ///< the same, 16 pixels at a time (x86-64 AVX-512F)
};
/// Whether `kernel` runs on this CPU (kAuto and kPortable always do).
bool ProjectionKernelAvailable(ProjectionKernel kernel);

/// Working memory of AccumulateDepthFrame, reused between calls (grown on first use).
struct ProjectionScratch {
  std::vector<float> depth_rows;  ///< three padded rows of depth in metres
  std::vector<float> x,
      y;                 ///< per pixel of a row: the point in the laser frame (m); kernels: the row's points
  std::vector<float> z;  ///< kernels: the row's points' laser z (m)
  std::vector<float> out_x, out_y, out_z;  ///< kernels: the row's points in ProjectionPoints' out frame (m)
  std::vector<std::int32_t>
      pre;  ///< per pixel of a row: valid, not flying, in the height band (kernels: their work)
  std::vector<float> r2;          ///< per pixel of a row: squared planar range, inf if dropped
  std::vector<int> beam;          ///< per pixel of a row: its beam
  std::vector<std::uint64_t> candidates;  ///< per pixel of a row, one bit: may enter its beam's k nearest
  std::vector<int> candidate_u;  ///< the columns of a row's pixels that may enter their beam's k nearest
  std::vector<float> kth_r2;     ///< per beam (padded): its k-th nearest squared range so far (m^2)
  /// Tests and benchmarks only: the implementation to run (FUSION_CHECK: available on this CPU).
  ProjectionKernel kernel = ProjectionKernel::kAuto;
};

/// Bins one depth frame into `acc`: the heart of the projection, usable on the robot without any
/// file I/O. `depth` must have the size of `rays` (FUSION_CHECK). Returns this frame's counts.
ProjectionStats AccumulateDepthFrame(const CameraRays& rays, const DepthImageView& depth,
                                     const ProjectionOptions& options, ScanAccumulator* acc,
                                     ProjectionScratch* scratch, const ProjectionPoints& points = {});

/// The result of projecting one frame on its own.
struct ProjectionResult {
  bool ok = false;                ///< false: not run
  std::vector<float> ranges_m;    ///< per beam of the grid; +inf = no obstacle in the band
  ProjectionStats stats;
  int beams_with_return = 0;
};

/// Convenience: one frame to one camera scan (allocates; use AccumulateDepthFrame in a loop).
ProjectionResult ProjectDepthFrame(const CameraRays& rays, const DepthImageView& depth,
                                   const ScanGrid& grid, const ProjectionOptions& options);

/// Every `stride_px`-th pixel (in u and v) whose depth is at least `range_min_m` and at most
/// `range_max_m` (+inf: no upper bound), deprojected and mapped by T_out_laser into another frame,
/// appended to `out`. A costmap's camera layer takes these as free-space evidence: the ray to a
/// measured pixel is free up to it, also where the depth is too far or too noisy to mark. Depth 0
/// (no measurement) and pixels without a ray give nothing. `depth` must have the size of `rays`.
void SampleDepthPoints(const CameraRays& rays, const DepthImageView& depth, int stride_px, double range_min_m,
                       double range_max_m, const Eigen::Isometry3f& T_out_laser, Points3f* out);

/// A grid of `increment_rad` beams (aligned to multiples of the increment) covering the planar
/// field of view of all cameras (their border rays at infinity, unioned around their circular
/// mean direction). Used when there is no laser scan to copy the grid from.
ScanGrid CombinedFovGrid(const std::vector<const CameraRays*>& cameras, double increment_rad);

/// Branch-free float atan2, |error| < 2e-7 rad (Abramowitz & Stegun 4.4.49 on the octant).
inline float FastAtan2(float y, float x) {
  // Written with fabs / min / max and selects only, so that loops over it vectorise.
  const float ax = std::fabs(x), ay = std::fabs(y);
  const float mx = std::max(ax, ay), mn = std::min(ax, ay);
  const float a = mn / std::max(mx, 1e-30f);
  const float s = a * a;
  float r = 0.0028662257f;
  r = r * s - 0.0161657367f;
  r = r * s + 0.0429096138f;
  r = r * s - 0.0752896400f;
  r = r * s + 0.1065626393f;
  r = r * s - 0.1420889944f;
  r = r * s + 0.1999355085f;
  r = r * s - 0.3333314528f;
  r = r * s * a + a;
  r = ay > ax ? 1.57079632679f - r : r;
  r = x < 0 ? 3.14159265359f - r : r;
  return y < 0 ? -r : r;
}

}  // namespace fusion::project
