// emtc: correcting a tracker's transforms as they stream by, independent of ROS.
//
// The ROS nodelet feeds each message of its input topic through TfCorrector::processMessage (the
// sensors of one calibration corrected as a batch, every other decision as process() makes it
// transform by transform) and publishes what comes out; all decisions (which frames, renaming,
// units, out-of-volume policy, stamp order, bad values, the loop guard) live here, where they are
// unit-tested.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "emtc/calibration/calibration.hpp"
#include "emtc/core/error.hpp"

namespace emtc {

/// One transform: `child` in `parent`, at `stamp_ns` (integer nanoseconds, as ros::Time holds
/// it), lengths in metres (ROS). The owning form, for tests and tools; the hot path takes views.
struct FrameTransform {
  std::string parent;
  std::string child;
  std::int64_t stamp_ns = 0;
  Posed pose;
};

/// A sensor frame to correct: its input name, its output name and its calibration.
struct SensorFrame {
  std::string frame;
  std::string output_frame;
  std::shared_ptr<const Calibrationd> calibration;
};

/// Counters per sensor, for diagnostics.
struct SensorCounters {
  long received = 0;        ///< transforms of this sensor seen
  long published = 0;       ///< corrected transforms given out
  long dropped_invalid = 0; ///< NaN / infinite values or a quaternion that is not unit
  long dropped_stale = 0;   ///< stamp not newer than the last one published for the output frame
  long dropped_future = 0;  ///< stamp further ahead of the clock than Config::max_future_ns
  long time_jumps_back = 0; ///< stamp order restarted: time went back (bag loop, restarted /clock, rearm())
  long wrong_parent = 0;    ///< parent is not the tracker frame
  long out_of_volume = 0;   ///< readings outside the calibrated volume (any policy)
  long dropped_out_of_volume = 0;
  long uncalibrated = 0;    ///< published as measured: no calibration yet (Config::allow_uncalibrated)
  /// Sum of |corrected - measured| position (metres) over the corrected readings inside the
  /// calibrated volume, and their number: the mean correction. (Outside, one reading at 1e300 m
  /// would make the sum infinite for good.)
  double correction_sum = 0;
  long corrected_inside = 0;
};

class TfCorrector {
 public:
  struct Config {
    std::string tracker_frame;
    std::vector<SensorFrame> sensors;
    OutOfVolume out_of_volume = OutOfVolume::Clamp;
    /// true: input and output are different topics; every transform is republished, the sensor
    /// frames corrected. false: the node listens on its own output topic and publishes only the
    /// corrected frames, under new names (the loop guard then matters).
    bool republish_others = true;
    /// When the calibration table was recorded in another frame than the tracker frame: the fixed
    /// transform taking tracker-frame coordinates to calibration-frame coordinates (metres). The
    /// correction is applied there and the result mapped back into the tracker frame.
    std::optional<Posed> calibration_from_tracker;
    /// A sensor may start without a calibration (a self-calibration will provide one): until
    /// setCalibration, its transforms go out as measured, under its output frame.
    bool allow_uncalibrated = false;
    /// A stamp older than the last one published for the frame by more than this (ns) means time
    /// went back (`rosbag play --loop`, a restarted /clock, a driver restarted with another
    /// clock): the frame's stamp order restarts there instead of dropping everything until the
    /// old time comes round again. Steps back by less are dropped as stale (tf2 would reject or
    /// misorder them). A driver's stamps are in order, so one second is far beyond any jitter.
    std::int64_t time_jump_back_ns = 1'000'000'000;
    /// With a clock (process' `now_ns` > 0): a stamp more than this (ns) ahead of it is dropped.
    /// Published, one bogus future stamp would make every tf2 listener reject the frame's real
    /// data as too old for as long as the bogus stamp is ahead. 0: no such check.
    std::int64_t max_future_ns = 1'000'000'000;
  };

  /// What process() did with a transform.
  enum class Outcome { Corrected, PassedThrough, Ignored, DroppedInvalid, DroppedStale, DroppedFuture, WrongParent, DroppedOutOfVolume };

