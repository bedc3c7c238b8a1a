// Correcting a pose must not touch the heap: every global operator new is counted here.
#include <gtest/gtest.h>

// (Every model under every out-of-volume policy: test/models/test_model_contract.cpp; the tf
// rewriting: test/stream/test_tf_corrector_no_alloc.cpp.)
#include <random>

#include "alloc_counter.hpp"
#include "emtc/fitting.hpp"
#include "test_support.hpp"

using namespace emtc;
using test::g_allocations;

template <typename Scalar>
void expectNoAllocation(RotationMode mode, int order) {
  std::mt19937 rng(1);
  CalibrationTable<Scalar> t;
  t.orientation = OrientationColumns::Quaternion;
  for (int i = 0; i < 3 * termCount(order); ++i) {
    Station<Scalar> s;
    s.measured.position = test::randomPoint(rng, {-1, -1, -1}, {1, 1, 1}).cast<Scalar>();
    s.true_pose.position = s.measured.position * Scalar(1.01);
    s.measured.orientation = test::angleAxis(0.1 * s.measured.position.template cast<double>()).template cast<Scalar>();
    t.stations.push_back(s);
  }
  const Calibration<Scalar> cal = fitPolynomial(t, {order}, {mode}).calibration;
  std::vector<Pose<Scalar>> in(64, t.stations[0].measured), out(64);
  const long before = g_allocations.load();
  Scalar sink = 0;
  for (int i = 0; i < 1000; ++i) {
    in[0].position.x() = Scalar(i) * Scalar(1e-3);
    const Pose<Scalar> c = cal.correct(in[0]);
    sink += c.position.x() + c.orientation.w();
    sink += cal.correctPosition(in[0].position).y();
  }
  cal.correct(in.data(), out.data(), in.size());
  EXPECT_EQ(g_allocations.load() - before, 0) << "mode " << toString(mode) << " order " << order;
  EXPECT_TRUE(std::isfinite(double(sink + out[63].position.z())));
}

TEST(NoAllocation, CounterSeesAllocations) {
  // The counter must work, or the tests below prove nothing.
  const long before = g_allocations.load();
  auto* v = new std::vector<int>(100);
  delete v;
  EXPECT_GE(g_allocations.load() - before, 2);
}

TEST(NoAllocation, CorrectingPosesAllocatesNothing) {
  for (RotationMode mode : {RotationMode::RotVec, RotationMode::Euler, RotationMode::None}) {
    for (int order : {1, 3, 5, kMaxOrder}) {
      if (mode == RotationMode::Euler) continue;  // needs identity true orientations: below
      expectNoAllocation<double>(mode, order);
      // Float fits lose rank near order 10 (condition ~1e4 against eps 1e-7): fit in double
      // and cast for float engines; the float correction path is what matters here.
      if (order <= 5) expectNoAllocation<float>(mode, order);
    }
  }
  // Euler: a constant-coefficient calibration is enough to exercise the path.
  Calibrationd::Coefficients c = Calibrationd::Coefficients::Constant(termCount(3), 6, 1e-3);
  const Calibrationd cal = Calibrationd::polynomial(3, RotationMode::Euler, LengthUnit::Metre, {}, c);
  Posed p;
  const long before = g_allocations.load();
  for (int i = 0; i < 100; ++i) p = cal.correct(p);
  EXPECT_EQ(g_allocations.load() - before, 0);
}
