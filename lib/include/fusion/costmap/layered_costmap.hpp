#pragma once
// The multilayer fusion costmap of Canh et al. ("Multilayer fusion map"): a static layer, a LiDAR
// layer and a camera layer, each cell 0..255 for an occupancy probability of 0..100 %, fused by the
// paper's rule: a cell is FREE only if static == 0 and lidar < 128 and camera < 128.
//
// Layers
//  * static: binary (0 free, 255 occupied) from a map_server map (io::OccupancyGrid), resampled
//    into the costmap grid (an occupied map cell occupies every costmap cell it overlaps, so thin
//    walls survive a coarser costmap); map cells that are unknown (-1) or outside the map are
//    "unknown".
//  * LiDAR: log-odds occupancy. Each beam end (a return) is a hit, the cells the beam crosses
//    before it (Bresenham / Amanatides-Woo DDA over cell boundaries) are misses; a beam without a
//    return (inf, nan, or at/beyond range_max) clears up to `no_return_clear_range_m` and marks
//    nothing; a value below range_min (a sensor error) is ignored. A cell is updated at most once
//    per scan (a hit wins over misses of other beams in the same scan), and log-odds are clamped,
//    so a cell saturated by a person reads free after ceil(max_log_odds / miss_log_odds) scans
//    that see through it (5 with the defaults: 125 ms at the Hokuyo's 40 Hz, 0.5 s at 10 Hz).
//  * camera: the same log-odds update, marked by camera points inside the height band (up to
//    max_mark_range_m; a cell by at least min_mark_points of them in one frame) and cleared by rays inside
//    each camera's frustum 2D footprint, along bearing bins that received depth points, up to min(nearest
//    in-band point, farthest measured point, max_clear_range_m). Cells outside the field of view, beyond what
//    was measured or behind an obstacle are never cleared, so an obstacle that leaves the narrow D435 view as
//    the robot turns stays until seen free. Clearing reaches at least as far as marking (validated), and a
//    point marks only inside the bearing bins, so every cell a camera marks is cleared as soon as
//    that camera sees through it (a camera whose optical axis is vertical has no bearing bins:
//    it neither marks nor clears). Free-space evidence should include pixels measured beyond the
//    marking range (see pipeline::LogReplay): they clear their ray up to max_clear_range_m.
//
// Cost of a sensor cell: cost = floor(255 * p), p = 1 / (1 + exp(-L)); a never-observed cell has
// L = 0 (cost 127) and is flagged unobserved. Log-odds are kept in integer hundredths, so updates
// are exact and a cell returns to precisely L = 0.
//
// Fusion (explicit unknown handling):
//   OCCUPIED if static is occupied, or an observed lidar cell has cost >= 128, or an observed camera
//            cell has cost >= 128;
//   FREE     else if static == 0 (known free: the map is the prior, as in the paper), or static is
//            unknown (no map, map cell -1, outside the map) and at least one sensor layer has
//            observed the cell (then its cost is < 128 by the line above);
//   UNKNOWN  otherwise: no map knowledge and never observed by a sensor.
//
// Window: map-sized (the static map's extent) when a static map is given and `rolling` is false;
// otherwise a square window of `window_m` centred on the robot, moved in whole cells (the overlap
// is kept, new cells start unknown), its origin a multiple of the resolution in the pose frame.
//
// Cost: an update touches only the cells the rays cross and re-fuses only the bounding box of
// what changed; camera points cost one branch-free pass each (bin, distance, marked cell; AVX2
// where the CPU has it, picked at run time, else SSE2; bit-identical) and a scatter into per-bin
// accumulators and a byte grid of marks. Measured in bench/costmap (one 1081-beam scan + two
// 848x480 depth frames into 20 m x 20 m at 5 cm): see bench/README.md.
#include <cstdint>
#include <optional>
#include <vector>

