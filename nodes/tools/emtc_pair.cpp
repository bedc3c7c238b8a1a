// emtc_pair: two timestamped pose streams (the EM sensor, a reference tracker's marker) to a
// calibration table for `emtc_fit --register hand-eye` (or `--register rigid` where the marker's
// orientation was held): clock offset, still samples, outliers, one averaged station per voxel (include/emtc/reference/pairing.hpp).
#include <iostream>
#include <sstream>

#include "cli.hpp"
#include "emtc/io/table_csv.hpp"
#include "emtc/reference/pairing.hpp"
#ifdef EMTC_WITH_ROSBAG
#include "emtc/ros/bag_streams.h"
#endif

namespace {

const char* const kUsage =
    "usage: emtc_pair EM.csv REF.csv -o TABLE.csv [options]\n"
    "       emtc_pair --bag BAG --tracker-frame T --sensor-frame S --reference-frame R --marker-frame M\n"
    "                 -o TABLE.csv [options]\n"
    "  EM.csv, REF.csv  streams with header columns t,x,y,z,qw,qx,qy,qz (t in seconds, any origin;\n"
    "                   other columns ignored; '#' comments): the EM sensor in the tracker frame, the\n"
    "                   reference marker (tool flange) in the reference frame, same length unit\n"
    "  --bag BAG        both streams from a rosbag's /tf and /tf_static (the catkin build: rosrun emtc\n"
    "                   emtc_pair): S in T (the EM sensor in the tracker frame) and M in R (the marker\n"
    "                   in the reference frame), at the stamps of their /tf transforms, composed\n"
    "                   through any frames between; read in metres, written in --length-unit\n"
    "  -o TABLE.csv     the table (true: the marker's pose; measured: the EM reading), written\n"
    "                   atomically; fit it with emtc_fit --register hand-eye (--register rigid where\n"
    "                   the marker's orientation was held, as a robot holding the tool's: said so)\n"
    "  --time-offset auto|S  seconds added to the reference stamps to put them on the EM clock\n"
    "                   (default auto: estimated over every offset that leaves 10 s in common)\n"
    "  --max-gap S      never interpolate the reference across a longer gap (default 0.05)\n"
    "  --length-unit U  the streams' length unit (m, mm, cm, ft, in; default m; with --bag the table's,\n"
    "                   the bag being in metres): the defaults below are in metres and converted to it\n"
    "  --still-speed V  length unit / s both streams stay below to count as still (default 0.01 m/s)\n"
    "  --still-rate W   deg / s (default 3)\n"
    "  --still-window S the speeds are averaged over this window (default 0.2)\n"
    "  --voxel L        at most one station per voxel of this size, length unit (default 0.02 m; 0: off)\n"
    "  --keep longest|recent  which still segment a voxel keeps (default longest)\n"
    "  --em-tool NAME, --ref-tool NAME  the tool (column 'tool' or 'id') of a multi-tool recording\n"
    "  --json           the report as one JSON object on standard output\n";

std::string jsonNumber(double v) { return std::isfinite(v) ? emtc::io::formatExact(v) : "null"; }

int pairMain(int argc, char** argv) {
  using namespace emtc;
  cli::Parser args(kUsage);
  for (const char* o : {"-o,--output", "--time-offset", "--max-gap", "--still-speed", "--still-rate", "--still-window", "--voxel",
                        "--keep", "--em-tool", "--ref-tool", "--length-unit", "--bag", "--tracker-frame", "--sensor-frame",
                        "--reference-frame", "--marker-frame"})
    args.option(o);
  args.flag("--json");
  if (!args.parse(argc, argv)) return 0;
  const bool from_bag = args.given("--bag");
  std::vector<std::string> files = args.positionals(from_bag ? 0 : 2);
  if (!from_bag && files.size() != 2) throw cli::UsageError("need the EM stream and the reference stream (EM.csv REF.csv), or --bag BAG");
  if (from_bag && !files.empty()) throw cli::UsageError("--bag reads both streams from the bag; no stream files as well");
  if (!args.given("--output")) throw cli::UsageError("no output table given (-o TABLE.csv)");
  std::string frame[4];
  if (from_bag) {
    const char* names[4] = {"--tracker-frame", "--sensor-frame", "--reference-frame", "--marker-frame"};
    for (int k = 0; k < 4; ++k) {
      if (!args.given(names[k]) || args.value(names[k]).empty()) throw cli::UsageError(std::string("--bag needs ") + names[k]);
      frame[k] = args.value(names[k]);
    }
    if (args.given("--em-tool") || args.given("--ref-tool")) throw cli::UsageError("--em-tool/--ref-tool pick a CSV's tool; in a bag, name the frames");
#ifndef EMTC_WITH_ROSBAG
    throw cli::UsageError("this emtc_pair was built without rosbag (plain CMake); use the catkin build's: rosrun emtc emtc_pair --bag ...");
#endif
  }
  const std::string out_path = args.value("--output");
  PairingOptions o;
  const LengthUnit unit = args.given("--length-unit") ? cli::parseLengthUnitOption("--length-unit", args.value("--length-unit")) : LengthUnit::Metre;
  o.still_speed /= metresPer(unit);  // the defaults are metres
  o.voxel /= metresPer(unit);
  auto positive = [&](const char* name, double* v) {
    if (!args.given(name)) return;
    *v = cli::parseDouble(name, args.value(name));
    if (!(*v > 0)) throw cli::UsageError(std::string(name) + " must be positive");
  };
  if (args.given("--time-offset") && args.value("--time-offset") != "auto") o.time_offset = cli::parseDouble("--time-offset", args.value("--time-offset"));
  positive("--max-gap", &o.max_gap);
  positive("--still-speed", &o.still_speed);
  positive("--still-rate", &o.still_rate);
  positive("--still-window", &o.still_window);
  if (args.given("--voxel")) {
    o.voxel = cli::parseDouble("--voxel", args.value("--voxel"));
    if (o.voxel < 0) throw cli::UsageError("--voxel must be 0 (off) or positive");
  }
  if (args.given("--keep")) {
    const std::string k = args.value("--keep");
    if (k != "longest" && k != "recent") throw cli::UsageError("--keep: '" + k + "' (longest, recent)");
    o.keep_recent = k == "recent";
  }
  PoseStream em, ref;
  if (from_bag) {
#ifdef EMTC_WITH_ROSBAG
    std::vector<PoseStream> s = readBagStreams(args.value("--bag"), {{frame[0], frame[1]}, {frame[2], frame[3]}});
    for (PoseStream& x : s) {
      for (StampedPose& p : x.samples) p.pose.position /= metresPer(unit);  // ROS metres to the table's unit
    }
    em = std::move(s[0]);
    ref = std::move(s[1]);
    files = {args.value("--bag") + ":" + frame[1] + "@" + frame[0], args.value("--bag") + ":" + frame[3] + "@" + frame[2]};
#endif
  } else {
    em = readPoseStream(files[0], args.given("--em-tool") ? args.value("--em-tool") : "");
    ref = readPoseStream(files[1], args.given("--ref-tool") ? args.value("--ref-tool") : "");
  }
  PairingReport r;
  const CalibrationTabled table = pairStreams(em, ref, o, &r, out_path);
  // A held orientation (a robot keeping the tool's) gives no hand-eye X; a rigid registration
  // takes the lever arm into its translation.
  const bool held = distinctMarkerOrientations(table) == 1;
  const std::string fit_with = held ? "emtc_fit --register rigid (the marker's orientation was held)" : "emtc_fit --register hand-eye";
  std::ostringstream note;
  note << "paired by: emtc_pair " << files[0] << " " << files[1] << "\nlengths in " << toString(unit) << "\n"
       << "true: the marker in the reference frame (" << files[1] << "); measured: the EM sensor in the tracker frame (" << files[0]
       << ")\ntime offset " << io::formatExact(r.time_offset_s) << " s added to the reference stamps ("
       << (r.offset_estimated ? "estimated" : "given") << "); fit with " << fit_with;
  io::writeCalibrationTable(out_path, table, note.str());
  const Eigen::Vector3d size = r.volume.sizes();
  if (args.given("--json")) {
    std::cout << "{\"time_offset_s\": " << jsonNumber(r.time_offset_s) << ", \"time_offset_estimated\": " << (r.offset_estimated ? "true" : "false")
              << ", \"correlation\": " << jsonNumber(r.offset_estimated ? r.alignment.correlation : std::nan(""))
              << ", \"signal\": " << (r.offset_estimated ? std::string("\"") + toString(r.alignment.signal) + "\"" : std::string("null"))
              << ", \"overlap_s\": "
              << jsonNumber(r.overlap_s) << ", \"em_samples\": " << r.em_samples << ", \"reference_samples\": " << r.reference_samples
              << ", \"em_dropouts\": " << r.em_dropouts << ", \"reference_dropouts\": " << r.reference_dropouts << ", \"samples\": "
              << r.samples << ", \"still\": " << r.still << ", \"rejected\": {";
    bool first = true;
    for (const auto& [reason, count] : r.rejected) {
      std::cout << (first ? "" : ", ") << "\"" << reason << "\": " << count;
      first = false;
    }
    std::cout << "}, \"segments\": " << r.segments << ", \"stations\": " << r.stations << ", \"volume\": {\"min\": ["
              << jsonNumber(r.volume.min().x()) << ", " << jsonNumber(r.volume.min().y()) << ", " << jsonNumber(r.volume.min().z())
              << "], \"max\": [" << jsonNumber(r.volume.max().x()) << ", " << jsonNumber(r.volume.max().y()) << ", "
              << jsonNumber(r.volume.max().z()) << "]}, \"orientation_held\": " << (held ? "true" : "false") << ", \"table\": \"" << out_path << "\"}\n";
    return 0;
  }
  std::cout << "emtc_pair: " << files[0] << ": " << r.em_samples << " samples (" << r.em_dropouts << " dropouts); " << files[1] << ": "
            << r.reference_samples << " samples (" << r.reference_dropouts << " dropouts)\n"
            << "time offset " << io::formatFixed(r.time_offset_s, 4) << " s added to the reference stamps ("
            << (r.offset_estimated ? std::string("estimated: ") + toString(r.alignment.signal) + " correlation " + io::formatFixed(r.alignment.correlation, 3)
                                : std::string("given"))
            << "), " << io::formatFixed(r.overlap_s, 1) << " s in common\n"
            << r.samples << " EM samples: " << r.still << " still";
  for (const auto& [reason, count] : r.rejected) std::cout << ", " << count << " " << reason;
  std::cout << "\n" << r.segments << " still segments -> " << r.stations << " stations, one per " << io::formatExact(o.voxel) << " " << toString(unit) << " voxel; volume "
            << io::formatFixed(size.x(), 3) << " x " << io::formatFixed(size.y(), 3) << " x " << io::formatFixed(size.z(), 3) << " "
            << toString(unit) << "\nwrote " << out_path << "; fit it with " << fit_with << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return emtc::cli::run("emtc_pair", [&] { return pairMain(argc, argv); });
}
