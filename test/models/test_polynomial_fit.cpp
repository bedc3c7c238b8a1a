// Fitting: exact recovery of distortions that are polynomials of the fitted order, the paper's
// Euler method, the rotation-vector method, refusal of tables that cannot be fitted.
#include <gtest/gtest.h>

#include <random>

#include "emtc/core/random.hpp"
#include "emtc/fitting.hpp"
#include "test_support.hpp"

using namespace emtc;
using test::RawPolynomial;

namespace {

const Eigen::Vector3d kLo(-4, 2, -4), kHi(4, 8, 3);  // a CAVE-like calibration box (ft)

struct PositionDistortion {
  RawPolynomial px, py, pz;
  PositionDistortion(int order, std::mt19937& rng) : px(order, 0.3, rng), py(order, 0.3, rng), pz(order, 0.3, rng) {}
  Eigen::Vector3d operator()(const Eigen::Vector3d& p) const { return {px(p), py(p), pz(p)}; }
};

// Table where true = measured + e(measured), e a polynomial of `order` in raw coordinates.
template <typename Scalar>
CalibrationTable<Scalar> positionTable(const PositionDistortion& e, int stations, std::mt19937& rng) {
  CalibrationTable<Scalar> t;
  t.source = "synthetic";
  for (int i = 0; i < stations; ++i) {
    const Eigen::Vector3d m = test::randomPoint(rng, kLo, kHi);
    Station<Scalar> s;
    s.measured.position = m.cast<Scalar>();
    s.true_pose.position = (m + e(m)).cast<Scalar>();
    t.stations.push_back(s);
  }
  return t;
}

}  // namespace

class PositionRecovery : public ::testing::TestWithParam<int> {};

TEST_P(PositionRecovery, RecoversAPolynomialDistortionOfTheFittedOrderTo1e9) {
  const int order = GetParam();
  std::mt19937 rng(100 + order);
  const PositionDistortion e(order, rng);
  const auto table = positionTable<double>(e, 3 * termCount(order) + 10, rng);
  const FitResult<double> cal_fit = fitPolynomial(table, {order}, {RotationMode::None});
  const Calibrationd& cal = cal_fit.calibration;
  EXPECT_EQ(cal_fit.report.design.rank, termCount(order));
  EXPECT_LT(cal_fit.report.residuals_after.d.max, 1e-9);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d m = test::randomPoint(rng, kLo, kHi);
    EXPECT_LT((cal.correctPosition(m) - (m + e(m))).norm(), 1e-9) << "order " << order;
  }
}

INSTANTIATE_TEST_SUITE_P(Orders, PositionRecovery, ::testing::Values(0, 1, 2, 3, 4, 5, 6, 7));

TEST(PositionRecovery, LowerOrderCannotRecoverAHigherOrderDistortion) {
  // The same check must fail when the model is too small: guards against a test that cannot fail.
  std::mt19937 rng(7);
  const PositionDistortion e(4, rng);
  const auto table = positionTable<double>(e, 200, rng);
  const FitResult<double> cal_fit = fitPolynomial(table, {3}, {RotationMode::None});
  const Calibrationd& cal = cal_fit.calibration;
  EXPECT_GT(cal_fit.report.residuals_after.d.max, 1e-6);
}

TEST(PositionRecovery, FloatRecoversToFloatPrecision) {
  std::mt19937 rng(11);
  const PositionDistortion e(3, rng);
  const auto table = positionTable<float>(e, 200, rng);
  const FitResult<float> cal_fit = fitPolynomial(table, {3}, {RotationMode::None});
  const Calibrationf& cal = cal_fit.calibration;
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d m = test::randomPoint(rng, kLo, kHi);
    const Eigen::Vector3f want = (m + e(m)).cast<float>();
    EXPECT_LT((cal.correctPosition(m.cast<float>()) - want).norm(), 2e-5f);
  }
}

