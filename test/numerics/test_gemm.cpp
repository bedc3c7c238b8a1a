// The fits' packed matrix products (numerics/gemm.hpp) against Eigen's: every shape around the
// kernels' 8 x 4 and 8 x 8 tiles, A transposed or not, C a block of a larger matrix; the
// lower-triangle update leaves the strict upper triangle as it was.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <random>
#include <string>

#include "emtc/numerics/gemm.hpp"

namespace {

Eigen::MatrixXd randomMatrix(long rows, long cols, std::mt19937& g) {
  std::normal_distribution<double> normal;
  Eigen::MatrixXd x(rows, cols);
  for (long i = 0; i < x.size(); ++i) x.data()[i] = normal(g);
  return x;
}

}  // namespace

TEST(Gemm, AddsTheProductAsEigensToRoundingAtEveryShapeAroundItsTiles) {
  std::mt19937 g(3);
  for (long m : {1L, 7L, 8L, 9L, 31L, 33L, 64L, 100L})
    for (long n : {1L, 3L, 4L, 5L, 8L, 9L, 40L})
      for (long k : {1L, 5L, 32L, 70L})
        for (bool transposed : {false, true})
          for (double alpha : {1.0, -1.0, -0.5}) {
            const Eigen::MatrixXd a = transposed ? randomMatrix(k, m, g) : randomMatrix(m, k, g), b = randomMatrix(k, n, g);
            const Eigen::MatrixXd c = randomMatrix(m + 2, n + 1, g);
            Eigen::MatrixXd want = c, got = c;
            const Eigen::MatrixXd op = transposed ? Eigen::MatrixXd(a.transpose()) : a;
            want.topLeftCorner(m, n) += alpha * (op * b);
            emtc::addProduct(got.topLeftCorner(m, n), alpha, a, transposed, b);
            const std::string what = std::to_string(m) + " x " + std::to_string(k) + " x " + std::to_string(n) + (transposed ? " A^T" : "");
            // Each element is a sum of k products of unit normals: rounding of order k eps.
            EXPECT_LE((got - want).cwiseAbs().maxCoeff(), 1e-14 * double(k + 1)) << what;
            // Outside the block: untouched.
            EXPECT_EQ(got.bottomRows(2), c.bottomRows(2)) << what;
            EXPECT_EQ(got.rightCols(1), c.rightCols(1)) << what;
          }
}

TEST(Gemm, TheLowerTriangleUpdateIsEigensAndLeavesTheUpperTriangle) {
  std::mt19937 g(4);
  for (long n : {1L, 7L, 8L, 9L, 17L, 64L, 65L, 130L})
    for (long k : {1L, 9L, 64L}) {
      const Eigen::MatrixXd a = randomMatrix(n, k, g), b = randomMatrix(n, k, g), c = randomMatrix(n, n, g);
      Eigen::MatrixXd want = c, got = c;
      want.triangularView<Eigen::Lower>() -= a * b.transpose();
      emtc::subtractProductLower(got, a, b);
      EXPECT_LE((got - want).cwiseAbs().maxCoeff(), 1e-14 * double(k + 1)) << n << " " << k;
      for (long j = 1; j < n; ++j)
        for (long i = 0; i < j; ++i) ASSERT_EQ(got(i, j), c(i, j)) << n << " " << k << " (" << i << ", " << j << ")";
    }
}

// Where the packed products do not run (EMTC_NO_AVX2=1, test_gemm_portable), they are Eigen's own
// expressions: the same bits.
TEST(Gemm, WithoutThePackedKernelsTheProductsAreEigensBitForBit) {
  if (emtc::packedProductsRun()) GTEST_SKIP() << "the packed kernels run here (test_gemm_portable checks this)";
  std::mt19937 g(5);
  const Eigen::MatrixXd a = randomMatrix(90, 40, g), b = randomMatrix(40, 50, g), c = randomMatrix(90, 50, g);
  Eigen::MatrixXd want = c, got = c;
  want.noalias() -= a * b;
  emtc::addProduct(got, -1, a, false, b);
  EXPECT_EQ(got, want);
  const Eigen::MatrixXd d = randomMatrix(90, 90, g), e = randomMatrix(90, 40, g);
  Eigen::MatrixXd lw = d, lg = d;
  lw.triangularView<Eigen::Lower>() -= a * e.transpose();
  emtc::subtractProductLower(lg, a, e);
  EXPECT_EQ(lg, lw);
}
