// emtc: fitting the trilinear grid model to a calibration table.
#pragma once

#include <Eigen/OrderingMethods>
#include <Eigen/SparseCore>
#include <Eigen/SparseQR>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

#include "emtc/models/common.hpp"
#include "emtc/models/grid/field.hpp"
#include "emtc/numerics/least_squares.hpp"

namespace emtc {

/// The grid model's settings: nodes per axis over the calibration box, second-difference smoothing.
struct GridSpec {
  int nodes = 6;
  double smoothing = 0.1;

  std::string label() const {
    std::ostringstream s;
    s.precision(3);
    s << "grid " << nodes << "^3 smoothing " << smoothing;
    return s.str();
  }
  std::string family() const { return "grid"; }
};

namespace grid_detail {

/// The second-difference smoothing rows (each node's [1 -2 1] along every axis where it has both
/// neighbours), times sw, as triplets from row `row`; returns the next row.
template <typename Scalar>
long penaltyRows(const GridField<Scalar>& shape, int n, Scalar sw, long row, std::vector<Eigen::Triplet<Scalar>>* t) {
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const int at[3] = {i, j, k};
        for (int a = 0; a < 3; ++a) {
          if (at[a] == 0 || at[a] == n - 1) continue;
          int lo[3] = {i, j, k}, hi[3] = {i, j, k};
          --lo[a];
          ++hi[a];
          t->emplace_back(int(row), shape.index(lo[0], lo[1], lo[2]), sw);
          t->emplace_back(int(row), shape.index(i, j, k), Scalar(-2) * sw);
          t->emplace_back(int(row), shape.index(hi[0], hi[1], hi[2]), sw);
          ++row;
        }
      }
  return row;
}

/// Up to this many nodes the grid is solved densely on the penalty's cached triangular factor; a
/// larger grid's dense triangle (nodes^2 values) would cost more than a sparse QR's fill-in.
constexpr long kDenseNodes = 512;

/// The upper-triangular factor R of the unscaled penalty P (P = Q R, so |P c| = |R c| for every c),
/// made once per lattice size and kept for the process: it is the same for every fit of that size,
/// whatever the stations and the smoothing (sw P has the factor sw R).
template <typename Scalar>
std::shared_ptr<const Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>> penaltyFactor(int n) {
  using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
  static std::mutex lock;
  static std::map<int, std::shared_ptr<const Matrix>> made;
  {
    const std::lock_guard<std::mutex> hold(lock);
    if (const auto it = made.find(n); it != made.end()) return it->second;
  }
  const std::array<int, 3> nodes{{n, n, n}};
  const GridField<Scalar> shape(nodes, GridField<Scalar>::Values::Zero(long(GridField<Scalar>::nodeCount(nodes)), 6));
  const long g = long(GridField<Scalar>::nodeCount(nodes));
  std::vector<Eigen::Triplet<Scalar>> t;
  const long rows = penaltyRows<Scalar>(shape, n, Scalar(1), 0, &t);
  Eigen::SparseMatrix<Scalar> p(std::max(rows, g), g);  // zero rows pad a tiny lattice's (n = 2) to square
  p.setFromTriplets(t.begin(), t.end());
  Eigen::HouseholderQR<Matrix> qr{Matrix(p)};
  auto r = std::make_shared<Matrix>(qr.matrixQR().topRows(g).template triangularView<Eigen::Upper>());
  const std::lock_guard<std::mutex> hold(lock);
  return made.emplace(n, std::move(r)).first->second;  // another thread's, if it was first
}

}  // namespace grid_detail

