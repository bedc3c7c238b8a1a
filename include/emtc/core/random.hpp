// emtc: seeded random draws in one order on every compiler.
//
// A constructor's arguments are evaluated in an unspecified order: Eigen::Vector3d(u(rng),
// u(rng), u(rng)) draws z, y, x under GCC and x, y, z under Clang, so the seeded scenes, folds
// and restarts of one source differed between the two compilers. These draw in GCC's order,
// the one every result recorded so far was made with (golden outputs, the README's figures).
#pragma once

#include <Eigen/Geometry>

namespace emtc {

/// (x, y, z) from three draws of `dist`: z first, x last.
template <typename Dist, typename Rng>
Eigen::Vector3d drawVector3(Dist& dist, Rng& rng) {
  const double z = dist(rng);
  const double y = dist(rng);
  const double x = dist(rng);
  return Eigen::Vector3d(x, y, z);
}

/// The quaternion (w, x, y, z) from four draws of `dist`, not normalised: z first, w last.
template <typename Dist, typename Rng>
Eigen::Quaterniond drawQuaternion(Dist& dist, Rng& rng) {
  const Eigen::Vector3d v = drawVector3(dist, rng);
  const double w = dist(rng);
  return Eigen::Quaterniond(w, v.x(), v.y(), v.z());
}

}  // namespace emtc
