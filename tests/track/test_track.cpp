// The tracker's parts against independent references: the assignment against brute force, the
// detector against synthetic circles and walls with known centres, the filter against the
// closed-form constant-velocity prediction, and the track management rules one by one.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>

#include "common/expect_error.hpp"
#include "fusion/core/error.hpp"
#include "fusion/track/records.hpp"
#include "fusion/track/tracker.hpp"
#include "synthetic.hpp"
#include "track/assignment.hpp"

namespace fusion::track {
namespace {

using testing::Circle;
using testing::Scan;
using testing::Wall;
using fusion::testing::InputErrorOf;

constexpr double kBeamStepRad = 0.25 * kPi / 180.0;  // a Hokuyo's 0.25 degrees
constexpr double kRangeSigmaM = 0.01;                // a Hokuyo's 1 cm
constexpr double kMaxRangeM = 10.0;
constexpr TimeNs kScanPeriodNs = 40'000'000;          // 25 Hz

// ---- Assignment ----------------------------------------------------------------------------

// Brute force over every injective row -> column-or-nothing map: most rows assigned, then least cost.
std::pair<int, double> BruteForce(const std::vector<double>& cost, int rows, int cols, double forbidden) {
  std::pair<int, double> best{-1, 0.0};
  std::vector<int> choice(static_cast<size_t>(rows), -1);
  std::vector<char> used(static_cast<size_t>(cols), 0);
  std::function<void(int, int, double)> rec = [&](int r, int assigned, double total) {
    if (r == rows) {
      if (assigned > best.first || (assigned == best.first && total < best.second - 1e-12)) best = {assigned, total};
      return;
    }
    rec(r + 1, assigned, total);
    for (int c = 0; c < cols; ++c) {
      const double v = cost[static_cast<size_t>(r * cols + c)];
      if (used[static_cast<size_t>(c)] || v >= forbidden) continue;
      used[static_cast<size_t>(c)] = 1;
      rec(r + 1, assigned + 1, total + v);
      used[static_cast<size_t>(c)] = 0;
    }
  };
  rec(0, 0, 0.0);
  return best;
}

TEST(TrackAssignment, MatchesBruteForceOnRandomGatedMatrices) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 10.0);
  const double forbidden = std::numeric_limits<double>::infinity();
  for (int trial = 0; trial < 300; ++trial) {
    const int rows = 1 + static_cast<int>(rng() % 5), cols = 1 + static_cast<int>(rng() % 5);
    std::vector<double> cost(static_cast<size_t>(rows * cols));
    for (double& c : cost) c = (rng() % 3 == 0) ? forbidden : u(rng);
    const std::vector<int> a = internal::MinCostAssignment(cost, rows, cols, forbidden);
    int assigned = 0;
    double total = 0.0;
    std::vector<int> seen;
    for (int r = 0; r < rows; ++r) {
      const int c = a[static_cast<size_t>(r)];
      if (c < 0) continue;
      ASSERT_LT(cost[static_cast<size_t>(r * cols + c)], forbidden);
      seen.push_back(c);
      ++assigned;
      total += cost[static_cast<size_t>(r * cols + c)];
    }
    std::sort(seen.begin(), seen.end());
    EXPECT_EQ(std::adjacent_find(seen.begin(), seen.end()), seen.end()) << "a column used twice";
    const auto ref = BruteForce(cost, rows, cols, forbidden);
    EXPECT_EQ(assigned, ref.first) << "trial " << trial;
    EXPECT_NEAR(total, ref.second, 1e-9) << "trial " << trial;
  }
}

// ---- Detection -----------------------------------------------------------------------------

constexpr double kArcCentreTolM = 0.02;  // the arc-centre estimate of a body, noise-free-ish laser

