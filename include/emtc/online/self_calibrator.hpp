// emtc: self-calibration while in use (the seed's open problem): an EM sensor rigidly joined to a
// reference tracker's marker streams both poses; still moments become stations of a calibration
// table as they happen, and the calibration is refitted from them and kept only when it is
// better on stations it was not fitted to. ROS-free: the self-calibration nodelet feeds it from
// tf and runs collect() and fitCandidate() in its background thread.
//
// Frames and units: the EM stream is the sensor in the tracker frame, the reference stream the
// marker in the reference frame, both in metres (ROS) on their own clocks; stations, the table
// and the calibration are in `unit`. The true sensor pose is Y * marker * X (hand-eye, with the
// lever arm), estimated jointly with every refit.
#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <numeric>
#include <optional>
#include <tuple>
#include <vector>

#include "emtc/calibration/compile.hpp"
#include "emtc/fitting.hpp"
#include "emtc/online/live_table.hpp"
#include "emtc/reference/pairing.hpp"

namespace emtc {

struct SelfCalibrationOptions {
  LengthUnit unit = LengthUnit::Metre;  ///< of the table and the calibration
  PairingOptions pairing;               ///< still limits, voxel (in `unit`), time_offset (none: estimated)
  double window_s = 20;                 ///< s of recent streams paired at each collect()
  double offset_window_s = 30;          ///< s of both streams before the first clock-offset estimate
  double offset_longest_s = 90;         ///< re-estimates use up to this much of the streams
  double offset_every_s = 30;           ///< s between re-estimates of the clock offset
  std::size_t min_stations = 30;        ///< fitted stations before the first fit
  std::size_t refit_every = 10;         ///< new stations between refits
  /// And at least this fraction of the fitted stations between refits, except while a changed
  /// region is relearnt and after a probe struck (refit_every then): a refit's cost grows with the stations (6.3 s at
  /// 500), and over hours of use a refit every refit_every stations would hold a core for good
  /// while two more stations out of a thousand change the calibration by little. So the refits'
  /// total cost over a use that records n stations grows as n (a geometric series), not n^2.
  /// 0: refit_every alone.
  double refit_growth = 0.05;
  int holdout_every = 5;                ///< every 5th station is held out: the candidates are judged on them
  std::size_t holdout_recent = 60;      ///< the most recent held-out stations judge
  /// Change detection: a region is a cube of change_region voxels; a change is reported when
  /// change_probes consecutive pauses there or in its neighbours, the last there (each probed
  /// once, when it has ended; one broken by a noisy sample is one), exceed the threshold where
  /// they are: change_factor times the 90th percentile of the active calibration's errors on its
  /// held-out stations (grown away from its stations as the error model grows, error_model.hpp),
  /// and change_sigmas times its own local error estimate there; in a region where the active
  /// calibration had at least 2 stations (the region and its neighbours), within change_support
  /// spacings of one. On four 520-s walks without metal (README) this reported 0 changes where
  /// the held-out threshold alone reported 1, 4, 0 and 5.
  int change_region = 3;
  int change_probes = 2;
  double change_factor = 2.5;
  /// A pause is probed only within change_support times the stations' spacing (the median
  /// distance of each to its nearest) of one of the active calibration's stations: farther away
  /// its error is the calibration's extrapolation into a gap, which no held-out station measured
  /// (they lie among the fitted ones), not a change; the pause becomes a station, and the next
  /// calibration covers the gap. (On 520-s walks without metal, the one false alarm of seed 1001
  /// was a probe 3.4 spacings from the nearest station.)
  double change_support = 1.5;
  /// Held-out stations the active calibration needs before it judges a change: a 90th
  /// percentile of fewer is the largest of them (a young calibration, 15-20 stations with 3-4
  /// held out, raised false alarms at every place it had not yet learnt).
  std::size_t change_min_held_out = 8;
  /// And a probe strikes only beyond change_sigmas times the calibration's own error estimate
  /// where it is (from the errors of the held-out stations nearest it, each its own, grown away
  /// from them: error_model.hpp): the error of a calibration is not the same
  /// everywhere, and where the distortion is steep it is several times its 90th percentile
  /// (probes there were 3-13 times the threshold from the held-out stations alone, with the
  /// pairing within 0.1 mm of the truth). (A 5-fold cross-validation over the fitted stations,
  /// five more fits of the model at each swap, did better still on the same walks: README.
  /// Keeping half the held-out stations out of judging, against the winner's bias of a
  /// calibration swapped in for doing better on them, made no difference once either local
  /// estimate was used, and delayed the first threshold.) 0: the held-out threshold alone.
  double change_sigmas = 3;
  /// s (EM clock) a changed region is being relearnt: a later change elsewhere does not retire
  /// the stations recorded there (its grown box: the region and its neighbours) since, which are
  /// the new environment's, and its grown box is not probed again until a calibration fitted on
  /// stations recorded since the change is active (one fitted on a few new stations there still
  /// misses by much, which is not a new change; but neither a false alarm nor an early change
  /// may blind the box to the next one for long); 0: probed again at the next swap.
  double relearn_s = 120;
  /// While a region is relearnt, moving samples there are stations too (the reference
  /// interpolated at the EM stamp, as for a still sample), one per relearn_voxel (unit; <= 0:
  /// twice voxel: each refit's cost grows with the stations), the latest: the new field is
  /// sampled along the whole path, not only at the pauses.
  /// Only below relearn_speed (unit/s; NaN: 0.5 m/s) and relearn_rate (deg/s), both streams, so
  /// that a millisecond of clock error costs at most half a millimetre.
  bool relearn_moving = true;
  double relearn_voxel = 0;
  double relearn_speed = NAN;
  double relearn_rate = 90;
  /// While a change is relearnt (relearn_s after its detection), the candidates are judged on the
  /// held-out stations recorded since it, once there are judge_since_change of them: those from
  /// before were measured in the old environment (outside the changed region too, as far as the
  /// new metal reaches), and the most recent holdout_recent are mostly them for a while, so the
  /// calibration that learnt the old environment would win on them however wrong it is now.
  std::size_t judge_since_change = 3;
  FitRequest request;                   ///< the model (default: auto)
  /// Without the physics candidate by default: its search for the metal (random starts for each
  /// dipole) took 3.3 s of a 3.4-s refit on 15-30 stations (the other 23 candidates 0.07 s), so
  /// that each swap came seconds after the stations it was fitted for, and it needs the
  /// transmitter's pose in the registered tracker frame, which the hand-eye registration only
  /// estimates. On eight recordings of the demo's walk, live/offline after 60 s went from
  /// 0.92-1.60 with it to 0.96-1.09 without it and refit_every 2 (0.83-1.29 on eight more not
  /// used in choosing this; README). `physics` set: a candidate.
  SelectionOptions selection = [] {
    SelectionOptions s;
    s.physics.reset();
    return s;
  }();
  FitOptions fit;
};

/// One look of change detection at a pause: the active calibration's error there against the
/// threshold where it is (for diagnostics and for measuring the false-alarm rate).
struct ChangeProbe {
  double t = 0;                    ///< EM clock, s: the pause's end
  Eigen::Vector3d position;        ///< measured, unit
  double error = NAN;              ///< the active calibration's position error there, unit
  double threshold = NAN;          ///< there (grown with the distance to the stations), unit
  double nearest = NAN;            ///< distance to the nearest station of the active calibration, unit
  double spacing = NAN;            ///< their spacing, unit
  bool supported = false;          ///< near enough to the stations to be judged (change_support)
  bool strike = false;             ///< supported and above the threshold
};

/// A refitted calibration and how it did on the held-out stations.
struct CalibrationCandidate {
  /// Fitted without the held-out stations: what is judged (and what change detection compares).
  std::shared_ptr<const Calibrationd> calibration;
  /// The same model refitted to every station, held-out ones included: what is written and used
  /// (chosen on stations it did not see, then fitted to all of them, as a user would offline).
  std::shared_ptr<const Calibrationd> deployed;
  FitReport report;
  std::size_t stations = 0, held_out = 0;
  double holdout_error = NAN;         ///< mean position error on the held-out stations, unit
  double active_holdout_error = NAN;  ///< the active calibration's on the same stations (NaN: none)
  double hand_eye_rms = NAN;          ///< registration residual on corrected readings, unit (NaN: rigid, a held orientation)
  std::size_t judged = 0;             ///< held-out stations the two errors are means over
  double judged_since = NAN;          ///< EM clock: judged on those recorded since this change (NaN: the recent ones)
  double newest_station_t = -INFINITY;  ///< EM clock: the newest station it was fitted on
  double fit_seconds = 0;
  bool better() const { return std::isfinite(holdout_error) && !(active_holdout_error <= holdout_error); }
};

class SelfCalibrator {
 public:
  explicit SelfCalibrator(SelfCalibrationOptions o) : o_(std::move(o)) {
    if (o_.pairing.time_offset) offset_ = o_.pairing.time_offset;
    if (o_.min_stations < 4) throw InputError("min_stations must be at least 4");
    if (o_.refit_every < 1) throw InputError("refit_every must be at least 1");
    if (!(o_.refit_growth >= 0 && o_.refit_growth <= 10)) throw InputError("refit_growth must be 0..10");
    if (o_.holdout_every < 2) throw InputError("holdout_every must be at least 2");
    if (!(o_.relearn_s >= 0)) throw InputError("relearn_s must be at least 0");
  }

