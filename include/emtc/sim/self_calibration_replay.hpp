// emtc: a simulated recording replayed through a SelfCalibrator as the self-calibration node
// drives it (a collect() every worker step, a refit when due, the candidate swapped in when it is
// better, once its fit has had the time a refit takes), with the corrected error along the
// walked path. ROS-free and deterministic: the tests and the README's figures come from it.
#pragma once

#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <random>
#include <vector>

#include "emtc/online/self_calibrator.hpp"
#include "emtc/sim/reference_streams.hpp"

namespace emtc::sim {

struct ReplayOptions {
  double step_s = 0.5;     ///< the node's worker period (its collect() and refit checks)
  /// A candidate is swapped in this long after its refit started (the node fits in the
  /// background), s: fixed, so that a replay does not depend on how busy the machine is; one
  /// worker step by default (the demo's refits take 0.02-0.1 s on its 15-60 stations; 3-7 s
  /// when the physics model was a candidate); 0: at once; negative: each fit's own measured time.
  double fit_latency_s = 0.5;
  double window_s = 10;    ///< error windows along the path
  double until_s = std::numeric_limits<double>::infinity();  ///< stop after this much of the recording
  /// The node's worker runs on wall time, not at the stream's steps: each collect() comes up to
  /// this much after its step (uniform, seeded by jitter_seed), with the EM stream fed up to then.
  double collect_jitter_s = 0;
  /// The reference arrives this much after its EM-clock time (the optical tracker's latency, a
  /// tf buffer, a slow network), s.
  double reference_lag_s = 0;
  unsigned jitter_seed = 1;
};

/// Streams a recording into a SelfCalibrator as tf carries it: scene units converted to metres,
/// each stream with its own stamps, the reference once its EM-clock time has passed.
class StreamFeeder {
 public:
  StreamFeeder(const ReferenceRecording& rec, double metres_per_unit) : rec_(rec), metres_per_unit_(metres_per_unit) {}
  /// The EM samples stamped up to t (EM clock).
  void emUntil(SelfCalibrator& sc, double t) {
    for (; ie_ < rec_.em.samples.size() && rec_.em.samples[ie_].t <= t; ++ie_) sc.addEm(rec_.em.samples[ie_].t, inMetres(rec_.em.samples[ie_].pose));
  }
  /// The reference samples whose EM-clock time is up to t.
  void referenceUntil(SelfCalibrator& sc, double t) {
    for (; ir_ < rec_.reference.samples.size() && rec_.reference.samples[ir_].t + rec_.time_offset <= t; ++ir_) {
      sc.addReference(rec_.reference.samples[ir_].t, inMetres(rec_.reference.samples[ir_].pose));
    }
  }
  void until(SelfCalibrator& sc, double t) {
    emUntil(sc, t);
    referenceUntil(sc, t);
  }
  /// Whether every EM sample has been fed.
  bool done() const { return ie_ >= rec_.em.samples.size(); }