TEST(RotVec, RecoversAPolynomialErrorRotationWithRandomTrueOrientations) {
  for (int order : {1, 3, 5}) {
    std::mt19937 rng(200 + order);
    const PositionDistortion e(order, rng);
    // |w| stays well below pi, where log(E) is the polynomial itself.
    const double ws = 1.0 / termCount(order);
    const RawPolynomial wx(order, ws, rng), wy(order, ws, rng), wz(order, ws, rng);
    auto w = [&](const Eigen::Vector3d& p) { return Eigen::Vector3d(wx(p), wy(p), wz(p)); };
    CalibrationTabled t;
    t.orientation = OrientationColumns::Quaternion;
    for (int i = 0; i < 3 * termCount(order) + 10; ++i) {
      const Eigen::Vector3d m = test::randomPoint(rng, kLo, kHi);
      Stationd s;
      s.measured.position = m;
      s.true_pose.position = m + e(m);
      s.true_pose.orientation = test::randomRotation(rng);
      // The metal rotates every reading by E^T on the tracker side: R_meas = E^T R_true.
      s.measured.orientation = test::angleAxis(w(m)).conjugate() * s.true_pose.orientation;
      t.stations.push_back(s);
    }
    const FitResult<double> cal_fit = fitPolynomial(t, {order}, {RotationMode::RotVec});
    const Calibrationd& cal = cal_fit.calibration;
    EXPECT_LT(cal_fit.report.residuals_after.angle.max, 1e-9 * 180 / EIGEN_PI);
    for (int i = 0; i < 100; ++i) {
      const Eigen::Vector3d m = test::randomPoint(rng, kLo, kHi);
      const Eigen::Quaterniond r_true = test::randomRotation(rng);
      Posed meas;
      meas.position = m;
      meas.orientation = test::angleAxis(w(m)).conjugate() * r_true;
      const Posed c = cal.correct(meas);
      EXPECT_LT(c.orientation.angularDistance(r_true), 1e-9) << "order " << order;
      EXPECT_LT((c.position - (m + e(m))).norm(), 1e-9);
    }
  }
}

namespace {
// Seed setting: true orientation (0,0,0); the measured angles are -(alpha*, beta*, gamma*)(p).
struct SeedTable {
  RawPolynomial a, b, g;
  CalibrationTabled table;
  SeedTable(int order, int stations, std::mt19937& rng)
      : a(order, 0.5 / termCount(order), rng), b(order, 0.5 / termCount(order), rng), g(order, 0.5 / termCount(order), rng) {
    table.orientation = OrientationColumns::PaperAngles;
    for (int i = 0; i < stations; ++i) {
      const Eigen::Vector3d m = test::randomPoint(rng, kLo, kHi);
      Stationd s;
      s.measured.position = m;
      s.true_pose.position = m;
      s.measured.orientation = rotationFromPaperAngles(-a(m), -b(m), -g(m));
      table.stations.push_back(s);
    }
  }
};
}  // namespace

TEST(Euler, FitsTheSeedsAngleErrorPolynomialsTo1e9) {
  std::mt19937 rng(300);
  const SeedTable seed(3, 80, rng);
  const FitResult<double> cal_fit = fitPolynomial(seed.table, {3}, {RotationMode::Euler});
  const Calibrationd& cal = cal_fit.calibration;
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d m = test::randomPoint(rng, kLo, kHi);
    const Eigen::Matrix<double, 6, 1> err = cal.errorAt(m);
    EXPECT_NEAR(err[3], seed.a(m), 1e-9);
    EXPECT_NEAR(err[4], seed.b(m), 1e-9);
    EXPECT_NEAR(err[5], seed.g(m), 1e-9);
  }
}

