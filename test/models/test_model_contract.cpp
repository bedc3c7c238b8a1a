// The contract every model keeps, run over one spec of each (and the polynomial's variants):
// it fits, its report's training residuals are its own corrections, no correction outside the
// volume under clamp exceeds the table's largest, the file round-trips it bit for bit under
// every out-of-volume policy, the float cast agrees, correcting touches no heap, and its compiled
// form (when it is worth one) stays within its tolerance of the exact model.
#include <gtest/gtest.h>

#include <random>

#include "alloc_counter.hpp"
#include "emtc/calibration/compile.hpp"
#include "emtc/fitting.hpp"
#include "emtc/io/calibration_yaml.hpp"
#include "test_support.hpp"

using namespace emtc;
using test::g_allocations;

namespace {

const Eigen::Vector3d kLo(-4, 2, -4), kHi(4, 8, 4);

struct Case {
  const char* name;
  ModelSpec spec;
};

std::vector<Case> everyModel() {
  PolynomialSpec auto_order;
  auto_order.auto_order = true;
  auto_order.max_order = 4;
  PolynomialSpec ridge{4};
  ridge.ridge = 1e-3;
  ridge.basis = BasisType::Legendre;
  PhysicsSpec physics;  // small and quick: the contract, not the physics, is under test
  physics.transmitter_position = Eigen::Vector3d(0, 12, 0);
  physics.distorters = 1;
  physics.planes = 1;
  physics.starts = 3;
  physics.iterations = 20;
  physics.grid_nodes = 10;
  return {{"polynomial3", PolynomialSpec{3}},
          {"polynomial5", PolynomialSpec{5}},
          {"polynomialAuto", auto_order},
          {"ridge", ridge},
          {"grid", GridSpec{5, 0.1}},
          {"lookup", LookupSpec{LookupWeight::Linear, 0.6}},
          {"rbf", RbfSpec{RbfKernel::Cubic, 1e-3}},
          {"physics", physics},
          {"gp", GpSpec{}},
          {"ensemble", EnsembleSpec{{PolynomialSpec{3}, GridSpec{5, 0.1}, RbfSpec{RbfKernel::Cubic, 1e-3}}, {0.5, 0.3, 0.2}}}};
}

class ModelContract : public ::testing::TestWithParam<Case> {
 protected:
  static void SetUpTestSuite() {
    std::mt19937 rng(20);
    const test::RawPolynomial px(3, 0.3, rng), py(3, 0.3, rng), pz(3, 0.3, rng);
    const test::Affine w(0.05, rng);
    table_ = test::poseTable([&](const Eigen::Vector3d& x) { return Eigen::Vector3d(px(x), py(x), pz(x)); }, w, 150, rng);
  }
  static CalibrationTabled table_;
};
CalibrationTabled ModelContract::table_;

std::vector<Posed> probes(std::mt19937& rng, int n) {
  std::vector<Posed> out;
  for (int i = 0; i < n; ++i) {
    Posed m;  // inside and up to 3 box sizes outside
    m.position = test::randomPoint(rng, 3 * kLo - 2 * kHi, 3 * kHi - 2 * kLo);
    m.orientation = test::randomRotation(rng);
    out.push_back(m);
  }
  return out;
}

constexpr OutOfVolume kPolicies[] = {OutOfVolume::Clamp, OutOfVolume::Extrapolate, OutOfVolume::Passthrough, OutOfVolume::Drop};

}  // namespace

TEST_P(ModelContract, FitsAndReportsItsOwnTrainingResiduals) {
  const FitResult<double> fit = fitModel(table_, GetParam().spec, FitOptions{});
  EXPECT_EQ(fit.calibration.modelType(), modelType(GetParam().spec));
  EXPECT_EQ(fit.report.settings.rfind(label(GetParam().spec), 0), 0u) << fit.report.settings;
  const ErrorStatistics again = correctedStatistics(fit.calibration, table_);
  EXPECT_EQ(fit.report.residuals_after.d.mean, again.d.mean);
  EXPECT_EQ(fit.report.residuals_after.angle.max, again.angle.max);
  EXPECT_LT(fit.report.residuals_after.d.mean, fit.report.residuals_before.d.mean);
}

