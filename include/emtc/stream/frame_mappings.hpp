// emtc: general tf frame remapping in tf_remapper_cpp's form, for the frames the correction does
// not touch, and the static transforms a republisher must keep.
//
//   mappings: [{old: a, new: b}, {old: c, new: ""}]   a becomes b (as parent or child); c is deleted,
//                                                     and with it every transform it is an end of
//
// /tf_static is latched: a subscriber gets the last message of each publisher only, so whoever
// republishes static transforms must send all it has seen, every time (StaticTransforms).
#pragma once

#include <algorithm>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "emtc/core/error.hpp"
#include "emtc/stream/tf_corrector.hpp"

namespace emtc {

class FrameMappings {
 public:
  struct Mapping {
    std::string old_frame;
    std::string new_frame;  ///< empty: delete the frame
  };
  enum class Action { Unchanged, Renamed, Deleted };
  /// A transform's ends after mapping (views into the mappings or the inputs).
  struct Mapped {
    Action action = Action::Unchanged;
    std::string_view parent, child;
  };

  FrameMappings() = default;

  /// Throws InputError naming `parameter`[i] for an empty 'old' or an 'old' listed twice.
  explicit FrameMappings(std::vector<Mapping> mappings, const std::string& parameter = "~mappings") : mappings_(std::move(mappings)) {
    for (std::size_t i = 0; i < mappings_.size(); ++i) {
      const std::string where = "parameter '" + parameter + "[" + std::to_string(i) + "]'";
      if (mappings_[i].old_frame.empty()) throw InputError(where + ": 'old' must name a frame");
      for (std::size_t j = 0; j < i; ++j)
        if (mappings_[j].old_frame == mappings_[i].old_frame) throw InputError(where + ": frame '" + mappings_[i].old_frame + "' is mapped twice");
    }
    std::sort(mappings_.begin(), mappings_.end(), [](const Mapping& a, const Mapping& b) { return a.old_frame < b.old_frame; });
  }

  bool empty() const { return mappings_.empty(); }
  const std::vector<Mapping>& mappings() const { return mappings_; }

  /// What `frame` becomes: itself when not mapped, empty when deleted. No heap use.
  std::string_view map(std::string_view frame) const {
    const auto it = std::lower_bound(mappings_.begin(), mappings_.end(), frame,
                                     [](const Mapping& m, std::string_view f) { return std::string_view(m.old_frame) < f; });
    if (it == mappings_.end() || it->old_frame != frame) return frame;
    return it->new_frame;
  }

  /// Both ends of a transform; Deleted when either end is deleted.
  Mapped apply(std::string_view parent, std::string_view child) const {
    Mapped m;
    m.parent = map(parent);
    m.child = map(child);
    if (m.parent.empty() || m.child.empty()) m.action = Action::Deleted;
    else if (m.parent != parent || m.child != child) m.action = Action::Renamed;
    return m;
  }

 private:
  std::vector<Mapping> mappings_;  ///< sorted by old_frame
};

/// The static transforms seen so far, mapped, one per child frame (a later one replaces it).
class StaticTransforms {
 public:
  explicit StaticTransforms(FrameMappings mappings = {}) : mappings_(std::move(mappings)) {}

  /// Adds a static transform; false when it changed nothing (deleted, or already held as is).
  bool add(const FrameTransform& t) {
    const FrameMappings::Mapped m = mappings_.apply(t.parent, t.child);
    if (m.action == FrameMappings::Action::Deleted) return false;
    FrameTransform mapped = t;
    mapped.parent = std::string(m.parent);
    mapped.child = std::string(m.child);
    auto [it, inserted] = by_child_.try_emplace(mapped.child, mapped);
    if (inserted) return true;
    FrameTransform& held = it->second;
    const bool same = held.parent == mapped.parent && held.stamp_ns == mapped.stamp_ns && held.pose.position == mapped.pose.position &&
                      held.pose.orientation.coeffs() == mapped.pose.orientation.coeffs();
    held = mapped;
    return !same;
  }

  /// Everything held, by child frame name: what a latched republisher sends.
  std::vector<FrameTransform> all() const {
    std::vector<FrameTransform> out;
    out.reserve(by_child_.size());
    for (const auto& [child, t] : by_child_) out.push_back(t);
    return out;
  }

 private:
  FrameMappings mappings_;
  std::map<std::string, FrameTransform> by_child_;
};

}  // namespace emtc
