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

bool TransformTree::HasFrame(const std::string& frame) const {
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
  if (!HasFrame(frame)) return std::nullopt;
  Isometry3 T_root_frame = Isometry3::Identity();
  std::string f = frame;
  while (parent_edge_.count(f)) {
    const Edge& e = edges_[parent_edge_.at(f)];
    T_root_frame = e.T_parent_child * T_root_frame;
    f = e.parent;
  }
  return std::make_pair(f, T_root_frame);
}

std::optional<Isometry3> TransformTree::Find(const std::string& a, const std::string& b) const {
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