/// Trilinear grid: node values fitted to the stations by sparse least squares (Eigen's SparseQR,
/// never the normal equations) with a second-difference smoothing penalty, so cells without a
/// station are filled smoothly.
template <typename Scalar>
FitResult<Scalar> fitGrid(const CalibrationTable<Scalar>& table, const GridSpec& spec, const FitOptions& options) {
  const RotationMode mode = options.rotation;
  checkTable(table, mode);
  if (spec.nodes < 2 || spec.nodes > 64) throw FitError("grid: nodes per axis must be 2..64");
  const ScatteredData<Scalar> d(table, mode, options);
  const std::array<int, 3> nodes{{spec.nodes, spec.nodes, spec.nodes}};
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
  const Scalar sw = Scalar(std::sqrt(std::max(0.0, spec.smoothing) * double(m) / double(g)));
  const int n = spec.nodes;
  FitReport summary;
  summary.design.rows = m;
  summary.design.terms = int(g);
  summary.design.condition = std::numeric_limits<double>::quiet_NaN();  // not estimated for grid fits
  auto refuse = [&](long rank) {
    throw FitError("grid " + std::to_string(n) + "^3 has " + std::to_string(g) + " nodes; these " + std::to_string(m) +
                   " stations and the smoothing determine only " + std::to_string(rank) + " (use fewer nodes or more smoothing)");
  };
  if (g <= grid_detail::kDenseNodes) {
    // Two reductions, each the same least-squares problem as [A; sw P] with targets [b; 0]: first
    // the stations' rows alone, [A | b] to [R_A | Q_A^T b] (their part of every smoothing's fit,
    // kept in options.factors when the selection shares one), then [sw R | 0] on top of it (R the
    // penalty's cached factor; Q^T is orthogonal and P's targets are zero), in O(g^3) instead of
    // O(m g^2) per smoothing.
    using Matrix = Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>;
    const auto stationFactor = [&] {
      Matrix rows = Matrix::Zero(m, g + 6);
      for (const auto& e : t) rows(e.row(), e.col()) += e.value();
      rows.rightCols(6) = d.b;
      return qrOfRowsBelowTriangle<Scalar>(Matrix::Zero(g, g + 6), rows);
    };
    std::shared_ptr<const Matrix> cached;
    if constexpr (std::is_same_v<Scalar, double>) {
      if (options.factors) {
        Eigen::MatrixXd key(m, 9);  // the stations' normalised positions and targets: all the rows are made of
        key.leftCols(3) = d.u;
        key.rightCols(6) = d.b;
        cached = options.factors->get(n, key, stationFactor);
      }
    }
    const Matrix made = cached ? Matrix() : stationFactor();
    const Matrix& ra = cached ? *cached : made;
    Matrix top = Matrix::Zero(g, g + 6);
    if (sw > 0) top.leftCols(g) = sw * *grid_detail::penaltyFactor<Scalar>(n);
    const Matrix r = qrOfRowsBelowTriangle<Scalar>(top, ra);
    // Rank from R's diagonal at the sparse QR's default tolerance: 20 (rows + columns) eps times
    // the largest column norm of the system (the same for [A; sw P] and [A; sw R]).
    const long system_rows = m + (sw > 0 ? 3L * (n - 2) * n * n : 0);
    // (A's column norms are R_A's: Q_A is orthogonal.)
    const Eigen::Matrix<Scalar, 1, Eigen::Dynamic> column_norms =
        (ra.leftCols(g).colwise().squaredNorm() + top.leftCols(g).colwise().squaredNorm()).cwiseSqrt();
    const Scalar tol = Scalar(20) * Scalar(system_rows + g) * std::numeric_limits<Scalar>::epsilon() * column_norms.maxCoeff();
    long rank = 0;
    for (long j = 0; j < g; ++j) rank += std::abs(r(j, j)) > tol ? 1 : 0;
    summary.design.rank = int(rank);
    if (rank < g) refuse(rank);
    typename GridField<Scalar>::Values values = r.leftCols(g).template triangularView<Eigen::Upper>().solve(r.rightCols(6));
    return scatteredFit(table, d, options, GridField<Scalar>(nodes, values), std::move(summary), spec.label());
  }
  long row = m;
  if (sw > 0) row = grid_detail::penaltyRows<Scalar>(shape, n, sw, row, &t);
  Eigen::SparseMatrix<Scalar> a(row, g);
  a.setFromTriplets(t.begin(), t.end());
  a.makeCompressed();
  Eigen::Matrix<Scalar, Eigen::Dynamic, 6> rhs = Eigen::Matrix<Scalar, Eigen::Dynamic, 6>::Zero(row, 6);
  rhs.topRows(m) = d.b;
  Eigen::SparseQR<Eigen::SparseMatrix<Scalar>, Eigen::COLAMDOrdering<int>> qr(a);
  if (qr.info() != Eigen::Success) throw FitError("grid " + std::to_string(n) + "^3: the sparse QR failed");
  summary.design.rank = int(qr.rank());
  if (qr.rank() < g) refuse(long(qr.rank()));
  typename GridField<Scalar>::Values values = qr.solve(rhs);
  return scatteredFit(table, d, options, GridField<Scalar>(nodes, values), std::move(summary), spec.label());
}

// The double instantiation, compiled once in emtc::fitting (src/fitting/local_models.cpp): extern in
// every translation unit that links it, whichever header brought the template in.
#define EMTC_FIT_GRID_INSTANTIATION(EXTERN) \
  EXTERN template FitResult<double> fitGrid<double>(const CalibrationTable<double>&, const GridSpec&, const FitOptions&);
#ifdef EMTC_FITTING_COMPILED
EMTC_FIT_GRID_INSTANTIATION(extern)
#endif

}  // namespace emtc
