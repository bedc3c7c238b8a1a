// emtc: calibration files (YAML, via yaml-cpp).
//
// Every number is written as the shortest decimal that reads back to the same double, so a
// calibration survives write and read bit for bit. Files are replaced atomically. A missing or
// malformed key is refused with a message naming the file, the key and its line.
#pragma once

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "emtc/calibration.hpp"
#include "emtc/error.hpp"
#include "emtc/io/atomic_file.hpp"
#include "emtc/io/text.hpp"

namespace emtc::io {

/// The calibration file format this code writes and reads.
inline constexpr int kCalibrationFormatVersion = 1;

namespace detail {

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

inline std::array<const char*, 3> rotationKeys(RotationMode m) {
  if (m == RotationMode::Euler) return {"azimuth", "elevation", "roll"};
  return {"wx", "wy", "wz"};
}

inline void emitNumbers(YAML::Emitter& out, const double* v, int n) {
  out << YAML::Flow << YAML::BeginSeq;
  for (int i = 0; i < n; ++i) out << formatExact(v[i]);
  out << YAML::EndSeq;
}

inline void emitStatistics(YAML::Emitter& out, const ErrorStatistics& s) {
  out << YAML::BeginMap << YAML::Key << "points" << YAML::Value << s.points;
  for (const auto& [name, member] : statisticsFields(s.has_orientation)) {
    const Summary& sum = s.*member;
    const double v[] = {sum.mean, sum.std, sum.min, sum.max, sum.rms, sum.p95};
    out << YAML::Key << name << YAML::Value << YAML::Flow << YAML::BeginMap;
    for (int i = 0; i < 6; ++i) out << YAML::Key << kSummaryFields[i] << YAML::Value << formatExact(v[i]);
    out << YAML::EndMap;
  }
  out << YAML::EndMap;
}

/// Reader that remembers the file name and the key path for messages.
class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const std::string& key, const YAML::Node& near, const std::string& what) const {
    std::string where = file_;
    if (near.IsDefined() && near.Mark().line >= 0) where += ":" + std::to_string(near.Mark().line + 1);
    throw InputError(where + ": key '" + key + "': " + what);
  }

  YAML::Node child(const YAML::Node& parent, const std::string& parent_key, const std::string& name) const {
    const std::string key = parent_key.empty() ? name : parent_key + "." + name;
    if (!parent.IsMap()) fail(parent_key.empty() ? "(top level)" : parent_key, parent, "expected a mapping");
    YAML::Node n = parent[name];
    if (!n.IsDefined() || n.IsNull()) fail(key, parent, "missing");
    return n;
  }

  double number(const YAML::Node& n, const std::string& key) const {
    if (!n.IsScalar()) fail(key, n, "expected a number");
    const auto v = parseFinite(n.Scalar());
    if (!v) fail(key, n, "'" + n.Scalar() + "' is not a finite number");
    return *v;
  }

  long integer(const YAML::Node& n, const std::string& key) const {
    const double v = number(n, key);
    if (v != double(long(v))) fail(key, n, "'" + n.Scalar() + "' is not an integer");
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
    for (std::size_t i = 0; i < n.size(); ++i) v.push_back(number(n[i], key + "[" + std::to_string(i) + "]"));
    return v;
  }

  Eigen::Vector3d vector3(const YAML::Node& parent, const std::string& parent_key, const std::string& name) const {
    const auto v = numbers(child(parent, parent_key, name), parent_key + "." + name, 3);
    return {v[0], v[1], v[2]};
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

}  // namespace detail

/// The calibration as YAML text.
inline std::string calibrationToYaml(const Calibrationd& cal) {
  using namespace detail;
  const int n = cal.basis().size();
  const RotationMode mode = cal.rotationMode();
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "format_version" << YAML::Value << kCalibrationFormatVersion;
  out << YAML::Key << "model" << YAML::Value << "polynomial";
  out << YAML::Key << "length_unit" << YAML::Value << std::string(toString(cal.lengthUnit()));
  out << YAML::Key << "order" << YAML::Value << cal.order();
  out << YAML::Key << "rotation" << YAML::Value << std::string(toString(mode));
  out << YAML::Key << "basis" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "type" << YAML::Value << std::string(toString(cal.basis().type()));
  out << YAML::Key << "normalization" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "center" << YAML::Value;
  emitNumbers(out, cal.normalization().center.data(), 3);
  out << YAML::Key << "half_extent" << YAML::Value;
  emitNumbers(out, cal.normalization().half_extent.data(), 3);
  out << YAML::EndMap;
  out << YAML::Key << "exponents" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const Exponents& e : cal.basis().exponents()) {
    out << YAML::Flow << YAML::BeginSeq << int(e[0]) << int(e[1]) << int(e[2]) << YAML::EndSeq;
  }
  out << YAML::EndSeq << YAML::EndMap;

