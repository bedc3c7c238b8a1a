// The compiled form (calibration/lattice.hpp, compile.hpp): Catmull-Rom interpolation reproduces
// a quadratic field exactly, the resolution follows the tolerances (the largest correction and the
// held-out error), a model that cannot meet them stays exact, and the file refuses a malformed
// compiled section by key.
#include <gtest/gtest.h>

#include <random>

#include "emtc/calibration/compile.hpp"
#include "emtc/fitting.hpp"
#include "emtc/io/calibration_yaml.hpp"
#include "test_support.hpp"

using namespace emtc;

namespace {

// An order-2 polynomial calibration with random coefficients over [-2, 3] x [4, 6] x [-1, 1].
Calibrationd quadratic(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  const PolynomialBasis b(2, BasisType::Monomial);
  Calibrationd::Coefficients c(b.size(), 6);
  for (int j = 0; j < b.size(); ++j)
    for (int o = 0; o < 6; ++o) c(j, o) = (o < 3 ? 0.05 : 0.1) * u(rng);
  return Calibrationd::polynomial(2, RotationMode::RotVec, LengthUnit::Metre, BoxNormalization<double>::fromBox({-2, 4, -1}, {3, 6, 1}), c);
}

CalibrationTabled smoothTable(int stations) {
  std::mt19937 rng(40);
  const test::RawPolynomial px(3, 0.3, rng), py(3, 0.3, rng), pz(3, 0.3, rng);
  const test::Affine w(0.05, rng);
  return test::poseTable([&](const Eigen::Vector3d& x) { return Eigen::Vector3d(px(x), py(x), pz(x)); }, w, stations, rng);
}

}  // namespace

TEST(TricubicLattice, ReproducesAQuadraticFieldExactly) {
  std::mt19937 rng(41);
  const Calibrationd cal = quadratic(rng);
  const std::array<int, 3> cells{{5, 3, 4}};
  const Eigen::Vector3d lo(-1.1, -1.2, -1.05), hi(1.1, 1.0, 1.3);
  TricubicLattice<double> probe(lo, hi, cells, TricubicLattice<double>::Values::Zero(long(TricubicLattice<double>::nodeCount(cells)), 6), {});
  TricubicLattice<double>::Values v(long(TricubicLattice<double>::nodeCount(cells)), 6);
  long row = 0;
  for (int k = 0; k < cells[2] + 3; ++k)
    for (int j = 0; j < cells[1] + 3; ++j)
      for (int i = 0; i < cells[0] + 3; ++i, ++row)
        v.row(row) = cal.errorAt(cal.normalization().denormalise(probe.nodePoint(i, j, k))).transpose();
  const TricubicLattice<double> lattice(lo, hi, cells, v, {});
  double worst = 0;
  for (int n = 0; n < 5000; ++n) {
    const Eigen::Vector3d u = test::randomPoint(rng, lo, hi);
    Eigen::Matrix<double, 6, 1> e;
    lattice.evaluate(u, e.data());
    worst = std::max(worst, (e - cal.errorAt(cal.normalization().denormalise(u))).cwiseAbs().maxCoeff());
  }
  EXPECT_LT(worst, 1e-12);
  // The corners and faces of the box are covered; a hair beyond is not.
  EXPECT_TRUE(lattice.covers(lo));
  EXPECT_TRUE(lattice.covers(hi));
  EXPECT_FALSE(lattice.covers(hi + Eigen::Vector3d(1e-9, 0, 0)));
  EXPECT_FALSE(lattice.covers(Eigen::Vector3d(NAN, 0, 0)));
}

