// The batch path (calibration/batch.hpp) gives what the single-pose path gives, reading by
// reading: every order and basis, rotvec and no orientation, blocks cut anywhere, in place,
// error rotations past the series' range, and every out-of-volume policy.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "emtc/calibration/calibration.hpp"
#include "emtc/core/random.hpp"

using namespace emtc;

namespace {

// A polynomial calibration with random coefficients over the box [-2, 3] x [4, 6] x [-1, 1]:
// corrections up to `position` in length and about `rotation` rad per axis.
template <typename Scalar>
Calibration<Scalar> randomCalibration(int order, BasisType basis, RotationMode mode, std::mt19937& rng, double rotation = 0.1,
                                      double position = 0.05) {
  std::uniform_real_distribution<double> u(-1, 1);
  const PolynomialBasis b(order, basis);
  typename Calibration<Scalar>::Coefficients c(b.size(), 6);
  for (int j = 0; j < b.size(); ++j)
    for (int o = 0; o < 6; ++o) c(j, o) = Scalar((o < 3 ? position : rotation) * u(rng) / double(1 + j));
  const auto n = BoxNormalization<Scalar>::fromBox({-2, 4, -1}, {3, 6, 1});
  return Calibration<Scalar>::polynomial(order, mode, LengthUnit::Metre, n, c, basis);
}

template <typename Scalar>
std::vector<Pose<Scalar>> readings(std::size_t n, std::mt19937& rng, double spill = 0) {
  std::uniform_real_distribution<double> u(0, 1), s(-1, 1);
  std::vector<Pose<Scalar>> q(n);
  for (auto& p : q) {
    // spill > 0: some readings fall outside the box by up to that fraction of it
    const Eigen::Vector3d d = emtc::drawVector3(u, rng);
    p.position = Eigen::Vector3d(-2 + 5 * (d.x() * (1 + 2 * spill) - spill), 4 + 2 * (d.y() * (1 + 2 * spill) - spill),
                                 -1 + 2 * (d.z() * (1 + 2 * spill) - spill)).cast<Scalar>();
    p.orientation = emtc::drawQuaternion(s, rng).normalized().cast<Scalar>();
  }
  return q;
}

// Relative to the magnitude (positions of a few metres, unit quaternions): 1e-12 in double.
template <typename Scalar>
void expectSame(const Pose<Scalar>& a, const Pose<Scalar>& b, double tol, const std::string& what) {
  const double scale = std::max(1.0, double(b.position.norm()));
  EXPECT_LE(double((a.position - b.position).norm()), tol * scale) << what;
  // q and -q are the same rotation, but both paths pick the same sign: compare the coefficients.
  EXPECT_LE(double((a.orientation.coeffs() - b.orientation.coeffs()).norm()), tol) << what;
}

}  // namespace

TEST(ExpRotation, TheSeriesIsTheTrigonometryToRoundingBelowOneRadian) {
  for (double theta = 0; theta < 1; theta += 1e-3) {
    double re = 0, k = 0;
    expRotationSeries<double>(theta * theta, re, k);
    EXPECT_NEAR(re, std::cos(theta / 2), 2e-16) << theta;
    EXPECT_NEAR(k, theta > 0 ? std::sin(theta / 2) / theta : 0.5, 2e-16) << theta;
  }
}

TEST(BatchCorrection, EqualsTheSinglePosePathForEveryOrderBasisAndMode) {
  std::mt19937 rng(7);
  for (BasisType basis : {BasisType::Monomial, BasisType::Legendre}) {
    for (RotationMode mode : {RotationMode::RotVec, RotationMode::None, RotationMode::Euler}) {
      for (int order = 0; order <= kMaxOrder; ++order) {
        const Calibrationd cal = randomCalibration<double>(order, basis, mode, rng);
        // Sizes around the block of 32, and none at all.
        for (std::size_t n : {std::size_t(0), std::size_t(1), std::size_t(31), std::size_t(32), std::size_t(33), std::size_t(100)}) {
          const auto in = readings<double>(n, rng);
          std::vector<Posed> out(n);
          cal.correct(in.data(), out.data(), n);
          for (std::size_t i = 0; i < n; ++i) {
            expectSame(out[i], cal.correct(in[i]), 1e-12, std::string(toString(basis)) + " order " + std::to_string(order) + " i " + std::to_string(i));
          }
        }
      }
    }
  }
}

