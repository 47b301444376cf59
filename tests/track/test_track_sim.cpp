// The tracker on rendered runs against the world's truth: people crossing a corridor, coming
// head-on and walking alongside, among tables and chairs, seen by a Hokuyo-like laser (1081
// beams over 270 degrees, 40 Hz, 1 cm noise) on a robot driving down the corridor. The tracker
// reads only the scans, the robot's pose and the static map (the world rasterised without its
// people); the test reads the truth (Person::PositionAt / VelocityAt) to score it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <map>
#include <random>
#include <set>

#include "common/test_paths.hpp"
#include "fusion/sim/closed_loop.hpp"
#include "fusion/sim/sensors.hpp"
#include "fusion/sim/world.hpp"
#include "fusion/track/figure.hpp"
#include "fusion/track/records.hpp"
#include "fusion/track/tracker.hpp"

namespace fusion::track {
namespace {
namespace fs = std::filesystem;

// Tolerances (the tracker on exact cylinders with 1 cm range noise).
constexpr double kPositionRmseMaxM = 0.10;     // confirmed tracks vs the people's axes
constexpr double kVelocityRmseMaxMps = 0.25;   // confirmed tracks at least kSettleS old (turns included)
constexpr double kMissedMaxFraction = 0.02;    // visible-for-kSettleS people without a confirmed track
constexpr double kFalseMovingMaxFraction = 0.02;  // confirmed moving track-scans on no person
constexpr double kPhantomMaxFraction = 0.02;   // confirmed track-scans on no person and no static object (measured 0.7-1.2 %: coasting tracks of occluded people drifting out of the gate)
constexpr int kIdSwitchesMax = 1;              // per scenario and map condition
constexpr double kMatchGateM = 0.5;            // a track within this of a person is on it
constexpr double kObjectGateM = 0.35;          // a track within this of a furniture or wall cell is on it
constexpr double kSettleS = 1.0;               // a person is "due" a track this long after first seen (confirmation + filter settling)
constexpr int kVisiblePoints = 3;              // a person with this many scan returns on it is visible

constexpr TimeNs kScanPeriodNs = 25'000'000;   // 40 Hz
constexpr double kRobotSpeedMps = 0.25;

sim::ScanOptions Hokuyo() {
  sim::ScanOptions o;
  o.angle_min_rad = -DegToRad(135.0);
  o.angle_increment_rad = DegToRad(0.25);
  o.num_beams = 1081;
  o.range_max_m = 10.0;
  return o;
}

// A 4 m corridor (walls at y = +-2.05), 16 m long, a table and chairs against its walls.
sim::World Corridor() {
  sim::World w;
  sim::AddWall(w, {-1, -2.05}, {15, -2.05}, 0.1, 2.5, "wall_south");
  sim::AddWall(w, {-1, 2.05}, {15, 2.05}, 0.1, 2.5, "wall_north");
  sim::AddWall(w, {-1.05, -2.1}, {-1.05, 2.1}, 0.1, 2.5, "wall_west");
  sim::AddWall(w, {15.05, -2.1}, {15.05, 2.1}, 0.1, 2.5, "wall_east");
  sim::TableSpec table;
  table.pose = {7.5, 1.5, 0.0};
  sim::AddTable(w, table, "table");
  sim::ChairSpec chair;
  chair.pose = {7.5, 0.85, kPi / 2};
  sim::AddChair(w, chair, "chair_1");
  chair.pose = {3.0, -1.7, kPi / 2};
  sim::AddChair(w, chair, "chair_2");
  return w;
}

sim::Person Walker(std::vector<Vec2> waypoints, double speed, double start_s) {
  sim::Person p;
  p.waypoints_xy = std::move(waypoints);
  p.speed_mps = speed;
  p.start_time_s = start_s;
  p.mode = sim::WalkMode::kOnce;
  p.radius_m = 0.22;
  return p;
}

struct Scenario {
  std::string name;
  sim::World world;
  double duration_s;
};

std::vector<Scenario> Scenarios() {
  std::vector<Scenario> out;
  {
    sim::World w = Corridor();
    // Across the corridor, then along it away from the robot, turning over ~0.6 m (clear of the furniture).
    sim::AddPerson(w, Walker({{4.5, -1.6}, {4.5, -0.1}, {4.9, 0.3}, {12.0, 0.3}}, 0.8, 1.0), "crossing_left");
    sim::AddPerson(w, Walker({{6.0, 1.6}, {6.0, -1.1}, {6.4, -1.5}, {13.0, -1.5}}, 1.1, 3.0), "crossing_right");
    sim::AddPerson(w, Walker({{8.5, -1.6}, {8.5, 1.2}, {8.9, 1.6}, {14.0, 1.6}}, 0.5, 0.0), "crossing_slow");
    out.push_back({"crossing", std::move(w), 14.0});
  }
  {
    sim::World w = Corridor();
    sim::AddPerson(w, Walker({{11.0, 0.6}, {-0.5, 0.6}}, 0.9, 0.0), "head_on");
    sim::AddPerson(w, Walker({{12.0, -0.9}, {-0.5, -0.9}}, 0.6, 2.0), "head_on_slow");
    out.push_back({"head_on", std::move(w), 14.0});
  }
  {
    sim::World w = Corridor();
    // Three lanes 0.7 m apart (0.26 m between bodies), clear of the furniture.
    sim::AddPerson(w, Walker({{1.5, 0.25}, {14.0, 0.25}}, 0.7, 0.0), "alongside_left");
    sim::AddPerson(w, Walker({{2.0, -1.15}, {14.0, -1.15}}, 0.45, 0.0), "alongside_right");
    sim::AddPerson(w, Walker({{3.0, -0.45}, {13.0, -0.45}}, 1.0, 2.0), "ahead");
    out.push_back({"alongside", std::move(w), 14.0});
  }
  return out;
}

struct Score {
  double position_sse = 0.0, velocity_sse = 0.0;
  int position_n = 0, velocity_n = 0;
  int due = 0, missed = 0;
  int confirmed_track_scans = 0, false_track_scans = 0;
  int moving_track_scans = 0, false_moving_track_scans = 0;  // confirmed moving tracks, and those on no person
  int due_walking = 0, missed_walking = 0;                   // the due people who walk (truth speed > 0.1 m/s)
  int phantom_track_scans = 0;                               // confirmed track-scans on no person and no static object
  int id_switches = 0;
  std::set<std::int64_t> false_ids;
  double position_rmse() const { return std::sqrt(position_sse / std::max(1, position_n)); }
  double velocity_rmse() const { return std::sqrt(velocity_sse / std::max(1, velocity_n)); }
  double missed_fraction() const { return static_cast<double>(missed) / std::max(1, due); }
  double false_fraction() const { return static_cast<double>(false_track_scans) / std::max(1, confirmed_track_scans); }
  double false_moving_fraction() const { return static_cast<double>(false_moving_track_scans) / std::max(1, moving_track_scans); }
  double phantom_fraction() const { return static_cast<double>(phantom_track_scans) / std::max(1, confirmed_track_scans); }
  double missed_walking_fraction() const { return static_cast<double>(missed_walking) / std::max(1, due_walking); }
};

Score RunScenario(const Scenario& sc, bool with_map, const fs::path& figure) {
  const sim::World& world = sc.world;
  // The robot's static map holds the walls only (furniture moves between visits, as in the
  // paper's scenarios' `static_map: walls`): chairs and the table must not become moving tracks.
  const io::OccupancyGrid map = sim::StaticMapOf(world, {sim::ObjectKind::kWall}, 0.05);
  // Truth for scoring: every static object (walls and furniture) at kObjectGateM.
  StaticMapOptions object_gate;
  object_gate.margin_m = kObjectGateM;
  sim::RasterizeOptions all;
  all.z_max_m = 2.0;
  const StaticQuery on_object = StaticMapQuery(sim::RasterizeWorld(world, 0, all), object_gate);
  Tracker tracker;
  const StaticQuery is_static = with_map ? StaticMapQuery(map) : StaticQuery{};
  std::mt19937_64 rng(42);
  const sim::ScanOptions laser = Hokuyo();
  const Vec3 laser_in_base(0.12, 0.0, 0.30);

  Score score;
  std::vector<double> first_seen(world.people.size(), -1.0);
  std::vector<std::int64_t> last_id(world.people.size(), -1);
  std::vector<io::TrackRecord> rows;
  std::vector<Vec2> all_points;
  const int scans = static_cast<int>(sc.duration_s / NsToSeconds(kScanPeriodNs));
  for (int k = 0; k < scans; ++k) {
    const TimeNs t = static_cast<TimeNs>(k) * kScanPeriodNs;
    const double t_s = NsToSeconds(t);
    const Pose2 robot{0.5 + kRobotSpeedMps * t_s, 0.0, 0.0};
    const Pose2 T_pose_laser = robot * Pose2{laser_in_base.x(), laser_in_base.y(), 0.0};
    Isometry3 T_world_laser = T_pose_laser.to3d();
    T_world_laser.translation().z() = laser_in_base.z();
    const io::ScanRecord scan = sim::RenderScan(world, t, T_world_laser, laser, rng);
    TrackerInput in;
    in.t_ns = t;
    in.robot_pose = robot;
    in.laser_points_m = ScanPoints(scan, T_pose_laser);
    in.is_static = is_static;
    const TrackerResult r = tracker.Update(in);
    if (k % 8 == 0) all_points.insert(all_points.end(), in.laser_points_m.begin(), in.laser_points_m.end());
    for (const io::TrackRecord& row : ToRecords(r, true)) rows.push_back(row);

    // Truth: who is visible (enough returns on their body) and since when.
    std::vector<char> visible(world.people.size(), 0);
    for (size_t p = 0; p < world.people.size(); ++p) {
      const sim::Person& person = world.people[p];
      const Vec2 c = person.PositionAt(t);
      int on = 0;
      for (const Vec2& q : in.laser_points_m) on += (q - c).norm() < person.radius_m + 0.05;
      visible[p] = on >= kVisiblePoints;
      if (visible[p] && first_seen[p] < 0) first_seen[p] = t_s;
      if (!visible[p]) first_seen[p] = -1.0;
    }
    // Greedy matching of confirmed tracks to people (closest pairs first, within the gate).
    const std::vector<Track> confirmed = r.Confirmed();
    struct Pair {
      double d;
      size_t track, person;
    };
    std::vector<Pair> pairs;
    for (size_t i = 0; i < confirmed.size(); ++i)
      for (size_t p = 0; p < world.people.size(); ++p) {
        const double d = (confirmed[i].position_m - world.people[p].PositionAt(t)).norm();
        if (d < kMatchGateM) pairs.push_back({d, i, p});
      }
    std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.d < b.d; });
    std::vector<int> track_of(world.people.size(), -1), person_of(confirmed.size(), -1);
    for (const Pair& pr : pairs) {
      if (track_of[pr.person] >= 0 || person_of[pr.track] >= 0) continue;
      track_of[pr.person] = static_cast<int>(pr.track);
      person_of[pr.track] = static_cast<int>(pr.person);
    }
    for (size_t i = 0; i < confirmed.size(); ++i) {
      ++score.confirmed_track_scans;
      score.moving_track_scans += confirmed[i].moving;
      if (person_of[i] < 0) {
        ++score.false_track_scans;
        score.false_moving_track_scans += confirmed[i].moving;
        score.phantom_track_scans += !on_object(confirmed[i].position_m);
        score.false_ids.insert(confirmed[i].id);
        continue;
      }
      const sim::Person& person = world.people[static_cast<size_t>(person_of[i])];
      score.position_sse += (confirmed[i].position_m - person.PositionAt(t)).squaredNorm();
      ++score.position_n;
      if (confirmed[i].age_s >= kSettleS) {
        score.velocity_sse += (confirmed[i].velocity_mps - person.VelocityAt(t)).squaredNorm();
        ++score.velocity_n;
      }
    }
    for (size_t p = 0; p < world.people.size(); ++p) {
      if (track_of[p] >= 0) {
        const std::int64_t id = confirmed[static_cast<size_t>(track_of[p])].id;
        if (last_id[p] >= 0 && id != last_id[p]) {
          ++score.id_switches;
        }
        last_id[p] = id;
      }
      if (!visible[p] || t_s - first_seen[p] < kSettleS) continue;
      ++score.due;
      if (track_of[p] < 0) ++score.missed;
      if (world.people[p].VelocityAt(t).norm() > 0.1) {
        ++score.due_walking;
        if (track_of[p] < 0) ++score.missed_walking;
      }
    }
  }
  if (!figure.empty()) {
    TrackFigureOptions fo;
    fo.title = "tracker on the rendered '" + sc.name + "' run (confirmed tracks; laser returns every 8th scan)";
    WriteTracksFigure(figure, all_points, rows, fo);
  }
  return score;
}

