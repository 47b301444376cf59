#include "scalar_reference.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace fusion::test {

ReferenceScan ReferenceProjection(const std::vector<ReferenceFrame>& frames, const project::ScanGrid& grid,
                                  const project::ProjectionOptions& o) {
  const float inf = std::numeric_limits<float>::infinity();
  // The grid and the options in float, as the library uses them.
  const float amin = static_cast<float>(WrapAngle(grid.angle_min_rad));
  const float inv_inc = static_cast<float>(1.0 / grid.angle_increment_rad);
  const float half_inc = static_cast<float>(0.5 * grid.angle_increment_rad);
  const float two_pi = static_cast<float>(2.0 * kPi);
  const float rmin = static_cast<float>(o.range_min_m), rmax = static_cast<float>(o.range_max_m);
  const float hmin = static_cast<float>(o.min_height_m), hmax = static_cast<float>(o.max_height_m);
  const float jratio = static_cast<float>(o.edge_jump_ratio), jmin = static_cast<float>(o.edge_jump_min_m);
  std::vector<std::vector<float>> r2_per_beam(static_cast<size_t>(grid.count));
  ReferenceScan out;
  for (const ReferenceFrame& frame : frames) {
    const project::CameraRays& rays = *frame.rays;
    const DepthImageView& depth = frame.depth;
    const float scale = static_cast<float>(depth.depth_scale);
    auto z_at = [&](int u, int v) { return static_cast<float>(depth.at(u, v)) * scale; };
    for (int v = 0; v < depth.height; ++v) {
      const project::CameraRays::RowRays row = rays.Row(v);
      for (int u = 0; u < depth.width; ++u) {
        ++out.stats.pixels;
        const float z = z_at(u, v);
        if (!(z > 0.0f && z >= rmin && z <= rmax)) continue;
        ++out.stats.valid_depth;
        // Neighbours outside the image agree with the pixel.
        const float left = u > 0 ? z_at(u - 1, v) : z, right = u + 1 < depth.width ? z_at(u + 1, v) : z;
        const float up = v > 0 ? z_at(u, v - 1) : z, down = v + 1 < depth.height ? z_at(u, v + 1) : z;
        const float thr = std::max(jmin, jratio * z);
        auto jumps = [&](float n) { return std::fabs(z - n) > thr; };
        const bool flying =
            o.edge_jump_ratio > 0.0 && ((jumps(left) && jumps(right)) || (jumps(up) && jumps(down)));
        if (flying) {
          ++out.stats.rejected_edge;
          continue;
        }
        float ray[4];
        for (int c = 0; c < 4; ++c) ray[c] = row.b[c] + row.k[c] * row.a[c][u];
        const float h = z * ray[3] + rays.th();
        if (!(h >= hmin && h <= hmax)) {
          ++out.stats.rejected_height;
          continue;
        }
        const float x = z * ray[0] + rays.tx(), y = z * ray[1] + rays.ty();
        float d = project::FastAtan2(y, x) - amin;
        if (d < -half_inc) d += two_pi;
        const float f = d * inv_inc + 0.5f;
        if (!(f >= 0.0f && f < static_cast<float>(grid.count))) {
          ++out.stats.outside_grid;
          continue;
        }
        ++out.stats.accepted;
        r2_per_beam[static_cast<size_t>(f)].push_back(x * x + y * y);
        out.cloud_laser.emplace_back(x, y, z * ray[2] + rays.tz());
      }
    }
  }
  const size_t k = static_cast<size_t>(o.min_support_px);
  for (auto& r2 : r2_per_beam) {
    std::sort(r2.begin(), r2.end());
    out.ranges_m.push_back(r2.size() >= k ? std::sqrt(r2[k - 1]) : inf);
  }
  return out;
}

namespace {

const char* Name(project::ProjectionKernel kernel) {
  switch (kernel) {
    case project::ProjectionKernel::kPortable:
      return "portable";
    case project::ProjectionKernel::kAvx2:
      return "avx2";
    case project::ProjectionKernel::kAvx512:
      return "avx512";
    case project::ProjectionKernel::kAuto:
      break;
  }
  return "auto";
}

}  // namespace

