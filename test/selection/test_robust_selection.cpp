// Robust model choice: folds that hold out regions when the stations cluster, a score a few
// extreme stations cannot decide, the one-standard-error rule toward the cheaper model, the cost
// limit, suspect stations, and the random scenes the choice is benchmarked on.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <set>

#include "emtc/core/random.hpp"
#include "emtc/emtc.hpp"
#include "emtc/fitting.hpp"
#include "emtc/sim/random_scene.hpp"
#include "test_support.hpp"

using namespace emtc;

namespace {

CalibrationTabled grid(int n) {
  CalibrationTabled t;
  t.source = "grid.csv";
  t.orientation = OrientationColumns::Quaternion;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        Stationd s;
        s.measured.position = Eigen::Vector3d(i, j, k);
        s.true_pose = s.measured;
        s.line = int(t.stations.size()) + 2;
        t.stations.push_back(s);
      }
  return t;
}

}  // namespace

TEST(SpatialFolds, AGridIsHeldOutStationByStationAPathInBlocks) {
  const FoldPlan g = planFolds(grid(6), 5, 1);
  EXPECT_EQ(g.block, 0);  // a held-out grid station is a whole spacing from the rest: farther than the volume's points
  EXPECT_GE(g.held_out, g.target);
  // A path through the box: consecutive samples are close, the volume's points are not.
  CalibrationTabled path;
  path.source = "path.csv";
  path.orientation = OrientationColumns::Quaternion;
  for (int i = 0; i < 400; ++i) {
    const double t = 2 * EIGEN_PI * i / 400.0;
    Stationd s;
    s.measured.position = Eigen::Vector3d(std::sin(t), std::sin(2 * t + 1), std::cos(3 * t));
    s.true_pose = s.measured;
    path.stations.push_back(s);
  }
  const FoldPlan p = planFolds(path, 5, 1);
  EXPECT_GT(p.block, 0);
  EXPECT_GT(p.held_out, 0.15);  // normalised; consecutive samples are about 0.03 apart
  // Blocks are held out whole: stations of a block share a fold.
  const std::vector<int> fold = plannedFolds(path, p, 5, 1);
  EXPECT_EQ(fold[100], fold[101]);
  EXPECT_EQ(*std::max_element(fold.begin(), fold.end()), 4);
}

TEST(RobustSelection, TheScoreLeavesOutTheStationsEveryModelMisses) {
  // Two candidates: a is better everywhere but on one station where both are terrible.
  HeldOut a, b;
  for (int i = 0; i < 20; ++i) {
    a.d.push_back(1.0);
    b.d.push_back(2.0);
  }
  a.d[7] = 1000;
  b.d[7] = 900;
  a.fitted = b.fitted = true;
  const RobustScores r = robustScores({a, b}, 0.1);
  EXPECT_EQ(r.best, 0);          // the plain mean would say b (46.9 vs 51.0)
  EXPECT_FALSE(r.kept[7]);
  EXPECT_DOUBLE_EQ(r.score[0], 1.0);
  EXPECT_DOUBLE_EQ(r.score[1], 2.0);
  EXPECT_EQ(r.se[0], 0);
  ASSERT_EQ(r.suspects.size(), 1u);
  EXPECT_EQ(r.suspects[0], 7u);
}