  out << YAML::Key << "coefficients" << YAML::Value << YAML::BeginMap;
  const char* position_keys[] = {"x", "y", "z"};
  const auto rot_keys = rotationKeys(mode);
  const int k = mode == RotationMode::None ? 3 : 6;
  for (int c = 0; c < k; ++c) {
    std::vector<double> col(n);
    for (int j = 0; j < n; ++j) col[j] = cal.coefficients()(j, c);
    out << YAML::Key << (c < 3 ? position_keys[c] : rot_keys[c - 3]) << YAML::Value;
    emitNumbers(out, col.data(), n);
  }
  out << YAML::EndMap;

  out << YAML::Key << "volume" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "min" << YAML::Value;
  emitNumbers(out, cal.volume().box.min().data(), 3);
  out << YAML::Key << "max" << YAML::Value;
  emitNumbers(out, cal.volume().box.max().data(), 3);
  out << YAML::EndMap;

  const FitSummary& fit = cal.fitSummary();
  out << YAML::Key << "fit" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "stations" << YAML::Value << fit.design.rows;
  out << YAML::Key << "terms" << YAML::Value << fit.design.terms;
  out << YAML::Key << "rank" << YAML::Value << fit.design.rank;
  out << YAML::Key << "condition" << YAML::Value << formatExact(fit.design.condition);
  out << YAML::Key << "residuals_before" << YAML::Value;
  emitStatistics(out, fit.residuals_before);
  out << YAML::Key << "residuals_after" << YAML::Value;
  emitStatistics(out, fit.residuals_after);
  if (!fit.output_orders.empty()) {
    // --order auto: the order of each output, and the leave-one-out table it was chosen from.
    out << YAML::Key << "output_orders" << YAML::Value << YAML::Flow << YAML::BeginMap;
    for (std::size_t c = 0; c < fit.output_orders.size(); ++c) {
      out << YAML::Key << (c < 3 ? position_keys[c] : rot_keys[c - 3]) << YAML::Value << fit.output_orders[c];
    }
    out << YAML::EndMap;
    out << YAML::Key << "leave_one_out_rms" << YAML::Value << YAML::BeginSeq;
    for (const auto& row : fit.loo_rms) emitNumbers(out, row.data(), int(fit.output_orders.size()));
    out << YAML::EndSeq;
  }
  out << YAML::EndMap;

  out << YAML::Key << "provenance" << YAML::Value << YAML::Literal << cal.provenance();
  out << YAML::EndMap;
  std::string text = out.c_str();
  if (text.empty() || text.back() != '\n') text += '\n';
  return text;
}

