#pragma once
// rig.yaml of the log-directory contract: sensors (type, intrinsics, distortion, depth_scale)
// and the transform tree (T_parent_child as 16 row-major numbers or URDF xyz + rpy).
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "fusion/core/camera.hpp"
#include "fusion/core/frames.hpp"

namespace fusion::io {

enum class StreamType { kCamera, kDepth, kScan, kPose, kOdometry, kCmdVel, kTracks };

/// "camera" | "depth" | "scan" | "pose" | "odometry" | "cmd_vel" | "tracks"; nullopt when unknown.
std::optional<StreamType> ParseStreamType(const std::string& name);
std::string ToString(StreamType type);

/// The largest camera resolution a rig may give (the tools build per-pixel tables of it).
inline constexpr int kMaxCameraSidePx = 65535;
inline constexpr double kMaxCameraPixels = 5e7;

struct SensorSpec {
  std::string name;   ///< also the name of its frame and of its stream folder
  StreamType type = StreamType::kCamera;
  /// camera and depth sensors: the intrinsics (camera_model must be "pinhole").
  std::optional<CameraModel> camera;
  /// depth sensors: metres per unit of the 16-bit PNG.
  double depth_scale = 0.001;
  /// Keys the project adds beyond the contract (kept verbatim as YAML text so a rig written
  /// back keeps them), e.g. scan sensors' `fov`, `range_max`, `height`.
  std::map<std::string, std::string> extra;
};

/// How a transform entry was spelled, so that a rig written back keeps its spelling.
enum class TransformSpelling { kMatrix, kXyzRpy };

struct RigTransform {
  std::string parent, child;
  Isometry3 T_parent_child = Isometry3::Identity();
  TransformSpelling spelling = TransformSpelling::kMatrix;
  /// kXyzRpy: the rpy as written (radians as read, before any normalisation), for checks
  /// such as degrees written as radians (CheckRig).
  Vec3 rpy_written = Vec3::Zero();
};

/// The project's name of the robot frame on the floor (x forward, y left, z up).
inline const std::string kBaseFrame = "base_link";

struct Rig {
  std::map<std::string, SensorSpec> sensors;  ///< by name
  std::vector<RigTransform> transforms;       ///< in file order
  /// rig.yaml's optional `base_frame`: the name this rig gives the floor frame that the project
  /// calls base_link, e.g. `base_footprint` for a REP-105 tree whose base_link is the body above
  /// the floor. Tree() answers for it when asked for kBaseFrame.
  std::string base_frame = kBaseFrame;

  /// The transform tree of `transforms`, with kBaseFrame an alias of base_frame.
  TransformTree Tree() const;
  /// The sensor called `name`, or an Error (kInvalidInput) naming the rig, the sensor, the
  /// sensors it has and the closest name.
  const SensorSpec& Sensor(const std::string& name) const;
  /// Names of the sensors of one type, sorted.
  std::vector<std::string> SensorsOfType(StreamType type) const;
  /// Adds or replaces the transform of `child` (a frame has one parent).
  void SetTransform(const std::string& parent, const std::string& child, const Isometry3& T_parent_child);
};

/// A rigid transform from 16 row-major numbers as YAML files spell it; an Error (kInvalidInput)
/// naming `where` when it is not 16 numbers, its rotation part is not a rotation (to 1e-4: files
/// carry rounded numbers, so the result is re-orthonormalised) or its last row is not 0 0 0 1.
Isometry3 ParseRigidMatrix(const std::vector<double>& m16, const std::string& where);

/// Reads rig.yaml strictly: unknown keys, wrong types, a sensor without `type`, a camera without
/// intrinsics, a non-rigid T or a broken tree are Errors (kInvalidInput) that name the file and key.
Rig ReadRig(const std::filesystem::path& path);
/// Parses rig YAML text; `origin` names it in error messages.
Rig ParseRig(const std::string& yaml_text, const std::string& origin);
/// Writes rig.yaml atomically (temporary file, then rename).
void WriteRig(const std::filesystem::path& path, const Rig& rig);
std::string RigToYaml(const Rig& rig);

}  // namespace fusion::io
