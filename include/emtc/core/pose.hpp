// emtc: a rigid pose, and the pose algebra every layer uses.
//
// Pose = (position t, rotation q): the frame of a child (sensor) in a parent (tracker), acting
// on child coordinates as v_parent = q v_child + t, as a tf transform does. Sophus SE3-style:
// a * b composes (b expressed through a), inverse(), act(v).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace emtc {

template <typename Scalar>
struct Pose {
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;
  using Quaternion = Eigen::Quaternion<Scalar>;

  Vector3 position = Vector3::Zero();                ///< child origin in the parent frame
  Quaternion orientation = Quaternion::Identity();   ///< child rotation in the parent frame

  Pose() = default;
  Pose(const Quaternion& q, const Vector3& t) : position(t), orientation(q) {}

  /// a * b: the pose b (given in a's child frame) in a's parent frame. Not renormalised: callers
  /// that chain many products renormalise once.
  Pose operator*(const Pose& b) const { return Pose(orientation * b.orientation, position + orientation * b.position); }

  /// The inverse transform: parent in child.
  Pose inverse() const {
    const Quaternion qi = orientation.conjugate();
    return Pose(qi, -(qi * position));
  }

  /// inverse() * b, computed as q^-1 (b.t - t) (one rounding less than the product).
  Pose inverseTimes(const Pose& b) const {
    const Quaternion qi = orientation.conjugate();
    return Pose(qi * b.orientation, qi * (b.position - position));
  }

  /// A point of the child frame in the parent frame.
  Vector3 act(const Vector3& v) const { return position + orientation * v; }

  template <typename Other>
  Pose<Other> cast() const {
    return Pose<Other>(orientation.template cast<Other>(), position.template cast<Other>());
  }
};

using Posed = Pose<double>;
using Posef = Pose<float>;

}  // namespace emtc
