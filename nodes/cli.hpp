// emtc command-line tools: argument handling shared by emtc_fit and emtc_eval.
#pragma once

#include <cstdlib>
#include <exception>
#include <cmath>
#include <functional>
#include <iostream>
#include <string>
#include <vector>

#include "emtc/error.hpp"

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

}  // namespace emtc::cli
