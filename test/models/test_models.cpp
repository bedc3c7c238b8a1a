// Models beyond the seed's polynomial (grid, look-up, RBF, ridge, physics), model selection,
// the calibrated volume and registration: each checked against a known answer.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "emtc/io/calibration_yaml.hpp"
#include "emtc/selection/model_selection.hpp"
#include "emtc/models/physics/fit.hpp"
#include "emtc/sim/scenarios.hpp"
#include "test_support.hpp"

using namespace emtc;
using test::RawPolynomial;

namespace {

const Eigen::Vector3d kLo(-4, 2, -4), kHi(4, 8, 4);

/// A table whose true pose is measured + dp(m) and exp(w(m)) R_meas; random true orientations.
template <typename Dp, typename W>
CalibrationTabled poseTable(const Dp& dp, const W& w, int n, std::mt19937& rng) {
  CalibrationTabled t;
  t.source = "test.csv";
  t.length_unit = LengthUnit::Foot;
  t.orientation = OrientationColumns::Quaternion;
  for (int i = 0; i < n; ++i) {
    Stationd s;
    s.measured.position = test::randomPoint(rng, kLo, kHi);
    s.measured.orientation = test::randomRotation(rng);
    s.true_pose.position = s.measured.position + dp(s.measured.position);
    s.true_pose.orientation = (test::angleAxis(w(s.measured.position)) * s.measured.orientation).normalized();
    s.line = i + 2;
    t.stations.push_back(s);
  }
  return t;
}

/// An affine field (zero second differences: the grid's smoothing does not bias it).
struct Affine {
  Eigen::Matrix3d a;
  Eigen::Vector3d c;
  Affine(double scale, std::mt19937& rng) {
    std::uniform_real_distribution<double> u(-1, 1);
    for (int i = 0; i < 9; ++i) a.data()[i] = scale * u(rng) / 8;
    c = scale * Eigen::Vector3d(u(rng), u(rng), u(rng));
  }
  Eigen::Vector3d operator()(const Eigen::Vector3d& x) const { return a * x + c; }
};

double positionError(const Calibrationd& cal, const Eigen::Vector3d& m, const Eigen::Vector3d& want) {
  return (cal.correctPosition(m) - want).norm();
}

}  // namespace

TEST(GridModel, RecoversAnAffineDistortionExactlyEverywhereInTheBox) {
  std::mt19937 rng(1);
  const Affine dp(0.3, rng), w(0.05, rng);
  const auto table = poseTable(dp, w, 400, rng);
  ModelSpec spec;
  spec.type = ModelType::Grid;
  spec.grid_nodes = 5;
  spec.grid_smoothing = 0.1;
  const Calibrationd cal = fitModel(table, spec, FitOptions{});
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
  const Affine dp(0.3, rng), w(0.05, rng);
  const auto table = poseTable(dp, w, 20, rng);
  ModelSpec spec;
  spec.type = ModelType::Grid;
  spec.grid_nodes = 6;
  spec.grid_smoothing = 0;  // 216 nodes, 20 stations, no smoothing
  try {
    fitModel(table, spec, FitOptions{});
    FAIL() << "expected FitError";
  } catch (const FitError& e) {
    EXPECT_NE(std::string(e.what()).find("grid 6^3 has 216 nodes"), std::string::npos) << e.what();
  }
}

