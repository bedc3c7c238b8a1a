// Each model beyond the paper's polynomial checked against a known answer: the grid reproduces
// affine fields, the RBF interpolates, the look-up takes means, ridge PRESS is leave-one-out, the
// physics model finds its own class of metal.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <tuple>

#include "emtc/core/random.hpp"
#include "emtc/fitting.hpp"
#include "emtc/io/calibration_yaml.hpp"
#include "emtc/numerics/block_reflector.hpp"
#include "emtc/sim/scenarios.hpp"
#include "test_support.hpp"

using namespace emtc;
using test::RawPolynomial;

namespace {

const Eigen::Vector3d kLo(-4, 2, -4), kHi(4, 8, 4);

double positionError(const Calibrationd& cal, const Eigen::Vector3d& m, const Eigen::Vector3d& want) {
  return (cal.correctPosition(m) - want).norm();
}

// The physics model's own class of metal: a frame post beside the volume and a floor, the
// transmitter above (the room of the physics tests, in feet).
PhysicsParameters postAndFloor() {
  PhysicsParameters p;
  p.transmitter_position = Eigen::Vector3d(0, 8, 0);
  p.hemisphere = -Eigen::Vector3d::UnitY();
  p.dipoles.push_back({Eigen::Vector3d(9, 6, 2), 15.0});
  p.planes.push_back({Eigen::Vector3d::UnitY(), -1.0, 0.3});
  return p;
}

}  // namespace

TEST(GridModel, RecoversAnAffineDistortionExactlyEverywhereInTheBox) {
  std::mt19937 rng(1);
  const test::Affine dp(0.3, rng), w(0.05, rng);
  const auto table = test::poseTable(dp, w, 400, rng);
  const GridSpec spec{5, 0.1};
  const FitResult<double> cal_fit = fitModel(table, spec, FitOptions{});
  const Calibrationd& cal = cal_fit.calibration;
  ASSERT_EQ(cal.modelType(), ModelType::Grid);
  for (int i = 0; i < 100; ++i) {
    // Trilinear interpolation reproduces affine functions; inside the stations' box only.
    const Eigen::Vector3d m = test::randomPoint(rng, cal.volume().box.min(), cal.volume().box.max());
    EXPECT_LT(positionError(cal, m, m + dp(m)), 1e-9);
    EXPECT_LT((cal.errorAt(m).tail<3>() - w(m)).norm(), 1e-9);
  }
}

TEST(GridModel, RefusesMoreNodesThanTheStationsAndSmoothingDetermine) {
  std::mt19937 rng(2);
  const test::Affine dp(0.3, rng), w(0.05, rng);
  const auto table = test::poseTable(dp, w, 20, rng);
  const GridSpec spec{6, 0};  // 216 nodes, 20 stations, no smoothing
  try {
    fitModel(table, spec, FitOptions{});
    FAIL() << "expected FitError";
  } catch (const FitError& e) {
    EXPECT_NE(std::string(e.what()).find("grid 6^3 has 216 nodes"), std::string::npos) << e.what();
  }
}

TEST(LeastSquares, TheQrOfRowsBelowATriangleIsTheQrOfTheWholeStack) {
  // R^T R of the stack equals [T; A]^T [T; A], and the solution equals a full QR's, to 1e-12:
  // dense rows, and rows that start at a random column (as a grid's stencils do), so that rows
  // join inside and between the panels of 32 columns.
  std::mt19937 rng(31);
  std::normal_distribution<double> g(0, 1);
  for (const auto& [n, m, staggered] :
       {std::tuple<int, int, bool>{5, 3, false}, {40, 12, false}, {40, 90, false}, {100, 150, true}, {70, 40, true}}) {
    Eigen::MatrixXd t = Eigen::MatrixXd::Zero(n, n + 2), a(m, n + 2);
    for (int i = 0; i < n; ++i)
      for (int j = i; j < n; ++j) t(i, j) = g(rng);
    t.rightCols(2).setZero();  // a penalty's targets
    for (int i = 0; i < m; ++i) {
      const int start = staggered ? int(rng() % unsigned(n)) : 0;
      for (int j = 0; j < n + 2; ++j) a(i, j) = j < start ? 0.0 : g(rng);
    }
    const Eigen::MatrixXd r = qrOfRowsBelowTriangle<double>(t, a);
    Eigen::MatrixXd stack(n + m, n + 2);
    stack << t, a;
    const Eigen::MatrixXd rr = r.leftCols(n).triangularView<Eigen::Upper>();
    const Eigen::MatrixXd want = stack.leftCols(n).transpose() * stack.leftCols(n);
    EXPECT_LT((rr.transpose() * rr - want).norm(), 1e-12 * want.norm()) << n << " " << m << " " << staggered;
    const Eigen::MatrixXd x = rr.triangularView<Eigen::Upper>().solve(r.rightCols(2));
    const Eigen::MatrixXd x_full = stack.leftCols(n).householderQr().solve(stack.rightCols(2));
    EXPECT_LT((x - x_full).norm(), 1e-12 * x_full.norm()) << n << " " << m << " " << staggered;
  }
}

TEST(BlockReflector, IsTheQrsReflectorsAndItsTwoSidedProductIsThemAppliedOneAtATime) {
  // I - V T V^T equals Eigen's Householder sequence, and the lower triangle of Q^T G Q equals
  // that of the reflectors applied on both sides one at a time, to 1e-12 of |G|; the strictly
  // upper triangle is left as it was. Pivoted and plain QR, one to ten reflectors.
  std::mt19937 rng(33);
  std::normal_distribution<double> g(0, 1);
  for (const auto& [m, p] : {std::pair<int, int>{5, 1}, {7, 4}, {60, 4}, {200, 10}}) {
    Eigen::MatrixXd a(m, p), s(m, m);
    for (int i = 0; i < m; ++i)
      for (int j = 0; j < p; ++j) a(i, j) = g(rng);
    for (int i = 0; i < m; ++i)
      for (int j = 0; j <= i; ++j) s(i, j) = s(j, i) = g(rng);
    const Eigen::HouseholderQR<Eigen::MatrixXd> plain(a);
    const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> pivoted(a);
    const std::pair<Eigen::MatrixXd, BlockReflectord> cases[] = {
        {Eigen::MatrixXd(plain.householderQ()), BlockReflectord(plain.matrixQR(), plain.hCoeffs())},
        {Eigen::MatrixXd(pivoted.householderQ()), BlockReflectord(pivoted.matrixQR(), pivoted.hCoeffs())}};
    for (const auto& [q, block] : cases) {
      const Eigen::MatrixXd q_block = Eigen::MatrixXd::Identity(m, m) - block.v * block.t * block.v.transpose();
      EXPECT_LT((q_block - q).cwiseAbs().maxCoeff(), 1e-13) << m << " " << p;
      const Eigen::MatrixXd want = q.transpose() * s * q;
      Eigen::MatrixXd got = s;
      block.transformSymmetricLower(got);
      const Eigen::MatrixXd lower_error = (got - want).triangularView<Eigen::Lower>();
      EXPECT_LT(lower_error.cwiseAbs().maxCoeff(), 1e-12 * s.norm()) << m << " " << p;
      const Eigen::MatrixXd upper_change = (got - s).triangularView<Eigen::StrictlyUpper>();
      EXPECT_EQ(upper_change.cwiseAbs().maxCoeff(), 0.0) << m << " " << p;
    }
  }
}