TEST(Euler, CorrectsByTheSeedsMatrixProduct) {
  // The corrected rotation must be exactly M~ = M M*, M from the measured angles, M* from the
  // fitted ones, with M built independently of the library (Eigen's Rz Ry Rx, transposed).
  std::mt19937 rng(301);
  const SeedTable seed(2, 60, rng);
  const FitResult<double> cal_fit = fitPolynomial(seed.table, {2}, {RotationMode::Euler});
  const Calibrationd& cal = cal_fit.calibration;
  std::uniform_real_distribution<double> ang(-0.3, 0.3);
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d m = test::randomPoint(rng, kLo, kHi);
    const double az = ang(rng), el = ang(rng), roll = ang(rng);
    Posed meas;
    meas.position = m;
    meas.orientation = Eigen::Quaterniond(test::rotationZYX(az, el, roll));
    const Eigen::Matrix3d m_meas = test::rotationZYX(az, el, roll).transpose();
    const Eigen::Matrix3d m_star = test::rotationZYX(seed.a(m), seed.b(m), seed.g(m)).transpose();
    const Eigen::Matrix3d m_tilde = m_meas * m_star;
    const Posed c = cal.correct(meas);
    EXPECT_LT((c.orientation.toRotationMatrix().transpose() - m_tilde).norm(), 1e-9);
    // And the paper's angle extraction: arctan(M12/M11), -arcsin(M13), arctan(M23/M33).
    const Eigen::Vector3d angles = cal.correctPaperAngles(m, {az, el, roll});
    EXPECT_NEAR(angles.x(), std::atan2(m_tilde(0, 1), m_tilde(0, 0)), 1e-9);
    EXPECT_NEAR(angles.y(), -std::asin(m_tilde(0, 2)), 1e-9);
    EXPECT_NEAR(angles.z(), std::atan2(m_tilde(1, 2), m_tilde(2, 2)), 1e-9);
  }
}

TEST(Euler, HandWorkedExampleThroughACalibration) {
  // Order 0: the correction is the constant (alpha*, beta*, gamma*) = (90, 0, 0) deg. A reading of
  // (0, 0, 90) deg becomes M(0,0,90) M(90,0,0), which by hand is (90, 0, 90) deg.
  Calibrationd::Coefficients c = Calibrationd::Coefficients::Zero(1, 6);
  c(0, 3) = EIGEN_PI / 2;
  const Calibrationd cal = Calibrationd::polynomial(0, RotationMode::Euler, LengthUnit::Foot, {}, c);
  const Eigen::Vector3d a = cal.correctPaperAngles({1, 5, 2}, {0, 0, EIGEN_PI / 2});
  EXPECT_NEAR(a.x(), EIGEN_PI / 2, 1e-15);
  EXPECT_NEAR(a.y(), 0, 1e-15);
  EXPECT_NEAR(a.z(), EIGEN_PI / 2, 1e-15);
  Posed meas;
  meas.orientation = rotationFromPaperAngles<double>(0.0, 0.0, EIGEN_PI / 2);
  const Eigen::Vector3d via_pose = paperAnglesFromRotation(cal.correct(meas).orientation);
  EXPECT_LT((via_pose - a).norm(), 1e-15);
}

TEST(Euler, AgreesWithRotVecToFirstOrderOnIdentityTrueOrientations) {
  // Both modes on the same seed-style table. The paper's M* of the negated measured angles only
  // inverts M to first order, so the two corrections differ by O(angle^2): shrinking the
  // distortion 10x must shrink the difference ~100x.
  double diff[2];
  for (int k = 0; k < 2; ++k) {
    const double scale = k == 0 ? 1.0 : 0.1;
    std::mt19937 rng(400);
    CalibrationTabled t;
    t.orientation = OrientationColumns::PaperAngles;
    const RawPolynomial a(2, 0.1 * scale, rng), b(2, 0.1 * scale, rng), g(2, 0.1 * scale, rng);
    for (int i = 0; i < 100; ++i) {
      const Eigen::Vector3d m = test::randomPoint(rng, kLo, kHi);
      Stationd s;
      s.measured.position = s.true_pose.position = m;
      s.measured.orientation = rotationFromPaperAngles(a(m), b(m), g(m));
      t.stations.push_back(s);
    }
    const FitResult<double> euler_fit = fitPolynomial(t, {2}, {RotationMode::Euler});
    const Calibrationd& euler = euler_fit.calibration;
    const FitResult<double> rotvec_fit = fitPolynomial(t, {2}, {RotationMode::RotVec});
    const Calibrationd& rotvec = rotvec_fit.calibration;
    EXPECT_LT(rotvec_fit.report.residuals_after.angle.max, euler_fit.report.residuals_after.angle.max + 1e-12);
    diff[k] = 0;
    for (const auto& s : t.stations) {
      diff[k] = std::max(diff[k], euler.correct(s.measured).orientation.angularDistance(rotvec.correct(s.measured).orientation));
    }
  }
  EXPECT_GT(diff[0], 0);
  EXPECT_LT(diff[1], diff[0] / 50);
  EXPECT_GT(diff[1], diff[0] / 200);
}