  const SelfCalibrationOptions& options() const { return o_; }

  /// A sample of the EM sensor (tracker frame, metres, EM clock). Thread-safe, O(1) amortised.
  void addEm(double t, const Posed& p) { add(em_, t, p); }
  /// A sample of the marker (reference frame, metres, reference clock). Thread-safe.
  void addReference(double t, const Posed& p) { add(ref_, t, p); }

  /// Resumes from the live table recorded earlier (online/live_table.hpp): its records replayed
  /// in order give the same stations (ids, held-out ones, kinds, times) and the same retirements
  /// as when they were recorded, and the changes' regions are relearnt for what is left of their
  /// relearn_s.
  void restore(const LiveTable& table) {
    std::lock_guard<std::mutex> lock(stations_mutex_);
    for (const LiveTableRecord& r : table.records) {
      if (r.is_change) {
        pruneRelearning(r.change.t);  // as the probe that found it did
        applyChange(r.change);
      } else {
        acceptLocked(r.station.station, r.station.t, r.station.moving);
      }
    }
    fitted_since_ = 0;
  }
  /// Resumes from a plain calibration table (rows in recording order, all still stations at t = 0;
  /// a later row supersedes an earlier one in its voxel, as when they were recorded).
  void restore(const CalibrationTabled& table) {
    LiveTable live;
    for (const Stationd& s : table.stations) {
      LiveTableRecord r;
      r.station.station = s;
      live.records.push_back(r);
    }
    restore(live);
  }

