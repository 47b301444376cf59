#include "fusion/project/fusion.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "fusion/core/error.hpp"

namespace fusion::project {

std::vector<float> FuseRanges(const std::vector<float>& laser_ranges_m, double laser_range_min_m,
                              double laser_range_max_m, const std::vector<float>& camera_ranges_m) {
  FUSION_CHECK(laser_ranges_m.size() == camera_ranges_m.size(), "FuseRanges: scans differ in beam count");
  constexpr float kInf = std::numeric_limits<float>::infinity();
  std::vector<float> fused(laser_ranges_m.size());
  for (size_t i = 0; i < fused.size(); ++i) {
    const float l = laser_ranges_m[i];
    const bool ret = std::isfinite(l) && l >= laser_range_min_m && l <= laser_range_max_m;
    const float c = camera_ranges_m[i];
    fused[i] = std::min(ret ? l : kInf, std::isnan(c) ? kInf : c);
  }
  return fused;
}

}  // namespace fusion::project
