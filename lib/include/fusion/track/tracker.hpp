#pragma once
// Tracking people (moving obstacles) from the sensors only: detection (fusion/track/detect.hpp),
// then, per scan,
//  * prediction of every track to the scan's time by a constant-velocity model, white
//    acceleration noise of spectral density accel_density (Q = q [dt^3/3 I, dt^2/2 I; dt^2/2 I, dt I]);
//  * association: detections within the Mahalanobis gate of a track's predicted position
//    (d^2 = nu' S^-1 nu <= gate_chi2, S = H P H' + R) are candidates; the assignment is the
//    global nearest neighbour, the minimum total d^2 over one-to-one pairings (Hungarian method);
//  * a Kalman update of each assigned track (Joseph form), measurement noise measurement_sigma_m
//    per axis;
//  * birth of a tentative track at each unassigned detection (unless it is within
//    min_birth_separation_m of a live track), confirmation when it was hit in confirm_hits of its
//    last confirm_window updates, deletion of a tentative track that can no longer be confirmed
//    and of any track not hit for longer than its coast time or whose position sigma exceeds
//    max_position_sigma_m, and of the younger of two tracks that have merged (same place, same
//    velocity);
//  * the moving decision, with hysteresis: a track at least moving_min_age_s old becomes
//    moving, at an update that hit it, when its speed exceeds moving_on_speed_mps *and* it moved
//    moving_min_displacement_m from where it was hit moving_window_s ago (or at birth) *and* its detection
//    lies in space that was free a moment ago: at most max_persistent_fraction of its points on persistent
//    cells (a decaying per-cell memory of the hits, in the pose frame, as leg trackers keep a local occupancy
//    grid: a chair's legs are hit for seconds on end, a walker's cells for a fraction of a second); it stops
//    being moving when its speed drops below moving_off_speed_mps or when it is hit by a detection on
//    persistent cells (it stopped, or slid onto structure). A coasting track never becomes moving. The
//    conditions must hold at every hit for moving_on_duration_s before the track is declared moving, at hits
//    no more than moving_max_hit_gap_s apart (a track re-acquired after a longer coast starts anew).
//
// Frames and units: every position and velocity is in the pose frame (the frame of the robot's
// pose: map or odom), metres and metres per second; times are log-clock nanoseconds. No
// simulator truth is read: only points.
#include <cstdint>
#include <unordered_map>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "fusion/core/time.hpp"
#include "fusion/core/types.hpp"
#include "fusion/track/detect.hpp"