/// Parses calibration YAML; `source` names it in messages.
inline Calibrationd calibrationFromYaml(const std::string& yaml_text, const std::string& source) {
  using namespace detail;
  Reader r(source);
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw InputError(source + ":" + std::to_string(e.mark.line + 1) + ": not valid YAML: " + e.msg);
  }
  if (!root.IsMap()) throw InputError(source + ": not a calibration file (expected a YAML mapping)");
  const long version = r.integer(r.child(root, "", "format_version"), "format_version");
  if (version != kCalibrationFormatVersion) {
    r.fail("format_version", root["format_version"],
           "version " + std::to_string(version) + " is not supported (this emtc reads " +
               std::to_string(kCalibrationFormatVersion) + ")");
  }
  const std::string model = r.text(r.child(root, "", "model"), "model");
  if (model != "polynomial") r.fail("model", root["model"], "unknown model '" + model + "'");
  const std::string unit_text = r.text(r.child(root, "", "length_unit"), "length_unit");
  const auto unit = parseLengthUnit(unit_text);
  if (!unit) r.fail("length_unit", root["length_unit"], "unknown unit '" + unit_text + "' (m, mm, cm, ft, in)");
  const long order = r.integer(r.child(root, "", "order"), "order");
  if (order < 0 || order > kMaxOrder) {
    r.fail("order", root["order"], "order " + std::to_string(order) + " is outside 0.." + std::to_string(kMaxOrder));
  }
  const std::string mode_text = r.text(r.child(root, "", "rotation"), "rotation");
  const auto mode = parseRotationMode(mode_text);
  if (!mode) r.fail("rotation", root["rotation"], "unknown rotation mode '" + mode_text + "' (rotvec, euler, none)");

  const YAML::Node b = r.child(root, "", "basis");
  const std::string type = r.text(r.child(b, "basis", "type"), "basis.type");
  if (type != "monomial" && type != "legendre") r.fail("basis.type", b["type"], "unknown basis '" + type + "' (monomial, legendre)");
  const BasisType basis_type = type == "legendre" ? BasisType::Legendre : BasisType::Monomial;
  const MonomialBasis basis{int(order), basis_type};
  const std::size_t n = std::size_t(basis.size());
  const YAML::Node norm = r.child(b, "basis", "normalization");
  BoxNormalization<double> normalization;
  normalization.center = r.vector3(norm, "basis.normalization", "center");
  normalization.half_extent = r.vector3(norm, "basis.normalization", "half_extent");
  if (!(normalization.half_extent.array() > 0).all()) {
    r.fail("basis.normalization.half_extent", norm["half_extent"], "must be positive");
  }
  const YAML::Node ex = r.child(b, "basis", "exponents");
  if (!ex.IsSequence() || ex.size() != n) {
    r.fail("basis.exponents", ex, "expected " + std::to_string(n) + " exponent triples for order " + std::to_string(order));
  }
  for (std::size_t j = 0; j < n; ++j) {
    const std::string key = "basis.exponents[" + std::to_string(j) + "]";
    const auto e = r.numbers(ex[j], key, 3);
    const Exponents& want = basis.exponents()[j];
    if (e[0] != want[0] || e[1] != want[1] || e[2] != want[2]) {
      r.fail(key, ex[j], "terms are not in emtc's graded order (expected [" + std::to_string(want[0]) + ", " +
                             std::to_string(want[1]) + ", " + std::to_string(want[2]) + "])");
    }
  }

  const YAML::Node coeff = r.child(root, "", "coefficients");
  Calibrationd::Coefficients c = Calibrationd::Coefficients::Zero(long(n), 6);
  const char* position_keys[] = {"x", "y", "z"};
  const auto rot_keys = rotationKeys(*mode);
  const int k = *mode == RotationMode::None ? 3 : 6;
  for (int col = 0; col < k; ++col) {
    const char* name = col < 3 ? position_keys[col] : rot_keys[col - 3];
    const auto v = r.numbers(r.child(coeff, "coefficients", name), std::string("coefficients.") + name, n);
    for (std::size_t j = 0; j < n; ++j) c(long(j), col) = v[j];
  }

  Calibrationd cal(int(order), *mode, *unit, normalization, c, basis_type);
  const YAML::Node vol = r.child(root, "", "volume");
  cal.setVolume(Eigen::AlignedBox3d(r.vector3(vol, "volume", "min"), r.vector3(vol, "volume", "max")));

  const YAML::Node fit = r.child(root, "", "fit");
  FitSummary f;
  f.design.rows = r.integer(r.child(fit, "fit", "stations"), "fit.stations");
  f.design.terms = int(r.integer(r.child(fit, "fit", "terms"), "fit.terms"));
  f.design.rank = int(r.integer(r.child(fit, "fit", "rank"), "fit.rank"));
  f.design.condition = r.number(r.child(fit, "fit", "condition"), "fit.condition");
  // Orientation statistics are there when the table had orientation (even if mode is none).
  const YAML::Node before = r.child(fit, "fit", "residuals_before");
  const bool orientation = before.IsMap() && before["angle"].IsDefined();
  f.residuals_before = r.statistics(before, "fit.residuals_before", orientation);
  f.residuals_after = r.statistics(r.child(fit, "fit", "residuals_after"), "fit.residuals_after", orientation);
  if (fit["output_orders"].IsDefined()) {
    const YAML::Node oo = fit["output_orders"];
    for (int col = 0; col < k; ++col) {
      const char* name = col < 3 ? position_keys[col] : rot_keys[col - 3];
      const std::string key = std::string("fit.output_orders.") + name;
      const long o = r.integer(r.child(oo, "fit.output_orders", name), key);
      if (o < 0 || o > order) r.fail(key, oo, "order " + std::to_string(o) + " is outside 0.." + std::to_string(order));
      for (std::size_t j = std::size_t(termCount(int(o))); j < n; ++j) {
        if (c(long(j), col) != 0) r.fail(key, oo, "coefficients beyond order " + std::to_string(o) + " are not zero");
      }
      f.output_orders.push_back(int(o));
    }
    const YAML::Node loo = r.child(fit, "fit", "leave_one_out_rms");
    if (!loo.IsSequence()) r.fail("fit.leave_one_out_rms", loo, "expected a list of rows");
    for (std::size_t i = 0; i < loo.size(); ++i) {
      const std::string key = "fit.leave_one_out_rms[" + std::to_string(i) + "]";
      if (!loo[i].IsSequence() || loo[i].size() != std::size_t(k)) r.fail(key, loo[i], "expected " + std::to_string(k) + " numbers");
      std::array<double, 6> row;
      row.fill(std::numeric_limits<double>::quiet_NaN());
      for (int col = 0; col < k; ++col) {
        const auto v = parseFinite(loo[i][col].Scalar());
        row[std::size_t(col)] = v ? *v : std::numeric_limits<double>::quiet_NaN();  // "nan": order not fittable
      }
      f.loo_rms.push_back(row);
    }
  }
  cal.setFitSummary(f);
  const YAML::Node prov = root["provenance"];
  if (prov.IsDefined() && !prov.IsNull()) cal.setProvenance(r.text(prov, "provenance"));
  return cal;
}

/// Reads a calibration file.
inline Calibrationd readCalibration(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open file");
  std::stringstream buf;
  buf << in.rdbuf();
  return calibrationFromYaml(buf.str(), path);
}

/// Writes a calibration file atomically (temporary file, then rename).
inline void writeCalibration(const std::string& path, const Calibrationd& cal) {
  writeFileAtomically(path, calibrationToYaml(cal));
}

}  // namespace emtc::io