TEST(Euler, RefusesNonIdentityTrueOrientation) {
  std::mt19937 rng(5);
  SeedTable seed(1, 20, rng);
  seed.table.stations[7].true_pose.orientation = rotationFromPaperAngles(0.1, 0.0, 0.0);
  seed.table.stations[7].line = 42;
  try {
    fitPolynomial(seed.table, {1}, {RotationMode::Euler});
    FAIL() << "expected FitError";
  } catch (const FitError& e) {
    EXPECT_NE(std::string(e.what()).find(":42:"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("rotvec"), std::string::npos) << e.what();
  }
}

TEST(Refusal, TooFewStationsSaysHowManyTheOrderNeeds) {
  std::mt19937 rng(6);
  const PositionDistortion e(3, rng);
  const auto table = positionTable<double>(e, 19, rng);
  try {
    fitPolynomial(table, {3}, {RotationMode::None});
    FAIL() << "expected FitError";
  } catch (const FitError& err) {
    const std::string msg = err.what();
    EXPECT_NE(msg.find("at least 20 stations"), std::string::npos) << msg;
    EXPECT_NE(msg.find("has 19"), std::string::npos) << msg;
  }
  EXPECT_NO_THROW(fitPolynomial(positionTable<double>(e, 20, rng), {3}, {RotationMode::None}));
}

TEST(Refusal, CoplanarStationsAreRankDeficient) {
  std::mt19937 rng(8);
  for (int tilted = 0; tilted < 2; ++tilted) {
    CalibrationTabled t;
    for (int i = 0; i < 100; ++i) {
      Eigen::Vector3d m = test::randomPoint(rng, kLo, kHi);
      // All stations at one height, or all on the tilted plane x + y + z = 5.
      if (tilted) m.z() = 5 - m.x() - m.y(); else m.y() = 5;
      Stationd s;
      s.measured.position = s.true_pose.position = m;
      t.stations.push_back(s);
    }
    try {
      fitPolynomial(t, {2}, {RotationMode::None});
      FAIL() << "expected FitError, tilted=" << tilted;
    } catch (const FitError& err) {
      const std::string msg = err.what();
      EXPECT_NE(msg.find("rank"), std::string::npos) << msg;
      EXPECT_NE(msg.find("at least 10 stations"), std::string::npos) << msg;
    }
    // Order 0 (a constant offset) needs no spread and is fitted.
    EXPECT_NO_THROW(fitPolynomial(t, {0}, {RotationMode::None}));
  }
}

TEST(Refusal, OrientationModeNeedsOrientationColumns) {
  std::mt19937 rng(9);
  const PositionDistortion e(1, rng);
  const auto table = positionTable<double>(e, 20, rng);
  EXPECT_THROW(fitPolynomial(table, {1}, {RotationMode::RotVec}), FitError);
  EXPECT_THROW(fitPolynomial(table, {1}, {RotationMode::Euler}), FitError);
}

TEST(Fit, ReportsConditionNumberOfTheNormalisedDesign) {
  std::mt19937 rng(10);
  const PositionDistortion e(3, rng);
  const auto table = positionTable<double>(e, 500, rng);
  // Copies: the fits are temporaries (a reference into one is how ASan caught a use after scope).
  const auto d3 = fitPolynomial(table, {3}, {RotationMode::None}).report.design;
  const auto d6 = fitPolynomial(table, {6}, {RotationMode::None}).report.design;
  EXPECT_EQ(d3.rows, 500);
  EXPECT_EQ(d3.terms, 20);
  EXPECT_GT(d3.condition, 1.0);
  EXPECT_LT(d3.condition, 1e3);       // normalised monomials of order 3 are well conditioned
  EXPECT_GT(d6.condition, d3.condition);  // and get worse with the order
}

TEST(Fit, StreamingQrMatchesADenseSolveOnManyBlocks) {
  // 5000 rows cross several 1024-row blocks; compare against Eigen's dense column-pivoting QR.
  std::mt19937 rng(12);
  std::normal_distribution<double> n(0, 1);
  const int rows = 5000, cols = 12;
  Eigen::MatrixXd a(rows, cols), b(rows, 2);
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) a(i, j) = n(rng);
    for (int j = 0; j < 2; ++j) b(i, j) = n(rng);
  }
  StreamingLeastSquares<double> ls(cols, 2);
  for (int i = 0; i < rows; ++i) {
    const Eigen::VectorXd ar = a.row(i).transpose(), br = b.row(i).transpose();
    ls.addRow(ar.data(), br.data());
  }
  LeastSquaresReport rep;
  const Eigen::MatrixXd x = ls.solve(&rep, "test");
  const Eigen::MatrixXd want = a.colPivHouseholderQr().solve(b);
  EXPECT_LT((x - want).norm(), 1e-12);
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(a);
  EXPECT_NEAR(rep.condition, svd.singularValues()(0) / svd.singularValues()(cols - 1), 1e-9);
}

