// emtc: calibration files (YAML, via yaml-cpp): the top level, one module per section in yaml/.
//
// Every number is written as the shortest decimal that reads back to the same double, so a
// calibration survives write and read bit for bit. Files are replaced atomically. A missing or
// malformed key is refused with a message naming the file, the key and its line.
//
// Format 2 (written): format 1 with the physics model's tabulated inverse stored
// (physics.inverse), so that reading a file never fits or solves. Format 1 still reads; a
// format-1 physics file has its inverse recomputed from the parameters (about a second).
// A calibration may carry its compiled form (key `compiled`, yaml/compiled.hpp); a reader that
// does not know the key ignores it and corrects with the exact model.
#pragma once

#include <yaml-cpp/yaml.h>

#include <fstream>
#include <optional>
#include <sstream>
#include <string>

#include "emtc/calibration/calibration.hpp"
#include "emtc/core/error.hpp"
#include "emtc/io/atomic_file.hpp"
#include "emtc/io/yaml/compiled.hpp"
#include "emtc/io/yaml/ensemble.hpp"
#include "emtc/io/yaml/fields.hpp"
#include "emtc/io/yaml/fit_report.hpp"
#include "emtc/io/yaml/physics_v1.hpp"
#include "emtc/io/yaml/polynomial.hpp"
#include "emtc/io/yaml/volume.hpp"

namespace emtc::io {

/// The calibration file format this code writes; it reads this one and every earlier one.
inline constexpr int kCalibrationFormatVersion = 2;

/// A calibration file: the calibration, and the record of its fit when the file has one.
struct CalibrationFile {
  Calibrationd calibration;
  std::optional<FitReport> report;
};

/// The calibration (and the report of its fit, if given) as YAML text.
inline std::string calibrationToYaml(const Calibrationd& cal, const FitReport* report = nullptr) {
  using namespace yaml;
  const RotationMode mode = cal.rotationMode();
  YAML::Emitter out;
  out << YAML::BeginMap;
  out << YAML::Key << "format_version" << YAML::Value << kCalibrationFormatVersion;
  out << YAML::Key << "model" << YAML::Value << std::string(toString(cal.modelType()));
  out << YAML::Key << "length_unit" << YAML::Value << std::string(toString(cal.lengthUnit()));
  out << YAML::Key << "order" << YAML::Value << cal.order();
  out << YAML::Key << "rotation" << YAML::Value << std::string(toString(mode));
  emitPolynomial(out, cal);
  std::visit([&](const auto& f) { emitField(out, f, mode); }, cal.field());
  emitVolume(out, cal.volume());
  if (cal.registration()) emitRegistration(out, *cal.registration());
  if (cal.errorModel()) emitErrorModel(out, *cal.errorModel());
  if (cal.compiled()) emitCompiled(out, *cal.compiled(), cal.compiledExactMembers());
  if (!cal.notCompiled().empty()) emitNotCompiled(out, cal.notCompiled());
  emitFitReport(out, report ? *report : FitReport{}, mode);
  out << YAML::Key << "provenance" << YAML::Value << YAML::Literal << cal.provenance();
  out << YAML::EndMap;
  std::string text = out.c_str();
  if (text.empty() || text.back() != '\n') text += '\n';
  return text;
}

/// Refuses a calibration whose correction is not finite somewhere in its own volume. Every value
/// of a file may be in range while together they overflow: a polynomial with coefficients near
/// 1e308, or a normalisation box 1e-300 wide (found by hand in session 39: NaN at two corners).
/// Checked as the node corrects (clamp, the identity orientation) at a 5^3 lattice over the
/// volume's box, its corners included, and at the hull's centre: 126 corrections.
inline void checkCorrectsFinitely(const Calibrationd& cal, const std::string& source) {
  const Eigen::AlignedBox3d& box = cal.volume().box;
  if (box.isEmpty() || !box.min().allFinite() || !box.max().allFinite()) return;
  std::vector<Eigen::Vector3d> at{cal.volume().hull_center};
  constexpr int n = 5;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const Eigen::Vector3d f(double(i) / (n - 1), double(j) / (n - 1), double(k) / (n - 1));
        at.push_back(box.min() + f.cwiseProduct(box.max() - box.min()));
      }
  for (const Eigen::Vector3d& p : at) {
    if (!p.allFinite()) continue;
    const Correction<double> c = cal.correct(Posed(Eigen::Quaterniond::Identity(), p), OutOfVolume::Clamp);
    if (c.pose.position.allFinite() && c.pose.orientation.coeffs().allFinite()) continue;
    throw InputError(source + ": model '" + std::string(toString(cal.modelType())) + "': its correction at (" + formatExact(p.x()) +
                     ", " + formatExact(p.y()) + ", " + formatExact(p.z()) +
                     "), inside the calibrated volume, is not finite (coefficients, centres or weights beyond anything a fit writes)");
  }
}

