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
  const std::string k = key(location);
  std::lock_guard<std::mutex> lock(mutex_);
  listeners_[next_] = {k, std::move(listener)};
  return next_++;
}

void CalibrationExchange::unsubscribe(long id) {
  std::lock_guard<std::mutex> lock(mutex_);
  listeners_.erase(id);
}

std::size_t CalibrationExchange::publish(const std::string& location, const std::shared_ptr<const Calibrationd>& calibration) {
  const std::string k = key(location);
  std::vector<Listener> take;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    for (const auto& [id, l] : listeners_) {
      if (l.first == k) take.push_back(l.second);
    }
  }
  for (const Listener& l : take) l(calibration);  // outside the lock: a listener may take its own
  return take.size();
}

}  // namespace emtc