TEST(GridModel, TheDenseSolveOnThePenaltysFactorEqualsTheSparseQrOfTheWholeSystem) {
  // Up to 8^3 nodes the grid is solved on the cached factor of its smoothing penalty; the node
  // values equal a sparse QR of [A; sw P] (the solve beyond 8^3) to 1e-10 of the largest.
  std::mt19937 rng(32);
  const RawPolynomial px(3, 0.3, rng), py(3, 0.3, rng), pz(3, 0.3, rng);
  auto dp = [&](const Eigen::Vector3d& x) { return Eigen::Vector3d(px(x), py(x), pz(x)); };
  const test::Affine w(0.05, rng);
  const auto table = test::poseTable(dp, w, 90, rng);
  for (const GridSpec spec : {GridSpec{2, 0.1}, GridSpec{3, 0.01}, GridSpec{7, 0.1}, GridSpec{8, 1.0}}) {
    const FitOptions o{};
    const Calibrationd cal = fitGrid(table, spec, o).calibration;
    const auto& got = std::get<GridField<double>>(cal.field()).values();
    const ScatteredData<double> d(table, o.rotation, o);
    const int n = spec.nodes;
    const std::array<int, 3> nodes{{n, n, n}};
    const GridField<double> shape(nodes, GridField<double>::Values::Zero(long(GridField<double>::nodeCount(nodes)), 6));
    const long m = d.u.rows(), nodes_total = long(GridField<double>::nodeCount(nodes));
    std::vector<Eigen::Triplet<double>> t;
    int node[8];
    double wt[8];
    for (long i = 0; i < m; ++i) {
      shape.stencil(d.u.row(i).transpose(), node, wt);
      for (int c = 0; c < 8; ++c) t.emplace_back(int(i), node[c], wt[c]);
    }
    const double sw = std::sqrt(spec.smoothing * double(m) / double(nodes_total));
    const long rows = grid_detail::penaltyRows<double>(shape, n, sw, m, &t);
    Eigen::SparseMatrix<double> a(rows, nodes_total);
    a.setFromTriplets(t.begin(), t.end());
    a.makeCompressed();
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(rows, 6);
    rhs.topRows(m) = d.b;
    Eigen::SparseQR<Eigen::SparseMatrix<double>, Eigen::COLAMDOrdering<int>> qr(a);
    const Eigen::MatrixXd want = qr.solve(rhs);
    EXPECT_LT((got - want).cwiseAbs().maxCoeff(), 1e-10 * want.cwiseAbs().maxCoeff()) << spec.label();
  }
}

TEST(GridModel, ASizesSmoothingsShareOneFactorOfTheStationsRowsAndGiveTheUncachedFitsBits) {
  // The selection's factor cache: a grid size's fits at every smoothing reduce the same stations'
  // rows, made once per (size, stations); a fit with the cache is the fit without it, bit for bit.
  std::mt19937 rng(33);
  const RawPolynomial px(3, 0.3, rng), py(3, 0.3, rng), pz(3, 0.3, rng);
  auto dp = [&](const Eigen::Vector3d& x) { return Eigen::Vector3d(px(x), py(x), pz(x)); };
  const test::Affine w(0.05, rng);
  const auto table = test::poseTable(dp, w, 150, rng);
  FitOptions cached;
  cached.factors = std::make_shared<FactorCache>();
  auto values = [](const FitResult<double>& f) { return std::get<GridField<double>>(f.calibration.field()).values(); };
  std::size_t expected_entries = 0;
  for (int n : {4, 6}) {
    ++expected_entries;
    for (double smoothing : {0.01, 0.1, 1.0}) {
      const GridSpec spec{n, smoothing};
      EXPECT_EQ(values(fitGrid(table, spec, cached)), values(fitGrid(table, spec, FitOptions{}))) << spec.label();
      EXPECT_EQ(cached.factors->size(), expected_entries) << spec.label();
    }
  }
  // Other stations (one coordinate moved by an ulp): their own factor.
  auto moved = table;
  moved.stations[17].measured.position.x() = std::nextafter(moved.stations[17].measured.position.x(), 1e9);
  EXPECT_EQ(values(fitGrid(moved, GridSpec{4, 0.1}, cached)), values(fitGrid(moved, GridSpec{4, 0.1}, FitOptions{})));
  EXPECT_EQ(cached.factors->size(), expected_entries + 1);
}

TEST(RbfModel, InterpolatesTheStationsAndReproducesItsLinearTail) {
  std::mt19937 rng(3);
  const RawPolynomial px(3, 0.3, rng), py(3, 0.3, rng), pz(3, 0.3, rng);
  auto dp = [&](const Eigen::Vector3d& x) { return Eigen::Vector3d(px(x), py(x), pz(x)); };
  const test::Affine w(0.05, rng);
  const auto table = test::poseTable(dp, w, 120, rng);
  for (RbfKernel k : {RbfKernel::Linear, RbfKernel::Cubic}) {
    const RbfSpec spec{k};
    const FitResult<double> cal_fit = fitModel(table, spec, FitOptions{});
    const Calibrationd& cal = cal_fit.calibration;
    for (const auto& s : table.stations) {
      EXPECT_LT((cal.correct(s.measured).position - s.true_pose.position).norm(), 1e-9);
      EXPECT_LT(rotationAngle(cal.correct(s.measured).orientation, s.true_pose.orientation), 1e-9);
    }
  }
  // An affine field is the tail alone: reproduced everywhere, weights ~0.
  const test::Affine a(0.3, rng);
  const auto affine = test::poseTable(a, w, 60, rng);
  const RbfSpec spec;
  const FitResult<double> cal_fit = fitModel(affine, spec, FitOptions{});
  const Calibrationd& cal = cal_fit.calibration;
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d m = test::randomPoint(rng, kLo, kHi);
    EXPECT_LT(positionError(cal, m, m + a(m)), 1e-9);
  }
}