namespace fusion::track {

using Mat2 = Eigen::Matrix2d;
using Vec4 = Eigen::Vector4d;

struct TrackerOptions {
  DetectionOptions detection;            ///< segmentation, wall rejection, leg pairing
  double accel_density = 1.0;            ///< m^2/s^3; white-acceleration spectral density of the constant-velocity model (a walker changing speed by ~1 m/s within ~1 s)
  double measurement_sigma_m = 0.08;     ///< metres, per axis; a detection's position error (legs swing about the body's centre)
  double initial_speed_sigma_mps = 1.0;  ///< m/s, per axis; velocity uncertainty of a new track (people walk at 0..1.5 m/s)
  double gate_chi2 = 9.21;               ///< squared Mahalanobis gate (chi-square, 2 dof, 99 %)
  double max_association_distance_m = 1.0;  ///< metres; no detection further than this from a track's prediction is associated with it, whatever its covariance
  double min_birth_separation_m = 0.4;   ///< metres; no new track is born this close to a live track
  int confirm_hits = 3;                  ///< updates; a tentative track is confirmed after this many hits ...
  int confirm_window = 5;                ///< ... within its last this many updates (M of N)
  double max_coast_tentative_s = 0.3;    ///< seconds; a tentative track not hit for longer is deleted
  /// seconds; a confirmed track missed for longer while predicted inside the sensors' view is deleted
  double max_coast_confirmed_s = 1.0;
  /// seconds; a confirmed track not hit for longer is deleted wherever it is: time a (maybe)
  /// moving track is predicted outside the sensors' field of view (TrackerInput::in_view; a person
  /// behind the robot is not missed but not looked at) does not count towards max_coast_confirmed_s
  /// (>= max_coast_confirmed_s; while unseen, max_position_sigma_m does not apply: this does).
  double max_coast_unseen_s = 3.0;
  /// metres; a track whose position 1-sigma (largest axis) exceeds this while in view is deleted
  double max_position_sigma_m = 1.0;
  double merge_distance_m = 0.3;         ///< metres; two tracks closer than this ...
  double merge_speed_difference_mps = 0.4;  ///< ... whose velocities differ by less than this are one: the younger is deleted
  double moving_on_speed_mps = 0.3;      ///< m/s; speed above which a track may become moving
  double moving_off_speed_mps = 0.15;    ///< m/s; speed below which a moving track stops being moving
  double moving_window_s = 1.5;          ///< seconds; window of the displacement test
  double moving_min_age_s = 1.0;         ///< seconds; a younger track is never moving (a new track's first velocities come from few, possibly mismatched, detections; the persistence memory of a newly seen chair needs this long to fill)
  double moving_on_duration_s = 0.3;     ///< seconds; the conditions for becoming moving must hold at every hit for this long (a mismatched detection's velocity spike decays faster)
  /// seconds; the moving evidence (and the early one) counts only at hits no more than this apart:
  /// a track hit again after a longer coast starts its evidence anew. A coasting prediction that
  /// lands on the next static obstacle gives a jump and a velocity the filter takes for a walk:
  /// in BARN's forest of cylinders a track coasted 0.8 s at 2.4 m/s, was hit by another cylinder,
  /// and its "every hit for moving_on_duration_s" held vacuously across the gap (one hit): a
  /// phantom walker the navigator made way for. 0.25 s lets a 10 Hz laser miss a scan or two.
  double moving_max_hit_gap_s = 0.25;
  /// metres; a detection whose radius differs from its track's by more than this is the object
  /// seen in another composition (a table leg, then the leg with the table top's edge beside it:
  /// 0.05 -> 0.35 m, the centre 0.17 m away, taken for a 0.6 m/s walk and made way for in the
  /// paper corridor's seed 8): the track takes its centre without a velocity from the jump and
  /// the hit is no moving evidence (a walker's legs alone, a pair and a body differ by < 0.2 m)
  double max_radius_jump_m = 0.2;
  double moving_min_displacement_m = 0.35;  ///< metres; a track becomes moving only if it moved this far within the window (more than a furniture group's centre jumps when its legs are occluded in turn: ~0.2-0.3 m)
  /// metres; a track that meets every moving condition at a hit but with only this displacement
  /// is maybe_moving (see maybe_moving_coast_s): a planner may already treat it as a moving obstacle
  /// (caution costs little),
  /// while its map evidence is cleared only once it is moving (a chair whose centre jumps, taken
  /// for a walker, must not be erased). Must be <= moving_min_displacement_m.
  double early_min_displacement_m = 0.15;
  /// seconds; a track maybe_moving by the early evidence alone (not moving) stays so for this long
  /// after its last hit, then not until it is hit again: its velocity, from a few hits, is then
  /// only an extrapolation (a static cylinder whose centre shifted with the robot's viewpoint,
  /// coasted for seconds, was a phantom walker the navigator made way for). 0: only while hit.
  /// Measured (BARN-2D Jackal at 1 m/s, 300 worlds; people scenarios, fused, 40 runs): 0 gives
  /// 90.3 % / 3.0 % collisions and 35/40; 0.3 s gives 87.3 % / 7.0 % and 36/40; unbounded (the
  /// rule before) 79.0 % / 14.7 % and 36/40. >= 0.
  double maybe_moving_coast_s = 0.0;
  double persistence_cell_m = 0.1;       ///< metres; cell of the persistence memory (pose frame)
  double persistence_rise_s = 1.0;       ///< seconds; time constant with which a cell hit in every scan becomes persistent (p -> 1)
  double persistence_decay_s = 3.0;      ///< seconds; time constant with which a cell no longer hit forgets (p -> 0)
  double persistent_level = 0.5;         ///< 0..1; a cell above this is persistent (a chair leg, a wall: hit for seconds on end)
  double max_persistent_fraction = 0.5;  ///< 0..1; a track whose detection has more of its points on persistent cells may not become moving (static structure whose centre jumps as its parts are occluded)
  double radius_smoothing = 0.2;         ///< 0..1; weight of a new detection's radius in the track's radius (exponential average)
  void Validate() const;                 ///< Error (kInvalidInput) naming the broken field
};

enum class TrackState { kTentative, kConfirmed };

/// One tracked object at the time of the update that returned it.
struct Track {
  std::int64_t id = -1;                       ///< unique within a Tracker, increasing with birth order
  TimeNs t_ns = 0;                            ///< time of the state
  Vec2 position_m = Vec2::Zero();             ///< pose frame, metres
  Vec2 velocity_mps = Vec2::Zero();           ///< pose frame, metres per second
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Identity();  ///< of (x, y, vx, vy): m^2, m^2/s, m^2/s^2
  double radius_m = 0.0;                      ///< smoothed radius of its detections, metres
  TrackState state = TrackState::kTentative;
  bool moving = false;                        ///< the moving decision (see the file comment)
  /// moving, or its conditions met with early_min_displacement_m at its last hit, at most
  /// maybe_moving_coast_s ago
  bool maybe_moving = false;
  double age_s = 0.0;                         ///< seconds since birth
  int hits = 0;                               ///< updates it was associated with a detection (birth included)
  int misses = 0;                             ///< consecutive updates without a detection (0 when hit by this one)
  std::uint8_t sources = 0;                   ///< SourceFlags of its last detection

