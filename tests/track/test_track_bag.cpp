// The tracker on real people: the leg_tracker project's demo bag (a stationary planar laser,
// 512 beams over 180 degrees, 5.6 m, people walking past; datasets/ros/MANIFEST.md), imported
// with fusion-import and tracked from the scans alone (no map: the laser frame is the pose frame).
//
// There is no truth of the people in the bag; the references come from the scans themselves:
//  * static structure: 0.1 m cells hit in more than 90 % of the scans (walls, furniture);
//  * where people walk: cells hit in some scans but in at most 50 % of them (transient returns).
// Confirmed moving tracks must appear (people walk past), lie where the transient returns are,
// and none may sit on the static structure (stay within 0.3 m of it for more than 0.5 s).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <unordered_map>

#include "common/test_paths.hpp"
#include "fusion/io/streams.hpp"
#include "fusion/track/figure.hpp"
#include "fusion/track/records.hpp"
#include "fusion/track/tracker.hpp"

namespace fusion::track {
namespace {
namespace fs = std::filesystem;

constexpr double kCellM = 0.1;                 // occupancy statistics' cell
constexpr double kStaticFraction = 0.9;        // cells hit in more scans than this are static structure
constexpr double kTransientMaxFraction = 0.5;  // cells hit in at most this fraction (and at least once) are transient
constexpr double kWallClearanceM = 0.3;        // a confirmed moving track row within this of a static cell is on a wall
constexpr int kMaxWallRowsPerTrack = 5;        // ... and a track with more such rows than this (0.5 s at 10 Hz) sits on it: none may
constexpr double kMaxWallRowsFraction = 0.005; // of all the moving rows (measured 0.24 %: tracks coasting past a wall)
constexpr double kOnTransientM = 0.3;          // a track row within this of a transient cell is where people walk
constexpr double kOnTransientMinFraction = 0.9;   // of a moving track's rows, for ...
constexpr double kTracksOnTransientMinFraction = 0.9;  // ... this fraction of the moving tracks (measured 32 of 34; the others coast off a person's path for up to max_coast_confirmed_s)
constexpr int kMinMovingTracks = 3;            // people walking past (the demo shows several)
constexpr double kMinMovingSeconds = 10.0;     // confirmed moving track time, summed over the tracks

std::int64_t Key(const Vec2& p) {
  const auto cx = static_cast<std::int64_t>(std::floor(p.x() / kCellM)), cy = static_cast<std::int64_t>(std::floor(p.y() / kCellM));
  return (cx << 32) ^ (cy & 0xffffffffLL);
}

// Distance from p to the nearest cell centre of `cells` (within `reach`; else +inf).
double NearestCell(const Vec2& p, const std::set<std::int64_t>& cells, double reach) {
  const int k = static_cast<int>(std::ceil(reach / kCellM)) + 1;
  const auto cx = static_cast<std::int64_t>(std::floor(p.x() / kCellM)), cy = static_cast<std::int64_t>(std::floor(p.y() / kCellM));
  double best = std::numeric_limits<double>::infinity();
  for (int dx = -k; dx <= k; ++dx)
    for (int dy = -k; dy <= k; ++dy) {
      const std::int64_t x = cx + dx, y = cy + dy;
      if (!cells.count((x << 32) ^ (y & 0xffffffffLL))) continue;
      best = std::min(best, (p - Vec2((x + 0.5) * kCellM, (y + 0.5) * kCellM)).norm());
    }
  return best;
}

TEST(TrackBag, RealPeopleWalkingPastAStationaryLaserAreTrackedAndNoTrackSitsOnTheWalls) {
  const fs::path bag = test::DatasetsDir() / "ros" / "legtracker_demo_stationary_simple.bag";
  ASSERT_TRUE(fs::exists(bag)) << bag;
  const fs::path out = test::ScratchDir();
  std::string log;
  ASSERT_EQ(test::RunCommand(test::ToolPath("fusion-import").string() + " --bag " + bag.string() + " --out " +
                                 (out / "log").string() + " --quiet",
                             &log),
            0)
      << log;
  const std::vector<io::ScanRecord> scans = io::ReadScanStream(out / "log" / "scan");
  ASSERT_GT(scans.size(), 1000u);

  // References from the scans.
  std::vector<std::vector<Vec2>> points(scans.size());
  std::unordered_map<std::int64_t, int> hits;
  for (size_t k = 0; k < scans.size(); ++k) {
    points[k] = ScanPoints(scans[k], Pose2{});
    std::set<std::int64_t> cells;
    for (const Vec2& p : points[k]) cells.insert(Key(p));
    for (std::int64_t c : cells) ++hits[c];
  }
  std::set<std::int64_t> static_cells, transient_cells;
  for (const auto& [c, n] : hits) {
    const double f = static_cast<double>(n) / static_cast<double>(scans.size());
    if (f > kStaticFraction) static_cells.insert(c);
    else if (f <= kTransientMaxFraction) transient_cells.insert(c);
  }
  ASSERT_GT(static_cells.size(), 20u) << "the bag shows walls";

  Tracker tracker;
  std::vector<io::TrackRecord> rows;
  std::map<std::int64_t, std::vector<io::TrackRecord>> moving;
  for (size_t k = 0; k < scans.size(); ++k) {
    TrackerInput in;
    in.t_ns = scans[k].t_ns;
    in.laser_points_m = points[k];
    const TrackerResult r = tracker.Update(in);
    for (const io::TrackRecord& row : ToRecords(r, true)) {
      rows.push_back(row);
      if (row.moving) moving[row.id].push_back(row);
    }
  }
  io::WriteTrackStream(out / "tracks", rows);

  double moving_s = 0.0;
  int on_walls = 0, moving_rows = 0, tracks_on_transient = 0;
  for (const auto& [id, track] : moving) {
    int on_transient = 0, wall_rows = 0;
    for (const io::TrackRecord& row : track) {
      const Vec2 p(row.x_m, row.y_m);
      ++moving_rows;
      wall_rows += NearestCell(p, static_cells, kWallClearanceM) < kWallClearanceM;
      on_transient += NearestCell(p, transient_cells, kOnTransientM) < kOnTransientM;
    }
    on_walls += wall_rows;
    EXPECT_LE(wall_rows, kMaxWallRowsPerTrack) << "moving track " << id << " sits on a wall";
    moving_s += NsToSeconds(track.back().t_ns - track.front().t_ns);
    tracks_on_transient += static_cast<double>(on_transient) / static_cast<double>(track.size()) >= kOnTransientMinFraction;
  }
  EXPECT_LE(static_cast<double>(on_walls) / std::max(1, moving_rows), kMaxWallRowsFraction);
  EXPECT_GE(static_cast<double>(tracks_on_transient) / std::max<size_t>(1, moving.size()), kTracksOnTransientMinFraction);
  std::cout << "[track-bag] " << scans.size() << " scans over " << NsToSeconds(scans.back().t_ns - scans.front().t_ns)
            << " s; " << static_cells.size() << " static cells; confirmed tracks "
            << std::set<std::int64_t>([&] {
                 std::set<std::int64_t> ids;
                 for (const auto& r : rows) ids.insert(r.id);
                 return ids;
               }()).size()
            << ", of which moving " << moving.size() << " (" << moving_rows << " rows, " << moving_s
            << " s summed), moving rows within " << kWallClearanceM << " m of a static cell " << on_walls
            << ", moving tracks where the transient returns are " << tracks_on_transient << "\n";
  EXPECT_GE(static_cast<int>(moving.size()), kMinMovingTracks);
  EXPECT_GE(moving_s, kMinMovingSeconds);

  // The figure: every 10th scan's returns under the confirmed moving tracks.
  std::vector<Vec2> background;
  for (size_t k = 0; k < points.size(); k += 10) background.insert(background.end(), points[k].begin(), points[k].end());
  TrackFigureOptions fo;
  fo.moving_only = true;
  fo.title = "leg_tracker demo bag: confirmed moving tracks over every 10th scan (laser frame)";
  WriteTracksFigure(out / "tracks.png", background, rows, fo);
  ASSERT_TRUE(fs::exists(out / "tracks.png"));
}

}  // namespace
}  // namespace fusion::track