TEST(RbfModel, TheNullSpaceCholeskyGivesTheSaddlePointsLuSolution) {
  // fitRbf solves the reduced (null-space) system by Cholesky, or the saddle point by LU where
  // that fails; either way its weights and tail must be the saddle point's solution, here built
  // and solved by a dense LU from the stored centres.
  std::mt19937 rng(31);
  std::normal_distribution<double> noise(0, 0.01);
  const test::Affine dp(0.3, rng), w(0.05, rng);
  auto noisy = [&](const Eigen::Vector3d& x) { return Eigen::Vector3d(dp(x) + emtc::drawVector3(noise, rng)); };
  const auto table = test::poseTable(noisy, w, 150, rng);
  const ScatteredData<double> d(table, RotationMode::RotVec, FitOptions{});
  const long m = long(table.size()), p = 4;
  for (RbfKernel k : {RbfKernel::Linear, RbfKernel::Cubic})
    for (double smoothing : {0.0, 1e-3, 0.1, 10.0}) {
      const RbfSpec spec{k, smoothing};
      const Calibrationd cal = fitModel(table, spec, FitOptions{}).calibration;
      const auto& field = std::get<RbfField<double>>(cal.field());
      Eigen::MatrixXd a = Eigen::MatrixXd::Zero(m + p, m + p), rhs = Eigen::MatrixXd::Zero(m + p, 6);
      double mean = 0;
      for (long i = 0; i < m; ++i)
        for (long j = 0; j < m; ++j) mean += std::abs(a(i, j) = RbfField<double>::phi(k, (d.u.row(i) - d.u.row(j)).norm()));
      // Smoothing with the sign under which the kernel is conditionally positive definite.
      a.topLeftCorner(m, m).diagonal().array() += (k == RbfKernel::Linear ? -1 : 1) * smoothing * mean / double(m * m);
      for (long i = 0; i < m; ++i) {
        a.block(i, m, 1, p) << 1, d.u(i, 0), d.u(i, 1), d.u(i, 2);
        a.block(m, i, p, 1) = a.block(i, m, 1, p).transpose();
      }
      rhs.topRows(m) = d.b;
      const Eigen::MatrixXd want = a.partialPivLu().solve(rhs);
      const double scale = want.cwiseAbs().maxCoeff();
      EXPECT_LT((field.weights() - want.topRows(m)).cwiseAbs().maxCoeff(), 1e-9 * scale) << spec.label();
      EXPECT_LT((cal.coefficients() - want.bottomRows(p)).cwiseAbs().maxCoeff(), 1e-9 * scale) << spec.label();
    }
}

TEST(RbfModel, SmoothingMovesEitherKernelsFitFromInterpolationToItsTailsLeastSquaresFitMonotonically) {
  // The smoothing spline: as lambda grows the misfit at the stations grows, the spline's energy
  // (w^T sigma Phi w, sigma the kernel's definite sign) falls, and the fit tends to the linear
  // tail's least-squares fit. Smoothing r with the wrong sign makes its system pass through
  // singularity on the way: the misfit jumps past the tail's.
  std::mt19937 rng(41);
  std::normal_distribution<double> noise(0, 0.01);
  const test::Affine field(0.3, rng), w(0.05, rng);
  auto dp = [&](const Eigen::Vector3d& x) { return Eigen::Vector3d(field(x) + emtc::drawVector3(noise, rng)); };
  const auto table = test::poseTable(dp, w, 150, rng);
  const ScatteredData<double> d(table, RotationMode::RotVec, FitOptions{});
  const long m = long(table.size());
  // The tail alone: the affine least-squares fit of the position errors.
  Eigen::MatrixXd tail(m, 4);
  for (long i = 0; i < m; ++i) tail.row(i) << 1, d.u(i, 0), d.u(i, 1), d.u(i, 2);
  const Eigen::MatrixXd b = d.b.leftCols(3);
  const double tail_misfit = (b - tail * tail.colPivHouseholderQr().solve(b)).norm();
  for (RbfKernel k : {RbfKernel::Linear, RbfKernel::Cubic}) {
    const double sigma = k == RbfKernel::Linear ? -1 : 1;
    double last_misfit = -1, last_energy = std::numeric_limits<double>::infinity();
    // From just above interpolation: interpolating noisy stations by r can be too ill-conditioned
    // for the fit to accept on one compiler and not another (clang's sanitized build refused 300).
    for (double smoothing : {1e-6, 1e-4, 1e-3, 1e-2, 0.1, 1.0, 10.0, 1e3, 1e5}) {
      const RbfSpec spec{k, smoothing};
      const Calibrationd cal = fitModel(table, spec, FitOptions{}).calibration;
      const auto& field = std::get<RbfField<double>>(cal.field());
      Eigen::MatrixXd fitted(m, 3);
      for (long i = 0; i < m; ++i) {
        const ErrorValues<double> e = cal.errorFor(table.stations[std::size_t(i)].measured.position, OutOfVolume::Extrapolate);
        fitted.row(i) = e.e.head<3>().transpose();
      }
      const double misfit = (b - fitted).norm();
      double energy = 0;
      for (long i = 0; i < m; ++i)
        for (long j = 0; j < m; ++j)
          energy += sigma * RbfField<double>::phi(k, (d.u.row(i) - d.u.row(j)).norm()) * field.weights().row(i).head<3>().dot(field.weights().row(j).head<3>());
      EXPECT_GE(misfit, last_misfit - 1e-12) << spec.label();
      EXPECT_LE(energy, last_energy * (1 + 1e-9) + 1e-15) << spec.label();
      EXPECT_GE(energy, -1e-12) << spec.label();
      EXPECT_LE(misfit, tail_misfit * (1 + 1e-9)) << spec.label();
      last_misfit = misfit;
      last_energy = energy;
    }
    EXPECT_NEAR(last_misfit, tail_misfit, 1e-3 * tail_misfit) << toString(k);
  }
}

TEST(RbfModel, SmoothingStopsInterpolatingNoise) {
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0, 0.01);
  const test::Affine dp(0.3, rng), w(0.05, rng);
  auto noisy = [&](const Eigen::Vector3d& x) { return Eigen::Vector3d(dp(x) + emtc::drawVector3(noise, rng)); };
  const auto table = test::poseTable(noisy, w, 200, rng);
  const RbfSpec exact, smooth{RbfKernel::Cubic, 0.1};
  const Calibrationd ce = fitModel(table, exact, FitOptions{}).calibration, cs = fitModel(table, smooth, FitOptions{}).calibration;
  double ee = 0, es = 0;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d m = test::randomPoint(rng, kLo + Eigen::Vector3d::Ones(), kHi - Eigen::Vector3d::Ones());
    ee += positionError(ce, m, m + dp(m));
    es += positionError(cs, m, m + dp(m));
  }
  EXPECT_LT(es, 0.8 * ee) << "smoothed " << es / 200 << " interpolating " << ee / 200;
}

