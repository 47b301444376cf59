#include "fusion/io/yaml.hpp"

#include <algorithm>
#include <cctype>
#include <sstream>

#include "fusion/io/atomic.hpp"

namespace fusion::io {

YAML::Node LoadYamlFile(const std::filesystem::path& path) {
  return LoadYamlString(ReadTextFile(path), path.string());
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

bool StrictMap::Has(const std::string& key) const {
  asked_.insert(key);
  return static_cast<bool>(node_[key]);
}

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
      throw InputError(WhereKey(key) + line + ": unknown key" +
                       DidYouMean(key, std::vector<std::string>(asked_.begin(), asked_.end())));
    }
  }
}

namespace {
size_t EditDistance(const std::string& a, const std::string& b) {
  std::vector<size_t> row(b.size() + 1);
  for (size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (size_t i = 1; i <= a.size(); ++i) {
    size_t diag = row[0];
    row[0] = i;
    for (size_t j = 1; j <= b.size(); ++j) {
      const size_t up = row[j];
      const bool same = std::tolower(static_cast<unsigned char>(a[i - 1])) == std::tolower(static_cast<unsigned char>(b[j - 1]));
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (same ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}
}  // namespace

std::string ClosestName(const std::string& name, const std::vector<std::string>& candidates) {
  const size_t allowed = name.size() <= 4 ? 1 : name.size() <= 8 ? 2 : 3;
  std::string best;
  size_t best_d = allowed + 1;
  for (const auto& c : candidates) {
    if (c == name) continue;
    const size_t d = EditDistance(name, c);
    if (d < best_d) best_d = d, best = c;
  }
  return best;
}

std::string DidYouMean(const std::string& name, const std::vector<std::string>& candidates) {
  const std::string c = ClosestName(name, candidates);
  return c.empty() ? "" : " (did you mean '" + c + "'?)";
}

std::string JoinNames(const std::vector<std::string>& names, const std::string& separator) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : separator) + n;
  return out;
}

}  // namespace fusion::io