  /// Pairs the recent streams and accepts the still segments that ended since the last call;
  /// returns them, in order, for the table file. `superseded` counts stations they replaced.
  std::vector<LiveStation> collect(long* superseded = nullptr, std::vector<EnvironmentChange>* changes = nullptr) {
    std::vector<LiveStation> out;
    PoseStream em, ref;
    snapshot(&em, &ref);
    if (em.samples.size() < 10 || ref.samples.size() < 10) return out;
    updateOffset(em, ref);
    if (!offset_) return out;
    // Pair only the recent window. A pause counts once it has ended (motion, an EM gap or another
    // pause after it: pairStreams says which), and once: by its last still sample, which later
    // windows see the same however the worker's calls fall against the streams (a pause in
    // progress, or one whose reference has not all arrived, waits; a pause longer than the
    // window is cut at its start, not at its end). The window reaches back to
    // where the last one began, so that nothing kept goes unpaired: the first call with a clock
    // offset pairs all that is kept, and the pauses of the wait for the offset (30 s of both
    // streams) are stations too.
    const double end = em.end();
    {
      std::lock_guard<std::mutex> lock(stations_mutex_);
      now_ = end;
    }
    trimFront(&em, std::min(end - o_.window_s, next_window_start_));
    next_window_start_ = end - o_.window_s;
    PairingOptions po = o_.pairing;
    po.time_offset = *offset_;
    po.one_per_voxel = false;  // every pause, in order: accept() keeps the latest per voxel
    CalibrationTabled paired;
    PairingReport r;
    try {
      paired = pairStreams(em, ref, po, &r);
    } catch (const InputError&) {
      return out;  // nothing still in the window, or no overlap yet
    }
    std::vector<std::size_t> fresh;  // the pauses ended since the last call
    for (std::size_t i = 0; i < paired.stations.size(); ++i) {
      const StationSegment& g = r.station_segments[i];
      if (g.ended && g.end > last_segment_end_) fresh.push_back(i);
    }
    // Probes first, each pause once, with all its samples: a change retires the stations
    // recorded before it, not the new ones that showed it.
    for (std::size_t i : fresh) probe(paired.stations[i], r.station_segments[i].start, r.station_segments[i].end, em, changes);
    long replaced = 0;
    for (std::size_t i : fresh) {
      const std::size_t before = stationCount();
      out.push_back(accept(paired.stations[i], r.station_segments[i].end));
      if (stationCount() == before) ++replaced;
      last_segment_end_ = r.station_segments[i].end;
    }
    // Moving samples up to where both streams are in, less the still window their speeds need.
    const double paired_end = std::min(end, ref.end() + *offset_);
    if (o_.relearn_moving) collectMoving(em, ref, *offset_, paired_end - po.still_window, &out, &replaced);
    if (superseded) *superseded = replaced;
    return out;
  }

  /// Whether enough new stations arrived for a refit.
  bool refitDue() const {
    std::lock_guard<std::mutex> lock(stations_mutex_);
    return fittedCount() >= o_.min_stations && fitted_since_ >= refitIntervalLocked();
  }
  /// New fitted stations the next refit waits for (refit_every, refit_growth).
  std::size_t refitInterval() const {
    std::lock_guard<std::mutex> lock(stations_mutex_);
    return refitIntervalLocked();
  }
  /// Marks a refit as taken (call when the fit starts, so stations arriving meanwhile count for the next).
  void refitStarted() {
    std::lock_guard<std::mutex> lock(stations_mutex_);
    fitted_since_ = 0;
    strike_since_refit_ = false;
  }

  /// Fits a candidate to the current stations (hand-eye registration jointly with the model) and
  /// judges it and the active calibration on the held-out stations. Throws FitError when the
  /// stations cannot determine it (too few, one rotation axis). Thread-safe; slow: call it from a
  /// background thread.
  CalibrationCandidate fitCandidate() const {
    const auto start = std::chrono::steady_clock::now();
    CalibrationTabled fitted, held, held_all, judged;
    std::shared_ptr<const Calibrationd> active;
    double since = NAN, newest = -INFINITY;
    {
      std::lock_guard<std::mutex> lock(stations_mutex_);
      fitted = tableOf(false);
      held = tableOf(true);
      held_all = tableOf(true, false);
      active = active_;
      judged = judgedTable(&since);
      for (const auto& [id, l] : live_) newest = std::max(newest, l.t);
    }
    if (fitted.size() < o_.min_stations) {
      throw FitError(std::to_string(fitted.size()) + " stations, fewer than min_stations " + std::to_string(o_.min_stations));
    }
    CalibrationCandidate c;
    c.stations = fitted.size();
    c.held_out = held.size();
    FitOptions fo = o_.fit;
    // A held orientation (a robot keeping the tool's) gives no hand-eye X and needs none: the
    // lever arm never turns, so a rigid registration takes it into its translation.
    Registrationd reg;
    if (distinctMarkerOrientations(fitted) == 1) {
      reg = estimateRegistration(fitted);
    } else {
      const JointHandEye hand_eye = jointHandEye(fitted, fo);
      reg = hand_eye.hand_eye.registration();
      c.hand_eye_rms = hand_eye.pass_rms.empty() ? NAN : hand_eye.pass_rms.back();
    }
    const CalibrationTabled registered = registeredTable(fitted, reg);
    const std::vector<ModelSpec> specs = candidatesFor(registered, o_.request, o_.selection);
    FitResult<double> fit = specs.size() == 1 ? fitModel(registered, specs[0], fo) : fitSelected(registered, specs, fo, o_.selection);
    c.report = fit.report;
    const Calibrationd cal = fit.calibration.withRegistration(reg);
    c.newest_station_t = newest;
    c.judged = judged.size();
    c.judged_since = since;
    c.holdout_error = holdoutError(cal, judged);
    // The per-place error estimate the correction node publishes: from these held-out stations.
    double rms2 = 0, angle = 0;
    for (const Stationd& s : held.stations) {
      const Posed truth = reg.toTracker(s.true_pose), corrected = cal.correct(s.measured, OutOfVolume::Clamp).pose;
      rms2 += (corrected.position - truth.position).squaredNorm();
      angle += corrected.orientation.angularDistance(truth.orientation);
    }
    ErrorModel em;
    if (!held.stations.empty()) {
      const double n = double(held.size());
      em = errorModelFor(registered, std::sqrt(rms2 / n), rmsFromMeanAngle(angle / n),
                         std::to_string(held.size()) + " held-out stations of the self-calibration");
    }
    const auto published = std::make_shared<const Calibrationd>(em.valid() ? cal.withErrorModel(em) : cal);
    // The yardstick carries instead a local error estimate from every held-out station's own
    // error (no refit: they are out of its fit), from which change detection judges a probe
    // where it is.
    c.calibration = published;
    if (o_.change_sigmas > 0 && held_all.size() >= 2) {
      std::vector<double> dp, dr;
      for (const Stationd& s : held_all.stations) {
        const Posed truth = reg.toTracker(s.true_pose), corrected = cal.correct(s.measured, OutOfVolume::Clamp).pose;
        dp.push_back((corrected.position - truth.position).norm());
        dr.push_back(corrected.orientation.angularDistance(truth.orientation));
      }
      const double rms = std::sqrt(std::inner_product(dp.begin(), dp.end(), dp.begin(), 0.0) / double(dp.size()));
      const double rot = std::sqrt(std::inner_product(dr.begin(), dr.end(), dr.begin(), 0.0) / double(dr.size()));
      const ErrorModel local = errorModelFor(registeredTable(held_all, reg), rms, rot,
                                             std::to_string(held_all.size()) + " held-out stations, each its own error", std::move(dp), std::move(dr));
      if (local.valid()) c.calibration = std::make_shared<const Calibrationd>(cal.withErrorModel(local));
    }
    const std::optional<ModelSpec> chosen = chosenSpec(specs, fit.report);
    // The model chosen, refitted to all stations for use (its errors estimated by the held-out ones).
    // Without a spec for it (a stacked ensemble the selection built) the judged fit is used as it is.
    c.deployed = published;
    if (chosen && !held.stations.empty()) {
      CalibrationTabled all = fitted;
      all.stations.insert(all.stations.end(), held.stations.begin(), held.stations.end());
      try {
        const Calibrationd full = fitModel(registeredTable(all, reg), *chosen, fo).calibration.withRegistration(reg);
        c.deployed = std::make_shared<const Calibrationd>(em.valid() ? full.withErrorModel(em) : full);
      } catch (const FitError&) {
      }
    }
    // What is deployed is compiled (O(1) per correction, its deviation measured and stored), so
    // that the node corrects with exactly what the file holds; the yardstick stays exact.
    if (worthCompiling(c.deployed->modelType())) {
      c.deployed = std::make_shared<const Calibrationd>(compileCalibration(*c.deployed).calibration);
    }
    if (active) c.active_holdout_error = holdoutError(*active, judged);
    c.fit_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return c;
  }