TEST(LookupModel, WeightedMeanOfTheStationsAround) {
  std::mt19937 rng(5);
  auto constant = [](const Eigen::Vector3d&) { return Eigen::Vector3d(0.1, -0.2, 0.3); };
  auto w0 = [](const Eigen::Vector3d&) { return Eigen::Vector3d(0.01, 0.02, -0.03); };
  const auto table = test::poseTable(constant, w0, 50, rng);
  for (LookupWeight wt : {LookupWeight::Linear, LookupWeight::Bump}) {
    const LookupSpec spec{wt, 0.5};
    const FitResult<double> cal_fit = fitModel(table, spec, FitOptions{});
    const Calibrationd& cal = cal_fit.calibration;
    for (int i = 0; i < 50; ++i) {
      const Eigen::Vector3d m = test::randomPoint(rng, kLo, kHi);
      EXPECT_LT(positionError(cal, m, m + constant(m)), 1e-12);  // a mean of equal values
    }
  }
  // Two stations: the reading midway gets their mean; beyond the radius, the nearest one's.
  CalibrationTabled two = table;
  two.stations.resize(2);
  two.stations[0].measured.position = Eigen::Vector3d(-1, 0, 0);
  two.stations[1].measured.position = Eigen::Vector3d(1, 2, 2);
  two.stations[0].true_pose.position = two.stations[0].measured.position + Eigen::Vector3d(1, 0, 0);
  two.stations[1].true_pose.position = two.stations[1].measured.position + Eigen::Vector3d(0, 1, 0);
  const LookupSpec spec{LookupWeight::Linear, 2.0};  // normalised: the box is [-1,1]^3, the stations sqrt(12) apart
  const FitResult<double> cal_fit = fitModel(two, spec, FitOptions{});
  const Calibrationd& cal = cal_fit.calibration;
  EXPECT_LT((cal.errorAt(Eigen::Vector3d(0, 1, 1)).head<3>() - Eigen::Vector3d(0.5, 0.5, 0)).norm(), 1e-12);
  EXPECT_LT((cal.errorAt(Eigen::Vector3d(-0.9, 0.1, 0.1)).head<3>() - Eigen::Vector3d(1, 0, 0)).norm(), 1e-12);
}

// The cell grid finds the stations within the radius; the sum is the full scan's, bit for bit:
// inside and far outside the stations, clustered stations, a radius smaller than the spacing
// (the nearest station's values), and a cell crowded past the candidate buffer.
TEST(LookupModel, TheCellGridGivesTheFullScanBitForBit) {
  std::mt19937 rng(50);
  std::uniform_real_distribution<double> u(-1, 1), v(-0.3, 0.3);
  auto full_scan = [](const LookupField<double>& f, const Eigen::Vector3d& x) {  // the field before the grid
    Eigen::Matrix<double, 6, 1> acc = Eigen::Matrix<double, 6, 1>::Zero();
    double wsum = 0, best = std::numeric_limits<double>::infinity();
    long nearest = 0;
    for (long i = 0; i < f.centers().rows(); ++i) {
      const double d2 = (f.centers().row(i).transpose() - x).squaredNorm();
      if (d2 < best) {
        best = d2;
        nearest = i;
      }
      const double w = LookupField<double>::weightAt(f.weight(), std::sqrt(d2), f.radius());
      if (w <= 0) continue;
      wsum += w;
      for (int o = 0; o < 6; ++o) acc[o] += w * f.values()(i, o);
    }
    if (wsum > 0) return Eigen::Matrix<double, 6, 1>(acc / wsum);
    return Eigen::Matrix<double, 6, 1>(f.values().row(nearest).transpose());
  };
  for (int stations : {40, 500, 3000}) {
    for (double radius : {0.05, 0.3, 1.5}) {
      LookupField<double>::Centers c(stations, 3);
      LookupField<double>::Values val(stations, 6);
      for (int i = 0; i < stations; ++i) {
        // A third of them in one tight cluster: a cell holds hundreds.
        c.row(i) = i % 3 == 0 ? Eigen::Vector3d(Eigen::Vector3d(0.5, 0.5, 0) + 0.01 * emtc::drawVector3(u, rng)).transpose()
                              : emtc::drawVector3(u, rng).transpose();
        for (int o = 0; o < 6; ++o) val(i, o) = v(rng);
      }
      for (LookupWeight wt : {LookupWeight::Linear, LookupWeight::Bump}) {
        const LookupField<double> f(c, val, wt, radius);
        for (int n = 0; n < 400; ++n) {
          const double reach = n < 300 ? 1.1 : 5.0;
          const Eigen::Vector3d x = n % 7 == 0 ? Eigen::Vector3d(c.row(n % stations).transpose()) : Eigen::Vector3d(reach * emtc::drawVector3(u, rng));
          Eigen::Matrix<double, 6, 1> e = Eigen::Matrix<double, 6, 1>::Zero();
          f.addTo(x, e.data());
          ASSERT_EQ(e, full_scan(f, x)) << stations << " stations, radius " << radius << ", at " << x.transpose();
        }
      }
    }
  }
}

