// emtc: fitting the paper's correction polynomials (and ridge) to a calibration table, with
// each output's order chosen by cross-validation on request (--order auto).
#pragma once

#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "emtc/models/common.hpp"
#include "emtc/selection/folds.hpp"

namespace emtc {

/// The polynomial model: the paper's (ridge = 0) or ridge regression, at one order for all
/// outputs or each output at its own cross-validated order.
struct PolynomialSpec {
  int order = 3;                          ///< total degree r of the polynomials
  bool auto_order = false;                ///< choose each output's order in 0..max_order (see below)
  BasisType basis = BasisType::Monomial;  ///< monomials (the paper's) or tensor Legendre polynomials
  /// Ridge penalty lambda on every coefficient but the constant: minimises
  /// |A c - b|^2 / m + lambda |c|^2 (m stations), by QR of A stacked on sqrt(m lambda) I.
  double ridge = 0;
  // --order auto:
  int max_order = 7;
  /// Only orders with at least this many stations per term: on a grid, cross-validation cannot
  /// see a high-order fit oscillating between the nodes.
  int min_stations_per_term = 2;
  /// k-fold (k = order_folds) with every held-out station corrected as the node would (clamp),
  /// for tables up to order_kfold_stations; above, or with order_folds = 0, leave-one-out by
  /// PRESS (closed form, no refits; it cannot clamp, so on a coarse grid it judges orders by how
  /// they extrapolate to edge stations).
  int order_folds = 10;
  std::size_t order_kfold_stations = 20000;
  /// An order within this fraction of the best cross-validated error is a tie; the lowest wins.
  double order_tie_tolerance = 0.02;