TEST(RbfModel, InterpolatesTheStationsAndReproducesItsLinearTail) {
  std::mt19937 rng(3);
  const RawPolynomial px(3, 0.3, rng), py(3, 0.3, rng), pz(3, 0.3, rng);
  auto dp = [&](const Eigen::Vector3d& x) { return Eigen::Vector3d(px(x), py(x), pz(x)); };
  const Affine w(0.05, rng);
  const auto table = poseTable(dp, w, 120, rng);
  for (RbfKernel k : {RbfKernel::Linear, RbfKernel::Cubic}) {
    ModelSpec spec;
    spec.type = ModelType::Rbf;
    spec.rbf_kernel = k;
    const Calibrationd cal = fitModel(table, spec, FitOptions{});
    for (const auto& s : table.stations) {
      EXPECT_LT((cal.correct(s.measured).position - s.true_pose.position).norm(), 1e-9);
      EXPECT_LT(rotationAngle(cal.correct(s.measured).orientation, s.true_pose.orientation), 1e-9);
    }
  }
  // An affine field is the tail alone: reproduced everywhere, weights ~0.
  const Affine a(0.3, rng);
  const auto affine = poseTable(a, w, 60, rng);
  ModelSpec spec;
  spec.type = ModelType::Rbf;
  const Calibrationd cal = fitModel(affine, spec, FitOptions{});
  for (int i = 0; i < 50; ++i) {
    const Eigen::Vector3d m = test::randomPoint(rng, kLo, kHi);
    EXPECT_LT(positionError(cal, m, m + a(m)), 1e-9);
  }
}

TEST(RbfModel, SmoothingStopsInterpolatingNoise) {
  std::mt19937 rng(4);
  std::normal_distribution<double> noise(0, 0.01);
  const Affine dp(0.3, rng), w(0.05, rng);
  auto noisy = [&](const Eigen::Vector3d& x) { return Eigen::Vector3d(dp(x) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng))); };
  const auto table = poseTable(noisy, w, 200, rng);
  ModelSpec exact, smooth;
  exact.type = smooth.type = ModelType::Rbf;
  smooth.rbf_smoothing = 0.1;
  const Calibrationd ce = fitModel(table, exact, FitOptions{}), cs = fitModel(table, smooth, FitOptions{});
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
  const auto table = poseTable(constant, w0, 50, rng);
  for (LookupWeight wt : {LookupWeight::Linear, LookupWeight::Bump}) {
    ModelSpec spec;
    spec.type = ModelType::Lookup;
    spec.lookup_weight = wt;
    spec.lookup_radius = 0.5;
    const Calibrationd cal = fitModel(table, spec, FitOptions{});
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
  ModelSpec spec;
  spec.type = ModelType::Lookup;
  spec.lookup_weight = LookupWeight::Linear;
  spec.lookup_radius = 2.0;  // normalised: the box is [-1,1]^3, the stations sqrt(12) apart
  const Calibrationd cal = fitModel(two, spec, FitOptions{});
  EXPECT_LT((cal.errorAt(Eigen::Vector3d(0, 1, 1)).head<3>() - Eigen::Vector3d(0.5, 0.5, 0)).norm(), 1e-12);
  EXPECT_LT((cal.errorAt(Eigen::Vector3d(-0.9, 0.1, 0.1)).head<3>() - Eigen::Vector3d(1, 0, 0)).norm(), 1e-12);
}

