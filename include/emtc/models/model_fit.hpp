// emtc: fitting every model behind the Calibration interface: the seed's polynomial (and
// ridge), the trilinear grid, Bryson's look-up and polyharmonic RBFs. All fit the same six
// station errors (fitter.hpp's stationTargets) on coordinates normalised to the calibration box.
#pragma once

#include <Eigen/Dense>
#include <Eigen/OrderingMethods>
#include <Eigen/SparseCore>
#include <Eigen/SparseQR>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "emtc/calibration/calibration.hpp"
#include "emtc/models/polynomial/fit.hpp"

namespace emtc {

/// A model and its settings (the ones not used by `type` are ignored).
struct ModelSpec {
  ModelType type = ModelType::Polynomial;
  // Polynomial: order (or per-output auto order), basis, ridge penalty.
  int order = 3;
  bool auto_order = false;
  BasisType basis = BasisType::Monomial;
  double ridge = 0;
  // Grid: nodes per axis over the calibration box, second-difference smoothing.
  int grid_nodes = 6;
  double grid_smoothing = 0.1;
  // Look-up: weight function and radius (normalised units: the box is [-1, 1]^3).
  LookupWeight lookup_weight = LookupWeight::Bump;
  double lookup_radius = 0.5;
  // RBF: kernel and smoothing (relative to the mean kernel value; 0 interpolates).
  RbfKernel rbf_kernel = RbfKernel::Cubic;
  double rbf_smoothing = 0;

  /// The family a learning curve or a comparison row groups it in: polynomial, auto, ridge,
  /// grid, lookup, rbf or physics.
  std::string family() const {
    if (type != ModelType::Polynomial) return std::string(toString(type));
    return ridge > 0 ? "ridge" : auto_order ? "auto" : "polynomial";
  }

