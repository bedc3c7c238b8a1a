// emtc_selection_benchmark: how well --model auto chooses on random scenes nobody tuned it to
// (sim/random_scene.hpp). For each scene: every candidate of --model auto fitted to the
// calibration table and scored on the validation table (the oracle's view), --model auto itself
// (which sees only the calibration table), and the seed's order-3 polynomial.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "cli.hpp"
#include "emtc/fitting.hpp"
#include "emtc/io/atomic_file.hpp"
#include "emtc/sim/random_scene.hpp"

namespace {

const char* const kUsage =
    "usage: emtc_selection_benchmark [--seeds A-B] [--csv PATH] [--candidates-csv PATH] [--no-ensemble]\n"
    "  --seeds A-B            random scenes A..B inclusive (default 0-49: the development half;\n"
    "                         50-99 is the held-out half)\n"
    "  --csv PATH             one row per scene (default: none)\n"
    "  --candidates-csv PATH  one row per scene and candidate: its validation mean |dd|\n"
    "  --no-ensemble          --model auto without its stacked ensemble candidate\n"
    "  Validation error: mean |dd| of the corrected validation positions (out-of-volume clamp,\n"
    "  as the node). regret = auto / the best candidate's; improvement = 1 - auto / order 3.\n";

struct SceneResult {
  unsigned seed = 0;
  std::string layout;
  std::size_t stations = 0;
  double uncorrected = 0, order3 = 0, automatic = 0, best = 0, fit_s = 0, correct_ns = 0;
  std::string chosen, best_label;
  emtc::UncertaintyCoverage gp;  ///< the Gaussian-process candidate's uncertainty on the validation table
};

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::sort(v.begin(), v.end());
  const double at = q * double(v.size() - 1);
  const std::size_t lo = std::size_t(std::floor(at)), hi = std::min(v.size() - 1, lo + 1);
  return v[lo] + (at - double(lo)) * (v[hi] - v[lo]);
}

double validationMean(const emtc::Calibrationd& cal, const emtc::CalibrationTabled& val) {
  double sum = 0;
  for (const auto& s : val.stations) sum += (cal.correct(s.measured, emtc::OutOfVolume::Clamp).pose.position - s.true_pose.position).norm();
  return sum / double(val.size());
}

