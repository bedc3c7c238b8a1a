// The float templates, instantiated explicitly (an engine on float gets compile errors here
// first), and a float correction agreeing with double. The build also compiles every public
// header alone, one generated translation unit each (test/CMakeLists.txt).
#include <gtest/gtest.h>

#include <random>

#include "emtc/emtc.hpp"
#include "emtc/fitting.hpp"
#include "test_support.hpp"

namespace emtc {
template class Calibration<float>;
template struct CalibrationParts<float>;
template struct Pose<float>;
template class GridField<float>;
template class LookupField<float>;
template class RbfField<float>;
template class PhysicsField<float>;
template struct CalibratedVolume<float>;
template struct Registration<float>;
template class StreamingLeastSquares<float>;
template FitResult<float> fitPolynomial(const CalibrationTable<float>&, const PolynomialSpec&, const FitOptions&);
template FitResult<float> fitGrid(const CalibrationTable<float>&, const GridSpec&, const FitOptions&);
template FitResult<float> fitLookup(const CalibrationTable<float>&, const LookupSpec&, const FitOptions&);
template FitResult<float> fitRbf(const CalibrationTable<float>&, const RbfSpec&, const FitOptions&);
template FitResult<float> fitModel(const CalibrationTable<float>&, const ModelSpec&, const FitOptions&);
template FitResult<float> fitGp(const CalibrationTable<float>&, const GpSpec&, const FitOptions&);
template FitResult<float> fitSelected(const CalibrationTable<float>&, const std::vector<ModelSpec>&, const FitOptions&, const SelectionOptions&,
                                      std::vector<std::optional<Calibration<float>>>*);
template class GpField<float>;
template class EnsembleField<float>;
}  // namespace emtc

TEST(FloatInstantiation, AFloatFitCorrectsLikeTheDoubleFit) {
  std::mt19937 rng(3);
  const emtc::test::Affine dp(0.2, rng), w(0.03, rng);
  const emtc::CalibrationTabled t = emtc::test::poseTable(dp, w, 60, rng);
  emtc::CalibrationTablef tf;
  tf.orientation = t.orientation;
  for (const auto& s : t.stations) {
    emtc::Stationf f;
    f.measured = s.measured.cast<float>();
    f.true_pose = s.true_pose.cast<float>();
    tf.stations.push_back(f);
  }
  const auto d = emtc::fitModel(t, emtc::GridSpec{4, 0.1}).calibration;
  const auto f = emtc::fitModel(tf, emtc::GridSpec{4, 0.1}).calibration;
  for (const auto& s : t.stations) {
    EXPECT_LT((d.correct(s.measured).position - f.correct(s.measured.cast<float>()).position.cast<double>()).norm(), 1e-4);
  }
  EXPECT_THROW(emtc::fitModel(tf, emtc::PhysicsSpec{}), emtc::FitError);  // physics fits in double
}
