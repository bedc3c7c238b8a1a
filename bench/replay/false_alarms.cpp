// False alarms of change detection: long walks of the self-calibration demo without metal,
// replayed through a SelfCalibrator with the node's demo settings (sim/self_calibration_replay.hpp),
// printing each walk's changes and every probe near or over its threshold, with the probe's
// pairing error against the simulator's truth. Not built by CMake: bench/replay/run.sh.
//   SEEDS=1001,1002 bench/replay/run.sh false_alarms [PLACES=300] [SCENARIO=cave]   (env: UNTIL s, SUPPORT, FACTOR)
#include "demo_walk.hpp"
using namespace emtc;
using emtc::replay::demoNode;
using emtc::replay::demoWalk;
int main(int argc, char** argv) {
  const int places = argc > 1 ? atoi(argv[1]) : 300;
  const char* scn = argc > 2 ? argv[2] : "cave";
  const sim::Scenario scene = sim::makeScenario(scn, 1);
  std::vector<int> seeds;
  const char* env = getenv("SEEDS");
  if (env) { for (char* p = (char*)env; *p;) { seeds.push_back(strtol(p, &p, 10)); while (*p == ',') ++p; } }
  else seeds = {1001, 1002, 1009, 1010};
  for (int seed : seeds) {
    std::mt19937 rng(seed);
    const sim::ReferenceRecording rec = sim::recordReferenceStreams(scene, demoWalk(scene, places), rng);
    SelfCalibrationOptions so = demoNode();
    if (getenv("SUPPORT")) so.change_support = atof(getenv("SUPPORT"));
    if (getenv("FACTOR")) so.change_factor = atof(getenv("FACTOR"));
    SelfCalibrator sc(so);
    sim::ReplayOptions ro;
    if (getenv("UNTIL")) ro.until_s = atof(getenv("UNTIL"));
    const sim::ReplayResult r = sim::replaySelfCalibration(sc, rec, 0.3048, ro);
    const double t0 = rec.em.samples.front().t;
    std::printf("seed %d: %.0f s, %zu swaps, %zu stations, %zu changes; thresholds:", seed, rec.em.end() - t0, r.swaps.size(), sc.stationCount(), r.changes.size());
    for (std::size_t k = 0; k < r.swaps.size(); k += std::max<std::size_t>(1, r.swaps.size() / 8)) std::printf(" %.0fs:%.4f", r.swaps[k].t, r.swaps[k].change_threshold);
    std::printf("\n");
    for (const auto& c : r.changes) std::printf("   change t=%.1f residual=%.4f threshold=%.4f retired=%zu\n", c.t - t0, c.residual, c.threshold, c.retired);
    {
      const auto pr = sc.recentProbes();
      int n = 0, sup = 0, strikes = 0, half = 0; double worst = 0;
      for (const auto& p : pr) {
        ++n; if (!p.supported) continue; ++sup;
        const double q = p.error / p.threshold; worst = std::max(worst, q); half += q > 0.5; strikes += p.strike;
      }
      std::printf("   probes %d, supported %d, strikes %d, over half %d, worst ratio %.2f\n", n, sup, strikes, half, worst);
      for (const auto& p : pr) if (p.error > 0.6 * p.threshold) {
        // The pause as a station, and its pairing error against the simulator's truth.
        double pair_err = NAN, em_err = NAN, dur = NAN; Eigen::Vector3d pos = p.position;
        for (const auto& l : r.collected) if (std::abs(l.t - p.t) < 1e-9) {
          const Posed truth = rec.tracker_from_reference * l.station.true_pose * rec.marker_from_sensor;
          // em_truth nearest in time
          std::size_t k = 0; while (k + 1 < rec.em_truth.samples.size() && rec.em_truth.samples[k].t < p.t) ++k;
          pair_err = (truth.position - rec.em_truth.samples[k].pose.position).norm();
          em_err = (l.station.measured.position - rec.em.samples[std::min(k, rec.em.samples.size()-1)].pose.position).norm();
        }
        std::printf("     t=%.1f e=%.4f thr=%.4f near/spacing=%.2f (spacing %.3f) pos=(%.2f %.2f %.2f) pair_err=%.4f em_vs_last=%.4f %s%s\n", p.t - t0, p.error, p.threshold, p.nearest / p.spacing, p.spacing, pos.x(), pos.y(), pos.z(), pair_err, em_err, p.supported ? "" : "unsupported ", p.strike ? "STRIKE" : "");
      }
    }
    double last = 0; for (auto& w : r.windows) last = w.corrected;
    std::printf("   last window corrected %.4f ft\n", last);
    std::fflush(stdout);
  }
}