namespace {

// One kernel over the frames against the reference (gtest expectations; void for ASSERT_*).
// Which point outputs a run asks for.
enum class PointsWanted { kNone, kLaser, kOutFrame, kAll };

const char* Name(PointsWanted p) {
  switch (p) {
    case PointsWanted::kNone:
      return "no points";
    case PointsWanted::kLaser:
      return "laser cloud";
    case PointsWanted::kOutFrame:
      return "map-frame cloud only";
    case PointsWanted::kAll:
      return "laser, planar and map-frame clouds";
  }
  return "?";
}

void ExpectKernelMatches(project::ProjectionKernel kernel, PointsWanted wanted,
                         const std::vector<ReferenceFrame>& frames, const project::ScanGrid& grid,
                         const project::ProjectionOptions& options, const ReferenceScan& ref) {
  project::ScanAccumulator acc(grid, options.min_support_px);
  project::ProjectionScratch scratch;  // one for all frames, as a node holds it
  scratch.kernel = kernel;
  Points3f cloud, cloud_map;
  std::vector<Vec2f> planar;
  // A robot pose in a map: the map-frame points must be T * p of the laser points, bit for bit.
  Eigen::Isometry3f T_map_laser = Eigen::Isometry3f::Identity();
  T_map_laser.rotate(Eigen::AngleAxisf(2.3f, Vec3f(0.05f, -0.1f, 1.0f).normalized()));
  T_map_laser.translation() = Vec3f(12.37f, -4.81f, 0.31f);
  const bool laser = wanted == PointsWanted::kLaser || wanted == PointsWanted::kAll;
  const bool out = wanted == PointsWanted::kOutFrame || wanted == PointsWanted::kAll;
  project::ProjectionStats stats;
  for (const ReferenceFrame& frame : frames) {
    project::ProjectionPoints points;
    if (laser) points.cloud_laser = &cloud;
    if (wanted == PointsWanted::kAll) points.planar_laser = &planar;
    if (out) {
      points.cloud_out = &cloud_map;
      points.T_out_laser = T_map_laser;
    }
    stats.Add(project::AccumulateDepthFrame(*frame.rays, frame.depth, options, &acc, &scratch, points));
  }
  const std::vector<float> ranges = acc.Ranges();
  ASSERT_EQ(ranges.size(), ref.ranges_m.size());
  int differ = 0;
  for (size_t i = 0; i < ranges.size(); ++i) {
    if (ranges[i] == ref.ranges_m[i]) continue;  // bit for bit (inf == inf)
    if (differ++ < 5)
      ADD_FAILURE() << "beam " << i << ": " << ranges[i] << " vs the reference's " << ref.ranges_m[i];
  }
  EXPECT_EQ(differ, 0) << "beams differing from the reference";
  EXPECT_EQ(stats.pixels, ref.stats.pixels);
  EXPECT_EQ(stats.valid_depth, ref.stats.valid_depth);
  EXPECT_EQ(stats.rejected_edge, ref.stats.rejected_edge);
  EXPECT_EQ(stats.rejected_height, ref.stats.rejected_height);
  EXPECT_EQ(stats.outside_grid, ref.stats.outside_grid);
  EXPECT_EQ(stats.accepted, ref.stats.accepted);
  auto same_bits = [](const Vec3f& a, const Vec3f& b) {
    return std::memcmp(a.data(), b.data(), sizeof(Vec3f)) == 0;
  };
  if (laser) {
    ASSERT_EQ(cloud.size(), ref.cloud_laser.size());
    for (size_t i = 0; i < cloud.size(); ++i)
      ASSERT_TRUE(same_bits(cloud[i], ref.cloud_laser[i])) << "point " << i << ": " << cloud[i].transpose();
  }
  if (wanted == PointsWanted::kAll) {
    ASSERT_EQ(planar.size(), ref.cloud_laser.size());
    for (size_t i = 0; i < planar.size(); ++i)
      ASSERT_EQ(planar[i], ref.cloud_laser[i].head<2>()) << "point " << i;
  }
  if (out) {
    ASSERT_EQ(cloud_map.size(), ref.cloud_laser.size());
    ASSERT_FALSE(cloud_map.empty());
    for (size_t i = 0; i < cloud_map.size(); ++i) {
      const Vec3f expected = T_map_laser * ref.cloud_laser[i];
      ASSERT_TRUE(same_bits(cloud_map[i], expected))
          << "point " << i << ": " << cloud_map[i].transpose() << " vs T * p = " << expected.transpose();
    }
  }
}

}  // namespace

ReferenceScan ExpectEveryKernelMatchesReference(const std::vector<ReferenceFrame>& frames,
                                                const project::ScanGrid& grid,
                                                const project::ProjectionOptions& options) {
  ReferenceScan ref = ReferenceProjection(frames, grid, options);
  for (const auto kernel : {project::ProjectionKernel::kPortable, project::ProjectionKernel::kAvx2,
                            project::ProjectionKernel::kAvx512, project::ProjectionKernel::kAuto}) {
    if (!project::ProjectionKernelAvailable(kernel)) continue;
    SCOPED_TRACE(std::string("kernel ") + Name(kernel));
    for (const PointsWanted wanted :
         {PointsWanted::kNone, PointsWanted::kLaser, PointsWanted::kOutFrame, PointsWanted::kAll}) {
      SCOPED_TRACE(Name(wanted));
      ExpectKernelMatches(kernel, wanted, frames, grid, options, ref);
    }
  }
  return ref;
}

}  // namespace fusion::test
