#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "emtc/numerics/cholesky.hpp"

namespace {

// Whether InPlaceCholesky runs the AVX2 kernel here (otherwise it is Eigen's LLT).
bool avx2Kernel() {
#if EMTC_AVX2_DISPATCH
  return emtc::detail::cpuHasAvx2Fma();
#else
  return false;
#endif
}

// A symmetric positive definite n x n matrix with eigenvalues spread over about 1e4.
Eigen::MatrixXd spd(long n, unsigned seed) {
  std::mt19937 g(seed);
  std::normal_distribution<double> normal;
  Eigen::MatrixXd x(n, n + 3);
  for (long i = 0; i < x.size(); ++i) x.data()[i] = normal(g);
  Eigen::MatrixXd a = x * x.transpose() / double(n);
  a.diagonal().array() += 1e-3;
  return a;
}

}  // namespace

// The sizes straddle the kernel's 8 x 4 tiles and its 64-column panels.
TEST(Cholesky, FactorsAsEigensLltToRoundingAtEverySizeAroundItsTilesAndPanels) {
  for (long n : {1L, 2L, 3L, 4L, 5L, 7L, 8L, 9L, 12L, 31L, 63L, 64L, 65L, 71L, 127L, 128L, 129L, 200L, 333L}) {
    const Eigen::MatrixXd a = spd(n, unsigned(n));
    Eigen::MatrixXd e = a, f = a;
    const Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> eigen(e);
    const emtc::InPlaceCholesky ours(f);
    ASSERT_EQ(eigen.info(), Eigen::Success);
    ASSERT_TRUE(ours.ok()) << "n " << n;
    const Eigen::MatrixXd le = e.triangularView<Eigen::Lower>(), lf = f.triangularView<Eigen::Lower>();
    // The strict upper triangle is the input's, bit for bit.
    for (long j = 1; j < n; ++j)
      for (long i = 0; i < j; ++i) ASSERT_EQ(f(i, j), a(i, j)) << "n " << n << " (" << i << ", " << j << ")";
    // L L^T = A to rounding (backward stable), and L is Eigen's to rounding (A is well conditioned).
    EXPECT_LE((lf * lf.transpose() - a).cwiseAbs().maxCoeff(), 1e-13 * a.cwiseAbs().maxCoeff()) << "n " << n;
    EXPECT_LE((lf - le).cwiseAbs().maxCoeff(), 1e-12 * le.cwiseAbs().maxCoeff()) << "n " << n;
    const Eigen::MatrixXd b = spd(n + 6, 7u * unsigned(n)).topLeftCorner(n, 6);
    const Eigen::MatrixXd xe = eigen.solve(b), xf = ours.solve(b);
    EXPECT_LE((xf - xe).norm(), 1e-9 * xe.norm()) << "n " << n;
    EXPECT_NEAR(ours.rcond(), eigen.rcond(), 1e-9 * eigen.rcond()) << "n " << n;
    if (!avx2Kernel()) {  // Eigen's own code: the same bits
      EXPECT_EQ(lf, le) << "n " << n;
      EXPECT_EQ(ours.rcond(), eigen.rcond()) << "n " << n;
    }
  }
}

TEST(Cholesky, FactorsABlockInPlaceAndLeavesTheRestOfItsMatrix) {
  // fitRbf factorises the bottom-right corner of a larger matrix (outer stride > rows).
  const long n = 150, m = 171;
  Eigen::MatrixXd big = Eigen::MatrixXd::Constant(m, m, 7.25);
  const Eigen::MatrixXd a = spd(n, 3);
  big.bottomRightCorner(n, n) = a;
  Eigen::MatrixXd before = big;
  Eigen::Ref<Eigen::MatrixXd> corner = big.bottomRightCorner(n, n);
  const emtc::InPlaceCholesky chol(corner);
  ASSERT_TRUE(chol.ok());
  EXPECT_EQ(big.topRows(m - n), before.topRows(m - n));
  EXPECT_EQ(big.leftCols(m - n), before.leftCols(m - n));
  const Eigen::MatrixXd l = big.bottomRightCorner(n, n).triangularView<Eigen::Lower>();
  EXPECT_LE((l * l.transpose() - a).cwiseAbs().maxCoeff(), 1e-13 * a.cwiseAbs().maxCoeff());
  const Eigen::VectorXd x = Eigen::VectorXd::LinSpaced(n, -1, 2);
  EXPECT_LE((chol.solve(a * x) - x).norm(), 1e-10 * x.norm());
}

