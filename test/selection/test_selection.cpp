// Model selection: fixed balanced folds, the choice and its table, learning curves, and the
// request policy (what a user fixed, what cross-validation chooses).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <random>

#include "emtc/core/random.hpp"
#include "emtc/fitting.hpp"
#include "test_support.hpp"

using namespace emtc;
using test::RawPolynomial;

namespace {

const Eigen::Vector3d kLo(-4, 2, -4), kHi(4, 8, 4);

}  // namespace

TEST(ModelSelection, FoldsAreBalancedAndFixed) {
  const auto a = foldAssignment(103, 10, 1), b = foldAssignment(103, 10, 1);
  EXPECT_EQ(a, b);
  std::vector<int> count(10, 0);
  for (int f : a) ++count[std::size_t(f)];
  for (int c : count) EXPECT_TRUE(c == 10 || c == 11);
}

TEST(ModelSelection, PicksAPolynomialForAPolynomialDistortionAndRecordsTheTable) {
  std::mt19937 rng(11);
  const RawPolynomial px(2, 0.3, rng), py(2, 0.3, rng), pz(2, 0.3, rng);
  auto dp = [&](const Eigen::Vector3d& x) { return Eigen::Vector3d(px(x), py(x), pz(x)); };
  const test::Affine w(0.05, rng);
  const auto table = test::poseTable(dp, w, 150, rng);
  SelectionOptions sel;
  sel.folds = 5;
  const auto candidates = candidateModels(table, sel);
  const FitResult<double> cal_fit = fitSelected(table, candidates, FitOptions{}, sel);
  const Calibrationd& cal = cal_fit.calibration;
  const FitReport& f = cal_fit.report;
  ASSERT_EQ(f.candidates.size(), candidates.size());
  ASSERT_GE(f.chosen, 0);
  EXPECT_EQ(cal.modelType(), ModelType::Polynomial) << f.candidates[std::size_t(f.chosen)].label;
  // Held-out stations are corrected as the node would, so those outside the other folds'
  // volume are clamped: the cross-validated error is small, not zero; the fit itself is exact.
  for (const auto& s : table.stations) EXPECT_LT((cal.correct(s.measured).position - s.true_pose.position).norm(), 1e-9);
  // Every family was tried.
  for (const char* family : {"polynomial order", "ridge", "rbf", "grid", "lookup", "polynomial auto"}) {
    EXPECT_TRUE(std::any_of(f.candidates.begin(), f.candidates.end(), [&](const auto& c) { return c.label.find(family) == 0; })) << family;
  }
  // The RBF interpolates, but cannot extrapolate a quadratic to held-out stations exactly.
  for (const auto& c : f.candidates)
    if (c.label.find("rbf") == 0) EXPECT_GT(c.cv_mean_d, 1e-6);
}

TEST(ModelSelection, LearningCurveFallsWithMoreStations) {
  std::mt19937 rng(12);
  const RawPolynomial px(4, 0.3, rng), py(4, 0.3, rng), pz(4, 0.3, rng);
  std::normal_distribution<double> noise(0, 0.003);
  auto dp = [&](const Eigen::Vector3d& x) {
    return Eigen::Vector3d(Eigen::Vector3d(px(x), py(x), pz(x)) + emtc::drawVector3(noise, rng));
  };
  const test::Affine w(0.05, rng);
  const auto table = test::poseTable(dp, w, 400, rng);
  const auto curve = learningCurve(table, {RbfSpec{RbfKernel::Cubic, 1e-3}}, FitOptions{}, SelectionOptions{});
  ASSERT_GE(curve.size(), 6u);
  EXPECT_EQ(curve.back().stations, 400u);
  EXPECT_LT(curve.back().cv_mean_d, 0.5 * curve.front().cv_mean_d);
}

namespace {
CalibrationTabled quadraticTable(int n) {
  std::mt19937 rng(30);
  const RawPolynomial px(2, 0.3, rng), py(2, 0.3, rng), pz(2, 0.3, rng);
  const test::Affine w(0.05, rng);
  return test::poseTable([&](const Eigen::Vector3d& x) { return Eigen::Vector3d(px(x), py(x), pz(x)); }, w, n, rng);
}
}  // namespace