TEST(TrackDetect, ABodyArcGivesItsAxisNotItsCentroid) {
  std::mt19937_64 rng(1);
  const Vec2 eye(0, 0);
  for (const Vec2& centre : std::vector<Vec2>{Vec2(2.0, 0.5), Vec2(4.0, -1.0), Vec2(-1.5, 3.0)}) {
    const auto pts = Scan(eye, {{centre, 0.25}}, {}, kBeamStepRad, kMaxRangeM, kRangeSigmaM, rng);
    DetectionInput in;
    in.viewpoint_m = eye;
    in.laser_points_m = &pts;
    const DetectionResult r = DetectPeople(in, DetectionOptions{});
    ASSERT_EQ(r.detections.size(), 1u);
    EXPECT_LT((r.detections[0].position_m - centre).norm(), kArcCentreTolM) << centre.transpose();
    EXPECT_NEAR(r.detections[0].radius_m, 0.25, 0.03);
    Vec2 mean = Vec2::Zero();
    for (const Vec2& p : pts) mean += p;
    mean /= static_cast<double>(pts.size());
    EXPECT_GT((mean - centre).norm(), 0.15) << "the reference: a centroid is ~pi/4 r short";
  }
}

TEST(TrackDetect, WallsAreRejectedAndLegsBesideThemKept) {
  std::mt19937_64 rng(2);
  const Vec2 eye(0, 0);
  const std::vector<Wall> walls = {{{-3, 1.5}, {5, 1.5}}, {{3.0, -0.2}, {3.0, 0.25}}};  // a corridor wall; a 0.45 m stub
  const std::vector<Circle> legs = {{{2.0, 0.9}, 0.06}, {{2.25, 0.95}, 0.06}};
  const auto pts = Scan(eye, legs, walls, kBeamStepRad, kMaxRangeM, kRangeSigmaM, rng);
  DetectionInput in;
  in.viewpoint_m = eye;
  in.laser_points_m = &pts;
  const DetectionResult r = DetectPeople(in, DetectionOptions{});
  ASSERT_EQ(r.detections.size(), 1u);
  EXPECT_EQ(r.detections[0].segments, 2);
  EXPECT_LT((r.detections[0].position_m - Vec2(2.125, 0.925)).norm(), 0.03);
  int rejected = 0;
  for (const Segment& s : r.segments) rejected += s.rejected;
  EXPECT_GE(rejected, 2) << "the long wall and the straight stub";
}

TEST(TrackDetect, StaticMapPointsAreDropped) {
  std::mt19937_64 rng(3);
  const Vec2 eye(0, 0);
  // A static map with a pillar at (2, 0); a person at (2, 1).
  io::OccupancyGrid map;
  map.width = map.height = 100;
  map.resolution_m = 0.05;
  map.origin = {-2.5, -2.5, 0.0};
  map.data.assign(100 * 100, 0);
  for (int r = 0; r < 100; ++r)
    for (int c = 0; c < 100; ++c)
      if ((map.CellCenter(c, r) - Vec2(2, 0)).norm() <= 0.2) map.data[static_cast<size_t>(r * 100 + c)] = 100;
  const auto pts = Scan(eye, {{{2, 0}, 0.2}, {{2, 1}, 0.2}}, {}, kBeamStepRad, kMaxRangeM, kRangeSigmaM, rng);
  DetectionInput in;
  in.viewpoint_m = eye;
  in.laser_points_m = &pts;
  ASSERT_EQ(DetectPeople(in, DetectionOptions{}).detections.size(), 2u) << "without the map: both";
  in.is_static = StaticMapQuery(map);
  const DetectionResult r = DetectPeople(in, DetectionOptions{});
  ASSERT_EQ(r.detections.size(), 1u);
  EXPECT_LT((r.detections[0].position_m - Vec2(2, 1)).norm(), 0.03);
  EXPECT_GT(r.static_points, 10);
}

// ---- Legs + body: one track ----------------------------------------------------------------

// A walker: body axis at p(t) = start + v t; legs 0.12 m either side of the axis, swinging
// +-0.15 m along the walking direction in antiphase at 1 Hz (the LiDAR at shin height sees
// them); the torso, radius 0.18 m, is what the depth cameras see in the height band.
struct Walker {
  Vec2 start, velocity;
  Vec2 At(double t) const { return start + velocity * t; }
  std::vector<Circle> Legs(double t) const {
    const Vec2 f = velocity.normalized(), s(-f.y(), f.x());
    const double swing = 0.15 * std::sin(2.0 * kPi * t);
    return {{At(t) + 0.12 * s + swing * f, 0.06}, {At(t) - 0.12 * s - swing * f, 0.06}};
  }
  Circle Body(double t) const { return {At(t), 0.18}; }
};