  bool confirmed() const { return state == TrackState::kConfirmed; }
  Mat2 position_covariance() const { return covariance.topLeftCorner<2, 2>(); }
  Mat2 velocity_covariance() const { return covariance.bottomRightCorner<2, 2>(); }
};

/// A track's predicted position and its covariance at a time.
struct TrackPrediction {
  TimeNs t_ns = 0;
  Vec2 position_m = Vec2::Zero();             ///< pose frame, metres
  Mat2 covariance_m2 = Mat2::Zero();          ///< position covariance, m^2 (grows with dt: velocity uncertainty and process noise)
};

/// The constant-velocity prediction of `track` to t_ns >= track.t_ns with process noise of
/// spectral density accel_density (m^2/s^3). A time before the track's is a bug (InternalError).
TrackPrediction PredictAt(const Track& track, TimeNs t_ns, double accel_density);

/// What one Update reads.
struct TrackerInput {
  TimeNs t_ns = 0;                      ///< time of the scan
  Pose2 robot_pose;                     ///< base_link in the pose frame
  std::vector<Vec2> laser_points_m;     ///< the scan's returns, pose frame, metres
  std::vector<Vec2> camera_points_m;    ///< the depth cameras' points in the height band on the floor plane, pose frame (may be empty)
  StaticQuery is_static;                ///< optional static-map query: points on known static structure are not people
  /// Optional: whether a pose-frame point lies inside the sensors' field of view (see
  /// TrackerOptions::max_coast_unseen_s). Unset: everywhere.
  std::function<bool(const Vec2& p_pose)> in_view;
};

/// What one Update returns.
struct TrackerResult {
  TimeNs t_ns = 0;
  std::vector<Track> tracks;            ///< every live track (tentative and confirmed), by id
  std::vector<Detection> detections;    ///< this scan's detections
  int segments = 0;                     ///< segments cut from the points
  int rejected_segments = 0;            ///< ... rejected as noise or structure
  int static_points = 0;                ///< points dropped by the static-map query
  int associated = 0;                   ///< detections associated with a track
  int born = 0;                         ///< tracks born by this update
  int deleted = 0;                      ///< tracks deleted by this update

  /// The confirmed tracks, optionally only the moving ones.
  std::vector<Track> Confirmed(bool moving_only = false) const;
  /// The confirmed tracks that are maybe_moving (the moving ones among them).
  std::vector<Track> ConfirmedMaybeMoving() const;
};

/// A multi-target tracker. Not thread-safe; one per sensor stream. Updates must come in strictly
/// increasing time (an InputError otherwise: a log whose times go backwards).
class Tracker {
 public:
  /// Throws InputError when the options are invalid.
  explicit Tracker(const TrackerOptions& options = {});

  /// One scan: detection, prediction, association, update, track management (see the file
  /// comment). Cost: detection plus O(t^3) in the tracks (the assignment; t is small).
  TrackerResult Update(const TrackerInput& input);

  /// PredictAt(track, t_ns, options().accel_density).
  TrackPrediction PredictAt(const Track& track, TimeNs t_ns) const;

  const TrackerOptions& options() const { return options_; }

 private:
  /// A live track and what its management needs.
  struct Slot {
    Track track;
    std::uint32_t hit_history = 0;  ///< bit k set when hit k updates ago (bit 0: this update)
    int updates = 0;                ///< updates since birth (birth included)
    TimeNs birth_ns = 0;
    TimeNs last_hit_ns = 0;
    TimeNs moving_evidence_since = -1;  ///< since when the conditions for becoming moving hold (-1: they do not)
    /// This update's hit re-acquires the track: it came after a coast longer than
    /// moving_max_hit_gap_s, or its detection differs in size by more than max_radius_jump_m.
    bool reacquired = false;
    bool in_free_space = false;     ///< this update's detection lies mostly on cells that are not persistent
    /// The moving conditions with early_min_displacement_m held at the last hit.
    bool early_evidence = false;
    TimeNs missed_in_view_ns = 0;  ///< nanoseconds missed while predicted inside the view, since the last hit
    std::vector<std::pair<TimeNs, Vec2>> recent_positions;  ///< filtered positions at its hits within moving_window_s
  };
  void Manage(const TrackerInput& input, TrackerResult& result,
              const std::vector<double>& persistent_fraction, const std::vector<int>& detection_of_slot);
  /// Updates the persistence memory with this scan's points and returns, per detection, the
  /// fraction of its points (those within its radius + a cell) on persistent cells (before this scan).
  std::vector<double> Persistence(const TrackerInput& input, const std::vector<Detection>& detections);

  struct Cell {
    float p = 0.0f;         ///< persistence 0..1 at t_ns
    TimeNs t_ns = 0;        ///< when p was last updated
  };
  std::unordered_map<std::int64_t, Cell> persistence_;
  int scans_since_prune_ = 0;

  TrackerOptions options_;
  std::vector<Slot> slots_;
  std::int64_t next_id_ = 0;
  TimeNs last_t_ns_ = 0;
  bool any_update_ = false;
};

}  // namespace fusion::track