  /// The calibration in use (null before the first).
  std::shared_ptr<const Calibrationd> active() const {
    std::lock_guard<std::mutex> lock(stations_mutex_);
    return active_;
  }
  /// Makes `c` the calibration in use; its errors on the held-out stations set the change
  /// threshold, and changed regions are cleared. `learnt_until` (EM clock; the candidate's
  /// newest_station_t): the regions changed before it are probed again (it has learnt from them
  /// since their change).
  void setActive(std::shared_ptr<const Calibrationd> c, double learnt_until = -INFINITY) {
    std::lock_guard<std::mutex> lock(stations_mutex_);
    for (Relearning& r : relearning_) r.learnt = r.learnt || learnt_until > r.t;
    active_ = std::move(c);
    active_stations_.clear();
    for (const auto& [id, l] : live_) active_stations_.push_back(l.station.measured.position);
    changed_.clear();
    // (Strikes stay: they are pauses the calibrations in use missed, and the next pause there
    // is judged by this one; one that has learnt the place clears them there.)
    threshold_ = NAN;
    active_spacing_ = NAN;
    {
      std::vector<double> d;  // each station's distance to its nearest (the error model's spacing)
      for (std::size_t i = 0; i < active_stations_.size(); ++i) {
        double best = INFINITY;
        for (std::size_t j = 0; j < active_stations_.size(); ++j) {
          const double dij = (active_stations_[i] - active_stations_[j]).norm();
          if (j != i && dij > 0) best = std::min(best, dij);
        }
        if (std::isfinite(best)) d.push_back(best);
      }
      if (!d.empty()) active_spacing_ = hand_eye_detail::median(d);
    }
    if (!active_ || !active_->registration()) return;
    std::vector<double> e;
    for (const Stationd& s : tableOf(true).stations) e.push_back(stationError(*active_, s));
    if (e.size() < std::max<std::size_t>(4, o_.change_min_held_out)) return;  // too few to know the calibration's own error
    std::sort(e.begin(), e.end());
    threshold_ = o_.change_factor * e[std::size_t(0.9 * double(e.size() - 1))];
  }
  /// The change threshold in use (NaN: none yet), unit.
  double changeThreshold() const {
    std::lock_guard<std::mutex> lock(stations_mutex_);
    return threshold_;
  }
  /// The latest probes of change detection (up to 1000), oldest first.
  std::vector<ChangeProbe> recentProbes() const {
    std::lock_guard<std::mutex> lock(stations_mutex_);
    return std::vector<ChangeProbe>(probes_.begin(), probes_.end());
  }
  /// Regions reported changed since the active calibration was set.
  std::vector<EnvironmentChange> changedRegions() const {
    std::lock_guard<std::mutex> lock(stations_mutex_);
    return changed_;
  }

  /// Position error of `cal` at a station (through its registration), unit.
  static double stationError(const Calibrationd& cal, const Stationd& s) {
    return (cal.correct(s.measured, OutOfVolume::Clamp).pose.position - cal.registration()->toTracker(s.true_pose).position).norm();
  }

  /// Forgets every station and the active calibration (the table file is the caller's).
  void reset() {
    std::lock_guard<std::mutex> lock(stations_mutex_);
    live_.clear();
    by_voxel_.clear();
    by_moving_voxel_.clear();
    last_moving_t_ = -1e300;
    active_.reset();
    fitted_since_ = 0;
    strike_since_refit_ = false;
    next_id_ = 0;
    active_stations_.clear();
    changed_.clear();
    relearning_.clear();
    strikes_.clear();
    probes_.clear();
    last_probe_end_ = -1e300;
    threshold_ = NAN;
    active_spacing_ = NAN;
  }

