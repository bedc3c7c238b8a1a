// emtc_simulate: write calibration and validation tables of a simulated tracker in a named scene.
#include <iostream>
#include <random>
#include <sstream>

#include "cli.hpp"
#include "emtc/io/atomic_file.hpp"
#include "emtc/io/table_csv.hpp"
#include "emtc/sim/reference_streams.hpp"
#include "emtc/sim/scenarios.hpp"
#ifdef EMTC_WITH_ROSBAG
#include "emtc/ros/bag_streams.h"
#endif

namespace {

const char* const kUsage =
    "usage: emtc_simulate SCENARIO [-o DIR] [--seed N] [--stations N] [--reference optical|robot|scara [--places N] [--bag]]\n"
    "  SCENARIO       cave | aurora | random-orientation | dense | random (a random scene drawn from\n"
    "                 --seed: include/emtc/sim/random_scene.hpp)\n"
    "  -o DIR         where to write SCENARIO_calibration.csv and SCENARIO_validation.csv (default .)\n"
    "  --seed N       random seed for placement, noise and random stations (default 1)\n"
    "  --stations N   number of calibration stations of the dense scenario (default 1000)\n"
    "  --reference optical  instead of tables: a hand-held recording against an optical tracker\n"
    "                 (include/emtc/sim/reference_streams.hpp): SCENARIO_em.csv (EM, 240 Hz, the\n"
    "                 scene's distortion), SCENARIO_ref.csv (marker in the camera frame, 120 Hz,\n"
    "                 0.2 mm noise, dropouts, another clock), SCENARIO_reference_validation.csv\n"
    "                 (marker poses as truth) and SCENARIO_reference_truth.yaml (Y, X, offset)\n"
    "  --reference robot    the same files from a robot that holds the tool's orientation while it\n"
    "                 stops at random places (the reference its flange pose in its base frame; the\n"
    "                 validation at that orientation): pair it, then emtc_fit --register rigid\n"
    "  --reference scara    the same from a robot that turns the tool about one axis only (the room's z,\n"
    "                 within +-90 degrees at each stop, the validation too): emtc_fit --register hand-eye,\n"
    "                 which cannot tell the lever arm along that axis and does not need it\n"
    "  --places N     pauses of the recording (default 120, about 8 minutes)\n"
    "  --bag          also SCENARIO_reference.bag (the catkin build: rosrun emtc emtc_simulate): both\n"
    "                 streams on /tf in metres, 'sensor_1' in 'tracker' and 'marker_1' in 'optical',\n"
    "                 stamped on one ROS clock, the reference 35 ms late (a driver's latency: the\n"
    "                 truth file's time_offset_s is then -0.035)\n";

int simulateMain(int argc, char** argv) {
  using namespace emtc;
  cli::Parser args(kUsage);
  for (const char* o : {"-o,--output-dir", "--seed", "--stations", "--reference", "--places"}) args.option(o);
  args.flag("--bag");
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
  if (args.given("--reference")) {
    const std::string kind = args.value("--reference");
    if (kind != "optical" && kind != "robot" && kind != "scara") throw cli::UsageError("--reference: '" + kind + "' (optical, robot, scara)");
    const bool robot = kind == "robot" || kind == "scara";
    const std::string registration = kind == "robot" ? "rigid" : "hand-eye";  // what to fit the pairs with
    sim::ReferenceRecordingOptions ro;
    if (robot) {
      // A robot's joint encoders: no dropouts, the flange at 0.02 mm; its orientation held at one
      // tilt (a grid of stops at one tool orientation, the usual robot calibration).
      ro.held_orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()));
      ro.dropout_every_s = 1e12;
      ro.reference_noise_m = 0.00002;
      ro.reference_noise_deg = 0.005;
      ro.reference_rate = 250;
      if (kind == "scara") ro.turn_axis = Eigen::Vector3d::UnitZ();  // the tool turned about one axis at each stop
    }
    if (args.given("--places")) ro.places = cli::parseInt("--places", args.value("--places"));
    if (ro.places < 3) throw cli::UsageError("--places must be at least 3");
    const bool bag = args.given("--bag");
#ifndef EMTC_WITH_ROSBAG
    if (bag) throw cli::UsageError("this emtc_simulate was built without rosbag (plain CMake); use the catkin build's: rosrun emtc emtc_simulate ... --bag");
#endif
    if (bag) ro.time_offset = -0.035;  // one ROS clock; the optical driver stamps 35 ms late
    std::mt19937 rng(seed * 2 + 3);
    sim::ReferenceRecording rec = sim::recordReferenceStreams(sc, ro, rng);
    const std::string base = dir + "/" + scenario;
    std::ostringstream note;
    note << "simulated by: emtc_simulate " << scenario << " --seed " << seed << " --reference " << kind << " --places " << ro.places
         << "\nlengths in " << toString(sc.unit);
    writePoseStream(base + "_em.csv", rec.em, note.str() + "\nthe EM sensor in the tracker frame, " + io::formatExact(ro.em_rate) + " Hz");
    writePoseStream(base + "_ref.csv", rec.reference,
                    note.str() + (robot ? "\nthe robot's flange in its base frame, " : "\nthe marker in the reference (camera) frame, ") +
                        io::formatExact(ro.reference_rate) + (robot ? " Hz" : " Hz, with dropouts"));
    rec.validation.source = base + "_reference_validation.csv";
    io::writeCalibrationTable(rec.validation.source, rec.validation,
                              note.str() + "\nvalidation: true = the marker in the reference frame, measured = the EM reading; "
                                           "evaluate a calibration fitted with --register " + registration);
    auto pose = [](const Posed& p) {
      const Eigen::Quaterniond& q = p.orientation;
      return "{translation: [" + io::formatExact(p.position.x()) + ", " + io::formatExact(p.position.y()) + ", " +
             io::formatExact(p.position.z()) + "], rotation: [" + io::formatExact(q.w()) + ", " + io::formatExact(q.x()) + ", " +
             io::formatExact(q.y()) + ", " + io::formatExact(q.z()) + "]}";
    };
    io::writeFileAtomically(base + "_reference_truth.yaml",
                            "# " + note.str().substr(0, note.str().find('\n')) + "\n# what emtc_pair and emtc_fit --register " + registration + " should find\n" +
                                "length_unit: " + std::string(toString(sc.unit)) + "\ntime_offset_s: " + io::formatExact(rec.time_offset) +
                                "  # added to the reference stamps gives the EM clock\ntracker_from_reference: " + pose(rec.tracker_from_reference) +
                                "  # Y\nmarker_from_sensor: " + pose(rec.marker_from_sensor) + "  # X; its translation is the lever arm\n");
#ifdef EMTC_WITH_ROSBAG
    if (bag) {
      // ROS time: seconds since 1970; a recent epoch puts both clocks at plausible stamps.
      const double epoch = 1765800000.0;
      writeBagStreams(base + "_reference.bag", {{"tracker", "sensor_1", &rec.em, metresPer(sc.unit), epoch},
                                                {"optical", "marker_1", &rec.reference, metresPer(sc.unit), epoch}});
      std::cout << "emtc_simulate: " << scenario << ": wrote " << base << "_reference.bag (/tf: sensor_1 in tracker, marker_1 in optical, metres)\n";
    }
#endif
    std::cout << "emtc_simulate: " << scenario << ": wrote " << base << "_em.csv (" << rec.em.samples.size() << " samples), " << base
              << "_ref.csv (" << rec.reference.samples.size() << " samples, " << rec.reference.dropouts << " dropped), " << base
              << "_reference_validation.csv (" << rec.validation.size() << " points) and " << base << "_reference_truth.yaml; lengths in "
              << toString(sc.unit) << "\n";
    return 0;
  }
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
