#pragma once
// The tracker at the edge of the log contract: scans to points, a static map to a StaticQuery,
// tracks to `tracks` stream rows (fusion/io/streams.hpp, docs/log-format.md).
#include <vector>

#include "fusion/io/map.hpp"
#include "fusion/io/streams.hpp"
#include "fusion/track/tracker.hpp"

namespace fusion::track {

/// The returns of a scan (ScanRecord::IsReturn) as points of the pose frame, given the laser's
/// planar pose in that frame (T_pose_laser = T_pose_base * T_base_laser, the laser's roll and
/// pitch being zero), in beam order.
std::vector<Vec2> ScanPoints(const io::ScanRecord& scan, const Pose2& T_pose_laser);

struct StaticMapOptions {
  int occupied_min_percent = 65;  ///< percent (0..100); cells at least this occupied are static structure (map_server's occupied_thresh)
  double margin_m = 0.1;          ///< metres; points within this of an occupied cell's centre (plus half a cell) count as on it (range noise, the map's rasterisation)
  void Validate() const;          ///< Error (kInvalidInput) naming the broken field
};

/// A StaticQuery over a static map (its frame is the pose frame). The dilated mask is computed once (O(cells x margin^2)) and shared by
/// the copies of the returned function; each query is O(1). Points outside the map are not static.
StaticQuery StaticMapQuery(const io::OccupancyGrid& map, const StaticMapOptions& options = {});

/// One `tracks` row of a track at its time.
io::TrackRecord ToRecord(const Track& track);
/// The rows of one update, by id: every track, or only the confirmed ones.
std::vector<io::TrackRecord> ToRecords(const std::vector<Track>& tracks, bool confirmed_only);
std::vector<io::TrackRecord> ToRecords(const TrackerResult& result, bool confirmed_only);

}  // namespace fusion::track