  /// e.g. "polynomial order 3", "ridge order 6 lambda 1e-05", "rbf r3 smoothing 0.001".
  std::string label() const {
    std::ostringstream s;
    s.precision(3);
    switch (type) {
      case ModelType::Polynomial:
        if (auto_order) s << "polynomial auto";
        else if (ridge > 0) s << "ridge order " << order << " lambda " << ridge;
        else s << "polynomial order " << order;
        if (basis == BasisType::Legendre) s << " legendre";
        break;
      case ModelType::Grid: s << "grid " << grid_nodes << "^3 smoothing " << grid_smoothing; break;
      case ModelType::Lookup: s << "lookup " << toString(lookup_weight) << " radius " << lookup_radius; break;
      case ModelType::Rbf: s << "rbf " << toString(rbf_kernel) << " smoothing " << rbf_smoothing; break;
      case ModelType::Physics: s << "physics"; break;
    }
    return s.str();
  }
};

namespace detail {

/// The stations as the scattered-data fits use them: normalised measured positions and errors.
template <typename Scalar>
struct ScatteredData {
  BoxNormalization<Scalar> normalization;
  Eigen::Matrix<Scalar, Eigen::Dynamic, 3, Eigen::RowMajor> u;
  Eigen::Matrix<Scalar, Eigen::Dynamic, 6, Eigen::RowMajor> b;
};

template <typename Scalar>
ScatteredData<Scalar> scatteredData(const CalibrationTable<Scalar>& table, RotationMode mode, const FitOptions& options) {
  ScatteredData<Scalar> d;
  const Eigen::AlignedBox<Scalar, 3> box = measuredBox(table);
  d.normalization = BoxNormalization<Scalar>::fromBox(box.min(), box.max());
  const long m = long(table.size());
  d.u.resize(m, 3);
  d.b.setZero(m, 6);
  for (long i = 0; i < m; ++i) {
    const Station<Scalar>& s = table.stations[std::size_t(i)];
    d.u.row(i) = d.normalization.normalise(s.measured.position).transpose();
    stationTargets(table, s, mode, options, d.b.row(i).data());
  }
  return d;
}

/// Calibration with a zero polynomial of `order` and the table's volume, ready for a field.
template <typename Scalar>
Calibration<Scalar> emptyCalibration(const CalibrationTable<Scalar>& table, const ScatteredData<Scalar>& d, int order,
                                     RotationMode mode, const FitOptions& options,
                                     const typename Calibration<Scalar>::Coefficients* c = nullptr) {
  const MonomialBasis basis(order, options.basis);
  Calibration<Scalar> cal(order, mode, table.length_unit, d.normalization,
                          c ? *c : Calibration<Scalar>::Coefficients::Zero(basis.size(), 6), options.basis);
  cal.setVolume(calibratedVolume(table, mode, options));
  return cal;
}

template <typename Scalar>
void finishSummary(Calibration<Scalar>& cal, const CalibrationTable<Scalar>& table, FitSummary summary, const std::string& settings) {
  summary.residuals_before = uncorrectedStatistics(table);
  summary.residuals_after = correctedStatistics(cal, table);
  summary.settings = settings;
  cal.setFitSummary(summary);
}

}  // namespace detail

/// Trilinear grid: node values fitted to the stations by sparse least squares (Eigen's SparseQR,
/// never the normal equations) with a second-difference smoothing penalty, so cells without a
/// station are filled smoothly.
template <typename Scalar>
Calibration<Scalar> fitGrid(const CalibrationTable<Scalar>& table, const ModelSpec& spec, const FitOptions& options) {
  const RotationMode mode = options.rotation;
  detail::checkTable(table, mode);
  if (spec.grid_nodes < 2 || spec.grid_nodes > 64) throw FitError("grid: nodes per axis must be 2..64");
  const auto d = detail::scatteredData(table, mode, options);
  const std::array<int, 3> nodes{{spec.grid_nodes, spec.grid_nodes, spec.grid_nodes}};
  GridField<Scalar> shape(nodes, GridField<Scalar>::Values::Zero(long(GridField<Scalar>::nodeCount(nodes)), 6));
  const long m = d.u.rows(), g = long(GridField<Scalar>::nodeCount(nodes));
  std::vector<Eigen::Triplet<Scalar>> t;
  t.reserve(std::size_t(8 * m + 9 * g));
  int node[8];
  Scalar w[8];
  for (long i = 0; i < m; ++i) {
    shape.stencil(d.u.row(i).transpose(), node, w);
    for (int c = 0; c < 8; ++c) t.emplace_back(int(i), node[c], w[c]);
  }
  long row = m;
  const Scalar sw = Scalar(std::sqrt(std::max(0.0, spec.grid_smoothing) * double(m) / double(g)));
  const int n = spec.grid_nodes;
  if (sw > 0) {
    for (int k = 0; k < n; ++k)
      for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
          const int at[3] = {i, j, k};
          for (int a = 0; a < 3; ++a) {
            if (at[a] == 0 || at[a] == n - 1) continue;
            int lo[3] = {i, j, k}, hi[3] = {i, j, k};
            --lo[a];
            ++hi[a];
            t.emplace_back(int(row), shape.index(lo[0], lo[1], lo[2]), sw);
            t.emplace_back(int(row), shape.index(i, j, k), Scalar(-2) * sw);
            t.emplace_back(int(row), shape.index(hi[0], hi[1], hi[2]), sw);
            ++row;
          }
        }
  }
  Eigen::SparseMatrix<Scalar> a(row, g);
  a.setFromTriplets(t.begin(), t.end());
  a.makeCompressed();
  Eigen::Matrix<Scalar, Eigen::Dynamic, 6> rhs = Eigen::Matrix<Scalar, Eigen::Dynamic, 6>::Zero(row, 6);
  rhs.topRows(m) = d.b;
  Eigen::SparseQR<Eigen::SparseMatrix<Scalar>, Eigen::COLAMDOrdering<int>> qr(a);
  if (qr.info() != Eigen::Success) throw FitError("grid " + std::to_string(n) + "^3: the sparse QR failed");
  FitSummary summary;
  summary.design.rows = m;
  summary.design.terms = int(g);
  summary.design.rank = int(qr.rank());
  summary.design.condition = std::numeric_limits<double>::quiet_NaN();  // not estimated for sparse fits
  if (qr.rank() < g) {
    throw FitError("grid " + std::to_string(n) + "^3 has " + std::to_string(g) + " nodes; these " + std::to_string(m) +
                   " stations and the smoothing determine only " + std::to_string(qr.rank()) +
                   " (use fewer nodes or more smoothing)");
  }
  typename GridField<Scalar>::Values values = qr.solve(rhs);
  Calibration<Scalar> cal = detail::emptyCalibration(table, d, 0, mode, options);
  cal.setField(ModelType::Grid, GridField<Scalar>(nodes, values));
  detail::finishSummary(cal, table, summary, spec.label());
  return cal;
}

/// Bryson's weighted look-up over the stations.
template <typename Scalar>
Calibration<Scalar> fitLookup(const CalibrationTable<Scalar>& table, const ModelSpec& spec, const FitOptions& options) {
  const RotationMode mode = options.rotation;
  detail::checkTable(table, mode);
  const auto d = detail::scatteredData(table, mode, options);
  Calibration<Scalar> cal = detail::emptyCalibration(table, d, 0, mode, options);
  cal.setField(ModelType::Lookup, LookupField<Scalar>(d.u, d.b, spec.lookup_weight, Scalar(spec.lookup_radius)));
  FitSummary summary;
  summary.design.rows = d.u.rows();
  summary.design.terms = int(d.u.rows());
  summary.design.rank = int(d.u.rows());
  summary.design.condition = std::numeric_limits<double>::quiet_NaN();
  detail::finishSummary(cal, table, summary, spec.label());
  return cal;
}

