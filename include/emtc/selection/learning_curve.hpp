// emtc: learning curves: cross-validated error against the number of stations (how many are enough).
#pragma once

#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "emtc/selection/cross_validation.hpp"

namespace emtc {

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
    out[j] = {label(specs[jobs[j].first]), jobs[j].second, row.cv_mean_d, row.cv_mean_angle};
  });
  return out;
}

// The double instantiation, compiled once in emtc::fitting (src/fitting/selection.cpp): extern in
// every translation unit that links it, whichever header brought the template in.
#define EMTC_LEARNING_CURVE_INSTANTIATION(EXTERN) \
  EXTERN template std::vector<LearningPoint> learningCurve<double>(const CalibrationTable<double>&, \
                                                                   const std::vector<ModelSpec>&, const FitOptions&, \
                                                                   const SelectionOptions&, int);
#ifdef EMTC_FITTING_COMPILED
EMTC_LEARNING_CURVE_INSTANTIATION(extern)
#endif

}  // namespace emtc
