// From two recorded streams to a calibration: the stream reader's errors and dropouts, the clock
// offset of unrelated clocks, still-sample pairing, and the whole chain on a simulated CAVE
// against an oracle that knows X, Y and the offset.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <sstream>

#include "emtc/fitting.hpp"
#include "emtc/reference/pairing.hpp"
#include "emtc/sim/reference_streams.hpp"
#include "emtc/sim/scenarios.hpp"
#include "emtc/sim/self_calibration_replay.hpp"

using namespace emtc;

namespace {

std::string parseError(const std::string& text, const std::string& tool = "") {
  std::istringstream in(text);
  try {
    parsePoseStream(in, "em.csv", tool);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

/// A short CAVE recording (shared by the tests: simulating it takes a second).
const sim::ReferenceRecording& caveRecording() {
  static const sim::ReferenceRecording rec = [] {
    std::mt19937 rng(7);
    sim::ReferenceRecordingOptions o;
    o.places = 70;
    return sim::recordReferenceStreams(sim::makeScenario("cave", 1), o, rng);
  }();
  return rec;
}

/// As emtc_eval measures it: corrected readings against the validation's marker poses carried
/// into the tracker frame by the calibration's own registration (how well the corrected EM
/// tracker agrees with the reference).
double meanError(const Calibrationd& cal, const CalibrationTabled& validation, const Registrationd& reg) {
  double e = 0;
  for (const auto& s : validation.stations) e += (cal.correct(s.measured).position - reg.toTracker(s.true_pose).position).norm();
  return e / double(validation.size());
}

}  // namespace

TEST(PoseStream, ReadsToolsDropoutsAndNegativeWAndNamesTheLineOfAMalformedRow) {
  std::istringstream in(
      "# two tools, one out of view for a row\n"
      "t,tool,x,y,z,qw,qx,qy,qz,error\n"
      "0.00,probe,1,2,3,-1,0,0,0,0.1\n"
      "0.00,ref,9,9,9,1,0,0,0,0.1\n"
      "0.01,probe,-3.697314E28,-3.697314E28,-3.697314E28,-3.697314E28,-3.697314E28,-3.697314E28,-3.697314E28,0\n"
      "0.02,probe,1.5,2,3,0,1,0,0,0.1\n"
      "0.02,probe,1.6,2,3,0,1,0,0,0.1\n"
      "0.015,probe,1.2,2,3,0,0,1,0,0.1\n");
  const PoseStream s = parsePoseStream(in, "ndi.csv", "probe");
  ASSERT_EQ(s.samples.size(), 3u);
  EXPECT_EQ(s.dropouts, 1);
  EXPECT_EQ(s.other_tools, 1);
  EXPECT_EQ(s.reordered, 1);
  EXPECT_EQ(s.duplicates, 1);
  EXPECT_EQ(s.samples[0].pose.orientation.w(), -1);  // kept as recorded: q and -q are one rotation
  EXPECT_DOUBLE_EQ(s.samples[1].t, 0.015);
  EXPECT_EQ(s.samples[2].line, 6);  // the first of the two rows stamped 0.02
  // Interpolation: halfway between two samples, never beyond the ends or across a gap.
  const auto mid = s.at(0.0175, 1.0);
  ASSERT_TRUE(mid);
  EXPECT_NEAR(mid->position.x(), 1.35, 1e-12);
  EXPECT_FALSE(s.at(0.0175, 0.001));
  EXPECT_FALSE(s.at(0.03, 1.0));
  EXPECT_EQ(parseError("t,x,y,z,qw,qx,qy,qz\n0,1,2,3,1,0,0,0\n0.1,1,2,abc,1,0,0,0\n"), "em.csv:3: column 'z': 'abc' is not a number");
  EXPECT_EQ(parseError("t,x,y,z,qw,qx,qy\n0,1,2,3,1,0,0\n"), "em.csv:1: missing column 'qz' (need t,x,y,z,qw,qx,qy,qz)");
  EXPECT_EQ(parseError("t,x,y,z,qw,qx,qy,qz\n0,1,2,3,1,0,0,0\n0.1,1,2\n"), "em.csv:3: expected at least 8 fields, found 3");
  EXPECT_NE(parseError("t,tool,x,y,z,qw,qx,qy,qz\n0,a,1,2,3,1,0,0,0\n0,b,1,2,3,1,0,0,0\n").find("several tools"), std::string::npos);
}

// NDI Track's tool-tracking export: blocks per tool, a tool picked by part of its name, a state
// other than OK and the -3.697314E28 marker as dropouts, tabs or commas.
TEST(PoseStream, ReadsNdiTrackExportsByToolNameWithMissingValuesAsDropouts) {
  const std::string header =
      "Tools,Port 0x01: Probe  s/n:3E4C880C,Frame,Time [sec],Face,State,Q0,Qx,Qy,Qz,Tx,Ty,Tz,Error,Markers,State,Tx,Ty,Tz,"
      "Port 0x02: EM ref  s/n:3E4C8800,Frame,Time [sec],Face,State,Q0,Qx,Qy,Qz,Tx,Ty,Tz,Error,Markers\n";
  auto row = [](int frame, double t, const char* state1, double x1, const char* q0_2) {
    std::ostringstream r;
    r << "2,Port 0x01: Probe  s/n:3E4C880C," << frame << "," << t << ",1," << state1 << ",0.5,0.5,-0.5,0.5," << x1 << ",-236.3,-1655.2,0.23,1,OK,1,2,3,"
      << "Port 0x02: EM ref  s/n:3E4C8800," << frame << "," << t << ",1,OK," << q0_2 << ",0,0,0,82.5,-64.0,-1575.8,0.26,0\n";
    return r.str();
  };
  const std::string text = header + row(10, 100.00, "OK", -42.1, "1") + row(11, 100.05, "Too Few Markers", -3.697314E28, "1") +
                           row(12, 100.10, "OK", -42.3, "-3.697314E28") + row(13, 100.15, "OK", -42.4, "-1");
  {
    std::istringstream in(text);
    const PoseStream probe = parsePoseStream(in, "track.csv", "3E4C880C");  // by serial number
    ASSERT_EQ(probe.samples.size(), 3u);
    EXPECT_EQ(probe.dropouts, 1);
    EXPECT_DOUBLE_EQ(probe.samples[1].t, 100.10);
    EXPECT_DOUBLE_EQ(probe.samples[2].pose.position.x(), -42.4);
    EXPECT_DOUBLE_EQ(probe.samples[0].pose.orientation.w(), 0.5);
    EXPECT_EQ(probe.samples[2].line, 5);
  }
  {
    std::string tsv = text;
    std::replace(tsv.begin(), tsv.end(), ',', '\t');
    std::istringstream in(tsv);
    const PoseStream ref = parsePoseStream(in, "track.tsv", "EM ref");
    ASSERT_EQ(ref.samples.size(), 3u);  // the missing Q0 is a dropout; w = -1 is valid
    EXPECT_EQ(ref.dropouts, 1);
    EXPECT_DOUBLE_EQ(ref.samples[2].pose.position.y(), -64.0);
  }
  auto error = [&](const std::string& t, const std::string& tool) {
    std::istringstream in(t);
    try {
      parsePoseStream(in, "track.csv", tool);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(error(text, "").find("track.csv: the NDI export holds several tools ('Port 0x01: Probe  s/n:3E4C880C', 'Port 0x02"), std::string::npos);
  EXPECT_NE(error(text, "Polaris").find("no tool matching 'Polaris'"), std::string::npos);
  std::string bad = text;
  bad.replace(bad.find("-236.3", bad.find("100.1")), 6, "-23x.3");
  EXPECT_NE(error(bad, "Probe").find("track.csv:4: 'Ty': '-23x.3' is not a number"), std::string::npos) << error(bad, "Probe");
}

TEST(TimeAlignment, FindsTheOffsetOfUnrelatedClocksWithinAMillisecond) {
  const sim::ReferenceRecording& rec = caveRecording();
  const TimeAlignment a = estimateTimeOffset(rec.em, rec.reference);
  EXPECT_NEAR(a.offset, rec.time_offset, 0.001) << "coarse " << a.coarse << " correlation " << a.correlation;
  EXPECT_GT(a.correlation, 0.9);
  // Streams that cannot share enough data at any offset are refused by name.
  PoseStream short_ref = rec.reference;
  short_ref.samples.resize(50);
  PoseStream short_em = rec.em;
  short_em.samples.resize(20);
  try {
    estimateTimeOffset(short_em, short_ref);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("share less than"), std::string::npos) << e.what();
  }
}

// Near metal the EM orientation turns as the sensor moves (the distortion's rotation changes
// along the path), so the angular speeds agree less: at the true lag of 150 s of work by the
// demo's steel cart their correlation is lower than at lags where the streams share only the
// 10 s least overlap, and the largest correlation chose one of those, 146.5 s off (7 stations
// paired instead of about 85). A correlation over fewer samples is a noisier one; the lag is
// chosen by its evidence against no relation (Fisher's z times the square root of the samples).
TEST(TimeAlignment, TheOffsetOfAWalkByMetalIsNotALagOfLittleOverlap) {
  const sim::Scenario cave = sim::makeScenario("cave", 1);
  sim::ReferenceRecordingOptions walk;
  walk.places = 45;
  Eigen::AlignedBox3d box;
  for (const auto& s : cave.calibration) box.extend(s.position);
  walk.walk_box = Eigen::AlignedBox3d(box.center() - 0.425 * box.sizes(), box.center() + 0.425 * box.sizes());
  const sim::MetalChange m = sim::metalCartChange(cave, walk, 90, 1, 2);
  const TimeAlignment a = estimateTimeOffset(m.after.em, m.after.reference);
  // (Within 5 ms, 2.9 measured: near the cart the angular speeds themselves disagree; at the
  // still limit of 0.01 m/s that is 0.03 mm. Before, 306.7 s off, sharing 26 s of 299.)
  EXPECT_NEAR(a.offset, m.after.time_offset, 0.005) << "coarse " << a.coarse << " correlation " << a.correlation << " overlap " << a.overlap;
  EXPECT_GT(a.overlap, 0.9 * std::min(m.after.em.end() - m.after.em.start(), m.after.reference.end() - m.after.reference.start()));
}

// A robot that holds the tool's orientation while it translates (stop and go through a grid,
// the usual robot calibration): the angular speeds are noise on both sides and cannot place
// the clocks, the linear speeds are the same signal (the lever arm does not turn), so the
// offset is placed by them; the stations paired at it are those paired at the true offset.
TEST(TimeAlignment, AHeldOrientationIsAlignedByTheLinearSpeeds) {
  const sim::Scenario cave = sim::makeScenario("cave", 1);
  sim::ReferenceRecordingOptions o;
  o.places = 70;
  o.held_orientation = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()));
  std::mt19937 rng(7);
  const sim::ReferenceRecording rec = sim::recordReferenceStreams(cave, o, rng);
  const TimeAlignment a = estimateTimeOffset(rec.em, rec.reference);
  EXPECT_EQ(a.signal, AlignmentSignal::LinearSpeed);
  EXPECT_NEAR(a.offset, rec.time_offset, 0.002) << "coarse " << a.coarse << " correlation " << a.correlation;
  EXPECT_GT(a.linear_correlation, 0.9);
  EXPECT_LT(a.angular_correlation, 0.5) << "the angular speeds of a held orientation correlate";
  std::printf("held orientation: offset %+.2f ms from the truth by the linear speeds (r %.3f; the angular speeds' best r %.3f)\n",
              1e3 * (a.offset - rec.time_offset), a.linear_correlation, a.angular_correlation);
  // Paired at the estimate, the table is the one paired at the true offset, station by station.
  PairingOptions po;
  po.still_speed = 0.01 / 0.3048;  // the scene is in feet
  po.voxel = 0.5;                  // ft
  PairingReport estimated, known;
  const CalibrationTabled t_est = pairStreams(rec.em, rec.reference, po, &estimated, "held.csv");
  po.time_offset = rec.time_offset;
  const CalibrationTabled t_true = pairStreams(rec.em, rec.reference, po, &known, "held_known.csv");
  EXPECT_NEAR(estimated.time_offset_s, rec.time_offset, 0.002);
  EXPECT_GE(t_est.size(), 40u);
  ASSERT_EQ(t_est.size(), t_true.size());
  double worst = 0;
  for (std::size_t i = 0; i < t_est.size(); ++i) {
    worst = std::max(worst, (t_est.stations[i].true_pose.position - t_true.stations[i].true_pose.position).norm());
    worst = std::max(worst, (t_est.stations[i].measured.position - t_true.stations[i].measured.position).norm());
  }
  // (At 0.01 m/s still, 2 ms of offset moves a paired reference pose by at most 0.02 mm; a
  // sample at a pause's edge judged otherwise moves the EM mean by less.)
  EXPECT_LT(worst, 0.0001 / 0.3048) << "ft";
  std::printf("  %zu stations, each within %.2g mm of its pairing at the true offset\n", t_est.size(), worst * 304.8);
  // Such a table cannot give the hand-eye X, and the refusal says what to fit instead.
  try {
    checkHandEyeObservable(t_est);
    ADD_FAILURE() << "a held orientation passed the hand-eye check";
  } catch (const FitError& e) {
    EXPECT_NE(std::string(e.what()).find("the table has 1 (the orientation was held: register rigidly, emtc_fit --register rigid"), std::string::npos)
        << e.what();
  }
  // The rotating walk is still placed by its angular speeds, which the lever arm does not enter.
  EXPECT_EQ(estimateTimeOffset(caveRecording().em, caveRecording().reference).signal, AlignmentSignal::AngularSpeed);
}

TEST(Pairing, TheChainComesWithinFifteenPercentOfAnOracleThatKnowsXYAndTheOffset) {
  const sim::ReferenceRecording& rec = caveRecording();
  PairingOptions po;
  const double ft = 1 / 0.3048;
  po.still_speed = 0.01 * ft;  // the scene is in feet
  po.voxel = 0.5;              // ft
  PairingReport report;
  const CalibrationTabled table = pairStreams(rec.em, rec.reference, po, &report, "cave_pairs.csv");
  EXPECT_NEAR(report.time_offset_s, rec.time_offset, 0.001);
  EXPECT_GE(report.stations, 40);
  EXPECT_GT(report.rejected["moving"], 0);
  EXPECT_EQ(report.stations, long(table.size()));
  EXPECT_EQ(report.samples, long(rec.em.samples.size()));
  // Every EM sample is accounted for: still, or rejected for a reason before stillness.
  EXPECT_EQ(report.still + report.rejected["moving"] + report.rejected["gap"] + report.rejected["no_reference"], report.samples);
  // The chain: hand-eye jointly with the correction, then the default model (emtc_fit's).
  FitOptions fo;
  const JointHandEye j = jointHandEye(table, fo);
  const Registrationd reg = j.hand_eye.registration();
  const FitRequest request;  // neither model nor order: --model auto
  const Calibrationd cal = fitRequested(registeredTable(table, reg), request, fo, SelectionOptions{}).calibration;
  // The oracle: the same stations, registered with the true X and Y.
  Registrationd truth;
  truth.type = RegistrationType::HandEye;
  truth.rotation = rec.tracker_from_reference.orientation;
  truth.translation = rec.tracker_from_reference.position;
  truth.sensor_offset = rec.marker_from_sensor.orientation;
  truth.sensor_translation = rec.marker_from_sensor.position;
  const Calibrationd oracle = fitRequested(registeredTable(table, truth), request, fo, SelectionOptions{}).calibration;
  const double e_chain = meanError(cal, rec.validation, reg), e_oracle = meanError(oracle, rec.validation, truth);
  double raw = 0;
  for (const auto& s : rec.validation.stations) raw += (s.measured.position - truth.toTracker(s.true_pose).position).norm();
  raw /= double(rec.validation.size());
  // (Measured: chain 0.0583 ft, oracle 0.0522; before pauses were kept whole across optical
  // dropouts and noise, 0.0581 and 0.0594: the better stations helped the oracle, whose X and Y
  // are exact, more than the chain, whose estimated ones now limit it.)
  EXPECT_LT(e_chain, 1.15 * e_oracle) << "chain " << e_chain << " oracle " << e_oracle << " raw " << raw << " ft";
  std::cout << "validation mean |dd|: raw " << raw << " ft, chain " << e_chain << " ft, oracle " << e_oracle << " ft\n";
  EXPECT_LT(e_oracle, 0.5 * raw);
  EXPECT_LT((reg.sensor_translation - truth.sensor_translation).norm(), 0.1 * truth.sensor_translation.norm());
  // The fine criterion is flat within its noise floor near the true offset, and clearly higher
  // 15 ms away (the parabola through its flanks places the offset).
  const double at_truth = angularSpeedMismatch(rec.em, rec.reference, rec.time_offset, TimeAlignmentOptions{});
  EXPECT_GT(angularSpeedMismatch(rec.em, rec.reference, rec.time_offset + 0.015, TimeAlignmentOptions{}), 1.3 * at_truth);
  EXPECT_GT(angularSpeedMismatch(rec.em, rec.reference, rec.time_offset - 0.015, TimeAlignmentOptions{}), 1.3 * at_truth);
  // Streams that do not overlap after a given offset: one error naming both files.
  PairingOptions apart = po;
  apart.time_offset = 1e6;
  try {
    pairStreams(rec.em, rec.reference, apart, nullptr);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("do not overlap in time"), std::string::npos) << e.what();
  }
}

