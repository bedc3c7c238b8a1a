// emtc: the Cholesky factorisation A = L L^T of a symmetric positive definite matrix, in place on
// its lower triangle, for the fits whose cost it is (the RBF's reduced system, the Gaussian
// process's correlation matrix). Eigen's LLT without -march is SSE2 (two doubles, no FMA); on a
// CPU with AVX2 and FMA a blocked right-looking factorisation runs instead, its trailing update
// (n^3/3 of the n^3/3 + O(n^2 b) flops) an 8 x 4 register-tiled kernel on a packed panel
// (four-double FMAs), or where the CPU has AVX-512 an 8 x 8 one (eight-double FMAs, the same bits).
// EMTC_NO_AVX2=1, or a CPU without them: Eigen's LLT, bit for bit as before.
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <optional>
#include <vector>

#include "emtc/core/cpu_dispatch.hpp"
#include "emtc/detail/compiled.hpp"
#include "emtc/numerics/gemm.hpp"

#if EMTC_AVX2_DISPATCH
#include <immintrin.h>
#endif

namespace emtc {
namespace detail {

#if EMTC_AVX2_DISPATCH
/// Columns per panel: the packed panel of 8-row strips (rows x 64 x 8 bytes) stays in L2.
inline constexpr long kCholeskyPanel = 64;

/// C[0..s) x [0..s), lower triangle, -= P P^T, where P (s x b) is packed as 8-row strips
/// (strip t, column l, row r at packed[(t * b + l) * 8 + r], zero past s). Intrinsics, not the
/// vector extensions, so that the FMAs do not depend on the compiler's -ffp-contract.
__attribute__((target("avx2,fma"))) inline void choleskyTrailingUpdateAvx2(double* c, long ld, long s, long b, const double* packed) {
  for (long j0 = 0; j0 < s; j0 += 4) {
    const double* pj = packed + (j0 / 8) * b * 8 + j0 % 8;
    for (long i0 = (j0 / 8) * 8; i0 < s; i0 += 8) {
      const double* pi = packed + (i0 / 8) * b * 8;
      // Eight accumulators, written out: at -O2 a loop over them would keep them in memory.
      __m256d l0 = _mm256_setzero_pd(), l1 = l0, l2 = l0, l3 = l0, h0 = l0, h1 = l0, h2 = l0, h3 = l0;
      for (long l = 0; l < b; ++l) {
        const double* x = pi + l * 8;
        const double* y = pj + l * 8;
        const __m256d x0 = _mm256_loadu_pd(x), x1 = _mm256_loadu_pd(x + 4);
        __m256d yq = _mm256_broadcast_sd(y);
        l0 = _mm256_fmadd_pd(x0, yq, l0), h0 = _mm256_fmadd_pd(x1, yq, h0);
        yq = _mm256_broadcast_sd(y + 1);
        l1 = _mm256_fmadd_pd(x0, yq, l1), h1 = _mm256_fmadd_pd(x1, yq, h1);
        yq = _mm256_broadcast_sd(y + 2);
        l2 = _mm256_fmadd_pd(x0, yq, l2), h2 = _mm256_fmadd_pd(x1, yq, h2);
        yq = _mm256_broadcast_sd(y + 3);
        l3 = _mm256_fmadd_pd(x0, yq, l3), h3 = _mm256_fmadd_pd(x1, yq, h3);
      }
      const __m256d lo[4] = {l0, l1, l2, l3}, hi[4] = {h0, h1, h2, h3};
      if (i0 >= j0 + 4 && i0 + 8 <= s && j0 + 4 <= s) {  // wholly below the diagonal and inside
        for (int q = 0; q < 4; ++q) {
          double* col = c + (j0 + q) * ld + i0;
          _mm256_storeu_pd(col, _mm256_sub_pd(_mm256_loadu_pd(col), lo[q]));
          _mm256_storeu_pd(col + 4, _mm256_sub_pd(_mm256_loadu_pd(col + 4), hi[q]));
        }
      } else {  // on the diagonal or at the edge: only the lower triangle's elements inside
        double t[4][8];
        for (int q = 0; q < 4; ++q) _mm256_storeu_pd(t[q], lo[q]), _mm256_storeu_pd(t[q] + 4, hi[q]);
        for (int q = 0; q < 4 && j0 + q < s; ++q)
          for (long r = std::max(i0, j0 + q); r < std::min(i0 + 8, s); ++r) c[(j0 + q) * ld + r] -= t[q][r - i0];
      }
    }
  }
}

/// The same update with AVX-512: an 8 x 8 tile, one 8-double vector of the strip times eight
/// broadcast columns a step, eight accumulators. Each element is the same chain of fused
/// multiply-adds over l as in the AVX2 kernel, so the two give the same bits.
// (For 8-wide panels the product's packed B is the strips' own layout, and fma(-1, acc, c) rounds
// as c - acc does: the lower-triangle packed product is this update exactly.)
inline void choleskyTrailingUpdateAvx512(double* c, long ld, long s, long b, const double* packed) {
  gemmKernelAvx512(c, ld, s, s, b, packed, packed, -1.0, true);
}

/// Blocked right-looking Cholesky of the n x n matrix at a (column-major, leading dimension ld),
/// lower triangle in place; the strict upper triangle is not touched. False at the first pivot
/// that is not positive (or NaN), the matrix then partly overwritten, as Eigen's LLT leaves it.
__attribute__((target("avx2,fma"))) inline bool choleskyInPlaceAvx2(double* a, long n, long ld) {
  std::vector<double> packed;
  for (long k = 0; k < n; k += kCholeskyPanel) {
    const long b = std::min(kCholeskyPanel, n - k), s = n - k - b;
    double* d = a + k * ld + k;
    // The diagonal block, unblocked (right-looking within it).
    for (long j = 0; j < b; ++j) {
      double* cj = d + j * ld;
      if (!(cj[j] > 0)) return false;
      const double djj = std::sqrt(cj[j]);
      cj[j] = djj;
      const double inv = 1 / djj;
      for (long i = j + 1; i < b; ++i) cj[i] *= inv;
      for (long q = j + 1; q < b; ++q) {
        double* cq = d + q * ld;
        const double f = cj[q];
        for (long i = q; i < b; ++i) cq[i] -= cj[i] * f;
      }
    }
    if (s == 0) break;
    // The panel below it: L21 = A21 L11^-T, column by column, then packed as 8-row strips.
    // (Solving it in blocks of rows that stay in L1 was measured no faster.)
    double* p = d + b;  // A21, s x b
    for (long j = 0; j < b; ++j) {
      double* cj = p + j * ld;
      for (long l = 0; l < j; ++l) {
        const double f = d[l * ld + j];
        const double* cl = p + l * ld;
        for (long i = 0; i < s; ++i) cj[i] -= cl[i] * f;
      }
      const double inv = 1 / d[j * ld + j];
      for (long i = 0; i < s; ++i) cj[i] *= inv;
    }
    packStrips(Eigen::Map<const Eigen::MatrixXd, 0, Eigen::OuterStride<>>(p, s, b, Eigen::OuterStride<>(ld)), false, s, b, packed);
    if (cpuHasAvx512()) choleskyTrailingUpdateAvx512(d + b * ld + b, ld, s, b, packed.data());
    else choleskyTrailingUpdateAvx2(d + b * ld + b, ld, s, b, packed.data());
  }
  return true;
}
#endif

}  // namespace detail

/// A = L L^T of a symmetric positive definite matrix, factorised in place on the lower triangle of
/// the matrix it is given (which must outlive it): solve, the reciprocal condition estimate in the
/// 1-norm and L itself, as Eigen's LLT<Ref<MatrixXd>> gives them, whose code it is without AVX2.
class InPlaceCholesky {
 public:
  using MatrixType = Eigen::MatrixXd;  // for Eigen's condition estimator
  using Scalar = double;
  using RealScalar = double;
  using Ref = Eigen::Ref<Eigen::MatrixXd>;

