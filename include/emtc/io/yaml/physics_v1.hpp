// emtc calibration files: a format-1 physics section, which stored the fitted metal only: its
// inverse is tabulated again from the parameters (deterministic, so it is the fitted one).
// Format 2 stores the inverse and never comes here.
#pragma once

#include "emtc/io/yaml/fields.hpp"
#include "emtc/models/physics/forward.hpp"

namespace emtc::io::yaml {

inline PhysicsField<double> readPhysicsV1(const Reader& r, const YAML::Node& root, RotationMode mode,
                                          const CalibratedVolume<double>& volume, BoxNormalization<double>* normalization) {
  const YAML::Node ph = r.child(root, "", "physics");
  const PhysicsParameters p = readPhysicsParameters(r, ph);
  if (mode == RotationMode::Euler) r.fail("rotation", root["rotation"], "the physics model corrects orientation the rotvec way (rotvec or none)");
  const PhysicsField<double> f = tabulatePhysics(p, volume, normalization);
  return mode == RotationMode::None ? f.positionOnly() : f;
}

}  // namespace emtc::io::yaml
