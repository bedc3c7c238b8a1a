// emtc_correct_bag: a recorded bag corrected offline as the correction node would have corrected
// it live: every message of IN.bag copied to OUT.bag, /tf (and the given PoseStamped topics)
// rewritten by the same TfCorrector and correctTfMessage the node runs.
#include <geometry_msgs/PoseStamped.h>
#include <rosbag/bag.h>
#include <rosbag/view.h>
#include <tf2_msgs/TFMessage.h>

#include <cstdio>
#include <iostream>
#include <map>
#include <optional>
#include <set>

#include "cli.hpp"
#include "emtc/io/atomic_file.hpp"
#include "emtc/io/calibration_yaml.hpp"
#include "emtc/io/report.hpp"
#include "emtc/ros/bag_streams.h"
#include "emtc/ros/tf_message_correction.h"

namespace {

const char* const kUsage =
    "usage: emtc_correct_bag CAL.yaml IN.bag OUT.bag --tracker-frame T --sensor FRAME[:OUTPUT_FRAME]... [options]\n"
    "  every message of IN.bag is copied to OUT.bag (same topics, record times and connection\n"
    "  headers); the sensor frames' transforms on --tf-topic are corrected as correction_node\n"
    "  corrects them (its parameters: ~tracker_frame, ~sensors, ~out_of_volume, ~poses, ~mappings)\n"
    "  --tracker-frame T     the parent of the sensor transforms\n"
    "  --sensor F[:OUT]      a sensor frame to correct, published as OUT (default: F itself); repeat\n"
    "  --out-of-volume P     clamp | passthrough | extrapolate | drop (default clamp)\n"
    "  --poses IN[:OUT]      a geometry_msgs/PoseStamped topic whose corrected poses are written to\n"
    "                        OUT (default IN_corrected), the input kept; repeat\n"
    "  --mapping OLD:NEW     rename frame OLD of the transforms not corrected (and of --tf-static-topic)\n"
    "                        to NEW; OLD: (empty NEW) deletes them; repeat (tf_remapper_cpp's mappings)\n"
    "  --tf-topic T          default /tf;  --tf-static-topic T  default /tf_static\n"
    "  --reference-frame R --marker-frame M  with a calibration fitted with --register: also the\n"
    "                        error of the first sensor before and after correction, against the\n"
    "                        reference marker M in R (true sensor pose: Y * marker * X), at every\n"
    "                        sensor stamp where the marker is known within --max-gap (default 0.05 s)\n"
    "  --time-offset S       seconds added to the reference stamps to put them on the sensor's clock\n"
    "                        (emtc_pair's estimate; default 0)\n";

std::pair<std::string, std::string> splitPair(const std::string& option, const std::string& v, bool empty_second) {
  const auto colon = v.find(':');
  std::string a = v.substr(0, colon), b = colon == std::string::npos ? "" : v.substr(colon + 1);
  if (a.empty()) throw emtc::cli::UsageError(option + ": '" + v + "' has no frame before ':'");
  if (colon != std::string::npos && b.empty() && !empty_second) throw emtc::cli::UsageError(option + ": '" + v + "' has nothing after ':'");
  return {a, b};
}

int correctBagMain(int argc, char** argv) {
  using namespace emtc;
  cli::Parser args(kUsage);
  for (const char* o : {"--tracker-frame", "--out-of-volume", "--tf-topic", "--tf-static-topic", "--reference-frame", "--marker-frame",
                        "--max-gap", "--time-offset"})
    args.option(o);
  for (const char* o : {"--sensor", "--poses", "--mapping"}) args.repeated(o);
  if (!args.parse(argc, argv)) return 0;
  const auto& files = args.positionals(3);
  if (files.size() != 3) throw cli::UsageError("need CAL.yaml IN.bag OUT.bag");
  const std::string cal_path = files[0], in_path = files[1], out_path = files[2];
  if (in_path == out_path) throw cli::UsageError("OUT.bag is IN.bag; write to another file");
  if (!args.given("--tracker-frame") || args.value("--tracker-frame").empty()) throw cli::UsageError("no --tracker-frame");
  if (args.values("--sensor").empty() && args.values("--poses").empty()) throw cli::UsageError("nothing to correct: give --sensor or --poses");
  OutOfVolume policy = OutOfVolume::Clamp;
  if (args.given("--out-of-volume")) {
    const auto p = parseOutOfVolume(args.value("--out-of-volume"));
    if (!p) throw cli::UsageError("--out-of-volume: '" + args.value("--out-of-volume") + "' (clamp, passthrough, extrapolate, drop)");
    policy = *p;
  }
  const std::string tf_topic = args.given("--tf-topic") ? args.value("--tf-topic") : "/tf";
  const std::string tf_static_topic = args.given("--tf-static-topic") ? args.value("--tf-static-topic") : "/tf_static";
  const bool report = args.given("--reference-frame") || args.given("--marker-frame");
  if (report && !(args.given("--reference-frame") && args.given("--marker-frame"))) {
    throw cli::UsageError("the error report needs both --reference-frame and --marker-frame");
  }
  if (report && args.values("--sensor").empty()) throw cli::UsageError("the error report is of the first --sensor; none given");
  const double max_gap = args.given("--max-gap") ? cli::parseDouble("--max-gap", args.value("--max-gap")) : 0.05;
  const double time_offset = args.given("--time-offset") ? cli::parseDouble("--time-offset", args.value("--time-offset")) : 0.0;

  const auto cal = std::make_shared<const Calibrationd>(io::readCalibration(cal_path));
  if (report && !cal->registration()) {
    throw InputError(cal_path + ": has no registration; the error against a reference needs one (emtc_fit --register hand-eye)");
  }
  // The node's objects: one TfCorrector for tf (other frames republished), one per pose topic.
  TfCorrector::Config config;
  config.tracker_frame = args.value("--tracker-frame");
  config.out_of_volume = policy;
  config.republish_others = true;
  for (const std::string& s : args.values("--sensor")) {
    const auto [frame, output] = splitPair("--sensor", s, false);
    config.sensors.push_back({frame, output, cal});
  }
  std::vector<FrameMappings::Mapping> mapping_list;
  for (const std::string& m : args.values("--mapping")) {
    const auto [from, to] = splitPair("--mapping", m, true);
    mapping_list.push_back({from, to});
  }
  const FrameMappings mappings(mapping_list, "--mapping");
  std::unique_ptr<TfCorrector> tf_corrector;
  if (!config.sensors.empty()) tf_corrector = std::make_unique<TfCorrector>(config);
  struct PoseTopic {
    std::string output;
    std::unique_ptr<TfCorrector> corrector;
  };
  std::map<std::string, PoseTopic> pose_topics;
  for (const std::string& p : args.values("--poses")) {
    auto [input, output] = splitPair("--poses", p, false);
    if (output.empty()) output = input + "_corrected";
    if (output == input) throw cli::UsageError("--poses: '" + p + "': the output is the input topic");
    TfCorrector::Config pc;
    pc.tracker_frame = config.tracker_frame;
    pc.out_of_volume = policy;
    pc.republish_others = false;
    pc.sensors.push_back({input, output, cal});
    pose_topics[input] = {output, std::make_unique<TfCorrector>(std::move(pc))};
  }

  rosbag::Bag in;
  try {
    in.open(in_path, rosbag::bagmode::Read);
  } catch (const rosbag::BagException& e) {
    throw InputError(in_path + ": cannot read as a rosbag: " + e.what());
  }
  rosbag::View view(in);
  {
    std::set<std::string> topics;
    for (const rosbag::ConnectionInfo* c : view.getConnections()) topics.insert(c->topic);
    if (tf_corrector && !topics.count(tf_topic)) throw InputError(in_path + ": no topic " + tf_topic + " (--tf-topic)");
    for (const auto& [topic, _] : pose_topics) {
      if (!topics.count(topic)) throw InputError(in_path + ": no topic " + topic + " (--poses)");
    }
  }
  // The named frames are in the bag, and the reference can be read, before anything is written.
  if (tf_corrector) {
    std::set<std::string> frames;
    for (const rosbag::MessageInstance& m : rosbag::View(in, rosbag::TopicQuery(tf_topic))) {
      const auto msg = m.instantiate<tf2_msgs::TFMessage>();
      if (!msg) throw InputError(in_path + ": " + tf_topic + " holds " + m.getDataType() + ", not tf2_msgs/TFMessage");
      for (const auto& t : msg->transforms) {
        frames.insert(t.header.frame_id);
        frames.insert(t.child_frame_id);
      }
    }
    std::string list;
    for (const std::string& f : frames) list += (list.empty() ? "" : ", ") + f;
    if (!frames.count(config.tracker_frame)) throw InputError(in_path + ": --tracker-frame '" + config.tracker_frame + "' is not in " + tf_topic + " (frames: " + list + ")");
    for (const SensorFrame& sf : config.sensors) {
      if (!frames.count(sf.frame)) throw InputError(in_path + ": --sensor frame '" + sf.frame + "' is not in " + tf_topic + " (frames: " + list + ")");
    }
  }
  std::optional<PoseStream> marker;
  if (report) marker = readBagStreams(in_path, {{args.value("--reference-frame"), args.value("--marker-frame")}}, tf_topic, tf_static_topic).front();
  // For the error report: the first sensor's raw and corrected poses at its stamps.
  struct Sample {
    double t;
    Posed raw, corrected;
  };
  std::vector<Sample> samples;
  const std::string report_frame = config.sensors.empty() ? "" : config.sensors.front().frame;
  std::map<TfCorrector::Outcome, long> outcomes;
  long messages = 0, static_mapped = 0;
  // Written under a temporary name and renamed: an interrupted run leaves no half bag at out_path.
  const std::string out_target = io::replaceablePath(out_path);
  const std::string tmp = io::temporaryPathFor(out_target);
  try {
    rosbag::Bag out(tmp, rosbag::bagmode::Write);
    for (const rosbag::MessageInstance& m : view) {
      ++messages;
      const std::string& topic = m.getTopic();
      if (tf_corrector && topic == tf_topic) {
        const auto msg = m.instantiate<tf2_msgs::TFMessage>();
        if (!msg) throw InputError(in_path + ": " + topic + " holds " + m.getDataType() + ", not tf2_msgs/TFMessage");
        const auto corrected = correctTfMessage(*tf_corrector, mappings, msg, [&](const geometry_msgs::TransformStamped& t, const TfCorrector::Result& r) {
          ++outcomes[r.outcome];
          if (report && r.outcome == TfCorrector::Outcome::Corrected && r.sensor == 0) {
            samples.push_back({t.header.stamp.toSec(), poseFromMsg(t.transform), r.pose});
          }
        });
        if (!corrected->transforms.empty()) out.write(topic, m.getTime(), *corrected, m.getConnectionHeader());
        continue;
      }
      if (topic == tf_static_topic && !mappings.empty()) {
        // Mapped message by message (the node republishes the union it has seen, latched).
        const auto msg = m.instantiate<tf2_msgs::TFMessage>();
        if (!msg) throw InputError(in_path + ": " + topic + " holds " + m.getDataType() + ", not tf2_msgs/TFMessage");
        tf2_msgs::TFMessage mapped;
        for (const auto& t : msg->transforms) {
          const FrameMappings::Mapped x = mappings.apply(t.header.frame_id, t.child_frame_id);
          if (x.action == FrameMappings::Action::Deleted) continue;
          mapped.transforms.push_back(t);
          if (x.action == FrameMappings::Action::Renamed) {
            mapped.transforms.back().header.frame_id.assign(x.parent.data(), x.parent.size());
            mapped.transforms.back().child_frame_id.assign(x.child.data(), x.child.size());
            ++static_mapped;
          }
        }
        if (!mapped.transforms.empty()) out.write(topic, m.getTime(), mapped, m.getConnectionHeader());
        continue;
      }
      out.write(topic, m.getTime(), m, m.getConnectionHeader());
      const auto pt = pose_topics.find(topic);
      if (pt != pose_topics.end()) {
        const auto msg = m.instantiate<geometry_msgs::PoseStamped>();
        if (!msg) throw InputError(in_path + ": " + topic + " holds " + m.getDataType() + ", not geometry_msgs/PoseStamped");
        TfCorrector& c = *pt->second.corrector;
        // As the node: an empty frame_id means the tracker frame.
        const std::string& parent = msg->header.frame_id.empty() ? c.config().tracker_frame : msg->header.frame_id;
        const TfCorrector::Result r = c.process(parent, topic, stampNs(msg->header.stamp), poseFromMsg(msg->pose));
        ++outcomes[r.outcome];
        if (r.outcome != TfCorrector::Outcome::Corrected) continue;
        geometry_msgs::PoseStamped cp;
        cp.header = msg->header;
        poseToMsg(r.pose, &cp.pose.position, &cp.pose.orientation);
        out.write(pt->second.output, m.getTime(), cp);
      }
    }
    out.close();
  } catch (const rosbag::BagException& e) {
    io::removeTemporary(tmp);
    throw InputError(std::string("rosbag: ") + e.what());
  } catch (...) {
    io::removeTemporary(tmp);
    throw;
  }
  io::commitTemporary(tmp, out_target, out_path);

  long corrected = outcomes[TfCorrector::Outcome::Corrected];
  std::cout << "emtc_correct_bag: " << in_path << ": " << messages << " messages copied to " << out_path << "; sensor transforms: "
            << corrected << " corrected";
  const std::pair<TfCorrector::Outcome, const char*> reasons[] = {{TfCorrector::Outcome::DroppedInvalid, "dropped (NaN or non-unit quaternion)"},
                                                                  {TfCorrector::Outcome::DroppedStale, "dropped (stamp not newer)"},
                                                                  {TfCorrector::Outcome::DroppedFuture, "dropped (stamp in the future)"},
                                                                  {TfCorrector::Outcome::WrongParent, "dropped (parent not the tracker frame)"},
                                                                  {TfCorrector::Outcome::DroppedOutOfVolume, "dropped (out of volume)"}};
  for (const auto& [o, what] : reasons) std::cout << ", " << outcomes[o] << " " << what;
  long out_of_volume = 0;
  if (tf_corrector) {
    for (const SensorCounters& c : tf_corrector->counters()) out_of_volume += c.out_of_volume;
  }
  for (const auto& [_, p] : pose_topics) out_of_volume += p.corrector->counters()[0].out_of_volume;
  std::cout << "; " << out_of_volume << " outside the calibrated volume (" << toString(policy) << ")";
  if (static_mapped) std::cout << "; " << static_mapped << " static transforms renamed";
  std::cout << "\n";

  if (report) {
    const std::string r_frame = args.value("--reference-frame"), m_frame = args.value("--marker-frame");
    const Registrationd& reg = *cal->registration();
    const double to_cal = 1.0 / metresPer(cal->lengthUnit());
    CalibrationTabled table;
    table.length_unit = cal->lengthUnit();
    table.orientation = OrientationColumns::Quaternion;
    std::vector<Posed> after;
    for (const Sample& s : samples) {
      auto a = marker->at(s.t - time_offset, max_gap);
      if (!a) continue;
      a->position *= to_cal;
      Stationd st;
      st.true_pose = reg.toTracker(*a);
      st.measured = s.raw;
      st.measured.position *= to_cal;
      table.stations.push_back(st);
      Posed c = s.corrected;
      c.position *= to_cal;
      after.push_back(c);
    }
    if (table.stations.empty()) {
      throw InputError(in_path + ": no stamp of '" + report_frame + "' has '" + m_frame + "' within " + io::formatExact(max_gap) +
                       " s (--time-offset " + io::formatExact(time_offset) + ")");
    }
    std::cout << "error of '" << report_frame << "' against '" << m_frame << "' in '" << r_frame << "' (registered "
              << (reg.type == RegistrationType::HandEye ? "hand-eye" : "rigidly") << "), " << table.size() << " of " << samples.size()
              << " corrected samples with the marker within " << io::formatExact(max_gap) << " s:\n";
    io::printBeforeAfter(std::cout, uncorrectedStatistics(table), tableStatistics(table, after), table.length_unit);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return emtc::cli::run("emtc_correct_bag", [&] { return correctBagMain(argc, argv); });
}