TEST(Ridge, TinyPenaltyIsPlainLeastSquaresAndPressIsStillLeaveOneOut) {
  std::mt19937 rng(6);
  const RawPolynomial px(2, 0.3, rng), py(2, 0.3, rng), pz(2, 0.3, rng);
  std::normal_distribution<double> noise(0, 0.01);
  auto dp = [&](const Eigen::Vector3d& x) { return Eigen::Vector3d(px(x) + noise(rng), py(x) + noise(rng), pz(x) + noise(rng)); };
  const Affine w(0.05, rng);
  auto table = poseTable(dp, w, 80, rng);
  // Two stations at each corner of the box: leaving one out keeps the box (the normalisation,
  // which the penalty depends on), as PRESS assumes.
  for (int c = 0; c < 16; ++c) {
    Stationd s = table.stations[std::size_t(c)];
    s.measured.position = Eigen::Vector3d(c & 1 ? kHi.x() : kLo.x(), c & 2 ? kHi.y() : kLo.y(), c & 4 ? kHi.z() : kLo.z());
    s.true_pose.position = s.measured.position + dp(s.measured.position);
    table.stations.push_back(s);
  }
  FitOptions plain{4, RotationMode::RotVec};
  plain.basis = BasisType::Legendre;
  FitOptions tiny = plain, ridge = plain;
  tiny.ridge = 1e-14;
  ridge.ridge = 1e-2;
  const Calibrationd cp = fitCalibration(table, plain), ct = fitCalibration(table, tiny), cr = fitCalibration(table, ridge);
  EXPECT_LT((cp.coefficients() - ct.coefficients()).cwiseAbs().maxCoeff(), 1e-9);
  EXPECT_GT((cp.coefficients() - cr.coefficients()).cwiseAbs().maxCoeff(), 1e-4);  // the penalty does something
  // The penalty shrinks every coefficient but the constant.
  EXPECT_LT(cr.coefficients().bottomRows(cr.coefficients().rows() - 1).norm(), cp.coefficients().bottomRows(cp.coefficients().rows() - 1).norm());
  // Ridge PRESS equals brute-force leave-one-out ridge refits.
  const auto press = leaveOneOutRms(table, 4, RotationMode::RotVec, ridge);
  double sum[6] = {0, 0, 0, 0, 0, 0};
  for (std::size_t i = 0; i < table.size(); ++i) {
    CalibrationTabled rest = table;
    rest.stations.erase(rest.stations.begin() + long(i));
    // The penalty is per station: keep lambda * m the same as in the full fit.
    FitOptions o = ridge;
    o.ridge = ridge.ridge * double(table.size()) / double(rest.size());
    const auto e = fitCalibration(rest, o).errorAt(table.stations[i].measured.position);
    double b[6];
    detail::stationTargets(table, table.stations[i], RotationMode::RotVec, o, b);
    for (int k = 0; k < 6; ++k) sum[k] += (b[k] - e[k]) * (b[k] - e[k]);
  }
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(press[std::size_t(k)], std::sqrt(sum[k] / double(table.size())), 1e-10) << k;
}

TEST(Volume, ConvexHullOfACubeIsTheCubeAndHoldsEveryStation) {
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j)
      for (int k = 0; k < 4; ++k) pts.emplace_back(i, j, k);  // a grid: many coplanar points
  const auto planes = convexHullPlanes(pts);
  EXPECT_EQ(planes.size(), 6u);
  for (const auto& p : planes) {
    EXPECT_NEAR(p.head<3>().cwiseAbs().maxCoeff(), 1.0, 1e-12);
    EXPECT_TRUE(std::abs(p[3] - 3) < 1e-12 || std::abs(p[3]) < 1e-12) << p.transpose();
  }
  // Random points: every point inside, hull vertices on it, points beyond a facet outside.
  std::mt19937 rng(7);
  std::vector<Eigen::Vector3d> cloud;
  for (int i = 0; i < 500; ++i) cloud.push_back(test::randomPoint(rng, kLo, kHi));
  CalibratedVolume<double> v;
  for (const auto& p : cloud) v.box.extend(p);
  v.hull = convexHullPlanes(cloud);
  v.hull_center = v.box.center();
  ASSERT_GE(v.hull.size(), 4u);
  for (const auto& p : cloud) {
    for (const auto& h : v.hull) EXPECT_LE(h.head<3>().dot(p), h[3] + 1e-9);
  }
  for (const auto& h : v.hull) {
    int on = 0;
    for (const auto& p : cloud) on += std::abs(h.head<3>().dot(p) - h[3]) < 1e-9 ? 1 : 0;
    EXPECT_GE(on, 3);  // a facet is spanned by stations
    // A point just beyond a facet's centre of stations is outside, and nearestInside is inside.
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : cloud)
      if (std::abs(h.head<3>().dot(p) - h[3]) < 1e-9) c += p / on;
    const Eigen::Vector3d out = c + 0.01 * h.head<3>();
    EXPECT_FALSE(v.contains(out));
    const Eigen::Vector3d in = v.nearestInside(out);
    EXPECT_TRUE(v.contains(in + 1e-9 * (v.hull_center - in)));
    v.margin = 0.02;
    EXPECT_TRUE(v.contains(out));  // within the margin
    v.margin = 0;
  }
  // Points in a plane have no hull: the volume is the box alone.
  std::vector<Eigen::Vector3d> flat;
  for (int i = 0; i < 20; ++i) flat.emplace_back(i, i * i % 7, 0);
  EXPECT_TRUE(convexHullPlanes(flat).empty());
}