TEST(CompileCalibration, ATighterHeldOutErrorAsksForMoreCellsAndAnImpossibleOneStaysExact) {
  const CalibrationTabled table = smoothTable(150);
  const Calibrationd rbf = fitModel(table, RbfSpec{RbfKernel::Cubic, 1e-3}, FitOptions{}).calibration;
  ErrorModel em;
  em.position_rms = 1.0;  // generous: only the 1% of the largest correction binds
  em.rotation_rms = 1.0;
  const CompileResult<double> loose = compileCalibration(rbf.withErrorModel(em));
  ASSERT_TRUE(loose.compiled) << loose.note;
  em.position_rms = loose.deviation.max_position;  // now 10% of it binds: ten times tighter
  const CompileResult<double> tight = compileCalibration(rbf.withErrorModel(em));
  ASSERT_TRUE(tight.compiled) << tight.note;
  EXPECT_NEAR(tight.deviation.position_tolerance, 0.1 * loose.deviation.max_position, 1e-15);
  EXPECT_LE(tight.deviation.max_position, tight.deviation.position_tolerance);
  EXPECT_GT(tight.cells[0] * tight.cells[1] * tight.cells[2], loose.cells[0] * loose.cells[1] * loose.cells[2]);
  em.position_rms = 1e-12;
  const CompileResult<double> impossible = compileCalibration(rbf.withErrorModel(em));
  EXPECT_FALSE(impossible.compiled);
  EXPECT_EQ(impossible.calibration.compiled(), nullptr);
  EXPECT_NE(impossible.note.find("not compiled"), std::string::npos) << impossible.note;
  EXPECT_GT(impossible.deviation.max_position, impossible.deviation.position_tolerance);
}

TEST(CompileCalibration, ModelsThatAreO1AlreadyAreLeftAsTheyAre) {
  const CalibrationTabled table = smoothTable(120);
  for (const ModelSpec& spec : {ModelSpec{PolynomialSpec{3}}, ModelSpec{GridSpec{5, 0.1}}}) {
    const Calibrationd cal = fitModel(table, spec, FitOptions{}).calibration;
    const CompileResult<double> r = compileCalibration(cal);
    EXPECT_FALSE(r.compiled);
    EXPECT_EQ(r.calibration.compiled(), nullptr);
    EXPECT_EQ(r.calibration.coefficients(), cal.coefficients());
    EXPECT_NE(r.note.find("O(1) already"), std::string::npos);
  }
}

