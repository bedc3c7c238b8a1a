// emtc: fitting a polynomial calibration to a calibration table.
#pragma once

#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "emtc/calibration/calibration.hpp"
#include "emtc/core/calibration_table.hpp"
#include "emtc/core/error.hpp"
#include "emtc/selection/folds.hpp"
#include "emtc/numerics/least_squares.hpp"
#include "emtc/numerics/polynomial_basis.hpp"
#include "emtc/core/parallel.hpp"
#include "emtc/core/rotation.hpp"
#include "emtc/core/statistics.hpp"

namespace emtc {

struct FitOptions {
  int order = 3;                                 ///< total degree r of the polynomials
  RotationMode rotation = RotationMode::RotVec;  ///< orientation model
  /// Euler mode: the seed assumes true orientation (0, 0, 0) at every station; a station whose
  /// true orientation is further than this from identity (radians) is refused.
  double euler_identity_tolerance = 1e-9;
  // (New fields go last, so that FitOptions{order, rotation} keeps working.)
  /// Choose each output's order by leave-one-out cross-validation (PRESS) among 0..max_order.
  bool auto_order = false;
  int max_order = 7;
  /// --order auto only considers orders with at least this many stations per term: on a grid,
  /// leave-one-out cannot see a high-order fit oscillating between the nodes.
  int min_stations_per_term = 2;
  BasisType basis = BasisType::Monomial;  ///< monomials (the seed's) or tensor Legendre polynomials
  /// --order auto's cross-validation: k-fold (k = order_folds) with every held-out station
  /// corrected as the node would (out_of_volume clamp), for tables up to order_kfold_stations;
  /// above, or with order_folds = 0, leave-one-out by PRESS (closed form, no refits; it cannot
  /// clamp, so on a coarse grid it judges orders by how they extrapolate to edge stations).
  int order_folds = 10;
  std::size_t order_kfold_stations = 20000;
  double order_tie_tolerance = 0.02;
  /// Ridge penalty lambda on every coefficient but the constant: minimises
  /// |A c - b|^2 / m + lambda |c|^2 (m stations), by QR of A stacked on sqrt(m lambda) I.
  double ridge = 0;
  /// The calibrated volume is the stations' box and hull grown by this (length unit).
  double volume_margin = 0;
  /// Under `clamp`, corrections outside the volume are capped at the table's largest times
  /// (1 + this).
  double correction_headroom = 0.1;
};

/// Applies `calibration` to every measured pose of `table`.
template <typename Scalar>
std::vector<Pose<Scalar>> correctTable(const Calibration<Scalar>& calibration,
                                       const CalibrationTable<Scalar>& table) {
  std::vector<Pose<Scalar>> out(table.size());
  parallelFor(taskCount(table.size()), [&](std::size_t task) {
    const std::size_t end = std::min(table.size(), (task + 1) * kRowsPerTask);
    for (std::size_t i = task * kRowsPerTask; i < end; ++i) out[i] = calibration.correct(table.stations[i].measured);
  });
  return out;
}

/// Errors of `estimates` against the table's true poses.
template <typename Scalar>
ErrorStatistics tableStatistics(const CalibrationTable<Scalar>& table,
                                const std::vector<Pose<Scalar>>& estimates) {
  return errorStatistics(table.size(), table.hasOrientation(), [&](std::size_t i) {
    return std::pair<const Pose<Scalar>&, const Pose<Scalar>&>(table.stations[i].true_pose, estimates[i]);
  });
}

/// Measured-vs-true statistics of the table (no correction).
template <typename Scalar>
ErrorStatistics uncorrectedStatistics(const CalibrationTable<Scalar>& table) {
  return errorStatistics(table.size(), table.hasOrientation(), [&](std::size_t i) {
    const Station<Scalar>& s = table.stations[i];
    return std::pair<const Pose<Scalar>&, const Pose<Scalar>&>(s.true_pose, s.measured);
  });
}

/// Corrected-vs-true statistics of the table under `calibration`.
template <typename Scalar>
ErrorStatistics correctedStatistics(const Calibration<Scalar>& calibration, const CalibrationTable<Scalar>& table) {
  return errorStatistics(table.size(), table.hasOrientation(), [&](std::size_t i) {
    const Station<Scalar>& s = table.stations[i];
    return std::pair<const Pose<Scalar>&, Pose<Scalar>>(s.true_pose, calibration.correct(s.measured));
  });
}

namespace detail {

/// Refuses a table that no fit in `mode` can use.
template <typename Scalar>
void checkTable(const CalibrationTable<Scalar>& table, RotationMode mode) {
  if (mode != RotationMode::None && !table.hasOrientation()) {
    throw FitError(table.source + ": rotation mode '" + std::string(toString(mode)) +
                   "' needs orientation columns (quaternions or seed angles); use --rotation none");
  }
  if (table.size() == 0) throw FitError(table.source + ": the calibration table has no stations");
}

/// The calibrated volume: bounding box of the measured station positions.
template <typename Scalar>
Eigen::AlignedBox<Scalar, 3> measuredBox(const CalibrationTable<Scalar>& table) {
  Eigen::AlignedBox<Scalar, 3> box;
  for (const auto& s : table.stations) box.extend(s.measured.position);
  return box;
}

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

/// The fitted quantities of one station: true - measured position, and the orientation error
/// (rotation vector of R_true R_meas^T, or the seed's negated measured angles).
template <typename Scalar>
void stationTargets(const CalibrationTable<Scalar>& table, const Station<Scalar>& s, RotationMode mode,
                    const FitOptions& options, Scalar* b) {
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  const Vector3 dp = s.true_pose.position - s.measured.position;
  b[0] = dp.x();
  b[1] = dp.y();
  b[2] = dp.z();
  if (mode == RotationMode::RotVec) {
    // Error rotation on the tracker side: R_true = E R_meas.
    const Vector3 w = logRotation(Eigen::Quaternion<Scalar>(s.true_pose.orientation * s.measured.orientation.conjugate()));
    b[3] = w.x();
    b[4] = w.y();
    b[5] = w.z();
  } else if (mode == RotationMode::Euler) {
    if (double(rotationAngle(s.true_pose.orientation, Eigen::Quaternion<Scalar>::Identity())) >
        options.euler_identity_tolerance) {
      throw FitError(table.source + ":" + std::to_string(s.line) +
                     ": rotation mode 'euler' is the seed's method and needs true orientation (0,0,0) "
                     "at every station; use --rotation rotvec for other true orientations");
    }
    // Seed: fit the angle errors true - measured = -measured angles.
    const Vector3 a = seedAnglesFromRotation(s.measured.orientation);
    b[3] = -a.x();
    b[4] = -a.y();
    b[5] = -a.z();
  }
}

/// The calibrated volume of a table: box and hull of the measured positions, the margin, and the
/// largest corrections its stations ask for (with options.correction_headroom).
template <typename Scalar>
CalibratedVolume<Scalar> calibratedVolume(const CalibrationTable<Scalar>& table, RotationMode mode, const FitOptions& options) {
  CalibratedVolume<Scalar> v;
  v.box = measuredBox(table);
  std::vector<Eigen::Vector3d> points;
  points.reserve(table.size());
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  double max_dp = 0, max_dr = 0;
  Scalar b[6] = {0, 0, 0, 0, 0, 0};
  for (const auto& s : table.stations) {
    points.push_back(s.measured.position.template cast<double>());
    center += points.back();
    stationTargets(table, s, mode, options, b);
    max_dp = std::max(max_dp, std::sqrt(double(b[0] * b[0] + b[1] * b[1] + b[2] * b[2])));
    max_dr = std::max(max_dr, std::sqrt(double(b[3] * b[3] + b[4] * b[4] + b[5] * b[5])));
  }
  v.hull = convexHullPlanes(points);
  v.hull_center = (center / double(std::max<std::size_t>(1, table.size()))).template cast<Scalar>();
  v.margin = options.volume_margin;
  v.max_position_correction = max_dp * (1 + options.correction_headroom);
  v.max_rotation_correction = max_dr * (1 + options.correction_headroom);
  return v;
}

}  // namespace detail

/// Fits position and orientation correction polynomials of options.order to the table.
/// Throws FitError for a table the order cannot be fitted to (too few stations, rank-deficient,
/// orientation asked for but absent, non-identity true orientation in Euler mode).
template <typename Scalar>
Calibration<Scalar> fitCalibration(const CalibrationTable<Scalar>& table, const FitOptions& options = {});

/// Leave-one-out RMS error of each output for a fit of `order`, by the PRESS statistic: residual
/// e_i / (1 - h_i) with leverage h_i = |R^-T phi_i|^2, from one QR fit, no refits. NaN when the
/// order cannot be fitted (too few stations, rank-deficient) or a station has leverage 1.
template <typename Scalar>
std::array<double, 6> leaveOneOutRms(const CalibrationTable<Scalar>& table, int order, RotationMode mode,
                                     const FitOptions& options) {
  std::array<double, 6> out;
  out.fill(std::numeric_limits<double>::quiet_NaN());
  const MonomialBasis basis(order, options.basis);
  const int n = basis.size(), k = mode == RotationMode::None ? 3 : 6;
  if (long(table.size()) <= n) return out;
  const Eigen::AlignedBox<Scalar, 3> box = detail::measuredBox(table);
  const auto normalization = BoxNormalization<Scalar>::fromBox(box.min(), box.max());
  StreamingLeastSquares<Scalar> ls(n, k);
  BasisVector<Scalar> phi(n);
  Scalar b[6];
  for (const auto& s : table.stations) {
    basis.evaluate(normalization.normalise(s.measured.position), phi.data());
    detail::stationTargets(table, s, mode, options, b);
    ls.addRow(phi.data(), b);
  }
  detail::addRidgeRows(ls, n, long(table.size()), options.ridge);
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
    detail::stationTargets(table, s, mode, options, b);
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

template <typename Scalar>
Calibration<Scalar> fitFixedOrder(const CalibrationTable<Scalar>& table, const FitOptions& options);

/// k-fold cross-validated RMS error of each output for a fit of `order`: each held-out
/// station's six errors predicted by the fit without its fold under out_of_volume clamp. NaN
/// when a fold cannot be fitted.
template <typename Scalar>
std::array<double, 6> kFoldRms(const CalibrationTable<Scalar>& table, int order, RotationMode mode, const FitOptions& options) {
  std::array<double, 6> out;
  out.fill(std::numeric_limits<double>::quiet_NaN());
  const int k = std::max(2, std::min<int>(options.order_folds, int(table.size())));
  FitOptions fixed = options;
  fixed.auto_order = false;
  fixed.order = order;
  std::array<double, 6> sum{};
  Scalar b[6];
  const bool fitted = forEachHeldOut(
      table, k, 1,
      [&](const CalibrationTable<Scalar>& train) {
        if (long(train.size()) <= long(termCount(order))) throw FitError("fold too small for order " + std::to_string(order));
        return fitFixedOrder(train, fixed);
      },
      [&](const Calibration<Scalar>& cal, std::size_t i) {
        Eigen::Matrix<Scalar, 6, 1> e;
        cal.errorFor(table.stations[i].measured.position, OutOfVolume::Clamp, &e);
        detail::stationTargets(table, table.stations[i], mode, options, b);
        for (int c = 0; c < 6; ++c) sum[std::size_t(c)] += double((b[c] - e[c]) * (b[c] - e[c]));
      });
  if (!fitted) return out;
  const int outputs = mode == RotationMode::None ? 3 : 6;
  for (int c = 0; c < outputs; ++c) out[std::size_t(c)] = std::sqrt(sum[std::size_t(c)] / double(table.size()));
  return out;
}

/// Fits all outputs at options.order (options.auto_order is ignored; see fitCalibration).
template <typename Scalar>
Calibration<Scalar> fitFixedOrder(const CalibrationTable<Scalar>& table, const FitOptions& options) {
  const MonomialBasis basis(options.order, options.basis);
  const RotationMode mode = options.rotation;
  const std::string model = "a polynomial of order " + std::to_string(options.order);
  detail::checkTable(table, mode);

  const Eigen::AlignedBox<Scalar, 3> box = detail::measuredBox(table);
  const auto normalization = BoxNormalization<Scalar>::fromBox(box.min(), box.max());

  const int n = basis.size();
  const int k = mode == RotationMode::None ? 3 : 6;
  // Each chunk of stations has its own accumulator; merged in chunk order, so the result is the
  // same on any number of cores.
  const std::size_t tasks = taskCount(table.size());
  std::vector<StreamingLeastSquares<Scalar>> parts(tasks, StreamingLeastSquares<Scalar>(n, k));
  parallelFor(tasks, [&](std::size_t task) {
    BasisVector<Scalar> phi(n);
    Scalar b[6];
    const std::size_t end = std::min(table.size(), (task + 1) * kRowsPerTask);
    for (std::size_t i = task * kRowsPerTask; i < end; ++i) {
      const Station<Scalar>& s = table.stations[i];
      basis.evaluate(normalization.normalise(s.measured.position), phi.data());
      detail::stationTargets(table, s, mode, options, b);
      parts[task].addRow(phi.data(), b);
    }
  });
  StreamingLeastSquares<Scalar>& ls = parts[0];
  for (std::size_t t = 1; t < tasks; ++t) ls.merge(parts[t]);
  detail::addRidgeRows(ls, n, long(table.size()), options.ridge);

  FitSummary summary;
  summary.ridge = options.ridge;
  const auto solution = ls.solve(&summary.design, model);
  summary.design.rows = long(table.size());  // not the ridge rows
  typename Calibration<Scalar>::Coefficients c = Calibration<Scalar>::Coefficients::Zero(n, 6);
  c.leftCols(k) = solution;
  Calibration<Scalar> cal(options.order, mode, table.length_unit, normalization, c, options.basis);
  cal.setVolume(detail::calibratedVolume(table, mode, options));
  summary.residuals_before = uncorrectedStatistics(table);
  summary.residuals_after = correctedStatistics(cal, table);
  cal.setFitSummary(summary);
  return cal;
}

template <typename Scalar>
Calibration<Scalar> fitCalibration(const CalibrationTable<Scalar>& table, const FitOptions& options) {
  if (!options.auto_order) return fitFixedOrder(table, options);
  const RotationMode mode = options.rotation;
  detail::checkTable(table, mode);
  const int k = mode == RotationMode::None ? 3 : 6;
  FitSummary cv;
  for (int order = 0; order <= std::min(options.max_order, kMaxOrder); ++order) {
    std::array<double, 6> none;
    none.fill(std::numeric_limits<double>::quiet_NaN());
    const bool enough = long(table.size()) >= long(options.min_stations_per_term) * termCount(order);
    const bool kfold = options.order_folds >= 2 && table.size() <= options.order_kfold_stations;
    cv.order_cv = kfold ? std::to_string(options.order_folds) + "-fold" : "press";
    cv.loo_rms.push_back(!enough ? none : kfold ? kFoldRms(table, order, mode, options) : leaveOneOutRms(table, order, mode, options));
  }
  cv.output_orders.assign(6, 0);
  int top = 0;
  for (int c = 0; c < k; ++c) {
    double best = std::numeric_limits<double>::infinity();
    for (int order = 0; order < int(cv.loo_rms.size()); ++order) {
      const double v = cv.loo_rms[std::size_t(order)][std::size_t(c)];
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
      if (cv.loo_rms[std::size_t(order)][std::size_t(c)] <= best * (1 + options.order_tie_tolerance)) {
        cv.output_orders[std::size_t(c)] = order;
        break;
      }
    }
    top = std::max(top, cv.output_orders[std::size_t(c)]);
  }
  // One fit per order in use; output c takes the first termCount(order_c) coefficients of its own
  // order's fit (the graded basis of a lower order is a prefix of the higher one's).
  FitOptions fixed = options;
  fixed.auto_order = false;
  fixed.order = top;
  Calibration<Scalar> result = fitFixedOrder(table, fixed);
  typename Calibration<Scalar>::Coefficients c = result.coefficients();
  for (int order = 0; order < top; ++order) {
    bool used = false;
    for (int o = 0; o < k; ++o) used |= cv.output_orders[std::size_t(o)] == order;
    if (!used) continue;
    fixed.order = order;
    const Calibration<Scalar> lower = fitFixedOrder(table, fixed);
    for (int o = 0; o < k; ++o) {
      if (cv.output_orders[std::size_t(o)] != order) continue;
      c.col(o).setZero();
      c.col(o).head(termCount(order)) = lower.coefficients().col(o);
    }
  }
  Calibration<Scalar> cal(top, mode, table.length_unit, result.normalization(), c, options.basis);
  cal.setVolume(result.volume());
  FitSummary summary = result.fitSummary();
  summary.residuals_after = correctedStatistics(cal, table);
  summary.output_orders = cv.output_orders;
  summary.output_orders.resize(std::size_t(k));
  summary.loo_rms = cv.loo_rms;
  summary.order_cv = cv.order_cv;
  cal.setFitSummary(summary);
  return cal;
}

}  // namespace emtc