#include "fusion/core/time.hpp"
#include "fusion/core/types.hpp"
#include "fusion/costmap/grid.hpp"
#include "fusion/io/map.hpp"
#include "fusion/io/streams.hpp"

namespace fusion::costmap {

/// Cost of an occupied cell (100 %).
constexpr std::uint8_t kCostOccupied = 255;
/// The paper's threshold: a sensor cell with cost >= 128 is an obstacle.
constexpr std::uint8_t kCostObstacleThreshold = 128;
/// Cost of a sensor cell at the prior (log-odds 0, p = 0.5): floor(255 * 0.5).
constexpr std::uint8_t kCostPrior = 127;

/// State of a fused cell.
enum class CellState : std::uint8_t { kFree = 0, kOccupied = 1, kUnknown = 2 };

/// Log-odds occupancy update of one sensor layer.
struct OccupancyUpdateOptions {
  double hit_log_odds = 0.85;   ///< log-odds added by a hit (0.85: p = 0.70)
  double miss_log_odds = 0.4;   ///< log-odds subtracted by a miss (0.4: p = 0.40)
  double min_log_odds = -1.2;   ///< lower clamp (p = 0.23): 2 hits make a seen-free cell occupied
  double max_log_odds = 2.0;    ///< upper clamp (p = 0.88): 5 misses make an occupied cell free
  /// Throws InputError naming the broken rule (all positive, min < 0 < max, hit > -min / 2 ...).
  void Validate() const;
};

struct LidarLayerOptions {
  OccupancyUpdateOptions update;
  double no_return_clear_range_m = 10.0;  ///< metres cleared along a beam without a return
  double max_mark_range_m = 30.0;         ///< metres; returns beyond mark nothing (clear to there)
  void Validate() const;
};

struct CameraLayerOptions {
  OccupancyUpdateOptions update;
  double min_obstacle_height_m = 0.05;  ///< metres above the floor; lower points are floor
  double max_obstacle_height_m = 1.50;  ///< metres; points above cannot hit the robot (its height)
  double max_mark_range_m = 6.0;        ///< metres (horizontal, from the camera); farther in-band points mark nothing
  /// Metres (horizontal, from the camera); clearing stops there. Must be >= max_mark_range_m, so
  /// that every cell the camera can mark it can also clear while it sees the cell free (with
  /// clearing shorter than marking, a person walking between the two ranges leaves a trail of
  /// obstacles nothing removes). Clearing reaches through the cell at this range.
  double max_clear_range_m = 6.0;
  /// Radians; the widest clearing bearing bin. Narrowed where needed so that the bins' rays lie
  /// at most 0.7 cells apart at max_clear_range_m (every cell up to there is crossed by a ray).
  double clear_bin_rad = 0.005;
  /// A frame marks a cell only when at least this many of its in-band points fall into the cell
  /// (1: any point; the depth noise's near outliers of a dense image mark cells in front of
  /// surfaces: pipeline::PipelineOptions sets it to cloud_stride_px^2), points, 1..255.
  int min_mark_points = 1;
  void Validate() const;
};

/// Instruction sets of the camera points' loop (LayeredCostmapOptions::point_loop_isa).
enum class PointLoopIsa : std::uint8_t { kWidest = 0, kAvx2 = 1, kPortable = 2 };

struct LayeredCostmapOptions {
  double resolution_m = 0.05;  ///< metres per cell
  int static_occupied_percent = 50;  ///< a map cell with occupancy >= this percent is a static obstacle
  double window_m = 20.0;      ///< metres; side of the rolling window
  bool rolling = false;        ///< with a static map: false = map-sized grid, true = window in the map frame
  /// Threads gathering the cameras' points of one update (one camera per thread; 1 = the
  /// caller's thread only). The result is the same for any count (tested). On the paper's robot
  /// (2 cameras, 2 idle cores) 2 runs the two cameras' point loops side by side; on a loaded
  /// machine it gains nothing (bench/README.md). The extra threads are tasks of the process's
  /// TBB pool.
  int camera_threads = 1;
  /// Instruction set of the camera points' loop (x86-64 GCC builds; checked at run time): kWidest
  /// uses AVX-512 or AVX2 where the CPU has them, kAvx2 at most AVX2, kPortable the SSE2 loop.
  /// Every choice gives bit-identical layers (tested); the others exist for tests and benchmarks.
  PointLoopIsa point_loop_isa = PointLoopIsa::kWidest;
  LidarLayerOptions lidar;
  CameraLayerOptions camera;
  void Validate() const;
};

/// One LiDAR scan and where the laser was.
struct ScanObservation {
  Isometry3 T_map_laser = Isometry3::Identity();  ///< laser frame in the pose frame (level mount; an upside-down laser works)
  const io::ScanRecord* scan = nullptr;           ///< ranges in the laser frame; not owned
};

/// One camera's depth points, already in the pose frame, and where the camera was.
struct CameraObservation {
  Isometry3 T_map_cam = Isometry3::Identity();  ///< camera optical frame (z forward) in the pose frame
  double hfov_rad = DegToRad(87.0);             ///< horizontal field of view (bounds the clearing bins)
  /// Measured points, metres, z up from the floor: those inside the height band mark (and bound
  /// the clearing of their bearing), every one is evidence of free space up to it (the floor
  /// included). Not owned.
  const Points3f* points_map = nullptr;
  /// Optional further points that are only evidence of free space, never marks (e.g. every pixel
  /// of the frame when points_map holds only the filtered height band). Not owned.
  const Points3f* free_space_points_map = nullptr;
};

/// Everything measured at one instant.
struct CostmapUpdateInput {
  Pose2 pose_map_base;                        ///< robot pose in the pose frame (moves a rolling window)
  std::vector<ScanObservation> scans;         ///< any number of scans
  std::vector<CameraObservation> cameras;     ///< any number of cameras
};

struct CostmapUpdateSummary {
  bool window_moved = false;      ///< the rolling window shifted (then everything was re-fused)
  std::size_t beams = 0;          ///< LiDAR beams traced
  std::size_t lidar_hits = 0;     ///< LiDAR cells marked
  std::size_t camera_points = 0;  ///< camera points examined
  std::size_t camera_hits = 0;    ///< camera cells marked
  CellBounds fused_bounds;        ///< cells whose fused state was recomputed
};

/// One sensor layer: integer log-odds, the cost derived from them and an observed flag per cell.
struct SensorLayer {
  Grid<std::int16_t> log_odds_centi;  ///< log-odds x 100 (0 = prior)
  Grid<std::uint8_t> cost;            ///< 0..255 = floor(255 p)
  Grid<std::uint8_t> observed;        ///< 1 when any update touched the cell
};

/// The three layers plus the fused grid. Update() with everything measured at one instant; read
/// the layers and the fused grid in between. Not thread-safe for concurrent updates.
class LayeredCostmap {
 public:
  /// Without a static map (or with options.rolling) the grid is a window around `initial_pose`.
  /// Throws InputError when the options are invalid or the static map is empty.
  LayeredCostmap(const LayeredCostmapOptions& options, std::optional<io::OccupancyGrid> static_map,
                 const Pose2& initial_pose_map_base = Pose2{});

