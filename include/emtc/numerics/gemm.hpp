// emtc: the dense matrix product C += alpha op(A) B of the fits' block reflectors. Eigen's product
// without -march is SSE2 (two doubles, no FMA); on a CPU with AVX2 and FMA it runs on packed
// operands through a register-tiled kernel instead: 8 x 4 tiles of four-double FMAs, or 8 x 8
// tiles of eight-double FMAs where the CPU has AVX-512. EMTC_NO_AVX2=1, a CPU without them, or a
// product too small to pay for the packing: Eigen's product, bit for bit as before.
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <vector>

#include "emtc/core/cpu_dispatch.hpp"
#include "emtc/detail/compiled.hpp"

#if EMTC_AVX2_DISPATCH
#include <immintrin.h>
#endif

namespace emtc {
namespace detail {

#if EMTC_AVX2_DISPATCH
/// op(A) (m x k) packed as 8-row strips: strip t, column l, row r at pa[(t k + l) 8 + r], zero
/// past m. op(A) = A, or A^T when `transposed` (then A is k x m).
inline void packStrips(const Eigen::Ref<const Eigen::MatrixXd>& a, bool transposed, long m, long k, std::vector<double>& pa) {
  const long strips = (m + 7) / 8;
  pa.assign(std::size_t(strips * k * 8), 0.0);
  for (long t = 0; t < strips; ++t) {
    const long rows = std::min<long>(8, m - t * 8);
    double* out = pa.data() + t * k * 8;
    if (transposed) {
      for (long r = 0; r < rows; ++r) {
        const double* col = a.data() + (t * 8 + r) * a.outerStride();  // A^T's row = A's column
        for (long l = 0; l < k; ++l) out[l * 8 + r] = col[l];
      }
    } else {
      for (long l = 0; l < k; ++l) {
        const double* col = a.data() + l * a.outerStride() + t * 8;
        for (long r = 0; r < rows; ++r) out[l * 8 + r] = col[r];
      }
    }
  }
}

/// op(B) (k x n) packed as panels of w columns: panel u, row l, column q at pb[(u k + l) w + q],
/// zero past n. op(B) = B, or B^T when `transposed` (then B is n x k).
inline void packPanels(const Eigen::Ref<const Eigen::MatrixXd>& b, bool transposed, long k, long n, long w, std::vector<double>& pb) {
  const long panels = (n + w - 1) / w;
  pb.assign(std::size_t(panels * k * w), 0.0);
  for (long u = 0; u < panels; ++u) {
    const long cols = std::min(w, n - u * w);
    double* out = pb.data() + u * k * w;
    if (transposed) {
      for (long l = 0; l < k; ++l) {
        const double* col = b.data() + l * b.outerStride() + u * w;  // B^T's column = B's row
        for (long q = 0; q < cols; ++q) out[l * w + q] = col[q];
      }
    } else {
      for (long q = 0; q < cols; ++q) {
        const double* col = b.data() + (u * w + q) * b.outerStride();
        for (long l = 0; l < k; ++l) out[l * w + q] = col[l];
      }
    }
  }
}

/// C's tile at (i0, j0), rows x cols of it inside C, += alpha acc (acc column-major, 8 rows);
/// `lower`: only the elements on or below C's diagonal.
inline void addTile(double* c, long ldc, long i0, long j0, long rows, long cols, const double* acc, double alpha, bool lower) {
  for (long q = 0; q < cols; ++q)
    for (long r = lower ? std::max<long>(0, j0 + q - i0) : 0; r < rows; ++r) c[(j0 + q) * ldc + i0 + r] += alpha * acc[q * 8 + r];
}

/// C (m x n, leading dimension ldc) += alpha op(A) op(B) on the packed operands (8-row strips,
/// 4-column panels); `lower`: C's lower triangle only (m = n), the tiles above it skipped.
/// Intrinsics, not the vector extensions, so that the FMAs do not depend on -ffp-contract.
__attribute__((target("avx2,fma"))) inline void gemmKernelAvx2(double* c, long ldc, long m, long n, long k, const double* pa, const double* pb,
                                                                double alpha, bool lower) {
  const __m256d al = _mm256_set1_pd(alpha);
  for (long j0 = 0; j0 < n; j0 += 4) {
    const double* pj = pb + (j0 / 4) * k * 4;
    for (long i0 = lower ? (j0 / 8) * 8 : 0; i0 < m; i0 += 8) {
      const double* pi = pa + (i0 / 8) * k * 8;
      __m256d l0 = _mm256_setzero_pd(), l1 = l0, l2 = l0, l3 = l0, h0 = l0, h1 = l0, h2 = l0, h3 = l0;
      for (long l = 0; l < k; ++l) {
        const __m256d x0 = _mm256_loadu_pd(pi + l * 8), x1 = _mm256_loadu_pd(pi + l * 8 + 4);
        const double* y = pj + l * 4;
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
      if (i0 + 8 <= m && j0 + 4 <= n && (!lower || i0 >= j0 + 4)) {
        for (int q = 0; q < 4; ++q) {
          double* col = c + (j0 + q) * ldc + i0;
          _mm256_storeu_pd(col, _mm256_fmadd_pd(al, lo[q], _mm256_loadu_pd(col)));
          _mm256_storeu_pd(col + 4, _mm256_fmadd_pd(al, hi[q], _mm256_loadu_pd(col + 4)));
        }
      } else {
        double t[4 * 8];
        for (int q = 0; q < 4; ++q) _mm256_storeu_pd(t + q * 8, lo[q]), _mm256_storeu_pd(t + q * 8 + 4, hi[q]);
        addTile(c, ldc, i0, j0, std::min<long>(8, m - i0), std::min<long>(4, n - j0), t, alpha, lower);
      }
    }
  }
}

/// The same with AVX-512: 8 x 8 tiles (8-column panels), eight accumulators of eight doubles.
__attribute__((target("avx512f,avx2,fma"))) inline void gemmKernelAvx512(double* c, long ldc, long m, long n, long k, const double* pa,
                                                                          const double* pb, double alpha, bool lower) {
  const __m512d al = _mm512_set1_pd(alpha);
  for (long j0 = 0; j0 < n; j0 += 8) {
    const double* pj = pb + (j0 / 8) * k * 8;
    for (long i0 = lower ? j0 : 0; i0 < m; i0 += 8) {
      const double* pi = pa + (i0 / 8) * k * 8;
      __m512d a0 = _mm512_setzero_pd(), a1 = a0, a2 = a0, a3 = a0, a4 = a0, a5 = a0, a6 = a0, a7 = a0;
      for (long l = 0; l < k; ++l) {
        const __m512d x = _mm512_loadu_pd(pi + l * 8);
        const double* y = pj + l * 8;
        a0 = _mm512_fmadd_pd(x, _mm512_set1_pd(y[0]), a0);
        a1 = _mm512_fmadd_pd(x, _mm512_set1_pd(y[1]), a1);
        a2 = _mm512_fmadd_pd(x, _mm512_set1_pd(y[2]), a2);
        a3 = _mm512_fmadd_pd(x, _mm512_set1_pd(y[3]), a3);
        a4 = _mm512_fmadd_pd(x, _mm512_set1_pd(y[4]), a4);
        a5 = _mm512_fmadd_pd(x, _mm512_set1_pd(y[5]), a5);
        a6 = _mm512_fmadd_pd(x, _mm512_set1_pd(y[6]), a6);
        a7 = _mm512_fmadd_pd(x, _mm512_set1_pd(y[7]), a7);
      }
      const __m512d acc[8] = {a0, a1, a2, a3, a4, a5, a6, a7};
      if (i0 + 8 <= m && j0 + 8 <= n && (!lower || i0 >= j0 + 8)) {
        for (int q = 0; q < 8; ++q) {
          double* col = c + (j0 + q) * ldc + i0;
          _mm512_storeu_pd(col, _mm512_fmadd_pd(al, acc[q], _mm512_loadu_pd(col)));
        }
      } else {
        double t[8 * 8];
        for (int q = 0; q < 8; ++q) _mm512_storeu_pd(t + q * 8, acc[q]);
        addTile(c, ldc, i0, j0, std::min<long>(8, m - i0), std::min<long>(8, n - j0), t, alpha, lower);
      }
    }
  }
}
#endif

/// Products below this many multiply-adds stay Eigen's (the packing would cost more than it saves).
inline constexpr long kGemmMinMultiplyAdds = 32 * 32 * 32;

}  // namespace detail

/// Whether the packed products run at all (AVX2 + FMA, and EMTC_NO_AVX2 unset); below
/// kGemmMinMultiplyAdds they are Eigen's even then.
inline bool packedProductsRun() {
#if EMTC_AVX2_DISPATCH
  return detail::cpuHasAvx2Fma();
#else
  return false;
#endif
}

namespace detail {
/// The packed product, or false where Eigen's is to be used.
inline bool packedProduct(Eigen::Ref<Eigen::MatrixXd> c, double alpha, const Eigen::Ref<const Eigen::MatrixXd>& a, bool a_transposed,
                          const Eigen::Ref<const Eigen::MatrixXd>& b, bool b_transposed, bool lower) {
#if EMTC_AVX2_DISPATCH
  const long m = c.rows(), n = c.cols(), k = a_transposed ? a.rows() : a.cols();
  if (!cpuHasAvx2Fma() || m * n * k < kGemmMinMultiplyAdds) return false;
  thread_local std::vector<double> pa, pb;  // kept: the fits multiply thousands of times
  packStrips(a, a_transposed, m, k, pa);
  if (cpuHasAvx512()) {
    packPanels(b, b_transposed, k, n, 8, pb);
    gemmKernelAvx512(c.data(), c.outerStride(), m, n, k, pa.data(), pb.data(), alpha, lower);
  } else {
    packPanels(b, b_transposed, k, n, 4, pb);
    gemmKernelAvx2(c.data(), c.outerStride(), m, n, k, pa.data(), pb.data(), alpha, lower);
  }
  return true;
#else
  (void)c, (void)alpha, (void)a, (void)a_transposed, (void)b, (void)b_transposed, (void)lower;
  return false;
#endif
}
}  // namespace detail

/// C += alpha op(A) B, op(A) = A or A^T (`transposed`); C must not overlap A or B. Column-major
/// operands with unit inner stride (any leading dimension). Eigen's product (for alpha = 1 and -1
/// the expressions `C += A B` and `C -= A B` themselves) where the packed one does not run.
EMTC_COMPILED_INLINE void addProduct(Eigen::Ref<Eigen::MatrixXd> c, double alpha, const Eigen::Ref<const Eigen::MatrixXd>& a,
                                     bool transposed, const Eigen::Ref<const Eigen::MatrixXd>& b);

/// The lower triangle of C (n x n) -= A B^T (A, B n x k); C's strict upper triangle is not
/// touched. C must not overlap A or B. Eigen's `C.triangularView<Lower>() -= A B^T` where the
/// packed product does not run.
EMTC_COMPILED_INLINE void subtractProductLower(Eigen::Ref<Eigen::MatrixXd> c, const Eigen::Ref<const Eigen::MatrixXd>& a,
                                               const Eigen::Ref<const Eigen::MatrixXd>& b);

// The products: here header-only, in src/fitting/numerics.cpp under EMTC_FITTING_COMPILED
// (emtc/detail/compiled.hpp).
#if !defined(EMTC_FITTING_COMPILED) || defined(EMTC_DEFINE_NUMERICS)
EMTC_COMPILED_INLINE void addProduct(Eigen::Ref<Eigen::MatrixXd> c, double alpha, const Eigen::Ref<const Eigen::MatrixXd>& a,
                                     bool transposed, const Eigen::Ref<const Eigen::MatrixXd>& b) {
  if (c.size() == 0 || detail::packedProduct(c, alpha, a, transposed, b, false, false)) return;
  auto eigen = [&](const auto& product) {
    if (alpha == 1) c.noalias() += product;
    else if (alpha == -1) c.noalias() -= product;
    else c.noalias() += alpha * product;
  };
  if (transposed) eigen(a.transpose() * b);
  else eigen(a * b);
}

EMTC_COMPILED_INLINE void subtractProductLower(Eigen::Ref<Eigen::MatrixXd> c, const Eigen::Ref<const Eigen::MatrixXd>& a,
                                               const Eigen::Ref<const Eigen::MatrixXd>& b) {
  if (c.size() == 0 || detail::packedProduct(c, -1, a, false, b, true, true)) return;
  c.triangularView<Eigen::Lower>() -= a * b.transpose();
}
#endif

}  // namespace emtc