TEST(Volume, NoModelCorrectsMoreThanTheTablesLargestCorrectionOutsideUnderClamp) {
  std::mt19937 rng(8);
  const RawPolynomial px(5, 0.3, rng), py(5, 0.3, rng), pz(5, 0.3, rng);
  auto dp = [&](const Eigen::Vector3d& x) { return Eigen::Vector3d(px(x), py(x), pz(x)); };
  const Affine w(0.1, rng);
  const auto table = poseTable(dp, w, 150, rng);
  double largest_dp = 0, largest_dr = 0;
  for (const auto& s : table.stations) {
    largest_dp = std::max(largest_dp, (s.true_pose.position - s.measured.position).norm());
    largest_dr = std::max(largest_dr, rotationAngle(s.true_pose.orientation, s.measured.orientation));
  }
  std::vector<ModelSpec> specs(5);
  specs[0].order = 5;
  specs[1].type = ModelType::Rbf;
  specs[2].type = ModelType::Grid;
  specs[3].type = ModelType::Lookup;
  specs[4].order = 2;
  specs[4].ridge = 1e-3;
  FitOptions options;
  for (const ModelSpec& spec : specs) {
    const Calibrationd cal = fitModel(table, spec, options);
    const double headroom = 1 + options.correction_headroom;
    for (int i = 0; i < 300; ++i) {
      // Far outside: up to 5 box sizes away, where an order-5 polynomial runs wild.
      Posed m;
      m.position = test::randomPoint(rng, 5 * kLo - 4 * kHi, 5 * kHi - 4 * kLo);
      m.orientation = test::randomRotation(rng);
      Posed c;
      bool inside = true;
      ASSERT_TRUE(cal.correct(m, OutOfVolume::Clamp, &c, &inside));
      if (inside) continue;
      EXPECT_LE((c.position - m.position).norm(), largest_dp * headroom + 1e-9) << spec.label();
      EXPECT_LE(rotationAngle(c.orientation, m.orientation), largest_dr * headroom + 1e-9) << spec.label();
    }
  }
}

TEST(Registration, RecoversTheRigidTransformAndTheSensorOffset) {
  std::mt19937 rng(9);
  Registrationd truth;
  truth.rotation = test::randomRotation(rng);
  truth.translation = Eigen::Vector3d(1.5, -2, 0.25);
  truth.sensor_offset = test::angleAxis(Eigen::Vector3d(0.1, -0.2, 0.05));
  // Reference-frame poses; the tracker (undistorted) reports them in its own frame.
  CalibrationTabled t;
  t.source = "robot.csv";
  t.orientation = OrientationColumns::Quaternion;
  for (int i = 0; i < 30; ++i) {
    Stationd s;
    s.true_pose.position = test::randomPoint(rng, kLo, kHi);
    s.true_pose.orientation = test::randomRotation(rng);
    s.measured = truth.toTracker(s.true_pose);
    t.stations.push_back(s);
  }
  const Registrationd r = estimateRegistration(t);
  EXPECT_LT(rotationAngle(r.rotation, truth.rotation), 1e-9);
  EXPECT_LT((r.translation - truth.translation).norm(), 1e-9);
  EXPECT_LT(rotationAngle(r.sensor_offset, truth.sensor_offset), 1e-9);
  // Collinear stations are refused by name.
  CalibrationTabled line = t;
  for (std::size_t i = 0; i < line.size(); ++i) line.stations[i].true_pose.position = Eigen::Vector3d(double(i), 0, 0);
  EXPECT_THROW(estimateRegistration(line), FitError);
}

