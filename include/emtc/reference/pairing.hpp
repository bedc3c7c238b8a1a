// emtc: from two timestamped streams (the EM sensor in the tracker frame, the reference marker in
// the reference frame) to a calibration table whose true poses are the marker's, for
// `emtc_fit --register hand-eye`:
//   1. the clock offset (time_alignment.hpp), or a given one;
//   2. the reference interpolated at each EM stamp (linear, slerp), never across a gap longer
//      than max_gap and never extrapolated;
//   3. still samples: both streams' speed and rotation rate, over a window around the sample,
//      below the limits (moving samples carry every millisecond of latency error);
//   4. still segments (still samples without motion between), cut where the sensor drifts half a
//      voxel from the segment's mean; a segment bridges samples that cannot be judged (the
//      reference missing or too sparse around them) while the EM stream shows no motion, so
//      that an optical dropout does not cut a pause in two; within a segment, samples farther
//      from the segment's median than the noise allows (an EM jump, an optical mismatch) are
//      rejected, and the rest averaged;
//   5. at most one station per voxel: the longest segment there (the least noisy average), or
//      the most recent.
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <string>
#include <tuple>
#include <vector>

#include "emtc/calibration/hand_eye.hpp"
#include "emtc/core/calibration_table.hpp"
#include "emtc/detail/compiled.hpp"
#include "emtc/reference/pose_stream.hpp"
#include "emtc/reference/time_alignment.hpp"