  /// Moves the window (rolling), traces the scans, inserts the camera points and re-fuses what changed.
  CostmapUpdateSummary Update(const CostmapUpdateInput& input);

  const LayeredCostmapOptions& options() const { return options_; }
  const GridGeometry& geometry() const { return geometry_; }
  /// The rolling window of n x n cells of `resolution_m` that the costmap takes with base_link at
  /// `position`: origin (floor(position / resolution) - n / 2) * resolution per axis (what the
  /// constructor and every move of a rolling window use).
  static GridGeometry WindowAt(const Vec2& position, int n, double resolution_m);
  bool has_static_map() const { return static_map_.has_value(); }

  /// 0 free, 255 occupied, per cell; `static_known` says where the map knows.
  const Grid<std::uint8_t>& static_cost() const { return static_cost_; }
  const Grid<std::uint8_t>& static_known() const { return static_known_; }
  const SensorLayer& lidar() const { return lidar_; }
  const SensorLayer& camera() const { return camera_; }
  const Grid<CellState>& fused() const { return fused_; }

  /// Fused state at a point of the pose frame; kUnknown outside the grid.
  CellState FusedAt(const Vec2& p_map) const;

  /// A disc of the pose frame (metres).
  struct Disc {
    Vec2 center_m = Vec2::Zero();
    double radius_m = 0.0;
  };
  /// Forgets the sensor layers' obstacle evidence inside the discs (log-odds above the prior back
  /// to the prior: no longer occupied, free once seen free again; free evidence is kept) and
  /// re-fuses them: the robot's pipeline removes what its tracker follows as a moving person,
  /// who then exists only as a predicted, time-indexed obstacle, not as a trail of cells. The
  /// static layer is never touched. Returns the cells that held obstacle evidence.
  std::size_t ClearSensorEvidence(const std::vector<Disc>& discs);

