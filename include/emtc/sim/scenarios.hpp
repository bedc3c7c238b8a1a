// emtc::sim: named scenes with their calibration and validation stations, and the simulated
// recording of calibration tables in them.
#pragma once

#include <cmath>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "emtc/core/calibration_table.hpp"
#include "emtc/core/error.hpp"
#include "emtc/core/random.hpp"
#include "emtc/core/rotation.hpp"
#include "emtc/sim/dipole_tracker.hpp"
#include "emtc/core/units.hpp"

namespace emtc::sim {

/// A room with a tracker in it. Room coordinates are what the tables are written in; the tracker
/// computes in its transmitter frame and reports in room coordinates (its configured mounting).
struct Scenario {
  std::string name;
  std::string description;
  LengthUnit unit = LengthUnit::Metre;
  DipoleTrackerd tracker;                  ///< transmitter frame
  Pose<double> transmitter;                ///< transmitter pose in the room
  double workable_range = 1e9;             ///< readings reporting a larger range are dropped
  double placement_position = 0;           ///< true sensor offset, uniform in +- this per axis
  double placement_angle_deg = 0;          ///< true sensor tilt, uniform in +- this per paper angle
  std::vector<Pose<double>> calibration;   ///< nominal (recorded as true) calibration stations
  std::vector<Pose<double>> validation;    ///< nominal validation points
  bool paper_angles = false;                ///< write orientation as paper angles (true = (0,0,0))

  Pose<double> toTransmitter(const Pose<double>& room) const { return transmitter.inverseTimes(room); }
  Pose<double> toRoom(const Pose<double>& tx) const { return transmitter * tx; }
};

/// Records a table: for each nominal pose, the sensor really sits within the placement precision
/// of it; the tracker measures where it really is; the table stores nominal as true, as a person
/// with a sensor holder would. Stations whose reported range exceeds the workable range are
/// dropped (as in the paper's CAVE table) when `drop_out_of_range`.
template <typename Rng>
CalibrationTabled recordTable(const Scenario& sc, const std::vector<Pose<double>>& nominal, Rng& rng,
                              bool drop_out_of_range, const std::string& source) {
  CalibrationTabled t;
  t.source = source;
  t.length_unit = sc.unit;
  t.orientation = sc.paper_angles ? OrientationColumns::PaperAngles : OrientationColumns::Quaternion;
  std::uniform_real_distribution<double> u(-1, 1);
  const double rad = EIGEN_PI / 180;
  for (const Pose<double>& n : nominal) {
    Pose<double> real = n;
    real.position += sc.placement_position * drawVector3(u, rng);
    const Eigen::Vector3d a = paperAnglesFromRotation(n.orientation);
    const Eigen::Vector3d da = sc.placement_angle_deg * rad * drawVector3(u, rng);
    real.orientation = rotationFromPaperAngles(a.x() + da.x(), a.y() + da.y(), a.z() + da.z());
    const Pose<double> reported_tx = sc.tracker.measure(sc.toTransmitter(real), rng);
    if (drop_out_of_range && reported_tx.position.norm() > sc.workable_range) continue;
    Stationd s;
    s.true_pose = n;
    s.measured = sc.toRoom(reported_tx);
    t.stations.push_back(s);
  }
  return t;
}

namespace detail {

inline std::vector<Pose<double>> grid(const Eigen::Vector3d& start, const Eigen::Vector3d& step, int nx, int ny, int nz) {
  std::vector<Pose<double>> g;
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j)
      for (int k = 0; k < nz; ++k) {
        Pose<double> p;
        p.position = start + Eigen::Vector3d(i * step.x(), j * step.y(), k * step.z());
        g.push_back(p);
      }
  return g;
}

template <typename Rng>
Eigen::Quaterniond uniformRotation(Rng& rng) {
  std::normal_distribution<double> n(0, 1);
  return drawQuaternion(n, rng).normalized();
}

template <typename Rng>
std::vector<Pose<double>> randomPoses(int n, const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, bool orient, Rng& rng) {
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Pose<double>> out(std::size_t(std::max(n, 0)));
  for (auto& p : out) {
    p.position = lo + drawVector3(u, rng).cwiseProduct(hi - lo);
    if (orient) p.orientation = uniformRotation(rng);
  }
  return out;
}

inline Eigen::Matrix3d isotropic(double chi) { return chi * Eigen::Matrix3d::Identity(); }

}  // namespace detail

