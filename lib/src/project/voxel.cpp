#include "fusion/project/voxel.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>

#include "fusion/core/error.hpp"

namespace fusion::project {

Points3f VoxelDownsample(const Points3f& points, double leaf_m) {
  FUSION_CHECK(leaf_m > 0.0 && std::isfinite(leaf_m), "VoxelDownsample: leaf size must be > 0");
  const double inv = 1.0 / leaf_m;
  // Voxel indices packed into one 63-bit key (21 bits per axis, offset to be non-negative):
  // +-2^20 voxels per axis, i.e. +-52 km at 5 cm, far beyond any depth camera's range.
  constexpr std::int64_t kHalf = 1 << 20;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> keyed;
  keyed.reserve(points.size());
  for (std::uint32_t i = 0; i < points.size(); ++i) {
    const Vec3f& p = points[i];
    if (!p.allFinite()) continue;
    std::int64_t c[3];
    bool inside = true;
    for (int a = 0; a < 3; ++a) {
      c[a] = static_cast<std::int64_t>(std::floor(p[a] * inv)) + kHalf;
      inside = inside && c[a] >= 0 && c[a] < 2 * kHalf;
    }
    if (!inside) continue;
    keyed.emplace_back((static_cast<std::uint64_t>(c[2]) << 42) | (static_cast<std::uint64_t>(c[1]) << 21) |
                           static_cast<std::uint64_t>(c[0]),
                       i);
  }
  std::sort(keyed.begin(), keyed.end());
  Points3f out;
  for (size_t i = 0; i < keyed.size();) {
    size_t j = i;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    while (j < keyed.size() && keyed[j].first == keyed[i].first) sum += points[keyed[j++].second].cast<double>();
    out.push_back((sum / static_cast<double>(j - i)).cast<float>());
    i = j;
  }
  return out;
}

}  // namespace fusion::project
