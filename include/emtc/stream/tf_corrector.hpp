// emtc: correcting a tracker's transforms as they stream by, independent of ROS.
//
// The ROS nodelet feeds every transform of its input topic through TfCorrector::process and
// publishes what comes out; all decisions (which frames, renaming, units, out-of-volume policy,
// stamp order, bad values, the loop guard) live here, where they are unit-tested.
#pragma once

#include <cmath>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "emtc/calibration/calibration.hpp"
#include "emtc/core/error.hpp"

namespace emtc {

/// One transform: `child` in `parent`, at `stamp` (seconds), lengths in metres (ROS).
struct FrameTransform {
  std::string parent;
  std::string child;
  double stamp = 0;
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
  long wrong_parent = 0;    ///< parent is not the tracker frame
  long out_of_volume = 0;   ///< readings outside the calibrated volume (any policy)
  long dropped_out_of_volume = 0;
  double correction_sum = 0;  ///< sum of |corrected - measured| position, metres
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
  };

  /// What process() did with a transform.
  enum class Outcome { Corrected, PassedThrough, Ignored, DroppedInvalid, DroppedStale, WrongParent, DroppedOutOfVolume };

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
      if (!s.calibration) throw InputError(where + ": no calibration (set '~calibration' or the sensor's 'calibration')");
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
      index_[config_.sensors[i].frame] = i;
      outputs_.insert(config_.sensors[i].output_frame);
    }
    counters_.resize(config_.sensors.size());
  }

  const Config& config() const { return config_; }
  const std::vector<SensorCounters>& counters() const { return counters_; }

  /// Replaces the calibrations (after a reload); sensors keep their frames and counters.
  void setCalibration(std::size_t sensor, std::shared_ptr<const Calibrationd> c) { config_.sensors.at(sensor).calibration = std::move(c); }

  /// Decides what to publish for one input transform: `out` is set when Outcome is Corrected or
  /// PassedThrough.
  Outcome process(const FrameTransform& in, FrameTransform* out) {
    const auto it = index_.find(in.child);
    if (it == index_.end()) {
      // Our own corrected frames, read back when listening on the output topic: never again.
      if (!config_.republish_others || outputs_.count(in.child)) return Outcome::Ignored;
      *out = in;
      return Outcome::PassedThrough;
    }
    const std::size_t i = it->second;
    const SensorFrame& s = config_.sensors[i];
    SensorCounters& c = counters_[i];
    ++c.received;
    if (in.parent != config_.tracker_frame) {
      ++c.wrong_parent;
      return Outcome::WrongParent;
    }
    Posed measured = in.pose;
    if (!valid(measured)) {
      ++c.dropped_invalid;
      return Outcome::DroppedInvalid;
    }
    measured.orientation.normalize();
    auto last = last_stamp_.find(s.output_frame);
    if (last != last_stamp_.end() && !(in.stamp > last->second)) {
      ++c.dropped_stale;
      return Outcome::DroppedStale;
    }
    // Into the calibration frame, and metres to the calibration's unit; back after correcting.
    const Calibrationd& cal = *s.calibration;
    const double to_cal = 1.0 / metresPer(cal.lengthUnit());
    Posed m_cal = measured;
    if (config_.calibration_from_tracker) m_cal = compose(*config_.calibration_from_tracker, measured);
    m_cal.position *= to_cal;
    Posed corrected;
    bool inside = true;
    if (!cal.correct(m_cal, config_.out_of_volume, &corrected, &inside)) {
      ++c.out_of_volume;
      ++c.dropped_out_of_volume;
      return Outcome::DroppedOutOfVolume;
    }
    if (!inside) ++c.out_of_volume;
    corrected.position /= to_cal;
    if (config_.calibration_from_tracker) corrected = compose(inverse(*config_.calibration_from_tracker), corrected);
    out->parent = in.parent;
    out->child = s.output_frame;
    out->stamp = in.stamp;
    out->pose = corrected;
    last_stamp_[s.output_frame] = in.stamp;
    ++c.published;
    c.correction_sum += (corrected.position - measured.position).norm();
    return Outcome::Corrected;
  }

  /// a * b: the pose b expressed through the transform a.
  static Posed compose(const Posed& a, const Posed& b) {
    Posed out;
    out.position = a.position + a.orientation * b.position;
    out.orientation = (a.orientation * b.orientation).normalized();
    return out;
  }
  static Posed inverse(const Posed& a) {
    Posed out;
    out.orientation = a.orientation.conjugate();
    out.position = -(out.orientation * a.position);
    return out;
  }

  /// Finite position, finite quaternion within 1e-3 of unit norm.
  static bool valid(const Posed& p) {
    if (!p.position.allFinite() || !p.orientation.coeffs().allFinite()) return false;
    return std::abs(p.orientation.norm() - 1.0) <= 1e-3;
  }

 private:
  Config config_;
  std::map<std::string, std::size_t> index_;
  std::set<std::string> outputs_;
  std::map<std::string, double> last_stamp_;
  std::vector<SensorCounters> counters_;
};

}  // namespace emtc
