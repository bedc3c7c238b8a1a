// emtc: simulated reference-tracker recordings: a person walks the EM sensor, rigidly joined to
// an optical marker, through a scene's calibrated volume, with pauses at random places and fast
// turns between them. Two streams on unrelated clocks:
//   EM:        the scene's tracker (distortion and noise), the sensor in the tracker frame
//              (the scene's room coordinates), at em_rate;
//   reference: the marker in the reference frame (an optical tracker's camera frame), with
//              isotropic position and rotation noise and occasional dropouts, at reference_rate.
// Unknowns: Y (the reference frame in the tracker frame), X (the sensor in the marker frame, with
// a lever arm) and the clock offset; returned as the truth for tests and the sidecar file.
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <optional>
#include <random>
#include <tuple>
#include <utility>
#include <vector>

#include "emtc/core/calibration_table.hpp"
#include "emtc/core/random.hpp"
#include "emtc/reference/pose_stream.hpp"
#include "emtc/sim/scenarios.hpp"

namespace emtc::sim {

struct ReferenceRecordingOptions {
  int places = 120;               ///< pauses (about 4 s each with the moves: 8 minutes)
  double pause_min = 1.0, pause_max = 3.0;  ///< s still at each place
  double move_min = 0.8, move_max = 2.5;    ///< s between places (minimum-jerk)
  double em_rate = 240, reference_rate = 120;  ///< Hz
  double reference_noise_m = 0.0002;         ///< m, per axis
  double reference_noise_deg = 0.05;         ///< deg, per axis
  double dropout_every_s = 20;               ///< mean time between optical dropouts
  double dropout_min_s = 0.1, dropout_max_s = 0.6;
  double tremor_m = 0.00005;                 ///< m, a resting hand's jitter (per axis, per sample)
  double lever_arm_m = 0.05;                 ///< |X's translation|
  double em_clock_start = 12.5;              ///< s, the EM clock at the start of the recording
  double time_offset = 187.0423;             ///< s added to reference stamps gives the EM clock
  /// Where the places are drawn (scene units, room frame); default: the calibration stations' box
  /// shrunk by 5% of its diagonal on each side (a hand does not reach the box's corners).
  std::optional<Eigen::AlignedBox3d> walk_box;
  /// The unknowns (Y, X) to use instead of drawing them: a second recording of the same rig.
  std::optional<std::pair<Posed, Posed>> unknowns;
  /// The sensor's orientation (room frame) at every place instead of a random one: a robot that
  /// holds the tool's orientation while it translates (the rotations are drawn all the same, so
  /// the places are those of the walk without it); the validation points are at it too.
  std::optional<Eigen::Quaterniond> held_orientation;
  /// With held_orientation: at each place (and validation point) that orientation turned about
  /// this room-frame axis by a random angle within +-90 degrees: a SCARA robot's tool, whose
  /// marker rotations all turn about one axis.
  std::optional<Eigen::Vector3d> turn_axis;
};

/// The recording and what the estimators should find.
struct ReferenceRecording {
  PoseStream em, reference;
  Posed tracker_from_reference;  ///< Y
  Posed marker_from_sensor;      ///< X
  double time_offset = 0;        ///< s added to reference stamps to put them on the EM clock
  CalibrationTabled validation;  ///< true: the marker in the reference frame; measured: EM reading
  PoseStream em_truth;           ///< the sensor's true pose (tracker frame) at each EM sample, no tremor
};

namespace reference_detail {

inline double minimumJerk(double s) { return s * s * s * (10 - 15 * s + 6 * s * s); }

}  // namespace reference_detail

/// `q` turned about `axis` (room frame) by a random angle within +-90 degrees.
template <typename Rng>
Eigen::Quaterniond turnedAbout(const Eigen::Vector3d& axis, const Eigen::Quaterniond& q, Rng& rng) {
  std::uniform_real_distribution<double> turn(-EIGEN_PI / 2, EIGEN_PI / 2);
  return (Eigen::Quaterniond(Eigen::AngleAxisd(turn(rng), axis.normalized())) * q).normalized();
}

/// A person's hand-held path through a box: pauses of pause_min..pause_max s at random places and
/// random orientations, minimum-jerk moves of move_min..move_max s between them (fast turns,
/// since consecutive orientations are unrelated). Places are drawn as the path is extended.
struct WalkPath {
  struct Key {
    double t;
    Posed pose;
  };
  Eigen::Vector3d lo, hi;
  double pause_min = 1.0, pause_max = 3.0, move_min = 0.8, move_max = 2.5;
  std::optional<Eigen::Quaterniond> held_orientation;  ///< every place's, if set
  std::optional<Eigen::Vector3d> turn_axis;            ///< held_orientation turned about it (room frame)
  std::vector<Key> keys;
  double end = 0;  ///< s, the end of the last pause

