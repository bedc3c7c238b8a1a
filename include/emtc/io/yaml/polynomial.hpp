// emtc calibration files: the polynomial part (keys `order`, `basis`, `coefficients`).
#pragma once

#include <string>

#include "emtc/calibration/calibration.hpp"
#include "emtc/io/yaml/reader.hpp"

namespace emtc::io::yaml {

inline void emitPolynomial(YAML::Emitter& out, const Calibrationd& cal) {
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
  out << YAML::Key << "coefficients" << YAML::Value;
  emitOutputColumns(out, cal.coefficients(), cal.rotationMode());
}

/// Reads order, basis and coefficients into `parts` (whose rotation mode is already read).
inline void readPolynomial(const Reader& r, const YAML::Node& root, CalibrationParts<double>& parts) {
  const long order = r.integer(r.child(root, "", "order"), "order");
  if (order < 0 || order > kMaxOrder) {
    r.fail("order", root["order"], "order " + std::to_string(order) + " is outside 0.." + std::to_string(kMaxOrder));
  }
  const YAML::Node b = r.child(root, "", "basis");
  const std::string type = r.text(r.child(b, "basis", "type"), "basis.type");
  if (type != "monomial" && type != "legendre") r.fail("basis.type", b["type"], "unknown basis '" + type + "' (monomial, legendre)");
  parts.order = int(order);
  parts.basis = type == "legendre" ? BasisType::Legendre : BasisType::Monomial;
  const PolynomialBasis basis{parts.order, parts.basis};
  const std::size_t n = std::size_t(basis.size());
  const YAML::Node norm = r.child(b, "basis", "normalization");
  parts.normalization.center = r.vector3(norm, "basis.normalization", "center");
  parts.normalization.half_extent = r.vector3(norm, "basis.normalization", "half_extent");
  if (!(parts.normalization.half_extent.array() > 0).all()) {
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
  parts.coefficients = r.outputColumns(r.child(root, "", "coefficients"), "coefficients", long(n), parts.rotation);
}

}  // namespace emtc::io::yaml
