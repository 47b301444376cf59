#pragma once
// People detection from 2D obstacle points: the first half of the tracker (fusion/track/tracker.hpp),
// public so that callers and tests can see what the tracker was fed.
//
// Frames and units: every point is in the *pose frame* (the frame of the robot's pose, e.g. map or
// odom), metres. The pipeline, in order:
//  1. points on known static structure (DetectionInput::is_static) are dropped;
//  2. the laser points and the camera points are each cut into segments: single-linkage
//     Euclidean clusters (two points closer than cluster_gap_m are in one segment), in the
//     pose frame;
//  3. segments that cannot be part of a person are rejected: too few points, longer than
//     max_segment_length_m, long and thin (a wall, a table edge: length >= wall_min_length_m
//     and thickness/length below wall_max_thickness_ratio), or deeper along the line of sight
//     than wide across it (a wall seen at grazing incidence, whose beams' hits slide along it as
//     the robot moves: the visible half of a round body is half as deep as it is wide);
//  4. each segment's centre is the centre of the circle its points lie on, seen from the robot:
//     the points of a vertical cylinder of radius r seen from afar are uniform across its chord
//     (beams are uniform in angle), so their mean lies pi/4 r in front of the axis. The centre
//     is the centroid moved pi/4 r away from the robot, r half the segment's width across the
//     line of sight;
//  5. segments whose centres are all within max_group_distance_m of each other (complete
//     linkage, closest pairs first) and that reach no further than max_person_radius_m from
//     their common centre are one person: two legs in the LiDAR and the body in a depth camera end as ONE
//     detection. Its position is the mean of the laser segments' centres and the camera
//     segments' centres, each source counting once (two legs average to the body; a body arc
//     seen by both sensors counts twice).
#include <cstdint>
#include <functional>
#include <vector>

#include "fusion/core/types.hpp"

namespace fusion::track {

/// Which sensors saw a segment or a detection (bit flags).
enum SourceFlags : std::uint8_t { kSourceLaser = 1, kSourceCamera = 2 };

/// Options of the detection stage (part of TrackerOptions).
struct DetectionOptions {
  double cluster_gap_m = 0.13;             ///< metres; points closer than this join one segment (a leg gap is wider at walking stride, the points of one leg are closer)
  int min_segment_points = 3;              ///< points; smaller segments are noise
  double max_segment_length_m = 0.8;       ///< metres; a segment longer than this along its main axis is structure, not a person part
  double wall_min_length_m = 0.2;          ///< metres; a segment at least this long ...
  double wall_max_thickness_ratio = 0.15;  ///< ... whose spread across its main axis is below this fraction of the spread along it is a straight edge (wall), not a body arc (~0.4) or a leg (~0.4)
  double max_depth_to_width = 0.8;         ///< a segment deeper along the line of sight than this times its width across it (plus depth_noise_m) is a surface seen at grazing incidence: the visible half of a round body is half as deep as it is wide
  double depth_noise_m = 0.05;             ///< metres; allowance for range noise in the depth test
  double max_group_distance_m = 0.55;      ///< metres; segment centres all within this of each other are one person (two legs at full stride: ~0.5 m)
  double min_radius_m = 0.05;              ///< metres; a detection's radius is at least this
  double max_person_radius_m = 0.4;        ///< metres; groups are merged only while they reach no further than this from their centre (two people side by side stay two), and a segment reaching further alone is rejected
  void Validate() const;                   ///< Error (kInvalidInput) naming the broken field
};

/// One segment (a cluster of one sensor's points).
struct Segment {
  Vec2 centroid_m = Vec2::Zero();  ///< mean of its points, pose frame, metres
  Vec2 centre_m = Vec2::Zero();    ///< the circle centre (see the file comment), pose frame, metres
  double radius_m = 0.0;           ///< half its width across the line of sight, metres
  double length_m = 0.0;           ///< extent along its main axis, metres
  double depth_m = 0.0;            ///< extent along the line of sight, metres
  double thickness_ratio = 0.0;    ///< spread across / spread along its main axis (standard deviations)
  int points = 0;
  std::uint8_t source = kSourceLaser;
  bool rejected = false;           ///< too small, too long or a straight edge
};

/// One person candidate: a group of segments.
struct Detection {
  Vec2 position_m = Vec2::Zero();  ///< pose frame, metres
  double radius_m = 0.0;           ///< metres: how far its segments reach from position_m
  int points = 0;                  ///< points of all its segments
  int segments = 0;
  std::uint8_t sources = 0;        ///< SourceFlags of its segments
};

/// True when a pose-frame point lies on known static structure (a static map's occupied cell).
using StaticQuery = std::function<bool(const Vec2& p_pose)>;

/// What the detector reads. Spans are not owned.
struct DetectionInput {
  Vec2 viewpoint_m = Vec2::Zero();          ///< the robot's position in the pose frame (the sensors' common viewpoint), metres
  const std::vector<Vec2>* laser_points_m = nullptr;   ///< the scan's returns in the pose frame (may be null)
  const std::vector<Vec2>* camera_points_m = nullptr;  ///< the depth cameras' points in the height band, projected to the floor, pose frame (may be null)
  StaticQuery is_static;                    ///< optional; points it accepts are dropped
};

struct DetectionResult {
  std::vector<Segment> segments;      ///< every segment, rejected ones included
  std::vector<Detection> detections;  ///< the person candidates
  int static_points = 0;              ///< points dropped as static structure
};

/// Runs steps 1-5 above. Cost: O(n log n) in the points (a sorted grid of cluster_gap_m cells) +
/// O(s^2) in the surviving segments. Throws InputError when the options are invalid.
DetectionResult DetectPeople(const DetectionInput& input, const DetectionOptions& options);

}  // namespace fusion::track