/// Parses calibration YAML (any format version up to this one); `source` names it in messages.
inline CalibrationFile calibrationFileFromYaml(const std::string& yaml_text, const std::string& source) {
  using namespace yaml;
  Reader r(source);
  YAML::Node root;
  try {
    root = YAML::Load(yaml_text);
  } catch (const YAML::Exception& e) {
    throw InputError(source + ":" + std::to_string(e.mark.line + 1) + ": not valid YAML: " + e.msg);
  }
  if (!root.IsMap()) throw InputError(source + ": not a calibration file (expected a YAML mapping)");
  const long version = r.integer(r.child(root, "", "format_version"), "format_version");
  if (version < 1 || version > kCalibrationFormatVersion) {
    r.fail("format_version", root["format_version"],
           "version " + std::to_string(version) + " is not supported (this emtc reads 1.." +
               std::to_string(kCalibrationFormatVersion) + ")");
  }
  const std::string model_text = r.text(r.child(root, "", "model"), "model");
  const auto model = parseModelType(model_text);
  if (!model) r.fail("model", root["model"], "unknown model '" + model_text + "' (polynomial, grid, lookup, rbf, physics, gp, ensemble)");
  const std::string unit_text = r.text(r.child(root, "", "length_unit"), "length_unit");
  const auto unit = parseLengthUnit(unit_text);
  if (!unit) r.fail("length_unit", root["length_unit"], "unknown unit '" + unit_text + "' (m, mm, cm, ft, in)");
  const std::string mode_text = r.text(r.child(root, "", "rotation"), "rotation");
  const auto mode = parseRotationMode(mode_text);
  if (!mode) r.fail("rotation", root["rotation"], "unknown rotation mode '" + mode_text + "' (rotvec, euler, none)");

  CalibrationParts<double> parts;
  parts.length_unit = *unit;
  parts.rotation = *mode;
  readPolynomial(r, root, parts);
  parts.volume = readVolume(r, root);
  std::optional<PhysicsParameters> physics_v1;  // tabulated once everything else has been read
  try {
    switch (*model) {
      case ModelType::Polynomial: break;
      case ModelType::Grid: parts.field = readLattice(r, r.child(root, "", "grid"), "grid", *mode); break;
      case ModelType::Lookup: parts.field = readLookup(r, root, *mode); break;
      case ModelType::Rbf: parts.field = readRbf(r, root, *mode); break;
      case ModelType::Gp: parts.field = readGp(r, root, *mode); break;
      case ModelType::Ensemble: parts.field = readEnsemble(r, root, parts); break;
      case ModelType::Physics:
        if (version >= 2) parts.field = readPhysics(r, root, *mode);
        else physics_v1 = readPhysicsV1(r, root, *mode);
        break;
    }
  } catch (const InputError& e) {
    const std::string what = e.what();
    if (what.rfind(source, 0) == 0) throw;
    throw InputError(source + ": model '" + model_text + "': " + what);
  }
  parts.registration = readRegistration(r, root);
  parts.error_model = readErrorModel(r, root);
  {
    CompiledSection compiled = readCompiled(r, root);
    parts.compiled = std::move(compiled.lattice);
    parts.compiled_exact_members = std::move(compiled.exact_members);
  }
  parts.not_compiled = readNotCompiled(r, root);
  if (parts.compiled && !parts.not_compiled.empty()) r.fail("not_compiled", root["not_compiled"], "a file with a compiled form cannot say it is not compiled");
  const YAML::Node prov = r.optional(root, "provenance");
  if (prov.IsDefined() && !prov.IsNull()) parts.provenance = r.text(prov, "provenance");
  FitReport report = readFitReport(r, root, *mode, parts.order, parts.coefficients);
  std::optional<Calibrationd> cal;
  try {
    if (physics_v1) parts.field = tabulatePhysicsV1(*physics_v1, *mode, parts.volume, &parts.normalization);
    cal.emplace(std::move(parts));
  } catch (const InputError& e) {
    throw InputError(source + ": " + e.what());
  }
  checkCorrectsFinitely(*cal, source);
  return {std::move(*cal), std::move(report)};
}

/// Parses calibration YAML, keeping the calibration only.
inline Calibrationd calibrationFromYaml(const std::string& yaml_text, const std::string& source) {
  return calibrationFileFromYaml(yaml_text, source).calibration;
}

/// Reads a calibration file with its fit report.
inline CalibrationFile readCalibrationFile(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path + ": cannot open file");
  std::stringstream buf;
  buf << in.rdbuf();
  return calibrationFileFromYaml(buf.str(), path);
}

/// Reads a calibration file: what a node or an engine needs to correct.
inline Calibrationd readCalibration(const std::string& path) { return readCalibrationFile(path).calibration; }

/// Writes a calibration file atomically (temporary file, then rename).
inline void writeCalibration(const std::string& path, const Calibrationd& cal, const FitReport* report = nullptr) {
  writeFileAtomically(path, calibrationToYaml(cal, report));
}

}  // namespace emtc::io
