#pragma once
// Strict YAML reading at the edges: every key read is recorded, and Finish() turns any key that
// was never read into an Error naming the file and key (Cartographer-style). Wrong types are
// Errors naming the key. Used by io's readers and by the apps for their option files.
#include <yaml-cpp/yaml.h>

#include <filesystem>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "fusion/core/error.hpp"

namespace fusion::io {

/// Loads a YAML file; missing file or syntax error -> Error (kInvalidInput) with file and line.
YAML::Node LoadYamlFile(const std::filesystem::path& path);
YAML::Node LoadYamlString(const std::string& text, const std::string& origin);

/// A YAML mapping read strictly. `where` is "file: key.path" for messages.
class StrictMap {
 public:
  StrictMap(const YAML::Node& node, std::string where);

  /// Whether the key is present. Every key asked about (present or not) is a key this mapping
  /// knows, which Finish() offers as "did you mean" for a misspelt one.
  bool Has(const std::string& key) const;
  /// The value of a required key, converted to T; Error when missing or of the wrong type.
  template <typename T>
  T Required(const std::string& key);
  /// The value, or `fallback` when absent.
  template <typename T>
  T Get(const std::string& key, const T& fallback);
  template <typename T>
  std::optional<T> Optional(const std::string& key);
  /// A nested mapping.
  StrictMap Map(const std::string& key);
  /// The raw node (marked as read).
  YAML::Node Node(const std::string& key);
  /// Every key of the mapping that was never read is an Error naming it, its line and, when a
  /// key asked about is a likely spelling of it (ClosestName), "did you mean 'that'?".
  void Finish() const;
  const std::string& where() const { return where_; }
  /// where() without its key path ("robot.yaml" of "robot.yaml: tracking.detection"): the file,
  /// for a rule broken by the map's fields together (the rule then names them).
  std::string File() const {
    const std::string::size_type colon = where_.rfind(": ");
    return colon == std::string::npos ? where_ : where_.substr(0, colon);
  }
  std::string WhereKey(const std::string& key) const;

 private:
  YAML::Node node_;
  std::string where_;
  std::set<std::string> read_;
  mutable std::set<std::string> asked_;
};

/// The name of `candidates` closest to `name` by edit distance (case-insensitive), when it is a
/// likely misspelling: at most 1 edit for names up to 4 characters, 2 up to 8, else 3. Empty
/// otherwise.
std::string ClosestName(const std::string& name, const std::vector<std::string>& candidates);

/// " (did you mean 'x'?)" for ClosestName, or "", for appending to messages.
std::string DidYouMean(const std::string& name, const std::vector<std::string>& candidates);

/// The candidates as "a | b | c", for messages that list the valid names.
std::string JoinNames(const std::vector<std::string>& names, const std::string& separator = " | ");

/// Converts a node to T or throws an Error naming `where`.
template <typename T>
T As(const YAML::Node& node, const std::string& where) {
  try {
    return node.as<T>();
  } catch (const YAML::Exception&) {
    std::string line = node.Mark().line >= 0 ? " (line " + std::to_string(node.Mark().line + 1) + ")" : "";
    throw InputError(where + line + ": wrong type or value");
  }
}

template <typename T>
T StrictMap::Required(const std::string& key) {
  if (!Has(key)) throw InputError(WhereKey(key) + ": required key is missing");
  read_.insert(key);
  return As<T>(node_[key], WhereKey(key));
}

template <typename T>
T StrictMap::Get(const std::string& key, const T& fallback) {
  if (!Has(key)) return fallback;
  return Required<T>(key);
}

template <typename T>
std::optional<T> StrictMap::Optional(const std::string& key) {
  if (!Has(key)) return std::nullopt;
  return Required<T>(key);
}

}  // namespace fusion::io