  /// Mean position error of `cal` (through its registration) on `table`'s stations, unit.
  static double holdoutError(const Calibrationd& cal, const CalibrationTabled& table) {
    if (table.stations.empty() || !cal.registration()) return NAN;
    double sum = 0;
    for (const Stationd& s : table.stations) {
      const Posed truth = cal.registration()->toTracker(s.true_pose);
      sum += (cal.correct(s.measured, OutOfVolume::Clamp).pose.position - truth.position).norm();
    }
    return sum / double(table.size());
  }

  // What the diagnostics show.
  std::optional<double> timeOffset() const {
    std::lock_guard<std::mutex> lock(stations_mutex_);
    return offset_;
  }
  /// Clock-offset estimates tried so far, kept or refused (one per offset_every_s once an
  /// offset is in use).
  std::size_t offsetEstimates() const { return offset_estimates_; }
  std::size_t stationCount() const {
    std::lock_guard<std::mutex> lock(stations_mutex_);
    return liveCount();
  }
  std::size_t heldOutCount() const {
    std::lock_guard<std::mutex> lock(stations_mutex_);
    return tableOf(true).size();
  }
  /// The stations in use (one per voxel), in recording order.
  std::vector<LiveStation> stations() const {
    std::lock_guard<std::mutex> lock(stations_mutex_);
    std::vector<LiveStation> out;
    for (const auto& [id, s] : live_) out.push_back(s);
    return out;
  }
  /// The table of the stations in use, fitted and held out alike (the compacted table file).
  CalibrationTabled table() const {
    std::lock_guard<std::mutex> lock(stations_mutex_);
    CalibrationTabled t = tableOf(false);
    const CalibrationTabled h = tableOf(true);
    t.stations.insert(t.stations.end(), h.stations.begin(), h.stations.end());
    return t;
  }
  /// The voxel (integer cell of size pairing.voxel) of a position in `unit`.
  std::tuple<long, long, long> voxelOf(const Eigen::Vector3d& p) const { return cellOf(p, o_.pairing.voxel > 0 ? o_.pairing.voxel : 1e-9); }

 private:
  struct Buffer {
    std::mutex mutex;
    std::deque<StampedPose> samples;
  };

  void add(Buffer& b, double t, const Posed& p_m) {
    StampedPose s{t, p_m, 0};
    s.pose.position /= metresPer(o_.unit);
    std::lock_guard<std::mutex> lock(b.mutex);
    if (!b.samples.empty() && !(t > b.samples.back().t)) return;  // out of order or repeated: dropped
    b.samples.push_back(s);
    const double keep = std::max({o_.window_s, o_.offset_window_s, o_.offset_longest_s}) + 5.0;
    while (!b.samples.empty() && b.samples.front().t < t - keep) b.samples.pop_front();
  }

  void snapshot(PoseStream* em, PoseStream* ref) {
    {
      std::lock_guard<std::mutex> lock(em_.mutex);
      em->samples.assign(em_.samples.begin(), em_.samples.end());
    }
    {
      std::lock_guard<std::mutex> lock(ref_.mutex);
      ref->samples.assign(ref_.samples.begin(), ref_.samples.end());
    }
    em->source = "EM stream";
    ref->source = "reference stream";
  }

  static void trimFront(PoseStream* s, double t0) {
    const auto it = std::lower_bound(s->samples.begin(), s->samples.end(), t0, [](const StampedPose& a, double v) { return a.t < v; });
    s->samples.erase(s->samples.begin(), it);
  }

  // The clock offset: estimated once enough of both streams is in, then re-estimated now and
  // then over all that is kept; the median of the estimates from the longest spans (within 10%
  // of the longest: a longer stretch of rotation correlates more sharply).
  void updateOffset(const PoseStream& em, const PoseStream& ref) {
    if (o_.pairing.time_offset) return;
    const double span = em.end() - em.start();
    if (span < o_.offset_window_s) return;
    if (offset_ && em.end() < last_offset_at_ + o_.offset_every_s) return;
    // Once an offset is in use, a re-estimate that is refused waits like one that is kept: near
    // metal the EM orientation turns as the sensor moves and the true lag's correlation falls
    // below the bar for as long as the work stays there (0.45-0.50 by the cart of the metal
    // replay), so trying again at every step only spends a core on the same refusal.
    last_offset_at_ = em.end();  // (before the first offset the wait above does not apply)
    ++offset_estimates_;
    TimeAlignmentOptions ao = o_.pairing.alignment;
    ao.max_gap = o_.pairing.max_gap;
    try {
      const TimeAlignment a = estimateTimeOffset(em, ref, ao);
      if (!(a.correlation > 0.5)) return;  // not enough motion to correlate yet
      estimates_.push_back({span, a.offset});
      double longest = 0;
      for (const auto& [s, v] : estimates_) longest = std::max(longest, s);
      std::vector<double> e;
      for (const auto& [s, v] : estimates_) {
        if (s >= 0.9 * longest) e.push_back(v);
      }
      std::lock_guard<std::mutex> lock(stations_mutex_);
      offset_ = hand_eye_detail::median(e);
    } catch (const InputError&) {
    }
  }

