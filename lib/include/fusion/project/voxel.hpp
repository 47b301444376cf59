#pragma once
// Voxel-grid downsampling of 3D clouds (pcl::VoxelGrid's result: one centroid per occupied voxel).
#include "fusion/core/types.hpp"

namespace fusion::project {

/// One point per occupied cube of side leaf_m (metres, > 0; voxels aligned to the frame's
/// origin): the centroid of the points inside it. Output ordered by voxel (z, y, x major to
/// minor), so the result is deterministic. Non-finite points are dropped. O(n log n).
Points3f VoxelDownsample(const Points3f& points, double leaf_m);

}  // namespace fusion::project
