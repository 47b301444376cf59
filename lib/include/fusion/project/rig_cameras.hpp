#pragma once
// Depth cameras of a rig (rig.yaml of the log contract) set up for the projection.
#include <string>

#include "fusion/io/rig.hpp"
#include "fusion/project/projection.hpp"

namespace fusion::project {

struct DepthCamera {
  std::string name;        ///< sensor, frame and stream name
  CameraModel camera;      ///< intrinsics of the depth image
  double depth_scale = 0.001;  ///< metres per unit of the 16-bit image
  CameraRays rays;         ///< precomputed rays into the laser frame
};

/// The depth sensor `sensor` of `rig`, its rays into `laser_frame` (a frame of the rig's tree, or
/// base_link) with heights measured in base_link. InputError naming `rig_origin` and the sensor or
/// frames when the sensor is not a depth sensor, has no intrinsics, or is not connected to the
/// laser frame or base_link.
DepthCamera MakeDepthCamera(const io::Rig& rig, const std::string& sensor, const std::string& laser_frame,
                            const std::string& rig_origin);

}  // namespace fusion::project