constexpr double kWalkerPositionTolM = 0.12;   // legs swing 0.15 m about the body
constexpr double kWalkerVelocityTolMps = 0.25;

TEST(TrackTracker, TwoLegsInTheLidarAndABodyInACameraAreOneTrack) {
  std::mt19937_64 rng(4);
  const Walker w{{3.0, -2.0}, {0.0, 1.0}};
  const Vec2 eye(0, 0);
  Tracker tracker;
  TrackerResult last;
  int legs_segments = 0, scans = 0;
  for (int k = 0; k < 100; ++k) {  // 4 s
    const double t = k * NsToSeconds(kScanPeriodNs);
    TrackerInput in;
    in.t_ns = k * kScanPeriodNs;
    in.laser_points_m = Scan(eye, w.Legs(t), {}, kBeamStepRad, kMaxRangeM, kRangeSigmaM, rng);
    in.camera_points_m = Scan(eye, {w.Body(t)}, {}, 0.1 * kPi / 180.0, kMaxRangeM, 0.02, rng);
    last = tracker.Update(in);
    ASSERT_EQ(last.detections.size(), 1u) << "scan " << k << ": legs and body are one detection";
    EXPECT_EQ(last.detections[0].sources, kSourceLaser | kSourceCamera);
    legs_segments += last.detections[0].segments;
    ++scans;
    if (k >= 10) {
      const auto confirmed = last.Confirmed();
      ASSERT_EQ(confirmed.size(), 1u) << "scan " << k;
      EXPECT_EQ(confirmed[0].id, 0) << "the same track throughout";
      EXPECT_LT((confirmed[0].position_m - w.At(t)).norm(), kWalkerPositionTolM) << "scan " << k;
    }
  }
  EXPECT_GT(legs_segments, 2 * scans) << "most scans see both legs and the body: 3 segments";
  ASSERT_EQ(last.tracks.size(), 1u);
  EXPECT_LT((last.tracks[0].velocity_mps - w.velocity).norm(), kWalkerVelocityTolMps);
  EXPECT_TRUE(last.tracks[0].moving);
}

TEST(TrackTracker, LegsAloneAndBodyAloneAreOneTrackEach) {
  const Walker w{{3.0, -2.0}, {0.0, 1.0}};
  for (const bool laser : {true, false}) {
    std::mt19937_64 rng(5);
    Tracker tracker;
    TrackerResult last;
    for (int k = 0; k < 75; ++k) {
      const double t = k * NsToSeconds(kScanPeriodNs);
      TrackerInput in;
      in.t_ns = k * kScanPeriodNs;
      if (laser) {
        in.laser_points_m = Scan({0, 0}, w.Legs(t), {}, kBeamStepRad, kMaxRangeM, kRangeSigmaM, rng);
      } else {
        in.camera_points_m = Scan({0, 0}, {w.Body(t)}, {}, 0.1 * kPi / 180.0, kMaxRangeM, 0.02, rng);
      }
      last = tracker.Update(in);
    }
    ASSERT_EQ(last.Confirmed().size(), 1u) << (laser ? "legs" : "body");
    EXPECT_LT((last.Confirmed()[0].position_m - w.At(74 * 0.04)).norm(), kWalkerPositionTolM);
  }
}

// ---- Filter --------------------------------------------------------------------------------