TEST(FitRequest, NothingGivenIsModelAutoAndAnOrderAloneIsThePapersPolynomial) {
  const CalibrationTabled table = quadraticTable(120);
  const SelectionOptions sel;
  EXPECT_EQ(candidatesFor(table, FitRequest{}, sel).size(), candidateModels(table, sel).size());
  FitRequest order3;
  order3.order = 3;
  const auto one = candidatesFor(table, order3, sel);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(label(one[0]), "polynomial order 3");
  FitRequest automatic;
  automatic.auto_order = true;
  automatic.max_order = 4;
  const auto a = candidatesFor(table, automatic, sel);
  ASSERT_EQ(a.size(), 1u);
  EXPECT_EQ(std::get<PolynomialSpec>(a[0]).max_order, 4);
  EXPECT_TRUE(std::get<PolynomialSpec>(a[0]).auto_order);
}

TEST(FitRequest, GivenSettingsOverrideTheCandidatesAndTheRestStayOpen) {
  const CalibrationTabled table = quadraticTable(120);
  const SelectionOptions sel;
  FitRequest rbf;
  rbf.model = "rbf";
  rbf.kernel = RbfKernel::Linear;
  const auto r = candidatesFor(table, rbf, sel);
  ASSERT_EQ(r.size(), 3u);  // the three smoothings, one kernel
  for (const ModelSpec& s : r) EXPECT_EQ(std::get<RbfSpec>(s).kernel, RbfKernel::Linear);
  FitRequest ridge;
  ridge.model = "polynomial";  // with a penalty given: the ridge candidates, at that penalty
  ridge.ridge = 0.01;
  const auto g = candidatesFor(table, ridge, sel);
  ASSERT_FALSE(g.empty());
  for (const ModelSpec& s : g) EXPECT_EQ(std::get<PolynomialSpec>(s).ridge, 0.01);
  for (std::size_t i = 1; i < g.size(); ++i) EXPECT_NE(label(g[i]), label(g[i - 1]));  // one per order
  FitRequest physics;
  physics.model = "physics";
  physics.distorters = 2;
  const auto p = candidatesFor(table, physics, sel);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(std::get<PhysicsSpec>(p[0]).distorters, 2);
}

TEST(FitRequest, ATableTooSmallForTheSettingGridFitsTheSettingsGiven) {
  const CalibrationTabled table = quadraticTable(6);  // 3^3 nodes > 4 per station
  FitRequest grid;
  grid.model = "grid";
  grid.grid_nodes = 2;
  const auto g = candidatesFor(table, grid, SelectionOptions{});
  ASSERT_EQ(g.size(), 1u);
  EXPECT_EQ(std::get<GridSpec>(g[0]).nodes, 2);
  FitRequest unknown;
  unknown.model = "spline";
  EXPECT_THROW(candidatesFor(table, unknown, SelectionOptions{}), InputError);
}

TEST(FitRequest, FitRequestedChoosesByCrossValidationOnlyWhenSomethingIsOpen) {
  const CalibrationTabled table = quadraticTable(80);
  FitRequest order2;
  order2.order = 2;
  const FitResult<double> fixed = fitRequested(table, order2, FitOptions{}, SelectionOptions{});
  EXPECT_TRUE(fixed.report.candidates.empty());
  EXPECT_LT(fixed.report.residuals_after.d.max, 1e-9);  // the quadratic, exactly
  FitRequest lookup;
  lookup.model = "lookup";
  const FitResult<double> chosen = fitRequested(table, lookup, FitOptions{}, SelectionOptions{});
  EXPECT_EQ(chosen.calibration.modelType(), ModelType::Lookup);
  EXPECT_EQ(chosen.report.candidates.size(), 6u);
  ASSERT_GE(chosen.report.chosen, 0);
  EXPECT_EQ(chosen.report.settings, chosen.report.candidates[std::size_t(chosen.report.chosen)].label);
}