/// The paper's CAVE (feet; origin mid-floor, x right, y up, z away from the front wall), with a
/// Flock of Birds extended-range transmitter at (0.06, 8.42, -2.32) hung below the ceiling.
inline Scenario caveScene() {
  Scenario sc;
  sc.name = "cave";
  sc.unit = LengthUnit::Foot;
  sc.transmitter.position = {0.06, 8.42, -2.32};
  sc.tracker.k = 1;
  sc.tracker.hemisphere = -Eigen::Vector3d::UnitY();  // every station is below the transmitter
  sc.tracker.signal_noise = 2e-6;
  sc.workable_range = 8.09;  // ft; 88 of the 100 stations report a range within it, as in the seed
  sc.placement_position = 0.5 / 30.48;  // +- 0.5 cm
  sc.placement_angle_deg = 1;
  sc.paper_angles = true;
  auto tx = [&](const Eigen::Vector3d& room) { return Eigen::Vector3d(room - sc.transmitter.position); };
  // Metal (room coordinates, converted to the transmitter frame). Strengths and places were chosen
  // by a search for uncorrected and order-3 corrected validation statistics of the paper's
  // magnitude (docs/reproducing-the-paper.md); each stands for something a CAVE has:
  // the concrete floor's rebar, a permeable plane 0.75 ft below the floor;
  ImagePlane<double> floor;
  floor.normal = Eigen::Vector3d::UnitY();
  floor.offset = -0.75 - sc.transmitter.position.y();
  floor.strength = 0.41;
  floor.material = ImagePlane<double>::Material::Permeable;
  sc.tracker.metal.planes.push_back(floor);
  // the steel grid the CAVE's top is hung from, a weaker permeable plane at 10.2 ft;
  ImagePlane<double> top = floor;
  top.offset = 10.2 - sc.transmitter.position.y();
  top.strength = 0.167;
  sc.tracker.metal.planes.push_back(top);
  // the steel posts of the frame beside the side screens;
  for (double x : {-7.25, 7.25})
    for (double z : {-3.0, 3.0}) sc.tracker.metal.dipoles.push_back({tx({x, 7.66, z}), detail::isotropic(12.9)});
  // the back projector's steel stand, in a pit behind the back screen.
  sc.tracker.metal.dipoles.push_back({tx({1.05, -0.62, 8.39}), detail::isotropic(35.4)});
  sc.calibration = detail::grid({-4, 2, -4}, {2, 2, 2}, 5, 4, 5);  // 100 stations
  sc.validation = detail::grid({-3.49, 5, -3.5}, {1, 1, 1}, 8, 1, 8);  // 64 points
  return sc;
}

/// NDI Aurora-like: a flat field generator on a steel table, millimetres, a 500 mm working volume
/// above it (x, y in -250..250, z in 100..600), a steel instrument beside the volume.
inline Scenario auroraScene() {
  Scenario sc;
  sc.name = "aurora";
  sc.unit = LengthUnit::Millimetre;
  sc.tracker.k = 1;
  sc.tracker.hemisphere = Eigen::Vector3d::UnitZ();  // the volume is in front of the generator
  sc.tracker.signal_noise = 6e-12;                   // about 0.05 mm range jitter at 500 mm
  sc.workable_range = 1e9;
  sc.placement_position = 0.25;  // mm, a machined grid phantom
  sc.placement_angle_deg = 0.5;
  // The steel table top under the generator's 200 mm plastic stand: a permeable plane.
  ImagePlane<double> table;
  table.normal = Eigen::Vector3d::UnitZ();
  table.offset = -200;  // mm
  table.strength = 0.2;
  sc.tracker.metal.planes.push_back(table);
  // A steel instrument (a retractor, long along x) beside the working volume.
  Eigen::Matrix3d rod = Eigen::Vector3d(5e4, 1e4, 1e4).asDiagonal();
  sc.tracker.metal.dipoles.push_back({{320, 150, 350}, rod});
  sc.calibration = detail::grid({-250, -250, 100}, {100, 100, 100}, 6, 6, 6);  // 216 stations
  std::mt19937 rng(11);
  sc.validation = detail::randomPoses(200, {-250, -250, 100}, {250, 250, 600}, false, rng);
  return sc;
}

/// A random scene drawn from `seed` (random_scene.hpp).
inline Scenario randomScene(unsigned seed);

/// A scenario by name: cave, aurora, random-orientation (the CAVE with random true orientations),
/// dense (the CAVE with `stations` random poses, as recorded against a reference tracker).
/// random (random_scene.hpp: the scene itself drawn from `seed`).
/// Random stations and validation points are drawn from `seed`.
inline Scenario makeScenario(const std::string& name, unsigned seed, int stations = 1000) {
  std::mt19937 rng(seed);
  const Eigen::Vector3d lo(-4, 2, -4), hi(4, 8, 4);  // the CAVE's calibrated box (ft)
  if (name == "cave") {
    Scenario sc = caveScene();
    sc.description = "the seed's CAVE: 100-station 2 ft grid (out-of-range stations dropped), 64 validation points at 5 ft, true orientation 0";
    return sc;
  }
  if (name == "aurora") {
    Scenario sc = auroraScene();
    sc.description = "Aurora-like field generator on a steel table, mm: 216-station 100 mm grid, 200 random validation points";
    return sc;
  }
  if (name == "random-orientation") {
    Scenario sc = caveScene();
    sc.name = name;
    sc.paper_angles = false;
    for (auto& p : sc.calibration) p.orientation = detail::uniformRotation(rng);
    sc.validation = detail::randomPoses(200, lo, hi, true, rng);
    sc.description = "the CAVE, 2 ft grid stations at uniformly random true orientations; 200 random validation poses";
    return sc;
  }
  if (name == "dense") {
    if (stations < 1) throw InputError("--stations must be positive");
    Scenario sc = caveScene();
    sc.name = name;
    sc.paper_angles = false;
    sc.calibration = detail::randomPoses(stations, lo, hi, true, rng);
    sc.validation = detail::randomPoses(500, lo, hi, true, rng);
    sc.description = "the CAVE, " + std::to_string(stations) +
                     " random poses in the calibrated box as from a reference tracker; 500 random validation poses";
    return sc;
  }
  if (name == "random") return randomScene(seed);
  throw InputError("unknown scenario '" + name + "' (cave, aurora, random-orientation, dense, random)");
}

}  // namespace emtc::sim

#include "emtc/sim/random_scene.hpp"  // randomScene, declared above
