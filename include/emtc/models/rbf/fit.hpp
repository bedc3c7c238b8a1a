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
#include "emtc/numerics/block_reflector.hpp"
#include "emtc/numerics/cholesky.hpp"

namespace emtc {

/// The RBF model's settings: kernel, smoothing (relative to the mean kernel value; 0
/// interpolates; see fitRbf for its sign), and the basis of its linear tail.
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
///   [Phi + sigma s lambda I   P] [w]   [b]
///   [P^T                      0] [c] = [0]
/// (s: mean kernel value, so lambda is relative; lambda = 0 interpolates the stations; sigma = +1
/// for r^3 and -1 for r, the sign under which the kernel is conditionally positive definite, so
/// that the fit is the smoothing spline's: least misfit plus lambda times the spline's energy,
/// moving from interpolation to the tail's least-squares fit as lambda grows. With sigma = +1 for
/// r the smoothing would cancel the kernel's eigenvalues instead: the system passes through
/// singularity, and on a dense table r with smoothing 0.1 missed by 75 times r without it.)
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
  // sigma Phi is conditionally positive definite of order 2 (r^3) or 1 (r); the linear tail covers both.
  const double sign = spec.kernel == RbfKernel::Linear ? -1 : 1;
  // Phi + sigma s lambda I (s: the mean kernel value, so that lambda is relative).
  auto kernelMatrix = [&] {
    Matrix g(m, m);
    double mean_phi = 0;
    for (long j = 0; j < m; ++j) {  // symmetric: the upper triangle by columns, mirrored
      for (long i = 0; i < j; ++i) {
        const double v = double(RbfField<Scalar>::phi(spec.kernel, (d.u.row(i) - d.u.row(j)).norm()));
        g(i, j) = g(j, i) = v;
        mean_phi += 2 * std::abs(v);
      }
      g(j, j) = double(RbfField<Scalar>::phi(spec.kernel, Scalar(0)));
      mean_phi += std::abs(g(j, j));
    }
    mean_phi /= double(m * m);
    g.diagonal().array() += sign * std::max(0.0, spec.smoothing) * mean_phi;
    return g;
  };
  const Matrix b = d.b.template cast<double>();
  FitReport summary;
  summary.design.rows = m;
  summary.design.terms = int(m + p);
  summary.design.rank = int(m + p);
  Matrix x(m + p, 6);  // the weights w, then the tail's coefficients c
  double rcond = 0;
  // Null-space method: with P = Q [R1; 0] and Q = [Q1 Q2], the weights w = Q2 z meet P^T w = 0,
  // and sigma Q2^T G Q2 z = sigma Q2^T b (G = Phi + sigma s lambda I) is positive definite for
  // either kernel and any lambda >= 0, so one Cholesky of m - p unknowns does what the saddle
  // point's LU does at twice the flops. Then R1 c = Q1^T (b - G w) = (Q^T b)_1 - (Q^T G Q)_12 z.
  // Where Cholesky fails all the same (stations repeated to rounding), the LU of the saddle point.
  // With the tail's column pivots Pi, P Pi = Q [R1; 0], so R1 Pi^T c takes R1 c's place.
  {
    const auto q = tail_qr.householderQ();
    Matrix g = kernelMatrix();
    // Q^T G Q's lower triangle, as one block reflector: two passes over G, not eight.
    BlockReflectord(tail_qr.matrixQR(), tail_qr.hCoeffs()).transformSymmetricLower(g);
    Eigen::Ref<Matrix> reduced = g.bottomRightCorner(m - p, m - p);
    reduced *= sign;
    const InPlaceCholesky llt(reduced);  // in place, on the lower triangle
    if (llt.ok()) {
      Matrix qb = b;
      qb.applyOnTheLeft(q.transpose());
      const Matrix z = sign * llt.solve(qb.bottomRows(m - p));
      Matrix w = Matrix::Zero(m, 6);
      w.bottomRows(m - p) = z;
      w.applyOnTheLeft(q);
      x.topRows(m) = w;
      // (Q^T G Q)_12 is the transpose of the lower triangle's (Q^T G Q)_21.
      const Matrix tail_rhs = qb.topRows(p) - g.bottomLeftCorner(m - p, p).transpose() * z;
      x.bottomRows(p) =
          tail_qr.colsPermutation() * tail_qr.matrixQR().topLeftCorner(p, p).template triangularView<Eigen::Upper>().solve(tail_rhs);
      rcond = llt.rcond();
    }
  }
  if (!(rcond > 0)) {
    // The saddle-point system is symmetric indefinite and non-singular for distinct stations
    // with a determined tail.
    Matrix a = Matrix::Zero(m + p, m + p);
    a.topLeftCorner(m, m) = kernelMatrix();
    a.topRightCorner(m, p) = pm;
    a.bottomLeftCorner(p, m) = pm.transpose();
    Matrix rhs = Matrix::Zero(m + p, 6);
    rhs.topRows(m) = b;
    Eigen::PartialPivLU<Eigen::Ref<Matrix>> lu(a);  // in place: the matrix is most of the fit's memory
    x = lu.solve(rhs);
    rcond = lu.rcond();
  }
  // The condition of the system solved: the reduced one's, or the saddle point's.
  summary.design.condition = rcond > 0 ? 1 / rcond : std::numeric_limits<double>::infinity();
  if (!(rcond > 1e3 * std::numeric_limits<double>::epsilon()) || !x.allFinite()) {
    throw FitError("rbf: the interpolation system of these " + std::to_string(m) +
                   " stations is singular (repeated stations?); use smoothing > 0");
  }
  typename Calibration<Scalar>::Coefficients c = Calibration<Scalar>::Coefficients::Zero(p, 6);
  c = x.bottomRows(p).template cast<Scalar>();
  return scatteredFit(table, d, options, RbfField<Scalar>(d.u, x.topRows(m).template cast<Scalar>(), spec.kernel, spec.smoothing),
                      std::move(summary), spec.label(), 1, &c, spec.basis);
}

// The double instantiation, compiled once in emtc::fitting (src/fitting/kernel_models.cpp): extern in
// every translation unit that links it, whichever header brought the template in.
#define EMTC_FIT_RBF_INSTANTIATION(EXTERN) \
  EXTERN template FitResult<double> fitRbf<double>(const CalibrationTable<double>&, const RbfSpec&, const FitOptions&);
#ifdef EMTC_FITTING_COMPILED
EMTC_FIT_RBF_INSTANTIATION(extern)
#endif

}  // namespace emtc
