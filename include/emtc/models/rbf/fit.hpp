// emtc: fitting the polyharmonic RBF model to a calibration table.
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <string>

#include "emtc/models/common.hpp"
#include "emtc/models/rbf/field.hpp"

namespace emtc {

/// The RBF model's settings: kernel, smoothing (relative to the mean kernel value; 0
/// interpolates), and the basis of its linear tail.
struct RbfSpec {
  RbfKernel kernel = RbfKernel::Cubic;
  double smoothing = 0;
  BasisType basis = BasisType::Monomial;

  std::string label() const {
    std::ostringstream s;
    s.precision(3);
    s << "rbf " << toString(kernel) << " smoothing " << smoothing;
    return s.str();
  }
  std::string family() const { return "rbf"; }
};

/// Polyharmonic RBF with a linear polynomial tail: solves
///   [Phi + s lambda I   P] [w]   [b]
///   [P^T                0] [c] = [0]
/// (s: mean kernel value, so lambda is relative; lambda = 0 interpolates the stations).
template <typename Scalar>
FitResult<Scalar> fitRbf(const CalibrationTable<Scalar>& table, const RbfSpec& spec, const FitOptions& options) {
  const RotationMode mode = options.rotation;
  checkTable(table, mode);
  const ScatteredData<Scalar> d(table, mode, options);
  const long m = d.u.rows();
  const PolynomialBasis tail(1, spec.basis);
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
      a(i, j) = double(RbfField<Scalar>::phi(spec.kernel, (d.u.row(i) - d.u.row(j)).norm()));
      mean_phi += std::abs(a(i, j));
    }
  mean_phi /= double(m * m);
  a.topLeftCorner(m, m).diagonal().array() += std::max(0.0, spec.smoothing) * mean_phi;
  a.topRightCorner(m, p) = pm;
  a.bottomLeftCorner(p, m) = pm.transpose();
  Matrix rhs = Matrix::Zero(m + p, 6);
  rhs.topRows(m) = d.b.template cast<double>();
  // The saddle-point system is symmetric indefinite and non-singular for distinct stations
  // with a determined tail (polyharmonic kernels are conditionally positive definite).
  Eigen::PartialPivLU<Matrix> lu(a);
  const Matrix x = lu.solve(rhs);
  FitReport summary;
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
  return scatteredFit(table, d, options, RbfField<Scalar>(d.u, x.topRows(m).template cast<Scalar>(), spec.kernel, spec.smoothing),
                      std::move(summary), spec.label(), 1, &c, spec.basis);
}

}  // namespace emtc
