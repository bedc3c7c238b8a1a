// emtc: k-fold assignment for cross-validation.
#pragma once

#include <algorithm>
#include <numeric>
#include <random>
#include <vector>

#include "emtc/core/calibration_table.hpp"
#include "emtc/core/error.hpp"

namespace emtc {

/// Fold of each station: a seeded shuffle dealt round-robin into k folds, so a table always
/// gives the same folds.
inline std::vector<int> foldAssignment(std::size_t stations, int folds, unsigned seed) {
  std::vector<std::size_t> order(stations);
  std::iota(order.begin(), order.end(), 0);
  std::mt19937 rng(seed);
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<int> fold(stations);
  for (std::size_t i = 0; i < stations; ++i) fold[order[i]] = int(i % std::size_t(folds));
  return fold;
}

/// The folds of a fold-of-each-station list (numbered 0..max) that hold a station, in order.
inline std::vector<int> nonEmptyFolds(const std::vector<int>& fold) {
  const int folds = fold.empty() ? 0 : *std::max_element(fold.begin(), fold.end()) + 1;
  std::vector<char> held(std::size_t(folds), 0);
  for (int f : fold) held[std::size_t(f)] = 1;
  std::vector<int> out;
  for (int f = 0; f < folds; ++f)
    if (held[std::size_t(f)]) out.push_back(f);
  return out;
}

/// The stations outside fold f: the training set that fold f is held out of.
template <typename Scalar>
CalibrationTable<Scalar> stationsOutsideFold(const CalibrationTable<Scalar>& table, const std::vector<int>& fold, int f) {
  return selectStations(table, [&](std::size_t i) { return fold[i] != f; });
}

/// Cross-validation over a given fold of each station (folds 0..max): for each fold, model =
/// fit(the other stations), then visit(model, i) for each held-out station i. Empty folds are
/// skipped. False as soon as a fold cannot be fitted (fit throws FitError: too few stations for
/// the model, a rank-deficient fold, ...); any other error is a bug and propagates.
template <typename Scalar, typename Fit, typename Visit>
bool forEachHeldOut(const CalibrationTable<Scalar>& table, const std::vector<int>& fold, Fit&& fit, Visit&& visit) {
  for (const int f : nonEmptyFolds(fold)) {
    const CalibrationTable<Scalar> train = stationsOutsideFold(table, fold, f);
    try {
      const auto model = fit(train);
      for (std::size_t i = 0; i < table.size(); ++i)
        if (fold[i] == f) visit(model, i);
    } catch (const FitError&) {
      return false;
    }
  }
  return true;
}

/// k-fold cross-validation with the seeded shuffle of foldAssignment.
template <typename Scalar, typename Fit, typename Visit>
bool forEachHeldOut(const CalibrationTable<Scalar>& table, int folds, unsigned seed, Fit&& fit, Visit&& visit) {
  return forEachHeldOut(table, foldAssignment(table.size(), folds, seed), std::forward<Fit>(fit), std::forward<Visit>(visit));
}

}  // namespace emtc