TEST(TrackFilter, PredictAtIsTheClosedFormConstantVelocityPrediction) {
  Track t;
  t.t_ns = 1'000'000'000;
  t.position_m = {1.0, 2.0};
  t.velocity_mps = {0.5, -1.0};
  t.covariance << 0.04, 0.01, 0.02, 0.0,  //
      0.01, 0.05, 0.0, 0.03,              //
      0.02, 0.0, 0.25, 0.05,              //
      0.0, 0.03, 0.05, 0.36;
  const double q = 1.5, dt = 0.8;
  const TrackPrediction p = PredictAt(t, t.t_ns + SecondsToNs(dt), q);
  EXPECT_NEAR(p.position_m.x(), 1.0 + 0.5 * dt, 1e-12);
  EXPECT_NEAR(p.position_m.y(), 2.0 - 1.0 * dt, 1e-12);
  // Pxx(dt) = Pxx + 2 dt Pxvx + dt^2 Pvxvx + q dt^3 / 3; Pxy(dt) = Pxy + dt (Pxvy + Pyvx) + dt^2 Pvxvy.
  EXPECT_NEAR(p.covariance_m2(0, 0), 0.04 + 2 * dt * 0.02 + dt * dt * 0.25 + q * dt * dt * dt / 3, 1e-12);
  EXPECT_NEAR(p.covariance_m2(1, 1), 0.05 + 2 * dt * 0.03 + dt * dt * 0.36 + q * dt * dt * dt / 3, 1e-12);
  EXPECT_NEAR(p.covariance_m2(0, 1), 0.01 + dt * (0.0 + 0.0) + dt * dt * 0.05, 1e-12);
  EXPECT_NEAR(PredictAt(t, t.t_ns, q).covariance_m2(0, 0), 0.04, 1e-15);
  EXPECT_THROW(PredictAt(t, t.t_ns - 1, q), InternalError);
}

constexpr double kCvVelocityTolMps = 0.08;  // after 3 s of 25 Hz detections, 1 cm range noise
constexpr double kNeesMax = 3.0 * 4.0;      // the state's normalised error stays well within chi2(4)

TEST(TrackFilter, ConstantVelocityTargetConvergesAndItsCovarianceIsHonest) {
  std::mt19937_64 rng(6);
  const Vec2 start(4.0, -1.5), v(-0.6, 0.8);
  Tracker tracker;
  Track last;
  for (int k = 0; k < 75; ++k) {
    const double t = k * 0.04;
    TrackerInput in;
    in.t_ns = k * kScanPeriodNs;
    in.laser_points_m = Scan({0, 0}, {{start + v * t, 0.2}}, {}, kBeamStepRad, kMaxRangeM, kRangeSigmaM, rng);
    const TrackerResult r = tracker.Update(in);
    ASSERT_EQ(r.tracks.size(), 1u);
    last = r.tracks[0];
    const Vec4 err(last.position_m.x() - (start + v * t).x(), last.position_m.y() - (start + v * t).y(),
                   last.velocity_mps.x() - v.x(), last.velocity_mps.y() - v.y());
    EXPECT_LT(err.dot(last.covariance.ldlt().solve(err)), kNeesMax) << "scan " << k;
  }
  EXPECT_LT((last.velocity_mps - v).norm(), kCvVelocityTolMps);
  EXPECT_TRUE(last.confirmed());
  EXPECT_EQ(last.hits, 75);
  EXPECT_NEAR(last.age_s, 74 * 0.04, 1e-9);
  // The prediction 1 s ahead: where the target will be, inside its 3-sigma ellipse.
  const TrackPrediction p = tracker.PredictAt(last, last.t_ns + kNsPerSecond);
  const Vec2 truth = start + v * (74 * 0.04 + 1.0);
  const Vec2 e = p.position_m - truth;
  EXPECT_LT(e.dot(p.covariance_m2.ldlt().solve(e)), 11.8);  // chi2(2) 99.7 %
  EXPECT_GT(p.covariance_m2.trace(), last.position_covariance().trace());
}

// ---- Management ----------------------------------------------------------------------------