TEST(RobustSelection, PrefersTheCheaperModelWithinOneStandardErrorAndHonoursTheCostLimit) {
  // A linear distortion with noise: every polynomial order fits it within noise; the rule takes
  // the cheapest of those not significantly worse than the best.
  std::mt19937 rng(41);
  std::normal_distribution<double> noise(0, 0.01);
  const test::Affine w(0.02, rng), dp(0.2, rng);
  auto noisy = [&](const Eigen::Vector3d& x) { return Eigen::Vector3d(dp(x) + emtc::drawVector3(noise, rng)); };
  const CalibrationTabled table = test::poseTable(noisy, w, 200, rng);
  std::vector<ModelSpec> candidates;
  for (int order : {1, 2, 3, 4, 5}) candidates.push_back(PolynomialSpec{order});
  candidates.push_back(RbfSpec{RbfKernel::Cubic, 0.1});  // 200 centres: a costlier tier
  SelectionOptions sel;
  const FitResult<double> chosen = fitSelected(table, candidates, FitOptions{}, sel);
  const FitReport& f = chosen.report;
  const std::size_t best = std::size_t(std::min_element(f.candidates.begin(), f.candidates.end(), [](const auto& x, const auto& y) {
                                         return x.cv_score < y.cv_score;
                                       }) - f.candidates.begin());
  const auto& c = f.candidates[std::size_t(f.chosen)];
  EXPECT_LE(c.cv_score, f.candidates[best].cv_score + c.cv_se);
  EXPECT_GT(costTier(f.candidates[5].correction_ns), costTier(c.correction_ns));
  for (const auto& other : f.candidates)
    if (other.cv_score <= f.candidates[best].cv_score + other.cv_se) {
      EXPECT_GE(costTier(other.correction_ns), costTier(c.correction_ns)) << other.label;
      if (costTier(other.correction_ns) == costTier(c.correction_ns)) {
        EXPECT_GE(other.cv_score, c.cv_score) << other.label;
      }
    }
  EXPECT_EQ(chosen.calibration.modelType(), ModelType::Polynomial);
  EXPECT_EQ(costTier(255), 0);
  EXPECT_EQ(costTier(256), 1);
  EXPECT_EQ(costTier(1023), 1);
  EXPECT_EQ(costTier(1024), 2);
  // Off: the best score wins.
  sel.one_se = false;
  EXPECT_EQ(fitSelected(table, candidates, FitOptions{}, sel).report.chosen, int(best));
  // A cost limit below every candidate but order 1 leaves order 1; below all, nothing.
  sel.max_correction_ns = estimatedCorrectionNs(fitPolynomial(table, PolynomialSpec{1}, FitOptions{}).calibration) + 1;
  const FitResult<double> cheap = fitSelected(table, candidates, FitOptions{}, sel);
  EXPECT_EQ(cheap.calibration.order(), 1);
  EXPECT_EQ(cheap.report.candidates[4].note, "too slow");
  EXPECT_EQ(cheap.report.candidates[5].note, "too slow");
  sel.max_correction_ns = 1;
  EXPECT_THROW(fitSelected(table, candidates, FitOptions{}, sel), FitError);
}

TEST(RobustSelection, ReportsAMisplacedStationAsSuspect) {
  std::mt19937 rng(42);
  const test::Affine w(0.02, rng), dp(0.2, rng);
  CalibrationTabled table = test::poseTable(dp, w, 150, rng);
  table.stations[37].true_pose.position += Eigen::Vector3d(1.5, 0, 0);  // a typo in the table
  std::vector<ModelSpec> candidates{PolynomialSpec{2}, PolynomialSpec{3}, GridSpec{4, 0.1}};
  const FitResult<double> f = fitSelected(table, candidates, FitOptions{}, SelectionOptions{});
  ASSERT_EQ(f.report.suspects.size(), 1u);
  EXPECT_EQ(f.report.suspects[0].index, 37u);
  EXPECT_EQ(f.report.suspects[0].line, table.stations[37].line);
  EXPECT_GT(f.report.suspects[0].error, 1.0);
  // The typo drags every model; refitted without it the choice cross-validates better, so the
  // station is left out, and the correction is closer to the true distortion than with it.
  EXPECT_TRUE(f.report.suspects[0].excluded);
  SelectionOptions keep_all;
  keep_all.robust_refit = false;
  const FitResult<double> kept = fitSelected(table, candidates, FitOptions{}, keep_all);
  EXPECT_FALSE(kept.report.suspects.at(0).excluded);
  double e_robust = 0, e_kept = 0;
  for (std::size_t i = 0; i < table.size(); ++i) {
    if (i == 37) continue;
    const Stationd& s = table.stations[i];
    e_robust += (f.calibration.correct(s.measured).position - s.true_pose.position).norm();
    e_kept += (kept.calibration.correct(s.measured).position - s.true_pose.position).norm();
  }
  EXPECT_LT(e_robust, 0.5 * e_kept) << "mean on the good stations: robust " << e_robust / 149 << ", kept " << e_kept / 149;
  // The report round-trips through the file.
  const io::CalibrationFile back = io::calibrationFileFromYaml(io::calibrationToYaml(f.calibration, &f.report), "x.yaml");
  ASSERT_EQ(back.report->suspects.size(), 1u);
  EXPECT_EQ(back.report->suspects[0].line, table.stations[37].line);
  EXPECT_TRUE(back.report->suspects[0].excluded);
  EXPECT_EQ(back.report->cv_scheme, f.report.cv_scheme);
  EXPECT_EQ(back.report->candidates[0].cv_score, f.report.candidates[0].cv_score);
}

