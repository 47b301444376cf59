#include "fusion/project/rig_cameras.hpp"

#include "fusion/core/error.hpp"

namespace fusion::project {

DepthCamera MakeDepthCamera(const io::Rig& rig, const std::string& sensor, const std::string& laser_frame,
                            const std::string& rig_origin) {
  const io::SensorSpec& spec = rig.Sensor(sensor);
  if (spec.type != io::StreamType::kDepth)
    throw InputError(rig_origin + ": sensors." + sensor + ": type is " + io::ToString(spec.type) +
                     ", a depth sensor is needed");
  if (!spec.camera || spec.camera->width <= 0 || spec.camera->height <= 0)
    throw InputError(rig_origin + ": sensors." + sensor + ": depth sensor without intrinsics and resolution");
  if (!(spec.depth_scale > 0.0))
    throw InputError(rig_origin + ": sensors." + sensor + ".depth_scale: must be > 0");
  const TransformTree tree = rig.Tree();
  const auto T_laser_cam = tree.Find(laser_frame, sensor);
  if (!T_laser_cam)
    throw InputError(rig_origin + ": transforms: no chain connects '" + sensor + "' to the laser frame '" +
                     laser_frame + "'");
  Isometry3 T_base_laser = Isometry3::Identity();
  if (laser_frame != "base_link") {
    const auto T = tree.Find("base_link", laser_frame);
    if (!T)
      throw InputError(rig_origin + ": transforms: no chain connects the laser frame '" + laser_frame +
                       "' to base_link (needed for the height band)");
    T_base_laser = *T;
  }
  DepthCamera cam;
  cam.name = sensor;
  cam.camera = *spec.camera;
  cam.depth_scale = spec.depth_scale;
  cam.rays = CameraRays(cam.camera, *T_laser_cam, T_base_laser);
  return cam;
}

}  // namespace fusion::project