TEST(CrossValidation, OnlyAFitErrorMeansAFoldCannotBeFitted) {
  const CalibrationTabled table = quadraticTable(30);
  int folds = 0;
  EXPECT_FALSE(forEachHeldOut(table, 5, 1, [&](const CalibrationTabled&) -> int { throw FitError("too few"); }, [](int, std::size_t) {}));
  // Any other error is a bug, not a NaN candidate: it propagates.
  EXPECT_THROW(forEachHeldOut(table, 5, 1, [&](const CalibrationTabled&) -> int { throw InputError("bug"); }, [](int, std::size_t) {}),
               InputError);
  EXPECT_TRUE(forEachHeldOut(table, 5, 1, [&](const CalibrationTabled& train) { ++folds; return int(train.size()); },
                             [](int, std::size_t) {}));
  EXPECT_EQ(folds, 5);
}

TEST(CrossValidation, HeldOutErrorsOnAllCoresAreTheFoldBySplitSumsBitForBitAndAnUnfittableFoldIsNaN) {
  const CalibrationTabled table = quadraticTable(60);
  const std::vector<std::vector<int>> splits = selectionFolds(table, SelectionOptions{});
  ASSERT_EQ(splits.size(), 2u);
  // Selection's hull and factor caches, shared by the models as fitSelected shares them: the same bits.
  FitOptions cached;
  cached.hulls = std::make_shared<HullCache>();
  cached.factors = std::make_shared<FactorCache>();
  for (const ModelSpec& spec : {ModelSpec(PolynomialSpec{2}), ModelSpec(RbfSpec{RbfKernel::Cubic, 1e-3}), ModelSpec(GridSpec{3, 0.1}),
                                ModelSpec(GridSpec{3, 1.0})}) {
    // The reference: each split's folds refitted in turn, a station's errors averaged over splits.
    std::vector<double> d(table.size(), 0), angle(table.size(), 0);
    for (const auto& fold : splits) {
      ASSERT_TRUE(forEachHeldOut(
          table, fold, [&](const CalibrationTabled& train) { return fitModel(train, spec, FitOptions{}).calibration; },
          [&](const Calibrationd& cal, std::size_t i) {
            const Posed c = cal.correct(table.stations[i].measured, OutOfVolume::Clamp).pose;
            d[i] += (c.position - table.stations[i].true_pose.position).norm();
            angle[i] += rotationAngle(c.orientation, table.stations[i].true_pose.orientation);
          }));
    }
    for (bool parallel : {false, true})
      for (const FitOptions& options : {FitOptions{}, cached}) {
        const HeldOut h = heldOutErrors(table, spec, options, splits, parallel);
        ASSERT_TRUE(h.fitted) << label(spec);
        for (std::size_t i = 0; i < table.size(); ++i) {
          EXPECT_EQ(h.d[i], d[i] / 2) << label(spec) << " station " << i << (parallel ? " parallel" : "") << (options.hulls ? " cached" : "");
          EXPECT_EQ(h.angle[i], angle[i] / 2) << label(spec) << " station " << i;
        }
      }
  }
  std::size_t training_sets = 0;  // one hull per fold's training stations, whichever model and thread asked
  for (const auto& fold : splits) training_sets += nonEmptyFolds(fold).size();
  EXPECT_EQ(cached.hulls->size(), training_sets);
  EXPECT_EQ(cached.factors->size(), training_sets);  // the grid 3^3's, shared by its two smoothings
  // Order 7 has 120 terms: no fold of 60 stations can be fitted.
  for (bool parallel : {false, true}) {
    const HeldOut h = heldOutErrors(table, ModelSpec(PolynomialSpec{7}), FitOptions{}, splits, parallel);
    EXPECT_FALSE(h.fitted);
    EXPECT_TRUE(std::all_of(h.d.begin(), h.d.end(), [](double v) { return std::isnan(v); }));
  }
  // The schedule: longest first, ties in index order.
  EXPECT_EQ(longestFirst({1, 3, 3, 0}), (std::vector<std::size_t>{1, 2, 0, 3}));
}