TEST(TrackSim, PeopleCrossingHeadOnAndAlongsideAreTrackedAgainstTruth) {
  const fs::path out = test::ScratchDir();
  std::ofstream csv(out / "scores.csv");
  csv << "scenario,static_map,position_rmse_m,velocity_rmse_mps,missed_fraction,missed_walking_fraction,"
         "false_moving_fraction,phantom_fraction,non_person_fraction,id_switches,due,confirmed_track_scans\n";
  for (const Scenario& sc : Scenarios()) {
    for (const bool with_map : {true, false}) {
      SCOPED_TRACE(sc.name + (with_map ? " with the walls' static map" : " without a map"));
      const Score s = RunScenario(sc, with_map, out / (sc.name + (with_map ? ".png" : "_no_map.png")));
      std::cout << std::fixed << std::setprecision(3) << "[track-sim] " << sc.name << (with_map ? " walls map" : " no map   ")
                << ": position RMSE " << s.position_rmse() << " m, velocity RMSE " << s.velocity_rmse()
                << " m/s, missed " << s.missed << "/" << s.due << " (walking " << s.missed_walking << "/" << s.due_walking
                << "), false moving " << s.false_moving_track_scans << "/" << s.moving_track_scans << ", phantom "
                << s.phantom_track_scans << "/" << s.confirmed_track_scans << ", on furniture/walls "
                << s.false_track_scans - s.phantom_track_scans << " (" << s.false_ids.size() << " ids), id switches "
                << s.id_switches << "\n";
      csv << sc.name << ',' << (with_map ? "walls" : "none") << ',' << s.position_rmse() << ',' << s.velocity_rmse() << ','
          << s.missed_fraction() << ',' << s.missed_walking_fraction() << ',' << s.false_moving_fraction() << ','
          << s.phantom_fraction() << ',' << s.false_fraction() << ',' << s.id_switches << ',' << s.due << ','
          << s.confirmed_track_scans << '\n';
      EXPECT_GT(s.due, 500) << "the scenario must show its people";
      EXPECT_LT(s.position_rmse(), kPositionRmseMaxM);
      EXPECT_LT(s.velocity_rmse(), kVelocityRmseMaxMps);
      EXPECT_LT(s.missed_fraction(), kMissedMaxFraction);
      EXPECT_LT(s.false_moving_fraction(), kFalseMovingMaxFraction);
      EXPECT_LT(s.phantom_fraction(), kPhantomMaxFraction);
      EXPECT_LE(s.id_switches, kIdSwitchesMax);
    }
  }
}

}  // namespace
}  // namespace fusion::track
