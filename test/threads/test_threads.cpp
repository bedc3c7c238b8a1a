// The library's threads, as the node and the tools use them: model selection on parallelFor's
// threads, two selections at once, and the self-calibrator fed by one thread while another
// collects and refits and a third reads its state. Built and run under ThreadSanitizer by
// scripts/run_tests.sh (emtc_build_tsan): a data race fails the run; the assertions check that
// the threads also get the results a single thread gets.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <random>
#include <thread>

#include "emtc/core/random.hpp"
#include "emtc/fitting.hpp"
#include "emtc/online/self_calibrator.hpp"
#include "emtc/sim/reference_streams.hpp"
#include "emtc/sim/scenarios.hpp"
#include "emtc/sim/self_calibration_replay.hpp"
#include "test_support.hpp"

using namespace emtc;

namespace {

CalibrationTabled noisyQuadraticTable(int n) {
  std::mt19937 rng(41);
  const test::RawPolynomial px(2, 0.3, rng), py(2, 0.3, rng), pz(2, 0.3, rng);
  std::normal_distribution<double> noise(0, 0.01);
  const test::Affine w(0.05, rng);
  auto dp = [&](const Eigen::Vector3d& x) { return Eigen::Vector3d(Eigen::Vector3d(px(x), py(x), pz(x)) + drawVector3(noise, rng)); };
  return test::poseTable(dp, w, n, rng);
}

// The corrections of `c` at fixed readings inside the table's box, to compare calibrations.
std::vector<Posed> probe(const Calibrationd& c) {
  std::mt19937 rng(5);
  std::vector<Posed> out;
  for (int i = 0; i < 40; ++i) {
    out.push_back(c.correct(Posed(test::randomRotation(rng), test::randomPoint(rng, {-3, 3, -3}, {3, 7, 3}))));
  }
  return out;
}

void expectSame(const std::vector<Posed>& a, const std::vector<Posed>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].position, b[i].position) << i;  // bit for bit: the selection is reproducible
    EXPECT_EQ(a[i].orientation.coeffs(), b[i].orientation.coeffs()) << i;
  }
}

}  // namespace

// --model auto fits its candidates and folds on parallelFor's threads; two selections running
// at once (two tools' worth of threads) must each choose and fit what one alone does.
TEST(Threads, ModelSelectionOnItsThreadsAndTwoAtOnceGiveWhatOneGives) {
  const CalibrationTabled table = noisyQuadraticTable(60);
  const FitResult<double> alone = fitRequested(table, FitRequest{}, FitOptions{}, SelectionOptions{});
  ASSERT_GE(alone.report.chosen, 0);
  std::optional<FitResult<double>> a, b;
  std::thread ta([&] { a = fitRequested(table, FitRequest{}, FitOptions{}, SelectionOptions{}); });
  std::thread tb([&] { b = fitRequested(table, FitRequest{}, FitOptions{}, SelectionOptions{}); });
  ta.join();
  tb.join();
  ASSERT_TRUE(a && b);
  for (const FitResult<double>* r : {&*a, &*b}) {
    EXPECT_EQ(r->report.chosen, alone.report.chosen);
    ASSERT_EQ(r->report.candidates.size(), alone.report.candidates.size());
    for (std::size_t i = 0; i < alone.report.candidates.size(); ++i) {
      EXPECT_EQ(r->report.candidates[i].cv_mean_d, alone.report.candidates[i].cv_mean_d) << alone.report.candidates[i].label;
    }
    expectSame(probe(r->calibration), probe(alone.calibration));
  }
}