namespace {

// n stations in the box with an order-3 position distortion, 1 cm of noise, and measured
// orientations that vary smoothly (true orientation identity): the tables of the order-search tests.
CalibrationTabled noisyOrderThreeTable(int n, unsigned seed) {
  std::mt19937 rng(seed);
  const PositionDistortion e(3, rng);
  CalibrationTabled t;
  t.orientation = OrientationColumns::Quaternion;
  std::normal_distribution<double> noise(0, 0.01);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d m = test::randomPoint(rng, kLo, kHi);
    Stationd s;
    s.measured.position = m;
    s.true_pose.position = m + e(m) + emtc::drawVector3(noise, rng);
    s.measured.orientation = test::angleAxis(Eigen::Vector3d(0.1 * std::sin(m.x()), 0.05 * m.y() / 8, noise(rng)));
    t.stations.push_back(s);
  }
  return t;
}

}  // namespace

TEST(Fit, TheLeadingBlockOfTheFactorSolvesTheFirstColumnsAloneAndKeepsTheRankTest) {
  // A graded basis: the fit of the first t columns from the whole design's QR, with and without
  // the SVD, equals a dense QR of those columns; a rank-deficient leading block is refused
  // either way, and a full-rank one passes the bound that skips the SVD.
  std::mt19937 rng(13);
  std::normal_distribution<double> n(0, 1);
  const int rows = 300, cols = 10;
  Eigen::MatrixXd a(rows, cols), b(rows, 3);
  for (int i = 0; i < rows; ++i) {
    for (int j = 0; j < cols; ++j) a(i, j) = n(rng);
    for (int j = 0; j < 3; ++j) b(i, j) = n(rng);
  }
  a.col(6) = a.col(1) - 2 * a.col(4);  // columns 0..5 full rank; 0..6 and beyond deficient
  StreamingLeastSquares<double> ls(cols, 3, 128);
  for (int i = 0; i < rows; ++i) {
    const Eigen::VectorXd ar = a.row(i).transpose(), br = b.row(i).transpose();
    ls.addRow(ar.data(), br.data());
  }
  for (int t : {1, 3, 6}) {
    const Eigen::MatrixXd want = a.leftCols(t).colPivHouseholderQr().solve(b);
    LeastSquaresReport rep;
    EXPECT_LT((ls.solveLeading(t, &rep, "test") - want).norm(), 1e-12) << t;
    EXPECT_EQ(rep.rank, t);
    EXPECT_EQ(rep.terms, t);
    EXPECT_LT((ls.solveLeading(t, nullptr, "test") - want).norm(), 1e-12) << t;
    EXPECT_LT((ls.solveLeading(t, nullptr, "test", true) - want).norm(), 1e-12) << t;
  }
  for (int t : {7, 10}) {
    LeastSquaresReport rep;
    EXPECT_THROW(ls.solveLeading(t, &rep, "test"), FitError) << t;
    EXPECT_EQ(rep.rank, t - 1);
    EXPECT_THROW(ls.solveLeading(t, nullptr, "test"), FitError) << t;  // the bound fails, the SVD refuses
  }
  EXPECT_THROW(ls.solve(nullptr, "test"), FitError);
}

