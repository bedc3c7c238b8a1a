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

TEST(CompileCalibration, AFlatVolumeIsCompiledAroundItsPlane) {
  // Every station at z = 0.5 (a table recorded on a floor grid): the volume has no extent in z.
  // The RBF and GP refuse such a table, so the RBF is fitted in 3-D and given the flat volume.
  const CalibrationTabled table = smoothTable(150);
  CalibrationParts<double> parts = fitModel(table, RbfSpec{RbfKernel::Cubic, 1e-3}, FitOptions{}).calibration.parts();
  Eigen::Vector3d lo = parts.volume.box.min(), hi = parts.volume.box.max();
  lo.z() = hi.z() = 0.5;
  parts.volume.box = Eigen::AlignedBox3d(lo, hi);
  parts.volume.hull.clear();
  parts.volume.margin = 0;
  const Calibrationd exact(parts);
  CompileResult<double> r;
  ASSERT_NO_THROW(r = compileCalibration(exact));
  ASSERT_TRUE(r.compiled) << r.note;
  EXPECT_GE(r.cells[2], 2);
  std::mt19937 rng(42);
  for (int i = 0; i < 2000; ++i) {
    Eigen::Vector3d p = test::randomPoint(rng, lo, hi);
    p.z() = 0.5;
    const Eigen::Matrix<double, 6, 1> d = r.calibration.errorAt(p) - exact.errorAt(p);
    ASSERT_LE(d.head<3>().norm(), r.deviation.position_tolerance);
  }
}

TEST(CompileCalibration, KinkedFieldsAreGivenUpAtOnceAndSaySo) {
  // The look-up (a kink at every station, a jump to the nearest) and the linear-kernel RBF (a
  // cone at every centre): no lattice is built, the exact model is kept and marked.
  const CalibrationTabled table = smoothTable(150);
  for (const ModelSpec& spec : {ModelSpec{LookupSpec{LookupWeight::Bump, 0.5}}, ModelSpec{RbfSpec{RbfKernel::Linear, 1e-3}}}) {
    const Calibrationd exact = fitModel(table, spec, FitOptions{}).calibration;
    const CompileResult<double> r = compileCalibration(exact);
    EXPECT_FALSE(r.compiled) << label(spec);
    EXPECT_EQ(r.attempts, 0) << label(spec);
    EXPECT_EQ(r.calibration.compiled(), nullptr);
    EXPECT_NE(r.calibration.notCompiled().find("no cubic lattice follows it"), std::string::npos) << r.note;
    const Eigen::Vector3d p = table.stations[7].measured.position;
    EXPECT_EQ(r.calibration.errorAt(p), exact.errorAt(p));
  }
}

