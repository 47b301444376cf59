#pragma once
// A small transform tree: frames connected by T_parent_child edges; answers T(a, b) for any two
// connected frames (p_a = T(a, b) * p_b).
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "fusion/core/types.hpp"

namespace fusion {

class TransformTree {
 public:
  /// Adds the edge parent -> child with T_parent_child. A frame has at most one parent; adding
  /// a second parent or a cycle is an Error (kInvalidInput) naming the frames.
  void Add(const std::string& parent, const std::string& child, const Isometry3& T_parent_child);

  /// Queries (HasFrame, Find, T) for `name` answer for `frame` from now on: how a rig whose
  /// floor frame is called base_footprint (REP-105) answers the project's `base_link`. A frame
  /// really called `name` stays in the tree as a link of chains but is no longer asked for by it.
  void Alias(const std::string& name, const std::string& frame);
  bool HasFrame(const std::string& frame) const;
  std::vector<std::string> Frames() const;

  /// T_a_b, or nullopt when a and b are not connected (or unknown).
  std::optional<Isometry3> Find(const std::string& a, const std::string& b) const;
  /// T_a_b; an Error (kUnsolvable) naming both frames when they are not connected.
  Isometry3 T(const std::string& a, const std::string& b) const;

  /// The edges as added (parent, child, T_parent_child), in insertion order.
  struct Edge {
    std::string parent, child;
    Isometry3 T_parent_child;
  };
  const std::vector<Edge>& Edges() const { return edges_; }

 private:
  // T_root_frame for each frame, and the root it hangs from.
  std::optional<std::pair<std::string, Isometry3>> ToRoot(const std::string& frame) const;
  const std::string& Resolve(const std::string& frame) const;
  std::map<std::string, size_t> parent_edge_;  // child -> index in edges_
  std::map<std::string, std::string> alias_;   // name asked for -> frame in the tree
  std::vector<Edge> edges_;
};

}  // namespace fusion
