#pragma once
// The camera graph of a multi-camera calibration and its initialisation.
//
// Nodes are the cameras and the target poses of each instant (one per rigid target seen at that
// instant); every detection (a camera seeing a target at an instant) is an edge carrying its PnP
// hypotheses. Two cameras that see the same target at the same instant are linked through that
// target node; all such links between a pair of cameras are fused into one relative pose by a
// consensus over the planar two-fold ambiguity followed by a robust SE(3) mean. Every camera's
// T_ref_cam is then the composition along the best-conditioned chain to the reference
// (Dijkstra over the fused edges, cost = the edge's variance), so cameras that never see a target
// together with the reference are reached through others. Finally every target node gets the
// initial pose that best explains all its detections.
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "fusion/calib/observation.hpp"
#include "fusion/calib/pnp.hpp"
#include "fusion/core/camera.hpp"
#include "fusion/core/types.hpp"

namespace fusion::calib {

/// One image of the calibration: which camera (index into the camera list), which instant
/// (index of the synchronised time slot), what was detected and the PnP of each target.
struct CalibView {
  int camera = -1;
  int instant = -1;
  ImageObservation image;
  std::vector<PnpResult> pnp;  ///< one per image.targets entry (same order)
};

/// A target node: (instant, target_id).
using TargetKey = std::pair<int, int>;

struct RobustMeanOptions {
  /// Samples further than this many robust sigmas (1.4826 MAD) from the mean are outliers.
  double outlier_sigmas = 3.0;
  /// Never reject a sample closer than this to the mean (degrees / metres): noise floors.
  double min_rotation_gate_deg = 0.5;
  double min_translation_gate_m = 0.01;
  int max_iterations = 10;  ///< re-estimation rounds (>= 1)
  void Validate() const;
};

struct RobustMeanResult {
  bool ok = false;
  Isometry3 mean = Isometry3::Identity();
  std::vector<bool> inlier;  ///< per sample
  int inliers = 0;
  double rms_rotation_deg = 0.0;     ///< inlier spread about the mean
  double rms_translation_m = 0.0;
};

/// Chordal L2 mean on SE(3) (rotation: SVD projection of the summed matrices; translation: mean)
/// with iterative outlier rejection. Samples must be non-empty.
RobustMeanResult RobustMeanSe3(const std::vector<Isometry3>& samples, const RobustMeanOptions& options = {});

struct GraphOptions {
  /// Consensus gate between candidate relative poses of a camera pair (degrees / metres): a
  /// candidate supports another within both gates. Mirrored planar poses are tens of degrees
  /// apart; single-view noise of a small marker is a few degrees.
  double consensus_rotation_deg = 6.0;
  double consensus_translation_m = 0.15;
  /// A camera pair needs this many consistent shared target nodes to become an edge (>= 1).
  int min_shared_targets = 1;
  /// Floors of the per-sample spread used in an edge's variance (degrees / metres), so an edge
  /// of a single sample is not infinitely trusted.
  double rotation_floor_deg = 1.5;
  double translation_floor_m = 0.006;
  /// Reprojection errors are capped at this when scoring a target node's initial pose (pixels).
  double score_cap_px = 20.0;
  RobustMeanOptions mean;  ///< fusing the samples of an edge
  void Validate() const;
};

/// A fused camera-to-camera edge.
struct CameraEdge {
  int from = -1, to = -1;  ///< camera indices
  Isometry3 T_from_to = Isometry3::Identity();
  int shared_targets = 0;  ///< target nodes seen by both
  int inliers = 0;         ///< consistent after ambiguity resolution and robust averaging
  double rms_rotation_deg = 0.0;
  double rms_translation_m = 0.0;
  double variance = 0.0;  ///< Dijkstra cost (rad^2 + m^2, over the inlier count)
};

struct GraphResult {
  bool ok = false;
  std::vector<Isometry3> T_ref_cam;     ///< per camera (reference: identity)
  std::vector<std::vector<int>> chain;  ///< per camera: camera indices from the reference to it
  std::vector<CameraEdge> edges;        ///< all fused edges (both directions are one edge)
  std::map<TargetKey, Isometry3> T_ref_target;  ///< initial pose of every target node
  /// Per view, per target: the PnP hypothesis chosen for the target node (for reports).
  std::vector<std::vector<int>> chosen_hypothesis;
};

/// Initialises all camera extrinsics and target poses. Views with failed PnP are ignored.
/// Throws fusion::UnsolvableError naming every camera that is not connected to the reference
/// through shared target nodes.
GraphResult InitializeGraph(const std::vector<std::string>& camera_names, const std::vector<CameraModel>& models,
                            int reference, const std::vector<CalibView>& views, const GraphOptions& options = {});

}  // namespace fusion::calib
