#include "fusion/io/calibration.hpp"

#include "fusion/core/error.hpp"
#include "fusion/io/rig.hpp"
#include "fusion/io/yaml.hpp"

namespace fusion::io {
namespace {
Isometry3 Matrix(const YAML::Node& node, const std::string& where) {
  return ParseRigidMatrix(As<std::vector<double>>(node, where), where);
}
}  // namespace

CalibrationFile ReadCalibrationFile(const std::filesystem::path& path) {
  const std::string where = path.string();
  const YAML::Node root = LoadYamlFile(path);
  if (!root.IsMap()) throw InputError(where + ": expected a mapping");
  CalibrationFile out;
  if (!root["reference"]) throw InputError(where + ": reference: required key is missing");
  out.reference = As<std::string>(root["reference"], where + ": reference");
  const YAML::Node cams = root["cameras"];
  if (!cams || !cams.IsMap()) throw InputError(where + ": cameras: required mapping is missing");
  for (const auto& kv : cams) {
    const std::string name = kv.first.as<std::string>();
    const std::string key = where + ": cameras." + name + ".T_ref_cam";
    if (!kv.second.IsMap() || !kv.second["T_ref_cam"]) throw InputError(key + ": required key is missing");
    out.T_ref_cam[name] = Matrix(kv.second["T_ref_cam"], key);
  }
  if (const YAML::Node pairs = root["pairs"]) {
    if (!pairs.IsSequence()) throw InputError(where + ": pairs: expected a list");
    for (size_t i = 0; i < pairs.size(); ++i) {
      const std::string key = where + ": pairs[" + std::to_string(i) + "]";
      const YAML::Node p = pairs[i];
      if (!p.IsMap() || !p["from"] || !p["to"] || !p["T_to_from"])
        throw InputError(key + ": needs from, to and T_to_from");
      out.pairs.push_back({As<std::string>(p["from"], key + ".from"), As<std::string>(p["to"], key + ".to"),
                           Matrix(p["T_to_from"], key + ".T_to_from")});
    }
  }
  return out;
}

}  // namespace fusion::io
