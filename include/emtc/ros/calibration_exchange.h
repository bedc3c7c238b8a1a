// emtc ROS layer: calibrations handed from one nodelet to another in the same process (the
// self-calibration to the correction nodelet in one manager) as shared immutable objects: the
// receiver swaps its pointer between two messages, so no transform is corrected by half of each.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>

#include "emtc/calibration/calibration.hpp"

namespace emtc {

/// A calibration location as a file path: package://PKG/... resolved through rospack. Throws
/// InputError naming the location when the package is not found.
std::string resolveCalibrationLocation(const std::string& location);

class CalibrationExchange {
 public:
  using Listener = std::function<void(const std::shared_ptr<const Calibrationd>&)>;

  /// The process's exchange (one per nodelet manager).
  static CalibrationExchange& instance();

  /// Calls `listener` for every calibration later published for the file at `location` (a path
  /// or package:// URL, compared by canonical path). Returns an id for unsubscribe().
  long subscribe(const std::string& location, Listener listener);
  /// After it returns the listener is not running and is never called again (a call in flight
  /// on another thread is waited for), so its owner may be destroyed. A listener may unsubscribe
  /// itself.
  void unsubscribe(long id);
  /// Hands `calibration` (just written to `location`) to its listeners; returns how many.
  std::size_t publish(const std::string& location, const std::shared_ptr<const Calibrationd>& calibration);

  /// A location as the key listeners are found by: package:// resolved, then the canonical path.
  static std::string key(const std::string& location);

 private:
  struct Entry {
    std::string key;
    Listener listener;
    std::recursive_mutex calling;  ///< held while the listener runs (recursive: it may unsubscribe itself)
    bool subscribed = true;        ///< under `calling`
  };
  std::mutex mutex_;
  long next_ = 1;
  std::map<long, std::shared_ptr<Entry>> listeners_;
};

}  // namespace emtc