  explicit InPlaceCholesky(Ref a);

  /// Whether A was positive definite (every pivot positive).
  bool ok() const { return ok_; }
  long rows() const { return a_.rows(); }
  long cols() const { return a_.cols(); }
  /// L, the lower triangle of the matrix given.
  auto matrixL() const { return a_.triangularView<Eigen::Lower>(); }

  /// A^-1 b.
  template <typename Rhs>
  typename Rhs::PlainObject solve(const Eigen::MatrixBase<Rhs>& b) const {
    if (eigen_) return eigen_->solve(b);
    typename Rhs::PlainObject x = b;  // a vector stays one: the triangular solves' vector kernel
    matrixL().solveInPlace(x);
    matrixL().adjoint().solveInPlace(x);
    return x;
  }
  /// Symmetric: for Eigen's estimator, which solves with A^T too.
  const InPlaceCholesky& adjoint() const { return *this; }

  /// An estimate of 1 / (|A|_1 |A^-1|_1), Eigen's (Hager and Higham's estimator); 0 when not ok.
  double rcond() const;

 private:
  Ref a_;
  std::optional<Eigen::LLT<Ref>> eigen_;
  double l1_norm_ = 0;
  bool ok_ = false;
};

// The factorisation and the estimate: here header-only, in src/fitting/numerics.cpp under
// EMTC_FITTING_COMPILED (emtc/detail/compiled.hpp).
#if !defined(EMTC_FITTING_COMPILED) || defined(EMTC_DEFINE_NUMERICS)
EMTC_COMPILED_INLINE InPlaceCholesky::InPlaceCholesky(Ref a) : a_(a) {
#if EMTC_AVX2_DISPATCH
  if (detail::cpuHasAvx2Fma()) {
    const long n = a_.rows();
    // The 1-norm of the symmetric matrix from its lower triangle, before it is overwritten.
    l1_norm_ = 0;
    for (long c = 0; c < n; ++c)
      l1_norm_ = std::max(l1_norm_, a_.col(c).tail(n - c).lpNorm<1>() + a_.row(c).head(c).lpNorm<1>());
    ok_ = detail::choleskyInPlaceAvx2(a_.data(), n, a_.outerStride());
    return;
  }
#endif
  eigen_.emplace(a_);
  ok_ = eigen_->info() == Eigen::Success;
}

EMTC_COMPILED_INLINE double InPlaceCholesky::rcond() const {
  if (!ok_) return 0;
  if (eigen_) return eigen_->rcond();
  return Eigen::internal::rcond_estimate_helper(l1_norm_, *this);
}
#endif

}  // namespace emtc
