// emtc benchmarks: what self-calibration costs (online/self_calibrator.hpp), against what a user
// does offline with the same stations (pairStreams on the recorded streams; jointHandEye and
// fitRequested, as emtc_pair + emtc_fit --register hand-eye). Ratios are printed at the end.
//
//  * Refit: SelfCalibrator::fitCandidate on 500 stations (a fit plus judging it, and the active
//    calibration, on the held-out stations) against the offline fit of the same 500 stations.
//  * Streams: one second of one sensor at 240 Hz and its marker at 120 Hz into the calibrator,
//    with the node's two collect() steps, against pairing the same second offline. The node
//    reads one sensor per self-calibration: at 16 sensors x 240 Hz it skips the other 15
//    (a frame-name compare each; the tf deserialisation is ROS's, measured in bench/ros_bench).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <map>
#include <random>
#include <string>

#include "emtc/core/random.hpp"
#include "emtc/online/self_calibrator.hpp"
#include "emtc/sim/reference_streams.hpp"
#include "emtc/sim/scenarios.hpp"
#include "emtc/sim/self_calibration_replay.hpp"
#include "recording_reporter.hpp"

namespace {

using namespace emtc;

SelfCalibrationOptions caveNode() {
  SelfCalibrationOptions o;
  o.unit = LengthUnit::Foot;
  o.pairing.voxel = 0.25;
  o.pairing.still_speed = 0.01 / 0.3048;
  return o;  // model auto, as the node's default
}

// 500 stations as the self-calibration records them: the CAVE, random places and orientations,
// the marker's pose as truth (through an unknown X and Y).
const CalibrationTabled& stations500() {
  static const CalibrationTabled t = [] {
    const sim::Scenario sc = sim::makeScenario("cave", 1);
    std::mt19937 rng(5);
    std::normal_distribution<double> g(0, 1);
    std::uniform_real_distribution<double> u(0, 1);
    Eigen::AlignedBox3d box;
    for (const auto& p : sc.calibration) box.extend(p.position);
    const auto [y, x] = sim::referenceUnknowns(box, 1 / 0.3048, 0.05, rng, g);
    CalibrationTabled table;
    table.length_unit = LengthUnit::Foot;
    table.orientation = OrientationColumns::Quaternion;
    table.source = "500 stations";
    SelfCalibrator voxels(caveNode());
    std::map<std::tuple<long, long, long>, bool> taken;
    while (table.size() < 500) {
      const Eigen::Vector3d at = box.min() + drawVector3(u, rng).cwiseProduct(box.sizes());  // (before the rotation)
      const Posed truth(sim::detail::uniformRotation(rng), at);
      const Posed reading = sc.toRoom(sc.tracker.measure(sc.toTransmitter(truth), rng));
      if (!reading.position.allFinite() || !taken.emplace(voxels.voxelOf(reading.position), true).second) continue;
      Stationd s;
      s.measured = reading;
      s.true_pose = y.inverse() * truth * x.inverse();
      table.stations.push_back(s);
    }
    return table;
  }();
  return t;
}

void BM_SelfCalibrationRefit500(benchmark::State& state) {
  SelfCalibrator sc(caveNode());
  sc.restore(stations500());
  for (auto _ : state) benchmark::DoNotOptimize(sc.fitCandidate());
  state.counters["stations"] = double(sc.stationCount());
}

void BM_OfflineFit500(benchmark::State& state) {
  // The baseline: the same stations fitted as emtc_fit --register hand-eye does (the calibrator
  // fits the 400 it does not hold out; the baseline fits all 500).
  const SelfCalibrationOptions o = caveNode();
  for (auto _ : state) {
    const JointHandEye he = jointHandEye(stations500(), o.fit);
    const Registrationd reg = he.hand_eye.registration();
    benchmark::DoNotOptimize(fitRequested(registeredTable(stations500(), reg), o.request, o.fit, o.selection));
  }
}

const sim::ReferenceRecording& walk() {
  static const sim::ReferenceRecording rec = [] {
    std::mt19937 rng(3);
    sim::ReferenceRecordingOptions o;
    o.places = 40;
    return sim::recordReferenceStreams(sim::makeScenario("cave", 1), o, rng);
  }();
  return rec;
}

// One second of streams after the first 60 s (the clock offset known, the 20 s window full):
// 240 EM samples, 120 reference samples, two collect() steps.
void BM_SelfCalibrationStreamSecond(benchmark::State& state) {
  const sim::ReferenceRecording& rec = walk();
  SelfCalibrationOptions o = caveNode();
  o.pairing.time_offset = rec.time_offset;
  SelfCalibrator sc(o);
  sim::StreamFeeder feeder(rec, 0.3048);
  const double t0 = rec.em.samples.front().t;
  double t = t0;
  auto feed = [&](double until) { feeder.until(sc, until); };
  for (; t < t0 + 60; t += 0.5) {
    feed(t);
    sc.collect();
  }
  const double end = rec.em.samples.back().t;
  for (auto _ : state) {
    if (t + 1 > end) state.SkipWithError("recording too short");
    for (int half = 0; half < 2; ++half) {
      t += 0.5;
      feed(t);
      benchmark::DoNotOptimize(sc.collect());
    }
  }
}

void BM_OfflinePairingSecond(benchmark::State& state) {
  // The baseline: pairing the same 20 s window once per second offline (pairStreams), which is
  // what collect() does twice a second.
  const sim::ReferenceRecording& rec = walk();
  PoseStream em, ref;
  const double t0 = rec.em.samples.front().t + 60;
  for (const auto& s : rec.em.samples)
    if (s.t >= t0 - 20 && s.t < t0) em.samples.push_back(s);
  for (const auto& s : rec.reference.samples)
    if (s.t + rec.time_offset >= t0 - 20 && s.t + rec.time_offset < t0) ref.samples.push_back(s);
  PairingOptions po = caveNode().pairing;
  po.time_offset = rec.time_offset;
  po.keep_recent = true;
  for (auto _ : state) {
    PairingReport r;
    benchmark::DoNotOptimize(pairStreams(em, ref, po, &r));
  }
}

BENCHMARK(BM_SelfCalibrationRefit500)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_OfflineFit500)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK(BM_SelfCalibrationStreamSecond)->Unit(benchmark::kMillisecond)->Iterations(40);
BENCHMARK(BM_OfflinePairingSecond)->Unit(benchmark::kMillisecond);

// Prints the ratios of the pairs above from this process's runs.
class RatioReporter : public bench::RecordingReporter {
 public:
  void Finalize() override {
    ConsoleReporter::Finalize();
    auto ratio = [&](const char* a, const char* b, const char* what) {
      const double ia = cpuNsOfPrefix(a), ib = cpuNsOfPrefix(b);
      if (ia > 0 && ib > 0) std::printf("%s: %.2fx %s\n", what, ia / ib, b);
    };
    ratio("BM_SelfCalibrationRefit500", "BM_OfflineFit500", "refit on 500 stations, CPU time");
    ratio("BM_SelfCalibrationStreamSecond", "BM_OfflinePairingSecond", "one second of streams (two collect steps), CPU time");
    const double second = cpuNsOfPrefix("BM_SelfCalibrationStreamSecond") / 1e6;
    if (second > 0) std::printf("self-calibration CPU per second of use: %.1f ms (%.2f%% of one core)\n", second, second / 10);
  }
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
