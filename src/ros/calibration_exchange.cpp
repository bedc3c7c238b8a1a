#include "emtc/ros/calibration_exchange.h"

#include <ros/package.h>

#include <filesystem>
#include <vector>

namespace emtc {

CalibrationExchange& CalibrationExchange::instance() {
  static CalibrationExchange exchange;
  return exchange;
}

std::string resolveCalibrationLocation(const std::string& location) {
  const std::string scheme = "package://";
  if (location.rfind(scheme, 0) != 0) return location;
  const std::string rest = location.substr(scheme.size());
  const std::string pkg = rest.substr(0, rest.find('/'));
  const std::string dir = ros::package::getPath(pkg);
  if (dir.empty()) throw InputError(location + ": package '" + pkg + "' not found");
  return dir + rest.substr(pkg.size());
}

std::string CalibrationExchange::key(const std::string& location) {
  std::string path = location;
  try {
    path = resolveCalibrationLocation(location);
  } catch (const InputError&) {
  }  // unresolvable: compared as written
  std::error_code ec;
  const std::filesystem::path p = std::filesystem::weakly_canonical(std::filesystem::absolute(path, ec), ec);
  return ec ? path : p.string();
}

long CalibrationExchange::subscribe(const std::string& location, Listener listener) {
  auto e = std::make_shared<Entry>();
  e->key = key(location);
  e->listener = std::move(listener);
  std::lock_guard<std::mutex> lock(mutex_);
  listeners_[next_] = std::move(e);
  return next_++;
}

void CalibrationExchange::unsubscribe(long id) {
  std::shared_ptr<Entry> e;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    const auto it = listeners_.find(id);
    if (it == listeners_.end()) return;
    e = std::move(it->second);
    listeners_.erase(it);
  }
  // A publish() that took the entry before it was erased may be calling it now: wait for it,
  // and mark it so that it is not called afterwards (its owner is about to go).
  std::lock_guard<std::recursive_mutex> calling(e->calling);
  e->subscribed = false;
}

std::size_t CalibrationExchange::publish(const std::string& location, const std::shared_ptr<const Calibrationd>& calibration) {
  const std::string k = key(location);
  std::vector<std::shared_ptr<Entry>> take;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [id, e] : listeners_) {
      if (e->key == k) take.push_back(e);
    }
  }
  // Outside the exchange's lock: a listener may take its own, and subscribe or publish.
  std::size_t called = 0;
  for (const std::shared_ptr<Entry>& e : take) {
    std::lock_guard<std::recursive_mutex> calling(e->calling);
    if (!e->subscribed) continue;
    e->listener(calibration);
    ++called;
  }
  return called;
}

}  // namespace emtc
