// emtc: fitting the Gaussian-process model: universal kriging of the six station errors with a
// polynomial mean (the paper's order-3 polynomial by default, fitted by least squares with QR;
// lower when the stations are too few), so that far from the stations it falls back to the
// paper's correction rather than to none; a shared anisotropic correlation whose three
// lengthscales and noise share maximise the marginal likelihood (each output's amplitude profiled
// out; Nelder-Mead on the log parameters), on at most max_centres stations spread over the
// volume (farthest-point sampling; subset-of-data).
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "emtc/models/common.hpp"
#include "emtc/models/gp/field.hpp"
#include "emtc/numerics/cholesky.hpp"

namespace emtc {

/// The Gaussian process's settings.
struct GpSpec {
  GpKernel kernel = GpKernel::Matern52;
  int max_centres = 400;  ///< stations it interpolates (the rest are left out; cost grows with it)
  int max_likelihood_stations = 200;  ///< of those, the ones the hyperparameters are estimated on (spread the same way)
  /// Given: these hyperparameters instead of maximising the marginal likelihood (the folds of
  /// cross-validation reuse the whole table's).
  std::optional<std::array<GpHyperparameters, kGpGroups>> fixed;
  int mean_order = 3;                     ///< total degree of the polynomial mean (lowered to what the stations allow)
  BasisType basis = BasisType::Legendre;  ///< of the polynomial mean

  std::string label() const { return std::string("gp ") + std::string(toString(kernel)); }
  std::string family() const { return "gp"; }
};

namespace gp_detail {

/// Negative log marginal likelihood with each output's amplitude profiled out (constants dropped):
/// (n/2) sum_k log(y_k^T K^-1 y_k / n) + (outputs/2) log|K|, K = C(l) + eta I. +inf when K is
/// not positive definite.
inline double negLogLikelihood(const Eigen::Matrix<double, Eigen::Dynamic, 3>& u, const Eigen::MatrixXd& y, GpKernel kernel,
                               const GpHyperparameters& h) {
  const long n = u.rows();
  Eigen::MatrixXd k(n, n);
  const Eigen::Array3d inv = h.lengthscales.cwiseInverse().array();
  for (long i = 0; i < n; ++i)
    for (long j = 0; j <= i; ++j) {
      const double r2 = ((u.row(i) - u.row(j)).transpose().array() * inv).matrix().squaredNorm();
      k(i, j) = k(j, i) = gpCorrelation(kernel, r2);
    }
  k.diagonal().array() += h.noise_ratio;
  const InPlaceCholesky llt(k);
  if (!llt.ok()) return std::numeric_limits<double>::infinity();
  const Eigen::MatrixXd ly = llt.matrixL().solve(y);
  double logdet = 0;
  for (long i = 0; i < n; ++i) logdet += 2 * std::log(k(i, i));  // L's diagonal, in k's place
  double f = 0.5 * double(y.cols()) * logdet;
  for (long c = 0; c < y.cols(); ++c) f += 0.5 * double(n) * std::log(std::max(ly.col(c).squaredNorm() / double(n), 1e-300));
  return std::isfinite(f) ? f : std::numeric_limits<double>::infinity();
}

/// Nelder-Mead minimisation of f over x (dimension d), from x0 with initial steps `step`.
template <typename F>
Eigen::VectorXd nelderMead(F&& f, const Eigen::VectorXd& x0, double step, int max_evals, double* best_f) {
  const long d = x0.size();
  std::vector<Eigen::VectorXd> x(std::size_t(d + 1), x0);
  std::vector<double> fx(std::size_t(d + 1));
  for (long i = 0; i < d; ++i) x[std::size_t(i + 1)][i] += step;
  int evals = 0;
  for (std::size_t i = 0; i < x.size(); ++i, ++evals) fx[i] = f(x[i]);
  std::vector<std::size_t> idx(x.size());
  while (evals < max_evals) {
    for (std::size_t i = 0; i < idx.size(); ++i) idx[i] = i;
    std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return fx[a] < fx[b]; });
    const std::size_t lo = idx.front(), hi = idx.back(), second = idx[idx.size() - 2];
    if (std::abs(fx[hi] - fx[lo]) <= 1e-7 * (std::abs(fx[lo]) + 1e-9)) break;
    Eigen::VectorXd centroid = Eigen::VectorXd::Zero(d);
    for (std::size_t i = 0; i < x.size(); ++i)
      if (i != hi) centroid += x[i];
    centroid /= double(d);
    const Eigen::VectorXd xr = centroid + (centroid - x[hi]);
    const double fr = f(xr);
    ++evals;
    if (fr < fx[lo]) {
      const Eigen::VectorXd xe = centroid + 2 * (centroid - x[hi]);
      const double fe = f(xe);
      ++evals;
      if (fe < fr) x[hi] = xe, fx[hi] = fe;
      else x[hi] = xr, fx[hi] = fr;
    } else if (fr < fx[second]) {
      x[hi] = xr, fx[hi] = fr;
    } else {
      const Eigen::VectorXd xc = fr < fx[hi] ? Eigen::VectorXd(centroid + 0.5 * (xr - centroid)) : Eigen::VectorXd(centroid + 0.5 * (x[hi] - centroid));
      const double fc = f(xc);
      ++evals;
      if (fc < std::min(fr, fx[hi])) {
        x[hi] = xc, fx[hi] = fc;
      } else {
        for (std::size_t i = 0; i < x.size(); ++i) {
          if (i == lo) continue;
          x[i] = x[lo] + 0.5 * (x[i] - x[lo]);
          fx[i] = f(x[i]);
          ++evals;
        }
      }
    }
  }
  const std::size_t best = std::size_t(std::min_element(fx.begin(), fx.end()) - fx.begin());
  *best_f = fx[best];
  return x[best];
}

}  // namespace gp_detail