TEST(BatchCorrection, InPlaceAndPastTheSeriesRangeAndInFloat) {
  std::mt19937 rng(8);
  // Error rotations of 1 + 0.6 u_x rad about x, plus a little of everything: lanes with
  // |r| >= 1 rad (about half) take the trigonometric path.
  const Calibrationd small = randomCalibration<double>(3, BasisType::Monomial, RotationMode::RotVec, rng);
  Calibrationd::Coefficients c = small.coefficients();
  c(0, 3) += 1.0;
  c(1, 3) += 0.6;  // term 1 is u_x
  const Calibrationd big = Calibrationd::polynomial(3, RotationMode::RotVec, LengthUnit::Metre, small.normalization(), c);
  auto in = readings<double>(200, rng);
  int past = 0;
  for (const Posed& p : in) past += big.errorAt(p.position).tail<3>().squaredNorm() >= 1;
  ASSERT_GT(past, 20);  // the case is exercised
  ASSERT_LT(past, 180);  // and mixed with lanes inside the series' range
  std::vector<Posed> expected;
  for (const Posed& p : in) expected.push_back(big.correct(p));
  big.correct(in.data(), in.data(), in.size());  // in place
  for (std::size_t i = 0; i < in.size(); ++i) expectSame(in[i], expected[i], 1e-12, "in place, i " + std::to_string(i));

  const Calibrationf f = randomCalibration<double>(5, BasisType::Legendre, RotationMode::RotVec, rng).cast<float>();
  const auto qf = readings<float>(77, rng);
  std::vector<Posef> of(qf.size());
  f.correct(qf.data(), of.data(), qf.size());
  for (std::size_t i = 0; i < qf.size(); ++i) expectSame(of[i], f.correct(qf[i]), 2e-6, "float, i " + std::to_string(i));
}

TEST(BatchCorrection, UnderEveryOutOfVolumePolicyEqualsTheSinglePosePath) {
  std::mt19937 rng(9);
  const Calibrationd cal = randomCalibration<double>(3, BasisType::Monomial, RotationMode::RotVec, rng);
  // Mostly inside, a fifth outside: blocks with and without readings outside.
  auto in = readings<double>(64, rng);
  const auto outside = readings<double>(40, rng, 0.5);
  in.insert(in.end(), outside.begin(), outside.end());
  int n_outside = 0;
  for (const Posed& p : in) n_outside += !cal.inVolume(p.position);
  ASSERT_GT(n_outside, 5);
  for (OutOfVolume policy : {OutOfVolume::Clamp, OutOfVolume::Extrapolate, OutOfVolume::Passthrough, OutOfVolume::Drop}) {
    std::vector<Correction<double>> out(in.size());
    cal.correct(in.data(), out.data(), in.size(), policy);
    for (std::size_t i = 0; i < in.size(); ++i) {
      const Correction<double> one = cal.correct(in[i], policy);
      const std::string what = std::string(toString(policy)) + " i " + std::to_string(i);
      EXPECT_EQ(out[i].inside, one.inside) << what;
      EXPECT_EQ(out[i].kept, one.kept) << what;
      expectSame(out[i].pose, one.pose, 1e-12, what);
    }
  }
}

// Every compiled kernel, whichever the CPU would be given: the SSE2 one always, the AVX2 + FMA and
// AVX-512 ones where the CPU has them (the dispatch picks the widest; FMA rounds once where SSE2
// rounds twice); double and float, a whole block and a part of one (float reads and writes eight
// readings at a time by transposition, the rest one by one).
template <typename Scalar>
void expectEveryKernelGivesTheSinglePoseResult(double tol) {
  std::mt19937 rng(10);
  for (int order : {1, 3, 6}) {
    const Calibration<Scalar> cal = randomCalibration<double>(order, BasisType::Legendre, RotationMode::RotVec, rng).template cast<Scalar>();
    const auto in = readings<Scalar>(detail::kBatchBlock, rng);
    const PolynomialBasis b(order, BasisType::Legendre);
    const detail::PolynomialBatchView<Scalar> v{cal.coefficients().data(), b.exponents().data(), b.size(), order, BasisType::Legendre,
                                                RotationMode::RotVec, cal.normalization().center, cal.normalization().half_extent.cwiseInverse()};
    using Kernel = void (*)(const detail::PolynomialBatchView<Scalar>&, const Pose<Scalar>*, Pose<Scalar>*, int);
    std::vector<std::pair<std::string, Kernel>> kernels{{"SSE2", &detail::polynomialBlockDefault<Scalar>}};
#if EMTC_AVX2_DISPATCH
    if (detail::cpuHasAvx2Fma()) kernels.emplace_back("AVX2", &detail::polynomialBlockAvx2<Scalar>);
    if (detail::cpuHasAvx512()) kernels.emplace_back("AVX-512", &detail::polynomialBlockAvx512<Scalar>);
#endif
    if (kernels.size() < 3 && order == 1) std::printf("this CPU (or EMTC_NO_AVX2 / EMTC_NO_AVX512) leaves %zu of the 3 kernels to check\n", kernels.size());
    for (const auto& [name, kernel] : kernels) {
      for (int m : {detail::kBatchBlock, 13}) {
        std::vector<Pose<Scalar>> out(in.size());
        kernel(v, in.data(), out.data(), m);
        for (int i = 0; i < m; ++i) {
          expectSame(out[std::size_t(i)], cal.correct(in[std::size_t(i)]), tol,
                     name + (sizeof(Scalar) == 4 ? " float" : " double") + ", order " + std::to_string(order) + ", " + std::to_string(m) +
                         " readings, i " + std::to_string(i));
        }
      }
    }
  }
}