TEST(Ridge, TinyPenaltyIsPlainLeastSquaresAndPressIsStillLeaveOneOut) {
  std::mt19937 rng(6);
  const RawPolynomial px(2, 0.3, rng), py(2, 0.3, rng), pz(2, 0.3, rng);
  std::normal_distribution<double> noise(0, 0.01);
  auto dp = [&](const Eigen::Vector3d& x) {
    return Eigen::Vector3d(Eigen::Vector3d(px(x), py(x), pz(x)) + emtc::drawVector3(noise, rng));
  };
  const test::Affine w(0.05, rng);
  auto table = test::poseTable(dp, w, 80, rng);
  // Two stations at each corner of the box: leaving one out keeps the box (the normalisation,
  // which the penalty depends on), as PRESS assumes.
  for (int c = 0; c < 16; ++c) {
    Stationd s = table.stations[std::size_t(c)];
    s.measured.position = Eigen::Vector3d(c & 1 ? kHi.x() : kLo.x(), c & 2 ? kHi.y() : kLo.y(), c & 4 ? kHi.z() : kLo.z());
    s.true_pose.position = s.measured.position + dp(s.measured.position);
    table.stations.push_back(s);
  }
  PolynomialSpec plain{4};
  plain.basis = BasisType::Legendre;
  PolynomialSpec tiny = plain, ridge = plain;
  tiny.ridge = 1e-14;
  ridge.ridge = 1e-2;
  const FitOptions rotvec{RotationMode::RotVec};
  const Calibrationd cp = fitPolynomial(table, plain, rotvec).calibration, ct = fitPolynomial(table, tiny, rotvec).calibration,
                     cr = fitPolynomial(table, ridge, rotvec).calibration;
  EXPECT_LT((cp.coefficients() - ct.coefficients()).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_GT((cp.coefficients() - cr.coefficients()).cwiseAbs().maxCoeff(), 1e-4);  // the penalty does something
  // The penalty shrinks every coefficient but the constant.
  EXPECT_LT(cr.coefficients().bottomRows(cr.coefficients().rows() - 1).norm(), cp.coefficients().bottomRows(cp.coefficients().rows() - 1).norm());
  // Ridge PRESS equals brute-force leave-one-out ridge refits.
  const auto press = leaveOneOutRms(table, 4, ridge, rotvec);
  double sum[6] = {0, 0, 0, 0, 0, 0};
  for (std::size_t i = 0; i < table.size(); ++i) {
    CalibrationTabled rest = table;
    rest.stations.erase(rest.stations.begin() + long(i));
    // The penalty is per station: keep lambda * m the same as in the full fit.
    PolynomialSpec o = ridge;
    o.ridge = ridge.ridge * double(table.size()) / double(rest.size());
    const auto e = fitPolynomial(rest, o, rotvec).calibration.errorAt(table.stations[i].measured.position);
    double b[6];
    stationTargets(table, table.stations[i], RotationMode::RotVec, rotvec, b);
    for (int k = 0; k < 6; ++k) sum[k] += (b[k] - e[k]) * (b[k] - e[k]);
  }
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(press[std::size_t(k)], std::sqrt(sum[k] / double(table.size())), 1e-10) << k;
}

TEST(PhysicsModel, NewtonInvertsTheForwardModel) {
  PhysicsParameters p;
  p.transmitter_position = Eigen::Vector3d(0, 8, 0);
  p.hemisphere = -Eigen::Vector3d::UnitY();
  p.dipoles.push_back({Eigen::Vector3d(9, 6, 1), 10.0});  // a frame post beside the volume
  p.planes.push_back({Eigen::Vector3d::UnitY(), -1.0, 0.3});
  const PhysicsForward f(p);
  std::mt19937 rng(15);
  for (int i = 0; i < 50; ++i) {
    Posed t;
    t.position = test::randomPoint(rng, kLo, Eigen::Vector3d(4, 6, 4));
    const Posed m = f.measure(t);
    Eigen::Vector3d back;
    Eigen::Quaterniond e;
    ASSERT_TRUE(f.invert(m.position, m.position, &back, &e, 1e-12));
    EXPECT_LT((back - t.position).norm(), 1e-9);
    EXPECT_LT(rotationAngle(e, m.orientation), 1e-9);  // R_meas = E R_true with R_true = I
  }
}

TEST(PhysicsModel, ItsForwardModelIsTheSimulatedTrackerWithTheSameMetalAndItsPositionSolveIgnoresTheRotation) {
  // The forward model sums its precomputed sources D(x - a) M; the simulator computes each term
  // from the metal. A turned, moved transmitter, two dipoles and two planes.
  PhysicsParameters p;
  p.transmitter_position = Eigen::Vector3d(1, 8, -2);
  p.transmitter_orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 1, 0).normalized()));
  p.hemisphere = -Eigen::Vector3d::UnitY();
  p.dipoles.push_back({Eigen::Vector3d(9, 6, 1), 10.0});
  p.dipoles.push_back({Eigen::Vector3d(-7, 3, 5), 4.0});
  p.planes.push_back({Eigen::Vector3d::UnitY(), -1.0, 0.3});
  p.planes.push_back({Eigen::Vector3d(0, 1, 0.2).normalized(), 12.0, -0.2});
  const PhysicsForward f(p);
  sim::DipoleTrackerd sim;
  sim.hemisphere = p.hemisphere;
  const Eigen::Matrix3d rt = p.transmitter_orientation.conjugate().toRotationMatrix();
  for (const auto& d : p.dipoles) sim.metal.dipoles.push_back({rt * (d.position - p.transmitter_position), d.polarisability * Eigen::Matrix3d::Identity()});
  for (const auto& pl : p.planes) {
    sim::ImagePlane<double> q;
    q.normal = rt * pl.normal;
    q.offset = pl.offset - pl.normal.dot(p.transmitter_position);
    q.strength = pl.strength;
    sim.metal.planes.push_back(q);
  }
  const Posed transmitter(p.transmitter_orientation, p.transmitter_position);
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> u(-8, 8);
  for (int i = 0; i < 500; ++i) {
    Posed t;
    t.position = p.transmitter_position + p.transmitter_orientation * Eigen::Vector3d(u(rng), -std::abs(u(rng)) - 1, u(rng));
    t.orientation = test::randomRotation(rng);
    const Posed want = transmitter * sim.measure(transmitter.inverseTimes(t));  // the exact solve (SVD)
    const Posed got = f.measure(t);
    EXPECT_LT((got.position - want.position).norm(), 1e-11 * want.position.norm()) << i;
    EXPECT_LT(rotationAngle(got.orientation, want.orientation), 1e-11) << i;
    EXPECT_LT((f.measurePosition(t.position) - got.position).norm(), 1e-12 * got.position.norm()) << i;
  }
}

TEST(PhysicsModel, LevenbergMarquardtMovesOnlyTheFreeParametersOfAStagewiseStart) {
  // The stagewise search fits a new dipole alone first: every other packed parameter held
  // exactly, the cost no higher than at the start.
  const PhysicsParameters truth = postAndFloor();
  const PhysicsForward f(truth);
  std::mt19937 rng(24);
  CalibrationTabled t;
  t.orientation = OrientationColumns::Quaternion;
  for (int i = 0; i < 40; ++i) {
    Stationd s;
    s.true_pose.position = test::randomPoint(rng, Eigen::Vector3d(-4, 1, -4), Eigen::Vector3d(4, 5, 4));
    s.true_pose.orientation = test::randomRotation(rng);
    s.measured = f.measure(s.true_pose);
    t.stations.push_back(s);
  }
  PhysicsParameters start = truth;
  start.dipoles[0] = {Eigen::Vector3d(7, 4, 4), 5.0};  // the dipole moved and weakened, the plane kept
  start.planes[0].strength = 0.2;                       // and the plane's strength off
  physics_detail::PhysicsBounds b;
  b.center = Eigen::Vector3d(0, 3, 0);
  b.reach = 30;
  const Eigen::VectorXd x0 = physics_detail::packPhysics(start, b);
  const double before = physics_detail::physicsResiduals(t, start, 1.0).squaredNorm();
  PhysicsParameters fitted = start;
  const double after = physics_detail::levenbergMarquardt(t, &fitted, 1.0, 40, b, {0, 1, 2, 3});
  const Eigen::VectorXd x1 = physics_detail::packPhysics(fitted, b);
  EXPECT_LT(after, 0.9 * before);  // the plane, held wrong, keeps the rest
  EXPECT_GT((x1.head<4>() - x0.head<4>()).norm(), 1e-3);  // the dipole moved
  const PhysicsParameters held = physics_detail::unpackPhysics(start, x0, b);  // the start as Levenberg-Marquardt sees it
  EXPECT_EQ(fitted.planes[0].strength, held.planes[0].strength);
  EXPECT_EQ(fitted.planes[0].offset, held.planes[0].offset);
  // All free: the plane's strength is recovered with the dipole.
  PhysicsParameters joint = start;
  EXPECT_LT(physics_detail::levenbergMarquardt(t, &joint, 1.0, 80, b), 1e-12 * before);
  EXPECT_NEAR(joint.planes[0].strength, 0.3, 1e-5);
  EXPECT_LT((joint.dipoles[0].position - truth.dipoles[0].position).norm(), 1e-4);
}