  using Cell = std::tuple<long, long, long>;
  /// The integer cell of size `size` holding p (voxels, regions, relearn voxels).
  static Cell cellOf(const Eigen::Vector3d& p, double size) {
    return {long(std::floor(p.x() / size)), long(std::floor(p.y() / size)), long(std::floor(p.z() / size))};
  }
  // The edge of a change region (unit): change_region voxels.
  double regionSize() const { return (o_.pairing.voxel > 0 ? o_.pairing.voxel : 1.0) * o_.change_region; }
  Cell regionOf(const Eigen::Vector3d& p) const { return cellOf(p, regionSize()); }
  // The lowest corner of a change region.
  Eigen::Vector3d regionCorner(const Cell& cell) const {
    const double r = regionSize();
    return Eigen::Vector3d(double(std::get<0>(cell)) * r, double(std::get<1>(cell)) * r, double(std::get<2>(cell)) * r);
  }

  // One probe: the active calibration's error at a still place. A region whose probes exceed
  // the threshold change_probes times in a row has changed: reported once, its stations (and
  // its neighbours', recorded before now) retired so that the new ones there are learnt.
  void probe(const Stationd& s, double start, double t, const PoseStream& em, std::vector<EnvironmentChange>* changes) {
    std::lock_guard<std::mutex> lock(stations_mutex_);
    if (!active_ || !active_->registration() || !std::isfinite(threshold_)) return;
    // One pause broken in two is one look, not two pauses in a row: by a noisy sample (within
    // two still windows), or by an optical dropout of any length, when the EM stream shows the
    // sensor never left the place in between (the first false change of a three-hour walk was one
    // pause probed twice 0.7 s apart, at the same place).
    const double same_place = 0.5 * (o_.pairing.voxel > 0 ? o_.pairing.voxel : 0);
    bool continued = (s.measured.position - last_probe_position_).norm() <= same_place;
    if (continued && start - last_probe_end_ > 2 * o_.pairing.still_window) {
      continued = stayedNear(em, last_probe_end_, start, last_probe_position_, same_place);
    }
    last_probe_end_ = t;
    last_probe_position_ = s.measured.position;
    if (continued) return;
    const Cell cell = regionOf(s.measured.position);
    for (const EnvironmentChange& c : changed_) {
      if (c.region.contains(s.measured.position)) return;  // already reported
    }
    // Being relearnt: a calibration fitted on few new stations there misses by much, which is
    // not a new change, and retiring would throw away the new environment's stations.
    pruneRelearning(t);
    for (const Relearning& r : relearning_) {
      if (!r.learnt && r.box.contains(s.measured.position)) return;
    }
    // Only where the calibration had stations: elsewhere a large error is extrapolation, not a change.
    const double r = regionSize();
    const Eigen::Vector3d lo = regionCorner(cell);
    const Eigen::AlignedBox3d near(lo - Eigen::Vector3d::Constant(r), lo + Eigen::Vector3d::Constant(2 * r));
    int known = 0;
    for (const Eigen::Vector3d& p : active_stations_) known += near.contains(p) ? 1 : 0;
    if (known < 2) return;
    // The threshold where the probe is: the calibration's own error grows away from its
    // stations as the error model has it (error_model.hpp: by sqrt((1 + (d/s)^2) / 2) at
    // distance d from the nearest, s the stations' spacing), so a young calibration's sparse
    // parts do not look changed; beyond change_support spacings it is not judged at all.
    ChangeProbe p;
    p.t = t;
    p.position = s.measured.position;
    p.spacing = active_spacing_;
    p.nearest = INFINITY;
    for (const Eigen::Vector3d& q : active_stations_) p.nearest = std::min(p.nearest, (q - s.measured.position).norm());
    const bool spaced = std::isfinite(active_spacing_) && active_spacing_ > 0;
    const double sparse = spaced ? std::sqrt((1 + std::pow(p.nearest / active_spacing_, 2)) / 2) : 1.0;
    p.threshold = threshold_ * std::max(1.0, sparse);
    if (o_.change_sigmas > 0 && active_->errorModel() && active_->errorModel()->valid()) {
      p.threshold = std::max(p.threshold, o_.change_sigmas * active_->errorModel()->sigmaAt(s.measured.position, active_->volume()).first);
    }
    p.error = stationError(*active_, s);
    p.supported = !spaced || p.nearest <= o_.change_support * active_spacing_;
    p.strike = p.supported && p.error > p.threshold;
    probes_.push_back(p);
    if (probes_.size() > kProbesKept) probes_.pop_front();
    if (!p.supported) return;  // neither a strike nor a clearing: the calibration does not know the place
    const double threshold = p.threshold, e = p.error;
    const bool strike = p.strike;
    // A strike: the calibration misses a place, and the pause is a station there; the next refit
    // comes after refit_every, not refit_growth, so that the next pause nearby is judged by one
    // that has learnt it (with refits at 5% growth alone a strike stayed unlearnt for twice as
    // long and the next pause there struck again: a false change at 152 s of a walk without metal).
    if (strike) strike_since_refit_ = true;
    // Two pauses in a row (not two looks at one pause: each is probed once, when it has ended)
    // must show it, the last in the region and the one before in it or a neighbour: new metal
    // moves readings smoothly over more than one region, and one pause may be a fluke (an
    // optical mismatch, a bumped marker). A good pause clears its neighbourhood.
    const auto neighbourhood = [&](auto&& f) {
      for (long dx = -1; dx <= 1; ++dx)
        for (long dy = -1; dy <= 1; ++dy)
          for (long dz = -1; dz <= 1; ++dz) f(Cell{std::get<0>(cell) + dx, std::get<1>(cell) + dy, std::get<2>(cell) + dz});
    };
    neighbourhood([&](const Cell& n) {
      if (strike) {
        ++strikes_[n];
      } else {
        strikes_.erase(n);
      }
    });
    if (!strike || strikes_[cell] < o_.change_probes) return;
    EnvironmentChange c;
    c.t = t;
    c.residual = e;
    c.threshold = threshold;
    c.region = Eigen::AlignedBox3d(lo, lo + Eigen::Vector3d::Constant(r));
    c.retired = applyChange(c);
    fitted_since_ = o_.refit_every;  // refit as soon as new stations come
    changed_.push_back(c);
    neighbourhood([&](const Cell& n) { strikes_.erase(n); });
    if (changes) changes->push_back(c);
  }