TEST(BatchCorrection, EveryInstructionSetGivesTheSinglePoseResult) {
  expectEveryKernelGivesTheSinglePoseResult<double>(1e-12);
  expectEveryKernelGivesTheSinglePoseResult<float>(2e-6);
}

namespace {

// The paper's sums from the basis itself, and the rotation by exp and a full normalisation: what
// a correction must give, whichever code computes it.
template <typename Scalar>
Pose<Scalar> referenceCorrection(const Calibration<Scalar>& cal, const Pose<Scalar>& m) {
  const Eigen::Matrix<Scalar, 3, 1> u = (m.position - cal.normalization().center).cwiseQuotient(cal.normalization().half_extent);
  const PolynomialBasis b(cal.order(), cal.basis().type());
  const BasisVector<Scalar> phi = b.evaluate(u);
  const Eigen::Matrix<Scalar, 6, 1> e = cal.coefficients().transpose() * phi;
  Pose<Scalar> out;
  out.position = m.position + e.template head<3>();
  out.orientation = cal.rotationMode() == RotationMode::None ? m.orientation
                                                             : (expRotation(Eigen::Matrix<Scalar, 3, 1>(e.template tail<3>())) * m.orientation).normalized();
  return out;
}

}  // namespace

// One reading by a polynomial alone takes a kernel compiled per order (AVX2 + FMA where the CPU
// has it, orders 1-5) or the generic loop: either gives the paper's sums and the exp rotation.
// Readings past the series' range or not unit are handed back to the generic code.
TEST(SingleCorrection, EveryOrderBasisAndScalarGivesThePapersSumsAndTheRotation) {
  std::mt19937 rng(11);
  for (BasisType basis : {BasisType::Monomial, BasisType::Legendre}) {
    for (RotationMode mode : {RotationMode::RotVec, RotationMode::None}) {
      for (int order = 0; order <= 7; ++order) {
        for (double rotation : {0.1, 3.0}) {  // 3 rad: many error rotations past the series' 1 rad
          // Copies (the kernel's coefficients must follow each copy to its own storage).
          const std::vector<Calibrationd> copies(3, randomCalibration<double>(order, basis, mode, rng, rotation));
          std::vector<Calibrationd> moved;
          for (const Calibrationd& c : copies) moved.push_back(c);
          const Calibrationd cal = std::move(moved.back());
          const Calibrationf calf = cal.cast<float>();
          auto in = readings<double>(300, rng, 0.2);
          for (std::size_t i = 0; i < in.size(); i += 7) in[i].orientation.coeffs() *= 1.001;  // not unit
          const std::string what = std::string(toString(basis)) + " " + std::string(toString(mode)) + " order " + std::to_string(order) +
                                   " rotation " + std::to_string(rotation);
          for (const Posed& m : in) {
            expectSame(cal.correct(m), referenceCorrection(cal, m), 1e-12, what);
            expectSame(cal.correct(m, OutOfVolume::Extrapolate).pose, referenceCorrection(cal, m), 1e-12, what + ", extrapolate");
            const Posef mf = m.cast<float>();
            expectSame(calf.correct(mf), referenceCorrection(calf, mf), 1e-5, what + ", float");  // 3 rad in float: a few ulp
          }
        }
      }
    }
  }
}