TEST(Cholesky, RefusesAMatrixThatIsNotPositiveDefiniteWhereverItsBadPivotFalls) {
  // A rank-deficient Gram matrix minus a little: indefinite, its first non-positive pivot in the
  // first panel (n 20), and past it (n 150: rank 100, so the pivot falls in the second panel).
  for (long n : {20L, 150L}) {
    std::mt19937 g(5);
    std::normal_distribution<double> normal;
    Eigen::MatrixXd x(n, n * 2 / 3);
    for (long i = 0; i < x.size(); ++i) x.data()[i] = normal(g);
    Eigen::MatrixXd a = x * x.transpose();
    a.diagonal().array() -= 1e-6;
    Eigen::MatrixXd e = a, f = a;
    const Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> eigen(e);
    const emtc::InPlaceCholesky ours(f);
    EXPECT_NE(eigen.info(), Eigen::Success) << "n " << n;
    EXPECT_FALSE(ours.ok()) << "n " << n;
    EXPECT_EQ(ours.rcond(), 0) << "n " << n;
  }
  // A NaN pivot is refused too (where the AVX2 kernel runs; Eigen's LLT passes it on, and a fit
  // then refuses the non-finite solution).
  Eigen::MatrixXd a = spd(80, 9);
  a(70, 70) = std::numeric_limits<double>::quiet_NaN();
  const emtc::InPlaceCholesky ours(a);
  if (avx2Kernel()) EXPECT_FALSE(ours.ok());
  else EXPECT_FALSE(ours.ok() && ours.solve(Eigen::VectorXd::Ones(80)).allFinite());
}

// The AVX-512 trailing update (8 x 8 tiles) against the AVX2 one (8 x 4): the same chain of fused
// multiply-adds for every element, so the same bits, at sizes around both tiles; the strict upper
// triangle and everything past s untouched.
TEST(Cholesky, TheAvx512TrailingUpdateGivesTheAvx2OnesBits) {
#if EMTC_AVX2_DISPATCH
  if (!emtc::detail::cpuHasAvx512()) GTEST_SKIP() << "this CPU (or EMTC_NO_AVX512) has no AVX-512 kernel to compare";
  std::mt19937 g(5);
  std::normal_distribution<double> normal;
  for (long s : {1L, 3L, 4L, 5L, 8L, 9L, 12L, 13L, 16L, 61L, 100L}) {
    for (long b : {1L, 7L, 64L}) {
      const long strips = (s + 7) / 8, ld = s + 3;
      std::vector<double> packed(std::size_t(strips * b * 8), 0.0);
      for (long t = 0; t < strips; ++t)
        for (long l = 0; l < b; ++l)
          for (long r = 0; r < 8 && t * 8 + r < s; ++r) packed[std::size_t((t * b + l) * 8 + r)] = normal(g);
      std::vector<double> c(std::size_t(ld * s));
      for (double& v : c) v = normal(g);
      std::vector<double> c2 = c, c512 = c;
      emtc::detail::choleskyTrailingUpdateAvx2(c2.data(), ld, s, b, packed.data());
      emtc::detail::choleskyTrailingUpdateAvx512(c512.data(), ld, s, b, packed.data());
      long changed = 0;
      for (std::size_t k = 0; k < c.size(); ++k) {
        ASSERT_EQ(c512[k], c2[k]) << "s " << s << " b " << b << " element " << k;
        const long col = long(k) / ld, row = long(k) % ld;
        if (row < col || row >= s) {
          ASSERT_EQ(c512[k], c[k]) << "s " << s << " b " << b << ": outside the lower triangle, element " << k;
        }
        changed += c512[k] != c[k];
      }
      EXPECT_EQ(changed, s * (s + 1) / 2) << "s " << s << " b " << b;  // every element of the lower triangle updated
    }
  }
#else
  GTEST_SKIP() << "no AVX dispatch in this build";
#endif
}