TEST(PhysicsModel, NoTruePositionIsReportedBehindTheHemispheresPlaneSoNewtonStopsThereAtOnce) {
  // A transmitter turned and moved: the plane is through it, normal to its hemisphere axis.
  PhysicsParameters p;
  p.transmitter_position = Eigen::Vector3d(1, 8, -2);
  p.transmitter_orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 1, 0).normalized()));
  p.hemisphere = -Eigen::Vector3d::UnitY();
  p.dipoles.push_back({Eigen::Vector3d(9, 6, 1), 10.0});
  const PhysicsForward f(p);
  const Eigen::Vector3d axis = p.transmitter_orientation * p.hemisphere;  // the hemisphere in the table frame
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> u(-10, 10);
  int behind = 0;
  for (int i = 0; i < 2000; ++i) {
    Posed t;
    t.position = p.transmitter_position + emtc::drawVector3(u, rng);
    const Posed m = f.measure(t);
    EXPECT_TRUE(f.reportable(m.position)) << m.position.transpose();  // every reading is in front
    EXPECT_GE((m.position - p.transmitter_position).dot(axis), -1e-9);
    // The mirror image of a reading through the plane is never reported.
    const Eigen::Vector3d r = m.position - p.transmitter_position;
    const Eigen::Vector3d mirrored = p.transmitter_position + r - 2 * r.dot(axis) * axis;
    if (r.dot(axis) > 1e-6 * r.norm()) {
      ++behind;
      EXPECT_FALSE(f.reportable(mirrored));
      Eigen::Vector3d back;
      Eigen::Quaterniond e;
      EXPECT_FALSE(f.invert(mirrored, mirrored, &back, &e, 1e-10));
    }
  }
  EXPECT_GT(behind, 1900);
}

namespace {

long g_position_solves = 0;  // the forward model's cost: its tracker's position solves (one thread)

/// The dipole tracker, counting its position solves (BasicPhysicsForward calls it statically).
struct CountingTracker : sim::DipoleTrackerd {
  Eigen::Vector3d solvePosition(const Eigen::Matrix3d& s) const {
    ++g_position_solves;
    return sim::DipoleTrackerd::solvePosition(s);
  }
};

/// Newton as a user would write it without emtc: 30 full steps, a central-difference Jacobian at
/// every step, invert()'s step cap, no cut.
template <typename Forward>
bool plainNewton(const Forward& f, const Eigen::Vector3d& measured, const Eigen::Vector3d& transmitter, double tol, Eigen::Vector3d* truth) {
  if (!f.reportable(measured)) return false;
  Eigen::Vector3d x = measured;
  const double scale = std::max(1e-9, (measured - transmitter).norm());
  for (int it = 0; it < 30; ++it) {
    const Eigen::Vector3d r = f.measurePosition(x) - measured;
    if (!r.allFinite()) return false;
    if (r.norm() < tol) {
      *truth = x;
      return true;
    }
    Eigen::Vector3d step = f.positionJacobian(x, 1e-6 * scale).colPivHouseholderQr().solve(-r);
    if (!step.allFinite()) return false;
    if (step.norm() > 0.25 * scale) step *= 0.25 * scale / step.norm();
    x += step;
  }
  return false;
}

}  // namespace

TEST(PhysicsModel, TheInverseSolvesWhatPlainNewtonSolvesInsideTheVolumeAndNearlyAllBeyondItInUnderHalfItsSolves) {
  // The bundled CAVE's fitted metal (test/data/v1/cave_physics.yaml: four dipoles, two planes),
  // a 12^3 lattice over its volume grown by half on every side as the tabulation grows it, where
  // many nodes are beyond what any true position reports.
  PhysicsParameters p;
  p.transmitter_position = Eigen::Vector3d(0.06, 8.42, -2.32);
  p.hemisphere = -Eigen::Vector3d::UnitY();
  p.dipoles.push_back({Eigen::Vector3d(3.986170489327322, 8.010431439521671, 4.053694438633042), -2.5223370328368054e-05});
  p.dipoles.push_back({Eigen::Vector3d(8.073361611787838, 8.57104857731844, -1.5908136489451201), 30.436594697202022});
  p.dipoles.push_back({Eigen::Vector3d(-7.159953276426627, 7.792535891674632, 2.939123746647725), 10.949096460899252});
  p.dipoles.push_back({Eigen::Vector3d(-7.062296653429084, 7.602557222304967, -2.87588973788087), 9.831859033776691});
  p.planes.push_back({-Eigen::Vector3d::UnitY(), -9.87705034626464, 0.12807001635656004});
  p.planes.push_back({-Eigen::Vector3d::UnitY(), -0.10658546373162989, 0.20742074302029806});
  const BasicPhysicsForward<CountingTracker> f(p);
  const Eigen::Vector3d lo(-3.9091799659551993, 1.654983253394426, -4.20495786422462), hi(3.910242454771432, 7.9843322243163435, 5.231947126577099);
  const double tol = 1e-10 * (hi - lo).norm();
  long plain_solves = 0, cut_solves = 0;
  int solved = 0, unsolved = 0, other_root = 0, extra = 0, lost = 0;
  const int n = 12;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        const Eigen::Vector3d u = Eigen::Vector3d(i, j, k) / double(n - 1);
        const Eigen::Vector3d m = lo - 0.5 * (hi - lo) + 2 * u.cwiseProduct(hi - lo);
        Eigen::Vector3d want, got;
        Eigen::Quaterniond e;
        g_position_solves = 0;
        const bool plain = plainNewton(f, m, p.transmitter_position, tol, &want);
        plain_solves += g_position_solves;
        g_position_solves = 0;
        const bool cut = f.invert(m, m, &got, &e, tol);
        cut_solves += g_position_solves;  // (measure() of the error rotation solves inside the base tracker: not counted)
        // Inside the volume the same nodes solved, at the same root to the tolerance (both stop
        // within it of the root, and the map's Jacobian is near the identity there). Past it,
        // where the metal folds the map, the two take different paths from the same start: a
        // few nodes have a second root, and either may find one where the other does not.
        const bool inside = (m.array() >= lo.array()).all() && (m.array() <= hi.array()).all();
        if (inside) ASSERT_EQ(cut, plain) << m.transpose();
        if (cut) EXPECT_LT((f.measurePosition(got) - m).norm(), tol) << m.transpose();
        if (cut && !plain) ++extra;
        if (plain && !cut) ++lost;
        if (plain && cut) {
          if (inside) EXPECT_LT((got - want).norm(), 10 * tol) << m.transpose();
          else if ((got - want).norm() > 10 * tol) ++other_root;
          ++solved;
        } else if (f.reportable(m) && !cut && !plain) {
          ++unsolved;
        }
      }
  EXPECT_GT(solved, 500);
  EXPECT_GT(unsolved, 100);  // reportable, yet no true position reports them
  EXPECT_LE(other_root + extra + lost, solved / 50);
  EXPECT_LT(double(cut_solves), 0.5 * double(plain_solves)) << cut_solves << " of " << plain_solves;
  std::printf("Newton-Broyden over 12^3 nodes: %d solved by both (%d past the volume at another root), %d by it alone, %d by plain Newton "
              "alone, %d reportable but unsolved by both; %ld position solves, %ld by plain Newton\n", solved, other_root, extra, lost, unsolved,
              cut_solves, plain_solves);
}