TEST_P(ModelContract, ClampNeverCorrectsMoreThanTheTablesLargestCorrection) {
  const FitOptions options;
  const Calibrationd cal = fitModel(table_, GetParam().spec, options).calibration;
  double largest_dp = 0, largest_dr = 0;
  for (const auto& s : table_.stations) {
    largest_dp = std::max(largest_dp, (s.true_pose.position - s.measured.position).norm());
    largest_dr = std::max(largest_dr, rotationAngle(s.true_pose.orientation, s.measured.orientation));
  }
  const double headroom = 1 + options.correction_headroom;
  std::mt19937 rng(21);
  int outside = 0;
  for (const Posed& m : probes(rng, 300)) {
    const Correction<double> c = cal.correct(m, OutOfVolume::Clamp);
    ASSERT_TRUE(c.kept);
    if (c.inside) continue;
    ++outside;
    EXPECT_LE((c.pose.position - m.position).norm(), largest_dp * headroom + 1e-9);
    EXPECT_LE(rotationAngle(c.pose.orientation, m.orientation), largest_dr * headroom + 1e-9);
  }
  EXPECT_GT(outside, 100);  // the probes did leave the volume
}

TEST_P(ModelContract, TheFileRoundTripsItBitForBitUnderEveryPolicy) {
  const FitResult<double> fit = fitModel(table_, GetParam().spec, FitOptions{RotationMode::RotVec, 0.1});  // margin 0.1 ft
  const std::string text = io::calibrationToYaml(fit.calibration, &fit.report);
  const io::CalibrationFile back = io::calibrationFileFromYaml(text, "contract.yaml");
  EXPECT_EQ(io::calibrationToYaml(back.calibration, &*back.report), text);  // the same file again
  EXPECT_EQ(back.calibration.volume().margin, 0.1);
  std::mt19937 rng(22);
  for (const Posed& m : probes(rng, 100)) {
    for (OutOfVolume policy : kPolicies) {
      const Correction<double> a = fit.calibration.correct(m, policy), b = back.calibration.correct(m, policy);
      ASSERT_EQ(a.inside, b.inside);
      ASSERT_EQ(a.kept, b.kept);
      EXPECT_EQ(a.pose.position, b.pose.position) << toString(policy);
      EXPECT_EQ(a.pose.orientation.coeffs(), b.pose.orientation.coeffs()) << toString(policy);
    }
  }
}

TEST_P(ModelContract, TheFloatCastAgreesWithDouble) {
  const Calibrationd cal = fitModel(table_, GetParam().spec, FitOptions{}).calibration;
  const Calibrationf calf = cal.cast<float>();
  EXPECT_EQ(calf.modelType(), cal.modelType());
  std::mt19937 rng(23);
  for (const Posed& m : probes(rng, 50)) {
    const Correction<double> a = cal.correct(m, OutOfVolume::Clamp);
    const Correction<float> b = calf.correct(m.cast<float>(), OutOfVolume::Clamp);
    if (a.inside != b.inside) continue;  // a reading on the volume's boundary may fall either side
    EXPECT_LT((a.pose.position - b.pose.position.cast<double>()).norm(), 1e-4 * (1 + m.position.norm()));
  }
}

TEST_P(ModelContract, CorrectingAllocatesNothingUnderAnyPolicy) {
  const Calibrationd cal = fitModel(table_, GetParam().spec, FitOptions{}).calibration;
  const Calibrationf calf = cal.cast<float>();
  std::mt19937 rng(24);
  const std::vector<Posed> in = probes(rng, 200);
  std::vector<Posef> inf;
  for (const Posed& p : in) inf.push_back(p.cast<float>());
  double sink = 0;
  const long before = g_allocations.load();
  for (OutOfVolume policy : kPolicies) {
    for (std::size_t i = 0; i < in.size(); ++i) {
      const Correction<double> c = cal.correct(in[i], policy);
      const Correction<float> f = calf.correct(inf[i], policy);
      sink += c.pose.position.x() + double(f.pose.orientation.w()) + (c.inside ? 1 : 0);
    }
  }
  for (const Posed& p : in) sink += cal.correct(p).position.y() + cal.errorAt(p.position)[3];
  EXPECT_EQ(g_allocations.load() - before, 0) << GetParam().name;
  EXPECT_TRUE(std::isfinite(sink));
}