  /// Checks the configuration; throws InputError naming the parameter that is wrong.
  explicit TfCorrector(Config config) : config_(std::move(config)) {
    if (config_.tracker_frame.empty()) throw InputError("parameter '~tracker_frame': must name the tracker's frame");
    if (config_.sensors.empty()) throw InputError("parameter '~sensors': no sensor frames to correct");
    std::set<std::string> inputs, outputs;
    for (std::size_t i = 0; i < config_.sensors.size(); ++i) {
      SensorFrame& s = config_.sensors[i];
      const std::string where = "parameter '~sensors[" + std::to_string(i) + "]'";
      if (s.frame.empty()) throw InputError(where + ": 'frame' is empty");
      if (s.output_frame.empty()) s.output_frame = config_.republish_others ? s.frame : s.frame + "_corrected";
      if (!s.calibration && !config_.allow_uncalibrated) throw InputError(where + ": no calibration (set '~calibration' or the sensor's 'calibration')");
      if (!inputs.insert(s.frame).second) throw InputError(where + ": frame '" + s.frame + "' is listed twice");
      if (!outputs.insert(s.output_frame).second) {
        throw InputError(where + ": output_frame '" + s.output_frame + "' is used by two sensors");
      }
      if (s.frame == config_.tracker_frame || s.output_frame == config_.tracker_frame) {
        throw InputError(where + ": frame '" + config_.tracker_frame + "' is the tracker frame");
      }
    }
    for (const SensorFrame& s : config_.sensors) {
      // Loop guard: listening on our own output, a corrected frame named like an input frame
      // would be read back and corrected again, forever.
      if (!config_.republish_others && inputs.count(s.output_frame)) {
        throw InputError("parameter '~sensors': output_frame '" + s.output_frame +
                         "' is also an input frame, and the node reads its own output topic (input and output "
                         "resolve to the same topic); give corrected frames new names, or remap the driver to tf_raw");
      }
      if (config_.republish_others && s.output_frame != s.frame && inputs.count(s.output_frame)) {
        throw InputError("parameter '~sensors': output_frame '" + s.output_frame + "' is another sensor's input frame");
      }
    }
    for (std::size_t i = 0; i < config_.sensors.size(); ++i) {
      by_frame_.push_back(i);
      outputs_.push_back(config_.sensors[i].output_frame);
    }
    std::sort(by_frame_.begin(), by_frame_.end(),
              [&](std::size_t a, std::size_t b) { return config_.sensors[a].frame < config_.sensors[b].frame; });
    std::sort(outputs_.begin(), outputs_.end());
    if (config_.calibration_from_tracker) tracker_from_calibration_ = config_.calibration_from_tracker->inverse();
    state_.resize(config_.sensors.size());
    counters_.resize(config_.sensors.size());
    queued_.assign(config_.sensors.size(), 0);
    const std::size_t reserve = std::max<std::size_t>(64, config_.sensors.size());
    results_.reserve(reserve);
    pending_.reserve(reserve);
    batch_in_.reserve(reserve);
    batch_out_.reserve(reserve);
    batch_of_.reserve(reserve);
  }

  const Config& config() const { return config_; }

  /// Forgets every frame's last stamp (the clock went back, a reload): the next reading of each
  /// sensor is published whatever its stamp. Counted in time_jumps_back for sensors that had one.
  void rearm() {
    for (std::size_t i = 0; i < state_.size(); ++i) {
      if (state_[i].published) ++counters_[i].time_jumps_back;
      state_[i] = SensorState{};
    }
  }
  const std::vector<SensorCounters>& counters() const { return counters_; }

  /// Replaces the calibrations (after a reload); sensors keep their frames and counters.
  void setCalibration(std::size_t sensor, std::shared_ptr<const Calibrationd> c) { config_.sensors.at(sensor).calibration = std::move(c); }

  /// What to publish for one input transform. For Corrected, `pose` and `child` (the output
  /// frame, a view into the configuration) are set; for PassedThrough the input goes out as it
  /// came, untouched. `sensor` is the configured sensor's index, or npos for other frames.
  struct Result {
    Outcome outcome = Outcome::Ignored;
    std::size_t sensor = npos;
    std::string_view child;
    Posed pose;
  };
  static constexpr std::size_t npos = std::size_t(-1);

