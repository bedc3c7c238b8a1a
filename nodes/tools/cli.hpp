// emtc command-line tools: argument handling shared by the tools, on CLI11 (Debian's
// libcli11-dev): CLI11 splits the command line (options with values, flags, `--opt=value`,
// positionals); the tools turn the texts into values with the parsers below, so that every error
// is one line naming the option, and exit status 2.
#pragma once

#include <CLI/CLI.hpp>

#include <deque>
#include <map>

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

/// The command line of one tool: declare its options and flags, parse, then read them by their
/// long name. -h / --help prints the tool's usage text.
class Parser {
 public:
  explicit Parser(std::string usage) : usage_(std::move(usage)) {
    app_.set_help_flag();  // the tool's own usage text, not CLI11's
    app_.add_flag("-h,--help", help_);
    app_.add_option("arguments", positionals_);
  }

  /// An option with a value, e.g. "-o,--output"; given twice, the last one counts.
  void option(const std::string& names) {
    values_.emplace_back();
    const CLI::Option* o = app_.add_option(names, values_.back())->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
    index_[o->get_name()] = values_.size() - 1;
  }
  void flag(const std::string& names) { app_.add_flag(names); }
  /// An option that may be given several times, e.g. "--sensor"; every value counts, in order.
  void repeated(const std::string& names) {
    lists_.emplace_back();
    const CLI::Option* o = app_.add_option(names, lists_.back())->multi_option_policy(CLI::MultiOptionPolicy::TakeAll);
    list_index_[o->get_name()] = lists_.size() - 1;
  }
  /// A repeated option's values (empty when not given).
  const std::vector<std::string>& values(const std::string& name) const { return lists_.at(list_index_.at(name)); }

  /// False when --help was asked for (the usage is printed); throws UsageError for anything
  /// CLI11 cannot use (an unknown option, a missing value).
  bool parse(int argc, char** argv) {
    try {
      app_.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
      throw UsageError(e.what());
    }
    if (help_) std::cout << usage_;
    return !help_;
  }

  /// Whether the option or flag (by its long name, e.g. "--order") was given.
  bool given(const std::string& name) const { return app_.count(name) > 0; }
  /// The option's value (empty when not given).
  const std::string& value(const std::string& name) const { return values_.at(index_.at(name)); }
  /// The positional arguments, at most `max` of them (else "unexpected argument X").
  const std::vector<std::string>& positionals(std::size_t max) const {
    if (positionals_.size() > max) throw UsageError("unexpected argument " + positionals_[max]);
    return positionals_;
  }

 private:
  CLI::App app_;
  std::string usage_;
  bool help_ = false;
  std::deque<std::string> values_;  // stable addresses for CLI11
  std::map<std::string, std::size_t> index_;
  std::vector<std::string> positionals_;
  std::deque<std::vector<std::string>> lists_;
  std::map<std::string, std::size_t> list_index_;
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
