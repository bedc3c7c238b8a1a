// emtc: checking a calibration without a reference tracker. Two sensors fixed to one rigid body
// (a tool, a head mount) are a known distance apart; their corrected positions must stay that
// far apart wherever they go. A pair that disagrees for a while, in one place, says the
// calibration no longer fits there (metal moved) or never did (outside the volume).
//
// Frames and units: corrected positions in the tracker frame, metres; stamps in nanoseconds.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "emtc/core/error.hpp"

namespace emtc {

struct RigidPair {
  std::string a, b;        ///< the two sensors' frames
  double distance = 0;     ///< m, between their origins, known (measured on the body)
  double tolerance = 0;    ///< m: a disagreement larger than this counts
};

/// The state of one pair, for diagnostics.
struct RigidPairStatus {
  std::size_t pair = 0;         ///< index into pairs()
  long checks = 0;              ///< readings of both within max_skew of each other
  long disagreements = 0;       ///< checks beyond the tolerance
  double last_error = NAN;      ///< m, |corrected distance - known distance|
  double median_error = NAN;    ///< m, over the recent checks
  bool disagreeing = false;     ///< the last `persist` checks were all beyond the tolerance
  Eigen::Vector3d where = Eigen::Vector3d::Constant(NAN);  ///< m, midpoint of the last disagreeing check
};

class RigidPairMonitor {
 public:
  /// `max_skew_ns`: readings of the two sensors further apart in time are not compared (moving);
  /// `persist`: checks in a row beyond the tolerance before the pair counts as disagreeing.
  /// `param` names the setting in messages (the node passes its full parameter name).
  explicit RigidPairMonitor(std::vector<RigidPair> pairs, std::int64_t max_skew_ns = 10'000'000, int persist = 10,
                            const std::string& param = "~rigid_pairs")
      : pairs_(std::move(pairs)), max_skew_ns_(max_skew_ns), persist_(persist) {
    for (std::size_t i = 0; i < pairs_.size(); ++i) {
      const RigidPair& p = pairs_[i];
      const std::string where = "parameter '" + param + "[" + std::to_string(i) + "]'";
      if (p.a.empty() || p.b.empty() || p.a == p.b) throw InputError(where + ": 'a' and 'b' must be two different sensor frames");
      if (!(std::isfinite(p.distance) && p.distance >= 0)) throw InputError(where + ": 'distance' must be a length in metres, not negative");
      if (!(std::isfinite(p.tolerance) && p.tolerance > 0)) throw InputError(where + ": 'tolerance' must be a positive length in metres");
    }
    state_.resize(pairs_.size());
    for (std::size_t i = 0; i < pairs_.size(); ++i) state_[i].status.pair = i;
  }

  bool empty() const { return pairs_.empty(); }
  const std::vector<RigidPair>& pairs() const { return pairs_; }

  /// A corrected reading of `frame`. Returns the index of a pair that has just started to
  /// disagree (for a warning once), or -1.
  int observe(std::string_view frame, std::int64_t stamp_ns, const Eigen::Vector3d& position_m) {
    int started = -1;
    for (std::size_t i = 0; i < pairs_.size(); ++i) {
      const bool is_a = frame == pairs_[i].a, is_b = frame == pairs_[i].b;
      if (!is_a && !is_b) continue;
      State& s = state_[i];
      Side& me = is_a ? s.a : s.b;
      const Side& other = is_a ? s.b : s.a;
      me = {stamp_ns, position_m, true};
      if (!other.seen || std::abs(stamp_ns - other.stamp_ns) > max_skew_ns_) continue;
      const double error = std::abs((s.a.position - s.b.position).norm() - pairs_[i].distance);
      RigidPairStatus& st = s.status;
      ++st.checks;
      st.last_error = error;
      // The median of the last kRecent checks, without heap use (this runs per transform).
      s.recent[s.next++ % kRecent] = error;
      const std::size_t n = std::min<std::size_t>(s.next, kRecent);
      std::array<double, kRecent> r;
      std::copy(s.recent.begin(), s.recent.begin() + long(n), r.begin());
      std::nth_element(r.begin(), r.begin() + long(n / 2), r.begin() + long(n));
      st.median_error = r[n / 2];
      if (error > pairs_[i].tolerance) {
        ++st.disagreements;
        ++s.run;
        st.where = (s.a.position + s.b.position) / 2;
      } else {
        s.run = 0;
        st.disagreeing = false;
      }
      if (s.run >= persist_ && !st.disagreeing) {
        st.disagreeing = true;
        started = int(i);
      }
    }
    return started;
  }

  std::vector<RigidPairStatus> status() const {
    std::vector<RigidPairStatus> out;
    for (const State& s : state_) out.push_back(s.status);
    return out;
  }

 private:
  static constexpr std::size_t kRecent = 64;
  struct Side {
    std::int64_t stamp_ns = 0;
    Eigen::Vector3d position = Eigen::Vector3d::Zero();
    bool seen = false;
  };
  struct State {
    Side a, b;
    int run = 0;
    std::array<double, 64> recent{};
    std::size_t next = 0;
    RigidPairStatus status;
  };
  std::vector<RigidPair> pairs_;
  std::vector<State> state_;
  std::int64_t max_skew_ns_;
  int persist_;
};

}  // namespace emtc
