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

#include "emtc/calibration/calibration.hpp"
#include "emtc/core/error.hpp"
#include "emtc/io/atomic_file.hpp"
#include "emtc/io/text.hpp"
#include "emtc/models/physics/fit.hpp"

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

/// Columns of a k-column row-major matrix under the output names (x, y, z, then rotation keys).
template <typename M>
void emitOutputColumns(YAML::Emitter& out, const M& m, int k, RotationMode mode) {
  const char* position_keys[] = {"x", "y", "z"};
  const auto rot_keys = rotationKeys(mode);
  out << YAML::BeginMap;
  for (int c = 0; c < k; ++c) {
    std::vector<double> col(std::size_t(m.rows()));
    for (long j = 0; j < m.rows(); ++j) col[std::size_t(j)] = double(m(j, c));
    out << YAML::Key << (c < 3 ? position_keys[c] : rot_keys[std::size_t(c - 3)]) << YAML::Value;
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
  out << YAML::Key << "model" << YAML::Value << std::string(toString(cal.modelType()));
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

  // The field added to the polynomial (grid, lookup, rbf), or the physics model's parameters
  // (its tabulated inverse is recomputed on reading).
  std::visit([&](const auto& f) {
    using F = std::decay_t<decltype(f)>;
    if constexpr (std::is_same_v<F, GridField<double>>) {
      if (cal.modelType() == ModelType::Physics) return;
      out << YAML::Key << "grid" << YAML::Value << YAML::BeginMap;
      out << YAML::Key << "nodes" << YAML::Value << YAML::Flow << YAML::BeginSeq << f.nodes()[0] << f.nodes()[1] << f.nodes()[2] << YAML::EndSeq;
      out << YAML::Key << "values" << YAML::Value;
      emitOutputColumns(out, f.values(), k, mode);
      out << YAML::EndMap;
    } else if constexpr (std::is_same_v<F, LookupField<double>>) {
      out << YAML::Key << "lookup" << YAML::Value << YAML::BeginMap;
      out << YAML::Key << "weight" << YAML::Value << std::string(toString(f.weight()));
      out << YAML::Key << "radius" << YAML::Value << formatExact(f.radius());
      out << YAML::Key << "centers" << YAML::Value;
      emitRows3(out, f.centers());
      out << YAML::Key << "values" << YAML::Value;
      emitOutputColumns(out, f.values(), k, mode);
      out << YAML::EndMap;
    } else if constexpr (std::is_same_v<F, RbfField<double>>) {
      out << YAML::Key << "rbf" << YAML::Value << YAML::BeginMap;
      out << YAML::Key << "kernel" << YAML::Value << std::string(toString(f.kernel()));
      out << YAML::Key << "smoothing" << YAML::Value << formatExact(f.smoothing());
      out << YAML::Key << "centers" << YAML::Value;
      emitRows3(out, f.centers());
      out << YAML::Key << "weights" << YAML::Value;
      emitOutputColumns(out, f.weights(), k, mode);
      out << YAML::EndMap;
    }
  }, cal.field());
  if (cal.physics()) {
    const PhysicsParameters& ph = *cal.physics();
    out << YAML::Key << "physics" << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "transmitter_position" << YAML::Value;
    emitNumbers(out, ph.transmitter_position.data(), 3);
    out << YAML::Key << "transmitter_orientation" << YAML::Value;
    emitQuaternion(out, ph.transmitter_orientation);
    out << YAML::Key << "hemisphere" << YAML::Value;
    emitNumbers(out, ph.hemisphere.data(), 3);
    out << YAML::Key << "dipoles" << YAML::Value << YAML::BeginSeq;
    for (const auto& d : ph.dipoles) {
      out << YAML::Flow << YAML::BeginMap << YAML::Key << "position" << YAML::Value;
      emitNumbers(out, d.position.data(), 3);
      out << YAML::Key << "polarisability" << YAML::Value << formatExact(d.polarisability) << YAML::EndMap;
    }
    out << YAML::EndSeq;
    out << YAML::Key << "planes" << YAML::Value << YAML::BeginSeq;
    for (const auto& pl : ph.planes) {
      out << YAML::Flow << YAML::BeginMap << YAML::Key << "normal" << YAML::Value;
      emitNumbers(out, pl.normal.data(), 3);
      out << YAML::Key << "offset" << YAML::Value << formatExact(pl.offset);
      out << YAML::Key << "strength" << YAML::Value << formatExact(pl.strength) << YAML::EndMap;
    }
    out << YAML::EndSeq;
    out << YAML::Key << "grid_nodes" << YAML::Value << ph.grid_nodes;
    out << YAML::Key << "grid_extension" << YAML::Value << formatExact(ph.grid_extension);
    out << YAML::Key << "rms_residual" << YAML::Value << formatExact(ph.rms_residual);
    out << YAML::EndMap;
  }

  const CalibratedVolume<double>& vol = cal.volume();
  out << YAML::Key << "volume" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "min" << YAML::Value;
  emitNumbers(out, vol.box.min().data(), 3);
  out << YAML::Key << "max" << YAML::Value;
  emitNumbers(out, vol.box.max().data(), 3);
  out << YAML::Key << "margin" << YAML::Value << formatExact(vol.margin);
  if (std::isfinite(vol.max_position_correction)) {
    out << YAML::Key << "max_position_correction" << YAML::Value << formatExact(vol.max_position_correction);
  }
  if (std::isfinite(vol.max_rotation_correction)) {
    out << YAML::Key << "max_rotation_correction" << YAML::Value << formatExact(vol.max_rotation_correction);
  }
  out << YAML::Key << "hull_center" << YAML::Value;
  emitNumbers(out, vol.hull_center.data(), 3);
  out << YAML::Key << "hull" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (const auto& h : vol.hull) emitNumbers(out, h.data(), 4);
  out << YAML::EndSeq;
  out << YAML::EndMap;

  if (cal.registration()) {
    const Registrationd& reg = *cal.registration();
    out << YAML::Key << "registration" << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "type" << YAML::Value << "rigid";
    out << YAML::Key << "rotation" << YAML::Value;
    emitQuaternion(out, reg.rotation);
    out << YAML::Key << "translation" << YAML::Value;
    emitNumbers(out, reg.translation.data(), 3);
    out << YAML::Key << "sensor_offset" << YAML::Value;
    emitQuaternion(out, reg.sensor_offset);
    out << YAML::EndMap;
  }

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
    out << YAML::Key << "order_cv" << YAML::Value << fit.order_cv;
    out << YAML::Key << "cross_validated_rms" << YAML::Value << YAML::BeginSeq;
    for (const auto& row : fit.loo_rms) emitNumbers(out, row.data(), int(fit.output_orders.size()));
    out << YAML::EndSeq;
  }
  if (fit.ridge > 0) out << YAML::Key << "ridge" << YAML::Value << formatExact(fit.ridge);
  if (!fit.settings.empty()) out << YAML::Key << "settings" << YAML::Value << fit.settings;
  if (!fit.candidates.empty()) {
    // The cross-validation table the model was chosen from.
    out << YAML::Key << "model_selection" << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "folds" << YAML::Value << fit.folds;
    out << YAML::Key << "chosen" << YAML::Value << fit.chosen;
    out << YAML::Key << "candidates" << YAML::Value << YAML::BeginSeq;
    for (const auto& c : fit.candidates) {
      out << YAML::Flow << YAML::BeginMap << YAML::Key << "model" << YAML::Value << c.label;
      out << YAML::Key << "cv_mean_d" << YAML::Value << formatExact(c.cv_mean_d);
      out << YAML::Key << "cv_rms_d" << YAML::Value << formatExact(c.cv_rms_d);
      out << YAML::Key << "cv_p95_d" << YAML::Value << formatExact(c.cv_p95_d);
      out << YAML::Key << "cv_mean_angle" << YAML::Value << formatExact(c.cv_mean_angle) << YAML::EndMap;
    }
    out << YAML::EndSeq << YAML::EndMap;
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
  const std::string model_text = r.text(r.child(root, "", "model"), "model");
  const auto model = parseModelType(model_text);
  if (!model) r.fail("model", root["model"], "unknown model '" + model_text + "' (polynomial, grid, lookup, rbf, physics)");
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
  {
    CalibratedVolume<double> v = cal.volume();
    if (vol["margin"].IsDefined()) v.margin = r.number(vol["margin"], "volume.margin");
    if (vol["max_position_correction"].IsDefined()) v.max_position_correction = r.number(vol["max_position_correction"], "volume.max_position_correction");
    if (vol["max_rotation_correction"].IsDefined()) v.max_rotation_correction = r.number(vol["max_rotation_correction"], "volume.max_rotation_correction");
    if (vol["hull_center"].IsDefined()) v.hull_center = r.vector3(vol, "volume", "hull_center");
    if (vol["hull"].IsDefined()) {
      const YAML::Node h = vol["hull"];
      if (!h.IsSequence()) r.fail("volume.hull", h, "expected a list of facets [nx, ny, nz, d]");
      for (std::size_t i = 0; i < h.size(); ++i) {
        const auto f = r.numbers(h[i], "volume.hull[" + std::to_string(i) + "]", 4);
        v.hull.emplace_back(f[0], f[1], f[2], f[3]);
      }
      if (!v.hull.empty() && !v.contains(v.hull_center)) r.fail("volume.hull_center", vol, "is not inside the hull");
    }
    cal.setVolume(v);
  }
  auto columns = [&](const YAML::Node& parent, const std::string& key, long rows) {
    Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor> m = Eigen::Matrix<double, Eigen::Dynamic, 6, Eigen::RowMajor>::Zero(rows, 6);
    for (int col = 0; col < k; ++col) {
      const char* name = col < 3 ? position_keys[col] : rot_keys[std::size_t(col - 3)];
      const auto v = r.numbers(r.child(parent, key, name), key + "." + name, std::size_t(rows));
      for (long j = 0; j < rows; ++j) m(j, col) = v[std::size_t(j)];
    }
    return m;
  };
  auto rows3 = [&](const YAML::Node& n, const std::string& key) {
    if (!n.IsSequence() || n.size() == 0) r.fail(key, n, "expected a list of [x, y, z]");
    Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor> m(long(n.size()), 3);
    for (std::size_t i = 0; i < n.size(); ++i) {
      const auto v = r.numbers(n[i], key + "[" + std::to_string(i) + "]", 3);
      m.row(long(i)) << v[0], v[1], v[2];
    }
    return m;
  };
  auto quaternion = [&](const YAML::Node& parent, const std::string& pk, const std::string& name) {
    const auto v = r.numbers(r.child(parent, pk, name), pk + "." + name, 4);
    const Eigen::Quaterniond q(v[0], v[1], v[2], v[3]);
    if (std::abs(q.norm() - 1) > 1e-6) r.fail(pk + "." + name, parent[name], "is not a unit quaternion [w, x, y, z]");
    return q.normalized();
  };
  try {
    if (*model == ModelType::Grid) {
      const YAML::Node g = r.child(root, "", "grid");
      const auto nd = r.numbers(r.child(g, "grid", "nodes"), "grid.nodes", 3);
      std::array<int, 3> nodes{};
      for (int a = 0; a < 3; ++a) {
        if (nd[std::size_t(a)] < 2 || nd[std::size_t(a)] > 256 || nd[std::size_t(a)] != double(int(nd[std::size_t(a)]))) {
          r.fail("grid.nodes", g["nodes"], "nodes per axis must be integers 2..256");
        }
        nodes[std::size_t(a)] = int(nd[std::size_t(a)]);
      }
      cal.setField(ModelType::Grid, GridField<double>(nodes, columns(r.child(g, "grid", "values"), "grid.values", long(GridField<double>::nodeCount(nodes)))));
    } else if (*model == ModelType::Lookup) {
      const YAML::Node l = r.child(root, "", "lookup");
      const std::string w = r.text(r.child(l, "lookup", "weight"), "lookup.weight");
      const auto weight = parseLookupWeight(w);
      if (!weight) r.fail("lookup.weight", l["weight"], "unknown weight '" + w + "' (linear, bump)");
      const double radius = r.number(r.child(l, "lookup", "radius"), "lookup.radius");
      if (!(radius > 0)) r.fail("lookup.radius", l["radius"], "must be positive");
      const auto centers = rows3(r.child(l, "lookup", "centers"), "lookup.centers");
      cal.setField(ModelType::Lookup, LookupField<double>(centers, columns(r.child(l, "lookup", "values"), "lookup.values", centers.rows()), *weight, radius));
    } else if (*model == ModelType::Rbf) {
      const YAML::Node b2 = r.child(root, "", "rbf");
      const std::string kt = r.text(r.child(b2, "rbf", "kernel"), "rbf.kernel");
      const auto kernel = parseRbfKernel(kt);
      if (!kernel) r.fail("rbf.kernel", b2["kernel"], "unknown kernel '" + kt + "' (r, r3)");
      const double smoothing = r.number(r.child(b2, "rbf", "smoothing"), "rbf.smoothing");
      const auto centers = rows3(r.child(b2, "rbf", "centers"), "rbf.centers");
      cal.setField(ModelType::Rbf, RbfField<double>(centers, columns(r.child(b2, "rbf", "weights"), "rbf.weights", centers.rows()), *kernel, smoothing));
    } else if (*model == ModelType::Physics) {
      const YAML::Node ph = r.child(root, "", "physics");
      PhysicsParameters p;
      p.transmitter_position = r.vector3(ph, "physics", "transmitter_position");
      p.transmitter_orientation = quaternion(ph, "physics", "transmitter_orientation");
      p.hemisphere = r.vector3(ph, "physics", "hemisphere");
      const YAML::Node ds = r.child(ph, "physics", "dipoles");
      if (!ds.IsSequence()) r.fail("physics.dipoles", ds, "expected a list");
      for (std::size_t i = 0; i < ds.size(); ++i) {
        const std::string key = "physics.dipoles[" + std::to_string(i) + "]";
        PhysicsParameters::Dipole d;
        d.position = r.vector3(ds[i], key, "position");
        d.polarisability = r.number(r.child(ds[i], key, "polarisability"), key + ".polarisability");
        p.dipoles.push_back(d);
      }
      const YAML::Node ps = r.child(ph, "physics", "planes");
      if (!ps.IsSequence()) r.fail("physics.planes", ps, "expected a list");
      for (std::size_t i = 0; i < ps.size(); ++i) {
        const std::string key = "physics.planes[" + std::to_string(i) + "]";
        PhysicsParameters::Plane pl;
        pl.normal = r.vector3(ps[i], key, "normal");
        if (std::abs(pl.normal.norm() - 1) > 1e-6) r.fail(key + ".normal", ps[i], "is not a unit vector");
        pl.offset = r.number(r.child(ps[i], key, "offset"), key + ".offset");
        pl.strength = r.number(r.child(ps[i], key, "strength"), key + ".strength");
        p.planes.push_back(pl);
      }
      p.grid_nodes = int(r.integer(r.child(ph, "physics", "grid_nodes"), "physics.grid_nodes"));
      if (p.grid_nodes < 2 || p.grid_nodes > 256) r.fail("physics.grid_nodes", ph["grid_nodes"], "must be 2..256");
      p.grid_extension = r.number(r.child(ph, "physics", "grid_extension"), "physics.grid_extension");
      if (ph["rms_residual"].IsDefined()) p.rms_residual = r.number(ph["rms_residual"], "physics.rms_residual");
      // The inverse is recomputed from the parameters: deterministic, so it is the fitted one.
      if (*mode == RotationMode::Euler) r.fail("rotation", root["rotation"], "the physics model corrects orientation the rotvec way (rotvec or none)");
      const Calibrationd t = tabulatePhysics(p, *unit, cal.volume());
      cal = *mode == RotationMode::None ? positionOnlyPhysics(t) : t;
    }
  } catch (const InputError& e) {
    const std::string what = e.what();
    if (what.rfind(source, 0) == 0) throw;
    throw InputError(source + ": model '" + model_text + "': " + what);
  }
  if (root["registration"].IsDefined()) {
    const YAML::Node rg = root["registration"];
    const std::string type = r.text(r.child(rg, "registration", "type"), "registration.type");
    if (type != "rigid") r.fail("registration.type", rg["type"], "unknown registration '" + type + "' (rigid)");
    Registrationd reg;
    reg.rotation = quaternion(rg, "registration", "rotation");
    reg.translation = r.vector3(rg, "registration", "translation");
    reg.sensor_offset = quaternion(rg, "registration", "sensor_offset");
    cal.setRegistration(reg);
  }

  const YAML::Node fit = r.child(root, "", "fit");
  FitSummary f;
  f.design.rows = r.integer(r.child(fit, "fit", "stations"), "fit.stations");
  f.design.terms = int(r.integer(r.child(fit, "fit", "terms"), "fit.terms"));
  f.design.rank = int(r.integer(r.child(fit, "fit", "rank"), "fit.rank"));
  {
    // NaN: not estimated (sparse grid fits, look-up, physics).
    const YAML::Node cn = r.child(fit, "fit", "condition");
    const std::string ct = cn.IsScalar() ? cn.Scalar() : std::string();
    f.design.condition = (ct == "nan" || ct == ".nan") ? std::numeric_limits<double>::quiet_NaN() : r.number(cn, "fit.condition");
  }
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
    // (Files written before k-fold order selection call it leave_one_out_rms.)
    const bool old_key = !fit["cross_validated_rms"].IsDefined() && fit["leave_one_out_rms"].IsDefined();
    const std::string loo_key = old_key ? "leave_one_out_rms" : "cross_validated_rms";
    f.order_cv = old_key ? "press" : r.text(r.child(fit, "fit", "order_cv"), "fit.order_cv");
    const YAML::Node loo = r.child(fit, "fit", loo_key);
    if (!loo.IsSequence()) r.fail("fit." + loo_key, loo, "expected a list of rows");
    for (std::size_t i = 0; i < loo.size(); ++i) {
      const std::string key = "fit." + loo_key + "[" + std::to_string(i) + "]";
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
  if (fit["ridge"].IsDefined()) f.ridge = r.number(fit["ridge"], "fit.ridge");
  if (fit["settings"].IsDefined()) f.settings = r.text(fit["settings"], "fit.settings");
  if (fit["model_selection"].IsDefined()) {
    const YAML::Node ms = fit["model_selection"];
    f.folds = int(r.integer(r.child(ms, "fit.model_selection", "folds"), "fit.model_selection.folds"));
    f.chosen = int(r.integer(r.child(ms, "fit.model_selection", "chosen"), "fit.model_selection.chosen"));
    const YAML::Node cs = r.child(ms, "fit.model_selection", "candidates");
    if (!cs.IsSequence()) r.fail("fit.model_selection.candidates", cs, "expected a list");
    auto maybe = [&](const YAML::Node& n) {
      const auto v = n.IsScalar() ? parseFinite(n.Scalar()) : std::nullopt;
      return v ? *v : std::numeric_limits<double>::quiet_NaN();  // "nan": not fittable
    };
    for (std::size_t i = 0; i < cs.size(); ++i) {
      const std::string key = "fit.model_selection.candidates[" + std::to_string(i) + "]";
      FitSummary::Candidate c;
      c.label = r.text(r.child(cs[i], key, "model"), key + ".model");
      c.cv_mean_d = maybe(cs[i]["cv_mean_d"]);
      c.cv_rms_d = maybe(cs[i]["cv_rms_d"]);
      c.cv_p95_d = maybe(cs[i]["cv_p95_d"]);
      c.cv_mean_angle = maybe(cs[i]["cv_mean_angle"]);
      f.candidates.push_back(c);
    }
    if (f.chosen < 0 || f.chosen >= int(f.candidates.size())) r.fail("fit.model_selection.chosen", ms, "is not a candidate's index");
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