namespace emtc {

struct PairingOptions {
  std::optional<double> time_offset;  ///< s added to reference stamps; none: estimated
  double max_gap = 0.05;       ///< s
  double still_speed = 0.01;   ///< length unit / s, both streams
  double still_rate = 3;       ///< deg / s, both streams
  double still_window = 0.2;   ///< s, the speeds are averaged over this window around a sample
  double voxel = 0.02;         ///< length unit; <= 0: every segment is a station
  bool keep_recent = false;    ///< per voxel the most recent segment (default: the longest)
  bool one_per_voxel = true;   ///< false: every segment a station (still cut at half a voxel's drift)
  int min_samples = 5;         ///< a segment with fewer (after rejection) makes no station
  double jump_sigmas = 5;      ///< rejection limit within a segment, in robust sigmas of the noise
  TimeAlignmentOptions alignment;
};

/// The still segment a station was averaged over, EM clock.
struct StationSegment {
  double start = 0, end = 0;  ///< s: its first and last still sample (rejected ones included)
  /// Whether it is over: a moving sample, an EM gap or another segment follows it. A segment at
  /// the end of the streams (the sensor may still be there, the reference not yet in) is not.
  bool ended = false;
};

struct PairingReport {
  double time_offset_s = 0;
  bool offset_estimated = false;
  TimeAlignment alignment;  ///< when estimated
  long em_samples = 0, reference_samples = 0;  ///< read (valid)
  long em_dropouts = 0, reference_dropouts = 0;
  long samples = 0;  ///< EM samples considered (the EM stream)
  long still = 0;    ///< still samples
  std::map<std::string, long> rejected;  ///< by reason: no_reference, gap, moving, jump, short_segment, superseded
  long segments = 0;
  long stations = 0;
  std::vector<StationSegment> station_segments;  ///< of each station of the table, in its order
  Eigen::AlignedBox3d volume;  ///< of the stations' EM positions
  double overlap_s = 0;        ///< common time of the streams at the offset
};

namespace pairing_detail {

inline Eigen::Quaterniond meanRotation(const std::vector<Eigen::Quaterniond>& q) {
  // The chordal L2 mean: the projection of the summed rotation matrices onto SO(3).
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (const auto& r : q) sum += r.toRotationMatrix();
  return Eigen::Quaterniond(hand_eye_detail::nearestRotation(sum)).normalized();
}

inline Eigen::Vector3d medianPoint(std::vector<Eigen::Vector3d> p) {
  Eigen::Vector3d m;
  for (int a = 0; a < 3; ++a) {
    std::vector<double> v;
    for (const auto& x : p) v.push_back(x[a]);
    m[a] = hand_eye_detail::median(v);
  }
  return m;
}

}  // namespace pairing_detail

/// Pairs the streams into a table (see the file comment). `source` names the table. Throws
/// InputError when the streams do not overlap at the offset or no station results.
EMTC_COMPILED_INLINE CalibrationTabled pairStreams(const PoseStream& em, const PoseStream& ref, const PairingOptions& o, PairingReport* report,
                                                   const std::string& source = "paired");

// The definition: here header-only, in src/fitting/reference.cpp under EMTC_FITTING_COMPILED
// (emtc/detail/compiled.hpp).
#if !defined(EMTC_FITTING_COMPILED) || defined(EMTC_DEFINE_REFERENCE)
EMTC_COMPILED_INLINE CalibrationTabled pairStreams(const PoseStream& em, const PoseStream& ref, const PairingOptions& o, PairingReport* report,
                                                   const std::string& source) {
  PairingReport r;
  r.em_samples = long(em.samples.size());
  r.reference_samples = long(ref.samples.size());
  r.em_dropouts = em.dropouts;
  r.reference_dropouts = ref.dropouts;
  if (o.time_offset) {
    r.time_offset_s = *o.time_offset;
  } else {
    TimeAlignmentOptions ao = o.alignment;
    ao.max_gap = o.max_gap;
    r.alignment = estimateTimeOffset(em, ref, ao);
    r.time_offset_s = r.alignment.offset;
    r.offset_estimated = true;
  }
  const double off = r.time_offset_s;
  r.overlap_s = std::max(0.0, std::min(em.end(), ref.end() + off) - std::max(em.start(), ref.start() + off));
  if (r.overlap_s <= 0) {
    throw InputError(em.source + " (" + io::formatFixed(em.start(), 3) + " .. " + io::formatFixed(em.end(), 3) + " s) and " + ref.source +
                     " (" + io::formatFixed(ref.start() + off, 3) + " .. " + io::formatFixed(ref.end() + off, 3) +
                     " s on the EM clock with the time offset " + io::formatExact(off) + " s) do not overlap in time");
  }
  // 2. The reference at each EM stamp.
  const std::size_t n = em.samples.size();
  r.samples = long(n);
  std::vector<std::optional<Posed>> at(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double t = em.samples[i].t - off;
    if (t < ref.start() || t > ref.end()) {
      ++r.rejected["no_reference"];
      continue;
    }
    at[i] = ref.at(t, o.max_gap);
    if (!at[i]) ++r.rejected["gap"];
  }
  // 3. Still: speed and rotation rate over the window, both streams (the reference as paired).
  // A sample the reference cannot judge (missing around it) is still moving when the EM stream
  // alone shows it: only unjudged samples with a still EM stream may lie inside a segment.
  enum State : char { Unjudged, Still, Moving };
  const double h = o.still_window / 2, rad = EIGEN_PI / 180;
  std::vector<char> state(n, Unjudged);
  // The EM stream's speed and rotation rate over [lo, hi] (both tests use it).
  auto emRates = [&](std::size_t lo, std::size_t hi, double span) {
    return std::make_pair((em.samples[hi].pose.position - em.samples[lo].pose.position).norm() / span,
                          rotationAngle(em.samples[hi].pose.orientation, em.samples[lo].pose.orientation) / span);
  };
  auto emMoving = [&](std::size_t lo, std::size_t hi) {
    const double span = em.samples[hi].t - em.samples[lo].t;
    if (hi <= lo || !(span > 0.5 * o.still_window)) return false;  // too little to tell
    const auto [v, w] = emRates(lo, hi, span);
    return v > o.still_speed || w > o.still_rate * rad;
  };
  for (std::size_t i = 0, lo = 0, hi = 0; i < n; ++i) {
    const double t = em.samples[i].t;
    while (em.samples[lo].t < t - h) ++lo;
    while (hi + 1 < n && em.samples[hi + 1].t <= t + h) ++hi;
    // Judged only on a whole window: at the ends of the streams a half window's noise would
    // call a pause moving, and a live window would judge its newest samples otherwise later.
    if (t - h < em.samples.front().t || t + h > em.samples.back().t) {
      if (at[i]) ++r.rejected["moving"];  // (a sample without the reference is counted as such above)
      continue;
    }
    if (!at[i]) {
      if (emMoving(lo, hi)) state[i] = Moving;
      continue;
    }
    if (hi <= lo || !at[lo] || !at[hi]) {
      ++r.rejected["moving"];  // not enough around it to call it still
      if (emMoving(lo, hi)) state[i] = Moving;
      continue;
    }
    const double span = em.samples[hi].t - em.samples[lo].t;
    if (!(span > 0.5 * o.still_window)) {
      ++r.rejected["moving"];
      continue;
    }
    const auto [v_em, w_em] = emRates(lo, hi, span);
    const double v_ref = (at[hi]->position - at[lo]->position).norm() / span;
    const double w_ref = rotationAngle(at[hi]->orientation, at[lo]->orientation) / span;
    if (v_em <= o.still_speed && v_ref <= o.still_speed && w_em <= o.still_rate * rad && w_ref <= o.still_rate * rad) {
      state[i] = Still;
      ++r.still;
    } else {
      state[i] = Moving;
      ++r.rejected["moving"];
    }
  }
  // 4. Segments: still samples without motion or an EM gap between them, within half a voxel
  // of their mean so far (a slow drift below the speed limits is cut every voxel or so; a
  // distance, not the grid's cells, so that noise across a cell's face does not cut a pause
  // sitting on it). Motion is a run of moving samples lasting at least half the still window: any
  // real motion shows in every window around it (a run a window long), while the noise of a
  // pause makes isolated moving samples near the limits, which must not cut it in pieces.
  struct Segment {
    std::vector<std::size_t> samples;
    bool ended = false;
  };
  std::vector<Segment> segments;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();  // of the open segment's positions
  auto near = [&](const Eigen::Vector3d& p) {
    return !(o.voxel > 0) || (p - sum / double(segments.back().samples.size())).norm() <= 0.5 * o.voxel;
  };
  bool open = false;  // the last segment may still grow: nothing since its last sample ended it
  double moving_from = NAN;  // the first moving sample since the open segment's last still one
  // A segment is over only where both streams are in with a whole window: before that, the
  // reference yet to come may show its samples still (a live window's newest samples).
  const double judged_until = std::min(em.samples.back().t, ref.end() + off) - h;
  auto close = [&](double t) {
    segments.back().ended = t <= judged_until;
    open = false;
  };
  for (std::size_t i = 0; i < n; ++i) {
    const double t = em.samples[i].t;
    if (open && t - em.samples[i - 1].t > o.max_gap) close(t);
    if (open && state[i] == Moving) {
      if (std::isnan(moving_from)) moving_from = t;
      if (t - moving_from >= h) close(t);
      continue;
    }
    if (state[i] != Still) continue;
    const Eigen::Vector3d& p = em.samples[i].pose.position;
    if (open && near(p)) {
      segments.back().samples.push_back(i);
      sum += p;
      moving_from = NAN;
      continue;
    }
    if (open) close(t);
    segments.push_back({{i}, false});
    sum = p;
    open = true;
    moving_from = NAN;
  }
  r.segments = long(segments.size());
  // The noise: pooled robust spread of samples about their segment's median, per stream.
  std::vector<double> dev_em, dev_ref;
  std::vector<Eigen::Vector3d> med_em(segments.size()), med_ref(segments.size());
  for (std::size_t s = 0; s < segments.size(); ++s) {
    std::vector<Eigen::Vector3d> pe, pr;
    for (std::size_t i : segments[s].samples) pe.push_back(em.samples[i].pose.position), pr.push_back(at[i]->position);
    med_em[s] = pairing_detail::medianPoint(pe);
    med_ref[s] = pairing_detail::medianPoint(pr);
    if (segments[s].samples.size() < 3) continue;
    for (std::size_t k = 0; k < pe.size(); ++k) dev_em.push_back((pe[k] - med_em[s]).norm()), dev_ref.push_back((pr[k] - med_ref[s]).norm());
  }
  // A floor of a micrometre-ish per unit: noise-free simulations have zero spread.
  const double floor_dev = 1e-9 * std::max(1.0, em.samples.front().pose.position.norm());
  const double lim_em = o.jump_sigmas * std::max(1.4826 * hand_eye_detail::median(dev_em), floor_dev);
  const double lim_ref = o.jump_sigmas * std::max(1.4826 * hand_eye_detail::median(dev_ref), floor_dev);
  auto voxelOf = [&](const Eigen::Vector3d& p) {
    if (!(o.voxel > 0)) return std::make_tuple(0L, 0L, 0L);
    return std::make_tuple(long(std::floor(p.x() / o.voxel)), long(std::floor(p.y() / o.voxel)), long(std::floor(p.z() / o.voxel)));
  };
  // Averaged stations, then one per voxel.
  struct Candidate {
    Stationd station;
    std::size_t count = 0;
    double t = 0;
    StationSegment segment;
  };
  std::map<std::tuple<long, long, long>, Candidate> by_voxel;
  std::vector<Candidate> all;
  for (std::size_t s = 0; s < segments.size(); ++s) {
    std::vector<Eigen::Vector3d> pe, pr;
    std::vector<Eigen::Quaterniond> qe, qr;
    long last_line = 0;
    double last_t = 0;
    for (std::size_t i : segments[s].samples) {
      if ((em.samples[i].pose.position - med_em[s]).norm() > lim_em || (at[i]->position - med_ref[s]).norm() > lim_ref) {
        ++r.rejected["jump"];
        continue;
      }
      pe.push_back(em.samples[i].pose.position);
      pr.push_back(at[i]->position);
      qe.push_back(em.samples[i].pose.orientation);
      qr.push_back(at[i]->orientation);
      last_line = em.samples[i].line;
      last_t = em.samples[i].t;
    }
    if (long(pe.size()) < o.min_samples) {
      r.rejected["short_segment"] += long(pe.size());
      continue;
    }
    Candidate c;
    c.count = pe.size();
    c.t = last_t;
    c.segment = {em.samples[segments[s].samples.front()].t, em.samples[segments[s].samples.back()].t, segments[s].ended};
    Eigen::Vector3d me = Eigen::Vector3d::Zero(), mr = Eigen::Vector3d::Zero();
    for (std::size_t k = 0; k < pe.size(); ++k) me += pe[k], mr += pr[k];
    c.station.measured = Posed(pairing_detail::meanRotation(qe), me / double(pe.size()));
    c.station.true_pose = Posed(pairing_detail::meanRotation(qr), mr / double(pr.size()));
    c.station.line = last_line;  // the EM file's line of the segment's last sample
    if (o.voxel <= 0 || !o.one_per_voxel) {
      all.push_back(c);
      continue;
    }
    const auto key = voxelOf(c.station.measured.position);
    const auto it = by_voxel.find(key);
    if (it == by_voxel.end()) {
      by_voxel[key] = c;
    } else if (o.keep_recent ? c.t > it->second.t : c.count > it->second.count) {
      r.rejected["superseded"] += long(it->second.count);
      it->second = c;
    } else {
      r.rejected["superseded"] += long(c.count);
    }
  }
  for (const auto& [key, c] : by_voxel) all.push_back(c);
  std::sort(all.begin(), all.end(), [](const Candidate& a, const Candidate& b) { return a.t < b.t; });
  CalibrationTabled table;
  table.source = source;
  table.orientation = OrientationColumns::Quaternion;
  for (const Candidate& c : all) {
    table.stations.push_back(c.station);
    r.station_segments.push_back(c.segment);
    r.volume.extend(c.station.measured.position);
  }
  r.stations = long(table.size());
  if (report) *report = r;
  if (table.stations.empty()) {
    throw InputError(em.source + " and " + ref.source + ": no still segment of at least " + std::to_string(o.min_samples) +
                     " samples (" + std::to_string(r.still) + " still samples of " + std::to_string(r.samples) +
                     "); hold the sensor still at each place, or raise --still-speed / --still-rate");
  }
  return table;
}

#endif  // definition

}  // namespace emtc