  /// e.g. "polynomial order 3", "polynomial auto", "ridge order 6 lambda 1e-05 legendre".
  std::string label() const {
    std::ostringstream s;
    s.precision(3);
    if (auto_order) s << "polynomial auto";
    else if (ridge > 0) s << "ridge order " << order << " lambda " << ridge;
    else s << "polynomial order " << order;
    if (basis == BasisType::Legendre) s << " legendre";
    return s.str();
  }
  std::string family() const { return ridge > 0 ? "ridge" : auto_order ? "auto" : "polynomial"; }
};

namespace polynomial_detail {

/// Appends the ridge rows sqrt(m lambda) e_j (j >= 1: the constant term is not penalised).
template <typename Scalar>
void addRidgeRows(StreamingLeastSquares<Scalar>& ls, int n, long m, double lambda) {
  if (!(lambda > 0)) return;
  const Scalar w = Scalar(std::sqrt(double(m) * lambda));
  std::vector<Scalar> phi(std::size_t(n), Scalar(0));
  const Scalar zero[6] = {0, 0, 0, 0, 0, 0};
  for (int j = 1; j < n; ++j) {
    phi[std::size_t(j)] = w;
    ls.addRow(phi.data(), zero);
    phi[std::size_t(j)] = 0;
  }
}

/// The least-squares state of `table`'s stations on `basis` (plus the ridge rows): each chunk of
/// stations has its own accumulator, merged in chunk order, so the result is the same on any
/// number of cores.
template <typename Scalar>
StreamingLeastSquares<Scalar> accumulate(const CalibrationTable<Scalar>& table, const PolynomialBasis& basis,
                                         const BoxNormalization<Scalar>& normalization, double ridge, const FitOptions& options) {
  const RotationMode mode = options.rotation;
  const int n = basis.size();
  const int k = mode == RotationMode::None ? 3 : 6;
  const std::size_t tasks = taskCount(table.size());
  std::vector<StreamingLeastSquares<Scalar>> parts;
  for (std::size_t task = 0; task < tasks; ++task) {
    // A block as tall as the chunk and its ridge rows (at most 1024): one reduction, as before, on
    // a state no larger than the rows need.
    const std::size_t rows = std::min(table.size(), (task + 1) * kRowsPerTask) - task * kRowsPerTask + std::size_t(n);
    parts.emplace_back(n, k, int(std::min<std::size_t>(1024, rows)));
  }
  parallelFor(tasks, [&](std::size_t task) {
    BasisVector<Scalar> phi(n);
    Scalar b[6];
    const std::size_t end = std::min(table.size(), (task + 1) * kRowsPerTask);
    for (std::size_t i = task * kRowsPerTask; i < end; ++i) {
      const Station<Scalar>& s = table.stations[i];
      basis.evaluate(normalization.normalise(s.measured.position), phi.data());
      stationTargets(table, s, mode, options, b);
      parts[task].addRow(phi.data(), b);
    }
  });
  StreamingLeastSquares<Scalar> ls = std::move(parts[0]);
  for (std::size_t t = 1; t < tasks; ++t) ls.merge(parts[t]);
  addRidgeRows(ls, n, long(table.size()), ridge);
  return ls;
}

/// "a polynomial of order N", as fit errors name it.
inline std::string modelName(int order) { return "a polynomial of order " + std::to_string(order); }

}  // namespace polynomial_detail

namespace polynomial_detail {

/// The fit of all outputs at spec.order from `ls`, the least-squares state of `table` on that
/// order's basis (or a higher one's: its leading block) under `normalization`.
template <typename Scalar>
FitResult<Scalar> fixedOrderFit(const CalibrationTable<Scalar>& table, const PolynomialSpec& spec,
                                const BoxNormalization<Scalar>& normalization, StreamingLeastSquares<Scalar>& ls,
                                const FitOptions& options) {
  const RotationMode mode = options.rotation;
  const int n = termCount(spec.order);
  const int k = mode == RotationMode::None ? 3 : 6;
  FitReport report;
  report.ridge = spec.ridge;
  const auto solution = ls.solveLeading(n, options.full_report ? &report.design : nullptr, modelName(spec.order));
  report.design.rows = long(table.size());  // not the ridge rows
  report.design.terms = n;
  CalibrationParts<Scalar> cal;
  cal.order = spec.order;
  cal.basis = spec.basis;
  cal.rotation = mode;
  cal.length_unit = table.length_unit;
  cal.normalization = normalization;
  cal.coefficients = Calibration<Scalar>::Coefficients::Zero(n, 6);
  cal.coefficients.leftCols(k) = solution;
  cal.volume = calibratedVolume(table, mode, options);
  FitResult<Scalar> out{Calibration<Scalar>(std::move(cal)), std::move(report)};
  addTrainingResiduals(out.report, out.calibration, table, options);
  out.report.settings = spec.label();
  return out;
}

}  // namespace polynomial_detail

/// Fits all outputs at spec.order (spec.auto_order is ignored; see fitPolynomial). Throws
/// FitError for a table the order cannot be fitted to (too few stations, rank-deficient,
/// orientation asked for but absent, non-identity true orientation in Euler mode).
template <typename Scalar>
FitResult<Scalar> fitFixedOrder(const CalibrationTable<Scalar>& table, const PolynomialSpec& spec, const FitOptions& options) {
  checkTable(table, options.rotation);
  const BoxNormalization<Scalar> normalization = boxNormalization(table);
  StreamingLeastSquares<Scalar> ls =
      polynomial_detail::accumulate(table, PolynomialBasis(spec.order, spec.basis), normalization, spec.ridge, options);
  return polynomial_detail::fixedOrderFit(table, spec, normalization, ls, options);
}

/// Leave-one-out RMS error of each output for a fit of `order`, by the PRESS statistic: residual
/// e_i / (1 - h_i) with leverage h_i = |R^-T phi_i|^2, from one QR fit, no refits. NaN when the
/// order cannot be fitted (too few stations, rank-deficient) or a station has leverage 1.
template <typename Scalar>
std::array<double, 6> leaveOneOutRms(const CalibrationTable<Scalar>& table, int order, const PolynomialSpec& spec,
                                     const FitOptions& options) {
  std::array<double, 6> out;
  out.fill(std::numeric_limits<double>::quiet_NaN());
  const RotationMode mode = options.rotation;
  const PolynomialBasis basis(order, spec.basis);
  const int n = basis.size(), k = mode == RotationMode::None ? 3 : 6;
  if (long(table.size()) <= n) return out;
  const BoxNormalization<Scalar> normalization = boxNormalization(table);
  StreamingLeastSquares<Scalar> ls(n, k);
  BasisVector<Scalar> phi(n);
  Scalar b[6];
  for (const auto& s : table.stations) {
    basis.evaluate(normalization.normalise(s.measured.position), phi.data());
    stationTargets(table, s, mode, options, b);
    ls.addRow(phi.data(), b);
  }
  polynomial_detail::addRidgeRows(ls, n, long(table.size()), spec.ridge);
  typename StreamingLeastSquares<Scalar>::Matrix coef;
  try {
    coef = ls.solve(nullptr, "order " + std::to_string(order));
  } catch (const FitError&) {
    return out;
  }
  const auto r = ls.triangularFactor();
  std::array<double, 6> press{};
  for (const auto& s : table.stations) {
    basis.evaluate(normalization.normalise(s.measured.position), phi.data());
    stationTargets(table, s, mode, options, b);
    const Eigen::Matrix<Scalar, Eigen::Dynamic, 1> z =
        r.transpose().template triangularView<Eigen::Lower>().solve(phi.head(n).template cast<Scalar>().eval());
    const double h = double(z.squaredNorm());
    if (!(h < 1 - 1e-12)) return out;
    for (int c = 0; c < k; ++c) {
      const double e = double(b[c] - phi.head(n).dot(coef.col(c)));
      press[std::size_t(c)] += (e / (1 - h)) * (e / (1 - h));
    }
  }
  for (int c = 0; c < k; ++c) out[std::size_t(c)] = std::sqrt(press[std::size_t(c)] / double(table.size()));
  return out;
}

/// k-fold cross-validated RMS error of each output at each order 0..wanted.size()-1 (rows; NaN
/// rows for the orders not wanted): each held-out station's six errors predicted, under
/// out_of_volume clamp, by the fit of that order without its fold. One QR per fold at its highest
/// order gives every lower order's fit too (the graded basis of a lower order is a prefix of the
/// higher one's, and so is its triangular factor), on one calibrated volume per fold. An order is
/// NaN when a fold cannot be fitted at it.
template <typename Scalar>
std::vector<std::array<double, 6>> kFoldRmsByOrder(const CalibrationTable<Scalar>& table, const std::vector<char>& wanted,
                                                   const PolynomialSpec& spec, const FitOptions& options) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const int orders = int(wanted.size());
  const RotationMode mode = options.rotation;
  const int outputs = mode == RotationMode::None ? 3 : 6;
  const int k = std::max(2, std::min<int>(spec.order_folds, int(table.size())));
  const std::vector<int> fold = foldAssignment(table.size(), k, 1);
  std::vector<std::array<double, 6>> sum(std::size_t(orders), std::array<double, 6>{});
  std::vector<char> failed(std::size_t(orders), 0);
  for (int o = 0; o < orders; ++o) failed[std::size_t(o)] = !wanted[std::size_t(o)];
  Scalar b[6];
  for (const int f : nonEmptyFolds(fold)) {
    const CalibrationTable<Scalar> train = stationsOutsideFold(table, fold, f);
    int top = -1;
    for (int o = 0; o < orders; ++o) {
      if (failed[std::size_t(o)]) continue;
      if (long(train.size()) <= long(termCount(o))) failed[std::size_t(o)] = 1;  // the fold is too small for it
      else top = o;
    }
    if (top < 0) break;
    try {
      checkTable(train, mode);
      const BoxNormalization<Scalar> normalization = boxNormalization(train);
      StreamingLeastSquares<Scalar> ls =
          polynomial_detail::accumulate(train, PolynomialBasis(top, spec.basis), normalization, spec.ridge, options);
      CalibrationParts<Scalar> parts;
      parts.basis = spec.basis;
      parts.rotation = mode;
      parts.length_unit = train.length_unit;
      parts.normalization = normalization;
      parts.volume = calibratedVolume(train, mode, options);
      bool full_rank = false;  // once an order passes the rank test, every lower one does
      for (int o = top; o >= 0; --o) {
        if (failed[std::size_t(o)]) continue;
        try {
          const auto solution = ls.solveLeading(termCount(o), nullptr, polynomial_detail::modelName(o), full_rank);
          full_rank = true;
          parts.order = o;
          parts.coefficients = Calibration<Scalar>::Coefficients::Zero(termCount(o), 6);
          parts.coefficients.leftCols(outputs) = solution;
          const Calibration<Scalar> cal(parts);
          for (std::size_t i = 0; i < table.size(); ++i) {
            if (fold[i] != f) continue;
            const Eigen::Matrix<Scalar, 6, 1> e = cal.errorFor(table.stations[i].measured.position, OutOfVolume::Clamp).e;
            stationTargets(table, table.stations[i], mode, options, b);
            for (int c = 0; c < 6; ++c) sum[std::size_t(o)][std::size_t(c)] += double((b[c] - e[c]) * (b[c] - e[c]));
          }
        } catch (const FitError&) {
          failed[std::size_t(o)] = 1;
        }
      }
    } catch (const FitError&) {
      failed.assign(failed.size(), 1);
    }
  }
  std::vector<std::array<double, 6>> out(static_cast<std::size_t>(orders));
  for (int o = 0; o < orders; ++o) {
    out[std::size_t(o)].fill(nan);
    if (failed[std::size_t(o)]) continue;
    for (int c = 0; c < outputs; ++c) out[std::size_t(o)][std::size_t(c)] = std::sqrt(sum[std::size_t(o)][std::size_t(c)] / double(table.size()));
  }
  return out;
}