// The lattice nodes Newton cannot invert take the values of the nearest good node (L1 on the
// lattice, of equals the lowest index): the breadth-first search gives what a scan of every good
// node gives, on random and structured masks of several sizes and densities.
TEST(PhysicsModel, FailedLatticeNodesTakeTheNearestGoodNodeOfLowestIndexAsAScanOfEveryGoodNodeFinds) {
  auto scan = [](const std::vector<char>& good, int n) {
    std::vector<long> from(good.size(), -1);
    for (long r = 0; r < long(good.size()); ++r) {
      long bd = std::numeric_limits<long>::max();
      for (long g = 0; g < long(good.size()); ++g) {
        if (!good[std::size_t(g)]) continue;
        const long d = std::abs(g % n - r % n) + std::abs((g / n) % n - (r / n) % n) + std::abs(g / (long(n) * n) - r / (long(n) * n));
        if (d < bd) bd = d, from[std::size_t(r)] = g;
      }
    }
    return from;
  };
  std::mt19937 rng(5);
  int masks = 0;
  for (int n : {2, 3, 5, 8, 13}) {
    const std::size_t nodes = std::size_t(n) * std::size_t(n) * std::size_t(n);
    for (double density : {0.0, 0.002, 0.03, 0.2, 0.5, 0.9, 1.0}) {
      for (int rep = 0; rep < 3; ++rep) {
        std::bernoulli_distribution keep(density);
        std::vector<char> good(nodes);
        for (auto& g : good) g = keep(rng);
        EXPECT_EQ(nearestGoodNode(good, n), scan(good, n)) << n << "^3, density " << density;
        ++masks;
      }
    }
    // Structured: one good node at the far corner; a good half-space (as behind the hemisphere's
    // plane, where every node fails); a good shell with a failed core.
    std::vector<char> corner(nodes, 0), half(nodes, 0), shell(nodes, 0);
    corner.back() = 1;
    for (std::size_t q = 0; q < nodes; ++q) {
      const long i = long(q) % n, j = (long(q) / n) % n, k = long(q) / (long(n) * n);
      half[q] = k >= n / 2;
      shell[q] = i == 0 || j == 0 || k == 0 || i == n - 1 || j == n - 1 || k == n - 1;
    }
    for (const auto* mask : {&corner, &half, &shell}) {
      EXPECT_EQ(nearestGoodNode(*mask, n), scan(*mask, n)) << n << "^3, structured";
      ++masks;
    }
  }
  EXPECT_EQ(masks, 5 * (7 * 3 + 3));
}

TEST(PhysicsModel, FitsTheMetalOfASimulatedRoomAndCorrectsBetweenAndBeyondTheStations) {
  // The model's own class of metal (one dipole, one floor), a coarse 3x3x3 grid of stations.
  const PhysicsParameters truth = postAndFloor();
  const PhysicsForward f(truth);
  std::mt19937 rng(16);
  CalibrationTabled t;
  t.source = "room.csv";
  t.length_unit = LengthUnit::Foot;
  t.orientation = OrientationColumns::Quaternion;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) {
        Stationd s;
        s.true_pose.position = Eigen::Vector3d(-4 + 4 * i, 1 + 2 * j, -4 + 4 * k);
        s.true_pose.orientation = test::randomRotation(rng);
        s.measured = f.measure(s.true_pose);
        t.stations.push_back(s);
      }
  PhysicsSpec po;
  po.transmitter_position = truth.transmitter_position;
  po.distorters = 1;
  po.planes = 1;
  const Calibrationd cal = fitPhysics(t, po, FitOptions{}).calibration;
  ASSERT_EQ(cal.modelType(), ModelType::Physics);
  EXPECT_LT(std::get<PhysicsField<double>>(cal.field()).parameters().rms_residual, 1e-4);
  // Random poses between the stations and up to 1 ft beyond them: the physics model against
  // the order-2 polynomial and the RBF fitted to the same 27 stations.
  const Calibrationd poly = fitPolynomial(t, {2}, {RotationMode::RotVec}).calibration, cr = fitModel(t, RbfSpec{}, FitOptions{}).calibration;
  double e_phys = 0, e_poly = 0, e_rbf = 0, raw = 0;
  for (int i = 0; i < 200; ++i) {
    Posed truth_pose;
    truth_pose.position = test::randomPoint(rng, Eigen::Vector3d(-5, 0.5, -5), Eigen::Vector3d(5, 5.5, 5));
    truth_pose.orientation = test::randomRotation(rng);
    const Posed m = f.measure(truth_pose);
    raw += (m.position - truth_pose.position).norm();
    e_phys += (cal.correct(m).position - truth_pose.position).norm();
    e_poly += (poly.correct(m).position - truth_pose.position).norm();
    e_rbf += (cr.correct(m).position - truth_pose.position).norm();
  }
  EXPECT_LT(e_phys, 0.05 * raw) << "physics " << e_phys / 200 << " raw " << raw / 200;
  EXPECT_LT(e_phys, 0.5 * std::min(e_poly, e_rbf)) << "physics " << e_phys / 200 << " poly " << e_poly / 200 << " rbf " << e_rbf / 200;
  // Round trip: the file holds the parameters and the tabulated inverse, bit for bit.
  const Calibrationd back = io::calibrationFromYaml(io::calibrationToYaml(cal), "phys.yaml");
  for (const auto& s : t.stations) EXPECT_EQ(back.correct(s.measured).position, cal.correct(s.measured).position);
}