TEST(TrackManagement, ConfirmationNeedsMOfNAndAVanishedTrackIsDeletedAfterItsCoastTime) {
  std::mt19937_64 rng(8);
  TrackerOptions o;
  Tracker tracker(o);
  const Circle person{{2.0, 0.0}, 0.2};
  TimeNs t = 0;
  for (int k = 0; k < 25; ++k, t += kScanPeriodNs) {  // 1 s: the velocity has settled
    TrackerInput in;
    in.t_ns = t;
    in.laser_points_m = Scan({0, 0}, {person}, {}, kBeamStepRad, kMaxRangeM, kRangeSigmaM, rng);
    const TrackerResult r = tracker.Update(in);
    ASSERT_EQ(r.tracks.size(), 1u);
    EXPECT_EQ(r.tracks[0].confirmed(), k + 1 >= o.confirm_hits) << "update " << k;
  }
  // The person vanishes: the track coasts for max_coast_confirmed_s (its position sigma stays
  // below max_position_sigma_m meanwhile), then is deleted.
  const TimeNs last_hit = t - kScanPeriodNs;
  for (;; t += kScanPeriodNs) {
    TrackerInput in;
    in.t_ns = t;
    const TrackerResult r = tracker.Update(in);
    const double coast = NsToSeconds(t - last_hit);
    if (coast <= o.max_coast_confirmed_s) {
      ASSERT_EQ(r.tracks.size(), 1u) << coast;
      EXPECT_GT(r.tracks[0].misses, 0);
    } else {
      EXPECT_TRUE(r.tracks.empty()) << coast;
      EXPECT_EQ(r.deleted, 1);
      break;
    }
  }
  // A walker out of the sensors' view (behind the robot): not missed but unseen, the track coasts
  // for max_coast_unseen_s (a standing one, above, does not).
  Tracker behind(o);
  t = 0;
  bool walking = false;
  for (int k = 0; k < 75; ++k, t += kScanPeriodNs) {  // 3 s walking at 0.6 m/s: a moving track
    TrackerInput in;
    in.t_ns = t;
    const Circle walker{{2.0, -0.9 + 0.6 * NsToSeconds(t)}, 0.2};
    in.laser_points_m = Scan({0, 0}, {walker}, {}, kBeamStepRad, kMaxRangeM, kRangeSigmaM, rng);
    const TrackerResult r = behind.Update(in);
    walking = r.tracks.size() == 1 && r.tracks[0].moving;
  }
  ASSERT_TRUE(walking);
  const TimeNs last_seen = t - kScanPeriodNs;
  double kept_for = 0.0;
  for (;; t += kScanPeriodNs) {
    TrackerInput in;
    in.t_ns = t;
    in.in_view = [](const Vec2&) { return false; };
    if (behind.Update(in).tracks.empty()) break;
    kept_for = NsToSeconds(t - last_seen);
    ASSERT_LT(kept_for, 10.0);
  }
  EXPECT_GT(kept_for, o.max_coast_confirmed_s + 0.5);
  EXPECT_LE(kept_for, o.max_coast_unseen_s + 1e-9);
  EXPECT_GT(kept_for, o.max_coast_unseen_s - 0.05) << "deleted by its sigma before max_coast_unseen_s";
  // A flicker (hit, miss, miss, miss) never confirms.
  Tracker flicker(o);
  for (int k = 0; k < 4; ++k) {
    TrackerInput in;
    in.t_ns = k * kScanPeriodNs;
    if (k == 0) in.laser_points_m = Scan({0, 0}, {person}, {}, kBeamStepRad, kMaxRangeM, kRangeSigmaM, rng);
    const TrackerResult r = flicker.Update(in);
    for (const Track& tr : r.tracks) EXPECT_FALSE(tr.confirmed());
    if (k == 3) {
      EXPECT_TRUE(r.tracks.empty()) << "a tentative track that cannot reach M of N is deleted";
    }
  }
}

