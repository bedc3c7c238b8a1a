// emtc: a model and its settings, as one variant over the models' specs, and the one fit that
// dispatches on it. Adding a model is a folder models/<model>/ (field.hpp, fit.hpp) plus one
// entry here and one in calibration.hpp's Field: std::visit makes the compiler list what is
// missing.
#pragma once

#include <string>
#include <type_traits>
#include <variant>
#include <sstream>
#include <vector>

#include "emtc/models/gp/fit.hpp"
#include "emtc/models/grid/fit.hpp"
#include "emtc/models/lookup/fit.hpp"
#include "emtc/models/physics/fit.hpp"
#include "emtc/models/polynomial/fit.hpp"
#include "emtc/models/rbf/fit.hpp"

namespace emtc {

struct EnsembleSpec;

/// A model and its settings. The alternatives are in ModelType's order.
using ModelSpec = std::variant<PolynomialSpec, GridSpec, LookupSpec, RbfSpec, PhysicsSpec, GpSpec, EnsembleSpec>;

/// Stacked generalisation of other models with given convex weights (selection chooses the
/// members and fits the weights to their cross-validated predictions; fitSelected).
struct EnsembleSpec {
  std::vector<ModelSpec> members;
  std::vector<double> weights;

  std::string label() const;
  std::string family() const { return "ensemble"; }
};
static_assert(std::variant_size_v<ModelSpec> == std::variant_size_v<Field<double>>, "one spec per model field");

/// The model a spec fits.
inline ModelType modelType(const ModelSpec& spec) { return ModelType(spec.index()); }

/// e.g. "polynomial order 3", "ridge order 6 lambda 1e-05 legendre", "rbf r3 smoothing 0.001".
inline std::string label(const ModelSpec& spec) {
  return std::visit([](const auto& s) { return s.label(); }, spec);
}

/// The family a learning curve or a comparison row groups it in: polynomial, auto, ridge, grid,
/// lookup, rbf, physics or gp.
inline std::string family(const ModelSpec& spec) {
  return std::visit([](const auto& s) { return s.family(); }, spec);
}

inline std::string EnsembleSpec::label() const {
  std::ostringstream s;
  s.precision(2);
  s << "ensemble";
  for (std::size_t k = 0; k < members.size(); ++k) s << (k ? " + " : " ") << weights[k] << " " << emtc::label(members[k]);
  return s.str();
}

/// Fits `spec` to the table; options carries the rotation mode, margin and headroom.
template <typename Scalar>
FitResult<Scalar> fitModel(const CalibrationTable<Scalar>& table, const ModelSpec& spec, const FitOptions& options = {});

template <typename Scalar>
FitResult<Scalar> fit(const CalibrationTable<Scalar>& table, const PolynomialSpec& s, const FitOptions& o) { return fitPolynomial(table, s, o); }
template <typename Scalar>
FitResult<Scalar> fit(const CalibrationTable<Scalar>& table, const GridSpec& s, const FitOptions& o) { return fitGrid(table, s, o); }
template <typename Scalar>
FitResult<Scalar> fit(const CalibrationTable<Scalar>& table, const LookupSpec& s, const FitOptions& o) { return fitLookup(table, s, o); }
template <typename Scalar>
FitResult<Scalar> fit(const CalibrationTable<Scalar>& table, const RbfSpec& s, const FitOptions& o) { return fitRbf(table, s, o); }
template <typename Scalar>
FitResult<Scalar> fit(const CalibrationTable<Scalar>& table, const GpSpec& s, const FitOptions& o) { return fitGp(table, s, o); }
template <typename Scalar>
FitResult<Scalar> fit(const CalibrationTable<Scalar>& table, const PhysicsSpec& s, const FitOptions& o) {
  if constexpr (std::is_same_v<Scalar, double>) {
    return fitPhysics(table, s, o);
  } else {
    throw FitError("the physics model is fitted in double precision; fit in double and cast()");
  }
}

/// Each member fitted to the table, combined with the spec's weights.
template <typename Scalar>
FitResult<Scalar> fit(const CalibrationTable<Scalar>& table, const EnsembleSpec& s, const FitOptions& o) {
  checkTable(table, o.rotation);
  if (s.members.empty() || s.members.size() != s.weights.size()) throw FitError("ensemble: needs one weight per member");
  std::vector<Calibration<Scalar>> members;
  for (const ModelSpec& m : s.members) {
    if (std::holds_alternative<EnsembleSpec>(m)) throw FitError("ensemble: a member cannot be an ensemble");
    members.push_back(fitModel(table, m, o).calibration);
  }
  const ScatteredData<Scalar> d(table, o.rotation, o);
  FitReport report;
  report.design.rows = long(table.size());
  return scatteredFit(table, d, o, EnsembleField<Scalar>(std::move(members), s.weights, d.normalization), std::move(report), s.label());
}

/// The spec cross-validation fits to each fold once `full` was fitted to the whole table: the
/// same, except that a Gaussian process keeps the whole table's hyperparameters (estimating them
/// is most of its cost, and four numbers learn little from one fold's stations), and the physics
/// model starts from the whole table's metal.
template <typename Scalar>
ModelSpec foldSpec(const ModelSpec& spec, const Calibration<Scalar>& full) {
  if (const auto* g = std::get_if<GpSpec>(&spec)) {
    if (const auto* f = std::get_if<GpField<Scalar>>(&full.field())) {
      GpSpec fixed = *g;
      fixed.fixed = f->hyperparameters();
      return fixed;
    }
  }
  if (const auto* en = std::get_if<EnsembleSpec>(&spec)) {
    if (const auto* f = std::get_if<EnsembleField<Scalar>>(&full.field()); f && f->members().size() == en->members.size()) {
      EnsembleSpec folded = *en;
      for (std::size_t k = 0; k < folded.members.size(); ++k) folded.members[k] = foldSpec(en->members[k], f->members()[k]);
      return folded;
    }
  }
  if (const auto* ph = std::get_if<PhysicsSpec>(&spec)) {
    if (const auto* f = std::get_if<PhysicsField<Scalar>>(&full.field())) {
      // The folds refine the whole table's metal (a few iterations from a start that is already
      // near a fold's optimum) on a coarser, tighter lattice: the search from scratch and the
      // 24^3 inverse are nine tenths of a physics fit.
      PhysicsSpec warm = *ph;
      warm.start = f->parameters();
      warm.iterations = 15;
      warm.grid_nodes = 14;
      warm.grid_extension = 0.15;
      return warm;
    }
  }
  return spec;
}

template <typename Scalar>
FitResult<Scalar> fitModel(const CalibrationTable<Scalar>& table, const ModelSpec& spec, const FitOptions& options) {
  return std::visit([&](const auto& s) { return fit(table, s, options); }, spec);
}

// The double instantiation, compiled once in emtc::fitting (src/fitting/any_model.cpp): extern in
// every translation unit that links it, whichever header brought the template in.
#define EMTC_FIT_MODEL_INSTANTIATION(EXTERN) \
  EXTERN template FitResult<double> fitModel<double>(const CalibrationTable<double>&, const ModelSpec&, const FitOptions&);
#ifdef EMTC_FITTING_COMPILED
EMTC_FIT_MODEL_INSTANTIATION(extern)
#endif

}  // namespace emtc
