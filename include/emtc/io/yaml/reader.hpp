// emtc calibration files: reading YAML nodes with messages that name the file, the key and its
// line. Every accessor refuses what it cannot use with InputError; none lets a yaml-cpp
// exception out.
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "emtc/core/error.hpp"
#include "emtc/io/text.hpp"
#include "emtc/io/yaml/emit.hpp"

namespace emtc::io::yaml {

/// Reader that remembers the file name, for messages "FILE:LINE: key 'a.b': what".
class Reader {
 public:
  using Rows6 = Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor>;
  using Rows3 = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;

  explicit Reader(std::string file) : file_(std::move(file)) {}
  const std::string& file() const { return file_; }

  [[noreturn]] void fail(const std::string& key, const YAML::Node& near, const std::string& what) const {
    std::string where = file_;
    if (near.IsDefined() && near.Mark().line >= 0) where += ":" + std::to_string(near.Mark().line + 1);
    throw InputError(where + ": key '" + key + "': " + what);
  }

  static constexpr std::size_t kMaxRows = 100000;  ///< centres, stations, facets (a table of 100,000 stations)

  /// parent[name], which must be there; key paths are "parent_key.name".
  YAML::Node child(const YAML::Node& parent, const std::string& parent_key, const std::string& name) const {
    const std::string key = parent_key.empty() ? name : parent_key + "." + name;
    if (!parent.IsMap()) fail(parent_key.empty() ? "(top level)" : parent_key, parent, "expected a mapping");
    YAML::Node n = parent[name];
    if (!n.IsDefined() || n.IsNull()) fail(key, parent, "missing");
    return n;
  }

  /// parent[name] if the key is there (an optional key), else an undefined node.
  YAML::Node optional(const YAML::Node& parent, const std::string& name) const {
    if (!parent.IsMap()) return YAML::Node(YAML::NodeType::Undefined);
    return parent[name];
  }

  double number(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) fail(key, n, "expected a number");
    const auto v = parseFinite(n.Scalar());
    if (!v) fail(key, n, "'" + n.Scalar() + "' is not a finite number");
    return *v;
  }

  /// A number that may be "nan" (a candidate or an order that could not be fitted).
  double numberOrNan(const YAML::Node& n, const std::string& key) const {
    if (!n.IsDefined()) fail(key, n, "missing");
    if (!n.IsScalar()) fail(key, n, "expected a number or nan");
    const std::string& t = n.Scalar();
    if (t == "nan" || t == ".nan" || t == "NaN" || t == ".NaN") return std::numeric_limits<double>::quiet_NaN();
    return number(n, key);
  }

  long integer(const YAML::Node& n, const std::string& key) const {
    const double v = number(n, key);
    // Within what a double holds exactly (2^53) before the cast: beyond a long's range the cast
    // itself is undefined (found by fuzzing: format_version: 1222...2, 105 digits).
    if (!(std::fabs(v) <= 9007199254740992.0)) fail(key, n, "'" + n.Scalar() + "' is not an integer within +-2^53");
    if (v != std::trunc(v)) fail(key, n, "'" + n.Scalar() + "' is not an integer");
    return long(v);
  }

  std::string text(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) fail(key, n, "expected a string");
    return n.Scalar();
  }

  std::vector<double> numbers(const YAML::Node& n, const std::string& key, std::size_t expected) const {
    if (!n.IsSequence()) fail(key, n, "expected a list of " + std::to_string(expected) + " numbers");
    if (n.size() != expected) {
      fail(key, n, "expected " + std::to_string(expected) + " numbers, found " + std::to_string(n.size()));
    }
    std::vector<double> v;
    v.reserve(expected);
    for (std::size_t i = 0; i < n.size(); ++i) v.push_back(number(n[i], key + "[" + std::to_string(i) + "]"));
    return v;
  }

  Eigen::Vector3d vector3(const YAML::Node& parent, const std::string& parent_key, const std::string& name) const {
    const auto v = numbers(child(parent, parent_key, name), parent_key + "." + name, 3);
    return {v[0], v[1], v[2]};
  }

  Eigen::Quaterniond quaternion(const YAML::Node& parent, const std::string& parent_key, const std::string& name) const {
    const auto v = numbers(child(parent, parent_key, name), parent_key + "." + name, 4);
    const Eigen::Quaterniond q(v[0], v[1], v[2], v[3]);
    if (std::abs(q.norm() - 1) > 1e-6) fail(parent_key + "." + name, parent[name], "is not a unit quaternion [w, x, y, z]");
    return q.normalized();
  }

  /// `rows` values per output under the output keys of `mode` (the others zero).
  Rows6 outputColumns(const YAML::Node& n, const std::string& key, long rows, RotationMode mode) const {
    const auto keys = outputKeys(mode);
    Rows6 m = Rows6::Zero(rows, 6);
    for (int col = 0; col < outputCount(mode); ++col) {
      const auto v = numbers(child(n, key, keys[std::size_t(col)]), key + "." + keys[std::size_t(col)], std::size_t(rows));
      for (long j = 0; j < rows; ++j) m(j, col) = v[std::size_t(j)];
    }
    return m;
  }

  /// outputColumns whose every value is within +-limit (the weights of a kernel sum: bounded, so
  /// that the sum stays finite), naming the first value beyond it.
  Rows6 boundedOutputColumns(const YAML::Node& n, const std::string& key, long rows, RotationMode mode, double limit,
                             const std::string& what) const {
    const Rows6 m = outputColumns(n, key, rows, mode);
    const auto keys = outputKeys(mode);
    for (int col = 0; col < outputCount(mode); ++col)
      for (long j = 0; j < rows; ++j)
        if (!(std::fabs(m(j, col)) <= limit)) {
          const std::string& out = keys[std::size_t(col)];
          fail(key + "." + out + "[" + std::to_string(j) + "]", n[out][std::size_t(j)],
               formatExact(m(j, col)) + " is beyond the " + formatExact(limit) + " " + what + " may be");
        }
    return m;
  }

  /// A non-empty list of [x, y, z] of at most `max_rows` entries: a file must not make the reader, or the
  /// node correcting with it, allocate or compute without bound.
  Rows3 rows3(const YAML::Node& n, const std::string& key, std::size_t max_rows = kMaxRows) const {
    if (!n.IsSequence() || n.size() == 0) fail(key, n, "expected a list of [x, y, z]");
    if (n.size() > max_rows) fail(key, n, std::to_string(n.size()) + " entries, more than the " + std::to_string(max_rows) + " emtc reads");
    Rows3 m(long(n.size()), 3);
    for (std::size_t i = 0; i < n.size(); ++i) {
      const auto v = numbers(n[i], key + "[" + std::to_string(i) + "]", 3);
      m.row(long(i)) << v[0], v[1], v[2];
    }
    return m;
  }

  ErrorStatistics statistics(const YAML::Node& n, const std::string& key, bool orientation) const {
    ErrorStatistics s;
    s.has_orientation = orientation;
    s.points = std::size_t(integer(child(n, key, "points"), key + ".points"));
    for (const auto& [name, member] : statisticsFields(orientation)) {
      const std::string k = key + "." + name;
      const YAML::Node m = child(n, key, name);
      Summary& sum = s.*member;
      double* v[] = {&sum.mean, &sum.std, &sum.min, &sum.max, &sum.rms, &sum.p95};
      for (int i = 0; i < 6; ++i) *v[i] = number(child(m, k, kSummaryFields[i]), k + "." + kSummaryFields[i]);
    }
    return s;
  }

 private:
  std::string file_;
};

}  // namespace emtc::io::yaml