TEST(TrackManagement, StandingIsNotMovingWalkingIsAndStoppingEndsIt) {
  std::mt19937_64 rng(9);
  Tracker tracker;
  // Stands 3 s, walks 3 s at 0.5 m/s, stands 3 s.
  const auto position = [](double t) {
    const double walk = std::clamp(t - 3.0, 0.0, 3.0);
    return Vec2(3.0, -0.75 + 0.5 * walk);
  };
  bool moving_while_standing = false, maybe_while_standing = false, moving_not_maybe = false;
  double moved_at = -1.0, stopped_at = -1.0, maybe_at = -1.0;
  for (int k = 0; k < 225; ++k) {
    const double t = k * 0.04;
    TrackerInput in;
    in.t_ns = k * kScanPeriodNs;
    in.laser_points_m = Scan({0, 0}, {{position(t), 0.2}}, {}, kBeamStepRad, kMaxRangeM, kRangeSigmaM, rng);
    const TrackerResult r = tracker.Update(in);
    ASSERT_EQ(r.tracks.size(), 1u);
    const bool moving = r.tracks[0].moving;
    if (t < 3.0 && moving) moving_while_standing = true;
    if (t < 3.0 && r.tracks[0].maybe_moving) maybe_while_standing = true;
    if (moving && !r.tracks[0].maybe_moving) moving_not_maybe = true;
    if (t >= 3.0 && maybe_at < 0 && r.tracks[0].maybe_moving) maybe_at = t;
    if (t >= 3.0 && moved_at < 0 && moving) moved_at = t;
    if (t >= 6.0 && stopped_at < 0 && !moving) stopped_at = t;
  }
  EXPECT_FALSE(moving_while_standing);
  EXPECT_GT(moved_at, 3.0);
  // 0.35 m at 0.5 m/s (moving_min_displacement_m) + 0.3 s of evidence (moving_on_duration_s) + lag.
  EXPECT_LT(moved_at, 4.5) << "moving within 1.5 s of starting to walk";
  // maybe_moving (what the planner already avoids): never while standing, always when moving,
  // and earlier: 0.15 m (early_min_displacement_m) at 0.5 m/s is 0.4 s sooner than 0.35 m.
  EXPECT_FALSE(maybe_while_standing);
  EXPECT_FALSE(moving_not_maybe);
  EXPECT_GT(maybe_at, 3.0);
  EXPECT_LT(maybe_at, moved_at - 0.25)
      << "maybe_moving at " << maybe_at << " s, moving at " << moved_at << " s";
  EXPECT_GT(stopped_at, 6.0);
  EXPECT_LT(stopped_at, 7.5) << "not moving within 1.5 s of stopping";
}

// The moving evidence counts only at hits no more than moving_max_hit_gap_s apart. The same walk
// (0.8 m/s after 1.5 s standing) seen in every scan becomes moving; seen once every 0.5 s (each
// hit a re-acquisition after a coast, as a coasting prediction that lands on the next cylinder of
// a forest) it is never moving nor maybe moving: before the rule its evidence held "at every hit
// for moving_on_duration_s" across the gaps, with two hits (BARN world 243's phantom walker).
TEST(TrackManagement, EvidenceCountsOnlyAtHitsCloseInTimeNotAcrossCoasts) {
  for (const int every : {1, 12}) {
    std::mt19937_64 rng(5);
    Tracker tracker;
    bool moving = false, maybe = false, tracked_while_walking = false;
    for (int k = 0; k < 125; ++k) {
      const double t = k * 0.04;
      TrackerInput in;
      in.t_ns = k * kScanPeriodNs;
      const bool seen = t < 1.5 || k % every == 0;
      if (seen)
        in.laser_points_m = Scan({0, 0}, {{Vec2(3.0, -1.0 + 0.8 * std::max(0.0, t - 1.5)), 0.2}}, {},
                                 kBeamStepRad, kMaxRangeM, kRangeSigmaM, rng);
      const TrackerResult r = tracker.Update(in);
      for (const Track& tr : r.tracks) {
        if (!tr.confirmed()) continue;
        if (t > 2.5) tracked_while_walking = true;
        moving = moving || tr.moving;
        maybe = maybe || tr.maybe_moving;
      }
    }
    EXPECT_TRUE(tracked_while_walking) << "hit every " << every << " scans";
    EXPECT_EQ(moving, every == 1) << "hit every " << every << " scans";
    EXPECT_EQ(maybe, every == 1) << "hit every " << every << " scans";
  }
}