TEST(Registration, ADistortedTableInAnotherFrameIsCorrectedExactlyInTheTrackerFrame) {
  std::mt19937 rng(10);
  const RawPolynomial px(2, 0.3, rng), py(2, 0.3, rng), pz(2, 0.3, rng);
  const Affine w(0.05, rng);
  Registrationd frame;
  frame.rotation = test::randomRotation(rng);
  frame.translation = Eigen::Vector3d(-3, 1, 2);
  frame.sensor_offset = test::angleAxis(Eigen::Vector3d(0.3, 0, -0.1));
  // The tracker frame's truth p, R; the tracker reports p - d(p) with a polynomial d, and
  // exp(-w) R; the table holds the reference frame's pose.
  CalibrationTabled t;
  t.source = "robot.csv";
  t.orientation = OrientationColumns::Quaternion;
  for (int i = 0; i < 120; ++i) {
    Stationd s;
    s.measured.position = test::randomPoint(rng, kLo, kHi);
    s.measured.orientation = test::randomRotation(rng);
    const Eigen::Vector3d m = s.measured.position;
    Posed tracker_truth;
    tracker_truth.position = m + Eigen::Vector3d(px(m), py(m), pz(m));
    tracker_truth.orientation = test::angleAxis(w(m)) * s.measured.orientation;
    // reference pose = T^-1 tracker_truth S^-1
    s.true_pose.position = frame.rotation.conjugate() * (tracker_truth.position - frame.translation);
    s.true_pose.orientation = frame.rotation.conjugate() * tracker_truth.orientation * frame.sensor_offset.conjugate();
    t.stations.push_back(s);
  }
  const Registrationd r = estimateRegistration(t);
  const CalibrationTabled registered = registeredTable(t, r);
  const Calibrationd cal = fitCalibration(registered, FitOptions{2, RotationMode::RotVec});
  // Whatever rigid part of the distortion Umeyama took, an order-2 correction absorbs the rest:
  // corrected readings equal the registered truth exactly.
  for (const auto& s : registered.stations) {
    EXPECT_LT((cal.correct(s.measured).position - s.true_pose.position).norm(), 1e-9);
  }
  // The orientation: exact up to the sensor offset's estimate, which the correction's left error
  // rotation cannot absorb; small here.
  double worst = 0;
  for (const auto& s : registered.stations) worst = std::max(worst, rotationAngle(cal.correct(s.measured).orientation, s.true_pose.orientation));
  EXPECT_LT(worst, 0.05);
}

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
  const Affine w(0.05, rng);
  const auto table = poseTable(dp, w, 150, rng);
  SelectionOptions sel;
  sel.folds = 5;
  const auto candidates = candidateModels(table, sel);
  const Calibrationd cal = fitSelected(table, candidates, FitOptions{}, sel);
  const FitSummary& f = cal.fitSummary();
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
  auto dp = [&](const Eigen::Vector3d& x) { return Eigen::Vector3d(px(x) + noise(rng), py(x) + noise(rng), pz(x) + noise(rng)); };
  const Affine w(0.05, rng);
  const auto table = poseTable(dp, w, 400, rng);
  ModelSpec rbf;
  rbf.type = ModelType::Rbf;
  rbf.rbf_smoothing = 1e-3;
  const auto curve = learningCurve(table, {rbf}, FitOptions{}, SelectionOptions{});
  ASSERT_GE(curve.size(), 6u);
  EXPECT_EQ(curve.back().stations, 400u);
  EXPECT_LT(curve.back().cv_mean_d, 0.5 * curve.front().cv_mean_d);
}

