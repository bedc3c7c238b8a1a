// emtc: the physics model at run time: its fitted metal and the inverse of its forward model,
// tabulated on a lattice over the calibrated box (grown by grid_extension).
#pragma once

#include "emtc/models/grid/field.hpp"
#include "emtc/models/physics/parameters.hpp"

namespace emtc {

/// Holds the tabulated inverse (per lattice node, a measured position: the position error and the
/// rotation vector of E^-1 at the true position) and the parameters it was computed from. The
/// file stores both, so reading a physics calibration never solves anything.
template <typename Scalar>
class PhysicsField {
 public:
  using Vector3 = Eigen::Matrix<Scalar, 3, 1>;

  PhysicsField() = default;
  PhysicsField(GridField<Scalar> inverse, PhysicsParameters parameters)
      : inverse_(std::move(inverse)), parameters_(std::move(parameters)) {}

  const GridField<Scalar>& inverse() const { return inverse_; }
  const PhysicsParameters& parameters() const { return parameters_; }

  /// The same model correcting position only (rotation mode none): the tabulated rotations zero.
  PhysicsField positionOnly() const {
    typename GridField<Scalar>::Values v = inverse_.values();
    v.template rightCols<3>().setZero();
    return PhysicsField(GridField<Scalar>(inverse_.nodes(), v), parameters_);
  }

  /// Adds the tabulated errors at normalised point u to e[0..6). No heap use.
  void addTo(const Vector3& u, Scalar* e) const { inverse_.addTo(u, e); }

  template <typename Other>
  PhysicsField<Other> cast() const { return PhysicsField<Other>(inverse_.template cast<Other>(), parameters_); }

 private:
  GridField<Scalar> inverse_;
  PhysicsParameters parameters_;
};

}  // namespace emtc