/// Fits the Gaussian process (see the file comment) to the table.
template <typename Scalar>
FitResult<Scalar> fitGp(const CalibrationTable<Scalar>& table, const GpSpec& spec, const FitOptions& options) {
  const RotationMode mode = options.rotation;
  checkTable(table, mode);
  const ScatteredData<Scalar> d(table, mode, options);
  const long m = d.u.rows();
  const int outputs = mode == RotationMode::None ? 3 : 6;
  // The mean's order: at most spec.mean_order, with at least three stations per term.
  int mean_order = std::max(1, std::min(spec.mean_order, kMaxOrder));
  while (mean_order > 1 && m < 3 * long(termCount(mean_order))) --mean_order;
  const PolynomialBasis mean_basis(mean_order, spec.basis);
  const int p = mean_basis.size();
  if (m < 2 * p + 2) {
    throw FitError(table.source + ": the Gaussian process needs at least " + std::to_string(2 * p + 2) + " stations, the table has " +
                   std::to_string(m));
  }
  Eigen::MatrixXd pm(m, p);
  for (long i = 0; i < m; ++i) {
    Scalar phi[kMaxTerms];
    mean_basis.evaluate(d.u.row(i).transpose().eval(), phi);
    for (int j = 0; j < p; ++j) pm(i, j) = double(phi[j]);
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(pm);
  if (qr.rank() < p) {
    throw FitError(table.source + ": the Gaussian process's linear mean needs stations spread in all three dimensions (rank " +
                   std::to_string(qr.rank()) + " of " + std::to_string(p) + ")");
  }
  const Eigen::MatrixXd b = d.b.template cast<double>().leftCols(outputs);
  const Eigen::MatrixXd beta = qr.solve(b);
  const Eigen::MatrixXd resid = b - pm * beta;
  const Eigen::Matrix<double, Eigen::Dynamic, 3> u_all = d.u.template cast<double>();
  const std::vector<long> keep = spreadSubset(u_all, std::max(2L * p + 2, long(spec.max_centres)));
  const long n = long(keep.size());
  Eigen::Matrix<double, Eigen::Dynamic, 3> u(n, 3);
  Eigen::MatrixXd y(n, outputs);
  for (long i = 0; i < n; ++i) {
    u.row(i) = u_all.row(keep[std::size_t(i)]);
    y.row(i) = resid.row(keep[std::size_t(i)]);
  }
  // Standardise each output, so that one correlation serves position and rotation alike.
  Eigen::VectorXd scale(outputs);
  for (int c = 0; c < outputs; ++c) {
    const double s = std::sqrt(y.col(c).squaredNorm() / double(n));
    scale[c] = s > 0 ? s : 1;
    y.col(c) /= scale[c];
  }
  // Correlations shorter than the stations' spacing are not identifiable from the stations (a
  // grid's layers would just revert to the mean between them): the lengthscales' lower bound is
  // the median distance from a station to its nearest neighbour.
  std::vector<double> nn(std::size_t(n), std::numeric_limits<double>::infinity());
  for (long i = 0; i < n; ++i)
    for (long j = 0; j < n; ++j)
      if (i != j) nn[std::size_t(i)] = std::min(nn[std::size_t(i)], (u.row(i) - u.row(j)).norm());
  std::nth_element(nn.begin(), nn.begin() + long(nn.size() / 2), nn.end());
  const double min_length = std::clamp(nn[nn.size() / 2], 0.02, 1.0);
  typename GpField<Scalar>::Groups h;
  typename GpField<Scalar>::Weights w = GpField<Scalar>::Weights::Zero(n, 6);
  typename GpField<Scalar>::Vector6 amplitude = GpField<Scalar>::Vector6::Zero();
  double nll = 0;
  for (int g = 0; g * 3 < outputs; ++g) {
    const Eigen::MatrixXd yg = y.middleCols(3 * g, 3);
    // The likelihood on a spread subset: each evaluation is a Cholesky factorisation, O(n^3).
    const std::vector<long> ml_rows = spreadSubset(u, std::min<long>(n, std::max(2L * p + 2, long(spec.max_likelihood_stations))));
    Eigen::Matrix<double, Eigen::Dynamic, 3> u_ml(long(ml_rows.size()), 3);
    Eigen::MatrixXd y_ml(long(ml_rows.size()), 3);
    for (std::size_t i = 0; i < ml_rows.size(); ++i) {
      u_ml.row(long(i)) = u.row(ml_rows[i]);
      y_ml.row(long(i)) = yg.row(ml_rows[i]);
    }
    if (spec.fixed) {
      h[std::size_t(g)] = (*spec.fixed)[std::size_t(g)];
    } else {
      // Log parameters, bounded: lengthscales min_length..20 box half-widths, noise share 1e-6..1 (a
      // noise standard deviation of 0.1% of the signal's: below any tracker's, and it keeps the
      // correlation matrix positive definite in float too).
      auto unpack = [&](const Eigen::VectorXd& x) {
        GpHyperparameters q;
        for (int a = 0; a < 3; ++a) q.lengthscales[a] = std::exp(std::clamp(x[a], std::log(min_length), std::log(20.0)));
        q.noise_ratio = std::exp(std::clamp(x[3], std::log(1e-6), 0.0));
        return q;
      };
      auto f = [&](const Eigen::VectorXd& x) { return gp_detail::negLogLikelihood(u_ml, y_ml, spec.kernel, unpack(x)); };
      double best = std::numeric_limits<double>::infinity();
      Eigen::VectorXd best_x;
      for (const auto& start : {std::array<double, 2>{2.0, 1e-2}, std::array<double, 2>{1.0, 1e-4}}) {
        Eigen::VectorXd x0(4);
        const double l0 = std::log(std::max(start[0] * min_length, 0.3 * start[0]));
        x0 << l0, l0, l0, std::log(start[1]);
        double fx = 0;
        const Eigen::VectorXd x = gp_detail::nelderMead(f, x0, 0.7, 160, &fx);
        if (fx < best) best = fx, best_x = x;
      }
      if (!std::isfinite(best)) throw FitError(table.source + ": the Gaussian process's likelihood could not be evaluated (repeated stations?)");
      h[std::size_t(g)] = unpack(best_x);
      nll += best;
    }
    const GpHyperparameters& hg = h[std::size_t(g)];
    Eigen::MatrixXd k(n, n);
    const Eigen::Array3d inv = hg.lengthscales.cwiseInverse().array();
    for (long i = 0; i < n; ++i)
      for (long j = 0; j <= i; ++j)
        k(i, j) = k(j, i) = gpCorrelation(spec.kernel, ((u.row(i) - u.row(j)).transpose().array() * inv).matrix().squaredNorm());
    k.diagonal().array() += hg.noise_ratio;
    const InPlaceCholesky llt(k);
    if (!llt.ok()) throw FitError(table.source + ": the Gaussian process's correlation matrix is singular (repeated stations?)");
    const Eigen::MatrixXd alpha = llt.solve(yg);
    // The amplitude: the profiled sigma^2 = y^T K^-1 y / n (standardised units). (Rescaling it by
    // the stations' leave-one-out z-scores was tried: stations are nearer each other than the
    // volume's points are to them, so it made the deviations at validation points too small.)
    Eigen::Vector3d sigma2;
    for (int c = 0; c < 3; ++c) sigma2[c] = std::max(yg.col(c).dot(alpha.col(c)) / double(n), 1e-300);
    for (int c = 0; c < 3; ++c) {
      const int o = 3 * g + c;
      w.col(o) = (alpha.col(c) * scale[o]).template cast<Scalar>();
      amplitude[o] = Scalar(scale[o] * std::sqrt(sigma2[c]));
    }
  }
  typename GpField<Scalar>::Centers centres = u.template cast<Scalar>();
  typename Calibration<Scalar>::Coefficients coeff = Calibration<Scalar>::Coefficients::Zero(p, 6);
  coeff.leftCols(outputs) = beta.template cast<Scalar>();
  FitReport summary;
  summary.design.rows = m;
  summary.design.terms = int(n + p);
  summary.design.rank = int(qr.rank());
  summary.design.condition = std::numeric_limits<double>::quiet_NaN();
  std::ostringstream s;
  s.precision(4);
  s << spec.label() << ": " << n << " of " << m << " stations; position lengthscales " << h[0].lengthscales.transpose()
    << " (normalised), noise share " << h[0].noise_ratio;
  if (outputs == 6) s << "; rotation lengthscales " << h[1].lengthscales.transpose() << ", noise share " << h[1].noise_ratio;
  if (!spec.fixed) s << "; -log likelihood " << nll;
  s << "; mean of order " << mean_order;
  return scatteredFit(table, d, options, GpField<Scalar>(centres, w, spec.kernel, h, amplitude), std::move(summary), s.str(), mean_order,
                      &coeff, spec.basis);
}

// The double instantiation, compiled once in emtc::fitting (src/fitting/kernel_models.cpp): extern in
// every translation unit that links it, whichever header brought the template in.
#define EMTC_FIT_GP_INSTANTIATION(EXTERN) \
  EXTERN template FitResult<double> fitGp<double>(const CalibrationTable<double>&, const GpSpec&, const FitOptions&);
#ifdef EMTC_FITTING_COMPILED
EMTC_FIT_GP_INSTANTIATION(extern)
#endif

}  // namespace emtc