/// Polyharmonic RBF with a linear polynomial tail: solves
///   [Phi + s lambda I   P] [w]   [b]
///   [P^T                0] [c] = [0]
/// (s: mean kernel value, so lambda is relative; lambda = 0 interpolates the stations).
template <typename Scalar>
Calibration<Scalar> fitRbf(const CalibrationTable<Scalar>& table, const ModelSpec& spec, const FitOptions& options) {
  const RotationMode mode = options.rotation;
  detail::checkTable(table, mode);
  const auto d = detail::scatteredData(table, mode, options);
  const long m = d.u.rows();
  const MonomialBasis tail(1, options.basis);
  const int p = tail.size();
  using Matrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic>;
  Matrix pm(m, p);
  for (long i = 0; i < m; ++i) {
    Scalar phi[kMaxTerms];
    tail.evaluate(d.u.row(i).transpose().eval(), phi);
    for (int j = 0; j < p; ++j) pm(i, j) = double(phi[j]);
  }
  // The tail must be determined: stations in a plane leave the linear term free.
  Eigen::ColPivHouseholderQR<Matrix> tail_qr(pm);
  if (m <= p || tail_qr.rank() < p) {
    throw FitError("rbf needs at least " + std::to_string(p + 1) + " stations spread in all three dimensions; the " +
                   std::to_string(m) + " stations give its linear tail rank " + std::to_string(tail_qr.rank()) + " of " +
                   std::to_string(p));
  }
  Matrix a = Matrix::Zero(m + p, m + p);
  double mean_phi = 0;
  for (long i = 0; i < m; ++i)
    for (long j = 0; j < m; ++j) {
      a(i, j) = double(RbfField<Scalar>::phi(spec.rbf_kernel, (d.u.row(i) - d.u.row(j)).norm()));
      mean_phi += std::abs(a(i, j));
    }
  mean_phi /= double(m * m);
  a.topLeftCorner(m, m).diagonal().array() += std::max(0.0, spec.rbf_smoothing) * mean_phi;
  a.topRightCorner(m, p) = pm;
  a.bottomLeftCorner(p, m) = pm.transpose();
  Matrix rhs = Matrix::Zero(m + p, 6);
  rhs.topRows(m) = d.b.template cast<double>();
  // The saddle-point system is symmetric indefinite and non-singular for distinct stations
  // with a determined tail (polyharmonic kernels are conditionally positive definite).
  Eigen::PartialPivLU<Matrix> lu(a);
  const Matrix x = lu.solve(rhs);
  FitSummary summary;
  summary.design.rows = m;
  summary.design.terms = int(m + p);
  const double rcond = lu.rcond();
  summary.design.condition = rcond > 0 ? 1 / rcond : std::numeric_limits<double>::infinity();
  summary.design.rank = int(m + p);
  if (!(rcond > 1e3 * std::numeric_limits<double>::epsilon()) || !x.allFinite()) {
    throw FitError("rbf: the interpolation system of these " + std::to_string(m) +
                   " stations is singular (repeated stations?); use smoothing > 0");
  }
  typename Calibration<Scalar>::Coefficients c = Calibration<Scalar>::Coefficients::Zero(p, 6);
  c = x.bottomRows(p).template cast<Scalar>();
  Calibration<Scalar> cal = detail::emptyCalibration(table, d, 1, mode, options, &c);
  cal.setField(ModelType::Rbf, RbfField<Scalar>(d.u, x.topRows(m).template cast<Scalar>(), spec.rbf_kernel, spec.rbf_smoothing));
  detail::finishSummary(cal, table, summary, spec.label());
  return cal;
}

/// Fits `spec` to the table; options carries rotation mode, margin and headroom.
template <typename Scalar>
Calibration<Scalar> fitModel(const CalibrationTable<Scalar>& table, const ModelSpec& spec, const FitOptions& options) {
  switch (spec.type) {
    case ModelType::Grid: return fitGrid(table, spec, options);
    case ModelType::Lookup: return fitLookup(table, spec, options);
    case ModelType::Rbf: return fitRbf(table, spec, options);
    case ModelType::Physics: throw FitError("the physics model is fitted by fitPhysicsModel (physics_model.hpp)");
    case ModelType::Polynomial: break;
  }
  FitOptions o = options;
  o.order = spec.order;
  o.auto_order = spec.auto_order;
  o.basis = spec.basis;
  o.ridge = spec.ridge;
  Calibration<Scalar> cal = fitCalibration(table, o);
  FitSummary f = cal.fitSummary();
  f.settings = spec.label();
  cal.setFitSummary(f);
  return cal;
}

}  // namespace emtc
