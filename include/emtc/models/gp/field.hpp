// emtc: a Gaussian-process (kriging) field of the six error values over the normalised measured
// position: a shared anisotropic Matérn 5/2 or squared-exponential correlation, one amplitude
// per output, a noise share; the linear mean lives in the calibration's polynomial part. Gives
// the correction and its predictive standard deviation.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <optional>
#include <string_view>
#include <vector>

#include "emtc/core/error.hpp"

namespace emtc {

enum class GpKernel { Matern52, SquaredExponential };

inline std::string_view toString(GpKernel k) { return k == GpKernel::Matern52 ? "matern52" : "se"; }
inline std::optional<GpKernel> parseGpKernel(std::string_view s) {
  if (s == "matern52") return GpKernel::Matern52;
  if (s == "se") return GpKernel::SquaredExponential;
  return std::nullopt;
}

/// The correlation at scaled distance r (r^2 = sum_a ((u_a - c_a) / l_a)^2); 1 at r = 0.
template <typename Scalar>
Scalar gpCorrelation(GpKernel k, Scalar r2) {
  if (k == GpKernel::SquaredExponential) return std::exp(Scalar(-0.5) * r2);
  const Scalar s = std::sqrt(Scalar(5) * r2);
  const Scalar e = std::exp(-s);
  // Far away the exponential underflows to 0 before the polynomial overflows, except where r2
  // itself is inf (a centre at 1e164, found by fuzzing): inf * 0 would be NaN; the limit is 0.
  return e == Scalar(0) ? Scalar(0) : (Scalar(1) + s + Scalar(5) / Scalar(3) * r2) * e;
}

/// The hyperparameters of one group of outputs of a Gaussian-process field.
struct GpHyperparameters {
  Eigen::Vector3d lengthscales = Eigen::Vector3d::Constant(0.5);  ///< normalised units, per axis
  double noise_ratio = 1e-2;  ///< noise variance / signal variance (shared by the group's outputs)
};

/// Position errors depend on where the sensor is only; orientation errors also on how it is
/// turned (the metal's field enters through the sensor's coils), so the two groups of outputs
/// (dx, dy, dz) and (r0, r1, r2) have their own correlation.
inline constexpr int kGpGroups = 2;
inline constexpr int gpGroupOf(int output) { return output < 3 ? 0 : 1; }

template <typename Scalar>
class GpField {
 public:
  using Centers = Eigen::Matrix<Scalar, Eigen::Dynamic, 3, Eigen::RowMajor>;
  using Weights = Eigen::Matrix<Scalar, Eigen::Dynamic, 6, Eigen::RowMajor>;
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  using Vector6 = Eigen::Matrix<Scalar, 6, 1>;
  using Groups = std::array<GpHyperparameters, kGpGroups>;

  GpField() = default;
  /// centers: normalised station positions; weights: K^-1 y per output, in output units;
  /// amplitude: each output's prior standard deviation (output units; 0: not modelled).
  /// Factorises each group's correlation matrix once (for standard deviations); throws
  /// InputError if one is not positive definite.
  GpField(const Centers& centers, const Weights& weights, GpKernel kernel, const Groups& h, const Vector6& amplitude)
      : centers_(centers), weights_(weights), kernel_(kernel), h_(h), amplitude_(amplitude) {
    if (centers_.rows() != weights_.rows() || centers_.rows() == 0) throw InputError("gp: needs one weight row per centre");
    if (!(amplitude_.minCoeff() >= 0)) throw InputError("gp: amplitudes must not be negative");
    const long n = centers_.rows();
    for (int g = 0; g < kGpGroups; ++g) {
      if (!(h_[g].lengthscales.minCoeff() > 0) || !(h_[g].noise_ratio >= 0) || !h_[g].lengthscales.allFinite())
        throw InputError("gp: lengthscales must be positive and the noise ratio not negative");
      for (int a = 0; a < 3; ++a) inv_l_[g][a] = Scalar(1 / h_[g].lengthscales[a]);
      Eigen::MatrixXd k(n, n);
      for (long i = 0; i < n; ++i)
        for (long j = 0; j <= i; ++j) k(i, j) = k(j, i) = double(correlation(g, centers_.row(i).transpose(), centers_.row(j)));
      k.diagonal().array() += h_[g].noise_ratio;
      Eigen::LLT<Eigen::MatrixXd> llt(k);
      if (llt.info() != Eigen::Success) throw InputError("gp: the correlation matrix of the centres is not positive definite");
      chol_[g] = llt.matrixL().toDenseMatrix().template cast<Scalar>();
    }
  }

