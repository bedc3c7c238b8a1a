// emtc: which models and settings a fit considers: every candidate of --model auto, and the
// policy that turns what a user asked for (FitRequest: a model, some settings) into the list
// cross-validation chooses from.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "emtc/selection/cross_validation.hpp"

namespace emtc {

/// Median distance from a station to its nearest neighbour, in normalised units.
template <typename Scalar>
double medianSpacing(const CalibrationTable<Scalar>& table) {
  const auto norm = boxNormalization(table);
  std::vector<double> nn;
  for (std::size_t i = 0; i < table.size(); ++i) {
    double best = std::numeric_limits<double>::infinity();
    const auto ui = norm.normalise(table.stations[i].measured.position);
    for (std::size_t j = 0; j < table.size(); ++j) {
      if (i != j) best = std::min(best, double((norm.normalise(table.stations[j].measured.position) - ui).norm()));
    }
    if (std::isfinite(best)) nn.push_back(best);
  }
  if (nn.empty()) return 1;
  std::nth_element(nn.begin(), nn.begin() + long(nn.size() / 2), nn.end());
  return std::max(nn[nn.size() / 2], 1e-6);
}

/// Every model and setting --model auto considers for this table, or only those of one family
/// (polynomial, auto, ridge, rbf, lookup, gp, grid; empty: all). `tail` is the basis of the RBFs'
/// linear tail.
template <typename Scalar>
std::vector<ModelSpec> candidateModels(const CalibrationTable<Scalar>& table, const SelectionOptions& sel,
                                       const std::string& only = "", BasisType tail = BasisType::Monomial) {
  std::vector<ModelSpec> c;
  const long m = long(table.size());
  // Each training fold holds about (k-1)/k of the stations and must over-determine the fit.
  const long train = m - (m + sel.folds - 1) / std::max(1, sel.folds);
  auto want = [&](const char* family) { return only.empty() || only == family; };
  if (want("polynomial")) {
    for (int order = 1; order <= std::min(sel.max_order, kMaxOrder); ++order) {
      if (train < long(termCount(order)) + 2) break;
      PolynomialSpec s;
      s.order = order;
      c.push_back(s);
    }
  }
  if (want("auto")) {
    PolynomialSpec a;
    a.auto_order = true;
    a.max_order = sel.auto_max_order;
    c.push_back(a);
  }
  if (want("ridge")) {
    for (int order = 4; order <= std::min(sel.max_order, kMaxOrder); ++order) {
      if (train < long(termCount(order))) break;
      for (double lambda : {1e-5, 1e-3}) {
        PolynomialSpec s;
        s.order = order;
        s.basis = BasisType::Legendre;  // the penalty means the same on every term only here
        s.ridge = lambda;
        c.push_back(s);
      }
    }
  }
  if (want("rbf")) {
    for (RbfKernel kernel : {RbfKernel::Linear, RbfKernel::Cubic})
      for (double smoothing : {0.0, 1e-3, 1e-1}) c.push_back(RbfSpec{kernel, smoothing, tail});
  }
  if (want("lookup")) {
    const double h = medianSpacing(table);
    for (LookupWeight weight : {LookupWeight::Linear, LookupWeight::Bump})
      for (double factor : {1.5, 2.0, 3.0}) {
        c.push_back(LookupSpec{weight, std::round(factor * h * 1e4) / 1e4});  // short in the report, exact in the file
      }
  }
  if (want("gp") && m >= 10) c.push_back(GpSpec{});
  if (only.empty() && sel.physics) c.push_back(*sel.physics);
  if (want("grid")) {
    // Up to 4 nodes per station (the smoothing fills the rest) and 8 per axis: the sparse QR's
    // fill-in makes a 10^3 lattice about 7x slower than 8^3.
    for (int nodes : {3, 4, 5, 6, 7, 8}) {
      if (long(nodes) * nodes * nodes > 4 * m) break;
      for (double smoothing : {0.01, 0.1, 1.0}) c.push_back(GridSpec{nodes, smoothing});
    }
  }
  return c;
}

/// What a user asked a fit for (emtc_fit's options): a model or none (then --model auto, unless
/// an order is given), and the settings they fixed. Everything not given is chosen by
/// cross-validation among the model's candidates.
struct FitRequest {
  bool model_auto = false;          ///< --model auto (also when neither model nor order is given)
  std::optional<std::string> model; ///< polynomial, ridge, rbf, grid, lookup, gp, physics
  std::optional<int> order;         ///< --order N
  bool auto_order = false;          ///< --order auto
  int max_order = 7;                ///< --max-order
  BasisType basis = BasisType::Monomial;
  std::optional<double> ridge, smoothing, radius;
  std::optional<int> grid_nodes, distorters;
  std::optional<RbfKernel> kernel;
  std::optional<LookupWeight> weight;
  PhysicsSpec physics;              ///< transmitter pose and fit settings of --model physics
};

/// The candidates a request leaves open, in the order cross-validation reports them; one
/// candidate means nothing is left to choose. Throws InputError for an unknown model.
template <typename Scalar>
std::vector<ModelSpec> candidatesFor(const CalibrationTable<Scalar>& table, const FitRequest& request, SelectionOptions sel) {
  sel.auto_max_order = request.max_order;
  if (sel.physics) {  // the transmitter pose and settings given for physics hold for its candidate too
    *sel.physics = request.physics;
    if (request.distorters) sel.physics->distorters = *request.distorters;
  }
  const bool order_given = request.order || request.auto_order;
  if (request.model_auto || (!request.model && !order_given)) return candidateModels(table, sel, "", request.basis);
  PolynomialSpec given_polynomial;
  given_polynomial.order = request.order.value_or(given_polynomial.order);
  given_polynomial.auto_order = request.auto_order;
  given_polynomial.max_order = request.max_order;
  given_polynomial.basis = request.basis;
  std::string model = request.model.value_or("polynomial");
  if (model == "polynomial" && request.ridge) model = "ridge";  // a penalty given: the ridge candidates
  if (model == "polynomial") return {given_polynomial};
  if (model == "physics") {
    PhysicsSpec p = request.physics;
    if (request.distorters) p.distorters = *request.distorters;
    return {p};
  }
  // The settings given override the candidates' (the rest stay open).
  auto applyGiven = [&](ModelSpec& spec) {
    std::visit([&](auto& s) {
      using S = std::decay_t<decltype(s)>;
      if constexpr (std::is_same_v<S, PolynomialSpec>) {
        if (request.ridge) s.ridge = *request.ridge;
        if (request.order && !request.auto_order) s.order = *request.order;
      } else if constexpr (std::is_same_v<S, GridSpec>) {
        if (request.smoothing) s.smoothing = *request.smoothing;
        if (request.grid_nodes) s.nodes = *request.grid_nodes;
      } else if constexpr (std::is_same_v<S, LookupSpec>) {
        if (request.weight) s.weight = *request.weight;
        if (request.radius) s.radius = *request.radius;
      } else if constexpr (std::is_same_v<S, RbfSpec>) {
        if (request.smoothing) s.smoothing = *request.smoothing;
        if (request.kernel) s.kernel = *request.kernel;
      }
    }, spec);
  };
  std::vector<ModelSpec> out;
  for (ModelSpec s : candidateModels(table, sel, model, request.basis)) {
    applyGiven(s);
    if (std::none_of(out.begin(), out.end(), [&](const ModelSpec& c) { return label(c) == label(s); })) out.push_back(s);
  }
  if (out.empty()) {
    // Too few stations for the default setting grid: fit the settings given.
    ModelSpec s;
    if (model == "ridge") s = PolynomialSpec{};
    else if (model == "rbf") s = RbfSpec{RbfKernel::Cubic, 0, request.basis};
    else if (model == "grid") s = GridSpec{};
    else if (model == "lookup") s = LookupSpec{};
    else if (model == "gp") s = GpSpec{};
    else throw InputError("unknown model '" + model + "' (auto, polynomial, ridge, rbf, grid, lookup, gp, physics)");
    applyGiven(s);
    out.push_back(s);
  }
  return out;
}

/// Fits what `request` asks for: the one candidate left, or the best of several by
/// cross-validation (the report then holds the table it chose from).
template <typename Scalar>
FitResult<Scalar> fitRequested(const CalibrationTable<Scalar>& table, const FitRequest& request, const FitOptions& options,
                               const SelectionOptions& sel) {
  const std::vector<ModelSpec> candidates = candidatesFor(table, request, sel);
  return candidates.size() == 1 ? fitModel(table, candidates[0], options) : fitSelected(table, candidates, options, sel);
}

/// The best candidate of each family, in the order the families first appear: lowest finite
/// cross-validated mean |dd| in `rows` (parallel to `candidates`), or the family's first
/// candidate when none was cross-validated (rows empty: a single model was fitted).
inline std::vector<ModelSpec> bestPerFamily(const std::vector<ModelSpec>& candidates, const std::vector<FitReport::Candidate>& rows) {
  std::vector<ModelSpec> best;
  std::vector<double> score;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    const double v = i < rows.size() ? rows[i].cv_mean_d : std::numeric_limits<double>::quiet_NaN();
    const auto at = std::find_if(best.begin(), best.end(), [&](const ModelSpec& b) { return family(b) == family(candidates[i]); });
    if (at == best.end()) {
      best.push_back(candidates[i]);
      score.push_back(v);
    } else if (std::isfinite(v) && !(v >= score[std::size_t(at - best.begin())])) {
      score[std::size_t(at - best.begin())] = v;
      *at = candidates[i];
    }
  }
  return best;
}

// The double instantiation, compiled once in emtc::fitting (src/fitting/selection.cpp): extern in
// every translation unit that links it, whichever header brought the template in.
#define EMTC_FIT_REQUESTED_INSTANTIATION(EXTERN) \
  EXTERN template FitResult<double> fitRequested<double>(const CalibrationTable<double>&, const FitRequest&, \
                                                         const FitOptions&, const SelectionOptions&);
#ifdef EMTC_FITTING_COMPILED
EMTC_FIT_REQUESTED_INSTANTIATION(extern)
#endif

}  // namespace emtc
