// The self-calibration demo's walk and node settings, as test/online/test_self_calibrator.cpp
// has them (demoWalk, demoNode), for the replay harnesses of bench/replay.
#pragma once

#include <cstdio>
#include <cstdlib>

#include "emtc/sim/scenarios.hpp"
#include "emtc/sim/self_calibration_replay.hpp"

namespace emtc::replay {

/// The CAVE walked through its stations' box shrunk to 85%, a brisk user (0.6-1.2 s pauses,
/// 0.5-1.2 s moves).
inline sim::ReferenceRecordingOptions demoWalk(const sim::Scenario& scene, int places) {
  Eigen::AlignedBox3d box;
  for (const auto& s : scene.calibration) box.extend(s.position);
  const Eigen::Vector3d half = 0.85 * box.sizes() / 2;
  sim::ReferenceRecordingOptions o;
  o.places = places;
  o.pause_min = 0.6, o.pause_max = 1.2, o.move_min = 0.5, o.move_max = 1.2;
  o.walk_box = Eigen::AlignedBox3d(box.center() - half, box.center() + half);
  return o;
}

/// The node's parameters of launch/self_calibration_demo.launch (model auto).
inline SelfCalibrationOptions demoNode() {
  SelfCalibrationOptions o;
  o.unit = LengthUnit::Foot;
  o.pairing.voxel = 0.5;
  o.pairing.still_speed = 0.01 / 0.3048;
  o.min_stations = 15;
  o.refit_every = 2;
  return o;
}

/// What emtc_pair + emtc_fit --register hand-eye make of a table paired with the node's
/// settings: the joint hand-eye registration, then the node's model on the registered table.
inline Calibrationd fitOffline(const CalibrationTabled& table, const SelfCalibrationOptions& node = demoNode()) {
  const JointHandEye he = jointHandEye(table, node.fit);
  const Registrationd reg = he.hand_eye.registration();
  return fitRequested(registeredTable(table, reg), node.request, node.fit, node.selection).calibration.withRegistration(reg);
}

}  // namespace emtc::replay
