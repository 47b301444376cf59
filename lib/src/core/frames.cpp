#include "fusion/core/frames.hpp"

#include <set>

#include "fusion/core/error.hpp"

namespace fusion {

void TransformTree::Add(const std::string& parent, const std::string& child,
                        const Isometry3& T_parent_child) {
  if (parent == child) throw InputError("transform tree: frame '" + child + "' is its own parent");
  if (parent_edge_.count(child))
    throw InputError("transform tree: frame '" + child + "' has two parents ('" +
                     edges_[parent_edge_.at(child)].parent + "' and '" + parent + "')");
  // A cycle would appear if parent already hangs below child.
  for (std::string f = parent; parent_edge_.count(f);) {
    f = edges_[parent_edge_.at(f)].parent;
    if (f == child)
      throw InputError("transform tree: edge " + parent + " -> " + child + " closes a cycle");
  }
  parent_edge_[child] = edges_.size();
  edges_.push_back({parent, child, T_parent_child});
}

void TransformTree::Alias(const std::string& name, const std::string& frame) {
  if (name == frame) return;
  alias_[name] = frame;
}

const std::string& TransformTree::Resolve(const std::string& frame) const {
  const auto it = alias_.find(frame);
  return it == alias_.end() ? frame : it->second;
}

bool TransformTree::HasFrame(const std::string& asked) const {
  const std::string& frame = Resolve(asked);
  if (parent_edge_.count(frame)) return true;
  for (const auto& e : edges_)
    if (e.parent == frame) return true;
  return false;
}

std::vector<std::string> TransformTree::Frames() const {
  std::set<std::string> s;
  for (const auto& e : edges_) {
    s.insert(e.parent);
    s.insert(e.child);
  }
  return {s.begin(), s.end()};
}

std::optional<std::pair<std::string, Isometry3>> TransformTree::ToRoot(const std::string& frame) const {
  // `frame` is already resolved (an alias is not followed twice).
  bool known = parent_edge_.count(frame) > 0;
  for (const auto& e : edges_) known = known || e.parent == frame;
  if (!known) return std::nullopt;
  Isometry3 T_root_frame = Isometry3::Identity();
  std::string f = frame;
  while (parent_edge_.count(f)) {
    const Edge& e = edges_[parent_edge_.at(f)];
    T_root_frame = e.T_parent_child * T_root_frame;
    f = e.parent;
  }
  return std::make_pair(f, T_root_frame);
}

std::optional<Isometry3> TransformTree::Find(const std::string& asked_a, const std::string& asked_b) const {
  const std::string& a = Resolve(asked_a);
  const std::string& b = Resolve(asked_b);
  if (a == b) return Isometry3::Identity();
  const auto ra = ToRoot(a), rb = ToRoot(b);
  if (!ra || !rb || ra->first != rb->first) return std::nullopt;
  return ra->second.inverse() * rb->second;
}

Isometry3 TransformTree::T(const std::string& a, const std::string& b) const {
  auto T_a_b = Find(a, b);
  if (!T_a_b)
    throw UnsolvableError("no transform between frames '" + a + "' and '" + b +
                          "' (not connected in the rig's transform tree)");
  return *T_a_b;
}

}  // namespace fusion