TEST(PhysicsModel, ItsParametersStayPhysicalWhereverLevenbergMarquardtSteps) {
  // Any unconstrained vector maps to positive polarisabilities, image strengths in (-1, 1), and
  // dipoles and planes within the reach; a physical set maps back to itself.
  physics_detail::PhysicsBounds b;
  b.center = Eigen::Vector3d(1, 2, 3);
  b.reach = 10;
  PhysicsParameters shape;
  shape.dipoles.push_back({Eigen::Vector3d(4, 5, 6), 2.5});
  shape.planes.push_back({Eigen::Vector3d::UnitY(), 7.0, -0.4});
  const Eigen::VectorXd v = physics_detail::packPhysics(shape, b);
  const PhysicsParameters back = physics_detail::unpackPhysics(shape, v, b);
  EXPECT_LT((back.dipoles[0].position - shape.dipoles[0].position).norm(), 1e-12);
  EXPECT_NEAR(back.dipoles[0].polarisability, 2.5, 1e-12);
  EXPECT_NEAR(back.planes[0].offset, 7.0, 1e-12);
  EXPECT_NEAR(back.planes[0].strength, -0.4, 1e-12);
  for (double big : {-1e6, -30.0, 30.0, 1e6}) {
    const PhysicsParameters p = physics_detail::unpackPhysics(shape, Eigen::VectorXd::Constant(v.size(), big), b);
    EXPECT_LE((p.dipoles[0].position - b.center).norm(), b.reach + 1e-9);
    EXPECT_GE(p.dipoles[0].polarisability, 0);
    EXPECT_LE(std::abs(p.planes[0].offset - b.center.y()), b.reach + 1e-9);
    EXPECT_LE(std::abs(p.planes[0].strength), 1.0);
  }
}

TEST(PhysicsModel, RefusesATableWhoseStationsStraddleTheTransmitter) {
  // A table in a room frame fitted as if the tracker frame's origin were the transmitter.
  std::mt19937 rng(3);
  const test::Affine w(0.02, rng), dp(0.2, rng);
  const CalibrationTabled t = test::poseTable(dp, w, 60, rng, {-4, -4, -4}, {4, 4, 4});
  try {
    fitPhysics(t, PhysicsSpec{}, FitOptions{});
    FAIL() << "fitted";
  } catch (const FitError& e) {
    EXPECT_NE(std::string(e.what()).find("test.csv: line "), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("--transmitter"), std::string::npos) << e.what();
  }
  // It is a candidate of --model auto unless switched off, and then simply not fitted.
  SelectionOptions sel;
  auto has_physics = [](const std::vector<ModelSpec>& c) {
    return std::any_of(c.begin(), c.end(), [](const ModelSpec& s) { return std::holds_alternative<PhysicsSpec>(s); });
  };
  EXPECT_TRUE(has_physics(candidateModels(t, sel)));
  EXPECT_FALSE(has_physics(candidateModels(t, sel, "grid")));
  sel.physics.reset();
  EXPECT_FALSE(has_physics(candidateModels(t, sel)));
}

// The error model (calibration/error_model.hpp) against the true errors of a simulated CAVE:
// its mean estimate where the validation points are is the size of their real error, it grows
// away from the stations, and outside the volume it grows with the distance.
TEST(ErrorModel, EstimatesTheSizeOfTheRealErrorAndGrowsOutsideTheVolume) {
  const sim::Scenario sc = sim::makeScenario("cave", 1);
  std::mt19937 rng(4);
  const CalibrationTabled table = sim::recordTable(sc, sc.calibration, rng, true, "cave.csv");
  const PolynomialSpec spec{3};
  const FitResult<double> fit = fitPolynomial(table, spec, FitOptions{});
  const Calibrationd cal = withHeldOutErrorModel(fit.calibration, table, ModelSpec(spec), FitOptions{}, SelectionOptions{});
  ASSERT_TRUE(cal.errorModel());
  const ErrorModel& m = *cal.errorModel();
  EXPECT_NE(m.source.find("fold cross-validation"), std::string::npos) << m.source;
  EXPECT_GT(m.spacing, 1.5);  // the 2 ft grid, less the placement jitter
  EXPECT_LT(m.spacing, 2.5);
  // Inside the volume, at the validation points (random places between the stations).
  double real2 = 0, predicted2 = 0;
  int n = 0;
  for (const auto& v : sc.validation) {
    const Posed reading = sc.toRoom(sc.tracker.measure(sc.toTransmitter(v), rng));
    if (!cal.inVolume(reading.position)) continue;
    real2 += (cal.correct(reading).position - v.position).squaredNorm();
    predicted2 += std::pow(m.sigmaAt(reading.position, cal.volume()).first, 2);
    ++n;
  }
  ASSERT_GT(n, 40);
  const double real = std::sqrt(real2 / n), predicted = std::sqrt(predicted2 / n);
  std::printf("error model: real rms %.4f ft, estimated %.4f ft at %d validation points\n", real, predicted, n);
  EXPECT_GT(predicted, 0.5 * real);
  EXPECT_LT(predicted, 2.0 * real);
  // Local: at the station the model missed most when it was held out, larger than at the one it
  // missed least; far outside it grows with the distance.
  ASSERT_EQ(m.station_position_error.size(), m.stations.size());
  const auto worst = std::max_element(m.station_position_error.begin(), m.station_position_error.end());
  const auto best = std::min_element(m.station_position_error.begin(), m.station_position_error.end());
  EXPECT_GT(m.sigmaAt(m.stations[std::size_t(worst - m.station_position_error.begin())], cal.volume()).first,
            m.sigmaAt(m.stations[std::size_t(best - m.station_position_error.begin())], cal.volume()).first);
  const Eigen::Vector3d at = m.stations.front();
  const Eigen::Vector3d out1 = cal.volume().box.max() + Eigen::Vector3d::Constant(1), out3 = cal.volume().box.max() + Eigen::Vector3d::Constant(3);
  EXPECT_GT(m.sigmaAt(out3, cal.volume()).first, m.sigmaAt(out1, cal.volume()).first);
  EXPECT_GT(m.sigmaAt(out1, cal.volume()).first, m.sigmaAt(at, cal.volume()).first);
  // The ROS covariance: metres squared, split over the axes.
  const Eigen::Matrix<double, 6, 6> c = m.covarianceAt(at, cal.volume(), 0.3048);
  EXPECT_NEAR(c(0, 0) + c(1, 1) + c(2, 2), std::pow(m.sigmaAt(at, cal.volume()).first * 0.3048, 2), 1e-15);
  EXPECT_GT(c(3, 3), 0);
  // It survives the file.
  const Calibrationd back = io::calibrationFromYaml(io::calibrationToYaml(cal), "cal.yaml");
  ASSERT_TRUE(back.errorModel());
  EXPECT_EQ(back.errorModel()->stations.size(), m.stations.size());
  EXPECT_EQ(back.errorModel()->sigmaAt(out1, back.volume()), m.sigmaAt(out1, cal.volume()));
}