  /// Decides what to publish for one input transform. No heap use: frame names are compared as
  /// views, each sensor's state is found by one search, pass-through frames are not converted.
  /// `now_ns`: the clock the stamps follow (ROS time), for the future-stamp check; 0 if unknown.
  /// A configured sensor's output is always finite with a unit quaternion, or it is dropped.
  Result process(std::string_view parent, std::string_view child, std::int64_t stamp_ns, const Posed& pose, std::int64_t now_ns = 0) {
    return process(parent, child, stamp_ns, [&] { return pose; }, now_ns);
  }

  /// The same, with the pose read (`pose()`, e.g. from a message) only for a configured sensor.
  template <typename GetPose, typename = decltype(std::declval<GetPose>()())>
  Result process(std::string_view parent, std::string_view child, std::int64_t stamp_ns, GetPose&& get_pose, std::int64_t now_ns = 0) {
    Result r;
    Pending q;
    if (admit(sensorIndex(child), parent, child, stamp_ns, get_pose, now_ns, &r, &q)) return r;
    finish(q, q.calibration->correct(q.in_calibration, config_.out_of_volume), &r);
    return r;
  }

  /// The header of one transform of a message, as processMessage reads it.
  struct Header {
    std::string_view parent, child;
    std::int64_t stamp_ns = 0;
  };

  /// A whole message: result k for transform k, the same decisions as process() on each in turn
  /// (stamp order, counters, policies), but the configured sensors' readings that share a
  /// calibration corrected together by its batch path (Calibration::correct over n readings:
  /// the single-pose results to 1e-12). `header(k)` gives transform k's Header, `pose(k)` its pose
  /// (read only for a configured sensor). The results live in the corrector, valid until its next
  /// call; no heap use once its buffers have grown to the largest message (reserved for 64).
  template <typename GetHeader, typename GetPose>
  const std::vector<Result>& processMessage(std::size_t n, GetHeader&& header, GetPose&& pose, std::int64_t now_ns = 0) {
    results_.resize(n);
    pending_.clear();
    for (std::size_t k = 0; k < n; ++k) {
      const Header h = header(k);
      // A sensor a second time in one message: its first reading decides the stamp the second
      // must beat, so what is pending is corrected first.
      const std::size_t i = sensorIndex(h.child);
      if (i != npos && queued_[i]) flushPending();
      Result& r = results_[k];
      r = Result{};
      Pending q;
      if (admit(i, h.parent, h.child, h.stamp_ns, [&] { return pose(k); }, now_ns, &r, &q)) continue;
      q.result = k;
      queued_[q.sensor] = 1;
      pending_.push_back(q);
    }
    flushPending();
    return results_;
  }

  /// The covariance (ROS's 6x6 order, metres and radians) of sensor `sensor`'s corrected pose for
  /// a reading `measured` (tracker frame, metres): its calibration's error model at that place
  /// (calibration/error_model.hpp; isotropic, so the same in the tracker and calibration frames).
  /// None without a calibration or without an error model in it.
  std::optional<Eigen::Matrix<double, 6, 6>> covariance(std::size_t sensor, const Posed& measured) const {
    const SensorFrame& s = config_.sensors.at(sensor);
    if (!s.calibration || !s.calibration->errorModel() || !s.calibration->errorModel()->valid()) return std::nullopt;
    const Calibrationd& cal = *s.calibration;
    Eigen::Vector3d p = config_.calibration_from_tracker ? (*config_.calibration_from_tracker * measured).position : measured.position;
    const double metres = metresPer(cal.lengthUnit());
    p /= metres;
    return cal.errorModel()->covarianceAt(p, cal.volume(), metres);
  }