  // Whether the EM stream has samples all through [t0, t1], none farther than `radius` from p
  // and none more than max_gap apart (a gap: the sensor may have gone and come back).
  bool stayedNear(const PoseStream& em, double t0, double t1, const Eigen::Vector3d& p, double radius) const {
    if (em.samples.empty() || t0 < em.start() || t1 > em.end()) return false;
    const auto first = std::lower_bound(em.samples.begin(), em.samples.end(), t0, [](const StampedPose& a, double v) { return a.t < v; });
    double last_t = t0;
    for (auto it = first; it != em.samples.end() && it->t <= t1; ++it) {
      if (it->t - last_t > o_.pairing.max_gap || (it->pose.position - p).norm() > radius) return false;
      last_t = it->t;
    }
    return t1 - last_t <= o_.pairing.max_gap;
  }

  // Moving samples in the regions being relearnt, up to `until` (EM clock), as stations.
  void collectMoving(const PoseStream& em, const PoseStream& ref, double offset, double until, std::vector<LiveStation>* out, long* replaced) {
    // (A copy made under the lock; copy-constructed: GCC 12 misreads an assignment's
    // reallocation here as freeing a non-heap pointer, -Wfree-nonheap-object.)
    const std::vector<Relearning> boxes = [this] {
      std::lock_guard<std::mutex> lock(stations_mutex_);
      return relearning_;
    }();
    const double from = last_moving_t_;
    last_moving_t_ = std::max(last_moving_t_, until);
    if (boxes.empty()) return;
    const double vmax = std::isnan(o_.relearn_speed) ? 0.5 / metresPer(o_.unit) : o_.relearn_speed;
    const double wmax = o_.relearn_rate * EIGEN_PI / 180, gap = o_.pairing.max_gap;
    for (std::size_t i = 1; i + 1 < em.samples.size(); ++i) {
      const StampedPose& a = em.samples[i];
      if (!(a.t > from) || a.t > until) continue;
      bool inside = false;
      for (const Relearning& b : boxes) inside = inside || (a.t > b.t && a.t <= b.t + o_.relearn_s && b.box.contains(a.pose.position));
      if (!inside) continue;
      const StampedPose &lo = em.samples[i - 1], &hi = em.samples[i + 1];
      const double dt = hi.t - lo.t;
      if (!(dt > 0 && dt <= 2 * gap)) continue;
      const std::optional<Posed> r = ref.at(a.t - offset, gap), rlo = ref.at(lo.t - offset, gap), rhi = ref.at(hi.t - offset, gap);
      if (!r || !rlo || !rhi) continue;
      // Both streams' speeds over the neighbouring samples (the reference as paired).
      if ((hi.pose.position - lo.pose.position).norm() > vmax * dt || (rhi->position - rlo->position).norm() > vmax * dt) continue;
      if (rotationAngle(hi.pose.orientation, lo.pose.orientation) > wmax * dt || rotationAngle(rhi->orientation, rlo->orientation) > wmax * dt) {
        continue;
      }
      Stationd st;
      st.measured = a.pose;
      st.true_pose = *r;
      const std::size_t before = stationCount();
      out->push_back(accept(st, a.t, true));
      if (stationCount() == before) ++*replaced;
    }
  }

  // A station: one per voxel, the later superseding the older there; a moving one (relearning)
  // one per relearn voxel, beside the still ones.
  LiveStation accept(const Stationd& s, double t, bool moving = false) {
    std::lock_guard<std::mutex> lock(stations_mutex_);
    return acceptLocked(s, t, moving);
  }
  LiveStation acceptLocked(const Stationd& s, double t, bool moving) {
    LiveStation l;
    l.station = s;
    l.t = t;
    l.id = next_id_++;
    l.held_out = l.id % o_.holdout_every == o_.holdout_every - 1;
    l.moving = moving;
    const Cell key = moving ? movingCellOf(s.measured.position) : voxelOf(s.measured.position);
    auto& by_voxel = moving ? by_moving_voxel_ : by_voxel_;
    const auto it = by_voxel.find(key);
    if (it != by_voxel.end()) live_.erase(it->second);
    by_voxel[key] = l.id;
    live_[l.id] = l;
    if (!l.held_out) ++fitted_since_;
    return l;
  }
  // The relearn voxel of a moving station (relearn_voxel; <= 0: twice voxel).
  Cell movingCellOf(const Eigen::Vector3d& p) const {
    return cellOf(p, o_.relearn_voxel > 0 ? o_.relearn_voxel : (o_.pairing.voxel > 0 ? 2 * o_.pairing.voxel : 1e-9));
  }

  // Forgets the changes relearnt long enough by `t` (EM clock).
  void pruneRelearning(double t) {
    relearning_.erase(std::remove_if(relearning_.begin(), relearning_.end(), [&](const Relearning& r) { return t > r.t + o_.relearn_s; }),
                      relearning_.end());
  }
  // A change region and its neighbours.
  Eigen::AlignedBox3d grownRegion(const Eigen::AlignedBox3d& region) const {
    const Eigen::Vector3d r = Eigen::Vector3d::Constant(regionSize());
    return Eigen::AlignedBox3d(region.min() - r, region.max() + r);
  }
  // What a change does to the stations, when found and when replayed from the table: the ones
  // around it retired, its grown region relearnt for relearn_s. Returns how many were retired.
  std::size_t applyChange(const EnvironmentChange& c) {
    const std::size_t retired = retireAround(c);
    if (o_.relearn_s > 0) relearning_.push_back({grownRegion(c.region), c.t, false});
    return retired;
  }
  // Retires the stations recorded up to a change in its region and the neighbours, except those
  // recorded since an earlier change around them (they are the new environment's); returns how
  // many. Under the stations lock.
  std::size_t retireAround(const EnvironmentChange& c) {
    const Eigen::AlignedBox3d grown = grownRegion(c.region);
    auto recordedSinceAChange = [&](const LiveStation& l) {
      for (const Relearning& r : relearning_) {
        if (l.t > r.t && r.box.contains(l.station.measured.position)) return true;
      }
      return false;
    };
    std::size_t retired = 0;
    for (auto it = live_.begin(); it != live_.end();) {
      const LiveStation& l = it->second;
      if (grown.contains(l.station.measured.position) && l.t <= c.t && !recordedSinceAChange(l)) {
        auto& by_voxel = l.moving ? by_moving_voxel_ : by_voxel_;
        const auto v = by_voxel.find(l.moving ? movingCellOf(l.station.measured.position) : voxelOf(l.station.measured.position));
        if (v != by_voxel.end() && v->second == it->first) by_voxel.erase(v);
        it = live_.erase(it);
        ++retired;
      } else {
        ++it;
      }
    }
    return retired;
  }

