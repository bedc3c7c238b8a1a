// emtc calibration files: writing numbers, vectors and output columns into YAML. Every number
// is the shortest decimal that reads back to the same double, so files round-trip bit for bit.
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <charconv>
#include <ostream>
#include <utility>
#include <vector>

#include "emtc/calibration/policies.hpp"
#include "emtc/core/statistics.hpp"
#include "emtc/io/text.hpp"

namespace emtc::io::yaml {

/// The names of a calibration's six outputs in the file: x, y, z, then the rotation's three.
inline std::array<const char*, 6> outputKeys(RotationMode m) {
  if (m == RotationMode::Euler) return {"x", "y", "z", "azimuth", "elevation", "roll"};
  return {"x", "y", "z", "wx", "wy", "wz"};
}

/// Outputs a calibration in `mode` has (3 without orientation).
inline int outputCount(RotationMode m) { return m == RotationMode::None ? 3 : 6; }

inline const char* const kSummaryFields[] = {"mean", "std", "min", "max", "rms", "p95"};

inline std::vector<std::pair<const char*, Summary ErrorStatistics::*>> statisticsFields(bool orientation) {
  std::vector<std::pair<const char*, Summary ErrorStatistics::*>> f{
      {"x", &ErrorStatistics::x}, {"y", &ErrorStatistics::y}, {"z", &ErrorStatistics::z}, {"d", &ErrorStatistics::d}};
  if (orientation) {
    f.insert(f.end(), {{"azimuth", &ErrorStatistics::azimuth},
                       {"elevation", &ErrorStatistics::elevation},
                       {"roll", &ErrorStatistics::roll},
                       {"angle", &ErrorStatistics::angle}});
  }
  return f;
}

/// A number as the file holds it, formatExact's text: written through the emitter's streamable
/// path, because its string path matches every scalar against YAML's plain-scalar rules, character
/// by character (250 ms of the 83,000 numbers of a 24^3 physics lattice, against 37 ms here).
/// Such a number is always a valid plain scalar, so the file is the same byte for byte either way.
/// (Converts to double only for the emitter's NaN check, which every streamable passes through.)
struct ExactNumber {
  double value;
  operator double() const { return value; }
};

inline std::ostream& operator<<(std::ostream& o, ExactNumber x) {
  ExactBuffer buf;
  const std::string_view text = writeExact(x.value, buf);
  return o.write(text.data(), std::streamsize(text.size()));
}

inline YAML::Emitter& operator<<(YAML::Emitter& out, ExactNumber x) { return out.WriteStreamable(x); }

inline void emitNumbers(YAML::Emitter& out, const double* v, int n) {
  out << YAML::Flow << YAML::BeginSeq;
  for (int i = 0; i < n; ++i) out << ExactNumber{v[i]};
  out << YAML::EndSeq;
}

/// The first outputCount(mode) columns of a 6-column matrix, under the output keys.
template <typename M>
void emitOutputColumns(YAML::Emitter& out, const M& m, RotationMode mode) {
  const auto keys = outputKeys(mode);
  out << YAML::BeginMap;
  for (int c = 0; c < outputCount(mode); ++c) {
    std::vector<double> col(std::size_t(m.rows()));
    for (long j = 0; j < m.rows(); ++j) col[std::size_t(j)] = double(m(j, c));
    out << YAML::Key << keys[std::size_t(c)] << YAML::Value;
    emitNumbers(out, col.data(), int(col.size()));
  }
  out << YAML::EndMap;
}

template <typename M>
void emitRows3(YAML::Emitter& out, const M& m) {
  out << YAML::Flow << YAML::BeginSeq;
  for (long i = 0; i < m.rows(); ++i) {
    const double v[] = {double(m(i, 0)), double(m(i, 1)), double(m(i, 2))};
    emitNumbers(out, v, 3);
  }
  out << YAML::EndSeq;
}

inline void emitQuaternion(YAML::Emitter& out, const Eigen::Quaterniond& q) {
  const double v[] = {q.w(), q.x(), q.y(), q.z()};
  emitNumbers(out, v, 4);
}

inline void emitStatistics(YAML::Emitter& out, const ErrorStatistics& s) {
  out << YAML::BeginMap << YAML::Key << "points" << YAML::Value << s.points;
  for (const auto& [name, member] : statisticsFields(s.has_orientation)) {
    const Summary& sum = s.*member;
    const double v[] = {sum.mean, sum.std, sum.min, sum.max, sum.rms, sum.p95};
    out << YAML::Key << name << YAML::Value << YAML::Flow << YAML::BeginMap;
    for (int i = 0; i < 6; ++i) out << YAML::Key << kSummaryFields[i] << YAML::Value << ExactNumber{v[i]};
    out << YAML::EndMap;
  }
  out << YAML::EndMap;
}

}  // namespace emtc::io::yaml
