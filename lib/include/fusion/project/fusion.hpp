#pragma once
// Fusing a camera scan with the laser's own scan, beam by beam.
#include <vector>

namespace fusion::project {

/// Per beam the nearer of the laser's range and the camera scan's (metres). A laser value that
/// is not a return (outside [laser_range_min_m, laser_range_max_m], NaN or inf) counts as +inf,
/// so the fused scan holds only real returns; +inf where neither sensor saw anything.
/// Both inputs must have the same number of beams (FUSION_CHECK).
std::vector<float> FuseRanges(const std::vector<float>& laser_ranges_m, double laser_range_min_m,
                              double laser_range_max_m, const std::vector<float>& camera_ranges_m);

}  // namespace fusion::project