TEST(Io, EveryModelRoundTripsThroughTheCalibrationFile) {
  std::mt19937 rng(13);
  const RawPolynomial px(3, 0.3, rng), py(3, 0.3, rng), pz(3, 0.3, rng);
  auto dp = [&](const Eigen::Vector3d& x) { return Eigen::Vector3d(px(x), py(x), pz(x)); };
  const Affine w(0.05, rng);
  const auto table = poseTable(dp, w, 120, rng);
  std::vector<ModelSpec> specs(5);
  specs[0].type = ModelType::Grid;
  specs[1].type = ModelType::Lookup;
  specs[2].type = ModelType::Rbf;
  specs[2].rbf_smoothing = 1e-3;
  specs[3].order = 4;
  specs[3].ridge = 1e-3;
  specs[3].basis = BasisType::Legendre;
  specs[4].auto_order = true;
  FitOptions options;
  options.volume_margin = 0.1;
  for (const ModelSpec& spec : specs) {
    Calibrationd cal = fitModel(table, spec, options);
    Registrationd reg;
    reg.rotation = test::randomRotation(rng);
    reg.translation = Eigen::Vector3d(1, 2, 3);
    cal.setRegistration(reg);
    const Calibrationd back = io::calibrationFromYaml(io::calibrationToYaml(cal), "x.yaml");
    EXPECT_EQ(back.modelType(), cal.modelType()) << spec.label();
    EXPECT_EQ(back.volume().hull.size(), cal.volume().hull.size());
    EXPECT_EQ(back.volume().margin, 0.1);
    ASSERT_TRUE(back.registration().has_value());
    EXPECT_EQ(back.registration()->translation, reg.translation);
    for (int i = 0; i < 30; ++i) {
      Posed m;
      m.position = test::randomPoint(rng, 2 * kLo - kHi, 2 * kHi - kLo);
      m.orientation = test::randomRotation(rng);
      Posed a, b;
      bool ia = false, ib = false;
      cal.correct(m, OutOfVolume::Clamp, &a, &ia);
      back.correct(m, OutOfVolume::Clamp, &b, &ib);
      EXPECT_EQ(ia, ib);
      EXPECT_EQ(a.position, b.position) << spec.label();  // bit for bit
    }
  }
}

TEST(Io, ABrokenModelSectionIsRefusedNamingTheKey) {
  std::mt19937 rng(14);
  const Affine dp(0.3, rng), w(0.05, rng);
  const auto table = poseTable(dp, w, 60, rng);
  ModelSpec spec;
  spec.type = ModelType::Rbf;
  std::string yaml = io::calibrationToYaml(fitModel(table, spec, FitOptions{}));
  // Drop one weight of x.
  const std::size_t at = yaml.find("weights:");
  ASSERT_NE(at, std::string::npos);
  const std::size_t x = yaml.find("x: [", at), comma = yaml.find(", ", x);
  yaml.erase(x + 4, comma + 2 - (x + 4));
  try {
    io::calibrationFromYaml(yaml, "broken.yaml");
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("broken.yaml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("rbf.weights.x"), std::string::npos) << e.what();
  }
  std::string unknown = io::calibrationToYaml(fitModel(table, spec, FitOptions{}));
  unknown.replace(unknown.find("model: rbf"), 10, "model: spline");
  EXPECT_THROW(io::calibrationFromYaml(unknown, "u.yaml"), InputError);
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

TEST(PhysicsModel, FitsTheMetalOfASimulatedRoomAndCorrectsBetweenAndBeyondTheStations) {
  // The model's own class of metal (one dipole, one floor), a coarse 3x3x3 grid of stations.
  PhysicsParameters truth;
  truth.transmitter_position = Eigen::Vector3d(0, 8, 0);
  truth.hemisphere = -Eigen::Vector3d::UnitY();
  truth.dipoles.push_back({Eigen::Vector3d(9, 6, 2), 15.0});
  truth.planes.push_back({Eigen::Vector3d::UnitY(), -1.0, 0.3});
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
  PhysicsFitOptions po;
  po.transmitter_position = truth.transmitter_position;
  po.distorters = 1;
  po.planes = 1;
  const Calibrationd cal = fitPhysicsModel(t, FitOptions{}, po);
  ASSERT_EQ(cal.modelType(), ModelType::Physics);
  ASSERT_TRUE(cal.physics().has_value());
  EXPECT_LT(cal.physics()->rms_residual, 1e-4);
  // Random poses between the stations and up to 1 ft beyond them: the physics model against
  // the order-2 polynomial and the RBF fitted to the same 27 stations.
  ModelSpec rbf;
  rbf.type = ModelType::Rbf;
  const Calibrationd poly = fitCalibration(t, FitOptions{2, RotationMode::RotVec}), cr = fitModel(t, rbf, FitOptions{});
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
  // Round trip: the file holds the parameters, the inverse is tabulated again, identically.
  const Calibrationd back = io::calibrationFromYaml(io::calibrationToYaml(cal), "phys.yaml");
  for (const auto& s : t.stations) EXPECT_EQ(back.correct(s.measured).position, cal.correct(s.measured).position);
}