TEST(AutoOrder, EveryOrdersKFoldErrorFromOneFactorPerFoldEqualsRefittingEachOrder) {
  // kFoldRmsByOrder solves every order of a fold from its highest order's QR, on one volume;
  // refitting each order on each fold (fitFixedOrder, corrected under clamp) must give the same
  // errors, and the orders it cannot fit (too few stations per fold) stay NaN.
  const CalibrationTabled t = noisyOrderThreeTable(150, 501);
  FitOptions o;
  PolynomialSpec spec;
  spec.auto_order = true;
  const std::vector<char> wanted = {1, 1, 1, 1, 1, 1, 0};  // order 5 needs 56 of the 135 per fold; 6 not asked
  const auto got = kFoldRmsByOrder(t, wanted, spec, o);
  ASSERT_EQ(got.size(), wanted.size());
  const std::vector<int> fold = foldAssignment(t.size(), spec.order_folds, 1);
  for (int order = 0; order < 6; ++order) {
    PolynomialSpec fixed;
    fixed.order = order;
    double sum[6] = {0};
    for (int f = 0; f < spec.order_folds; ++f) {
      const CalibrationTabled train = selectStations(t, [&](std::size_t i) { return fold[i] != f; });
      const Calibrationd cal = fitFixedOrder(train, fixed, o).calibration;
      for (std::size_t i = 0; i < t.size(); ++i) {
        if (fold[i] != f) continue;
        const auto err = cal.errorFor(t.stations[i].measured.position, OutOfVolume::Clamp).e;
        double b[6];
        stationTargets(t, t.stations[i], o.rotation, o, b);
        for (int k = 0; k < 6; ++k) sum[k] += (b[k] - err[k]) * (b[k] - err[k]);
      }
    }
    for (int k = 0; k < 6; ++k) {
      const double want = std::sqrt(sum[k] / double(t.size()));
      EXPECT_NEAR(got[std::size_t(order)][std::size_t(k)], want, 1e-9 * want) << "order " << order << " output " << k;
    }
  }
  for (int k = 0; k < 6; ++k) EXPECT_TRUE(std::isnan(got[6][std::size_t(k)]));
  // The chosen fit: each output's coefficients are its own order's fit to the whole table.
  const FitResult<double> fit = fitPolynomial(t, spec, o);
  for (int k = 0; k < 6; ++k) {
    PolynomialSpec own;
    own.order = fit.report.output_orders[std::size_t(k)];
    const Eigen::VectorXd want = fitFixedOrder(t, own, o).calibration.coefficients().col(k);
    const Eigen::VectorXd have = fit.calibration.coefficients().col(k).head(want.size());
    EXPECT_LT((have - want).norm(), 1e-9 * (1 + want.norm())) << "output " << k << " order " << own.order;
    EXPECT_EQ(fit.calibration.coefficients().col(k).tail(fit.calibration.coefficients().rows() - want.size()).norm(), 0.0);
  }
}

