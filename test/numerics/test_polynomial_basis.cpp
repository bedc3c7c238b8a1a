#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>

#include "emtc/core/random.hpp"
#include "emtc/numerics/polynomial_basis.hpp"
#include "emtc/core/statistics.hpp"

using emtc::PolynomialBasis;

TEST(PolynomialBasis, TermCountIsTheSeedsFormula) {
  // The seed: order 2 has n = 10 terms. n = (r+1)(r+2)(r+3)/6.
  const int expected[] = {1, 4, 10, 20, 35, 56, 84, 120, 165, 220, 286};
  for (int r = 0; r <= emtc::kMaxOrder; ++r) {
    PolynomialBasis b(r);
    EXPECT_EQ(b.size(), expected[r]) << "order " << r;
    EXPECT_EQ(emtc::termCount(r), expected[r]);
    // Every term unique, of total degree <= r, graded (degree never decreases).
    std::set<emtc::Exponents> seen;
    int last_degree = 0;
    for (const auto& e : b.exponents()) {
      const int degree = e[0] + e[1] + e[2];
      EXPECT_LE(degree, r);
      EXPECT_GE(degree, last_degree);
      last_degree = degree;
      EXPECT_TRUE(seen.insert(e).second);
    }
  }
}

TEST(PolynomialBasis, RefusesOrdersOutsideRange) {
  EXPECT_THROW(PolynomialBasis(-1), emtc::FitError);
  EXPECT_THROW(PolynomialBasis(emtc::kMaxOrder + 1), emtc::FitError);
}

TEST(PolynomialBasis, EvaluatesMonomialsLikeStdPow) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int r : {0, 1, 3, 5, 10}) {
    PolynomialBasis b(r);
    for (int trial = 0; trial < 20; ++trial) {
      const Eigen::Vector3d x = emtc::drawVector3(u, rng);
      const auto phi = b.evaluate(x);
      for (int j = 0; j < b.size(); ++j) {
        const auto& e = b.exponents()[j];
        const double want = std::pow(x.x(), e[0]) * std::pow(x.y(), e[1]) * std::pow(x.z(), e[2]);
        EXPECT_NEAR(phi[j], want, 1e-15) << "order " << r << " term " << j;
      }
    }
  }
}

TEST(BoxNormalization, MapsTheBoxOntoUnitCubeAndKeepsFlatAxesFinite) {
  const auto n = emtc::BoxNormalization<double>::fromBox({-4, 2, 1}, {4, 8, 1});
  EXPECT_TRUE(n.normalise({-4, 2, 1}).isApprox(Eigen::Vector3d(-1, -1, 0)));
  EXPECT_TRUE(n.normalise({4, 8, 1}).isApprox(Eigen::Vector3d(1, 1, 0)));
  EXPECT_EQ(n.half_extent.z(), 1.0);  // zero-extent axis
}

TEST(Statistics, SummaryMatchesHandComputedValues) {
  // {1,2,3,4}: mean 2.5, population std sqrt(1.25), rms sqrt(7.5), p95 at rank 2.85 -> 3.85.
  const emtc::Summary s = emtc::summarise(std::vector<double>{4, 1, 3, 2});
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.std, std::sqrt(1.25));
  EXPECT_DOUBLE_EQ(s.rms, std::sqrt(7.5));
  EXPECT_DOUBLE_EQ(s.min, 1);
  EXPECT_DOUBLE_EQ(s.max, 4);
  EXPECT_NEAR(s.p95, 3.85, 1e-15);
  const emtc::Summary one = emtc::summarise(std::vector<double>{0.5});
  EXPECT_EQ(one.p95, 0.5);
  EXPECT_EQ(one.std, 0.0);
}

TEST(LegendreBasis, TermsAreProductsOfLegendrePolynomials) {
  // P0 = 1, P1 = u, P2 = (3u^2 - 1)/2, P3 = (5u^3 - 3u)/2, P4 = (35u^4 - 30u^2 + 3)/8, written out.
  auto legendre = [](int k, double u) {
    switch (k) {
      case 0: return 1.0;
      case 1: return u;
      case 2: return (3 * u * u - 1) / 2;
      case 3: return (5 * u * u * u - 3 * u) / 2;
      default: return (35 * std::pow(u, 4) - 30 * u * u + 3) / 8;
    }
  };
  PolynomialBasis b(4, emtc::BasisType::Legendre);
  EXPECT_EQ(b.type(), emtc::BasisType::Legendre);
  EXPECT_EQ(b.size(), 35);
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector3d x = emtc::drawVector3(u, rng);
    const auto phi = b.evaluate(x);
    for (int j = 0; j < b.size(); ++j) {
      const auto& e = b.exponents()[j];
      EXPECT_NEAR(phi[j], legendre(e[0], x.x()) * legendre(e[1], x.y()) * legendre(e[2], x.z()), 1e-14);
    }
  }
}