  /// The same decision for an owned transform; `out` is set when Outcome is Corrected or
  /// PassedThrough (a copy of `in`).
  Outcome process(const FrameTransform& in, FrameTransform* out) {
    const Result r = process(in.parent, in.child, in.stamp_ns, in.pose);
    if (r.outcome == Outcome::PassedThrough) *out = in;
    if (r.outcome == Outcome::Corrected) {
      out->parent = in.parent;
      out->child = std::string(r.child);
      out->stamp_ns = in.stamp_ns;
      out->pose = r.pose;
    }
    return r.outcome;
  }

  /// Finite position, finite quaternion within 1e-3 of unit norm.
  static bool valid(const Posed& p) {
    if (!p.position.allFinite() || !p.orientation.coeffs().allFinite()) return false;
    return std::abs(p.orientation.norm() - 1.0) <= 1e-3;
  }

 private:
  /// Per sensor: the stamp of the last transform published under its output frame.
  struct SensorState {
    std::int64_t last_stamp_ns = 0;
    bool published = false;
  };

  /// A configured sensor's reading that passed the checks, waiting for its correction.
  struct Pending {
    std::size_t sensor = npos, result = 0;
    std::int64_t stamp_ns = 0;
    Posed measured;                        ///< tracker frame, metres, unit quaternion
    Posed in_calibration;                  ///< calibration frame and length unit
    const Calibrationd* calibration = nullptr;
  };

  /// Every check before the correction of `child` (sensor i, or npos): true when *r is final
  /// (ignored, passed through, dropped, or published as measured without a calibration); false
  /// when *q is to be corrected.
  template <typename GetPose>
  bool admit(std::size_t i, std::string_view parent, std::string_view child, std::int64_t stamp_ns, GetPose&& get_pose, std::int64_t now_ns,
             Result* r, Pending* q) {
    if (i == npos) {
      // Our own corrected frames, read back when listening on the output topic: never again.
      r->outcome = !config_.republish_others || isOutputFrame(child) ? Outcome::Ignored : Outcome::PassedThrough;
      return true;
    }
    r->sensor = i;
    const SensorFrame& s = config_.sensors[i];
    const SensorState& state = state_[i];
    SensorCounters& c = counters_[i];
    ++c.received;
    if (parent != config_.tracker_frame) {
      ++c.wrong_parent;
      r->outcome = Outcome::WrongParent;
      return true;
    }
    Posed measured = get_pose();
    if (!valid(measured)) return dropInvalid(i, r);
    measured.orientation.normalize();
    if (now_ns > 0 && config_.max_future_ns > 0 && stamp_ns > now_ns && stamp_ns - now_ns > config_.max_future_ns) {
      ++c.dropped_future;
      r->outcome = Outcome::DroppedFuture;
      return true;
    }
    if (state.published && !(stamp_ns > state.last_stamp_ns)) {
      // (Differences as unsigned: stamps are whole int64 ranges in tests, and must not overflow.)
      if (std::uint64_t(state.last_stamp_ns) - std::uint64_t(stamp_ns) > std::uint64_t(config_.time_jump_back_ns)) {
        ++c.time_jumps_back;  // time went back: this reading starts the frame's order again
      } else {
        ++c.dropped_stale;
        r->outcome = Outcome::DroppedStale;
        return true;
      }
    }
    q->sensor = i;
    q->stamp_ns = stamp_ns;
    q->measured = measured;
    if (!s.calibration) {  // no calibration yet: as measured
      ++c.uncalibrated;
      publish(*q, measured, r);
      return true;
    }
    // Into the calibration frame, and metres to the calibration's unit; back after correcting.
    q->calibration = s.calibration.get();
    q->in_calibration = measured;
    if (config_.calibration_from_tracker) {
      q->in_calibration = *config_.calibration_from_tracker * measured;
      q->in_calibration.orientation.normalize();
    }
    q->in_calibration.position *= 1.0 / metresPer(q->calibration->lengthUnit());
    return false;
  }