// A static object whose detection changes composition: a leg (0.05 m) seen alone for 2 s, then
// with a larger part beside it (a table top's edge the camera sees, here a 0.2 m post 0.3 m
// away): one detection of ~0.27 m (the paper corridor's table: 0.05 -> 0.35 m) whose centre is
// 0.25 m off the leg's. The track takes the new
// centre without a velocity from the jump: never moving nor maybe moving (before the rule the
// jump gave ~0.6 m/s and the early evidence; the paper corridor's seed 8 made way for it).
TEST(TrackManagement, ADetectionThatChangesSizeMovesTheTrackNotItsVelocity) {
  for (const double jump_m : {0.2, 1e9}) {
    TrackerOptions o;
    o.max_radius_jump_m = jump_m;
    std::mt19937_64 rng(6);
    Tracker tracker(o);
    bool maybe = false, one_track_on_both = false;
    double max_speed = 0.0;
    for (int k = 0; k < 150; ++k) {
      const double t = k * 0.04;
      std::vector<Circle> parts = {{Vec2(3.0, 0.0), 0.05}};
      if (t >= 2.0) parts.push_back({Vec2(3.0, 0.3), 0.2});
      TrackerInput in;
      in.t_ns = k * kScanPeriodNs;
      in.laser_points_m = Scan({0, 0}, parts, {}, kBeamStepRad, kMaxRangeM, kRangeSigmaM, rng);
      const TrackerResult r = tracker.Update(in);
      for (const Track& tr : r.tracks) {
        if (!tr.confirmed()) continue;
        maybe = maybe || tr.maybe_moving;
        if (t >= 2.0) max_speed = std::max(max_speed, tr.velocity_mps.norm());
        if (t >= 3.0 && tr.radius_m > 0.25 && tr.position_m.y() > 0.2) one_track_on_both = true;
      }
    }
    if (jump_m < 1.0) {
      EXPECT_TRUE(one_track_on_both) << "the leg and the part beside it are one detection";
      EXPECT_FALSE(maybe);
      EXPECT_LT(max_speed, 0.3);
    } else {
      EXPECT_TRUE(maybe) << "without the rule the jump is a walk (the test's premise)";
    }
  }
}

TEST(TrackManagement, AnUnconfirmedWalkIsNotPredictedOnceItsTrackCoastsButAWalkerIs) {
  // A track that met the early moving conditions at its last hit (maybe_moving) and is then no
  // longer seen stays a predicted moving obstacle for maybe_moving_coast_s (default 0: only while
  // hit), then not: that velocity came from a few hits (a static cylinder's centre shifting with
  // the robot's viewpoint gives the same), extrapolated into a phantom. A track declared moving is
  // kept predicted while it coasts.
  for (const double grace_s : {0.0, 0.3}) {
    TrackerOptions o;
    o.maybe_moving_coast_s = grace_s;
    for (const double walk_s : {0.3, 2.0}) {
      std::mt19937_64 rng(4);
      Tracker tracker(o);
      const double stand_s = 1.5, speed = 0.8;
      bool maybe_before_vanishing = false, moving_before_vanishing = false;
      bool maybe_within_grace = false, maybe_after_grace = false, not_maybe_after_grace = false;
      int coasting_updates = 0;
      double last_seen = 0.0;
      for (int k = 0; k < 100; ++k) {
        const double t = k * 0.04;
        const double walked = std::clamp(t - stand_s, 0.0, walk_s);
        const bool seen = t < stand_s + walk_s;
        TrackerInput in;
        in.t_ns = k * kScanPeriodNs;
        if (seen)
          in.laser_points_m = Scan({0, 0}, {{Vec2(3.0, -0.5 + speed * walked), 0.2}}, {}, kBeamStepRad,
                                   kMaxRangeM, kRangeSigmaM, rng);
        const TrackerResult r = tracker.Update(in);
        if (r.tracks.empty()) continue;
        const Track& tr = r.tracks[0];
        if (seen) {
          maybe_before_vanishing = tr.maybe_moving;
          moving_before_vanishing = tr.moving;
          last_seen = t;
        } else if (tr.misses > 0) {
          ++coasting_updates;
          const bool in_grace = t - last_seen <= grace_s + 1e-9;
          if (in_grace && tr.maybe_moving) maybe_within_grace = true;
          if (!in_grace && tr.maybe_moving) maybe_after_grace = true;
          if (!in_grace && !tr.maybe_moving) not_maybe_after_grace = true;
        }
      }
      const std::string what =
          "grace " + std::to_string(grace_s) + " s, walk " + std::to_string(walk_s) + " s";
      ASSERT_TRUE(maybe_before_vanishing) << what;
      ASSERT_GT(coasting_updates, 10) << what;
      if (grace_s > 0.0) {
        EXPECT_TRUE(maybe_within_grace) << what << ": a few scans' occlusion ended the prediction";
      }
      if (walk_s < 1.0) {
        EXPECT_FALSE(moving_before_vanishing) << what << ": 0.24 m walked, only the early evidence";
        EXPECT_FALSE(maybe_after_grace)
            << what << ": the unconfirmed walk went on being predicted while unseen";
        EXPECT_TRUE(not_maybe_after_grace) << what;
      } else {
        EXPECT_TRUE(moving_before_vanishing) << what;
        EXPECT_TRUE(maybe_after_grace) << what << ": a walker's track is predicted while it coasts";
      }
    }
  }
}