  const Centers& centers() const { return centers_; }
  const Weights& weights() const { return weights_; }
  GpKernel kernel() const { return kernel_; }
  const Groups& hyperparameters() const { return h_; }
  const Vector6& amplitude() const { return amplitude_; }

  /// Adds the posterior mean sum_i w_i k_g(u, c_i) to e[0..6). No heap use.
  void addTo(const Vector3& u, Scalar* e) const {
    Scalar a[6] = {0, 0, 0, 0, 0, 0};
    const Scalar* c = centers_.data();
    const Scalar* w = weights_.data();
    const bool rotation = amplitude_.template tail<3>().maxCoeff() > 0;
    for (long i = 0; i < centers_.rows(); ++i, c += 3, w += 6) {
      const Scalar f = correlation(0, u, c);
      a[0] += f * w[0];
      a[1] += f * w[1];
      a[2] += f * w[2];
      if (!rotation) continue;
      const Scalar fr = correlation(1, u, c);
      a[3] += fr * w[3];
      a[4] += fr * w[4];
      a[5] += fr * w[5];
    }
    for (int o = 0; o < 6; ++o) e[o] += a[o];
  }

  /// Predictive standard deviation of each of the six error values at u, for a new reading (the
  /// noise included). Allocates (one vector per centre count).
  Vector6 stddevAt(const Vector3& u) const {
    const long n = centers_.rows();
    Vector6 out;
    for (int g = 0; g < kGpGroups; ++g) {
      Eigen::Matrix<Scalar, Eigen::Dynamic, 1> k(n);
      for (long i = 0; i < n; ++i) k[i] = correlation(g, u, centers_.row(i));
      chol_[g].template triangularView<Eigen::Lower>().solveInPlace(k);
      const Scalar eta = Scalar(h_[g].noise_ratio);
      const Scalar var = std::max(eta, Scalar(1) + eta - k.squaredNorm());
      out.template segment<3>(3 * g) = amplitude_.template segment<3>(3 * g) * std::sqrt(var);
    }
    return out;
  }

  double estimatedNs() const { return (amplitude_.template tail<3>().maxCoeff() > 0 ? 16.0 : 8.0) * double(centers_.rows()); }

  template <typename Other>
  GpField<Other> cast() const {
    return GpField<Other>(centers_.template cast<Other>(), weights_.template cast<Other>(), kernel_, h_, amplitude_.template cast<Other>());
  }

 private:
  template <typename A, typename B>
  Scalar correlation(int g, const A& u, const B& c) const {
    Scalar r2 = 0;
    for (int a = 0; a < 3; ++a) {
      const Scalar d = (u[a] - c[a]) * inv_l_[g][a];
      r2 += d * d;
    }
    return gpCorrelation(kernel_, r2);
  }

  Centers centers_ = Centers::Zero(1, 3);
  Weights weights_ = Weights::Zero(1, 6);
  GpKernel kernel_ = GpKernel::Matern52;
  Groups h_{};
  Vector6 amplitude_ = Vector6::Zero();
  Scalar inv_l_[kGpGroups][3] = {{2, 2, 2}, {2, 2, 2}};
  std::array<Eigen::Matrix<Scalar, Eigen::Dynamic, Eigen::Dynamic>, kGpGroups> chol_{};
};

}  // namespace emtc
