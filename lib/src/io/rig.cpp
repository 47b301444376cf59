#include "fusion/io/rig.hpp"

#include <cmath>
#include <set>
#include <sstream>

#include "fusion/core/error.hpp"
#include "fusion/io/atomic.hpp"
#include "fusion/io/yaml.hpp"

namespace fusion::io {
namespace {

// Keys the project adds to sensors beyond the contract. They are kept verbatim; any other key
// is rejected as a likely misspelling.
const std::set<std::string> kExtraSensorKeys = {
    "rostopic", "description", "frame_id", "rate_hz", "hfov_deg", "fov_deg", "angle_min",
    "angle_max", "angle_increment", "range_min", "range_max", "range_noise_m", "height_m",
    "serial", "model", "source", "camera_info_topic"};

CameraModel ParseCamera(StrictMap& s) {
  const auto model = s.Get<std::string>("camera_model", "pinhole");
  if (model != "pinhole") throw InputError(s.WhereKey("camera_model") + ": only 'pinhole' is supported, got '" + model + "'");
  CameraModel c;
  const auto k = s.Required<std::vector<double>>("intrinsics");
  if (k.size() != 4) throw InputError(s.WhereKey("intrinsics") + ": expected [fx, fy, cx, cy]");
  c.fx = k[0]; c.fy = k[1]; c.cx = k[2]; c.cy = k[3];
  if (!(c.fx > 0 && c.fy > 0)) throw InputError(s.WhereKey("intrinsics") + ": focal lengths must be positive");
  if (!std::isfinite(c.fx) || !std::isfinite(c.fy) || !std::isfinite(c.cx) || !std::isfinite(c.cy))
    throw InputError(s.WhereKey("intrinsics") + ": must be finite");
  const auto res = s.Required<std::vector<int>>("resolution");
  if (res.size() != 2 || res[0] <= 0 || res[1] <= 0)
    throw InputError(s.WhereKey("resolution") + ": expected [width, height] > 0");
  // Tools build per-pixel tables of the rig's resolution: bounded (65535 a side, as 16-bit
  // image tools count, and 50 Mpx, an 8K sensor with room to spare).
  if (res[0] > kMaxCameraSidePx || res[1] > kMaxCameraSidePx ||
      static_cast<double>(res[0]) * res[1] > kMaxCameraPixels)
    throw InputError(s.WhereKey("resolution") + ": [" + std::to_string(res[0]) + ", " +
                     std::to_string(res[1]) +
                     "] is larger than a camera (at most 65535 a side and 5e7 pixels)");
  c.width = res[0]; c.height = res[1];
  const auto dm_name = s.Get<std::string>("distortion_model", "none");
  const auto dm = ParseDistortionModel(dm_name);
  if (!dm)
    throw InputError(s.WhereKey("distortion_model") + ": unknown model '" + dm_name +
                     "' (radtan | equidistant | rational_polynomial | inverse_brown_conrady | none)");
  c.distortion = *dm;
  const auto d = s.Get<std::vector<double>>("distortion_coeffs", {});
  // none keeps accepting up to 5 (ignored) coefficients, as rigs written before it did.
  const bool ok = (c.distortion == DistortionModel::kNone && d.size() <= 5) || ValidCoefficientCount(c.distortion, d.size());
  if (!ok)
    throw InputError(s.WhereKey("distortion_coeffs") + ": wrong number of coefficients for '" + dm_name +
                     "' (radtan 4 or 5, equidistant 4, rational_polynomial 8, inverse_brown_conrady 5), got " +
                     std::to_string(d.size()));
  if (c.distortion != DistortionModel::kNone)
    for (size_t i = 0; i < d.size(); ++i) c.coeffs[i] = d[i];
  return c;
}

}  // namespace

Isometry3 ParseRigidMatrix(const std::vector<double>& m, const std::string& where) {
  if (m.size() != 16) throw InputError(where + ": expected 16 numbers (row-major 4x4)");
  for (const double v : m)
    if (!std::isfinite(v)) throw InputError(where + ": must be finite");
  Mat4 M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = m[static_cast<size_t>(4 * r + c)];
  const Mat3 R = M.topLeftCorner<3, 3>();
  if ((R * R.transpose() - Mat3::Identity()).norm() > 1e-4 || R.determinant() < 0)
    throw InputError(where + ": the rotation part is not a rotation matrix");
  if ((M.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).norm() > 1e-9)
    throw InputError(where + ": the last row must be 0 0 0 1");
  // Re-orthonormalise (YAML files carry rounded numbers).
  Eigen::JacobiSVD<Mat3> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Isometry3 T = Isometry3::Identity();
  T.linear() = svd.matrixU() * svd.matrixV().transpose();
  T.translation() = M.topRightCorner<3, 1>();
  return T;
}

std::optional<StreamType> ParseStreamType(const std::string& name) {
  if (name == "camera") return StreamType::kCamera;
  if (name == "depth") return StreamType::kDepth;
  if (name == "scan") return StreamType::kScan;
  if (name == "pose") return StreamType::kPose;
  if (name == "odometry") return StreamType::kOdometry;
  if (name == "cmd_vel") return StreamType::kCmdVel;
  if (name == "tracks") return StreamType::kTracks;
  return std::nullopt;
}

std::string ToString(StreamType type) {
  switch (type) {
    case StreamType::kCamera: return "camera";
    case StreamType::kDepth: return "depth";
    case StreamType::kScan: return "scan";
    case StreamType::kPose: return "pose";
    case StreamType::kOdometry: return "odometry";
    case StreamType::kCmdVel: return "cmd_vel";
    case StreamType::kTracks: return "tracks";
  }
  return "camera";
}

TransformTree Rig::Tree() const {
  TransformTree tree;
  for (const auto& t : transforms) tree.Add(t.parent, t.child, t.T_parent_child);
  tree.Alias(kBaseFrame, base_frame);
  return tree;
}

const SensorSpec& Rig::Sensor(const std::string& name) const {
  auto it = sensors.find(name);
  if (it == sensors.end()) {
    std::vector<std::string> names;
    for (const auto& kv : sensors) names.push_back(kv.first);
    throw InputError("rig.yaml: sensors." + name + ": no such sensor" + DidYouMean(name, names) + " (the rig has " +
                     (names.empty() ? std::string("no sensors") : JoinNames(names, ", ")) + ")");
  }
  return it->second;
}

std::vector<std::string> Rig::SensorsOfType(StreamType type) const {
  std::vector<std::string> out;
  for (const auto& [name, s] : sensors)
    if (s.type == type) out.push_back(name);
  return out;
}

void Rig::SetTransform(const std::string& parent, const std::string& child, const Isometry3& T_parent_child) {
  for (auto& t : transforms)
    if (t.child == child) {
      t.parent = parent;
      t.T_parent_child = T_parent_child;
      return;
    }
  transforms.push_back({parent, child, T_parent_child, TransformSpelling::kMatrix});
}

Rig ParseRig(const std::string& yaml_text, const std::string& origin) {
  const YAML::Node root = LoadYamlString(yaml_text, origin);
  StrictMap top(root, origin);
  Rig rig;
  if (top.Has("sensors")) {
    YAML::Node sensors = top.Node("sensors");
    if (!sensors.IsMap()) throw InputError(top.WhereKey("sensors") + ": expected a mapping of sensors");
    for (const auto& kv : sensors) {
      SensorSpec spec;
      spec.name = kv.first.as<std::string>();
      StrictMap s(kv.second, origin + ": sensors." + spec.name);
      const auto type_name = s.Required<std::string>("type");
      const auto type = ParseStreamType(type_name);
      if (!type) {
        const std::vector<std::string> types = {"camera", "depth", "scan", "pose", "odometry", "cmd_vel"};
        throw InputError(s.WhereKey("type") + ": unknown stream type '" + type_name + "'" + DidYouMean(type_name, types) +
                         " (" + JoinNames(types) + ")");
      }
      spec.type = *type;
      if (spec.type == StreamType::kCamera || spec.type == StreamType::kDepth) spec.camera = ParseCamera(s);
      if (spec.type == StreamType::kDepth) {
        spec.depth_scale = s.Get<double>("depth_scale", 0.001);
        if (!(spec.depth_scale > 0)) throw InputError(s.WhereKey("depth_scale") + ": must be positive");
      }
      for (const auto& key : kExtraSensorKeys)
        if (s.Has(key)) {
          YAML::Emitter e;
          e << YAML::Flow << s.Node(key);
          spec.extra[key] = e.c_str();
        }
      s.Finish();
      rig.sensors[spec.name] = spec;
    }
  }
  if (top.Has("transforms")) {
    YAML::Node list = top.Node("transforms");
    if (!list.IsSequence()) throw InputError(top.WhereKey("transforms") + ": expected a list");
    for (size_t i = 0; i < list.size(); ++i) {
      StrictMap t(list[i], origin + ": transforms[" + std::to_string(i) + "]");
      RigTransform rt;
      rt.parent = t.Required<std::string>("parent");
      rt.child = t.Required<std::string>("child");
      if (t.Has("T")) {
        if (t.Has("xyz") || t.Has("rpy")) throw InputError(t.WhereKey("T") + ": give either T or xyz + rpy, not both");
        rt.T_parent_child = ParseRigidMatrix(t.Required<std::vector<double>>("T"), t.WhereKey("T"));
        rt.spelling = TransformSpelling::kMatrix;
      } else {
        const auto xyz = t.Get<std::vector<double>>("xyz", {0, 0, 0});
        const auto rpy = t.Get<std::vector<double>>("rpy", {0, 0, 0});
        if (xyz.size() != 3) throw InputError(t.WhereKey("xyz") + ": expected [x, y, z]");
        if (rpy.size() != 3) throw InputError(t.WhereKey("rpy") + ": expected [roll, pitch, yaw]");
        if (!t.Has("xyz") && !t.Has("rpy")) throw InputError(t.where() + ": needs T or xyz + rpy");
        for (const double v : xyz)
          if (!std::isfinite(v)) throw InputError(t.WhereKey("xyz") + ": must be finite");
        for (const double v : rpy)
          if (!std::isfinite(v)) throw InputError(t.WhereKey("rpy") + ": must be finite");
        rt.T_parent_child = IsometryFromXyzRpy({xyz[0], xyz[1], xyz[2]}, {rpy[0], rpy[1], rpy[2]});
        rt.spelling = TransformSpelling::kXyzRpy;
        rt.rpy_written = Vec3(rpy[0], rpy[1], rpy[2]);
      }
      t.Finish();
      rig.transforms.push_back(rt);
    }
    try {
      (void)rig.Tree();
    } catch (const Error& e) {
      throw InputError(origin + ": transforms: " + e.what());
    }
  }
  if (top.Has("base_frame")) {
    rig.base_frame = top.Required<std::string>("base_frame");
    TransformTree tree;
    for (const auto& t : rig.transforms) tree.Add(t.parent, t.child, t.T_parent_child);
    if (rig.base_frame.empty() || (!rig.transforms.empty() && !tree.HasFrame(rig.base_frame))) {
      const std::vector<std::string> frames = tree.Frames();
      throw InputError(top.WhereKey("base_frame") + ": '" + rig.base_frame + "' is no frame of the transforms" +
                       DidYouMean(rig.base_frame, frames) + " (frames: " + JoinNames(frames, ", ") + ")");
    }
  }
  top.Finish();
  return rig;
}

Rig ReadRig(const std::filesystem::path& path) { return ParseRig(ReadTextFile(path), path.string()); }

std::string RigToYaml(const Rig& rig) {
  YAML::Emitter e;
  e.SetDoublePrecision(12);
  e << YAML::BeginMap;
  if (rig.base_frame != kBaseFrame) e << YAML::Key << "base_frame" << YAML::Value << rig.base_frame;
  e << YAML::Key << "sensors" << YAML::Value << YAML::BeginMap;
  for (const auto& [name, s] : rig.sensors) {
    e << YAML::Key << name << YAML::Value << YAML::BeginMap;
    e << YAML::Key << "type" << YAML::Value << ToString(s.type);
    if (s.camera) {
      const CameraModel& c = *s.camera;
      e << YAML::Key << "camera_model" << YAML::Value << "pinhole";
      e << YAML::Key << "intrinsics" << YAML::Value << YAML::Flow << std::vector<double>{c.fx, c.fy, c.cx, c.cy};
      e << YAML::Key << "distortion_model" << YAML::Value << ToString(c.distortion);
      std::vector<double> d;
      switch (c.distortion) {
        case DistortionModel::kNone: break;
        case DistortionModel::kRadTan: d.assign(c.coeffs.begin(), c.coeffs.begin() + (c.coeffs[4] != 0.0 ? 5 : 4)); break;
        case DistortionModel::kEquidistant: d.assign(c.coeffs.begin(), c.coeffs.begin() + 4); break;
        case DistortionModel::kRationalPolynomial: d.assign(c.coeffs.begin(), c.coeffs.begin() + 8); break;
        case DistortionModel::kInverseBrownConrady: d.assign(c.coeffs.begin(), c.coeffs.begin() + 5); break;
      }
      e << YAML::Key << "distortion_coeffs" << YAML::Value << YAML::Flow << d;
      e << YAML::Key << "resolution" << YAML::Value << YAML::Flow << std::vector<int>{c.width, c.height};
    }
    if (s.type == StreamType::kDepth) e << YAML::Key << "depth_scale" << YAML::Value << s.depth_scale;
    for (const auto& [k, v] : s.extra) e << YAML::Key << k << YAML::Value << YAML::Load(v);
    e << YAML::EndMap;
  }
  e << YAML::EndMap;
  e << YAML::Key << "transforms" << YAML::Value << YAML::BeginSeq;
  for (const auto& t : rig.transforms) {
    e << YAML::BeginMap << YAML::Key << "parent" << YAML::Value << t.parent << YAML::Key << "child"
      << YAML::Value << t.child;
    if (t.spelling == TransformSpelling::kXyzRpy) {
      const Vec3 xyz = t.T_parent_child.translation();
      const Vec3 rpy = RpyFromRotation(t.T_parent_child.linear());
      e << YAML::Key << "xyz" << YAML::Value << YAML::Flow << std::vector<double>{xyz.x(), xyz.y(), xyz.z()};
      e << YAML::Key << "rpy" << YAML::Value << YAML::Flow << std::vector<double>{rpy.x(), rpy.y(), rpy.z()};
    } else {
      e << YAML::Key << "T" << YAML::Value << YAML::Flow << RowMajor(t.T_parent_child);
    }
    e << YAML::EndMap;
  }
  e << YAML::EndSeq << YAML::EndMap;
  return std::string(e.c_str()) + "\n";
}

void WriteRig(const std::filesystem::path& path, const Rig& rig) { WriteTextFile(path, RigToYaml(rig)); }

}  // namespace fusion::io
