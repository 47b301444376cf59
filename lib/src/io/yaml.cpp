#include "fusion/io/yaml.hpp"

#include <fstream>
#include <sstream>

namespace fusion::io {

YAML::Node LoadYamlFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path.string() + ": cannot open file");
  std::stringstream ss;
  ss << in.rdbuf();
  return LoadYamlString(ss.str(), path.string());
}

YAML::Node LoadYamlString(const std::string& text, const std::string& origin) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(origin + ":" + std::to_string(e.mark.line + 1) + ": YAML syntax error: " + e.msg);
  }
}

StrictMap::StrictMap(const YAML::Node& node, std::string where) : node_(node), where_(std::move(where)) {
  if (!node_.IsMap()) {
    const std::string line =
        node_.Mark().line >= 0 ? " (line " + std::to_string(node_.Mark().line + 1) + ")" : "";
    throw InputError(where_ + line + ": expected a mapping");
  }
}

bool StrictMap::Has(const std::string& key) const { return static_cast<bool>(node_[key]); }

std::string StrictMap::WhereKey(const std::string& key) const {
  // where_ is "file" or "file: a.b"; keys are appended with '.'.
  const bool has_path = where_.find(": ") != std::string::npos;
  return where_ + (has_path ? "." : ": ") + key;
}

StrictMap StrictMap::Map(const std::string& key) {
  if (!Has(key)) throw InputError(WhereKey(key) + ": required key is missing");
  read_.insert(key);
  return StrictMap(node_[key], WhereKey(key));
}

YAML::Node StrictMap::Node(const std::string& key) {
  if (!Has(key)) throw InputError(WhereKey(key) + ": required key is missing");
  read_.insert(key);
  return node_[key];
}

void StrictMap::Finish() const {
  for (const auto& kv : node_) {
    const std::string key = kv.first.as<std::string>();
    if (!read_.count(key)) {
      const std::string line = " (line " + std::to_string(kv.first.Mark().line + 1) + ")";
      throw InputError(WhereKey(key) + line + ": unknown key");
    }
  }
}

}  // namespace fusion::io
