// emtc_simulate: write calibration and validation tables of a simulated tracker in a named scene.
#include <iostream>
#include <random>
#include <sstream>

#include "cli.hpp"
#include "emtc/io/table_csv.hpp"
#include "emtc/sim/scenarios.hpp"

namespace {

const char* const kUsage =
    "usage: emtc_simulate SCENARIO [-o DIR] [--seed N] [--stations N]\n"
    "  SCENARIO       cave | aurora | random-orientation | dense | random (a random scene drawn from\n"
    "                 --seed: include/emtc/sim/random_scene.hpp)\n"
    "  -o DIR         where to write SCENARIO_calibration.csv and SCENARIO_validation.csv (default .)\n"
    "  --seed N       random seed for placement, noise and random stations (default 1)\n"
    "  --stations N   number of calibration stations of the dense scenario (default 1000)\n";

int simulateMain(int argc, char** argv) {
  using namespace emtc;
  cli::Parser args(kUsage);
  for (const char* o : {"-o,--output-dir", "--seed", "--stations"}) args.option(o);
  if (!args.parse(argc, argv)) return 0;
  std::string scenario, dir = ".";
  unsigned seed = 1;
  int stations = 1000;
  if (args.given("--output-dir")) dir = args.value("--output-dir");
  if (args.given("--seed")) seed = unsigned(cli::parseInt("--seed", args.value("--seed")));
  if (args.given("--stations")) stations = cli::parseInt("--stations", args.value("--stations"));
  const auto& positionals = args.positionals(1);
  if (!positionals.empty()) scenario = positionals[0];
  if (scenario.empty()) throw cli::UsageError("no scenario given (cave, aurora, random-orientation, dense, random)");
  const sim::Scenario sc = sim::makeScenario(scenario, seed, stations);
  // Calibration and validation draw placement and noise from their own streams of the seed.
  std::mt19937 cal_rng(seed * 2 + 1), val_rng(seed * 2 + 2);
  const std::string cal_path = dir + "/" + scenario + "_calibration.csv";
  const std::string val_path = dir + "/" + scenario + "_validation.csv";
  const CalibrationTabled cal = sim::recordTable(sc, sc.calibration, cal_rng, true, cal_path);
  const CalibrationTabled val = sim::recordTable(sc, sc.validation, val_rng, true, val_path);
  std::ostringstream note;
  note << "simulated by: emtc_simulate " << scenario << " --seed " << seed;
  if (scenario == "dense") note << " --stations " << stations;
  note << "\n" << sc.description << "\nlengths in " << toString(sc.unit)
       << (sc.paper_angles ? ", angles in degrees (seed convention)" : ", orientation as quaternions (R in the tracker frame)");
  io::writeCalibrationTable(cal_path, cal, note.str() + "\ncalibration table: " + std::to_string(cal.size()) + " of " +
                                               std::to_string(sc.calibration.size()) + " stations within the workable range");
  io::writeCalibrationTable(val_path, val, note.str() + "\nvalidation table: " + std::to_string(val.size()) + " points");
  std::cout << "emtc_simulate: " << scenario << ": wrote " << cal_path << " (" << cal.size() << " of "
            << sc.calibration.size() << " stations within the workable range) and " << val_path << " ("
            << val.size() << " points); lengths in " << toString(sc.unit) << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return emtc::cli::run("emtc_simulate", [&] { return simulateMain(argc, argv); });
}
