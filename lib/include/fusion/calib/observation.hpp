#pragma once
// What target detection hands to pose estimation and bundle adjustment: for each image, the
// rigid targets seen in it, with 3D points in the target's own frame and measured pixels.
// This is the interface between detection (detect.hpp) and estimation (pnp, graph, bundle).
#include <string>
#include <vector>

#include "fusion/core/time.hpp"
#include "fusion/core/types.hpp"

namespace fusion::calib {

/// One rigid target seen in one image.
struct TargetObservation {
  /// Which rigid target: the marker id for independent markers (target.yaml aruco_markers),
  /// 0 for a board (grid, ChArUco, checkerboard, aprilgrid).
  int target_id = 0;
  /// Per point: an id unique within the target (marker id * 4 + corner for markers, the
  /// chessboard corner index for ChArUco/checkerboards), its position in the target frame
  /// (metres; marker frame per the contract: centre origin, x right, y up, z out of the face),
  /// and the measured pixel (OpenCV convention: (0,0) is the centre of the top-left pixel).
  std::vector<int> point_ids;
  std::vector<Vec3> points_target_m;
  std::vector<Vec2> pixels;
  /// Expected measurement noise of these corners (1-sigma, pixels), for weighting.
  double sigma_px = 0.5;
};

/// All targets seen in one image of one camera at one instant.
struct ImageObservation {
  std::string camera;  ///< sensor name in the rig
  TimeNs t_ns = 0;
  std::string image_path;  ///< for reports and figures
  std::vector<TargetObservation> targets;
};

}  // namespace fusion::calib
