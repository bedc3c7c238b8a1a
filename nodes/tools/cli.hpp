// emtc command-line tools: argument handling shared by emtc_fit and emtc_eval.
#pragma once

#include <cstdlib>
#include <exception>
#include <cmath>
#include <functional>
#include <iostream>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <sstream>

#include "emtc/calibration/calibration.hpp"
#include "emtc/core/error.hpp"
#include "emtc/core/units.hpp"

namespace emtc::cli {

/// Exit code for bad input of any kind: usage, files, a table that cannot be fitted.
inline constexpr int kBadInput = 2;

struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Runs `body`; prints one line "TOOL: error: ..." and returns kBadInput on any input error.
inline int run(const char* tool, const std::function<int()>& body) {
  try {
    return body();
  } catch (const UsageError& e) {
    std::cerr << tool << ": error: " << e.what() << " (see " << tool << " --help)\n";
  } catch (const emtc::InputError& e) {
    std::cerr << tool << ": error: " << e.what() << "\n";
  } catch (const emtc::FitError& e) {
    std::cerr << tool << ": error: cannot fit: " << e.what() << "\n";
  } catch (const std::exception& e) {
    std::cerr << tool << ": error: " << e.what() << "\n";
  }
  return kBadInput;
}

/// Walks argv: options with a value, flags and positionals.
class Args {
 public:
  Args(int argc, char** argv) : args_(argv + 1, argv + argc) {}
  bool done() const { return i_ >= args_.size(); }
  const std::string& next() { return args_[i_++]; }
  /// The value after option `name`.
  std::string value(const std::string& name) {
    if (done()) throw UsageError("option " + name + " needs a value");
    return next();
  }

 private:
  std::vector<std::string> args_;
  std::size_t i_ = 0;
};

inline int parseInt(const std::string& option, const std::string& text) {
  char* end = nullptr;
  const long v = std::strtol(text.c_str(), &end, 10);
  if (text.empty() || *end != '\0') throw UsageError(option + ": '" + text + "' is not an integer");
  return int(v);
}

inline double parseDouble(const std::string& option, const std::string& text) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (text.empty() || *end != '\0' || !std::isfinite(v)) throw UsageError(option + ": '" + text + "' is not a finite number");
  return v;
}

/// --length-unit's value.
inline LengthUnit parseLengthUnitOption(const std::string& option, const std::string& text) {
  const auto u = parseLengthUnit(text);
  if (!u) throw UsageError(option + ": unknown unit '" + text + "' (m, mm, cm, ft, in)");
  return *u;
}

/// --rotation's value.
inline RotationMode parseRotationOption(const std::string& option, const std::string& text) {
  const auto m = parseRotationMode(text);
  if (!m) throw UsageError(option + ": unknown mode '" + text + "' (rotvec, euler, none)");
  return *m;
}

/// --transmitter X,Y,Z[,QW,QX,QY,QZ]: a pose in the table's frame.
inline void parseTransmitter(const std::string& option, const std::string& text, Eigen::Vector3d* position,
                             Eigen::Quaterniond* orientation) {
  std::vector<double> v;
  std::stringstream in(text);
  for (std::string item; std::getline(in, item, ',');) v.push_back(parseDouble(option, item));
  if (v.size() != 3 && v.size() != 7) throw UsageError(option + ": expected X,Y,Z or X,Y,Z,QW,QX,QY,QZ");
  *position = Eigen::Vector3d(v[0], v[1], v[2]);
  if (v.size() == 7) *orientation = Eigen::Quaterniond(v[3], v[4], v[5], v[6]).normalized();
}

}  // namespace emtc::cli