 private:
  Posed inMetres(Posed p) const {
    p.position *= metres_per_unit_;
    return p;
  }
  const ReferenceRecording& rec_;
  double metres_per_unit_;
  std::size_t ie_ = 0, ir_ = 0;
};

/// Mean errors of the EM readings against the truth in [t0, t1): raw and through the calibration
/// active at each sample (position in scene units, rotation in degrees).
struct ReplayWindow {
  double t0 = 0, t1 = 0;  ///< s from the start of the recording
  double raw = NAN, corrected = NAN, raw_deg = NAN, corrected_deg = NAN;
  long samples = 0;
};

struct ReplaySwap {
  double t = 0;  ///< s from the start of the recording, when the candidate became active
  std::size_t stations = 0;
  double holdout_error = NAN, fit_seconds = 0;
  double change_threshold = NAN;  ///< the one setActive derived for it, unit
};

struct ReplayResult {
  std::vector<ReplayWindow> windows;
  std::vector<ReplaySwap> swaps;
  std::vector<EnvironmentChange> changes;  ///< t on the EM clock
  std::vector<LiveStation> collected;      ///< every station collect() returned, in order
  /// (from s after the start, calibration): the calibration in use from then on.
  std::vector<std::pair<double, std::shared_ptr<const Calibrationd>>> active;
  std::size_t refits = 0;
  double longest_fit_s = 0;
  /// The calibration in use at s after the start (null: none yet).
  std::shared_ptr<const Calibrationd> activeAt(double s) const {
    std::shared_ptr<const Calibrationd> c;
    for (const auto& [t, cal] : active) {
      if (t <= s) c = cal;
    }
    return c;
  }
};

/// Position and rotation error of one reading against its truth, through `cal` (null: raw).
inline std::pair<double, double> readingError(const Posed& measured, const Posed& truth, const Calibrationd* cal) {
  const Posed p = cal ? cal->correct(measured, OutOfVolume::Clamp).pose : measured;
  return {(p.position - truth.position).norm(), p.orientation.angularDistance(truth.orientation) * 180 / EIGEN_PI};
}

/// Against what the errors are measured. The tracker frame itself is not observable from a
/// reference: a rigid part of the distortion is indistinguishable from an error of the hand-eye Y
/// (the correction's affine terms absorb one as well as the other), so a self-calibration learns
/// poses in the frame its registration defines. `Truth`: the simulator's truth in the tracker
/// frame (gauge included: what a monitor of the tracker frame sees). `Reference`: the true
/// marker pose carried into the tracker frame by each calibration's own registration (what the
/// reference tracker can check, and what held-out errors measure; raw readings as for Truth
/// where no calibration is active).
enum class ErrorFrame { Truth, Reference };

/// Mean errors over the readings of `rec` in [t0, t1) s from its start, each through the
/// calibration `calibrationAt(s)` returns (null: raw): what an error monitor along the walked
/// path shows.
template <typename CalibrationAt>
ReplayWindow pathError(const ReferenceRecording& rec, CalibrationAt&& calibrationAt, double t0, double t1,
                       ErrorFrame frame = ErrorFrame::Truth) {
  ReplayWindow w;
  w.t0 = t0;
  w.t1 = t1;
  if (rec.em.samples.empty()) return w;
  const double start = rec.em.samples.front().t;
  double raw = 0, cor = 0, raw_deg = 0, cor_deg = 0;
  for (std::size_t i = 0; i < rec.em.samples.size() && i < rec.em_truth.samples.size(); ++i) {
    const double s = rec.em.samples[i].t - start;
    if (s < t0 || !(s < t1)) continue;
    const Calibrationd* cal = calibrationAt(s);
    Posed truth = rec.em_truth.samples[i].pose;
    if (frame == ErrorFrame::Reference && cal && cal->registration()) {
      const Posed marker = rec.tracker_from_reference.inverse() * truth * rec.marker_from_sensor.inverse();
      truth = cal->registration()->toTracker(marker);
    }
    const auto [rp, ra] = readingError(rec.em.samples[i].pose, truth, nullptr);
    const auto [cp, ca] = readingError(rec.em.samples[i].pose, truth, cal);
    raw += rp, raw_deg += ra, cor += cp, cor_deg += ca;
    ++w.samples;
  }
  if (w.samples) {
    const double n = double(w.samples);
    w.raw = raw / n, w.raw_deg = raw_deg / n, w.corrected = cor / n, w.corrected_deg = cor_deg / n;
  }
  return w;
}

/// The same through one fixed calibration.
inline ReplayWindow pathError(const ReferenceRecording& rec, const Calibrationd* cal, double t0, double t1,
                              ErrorFrame frame = ErrorFrame::Truth) {
  return pathError(rec, [cal](double) { return cal; }, t0, t1, frame);
}

/// Streams `rec` (scene units, converted to metres by `metres_per_unit` as tf would carry them)
/// into `sc` step by step; the reference arrives when its EM-clock time has passed. Returns the
/// swaps, the changes reported and the error per window with the calibration active then.
inline ReplayResult replaySelfCalibration(SelfCalibrator& sc, const ReferenceRecording& rec, double metres_per_unit,
                                          const ReplayOptions& o = {}) {
  ReplayResult out;
  if (rec.em.samples.empty()) return out;
  const double start = rec.em.samples.front().t;
  StreamFeeder feeder(rec, metres_per_unit);
  std::mt19937 jitter(o.jitter_seed);
  std::uniform_real_distribution<double> late(0, std::max(0.0, o.collect_jitter_s));
  std::optional<CalibrationCandidate> pending;  // fitting "in the background"
  double pending_ready = 0;
  const auto swapIn = [&](const CalibrationCandidate& c, double s) {
    sc.setActive(c.calibration, c.newest_station_t);
    out.active.push_back({s, c.deployed ? c.deployed : c.calibration});  // what the node writes and corrects with
    out.swaps.push_back({s, c.stations, c.holdout_error, c.fit_seconds, sc.changeThreshold()});
  };
  if (const auto a = sc.active()) out.active.push_back({0.0, a});
  for (double t = start + o.step_s; !feeder.done() && t - start <= o.until_s + 1e-9; t += o.step_s) {
    const double now = t + (o.collect_jitter_s > 0 ? late(jitter) : 0.0);
    feeder.emUntil(sc, now);
    feeder.referenceUntil(sc, now - o.reference_lag_s);
    if (pending && t - start >= pending_ready) {
      if (pending->better()) swapIn(*pending, t - start);
      pending.reset();
    }
    std::vector<EnvironmentChange> changes;
    for (LiveStation& l : sc.collect(nullptr, &changes)) out.collected.push_back(std::move(l));
    out.changes.insert(out.changes.end(), changes.begin(), changes.end());
    if (!pending && sc.refitDue()) {
      sc.refitStarted();
      try {
        CalibrationCandidate c = sc.fitCandidate();
        ++out.refits;
        out.longest_fit_s = std::max(out.longest_fit_s, c.fit_seconds);
        // The node keeps collecting while it fits: the swap comes when the fit would have ended.
        pending_ready = t - start + (o.fit_latency_s >= 0 ? o.fit_latency_s : c.fit_seconds);
        pending = std::move(c);
        if (o.fit_latency_s == 0) {
          if (pending->better()) swapIn(*pending, t - start);
          pending.reset();
        }
      } catch (const FitError&) {
      }
    }
  }
  // Errors per window along the path, with the calibration active at each reading.
  const double end = std::min(rec.em.samples.back().t - start, o.until_s);
  const auto at = [&out](double s) { return out.activeAt(s).get(); };
  for (double w0 = 0; w0 < end; w0 += o.window_s) out.windows.push_back(pathError(rec, at, w0, std::min(end, w0 + o.window_s)));
  return out;
}

/// `rec` cut to the readings in [t0, t1) s from its start (both streams, on their own clocks).
inline ReferenceRecording cutRecording(const ReferenceRecording& rec, double t0, double t1) {
  ReferenceRecording out = rec;
  const double start = rec.em.samples.empty() ? 0 : rec.em.samples.front().t;
  auto keep = [&](const PoseStream& in, double shift) {
    PoseStream s = in;
    s.samples.clear();
    for (const StampedPose& p : in.samples) {
      const double at = p.t + shift - start;
      if (at >= t0 && at < t1) s.samples.push_back(p);
    }
    return s;
  };
  out.em = keep(rec.em, 0);
  out.em_truth = keep(rec.em_truth, 0);
  out.reference = keep(rec.reference, rec.time_offset);
  return out;
}

/// `a` then `b` (recorded later on the same rig: the same unknowns, b's clocks after a's) as one recording.
inline ReferenceRecording joinedRecording(ReferenceRecording a, const ReferenceRecording& b) {
  a.em.samples.insert(a.em.samples.end(), b.em.samples.begin(), b.em.samples.end());
  a.em_truth.samples.insert(a.em_truth.samples.end(), b.em_truth.samples.begin(), b.em_truth.samples.end());
  a.reference.samples.insert(a.reference.samples.end(), b.reference.samples.begin(), b.reference.samples.end());
  return a;
}

/// The self-calibration demo's metal change: `walk` through the scene, then a steel cart
/// (simulated_tracker's default ~added_metal: an induced dipole of radius 0.12 of the stations'
/// box diagonal) beside a corner of the walked box, and the same user working for `places_after`
/// places in the part of the walked box within 0.25 box sizes of it.
struct MetalChange {
  Scenario before_scene, scene;  ///< without and with the cart
  Eigen::Vector3d cart = Eigen::Vector3d::Zero();  ///< where it is, room frame, scene units
  ReferenceRecording before, after, all;  ///< all: before then after
  double metal_at = 0;                    ///< s from the start of `all` when the cart came
  /// Whether the cart moves the reading at `truth` (room frame) by more than `threshold`
  /// (noise-free): the region it affects.
  bool affected(const Posed& truth, double threshold) const {
    const Posed a = scene.toRoom(scene.tracker.measure(scene.toTransmitter(truth)));
    const Posed b = before_scene.toRoom(before_scene.tracker.measure(before_scene.toTransmitter(truth)));
    return (a.position - b.position).norm() > threshold;
  }
};

inline MetalChange metalCartChange(const Scenario& scene, ReferenceRecordingOptions walk, int places_after, unsigned seed_before,
                                   unsigned seed_after) {
  MetalChange m;
  m.before_scene = m.scene = scene;
  std::mt19937 rng1(seed_before);
  m.before = recordReferenceStreams(scene, walk, rng1);
  Eigen::AlignedBox3d box;
  for (const auto& s : scene.calibration) box.extend(s.position);
  const Eigen::Vector3d half = 0.85 * box.sizes() / 2;
  m.cart = box.center() + Eigen::Vector3d(1.05, -0.6, 1.05).cwiseProduct(half);
  InducedDipole<double> d;
  d.position = scene.toTransmitter(Posed(Eigen::Quaterniond::Identity(), m.cart)).position;
  const double r = 0.12 * box.diagonal().norm();
  d.polarisability = r * r * r * Eigen::Matrix3d::Identity();
  m.scene.tracker.metal.dipoles.push_back(d);
  walk.places = places_after;
  walk.em_clock_start = m.before.em.samples.back().t + 1.0 / walk.em_rate;
  const Eigen::AlignedBox3d near(m.cart - 0.25 * box.sizes(), m.cart + 0.25 * box.sizes());
  walk.walk_box = walk.walk_box ? walk.walk_box->intersection(near) : near;
  if (walk.walk_box->isEmpty()) throw InputError("metalCartChange: the walked box does not reach the cart");
  walk.unknowns = std::make_pair(m.before.tracker_from_reference, m.before.marker_from_sensor);
  std::mt19937 rng2(seed_after);
  m.after = recordReferenceStreams(m.scene, walk, rng2);
  m.all = joinedRecording(m.before, m.after);
  m.metal_at = m.after.em.samples.front().t - m.all.em.samples.front().t;
  return m;
}

}  // namespace emtc::sim