int benchmarkMain(int argc, char** argv) {
  using namespace emtc;
  cli::Parser args(kUsage);
  for (const char* o : {"--seeds", "--csv", "--candidates-csv"}) args.option(o);
  args.flag("--no-ensemble");
  if (!args.parse(argc, argv)) return 0;
  const bool ensemble = !args.given("--no-ensemble");
  int first = 0, last = 49;
  if (args.given("--seeds")) {
    const std::string s = args.value("--seeds");
    const auto dash = s.find('-');
    first = cli::parseInt("--seeds", s.substr(0, dash));
    last = dash == std::string::npos ? first : cli::parseInt("--seeds", s.substr(dash + 1));
    if (first < 0 || last < first) throw cli::UsageError("--seeds must be A-B with 0 <= A <= B");
  }
  std::ostringstream candidates_csv;
  candidates_csv << "seed,candidate,cv_score,validation_mean_d\n";
  std::vector<SceneResult> results;
  using Clock = std::chrono::steady_clock;
  for (int seed = first; seed <= last; ++seed) {
    const sim::Scenario sc = sim::randomScene(unsigned(seed));
    std::mt19937 cal_rng(unsigned(seed) * 2 + 1), val_rng(unsigned(seed) * 2 + 2);
    const CalibrationTabled cal = sim::recordTable(sc, sc.calibration, cal_rng, true, sc.name + "_calibration");
    const CalibrationTabled val = sim::recordTable(sc, sc.validation, val_rng, true, sc.name + "_validation");
    SceneResult r;
    r.seed = unsigned(seed);
    r.layout = sc.description.substr(sc.description.find("; ") + 2);
    r.layout = r.layout.substr(0, r.layout.find(':'));
    r.stations = cal.size();
    double sum = 0;
    for (const auto& s : val.stations) sum += (s.measured.position - s.true_pose.position).norm();
    r.uncorrected = sum / double(val.size());
    FitOptions options;
    SelectionOptions sel;
    sel.ensemble = ensemble;
    PolynomialSpec order3;
    order3.order = 3;
    r.order3 = validationMean(fitModel(cal, order3, options).calibration, val);
    const std::vector<ModelSpec> candidates = candidatesFor(cal, FitRequest{}, sel);
    const auto t0 = Clock::now();
    std::vector<std::optional<Calibrationd>> fitted;
    const FitResult<double> chosen = fitSelected(cal, candidates, options, sel, &fitted);
    r.fit_s = std::chrono::duration<double>(Clock::now() - t0).count();
    r.automatic = validationMean(chosen.calibration, val);
    r.chosen = chosen.report.chosen >= 0 ? chosen.report.candidates[std::size_t(chosen.report.chosen)].label : "?";
    {
      std::vector<Posed> out(val.size());
      const auto c0 = Clock::now();
      int reps = 0;
      do {
        for (std::size_t i = 0; i < val.size(); ++i) out[i] = chosen.calibration.correct(val.stations[i].measured, OutOfVolume::Clamp).pose;
        ++reps;
      } while (Clock::now() - c0 < std::chrono::milliseconds(5));
      r.correct_ns = std::chrono::duration<double, std::nano>(Clock::now() - c0).count() / double(reps * val.size());
    }
    // The oracle: every candidate fitted to the whole table, scored on the validation table.
    std::vector<double> v(candidates.size(), std::numeric_limits<double>::quiet_NaN());
    std::vector<UncertaintyCoverage> coverage(candidates.size());
    parallelFor(candidates.size(), [&](std::size_t i) {
      if (!fitted[i]) return;
      v[i] = validationMean(*fitted[i], val);
      coverage[i] = uncertaintyCoverage(*fitted[i], val, OutOfVolume::Clamp);
    });
    for (const auto& c : coverage)
      if (c.points > 0) r.gp = c;
    r.best = std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < candidates.size(); ++i) {
      const double cv = i < chosen.report.candidates.size() ? chosen.report.candidates[i].cv_mean_d : std::nan("");
      candidates_csv << seed << ",\"" << label(candidates[i]) << "\"," << cv << "," << v[i] << "\n";
      if (std::isfinite(v[i]) && v[i] < r.best) {
        r.best = v[i];
        r.best_label = label(candidates[i]);
      }
    }
    // auto's own choice may be a candidate it compiled or combined: never worse than itself.
    r.best = std::min(r.best, r.automatic);
    std::cout << std::setw(3) << seed << " " << std::setw(6) << r.layout << " " << std::setw(5) << r.stations
              << " stations  uncorrected " << std::setprecision(4) << r.uncorrected << "  order3 " << r.order3 << "  auto "
              << r.automatic << " (" << r.chosen << ")  best " << r.best << " (" << r.best_label << ")  regret "
              << r.automatic / r.best << "  fit " << std::setprecision(3) << r.fit_s << " s\n"
              << std::flush;
    results.push_back(r);
  }
  std::vector<double> regret, improvement;
  int better = 0;
  for (const auto& r : results) {
    regret.push_back(r.automatic / r.best);
    improvement.push_back(1 - r.automatic / r.order3);
    if (r.automatic < r.order3) ++better;
  }
  double n1 = 0, n2 = 0, r1 = 0, r2 = 0, np = 0;
  for (const auto& r : results) {
    np += double(r.gp.points);
    n1 += r.gp.position_1sigma * double(r.gp.points);
    n2 += r.gp.position_2sigma * double(r.gp.points);
    r1 += r.gp.rotation_1sigma * double(r.gp.points);
    r2 += r.gp.rotation_2sigma * double(r.gp.points);
  }
  std::cout << "\nGaussian process on the validation points of all scenes (" << np << "): per-axis position errors within 1 / 2 sigma "
            << std::setprecision(3) << 100 * n1 / np << "% / " << 100 * n2 / np << "%, rotation " << 100 * r1 / np << "% / " << 100 * r2 / np
            << "% (calibrated: 68.3% / 95.4%)";
  std::cout << "\nscenes " << first << "-" << last << " (" << results.size() << "): regret median " << std::setprecision(4)
            << quantile(regret, 0.5) << ", 90th percentile " << quantile(regret, 0.9) << ", max " << quantile(regret, 1)
            << "; auto better than order 3 in " << better << " of " << results.size() << " scenes ("
            << 100.0 * better / double(results.size()) << "%), median improvement " << 100 * quantile(improvement, 0.5)
            << "%, 10th percentile " << 100 * quantile(improvement, 0.1) << "%\n";
  if (args.given("--csv")) {
    std::ostringstream csv;
    csv << "seed,layout,stations,uncorrected,order3,auto,auto_model,best,best_model,regret,improvement,fit_s,correct_ns,"
           "gp_points,gp_position_1sigma,gp_position_2sigma,gp_rotation_1sigma,gp_rotation_2sigma\n";
    csv << std::setprecision(6);
    for (const auto& r : results) {
      csv << r.seed << "," << r.layout << "," << r.stations << "," << r.uncorrected << "," << r.order3 << "," << r.automatic
          << ",\"" << r.chosen << "\"," << r.best << ",\"" << r.best_label << "\"," << r.automatic / r.best << ","
          << 1 - r.automatic / r.order3 << "," << r.fit_s << "," << r.correct_ns << "," << r.gp.points << "," << r.gp.position_1sigma << ","
          << r.gp.position_2sigma << "," << r.gp.rotation_1sigma << "," << r.gp.rotation_2sigma << "\n";
    }
    io::writeFileAtomically(args.value("--csv"), csv.str());
  }
  if (args.given("--candidates-csv")) io::writeFileAtomically(args.value("--candidates-csv"), candidates_csv.str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return emtc::cli::run("emtc_selection_benchmark", [&] { return benchmarkMain(argc, argv); });
}