TEST(CompiledSection, AMalformedOneIsRefusedNamingTheKey) {
  const CalibrationTabled table = smoothTable(120);
  const CompileResult<double> r = compileCalibration(fitModel(table, RbfSpec{RbfKernel::Cubic, 1e-3}, FitOptions{}).calibration);
  ASSERT_TRUE(r.compiled);
  const std::string good = io::calibrationToYaml(r.calibration);
  auto refused = [&](const std::string& text) -> std::string {
    try {
      io::calibrationFromYaml(text, "bad.yaml");
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    const std::size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    return at == std::string::npos ? t : t.replace(at, from.size(), to);
  };
  const auto c = r.calibration.compiled()->cells();
  const std::string cells = "cells: [" + std::to_string(c[0]) + ", " + std::to_string(c[1]) + ", " + std::to_string(c[2]) + "]";
  // One cell more on x: the values no longer fill the lattice.
  EXPECT_NE(refused(replaced(cells, "cells: [" + std::to_string(c[0] + 1) + ", " + std::to_string(c[1]) + ", " + std::to_string(c[2]) + "]"))
                .find("bad.yaml:"),
            std::string::npos);
  EXPECT_NE(refused(replaced(cells, "cells: [" + std::to_string(c[0] + 1) + ", " + std::to_string(c[1]) + ", " + std::to_string(c[2]) + "]"))
                .find("key 'compiled.values'"),
            std::string::npos);
  EXPECT_NE(refused(replaced(cells, "cells: [0, 2, 2]")).find("key 'compiled.cells'"), std::string::npos);
  EXPECT_NE(refused(replaced(cells, "cells: [100, 100, 100]")).find("more than the"), std::string::npos);
  EXPECT_NE(refused(replaced("form: tricubic", "form: quintic")).find("key 'compiled.form'"), std::string::npos);
  EXPECT_NE(refused(replaced("max_position_deviation:", "max_position_deviation: nan\n  was:")).find("compiled.max_position_deviation"),
            std::string::npos);
  // A NaN among the values (its base64 written in): refused, not corrected with.
  TricubicLattice<double>::Values v = r.calibration.compiled()->values();
  v(7, 2) = std::numeric_limits<double>::quiet_NaN();
  std::vector<unsigned char> bytes(std::size_t(v.size()) * 8);
  std::memcpy(bytes.data(), v.data(), bytes.size());
  YAML::Emitter e;
  e << YAML::Binary(bytes.data(), bytes.size());
  const std::string good_values = [&] {
    const std::size_t at = good.find("values: !!binary");
    return good.substr(at, good.find('\n', at) - at);
  }();
  const std::string msg = refused(replaced(good_values, std::string("values: ") + e.c_str()));
  EXPECT_NE(msg.find("key 'compiled'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("finite"), std::string::npos) << msg;
  // A finite value so large that an interpolated correction could overflow: refused too.
  v(7, 2) = 1e200;
  std::memcpy(bytes.data(), v.data(), bytes.size());
  YAML::Emitter huge;
  huge << YAML::Binary(bytes.data(), bytes.size());
  EXPECT_NE(refused(replaced(good_values, std::string("values: ") + huge.c_str())).find("at most 1e100"), std::string::npos);
  // Not base64: a byte >= 0x80 (which crashed yaml-cpp's own decoder; fuzz_calibration_yaml), a
  // stray character, a cut quad.
  const std::string body = good_values.substr(good_values.find('"') + 1);
  EXPECT_NE(refused(replaced(good_values, "values: !!binary \"\xC3\xA9" + body)).find("key 'compiled.values'"), std::string::npos);
  EXPECT_NE(refused(replaced(good_values, "values: !!binary \"*" + body.substr(1))).find("is not base64"), std::string::npos);
  EXPECT_NE(refused(replaced(good_values, "values: !!binary \"A" + body)).find("is not base64"), std::string::npos);
}

TEST(CompiledSection, Base64DecodesWhatYamlCppEncodes) {
  std::mt19937 rng(43);
  for (std::size_t n = 0; n < 70; ++n) {
    std::vector<unsigned char> bytes(n);
    for (auto& b : bytes) b = static_cast<unsigned char>(rng() & 0xFF);
    const std::string text = YAML::EncodeBase64(bytes.data(), bytes.size());
    std::vector<unsigned char> back;
    ASSERT_TRUE(io::yaml::decodeBase64(text, back)) << text;
    EXPECT_EQ(back, bytes);
    std::string wrapped = text;  // line breaks, as a folded !!binary may have
    for (std::size_t at = 10; at < wrapped.size(); at += 11) wrapped.insert(at, "\n");
    ASSERT_TRUE(io::yaml::decodeBase64(wrapped, back));
    EXPECT_EQ(back, bytes);
  }
  std::vector<unsigned char> out;
  EXPECT_FALSE(io::yaml::decodeBase64("QUJD=", out));   // not whole quads
  EXPECT_FALSE(io::yaml::decodeBase64("QU==QUJD", out));  // data after padding
  EXPECT_FALSE(io::yaml::decodeBase64("QUJ\xff", out));  // a byte >= 0x80
}

TEST(CompileCalibration, AFlatTableIsCompiledAroundItsPlaneOrLeftExactNeverRefused) {
  // Every station at z = 0.5 (a table recorded on a floor grid): the volume has no extent in z.
  CalibrationTabled table = smoothTable(150);
  for (Stationd& s : table.stations) {
    s.true_pose.position.z() += 0.5 - s.measured.position.z();
    s.measured.position.z() = 0.5;
  }
  int fitted = 0;
  for (const ModelSpec& spec : {ModelSpec{GpSpec{}}, ModelSpec{RbfSpec{RbfKernel::Cubic, 1e-3}}, ModelSpec{LookupSpec{LookupWeight::Bump, 0.5}}}) {
    Calibrationd exact;
    try {
      exact = fitModel(table, spec, FitOptions{}).calibration;
    } catch (const FitError&) {
      continue;  // a model may refuse a flat table; compiling must not be what fails
    }
    ++fitted;
    CompileResult<double> r;
    ASSERT_NO_THROW(r = compileCalibration(exact)) << label(spec);
    EXPECT_GT(r.attempts, 0) << r.note;  // lattices were built and measured (not refused as flat)
    EXPECT_GE(r.cells[2], 2);
    if (!r.compiled) {
      EXPECT_EQ(r.calibration.compiled(), nullptr);
      EXPECT_NE(r.note.find("not compiled: a lattice of"), std::string::npos) << r.note;
      continue;
    }
    std::mt19937 rng(42);
    const Eigen::AlignedBox3d& box = exact.volume().box;
    for (int i = 0; i < 2000; ++i) {
      Eigen::Vector3d p = test::randomPoint(rng, box.min(), box.max());
      p.z() = 0.5;
      const Eigen::Matrix<double, 6, 1> d = r.calibration.errorAt(p) - exact.errorAt(p);
      ASSERT_LE(d.head<3>().norm(), r.deviation.position_tolerance) << label(spec);
    }
  }
  EXPECT_GE(fitted, 1);  // (the look-up fits a flat table; the RBF and GP refuse it)
}
