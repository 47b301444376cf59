#include "fusion/track/records.hpp"

#include <algorithm>
#include <cmath>
#include <memory>

#include "fusion/core/error.hpp"

namespace fusion::track {

std::vector<Vec2> ScanPoints(const io::ScanRecord& scan, const Pose2& T_pose_laser) {
  std::vector<Vec2> out;
  out.reserve(scan.ranges_m.size());
  for (size_t i = 0; i < scan.ranges_m.size(); ++i) {
    if (!scan.IsReturn(i)) continue;
    const double a = scan.Angle(i), r = scan.ranges_m[i];
    out.push_back(T_pose_laser.transform(Vec2(r * std::cos(a), r * std::sin(a))));
  }
  return out;
}

void StaticMapOptions::Validate() const {
  if (occupied_min_percent < 0 || occupied_min_percent > 100)
    throw InputError("track: static map occupied_min_percent must be in [0, 100]");
  if (!(margin_m >= 0.0) || !std::isfinite(margin_m)) throw InputError("track: static map margin_m must be >= 0 and finite");
}

StaticQuery StaticMapQuery(const io::OccupancyGrid& map, const StaticMapOptions& options) {
  options.Validate();
  FUSION_CHECK(map.width >= 0 && map.height >= 0 &&
                   map.data.size() == static_cast<size_t>(map.width) * static_cast<size_t>(map.height),
               "occupancy grid size");
  struct Mask {
    int width, height;
    io::OccupancyGrid geometry;
    std::vector<std::uint8_t> on;
  };
  auto mask = std::make_shared<Mask>();
  mask->width = map.width;
  mask->height = map.height;
  mask->geometry = map;
  mask->geometry.data.clear();
  mask->on.assign(map.data.size(), 0);
  const double reach = options.margin_m + 0.5 * map.resolution_m;
  const int k = static_cast<int>(std::ceil(reach / map.resolution_m));
  for (int r = 0; r < map.height; ++r) {
    for (int c = 0; c < map.width; ++c) {
      if (map.at(c, r) < options.occupied_min_percent) continue;
      for (int dr = -k; dr <= k; ++dr) {
        for (int dc = -k; dc <= k; ++dc) {
          const int rr = r + dr, cc = c + dc;
          if (!map.Contains(cc, rr)) continue;
          // A cell is on the structure when its centre is within `reach` of the occupied cell's centre.
          if (std::hypot(dr, dc) * map.resolution_m > reach) continue;
          mask->on[static_cast<size_t>(rr) * static_cast<size_t>(map.width) + static_cast<size_t>(cc)] = 1;
        }
      }
    }
  }
  return [mask](const Vec2& p) {
    if (!p.allFinite()) return false;
    const Eigen::Vector2i c = mask->geometry.CellOf(p);
    if (c.x() < 0 || c.y() < 0 || c.x() >= mask->width || c.y() >= mask->height) return false;
    return mask->on[static_cast<size_t>(c.y()) * static_cast<size_t>(mask->width) + static_cast<size_t>(c.x())] != 0;
  };
}

io::TrackRecord ToRecord(const Track& track) {
  io::TrackRecord r;
  r.t_ns = track.t_ns;
  r.id = track.id;
  r.x_m = track.position_m.x();
  r.y_m = track.position_m.y();
  r.vx_mps = track.velocity_mps.x();
  r.vy_mps = track.velocity_mps.y();
  r.radius_m = track.radius_m;
  r.moving = track.moving;
  r.confirmed = track.confirmed();
  r.covariance = track.covariance;
  return r;
}

std::vector<io::TrackRecord> ToRecords(const TrackerResult& result, bool confirmed_only) {
  return ToRecords(result.tracks, confirmed_only);
}

std::vector<io::TrackRecord> ToRecords(const std::vector<Track>& tracks, bool confirmed_only) {
  std::vector<io::TrackRecord> out;
  for (const Track& t : tracks)
    if (!confirmed_only || t.confirmed()) out.push_back(ToRecord(t));
  std::sort(out.begin(), out.end(), [](const io::TrackRecord& a, const io::TrackRecord& b) { return a.id < b.id; });
  return out;
}

}  // namespace fusion::track