TEST(TrackTracker, OptionsNameTheFieldAndTimeMustIncrease) {
  TrackerOptions o;
  o.gate_chi2 = 0.0;
  EXPECT_NE(InputErrorOf([&] { Tracker t(o); }).find("gate_chi2"), std::string::npos);
  o = {};
  o.moving_off_speed_mps = 0.5;
  EXPECT_NE(InputErrorOf([&] { Tracker t(o); }).find("moving_off_speed_mps"), std::string::npos);
  o = {};
  o.detection.cluster_gap_m = -1.0;
  EXPECT_NE(InputErrorOf([&] { Tracker t(o); }).find("cluster_gap_m"), std::string::npos);
  o = {};
  o.confirm_window = 2;
  EXPECT_NE(InputErrorOf([&] { Tracker t(o); }).find("confirm_window"), std::string::npos);
  o = {};
  o.early_min_displacement_m = o.moving_min_displacement_m + 0.01;
  EXPECT_NE(InputErrorOf([&] { Tracker t(o); }).find("early_min_displacement_m"), std::string::npos);
  o = {};
  o.maybe_moving_coast_s = -0.1;
  EXPECT_NE(InputErrorOf([&] { Tracker t(o); }).find("maybe_moving_coast_s"), std::string::npos);
  o = {};
  o.moving_max_hit_gap_s = 0.0;
  EXPECT_NE(InputErrorOf([&] { Tracker t(o); }).find("moving_max_hit_gap_s"), std::string::npos);
  o = {};
  o.max_radius_jump_m = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(InputErrorOf([&] { Tracker t(o); }).find("max_radius_jump_m"), std::string::npos);
  Tracker tracker;
  TrackerInput in;
  in.t_ns = 100;
  tracker.Update(in);
  EXPECT_NE(InputErrorOf([&] { tracker.Update(in); }).find("not after the previous"), std::string::npos);
}

TEST(TrackRecords, ScanPointsAndRowsFollowTheTracks) {
  io::ScanRecord scan;
  scan.angle_min_rad = -kPi / 2;
  scan.angle_increment_rad = kPi / 2;
  scan.range_min_m = 0.1;
  scan.range_max_m = 10.0;
  scan.ranges_m = {1.0f, std::numeric_limits<float>::infinity(), 2.0f};
  const auto pts = ScanPoints(scan, Pose2{1.0, 1.0, kPi / 2});
  ASSERT_EQ(pts.size(), 2u);
  EXPECT_LT((pts[0] - Vec2(2.0, 1.0)).norm(), 1e-12);  // beam -90 deg of a laser facing +y: +x
  EXPECT_LT((pts[1] - Vec2(-1.0, 1.0)).norm(), 1e-12);
  TrackerResult r;
  Track a, b;
  a.id = 4;
  b.id = 2;
  b.state = TrackState::kConfirmed;
  b.moving = true;
  b.position_m = {1, 2};
  b.covariance(0, 2) = b.covariance(2, 0) = 0.3;
  r.tracks = {a, b};
  EXPECT_EQ(ToRecords(r, true).size(), 1u);
  const auto rows = ToRecords(r, false);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].id, 2);
  EXPECT_TRUE(rows[0].moving && rows[0].confirmed);
  EXPECT_EQ(rows[0].covariance(2, 0), 0.3);
  EXPECT_FALSE(rows[1].confirmed);
}

}  // namespace
}  // namespace fusion::track
