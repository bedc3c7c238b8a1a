// How far can 60 s of use relearn a region a metal cart changed? The scene of
// test_self_calibrator's AMetalCartIsDetectedWhereItActsAndRelearntWithinAMinute (150 s all over
// the CAVE, then the demo's cart beside a corner and the user working by it), replayed through
// the self-calibration as the node drives it, beside offline fits of the same streams that know
// when the cart came (which the live one can only detect):
//   A  emtc_pair + emtc_fit --register hand-eye on the streams since the cart, up to 60 s after
//      the detection (what the live calibration had to learn from, with nothing of the old room);
//   B  the same on the whole 150 s by the cart;
//   C  A's stations and the stations from before the cart outside the region it affects.
// Each judged as the test judges: the mean position error over the region's readings of the
// walk by the cart, against the reference through the calibration's own registration.
// Not built by CMake:
//   bench/replay/run.sh relearn_bound [SEEDS of the walk by the cart, default 2]
#include "demo_walk.hpp"
using namespace emtc;
using emtc::replay::demoNode;
using emtc::replay::demoWalk;
using emtc::replay::fitOffline;

namespace {

CalibrationTabled paired(const sim::ReferenceRecording& rec) {
  PairingOptions po = demoNode().pairing;
  PairingReport report;
  CalibrationTabled t = pairStreams(rec.em, rec.reference, po, &report);
  std::printf("  paired %.1f s of EM: offset %.4f s (%s), %ld still samples, %ld segments, %ld stations; rejected:", rec.em.end() - rec.em.start(),
              report.time_offset_s, report.offset_estimated ? "estimated" : "given", report.still, report.segments, report.stations);
  for (const auto& [why, n] : report.rejected) std::printf(" %s %ld", why.c_str(), n);
  std::printf("\n");
  return t;
}

}  // namespace

int main(int argc, char** argv) {
  const int seed2 = argc > 1 ? atoi(argv[1]) : 2;
  const sim::Scenario cave = sim::makeScenario("cave", 1);
  const sim::MetalChange m = sim::metalCartChange(cave, demoWalk(cave, 90), 90, 1, unsigned(seed2));
  const sim::ReferenceRecording &before = m.before, &after = m.after, &all = m.all;
  const double start = all.em.samples.front().t, metal_at = m.metal_at;

  SelfCalibrator sc(demoNode());
  sim::ReplayOptions ro;
  ro.until_s = metal_at + 126;
  const sim::ReplayResult run = sim::replaySelfCalibration(sc, all, 0.3048, ro);
  const auto old_cal = run.activeAt(metal_at);
  double threshold = NAN;
  for (const sim::ReplaySwap& s : run.swaps)
    if (s.t <= metal_at) threshold = s.change_threshold;
  if (!old_cal || !std::isfinite(threshold) || run.changes.empty()) {
    std::printf("seed %d: no calibration before the cart, no threshold or no change detected\n", seed2);
    return 1;
  }
  auto affected = [&](const Posed& truth) { return m.affected(truth, threshold); };
  std::vector<std::size_t> region_after, region_before;
  for (std::size_t i = 0; i < after.em.samples.size(); ++i)
    if (affected(after.em_truth.samples[i].pose)) region_after.push_back(i);
  for (std::size_t i = 0; i < before.em.samples.size(); ++i)
    if (affected(before.em_truth.samples[i].pose) && before.em.samples[i].t - start > 60) region_before.push_back(i);
  auto regionError = [&](const sim::ReferenceRecording& rec, const std::vector<std::size_t>& idx, const Calibrationd& cal) {
    double e = 0;
    for (std::size_t i : idx) {
      const Posed marker = rec.tracker_from_reference.inverse() * rec.em_truth.samples[i].pose * rec.marker_from_sensor.inverse();
      e += sim::readingError(rec.em.samples[i].pose, cal.registration()->toTracker(marker), &cal).first;
    }
    return e / double(idx.size());
  };
  const double detected = run.changes.front().t - start;
  const double pre = regionError(before, region_before, *old_cal);
  const double hit = regionError(after, region_after, *old_cal);
  const double live60 = regionError(after, region_after, *run.activeAt(detected + 60));
  const double live120 = regionError(after, region_after, *run.activeAt(detected + 120));
  std::printf("seed %d: cart at %.1f s, detected %.1f s; region error before %.4f ft, old calibration after %.4f, live 60 s after "
              "the detection %.4f (%.1fx before), 120 s after %.4f\n",
              seed2, metal_at, detected, pre, hit, live60, live60 / pre, live120);
  std::fflush(stdout);

  const CalibrationTabled since = paired(sim::cutRecording(all, metal_at, detected + 60));
  const CalibrationTabled whole = paired(sim::cutRecording(all, metal_at, 1e9));
  CalibrationTabled mixed = since;
  // The old room's stations where the cart does not reach (truth of a station: its true pose
  // through the reference, which pairStreams keeps as true_pose in the reference frame; the
  // region is judged on the simulator's truth of the EM samples nearest in time instead).
  const CalibrationTabled old_stations = paired(sim::cutRecording(all, 0, metal_at));
  std::size_t kept = 0;
  for (const Stationd& s : old_stations.stations) {
    // A station's measured position is the old room's reading; the cart moved readings near it
    // by more than the threshold if the reading there changes now (same truth).
    const Posed truth = before.tracker_from_reference * s.true_pose * before.marker_from_sensor;
    if (affected(truth)) continue;
    mixed.stations.push_back(s);
    ++kept;
  }
  const Calibrationd a = fitOffline(since), b = fitOffline(whole), c = fitOffline(mixed);
  std::printf("  offline A (%zu stations since the cart, to 60 s after the detection): %.4f ft, %s\n", since.size(),
              regionError(after, region_after, a), std::string(toString(a.modelType())).c_str());
  std::printf("  offline B (%zu stations of the whole walk by the cart): %.4f ft, %s\n", whole.size(), regionError(after, region_after, b),
              std::string(toString(b.modelType())).c_str());
  std::printf("  offline C (A's and %zu of the old room's outside the region): %.4f ft, %s\n", kept, regionError(after, region_after, c),
              std::string(toString(c.modelType())).c_str());
  std::printf("  target: 1.2 x before = %.4f ft\n", 1.2 * pre);
}