// A pause is one segment however it is interrupted: an optical dropout in its middle, EM noise
// that makes a sample or two look moving, a voxel face it sits on; and the last segment of
// streams that end during a pause is not over (live pairing waits for it).
TEST(Pairing, APauseIsOneSegmentAcrossDropoutsNoiseAndVoxelFacesAndTheLastIsNotOverYet) {
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 2e-4);  // m
  const Eigen::Vector3d a(0.5, 0.2, 0.3), b(0.8, 0.2, 0.3);  // a on the face x = 0.5 of 5 cm voxels
  auto truth = [&](double t) {  // still at a for 2 s, to b in 1 s, still at b to the end
    const double s = std::clamp(t - 2.0, 0.0, 1.0);
    return Eigen::Vector3d(a + (b - a) * s);
  };
  PoseStream em, ref;
  for (int i = 0; i < 240 * 5; ++i) {
    const double t = i / 240.0;
    Eigen::Vector3d p = truth(t) + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    if (i == 240) p.x() += 0.004;  // a 4 mm EM jump at 1 s: its windows look moving
    em.samples.push_back({t, Posed(Eigen::Quaterniond::Identity(), p), i});
  }
  for (int i = 0; i < 120 * 5; ++i) {
    const double t = i / 120.0;
    if (t > 0.6 && t < 0.9) continue;  // the marker out of view for 0.3 s mid-pause
    ref.samples.push_back({t, Posed(Eigen::Quaterniond::Identity(), truth(t) + Eigen::Vector3d(noise(rng), 0, 0)), i});
  }
  PairingOptions po;
  po.time_offset = 0;
  po.voxel = 0.05;
  po.one_per_voxel = false;
  PairingReport r;
  const CalibrationTabled table = pairStreams(em, ref, po, &r);
  ASSERT_EQ(table.size(), 2u);
  ASSERT_EQ(r.station_segments.size(), 2u);
  EXPECT_LT(r.station_segments[0].start, 0.2);  // from the first whole window
  EXPECT_GT(r.station_segments[0].end, 1.85);   // to the motion, over the dropout and the jump
  EXPECT_LT(r.station_segments[0].end, 2.0);
  EXPECT_TRUE(r.station_segments[0].ended);
  EXPECT_GT(r.station_segments[1].start, 3.0);
  EXPECT_FALSE(r.station_segments[1].ended);  // the streams end during it
  EXPECT_LT((table.stations[0].measured.position - a).norm(), 1e-4);  // the jump rejected
  EXPECT_LT((table.stations[1].measured.position - b).norm(), 1e-4);
  // One per voxel (the default) keeps both: they are 30 cm apart.
  po.one_per_voxel = true;
  EXPECT_EQ(pairStreams(em, ref, po, nullptr).size(), 2u);
}
