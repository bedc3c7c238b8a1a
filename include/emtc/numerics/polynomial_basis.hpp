// emtc: the paper's polynomial basis, all monomials x^p y^q z^r with p + q + r <= order,
// evaluated on coordinates normalised to the calibration box.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string_view>
#include <vector>

#include "emtc/core/error.hpp"

namespace emtc {

/// Highest polynomial order a calibration may use (286 terms); bounds the stack buffers
/// that let a correction run without touching the heap.
inline constexpr int kMaxOrder = 10;

/// Number of terms n = (r+1)(r+2)(r+3)/6 of a full polynomial of total degree r in 3 variables.
constexpr int termCount(int order) { return (order + 1) * (order + 2) * (order + 3) / 6; }

inline constexpr int kMaxTerms = termCount(kMaxOrder);

/// Values of the basis at one point, on the stack.
template <typename Scalar>
using BasisVector = Eigen::Matrix<Scalar, Eigen::Dynamic, 1, Eigen::ColMajor, kMaxTerms, 1>;

/// Exponents (p, q, r) of one term x^p y^q z^r.
using Exponents = std::array<std::uint8_t, 3>;

/// The functions of each term: the paper's monomials x^p y^q z^r, or tensor Legendre polynomials
/// P_p(x) P_q(y) P_r(z). Both span the polynomials of total degree <= order (the same fits), but
/// Legendre polynomials are nearly orthogonal on the normalised box, so high orders stay well
/// conditioned.
enum class BasisType { Monomial, Legendre };

inline std::string_view toString(BasisType t) { return t == BasisType::Legendre ? "legendre" : "monomial"; }

/// The next per-axis basis value P_{k+1}(u) from P_k and P_{k-1} (k >= 1): u^{k+1}, or
/// Legendre's by Bonnet's recurrence (k+1) P_{k+1} = (2k+1) u P_k - k P_{k-1}. T is a Scalar or
/// a vector of them; the one recurrence of the single, batch and AVX2 paths.
template <typename Scalar, typename T>
inline T nextBasisValue(BasisType type, int k, const T& u, const T& cur, const T& prev) {
  if (type == BasisType::Legendre) return (Scalar(2 * k + 1) / Scalar(k + 1)) * u * cur - (Scalar(k) / Scalar(k + 1)) * prev;
  return cur * u;
}

/// The terms of total degree <= order, in graded order: degree 0, then 1 (x, y, z),
/// then 2 (x^2, xy, xz, y^2, yz, z^2), ...; within a degree by descending p, then q. A lower
/// order's basis is a prefix of a higher one's.
class PolynomialBasis {
 public:
  PolynomialBasis() : PolynomialBasis(0) {}
  explicit PolynomialBasis(int order, BasisType type = BasisType::Monomial) : order_(order), type_(type) {
    if (order < 0 || order > kMaxOrder) {
      throw FitError("polynomial order " + std::to_string(order) + " is outside 0.." +
                     std::to_string(kMaxOrder));
    }
    exponents_.reserve(termCount(order));
    for (int degree = 0; degree <= order; ++degree) {
      for (int p = degree; p >= 0; --p) {
        for (int q = degree - p; q >= 0; --q) {
          exponents_.push_back({std::uint8_t(p), std::uint8_t(q), std::uint8_t(degree - p - q)});
        }
      }
    }
  }

  int order() const { return order_; }
  BasisType type() const { return type_; }
  int size() const { return static_cast<int>(exponents_.size()); }
  const std::vector<Exponents>& exponents() const { return exponents_; }

  /// Writes the n basis values at normalised point u into out[0..n). No heap use.
  template <typename Scalar>
  void evaluate(const Eigen::Matrix<Scalar, 3, 1>& u, Scalar* out) const {
    // Powers per axis, then one product per term: 2 multiplications a term, no std::pow.
    Scalar px[kMaxOrder + 1], py[kMaxOrder + 1], pz[kMaxOrder + 1];
    axisValues(u, px, py, pz);
    const Exponents* e = exponents_.data();
    const int n = size();
    for (int j = 0; j < n; ++j) out[j] = px[e[j][0]] * py[e[j][1]] * pz[e[j][2]];
  }

  /// The per-axis factors P_k(u_a), k = 0..order (u_a^k, or Legendre P_k): term j is
  /// px[e_j0] py[e_j1] pz[e_j2]. No heap use.
  template <typename Scalar>
  void axisValues(const Eigen::Matrix<Scalar, 3, 1>& u, Scalar* px, Scalar* py, Scalar* pz) const {
    px[0] = py[0] = pz[0] = Scalar(1);
    if (order_ >= 1) {
      px[1] = u.x();
      py[1] = u.y();
      pz[1] = u.z();
    }
    for (int k = 1; k < order_; ++k) {
      px[k + 1] = nextBasisValue<Scalar>(type_, k, u.x(), px[k], px[k - 1]);
      py[k + 1] = nextBasisValue<Scalar>(type_, k, u.y(), py[k], py[k - 1]);
      pz[k + 1] = nextBasisValue<Scalar>(type_, k, u.z(), pz[k], pz[k - 1]);
    }
  }

  template <typename Scalar>
  BasisVector<Scalar> evaluate(const Eigen::Matrix<Scalar, 3, 1>& u) const {
    BasisVector<Scalar> phi(size());
    evaluate(u, phi.data());
    return phi;
  }

 private:
  int order_;
  BasisType type_ = BasisType::Monomial;
  std::vector<Exponents> exponents_;
};

/// Affine map of the calibration box onto [-1, 1]^3: u = (p - center) / half_extent.
/// Part of the calibration: the coefficients are meaningless without it.
template <typename Scalar>
struct BoxNormalization {
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  Vector3 center = Vector3::Zero();
  Vector3 half_extent = Vector3::Ones();

  /// Box [lo, hi]; an axis of zero extent keeps half extent 1 so the map stays finite
  /// (a fit that needs that axis is then refused as rank-deficient).
  static BoxNormalization fromBox(const Vector3& lo, const Vector3& hi) {
    BoxNormalization n;
    n.center = (lo + hi) / Scalar(2);
    n.half_extent = (hi - lo) / Scalar(2);
    for (int i = 0; i < 3; ++i) {
      if (!(n.half_extent[i] > Scalar(0))) n.half_extent[i] = Scalar(1);
    }
    return n;
  }

  Vector3 normalise(const Vector3& p) const { return (p - center).cwiseQuotient(half_extent); }
  Vector3 denormalise(const Vector3& u) const { return center + u.cwiseProduct(half_extent); }

  template <typename Other>
  BoxNormalization<Other> cast() const {
    return {center.template cast<Other>(), half_extent.template cast<Other>()};
  }
};

}  // namespace emtc
