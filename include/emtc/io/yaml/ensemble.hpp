// emtc calibration files: the ensemble model (key `ensemble`): its weights and, per member, the
// member's model, polynomial part and field, in the same keys as a calibration file's.
#pragma once

#include <string>
#include <vector>

#include "emtc/io/yaml/fields.hpp"
#include "emtc/io/yaml/polynomial.hpp"

namespace emtc::io::yaml {

inline void emitField(YAML::Emitter& out, const EnsembleField<double>& f, RotationMode mode) {
  out << YAML::Key << "ensemble" << YAML::Value << YAML::BeginMap;
  out << YAML::Key << "weights" << YAML::Value;
  emitNumbers(out, f.weights().data(), int(f.weights().size()));
  out << YAML::Key << "members" << YAML::Value << YAML::BeginSeq;
  for (const Calibrationd& m : f.members()) {
    out << YAML::BeginMap;
    out << YAML::Key << "model" << YAML::Value << std::string(toString(m.modelType()));
    out << YAML::Key << "order" << YAML::Value << m.order();
    emitPolynomial(out, m);
    std::visit([&](const auto& field) {
      using F = std::decay_t<decltype(field)>;
      if constexpr (!std::is_same_v<F, EnsembleField<double>>) emitField(out, field, mode);
    }, m.field());
    out << YAML::EndMap;
  }
  out << YAML::EndSeq << YAML::EndMap;
}

inline constexpr std::size_t kMaxEnsembleMembers = 16;

/// The ensemble of a calibration whose parts (rotation, unit, normalization) are read; errors in
/// a member name it (ensemble.members[k]).
inline EnsembleField<double> readEnsemble(const Reader& r, const YAML::Node& root, const CalibrationParts<double>& outer) {
  const YAML::Node e = r.child(root, "", "ensemble");
  const YAML::Node ms = r.child(e, "ensemble", "members");
  if (!ms.IsSequence() || ms.size() == 0) r.fail("ensemble.members", ms, "expected a list of members");
  // Every correction evaluates every member: a bounded number (emtc's stacking uses a few).
  if (ms.size() > kMaxEnsembleMembers) r.fail("ensemble.members", ms, std::to_string(ms.size()) + " members, more than the " + std::to_string(kMaxEnsembleMembers) + " emtc reads");
  const auto w = r.numbers(r.child(e, "ensemble", "weights"), "ensemble.weights", ms.size());
  std::vector<Calibrationd> members;
  for (std::size_t k = 0; k < ms.size(); ++k) {
    const std::string key = "ensemble.members[" + std::to_string(k) + "]";
    try {
      const std::string model_text = r.text(r.child(ms[k], key, "model"), key + ".model");
      const auto model = parseModelType(model_text);
      if (!model || *model == ModelType::Ensemble) r.fail(key + ".model", ms[k]["model"], "unknown member model '" + model_text + "'");
      CalibrationParts<double> parts;
      parts.rotation = outer.rotation;
      parts.length_unit = outer.length_unit;
      readPolynomial(r, ms[k], parts);
      switch (*model) {
        case ModelType::Grid: parts.field = readLattice(r, r.child(ms[k], key, "grid"), key + ".grid", outer.rotation); break;
        case ModelType::Lookup: parts.field = readLookup(r, ms[k], outer.rotation); break;
        case ModelType::Rbf: parts.field = readRbf(r, ms[k], outer.rotation); break;
        case ModelType::Gp: parts.field = readGp(r, ms[k], outer.rotation); break;
        case ModelType::Physics: parts.field = readPhysics(r, ms[k], outer.rotation); break;
        default: break;
      }
      members.emplace_back(std::move(parts));
    } catch (const InputError& ex) {
      const std::string what = ex.what();
      if (what.find(key) != std::string::npos) throw;
      throw InputError(key + ": " + what);
    }
  }
  return EnsembleField<double>(std::move(members), w, outer.normalization);
}

}  // namespace emtc::io::yaml
