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

/// k-fold cross-validation: for each fold, model = fit(the other stations), then visit(model, i)
/// for each held-out station i. False as soon as a fold cannot be fitted (fit throws FitError:
/// too few stations for the model, a rank-deficient fold, ...); any other error is a bug and
/// propagates.
template <typename Scalar, typename Fit, typename Visit>
bool forEachHeldOut(const CalibrationTable<Scalar>& table, int folds, unsigned seed, Fit&& fit, Visit&& visit) {
  const std::vector<int> fold = foldAssignment(table.size(), folds, seed);
  for (int f = 0; f < folds; ++f) {
    const CalibrationTable<Scalar> train = selectStations(table, [&](std::size_t i) { return fold[i] != f; });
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

}  // namespace emtc
