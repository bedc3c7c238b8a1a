// emtc: choosing a model by k-fold cross-validation on the calibration table alone
// (--model auto), and learning curves (how many stations are enough).
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "emtc/selection/folds.hpp"
#include "emtc/models/model_fit.hpp"

namespace emtc {

struct SelectionOptions {
  int folds = 10;          ///< k of k-fold (capped at the number of stations)
  unsigned seed = 1;       ///< fold assignment: a fixed shuffle, so a table always gives the same choice
  int max_order = 7;       ///< polynomial and ridge candidates up to this order
};

/// k-fold cross-validated errors of `spec`: each station corrected by the model fitted without
/// its fold (the model as fitted, no out-of-volume policy). NaN statistics when a fold cannot be
/// fitted (too few stations for the model, ...).
template <typename Scalar>
FitSummary::Candidate crossValidate(const CalibrationTable<Scalar>& table, const ModelSpec& spec, const FitOptions& options,
                                    const SelectionOptions& sel) {
  FitSummary::Candidate out;
  out.label = spec.label();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  out.cv_mean_d = out.cv_rms_d = out.cv_p95_d = out.cv_mean_angle = nan;
  const int k = std::max(2, std::min<int>(sel.folds, int(table.size())));
  std::vector<double> d(table.size(), nan), angle(table.size(), nan);
  const bool fitted = forEachHeldOut(
      table, k, sel.seed, [&](const CalibrationTable<Scalar>& train) { return fitModel(train, spec, options); },
      [&](const Calibration<Scalar>& cal, std::size_t i) {
        const Station<Scalar>& s = table.stations[i];
        Pose<Scalar> c;
        cal.correct(s.measured, OutOfVolume::Clamp, &c);
        d[i] = double((c.position - s.true_pose.position).norm());
        if (table.hasOrientation()) angle[i] = double(rotationAngle(c.orientation, s.true_pose.orientation));
      });
  if (!fitted) return out;
  const Summary sd = summarise(d);
  out.cv_mean_d = sd.mean;
  out.cv_rms_d = sd.rms;
  out.cv_p95_d = sd.p95;
  if (table.hasOrientation()) out.cv_mean_angle = summarise(angle).mean;
  if (!std::isfinite(out.cv_mean_d)) out.cv_mean_d = nan;
  return out;
}

/// Median distance from a station to its nearest neighbour, in normalised units.
template <typename Scalar>
double medianSpacing(const CalibrationTable<Scalar>& table) {
  const Eigen::AlignedBox<Scalar, 3> box = detail::measuredBox(table);
  const auto norm = BoxNormalization<Scalar>::fromBox(box.min(), box.max());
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

/// Every model and setting --model auto considers, for this table (or only `only`'s type).
template <typename Scalar>
std::vector<ModelSpec> candidateModels(const CalibrationTable<Scalar>& table, const SelectionOptions& sel,
                                       std::optional<ModelType> only = std::nullopt) {
  std::vector<ModelSpec> c;
  const long m = long(table.size());
  // Each training fold holds about (k-1)/k of the stations and must over-determine the fit.
  const long train = m - (m + sel.folds - 1) / std::max(1, sel.folds);
  auto want = [&](ModelType t) { return !only || *only == t; };
  if (want(ModelType::Polynomial)) {
    for (int order = 1; order <= std::min(sel.max_order, kMaxOrder); ++order) {
      if (train < long(termCount(order)) + 2) break;
      ModelSpec s;
      s.order = order;
      c.push_back(s);
    }
    ModelSpec a;
    a.auto_order = true;
    c.push_back(a);
    for (int order = 3; order <= std::min(sel.max_order, kMaxOrder); ++order) {
      if (train < long(termCount(order))) break;
      for (double lambda : {1e-6, 1e-5, 1e-4, 1e-3, 1e-2}) {
        ModelSpec s;
        s.order = order;
        s.basis = BasisType::Legendre;  // the penalty means the same on every term only here
        s.ridge = lambda;
        c.push_back(s);
      }
    }
  }
  if (want(ModelType::Rbf)) {
    for (RbfKernel kernel : {RbfKernel::Linear, RbfKernel::Cubic})
      for (double smoothing : {0.0, 1e-4, 1e-3, 1e-2, 1e-1}) {
        ModelSpec s;
        s.type = ModelType::Rbf;
        s.rbf_kernel = kernel;
        s.rbf_smoothing = smoothing;
        c.push_back(s);
      }
  }
  if (want(ModelType::Lookup)) {
    const double h = medianSpacing(table);
    for (LookupWeight weight : {LookupWeight::Linear, LookupWeight::Bump})
      for (double factor : {1.5, 2.0, 3.0}) {
        ModelSpec s;
        s.type = ModelType::Lookup;
        s.lookup_weight = weight;
        s.lookup_radius = std::round(factor * h * 1e4) / 1e4;  // short in the report, exact in the file
        c.push_back(s);
      }
  }
  if (want(ModelType::Grid)) {
    // Up to 4 nodes per station (the smoothing fills the rest) and 8 per axis: the sparse QR's
    // fill-in makes a 10^3 lattice about 7x slower than 8^3.
    for (int nodes : {3, 4, 5, 6, 7, 8}) {
      if (long(nodes) * nodes * nodes > 4 * m) break;
      for (double smoothing : {0.01, 0.1, 1.0}) {
        ModelSpec s;
        s.type = ModelType::Grid;
        s.grid_nodes = nodes;
        s.grid_smoothing = smoothing;
        c.push_back(s);
      }
    }
  }
  return c;
}

/// Cross-validates every candidate, fits the one with the lowest held-out mean |dd| to the
/// whole table, and records the table it chose from in the fit summary.
template <typename Scalar>
Calibration<Scalar> fitSelected(const CalibrationTable<Scalar>& table, const std::vector<ModelSpec>& candidates,
                                const FitOptions& options, const SelectionOptions& sel) {
  detail::checkTable(table, options.rotation);
  if (candidates.empty()) throw FitError(table.source + ": no model can be fitted to " + std::to_string(table.size()) + " stations");
  std::vector<FitSummary::Candidate> rows(candidates.size());
  parallelFor(candidates.size(), [&](std::size_t i) { rows[i] = crossValidate(table, candidates[i], options, sel); });
  int best = -1;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (std::isfinite(rows[i].cv_mean_d) && (best < 0 || rows[i].cv_mean_d < rows[std::size_t(best)].cv_mean_d)) best = int(i);
  }
  if (best < 0) throw FitError(table.source + ": no candidate model could be cross-validated on " + std::to_string(table.size()) + " stations");
  Calibration<Scalar> cal = fitModel(table, candidates[std::size_t(best)], options);
  FitSummary f = cal.fitSummary();
  f.candidates = rows;
  f.chosen = best;
  f.folds = std::max(2, std::min<int>(sel.folds, int(table.size())));
  cal.setFitSummary(f);
  return cal;
}

/// The best candidate of each family, in the order the families first appear: lowest finite
/// cross-validated mean |dd| in `rows` (parallel to `candidates`), or the family's first
/// candidate when none was cross-validated (rows empty: a single model was fitted).
inline std::vector<ModelSpec> bestPerFamily(const std::vector<ModelSpec>& candidates, const std::vector<FitSummary::Candidate>& rows) {
  std::vector<ModelSpec> best;
  std::vector<double> score;
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    const double v = i < rows.size() ? rows[i].cv_mean_d : std::numeric_limits<double>::quiet_NaN();
    const auto at = std::find_if(best.begin(), best.end(), [&](const ModelSpec& b) { return b.family() == candidates[i].family(); });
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

/// One point of a learning curve: cross-validated error of a model fitted to the first
/// `stations` stations of a fixed shuffle of the table.
struct LearningPoint {
  std::string label;
  std::size_t stations = 0;
  double cv_mean_d = 0;
  double cv_mean_angle = 0;
};

/// Cross-validated error against the number of stations, for each spec, on nested random
/// subsets (1/8, 1/4, 3/8, ... of the table, and all of it).
template <typename Scalar>
std::vector<LearningPoint> learningCurve(const CalibrationTable<Scalar>& table, const std::vector<ModelSpec>& specs,
                                         const FitOptions& options, const SelectionOptions& sel, int steps = 8) {
  std::vector<std::size_t> order(table.size());
  std::iota(order.begin(), order.end(), 0);
  std::mt19937 rng(sel.seed + 7919);
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<std::pair<std::size_t, std::size_t>> jobs;  // (spec, size)
  std::vector<std::size_t> sizes;
  for (int s = 1; s <= steps; ++s) {
    const std::size_t n = table.size() * std::size_t(s) / std::size_t(steps);
    if (n >= 8 && (sizes.empty() || sizes.back() != n)) sizes.push_back(n);
  }
  for (std::size_t i = 0; i < specs.size(); ++i)
    for (std::size_t n : sizes) jobs.emplace_back(i, n);
  std::vector<LearningPoint> out(jobs.size());
  parallelFor(jobs.size(), [&](std::size_t j) {
    std::vector<char> in(table.size(), 0);  // the first n of the fixed shuffle
    for (std::size_t i = 0; i < jobs[j].second; ++i) in[order[i]] = 1;
    const CalibrationTable<Scalar> sub = selectStations(table, [&](std::size_t i) { return in[i] != 0; });
    const auto row = crossValidate(sub, specs[jobs[j].first], options, sel);
    out[j] = {specs[jobs[j].first].label(), jobs[j].second, row.cv_mean_d, row.cv_mean_angle};
  });
  return out;
}

}  // namespace emtc
