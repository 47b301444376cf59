#include "fusion/io/yaml.hpp"

#include <algorithm>
#include <cctype>
#include <sstream>

#include "fusion/io/atomic.hpp"

namespace fusion::io {

YAML::Node LoadYamlFile(const std::filesystem::path& path) {
  return LoadYamlString(ReadTextFile(path), path.string());
}

namespace {

// Nodes visited by CheckKeys at most: far more than any configuration file, far fewer than an
// alias "billion laughs" (9 levels of 10 aliases: 1e9 nodes from 200 bytes) expands to.
constexpr std::size_t kMaxYamlNodes = std::size_t{1} << 20;

// Every mapping key is a scalar (a name): a complex key (`? [a, b]`) made every reader's
// key.as<std::string>() throw yaml-cpp's "bad conversion" as an internal error.
void CheckKeys(const YAML::Node& node, const std::string& origin, std::size_t* visited) {
  if (++*visited > kMaxYamlNodes)
    throw InputError(origin + ": more than " + std::to_string(kMaxYamlNodes) +
                     " YAML nodes (aliases expanding?)");
  if (node.IsMap()) {
    for (const auto& kv : node) {
      if (!kv.first.IsScalar())
        throw InputError(origin + ":" + std::to_string(kv.first.Mark().line + 1) +
                         ": a mapping key must be a plain name, not a list or mapping (a YAML complex key)");
      CheckKeys(kv.second, origin, visited);
    }
  } else if (node.IsSequence()) {
    for (const auto& item : node) CheckKeys(item, origin, visited);
  }
}

}  // namespace

YAML::Node LoadYamlString(const std::string& text, const std::string& origin) {
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(origin + ":" + std::to_string(e.mark.line + 1) + ": YAML syntax error: " + e.msg);
  }
  std::size_t visited = 0;
  CheckKeys(root, origin, &visited);
  return root;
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