/// Fits the polynomial model of `spec`: all outputs at spec.order, or (spec.auto_order) each
/// output at the order in 0..max_order with the lowest cross-validated error (ties to the lower).
template <typename Scalar>
FitResult<Scalar> fitPolynomial(const CalibrationTable<Scalar>& table, const PolynomialSpec& spec, const FitOptions& options = {}) {
  if (!spec.auto_order) return fitFixedOrder(table, spec, options);
  const RotationMode mode = options.rotation;
  checkTable(table, mode);
  const int k = mode == RotationMode::None ? 3 : 6;
  FitReport cv;
  const int highest = std::min(spec.max_order, kMaxOrder);
  const bool kfold = spec.order_folds >= 2 && table.size() <= spec.order_kfold_stations;
  cv.order_cv = kfold ? std::to_string(spec.order_folds) + "-fold" : "press";
  std::vector<char> enough;
  for (int order = 0; order <= highest; ++order)
    enough.push_back(long(table.size()) >= long(spec.min_stations_per_term) * termCount(order));
  if (kfold) {
    cv.cv_rms = kFoldRmsByOrder(table, enough, spec, options);
  } else {
    for (int order = 0; order <= highest; ++order) {
      std::array<double, 6> none;
      none.fill(std::numeric_limits<double>::quiet_NaN());
      cv.cv_rms.push_back(enough[std::size_t(order)] ? leaveOneOutRms(table, order, spec, options) : none);
    }
  }
  cv.output_orders.assign(6, 0);
  int top = 0;
  for (int c = 0; c < k; ++c) {
    double best = std::numeric_limits<double>::infinity();
    for (int order = 0; order < int(cv.cv_rms.size()); ++order) {
      const double v = cv.cv_rms[std::size_t(order)][std::size_t(c)];
      if (v < best) {  // NaN never wins
        best = v;
        cv.output_orders[std::size_t(c)] = order;
      }
    }
    if (!std::isfinite(best)) throw FitError(table.source + ": no polynomial order can be cross-validated on " + std::to_string(table.size()) + " stations");
    // Parsimony: an order within order_tie_tolerance of the best is a tie, and the lowest tied
    // order wins (the cross-validation of grid stations cannot see a high order oscillate
    // between the nodes, and differences of a percent or two are within its noise).
    for (int order = 0; order < cv.output_orders[std::size_t(c)]; ++order) {
      if (cv.cv_rms[std::size_t(order)][std::size_t(c)] <= best * (1 + spec.order_tie_tolerance)) {
        cv.output_orders[std::size_t(c)] = order;
        break;
      }
    }
    top = std::max(top, cv.output_orders[std::size_t(c)]);
  }
  // One QR at the highest order in use; output c takes the first termCount(order_c) coefficients
  // of its own order's fit, solved from that factor's leading block (the graded basis of a lower
  // order is a prefix of the higher one's).
  PolynomialSpec fixed = spec;
  fixed.auto_order = false;
  fixed.order = top;
  const BoxNormalization<Scalar> normalization = boxNormalization(table);
  StreamingLeastSquares<Scalar> ls = polynomial_detail::accumulate(table, PolynomialBasis(top, spec.basis), normalization, spec.ridge, options);
  FitResult<Scalar> result = polynomial_detail::fixedOrderFit(table, fixed, normalization, ls, options);
  CalibrationParts<Scalar> parts = result.calibration.parts();
  for (int order = 0; order < top; ++order) {
    bool used = false;
    for (int o = 0; o < k; ++o) used |= cv.output_orders[std::size_t(o)] == order;
    if (!used) continue;
    // The top order's fit passed the rank test, so every lower one does.
    const auto lower = ls.solveLeading(termCount(order), nullptr, polynomial_detail::modelName(order), true);
    for (int o = 0; o < k; ++o) {
      if (cv.output_orders[std::size_t(o)] != order) continue;
      parts.coefficients.col(o).setZero();
      parts.coefficients.col(o).head(termCount(order)) = lower.col(o);
    }
  }
  FitResult<Scalar> out{Calibration<Scalar>(std::move(parts)), std::move(result.report)};
  if (options.full_report) out.report.residuals_after = correctedStatistics(out.calibration, table);
  out.report.output_orders = cv.output_orders;
  out.report.output_orders.resize(std::size_t(k));
  out.report.cv_rms = cv.cv_rms;
  out.report.order_cv = cv.order_cv;
  out.report.settings = spec.label();
  return out;
}

// The double instantiation, compiled once in emtc::fitting (src/fitting/local_models.cpp): extern in
// every translation unit that links it, whichever header brought the template in.
#define EMTC_FIT_POLYNOMIAL_INSTANTIATION(EXTERN) \
  EXTERN template FitResult<double> fitPolynomial<double>(const CalibrationTable<double>&, const PolynomialSpec&, \
                                                          const FitOptions&);
#ifdef EMTC_FITTING_COMPILED
EMTC_FIT_POLYNOMIAL_INSTANTIATION(extern)
#endif

}  // namespace emtc