  std::size_t liveCount() const { return live_.size(); }
  /// New fitted stations the next refit waits for: none before the first calibration,
  /// refit_every while a changed region is relearnt or after a probe struck, else also
  /// refit_growth of those fitted.
  std::size_t refitIntervalLocked() const {
    if (!active_) return 0;
    if (strike_since_refit_ || std::isfinite(relearntSince())) return o_.refit_every;
    return std::max(o_.refit_every, std::size_t(std::ceil(o_.refit_growth * double(fittedCount()))));
  }
  std::size_t fittedCount() const {
    std::size_t n = 0;
    for (const auto& [id, s] : live_) n += s.held_out ? 0 : 1;
    return n;
  }
  // What the candidates are judged on: the recent held-out stations, or while a change is
  // relearnt those recorded since the earliest such change, once there are enough of them
  // (*since: that change's time, else NaN).
  // The earliest detection of a change still being relearnt now (infinite: none).
  double relearntSince() const {
    double t0 = INFINITY;
    for (const Relearning& r : relearning_) {
      if (now_ <= r.t + o_.relearn_s) t0 = std::min(t0, r.t);
    }
    return t0;
  }
  CalibrationTabled judgedTable(double* since) const {
    const double t0 = relearntSince();
    if (std::isfinite(t0)) {
      CalibrationTabled t = emptyTable("held-out stations since the change");
      for (const auto& [id, s] : live_) {
        if (s.held_out && s.t > t0) t.stations.push_back(s.station);
      }
      if (t.size() >= std::max<std::size_t>(1, o_.judge_since_change)) {
        *since = t0;
        return t;
      }
    }
    return tableOf(true);
  }

  // A table of the live stations' unit and columns, without stations.
  CalibrationTabled emptyTable(const char* source) const {
    CalibrationTabled t;
    t.length_unit = o_.unit;
    t.orientation = OrientationColumns::Quaternion;
    t.source = source;
    return t;
  }

  // The live stations fitted or held out (the most recent holdout_recent of them, or all).
  CalibrationTabled tableOf(bool held_out, bool recent = true) const {
    CalibrationTabled t = emptyTable(held_out ? "held-out stations" : "live table");
    std::vector<const LiveStation*> chosen;
    for (const auto& [id, s] : live_) {
      if (s.held_out == held_out) chosen.push_back(&s);
    }
    if (held_out && recent && chosen.size() > o_.holdout_recent) chosen.erase(chosen.begin(), chosen.end() - long(o_.holdout_recent));
    for (const LiveStation* s : chosen) t.stations.push_back(s->station);
    return t;
  }

  SelfCalibrationOptions o_;
  Buffer em_, ref_;
  mutable std::mutex stations_mutex_;
  std::map<long, LiveStation> live_;  ///< by id: recording order
  std::map<std::tuple<long, long, long>, long> by_voxel_;
  std::map<std::tuple<long, long, long>, long> by_moving_voxel_;  ///< moving stations, by relearn voxel
  std::shared_ptr<const Calibrationd> active_;
  std::optional<double> offset_;
  std::vector<std::pair<double, double>> estimates_;  ///< (span, offset) of each estimate
  double last_offset_at_ = -1e300;
  std::atomic<std::size_t> offset_estimates_{0};
  double last_segment_end_ = -1e300;  ///< EM clock: the last still sample of the last pause accepted
  double next_window_start_ = -1e300;  ///< EM clock: where the next collect's window begins at the latest
  double last_moving_t_ = -1e300;  ///< EM clock: moving samples up to here have been considered
  double now_ = -1e300;            ///< EM clock: the end of the streams at the last collect()
  std::vector<Eigen::Vector3d> active_stations_;  ///< where the stations were when the active calibration was set
  double active_spacing_ = NAN;                   ///< their median distance to the nearest, unit
  double threshold_ = NAN;
  std::map<Cell, int> strikes_;
  double last_probe_end_ = -1e300;              ///< EM clock: the end of the last pause probed
  Eigen::Vector3d last_probe_position_ = Eigen::Vector3d::Zero();
  static constexpr std::size_t kProbesKept = 1000;
  std::deque<ChangeProbe> probes_;  ///< the latest probes
  std::vector<EnvironmentChange> changed_;
  struct Relearning {
    Eigen::AlignedBox3d box;  ///< the changed region and its neighbours, unit
    double t = 0;             ///< EM clock: when the change was detected
    bool learnt = false;      ///< an active calibration was fitted on stations recorded since: probed again
  };
  std::vector<Relearning> relearning_;  ///< changes being relearnt (kept across swaps, for relearn_s)
  std::size_t fitted_since_ = 0;
  bool strike_since_refit_ = false;  ///< a probe struck since the last refit began: refit_every alone
  long next_id_ = 0;
};

}  // namespace emtc
