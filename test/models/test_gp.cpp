// The Gaussian-process model: it recovers a smooth distortion, its hyperparameters come from the
// marginal likelihood (a longer lengthscale where the field varies slowly), its standard
// deviations describe its errors on data drawn from its own prior, and bad files are refused by
// field name.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "emtc/core/random.hpp"
#include "emtc/emtc.hpp"
#include "emtc/fitting.hpp"
#include "test_support.hpp"

using namespace emtc;

namespace {

// A smooth field: slow along x, faster along z (feet, over the test box).
Eigen::Vector3d smoothDp(const Eigen::Vector3d& x) {
  return 0.2 * Eigen::Vector3d(std::sin(0.15 * x.x()) + std::cos(0.9 * x.z()), std::cos(0.2 * x.x()) * std::sin(0.8 * x.z()),
                               0.5 * std::sin(0.7 * x.z() + 0.1 * x.y()));
}

}  // namespace

TEST(GaussianProcess, RecoversASmoothDistortionAndLearnsItsLengthscales) {
  std::mt19937 rng(31);
  const test::Affine w(0.02, rng);
  const CalibrationTabled table = test::poseTable(smoothDp, w, 300, rng);
  const FitResult<double> fit = fitGp(table, GpSpec{}, FitOptions{});
  const auto& gp = std::get<GpField<double>>(fit.calibration.field());
  // Slow along x, fast along z: the likelihood finds that without being told.
  EXPECT_GT(gp.hyperparameters()[0].lengthscales.x(), 2 * gp.hyperparameters()[0].lengthscales.z());
  double worst = 0;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d m = test::randomPoint(rng, {-3.5, 2.5, -3.5}, {3.5, 7.5, 3.5});
    worst = std::max(worst, (fit.calibration.correctPosition(m) - (m + smoothDp(m))).norm());
  }
  EXPECT_LT(worst, 0.01);  // ft, against corrections of up to 0.5 ft
}

TEST(GaussianProcess, ItsStandardDeviationIsCalibratedOnDataFromItsPrior) {
  // Noisy samples of a smooth field: the errors on fresh noisy points fall within 1 and 2 of
  // its predictive standard deviations about as often as a Gaussian's.
  std::mt19937 rng(32);
  std::normal_distribution<double> noise(0, 0.01);
  auto noisy = [&](const Eigen::Vector3d& x) { return Eigen::Vector3d(smoothDp(x) + emtc::drawVector3(noise, rng)); };
  const test::Affine w(0.02, rng);
  const CalibrationTabled table = test::poseTable(noisy, w, 250, rng);
  const CalibrationTabled val = test::poseTable(noisy, w, 400, rng, {-3.5, 2.5, -3.5}, {3.5, 7.5, 3.5});
  const Calibrationd cal = fitGp(table, GpSpec{}, FitOptions{}).calibration;
  const UncertaintyCoverage c = uncertaintyCoverage(cal, val, OutOfVolume::Clamp);
  EXPECT_EQ(c.points, val.size());
  EXPECT_GT(c.position_1sigma, 0.58);
  EXPECT_LT(c.position_1sigma, 0.78);
  EXPECT_GT(c.position_2sigma, 0.90);
  EXPECT_LT(c.position_2sigma, 0.99);
  // The noise is what is left near the stations: the standard deviation there is about 0.01 ft.
  const auto sd = cal.uncertaintyAt(table.stations[0].measured.position);
  ASSERT_TRUE(sd.has_value());
  EXPECT_GT((*sd)[0], 0.007);
  EXPECT_LT((*sd)[0], 0.02);
  // Models without an uncertainty say so.
  EXPECT_FALSE(fitPolynomial(table, PolynomialSpec{3}, FitOptions{}).calibration.uncertaintyAt(Eigen::Vector3d(0, 5, 0)).has_value());
}

TEST(GaussianProcess, UsesAtMostMaxCentresSpreadOverTheVolume) {
  std::mt19937 rng(33);
  const test::Affine w(0.02, rng);
  const CalibrationTabled table = test::poseTable(smoothDp, w, 500, rng);
  GpSpec spec;
  spec.max_centres = 120;
  const FitResult<double> fit = fitGp(table, spec, FitOptions{});
  const auto& gp = std::get<GpField<double>>(fit.calibration.field());
  EXPECT_EQ(gp.centers().rows(), 120);
  // Farthest-point sampling covers the box: every station is near a centre.
  double farthest = 0;
  for (const auto& s : table.stations) {
    const Eigen::Vector3d u = fit.calibration.normalization().normalise(s.measured.position);
    farthest = std::max(farthest, (gp.centers().rowwise() - u.transpose()).rowwise().norm().minCoeff());
  }
  EXPECT_LT(farthest, 0.45);  // normalised units; 120 points in [-1,1]^3 are ~0.4 apart
  // Fixed hyperparameters are used as given (what cross-validation's folds do).
  GpSpec fixed = spec;
  fixed.fixed = gp.hyperparameters();
  const FitResult<double> refit = fitGp(table, fixed, FitOptions{});
  const auto& again = std::get<GpField<double>>(refit.calibration.field());
  EXPECT_EQ(again.hyperparameters()[0].lengthscales, gp.hyperparameters()[0].lengthscales);
  EXPECT_EQ(again.weights(), gp.weights());
}

TEST(GaussianProcess, TooFewStationsAndBadFilesAreRefusedByName) {
  std::mt19937 rng(34);
  const test::Affine w(0.02, rng);
  EXPECT_THROW(fitGp(test::poseTable(smoothDp, w, 6, rng), GpSpec{}, FitOptions{}), FitError);
  const CalibrationTabled table = test::poseTable(smoothDp, w, 60, rng);
  const FitResult<double> fit = fitGp(table, GpSpec{}, FitOptions{});
  const std::string text = io::calibrationToYaml(fit.calibration, &fit.report);
  auto refused = [&](const std::string& from, const std::string& to) {
    std::string bad = text;
    const auto at = bad.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    bad.replace(at, from.size(), to);
    try {
      io::calibrationFromYaml(bad, "bad.yaml");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(refused("noise_ratio:", "noise_ratio: -1\n    was:").find("gp.position.noise_ratio"), std::string::npos);
  EXPECT_NE(refused("kernel: matern52", "kernel: cubic").find("gp.kernel"), std::string::npos);
  EXPECT_NE(refused("rotation:\n", "rotations:\n").find("gp.rotation"), std::string::npos);
}