 private:
  void MoveWindow(const Pose2& pose_map_base, CostmapUpdateSummary* summary);
  void PaintStatic(const CellBounds& bounds);
  void Fuse(const CellBounds& bounds);

  LayeredCostmapOptions options_;
  std::optional<io::OccupancyGrid> static_map_;
  GridGeometry geometry_;
  Grid<std::uint8_t> static_cost_, static_known_;
  SensorLayer lidar_, camera_;
  Grid<CellState> fused_;
  // Per-update stamps (a cell is updated once per scan / camera frame) and the cost look-up.
  std::vector<std::uint8_t> stamp_;
  std::uint8_t stamp_id_ = 0;
  std::vector<std::uint8_t> cost_lut_;
  int lut_offset_ = 0;
  std::vector<Vec2> beam_dir_;           // scan beam directions (scratch)
  std::vector<double> ray_clear_;        // clearing range of each ray of a fan (scratch)

  // One camera frame's clearing bins and the box of cells it can mark.
  struct CameraFrame {
    Vec2 origin{0.0, 0.0}, fwd{1.0, 0.0}, left{0.0, 1.0};  // in the pose frame
    double t_max = 0.0, dt = 0.0;  // bins uniform in tan(bearing) over [-t_max, t_max), dt wide
    int bins = 0;
    int box_col0 = 0, box_row0 = 0, box_w = 0, box_h = 0;
  };
  // What one camera's points say, gathered without touching the layers (so cameras can be gathered
  // in parallel). Kept between updates to avoid reallocation.
  struct CameraScratch {
    CameraFrame frame;
    std::vector<std::int32_t> acc;       // interleaved per-bin (nearest in-band, minus farthest) accumulators, float bits
    std::vector<float> near_sq, far_sq;  // per bin, squared horizontal metres
    std::vector<std::uint8_t> hits;      // marked cells of the box (+ a dump cell); all zero between updates
    std::vector<Vec2> bin_cos_sin;       // (cos, sin) of each bin's bearing (they depend only on the bins)
    double cos_sin_dt = 0.0, cos_sin_t_max = 0.0;  // the bins (dt, t_max) bin_cos_sin is for
    std::vector<Vec2> bin_dir;
    std::vector<std::uint8_t> clear_end_cell;
  };
  static CameraFrame CameraFrameOf(const CameraObservation& obs, const CameraLayerOptions& o, const GridGeometry& g);
  static void GatherCameraEvidence(const CameraObservation& obs, const CameraLayerOptions& o, const GridGeometry& g,
                                   PointLoopIsa isa, CameraScratch* s);
  std::vector<CameraScratch> camera_scratch_;
};

}  // namespace fusion::costmap