  /// Appends one place (a move to it, then its pause).
  template <typename Rng>
  void addPlace(Rng& rng) {
    std::uniform_real_distribution<double> u(0, 1);
    const Eigen::Vector3d at = lo + drawVector3(u, rng).cwiseProduct(hi - lo);  // (drawn before the rotation, as ever)
    Posed p(detail::uniformRotation(rng), at);
    if (held_orientation) p.orientation = *held_orientation;
    if (held_orientation && turn_axis) p.orientation = turnedAbout(*turn_axis, *held_orientation, rng);
    if (!keys.empty()) end += move_min + (move_max - move_min) * u(rng);
    keys.push_back({end, p});
    end += pause_min + (pause_max - pause_min) * u(rng);
    keys.push_back({end, p});
  }
  /// Extends the path to cover time t.
  template <typename Rng>
  void extendTo(double t, Rng& rng) {
    while (keys.empty() || end < t) addPlace(rng);
  }
  /// The pose at time t (the first or last place outside the path).
  Posed at(double t) const {
    const auto hi_it = std::lower_bound(keys.begin(), keys.end(), t, [](const Key& k, double v) { return k.t < v; });
    if (hi_it == keys.begin()) return keys.front().pose;
    if (hi_it == keys.end()) return keys.back().pose;
    const Key& a = *(hi_it - 1);
    const Key& b = *hi_it;
    const double s = reference_detail::minimumJerk(std::clamp((t - a.t) / std::max(1e-9, b.t - a.t), 0.0, 1.0));
    return Posed(a.pose.orientation.slerp(s, b.pose.orientation).normalized(), a.pose.position + s * (b.pose.position - a.pose.position));
  }
};

/// The unknowns of a reference recording in a scene with calibration box `box` (scene units, `m`
/// units per metre): a camera 2-3 m from the volume looking at it at a random rotation (Y), and
/// a marker with a lever arm of `lever_arm_m` and a rotation (X). `g` is the caller's standard
/// normal distribution (it caches half of each pair it draws).
template <typename Rng>
std::pair<Posed, Posed> referenceUnknowns(const Eigen::AlignedBox3d& box, double m, double lever_arm_m, Rng& rng,
                                          std::normal_distribution<double>& g) {
  const Eigen::Vector3d camera_at = box.center() + Eigen::Vector3d(0.7, 0.4, -0.6).normalized() * std::max(2.5 * m, box.diagonal().norm());
  const Posed y(detail::uniformRotation(rng), camera_at);
  const Eigen::Vector3d arm = drawVector3(g, rng).normalized() * lever_arm_m * m;
  return {y, Posed(expRotation(Eigen::Vector3d(0.3, -1.1, 0.6)), arm)};
}

/// Records the scene `sc` (its calibration stations' box is the volume walked through).
template <typename Rng>
ReferenceRecording recordReferenceStreams(const Scenario& sc, const ReferenceRecordingOptions& o, Rng& rng) {
  ReferenceRecording rec;
  const double m = 1.0 / metresPer(sc.unit);  // scene units per metre
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> g(0, 1);
  Eigen::AlignedBox3d box;
  for (const auto& p : sc.calibration) box.extend(p.position);
  // The unknowns: the camera 2-3 m from the volume, looking at it; a 50 mm lever arm.
  std::tie(rec.tracker_from_reference, rec.marker_from_sensor) = referenceUnknowns(box, m, o.lever_arm_m, rng, g);
  if (o.unknowns) std::tie(rec.tracker_from_reference, rec.marker_from_sensor) = *o.unknowns;  // drawn anyway: the same path
  rec.time_offset = o.time_offset;
  const Posed x_inv = rec.marker_from_sensor.inverse(), y_inv = rec.tracker_from_reference.inverse();
  // Places: the volume shrunk a little (a hand does not reach the box's corners).
  WalkPath path;
  path.lo = o.walk_box ? o.walk_box->min() : Eigen::Vector3d(box.min() + 0.05 * box.diagonal());
  path.hi = o.walk_box ? o.walk_box->max() : Eigen::Vector3d(box.max() - 0.05 * box.diagonal());
  path.pause_min = o.pause_min, path.pause_max = o.pause_max, path.move_min = o.move_min, path.move_max = o.move_max;
  path.held_orientation = o.held_orientation;
  path.turn_axis = o.turn_axis;
  for (int k = 0; k < o.places; ++k) path.addPlace(rng);
  const double duration = path.end;
  auto truthAt = [&](double tt) { return path.at(tt); };
  // EM stream (a little tremor on the true pose, then the scene's tracker).
  for (long i = 0; double(i) / o.em_rate <= duration; ++i) {
    const double tt = double(i) / o.em_rate;
    Posed truth = truthAt(tt);
    truth.position += o.tremor_m * m * drawVector3(g, rng);
    const Posed reported_tx = sc.tracker.measure(sc.toTransmitter(truth), rng);
    if (!reported_tx.position.allFinite() || reported_tx.position.norm() > sc.workable_range) continue;
    rec.em.samples.push_back({o.em_clock_start + tt, sc.toRoom(reported_tx), 0});
    rec.em_truth.samples.push_back({o.em_clock_start + tt, truthAt(tt), 0});
  }
  // Reference stream with dropouts.
  std::exponential_distribution<double> next_dropout(1.0 / o.dropout_every_s);
  double dropout_at = next_dropout(rng), dropout_end = -1;
  const double noise_rad = o.reference_noise_deg * EIGEN_PI / 180;
  for (long i = 0; double(i) / o.reference_rate <= duration; ++i) {
    const double tt = double(i) / o.reference_rate;
    if (tt >= dropout_at) {
      dropout_end = tt + o.dropout_min_s + (o.dropout_max_s - o.dropout_min_s) * u(rng);
      dropout_at = dropout_end + next_dropout(rng);
    }
    if (tt < dropout_end) {
      ++rec.reference.dropouts;
      continue;
    }
    Posed a = y_inv * truthAt(tt) * x_inv;
    a.position += o.reference_noise_m * m * drawVector3(g, rng);
    a.orientation = (expRotation(Eigen::Vector3d(noise_rad * drawVector3(g, rng))) * a.orientation).normalized();
    rec.reference.samples.push_back({o.em_clock_start + tt - o.time_offset, a, 0});
  }
  // Validation: the scene's validation points with random orientations, still, as a table with
  // the marker's pose as truth (what emtc_eval registers with the calibration's X and Y).
  rec.validation.length_unit = sc.unit;
  rec.validation.orientation = OrientationColumns::Quaternion;
  for (const auto& v : sc.validation) {
    Posed truth(detail::uniformRotation(rng), v.position);
    if (o.held_orientation) truth.orientation = *o.held_orientation;  // a rigid registration judges that one
    if (o.held_orientation && o.turn_axis) truth.orientation = turnedAbout(*o.turn_axis, *o.held_orientation, rng);
    const Posed reported_tx = sc.tracker.measure(sc.toTransmitter(truth), rng);
    if (!reported_tx.position.allFinite() || reported_tx.position.norm() > sc.workable_range) continue;
    Stationd s;
    s.true_pose = y_inv * truth * x_inv;
    s.measured = sc.toRoom(reported_tx);
    rec.validation.stations.push_back(s);
  }
  return rec;
}

}  // namespace emtc::sim