TEST_P(ModelContract, TheCompiledFormStaysWithinItsToleranceOfTheExactModel) {
  const Calibrationd exact = fitModel(table_, GetParam().spec, FitOptions{}).calibration;
  const CompileResult<double> r = compileCalibration(exact);
  if (!worthCompiling(exact.modelType())) {
    EXPECT_FALSE(r.compiled);
    EXPECT_EQ(r.calibration.compiled(), nullptr);
    return;
  }
  if (!r.compiled) {
    // Only a kinked field may fail (the look-up: a kink at every station and a jump where the
    // nearest takes over; the linear-kernel RBF: a cone at every centre), given up by
    // construction, without a lattice; it stays exact, marked so that no reader tries again.
    EXPECT_FALSE(detail::kinkedField(exact).empty()) << r.note;
    EXPECT_EQ(r.attempts, 0);
    EXPECT_EQ(r.calibration.compiled(), nullptr);
    EXPECT_EQ(r.calibration.notCompiled(), r.note);
    EXPECT_NE(r.note.find("not compiled"), std::string::npos) << r.note;
    return;
  }
  const Calibrationd& cal = r.calibration;
  const TricubicLattice<double>& lattice = *cal.compiled();
  EXPECT_EQ(lattice.deviation().max_position, r.deviation.max_position);
  EXPECT_LE(r.deviation.max_position, r.deviation.position_tolerance);
  EXPECT_LE(r.deviation.max_rotation, r.deviation.rotation_tolerance);
  // Fresh points, none of the check set: inside the lattice the tolerance holds; beyond it (only
  // under extrapolate) the exact model is used, bit for bit.
  const BoxNormalization<double>& nz = cal.normalization();
  const Eigen::Vector3d lo = nz.denormalise(lattice.lower()), hi = nz.denormalise(lattice.upper());
  std::mt19937 rng(25);
  double dp = 0, dr = 0;
  for (int i = 0; i < 20000; ++i) {
    const Eigen::Vector3d p = test::randomPoint(rng, lo, hi);
    const Eigen::Matrix<double, 6, 1> d = cal.errorAt(p) - exact.errorAt(p);
    dp = std::max(dp, d.head<3>().norm());
    dr = std::max(dr, d.tail<3>().norm());
  }
  EXPECT_LE(dp, r.deviation.position_tolerance) << r.note;
  EXPECT_LE(dr, r.deviation.rotation_tolerance) << r.note;
  EXPECT_GT(dp, 0);  // it is the lattice that answered
  const Eigen::Vector3d far = hi + (hi - lo);
  EXPECT_EQ(cal.errorAt(far), exact.errorAt(far));
  EXPECT_EQ(cal.exact().compiled(), nullptr);
  EXPECT_EQ(cal.exactErrorAt(lo + 0.3 * (hi - lo)), exact.errorAt(lo + 0.3 * (hi - lo)));
  // The file keeps it bit for bit, and correcting with it touches no heap.
  const std::string text = io::calibrationToYaml(cal);
  const Calibrationd back = io::calibrationFromYaml(text, "compiled.yaml");
  ASSERT_NE(back.compiled(), nullptr);
  EXPECT_EQ(back.compiled()->values(), lattice.values());
  EXPECT_EQ(io::calibrationToYaml(back), text);
  const std::vector<Posed> in = probes(rng, 200);
  double sink = 0;
  const long before = g_allocations.load();
  for (OutOfVolume policy : kPolicies) {
    for (const Posed& m : in) {
      const Correction<double> a = cal.correct(m, policy), b = back.correct(m, policy);
      ASSERT_EQ(a.pose.position, b.pose.position);
      ASSERT_EQ(a.pose.orientation.coeffs(), b.pose.orientation.coeffs());
      sink += a.pose.position.x();
    }
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_TRUE(std::isfinite(sink));
}

INSTANTIATE_TEST_SUITE_P(EveryModel, ModelContract, ::testing::ValuesIn(everyModel()),
                         [](const ::testing::TestParamInfo<Case>& i) { return std::string(i.param.name); });

TEST(ModelContract, TheCounterSeesAllocations) {
  const long before = g_allocations.load();
  auto* v = new std::vector<int>(100);
  delete v;
  EXPECT_GE(g_allocations.load() - before, 1);  // else the tests above prove nothing
}

TEST(ModelContract, EveryModelTypeIsCovered) {
  std::vector<bool> seen(std::variant_size_v<ModelSpec>, false);
  for (const Case& c : everyModel()) seen[c.spec.index()] = true;
  for (std::size_t i = 0; i < seen.size(); ++i) EXPECT_TRUE(seen[i]) << toString(ModelType(i));
}