TEST(RandomScenes, AreDeterministicAndVaried) {
  const sim::Scenario a = sim::randomScene(3), b = sim::randomScene(3), c = sim::randomScene(4);
  EXPECT_EQ(a.description, b.description);
  ASSERT_EQ(a.calibration.size(), b.calibration.size());
  EXPECT_EQ(a.calibration[5].position, b.calibration[5].position);
  EXPECT_NE(a.description, c.description);
  // Over many seeds every layout appears, and the metal is in its documented ranges.
  std::set<std::string> layouts;
  for (unsigned s = 0; s < 40; ++s) {
    const sim::Scenario sc = sim::randomScene(s);
    layouts.insert(sc.description.substr(sc.description.find("; ") + 2, 4));
    EXPECT_GE(sc.tracker.metal.dipoles.size(), 1u);
    EXPECT_LE(sc.tracker.metal.dipoles.size(), 9u);
    EXPECT_LE(sc.tracker.metal.planes.size(), 2u);
    for (const auto& d : sc.tracker.metal.dipoles) EXPECT_GT(d.polarisability.trace(), 0);
    std::mt19937 rng(s);
    const CalibrationTabled t = sim::recordTable(sc, sc.calibration, rng, true, "x");
    EXPECT_GT(t.size(), 40u);
  }
  EXPECT_EQ(layouts, (std::set<std::string>{"grid", "clou", "robo", "path"}));
}

TEST(Stacking, SimplexWeightsRecoverAKnownMixtureAndStayConvex) {
  std::mt19937 rng(51);
  std::normal_distribution<double> n(0, 1);
  auto random = [&] {
    Eigen::MatrixXd m(60, 6);
    for (long i = 0; i < m.size(); ++i) m.data()[i] = n(rng);
    return m;
  };
  const Eigen::MatrixXd p1 = random(), p2 = random(), p3 = random();
  const Eigen::MatrixXd t = 0.3 * p1 + 0.7 * p2;
  std::vector<std::size_t> rows(60);
  for (std::size_t i = 0; i < rows.size(); ++i) rows[i] = i;
  const std::vector<double> w = simplexWeights({p1, p2, p3}, t, rows);
  EXPECT_NEAR(w[0], 0.3, 1e-9);
  EXPECT_NEAR(w[1], 0.7, 1e-9);
  EXPECT_NEAR(w[2], 0.0, 1e-9);
  // A target outside the members' hull: the weights stay convex (here: all on the nearer one).
  const std::vector<double> v = simplexWeights({p1, p2}, Eigen::MatrixXd(2 * p1 - p2), rows);
  EXPECT_DOUBLE_EQ(v[0] + v[1], 1.0);
  EXPECT_GE(v[0], 0);
  EXPECT_GE(v[1], 0);
  EXPECT_DOUBLE_EQ(v[0], 1.0);
}

TEST(Stacking, TheEnsembleCandidateIsScoredLikeAnyOtherAndCorrectsAsItsWeightedMembers) {
  std::mt19937 rng(52);
  std::normal_distribution<double> noise(0, 0.02);
  const test::RawPolynomial px(4, 0.3, rng), py(4, 0.3, rng), pz(4, 0.3, rng);
  auto dp = [&](const Eigen::Vector3d& x) {
    return Eigen::Vector3d(Eigen::Vector3d(px(x), py(x), pz(x)) + emtc::drawVector3(noise, rng));
  };
  const test::Affine w(0.02, rng);
  const CalibrationTabled table = test::poseTable(dp, w, 200, rng);
  const std::vector<ModelSpec> candidates{PolynomialSpec{2}, GridSpec{4, 0.1}, LookupSpec{LookupWeight::Linear, 0.5}};
  SelectionOptions sel;
  sel.one_se = false;
  const FitResult<double> f = fitSelected(table, candidates, FitOptions{}, sel);
  ASSERT_EQ(f.report.candidates.size(), 4u);  // the three, and their ensemble
  const auto& e = f.report.candidates[3];
  EXPECT_EQ(e.label.rfind("ensemble", 0), 0u) << e.label;
  EXPECT_TRUE(std::isfinite(e.cv_score));
  // Whatever was chosen, it is the best score.
  for (const auto& c : f.report.candidates) EXPECT_GE(c.cv_score, f.report.candidates[std::size_t(f.report.chosen)].cv_score);
  // Refitting the ensemble's spec gives the same corrections as the members weighted.
  sel.ensemble = false;
  EXPECT_EQ(fitSelected(table, candidates, FitOptions{}, sel).report.candidates.size(), 3u);
  const EnsembleSpec spec{{PolynomialSpec{2}, GridSpec{4, 0.1}}, {0.25, 0.75}};
  const Calibrationd ens = fitModel(table, spec, FitOptions{}).calibration;
  const Calibrationd a = fitModel(table, spec.members[0], FitOptions{}).calibration, b = fitModel(table, spec.members[1], FitOptions{}).calibration;
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3d m = test::randomPoint(rng, {-4, 2, -4}, {4, 8, 4});
    EXPECT_LT((ens.errorAt(m) - (0.25 * a.errorAt(m) + 0.75 * b.errorAt(m))).norm(), 1e-12);
  }
  // One pose overhead (an empty calibration), then each member without its own.
  EXPECT_NEAR(estimatedCorrectionNs(ens), estimatedCorrectionNs(Calibrationd()) + estimatedCorrectionNs(a) + estimatedCorrectionNs(b) - 60, 1e-9);
}
