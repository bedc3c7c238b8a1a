// emtc: k-fold assignment for cross-validation.
#pragma once

#include <algorithm>
#include <numeric>
#include <random>
#include <vector>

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

}  // namespace emtc