TEST(CompileCalibration, AnEnsembleKeepsItsGridMemberExactBesideTheLatticeOfTheRest) {
  // The grid member has kinks at its own cell faces, which a cubic lattice would need many cells
  // to follow: it stays exact and is added to the lattice of the polynomial and RBF members.
  const CalibrationTabled table = smoothTable(200);
  const EnsembleSpec spec{{PolynomialSpec{3}, GridSpec{5, 0.1}, RbfSpec{RbfKernel::Cubic, 1e-3}}, {0.4, 0.3, 0.3}};
  const Calibrationd exact = fitModel(table, spec, FitOptions{}).calibration;
  const CompileResult<double> r = compileCalibration(exact);
  ASSERT_TRUE(r.compiled) << r.note;
  EXPECT_EQ(r.calibration.compiledExactMembers(), std::vector<int>{1});
  EXPECT_NE(r.note.find("kept exact"), std::string::npos) << r.note;
  // Within its tolerance of the exact ensemble everywhere in the volume, grid kinks included.
  std::mt19937 rng(44);
  const Eigen::AlignedBox3d& box = exact.volume().box;
  double worst = 0;
  for (int i = 0; i < 5000; ++i) {
    const Eigen::Vector3d p = test::randomPoint(rng, box.min(), box.max());
    worst = std::max(worst, (r.calibration.errorAt(p) - exact.errorAt(p)).head<3>().norm());
  }
  EXPECT_LE(worst, r.deviation.position_tolerance);
  EXPECT_GT(worst, 0);  // (the lattice is in use, not the exact model)
  // Without the grid member added, the lattice alone misses by the grid member's part.
  const Calibrationd lattice_alone = exact.withCompiled(r.calibration.parts().compiled);
  double grid_part = 0;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d p = test::randomPoint(rng, box.min(), box.max());
    grid_part = std::max(grid_part, (lattice_alone.errorAt(p) - exact.errorAt(p)).head<3>().norm());
  }
  EXPECT_GT(grid_part, 10 * r.deviation.position_tolerance);
  // The file keeps the exact members under a form of their own, and reads back bit for bit.
  const std::string text = io::calibrationToYaml(r.calibration);
  EXPECT_NE(text.find("form: tricubic_plus_exact_members"), std::string::npos);
  const Calibrationd back = io::calibrationFromYaml(text, "ensemble.yaml");
  EXPECT_EQ(back.compiledExactMembers(), std::vector<int>{1});
  for (int i = 0; i < 100; ++i) {
    const Eigen::Vector3d p = test::randomPoint(rng, box.min(), box.max());
    EXPECT_EQ(back.errorAt(p), r.calibration.errorAt(p));
  }
  // A member index the ensemble does not have, a list on the plain form, or both a compiled
  // form and a note that there is none: refused naming the key.
  auto refused = [&](const std::string& from, const std::string& to) -> std::string {
    std::string t = text;
    const std::size_t at = t.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    if (at != std::string::npos) t.replace(at, from.size(), to);
    try {
      io::calibrationFromYaml(t, "bad.yaml");
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(refused("exact_members: [1]", "exact_members: [3]").find("compiled.exact_members"), std::string::npos);
  EXPECT_NE(refused("exact_members: [1]", "exact_members: [1, 1]").find("compiled.exact_members"), std::string::npos);
  EXPECT_NE(refused("form: tricubic_plus_exact_members", "form: tricubic").find("compiled.exact_members"), std::string::npos);
  EXPECT_NE(refused("format_version:", "not_compiled: no\nformat_version:").find("not_compiled"), std::string::npos);
}

TEST(CompileCalibration, AGivenUpCompileIsRecordedSoThatNoReaderTriesAgain) {
  const CalibrationTabled table = smoothTable(150);
  const Calibrationd rbf = fitModel(table, RbfSpec{RbfKernel::Cubic, 1e-3}, FitOptions{}).calibration;
  // No lattice gets within 10% of a held-out error of 1e-12.
  const ErrorModel em = errorModelFor(table, 1e-12, 1.0, "a held-out error no lattice can meet");
  ASSERT_TRUE(em.valid());
  const CompileResult<double> r = compileCalibration(rbf.withErrorModel(em));
  ASSERT_FALSE(r.compiled);
  EXPECT_EQ(r.calibration.compiled(), nullptr);
  EXPECT_EQ(r.calibration.notCompiled(), r.note);
  const Calibrationd back = io::calibrationFromYaml(io::calibrationToYaml(r.calibration), "given_up.yaml");
  EXPECT_EQ(back.notCompiled(), r.note);
  std::string note = "unchanged";
  const Calibrationd used = forCorrection(back, false, &note);
  EXPECT_TRUE(note.empty()) << note;  // nothing tried
  EXPECT_EQ(used.compiled(), nullptr);
  // Compiling it deliberately (as emtc_fit does) still tries, and a success clears the mark.
  const CompileResult<double> loose = compileCalibration(back.withErrorModel(std::nullopt));
  ASSERT_TRUE(loose.compiled) << loose.note;
  EXPECT_TRUE(loose.calibration.notCompiled().empty());
  // An ensemble without a member that a lattice makes cheaper is given up at once.
  const Calibrationd cheap = fitModel(table, EnsembleSpec{{PolynomialSpec{3}, GridSpec{5, 0.1}}, {0.5, 0.5}}, FitOptions{}).calibration;
  const CompileResult<double> c = compileCalibration(cheap);
  EXPECT_FALSE(c.compiled);
  EXPECT_EQ(c.attempts, 0);
  EXPECT_NE(c.calibration.notCompiled().find("no member"), std::string::npos) << c.note;
}

namespace {

// The generic correction of `measured` by six error values (AngleAxis exponential, full normalisation).
template <typename Scalar>
Pose<Scalar> reference(const Pose<Scalar>& measured, const Eigen::Matrix<Scalar, 6, 1>& e, RotationMode mode) {
  Pose<Scalar> out;
  out.position = measured.position + e.template head<3>();
  out.orientation = measured.orientation;
  if (mode == RotationMode::RotVec) {
    const Eigen::Matrix<Scalar, 3, 1> w = e.template tail<3>();
    const Scalar a = w.norm();
    const Eigen::Quaternion<Scalar> r = a > Scalar(0) ? Eigen::Quaternion<Scalar>(Eigen::AngleAxis<Scalar>(a, w / a)) : Eigen::Quaternion<Scalar>::Identity();
    out.orientation = (r * measured.orientation).normalized();
  }
  return out;
}

template <typename Scalar>
void expectPose(const Pose<Scalar>& a, const Pose<Scalar>& b, double tol, const std::string& what) {
  EXPECT_LE(double((a.position - b.position).norm()), tol * std::max(1.0, double(b.position.norm()))) << what;
  EXPECT_LE(double((a.orientation.coeffs() - b.orientation.coeffs()).norm()), tol) << what;
}

}  // namespace

// A compiled form alone is corrected whole by one kernel (AVX2 + FMA where the CPU has them):
// its corrections are the lattice's error values (errorAt) applied by the exponential, to
// rounding, inside and outside the lattice, for unit and non-unit readings, rotations past the
// series' 1 rad, in copies, in float, under every out-of-volume policy.
TEST(CompiledCorrection, IsTheLatticesErrorValuesAppliedByTheExponential) {
  std::mt19937 rng(45);
  const CalibrationTabled table = smoothTable(150);
  const CompileResult<double> rbf = compileCalibration(fitModel(table, RbfSpec{RbfKernel::Cubic, 1e-3}, FitOptions{}).calibration);
  ASSERT_TRUE(rbf.compiled) << rbf.note;
  // A quadratic polynomial given a lattice of its own field scaled to rotations to 3 rad.
  const Calibrationd quad = quadratic(rng);
  const std::array<int, 3> cells{{4, 3, 3}};
  const Eigen::Vector3d lo(-1.1, -1.1, -1.1), hi(1.1, 1.1, 1.1);
  TricubicLattice<double>::Values v(long(TricubicLattice<double>::nodeCount(cells)), 6);
  const TricubicLattice<double> probe(lo, hi, cells, TricubicLattice<double>::Values::Zero(v.rows(), 6), {});
  long row = 0;
  for (int k = 0; k < cells[2] + 3; ++k)
    for (int j = 0; j < cells[1] + 3; ++j)
      for (int i = 0; i < cells[0] + 3; ++i, ++row) {
        v.row(row) = quad.errorAt(quad.normalization().denormalise(probe.nodePoint(i, j, k))).transpose();
        v.row(row).tail<3>() *= 30;
      }
  const Calibrationd big = quad.withCompiled(std::make_shared<const TricubicLattice<double>>(lo, hi, cells, v, CompiledDeviation{}));
  for (const Calibrationd* c : {&rbf.calibration, &big}) {
    const std::vector<Calibrationd> copies(2, *c);  // the kernel must follow each copy's lattice
    const Calibrationd& cal = copies.back();
    const Calibrationf calf = cal.cast<float>();
    const Eigen::AlignedBox3d& box = cal.volume().box;
    const Eigen::Vector3d spill = 0.3 * box.sizes();
    for (int n = 0; n < 3000; ++n) {
      Posed m(Eigen::Quaterniond(Eigen::Vector4d::Random()).normalized(), test::randomPoint(rng, box.min() - spill, box.max() + spill));
      if (n % 7 == 0) m.orientation.coeffs() *= 1.001;  // not unit
      const std::string what = std::string(c == &big ? "big rotations" : "rbf") + " reading " + std::to_string(n);
      const Posed expected = reference(m, cal.errorAt(m.position), RotationMode::RotVec);
      expectPose(cal.correct(m), expected, 1e-12, what);
      expectPose(cal.correct(m, OutOfVolume::Extrapolate).pose, expected, 1e-12, what + ", extrapolate");
      const Posef mf = m.cast<float>();
      expectPose(calf.correct(mf), reference(mf, calf.errorAt(mf.position), RotationMode::RotVec), 2e-5, what + ", float");
      for (OutOfVolume policy : {OutOfVolume::Clamp, OutOfVolume::Passthrough, OutOfVolume::Drop}) {
        const Correction<double> got = cal.correct(m, policy);
        const ErrorValues<double> ev = cal.errorFor(m.position, policy);
        EXPECT_EQ(got.kept, ev.kept) << what;
        EXPECT_EQ(got.inside, ev.inside) << what;
        if (ev.kept && ev.inside) expectPose(got.pose, expected, 1e-12, what + ", inside under a policy");
        if (ev.kept && !ev.inside && policy == OutOfVolume::Clamp) {
          expectPose(got.pose, reference(m, ev.e, RotationMode::RotVec), 1e-12, what + ", clamped");
        }
        if (!ev.inside && policy == OutOfVolume::Passthrough) {
          EXPECT_EQ(got.pose.position, m.position) << what;
        }
      }
    }
  }
}
