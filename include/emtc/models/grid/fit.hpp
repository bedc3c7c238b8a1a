// emtc: fitting the trilinear grid model to a calibration table.
#pragma once

#include <Eigen/OrderingMethods>
#include <Eigen/SparseCore>
#include <Eigen/SparseQR>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <vector>

#include "emtc/models/common.hpp"
#include "emtc/models/grid/field.hpp"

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
  long row = m;
  const Scalar sw = Scalar(std::sqrt(std::max(0.0, spec.smoothing) * double(m) / double(g)));
  const int n = spec.nodes;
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
  FitReport summary;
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
  return scatteredFit(table, d, options, GridField<Scalar>(nodes, values), std::move(summary), spec.label());
}

}  // namespace emtc