// As the self-calibration node runs it: tf callbacks add samples (here one feeding thread, at
// most a second of EM time ahead), the worker collects every half second and refits when due,
// swapping a better candidate in, and the diagnostics read the state meanwhile.
TEST(Threads, TheSelfCalibratorFedCollectedRefitAndReadOnThreadsOfItsOwn) {
  std::mt19937 rng(11);
  sim::ReferenceRecordingOptions ro;
  ro.places = 45;
  const sim::ReferenceRecording rec = sim::recordReferenceStreams(sim::makeScenario("cave", 1), ro, rng);
  SelfCalibrationOptions o;
  o.unit = LengthUnit::Foot;
  o.pairing.voxel = 0.5;
  o.pairing.still_speed = 0.01 / 0.3048;
  o.min_stations = 20;
  o.request.order = 2;  // quick: the threads, not the model choice, are under test
  SelfCalibrator sc(o);
  const double t0 = rec.em.samples.front().t, step = 0.5;
  const long steps = long((rec.em.samples.back().t - t0) / step) + 1;
  std::atomic<long> fed{0}, collected{0};
  std::atomic<bool> done{false};

  std::thread feeder([&] {
    sim::StreamFeeder feed(rec, 0.3048);
    for (long k = 1; k <= steps; ++k) {
      while (fed.load() - collected.load() >= 2) std::this_thread::yield();  // at most 1 s ahead of the worker
      // The EM stream first, the reference after it, as two tf callbacks would: the worker may
      // collect between them, and its calls fall anywhere in the streams.
      const double t = t0 + double(k) * step;
      feed.emUntil(sc, t);
      std::this_thread::yield();
      feed.referenceUntil(sc, t);
      fed.store(k);
    }
  });
  std::vector<LiveStation> stations;
  long superseded = 0, changes_reported = 0;
  int swaps = 0;
  std::thread worker([&] {
    for (long k = 1; k <= steps; ++k) {
      while (fed.load() < k) std::this_thread::yield();
      long s = 0;
      std::vector<EnvironmentChange> changes;
      for (const LiveStation& l : sc.collect(&s, &changes)) stations.push_back(l);
      superseded += s;
      // (None expected: before each pause was probed once, one accepted or probed again from a
      // later window, the reference not yet in, reported changes here under TSan's slowdown.)
      changes_reported += long(changes.size());
      if (sc.refitDue()) {
        sc.refitStarted();
        try {
          const CalibrationCandidate c = sc.fitCandidate();
          if (c.better()) {
            sc.setActive(c.calibration, c.newest_station_t);
            ++swaps;
          }
        } catch (const FitError&) {
        }
      }
      collected.store(k);
    }
    done = true;
  });
  long reads = 0;
  std::thread diagnostics([&] {
    while (!done) {
      const std::size_t n = sc.stationCount();
      EXPECT_LE(sc.heldOutCount(), n);
      if (const auto a = sc.active()) {
        EXPECT_TRUE(a->correct(rec.em.samples.front().pose).position.allFinite());
      }
      (void)sc.changeThreshold();
      (void)sc.timeOffset();
      (void)sc.stations();
      ++reads;
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });
  feeder.join();
  worker.join();
  diagnostics.join();

  // What one thread feeding and collecting gets: the same pauses, at the same times, each
  // once, wherever the worker's calls fell in the streams; no change (the recording has none);
  // ids in recording order; every one collected is kept or superseded; swaps made.
  SelfCalibrator alone(o);
  sim::StreamFeeder feed(rec, 0.3048);
  std::vector<LiveStation> expected;
  for (long k = 1; k <= steps; ++k) {
    feed.until(alone, t0 + double(k) * step);
    for (const LiveStation& l : alone.collect()) expected.push_back(l);
  }
  EXPECT_EQ(changes_reported, 0) << "a change reported on a recording without one";
  ASSERT_EQ(stations.size(), expected.size());
  for (std::size_t i = 0; i < stations.size(); ++i) {
    EXPECT_EQ(stations[i].t, expected[i].t) << i;
    EXPECT_FALSE(stations[i].moving) << i;
  }
  EXPECT_GE(stations.size(), 30u);
  EXPECT_LE(stations.size(), 46u);  // 45 places and the start
  for (std::size_t i = 1; i < stations.size(); ++i) EXPECT_EQ(stations[i].id, stations[i - 1].id + 1);
  EXPECT_EQ(long(sc.stationCount()), long(stations.size()) - superseded);
  EXPECT_GE(swaps, 1);
  ASSERT_TRUE(sc.timeOffset());
  EXPECT_NEAR(*sc.timeOffset(), rec.time_offset, 2.5e-3);
  EXPECT_GT(reads, 0);
}