  /// What follows the correction `corr` of an admitted reading: the policy's outcome, back into
  /// the tracker frame and metres, the last check for overflow, and the publication.
  void finish(const Pending& q, const Correction<double>& corr, Result* r) {
    SensorCounters& c = counters_[q.sensor];
    if (!corr.inside) ++c.out_of_volume;
    if (!corr.kept) {
      ++c.dropped_out_of_volume;
      r->outcome = Outcome::DroppedOutOfVolume;
      return;
    }
    // Passed through as measured: the reading itself, not a round trip through the unit change
    // (which overflows near DBL_MAX).
    if (!corr.inside && config_.out_of_volume == OutOfVolume::Passthrough) return publish(q, q.measured, r);
    Posed corrected = corr.pose;
    corrected.position /= 1.0 / metresPer(q.calibration->lengthUnit());
    if (config_.calibration_from_tracker) {
      corrected = tracker_from_calibration_ * corrected;
      corrected.orientation.normalize();
    }
    // A finite reading absurdly far out (1e300 m) can still overflow a polynomial: never publish it.
    if (!valid(corrected)) {
      dropInvalid(q.sensor, r);
      return;
    }
    if (corr.inside) {
      c.correction_sum += (corrected.position - q.measured.position).norm();
      ++c.corrected_inside;
    }
    publish(q, corrected, r);
  }

  /// Goes out under the sensor's output frame; its stamp is the one to beat next time.
  void publish(const Pending& q, const Posed& pose, Result* r) {
    r->outcome = Outcome::Corrected;
    r->child = config_.sensors[q.sensor].output_frame;
    r->pose = pose;
    state_[q.sensor].last_stamp_ns = q.stamp_ns;
    state_[q.sensor].published = true;
    ++counters_[q.sensor].published;
  }

  bool dropInvalid(std::size_t sensor, Result* r) {
    ++counters_[sensor].dropped_invalid;
    r->outcome = Outcome::DroppedInvalid;
    return true;
  }

  /// Corrects what processMessage has pending, the readings of each calibration as one batch.
  void flushPending() {
    for (std::size_t first = 0; first < pending_.size(); ++first) {
      const Calibrationd* cal = pending_[first].calibration;
      if (!cal) continue;  // done with an earlier batch
      batch_in_.clear();
      batch_of_.clear();
      for (std::size_t j = first; j < pending_.size(); ++j) {
        if (pending_[j].calibration != cal) continue;
        batch_in_.push_back(pending_[j].in_calibration);
        batch_of_.push_back(j);
      }
      batch_out_.resize(batch_in_.size());
      cal->correct(batch_in_.data(), batch_out_.data(), batch_in_.size(), config_.out_of_volume);
      for (std::size_t b = 0; b < batch_of_.size(); ++b) {
        Pending& q = pending_[batch_of_[b]];
        finish(q, batch_out_[b], &results_[q.result]);
        queued_[q.sensor] = 0;
        q.calibration = nullptr;
      }
    }
    pending_.clear();
  }

  /// Index of the sensor whose input frame is `frame`, or npos: binary search of the sorted names.
  std::size_t sensorIndex(std::string_view frame) const {
    const auto it = std::lower_bound(by_frame_.begin(), by_frame_.end(), frame,
                                     [&](std::size_t i, std::string_view f) { return std::string_view(config_.sensors[i].frame) < f; });
    return it != by_frame_.end() && config_.sensors[*it].frame == frame ? *it : npos;
  }
  bool isOutputFrame(std::string_view frame) const {
    return std::binary_search(outputs_.begin(), outputs_.end(), frame, std::less<>());
  }

  Config config_;
  std::vector<std::size_t> by_frame_;   ///< sensor indices sorted by input frame name
  std::vector<std::string> outputs_;    ///< output frame names, sorted
  Posed tracker_from_calibration_;      ///< the inverse of calibration_from_tracker, once
  std::vector<SensorState> state_;
  std::vector<SensorCounters> counters_;
  // processMessage's buffers, kept between messages so that the hot path does not allocate.
  std::vector<Result> results_;
  std::vector<Pending> pending_;
  std::vector<char> queued_;            ///< per sensor: a reading of it is pending
  std::vector<Posed> batch_in_;
  std::vector<Correction<double>> batch_out_;
  std::vector<std::size_t> batch_of_;
};

}  // namespace emtc
