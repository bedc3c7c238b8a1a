// Live against offline after 60 s of use: recordings of the demo's walk (seeds FROM..TO of
// sim::recordReferenceStreams(cave, demoWalk(75))), the calibration the self-calibration has in
// use at 60 s against emtc_pair + emtc_fit --register hand-eye on the same 60 s, both judged
// against the reference over the next 60 s. Not built by CMake: bench/replay/run.sh.
//   bench/replay/run.sh live_vs_offline [FROM=1] [TO=8]
#include "demo_walk.hpp"
using namespace emtc;
using emtc::replay::demoNode;
using emtc::replay::demoWalk;
Calibrationd offlineCalibration(const sim::ReferenceRecording& rec, const SelfCalibrationOptions& node) {
  PairingOptions po = node.pairing;
  PairingReport report;
  return emtc::replay::fitOffline(pairStreams(rec.em, rec.reference, po, &report), node);
}
int main(int argc, char** argv) {
  const int from = argc > 1 ? atoi(argv[1]) : 1, to = argc > 2 ? atoi(argv[2]) : 8;
  const sim::Scenario scene = sim::makeScenario("cave", 1);
  double worst = 0;
  for (int seed = from; seed <= to; ++seed) {
    std::mt19937 rng(seed);
    const sim::ReferenceRecording rec = sim::recordReferenceStreams(scene, demoWalk(scene, 75), rng);
    SelfCalibrator sc(demoNode());
    sim::ReplayOptions ro;
    ro.until_s = 60;
    const sim::ReplayResult live = sim::replaySelfCalibration(sc, rec, 0.3048, ro);
    const auto cal = live.activeAt(60);
    const Calibrationd off = offlineCalibration(sim::cutRecording(rec, 0, 60), demoNode());
    const sim::ReplayWindow l = sim::pathError(rec, cal.get(), 60, 120, sim::ErrorFrame::Reference);
    const sim::ReplayWindow f = sim::pathError(rec, &off, 60, 120, sim::ErrorFrame::Reference);
    std::printf("seed %d: %zu swaps, %zu stations, live %.4f offline %.4f ratio %.3f changes %zu\n", seed, live.swaps.size(), sc.stationCount(), l.corrected, f.corrected, l.corrected / f.corrected, live.changes.size());
    worst = std::max(worst, l.corrected / f.corrected);
    std::fflush(stdout);
  }
  std::printf("worst %.3f\n", worst);
}