TEST(AutoOrder, PressEqualsBruteForceLeaveOneOut) {
  // PRESS from one QR fit must equal refitting without each station in turn.
  const CalibrationTabled t = noisyOrderThreeTable(60, 500);
  FitOptions o;
  o.rotation = RotationMode::RotVec;
  for (int order : {1, 2, 3}) {
    const auto press = leaveOneOutRms(t, order, PolynomialSpec{}, o);
    double sum[6] = {0};
    for (std::size_t i = 0; i < t.size(); ++i) {
      CalibrationTabled rest = t;
      rest.stations.erase(rest.stations.begin() + long(i));
      const auto err = fitPolynomial(rest, {order}, o).calibration.errorAt(t.stations[i].measured.position);
      double b[6];
      stationTargets(t, t.stations[i], o.rotation, o, b);
      for (int k = 0; k < 6; ++k) sum[k] += (b[k] - err[k]) * (b[k] - err[k]);
    }
    for (int k = 0; k < 6; ++k) EXPECT_NEAR(press[std::size_t(k)], std::sqrt(sum[k] / double(t.size())), 1e-10 * (1 + press[std::size_t(k)])) << "order " << order << " output " << k;
  }
}

TEST(AutoOrder, PicksEachOutputsOwnOrder) {
  // dx of order 1, dy of order 3, dz of order 2, with a little noise: each output gets its order,
  // and the calibration's output x is exactly the order-1 fit of x.
  std::mt19937 rng(501);
  const RawPolynomial px(1, 0.5, rng), py(3, 0.5, rng), pz(2, 0.5, rng);
  CalibrationTabled t;
  std::normal_distribution<double> noise(0, 1e-4);
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector3d m = test::randomPoint(rng, kLo, kHi);
    Stationd s;
    s.measured.position = m;
    s.true_pose.position = m + Eigen::Vector3d(px(m), py(m), pz(m)) + emtc::drawVector3(noise, rng);
    t.stations.push_back(s);
  }
  const FitOptions o{RotationMode::None};
  PolynomialSpec spec;
  spec.auto_order = true;
  spec.max_order = 5;
  const FitResult<double> cal_fit = fitPolynomial(t, spec, o);
  const Calibrationd& cal = cal_fit.calibration;
  ASSERT_EQ(cal_fit.report.output_orders, (std::vector<int>{1, 3, 2}));
  EXPECT_EQ(cal.order(), 3);
  EXPECT_EQ(cal_fit.report.cv_rms.size(), 6u);
  const Calibrationd x1 = fitPolynomial(t, {1}, o).calibration;
  for (int i = 0; i < 20; ++i) {
    const Eigen::Vector3d m = test::randomPoint(rng, kLo, kHi);
    EXPECT_NEAR(cal.errorAt(m)[0], x1.errorAt(m)[0], 1e-12);
    EXPECT_NEAR(cal.errorAt(m)[1], py(m), 1e-3);
  }
  // Orders with fewer than 2 stations per term are not candidates.
  CalibrationTabled small = t;
  small.stations.resize(39);  // 39 < 2 * 20: order 3 and above excluded
  const FitResult<double> c_small_fit = fitPolynomial(small, spec, o);
  const Calibrationd& c_small = c_small_fit.calibration;
  EXPECT_LE(c_small.order(), 2);
  EXPECT_TRUE(std::isnan(c_small_fit.report.cv_rms[3][0]));
}

TEST(LegendreBasis, SameFitsAsMonomialsAndBetterConditioned) {
  std::mt19937 rng(600);
  const PositionDistortion e(5, rng);
  const auto table = positionTable<double>(e, 400, rng);
  PolynomialSpec mono{4};
  PolynomialSpec leg = mono;
  leg.basis = BasisType::Legendre;
  const FitOptions none{RotationMode::None};
  const Calibrationd cm = fitPolynomial(table, mono, none).calibration, cl = fitPolynomial(table, leg, none).calibration;
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d m = test::randomPoint(rng, kLo, kHi);
    EXPECT_LT((cm.correctPosition(m) - cl.correctPosition(m)).norm(), 1e-9);
  }
  mono.order = leg.order = 7;
  const double cond_m = fitPolynomial(table, mono, none).report.design.condition;
  const double cond_l = fitPolynomial(table, leg, none).report.design.condition;
  EXPECT_LT(cond_l * 5, cond_m) << "legendre " << cond_l << " monomial " << cond_m;
}
