// emtc calibration files: a format-1 physics section, which stored the fitted metal only: its
// inverse is tabulated again from the parameters (deterministic, so it is the fitted one).
// Format 2 stores the inverse and never comes here.
#pragma once

#include "emtc/io/yaml/fields.hpp"
#include "emtc/models/physics/forward.hpp"

namespace emtc::io::yaml {

inline constexpr int kMaxV1GridNodes = 32;             ///< 32^3 solves: about 6 s
inline constexpr std::size_t kMaxV1Distorters = 64;

/// A format-1 physics section's parameters, checked. Its tabulation, the costly part, is
/// tabulatePhysicsV1's, once the rest of the file has been read: a file refused for another key
/// costs no Newton solve.
inline PhysicsParameters readPhysicsV1(const Reader& r, const YAML::Node& root, RotationMode mode) {
  const YAML::Node ph = r.child(root, "", "physics");
  const PhysicsParameters p = readPhysicsParameters(r, ph);
  // Reading a format-1 file runs grid_nodes^3 Newton solves, each over every dipole and plane: a
  // file must not make a reader compute without bound (emtc_fit wrote 24 nodes, a few metal parts).
  if (p.grid_nodes > kMaxV1GridNodes) {
    r.fail("physics.grid_nodes", ph["grid_nodes"], "a format-1 file is tabulated when read: at most " + std::to_string(kMaxV1GridNodes) +
           " nodes (refit it to write format 2, which stores its inverse)");
  }
  if (p.dipoles.size() + p.planes.size() > kMaxV1Distorters) {
    r.fail("physics.dipoles", ph["dipoles"], "a format-1 file is tabulated when read: at most " + std::to_string(kMaxV1Distorters) + " dipoles and planes");
  }
  if (mode == RotationMode::Euler) r.fail("rotation", root["rotation"], "the physics model corrects orientation the rotvec way (rotvec or none)");
  return p;
}

/// The field of a checked format-1 section: its inverse tabulated over the volume's box.
inline PhysicsField<double> tabulatePhysicsV1(const PhysicsParameters& p, RotationMode mode, const CalibratedVolume<double>& volume,
                                              BoxNormalization<double>* normalization) {
  const PhysicsField<double> f = tabulatePhysics(p, volume, normalization);
  return mode == RotationMode::None ? f.positionOnly() : f;
}

}  // namespace emtc::io::yaml
